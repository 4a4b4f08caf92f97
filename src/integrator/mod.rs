//! Integrators: how radiance estimates are formed. `driver` runs any of them over a film
//! (pool, tiles, passes, progress, cancel); `path` is the wavefront path tracer, `whitted`
//! the seed's backward ray tracer (issue 6), `aov` the primary-hit images (depth and
//! primitive id per pixel centre). [`render`] runs the one the scene names.

pub mod aov;
pub mod driver;
pub mod path;
pub mod whitted;

use crate::scene::desc::IntegratorKind;
use crate::scene::world::World;
use crate::wavefront::intersect::Tracer;
use crate::wavefront::shade::SpawnOffset;
use crate::{Error, Result};
pub use driver::Observer;
use path::{PathSettings, Rendered};
use whitted::{RayCounts, WhittedSettings};

/// The rayon pool a render runs on: `threads` workers (at least 1), or one per core.
pub fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n.max(1));
    }
    pool.build()
        .map_err(|e| Error::new(format!("cannot start worker threads: {e}")))
}

/// What a caller chooses beside the scene (the rest comes from the scene's settings).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunOptions {
    pub seed: u64,
    /// Worker threads (None = all cores).
    pub threads: Option<usize>,
    /// How the path tracer's spawned rays leave their surface (Whitted has its own rule).
    pub offset: SpawnOffset,
    /// Samples per pixel instead of the scene's.
    pub spp: Option<u32>,
    /// Small passes (about 1/64 of the samples each) so that a complete film exists often.
    pub progressive: bool,
}

/// A finished render of either integrator; `rays` holds Whitted's rays per kind per depth.
pub struct Run {
    pub rendered: Rendered,
    pub rays: Option<RayCounts>,
}

/// The settings of the integrator a scene names, from the scene.
#[derive(Clone, Debug)]
pub enum IntegratorSettings {
    Path(PathSettings),
    Whitted(WhittedSettings),
}

impl IntegratorSettings {
    /// The scene's integrator with its settings (the one place that reads which it is).
    pub fn for_world(w: &World) -> Self {
        match w.integrator.kind {
            IntegratorKind::Path => Self::Path(PathSettings::for_world(w)),
            IntegratorKind::Whitted => Self::Whitted(WhittedSettings::for_world(w)),
        }
    }

    /// Apply `o` (seed, threads, offset, spp, pass size).
    pub fn with(mut self, o: &RunOptions) -> Self {
        // Passes: the whole render at once, or about 1/64 of it (at least one sample).
        let pass = |spp: u32| {
            if o.progressive {
                1.max(spp / 64).min(spp)
            } else {
                spp
            }
        };
        match &mut self {
            Self::Path(s) => {
                s.seed = o.seed;
                s.threads = o.threads;
                s.offset = o.offset;
                s.spp = o.spp.unwrap_or(s.spp);
                s.pass_spp = pass(s.spp);
            }
            Self::Whitted(s) => {
                s.seed = o.seed;
                s.threads = o.threads;
                s.spp = o.spp.unwrap_or(s.spp);
                s.pass_spp = pass(s.spp);
            }
        }
        self
    }
}

/// Render `world` with `tracer` answering ray queries, by the integrator the scene names,
/// with the caller's options `o`.
pub fn render(
    world: &World,
    tracer: &dyn Tracer,
    o: &RunOptions,
    observer: Option<Observer>,
) -> Result<Run> {
    match IntegratorSettings::for_world(world).with(o) {
        IntegratorSettings::Path(s) => Ok(Run {
            rendered: path::render(world, tracer, &s, observer)?,
            rays: None,
        }),
        IntegratorSettings::Whitted(s) => {
            let r = whitted::render(world, tracer, &s, observer)?;
            Ok(Run {
                rendered: r.rendered,
                rays: Some(r.rays),
            })
        }
    }
}
