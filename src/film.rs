//! The film: a linear RGB image, written as linear f32 EXR (the data) and as a tonemapped sRGB PNG
//! (for looking at). Plain data below `render` and `eval`, so that measuring images needs neither
//! a renderer nor Vulkan.

use std::path::{Path, PathBuf};

use anyhow::{bail, Context as _, Result};

/// A linear RGB image, row-major from the top-left.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
}

/// `x.exr` → `x.png`, beside it.
pub fn png_beside(exr: &Path) -> PathBuf {
    exr.with_extension("png")
}

/// Fails when the render could not be written to `exr` (and its PNG beside it), before the render
/// is spent: a name the PNG would overwrite or another format's (`.jpg`, `.hdr`: the file would
/// hold OpenEXR under a name that says otherwise), a folder, a folder that does not exist or takes
/// no files. A name without an extension is written as it is.
pub fn check_output(exr: &Path) -> Result<()> {
    if exr.extension().is_some_and(|e| !e.eq_ignore_ascii_case("exr")) {
        bail!(
            "--out {}: names the OpenEXR file (linear f32), and the PNG is written beside it: name it .exr",
            exr.display()
        );
    }
    if exr.is_dir() {
        bail!("--out {}: is a folder; --out names the OpenEXR file to write", exr.display());
    }
    let dir = exr.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        bail!("--out {}: the folder {} does not exist", exr.display(), dir.display());
    }
    // Permissions alone do not say (root, read-only mounts): a file made and removed does.
    let probe = dir.join(format!(".shadowguide-write-check-{}", std::process::id()));
    std::fs::File::create(&probe)
        .with_context(|| format!("--out {}: cannot write files in {}", exr.display(), dir.display()))?;
    std::fs::remove_file(&probe).ok();
    Ok(())
}

/// Fails, naming the pixel, when the image holds NaN or infinity: never write a silently wrong file.
pub fn check_finite(image: &Image) -> Result<()> {
    if let Some(i) = image.rgb.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        let (x, y) = (i as u32 % image.width, i as u32 / image.width);
        bail!("the render produced a non-finite value at pixel ({x}, {y}): {:?}", image.rgb[i]);
    }
    Ok(())
}

pub fn write_exr(image: &Image, path: &Path) -> Result<()> {
    let w = image.width as usize;
    exr::prelude::write_rgb_file(path, w, image.height as usize, |x, y| {
        let p = image.rgb[y * w + x];
        (p[0], p[1], p[2])
    })
    .with_context(|| format!("writing {}", path.display()))
}

/// The sRGB transfer curve of a clamped linear value, as an 8-bit code.
pub fn srgb_encode(linear: f32) -> u8 {
    let c = linear.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
    (s * 255.0 + 0.5) as u8
}

/// Exposure, then a clamp and the sRGB transfer curve: what you see is the EXR's values up to 1.
pub fn write_png(image: &Image, path: &Path, exposure: f32) -> Result<()> {
    let scale = 2f32.powf(exposure);
    let bytes: Vec<u8> = image.rgb.iter().flat_map(|p| p.map(|c| srgb_encode(c * scale))).collect();
    image::save_buffer(path, &bytes, image.width, image.height, image::ExtendedColorType::Rgb8)
        .with_context(|| format!("writing {}", path.display()))
}

/// Reads an EXR's RGB channels back (for tests and references).
pub fn read_exr(path: &Path) -> Result<Image> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res: exr::math::Vec2<usize>, _| (res.width(), res.height(), vec![[0f32; 3]; res.width() * res.height()]),
        |(w, _, px): &mut (usize, usize, Vec<[f32; 3]>),
         pos: exr::math::Vec2<usize>,
         (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = [r, g, b];
        },
    )
    .with_context(|| format!("reading {}", path.display()))?;
    let (w, h, rgb) = img.layer_data.channel_data.pixels;
    Ok(Image { width: w as u32, height: h as u32, rgb })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_output_that_could_not_be_written_fails_before_the_render() {
        let dir = std::env::temp_dir().join(format!("shadowguide-check-output-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let fails = |path: &Path, why: &str| {
            let e = check_output(path).expect_err(&path.display().to_string()).to_string();
            assert!(e.contains(why), "{e}");
        };
        fails(&dir.join("render.png"), "name it .exr");
        fails(&dir.join("render.jpg"), "name it .exr");
        fails(&dir.join("render.hdr"), "name it .exr");
        fails(&dir, "is a folder");
        fails(&dir.join("missing").join("render.exr"), "does not exist");
        check_output(&dir.join("render.exr")).unwrap();
        check_output(&dir.join("render.EXR")).unwrap();
        check_output(&dir.join("render")).unwrap();
        // The probe file is gone, and nothing else was made.
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        std::fs::remove_dir(&dir).unwrap();
    }
}
