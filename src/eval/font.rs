//! The one font of the evaluation figures, and text drawn with it onto an RGB image.
//!
//! Why a committed TrueType file (DejaVu Sans, `assets/fonts/`, with its licence) rather than an
//! embedded bitmap font: `plotters` needs a real font for the convergence plots anyway (its
//! `ab_glyph` backend, the one that needs no system font libraries), so one `include_bytes!` serves
//! both the plots and the comparison figures, with antialiased text at any size, no font table to
//! maintain in code, and nothing looked up on the machine at run time (no fontconfig/freetype).

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};
use image::RgbImage;

/// DejaVu Sans 2.37 (Bitstream Vera licence, see `assets/fonts/LICENSE`).
pub const DEJAVU_SANS: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(DEJAVU_SANS).expect("the embedded DejaVu Sans parses")
}

/// Width in pixels of `text` set at `px` pixels (ascent minus descent).
pub fn text_width(text: &str, px: f32) -> f32 {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(px));
    let mut width = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            width += scaled.kern(p, id);
        }
        width += scaled.h_advance(id);
        prev = Some(id);
    }
    width
}

/// Draws `text` at `px` pixels (ascent minus descent), horizontally centred on `centre_x`, with the top of the
/// line box (the font's ascent) at `top`, blending `colour` over the image by glyph coverage.
/// Whatever falls outside the image is clipped.
pub fn draw_text_centred(img: &mut RgbImage, text: &str, centre_x: f32, top: f32, px: f32, colour: [u8; 3]) {
    let font = font();
    let scaled = font.as_scaled(PxScale::from(px));
    let mut caret = centre_x - text_width(text, px) / 2.0;
    let baseline = top + scaled.ascent();
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            caret += scaled.kern(p, id);
        }
        prev = Some(id);
        let glyph = id.with_scale_and_position(px, point(caret, baseline));
        caret += scaled.h_advance(id);
        let Some(outline) = font.outline_glyph(glyph) else {
            continue; // a space
        };
        let bounds = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let x = bounds.min.x as i64 + gx as i64;
            let y = bounds.min.y as i64 + gy as i64;
            if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
                return;
            }
            let a = coverage.clamp(0.0, 1.0);
            let p = img.get_pixel_mut(x as u32, y as u32);
            for (dst, src) in p.0.iter_mut().zip(colour) {
                *dst = (*dst as f32 * (1.0 - a) + src as f32 * a).round() as u8;
            }
        });
    }
}
