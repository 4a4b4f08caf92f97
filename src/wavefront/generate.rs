//! Stage `generate_camera_rays`: one camera ray per path slot (pinhole or thin lens, the film
//! position from the pixel sampler and filter), and the path rows that travel with them.
//!
//! Random numbers are `luch_kernels::rng`'s counter-based hash keyed by (seed, pixel, sample,
//! bounce, dimension): the same key gives the same number whatever thread, tile or wave
//! computes it, which is what makes images bit-identical across thread counts and queue sizes.
//! The (seed, pixel, sample) part of the key is hashed here once per path
//! (`hash_prefix_lanes`) and kept in `PathRows::rng`; each vertex then adds only its bounce
//! and dimension words (`hash_step_lanes`, `uniform_dim_lanes`), which is the same hash
//! (kernels/tests/rng_sampling.rs proves it equals `hash_key` bit for bit).
//!
//! With the Sobol sequence (`SampleSequence::Sobol`) the path keeps the chain state after
//! (seed, pixel) instead (`luch_kernels::sobol::pixel_key_lanes`): the sample index is the
//! point's index in each dimension's Owen-scrambled Sobol pairs (`luch_kernels::sobol`), so the
//! numbers are still a pure function of (seed, pixel, sample, bounce, dimension).

use super::paths::{PathRows, PathState};
use crate::ray::queue::RayQueue;
use crate::scene::compiled::Camera;
use crate::scene::desc::{Crop, Filter, PixelSampler, SampleSequence};
use luch_kernels::emitters::{filter_gaussian, filter_gaussian_mitsuba, filter_tent, lens_point};
use luch_kernels::lanes::V3;
use luch_kernels::rng::hash_prefix_lanes;
use luch_kernels::simd::{lane_index, load, load_u, store, store_u, Vf, Vu, LANES};
use luch_kernels::sobol::{pixel_key_lanes, VertexDims};

/// Random dimensions of the camera ray (bounce key 0). With the Sobol sequence, (film x,
/// film y) and (lens u, lens v) are 2-D pairs keyed by their first dimension.
pub const DIM_FILM_X: u32 = 0;
pub const DIM_FILM_Y: u32 = 1;
pub const DIM_LENS_U: u32 = 2;
pub const DIM_LENS_V: u32 = 3;

/// The RNG seed word: the CLI's u64 seed folded into the kernels' 32-bit key word once, as
/// `(s ^ (s >> 32)) as u32`, so seeds below 2^32 are used unchanged and the high half still
/// matters.
#[inline]
pub fn seed_word(seed: u64) -> u32 {
    (seed ^ (seed >> 32)) as u32
}

/// How camera rays are made: camera, film size, crop window, pixel sampler and filter.
///
/// `width × height` is the full film (the camera's aspect and pixel grid); `window` is the
/// part of it that is rendered, and the image's pixel (x, y) (index y·window.width + x, what
/// tiles and films hold) is the film's pixel (window.x + x, window.y + y). Camera rays and
/// random numbers are made from the film's pixel, so a cropped pixel is bit-identical to the
/// same pixel of the whole film.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmSampling {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
    /// The rendered window (the whole film: `Crop::full(width, height)`).
    pub window: Crop,
    pub filter: Filter,
    pub sampler: PixelSampler,
    /// Which numbers the samples draw (the shade stage must be told the same).
    pub sequence: SampleSequence,
}

impl FilmSampling {
    /// The rendered image's size (the window's).
    pub fn image_size(&self) -> (u32, u32) {
        (self.window.width, self.window.height)
    }

    /// For image pixel indices `pixels`, set the film pixels the camera stage reads: `key[j]`
    /// the film's index (y·width + x, the RNG key), `fx[j]`, `fy[j]` its column and row as f32.
    pub fn film_pixels(
        &self,
        pixels: &[u32],
        key: &mut Vec<u32>,
        fx: &mut Vec<f32>,
        fy: &mut Vec<f32>,
    ) {
        let iw = self.window.width.max(1);
        let (x0, y0, w) = (self.window.x, self.window.y, self.width);
        key.clear();
        fx.clear();
        fy.clear();
        for &p in pixels {
            let (x, y) = (x0 + p % iw, y0 + p / iw);
            key.push(y * w + x);
            fx.push(x as f32);
            fy.push(y as f32);
        }
    }
}

/// Film offsets inside the pixel (in pixels, from its corner) of LANES samples: the sampler
/// gives a point of the unit square (random, the centre of subpixel s of the n×n grid, or a
/// jittered point in it), the filter maps it by importance sampling (box: unchanged; tent:
/// per axis; Gaussian: radially). The grid is the seed's regular 2×2 (or n×n) subpixel
/// supersampling: its points are subpixel centres with weight 1/n², so no filter applies.
#[inline(always)]
fn film_offsets(fs: &FilmSampling, sample: Vu, jx: Vf, jy: Vf) -> (Vf, Vf) {
    let (ux, uy) = match fs.sampler {
        PixelSampler::Random => (jx, jy),
        PixelSampler::Grid { n } | PixelSampler::Stratified { n } => {
            let n = n.max(1);
            let mut sx = [0.0f32; LANES];
            let mut sy = [0.0f32; LANES];
            for (i, &s) in sample.as_array().iter().enumerate() {
                let s = s % (n * n);
                sx[i] = (s % n) as f32;
                sy[i] = (s / n) as f32;
            }
            let (jx, jy) = if matches!(fs.sampler, PixelSampler::Grid { .. }) {
                (Vf::splat(0.5), Vf::splat(0.5))
            } else {
                (jx, jy)
            };
            let inv = Vf::splat(1.0 / n as f32);
            ((Vf::new(sx) + jx) * inv, (Vf::new(sy) + jy) * inv)
        }
    };
    if matches!(fs.sampler, PixelSampler::Grid { .. }) {
        return (ux, uy);
    }
    let half = Vf::splat(0.5);
    match fs.filter {
        Filter::Box => (ux, uy),
        Filter::Tent { radius } => (
            half + filter_tent(ux, radius),
            half + filter_tent(uy, radius),
        ),
        Filter::Gaussian { sigma } => {
            let (gx, gy) = filter_gaussian(ux, uy, sigma);
            (half + gx, half + gy)
        }
        Filter::MitsubaGaussian { stddev } => (
            half + filter_gaussian_mitsuba(ux, stddev),
            half + filter_gaussian_mitsuba(uy, stddev),
        ),
    }
}

/// Write one camera ray per path slot `0..n` of `paths` (whose `pixel`, `sample`, `px`, `py`
/// the wave set) into `rays` row for row (`rays.path[i] = i`), and the fresh path rows (unit
/// throughput, depth 0, the path's RNG prefix: the (seed, pixel, sample) chain state for the
/// independent sequence, the (seed, pixel) one for Sobol) into `rows`.
///
/// Pinhole model: for pixel (x, y) and film offset (u, v), the direction is
/// normalize(forward + ((2(x+u)/W − 1)·a·t)·right + ((1 − 2(y+v)/H)·t)·up) with t = tan(fov/2)
/// and a = W/H; row 0 is the top of the image. Thin lens (Kolb et al. 1995): the ray starts at
/// a point of the lens disk (eye + l_x·right + l_y·up) and goes through the pinhole ray's point
/// on the plane of focus, at distance `focus_distance` along `forward`.
pub fn generate_camera_rays(
    fs: &FilmSampling,
    seed: u32,
    paths: &PathState,
    n: usize,
    rays: &mut RayQueue,
    rows: &mut PathRows,
) {
    rays.set_len(n);
    rows.set_len(n);
    let camera = &fs.camera;
    let (width, height) = (fs.width, fs.height);
    let t = camera.tan_half_fov;
    let aspect = width as f32 / height as f32;
    let sx = Vf::splat(2.0 * aspect * t / width as f32);
    let sy = Vf::splat(2.0 * t / height as f32);
    let (ax, ay) = (Vf::splat(aspect * t), Vf::splat(t));
    let f = V3::splat(camera.forward);
    let r = V3::splat(camera.right);
    let u = V3::splat(camera.up);
    let eye = V3::splat(camera.eye);
    let lens = camera.lens_radius > 0.0;
    let focus = Vf::splat(camera.focus_distance);
    let clip = camera.near > 0.0 || camera.far < f32::INFINITY;
    let (near, far) = (Vf::splat(camera.near), Vf::splat(camera.far));
    let (zero, one) = (Vf::splat(0.0), Vf::splat(1.0));
    for base in (0..n).step_by(LANES) {
        let pixel = load_u(&paths.pixel[base..]);
        let sample = load_u(&paths.sample[base..]);
        let (prefix, dims) = match fs.sequence {
            SampleSequence::Independent => {
                let prefix = hash_prefix_lanes(seed, pixel, sample);
                (prefix, VertexDims::independent(prefix, Vu::splat(0)))
            }
            SampleSequence::Sobol => {
                let key = pixel_key_lanes(seed, pixel);
                (key, VertexDims::sobol(key, Vu::splat(0), sample))
            }
        };
        let (jx, jy) = dims.get2(DIM_FILM_X, DIM_FILM_Y);
        let (ox, oy) = film_offsets(fs, sample, jx, jy);
        let x = (load(&paths.px[base..]) + ox).mul_add(sx, -ax);
        let y = ay - (load(&paths.py[base..]) + oy) * sy;
        let d = r.mul_add(x, u.mul_add(y, f));
        let (o, d) = if lens {
            let (lu, lv) = dims.get2(DIM_LENS_U, DIM_LENS_V);
            let (lx, ly) = lens_point(lu, lv, camera.lens_radius);
            let o = r.mul_add(lx, u.mul_add(ly, eye));
            // d has unit forward component, so eye + focus·d lies on the plane of focus.
            let target = d.mul_add(focus, eye);
            (o, target - o)
        } else {
            (eye, d)
        };
        let inv = one / d.length_squared().sqrt();
        let d = d * inv;
        // Clip planes are distances along the view direction: t = distance / cos.
        let (tmin, tmax) = if clip {
            let c = d.dot(f);
            (near / c, far / c)
        } else {
            (zero, Vf::splat(f32::INFINITY))
        };
        rays.store_lanes(
            base,
            &o,
            &d,
            tmin,
            tmax,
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
