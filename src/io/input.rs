//! Input files: only regular files are read, and none larger than its kind's cap (issue 19:
//! `/dev/zero` as a mesh grew to gigabytes, a FIFO as a mesh blocked forever). The caps are
//! far above any real input of their kind and documented in docs/robustness.md.
//!
//! The checks are on the file's metadata (links followed) before it is opened, so a FIFO is
//! never opened (opening one blocks until a writer comes); the read itself stops one byte past
//! the cap, so a file that grows while it is read cannot exceed it either.

use std::io::{self, Read};
use std::path::Path;

const MIB: u64 = 1 << 20;
const GIB: u64 = 1 << 30;

/// A scene file (TOML, Mitsuba XML): text that names its meshes, not the meshes.
pub const MAX_SCENE_BYTES: u64 = 256 * MIB;
/// A mesh (OBJ, PLY, Mitsuba `.serialized`): 16 GiB holds far more triangles than a 24 GiB
/// machine can build a BVH over.
pub const MAX_MESH_BYTES: u64 = 16 * GIB;
/// A reference image (EXR, PFM): a 65,536² RGBA f32 EXR is 64 GiB, but the image cap
/// (`integrator::settings::MAX_PIXELS` pixels) keeps references at 2 GiB of f32 RGB; 4 GiB
/// leaves room for an EXR's alpha and tables.
pub const MAX_IMAGE_BYTES: u64 = 4 * GIB;
/// A `.npy` ray file or `.npz` archive: 16 GiB is 536 million rays.
pub const MAX_ARRAY_BYTES: u64 = 16 * GIB;
/// A partial film (`.lpart`): 96 bytes per pixel, and an image has at most
/// `integrator::settings::MAX_PIXELS` (2^27) pixels: 12 GiB, plus its header.
pub const MAX_PART_BYTES: u64 = 13 * GIB;
/// A CSV of `luch converge` rows.
pub const MAX_CSV_BYTES: u64 = 256 * MIB;

/// Is `path` a regular file of at most `max` bytes? The error says what it is instead.
pub fn check_input(path: &Path, max: u64) -> io::Result<u64> {
    let m = std::fs::metadata(path)?;
    let ft = m.file_type();
    if !ft.is_file() {
        let what = if ft.is_dir() {
            "a directory"
        } else {
            kind_of(&ft)
        };
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("is {what}, not a regular file"),
        ));
    }
    if m.len() > max {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!(
                "is {} bytes, more than this kind of input may be ({} bytes; see \
                 docs/robustness.md)",
                m.len(),
                max
            ),
        ));
    }
    Ok(m.len())
}

#[cfg(unix)]
fn kind_of(ft: &std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_char_device() {
        "a character device"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_socket() {
        "a socket"
    } else {
        "not a file"
    }
}

#[cfg(not(unix))]
fn kind_of(_: &std::fs::FileType) -> &'static str {
    "not a file"
}

/// The bytes of the regular file `path`, at most `max` of them (see [`check_input`]).
pub fn read_input(path: &Path, max: u64) -> io::Result<Vec<u8>> {
    let len = check_input(path, max)?;
    let f = std::fs::File::open(path)?;
    let mut bytes = Vec::with_capacity(len as usize);
    f.take(max + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > max {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("grew past {max} bytes while it was read"),
        ));
    }
    Ok(bytes)
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &Path, max: u64) -> io::Result<String> {
    String::from_utf8(read_input(path, max)?).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = good.iter().filter(|&&b| b == b'\n').count() + 1;
        let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = String::from_utf8_lossy(&good[start..]).chars().count() + 1;
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("is not UTF-8 text: line {line}, column {column} is not valid UTF-8"),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_devices_directories_and_large_files() {
        let e = read_input(Path::new("/dev/zero"), 100).unwrap_err();
        assert_eq!(e.to_string(), "is a character device, not a regular file");
        let e = read_input(Path::new("/"), 100).unwrap_err();
        assert_eq!(e.to_string(), "is a directory, not a regular file");
        let d = std::env::temp_dir().join(format!("luch-input-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("ten");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_input(&f, 10).unwrap(), b"0123456789");
        let e = read_input(&f, 9).unwrap_err().to_string();
        assert!(e.starts_with("is 10 bytes, more than"), "{e}");
        std::fs::write(&f, b"ok\xff").unwrap();
        let e = read_input_text(&f, 10).unwrap_err().to_string();
        assert_eq!(e, "is not UTF-8 text: line 1, column 3 is not valid UTF-8");
        std::fs::write(&f, b"a\n\xc3\xa9\nx\xc3\xa9\xff").unwrap();
        let e = read_input_text(&f, 20).unwrap_err().to_string();
        assert_eq!(e, "is not UTF-8 text: line 3, column 3 is not valid UTF-8");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
