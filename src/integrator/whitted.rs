//! The seed's backward ray tracer (Whitted 1980, "An Improved Illumination Model for Shaded
//! Display"), in wavefront form: no recursion. Per depth, every queue of rays is intersected
//! as a whole; each hit adds its emission and, for every light, a shadow-ray candidate carrying
//! its unoccluded local (Phong) contribution; its reflected and refracted rays go into two
//! SEPARATE dense queues carrying their RGB weight. The shadow rays of the depth are one
//! compacted batch (any-hit). A chain stops at `max_depth` surface hits (Heckbert's `level`:
//! rays that would leave the last hit are not traced and count as black), below `min_weight`,
//! or on a miss (background, or the sky).
//!
//! Local model (`desc::WhittedMaterial`): the seed's Phong I = m_a L_a + m_d k_d L_d + m_s k_s
//! L_s with the corrected specular max(0, r·l)^b (NOTES.md: not max(0, (r·l)^b)), and the
//! diffuse and specular terms gated by the shadow ray and by n·l > 0.
//!
//! Lights: point lights (I·cos/d²), emitting spheres aimed at their centre (irradiance of a
//! uniform sphere above the horizon, π·L_e·(r/d)²·cos θ, exact; with `compat = "heckbert"`
//! L_e·cos θ, no falloff, as minray), and square lights (a random point per shading point).
//! Emissive triangles and disks are not Whitted lights (they still emit when seen).
//!
//! Determinism: a wave's slots enumerate (sample, pixel) sample-major as in the path tracer;
//! every addition into a slot's radiance happens in an order fixed by that slot's own ray tree
//! (depth, then primary/reflected/refracted queue, then row order, which is slot order), and
//! the film adds the slots in sample order; random numbers are keyed by (seed, pixel, sample,
//! ray-tree node). Images are bit-identical across thread counts, tile and wave sizes.
//!
//! Shading is a scalar loop over the rows of a queue (the intersect and occlude stages are the
//! SIMD tracer's). Measured on the Kensler card it is a small share of the time next to
//! traversal (see the stats line `shade`); a lane version is future work.

use super::path::{Observer, Rendered};
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::Film;
use crate::film::PixelSums;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::desc::{Background, Compat, WhittedMaterial};
use crate::scene::world::{LightKind, World};
use crate::wavefront::generate::{generate_camera_rays, seed_word, FilmSampling};
use crate::wavefront::paths::{PathRows, PathState};
use crate::wavefront::shade::tables::{ShadeTables, PRIM_ANALYTIC};
use crate::wavefront::wave::StageStats;
use crate::Result;
use luch_kernels::lanes::V3;
use luch_kernels::offset::offset_ray_origin;
use luch_kernels::rng::{hash_step, unit_from_bits1};
use luch_kernels::simd::lane;
use rayon::prelude::*;
use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// Ray kinds, in the order of the per-depth statistics.
pub const KIND_PRIMARY: usize = 0;
pub const KIND_SHADOW: usize = 1;
pub const KIND_REFLECTED: usize = 2;
pub const KIND_REFRACTED: usize = 3;
pub const KIND_NAMES: [&str; 4] = ["primary", "shadow", "reflected", "refracted"];

/// Random dimensions of a shading point (keyed by its ray-tree node).
const DIM_SQUARE_U: u32 = 0;
const DIM_SQUARE_V: u32 = 1;
/// Lens dimensions of the square aperture (camera key, as the thin lens's).
const DIM_LENS_U: u32 = crate::wavefront::generate::DIM_LENS_U;
const DIM_LENS_V: u32 = crate::wavefront::generate::DIM_LENS_V;

/// Rays traced per kind (`KIND_*`) per depth (0 = camera rays and the shadow rays of their
/// hits).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RayCounts {
    pub per_depth: Vec<[u64; 4]>,
}

impl RayCounts {
    fn add(&mut self, depth: usize, kind: usize, n: u64) {
        if self.per_depth.len() <= depth {
            self.per_depth.resize(depth + 1, [0; 4]);
        }
        self.per_depth[depth][kind] += n;
    }

    pub fn merge(&mut self, o: &RayCounts) {
        for (d, k) in o.per_depth.iter().enumerate() {
            for (kind, &n) in k.iter().enumerate() {
                self.add(d, kind, n);
            }
        }
    }

    pub fn total(&self, kind: usize) -> u64 {
        self.per_depth.iter().map(|k| k[kind]).sum()
    }

    /// One line per depth: `depth d: primary …, shadow …, reflected …, refracted …`.
    pub fn table(&self) -> String {
        let mut o = String::from("rays per depth:\n");
        for (d, k) in self.per_depth.iter().enumerate() {
            o += &format!("  depth {d}:");
            for (name, n) in KIND_NAMES.iter().zip(k) {
                o += &format!(" {name} {n}");
            }
            o += "\n";
        }
        o
    }
}

/// A Whitted render: the film and stage statistics (as the path tracer's: secondary =
/// reflected + refracted) and the per-kind, per-depth ray counts.
pub struct WhittedRendered {
    pub rendered: Rendered,
    pub rays: RayCounts,
}

/// Everything a wave reads.
struct Ctx<'a> {
    world: &'a World,
    tracer: &'a dyn Tracer,
    tables: ShadeTables,
    film: FilmSampling,
    mats: Vec<WhittedMaterial>,
    seed: u32,
    max_depth: u32,
    min_weight: f32,
    ambient: [f32; 3],
    wave_paths: usize,
}

/// Rays of one queue with their weights and ray-tree RNG node.
#[derive(Default)]
struct Queue {
    rays: RayQueue,
    w: Vec<[f32; 3]>,
    node: Vec<u32>,
}

impl Queue {
    fn clear(&mut self) {
        self.rays.clear();
        self.w.clear();
        self.node.clear();
    }
    fn push(&mut self, o: [f32; 3], d: [f32; 3], tmin: f32, slot: u32, w: [f32; 3], node: u32) {
        self.rays.push(o, d, tmin, f32::INFINITY, slot);
        self.w.push(w);
        self.node.push(node);
    }
}

/// One worker's queues, reused wave after wave.
#[derive(Default)]
struct Wave {
    paths: PathState,
    cam_rows: PathRows,
    queues: [Queue; 3],
    next: [Queue; 2],
    hits: HitQueue,
    shadow: RayQueue,
    shadow_c: Vec<[f32; 3]>,
    occluded: Vec<u8>,
    tile_x: Vec<f32>,
    tile_y: Vec<f32>,
}

/// Render `world` in Whitted mode with `tracer` answering ray queries.
pub fn render(
    world: &World,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<WhittedRendered> {
    s.validate(&world.source)?;
    let pool = super::worker_pool(s.threads)?;
    let mats = world
        .materials
        .iter()
        .enumerate()
        .map(|(k, m)| {
            world
                .whitted
                .materials
                .get(k)
                .copied()
                .flatten()
                .unwrap_or_else(|| WhittedMaterial::of_kind(&m.kind))
        })
        .collect();
    let mut film = s.film_sampling(world);
    if world.whitted.compat == Compat::Heckbert {
        // Samples at integer offsets: the film maps offset 0.5 (the grid's centre) to where
        // offset 0 would be by moving the image plane half a pixel (forward need not be unit).
        let c = &mut film.camera;
        let t = c.tan_half_fov;
        let sx = 2.0 * (s.width as f32 / s.height as f32) * t / s.width as f32;
        let sy = 2.0 * t / s.height as f32;
        for i in 0..3 {
            c.forward[i] += -0.5 * sx * c.right[i] + 0.5 * sy * c.up[i];
        }
    }
    if world.whitted.square_aperture {
        // Pinhole rays from the generator; the square lens is applied afterwards.
        film.camera.lens_radius = 0.0;
    }
    let ctx = Ctx {
        world,
        tracer,
        tables: ShadeTables::new(world),
        film,
        mats,
        seed: seed_word(s.seed),
        max_depth: s.max_depth.unwrap_or(8).max(1),
        min_weight: s.min_weight,
        ambient: s.ambient,
        wave_paths: s.wave_paths.max(1),
    };
    let mut film = Film::new(s.width, s.height, s.tile);
    let mut stats = StageStats::default();
    let mut rays = RayCounts::default();
    let start = Instant::now();
    let pass = s.pass();
    let passes = s.spp.div_ceil(pass) as usize;
    let total_tiles = film.tiles.len() * passes;
    let done = AtomicUsize::new(0);
    let mut observer = observer;
    let tile_done = observer.as_ref().map(|o| o.tile_done);
    let mut s0 = 0u32;
    while s0 < s.spp {
        let s1 = (s0 + pass).min(s.spp);
        let per_tile: Vec<(StageStats, RayCounts)> = pool.install(|| {
            film.tiles
                .par_iter_mut()
                .map_init(Wave::default, |wave, tile| {
                    let mut st = StageStats::default();
                    let mut rc = RayCounts::default();
                    wave.render_tile(&ctx, &tile.pixels, s0..s1, &mut tile.sums, &mut st, &mut rc);
                    let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                    if let Some(f) = tile_done {
                        f(d, total_tiles);
                    }
                    (st, rc)
                })
                .collect()
        });
        for (st, rc) in &per_tile {
            stats.merge(st);
            rays.merge(rc);
        }
        film.spp = s1;
        if let Some(o) = observer.as_mut() {
            (o.pass_done)(&film, &stats);
        }
        s0 = s1;
    }
    Ok(WhittedRendered {
        rendered: Rendered {
            film,
            stats,
            wall_seconds: start.elapsed().as_secs_f64(),
            threads: pool.current_num_threads(),
        },
        rays,
    })
}

impl Wave {
    fn render_tile(
        &mut self,
        ctx: &Ctx,
        pixels: &[u32],
        samples: Range<u32>,
        acc: &mut [PixelSums],
        stats: &mut StageStats,
        rc: &mut RayCounts,
    ) {
        let w = ctx.film.width.max(1);
        self.tile_x.clear();
        self.tile_y.clear();
        self.tile_x.extend(pixels.iter().map(|&p| (p % w) as f32));
        self.tile_y.extend(pixels.iter().map(|&p| (p / w) as f32));
        let total = pixels.len() * samples.len();
        let mut first = 0;
        while first < total {
            let n = ctx.wave_paths.min(total - first);
            self.run_wave(ctx, pixels, samples.start, first, n, acc, stats, rc);
            first += n;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run_wave(
        &mut self,
        ctx: &Ctx,
        pixels: &[u32],
        sample0: u32,
        first: usize,
        n: usize,
        acc: &mut [PixelSums],
        stats: &mut StageStats,
        rc: &mut RayCounts,
    ) {
        let t0 = Instant::now();
        self.paths
            .start_samples(pixels, &self.tile_x, &self.tile_y, sample0, first, n);
        // Stage generate: camera rays (into queue 0), then the square lens if asked.
        let primary = &mut self.queues[0];
        primary.clear();
        generate_camera_rays(
            &ctx.film,
            ctx.seed,
            &self.paths,
            n,
            &mut primary.rays,
            &mut self.cam_rows,
        );
        primary.w.resize(n, [1.0; 3]);
        primary.node.resize(n, 0);
        for k in 0..n {
            // Ray-tree node of the primary hit (the camera used bounce word 0).
            primary.node[k] = hash_step(self.cam_rows.rng[k], 1);
        }
        if ctx.world.whitted.square_aperture && ctx.world.camera.lens_radius > 0.0 {
            square_lens(ctx, &mut primary.rays, &self.cam_rows, n);
        }
        self.queues[1].clear();
        self.queues[2].clear();
        stats.rays_primary += n as u64;
        stats.samples += n as u64;
        stats.t_generate += t0.elapsed().as_secs_f64();

        let mut depth = 0u32;
        loop {
            let live: usize = self.queues.iter().map(|q| q.rays.len()).sum();
            if live == 0 {
                break;
            }
            if (depth as usize) < 64 {
                if stats.alive_per_bounce.len() <= depth as usize {
                    stats.alive_per_bounce.resize(depth as usize + 1, 0);
                }
                stats.alive_per_bounce[depth as usize] += live as u64;
            }
            self.next[0].clear();
            self.next[1].clear();
            self.shadow.clear();
            self.shadow_c.clear();
            let spawn = depth + 1 < ctx.max_depth;
            for kind in 0..3 {
                let q = &self.queues[kind];
                let nq = q.rays.len();
                if nq == 0 {
                    continue;
                }
                rc.add(
                    depth as usize,
                    [KIND_PRIMARY, KIND_REFLECTED, KIND_REFRACTED][kind],
                    nq as u64,
                );
                if kind > 0 {
                    stats.rays_secondary += nq as u64;
                }
                let ta = Instant::now();
                ctx.tracer.intersect_closest(&q.rays, &mut self.hits);
                let tb = Instant::now();
                shade_queue(
                    ctx,
                    q,
                    &self.hits,
                    spawn,
                    &mut self.paths,
                    &mut self.next,
                    &mut self.shadow,
                    &mut self.shadow_c,
                );
                stats.t_intersect += (tb - ta).as_secs_f64();
                stats.t_shade += tb.elapsed().as_secs_f64();
            }
            // Stage occlude: the depth's shadow rays as one dense batch.
            let ns = self.shadow.len();
            if ns > 0 {
                let tc = Instant::now();
                self.occluded.clear();
                self.occluded.resize(self.shadow.ox.len().max(ns), 0);
                ctx.tracer.occluded(&self.shadow, &mut self.occluded);
                for i in 0..ns {
                    if self.occluded[i] == 0 {
                        let k = self.shadow.path[i] as usize;
                        let c = self.shadow_c[i];
                        self.paths.lr[k] += c[0];
                        self.paths.lg[k] += c[1];
                        self.paths.lb[k] += c[2];
                    }
                }
                stats.rays_shadow += ns as u64;
                rc.add(depth as usize, KIND_SHADOW, ns as u64);
                stats.t_occlude += tc.elapsed().as_secs_f64();
            }
            // The next depth's queues: reflected, refracted (already dense: rows were pushed).
            let (a, b) = self.queues.split_at_mut(1);
            a[0].clear();
            std::mem::swap(&mut b[0], &mut self.next[0]);
            std::mem::swap(&mut b[1], &mut self.next[1]);
            depth += 1;
        }

        let tg = Instant::now();
        stats.non_finite += self.paths.accumulate(first, n, acc);
        stats.t_accumulate += tg.elapsed().as_secs_f64();
    }
}

/// A square aperture of half side `lens_radius` in the camera's right/up plane (Kensler's card:
/// side 0.198): each pinhole ray keeps its point on the plane of focus and starts from a
/// uniform point of the square instead of the eye.
fn square_lens(ctx: &Ctx, rays: &mut RayQueue, rows: &PathRows, n: usize) {
    let c = &ctx.world.camera;
    let h = c.lens_radius;
    for i in 0..n {
        let h0 = hash_step(rows.rng[i], 0);
        let lx = (2.0 * unit_from_bits1(hash_step(h0, DIM_LENS_U)) - 1.0) * h;
        let ly = (2.0 * unit_from_bits1(hash_step(h0, DIM_LENS_V)) - 1.0) * h;
        let d = [rays.dx[i], rays.dy[i], rays.dz[i]];
        let o = [rays.ox[i], rays.oy[i], rays.oz[i]];
        let along = dot(d, c.forward);
        let s = c.focus_distance / along;
        let target = [0, 1, 2].map(|k| o[k] + s * d[k]);
        let lo = [0, 1, 2].map(|k| o[k] + lx * c.right[k] + ly * c.up[k]);
        let nd = normalize(sub(target, lo));
        rays.ox[i] = lo[0];
        rays.oy[i] = lo[1];
        rays.oz[i] = lo[2];
        rays.dx[i] = nd[0];
        rays.dy[i] = nd[1];
        rays.dz[i] = nd[2];
    }
}

fn background(ctx: &Ctx, d: [f32; 3]) -> [f32; 3] {
    if let Some(s) = &ctx.world.whitted.sky {
        let base = (1.0 - dot(d, s.up)).max(0.0);
        let f = base.powf(s.exponent);
        return s.color.map(|c| c * f);
    }
    match ctx.world.background {
        Background::Constant(c) => c,
        Background::Gradient { top, bottom } => {
            let s = (d[1] + 1.0) * 0.5;
            [0, 1, 2].map(|k| bottom[k] + (top[k] - bottom[k]) * s)
        }
    }
}

/// Stage shade for one queue: misses add the background; hits add emission and ambient,
/// push one shadow-ray candidate per light with a non-zero contribution, and (if `spawn`) the
/// reflected and refracted rays into `next[0]`, `next[1]`.
#[allow(clippy::too_many_arguments)]
fn shade_queue(
    ctx: &Ctx,
    q: &Queue,
    hits: &HitQueue,
    spawn: bool,
    paths: &mut PathState,
    next: &mut [Queue; 2],
    shadow: &mut RayQueue,
    shadow_c: &mut Vec<[f32; 3]>,
) {
    let world = ctx.world;
    let wd = &world.whitted;
    let heckbert = wd.compat == Compat::Heckbert;
    let la = ctx.ambient;
    for i in 0..q.rays.len() {
        let slot = q.rays.path[i] as usize;
        let w = q.w[i];
        let o = [q.rays.ox[i], q.rays.oy[i], q.rays.oz[i]];
        let d = [q.rays.dx[i], q.rays.dy[i], q.rays.dz[i]];
        let add = |c: [f32; 3], paths: &mut PathState| {
            paths.lr[slot] += c[0];
            paths.lg[slot] += c[1];
            paths.lb[slot] += c[2];
        };
        let prim = hits.prim[i];
        if prim == NO_HIT {
            let b = background(ctx, d);
            add(mul(w, b), paths);
            continue;
        }
        let t = hits.t[i];
        let row = ctx.tables.prim(prim);
        let (mut n, p) = if row.flags & PRIM_ANALYTIC != 0 {
            let set = ctx
                .tables
                .analytic
                .as_ref()
                .expect("analytic prims imply a set");
            let k = prim - ctx.tables.analytic_base;
            set.surface1(k, o, d, t, hits.u[i] as u32)
        } else {
            (row.normal, [0, 1, 2].map(|c| o[c] + t * d[c]))
        };
        if !n.iter().all(|x| x.is_finite()) {
            continue;
        }
        let m = &ctx.mats[row.material as usize];
        let emission = world.materials[row.material as usize].emission;
        // Face the normal toward the incoming ray; `entering` = the ray came from outside.
        let mut cos_i = -dot(d, n);
        let entering = cos_i >= 0.0;
        if !entering {
            n = n.map(|x| -x);
            cos_i = -cos_i;
        }
        let color = match &m.checker {
            Some(ch) => {
                let s = (p[0] / ch.size).ceil() + (p[1] / ch.size).ceil();
                if (s as i32) & 1 != 0 {
                    ch.odd
                } else {
                    ch.even
                }
            }
            None => m.color,
        };
        // Emission and ambient.
        let local = [0, 1, 2].map(|c| emission[c] + color[c] * m.ka[c] * la[c]);
        add(mul(w, local), paths);
        // Secondary origin: the hit point with a fixed tmin, or offset off the surface.
        let origin = |side: [f32; 3]| -> ([f32; 3], f32) {
            match wd.ray_epsilon {
                Some(eps) => (p, eps),
                None => {
                    let pv = offset_ray_origin(V3::splat(p), V3::splat(side));
                    ([lane(pv.x, 0), lane(pv.y, 0), lane(pv.z, 0)], 0.0)
                }
            }
        };
        let refl = normalize([0, 1, 2].map(|c| d[c] + 2.0 * cos_i * n[c]));
        let diffuse = [0, 1, 2].map(|c| color[c] * m.kd[c]);
        let lit = diffuse.iter().chain(&m.specular).any(|&x| x > 0.0);
        if lit {
            let (so, stmin) = origin(n);
            let mut light = |l: [f32; 3], dist: f32, e: [f32; 3]| {
                let cos_l = dot(n, l);
                if cos_l <= 0.0 {
                    return;
                }
                let spec = dot(refl, l).max(0.0).powf(m.exponent);
                let c =
                    [0, 1, 2].map(|k| w[k] * e[k] * (diffuse[k] * cos_l + m.specular[k] * spec));
                if c.iter().all(|&x| x <= 0.0) {
                    return;
                }
                shadow.push(so, l, stmin, dist, slot as u32);
                shadow_c.push(c);
            };
            for lt in &world.lights {
                match lt.kind {
                    LightKind::Point { position } => {
                        let v = sub(position, p);
                        let d2 = dot(v, v);
                        let dist = d2.sqrt();
                        let e = lt.radiance.map(|x| x / d2);
                        light(v.map(|x| x / dist), dist * (1.0 - 1e-4), e);
                    }
                    LightKind::Sphere { center, radius, .. } => {
                        let v = sub(center, p);
                        let d2 = dot(v, v);
                        let dist = d2.sqrt();
                        if dist <= radius {
                            continue;
                        }
                        let f = if heckbert {
                            1.0
                        } else {
                            std::f32::consts::PI * radius * radius / d2
                        };
                        let e = lt.radiance.map(|x| x * f);
                        // Occluders strictly before the light's near surface.
                        light(v.map(|x| x / dist), (dist - radius) * (1.0 - 1e-4), e);
                    }
                    _ => {}
                }
            }
            for (li, sq) in wd.square_lights.iter().enumerate() {
                let key = hash_step(q.node[i], 16 + li as u32);
                let u = unit_from_bits1(hash_step(key, DIM_SQUARE_U));
                let v = unit_from_bits1(hash_step(key, DIM_SQUARE_V));
                let pos = [0, 1, 2].map(|k| {
                    (sq.corner[k] + u as f64 * sq.edge1[k] + v as f64 * sq.edge2[k]) as f32
                });
                let dv = sub(pos, p);
                let d2 = dot(dv, dv);
                let dist = d2.sqrt();
                let e = if sq.falloff {
                    sq.intensity.map(|x| x / d2)
                } else {
                    sq.intensity
                };
                light(dv.map(|x| x / dist), dist * (1.0 - 1e-4), e);
            }
        }
        if !spawn {
            continue;
        }
        // Reflection and refraction weights.
        // η = n_incident/n_transmitted. (minray agrees: its N = normalize(C − P) points
        // inward, so its "d < 0" branch, which sets η = 1/ir, is the entering ray.)
        let eta = if entering { 1.0 / m.ior } else { m.ior };
        let k = 1.0 - eta * eta * (1.0 - cos_i * cos_i);
        let has_t = m.kt.iter().any(|&x| x > 0.0);
        let (mut wr, mut wt) = (m.ks, [0.0f32; 3]);
        let mut tdir = [0.0f32; 3];
        if has_t {
            if k > 0.0 {
                let cos_t = k.sqrt();
                tdir = normalize([0, 1, 2].map(|c| eta * d[c] + (eta * cos_i - cos_t) * n[c]));
                if m.fresnel {
                    let f = fresnel(cos_i, cos_t, eta);
                    wr = [0, 1, 2].map(|c| wr[c] + f * m.kt[c]);
                    wt = m.kt.map(|x| (1.0 - f) * x);
                } else {
                    wt = m.kt;
                }
            } else if m.fresnel {
                // Total internal reflection: all of k_t is reflected.
                wr = [0, 1, 2].map(|c| wr[c] + m.kt[c]);
            }
        }
        let node = q.node[i];
        let wr = mul(w, wr);
        let mx = wr[0].max(wr[1]).max(wr[2]);
        if mx > 0.0 && mx >= ctx.min_weight {
            let (ro, tmin) = origin(n);
            next[0].push(ro, refl, tmin, slot as u32, wr, hash_step(node, 2));
        }
        let wt = mul(w, wt);
        let mx = wt[0].max(wt[1]).max(wt[2]);
        if mx > 0.0 && mx >= ctx.min_weight {
            let (to, tmin) = origin(n.map(|x| -x));
            next[1].push(to, tdir, tmin, slot as u32, wt, hash_step(node, 3));
        }
    }
}

/// Unpolarised Fresnel reflectance of a smooth dielectric (Born & Wolf; as pbrt's
/// FrDielectric) from cos θ_i, cos θ_t and η = n_i/n_t: the mean of
/// r_s = (η cos_i − cos_t)/(η cos_i + cos_t) squared and r_p = (cos_i − η cos_t)/(cos_i + η cos_t)
/// squared.
fn fresnel(cos_i: f32, cos_t: f32, eta: f32) -> f32 {
    let rs = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let rp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (rs * rs + rp * rp)
}

/// How many of the world's lights Whitted mode does not use (emissive triangles and disks:
/// they still emit when seen).
pub fn unsupported_lights(world: &World) -> usize {
    world
        .lights
        .iter()
        .filter(|l| matches!(l.kind, LightKind::Triangle { .. } | LightKind::Disk { .. }))
        .count()
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] * b[0], a[1] * b[1], a[2] * b[2]]
}
fn normalize(a: [f32; 3]) -> [f32; 3] {
    let l = dot(a, a).sqrt();
    a.map(|x| x / l)
}
