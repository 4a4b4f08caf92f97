//! Stage `intersect_closest`: the closest hit of every ray in a queue.
//!
//! The stages talk to geometry through [`Tracer`], so the wave loop does not care whether a
//! BVH or a brute-force loop answers. [`TriangleSoup`] is the brute-force answer: LANES rays
//! against one triangle at a time, every triangle. For the 36-triangle Cornell box that is
//! competitive with a tree; it is also the oracle a BVH can be checked against.

use super::queue::{HitQueue, RayQueue, NO_HIT};
use crate::accel::{BuildOptions, Bvh, Traversal, TriTest};
use crate::render::world::World;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{load, mask_f, mask_u, store, store_u, Vb, Vf, Vu, LANES};

/// Closest-hit and any-hit queries over a whole queue.
pub trait Tracer: Sync {
    /// For each ray row `0..rays.len()`: the closest hit with t in (tmin, tmax), or a miss
    /// (t = +inf, prim = NO_HIT). `hits` is resized to the ray count.
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue);
    /// For each ray row: `occluded[i] = 1` if anything lies at t in (tmin, tmax), else 0.
    /// `occluded` must hold at least the padded ray count.
    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]);
}

/// The verb the wave loop calls.
pub fn intersect_closest(tracer: &dyn Tracer, rays: &RayQueue, hits: &mut HitQueue) {
    tracer.intersect_closest(rays, hits);
}

/// All triangles, each tested against LANES rays at once.
pub struct TriangleSoup {
    p0: Vec<[f32; 3]>,
    e1: Vec<[f32; 3]>,
    e2: Vec<[f32; 3]>,
}

impl TriangleSoup {
    pub fn new(world: &World) -> Self {
        Self {
            p0: world.p0.clone(),
            e1: world.e1.clone(),
            e2: world.e2.clone(),
        }
    }

    fn rays_at(rays: &RayQueue, base: usize) -> (V3, V3, Vf, Vf) {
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
        (o, d, load(&rays.tmin[base..]), load(&rays.tmax[base..]))
    }
}

/// Slack on the barycentric edge tests: a ray through the shared edge of two triangles must
/// hit at least one of them (plain Möller–Trumbore rounds u, v and 1-u-v independently per
/// triangle, so a ray can slip through a closed mesh). 2^-20 of the edge length is far below
/// a pixel's footprint and far above the few-ulp rounding of u and v.
const EDGE_SLACK: f32 = 1.0 / 1_048_576.0;

/// Möller & Trumbore, "Fast, Minimum Storage Ray/Triangle Intersection" (JGT 1997), for LANES
/// rays against one triangle (p0, e1, e2) broadcast to all lanes. Changed: the edge tests are
/// widened by `EDGE_SLACK` (see above); returns (hit mask, t, u, v); two-sided (the caller
/// decides what a back face means). Inactive or degenerate lanes (det = 0, NaN) report no hit
/// because every comparison with NaN is false.
#[inline(always)]
fn moller_trumbore(o: V3, d: V3, p0: V3, e1: V3, e2: V3, tmin: Vf, tmax: Vf) -> (Vb, Vf, Vf, Vf) {
    let pvec = d.cross(e2);
    let det = e1.dot(pvec);
    let inv = Vf::splat(1.0) / det;
    let tvec = o - p0;
    let u = tvec.dot(pvec) * inv;
    let qvec = tvec.cross(e1);
    let v = d.dot(qvec) * inv;
    let t = e2.dot(qvec) * inv;
    let lo = Vf::splat(-EDGE_SLACK);
    let hi = Vf::splat(1.0 + EDGE_SLACK);
    let m = u.simd_ge(lo) & v.simd_ge(lo) & (u + v).simd_le(hi) & t.simd_gt(tmin) & t.simd_lt(tmax);
    (m, t, u, v)
}

impl Tracer for TriangleSoup {
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue) {
        let n = rays.len();
        hits.resize(n);
        for base in (0..n).step_by(LANES) {
            let (o, d, tmin, mut tmax) = Self::rays_at(rays, base);
            let mut prim = Vu::splat(NO_HIT);
            let (mut bu, mut bv) = (Vf::splat(0.0), Vf::splat(0.0));
            for k in 0..self.p0.len() {
                let (m, t, u, v) = moller_trumbore(
                    o,
                    d,
                    V3::splat(self.p0[k]),
                    V3::splat(self.e1[k]),
                    V3::splat(self.e2[k]),
                    tmin,
                    tmax,
                );
                if m.to_bitmask() == 0 {
                    continue;
                }
                // Shrinking tmax keeps only closer hits for the following triangles.
                tmax = m.select(t, tmax);
                bu = m.select(u, bu);
                bv = m.select(v, bv);
                prim = mask_u(m).select(Vu::splat(k as u32), prim);
            }
            let hit = mask_f(prim.simd_ne(Vu::splat(NO_HIT)));
            store(
                &mut hits.t[base..],
                hit.select(tmax, Vf::splat(f32::INFINITY)),
            );
            store_u(&mut hits.prim[base..], prim);
            store(&mut hits.u[base..], bu);
            store(&mut hits.v[base..], bv);
        }
        // The last group wrote padding rows: make them inert misses again.
        hits.resize(n);
    }

    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]) {
        let n = rays.len();
        for base in (0..n).step_by(LANES) {
            let (o, d, tmin, tmax) = Self::rays_at(rays, base);
            let mut occ = luch_kernels::simd::mask_none();
            let all = luch_kernels::simd::mask_first(n - base);
            for k in 0..self.p0.len() {
                let (m, _, _, _) = moller_trumbore(
                    o,
                    d,
                    V3::splat(self.p0[k]),
                    V3::splat(self.e1[k]),
                    V3::splat(self.e2[k]),
                    tmin,
                    tmax,
                );
                occ |= m;
                // Any-hit: stop once every live ray is blocked.
                if (occ & all).to_bitmask() == all.to_bitmask() {
                    break;
                }
            }
            let bits = occ.to_bitmask();
            for (i, o) in occluded[base..base + LANES].iter_mut().enumerate() {
                *o = ((bits >> i) & 1) as u8;
            }
        }
    }
}

/// The project's wide BVH (`crate::accel`) as a [`Tracer`]: `Auto` traversal (packet for
/// coherent LANES groups such as camera rays, single-ray otherwise, decided per group).
pub struct BvhTracer {
    pub bvh: Bvh,
    pub traversal: Traversal,
}

impl BvhTracer {
    /// Build over all triangles of the world (they were validated non-degenerate).
    pub fn new(world: &World, test: TriTest) -> Self {
        let opts = BuildOptions {
            tri_test: test,
            ..BuildOptions::default()
        };
        let (bvh, _) = Bvh::build(&world.positions, &world.triangles, |_| true, &opts);
        Self {
            bvh,
            traversal: Traversal::Auto,
        }
    }
}

impl Tracer for BvhTracer {
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue) {
        self.bvh.intersect(rays, hits, self.traversal);
    }

    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]) {
        self.bvh.occluded(rays, occluded, self.traversal);
    }
}
