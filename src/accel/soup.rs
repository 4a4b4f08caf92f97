//! [`TriangleSoup`], the brute-force ray-query engine: LANES rays against one triangle at a
//! time, every triangle. For the 36-triangle Cornell box that is competitive with a tree
//! (`super::tracer::SOUP_MAX_TRIANGLES`); it is also the oracle a BVH can be checked against.
//! The ray/triangle test is `luch_kernels::triangle::mt_deferred` (the division deferred to
//! the lanes that hit). A few analytic shapes (the glass scene's two spheres) are tested the
//! same way after the triangles, each against LANES rays with the BVH leaves' kernel
//! (`AnalyticSet::hit_packet`), ids `triangles + k` as in the BVH.

use super::alpha::AlphaMasks;
use super::analytic::AnalyticSet;
use super::tracer::Tracer;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::compiled::CompiledScene;
use luch_kernels::lanes::RayLanes;
use luch_kernels::simd::{
    mask_all, mask_f, mask_first, mask_none, mask_u, store, store_u, u_as_i, Vb, Vf, Vu, LANES,
};
use luch_kernels::triangle::{mt_deferred, mt_deferred_record, MtDeferred, MtRecord, MtTri};

/// All triangles, each tested against LANES rays at once.
pub struct TriangleSoup {
    /// Per triangle, the kernel's record: corner, edges, and n = e1 × e2 (hoisted out of the
    /// per-ray work).
    tris: Vec<MtRecord>,
    /// The analytic shapes tested after the triangles (empty: triangles only).
    analytic: AnalyticSet,
    /// The scene's alpha masks (None: the plain loops run).
    alpha: Option<AlphaMasks>,
}

impl TriangleSoup {
    /// The world's triangles only (its analytic shapes, if any, are not traced; nor its
    /// alpha masks: see `with_masks`).
    pub fn new(world: &CompiledScene) -> Self {
        let tris = (0..world.p0.len())
            .map(|k| mt_deferred_record(world.p0[k], world.e1[k], world.e2[k]))
            .collect();
        Self {
            tris,
            analytic: AnalyticSet::new(),
            alpha: None,
        }
    }

    /// The world's triangles and analytic shapes.
    pub fn with_analytic(world: &CompiledScene) -> crate::Result<Self> {
        Ok(Self {
            analytic: super::tracer::analytic_set(world)?,
            ..Self::new(world)
        })
    }

    /// This soup with the world's alpha masks, if it has any (an error for a masked
    /// analytic shape).
    pub fn with_masks(self, world: &CompiledScene) -> crate::Result<Self> {
        Ok(Self {
            alpha: AlphaMasks::from_world(world)?,
            ..self
        })
    }

    /// The alpha test of triangle k's hits `c` (all lanes kept when `M` is false).
    #[inline(always)]
    fn alpha_test<const M: bool>(&self, r: &RayLanes, k: usize, c: &MtDeferred) -> Vb {
        match (M, &self.alpha) {
            (true, Some(a)) => a.filter_lanes(r, k as u32, c.uu / c.det, c.vv / c.det, c.mask),
            _ => c.mask,
        }
    }
}

impl Tracer for TriangleSoup {
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue) {
        if self.alpha.is_some() {
            self.closest_t::<true>(rays, hits)
        } else {
            self.closest_t::<false>(rays, hits)
        }
    }

    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]) {
        if self.alpha.is_some() {
            self.occluded_t::<true>(rays, occluded)
        } else {
            self.occluded_t::<false>(rays, occluded)
        }
    }
}

impl TriangleSoup {
    fn closest_t<const M: bool>(&self, rays: &RayQueue, hits: &mut HitQueue) {
        let n = rays.len();
        hits.set_len(n);
        let one = Vf::splat(1.0);
        for base in (0..n).step_by(LANES) {
            let mut r = rays.lanes(base);
            let mut prim = Vu::splat(NO_HIT);
            // The closest hit's unnormalised barycentrics and det: divided once at the end.
            let (mut bu, mut bv, mut bdet) = (Vf::splat(0.0), Vf::splat(0.0), one);
            for (k, tri) in self.tris.iter().enumerate() {
                let c = mt_deferred(&r, &MtTri::splat(tri), mask_all());
                if c.mask.to_bitmask() == 0 {
                    continue;
                }
                let m = self.alpha_test::<M>(&r, k, &c);
                if M && m.to_bitmask() == 0 {
                    continue;
                }
                // Shrinking tmax keeps only closer hits for the following triangles.
                r.tmax = m.select(c.tt / c.det, r.tmax);
                bu = m.select(c.uu, bu);
                bv = m.select(c.vv, bv);
                bdet = m.select(c.det, bdet);
                prim = mask_u(m).select(Vu::splat(k as u32), prim);
            }
            let inv = one / bdet;
            let (mut u, mut v) = (bu * inv, bv * inv);
            // Analytic shapes after the triangles: the kernels report only hits nearer than
            // tmax (the closest triangle so far), as in the BVH's leaves.
            let live = mask_first(n - base);
            for k in 0..self.analytic.len() as u32 {
                let h = self.analytic.hit_packet(k, &r, live);
                let m = h.mask & live;
                if m.to_bitmask() == 0 {
                    continue;
                }
                r.tmax = m.select(h.t, r.tmax);
                prim = mask_u(m).select(Vu::splat(self.tris.len() as u32 + k), prim);
                u = m.select(u_as_i(h.part).round_float(), u);
                v = m.select(Vf::splat(0.0), v);
            }
            let hit = mask_f(prim.simd_ne(Vu::splat(NO_HIT)));
            store(
                &mut hits.t[base..],
                hit.select(r.tmax, Vf::splat(f32::INFINITY)),
            );
            store_u(&mut hits.prim[base..], prim);
            store(&mut hits.u[base..], u);
            store(&mut hits.v[base..], v);
        }
        // The last group wrote padding rows: make them inert misses again.
        hits.set_len(n);
    }

    fn occluded_t<const M: bool>(&self, rays: &RayQueue, occluded: &mut [u8]) {
        let n = rays.len();
        for base in (0..n).step_by(LANES) {
            let r = rays.lanes(base);
            let mut occ = mask_none();
            let all = mask_first(n - base).to_bitmask();
            for (k, tri) in self.tris.iter().enumerate() {
                let c = mt_deferred(&r, &MtTri::splat(tri), mask_all());
                occ |= if M && c.mask.to_bitmask() != 0 {
                    self.alpha_test::<M>(&r, k, &c)
                } else {
                    c.mask
                };
                // Any-hit: stop once every live ray is blocked.
                if occ.to_bitmask() & all == all {
                    break;
                }
            }
            for k in 0..self.analytic.len() as u32 {
                let open = all & !occ.to_bitmask();
                if open == 0 {
                    break;
                }
                let live = mask_first(n - base) & !occ;
                occ |= self.analytic.hit_packet(k, &r, live).mask & live;
            }
            let bits = occ.to_bitmask();
            for (i, o) in occluded[base..base + LANES].iter_mut().enumerate() {
                *o = ((bits >> i) & 1) as u8;
            }
        }
    }
}
