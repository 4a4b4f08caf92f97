//! The compiled scene: a [`SceneDesc`] turned once into what the stages read — triangles (world
//! space, with material ids, precomputed corner/edges/normal, optional vertex normals),
//! analytic shapes (canonical form + transform, for `accel::analytic`), materials, the one
//! light list with its selection CDF, the camera, the background, the Whitted extras, and the
//! [`Features`] the scene uses, from which the renderer decides which stages and kernels run.
//! It holds no render settings (film size, samples, depth, integrator: those are
//! `integrator::RenderSettings`), and nothing changes it after [`CompiledScene::from_desc`].

pub use super::camera::Camera;
use super::desc::{
    Affine, Background, CameraDesc, DeltaLight, Geometry, MaterialDesc, MaterialKind, SceneDesc,
    ShapeDesc, WhittedDesc,
};
use super::envmap::EnvTables;
use super::shape_map::{f32_map, local_box};
use crate::{Error, Result};
use glam::DVec3;

/// A one-sided Lambertian surface that may also emit: the input of the triangle-only
/// [`CompiledScene::new`] (tests and the built-in box use it).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance ρ per RGB channel (linear).
    pub reflectance: [f32; 3],
    /// Emitted radiance on the front side (linear RGB); zero for non-emitters.
    pub emission: [f32; 3],
}

impl Material {
    pub fn is_emissive(&self) -> bool {
        self.emission.iter().any(|&e| e > 0.0)
    }

    fn to_desc(self, k: usize) -> MaterialDesc {
        MaterialDesc {
            name: format!("material{k}"),
            kind: MaterialKind::Diffuse {
                reflectance: self.reflectance,
            },
            emission: self.emission,
            two_sided: false,
            emits_both_sides: false,
            textures: Vec::new(),
            perturb: None,
            opacity: None,
        }
    }
}

/// An analytic shape as the world keeps it: the description's canonical geometry and map;
/// `accel::analytic::AnalyticSet` is built from these, in this order (shape k has primitive id
/// `triangles.len() + k`).
#[derive(Clone, Debug, PartialEq)]
pub struct AnalyticShape {
    pub name: String,
    pub geometry: Geometry,
    pub to_world: Affine,
    pub material: u32,
    /// The front side is the other one (Mitsuba's `flip_normals`).
    pub flip_normals: bool,
}

/// What a light is, for sampling.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Emissive triangle `prim`: uniform by area.
    Triangle { prim: u32 },
    /// Emissive sphere (uniform scale only): the cone of directions it subtends.
    Sphere {
        prim: u32,
        center: [f32; 3],
        radius: f32,
    },
    /// Emissive disk (any affine map keeps it a flat ellipse, uniform by area):
    /// center + x·axis_u + y·axis_v for (x, y) in the unit disk.
    Disk {
        prim: u32,
        center: [f32; 3],
        axis_u: [f32; 3],
        axis_v: [f32; 3],
        normal: [f32; 3],
    },
    /// Point light.
    Point { position: [f32; 3] },
    /// Spot light (Mitsuba's `spot`): at `position`; `to_local` holds the rows of the inverse
    /// of its frame's linear part (a world direction d has local coordinates
    /// (row0·d, row1·d, row2·d), the light shining along local +z); `cone` is
    /// `luch_kernels::emitters::spot_cone_params` of its angles.
    Spot {
        position: [f32; 3],
        to_local: [[f32; 3]; 3],
        cone: [f32; 4],
    },
    /// Directional light (Mitsuba's `directional`): its light travels along unit `direction`.
    Directional { direction: [f32; 3] },
    /// The environment map (`CompiledScene::env`): importance-sampled by its luminance.
    Env,
}

/// One light: its kind, radiance (intensity for point and spot lights, irradiance for
/// directional ones), area (0 for delta lights), whether
/// it emits from both sides (its material is two-sided), and the probability that light
/// sampling picks it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    pub radiance: [f32; 3],
    pub two_sided: bool,
    /// A sphere light whose front (emitting) side is the inside.
    pub inward: bool,
    pub area: f64,
    pub pick: f64,
}

/// Which emitter a light belongs to ([`CompiledScene::emitter_of`]).
pub type EmitterId = (u8, u32);

/// Marks "no light" in `CompiledScene::prim_light`.
pub const NO_LIGHT: u32 = u32::MAX;

/// What a scene uses: the renderer runs only the stages and kernels these name.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Features {
    pub triangles: bool,
    /// Bounded analytic shapes (in the BVH) and unbounded planes (tested beside it).
    pub analytic: bool,
    pub planes: bool,
    /// Triangles with vertex normals (interpolated shading normals).
    pub smooth_normals: bool,
    pub diffuse: bool,
    pub phong: bool,
    pub mirror: bool,
    pub dielectric: bool,
    pub glossy: bool,
    /// Mitsuba's BSDFs (issue 13): smooth and rough conductors, smooth and rough plastics,
    /// rough and thin dielectrics.
    pub conductor: bool,
    pub rough_conductor: bool,
    pub plastic: bool,
    pub rough_plastic: bool,
    pub rough_dielectric: bool,
    pub thin_dielectric: bool,
    /// Some microfacet BSDF is anisotropic (α_u ≠ α_v): its tangent frame must follow the
    /// surface's parameterisation (Mitsuba's dp/du), not an arbitrary basis.
    pub anisotropic: bool,
    /// Some material is a blend of two (picked per vertex).
    pub blend: bool,
    /// Some used material has a texture: hits evaluate their (u, v).
    pub textured: bool,
    /// Some used material perturbs its shading normal (bump or normal map): hits evaluate
    /// their dp/du, dp/dv.
    pub perturbed: bool,
    /// Any surface emits (emission is looked up on hits).
    pub emission: bool,
    /// Light sampling (next-event estimation) has something to sample.
    pub area_lights: bool,
    pub point_lights: bool,
    pub spot_lights: bool,
    pub directional_lights: bool,
    pub sphere_lights: bool,
    pub disk_lights: bool,
    pub background: bool,
    /// The background is an environment map with some light: misses look it up, and it is
    /// light-sampled (`LightKind::Env`).
    pub env_map: bool,
    pub thin_lens: bool,
}

impl Features {
    /// Whether any non-delta BSDF exists (only those take light samples).
    pub fn light_sampled_bsdfs(&self) -> bool {
        self.diffuse
            || self.phong
            || self.glossy
            || self.rough_conductor
            || self.plastic
            || self.rough_plastic
            || self.rough_dielectric
    }

    /// Whether any BSDF transmits (paths then carry η² for Russian roulette).
    pub fn transmission(&self) -> bool {
        self.dielectric || self.rough_dielectric || self.thin_dielectric
    }

    /// Whether any delta light (point, spot, directional) exists.
    pub fn delta_lights(&self) -> bool {
        self.point_lights || self.spot_lights || self.directional_lights
    }

    /// Whether next-event estimation runs.
    pub fn nee(&self) -> bool {
        (self.area_lights || self.delta_lights() || self.env_map) && self.light_sampled_bsdfs()
    }

    /// Each BSDF kind a material row can have (black, which only ends paths, aside): whether
    /// some material uses it, and its name in stats output. The one list of them, for
    /// `names` and for the shade-order choice (`wavefront::sort::worth_sorting`).
    pub fn bsdf_kinds(&self) -> [(bool, &'static str); 12] {
        [
            (self.diffuse, "diffuse"),
            (self.phong, "phong"),
            (self.mirror, "mirror"),
            (self.dielectric, "dielectric"),
            (self.glossy, "glossy"),
            (self.conductor, "conductor"),
            (self.rough_conductor, "roughconductor"),
            (self.plastic, "plastic"),
            (self.rough_plastic, "roughplastic"),
            (self.rough_dielectric, "roughdielectric"),
            (self.thin_dielectric, "thindielectric"),
            (self.blend, "blendbsdf"),
        ]
    }

    /// Whether a microfacet BSDF (rough conductor, dielectric or plastic) is used.
    pub fn microfacet(&self) -> bool {
        self.rough_conductor || self.rough_dielectric || self.rough_plastic
    }

    /// The names of what is on, for stats output.
    pub fn names(&self) -> Vec<&'static str> {
        let geometry = [
            (self.triangles, "triangles"),
            (self.analytic, "analytic"),
            (self.planes, "planes"),
            (self.smooth_normals, "smooth-normals"),
        ];
        let lights = [
            (self.emission, "emission"),
            (self.area_lights, "area-lights"),
            (self.point_lights, "point-lights"),
            (self.spot_lights, "spot-lights"),
            (self.directional_lights, "directional-lights"),
            (self.sphere_lights, "sphere-lights"),
            (self.disk_lights, "disk-lights"),
            (self.background, "background"),
            (self.env_map, "env-map"),
            (self.thin_lens, "thin-lens"),
            (self.nee(), "nee"),
        ];
        geometry
            .iter()
            .chain(&self.bsdf_kinds())
            .chain(&lights)
            .filter(|x| x.0)
            .map(|x| x.1)
            .collect()
    }
}

/// The scene as the stages see it (immutable once built; shared by every worker).
#[derive(Clone, Debug)]
pub struct CompiledScene {
    /// Where it came from (file or `builtin:NAME`), for messages.
    pub source: String,
    /// Vertex positions (for the BVH build and the tests).
    pub positions: Vec<[f32; 3]>,
    /// Unit vertex normals beside `positions` (zero where a vertex has none).
    pub vertex_normals: Vec<[f32; 3]>,
    /// Triangles as vertex indices; the primitive id of a hit indexes this list.
    pub triangles: Vec<[u32; 3]>,
    /// Material of each triangle.
    pub tri_material: Vec<u32>,
    /// The description's shape each triangle came from (an emitter, for light selection).
    pub tri_shape: Vec<u32>,
    /// Whether triangle i interpolates vertex normals.
    pub tri_smooth: Vec<bool>,
    /// Per triangle, its corners' (u, v) (the mesh's, or Mitsuba's default); filled only when
    /// some material has a texture, empty otherwise.
    pub tri_uv: Vec<[[f32; 2]; 3]>,
    /// Per triangle, its corners' normal-map tangent frames (`Geometry::Triangles::tangents`;
    /// w = 0: none); filled only when (u, v) are kept and some mesh has them, empty otherwise.
    pub tri_tangent: Vec<[[f32; 4]; 3]>,
    pub materials: Vec<MaterialDesc>,
    /// Per triangle: first corner, the two edges from it, unit geometric normal
    /// (normalize((p1-p0) × (p2-p0)), computed in f64) and area.
    pub p0: Vec<[f32; 3]>,
    pub e1: Vec<[f32; 3]>,
    pub e2: Vec<[f32; 3]>,
    pub normal: Vec<[f32; 3]>,
    pub area: Vec<f64>,
    /// Analytic shapes; shape k is primitive `triangles.len() + k`.
    pub analytic: Vec<AnalyticShape>,
    /// Zero-area triangles of meshes that were left out.
    pub dropped_triangles: usize,
    /// Every light (triangle, sphere, disk and point lights) and the cumulative pick CDF.
    pub lights: Vec<Light>,
    pub light_cdf: Vec<f32>,
    /// Per primitive (triangles, then analytic shapes): its index in `lights`, or NO_LIGHT.
    pub prim_light: Vec<u32>,
    pub camera: Camera,
    pub background: Background,
    /// The environment map's sampling tables (with `Background::Map`).
    pub env: Option<std::sync::Arc<EnvTables>>,
    pub features: Features,
    /// Whitted-mode extras (materials' coefficients, sky, square lights, compat rules).
    pub whitted: WhittedDesc,
}

/// One named group of triangles with a material, as scene descriptions list them.
pub struct Shape<'a> {
    pub name: &'a str,
    pub vertices: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    pub material: u32,
}

impl CompiledScene {
    /// SHA-256 of everything that can change a rendered pixel: geometry, materials (and their
    /// textures' texels), lights, camera, background, features — not `source` or where files
    /// were, so the shards of a farm that mount the scene at different paths agree. The
    /// `.lpart` header carries it; `luch merge` refuses parts whose hashes differ.
    pub fn content_hash(&self) -> [u8; 32] {
        use sha2::{Digest, Sha256};
        // Listed without `..`: a new field fails to compile here until it is hashed.
        let CompiledScene {
            source: _,
            positions,
            vertex_normals,
            triangles,
            tri_material,
            tri_shape,
            tri_smooth,
            tri_uv,
            tri_tangent,
            materials,
            // Derived by this build from the fields hashed (positions, triangles, lights,
            // materials), and the build is in the part's header: hashing them again would
            // only cost time (a third of the hash on a 1M-triangle scene).
            p0: _,
            e1: _,
            e2: _,
            normal: _,
            area: _,
            analytic,
            dropped_triangles,
            lights,
            light_cdf: _,
            prim_light: _,
            camera,
            background,
            env,
            features,
            whitted,
        } = self;
        let mut h = Sha256::new();
        // The big arrays as their bits (formatting millions of floats would cost seconds),
        // each preceded by its length so that no two layouts hash alike.
        let mut words = |tag: &str, n: usize, it: &mut dyn Iterator<Item = u32>| {
            h.update(tag.as_bytes());
            h.update((n as u64).to_le_bytes());
            let mut buf = Vec::with_capacity(4096);
            for w in it {
                buf.extend_from_slice(&w.to_le_bytes());
                if buf.len() >= 4096 {
                    h.update(&buf);
                    buf.clear();
                }
            }
            h.update(&buf);
        };
        fn v3(v: &[[f32; 3]]) -> impl Iterator<Item = u32> + '_ {
            v.iter().flatten().map(|x| x.to_bits())
        }
        words("positions", positions.len(), &mut v3(positions));
        words(
            "vertex_normals",
            vertex_normals.len(),
            &mut v3(vertex_normals),
        );
        words(
            "triangles",
            triangles.len(),
            &mut triangles.iter().flatten().copied(),
        );
        words(
            "tri_material",
            tri_material.len(),
            &mut tri_material.iter().copied(),
        );
        words("tri_shape", tri_shape.len(), &mut tri_shape.iter().copied());
        words(
            "tri_smooth",
            tri_smooth.len(),
            &mut tri_smooth.iter().map(|&b| b as u32),
        );
        words(
            "tri_uv",
            tri_uv.len(),
            &mut tri_uv.iter().flatten().flatten().map(|x| x.to_bits()),
        );
        words(
            "tri_tangent",
            tri_tangent.len(),
            &mut tri_tangent.iter().flatten().flatten().map(|x| x.to_bits()),
        );
        // The rest through Debug (images print their size and a checksum of their texels,
        // not their path).
        let text = format!(
            "{materials:?}|{analytic:?}|{dropped_triangles}|{lights:?}|{camera:?}|\
             {background:?}|{env:?}|{features:?}|{whitted:?}"
        );
        h.update(text.as_bytes());
        h.finalize().into()
    }

    /// A triangle-only world of diffuse materials (pinhole camera, black background, 16 spp,
    /// unlimited depth): validates indices, finite vertices and non-degenerate triangles (a
    /// zero-area triangle here is an error, not dropped).
    pub fn new(shapes: &[Shape], materials: Vec<Material>, camera: Camera) -> Result<Self> {
        let desc = SceneDesc {
            source: "world".into(),
            base_dir: ".".into(),
            camera: CameraDesc {
                eye: [0.0, 0.0, 0.0],
                look_at: [0.0, 0.0, -1.0],
                up: [0.0, 1.0, 0.0],
                fov_y_deg: 45.0,
                lens: None,
                clip: None,
            },
            background: Background::Constant([0.0; 3]),
            materials: materials
                .iter()
                .enumerate()
                .map(|(k, m)| m.to_desc(k))
                .collect(),
            shapes: shapes
                .iter()
                .map(|s| ShapeDesc {
                    name: s.name.to_string(),
                    material: s.material,
                    geometry: Geometry::Triangles {
                        positions: s.vertices.to_vec(),
                        triangles: s.triangles.to_vec(),
                        normals: None,
                        uvs: None,
                        tangents: None,
                        source: s.name.to_string(),
                    },
                    to_world: Affine::IDENTITY,
                    flip_normals: false,
                })
                .collect(),
            point_lights: Vec::new(),
            delta_lights: Vec::new(),
            whitted: WhittedDesc::default(),
        };
        let mut w = Self::build(&desc, true)?;
        w.camera = camera;
        Ok(w)
    }

    /// The world a description asks for. Zero-area mesh triangles are dropped (counted in
    /// `dropped_triangles`); everything else invalid is an error naming the shape.
    pub fn from_desc(desc: &SceneDesc) -> Result<Self> {
        Self::build(desc, false)
    }

    fn build(desc: &SceneDesc, strict: bool) -> Result<Self> {
        let src = &desc.source;
        let camera = Camera::from_desc(&desc.camera, src)?;
        let mut w = CompiledScene {
            source: src.clone(),
            positions: Vec::new(),
            vertex_normals: Vec::new(),
            triangles: Vec::new(),
            tri_material: Vec::new(),
            tri_shape: Vec::new(),
            tri_smooth: Vec::new(),
            tri_uv: Vec::new(),
            tri_tangent: Vec::new(),
            materials: desc.materials.clone(),
            p0: Vec::new(),
            e1: Vec::new(),
            e2: Vec::new(),
            normal: Vec::new(),
            area: Vec::new(),
            analytic: Vec::new(),
            dropped_triangles: 0,
            lights: Vec::new(),
            light_cdf: Vec::new(),
            prim_light: Vec::new(),
            camera,
            background: desc.background.clone(),
            env: match &desc.background {
                Background::Map(m) => Some(std::sync::Arc::new(EnvTables::new(m)?)),
                _ => None,
            },
            features: Features::default(),
            whitted: desc.whitted.clone(),
        };
        let keep_uvs = desc.materials.iter().any(|m| {
            !m.textures.is_empty()
                || m.perturb.is_some()
                || matches!(
                    m.opacity,
                    Some(crate::scene::desc::Opacity::Texture { .. })
                        | Some(crate::scene::desc::Opacity::Cutoff { .. })
                )
        });
        for (shape_index, s) in desc.shapes.iter().enumerate() {
            if s.material as usize >= w.materials.len() {
                return Err(Error::new(format!(
                    "{src}: shape '{}': material {} does not exist",
                    s.name, s.material
                )));
            }
            match &s.geometry {
                Geometry::Triangles {
                    positions,
                    triangles,
                    normals,
                    uvs,
                    tangents,
                    ..
                } => w.add_triangles(
                    s,
                    shape_index as u32,
                    positions,
                    triangles,
                    normals.as_deref(),
                    keep_uvs.then_some(uvs.as_deref()),
                    tangents.as_deref().filter(|_| keep_uvs),
                    strict,
                )?,
                g => {
                    if s.to_world.inverse_linear().is_none()
                        || s.to_world.translation.iter().any(|x| !x.is_finite())
                    {
                        return Err(Error::new(format!(
                            "{src}: shape '{}': its transform is singular or not finite",
                            s.name
                        )));
                    }
                    if let Geometry::Polygon { vertices } = g {
                        if vertices.len() < 3 {
                            return Err(Error::new(format!(
                                "{src}: shape '{}': a polygon needs at least 3 vertices",
                                s.name
                            )));
                        }
                    }
                    // The f32 map the kernels use must exist too (a valid f64 map can
                    // overflow f32: a radius of 1e-40, a centre at 1e39).
                    local_box(g)
                        .and_then(|b| f32_map(&s.to_world, b))
                        .map_err(|e| Error::new(format!("{src}: shape '{}': {e}", s.name)))?;
                    w.analytic.push(AnalyticShape {
                        name: s.name.clone(),
                        geometry: g.clone(),
                        to_world: s.to_world,
                        material: s.material,
                        flip_normals: s.flip_normals,
                    });
                }
            }
        }
        if !w.tri_tangent.is_empty() {
            w.tri_tangent.resize(w.triangles.len(), [[0.0; 4]; 3]);
        }
        w.collect_lights(desc)?;
        w.features = w.find_features();
        crate::accel::alpha::AlphaMasks::check_analytic(&w)?;
        Ok(w)
    }

    #[allow(clippy::too_many_arguments)]
    fn add_triangles(
        &mut self,
        s: &ShapeDesc,
        shape_index: u32,
        vertices: &[[f32; 3]],
        triangles: &[[u32; 3]],
        normals: Option<&[[f32; 3]]>,
        // Some(corner uvs or None = the default) when (u, v) are kept.
        uvs: Option<Option<&[[[f32; 2]; 3]]>>,
        tangents: Option<&[[[f32; 4]; 3]]>,
        strict: bool,
    ) -> Result<()> {
        let src = &self.source;
        // Per-corner data: one triple per triangle, every number finite.
        fn check_corners<const N: usize>(
            data: &[[[f32; N]; 3]],
            n: usize,
            (what, item): (&str, &str),
            shape: &str,
            src: &str,
        ) -> Result<()> {
            if data.len() != n {
                return Err(Error::new(format!(
                    "{src}: shape '{shape}': {} {what} triples for {n} triangles",
                    data.len()
                )));
            }
            if data.iter().flatten().flatten().any(|x| !x.is_finite()) {
                return Err(Error::new(format!(
                    "{src}: shape '{shape}': a {item} is not finite"
                )));
            }
            Ok(())
        }
        if let Some(ts) = tangents {
            check_corners(ts, triangles.len(), ("tangent", "tangent"), &s.name, src)?;
            // Triangles before the first mesh with tangents have none.
            self.tri_tangent.resize(self.triangles.len(), [[0.0; 4]; 3]);
        }
        if let Some(Some(uv)) = uvs {
            let what = ("texture-coordinate", "texture coordinate");
            check_corners(uv, triangles.len(), what, &s.name, src)?;
        }
        let base = self.positions.len() as u32;
        for v in vertices {
            if v.iter().any(|c| !c.is_finite()) {
                return Err(Error::new(format!(
                    "{src}: shape '{}': vertex {v:?} is not finite",
                    s.name
                )));
            }
        }
        let smooth = normals.is_some();
        if let Some(n) = normals {
            if n.len() != vertices.len() {
                return Err(Error::new(format!(
                    "{src}: shape '{}': {} normals for {} vertices",
                    s.name,
                    n.len(),
                    vertices.len()
                )));
            }
            for (k, v) in n.iter().enumerate() {
                let v64 = d3(*v);
                let l = v64.dot(v64).sqrt();
                if !(l > 0.0 && l.is_finite()) {
                    return Err(Error::new(format!(
                        "{src}: shape '{}': normal {k} {v:?} is zero or not finite",
                        s.name
                    )));
                }
                self.vertex_normals.push(f3(v64 / l));
            }
        } else {
            self.vertex_normals
                .extend(std::iter::repeat_n([0.0; 3], vertices.len()));
        }
        self.positions.extend_from_slice(vertices);
        for (k, t) in triangles.iter().enumerate() {
            if t.iter().any(|&i| i as usize >= vertices.len()) {
                return Err(Error::new(format!(
                    "{src}: shape '{}': triangle {k} indexes a vertex past {}",
                    s.name,
                    vertices.len()
                )));
            }
            let [a, b, c] = t.map(|i| d3(vertices[i as usize]));
            let (e1, e2) = (b - a, c - a);
            let n = e1.cross(e2);
            let len = n.dot(n).sqrt();
            if len.is_nan() || len <= 0.0 {
                if strict {
                    return Err(Error::new(format!(
                        "{src}: shape '{}': triangle {k} is degenerate (zero area)",
                        s.name
                    )));
                }
                self.dropped_triangles += 1;
                continue;
            }
            self.triangles.push(t.map(|i| i + base));
            self.tri_material.push(s.material);
            self.tri_shape.push(shape_index);
            self.tri_smooth.push(smooth);
            if let Some(uv) = uvs {
                self.tri_uv
                    .push(uv.map_or(crate::scene::desc::DEFAULT_CORNER_UVS, |uv| uv[k]));
            }
            if tangents.is_some() || !self.tri_tangent.is_empty() {
                self.tri_tangent
                    .push(tangents.map_or([[0.0; 4]; 3], |ts| ts[k]));
            }
            self.p0.push(f3(a));
            self.e1.push(f3(e1));
            self.e2.push(f3(e2));
            self.normal.push(f3(n / len));
            self.area.push(0.5 * len);
        }
        Ok(())
    }

    /// The emitter light `k` belongs to: an emitting shape (all of a mesh's triangles are one
    /// emitter; an analytic shape is one), or the light itself (point, spot, directional),
    /// or the environment. The fixed pick is uniform over emitters, then by area within one;
    /// the light tree keeps one emitter's lights together in its leaves.
    pub fn emitter_of(&self, k: usize) -> EmitterId {
        match self.lights[k].kind {
            LightKind::Triangle { prim } => (0, self.tri_shape[prim as usize]),
            LightKind::Sphere { prim, .. } | LightKind::Disk { prim, .. } => (1, prim),
            LightKind::Point { .. } | LightKind::Spot { .. } | LightKind::Directional { .. } => {
                (2, k as u32)
            }
            LightKind::Env => (3, 0),
        }
    }

    /// Lights: every emissive triangle, emissive uniformly scaled sphere and emissive disk,
    /// and the point, spot and directional lights, picked uniformly over emitters and by area within one (lights
    /// with zero power are dropped: π·A·mean(L_e) for area lights, 4π·mean(I) for point
    /// lights, mean(I) or mean(E) for spot and directional lights). Emissive shapes of other kinds still emit when hit, but
    /// are not light-sampled (their hits get full MIS weight, so the estimate stays
    /// unbiased).
    fn collect_lights(&mut self, desc: &SceneDesc) -> Result<()> {
        let nt = self.triangles.len();
        self.prim_light = vec![NO_LIGHT; nt + self.analytic.len()];
        let mean = |c: [f32; 3]| (c[0] as f64 + c[1] as f64 + c[2] as f64) / 3.0;
        for i in 0..nt {
            let m = &self.materials[self.tri_material[i] as usize];
            if m.is_emissive() {
                self.prim_light[i] = self.lights.len() as u32;
                self.lights.push(Light {
                    kind: LightKind::Triangle { prim: i as u32 },
                    radiance: m.emission,
                    two_sided: m.emits_both_sides,
                    inward: false,
                    area: self.area[i],
                    pick: std::f64::consts::PI * self.area[i] * mean(m.emission),
                });
            }
        }
        for (k, a) in self.analytic.iter().enumerate() {
            let m = &self.materials[a.material as usize];
            if !m.is_emissive() {
                continue;
            }
            let prim = (nt + k) as u32;
            let t = &a.to_world;
            let col = |j: usize| DVec3::new(t.linear[0][j], t.linear[1][j], t.linear[2][j]);
            let kind_area = match a.geometry {
                Geometry::Sphere => uniform_scale(t).map(|r| {
                    (
                        LightKind::Sphere {
                            prim,
                            center: f3(DVec3::from(t.translation)),
                            radius: r as f32,
                        },
                        4.0 * std::f64::consts::PI * r * r,
                    )
                }),
                Geometry::Disk => {
                    let (u, v) = (col(0), col(1));
                    let n = u.cross(v);
                    let len = n.dot(n).sqrt();
                    Some((
                        LightKind::Disk {
                            prim,
                            center: f3(DVec3::from(t.translation)),
                            axis_u: f3(u),
                            axis_v: f3(v),
                            normal: f3(if a.flip_normals { -n / len } else { n / len }),
                        },
                        std::f64::consts::PI * len,
                    ))
                }
                _ => None,
            };
            if let Some((kind, area)) = kind_area {
                self.prim_light[prim as usize] = self.lights.len() as u32;
                self.lights.push(Light {
                    kind,
                    radiance: m.emission,
                    two_sided: m.emits_both_sides,
                    inward: a.flip_normals,
                    area,
                    pick: std::f64::consts::PI * area * mean(m.emission),
                });
            }
        }
        for p in &desc.point_lights {
            // Finite in f32, as the shading stage holds it (1e39 is a finite f64).
            if p.position.iter().any(|c| !(*c as f32).is_finite())
                || p.intensity.iter().any(|c| !(c.is_finite() && *c >= 0.0))
            {
                return Err(Error::new(format!(
                    "{}: point light at {:?}: position and intensity must be finite (intensity >= 0)",
                    self.source, p.position
                )));
            }
            self.lights.push(Light {
                kind: LightKind::Point {
                    position: f3(DVec3::from(p.position)),
                },
                radiance: p.intensity,
                two_sided: false,
                inward: false,
                area: 0.0,
                pick: 4.0 * std::f64::consts::PI * mean(p.intensity),
            });
        }
        for l in &desc.delta_lights {
            let (kind, radiance) = self.delta_light(l)?;
            self.lights.push(Light {
                kind,
                radiance,
                two_sided: false,
                inward: false,
                area: 0.0,
                // Only whether it is zero matters here (selection is uniform over emitters).
                pick: mean(radiance),
            });
        }
        if let Some(env) = self.env.as_ref().filter(|e| e.total > 0.0) {
            // Its shadow rays end beyond the scene's bounds, which a plane does not have.
            if self
                .analytic
                .iter()
                .any(|a| matches!(a.geometry, Geometry::Plane))
            {
                return Err(Error::new(format!(
                    "{}: an environment map needs a bounded scene (this one has an infinite \
                     plane; use a rectangle)",
                    self.source
                )));
            }
            self.lights.push(Light {
                kind: LightKind::Env,
                radiance: [env.scale; 3],
                two_sided: false,
                inward: false,
                area: 0.0,
                pick: env.total,
            });
        }
        let total: f64 = self.lights.iter().map(|l| l.pick).sum();
        if total > 0.0 {
            // Uniformly over emitters, then by area within one (Mitsuba's choice). Power
            // (π·A·mean L_e, the classic choice, still in `pick` here) starves small bright
            // lights next to a huge dim one: the Spaceship's sky sphere of radius 100 had
            // 99.7 % of the power and its rectangle lights, which light the floor, 0.1 %
            // each (6–13× Mitsuba's error there); half power, half uniform still left 2.5–3×.
            // An emitter is a shape (its triangles, or an analytic shape) or a point light.
            let mut groups: std::collections::HashMap<EmitterId, f64> = Default::default();
            for (k, l) in self.lights.iter().enumerate() {
                let key = self.emitter_of(k);
                *groups.entry(key).or_default() += l.area.max(1.0e-300);
            }
            let n = groups.len() as f64;
            let mut c = 0.0;
            for k in 0..self.lights.len() {
                let l = &self.lights[k];
                let key = self.emitter_of(k);
                let pick = l.area.max(1.0e-300) / groups[&key] / n;
                self.lights[k].pick = pick;
                c += pick;
                self.light_cdf.push(c as f32);
            }
            if let Some(last) = self.light_cdf.last_mut() {
                *last = 1.0;
            }
        } else {
            // Emitters with zero power (e.g. black point lights): nothing to sample.
            self.lights.clear();
            self.prim_light.fill(NO_LIGHT);
        }
        Ok(())
    }

    /// A spot or directional light of the description, checked, as a light kind and its
    /// intensity (spot) or irradiance (directional).
    fn delta_light(&self, l: &DeltaLight) -> Result<(LightKind, [f32; 3])> {
        let src = &self.source;
        match l {
            DeltaLight::Spot(s) => {
                let to_local = s.to_world.inverse_linear();
                let finite = s.to_world.translation.iter().all(|x| x.is_finite())
                    && to_local.is_some_and(|m| m.iter().flatten().all(|x| x.is_finite()));
                let (g, b) = (s.cutoff_angle_deg, s.beam_width_deg);
                if !finite
                    || s.intensity.iter().any(|c| !(c.is_finite() && *c >= 0.0))
                    || !(g > 0.0 && g <= 180.0 && b >= 0.0 && b <= g)
                {
                    return Err(Error::new(format!(
                        "{src}: spot light at {:?}: needs a finite invertible to_world, a finite \
                         intensity >= 0 and 0 <= beam_width <= cutoff_angle <= 180 (got {b}, {g})",
                        s.to_world.translation
                    )));
                }
                let m = to_local.expect("checked above");
                Ok((
                    LightKind::Spot {
                        position: f3(DVec3::from(s.to_world.translation)),
                        to_local: m.map(|r| f3(DVec3::from(r))),
                        cone: luch_kernels::emitters::spot_cone_params(g, b),
                    },
                    s.intensity,
                ))
            }
            DeltaLight::Directional(d) => {
                let v = DVec3::from(d.direction);
                if !v.is_finite()
                    || (v.length() - 1.0).abs() > 1e-6
                    || d.irradiance.iter().any(|c| !(c.is_finite() && *c >= 0.0))
                {
                    return Err(Error::new(format!(
                        "{src}: directional light: needs a finite unit direction and a finite \
                         irradiance >= 0 (got {:?}, {:?})",
                        d.direction, d.irradiance
                    )));
                }
                // Its shadow rays end beyond the scene's bounds, which a plane does not have.
                if self
                    .analytic
                    .iter()
                    .any(|a| matches!(a.geometry, Geometry::Plane))
                {
                    return Err(Error::new(format!(
                        "{src}: a directional light needs a bounded scene (this one has an \
                         infinite plane)"
                    )));
                }
                Ok((LightKind::Directional { direction: f3(v) }, d.irradiance))
            }
        }
    }

    fn find_features(&self) -> Features {
        let mut f = Features {
            triangles: !self.triangles.is_empty(),
            analytic: !self.analytic.is_empty(),
            planes: self
                .analytic
                .iter()
                .any(|a| matches!(a.geometry, Geometry::Plane)),
            smooth_normals: self.tri_smooth.iter().any(|&s| s),
            thin_lens: self.camera.lens_radius > 0.0,
            background: match self.background {
                Background::Constant(c) => c.iter().any(|&x| x != 0.0),
                Background::Gradient { .. } => true,
                Background::Map(_) => self.env.as_ref().is_some_and(|e| e.total > 0.0),
            },
            ..Features::default()
        };
        // Only materials some primitive uses count.
        let mut used = vec![false; self.materials.len()];
        for &m in &self.tri_material {
            used[m as usize] = true;
        }
        for a in &self.analytic {
            used[a.material as usize] = true;
            // An SDF's parts may shade with their own materials.
            if let Geometry::Sdf(sdf) = &a.geometry {
                for &m in &sdf.part_materials {
                    used[m as usize] = true;
                }
            }
        }
        // A blend's components are used where it is (blends may nest; each pass marks one
        // more level, and a level can only add materials).
        loop {
            let mut more = false;
            for (k, m) in self.materials.iter().enumerate() {
                if let (true, MaterialKind::Blend { first, second, .. }) = (used[k], m.kind) {
                    for c in [first, second] {
                        more |= !std::mem::replace(&mut used[c as usize], true);
                    }
                }
            }
            if !more {
                break;
            }
        }
        for (m, _) in self.materials.iter().zip(&used).filter(|x| *x.1) {
            match m.kind {
                MaterialKind::Diffuse { .. } => f.diffuse = true,
                MaterialKind::Phong { .. } => f.phong = true,
                MaterialKind::Mirror { .. } => f.mirror = true,
                MaterialKind::Dielectric { .. } => f.dielectric = true,
                MaterialKind::Glossy { .. } => f.glossy = true,
                MaterialKind::Emissive => {}
                MaterialKind::Conductor { .. } => f.conductor = true,
                MaterialKind::RoughConductor {
                    alpha_u, alpha_v, ..
                } => {
                    f.rough_conductor = true;
                    f.anisotropic |= alpha_u != alpha_v;
                }
                MaterialKind::Plastic { .. } => f.plastic = true,
                MaterialKind::RoughPlastic { .. } => f.rough_plastic = true,
                MaterialKind::RoughDielectric {
                    alpha_u, alpha_v, ..
                } => {
                    f.rough_dielectric = true;
                    f.anisotropic |= alpha_u != alpha_v;
                }
                MaterialKind::ThinDielectric { .. } => f.thin_dielectric = true,
                MaterialKind::Blend { .. } => f.blend = true,
            }
            f.emission |= m.is_emissive();
            f.textured |= !m.textures.is_empty() || m.perturb.is_some();
            f.perturbed |= m.perturb.is_some();
        }
        for l in &self.lights {
            match l.kind {
                LightKind::Point { .. } => f.point_lights = true,
                LightKind::Spot { .. } => f.spot_lights = true,
                LightKind::Directional { .. } => f.directional_lights = true,
                LightKind::Sphere { .. } => {
                    f.area_lights = true;
                    f.sphere_lights = true
                }
                LightKind::Disk { .. } => {
                    f.area_lights = true;
                    f.disk_lights = true
                }
                LightKind::Triangle { .. } => f.area_lights = true,
                LightKind::Env => f.env_map = true,
            }
        }
        f
    }

    /// Emitted radiance of triangle `prim`'s material.
    pub fn emission(&self, prim: u32) -> [f32; 3] {
        self.materials[self.tri_material[prim as usize] as usize].emission
    }

    /// Diffuse reflectance of triangle `prim`'s material (zero for non-diffuse kinds).
    pub fn reflectance(&self, prim: u32) -> [f32; 3] {
        match self.materials[self.tri_material[prim as usize] as usize].kind {
            MaterialKind::Diffuse { reflectance } => reflectance,
            _ => [0.0; 3],
        }
    }

    /// Primitive count: triangles, then analytic shapes.
    pub fn prims(&self) -> usize {
        self.triangles.len() + self.analytic.len()
    }
}

/// r when `t`'s linear part is r × a rotation (columns orthogonal with equal lengths, to 1e-9
/// relative), else None.
pub fn uniform_scale(t: &Affine) -> Option<f64> {
    let col = |j: usize| DVec3::new(t.linear[0][j], t.linear[1][j], t.linear[2][j]);
    let (a, b, c) = (col(0), col(1), col(2));
    let r2 = a.dot(a);
    let tol = 1e-9 * r2;
    let ok = (b.dot(b) - r2).abs() <= tol
        && (c.dot(c) - r2).abs() <= tol
        && a.dot(b).abs() <= tol
        && a.dot(c).abs() <= tol
        && b.dot(c).abs() <= tol;
    ok.then(|| r2.sqrt())
}

/// f32 → f64 (exact).
fn d3(a: [f32; 3]) -> DVec3 {
    DVec3::new(a[0].into(), a[1].into(), a[2].into())
}

/// f64 → f32, each component rounded to nearest.
fn f3(a: DVec3) -> [f32; 3] {
    [a.x as f32, a.y as f32, a.z as f32]
}
