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

use super::driver::{drive, Integrator, Observer, Pass};
use super::path::Rendered;
use super::settings::RenderSettings;
use crate::accel::tracer::Tracer;
use crate::film::{Film, PixelSums, Tile};
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::compiled::{CompiledScene, LightKind};
use crate::scene::desc::{Background, Compat, Sky, SquareLight, WhittedMaterial};
use crate::soa;
use crate::wavefront::generate::{generate_camera_rays, seed_word, FilmSampling};
use crate::wavefront::intersect::intersect_closest;
use crate::wavefront::occlude::trace_shadow_rays;
use crate::wavefront::paths::{PathRows, PathState, ShadowQueue};
use crate::wavefront::shade::tables::ShadeTables;
use crate::wavefront::wave::StageStats;
use crate::Result;
use luch_kernels::bsdf::fresnel_dielectric;
use luch_kernels::lanes::V3;
use luch_kernels::offset::offset_ray_origin;
use luch_kernels::rng::{hash_step, unit_from_bits1};
use luch_kernels::simd::{lane, Vf};
use std::ops::Range;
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

/// Surface hits per chain when the scene names no max depth (Heckbert's level).
pub const DEFAULT_MAX_DEPTH: u32 = 8;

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
    /// The scene: lights, background, materials' emission, the camera (square lens).
    world: &'a CompiledScene,
    tracer: &'a dyn Tracer,
    tables: ShadeTables,
    film: FilmSampling,
    mats: Vec<WhittedMaterial>,
    /// Whitted's options (from the scene's `whitted` side channel and `integrator` table).
    ambient: [f32; 3],
    heckbert: bool,
    square_aperture: bool,
    ray_epsilon: Option<f32>,
    sky: Option<Sky>,
    square_lights: Vec<SquareLight>,
    seed: u32,
    max_depth: u32,
    min_weight: f32,
    wave_paths: usize,
}

impl<'a> Ctx<'a> {
    fn new(world: &'a CompiledScene, tracer: &'a dyn Tracer, s: &RenderSettings) -> Self {
        let wd = &world.whitted;
        let mats = world
            .materials
            .iter()
            .enumerate()
            .map(|(k, m)| {
                wd.materials
                    .get(k)
                    .copied()
                    .flatten()
                    .unwrap_or_else(|| WhittedMaterial::of_kind(&m.kind))
            })
            .collect();
        let mut film = s.film_sampling(world);
        // Whitted's rays hash their own key tree from the (seed, pixel, sample) prefix: it
        // draws independent numbers whatever the path tracer's sequence.
        film.sequence = crate::scene::desc::SampleSequence::Independent;
        let heckbert = wd.compat == Compat::Heckbert;
        if heckbert {
            // Samples at integer offsets: the film maps offset 0.5 (the grid's centre) to
            // where offset 0 would be by moving the image plane half a pixel (forward need
            // not be unit).
            let (w, h) = (film.width, film.height);
            let c = &mut film.camera;
            let t = c.tan_half_fov;
            let sx = 2.0 * (w as f32 / h as f32) * t / w as f32;
            let sy = 2.0 * t / h as f32;
            for i in 0..3 {
                c.forward[i] += -0.5 * sx * c.right[i] + 0.5 * sy * c.up[i];
            }
        }
        if wd.square_aperture {
            // Pinhole rays from the generator; the square lens is applied afterwards.
            film.camera.lens_radius = 0.0;
        }
        Ctx {
            world,
            tracer,
            tables: ShadeTables::new(world),
            film,
            mats,
            ambient: s.ambient,
            heckbert,
            square_aperture: wd.square_aperture,
            ray_epsilon: wd.ray_epsilon,
            sky: wd.sky,
            square_lights: wd.square_lights.clone(),
            seed: seed_word(s.seed),
            max_depth: s.max_depth.unwrap_or(DEFAULT_MAX_DEPTH).max(1),
            min_weight: s.min_weight,
            wave_paths: s.wave_paths.max(1),
        }
    }
}

soa! {
    /// What a Whitted ray of row i carries beside its ray: its RGB weight and its ray-tree
    /// RNG node.
    pub struct WhittedRows {
        pub wr: f32 = 0.0,
        pub wg: f32 = 0.0,
        pub wb: f32 = 0.0,
        pub node: u32 = 0,
    }
}

/// Rays of one queue with their rows (row i of both belongs together).
#[derive(Default)]
struct Queue {
    rays: RayQueue,
    rows: WhittedRows,
}

impl Queue {
    fn len(&self) -> usize {
        self.rays.len()
    }
    fn clear(&mut self) {
        self.rays.clear();
        self.rows.clear();
    }
    fn push(&mut self, o: [f32; 3], d: [f32; 3], tmin: f32, slot: u32, w: [f32; 3], node: u32) {
        let i = self.rows.len();
        self.rays.push(o, d, tmin, f32::INFINITY, slot);
        // Row i is written below; set_len only refills the padding (no per-push memset).
        self.rows.set_len(i + 1);
        self.rows.wr[i] = w[0];
        self.rows.wg[i] = w[1];
        self.rows.wb[i] = w[2];
        self.rows.node[i] = node;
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
    shadow: ShadowQueue,
    occluded: Vec<u8>,
    /// The tile's pixels in the full film: index (RNG key), column, row.
    tile_key: Vec<u32>,
    tile_x: Vec<f32>,
    tile_y: Vec<f32>,
}

/// The Whitted integrator over one film: totals merged pass by pass.
struct Whitted<'a> {
    ctx: Ctx<'a>,
    tile: u32,
    stats: StageStats,
    rays: RayCounts,
}

impl Integrator for Whitted<'_> {
    type Worker = Wave;
    type TileOut = (StageStats, RayCounts);

    fn film(&self) -> Film {
        let (w, h) = self.ctx.film.image_size();
        Film::new(w, h, self.tile)
    }

    fn worker(&self) -> Wave {
        Wave::default()
    }

    fn render_tile(&self, wave: &mut Wave, pass: &Pass, tile: &mut Tile) -> Self::TileOut {
        let mut st = StageStats::default();
        let mut rc = RayCounts::default();
        wave.render_tile(
            &self.ctx,
            &tile.pixels,
            pass.samples.clone(),
            &mut tile.sums,
            &mut st,
            &mut rc,
        );
        (st, rc)
    }

    fn end_pass(&mut self, _: &Pass, _: &mut Film, outs: Vec<Self::TileOut>) {
        for (st, rc) in &outs {
            self.stats.merge(st);
            self.rays.merge(rc);
        }
    }

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

/// Render `world` in Whitted mode with `tracer` answering ray queries.
pub fn render(
    world: &CompiledScene,
    tracer: &dyn Tracer,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<WhittedRendered> {
    if world.whitted.compat == Compat::KenslerPixar {
        return super::pixar::render(world, s, observer);
    }
    s.validate(&world.source)?;
    let mut it = Whitted {
        ctx: Ctx::new(world, tracer, s),
        tile: s.tile,
        stats: StageStats::default(),
        rays: RayCounts::default(),
    };
    let d = drive(&mut it, &s.driver(), observer)?;
    Ok(WhittedRendered {
        rendered: Rendered {
            film: d.film,
            stats: it.stats,
            wall_seconds: d.wall_seconds,
            threads: d.threads,
            cancelled: d.cancelled,
        },
        rays: it.rays,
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
        ctx.film.film_pixels(
            pixels,
            &mut self.tile_key,
            &mut self.tile_x,
            &mut self.tile_y,
        );
        let total = pixels.len() * samples.len();
        let mut first = 0;
        while first < total {
            let n = ctx.wave_paths.min(total - first);
            self.run_wave(ctx, samples.start, first, n, acc, stats, rc);
            first += n;
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn run_wave(
        &mut self,
        ctx: &Ctx,
        sample0: u32,
        first: usize,
        n: usize,
        acc: &mut [PixelSums],
        stats: &mut StageStats,
        rc: &mut RayCounts,
    ) {
        let t0 = Instant::now();
        self.paths.start_samples(
            &self.tile_key,
            &self.tile_x,
            &self.tile_y,
            sample0,
            first,
            n,
        );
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
        let rows = &mut primary.rows;
        rows.set_len(n);
        rows.wr[..n].fill(1.0);
        rows.wg[..n].fill(1.0);
        rows.wb[..n].fill(1.0);
        for k in 0..n {
            // Ray-tree node of the primary hit (the camera used bounce word 0).
            rows.node[k] = hash_step(self.cam_rows.rng[k], 1);
        }
        if ctx.square_aperture && ctx.world.camera.lens_radius > 0.0 {
            square_lens(ctx, &mut primary.rays, &self.cam_rows, n);
        }
        self.queues[1].clear();
        self.queues[2].clear();
        stats.rays_primary += n as u64;
        stats.samples += n as u64;
        stats.t_generate += t0.elapsed().as_secs_f64();

        let mut depth = 0u32;
        loop {
            let live: usize = self.queues.iter().map(Queue::len).sum();
            if live == 0 {
                break;
            }
            stats.count_alive(depth as usize, live as u64);
            self.next[0].clear();
            self.next[1].clear();
            self.shadow.clear();
            let spawn = depth + 1 < ctx.max_depth;
            for kind in 0..3 {
                let q = &self.queues[kind];
                let nq = q.len();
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
                intersect_closest(ctx.tracer, &q.rays, &mut self.hits);
                let tb = Instant::now();
                shade_queue(
                    ctx,
                    q,
                    &self.hits,
                    spawn,
                    &mut self.paths,
                    &mut self.next,
                    &mut self.shadow,
                );
                stats.t_intersect += (tb - ta).as_secs_f64();
                stats.t_shade += tb.elapsed().as_secs_f64();
            }
            // Stage occlude: the depth's shadow rays as one dense batch.
            let ns = self.shadow.len();
            if ns > 0 {
                let tc = Instant::now();
                trace_shadow_rays(
                    ctx.tracer,
                    &self.shadow,
                    &mut self.occluded,
                    &mut self.paths,
                );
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
    if let Some(s) = &ctx.sky {
        let base = (1.0 - dot(d, s.up)).max(0.0);
        let f = base.powf(s.exponent);
        return s.color.map(|c| c * f);
    }
    match &ctx.world.background {
        Background::Constant(c) => *c,
        Background::Gradient { top, bottom } => {
            let s = (d[1] + 1.0) * 0.5;
            [0, 1, 2].map(|k| bottom[k] + (top[k] - bottom[k]) * s)
        }
        // Seen by rays that miss (Whitted's model has no environment lighting).
        Background::Map(m) => m.eval(d),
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
    shadow: &mut ShadowQueue,
) {
    let world = ctx.world;
    let la = ctx.ambient;
    for i in 0..q.len() {
        let slot = q.rays.path[i] as usize;
        let w = [q.rows.wr[i], q.rows.wg[i], q.rows.wb[i]];
        let o = [q.rays.ox[i], q.rays.oy[i], q.rays.oz[i]];
        let d = [q.rays.dx[i], q.rays.dy[i], q.rays.dz[i]];
        let prim = hits.prim[i];
        if prim == NO_HIT {
            let b = background(ctx, d);
            paths.add_radiance(slot, mul(w, b));
            continue;
        }
        let (mut n, p, material) = ctx.tables.surface_at(prim, o, d, hits.t[i], hits.u[i]);
        if !n.iter().all(|x| x.is_finite()) {
            continue;
        }
        let m = &ctx.mats[material as usize];
        let emission = world.materials[material as usize].emission;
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
        paths.add_radiance(slot, mul(w, local));
        // Secondary origin: the hit point with a fixed tmin, or offset off the surface.
        let origin = |side: [f32; 3]| -> ([f32; 3], f32) {
            match ctx.ray_epsilon {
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
                shadow.push(so, l, stmin, dist, slot as u32, c);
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
                        let f = if ctx.heckbert {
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
            for (li, sq) in ctx.square_lights.iter().enumerate() {
                let key = hash_step(q.rows.node[i], 16 + li as u32);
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
                    let f = fresnel(cos_i, entering, m.ior);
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
        let node = q.rows.node[i];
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

/// Unpolarised Fresnel reflectance of the smooth dielectric interface at incidence cosine
/// `cos_i` (≥ 0), the ray `entering` the medium of relative index `ior` (inside/outside) or
/// leaving it: the kernels' `fresnel_dielectric` (the path tracer's dielectric), lane 0. Its
/// total-internal-reflection rule (g² ≤ 0) can differ from the caller's k > 0 only within
/// rounding of the critical angle, where R = 1 and the transmitted weight is 0 either way.
fn fresnel(cos_i: f32, entering: bool, ior: f32) -> f32 {
    // The kernel's η is η_t/η_i.
    let eta = if entering { ior } else { 1.0 / ior };
    lane(fresnel_dielectric(Vf::splat(cos_i), Vf::splat(eta)), 0)
}

/// How many of the world's lights Whitted mode does not use (emissive triangles and disks:
/// they still emit when seen).
pub fn unsupported_lights(world: &CompiledScene) -> usize {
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
