//! The convergence plot: relMSE against samples per pixel and against seconds, two log-log panels
//! side by side in one PNG, one coloured line with markers per series, with a legend.
//!
//! `plotters` draws into an RGB buffer (its bitmap backend only: its own PNG encoder would bring a
//! second, older `image` crate) that our `image` writes; text is set with the committed DejaVu Sans
//! through plotters' `ab_glyph` backend, so no system font library is involved.

use std::path::Path;
use std::sync::OnceLock;

use anyhow::{anyhow, ensure, Context as _, Result};
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::font::DEJAVU_SANS;

/// Size of the whole plot (both panels) in pixels.
pub const PLOT_SIZE: (u32, u32) = (1280, 520);

/// Line colours, in series order (Tableau 10; repeats after ten series).
const COLOURS: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// One method's convergence: `(spp, seconds, rel_mse)` per measurement, in any order.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(u32, f64, f64)>,
}

/// Writes the convergence plot of `series` to `path` (PNG).
pub fn convergence_plot(path: &Path, series: &[Series]) -> Result<()> {
    convergence_image(series)?.save(path).with_context(|| format!("writing {}", path.display()))
}

/// The convergence plot as an image. Every spp, time and relMSE must be finite and positive
/// (a log axis has no place for 0), and there must be at least one point.
pub fn convergence_image(series: &[Series]) -> Result<RgbImage> {
    for s in series {
        for (i, &(spp, t, e)) in s.points.iter().enumerate() {
            ensure!(
                spp > 0 && t.is_finite() && t > 0.0 && e.is_finite() && e > 0.0,
                "series {:?}, point {i}: (spp {spp}, {t} s, relMSE {e}) cannot go on log axes",
                s.label
            );
        }
    }
    let all = || series.iter().flat_map(|s| s.points.iter());
    ensure!(all().next().is_some(), "a convergence plot needs a point");
    let range = |f: &dyn Fn(&(u32, f64, f64)) -> f64| {
        let lo = all().map(f).fold(f64::INFINITY, f64::min);
        let hi = all().map(f).fold(0.0, f64::max);
        (lo / 1.5, hi * 1.5)
    };
    let spp_range = range(&|p| p.0 as f64);
    let time_range = range(&|p| p.1);
    let err_range = range(&|p| p.2);

    register_font_once()?;
    let (w, h) = PLOT_SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_error)?;
        let (left, right) = root.split_horizontally(w / 2);
        let spp = |p: &(u32, f64, f64)| p.0 as f64;
        let seconds = |p: &(u32, f64, f64)| p.1;
        panel(&left, "relMSE vs samples per pixel", "samples per pixel", spp_range, err_range, series, &spp)?;
        panel(&right, "relMSE vs time", "seconds", time_range, err_range, series, &seconds)?;
        root.present().map_err(plot_error)?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer has the wrong size"))
}

fn panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    x_desc: &str,
    x: (f64, f64),
    y: (f64, f64),
    series: &[Series],
    x_of: &dyn Fn(&(u32, f64, f64)) -> f64,
) -> Result<()> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d((x.0..x.1).log_scale(), (y.0..y.1).log_scale())
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc("relMSE")
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 16))
        .x_labels(12)
        .y_labels(12)
        .max_light_lines(4)
        .x_label_formatter(&tick)
        .y_label_formatter(&tick)
        .draw()
        .map_err(plot_error)?;
    for (i, s) in series.iter().enumerate() {
        let (r, g, b) = COLOURS[i % COLOURS.len()];
        let colour = RGBColor(r, g, b);
        let mut points: Vec<(f64, f64)> = s.points.iter().map(|p| (x_of(p), p.2)).collect();
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
        chart
            .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
            .map_err(plot_error)?
            .label(s.label.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
        chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled()))).map_err(plot_error)?;
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

/// Log-axis tick labels: 1, 2 and 5 times a power of ten (others stay blank), in plain decimals
/// from 0.001 to 10⁵ and as `2e-5` beyond.
fn tick(v: &f64) -> String {
    if !(v.is_finite() && *v > 0.0) {
        return String::new();
    }
    let exp = v.log10().floor() as i32;
    let m = v / 10f64.powi(exp);
    let mantissa = m.round();
    if (m - mantissa).abs() > 1e-6 * m || ![1.0, 2.0, 5.0, 10.0].contains(&mantissa) {
        return String::new();
    }
    let (mantissa, exp) = if mantissa == 10.0 { (1.0, exp + 1) } else { (mantissa, exp) };
    if (-3..5).contains(&exp) {
        format!("{:.*}", (-exp).max(0) as usize, mantissa * 10f64.powi(exp))
    } else {
        format!("{mantissa}e{exp}")
    }
}

fn plot_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow!("drawing the convergence plot: {e}")
}

/// plotters' `ab_glyph` backend finds fonts only in its own table: give it DejaVu Sans once.
fn register_font_once() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok =
        REGISTERED.get_or_init(|| plotters::style::register_font("sans-serif", FontStyle::Normal, DEJAVU_SANS).is_ok());
    ensure!(*ok, "plotters rejected the embedded DejaVu Sans");
    Ok(())
}
