//! NumPy `.npz` archives: a ZIP file whose members are `.npy` files (what `np.savez` writes).
//!
//! ZIP layout from PKWARE's APPNOTE.TXT (sections 4.3.7 local header, 4.3.12 central directory
//! header, 4.3.16 end of central directory record). luch writes every member stored
//! (method 0, no compression), with the CRC-32 and sizes in the local header (no data
//! descriptor) and a fixed 1980-01-01 timestamp, so the same arrays give the same bytes.
//! Members and archives of 4 GiB or more would need ZIP64, which is not implemented: both the
//! writer and the reader refuse them clearly. The reader takes sizes from the central
//! directory, so it also reads numpy's own `np.savez` output, whose local headers carry ZIP64
//! placeholders even for small members; it refuses deflated members (`np.savez_compressed`).

use super::npy::{
    check_shape, encode_header, le_chunks, read_npy, NpyArray, NpyElement, NpyError, NpyErrorKind,
};
use std::io::{self, Write};
use std::path::Path;

const LOCAL_SIG: u32 = 0x0403_4b50;
const CENTRAL_SIG: u32 = 0x0201_4b50;
const END_SIG: u32 = 0x0605_4b50;
/// Version needed to extract: 2.0 (plain stored/deflated members).
const VERSION: u16 = 20;
/// General-purpose flag bit 11: the name is UTF-8.
const FLAG_UTF8: u16 = 1 << 11;
/// MS-DOS date of 1980-01-01 (year-1980 << 9 | month << 5 | day); time 00:00:00 is 0.
const DOS_DATE: u16 = (1 << 5) | 1;
/// Largest size or offset a plain (non-ZIP64) field can hold; 0xFFFFFFFF itself means ZIP64.
const LIMIT32: u64 = 0xFFFF_FFFE;

type Streamer<'a> = Box<dyn Fn(&mut dyn FnMut(&[u8]) -> io::Result<()>) -> io::Result<()> + 'a>;

struct Member<'a> {
    /// The ZIP member name (`t.npy`).
    name: String,
    /// The `.npy` header for the data.
    header: Vec<u8>,
    /// Bytes of element data.
    data_len: u64,
    /// Streams the little-endian element bytes (the arrays are borrowed, not copied).
    data: Streamer<'a>,
}

/// Collects arrays (borrowed until [`finish`](Self::finish)) and writes them as an `.npz`.
///
/// ```no_run
/// # use luch::io::npz::NpzWriter;
/// let (t, prim) = (vec![1.0f32, 2.0], vec![0u32, 7]);
/// let mut w = NpzWriter::new();
/// w.add_f32("t", &[2], &t)?;
/// w.add_u32("prim", &[2], &prim)?;
/// w.finish(std::path::Path::new("hits.npz"))?;
/// # Ok::<(), luch::io::NpyError>(())
/// ```
#[derive(Default)]
pub struct NpzWriter<'a> {
    members: Vec<Member<'a>>,
}

impl<'a> NpzWriter<'a> {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add array `name` (numpy sees it as `np.load(path)[name]`; stored as `name.npy`).
    pub fn add<T: NpyElement>(
        &mut self,
        name: &str,
        shape: &[usize],
        data: &'a [T],
    ) -> Result<(), NpyError> {
        let bad = |why: &str| NpyError::input(format!("npz member name {name:?} {why}"));
        if name.is_empty() {
            return Err(bad("is empty"));
        }
        if name.contains(['/', '\\', '\0']) {
            return Err(bad("contains '/', '\\' or NUL"));
        }
        let file_name = if name.ends_with(".npy") {
            name.to_string()
        } else {
            format!("{name}.npy")
        };
        if file_name.len() > u16::MAX as usize {
            return Err(bad("is too long"));
        }
        if self.members.iter().any(|m| m.name == file_name) {
            return Err(bad("is added twice"));
        }
        check_shape(shape, data.len()).map_err(|e| e.in_file(name))?;
        let header = encode_header(T::DESCR, shape);
        let data_len = (data.len() as u64) * (T::DTYPE.size as u64);
        if header.len() as u64 + data_len > LIMIT32 {
            return Err(NpyError::unsupported(format!(
                "npz member {name:?} is 4 GiB or more, which needs ZIP64 (not supported): \
                 split the array"
            )));
        }
        self.members.push(Member {
            name: file_name,
            header,
            data_len,
            data: Box::new(move |sink| le_chunks(data, sink)),
        });
        Ok(())
    }

    pub fn add_f32(
        &mut self,
        name: &str,
        shape: &[usize],
        data: &'a [f32],
    ) -> Result<(), NpyError> {
        self.add(name, shape, data)
    }

    pub fn add_u32(
        &mut self,
        name: &str,
        shape: &[usize],
        data: &'a [u32],
    ) -> Result<(), NpyError> {
        self.add(name, shape, data)
    }

    pub fn add_u8(&mut self, name: &str, shape: &[usize], data: &'a [u8]) -> Result<(), NpyError> {
        self.add(name, shape, data)
    }

    /// Write the archive to `path` (errors name the file): built in memory, then written
    /// atomically (crate::io::output), so the file is complete or untouched.
    pub fn finish(self, path: &Path) -> Result<(), NpyError> {
        let name = path.display().to_string();
        let mut bytes = Vec::new();
        self.write_to(&mut bytes).map_err(|e| e.in_file(&name))?;
        super::output::write_atomic_io(path, &bytes).map_err(|e| NpyError::io(&name, "write", &e))
    }

    /// Write the archive to any writer (it need not seek).
    pub fn write_to<W: Write>(&self, w: &mut W) -> Result<(), NpyError> {
        let io_err = |e: io::Error| write_error(&e);
        let mut offset = 0u64;
        let mut central = Vec::new();
        if self.members.len() >= u16::MAX as usize {
            return Err(NpyError::unsupported(
                "an npz with 65535 or more members needs ZIP64 (not supported)",
            ));
        }
        for m in &self.members {
            if offset > LIMIT32 {
                return Err(NpyError::unsupported(
                    "the npz would reach 4 GiB, which needs ZIP64 (not supported): \
                     write fewer or smaller arrays per file",
                ));
            }
            // First pass: the CRC, which the local header needs before the data.
            let mut crc = crc32fast::Hasher::new();
            crc.update(&m.header);
            (m.data)(&mut |b| {
                crc.update(b);
                Ok(())
            })
            .map_err(io_err)?;
            let crc = crc.finalize();
            let size = (m.header.len() as u64 + m.data_len) as u32;
            let flags = if m.name.is_ascii() { 0 } else { FLAG_UTF8 };
            let name = m.name.as_bytes();

            let mut local = Vec::with_capacity(30 + name.len());
            put32(&mut local, LOCAL_SIG);
            put16(&mut local, VERSION);
            put16(&mut local, flags);
            put16(&mut local, 0); // method: stored
            put16(&mut local, 0); // time
            put16(&mut local, DOS_DATE);
            put32(&mut local, crc);
            put32(&mut local, size); // compressed
            put32(&mut local, size); // uncompressed
            put16(&mut local, name.len() as u16);
            put16(&mut local, 0); // extra length
            local.extend_from_slice(name);
            w.write_all(&local).map_err(io_err)?;
            w.write_all(&m.header).map_err(io_err)?;
            (m.data)(&mut |b| w.write_all(b)).map_err(io_err)?;

            put32(&mut central, CENTRAL_SIG);
            put16(&mut central, VERSION); // made by: MS-DOS/FAT attributes, spec 2.0
            put16(&mut central, VERSION);
            put16(&mut central, flags);
            put16(&mut central, 0);
            put16(&mut central, 0);
            put16(&mut central, DOS_DATE);
            put32(&mut central, crc);
            put32(&mut central, size);
            put32(&mut central, size);
            put16(&mut central, name.len() as u16);
            put16(&mut central, 0); // extra
            put16(&mut central, 0); // comment
            put16(&mut central, 0); // disk number start
            put16(&mut central, 0); // internal attributes
            put32(&mut central, 0); // external attributes
            put32(&mut central, offset as u32);
            central.extend_from_slice(name);

            offset += local.len() as u64 + size as u64;
        }
        if offset + central.len() as u64 > LIMIT32 {
            return Err(NpyError::unsupported(
                "the npz would reach 4 GiB, which needs ZIP64 (not supported): \
                 write fewer or smaller arrays per file",
            ));
        }
        let n = self.members.len() as u16;
        let mut end = Vec::with_capacity(22);
        put32(&mut end, END_SIG);
        put16(&mut end, 0); // this disk
        put16(&mut end, 0); // disk with the central directory
        put16(&mut end, n);
        put16(&mut end, n);
        put32(&mut end, central.len() as u32);
        put32(&mut end, offset as u32);
        put16(&mut end, 0); // comment length
        w.write_all(&central).map_err(io_err)?;
        w.write_all(&end).map_err(io_err)
    }
}

fn write_error(e: &io::Error) -> NpyError {
    NpyError::new(NpyErrorKind::Io(format!("cannot write: {e}")))
}

fn put16(v: &mut Vec<u8>, x: u16) {
    v.extend_from_slice(&x.to_le_bytes());
}

fn put32(v: &mut Vec<u8>, x: u32) {
    v.extend_from_slice(&x.to_le_bytes());
}

fn get16(b: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?))
}

fn get32(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Read every member of the `.npz` at `path`, in archive order, named as numpy names them
/// (the member file name without `.npy`). Errors name the file and the member.
pub fn read_npz(path: &Path) -> Result<Vec<(String, NpyArray)>, NpyError> {
    let name = path.display().to_string();
    let bytes = super::input::read_input(path, super::input::MAX_ARRAY_BYTES)
        .map_err(|e| NpyError::io(&name, "read", &e))?;
    read_npz_bytes(&bytes).map_err(|e| e.in_file(&name))
}

/// [`read_npz`] for an archive in memory.
pub fn read_npz_bytes(bytes: &[u8]) -> Result<Vec<(String, NpyArray)>, NpyError> {
    let corrupt = |what: &str| NpyError::format(format!("not a valid npz/ZIP archive: {what}"));
    // The end record is the last 22 bytes plus a comment of up to 65535 bytes.
    let lowest = bytes.len().saturating_sub(22 + u16::MAX as usize);
    let end = (lowest..=bytes.len().saturating_sub(22))
        .rev()
        .find(|&i| {
            get32(bytes, i) == Some(END_SIG)
                && get16(bytes, i + 20).map(|c| i + 22 + c as usize) == Some(bytes.len())
        })
        .ok_or_else(|| corrupt("no end-of-central-directory record"))?;
    let field16 = |at| get16(bytes, end + at).expect("inside the end record");
    let field32 = |at| get32(bytes, end + at).expect("inside the end record");
    let (count, cd_size, cd_offset) = (field16(10), field32(12), field32(16));
    if count == u16::MAX || cd_size == u32::MAX || cd_offset == u32::MAX {
        return Err(NpyError::unsupported(
            "ZIP64 archive (4 GiB or 65535+ members): not supported",
        ));
    }
    if field16(4) != 0 || field16(6) != 0 || field16(8) != count {
        return Err(NpyError::unsupported(
            "multi-disk ZIP archives are not supported",
        ));
    }
    let mut members = Vec::with_capacity(count as usize);
    let mut at = cd_offset as usize;
    for _ in 0..count {
        if get32(bytes, at) != Some(CENTRAL_SIG) {
            return Err(corrupt("central directory entry missing"));
        }
        let f16 = |o| get16(bytes, at + o).ok_or_else(|| corrupt("central directory cut off"));
        let f32_ = |o| get32(bytes, at + o).ok_or_else(|| corrupt("central directory cut off"));
        let (flags, method, crc) = (f16(8)?, f16(10)?, f32_(16)?);
        let (csize, usize_) = (f32_(20)?, f32_(24)?);
        let (name_len, extra_len, comment_len) = (f16(28)? as usize, f16(30)?, f16(32)?);
        let local_at = f32_(42)?;
        let raw_name = bytes
            .get(at + 46..at + 46 + name_len)
            .ok_or_else(|| corrupt("central directory cut off"))?;
        let member = if flags & FLAG_UTF8 != 0 {
            String::from_utf8_lossy(raw_name).into_owned()
        } else {
            raw_name.iter().map(|&b| b as char).collect()
        };
        at += 46 + name_len + extra_len as usize + comment_len as usize;

        let err = |e: NpyError| e.in_file(&member);
        if flags & 1 != 0 {
            return Err(err(NpyError::unsupported("member is encrypted")));
        }
        match method {
            0 => {}
            8 => {
                return Err(err(NpyError::unsupported(
                    "member is deflate-compressed (np.savez_compressed); luch reads only \
                     stored members: write it with np.savez",
                )))
            }
            m => {
                return Err(err(NpyError::unsupported(format!(
                    "member uses ZIP compression method {m}; luch reads only stored members"
                ))))
            }
        }
        if csize == u32::MAX || usize_ == u32::MAX || local_at == u32::MAX {
            return Err(err(NpyError::unsupported(
                "member is 4 GiB or more (ZIP64): not supported",
            )));
        }
        if csize != usize_ {
            return Err(err(corrupt(
                "stored member with different packed and unpacked sizes",
            )));
        }
        let local_at = local_at as usize;
        if get32(bytes, local_at) != Some(LOCAL_SIG) {
            return Err(err(corrupt("local header missing")));
        }
        // Sizes come from the central directory; the local header only says where data starts.
        let skip = |o| get16(bytes, local_at + o).map(usize::from);
        let start = match (skip(26), skip(28)) {
            (Some(n), Some(e)) => local_at + 30 + n + e,
            _ => return Err(err(corrupt("local header cut off"))),
        };
        let data = bytes.get(start..start + csize as usize).ok_or_else(|| {
            err(NpyError::new(NpyErrorKind::Truncated {
                what: "the archive member".into(),
                expected: csize as u64,
                found: bytes.len().saturating_sub(start) as u64,
            }))
        })?;
        if crc32fast::hash(data) != crc {
            return Err(err(corrupt("CRC-32 mismatch (corrupt member)")));
        }
        let Some(array_name) = member.strip_suffix(".npy") else {
            return Err(err(NpyError::unsupported("member is not an .npy array")));
        };
        let array = read_npy(data).map_err(err)?;
        members.push((array_name.to_string(), array));
    }
    Ok(members)
}
