//! Partial films (`.lpart`): the per-pixel sums of a range of samples, written by a farm shard
//! (`luch render --samples A:B --out P.lpart`) and added up exactly by `luch merge`
//! (docs/distributed.md).
//!
//! The file, all integers little-endian:
//!
//! | bytes | what |
//! |---|---|
//! | 8 | magic `LUCHPART` |
//! | 4 | format version ([`FORMAT_VERSION`]) |
//! | 4 | header length H |
//! | H | header: UTF-8 JSON ([`PartHeader`]) |
//! | width·height·96 | per pixel, row-major from the top: Σ L (r, g, b), Σ L² (r, g, b), each an `i128` fixed-point number with [`super::FIX_BITS`] fraction bits |
//! | 32 | SHA-256 of every byte before it |
//!
//! The sums are integers, so adding parts is exact, associative and commutative: parts that
//! cover samples [0, S) add up to the bits `luch render --spp S` accumulates in one process,
//! in any order and grouping. The checksum makes a truncated or damaged file an error, never a
//! wrong image.

use super::PixelSums;
use crate::{Error, Result};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::fmt::Write as _;
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"LUCHPART";
/// Bumped whenever the layout or the meaning of the sums changes; a part of another version is
/// refused by name.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes per pixel of the payload: six i128.
pub const PIXEL_BYTES: usize = 96;
/// The largest header a reader accepts (a real one is a few kilobytes).
const MAX_HEADER: usize = 1 << 20;

/// What a part is a part of, and which samples it holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PartHeader {
    /// The luch that rendered it (`CARGO_PKG_VERSION`).
    pub luch_version: String,
    /// The SIMD build (ISA, lanes): a different build can round differently, so parts of
    /// different builds do not add up to any one process's image.
    pub build: String,
    /// The scene as named on the command line (for messages only; not compared).
    pub scene: String,
    /// SHA-256 (hex) of the loaded scene's content ([`crate::scene::CompiledScene::content_hash`]).
    pub scene_hash: String,
    /// Every setting that changes the pixels ([`crate::integrator::RenderSettings::image_identity`]).
    pub settings: String,
    /// SHA-256 (hex) of `settings`.
    pub settings_hash: String,
    /// The image's size (the crop window's, when there is one).
    pub width: u32,
    pub height: u32,
    /// The sample ranges [a, b) the sums hold: sorted, disjoint, adjacent ones joined.
    pub ranges: Vec<[u32; 2]>,
    /// The whole render's samples per pixel, when the shard knew it (`--shard I/N --spp S`,
    /// or a merge of such parts): merge reports the samples of [0, S) no part holds.
    pub total_spp: Option<u32>,
    /// Wall seconds the render of these samples took (a merge: the sum over its parts). Not
    /// compared by merge: timing is the one thing parts of a render may differ in.
    pub render_seconds: f64,
}

impl PartHeader {
    /// Samples per pixel the sums hold.
    pub fn spp(&self) -> u64 {
        self.ranges.iter().map(|r| (r[1] - r[0]) as u64).sum()
    }

    /// The ranges as text, `0:16, 32:48`.
    pub fn ranges_text(&self) -> String {
        ranges_text(&self.ranges)
    }

    /// The provenance an image of these sums carries: the same for a merge and for the one
    /// process that rendered the same samples (render time aside).
    pub fn image_meta(&self) -> super::ImageMeta {
        let file = std::path::Path::new(&self.scene)
            .file_name()
            .map_or_else(|| self.scene.clone(), |n| n.to_string_lossy().into_owned());
        super::ImageMeta {
            spp: self.spp().min(u32::MAX as u64) as u32,
            software: format!("luch {} ({})", self.luch_version, self.build),
            comment: format!(
                "{} spp (samples {}); scene {file} sha256 {}; settings sha256 {}: {}",
                self.spp(),
                self.ranges_text(),
                self.scene_hash,
                self.settings_hash,
                self.settings
            ),
            render_seconds: self.render_seconds,
        }
    }
}

pub fn ranges_text(ranges: &[[u32; 2]]) -> String {
    let v: Vec<String> = ranges
        .iter()
        .map(|r| format!("{}:{}", r[0], r[1]))
        .collect();
    v.join(", ")
}

/// Lower-case hex of a digest.
pub fn hex(bytes: &[u8]) -> String {
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// SHA-256 of `text`, hex.
pub fn sha256_hex(text: &str) -> String {
    hex(&Sha256::digest(text.as_bytes()))
}

/// A partial film: its header and the sums of every image pixel (row-major from the top).
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    pub header: PartHeader,
    pub sums: Vec<PixelSums>,
}

impl Part {
    /// The image of the samples it holds (each pixel's mean), linear RGB.
    pub fn mean(&self) -> Vec<[f32; 3]> {
        super::mean_of(&self.sums, self.header.spp().min(u32::MAX as u64) as u32)
    }

    /// The file's bytes (see the module comment).
    pub fn to_bytes(&self) -> Vec<u8> {
        encode(&self.header, |put| {
            for (p, s) in self.sums.iter().enumerate() {
                put(p, s);
            }
        })
    }

    /// Write atomically: the file is complete or untouched.
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::io::output::write_atomic(path, "partial film", &self.to_bytes())
    }

    /// Parse a part's bytes; `name` (the file) starts every message.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Self> {
        let (header, payload) = Self::check_bytes(bytes, name)?;
        let sums = payload
            .chunks_exact(PIXEL_BYTES)
            .map(decode_pixel)
            .collect();
        Ok(Self { header, sums })
    }

    /// Check a part's bytes (magic, version, checksum, header, payload size): its header and
    /// its payload (PIXEL_BYTES per pixel).
    pub fn check_bytes<'a>(bytes: &'a [u8], name: &str) -> Result<(PartHeader, &'a [u8])> {
        let fail = |what: String| Error::new(format!("{name}: {what}"));
        if bytes.len() < 8 || &bytes[..8] != MAGIC {
            return Err(fail(
                "not a luch partial film (no LUCHPART magic at the start)".into(),
            ));
        }
        if bytes.len() < 16 {
            return Err(fail(format!(
                "truncated: {} bytes, shorter than the 16-byte preamble",
                bytes.len()
            )));
        }
        let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
        let version = word(8);
        if version != FORMAT_VERSION {
            return Err(fail(format!(
                "partial-film format version {version}, but this luch ({}) reads version \
                 {FORMAT_VERSION}: re-render it, or merge it with the luch that wrote it",
                env!("CARGO_PKG_VERSION")
            )));
        }
        let hlen = word(12) as usize;
        if hlen > MAX_HEADER {
            return Err(fail(format!(
                "header length {hlen} bytes is past the {MAX_HEADER}-byte limit (a damaged file)"
            )));
        }
        if bytes.len() < 16 + hlen + 32 {
            return Err(fail(format!(
                "truncated: {} bytes, too short for its {hlen}-byte header and checksum",
                bytes.len()
            )));
        }
        let body = bytes.len() - 32;
        let digest = Sha256::digest(&bytes[..body]);
        if digest.as_slice() != &bytes[body..] {
            return Err(fail(
                "checksum mismatch: the file is truncated or damaged (re-render this shard)".into(),
            ));
        }
        let header: PartHeader = serde_json::from_slice(&bytes[16..16 + hlen])
            .map_err(|e| fail(format!("bad header: {e}")))?;
        check_ranges(&header.ranges).map_err(|e| fail(format!("header: {e}")))?;
        let pixels = header.width as u64 * header.height as u64;
        let payload = (body - 16 - hlen) as u64;
        if payload != pixels * PIXEL_BYTES as u64 {
            return Err(fail(format!(
                "{payload} bytes of sums for a {}x{} image, which needs {}",
                header.width,
                header.height,
                pixels * PIXEL_BYTES as u64
            )));
        }
        Ok((header, &bytes[16 + hlen..body]))
    }

    /// Read a part file.
    pub fn read(path: &Path) -> Result<Self> {
        let name = path.display().to_string();
        let bytes = crate::io::input::read_input(path, crate::io::input::MAX_PART_BYTES)
            .map_err(|e| Error::new(format!("{name}: cannot read partial film: {e}")))?;
        Self::from_bytes(&bytes, &name)
    }
}

/// A part file's bytes from its header and its sums, which `fill(put)` hands over as
/// `put(pixel, sums)` in any order, each pixel once (a film passes them tile by tile, so no
/// image-order copy of the sums is made).
pub fn encode(
    header: &PartHeader,
    fill: impl FnOnce(&mut dyn FnMut(usize, &PixelSums)),
) -> Vec<u8> {
    let json = serde_json::to_vec(header).expect("plain strings and numbers");
    let pixels = header.width as usize * header.height as usize;
    let at = 16 + json.len();
    let mut out = vec![0u8; at + pixels * PIXEL_BYTES + 32];
    out[..8].copy_from_slice(MAGIC);
    out[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    out[12..16].copy_from_slice(&(json.len() as u32).to_le_bytes());
    out[16..at].copy_from_slice(&json);
    fill(&mut |p: usize, s: &PixelSums| {
        let px = &mut out[at + p * PIXEL_BYTES..at + (p + 1) * PIXEL_BYTES];
        for (k, v) in s.sum.iter().chain(&s.sum_sq).enumerate() {
            px[16 * k..16 * k + 16].copy_from_slice(&v.to_le_bytes());
        }
    });
    let body = out.len() - 32;
    let digest = Sha256::digest(&out[..body]);
    out[body..].copy_from_slice(&digest);
    out
}

/// One pixel's sums from its PIXEL_BYTES bytes.
fn decode_pixel(px: &[u8]) -> PixelSums {
    let v = |k: usize| i128::from_le_bytes(px[16 * k..16 * k + 16].try_into().unwrap());
    PixelSums {
        sum: [v(0), v(1), v(2)],
        sum_sq: [v(3), v(4), v(5)],
    }
}

/// Ranges must be non-empty, sorted and disjoint.
fn check_ranges(ranges: &[[u32; 2]]) -> std::result::Result<(), String> {
    if ranges.is_empty() {
        return Err("no sample ranges".into());
    }
    for r in ranges {
        if r[0] >= r[1] {
            return Err(format!("empty sample range {}:{}", r[0], r[1]));
        }
    }
    for w in ranges.windows(2) {
        if w[0][1] > w[1][0] {
            return Err(format!(
                "sample ranges {}:{} and {}:{} are out of order or overlap",
                w[0][0], w[0][1], w[1][0], w[1][1]
            ));
        }
    }
    Ok(())
}

/// Sorted ranges with adjacent ones joined.
fn join_ranges(mut ranges: Vec<[u32; 2]>) -> Vec<[u32; 2]> {
    ranges.sort_unstable();
    let mut out: Vec<[u32; 2]> = Vec::with_capacity(ranges.len());
    for r in ranges {
        match out.last_mut() {
            Some(last) if last[1] == r[0] => last[1] = r[1],
            _ => out.push(r),
        }
    }
    out
}

/// What [`Merger::finish`] found beside the merged part.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MergeReport {
    /// Sample ranges of [0, total) that no part holds (the merge refuses them unless gaps are
    /// allowed).
    pub gaps: Vec<[u32; 2]>,
    /// The whole render's spp the gaps are counted against.
    pub total: u32,
}

/// Adds parts up one at a time (a merge of thousands of parts holds one part and the sum in
/// memory, not all of them). Every part must come from the same scene, settings, image size
/// and build as the first; no sample may be in two parts.
pub struct Merger {
    first_name: String,
    header: Option<PartHeader>,
    sums: Vec<PixelSums>,
    /// Every range added so far with the file it came from.
    ranges: Vec<([u32; 2], String)>,
    known_total: Option<u32>,
    seconds: f64,
}

impl Default for Merger {
    fn default() -> Self {
        Self::new()
    }
}

impl Merger {
    pub fn new() -> Self {
        Self {
            first_name: String::new(),
            header: None,
            sums: Vec::new(),
            ranges: Vec::new(),
            known_total: None,
            seconds: 0.0,
        }
    }

    /// Add `part`, read from the file `name` (for messages).
    pub fn add(&mut self, part: Part, name: &str) -> Result<()> {
        self.check(&part.header, name)?;
        self.accept(part.header, name, |sums| {
            for (a, b) in sums.iter_mut().zip(&part.sums) {
                a.add(b);
            }
        });
        Ok(())
    }

    /// Add the part file `path`, adding its sums straight from the file's bytes (the merge's
    /// memory is the running sum and one file).
    pub fn add_file(&mut self, path: &Path) -> Result<u64> {
        let name = path.display().to_string();
        let bytes = crate::io::input::read_input(path, crate::io::input::MAX_PART_BYTES)
            .map_err(|e| Error::new(format!("{name}: cannot read partial film: {e}")))?;
        let (header, payload) = Part::check_bytes(&bytes, &name)?;
        self.check(&header, &name)?;
        self.accept(header, &name, |sums| {
            for (a, px) in sums.iter_mut().zip(payload.chunks_exact(PIXEL_BYTES)) {
                a.add(&decode_pixel(px));
            }
        });
        Ok(bytes.len() as u64)
    }

    /// Record `h`'s ranges and let `add` add its sums into the running sum (zeros at first).
    fn accept(&mut self, h: PartHeader, name: &str, add: impl FnOnce(&mut [PixelSums])) {
        self.seconds += h.render_seconds;
        self.ranges
            .extend(h.ranges.iter().map(|r| (*r, name.to_string())));
        self.known_total = self.known_total.max(h.total_spp);
        if self.header.is_none() {
            self.first_name = name.to_string();
            self.sums = vec![PixelSums::default(); h.width as usize * h.height as usize];
            self.header = Some(h);
        }
        add(&mut self.sums);
    }

    /// Is `h` a part of the same render as the parts so far, with none of their samples?
    fn check(&self, h: &PartHeader, name: &str) -> Result<()> {
        if let Some(h0) = &self.header {
            let differ = |what: &str, a: &str, b: &str| {
                Error::new(format!(
                    "{name}: not a part of the same render as {}: {what} do not match ({b} \
                     here, {a} there)",
                    self.first_name
                ))
            };
            let short = |x: &str| x[..12.min(x.len())].to_string();
            if h.scene_hash != h0.scene_hash {
                return Err(differ(
                    "the scenes (content hashes)",
                    &format!("{} of {}", short(&h0.scene_hash), h0.scene),
                    &format!("{} of {}", short(&h.scene_hash), h.scene),
                ));
            }
            if h.settings_hash != h0.settings_hash || h.settings != h0.settings {
                let (a, b) = settings_diff(&h0.settings, &h.settings);
                return Err(differ("the render settings", &a, &b));
            }
            if (h.width, h.height) != (h0.width, h0.height) {
                return Err(differ(
                    "the image sizes",
                    &format!("{}x{}", h0.width, h0.height),
                    &format!("{}x{}", h.width, h.height),
                ));
            }
            if h.build != h0.build || h.luch_version != h0.luch_version {
                return Err(differ(
                    "the luch builds",
                    &format!("luch {} {}", h0.luch_version, h0.build),
                    &format!("luch {} {}", h.luch_version, h.build),
                ));
            }
        }
        // No sample in two parts.
        for r in &h.ranges {
            if let Some((o, other)) = self.ranges.iter().find(|(o, _)| o[0] < r[1] && r[0] < o[1]) {
                let what = if *o == *r {
                    "are the same samples (a duplicate part?)"
                } else {
                    "overlap"
                };
                return Err(Error::new(format!(
                    "{name}: samples {}:{} and {other}'s samples {}:{} {what}: every sample \
                     may be in only one part",
                    r[0], r[1], o[0], o[1]
                )));
            }
        }
        Ok(())
    }

    /// The merged part. Gaps in [0, total) — total the largest `total_spp` a part knew, else
    /// the end of the last range — are an error unless `allow_gaps`.
    pub fn finish(self, allow_gaps: bool) -> Result<(Part, MergeReport)> {
        let Some(h0) = self.header else {
            return Err(Error::new("merge: no partial films given"));
        };
        let ranges = join_ranges(self.ranges.iter().map(|x| x.0).collect());
        let end = ranges.last().map_or(0, |r| r[1]);
        let total = self.known_total.unwrap_or(end).max(end);
        let mut gaps = Vec::new();
        let mut at = 0;
        for r in &ranges {
            if r[0] > at {
                gaps.push([at, r[0]]);
            }
            at = r[1];
        }
        if total > at {
            gaps.push([at, total]);
        }
        if !gaps.is_empty() && !allow_gaps {
            return Err(Error::new(format!(
                "merge: no part holds samples {} of 0:{total} (re-render those shards, or pass \
                 --allow-gaps to merge what is there: the image then holds {} spp)",
                ranges_text(&gaps),
                ranges.iter().map(|r| (r[1] - r[0]) as u64).sum::<u64>()
            )));
        }
        let header = PartHeader {
            ranges,
            total_spp: self.known_total,
            render_seconds: self.seconds,
            ..h0
        };
        Ok((
            Part {
                header,
                sums: self.sums,
            },
            MergeReport { gaps, total },
        ))
    }
}

/// Merge parts held in memory (`names[k]` is part k's file): [`Merger`] over all of them.
pub fn merge(parts: Vec<Part>, names: &[String], allow_gaps: bool) -> Result<(Part, MergeReport)> {
    let mut m = Merger::new();
    for (p, name) in parts.into_iter().zip(names) {
        m.add(p, name)?;
    }
    m.finish(allow_gaps)
}

/// The first field where two settings texts differ, as (a's, b's) (whole texts when they are
/// short).
fn settings_diff(a: &str, b: &str) -> (String, String) {
    let fields = |s: &str| -> Vec<String> { s.split(", ").map(str::to_string).collect() };
    let (fa, fb) = (fields(a), fields(b));
    for (x, y) in fa.iter().zip(&fb) {
        if x != y {
            return (x.clone(), y.clone());
        }
    }
    (a.to_string(), b.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(ranges: Vec<[u32; 2]>) -> PartHeader {
        PartHeader {
            luch_version: "0".into(),
            build: "b".into(),
            scene: "s".into(),
            scene_hash: "00".into(),
            settings: "S { seed: 0, x: 1 }".into(),
            settings_hash: sha256_hex("S { seed: 0, x: 1 }"),
            width: 2,
            height: 1,
            ranges,
            total_spp: None,
            render_seconds: 1.5,
        }
    }

    fn part(ranges: Vec<[u32; 2]>, v: f32) -> Part {
        let mut s = PixelSums::default();
        s.add_sample([v, 2.0 * v, -v]);
        Part {
            header: header(ranges),
            sums: vec![s, PixelSums::default()],
        }
    }

    #[test]
    fn bytes_round_trip() {
        let p = part(vec![[0, 4], [8, 9]], 1.0 / 3.0);
        let q = Part::from_bytes(&p.to_bytes(), "p").unwrap();
        assert_eq!(p, q);
        assert_eq!(q.header.spp(), 5);
    }

    #[test]
    fn damage_anywhere_is_an_error() {
        let bytes = part(vec![[0, 4]], 0.5).to_bytes();
        for cut in [0, 7, 12, 20, bytes.len() / 2, bytes.len() - 1] {
            let e = Part::from_bytes(&bytes[..cut], "p.lpart")
                .unwrap_err()
                .to_string();
            assert!(e.starts_with("p.lpart: "), "{e}");
        }
        for at in [9, 16, bytes.len() - 40, bytes.len() - 5] {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            assert!(Part::from_bytes(&b, "p").is_err(), "flip at {at}");
        }
        let mut b = bytes.clone();
        b[8] = 9;
        let e = Part::from_bytes(&b, "p").unwrap_err().to_string();
        assert!(e.contains("format version 9"), "{e}");
    }

    #[test]
    fn merge_is_exact_in_any_order_and_grouping() {
        let names: Vec<String> = (0..3).map(|k| format!("p{k}")).collect();
        let ps = [
            part(vec![[0, 1]], 0.1),
            part(vec![[1, 2]], 1e-7),
            part(vec![[2, 3]], 3e5),
        ];
        let m = |v: Vec<Part>| merge(v, &names, false).unwrap().0;
        let a = m(vec![ps[0].clone(), ps[1].clone(), ps[2].clone()]);
        let b = m(vec![ps[2].clone(), ps[0].clone(), ps[1].clone()]);
        let ab = m(vec![ps[1].clone(), ps[0].clone()]);
        let c = m(vec![ps[2].clone(), ab]);
        assert_eq!(a, b);
        assert_eq!(a, c);
        assert_eq!(a.header.ranges, vec![[0, 3]]);
    }

    #[test]
    fn overlaps_duplicates_gaps_and_mismatches_are_refused() {
        let names: Vec<String> = vec!["a.lpart".into(), "b.lpart".into()];
        let e = merge(
            vec![part(vec![[0, 4]], 1.0), part(vec![[0, 4]], 1.0)],
            &names,
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("duplicate") && e.starts_with("b.lpart"), "{e}");
        let e = merge(
            vec![part(vec![[0, 4]], 1.0), part(vec![[3, 5]], 1.0)],
            &names,
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("overlap") && e.contains("b.lpart"), "{e}");
        let e = merge(
            vec![part(vec![[0, 4]], 1.0), part(vec![[6, 8]], 1.0)],
            &names,
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("samples 4:6"), "{e}");
        let (m, r) = merge(
            vec![part(vec![[0, 4]], 1.0), part(vec![[6, 8]], 1.0)],
            &names,
            true,
        )
        .unwrap();
        assert_eq!((m.header.spp(), r.gaps, r.total), (6, vec![[4, 6]], 8));
        let mut late = part(vec![[4, 8]], 1.0);
        late.header.total_spp = Some(12);
        let e = merge(vec![part(vec![[0, 4]], 1.0), late.clone()], &names, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("samples 8:12 of 0:12"), "{e}");
        let mut other = part(vec![[4, 8]], 1.0);
        other.header.settings = "S { seed: 1, x: 1 }".into();
        other.header.settings_hash = sha256_hex(&other.header.settings);
        let e = merge(vec![part(vec![[0, 4]], 1.0), other], &names, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("seed: 1") && e.contains("seed: 0"), "{e}");
        let mut other = part(vec![[4, 8]], 1.0);
        other.header.scene_hash = "ff".into();
        let e = merge(vec![part(vec![[0, 4]], 1.0), other], &names, false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("scene"), "{e}");
    }
}
