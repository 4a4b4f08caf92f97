//! The work-item queues, declared once with `soa!`.

use crate::soa;
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::simd::{load, mask_u, store, store_u, Vb, Vf, Vu};

soa! {
    /// Rays to trace: origin, direction, the open interval (tmin, tmax), and the path (or
    /// pixel, or input row) each ray belongs to. Padding rays have an empty interval.
    pub struct RayQueue {
        pub ox: f32 = 0.0,
        pub oy: f32 = 0.0,
        pub oz: f32 = 0.0,
        pub dx: f32 = 0.0,
        pub dy: f32 = 0.0,
        pub dz: f32 = 1.0,
        pub tmin: f32 = 0.0,
        pub tmax: f32 = -1.0,
        pub path: u32 = u32::MAX,
    }
}

soa! {
    /// Closest hits: distance (+inf on miss), primitive (u32::MAX on miss), barycentrics.
    pub struct HitQueue {
        pub t: f32 = f32::INFINITY,
        pub prim: u32 = u32::MAX,
        pub u: f32 = 0.0,
        pub v: f32 = 0.0,
    }
}

/// The primitive id that marks a miss.
pub const NO_HIT: u32 = u32::MAX;

impl RayQueue {
    /// The LANES rays starting at `base` as lanes (origin, direction, interval). `base` is a
    /// multiple of LANES: columns are padded to a multiple of LANES, so the load stays in
    /// bounds, and padding rows are inert (empty interval).
    #[inline(always)]
    pub fn lanes(&self, base: usize) -> RayLanes {
        RayLanes {
            o: V3::new(
                load(&self.ox[base..]),
                load(&self.oy[base..]),
                load(&self.oz[base..]),
            ),
            d: V3::new(
                load(&self.dx[base..]),
                load(&self.dy[base..]),
                load(&self.dz[base..]),
            ),
            tmin: load(&self.tmin[base..]),
            tmax: load(&self.tmax[base..]),
        }
    }

    /// Write LANES rays at rows `base..base + LANES` (the inverse of [`Self::lanes`]): origins,
    /// directions, intervals and path slots. `base` is a multiple of LANES and the queue
    /// already holds those rows.
    #[inline(always)]
    pub fn store_lanes(&mut self, base: usize, o: &V3, d: &V3, tmin: Vf, tmax: Vf, path: Vu) {
        store(&mut self.ox[base..], o.x);
        store(&mut self.oy[base..], o.y);
        store(&mut self.oz[base..], o.z);
        store(&mut self.dx[base..], d.x);
        store(&mut self.dy[base..], d.y);
        store(&mut self.dz[base..], d.z);
        store(&mut self.tmin[base..], tmin);
        store(&mut self.tmax[base..], tmax);
        store_u(&mut self.path[base..], path);
    }

    /// [`Self::store_lanes`] for rays leaving a surface or a light: (0, ∞) and path `path`
    /// on the lanes of `live`, inert rows (empty interval, path `u32::MAX`) elsewhere.
    #[inline(always)]
    pub fn store_spawned(&mut self, base: usize, o: &V3, d: &V3, live: Vb, path: Vu) {
        self.store_lanes(
            base,
            o,
            d,
            Vf::splat(0.0),
            live.select(Vf::splat(f32::INFINITY), Vf::splat(-1.0)),
            mask_u(live).select(path, Vu::splat(u32::MAX)),
        );
    }

    /// Append one ray (grows the queue by one; padding kept inert).
    pub fn push(&mut self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32, path: u32) {
        let i = self.len();
        self.resize(i + 1);
        self.ox[i] = o[0];
        self.oy[i] = o[1];
        self.oz[i] = o[2];
        self.dx[i] = d[0];
        self.dy[i] = d[1];
        self.dz[i] = d[2];
        self.tmin[i] = tmin;
        self.tmax[i] = tmax;
        self.path[i] = path;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use luch_kernels::simd::LANES;

    #[test]
    fn columns_are_aligned_padded_and_inert() {
        let mut q = RayQueue::with_capacity(3);
        for i in 0..3 {
            q.push([i as f32, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0, 10.0, i);
        }
        assert_eq!(q.len(), 3);
        assert_eq!(q.ox.len(), LANES);
        assert_eq!(q.ox.as_ptr() as usize % 64, 0);
        assert_eq!(q.path.as_ptr() as usize % 64, 0);
        assert_eq!(&q.ox[..3], &[0.0, 1.0, 2.0]);
        assert!(q.tmax[3..].iter().all(|&t| t == -1.0));
        assert!(q.path[3..].iter().all(|&p| p == u32::MAX));
        q.resize(LANES + 1);
        assert_eq!(q.ox.len(), 2 * LANES);
        // Old padding became live and was refilled with inert values.
        assert_eq!(q.tmax[3], -1.0);
        assert_eq!(q.ox[2], 2.0);
        q.clear();
        assert!(q.is_empty());
    }
}
