//! Primary-sample-space Metropolis light transport (Kelemen, Szirmay-Kalos, Antal & Csonka
//! 2002) over the whole BDPT sample of `integrator::bdpt`, issue 16 item 2.
//!
//! **The state** of a chain is a primary sample vector u ∈ [0, 1)^∞: every number one BDPT
//! sample reads (`SampleStream`, indexed by subpath, vertex and dimension) plus two numbers
//! placing the camera sample on the image (x = u₀·W, y = u₁·H: the pixel and its jitter). The
//! BDPT sample of u gives a set of contributions: its own pixel's estimate (the strategies
//! t ≥ 2) and its light-tracing splats (t = 1) to other pixels. The chain's target function is
//! f(u) = luminance of their sum. *Why this form and not pbrt-v4's multiplexed one* (one
//! (s, t) strategy per state, Hachisuka et al. 2014): it drives `bdpt::Worker::run_lanes`
//! unchanged, every lane one chain, so a mutation is traced as one wavefront BDPT batch with
//! every strategy combined by BDPT's MIS weights, a lower-variance f per mutation; the price
//! is a whole BDPT sample per mutation (all connections), where the multiplexed form traces
//! one connection.
//!
//! **Mutations** ([`MltSampler`], as pbrt's `MLTSampler`): with probability `large_step` a
//! large step (fresh uniform numbers), else a small step (each coordinate moved by a normal
//! of deviation `sigma`, wrapped to [0, 1)). Coordinates are stored lazily per chain (value,
//! backup, iteration last modified) and brought up to date when read; every number is a
//! counter-based hash of (chain, iteration, coordinate), so a lazily updated coordinate is
//! bit for bit what updating every coordinate at every iteration would give (tested).
//!
//! **Normalisation**: b = E\[f\] from `bootstrap` independent samples (u uniform); each chain
//! starts at a bootstrap sample picked with probability ∝ f, so the chains start close to
//! their stationary distribution f/b. b's relative standard error, σ_f / (b √bootstrap), is
//! the start-up error of the image's overall scale ([`MltReport::b_rel_error`]).
//!
//! **Estimate**: `spp × pixels` mutations in total (so `--spp` keeps meaning samples per
//! pixel), shared out over the chains. Every iteration splats both the proposal (weight a)
//! and the current state (weight 1 − a) with their expected values: contribution × b ·
//! weight / f. The current state's weights are summed while it stays and splatted once when
//! it is replaced (the same sum).
//!
//! **Determinism**: a chain's numbers depend only on (seed, chain), its bootstrap start only on
//! (seed, bootstrap size); the splats are fixed-point integers, whose sums do not depend on
//! the order of additions. The image is bit-identical for any thread count for a given seed
//! and chain count.

// `!(x > 0.0)` is meant: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::bdpt::{check_scene, BdptOptions, Ctx, Worker, MAX_SUBPATH_VERTICES};
use super::path::Rendered;
use super::settings::RenderSettings;
use super::worker_pool;
use crate::accel::tracer::Tracer;
use crate::film::{to_fixed_fast, Film};
use crate::scene::compiled::CompiledScene;
use crate::scene::image::luminance;
use crate::wavefront::shade::bdpt::{SampleStream, StreamKey, DIM_FILM_X, DIM_FILM_Y, SUB_CAMERA};
use crate::wavefront::shade::ShadeTables;
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use luch_kernels::rng::{hash_prefix, hash_step, unit_from_bits1};
use luch_kernels::simd::{Vf, Vu, LANES};
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

pub use super::driver::Observer;

/// The most chains (`chains`, `--mlt-chains`).
pub const MAX_CHAINS: u32 = 1 << 20;
/// The most bootstrap samples.
pub const MAX_BOOTSTRAP: u32 = 1 << 28;

/// Dimensions per (subpath, vertex) in the primary sample vector (BDPT uses 0..=9).
const NDIM: u32 = 16;
/// Coordinates 0 and 1 place the camera sample on the image.
const IDX_FILM_X: u32 = 0;
const IDX_FILM_Y: u32 = 1;

/// Key words of the chain's numbers.
const WORD_CHAIN: u32 = 0x4d4c_5443; // "MLTC"
const WORD_BOOT: u32 = 0x4d4c_5442; // "MLTB"
const WORD_PICK: u32 = 0x4d4c_5450; // "MLTP"
const WORD_LARGE: u32 = 0x4c41_5247; // "LARG"
const WORD_ACCEPT: u32 = 0x4143_4350; // "ACCP"
const WORD_FRESH: u32 = 0x4652_5348; // "FRSH"
const WORD_SMALL: u32 = 0x534d_414c; // "SMAL"

/// The coordinate of BDPT's number (subpath, vertex, dim) in the primary sample vector, None
/// past the stored vertices (padding lanes).
pub fn coordinate(subpath: u32, vertex: u32, dim: u32) -> Option<u32> {
    if subpath > 1 || vertex >= MAX_SUBPATH_VERTICES || dim >= NDIM {
        return None;
    }
    Some(2 + (vertex * 2 + subpath) * NDIM + dim)
}

fn hash_iteration(key: u32, iteration: u64, word: u32) -> u32 {
    hash_step(
        hash_step(hash_step(key, iteration as u32), (iteration >> 32) as u32),
        word,
    )
}

/// Coordinate `index` of the fresh uniform vector with key `key` (a large step's, or a
/// bootstrap sample's).
pub fn fresh_uniform(key: u32, index: u32) -> f32 {
    unit_from_bits1(hash_step(hash_step(key ^ WORD_FRESH, index), 0x9e37_79b9))
}

/// The key of the fresh vector a large step of chain `chain_key` at `iteration` draws.
pub fn large_step_key(chain_key: u32, iteration: u64) -> u32 {
    hash_iteration(chain_key, iteration, WORD_FRESH)
}

/// The small step of chain `chain_key` at `iteration` for coordinate `index`: a normal of
/// deviation `sigma` (Box–Muller on two hashed uniforms).
pub fn perturbation(chain_key: u32, iteration: u64, index: u32, sigma: f32) -> f32 {
    let h = hash_step(hash_iteration(chain_key, iteration, WORD_SMALL), index);
    let u1 = 1.0 - unit_from_bits1(hash_step(h, 1)) as f64; // (0, 1]
    let u2 = unit_from_bits1(hash_step(h, 2)) as f64;
    let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
    (sigma as f64 * n) as f32
}

/// `x + d` wrapped to [0, 1).
pub fn wrap(x: f32, d: f32) -> f32 {
    let v = x + d;
    let v = v - v.floor();
    if v >= 1.0 {
        0.0
    } else {
        v
    }
}

#[derive(Clone, Copy, Debug)]
struct Coord {
    value: f32,
    backup: f32,
    /// Iteration of `value` (−1: never read).
    modified: i64,
    backup_modified: i64,
}

const UNREAD: Coord = Coord {
    value: 0.0,
    backup: 0.0,
    modified: -1,
    backup_modified: -1,
};

/// One chain's primary sample vector, stored lazily (pbrt-v4's `MLTSampler`, with numbers
/// from a counter-based hash instead of a sequential generator).
///
/// Iteration 0 is the start state: the fresh vector of `start_key`. Iteration i ≥ 1 is the
/// i-th proposal, large (every coordinate fresh from [`large_step_key`]) or small (every
/// coordinate moved by [`perturbation`] and wrapped), then accepted or rejected. A coordinate
/// is brought up to date only when [`get`](Self::get) reads it: fresh from the last accepted
/// large step, then each accepted small step since, in order, then this iteration's
/// proposal, the same operations in the same order as updating every coordinate every
/// iteration would apply.
#[derive(Clone, Debug)]
pub struct MltSampler {
    chain_key: u32,
    sigma: f32,
    large_step: f32,
    x: Vec<Coord>,
    iteration: u64,
    large: bool,
    /// The last accepted large step (0: the start state) and its fresh vector's key.
    last_large: u64,
    large_key: u32,
    /// The accepted small steps since `last_large`, ascending.
    small: Vec<u64>,
}

impl MltSampler {
    /// A chain with numbers keyed by `chain_key`, starting at the fresh vector `start_key`.
    pub fn new(chain_key: u32, start_key: u32, sigma: f32, large_step: f32) -> Self {
        Self {
            chain_key,
            sigma,
            large_step,
            x: Vec::new(),
            iteration: 0,
            large: false,
            last_large: 0,
            large_key: start_key,
            small: Vec::new(),
        }
    }

    /// Start the next proposal, large with probability `large_step`.
    pub fn start_iteration(&mut self) {
        let u = unit_from_bits1(hash_iteration(
            self.chain_key,
            self.iteration + 1,
            WORD_LARGE,
        ));
        self.start_iteration_with(u < self.large_step);
    }

    /// Start the next proposal, large or small as told.
    pub fn start_iteration_with(&mut self, large: bool) {
        self.iteration += 1;
        self.large = large;
    }

    /// The current iteration (0: the start state).
    pub fn iteration(&self) -> u64 {
        self.iteration
    }

    /// Whether the current proposal is a large step.
    pub fn is_large_step(&self) -> bool {
        self.large
    }

    /// The uniform number the current proposal's acceptance test compares with a.
    pub fn accept_uniform(&self) -> f32 {
        unit_from_bits1(hash_iteration(self.chain_key, self.iteration, WORD_ACCEPT))
    }

    /// The last accepted iteration.
    fn current(&self) -> u64 {
        self.small.last().copied().unwrap_or(self.last_large)
    }

    /// Coordinate `index` of the current proposal (of the start state at iteration 0).
    pub fn get(&mut self, index: u32) -> f32 {
        let i = index as usize;
        if self.x.len() <= i {
            self.x.resize(i + 1, UNREAD);
        }
        let g = self.iteration as i64;
        let cur = self.current() as i64;
        let c = &mut self.x[i];
        if c.modified == g {
            return c.value;
        }
        if c.modified < self.last_large as i64 {
            c.value = fresh_uniform(self.large_key, index);
            c.modified = self.last_large as i64;
        }
        let from = self.small.partition_point(|&s| s as i64 <= c.modified);
        for &s in &self.small[from..] {
            c.value = wrap(c.value, perturbation(self.chain_key, s, index, self.sigma));
        }
        c.modified = cur;
        if g == 0 {
            return c.value;
        }
        c.backup = c.value;
        c.backup_modified = cur;
        c.value = if self.large {
            fresh_uniform(large_step_key(self.chain_key, self.iteration), index)
        } else {
            wrap(
                c.value,
                perturbation(self.chain_key, self.iteration, index, self.sigma),
            )
        };
        c.modified = g;
        c.value
    }

    /// Coordinate `index` of the chain's state (the last accepted vector; not a proposal still
    /// undecided), without changing anything.
    pub fn state_value(&self, index: u32) -> f32 {
        let g = self.iteration as i64;
        let c = self.x.get(index as usize).copied().unwrap_or(UNREAD);
        let (mut v, mut m) = if c.modified == g && g > 0 && self.current() != self.iteration {
            (c.backup, c.backup_modified)
        } else {
            (c.value, c.modified)
        };
        if m < self.last_large as i64 {
            v = fresh_uniform(self.large_key, index);
            m = self.last_large as i64;
        }
        let from = self.small.partition_point(|&s| s as i64 <= m);
        for &s in &self.small[from..] {
            v = wrap(v, perturbation(self.chain_key, s, index, self.sigma));
        }
        v
    }

    /// Keep the current proposal as the chain's state.
    pub fn accept(&mut self) {
        if self.iteration == 0 {
            return;
        }
        if self.large {
            self.last_large = self.iteration;
            self.large_key = large_step_key(self.chain_key, self.iteration);
            self.small.clear();
        } else {
            self.small.push(self.iteration);
        }
    }

    /// Drop the current proposal: every coordinate it changed goes back to the state's value.
    pub fn reject(&mut self) {
        let g = self.iteration as i64;
        for c in &mut self.x {
            if c.modified == g && g > 0 {
                c.value = c.backup;
                c.modified = c.backup_modified;
            }
        }
    }
}

/// The chains of one group, read by BDPT through [`SampleStream`]: the lane key is the chain's
/// index in the group.
struct ChainStream<'a> {
    chains: Mutex<&'a mut [MltSampler]>,
    /// The image window's size (film x = u₀·W).
    w: f32,
    h: f32,
}

impl SampleStream for ChainStream<'_> {
    fn uniform(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> Vf {
        let mut chains = self.chains.lock().unwrap_or_else(|e| e.into_inner());
        let k = key.key.to_array();
        let v = vertex.to_array();
        let mut out = [0.5f32; LANES];
        for l in 0..LANES {
            let Some(ch) = chains.get_mut(k[l] as usize) else {
                continue;
            };
            out[l] = if subpath == SUB_CAMERA && v[l] == 0 && dim == DIM_FILM_X {
                frac(ch.get(IDX_FILM_X) * self.w)
            } else if subpath == SUB_CAMERA && v[l] == 0 && dim == DIM_FILM_Y {
                frac(ch.get(IDX_FILM_Y) * self.h)
            } else {
                match coordinate(subpath, v[l], dim) {
                    Some(i) => ch.get(i),
                    None => 0.5,
                }
            };
        }
        Vf::from(out)
    }
}

fn frac(x: f32) -> f32 {
    let f = x - x.floor();
    if f >= 1.0 {
        0.0
    } else {
        f
    }
}

/// The film pixel a coordinate places the sample in (0..n).
fn cell(u: f32, n: u32) -> u32 {
    ((u * n as f32) as u32).min(n.saturating_sub(1))
}

/// One evaluated state: its contributions (image pixel, value) and f.
#[derive(Clone, Debug, Default)]
struct State {
    contrib: Vec<(u32, [f32; 3])>,
    f: f64,
}

/// Run one BDPT sample per chain of `chains` (the lanes), leaving their states in `out`.
fn evaluate(
    ctx: &Ctx,
    worker: &mut Worker,
    chains: &mut [MltSampler],
    out: &mut [State],
    st: &mut StageStats,
) {
    let win = ctx.film.window;
    let n = chains.len();
    worker.keys.clear();
    worker.indices.clear();
    worker.px.clear();
    worker.py.clear();
    let mut own = Vec::with_capacity(n);
    for (k, c) in chains.iter_mut().enumerate() {
        let cx = cell(c.get(IDX_FILM_X), win.width);
        let cy = cell(c.get(IDX_FILM_Y), win.height);
        worker.keys.push(k as u32);
        worker.indices.push(0);
        worker.px.push((win.x + cx) as f32);
        worker.py.push((win.y + cy) as f32);
        own.push(cy * win.width + cx);
    }
    let stream = ChainStream {
        chains: Mutex::new(chains),
        w: win.width as f32,
        h: win.height as f32,
    };
    worker.run_lanes(ctx, &stream, st);
    for (k, s) in out.iter_mut().enumerate().take(n) {
        s.contrib.clear();
        s.contrib.push((own[k], worker.radiance[k]));
    }
    for &(k, px, c) in &worker.splats {
        out[k as usize].contrib.push((px, c));
    }
    for s in out.iter_mut().take(n) {
        let mut sum = [0.0f32; 3];
        for (_, c) in &s.contrib {
            for ch in 0..3 {
                sum[ch] += c[ch];
            }
        }
        let f = luminance(sum) as f64;
        if !(f > 0.0) || !f.is_finite() || !sum.iter().all(|x| x.is_finite()) {
            if !sum.iter().all(|x| x.is_finite()) {
                st.non_finite += 1;
            }
            s.contrib.clear();
            s.f = 0.0;
        } else {
            s.f = f;
        }
    }
}

/// What an MLT render reports beside its image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MltReport {
    pub chains: u32,
    pub bootstrap: u32,
    pub large_step: f32,
    pub sigma: f32,
    /// Mutations in all (spp × pixels).
    pub mutations: u64,
    /// The bootstrap estimate of b = E\[f\] and its relative standard error σ_f/(b·√bootstrap):
    /// the image's overall scale is off by about this fraction (start-up error).
    pub b: f64,
    pub b_rel_error: f64,
    /// Accepted proposals / proposals.
    pub acceptance: f64,
}

/// A group's fixed-point image (image pixel → Σ per channel).
type Sums = Vec<[i128; 3]>;

fn splat(img: &mut Sums, s: &State, scale: f64) {
    if !(scale > 0.0) || !(s.f > 0.0) {
        return;
    }
    let k = scale / s.f;
    for &(px, c) in &s.contrib {
        let p = &mut img[px as usize];
        for ch in 0..3 {
            p[ch] = p[ch].saturating_add(to_fixed_fast(c[ch] as f64 * k));
        }
    }
}

/// Check the MLT options, naming the source.
fn check_options(src: &str, s: &RenderSettings) -> Result<()> {
    let m = &s.mlt;
    if m.chains == 0 || m.chains > MAX_CHAINS {
        return Err(Error::new(format!(
            "{src}: mlt chains {} must be in 1..={MAX_CHAINS}",
            m.chains
        )));
    }
    if m.bootstrap == 0 || m.bootstrap > MAX_BOOTSTRAP {
        return Err(Error::new(format!(
            "{src}: mlt bootstrap {} must be in 1..={MAX_BOOTSTRAP}",
            m.bootstrap
        )));
    }
    if !(m.large_step >= 0.0 && m.large_step <= 1.0) {
        return Err(Error::new(format!(
            "{src}: mlt large_step {} must be in [0, 1]",
            m.large_step
        )));
    }
    if !(m.sigma > 0.0) || !m.sigma.is_finite() {
        return Err(Error::new(format!(
            "{src}: mlt sigma {} must be a positive number",
            m.sigma
        )));
    }
    if s.first_sample != 0 {
        return Err(Error::new(format!(
            "{src}: mlt renders the whole image's chains at once; a sample range (--samples) \
             is not supported"
        )));
    }
    Ok(())
}

/// Render `world` by MLT with `tracer` answering ray queries.
pub fn render(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<Rendered> {
    Ok(render_report(world, tracer, s, observer)?.0)
}

/// [`render`], with the chains' report.
pub fn render_report(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<(Rendered, MltReport)> {
    s.validate(&world.source)?;
    check_options(&world.source, s)?;
    let tables = ShadeTables::new(world);
    check_scene(world, &tables, s, "mlt")?;
    let ctx = Ctx::new(world, tracer, &tables, s, &BdptOptions::default());
    let pool = worker_pool(s.threads)?;
    let threads = pool.current_num_threads();
    let start = Instant::now();
    let m = s.mlt;
    let (w, h) = s.image_size();
    let npix = w as usize * h as usize;
    let seed = ctx.seed;
    let lanes = s.wave_paths.clamp(1, 4096);
    let mut stats = StageStats::default();
    let mut observer = observer;
    let cancelled = observer
        .as_ref()
        .and_then(|o| o.cancel)
        .is_some_and(|c| c.load(Ordering::Relaxed));

    // Bootstrap: f of `bootstrap` independent samples, in index order.
    let boot_key = |b: u32| hash_prefix(seed ^ WORD_BOOT, b, m.bootstrap);
    let nb = m.bootstrap as usize;
    let batches: Vec<(usize, usize)> = (0..nb)
        .step_by(lanes)
        .map(|a| (a, (a + lanes).min(nb)))
        .collect();
    let boot: Vec<(Vec<f64>, StageStats)> = pool.install(|| {
        batches
            .par_iter()
            .map_init(Worker::default, |worker, &(a, e)| {
                let mut st = StageStats::default();
                let mut chains: Vec<MltSampler> = (a..e)
                    .map(|b| MltSampler::new(0, boot_key(b as u32), m.sigma, m.large_step))
                    .collect();
                let mut states = vec![State::default(); e - a];
                evaluate(&ctx, worker, &mut chains, &mut states, &mut st);
                (states.iter().map(|s| s.f).collect(), st)
            })
            .collect()
    });
    let mut f_boot = Vec::with_capacity(nb);
    for (f, st) in boot {
        f_boot.extend(f);
        stats.merge(&st);
    }
    let (mut sum, mut sum2) = (0.0f64, 0.0f64);
    let mut cdf = Vec::with_capacity(nb);
    for &f in &f_boot {
        sum += f;
        sum2 += f * f;
        cdf.push(sum);
    }
    let b = sum / nb as f64;
    let var = (sum2 / nb as f64 - b * b).max(0.0);
    let b_rel_error = if b > 0.0 {
        (var / nb as f64).sqrt() / b
    } else {
        0.0
    };

    // The chains: start states ∝ f, mutations shared out.
    let nc = m.chains as usize;
    let total = s.spp as u64 * npix as u64;
    let mut img: Sums = vec![[0; 3]; npix];
    let mut accepted = 0u64;
    if b > 0.0 && !cancelled {
        let starts: Vec<u32> = (0..nc as u32)
            .map(|c| {
                let u = unit_from_bits1(hash_prefix(seed ^ WORD_PICK, c, m.chains)) as f64 * sum;
                cdf.partition_point(|&x| x <= u).min(nb - 1) as u32
            })
            .collect();
        let per = |c: usize| total / nc as u64 + u64::from((c as u64) < total % nc as u64);
        let group = nc.div_ceil(threads.max(1)).clamp(1, lanes);
        let groups: Vec<(usize, usize)> = (0..nc)
            .step_by(group)
            .map(|a| (a, (a + group).min(nc)))
            .collect();
        let done = AtomicUsize::new(0);
        let ng = groups.len();
        let tile_done = observer.as_ref().map(|o| o.tile_done);
        let outs: Vec<(Sums, u64, StageStats)> = pool.install(|| {
            groups
                .par_iter()
                .map(|&(a, e)| {
                    let mut st = StageStats::default();
                    let mut worker = Worker::default();
                    let mut img: Sums = vec![[0; 3]; npix];
                    let mut chains: Vec<MltSampler> = (a..e)
                        .map(|c| {
                            MltSampler::new(
                                hash_prefix(seed ^ WORD_CHAIN, c as u32, m.chains),
                                boot_key(starts[c]),
                                m.sigma,
                                m.large_step,
                            )
                        })
                        .collect();
                    let n = e - a;
                    let mut cur = vec![State::default(); n];
                    evaluate(&ctx, &mut worker, &mut chains, &mut cur, &mut st);
                    let mut held = vec![0.0f64; n];
                    let left: Vec<u64> = (a..e).map(per).collect();
                    let mut prop = vec![State::default(); n];
                    let mut acc = 0u64;
                    let most = left.iter().copied().max().unwrap_or(0);
                    // Chains with fewer mutations (the remainder) stop one iteration early:
                    // they are the last ones of the group, so the active lanes are a prefix.
                    for it in 0..most {
                        let active = left.iter().take_while(|&&l| l > it).count();
                        for c in &mut chains[..active] {
                            c.start_iteration();
                        }
                        evaluate(
                            &ctx,
                            &mut worker,
                            &mut chains[..active],
                            &mut prop[..active],
                            &mut st,
                        );
                        for k in 0..active {
                            let a_ = if cur[k].f > 0.0 {
                                (prop[k].f / cur[k].f).min(1.0)
                            } else {
                                1.0
                            };
                            held[k] += 1.0 - a_;
                            splat(&mut img, &prop[k], b * a_);
                            if (chains[k].accept_uniform() as f64) < a_ {
                                splat(&mut img, &cur[k], b * held[k]);
                                held[k] = 0.0;
                                std::mem::swap(&mut cur[k], &mut prop[k]);
                                chains[k].accept();
                                acc += 1;
                            } else {
                                chains[k].reject();
                            }
                        }
                    }
                    for k in 0..n {
                        splat(&mut img, &cur[k], b * held[k]);
                    }
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(f) = tile_done {
                        f(d, ng);
                    }
                    (img, acc, st)
                })
                .collect()
        });
        for (g, acc, st) in outs {
            accepted += acc;
            stats.merge(&st);
            for (p, q) in img.iter_mut().zip(&g) {
                for ch in 0..3 {
                    p[ch] = p[ch].saturating_add(q[ch]);
                }
            }
        }
    }
    let mut film = Film::new(w, h, s.tile);
    for t in &mut film.tiles {
        for (k, &px) in t.pixels.iter().enumerate() {
            t.sums[k].sum = img[px as usize];
        }
    }
    film.spp = s.spp;
    // The image is splats only.
    film.per_sample_sums = false;
    if let Some(o) = observer.as_mut() {
        (o.pass_done)(&film, &stats);
    }
    let report = MltReport {
        chains: m.chains,
        bootstrap: m.bootstrap,
        large_step: m.large_step,
        sigma: m.sigma,
        mutations: total,
        b,
        b_rel_error,
        acceptance: if total > 0 {
            accepted as f64 / total as f64
        } else {
            0.0
        },
    };
    Ok((
        Rendered {
            film,
            stats,
            wall_seconds: start.elapsed().as_secs_f64(),
            threads,
            cancelled,
        },
        report,
    ))
}
