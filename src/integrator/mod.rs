//! Integrators: how radiance estimates are formed. `driver` runs any of them over a film
//! (pool, tiles, passes, progress, cancel); `path` is the wavefront path tracer, `whitted`
//! the seed's backward ray tracer (issue 6), `aov` the primary-hit images (depth and
//! primitive id per pixel centre). `settings` holds [`RenderSettings`], how to render, apart
//! from the scene. [`render`] runs the integrator the settings name.

pub mod aov;
pub mod batches;
pub mod bdpt;
pub mod denoise;
pub mod driver;
pub mod mlt;
pub mod path;
pub mod pixar;
pub mod settings;
pub mod sppm;
pub mod whitted;

use crate::accel::tracer::Tracer;
use crate::scene::compiled::CompiledScene;
use crate::scene::desc::IntegratorKind;
use crate::{Error, Result};
pub use driver::Observer;
use path::Rendered;
pub use settings::RenderSettings;
use whitted::RayCounts;

/// The most worker threads a pool may have (`--threads`): far past any useful count on one
/// machine, and low enough that a typo (`--threads 100000000`) is refused instead of spawning
/// threads until the process is killed.
pub const MAX_THREADS: usize = 1024;

/// The rayon pool a render runs on: `threads` workers (1..=[`MAX_THREADS`]), or one per core.
pub fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n > MAX_THREADS {
            return Err(Error::new(format!(
                "{n} worker threads: at most {MAX_THREADS}"
            )));
        }
        pool = pool.num_threads(n.max(1));
    }
    pool.build()
        .map_err(|e| Error::new(format!("cannot start worker threads: {e}")))
}

/// A finished render of either integrator; `rays` holds Whitted's rays per kind per depth.
pub struct Run {
    pub rendered: Rendered,
    pub rays: Option<RayCounts>,
    /// SPPM: its resolved options and memory.
    pub sppm: Option<sppm::SppmReport>,
    /// MLT: its options, normalisation and acceptance.
    pub mlt: Option<mlt::MltReport>,
}

/// Render `world` with `tracer` answering ray queries, by the integrator `s` names (the one
/// place that dispatches on it).
pub fn render(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Run> {
    match s.integrator {
        IntegratorKind::Path => Ok(Run {
            rendered: path::render(world, tracer, s, observer)?,
            rays: None,
            sppm: None,
            mlt: None,
        }),
        IntegratorKind::Sppm => {
            let (rendered, rep) = sppm::render_report(world, tracer, s, observer)?;
            Ok(Run {
                rendered,
                rays: None,
                sppm: Some(rep),
                mlt: None,
            })
        }
        IntegratorKind::Bdpt => Ok(Run {
            rendered: bdpt::render(world, tracer, s, observer)?,
            rays: None,
            sppm: None,
            mlt: None,
        }),
        IntegratorKind::Mlt => {
            let (rendered, rep) = mlt::render_report(world, tracer, s, observer)?;
            Ok(Run {
                rendered,
                rays: None,
                sppm: None,
                mlt: Some(rep),
            })
        }
        IntegratorKind::Whitted => {
            let r = whitted::render(world, tracer, s, observer)?;
            Ok(Run {
                rendered: r.rendered,
                rays: Some(r.rays),
                sppm: None,
                mlt: None,
            })
        }
    }
}
