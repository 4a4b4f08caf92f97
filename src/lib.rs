//! luch: a data-oriented SIMD wavefront ray tracer.
//!
//! The library a Rust program calls: [`load_scene`] (a TOML or Mitsuba XML scene file, or a built-in) gives a
//! [`CompiledScene`] and the [`RenderSettings`] its file asks for; change any setting, then
//! [`render`] (with an optional [`Observer`] for progress and cancel) gives an [`Image`].
//!
//! ```
//! # fn main() -> luch::Result<()> {
//! let (scene, mut settings) = luch::load_scene("cornell")?;
//! (settings.width, settings.height, settings.spp) = (24, 24, 2);
//! let image = luch::render(&scene, &settings, None)?;
//! assert_eq!(image.mean().len(), 24 * 24);
//! # Ok(())
//! # }
//! ```
//!
//! Layers, bottom up (each imports only from those below it): `luch-kernels` (`kernels/`: SIMD
//! kernels, no scene types) → [`ray`] (ray, hit and queue types) → [`scene`] (description,
//! front ends, camera, compile), [`accel`] (BVH, ray-query engines), [`film`] → [`wavefront`]
//! (stages over queues) → [`integrator`] (settings, the driver, path, Whitted, AOV) → this
//! facade ([`api`]) → [`commands`] and [`cli`]. See ARCHITECTURE.md.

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

pub use api::{load_scene, load_scene_with, render, Image, Observer};
pub use error::{Error, Result};
pub use integrator::RenderSettings;
pub use luch_kernels as kernels;
pub use scene::CompiledScene;
