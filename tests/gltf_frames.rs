//! glTF normal-map tangent frames, texture sets, per-axis wrap, normal-texture transforms and
//! JPEG images (src/scene/format/gltf.rs, docs/gltf.md): a normal-mapped quad lit by a
//! directional light renders as the analytic normal in the frame the file gives (its `TANGENT`
//! attribute, or the (u, v)-derived frame with MikkTSpace's handedness on mirrored
//! coordinates, through a mirroring node too); `TEXCOORD_1` (by `texCoord` and by
//! `KHR_texture_transform`'s override) is what the mesh carries; `wrapS` ≠ `wrapT`, a
//! transformed normal texture and a JPEG base colour read back exactly.

use luch::accel::alpha::eval_texture1;
use luch::scene::desc::{Geometry, Perturb, SceneDesc, TexSlot, TexWrap, TextureDesc};
use luch::scene::format::gltf::texture_transform;
use luch::scene::image::srgb_to_linear;
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-gltfframe-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(path: &Path) -> SceneDesc {
    luch::scene::format::load_scene_file(path.to_str().unwrap())
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .scene
}

/// The quad [−1, 1]² in z = 0 facing +z, corners (−1, −1), (1, −1), (1, 1), (−1, 1).
const CORNERS: [[f32; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
/// glTF's usual (u, v) on it: u along +x, v down the image (along −y).
const UV: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
/// The same mirrored in u (u along −x).
const UV_MIRRORED: [[f32; 2]; 4] = [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];

/// What the quad's one primitive carries besides POSITION and indices.
#[derive(Default)]
struct Quad<'a> {
    /// NORMAL = +z at every vertex (then MikkTSpace makes the frames where TANGENT is absent).
    normals: bool,
    uv0: Option<[[f32; 2]; 4]>,
    uv1: Option<[[f32; 2]; 4]>,
    tangents: Option<[[f32; 4]; 4]>,
    /// The mesh node's extra JSON members (e.g. `"scale": [-1, 1, 1]`).
    node: &'a str,
}

/// A glTF of the quad (buffer in `quad.bin`) with `materials` (material 0 is the quad's), a
/// camera at (0, 0, 3) (yfov 0.8, aspect 1), a directional light shining along −l (l the
/// unit `light`, irradiance 3), and `extra` top-level members (images, textures, samplers).
fn write_quad(dir: &Path, q: &Quad, materials: &str, extra: &str, light: [f64; 3]) -> PathBuf {
    let mut bin: Vec<u8> = Vec::new();
    let mut views = Vec::new();
    let mut accessors = Vec::new();
    let mut attributes = Vec::new();
    let mut push = |bin: &mut Vec<u8>, floats: &[f32], ty: &str, count: usize| {
        let off = bin.len();
        for f in floats {
            bin.extend_from_slice(&f.to_le_bytes());
        }
        views.push(format!(
            r#"{{"buffer": 0, "byteOffset": {off}, "byteLength": {}}}"#,
            floats.len() * 4
        ));
        let k = accessors.len();
        let bounds = if ty == "VEC3" {
            r#", "min": [-1, -1, 0], "max": [1, 1, 0]"#
        } else {
            ""
        };
        accessors.push(format!(
            r#"{{"bufferView": {k}, "componentType": 5126, "count": {count}, "type": "{ty}"{bounds}}}"#
        ));
        k
    };
    let p: Vec<f32> = CORNERS.iter().flat_map(|c| [c[0], c[1], 0.0]).collect();
    let k = push(&mut bin, &p, "VEC3", 4);
    attributes.push(format!(r#""POSITION": {k}"#));
    if q.normals {
        let k = push(&mut bin, &[0.0, 0.0, 1.0].repeat(4), "VEC3", 4);
        attributes.push(format!(r#""NORMAL": {k}"#));
    }
    for (name, uv) in [("TEXCOORD_0", q.uv0), ("TEXCOORD_1", q.uv1)] {
        if let Some(uv) = uv {
            let k = push(&mut bin, uv.as_flattened(), "VEC2", 4);
            attributes.push(format!(r#""{name}": {k}"#));
        }
    }
    if let Some(t) = q.tangents {
        let k = push(&mut bin, t.as_flattened(), "VEC4", 4);
        attributes.push(format!(r#""TANGENT": {k}"#));
    }
    let off = bin.len();
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    views.push(format!(
        r#"{{"buffer": 0, "byteOffset": {off}, "byteLength": 12}}"#
    ));
    accessors.push(format!(
        r#"{{"bufferView": {}, "componentType": 5123, "count": 6, "type": "SCALAR"}}"#,
        views.len() - 1
    ));
    let indices = accessors.len() - 1;
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    // A rotation taking −z to −l (about z × l by the angle between z and l).
    let axis = [-light[1], light[0], 0.0];
    let s = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
    let half = light[2].acos() / 2.0;
    let rot = if s < 1e-12 {
        [0.0, 0.0, 0.0, 1.0]
    } else {
        [
            axis[0] / s * half.sin(),
            axis[1] / s * half.sin(),
            0.0,
            half.cos(),
        ]
    };
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}}, "scene": 0,
  "scenes": [{{"nodes": [0, 1, 2]}}],
  "nodes": [
    {{"mesh": 0 {node}}},
    {{"camera": 0, "translation": [0, 0, 3]}},
    {{"rotation": [{}, {}, {}, {}], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}}
  ],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "aspectRatio": 1, "znear": 0.01}}}}],
  "meshes": [{{"primitives": [{{"attributes": {{{attributes}}}, "indices": {indices}, "material": 0}}]}}],
  "materials": [{materials}],
  "buffers": [{{"uri": "quad.bin", "byteLength": {len}}}],
  "bufferViews": [{views}],
  "accessors": [{accessors}],
  "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_ior", "KHR_texture_transform"],
  "extensions": {{"KHR_lights_punctual": {{"lights": [{{"type": "directional", "intensity": 3}}]}}}}
  {extra}
}}"#,
        rot[0],
        rot[1],
        rot[2],
        rot[3],
        node = if q.node.is_empty() {
            String::new()
        } else {
            format!(", {}", q.node)
        },
        attributes = attributes.join(", "),
        len = bin.len(),
        views = views.join(", "),
        accessors = accessors.join(", "),
    );
    let path = dir.join("quad.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

fn render(scene: &Path) -> (u32, Vec<[f32; 3]>) {
    let out = scene.with_extension("exr");
    let o = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(["render", scene.to_str().unwrap(), "-q", "--out"])
        .arg(&out)
        .args([
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "4",
            "--max-depth",
            "2",
        ])
        .output()
        .expect("run luch");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (w, _, px) = luch::film::read_image(&out).unwrap();
    (w, px)
}

/// The normal texel (204, 153, 230) at scale 1: n = 2c − 1 = (0.6, 0.2, 0.804) in the
/// tangent frame (t, b, n).
const TEXEL: [u8; 3] = [204, 153, 230];

/// A scratch folder holding the 1×1 normal map `n.png` of `TEXEL`.
fn normal_map_dir(name: &str) -> PathBuf {
    let dir = scratch(name);
    image::RgbImage::from_pixel(1, 1, image::Rgb(TEXEL))
        .save(dir.join("n.png"))
        .unwrap();
    dir
}

fn tangent_space_normal() -> [f64; 3] {
    let n = TEXEL.map(|b| 2.0 * (b as f64 / 255.0) - 1.0);
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    n.map(|x| x / l)
}

/// The lit quad's radiance when the texel's normal is `p` in world space: Lambert ρ = 0.8
/// (ior 1) under irradiance 3 from l, ρ/π·E·(p·l)·g, with g Estevez et al.'s shadowing term
/// 2/(1 + √(1 + α²·tan²θ_l)), α² = min(tan²θ_p/8, 1) (θ from the quad's normal +z).
fn lit(p: [f64; 3], l: [f64; 3]) -> f64 {
    let tan2 = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1]) / (v[2] * v[2]);
    let alpha2 = (tan2(p) / 8.0).min(1.0);
    let g = 2.0 / (1.0 + (1.0 + alpha2 * tan2(l)).sqrt());
    0.8 / std::f64::consts::PI * 3.0 * (p[0] * l[0] + p[1] * l[1] + p[2] * l[2]) * g
}

/// Every pixel inside the quad equals `want` (the light is a delta, the sky black, one
/// bounce: the estimate has no noise).
#[track_caller]
fn assert_lit(w: u32, px: &[[f32; 3]], want: f64, what: &str) {
    for y in 4..12 {
        for x in 4..12 {
            let c = px[(y * w + x) as usize];
            for v in c {
                assert!(
                    (v as f64 - want).abs() <= 1e-4 * want,
                    "{what}: pixel ({x}, {y}): {c:?}, analytic {want}"
                );
            }
        }
    }
}

const NORMAL_MATERIAL: &str = r#"{"normalTexture": {"index": 0},
  "extensions": {"KHR_materials_ior": {"ior": 1.0}},
  "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}}"#;
const NORMAL_IMAGE: &str = r#", "images": [{"uri": "n.png"}], "textures": [{"source": 0}]"#;

/// The tangent frame a normal map is read in, case by case: p's world direction is
/// p.x·t + p.y·b + p.z·n with t, b the frame the case states, n = +z. The light
/// l = (1, 3, 4)/√26 tells every case's p·l apart from the others' and from the wrong
/// frames (listed per case).
#[test]
fn normal_maps_read_the_files_tangent_frame() {
    let dir = normal_map_dir("frames");
    let l = [1.0f64, 3.0, 4.0].map(|x| x / 26f64.sqrt());
    let p = tangent_space_normal();
    let world = |t: [f64; 3], b: [f64; 3]| {
        [0, 1, 2].map(|i| p[0] * t[i] + p[1] * b[i] + p[2] * [0.0, 0.0, 1.0][i])
    };
    let (x, y) = ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
    let neg = |v: [f64; 3]| v.map(|c| -c);
    struct Case<'a> {
        name: &'a str,
        quad: Quad<'a>,
        t: [f64; 3],
        b: [f64; 3],
    }
    let cases = [
        // dp/du = +x; b = n × t = +y (glTF's +Y up the image, where v runs down).
        Case {
            name: "derived",
            quad: Quad {
                uv0: Some(UV),
                ..Quad::default()
            },
            t: x,
            b: y,
        },
        // u mirrored: t = −x, and MikkTSpace's handedness w = −1 keeps b = +y (n × t
        // would be −y: the green channel flipped).
        Case {
            name: "derived, mirrored u",
            quad: Quad {
                uv0: Some(UV_MIRRORED),
                ..Quad::default()
            },
            t: neg(x),
            b: y,
        },
        // The file's frame for the same mirrored quad: (−1, 0, 0, w = −1).
        Case {
            name: "TANGENT, mirrored u",
            quad: Quad {
                uv0: Some(UV_MIRRORED),
                tangents: Some([[-1.0, 0.0, 0.0, -1.0]; 4]),
                ..Quad::default()
            },
            t: neg(x),
            b: y,
        },
        // A TANGENT that is not dp/du: t = +y, b = n × t = −x (dp/du's frame would be
        // the "derived" case's).
        Case {
            name: "TANGENT along +y",
            quad: Quad {
                uv0: Some(UV),
                tangents: Some([[0.0, 1.0, 0.0, 1.0]; 4]),
                ..Quad::default()
            },
            t: y,
            b: neg(x),
        },
        // A mirroring node (x → −x): the file's t = +x becomes −x and its handedness
        // turns (w' = −w), so b stays +y.
        Case {
            name: "TANGENT under a mirroring node",
            quad: Quad {
                uv0: Some(UV),
                tangents: Some([[1.0, 0.0, 0.0, 1.0]; 4]),
                node: r#""scale": [-1, 1, 1]"#,
                ..Quad::default()
            },
            t: neg(x),
            b: y,
        },
        // With normals and no TANGENT: MikkTSpace's frame (given v' = 1 − v), the same.
        Case {
            name: "MikkTSpace, mirrored u",
            quad: Quad {
                normals: true,
                uv0: Some(UV_MIRRORED),
                ..Quad::default()
            },
            t: neg(x),
            b: y,
        },
        Case {
            name: "MikkTSpace",
            quad: Quad {
                normals: true,
                uv0: Some(UV),
                ..Quad::default()
            },
            t: x,
            b: y,
        },
        // The same without TANGENT: derived after the transform, the same frame.
        Case {
            name: "derived under a mirroring node",
            quad: Quad {
                uv0: Some(UV),
                node: r#""scale": [-1, 1, 1]"#,
                ..Quad::default()
            },
            t: neg(x),
            b: y,
        },
    ];
    let mut seen = Vec::new();
    for c in &cases {
        let want = lit(world(c.t, c.b), l);
        // The wrong frames: dp/du with n × t (handedness ignored), the flipped green.
        for wrong in [world(c.t, neg(c.b)), world(neg(c.t), c.b)] {
            assert!((lit(wrong, l) - want).abs() > 0.05 * want, "{}", c.name);
        }
        let scene = write_quad(&dir, &c.quad, NORMAL_MATERIAL, NORMAL_IMAGE, l);
        let (w, px) = render(&scene);
        assert_lit(w, &px, want, c.name);
        seen.push(want);
    }
    // The light does tell the frames apart: (+x, +y), (−x, +y), (+y, −x) differ.
    assert!((seen[0] - seen[1]).abs() > 0.05 * seen[0]);
    assert!((seen[0] - seen[3]).abs() > 0.05 * seen[0]);
}

#[test]
fn bad_tangents_are_clear_errors() {
    let dir = normal_map_dir("bad-tangent");
    let l = [0.0, 0.0, 1.0];
    let q = Quad {
        uv0: Some(UV),
        tangents: Some([[f32::NAN, 0.0, 0.0, 1.0]; 4]),
        ..Quad::default()
    };
    let scene = write_quad(&dir, &q, NORMAL_MATERIAL, NORMAL_IMAGE, l);
    let e = luch::scene::format::load_scene_file(scene.to_str().unwrap())
        .expect_err("a NaN tangent is refused")
        .to_string();
    assert!(e.contains("quad.gltf") && e.contains("TANGENT"), "{e}");
    // A VEC3 TANGENT accessor is the wrong type.
    let json = std::fs::read_to_string(&scene).unwrap();
    let n_acc = json.matches("componentType").count();
    assert!(n_acc >= 3);
    let bad = json.replacen(
        r#""count": 4, "type": "VEC4""#,
        r#""count": 4, "type": "VEC3""#,
        1,
    );
    assert_ne!(bad, json);
    std::fs::write(&scene, bad).unwrap();
    let e = luch::scene::format::load_scene_file(scene.to_str().unwrap())
        .expect_err("a VEC3 tangent is refused")
        .to_string();
    assert!(e.contains("Tangents"), "{e}");
}

/// The (u, v) the mesh carries for its material's texture set.
fn mesh_uvs(d: &SceneDesc) -> Vec<[[f32; 2]; 3]> {
    match &d.shapes[0].geometry {
        Geometry::Triangles { uvs, .. } => uvs.clone().expect("uvs"),
        g => panic!("{g:?}"),
    }
}

#[test]
fn a_material_on_texcoord_1_reads_that_set() {
    let dir = scratch("texcoord1");
    image::RgbImage::from_pixel(2, 2, image::Rgb([200, 100, 50]))
        .save(dir.join("c.png"))
        .unwrap();
    let uv1 = [[0.1f32, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]];
    let q = Quad {
        uv0: Some(UV),
        uv1: Some(uv1),
        ..Quad::default()
    };
    let extra = r#", "images": [{"uri": "c.png"}], "textures": [{"source": 0}]"#;
    let corners = |uv: [[f32; 2]; 4]| vec![[uv[0], uv[1], uv[2]], [uv[0], uv[2], uv[3]]];
    for (what, info) in [
        ("texCoord", r#"{"index": 0, "texCoord": 1}"#),
        (
            "KHR_texture_transform's texCoord",
            r#"{"index": 0, "extensions": {"KHR_texture_transform": {"texCoord": 1}}}"#,
        ),
        ("the default set", r#"{"index": 0}"#),
    ] {
        let m = format!(
            r#"{{"pbrMetallicRoughness": {{"baseColorTexture": {info}, "metallicFactor": 0}}}}"#
        );
        let d = load(&write_quad(&dir, &q, &m, extra, [0.0, 0.0, 1.0]));
        let want = if what == "the default set" { UV } else { uv1 };
        assert_eq!(mesh_uvs(&d), corners(want), "{what}");
    }
    // A material on set 1 and a primitive without it: an error naming both.
    let q0 = Quad {
        uv0: Some(UV),
        ..Quad::default()
    };
    let m = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0, "texCoord": 1}}}"#;
    let e = luch::scene::format::load_scene_file(
        write_quad(&dir, &q0, m, extra, [0.0, 0.0, 1.0])
            .to_str()
            .unwrap(),
    )
    .expect_err("refused")
    .to_string();
    assert!(e.contains("TEXCOORD_1") && e.contains("primitive 0"), "{e}");
}

#[test]
fn wrap_modes_per_axis_and_a_transformed_normal_texture() {
    let dir = scratch("wrap");
    // 2×2: columns differ, rows differ.
    let texels = [[[255u8, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]];
    let mut im = image::RgbImage::new(2, 2);
    for (j, row) in texels.iter().enumerate() {
        for (i, &c) in row.iter().enumerate() {
            im.put_pixel(i as u32, j as u32, image::Rgb(c));
        }
    }
    im.save(dir.join("c.png")).unwrap();
    im.save(dir.join("n.png")).unwrap();
    let extra = r#", "images": [{"uri": "c.png"}, {"uri": "n.png"}],
  "samplers": [{"magFilter": 9728, "wrapS": 10497, "wrapT": 33071}],
  "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 0}]"#;
    let m = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0},
  "extensions": {"KHR_materials_ior": {"ior": 1.0}},
  "normalTexture": {"index": 1, "extensions": {"KHR_texture_transform":
      {"offset": [0.25, 0.5], "rotation": 0.3, "scale": [2, 3]}}}}"#;
    let q = Quad {
        uv0: Some(UV),
        ..Quad::default()
    };
    let d = load(&write_quad(&dir, &q, m, extra, [0.0, 0.0, 1.0]));
    let mat = d
        .materials
        .iter()
        .find(|m| m.texture(TexSlot::Reflectance).is_some())
        .unwrap();
    let t = mat.texture(TexSlot::Reflectance).unwrap();
    let TextureDesc::Bitmap { wrap, .. } = t else {
        panic!("{t:?}")
    };
    assert_eq!(*wrap, [TexWrap::Repeat, TexWrap::Clamp]);
    let texel = |i: usize, j: usize| texels[j][i].map(|b| srgb_to_linear(b as f64 / 255.0));
    // u repeats (u = 1.25 is column 0), v clamps (v = 1.25 is the last row, v = −3 the first).
    for (u, v, i, j) in [
        (1.25f32, 0.25f32, 0, 0),
        (1.75, 0.25, 1, 0),
        (0.25, 1.25, 0, 1),
        (-0.25, -3.0, 1, 0),
        (2.75, 7.0, 1, 1),
    ] {
        let got = eval_texture1(t, u, v);
        let want = texel(i, j);
        for c in 0..3 {
            assert_eq!(got[c], want[c] as f32, "({u}, {v}) channel {c}");
        }
    }
    let Some(Perturb::Normal { texture }) = &mat.perturb else {
        panic!("{:?}", mat.perturb)
    };
    let TextureDesc::Bitmap { to_uv, wrap, .. } = texture else {
        panic!("{texture:?}")
    };
    assert_eq!(*to_uv, texture_transform([0.25, 0.5], 0.3, [2.0, 3.0]));
    assert_eq!(*wrap, [TexWrap::Repeat, TexWrap::Clamp]);
}

/// A JPEG base colour, as an external file and as a data: URI: the baked texels are the
/// image crate's decoded bytes, sRGB-decoded, times the factor, exactly.
#[test]
fn jpeg_base_colour_reads_the_decoded_texels() {
    let dir = scratch("jpeg");
    let (w, h) = (8u32, 4u32);
    let im = image::RgbImage::from_fn(w, h, |i, j| {
        image::Rgb([
            (i * 30 + 10) as u8,
            (j * 60 + 5) as u8,
            ((i + j) * 20) as u8,
        ])
    });
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 90)
        .encode_image(&im)
        .unwrap();
    std::fs::write(dir.join("c.jpg"), &jpeg).unwrap();
    let decoded = image::load_from_memory(&jpeg).unwrap().to_rgb8();
    assert_eq!(decoded.dimensions(), (w, h));
    let uri = format!("data:image/jpeg;base64,{}", base64::encode(&jpeg));
    let q = Quad {
        uv0: Some(UV),
        ..Quad::default()
    };
    let factor = [0.5f64, 1.0, 0.75];
    let m = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0},
  "baseColorFactor": [0.5, 1.0, 0.75, 1], "metallicFactor": 0}}"#;
    for image_json in [
        r#"{"uri": "c.jpg"}"#.to_string(),
        format!(r#"{{"uri": "{uri}"}}"#),
    ] {
        let extra = format!(
            r#", "images": [{image_json}], "samplers": [{{"magFilter": 9728}}],
  "textures": [{{"source": 0, "sampler": 0}}]"#
        );
        let d = load(&write_quad(&dir, &q, m, &extra, [0.0, 0.0, 1.0]));
        let t = d
            .materials
            .iter()
            .find_map(|m| m.texture(TexSlot::Reflectance))
            .expect("textured");
        for j in 0..h {
            for i in 0..w {
                let (u, v) = ((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32);
                let px = decoded.get_pixel(i, j).0;
                let got = eval_texture1(t, u, v);
                for c in 0..3 {
                    let want = (srgb_to_linear(px[c] as f64 / 255.0) * factor[c]) as f32;
                    assert_eq!(got[c], want, "texel ({i}, {j}) channel {c}");
                }
            }
        }
    }
}

/// Without `TANGENT` but with normals, the frames are MikkTSpace's: smooth across the two
/// triangles of a quad whose (u, v) are not affine over it (the triangles' own dp/du differ),
/// so corners that share a vertex share a tangent, orthogonal to the normal, w = +1.
#[test]
fn mikktspace_frames_are_shared_at_shared_vertices() {
    let dir = normal_map_dir("mikk");
    // Corner 2's v pulled down: the second triangle's dp/du tilts toward +y, the first's
    // stays +x (its edge 0 → 1 keeps v constant).
    let uv = [[0.0f32, 1.0], [1.0, 1.0], [1.0, 0.4], [0.0, 0.0]];
    let q = Quad {
        normals: true,
        uv0: Some(uv),
        ..Quad::default()
    };
    let d = load(&write_quad(
        &dir,
        &q,
        NORMAL_MATERIAL,
        NORMAL_IMAGE,
        [0.0, 0.0, 1.0],
    ));
    let Geometry::Triangles {
        positions,
        triangles,
        tangents: Some(t),
        uvs: Some(uvs),
        ..
    } = &d.shapes[0].geometry
    else {
        panic!("{:?}", d.shapes[0].geometry)
    };
    assert_eq!(triangles, &vec![[0, 1, 2], [0, 2, 3]]);
    // Vertex 0 is corner 0 of both; vertex 2 is corner 2 of the first and 1 of the second.
    for (a, b) in [((0, 0), (1, 0)), ((0, 2), (1, 1))] {
        let (ta, tb) = (t[a.0][a.1], t[b.0][b.1]);
        for k in 0..4 {
            assert!((ta[k] - tb[k]).abs() < 1e-6, "{ta:?} vs {tb:?}");
        }
    }
    for c in t.iter().flatten() {
        assert!(c[2].abs() < 1e-6 && c[3] == 1.0, "{c:?}");
        assert!(
            ((c[0] * c[0] + c[1] * c[1]).sqrt() - 1.0).abs() < 1e-5,
            "{c:?}"
        );
    }
    // The per-triangle frames differ where the triangles meet: MikkTSpace smoothed them.
    let flat = luch::scene::desc::uv_tangents(positions, triangles, uvs);
    let (f0, f1) = (flat[0][0], flat[1][0]);
    assert!(
        (f0[0] - f1[0]).abs() + (f0[1] - f1[1]).abs() > 0.05,
        "{f0:?} {f1:?}"
    );
}
