//! The wavefront path tracer over a whole film: passes of samples, rayon over tiles, one
//! `Wave` (set of queues) per worker. Unidirectional path tracing with next-event estimation
//! and MIS, Russian roulette, Mitsuba's depth convention (see `wavefront::shade`).

use crate::accel::tracer::Tracer;
use crate::film::Film;
use crate::scene::world::World;
use crate::wavefront::generate::{seed_word, FilmSampling};
use crate::wavefront::shade::{ShadeParams, ShadeTables, SpawnOffset};
use crate::wavefront::wave::{StageStats, Wave, WaveContext};
use crate::Result;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// How to render (defaults: the scene's spp and depth, 16×16 tiles, 4096 paths per wave).
#[derive(Clone, Debug)]
pub struct PathSettings {
    pub spp: u32,
    /// Mitsuba's max_depth; None = unlimited.
    pub max_depth: Option<u32>,
    pub rr_depth: u32,
    pub seed: u64,
    /// Worker threads (None = rayon's default: all cores).
    pub threads: Option<usize>,
    /// Tile edge in pixels.
    pub tile: u32,
    /// Path slots per wave (queue capacity per worker).
    pub wave_paths: usize,
    /// Samples per pass: the film is complete (and can be written) after each pass.
    pub pass_spp: u32,
    /// How spawned rays leave their surface.
    pub offset: SpawnOffset,
}

impl PathSettings {
    pub fn for_world(w: &World) -> Self {
        Self {
            spp: w.spp,
            max_depth: w.max_depth,
            rr_depth: w.rr_depth,
            seed: 0,
            threads: None,
            tile: 16,
            wave_paths: 4096,
            pass_spp: w.spp,
            offset: SpawnOffset::default(),
        }
    }
}

/// A finished render: the film, the per-stage statistics and the wall-clock time.
pub struct Rendered {
    pub film: Film,
    pub stats: StageStats,
    pub wall_seconds: f64,
    pub threads: usize,
}

/// Progress callbacks: `tile_done(done, total)` from workers, `pass_done(film, stats)` on the
/// calling thread between passes (for progressive output).
pub struct Observer<'a> {
    pub tile_done: &'a (dyn Fn(usize, usize) + Sync),
    pub pass_done: &'a mut dyn FnMut(&Film, &StageStats),
}

/// Render `world` with `tracer` answering ray queries.
pub fn render(
    world: &World,
    tracer: &dyn Tracer,
    s: &PathSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    let pool = super::worker_pool(s.threads)?;
    let tables = ShadeTables::new(world);
    let ctx = WaveContext {
        tracer,
        tables: &tables,
        film: FilmSampling::of(world),
        width: world.width,
        height: world.height,
        shade: ShadeParams {
            seed: seed_word(s.seed),
            max_depth: s.max_depth.unwrap_or(u32::MAX),
            rr_depth: s.rr_depth,
            offset: s.offset,
        },
        wave_paths: s.wave_paths,
    };
    let mut film = Film::new(world.width, world.height, s.tile);
    let mut stats = StageStats::default();
    let start = Instant::now();
    let pass = s.pass_spp.clamp(1, s.spp.max(1));
    let passes = s.spp.div_ceil(pass) as usize;
    let total_tiles = film.tiles.len() * passes;
    let done = AtomicUsize::new(0);
    let mut observer = observer;
    let tile_done = observer.as_ref().map(|o| o.tile_done);
    let mut s0 = 0u32;
    while s0 < s.spp {
        let s1 = (s0 + pass).min(s.spp);
        let per_tile: Vec<StageStats> = pool.install(|| {
            film.tiles
                .par_iter_mut()
                .map_init(Wave::new, |wave, tile| {
                    let mut st = StageStats::default();
                    wave.render_tile(&ctx, &tile.pixels, s0..s1, &mut tile.sums, &mut st);
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(f) = tile_done {
                        f(d, total_tiles);
                    }
                    st
                })
                .collect()
        });
        for st in &per_tile {
            stats.merge(st);
        }
        film.spp = s1;
        if let Some(o) = observer.as_mut() {
            (o.pass_done)(&film, &stats);
        }
        s0 = s1;
    }
    Ok(Rendered {
        film,
        stats,
        wall_seconds: start.elapsed().as_secs_f64(),
        threads: pool.current_num_threads(),
    })
}
