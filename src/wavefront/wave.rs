//! The wave loop: generate → (intersect → shade → route → occlude → compact)* until no path is
//! left, for one tile's pixels × a range of samples. Compute lives in the stage modules; this
//! module only decides which queue feeds which stage, and times them.
//!
//! A wave's slots enumerate (sample, pixel) sample-major, and the wave's radiances are added to
//! the tile's accumulators in slot order after the wave ends, so every pixel receives its
//! samples in sample order whatever the wave size: images are bit-identical across wave
//! sizes, tile sizes and thread counts.

use super::extend::{compact_paths, compact_shadow_rays};
use super::generate::generate_camera_rays;
use super::generate::FilmSampling;
use super::intersect::intersect_closest;
use super::occlude::trace_shadow_rays;
use super::paths::{PathRows, PathState, ShadowQueue};
use super::shade::{shade_hits, ShadeCounts, ShadeIo, ShadeOrder, ShadeParams, ShadeTables};
use super::sort::{sort_by_material, worth_sorting, SortScratch};
use crate::accel::tracer::Tracer;
use crate::film::PixelSums;
use crate::ray::queue::{HitQueue, RayQueue};
use std::ops::Range;
use std::time::Instant;

/// Time (seconds, summed over workers) and work per stage.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageStats {
    pub t_generate: f64,
    pub t_intersect: f64,
    pub t_shade: f64,
    /// Sorting the queue by material before shading (`ShadeOrder::Sorted`; 0 otherwise).
    pub t_sort: f64,
    pub t_occlude: f64,
    pub t_extend: f64,
    pub t_accumulate: f64,
    pub rays_primary: u64,
    pub rays_secondary: u64,
    pub rays_shadow: u64,
    /// Paths alive when entering intersect at bounce b (b = 0: camera rays).
    pub alive_per_bounce: Vec<u64>,
    pub samples: u64,
    /// Samples whose radiance was not finite (dropped; should stay 0).
    pub non_finite: u64,
    /// What the shading stage ran (per material kind, light samples, analytic normals, ...).
    pub shade: ShadeCounts,
}

impl StageStats {
    pub fn merge(&mut self, o: &StageStats) {
        self.t_generate += o.t_generate;
        self.t_intersect += o.t_intersect;
        self.t_shade += o.t_shade;
        self.t_sort += o.t_sort;
        self.t_occlude += o.t_occlude;
        self.t_extend += o.t_extend;
        self.t_accumulate += o.t_accumulate;
        self.rays_primary += o.rays_primary;
        self.rays_secondary += o.rays_secondary;
        self.rays_shadow += o.rays_shadow;
        if self.alive_per_bounce.len() < o.alive_per_bounce.len() {
            self.alive_per_bounce.resize(o.alive_per_bounce.len(), 0);
        }
        for (a, b) in self.alive_per_bounce.iter_mut().zip(&o.alive_per_bounce) {
            *a += b;
        }
        self.samples += o.samples;
        self.non_finite += o.non_finite;
        self.shade.merge(&o.shade);
    }

    /// Count `alive` paths (or rays) entering intersect at bounce (depth) `bounce`; bounces
    /// from `MAX_TRACKED_BOUNCES` on are not tracked (the histogram stays bounded however
    /// deep a chain goes).
    pub fn count_alive(&mut self, bounce: usize, alive: u64) {
        if bounce < MAX_TRACKED_BOUNCES {
            if self.alive_per_bounce.len() <= bounce {
                self.alive_per_bounce.resize(bounce + 1, 0);
            }
            self.alive_per_bounce[bounce] += alive;
        }
    }

    /// Sum of the stage times (worker-seconds).
    pub fn t_stages(&self) -> f64 {
        self.t_generate
            + self.t_intersect
            + self.t_shade
            + self.t_sort
            + self.t_occlude
            + self.t_extend
            + self.t_accumulate
    }
}

/// Everything a wave reads and nobody writes.
pub struct WaveContext<'a> {
    pub tracer: &'a dyn Tracer,
    pub tables: &'a ShadeTables,
    /// The camera, film and crop window (tiles hold pixels of the window's image).
    pub film: FilmSampling,
    pub shade: ShadeParams,
    /// Path slots per wave (queue capacity).
    pub wave_paths: usize,
}

/// One worker's queues, reused wave after wave (no allocation once they have grown).
#[derive(Default)]
pub struct Wave {
    paths: PathState,
    rays: RayQueue,
    rows: PathRows,
    next: RayQueue,
    next_rows: PathRows,
    hits: HitQueue,
    /// The queue sorted by material (`ShadeOrder::Sorted`).
    sorted_rays: RayQueue,
    sorted_hits: HitQueue,
    sorted_rows: PathRows,
    sort: SortScratch,
    candidates: ShadowQueue,
    shadow: ShadowQueue,
    occluded: Vec<u8>,
    /// The current tile's pixels in the full film: index (the RNG key), column and row as
    /// f32 (one entry per tile pixel).
    tile_key: Vec<u32>,
    tile_x: Vec<f32>,
    tile_y: Vec<f32>,
}

/// Bounces (depths) tracked in `StageStats::alive_per_bounce`, for every integrator.
pub const MAX_TRACKED_BOUNCES: usize = 64;

impl Wave {
    pub fn new() -> Self {
        Self::default()
    }

    /// Render `samples` of the image pixels `pixels` (indices into the crop window's image),
    /// adding into `acc[j]` for `pixels[j]`.
    pub fn render_tile(
        &mut self,
        ctx: &WaveContext,
        pixels: &[u32],
        samples: Range<u32>,
        acc: &mut [PixelSums],
        stats: &mut StageStats,
    ) {
        let cap = ctx.wave_paths.max(1);
        let total = pixels.len() * samples.len();
        // Film pixels once per tile (one division per pixel, not per sample).
        ctx.film.film_pixels(
            pixels,
            &mut self.tile_key,
            &mut self.tile_x,
            &mut self.tile_y,
        );
        let mut first = 0usize;
        while first < total {
            let n = cap.min(total - first);
            self.run_wave(ctx, samples.start, first, n, acc, stats);
            first += n;
        }
    }

    /// Slots `first..first + n` of the (sample-major) enumeration of the tile's work.
    fn run_wave(
        &mut self,
        ctx: &WaveContext,
        sample0: u32,
        first: usize,
        n: usize,
        acc: &mut [PixelSums],
        stats: &mut StageStats,
    ) {
        let t0 = Instant::now();
        self.paths.start_samples(
            &self.tile_key,
            &self.tile_x,
            &self.tile_y,
            sample0,
            first,
            n,
        );
        generate_camera_rays(
            &ctx.film,
            ctx.shade.seed,
            &self.paths,
            n,
            &mut self.rays,
            &mut self.rows,
        );
        if ctx.tables.features.transmission() {
            // Fresh paths have refracted nowhere yet (the column is only used with glass).
            self.rows.eta2[..n].fill(1.0);
        }
        if let Some(c) = &ctx.tables.cones {
            // Camera cones: zero width at the eye, a pixel's angle.
            self.rows.cone_w[..n].fill(0.0);
            self.rows.cone_g[..n].fill(c.gamma0);
        }
        stats.rays_primary += n as u64;
        stats.samples += n as u64;
        let t1 = Instant::now();
        stats.t_generate += (t1 - t0).as_secs_f64();

        let sort = ctx.shade.order == ShadeOrder::Sorted && worth_sorting(&ctx.tables.features);
        let mut bounce = 0usize;
        while !self.rays.is_empty() {
            let alive = self.rays.len() as u64;
            stats.count_alive(bounce, alive);
            if bounce > 0 {
                stats.rays_secondary += alive;
            }
            let ta = Instant::now();
            intersect_closest(ctx.tracer, &self.rays, &mut self.hits);
            let t_hit = Instant::now();
            stats.t_intersect += (t_hit - ta).as_secs_f64();
            let sorted = sort
                && sort_by_material(
                    ctx.tables,
                    &self.rays,
                    &self.hits,
                    &self.rows,
                    &mut self.sort,
                    &mut self.sorted_rays,
                    &mut self.sorted_hits,
                    &mut self.sorted_rows,
                );
            let tb = Instant::now();
            if sort {
                stats.t_sort += (tb - t_hit).as_secs_f64();
            }
            let (rays, hits, rows) = if sorted {
                (&self.sorted_rays, &self.sorted_hits, &self.sorted_rows)
            } else {
                (&self.rays, &self.hits, &self.rows)
            };
            shade_hits(
                ctx.tables,
                &ctx.shade,
                ShadeIo {
                    rays,
                    hits,
                    rows,
                    paths: &mut self.paths,
                    next: &mut self.next,
                    next_rows: &mut self.next_rows,
                    shadow: &mut self.candidates,
                    counts: &mut stats.shade,
                },
            );
            let tc = Instant::now();
            let ns = compact_shadow_rays(&self.candidates, &mut self.shadow);
            let td = Instant::now();
            trace_shadow_rays(
                ctx.tracer,
                &self.shadow,
                &mut self.occluded,
                &mut self.paths,
            );
            stats.rays_shadow += ns as u64;
            let te = Instant::now();
            compact_paths(
                &self.next,
                &self.next_rows,
                &mut self.rays,
                &mut self.rows,
                ctx.tables.features.transmission(),
                ctx.tables.cones.is_some(),
            );
            let tf = Instant::now();
            stats.t_shade += (tc - tb).as_secs_f64();
            stats.t_extend += (td - tc).as_secs_f64() + (tf - te).as_secs_f64();
            stats.t_occlude += (te - td).as_secs_f64();
            bounce += 1;
        }

        // Add the wave's radiances to the pixels, in slot order (= sample order per pixel).
        let tg = Instant::now();
        stats.non_finite += self.paths.accumulate(first, n, acc);
        stats.t_accumulate += tg.elapsed().as_secs_f64();
    }
}
