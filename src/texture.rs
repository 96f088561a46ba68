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
    let mut c = Vec4::new(w[0] as f32, w[1] as f32, w[2] as f32, w[3] as f32) / 255.0;
    if t.flags & TEXTURE_SRGB != 0 {
        c = Vec4::new(srgb_to_linear(c.x), srgb_to_linear(c.y), srgb_to_linear(c.z), c.w);
    }
    c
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
