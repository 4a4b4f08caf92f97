//! The film: per-pixel sums of samples (f64), owned tile by tile so that workers write
//! disjoint pixels without locks, and PNG (sRGB 8-bit) / EXR (linear float) output.

use crate::{Error, Result};
use std::path::Path;

/// Per-pixel sums of a tile: Σ L and Σ L² per channel, in f64.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PixelSums {
    pub sum: [f64; 3],
    pub sum_sq: [f64; 3],
}

/// One tile: the film pixels it owns (row-major inside the tile) and their sums.
#[derive(Clone, Debug)]
pub struct Tile {
    pub pixels: Vec<u32>,
    pub sums: Vec<PixelSums>,
}

/// Sums of every pixel's samples, split into tiles of `tile × tile` pixels.
#[derive(Clone, Debug)]
pub struct Film {
    pub width: u32,
    pub height: u32,
    pub tiles: Vec<Tile>,
    /// Samples per pixel accumulated so far.
    pub spp: u32,
}

/// The shape (width, height) of a ray tile, width × height = LANES (4 × 4 at 16 lanes, 4 × 2
/// at 8): rays traced in [`tile_pixels`] order of this shape fill each LANES group of a queue
/// with one compact tile, coherent for packet traversal (the AOV pass, `luch bench`).
pub fn tile_shape() -> (u32, u32) {
    let w = 4u32;
    (w, (luch_kernels::simd::LANES as u32 / w).max(1))
}

/// The pixel indices (y·width + x) of each tw×th tile of a width×height image, tiles in row
/// order, pixels in row order inside each (edge tiles clipped).
pub fn tile_pixels(width: u32, height: u32, tw: u32, th: u32) -> impl Iterator<Item = Vec<u32>> {
    let (tw, th) = (tw.max(1), th.max(1));
    (0..height).step_by(th as usize).flat_map(move |ty| {
        (0..width).step_by(tw as usize).map(move |tx| {
            let mut pixels = Vec::with_capacity((tw * th) as usize);
            for y in ty..(ty + th).min(height) {
                for x in tx..(tx + tw).min(width) {
                    pixels.push(y * width + x);
                }
            }
            pixels
        })
    })
}

impl Film {
    pub fn new(width: u32, height: u32, tile: u32) -> Self {
        let tile = tile.max(1);
        let tiles = tile_pixels(width, height, tile, tile)
            .map(|pixels| {
                let sums = vec![PixelSums::default(); pixels.len()];
                Tile { pixels, sums }
            })
            .collect();
        Self {
            width,
            height,
            tiles,
            spp: 0,
        }
    }

    /// Per-pixel sums in image order (row 0 = top).
    pub fn sums(&self) -> Vec<PixelSums> {
        let mut out = vec![PixelSums::default(); (self.width * self.height) as usize];
        for t in &self.tiles {
            for (&p, s) in t.pixels.iter().zip(&t.sums) {
                out[p as usize] = *s;
            }
        }
        out
    }

    /// The mean of each pixel's samples (the image), linear RGB.
    pub fn mean(&self) -> Vec<[f32; 3]> {
        let n = self.spp.max(1) as f64;
        self.sums()
            .iter()
            .map(|s| s.sum.map(|x| (x / n) as f32))
            .collect()
    }

    /// Per-pixel variance of the mean, from the sample variance: (Σx² − (Σx)²/n) / (n(n−1)).
    pub fn variance_of_mean(&self) -> Vec<[f64; 3]> {
        let n = self.spp as f64;
        self.sums()
            .iter()
            .map(|s| {
                let mut v = [0.0; 3];
                if n > 1.0 {
                    for (c, vc) in v.iter_mut().enumerate() {
                        let var = (s.sum_sq[c] - s.sum[c] * s.sum[c] / n).max(0.0) / (n - 1.0);
                        *vc = var / n;
                    }
                }
                v
            })
            .collect()
    }

    /// Write the current image; the format follows the extension (.png, .exr).
    pub fn write(&self, path: &Path) -> Result<()> {
        write_image(path, self.width, self.height, &self.mean())
    }

    /// [`Film::write`] with a PNG encoded by `tonemap`.
    pub fn write_toned(&self, path: &Path, tonemap: ToneMap) -> Result<()> {
        write_image_toned(path, self.width, self.height, &self.mean(), tonemap)
    }
}

/// The sRGB transfer curve (IEC 61966-2-1) of a linear value, clamped to [0, 1].
pub fn srgb_encode(x: f32) -> f32 {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// How a PNG encodes the linear image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ToneMap {
    /// Clamp to [0, 1], the sRGB curve, round (the default).
    #[default]
    Srgb,
    /// Kensler's Pixar card: c += 14/241, byte = (int)(255·c/(c + 1)) (Reinhard with a black
    /// lift that maps 0 to 14, truncated, no gamma).
    KenslerPixar,
}

/// The Pixar card's byte of a linear value (pixar_card.md "Output and tone mapping"), in the
/// card's f32: 0 → 14, large → 254; NaN → 14, as 0.
pub fn tonemap_kensler_pixar(c: f32) -> u8 {
    let c = if c.is_finite() { c.max(0.0) } else { 0.0 } + 14.0 / 241.0;
    (255.0 * c / (c + 1.0)) as u8
}

/// [`write_image`], with a PNG encoded by `tonemap` (EXR stays linear).
pub fn write_image_toned(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tonemap: ToneMap,
) -> Result<()> {
    let png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if tonemap == ToneMap::Srgb || !png {
        return write_image(path, width, height, rgb);
    }
    let bytes: Vec<u8> = rgb
        .iter()
        .flat_map(|p| p.map(tonemap_kensler_pixar))
        .collect();
    let img = image::RgbImage::from_raw(width, height, bytes)
        .ok_or_else(|| Error::new("image buffer has the wrong size"))?;
    encode_and_write(path, |c| img.write_to(c, image::ImageFormat::Png))
}

/// Write linear RGB pixels (row 0 = top): `.png` as 8-bit sRGB, `.exr` as linear f32.
pub fn write_image(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "png" => {
            let bytes: Vec<u8> = rgb
                .iter()
                .flat_map(|p| p.map(|c| (srgb_encode(c) * 255.0 + 0.5) as u8))
                .collect();
            let img = image::RgbImage::from_raw(width, height, bytes)
                .ok_or_else(|| Error::new("image buffer has the wrong size"))?;
            encode_and_write(path, |c| img.write_to(c, image::ImageFormat::Png))
        }
        "exr" => {
            let floats: Vec<f32> = rgb.iter().flat_map(|p| *p).collect();
            let img = image::Rgb32FImage::from_raw(width, height, floats)
                .ok_or_else(|| Error::new("image buffer has the wrong size"))?;
            encode_and_write(path, |c| img.write_to(c, image::ImageFormat::OpenExr))
        }
        _ => Err(Error::new(format!(
            "{}: unknown image format '{ext}' (expected .png or .exr)",
            path.display()
        ))),
    }
}

/// Encode an image in memory with `encode`, then write the bytes atomically
/// ([`crate::io::output`]): the file is complete or untouched, and every write error counts
/// (the `image` crate's own `save` drops its buffered writer unflushed, so a small PNG on a
/// full disk used to "succeed").
pub fn encode_and_write(
    path: &Path,
    encode: impl FnOnce(&mut std::io::Cursor<Vec<u8>>) -> image::ImageResult<()>,
) -> Result<()> {
    let mut c = std::io::Cursor::new(Vec::new());
    encode(&mut c)
        .map_err(|e| Error::new(format!("{}: cannot encode image: {e}", path.display())))?;
    crate::io::output::write_atomic(path, "image", c.get_ref())
}

/// Read an image as linear RGB f32 (EXR values as stored): (width, height, pixels).
pub fn read_image(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let fail = |e: &dyn std::fmt::Display| {
        Error::new(format!("{}: cannot read image: {e}", path.display()))
    };
    let bytes = crate::io::input::read_input(path, crate::io::input::MAX_IMAGE_BYTES)
        .map_err(|e| fail(&e))?;
    let format = image::ImageFormat::from_path(path).map_err(|e| fail(&e))?;
    let img = image::load_from_memory_with_format(&bytes, format)
        .map_err(|e| fail(&e))?
        .into_rgb32f();
    let (w, h) = img.dimensions();
    let px = img.pixels().map(|p| p.0).collect();
    Ok((w, h, px))
}
