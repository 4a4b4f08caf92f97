//! Integrators: how radiance estimates are formed. `path` is the wavefront path tracer,
//! `whitted` the seed's backward ray tracer (issue 6), `aov` the primary-hit images (depth and
//! primitive id per pixel centre).

pub mod aov;

pub mod path;
pub mod whitted;
