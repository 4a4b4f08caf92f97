//! [`TriangleSoup`], the brute-force ray-query engine: LANES rays against one triangle at a
//! time, every triangle. For the 36-triangle Cornell box that is competitive with a tree
//! (`super::tracer::SOUP_MAX_TRIANGLES`); it is also the oracle a BVH can be checked against.

use super::tracer::Tracer;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::world::World;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{load, mask_f, mask_u, store, store_u, Vb, Vf, Vu, LANES};

/// All triangles, each tested against LANES rays at once.
pub struct TriangleSoup {
    /// Per triangle, in one record (one bounds check, one cache line per test): corner, edges,
    /// and n = e1 × e2 (hoisted out of the per-ray work).
    tris: Vec<[[f32; 3]; 4]>,
}

impl TriangleSoup {
    pub fn new(world: &World) -> Self {
        let tris = (0..world.p0.len())
            .map(|k| {
                let (a, b) = (world.e1[k], world.e2[k]);
                let n = [
                    a[1] * b[2] - a[2] * b[1],
                    a[2] * b[0] - a[0] * b[2],
                    a[0] * b[1] - a[1] * b[0],
                ];
                [world.p0[k], a, b, n]
            })
            .collect();
        Self { tris }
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

    #[inline(always)]
    fn tri(t: &[[f32; 3]; 4]) -> Tri {
        Tri {
            p0: V3::splat(t[0]),
            e1: V3::splat(t[1]),
            e2: V3::splat(t[2]),
            n: V3::splat(t[3]),
        }
    }
}

/// Slack on the barycentric edge tests: a ray through the shared edge of two triangles must
/// hit at least one of them (plain Möller–Trumbore rounds u, v and 1-u-v independently per
/// triangle, so a ray can slip through a closed mesh). 2^-20 of the edge length is far below
/// a pixel's footprint and far above the few-ulp rounding of u and v.
const EDGE_SLACK: f32 = 1.0 / 1_048_576.0;

/// One triangle broadcast to every lane, with its n = e1 × e2.
#[derive(Clone, Copy)]
struct Tri {
    p0: V3,
    e1: V3,
    e2: V3,
    n: V3,
}

/// The unnormalised result of [`mt_deferred`]: t = tt/det, u = uu/det, v = vv/det.
#[derive(Clone, Copy)]
struct Cramer {
    mask: Vb,
    tt: Vf,
    uu: Vf,
    vv: Vf,
    det: Vf,
}

/// Möller & Trumbore, "Fast, Minimum Storage Ray/Triangle Intersection" (JGT 1997), LANES rays
/// against one triangle, arranged as `luch_kernels::triangle`'s lane kernel (Cramer's rule
/// around n = e1 × e2 and k = (p0 − o) × d, so det = d·n is exactly 0 for degenerate
/// triangles; range tests on the unnormalised U, V with det's sign flipped in, exact).
/// Changed from that kernel, for the brute-force loop where most ray/triangle pairs miss:
/// n is precomputed per triangle; the t-interval test is also done unnormalised
/// (tmin·|det| < T·sign(det) < tmax·|det|), so NO division happens here — the caller divides
/// only for lanes that hit (a division costs as much as a third of the test on AVX-512); and
/// the edge tests are widened by `EDGE_SLACK` (see above). Two-sided (the caller decides what
/// a back face means). Lanes with det = 0 or NaN anywhere miss (|det| > 0 and every compare
/// with NaN is false).
#[inline(always)]
fn mt_deferred(o: V3, d: V3, tri: &Tri, tmin: Vf, tmax: Vf) -> Cramer {
    let det = d.dot(tri.n);
    let a = tri.p0 - o;
    let k = a.cross(d);
    let uu = tri.e2.dot(k);
    let vv = -tri.e1.dot(k);
    let tt = a.dot(tri.n);
    let sgn = det & Vf::splat(-0.0);
    let (us, vs, ts) = (uu ^ sgn, vv ^ sgn, tt ^ sgn);
    let ad = det.abs();
    let lo = Vf::splat(-EDGE_SLACK) * ad;
    let hi = Vf::splat(1.0 + EDGE_SLACK) * ad;
    let mask = us.simd_ge(lo)
        & vs.simd_ge(lo)
        & (us + vs).simd_le(hi)
        & ad.simd_gt(Vf::splat(0.0))
        & ts.simd_gt(tmin * ad)
        & ts.simd_lt(tmax * ad);
    Cramer {
        mask,
        tt,
        uu,
        vv,
        det,
    }
}

impl Tracer for TriangleSoup {
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue) {
        let n = rays.len();
        hits.set_len(n);
        let one = Vf::splat(1.0);
        for base in (0..n).step_by(LANES) {
            let (o, d, tmin, mut tmax) = Self::rays_at(rays, base);
            let mut prim = Vu::splat(NO_HIT);
            // The closest hit's unnormalised barycentrics and det: divided once at the end.
            let (mut bu, mut bv, mut bdet) = (Vf::splat(0.0), Vf::splat(0.0), one);
            for (k, tri) in self.tris.iter().enumerate() {
                let c = mt_deferred(o, d, &Self::tri(tri), tmin, tmax);
                if c.mask.to_bitmask() == 0 {
                    continue;
                }
                // Shrinking tmax keeps only closer hits for the following triangles.
                let m = c.mask;
                tmax = m.select(c.tt / c.det, tmax);
                bu = m.select(c.uu, bu);
                bv = m.select(c.vv, bv);
                bdet = m.select(c.det, bdet);
                prim = mask_u(m).select(Vu::splat(k as u32), prim);
            }
            let hit = mask_f(prim.simd_ne(Vu::splat(NO_HIT)));
            let inv = one / bdet;
            store(
                &mut hits.t[base..],
                hit.select(tmax, Vf::splat(f32::INFINITY)),
            );
            store_u(&mut hits.prim[base..], prim);
            store(&mut hits.u[base..], bu * inv);
            store(&mut hits.v[base..], bv * inv);
        }
        // The last group wrote padding rows: make them inert misses again.
        hits.set_len(n);
    }

    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]) {
        let n = rays.len();
        for base in (0..n).step_by(LANES) {
            let (o, d, tmin, tmax) = Self::rays_at(rays, base);
            let mut occ = luch_kernels::simd::mask_none();
            let all = luch_kernels::simd::mask_first(n - base).to_bitmask();
            for tri in &self.tris {
                occ |= mt_deferred(o, d, &Self::tri(tri), tmin, tmax).mask;
                // Any-hit: stop once every live ray is blocked.
                if occ.to_bitmask() & all == all {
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
