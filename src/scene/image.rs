//! Image textures: decoding (PNG, JPEG, EXR, HDR through the `image` crate), the stored texels,
//! and a per-scene cache that loads each file once however many materials use it.
//!
//! Storage: 8-bit images keep their bytes (1 byte per channel; grey images one channel, RGB
//! three, an alpha channel dropped) and decode through a 256-entry table at lookup: the exact
//! sRGB EOTF (IEC 61966-2-1, evaluated in f64 and rounded once), or c/255 for `raw` images.
//! 16-bit and float images are stored as linear f32 (16-bit through the same EOTF unless
//! `raw`; float data is linear already). So an 8-bit RGB texel costs 3 bytes, a float one 12.
//! Alpha is ignored here (Mitsuba's `bitmap` ignores it too when it gives a colour).

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::{Arc, LazyLock};

/// sRGB (IEC 61966-2-1) to linear: c/12.92 up to 0.04045, ((c + 0.055)/1.055)^2.4 above.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// `srgb_to_linear(i / 255)` rounded to f32, for each byte value.
pub static SRGB_LUT: LazyLock<[f32; 256]> =
    LazyLock::new(|| std::array::from_fn(|i| srgb_to_linear(i as f64 / 255.0) as f32));

/// `i / 255` rounded to f32 (`raw` 8-bit images).
pub static LINEAR_LUT: LazyLock<[f32; 256]> =
    LazyLock::new(|| std::array::from_fn(|i| (i as f64 / 255.0) as f32));

/// How an image's texels are stored (`channels` values per texel, row-major, row 0 first).
pub enum Texels {
    /// 8-bit values decoded through `lut` (`SRGB_LUT` or `LINEAR_LUT`) at lookup.
    U8 {
        data: Vec<u8>,
        lut: &'static [f32; 256],
    },
    /// Linear values.
    F32(Vec<f32>),
}

/// A decoded image: `width`×`height` texels of 1 (grey) or 3 (RGB) channels.
pub struct Image {
    /// The file it came from (canonical), for messages.
    pub path: PathBuf,
    pub width: u32,
    pub height: u32,
    pub channels: u32,
    /// No sRGB decode (Mitsuba's `raw`).
    pub raw: bool,
    pub texels: Texels,
    /// Mitsuba's `Texture::mean` of a bitmap: the mean over texels of their luminance.
    pub mean: f32,
}

impl fmt::Debug for Image {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "Image({:?}, {}x{}x{}, raw {})",
            self.path, self.width, self.height, self.channels, self.raw
        )
    }
}

/// Mitsuba's `luminance` (linear sRGB primaries, CIE Y).
pub fn luminance(c: [f32; 3]) -> f32 {
    0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]
}

impl Image {
    /// Linear RGB of texel (x, y) (grey images repeat their one channel).
    #[inline(always)]
    pub fn texel(&self, x: u32, y: u32) -> [f32; 3] {
        let c = self.channels as usize;
        let i = (y as usize * self.width as usize + x as usize) * c;
        match &self.texels {
            Texels::U8 { data, lut } => {
                if c == 1 {
                    [lut[data[i] as usize]; 3]
                } else {
                    [
                        lut[data[i] as usize],
                        lut[data[i + 1] as usize],
                        lut[data[i + 2] as usize],
                    ]
                }
            }
            Texels::F32(data) => {
                if c == 1 {
                    [data[i]; 3]
                } else {
                    [data[i], data[i + 1], data[i + 2]]
                }
            }
        }
    }

    /// Bytes the texels take.
    pub fn bytes(&self) -> usize {
        match &self.texels {
            Texels::U8 { data, .. } => data.len(),
            Texels::F32(data) => data.len() * 4,
        }
    }

    /// An image from linear f32 texels (tests, generated textures).
    pub fn from_f32(width: u32, height: u32, channels: u32, data: Vec<f32>) -> Image {
        assert_eq!(data.len(), (width * height * channels) as usize);
        let mut im = Image {
            path: PathBuf::from("<memory>"),
            width,
            height,
            channels,
            raw: true,
            texels: Texels::F32(data),
            mean: 0.0,
        };
        im.mean = im.mean_luminance();
        im
    }

    fn mean_luminance(&self) -> f32 {
        let mut sum = 0.0f64;
        for y in 0..self.height {
            for x in 0..self.width {
                sum += luminance(self.texel(x, y)) as f64;
            }
        }
        (sum / (self.width as f64 * self.height as f64)) as f32
    }

    /// Decode `path`. `raw`: no sRGB decode of 8- and 16-bit data. Errors are the image
    /// crate's message (the caller adds where the file was named).
    pub fn load(path: &Path, raw: bool) -> Result<Image, String> {
        use image::DynamicImage as D;
        let img = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?
            .decode()
            .map_err(|e| format!("cannot decode image {}: {e}", path.display()))?;
        let (width, height) = (img.width(), img.height());
        if width == 0 || height == 0 {
            return Err(format!("image {} is empty", path.display()));
        }
        if width >= 1 << 24 || height >= 1 << 24 {
            return Err(format!(
                "image {} is {width}x{height}: sides must be below 2^24",
                path.display()
            ));
        }
        let lut: &'static [f32; 256] = if raw { &LINEAR_LUT } else { &SRGB_LUT };
        let decode16 = |x: u16| {
            let c = x as f64 / 65535.0;
            (if raw { c } else { srgb_to_linear(c) }) as f32
        };
        let (channels, texels) = match img {
            D::ImageLuma8(b) => (
                1,
                Texels::U8 {
                    data: b.into_raw(),
                    lut,
                },
            ),
            D::ImageLumaA8(b) => (
                1,
                Texels::U8 {
                    data: b.pixels().map(|p| p.0[0]).collect(),
                    lut,
                },
            ),
            D::ImageRgb8(b) => (
                3,
                Texels::U8 {
                    data: b.into_raw(),
                    lut,
                },
            ),
            D::ImageRgba8(b) => (
                3,
                Texels::U8 {
                    data: b.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect(),
                    lut,
                },
            ),
            D::ImageLuma16(b) => (
                1,
                Texels::F32(b.pixels().map(|p| decode16(p.0[0])).collect()),
            ),
            D::ImageLumaA16(b) => (
                1,
                Texels::F32(b.pixels().map(|p| decode16(p.0[0])).collect()),
            ),
            D::ImageRgb16(b) => (
                3,
                Texels::F32(b.pixels().flat_map(|p| p.0.map(decode16)).collect()),
            ),
            D::ImageRgba16(b) => (
                3,
                Texels::F32(
                    b.pixels()
                        .flat_map(|p| [p.0[0], p.0[1], p.0[2]].map(decode16))
                        .collect(),
                ),
            ),
            D::ImageRgb32F(b) => (3, Texels::F32(b.into_raw())),
            D::ImageRgba32F(b) => (
                3,
                Texels::F32(b.pixels().flat_map(|p| [p.0[0], p.0[1], p.0[2]]).collect()),
            ),
            other => (3, Texels::F32(other.to_rgb32f().into_raw())),
        };
        let mut im = Image {
            path: path.to_path_buf(),
            width,
            height,
            channels,
            raw,
            texels,
            mean: 0.0,
        };
        if let Texels::F32(d) = &im.texels {
            if let Some(k) = d.iter().position(|x| !x.is_finite()) {
                let t = k / channels as usize;
                return Err(format!(
                    "image {}: texel ({}, {}) is not finite",
                    path.display(),
                    t % width as usize,
                    t / width as usize
                ));
            }
        }
        im.mean = im.mean_luminance();
        Ok(im)
    }
}

/// Images loaded for one scene, each once: keyed by canonical path and decode options.
/// Front ends (Mitsuba XML, the TOML format, MTL) share one per scene load.
#[derive(Default)]
pub struct ImageCache {
    images: HashMap<(PathBuf, bool), Arc<Image>>,
}

impl ImageCache {
    /// The image at `path` (`raw`: no sRGB decode), decoded on first use.
    pub fn load(&mut self, path: &Path, raw: bool) -> Result<Arc<Image>, String> {
        let canon = path
            .canonicalize()
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        if let Some(im) = self.images.get(&(canon.clone(), raw)) {
            return Ok(im.clone());
        }
        let im = Arc::new(Image::load(&canon, raw)?);
        self.images.insert((canon, raw), im.clone());
        Ok(im)
    }

    /// How many distinct images were loaded.
    pub fn len(&self) -> usize {
        self.images.len()
    }

    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }
}
