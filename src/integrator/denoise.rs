//! Denoiser AOVs (issue 19): per pixel, the albedo and the shading normal of the first
//! non-specular surface each camera sample reaches, averaged over the pixel's samples — the
//! auxiliary images Intel Open Image Denoise and Cycles' denoiser take beside the beauty image
//! (`luch render --aov albedo,normal`).
//!
//! Each sample's camera chain is SPPM's camera pass (`integrator::sppm::camera_vertices`: the
//! path tracer's surfaces, materials, textures and facing rules; delta BSDFs — mirrors, smooth
//! glass — followed, their throughput kept), so the first non-delta vertex is found exactly as
//! the renderers find it. There:
//!
//! - **albedo** = β · f·|cos θi|/pdf of one BSDF sample (`shade::sppm::albedo_samples`): its
//!   mean is the surface's directional albedo, and on a Lambertian surface every sample is ρ
//!   (the texture's value at the hit), times the colour of the specular chain in front of it.
//!   Clamped to [0, 1] per channel, as OIDN expects; 0 where the chain ends without a surface
//!   (a miss, an emitter, a black or one-sided back face).
//! - **normal** = the world-space shading normal (turned towards the camera ray on two-sided
//!   surfaces), in [−1, 1]; the mean of unit vectors (unit inside a surface, shorter across an
//!   edge), 0 where there is no surface.
//!
//! Deterministic: camera samples are keyed by (seed, pixel, sample), the BSDF sample by
//! (seed', pixel, sample); the sums are per pixel, in sample order, in f64.

use super::settings::RenderSettings;
use super::sppm::camera_vertices;
use crate::accel::tracer::Tracer;
use crate::scene::compiled::CompiledScene;
use crate::wavefront::generate::seed_word;
use crate::wavefront::shade::sppm::{albedo_samples, VisiblePoint, NO_VP};
use crate::wavefront::shade::ShadeTables;
use crate::Result;
use luch_kernels::rng::{hash_prefix, hash_step, unit_from_bits1};
use rayon::prelude::*;

/// Which AOVs to write beside the render (`--aov albedo,normal,depth`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DenoiseSet {
    pub albedo: bool,
    pub normal: bool,
    /// The pixel centre's primary-hit depth (`aov::primary_hits`, as `--aov depth` alone).
    pub depth: bool,
}

impl DenoiseSet {
    pub fn any(&self) -> bool {
        self.albedo || self.normal || self.depth
    }

    /// The files beside the beauty image `out`: `STEM.albedo.exr`, `STEM.normal.exr`,
    /// `STEM.depth.exr` (those asked for), in this order.
    pub fn paths(&self, out: &std::path::Path) -> Vec<(&'static str, std::path::PathBuf)> {
        let stem = out
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        [
            ("albedo", self.albedo),
            ("normal", self.normal),
            ("depth", self.depth),
        ]
        .into_iter()
        .filter(|x| x.1)
        .map(|(name, _)| (name, out.with_file_name(format!("{stem}.{name}.exr"))))
        .collect()
    }
}

/// Pixels per work item of the albedo stage.
const CHUNK: usize = 1024;

/// The albedo and normal images, row-major from the top row, the render's image size.
#[derive(Clone, Debug, PartialEq)]
pub struct DenoiseAovs {
    pub width: u32,
    pub height: u32,
    /// Camera samples averaged per pixel.
    pub samples: u32,
    pub albedo: Vec<[f32; 3]>,
    pub normal: Vec<[f32; 3]>,
}

/// The denoiser AOVs of `world` for the samples `s.first_sample..s.spp` of every pixel.
pub fn denoiser_aovs(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
) -> Result<DenoiseAovs> {
    s.validate(&world.source)?;
    let tables = ShadeTables::new(world);
    let film = s.film_sampling(world);
    let (width, height) = s.image_size();
    let np = width as usize * height as usize;
    let pool = super::worker_pool(s.threads)?;
    let mut vps = vec![VisiblePoint::default(); np];
    let mut ld = vec![[0.0f32; 3]; np];
    let mut asum = vec![[0.0f64; 3]; np];
    let mut nsum = vec![[0.0f64; 3]; np];
    // The BSDF samples' numbers: a seed word apart from the camera's.
    let seed = hash_step(seed_word(s.seed), 0x414c_4244);
    for k in s.first_sample..s.spp {
        camera_vertices(tracer, &tables, s, film, k, &pool, &mut vps, &mut ld);
        let tables = &tables;
        pool.install(|| {
            asum.par_chunks_mut(CHUNK)
                .zip(nsum.par_chunks_mut(CHUNK))
                .zip(vps.par_chunks(CHUNK))
                .enumerate()
                .for_each_init(
                    || (Vec::new(), Vec::new()),
                    |(u, out), (c, ((a, n), v))| {
                        u.clear();
                        u.extend((0..v.len()).map(|i| {
                            let h = hash_prefix(seed, (c * CHUNK + i) as u32, k);
                            [0, 1, 2].map(|d| unit_from_bits1(hash_step(h, d)))
                        }));
                        albedo_samples(tables, v, u, out);
                        for (i, vp) in v.iter().enumerate() {
                            if vp.material == NO_VP {
                                continue;
                            }
                            for ch in 0..3 {
                                let x = out[i][ch];
                                if x.is_finite() {
                                    a[i][ch] += x as f64;
                                }
                                n[i][ch] += vp.n[ch] as f64;
                            }
                        }
                    },
                )
        });
    }
    let samples = s.spp - s.first_sample.min(s.spp);
    let inv = 1.0 / samples.max(1) as f64;
    Ok(DenoiseAovs {
        width,
        height,
        samples,
        albedo: asum
            .iter()
            .map(|a| a.map(|x| (x * inv).clamp(0.0, 1.0) as f32))
            .collect(),
        normal: nsum
            .iter()
            .map(|n| n.map(|x| (x * inv).clamp(-1.0, 1.0) as f32))
            .collect(),
    })
}
