//! The lane stages of bidirectional path tracing (`integrator::bdpt`), on the same surface,
//! material, light and BSDF code as the path tracer:
//!
//! - [`camera_rays`] and [`emit_light`]: the first ray of each camera and light subpath and
//!   its vertex 0 (the camera point; a point on a light, picked by the light table's power
//!   probabilities, uniform by area, cosine-weighted direction, uniform for point and spot
//!   lights);
//! - [`shade_level`]: one depth level of every subpath of a wave at once: each hit becomes a
//!   stored [`Vertex`] (throughput, area pdfs pdfFwd/pdfRev as pbrt-v4's BDPT keeps them),
//!   then a BSDF sample continues the subpath after Russian roulette (camera subpaths in
//!   radiance mode, light subpaths in importance mode: the adjoint BSDF f(wi, wo) with the
//!   shading-normal correction of Veach 1997, §5.3);
//! - [`eval_batch`]: f·cos and both pdfs of (vertex, wo, wi) requests LANES at a time (the
//!   connections' BSDF values and reverse pdfs);
//! - [`sample_lights_batch`]: the s = 1 strategy's light samples at camera vertices.
//!
//! Every random number comes through a [`SampleStream`], keyed by (sample key, subpath,
//! vertex, dimension): [`HashStream`] is the counter-based hash; a primary-sample-space
//! Metropolis layer would supply its own.

// `!(x > 0.0)` is meant: it also rejects NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Lane-indexed loops over parallel arrays read better indexed.
#![allow(clippy::needless_range_loop)]

use super::lights::{
    gather_lights, light_index, light_point_with_error, pick_lights, sample_emission, sample_lights,
};
use super::materials::{self, gather_materials};
use super::tables::{ShadeTables, LIGHT_POINT, LIGHT_SPOT, MAT_BLACK, MAT_DIELECTRIC};
use super::{
    facing, resolve_materials, spawn_origin, surfaces, vmax3, vmul, Facing, ShadeCounts,
    SpawnOffset, DIM_BLEND, DIM_BSDF_LOBE, DIM_BSDF_U, DIM_BSDF_V, DIM_LIGHT_PICK, DIM_LIGHT_U,
    DIM_LIGHT_V, DIM_RR, NO_PATH,
};
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::compiled::Camera;
use luch_kernels::bsdf::fresnel_dielectric;
use luch_kernels::emitters::{lens_point, spot_falloff, SpotCone};
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::offset::{offset_origin, offset_ray_origin};
use luch_kernels::rng::{hash_step_lanes, uniform_dim_lanes, unit_from_bits};
use luch_kernels::sampling::{local_to_world, onb};
use luch_kernels::simd::{lane_index, load, load_u, mask_f, store_u, Vf, Vu, LANES};
use luch_kernels::sobol::{sobol_1d_bits_lanes, sobol_pair_bits_lanes};

// The pairs `SampleStream::uniform2` reads are (dim, dim + 1).
const _: () = assert!(
    DIM_FILM_Y == DIM_FILM_X + 1
        && DIM_LENS_V == DIM_LENS_U + 1
        && DIM_EMIT_V == DIM_EMIT_U + 1
        && DIM_EMIT_DV == DIM_EMIT_DU + 1
        && DIM_T1_LENS_V == DIM_T1_LENS_U + 1
        && DIM_LIGHT_V == DIM_LIGHT_U + 1
        && DIM_BSDF_V == DIM_BSDF_U + 1
);

/// Subpath words of the sample stream's key.
pub const SUB_CAMERA: u32 = 0;
pub const SUB_LIGHT: u32 = 1;

/// Dimensions of vertex 0 of a camera subpath.
pub const DIM_FILM_X: u32 = 0;
pub const DIM_FILM_Y: u32 = 1;
pub const DIM_LENS_U: u32 = 2;
pub const DIM_LENS_V: u32 = 3;
/// Dimensions of vertex 0 of a light subpath.
pub const DIM_EMIT_PICK: u32 = 0;
pub const DIM_EMIT_U: u32 = 1;
pub const DIM_EMIT_V: u32 = 2;
pub const DIM_EMIT_SIDE: u32 = 3;
pub const DIM_EMIT_DU: u32 = 4;
pub const DIM_EMIT_DV: u32 = 5;
/// Light-tracing (t = 1) lens sample, drawn at the light vertex connected to the camera.
pub const DIM_T1_LENS_U: u32 = 8;
pub const DIM_T1_LENS_V: u32 = 9;

/// The stream word that separates light subpaths' numbers from camera subpaths'.
const LIGHT_WORD: u32 = 0x4c49_4748;

/// The keys of LANES samples, read by a [`SampleStream`]: `key` (the hash stream's
/// hash_prefix(seed, pixel, sample), the Sobol stream's pixel key, MLT's chain index) and
/// `index` (the sample's index in its pixel: the Sobol stream's; 0 for the others). Carried
/// per subpath (`SubpathState`), so a stream reads its lanes' keys without a lookup.
#[derive(Clone, Copy, Debug)]
pub struct StreamKey {
    pub key: Vu,
    pub index: Vu,
}

impl StreamKey {
    /// The same sample in every lane.
    pub fn splat(key: u32, index: u32) -> Self {
        Self {
            key: Vu::splat(key),
            index: Vu::splat(index),
        }
    }
}

/// Where a BDPT sample's random numbers come from: LANES uniforms in [0, 1) for lanes whose
/// sample keys are `key`, at vertex `vertex` of subpath `subpath` (SUB_CAMERA, SUB_LIGHT),
/// dimension `dim`. The integrator asks for nothing else, so any source of numbers (a
/// hash, or a Metropolis chain's primary sample vector indexed by (subpath, vertex, dim))
/// drives it.
pub trait SampleStream: Sync {
    fn uniform(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> Vf;

    /// The numbers of dimensions `dim` and `dim + 1` of one 2-D sample (a film position, a
    /// light or BSDF sample): a low-discrepancy stream stratifies them jointly; every other
    /// stream reads the two dimensions one by one.
    #[inline]
    fn uniform2(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> (Vf, Vf) {
        (
            self.uniform(key, subpath, vertex, dim),
            self.uniform(key, subpath, vertex, dim + 1),
        )
    }
}

/// The counter-based hash (`luch_kernels::rng`): the key is hash_prefix(seed, pixel, sample);
/// camera numbers are hash(key, vertex, dim) (the path tracer's, with the independent
/// sequence), light numbers hash(key, LIGHT_WORD, vertex, dim).
#[derive(Clone, Copy, Debug, Default)]
pub struct HashStream;

impl SampleStream for HashStream {
    #[inline]
    fn uniform(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> Vf {
        let k = if subpath == SUB_LIGHT {
            hash_step_lanes(key.key, Vu::splat(LIGHT_WORD))
        } else {
            key.key
        };
        uniform_dim_lanes(hash_step_lanes(k, vertex), dim)
    }
}

/// Owen-scrambled Sobol numbers (`luch_kernels::sobol`, the path tracer's padded sequence):
/// `StreamKey::key` is `luch_kernels::sobol::pixel_key(seed, pixel)` and `StreamKey::index` the
/// sample's index in its pixel; each (subpath, vertex, dimension) has its own scrambled
/// sequence over that index, and the pairs [`SampleStream::uniform2`] asks for are
/// (0, 2)-sequence points, so a pixel's film positions, lens points, light and BSDF samples of
/// every vertex are stratified over its samples. Every number is a pure function of (seed,
/// pixel, sample, subpath, vertex, dim): images stay bit-identical for any thread count, tile
/// or wave size.
#[derive(Clone, Copy, Debug, Default)]
pub struct SobolStream;

impl SobolStream {
    /// The dimension key of each lane.
    #[inline]
    fn dimension_key(key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> Vu {
        let mut h = key.key;
        if subpath == SUB_LIGHT {
            h = hash_step_lanes(h, Vu::splat(LIGHT_WORD));
        }
        hash_step_lanes(hash_step_lanes(h, vertex), Vu::splat(dim))
    }
}

impl SampleStream for SobolStream {
    #[inline]
    fn uniform(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> Vf {
        let h = Self::dimension_key(key, subpath, vertex, dim);
        unit_from_bits(sobol_1d_bits_lanes(key.index, h))
    }

    #[inline]
    fn uniform2(&self, key: StreamKey, subpath: u32, vertex: Vu, dim: u32) -> (Vf, Vf) {
        let h = Self::dimension_key(key, subpath, vertex, dim);
        let (x, y) = sobol_pair_bits_lanes(key.index, h);
        (unit_from_bits(x), unit_from_bits(y))
    }
}

/// `Vertex::kind`.
pub const KIND_CAMERA: u8 = 0;
pub const KIND_LIGHT: u8 = 1;
pub const KIND_SURFACE: u8 = 2;

/// One stored subpath vertex (pbrt-v4's `Vertex`, flattened).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vertex {
    pub p: [f32; 3],
    /// Geometric normal turned to the arriving ray's side (as `facing`), the emitting side's
    /// normal on a light, the view direction on the camera.
    pub ng: [f32; 3],
    /// Shading normal (same side) and tangent of the shading frame (bitangent ns × t1).
    pub ns: [f32; 3],
    pub t1: [f32; 3],
    /// Spawn origins on the front and the back of `ng`.
    pub po: [f32; 3],
    pub pb: [f32; 3],
    /// Unit direction to the previous vertex of the subpath.
    pub wprev: [f32; 3],
    /// Throughput of the subpath up to (excluding) this vertex's scattering.
    pub beta: [f32; 3],
    /// Emitted radiance towards `wprev` (camera vertices on emitters).
    pub le: [f32; 3],
    pub uv: [f32; 2],
    /// Area pdfs of generating this vertex from its subpath's side and from the other side.
    pub pdf_fwd: f32,
    pub pdf_rev: f32,
    /// Material row (blends resolved).
    pub material: u32,
    /// Light row (light vertices; surface vertices on a light's primitive), else NO_LIGHT.
    pub light: u32,
    pub kind: u8,
    /// Delta BSDF (no connection).
    pub delta: bool,
    /// A point or spot light (light vertex 0).
    pub delta_light: bool,
    /// Transmissive BSDF (both sides of ng).
    pub transmits: bool,
}

/// Per subpath, across levels.
#[derive(Clone, Copy, Debug, Default)]
pub struct SubpathState {
    pub beta: [f32; 3],
    /// Solid-angle pdf of the ray in flight (0: sampled by a delta BSDF).
    pub pdf_dir: f32,
    /// The sample's stream key and its index in its pixel (`StreamKey`).
    pub key: u32,
    pub index: u32,
    /// Vertices stored so far.
    pub nv: u32,
    /// Camera: η² across refractions (Russian roulette, as the path tracer). Light: the
    /// throughput's max after emission (Russian roulette on its change).
    pub rr_ref: f32,
}

/// The stored vertices of a wave's subpaths: vertex k of subpath p is
/// `verts[chain[p * stride + k]]`, `k < state[p].nv`.
#[derive(Default)]
pub struct Subpaths {
    pub state: Vec<SubpathState>,
    pub verts: Vec<Vertex>,
    pub chain: Vec<u32>,
    pub stride: usize,
}

impl Subpaths {
    pub fn reset(&mut self, n: usize, stride: usize) {
        self.state.clear();
        self.state.resize(n, SubpathState::default());
        self.verts.clear();
        self.stride = stride;
        if self.chain.len() < n * stride {
            self.chain.resize(n * stride, 0);
        }
    }

    fn push(&mut self, p: usize, v: Vertex) {
        let k = self.state[p].nv as usize;
        self.chain[p * self.stride + k] = self.verts.len() as u32;
        self.verts.push(v);
        self.state[p].nv += 1;
    }

    #[inline]
    pub fn vertex(&self, p: usize, k: usize) -> &Vertex {
        &self.verts[self.chain[p * self.stride + k] as usize]
    }

    #[inline]
    pub fn len(&self, p: usize) -> usize {
        self.state[p].nv as usize
    }

    fn vertex_mut(&mut self, p: usize, k: usize) -> &mut Vertex {
        let i = self.chain[p * self.stride + k] as usize;
        &mut self.verts[i]
    }
}

pub(crate) fn arr(v: &V3, i: usize) -> [f32; 3] {
    [v.x.as_array()[i], v.y.as_array()[i], v.z.as_array()[i]]
}

pub(crate) fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

pub(crate) fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// The camera's constants for ray generation and projection.
#[derive(Clone, Copy, Debug)]
pub struct CameraFrame {
    pub camera: Camera,
    pub width: u32,
    pub height: u32,
    /// Image-plane area at distance 1 (the whole film).
    pub area: f32,
}

impl CameraFrame {
    pub fn new(camera: Camera, width: u32, height: u32) -> Self {
        let t = camera.tan_half_fov;
        let aspect = width as f32 / height as f32;
        Self {
            camera,
            width,
            height,
            area: 4.0 * aspect * t * t,
        }
    }

    /// The solid-angle pdf of a camera ray leaving along unit `d`: 1/(A cos³θ).
    pub fn pdf_dir(&self, d: [f32; 3]) -> f32 {
        let c = dot(d, self.camera.forward);
        if c <= 0.0 {
            return 0.0;
        }
        1.0 / (self.area * c * c * c)
    }

    /// Where a ray from lens point `o` to world point `p` lands on the film (raster x, y,
    /// from the top-left corner), with the unit direction and the distance; None outside
    /// the film, behind the camera or outside the clip range.
    pub fn project(&self, o: [f32; 3], p: [f32; 3]) -> Option<(f32, f32, [f32; 3], f32)> {
        let c = &self.camera;
        let w = sub(p, o);
        let along = dot(w, c.forward);
        if !(along > 0.0) || along < c.near || along > c.far {
            return None;
        }
        // The point on the plane of focus the ray from o passes through, seen from the eye.
        let focus = if c.lens_radius > 0.0 {
            c.focus_distance
        } else {
            1.0
        };
        let k = focus / along;
        let f = [o[0] + w[0] * k, o[1] + w[1] * k, o[2] + w[2] * k];
        let d = sub(f, c.eye);
        let dz = dot(d, c.forward);
        if !(dz > 0.0) {
            return None;
        }
        let x = dot(d, c.right) / dz;
        let y = dot(d, c.up) / dz;
        let t = c.tan_half_fov;
        let aspect = self.width as f32 / self.height as f32;
        let rx = (x + aspect * t) * self.width as f32 / (2.0 * aspect * t);
        let ry = (t - y) * self.height as f32 / (2.0 * t);
        if !(rx >= 0.0 && rx < self.width as f32 && ry >= 0.0 && ry < self.height as f32) {
            return None;
        }
        let dist = dot(w, w).sqrt();
        Some((rx, ry, w.map(|x| x / dist), dist))
    }
}

/// The camera rays of subpaths `0..n` (film pixel column `px`, row `py`; box filter, uniform
/// in the pixel) and their vertex 0; `sp.state[p].key` must be set.
pub fn camera_rays(
    cam: &CameraFrame,
    stream: &dyn SampleStream,
    px: &[f32],
    py: &[f32],
    sp: &mut Subpaths,
    rays: &mut RayQueue,
) {
    let n = px.len();
    rays.set_len(n);
    let camera = &cam.camera;
    let (width, height) = (cam.width, cam.height);
    let t = camera.tan_half_fov;
    let aspect = width as f32 / height as f32;
    let sx = Vf::splat(2.0 * aspect * t / width as f32);
    let sy = Vf::splat(2.0 * t / height as f32);
    let (ax, ay) = (Vf::splat(aspect * t), Vf::splat(t));
    let f = V3::splat(camera.forward);
    let r = V3::splat(camera.right);
    let u = V3::splat(camera.up);
    let eye = V3::splat(camera.eye);
    let lens = camera.lens_radius > 0.0;
    let focus = Vf::splat(camera.focus_distance);
    let one = Vf::splat(1.0);
    let zero = Vu::splat(0);
    for base in (0..n).step_by(LANES) {
        let m = (n - base).min(LANES);
        let (mut key, mut index) = ([0u32; LANES], [0u32; LANES]);
        let (mut fx, mut fy) = ([0.0f32; LANES], [0.0f32; LANES]);
        for i in 0..m {
            key[i] = sp.state[base + i].key;
            index[i] = sp.state[base + i].index;
            fx[i] = px[base + i];
            fy[i] = py[base + i];
        }
        let key = StreamKey {
            key: Vu::new(key),
            index: Vu::new(index),
        };
        let (jx, jy) = stream.uniform2(key, SUB_CAMERA, zero, DIM_FILM_X);
        let x = (Vf::new(fx) + jx).mul_add(sx, -ax);
        let y = ay - (Vf::new(fy) + jy) * sy;
        let d = r.mul_add(x, u.mul_add(y, f));
        let (o, d) = if lens {
            let (lu, lv) = stream.uniform2(key, SUB_CAMERA, zero, DIM_LENS_U);
            let (lx, ly) = lens_point(lu, lv, camera.lens_radius);
            let o = r.mul_add(lx, u.mul_add(ly, eye));
            let target = d.mul_add(focus, eye);
            (o, target - o)
        } else {
            (eye, d)
        };
        let d = d * (one / d.length_squared().sqrt());
        let c = d.dot(f);
        let (tmin, tmax) = (
            Vf::splat(camera.near) / c,
            if camera.far < f32::INFINITY {
                Vf::splat(camera.far) / c
            } else {
                Vf::splat(f32::INFINITY)
            },
        );
        rays.store_lanes(
            base,
            &o,
            &d,
            tmin,
            tmax,
            lane_index() + Vu::splat(base as u32),
        );
        for i in 0..m {
            let (oi, di) = (arr(&o, i), arr(&d, i));
            let p = base + i;
            sp.push(
                p,
                Vertex {
                    p: oi,
                    ng: camera.forward,
                    ns: camera.forward,
                    po: oi,
                    pb: oi,
                    beta: [1.0; 3],
                    pdf_fwd: 1.0,
                    light: crate::scene::compiled::NO_LIGHT,
                    kind: KIND_CAMERA,
                    ..Vertex::default()
                },
            );
            let st = &mut sp.state[p];
            st.beta = [1.0; 3];
            st.pdf_dir = cam.pdf_dir(di);
            st.rr_ref = 1.0;
        }
    }
    rays.set_len(n);
}

/// The light's emitted radiance from a light vertex towards unit `w` (intensity for point
/// and spot lights), the |cos| at the light (1 for point lights) and the solid-angle pdf of
/// emitting along `w`.
pub fn light_emission(tables: &ShadeTables, v: &Vertex, w: [f32; 3]) -> ([f32; 3], f32, f32) {
    let l = &tables.lights[v.light as usize];
    if l.kind == LIGHT_POINT || l.kind == LIGHT_SPOT {
        let mut fall = 1.0;
        if l.kind == LIGHT_SPOT {
            let local = V3::splat([dot(l.u, w), dot(l.v, w), dot(l.n, w)]);
            let cone = SpotCone {
                cos_cutoff: Vf::splat(l.cone[0]),
                cos_beam: Vf::splat(l.cone[1]),
                cutoff: Vf::splat(l.cone[2]),
                inv_transition: Vf::splat(l.cone[3]),
            };
            fall = spot_falloff(&local, &cone).as_array()[0];
        }
        return (
            l.le.map(|x| x * fall),
            1.0,
            1.0 / (4.0 * std::f32::consts::PI),
        );
    }
    let c = dot(v.ng, w);
    let two = l.two_sided != 0;
    if !(two || c > 0.0) {
        return ([0.0; 3], 0.0, 0.0);
    }
    let c = c.abs();
    let side = if two { 0.5 } else { 1.0 };
    (l.le, c, side * c * std::f32::consts::FRAC_1_PI)
}

/// The emission of an emitting surface vertex (a camera subpath's hit on light `v.light`)
/// towards unit `w`, as [`light_emission`] sees it: (pdf of the point, solid-angle pdf of
/// the direction), the point's pdf with the pick probability.
pub fn emitter_pdfs(tables: &ShadeTables, v: &Vertex, w: [f32; 3]) -> (f32, f32) {
    let l = &tables.lights[v.light as usize];
    let side = if l.two_sided != 0 { 0.5 } else { 1.0 };
    (
        l.pick * l.inv_area,
        side * dot(v.ng, w).abs() * std::f32::consts::FRAC_1_PI,
    )
}

/// The first rays of light subpaths `0..n` (`sp.state[p].key` set) and their vertex 0.
pub fn emit_light(
    tables: &ShadeTables,
    stream: &dyn SampleStream,
    n: usize,
    sp: &mut Subpaths,
    rays: &mut RayQueue,
) {
    rays.set_len(n);
    let f = tables.features;
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let pi = Vf::splat(std::f32::consts::PI);
    let z = Vu::splat(0);
    let _nl_count = tables.lights.len();
    for base in (0..n).step_by(LANES) {
        let mm = (n - base).min(LANES);
        let m = mask_f(lane_index().simd_lt(Vu::splat(mm as u32)));
        let (mut key, mut index) = ([0u32; LANES], [0u32; LANES]);
        for i in 0..mm {
            key[i] = sp.state[base + i].key;
            index[i] = sp.state[base + i].index;
        }
        let key = StreamKey {
            key: Vu::new(key),
            index: Vu::new(index),
        };
        let upick = stream.uniform(key, SUB_LIGHT, z, DIM_EMIT_PICK);
        let mut idx = [0u32; LANES];
        for (i, &u) in upick.as_array().iter().enumerate() {
            idx[i] = light_index(tables, u);
        }
        let l = gather_lights(&tables.lights, Vu::new(idx), m);
        let (u1, u2) = stream.uniform2(key, SUB_LIGHT, z, DIM_EMIT_U);
        let us = stream.uniform(key, SUB_LIGHT, z, DIM_EMIT_SIDE);
        let (d1, d2) = stream.uniform2(key, SUB_LIGHT, z, DIM_EMIT_DU);
        let e = sample_emission(&f, &l, m, u1, u2, us, d1, d2);
        let (q, nl, dir, o) = (e.q, e.nl, e.dir, e.origin);
        let sides = l.two_sided.select(Vf::splat(0.5), one);
        // Area lights: β₁ = Le cos / (pick · (1/A) · sides · cos/π).
        let mut pdf_dir = sides * e.cos_l / pi;
        let mut pdf_pos = l.inv_area;
        let mut beta = l.le * (pi / (sides * l.pick * l.inv_area));
        let mut valid = e.valid;
        let point = e.point;
        let ob = V3::select(point, l.p, offset_ray_origin(q, -nl));
        if (f.point_lights || f.spot_lights) && point.to_bitmask() != 0 {
            pdf_dir = point.select(Vf::splat(0.25 / std::f32::consts::PI), pdf_dir);
            pdf_pos = point.select(one, pdf_pos);
            beta = V3::select(
                point,
                l.le * (Vf::splat(4.0 * std::f32::consts::PI) * e.fall / l.pick),
                beta,
            );
        }
        valid &= vmax3(beta).simd_gt(zero);
        rays.store_spawned(base, &o, &dir, valid, lane_index() + Vu::splat(base as u32));
        let vb = valid.to_bitmask();
        let point_b = point.to_bitmask();
        for i in 0..mm {
            if vb & (1 << i) == 0 {
                continue;
            }
            let p = base + i;
            let pick = l.pick.as_array()[i];
            let pp = pdf_pos.as_array()[i];
            let nli = arr(&nl, i);
            sp.push(
                p,
                Vertex {
                    p: arr(&q, i),
                    ng: nli,
                    ns: nli,
                    po: arr(&o, i),
                    pb: arr(&ob, i),
                    beta: [1.0 / (pick * pp); 3],
                    pdf_fwd: pick * pp,
                    light: idx[i],
                    kind: KIND_LIGHT,
                    delta_light: point_b & (1 << i) != 0,
                    ..Vertex::default()
                },
            );
            let st = &mut sp.state[p];
            st.beta = arr(&beta, i);
            st.pdf_dir = pdf_dir.as_array()[i];
            st.rr_ref = st.beta.iter().fold(0.0f32, |a, &b| a.max(b));
        }
    }
    rays.set_len(n);
}

/// The largest f32 below 1: a lobe number that refracts at every Fresnel reflectance < 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

/// Settings of [`shade_level`].
#[derive(Clone, Copy, Debug)]
pub struct LevelParams {
    pub offset: SpawnOffset,
    /// Importance transport (light subpaths).
    pub light: bool,
    /// A subpath stores at most this many vertices (vertex 0 included).
    pub max_vertices: u32,
    /// Russian roulette from this vertex number on (the path tracer's rr_depth).
    pub rr_depth: u32,
    /// Camera subpaths: when > 0, the number of sample lanes, and a sample lane p whose
    /// first hit (vertex 1) is a smooth dielectric seen from outside is split there: it
    /// continues by refraction weighted (1 − F), and lane p + split_lanes (empty until then)
    /// gets a copy of vertices 0 and 1 and continues by reflection weighted F, instead of one
    /// lobe picked with probability F. Both are complete camera subpaths of the same sample.
    /// What it is for: light seen in glass (camera → glass → lamp), which only s = 0 reaches,
    /// is found by every camera sample that meets the glass instead of by the fraction F of
    /// them. It changes no MIS weight: no connection can end at vertex 1 (delta) or join it to
    /// the camera, so every strategy of such a path shares vertices 0..2 on the camera side.
    pub split_lanes: u32,
}

/// Shade one level: ray row i (subpath `rays.path[i]`) and its hit become the subpath's next
/// vertex, and its continuation is row i of `next` (path NO_PATH when it ends).
#[allow(clippy::too_many_arguments)]
pub fn shade_level(
    tables: &ShadeTables,
    lp: &LevelParams,
    stream: &dyn SampleStream,
    rays: &RayQueue,
    hits: &HitQueue,
    sp: &mut Subpaths,
    next: &mut RayQueue,
    counts: &mut ShadeCounts,
) {
    let n = rays.len();
    next.set_len(n);
    let f = tables.features;
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let no_path = Vu::splat(NO_PATH);
    let have_prims = !tables.prims.is_empty();
    let sub_word = if lp.light { SUB_LIGHT } else { SUB_CAMERA };
    // The split lanes' reflected rays (origin, direction, lane), appended after the n rows.
    let mut reflected: Vec<([f32; 3], [f32; 3], u32)> = Vec::new();
    for base in (0..n).step_by(LANES) {
        let slot = load_u(&rays.path[base..]);
        let active = mask_f(slot.simd_ne(no_path))
            & mask_f(lane_index().simd_lt(Vu::splat((n - base) as u32)));
        let prim = load_u(&hits.prim[base..]);
        let hit = active & mask_f(prim.simd_ne(Vu::splat(NO_HIT)));
        if !have_prims || hit.to_bitmask() == 0 {
            store_u(&mut next.path[base..], no_path);
            continue;
        }
        let sl = slot.as_array();
        let hb = hit.to_bitmask();
        let (mut key, mut index) = ([0u32; LANES], [0u32; LANES]);
        let (mut nv, mut rr) = ([0u32; LANES], [1.0f32; LANES]);
        let mut tb = [[0.0f32; LANES]; 3];
        for i in 0..LANES {
            if hb & (1 << i) != 0 {
                let st = &sp.state[sl[i] as usize];
                key[i] = st.key;
                index[i] = st.index;
                nv[i] = st.nv;
                rr[i] = st.rr_ref;
                for c in 0..3 {
                    tb[c][i] = st.beta[c];
                }
            }
        }
        let key = StreamKey {
            key: Vu::new(key),
            index: Vu::new(index),
        };
        let bounce = Vu::new(nv);
        let thr = V3::new(Vf::new(tb[0]), Vf::new(tb[1]), Vf::new(tb[2]));
        let RayLanes { o, d, .. } = rays.lanes(base);
        let t = hit.select(load(&hits.t[base..]), zero);
        let s = surfaces(tables, lp.offset, prim, hit, &o, &d, t, hits, base, counts);
        let (mat, material) = resolve_materials(
            tables,
            &s,
            hit,
            || stream.uniform(key, sub_word, bounce, DIM_BLEND),
            counts,
        );
        let Facing {
            front,
            ng,
            ns,
            surface,
            ..
        } = facing(&mat, &f, &s, &d, hit);
        let emissive = if !lp.light && f.emission {
            (front | (hit & mat.emits_back)) & vmax3(mat.emission).simd_gt(zero)
        } else {
            hit & !hit
        };
        let store_v = hit & (surface | emissive);
        let mut cont = surface & !mat.is(MAT_BLACK, hit);
        cont &= mask_f(bounce.simd_lt(Vu::splat(lp.max_vertices - 1)));
        let (mut t1, mut t2) = onb(&ns);
        if s.has_tangent.to_bitmask() != 0 {
            let tt = s.tangent - ns * s.tangent.dot(ns);
            let tt = tt * (one / tt.length_squared().sqrt());
            t1 = V3::select(s.has_tangent, tt, t1);
            t2 = V3::select(s.has_tangent, ns.cross(tt), t2);
        }
        let wo_w = -d;
        let wo = V3::new(wo_w.dot(t1), wo_w.dot(t2), wo_w.dot(ns));
        let po_front = spawn_origin(&s, ng, &ng);
        let po_back = spawn_origin(&s, ng, &-ng);
        let delta = mat.delta(&f, hit);
        let transmits = mat.transmits(&f, hit);
        let (bu, bv) = stream.uniform2(key, sub_word, bounce, DIM_BSDF_U);
        let mut u = [stream.uniform(key, sub_word, bounce, DIM_BSDF_LOBE), bu, bv];
        // The first hit's split (`LevelParams::split_lanes`): the lanes that split take the
        // refraction (u above every F < 1 refracts) and remember F.
        let mut split = hit & !hit;
        let mut fresnel = zero;
        if lp.split_lanes > 0 && f.dielectric {
            split = cont
                & delta
                & mat.is(MAT_DIELECTRIC, hit)
                & mask_f(bounce.simd_eq(Vu::splat(1)))
                & mask_f(slot.simd_lt(Vu::splat(lp.split_lanes)))
                & wo.z.simd_gt(zero);
            if split.to_bitmask() != 0 {
                fresnel = fresnel_dielectric(wo.z, mat.s);
                split &= fresnel.simd_lt(Vf::splat(ONE_BELOW));
                u[0] = split.select(Vf::splat(ONE_BELOW), u[0]);
            }
        }
        let bs = materials::sample(&f, &mat, &tables.rough_transmittance, &wo, u, cont);
        let wi_w = local_to_world(&bs.wi, &t1, &t2, &ns);
        let side = ng.dot(wi_w) * ng.dot(wo_w);
        let mut alive = cont
            & bs.valid
            & bs.transmitted
                .select(side.simd_lt(zero), side.simd_gt(zero));
        // The reverse direction's pdf (and, in importance mode, the adjoint BSDF value).
        let smooth = alive & !delta;
        let (fr, pr) = materials::eval(&f, &mat, &tables.rough_transmittance, &bs.wi, &wo, smooth);
        let mut w = bs.weight;
        if lp.light {
            // Adjoint: f(wi, wo)·|wi·ng| / (|wo·ng|·pdf) (Veach's shading-normal correction).
            let cos_ng_o = wo_w.dot(ng).abs();
            let cos_ng_i = wi_w.dot(ng).abs();
            let w_smooth = fr * (cos_ng_i / (cos_ng_o * bs.pdf));
            // Delta lobes: the radiance-mode weight without 1/η², times the same correction.
            let mut wd = bs.weight;
            if f.transmission() {
                let e2 = (alive & bs.transmitted & mat.is(MAT_DIELECTRIC, alive))
                    .select(bs.eta * bs.eta, one);
                wd = wd * e2;
            }
            let corr = (wo.z.abs() * cos_ng_i) / (cos_ng_o * bs.wi.z.abs());
            let corr =
                (corr.simd_gt(zero) & corr.simd_lt(Vf::splat(f32::INFINITY))).select(corr, zero);
            w = V3::select(delta, wd * corr, w_smooth);
        }
        let split_b = split.to_bitmask();
        // The split lanes' reflection: direction, and throughput F·β (no roulette here).
        let (mut refl_w, mut thr_refl) = (wi_w, thr);
        let mut refl_ok = 0u32;
        if split_b != 0 {
            w = V3::select(split, w * (one - fresnel), w);
            refl_w = local_to_world(&V3::new(-wo.x, -wo.y, wo.z), &t1, &t2, &ns);
            thr_refl = thr * fresnel;
            let big = vmax3(thr_refl);
            let ok = split
                & (ng.dot(refl_w) * ng.dot(wo_w)).simd_gt(zero)
                & big.simd_gt(zero)
                & big.simd_lt(Vf::splat(f32::INFINITY));
            refl_ok = ok.to_bitmask();
        }
        let mut thr_new = vmul(thr, w);
        let rr_ref = Vf::new(rr);
        let mut eta_ref = rr_ref;
        if !lp.light && f.transmission() {
            eta_ref = (alive & bs.transmitted).select(rr_ref * bs.eta * bs.eta, rr_ref);
        }
        let rr_on = mask_f(bounce.simd_ge(Vu::splat(lp.rr_depth)));
        if (rr_on & alive).to_bitmask() != 0 {
            let q = if lp.light {
                (vmax3(thr_new) / rr_ref).min(Vf::splat(0.95))
            } else {
                (vmax3(thr_new) * eta_ref).min(Vf::splat(0.95))
            };
            let u5 = stream.uniform(key, sub_word, bounce, DIM_RR);
            alive &= !rr_on | u5.simd_lt(q);
            thr_new = thr_new * rr_on.select(one / q, one);
        }
        let big = vmax3(thr_new);
        alive &= big.simd_gt(zero) & big.simd_lt(Vf::splat(f32::INFINITY));
        let backside = alive & ng.dot(wi_w).simd_lt(zero);
        let po = V3::select(backside, po_back, po_front);
        next.store_spawned(base, &po, &wi_w, alive, slot);
        // Scalar: the vertex records and the subpaths' states.
        let (sb, ab, db, tb2, smb) = (
            store_v.to_bitmask(),
            alive.to_bitmask(),
            delta.to_bitmask(),
            transmits.to_bitmask(),
            smooth.to_bitmask(),
        );
        let emb = emissive.to_bitmask();
        let (mt, lt) = (material.as_array(), s.light.as_array());
        let (uu, vv) = (s.uv.0.as_array(), s.uv.1.as_array());
        let (pdf_s, pr_a) = (bs.pdf.as_array(), pr.as_array());
        let eta_a = eta_ref.as_array();
        for i in 0..LANES {
            if sb & (1 << i) == 0 {
                continue;
            }
            let p = sl[i] as usize;
            let k = sp.state[p].nv as usize;
            let pi = arr(&s.p, i);
            let ngi = arr(&ng, i);
            let (prev_p, prev_ng, prev_surface) = {
                let pv = sp.vertex(p, k - 1);
                (pv.p, pv.ng, pv.kind != KIND_CAMERA && !pv.delta_light)
            };
            let dv = sub(prev_p, pi);
            let d2 = dot(dv, dv);
            let wprev = arr(&wo_w, i);
            let pdf_fwd = sp.state[p].pdf_dir * dot(ngi, wprev).abs() / d2;
            let v = Vertex {
                p: pi,
                ng: ngi,
                ns: arr(&ns, i),
                t1: arr(&t1, i),
                po: arr(&po_front, i),
                pb: arr(&po_back, i),
                wprev,
                beta: sp.state[p].beta,
                le: if emb & (1 << i) != 0 {
                    arr(&mat.emission, i)
                } else {
                    [0.0; 3]
                },
                uv: [uu[i], vv[i]],
                pdf_fwd,
                pdf_rev: 0.0,
                material: mt[i],
                light: lt[i],
                kind: KIND_SURFACE,
                delta: db & (1 << i) != 0,
                delta_light: false,
                transmits: tb2 & (1 << i) != 0,
            };
            sp.push(p, v);
            if refl_ok & (1 << i) != 0 {
                // The reflected half of the split, in its own lane: the same vertices 0
                // and 1 (vertex 1 is delta, so vertex 0's pdfRev is not updated below).
                let q = p + lp.split_lanes as usize;
                let v0 = *sp.vertex(p, 0);
                sp.push(q, v0);
                sp.push(q, v);
                let (key, index) = (sp.state[p].key, sp.state[p].index);
                let st = &mut sp.state[q];
                st.key = key;
                st.index = index;
                st.beta = arr(&thr_refl, i);
                st.pdf_dir = 0.0;
                st.rr_ref = rr[i];
                reflected.push((arr(&po_front, i), arr(&refl_w, i), q as u32));
            }
            if ab & (1 << i) != 0 {
                // pdfRev of the previous vertex: this vertex sampling wo given wi.
                if smb & (1 << i) != 0 {
                    let c = if prev_surface {
                        dot(prev_ng, wprev).abs()
                    } else {
                        1.0
                    };
                    sp.vertex_mut(p, k - 1).pdf_rev = pr_a[i] * c / d2;
                }
                let st = &mut sp.state[p];
                st.beta = arr(&thr_new, i);
                st.pdf_dir = if db & (1 << i) != 0 { 0.0 } else { pdf_s[i] };
                if !lp.light {
                    st.rr_ref = eta_a[i];
                }
            }
        }
    }
    next.set_len(n);
    for &(o, d, q) in &reflected {
        next.push(o, d, 0.0, f32::INFINITY, q);
    }
}

/// A BSDF evaluation request: a vertex's material and frame, world directions wo, wi.
#[derive(Clone, Copy, Debug, Default)]
pub struct EvalReq {
    pub ns: [f32; 3],
    pub t1: [f32; 3],
    pub uv: [f32; 2],
    pub material: u32,
    pub wo: [f32; 3],
    pub wi: [f32; 3],
}

/// f(wo, wi)·|cos θi|, the pdf of wi given wo and the reverse pdf (of wo given wi) for each
/// request (zero for delta BSDFs): a connection needs both pdfs at each of its vertices, and
/// one request gathers the vertex's material and frame once for both.
pub fn eval_batch(tables: &ShadeTables, reqs: &[EvalReq], out: &mut Vec<([f32; 3], f32, f32)>) {
    let f = tables.features;
    out.clear();
    for chunk in reqs.chunks(LANES) {
        let k = chunk.len();
        let m = mask_f(lane_index().simd_lt(Vu::splat(k as u32)));
        let mut g = [[[0.0f32; LANES]; 3]; 4];
        let mut uv = [[0.0f32; LANES]; 2];
        let mut mat = [0u32; LANES];
        for (i, r) in chunk.iter().enumerate() {
            for a in 0..3 {
                g[0][a][i] = r.ns[a];
                g[1][a][i] = r.t1[a];
                g[2][a][i] = r.wo[a];
                g[3][a][i] = r.wi[a];
            }
            uv[0][i] = r.uv[0];
            uv[1][i] = r.uv[1];
            mat[i] = r.material;
        }
        let v = |j: usize| V3::new(Vf::new(g[j][0]), Vf::new(g[j][1]), Vf::new(g[j][2]));
        let (ns, t1, wo_w, wi_w) = (v(0), v(1), v(2), v(3));
        let t2 = ns.cross(t1);
        let wo = V3::new(wo_w.dot(t1), wo_w.dot(t2), wo_w.dot(ns));
        let wi = V3::new(wi_w.dot(t1), wi_w.dot(t2), wi_w.dot(ns));
        let material = Vu::new(mat);
        let mut mats = gather_materials(&tables.materials, material, m);
        if f.textured {
            materials::apply_textures(
                &mut mats,
                &tables.materials,
                material,
                &tables.textures,
                &tables.images,
                (Vf::new(uv[0]), Vf::new(uv[1])),
                m,
                None,
            );
        }
        let (fc, pdf) = materials::eval(&f, &mats, &tables.rough_transmittance, &wo, &wi, m);
        let (_, pdf_rev) = materials::eval(&f, &mats, &tables.rough_transmittance, &wi, &wo, m);
        for i in 0..k {
            out.push((arr(&fc, i), pdf.as_array()[i], pdf_rev.as_array()[i]));
        }
    }
}

/// One s = 1 light sample seen from a camera vertex.
#[derive(Clone, Copy, Debug, Default)]
pub struct LightPick {
    /// The light point, its shadow-ray end (offset off the light) and its emitting normal.
    pub q: [f32; 3],
    pub qo: [f32; 3],
    pub nl: [f32; 3],
    /// Unit direction from the vertex, radiance arriving (I/d² for point lights), the
    /// sample's solid-angle pdf with the pick.
    pub wi: [f32; 3],
    pub li: [f32; 3],
    pub pdf: f32,
    /// The light's pick probability × position pdf (emission sampling's, for the weights),
    /// and the solid-angle pdf of emitting towards the vertex.
    pub pdf_pos: f32,
    pub pdf_emit_dir: f32,
    pub delta: bool,
    pub valid: bool,
}

/// A light sample request: from point `p`, for the sample of stream key (`key`, `index`), at
/// camera vertex `vertex`.
pub type LightRequest = ([f32; 3], (u32, u32), u32);

/// Light samples for `reqs`, in order.
pub fn sample_lights_batch(
    tables: &ShadeTables,
    offset: SpawnOffset,
    stream: &dyn SampleStream,
    reqs: &[LightRequest],
    out: &mut Vec<LightPick>,
) {
    out.clear();
    let f = tables.features;
    let zero = Vf::splat(0.0);
    for chunk in reqs.chunks(LANES) {
        let k = chunk.len();
        let m = mask_f(lane_index().simd_lt(Vu::splat(k as u32)));
        let mut pp = [[0.0f32; LANES]; 3];
        let (mut key, mut index, mut vx) = ([0u32; LANES], [0u32; LANES], [0u32; LANES]);
        for (i, r) in chunk.iter().enumerate() {
            for a in 0..3 {
                pp[a][i] = r.0[a];
            }
            (key[i], index[i]) = r.1;
            vx[i] = r.2;
        }
        let p = V3::new(Vf::new(pp[0]), Vf::new(pp[1]), Vf::new(pp[2]));
        let key = StreamKey {
            key: Vu::new(key),
            index: Vu::new(index),
        };
        let vx = Vu::new(vx);
        let u0 = stream.uniform(key, SUB_CAMERA, vx, DIM_LIGHT_PICK);
        let (u1, u2) = stream.uniform2(key, SUB_CAMERA, vx, DIM_LIGHT_U);
        let l = pick_lights(tables, u0);
        let ls = sample_lights(tables, &l, &p, u1, u2, m);
        let qo = if offset == SpawnOffset::ErrorBound {
            let (q, eq) = light_point_with_error(&f, &l, &ls, m);
            offset_origin(&q, &eq, &ls.nl, &-ls.wi)
        } else {
            let nq = V3::select(ls.nl.dot(ls.wi).simd_gt(zero), -ls.nl, ls.nl);
            offset_ray_origin(ls.q, nq)
        };
        let qo = V3::select(ls.far, ls.q, qo);
        let sides = l.two_sided.select(Vf::splat(0.5), Vf::splat(1.0));
        let cos_l = ls.nl.dot(ls.wi).abs();
        let point = l.is(LIGHT_POINT) | l.is(LIGHT_SPOT);
        let pdf_pos = point.select(l.pick, l.pick * l.inv_area);
        let pdf_emit = point.select(
            Vf::splat(0.25 / std::f32::consts::PI),
            sides * cos_l * Vf::splat(std::f32::consts::FRAC_1_PI),
        );
        let (vb, db) = (ls.valid.to_bitmask(), ls.delta.to_bitmask());
        for i in 0..k {
            out.push(LightPick {
                q: arr(&ls.q, i),
                qo: arr(&qo, i),
                nl: arr(&ls.nl, i),
                wi: arr(&ls.wi, i),
                li: arr(&ls.li, i),
                pdf: ls.pdf.as_array()[i],
                pdf_pos: pdf_pos.as_array()[i],
                pdf_emit_dir: pdf_emit.as_array()[i],
                delta: db & (1 << i) != 0,
                valid: vb & (1 << i) != 0,
            });
        }
    }
}

/// A thin lens's point for light tracing from light vertex `vertex` of the sample of stream
/// key (`key`, `index`) (the eye for a pinhole).
pub fn lens_sample(
    cam: &CameraFrame,
    stream: &dyn SampleStream,
    (key, index): (u32, u32),
    vertex: u32,
) -> [f32; 3] {
    let c = &cam.camera;
    if c.lens_radius <= 0.0 {
        return c.eye;
    }
    let (k, v) = (StreamKey::splat(key, index), Vu::splat(vertex));
    let (lu, lv) = stream.uniform2(k, SUB_LIGHT, v, DIM_T1_LENS_U);
    let (lx, ly) = lens_point(lu, lv, c.lens_radius);
    let (lx, ly) = (lx.as_array()[0], ly.as_array()[0]);
    [0, 1, 2].map(|a| c.eye[a] + lx * c.right[a] + ly * c.up[a])
}
