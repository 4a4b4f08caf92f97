//! The fuzz harness: every parser luch has, as a *target* (seed inputs and a function that
//! feeds one input to the parser), and a deterministic mutation engine. Shared by
//! `tests/fuzz.rs` (a bounded run inside `cargo test`) and `examples/fuzz` (the long-running
//! mode: `cargo run --release --example fuzz -- --minutes N`).
//!
//! A case is a pure function of (target, seed, case index, the corpus so far): the corpus grows
//! only with inputs whose outcome is new (an error message of a class not seen yet, or the
//! first accepted input of a mutation kind), so a run replays exactly from its seed and a
//! failing case is reproduced by rerunning with the same seed and case count.
//!
//! What counts as a failure: a panic (caught per case), an abort or stack overflow (the long
//! mode runs each target in a child process and reports how it died), a case taking longer
//! than the hang limit (a watchdog in the long mode), and an error message that does not name
//! the input (every parser's errors start with the file name it was given).

use std::collections::HashSet;
use std::io::Write;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// What one input did.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Parsed (and, for scenes, compiled).
    Accepted,
    /// Refused with this message.
    Refused(String),
}

/// One parser under test.
pub struct Target {
    /// Short name (`--target NAME`).
    pub name: &'static str,
    /// The file name the input is given as (errors must start with it).
    pub file: &'static str,
    /// Seed inputs (from tests/data and scenes/, or built here when the repository has none).
    pub seeds: fn(&Path) -> Vec<Vec<u8>>,
    /// Feed one input; `scratch` is a directory the target may write the input into.
    pub run: fn(&[u8], &Path) -> Outcome,
    /// Words the mutator inserts (the grammar's keywords and hostile numbers).
    pub dictionary: &'static [&'static str],
}

/// Numbers and tokens that have broken parsers before: overflow to f32 infinity, denormals,
/// u32/u64 edges, negative counts, NaN spellings.
const HOSTILE: &[&str] = &[
    "0",
    "-1",
    "1e39",
    "-1e39",
    "1e-40",
    "1e308",
    "nan",
    "inf",
    "-inf",
    "4294967295",
    "4294967296",
    "18446744073709551615",
    "9223372036854775807",
    "-2147483648",
    "65536",
    "100000",
    "0.0",
    "1e-39",
    "3.4028235e38",
    "\"\"",
    "\n",
    " ",
    "\t",
    "\u{feff}",
    "\\",
];

/// Every target, in a fixed order.
pub fn targets() -> Vec<Target> {
    vec![
        Target {
            name: "toml",
            file: "fuzz.toml",
            seeds: seeds_toml,
            run: run_toml,
            dictionary: &[
                "[camera]",
                "[[shape]]",
                "[[material]]",
                "[[light]]",
                "[film]",
                "[integrator]",
                "[background]",
                "type",
                "=",
                "[",
                "]",
                "{",
                "}",
                ",",
                ".",
                "\"sphere\"",
                "\"mesh\"",
                "\"triangles\"",
                "transform",
                "scale",
                "radius",
                "center",
                "material",
                "vertices",
                "indices",
                "emission",
                "eye",
                "target",
                "fov",
                "width",
                "height",
                "spp",
                "max_depth",
                "\"\"\"",
                "'",
                "#",
                "inline = { a = 1 }",
            ],
        },
        Target {
            name: "obj",
            file: "fuzz.obj",
            seeds: seeds_obj,
            run: |b, _| mesh_outcome("fuzz.obj", luch::scene::format::obj::parse("fuzz.obj", b)),
            dictionary: &[
                "v", "vt", "vn", "f", "/", "//", "usemtl", "mtllib", "o", "g", "s", "\n", "-",
            ],
        },
        Target {
            name: "mtl",
            file: "fuzz.mtl",
            seeds: |_| {
                vec![
                    b"newmtl a\nKd 0.5 0.2 0.1\nKs 0.5 0.5 0.5\nNs 40\nNi 1.5\nd 0.3\nillum 7\n\
                       Ke 1 1 1\nmap_Kd -s 2 2 1 -o 0.5 0 0 -clamp on a.png\nnewmtl b\nTr 0.5\n"
                        .to_vec(),
                ]
            },
            run: |b, _| match luch::scene::format::mtl::parse("fuzz.mtl", b) {
                Ok(lib) => {
                    for m in &lib.materials {
                        let _ = m.to_material(m.name.clone());
                    }
                    Outcome::Accepted
                }
                Err(e) => Outcome::Refused(e.to_string()),
            },
            dictionary: &[
                "newmtl", "Kd", "Ks", "Ke", "Ns", "Ni", "d", "Tr", "illum", "map_Kd", "map_Ks",
                "-s", "-o", "-clamp", "on", "off", "\n",
            ],
        },
        Target {
            name: "ply",
            file: "fuzz.ply",
            seeds: seeds_ply,
            run: |b, _| mesh_outcome("fuzz.ply", luch::scene::format::ply::parse("fuzz.ply", b)),
            dictionary: &[
                "ply\n",
                "format ascii 1.0\n",
                "format binary_little_endian 1.0\n",
                "format binary_big_endian 1.0\n",
                "element vertex",
                "element face",
                "property float x",
                "property list uchar int vertex_indices",
                "end_header\n",
                "uchar",
                "int",
                "uint",
                "float",
                "double",
                "list",
            ],
        },
        Target {
            name: "npy",
            file: "fuzz.npy",
            seeds: |_| vec![npy_f32(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0], &[2, 4])],
            run: |b, _| match luch::io::npy::read_npy(b) {
                Ok(_) => Outcome::Accepted,
                // npy errors are the reader's own (the caller prefixes the file).
                Err(e) => Outcome::Refused(format!("fuzz.npy: {e}")),
            },
            dictionary: &[
                "{'descr': '<f4', 'fortran_order': False, 'shape': (2, 4), }",
                "'descr'",
                "'<f4'",
                "'<f8'",
                "'>f4'",
                "'shape'",
                "(",
                ")",
                ",",
                "True",
                "[",
            ],
        },
        Target {
            name: "npz",
            file: "fuzz.npz",
            seeds: |_| vec![npz_mesh_seed()],
            run: |b, _| match luch::scene::format::npz_mesh::parse("fuzz.npz", b) {
                Ok(m) => mesh_outcome("fuzz.npz", Ok(m)),
                Err(e) => Outcome::Refused(e.to_string()),
            },
            dictionary: &["PK", "vertices.npy", "triangles.npy", "'<f4'", "'<u4'"],
        },
        Target {
            name: "serialized",
            file: "fuzz.serialized",
            seeds: |_| vec![serialized_seed()],
            run: run_serialized,
            dictionary: &[],
        },
        Target {
            name: "reference",
            file: "fuzz.exr",
            seeds: |_| vec![exr_seed(), pfm_seed()],
            run: run_reference,
            dictionary: &["PF\n", "Pf\n", "-1.0\n", "1.0\n", "4 2\n"],
        },
        Target {
            name: "lpart",
            file: "fuzz.lpart",
            seeds: |_| vec![lpart_body()],
            run: run_lpart,
            dictionary: &[
                "\"width\"",
                "\"height\"",
                "\"ranges\"",
                "\"total_spp\"",
                "null",
                "[[0,1]]",
                "{",
                "}",
                ":",
                ",",
            ],
        },
        Target {
            name: "xml",
            file: "fuzz.xml",
            seeds: seeds_xml,
            run: run_xml,
            dictionary: &[
                "<scene version=\"3.0.0\">",
                "</scene>",
                "<shape type=\"sphere\">",
                "</shape>",
                "<bsdf type=\"diffuse\">",
                "</bsdf>",
                "<emitter type=\"area\">",
                "</emitter>",
                "<float name=\"radius\" value=\"1\"/>",
                "<ref id=\"a\"/>",
                "<transform",
                "name=\"to_world\">",
                "<scale value=\"0\"/>",
                "<matrix value=\"",
                "<default",
                "$",
                "<",
                ">",
                "/>",
                "\"",
                "=",
                "value",
                "name",
                "type",
                "id",
            ],
        },
        Target {
            name: "gltf",
            file: "fuzz.gltf",
            seeds: |_| {
                vec![
                    gltf_json().into_bytes(),
                    glb_seed(),
                    // Textured: PNGs in buffer views (base colour with alpha, metallic-
                    // roughness, normal, emissive), samplers, KHR_texture_transform
                    // (benches/peers/gltf_assets.py).
                    include_bytes!("../../tests/data/gltf/textured.glb").to_vec(),
                    // Normal-mapped on TEXCOORD_1 with TANGENT, a transformed normal
                    // texture and wrapS ≠ wrapT.
                    gltf_frame_seed().into_bytes(),
                ]
            },
            run: run_gltf,
            dictionary: &[
                "\"accessors\"",
                "\"bufferViews\"",
                "\"byteOffset\"",
                "\"byteLength\"",
                "\"count\"",
                "\"componentType\"",
                "5126",
                "5123",
                "5125",
                "\"VEC3\"",
                "\"SCALAR\"",
                "\"indices\"",
                "\"POSITION\"",
                "\"mode\"",
                "\"matrix\"",
                "{",
                "}",
                "[",
                "]",
                ":",
                ",",
            ],
        },
    ]
}

// ----------------------------------------------------------------------------------------
// Targets' feeding functions

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn mesh_outcome(
    file: &str,
    r: std::result::Result<luch::scene::Mesh, luch::scene::MeshError>,
) -> Outcome {
    match r {
        Ok(m) => {
            // An accepted mesh must be usable: every index in range, every vertex finite.
            if let Err(e) = m.validate() {
                return Outcome::Refused(format!("{file}: {e}"));
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn run_toml(b: &[u8], _: &Path) -> Outcome {
    let text = String::from_utf8_lossy(b);
    let dir = repo().join("tests/data/scenes");
    match luch::scene::format::toml::parse_scene_desc("fuzz.toml", &text, &dir)
        .and_then(|d| luch::scene::compiled::CompiledScene::from_desc(&d))
    {
        Ok(_) => Outcome::Accepted,
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn run_xml(b: &[u8], _: &Path) -> Outcome {
    let text = String::from_utf8_lossy(b);
    let dir = repo().join("tests/data/mitsuba");
    match luch::scene::format::mitsuba::parse_scene_file("fuzz.xml", &text, &dir)
        .and_then(|s| luch::scene::compiled::CompiledScene::from_desc(&s.scene))
    {
        Ok(_) => Outcome::Accepted,
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

fn run_gltf(b: &[u8], scratch: &Path) -> Outcome {
    // The reader picks the container by the file's extension: a binary seed is a .glb.
    let name = if b.starts_with(b"glTF") {
        "fuzz.glb"
    } else {
        "fuzz.gltf"
    };
    let path = scratch.join(name);
    std::fs::write(&path, b).expect("scratch directory writable");
    match luch::scene::format::gltf::load_scene_file(&path)
        .and_then(|s| luch::scene::compiled::CompiledScene::from_desc(&s.scene))
    {
        Ok(_) => Outcome::Accepted,
        // Errors name the path; report them by the bare file name, as the other targets do.
        Err(e) => Outcome::Refused(without_dir(&e.to_string(), scratch)),
    }
}

/// An error message with the scratch directory taken off the paths it names (what the other
/// targets' messages look like: they name a bare file).
fn without_dir(msg: &str, scratch: &Path) -> String {
    msg.replace(&format!("{}/", scratch.display()), "")
}

fn run_reference(b: &[u8], scratch: &Path) -> Outcome {
    let name = if b.starts_with(b"P") {
        "fuzz.pfm"
    } else {
        "fuzz.exr"
    };
    let path = scratch.join(name);
    std::fs::write(&path, b).expect("scratch directory writable");
    match luch::report::reference::load_reference(&path) {
        Ok(img) => {
            // An accepted reference has width·height finite pixels.
            let n = (img.width as usize) * (img.height as usize);
            if img.pixels.len() != n || img.pixels.iter().flatten().any(|v| !v.is_finite()) {
                return Outcome::Refused(format!("{name}: accepted an inconsistent image"));
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::Refused(without_dir(&e.to_string(), scratch)),
    }
}

/// The input is a .serialized mesh's *decompressed* payload when its first byte is even (the
/// harness compresses and frames it, so the parser's own checks meet the mutations rather
/// than inflate's), the file's bytes as they are when odd (byte 0 then dropped).
fn run_serialized(b: &[u8], _: &Path) -> Outcome {
    let Some((&mode, rest)) = b.split_first() else {
        return Outcome::Refused("fuzz.serialized: empty".into());
    };
    let bytes = if mode % 2 == 0 {
        serialized_file(rest)
    } else {
        rest.to_vec()
    };
    let index = u32::from(mode / 2 % 3);
    match luch::scene::format::serialized::parse_serialized(&bytes, index, "fuzz.serialized") {
        Ok(m) => {
            if m.positions.iter().flatten().any(|v| !v.is_finite()) {
                return Outcome::Refused("fuzz.serialized: accepted non-finite positions".into());
            }
            let n = m.positions.len() as u64;
            if m.triangles.iter().flatten().any(|&i| u64::from(i) >= n) {
                return Outcome::Refused("fuzz.serialized: accepted an index out of range".into());
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

/// The input is a partial film without its trailing SHA-256; the harness appends the right
/// one, so the header and payload checks (not the checksum) meet the mutations.
fn run_lpart(b: &[u8], _: &Path) -> Outcome {
    use sha2::{Digest, Sha256};
    let mut bytes = b.to_vec();
    let sum = Sha256::digest(&bytes);
    bytes.extend_from_slice(&sum);
    match luch::film::part::Part::from_bytes(&bytes, "fuzz.lpart") {
        Ok(p) => {
            let n = p.header.width as usize * p.header.height as usize;
            if p.sums.len() != n {
                return Outcome::Refused("fuzz.lpart: accepted with a wrong pixel count".into());
            }
            Outcome::Accepted
        }
        Err(e) => Outcome::Refused(e.to_string()),
    }
}

// ----------------------------------------------------------------------------------------
// Seeds

fn read_dir_files(dir: &Path, ext: &str, skip: &[&str]) -> Vec<Vec<u8>> {
    let mut names: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    names.sort();
    names
        .into_iter()
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .filter(|p| {
            let n = p.file_name().unwrap().to_string_lossy();
            !skip.iter().any(|s| n.contains(s))
        })
        .filter_map(|p| std::fs::read(p).ok())
        .collect()
}

fn seeds_toml(root: &Path) -> Vec<Vec<u8>> {
    // knot.toml loads a 50,000-triangle mesh per parse, the rooms a million (bunny-room the
    // shared data): their syntax is the others'. grazing.toml names a texture beside scenes/,
    // which the cases (parsed against tests/data/scenes) cannot find.
    let mut v = read_dir_files(&root.join("scenes"), "toml", &["knot", "-room", "grazing"]);
    v.extend(read_dir_files(
        &root.join("tests/data/scenes"),
        "toml",
        &["missing"],
    ));
    v
}

fn seeds_obj(root: &Path) -> Vec<Vec<u8>> {
    let mut v = read_dir_files(&root.join("tests/data/meshes"), "obj", &[]);
    v.extend(read_dir_files(&root.join("tests/data/scenes"), "obj", &[]));
    v.extend(read_dir_files(
        &root.join("tests/data/mitsuba/meshes"),
        "obj",
        &[],
    ));
    v
}

fn seeds_ply(root: &Path) -> Vec<Vec<u8>> {
    let mut v = read_dir_files(&root.join("tests/data/meshes"), "ply", &[]);
    // A binary one (little endian, float positions, uchar/int lists).
    let mut b = b"ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\n\
property float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\n\
end_header\n"
        .to_vec();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    b.push(3);
    for i in [0i32, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    v.push(b);
    v
}

fn seeds_xml(root: &Path) -> Vec<Vec<u8>> {
    read_dir_files(&root.join("tests/data/mitsuba"), "xml", &[])
}

fn npy_header(descr: &str, shape: &[usize]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let shape = if dims.len() == 1 {
        format!("({},)", dims[0])
    } else {
        format!("({})", dims.join(", "))
    };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out
}

fn npy_f32(v: &[f32], shape: &[usize]) -> Vec<u8> {
    let mut out = npy_header("<f4", shape);
    v.iter()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out
}

fn npy_u32(v: &[u32], shape: &[usize]) -> Vec<u8> {
    let mut out = npy_header("<u4", shape);
    v.iter()
        .for_each(|x| out.extend_from_slice(&x.to_le_bytes()));
    out
}

/// A stored (uncompressed) zip of two arrays, as `luch bench --dump-rays` writes a mesh.
fn npz_mesh_seed() -> Vec<u8> {
    let files = [
        (
            "vertices.npy",
            npy_f32(&[0., 0., 0., 1., 0., 0., 0., 1., 0., 1., 1., 0.], &[4, 3]),
        ),
        ("triangles.npy", npy_u32(&[0, 1, 2, 1, 3, 2], &[2, 3])),
    ];
    let mut out = Vec::new();
    let mut central = Vec::new();
    for (name, data) in &files {
        let offset = out.len() as u32;
        let crc = crc32fast::hash(data);
        let local = |sig: u32, central: bool| {
            let mut h = Vec::new();
            h.extend_from_slice(&sig.to_le_bytes());
            if central {
                h.extend_from_slice(&20u16.to_le_bytes());
            }
            h.extend_from_slice(&20u16.to_le_bytes()); // version needed
            h.extend_from_slice(&0u16.to_le_bytes()); // flags
            h.extend_from_slice(&0u16.to_le_bytes()); // stored
            h.extend_from_slice(&0u32.to_le_bytes()); // time, date
            h.extend_from_slice(&crc.to_le_bytes());
            h.extend_from_slice(&(data.len() as u32).to_le_bytes());
            h.extend_from_slice(&(data.len() as u32).to_le_bytes());
            h.extend_from_slice(&(name.len() as u16).to_le_bytes());
            h.extend_from_slice(&0u16.to_le_bytes()); // extra
            if central {
                h.extend_from_slice(&[0u8; 6]); // comment, disk, internal attributes
                h.extend_from_slice(&0u32.to_le_bytes()); // external attributes
                h.extend_from_slice(&offset.to_le_bytes());
            }
            h.extend_from_slice(name.as_bytes());
            h
        };
        out.extend(local(0x0403_4b50, false));
        out.extend_from_slice(data);
        central.extend(local(0x0201_4b50, true));
    }
    let cd_offset = out.len() as u32;
    out.extend_from_slice(&central);
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    out.extend_from_slice(&[0u8; 4]);
    out.extend_from_slice(&(files.len() as u16).to_le_bytes());
    out.extend_from_slice(&(files.len() as u16).to_le_bytes());
    out.extend_from_slice(&(central.len() as u32).to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes());
    out
}

/// Mode byte 0 (framed payload, shape 0) + a v4 triangle mesh's payload: flags (single
/// precision, vertex normals), name, vertex and face counts, positions, normals, indices.
fn serialized_seed() -> Vec<u8> {
    let mut p = vec![0u8];
    p.extend_from_slice(&(0x1000u32 | 0x0001).to_le_bytes());
    p.extend_from_slice(b"tri\0");
    p.extend_from_slice(&3u64.to_le_bytes());
    p.extend_from_slice(&1u64.to_le_bytes());
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        p.extend_from_slice(&x.to_le_bytes());
    }
    for x in [0f32, 0., 1., 0., 0., 1., 0., 0., 1.] {
        p.extend_from_slice(&x.to_le_bytes());
    }
    for i in [0u32, 1, 2] {
        p.extend_from_slice(&i.to_le_bytes());
    }
    p
}

/// A one-shape .serialized file (v4) around `payload`, with its shape dictionary.
fn serialized_file(payload: &[u8]) -> Vec<u8> {
    use flate2::write::ZlibEncoder;
    let mut z = ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    z.write_all(payload).expect("in-memory zlib");
    let mut out = Vec::new();
    out.extend_from_slice(&0x041Cu16.to_le_bytes());
    out.extend_from_slice(&4u16.to_le_bytes());
    out.extend_from_slice(&z.finish().expect("in-memory zlib"));
    out.extend_from_slice(&0u64.to_le_bytes());
    out.extend_from_slice(&1u32.to_le_bytes());
    out
}

fn exr_seed() -> Vec<u8> {
    let img = image::Rgb32FImage::from_fn(4, 2, |x, y| {
        image::Rgb([x as f32 * 0.25, y as f32 * 0.5, 1.0])
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::OpenExr)
        .expect("in-memory EXR");
    out.into_inner()
}

fn pfm_seed() -> Vec<u8> {
    let mut out = b"PF\n4 2\n-1.0\n".to_vec();
    for i in 0..24 {
        out.extend_from_slice(&(i as f32 / 24.0).to_le_bytes());
    }
    out
}

/// A 2×2 partial film of samples [0, 4) without its checksum.
fn lpart_body() -> Vec<u8> {
    use luch::film::part::{Part, PartHeader};
    let mut sums = vec![luch::film::PixelSums::default(); 4];
    for (i, s) in sums.iter_mut().enumerate() {
        for k in 0..4 {
            s.add_sample([i as f32 * 0.1, k as f32 * 0.2, 0.5]);
        }
    }
    let part = Part {
        header: PartHeader {
            luch_version: env!("CARGO_PKG_VERSION").into(),
            build: "fuzz".into(),
            scene: "fuzz.toml".into(),
            scene_hash: "00".repeat(32),
            settings: "spp=4".into(),
            settings_hash: "11".repeat(32),
            width: 2,
            height: 2,
            ranges: vec![[0, 4]],
            total_spp: Some(4),
            tonemap: String::new(),
            render_seconds: 0.5,
        },
        sums,
    };
    let mut bytes = part.to_bytes();
    bytes.truncate(bytes.len() - 32);
    bytes
}

fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in data.chunks(3) {
        let n = (u32::from(c[0]) << 16)
            | (u32::from(*c.get(1).unwrap_or(&0)) << 8)
            | u32::from(*c.get(2).unwrap_or(&0));
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// A triangle's buffer: 3 float positions then 3 u16 indices (42 bytes).
fn triangle_buffer() -> Vec<u8> {
    let mut b = Vec::new();
    for x in [0f32, 0., 0., 1., 0., 0., 0., 1., 0.] {
        b.extend_from_slice(&x.to_le_bytes());
    }
    for i in [0u16, 1, 2] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

fn gltf_body(buffer: &str) -> String {
    format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[0]}}],\
\"nodes\":[{{\"mesh\":0,\"translation\":[0,0,-3]}}],\
\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":0}},\"indices\":1,\"material\":0}}]}}],\
\"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorFactor\":[0.8,0.2,0.2,1],\"metallicFactor\":0.0,\"roughnessFactor\":0.5}},\"emissiveFactor\":[1,1,1]}}],\
\"buffers\":[{buffer}],\
\"bufferViews\":[{{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36}},{{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}}],\
\"accessors\":[{{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}},\
{{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}}]}}"
    )
}

fn gltf_json() -> String {
    let b = triangle_buffer();
    gltf_body(&format!(
        "{{\"byteLength\":{},\"uri\":\"data:application/octet-stream;base64,{}\"}}",
        b.len(),
        base64(&b)
    ))
}

/// A normal-mapped triangle: POSITION, TEXCOORD_0 and TEXCOORD_1, TANGENT, a 2×1 PNG (a
/// data: URI) as base colour and normal texture on set 1, the normal texture through
/// KHR_texture_transform, a sampler with wrapS ≠ wrapT.
fn gltf_frame_seed() -> String {
    let mut b = triangle_buffer();
    b.extend_from_slice(&[0, 0]);
    for set in [[0f32, 0., 1., 0., 0., 1.], [0.5, 0.5, 1., 0.5, 0.5, 1.]] {
        for x in set {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for _ in 0..3 {
        for x in [1f32, 0., 0., -1.] {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    let mut png = Vec::new();
    image::RgbImage::from_fn(2, 1, |i, _| image::Rgb([128 + 60 * i as u8, 128, 255]))
        .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("encode a PNG in memory");
    format!(
        "{{\"asset\":{{\"version\":\"2.0\"}},\"scene\":0,\"scenes\":[{{\"nodes\":[0]}}],\
\"extensionsUsed\":[\"KHR_texture_transform\"],\
\"nodes\":[{{\"mesh\":0,\"scale\":[-1,1,1]}}],\
\"meshes\":[{{\"primitives\":[{{\"attributes\":{{\"POSITION\":0,\"TEXCOORD_0\":2,\"TEXCOORD_1\":3,\"TANGENT\":4}},\"indices\":1,\"material\":0}}]}}],\
\"materials\":[{{\"pbrMetallicRoughness\":{{\"baseColorTexture\":{{\"index\":0,\"texCoord\":1}}}},\
\"normalTexture\":{{\"index\":0,\"texCoord\":1,\"scale\":0.5,\"extensions\":{{\"KHR_texture_transform\":{{\"offset\":[0.25,0],\"rotation\":0.5,\"scale\":[2,1]}}}}}}}}],\
\"images\":[{{\"uri\":\"data:image/png;base64,{}\"}}],\
\"samplers\":[{{\"wrapS\":33648,\"wrapT\":33071}}],\
\"textures\":[{{\"source\":0,\"sampler\":0}}],\
\"buffers\":[{{\"byteLength\":{},\"uri\":\"data:application/octet-stream;base64,{}\"}}],\
\"bufferViews\":[{{\"buffer\":0,\"byteOffset\":0,\"byteLength\":36}},{{\"buffer\":0,\"byteOffset\":36,\"byteLength\":6}},\
{{\"buffer\":0,\"byteOffset\":44,\"byteLength\":24}},{{\"buffer\":0,\"byteOffset\":68,\"byteLength\":24}},{{\"buffer\":0,\"byteOffset\":92,\"byteLength\":48}}],\
\"accessors\":[{{\"bufferView\":0,\"componentType\":5126,\"count\":3,\"type\":\"VEC3\",\"min\":[0,0,0],\"max\":[1,1,0]}},\
{{\"bufferView\":1,\"componentType\":5123,\"count\":3,\"type\":\"SCALAR\"}},\
{{\"bufferView\":2,\"componentType\":5126,\"count\":3,\"type\":\"VEC2\"}},\
{{\"bufferView\":3,\"componentType\":5126,\"count\":3,\"type\":\"VEC2\"}},\
{{\"bufferView\":4,\"componentType\":5126,\"count\":3,\"type\":\"VEC4\"}}]}}",
        base64(&png),
        b.len(),
        base64(&b)
    )
}

fn glb_seed() -> Vec<u8> {
    let mut bin = triangle_buffer();
    let mut json = gltf_body(&format!("{{\"byteLength\":{}}}", bin.len())).into_bytes();
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = b"glTF".to_vec();
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

// ----------------------------------------------------------------------------------------
// Mutation

/// SplitMix64: the harness's only source of randomness.
#[derive(Clone)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

/// How many mutation kinds [`mutate`] has (outcome novelty is tracked per kind).
pub const MUTATIONS: usize = 10;

/// Apply one to four edits chosen by `rng` (fewer more often); returns the first edit's kind.
pub fn mutate(rng: &mut Rng, input: &[u8], corpus: &[Vec<u8>], dict: &[&str]) -> (Vec<u8>, usize) {
    let mut v = input.to_vec();
    let first = rng.below(MUTATIONS);
    // One edit half the time, two a quarter, ... up to four: most cases stay close to a valid
    // input, so they reach past the first check.
    let edits = 1 + (rng.next().trailing_zeros() as usize).min(3);
    for e in 0..edits {
        let kind = if e == 0 { first } else { rng.below(MUTATIONS) };
        let at = rng.below(v.len() + 1);
        match kind {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = rng.next() as u8;
            }
            2 => {
                // Delete a run.
                let n = 1 + rng.below(16.min(v.len().max(1)));
                let end = (at + n).min(v.len());
                v.drain(at..end);
            }
            3 if !v.is_empty() => {
                // Duplicate a run somewhere (repeated keys, elements, chunks).
                let a = rng.below(v.len());
                let b = (a + 1 + rng.below(64)).min(v.len());
                let piece = v[a..b].to_vec();
                let to = rng.below(v.len() + 1);
                v.splice(to..to, piece);
            }
            4 => {
                let w = if !dict.is_empty() && rng.below(2) == 0 {
                    dict[rng.below(dict.len())]
                } else {
                    HOSTILE[rng.below(HOSTILE.len())]
                };
                v.splice(at..at, w.bytes());
            }
            5 => {
                // Replace a number (a run of digits, sign, point, exponent) by a hostile one.
                let starts: Vec<usize> = (0..v.len())
                    .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !v[i - 1].is_ascii_digit()))
                    .collect();
                if !starts.is_empty() {
                    let s = starts[rng.below(starts.len())];
                    let mut e = s;
                    while e < v.len() && (v[e].is_ascii_digit() || b".eE+-".contains(&v[e])) {
                        e += 1;
                    }
                    let w = HOSTILE[rng.below(HOSTILE.len())];
                    v.splice(s..e, w.bytes());
                }
            }
            6 => v.truncate(at),
            7 if v.len() >= 4 => {
                // Overwrite 1, 2, 4 or 8 bytes with an edge integer (binary counts, offsets).
                let width = [1usize, 2, 4, 8][rng.below(4)];
                let vals: [u64; 8] = [
                    0,
                    1,
                    0x7F,
                    0xFF,
                    0x7FFF_FFFF,
                    0xFFFF_FFFF,
                    u64::MAX,
                    1 << 31,
                ];
                let val = vals[rng.below(vals.len())].to_le_bytes();
                let i = rng.below(v.len().saturating_sub(width) + 1);
                let n = width.min(v.len() - i);
                v[i..i + n].copy_from_slice(&val[..n]);
            }
            8 if !corpus.is_empty() => {
                // Splice: this input's head and another's tail.
                let other = &corpus[rng.below(corpus.len())];
                let cut = rng.below(other.len() + 1);
                v.truncate(at);
                v.extend_from_slice(&other[cut..]);
            }
            _ => {
                // Swap two lines (order of statements and elements).
                let lines: Vec<usize> = (0..v.len()).filter(|&i| v[i] == b'\n').collect();
                if lines.len() >= 3 {
                    let a = rng.below(lines.len() - 1);
                    let b = rng.below(lines.len() - 1);
                    let (a, b) = (a.min(b), a.max(b));
                    if a != b {
                        let la = v[lines[a] + 1..=lines[a + 1]].to_vec();
                        let lb = v[lines[b] + 1..=lines[b + 1]].to_vec();
                        let mut out = v[..=lines[a]].to_vec();
                        out.extend_from_slice(&lb);
                        out.extend_from_slice(&v[lines[a + 1] + 1..=lines[b]]);
                        out.extend_from_slice(&la);
                        out.extend_from_slice(&v[lines[b + 1] + 1..]);
                        v = out;
                    }
                }
            }
        }
        // Keep inputs bounded: the caps on input sizes are tested elsewhere.
        v.truncate(1 << 20);
    }
    (v, first)
}

/// An error message's class: its text with digits and quoted parts removed (so "line 3" and
/// "line 4" are one class), first 80 characters.
pub fn error_class(msg: &str) -> String {
    let mut out = String::new();
    let mut quoted = false;
    for c in msg.chars() {
        if c == '\'' || c == '`' {
            quoted = !quoted;
            continue;
        }
        if quoted || c.is_ascii_digit() {
            continue;
        }
        out.push(c);
        if out.len() >= 80 {
            break;
        }
    }
    out
}

/// What went wrong with one case.
#[derive(Debug)]
pub struct Failure {
    pub case: u64,
    pub what: String,
    pub input: Vec<u8>,
}

/// A run's tally.
#[derive(Debug, Default)]
pub struct Tally {
    pub cases: u64,
    pub accepted: u64,
    pub refused: u64,
    pub classes: usize,
    pub corpus: usize,
    pub failures: Vec<Failure>,
}

/// The state of one target's run: corpus, novelty sets, random stream.
pub struct Runner<'a> {
    pub target: &'a Target,
    pub corpus: Vec<Vec<u8>>,
    seen: HashSet<String>,
    accepted_kinds: [bool; MUTATIONS],
    rng: Rng,
    scratch: PathBuf,
    pub tally: Tally,
}

impl<'a> Runner<'a> {
    pub fn new(target: &'a Target, seed: u64, scratch: &Path) -> Self {
        let corpus = (target.seeds)(&repo());
        assert!(
            !corpus.is_empty(),
            "target {} has no seed inputs",
            target.name
        );
        Self {
            target,
            corpus,
            seen: HashSet::new(),
            accepted_kinds: [false; MUTATIONS],
            rng: Rng(seed ^ fxhash(target.name)),
            scratch: scratch.to_path_buf(),
            tally: Tally::default(),
        }
    }

    /// The next case's input (advances the random stream).
    pub fn next_input(&mut self) -> (Vec<u8>, usize) {
        let base = self.rng.below(self.corpus.len());
        let base = self.corpus[base].clone();
        mutate(&mut self.rng, &base, &self.corpus, self.target.dictionary)
    }

    /// Run one case: mutate, feed, classify. `before` sees the input first (the long mode
    /// saves it, so an abort leaves the input behind).
    pub fn step(&mut self, before: &mut dyn FnMut(u64, &[u8])) {
        let case = self.tally.cases;
        let (input, kind) = self.next_input();
        before(case, &input);
        self.tally.cases += 1;
        let run = self.target.run;
        let scratch = self.scratch.clone();
        let result = catch_unwind(AssertUnwindSafe(|| run(&input, &scratch)));
        match result {
            Err(p) => {
                let msg = p
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_else(|| "(no message)".into());
                self.tally.failures.push(Failure {
                    case,
                    what: format!("panic: {msg}"),
                    input,
                });
            }
            Ok(Outcome::Accepted) => {
                self.tally.accepted += 1;
                if !self.accepted_kinds[kind] {
                    self.accepted_kinds[kind] = true;
                    self.corpus.push(input);
                }
            }
            Ok(Outcome::Refused(msg)) => {
                self.tally.refused += 1;
                let file_stem = self.target.file.trim_end_matches(|c| c != '.');
                if !msg.starts_with(file_stem) {
                    self.tally.failures.push(Failure {
                        case,
                        what: format!("error does not name the input: {msg}"),
                        input,
                    });
                } else if self.seen.insert(error_class(&msg)) && self.corpus.len() < 512 {
                    self.corpus.push(input);
                }
            }
        }
        self.tally.classes = self.seen.len();
        self.tally.corpus = self.corpus.len();
    }
}

fn fxhash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}
