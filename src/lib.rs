//! luch: a data-oriented SIMD wavefront ray tracer.
//!
//! Orchestration lives here (scene → accel → wavefront stages → film, and the CLI); the SIMD
//! kernels live in the `luch-kernels` crate (`kernels/`). See ARCHITECTURE.md.

pub mod accel;
pub mod api;
pub mod cli;
pub mod commands;
pub mod cpu;
pub mod error;
pub mod film;
pub mod integrator;
pub mod io;
pub mod ray;
pub mod report;
pub mod scene;
pub mod wavefront;

pub use api::load_scene;
pub use error::{Error, Result};
pub use luch_kernels as kernels;
