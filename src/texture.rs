//! The Rust twin of `glsl/texture.glsl`: nearest or bilinear, glTF wrap modes, sRGB
//! decoded per texel before filtering, over the same packed texel array.

use glam::{Vec2, Vec4};

use crate::layout::*;

fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// `srgb_to_linear` of each 8-bit value, the same bits: a bilinear lookup decodes twelve channels,
/// and `powf` was a tenth of the twin's time on the textured scene.
static SRGB_DECODED: std::sync::LazyLock<[f32; 256]> =
    std::sync::LazyLock::new(|| std::array::from_fn(|b| srgb_to_linear(b as f32 / 255.0)));

fn wrap(i: i32, size: i32, mode: u32) -> i32 {
    match mode {
        TEXTURE_WRAP_CLAMP => i.clamp(0, size - 1),
        TEXTURE_WRAP_MIRRORED => {
            let period = 2 * size;
            let m = i.rem_euclid(period);
            if m < size {
                m
            } else {
                period - 1 - m
            }
        }
        _ => i.rem_euclid(size),
    }
}

fn texel(t: &GpuTexture, texels: &[u32], x: i32, y: i32) -> Vec4 {
    let x = wrap(x, t.width as i32, (t.flags >> TEXTURE_WRAP_S_SHIFT) & 3);
    let y = wrap(y, t.height as i32, (t.flags >> TEXTURE_WRAP_T_SHIFT) & 3);
    let w = texels[(t.offset + y as u32 * t.width + x as u32) as usize].to_le_bytes();
    let c = Vec4::new(w[0] as f32, w[1] as f32, w[2] as f32, w[3] as f32) / 255.0;
    if t.flags & TEXTURE_SRGB == 0 {
        return c;
    }
    let decoded = &*SRGB_DECODED;
    Vec4::new(decoded[w[0] as usize], decoded[w[1] as usize], decoded[w[2] as usize], c.w)
}

/// The texture `t` at `uv`.
pub fn sample(t: &GpuTexture, texels: &[u32], uv: Vec2) -> Vec4 {
    let p = uv * Vec2::new(t.width as f32, t.height as f32);
    if t.flags & TEXTURE_NEAREST != 0 {
        return texel(t, texels, p.x.floor() as i32, p.y.floor() as i32);
    }
    let p = p - 0.5;
    let f = p - p.floor();
    let (x, y) = (p.x.floor() as i32, p.y.floor() as i32);
    let top = texel(t, texels, x, y).lerp(texel(t, texels, x + 1, y), f.x);
    let bottom = texel(t, texels, x, y + 1).lerp(texel(t, texels, x + 1, y + 1), f.x);
    top.lerp(bottom, f.y)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table is the formula, bit for bit, at every 8-bit value (as the division by 255 gives it).
    #[test]
    fn the_srgb_table_decodes_every_byte_as_the_formula() {
        for b in 0..=255u8 {
            let c = Vec4::splat(b as f32) / 255.0;
            assert_eq!(SRGB_DECODED[b as usize].to_bits(), srgb_to_linear(c.x).to_bits(), "byte {b}");
        }
    }
}
