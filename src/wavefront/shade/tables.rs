//! The read-only tables shading gathers from, built once per render from the world: one record
//! per primitive (geometric normal, material, light), one per material, one per light. Records
//! are small and flat so a lane's lookup touches one cache line.

use crate::accel::analytic::AnalyticSet;
use crate::scene::compiled::{uniform_scale, CompiledScene, Features, LightKind, NO_LIGHT};
use crate::scene::desc::Geometry;
use std::sync::Arc;

use crate::scene::desc::{
    Background, MaterialKind, Perturb, TexFilter, TexSlot, TexWrap, TextureDesc,
};
use crate::scene::image::Image;
use luch_kernels::plastic::{plastic_setup, roughplastic_tables, ROUGH_T_RES};
use luch_kernels::simd::Row16;
use luch_kernels::texture::{WRAP_CLAMP, WRAP_MIRROR, WRAP_REPEAT};

/// Material kinds as the lanes carry them.
pub const MAT_DIFFUSE: u32 = 0;
pub const MAT_PHONG: u32 = 1;
pub const MAT_MIRROR: u32 = 2;
pub const MAT_DIELECTRIC: u32 = 3;
pub const MAT_GLOSSY: u32 = 4;
/// Black: emits (if it does) and ends the path.
pub const MAT_BLACK: u32 = 5;
/// Mitsuba's BSDFs (issue 13).
pub const MAT_CONDUCTOR: u32 = 6;
pub const MAT_ROUGH_CONDUCTOR: u32 = 7;
pub const MAT_PLASTIC: u32 = 8;
pub const MAT_ROUGH_PLASTIC: u32 = 9;
pub const MAT_ROUGH_DIELECTRIC: u32 = 10;
pub const MAT_THIN_DIELECTRIC: u32 = 11;
/// A blend of two materials (`table` = first, `flags` = second, `s` = the second's weight).
pub const MAT_BLEND: u32 = 12;
/// How many kinds there are (`ShadeCounts::by_material` has one count per kind).
pub const MATERIAL_KINDS: usize = 13;
/// The kinds' names, in MAT_* order, for statistics.
pub const MATERIAL_NAMES: [&str; MATERIAL_KINDS] = [
    "diffuse",
    "phong",
    "mirror",
    "dielectric",
    "glossy",
    "black",
    "conductor",
    "roughconductor",
    "plastic",
    "roughplastic",
    "roughdielectric",
    "thindielectric",
    "blendbsdf",
];

/// `MaterialRow::flags`: Beckmann microfacets (else GGX).
pub const MATF_BECKMANN: u32 = 1;
/// `MaterialRow::flags`: Mitsuba's `nonlinear` plastic.
pub const MATF_NONLINEAR: u32 = 2;

/// Light kinds as the lanes carry them.
pub const LIGHT_TRIANGLE: u32 = 0;
pub const LIGHT_SPHERE: u32 = 1;
pub const LIGHT_DISK: u32 = 2;
pub const LIGHT_POINT: u32 = 3;
pub const LIGHT_SPOT: u32 = 4;
pub const LIGHT_DIRECTIONAL: u32 = 5;
/// The environment map (`ShadeTables::env`; `le` holds its scale).
pub const LIGHT_ENV: u32 = 6;

/// Set in `PrimRow::flags` for analytic shapes.
pub const PRIM_ANALYTIC: u32 = 1;
/// Set for triangles with vertex normals.
pub const PRIM_SMOOTH: u32 = 2;
/// Set for analytic shapes whose front side is the other one (Mitsuba's `flip_normals`):
/// the normal is negated.
pub const PRIM_FLIP: u32 = 8;
/// Set for analytic spheres of uniform scale (`PrimRow::v` holds centre and radius): their hit
/// points can be reprojected with an error bound (`luch_kernels::offset`).
pub const PRIM_SPHERE: u32 = 4;

/// What shading needs of one primitive.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PrimRow {
    /// Unit geometric normal (front side) of a triangle; unused for analytic shapes (their
    /// normal depends on the hit point).
    pub normal: [f32; 3],
    /// A triangle's vertices in the order the hit's barycentrics (u, v) refer to (for the
    /// hit point from barycentrics); an analytic sphere's centre in `v[0]`, radius in
    /// `v[1][0]` and unit polar axis (local z) in `v[2]`; zero otherwise.
    pub v: [[f32; 3]; 3],
    pub material: u32,
    /// Index into the light table, or NO_LIGHT.
    pub light: u32,
    pub flags: u32,
}

/// Word offsets of the fields in a packed `PrimRow` (`luch_kernels::simd::Row16`: one cache
/// line, so the lanes gather it with whole-vector loads and a transpose).
pub const W_NORMAL: usize = 0;
pub const W_V0: usize = 3;
pub const W_V1: usize = 6;
pub const W_V2: usize = 9;
pub const W_MATERIAL: usize = 12;
pub const W_LIGHT: usize = 13;
pub const W_FLAGS: usize = 14;

impl PrimRow {
    pub fn pack(&self) -> Row16 {
        let mut w = [0u32; 16];
        let f = [self.normal, self.v[0], self.v[1], self.v[2]];
        for (k, x) in f.iter().flatten().enumerate() {
            w[k] = x.to_bits();
        }
        w[W_MATERIAL] = self.material;
        w[W_LIGHT] = self.light;
        w[W_FLAGS] = self.flags;
        Row16(w)
    }

    pub fn unpack(r: &Row16) -> Self {
        let v3 = |at: usize| [0, 1, 2].map(|c| f32::from_bits(r.0[at + c]));
        Self {
            normal: v3(W_NORMAL),
            v: [v3(W_V0), v3(W_V1), v3(W_V2)],
            material: r.0[W_MATERIAL],
            light: r.0[W_LIGHT],
            flags: r.0[W_FLAGS],
        }
    }
}

/// One material, flattened (`two_sided`: 1 when the material reflects from both sides,
/// `emits_back` when it emits from both). The colours and scalars per kind:
///
/// | kind | a | b | c | s | t | u | w | x |
/// | --- | --- | --- | --- | --- | --- | --- | --- | --- |
/// | diffuse | ρ | | | | | | | |
/// | phong | k_d | k_s | | exponent | | | | |
/// | mirror | reflectance | | | | | | | |
/// | dielectric | | | | η | | | | |
/// | glossy | F0 | | | α | | | | |
/// | conductor | η | k | specular | | | | | |
/// | rough conductor | η | k | specular | α_u | α_v | | | |
/// | plastic | diffuse | specular | | η | | | fdr_int | spec. weight |
/// | rough plastic | diffuse | specular | | η | α | | internal refl. | spec. weight |
/// | rough dielectric | | specular_r | specular_t | η | α_u | α_v | | |
/// | thin dielectric | | specular_r | specular_t | η | | | | |
/// | blend | | | | weight of the second | | | | |
///
/// η is inside over outside; `flags` holds MATF_*; `table` indexes
/// `ShadeTables::rough_transmittance` (rough plastic); `tex[i]` indexes
/// `ShadeTables::textures` for the colour a, b or c (i = 0, 1, 2) or the scalar s, t or u
/// (i = 3, 4, 5: a roughness, or a blend's weight) or the emission (i = 6) when a texture
/// gives it at each hit (NO_TEXTURE otherwise; the row's constant is then the texture's mean).
#[derive(Clone, Copy, Debug, Default)]
pub struct MaterialRow {
    pub kind: u32,
    pub two_sided: u32,
    pub emits_back: u32,
    pub flags: u32,
    pub table: u32,
    pub tex: [u32; TEX_FIELDS],
    pub a: [f32; 3],
    pub b: [f32; 3],
    pub c: [f32; 3],
    pub s: f32,
    pub t: f32,
    pub u: f32,
    pub w: f32,
    pub x: f32,
    pub emission: [f32; 3],
}

/// One light: `p` is the triangle's corner, the sphere's or disk's centre, or the point or
/// spot light's position; `u`, `v` the triangle's edges or the disk's axes; `n` the unit normal
/// (triangle, disk) or the direction a directional light's light travels; for a spot light
/// `u`, `v`, `n` are the rows of its world → local map and `cone` its
/// `luch_kernels::emitters::spot_cone_params`; `le` radiance (intensity for point and spot
/// lights, irradiance for directional ones).
#[derive(Clone, Copy, Debug, Default)]
pub struct LightRow {
    pub kind: u32,
    pub p: [f32; 3],
    pub u: [f32; 3],
    pub v: [f32; 3],
    pub n: [f32; 3],
    pub le: [f32; 3],
    pub radius: f32,
    /// Emits from both sides (all bits set) or the front only (0).
    pub two_sided: u32,
    /// A sphere whose front (emitting) side is the inside (all bits set) or not (0).
    pub inward: u32,
    pub inv_area: f32,
    /// Probability that light sampling picks this light.
    pub pick: f32,
    /// Spot lights: (cos γ, cos β, γ, 1/(γ − β)).
    pub cone: [f32; 4],
    /// Triangle lights whose material's emission is a texture: that texture
    /// (`ShadeTables::textures`; NO_TEXTURE otherwise: `le` is the radiance) and the
    /// triangle (its corners' (u, v) in `ShadeTables::tri_uv`).
    pub tex: u32,
    pub prim: u32,
}

/// `MaterialRow::tex` of a colour no texture gives.
pub const NO_TEXTURE: u32 = u32::MAX;

/// The fields a texture may give: colours a, b, c, then scalars s, t, u, then the emission.
pub const TEX_FIELDS: usize = 7;

/// `MaterialRow::tex`'s field of the emitted radiance.
pub const EMISSION_FIELD: usize = 6;

/// `TextureRow::kind`.
pub const TEX_CHECKER: u32 = 0;
pub const TEX_BITMAP: u32 = 1;

/// A texture as the lanes read it: its kind (TEX_*), its (u, v) map (rows of a 2×3 affine
/// map), a checkerboard's two colours, a bitmap's image (`ShadeTables::images`), wrap mode
/// (`luch_kernels::texture::WRAP_*`) and filter (`nearest` all bits set, or 0).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TextureRow {
    pub kind: u32,
    pub to_uv: [[f32; 3]; 2],
    pub color0: [f32; 3],
    pub color1: [f32; 3],
    pub image: u32,
    /// Wrap modes of columns (u) and rows (v).
    pub wrap: [u32; 2],
    pub nearest: u32,
}

/// `PerturbRow::kind`.
pub const PERTURB_NONE: u32 = 0;
pub const PERTURB_BUMP: u32 = 1;
pub const PERTURB_NORMAL: u32 = 2;

/// A material's perturbation of the shading normal: its kind (PERTURB_*), the texture
/// (`ShadeTables::textures`) and a bump map's scale.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PerturbRow {
    pub kind: u32,
    pub texture: u32,
    pub scale: f32,
}

/// Which of a row's fields `slot` is for material kind `kind` (colours a, b, c = 0, 1, 2;
/// scalars s, t, u = 3, 4, 5: see the table at `MaterialRow`); None where the kind has no
/// such parameter.
pub fn texture_field(kind: u32, slot: TexSlot) -> Option<usize> {
    match (slot, kind) {
        (TexSlot::Reflectance, MAT_DIFFUSE | MAT_PLASTIC | MAT_ROUGH_PLASTIC) => Some(0),
        (TexSlot::Specular, MAT_CONDUCTOR | MAT_ROUGH_CONDUCTOR) => Some(2),
        (
            TexSlot::Specular,
            MAT_PLASTIC | MAT_ROUGH_PLASTIC | MAT_ROUGH_DIELECTRIC | MAT_THIN_DIELECTRIC,
        ) => Some(1),
        (TexSlot::Transmittance, MAT_ROUGH_DIELECTRIC | MAT_THIN_DIELECTRIC) => Some(2),
        (TexSlot::AlphaU, MAT_ROUGH_CONDUCTOR) => Some(3),
        (TexSlot::AlphaV, MAT_ROUGH_CONDUCTOR) => Some(4),
        (TexSlot::AlphaU, MAT_ROUGH_DIELECTRIC) => Some(4),
        (TexSlot::AlphaV, MAT_ROUGH_DIELECTRIC) => Some(5),
        (TexSlot::Weight, MAT_BLEND) => Some(3),
        (TexSlot::Emission, _) => Some(EMISSION_FIELD),
        _ => None,
    }
}

pub struct ShadeTables {
    /// Per primitive (triangles, then analytic shapes): its `PrimRow`, packed.
    pub prims: Vec<Row16>,
    pub materials: Vec<MaterialRow>,
    /// Rough plastics' external transmittance tables (`MaterialRow::table` indexes them).
    pub rough_transmittance: Vec<[f32; ROUGH_T_RES]>,
    /// Per triangle: its three unit vertex normals (only when some triangle is smooth).
    pub vertex_normals: Vec<[[f32; 3]; 3]>,
    /// Textures the materials' `tex` fields index (empty without textures).
    pub textures: Vec<TextureRow>,
    /// The bitmaps' images (`TextureRow::image`), each once.
    pub images: Vec<Arc<Image>>,
    /// Per triangle: its corners' (u, v) (only when some material has a texture).
    pub tri_uv: Vec<[[f32; 2]; 3]>,
    /// Per triangle: its corners' normal-map tangent frames (only when some material has a
    /// bump or normal map and some mesh has tangents: glTF's).
    pub tri_tangent: Vec<[[f32; 4]; 3]>,
    /// Per material: its bump or normal map (only when some material has one).
    pub perturb: Vec<PerturbRow>,
    /// The analytic shapes (for their normals), primitive id = `analytic_base + k`.
    pub analytic: Option<AnalyticSet>,
    pub analytic_base: u32,
    pub lights: Vec<LightRow>,
    pub light_cdf: Vec<f32>,
    /// A sphere (centre, radius) holding every bounded primitive: a directional light's shadow
    /// ray ends beyond it (Mitsuba's `directional` uses the scene's bounding sphere the same
    /// way).
    pub bound_center: [f32; 3],
    pub bound_radius: f32,
    pub background: Background,
    /// The environment map's image and sampling tables (with `Background::Map`).
    pub env: Option<std::sync::Arc<crate::scene::envmap::EnvTables>>,
    /// The probability that light sampling picks the environment map (0 if it is not a
    /// light).
    pub env_pick: f32,
    /// Spatially-aware light selection (`light_tree`), when the render asks for it and the
    /// scene has several bounded lights; `None`: the fixed pick of `light_cdf`. Only the path
    /// tracer sets it (both its light sampling and its MIS weights at emitter hits read it).
    pub light_tree: Option<super::light_tree::LightTree>,
    /// Texture filtering by ray cones (`cones`), when the render asks for it and the scene
    /// has textures; `None`: bilinear base-level lookups. Only the path tracer sets it.
    pub cones: Option<super::cones::ConeTables>,
    pub features: Features,
}

impl ShadeTables {
    /// Primitive `k`'s record, unpacked (for scalar users such as the Whitted integrator).
    pub fn prim(&self, k: u32) -> PrimRow {
        PrimRow::unpack(&self.prims[k as usize])
    }

    /// The surface at a closest hit, for scalar shading (the Whitted integrator): the unit
    /// geometric normal (front side; NaN where an analytic normal is undefined), the hit point
    /// and the material of primitive `prim`, hit at distance `t` along the ray (o, d) with the
    /// `HitQueue` u (an analytic shape's part). A triangle's point is o + t·d.
    pub fn surface_at(
        &self,
        prim: u32,
        o: [f32; 3],
        d: [f32; 3],
        t: f32,
        u: f32,
    ) -> ([f32; 3], [f32; 3], u32) {
        let row = self.prim(prim);
        let (n, p) = if row.flags & PRIM_ANALYTIC != 0 {
            let set = self.analytic.as_ref().expect("analytic prims imply a set");
            let (n, p) = set.surface1(prim - self.analytic_base, o, d, t, u as u32);
            let flip = row.flags & PRIM_FLIP != 0;
            (if flip { n.map(|x| -x) } else { n }, p)
        } else {
            (row.normal, [0, 1, 2].map(|c| o[c] + t * d[c]))
        };
        (n, p, row.material)
    }

    pub fn new(w: &CompiledScene) -> Self {
        let nt = w.triangles.len();
        let mut prims: Vec<Row16> = (0..nt)
            .map(|p| {
                PrimRow {
                    normal: w.normal[p],
                    v: w.triangles[p].map(|i| w.positions[i as usize]),
                    material: w.tri_material[p],
                    light: w.prim_light[p],
                    flags: if w.tri_smooth[p] { PRIM_SMOOTH } else { 0 },
                }
                .pack()
            })
            .collect();
        prims.extend(w.analytic.iter().enumerate().map(|(k, a)| {
            let sphere = match a.geometry {
                Geometry::Sphere => uniform_scale(&a.to_world),
                _ => None,
            };
            let mut v = [[0.0; 3]; 3];
            if let Some(r) = sphere {
                v[0] = a.to_world.translation.map(|x| x as f32);
                v[1][0] = r as f32;
                // The local z axis (the poles), for the tangent along the parallels.
                let l = &a.to_world.linear;
                v[2] = [0, 1, 2].map(|i| (l[i][2] / r) as f32);
            }
            PrimRow {
                normal: [0.0; 3],
                v,
                material: a.material,
                light: w.prim_light[nt + k],
                flags: PRIM_ANALYTIC
                    | if sphere.is_some() { PRIM_SPHERE } else { 0 }
                    | if a.flip_normals { PRIM_FLIP } else { 0 },
            }
            .pack()
        }));
        let mut rough_transmittance: Vec<[f32; ROUGH_T_RES]> = Vec::new();
        let mut textures: Vec<TextureRow> = Vec::new();
        let mut images: Vec<Arc<Image>> = Vec::new();
        let materials: Vec<MaterialRow> = w
            .materials
            .iter()
            .map(|m| {
                let mut r = MaterialRow {
                    emission: m.emission,
                    two_sided: m.two_sided as u32,
                    emits_back: m.emits_both_sides as u32,
                    tex: [NO_TEXTURE; TEX_FIELDS],
                    ..Default::default()
                };
                let beckmann = |b: bool| if b { MATF_BECKMANN } else { 0 };
                let nonlinear = |b: bool| if b { MATF_NONLINEAR } else { 0 };
                match m.kind {
                    MaterialKind::Diffuse { reflectance } => {
                        r.kind = MAT_DIFFUSE;
                        r.a = reflectance;
                    }
                    MaterialKind::Phong {
                        diffuse,
                        specular,
                        exponent,
                        ..
                    } => {
                        r.kind = MAT_PHONG;
                        r.a = diffuse;
                        r.b = specular;
                        r.s = exponent;
                    }
                    MaterialKind::Mirror { reflectance } => {
                        r.kind = MAT_MIRROR;
                        r.a = reflectance;
                    }
                    MaterialKind::Dielectric { ior, ext_ior } => {
                        r.kind = MAT_DIELECTRIC;
                        r.s = ior / ext_ior;
                    }
                    MaterialKind::Glossy {
                        reflectance,
                        roughness,
                    } => {
                        r.kind = MAT_GLOSSY;
                        r.a = reflectance;
                        r.s = roughness;
                    }
                    MaterialKind::Emissive => r.kind = MAT_BLACK,
                    MaterialKind::Conductor { eta, k, specular } => {
                        r.kind = MAT_CONDUCTOR;
                        (r.a, r.b, r.c) = (eta, k, specular);
                    }
                    MaterialKind::RoughConductor {
                        eta,
                        k,
                        specular,
                        alpha_u,
                        alpha_v,
                        beckmann: bk,
                    } => {
                        r.kind = MAT_ROUGH_CONDUCTOR;
                        (r.a, r.b, r.c) = (eta, k, specular);
                        (r.s, r.t) = (alpha_u, alpha_v);
                        r.flags = beckmann(bk);
                    }
                    MaterialKind::Plastic {
                        diffuse,
                        specular,
                        eta,
                        nonlinear: nl,
                    } => {
                        r.kind = MAT_PLASTIC;
                        (r.a, r.b, r.s) = (diffuse, specular, eta);
                        (r.w, r.x) = plastic_setup(diffuse, specular, eta);
                        r.flags = nonlinear(nl);
                    }
                    MaterialKind::RoughPlastic {
                        diffuse,
                        specular,
                        eta,
                        nonlinear: nl,
                        alpha,
                        beckmann: bk,
                    } => {
                        r.kind = MAT_ROUGH_PLASTIC;
                        (r.a, r.b, r.s, r.t) = (diffuse, specular, eta, alpha);
                        let mut table = [0.0; ROUGH_T_RES];
                        r.w = roughplastic_tables(alpha, bk, eta, &mut table);
                        r.x = plastic_setup(diffuse, specular, eta).1;
                        r.table = rough_transmittance.len() as u32;
                        rough_transmittance.push(table);
                        r.flags = nonlinear(nl) | beckmann(bk);
                    }
                    MaterialKind::RoughDielectric {
                        eta,
                        alpha_u,
                        alpha_v,
                        beckmann: bk,
                        specular_r,
                        specular_t,
                    } => {
                        r.kind = MAT_ROUGH_DIELECTRIC;
                        (r.b, r.c, r.s, r.t, r.u) = (specular_r, specular_t, eta, alpha_u, alpha_v);
                        r.flags = beckmann(bk);
                    }
                    MaterialKind::ThinDielectric {
                        eta,
                        specular_r,
                        specular_t,
                    } => {
                        r.kind = MAT_THIN_DIELECTRIC;
                        (r.b, r.c, r.s) = (specular_r, specular_t, eta);
                    }
                    MaterialKind::Blend {
                        weight,
                        first,
                        second,
                    } => {
                        r.kind = MAT_BLEND;
                        (r.table, r.flags, r.s) = (first, second, weight);
                    }
                }
                for t in &m.textures {
                    // The front ends bind only colours the kind has.
                    let field = texture_field(r.kind, t.slot)
                        .expect("a texture bound to a colour its material kind has");
                    let row = texture_row(&t.texture, &mut images);
                    r.tex[field] = intern(row, &mut textures);
                }
                r
            })
            .collect();
        let perturb = if w.features.perturbed {
            w.materials
                .iter()
                .map(|m| match &m.perturb {
                    None => PerturbRow::default(),
                    Some(p) => PerturbRow {
                        kind: match p {
                            Perturb::Bump { .. } => PERTURB_BUMP,
                            Perturb::Normal { .. } => PERTURB_NORMAL,
                        },
                        texture: intern(texture_row(p.texture(), &mut images), &mut textures),
                        scale: match p {
                            Perturb::Bump { scale, .. } => *scale,
                            Perturb::Normal { .. } => 1.0,
                        },
                    },
                })
                .collect()
        } else {
            Vec::new()
        };
        let vertex_normals = if w.features.smooth_normals {
            w.triangles
                .iter()
                .map(|t| t.map(|i| w.vertex_normals[i as usize]))
                .collect()
        } else {
            Vec::new()
        };
        let analytic = (!w.analytic.is_empty()).then(|| {
            crate::accel::tracer::analytic_set(w).expect("the world validated its analytic shapes")
        });
        let lights = w
            .lights
            .iter()
            .map(|l| {
                let mut r = LightRow {
                    le: l.radiance,
                    two_sided: (l.two_sided as u32).wrapping_neg(),
                    inward: (l.inward as u32).wrapping_neg(),
                    pick: l.pick as f32,
                    inv_area: if l.area > 0.0 {
                        (1.0 / l.area) as f32
                    } else {
                        0.0
                    },
                    tex: NO_TEXTURE,
                    ..Default::default()
                };
                match l.kind {
                    LightKind::Triangle { prim } => {
                        let p = prim as usize;
                        r.kind = LIGHT_TRIANGLE;
                        r.tex = materials[w.tri_material[p] as usize].tex[EMISSION_FIELD];
                        r.prim = prim;
                        r.p = w.p0[p];
                        r.u = w.e1[p];
                        r.v = w.e2[p];
                        r.n = w.normal[p];
                    }
                    LightKind::Sphere { center, radius, .. } => {
                        r.kind = LIGHT_SPHERE;
                        r.p = center;
                        r.radius = radius;
                    }
                    LightKind::Disk {
                        center,
                        axis_u,
                        axis_v,
                        normal,
                        ..
                    } => {
                        r.kind = LIGHT_DISK;
                        r.p = center;
                        r.u = axis_u;
                        r.v = axis_v;
                        r.n = normal;
                    }
                    LightKind::Point { position } => {
                        r.kind = LIGHT_POINT;
                        r.p = position;
                    }
                    LightKind::Spot {
                        position,
                        to_local,
                        cone,
                    } => {
                        r.kind = LIGHT_SPOT;
                        r.p = position;
                        [r.u, r.v, r.n] = to_local;
                        r.cone = cone;
                    }
                    LightKind::Directional { direction } => {
                        r.kind = LIGHT_DIRECTIONAL;
                        r.n = direction;
                    }
                    LightKind::Env => r.kind = LIGHT_ENV,
                }
                r
            })
            .collect();
        debug_assert!(w
            .prim_light
            .iter()
            .all(|&l| l == NO_LIGHT || (l as usize) < w.lights.len()));
        let (bound_center, bound_radius) = bounding_sphere(w, analytic.as_ref());
        Self {
            prims,
            materials,
            rough_transmittance,
            vertex_normals,
            textures,
            images,
            perturb,
            tri_uv: if w.features.textured {
                w.tri_uv.clone()
            } else {
                Vec::new()
            },
            tri_tangent: if w.features.perturbed {
                w.tri_tangent.clone()
            } else {
                Vec::new()
            },
            analytic,
            analytic_base: nt as u32,
            lights,
            light_cdf: w.light_cdf.clone(),
            bound_center,
            bound_radius,
            background: w.background.clone(),
            env: w.env.clone(),
            env_pick: w
                .lights
                .iter()
                .find(|l| matches!(l.kind, LightKind::Env))
                .map_or(0.0, |l| l.pick as f32),
            light_tree: None,
            cones: None,
            features: w.features,
        }
    }
}

/// The row of texture `t`, its image added to `images` if it is not there yet.
fn texture_row(t: &TextureDesc, images: &mut Vec<Arc<Image>>) -> TextureRow {
    match t {
        &TextureDesc::Checkerboard {
            color0,
            color1,
            to_uv,
        } => TextureRow {
            kind: TEX_CHECKER,
            color0,
            color1,
            to_uv,
            ..TextureRow::default()
        },
        TextureDesc::Bitmap {
            image,
            filter,
            wrap,
            to_uv,
        } => {
            // Each image once, however many textures show it.
            let k = match images.iter().position(|x| Arc::ptr_eq(x, &image.0)) {
                Some(k) => k,
                None => {
                    images.push(image.0.clone());
                    images.len() - 1
                }
            };
            TextureRow {
                kind: TEX_BITMAP,
                to_uv: *to_uv,
                image: k as u32,
                wrap: wrap.map(|w| match w {
                    TexWrap::Repeat => WRAP_REPEAT,
                    TexWrap::Mirror => WRAP_MIRROR,
                    TexWrap::Clamp => WRAP_CLAMP,
                }),
                nearest: match filter {
                    TexFilter::Nearest => u32::MAX,
                    TexFilter::Bilinear => 0,
                },
                ..TextureRow::default()
            }
        }
    }
}

/// The index of `row` in `textures`, added if it is not there yet.
fn intern(row: TextureRow, textures: &mut Vec<TextureRow>) -> u32 {
    match textures.iter().position(|x| *x == row) {
        Some(k) => k as u32,
        None => {
            textures.push(row);
            (textures.len() - 1) as u32
        }
    }
}

/// A sphere around the world's bounded primitives (triangle vertices, analytic shapes' world
/// bounds; planes are unbounded and left out: `CompiledScene` refuses directional lights with
/// them): the box's centre and half-diagonal, padded by 1e-3 relative (and 1e-6 absolute) so
/// that f32 rounding of points on the box stays inside. An empty world gives the unit sphere.
fn bounding_sphere(w: &CompiledScene, analytic: Option<&AnalyticSet>) -> ([f32; 3], f32) {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut add = |p: [f32; 3]| {
        for c in 0..3 {
            lo[c] = lo[c].min(p[c] as f64);
            hi[c] = hi[c].max(p[c] as f64);
        }
    };
    for t in &w.triangles {
        for &i in t {
            add(w.positions[i as usize]);
        }
    }
    if let Some(a) = analytic {
        for k in 0..a.len() as u32 {
            if let Some((l, h)) = a.bounds(k) {
                add(l);
                add(h);
            }
        }
    }
    if lo[0] > hi[0] {
        return ([0.0; 3], 1.0);
    }
    let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let r = (0..3).map(|k| (hi[k] - c[k]).powi(2)).sum::<f64>().sqrt();
    (c.map(|x| x as f32), (r * 1.001 + 1e-6) as f32)
}
