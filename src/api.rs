//! The library's front door: load (or build) a scene, choose [`RenderSettings`], render.
//!
//! ```
//! # fn main() -> luch::Result<()> {
//! // The built-in Cornell box with the settings its description gives (512², 16 spp, ...).
//! let (scene, mut settings) = luch::load_scene("cornell")?;
//! // Settings are choices, apart from the scene: override any of them.
//! settings.width = 32;
//! settings.height = 32;
//! settings.spp = 4;
//! settings.threads = Some(2);
//! let image = luch::render(&scene, &settings, None)?;
//! assert_eq!((image.width(), image.height(), image.spp()), (32, 32, 4));
//! let rgb = image.mean(); // linear RGB, row-major from the top-left pixel
//! assert!(rgb.iter().any(|p| p[0] > 0.0));
//! # Ok(())
//! # }
//! ```
//!
//! Progress and cancel: pass an [`Observer`]. Its `cancel` flag is read before each pass, so a
//! render set to small passes (`settings.pass_spp`) stops soon after the flag is raised, and
//! returns the film of the passes it finished ([`Image::cancelled`]):
//!
//! ```
//! # fn main() -> luch::Result<()> {
//! use std::sync::atomic::{AtomicBool, Ordering};
//! let (scene, mut settings) = luch::load_scene("cornell")?;
//! (settings.width, settings.height, settings.spp) = (16, 16, 8);
//! settings.pass_spp = Some(2); // four passes of two samples
//! let cancel = AtomicBool::new(false);
//! let mut after_pass = |film: &luch::film::Film, _: &luch::wavefront::wave::StageStats| {
//!     if film.spp >= 4 {
//!         cancel.store(true, Ordering::Relaxed); // e.g. from a Ctrl-C handler
//!     }
//! };
//! let observer = luch::Observer {
//!     tile_done: &|_done, _total| {},
//!     pass_done: &mut after_pass,
//!     cancel: Some(&cancel),
//! };
//! let image = luch::render(&scene, &settings, Some(observer))?;
//! assert!(image.cancelled());
//! assert_eq!(image.spp(), 4);
//! # Ok(())
//! # }
//! ```
//!
//! A scene can also be built in code as a [`SceneDesc`](crate::scene::desc::SceneDesc) and
//! compiled with [`CompiledScene::from_desc`]; `examples/` shows both ways.

use crate::accel::tracer::make_tracer;
use crate::film::Film;
use crate::integrator::path::Rendered;
use crate::integrator::whitted::RayCounts;
use crate::integrator::{self, RenderSettings};
use crate::scene::format::load_scene_file_with;
use crate::scene::CompiledScene;
use crate::wavefront::wave::StageStats;
use crate::Result;
use std::path::Path;

pub use crate::integrator::Observer;

/// Load `scene` (a TOML scene file, or the name of a built-in scene such as `cornell`) and
/// compile it: the scene the stages read, and the render settings its file asks for (the
/// defaults where it says nothing), ready to be overridden.
pub fn load_scene(scene: &str) -> Result<(CompiledScene, RenderSettings)> {
    load_scene_with(scene, &[])
}

/// [`load_scene`] with `$name` parameters for a Mitsuba XML scene (they override its
/// `<default>`s, as Mitsuba's `-D name=value` does).
pub fn load_scene_with(
    scene: &str,
    params: &[(String, String)],
) -> Result<(CompiledScene, RenderSettings)> {
    let file = load_scene_file_with(scene, params)?;
    let settings = RenderSettings::from_file(&file.film, &file.integrator);
    // Not the pixel cap: a film too large to render whole may still be cropped.
    settings.validate_film(&file.scene.source)?;
    Ok((CompiledScene::from_desc(&file.scene)?, settings))
}

/// A finished (or cancelled) render: the film of per-pixel sums and what the render measured.
pub struct Image {
    /// The film (per-pixel f64 sums of the samples and their squares), the statistics per
    /// stage, the wall time, the threads, and whether the observer cancelled the render (then
    /// `film` holds the passes finished before).
    pub rendered: Rendered,
    /// Whitted renders: rays traced per kind per depth.
    pub rays: Option<RayCounts>,
    /// SPPM renders: the resolved options (photons, initial radius, α) and memory.
    pub sppm: Option<crate::integrator::sppm::SppmReport>,
    /// MLT renders: chains, normalisation b and its error, acceptance.
    pub mlt: Option<crate::integrator::mlt::MltReport>,
    /// Which ray-query engine answered (`bvh`, `bvh-watertight`, `soup`).
    pub tracer: &'static str,
}

impl Image {
    /// The film of per-pixel sums.
    pub fn film(&self) -> &Film {
        &self.rendered.film
    }

    /// Rays, samples and seconds per stage.
    pub fn stats(&self) -> &StageStats {
        &self.rendered.stats
    }

    /// The observer's cancel flag stopped the render before its last pass.
    pub fn cancelled(&self) -> bool {
        self.rendered.cancelled
    }

    pub fn width(&self) -> u32 {
        self.rendered.film.width
    }

    pub fn height(&self) -> u32 {
        self.rendered.film.height
    }

    /// Samples per pixel in the film.
    pub fn spp(&self) -> u32 {
        self.rendered.film.spp
    }

    /// The pixel estimates (linear RGB, row-major from the top left).
    pub fn mean(&self) -> Vec<[f32; 3]> {
        self.rendered.film.mean()
    }

    /// Per pixel, the variance of its estimate (sample variance / samples); None for
    /// integrators whose pixel sums do not give it (BDPT, MLT, SPPM: `Film::per_sample_sums`).
    pub fn variance_of_mean(&self) -> Option<Vec<[f64; 3]>> {
        self.rendered.film.variance_of_mean()
    }

    /// Write the image: `.png` (sRGB, 8 bit) or `.exr` (linear float).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        self.rendered.film.write(path.as_ref())
    }
}

/// Render `scene` as `settings` say: builds the ray-query engine `settings.tracer` names, runs
/// the integrator `settings.integrator` names through the one driver, and returns the image.
/// Bit-identical for a given scene and settings whatever `settings.threads` is.
pub fn render(
    scene: &CompiledScene,
    settings: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Image> {
    settings.validate(&scene.source)?;
    let (tracer, name) = make_tracer(scene, settings.tracer)?;
    let run = integrator::render(scene, tracer.as_ref(), settings, observer)?;
    Ok(Image {
        rendered: run.rendered,
        rays: run.rays,
        sppm: run.sppm,
        mlt: run.mlt,
        tracer: name,
    })
}
