//! How to render: [`RenderSettings`], apart from the scene (what to render).
//!
//! Settings are choices, not scene (Mitsuba 3 keeps `Scene` apart from sensor, film and
//! sampler; Tungsten keeps `Scene` apart from `RendererSettings`). A value starts from the
//! defaults here, takes what the scene file's `[film]` and `[integrator]` tables say
//! ([`RenderSettings::from_file`]), and then what the command line says; a flag never changes
//! a field of the scene.

use super::driver::DriverSettings;
use crate::accel::tracer::TracerKind;
use crate::scene::desc::{FilmDesc, Filter, IntegratorDesc, IntegratorKind, PixelSampler};
use crate::scene::CompiledScene;
use crate::wavefront::generate::FilmSampling;
use crate::wavefront::shade::SpawnOffset;
use crate::{Error, Result};

/// Everything that chooses how a scene is rendered. `Default` is the TOML format's defaults
/// (docs/scene-format.md): 512×512, 16 spp, box filter, random pixel samples, the path tracer
/// with unlimited depth and Russian roulette from depth 5, seed 0, all cores.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Film size in pixels.
    pub width: u32,
    pub height: u32,
    /// Samples per pixel.
    pub spp: u32,
    /// Pixel reconstruction filter (importance-sampled).
    pub filter: Filter,
    /// Where in the pixel the samples go.
    pub sampler: PixelSampler,
    /// Which integrator runs.
    pub integrator: IntegratorKind,
    /// Maximum path depth in Mitsuba's convention (1 = only directly seen emitters); for
    /// `whitted`, surface hits per ray chain (None = 8). None = unlimited for `path`.
    pub max_depth: Option<u32>,
    /// Russian roulette starts once this many bounces are done (Mitsuba's `rr_depth`).
    pub rr_depth: u32,
    /// Whitted: the ambient light L_a of the seed's Phong model.
    pub ambient: [f32; 3],
    /// Whitted: a ray whose weight falls below this is not traced.
    pub min_weight: f32,
    /// Path tracer: camera rays do not see emitters (Mitsuba 3's `hide_emitters`: they pass
    /// through area emitters and see no environment; emitters still light the scene, and
    /// are seen through delta surfaces).
    pub hide_emitters: bool,
    /// Seed of every sample's random numbers (with pixel, sample and dimension).
    pub seed: u64,
    /// Worker threads (None: one per core).
    pub threads: Option<usize>,
    /// How spawned rays leave their surface (path tracer).
    pub offset: SpawnOffset,
    /// Which ray-query engine answers the rays.
    pub tracer: TracerKind,
    /// Samples per pass (None: all in one pass); the film is complete after each pass.
    pub pass_spp: Option<u32>,
    /// Tile edge in pixels.
    pub tile: u32,
    /// Path slots per wave (queue capacity per worker).
    pub wave_paths: usize,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self::from_file(&FilmDesc::default(), &IntegratorDesc::default())
    }
}

impl RenderSettings {
    /// The settings a scene file's `[film]` and `[integrator]` tables give (the rest default).
    pub fn from_file(film: &FilmDesc, integrator: &IntegratorDesc) -> Self {
        Self {
            width: film.width,
            height: film.height,
            spp: film.spp,
            filter: film.filter,
            sampler: film.sampler,
            integrator: integrator.kind,
            max_depth: integrator.max_depth,
            rr_depth: integrator.rr_depth,
            ambient: integrator.ambient,
            min_weight: integrator.min_weight,
            hide_emitters: integrator.hide_emitters,
            seed: 0,
            threads: None,
            offset: SpawnOffset::default(),
            tracer: crate::accel::tracer::DEFAULT_TRACER,
            pass_spp: None,
            tile: 16,
            wave_paths: 4096,
        }
    }

    /// Checks what no render can start without: a non-empty film and at least one sample.
    /// `source` (the scene's file or name) prefixes the message.
    pub fn validate(&self, source: &str) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::new(format!(
                "{source}: image size {}x{} is empty",
                self.width, self.height
            )));
        }
        if self.spp == 0 {
            return Err(Error::new(format!("{source}: spp must be at least 1")));
        }
        if self.tile == 0 || self.wave_paths == 0 {
            return Err(Error::new(format!(
                "{source}: tile size and wave size must be positive"
            )));
        }
        Ok(())
    }

    /// Samples per pass, within [1, spp].
    pub fn pass(&self) -> u32 {
        self.pass_spp.unwrap_or(self.spp).clamp(1, self.spp.max(1))
    }

    /// How camera rays are made: the scene's camera with this film size, filter and sampler.
    pub fn film_sampling(&self, world: &CompiledScene) -> FilmSampling {
        FilmSampling {
            camera: world.camera,
            width: self.width,
            height: self.height,
            filter: self.filter,
            sampler: self.sampler,
        }
    }

    /// The driver's part: samples, pass size, threads.
    pub fn driver(&self) -> DriverSettings {
        DriverSettings {
            spp: self.spp,
            pass_spp: self.pass(),
            threads: self.threads,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_scene_formats() {
        let s = RenderSettings::default();
        assert_eq!((s.width, s.height, s.spp), (512, 512, 16));
        assert_eq!(s.integrator, IntegratorKind::Path);
        assert_eq!((s.max_depth, s.rr_depth, s.seed), (None, 5, 0));
        assert_eq!(s.pass(), 16);
        assert!(s.validate("x").is_ok());
    }

    #[test]
    fn empty_film_and_zero_spp_are_errors_naming_the_source() {
        let mut s = RenderSettings {
            width: 0,
            ..RenderSettings::default()
        };
        let e = s.validate("a.toml").unwrap_err().to_string();
        assert_eq!(e, "a.toml: image size 0x512 is empty");
        s.width = 4;
        s.spp = 0;
        let e = s.validate("a.toml").unwrap_err().to_string();
        assert_eq!(e, "a.toml: spp must be at least 1");
    }

    #[test]
    fn from_file_takes_every_film_and_integrator_field() {
        let film = FilmDesc {
            width: 320,
            height: 240,
            spp: 9,
            filter: Filter::Gaussian { sigma: 0.75 },
            sampler: PixelSampler::Grid { n: 3 },
        };
        let integrator = IntegratorDesc {
            kind: IntegratorKind::Whitted,
            max_depth: Some(4),
            rr_depth: 2,
            ambient: [0.1, 0.2, 0.3],
            min_weight: 0.01,
            hide_emitters: false,
        };
        let s = RenderSettings::from_file(&film, &integrator);
        assert_eq!((s.width, s.height, s.spp), (320, 240, 9));
        assert_eq!(s.filter, Filter::Gaussian { sigma: 0.75 });
        assert_eq!(s.sampler, PixelSampler::Grid { n: 3 });
        assert_eq!(s.integrator, IntegratorKind::Whitted);
        assert_eq!((s.max_depth, s.rr_depth), (Some(4), 2));
        assert_eq!((s.ambient, s.min_weight), ([0.1, 0.2, 0.3], 0.01));
        // What a file cannot say keeps its default.
        let d = RenderSettings::default();
        assert_eq!((s.seed, s.threads, s.tracer), (d.seed, d.threads, d.tracer));
        assert_eq!((s.pass_spp, s.tile, s.wave_paths), (None, 16, 4096));
        let ds = s.driver();
        assert_eq!((ds.spp, ds.pass_spp, ds.threads), (9, 9, None));
    }

    #[test]
    fn pass_is_clamped_to_the_samples() {
        let mut s = RenderSettings {
            spp: 10,
            pass_spp: Some(64),
            ..RenderSettings::default()
        };
        assert_eq!(s.pass(), 10);
        s.pass_spp = Some(0);
        assert_eq!(s.pass(), 1);
        s.pass_spp = Some(3);
        assert_eq!(s.pass(), 3);
    }
}
