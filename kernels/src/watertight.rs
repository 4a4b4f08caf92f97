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
//! * A conservative t test (the idea of pbrt-v4 §6.8.7, re-derived for this kernel's
//!   normalised t at `t_error_bound`): a hit is kept if t > Δt, a bound on t's rounding error;
//!   a hit with t ≤ Δt is kept only if an f64 evaluation of the plane distance certifies it
//!   (`t_positive_f64`, the cold path, as the edge functions' f64 fallback). So every reported
//!   hit has an exact plane distance t > 0 and a non-zero exact det: a ray leaving a point on
//!   (or behind) the triangle's exact plane never re-hits it, and an exactly collinear
//!   triangle is never hit, while triangles seen edge-on from far away (where f32 alone cannot
//!   certify t) are still hit. Δt is evaluated only when some lane passed every other test.

use crate::lanes::{Ray1, RayLanes, V3};
use crate::simd::{Vb, Vf, LANES};
use crate::triangle::{fmadd1, sub1, TriHit};

/// f32 unit roundoff u = 2^-24.
const U: f32 = 1.0 / 16_777_216.0;

/// γ(n) = n·u/(1 − n·u) (rounded to f32: `t_error_bound`'s margins cover that).
const fn gamma(n: f32) -> f32 {
    n * U / (1.0 - n * U)
}

/// `t_error_bound`'s constants: γ2, γ6, 3(1 + 2^-18), 11u and an absolute floor 2^-146.
const G2: f32 = gamma(2.0);
const G6: f32 = gamma(6.0);
const C_EDGE: f32 = 3.0 + 3.0 / 262_144.0;
const C_Z: f32 = 11.0 * U;
const TINY: f32 = f32::from_bits(8);

/// One ray prepared once: axis permutation kx, ky, kz (kz = largest |d| component, swap kx,ky
/// if d\[kz\] < 0 to keep winding), shear Sx, Sy, Sz, and 2|d\[kx\]|, 2|d\[ky\]| for the t bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WtRay1 {
    pub o: [f32; 3],
    pub d: [f32; 3],
    pub kx: usize,
    pub ky: usize,
    pub kz: usize,
    pub sx: f32,
    pub sy: f32,
    pub sz: f32,
    pub dkx2: f32,
    pub dky2: f32,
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
            d: r.d,
            kx,
            ky,
            kz,
            sx: r.d[kx] / dz,
            sy: r.d[ky] / dz,
            sz: 1.0 / dz,
            dkx2: 2.0 * r.d[kx].abs(),
            dky2: 2.0 * r.d[ky].abs(),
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
    wt_1xn_sheared(ray, [shear(v0), shear(v1), shear(v2)], active, || {
        (*v0, *v1, *v2)
    })
}

/// The rest of the 1 × LANES test from the sheared vertices; `verts` gives the vertices as
/// they are stored, for the cold f64 certification only.
#[inline(always)]
fn wt_1xn_sheared(
    ray: &WtRay1,
    [a, b, c]: [[Vf; 3]; 3],
    active: Vb,
    verts: impl FnOnce() -> (V3, V3, V3),
) -> TriHit {
    let (mut hit, unsure) = wt_lanes(
        a,
        b,
        c,
        [Vf::splat(ray.dkx2), Vf::splat(ray.dky2)],
        Vf::splat(ray.tmin),
        Vf::splat(ray.tmax),
        active,
    );
    if unsure.any() {
        let (o, d) = (V3::splat(ray.o), V3::splat(ray.d));
        let (v0, v1, v2) = verts();
        hit.mask = certify_lanes(hit.mask, unsure, &o, &d, &v0, &v1, &v2);
    }
    hit
}

/// [`wt_1xn`] on a block stored as rows (`v[axis][lane]`, the BVH's leaf layout): the ray's
/// permuted axes are read as whole rows (`v[kx]`, `v[ky]`, `v[kz]`) instead of being picked out
/// of loaded vectors, so the hot path has no per-axis choice left. The same operations on the
/// same values as `wt_1xn`, bit for bit (tested in kernels/tests/watertight.rs).
#[inline]
pub fn wt_1xn_rows(
    ray: &WtRay1,
    v0: &[[f32; LANES]; 3],
    v1: &[[f32; LANES]; 3],
    v2: &[[f32; LANES]; 3],
    active: Vb,
) -> TriHit {
    let (ox, oy, oz) = (
        Vf::splat(ray.o[ray.kx]),
        Vf::splat(ray.o[ray.ky]),
        Vf::splat(ray.o[ray.kz]),
    );
    let (sx, sy, sz) = (Vf::splat(ray.sx), Vf::splat(ray.sy), Vf::splat(ray.sz));
    let shear = |v: &[[f32; LANES]; 3]| {
        let (ax, ay, az) = (
            Vf::new(v[ray.kx]) - ox,
            Vf::new(v[ray.ky]) - oy,
            Vf::new(v[ray.kz]) - oz,
        );
        [ax - sx * az, ay - sy * az, sz * az]
    };
    let rows = |v: &[[f32; LANES]; 3]| V3::new(Vf::new(v[0]), Vf::new(v[1]), Vf::new(v[2]));
    wt_1xn_sheared(ray, [shear(v0), shear(v1), shear(v2)], active, || {
        (rows(v0), rows(v1), rows(v2))
    })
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
    let (adx, ady) = (dx.abs(), dy.abs());
    let shear = |v: [f32; 3]| {
        let (px, py, az) = perm(V3::splat(v) - rays.o);
        let (ax, ay) = (swap.select(py, px), swap.select(px, py));
        [ax - sx * az, ay - sy * az, sz * az]
    };
    let (mut hit, unsure) = wt_lanes(
        shear(v0),
        shear(v1),
        shear(v2),
        [adx + adx, ady + ady],
        rays.tmin,
        rays.tmax,
        active,
    );
    if unsure.any() {
        let (a, b, c) = (V3::splat(v0), V3::splat(v1), V3::splat(v2));
        hit.mask = certify_lanes(hit.mask, unsure, &rays.o, &rays.d, &a, &b, &c);
    }
    hit
}

/// The shared lane kernel, from sheared vertices `[x, y, Sz·z]` relative to the ray origin
/// and `dxy2` = 2|d[kx]|, 2|d[ky]|. Returns the hits whose t passed the conservative limit,
/// and the lanes that passed every test but that limit (for [`certify_lanes`]).
#[inline(always)]
fn wt_lanes(
    a: [Vf; 3],
    b: [Vf; 3],
    c: [Vf; 3],
    dxy2: [Vf; 2],
    tmin: Vf,
    tmax: Vf,
    active: Vb,
) -> (TriHit, Vb) {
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
    if !mask.any() {
        return (TriHit { mask, t, u, v }, mask);
    }
    let sure = t.simd_gt(t_error_bound(&a, &b, &c, dxy2, r));
    let hit = TriHit {
        mask: mask & sure,
        t,
        u,
        v,
    };
    (hit, mask & !sure)
}

/// Adds to `mask` the lanes of `unsure` that [`t_positive_f64`] certifies (the cold path).
#[cold]
#[inline(never)]
fn certify_lanes(mask: Vb, unsure: Vb, o: &V3, d: &V3, v0: &V3, v1: &V3, v2: &V3) -> Vb {
    let bits = unsure.to_bitmask();
    let lane3 = |p: &V3, i: usize| [p.x.as_array()[i], p.y.as_array()[i], p.z.as_array()[i]];
    let mut keep = [0.0f32; LANES];
    for (i, k) in keep.iter_mut().enumerate() {
        if (bits >> i) & 1 == 1
            && t_positive_f64(
                lane3(o, i),
                lane3(d, i),
                lane3(v0, i),
                lane3(v1, i),
                lane3(v2, i),
            )
        {
            *k = f32::from_bits(u32::MAX);
        }
    }
    mask | Vf::new(keep)
}

/// f64 certification for a hit the f32 limit could not certify (a self-hit candidate, an
/// exactly degenerate triangle, or a triangle seen nearly edge-on from far away, where the f32
/// relative positions are only known to ~u·distance): true iff the exact det = d·N and
/// T = (v0 − o)·N, N = (v1 − v0) × (v2 − v0), are surely non-zero and of one sign, i.e. the
/// exact plane distance t = T/det is surely > 0 and the triangle surely not degenerate.
/// Bound (f64 unit roundoff w = 2^-53, γ'_n = n·w/(1 − n·w)): the differences round once, the
/// cross product twice more, the dot product three more, so each value is within γ'_7 of its
/// absolute-value polynomial (|d|·(|e1| ×⁺ |e2|), likewise with |v0 − o|); the test uses γ'_8,
/// which also covers the polynomial's own rounding. f32 inputs keep every product within
/// f64's range (|x| ≤ 2^128, so ≤ 2^387 · 6; the smallest non-zero ≥ 2^-447).
fn t_positive_f64(o: [f32; 3], d: [f32; 3], v0: [f32; 3], v1: [f32; 3], v2: [f32; 3]) -> bool {
    let f = |p: [f32; 3]| p.map(f64::from);
    let (o, d, v0, v1, v2) = (f(o), f(d), f(v0), f(v1), f(v2));
    let sub = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    let dot = |p: [f64; 3], q: [f64; 3]| p[0] * q[0] + p[1] * q[1] + p[2] * q[2];
    let abs = |p: [f64; 3]| p.map(f64::abs);
    let (e1, e2, a) = (sub(v1, v0), sub(v2, v0), sub(v0, o));
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let (p, q) = (abs(e1), abs(e2));
    let n_abs = [
        p[1] * q[2] + p[2] * q[1],
        p[2] * q[0] + p[0] * q[2],
        p[0] * q[1] + p[1] * q[0],
    ];
    let w8 = 8.0 * f64::EPSILON / 2.0;
    let g8 = w8 / (1.0 - w8);
    let (det, tt) = (dot(d, n), dot(a, n));
    let (det_err, tt_err) = (g8 * dot(abs(d), n_abs), g8 * dot(abs(a), n_abs));
    det.abs() > det_err && tt.abs() > tt_err && (det > 0.0) == (tt > 0.0)
}

/// Δt, the conservative t test's limit, from the sheared vertices a, b, c, `dxy2` = 2|d[kx]|,
/// 2|d[ky]| and r = fl(1/det): a hit is kept only if t > Δt.
///
/// Claim: if the exact det (of the exact sheared triangle, from the f32 inputs) is 0 or has
/// the other sign than the computed one, or if the exact plane distance t = T/det ≤ 0, then
/// the computed t ≤ Δt. Notation: X, Y, Z exact sheared coordinates, X̃, Ỹ, Z̃ computed,
/// X_m = max|X̃_i| (likewise Y_m, Z_m), |θ_n| ≤ γ_n = n·u/(1 − n·u), u = 2^-24; axes as
/// permuted (x = kx, ...), S_x = d_x/d_z exact, |S_x| ≤ 1.
/// 1. Z̃ = fl(fl(1/d_z)·fl(A_z)) = Z(1 + θ3), A = v − o: |Z̃ − Z| ≤ γ3|Z| ≤ γ4|Z̃|.
/// 2. X̃ = fl(fl(A_x) − fl(S̃_x·fl(A_z))) = A_x(1 + θ2) − S_x A_z(1 + θ4), so |X̃ − X| ≤
///    γ4(|A_x| + |S_x A_z|) ≤ γ4(|X| + 2|S_x A_z|) (A_x = X + S_x A_z), and S_x A_z = d_x Z;
///    with |X| ≤ X_m + |X̃ − X| and step 1: e_x := γ6(X_m + 2|d_x|Z_m) ≥ |X̃ − X|; e_y alike.
///    (Using |d_x| rather than |S_x| ≤ 1 keeps grazing rays' small Y from being swamped.)
/// 3. U = X_c Y_b − Y_c X_b: the f32 products and difference, or the f64 fallback, err by ≤
///    γ2(|X̃_c Ỹ_b| + |Ỹ_c X̃_b|) (+ ≤ 2^-149 absolute if products underflow), and
///    |X̃Ỹ − XY| ≤ X_m e_y + (Y_m + e_y) e_x, so |Ũ − U| ≤ e_E := 2(γ2 X_m Y_m + X_m e_y + Y_m e_x
///    + e_x e_y) + 2^-145 (the floor also covers underflow in this very sum); V, W alike.
/// 4. T̃ = Σ Ũ_i Z̃_i against T = Σ U_i Z_i: |T̃ − T| ≤ 3 e_E Z_m + γ4 Z_m Σ|U_i| ≤
///    3(1 + γ4) e_E Z_m + γ4 Z_m Σ|Ũ_i|. A candidate hit has Ũ_i of one sign, so Σ|Ũ_i| =
///    |Σ Ũ_i| ≤ (1 + γ2)|det̃| (det̃ sums them with two roundings, no cancellation).
/// 5. The kernel's t̃ = Σ fl(Ũ_i·r) Z̃_i takes ≤ 5 roundings per term (fused or not), so
///    |t̃ − T̃/det̃| ≤ γ5 Z_m Σ|Ũ_i|/|det̃| ≤ γ5(1 + γ2) Z_m; in particular |t̃| ≤ (1 + γ7) Z_m.
///
/// So if det and det̃ share their sign and t ≤ 0: sign(det̃)·T̃ ≤ |T̃ − T|, and t̃ ≤ Z_m(3(1 +
/// γ4) e_E/|det̃| + γ10) ((γ4 + γ5)(1 + γ2) ≤ γ10). If they do not (or det = 0: an exactly
/// collinear triangle): |det̃| ≤ |det̃ − det| ≤ γ2(1 + γ2)|det̃| + 3 e_E gives |det̃| ≤
/// 3 e_E/(1 − γ3), and with 3(1 + 16u) in place of 3(1 + γ4) the limit is ≥ Z_m(1 + 16u)(1 −
/// γ3) > (1 + γ7) Z_m ≥ t̃. So Δt := Z_m(3(1 + 16u) e_E/|det̃| + γ10) proves the claim.
///
/// Evaluation: Δt is a sum of products of non-negative f32 values along ≤ 15 roundings
/// (r included), so it may come out low by (1 − u)^15: the constants 3(1 + 2^-18) ≥ 3(1 +
/// 16u)(1 + γ15) and 11u ≥ γ10(1 + γ15) cover that. e_E·|r| ≥ γ2/3 (|det̃| ≤ 6(1+γ2)X_m Y_m)
/// does not underflow; an overflow gives Δt = +inf (a miss), a NaN fails the comparison.
///
/// Cost of being conservative: e_E grows with the vertices' distance along the ray (the
/// 2|d_x|Z_m term: f32 positions relative to a far origin are only known to ~u·distance), so
/// for a triangle seen nearly edge-on from far away (measured: |cos| ≲ 20·u·distance/size)
/// t ≤ Δt although t is far from 0: those lanes go to the f64 certification.
#[inline(always)]
fn t_error_bound(a: &[Vf; 3], b: &[Vf; 3], c: &[Vf; 3], dxy2: [Vf; 2], r: Vf) -> Vf {
    let m = |k: usize| a[k].abs().max(b[k].abs()).max(c[k].abs());
    let (xm, ym, zm) = (m(0), m(1), m(2));
    let g6 = Vf::splat(G6);
    let ex = dxy2[0].mul_add(zm, xm) * g6;
    let ey = dxy2[1].mul_add(zm, ym) * g6;
    let s = ex.mul_add(ym, ex * ey);
    let s = xm.mul_add(ey, s);
    let s = (xm * ym).mul_add(Vf::splat(G2), s) + Vf::splat(TINY);
    let e_edge = s + s;
    zm * (e_edge * r.abs()).mul_add(Vf::splat(C_EDGE), Vf::splat(C_Z))
}

/// Scalar twin of [`t_error_bound`] (same operations and order).
#[inline]
fn t_error_bound1(a: [f32; 3], b: [f32; 3], c: [f32; 3], dxy2: [f32; 2], r: f32) -> f32 {
    let m = |k: usize| a[k].abs().max(b[k].abs()).max(c[k].abs());
    let (xm, ym, zm) = (m(0), m(1), m(2));
    let ex = fmadd1(dxy2[0], zm, xm) * G6;
    let ey = fmadd1(dxy2[1], zm, ym) * G6;
    let s = fmadd1(ex, ym, ex * ey);
    let s = fmadd1(xm, ey, s);
    let s = fmadd1(xm * ym, G2, s) + TINY;
    let e_edge = s + s;
    zm * fmadd1(e_edge * r.abs(), C_EDGE, C_Z)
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
    if !(t > ray.tmin && t < ray.tmax) {
        return None;
    }
    let sure = t > t_error_bound1(a, b, c, [ray.dkx2, ray.dky2], r1);
    (sure || t_positive_f64(r.o, r.d, v0, v1, v2)).then_some((t, u, v))
}
