//! Bidirectional path tracing (Veach & Guibas 1995; Veach 1997, ch. 10; the estimator and
//! its bookkeeping as pbrt-v4's `BDPTIntegrator`), issue 16.
//!
//! Per wave (up to `wave_paths` samples of a tile, sample-major as the path tracer's):
//!
//! 1. **Camera subpaths**: one camera ray per sample (box filter, pinhole or thin lens), then
//!    one batch trace per depth level for all lanes (`shade::bdpt::shade_level`), each hit
//!    stored as a [`Vertex`] in the wave's arena (reused between waves) with its throughput
//!    and its area pdfs pdfFwd (from its own subpath) and pdfRev (from the other side).
//!    A sample whose first hit is a smooth dielectric follows both lobes there, refraction
//!    in its lane and reflection in lane sample + n, weighted 1 − F and F
//!    (`LevelParams::split_lanes`): light seen in glass, which only s = 0 reaches, is then
//!    found by every sample meeting the glass, not by the fraction F of them.
//! 2. **Light subpaths**: a light picked by power, a point uniform by area and a
//!    cosine-weighted direction (uniform for point and spot lights), then the same level
//!    loop in importance mode.
//! 3. **Connections**: every strategy (s, t) with s + t − 1 ≤ max_depth edges: s = 0 (a camera
//!    vertex on an emitter), s = 1 (a fresh light sample at the camera vertex, the path
//!    tracer's next-event estimate), t = 1 (the light vertex seen through the camera: light
//!    tracing, splatted to the pixel it projects to), and s, t ≥ 2 (two stored vertices
//!    joined). No connection touches a delta vertex. The shadow rays of the whole wave are
//!    traced first, as one batch; the unoccluded connections' BSDF values and reverse pdfs
//!    are then evaluated LANES at a time (most connections of a closed scene are occluded).
//! 4. **Weights**: the power heuristic (β = 2) by pbrt's ratio walk over the stored
//!    pdfFwd/pdfRev, with the four pdfs the connection changes replaced ([`mis_weight`]);
//!    no path is walked again or resampled.
//!
//! Depth: a path of s + t vertices has s + t − 1 edges, at most `max_depth` (Mitsuba's
//! convention, as the path tracer: 1 = emitters seen directly). Russian roulette from vertex
//! `rr_depth` on in both subpaths: camera subpaths as the path tracer (q = min(max β · η²,
//! 0.95)), light subpaths on the throughput's change since emission. Subpaths stop at
//! [`MAX_SUBPATH_VERTICES`].
//!
//! Determinism: every number comes from the [`SampleStream`], a pure function of (seed, pixel,
//! sample, subpath, vertex, dimension): the counter-based hash ([`HashStream`], `--sampler
//! independent`) or the pixel's Owen-scrambled Sobol pairs ([`SobolStream`], the default as for
//! the path tracer: on the Cornell box 1.7× lower MSE at equal spp); each sample's work depends
//! on nothing else. Pixel sums and light-tracing splats are fixed-point integers, whose sums do not depend
//! on the order of additions: the image is bit-identical for any thread count, tile or wave
//! size. Splats add to the pixel sums' Σ L only (not to Σ L²: a splat is not one sample of its
//! pixel), so the film's variance estimate covers the t ≥ 2 strategies only.
//!
//! Item 6 of the issue (MLT): a wave's per-sample work (`Worker::run_wave`) asks for random
//! numbers only through a [`SampleStream`]; a primary-sample-space Metropolis layer supplies
//! a stream that reads each chain's primary sample vector at index (subpath, vertex, dim).

// `!(x > 0.0)` is meant: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Lane-indexed loops over parallel arrays read better indexed.
#![allow(clippy::needless_range_loop)]

use super::driver::{drive, Integrator, Pass};
use super::path::Rendered;
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::{to_fixed_fast, Film, PixelSums, Tile};
use crate::ray::queue::{HitQueue, RayQueue};
use crate::scene::compiled::{CompiledScene, NO_LIGHT};
use crate::scene::desc::{Filter, PixelSampler, SampleSequence};
use crate::wavefront::generate::{seed_word, FilmSampling};
use crate::wavefront::shade::bdpt::{
    camera_rays, dot, emit_light, emitter_pdfs, eval_batch, lens_sample, light_emission,
    sample_lights_batch, shade_level, sub, CameraFrame, EvalReq, HashStream, LevelParams,
    LightPick, LightRequest, SampleStream, SobolStream, Subpaths, Vertex, KIND_CAMERA, KIND_LIGHT,
    KIND_SURFACE,
};
use crate::wavefront::shade::tables::{LIGHT_DIRECTIONAL, LIGHT_ENV, NO_TEXTURE};
use crate::wavefront::shade::{ShadeCounts, ShadeTables, SpawnOffset};
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use luch_kernels::rng::hash_prefix;
use luch_kernels::sobol;
use std::time::Instant;

pub use super::driver::Observer;

/// A subpath stores at most this many vertices (vertex 0 included) when the depth is
/// unlimited: Russian roulette ends nearly every subpath far sooner.
pub const MAX_SUBPATH_VERTICES: u32 = 64;

/// Debug and library options of BDPT.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BdptOptions {
    /// Only strategy (s, t), unweighted (the standard BDPT debugging image: each strategy
    /// alone estimates the light of paths with s + t − 1 edges).
    pub strategy: Option<(u32, u32)>,
    /// At a smooth dielectric that is a camera ray's first hit, pick one lobe with
    /// probability F as at every other vertex, instead of following both in two lanes
    /// (`LevelParams::split_lanes`): the baseline the split is measured against.
    pub pick_first_lobe: bool,
}

/// One vertex of a full path for the weights: the area pdfs of generating it from the light
/// side and from the camera side, and whether its BSDF is a delta.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PdfPair {
    pub from_light: f32,
    pub from_camera: f32,
    pub delta: bool,
}

/// The power-heuristic weight of strategy s (s light vertices, the rest from the camera) for
/// the full path `v` (`v[0]` on the light, `v[n − 1]` the camera), by the ratio walk of pbrt's
/// `MISWeight`: `p_{i+1}/p_i = from_light[i]/from_camera[i]`, zero pdfs (delta neighbours)
/// counted as 1. A strategy counts if both vertices it joins are not delta, s' = 0 only if
/// the light is not a delta light, and t' ≥ 1. `v[s − 1]` and `v[s]` (the joined vertices)
/// must already be marked non-delta by the caller.
pub fn mis_weight(v: &[PdfPair], s: usize, delta_light: bool) -> f32 {
    let n = v.len();
    let remap = |x: f32| {
        let x = x as f64;
        if x != 0.0 {
            x * x
        } else {
            1.0
        }
    };
    let mut sum = 0.0f64;
    let mut r = 1.0f64;
    for i in s..n.saturating_sub(1) {
        r *= remap(v[i].from_light) / remap(v[i].from_camera);
        if !v[i].delta && !v[i + 1].delta {
            sum += r;
        }
    }
    r = 1.0;
    for i in (0..s).rev() {
        r *= remap(v[i].from_camera) / remap(v[i].from_light);
        let ok = if i == 0 {
            !delta_light
        } else {
            !v[i - 1].delta
        } && !v[i].delta;
        if ok {
            sum += r;
        }
    }
    let w = 1.0 / (1.0 + sum);
    if w.is_finite() {
        w as f32
    } else {
        0.0
    }
}

/// Everything a wave reads.
pub(crate) struct Ctx<'a> {
    tracer: &'a dyn Tracer,
    tables: &'a ShadeTables,
    pub(crate) film: FilmSampling,
    cam: CameraFrame,
    pub(crate) seed: u32,
    /// Edges at most (u32::MAX: unlimited).
    max_depth: u32,
    rr_depth: u32,
    offset: SpawnOffset,
    wave_paths: usize,
    opts: BdptOptions,
    /// Light-tracing splats are scaled by (film pixels / image pixels).
    splat_scale: f32,
    cam_vertices: u32,
    light_vertices: u32,
}

/// Where a connection's contribution goes.
#[derive(Clone, Copy, Debug)]
enum Target {
    Sample(u32),
    /// (sample, image pixel)
    Pixel(u32, u32),
}

/// An admitted connection: its shadow segment is traced first, and only an unoccluded one
/// gets its BSDF evaluations and MIS weight.
#[derive(Clone, Copy, Debug)]
struct Conn {
    /// Camera lane (a split's reflected half is its sample's lane + the wave's samples).
    p: u32,
    s: u32,
    t: u32,
    /// First of its eval requests (set once the segment is found unoccluded).
    eval: u32,
    /// s = 1: its light sample; t = 1: unused.
    pick: u32,
    /// t = 1: the film pixel (inside the window, window-relative) the light vertex projects
    /// to, and its distance from the lens point (found at admission).
    pix: u32,
    dist: f32,
    /// The eval requests' directions (s = 1: wi at z; s, t ≥ 2: z → y; t = 1: y → lens).
    w: [f32; 3],
}

/// One worker's queues and arenas (reused wave after wave).
#[derive(Default)]
pub struct Worker {
    cam: Subpaths,
    light: Subpaths,
    rays: RayQueue,
    next: RayQueue,
    hits: HitQueue,
    /// Each lane's stream key and sample index (`StreamKey`).
    pub(crate) keys: Vec<u32>,
    pub(crate) indices: Vec<u32>,
    pub(crate) px: Vec<f32>,
    pub(crate) py: Vec<f32>,
    pub(crate) radiance: Vec<[f32; 3]>,
    /// The light-tracing splats of the last `run_lanes`: (lane, image pixel, value).
    pub(crate) splats: Vec<(u32, u32, [f32; 3])>,
    lreq: Vec<LightRequest>,
    lreq_at: Vec<(u32, u32)>,
    picks: Vec<LightPick>,
    pick_of: Vec<u32>,
    evals: Vec<EvalReq>,
    eval_out: Vec<([f32; 3], f32, f32)>,
    conns: Vec<Conn>,
    shadow: RayQueue,
    segments: Vec<([f32; 3], [f32; 3])>,
    occluded: Vec<u8>,
    pdfs: Vec<PdfPair>,
}

/// What one tile reports: its statistics and its light-tracing splats (image pixel, value).
pub struct TileOut {
    stats: StageStats,
    splats: Vec<(u32, [f32; 3])>,
}

fn on_surface(v: &Vertex) -> bool {
    v.kind == KIND_SURFACE || (v.kind == KIND_LIGHT && !v.delta_light)
}

/// pdf (solid angle at `from`) → area at `to`.
fn to_area(pdf: f32, from: [f32; 3], to: &Vertex) -> f32 {
    let d = sub(to.p, from);
    let d2 = dot(d, d);
    if !(d2 > 0.0) {
        return 0.0;
    }
    let c = if on_surface(to) {
        dot(to.ng, d).abs() / d2.sqrt()
    } else {
        1.0
    };
    pdf * c / d2
}

/// The spawn origin of `v` for a segment leaving along `w`, if `v` can scatter towards `w`
/// (the geometric and shading sides agree; non-transmissive surfaces only in front).
fn origin_toward(tables: &ShadeTables, v: &Vertex, w: [f32; 3]) -> Option<[f32; 3]> {
    match v.kind {
        KIND_CAMERA => Some(v.p),
        KIND_LIGHT => {
            if v.delta_light {
                return Some(v.p);
            }
            let c = dot(v.ng, w);
            let two = tables.lights[v.light as usize].two_sided != 0;
            if c > 0.0 {
                Some(v.po)
            } else if two && c < 0.0 {
                Some(v.pb)
            } else {
                None
            }
        }
        _ => {
            let cg = dot(v.ng, w);
            let cs = dot(v.ns, w);
            if !(cg * cs > 0.0) || (!v.transmits && cg <= 0.0) {
                return None;
            }
            Some(if cg > 0.0 { v.po } else { v.pb })
        }
    }
}

fn req(v: &Vertex, wo: [f32; 3], wi: [f32; 3]) -> EvalReq {
    EvalReq {
        ns: v.ns,
        t1: v.t1,
        uv: v.uv,
        material: v.material,
        wo,
        wi,
    }
}

fn neg(a: [f32; 3]) -> [f32; 3] {
    a.map(|x| -x)
}

fn mul3(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}

fn scale3(a: [f32; 3], k: f32) -> [f32; 3] {
    a.map(|x| x * k)
}

fn nonzero(a: [f32; 3]) -> bool {
    a.iter().any(|&x| x > 0.0)
}

/// The replaced pdfs of one connection (see [`mis_weight`]).
#[derive(Clone, Copy, Debug, Default)]
struct Over {
    /// pdf of pt from the light side, of pt's predecessor from the light side.
    pt: f32,
    pt_minus: f32,
    /// pdf of qs from the camera side, of qs's predecessor from the camera side.
    qs: f32,
    qs_minus: f32,
    /// s = 1 with a fresh light sample: the sampled light vertex's (pdf from the light,
    /// delta light).
    sampled: Option<(f32, bool)>,
}

impl<'a> Ctx<'a> {
    /// The context of a render of `world` with settings `s`.
    pub(crate) fn new(
        world: &CompiledScene,
        tracer: &'a dyn Tracer,
        tables: &'a ShadeTables,
        s: &RenderSettings,
        opts: &BdptOptions,
    ) -> Self {
        let film = s.film_sampling(world);
        let max_depth = s.max_depth.unwrap_or(u32::MAX);
        let (w, h) = s.image_size();
        let cam_vertices = (max_depth as u64 + 1).min(MAX_SUBPATH_VERTICES as u64) as u32;
        let light_vertices = (max_depth as u64).min(MAX_SUBPATH_VERTICES as u64) as u32;
        Ctx {
            tracer,
            tables,
            film,
            cam: CameraFrame::new(world.camera, s.width, s.height),
            seed: seed_word(s.seed),
            max_depth,
            rr_depth: s.rr_depth,
            offset: s.offset,
            wave_paths: s.wave_paths,
            opts: *opts,
            splat_scale: (s.width as f64 * s.height as f64 / (w as f64 * h as f64)) as f32,
            cam_vertices,
            light_vertices,
        }
    }

    fn allowed(&self, s: u32, t: u32) -> bool {
        let edges = (s + t) as u64 - 1;
        if s + t < 2 || edges > self.max_depth as u64 {
            return false;
        }
        match self.opts.strategy {
            Some(st) => st == (s, t),
            None => true,
        }
    }

    /// The weight of strategy (s, t) of camera lane `p` joined to light lane `pl` (its
    /// sample's).
    #[allow(clippy::too_many_arguments)]
    fn weight(
        &self,
        cam: &Subpaths,
        lit: &Subpaths,
        p: usize,
        pl: usize,
        s: usize,
        t: usize,
        o: &Over,
        pdfs: &mut Vec<PdfPair>,
    ) -> f32 {
        if self.opts.strategy.is_some() {
            return 1.0;
        }
        let n = s + t;
        pdfs.clear();
        let mut delta_light = false;
        for i in 0..s {
            if i == 0 {
                if let Some((pf, dl)) = o.sampled {
                    pdfs.push(PdfPair {
                        from_light: pf,
                        from_camera: 0.0,
                        delta: false,
                    });
                    delta_light = dl;
                    continue;
                }
            }
            let y = lit.vertex(pl, i);
            if i == 0 {
                delta_light = y.delta_light;
            }
            pdfs.push(PdfPair {
                from_light: y.pdf_fwd,
                from_camera: y.pdf_rev,
                delta: y.delta,
            });
        }
        for i in s..n {
            let z = cam.vertex(p, n - 1 - i);
            pdfs.push(PdfPair {
                from_light: z.pdf_rev,
                from_camera: z.pdf_fwd,
                delta: z.delta,
            });
        }
        if s >= 1 {
            pdfs[s - 1].from_camera = o.qs;
            pdfs[s - 1].delta = false;
        }
        if s >= 2 {
            pdfs[s - 2].from_camera = o.qs_minus;
        }
        pdfs[s].from_light = o.pt;
        pdfs[s].delta = false;
        if t >= 2 {
            pdfs[s + 1].from_light = o.pt_minus;
        }
        mis_weight(pdfs, s, delta_light)
    }
}

impl Worker {
    /// The sample of camera lane `p`, whose light subpath it joins and whose radiance it adds
    /// to: lanes 0..n are the wave's n samples (one light subpath each), and lane p + n is
    /// the reflected half of sample p's first-hit split (`LevelParams::split_lanes`).
    #[inline]
    fn sample_of(&self, p: usize) -> usize {
        let n = self.light.state.len();
        if p >= n {
            p - n
        } else {
            p
        }
    }

    /// Samples `first..first + n` of the tile's sample-major enumeration (pixels × samples
    /// from `sample0`): their estimates into `acc`, their splats into `splats`.
    #[allow(clippy::too_many_arguments)]
    fn run_wave(
        &mut self,
        ctx: &Ctx,
        stream: &dyn SampleStream,
        pixels: &[u32],
        sample0: u32,
        first: usize,
        n: usize,
        acc: &mut [PixelSums],
        splats: &mut Vec<(u32, [f32; 3])>,
        st: &mut StageStats,
    ) {
        let np = pixels.len();
        let win = ctx.film.window;
        let iw = win.width.max(1);
        let sobol = ctx.film.sequence == SampleSequence::Sobol;
        self.keys.clear();
        self.indices.clear();
        self.px.clear();
        self.py.clear();
        for k in 0..n {
            let j = (first + k) % np;
            let sample = sample0 + ((first + k) / np) as u32;
            let p = pixels[j];
            let (x, y) = (win.x + p % iw, win.y + p / iw);
            let pixel = y * ctx.film.width + x;
            if sobol {
                self.keys.push(sobol::pixel_key(ctx.seed, pixel));
                self.indices.push(sample);
            } else {
                self.keys.push(hash_prefix(ctx.seed, pixel, sample));
                self.indices.push(0);
            }
            self.px.push(x as f32);
            self.py.push(y as f32);
        }
        if sobol {
            self.run_lanes(ctx, &SobolStream, st);
        } else {
            self.run_lanes(ctx, stream, st);
        }
        splats.extend(self.splats.iter().map(|&(_, px, c)| (px, c)));
        let t4 = Instant::now();
        for k in 0..n {
            let l = self.radiance[k];
            if l.iter().all(|x| x.is_finite()) {
                acc[(first + k) % np].add_sample(l);
            } else {
                st.non_finite += 1;
            }
        }
        st.t_accumulate += t4.elapsed().as_secs_f64();
    }

    /// One BDPT sample per lane k < `self.keys.len()`: stream key (`self.keys[k]`,
    /// `self.indices[k]`), film pixel
    /// (`self.px[k]`, `self.py[k]`) (integers; the jitter is the stream's). Leaves each lane's
    /// own-pixel estimate in `self.radiance[k]` and its light-tracing splats, in a fixed
    /// order, in `self.splats` as (lane, image pixel, value). Shared with MLT, whose lanes are
    /// its chains.
    pub(crate) fn run_lanes(&mut self, ctx: &Ctx, stream: &dyn SampleStream, st: &mut StageStats) {
        let t0 = Instant::now();
        let n = self.keys.len();
        let cam_lanes = if ctx.opts.pick_first_lobe { n } else { 2 * n };
        self.cam.reset(cam_lanes, ctx.cam_vertices as usize);
        self.light.reset(n, ctx.light_vertices.max(1) as usize);
        for k in 0..n {
            let (key, index) = (self.keys[k], self.indices[k]);
            self.cam.state[k].key = key;
            self.cam.state[k].index = index;
            self.light.state[k].key = key;
            self.light.state[k].index = index;
        }
        self.radiance.clear();
        self.radiance.resize(n, [0.0; 3]);
        self.splats.clear();
        st.samples += n as u64;
        st.rays_primary += n as u64;
        camera_rays(
            &ctx.cam,
            stream,
            &self.px,
            &self.py,
            &mut self.cam,
            &mut self.rays,
        );
        st.t_generate += t0.elapsed().as_secs_f64();
        let mut counts = ShadeCounts::default();
        self.trace_levels(ctx, stream, false, st, &mut counts);
        if !ctx.tables.lights.is_empty() && ctx.light_vertices >= 1 {
            let t1 = Instant::now();
            emit_light(ctx.tables, stream, n, &mut self.light, &mut self.rays);
            st.t_generate += t1.elapsed().as_secs_f64();
            if ctx.light_vertices >= 2 {
                compact(&mut self.rays);
                self.trace_levels(ctx, stream, true, st, &mut counts);
            }
        }
        st.shade.merge(&counts);
        self.connect(ctx, stream, n, st);
    }

    /// Trace the rays in `self.rays` level by level into the camera or light subpaths.
    fn trace_levels(
        &mut self,
        ctx: &Ctx,
        stream: &dyn SampleStream,
        light: bool,
        st: &mut StageStats,
        counts: &mut ShadeCounts,
    ) {
        let lp = LevelParams {
            offset: ctx.offset,
            light,
            max_vertices: if light {
                ctx.light_vertices
            } else {
                ctx.cam_vertices
            },
            rr_depth: ctx.rr_depth,
            split_lanes: if light || ctx.opts.pick_first_lobe {
                0
            } else {
                self.keys.len() as u32
            },
        };
        let mut level = 0usize;
        while !self.rays.is_empty() {
            if !light {
                st.count_alive(level, self.rays.len() as u64);
            }
            if level > 0 || light {
                st.rays_secondary += self.rays.len() as u64;
            }
            let ta = Instant::now();
            ctx.tracer.intersect_closest(&self.rays, &mut self.hits);
            let tb = Instant::now();
            let sp = if light {
                &mut self.light
            } else {
                &mut self.cam
            };
            shade_level(
                ctx.tables,
                &lp,
                stream,
                &self.rays,
                &self.hits,
                sp,
                &mut self.next,
                counts,
            );
            let tc = Instant::now();
            std::mem::swap(&mut self.rays, &mut self.next);
            compact(&mut self.rays);
            st.t_intersect += (tb - ta).as_secs_f64();
            st.t_shade += (tc - tb).as_secs_f64();
            st.t_extend += tc.elapsed().as_secs_f64();
            level += 1;
        }
    }

    /// Every strategy of samples 0..n: s = 0 added at once; the others admitted by geometry
    /// (sides, the lens projection), their shadow segments traced as one batch, and only the
    /// unoccluded ones evaluated (BSDFs, MIS weight) and added. Evaluating after the shadow
    /// test, not before, is what a closed scene needs: in scenes/gap.toml most camera vertices
    /// are in the room and most light vertices inside the box, and every such pair is
    /// occluded. The contributions are added in connection order either way (same pixels).
    fn connect(&mut self, ctx: &Ctx, stream: &dyn SampleStream, n: usize, st: &mut StageStats) {
        let t2 = Instant::now();
        let tables = ctx.tables;
        let have_lights = !tables.lights.is_empty();
        self.segments.clear();
        self.conns.clear();
        self.evals.clear();
        // s = 1 light samples at every camera vertex that may connect.
        self.lreq.clear();
        self.lreq_at.clear();
        self.pick_of.clear();
        let cam_lanes = self.cam.state.len();
        for p in 0..cam_lanes {
            let tc = self.cam.len(p);
            for t in 2..=tc {
                let z = self.cam.vertex(p, t - 1);
                if have_lights && !z.delta && ctx.allowed(1, t as u32) {
                    let st = &self.cam.state[p];
                    self.lreq.push((z.p, (st.key, st.index), (t - 1) as u32));
                    self.lreq_at.push((p as u32, t as u32));
                }
            }
        }
        sample_lights_batch(tables, ctx.offset, stream, &self.lreq, &mut self.picks);
        st.shade.light_samples += self.lreq.len() as u64;
        let mut next_pick = 0usize;
        for p in 0..cam_lanes {
            // The sample of camera lane p (a split's reflected half is lane sample + n): its
            // light subpath, its radiance.
            let pl = self.sample_of(p);
            let tc = self.cam.len(p);
            let sl = self.light.len(pl);
            for t in 1..=tc {
                // By reference: a Vertex is ~170 bytes, and the (s, t) loop below reads it
                // for every light vertex.
                let z = self.cam.vertex(p, t - 1);
                // s = 0: the camera vertex on an emitter.
                if t >= 2 && ctx.allowed(0, t as u32) && nonzero(z.le) {
                    // An emitter that is not light-sampled: no other strategy finds it.
                    let w = if z.light == NO_LIGHT || !have_lights {
                        1.0
                    } else {
                        let zm = self.cam.vertex(p, t - 2);
                        let (ppos, pdir) = emitter_pdfs(tables, z, z.wprev);
                        let o = Over {
                            pt: ppos,
                            pt_minus: to_area(pdir, z.p, zm),
                            ..Over::default()
                        };
                        ctx.weight(&self.cam, &self.light, p, pl, 0, t, &o, &mut self.pdfs)
                    };
                    let c = scale3(mul3(z.beta, z.le), w);
                    let r = &mut self.radiance[pl];
                    for k in 0..3 {
                        r[k] += c[k];
                    }
                }
                if t >= 2 && !z.delta && have_lights && ctx.allowed(1, t as u32) {
                    // s = 1: the light sample taken at this vertex.
                    let pick = next_pick;
                    next_pick += 1;
                    debug_assert_eq!(self.lreq_at[pick], (p as u32, t as u32));
                    let lp = self.picks[pick];
                    let o = if lp.valid && nonzero(lp.li) {
                        origin_toward(tables, z, lp.wi)
                    } else {
                        None
                    };
                    if let Some(o) = o {
                        self.segments.push((o, lp.qo));
                        self.conns.push(Conn {
                            p: p as u32,
                            s: 1,
                            t: t as u32,
                            eval: 0,
                            pick: pick as u32,
                            pix: 0,
                            dist: 0.0,
                            w: lp.wi,
                        });
                    }
                }
                for s in 1..=sl {
                    // s = 1 with t >= 2 is the fresh light sample above; t = 1 (light
                    // tracing) once per sample, from its own lane.
                    if (s == 1 && t >= 2) || (t == 1 && p >= n) || !ctx.allowed(s as u32, t as u32)
                    {
                        continue;
                    }
                    let y = self.light.vertex(pl, s - 1);
                    if y.delta || (t >= 2 && z.delta) {
                        continue;
                    }
                    let (mut pix, mut dist) = (0, 0.0);
                    let (o, q, w);
                    if t == 1 {
                        let st = &self.light.state[pl];
                        let lens =
                            lens_sample(&ctx.cam, stream, (st.key, st.index), (s - 1) as u32);
                        // The light vertex seen through the lens: inside the film's window,
                        // and y can send light towards it.
                        let Some((rx, ry, dir, d)) = ctx.cam.project(lens, y.p) else {
                            continue;
                        };
                        let win = ctx.film.window;
                        let (fx, fy) = (rx as u32, ry as u32);
                        if fx < win.x
                            || fy < win.y
                            || fx >= win.x + win.width
                            || fy >= win.y + win.height
                        {
                            continue;
                        }
                        let Some(oy) = origin_toward(tables, y, neg(dir)) else {
                            continue;
                        };
                        pix = (fy - win.y) * win.width + (fx - win.x);
                        dist = d;
                        (o, q, w) = (oy, lens, neg(dir));
                    } else {
                        let d = sub(y.p, z.p);
                        let dl = dot(d, d).sqrt();
                        if !(dl > 0.0) {
                            continue;
                        }
                        let wz = d.map(|x| x / dl);
                        let (Some(oz), Some(oy)) = (
                            origin_toward(tables, z, wz),
                            origin_toward(tables, y, neg(wz)),
                        ) else {
                            continue;
                        };
                        (o, q, w) = (oz, oy, wz);
                    }
                    self.segments.push((o, q));
                    self.conns.push(Conn {
                        p: p as u32,
                        s: s as u32,
                        t: t as u32,
                        eval: 0,
                        pick: 0,
                        pix,
                        dist,
                        w,
                    });
                }
            }
        }
        // The shadow segments as one queue (origin, end − origin, t in (0, 1)).
        let q = &mut self.shadow;
        q.set_len(self.segments.len());
        for (i, &(o, e)) in self.segments.iter().enumerate() {
            q.ox[i] = o[0];
            q.oy[i] = o[1];
            q.oz[i] = o[2];
            q.dx[i] = e[0] - o[0];
            q.dy[i] = e[1] - o[1];
            q.dz[i] = e[2] - o[2];
            q.tmin[i] = 0.0;
            q.tmax[i] = 1.0;
            q.path[i] = i as u32;
        }
        let t3 = Instant::now();
        st.t_accumulate += (t3 - t2).as_secs_f64();
        let ns = self.shadow.len();
        if ns > 0 {
            st.rays_shadow += ns as u64;
            let padded = self.shadow.ox.len();
            if self.occluded.len() < padded {
                self.occluded.resize(padded, 1);
            }
            ctx.tracer.occluded(&self.shadow, &mut self.occluded);
        }
        let t4 = Instant::now();
        st.t_occlude += (t4 - t3).as_secs_f64();
        // The unoccluded connections' BSDF evaluations, as one batch.
        let mut conns = std::mem::take(&mut self.conns);
        let mut live = 0;
        for i in 0..conns.len() {
            if self.occluded[i] != 0 {
                continue;
            }
            let mut c = conns[i];
            c.eval = self.evals.len() as u32;
            let (p, s, t) = (c.p as usize, c.s as usize, c.t as usize);
            let pl = self.sample_of(p);
            if t == 1 {
                if s >= 2 {
                    let y = self.light.vertex(pl, s - 1);
                    self.evals.push(req(y, c.w, y.wprev));
                }
            } else if s == 1 {
                let z = self.cam.vertex(p, t - 1);
                self.evals.push(req(z, z.wprev, c.w));
            } else {
                let z = self.cam.vertex(p, t - 1);
                let y = self.light.vertex(pl, s - 1);
                self.evals.push(req(z, z.wprev, c.w));
                self.evals.push(req(y, neg(c.w), y.wprev));
            }
            conns[live] = c;
            live += 1;
        }
        conns.truncate(live);
        eval_batch(tables, &self.evals, &mut self.eval_out);
        for c in &conns {
            self.finish(ctx, c);
        }
        self.conns = conns;
        st.t_accumulate += t4.elapsed().as_secs_f64();
    }

    /// An unoccluded connection's weighted contribution, added to its sample or splatted.
    fn finish(&mut self, ctx: &Ctx, c: &Conn) {
        let tables = ctx.tables;
        let (p, s, t) = (c.p as usize, c.s as usize, c.t as usize);
        let pl = self.sample_of(p);
        let ev = |k: u32| self.eval_out[(c.eval + k) as usize];
        let (contrib, over, target) = if s == 1 && t >= 2 {
            let z = self.cam.vertex(p, t - 1);
            let lp = self.picks[c.pick as usize];
            let (fz, pdf_z, pdf_r) = ev(0);
            if !nonzero(fz) {
                return;
            }
            let d = sub(lp.q, z.p);
            let d2 = dot(d, d);
            let contrib = scale3(mul3(mul3(z.beta, fz), lp.li), 1.0 / lp.pdf);
            let cos_l = if lp.delta {
                1.0
            } else {
                dot(lp.nl, lp.wi).abs()
            };
            let zm = self.cam.vertex(p, t - 2);
            let over = Over {
                pt: lp.pdf_emit_dir * dot(z.ng, lp.wi).abs() / d2,
                pt_minus: to_area(pdf_r, z.p, zm),
                qs: pdf_z * cos_l / d2,
                qs_minus: 0.0,
                sampled: Some((lp.pdf_pos, lp.delta)),
            };
            (contrib, over, Target::Sample(pl as u32))
        } else if t == 1 {
            let y = self.light.vertex(pl, s - 1);
            // Admission projected y through the lens into the window and checked that y
            // sends light towards it (`c.w`).
            let (wy, dist) = (c.w, c.dist);
            let dir = neg(wy);
            let d2 = dist * dist;
            let cos_c = dot(dir, ctx.cam.camera.forward);
            let cam_term = 1.0 / (ctx.cam.area * cos_c * cos_c * cos_c * d2);
            let pdf_cam = ctx.cam.pdf_dir(dir);
            let cos_y = if on_surface(y) {
                dot(y.ng, dir).abs()
            } else {
                1.0
            };
            let mut over = Over {
                qs: pdf_cam * cos_y / d2,
                ..Over::default()
            };
            let contrib = if s == 1 {
                let (le, cl, _) = light_emission(tables, y, wy);
                scale3(mul3(y.beta, le), cl * cam_term)
            } else {
                let (fy, pdf, _) = ev(0);
                let cw = dot(y.ng, y.wprev).abs();
                if !(cw > 0.0) {
                    return;
                }
                let fstar = scale3(fy, dot(y.ng, wy).abs() / cw);
                over.qs_minus = to_area(pdf, y.p, self.light.vertex(pl, s - 2));
                scale3(mul3(y.beta, fstar), cam_term)
            };
            (contrib, over, Target::Pixel(pl as u32, c.pix))
        } else {
            let z = self.cam.vertex(p, t - 1);
            let y = self.light.vertex(pl, s - 1);
            let d = sub(y.p, z.p);
            let d2 = dot(d, d);
            let w = d.map(|x| x / d2.sqrt());
            let (fz, pdf_z, pdf_zr) = ev(0);
            let (fy, pdf_yr, pdf_y) = ev(1);
            let cw = dot(y.ng, y.wprev).abs();
            if !nonzero(fz) || !nonzero(fy) || !(cw > 0.0) {
                return;
            }
            let fstar = scale3(fy, dot(y.ng, w).abs() / cw);
            let contrib = scale3(mul3(mul3(z.beta, fz), mul3(fstar, y.beta)), 1.0 / d2);
            let over = Over {
                pt: to_area(pdf_y, y.p, z),
                pt_minus: to_area(pdf_zr, z.p, self.cam.vertex(p, t - 2)),
                qs: to_area(pdf_z, z.p, y),
                qs_minus: to_area(pdf_yr, y.p, self.light.vertex(pl, s - 2)),
                sampled: None,
            };
            (contrib, over, Target::Sample(pl as u32))
        };
        if !nonzero(contrib) || !contrib.iter().all(|x| x.is_finite()) {
            return;
        }
        let w = ctx.weight(&self.cam, &self.light, p, pl, s, t, &over, &mut self.pdfs);
        let mut cw = scale3(contrib, w);
        if matches!(target, Target::Pixel(..)) {
            cw = scale3(cw, ctx.splat_scale);
        }
        if !nonzero(cw) {
            return;
        }
        match target {
            Target::Sample(p) => {
                let r = &mut self.radiance[p as usize];
                for k in 0..3 {
                    r[k] += cw[k];
                }
            }
            Target::Pixel(p, px) => self.splats.push((p, px, cw)),
        }
    }
}

/// Drop the rows of ended subpaths (path = NO_PATH), keeping the others' order.
fn compact(q: &mut RayQueue) {
    let n = q.len();
    let mut k = 0;
    for i in 0..n {
        if q.path[i] != crate::wavefront::shade::NO_PATH {
            if k != i {
                q.ox[k] = q.ox[i];
                q.oy[k] = q.oy[i];
                q.oz[k] = q.oz[i];
                q.dx[k] = q.dx[i];
                q.dy[k] = q.dy[i];
                q.dz[k] = q.dz[i];
                q.tmin[k] = q.tmin[i];
                q.tmax[k] = q.tmax[i];
                q.path[k] = q.path[i];
            }
            k += 1;
        }
    }
    q.set_len(k);
}

/// The BDPT integrator over one film.
struct Bdpt<'a> {
    ctx: Ctx<'a>,
    tile: u32,
    stats: StageStats,
    /// Image pixel → (tile, index in tile), made at the first splat merge.
    where_: Vec<(u32, u32)>,
}

impl Integrator for Bdpt<'_> {
    type Worker = Worker;
    type TileOut = TileOut;

    fn film(&self) -> Film {
        let (w, h) = self.ctx.film.image_size();
        let mut film = Film::new(w, h, self.tile);
        // Light-tracing splats add to pixels they were not sampled for.
        film.per_sample_sums = false;
        film
    }

    fn worker(&self) -> Worker {
        Worker::default()
    }

    fn render_tile(&self, w: &mut Worker, pass: &Pass, tile: &mut Tile) -> TileOut {
        let mut st = StageStats::default();
        let mut splats = Vec::new();
        let stream = HashStream;
        let total = tile.pixels.len() * pass.samples.len();
        let cap = self.ctx.wave_paths.max(1);
        let mut first = 0;
        while first < total {
            let n = cap.min(total - first);
            w.run_wave(
                &self.ctx,
                &stream,
                &tile.pixels,
                pass.samples.start,
                first,
                n,
                &mut tile.sums,
                &mut splats,
                &mut st,
            );
            first += n;
        }
        TileOut { stats: st, splats }
    }

    fn end_pass(&mut self, _: &Pass, film: &mut Film, outs: Vec<TileOut>) {
        if self.where_.is_empty() {
            let np = film.width as usize * film.height as usize;
            self.where_ = vec![(0, 0); np];
            for (ti, t) in film.tiles.iter().enumerate() {
                for (k, &px) in t.pixels.iter().enumerate() {
                    self.where_[px as usize] = (ti as u32, k as u32);
                }
            }
        }
        for o in &outs {
            self.stats.merge(&o.stats);
            for &(px, c) in &o.splats {
                if !c.iter().all(|x| x.is_finite()) {
                    continue;
                }
                let (ti, k) = self.where_[px as usize];
                let s = &mut film.tiles[ti as usize].sums[k as usize];
                for ch in 0..3 {
                    s.sum[ch] = s.sum[ch].saturating_add(to_fixed_fast(c[ch] as f64));
                }
            }
        }
    }

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

/// Refuse what BDPT does not render correctly, naming the scene and the feature.
pub(crate) fn check_scene(
    world: &CompiledScene,
    tables: &ShadeTables,
    s: &RenderSettings,
    name: &str,
) -> Result<()> {
    let src = &world.source;
    if let Some(l) = tables
        .lights
        .iter()
        .find(|l| l.kind == LIGHT_DIRECTIONAL || l.kind == LIGHT_ENV)
    {
        let what = if l.kind == LIGHT_ENV {
            "an environment map"
        } else {
            "a directional light"
        };
        return Err(Error::new(format!(
            "{src}: {name} supports area, point and spot lights; this scene has {what} (use \
             integrator path)"
        )));
    }
    if tables.lights.iter().any(|l| l.tex != NO_TEXTURE) {
        return Err(Error::new(format!(
            "{src}: {name} does not evaluate emission textures at light vertices; this scene has \
             a textured emitter (use integrator path or sppm)"
        )));
    }
    if tables.features.background {
        return Err(Error::new(format!(
            "{src}: {name} does not trace light from the background, which lights this scene (set \
             [background] color = 0, or use integrator path)"
        )));
    }
    if s.hide_emitters {
        return Err(Error::new(format!(
            "{src}: {name} does not support hide_emitters (use integrator path)"
        )));
    }
    if s.filter != Filter::Box {
        return Err(Error::new(format!(
            "{src}: {name} splats light-traced paths with the box pixel filter only; this render \
             asks for {:?} (set [film] filter = \"box\")",
            s.filter
        )));
    }
    if s.sampler != PixelSampler::Random {
        return Err(Error::new(format!(
            "{src}: {name} places its camera samples uniformly in the pixel; pixel sampler \
             {:?} is not supported (set [film] sampler = \"random\")",
            s.sampler
        )));
    }
    Ok(())
}

/// Render `world` by BDPT with `tracer` answering ray queries.
pub fn render(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    render_with(world, tracer, s, &BdptOptions::default(), observer)
}

/// [`render`] with BDPT's own options (a single strategy for debugging).
pub fn render_with(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    opts: &BdptOptions,
    observer: Option<Observer>,
) -> Result<Rendered> {
    s.validate(&world.source)?;
    let tables = ShadeTables::new(world);
    check_scene(world, &tables, s, "bdpt")?;
    if let Some((ss, tt)) = opts.strategy {
        if tt == 0 || ss + tt < 2 {
            return Err(Error::new(format!(
                "bdpt strategy s={ss}, t={tt}: t must be at least 1 and s + t at least 2"
            )));
        }
    }
    let mut it = Bdpt {
        ctx: Ctx::new(world, tracer, &tables, s, opts),
        tile: s.tile,
        stats: StageStats::default(),
        where_: Vec::new(),
    };
    let d = drive(&mut it, &s.driver(), observer)?;
    Ok(Rendered {
        film: d.film,
        stats: it.stats,
        wall_seconds: d.wall_seconds,
        threads: d.threads,
        cancelled: d.cancelled,
    })
}
