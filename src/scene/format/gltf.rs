//! glTF 2.0 scenes (`.gltf` with external or embedded buffers, `.glb`), read with the `gltf`
//! crate: the default scene's node tree with its transforms, triangle primitives (positions,
//! normals, the material's texture-coordinate set, tangents, indices), metallic-roughness
//! materials, the first
//! camera, and `KHR_lights_punctual` lights. docs/gltf.md says how each maps onto luch.
//!
//! Every accessor a primitive reads is checked against its buffer view and buffer before it is
//! read (the crate's readers slice without checking), so a file with a bad accessor is an error
//! naming the mesh, primitive and attribute, never a panic.

use crate::scene::desc::{
    Affine, Background, CameraDesc, DeltaLight, DirectionalLight, FilmDesc, Geometry,
    IntegratorDesc, MaterialDesc, MaterialKind, MaterialTexture, Opacity, Perturb, PointLight,
    SceneDesc, SceneFile, ShapeDesc, SharedImage, SpotLight, TexFilter, TexSlot, TexWrap,
    TextureDesc, WhittedDesc, IDENTITY_UV,
};
use crate::scene::format::toml::bake;
use crate::scene::image::{srgb_to_linear, Image};
use crate::{Error, Result};
use glam::{DMat4, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// The extensions luch reads; a file that requires another is refused.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
    "KHR_texture_transform",
];

/// Width of the film when the file's camera gives only an aspect ratio (or there is none).
const DEFAULT_WIDTH: u32 = 960;

pub fn load_scene_file(path: &Path) -> Result<SceneFile> {
    let file = path.display().to_string();
    let fail = |msg: String| Error::new(format!("{file}: {msg}"));
    // A regular file under the mesh size cap (a FIFO or /dev/zero must not hang or grow).
    let bytes = crate::io::input::read_input(path, crate::io::input::MAX_MESH_BYTES)
        .map_err(|e| fail(format!("cannot read: {e}")))?;
    // The crate's validation indexes a primitive's POSITION accessor before checking that
    // it exists (gltf-json 1.4.1 panics: found by tests/gltf_scenes.rs's mutations), so the
    // primitives' accessor references are checked first, on the unvalidated document.
    let raw = gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|e| fail(format!("not a valid glTF: {e}")))?;
    let n_accessors = raw.document.accessors().len();
    for mesh in raw.document.as_json().meshes.iter() {
        for (pi, prim) in mesh.primitives.iter().enumerate() {
            let refs = prim
                .attributes
                .values()
                .map(|i| i.value())
                .chain(prim.indices.map(|i| i.value()));
            if let Some(bad) = refs.into_iter().find(|&i| i >= n_accessors) {
                return Err(fail(format!(
                    "not a valid glTF: a primitive {pi} of a mesh names accessor {bad}, but \
                     the file has {n_accessors}"
                )));
            }
        }
    }
    drop(raw);
    let gltf =
        gltf::Gltf::from_slice(&bytes).map_err(|e| fail(format!("not a valid glTF: {e}")))?;
    for ext in gltf.document.extensions_required() {
        if !SUPPORTED_EXTENSIONS.contains(&ext) {
            return Err(fail(format!(
                "requires extension {ext}, which luch does not support (supported: {})",
                SUPPORTED_EXTENSIONS.join(", ")
            )));
        }
    }
    // An image is a `uri` or a `bufferView` with a `mimeType` (glTF 2.0, "Images"); the crate's
    // validation does not check it and `Image::source` unwraps both (gltf 1.4.1 panics: found by
    // the fuzzer's gltf target), so it is checked here on the JSON.
    for (i, img) in gltf.document.as_json().images.iter().enumerate() {
        let problem = match (&img.uri, &img.buffer_view, &img.mime_type) {
            (None, None, _) => Some("has neither uri nor bufferView"),
            (Some(_), Some(_), _) => Some("has both uri and bufferView"),
            (None, Some(_), None) => Some("has a bufferView but no mimeType"),
            _ => None,
        };
        if let Some(p) = problem {
            return Err(fail(format!("not a valid glTF: image {i} {p}")));
        }
    }
    let dir = path.parent().unwrap_or(Path::new("."));
    let doc = gltf.document;
    let buffers = load_buffers(&doc, dir, gltf.blob).map_err(fail)?;

    let mut materials: Vec<MaterialDesc> = Vec::new();
    let mut material_of = Vec::new();
    let mut cache = TextureCache::new(&file, dir);
    for m in doc.materials() {
        material_of.push(add_material(&m, &mut materials, &mut cache, &buffers)?);
    }

    let scene = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .ok_or_else(|| fail("has no scene".into()))?;
    let mut walk = Walk {
        file: &file,
        buffers: &buffers,
        material_of: &material_of,
        materials,
        default_material: None,
        shapes: Vec::new(),
        camera: None,
        point_lights: Vec::new(),
        delta_lights: Vec::new(),
        skipped_primitives: 0,
    };
    for node in scene.nodes() {
        walk.node(&node, DMat4::IDENTITY, 0)?;
    }
    if walk.skipped_primitives > 0 {
        eprintln!(
            "luch: warning: {file}: {} primitive(s) that are not triangles (points, lines) left out",
            walk.skipped_primitives
        );
    }
    let materials = std::mem::take(&mut walk.materials);
    let emits = materials.iter().any(|m| m.is_emissive());
    let background = if walk.point_lights.is_empty() && walk.delta_lights.is_empty() && !emits {
        eprintln!(
            "luch: warning: {file}: no lights and no emissive materials: lit by a uniform white \
             environment (radiance 1)"
        );
        Background::Constant([1.0; 3])
    } else {
        Background::Constant([0.0; 3])
    };
    let (camera, aspect) = match walk.camera {
        Some(c) => c,
        None => {
            let c = framing_camera(&walk.shapes)
                .ok_or_else(|| fail("has no camera and no geometry to frame".into()))?;
            eprintln!(
                "luch: warning: {file}: no camera: looking at the scene's bounds from +z (eye \
                 {:?}, fov 40°)",
                c.eye.map(|x| (x * 1000.0).round() / 1000.0)
            );
            (c, None)
        }
    };
    let width = DEFAULT_WIDTH;
    let height = match aspect {
        Some(a) if a > 0.0 => ((width as f64 / a).round() as u32).clamp(1, 1 << 16),
        _ => width * 3 / 4,
    };
    Ok(SceneFile {
        scene: SceneDesc {
            source: file.clone(),
            base_dir: dir.to_path_buf(),
            camera,
            background,
            materials,
            shapes: walk.shapes,
            point_lights: walk.point_lights,
            delta_lights: walk.delta_lights,
            whitted: WhittedDesc::default(),
        },
        film: FilmDesc {
            width,
            height,
            ..FilmDesc::default()
        },
        integrator: IntegratorDesc::default(),
    })
}

/// glTF's `alphaMode` with the base colour's alpha `a` (docs/gltf.md): `OPAQUE` ignores it,
/// `MASK` is opaque where a ≥ `alphaCutoff` (default 0.5) and transparent elsewhere, `BLEND`
/// is a stochastic opacity a (the any-hit test of src/accel/alpha.rs: coverage, not an
/// ordered blend).
fn opacity(m: &gltf::Material, a: f32) -> Option<Opacity> {
    let a = a.clamp(0.0, 1.0);
    match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => None,
        gltf::material::AlphaMode::Mask => {
            (a < m.alpha_cutoff().unwrap_or(0.5)).then_some(Opacity::Value(0.0))
        }
        gltf::material::AlphaMode::Blend => (a < 1.0).then_some(Opacity::Value(a)),
    }
}

/// The conductor luch's glTF metal uses under a base colour texture: η = 1, k = 100 give a
/// Fresnel factor within 4·10⁻⁴ of 1 at every angle (F0 = k²/(4 + k²)), so the texel
/// (`specular`) is the reflectance (docs/gltf.md, "Metal under a base colour texture").
pub const TEXTURED_METAL_K: f32 = 100.0;

/// glTF's metallic-roughness model on luch's BSDFs (docs/gltf.md): the dielectric part is a
/// GGX `roughplastic` (diffuse = base colour, η = ior, 1.5 by default: F0 = 0.04), the metal
/// part a GGX `roughconductor` whose normal-incidence reflectance is the base colour (k = 0,
/// η = (1 + √F0)/(1 − √F0) per channel; under a base colour texture η = 1, k =
/// `TEXTURED_METAL_K` and the texture tints `specular`), α = roughness² for both; 0 <
/// metallic < 1 (or a metallic texture) is their `Blend` with weight metallic. Transmission ≥
/// ½ makes it a (rough) dielectric. Emission = emissiveFactor × emissive strength (× the
/// emissive texture). Textures are baked with their factors into linear images
/// (`TextureCache`); each slot's constant holds the baked image's mean. Surfaces reflect on
/// both sides (glTF's `doubleSided` is a rasteriser's culling flag; Cycles shades back faces
/// too); they emit on both sides when `doubleSided`.
/// What a primitive needs to know of its material: luch's material, the `TEXCOORD_n` set its
/// textures read, and whether it has a normal map (the primitive then carries tangents).
#[derive(Clone, Copy, Debug)]
struct MaterialRef {
    index: u32,
    uv_set: u32,
    normal_mapped: bool,
}

fn add_material(
    m: &gltf::Material,
    out: &mut Vec<MaterialDesc>,
    cache: &mut TextureCache,
    buffers: &[gltf::buffer::Data],
) -> Result<MaterialRef> {
    cache.sets.clear();
    let index = add_material_desc(m, out, cache, buffers)?;
    let name = out[index as usize].name.clone();
    // luch interpolates one (u, v) per hit: every texture of a material must name one set.
    let uv_set = match cache.sets.first() {
        None => 0,
        Some(&(_, first)) => {
            if let Some(&(slot, other)) = cache.sets.iter().find(|s| s.1 != first) {
                return Err(Error::new(format!(
                    "{}: material {name:?}: {} reads TEXCOORD_{first} but {slot} reads \
                     TEXCOORD_{other}; luch reads one texture-coordinate set per material",
                    cache.file, cache.sets[0].0
                )));
            }
            first
        }
    };
    Ok(MaterialRef {
        index,
        uv_set,
        normal_mapped: m.normal_texture().is_some(),
    })
}

fn add_material_desc(
    m: &gltf::Material,
    out: &mut Vec<MaterialDesc>,
    cache: &mut TextureCache,
    buffers: &[gltf::buffer::Data],
) -> Result<u32> {
    let file = cache.file.clone();
    let pbr = m.pbr_metallic_roughness();
    let c = pbr.base_color_factor();
    let mut base = [c[0], c[1], c[2]].map(|x| x.clamp(0.0, 1.0));
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let mut alpha = (roughness * roughness).max(1e-3);
    let ior = m.ior().filter(|&x| x.is_finite() && x > 1.0).unwrap_or(1.5);
    let name = m
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| match m.index() {
            Some(i) => format!("material{i}"),
            None => "default".to_string(),
        });
    let bits = |f: [f32; 3]| f.map(f32::to_bits);
    let strength = m.emissive_strength().unwrap_or(1.0).max(0.0);
    let mut emission = m.emissive_factor().map(|x| (x * strength).max(0.0));
    if !emission.iter().chain([&strength]).all(|x| x.is_finite()) {
        return Err(Error::new(format!(
            "{file}: material {name:?}: emissiveFactor × strength {emission:?} is not finite"
        )));
    }
    // Textures shared by every part (the emission belongs to the surface).
    let mut common = Vec::new();
    if let Some(info) = m.emissive_texture() {
        if emission.iter().any(|&e| e > 0.0) {
            let r = TexRef::info(info, "emissiveTexture");
            let (t, _) = cache.texture(&r, &name, buffers, Role::Color(bits(emission)))?;
            emission = t.mean();
            common.push(MaterialTexture {
                slot: TexSlot::Emission,
                texture: t,
            });
        }
    }
    let mut base_tex = None;
    let mut opacity = opacity(m, c[3]);
    if let Some(info) = pbr.base_color_texture() {
        let r = TexRef::info(info, "baseColorTexture");
        let (t, has_alpha) = cache.texture(&r, &name, buffers, Role::Color(bits(base)))?;
        base = t.mean();
        base_tex = Some(t);
        let mode = m.alpha_mode();
        if has_alpha && mode != gltf::material::AlphaMode::Opaque {
            let (a, _) = cache.texture(&r, &name, buffers, Role::Alpha)?;
            let scale = c[3].clamp(0.0, 1.0);
            opacity = Some(if mode == gltf::material::AlphaMode::Mask {
                Opacity::Cutoff {
                    texture: a,
                    scale,
                    cutoff: m.alpha_cutoff().unwrap_or(0.5),
                }
            } else {
                Opacity::Texture { texture: a, scale }
            });
        }
    }
    let (mut alpha_tex, mut weight_tex) = (None, None);
    let mut weight = metallic;
    if let Some(info) = pbr.metallic_roughness_texture() {
        let r = TexRef::info(info, "metallicRoughnessTexture");
        let (t, _) = cache.texture(&r, &name, buffers, Role::Roughness(roughness.to_bits()))?;
        alpha = t.mean()[0];
        alpha_tex = Some(t);
        if metallic > 0.0 {
            let (t, _) = cache.texture(&r, &name, buffers, Role::Metallic(metallic.to_bits()))?;
            weight = t.mean()[0];
            weight_tex = Some(t);
        }
    }
    let perturb = match m.normal_texture() {
        Some(n) => {
            let r = TexRef::normal(&n, &file, &name)?;
            let scale = n.scale();
            if !scale.is_finite() {
                return Err(Error::new(format!(
                    "{file}: material {name:?}: normalTexture scale {scale} is not finite"
                )));
            }
            let (t, _) = cache.texture(&r, &name, buffers, Role::Normal(scale.to_bits()))?;
            Some(Perturb::Normal { texture: t })
        }
        None => None,
    };
    fn tex(slot: TexSlot, t: &Option<TextureDesc>) -> impl Iterator<Item = MaterialTexture> {
        t.clone()
            .into_iter()
            .map(move |texture| MaterialTexture { slot, texture })
    }
    let desc = |name: String, kind, extra: Vec<MaterialTexture>| MaterialDesc {
        name,
        kind,
        emission,
        two_sided: true,
        emits_both_sides: m.double_sided(),
        textures: common.iter().cloned().chain(extra).collect(),
        perturb: perturb.clone(),
        opacity: opacity.clone(),
    };
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
    if transmission >= 0.5 {
        let (kind, extra) = if roughness == 0.0 {
            (MaterialKind::Dielectric { ior, ext_ior: 1.0 }, Vec::new())
        } else {
            (
                MaterialKind::RoughDielectric {
                    eta: ior,
                    alpha_u: alpha,
                    alpha_v: alpha,
                    beckmann: false,
                    specular_r: [1.0; 3],
                    specular_t: base,
                },
                tex(TexSlot::Transmittance, &base_tex)
                    .chain(tex(TexSlot::AlphaU, &alpha_tex))
                    .chain(tex(TexSlot::AlphaV, &alpha_tex))
                    .collect(),
            )
        };
        let mut d = desc(name, kind, extra);
        d.two_sided = false;
        out.push(d);
        return Ok((out.len() - 1) as u32);
    }
    if alpha_tex.is_some() && weight < 1.0 && m.ior() != Some(1.0) {
        // A warning, not an error: the dielectric part keeps one α.
        eprintln!(
            "luch: warning: {file}: material {name:?}: the roughness texture drives the metal's α \
             per texel; the dielectric part (roughplastic) takes its mean α {alpha:.4}"
        );
    }
    // KHR_materials_ior's ior = 1: the coat reflects nothing (F0 = 0), the dielectric part is
    // its diffuse base alone (Lambert; as Cycles' Principled BSDF at IOR 1).
    let plastic = if m.ior() == Some(1.0) {
        MaterialKind::Diffuse { reflectance: base }
    } else {
        MaterialKind::RoughPlastic {
            diffuse: base,
            specular: [1.0; 3],
            eta: ior,
            nonlinear: false,
            alpha,
            beckmann: false,
        }
    };
    let plastic_tex: Vec<_> = tex(TexSlot::Reflectance, &base_tex).collect();
    let (eta, k, specular) = if base_tex.is_some() {
        ([1.0; 3], [TEXTURED_METAL_K; 3], base)
    } else {
        let eta = base.map(|f0| {
            let s = f0.min(0.999).sqrt();
            (1.0 + s) / (1.0 - s)
        });
        (eta, [0.0; 3], [1.0; 3])
    };
    let metal = MaterialKind::RoughConductor {
        eta,
        k,
        specular,
        alpha_u: alpha,
        alpha_v: alpha,
        beckmann: false,
    };
    let metal_tex: Vec<_> = tex(TexSlot::Specular, &base_tex)
        .chain(tex(TexSlot::AlphaU, &alpha_tex))
        .chain(tex(TexSlot::AlphaV, &alpha_tex))
        .collect();
    if metallic == 0.0 {
        out.push(desc(name, plastic, plastic_tex));
    } else if metallic == 1.0 && weight_tex.is_none() {
        out.push(desc(name, metal, metal_tex));
    } else {
        out.push(desc(format!("{name}/dielectric"), plastic, plastic_tex));
        out.push(desc(format!("{name}/metal"), metal, metal_tex));
        let n = out.len() as u32;
        let kind = MaterialKind::Blend {
            weight,
            first: n - 2,
            second: n - 1,
        };
        out.push(desc(
            name,
            kind,
            tex(TexSlot::Weight, &weight_tex).collect(),
        ));
    }
    Ok((out.len() - 1) as u32)
}

struct Walk<'a> {
    file: &'a str,
    buffers: &'a [gltf::buffer::Data],
    material_of: &'a [MaterialRef],
    materials: Vec<MaterialDesc>,
    /// glTF's default material (spec 3.9.2: base colour 1, metallic 1, roughness 1), added
    /// when a primitive first uses it.
    default_material: Option<MaterialRef>,
    shapes: Vec<ShapeDesc>,
    /// The first camera met and its aspect ratio.
    camera: Option<(CameraDesc, Option<f64>)>,
    point_lights: Vec<PointLight>,
    delta_lights: Vec<DeltaLight>,
    skipped_primitives: usize,
}

/// Node trees deeper than this are refused (a cycle would otherwise recurse forever; the crate
/// does not check for cycles).
const MAX_DEPTH: usize = 256;

impl Walk<'_> {
    fn fail(&self, msg: String) -> Error {
        Error::new(format!("{}: {msg}", self.file))
    }

    fn node(&mut self, node: &gltf::Node, parent: DMat4, depth: usize) -> Result<()> {
        if depth > MAX_DEPTH {
            return Err(self.fail(format!(
                "node {} is nested deeper than {MAX_DEPTH} levels (a cycle?)",
                node.index()
            )));
        }
        let local = DMat4::from_cols_array_2d(&node.transform().matrix().map(|c| c.map(f64::from)));
        let m = parent * local;
        if !m.is_finite() {
            return Err(self.fail(format!(
                "node {}: its transform is not finite",
                node.index()
            )));
        }
        if let Some(mesh) = node.mesh() {
            self.mesh(&mesh, node, &m)?;
        }
        if let Some(cam) = node.camera() {
            if self.camera.is_none() {
                self.camera = Some(camera(&cam, &m, self.file)?);
            }
        }
        if let Some(light) = node.light() {
            self.light(&light, &m)?;
        }
        for child in node.children() {
            self.node(&child, m, depth + 1)?;
        }
        Ok(())
    }

    fn mesh(&mut self, mesh: &gltf::Mesh, node: &gltf::Node, m: &DMat4) -> Result<()> {
        let affine = Affine {
            linear: [0, 1, 2].map(|i| [0, 1, 2].map(|j| m.col(j)[i])),
            translation: [m.w_axis.x, m.w_axis.y, m.w_axis.z],
        };
        for (pi, prim) in mesh.primitives().enumerate() {
            let what = format!(
                "mesh {} ({}) primitive {pi}",
                mesh.index(),
                mesh.name().unwrap_or("unnamed")
            );
            if prim.mode() != gltf::mesh::Mode::Triangles {
                self.skipped_primitives += 1;
                continue;
            }
            // Check every accessor before the crate's reader slices into the buffers.
            // (Types too: the crate's readers assume what the spec allows per attribute.)
            use gltf::accessor::{DataType as T, Dimensions as D};
            use gltf::Semantic as S;
            for (sem, acc) in prim.attributes() {
                let allowed: Option<(D, &[T])> = match sem {
                    S::Positions | S::Normals => Some((D::Vec3, &[T::F32])),
                    S::Tangents => Some((D::Vec4, &[T::F32])),
                    S::TexCoords(_) => Some((D::Vec2, &[T::F32, T::U8, T::U16])),
                    _ => None,
                };
                if let Some((dims, types)) = allowed {
                    check_type(&acc, dims, types)
                        .map_err(|e| self.fail(format!("{what}, attribute {sem:?}: {e}")))?;
                    check_accessor(&acc, self.buffers)
                        .map_err(|e| self.fail(format!("{what}, attribute {sem:?}: {e}")))?;
                }
            }
            if let Some(acc) = prim.indices() {
                check_type(&acc, D::Scalar, &[T::U8, T::U16, T::U32])
                    .and_then(|_| check_accessor(&acc, self.buffers))
                    .map_err(|e| self.fail(format!("{what}, indices: {e}")))?;
            }
            let reader = prim.reader(|b| self.buffers.get(b.index()).map(|d| &d.0[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| self.fail(format!("{what} has no POSITION")))?
                .collect();
            let n = positions.len();
            if let Some(p) = positions
                .iter()
                .position(|p| p.iter().any(|x| !x.is_finite()))
            {
                return Err(self.fail(format!("{what}: position {p} is not finite")));
            }
            let indices: Vec<u32> = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if !indices.len().is_multiple_of(3) {
                return Err(self.fail(format!(
                    "{what}: {} indices is not a multiple of 3",
                    indices.len()
                )));
            }
            if let Some(&bad) = indices.iter().find(|&&i| i as usize >= n) {
                return Err(self.fail(format!("{what}: index {bad} is past its {n} vertices")));
            }
            let triangles: Vec<[u32; 3]> = indices
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]])
                .collect();
            if triangles.is_empty() {
                continue;
            }
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(|r| r.collect());
            if let Some(ns) = &normals {
                if ns.len() != n || ns.iter().flatten().any(|x| !x.is_finite()) {
                    return Err(self.fail(format!(
                        "{what}: NORMAL is not one finite normal per vertex"
                    )));
                }
            }
            // A zero normal (some exporters write them) would be refused later: drop them all.
            let normals = normals.filter(|ns| ns.iter().all(|v| v.iter().any(|&x| x != 0.0)));
            let mat = match prim.material().index() {
                Some(k) => self.material_of[k],
                None => match self.default_material {
                    Some(k) => k,
                    None => {
                        let mut none = TextureCache::new(self.file, Path::new("."));
                        let k = add_material(
                            &prim.material(),
                            &mut self.materials,
                            &mut none,
                            self.buffers,
                        )?;
                        self.default_material = Some(k);
                        k
                    }
                },
            };
            // The texture set the material's textures name (one per material).
            let set = mat.uv_set;
            let uvs = match reader.read_tex_coords(set) {
                Some(t) => {
                    let t: Vec<[f32; 2]> = t.into_f32().collect();
                    if t.len() != n || t.iter().flatten().any(|x| !x.is_finite()) {
                        return Err(self.fail(format!(
                            "{what}: TEXCOORD_{set} is not one finite (u, v) per vertex"
                        )));
                    }
                    Some(
                        triangles
                            .iter()
                            .map(|tri| tri.map(|k| t[k as usize]))
                            .collect::<Vec<_>>(),
                    )
                }
                None if set != 0 => {
                    return Err(self.fail(format!(
                        "{what}: its material's textures read TEXCOORD_{set}, which the \
                         primitive does not have"
                    )))
                }
                None => None,
            };
            // Normal maps' tangent frames: the file's TANGENT (xyz along +u, w = ±1 the
            // bitangent's sign), else MikkTSpace's from the normals and (u, v) (the spec's
            // SHOULD), else (no normals) derived per triangle after the transform.
            let file_tangents = match (mat.normal_mapped, reader.read_tangents()) {
                (true, Some(ts)) => {
                    let ts: Vec<[f32; 4]> = ts.collect();
                    if ts.len() != n || ts.iter().flatten().any(|x| !x.is_finite()) {
                        return Err(self.fail(format!(
                            "{what}: TANGENT is not one finite (x, y, z, w) per vertex"
                        )));
                    }
                    let tangent = |t: [f32; 4]| {
                        let l2 = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
                        if l2 > 0.0 && l2.is_finite() {
                            [t[0], t[1], t[2], if t[3] < 0.0 { -1.0 } else { 1.0 }]
                        } else {
                            [0.0; 4]
                        }
                    };
                    Some(
                        triangles
                            .iter()
                            .map(|tri| tri.map(|k| tangent(ts[k as usize])))
                            .collect(),
                    )
                }
                (true, None) => match (&normals, &uvs) {
                    (Some(ns), Some(uv)) => mikktspace_tangents(&positions, &triangles, ns, uv),
                    _ => None,
                },
                _ => None,
            };
            let derive = mat.normal_mapped && file_tangents.is_none() && uvs.is_some();
            let source = format!("{} {what}", self.file);
            let mut geometry = bake(
                positions,
                triangles,
                normals,
                uvs,
                file_tangents,
                source,
                &affine,
            )
            .ok_or_else(|| self.fail(format!("{what}: not finite after its node's transform")))?;
            if derive {
                if let Geometry::Triangles {
                    positions,
                    triangles,
                    uvs: Some(uvs),
                    tangents,
                    ..
                } = &mut geometry
                {
                    *tangents = Some(crate::scene::desc::uv_tangents(positions, triangles, uvs));
                }
            }
            let material = mat.index;
            self.shapes.push(ShapeDesc {
                name: format!(
                    "{}/{}",
                    node.name()
                        .map_or_else(|| format!("node{}", node.index()), str::to_string),
                    pi
                ),
                material,
                geometry,
                to_world: Affine::IDENTITY,
                flip_normals: false,
            });
        }
        Ok(())
    }

    /// `KHR_lights_punctual`: colour × intensity taken as luch's radiant intensity (W/sr:
    /// point, spot) or irradiance (W/m²: directional); no photometric conversion (docs/gltf.md).
    fn light(&mut self, light: &gltf::khr_lights_punctual::Light, m: &DMat4) -> Result<()> {
        let c = light.color();
        let i = light.intensity();
        let power = [0, 1, 2].map(|k| c[k] * i);
        if power.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(self.fail(format!(
                "light {}: colour × intensity {power:?} is not finite and non-negative",
                light.index()
            )));
        }
        let pos = m.transform_point3(DVec3::ZERO);
        let dir = m.transform_vector3(DVec3::NEG_Z).normalize();
        match light.kind() {
            gltf::khr_lights_punctual::Kind::Point => self.point_lights.push(PointLight {
                position: pos.to_array(),
                intensity: power,
            }),
            gltf::khr_lights_punctual::Kind::Directional => {
                self.delta_lights
                    .push(DeltaLight::Directional(DirectionalLight {
                        direction: dir.to_array(),
                        irradiance: power,
                    }))
            }
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => {
                // Shines along local −z: a frame whose +z is that direction, at the light.
                let f = crate::scene::format::toml::frame(dir.to_array());
                let outer = outer_cone_angle.to_degrees().clamp(1e-3, 90.0);
                let inner = inner_cone_angle.to_degrees().clamp(1e-3, outer);
                self.delta_lights.push(DeltaLight::Spot(SpotLight {
                    to_world: Affine {
                        linear: f,
                        translation: pos.to_array(),
                    },
                    intensity: power,
                    cutoff_angle_deg: outer,
                    beam_width_deg: inner,
                }))
            }
        }
        Ok(())
    }
}

/// The camera at node transform `m`: glTF cameras look along their local −z with +y up.
fn camera(cam: &gltf::Camera, m: &DMat4, file: &str) -> Result<(CameraDesc, Option<f64>)> {
    match cam.projection() {
        gltf::camera::Projection::Perspective(p) => {
            let eye = m.transform_point3(DVec3::ZERO);
            let fwd = m.transform_vector3(DVec3::NEG_Z).normalize();
            let up = m.transform_vector3(DVec3::Y).normalize();
            let yfov = (p.yfov() as f64).to_degrees();
            let usable = eye.is_finite() && fwd.is_finite() && up.is_finite() && yfov > 0.0;
            if !usable || yfov >= 180.0 {
                return Err(Error::new(format!(
                    "{file}: camera {}: not a usable perspective camera (yfov {yfov}°)",
                    cam.index()
                )));
            }
            let clip = {
                let near = p.znear() as f64;
                let far = p.zfar().map_or(f64::INFINITY, f64::from);
                (near > 0.0 && far > near).then_some([near, far.min(f64::MAX)])
            };
            Ok((
                CameraDesc {
                    eye: eye.to_array(),
                    look_at: (eye + fwd).to_array(),
                    up: up.to_array(),
                    fov_y_deg: yfov,
                    lens: None,
                    clip,
                },
                p.aspect_ratio().map(f64::from),
            ))
        }
        gltf::camera::Projection::Orthographic(_) => Err(Error::new(format!(
            "{file}: camera {}: orthographic cameras are not supported",
            cam.index()
        ))),
    }
}

/// A camera on the +z side of the scene's bounds, looking at their centre, far enough that
/// the bounding sphere fits a 40° vertical field of view.
fn framing_camera(shapes: &[ShapeDesc]) -> Option<CameraDesc> {
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for s in shapes {
        if let Geometry::Triangles { positions, .. } = &s.geometry {
            for p in positions {
                let p = DVec3::from(p.map(f64::from));
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return None;
    }
    let c = (lo + hi) * 0.5;
    let r = ((hi - lo).length() * 0.5).max(1e-3);
    let d = r / (20f64.to_radians()).sin() * 1.1;
    Some(CameraDesc {
        eye: (c + DVec3::new(0.0, 0.0, d)).to_array(),
        look_at: c.to_array(),
        up: [0.0, 1.0, 0.0],
        fov_y_deg: 40.0,
        lens: None,
        clip: None,
    })
}

/// An accessor of the dimensions and one of the component types the spec allows for its use.
fn check_type(
    acc: &gltf::Accessor,
    dims: gltf::accessor::Dimensions,
    types: &[gltf::accessor::DataType],
) -> std::result::Result<(), String> {
    if acc.dimensions() != dims || !types.contains(&acc.data_type()) {
        return Err(format!(
            "accessor {} is {:?} of {:?}; expected {dims:?} of {types:?}",
            acc.index(),
            acc.dimensions(),
            acc.data_type()
        ));
    }
    Ok(())
}

/// The bytes an accessor covers must lie inside its buffer view and the view inside its
/// buffer (glTF 2.0 §3.6.2: offset + stride·(count − 1) + element size ≤ view length).
fn check_accessor(
    acc: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(), String> {
    let Some(view) = acc.view() else {
        return Err("sparse or view-less accessors are not supported".into());
    };
    if acc.sparse().is_some() {
        return Err("sparse accessors are not supported".into());
    }
    let buffer = buffers
        .get(view.buffer().index())
        .ok_or_else(|| format!("buffer {} does not exist", view.buffer().index()))?;
    view.offset()
        .checked_add(view.length())
        .filter(|&e| e <= buffer.len())
        .ok_or_else(|| {
            format!(
                "buffer view {} (offset {}, length {}) runs past its buffer of {} bytes",
                view.index(),
                view.offset(),
                view.length(),
                buffer.len()
            )
        })?;
    let elem = acc.size();
    let stride = view.stride().unwrap_or(elem);
    if stride < elem {
        return Err(format!(
            "byte stride {stride} is smaller than its element ({elem} bytes)"
        ));
    }
    if acc.count() == 0 {
        return Ok(());
    }
    let need = (acc.count() - 1)
        .checked_mul(stride)
        .and_then(|x| x.checked_add(elem))
        .and_then(|x| x.checked_add(acc.offset()));
    match need {
        Some(n) if n <= view.length() => Ok(()),
        _ => Err(format!(
            "accessor {} ({} elements of {elem} bytes, stride {stride}, offset {}) runs past \
             buffer view {} of {} bytes",
            acc.index(),
            acc.count(),
            acc.offset(),
            view.index(),
            view.length()
        )),
    }
}

/// `KHR_texture_transform`: offset, rotation, scale and the texCoord override.
type Transform = ([f32; 2], f32, [f32; 2], Option<u32>);

/// A texture reference of a material: the texture, its `texCoord` set and its
/// `KHR_texture_transform` (offset, rotation, scale, texCoord override), with the material
/// property's name for messages.
struct TexRef<'a> {
    texture: gltf::Texture<'a>,
    tex_coord: u32,
    transform: Option<Transform>,
    slot: &'static str,
}

impl<'a> TexRef<'a> {
    /// A normal texture, with its `KHR_texture_transform` (which gltf 1.4 exposes only as
    /// raw JSON on normal textures).
    fn normal(n: &gltf::material::NormalTexture<'a>, file: &str, mat: &str) -> Result<Self> {
        let transform = match n.extension_value("KHR_texture_transform") {
            None => None,
            Some(v) => Some(raw_texture_transform(v).map_err(|e| {
                Error::new(format!(
                    "{file}: material {mat:?}, normalTexture: KHR_texture_transform: {e}"
                ))
            })?),
        };
        Ok(TexRef {
            texture: n.texture(),
            tex_coord: n.tex_coord(),
            transform,
            slot: "normalTexture",
        })
    }

    fn info(info: gltf::texture::Info<'a>, slot: &'static str) -> Self {
        let transform = info
            .texture_transform()
            .map(|t| (t.offset(), t.rotation(), t.scale(), t.tex_coord()));
        TexRef {
            texture: info.texture(),
            tex_coord: info.tex_coord(),
            transform,
            slot,
        }
    }
}

/// MikkTSpace tangent frames of a primitive without `TANGENT`, per triangle corner in its
/// local space (glTF 2.0, 3.7.2.1: clients SHOULD compute them with MikkTSpace from the
/// positions, normals and texture coordinates; the `bevy_mikktspace` crate). MikkTSpace's
/// bitangent follows +v, glTF's normal-map +Y points up the image (−v), so the algorithm is
/// given v' = 1 − v, as Blender's exporter computes them; its sign is then glTF's w. None when
/// it fails; a corner it leaves without a frame gets w = 0 (the shading's own frame).
fn mikktspace_tangents(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    normals: &[[f32; 3]],
    uvs: &[[[f32; 2]; 3]],
) -> Option<Vec<[[f32; 4]; 3]>> {
    struct Mesh<'a> {
        positions: &'a [[f32; 3]],
        triangles: &'a [[u32; 3]],
        normals: &'a [[f32; 3]],
        uvs: &'a [[[f32; 2]; 3]],
        out: Vec<[[f32; 4]; 3]>,
    }
    impl bevy_mikktspace::Geometry for Mesh<'_> {
        fn num_faces(&self) -> usize {
            self.triangles.len()
        }
        fn num_vertices_of_face(&self, _: usize) -> usize {
            3
        }
        fn position(&self, f: usize, v: usize) -> [f32; 3] {
            self.positions[self.triangles[f][v] as usize]
        }
        fn normal(&self, f: usize, v: usize) -> [f32; 3] {
            self.normals[self.triangles[f][v] as usize]
        }
        fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
            let [u, w] = self.uvs[f][v];
            [u, 1.0 - w]
        }
        fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, f: usize, v: usize) {
            self.out[f][v] = match t {
                Some(t) => {
                    let e = t.tangent_encoded();
                    let ok = e.iter().all(|x| x.is_finite())
                        && e[0] * e[0] + e[1] * e[1] + e[2] * e[2] > 0.0;
                    match ok {
                        true => [e[0], e[1], e[2], if e[3] < 0.0 { -1.0 } else { 1.0 }],
                        false => [0.0; 4],
                    }
                }
                None => [0.0; 4],
            };
        }
    }
    let mut m = Mesh {
        positions,
        triangles,
        normals,
        uvs,
        out: vec![[[0.0; 4]; 3]; triangles.len()],
    };
    bevy_mikktspace::generate_tangents(&mut m).ok()?;
    Some(m.out)
}

/// How a texture's texels become the linear image luch looks up (each (image, role) baked
/// once and shared by every material that uses it: docs/gltf.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Role {
    /// RGB, sRGB-decoded, times a factor (the f32 bits of baseColorFactor or
    /// emissiveFactor × strength).
    Color([u32; 3]),
    /// The alpha channel (linear).
    Alpha,
    /// α = max((G · roughnessFactor)², 1e-3), the GGX α of glTF's roughness.
    Roughness(u32),
    /// B · metallicFactor.
    Metallic(u32),
    /// A tangent-space normal map with `scale` s folded in: c' = ((2c − 1)·(s, s, 1) + 1)/2.
    Normal(u32),
}

/// Decoded images of one file and the linear images baked from them.
struct TextureCache {
    file: String,
    dir: PathBuf,
    decoded: HashMap<usize, Arc<image::DynamicImage>>,
    baked: HashMap<(usize, Role), Arc<Image>>,
    /// The texture sets (`texCoord`) the current material's textures read, with their slots.
    sets: Vec<(&'static str, u32)>,
}

/// The largest image side luch takes (as `Image::load`).
const MAX_IMAGE_SIDE: u32 = 1 << 24;

impl TextureCache {
    fn new(file: &str, dir: &Path) -> Self {
        TextureCache {
            file: file.to_string(),
            dir: dir.to_path_buf(),
            decoded: HashMap::new(),
            baked: HashMap::new(),
            sets: Vec::new(),
        }
    }

    /// The encoded bytes of image `img` and the format its MIME type (or, for a file without
    /// one, its content) says.
    fn encoded(
        &self,
        img: &gltf::Image,
        buffers: &[gltf::buffer::Data],
    ) -> std::result::Result<(Vec<u8>, image::ImageFormat), String> {
        let by_mime = |m: &str| match m {
            "image/png" => Ok(image::ImageFormat::Png),
            "image/jpeg" => Ok(image::ImageFormat::Jpeg),
            other => Err(format!(
                "mimeType {other:?} is not supported (image/png, image/jpeg)"
            )),
        };
        match img.source() {
            gltf::image::Source::View { view, mime_type } => {
                let fmt = by_mime(mime_type)?;
                let buffer = buffers
                    .get(view.buffer().index())
                    .ok_or_else(|| format!("buffer {} does not exist", view.buffer().index()))?;
                let bytes = view
                    .offset()
                    .checked_add(view.length())
                    .filter(|&e| e <= buffer.len())
                    .map(|e| buffer[view.offset()..e].to_vec())
                    .ok_or_else(|| {
                        format!(
                            "buffer view {} (offset {}, length {}) runs past its buffer of {} \
                             bytes",
                            view.index(),
                            view.offset(),
                            view.length(),
                            buffer.len()
                        )
                    })?;
                Ok((bytes, fmt))
            }
            gltf::image::Source::Uri { uri, mime_type } => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let (mime, bytes) = data_uri(rest)?;
                    let mime = if mime.is_empty() {
                        mime_type.unwrap_or("")
                    } else {
                        mime
                    };
                    let fmt = by_mime(mime)?;
                    Ok((bytes, fmt))
                } else {
                    let path = self.dir.join(local_uri_path(uri)?);
                    let bytes =
                        crate::io::input::read_input(&path, crate::io::input::MAX_IMAGE_BYTES)
                            .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                    let fmt = match mime_type {
                        Some(m) => by_mime(m)?,
                        None => match image::guess_format(&bytes) {
                            Ok(f @ (image::ImageFormat::Png | image::ImageFormat::Jpeg)) => f,
                            _ => {
                                return Err(format!("{} is not a PNG or JPEG file", path.display()))
                            }
                        },
                    };
                    Ok((bytes, fmt))
                }
            }
        }
    }

    /// Image `img`, decoded once.
    fn decoded(
        &mut self,
        img: &gltf::Image,
        buffers: &[gltf::buffer::Data],
    ) -> std::result::Result<Arc<image::DynamicImage>, String> {
        if let Some(d) = self.decoded.get(&img.index()) {
            return Ok(d.clone());
        }
        let (bytes, fmt) = self.encoded(img, buffers)?;
        let d = image::load_from_memory_with_format(&bytes, fmt)
            .map_err(|e| format!("cannot decode it as {fmt:?}: {e}"))?;
        let (w, h) = (d.width(), d.height());
        if w == 0 || h == 0 || w >= MAX_IMAGE_SIDE || h >= MAX_IMAGE_SIDE {
            return Err(format!(
                "it is {w}x{h}: sides must be at least 1 and below 2^24"
            ));
        }
        let d = Arc::new(d);
        self.decoded.insert(img.index(), d.clone());
        Ok(d)
    }

    /// The linear image of texture `t` in `role`, and whether the source has an alpha
    /// channel.
    fn baked(
        &mut self,
        img: &gltf::Image,
        buffers: &[gltf::buffer::Data],
        role: Role,
    ) -> std::result::Result<(Arc<Image>, bool), String> {
        let src = self.decoded(img, buffers)?;
        let has_alpha = src.color().has_alpha();
        if let Some(b) = self.baked.get(&(img.index(), role)) {
            return Ok((b.clone(), has_alpha));
        }
        let (w, h) = (src.width(), src.height());
        // 16 bits per channel keep 8-bit values exactly: x/65535 = b/255 for x = 257·b.
        let px = src.to_rgba16();
        let unit = |x: u16| x as f64 / 65535.0;
        let (channels, data): (u32, Vec<f32>) = match role {
            Role::Color(f) => {
                let f = f.map(|b| f32::from_bits(b) as f64);
                (
                    3,
                    px.pixels()
                        .flat_map(|p| {
                            [0, 1, 2].map(|c| (srgb_to_linear(unit(p.0[c])) * f[c]) as f32)
                        })
                        .collect(),
                )
            }
            Role::Alpha => (1, px.pixels().map(|p| unit(p.0[3]) as f32).collect()),
            Role::Roughness(f) => {
                let f = f32::from_bits(f) as f64;
                (
                    1,
                    px.pixels()
                        .map(|p| {
                            let r = (unit(p.0[1]) * f).clamp(0.0, 1.0);
                            (r * r).max(1e-3) as f32
                        })
                        .collect(),
                )
            }
            Role::Metallic(f) => {
                let f = f32::from_bits(f) as f64;
                (
                    1,
                    px.pixels()
                        .map(|p| (unit(p.0[2]) * f).clamp(0.0, 1.0) as f32)
                        .collect(),
                )
            }
            Role::Normal(s) => {
                let s = f32::from_bits(s) as f64;
                (
                    3,
                    px.pixels()
                        .flat_map(|p| {
                            [0, 1, 2].map(|c| {
                                let n = 2.0 * unit(p.0[c]) - 1.0;
                                let n = if c < 2 { n * s } else { n };
                                ((n + 1.0) * 0.5) as f32
                            })
                        })
                        .collect(),
                )
            }
        };
        let mut im = Image::from_f32(w, h, channels, data);
        im.path = PathBuf::from(format!(
            "{}#image{}{}",
            self.file,
            img.index(),
            img.name().map_or(String::new(), |n| format!(" ({n})"))
        ));
        let im = Arc::new(im);
        self.baked.insert((img.index(), role), im.clone());
        Ok((im, has_alpha))
    }

    /// Texture `t` of material `mat` as luch's bitmap in `role` (its sampler's wrap and
    /// filter, its texture transform), and whether its image has an alpha channel.
    fn texture(
        &mut self,
        t: &TexRef,
        mat: &str,
        buffers: &[gltf::buffer::Data],
        role: Role,
    ) -> Result<(TextureDesc, bool)> {
        let what = format!(
            "{}: material {mat:?}, {} (texture {})",
            self.file,
            t.slot,
            t.texture.index()
        );
        let fail = |msg: String| Error::new(format!("{what}: {msg}"));
        let set = t.transform.and_then(|x| x.3).unwrap_or(t.tex_coord);
        self.sets.push((t.slot, set));
        let img = t.texture.source();
        let (image, has_alpha) = self
            .baked(&img, buffers, role)
            .map_err(|e| fail(format!("image {}: {e}", img.index())))?;
        let sampler = t.texture.sampler();
        let wrap_of = |w: gltf::texture::WrappingMode| match w {
            gltf::texture::WrappingMode::Repeat => TexWrap::Repeat,
            gltf::texture::WrappingMode::MirroredRepeat => TexWrap::Mirror,
            gltf::texture::WrappingMode::ClampToEdge => TexWrap::Clamp,
        };
        let wrap = [wrap_of(sampler.wrap_s()), wrap_of(sampler.wrap_t())];
        let filter = match sampler.mag_filter() {
            Some(gltf::texture::MagFilter::Nearest) => TexFilter::Nearest,
            _ => TexFilter::Bilinear,
        };
        let to_uv = match t.transform {
            None => IDENTITY_UV,
            Some((o, r, s, _)) => {
                if !(o.iter().chain(&s).all(|x| x.is_finite()) && r.is_finite()) {
                    return Err(fail("KHR_texture_transform is not finite".into()));
                }
                texture_transform(o, r, s)
            }
        };
        Ok((
            TextureDesc::Bitmap {
                image: SharedImage(image),
                filter,
                wrap,
                to_uv,
            },
            has_alpha,
        ))
    }
}

/// `KHR_texture_transform` read from its JSON object: `offset` [0, 0], `rotation` 0, `scale`
/// [1, 1] and `texCoord` (none) by default; anything else of the wrong type is an error.
fn raw_texture_transform(v: &serde_json::Value) -> std::result::Result<Transform, String> {
    let obj = v.as_object().ok_or("not a JSON object")?;
    let pair = |key: &str, default: [f32; 2]| -> std::result::Result<[f32; 2], String> {
        match obj.get(key) {
            None => Ok(default),
            Some(x) => match x.as_array().map(|a| a.iter().map(|c| c.as_f64()).collect()) {
                Some(Some::<Vec<f64>>(a)) if a.len() == 2 => Ok([a[0] as f32, a[1] as f32]),
                _ => Err(format!(
                    "{key} must be an array of two numbers, not {}",
                    short(x)
                )),
            },
        }
    };
    let rotation = match obj.get("rotation") {
        None => 0.0,
        Some(x) => x
            .as_f64()
            .ok_or_else(|| format!("rotation must be a number, not {}", short(x)))?
            as f32,
    };
    let tex_coord = match obj.get("texCoord") {
        None => None,
        Some(x) => Some(
            x.as_u64()
                .and_then(|k| u32::try_from(k).ok())
                .ok_or_else(|| {
                    format!("texCoord must be a non-negative integer, not {}", short(x))
                })?,
        ),
    };
    Ok((
        pair("offset", [0.0; 2])?,
        rotation,
        pair("scale", [1.0; 2])?,
        tex_coord,
    ))
}

/// A JSON value for a message, cut to 40 characters.
fn short(x: &serde_json::Value) -> String {
    let s = x.to_string();
    match s.char_indices().nth(40) {
        Some((i, _)) => format!("{}…", &s[..i]),
        None => s,
    }
}

/// `KHR_texture_transform`'s uv' = T(offset)·R(rotation)·S(scale)·uv as the rows of a 2×3
/// map: R = [[cos r, sin r], [−sin r, cos r]] (the extension's GLSL matrix).
pub fn texture_transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> [[f32; 3]; 2] {
    let (sin, cos) = (rotation as f64).sin_cos();
    let (sx, sy) = (scale[0] as f64, scale[1] as f64);
    [
        [(cos * sx) as f32, (sin * sy) as f32, offset[0]],
        [(-sin * sx) as f32, (cos * sy) as f32, offset[1]],
    ]
}

/// The buffers' bytes (glTF 2.0, "Buffers"): the GLB's binary chunk, a base64 `data:` URI, or
/// a file beside the glTF (a relative or `file:` URI, percent-decoded), read as every input
/// is read: a regular file under the mesh size cap. This replaces `gltf::import_buffers`
/// (1.4.1), which reads any path to its end (a FIFO hangs, /dev/zero grows without bound) and
/// unwraps the percent-decoding of a relative URI (it panics when that decodes to invalid
/// UTF-8: found by the fuzzer's gltf target). As the crate does, a buffer shorter than its
/// byteLength is an error and each is zero-padded to a multiple of 4 bytes.
fn load_buffers(
    doc: &gltf::Document,
    dir: &Path,
    mut blob: Option<Vec<u8>>,
) -> std::result::Result<Vec<gltf::buffer::Data>, String> {
    let mut out = Vec::new();
    for b in doc.buffers() {
        let i = b.index();
        let mut data = match b.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                format!("buffer {i} is the GLB's binary chunk, which the file does not have")
            })?,
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    data_uri(rest).map_err(|e| format!("buffer {i}: {e}"))?.1
                } else {
                    let path =
                        dir.join(local_uri_path(uri).map_err(|e| format!("buffer {i}: {e}"))?);
                    crate::io::input::read_input(&path, crate::io::input::MAX_MESH_BYTES)
                        .map_err(|e| format!("buffer {i}: cannot read {}: {e}", path.display()))?
                }
            }
        };
        if data.len() < b.length() {
            return Err(format!(
                "buffer {i} holds {} bytes, but its byteLength is {}",
                data.len(),
                b.length()
            ));
        }
        while data.len() % 4 != 0 {
            data.push(0);
        }
        out.push(gltf::buffer::Data(data));
    }
    Ok(out)
}

/// A `data:` URI after its scheme (RFC 2397, base64 only, as glTF's buffers and images use
/// it): the media type (possibly empty) and the decoded bytes.
fn data_uri(rest: &str) -> std::result::Result<(&str, Vec<u8>), String> {
    let (head, payload) = rest
        .split_once(',')
        .ok_or_else(|| "a data: URI without a ','".to_string())?;
    let Some(mime) = head.strip_suffix(";base64") else {
        return Err("a data: URI that is not base64".into());
    };
    let bytes =
        base64::decode(payload).map_err(|e| format!("its data: URI is not valid base64: {e}"))?;
    Ok((mime, bytes))
}

/// The file path of a relative or `file:` URI: percent-decoded (RFC 3986, "%XX" is one
/// byte), and UTF-8 once decoded. Other schemes (http:, …) are refused.
fn local_uri_path(uri: &str) -> std::result::Result<String, String> {
    let rest = match uri
        .strip_prefix("file://")
        .or_else(|| uri.strip_prefix("file:"))
    {
        Some(r) => r,
        None if uri.contains(':') => {
            let scheme: String = uri
                .split(':')
                .next()
                .unwrap_or("")
                .chars()
                .take(32)
                .collect();
            return Err(format!(
                "the URI scheme {scheme:?} is not supported (a relative path, file: or data:)"
            ));
        }
        None => uri,
    };
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut k = 0;
    while k < bytes.len() {
        let hex = |c: u8| (c as char).to_digit(16);
        if bytes[k] == b'%' && k + 2 < bytes.len() {
            if let (Some(h), Some(l)) = (hex(bytes[k + 1]), hex(bytes[k + 2])) {
                out.push((h * 16 + l) as u8);
                k += 3;
                continue;
            }
        }
        out.push(bytes[k]);
        k += 1;
    }
    String::from_utf8(out).map_err(|_| "its uri is not UTF-8 once percent-decoded".to_string())
}
