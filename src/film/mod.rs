//! The film: per-pixel sums of samples, owned tile by tile so that workers write disjoint
//! pixels without locks, and PNG (sRGB 8-bit) / EXR (linear float) output. `part` holds the
//! partial films of sample-range shards (`.lpart`) and their exact merge.
//!
//! The sums are integers: each sample's f32 value (and its square) is rounded once to a
//! fixed-point number of [`FIX_BITS`] fraction bits and added as an `i128`. Integer addition is
//! associative and commutative, so a pixel's sum is the same bits whatever order or grouping its
//! samples were added in — over passes, threads, tiles or the shards of a render farm, whose
//! parts merge into exactly the image of one process (docs/distributed.md). An f64 sum would
//! depend on the grouping: (a + b) + c is not a + (b + c).

pub mod part;

use crate::{Error, Result};
use std::path::Path;

/// Fraction bits of the fixed-point sums: a sample's value is held to 2^-64 (5.4·10^-20),
/// exactly for every f32 ≥ 2^-41 (4.5·10^-13; an f32 carries 24 significant bits), and a
/// pixel's sum may reach 2^63 (9.2·10^18) before it saturates.
pub const FIX_BITS: i32 = 64;
const FIX_SCALE: f64 = (1u128 << FIX_BITS) as f64;

/// `x` as a fixed-point integer: rounded to the nearest 2^-FIX_BITS (ties to even), saturating
/// at the ends of i128 — the function [`to_fixed_reference`] defines, by float operations that
/// map to single instructions (floor, round, f64 → u64): |x| = h + f with h = ⌊|x|⌋ and
/// f = |x| − h, both exact; f · 2^64 is exact and below 2^64, and needs rounding only when
/// |x| < 2^-11 (only then has |x| bits below 2^-64, and then f · 2^64 < 2^53: no carry into h).
/// Past 2^62 (and for NaN, ±inf: never a sample) it is the reference itself. The reference's
/// f64 → i128 `as` is a library call (`__fixdfti`) that cost the Cornell box 10 % of its render
/// time at six a sample; this costs about 5 % (BENCHMARKS.md, "What exact integer sums cost").
#[inline(always)]
fn to_fixed(x: f64) -> i128 {
    let a = x.abs();
    if a.is_nan() || a >= 4_611_686_018_427_387_904.0 {
        return to_fixed_reference(x); // 2^62
    }
    let h = a.floor();
    let f = ((a - h) * FIX_SCALE).round_ties_even();
    let mag = ((h as u64 as i128) << FIX_BITS) | f as u64 as i128;
    if x.is_sign_negative() {
        -mag
    } else {
        mag
    }
}

/// The definition `to_fixed` implements: the float product, rounded, converted by `as`.
pub fn to_fixed_reference(x: f64) -> i128 {
    // × 2^64 is exact in f64 (a power of two), so the only rounding is this one.
    (x * FIX_SCALE).round_ties_even() as i128
}

/// `to_fixed`, public for the tests that compare it with [`to_fixed_reference`].
pub fn to_fixed_fast(x: f64) -> i128 {
    to_fixed(x)
}

/// A finite f32 sample's fixed-point value and square: `(to_fixed(x), to_fixed(x²))`; x² is
/// exact in f64 (an f32's square has at most 48 significant bits).
#[inline(always)]
fn fixed_of_sample(x: f32) -> (i128, i128) {
    let x = x as f64;
    (to_fixed(x), to_fixed(x * x))
}

/// `fixed_of_sample`, public for the tests that compare it with [`to_fixed_reference`].
pub fn fixed_of_sample_fast(x: f32) -> (i128, i128) {
    fixed_of_sample(x)
}

#[inline]
fn from_fixed(v: i128) -> f64 {
    v as f64 / FIX_SCALE
}

/// Per-pixel sums: Σ L and Σ L² per channel, as fixed-point integers (see the module comment).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelSums {
    pub sum: [i128; 3],
    pub sum_sq: [i128; 3],
}

impl PixelSums {
    /// Add one sample's (finite) radiance.
    #[inline]
    pub fn add_sample(&mut self, l: [f32; 3]) {
        for (c, &x) in l.iter().enumerate() {
            // x² is exact in f64: an f32's square has at most 48 significant bits.
            let (v, sq) = fixed_of_sample(x);
            self.sum[c] = self.sum[c].saturating_add(v);
            self.sum_sq[c] = self.sum_sq[c].saturating_add(sq);
        }
    }

    /// Add another set of sums (the same pixel's other samples). Saturation aside (a sum past
    /// 2^63), the result does not depend on the order of additions.
    #[inline]
    pub fn add(&mut self, o: &PixelSums) {
        for c in 0..3 {
            self.sum[c] = self.sum[c].saturating_add(o.sum[c]);
            self.sum_sq[c] = self.sum_sq[c].saturating_add(o.sum_sq[c]);
        }
    }

    /// Σ L per channel.
    pub fn sum_f64(&self) -> [f64; 3] {
        self.sum.map(from_fixed)
    }

    /// Σ L² per channel.
    pub fn sum_sq_f64(&self) -> [f64; 3] {
        self.sum_sq.map(from_fixed)
    }
}

/// The mean of each pixel's `n` samples, linear RGB (what the image files hold).
pub fn mean_of(sums: &[PixelSums], n: u32) -> Vec<[f32; 3]> {
    let n = n.max(1) as f64;
    sums.iter()
        .map(|s| s.sum_f64().map(|x| (x / n) as f32))
        .collect()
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
    /// Samples per pixel accumulated so far: sample indices
    /// `first_sample..first_sample + spp` of every pixel.
    pub spp: u32,
    /// The first sample index (0 unless the render is a shard, `--samples A:B`).
    pub first_sample: u32,
    /// Whether Σx² holds the squares of each pixel's own samples, so that the sums give the
    /// pixel's variance. False where the image is not a mean of per-pixel samples: BDPT's
    /// light-tracing splats land in pixels they were not sampled for, MLT's image is all
    /// splats, SPPM's is a density estimate ([`Film::variance_of_mean`] is then None).
    pub per_sample_sums: bool,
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
            first_sample: 0,
            per_sample_sums: true,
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

    /// The mean of each pixel's samples (the image), linear RGB (straight from the tiles: no
    /// image-order copy of the 96-byte sums).
    pub fn mean(&self) -> Vec<[f32; 3]> {
        let n = self.spp.max(1) as f64;
        let mut out = vec![[0.0f32; 3]; (self.width * self.height) as usize];
        for t in &self.tiles {
            for (&p, s) in t.pixels.iter().zip(&t.sums) {
                out[p as usize] = s.sum_f64().map(|x| (x / n) as f32);
            }
        }
        out
    }

    /// Per-pixel variance of the mean, from the sample variance: (Σx² − (Σx)²/n) / (n(n−1));
    /// None when the sums are not per-pixel samples ([`Film::per_sample_sums`]: BDPT, MLT and
    /// SPPM images, whose variance is estimated from independent renders instead).
    pub fn variance_of_mean(&self) -> Option<Vec<[f64; 3]>> {
        if !self.per_sample_sums {
            return None;
        }
        let n = self.spp as f64;
        let v = self
            .sums()
            .iter()
            .map(|s| {
                let mut v = [0.0; 3];
                let (sum, sum_sq) = (s.sum_f64(), s.sum_sq_f64());
                if n > 1.0 {
                    for (c, vc) in v.iter_mut().enumerate() {
                        let var = (sum_sq[c] - sum[c] * sum[c] / n).max(0.0) / (n - 1.0);
                        *vc = var / n;
                    }
                }
                v
            })
            .collect();
        Some(v)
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
    write_image_meta(path, width, height, rgb, None, tonemap)
}

/// A linear value's PNG byte under `tonemap`.
fn png_byte(c: f32, tonemap: ToneMap) -> u8 {
    match tonemap {
        ToneMap::Srgb => (srgb_encode(c) * 255.0 + 0.5) as u8,
        ToneMap::KenslerPixar => tonemap_kensler_pixar(c),
    }
}

/// Where an image came from, written into the file (issue 19's provenance; issue 20's "the
/// image says its true spp"). Everything but `render_seconds` follows from the pixels' sums'
/// identity (samples, scene, settings, build), so a farm's merged image and a one-process
/// render of the same samples carry the same bytes but for the 4 of the render time.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageMeta {
    /// Samples per pixel the image holds.
    pub spp: u32,
    /// `luch VERSION (build)`.
    pub software: String,
    /// The samples, scene (file name and content hash) and settings, as text.
    pub comment: String,
    /// Worker wall time (a merge: the sum over its parts).
    pub render_seconds: f64,
}

/// The EXR attribute and PNG text keyword of [`ImageMeta::render_seconds`].
pub const RENDER_SECONDS_KEY: &str = "renderSeconds";

/// Write linear RGB pixels (row 0 = top): `.png` as 8-bit sRGB, `.exr` as linear f32.
pub fn write_image(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    write_image_meta(path, width, height, rgb, None, ToneMap::Srgb)
}

/// [`write_image`] with provenance: EXR attributes `spp` (int), `software`, `comments` and
/// `renderSeconds` (float); PNG `tEXt` chunks `Software`, `Comment`, `spp`, `renderSeconds`.
/// A PNG's bytes follow `tonemap` (an EXR stays linear).
pub fn write_image_meta(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    meta: Option<&ImageMeta>,
    tonemap: ToneMap,
) -> Result<()> {
    let Some(meta) = meta else {
        return write_plain(path, width, height, rgb, tonemap);
    };
    if rgb.len() != width as usize * height as usize {
        return Err(Error::new("image buffer has the wrong size"));
    }
    let fail = |e: &dyn std::fmt::Display| {
        Error::new(format!("{}: cannot encode image: {e}", path.display()))
    };
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    // EXR and PNG text is Latin-1; anything else in a file name becomes '?'.
    let ascii = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii() && !c.is_ascii_control() {
                    c
                } else {
                    '?'
                }
            })
            .collect()
    };
    let mut bytes = Vec::new();
    match ext.as_str() {
        "exr" => {
            use exr::prelude::*;
            let w = width as usize;
            // exr's default, RLE in 64² tiles, but written in increasing order: its default
            // order is whichever block a worker finishes first, so the same pixels could give
            // different bytes (the offset table) from run to run.
            let encoding = Encoding {
                line_order: LineOrder::Increasing,
                ..Encoding::FAST_LOSSLESS
            };
            let mut img = Image::from_encoded_channels(
                (w, height as usize),
                encoding,
                SpecificChannels::rgb(|p: Vec2<usize>| {
                    let c = rgb[p.y() * w + p.x()];
                    (c[0], c[1], c[2])
                }),
            );
            let la = &mut img.layer_data.attributes;
            la.software_name = Some(Text::from(ascii(&meta.software).as_str()));
            la.comments = Some(Text::from(ascii(&meta.comment).as_str()));
            // One custom attribute per map: exr keeps them in a HashMap, whose order (and so
            // the file's bytes) would vary from run to run with two.
            la.other.insert(
                Text::from(RENDER_SECONDS_KEY),
                AttributeValue::F32(meta.render_seconds as f32),
            );
            img.attributes.other.insert(
                Text::from("spp"),
                AttributeValue::I32(meta.spp.min(i32::MAX as u32) as i32),
            );
            img.write()
                .to_buffered(std::io::Cursor::new(&mut bytes))
                .map_err(|e| fail(&e))?;
        }
        "png" => {
            let mut enc = png::Encoder::new(&mut bytes, width, height);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
            let texts = [
                ("Software", ascii(&meta.software)),
                ("Comment", ascii(&meta.comment)),
                ("spp", meta.spp.to_string()),
                // Fixed width, so that [`untimed`] can blank it in place.
                (
                    RENDER_SECONDS_KEY,
                    format!("{:016.6}", meta.render_seconds.clamp(0.0, 1e9)),
                ),
            ];
            for (k, v) in texts {
                enc.add_text_chunk(k.to_string(), v).map_err(|e| fail(&e))?;
            }
            let mut wr = enc.write_header().map_err(|e| fail(&e))?;
            let data: Vec<u8> = rgb
                .iter()
                .flat_map(|p| p.map(|c| png_byte(c, tonemap)))
                .collect();
            wr.write_image_data(&data).map_err(|e| fail(&e))?;
            wr.finish().map_err(|e| fail(&e))?;
        }
        _ => return write_plain(path, width, height, rgb, tonemap),
    }
    crate::io::output::write_atomic(path, "image", &bytes)
}

/// An EXR's or PNG's bytes with the render time blanked: two images of the same samples
/// (a farm's merge and a one-process render) are then the same bytes. EXR: the
/// `renderSeconds` float is zeroed; PNG: its `tEXt` value and the chunk's CRC. Files without
/// the field are returned as they are.
pub fn untimed(bytes: &[u8]) -> Vec<u8> {
    let mut b = bytes.to_vec();
    let find = |b: &[u8], key: &[u8]| b.windows(key.len()).position(|w| w == key);
    if b.starts_with(&[0x76, 0x2f, 0x31, 0x01]) {
        // EXR attribute: name\0 type\0 size (u32 = 4) value (f32).
        let key = [RENDER_SECONDS_KEY.as_bytes(), b"\0float\0\x04\0\0\0"].concat();
        if let Some(at) = find(&b, &key) {
            let v = at + key.len();
            b[v..v + 4].fill(0);
        }
    } else if b.starts_with(b"\x89PNG") {
        // tEXt chunk: length, "tEXt", key\0 value (16 bytes), CRC.
        let key = [b"tEXt", RENDER_SECONDS_KEY.as_bytes(), b"\0"].concat();
        if let Some(at) = find(&b, &key) {
            let v = at + key.len();
            if v + 20 <= b.len() {
                b[v..v + 20].fill(0);
            }
        }
    }
    b
}

fn write_plain(
    path: &Path,
    width: u32,
    height: u32,
    rgb: &[[f32; 3]],
    tonemap: ToneMap,
) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    match ext.as_str() {
        "png" => {
            let bytes: Vec<u8> = rgb
                .iter()
                .flat_map(|p| p.map(|c| png_byte(c, tonemap)))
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn provenance_is_written_and_only_the_time_differs() {
        let d = tempfile::tempdir().unwrap();
        let rgb: Vec<[f32; 3]> = (0..12).map(|i| [i as f32 / 7.0, 0.5, 2.0]).collect();
        let meta = |t: f64| ImageMeta {
            spp: 37,
            software: "luch test".into(),
            comment: "37 spp (samples 0:37); é".into(),
            render_seconds: t,
        };
        for ext in ["exr", "png"] {
            let (a, b) = (
                d.path().join(format!("a.{ext}")),
                d.path().join(format!("b.{ext}")),
            );
            write_image_meta(&a, 4, 3, &rgb, Some(&meta(1.25)), ToneMap::Srgb).unwrap();
            write_image_meta(&b, 4, 3, &rgb, Some(&meta(1234.5)), ToneMap::Srgb).unwrap();
            let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
            assert_ne!(ba, bb, "{ext}");
            assert_eq!(untimed(&ba), untimed(&bb), "{ext}");
            assert_eq!(ba.len(), bb.len());
            // Still images of the same pixels, and the fields are there.
            let (w, h, px) = read_image(&a).unwrap();
            assert_eq!((w, h), (4, 3));
            if ext == "exr" {
                assert_eq!(px, rgb);
                let text = String::from_utf8_lossy(&ba);
                assert!(text.contains("37 spp (samples 0:37); ?") && text.contains("luch test"));
            } else {
                let text = String::from_utf8_lossy(&ba);
                assert!(
                    text.contains("spp\0") && text.contains("Comment\u{0}37 spp"),
                    "{text}"
                );
                assert!(text.contains("renderSeconds\u{0}000000001.250000"));
            }
        }
        // Other files pass through.
        assert_eq!(untimed(b"not an image"), b"not an image");
    }

    #[test]
    fn fixed_point_conversion_matches_its_definition() {
        let mut edge: Vec<f64> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            1.5,
            2.5,
            f64::MIN_POSITIVE,
            5e-324,
            f64::MAX,
            -f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        // Around the rounding limits: half a unit (2^-65), the last exact bits, saturation.
        for e in [
            -66, -65, -64, -63, -41, -12, 0, 23, 52, 61, 62, 63, 64, 65, 120,
        ] {
            let b = 2f64.powi(e);
            for k in [-2i64, -1, 0, 1, 2] {
                let v = b + k as f64 * b * f64::EPSILON;
                edge.extend([v, -v, v * 1.5, v * 0.75, v * 1.25]);
            }
        }
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let random: Vec<f64> = (0..200_000)
            .map(|_| {
                let b = next();
                // Exponents over the whole interesting range, any mantissa, either sign.
                let exp = 1023 - 80 + (b >> 52) % 160;
                f64::from_bits((b & 0x800f_ffff_ffff_ffff) | (exp << 52))
            })
            .collect();
        // Sample values are f32s and their squares: those too.
        let f32s: Vec<f64> = (0..200_000)
            .map(|_| {
                let x = f32::from_bits(next() as u32 & 0x7fff_ffff);
                if x.is_finite() {
                    x as f64
                } else {
                    1.0
                }
            })
            .collect();
        let squares: Vec<f64> = (0..50_000)
            .map(|_| {
                let x = f32::from_bits(next() as u32 & 0x5fff_ffff) as f64;
                x * x
            })
            .collect();
        for x in edge.into_iter().chain(random).chain(f32s).chain(squares) {
            assert_eq!(
                to_fixed_fast(x),
                to_fixed_reference(x),
                "{x:e} ({:#x})",
                x.to_bits()
            );
        }
        // The sample path, from f32 bits: every exponent (subnormals, zero, huge, inf, NaN),
        // random mantissas, both signs.
        let mut samples: Vec<f32> = Vec::new();
        for e8 in 0..=255u32 {
            for _ in 0..400 {
                let b = (next() as u32 & 0x807f_ffff) | (e8 << 23);
                samples.push(f32::from_bits(b));
            }
            samples.push(f32::from_bits(e8 << 23));
            samples.push(f32::from_bits((e8 << 23) | 0x7f_ffff));
        }
        for x in samples {
            let d = x as f64;
            let want = (to_fixed_reference(d), to_fixed_reference(d * d));
            if x.is_nan() {
                assert_eq!(fixed_of_sample_fast(x), (0, 0));
                continue;
            }
            assert_eq!(fixed_of_sample_fast(x), want, "{x:e} ({:#x})", x.to_bits());
        }
    }
}
