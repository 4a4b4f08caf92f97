//! luch: a data-oriented SIMD wavefront ray tracer.
//!
//! Orchestration lives here (scene → accel → wavefront stages → film, and the CLI); the SIMD
//! kernels live in the `luch-kernels` crate (`kernels/`). See ARCHITECTURE.md.

pub mod cpu;
pub mod wavefront;

pub use luch_kernels as kernels;
