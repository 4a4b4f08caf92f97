//! How to render: [`RenderSettings`], apart from the scene (what to render).
//!
//! Settings are choices, not scene (Mitsuba 3 keeps `Scene` apart from sensor, film and
//! sampler; Tungsten keeps `Scene` apart from `RendererSettings`). A value starts from the
//! defaults here, takes what the scene file's `[film]` and `[integrator]` tables say
//! ([`RenderSettings::from_file`]), and then what the command line says; a flag never changes
//! a field of the scene.

use super::driver::DriverSettings;
use crate::accel::tracer::TracerKind;
use crate::scene::desc::{
    Crop, FilmDesc, Filter, IntegratorDesc, IntegratorKind, LightSampling, MltDesc, PixelSampler,
    SampleSequence, SppmDesc, TextureFilter,
};
use crate::scene::CompiledScene;
use crate::wavefront::generate::FilmSampling;
use crate::wavefront::shade::{ShadeOrder, SpawnOffset};
use crate::{Error, Result};

/// The longest film side in pixels (the scene formats' limit, also for `--width/--height`).
pub const MAX_SIDE: u32 = 65_536;

/// The most pixels an image may have: 2^27 (about 11,585²; 16,384 × 8,192). A render keeps
/// about 130 bytes a pixel at its peak (the 96-byte per-pixel sums, the mean, the encoded
/// file), so this is about 16 GiB; a partial film (`.lpart`) adds its 96-byte encoding.
pub const MAX_PIXELS: u64 = 1 << 27;

/// Peak bytes a pixel of a render holds (see [`MAX_PIXELS`]), for the estimate printed before
/// a large render.
pub const BYTES_PER_PIXEL: u64 = 130;

/// Everything that chooses how a scene is rendered. `Default` is the TOML format's defaults
/// (docs/scene-format.md): 512×512, 16 spp, box filter, random pixel samples, the path tracer
/// with unlimited depth and Russian roulette from depth 5, seed 0, all cores.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSettings {
    /// Film size in pixels (the full film: the camera's aspect and pixel grid).
    pub width: u32,
    pub height: u32,
    /// Render and write only this window of the film (None: all of it); the image is the
    /// crop's size ([`RenderSettings::image_size`]). It must lie inside `width × height`.
    pub crop: Option<Crop>,
    /// How a PNG is encoded (`[film] tonemap`).
    pub tonemap: crate::film::ToneMap,
    /// Samples per pixel: sample indices `first_sample..spp` of every pixel are rendered.
    pub spp: u32,
    /// The first sample index rendered (0; a farm shard, `--samples A:B`, starts at A).
    pub first_sample: u32,
    /// Pixel reconstruction filter (importance-sampled).
    pub filter: Filter,
    /// Where in the pixel the samples go.
    pub sampler: PixelSampler,
    /// Which numbers the path tracer's samples draw (independent or Owen-scrambled Sobol).
    pub sequence: SampleSequence,
    /// How the path tracer picks a light for next-event estimation.
    pub light_sampling: LightSampling,
    /// How the path tracer filters image textures (ray cones or bilinear; scenes without
    /// textures ignore it).
    pub texture_filter: TextureFilter,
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
    /// In which order the path tracer shades each bounce's queue (same image either way).
    pub shade_order: ShadeOrder,
    /// Which ray-query engine answers the rays.
    pub tracer: TracerKind,
    /// Samples per pass (None: all in one pass); the film is complete after each pass.
    pub pass_spp: Option<u32>,
    /// Tile edge in pixels.
    pub tile: u32,
    /// Path slots per wave (queue capacity per worker).
    pub wave_paths: usize,
    /// SPPM: photons per pass, initial gather radius, radius reduction α
    /// (`integrator::sppm`).
    pub sppm: SppmDesc,
    /// MLT: chains, large-step probability, mutation size, bootstrap samples
    /// (`integrator::mlt`).
    pub mlt: MltDesc,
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
            crop: film.crop,
            tonemap: film.tonemap,
            spp: film.spp,
            first_sample: 0,
            filter: film.filter,
            sampler: film.sampler,
            sequence: integrator.sampler.unwrap_or(SampleSequence::DEFAULT),
            light_sampling: integrator.light_sampling.unwrap_or(LightSampling::DEFAULT),
            texture_filter: integrator.texture_filter.unwrap_or_default(),
            integrator: integrator.kind,
            max_depth: integrator.max_depth,
            rr_depth: integrator.rr_depth,
            ambient: integrator.ambient,
            min_weight: integrator.min_weight,
            hide_emitters: integrator.hide_emitters,
            sppm: integrator.sppm,
            mlt: integrator.mlt,
            seed: 0,
            threads: None,
            offset: SpawnOffset::default(),
            shade_order: ShadeOrder::default(),
            tracer: crate::accel::tracer::DEFAULT_TRACER,
            pass_spp: None,
            tile: 16,
            wave_paths: 4096,
        }
    }

    /// Checks what no render can start without: a non-empty film of at most [`MAX_SIDE`] a
    /// side and an image of at most [`MAX_PIXELS`], a crop inside it, at least one sample.
    /// `source` (the scene's file or name) prefixes the message.
    pub fn validate(&self, source: &str) -> Result<()> {
        self.validate_film(source)?;
        let (w, h) = self.image_size();
        if w as u64 * h as u64 > MAX_PIXELS {
            return Err(Error::new(format!(
                "{source}: a {w}x{h} image is {} pixels, more than {MAX_PIXELS} (about {} GiB \
                 of film); render it in crops (--crop X,Y,W,H)",
                w as u64 * h as u64,
                (MAX_PIXELS * BYTES_PER_PIXEL) >> 30
            )));
        }
        Ok(())
    }

    /// [`RenderSettings::validate`] without the cap on the image's pixels, for a scene file's
    /// own settings: a film too large to render whole can still be loaded and cropped.
    pub fn validate_film(&self, source: &str) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(Error::new(format!(
                "{source}: image size {}x{} is empty",
                self.width, self.height
            )));
        }
        if self.width > MAX_SIDE || self.height > MAX_SIDE {
            return Err(Error::new(format!(
                "{source}: image size {}x{}: each side must be at most {MAX_SIDE}",
                self.width, self.height
            )));
        }
        self.check_crop(source)?;
        if self.spp == 0 {
            return Err(Error::new(format!("{source}: spp must be at least 1")));
        }
        if self.first_sample >= self.spp {
            return Err(Error::new(format!(
                "{source}: the sample range {}:{} is empty",
                self.first_sample, self.spp
            )));
        }
        if self.tile == 0 || self.wave_paths == 0 {
            return Err(Error::new(format!(
                "{source}: tile size and wave size must be positive"
            )));
        }
        Ok(())
    }

    /// Checks that the crop window, if any, is non-empty and inside the film (a film size
    /// changed after the crop was set can leave it outside: that is an error, never a silently
    /// moved or clipped crop).
    pub fn check_crop(&self, source: &str) -> Result<()> {
        if let Some(c) = self.crop {
            if !c.fits(self.width, self.height) {
                return Err(Error::new(format!(
                    "{source}: crop {c} (x,y,width,height) {} the {}x{} film",
                    if c.width == 0 || c.height == 0 {
                        "is empty; it must lie inside"
                    } else {
                        "does not lie inside"
                    },
                    self.width,
                    self.height
                )));
            }
        }
        Ok(())
    }

    /// The window of the film that is rendered: the crop, or the whole film.
    pub fn window(&self) -> Crop {
        self.crop
            .unwrap_or_else(|| Crop::full(self.width, self.height))
    }

    /// The size of the rendered image: the crop's, or the film's.
    pub fn image_size(&self) -> (u32, u32) {
        let w = self.window();
        (w.width, w.height)
    }

    /// Samples per pass, within [1, spp].
    pub fn pass(&self) -> u32 {
        self.pass_spp.unwrap_or(self.spp).clamp(1, self.spp.max(1))
    }

    /// How camera rays are made: the scene's camera with this film size, crop window, filter
    /// and sampler.
    pub fn film_sampling(&self, world: &CompiledScene) -> FilmSampling {
        FilmSampling {
            camera: world.camera,
            width: self.width,
            height: self.height,
            window: self.window(),
            filter: self.filter,
            sampler: self.sampler,
            sequence: self.sequence,
        }
    }

    /// Every setting that changes the image's pixels, as text (for the `.lpart` header, whose
    /// merge refuses parts that differ in it): everything but the sample range and how the
    /// work is split (threads, passes, tiles, waves: the image does not depend on them).
    pub fn image_identity(&self) -> String {
        let mut s = self.clone();
        s.spp = 0;
        s.first_sample = 0;
        s.threads = None;
        s.pass_spp = None;
        s.tile = 0;
        s.wave_paths = 0;
        format!("{s:?}")
    }

    /// The driver's part: samples, pass size, threads.
    pub fn driver(&self) -> DriverSettings {
        DriverSettings {
            first_sample: self.first_sample,
            spp: self.spp,
            pass_spp: self.pass(),
            threads: self.threads,
        }
    }
}

/// The integrator flags of `luch render` and `luch converge`: `--integrator`,
/// `--passes` (given: its count is already the spp), `--photons-per-pass`, `--initial-radius`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct IntegratorFlags {
    pub kind: Option<IntegratorKind>,
    pub passes: bool,
    pub photons_per_pass: Option<u64>,
    pub initial_radius: Option<f32>,
    /// `--mlt-chains`, `--mlt-large-step`, `--mlt-sigma`, `--mlt-bootstrap`.
    pub mlt_chains: Option<u32>,
    pub mlt_large_step: Option<f32>,
    pub mlt_sigma: Option<f32>,
    pub mlt_bootstrap: Option<u32>,
}

impl IntegratorFlags {
    /// Apply over the file's settings; the SPPM flags are refused for other integrators.
    /// Switching a file to `whitted` without a depth takes Whitted's default depth (8), as a
    /// file's `type = "whitted"` does.
    pub fn apply(&self, s: &mut RenderSettings) -> Result<()> {
        if let Some(k) = self.kind {
            if k == IntegratorKind::Whitted && s.integrator != k && s.max_depth.is_none() {
                s.max_depth = Some(crate::integrator::whitted::DEFAULT_MAX_DEPTH);
            }
            s.integrator = k;
        }
        if s.integrator != IntegratorKind::Sppm {
            for (flag, given) in [
                ("--passes", self.passes),
                ("--photons-per-pass", self.photons_per_pass.is_some()),
                ("--initial-radius", self.initial_radius.is_some()),
            ] {
                if given {
                    return Err(Error::new(format!(
                        "{flag} applies only to the sppm integrator (--integrator sppm)"
                    )));
                }
            }
        }
        if s.integrator != IntegratorKind::Mlt {
            for (flag, given) in [
                ("--mlt-chains", self.mlt_chains.is_some()),
                ("--mlt-large-step", self.mlt_large_step.is_some()),
                ("--mlt-sigma", self.mlt_sigma.is_some()),
                ("--mlt-bootstrap", self.mlt_bootstrap.is_some()),
            ] {
                if given {
                    return Err(Error::new(format!(
                        "{flag} applies only to the mlt integrator (--integrator mlt)"
                    )));
                }
            }
        }
        if let Some(n) = self.mlt_chains {
            s.mlt.chains = n;
        }
        if let Some(p) = self.mlt_large_step {
            s.mlt.large_step = p;
        }
        if let Some(x) = self.mlt_sigma {
            s.mlt.sigma = x;
        }
        if let Some(n) = self.mlt_bootstrap {
            s.mlt.bootstrap = n;
        }
        if let Some(n) = self.photons_per_pass {
            s.sppm.photons_per_pass = Some(n);
        }
        if let Some(r) = self.initial_radius {
            s.sppm.initial_radius = Some(r);
        }
        Ok(())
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
            crop: Some(Crop {
                x: 1,
                y: 2,
                width: 30,
                height: 40,
            }),
            tonemap: crate::film::ToneMap::Srgb,
        };
        let integrator = IntegratorDesc {
            kind: IntegratorKind::Whitted,
            max_depth: Some(4),
            light_sampling: Some(LightSampling::Fixed),
            texture_filter: Some(TextureFilter::Bilinear),
            rr_depth: 2,
            ambient: [0.1, 0.2, 0.3],
            min_weight: 0.01,
            hide_emitters: false,
            sampler: Some(SampleSequence::Sobol),
            sppm: Default::default(),
            mlt: Default::default(),
        };
        let s = RenderSettings::from_file(&film, &integrator);
        assert_eq!((s.width, s.height, s.spp), (320, 240, 9));
        assert_eq!(s.crop, film.crop);
        assert_eq!(s.image_size(), (30, 40));
        assert_eq!(s.filter, Filter::Gaussian { sigma: 0.75 });
        assert_eq!(s.sampler, PixelSampler::Grid { n: 3 });
        assert_eq!(s.integrator, IntegratorKind::Whitted);
        assert_eq!(s.texture_filter, TextureFilter::Bilinear);
        assert_eq!((s.max_depth, s.rr_depth), (Some(4), 2));
        assert_eq!((s.ambient, s.min_weight), ([0.1, 0.2, 0.3], 0.01));
        assert_eq!(s.sequence, SampleSequence::Sobol);
        // What a file cannot say keeps its default.
        let d = RenderSettings::default();
        assert_eq!((s.seed, s.threads, s.tracer), (d.seed, d.threads, d.tracer));
        assert_eq!((s.pass_spp, s.tile, s.wave_paths), (None, 16, 4096));
        let ds = s.driver();
        assert_eq!((ds.spp, ds.pass_spp, ds.threads), (9, 9, None));
    }

    #[test]
    fn a_crop_must_lie_inside_the_film() {
        let crop = |x, y, width, height| {
            Some(Crop {
                x,
                y,
                width,
                height,
            })
        };
        let mut s = RenderSettings {
            width: 64,
            height: 48,
            crop: crop(60, 40, 4, 8),
            ..RenderSettings::default()
        };
        assert!(s.validate("a.toml").is_ok());
        assert_eq!(s.image_size(), (4, 8));
        assert_eq!(s.window(), crop(60, 40, 4, 8).unwrap());
        s.crop = crop(60, 40, 5, 8);
        let e = s.validate("a.toml").unwrap_err().to_string();
        assert_eq!(
            e,
            "a.toml: crop 60,40,5,8 (x,y,width,height) does not lie inside the 64x48 film"
        );
        s.crop = crop(0, 0, 0, 8);
        let e = s.validate("a.toml").unwrap_err().to_string();
        assert_eq!(
            e,
            "a.toml: crop 0,0,0,8 (x,y,width,height) is empty; it must lie inside the 64x48 film"
        );
        // u32::MAX offsets do not wrap.
        s.crop = crop(u32::MAX, 0, 1, 1);
        assert!(s.validate("a.toml").is_err());
        s.crop = None;
        assert_eq!(s.image_size(), (64, 48));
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
