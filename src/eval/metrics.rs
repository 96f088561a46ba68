//! Image error metrics against a reference: relMSE, MAPE and MSE, averaged over pixels and the
//! three RGB channels, in f64, and the flux bias (what a biased estimator such as the path space
//! filter gains or loses in all).
//!
//! The `1e-2` in the denominators keeps black reference pixels from dominating (the convention of
//! the many-light literature). Every function fails on a size mismatch, on empty images and on a
//! non-finite value (naming the pixel), rather than returning NaN.

use anyhow::{bail, ensure, Result};

/// Added to the denominators of `rel_mse` (to `r²`) and `mape` (to `|r|`).
pub const EPSILON: f64 = 1e-2;

/// Mean over pixels and channels of `(x − r)² / (r² + 1e-2)`.
pub fn rel_mse(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<f64> {
    mean_of(img, reference, |x, r| (x - r) * (x - r) / (r * r + EPSILON))
}

/// Mean over pixels and channels of `|x − r| / (|r| + 1e-2)`.
pub fn mape(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<f64> {
    mean_of(img, reference, |x, r| (x - r).abs() / (r.abs() + EPSILON))
}

/// Mean over pixels and channels of `(x − r)²`.
pub fn mse(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<f64> {
    mean_of(img, reference, |x, r| (x - r) * (x - r))
}

/// The image's total over the reference's, minus one (0 when the reference is black).
pub fn flux_bias(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<f64> {
    let total = mean_of(img, reference, |x, _| x)?;
    let reference_total = mean_of(img, reference, |_, r| r)?;
    Ok(if reference_total > 0.0 { total / reference_total - 1.0 } else { 0.0 })
}

/// Every metric of one image against its reference.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Metrics {
    pub rel_mse: f64,
    pub mape: f64,
    pub mse: f64,
    pub flux_bias: f64,
}

impl Metrics {
    pub fn of(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<Self> {
        Ok(Self {
            rel_mse: rel_mse(img, reference)?,
            mape: mape(img, reference)?,
            mse: mse(img, reference)?,
            flux_bias: flux_bias(img, reference)?,
        })
    }
}

/// Checks the pair, then averages `f(x, r)` over every channel of every pixel.
fn mean_of(img: &[[f32; 3]], reference: &[[f32; 3]], f: impl Fn(f64, f64) -> f64) -> Result<f64> {
    ensure!(
        img.len() == reference.len(),
        "image and reference differ in size: {} pixels against {}",
        img.len(),
        reference.len()
    );
    ensure!(!img.is_empty(), "image and reference are empty");
    check_finite(img, "image")?;
    check_finite(reference, "reference")?;
    let sum: f64 = img
        .iter()
        .zip(reference)
        .flat_map(|(x, r)| (0..3).map(move |c| (x[c] as f64, r[c] as f64)))
        .map(|(x, r)| f(x, r))
        .sum();
    Ok(sum / (3 * img.len()) as f64)
}

fn check_finite(pixels: &[[f32; 3]], what: &str) -> Result<()> {
    if let Some(i) = pixels.iter().position(|p| p.iter().any(|c| !c.is_finite())) {
        bail!("{what} pixel {i} (row-major index) is not finite: {:?}", pixels[i]);
    }
    Ok(())
}
