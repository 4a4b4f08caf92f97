//! Stage `generate_camera_rays`: one pinhole camera ray per path slot, and the counter-based
//! random numbers every stage draws from.

use super::paths::PathState;
use super::queue::RayQueue;
use crate::render::world::Camera;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{load_u, store, store_u, Vf, Vu, LANES};

/// Counter-based random numbers keyed by (seed, pixel, sample, bounce, dimension): the same key
/// gives the same number whatever thread, tile or wave computes it, which is what makes images
/// bit-identical across thread counts and queue sizes.
///
/// Local stand-in for `luch_kernels::rng::uniform` (same signature) until that kernel lands:
/// two rounds of the SplitMix64 finaliser (Steele, Lea & Flood, "Fast splittable pseudorandom
/// number generators", OOPSLA 2014; constants of Stafford's "Mix13") over the packed key, top
/// 24 bits to a float in [0, 1).
pub mod rng {
    use luch_kernels::simd::{Vf, Vu, LANES};

    #[inline(always)]
    fn mix64(mut z: u64) -> u64 {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// A uniform number in [0, 1) (multiples of 2^-24, never 1.0).
    #[inline(always)]
    pub fn uniform(seed: u64, pixel: u32, sample: u32, bounce: u32, dim: u32) -> f32 {
        let a = mix64(seed ^ (((pixel as u64) << 32) | sample as u64));
        let b =
            mix64(a ^ (((bounce as u64) << 32) | dim as u64).wrapping_add(0x9e37_79b9_7f4a_7c15));
        (b >> 40) as f32 * (1.0 / 16_777_216.0)
    }

    /// `uniform` for LANES keys that differ in pixel, sample and bounce.
    #[inline(always)]
    pub fn uniform_lanes(seed: u64, pixel: Vu, sample: Vu, bounce: Vu, dim: u32) -> Vf {
        let (p, s, b) = (pixel.as_array(), sample.as_array(), bounce.as_array());
        let mut out = [0.0f32; LANES];
        for i in 0..LANES {
            out[i] = uniform(seed, p[i], s[i], b[i], dim);
        }
        Vf::new(out)
    }
}

/// Random dimensions of the camera ray (bounce key 0).
pub const DIM_FILM_X: u32 = 0;
pub const DIM_FILM_Y: u32 = 1;

/// Write one camera ray per path slot `0..n` of `paths` (whose `pixel` and `sample` the wave
/// set) into `rays` row for row (`rays.path[i] = i`), jittered uniformly inside the pixel (box
/// filter of one pixel, as the reference).
///
/// Pinhole model: for pixel (x, y) and jitter (u, v), the direction is
/// normalize(forward + ((2(x+u)/W − 1)·a·t)·right + ((1 − 2(y+v)/H)·t)·up) with t = tan(fov/2)
/// and a = W/H; row 0 is the top of the image.
pub fn generate_camera_rays(
    camera: &Camera,
    width: u32,
    height: u32,
    seed: u64,
    paths: &PathState,
    n: usize,
    rays: &mut RayQueue,
) {
    rays.resize(n);
    let t = camera.tan_half_fov;
    let aspect = width as f32 / height as f32;
    let sx = Vf::splat(2.0 * aspect * t / width as f32);
    let sy = Vf::splat(2.0 * t / height as f32);
    let (ax, ay) = (Vf::splat(aspect * t), Vf::splat(t));
    let f = V3::splat(camera.forward);
    let r = V3::splat(camera.right);
    let u = V3::splat(camera.up);
    let zero = Vu::splat(0);
    for base in (0..n).step_by(LANES) {
        let pixel = load_u(&paths.pixel[base..]);
        let sample = load_u(&paths.sample[base..]);
        let jx = rng::uniform_lanes(seed, pixel, sample, zero, DIM_FILM_X);
        let jy = rng::uniform_lanes(seed, pixel, sample, zero, DIM_FILM_Y);
        // Pixel coordinates as floats (exact: images are far below 2^24 pixels).
        let (mut px, mut py) = ([0.0f32; LANES], [0.0f32; LANES]);
        for (i, &p) in pixel.as_array().iter().enumerate() {
            px[i] = (p % width) as f32;
            py[i] = (p / width.max(1)) as f32;
        }
        let x = (Vf::new(px) + jx).mul_add(sx, -ax);
        let y = ay - (Vf::new(py) + jy) * sy;
        let d = r.mul_add(x, u.mul_add(y, f));
        let inv = Vf::splat(1.0) / d.length_squared().sqrt();
        let d = d * inv;
        store(&mut rays.ox[base..], Vf::splat(camera.eye[0]));
        store(&mut rays.oy[base..], Vf::splat(camera.eye[1]));
        store(&mut rays.oz[base..], Vf::splat(camera.eye[2]));
        store(&mut rays.dx[base..], d.x);
        store(&mut rays.dy[base..], d.y);
        store(&mut rays.dz[base..], d.z);
        store(&mut rays.tmin[base..], Vf::splat(0.0));
        store(&mut rays.tmax[base..], Vf::splat(f32::INFINITY));
        let idx = luch_kernels::simd::lane_index() + Vu::splat(base as u32);
        store_u(&mut rays.path[base..], idx);
    }
    // Rows past n in the last group were written too: restore the inert padding.
    rays.resize(n);
}
