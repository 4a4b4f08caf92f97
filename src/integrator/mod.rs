//! Integrators: how radiance estimates are formed. `path` is the wavefront path tracer,
//! `whitted` the seed's backward ray tracer (issue 6), `aov` the primary-hit images (depth and
//! primitive id per pixel centre).

pub mod aov;
pub mod batches;

pub mod path;
pub mod whitted;

use crate::{Error, Result};

/// The rayon pool a render runs on: `threads` workers (at least 1), or one per core.
pub fn worker_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut pool = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        pool = pool.num_threads(n.max(1));
    }
    pool.build()
        .map_err(|e| Error::new(format!("cannot start worker threads: {e}")))
}
