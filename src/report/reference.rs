//! Reference images for `luch converge`: linear float RGB as OpenEXR (`.exr`, luch's own
//! `render --out ref.exr` or Mitsuba's) or PFM (`.pfm`, little- or big-endian float32, bottom row
//! first, see `crate::io::pfm`). 8-bit formats (PNG) are refused: they hold tone-mapped sRGB, not
//! radiance, and comparing against them would measure the tone curve, not the noise.

use crate::{Error, Result};
use std::path::Path;

/// A linear RGB float image, row 0 = top.
#[derive(Clone, Debug, PartialEq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<[f32; 3]>,
}

/// Load a reference image (`.exr` or `.pfm`), refusing other formats and non-finite values.
pub fn load_reference(path: &Path) -> Result<RgbImage> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let (width, height, pixels) = match ext.as_str() {
        "exr" => crate::film::read_image(path)?,
        "pfm" => crate::io::pfm::read_pfm(path)?,
        _ => {
            return Err(Error::new(format!(
            "{}: unsupported reference format '{}' (expected a linear float image: .exr or .pfm)",
            path.display(),
            if ext.is_empty() { "no extension" } else { &ext }
        )))
        }
    };
    let bad = pixels.iter().flatten().filter(|v| !v.is_finite()).count();
    if bad > 0 {
        return Err(Error::new(format!(
            "{}: reference has {bad} non-finite values (NaN or infinity)",
            path.display()
        )));
    }
    Ok(RgbImage {
        width,
        height,
        pixels,
    })
}

impl RgbImage {
    /// Check that this reference (read from `path`) has the size `width × height` of the image
    /// it is compared with; the error names both sizes.
    pub fn check_size(&self, path: &Path, width: u32, height: u32) -> Result<()> {
        if (self.width, self.height) != (width, height) {
            return Err(Error::new(format!(
                "{}: reference is {}x{} but the render is {width}x{height} (render the reference at this size, or give converge --width/--height)",
                path.display(),
                self.width,
                self.height
            )));
        }
        Ok(())
    }
}
