//! Stage `shade_hits`: for every (ray, hit) row, evaluate the surface hit: emission seen by
//! this ray (MIS-weighted), a next-event light sample (a shadow-ray candidate carrying its
//! unoccluded contribution) for non-delta BSDFs, and a BSDF sample (the next ray, after Russian
//! roulette). Outputs are written row for row (row i of `next` and `shadow` belongs to ray i);
//! routing them into dense queues is `extend`'s job, not this stage's.
//!
//! Estimator (Veach, "Robust Monte Carlo Methods for Light Transport Simulation", 1997, ch. 9,
//! power heuristic β = 2; as Mitsuba 3's `path` integrator):
//! - emitter hit after a BSDF sample with solid-angle pdf p_b: weight p_b² / (p_b² + p_l²) with
//!   p_l the light-sampling pdf of that point (`lights::emitter_pdf`); camera rays, delta
//!   BSDF samples and emitters that are not light-sampled: weight 1;
//! - light sample: f·L_i·cos θ_s / p_l · p_l² / (p_l² + p_b²); point lights (a delta): weight 1;
//! - BSDF sample: throughput ·= f cos / p_b (the kernel's `weight`);
//! - Russian roulette once `rr_depth` bounces are done: survive with
//!   q = min(max(throughput)·η², 0.95), throughput /= q (η² = 1 without refractions).
//!
//! Sidedness as in Mitsuba: a ray reaching a one-sided surface from its back sees black (no
//! emission, no reflection), so the path ends there. Two-sided materials flip the normal to
//! the ray's side; dielectrics see both sides (the kernel is told which by the sign of wo·n).
//! Emission is always one-sided (front only).
//!
//! Only what the scene has runs: each material kind's kernel runs only if the scene has it
//! (`Features`) and some lane of the group uses it; light sampling only with lights and
//! non-delta materials; analytic normals and smooth-normal interpolation only with such
//! primitives. `ShadeCounts` records what ran.

use super::paths::{PathRows, PathState, ShadowQueue};
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::offset::{
    offset_origin, offset_ray_origin, sphere_point_with_error, triangle_point_with_error,
};
use luch_kernels::sampling::{local_to_world, onb};
use luch_kernels::simd::{
    f_from_bits, gather_rows16, lane_index, load, load_u, mask_f, mask_from_bools, mask_none,
    mask_u, store, store_u, Vb, Vf, Vu, LANES,
};
use luch_kernels::sobol::VertexDims;
use luch_kernels::texture::cone_lambda;

pub mod bdpt;
pub mod cones;
pub mod light_tree;
pub mod lights;
pub mod materials;
pub mod perturb;
pub mod sppm;
pub mod tables;

use crate::scene::desc::{Background, SampleSequence};
use lights::{emitter_pdf, gather_lights, light_point_with_error, pick_lights, sample_lights};
use materials::{gather_materials, Mats};
pub use tables::ShadeTables;
use tables::{
    MATERIAL_KINDS, MAT_BLACK, MAT_BLEND, MAT_ROUGH_DIELECTRIC, PRIM_ANALYTIC, PRIM_FLIP,
    PRIM_SMOOTH, PRIM_SPHERE, W_FLAGS, W_LIGHT, W_MATERIAL, W_NORMAL, W_V0, W_V1, W_V2,
};

/// Marks a row with nothing in it (dead path, or no shadow ray).
pub const NO_PATH: u32 = u32::MAX;

/// Blends nested deeper than this are not resolved (the front end refuses them).
pub const MAX_BLEND_DEPTH: usize = 8;

/// Random dimensions per vertex (bounce key = vertex number, 1-based). With the Sobol
/// sequence, (light u, light v) and (BSDF u, BSDF v) are 2-D pairs keyed by their first
/// dimension; the others are 1-D.
pub const DIM_LIGHT_PICK: u32 = 0;
pub const DIM_LIGHT_U: u32 = 1;
pub const DIM_LIGHT_V: u32 = 2;
pub const DIM_BSDF_U: u32 = 3;
pub const DIM_BSDF_V: u32 = 4;
pub const DIM_RR: u32 = 5;
/// Lobe choice (Phong diffuse/specular, dielectric reflect/refract).
pub const DIM_BSDF_LOBE: u32 = 6;
/// Component choice of a blended material (nested blends reuse it, rescaled).
pub const DIM_BLEND: u32 = 7;

/// Settings the shading stage needs.
#[derive(Clone, Copy, Debug)]
pub struct ShadeParams {
    /// The RNG seed word (`generate::seed_word` of the CLI seed).
    pub seed: u32,
    /// Mitsuba's max_depth (u32::MAX = unlimited): a vertex k (0-based) continues the path
    /// (light sample and BSDF sample) only if k + 1 < max_depth.
    pub max_depth: u32,
    pub rr_depth: u32,
    /// How spawned rays (BSDF continuations, shadow rays at both ends) leave their surface.
    pub offset: SpawnOffset,
    /// Mitsuba 3's `hide_emitters` (path.cpp, "Hide area emitters"): a camera ray that hits
    /// an emitting surface passes through it (and any further ones) to the first surface that
    /// does not emit, and a camera ray that misses sees no background. Emitters still light
    /// the scene and are seen after any bounce, delta ones included.
    pub hide_emitters: bool,
    /// Which numbers the samples draw: as the camera stage's (`FilmSampling::sequence`), whose
    /// path rows keep the matching RNG state.
    pub sequence: SampleSequence,
    /// In which order the queue's rows are shaded (`ShadeOrder`; the image is the same).
    pub order: ShadeOrder,
}

/// In which order the path tracer shades a bounce's queue (issue 15 item 2). Each path's
/// numbers are keyed by (pixel, sample, bounce) and its radiance is summed per slot, so the
/// image is bit-identical either way (tests/shade_order.rs); only the time differs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadeOrder {
    /// As the queue comes: LANES rows at a time, each material kind in a group running its
    /// BSDF code over the whole group with masks.
    Queue,
    /// The queue's rows counting-sorted by the material kind of their hit (misses apart)
    /// first (`wavefront::sort`), so most groups run one kind's code; only in scenes where
    /// that pays (`wavefront::sort::worth_sorting`: several kinds, one of them microfacet),
    /// the others shade as `Queue`. The default (measured: docs/render-profile.md).
    #[default]
    Sorted,
}

/// How a spawned ray's origin is moved off its surface (docs/robustness.md, "ray origin
/// offset": self-hits and cost of each).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SpawnOffset {
    /// Wächter & Binder's step from p = o + t·d (`luch_kernels::offset::offset_ray_origin`).
    /// Cheaper, but biased where the hit point's rounding error (which grows with the ray's
    /// origin, not the surface's coordinates) exceeds the step: on the Mitsuba Cornell box
    /// (wall at x = 0 seen from x ≈ 278) it shadowed the green wall's direct light by 29 %
    /// (docs/robustness.md). Kept for comparisons (`--offset scale-aware`).
    ScaleAware,
    /// Past a conservative box around the hit point (`luch_kernels::offset`): triangles take
    /// the point from the barycentrics with its γ(7) bound, uniformly scaled spheres reproject
    /// it; other analytic shapes keep the scale-aware step. No self-hits with the renderer's
    /// Möller–Trumbore test (tests/spawn_offset.rs, tests/stability/offset.rs). The default
    /// since issue 13: correctness first (it measured +3 % Cornell, +11 % glass user time).
    #[default]
    ErrorBound,
}

impl SpawnOffset {
    pub fn name(self) -> &'static str {
        match self {
            Self::ScaleAware => "scale-aware",
            Self::ErrorBound => "error-bound",
        }
    }
}

/// Add `c` to the slot radiance of each lane in `m` (lanes in slot order of one path each, so
/// per path the additions happen in bounce order).
#[inline(always)]
fn add_radiance(paths: &mut PathState, slot: Vu, m: Vb, c: V3) {
    let mut bits = m.to_bitmask();
    let (s, r, g, b) = (
        slot.as_array(),
        c.x.as_array(),
        c.y.as_array(),
        c.z.as_array(),
    );
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let k = s[i] as usize;
        paths.lr[k] += r[i];
        paths.lg[k] += g[i];
        paths.lb[k] += b[i];
    }
}

pub(crate) fn vmax3(v: V3) -> Vf {
    v.x.max(v.y).max(v.z)
}

pub(crate) fn vmul(a: V3, b: V3) -> V3 {
    V3::new(a.x * b.x, a.y * b.y, a.z * b.z)
}

fn normalize(v: V3) -> V3 {
    v * (Vf::splat(1.0) / v.length_squared().sqrt())
}

/// What shading did, in lanes (summed into the stage statistics): proof of which kernels
/// ran.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ShadeCounts {
    /// Surface hits per material kind (tables::MAT_*; a blend counts as the component it
    /// picked).
    pub by_material: [u64; MATERIAL_KINDS],
    /// Hits on analytic shapes (their normals evaluated).
    pub analytic: u64,
    /// Hits on smooth triangles (normals interpolated).
    pub smooth: u64,
    /// Light samples taken.
    pub light_samples: u64,
    /// Misses that looked up the background.
    pub background: u64,
}

impl ShadeCounts {
    pub fn merge(&mut self, o: &ShadeCounts) {
        for (a, b) in self.by_material.iter_mut().zip(o.by_material) {
            *a += b;
        }
        self.analytic += o.analytic;
        self.smooth += o.smooth;
        self.light_samples += o.light_samples;
        self.background += o.background;
    }
}

/// The queues one shading pass reads and writes.
pub struct ShadeIo<'a> {
    /// The rays just traced, their hits, and the path rows that travel with them.
    pub rays: &'a RayQueue,
    pub hits: &'a HitQueue,
    pub rows: &'a PathRows,
    /// Radiance by slot (emitter hits and misses add here).
    pub paths: &'a mut PathState,
    /// Row i: the continuation of ray i (`path = NO_PATH` if the path ended) and its path row.
    pub next: &'a mut RayQueue,
    pub next_rows: &'a mut PathRows,
    /// Row i: a light-sample ray from ray i's hit and its contribution (`path = NO_PATH` if
    /// none).
    pub shadow: &'a mut ShadowQueue,
    pub counts: &'a mut ShadeCounts,
}

/// The background radiance seen along unit directions d (lanes `m`) and the light-sampling
/// pdf there (an environment map's, when `with_pdf`; 0 for backgrounds not light-sampled).
#[inline(always)]
pub(crate) fn background(t: &ShadeTables, d: &V3, m: Vb, with_pdf: bool) -> (V3, Vf) {
    let zero = Vf::splat(0.0);
    match &t.background {
        Background::Constant(c) => (V3::splat(*c), zero),
        Background::Gradient { top, bottom } => {
            let s = (d.y + Vf::splat(1.0)) * Vf::splat(0.5);
            let (t, b) = (V3::splat(*top), V3::splat(*bottom));
            ((t - b).mul_add(s, b), zero)
        }
        Background::Map(_) => lights::env_radiance(t, d, m, with_pdf),
    }
}

/// The surface data of LANES hits: geometric normal (front side), shading normal, material
/// index, light index, the hit point and, where `bounded`, a per-component bound on the hit
/// point's error (`err`). Triangles read their record (one gathered cache line), take the point
/// from the barycentrics when the error-bound offset is on, and (if smooth) interpolate vertex
/// normals; analytic shapes evaluate their normal in local space (`AnalyticSet::surface1`),
/// and uniformly scaled spheres reproject their point onto the sphere.
pub(crate) struct Surfaces {
    ng: V3,
    ns: V3,
    material: Vu,
    light: Vu,
    p: V3,
    err: V3,
    /// Lanes whose `err` bounds `p` (the error-bound offset applies); the others take the
    /// scale-aware offset.
    bounded: Vb,
    /// Whether some hit lane is not `bounded` (the scale-aware offset is needed at all).
    any_unbounded: bool,
    /// Lanes with a parameterised tangent (spheres, when some BSDF is anisotropic) and that
    /// tangent: Mitsuba's dp/du direction, along the parallels about the sphere's local z.
    has_tangent: Vb,
    tangent: V3,
    /// The surface's (u, v) (only when some material has a texture; zero otherwise).
    uv: (Vf, Vf),
    /// dp/du and dp/dv of the (u, v) parameterisation (only when some material has a bump
    /// or normal map; zero otherwise, and where the shape has none).
    dpdu: V3,
    dpdv: V3,
    /// The mesh's normal-map tangent (interpolated over the triangle's corners) and its
    /// handedness ±1, 0 where the hit has none (`ShadeTables::tri_tangent`).
    file_tangent: V3,
    handed: Vf,
    /// The ray cone's level of detail at each hit without the texture's part
    /// (`cones::Lod::lambda`), when cones are on; None: bilinear base-level lookups.
    lod: Option<Vf>,
}

#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(crate) fn surfaces(
    t: &ShadeTables,
    offset: SpawnOffset,
    prim: Vu,
    hit: Vb,
    o: &V3,
    d: &V3,
    tt: Vf,
    hits: &HitQueue,
    base: usize,
    counts: &mut ShadeCounts,
) -> Surfaces {
    let p_ray = d.mul_add(tt, *o);
    let idx = mask_u(hit).select(prim, Vu::splat(0)).to_array();
    let row = gather_rows16(&t.prims, &idx);
    let word = |w: usize| f_from_bits(row[w]);
    let v3 = |w: usize| V3::new(word(w), word(w + 1), word(w + 2));
    let flags = row[W_FLAGS];
    let has = |flag: u32| hit & mask_f((flags & Vu::splat(flag)).simd_ne(Vu::splat(0)));
    let mut material = row[W_MATERIAL];
    let mut ng = v3(W_NORMAL);
    let mut p = p_ray;
    let mut err = V3::splat([0.0; 3]);
    let mut bounded = mask_none();
    let f = &t.features;
    let analytic = if f.analytic {
        has(PRIM_ANALYTIC)
    } else {
        mask_none()
    };
    let (u, v) = (load(&hits.u[base..]), load(&hits.v[base..]));
    if offset == SpawnOffset::ErrorBound {
        // Triangles: the point from the hit's barycentrics, whose exact value lies on the
        // triangle's plane, with its γ(7) box (p = o + t·d errs by the ray's length instead).
        let tri = hit & !analytic;
        if tri.to_bitmask() != 0 {
            let (pt, et) = triangle_point_with_error(&v3(W_V0), &v3(W_V1), &v3(W_V2), u, v);
            p = V3::select(tri, pt, p);
            err = V3::select(tri, et, err);
            bounded = tri;
        }
    }
    let abits = analytic.to_bitmask();
    if abits != 0 {
        let (ox, oy, oz) = (o.x.as_array(), o.y.as_array(), o.z.as_array());
        let (dx, dy, dz) = (d.x.as_array(), d.y.as_array(), d.z.as_array());
        let ta = tt.as_array();
        let set = t.analytic.as_ref().expect("analytic features imply a set");
        let mut nn = [ng.x.to_array(), ng.y.to_array(), ng.z.to_array()];
        let (mut sdf_err, mut sdf_lanes) = ([0.0f32; LANES], [false; LANES]);
        let mut part_mat = row[W_MATERIAL].to_array();
        let mut part_mats = false;
        for (i, &k) in idx.iter().enumerate() {
            if abits & (1 << i) != 0 {
                if let Some(e) = set.sdf_eps_world(k - t.analytic_base) {
                    // A march's hit point lies within ε of the surface (on either side, by
                    // f32 error): a box of 2ε puts the spawn origin outside the ε shell.
                    sdf_err[i] = 2.0 * e;
                    sdf_lanes[i] = true;
                }
                let part = hits.u[base + i] as u32;
                // An SDF part with a material of its own (`part_materials`).
                if let Some(m) = set.sdf_part_material(k - t.analytic_base, part) {
                    part_mat[i] = m;
                    part_mats = true;
                }
                let (n, _) = set.surface1(
                    k - t.analytic_base,
                    [ox[i], oy[i], oz[i]],
                    [dx[i], dy[i], dz[i]],
                    ta[i],
                    part,
                );
                for c in 0..3 {
                    nn[c][i] = n[c];
                }
            }
        }
        counts.analytic += abits.count_ones() as u64;
        if part_mats {
            material = Vu::new(part_mat);
        }
        ng = V3::new(Vf::new(nn[0]), Vf::new(nn[1]), Vf::new(nn[2]));
        if sdf_lanes.contains(&true) {
            // SDF hits: p = o + t·d with the march's ε as its error box, in either offset
            // mode (the scale-aware step is far below ε).
            let sdf = mask_from_bools(sdf_lanes);
            let e = Vf::new(sdf_err);
            err = V3::select(sdf, V3::new(e, e, e), err);
            bounded |= sdf;
        }
        let flip = has(PRIM_FLIP);
        if flip.to_bitmask() != 0 {
            ng = V3::select(flip, -ng, ng);
        }
        if offset == SpawnOffset::ErrorBound {
            // Spheres: p = o + t·d reprojected onto the sphere, with the reprojection's
            // bound. Other analytic shapes keep the scale-aware offset.
            let sph = has(PRIM_SPHERE);
            if sph.to_bitmask() != 0 {
                let r = sph.select(word(W_V1), Vf::splat(1.0));
                let (ps, es) = sphere_point_with_error(&p_ray, &v3(W_V0), r);
                p = V3::select(sph, ps, p);
                err = V3::select(sph, es, err);
                bounded |= sph;
            }
        }
    }
    let mut ns = ng;
    if f.smooth_normals {
        let sm = has(PRIM_SMOOTH);
        let bits = sm.to_bitmask();
        if bits != 0 {
            let mut nn = [[0.0f32; LANES]; 3];
            let (ua, va) = (u.as_array(), v.as_array());
            for i in 0..LANES {
                if bits & (1 << i) != 0 {
                    let vn = &t.vertex_normals[idx[i] as usize];
                    let (b1, b2) = (ua[i], va[i]);
                    let b0 = 1.0 - b1 - b2;
                    for c in 0..3 {
                        nn[c][i] = b0 * vn[0][c] + b1 * vn[1][c] + b2 * vn[2][c];
                    }
                }
            }
            counts.smooth += bits.count_ones() as u64;
            let interp = normalize(V3::new(Vf::new(nn[0]), Vf::new(nn[1]), Vf::new(nn[2])));
            ns = V3::select(sm, interp, ns);
        }
    }
    // Spheres: u = φ/2π about the local z axis (Mitsuba's parameterisation), so dp/du is
    // along axis × n; it matters only to anisotropic BSDFs.
    let (mut has_tangent, mut tangent) = (mask_none(), ns);
    if f.anisotropic && f.analytic {
        let sph = has(PRIM_SPHERE);
        if sph.to_bitmask() != 0 {
            let tv = v3(W_V2).cross(ns);
            let l2 = tv.length_squared();
            let ok = sph & l2.simd_gt(Vf::splat(1e-12));
            tangent = tv * (Vf::splat(1.0) / ok.select(l2, Vf::splat(1.0)).sqrt());
            has_tangent = ok;
        }
    }
    // Texture coordinates: triangles interpolate their corners' (u, v) with the hit's
    // barycentrics (Mitsuba: uv0·b0 + uv1·b1 + uv2·b2); analytic shapes evaluate theirs.
    let mut uv = (Vf::splat(0.0), Vf::splat(0.0));
    if f.textured {
        let mut tu = [0.0f32; LANES];
        let mut tv = [0.0f32; LANES];
        let (ua, va) = (u.as_array(), v.as_array());
        let (ox, oy, oz) = (o.x.as_array(), o.y.as_array(), o.z.as_array());
        let (dx, dy, dz) = (d.x.as_array(), d.y.as_array(), d.z.as_array());
        let ta = tt.as_array();
        let mut bits = hit.to_bitmask();
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let k = idx[i];
            let q = if abits & (1 << i) != 0 {
                let set = t.analytic.as_ref().expect("analytic hits imply a set");
                set.uv1(
                    k - t.analytic_base,
                    [ox[i], oy[i], oz[i]],
                    [dx[i], dy[i], dz[i]],
                    ta[i],
                    hits.u[base + i] as u32,
                )
            } else {
                let c = &t.tri_uv[k as usize];
                let (b1, b2) = (ua[i], va[i]);
                let b0 = 1.0 - b1 - b2;
                [0, 1].map(|j| c[2][j].mul_add(b2, c[1][j].mul_add(b1, c[0][j] * b0)))
            };
            (tu[i], tv[i]) = (q[0], q[1]);
        }
        uv = (Vf::new(tu), Vf::new(tv));
    }
    let (dpdu, dpdv) = if f.perturbed {
        dp_duv(
            t,
            &idx,
            analytic,
            hit,
            o,
            d,
            tt,
            hits,
            base,
            &v3(W_V0),
            &v3(W_V1),
            &v3(W_V2),
        )
    } else {
        (V3::splat([0.0; 3]), V3::splat([0.0; 3]))
    };
    // Normal-map tangent frames the mesh carries (glTF): t interpolated with the
    // barycentrics, the handedness from the corners' w (equal on a triangle unless it
    // straddles a mirror seam: then their sum's sign).
    let (mut file_tangent, mut handed) = (V3::splat([0.0; 3]), Vf::splat(0.0));
    if f.perturbed && !t.tri_tangent.is_empty() {
        let mut tn = [[0.0f32; LANES]; 3];
        let mut hw = [0.0f32; LANES];
        let (ua, va) = (u.as_array(), v.as_array());
        let mut bits = (hit & !analytic).to_bitmask();
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let c = &t.tri_tangent[idx[i] as usize];
            let w = c[0][3] + c[1][3] + c[2][3];
            if w == 0.0 {
                continue;
            }
            let (b1, b2) = (ua[i], va[i]);
            let b0 = 1.0 - b1 - b2;
            for (k, lane) in tn.iter_mut().enumerate() {
                lane[i] = c[2][k].mul_add(b2, c[1][k].mul_add(b1, c[0][k] * b0));
            }
            hw[i] = if w < 0.0 { -1.0 } else { 1.0 };
        }
        file_tangent = V3::new(Vf::new(tn[0]), Vf::new(tn[1]), Vf::new(tn[2]));
        handed = Vf::new(hw);
    }
    Surfaces {
        uv,
        lod: None,
        dpdu,
        dpdv,
        file_tangent,
        handed,
        has_tangent,
        tangent,
        ng,
        ns,
        material,
        light: row[W_LIGHT],
        p,
        err,
        bounded,
        any_unbounded: (hit & !bounded).to_bitmask() != 0,
    }
}

/// dp/du and dp/dv of LANES hits (Mitsuba's): a triangle's from its corners' (u, v), with
/// (Δp₁, Δp₂) = (p₁ − p₀, p₂ − p₀) and (Δuv₁, Δuv₂) likewise, det = Δu₁Δv₂ − Δv₁Δu₂:
/// dp/du = (Δv₂Δp₁ − Δv₁Δp₂)/det, dp/dv = (Δu₁Δp₂ − Δu₂Δp₁)/det (Δp₁, Δp₂ where det = 0);
/// analytic shapes' from their parameterisation (`AnalyticSet::dpduv1`; zero where none).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn dp_duv(
    t: &ShadeTables,
    idx: &[u32; LANES],
    analytic: Vb,
    hit: Vb,
    o: &V3,
    d: &V3,
    tt: Vf,
    hits: &HitQueue,
    base: usize,
    v0: &V3,
    v1: &V3,
    v2: &V3,
) -> (V3, V3) {
    let mut duv = [[0.0f32; LANES]; 4];
    let mut an = [[[0.0f32; LANES]; 3]; 2];
    let (ox, oy, oz) = (o.x.as_array(), o.y.as_array(), o.z.as_array());
    let (dx, dy, dz) = (d.x.as_array(), d.y.as_array(), d.z.as_array());
    let ta = tt.as_array();
    let abits = analytic.to_bitmask();
    let mut bits = hit.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let k = idx[i];
        if abits & (1 << i) != 0 {
            let set = t.analytic.as_ref().expect("analytic hits imply a set");
            let dp = set.dpduv1(
                k - t.analytic_base,
                [ox[i], oy[i], oz[i]],
                [dx[i], dy[i], dz[i]],
                ta[i],
                hits.u[base + i] as u32,
            );
            if let Some((du, dv)) = dp {
                for c in 0..3 {
                    an[0][c][i] = du[c];
                    an[1][c][i] = dv[c];
                }
            }
        } else {
            let c = &t.tri_uv[k as usize];
            duv[0][i] = c[1][0] - c[0][0];
            duv[1][i] = c[1][1] - c[0][1];
            duv[2][i] = c[2][0] - c[0][0];
            duv[3][i] = c[2][1] - c[0][1];
        }
    }
    let (du1, dv1, du2, dv2) = (
        Vf::new(duv[0]),
        Vf::new(duv[1]),
        Vf::new(duv[2]),
        Vf::new(duv[3]),
    );
    let (e1, e2) = (*v1 - *v0, *v2 - *v0);
    let det = du1 * dv2 - dv1 * du2;
    let ok = det.simd_ne(Vf::splat(0.0));
    let inv = ok.select(Vf::splat(1.0) / det, Vf::splat(0.0));
    let tdu = V3::select(ok, (e1 * dv2 - e2 * dv1) * inv, e1);
    let tdv = V3::select(ok, (e2 * du1 - e1 * du2) * inv, e2);
    let v3 = |a: &[[f32; LANES]; 3]| V3::new(Vf::new(a[0]), Vf::new(a[1]), Vf::new(a[2]));
    (
        V3::select(analytic, v3(&an[0]), tdu),
        V3::select(analytic, v3(&an[1]), tdv),
    )
}

/// The materials of LANES hits once blends resolve (each blend replaced by one component,
/// picked with its weight by `DIM_BLEND` of `hb`) and textures apply; counted per kind.
#[inline(always)]
pub(crate) fn resolve_materials(
    tables: &ShadeTables,
    s: &Surfaces,
    hit: Vb,
    blend_u: impl FnOnce() -> Vf,
    counts: &mut ShadeCounts,
) -> (Mats, Vu) {
    let f = tables.features;
    let mut mat: Mats = gather_materials(&tables.materials, s.material, hit);
    // Each lane's material once blends resolve (textures are looked up by it).
    let mut material = s.material;
    let lod = match (s.lod, &tables.cones) {
        (Some(lambda), Some(c)) if f.textured => Some(cones::Lod {
            lambda,
            tex_bias: &c.tex_bias,
        }),
        _ => None,
    };
    if f.blend {
        // Replace each blend by one of its components, picked with its weight; the
        // emission and sidedness stay the blend's own (they belong to the surface).
        let mut u = blend_u();
        for _ in 0..MAX_BLEND_DEPTH {
            let k = mat.is(MAT_BLEND, hit);
            if k.to_bitmask() == 0 {
                break;
            }
            if f.textured {
                // A textured weight (glTF's metallic channel) at each lane's (u, v).
                materials::apply_textures(
                    &mut mat,
                    &tables.materials,
                    material,
                    &tables.textures,
                    &tables.images,
                    s.uv,
                    k,
                    lod.as_ref(),
                );
            }
            let second = u.simd_lt(mat.s);
            // Reuse the uniform within the chosen interval (stays uniform on [0, 1)).
            u = second.select(u / mat.s, (u - mat.s) / (Vf::splat(1.0) - mat.s));
            u = u.max(Vf::splat(0.0)).min(Vf::splat(0.99999994));
            let idx = mask_u(second).select(mat.flags, mat.table);
            let c = gather_materials(&tables.materials, idx, k);
            material = mask_u(k).select(idx, material);
            let mut merged = Mats::select_material(k, &c, &mat);
            merged.emission = mat.emission;
            merged.two_sided = mat.two_sided;
            merged.emits_back = mat.emits_back;
            mat = merged;
        }
    }
    if f.textured {
        materials::apply_textures(
            &mut mat,
            &tables.materials,
            material,
            &tables.textures,
            &tables.images,
            s.uv,
            hit,
            lod.as_ref(),
        );
    }
    for (k, c) in counts.by_material.iter_mut().enumerate() {
        *c += mat.is(k as u32, hit).to_bitmask().count_ones() as u64;
    }
    (mat, material)
}

/// How LANES hits face their rays: `front` where the ray meets the geometric normal's side;
/// two-sided (non-dielectric) surfaces hit from behind are `flip`ped, their normals turned to
/// the ray; `surface` is where shading happens (front, flipped, or a dielectric from either
/// side). Shared by the path tracer's and SPPM's shading.
pub(crate) struct Facing {
    pub cos_o: Vf,
    pub front: Vb,
    pub ng: V3,
    pub ns: V3,
    pub surface: Vb,
}

#[inline(always)]
pub(crate) fn facing(
    mat: &Mats,
    f: &crate::scene::compiled::Features,
    s: &Surfaces,
    d: &V3,
    hit: Vb,
) -> Facing {
    let cos_o = -d.dot(s.ng);
    let front = hit & cos_o.simd_gt(Vf::splat(0.0));
    let dielectric = mat.transmits(f, hit);
    let flip = hit & !front & mat.two_sided & !dielectric;
    Facing {
        cos_o,
        front,
        ng: V3::select(flip, -s.ng, s.ng),
        ns: V3::select(flip, -s.ns, s.ns),
        surface: front | flip | dielectric,
    }
}

/// The next-event shadow segment of LANES paths, stored as rows `base..` of `shadow`: from
/// `po` to the light sample `ls`, whose far end is offset off the light (its own error-bound
/// point with `SpawnOffset::ErrorBound`, Wächter & Binder's step otherwise; the point itself
/// for lights at infinity), so t = 1 lies before the light's surface and anything hit in
/// (0, 1) is a real blocker (the offset goes toward p's side of the light: for a sphere lit
/// from inside, opposite its outward normal). Contribution `c` is the payload. Lanes of `ok`
/// with c > 0 get their path `slot`, the others `NO_PATH` and tmax −1. Returns those lanes.
/// (The path tracer's and SPPM's camera vertices share it.)
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn store_shadow_segment(
    shadow: &mut ShadowQueue,
    base: usize,
    slot: Vu,
    offset: SpawnOffset,
    f: &crate::scene::compiled::Features,
    lp: &lights::Lights,
    ls: &lights::LightSample,
    sampled: Vb,
    po: V3,
    c: V3,
    ok: Vb,
) -> Vb {
    let (zero, one) = (Vf::splat(0.0), Vf::splat(1.0));
    let qo = if offset == SpawnOffset::ErrorBound {
        let (q, eq) = light_point_with_error(f, lp, ls, sampled);
        offset_origin(&q, &eq, &ls.nl, &-ls.wi)
    } else {
        let nq = V3::select(ls.nl.dot(ls.wi).simd_gt(zero), -ls.nl, ls.nl);
        offset_ray_origin(ls.q, nq)
    };
    let qo = V3::select(ls.far, ls.q, qo);
    let sd = qo - po;
    let shadow_ok = ok & vmax3(c).simd_gt(zero);
    let sp = mask_u(shadow_ok).select(slot, Vu::splat(NO_PATH));
    let sr = &mut shadow.rays;
    sr.store_lanes(
        base,
        &po,
        &sd,
        zero,
        shadow_ok.select(one, Vf::splat(-1.0)),
        sp,
    );
    store(&mut shadow.payload.cr[base..], c.x);
    store(&mut shadow.payload.cg[base..], c.y);
    store(&mut shadow.payload.cb[base..], c.z);
    shadow_ok
}

/// A spawned ray's origin off the surface at `s`'s points, on the side of direction `w` of
/// the geometric normal `ng`: past the error box along `ng` for `bounded` lanes
/// (`luch_kernels::offset::offset_origin`), Wächter & Binder's scale-aware step otherwise.
#[inline(always)]
pub(crate) fn spawn_origin(s: &Surfaces, ng: V3, w: &V3) -> V3 {
    let scale_aware = || {
        let side = V3::select(ng.dot(*w).simd_lt(Vf::splat(0.0)), -ng, ng);
        offset_ray_origin(s.p, side)
    };
    if s.bounded.to_bitmask() == 0 {
        return scale_aware();
    }
    let bounded = offset_origin(&s.p, &s.err, &ng, w);
    if !s.any_unbounded {
        return bounded;
    }
    V3::select(s.bounded, bounded, scale_aware())
}

/// Shade every row of `rays`/`hits`, LANES rows at a time over contiguous columns: add the
/// emission seen (MIS-weighted) to the slot radiance, and write row i of `next`/`next_rows`
/// and of `shadow`.
pub fn shade_hits(tables: &ShadeTables, params: &ShadeParams, io: ShadeIo) {
    let ShadeIo {
        rays,
        hits,
        rows,
        paths,
        next,
        next_rows,
        shadow,
        counts,
    } = io;
    let n = rays.len();
    next.set_len(n);
    next_rows.set_len(n);
    shadow.set_len(n);
    let f = tables.features;
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let nee = f.nee();
    let have_prims = !tables.prims.is_empty();
    let no_path = Vu::splat(NO_PATH);
    for base in (0..n).step_by(LANES) {
        let slot = load_u(&rays.path[base..]);
        let active = mask_f(slot.simd_ne(no_path))
            & mask_f(lane_index().simd_lt(Vu::splat((n - base) as u32)));
        let prim = load_u(&hits.prim[base..]);
        let hit = active & mask_f(prim.simd_ne(Vu::splat(NO_HIT)));

        let thr = V3::new(
            load(&rows.tr[base..]),
            load(&rows.tg[base..]),
            load(&rows.tb[base..]),
        );
        let depth = load_u(&rows.depth[base..]);
        let last_pdf = load(&rows.last_pdf[base..]);
        let prefix = load_u(&rows.rng[base..]);
        let bounce = depth + Vu::splat(1);
        let RayLanes { o, d, .. } = rays.lanes(base);

        // Misses see the background, camera rays not with hide_emitters. A constant or
        // gradient background is not light-sampled (full weight); an environment map is: a
        // miss after a (non-delta) BSDF sample of pdf p_b gets p_b² / (p_b² + p_l²).
        let mut miss = active & !hit;
        let camera = mask_f(depth.simd_eq(Vu::splat(0)));
        if params.hide_emitters {
            miss &= !camera;
        }
        if f.background && miss.to_bitmask() != 0 {
            counts.background += miss.to_bitmask().count_ones() as u64;
            let (le, pl) = background(tables, &d, miss, f.env_map && nee);
            let mut c = vmul(thr, le);
            if f.env_map && nee {
                let pb2 = last_pdf * last_pdf;
                let w =
                    (last_pdf.simd_eq(zero) | pl.simd_eq(zero)).select(one, pb2 / (pb2 + pl * pl));
                c = c * w;
            }
            add_radiance(paths, slot, miss, c);
        }
        if !have_prims || hit.to_bitmask() == 0 {
            store_u(&mut next.path[base..], no_path);
            store_u(&mut shadow.rays.path[base..], no_path);
            continue;
        }

        let t = hit.select(load(&hits.t[base..]), zero);
        let mut s = surfaces(
            tables,
            params.offset,
            prim,
            hit,
            &o,
            &d,
            t,
            hits,
            base,
            counts,
        );
        // Ray cones: the width at the hit (w + γ·t) gives the lookups' level of detail.
        let cone = tables.cones.as_ref().map(|c| {
            let (delta, kappa) = c.gather(prim, hit);
            let g = load(&rows.cone_g[base..]);
            let wh = g.mul_add(t, load(&rows.cone_w[base..]));
            s.lod = Some(cone_lambda(delta, wh, d.dot(s.ng)));
            (wh, g, kappa)
        });
        let dims = match params.sequence {
            SampleSequence::Independent => VertexDims::independent(prefix, bounce),
            SampleSequence::Sobol => {
                // The sample index of each lane's path (0 in inactive lanes).
                let idx = core::array::from_fn(|l| {
                    let k = slot.as_array()[l] as usize;
                    paths.sample.get(k).copied().unwrap_or(0)
                });
                VertexDims::sobol(prefix, bounce, Vu::new(idx))
            }
        };
        let (mat, _) = resolve_materials(tables, &s, hit, || dims.get1(DIM_BLEND), counts);
        let Facing {
            cos_o,
            front,
            ng,
            ns,
            surface,
        } = facing(&mat, &f, &s, &d, hit);

        // hide_emitters: camera rays pass through emitting surfaces (either side), unshaded.
        let skip = if params.hide_emitters && f.emission {
            hit & camera & vmax3(mat.emission).simd_gt(zero)
        } else {
            mask_none()
        };

        // Emission seen by this ray, MIS-weighted against the light sample of the previous
        // vertex (t = distance: ray directions are unit length).
        if f.emission {
            // Front side only, unless the material is two-sided.
            let emissive =
                (front | (hit & mat.emits_back)) & vmax3(mat.emission).simd_gt(zero) & !skip;
            if emissive.to_bitmask() != 0 {
                let w = if nee {
                    let pl = emitter_pdf(tables, s.light, &o, t, cos_o, emissive);
                    let pb2 = last_pdf * last_pdf;
                    (last_pdf.simd_eq(zero) | pl.simd_eq(zero)).select(one, pb2 / (pb2 + pl * pl))
                } else {
                    one
                };
                add_radiance(paths, slot, emissive, vmul(thr, mat.emission) * w);
            }
        }

        let mut cont = surface & !mat.is(MAT_BLACK, hit) & !skip;
        if params.max_depth != u32::MAX {
            cont &= mask_f(bounce.simd_lt(Vu::splat(params.max_depth)));
        }
        // The shading frame (normal = +z) and the outgoing direction in it.
        let (mut t1, mut t2) = onb(&ns);
        if s.has_tangent.to_bitmask() != 0 {
            // Gram–Schmidt of dp/du against the (possibly flipped) shading normal, then
            // t2 = n × t1 (Mitsuba's sh_frame).
            let tt = s.tangent - ns * s.tangent.dot(ns);
            let tt = tt * (one / tt.length_squared().sqrt());
            t1 = V3::select(s.has_tangent, tt, t1);
            t2 = V3::select(s.has_tangent, ns.cross(tt), t2);
        }
        let wo_w = -d;
        // Bump and normal maps replace the frame (`perturb`: its corrections are the
        // direction tests and the shadowing term below).
        let pt = if f.perturbed {
            let pt = perturb::perturb(tables, &s, &ns, &wo_w, hit);
            if pt.m.to_bitmask() != 0 {
                t1 = V3::select(pt.m, pt.s, t1);
                t2 = V3::select(pt.m, pt.t, t2);
            }
            Some(pt)
        } else {
            None
        };
        let ns = pt.as_ref().map_or(ns, |p| p.n);
        let wo = V3::new(wo_w.dot(t1), wo_w.dot(t2), wo_w.dot(ns));

        // Origins of spawned rays on the front of ng (where light samples and reflections
        // leave), computed once for both.
        let po_front = spawn_origin(&s, ng, &ng);

        // Next-event estimation for non-delta materials.
        let mut shadow_ok = mask_none();
        let sampled = cont & !mat.delta(&f, cont);
        if nee && sampled.to_bitmask() != 0 {
            let u0 = dims.get1(DIM_LIGHT_PICK);
            let (u1, u2) = dims.get2(DIM_LIGHT_U, DIM_LIGHT_V);
            let (lp, pickable) = match &tables.light_tree {
                Some(tree) => {
                    // Lanes where no light can reach p take no sample.
                    let (idx, pick, ok) = tree.pick(&s.p, u0, sampled);
                    let mut l = gather_lights(&tables.lights, idx, ok);
                    l.pick = pick;
                    (l, ok)
                }
                None => (pick_lights(tables, u0), sampled),
            };
            let ls = sample_lights(tables, &lp, &s.p, u1, u2, sampled & pickable);
            counts.light_samples += sampled.to_bitmask().count_ones() as u64;
            let wi = V3::new(ls.wi.dot(t1), ls.wi.dot(t2), ls.wi.dot(ns));
            let (fc, pb) =
                materials::eval(&f, &mat, &tables.rough_transmittance, &wo, &wi, sampled);
            // The geometric side must agree with the shading side (no light leaks through
            // interpolated normals). Reflection lobes take lights in front of ng; rough
            // dielectrics also behind it (transmission, or reflection inside).
            let ngw = ng.dot(ls.wi);
            let mut ok = ngw.simd_gt(zero) & wi.z.simd_gt(zero);
            let behind = if f.rough_dielectric {
                let b =
                    mat.is(MAT_ROUGH_DIELECTRIC, sampled) & ngw.simd_lt(zero) & wi.z.simd_lt(zero);
                ok |= b;
                b
            } else {
                mask_none()
            };
            let mut ok = sampled & ls.valid & ok;
            let pl = ls.pdf;
            let mis = ls.delta.select(one, pl * pl / (pl * pl + pb * pb));
            let mut scale = mis / pl;
            if let Some(p) = &pt {
                // The light on the same side of the base frame as of the perturbed one, and
                // the shadowing term of its direction.
                let cb = ls.wi.dot(p.base_n);
                ok &= !p.m | (cb * wi.z).simd_gt(zero);
                scale *= p.shadowing(cb);
            }
            let c = vmul(vmul(thr, fc), ls.li) * scale;
            // The origin on the light's side of ng.
            let po = if behind.to_bitmask() != 0 {
                V3::select(behind, spawn_origin(&s, ng, &-ng), po_front)
            } else {
                po_front
            };
            shadow_ok = store_shadow_segment(
                shadow,
                base,
                slot,
                params.offset,
                &f,
                &lp,
                &ls,
                sampled,
                po,
                c,
                ok,
            );
        }
        if shadow_ok.to_bitmask() == 0 {
            store_u(&mut shadow.rays.path[base..], no_path);
        }

        // BSDF sample, then Russian roulette.
        let (bu, bv) = dims.get2(DIM_BSDF_U, DIM_BSDF_V);
        let u = [dims.get1(DIM_BSDF_LOBE), bu, bv];
        let bs = materials::sample(&f, &mat, &tables.rough_transmittance, &wo, u, cont);
        let wi = local_to_world(&bs.wi, &t1, &t2, &ns);
        // The new direction must leave on the geometric side the sample meant: the side of
        // wo for reflection, the other one for transmission.
        let side = ng.dot(wi) * ng.dot(wo_w);
        let same = side.simd_gt(zero);
        let through = side.simd_lt(zero);
        let mut alive = bs.valid & bs.transmitted.select(through, same);
        let mut thr_new = vmul(thr, bs.weight);
        if let Some(p) = &pt {
            let cb = wi.dot(p.base_n);
            alive &= !p.m | (cb * bs.wi.z).simd_gt(zero);
            thr_new = thr_new * p.shadowing(cb);
        }
        // η² across refractions (Mitsuba's `eta *= bs.eta`, squared): Russian roulette weighs
        // the throughput by it, since radiance scales by 1/η² on entering.
        let eta2 = if f.transmission() {
            let e = load(&rows.eta2[base..]);
            let e = (alive & bs.transmitted).select(e * bs.eta * bs.eta, e);
            store(&mut next_rows.eta2[base..], e);
            e
        } else {
            one
        };
        let rr_on = mask_f(bounce.simd_ge(Vu::splat(params.rr_depth)));
        if (rr_on & alive).to_bitmask() != 0 {
            let q = (vmax3(thr_new) * eta2).min(Vf::splat(0.95));
            let u5 = dims.get1(DIM_RR);
            alive &= !rr_on | u5.simd_lt(q);
            let inv_q = rr_on.select(one / q, one);
            thr_new = thr_new * inv_q;
        }
        // Skipped emitters: the camera ray goes on unchanged from the far side.
        let wi = V3::select(skip, d, wi);
        let thr_new = V3::select(skip, thr, thr_new);
        alive = (alive | skip) & vmax3(thr_new).simd_gt(zero);
        // Leave from the side wi goes to: the back only for dielectrics (reflection inside,
        // or transmission) and emitters skipped from their front; every other live path
        // leaves on the side of wo, the front of ng.
        let back = alive & ng.dot(wi).simd_lt(zero);
        let po = if back.to_bitmask() != 0 {
            V3::select(back, spawn_origin(&s, ng, &-ng), po_front)
        } else {
            po_front
        };
        next.store_spawned(base, &po, &wi, alive, slot);
        store(&mut next_rows.tr[base..], thr_new.x);
        store(&mut next_rows.tg[base..], thr_new.y);
        store(&mut next_rows.tb[base..], thr_new.z);
        store_u(
            &mut next_rows.depth[base..],
            mask_u(skip).select(depth, bounce),
        );
        store(
            &mut next_rows.last_pdf[base..],
            skip.select(last_pdf, bs.pdf),
        );
        store_u(&mut next_rows.rng[base..], prefix);
        if let Some((wh, g, kappa)) = cone {
            // The bounce widens the cone by curvature and roughness (`cones`); a skipped
            // emitter leaves it as it was.
            let two = Vf::splat(2.0);
            let a = cones::roughness(&f, &mat, cont);
            let g2 = (g + two * kappa * wh.abs() + two * a).min(Vf::splat(std::f32::consts::PI));
            store(&mut next_rows.cone_w[base..], wh);
            store(&mut next_rows.cone_g[base..], skip.select(g, g2));
        }
    }
    next.set_len(n);
    next_rows.set_len(n);
    shadow.set_len(n);
}
