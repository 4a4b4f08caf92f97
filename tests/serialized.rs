//! Mitsuba `.serialized` meshes: the writer's files read back bit for bit (single and double
//! precision, every attribute combination, several meshes per file); files built here by hand
//! from the format description (versions 3 and 4, vertex colors, no dictionary) read as the
//! description says; every fault is an error naming file, mesh and byte, never a panic; and
//! 20k random mutations of a valid file each give `Ok` or `Err`.

use std::io::{Read, Write};

use luch::scene::format::serialized::{
    load_serialized, parse_serialized, write_serialized, SerializedMesh,
};

// ---------------------------------------------------------------------------------------------
// Helpers

/// A mesh with every attribute, awkward float values included (-0, subnormal, f32::MAX).
fn full_mesh() -> SerializedMesh {
    SerializedMesh {
        name: "body".to_string(),
        positions: vec![
            [0.0, -0.0, 1.0],
            [1.5, f32::MIN_POSITIVE, 1e-45],
            [f32::MAX, -f32::MAX, 0.1],
            [-3.25, 7.0, 1e30],
        ],
        normals: Some(vec![
            [0.0, 0.0, 1.0],
            [0.0, 1.0, 0.0],
            [0.6, 0.8, 0.0],
            [-1.0, 0.0, 0.0],
        ]),
        uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.25, -2.5]]),
        triangles: vec![[0, 1, 2], [0, 2, 3], [3, 3, 1]],
        face_normals_hint: true,
    }
}

/// Four meshes covering normals × uvs, empty and non-ASCII names.
fn meshes() -> Vec<SerializedMesh> {
    let mut only_normals = full_mesh();
    only_normals.name = "крыло".to_string();
    only_normals.uvs = None;
    only_normals.face_normals_hint = false;
    let mut only_uvs = full_mesh();
    only_uvs.name = "uv only".to_string();
    only_uvs.normals = None;
    let bare = SerializedMesh {
        name: String::new(),
        positions: vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0], [7.0, 8.0, 10.0]],
        normals: None,
        uvs: None,
        triangles: vec![[2, 1, 0]],
        face_normals_hint: false,
    };
    vec![full_mesh(), bare, only_normals, only_uvs]
}

/// Bitwise equality (-0.0 is not 0.0 here, unlike `PartialEq`).
fn assert_same(got: &SerializedMesh, want: &SerializedMesh) {
    let bits3 =
        |v: &[[f32; 3]]| -> Vec<[u32; 3]> { v.iter().map(|p| p.map(f32::to_bits)).collect() };
    let bits2 =
        |v: &[[f32; 2]]| -> Vec<[u32; 2]> { v.iter().map(|p| p.map(f32::to_bits)).collect() };
    assert_eq!(got.name, want.name);
    assert_eq!(
        bits3(&got.positions),
        bits3(&want.positions),
        "{}",
        want.name
    );
    assert_eq!(
        got.normals.as_deref().map(bits3),
        want.normals.as_deref().map(bits3),
        "{}",
        want.name
    );
    assert_eq!(
        got.uvs.as_deref().map(bits2),
        want.uvs.as_deref().map(bits2),
        "{}",
        want.name
    );
    assert_eq!(got.triangles, want.triangles, "{}", want.name);
    assert_eq!(
        got.face_normals_hint, want.face_normals_hint,
        "{}",
        want.name
    );
}

fn zlib(payload: &[u8]) -> Vec<u8> {
    let mut enc = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
    enc.write_all(payload).unwrap();
    enc.finish().unwrap()
}

fn inflate(stream: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    flate2::read::ZlibDecoder::new(stream)
        .read_to_end(&mut out)
        .unwrap();
    out
}

/// The decompressed bytes of one mesh, written field by field from the format description.
#[derive(Default, Clone)]
struct Payload(Vec<u8>);

impl Payload {
    fn u32(mut self, v: u32) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn u64(mut self, v: u64) -> Self {
        self.0.extend_from_slice(&v.to_le_bytes());
        self
    }
    fn name(mut self, n: &[u8]) -> Self {
        self.0.extend_from_slice(n);
        self.0.push(0);
        self
    }
    fn f32s(mut self, v: &[f32]) -> Self {
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
        self
    }
    fn f64s(mut self, v: &[f64]) -> Self {
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
        self
    }
    fn u32s(mut self, v: &[u32]) -> Self {
        v.iter()
            .for_each(|x| self.0.extend_from_slice(&x.to_le_bytes()));
        self
    }
}

/// A file of `payloads` (each behind its own header), with a dictionary unless `dict` is false.
fn file(version: u16, payloads: &[&Payload], dict: bool) -> Vec<u8> {
    let mut out = Vec::new();
    let mut offsets = Vec::new();
    for p in payloads {
        offsets.push(out.len() as u64);
        out.extend_from_slice(&0x041Cu16.to_le_bytes());
        out.extend_from_slice(&version.to_le_bytes());
        out.extend_from_slice(&zlib(&p.0));
    }
    if dict {
        for o in offsets {
            if version == 3 {
                out.extend_from_slice(&(o as u32).to_le_bytes());
            } else {
                out.extend_from_slice(&o.to_le_bytes());
            }
        }
        out.extend_from_slice(&(payloads.len() as u32).to_le_bytes());
    }
    out
}

/// A v4 single-precision triangle (3 vertices) with flags `0x1000 | extra_flags`.
fn triangle_payload() -> Payload {
    Payload::default()
        .u32(0x1000)
        .name(b"tri")
        .u64(3)
        .u64(1)
        .f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
        .u32s(&[0, 1, 2])
}

fn err(bytes: &[u8], index: u32) -> String {
    match parse_serialized(bytes, index, "t.serialized") {
        Ok(m) => panic!("expected an error, got {m:?}"),
        Err(e) => e.to_string(),
    }
}

fn assert_err(bytes: &[u8], index: u32, parts: &[&str]) {
    let e = err(bytes, index);
    assert!(
        e.starts_with(&format!("t.serialized: mesh {index}: byte ")),
        "{e}"
    );
    for p in parts {
        assert!(e.contains(p), "`{e}` lacks `{p}`");
    }
}

/// SplitMix64 (Steele, Lea, Flood 2014): a fixed seed gives the same mutations on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

// ---------------------------------------------------------------------------------------------
// Round trips and the layout

#[test]
fn round_trip_every_mesh_in_both_precisions() {
    let ms = meshes();
    for double in [false, true] {
        let bytes = write_serialized(&ms, double);
        for (i, want) in ms.iter().enumerate() {
            let got = parse_serialized(&bytes, i as u32, "t.serialized").unwrap();
            assert_same(&got, want);
        }
        assert_err(
            &bytes,
            4,
            &["shape_index 4 is out of range", "4 meshes (indices 0 to 3)"],
        );
        assert_err(&bytes, u32::MAX, &["out of range"]);
    }
    // One mesh alone, and the dictionary's single entry.
    let one = write_serialized(&ms[1..2], false);
    assert_same(&parse_serialized(&one, 0, "x").unwrap(), &ms[1]);
    assert_err(&one, 1, &["1 mesh (index 0)"]);
}

#[test]
fn writer_bytes_follow_the_format_description() {
    let ms = meshes();
    for double in [false, true] {
        let bytes = write_serialized(&ms[..2], double);
        let n = bytes.len();
        assert_eq!(&bytes[..4], &[0x1C, 0x04, 0x04, 0x00]);
        assert_eq!(&bytes[n - 4..], &2u32.to_le_bytes());
        let off0 = u64::from_le_bytes(bytes[n - 20..n - 12].try_into().unwrap());
        let off1 = u64::from_le_bytes(bytes[n - 12..n - 4].try_into().unwrap());
        assert_eq!(off0, 0);
        let off1 = off1 as usize;
        assert_eq!(&bytes[off1..off1 + 4], &[0x1C, 0x04, 0x04, 0x00]);

        // Mesh 0: every attribute, face normals hint.
        let m = &ms[0];
        let prec = if double { 0x2000 } else { 0x1000 };
        let mut want = Payload::default()
            .u32(prec | 0x0001 | 0x0002 | 0x0010)
            .name(b"body")
            .u64(4)
            .u64(3);
        let flat3 = |v: &[[f32; 3]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        let flat2 = |v: &[[f32; 2]]| v.iter().flatten().copied().collect::<Vec<f32>>();
        for part in [
            flat3(&m.positions),
            flat3(m.normals.as_ref().unwrap()),
            flat2(m.uvs.as_ref().unwrap()),
        ] {
            want = if double {
                want.f64s(&part.iter().map(|&x| x as f64).collect::<Vec<_>>())
            } else {
                want.f32s(&part)
            };
        }
        let want = want.u32s(&[0, 1, 2, 0, 2, 3, 3, 3, 1]);
        assert_eq!(inflate(&bytes[4..off1]), want.0);

        // Mesh 1: no attributes, empty name.
        let v: Vec<f32> = flat3(&ms[1].positions);
        let want = Payload::default().u32(prec).name(b"").u64(3).u64(1);
        let want = if double {
            want.f64s(&v.iter().map(|&x| x as f64).collect::<Vec<_>>())
        } else {
            want.f32s(&v)
        };
        let want = want.u32s(&[2, 1, 0]);
        assert_eq!(inflate(&bytes[off1 + 4..n - 20]), want.0);
    }
}

#[test]
fn handmade_files_read_as_described() {
    // Version 3: no name, u32 dictionary offsets; double precision; vertex colors skipped.
    let a = Payload::default()
        .u32(0x2000 | 0x0008)
        .u64(3)
        .u64(1)
        .f64s(&[0.5, 0.0, 0.0, 1.0, 0.1, 0.0, 0.0, 1.0, 0.2])
        .f64s(&[9.0; 9])
        .u32s(&[0, 1, 2]);
    let b = Payload::default()
        .u32(0x1000 | 0x0001)
        .u64(3)
        .u64(2)
        .f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
        .f32s(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, -1.0])
        .u32s(&[0, 1, 2, 2, 1, 0]);
    let v3 = file(3, &[&a, &b], true);
    let m = parse_serialized(&v3, 0, "v3").unwrap();
    assert_eq!(m.name, "");
    assert_eq!(
        m.positions,
        [[0.5, 0.0, 0.0], [1.0, 0.1, 0.0], [0.0, 1.0, 0.2]]
    );
    assert_eq!(m.positions[1][1], 0.1f64 as f32);
    assert_eq!((m.normals, m.uvs), (None, None));
    assert_eq!(m.triangles, [[0, 1, 2]]);
    let m = parse_serialized(&v3, 1, "v3").unwrap();
    assert_eq!(m.normals.unwrap()[2], [0.0, 0.0, -1.0]);
    assert_eq!(m.triangles, [[0, 1, 2], [2, 1, 0]]);

    // No precision flag: single, as Mitsuba reads it. No dictionary: mesh 0 still loads.
    let c = Payload::default()
        .u32(0)
        .name(b"plain")
        .u64(3)
        .u64(1)
        .f32s(&[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0, 0.0])
        .u32s(&[0, 1, 2]);
    let bare = file(4, &[&c], false);
    let m = parse_serialized(&bare, 0, "bare").unwrap();
    assert_eq!(
        (m.name.as_str(), m.positions[1]),
        ("plain", [2.0, 0.0, 0.0])
    );
    assert!(!m.face_normals_hint);
    // Index 1 reads the last 4 bytes (the Adler-32) as a count, then refuses.
    assert!(err(&bare, 1).contains("t.serialized: mesh 1: byte "));

    // A name that is not UTF-8 is kept readable rather than refused (Mitsuba copies bytes).
    let mut d = triangle_payload();
    d.0.splice(4..7, b"\xFFab".iter().copied());
    let m = parse_serialized(&file(4, &[&d], true), 0, "x").unwrap();
    assert_eq!(m.name, "\u{FFFD}ab");
}

#[test]
fn loads_from_disk_and_names_the_path() {
    let dir = std::env::temp_dir().join(format!("luch-serialized-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("two.serialized");
    std::fs::write(&path, write_serialized(&meshes()[..2], true)).unwrap();
    assert_same(&load_serialized(&path, 1).unwrap(), &meshes()[1]);
    let e = load_serialized(&path, 7).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: mesh 7: byte ", path.display())),
        "{e}"
    );
    let missing = dir.join("missing.serialized");
    let e = load_serialized(&missing, 0).unwrap_err().to_string();
    assert!(
        e.starts_with(&format!("{}: cannot read: ", missing.display())),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The writer refuses meshes the format cannot hold as given (caller bugs, documented panics).
#[test]
#[should_panic(expected = "one normal per position")]
fn writer_refuses_normals_of_another_length() {
    let mut m = full_mesh();
    m.normals.as_mut().unwrap().pop();
    write_serialized(&[m], false);
}

#[test]
#[should_panic(expected = "a name cannot contain NUL")]
fn writer_refuses_a_nul_in_a_name() {
    let mut m = full_mesh();
    m.name = "a\0b".to_string();
    write_serialized(&[m], true);
}

// ---------------------------------------------------------------------------------------------
// Faults

#[test]
fn wrong_magic_version_and_short_headers() {
    assert_err(
        &[],
        0,
        &["byte 0:", "0 bytes, too short for the 4-byte header"],
    );
    assert_err(&[0x1C, 0x04, 0x04], 0, &["3 bytes, too short"]);
    let good = write_serialized(&meshes()[..1], false);
    let mut bad = good.clone();
    bad[0] = 0x1D;
    assert_err(&bad, 0, &["byte 0:", "magic 0x041D, expected 0x041C"]);
    bad[..2].copy_from_slice(&[0x04, 0x1C]);
    assert_err(&bad, 0, &["pre-0.3 Mitsuba", "0x1C04"]);
    for v in [0u16, 2, 5, 0x0400] {
        let mut bad = good.clone();
        bad[2..4].copy_from_slice(&v.to_le_bytes());
        assert_err(
            &bad,
            0,
            &["byte 2:", &format!("format version {v} is not supported")],
        );
    }
    // A version-3 reading of a version-4 stream: the name's bytes are read as counts.
    let mut v3 = good.clone();
    v3[2] = 3;
    assert!(parse_serialized(&v3, 0, "t").is_err());
}

#[test]
fn dictionary_faults() {
    let good = write_serialized(&meshes()[..2], false);
    let n = good.len();
    // A count far beyond the file.
    let mut bad = good.clone();
    bad[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_err(
        &bad,
        1,
        &[
            &format!("byte {}:", n - 4),
            "lists 4294967295 meshes, 34359738364 bytes, more than",
        ],
    );
    // An offset past the mesh data, and one into the middle of a stream.
    let mut bad = good.clone();
    bad[n - 12..n - 4].copy_from_slice(&u64::MAX.to_le_bytes());
    assert_err(
        &bad,
        1,
        &[
            &format!("byte {}:", n - 12),
            &format!(
                "at byte {}, outside the mesh data (bytes 0 to {})",
                u64::MAX,
                n - 20
            ),
        ],
    );
    let mut bad = good.clone();
    bad[n - 12..n - 4].copy_from_slice(&9u64.to_le_bytes());
    assert_err(&bad, 1, &["byte 9:", "no mesh header (0x041C, version 4)"]);
    // A zero count.
    let mut bad = good.clone();
    bad[n - 4..].copy_from_slice(&0u32.to_le_bytes());
    assert_err(&bad, 1, &["lists no meshes"]);
    // Too short to hold a count at all.
    assert_err(
        &good[..6],
        1,
        &["6 bytes, too short for the end-of-file mesh dictionary"],
    );
}

#[test]
fn truncation_at_every_length_is_an_error() {
    let ms = meshes();
    let bytes = write_serialized(&ms[..2], false);
    let n = bytes.len();
    let mesh1 = u64::from_le_bytes(bytes[n - 12..n - 4].try_into().unwrap()) as usize;
    let mut messages = std::collections::BTreeSet::new();
    for len in 0..n {
        let cut = &bytes[..len];
        // Mesh 0 needs only its own bytes (Mitsuba reads it without the dictionary).
        match parse_serialized(cut, 0, "t.serialized") {
            Ok(m) => {
                assert!(len >= mesh1, "length {len} read mesh 0");
                assert_same(&m, &ms[0]);
            }
            Err(e) => {
                assert!(len < mesh1, "length {len}: {e}");
                assert!(
                    e.to_string().starts_with("t.serialized: mesh 0: byte "),
                    "{e}"
                );
                messages.insert(e.to_string().split(": ").nth(3).unwrap_or("").to_string());
            }
        }
        let e = err(cut, 1);
        assert!(e.starts_with("t.serialized: mesh 1: byte "), "{e}");
    }
    // Cuts inside the stream say the file ends there; cuts in the header say it is short.
    assert!(messages
        .iter()
        .any(|m| m.starts_with("the file ends inside the mesh's zlib stream")));
    assert!(messages
        .iter()
        .any(|m| m.contains("too short for the 4-byte header")));
}

#[test]
fn corrupt_zlib_data_is_an_error_and_never_a_different_mesh() {
    let ms = meshes();
    let bytes = write_serialized(&ms[..2], false);
    let n = bytes.len();
    let mesh1 = u64::from_le_bytes(bytes[n - 12..n - 4].try_into().unwrap()) as usize;
    // Garbage where the stream should start.
    let mut bad = bytes.clone();
    bad[4..12].copy_from_slice(&[0xFF; 8]);
    assert_err(
        &bad,
        0,
        &["corrupt zlib data", "after 0 decompressed bytes"],
    );
    // A wrong Adler-32 (the stream's last 4 bytes).
    let mut bad = bytes.clone();
    bad[mesh1 - 1] ^= 0x01;
    assert_err(&bad, 0, &["corrupt zlib data", "failed Adler-32 checksum"]);
    // Every single-bit flip in mesh 0's stream: an error, or the same mesh. Deflate has bits
    // that do not change the output (the padding after the final block, some Huffman-table
    // bits): 8 of this stream's 896 bits are such (measured), so at most 1 % may read as Ok.
    let mut unchanged = 0;
    for byte in 4..mesh1 {
        for bit in 0..8 {
            let mut bad = bytes.clone();
            bad[byte] ^= 1 << bit;
            if let Ok(m) = parse_serialized(&bad, 0, "t") {
                assert_same(&m, &ms[0]);
                unchanged += 1;
            }
        }
    }
    let flips = (mesh1 - 4) * 8;
    assert!(
        unchanged * 100 <= flips,
        "{unchanged} of {flips} flips read as the same mesh"
    );
}

#[test]
fn huge_counts_are_errors_without_huge_allocations() {
    // 2^32 - 1 vertices claimed, 2 floats present.
    let p = Payload::default()
        .u32(0x1000)
        .name(b"liar")
        .u64(u32::MAX as u64)
        .u64(1)
        .f32s(&[1.0, 2.0]);
    assert_err(
        &file(4, &[&p], true),
        0,
        &[
            "(decompressed offset 25)",
            "the zlib stream ends inside the position of vertex 0 of the 4294967295 its header declares",
        ],
    );
    // More vertices than u32 indices address.
    let p = Payload::default().u32(0x1000).name(b"").u64(1 << 32).u64(1);
    assert_err(
        &file(4, &[&p], true),
        0,
        &[
            "(decompressed offset 5)",
            "4294967296 vertices is more than 32-bit indices",
        ],
    );
    // 2^60 triangles claimed, one present.
    let mut p = triangle_payload();
    p.0[16..24].copy_from_slice(&(1u64 << 60).to_le_bytes());
    assert_err(
        &file(4, &[&p], true),
        0,
        &["ends inside triangle 1 of the 1152921504606846976"],
    );
    // u64::MAX of each.
    let mut p = triangle_payload();
    p.0[8..24].copy_from_slice(&[0xFF; 16]);
    assert_err(&file(4, &[&p], true), 0, &["18446744073709551615 vertices"]);
    // A name that never ends.
    let mut p = Payload::default().u32(0x1000);
    p.0.extend(std::iter::repeat_n(b'a', 70_000));
    assert_err(
        &file(4, &[&p], true),
        0,
        &["(decompressed offset 4)", "name is longer than 65536"],
    );
}

#[test]
fn triangle_index_out_of_range_names_the_triangle() {
    let p = Payload::default()
        .u32(0x1000)
        .name(b"t")
        .u64(3)
        .u64(2)
        .f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
        .u32s(&[0, 1, 2, 2, 3, 0]);
    // Triangle 1 starts after 4 + 2 + 16 + 36 + 12 decompressed bytes.
    assert_err(
        &file(4, &[&p], true),
        0,
        &[
            "(decompressed offset 70)",
            "triangle 1 has vertex index 3 but the mesh has 3 vertices",
        ],
    );
    let mut p = triangle_payload();
    let n = p.0.len();
    p.0[n - 4..].copy_from_slice(&u32::MAX.to_le_bytes());
    assert_err(
        &file(4, &[&p], true),
        0,
        &["triangle 0 has vertex index 4294967295 but the mesh has 3 vertices"],
    );
}

#[test]
fn non_finite_values_are_errors() {
    let tri = [0u32, 1, 2];
    let single = |v: [f32; 9], flags: u32, extra: &[f32]| {
        let p = Payload::default()
            .u32(0x1000 | flags)
            .name(b"")
            .u64(3)
            .u64(1)
            .f32s(&v)
            .f32s(extra)
            .u32s(&tri);
        file(4, &[&p], true)
    };
    let ok = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let mut v = ok;
    v[4] = f32::NAN;
    assert_err(
        &single(v, 0, &[]),
        0,
        &[
            "(decompressed offset 33)",
            "vertex 1 has coordinate y = NaN, which is not a finite f32",
        ],
    );
    v[4] = f32::NEG_INFINITY;
    assert_err(&single(v, 0, &[]), 0, &["vertex 1 has coordinate y = -inf"]);
    let mut n = [0.0f32; 9];
    n[8] = f32::INFINITY;
    assert_err(&single(ok, 0x1, &n), 0, &["vertex 2 has normal nz = inf"]);
    let mut uv = [0.0f32; 6];
    uv[0] = f32::NAN;
    assert_err(&single(ok, 0x2, &uv), 0, &["vertex 0 has texcoord u = NaN"]);
    // A double beyond the f32 range rounds to infinity.
    let p = Payload::default()
        .u32(0x2000)
        .name(b"")
        .u64(3)
        .u64(1)
        .f64s(&[1e39, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
        .u32s(&tri);
    assert_err(
        &file(4, &[&p], true),
        0,
        &["vertex 0 has coordinate x = 1e39"],
    );
    // Colors are skipped, not read: a NaN there is no error.
    let mut c = [0.0f32; 9];
    c[0] = f32::NAN;
    assert!(parse_serialized(&single(ok, 0x8, &c), 0, "t").is_ok());
}

#[test]
fn layouts_the_flags_do_not_describe_are_errors() {
    // Both precisions.
    let mut p = triangle_payload();
    p.0[..4].copy_from_slice(&0x3000u32.to_le_bytes());
    assert_err(
        &file(4, &[&p], true),
        0,
        &["flags 0x3000 ask for both single"],
    );
    // Data left after the triangles (here: tangents flag 0x0004, which Mitsuba never reads,
    // set by a writer that stored them).
    let mut p = triangle_payload();
    p.0.extend_from_slice(&[0; 36]);
    p.0[..4].copy_from_slice(&0x1004u32.to_le_bytes());
    assert_err(
        &file(4, &[&p], true),
        0,
        &[
            "(decompressed offset 72)",
            "holds more data than flags 0x1004 and the counts (3 vertices, 1 triangles)",
        ],
    );
    // Normals flagged but absent: the triangles are read as normals, then the stream ends.
    let mut p = triangle_payload();
    p.0[..4].copy_from_slice(&0x1001u32.to_le_bytes());
    assert_err(
        &file(4, &[&p], true),
        0,
        &["ends inside the normal of vertex 1 of the 3"],
    );
    // No triangles: read as it is (Mitsuba 3.9.1 loads it too).
    let p = Payload::default()
        .u32(0x1000)
        .name(b"")
        .u64(1)
        .u64(0)
        .f32s(&[1.0, 2.0, 3.0]);
    let m = parse_serialized(&file(4, &[&p], true), 0, "t").unwrap();
    assert_eq!((m.positions, m.triangles), (vec![[1.0, 2.0, 3.0]], vec![]));
    // The stream ends inside the header.
    let p = Payload::default().u32(0x1000).name(b"abc").u32(7);
    assert_err(
        &file(4, &[&p], true),
        0,
        &[
            "(decompressed offset 8)",
            "ends inside the vertex and triangle counts",
        ],
    );
    let p = Payload::default().u32(0x1000);
    let mut p2 = p.clone();
    p2.0.extend_from_slice(b"no end");
    assert_err(&file(4, &[&p2], true), 0, &["ends inside the mesh name"]);
    assert_err(
        &file(4, &[&Payload::default()], true),
        0,
        &["ends inside the flags"],
    );
}

// ---------------------------------------------------------------------------------------------
// Fuzz

/// Whatever a mutation did, an `Ok` mesh must be one luch can use.
fn assert_usable(m: &SerializedMesh) {
    let n = m.positions.len();
    assert!(m.triangles.iter().flatten().all(|&i| (i as usize) < n));
    assert!(m.positions.iter().flatten().all(|x| x.is_finite()));
    if let Some(v) = &m.normals {
        assert_eq!(v.len(), n);
        assert!(v.iter().flatten().all(|x| x.is_finite()));
    }
    if let Some(v) = &m.uvs {
        assert_eq!(v.len(), n);
        assert!(v.iter().flatten().all(|x| x.is_finite()));
    }
}

/// 20k mutations, half of the file's bytes (mostly caught by inflate and the checksum) and
/// half of a mesh's decompressed bytes re-compressed into a valid stream (so the parser's own
/// checks are what meets them).
#[test]
fn random_mutations_never_panic() {
    let ms = meshes();
    let mut rng = Rng(0x5EED_0004);
    let base_file = write_serialized(&ms[..2], false);
    let base_payload = {
        let n = base_file.len();
        let mesh1 = u64::from_le_bytes(base_file[n - 12..n - 4].try_into().unwrap()) as usize;
        inflate(&base_file[4..mesh1])
    };
    let (mut ok, mut errs) = (0, 0);
    for round in 0..20_000 {
        let bytes = if round % 2 == 0 {
            let mut b = base_file.clone();
            mutate(&mut b, &mut rng);
            b
        } else {
            let mut p = Payload(base_payload.clone());
            mutate(&mut p.0, &mut rng);
            let mut b = file(4, &[&p, &p], true);
            if rng.below(4) == 0 {
                b[2] = 3;
            }
            b
        };
        // Mostly the two real meshes; sometimes an index past them.
        let index = [0, 0, 1, 1, 2, rng.next() as u32][rng.below(6)];
        match parse_serialized(&bytes, index, "fuzz") {
            Ok(m) => {
                assert_usable(&m);
                ok += 1;
            }
            Err(e) => {
                assert!(
                    e.to_string()
                        .starts_with(&format!("fuzz: mesh {index}: byte ")),
                    "{e}"
                );
                errs += 1;
            }
        }
    }
    // Both outcomes occur: the mutations reach the parser's checks, and not all are fatal.
    assert!(ok > 1_000 && errs > 10_000, "ok {ok}, errors {errs}");
}

/// One to four random edits: bit flips, random bytes, extreme u32/u64 values written over a
/// field, insertions, deletions, truncation.
fn mutate(b: &mut Vec<u8>, rng: &mut Rng) {
    for _ in 0..1 + rng.below(4) {
        if b.is_empty() {
            b.push(rng.next() as u8);
            continue;
        }
        let at = rng.below(b.len());
        match rng.below(7) {
            0 => b[at] ^= 1 << rng.below(8),
            1 => b[at] = rng.next() as u8,
            2 | 3 => {
                let w = if rng.below(2) == 0 { 4 } else { 8 };
                let v: u64 = [
                    0,
                    1,
                    3,
                    u32::MAX as u64,
                    u64::MAX,
                    rng.next() % 64,
                    rng.next(),
                ][rng.below(7)];
                let end = (at + w).min(b.len());
                let bytes = v.to_le_bytes();
                b[at..end].copy_from_slice(&bytes[..end - at]);
            }
            4 => b.insert(at, rng.next() as u8),
            5 => {
                b.remove(at);
            }
            _ => b.truncate(at),
        }
    }
}
