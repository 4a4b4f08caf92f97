//! Path state and the shadow queue, declared once with `soa!`.
//!
//! Two kinds of rows. What a path carries from vertex to vertex (`PathRows`: throughput,
//! depth, MIS pdf, RNG prefix) travels WITH its ray: row i of a `PathRows` belongs to row i of
//! the `RayQueue` beside it, and compaction moves both, so shading reads it contiguously, LANES
//! at a time, with no gather. What the film needs (`PathState`: pixel, sample, the radiance
//! gathered so far) stays at the path's slot in the wave (`RayQueue::path`), because radiance
//! arrives from three places (emitter hits, misses, unoccluded shadow rays) and is summed in
//! bounce order per path, whatever the queue layout.

use crate::film::PixelSums;
use crate::ray::queue::RayQueue;
use crate::soa;

soa! {
    /// One camera sample in flight, by slot: where it goes on the film and the radiance
    /// gathered so far.
    pub struct PathState {
        pub pixel: u32 = u32::MAX,
        pub sample: u32 = 0,
        /// Pixel column and row of the full film as f32 (exact below 2^24), for the camera
        /// stage (`pixel` is the full film's index too: a crop keeps the film's keys).
        pub px: f32 = 0.0,
        pub py: f32 = 0.0,
        pub lr: f32 = 0.0,
        pub lg: f32 = 0.0,
        pub lb: f32 = 0.0,
    }
}

impl PathState {
    /// Start `n` fresh camera samples: slot k is tile pixel j = (first + k) mod np of sample
    /// sample0 + (first + k) / np (np = pixels.len(); `pixels[j]` the pixel's index in the
    /// full film, which keys its random numbers, `tile_x`/`tile_y` its film column and row:
    /// `FilmSampling::film_pixels`), counted up without a division per slot; radiance zero.
    pub fn start_samples(
        &mut self,
        pixels: &[u32],
        tile_x: &[f32],
        tile_y: &[f32],
        sample0: u32,
        first: usize,
        n: usize,
    ) {
        let np = pixels.len();
        self.set_len(n);
        let (mut j, mut sample) = (first % np, sample0 + (first / np) as u32);
        for k in 0..n {
            self.pixel[k] = pixels[j];
            self.sample[k] = sample;
            self.px[k] = tile_x[j];
            self.py[k] = tile_y[j];
            j += 1;
            if j == np {
                j = 0;
                sample += 1;
            }
        }
        self.lr[..n].fill(0.0);
        self.lg[..n].fill(0.0);
        self.lb[..n].fill(0.0);
    }

    /// Add `c` to the radiance gathered by slot `slot`.
    #[inline]
    pub fn add_radiance(&mut self, slot: usize, c: [f32; 3]) {
        self.lr[slot] += c[0];
        self.lg[slot] += c[1];
        self.lb[slot] += c[2];
    }

    /// Add the radiances of slots 0..n to the tile sums `acc` (slot k belongs to tile pixel
    /// (first + k) mod acc.len(), as `start_samples` laid them out), in slot order, i.e. in
    /// sample order per pixel. Returns how many samples were not finite (left out).
    pub fn accumulate(&self, first: usize, n: usize, acc: &mut [PixelSums]) -> u64 {
        let np = acc.len();
        let mut non_finite = 0;
        let mut j = first % np;
        for k in 0..n {
            let l = [self.lr[k], self.lg[k], self.lb[k]];
            if l.iter().all(|x| x.is_finite()) {
                acc[j].add_sample(l);
            } else {
                non_finite += 1;
            }
            j += 1;
            if j == np {
                j = 0;
            }
        }
        non_finite
    }
}

soa! {
    /// What the path of ray row i carries: throughput, vertices found so far (0 while the
    /// camera ray is in flight), the BSDF pdf (solid angle) of the direction that left the
    /// previous vertex (0 = not BSDF-sampled, i.e. a camera ray: full MIS weight), and the RNG
    /// chain state after (seed, pixel, sample) (`luch_kernels::rng::hash_prefix`), hashed once
    /// per path.
    pub struct PathRows {
        pub tr: f32 = 0.0,
        pub tg: f32 = 0.0,
        pub tb: f32 = 0.0,
        pub depth: u32 = 0,
        pub last_pdf: f32 = 0.0,
        pub rng: u32 = 0,
        /// Π η² over the refractions so far (Russian roulette survives with
        /// throughput·η², as Mitsuba: the 1/η² radiance scaling inside glass must not make
        /// roulette kill those paths). Read, written and compacted only in scenes with
        /// dielectrics; 1 elsewhere.
        pub eta2: f32 = 1.0,
        /// The ray cone's width at the ray's origin and its spread angle
        /// (`shade::cones`). Read, written and compacted only when cones are on.
        pub cone_w: f32 = 0.0,
        pub cone_g: f32 = 0.0,
    }
}

soa! {
    /// What an unoccluded shadow ray adds to its path's radiance (already MIS-weighted and
    /// multiplied by the throughput).
    pub struct ShadowPayload {
        pub cr: f32 = 0.0,
        pub cg: f32 = 0.0,
        pub cb: f32 = 0.0,
    }
}

/// Shadow rays (ray + payload, row i of both belongs together; `rays.path` is the path slot).
#[derive(Default, Debug)]
pub struct ShadowQueue {
    pub rays: RayQueue,
    pub payload: ShadowPayload,
}

impl ShadowQueue {
    pub fn len(&self) -> usize {
        self.rays.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rays.is_empty()
    }

    /// Set both parts to `n` rows (padding inert).
    pub fn resize(&mut self, n: usize) {
        self.rays.resize(n);
        self.payload.resize(n);
    }

    /// Set both parts to `n` rows that the caller overwrites (padding inert).
    pub fn set_len(&mut self, n: usize) {
        self.rays.set_len(n);
        self.payload.set_len(n);
    }

    /// Append one shadow ray from `o` along unit `d` over (tmin, tmax) for path slot `slot`,
    /// adding `c` to that slot if unoccluded (for scalar producers; the path tracer's shade
    /// stage writes candidate rows in bulk and compacts them).
    pub fn push(&mut self, o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32, slot: u32, c: [f32; 3]) {
        let i = self.payload.len();
        self.rays.push(o, d, tmin, tmax, slot);
        // Row i is written below; set_len only refills the padding.
        self.payload.set_len(i + 1);
        self.payload.cr[i] = c[0];
        self.payload.cg[i] = c[1];
        self.payload.cb[i] = c[2];
    }

    /// Empty both parts (capacity kept).
    pub fn clear(&mut self) {
        self.rays.clear();
        self.payload.clear();
    }
}
