//! Integrators: how radiance estimates are formed. `path` is the wavefront path tracer.

pub mod path;
