//! textured: texture sampling (repeat, mirror, clamp, nearest, sRGB, textured emission).

use glam::Vec3;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::ImageEncoder as _;

use super::parts::*;
use crate::scene::gltf_writer::*;

/// `img` as PNG bytes. Compression and filter are fixed so that the bytes (and the committed
/// file) depend only on the pixels and the pinned encoder.
fn png(img: &image::RgbImage) -> Vec<u8> {
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::NoFilter)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .expect("encoding a PNG into memory cannot fail");
    bytes
}

/// 64 × 64 checkerboard of 8-pixel squares, off-white and sRGB 128 (linear 0.216, so a missing
/// sRGB decode shows as a too-bright floor), with a terracotta line along two edges that marks
/// where each repetition of the tile begins.
fn checker_png() -> Vec<u8> {
    png(&image::RgbImage::from_fn(64, 64, |x, y| {
        if x == 0 || y == 0 {
            image::Rgb([190, 80, 50])
        } else if (x / 8 + y / 8) % 2 == 0 {
            image::Rgb([235, 232, 225])
        } else {
            image::Rgb([128, 128, 128])
        }
    }))
}

/// 8 × 8 pixel art for nearest filtering: a dark blue frame (which CLAMP_TO_EDGE smears past
/// the picture's edge) around diagonal bands of three colours.
fn pixel_art_png() -> Vec<u8> {
    let bands = [[230, 60, 40], [250, 200, 40], [40, 170, 90]];
    png(&image::RgbImage::from_fn(8, 8, |x, y| {
        if x == 0 || y == 0 || x == 7 || y == 7 {
            image::Rgb([20, 40, 120])
        } else {
            image::Rgb(bands[((x + y) % 3) as usize])
        }
    }))
}

/// 32 × 32 emission pattern for a light panel: 4 × 4 cells of warm-to-cool light with dark
/// gaps, like a diffuser grid, so the panel's emission varies across it.
fn panel_png() -> Vec<u8> {
    png(&image::RgbImage::from_fn(32, 32, |x, y| {
        if x % 8 == 0 || y % 8 == 0 {
            image::Rgb([10, 10, 10])
        } else {
            image::Rgb([255, (200 + x) as u8, (140 + 3 * y) as u8])
        }
    }))
}

/// A room open towards the camera, like the Cornell box: a checkerboard floor (REPEAT, six
/// tiles per side, linear filtering), a pixel-art poster (NEAREST, CLAMP_TO_EDGE, texture
/// coordinates reaching past the picture), a checkered box, and on the ceiling an area light
/// whose emission is emissiveFactor × strength × an emissive texture. Tests texture
/// sampling, sRGB decoding, wrap modes and textured emission.
pub(super) fn textured() -> GltfBuilder {
    let mut b = GltfBuilder::new();
    let checker = b.add_texture_png(&checker_png(), SamplerDesc::default());
    let pixel_art = b.add_texture_png(
        &pixel_art_png(),
        SamplerDesc { nearest: true, wrap_s: SamplerDesc::CLAMP_TO_EDGE, wrap_t: SamplerDesc::CLAMP_TO_EDGE },
    );
    let panel = b.add_texture_png(
        &panel_png(),
        SamplerDesc { nearest: false, wrap_s: SamplerDesc::CLAMP_TO_EDGE, wrap_t: SamplerDesc::CLAMP_TO_EDGE },
    );
    let floor_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(checker),
        roughness: 0.8,
        ..MaterialDesc::diffuse("checker floor", [1.0, 1.0, 1.0])
    });
    let box_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(checker),
        ..MaterialDesc::diffuse("checker box", [0.9, 0.95, 1.0])
    });
    let poster_material = b.add_material(&MaterialDesc {
        base_color_texture: Some(pixel_art),
        ..MaterialDesc::diffuse("poster", [1.0, 1.0, 1.0])
    });
    let white = b.add_material(&MaterialDesc::diffuse("white", [0.73, 0.72, 0.7]));
    let red = b.add_material(&MaterialDesc::diffuse("red", [0.6, 0.08, 0.06]));
    let green = b.add_material(&MaterialDesc::diffuse("green", [0.12, 0.45, 0.1]));
    let panel_material = b.add_material(&MaterialDesc {
        emissive_texture: Some(panel),
        ..MaterialDesc::emitter("light panel", [1.0, 0.95, 0.9], 8.0)
    });

    let v = Vec3::new;
    let [right, left, ceiling, floor, _front, back] = MeshData::room(v(-3.0, 0.0, -3.0), v(3.0, 3.0, 3.0));
    let floor = floor.with_uv_transform([6.0, 6.0], [0.0, 0.0]);
    let mut whites = ceiling.without_uvs();
    whites.append(&back.without_uvs());
    // 2.4 × 1.6 m on the back wall, 1 cm in front; texture coordinates from -0.25 to 1.25.
    let poster = MeshData::quad([v(-1.2, 0.8, -2.99), v(1.2, 0.8, -2.99), v(1.2, 2.4, -2.99), v(-1.2, 2.4, -2.99)])
        .with_uv_transform([1.5, 1.5], [-0.25, -0.25]);
    let cube = MeshData::cuboid(v(0.6, 0.0, -0.4), v(1.6, 1.0, 0.6));
    let part = |data, material| PrimitiveDesc { data, material: Some(material), topology: Topology::Triangles };
    let room = b.add_mesh(
        "room",
        &[
            part(&floor, floor_material),
            part(&whites, white),
            part(&left.without_uvs(), red),
            part(&right.without_uvs(), green),
            part(&poster, poster_material),
            part(&cube, box_material),
        ],
    );
    add_mesh_node(&mut b, "room", room);
    // 1.6 m square just below the ceiling, facing down, with texture coordinates over it.
    let (lo, hi, y) = (-0.8, 0.8, 2.99);
    let light = MeshData::quad([v(lo, y, lo), v(hi, y, lo), v(hi, y, hi), v(lo, y, hi)]);
    let light_mesh = b.add_simple_mesh("light panel", &light, Some(panel_material));
    add_mesh_node(&mut b, "light panel", light_mesh);
    add_look_at_camera(&mut b, "main", v(0.0, 1.5, 7.5), v(0.0, 1.3, 0.0), 0.75);
    b
}
