//! A pinhole camera that frames a bounding box, and primary rays generated in screen tiles of
//! LANES pixels (so each LANES group of the queue is one compact tile: coherent for packets).

use crate::ray::queue::RayQueue;
use glam::Vec3;
use luch_kernels::simd::LANES;

/// Tile shape (width, height) with width × height = LANES: 4 × 4 at 16 lanes, 4 × 2 at 8.
pub fn tile_shape() -> (u32, u32) {
    let w = 4u32;
    (w, (LANES as u32 / w).max(1))
}

/// A pinhole camera.
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    pub eye: Vec3,
    /// Unit view direction.
    pub forward: Vec3,
    /// Image-plane axes at distance 1, scaled to the half field of view.
    pub right: Vec3,
    pub up: Vec3,
    pub width: u32,
    pub height: u32,
}

impl Camera {
    /// Look at the box's centre from direction `from` (need not be unit), far enough that the
    /// box's bounding sphere fills the vertical field of view `fov_y_deg` with a 5 % margin.
    pub fn framing(
        bmin: [f32; 3],
        bmax: [f32; 3],
        from: [f32; 3],
        width: u32,
        height: u32,
        fov_y_deg: f32,
    ) -> Self {
        let (lo, hi) = (Vec3::from(bmin), Vec3::from(bmax));
        let ok = lo.is_finite() && hi.is_finite() && lo.cmple(hi).all();
        let (center, radius) = if ok {
            ((lo + hi) * 0.5, ((hi - lo).length() * 0.5).max(1e-6))
        } else {
            (Vec3::ZERO, 1.0)
        };
        let half = (fov_y_deg.to_radians() * 0.5).max(1e-3);
        let dist = radius * 1.05 / half.sin();
        let dir = Vec3::from(from).try_normalize().unwrap_or(Vec3::Z);
        let eye = center + dir * dist;
        let forward = -dir;
        let world_up = if forward.cross(Vec3::Y).length_squared() < 1e-6 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let right = forward.cross(world_up).normalize();
        let up = right.cross(forward);
        let aspect = width.max(1) as f32 / height.max(1) as f32;
        let t = half.tan();
        Self {
            eye,
            forward,
            right: right * (t * aspect),
            up: up * t,
            width,
            height,
        }
    }

    /// The ray through continuous pixel position (px, py) (y down): origin and unit direction.
    pub fn ray(&self, px: f32, py: f32) -> ([f32; 3], [f32; 3]) {
        let sx = 2.0 * px / self.width.max(1) as f32 - 1.0;
        let sy = 1.0 - 2.0 * py / self.height.max(1) as f32;
        let d = (self.forward + self.right * sx + self.up * sy).normalize();
        (self.eye.into(), d.into())
    }

    /// One ray per pixel centre, in tiles of [`tile_shape`] (tiles row-major, pixels row-major
    /// inside a tile), tmin = 0, tmax = +inf, `path` = pixel index y·width + x.
    pub fn primary_rays(&self) -> RayQueue {
        let (tw, th) = tile_shape();
        let mut q = RayQueue::with_capacity((self.width * self.height) as usize);
        for ty in (0..self.height).step_by(th as usize) {
            for tx in (0..self.width).step_by(tw as usize) {
                for y in ty..(ty + th).min(self.height) {
                    for x in tx..(tx + tw).min(self.width) {
                        let (o, d) = self.ray(x as f32 + 0.5, y as f32 + 0.5);
                        q.push(o, d, 0.0, f32::INFINITY, y * self.width + x);
                    }
                }
            }
        }
        q
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_the_box_centre_and_tiles_cover_every_pixel() {
        let c = Camera::framing([-1.0; 3], [3.0; 3], [0.3, 0.5, 1.0], 37, 21, 45.0);
        let (o, d) = c.ray(18.5, 10.5);
        let to_c = (Vec3::splat(1.0) - Vec3::from(o)).normalize();
        assert!(Vec3::from(d).dot(to_c) > 0.999, "{d:?} vs {to_c:?}");
        let q = c.primary_rays();
        assert_eq!(q.len(), 37 * 21);
        let mut seen = vec![false; 37 * 21];
        for &p in &q.path[..q.len()] {
            assert!(!seen[p as usize]);
            seen[p as usize] = true;
        }
        assert!(seen.iter().all(|&s| s));
        let (tw, th) = tile_shape();
        assert_eq!((tw * th) as usize, LANES);
    }
}
