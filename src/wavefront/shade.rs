//! Stage `shade_hits`: for every (ray, hit) row, evaluate the one-sided Lambertian surface:
//! emission seen by this ray (MIS-weighted), a next-event light sample (a shadow-ray candidate
//! carrying its unoccluded contribution), and a cosine-weighted BSDF sample (the next ray, after
//! Russian roulette). Outputs are written row for row (row i of `next` and `shadow` belongs to
//! ray i); routing them into dense queues is `extend`'s job, not this stage's.
//!
//! Estimator (Veach, "Robust Monte Carlo Methods for Light Transport Simulation", 1997, ch. 9,
//! power heuristic β = 2; as Mitsuba 3's `path` integrator):
//! - emitter hit after a BSDF sample with solid-angle pdf p_b: weight p_b² / (p_b² + p_l²) with
//!   p_l = d² / (cos θ_l · A) (light sampled uniformly by area A); camera rays: weight 1;
//! - light sample: f·L_e·cos θ_s / p_l · p_l² / (p_l² + p_b²), f = ρ/π, p_b = cos θ_s / π;
//! - BSDF sample: throughput ·= f cos / p_b = ρ;
//! - Russian roulette once `rr_depth` bounces are done: survive with q = min(max(throughput),
//!   0.95), throughput /= q.
//!
//! One-sided as in Mitsuba: a ray reaching a face from its back sees black (no emission, no
//! reflection), so the path ends there.

use super::generate::rng;
use super::paths::{PathState, ShadowQueue};
use super::queue::{HitQueue, RayQueue, NO_HIT};
use crate::render::world::World;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{
    f_from_bits, i_as_u, load, load_u, mask_f, mask_u, store, store_u, to_bits, u_as_i, Vf, Vu,
    LANES,
};

/// Marks a row with nothing in it (dead path, or no shadow ray).
pub const NO_PATH: u32 = u32::MAX;

/// Random dimensions per vertex (bounce key = vertex number, 1-based).
pub const DIM_LIGHT_PICK: u32 = 0;
pub const DIM_LIGHT_U: u32 = 1;
pub const DIM_LIGHT_V: u32 = 2;
pub const DIM_BSDF_U: u32 = 3;
pub const DIM_BSDF_V: u32 = 4;
pub const DIM_RR: u32 = 5;

/// Settings the shading stage needs.
#[derive(Clone, Copy, Debug)]
pub struct ShadeParams {
    pub seed: u64,
    /// Mitsuba's max_depth (u32::MAX = unlimited): a vertex k (0-based) continues the path
    /// (light sample and BSDF sample) only if k + 1 < max_depth.
    pub max_depth: u32,
    pub rr_depth: u32,
}

/// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray Tracing
/// Gems, ch. 6, 2019): move `p` off its surface along the normal `n` (pointing to the side the
/// new ray leaves from) by a fixed number of ulps of each coordinate (scale-aware: the error of
/// a computed hit point grows with |p|), or by a small absolute step near the origin where ulps
/// vanish. Constants as in the chapter: origin 1/32, float scale 1/65536, int scale 256.
#[inline(always)]
pub fn offset_ray_origin(p: V3, n: V3) -> V3 {
    #[inline(always)]
    fn one(p: Vf, n: Vf) -> Vf {
        let of_i = (Vf::splat(256.0) * n).trunc_int();
        let neg = u_as_i(mask_u(p.simd_lt(Vf::splat(0.0))));
        // Step the bits away from zero in the direction of n: -of_i for negative p.
        let step = (neg & -of_i) | (!neg & of_i);
        let p_i = f_from_bits(i_as_u(u_as_i(to_bits(p)) + step));
        let near = p.abs().simd_lt(Vf::splat(1.0 / 32.0));
        near.select(n.mul_add(Vf::splat(1.0 / 65536.0), p), p_i)
    }
    V3::new(one(p.x, n.x), one(p.y, n.y), one(p.z, n.z))
}

/// Duff et al., "Building an Orthonormal Basis, Revisited" (JCGT 2017): two unit tangents
/// completing the unit normal `n` to a right-handed frame, branch-free.
#[inline(always)]
pub fn onb(n: V3) -> (V3, V3) {
    let one = Vf::splat(1.0);
    let sign = n.z.simd_ge(Vf::splat(0.0)).select(one, -one);
    let a = -one / (sign + n.z);
    let b = n.x * n.y * a;
    let t1 = V3::new(one + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let t2 = V3::new(b, sign + n.y * n.y * a, -n.y);
    (t1, t2)
}

/// Cosine-weighted hemisphere direction in the local frame (z = normal), by Malley's method
/// (uniform disk point by polar mapping, lifted): returns (x, y, z = cos θ); pdf = cos θ / π.
#[inline(always)]
pub fn cosine_hemisphere(u1: Vf, u2: Vf) -> V3 {
    let r = u1.sqrt();
    let (s, c) = (u2 * Vf::splat(std::f32::consts::TAU)).sin_cos();
    let z = (Vf::splat(1.0) - u1).max(Vf::splat(0.0)).sqrt();
    V3::new(r * c, r * s, z)
}

#[inline(always)]
fn gather(col: &[f32], idx: &[u32; LANES], live: u32) -> Vf {
    let mut a = [0.0f32; LANES];
    for i in 0..LANES {
        if (live >> i) & 1 == 1 {
            a[i] = col[idx[i] as usize];
        }
    }
    Vf::new(a)
}

#[inline(always)]
fn gather_u(col: &[u32], idx: &[u32; LANES], live: u32) -> Vu {
    let mut a = [0u32; LANES];
    for i in 0..LANES {
        if (live >> i) & 1 == 1 {
            a[i] = col[idx[i] as usize];
        }
    }
    Vu::new(a)
}

#[inline(always)]
fn scatter(col: &mut [f32], idx: &[u32; LANES], live: u32, v: Vf) {
    let v = v.as_array();
    for i in 0..LANES {
        if (live >> i) & 1 == 1 {
            col[idx[i] as usize] = v[i];
        }
    }
}

/// A per-triangle (or per-material) RGB table gathered for LANES primitive ids.
#[inline(always)]
fn gather3(table: &[[f32; 3]], idx: &[u32; LANES], live: u32) -> V3 {
    let (mut x, mut y, mut z) = ([0.0f32; LANES], [0.0f32; LANES], [0.0f32; LANES]);
    for i in 0..LANES {
        if (live >> i) & 1 == 1 {
            let v = table[idx[i] as usize];
            x[i] = v[0];
            y[i] = v[1];
            z[i] = v[2];
        }
    }
    V3::new(Vf::new(x), Vf::new(y), Vf::new(z))
}

/// Per-triangle shading data, flattened so that the stage gathers one table per quantity.
pub struct ShadeTables {
    pub normal: Vec<[f32; 3]>,
    pub reflectance: Vec<[f32; 3]>,
    pub emission: Vec<[f32; 3]>,
    /// Emitter triangles: corner, edges, normal, radiance (indexed like `World::emitters`).
    pub light_p0: Vec<[f32; 3]>,
    pub light_e1: Vec<[f32; 3]>,
    pub light_e2: Vec<[f32; 3]>,
    pub light_n: Vec<[f32; 3]>,
    pub light_le: Vec<[f32; 3]>,
    pub light_cdf: Vec<f32>,
    pub light_area: f32,
    pub background: [f32; 3],
}

impl ShadeTables {
    pub fn new(w: &World) -> Self {
        let per_tri = |f: &dyn Fn(u32) -> [f32; 3]| (0..w.triangles.len() as u32).map(f).collect();
        let lights = |t: &[[f32; 3]]| w.emitters.iter().map(|&e| t[e as usize]).collect();
        Self {
            normal: w.normal.clone(),
            reflectance: per_tri(&|p| w.reflectance(p)),
            emission: per_tri(&|p| w.emission(p)),
            light_p0: lights(&w.p0),
            light_e1: lights(&w.e1),
            light_e2: lights(&w.e2),
            light_n: lights(&w.normal),
            light_le: w.emitters.iter().map(|&e| w.emission(e)).collect(),
            light_cdf: w.emitter_cdf.clone(),
            light_area: w.emitter_area as f32,
            background: w.background,
        }
    }
}

fn vmax3(v: V3) -> Vf {
    v.x.max(v.y).max(v.z)
}

fn vmul(a: V3, b: V3) -> V3 {
    V3::new(a.x * b.x, a.y * b.y, a.z * b.z)
}

/// Shade every row of `rays`/`hits`: update `paths` (radiance, throughput, depth, pdf) and
/// write row i of `next` (the continuation ray, `path = NO_PATH` if the path ended) and of
/// `shadow` (a light-sample ray and its contribution, `path = NO_PATH` if none).
#[allow(clippy::too_many_arguments)]
pub fn shade_hits(
    tables: &ShadeTables,
    params: &ShadeParams,
    rays: &RayQueue,
    hits: &HitQueue,
    paths: &mut PathState,
    next: &mut RayQueue,
    shadow: &mut ShadowQueue,
) {
    let n = rays.len();
    next.resize(n);
    shadow.resize(n);
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let inv_pi = Vf::splat(std::f32::consts::FRAC_1_PI);
    let area = Vf::splat(tables.light_area);
    let have_lights = !tables.light_cdf.is_empty();
    for base in (0..n).step_by(LANES) {
        let slot_v = load_u(&rays.path[base..]);
        let slot = *slot_v.as_array();
        let active = mask_f(slot_v.simd_ne(Vu::splat(NO_PATH)));
        let live = active.to_bitmask();
        let prim_v = load_u(&hits.prim[base..]);
        let prim = *prim_v.as_array();
        let hit = active & mask_f(prim_v.simd_ne(Vu::splat(NO_HIT)));
        let hit_bits = hit.to_bitmask();

        let thr = V3::new(
            gather(&paths.tr, &slot, live),
            gather(&paths.tg, &slot, live),
            gather(&paths.tb, &slot, live),
        );
        let mut rad = V3::new(
            gather(&paths.lr, &slot, live),
            gather(&paths.lg, &slot, live),
            gather(&paths.lb, &slot, live),
        );
        let depth = gather_u(&paths.depth, &slot, live);
        let last_pdf = gather(&paths.last_pdf, &slot, live);
        let pixel = gather_u(&paths.pixel, &slot, live);
        let sample = gather_u(&paths.sample, &slot, live);
        let bounce = depth + Vu::splat(1);

        // Misses see the background (not light-sampled, so full weight).
        let miss = active & !hit;
        let bg = vmul(thr, V3::splat(tables.background));
        rad = V3::select(miss, rad + bg, rad);

        let nrm = gather3(&tables.normal, &prim, hit_bits);
        let refl = gather3(&tables.reflectance, &prim, hit_bits);
        let emis = gather3(&tables.emission, &prim, hit_bits);
        let o = V3::new(
            load(&rays.ox[base..]),
            load(&rays.oy[base..]),
            load(&rays.oz[base..]),
        );
        let d = V3::new(
            load(&rays.dx[base..]),
            load(&rays.dy[base..]),
            load(&rays.dz[base..]),
        );
        let t = hit.select(load(&hits.t[base..]), zero);
        let p = d.mul_add(t, o);
        let cos_o = -d.dot(nrm);
        let front = hit & cos_o.simd_gt(zero);

        // Emission seen by this ray, MIS-weighted against the light sample of the previous
        // vertex (t = distance: ray directions are unit length).
        let emissive = front & vmax3(emis).simd_gt(zero);
        if emissive.to_bitmask() != 0 {
            let pl = t * t / (cos_o * area);
            let pb2 = last_pdf * last_pdf;
            let w = last_pdf.simd_eq(zero).select(one, pb2 / (pb2 + pl * pl));
            rad = V3::select(emissive, vmul(thr, emis).mul_add(w, rad), rad);
        }

        let cont = if params.max_depth == u32::MAX {
            front
        } else {
            front & mask_f(bounce.simd_lt(Vu::splat(params.max_depth)))
        };
        let cont_bits = cont.to_bitmask();
        let po = offset_ray_origin(p, nrm);

        // Next-event estimation: a point on an emitter, chosen ∝ area, then uniform on it.
        let mut shadow_ok = luch_kernels::simd::mask_none();
        if have_lights && cont_bits != 0 {
            let u0 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_LIGHT_PICK);
            let u1 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_LIGHT_U);
            let u2 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_LIGHT_V);
            let mut pick = [0u32; LANES];
            for (i, (k, &u)) in pick.iter_mut().zip(u0.as_array()).enumerate() {
                if (cont_bits >> i) & 1 == 1 {
                    *k = tables
                        .light_cdf
                        .partition_point(|&c| c <= u)
                        .min(tables.light_cdf.len() - 1) as u32;
                }
            }
            let lp0 = gather3(&tables.light_p0, &pick, cont_bits);
            let le1 = gather3(&tables.light_e1, &pick, cont_bits);
            let le2 = gather3(&tables.light_e2, &pick, cont_bits);
            let ln = gather3(&tables.light_n, &pick, cont_bits);
            let le = gather3(&tables.light_le, &pick, cont_bits);
            // Uniform point on a triangle: barycentrics (1 − √u1, u2·√u1) (Osada et al. 2002).
            let su = u1.sqrt();
            let q = le1.mul_add(one - su, le2.mul_add(u2 * su, lp0));
            let w = q - p;
            let dist2 = w.length_squared();
            let inv_dist = one / dist2.sqrt();
            let wi = w * inv_dist;
            let cos_s = nrm.dot(wi);
            let cos_l = -ln.dot(wi);
            let ok = cont & cos_s.simd_gt(zero) & cos_l.simd_gt(zero) & dist2.simd_gt(zero);
            let pl = dist2 / (cos_l * area);
            let pb = cos_s * inv_pi;
            let mis = pl * pl / (pl * pl + pb * pb);
            // f · Le · cos_s / pl · mis, f = ρ/π.
            let scale = cos_s * inv_pi * mis / pl;
            let c = vmul(vmul(thr, refl), le) * scale;
            // The segment ends just in front of the light (its own offset point), so t = 1
            // is before the light's surface: anything hit in (0, 1) is a real blocker.
            let qo = offset_ray_origin(q, ln);
            let sd = qo - po;
            shadow_ok = ok & vmax3(c).simd_gt(zero);
            let sp = mask_u(shadow_ok).select(slot_v, Vu::splat(NO_PATH));
            let sr = &mut shadow.rays;
            store(&mut sr.ox[base..], po.x);
            store(&mut sr.oy[base..], po.y);
            store(&mut sr.oz[base..], po.z);
            store(&mut sr.dx[base..], sd.x);
            store(&mut sr.dy[base..], sd.y);
            store(&mut sr.dz[base..], sd.z);
            store(&mut sr.tmin[base..], zero);
            store(&mut sr.tmax[base..], shadow_ok.select(one, Vf::splat(-1.0)));
            store_u(&mut sr.path[base..], sp);
            store(&mut shadow.payload.cr[base..], c.x);
            store(&mut shadow.payload.cg[base..], c.y);
            store(&mut shadow.payload.cb[base..], c.z);
        }
        if shadow_ok.to_bitmask() == 0 {
            store_u(&mut shadow.rays.path[base..], Vu::splat(NO_PATH));
        }

        // BSDF sample (cosine-weighted), then Russian roulette.
        let u3 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_BSDF_U);
        let u4 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_BSDF_V);
        let local = cosine_hemisphere(u3, u4);
        let (t1, t2) = onb(nrm);
        let wo = t1 * local.x + t2 * local.y + nrm * local.z;
        let pdf = local.z * inv_pi;
        let mut thr_new = vmul(thr, refl);
        let mut alive = cont & local.z.simd_gt(zero);
        let rr_on = mask_f(bounce.simd_ge(Vu::splat(params.rr_depth)));
        if (rr_on & alive).to_bitmask() != 0 {
            let q = vmax3(thr_new).min(Vf::splat(0.95));
            let u5 = rng::uniform_lanes(params.seed, pixel, sample, bounce, DIM_RR);
            alive &= !rr_on | u5.simd_lt(q);
            let inv_q = rr_on.select(one / q, one);
            thr_new = thr_new * inv_q;
        }
        alive &= vmax3(thr_new).simd_gt(zero);
        let next_path = mask_u(alive).select(slot_v, Vu::splat(NO_PATH));
        store(&mut next.ox[base..], po.x);
        store(&mut next.oy[base..], po.y);
        store(&mut next.oz[base..], po.z);
        store(&mut next.dx[base..], wo.x);
        store(&mut next.dy[base..], wo.y);
        store(&mut next.dz[base..], wo.z);
        store(&mut next.tmin[base..], zero);
        store(
            &mut next.tmax[base..],
            alive.select(Vf::splat(f32::INFINITY), Vf::splat(-1.0)),
        );
        store_u(&mut next.path[base..], next_path);

        // Path state: radiance for every live row; the rest only where the path goes on.
        scatter(&mut paths.lr, &slot, live, rad.x);
        scatter(&mut paths.lg, &slot, live, rad.y);
        scatter(&mut paths.lb, &slot, live, rad.z);
        let ab = alive.to_bitmask();
        scatter(&mut paths.tr, &slot, ab, thr_new.x);
        scatter(&mut paths.tg, &slot, ab, thr_new.y);
        scatter(&mut paths.tb, &slot, ab, thr_new.z);
        scatter(&mut paths.last_pdf, &slot, ab, pdf);
        let b = bounce.as_array();
        for i in 0..LANES {
            if (ab >> i) & 1 == 1 {
                paths.depth[slot[i] as usize] = b[i];
            }
        }
    }
    next.resize(n);
    shadow.resize(n);
}
