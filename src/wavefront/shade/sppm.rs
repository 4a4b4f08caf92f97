//! The shading stages of stochastic progressive photon mapping (`integrator::sppm`), in the
//! same lane form as `shade_hits` and on the same surface, material, light and BSDF code:
//!
//! - [`shade_camera`]: a camera ray's hit adds the emission it sees (full weight: camera rays
//!   and delta chains are never light-sampled), follows delta BSDFs (mirror, smooth glass) as
//!   the path tracer does, and at the first non-delta vertex takes one light sample with no
//!   MIS (the photons never bring direct light, so the light sample carries all of it, as
//!   pbrt-v4's SPPM) and records the vertex as the pixel's visible point.
//! - [`emit_photons`]: photon rays leave the lights, a light picked by the light table's
//!   power-proportional probabilities, a point uniform by area and a cosine-weighted
//!   direction (uniform directions for point and spot lights).
//! - [`shade_photons`]: a photon's hit on a non-delta surface after at least one bounce is
//!   recorded as a [`Deposit`] (the photons' first hits are direct light, which the camera
//!   pass's light sample has); every photon continues by a BSDF sample in importance mode (no
//!   1/η² on refraction) and Russian roulette on the throughput's change (pbrt-v4).
//! - [`eval_deposits`]: f(wo, wi) of candidate (visible point, photon) pairs, LANES at a time
//!   through `materials::eval` with each visible point's own material, frame and textures.

use super::lights::{pick_lights, sample_emission};
use super::materials::{self, gather_materials};
use super::tables::{ShadeTables, MAT_BLACK, MAT_ROUGH_DIELECTRIC};
use super::{
    add_radiance, background, facing, resolve_materials, spawn_origin, surfaces, vmax3, vmul,
    Facing, ShadeCounts, ShadeParams, DIM_BLEND, DIM_BSDF_LOBE, DIM_BSDF_U, DIM_BSDF_V,
    DIM_LIGHT_PICK, DIM_LIGHT_U, DIM_LIGHT_V, DIM_RR, NO_PATH,
};
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::wavefront::paths::{PathRows, PathState, ShadowQueue};
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::rng::{hash_step_lanes, uniform_dim_lanes};
use luch_kernels::sampling::{local_to_world, onb};
use luch_kernels::simd::{
    lane_index, load, load_u, mask_f, mask_none, mask_u, store, store_u, Vf, Vu, LANES,
};

/// `VisiblePoint::material` of a pixel without a visible point this pass.
pub const NO_VP: u32 = u32::MAX;

/// Delta bounces a camera chain follows at most when the depth is unlimited.
pub const CAMERA_CHAIN_MAX: u32 = 64;
/// Bounces a photon makes at most (Russian roulette ends nearly all far sooner; a photon
/// between two perfect mirrors keeps its throughput and would not).
pub const PHOTON_MAX_BOUNCES: u32 = 256;

/// Random dimensions of a photon's emission (bounce word 0 of its chain).
const DIM_EMIT_PICK: u32 = 0;
const DIM_EMIT_U: u32 = 1;
const DIM_EMIT_V: u32 = 2;
const DIM_EMIT_SIDE: u32 = 3;
const DIM_EMIT_DU: u32 = 4;
const DIM_EMIT_DV: u32 = 5;

/// A pixel's first non-delta camera vertex of one pass (92 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VisiblePoint {
    pub p: [f32; 3],
    /// Shading normal (turned to the camera ray's side for two-sided surfaces) and tangent of
    /// the shading frame (bitangent n × t).
    pub n: [f32; 3],
    /// Geometric normal, turned to the camera ray's side (whatever the material): the side
    /// the gather accepts photons on (`integrator::sppm::same_side`).
    pub ng: [f32; 3],
    /// The material transmits (dielectrics): photons from either side of the surface count.
    pub both_sides: bool,
    pub t: [f32; 3],
    /// The direction to the camera, in the shading frame.
    pub wo: [f32; 3],
    /// The camera chain's throughput to this vertex.
    pub beta: [f32; 3],
    pub uv: [f32; 2],
    /// Material row (a blend resolved to its picked component), or [`NO_VP`].
    pub material: u32,
    /// The vertex's number on its camera path (1 = the camera ray's hit).
    pub vertex: u32,
}

impl Default for VisiblePoint {
    fn default() -> Self {
        Self {
            p: [0.0; 3],
            n: [0.0, 0.0, 1.0],
            ng: [0.0, 0.0, 1.0],
            both_sides: false,
            t: [1.0, 0.0, 0.0],
            wo: [0.0, 0.0, 1.0],
            beta: [0.0; 3],
            uv: [0.0; 2],
            material: NO_VP,
            vertex: 0,
        }
    }
}

/// A photon's hit where it may be gathered: the point, the direction it came from (world,
/// unit), the geometric normal turned to that side, its throughput (flux) and its bounce
/// count (1 = after one scattering).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Deposit {
    pub p: [f32; 3],
    pub wi: [f32; 3],
    pub ng: [f32; 3],
    pub beta: [f32; 3],
    pub bounce: u32,
}

/// A (visible point, photon) pair within the point's radius, awaiting f(wo, wi).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Candidate {
    pub vp: u32,
    pub wi: [f32; 3],
    pub beta: [f32; 3],
}

fn arr(v: &V3, i: usize) -> [f32; 3] {
    [v.x.as_array()[i], v.y.as_array()[i], v.z.as_array()[i]]
}

/// The queues one camera shading pass reads and writes (as `ShadeIo`, plus the visible
/// points by path slot).
pub struct CameraIo<'a> {
    pub rays: &'a RayQueue,
    pub hits: &'a HitQueue,
    pub rows: &'a PathRows,
    pub paths: &'a mut PathState,
    pub next: &'a mut RayQueue,
    pub next_rows: &'a mut PathRows,
    pub shadow: &'a mut ShadowQueue,
    pub counts: &'a mut ShadeCounts,
    pub vps: &'a mut [VisiblePoint],
}

/// Shade the camera chains' hits (see the module comment). `params.max_depth` is Mitsuba's:
/// a vertex k (1-based) takes its light sample, and becomes a visible point, only if
/// k < max_depth.
pub fn shade_camera(tables: &ShadeTables, params: &ShadeParams, io: CameraIo) {
    let CameraIo {
        rays,
        hits,
        rows,
        paths,
        next,
        next_rows,
        shadow,
        counts,
        vps,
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
    let chain_max = params.max_depth.min(CAMERA_CHAIN_MAX + 1);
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
        let prefix = load_u(&rows.rng[base..]);
        let bounce = depth + Vu::splat(1);
        let RayLanes { o, d, .. } = rays.lanes(base);

        let mut miss = active & !hit;
        let camera = mask_f(depth.simd_eq(Vu::splat(0)));
        if params.hide_emitters {
            miss &= !camera;
        }
        if f.background && miss.to_bitmask() != 0 {
            counts.background += miss.to_bitmask().count_ones() as u64;
            let (le, _) = background(tables, &d, miss, false);
            add_radiance(paths, slot, miss, vmul(thr, le));
        }
        if !have_prims || hit.to_bitmask() == 0 {
            store_u(&mut next.path[base..], no_path);
            store_u(&mut shadow.rays.path[base..], no_path);
            continue;
        }
        let t = hit.select(load(&hits.t[base..]), zero);
        let s = surfaces(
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
        let hb = hash_step_lanes(prefix, bounce);
        let (mat, material) =
            resolve_materials(tables, &s, hit, || uniform_dim_lanes(hb, DIM_BLEND), counts);
        let Facing {
            front,
            ng,
            ns,
            surface,
            ..
        } = facing(&mat, &f, &s, &d, hit);
        let skip = if params.hide_emitters && f.emission {
            hit & camera & vmax3(mat.emission).simd_gt(zero)
        } else {
            mask_none()
        };
        // Emission: every vertex of a camera chain is reached by a camera ray or a delta
        // sample, which light sampling never produces: full weight.
        if f.emission {
            let emissive =
                (front | (hit & mat.emits_back)) & vmax3(mat.emission).simd_gt(zero) & !skip;
            if emissive.to_bitmask() != 0 {
                add_radiance(paths, slot, emissive, vmul(thr, mat.emission));
            }
        }
        let mut cont = surface & !mat.is(MAT_BLACK, hit) & !skip;
        if params.max_depth != u32::MAX {
            cont &= mask_f(bounce.simd_lt(Vu::splat(params.max_depth)));
        }
        let (mut t1, mut t2) = onb(&ns);
        if s.has_tangent.to_bitmask() != 0 {
            let tt = s.tangent - ns * s.tangent.dot(ns);
            let tt = tt * (one / tt.length_squared().sqrt());
            t1 = V3::select(s.has_tangent, tt, t1);
            t2 = V3::select(s.has_tangent, ns.cross(tt), t2);
        }
        let wo_w = -d;
        let wo = V3::new(wo_w.dot(t1), wo_w.dot(t2), wo_w.dot(ns));
        let po_front = spawn_origin(&s, ng, &ng);
        let delta = mat.delta(&f, cont);
        let visible = cont & !delta & vmax3(thr).simd_gt(zero);

        // The visible point's light sample, unweighted (no BSDF-sampled counterpart).
        let mut shadow_ok = mask_none();
        if nee && visible.to_bitmask() != 0 {
            let u0 = uniform_dim_lanes(hb, DIM_LIGHT_PICK);
            let u1 = uniform_dim_lanes(hb, DIM_LIGHT_U);
            let u2 = uniform_dim_lanes(hb, DIM_LIGHT_V);
            let lp = pick_lights(tables, u0);
            let ls = super::lights::sample_lights(tables, &lp, &s.p, u1, u2, visible);
            counts.light_samples += visible.to_bitmask().count_ones() as u64;
            let wi = V3::new(ls.wi.dot(t1), ls.wi.dot(t2), ls.wi.dot(ns));
            let (fc, _) = materials::eval(&f, &mat, &tables.rough_transmittance, &wo, &wi, visible);
            let ngw = ng.dot(ls.wi);
            let mut ok = ngw.simd_gt(zero) & wi.z.simd_gt(zero);
            let behind = if f.rough_dielectric {
                let b =
                    mat.is(MAT_ROUGH_DIELECTRIC, visible) & ngw.simd_lt(zero) & wi.z.simd_lt(zero);
                ok |= b;
                b
            } else {
                mask_none()
            };
            let ok = visible & ls.valid & ok;
            let c = vmul(vmul(thr, fc), ls.li) * (one / ls.pdf);
            let po = if behind.to_bitmask() != 0 {
                V3::select(behind, spawn_origin(&s, ng, &-ng), po_front)
            } else {
                po_front
            };
            shadow_ok = super::store_shadow_segment(
                shadow,
                base,
                slot,
                params.offset,
                &f,
                &lp,
                &ls,
                visible,
                po,
                c,
                ok,
            );
        }
        if shadow_ok.to_bitmask() == 0 {
            store_u(&mut shadow.rays.path[base..], no_path);
        }
        // Record the visible points.
        let mut bits = visible.to_bitmask();
        if bits != 0 {
            let (sl, mt, bo) = (slot.as_array(), material.as_array(), bounce.as_array());
            let ng_cam = V3::select(ng.dot(wo_w).simd_lt(zero), -ng, ng);
            let both = mat.transmits(&f, visible).to_bitmask();
            let (u, v) = (s.uv.0.as_array(), s.uv.1.as_array());
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                vps[sl[i] as usize] = VisiblePoint {
                    p: arr(&s.p, i),
                    n: arr(&ns, i),
                    ng: arr(&ng_cam, i),
                    both_sides: both & (1 << i) != 0,
                    t: arr(&t1, i),
                    wo: arr(&wo, i),
                    beta: arr(&thr, i),
                    uv: [u[i], v[i]],
                    material: mt[i],
                    vertex: bo[i],
                };
            }
        }

        // Delta vertices continue the chain (no Russian roulette: chains are short).
        let along = cont & delta & mask_f(bounce.simd_lt(Vu::splat(chain_max)));
        let u = [
            uniform_dim_lanes(hb, DIM_BSDF_LOBE),
            uniform_dim_lanes(hb, DIM_BSDF_U),
            uniform_dim_lanes(hb, DIM_BSDF_V),
        ];
        let bs = materials::sample(&f, &mat, &tables.rough_transmittance, &wo, u, along);
        let wi = local_to_world(&bs.wi, &t1, &t2, &ns);
        let side = ng.dot(wi) * ng.dot(wo_w);
        let mut alive = along
            & bs.valid
            & bs.transmitted
                .select(side.simd_lt(zero), side.simd_gt(zero));
        let thr_new = vmul(thr, bs.weight);
        if f.transmission() {
            store(&mut next_rows.eta2[base..], load(&rows.eta2[base..]));
        }
        let wi = V3::select(skip, d, wi);
        let thr_new = V3::select(skip, thr, thr_new);
        alive = (alive | skip) & vmax3(thr_new).simd_gt(zero);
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
        store(&mut next_rows.last_pdf[base..], zero);
        store_u(&mut next_rows.rng[base..], prefix);
    }
    next.set_len(n);
    next_rows.set_len(n);
    shadow.set_len(n);
}

/// Write `n` photon rays: row i is photon `first + i` of the pass whose RNG prefixes `rows.rng`
/// already holds (the caller sets them: `hash_prefix(photon seed, photon, pass)`); `rows` gets
/// the photons' flux (per photon, before the division by the photon count), depth 0.
pub fn emit_photons(tables: &ShadeTables, n: usize, rays: &mut RayQueue, rows: &mut PathRows) {
    rays.set_len(n);
    let f = tables.features;
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let pi = Vf::splat(std::f32::consts::PI);
    for base in (0..n).step_by(LANES) {
        let m = mask_f(lane_index().simd_lt(Vu::splat((n - base) as u32)));
        let prefix = load_u(&rows.rng[base..]);
        let h0 = hash_step_lanes(prefix, Vu::splat(0));
        let l = pick_lights(tables, uniform_dim_lanes(h0, DIM_EMIT_PICK));
        let (u1, u2) = (
            uniform_dim_lanes(h0, DIM_EMIT_U),
            uniform_dim_lanes(h0, DIM_EMIT_V),
        );
        let us = uniform_dim_lanes(h0, DIM_EMIT_SIDE);
        let (d1, d2) = (
            uniform_dim_lanes(h0, DIM_EMIT_DU),
            uniform_dim_lanes(h0, DIM_EMIT_DV),
        );
        let e = sample_emission(&f, &l, m, u1, u2, us, d1, d2);
        let (o, dir) = (e.origin, e.dir);
        // Flux Le·cos / (pick · pdf_A · cos/π) = Le·π·A / pick (·2 two-sided); point and spot
        // lights: uniform directions, flux I · 4π / pick (times the spot's falloff).
        let sides = l.two_sided.select(Vf::splat(2.0), one);
        // A textured emitter's radiance at the emitted point (`textured_radiance`).
        let le = if f.textured {
            super::lights::textured_radiance(tables, &l, u1, u2, m, l.le)
        } else {
            l.le
        };
        let mut beta = le * (pi * sides / (l.pick * l.inv_area));
        if (f.point_lights || f.spot_lights) && e.point.to_bitmask() != 0 {
            beta = V3::select(
                e.point,
                l.le * (Vf::splat(4.0 * std::f32::consts::PI) * e.fall / l.pick),
                beta,
            );
        }
        let valid = e.valid & vmax3(beta).simd_gt(zero);
        rays.store_spawned(base, &o, &dir, valid, lane_index() + Vu::splat(base as u32));
        store(&mut rows.tr[base..], beta.x);
        store(&mut rows.tg[base..], beta.y);
        store(&mut rows.tb[base..], beta.z);
        store_u(&mut rows.depth[base..], Vu::splat(0));
        store(&mut rows.last_pdf[base..], zero);
        store(&mut rows.eta2[base..], one);
    }
    rays.set_len(n);
}

/// Shade photon hits: deposits (non-delta surfaces, bounce ≥ `min_bounce` (1 but in tests),
/// `bounce + 2 <= max_depth`)
/// appended to `deposits` in row order, and each photon's continuation in row i of `next`.
/// `rows.depth` counts the photon's scatterings before this hit.
#[allow(clippy::too_many_arguments)]
pub fn shade_photons(
    tables: &ShadeTables,
    params: &ShadeParams,
    rays: &RayQueue,
    hits: &HitQueue,
    rows: &PathRows,
    next: &mut RayQueue,
    next_rows: &mut PathRows,
    deposits: &mut Vec<Deposit>,
    min_bounce: u32,
    counts: &mut ShadeCounts,
) {
    let n = rays.len();
    next.set_len(n);
    next_rows.set_len(n);
    let f = tables.features;
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let no_path = Vu::splat(NO_PATH);
    let have_prims = !tables.prims.is_empty();
    // A deposit after b scatterings lights a visible point of vertex k ≥ 1 along a path of
    // k + b + 1 segments: b + 2 <= max_depth; so a photon scatters on (to b + 1) only while
    // b + 1 <= max_depth − 2.
    let md = params.max_depth;
    let deposit_max = md.saturating_sub(2);
    let scatter_max = deposit_max.min(PHOTON_MAX_BOUNCES);
    for base in (0..n).step_by(LANES) {
        let slot = load_u(&rays.path[base..]);
        let active = mask_f(slot.simd_ne(no_path))
            & mask_f(lane_index().simd_lt(Vu::splat((n - base) as u32)));
        let prim = load_u(&hits.prim[base..]);
        let hit = active & mask_f(prim.simd_ne(Vu::splat(NO_HIT)));
        if !have_prims || hit.to_bitmask() == 0 {
            store_u(&mut next.path[base..], no_path);
            continue;
        }
        let thr = V3::new(
            load(&rows.tr[base..]),
            load(&rows.tg[base..]),
            load(&rows.tb[base..]),
        );
        let depth = load_u(&rows.depth[base..]);
        let prefix = load_u(&rows.rng[base..]);
        let bounce = depth + Vu::splat(1);
        let RayLanes { o, d, .. } = rays.lanes(base);
        let t = hit.select(load(&hits.t[base..]), zero);
        let s = surfaces(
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
        let hb = hash_step_lanes(prefix, bounce);
        let (mat, _) =
            resolve_materials(tables, &s, hit, || uniform_dim_lanes(hb, DIM_BLEND), counts);
        let Facing {
            ng, ns, surface, ..
        } = facing(&mat, &f, &s, &d, hit);
        let cont = surface & !mat.is(MAT_BLACK, hit);
        let delta = mat.delta(&f, cont);
        let store_here = cont
            & !delta
            & mask_f(depth.simd_ge(Vu::splat(min_bounce)) & depth.simd_le(Vu::splat(deposit_max)));
        let mut bits = store_here.to_bitmask();
        if bits != 0 {
            let da = depth.as_array();
            let ng_in = V3::select(ng.dot(d).simd_gt(zero), -ng, ng);
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let di = arr(&d, i);
                deposits.push(Deposit {
                    p: arr(&s.p, i),
                    wi: [-di[0], -di[1], -di[2]],
                    ng: arr(&ng_in, i),
                    beta: arr(&thr, i),
                    bounce: da[i],
                });
            }
        }
        let go = cont & mask_f(depth.simd_lt(Vu::splat(scatter_max)));
        let (mut t1, mut t2) = onb(&ns);
        if s.has_tangent.to_bitmask() != 0 {
            let tt = s.tangent - ns * s.tangent.dot(ns);
            let tt = tt * (one / tt.length_squared().sqrt());
            t1 = V3::select(s.has_tangent, tt, t1);
            t2 = V3::select(s.has_tangent, ns.cross(tt), t2);
        }
        let wo_w = -d;
        let wo = V3::new(wo_w.dot(t1), wo_w.dot(t2), wo_w.dot(ns));
        let u = [
            uniform_dim_lanes(hb, DIM_BSDF_LOBE),
            uniform_dim_lanes(hb, DIM_BSDF_U),
            uniform_dim_lanes(hb, DIM_BSDF_V),
        ];
        let bs = materials::sample(&f, &mat, &tables.rough_transmittance, &wo, u, go);
        let wi = local_to_world(&bs.wi, &t1, &t2, &ns);
        let side = ng.dot(wi) * ng.dot(wo_w);
        let mut alive = go
            & bs.valid
            & bs.transmitted
                .select(side.simd_lt(zero), side.simd_gt(zero));
        // Importance transport: the kernels' radiance-mode refraction weight carries 1/η²
        // (η = bs.eta); flux does not scale on crossing.
        let mut w = bs.weight;
        if f.transmission() {
            let e2 = (alive & bs.transmitted).select(bs.eta * bs.eta, one);
            w = w * e2;
        }
        let mut thr_new = vmul(thr, w);
        // Russian roulette on the change of throughput: survive with min(1, max β'/max β).
        let q = (vmax3(thr_new) / vmax3(thr)).min(one);
        let u5 = uniform_dim_lanes(hb, DIM_RR);
        alive &= u5.simd_lt(q);
        thr_new = thr_new * (one / q);
        let big = vmax3(thr_new);
        alive &= big.simd_gt(zero) & big.simd_lt(Vf::splat(f32::INFINITY));
        let po_front = spawn_origin(&s, ng, &ng);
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
        store_u(&mut next_rows.depth[base..], bounce);
        store(&mut next_rows.last_pdf[base..], zero);
        store_u(&mut next_rows.rng[base..], prefix);
        if f.transmission() {
            store(&mut next_rows.eta2[base..], one);
        }
    }
    next.set_len(n);
    next_rows.set_len(n);
}

/// f(wo, wi) · β / `unit` of each candidate (visible point `vps[c.vp]`, photon direction
/// `c.wi` and flux `c.beta`), written to `out[i]` for `cands[i]`: the BSDF without the
/// cosine (the photon's flux already counts the projected area it arrives through).
#[allow(clippy::needless_range_loop)]
pub fn eval_deposits(
    tables: &ShadeTables,
    vps: &[VisiblePoint],
    cands: &[Candidate],
    unit: f32,
    out: &mut Vec<[f32; 3]>,
) {
    let f = tables.features;
    out.clear();
    let zero = Vf::splat(0.0);
    let inv_unit = Vf::splat(1.0 / unit);
    for chunk in cands.chunks(LANES) {
        let k = chunk.len();
        let m = mask_f(lane_index().simd_lt(Vu::splat(k as u32)));
        let mut g = [[[0.0f32; LANES]; 3]; 5];
        let mut uv = [[0.0f32; LANES]; 2];
        let mut mat = [0u32; LANES];
        for (i, c) in chunk.iter().enumerate() {
            let vp = &vps[c.vp as usize];
            for a in 0..3 {
                g[0][a][i] = vp.n[a];
                g[1][a][i] = vp.t[a];
                g[2][a][i] = vp.wo[a];
                g[3][a][i] = c.wi[a];
                g[4][a][i] = c.beta[a];
            }
            uv[0][i] = vp.uv[0];
            uv[1][i] = vp.uv[1];
            mat[i] = vp.material;
        }
        let v = |j: usize| V3::new(Vf::new(g[j][0]), Vf::new(g[j][1]), Vf::new(g[j][2]));
        let (ns, t1, wo, wi_w, beta) = (v(0), v(1), v(2), v(3), v(4));
        let t2 = ns.cross(t1);
        let wi = V3::new(wi_w.dot(t1), wi_w.dot(t2), wi_w.dot(ns));
        let material = Vu::new(mat);
        let mut mats = gather_materials(&tables.materials, material, m);
        if f.textured {
            materials::apply_textures(
                &mut mats,
                &tables.materials,
                material,
                &tables.textures,
                &tables.images,
                (Vf::new(uv[0]), Vf::new(uv[1])),
                m,
                None,
            );
        }
        let (fc, _) = materials::eval(&f, &mats, &tables.rough_transmittance, &wo, &wi, m);
        let cos = wi.z.abs();
        let ok = m & cos.simd_gt(zero);
        let scale = ok.select(inv_unit / cos, zero);
        let c = vmul(fc, beta) * scale;
        for i in 0..k {
            out.push([c.x.as_array()[i], c.y.as_array()[i], c.z.as_array()[i]]);
        }
    }
}

/// The directional albedo estimate of each visible point (`integrator::denoise`): one BSDF
/// sample's weight f·|cos θi|/pdf at `vps[i]` with random numbers `u[i]`, times the point's
/// camera-chain throughput β (so a mirror or glass chain passes its colour on), into `out[i]`
/// ([0; 3] for a pixel without a point). Its mean over samples is the hemispherical-directional
/// reflectance: ρ exactly, for every sample, on a Lambertian surface.
#[allow(clippy::needless_range_loop)]
pub fn albedo_samples(
    tables: &ShadeTables,
    vps: &[VisiblePoint],
    u: &[[f32; 3]],
    out: &mut Vec<[f32; 3]>,
) {
    let f = tables.features;
    out.clear();
    for (chunk, uc) in vps.chunks(LANES).zip(u.chunks(LANES)) {
        let k = chunk.len();
        let mut live = [0u32; LANES];
        let mut g = [[[0.0f32; LANES]; 3]; 3];
        let mut us = [[0.0f32; LANES]; 3];
        let mut uv = [[0.0f32; LANES]; 2];
        let mut mat = [0u32; LANES];
        for (i, vp) in chunk.iter().enumerate() {
            if vp.material == NO_VP {
                continue;
            }
            live[i] = 1;
            for a in 0..3 {
                g[0][a][i] = vp.n[a];
                g[1][a][i] = vp.t[a];
                g[2][a][i] = vp.wo[a];
                us[a][i] = uc[i][a];
            }
            uv[0][i] = vp.uv[0];
            uv[1][i] = vp.uv[1];
            mat[i] = vp.material;
        }
        let m = mask_f(Vu::new(live).simd_eq(Vu::splat(1)));
        let mut a = [[0.0f32; 3]; LANES];
        if m.to_bitmask() != 0 {
            let wo = V3::new(Vf::new(g[2][0]), Vf::new(g[2][1]), Vf::new(g[2][2]));
            let material = Vu::new(mat);
            let mut mats = gather_materials(&tables.materials, material, m);
            if f.textured {
                materials::apply_textures(
                    &mut mats,
                    &tables.materials,
                    material,
                    &tables.textures,
                    &tables.images,
                    (Vf::new(uv[0]), Vf::new(uv[1])),
                    m,
                    None,
                );
            }
            let bs = materials::sample(
                &f,
                &mats,
                &tables.rough_transmittance,
                &wo,
                [Vf::new(us[0]), Vf::new(us[1]), Vf::new(us[2])],
                m,
            );
            let ok = m & bs.valid;
            let w = V3::select(ok, bs.weight, V3::splat([0.0; 3]));
            for i in 0..k {
                if live[i] == 1 {
                    let b = chunk[i].beta;
                    a[i] = [
                        w.x.as_array()[i] * b[0],
                        w.y.as_array()[i] * b[1],
                        w.z.as_array()[i] * b[2],
                    ];
                }
            }
        }
        out.extend_from_slice(&a[..k]);
    }
}
