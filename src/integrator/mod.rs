//! Integrators: how radiance estimates are formed. `path` is the wavefront path tracer,
//! `whitted` the seed's backward ray tracer (issue 6).

pub mod path;
pub mod whitted;
