//! Image textures: decoding (PNG, JPEG, EXR, HDR through the `image` crate), the stored texels,
//! and a per-scene cache that loads each file once however many materials use it.
//!
//! Storage: 8-bit images keep their bytes (1 byte per channel; grey images one channel, RGB
//! three, an alpha channel dropped) and decode through a 256-entry table at lookup: the exact
//! sRGB EOTF (IEC 61966-2-1, evaluated in f64 and rounded once), or c/255 for `raw` images.
//! 16-bit and float images are stored as linear f32 (16-bit through the same EOTF unless
//! `raw`; float data is linear already). So an 8-bit RGB texel costs 3 bytes, a float one 12.
//! Alpha is ignored here (Mitsuba's `bitmap` ignores it too when it gives a colour).
//!
//! Mip maps: every image carries its pyramid (`Image::mips`), built once at load (the cache
//! shares it with every material that uses the image). Level k + 1 is the box filter of level
//! k (`luch_kernels::texture::box_taps`: 2×2 for even sides, a 2 + 1/m wide box over three
//! texels for odd ones, down to 1×1), computed in f64 from level k's unrounded f64 values and
//! rounded once into the base's storage: f32 for float images, for 8-bit ones the byte whose
//! table value (`lut`) is nearest. So the levels cost at most ⅓ of the base's bytes
//! (∑ 4⁻ᵏ; odd sides shrink faster), ≤ 4/3 of the base in all.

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

/// One level of a mip pyramid above the base: `width`×`height` texels, stored as the base is.
pub struct MipLevel {
    pub width: u32,
    pub height: u32,
    pub texels: Texels,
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
    /// The mip pyramid's levels 1, 2, … (the base, level 0, is `texels`), down to 1×1.
    pub mips: Vec<MipLevel>,
}

/// Texel (x, y) of `width`-wide `texels` of `c` channels, linear RGB.
#[inline(always)]
fn read(texels: &Texels, width: u32, c: usize, x: u32, y: u32) -> [f32; 3] {
    let i = (y as usize * width as usize + x as usize) * c;
    match texels {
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

impl Texels {
    fn bytes(&self) -> usize {
        match self {
            Texels::U8 { data, .. } => data.len(),
            Texels::F32(data) => data.len() * 4,
        }
    }
}

/// One box-filter step of a `w`×`h` image of `c` channels in f64 (`box_taps` per axis,
/// separable: output (i, j) = Σ_b wy_b Σ_a wx_a · src(x_a, y_b)). Returns the next level and
/// its size.
pub fn box_downsample(src: &[f64], w: u32, h: u32, c: usize) -> (Vec<f64>, u32, u32) {
    use luch_kernels::texture::{box_taps, mip_side};
    let (mw, mh) = (mip_side(w), mip_side(h));
    let xt: Vec<_> = (0..mw).map(|i| box_taps(w, i)).collect();
    let mut out = vec![0.0f64; mw as usize * mh as usize * c];
    for j in 0..mh {
        let (y0, ny) = box_taps(h, j);
        for (i, &(x0, nx)) in xt.iter().enumerate() {
            for ch in 0..c {
                let mut sum = 0.0f64;
                for (b, &wy) in ny.iter().enumerate() {
                    if wy == 0 {
                        continue;
                    }
                    let row = (y0 + b as u32) as usize * w as usize;
                    let mut r = 0.0f64;
                    for (a, &wx) in nx.iter().enumerate() {
                        if wx != 0 {
                            r += wx as f64 * src[(row + (x0 + a as u32) as usize) * c + ch];
                        }
                    }
                    sum += wy as f64 * (r / w as f64);
                }
                out[(j as usize * mw as usize + i) * c + ch] = sum / h as f64;
            }
        }
    }
    (out, mw, mh)
}

/// The byte whose `lut` value is nearest `v` (ties to the lower byte).
pub fn nearest_byte(lut: &[f32; 256], v: f64) -> u8 {
    let k = lut.partition_point(|&x| (x as f64) < v);
    if k == 0 {
        return 0;
    }
    if k == 256 {
        return 255;
    }
    if v - lut[k - 1] as f64 <= lut[k] as f64 - v {
        (k - 1) as u8
    } else {
        k as u8
    }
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
        read(&self.texels, self.width, self.channels as usize, x, y)
    }

    /// Linear RGB of texel (x, y) of mip level `level` (0 = the base; below `levels()`).
    #[inline(always)]
    pub fn texel_at(&self, level: u32, x: u32, y: u32) -> [f32; 3] {
        if level == 0 {
            return self.texel(x, y);
        }
        let l = &self.mips[level as usize - 1];
        read(&l.texels, l.width, self.channels as usize, x, y)
    }

    /// How many levels the pyramid has (the base included).
    pub fn levels(&self) -> u32 {
        1 + self.mips.len() as u32
    }

    /// The size of mip level `level`.
    #[inline(always)]
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        if level == 0 {
            (self.width, self.height)
        } else {
            let l = &self.mips[level as usize - 1];
            (l.width, l.height)
        }
    }

    /// Bytes the base level's texels take.
    pub fn bytes(&self) -> usize {
        self.texels.bytes()
    }

    /// Bytes the mip levels above the base take.
    pub fn mip_bytes(&self) -> usize {
        self.mips.iter().map(|l| l.texels.bytes()).sum()
    }

    /// The base level's texels as f64, row-major, `channels` per texel.
    pub fn base_f64(&self) -> Vec<f64> {
        let c = self.channels as usize;
        let mut v = Vec::with_capacity(self.width as usize * self.height as usize * c);
        for y in 0..self.height {
            for x in 0..self.width {
                let t = self.texel(x, y);
                v.extend(t[..c].iter().map(|&a| a as f64));
            }
        }
        v
    }

    /// Build `mips` (levels 1.. down to 1×1) from the base: each level the f64 box filter of
    /// the previous level's f64 values, rounded once into the base's storage.
    fn build_mips(&mut self) {
        let c = self.channels as usize;
        let (mut w, mut h) = (self.width, self.height);
        let mut cur = self.base_f64();
        let mut mips = Vec::new();
        while w > 1 || h > 1 {
            let (next, nw, nh) = box_downsample(&cur, w, h, c);
            let texels = match &self.texels {
                Texels::U8 { lut, .. } => Texels::U8 {
                    data: next.iter().map(|&v| nearest_byte(lut, v)).collect(),
                    lut,
                },
                Texels::F32(_) => Texels::F32(next.iter().map(|&v| v as f32).collect()),
            };
            mips.push(MipLevel {
                width: nw,
                height: nh,
                texels,
            });
            (cur, w, h) = (next, nw, nh);
        }
        self.mips = mips;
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
            mips: Vec::new(),
        };
        im.mean = im.mean_luminance();
        im.build_mips();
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
            mips: Vec::new(),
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
        im.build_mips();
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

    /// The twin's pyramid: dense f64 box weights from `reference::texture::box_weights_ref`
    /// (every input texel, integrated), level after level from its own f64 values.
    fn twin_pyramid(base: Vec<f64>, w: usize, h: usize, c: usize) -> Vec<(Vec<f64>, usize, usize)> {
        use luch_kernels::reference::texture::box_weights_ref;
        let mut out = vec![(base, w, h)];
        while out.last().map(|l| l.1 > 1 || l.2 > 1).unwrap() {
            let (src, w, h) = out.last().unwrap().clone();
            let (mw, mh) = ((w / 2).max(1), (h / 2).max(1));
            let mut dst = vec![0.0; mw * mh * c];
            for j in 0..mh {
                let wy = box_weights_ref(h, j);
                for i in 0..mw {
                    let wx = box_weights_ref(w, i);
                    for ch in 0..c {
                        let mut s = 0.0;
                        for y in 0..h {
                            for x in 0..w {
                                s += wy[y] * wx[x] * src[(y * w + x) * c + ch];
                            }
                        }
                        dst[(j * mw + i) * c + ch] = s;
                    }
                }
            }
            out.push((dst, mw, mh));
        }
        out
    }

    fn random_image(w: u32, h: u32, c: u32, seed: u64, bytes: bool) -> Image {
        let mut s = seed;
        let mut next = move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (s >> 40) as u32
        };
        let n = (w * h * c) as usize;
        let mut im = if bytes {
            Image {
                path: PathBuf::from("<memory>"),
                width: w,
                height: h,
                channels: c,
                raw: false,
                texels: Texels::U8 {
                    data: (0..n).map(|_| (next() & 255) as u8).collect(),
                    lut: &SRGB_LUT,
                },
                mean: 0.0,
                mips: Vec::new(),
            }
        } else {
            let data = (0..n).map(|_| next() as f32 / 16_777_216.0 * 4.0).collect();
            return Image::from_f32(w, h, c, data);
        };
        im.build_mips();
        im
    }

    #[test]
    fn mip_levels_are_the_f64_box_filter_rounded_once() {
        // Levels equal the twin's f64 box filter (computed independently from dense,
        // integrated weights) rounded once into the storage: float levels within 1 ulp of
        // the twin's value rounded to f32 (the two f64 sums differ by ~1e-15 relative, which
        // can only move a value sitting on a rounding midpoint), byte levels the byte
        // nearest the twin's value, unless that value lies within 1e-9 of the midpoint of
        // two table entries.
        for &(w, h, c) in &[
            (13u32, 6u32, 3u32),
            (16, 8, 1),
            (7, 1, 3),
            (1, 5, 1),
            (9, 9, 3),
        ] {
            for bytes in [false, true] {
                let im = random_image(w, h, c, (w * 31 + h) as u64, bytes);
                let twin = twin_pyramid(im.base_f64(), w as usize, h as usize, c as usize);
                assert_eq!(im.levels() as usize, twin.len(), "{w}x{h}");
                for (k, (vals, tw, th)) in twin.iter().enumerate().skip(1) {
                    let (lw, lh) = im.level_size(k as u32);
                    assert_eq!((lw as usize, lh as usize), (*tw, *th));
                    for y in 0..lh {
                        for x in 0..lw {
                            let got = im.texel_at(k as u32, x, y);
                            for ch in 0..c as usize {
                                let want = vals[(y as usize * tw + x as usize) * c as usize + ch];
                                match &im.texels {
                                    Texels::F32(_) => {
                                        let wf = want as f32;
                                        let ulp = f32::from_bits(wf.to_bits() + 1) - wf;
                                        assert!(
                                            (got[ch] - wf).abs() <= ulp,
                                            "{w}x{h} level {k} ({x}, {y}): {} vs {want}",
                                            got[ch]
                                        );
                                    }
                                    Texels::U8 { lut, .. } => {
                                        let b = nearest_byte(lut, want) as usize;
                                        let near_mid = (1..256).any(|j| {
                                            let mid = (lut[j - 1] as f64 + lut[j] as f64) / 2.0;
                                            (want - mid).abs() < 1e-9
                                        });
                                        assert!(
                                            got[ch] == lut[b] || near_mid,
                                            "{w}x{h} level {k} ({x}, {y}): {} vs {want}",
                                            got[ch]
                                        );
                                        // And the nearest byte really is nearest.
                                        let e = (lut[b] as f64 - want).abs();
                                        assert!(lut.iter().all(|&v| (v as f64 - want).abs() >= e));
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn power_of_two_levels_are_block_means_of_the_base() {
        // For even sides a box of boxes is the box: level k is the mean of the base's
        // 2^k × 2^k block (f64 sums rounded once to f32: within 1 ulp).
        let im = random_image(32, 8, 3, 7, false);
        let base = im.base_f64();
        assert_eq!(im.levels(), 6);
        for k in 1..im.levels() {
            let (lw, lh) = im.level_size(k);
            let s = 1u32 << k;
            assert_eq!(lw, (32 >> k).max(1));
            let sy = s.min(8);
            for y in 0..lh {
                for x in 0..lw {
                    for ch in 0..3 {
                        let mut sum = 0.0;
                        for yy in y * sy..(y + 1) * sy {
                            for xx in x * s..(x + 1) * s {
                                sum += base[((yy * 32 + xx) * 3 + ch) as usize];
                            }
                        }
                        let want = (sum / (s * sy) as f64) as f32;
                        let got = im.texel_at(k, x, y)[ch as usize];
                        let ulp = f32::from_bits(want.to_bits() + 1) - want;
                        assert!((got - want).abs() <= ulp, "level {k}: {got} vs {want}");
                    }
                }
            }
        }
        // Levels past the short side's 1 keep halving the long one.
        assert_eq!(im.level_size(4), (2, 1));
        assert_eq!(im.level_size(5), (1, 1));
    }

    #[test]
    fn pyramid_costs_at_most_a_third_of_the_base() {
        // ∑ 4^-k < 1/3 for square powers of two; odd and thin images shrink faster (⌊n/2⌋),
        // but a 1-texel side stops halving: a w×1 strip's levels cost up to the base (1/2 +
        // 1/4 + …), so only 2-D images get the 1/3 bound; strips get 1.
        for &(w, h, c, bytes) in &[
            (1024u32, 1024u32, 3u32, true),
            (1000, 600, 3, true),
            (257, 129, 1, true),
            (64, 64, 3, false),
        ] {
            let im = random_image(w, h, c, 1, bytes);
            assert!(
                3 * im.mip_bytes() <= im.bytes(),
                "{w}x{h}: {} mip bytes for {} base",
                im.mip_bytes(),
                im.bytes()
            );
        }
        let strip = random_image(64, 1, 1, 2, true);
        assert!(strip.mip_bytes() <= strip.bytes());
        // 1024² RGB bytes: levels 512² … 1² = (4^10 − 1)/3 texels of 3 bytes.
        let big = random_image(1024, 1024, 3, 3, true);
        assert_eq!(big.mip_bytes(), 3 * ((1 << 20) - 1) / 3);
    }
}
