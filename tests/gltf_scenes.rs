//! glTF 2.0 scenes (src/scene/format/gltf.rs): a .glb written here byte by byte (so every
//! expectation follows from the file), checked for node transforms, materials, camera and
//! lights against what the file says, rendered, and broken in the ways the issue names (a bad
//! accessor, an unsupported required extension) for clear errors.

use luch::scene::desc::{DeltaLight, Geometry, MaterialKind};
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-gltf-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A binary glTF: the JSON chunk (space-padded) and the BIN chunk (zero-padded).
fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}

/// A unit quad (−1..1 in x, y; z = 0; normal +z) as positions + u16 indices.
fn quad_bin() -> Vec<u8> {
    let mut b = Vec::new();
    for p in [
        [-1.0f32, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ] {
        for x in p {
            b.extend_from_slice(&x.to_le_bytes());
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        b.extend_from_slice(&i.to_le_bytes());
    }
    b
}

/// The scene: a root node moved to z = −1 holding the quad scaled by 2 (material "lamp":
/// black, emitting (1, 0.5, 0.25)), a second quad (metal) and a third (half metal) beside it,
/// a camera at (0, 0, 3) with a 40° vertical fov and aspect 2, and a directional light along
/// −y. `count` is the POSITION accessor's element count (4 is right).
fn scene_json(count: usize, required: &str) -> String {
    format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  {required}
  "extensionsUsed": ["KHR_lights_punctual"],
  "scene": 0,
  "scenes": [{{"nodes": [0, 3, 4]}}],
  "nodes": [
    {{"name": "group", "translation": [0, 0, -1], "children": [1, 2]}},
    {{"name": "lamp", "mesh": 0, "scale": [2, 2, 2]}},
    {{"name": "metals", "mesh": 1, "translation": [10, 0, 0]}},
    {{"name": "eye", "camera": 0, "translation": [0, 0, 3]}},
    {{"name": "sun", "rotation": [-0.7071068, 0, 0, 0.7071068],
      "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}}
  ],
  "cameras": [{{"type": "perspective",
    "perspective": {{"yfov": 0.6981317, "aspectRatio": 2.0, "znear": 0.01}}}}],
  "extensions": {{"KHR_lights_punctual": {{"lights": [
    {{"type": "directional", "color": [1, 1, 1], "intensity": 2}}]}}}},
  "meshes": [
    {{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 0}}]}},
    {{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 1}},
                    {{"attributes": {{"POSITION": 0}}, "indices": 1, "material": 2}}]}}
  ],
  "materials": [
    {{"name": "lamp", "emissiveFactor": [1, 0.5, 0.25],
      "pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}}},
    {{"name": "gold", "pbrMetallicRoughness": {{"baseColorFactor": [1, 0.75, 0.25, 1],
      "metallicFactor": 1, "roughnessFactor": 0.5}}}},
    {{"name": "mix", "pbrMetallicRoughness": {{"metallicFactor": 0.25, "roughnessFactor": 0.2}}}}
  ],
  "buffers": [{{"byteLength": 60}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": {count}, "type": "VEC3",
      "min": [-1, -1, 0], "max": [1, 1, 0]}},
    {{"bufferView": 1, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
}}"#
    )
}

fn write(name: &str, json: &str) -> String {
    let dir = scratch(name);
    let path = dir.join("scene.glb");
    std::fs::write(&path, glb(json, &quad_bin())).unwrap();
    path.to_string_lossy().into_owned()
}

#[test]
fn nodes_materials_camera_and_lights_follow_the_file() {
    let path = write("ok", &scene_json(4, ""));
    let f = luch::scene::format::load_scene_file(&path).unwrap();
    let d = &f.scene;
    assert_eq!(d.shapes.len(), 3);
    // The lamp quad: scale 2, then the parent's translation to z = −1.
    let Geometry::Triangles {
        positions,
        triangles,
        ..
    } = &d.shapes[0].geometry
    else {
        panic!()
    };
    assert_eq!(positions[0], [-2.0, -2.0, -1.0]);
    assert_eq!(positions[2], [2.0, 2.0, -1.0]);
    assert_eq!(triangles, &vec![[0, 1, 2], [0, 2, 3]]);
    let mat = |k: usize| &d.materials[d.shapes[k].material as usize];
    assert_eq!(mat(0).name, "lamp");
    assert_eq!(mat(0).emission, [1.0, 0.5, 0.25]);
    // Gold: a GGX conductor with α = 0.5² whose normal-incidence reflectance is the base
    // colour: η = (1 + √F0)/(1 − √F0), k = 0.
    match mat(1).kind {
        MaterialKind::RoughConductor {
            eta,
            k,
            alpha_u,
            beckmann,
            ..
        } => {
            assert_eq!(k, [0.0; 3]);
            assert_eq!(alpha_u, 0.25);
            assert!(!beckmann);
            for (e, f0) in eta.iter().zip([0.999f32, 0.75, 0.25]) {
                let r = ((e - 1.0) / (e + 1.0)).powi(2);
                assert!((r - f0).abs() < 1e-5, "{e} {f0}");
            }
        }
        ref k => panic!("{k:?}"),
    }
    // Mix: a blend of the dielectric part (weight 0.75) and the metal (0.25).
    match mat(2).kind {
        MaterialKind::Blend {
            weight,
            first,
            second,
        } => {
            assert_eq!(weight, 0.25);
            assert!(
                matches!(d.materials[first as usize].kind, MaterialKind::RoughPlastic { eta, alpha, .. } if eta == 1.5 && (alpha - 0.04).abs() < 1e-7)
            );
            assert!(matches!(
                d.materials[second as usize].kind,
                MaterialKind::RoughConductor { .. }
            ));
        }
        ref k => panic!("{k:?}"),
    }
    assert_eq!(d.camera.eye, [0.0, 0.0, 3.0]);
    assert!((d.camera.fov_y_deg - 40.0).abs() < 1e-4);
    let la = d.camera.look_at;
    assert!((la[2] - 2.0).abs() < 1e-12 && la[0].abs() < 1e-12);
    assert_eq!((f.film.width, f.film.height), (960, 480));
    // The sun: rotated −90° about x, so its local −z points along −y.
    match d.delta_lights[..] {
        [DeltaLight::Directional(l)] => {
            assert!(
                (l.direction[1] + 1.0).abs() < 1e-6 && l.direction[2].abs() < 1e-6,
                "{:?}",
                l.direction
            );
            assert_eq!(l.irradiance, [2.0; 3]);
        }
        ref other => panic!("{other:?}"),
    }
    // Rendered: the centre pixel sees the lamp quad, black and emitting, lit by a light from
    // above it cannot reflect (a black base colour; the coat sees only the black sky): exactly
    // its emission.
    let (world, mut settings) = luch::load_scene(&path).unwrap();
    settings.width = 32;
    settings.height = 16;
    settings.spp = 4;
    let image = luch::render(&world, &settings, None).unwrap();
    let px = image.film().mean()[8 * 32 + 16];
    assert!(
        px.iter()
            .zip([1.0, 0.5, 0.25])
            .all(|(a, b)| (a - b).abs() < 1e-6),
        "{px:?}"
    );
}

/// `alphaMode` (docs/gltf.md, "Alpha modes"): BLEND is a stochastic opacity of the base
/// colour's alpha, MASK opaque at or above `alphaCutoff` (default 0.5) and transparent below,
/// OPAQUE ignores the alpha.
#[test]
fn alpha_modes_become_opacities() {
    use luch::scene::desc::Opacity;
    let json = scene_json(4, "")
        .replace(
            r#""baseColorFactor": [1, 0.75, 0.25, 1],"#,
            r#""baseColorFactor": [1, 0.75, 0.25, 0.3],"#,
        )
        .replace(
            r#"{"name": "gold","#,
            r#"{"name": "gold", "alphaMode": "BLEND","#,
        )
        .replace(
            r#"{"name": "mix","#,
            r#"{"name": "mix", "alphaMode": "MASK", "alphaCutoff": 0.6,"#,
        )
        .replace(
            r#""baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0"#,
            r#""baseColorFactor": [0, 0, 0, 0.2], "metallicFactor": 0"#,
        );
    assert!(json.contains("BLEND") && json.contains("MASK") && json.contains("0.2]"));
    let path = write("alpha", &json);
    let f = luch::scene::format::load_scene_file(&path).unwrap();
    let d = &f.scene;
    let op = |k: usize| d.materials[d.shapes[k].material as usize].opacity.clone();
    // Lamp: alpha 0.2 but OPAQUE (the default mode).
    assert_eq!(op(0), None);
    assert_eq!(op(1), Some(Opacity::Value(0.3)));
    // Mix: alpha 1 (the default factor) ≥ cutoff 0.6: opaque.
    assert_eq!(op(2), None);
    let masked = json.replace(
        r#"{"metallicFactor": 0.25,"#,
        r#"{"baseColorFactor": [1, 1, 1, 0.5], "metallicFactor": 0.25,"#,
    );
    assert_ne!(masked, json);
    let f = luch::scene::format::load_scene_file(&write("alpha-mask", &masked)).unwrap();
    let d = &f.scene;
    assert_eq!(
        d.materials[d.shapes[2].material as usize].opacity,
        Some(Opacity::Value(0.0))
    );
}

#[test]
fn bad_accessors_and_extensions_are_errors() {
    let path = write("bad", &scene_json(5, ""));
    let e = luch::scene::format::load_scene_file(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mesh 0 (unnamed) primitive 0, attribute Positions: accessor 0 (5 elements of 12 bytes, stride 12, offset 0) runs past buffer view 0 of 48 bytes"),
        "{e}"
    );
    let path = write(
        "ext",
        &scene_json(
            4,
            r#""extensionsRequired": ["KHR_draco_mesh_compression"],"#,
        ),
    );
    let e = luch::scene::format::load_scene_file(&path)
        .unwrap_err()
        .to_string();
    // The crate refuses required extensions it was not built with; luch's own list refuses
    // the others.
    assert!(
        e.contains("extensionsRequired[0] = \"KHR_draco_mesh_compression\": Unsupported extension"),
        "{e}"
    );
    let dir = scratch("garbage");
    let p = dir.join("x.gltf");
    std::fs::write(&p, "{ not json").unwrap();
    let e = luch::scene::format::load_scene_file(p.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("x.gltf: not a valid glTF"), "{e}");
}

/// An image without a source (neither `uri` nor `bufferView`), with both, or a `bufferView`
/// without the `mimeType` glTF requires for it: errors naming the image. (gltf 1.4.1's
/// validation passes these and its `Image::source` unwraps both fields: the fuzzer's gltf target
/// found the panics.)
#[test]
fn images_without_a_proper_source_are_errors() {
    let cases = [
        (r#"{}"#, "image 0 has neither uri nor bufferView"),
        (
            r#"{"uri": "a.png", "bufferView": 0, "mimeType": "image/png"}"#,
            "image 0 has both uri and bufferView",
        ),
        (
            r#"{"bufferView": 0}"#,
            "image 0 has a bufferView but no mimeType",
        ),
    ];
    for (k, (image, want)) in cases.iter().enumerate() {
        // The "gold" material gets a base colour texture from the image under test.
        let json = scene_json(4, "")
            .replace(
                r#""metallicFactor": 1, "roughnessFactor": 0.5}}"#,
                r#""metallicFactor": 1, "roughnessFactor": 0.5,
                   "baseColorTexture": {"index": 0}}}"#,
            )
            .replace(
                r#""buffers":"#,
                &format!(r#""textures": [{{"source": 0}}], "images": [{image}], "buffers":"#),
            );
        assert!(json.contains("baseColorTexture"), "the splice missed");
        let path = write(&format!("img{k}"), &json);
        let e = luch::scene::format::load_scene_file(&path)
            .unwrap_err()
            .to_string();
        assert!(e.contains(&format!("not a valid glTF: {want}")), "{e}");
    }
}

/// Mutations of the valid file (bytes flipped, chunks cut, JSON numbers changed): every one
/// loads or fails with an error, none panics. Deterministic (a fixed xorshift seed).
#[test]
fn mutated_files_never_panic() {
    let dir = scratch("fuzz");
    let good = glb(&scene_json(4, ""), &quad_bin());
    let path = dir.join("m.glb");
    let mut s = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let (mut ok, mut err) = (0, 0);
    let rounds: usize = std::env::var("LUCH_FUZZ_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(600);
    for round in 0..rounds {
        let mut b = good.clone();
        match round % 3 {
            0 => {
                for _ in 0..1 + next() % 4 {
                    let i = (next() as usize) % b.len();
                    b[i] ^= 1 << (next() % 8);
                }
            }
            1 => b.truncate((next() as usize) % b.len()),
            _ => {
                // A digit of the JSON replaced by another (counts, offsets, indices).
                let digits: Vec<usize> = (20..b.len().min(20 + 2400))
                    .filter(|&i| b[i].is_ascii_digit())
                    .collect();
                let i = digits[(next() as usize) % digits.len()];
                b[i] = b'0' + (next() % 10) as u8;
            }
        }
        std::fs::write(&path, &b).unwrap();
        match luch::scene::format::load_scene_file(path.to_str().unwrap()) {
            Ok(_) => ok += 1,
            Err(_) => err += 1,
        }
    }
    assert!(ok > 0 && err > 0, "{ok} {err}");
}

/// Buffers are read by luch, as every input is (a regular file under the size cap), not by
/// `gltf::import_buffers`, which reads any path to its end (/dev/zero grows without bound, a
/// FIFO hangs) and panics when a relative URI percent-decodes to invalid UTF-8 (gltf 1.4.1;
/// found by the fuzzer's gltf target). Before: /dev/zero was read until memory ran out, and
/// the "%AA" case panicked.
#[test]
fn buffers_are_read_as_inputs_and_bad_uris_are_errors() {
    let bad = [
        (
            r#"{"uri": "x%AA.bin", "byteLength": 60}"#,
            "buffer 0: its uri is not UTF-8 once percent-decoded",
        ),
        (
            r#"{"uri": "/dev/zero", "byteLength": 60}"#,
            "buffer 0: cannot read /dev/zero: is ",
        ),
        (
            r#"{"uri": "http://example.com/a.bin", "byteLength": 60}"#,
            "buffer 0: the URI scheme \"http\" is not supported",
        ),
        (
            r#"{"uri": "data:application/octet-stream;base64,AAAA", "byteLength": 60}"#,
            "buffer 0 holds 3 bytes, but its byteLength is 60",
        ),
        (
            r#"{"uri": "missing.bin", "byteLength": 60}"#,
            "buffer 0: cannot read ",
        ),
    ];
    let good = scene_json(4, "");
    let plain = r#""buffers": [{"byteLength": 60}]"#;
    assert!(good.contains(plain), "the splice point moved");
    for (k, (buffer, want)) in bad.iter().enumerate() {
        let json = good.replace(plain, &format!(r#""buffers": [{buffer}]"#));
        let path = write(&format!("buf{k}"), &json);
        let e = luch::scene::format::load_scene_file(&path)
            .unwrap_err()
            .to_string();
        assert!(e.contains(want), "{buffer}: {e}");
    }
    // A file beside the glTF, its name percent-encoded in the URI, loads.
    let json = good.replace(
        plain,
        r#""buffers": [{"uri": "quad%20data.bin", "byteLength": 60}]"#,
    );
    let path = write("buf-file", &json);
    let dir = Path::new(&path).parent().unwrap().to_path_buf();
    std::fs::write(dir.join("quad data.bin"), quad_bin()).unwrap();
    let f = luch::scene::format::load_scene_file(&path).unwrap();
    assert_eq!(f.scene.shapes.len(), 3);
}
