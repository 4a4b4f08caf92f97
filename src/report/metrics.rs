//! Error of an image against a reference, over all pixels and channels (linear RGB):
//!
//! - `mse   = mean((img - ref)^2)`, `rmse = sqrt(mse)`
//! - `relmse = mean((img - ref)^2 / (ref^2 + ε))` with ε = [`RELMSE_EPSILON`] = 0.01: the
//!   relative MSE of the Monte-Carlo denoising literature (e.g. Rousselle, Knaus & Zwicker 2011),
//!   with the small ε that keeps black pixels from dividing by zero; 0.01 is the value of the
//!   shared Cornell reference's README and of the peer figures (PEERS.md), so all agree
//! - `mae   = mean(|img - ref|)`
//!
//! Sums are f64 over values converted exactly from f32: for N = 512²·3 terms the summation
//! error is below N·2⁻⁵³ ≈ 1e-10 relative, far under any difference these figures show.

use crate::{Error, Result};

/// ε in the relMSE denominator `ref² + ε`.
pub const RELMSE_EPSILON: f64 = 0.01;

/// The error of one image against the reference (see the module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorMetrics {
    pub mse: f64,
    pub rmse: f64,
    pub relmse: f64,
    pub mae: f64,
}

/// Error of `img` against `reference` (same pixel order and count). A non-finite image value
/// makes the figures non-finite rather than being skipped: it is an error of the renderer.
pub fn error_metrics(img: &[[f32; 3]], reference: &[[f32; 3]]) -> Result<ErrorMetrics> {
    if img.len() != reference.len() {
        return Err(Error::new(format!(
            "image has {} pixels but the reference has {}",
            img.len(),
            reference.len()
        )));
    }
    if img.is_empty() {
        return Err(Error::new("cannot compare empty images"));
    }
    let (mut se, mut rel, mut ae) = (0.0f64, 0.0f64, 0.0f64);
    for (p, r) in img.iter().zip(reference) {
        for c in 0..3 {
            let (x, y) = (p[c] as f64, r[c] as f64);
            let d = x - y;
            se += d * d;
            rel += d * d / (y * y + RELMSE_EPSILON);
            ae += d.abs();
        }
    }
    let n = 3.0 * img.len() as f64;
    let mse = se / n;
    Ok(ErrorMetrics {
        mse,
        rmse: mse.sqrt(),
        relmse: rel / n,
        mae: ae / n,
    })
}
