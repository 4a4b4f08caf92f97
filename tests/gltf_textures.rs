//! glTF 2.0 textures (src/scene/format/gltf.rs, docs/gltf.md): the assets of
//! benches/peers/gltf_assets.py (tests/data/gltf/, every texel chosen there) read back as
//! .gltf (external PNGs, data: URIs) and .glb (images in buffer views): materials, node
//! transforms and camera against the file; texel lookups at chosen (u, v) against exact
//! expectations (sRGB decode × factor, nearest and bilinear, repeat / clamp / mirror,
//! KHR_texture_transform, the metallic and roughness channels, the alpha cutoff); a
//! normal-mapped quad's shading against the analytic normal; a textured emitter's light
//! samples against the same light as untextured pieces; bad input.

use luch::accel::alpha::{eval_texture1, AlphaMasks};
use luch::scene::desc::{
    Geometry, MaterialDesc, MaterialKind, Opacity, Perturb, SceneDesc, TexFilter, TexSlot, TexWrap,
    TextureDesc,
};
use luch::scene::image::srgb_to_linear;
use std::path::{Path, PathBuf};
use std::process::Command;

fn data(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/gltf")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-gltftex-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(path: &str) -> SceneDesc {
    luch::scene::format::load_scene_file(path)
        .unwrap_or_else(|e| panic!("{path}: {e}"))
        .scene
}

fn material<'a>(d: &'a SceneDesc, name: &str) -> &'a MaterialDesc {
    d.materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("no material {name}"))
}

/// The texels gltf_assets.py writes (BASE: 4×2 RGBA; MR: 2×2 RGB; EMIT: 2×1 RGB).
const BASE: [[[u8; 4]; 4]; 2] = [
    [
        [255, 0, 0, 255],
        [0, 255, 0, 128],
        [0, 0, 255, 0],
        [128, 128, 128, 255],
    ],
    [
        [255, 255, 255, 255],
        [64, 32, 16, 200],
        [10, 20, 30, 100],
        [0, 0, 0, 255],
    ],
];
const MR: [[[u8; 3]; 2]; 2] = [[[0, 255, 0], [0, 128, 255]], [[0, 64, 128], [7, 0, 255]]];
const EMIT: [[u8; 3]; 2] = [[255, 128, 0], [0, 64, 255]];

fn srgb(b: u8) -> f64 {
    srgb_to_linear(b as f64 / 255.0)
}

fn close(a: [f32; 3], b: [f64; 3], tol: f64, what: &str) {
    for c in 0..3 {
        assert!(
            (a[c] as f64 - b[c]).abs() <= tol * b[c].abs().max(1.0),
            "{what}: {a:?} against {b:?}"
        );
    }
}

/// The centre of texel (i, j) of a w×h image in glTF's (u, v) (v down the image).
fn centre(i: usize, j: usize, w: usize, h: usize) -> (f32, f32) {
    ((i as f32 + 0.5) / w as f32, (j as f32 + 0.5) / h as f32)
}

/// Both files of the asset script describe one scene.
fn both() -> [SceneDesc; 2] {
    [load(&data("textured.gltf")), load(&data("textured.glb"))]
}

#[test]
fn materials_follow_the_file() {
    for d in both() {
        // base: base colour texture × (0.5, 1, 0.25), MASK at 0.4 of alpha × 0.8, nearest.
        let m = material(&d, "base");
        let MaterialKind::RoughPlastic { diffuse, alpha, .. } = m.kind else {
            panic!("base: {:?}", m.kind)
        };
        assert_eq!(alpha, 0.25, "roughness 0.5 → α = 0.25");
        let t = m
            .texture(TexSlot::Reflectance)
            .expect("base colour texture");
        assert_eq!(diffuse, t.mean(), "the constant holds the texture's mean");
        let TextureDesc::Bitmap { filter, wrap, .. } = t else {
            panic!()
        };
        assert_eq!((*filter, *wrap), (TexFilter::Nearest, [TexWrap::Repeat; 2]));
        let Some(Opacity::Cutoff { scale, cutoff, .. }) = &m.opacity else {
            panic!("base: opacity {:?}", m.opacity)
        };
        assert_eq!((*scale, *cutoff), (0.8, 0.4));
        // mr: metallic texture → a blend whose weight is textured; the metal's α textured.
        let m = material(&d, "mr");
        let MaterialKind::Blend { first, second, .. } = m.kind else {
            panic!("mr: {:?}", m.kind)
        };
        assert!(m.texture(TexSlot::Weight).is_some());
        let (diel, metal) = (&d.materials[first as usize], &d.materials[second as usize]);
        assert_eq!(
            (diel.name.as_str(), metal.name.as_str()),
            ("mr/dielectric", "mr/metal")
        );
        let MaterialKind::RoughConductor { eta, k, .. } = metal.kind else {
            panic!("mr/metal: {:?}", metal.kind)
        };
        // Untextured base colour (0.9, 0.8, 0.7): η = (1 + √F0)/(1 − √F0), k = 0.
        for (c, f0) in [0.9f32, 0.8, 0.7].into_iter().enumerate() {
            let s = f0.sqrt();
            assert_eq!(eta[c], (1.0 + s) / (1.0 - s));
        }
        assert_eq!(k, [0.0; 3]);
        assert!(
            metal.texture(TexSlot::AlphaU).is_some() && metal.texture(TexSlot::AlphaV).is_some()
        );
        let MaterialKind::RoughPlastic { alpha, .. } = diel.kind else {
            panic!()
        };
        assert_eq!(alpha, metal.texture(TexSlot::AlphaU).unwrap().mean()[0]);
        // bumpy: ior 1 → Lambert, with a normal map.
        let m = material(&d, "bumpy");
        assert_eq!(
            m.kind,
            MaterialKind::Diffuse {
                reflectance: [0.8; 3]
            }
        );
        assert!(matches!(m.perturb, Some(Perturb::Normal { .. })));
        // glow: an emission texture (its mean is the constant), BLEND alpha 0.5 (no texture).
        let m = material(&d, "glow");
        let t = m.texture(TexSlot::Emission).expect("emissive texture");
        assert_eq!(m.emission, t.mean());
        assert!(m.is_emissive());
        assert_eq!(m.opacity, Some(Opacity::Value(0.5)));
        assert!(!m.emits_both_sides, "doubleSided is false");
        // moved: KHR_texture_transform, mirrored repeat, bilinear.
        let m = material(&d, "moved");
        let t = m.texture(TexSlot::Reflectance).unwrap();
        let TextureDesc::Bitmap {
            filter,
            wrap,
            to_uv,
            ..
        } = t
        else {
            panic!()
        };
        assert_eq!(
            (*filter, *wrap),
            (TexFilter::Bilinear, [TexWrap::Mirror; 2])
        );
        // rotation = the f32 nearest π/2, as the file gives it, taken to f64.
        let r = std::f32::consts::FRAC_PI_2 as f64;
        let expect = [
            [(r.cos() * 2.0) as f32, (r.sin() * 3.0) as f32, 0.25],
            [(-r.sin() * 2.0) as f32, (r.cos() * 3.0) as f32, 0.5],
        ];
        assert_eq!(*to_uv, expect);
        assert_eq!(
            *to_uv,
            luch::scene::format::gltf::texture_transform([0.25, 0.5], r as f32, [2.0, 3.0])
        );
        // One image decoded once per role: base's colour and moved's colour differ in factor
        // (0.5, 1, 0.25) vs (1, 1, 1), so they are two baked images.
        let a = material(&d, "base").texture(TexSlot::Reflectance).unwrap();
        let (TextureDesc::Bitmap { image: ia, .. }, TextureDesc::Bitmap { image: ib, .. }) = (a, t)
        else {
            panic!()
        };
        assert!(ia != ib);
    }
}

#[test]
fn nodes_and_camera_follow_the_file() {
    for d in both() {
        // Quad k: corners (±0.5, ±0.5, 0) + (1.5k, 0, 0), then the root's scale 2, rotation
        // 90° about y ((x, y, z) → (z, y, −x)) and translation (1, 2, 3).
        for (k, name) in ["base", "mr", "bumpy", "glow", "moved"].iter().enumerate() {
            let s = d
                .shapes
                .iter()
                .find(|s| s.name == format!("{name}/0"))
                .unwrap();
            let Geometry::Triangles { positions, uvs, .. } = &s.geometry else {
                panic!()
            };
            let local = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
            for (p, l) in positions.iter().zip(local) {
                let x = 2.0 * (l[0] + 1.5 * k as f64);
                let y = 2.0 * l[1];
                let want = [1.0, 2.0 + y, 3.0 - x];
                for c in 0..3 {
                    assert!(
                        (p[c] as f64 - want[c]).abs() <= 1e-5,
                        "{name}: {p:?} against {want:?}"
                    );
                }
            }
            // uv = (s, 1 − t): the first triangle's corners (0,1), (1,1), (1,0).
            assert_eq!(
                uvs.as_ref().unwrap()[0],
                [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0]]
            );
        }
        assert_eq!(d.camera.eye, [0.0, 0.0, 10.0]);
        assert_eq!(d.camera.look_at, [0.0, 0.0, 9.0]);
        assert_eq!(d.camera.fov_y_deg, (0.5f32 as f64).to_degrees());
        assert_eq!(d.camera.clip, Some([0.1f32 as f64, 100.0]));
    }
    let f = luch::scene::format::load_scene_file(&data("textured.glb")).unwrap();
    assert_eq!(
        (f.film.width, f.film.height),
        (960, 640),
        "aspect ratio 1.5"
    );
}

#[test]
fn base_colour_is_srgb_decoded_times_its_factor_nearest_and_repeated() {
    let factor = [0.5, 1.0, 0.25];
    for d in both() {
        let t = material(&d, "base")
            .texture(TexSlot::Reflectance)
            .unwrap()
            .clone();
        for (j, row) in BASE.iter().enumerate() {
            for (i, px) in row.iter().enumerate() {
                let want = [0, 1, 2].map(|c| (srgb(px[c]) * factor[c]) as f32 as f64);
                let (u, v) = centre(i, j, 4, 2);
                close(eval_texture1(&t, u, v), want, 0.0, "texel centre");
                // Nearest: anywhere in the texel; repeat: a whole period away.
                close(eval_texture1(&t, u + 0.1, v - 0.2), want, 0.0, "inside");
                close(eval_texture1(&t, u + 3.0, v - 2.0), want, 0.0, "repeat");
            }
        }
    }
}

#[test]
fn alpha_mask_cuts_at_the_cutoff_of_alpha_times_factor() {
    for d in both() {
        let op = material(&d, "base").opacity.clone().unwrap();
        let Opacity::Cutoff { texture, .. } = &op else {
            panic!()
        };
        // One triangle whose (u, v) are its barycentrics (b1, b2).
        let masks = AlphaMasks::new(
            vec![0],
            vec![[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]],
            vec![op.clone()],
        );
        for (j, row) in BASE.iter().enumerate() {
            for (i, px) in row.iter().enumerate() {
                let (u, v) = centre(i, j, 4, 2);
                let a = px[3] as f32 / 255.0;
                assert_eq!(eval_texture1(texture, u, v), [a; 3], "alpha is linear");
                // 128/255·0.8 = 0.4016 ≥ 0.4 is kept; 100/255·0.8 = 0.314 is cut.
                let want = if a * 0.8 >= 0.4 { 1.0 } else { 0.0 };
                assert_eq!(
                    masks.opacity(0, u, v),
                    want,
                    "texel ({i}, {j}) alpha {}",
                    px[3]
                );
            }
        }
    }
}

#[test]
fn metallic_and_roughness_channels_bilinear_and_clamped() {
    for d in both() {
        let metal = material(&d, "mr/metal");
        let rough = metal.texture(TexSlot::AlphaU).unwrap().clone();
        let weight = material(&d, "mr").texture(TexSlot::Weight).unwrap().clone();
        let alpha = |px: [u8; 3]| ((px[1] as f64 / 255.0 * 0.8).powi(2)).max(1e-3) as f32;
        let metallic = |px: [u8; 3]| (px[2] as f64 / 255.0) as f32;
        for (j, row) in MR.iter().enumerate() {
            for (i, &px) in row.iter().enumerate() {
                let (u, v) = centre(i, j, 2, 2);
                // Bilinear at a texel centre: that texel (weights within an ulp of 1 and 0).
                let near =
                    |a: [f32; 3], b: f32| a.iter().all(|&x| (x - b).abs() <= 1e-6 * b.max(1e-3));
                assert!(
                    near(eval_texture1(&rough, u, v), alpha(px)),
                    "α at ({i}, {j})"
                );
                assert!(
                    near(eval_texture1(&weight, u, v), metallic(px)),
                    "metallic at ({i}, {j})"
                );
                // Clamp: far outside the image, the edge texel.
                let (cu, cv) = (
                    if i == 0 { -3.0 } else { 4.0 },
                    if j == 0 { -3.0 } else { 4.0 },
                );
                assert!(
                    near(eval_texture1(&rough, cu, cv), alpha(px)),
                    "clamp at ({i}, {j})"
                );
            }
        }
        // Bilinear halfway between the four texel centres: their mean (of α, not of r).
        let mean = MR.iter().flatten().map(|&p| alpha(p) as f64).sum::<f64>() / 4.0;
        let got = eval_texture1(&rough, 0.5, 0.5)[0] as f64;
        assert!((got - mean).abs() <= 1e-6, "{got} against {mean}");
    }
}

#[test]
fn texture_transform_and_mirror_wrap() {
    for d in both() {
        let t = material(&d, "moved")
            .texture(TexSlot::Reflectance)
            .unwrap()
            .clone();
        let texel = |i: usize, j: usize| [0, 1, 2].map(|c| srgb(BASE[j][i][c]));
        // uv = (0.1, 0.05) → (u', v') = (3·0.05 + 0.25, −2·0.1 + 0.5) = (0.4, 0.3): texel
        // coordinates (0.4·4 − 0.5, 0.3·2 − 0.5) = (1.1, 0.1), bilinear weights 0.1 and 0.1.
        let (wx, wy) = (0.1, 0.1);
        let want = [0, 1, 2].map(|c| {
            let top = (1.0 - wx) * texel(1, 0)[c] + wx * texel(2, 0)[c];
            let bottom = (1.0 - wx) * texel(1, 1)[c] + wx * texel(2, 1)[c];
            (1.0 - wy) * top + wy * bottom
        });
        close(
            eval_texture1(&t, 0.1, 0.05),
            want,
            1e-5,
            "transformed bilinear",
        );
        // Mirror: u' = 1 + x looks like u' = 1 − x (u' = 3v + 0.25 at u = 0.1).
        for x in [0.05f32, 0.2, 0.35] {
            let (v1, v2) = ((0.75 + x) / 3.0, (0.75 - x) / 3.0);
            close(
                eval_texture1(&t, 0.1, v1),
                eval_texture1(&t, 0.1, v2).map(f64::from),
                1e-5,
                "mirror",
            );
        }
    }
}

#[test]
fn emission_and_normal_textures_bake_their_factors() {
    for d in both() {
        let t = material(&d, "glow")
            .texture(TexSlot::Emission)
            .unwrap()
            .clone();
        let f = [2.0, 1.0, 0.5];
        for (i, px) in EMIT.iter().enumerate() {
            let (u, v) = centre(i, 0, 2, 1);
            let want = [0, 1, 2].map(|c| (srgb(px[c]) * f[c]) as f32 as f64);
            close(eval_texture1(&t, u, v), want, 0.0, "emission");
        }
        let Some(Perturb::Normal { texture }) = &material(&d, "bumpy").perturb else {
            panic!()
        };
        let n = [204u8, 128, 230].map(|b| 2.0 * (b as f64 / 255.0) - 1.0);
        let want = [n[0] * 0.5, n[1] * 0.5, n[2]].map(|x| ((x + 1.0) / 2.0) as f32 as f64);
        close(
            eval_texture1(texture, 0.3, 0.7),
            want,
            0.0,
            "normal × scale",
        );
    }
}

fn luch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

fn render(scene: &Path, extra: &[&str]) -> (u32, u32, Vec<[f32; 3]>) {
    let out = scene.with_extension("exr");
    let mut args = vec![
        "render",
        scene.to_str().unwrap(),
        "-q",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let o = luch(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    luch::film::read_image(&out).unwrap()
}

/// A glTF whose buffer holds two half quads, [−1, 0] × [−1, 1] and [0, 1] × [−1, 1] in z = 0
/// (facing +z, each with uv (s, 1 − t) over its own square), with `materials`, `meshes`
/// (`halves`), `nodes` of the default scene, a camera (yfov 0.8, aspect 1) and `extra`
/// top-level JSON (lights, images, textures, samplers, extensionsUsed).
fn quad_gltf(dir: &Path, materials: &str, extra: &str, meshes: &str, nodes: &str) -> PathBuf {
    let mut bin = Vec::new();
    // Two quads side by side in x: [−1, 0] and [0, 1].
    for x0 in [-1.0f32, 0.0] {
        for (s, t) in [(0.0f32, 0.0f32), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            for c in [x0 + s, -1.0 + 2.0 * t, 0.0] {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    for _ in 0..2 {
        for (s, t) in [(0.0f32, 0.0f32), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)] {
            for c in [s, 1.0 - t] {
                bin.extend_from_slice(&c.to_le_bytes());
            }
        }
    }
    for i in [0u16, 1, 2, 0, 2, 3] {
        bin.extend_from_slice(&i.to_le_bytes());
    }
    std::fs::write(dir.join("quad.bin"), &bin).unwrap();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}}, "scene": 0,
  "scenes": [{{"nodes": [{indices}]}}],
  "nodes": [{nodes}],
  "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.8, "aspectRatio": 1, "znear": 0.01}}}}],
  "meshes": [{meshes}],
  "materials": [{materials}],
  "buffers": [{{"uri": "quad.bin", "byteLength": {len}}}],
  "bufferViews": [
    {{"buffer": 0, "byteOffset": 0, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 48, "byteLength": 48}},
    {{"buffer": 0, "byteOffset": 96, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 128, "byteLength": 32}},
    {{"buffer": 0, "byteOffset": 160, "byteLength": 12}}
  ],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3", "min": [-1, -1, 0], "max": [0, 1, 0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3", "min": [0, -1, 0], "max": [1, 1, 0]}},
    {{"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"}},
    {{"bufferView": 4, "componentType": 5123, "count": 6, "type": "SCALAR"}}
  ]
  {extra}
}}"#,
        len = bin.len(),
        indices = (0..top_level_objects(nodes))
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let path = dir.join("scene.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// How many JSON objects `list` (a comma-separated list of them) holds.
fn top_level_objects(list: &str) -> usize {
    let mut depth = 0;
    let mut n = 0;
    for ch in list.chars() {
        match ch {
            '{' => {
                if depth == 0 {
                    n += 1;
                }
                depth += 1;
            }
            '}' => depth -= 1,
            _ => {}
        }
    }
    n
}

/// Both halves as one mesh of two primitives with `material`.
fn both_halves(material: u32) -> String {
    halves(material, material)
}

/// The left half with material `left`, the right one with `right`.
fn halves(left: u32, right: u32) -> String {
    format!(
        r#"{{"primitives": [
      {{"attributes": {{"POSITION": 0, "TEXCOORD_0": 2}}, "indices": 4, "material": {left}}},
      {{"attributes": {{"POSITION": 1, "TEXCOORD_0": 3}}, "indices": 4, "material": {right}}}]}}"#
    )
}

/// The normal map: the quad (Lambert ρ = 0.8 via ior 1, normal texel (204, 128, 230) at
/// scale 0.5) lit by a directional light from l = (1, 2, 4)/√21, irradiance 3, direct light
/// only. Every pixel is ρ/π·E·(p·l)·g with p the normalised (0.3, 0.002, 0.804) in the frame
/// (dp/du = +x, n × dp/du = +y, n = +z) and g Estevez et al.'s shadowing term
/// 2/(1 + √(1 + α²·tan²θ_l)), α² = min(tan²θ_p/8, 1): the frame's axes and signs and the
/// normal's scale all show in p·l.
#[test]
fn normal_mapped_quad_shades_with_the_analytic_normal() {
    let dir = scratch("normal");
    std::fs::copy(data("normal.png"), dir.join("normal.png")).unwrap();
    let l = [1.0f64, 2.0, 4.0].map(|x| x / 21f64.sqrt());
    // The light travels along −l: a node rotation taking −z to −l (rotation about the axis
    // z × l by the angle between z and l).
    let axis = [-l[1], l[0], 0.0];
    let s = (axis[0] * axis[0] + axis[1] * axis[1]).sqrt();
    let angle = l[2].acos();
    let q = [
        axis[0] / s * (angle / 2.0).sin(),
        axis[1] / s * (angle / 2.0).sin(),
        0.0,
        (angle / 2.0).cos(),
    ];
    let materials = r#"{"name": "bumpy", "normalTexture": {"index": 0, "scale": 0.5},
      "extensions": {"KHR_materials_ior": {"ior": 1.0}},
      "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}}"#;
    let extra = r#", "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_ior"],
  "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 3}]}},
  "images": [{"uri": "normal.png"}], "textures": [{"source": 0}]"#;
    let nodes = format!(
        r#"{{"mesh": 0}}, {{"camera": 0, "translation": [0, 0, 3]}},
    {{"rotation": [{}, {}, {}, {}], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}}"#,
        q[0], q[1], q[2], q[3]
    );
    let scene = quad_gltf(&dir, materials, extra, &both_halves(0), &nodes);
    let (w, h, px) = render(
        &scene,
        &[
            "--width",
            "16",
            "--height",
            "16",
            "--spp",
            "4",
            "--max-depth",
            "2",
        ],
    );
    let n = [204u8, 128, 230].map(|b| 2.0 * (b as f64 / 255.0) - 1.0);
    let p = [n[0] * 0.5, n[1] * 0.5, n[2]];
    let len = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
    let p = p.map(|x| x / len);
    let tan2 = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1]) / (v[2] * v[2]);
    let alpha2 = (tan2(p) / 8.0).min(1.0);
    let g = 2.0 / (1.0 + (1.0 + alpha2 * tan2(l)).sqrt());
    let pl = p[0] * l[0] + p[1] * l[1] + p[2] * l[2];
    let want = 0.8 / std::f64::consts::PI * 3.0 * pl * g;
    // The flat quad would give ρ/π·E·l_z; a swapped or mirrored frame another p·l.
    let flat = 0.8 / std::f64::consts::PI * 3.0 * l[2];
    assert!((want - flat).abs() > 0.02 * want);
    // Pixels well inside the quad (it covers |x|, |y| < 1 at distance 3, fov 0.8 rad).
    for y in 4..12 {
        for x in 4..12 {
            let c = px[(y * w + x) as usize];
            for v in c {
                assert!(
                    (v as f64 - want).abs() <= 1e-4 * want,
                    "pixel ({x}, {y}) of {w}×{h}: {c:?}, analytic {want}"
                );
            }
        }
    }
}

/// A textured emitter is light-sampled with its texture's value at the sampled point: a
/// light of two halves, each showing one texel of EMIT (nearest, KHR_texture_transform picks
/// the texel), above a white floor, renders as the same light made of two untextured halves
/// whose emission is those texels (direct light only). Were the light samples to use the
/// material's constant (the texture's mean, grey), the floor's colour would be grey instead.
#[test]
fn textured_emitter_is_sampled_at_its_texels() {
    let dir = scratch("emitter");
    std::fs::write(dir.join("emit.png"), {
        let f = std::fs::File::open(data("textured.gltf")).unwrap();
        let j: serde_json::Value = serde_json::from_reader(f).unwrap();
        let uri = j["images"][3]["uri"].as_str().unwrap().to_string();
        base64::decode(uri.split_once(',').unwrap().1).unwrap()
    })
    .unwrap();
    let texel = |i: usize| EMIT[i].map(|b| (srgb(b) * 4.0) as f32);
    let floor = r#"{"name": "floor", "extensions": {"KHR_materials_ior": {"ior": 1.0}},
      "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1], "metallicFactor": 0}}"#;
    let glow = |offset: f32| {
        format!(
            r#"{{"name": "glow{offset}", "emissiveFactor": [1, 1, 1],
      "emissiveTexture": {{"index": 0, "extensions": {{"KHR_texture_transform":
        {{"offset": [{offset}, 0], "scale": [0.5, 1]}}}}}},
      "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}},
      "pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}}}"#
        )
    };
    let plain = |c: [f32; 3]| {
        format!(
            r#"{{"name": "plain", "emissiveFactor": [{}, {}, {}],
      "extensions": {{"KHR_materials_emissive_strength": {{"emissiveStrength": 4}}}},
      "pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0}}}}"#,
            c[0] / 4.0,
            c[1] / 4.0,
            c[2] / 4.0
        )
    };
    let extra = r#", "extensionsUsed": ["KHR_materials_ior", "KHR_texture_transform",
    "KHR_materials_emissive_strength"],
  "samplers": [{"magFilter": 9728, "minFilter": 9728}],
  "images": [{"uri": "emit.png"}], "textures": [{"source": 0, "sampler": 0}]"#;
    let nodes = r#"{"mesh": 0, "translation": [0, 1, 0], "rotation": [0.7071068, 0, 0, 0.7071068]},
    {"mesh": 1, "translation": [0, -1, 0], "rotation": [-0.7071068, 0, 0, 0.7071068]},
    {"camera": 0, "translation": [0, 0, 3]}"#;
    let render_with = |name: &str, mats: String| {
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::copy(dir.join("emit.png"), d.join("emit.png")).unwrap();
        let meshes = format!("{}, {}", halves(1, 2), both_halves(0));
        let scene = quad_gltf(&d, &mats, extra, &meshes, nodes);
        render(
            &scene,
            &[
                "--width",
                "24",
                "--height",
                "24",
                "--spp",
                "256",
                "--max-depth",
                "2",
            ],
        )
    };
    // Emission strength 4 × the texel (factor 1): (u' = 0.5·u + offset) picks texel 0 or 1.
    let textured = render_with("textured", format!("{floor}, {}, {}", glow(0.0), glow(0.5)));
    let plain = render_with(
        "plain",
        format!("{floor}, {}, {}", plain(texel(0)), plain(texel(1))),
    );
    let (w, h, a) = textured;
    let b = plain.2;
    // The floor fills the lower part of the image: compare its mean per channel.
    let mean = |img: &[[f32; 3]]| {
        let mut m = [0.0f64; 3];
        let mut n = 0.0;
        for y in (h * 2 / 3)..h {
            for x in 0..w {
                for c in 0..3 {
                    m[c] += img[(y * w + x) as usize][c] as f64;
                }
                n += 1.0;
            }
        }
        m.map(|v| v / n)
    };
    let (ma, mb) = (mean(&a), mean(&b));
    assert!(mb.iter().all(|&v| v > 1e-3), "the floor is lit: {mb:?}");
    for c in 0..3 {
        assert!(
            (ma[c] - mb[c]).abs() <= 0.03 * mb[c],
            "channel {c}: textured {ma:?}, untextured {mb:?}"
        );
    }
    // A grey light would give equal channels; these differ by far more than the tolerance.
    assert!(mb[0] > 1.5 * mb[1] && mb[2] > 1.5 * mb[1], "{mb:?}");
}

/// BDPT cannot evaluate emission textures at its light vertices: it refuses the scene.
#[test]
fn bdpt_refuses_a_textured_emitter() {
    let dir = scratch("bdpt");
    std::fs::copy(data("textured.glb"), dir.join("t.glb")).unwrap();
    let o = luch(&[
        "render",
        dir.join("t.glb").to_str().unwrap(),
        "--integrator",
        "bdpt",
        "--spp",
        "1",
        "--width",
        "8",
        "--height",
        "8",
        "-q",
        "--out",
        dir.join("t.exr").to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("textured emitter"), "{e}");
}

/// Bad textures: each an error naming the file, the material and the texture slot, never a
/// panic (the .gltf copied into a scratch directory and edited).
#[test]
fn bad_textures_are_clear_errors() {
    let original = std::fs::read_to_string(data("textured.gltf")).unwrap();
    let json: serde_json::Value = serde_json::from_str(&original).unwrap();
    type Edit = fn(&mut serde_json::Value, &Path);
    let cases: [(&str, Edit, &[&str]); 8] = [
        (
            "missing",
            |_, dir| std::fs::remove_file(dir.join("base.png")).unwrap(),
            &["material \"base\"", "baseColorTexture", "base.png"],
        ),
        (
            "undecodable",
            |_, dir| std::fs::write(dir.join("mr.png"), b"\x89PNG\r\n\x1a\nnot really").unwrap(),
            &[
                "material \"mr\"",
                "metallicRoughnessTexture",
                "cannot decode",
            ],
        ),
        (
            "mime",
            |j, _| j["images"][3]["uri"] = "data:image/webp;base64,AAAA".into(),
            &["material \"glow\"", "emissiveTexture", "image/webp"],
        ),
        (
            "base64",
            |j, _| j["images"][3]["uri"] = "data:image/png;base64,***".into(),
            &["material \"glow\"", "base64"],
        ),
        (
            // A set the primitive does not have.
            "texcoord",
            |j, _| j["materials"][2]["normalTexture"]["texCoord"] = 1.into(),
            &["primitive 0", "TEXCOORD_1", "does not have"],
        ),
        (
            // Two sets in one material.
            "two sets",
            |j, _| {
                j["materials"][2]["pbrMetallicRoughness"]["baseColorTexture"] =
                    serde_json::json!({"index": 0, "texCoord": 1})
            },
            &[
                "material \"bumpy\"",
                "baseColorTexture reads TEXCOORD_1",
                "normalTexture reads TEXCOORD_0",
            ],
        ),
        (
            "normal transform",
            |j, _| {
                j["materials"][2]["normalTexture"]["extensions"] =
                    serde_json::json!({"KHR_texture_transform": {"scale": "big"}})
            },
            &[
                "material \"bumpy\"",
                "normalTexture",
                "KHR_texture_transform",
                "scale must be",
            ],
        ),
        (
            "index",
            |j, _| j["textures"][1]["source"] = 9.into(),
            &["textured.gltf", "not a valid glTF"],
        ),
    ];
    for (name, edit, needles) in cases {
        let dir = scratch(&format!("bad-{name}"));
        for f in ["base.png", "mr.png", "normal.png"] {
            std::fs::copy(data(f), dir.join(f)).unwrap();
        }
        let mut j = json.clone();
        edit(&mut j, &dir);
        let path = dir.join("textured.gltf");
        std::fs::write(&path, serde_json::to_string(&j).unwrap()).unwrap();
        let e = match luch::scene::format::load_scene_file(path.to_str().unwrap()) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e.to_string(),
        };
        for n in needles {
            assert!(e.contains(n), "{name}: {e:?} does not say {n:?}");
        }
    }
}
