//! Stochastic progressive photon mapping (Hachisuka & Jensen, "Stochastic Progressive Photon
//! Mapping", SIGGRAPH Asia 2009; the estimator as pbrt-v4's `SPPMIntegrator`), issue 17.
//!
//! Each driver pass is one SPPM iteration, run in [`Integrator::begin_pass`] on the pool:
//!
//! 1. **Camera pass** (wavefront, batched): one camera sample per pixel (sample index = pass
//!    index, the path tracer's sample of that index) through the intersect, shade
//!    (`shade::sppm::shade_camera`), occlude and compact stages until each chain reaches its
//!    first non-delta vertex: emission seen on the way and one light sample there (no MIS)
//!    go into the pixel's direct term L_d; the vertex is the pixel's visible point.
//! 2. **Grid**: the visible points go into a hashed uniform grid of cell 2·r_max (each point in
//!    every cell its radius overlaps: at most 8), built in parallel (per-bucket counts with
//!    atomics, a prefix sum, atomic cursors): no per-photon or per-point allocation.
//! 3. **Photon pass** (wavefront, batched): `photons_per_pass` photons in work items of
//!    [`PHOTON_CHUNK`], each item's photons emitted (`emit_photons`), traced and shaded
//!    (`shade_photons`) as SoA queues; each deposit looks up its cell, keeps the points within
//!    their radius whose surface and side it landed on ([`same_side`]: no light through thin
//!    walls), and f(wo, wi) of those pairs is evaluated LANES at a time
//!    (`eval_deposits`). The sums Φ (per point, per channel) are i64 fixed point (2^-32 units
//!    of the scene's total light power) added atomically, and M (photons found) an integer:
//!    integer addition commutes, so the sums do not depend on which thread added what.
//! 4. **Update** per pixel (pbrt-v4): with M > 0, N' = N + αM, r' = r·sqrt(N'/(N + M)),
//!    τ' = (τ + β_vp·Φ)·(r'/r)².
//!
//! The image after n passes is L = L_d/n + τ/(n·N_p·π·r²) (N_p photons per pass);
//! `render_tile` writes n·L into each pixel's fixed-point sums, so the film's mean is L.
//!
//! Determinism: camera samples are keyed by (seed, pixel, pass), photons by (seed', photon,
//! pass, bounce, dimension) (`luch_kernels::rng`); every per-pixel quantity is computed by one
//! thread from those, and the only cross-thread sums are integers. Images are bit-identical
//! for any thread count (tests/sppm.rs).
//!
//! Memory: a visible point is 92 bytes (`VisiblePoint`), its pixel's state 64 (L_d, τ, N, r
//! in f64), its sums 28 (Φ, M) and the pass's direct term 12: 196 bytes a pixel, plus the grid
//! (4 bytes a bucket, one bucket a pixel, and 4 bytes per (point, cell) entry, at most 8 a
//! point). Photons are not stored: a photon in flight is a queue row (ray 36 bytes, path row
//! 28, hit 16, twice for the ping-pong queues: ~160 bytes) of a 4096-photon work item per
//! worker, and a deposit 40 bytes while its work item's bounce is gathered.

use super::driver::{drive, Integrator, Pass};
use super::path::Rendered;
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::{to_fixed_fast, Film, PixelSums, Tile};
use crate::ray::queue::{HitQueue, RayQueue};
use crate::scene::compiled::CompiledScene;
use crate::wavefront::extend::{compact_paths, compact_shadow_rays};
use crate::wavefront::generate::{generate_camera_rays, seed_word, FilmSampling};
use crate::wavefront::intersect::intersect_closest;
use crate::wavefront::occlude::trace_shadow_rays;
use crate::wavefront::paths::{PathRows, PathState, ShadowQueue};
use crate::wavefront::shade::sppm::{
    emit_photons, eval_deposits, shade_camera, shade_photons, CameraIo, Candidate, Deposit,
    VisiblePoint, NO_VP,
};
use crate::wavefront::shade::tables::{LIGHT_DIRECTIONAL, LIGHT_ENV, LIGHT_POINT, LIGHT_SPOT};
use crate::wavefront::shade::{ShadeParams, ShadeTables};
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use luch_kernels::rng::{hash_prefix, hash_step};
use rayon::prelude::*;
use std::sync::atomic::{AtomicI64, AtomicU32, Ordering};
use std::time::Instant;

pub use super::driver::Observer;

/// The most photons per pass (photon indices key the random numbers as u32).
pub const MAX_PHOTONS: u64 = 1 << 31;
/// Pixels per camera-pass work item.
pub const CAMERA_CHUNK: usize = 1024;
/// Photons per photon-pass work item.
pub const PHOTON_CHUNK: usize = 4096;
/// Bytes per pixel SPPM keeps beside the film: visible point 92, state 64, sums 28, direct
/// term 12 (the grid adds 4 per bucket and 4 per entry).
pub const BYTES_PER_VISIBLE_POINT: usize =
    std::mem::size_of::<VisiblePoint>() + std::mem::size_of::<PixelState>() + 3 * 8 + 4 + 12;
/// The initial radius, when not given, in pixel footprints at the scene's centre.
pub const DEFAULT_RADIUS_PIXELS: f32 = 2.0;

/// Fraction bits of the fixed-point photon sums Φ.
const PHI_BITS: i32 = 32;
const PHI_SCALE: f64 = (1u64 << PHI_BITS) as f64;

/// SPPM's settings resolved for one scene and film.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SppmOptions {
    pub photons_per_pass: u64,
    pub initial_radius: f32,
    pub alpha: f32,
}

/// The default initial radius: [`DEFAULT_RADIUS_PIXELS`] footprints of a pixel of the full
/// film at the distance from the camera to the centre of the scene's bounding sphere (so the
/// gather disk covers a few pixels of the image), at least 10^-4 of the scene's diameter.
pub fn default_radius(tables: &ShadeTables, film: &FilmSampling) -> f32 {
    let c = &film.camera;
    let d = (0..3)
        .map(|i| (c.eye[i] - tables.bound_center[i]).powi(2))
        .sum::<f32>()
        .sqrt();
    let footprint = 2.0 * d * c.tan_half_fov / film.height.max(1) as f32;
    let diameter = 2.0 * tables.bound_radius;
    (DEFAULT_RADIUS_PIXELS * footprint)
        .max(1e-4 * diameter)
        .max(f32::MIN_POSITIVE)
}

/// The options of `s` for this scene: photons (default one per image pixel), radius (default
/// [`default_radius`]), α.
pub fn options(tables: &ShadeTables, s: &RenderSettings, film: &FilmSampling) -> SppmOptions {
    let (w, h) = s.image_size();
    SppmOptions {
        photons_per_pass: s
            .sppm
            .photons_per_pass
            .unwrap_or((w as u64 * h as u64).max(1))
            .clamp(1, MAX_PHOTONS),
        initial_radius: s
            .sppm
            .initial_radius
            .unwrap_or_else(|| default_radius(tables, film)),
        alpha: s.sppm.alpha,
    }
}

/// Total emitted power over the lights (an upper estimate per channel's max), the unit of the
/// fixed-point photon sums.
fn power_unit(tables: &ShadeTables) -> f64 {
    let mut total = 0.0f64;
    for l in &tables.lights {
        let le = l.le.iter().fold(0.0f32, |a, &b| a.max(b)) as f64;
        let p = match l.kind {
            LIGHT_POINT | LIGHT_SPOT => 4.0 * std::f64::consts::PI * le,
            _ if l.inv_area > 0.0 => {
                let sides = if l.two_sided != 0 { 2.0 } else { 1.0 };
                std::f64::consts::PI * le * sides / l.inv_area as f64
            }
            _ => 0.0,
        };
        total += p;
    }
    total
}

/// Per pixel, across passes.
#[derive(Clone, Copy, Debug)]
struct PixelState {
    /// Σ over passes of the direct term.
    ld: [f64; 3],
    tau: [f64; 3],
    n: f64,
    r: f64,
}

/// The visible points' hashed grid.
#[derive(Default)]
struct Grid {
    min: [f32; 3],
    inv_cell: f32,
    res: [i32; 3],
    mask: u32,
    /// Bucket b's entries: `entries[start[b]..start[b + 1]]`.
    start: Vec<u32>,
    entries: Vec<u32>,
}

fn hash_cell(c: [i32; 3], mask: u32) -> u32 {
    ((c[0] as u32).wrapping_mul(73_856_093)
        ^ (c[1] as u32).wrapping_mul(19_349_663)
        ^ (c[2] as u32).wrapping_mul(83_492_791))
        & mask
}

impl Grid {
    fn cell_of(&self, p: [f32; 3]) -> Option<[i32; 3]> {
        let mut c = [0i32; 3];
        for a in 0..3 {
            let x = ((p[a] - self.min[a]) * self.inv_cell).floor();
            if !(x >= 0.0 && x < self.res[a] as f32) {
                return None;
            }
            c[a] = x as i32;
        }
        Some(c)
    }

    /// The distinct buckets of the cells a sphere (p, r) overlaps (at most 8), into `out`.
    fn buckets_of(&self, p: [f32; 3], r: f32, out: &mut Vec<u32>) {
        out.clear();
        let lo = |a: usize| {
            (((p[a] - r - self.min[a]) * self.inv_cell).floor() as i32).clamp(0, self.res[a] - 1)
        };
        let hi = |a: usize| {
            (((p[a] + r - self.min[a]) * self.inv_cell).floor() as i32).clamp(0, self.res[a] - 1)
        };
        for z in lo(2)..=hi(2) {
            for y in lo(1)..=hi(1) {
                for x in lo(0)..=hi(0) {
                    let h = hash_cell([x, y, z], self.mask);
                    if !out.contains(&h) {
                        out.push(h);
                    }
                }
            }
        }
    }

    /// Build over the visible points with radii `radius` (parallel on the current pool).
    fn build(&mut self, vps: &[VisiblePoint], pix: &[PixelState]) {
        let live = |i: usize| vps[i].material != NO_VP;
        let n = vps.len();
        let (lo, hi, rmax) = (0..n)
            .into_par_iter()
            .filter(|&i| live(i))
            .map(|i| {
                let (p, r) = (vps[i].p, pix[i].r as f32);
                (p.map(|x| x - r), p.map(|x| x + r), r)
            })
            .reduce(
                || ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3], 0.0f32),
                |a, b| {
                    (
                        [0, 1, 2].map(|k| a.0[k].min(b.0[k])),
                        [0, 1, 2].map(|k| a.1[k].max(b.1[k])),
                        a.2.max(b.2),
                    )
                },
            );
        let buckets = n.max(1).next_power_of_two();
        self.mask = buckets as u32 - 1;
        self.start.clear();
        self.entries.clear();
        if rmax <= 0.0 || lo[0] > hi[0] {
            self.res = [0; 3];
            self.start.resize(buckets + 1, 0);
            return;
        }
        // Cells of 2·r_max (a point overlaps at most 2 per axis), at most 2^20 per axis.
        let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max);
        let cell = (2.0 * rmax).max(extent / (1 << 20) as f32);
        self.min = lo;
        self.inv_cell = 1.0 / cell;
        self.res = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).floor() as i32 + 1).max(1));
        let counts: Vec<AtomicU32> = (0..buckets).map(|_| AtomicU32::new(0)).collect();
        let g = &*self;
        (0..n)
            .into_par_iter()
            .filter(|&i| live(i))
            .for_each_init(Vec::new, |hs, i| {
                g.buckets_of(vps[i].p, pix[i].r as f32, hs);
                for &h in hs.iter() {
                    counts[h as usize].fetch_add(1, Ordering::Relaxed);
                }
            });
        let mut start = Vec::with_capacity(buckets + 1);
        let mut acc = 0u32;
        start.push(0);
        for c in &counts {
            acc += c.load(Ordering::Relaxed);
            start.push(acc);
        }
        let cursor: Vec<AtomicU32> = start[..buckets]
            .iter()
            .map(|&s| AtomicU32::new(s))
            .collect();
        let entries: Vec<AtomicU32> = (0..acc).map(|_| AtomicU32::new(0)).collect();
        (0..n)
            .into_par_iter()
            .filter(|&i| live(i))
            .for_each_init(Vec::new, |hs, i| {
                g.buckets_of(vps[i].p, pix[i].r as f32, hs);
                for &h in hs.iter() {
                    let k = cursor[h as usize].fetch_add(1, Ordering::Relaxed);
                    entries[k as usize].store(i as u32, Ordering::Relaxed);
                }
            });
        self.start = start;
        self.entries = entries.into_iter().map(AtomicU32::into_inner).collect();
    }

    fn bucket(&self, h: u32) -> &[u32] {
        let (a, b) = (self.start[h as usize], self.start[h as usize + 1]);
        &self.entries[a as usize..b as usize]
    }

    fn bytes(&self) -> usize {
        4 * (self.start.capacity() + self.entries.capacity())
    }
}

/// One worker's camera-pass queues.
#[derive(Default)]
struct CameraWorker {
    paths: PathState,
    rays: RayQueue,
    rows: PathRows,
    next: RayQueue,
    next_rows: PathRows,
    hits: HitQueue,
    candidates: ShadowQueue,
    shadow: ShadowQueue,
    occluded: Vec<u8>,
    pixels: Vec<u32>,
    key: Vec<u32>,
    fx: Vec<f32>,
    fy: Vec<f32>,
}

/// One worker's photon-pass queues.
#[derive(Default)]
struct PhotonWorker {
    rays: RayQueue,
    rows: PathRows,
    next: RayQueue,
    next_rows: PathRows,
    hits: HitQueue,
    deposits: Vec<Deposit>,
    cands: Vec<Candidate>,
    contrib: Vec<[f32; 3]>,
}

/// Everything the passes read.
struct Ctx<'a> {
    tracer: &'a dyn Tracer,
    tables: &'a ShadeTables,
    film: FilmSampling,
    shade: ShadeParams,
    photon_seed: u32,
    opts: SppmOptions,
    unit: f64,
    /// Photons deposit from this many scatterings on (1: the camera pass's light sample has
    /// the direct light; 0 only for the density test).
    min_bounce: u32,
}

/// A photon is gathered only from the visible point's own surface, on its side, if their
/// geometric normals (each turned to the side its ray came from) are within 60° of each
/// other (|cos| for transmitting materials, whose photons may come from behind).
pub const SIDE_COS: f32 = 0.5;
/// ... and it lies within this fraction of the radius of the point's tangent plane.
pub const PLANE_FRACTION: f32 = 0.5;

/// Whether the photon `dep`, within the radius `r` of visible point `vp`, may be gathered by
/// it: the light-leak test (a photon on the other face of a thin wall, on the floor under a
/// wall, or on a perpendicular surface across a corner lights a different surface; without
/// it SPPM's gap scene leaked the bright inside of a box onto its outer walls).
///
/// 1. n_g(vp)·n_g(photon) ≥ [`SIDE_COS`] (its absolute value for transmitting materials),
///    each geometric normal turned to the side its ray arrived from;
/// 2. for materials that do not transmit, the photon arrived from the point's side
///    (ω_i·n_g(vp) > 0);
/// 3. |(x_photon − x_vp)·n_g(vp)| ≤ [`PLANE_FRACTION`]·r.
///
/// Consistency: the restriction vanishes as r → 0. On a smooth surface with curvature radius
/// at least R near the point, every photon within r of it on the same surface has a normal
/// within the angle r/R of the point's (|Δn| ≤ r/R) and lies within r²/(2R) of its tangent
/// plane, so for r < R (60° > r/R rad and r²/(2R) < r/2) tests 1 and 3 reject none of them,
/// and test 2 rejects only photons whose f(ω_o, ω_i) is zero for a non-transmitting BSDF
/// (ω_i below the surface). What is rejected comes from other surfaces (or across creases
/// and edges, a band of width r whose area → 0 with r), whose photons are not samples of
/// the irradiance at the point. The estimate then converges as pbrt-v4's does (the radius
/// still shrinks with the photon count M, which counts only accepted photons).
#[inline]
pub fn same_side(vp: &VisiblePoint, dep: &Deposit, r: f32) -> bool {
    let dot = |a: &[f32; 3], b: &[f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let c = dot(&vp.ng, &dep.ng);
    let facing = if vp.both_sides {
        c.abs() >= SIDE_COS
    } else {
        c >= SIDE_COS && dot(&vp.ng, &dep.wi) > 0.0
    };
    let off = [0, 1, 2].map(|a| dep.p[a] - vp.p[a]);
    facing && dot(&off, &vp.ng).abs() <= PLANE_FRACTION * r
}

/// What one photon work item adds: (point, Φ in fixed point per channel) pairs go straight to
/// the atomics.
struct Sums<'a> {
    phi: &'a [[AtomicI64; 3]],
    m: &'a [AtomicU32],
}

fn to_phi(x: f32) -> i64 {
    let v = (x as f64 * PHI_SCALE).round();
    if v.is_nan() {
        0
    } else {
        v.clamp(-(2f64.powi(62)), 2f64.powi(62)) as i64
    }
}

impl CameraWorker {
    /// Image pixels `first..first + vps.len()`: their visible points and direct terms.
    fn run(
        &mut self,
        ctx: &Ctx,
        first: usize,
        pass: u32,
        vps: &mut [VisiblePoint],
        ld: &mut [[f32; 3]],
        st: &mut StageStats,
    ) {
        let n = vps.len();
        let t0 = Instant::now();
        self.pixels.clear();
        self.pixels.extend((first..first + n).map(|p| p as u32));
        ctx.film
            .film_pixels(&self.pixels, &mut self.key, &mut self.fx, &mut self.fy);
        self.paths
            .start_samples(&self.key, &self.fx, &self.fy, pass, 0, n);
        generate_camera_rays(
            &ctx.film,
            ctx.shade.seed,
            &self.paths,
            n,
            &mut self.rays,
            &mut self.rows,
        );
        let transmission = ctx.tables.features.transmission();
        if transmission {
            self.rows.eta2[..n].fill(1.0);
        }
        vps.fill(VisiblePoint::default());
        st.rays_primary += n as u64;
        st.samples += n as u64;
        st.t_generate += t0.elapsed().as_secs_f64();
        let mut bounce = 0;
        while !self.rays.is_empty() {
            st.count_alive(bounce, self.rays.len() as u64);
            if bounce > 0 {
                st.rays_secondary += self.rays.len() as u64;
            }
            let ta = Instant::now();
            intersect_closest(ctx.tracer, &self.rays, &mut self.hits);
            let tb = Instant::now();
            shade_camera(
                ctx.tables,
                &ctx.shade,
                CameraIo {
                    rays: &self.rays,
                    hits: &self.hits,
                    rows: &self.rows,
                    paths: &mut self.paths,
                    next: &mut self.next,
                    next_rows: &mut self.next_rows,
                    shadow: &mut self.candidates,
                    counts: &mut st.shade,
                    vps,
                },
            );
            let tc = Instant::now();
            let ns = compact_shadow_rays(&self.candidates, &mut self.shadow);
            trace_shadow_rays(
                ctx.tracer,
                &self.shadow,
                &mut self.occluded,
                &mut self.paths,
            );
            st.rays_shadow += ns as u64;
            let td = Instant::now();
            compact_paths(
                &self.next,
                &self.next_rows,
                &mut self.rays,
                &mut self.rows,
                transmission,
                false,
            );
            st.t_intersect += (tb - ta).as_secs_f64();
            st.t_shade += (tc - tb).as_secs_f64();
            st.t_occlude += (td - tc).as_secs_f64();
            st.t_extend += td.elapsed().as_secs_f64();
            bounce += 1;
        }
        for (k, l) in ld.iter_mut().enumerate() {
            let c = [self.paths.lr[k], self.paths.lg[k], self.paths.lb[k]];
            if c.iter().all(|x| x.is_finite()) {
                *l = c;
            } else {
                *l = [0.0; 3];
                st.non_finite += 1;
            }
        }
    }
}

impl PhotonWorker {
    /// Photons `first..first + n` of pass `pass`: trace them and add their deposits.
    #[allow(clippy::too_many_arguments)]
    fn run(
        &mut self,
        ctx: &Ctx,
        grid: &Grid,
        vps: &[VisiblePoint],
        pix: &[PixelState],
        sums: &Sums,
        first: u64,
        n: usize,
        pass: u32,
        st: &mut StageStats,
    ) {
        let t0 = Instant::now();
        self.rows.set_len(n);
        for i in 0..n {
            self.rows.rng[i] = hash_prefix(ctx.photon_seed, (first + i as u64) as u32, pass);
        }
        emit_photons(ctx.tables, n, &mut self.next, &mut self.rows);
        // Drop the photons that left nothing (rows move with their rays).
        std::mem::swap(&mut self.rows, &mut self.next_rows);
        let transmission = ctx.tables.features.transmission();
        compact_paths(
            &self.next,
            &self.next_rows,
            &mut self.rays,
            &mut self.rows,
            true,
            false,
        );
        st.t_generate += t0.elapsed().as_secs_f64();
        let max_depth = ctx.shade.max_depth;
        while !self.rays.is_empty() {
            st.rays_secondary += self.rays.len() as u64;
            let ta = Instant::now();
            intersect_closest(ctx.tracer, &self.rays, &mut self.hits);
            let tb = Instant::now();
            self.deposits.clear();
            shade_photons(
                ctx.tables,
                &ctx.shade,
                &self.rays,
                &self.hits,
                &self.rows,
                &mut self.next,
                &mut self.next_rows,
                &mut self.deposits,
                ctx.min_bounce,
                &mut st.shade,
            );
            let tc = Instant::now();
            // Gather: the points within their radius of each deposit.
            self.cands.clear();
            for dep in &self.deposits {
                let Some(c) = grid.cell_of(dep.p) else {
                    continue;
                };
                for &k in grid.bucket(hash_cell(c, grid.mask)) {
                    let vp = &vps[k as usize];
                    if max_depth != u32::MAX
                        && vp.vertex as u64 + dep.bounce as u64 + 1 > max_depth as u64
                    {
                        continue;
                    }
                    let d2: f32 = (0..3).map(|a| (vp.p[a] - dep.p[a]).powi(2)).sum();
                    let r = pix[k as usize].r;
                    if (d2 as f64) <= r * r && same_side(vp, dep, r as f32) {
                        self.cands.push(Candidate {
                            vp: k,
                            wi: dep.wi,
                            beta: dep.beta,
                        });
                    }
                }
            }
            eval_deposits(
                ctx.tables,
                vps,
                &self.cands,
                ctx.unit as f32,
                &mut self.contrib,
            );
            for (c, v) in self.cands.iter().zip(&self.contrib) {
                let k = c.vp as usize;
                for (sum, &val) in sums.phi[k].iter().zip(v) {
                    let x = to_phi(val);
                    if x != 0 {
                        sum.fetch_add(x, Ordering::Relaxed);
                    }
                }
                sums.m[k].fetch_add(1, Ordering::Relaxed);
            }
            let td = Instant::now();
            compact_paths(
                &self.next,
                &self.next_rows,
                &mut self.rays,
                &mut self.rows,
                transmission,
                false,
            );
            st.t_intersect += (tb - ta).as_secs_f64();
            st.t_shade += (tc - tb).as_secs_f64();
            st.t_accumulate += (td - tc).as_secs_f64();
            st.t_extend += td.elapsed().as_secs_f64();
        }
    }
}

/// The SPPM integrator over one film.
struct Sppm<'a> {
    ctx: Ctx<'a>,
    tile: u32,
    width: u32,
    height: u32,
    vps: Vec<VisiblePoint>,
    ld_pass: Vec<[f32; 3]>,
    pix: Vec<PixelState>,
    phi: Vec<[AtomicI64; 3]>,
    m: Vec<AtomicU32>,
    grid: Grid,
    passes: u32,
    stats: StageStats,
    /// Bytes of the per-pixel arrays and the grid (reported).
    bytes: usize,
}

impl<'a> Sppm<'a> {
    fn new(
        tracer: &'a dyn Tracer,
        tables: &'a ShadeTables,
        s: &RenderSettings,
        mut film: FilmSampling,
        opts: SppmOptions,
    ) -> Self {
        // SPPM's camera and photon paths key their own hashes (seed, pass, index, bounce,
        // dimension): independent numbers, whatever the path tracer's sequence.
        film.sequence = crate::scene::desc::SampleSequence::Independent;
        let (w, h) = s.image_size();
        let np = w as usize * h as usize;
        let seed = seed_word(s.seed);
        Sppm {
            ctx: Ctx {
                tracer,
                tables,
                film,
                shade: ShadeParams {
                    seed,
                    max_depth: s.max_depth.unwrap_or(u32::MAX),
                    rr_depth: s.rr_depth,
                    offset: s.offset,
                    hide_emitters: s.hide_emitters,
                    sequence: crate::scene::desc::SampleSequence::Independent,
                    order: Default::default(),
                },
                // Photons: a seed word apart from the camera's (same hash, another word).
                photon_seed: hash_step(seed, 0x5350_504d),
                opts,
                unit: power_unit(tables).max(f64::MIN_POSITIVE),
                min_bounce: 1,
            },
            tile: s.tile,
            width: w,
            height: h,
            vps: vec![VisiblePoint::default(); np],
            ld_pass: vec![[0.0; 3]; np],
            pix: vec![
                PixelState {
                    ld: [0.0; 3],
                    tau: [0.0; 3],
                    n: 0.0,
                    r: opts.initial_radius as f64,
                };
                np
            ],
            phi: (0..np)
                .map(|_| [AtomicI64::new(0), AtomicI64::new(0), AtomicI64::new(0)])
                .collect(),
            m: (0..np).map(|_| AtomicU32::new(0)).collect(),
            grid: Grid::default(),
            passes: 0,
            stats: StageStats::default(),
            bytes: 0,
        }
    }

    /// The photon pass of pass `pass_index` over the current visible points and grid.
    fn photon_pass(&mut self, pool: &rayon::ThreadPool, pass_index: u32) {
        let ctx = &self.ctx;
        if ctx.tables.lights.is_empty() {
            return;
        }
        let total = ctx.opts.photons_per_pass;
        let chunks = total.div_ceil(PHOTON_CHUNK as u64);
        let sums = Sums {
            phi: &self.phi,
            m: &self.m,
        };
        let (grid, vps, pix) = (&self.grid, &self.vps, &self.pix);
        let ph_stats: Vec<StageStats> = pool.install(|| {
            (0..chunks)
                .into_par_iter()
                .map_init(PhotonWorker::default, |w, c| {
                    let mut st = StageStats::default();
                    let first = c * PHOTON_CHUNK as u64;
                    let n = (total - first).min(PHOTON_CHUNK as u64) as usize;
                    w.run(ctx, grid, vps, pix, &sums, first, n, pass_index, &mut st);
                    st
                })
                .collect()
        });
        for st in &ph_stats {
            self.stats.merge(st);
        }
    }

    /// Pixel k's estimate after `self.passes` passes.
    fn estimate(&self, k: usize) -> [f64; 3] {
        let np = self.passes.max(1) as f64;
        let s = &self.pix[k];
        let photons = self.ctx.opts.photons_per_pass as f64;
        let area = std::f64::consts::PI * s.r * s.r;
        [0, 1, 2].map(|c| s.ld[c] / np + s.tau[c] / (np * photons * area))
    }
}

impl Integrator for Sppm<'_> {
    type Worker = ();
    type TileOut = ();

    fn film(&self) -> Film {
        let mut film = Film::new(self.width, self.height, self.tile);
        // Each pixel is a density estimate, not a mean of samples.
        film.per_sample_sums = false;
        film
    }

    fn worker(&self) {}

    fn begin_pass(&mut self, pass: &Pass, pool: &rayon::ThreadPool) -> Result<()> {
        let pass_index = pass.samples.start;
        let ctx = &self.ctx;
        // 1. Camera pass.
        let cam_stats: Vec<StageStats> = pool.install(|| {
            self.vps
                .par_chunks_mut(CAMERA_CHUNK)
                .zip(self.ld_pass.par_chunks_mut(CAMERA_CHUNK))
                .enumerate()
                .map_init(CameraWorker::default, |w, (k, (vps, ld))| {
                    let mut st = StageStats::default();
                    w.run(ctx, k * CAMERA_CHUNK, pass_index, vps, ld, &mut st);
                    st
                })
                .collect()
        });
        for st in &cam_stats {
            self.stats.merge(st);
        }
        // 2. The grid over this pass's visible points.
        let t_grid = Instant::now();
        pool.install(|| self.grid.build(&self.vps, &self.pix));
        self.stats.t_extend += t_grid.elapsed().as_secs_f64();
        // 3. Photon pass.
        self.photon_pass(pool, pass_index);
        // 4. Per-pixel update.
        let ctx = &self.ctx;
        let alpha = ctx.opts.alpha as f64;
        let unit = ctx.unit;
        pool.install(|| {
            self.pix
                .par_iter_mut()
                .zip(self.vps.par_iter())
                .zip(self.ld_pass.par_iter())
                .zip(self.phi.par_iter())
                .zip(self.m.par_iter())
                .for_each(|((((s, vp), ld), phi), m)| {
                    for (a, &b) in s.ld.iter_mut().zip(ld) {
                        *a += b as f64;
                    }
                    let m = m.swap(0, Ordering::Relaxed) as f64;
                    let phi = phi
                        .each_ref()
                        .map(|x| x.swap(0, Ordering::Relaxed) as f64 / PHI_SCALE * unit);
                    if m > 0.0 && vp.material != NO_VP {
                        let n_new = s.n + alpha * m;
                        let r_new = s.r * (n_new / (s.n + m)).sqrt();
                        let shrink = (r_new / s.r).powi(2);
                        for ((t, &b), &p) in s.tau.iter_mut().zip(&vp.beta).zip(&phi) {
                            *t = (*t + b as f64 * p) * shrink;
                        }
                        s.n = n_new;
                        s.r = r_new;
                    }
                })
        });
        self.passes += 1;
        Ok(())
    }

    fn render_tile(&self, _: &mut (), _: &Pass, tile: &mut Tile) {
        let np = self.passes as f64;
        for (&p, sums) in tile.pixels.iter().zip(tile.sums.iter_mut()) {
            let l = self.estimate(p as usize);
            let mut out = PixelSums::default();
            for (c, &lc) in l.iter().enumerate() {
                let x = if lc.is_finite() { lc } else { 0.0 };
                out.sum[c] = to_fixed_fast(x * np);
                out.sum_sq[c] = to_fixed_fast(x * x * np);
            }
            *sums = out;
        }
    }

    fn end_pass(&mut self, _: &Pass, _: &mut Film, _: Vec<()>) {}

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

/// Refuse what SPPM cannot render correctly yet, naming the scene.
fn check_scene(world: &CompiledScene, tables: &ShadeTables, s: &RenderSettings) -> Result<()> {
    let src = &world.source;
    if s.first_sample != 0 {
        return Err(Error::new(format!(
            "{src}: sppm renders its passes in one process (an image is not a sum of passes): \
             --samples/--shard do not apply"
        )));
    }
    if let Some(l) = tables
        .lights
        .iter()
        .find(|l| l.kind == LIGHT_DIRECTIONAL || l.kind == LIGHT_ENV)
    {
        let what = if l.kind == LIGHT_ENV {
            "an environment map"
        } else {
            "a directional light"
        };
        return Err(Error::new(format!(
            "{src}: sppm emits photons only from area, point and spot lights; this scene has \
             {what} (use integrator path)"
        )));
    }
    if tables.features.background {
        return Err(Error::new(format!(
            "{src}: sppm emits no photons from the background, which lights this scene (set \
             [background] color = 0, or use integrator path)"
        )));
    }
    let a = s.sppm.alpha;
    if !(a > 0.0 && a < 1.0) {
        return Err(Error::new(format!(
            "{src}: sppm alpha {a}: expected (0, 1)"
        )));
    }
    if let Some(r) = s.sppm.initial_radius {
        if !(r > 0.0 && r.is_finite()) {
            return Err(Error::new(format!(
                "{src}: sppm initial radius {r}: expected a positive number"
            )));
        }
    }
    Ok(())
}

/// What an SPPM render reports beside the film.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SppmReport {
    pub options: SppmOptions,
    /// Bytes of the per-pixel arrays and the last pass's grid.
    pub bytes: usize,
}

/// Render `world` by SPPM with `tracer` answering ray queries: `s.spp` passes, one camera
/// sample per pixel each.
pub fn render(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    render_report(world, tracer, s, observer).map(|r| r.0)
}

/// [`render`], with the resolved options and memory.
pub fn render_report(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<(Rendered, SppmReport)> {
    s.validate(&world.source)?;
    let tables = ShadeTables::new(world);
    check_scene(world, &tables, s)?;
    let film = s.film_sampling(world);
    let opts = options(&tables, s, &film);
    let (w, h) = s.image_size();
    let np = w as usize * h as usize;
    let mut it = Sppm::new(tracer, &tables, s, film, opts);
    let mut ds = s.driver();
    ds.pass_spp = 1;
    let d = drive(&mut it, &ds, observer)?;
    let bytes = np * BYTES_PER_VISIBLE_POINT + it.grid.bytes();
    it.bytes = bytes;
    Ok((
        Rendered {
            film: d.film,
            stats: it.stats,
            wall_seconds: d.wall_seconds,
            threads: d.threads,
            cancelled: d.cancelled,
        },
        SppmReport {
            options: opts,
            bytes,
        },
    ))
}

/// One photon pass's estimate at given points (the density-estimation test, issue 17): each
/// point (p, unit normal n) is a visible point of material row `material` seen along n with
/// throughput 1 and gather radius `radius`; `photons` photons of pass 0 are traced (on
/// `threads` workers) and deposit from `min_bounce` scatterings on (0: also their first hits,
/// the direct light). Returns per point the radiance estimate β·Φ/(N·π·r²) and the photon
/// count M.
#[allow(clippy::too_many_arguments)]
pub fn photon_estimate_at(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    points: &[([f32; 3], [f32; 3])],
    material: u32,
    radius: f64,
    photons: u64,
    min_bounce: u32,
) -> Result<Vec<([f64; 3], u32)>> {
    let tables = ShadeTables::new(world);
    check_scene(world, &tables, s)?;
    if material as usize >= tables.materials.len() {
        return Err(Error::new(format!("material {material} out of range")));
    }
    let opts = SppmOptions {
        photons_per_pass: photons.clamp(1, MAX_PHOTONS),
        initial_radius: radius as f32,
        alpha: s.sppm.alpha,
    };
    let sz = RenderSettings {
        width: points.len().max(1) as u32,
        height: 1,
        crop: None,
        ..s.clone()
    };
    let mut it = Sppm::new(tracer, &tables, &sz, sz.film_sampling(world), opts);
    it.ctx.min_bounce = min_bounce;
    for (k, &(p, n)) in points.iter().enumerate() {
        let nn = luch_kernels::lanes::V3::splat(n);
        let (t, _) = luch_kernels::sampling::onb(&nn);
        it.vps[k] = VisiblePoint {
            p,
            n,
            ng: n,
            both_sides: false,
            t: [t.x.as_array()[0], t.y.as_array()[0], t.z.as_array()[0]],
            wo: [0.0, 0.0, 1.0],
            beta: [1.0; 3],
            uv: [0.0; 2],
            material,
            vertex: 1,
        };
        it.pix[k].r = radius;
    }
    let pool = super::worker_pool(s.threads)?;
    pool.install(|| it.grid.build(&it.vps, &it.pix));
    it.photon_pass(&pool, 0);
    let area = std::f64::consts::PI * radius * radius;
    let unit = it.ctx.unit;
    Ok((0..points.len())
        .map(|k| {
            let phi = it.phi[k]
                .each_ref()
                .map(|x| x.load(Ordering::Relaxed) as f64 / PHI_SCALE * unit);
            (
                phi.map(|x| x / (photons as f64 * area)),
                it.m[k].load(Ordering::Relaxed),
            )
        })
        .collect())
}

/// SPPM's camera pass alone (the denoiser AOVs, `integrator::denoise`): the first non-delta
/// vertex of camera sample `sample` of every image pixel into `vps` (image order; `ld` gets
/// the chains' direct light, unused there), on `pool`. Depth unlimited, emitters shown.
#[allow(clippy::too_many_arguments)]
pub(crate) fn camera_vertices(
    tracer: &dyn Tracer,
    tables: &ShadeTables,
    s: &RenderSettings,
    mut film: FilmSampling,
    sample: u32,
    pool: &rayon::ThreadPool,
    vps: &mut [VisiblePoint],
    ld: &mut [[f32; 3]],
) {
    film.sequence = crate::scene::desc::SampleSequence::Independent;
    let ctx = Ctx {
        tracer,
        tables,
        film,
        shade: ShadeParams {
            seed: seed_word(s.seed),
            max_depth: u32::MAX,
            rr_depth: s.rr_depth,
            offset: s.offset,
            hide_emitters: false,
            sequence: crate::scene::desc::SampleSequence::Independent,
            order: Default::default(),
        },
        photon_seed: 0,
        opts: SppmOptions {
            photons_per_pass: 1,
            initial_radius: 1.0,
            alpha: 0.5,
        },
        unit: 1.0,
        min_bounce: 1,
    };
    pool.install(|| {
        vps.par_chunks_mut(CAMERA_CHUNK)
            .zip(ld.par_chunks_mut(CAMERA_CHUNK))
            .enumerate()
            .for_each_init(CameraWorker::default, |w, (k, (vps, ld))| {
                let mut st = StageStats::default();
                w.run(&ctx, k * CAMERA_CHUNK, sample, vps, ld, &mut st);
            })
    });
}
