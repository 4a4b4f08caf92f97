//! Stage `generate_camera_rays`: one pinhole camera ray per path slot, and the path rows that
//! travel with them.
//!
//! Random numbers are `luch_kernels::rng`'s counter-based hash keyed by (seed, pixel, sample,
//! bounce, dimension): the same key gives the same number whatever thread, tile or wave
//! computes it, which is what makes images bit-identical across thread counts and queue sizes.
//! The (seed, pixel, sample) part of the key is hashed here once per path
//! (`hash_prefix_lanes`) and kept in `PathRows::rng`; each vertex then adds only its bounce
//! and dimension words (`hash_step_lanes`, `uniform_dim_lanes`), which is the same hash
//! (kernels/tests/rng_sampling.rs proves it equals `hash_key` bit for bit).

use super::paths::{PathRows, PathState};
use super::queue::RayQueue;
use crate::render::world::Camera;
use luch_kernels::lanes::V3;
use luch_kernels::rng::{hash_prefix_lanes, hash_step_lanes, uniform_dim_lanes};
use luch_kernels::simd::{lane_index, load, load_u, store, store_u, Vf, Vu, LANES};

/// Random dimensions of the camera ray (bounce key 0).
pub const DIM_FILM_X: u32 = 0;
pub const DIM_FILM_Y: u32 = 1;

/// The RNG seed word: the CLI's u64 seed folded into the kernels' 32-bit key word once, as
/// `(s ^ (s >> 32)) as u32`, so seeds below 2^32 are used unchanged and the high half still
/// matters.
#[inline]
pub fn seed_word(seed: u64) -> u32 {
    (seed ^ (seed >> 32)) as u32
}

/// Write one camera ray per path slot `0..n` of `paths` (whose `pixel`, `sample`, `px`, `py`
/// the wave set) into `rays` row for row (`rays.path[i] = i`), and the fresh path rows (unit
/// throughput, depth 0, the path's RNG prefix) into `rows`. The ray is jittered uniformly inside
/// the pixel (box filter of one pixel, as the reference).
///
/// Pinhole model: for pixel (x, y) and jitter (u, v), the direction is
/// normalize(forward + ((2(x+u)/W − 1)·a·t)·right + ((1 − 2(y+v)/H)·t)·up) with t = tan(fov/2)
/// and a = W/H; row 0 is the top of the image.
#[allow(clippy::too_many_arguments)]
pub fn generate_camera_rays(
    camera: &Camera,
    width: u32,
    height: u32,
    seed: u32,
    paths: &PathState,
    n: usize,
    rays: &mut RayQueue,
    rows: &mut PathRows,
) {
    rays.set_len(n);
    rows.set_len(n);
    let t = camera.tan_half_fov;
    let aspect = width as f32 / height as f32;
    let sx = Vf::splat(2.0 * aspect * t / width as f32);
    let sy = Vf::splat(2.0 * t / height as f32);
    let (ax, ay) = (Vf::splat(aspect * t), Vf::splat(t));
    let f = V3::splat(camera.forward);
    let r = V3::splat(camera.right);
    let u = V3::splat(camera.up);
    let (zero, one) = (Vf::splat(0.0), Vf::splat(1.0));
    for base in (0..n).step_by(LANES) {
        let pixel = load_u(&paths.pixel[base..]);
        let sample = load_u(&paths.sample[base..]);
        let prefix = hash_prefix_lanes(seed, pixel, sample);
        let h0 = hash_step_lanes(prefix, Vu::splat(0));
        let jx = uniform_dim_lanes(h0, DIM_FILM_X);
        let jy = uniform_dim_lanes(h0, DIM_FILM_Y);
        let x = (load(&paths.px[base..]) + jx).mul_add(sx, -ax);
        let y = ay - (load(&paths.py[base..]) + jy) * sy;
        let d = r.mul_add(x, u.mul_add(y, f));
        let inv = one / d.length_squared().sqrt();
        let d = d * inv;
        store(&mut rays.ox[base..], Vf::splat(camera.eye[0]));
        store(&mut rays.oy[base..], Vf::splat(camera.eye[1]));
        store(&mut rays.oz[base..], Vf::splat(camera.eye[2]));
        store(&mut rays.dx[base..], d.x);
        store(&mut rays.dy[base..], d.y);
        store(&mut rays.dz[base..], d.z);
        store(&mut rays.tmin[base..], zero);
        store(&mut rays.tmax[base..], Vf::splat(f32::INFINITY));
        store_u(
            &mut rays.path[base..],
            lane_index() + Vu::splat(base as u32),
        );
        store(&mut rows.tr[base..], one);
        store(&mut rows.tg[base..], one);
        store(&mut rows.tb[base..], one);
        store_u(&mut rows.depth[base..], Vu::splat(0));
        store(&mut rows.last_pdf[base..], zero);
        store_u(&mut rows.rng[base..], prefix);
    }
    // Rows past n in the last group were written too: restore the inert padding.
    rays.set_len(n);
    rows.set_len(n);
}
