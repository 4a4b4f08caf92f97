//! Watertight ray/triangle intersection: S. Woop, C. Benthin, I. Wald, "Watertight
//! Ray/Triangle Intersection", JCGT 2(1), 2013. Translate the vertices to the ray origin,
//! permute axes so the ray's largest direction component is z, shear so the ray becomes the
//! +z axis, then test the 2-D edge functions `U = Cx·By - Cy·Bx` (and V, W cyclically) of the
//! sheared vertices. Adjoining triangles compute bitwise the same (negated) edge function for
//! their shared edge, and a rounded `fl(a·b) - fl(c·d)` never has the wrong sign (rounding is
//! monotonic) — at worst it is 0, and then it is recomputed in f64, where the two products of
//! f32 values are exact and the subtraction is sign-exact. So no ray slips between triangles.
//!
//! Kernels: 1 ray × LANES triangles ([`wt_1xn`], the ray prepared once as [`WtRay1`]), LANES
//! rays × 1 triangle ([`wt_packet`]: every lane has its own axis permutation, done with
//! selects), and a scalar twin ([`wt_scalar`]); all bit-identical (same operations and order).
//!
//! Changes from the paper:
//! * Two-sided (as the paper's non-culling variant): the edge functions must not have mixed
//!   signs; backface hits count.
//! * The f64 fallback recomputes only the edge function that is exactly 0 (the others already
//!   have the exact sign), and if the f64 value is non-zero but below f32's range it keeps its
//!   sign as ±(smallest subnormal) instead of flushing to 0 (the paper's cast would).
//! * The t-range test is the paper's *simpler variant*: normalise first, then test
//!   `tmin < t < tmax` on the returned t, where the paper tests the unnormalised
//!   `T = U·Az + V·Bz + W·Cz` against `tmax·det` (sign-adjusted) to skip the division on
//!   misses. T scales with size³ and overflows f32 for scenes of size ~1e13 (underflows at
//!   ~1e-13), so here t = w·Az + u·Bz + v·Cz from the normalised barycentrics: a convex
//!   combination of the sheared z's, size-free and consistent with the t the kernel returns.
//! * Returned u, v are the weights of v1 and v2 (V/det and W/det in the paper's names).

use crate::lanes::{Ray1, RayLanes, V3};
use crate::simd::{Vb, Vf, LANES};
use crate::triangle::{fmadd1, sub1, TriHit};

/// One ray prepared once: axis permutation kx, ky, kz (kz = largest |d| component, swap kx,ky
/// if d[kz] < 0 to keep winding), shear Sx, Sy, Sz.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WtRay1 {
    pub o: [f32; 3],
    pub kx: usize,
    pub ky: usize,
    pub kz: usize,
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
    pub tmin: f32,
    pub tmax: f32,
}

impl WtRay1 {
    pub fn new(r: &Ray1) -> Self {
        let a = [r.d[0].abs(), r.d[1].abs(), r.d[2].abs()];
        // Ties go to the later axis; wt_packet's selects use the same rule.
        let kz = if a[2] >= a[0] && a[2] >= a[1] {
            2
        } else if a[1] >= a[0] {
            1
        } else {
            0
        };
        let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
        if r.d[kz] < 0.0 {
            core::mem::swap(&mut kx, &mut ky);
        }
        let dz = r.d[kz];
        Self {
            o: r.o,
            kx,
            ky,
            kz,
            sx: r.d[kx] / dz,
            sy: r.d[ky] / dz,
            sz: 1.0 / dz,
            tmin: r.tmin,
            tmax: r.tmax,
        }
    }
}

/// Watertight test, 1 ray × LANES triangles given by their vertices (SoA leaf block).
#[inline]
pub fn wt_1xn(ray: &WtRay1, v0: &V3, v1: &V3, v2: &V3, active: Vb) -> TriHit {
    let o = V3::splat(ray.o);
    let (sx, sy, sz) = (Vf::splat(ray.sx), Vf::splat(ray.sy), Vf::splat(ray.sz));
    let shear = |v: &V3| {
        let a = *v - o;
        let (ax, ay, az) = (a.axis(ray.kx), a.axis(ray.ky), a.axis(ray.kz));
        [ax - sx * az, ay - sy * az, sz * az]
    };
    wt_lanes(
        shear(v0),
        shear(v1),
        shear(v2),
        Vf::splat(ray.tmin),
        Vf::splat(ray.tmax),
        active,
    )
}

/// Watertight test, LANES rays × 1 triangle (each lane has its own permutation: handle it
/// with selects).
#[inline]
pub fn wt_packet(rays: &RayLanes, v0: [f32; 3], v1: [f32; 3], v2: [f32; 3], active: Vb) -> TriHit {
    let d = rays.d;
    let (ax, ay, az) = (d.x.abs(), d.y.abs(), d.z.abs());
    // kz per lane, as WtRay1::new: z on ties with either, then y over x.
    let mz = az.simd_ge(ax) & az.simd_ge(ay);
    let my = mz.select(Vf::splat(0.0), ay.simd_ge(ax));
    // (kx, ky, kz) before the swap: kz = 2 → (0, 1), kz = 1 → (2, 0), kz = 0 → (1, 2).
    let perm = |p: V3| {
        let pz = mz.select(p.z, my.select(p.y, p.x));
        let px = mz.select(p.x, my.select(p.z, p.y));
        let py = mz.select(p.y, my.select(p.x, p.z));
        (px, py, pz)
    };
    let (dx0, dy0, dz) = perm(d);
    let swap = dz.simd_lt(Vf::splat(0.0));
    let (dx, dy) = (swap.select(dy0, dx0), swap.select(dx0, dy0));
    let (sx, sy, sz) = (dx / dz, dy / dz, Vf::splat(1.0) / dz);
    let shear = |v: [f32; 3]| {
        let (px, py, az) = perm(V3::splat(v) - rays.o);
        let (ax, ay) = (swap.select(py, px), swap.select(px, py));
        [ax - sx * az, ay - sy * az, sz * az]
    };
    wt_lanes(
        shear(v0),
        shear(v1),
        shear(v2),
        rays.tmin,
        rays.tmax,
        active,
    )
}

/// The shared lane kernel, from sheared vertices `[x, y, Sz·z]` relative to the ray origin.
#[inline(always)]
fn wt_lanes(a: [Vf; 3], b: [Vf; 3], c: [Vf; 3], tmin: Vf, tmax: Vf, active: Vb) -> TriHit {
    let zero = Vf::splat(0.0);
    // Plain products and a plain subtraction (never fused): the shared edge of two triangles
    // must round the same way in both, with its sign flipped.
    let mut uu = c[0] * b[1] - c[1] * b[0];
    let mut vv = a[0] * c[1] - a[1] * c[0];
    let mut ww = b[0] * a[1] - b[1] * a[0];
    let zu = uu.simd_eq(zero) & active;
    let zv = vv.simd_eq(zero) & active;
    let zw = ww.simd_eq(zero) & active;
    if (zu | zv | zw).any() {
        edge_f64_lanes(&mut uu, zu, [c[0], c[1], b[0], b[1]]);
        edge_f64_lanes(&mut vv, zv, [a[0], a[1], c[0], c[1]]);
        edge_f64_lanes(&mut ww, zw, [b[0], b[1], a[0], a[1]]);
    }
    // Two-sided: all edge functions >= 0 or all <= 0 (NaN fails both).
    let pos = uu.simd_ge(zero) & vv.simd_ge(zero) & ww.simd_ge(zero);
    let neg = uu.simd_le(zero) & vv.simd_le(zero) & ww.simd_le(zero);
    let det = uu + vv + ww;
    let r = Vf::splat(1.0) / det;
    let (w, u, v) = (uu * r, vv * r, ww * r);
    let t = w.mul_add(a[2], u.mul_add(b[2], v * c[2]));
    let mask = active & (pos | neg) & det.simd_ne(zero) & t.simd_gt(tmin) & t.simd_lt(tmax);
    TriHit { mask, t, u, v }
}

/// Recompute `px·qy - py·qx` in f64 on the lanes of `m` (the cold path).
#[cold]
#[inline(never)]
fn edge_f64_lanes(e: &mut Vf, m: Vb, [px, py, qx, qy]: [Vf; 4]) {
    let bits = m.to_bitmask();
    if bits == 0 {
        return;
    }
    let mut out = *e.as_array();
    let (px, py, qx, qy) = (px.as_array(), py.as_array(), qx.as_array(), qy.as_array());
    for (i, o) in out.iter_mut().enumerate().take(LANES) {
        if (bits >> i) & 1 == 1 {
            *o = edge_f64(px[i], py[i], qx[i], qy[i]);
        }
    }
    *e = Vf::new(out);
}

/// `px·qy - py·qx` with exact f64 products and a sign-exact f64 subtraction, rounded to f32
/// keeping the sign (a non-zero value below f32's range becomes ±the smallest subnormal).
#[inline]
fn edge_f64(px: f32, py: f32, qx: f32, qy: f32) -> f32 {
    let x = px as f64 * qy as f64 - py as f64 * qx as f64;
    let f = x as f32;
    if f == 0.0 && x != 0.0 {
        f32::from_bits(1).copysign(x.signum() as f32)
    } else {
        f
    }
}

/// Scalar twin of [`wt_1xn`] / [`wt_packet`]: Some((t, u, v)).
pub fn wt_scalar(r: &Ray1, v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> Option<(f32, f32, f32)> {
    let ray = WtRay1::new(r);
    let shear = |v: [f32; 3]| {
        let a = sub1(v, ray.o);
        let (ax, ay, az) = (a[ray.kx], a[ray.ky], a[ray.kz]);
        [ax - ray.sx * az, ay - ray.sy * az, ray.sz * az]
    };
    let (a, b, c) = (shear(v0), shear(v1), shear(v2));
    let edge = |p: [f32; 3], q: [f32; 3]| {
        let e = p[0] * q[1] - p[1] * q[0];
        if e == 0.0 {
            edge_f64(p[0], p[1], q[0], q[1])
        } else {
            e
        }
    };
    let (uu, vv, ww) = (edge(c, b), edge(a, c), edge(b, a));
    let pos = uu >= 0.0 && vv >= 0.0 && ww >= 0.0;
    let neg = uu <= 0.0 && vv <= 0.0 && ww <= 0.0;
    let det = uu + vv + ww;
    if !(pos || neg) || det == 0.0 {
        return None;
    }
    let r1 = 1.0 / det;
    let (w, u, v) = (uu * r1, vv * r1, ww * r1);
    let t = fmadd1(w, a[2], fmadd1(u, b[2], v * c[2]));
    (t > ray.tmin && t < ray.tmax).then_some((t, u, v))
}
