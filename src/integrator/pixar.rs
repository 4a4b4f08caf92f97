//! `compat = "kensler-pixar"`: the light transport of Andrew Kensler's path-traced "PIXAR"
//! postcard (../shared/data/cards/kensler-pixar/pixar_card.md), over the scene's one SDF
//! shape, whose parts are the card's materials: 1 letters, 2 room, 3 sun.
//!
//! Per path (the card's `T(o, d)`): at most `max_depth` (3) marches; a miss ends the path; a
//! letter reflects the ray (d − 2(n·d)n, origin h + 0.1·d, throughput × 0.2); a wall draws
//! φ = 2π·ξ₁ then c = ξ₂, a cosine-weighted direction in Duff et al.'s basis around n (origin
//! h + 0.1·d, throughput × 0.2), and if n·l > 0 marches a sun ray from h + 0.1·n along
//! l = normalize(0.6, 0.6, 1), adding throughput·(500, 400, 100)·(n·l) if that march ends on
//! the sun; the sun adds throughput·(50, 80, 100) and ends the path. Marches are the card's:
//! from t = 0 to 100, hit at d < 0.01, and a hit after 100 evaluations that did not stop
//! (`Exhaust::Hit`); normals are forward differences of the whole field with step 0.01. The
//! camera is the card's: g = normalize(look_at − eye), l = normalize(g.z, 0, −g.x)/width
//! (pointing left), u = g × l, the ray through pixel (col, row) normalize(g + l·(x − w/2 + ξx) +
//! u·(y − h/2 + ξy)) with x = w − 1 − col, y = h − 1 − row (a horizontal field of view of
//! 2·atan(1/2) = 53.13° at any width; the scene's `fov` and `up` are not used).
//!
//! Random numbers are luch's counter-based hash keyed by (seed, pixel, sample, bounce, dim),
//! not glibc's `rand()` stream, so the image is the card's in distribution (and thread-count
//! independent), not bit for bit. Marches are the SIMD kernel (`luch_kernels::sdf::march`)
//! over LANES paths at a time; shading is a scalar loop.

// The shading loops index several per-path arrays by one component index.
#![allow(clippy::needless_range_loop)]

use super::driver::{drive, Integrator, Observer, Pass};
use super::path::Rendered;
use super::settings::RenderSettings;
use super::whitted::{RayCounts, WhittedRendered, KIND_PRIMARY, KIND_REFLECTED, KIND_SHADOW};
use crate::film::{Film, Tile};
use crate::scene::compiled::CompiledScene;
use crate::scene::desc::{Affine, Geometry};
use crate::scene::sdf::SdfShape;
use crate::wavefront::generate::{seed_word, FilmSampling};
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::rng::uniform;
use luch_kernels::sdf::{march, normal_forward, Exhaust, MarchParams};
use luch_kernels::simd::{lane, lane_true, lane_u, mask_first, Vf, LANES};

/// The card's part ids.
pub const PART_LETTERS: u32 = 1;
pub const PART_ROOM: u32 = 2;
pub const PART_SUN: u32 = 3;
/// The card's constants.
const HIT_EPS: f32 = 0.01;
const MAX_STEPS: u32 = 100;
const T_MAX: f32 = 100.0;
const NORMAL_STEP: f32 = 0.01;
const SPAWN: f32 = 0.1;
/// The card's literal for 2π (an f32 rounding of it, kept as written).
#[allow(clippy::approx_constant)]
const TWO_PI_CARD: f32 = 6.283185;
const BOUNCE_WEIGHT: f32 = 0.2;
const SUN_DIRECT: [f32; 3] = [500.0, 400.0, 100.0];
const SUN_SEEN: [f32; 3] = [50.0, 80.0, 100.0];
/// normalize(0.6, 0.6, 1), as the card computes it (f32).
fn light_dir() -> [f32; 3] {
    let v = [0.6f32, 0.6, 1.0];
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / l)
}
/// Random dimensions: camera ξy, ξx (bounce 0); per wall bounce φ, c.
const DIM_Y: u32 = 0;
const DIM_X: u32 = 1;
const DIM_PHI: u32 = 2;
const DIM_C: u32 = 3;
/// Paths per wave.
const WAVE: usize = 1024;

struct Ctx {
    shape: SdfShape,
    film: FilmSampling,
    eye: [f32; 3],
    g: [f32; 3],
    l: [f32; 3],
    u: [f32; 3],
    seed: u32,
    max_depth: u32,
}

/// The scene's one SDF shape (identity transform), or why the scene cannot be rendered by the
/// card's rules.
fn card_shape(world: &CompiledScene) -> Result<SdfShape> {
    let err = |m: &str| Error::new(format!("{}: compat = \"kensler-pixar\": {m}", world.source));
    if !world.triangles.is_empty() || world.analytic.len() != 1 {
        return Err(err(
            "the scene must be exactly one SDF shape (its parts 1, 2, 3 are the card's letters, \
             room and sun)",
        ));
    }
    let a = &world.analytic[0];
    let Geometry::Sdf(s) = &a.geometry else {
        return Err(err("the scene's shape must be of type \"sdf\""));
    };
    if a.to_world != Affine::IDENTITY {
        return Err(err("the SDF shape must not be transformed"));
    }
    Ok((**s).clone())
}

fn norm(v: [f32; 3]) -> [f32; 3] {
    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    v.map(|x| x / l)
}

impl Ctx {
    fn new(world: &CompiledScene, s: &RenderSettings) -> Result<Self> {
        let mut shape = card_shape(world)?;
        shape.march = MarchParams {
            hit_eps: HIT_EPS,
            max_steps: MAX_STEPS,
            exhaust: Exhaust::Hit,
        };
        let film = s.film_sampling(world);
        let cam = &world.camera;
        let eye = cam.eye;
        // normalize(look_at − eye) (the camera's forward, computed in f64).
        let g = norm(cam.forward);
        let w = film.width as f32;
        let l = norm([g[2], 0.0, -g[0]]).map(|x| x / w);
        let u = [
            g[1] * l[2] - g[2] * l[1],
            g[2] * l[0] - g[0] * l[2],
            g[0] * l[1] - g[1] * l[0],
        ];
        Ok(Ctx {
            shape,
            film,
            eye,
            g,
            l,
            u,
            seed: seed_word(s.seed),
            max_depth: s.max_depth.unwrap_or(3).max(1),
        })
    }
}

/// One worker's path state (SoA, reused).
#[derive(Default)]
struct Paths {
    o: [Vec<f32>; 3],
    d: [Vec<f32>; 3],
    thr: Vec<f32>,
    /// Tile-local pixel index and sample of each path, and its film pixel (RNG key).
    slot: Vec<u32>,
    sample: Vec<u32>,
    key: Vec<u32>,
    rgb: Vec<[f32; 3]>,
    /// Sun rays: origin, path index, weight·(n·l).
    so: [Vec<f32>; 3],
    sp: Vec<u32>,
    sw: Vec<f32>,
}

/// March rays `o`, `d` (n of them) with the card's rules: per ray, Some((t, part, normal)).
fn march_all(
    shape: &SdfShape,
    o: &[Vec<f32>; 3],
    d: Option<&[Vec<f32>; 3]>,
    fixed_d: [f32; 3],
    n: usize,
    out: &mut Vec<Option<(f32, u32, [f32; 3])>>,
) {
    out.clear();
    let sdf = shape.as_sdf();
    let mut k = 0;
    while k < n {
        let m = (n - k).min(LANES);
        let get = |v: &Vec<f32>| Vf::new(core::array::from_fn(|i| v[k + i.min(m - 1)]));
        let rays = RayLanes {
            o: V3::new(get(&o[0]), get(&o[1]), get(&o[2])),
            d: match d {
                Some(d) => V3::new(get(&d[0]), get(&d[1]), get(&d[2])),
                None => V3::splat(fixed_d),
            },
            tmin: Vf::splat(0.0),
            tmax: Vf::splat(T_MAX),
        };
        let h = march(&sdf, &rays, mask_first(m), &shape.march);
        let p = rays.d.mul_add(h.t, rays.o);
        // The hit point of a miss lane is not used; keep it finite for the normal.
        let p = V3::select(h.mask, p, rays.o);
        let nrm = normal_forward(&sdf, &p, h.d, NORMAL_STEP);
        for i in 0..m {
            out.push(lane_true(h.mask, i).then(|| {
                (
                    lane(h.t, i),
                    lane_u(h.material, i),
                    [lane(nrm.x, i), lane(nrm.y, i), lane(nrm.z, i)],
                )
            }));
        }
        k += m;
    }
}

impl Paths {
    fn run(&mut self, ctx: &Ctx, rc: &mut RayCounts, st: &mut StageStats) {
        let lv = light_dir();
        let mut hits = Vec::new();
        let mut live: Vec<usize> = (0..self.thr.len()).collect();
        for bounce in 0..ctx.max_depth {
            if live.is_empty() {
                break;
            }
            let kind = if bounce == 0 {
                KIND_PRIMARY
            } else {
                KIND_REFLECTED
            };
            add(rc, bounce as usize, kind, live.len() as u64);
            st.count_alive(bounce as usize, live.len() as u64);
            // Gather the live rays densely.
            let g = |v: &Vec<f32>| live.iter().map(|&i| v[i]).collect::<Vec<f32>>();
            let o = [g(&self.o[0]), g(&self.o[1]), g(&self.o[2])];
            let d = [g(&self.d[0]), g(&self.d[1]), g(&self.d[2])];
            march_all(&ctx.shape, &o, Some(&d), [0.0; 3], live.len(), &mut hits);
            self.so.iter_mut().for_each(Vec::clear);
            self.sp.clear();
            self.sw.clear();
            let mut next = Vec::with_capacity(live.len());
            for (j, &i) in live.iter().enumerate() {
                let Some((t, part, n)) = hits[j] else {
                    continue;
                };
                let dir = [d[0][j], d[1][j], d[2][j]];
                let h = [0, 1, 2].map(|c| o[c][j] + dir[c] * t);
                match part {
                    PART_LETTERS => {
                        let nd = n[0] * dir[0] + n[1] * dir[1] + n[2] * dir[2];
                        let r = [0, 1, 2].map(|c| dir[c] - n[c] * (nd * 2.0));
                        for c in 0..3 {
                            self.d[c][i] = r[c];
                            self.o[c][i] = h[c] + r[c] * SPAWN;
                        }
                        self.thr[i] *= BOUNCE_WEIGHT;
                        next.push(i);
                    }
                    PART_ROOM => {
                        let inc = n[0] * lv[0] + n[1] * lv[1] + n[2] * lv[2];
                        let bw = bounce + 1;
                        let (key, smp) = (self.key[i], self.sample[i]);
                        let phi = TWO_PI_CARD * uniform(ctx.seed, key, smp, bw, DIM_PHI);
                        let c = uniform(ctx.seed, key, smp, bw, DIM_C);
                        let s = (1.0 - c).sqrt();
                        let gs = if n[2] < 0.0 { -1.0 } else { 1.0 };
                        let u = -1.0 / (gs + n[2]);
                        let v = n[0] * n[1] * u;
                        let (cp, sp) = (phi.cos(), phi.sin());
                        let a = [v, gs + n[1] * n[1] * u, -n[1]];
                        let b = [1.0 + gs * n[0] * n[0] * u, gs * v, -gs * n[0]];
                        let sc = c.sqrt();
                        let nd = [0, 1, 2].map(|k| a[k] * cp * s + b[k] * sp * s + n[k] * sc);
                        for k in 0..3 {
                            self.d[k][i] = nd[k];
                            self.o[k][i] = h[k] + nd[k] * SPAWN;
                        }
                        self.thr[i] *= BOUNCE_WEIGHT;
                        if inc > 0.0 {
                            for k in 0..3 {
                                self.so[k].push(h[k] + n[k] * SPAWN);
                            }
                            self.sp.push(i as u32);
                            self.sw.push(self.thr[i] * inc);
                        }
                        next.push(i);
                    }
                    PART_SUN => {
                        for k in 0..3 {
                            self.rgb[i][k] += self.thr[i] * SUN_SEEN[k];
                        }
                    }
                    _ => {}
                }
            }
            let ns = self.sp.len();
            if ns > 0 {
                add(rc, bounce as usize, KIND_SHADOW, ns as u64);
                st.rays_shadow += ns as u64;
                march_all(&ctx.shape, &self.so, None, lv, ns, &mut hits);
                for (j, h) in hits.iter().enumerate() {
                    if matches!(h, Some((_, PART_SUN, _))) {
                        let i = self.sp[j] as usize;
                        for k in 0..3 {
                            self.rgb[i][k] += self.sw[j] * SUN_DIRECT[k];
                        }
                    }
                }
            }
            if bounce > 0 {
                st.rays_secondary += live.len() as u64;
            }
            live = next;
        }
    }
}

fn add(rc: &mut RayCounts, depth: usize, kind: usize, n: u64) {
    let mut one = RayCounts::default();
    one.per_depth.resize(depth + 1, [0; 4]);
    one.per_depth[depth][kind] = n;
    rc.merge(&one);
}

struct Pixar {
    ctx: Ctx,
    tile: u32,
    stats: StageStats,
    rays: RayCounts,
}

impl Integrator for Pixar {
    type Worker = Paths;
    type TileOut = (StageStats, RayCounts);

    fn film(&self) -> Film {
        let (w, h) = self.ctx.film.image_size();
        Film::new(w, h, self.tile)
    }

    fn worker(&self) -> Paths {
        Paths::default()
    }

    fn render_tile(&self, p: &mut Paths, pass: &Pass, tile: &mut Tile) -> Self::TileOut {
        let ctx = &self.ctx;
        let mut st = StageStats::default();
        let mut rc = RayCounts::default();
        let win = ctx.film.window;
        let (fw, fh) = (ctx.film.width, ctx.film.height);
        let iw = win.width.max(1);
        let jobs: Vec<(usize, u32)> = pass
            .samples
            .clone()
            .flat_map(|s| (0..tile.pixels.len()).map(move |k| (k, s)))
            .collect();
        for chunk in jobs.chunks(WAVE) {
            let n = chunk.len();
            for v in p.o.iter_mut().chain(p.d.iter_mut()) {
                v.clear();
            }
            p.thr.clear();
            p.slot.clear();
            p.sample.clear();
            p.key.clear();
            p.rgb.clear();
            for &(k, smp) in chunk {
                let px = tile.pixels[k];
                let (col, row) = (win.x + px % iw, win.y + px / iw);
                let key = row * fw + col;
                let ey = uniform(ctx.seed, key, smp, 0, DIM_Y);
                let ex = uniform(ctx.seed, key, smp, 0, DIM_X);
                let x = (fw - 1 - col) as f32 - fw as f32 / 2.0 + ex;
                let y = (fh - 1 - row) as f32 - fh as f32 / 2.0 + ey;
                let d = norm([0, 1, 2].map(|c| ctx.g[c] + ctx.l[c] * x + ctx.u[c] * y));
                for c in 0..3 {
                    p.o[c].push(ctx.eye[c]);
                    p.d[c].push(d[c]);
                }
                p.thr.push(1.0);
                p.slot.push(k as u32);
                p.sample.push(smp);
                p.key.push(key);
                p.rgb.push([0.0; 3]);
            }
            st.rays_primary += n as u64;
            st.samples += n as u64;
            p.run(ctx, &mut rc, &mut st);
            for (j, &k) in p.slot.iter().enumerate() {
                let l = p.rgb[j];
                // As the path tracer's accumulate: a non-finite sample is left out.
                if l.iter().all(|x| x.is_finite()) {
                    tile.sums[k as usize].add_sample(l);
                }
            }
        }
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

/// Render `world` by the card's rules (see the module doc).
pub fn render(
    world: &CompiledScene,
    s: &RenderSettings,
    observer: Option<Observer>,
) -> Result<WhittedRendered> {
    s.validate(&world.source)?;
    let mut it = Pixar {
        ctx: Ctx::new(world, s)?,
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
