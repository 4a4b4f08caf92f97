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
        // The file's name (not its directory: the same texture mounted elsewhere is the
        // same) and a CRC-32 of the texels, which `CompiledScene::content_hash` relies on.
        let mut crc = crc32fast::Hasher::new();
        match &self.texels {
            Texels::U8 { data, lut } => {
                crc.update(data);
                crc.update(&[(std::ptr::eq(*lut, &*SRGB_LUT)) as u8]);
            }
            Texels::F32(v) => {
                for x in v {
                    crc.update(&x.to_bits().to_le_bytes());
                }
            }
        }
        write!(
            f,
            "Image({:?}, {}x{}x{}, raw {}, texels crc32 {:08x})",
            self.path.file_name().map(|n| n.to_string_lossy()),
            self.width,
            self.height,
            self.channels,
            self.raw,
            crc.finalize()
        )
    }
}

/// Mitsuba's `luminance` weights (linear sRGB primaries, CIE Y).
pub const LUMINANCE: [f32; 3] = [0.212671, 0.715160, 0.072169];

/// Mitsuba's `luminance`.
pub fn luminance(c: [f32; 3]) -> f32 {
    LUMINANCE[0] * c[0] + LUMINANCE[1] * c[1] + LUMINANCE[2] * c[2]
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

impl Image {
    /// An opacity image from `path`: its alpha channel (linear, one channel) when it has one,
    /// else the image read raw (its luminance is then the opacity). Used by MTL `map_d` and
    /// glTF base-colour alpha.
    pub fn load_opacity(path: &Path) -> Result<Image, String> {
        let img = image::ImageReader::open(path)
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?
            .with_guessed_format()
            .map_err(|e| format!("cannot read {}: {e}", path.display()))?
            .decode()
            .map_err(|e| format!("cannot decode image {}: {e}", path.display()))?;
        if !img.color().has_alpha() {
            return Image::load(path, true);
        }
        let (width, height) = (img.width(), img.height());
        let data: Vec<f32> = img.to_rgba32f().pixels().map(|p| p.0[3]).collect();
        let mut im = Image::from_f32(width, height, 1, data);
        im.path = path.to_path_buf();
        Ok(im)
    }
}

/// Images loaded for one scene, each once: keyed by canonical path and decode options.
/// Front ends (Mitsuba XML, the TOML format, MTL) share one per scene load.
#[derive(Default)]
pub struct ImageCache {
    images: HashMap<(PathBuf, bool), Arc<Image>>,
    /// Opacity images (`Image::load_opacity`), by canonical path.
    opacity: HashMap<PathBuf, Arc<Image>>,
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

    /// The opacity image of `path` (`Image::load_opacity`), decoded on first use.
    pub fn load_opacity(&mut self, path: &Path) -> Result<Arc<Image>, String> {
        let canon = path
            .canonicalize()
            .map_err(|e| format!("cannot open {}: {e}", path.display()))?;
        if let Some(im) = self.opacity.get(&canon) {
            return Ok(im.clone());
        }
        let im = Arc::new(Image::load_opacity(&canon)?);
        self.opacity.insert(canon, im.clone());
        Ok(im)
    }

    /// How many distinct images were loaded.
    pub fn len(&self) -> usize {
        self.images.len() + self.opacity.len()
    }

    pub fn is_empty(&self) -> bool {
        self.images.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data(rel: &str) -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data/mitsuba/textures")
            .join(rel)
    }

    #[test]
    fn srgb_table_is_the_exact_eotf() {
        // Mitsuba 3.9.1 decodes these bytes to these values (BitmapTexture::eval, nearest).
        for (b, want) in [
            (128u8, 0.21586),
            (64, 0.0512694),
            (10, 0.00303527),
            (200, 0.577581),
        ] {
            assert!((SRGB_LUT[b as usize] - want).abs() < 1e-6, "{b}");
        }
        assert_eq!(SRGB_LUT[0], 0.0);
        assert_eq!(SRGB_LUT[255], 1.0);
        // Monotone, and the linear segment exactly c/12.92 (10/255 < 0.04045 < 11/255).
        assert!(SRGB_LUT.windows(2).all(|w| w[0] < w[1]));
        assert_eq!(SRGB_LUT[10], (10.0 / 255.0 / 12.92) as f32);
        assert_eq!(LINEAR_LUT[51], 0.2);
    }

    #[test]
    fn decodes_png_hdr_and_grey_alpha_as_mitsuba() {
        let mut cache = ImageCache::default();
        // Radiance RGBE: m·2^(e−136), Mitsuba's values exactly.
        let hdr = cache.load(&data("float4x2.hdr"), false).unwrap();
        assert_eq!((hdr.width, hdr.height, hdr.channels), (4, 2, 3));
        assert_eq!(hdr.texel(0, 0), [0.78125, 0.15625, 0.078125]);
        assert_eq!(hdr.texel(3, 0), [1.25; 3]);
        assert_eq!(hdr.texel(1, 1), [0.078125, 0.9375, 1.875]);
        assert!((hdr.mean - 0.616_004_35).abs() < 1e-6, "{}", hdr.mean);
        // Grey + alpha, raw: one channel of bytes/255, alpha dropped.
        let g = cache.load(&data("grey_alpha3x3.png"), true).unwrap();
        assert_eq!((g.channels, g.bytes()), (1, 9));
        assert_eq!(g.texel(1, 0), [60.0 / 255.0; 3].map(|x: f64| x as f32));
        assert_eq!(g.texel(1, 2), [5.0 / 255.0; 3].map(|x: f64| x as f32));
        assert!((g.mean - 0.509_803_95).abs() < 1e-6);
        // sRGB PNG: Mitsuba's first texels and mean.
        let p = cache.load(&data("texels16x8.png"), false).unwrap();
        assert_eq!((p.width, p.height, p.channels, p.bytes()), (16, 8, 3, 384));
        for (x, want) in [
            [0.021219, 0.028426, 0.3094688],
            [0.0742136, 0.254152, 0.6038277],
        ]
        .iter()
        .enumerate()
        {
            let got = p.texel(x as u32, 0);
            assert!((0..3).all(|c| (got[c] - want[c]).abs() < 1e-6), "{got:?}");
        }
        assert!((p.mean - 0.312_141_63).abs() < 1e-6, "{}", p.mean);
    }

    #[test]
    fn cache_loads_each_file_once_per_decode_option() {
        let mut cache = ImageCache::default();
        let a = cache.load(&data("texels16x8.png"), false).unwrap();
        let b = cache
            .load(&data("../textures/./texels16x8.png"), false)
            .unwrap();
        let raw = cache.load(&data("texels16x8.png"), true).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        assert!(!Arc::ptr_eq(&a, &raw));
        assert_eq!(cache.len(), 2);
        assert_eq!(raw.texel(0, 0)[0], LINEAR_LUT[40]);
    }

    #[test]
    fn jpeg_decodes_to_srgb_bytes_through_the_table() {
        // A 16x16 grey JPEG of four flat 8x8 blocks: each block's DC survives quantisation
        // within a byte, so the decoded texels are the table's value of a byte within ±1 of
        // the original.
        let dir = std::env::temp_dir().join(format!("luch-jpeg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("blocks.jpg");
        let vals = [30u8, 90, 160, 240];
        let img = image::GrayImage::from_fn(16, 16, |x, y| {
            image::Luma([vals[(y / 8 * 2 + x / 8) as usize]])
        });
        img.save(&path).unwrap();
        let im = Image::load(&path, false).unwrap();
        assert_eq!((im.width, im.height, im.channels), (16, 16, 1));
        for y in 0..16 {
            for x in 0..16 {
                let v = vals[(y / 8 * 2 + x / 8) as usize] as usize;
                let got = im.texel(x, y)[0];
                assert!(
                    (v - 1..=v + 1).any(|b| SRGB_LUT[b] == got),
                    "({x}, {y}): {got} for byte {v}"
                );
            }
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_files_are_errors_naming_them() {
        let dir = std::env::temp_dir().join(format!("luch-badimg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("broken.png");
        std::fs::write(&bad, b"\x89PNG\r\n\x1a\nnot a png").unwrap();
        let e = Image::load(&bad, false).unwrap_err();
        assert!(
            e.starts_with("cannot decode image") && e.contains("broken.png"),
            "{e}"
        );
        let e = ImageCache::default()
            .load(&dir.join("missing.png"), false)
            .unwrap_err();
        assert!(
            e.starts_with("cannot open") && e.contains("missing.png"),
            "{e}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
