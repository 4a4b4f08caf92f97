//! The wavefront path tracer as an [`Integrator`]: one `Wave` (set of queues) per worker, a
//! tile's pixels × a pass's samples per call. Unidirectional path tracing with next-event
//! estimation and MIS, Russian roulette, Mitsuba's depth convention (see `wavefront::shade`).

use super::driver::{drive, DriverSettings, Integrator, Pass};
use crate::film::{Film, Tile};
use crate::scene::world::World;
use crate::wavefront::generate::{seed_word, FilmSampling};
use crate::wavefront::intersect::Tracer;
use crate::wavefront::shade::{ShadeParams, ShadeTables, SpawnOffset};
use crate::wavefront::wave::{StageStats, Wave, WaveContext};
use crate::Result;

pub use super::driver::Observer;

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

    /// The driver's part of the settings.
    pub fn driver(&self) -> DriverSettings {
        DriverSettings {
            spp: self.spp,
            pass_spp: self.pass_spp,
            threads: self.threads,
        }
    }
}

/// A finished render: the film, the per-stage statistics and the wall-clock time.
pub struct Rendered {
    pub film: Film,
    pub stats: StageStats,
    pub wall_seconds: f64,
    pub threads: usize,
    /// The observer cancelled the render: `film` holds the passes done before.
    pub cancelled: bool,
}

/// The path tracer over one film.
struct PathTracer<'a> {
    ctx: WaveContext<'a>,
    tile: u32,
    stats: StageStats,
}

impl Integrator for PathTracer<'_> {
    type Worker = Wave;
    type TileOut = StageStats;

    fn film(&self) -> Film {
        Film::new(self.ctx.width, self.ctx.height, self.tile)
    }

    fn worker(&self) -> Wave {
        Wave::new()
    }

    fn render_tile(&self, wave: &mut Wave, pass: &Pass, tile: &mut Tile) -> StageStats {
        let mut st = StageStats::default();
        wave.render_tile(
            &self.ctx,
            &tile.pixels,
            pass.samples.clone(),
            &mut tile.sums,
            &mut st,
        );
        st
    }

    fn end_pass(&mut self, _: &Pass, _: &mut Film, outs: Vec<StageStats>) {
        for st in &outs {
            self.stats.merge(st);
        }
    }

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

/// Render `world` with `tracer` answering ray queries.
pub fn render(
    world: &World,
    tracer: &dyn Tracer,
    s: &PathSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    let tables = ShadeTables::new(world);
    let film = FilmSampling::of(world);
    let mut it = PathTracer {
        ctx: WaveContext {
            tracer,
            tables: &tables,
            film,
            width: film.width,
            height: film.height,
            shade: ShadeParams {
                seed: seed_word(s.seed),
                max_depth: s.max_depth.unwrap_or(u32::MAX),
                rr_depth: s.rr_depth,
                offset: s.offset,
            },
            wave_paths: s.wave_paths,
        },
        tile: s.tile,
        stats: StageStats::default(),
    };
    let d = drive(&mut it, &s.driver(), observer)?;
    Ok(Rendered {
        film: d.film,
        stats: it.stats,
        wall_seconds: d.wall_seconds,
        threads: d.threads,
        cancelled: d.cancelled,
    })
}
