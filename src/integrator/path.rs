//! The wavefront path tracer over a whole film: passes of samples, rayon over tiles, one
//! `Wave` (set of queues) per worker. Unidirectional path tracing with next-event estimation
//! and MIS, Russian roulette, Mitsuba's depth convention (see `wavefront::shade`).

use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::Film;
use crate::scene::world::World;
use crate::wavefront::generate::seed_word;
use crate::wavefront::shade::{ShadeParams, ShadeTables};
use crate::wavefront::wave::{StageStats, Wave, WaveContext};
use crate::Result;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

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
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    s.validate(&world.source)?;
    let pool = super::worker_pool(s.threads)?;
    let tables = ShadeTables::new(world);
    let ctx = WaveContext {
        tracer,
        tables: &tables,
        film: s.film_sampling(world),
        width: s.width,
        height: s.height,
        shade: ShadeParams {
            seed: seed_word(s.seed),
            max_depth: s.max_depth.unwrap_or(u32::MAX),
            rr_depth: s.rr_depth,
            offset: s.offset,
        },
        wave_paths: s.wave_paths,
    };
    let mut film = Film::new(s.width, s.height, s.tile);
    let mut stats = StageStats::default();
    let start = Instant::now();
    let pass = s.pass();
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
