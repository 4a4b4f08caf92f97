//! glTF 2.0 scenes (`.gltf` with external or embedded buffers, `.glb`), read with the `gltf`
//! crate: the default scene's node tree with its transforms, triangle primitives (positions,
//! normals, first texture coordinates, indices), metallic-roughness materials, the first
//! camera, and `KHR_lights_punctual` lights. docs/gltf.md says how each maps onto luch.
//!
//! Every accessor a primitive reads is checked against its buffer view and buffer before it is
//! read (the crate's readers slice without checking), so a file with a bad accessor is an error
//! naming the mesh, primitive and attribute, never a panic.

use crate::scene::desc::{
    Affine, Background, CameraDesc, DeltaLight, DirectionalLight, FilmDesc, Geometry,
    IntegratorDesc, MaterialDesc, MaterialKind, Opacity, PointLight, SceneDesc, SceneFile,
    ShapeDesc, SpotLight, WhittedDesc,
};
use crate::scene::format::toml::bake;
use crate::{Error, Result};
use glam::{DMat4, DVec3};
use std::path::Path;

/// The extensions luch reads; a file that requires another is refused.
const SUPPORTED_EXTENSIONS: &[&str] = &[
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_transmission",
    "KHR_materials_ior",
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
    let dir = path.parent().unwrap_or(Path::new("."));
    let doc = gltf.document;
    let buffers = gltf::import_buffers(&doc, Some(dir), gltf.blob)
        .map_err(|e| fail(format!("cannot read its buffers: {e}")))?;

    let mut materials: Vec<MaterialDesc> = Vec::new();
    let mut material_of = Vec::new();
    for m in doc.materials() {
        material_of.push(add_material(&m, &mut materials, &file));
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

/// glTF's metallic-roughness model on luch's BSDFs (docs/gltf.md): the dielectric part is a
/// GGX `roughplastic` (diffuse = base colour, η = ior, 1.5 by default: F0 = 0.04), the metal
/// part a GGX `roughconductor` whose normal-incidence reflectance is the base colour (k = 0,
/// η = (1 + √F0)/(1 − √F0) per channel), α = roughness² for both; 0 < metallic < 1 is their
/// `Blend` with weight metallic. Transmission ≥ ½ makes it a (rough) dielectric. Emission =
/// emissiveFactor × emissive strength. Surfaces reflect on both sides (glTF's `doubleSided`
/// is a rasteriser's culling flag; Cycles shades back faces too); they emit on both sides when
/// `doubleSided`.
fn add_material(m: &gltf::Material, out: &mut Vec<MaterialDesc>, file: &str) -> u32 {
    let pbr = m.pbr_metallic_roughness();
    let c = pbr.base_color_factor();
    let base = [c[0], c[1], c[2]].map(|x| x.clamp(0.0, 1.0));
    let metallic = pbr.metallic_factor().clamp(0.0, 1.0);
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let alpha = (roughness * roughness).max(1e-3);
    let ior = m.ior().filter(|&x| x.is_finite() && x > 1.0).unwrap_or(1.5);
    let name = m
        .name()
        .map(str::to_string)
        .unwrap_or_else(|| match m.index() {
            Some(i) => format!("material{i}"),
            None => "default".to_string(),
        });
    let strength = m.emissive_strength().unwrap_or(1.0).max(0.0);
    let emission = m.emissive_factor().map(|x| (x * strength).max(0.0));
    let has_textures = pbr.base_color_texture().is_some()
        || pbr.metallic_roughness_texture().is_some()
        || m.normal_texture().is_some()
        || m.emissive_texture().is_some()
        || m.occlusion_texture().is_some();
    if has_textures {
        eprintln!(
            "luch: warning: {file}: material {name:?}: its textures are not applied yet (their \
             factors are used)"
        );
    }
    let desc = |name: String, kind| MaterialDesc {
        name,
        kind,
        emission,
        two_sided: true,
        emits_both_sides: m.double_sided(),
        textures: Vec::new(),
        perturb: None,
        opacity: opacity(m, c[3]),
    };
    let transmission = m.transmission().map_or(0.0, |t| t.transmission_factor());
    if transmission >= 0.5 {
        let kind = if roughness == 0.0 {
            MaterialKind::Dielectric { ior, ext_ior: 1.0 }
        } else {
            MaterialKind::RoughDielectric {
                eta: ior,
                alpha_u: alpha,
                alpha_v: alpha,
                beckmann: false,
                specular_r: [1.0; 3],
                specular_t: base,
            }
        };
        let mut d = desc(name, kind);
        d.two_sided = false;
        out.push(d);
        return (out.len() - 1) as u32;
    }
    let plastic = MaterialKind::RoughPlastic {
        diffuse: base,
        specular: [1.0; 3],
        eta: ior,
        nonlinear: false,
        alpha,
        beckmann: false,
    };
    let eta = base.map(|f0| {
        let s = f0.min(0.999).sqrt();
        (1.0 + s) / (1.0 - s)
    });
    let metal = MaterialKind::RoughConductor {
        eta,
        k: [0.0; 3],
        specular: [1.0; 3],
        alpha_u: alpha,
        alpha_v: alpha,
        beckmann: false,
    };
    let kind = if metallic == 0.0 {
        plastic
    } else if metallic == 1.0 {
        metal
    } else {
        out.push(desc(format!("{name}/dielectric"), plastic));
        out.push(desc(format!("{name}/metal"), metal));
        let n = out.len() as u32;
        MaterialKind::Blend {
            weight: metallic,
            first: n - 2,
            second: n - 1,
        }
    };
    out.push(desc(name, kind));
    (out.len() - 1) as u32
}

struct Walk<'a> {
    file: &'a str,
    buffers: &'a [gltf::buffer::Data],
    material_of: &'a [u32],
    materials: Vec<MaterialDesc>,
    /// glTF's default material (spec 3.9.2: base colour 1, metallic 1, roughness 1), added
    /// when a primitive first uses it.
    default_material: Option<u32>,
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
                    S::TexCoords(0) => Some((D::Vec2, &[T::F32, T::U8, T::U16])),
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
            let uvs = match reader.read_tex_coords(0) {
                Some(t) => {
                    let t: Vec<[f32; 2]> = t.into_f32().collect();
                    if t.len() != n || t.iter().flatten().any(|x| !x.is_finite()) {
                        return Err(self.fail(format!(
                            "{what}: TEXCOORD_0 is not one finite (u, v) per vertex"
                        )));
                    }
                    Some(
                        triangles
                            .iter()
                            .map(|tri| tri.map(|k| t[k as usize]))
                            .collect(),
                    )
                }
                None => None,
            };
            let material = match prim.material().index() {
                Some(k) => self.material_of[k],
                None => match self.default_material {
                    Some(k) => k,
                    None => {
                        let k = add_material(&prim.material(), &mut self.materials, self.file);
                        self.default_material = Some(k);
                        k
                    }
                },
            };
            let source = format!("{} {what}", self.file);
            let geometry =
                bake(positions, triangles, normals, uvs, source, &affine).ok_or_else(|| {
                    self.fail(format!("{what}: not finite after its node's transform"))
                })?;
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
