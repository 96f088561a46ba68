//! The talk-style comparison figure: one column per image (a label, the full image with coloured
//! outlines of the crops, and below it a row of those crops zoomed), and a default crop chooser.
//!
//! Layout, in pixels, on a white background (all constants public; [`FigureLayout`] computes it):
//!
//! ```text
//! MARGIN | column 0 | MARGIN | column 1 | ... | MARGIN        (columns are `column_width` wide)
//! column: LABEL_HEIGHT label band, the image downscaled to `column_width` × `image_height`,
//!         then, if there are crops, GAP and a row of `tile` × `tile` crops separated by GAP.
//! ```
//!
//! `column_width` is the images' width, capped at [`MAX_COLUMN_WIDTH`]; the crops' row fills that
//! width: `tile = (column_width − (n − 1)·GAP) / n`. Tonemapping is `film::write_png`'s
//! (exposure in stops, clamp, sRGB); NaN shows black.

use anyhow::{bail, ensure, Result};
use image::imageops::{self, FilterType};
use image::{Rgb, Rgb32FImage, RgbImage};

use super::font::draw_text_centred;
use crate::film::{srgb_encode, Image};

/// Widest a column gets; wider images are downscaled (box-like triangle filter, in linear RGB).
pub const MAX_COLUMN_WIDTH: u32 = 320;
/// Around the figure and between columns.
pub const MARGIN: u32 = 8;
/// Between the image and the crops' row, and between crops.
pub const GAP: u32 = 4;
/// Height of the band above each column that holds its label.
pub const LABEL_HEIGHT: u32 = 28;
/// Label size in pixels: ascent minus descent (ab_glyph's `PxScale`).
pub const LABEL_PX: f32 = 18.0;
/// Thickness of the crop outlines (drawn inside the outlined rectangle) and tile frames.
pub const OUTLINE: u32 = 2;
pub const BACKGROUND: [u8; 3] = [255, 255, 255];
pub const TEXT_COLOUR: [u8; 3] = [0, 0, 0];
/// Crop `i` is outlined in `CROP_COLOURS[i]` (so at most 8 crops).
pub const CROP_COLOURS: [[u8; 3]; 8] = [
    [230, 25, 75],  // red
    [60, 180, 75],  // green
    [0, 130, 200],  // blue
    [245, 130, 48], // orange
    [145, 30, 180], // purple
    [70, 240, 240], // cyan
    [240, 50, 230], // magenta
    [255, 225, 25], // yellow
];

/// A square region of the full-resolution image: `size × size` pixels from `(x, y)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct CropRect {
    pub x: u32,
    pub y: u32,
    pub size: u32,
}

impl CropRect {
    pub fn overlaps(&self, other: &CropRect) -> bool {
        self.x < other.x + other.size
            && other.x < self.x + self.size
            && self.y < other.y + other.size
            && other.y < self.y + self.size
    }
}

/// Where everything of a figure goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FigureLayout {
    pub columns: u32,
    pub crops: u32,
    /// Full-resolution size of the images.
    pub source: (u32, u32),
    pub column_width: u32,
    pub image_height: u32,
    /// Side of a zoomed crop (0 without crops).
    pub tile: u32,
    /// Size of the whole figure.
    pub width: u32,
    pub height: u32,
}

impl FigureLayout {
    pub fn new(width: u32, height: u32, columns: usize, crops: usize) -> Result<Self> {
        ensure!(columns > 0, "a figure needs at least one column");
        ensure!(width > 0 && height > 0, "the images are empty ({width}×{height})");
        ensure!(
            crops <= CROP_COLOURS.len(),
            "{crops} crops asked for, at most {} have distinct colours",
            CROP_COLOURS.len()
        );
        let column_width = width.min(MAX_COLUMN_WIDTH);
        let image_height = ((height as f64 * column_width as f64 / width as f64).round() as u32).max(1);
        let (crops, columns) = (crops as u32, columns as u32);
        let tile = if crops == 0 {
            0
        } else {
            let free = column_width.saturating_sub((crops - 1) * GAP);
            ensure!(free / crops > 0, "{crops} crops do not fit in a column {column_width} pixels wide");
            free / crops
        };
        let crop_row = if crops == 0 { 0 } else { GAP + tile };
        Ok(Self {
            columns,
            crops,
            source: (width, height),
            column_width,
            image_height,
            tile,
            width: MARGIN + columns * (column_width + MARGIN),
            height: MARGIN + LABEL_HEIGHT + image_height + crop_row + MARGIN,
        })
    }

    /// Left edge of column `i`.
    pub fn column_x(&self, i: u32) -> u32 {
        MARGIN + i * (self.column_width + MARGIN)
    }

    /// Top of the label band.
    pub fn label_top(&self) -> u32 {
        MARGIN
    }

    /// Top of the (downscaled) full image.
    pub fn image_top(&self) -> u32 {
        MARGIN + LABEL_HEIGHT
    }

    /// Top of the crops' row.
    pub fn crops_top(&self) -> u32 {
        self.image_top() + self.image_height + GAP
    }

    /// Left edge of crop tile `j`, relative to its column.
    pub fn tile_x(&self, j: u32) -> u32 {
        j * (self.tile + GAP)
    }

    /// The outline of `crop` on the downscaled image, relative to the image's top-left corner:
    /// inclusive `(x0, y0, x1, y1)`, every source pixel of the crop inside it.
    pub fn outline(&self, crop: &CropRect) -> (u32, u32, u32, u32) {
        let sx = self.column_width as f64 / self.source.0 as f64;
        let sy = self.image_height as f64 / self.source.1 as f64;
        let lo = |v: u32, s: f64, n: u32| ((v as f64 * s).floor() as u32).min(n - 1);
        let hi = |v: u32, s: f64, n: u32| ((v as f64 * s).ceil() as u32).clamp(1, n) - 1;
        (
            lo(crop.x, sx, self.column_width),
            lo(crop.y, sy, self.image_height),
            hi(crop.x + crop.size, sx, self.column_width),
            hi(crop.y + crop.size, sy, self.image_height),
        )
    }
}

/// The comparison figure of `columns` (label, image; all images the same size) with the same
/// `crops` (at most 8, within the images) zoomed under each, at `exposure` stops.
pub fn side_by_side(columns: &[(&str, &Image)], crops: &[CropRect], exposure: f32) -> Result<RgbImage> {
    let Some((_, first)) = columns.first() else {
        bail!("a figure needs at least one column");
    };
    let (w, h) = (first.width, first.height);
    for (label, img) in columns {
        ensure!(
            img.width == w && img.height == h,
            "column {label:?} is {}×{}, the first column is {w}×{h}",
            img.width,
            img.height
        );
        ensure!(img.rgb.len() == (w * h) as usize, "column {label:?} holds {} pixels, not {w}×{h}", img.rgb.len());
    }
    for c in crops {
        ensure!(
            c.size > 0 && c.x + c.size <= w && c.y + c.size <= h,
            "crop {c:?} is empty or not inside the {w}×{h} images"
        );
    }
    let layout = FigureLayout::new(w, h, columns.len(), crops.len())?;
    let scale = 2f32.powf(exposure);
    let tonemap = |p: [f32; 3]| Rgb(p.map(|c| srgb_encode(c * scale)));
    let mut fig = RgbImage::from_pixel(layout.width, layout.height, Rgb(BACKGROUND));

    for (i, (label, img)) in columns.iter().enumerate() {
        let cx = layout.column_x(i as u32);
        draw_text_centred(
            &mut fig,
            label,
            cx as f32 + layout.column_width as f32 / 2.0,
            layout.label_top() as f32 + (LABEL_HEIGHT as f32 - LABEL_PX) / 2.0,
            LABEL_PX,
            TEXT_COLOUR,
        );

        let small = downscale(img, layout.column_width, layout.image_height);
        let top = layout.image_top();
        for (x, y, p) in small.enumerate_pixels() {
            fig.put_pixel(cx + x, top + y, tonemap(p.0));
        }
        for (j, crop) in crops.iter().enumerate() {
            let (x0, y0, x1, y1) = layout.outline(crop);
            frame(&mut fig, cx + x0, top + y0, cx + x1, top + y1, CROP_COLOURS[j]);
        }

        let t = layout.tile;
        for (j, crop) in crops.iter().enumerate() {
            let (tx, ty) = (cx + layout.tile_x(j as u32), layout.crops_top());
            for y in 0..t {
                for x in 0..t {
                    let sx = crop.x + x * crop.size / t;
                    let sy = crop.y + y * crop.size / t;
                    fig.put_pixel(tx + x, ty + y, tonemap(img.rgb[(sy * w + sx) as usize]));
                }
            }
            frame(&mut fig, tx, ty, tx + t - 1, ty + t - 1, CROP_COLOURS[j]);
        }
    }
    Ok(fig)
}

/// The image at `width × height` (a copy at the same size), filtered in linear RGB.
fn downscale(img: &Image, width: u32, height: u32) -> Rgb32FImage {
    let full = Rgb32FImage::from_fn(img.width, img.height, |x, y| Rgb(img.rgb[(y * img.width + x) as usize]));
    if (width, height) == (img.width, img.height) {
        full
    } else {
        imageops::resize(&full, width, height, FilterType::Triangle)
    }
}

/// An `OUTLINE`-thick frame just inside the inclusive rectangle `(x0, y0)–(x1, y1)`.
fn frame(fig: &mut RgbImage, x0: u32, y0: u32, x1: u32, y1: u32, colour: [u8; 3]) {
    for y in y0..=y1 {
        for x in x0..=x1 {
            let edge = x < x0 + OUTLINE || x + OUTLINE > x1 || y < y0 + OUTLINE || y + OUTLINE > y1;
            if edge {
                fig.put_pixel(x, y, Rgb(colour));
            }
        }
    }
}

/// Up to `n` non-overlapping square crops where the reference has the most detail: the largest
/// sums of squared gradient of `ln(1 + luminance)` (so bright lights do not win by brightness
/// alone), chosen greedily, best first, among squares on a grid of a quarter of their side.
/// Their side is an eighth of the image's smaller side (halved until `n` of them fit). Fewer than
/// `n` come back only where no more fit. Deterministic: ties go to the first square in raster
/// order; non-finite pixels count as black.
pub fn auto_crops(reference: &Image, n: usize) -> Vec<CropRect> {
    let (w, h) = (reference.width as usize, reference.height as usize);
    if n == 0 || w == 0 || h == 0 || reference.rgb.len() != w * h {
        return Vec::new();
    }
    let mut size = (w.min(h) / 8).max(1);
    while size > 1 && (w / size) * (h / size) < n {
        size /= 2;
    }
    let lum: Vec<f64> = reference
        .rgb
        .iter()
        .map(|p| {
            let l = 0.2126 * p[0] as f64 + 0.7152 * p[1] as f64 + 0.0722 * p[2] as f64;
            if l.is_finite() {
                l.max(0.0).ln_1p()
            } else {
                0.0
            }
        })
        .collect();
    // Summed-area table of the gradient energy, (w + 1) × (h + 1).
    let mut sat = vec![0f64; (w + 1) * (h + 1)];
    for y in 0..h {
        let mut row = 0.0;
        for x in 0..w {
            let l = lum[y * w + x];
            let dx = if x + 1 < w { lum[y * w + x + 1] - l } else { 0.0 };
            let dy = if y + 1 < h { lum[(y + 1) * w + x] - l } else { 0.0 };
            row += dx * dx + dy * dy;
            sat[(y + 1) * (w + 1) + x + 1] = sat[y * (w + 1) + x + 1] + row;
        }
    }
    let energy = |x: usize, y: usize| {
        let at = |x: usize, y: usize| sat[y * (w + 1) + x];
        at(x + size, y + size) - at(x, y + size) - at(x + size, y) + at(x, y)
    };
    let positions = |extent: usize| {
        let stride = (size / 4).max(1);
        let mut p: Vec<usize> = (0..=extent - size).step_by(stride).collect();
        if *p.last().unwrap() != extent - size {
            p.push(extent - size);
        }
        p
    };
    let (xs, ys) = (positions(w), positions(h));
    let mut candidates: Vec<(CropRect, f64)> = Vec::with_capacity(xs.len() * ys.len());
    for &y in &ys {
        for &x in &xs {
            let rect = CropRect { x: x as u32, y: y as u32, size: size as u32 };
            candidates.push((rect, energy(x, y)));
        }
    }
    let mut chosen: Vec<CropRect> = Vec::with_capacity(n);
    while chosen.len() < n {
        let mut best: Option<(CropRect, f64)> = None;
        for &(rect, e) in &candidates {
            if chosen.iter().any(|c| c.overlaps(&rect)) {
                continue;
            }
            if best.is_none_or(|(_, b)| e > b) {
                best = Some((rect, e));
            }
        }
        match best {
            Some((rect, _)) => chosen.push(rect),
            None => break,
        }
    }
    chosen
}
