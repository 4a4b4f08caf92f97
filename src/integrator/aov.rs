//! Primary-hit images (AOVs, "arbitrary output values"): per pixel centre, the closest hit of
//! one camera ray — its depth t (distance from the eye along the unit ray, +inf on a miss) and
//! the primitive id (`CompiledScene` numbering: triangles, then analytic shapes; `NO_HIT` = u32::MAX on
//! a miss). Built from the renderer's own stages, so the image shows exactly what the path
//! tracer's first bounce sees: `generate_camera_rays` with the subpixel centre (the 1×1 grid
//! sampler: no jitter, no filter) and the lens centre (a thin lens's central ray is the
//! pinhole ray), then `intersect_closest` on whichever `Tracer` the caller built
//! (`commands::render::make_tracer`). Used by `luch render --aov` and by the translation case of
//! the stability suite (tests/stability/translation.rs).

use super::driver::{drive, DriverSettings, Integrator, Pass};
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::{tile_shape, Film, Tile};
use crate::ray::queue::{HitQueue, RayQueue};
use crate::scene::desc::{Filter, PixelSampler};
use crate::scene::CompiledScene;
use crate::wavefront::generate::{generate_camera_rays, FilmSampling};
use crate::wavefront::intersect::intersect_closest;
use crate::wavefront::paths::{PathRows, PathState};
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};

/// Pixels per work item: big enough that a chunk amortises its queues, small enough that two
/// cores share a 128² image evenly.
const CHUNK_PIXELS: usize = 4096;

/// Which primary-hit image `luch render --aov` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// Depth t of the first hit (+inf where the ray misses).
    Depth,
    /// Primitive id of the first hit (miss: u32::MAX in .npy, −1 in .exr).
    Prim,
}

impl Aov {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "depth" => Some(Self::Depth),
            "prim" => Some(Self::Prim),
            _ => None,
        }
    }
}

/// The primary hits of every pixel, in image order (row 0 = top, row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct PrimaryHits {
    pub width: u32,
    pub height: u32,
    /// Per pixel: the ray the camera stage made for its centre (origin, unit direction).
    pub origin: Vec<[f32; 3]>,
    pub dir: Vec<[f32; 3]>,
    /// Per pixel: hit distance (+inf on a miss).
    pub depth: Vec<f32>,
    /// Per pixel: primitive id (`NO_HIT` on a miss).
    pub prim: Vec<u32>,
    /// Per pixel: the hit's `HitQueue` u and v (a triangle's barycentric weights of v1 and v2;
    /// for an analytic shape u is its part: sphere 0, box face 0..5, cone side/bottom/top).
    pub u: Vec<f32>,
    pub v: Vec<f32>,
}

/// The pixels in the order their rays are traced: tiles of `tile_shape()` (LANES pixels), so
/// each LANES group of a queue is a compact, coherent tile for packet traversal.
fn trace_order(width: u32, height: u32) -> Vec<u32> {
    let (tw, th) = tile_shape();
    crate::film::tile_pixels(width, height, tw, th)
        .flatten()
        .collect()
}

/// The AOV pass as an [`Integrator`]: one pass of one sample, the film's tiles are chunks of
/// the trace order (no sums: each chunk reports its rays and hits, scattered into the image in
/// `end_pass`).
struct PrimaryPass<'a> {
    film: FilmSampling,
    tracer: &'a dyn Tracer,
    order: Vec<u32>,
    out: PrimaryHits,
    stats: StageStats,
}

impl Integrator for PrimaryPass<'_> {
    type Worker = ();
    type TileOut = (RayQueue, HitQueue);

    fn film(&self) -> Film {
        let (width, height) = self.film.image_size();
        Film {
            width,
            height,
            tiles: self
                .order
                .chunks(CHUNK_PIXELS)
                .map(|pixels| Tile {
                    pixels: pixels.to_vec(),
                    sums: Vec::new(),
                })
                .collect(),
            spp: 0,
            first_sample: 0,
            per_sample_sums: true,
        }
    }

    fn worker(&self) {}

    fn render_tile(&self, _: &mut (), _: &Pass, tile: &mut Tile) -> (RayQueue, HitQueue) {
        trace_chunk(&self.film, self.tracer, &tile.pixels)
    }

    fn end_pass(&mut self, _: &Pass, film: &mut Film, outs: Vec<(RayQueue, HitQueue)>) {
        let out = &mut self.out;
        for (tile, (rays, hits)) in film.tiles.iter().zip(&outs) {
            for (k, &p) in tile.pixels.iter().enumerate() {
                let p = p as usize;
                out.origin[p] = [rays.ox[k], rays.oy[k], rays.oz[k]];
                out.dir[p] = [rays.dx[k], rays.dy[k], rays.dz[k]];
                out.depth[p] = hits.t[k];
                out.prim[p] = hits.prim[k];
                out.u[p] = hits.u[k];
                out.v[p] = hits.v[k];
            }
        }
    }

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

/// Trace one camera ray per pixel centre of `world`'s `settings.width × settings.height` film
/// (of its crop window if it has one: the image is the window's size) with `tracer` (on
/// `settings.threads` workers).
pub fn primary_hits(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    settings: &RenderSettings,
) -> Result<PrimaryHits> {
    if settings.width == 0 || settings.height == 0 {
        return Err(Error::new("image width and height must be positive"));
    }
    settings.check_crop(&world.source)?;
    let mut film = settings.film_sampling(world);
    let (width, height) = film.image_size();
    // Subpixel 0 of a 1×1 grid is the pixel centre (0.5, 0.5); the grid applies no filter.
    film.sampler = PixelSampler::Grid { n: 1 };
    film.sequence = crate::scene::desc::SampleSequence::Independent;
    film.filter = Filter::Box;
    film.camera.lens_radius = 0.0;
    let n = width as usize * height as usize;
    let mut pass = PrimaryPass {
        film,
        tracer,
        order: trace_order(width, height),
        out: PrimaryHits {
            width,
            height,
            origin: vec![[0.0; 3]; n],
            dir: vec![[0.0; 3]; n],
            depth: vec![f32::INFINITY; n],
            prim: vec![crate::ray::queue::NO_HIT; n],
            u: vec![0.0; n],
            v: vec![0.0; n],
        },
        stats: StageStats::default(),
    };
    let one = DriverSettings {
        first_sample: 0,
        spp: 1,
        pass_spp: 1,
        threads: settings.threads,
    };
    drive(&mut pass, &one, None)?;
    Ok(pass.out)
}

/// Camera rays for the image pixels `pixels` (sample 0, seed 0: the grid sampler draws no
/// random number) and their closest hits; row k of both belongs to `pixels[k]`.
fn trace_chunk(film: &FilmSampling, tracer: &dyn Tracer, pixels: &[u32]) -> (RayQueue, HitQueue) {
    let n = pixels.len();
    let mut paths = PathState::with_capacity(n);
    paths.set_len(n);
    let (mut key, mut fx, mut fy) = (Vec::new(), Vec::new(), Vec::new());
    film.film_pixels(pixels, &mut key, &mut fx, &mut fy);
    for k in 0..n {
        paths.pixel[k] = key[k];
        paths.sample[k] = 0;
        paths.px[k] = fx[k];
        paths.py[k] = fy[k];
    }
    let mut rays = RayQueue::with_capacity(n);
    let mut rows = PathRows::with_capacity(n);
    generate_camera_rays(film, 0, &paths, n, &mut rays, &mut rows);
    let mut hits = HitQueue::with_capacity(n);
    intersect_closest(tracer, &rays, &mut hits);
    (rays, hits)
}

impl PrimaryHits {
    /// One AOV as linear float RGB pixels (the value in all three channels) for an EXR: depth
    /// as is (+inf on a miss), the primitive id as f32 (−1 on a miss; exact below 2^24, which
    /// the caller checks).
    pub fn rgb(&self, aov: Aov) -> Vec<[f32; 3]> {
        match aov {
            Aov::Depth => self.depth.iter().map(|&t| [t; 3]).collect(),
            Aov::Prim => self
                .prim
                .iter()
                .map(|&p| {
                    let x = if p == crate::ray::queue::NO_HIT {
                        -1.0
                    } else {
                        p as f32
                    };
                    [x; 3]
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_order_visits_every_pixel_once() {
        for (w, h) in [(1, 1), (5, 3), (16, 9), (37, 21)] {
            let o = trace_order(w, h);
            let mut seen = vec![false; (w * h) as usize];
            for &p in &o {
                assert!(!seen[p as usize]);
                seen[p as usize] = true;
            }
            assert!(seen.iter().all(|&s| s), "{w}x{h}");
        }
    }
}
