//! Mitsuba's `.serialized` mesh files: reader and writer.
//!
//! Layout (Mitsuba 3, `src/shapes/serialized.cpp`, its format description and loader; the
//! same as Mitsuba 0.5/0.6 `TriMesh` serialization). Everything is little-endian.
//!
//! ```text
//! per mesh:  u16 0x041C, u16 version (3 or 4), then one zlib stream holding
//!              u32 flags      0x0001 vertex normals, 0x0002 texcoords, 0x0008 vertex colors,
//!                             0x0010 face normals hint, 0x1000 single / 0x2000 double precision
//!              name           (version 4 only) UTF-8 bytes up to a NUL
//!              u64 vertices, u64 triangles
//!              positions (3 floats a vertex), [normals (3)], [texcoords (2)], [colors (3)]
//!              triangles (3 × u32 each)
//! at the end: the file offset of each mesh (u64 in version 4, u32 in version 3; the first is
//!             0), then u32 mesh count
//! ```
//!
//! As in Mitsuba, mesh 0 is read from byte 4 without consulting the end-of-file dictionary (so
//! a single-mesh file without one loads), and any other index through the dictionary; the
//! floats are `f64` when flag 0x2000 is set and `f32` otherwise. Vertex colors are skipped
//! (luch has no use for them). A mesh with no triangles is returned as it is (Mitsuba 3.9.1
//! loads and renders such a file; the caller decides). `shape_index` equal to the mesh count is
//! an error (Mitsuba checks `>` and then fails on a short read). Stricter than Mitsuba, because
//! each of these is a damaged or misread file rather than a mesh: both precision flags at once;
//! a dictionary offset that does not point at a mesh header; a zlib stream that holds more or
//! fewer bytes than the flags and counts describe (that is also how an unknown layout flag such
//! as 0x0004 tangents shows up), or whose Adler-32 checksum fails; a triangle index ≥ the vertex
//! count; a position, normal or texcoord that is not a finite `f32` (a double beyond the `f32`
//! range included); more than 2^32 − 1 vertices (u32 indices cannot address them).
//!
//! Checked against Mitsuba 3.9.1 (PyPI `mitsuba`, `scalar_rgb`): files from `write_serialized`
//! (single and double, every attribute combination, four meshes) load there with bit-identical
//! positions, faces and texcoords, and hand-made version-3 and dictionary-less files read the
//! same in both.
//!
//! Memory follows the data, not the header: arrays grow as decompressed records arrive, so a
//! header claiming 2^60 triangles costs only the bytes the stream really holds before the error.

use std::fmt;
use std::io::Write;
use std::path::Path;

use flate2::{Compression, Decompress, FlushDecompress, Status};

use crate::{Error, Result};

const MAGIC: u16 = 0x041C;
/// The magic read byte-swapped: what files of pre-0.3 Mitsuba versions start with (Mitsuba
/// 0.5's loader asks for a re-import then); named so the error can say so.
const OLD_MAGIC: u16 = 0x1C04;
const V3: u16 = 3;
const V4: u16 = 4;

const HAS_NORMALS: u32 = 0x0001;
const HAS_TEXCOORDS: u32 = 0x0002;
const HAS_COLORS: u32 = 0x0008;
const FACE_NORMALS: u32 = 0x0010;
const SINGLE: u32 = 0x1000;
const DOUBLE: u32 = 0x2000;

/// Longest mesh name accepted: real names are short, and a stream of non-NUL bytes must not
/// grow a string without bound.
const MAX_NAME: usize = 1 << 16;
/// Decompressed bytes inflated at a time.
const WINDOW: usize = 1 << 15;
/// Records decoded per chunk of an array.
const RECORDS: usize = 4096;

/// One mesh of a `.serialized` file, as stored: no `to_world` applied, no normals computed
/// (Mitsuba 3 computes smooth vertex normals when a mesh has none, unless `face_normals`).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SerializedMesh {
    /// The stored name (version 4); empty for version 3, which stores none.
    pub name: String,
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals as stored (not renormalised), when flag 0x0001 is set.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex texture coordinates, when flag 0x0002 is set.
    pub uvs: Option<Vec<[f32; 2]>>,
    pub triangles: Vec<[u32; 3]>,
    /// Flag 0x0010: the file asks for face normals. Mitsuba 0.5 obeyed it; Mitsuba 3 ignores
    /// it (3.9.1 computes vertex normals for such a mesh unless the shape says
    /// `face_normals = true`), so a front end matching Mitsuba 3 ignores it too.
    pub face_normals_hint: bool,
}

/// Read mesh `shape_index` of the file at `path`. Errors name the file, the mesh index, the
/// byte offset and what was wrong.
pub fn load_serialized(path: &Path, shape_index: u32) -> Result<SerializedMesh> {
    let bytes = crate::io::input::read_input(path, crate::io::input::MAX_MESH_BYTES)
        .map_err(|e| Error::new(format!("{}: cannot read: {e}", path.display())))?;
    parse_serialized(&bytes, shape_index, &path.display().to_string())
}

/// Read mesh `shape_index` of a `.serialized` file's bytes; `source` names the file in errors.
///
/// Errors read `SOURCE: mesh I: byte B: WHAT` for faults in the uncompressed framing (file
/// header, dictionary, mesh headers) and `SOURCE: mesh I: byte B (decompressed offset D): WHAT`
/// for faults inside a mesh's zlib stream, where B is the stream's start in the file and D the
/// offset of the faulty record in its decompressed bytes (for corrupt or truncated zlib data B is
/// where inflation stopped instead). Never panics, whatever the bytes.
pub fn parse_serialized(bytes: &[u8], shape_index: u32, source: &str) -> Result<SerializedMesh> {
    let ctx = Ctx {
        source,
        index: shape_index,
    };
    let version = file_version(bytes, &ctx)?;
    let (start, end) = if shape_index == 0 {
        (4, bytes.len())
    } else {
        locate(bytes, version, &ctx)?
    };
    let mut z = Inflater::new(&bytes[start..end], start as u64);
    read_mesh(&mut z, version, &ctx)
}

/// Write `meshes` as one version-4 `.serialized` file with its end-of-file dictionary, floats in
/// `f64` when `double` (exact: every `f32` is an `f64`), else `f32`.
///
/// ```
/// use luch::scene::format::serialized::{parse_serialized, write_serialized, SerializedMesh};
/// let tri = SerializedMesh {
///     name: "tri".into(),
///     positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
///     triangles: vec![[0, 1, 2]],
///     ..Default::default()
/// };
/// let bytes = write_serialized(&[tri.clone()], false);
/// assert_eq!(parse_serialized(&bytes, 0, "tri.serialized")?, tri);
/// let e = parse_serialized(&bytes, 1, "tri.serialized").unwrap_err();
/// assert!(e.to_string().starts_with("tri.serialized: mesh 1: byte "));
/// # Ok::<(), luch::Error>(())
/// ```
///
/// # Panics
/// If a mesh's `normals` or `uvs` differ in length from its `positions`, or its name contains
/// a NUL byte (the format ends names at NUL); these are caller bugs, not file contents.
pub fn write_serialized(meshes: &[SerializedMesh], double: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::with_capacity(meshes.len());
    for m in meshes {
        offsets.push(out.len() as u64);
        out.extend_from_slice(&MAGIC.to_le_bytes());
        out.extend_from_slice(&V4.to_le_bytes());
        let payload = mesh_payload(m, double);
        let mut enc = flate2::write::ZlibEncoder::new(out, Compression::default());
        enc.write_all(&payload)
            .expect("compressing into a Vec cannot fail");
        out = enc.finish().expect("compressing into a Vec cannot fail");
    }
    for o in offsets {
        out.extend_from_slice(&o.to_le_bytes());
    }
    let count = u32::try_from(meshes.len()).expect("at most 2^32 - 1 meshes in one file");
    out.extend_from_slice(&count.to_le_bytes());
    out
}

/// The decompressed bytes of one mesh (flags, name, counts, arrays).
fn mesh_payload(m: &SerializedMesh, double: bool) -> Vec<u8> {
    let n = m.positions.len();
    if let Some(normals) = &m.normals {
        assert_eq!(
            normals.len(),
            n,
            "mesh `{}`: one normal per position",
            m.name
        );
    }
    if let Some(uvs) = &m.uvs {
        assert_eq!(uvs.len(), n, "mesh `{}`: one uv per position", m.name);
    }
    assert!(
        !m.name.as_bytes().contains(&0),
        "mesh `{}`: a name cannot contain NUL",
        m.name
    );
    let mut flags = if double { DOUBLE } else { SINGLE };
    if m.normals.is_some() {
        flags |= HAS_NORMALS;
    }
    if m.uvs.is_some() {
        flags |= HAS_TEXCOORDS;
    }
    if m.face_normals_hint {
        flags |= FACE_NORMALS;
    }
    let mut p = Vec::new();
    p.extend_from_slice(&flags.to_le_bytes());
    p.extend_from_slice(m.name.as_bytes());
    p.push(0);
    p.extend_from_slice(&(n as u64).to_le_bytes());
    p.extend_from_slice(&(m.triangles.len() as u64).to_le_bytes());
    let mut floats = |values: &[f32]| {
        for &v in values {
            if double {
                p.extend_from_slice(&(v as f64).to_le_bytes());
            } else {
                p.extend_from_slice(&v.to_le_bytes());
            }
        }
    };
    m.positions.iter().for_each(|v| floats(v));
    m.normals.iter().flatten().for_each(|v| floats(v));
    m.uvs.iter().flatten().for_each(|v| floats(v));
    for t in &m.triangles {
        for i in t {
            p.extend_from_slice(&i.to_le_bytes());
        }
    }
    p
}

// ---------------------------------------------------------------------------------------------
// Framing: file header and end-of-file dictionary

/// Who is reading what, for error messages.
struct Ctx<'a> {
    source: &'a str,
    index: u32,
}

impl Ctx<'_> {
    /// A fault at file offset `byte`.
    fn at(&self, byte: u64, what: impl fmt::Display) -> Error {
        Error::new(format!(
            "{}: mesh {}: byte {byte}: {what}",
            self.source, self.index
        ))
    }

    /// A fault at `offset` in the decompressed bytes of the zlib stream starting at `start`.
    fn inside(&self, start: u64, offset: u64, what: impl fmt::Display) -> Error {
        Error::new(format!(
            "{}: mesh {}: byte {start} (decompressed offset {offset}): {what}",
            self.source, self.index
        ))
    }
}

fn u16_at(bytes: &[u8], at: usize) -> Option<u16> {
    Some(u16::from_le_bytes(bytes.get(at..at + 2)?.try_into().ok()?))
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?))
}

fn u64_at(bytes: &[u8], at: usize) -> Option<u64> {
    Some(u64::from_le_bytes(bytes.get(at..at + 8)?.try_into().ok()?))
}

/// Check the file header; return the format version.
fn file_version(bytes: &[u8], ctx: &Ctx) -> Result<u16> {
    let (Some(magic), Some(version)) = (u16_at(bytes, 0), u16_at(bytes, 2)) else {
        return Err(ctx.at(
            0,
            format!(
                "the file has {} bytes, too short for the 4-byte header",
                bytes.len()
            ),
        ));
    };
    match magic {
        MAGIC => {}
        OLD_MAGIC => {
            return Err(ctx.at(
                0,
                "a .serialized file of a pre-0.3 Mitsuba (magic 0x1C04): re-export it with a current Mitsuba",
            ))
        }
        _ => {
            return Err(ctx.at(
                0,
                format!("not a Mitsuba .serialized file (magic 0x{magic:04X}, expected 0x041C)"),
            ))
        }
    }
    if version != V3 && version != V4 {
        return Err(ctx.at(
            2,
            format!("format version {version} is not supported (luch reads versions 3 and 4)"),
        ));
    }
    Ok(version)
}

/// Find mesh `ctx.index` (> 0) through the end-of-file dictionary: the start of its zlib stream
/// and the end of the mesh data (the dictionary's start).
fn locate(bytes: &[u8], version: u16, ctx: &Ctx) -> Result<(usize, usize)> {
    let len = bytes.len();
    // The file header (4 bytes) precedes everything, so the count is past it.
    if len < 8 {
        return Err(ctx.at(
            len as u64,
            format!("the file has {len} bytes, too short for the end-of-file mesh dictionary"),
        ));
    }
    let count_at = len - 4;
    let count = u32_at(bytes, count_at).unwrap_or(0);
    if ctx.index >= count {
        let held = match count {
            0 => "no meshes".to_string(),
            1 => "1 mesh (index 0)".to_string(),
            n => format!("{n} meshes (indices 0 to {})", n - 1),
        };
        return Err(ctx.at(
            count_at as u64,
            format!(
                "shape_index {} is out of range: the file's dictionary lists {held}",
                ctx.index
            ),
        ));
    }
    let entry: usize = if version == V4 { 8 } else { 4 };
    let dict_bytes = count as u64 * entry as u64 + 4;
    if dict_bytes > (len - 4) as u64 {
        return Err(ctx.at(
            count_at as u64,
            format!(
                "the end-of-file dictionary lists {count} meshes, {dict_bytes} bytes, more than \
                 the {len}-byte file holds after its header"
            ),
        ));
    }
    let dict_start = len - dict_bytes as usize;
    let entry_at = dict_start + ctx.index as usize * entry;
    let offset = if version == V4 {
        u64_at(bytes, entry_at)
    } else {
        u32_at(bytes, entry_at).map(u64::from)
    }
    .unwrap_or(u64::MAX);
    if offset.checked_add(4).is_none_or(|e| e > dict_start as u64) {
        return Err(ctx.at(
            entry_at as u64,
            format!(
                "the dictionary puts mesh {} at byte {offset}, outside the mesh data (bytes 0 to {dict_start})",
                ctx.index
            ),
        ));
    }
    let at = offset as usize;
    let (magic, v) = (u16_at(bytes, at), u16_at(bytes, at + 2));
    if magic != Some(MAGIC) || v != Some(version) {
        return Err(ctx.at(
            offset,
            format!(
                "the dictionary puts mesh {} here, but there is no mesh header (0x041C, version {version})",
                ctx.index
            ),
        ));
    }
    Ok((at + 4, dict_start))
}

// ---------------------------------------------------------------------------------------------
// One mesh's zlib stream

/// Why inflation could not deliver more bytes, other than the stream ending.
enum ZFault {
    /// The input ran out before the stream's end.
    Truncated,
    /// Invalid deflate data or a failed Adler-32 checksum.
    Corrupt(String),
}

/// Buffered inflation of one zlib stream, remembering where it is for messages.
struct Inflater<'a> {
    z: Decompress,
    input: &'a [u8],
    /// File offset of `input[0]`.
    start: u64,
    window: Vec<u8>,
    /// Unread part of `window`.
    pos: usize,
    len: usize,
    /// The stream has ended (and its checksum matched).
    ended: bool,
    /// Decompressed bytes handed out so far.
    consumed: u64,
}

impl<'a> Inflater<'a> {
    fn new(input: &'a [u8], start: u64) -> Self {
        Self {
            z: Decompress::new(true),
            input,
            start,
            window: vec![0; WINDOW],
            pos: 0,
            len: 0,
            ended: false,
            consumed: 0,
        }
    }

    /// File offset up to which the compressed input has been consumed.
    fn file_pos(&self) -> u64 {
        self.start + self.z.total_in()
    }

    /// Refill the (empty) window; leaves it empty only at the stream's end.
    fn refill(&mut self) -> std::result::Result<(), ZFault> {
        self.pos = 0;
        self.len = 0;
        while self.len == 0 && !self.ended {
            let (in0, out0) = (self.z.total_in(), self.z.total_out());
            let rest = self.input.get(in0 as usize..).unwrap_or(&[]);
            let status = self
                .z
                .decompress(rest, &mut self.window, FlushDecompress::None)
                .map_err(|e| ZFault::Corrupt(e.to_string()))?;
            let (read, written) = (self.z.total_in() - in0, self.z.total_out() - out0);
            self.len = written as usize;
            match status {
                Status::StreamEnd => self.ended = true,
                // With room for output, inflation stalls only when it needs more input.
                _ if read == 0 && written == 0 => return Err(ZFault::Truncated),
                _ => {}
            }
        }
        Ok(())
    }

    /// Copy up to `out.len()` bytes; fewer only when the stream ends.
    fn read(&mut self, out: &mut [u8]) -> std::result::Result<usize, ZFault> {
        let mut filled = 0;
        while filled < out.len() {
            if self.pos == self.len {
                if self.ended {
                    break;
                }
                self.refill()?;
                continue;
            }
            let n = (self.len - self.pos).min(out.len() - filled);
            out[filled..filled + n].copy_from_slice(&self.window[self.pos..self.pos + n]);
            self.pos += n;
            filled += n;
            self.consumed += n as u64;
        }
        Ok(filled)
    }

    /// The error for a zlib-level fault met while reading `what`.
    fn fault(&self, ctx: &Ctx, fault: ZFault, what: &str) -> Error {
        match fault {
            ZFault::Truncated => ctx.at(
                self.file_pos(),
                format!(
                    "the file ends inside the mesh's zlib stream (reading {what}, decompressed offset {})",
                    self.consumed
                ),
            ),
            // Not `what`: one refill may inflate far ahead of the reader, so the fault is placed
            // by what inflation had produced.
            ZFault::Corrupt(m) => ctx.at(
                self.file_pos(),
                format!(
                    "corrupt zlib data (invalid deflate data or a failed Adler-32 checksum) after \
                     {} decompressed bytes: {m}",
                    self.z.total_out()
                ),
            ),
        }
    }

    /// Exactly `out.len()` bytes of `what`, or an error saying the stream ended early.
    fn exact(&mut self, ctx: &Ctx, out: &mut [u8], what: &str) -> Result<()> {
        let at = self.consumed;
        let got = self.read(out).map_err(|f| self.fault(ctx, f, what))?;
        if got < out.len() {
            return Err(ctx.inside(
                self.start,
                at,
                format!("the zlib stream ends inside {what}"),
            ));
        }
        Ok(())
    }

    /// `count` records of `rec` bytes each, decoded one by one; `decode` gets the record number
    /// and bytes and says what is wrong with a bad record. Memory grows with the records that
    /// really arrive, whatever `count` claims.
    fn array<T>(
        &mut self,
        ctx: &Ctx,
        count: u64,
        rec: usize,
        what: &str,
        mut decode: impl FnMut(u64, &[u8]) -> std::result::Result<T, String>,
    ) -> Result<Vec<T>> {
        let section = self.consumed;
        let mut out = Vec::with_capacity(count.min(RECORDS as u64) as usize);
        let mut chunk = vec![0u8; rec * count.min(RECORDS as u64) as usize];
        let mut done = 0u64;
        while done < count {
            let n = (count - done).min(RECORDS as u64) as usize;
            let want = &mut chunk[..n * rec];
            let place = format!("{what} {} (of {count})", done);
            let got = self.read(want).map_err(|f| self.fault(ctx, f, &place))?;
            if got < want.len() {
                let record = done + (got / rec) as u64;
                return Err(ctx.inside(
                    self.start,
                    section + record * rec as u64,
                    format!(
                        "the zlib stream ends inside {what} {record} of the {count} its header declares"
                    ),
                ));
            }
            for (k, bytes) in want.chunks_exact(rec).enumerate() {
                let i = done + k as u64;
                let v = decode(i, bytes)
                    .map_err(|m| ctx.inside(self.start, section + i * rec as u64, m))?;
                out.push(v);
            }
            done += n as u64;
        }
        Ok(out)
    }
}

/// Component `k` of a record of `f32`s or `f64`s.
fn float(bytes: &[u8], double: bool, k: usize) -> f64 {
    if double {
        f64::from_le_bytes(bytes[8 * k..8 * k + 8].try_into().unwrap())
    } else {
        f32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap()) as f64
    }
}

/// `N` floats rounded to `f32` (as Mitsuba's `(float)` cast), each finite.
fn floats<const N: usize>(
    bytes: &[u8],
    double: bool,
    i: u64,
    what: &str,
    axes: [&str; N],
) -> std::result::Result<[f32; N], String> {
    let mut v = [0.0f32; N];
    for k in 0..N {
        let raw = float(bytes, double, k);
        v[k] = raw as f32;
        if !v[k].is_finite() {
            // Short form for huge values (Display of 1e39_f64 spells out 40 digits).
            let shown = if raw.is_finite() && raw.abs() >= 1e16 {
                format!("{raw:e}")
            } else {
                format!("{raw}")
            };
            return Err(format!(
                "vertex {i} has {what} {} = {shown}, which is not a finite f32",
                axes[k]
            ));
        }
    }
    Ok(v)
}

fn read_mesh(z: &mut Inflater, version: u16, ctx: &Ctx) -> Result<SerializedMesh> {
    let mut word = [0u8; 4];
    z.exact(ctx, &mut word, "the flags")?;
    let flags = u32::from_le_bytes(word);
    if flags & SINGLE != 0 && flags & DOUBLE != 0 {
        return Err(ctx.inside(
            z.start,
            0,
            format!(
                "flags 0x{flags:04X} ask for both single (0x1000) and double (0x2000) precision"
            ),
        ));
    }
    let double = flags & DOUBLE != 0;

    let mut name = Vec::new();
    if version == V4 {
        let at = z.consumed;
        let mut byte = [0u8; 1];
        loop {
            z.exact(ctx, &mut byte, "the mesh name")?;
            if byte[0] == 0 {
                break;
            }
            if name.len() == MAX_NAME {
                return Err(ctx.inside(
                    z.start,
                    at,
                    format!("the mesh name is longer than {MAX_NAME} bytes (no NUL terminator)"),
                ));
            }
            name.push(byte[0]);
        }
    }
    // Mitsuba copies the bytes without checking them; keep what is readable.
    let name = String::from_utf8_lossy(&name).into_owned();

    let counts_at = z.consumed;
    let mut counts = [0u8; 16];
    z.exact(ctx, &mut counts, "the vertex and triangle counts")?;
    let vertices = u64::from_le_bytes(counts[..8].try_into().unwrap());
    let triangles = u64::from_le_bytes(counts[8..].try_into().unwrap());
    if vertices > u32::MAX as u64 {
        return Err(ctx.inside(
            z.start,
            counts_at,
            format!("{vertices} vertices is more than 32-bit indices can address"),
        ));
    }

    let fsize = if double { 8 } else { 4 };
    let positions = z.array(
        ctx,
        vertices,
        3 * fsize,
        "the position of vertex",
        |i, b| floats(b, double, i, "coordinate", ["x", "y", "z"]),
    )?;
    let normals = if flags & HAS_NORMALS != 0 {
        Some(
            z.array(ctx, vertices, 3 * fsize, "the normal of vertex", |i, b| {
                floats(b, double, i, "normal", ["nx", "ny", "nz"])
            })?,
        )
    } else {
        None
    };
    let uvs = if flags & HAS_TEXCOORDS != 0 {
        Some(z.array(
            ctx,
            vertices,
            2 * fsize,
            "the texcoord of vertex",
            |i, b| floats(b, double, i, "texcoord", ["u", "v"]),
        )?)
    } else {
        None
    };
    if flags & HAS_COLORS != 0 {
        z.array(ctx, vertices, 3 * fsize, "the color of vertex", |_, _| {
            Ok(())
        })?;
    }
    let tris = z.array(ctx, triangles, 12, "triangle", |t, b| {
        let mut tri = [0u32; 3];
        for (k, i) in tri.iter_mut().enumerate() {
            *i = u32::from_le_bytes(b[4 * k..4 * k + 4].try_into().unwrap());
            if *i as u64 >= vertices {
                return Err(format!(
                    "triangle {t} has vertex index {i} but the mesh has {vertices} vertices"
                ));
            }
        }
        Ok(tri)
    })?;

    // The stream must end here: more data means the flags describe another layout, and reading
    // to the end verifies the Adler-32 checksum.
    let end = z.consumed;
    let mut extra = [0u8; 1];
    let more = z
        .read(&mut extra)
        .map_err(|f| z.fault(ctx, f, "the end of the zlib stream"))?;
    if more > 0 {
        return Err(ctx.inside(
            z.start,
            end,
            format!(
                "the zlib stream holds more data than flags 0x{flags:04X} and the counts \
                 ({vertices} vertices, {triangles} triangles) describe"
            ),
        ));
    }

    Ok(SerializedMesh {
        name,
        positions,
        normals,
        uvs,
        triangles: tris,
        face_normals_hint: flags & FACE_NORMALS != 0,
    })
}
