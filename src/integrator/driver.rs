//! The render driver, once for every integrator: the worker pool, the film's tiles, passes of
//! samples, rayon over tiles with one worker state per thread, progress, the observer and a
//! cancel checked between passes. What an estimate is lives in the [`Integrator`]s (path,
//! Whitted, the primary-hit AOV pass); this module only decides who works on which tile when.
//!
//! Determinism: a tile's work depends only on the tile and the pass, and the per-tile outputs
//! are handed to [`Integrator::end_pass`] in tile order, whatever thread ran them, so anything
//! merged there (statistics, splats to arbitrary pixels) is merged in a fixed order.

use super::worker_pool;
use crate::film::{Film, Tile};
use crate::wavefront::wave::StageStats;
use crate::Result;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::Instant;

/// One pass of the driver: every tile renders `samples` of its pixels.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pass {
    /// 0, 1, ... in render order.
    pub index: usize,
    /// The sample indices of this pass (consecutive passes tile `0..spp`).
    pub samples: Range<u32>,
}

/// How an estimator plugs into [`drive`]. The driver calls, per pass: [`begin_pass`] on the
/// calling thread (a whole-scene pre-pass goes here, e.g. SPPM's photon pass, run on the
/// pool it is given), then [`render_tile`] for every tile on the workers, then [`end_pass`]
/// on the calling thread with the tiles' outputs in tile order (statistics, or a light
/// tracer's splats, merged deterministically).
///
/// [`begin_pass`]: Integrator::begin_pass
/// [`render_tile`]: Integrator::render_tile
/// [`end_pass`]: Integrator::end_pass
pub trait Integrator: Sync {
    /// One worker thread's scratch (its queues), made once per worker and reused tile after
    /// tile.
    type Worker: Send;
    /// What one tile reports beside the sums it adds into its own pixels.
    type TileOut: Send;

    /// The film the render accumulates into; its tiles are the driver's work items (path and
    /// Whitted: `Film::new(width, height, tile)`; the AOV pass: its trace-order chunks).
    fn film(&self) -> Film;

    /// A fresh worker state.
    fn worker(&self) -> Self::Worker;

    /// Before the tiles of `pass` run (default: nothing).
    fn begin_pass(&mut self, pass: &Pass, pool: &rayon::ThreadPool) -> Result<()> {
        let _ = (pass, pool);
        Ok(())
    }

    /// Render `pass.samples` of `tile.pixels`, adding into `tile.sums` (same index).
    fn render_tile(&self, worker: &mut Self::Worker, pass: &Pass, tile: &mut Tile)
        -> Self::TileOut;

    /// After every tile of `pass`: `outs[k]` is tile k's output. `film.spp` is already
    /// `pass.samples.end`; an integrator that splats adds its splats to `film` here.
    fn end_pass(&mut self, pass: &Pass, film: &mut Film, outs: Vec<Self::TileOut>);

    /// The statistics so far (shown to the observer after each pass).
    fn stats(&self) -> &StageStats;
}

/// Progress callbacks and a cancel flag: `tile_done(done, total)` from the workers,
/// `pass_done(film, stats)` on the calling thread after each pass (for progressive output),
/// and `cancel`, read before each pass: once it is set, the render stops and returns the film
/// of the passes done so far, marked cancelled.
pub struct Observer<'a> {
    pub tile_done: &'a (dyn Fn(usize, usize) + Sync),
    pub pass_done: &'a mut dyn FnMut(&Film, &StageStats),
    pub cancel: Option<&'a AtomicBool>,
}

/// How many samples, in passes of how many, on how many threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DriverSettings {
    /// Render sample indices `first_sample..spp` of every pixel (0..spp for a whole render;
    /// a farm shard, `--samples A:B`, renders A..B).
    pub first_sample: u32,
    pub spp: u32,
    /// Samples per pass (clamped to 1..=spp): the film is complete after each pass.
    pub pass_spp: u32,
    /// Worker threads (None = rayon's default: all cores).
    pub threads: Option<usize>,
}

impl DriverSettings {
    /// The passes: `first_sample..spp` cut into runs of `pass_spp` samples (the last one
    /// shorter).
    pub fn passes(&self) -> Vec<Pass> {
        let pass = self.pass_spp.clamp(1, self.spp.max(1));
        (self.first_sample.min(self.spp)..self.spp)
            .step_by(pass as usize)
            .enumerate()
            .map(|(index, s0)| Pass {
                index,
                samples: s0..(s0 + pass).min(self.spp),
            })
            .collect()
    }
}

/// What [`drive`] returns beside the integrator's own totals.
pub struct Driven {
    pub film: Film,
    pub wall_seconds: f64,
    pub threads: usize,
    /// The observer's cancel flag stopped the render before its last pass (`film.spp` says
    /// how many samples it holds).
    pub cancelled: bool,
}

/// Run `integrator` over its film in the passes of `s`.
pub fn drive<I: Integrator>(
    integrator: &mut I,
    s: &DriverSettings,
    observer: Option<Observer>,
) -> Result<Driven> {
    let pool = worker_pool(s.threads)?;
    let mut film = integrator.film();
    film.first_sample = s.first_sample.min(s.spp);
    let start = Instant::now();
    let passes = s.passes();
    let total_tiles = film.tiles.len() * passes.len();
    let done = AtomicUsize::new(0);
    let mut observer = observer;
    let tile_done = observer.as_ref().map(|o| o.tile_done);
    let cancel = observer.as_ref().and_then(|o| o.cancel);
    let mut cancelled = false;
    for pass in &passes {
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            cancelled = true;
            break;
        }
        integrator.begin_pass(pass, &pool)?;
        let it: &I = integrator;
        let outs: Vec<I::TileOut> = pool.install(|| {
            film.tiles
                .par_iter_mut()
                .map_init(
                    || it.worker(),
                    |worker, tile| {
                        let out = it.render_tile(worker, pass, tile);
                        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                        if let Some(f) = tile_done {
                            f(d, total_tiles);
                        }
                        out
                    },
                )
                .collect()
        });
        film.spp = pass.samples.end - film.first_sample;
        integrator.end_pass(pass, &mut film, outs);
        if let Some(o) = observer.as_mut() {
            (o.pass_done)(&film, integrator.stats());
        }
    }
    Ok(Driven {
        film,
        wall_seconds: start.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
        cancelled,
    })
}
