//! The evaluation module: metrics, comparison figure, convergence plot, Chrome trace, pass table.
//! Pure CPU: no Vulkan device is needed.

use std::path::PathBuf;

use shadowguide::eval::figure::{FigureLayout, GAP, LABEL_HEIGHT, MARGIN, OUTLINE};
use shadowguide::eval::{
    auto_crops, chrome_trace, convergence_image, convergence_plot, mape, mse, pass_summary, pass_table, rel_mse,
    side_by_side, write_chrome_trace, CropRect, Metrics, Series, CROP_COLOURS, PLOT_SIZE,
};
use shadowguide::film::{self, Image};
use shadowguide::timing::PassTime;

fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("eval");
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

fn image(width: u32, height: u32, f: impl Fn(u32, u32) -> [f32; 3]) -> Image {
    let rgb = (0..height).flat_map(|y| (0..width).map(move |x| (x, y))).map(|(x, y)| f(x, y)).collect();
    Image { width, height, rgb }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

// ---- metrics ----

#[test]
fn metrics_match_hand_computed_values_on_2x2() {
    let img = [[1.0, 2.0, 0.0], [0.1, 0.0, 0.0], [0.5, 0.5, 0.5], [2.0, 2.0, 2.0]];
    let reference = [[1.0, 1.0, 1.0], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
    // Squared differences: pixel 0: 0, 1, 1; pixel 1: 0.01, 0, 0; pixel 2: 3 × 0.25; pixel 3: 3 × 1.
    // Against r = 1 they sum to 5.75 (denominator 1.01); pixel 1's 0.01 is against r = 0 (0.01).
    assert!(close(mse(&img, &reference).unwrap(), 5.76 / 12.0, 1e-7));
    let expected_rel = (5.75 / 1.01 + 0.01 / 0.01) / 12.0;
    assert!(close(rel_mse(&img, &reference).unwrap(), expected_rel, 1e-6));
    // Absolute differences against r = 1: 0 + 1 + 1 + 1.5 + 3 = 6.5; pixel 1: 0.1 / 0.01 = 10.
    let expected_mape = (6.5 / 1.01 + 0.1 / 0.01) / 12.0;
    assert!(close(mape(&img, &reference).unwrap(), expected_mape, 1e-6));
    let m = Metrics::of(&img, &reference).unwrap();
    assert!(close(m.rel_mse, 0.557_755_775_577_557_8, 1e-6), "{m:?}");
    assert!(close(m.mape, 1.369_636_963_696_369_7, 1e-6), "{m:?}");
    assert!(close(m.mse, 0.48, 1e-7), "{m:?}");
}

#[test]
fn metrics_of_an_image_against_itself_are_zero_and_grow_with_the_error() {
    let reference = image(16, 8, |x, y| [x as f32 * 0.1, y as f32 * 0.3, 0.05 * (x * y) as f32]);
    let m = Metrics::of(&reference.rgb, &reference.rgb).unwrap();
    assert_eq!(m, Metrics { rel_mse: 0.0, mape: 0.0, mse: 0.0, flux_bias: 0.0 });
    let scaled = |s: f32| -> Vec<[f32; 3]> { reference.rgb.iter().map(|p| p.map(|c| c * s)).collect() };
    let a = Metrics::of(&scaled(1.05), &reference.rgb).unwrap();
    let b = Metrics::of(&scaled(1.1), &reference.rgb).unwrap();
    assert!(a.rel_mse > 0.0 && b.rel_mse > a.rel_mse, "{a:?} {b:?}");
    assert!(a.mape > 0.0 && b.mape > a.mape, "{a:?} {b:?}");
    assert!(a.mse > 0.0 && b.mse > a.mse, "{a:?} {b:?}");
    // A uniform scale is all flux bias: 5% and 10% more light.
    assert!(close(a.flux_bias, 0.05, 1e-5) && close(b.flux_bias, 0.1, 1e-5), "{a:?} {b:?}");
}

#[test]
fn metrics_reject_size_mismatch_empty_and_non_finite_input() {
    let a = [[0.5f32; 3]; 4];
    let err = rel_mse(&a[..3], &a).unwrap_err().to_string();
    assert!(err.contains("3 pixels against 4"), "{err}");
    assert!(Metrics::of(&a[..2], &a[..1]).is_err());
    assert!(mse(&[], &[]).is_err());
    let mut nan = a;
    nan[2][1] = f32::NAN;
    let err = mape(&nan, &a).unwrap_err().to_string();
    assert!(err.contains("image pixel 2"), "{err}");
    let mut inf = a;
    inf[3][0] = f32::INFINITY;
    let err = mse(&a, &inf).unwrap_err().to_string();
    assert!(err.contains("reference pixel 3"), "{err}");
}

// ---- figure ----

const GREY: [f32; 3] = [0.2, 0.2, 0.2];

#[test]
fn figure_has_the_documented_size() {
    let img = image(64, 48, |_, _| GREY);
    let crops = [CropRect { x: 8, y: 8, size: 16 }, CropRect { x: 40, y: 24, size: 16 }];
    let fig = side_by_side(&[("a", &img), ("b", &img)], &crops, 0.0).unwrap();
    // Column 64 wide (no downscale), tiles (64 − 4) / 2 = 30.
    // Width 8 + 2 × (64 + 8) = 152; height 8 + 28 + 48 + 4 + 30 + 8 = 126.
    assert_eq!(fig.dimensions(), (152, 126));

    let big = image(640, 480, |_, _| GREY);
    let fig = side_by_side(&[("big", &big)], &[CropRect { x: 0, y: 0, size: 64 }], 0.0).unwrap();
    // Downscaled to 320 × 240; one tile 320 wide: 8 + 320 + 8 by 8 + 28 + 240 + 4 + 320 + 8.
    assert_eq!(fig.dimensions(), (336, 608));

    let fig = side_by_side(&[("a", &img), ("b", &img), ("c", &img)], &[], 0.0).unwrap();
    assert_eq!(fig.dimensions(), (8 + 3 * 72, 8 + 28 + 48 + 8));
}

#[test]
fn figure_outlines_crops_in_their_colours() {
    let img = image(64, 48, |_, _| GREY);
    let crops = [CropRect { x: 8, y: 8, size: 16 }, CropRect { x: 40, y: 24, size: 16 }];
    let fig = side_by_side(&[("a", &img), ("b", &img)], &crops, 0.0).unwrap();
    let px = |x: u32, y: u32| fig.get_pixel(x, y).0;
    let top = MARGIN + LABEL_HEIGHT;
    let (red, green) = (CROP_COLOURS[0], CROP_COLOURS[1]);
    assert_ne!(red, green);
    for cx in [MARGIN, MARGIN + 64 + MARGIN] {
        // Crop 0 covers source pixels 8..24: its outline's corners and edges are red.
        assert_eq!(px(cx + 8, top + 8), red);
        assert_eq!(px(cx + 23, top + 23), red);
        assert_eq!(px(cx + 23, top + 15), red);
        assert_eq!(px(cx + 8 + OUTLINE - 1, top + 15), red);
        // Inside it, and outside it, the image shows: sRGB(0.2) = 124.
        assert_eq!(px(cx + 8 + OUTLINE, top + 15), [124; 3]);
        assert_eq!(px(cx + 15, top + 15), [124; 3]);
        assert_eq!(px(cx + 7, top + 15), [124; 3]);
        assert_eq!(px(cx + 24, top + 15), [124; 3]);
        // Crop 1 (40..56, 24..40) is green.
        assert_eq!(px(cx + 40, top + 24), green);
        assert_eq!(px(cx + 55, top + 39), green);
        assert_eq!(px(cx + 47, top + 32), [124; 3]);
        // The zoomed tiles below are framed in the same colours: tile 0 at 0, tile 1 at 30 + 4.
        let crops_top = top + 48 + GAP;
        assert_eq!(px(cx, crops_top), red);
        assert_eq!(px(cx + 29, crops_top + 29), red);
        assert_eq!(px(cx + 15, crops_top + 15), [124; 3]);
        assert_eq!(px(cx + 34, crops_top), green);
        assert_eq!(px(cx + 63, crops_top + 29), green);
        // Between the tiles, the background.
        assert_eq!(px(cx + 31, crops_top + 15), [255; 3]);
    }

    // Downscaled 640 → 320: the crop (100..164)² is outlined from 50 to 81.
    let big = image(640, 480, |_, _| GREY);
    let crop = CropRect { x: 100, y: 100, size: 64 };
    let fig = side_by_side(&[("big", &big)], &[crop], 0.0).unwrap();
    let px = |x: u32, y: u32| fig.get_pixel(x, y).0;
    assert_eq!(px(MARGIN + 50, top + 50), red);
    assert_eq!(px(MARGIN + 81, top + 81), red);
    assert_eq!(px(MARGIN + 81, top + 66), red);
    assert_eq!(px(MARGIN + 49, top + 66), [124; 3]);
    assert_eq!(px(MARGIN + 82, top + 66), [124; 3]);
    assert_eq!(px(MARGIN + 66, top + 66), [124; 3]);
    let layout = FigureLayout::new(640, 480, 1, 1).unwrap();
    assert_eq!(layout.outline(&crop), (50, 50, 81, 81));
}

#[test]
fn figure_tonemaps_like_write_png_and_zooms_the_crop() {
    let img = image(40, 24, |x, y| [x as f32 / 20.0, y as f32 / 30.0, 0.3]);
    let png = tmp("tonemap.png");
    for exposure in [0.0, 1.0] {
        film::write_png(&img, &png, exposure).unwrap();
        let written = image::open(&png).unwrap().to_rgb8();
        let crop = CropRect { x: 4, y: 4, size: 8 };
        let fig = side_by_side(&[("x", &img)], &[crop], exposure).unwrap();
        let top = MARGIN + LABEL_HEIGHT;
        for (x, y) in [(0, 0), (3, 2), (39, 23), (20, 3)] {
            assert_eq!(fig.get_pixel(MARGIN + x, top + y), written.get_pixel(x, y), "{x},{y}");
        }
        // The tile is 40 wide (5× zoom, nearest neighbour): tile pixel (12, 17) shows (6, 7).
        let crops_top = top + 24 + GAP;
        assert_eq!(fig.get_pixel(MARGIN + 12, crops_top + 17), written.get_pixel(6, 7));
        assert_eq!(fig.get_pixel(MARGIN + 14, crops_top + 19), written.get_pixel(6, 7));
        assert_eq!(fig.get_pixel(MARGIN + 15, crops_top + 20), written.get_pixel(7, 8));
    }
}

#[test]
fn figure_draws_labels() {
    let img = image(96, 32, |_, _| GREY);
    let fig = side_by_side(&[("reference", &img), ("", &img)], &[], 0.0).unwrap();
    let band = |cx: u32| {
        (MARGIN..MARGIN + LABEL_HEIGHT)
            .flat_map(|y| (cx..cx + 96).map(move |x| (x, y)))
            .map(|(x, y)| fig.get_pixel(x, y).0)
            .collect::<Vec<_>>()
    };
    let labelled = band(MARGIN);
    let dark = labelled.iter().filter(|p| p.iter().all(|&c| c < 100)).count();
    let grey = labelled.iter().filter(|p| p.iter().all(|&c| c > 100 && c < 230)).count();
    assert!(dark > 40, "only {dark} dark pixels in the label band: no text?");
    assert!(grey > 5, "no antialiased edge pixels: {grey}");
    // The column without a label keeps a white band.
    assert!(band(MARGIN + 96 + MARGIN).iter().all(|p| *p == [255; 3]));
}

#[test]
fn figure_rejects_bad_input() {
    let a = image(64, 48, |_, _| GREY);
    let b = image(48, 64, |_, _| GREY);
    assert!(side_by_side(&[], &[], 0.0).is_err());
    assert!(side_by_side(&[("a", &a), ("b", &b)], &[], 0.0).is_err());
    let outside = CropRect { x: 56, y: 0, size: 16 };
    assert!(side_by_side(&[("a", &a)], &[outside], 0.0).is_err());
    let nine = [CropRect { x: 0, y: 0, size: 4 }; 9];
    assert!(side_by_side(&[("a", &a)], &nine, 0.0).is_err());
}

#[test]
fn auto_crops_are_deterministic_disjoint_and_find_detail() {
    // A flat image with a checkerboard patch at (80..100, 30..50).
    let patch = CropRect { x: 80, y: 30, size: 20 };
    let img = image(128, 128, |x, y| {
        let inside = (80..100).contains(&x) && (30..50).contains(&y);
        if inside && (x / 2 + y / 2) % 2 == 0 {
            [2.0; 3]
        } else {
            [0.5; 3]
        }
    });
    let crops = auto_crops(&img, 3);
    assert_eq!(crops, auto_crops(&img, 3));
    assert_eq!(crops.len(), 3);
    assert!(crops[0].overlaps(&patch), "{crops:?}");
    for (i, a) in crops.iter().enumerate() {
        assert_eq!(a.size, 16);
        assert!(a.x + a.size <= 128 && a.y + a.size <= 128, "{a:?}");
        for b in &crops[i + 1..] {
            assert!(!a.overlaps(b), "{a:?} overlaps {b:?}");
        }
    }
    // Flat image: still n disjoint crops, the same every time.
    let flat = image(64, 40, |_, _| GREY);
    let crops = auto_crops(&flat, 5);
    assert_eq!(crops.len(), 5);
    assert_eq!(crops, auto_crops(&flat, 5));
    for (i, a) in crops.iter().enumerate() {
        for b in &crops[i + 1..] {
            assert!(!a.overlaps(b), "{a:?} overlaps {b:?}");
        }
    }
    // And they go into a figure as they are (saved for looking at).
    side_by_side(&[("flat", &flat)], &crops, 0.0).unwrap();
    let crops = auto_crops(&img, 3);
    let noisy = image(128, 128, |x, y| {
        img.rgb[(y * 128 + x) as usize].map(|c| c * (0.6 + 0.8 * (((x * 7 + y * 13) % 5) as f32 / 4.0)))
    });
    let fig = side_by_side(&[("reference", &img), ("noisy ×", &noisy)], &crops, -1.0).unwrap();
    fig.save(tmp("figure.png")).unwrap();
}

// ---- plot ----

fn series() -> Vec<Series> {
    let pts = |c: f64, speed: f64| {
        (0..6)
            .map(|i| {
                let spp = 1u32 << i;
                (spp, spp as f64 * speed, c / spp as f64)
            })
            .collect()
    };
    vec![
        Series { label: "uniform".into(), points: pts(0.8, 0.01) },
        Series { label: "guided".into(), points: pts(0.2, 0.013) },
    ]
}

#[test]
fn convergence_plot_writes_a_png_of_the_expected_size_with_content() {
    let path = tmp("convergence.png");
    let _ = std::fs::remove_file(&path);
    convergence_plot(&path, &series()).unwrap();
    let png = image::open(&path).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), PLOT_SIZE);
    let first = *png.get_pixel(0, 0);
    assert!(png.pixels().any(|p| *p != first), "the plot is one colour");
    // The first two series' line colours are there.
    for colour in [[31, 119, 180], [255, 127, 14]] {
        let n = png.pixels().filter(|p| p.0 == colour).count();
        assert!(n > 100, "colour {colour:?} drawn on {n} pixels only");
    }
    // Text (axis labels, titles, legend) is dark grey to black.
    let dark = png.pixels().filter(|p| p.0.iter().all(|&c| c < 60)).count();
    assert!(dark > 1000, "{dark} dark pixels");
    // One point alone still gets axes around it.
    let one = Series { label: "one".into(), points: vec![(4, 0.1, 0.05)] };
    assert_eq!(convergence_image(&[one]).unwrap().dimensions(), PLOT_SIZE);
}

#[test]
fn convergence_plot_rejects_points_off_log_axes() {
    assert!(convergence_image(&[]).is_err());
    let mut s = series();
    s[1].points[2].2 = 0.0;
    let err = convergence_image(&s).unwrap_err().to_string();
    assert!(err.contains("guided") && err.contains("point 2"), "{err}");
    let mut s = series();
    s[0].points[0].1 = f64::NAN;
    assert!(convergence_image(&s).is_err());
}

// ---- trace and profile ----

fn passes(list: &[(&str, f64)]) -> Vec<PassTime> {
    list.iter().map(|&(name, ms)| PassTime { name: name.into(), ms }).collect()
}

#[test]
fn chrome_trace_lays_passes_end_to_end() {
    let given = passes(&[
        ("camera", 0.5),
        ("extend", 1.25),
        ("shade", 0.333_333_3),
        ("camera", 0.5),
        ("extend", 1.0),
        ("shade", 0.000_4),
    ]);
    let path = tmp("trace.json");
    write_chrome_trace(&path, &given).unwrap();
    let parsed: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(parsed, chrome_trace(&given).unwrap());
    let events = parsed["traceEvents"].as_array().unwrap();
    let complete: Vec<_> = events.iter().filter(|e| e["ph"] == "X").collect();
    assert_eq!(complete.len(), given.len());
    assert_eq!(events.len(), given.len() + 2, "only the two metadata events beside");
    let mut end = 0.0;
    for (i, (e, p)) in complete.iter().zip(&given).enumerate() {
        assert_eq!(e["name"], p.name.as_str());
        assert_eq!((e["pid"].as_i64(), e["tid"].as_i64()), (Some(1), Some(1)));
        assert_eq!(e["cat"], "gpu");
        let (ts, dur) = (e["ts"].as_f64().unwrap(), e["dur"].as_f64().unwrap());
        assert!(close(dur, p.ms * 1000.0, 1e-3), "{i}: {dur} µs for {} ms", p.ms);
        assert!(ts >= end - 1e-9, "{i} starts at {ts}, before the previous end {end}");
        assert!(close(ts, end, 1e-6), "{i}: a gap before {ts}");
        end = ts + dur;
        assert_eq!(e["args"]["iteration"], if i < 3 { 0 } else { 1 });
    }
    assert!(close(end, 3_583.733_3, 1e-3), "{end}");
    assert!(chrome_trace(&passes(&[("a", -1.0)])).is_err());
    assert!(chrome_trace(&passes(&[("a", 1.0), ("b", f64::NAN)])).is_err());
    assert_eq!(chrome_trace(&[]).unwrap()["traceEvents"].as_array().unwrap().len(), 2);
}

#[test]
fn pass_table_has_medians_totals_and_shares() {
    let given = passes(&[("a", 1.0), ("b", 4.0), ("a", 3.0), ("c", 4.0), ("b", 6.0), ("a", 2.0)]);
    let s = pass_summary(&given);
    let names: Vec<_> = s.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["a", "b", "c"]);
    assert_eq!(s.iter().map(|s| s.count).collect::<Vec<_>>(), [3, 2, 1]);
    assert_eq!(s.iter().map(|s| s.median_ms).collect::<Vec<_>>(), [2.0, 5.0, 4.0]);
    assert_eq!(s.iter().map(|s| s.total_ms).collect::<Vec<_>>(), [6.0, 10.0, 4.0]);
    let shares: Vec<_> = s.iter().map(|s| s.share_percent).collect();
    assert!(close(shares[0], 30.0, 1e-9) && close(shares[1], 50.0, 1e-9) && close(shares[2], 20.0, 1e-9));
    assert_eq!(
        pass_table(&given),
        "| pass | count | median ms | total ms | share % |\n\
         |---|---:|---:|---:|---:|\n\
         | a | 3 | 2.000 | 6.000 | 30.0 |\n\
         | b | 2 | 5.000 | 10.000 | 50.0 |\n\
         | c | 1 | 4.000 | 4.000 | 20.0 |\n"
    );
    assert_eq!(pass_table(&[]).lines().count(), 2);
}
