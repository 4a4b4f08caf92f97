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

use super::paths::{PathRows, PathState, ShadowQueue};
use super::queue::{HitQueue, RayQueue, NO_HIT};
use crate::render::world::World;
use luch_kernels::lanes::V3;
use luch_kernels::rng::{hash_step_lanes, uniform_dim_lanes};
use luch_kernels::sampling::{cosine_hemisphere, local_to_world, onb};
use luch_kernels::simd::{
    f_from_bits, i_as_u, lane_index, load, load_u, mask_f, mask_none, mask_u, store, store_u,
    to_bits, u_as_i, Vb, Vf, Vu, LANES,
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
    /// The RNG seed word (`generate::seed_word` of the CLI seed).
    pub seed: u32,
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

/// What shading needs of one triangle, in one record so that a lane's lookup is one cache line.
#[derive(Clone, Copy, Debug, Default)]
pub struct Surface {
    /// Unit geometric normal (the front side).
    pub normal: [f32; 3],
    pub reflectance: [f32; 3],
    pub emission: [f32; 3],
}

/// One emitter triangle for light sampling: corner, edges, unit normal, radiance.
#[derive(Clone, Copy, Debug, Default)]
pub struct Light {
    pub p0: [f32; 3],
    pub e1: [f32; 3],
    pub e2: [f32; 3],
    pub n: [f32; 3],
    pub le: [f32; 3],
}

/// Up to this many emitters, a lane's light is chosen by LANES-wide compares and selects over
/// all of them (no per-lane lookups); past it, by a per-lane binary search and lookup.
pub const SELECT_LIGHTS: usize = 8;

/// Per-triangle shading data and the light-sampling tables.
pub struct ShadeTables {
    pub surface: Vec<Surface>,
    /// Emitter triangles (indexed like `World::emitters`) and the cumulative area fractions.
    pub lights: Vec<Light>,
    pub light_cdf: Vec<f32>,
    pub light_area: f32,
    pub background: [f32; 3],
}

impl ShadeTables {
    pub fn new(w: &World) -> Self {
        let surface = (0..w.triangles.len())
            .map(|p| Surface {
                normal: w.normal[p],
                reflectance: w.reflectance(p as u32),
                emission: w.emission(p as u32),
            })
            .collect();
        let lights = w
            .emitters
            .iter()
            .map(|&e| {
                let e = e as usize;
                Light {
                    p0: w.p0[e],
                    e1: w.e1[e],
                    e2: w.e2[e],
                    n: w.normal[e],
                    le: w.emission(e as u32),
                }
            })
            .collect();
        Self {
            surface,
            lights,
            light_cdf: w.emitter_cdf.clone(),
            light_area: w.emitter_area as f32,
            background: w.background,
        }
    }
}

/// The surfaces of LANES primitive ids (lanes with `prim` = NO_HIT read surface 0; callers mask
/// them out). Branch-free per lane: the loop is unrolled into plain loads.
#[inline(always)]
fn surfaces(table: &[Surface], prim: Vu, hit: Vb) -> (V3, V3, V3) {
    let idx = mask_u(hit).select(prim, Vu::splat(0));
    let idx = idx.as_array();
    let mut a = [[0.0f32; LANES]; 9];
    for (i, &k) in idx.iter().enumerate() {
        let s = &table[k as usize];
        for c in 0..3 {
            a[c][i] = s.normal[c];
            a[3 + c][i] = s.reflectance[c];
            a[6 + c][i] = s.emission[c];
        }
    }
    let v = |c: usize| V3::new(Vf::new(a[c]), Vf::new(a[c + 1]), Vf::new(a[c + 2]));
    (v(0), v(3), v(6))
}

/// The light each lane picks with `u` (probability ∝ area: the number of cdf entries <= u,
/// at most len - 1, as `World::pick_emitter`), as its (p0, e1, e2, n, le).
#[inline(always)]
fn pick_lights(t: &ShadeTables, u: Vf) -> [V3; 5] {
    let get = |l: &Light| [l.p0, l.e1, l.e2, l.n, l.le].map(V3::splat);
    let nl = t.lights.len();
    if nl <= SELECT_LIGHTS {
        let mut pick = Vu::splat(0);
        for &c in &t.light_cdf[..nl - 1] {
            pick += mask_u(Vf::splat(c).simd_le(u)) & Vu::splat(1);
        }
        let mut out = get(&t.lights[0]);
        for (k, l) in t.lights.iter().enumerate().skip(1) {
            let m = mask_f(pick.simd_eq(Vu::splat(k as u32)));
            let v = get(l);
            for (o, v) in out.iter_mut().zip(v) {
                *o = V3::select(m, v, *o);
            }
        }
        out
    } else {
        let mut a = [[0.0f32; LANES]; 15];
        for (i, &ui) in u.as_array().iter().enumerate() {
            let k = t.light_cdf.partition_point(|&c| c <= ui).min(nl - 1);
            let l = &t.lights[k];
            for (j, v) in [l.p0, l.e1, l.e2, l.n, l.le].iter().enumerate() {
                for c in 0..3 {
                    a[3 * j + c][i] = v[c];
                }
            }
        }
        core::array::from_fn(|j| {
            V3::new(
                Vf::new(a[3 * j]),
                Vf::new(a[3 * j + 1]),
                Vf::new(a[3 * j + 2]),
            )
        })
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

fn vmax3(v: V3) -> Vf {
    v.x.max(v.y).max(v.z)
}

fn vmul(a: V3, b: V3) -> V3 {
    V3::new(a.x * b.x, a.y * b.y, a.z * b.z)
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
    } = io;
    let n = rays.len();
    next.set_len(n);
    next_rows.set_len(n);
    shadow.set_len(n);
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let inv_pi = Vf::splat(std::f32::consts::FRAC_1_PI);
    let area = Vf::splat(tables.light_area);
    let have_lights = !tables.lights.is_empty();
    let have_surfaces = !tables.surface.is_empty();
    let background = V3::splat(tables.background);
    let have_background = tables.background.iter().any(|&c| c != 0.0);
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

        // Misses see the background (not light-sampled, so full weight).
        let miss = active & !hit;
        if have_background && miss.to_bitmask() != 0 {
            add_radiance(paths, slot, miss, vmul(thr, background));
        }

        let (nrm, refl, emis) = if have_surfaces {
            surfaces(&tables.surface, prim, hit)
        } else {
            (
                V3::splat([0.0; 3]),
                V3::splat([0.0; 3]),
                V3::splat([0.0; 3]),
            )
        };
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
            add_radiance(paths, slot, emissive, vmul(thr, emis) * w);
        }

        let cont = if params.max_depth == u32::MAX {
            front
        } else {
            front & mask_f(bounce.simd_lt(Vu::splat(params.max_depth)))
        };
        let po = offset_ray_origin(p, nrm);
        // The bounce word of the key, hashed once for all of this vertex's dimensions.
        let hb = hash_step_lanes(prefix, bounce);

        // Next-event estimation: a point on an emitter, chosen ∝ area, then uniform on it.
        let mut shadow_ok = mask_none();
        if have_lights && cont.to_bitmask() != 0 {
            let u0 = uniform_dim_lanes(hb, DIM_LIGHT_PICK);
            let u1 = uniform_dim_lanes(hb, DIM_LIGHT_U);
            let u2 = uniform_dim_lanes(hb, DIM_LIGHT_V);
            let [lp0, le1, le2, ln, le] = pick_lights(tables, u0);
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
            let sp = mask_u(shadow_ok).select(slot, no_path);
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
            store_u(&mut shadow.rays.path[base..], no_path);
        }

        // BSDF sample (cosine-weighted), then Russian roulette.
        let u3 = uniform_dim_lanes(hb, DIM_BSDF_U);
        let u4 = uniform_dim_lanes(hb, DIM_BSDF_V);
        let (local, pdf) = cosine_hemisphere(u3, u4);
        let (t1, t2) = onb(&nrm);
        let wo = local_to_world(&local, &t1, &t2, &nrm);
        let mut thr_new = vmul(thr, refl);
        let mut alive = cont & local.z.simd_gt(zero);
        let rr_on = mask_f(bounce.simd_ge(Vu::splat(params.rr_depth)));
        if (rr_on & alive).to_bitmask() != 0 {
            let q = vmax3(thr_new).min(Vf::splat(0.95));
            let u5 = uniform_dim_lanes(hb, DIM_RR);
            alive &= !rr_on | u5.simd_lt(q);
            let inv_q = rr_on.select(one / q, one);
            thr_new = thr_new * inv_q;
        }
        alive &= vmax3(thr_new).simd_gt(zero);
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
        store_u(&mut next.path[base..], mask_u(alive).select(slot, no_path));
        store(&mut next_rows.tr[base..], thr_new.x);
        store(&mut next_rows.tg[base..], thr_new.y);
        store(&mut next_rows.tb[base..], thr_new.z);
        store_u(&mut next_rows.depth[base..], bounce);
        store(&mut next_rows.last_pdf[base..], pdf);
        store_u(&mut next_rows.rng[base..], prefix);
    }
    next.set_len(n);
    next_rows.set_len(n);
    shadow.set_len(n);
}
