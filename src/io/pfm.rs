//! Portable float maps (`.pfm`): linear float images from other renderers and shared data.
//!
//! The format (as written by HDRShop/pbrt/Mitsuba tools): a text header `PF` (RGB) or `Pf`
//! (grey), whitespace, `WIDTH HEIGHT`, whitespace, a scale whose sign gives the byte order
//! (negative = little-endian, positive = big-endian), exactly one whitespace byte, then
//! `WIDTH × HEIGHT × channels` float32 values, **bottom row first**, left to right. luch's
//! images are row 0 = top, so rows are flipped on the way in and out. The magnitude of the scale
//! is ignored on reading (values are taken as stored) and written as 1.

use crate::{Error, Result};
use std::path::Path;

/// Encode an RGB image (row 0 = top) as a little-endian PFM (`PF`, scale -1, bottom row first).
pub fn encode_pfm(width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<Vec<u8>> {
    let n = width as usize * height as usize;
    if rgb.len() != n {
        return Err(Error::new(format!(
            "PFM: {} pixels given for a {width}x{height} image ({n} expected)",
            rgb.len()
        )));
    }
    let header = format!("PF\n{width} {height}\n-1.0\n");
    let mut out = Vec::with_capacity(header.len() + 12 * n);
    out.extend_from_slice(header.as_bytes());
    for y in (0..height as usize).rev() {
        for p in &rgb[y * width as usize..(y + 1) * width as usize] {
            for c in p {
                out.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    Ok(out)
}

/// Write `rgb` (row 0 = top) to `path` as a little-endian PFM.
pub fn write_pfm(path: &Path, width: u32, height: u32, rgb: &[[f32; 3]]) -> Result<()> {
    let bytes = encode_pfm(width, height, rgb)?;
    std::fs::write(path, bytes)
        .map_err(|e| Error::new(format!("{}: cannot write PFM: {e}", path.display())))
}

/// Read a PFM file as linear RGB (row 0 = top): (width, height, pixels). Grey maps (`Pf`) are
/// expanded to three equal channels.
pub fn read_pfm(path: &Path) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let bytes = crate::io::input::read_input(path, crate::io::input::MAX_IMAGE_BYTES)
        .map_err(|e| Error::new(format!("{}: cannot read PFM: {e}", path.display())))?;
    decode_pfm(&bytes).map_err(|e| Error::new(format!("{}: {e}", path.display())))
}

/// Decode PFM bytes (see [`read_pfm`]); errors say what was expected, without a file name.
pub fn decode_pfm(bytes: &[u8]) -> Result<(u32, u32, Vec<[f32; 3]>)> {
    let mut pos = 0usize;
    let magic = token(bytes, &mut pos, "the magic 'PF' or 'Pf'")?;
    let channels = match magic {
        b"PF" => 3,
        b"Pf" => 1,
        m => {
            return Err(Error::new(format!(
                "not a PFM file: magic '{}' (expected 'PF' or 'Pf')",
                String::from_utf8_lossy(&m[..m.len().min(8)])
            )))
        }
    };
    let width = dimension(token(bytes, &mut pos, "the width")?, "width")?;
    let height = dimension(token(bytes, &mut pos, "the height")?, "height")?;
    let scale_tok = token(bytes, &mut pos, "the scale")?;
    let scale = std::str::from_utf8(scale_tok)
        .ok()
        .and_then(|s| s.parse::<f32>().ok())
        .filter(|s| s.is_finite() && *s != 0.0)
        .ok_or_else(|| {
            Error::new(format!(
                "PFM scale '{}' is not a finite non-zero number",
                String::from_utf8_lossy(scale_tok)
            ))
        })?;
    // Exactly one whitespace byte separates the header from the raster.
    match bytes.get(pos) {
        Some(b) if b.is_ascii_whitespace() => pos += 1,
        _ => return Err(Error::new("PFM header must end with one whitespace byte")),
    }
    let little = scale < 0.0;
    let (w, h) = (width as usize, height as usize);
    let want = w
        .checked_mul(h)
        .and_then(|n| n.checked_mul(4 * channels))
        .ok_or_else(|| Error::new(format!("PFM size {width}x{height} is too large")))?;
    let data = &bytes[pos..];
    if data.len() != want {
        return Err(Error::new(format!(
            "PFM raster has {} bytes, expected {want} for {width}x{height}x{channels} float32",
            data.len()
        )));
    }
    let value = |i: usize| {
        let b: [u8; 4] = data[4 * i..4 * i + 4].try_into().expect("4 bytes");
        if little {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut rgb = vec![[0.0f32; 3]; w * h];
    for (file_row, y) in (0..h).rev().enumerate() {
        for x in 0..w {
            let i = (file_row * w + x) * channels;
            rgb[y * w + x] = if channels == 3 {
                [value(i), value(i + 1), value(i + 2)]
            } else {
                [value(i); 3]
            };
        }
    }
    Ok((width, height, rgb))
}

/// The next whitespace-separated header token (at most 64 bytes: headers are short).
fn token<'a>(bytes: &'a [u8], pos: &mut usize, what: &str) -> Result<&'a [u8]> {
    while *pos < bytes.len() && bytes[*pos].is_ascii_whitespace() {
        *pos += 1;
    }
    let start = *pos;
    while *pos < bytes.len() && !bytes[*pos].is_ascii_whitespace() && *pos - start < 64 {
        *pos += 1;
    }
    if start == *pos {
        return Err(Error::new(format!(
            "PFM header ends before {what} (truncated file?)"
        )));
    }
    Ok(&bytes[start..*pos])
}

fn dimension(tok: &[u8], what: &str) -> Result<u32> {
    std::str::from_utf8(tok)
        .ok()
        .and_then(|s| s.parse::<u32>().ok())
        .filter(|&v| v > 0)
        .ok_or_else(|| {
            Error::new(format!(
                "PFM {what} '{}' is not a positive integer",
                String::from_utf8_lossy(tok)
            ))
        })
}
