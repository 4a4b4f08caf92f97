//! The wavefront path tracer as an [`Integrator`]: one `Wave` (set of queues) per worker, a
//! tile's pixels × a pass's samples per call. Unidirectional path tracing with next-event
//! estimation and MIS, Russian roulette, Mitsuba's depth convention (see `wavefront::shade`).

use super::driver::{drive, Integrator, Pass};
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::{Film, Tile};
use crate::scene::compiled::{CompiledScene, LightKind};
use crate::scene::desc::{LightSampling, TextureFilter};
use crate::wavefront::generate::seed_word;
use crate::wavefront::shade::cones::ConeTables;
use crate::wavefront::shade::{ShadeParams, ShadeTables};
use crate::wavefront::wave::{StageStats, Wave, WaveContext};
use crate::Result;

pub use super::driver::Observer;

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
        let (w, h) = self.ctx.film.image_size();
        Film::new(w, h, self.tile)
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
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    s.validate(&world.source)?;
    let mut tables = ShadeTables::new(world);
    if s.light_sampling != LightSampling::Fixed {
        let group: Vec<_> = (0..world.lights.len())
            .map(|k| world.emitter_of(k))
            .collect();
        let emitters = {
            let mut g: Vec<_> = (0..world.lights.len())
                .filter(|&k| {
                    !matches!(
                        world.lights[k].kind,
                        LightKind::Directional { .. } | LightKind::Env
                    )
                })
                .map(|k| group[k])
                .collect();
            g.sort_unstable();
            g.dedup();
            g.len()
        };
        if s.light_sampling == LightSampling::Tree || emitters >= LightSampling::AUTO_TREE_EMITTERS
        {
            tables.light_tree =
                crate::wavefront::shade::light_tree::LightTree::build(&tables.lights, &group);
        }
    }
    let film = s.film_sampling(world);
    if s.texture_filter == TextureFilter::Cone && tables.features.textured {
        tables.cones = Some(ConeTables::build(
            world,
            &tables,
            film.height,
            film.camera.tan_half_fov,
            s.spp,
        ));
    }
    let mut it = PathTracer {
        ctx: WaveContext {
            tracer,
            tables: &tables,
            film,
            shade: ShadeParams {
                seed: seed_word(s.seed),
                max_depth: s.max_depth.unwrap_or(u32::MAX),
                rr_depth: s.rr_depth,
                offset: s.offset,
                hide_emitters: s.hide_emitters,
                sequence: s.sequence,
                order: s.shade_order,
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
