//! The traversal benchmark's ray batches (`luch bench`, benches/traversal.rs and the traversal
//! sweep in tests/traversal.rs): three queues made by the renderer's own code, so that the
//! rays timed are rays the path tracer traces.
//! * primary: the camera stage's rays (`generate_camera_rays`) through every pixel centre (the
//!   1×1 grid sampler, as the AOV pass: no jitter, no filter, so a batch does not depend on a
//!   sampler setting), in tiles of `film::tile_shape` pixels, from [`Camera::framing`] of the
//!   mesh's bounds;
//! * diffuse: at each primary hit, the path tracer's first bounce off a two-sided Lambertian
//!   surface with flat normals: the kernels' cosine sampling (`bsdf::lambert_sample`) in the
//!   `sampling::onb` frame of the geometric normal turned to the ray, with the random numbers
//!   the renderer draws for that vertex at seed [`BENCH_SEED`] (key (seed, pixel, sample 0,
//!   bounce 1, `DIM_BSDF_U`/`DIM_BSDF_V`), from the camera stage's per-path hash prefix), from
//!   the renderer's spawn origin (its default scale-aware offset of p = o + t·d along that
//!   normal);
//! * shadow: from the same origin toward a point light above the mesh ([`bench_light`]) where
//!   the renderer would sample it (the light in front of the surface), unit direction and
//!   tmax = the distance.
//!
//! Secondary batches keep the primary order, compacted (at most one ray per primary hit).
//!
//! A scene file's batches ([`scene_batches`]) come from the renderer's stages themselves: the
//! scene's camera and film, then `shade_hits` on the primary hits of the scene with every
//! material made a two-sided Lambertian ([`diffuse_scene`]), whose BSDF sample is the diffuse
//! batch and whose light sample (the scene's lights, sampled as the renderer samples them) is
//! the shadow batch.
//!
//! The scale-aware offset moves p by ulps of p's own coordinates, while p = o + t·d errs by
//! ulps of the eye's coordinates and t: where a primary ray travels far to a coordinate near
//! (but above 1/32 of) zero, the step is too short and the secondary ray hits its own triangle
//! at t ≈ 1e-6. The batches keep those rays because the renderer traces them (spaceship.ply at
//! 256²: 3,452 of 12,781 diffuse rays hit their own triangle, all of them triangle 5 at
//! y ≈ 0.036 seen from 154 units, and 3,574 of 12,755 shadow rays are occluded, against 33
//! with the barycentric point the bench used before; `SpawnOffset::ErrorBound` is the
//! renderer's remedy).

use crate::accel::{Bvh, Traversal};
use crate::film::{tile_pixels, tile_shape};
use crate::io::npy::write_npy_file;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::desc::{Crop, Filter, MaterialKind, PixelSampler, SampleSequence, SceneDesc};
use crate::scene::{Camera, CompiledScene, Mesh};
use crate::wavefront::extend::{compact_paths, compact_shadow_rays};
use crate::wavefront::generate::{generate_camera_rays, seed_word, FilmSampling};
use crate::wavefront::paths::{PathRows, PathState, ShadowQueue};
use crate::wavefront::shade::{
    shade_hits, ShadeCounts, ShadeIo, ShadeParams, ShadeTables, SpawnOffset, DIM_BSDF_U, DIM_BSDF_V,
};
use glam::DVec3;
use luch_kernels::bsdf::lambert_sample;
use luch_kernels::lanes::V3;
use luch_kernels::offset::offset_ray_origin;
use luch_kernels::rng::{hash_step_lanes, uniform_dim_lanes};
use luch_kernels::sampling::{local_to_world, onb};
use luch_kernels::simd::{Vf, Vu, LANES};
use std::path::Path;

/// The render seed whose random numbers the diffuse batch uses (the CLI's default).
pub const BENCH_SEED: u64 = 0;

/// The direction the bench camera looks from: above, in front of and right of the mesh.
pub const BENCH_VIEW_FROM: [f32; 3] = [0.45, 0.55, 1.0];
/// The bench camera's vertical field of view in degrees.
pub const BENCH_FOV_Y_DEG: f64 = 45.0;

/// The three ray batches of a bench.
pub struct Batches {
    pub primary: RayQueue,
    pub diffuse: RayQueue,
    pub shadow: RayQueue,
}

/// The bench's camera: the mesh's bounds framed from [`BENCH_VIEW_FROM`].
pub fn bench_camera(mesh: &Mesh) -> Camera {
    let (lo, hi) = mesh.bounds();
    Camera::framing(lo, hi, BENCH_VIEW_FROM, BENCH_FOV_Y_DEG)
}

/// The bench's point light: above the mesh, 2.5 bounding radii over its centre (an empty mesh
/// gives a point at the origin).
pub fn bench_light(mesh: &Mesh) -> [f32; 3] {
    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (glam::Vec3::from(lo), glam::Vec3::from(hi));
    let (center, radius) = if lo.is_finite() && hi.is_finite() {
        ((lo + hi) * 0.5, ((hi - lo).length() * 0.5).max(1e-6))
    } else {
        (glam::Vec3::ZERO, 0.0)
    };
    (center + glam::Vec3::new(0.3, 2.5, 0.2) * radius).into()
}

/// One camera ray per pixel centre of a width × height film seen by `camera` (a thin lens is
/// traced through its centre), in [`tile_pixels`] order of [`tile_shape`] tiles; tmin = 0,
/// tmax = +inf, `path` = pixel index y·width + x.
pub fn primary_rays(camera: &Camera, width: u32, height: u32) -> RayQueue {
    camera_rays(camera, width, height).0
}

/// [`primary_rays`] and, row for row, the renderer's RNG hash prefix of each path (seed
/// [`BENCH_SEED`], the row's pixel, sample 0).
fn camera_rays(camera: &Camera, width: u32, height: u32) -> (RayQueue, Vec<u32>) {
    let mut camera = *camera;
    camera.lens_radius = 0.0;
    let (rays, rows, order) = camera_stage(&camera, width, height);
    let mut rays = rays;
    // The stage numbers rays by path slot; the bench's queues carry the pixel.
    let n = order.len();
    rays.path[..n].copy_from_slice(&order);
    (rays, rows.rng[..n].to_vec())
}

/// The camera stage's rays for every pixel centre of a width × height film in
/// [`tile_pixels`] order (seed [`BENCH_SEED`], sample 0; a thin lens samples its lens point as
/// the renderer does), their path rows, and the pixel of each slot. `rays.path` is the slot.
fn camera_stage(camera: &Camera, width: u32, height: u32) -> (RayQueue, PathRows, Vec<u32>) {
    let (tw, th) = tile_shape();
    let order: Vec<u32> = tile_pixels(width, height, tw, th).flatten().collect();
    let n = order.len();
    let mut paths = PathState::with_capacity(n);
    paths.set_len(n);
    for (k, &p) in order.iter().enumerate() {
        paths.pixel[k] = p;
        paths.sample[k] = 0;
        paths.px[k] = (p % width) as f32;
        paths.py[k] = (p / width) as f32;
    }
    // Subpixel 0 of a 1×1 grid is the pixel centre (0.5, 0.5); the grid applies no filter.
    let film = FilmSampling {
        camera: *camera,
        width,
        height,
        window: Crop::full(width, height),
        filter: Filter::Box,
        sampler: PixelSampler::Grid { n: 1 },
        sequence: SampleSequence::Independent,
    };
    let mut rays = RayQueue::with_capacity(n);
    let mut rows = PathRows::with_capacity(n);
    generate_camera_rays(
        &film,
        seed_word(BENCH_SEED),
        &paths,
        n,
        &mut rays,
        &mut rows,
    );
    (rays, rows, order)
}

/// Unit geometric normal of triangle `i` as the renderer's world computes it:
/// normalize((p1 − p0) × (p2 − p0)) in f64, rounded to f32; None for a zero-area triangle.
fn geometric_normal(mesh: &Mesh, i: u32) -> Option<[f32; 3]> {
    let [a, b, c] = mesh.triangles[i as usize].map(|j| {
        let p = mesh.positions[j as usize];
        DVec3::new(p[0] as f64, p[1] as f64, p[2] as f64)
    });
    let n = (b - a).cross(c - a);
    let len = n.dot(n).sqrt();
    if len.is_nan() || len <= 0.0 {
        return None;
    }
    let n = n / len;
    Some([n.x as f32, n.y as f32, n.z as f32])
}

/// Generate the primary batch, trace it, and derive the diffuse and shadow batches from its
/// hits (see the module docs).
pub fn make_batches(mesh: &Mesh, bvh: &Bvh, width: u32, height: u32) -> Batches {
    let (primary, prefix) = camera_rays(&bench_camera(mesh), width, height);
    let mut hits = HitQueue::default();
    bvh.intersect(&primary, &mut hits, Traversal::Auto);
    let light = V3::splat(bench_light(mesh));
    let n = primary.len();
    let mut diffuse = RayQueue::with_capacity(n);
    let mut shadow = RayQueue::with_capacity(n);
    let rows: Vec<(usize, [f32; 3])> = (0..n)
        .filter(|&i| hits.prim[i] != NO_HIT)
        .filter_map(|i| geometric_normal(mesh, hits.prim[i]).map(|ng| (i, ng)))
        .collect();
    let zero = Vf::splat(0.0);
    for group in rows.chunks(LANES) {
        // Gather the group's rows into lanes; lanes past the group stay at harmless values.
        let mut col = [[0.0f32; LANES]; 10];
        let mut key = [0u32; LANES];
        for (k, &(i, ng)) in group.iter().enumerate() {
            let row = [
                primary.ox[i],
                primary.oy[i],
                primary.oz[i],
                primary.dx[i],
                primary.dy[i],
                primary.dz[i],
                hits.t[i],
            ];
            for (c, v) in row.into_iter().chain(ng).enumerate() {
                col[c][k] = v;
            }
            key[k] = prefix[i];
        }
        let v3 = |c: usize| V3::new(Vf::new(col[c]), Vf::new(col[c + 1]), Vf::new(col[c + 2]));
        let (o, d, t, ng) = (v3(0), v3(3), Vf::new(col[6]), v3(7));
        // shade_hits: the hit point from the ray, the normal turned to the ray (two-sided),
        // the origin of every ray leaving that side.
        let p = d.mul_add(t, o);
        let ng = V3::select(d.dot(ng).simd_lt(zero), ng, -ng);
        let po = offset_ray_origin(p, ng);
        // Vertex 1's BSDF sample in the frame of the (flat) shading normal.
        let hb = hash_step_lanes(Vu::new(key), Vu::splat(1));
        let u1 = uniform_dim_lanes(hb, DIM_BSDF_U);
        let u2 = uniform_dim_lanes(hb, DIM_BSDF_V);
        let bs = lambert_sample(&V3::splat([1.0; 3]), u1, u2);
        let (t1, t2) = onb(&ng);
        let wi = local_to_world(&bs.wi, &t1, &t2, &ng);
        // The renderer continues a path only on a valid sample leaving on the normal's side.
        let go = bs.valid & ng.dot(wi).simd_gt(zero);
        // The point light is sampled where it lies in front of the surface.
        let to_l = light - p;
        let lit = ng.dot(to_l).simd_gt(zero);
        let sd = light - po;
        let dist = sd.length_squared().sqrt();
        let sd = sd * (Vf::splat(1.0) / dist);
        let (go, lit) = (go.to_bitmask(), lit.to_bitmask());
        let a = |v: &V3| [v.x.to_array(), v.y.to_array(), v.z.to_array()];
        let (po, wi, sd, dist) = (a(&po), a(&wi), a(&sd), dist.to_array());
        for (k, &(i, _)) in group.iter().enumerate() {
            let pix = primary.path[i];
            let o = [po[0][k], po[1][k], po[2][k]];
            if go & (1 << k) != 0 {
                diffuse.push(o, [wi[0][k], wi[1][k], wi[2][k]], 0.0, f32::INFINITY, pix);
            }
            if lit & (1 << k) != 0 {
                shadow.push(o, [sd[0][k], sd[1][k], sd[2][k]], 0.0, dist[k], pix);
            }
        }
    }
    Batches {
        primary,
        diffuse,
        shadow,
    }
}

/// A scene as the bench shades it: every material a two-sided Lambertian of reflectance
/// [`SCENE_REFLECTANCE`] without textures, keeping its emission and which sides emit (so the
/// lights are the scene's). Geometry, camera, lights and background are unchanged.
pub fn diffuse_scene(desc: &SceneDesc) -> SceneDesc {
    let mut d = desc.clone();
    for m in &mut d.materials {
        m.kind = MaterialKind::Diffuse {
            reflectance: [SCENE_REFLECTANCE; 3],
        };
        m.two_sided = true;
        m.textures.clear();
    }
    d
}

/// The reflectance of [`diffuse_scene`]'s materials (any positive value gives the same rays).
pub const SCENE_REFLECTANCE: f32 = 0.5;

/// A scene's batches, made by the renderer's own stages on `world` (a [`diffuse_scene`]'s
/// compiled world) and `bvh` (its full accelerator: triangles and analytic shapes):
/// * primary: `generate_camera_rays` for every pixel centre of the whole width × height film
///   (a crop in the scene file does not apply), the
///   scene's camera (a thin lens samples its lens point as the renderer does at sample 0, seed
///   [`BENCH_SEED`]; near/far clip as the camera has them), in [`tile_shape`] tiles;
/// * diffuse: `shade_hits` on the primary hits: every hit's BSDF sample, a cosine bounce off
///   the two-sided Lambertian (vertex 1's random numbers, the renderer's default spawn offset,
///   no depth limit or Russian roulette at the first vertex);
/// * shadow: the same pass's next-event estimation: a light picked by the scene's light CDF
///   and a point (area lights), direction (directional, environment map) or position (point,
///   spot) on it sampled as the renderer samples it, kept where the light is in front of the
///   surface and contributes; the renderer's segment rays (direction = q − p unnormalised,
///   tmax = 1). A scene with no light to sample has none.
///
/// `path` is the pixel index in every batch.
pub fn scene_batches(world: &CompiledScene, bvh: &Bvh, width: u32, height: u32) -> Batches {
    let (mut primary, rows, order) = camera_stage(&world.camera, width, height);
    let n = primary.len();
    let mut hits = HitQueue::default();
    bvh.intersect(&primary, &mut hits, Traversal::Auto);
    let tables = ShadeTables::new(world);
    let params = ShadeParams {
        seed: seed_word(BENCH_SEED),
        max_depth: u32::MAX,
        rr_depth: u32::MAX,
        offset: SpawnOffset::default(),
        hide_emitters: false,
        sequence: SampleSequence::Independent,
        order: Default::default(),
    };
    let mut paths = PathState::with_capacity(n);
    paths.set_len(n);
    let (mut next, mut next_rows) = (RayQueue::default(), PathRows::default());
    let mut candidates = ShadowQueue::default();
    let mut counts = ShadeCounts::default();
    shade_hits(
        &tables,
        &params,
        ShadeIo {
            rays: &primary,
            hits: &hits,
            rows: &rows,
            paths: &mut paths,
            next: &mut next,
            next_rows: &mut next_rows,
            shadow: &mut candidates,
            counts: &mut counts,
        },
    );
    let (mut diffuse, mut diffuse_rows) = (RayQueue::default(), PathRows::default());
    compact_paths(
        &next,
        &next_rows,
        &mut diffuse,
        &mut diffuse_rows,
        false,
        false,
    );
    let mut shadow = ShadowQueue::default();
    compact_shadow_rays(&candidates, &mut shadow);
    let mut shadow = shadow.rays;
    // Slots to pixels.
    for q in [&mut primary, &mut diffuse, &mut shadow] {
        let len = q.len();
        for p in &mut q.path[..len] {
            *p = order[*p as usize];
        }
    }
    Batches {
        primary,
        diffuse,
        shadow,
    }
}

/// Write a queue as float32 (N, 8): ox, oy, oz, dx, dy, dz, tmin, tmax (the ray files of
/// `luch bench --dump-rays`, read by benches/peers/embree.py).
pub fn write_rays(path: &Path, q: &RayQueue) -> crate::Result<()> {
    let n = q.len();
    let mut rows = Vec::with_capacity(n * 8);
    for i in 0..n {
        rows.extend_from_slice(&[
            q.ox[i], q.oy[i], q.oz[i], q.dx[i], q.dy[i], q.dz[i], q.tmin[i], q.tmax[i],
        ]);
    }
    write_npy_file(path, &[n, 8], &rows)?;
    Ok(())
}
