//! Möller–Trumbore ray/triangle intersection (T. Möller, B. Trumbore, "Fast, Minimum Storage
//! Ray/Triangle Intersection", JGT 2(1), 1997): solve `o + t·d = v0 + u·e1 + v·e2` by Cramer's
//! rule. Two kernels (LANES rays × 1 triangle, 1 ray × LANES triangles) and a scalar baseline,
//! all computing the same operations in the same order, so they agree bit for bit.
//!
//! Changes from the paper (and from the seed's appendix A):
//! * Cramer's rule is arranged around `n = e1 × e2` and `k = (v0 - o) × d` (the same two cross
//!   products' cost as the paper's `p = d × e2`, `q = tvec × e1`): then `det = d · n` is exactly
//!   0 for zero-area and repeated-vertex triangles (and for edges that are exact multiples of
//!   each other), because `a·b - b·a` rounds to exactly 0. The paper's `e1 · (d × e2)` leaves
//!   rounding noise there and can report a hit at an arbitrary t.
//! * No absolute determinant epsilon (the seed's `|det| < 1e-8`): det scales with the square
//!   of the triangle's size times |d|, so 1e-8 rejects every triangle smaller than ~1e-4 (or
//!   any triangle, for a short d) and accepts nearly parallel rays on big ones. Only det == 0
//!   (and NaN) misses; a tiny det just gives large u, v that fail the range tests, or an
//!   infinite or NaN t that fails the t test.
//! * The tests u ≥ 0, v ≥ 0, u + v ≤ 1 are done on the unnormalised U, V and det, with U and V
//!   multiplied by det's sign (a sign-bit flip, exact), so the single division comes after.
//! * t must lie in the open interval (tmin, tmax), so t < 0 misses (the seed returns it).
//! * t is computed as `(v0 - o) · (n / det)` rather than `((v0 - o) · n) / det`: the numerator
//!   scales with size³ and overflows f32 for scenes of size ~1e13 (and underflows at ~1e-13);
//!   `n / det` is size-free.
//! * Range: det, U and V scale with |d|·size², so they must stay inside f32's range: with a
//!   unit-length d, sizes from ~1e-19 to ~1e19 work; with d as long as the scene (d = target -
//!   origin) only ~1e-12 to ~1e12 do (det overflows or underflows and every lane misses). The
//!   watertight kernel ([`crate::watertight`]) does not depend on |d|.
//!
//! Error bound (the tests use it): with γ_m = m·2⁻²⁴/(1 - m·2⁻²⁴), the computed det, U, V are
//! within γ5, γ6, γ6 times their absolute-value polynomials of the exact values, and
//! t·det within γ8 of its own (counting roundings along the longest path: difference 1, cross
//! 2, division 1, scaling 1, dot 3, whether or not `mul_add` fuses).

use crate::lanes::{Ray1, RayLanes, V3};
use crate::simd::{Vb, Vf};

/// LANES closest-candidate results: which lanes hit, and t, u, v there (u, v barycentric
/// weights of v1 and v2). Lanes not in `mask` hold unspecified t/u/v.
#[derive(Clone, Copy, Debug)]
pub struct TriHit {
    pub mask: Vb,
    pub t: Vf,
    pub u: Vf,
    pub v: Vf,
}

/// Möller–Trumbore (1997), LANES rays × 1 triangle given as v0, e1 = v1 - v0, e2 = v2 - v0.
/// A hit needs t strictly inside (tmin, tmax) (the seed's appendix does not reject t < 0).
#[inline]
pub fn mt_packet(rays: &RayLanes, v0: [f32; 3], e1: [f32; 3], e2: [f32; 3], active: Vb) -> TriHit {
    mt_lanes(rays, &V3::splat(v0), &V3::splat(e1), &V3::splat(e2), active)
}

/// Möller–Trumbore, 1 ray (broadcast: RayLanes::splat) × LANES triangles (SoA leaf block).
#[inline]
pub fn mt_1xn(ray: &RayLanes, v0: &V3, e1: &V3, e2: &V3, active: Vb) -> TriHit {
    mt_lanes(ray, v0, e1, e2, active)
}

/// The lane kernel both entry points share (each lane: its own ray and its own triangle).
#[inline(always)]
fn mt_lanes(r: &RayLanes, v0: &V3, e1: &V3, e2: &V3, active: Vb) -> TriHit {
    let zero = Vf::splat(0.0);
    let n = e1.cross(*e2);
    let det = r.d.dot(n);
    let a = *v0 - r.o;
    let k = a.cross(r.d);
    let uu = e2.dot(k);
    let vv = -e1.dot(k);
    // Multiply U, V by sign(det): flip their sign bits where det's is set (exact).
    let sgn = det & Vf::splat(-0.0);
    let (us, vs) = (uu ^ sgn, vv ^ sgn);
    let inside = us.simd_ge(zero) & vs.simd_ge(zero) & (us + vs).simd_le(det.abs());
    let inside = inside & det.simd_ne(zero);
    let inv = Vf::splat(1.0) / det;
    let t = a.dot(n * inv);
    let mask = active & inside & t.simd_gt(r.tmin) & t.simd_lt(r.tmax);
    TriHit {
        mask,
        t,
        u: uu * inv,
        v: vv * inv,
    }
}

/// Plain scalar f32 version (benchmark baseline): Some((t, u, v)).
/// The same operations in the same order as the lane kernels (fused exactly where the lane
/// kernels fuse), so the results are bit-identical.
pub fn mt_scalar(r: &Ray1, v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> Option<(f32, f32, f32)> {
    let n = cross1(e1, e2);
    let det = dot1(r.d, n);
    let a = sub1(v0, r.o);
    let k = cross1(a, r.d);
    let uu = dot1(e2, k);
    let vv = -dot1(e1, k);
    let flip = |x: f32| if det.is_sign_negative() { -x } else { x };
    let (us, vs) = (flip(uu), flip(vv));
    let inside = us >= 0.0 && vs >= 0.0 && us + vs <= det.abs() && det != 0.0;
    if !inside {
        return None;
    }
    let inv = 1.0 / det;
    let t = dot1(a, [n[0] * inv, n[1] * inv, n[2] * inv]);
    (t > r.tmin && t < r.tmax).then_some((t, uu * inv, vv * inv))
}

/// Slack on [`mt_deferred`]'s barycentric edge tests, relative to |det|: a ray through the
/// shared edge of two triangles must hit at least one of them (plain Möller–Trumbore rounds u,
/// v and 1 − u − v independently per triangle, so a ray can slip through a closed mesh).
/// 2^-20 of the edge length is far below a pixel's footprint and far above the few-ulp
/// rounding of u and v for rays from a few triangle sizes away (the tests measure where it
/// covers: kernels/tests/mt_deferred.rs). A power of two, so `-slack·|det|` is exact.
pub const MT_EDGE_SLACK: f32 = 1.0 / 1_048_576.0;

/// A triangle as [`mt_deferred`] takes it, one record per triangle (one bounds check, one
/// cache line per test in a brute-force loop): `[p0, e1, e2, n]`, n = e1 × e2 hoisted out of
/// the per-ray work. Build it with [`mt_deferred_record`].
pub type MtRecord = [[f32; 3]; 4];

/// The record of the triangle (p0, p0 + e1, p0 + e2): n = e1 × e2 in f32, in the operation
/// order of [`V3::cross`] (so the lane kernel and its scalar twin see the same n).
pub fn mt_deferred_record(p0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> MtRecord {
    [p0, e1, e2, cross1(e1, e2)]
}

/// One [`MtRecord`] broadcast to every lane.
#[derive(Clone, Copy, Debug)]
pub struct MtTri {
    pub p0: V3,
    pub e1: V3,
    pub e2: V3,
    pub n: V3,
}

impl MtTri {
    #[inline(always)]
    pub fn splat(t: &MtRecord) -> Self {
        Self {
            p0: V3::splat(t[0]),
            e1: V3::splat(t[1]),
            e2: V3::splat(t[2]),
            n: V3::splat(t[3]),
        }
    }
}

/// The unnormalised result of [`mt_deferred`]: in lanes of `mask`, t = tt/det, u = uu/det,
/// v = vv/det (u, v the barycentric weights of v1 and v2). Lanes not in `mask` hold
/// unspecified values.
#[derive(Clone, Copy, Debug)]
pub struct MtDeferred {
    pub mask: Vb,
    pub tt: Vf,
    pub uu: Vf,
    pub vv: Vf,
    pub det: Vf,
}

/// Möller & Trumbore (JGT 1997), LANES rays × 1 triangle, with the division deferred: the
/// brute-force loop's test (`luch::accel::soup`), where most ray/triangle pairs miss.
///
/// Arranged as [`mt_packet`] (Cramer's rule around n = e1 × e2 and k = (p0 − o) × d, so
/// det = d·n is exactly 0 for degenerate triangles; range tests on the unnormalised U, V with
/// det's sign flipped in, exact). Changed from that kernel:
/// * n comes precomputed in the record ([`MtRecord`]);
/// * the t-interval test is also done unnormalised, tmin·|det| < T·sign(det) < tmax·|det|,
///   so no division happens here: the caller divides only for lanes that hit (a division
///   costs as much as a third of the test on AVX-512);
/// * the edge tests are widened by [`MT_EDGE_SLACK`]·|det|: U, V ≥ −slack·|det| and
///   U + V ≤ (1 + slack)·|det| (signs flipped by det's).
///
/// Two-sided (the caller decides what a back face means). A hit needs `active`; lanes with
/// det = 0, or NaN anywhere, miss (|det| > 0 and every compare with NaN is false). The scalar
/// twin is `reference::triangle::mt_deferred1` (bit-identical), the f64 decision
/// `reference::triangle::mt_deferred_ref`.
///
/// Error bound (the tests use it; γ_m = m·2⁻²⁴/(1 − m·2⁻²⁴), bounds by absolute-value
/// polynomials): det within γ5, U and V within γ6, T = (p0 − o)·n within γ6 (difference 1,
/// the record's cross product 2, dot product 3).
///
/// Range: T scales with size³, whatever |d| (that is the price of the unnormalised t test; `mt_packet`
/// divides first and reaches size³ only through n/det): with sizes and distances between
/// ~1e-12 and ~1e12 it stays inside f32's range; beyond, T overflows or underflows and lanes
/// miss. The soup serves scenes of at most `SOUP_MAX_TRIANGLES` triangles in the renderer's
/// units, far inside it.
#[inline(always)]
pub fn mt_deferred(r: &RayLanes, tri: &MtTri, active: Vb) -> MtDeferred {
    let det = r.d.dot(tri.n);
    let a = tri.p0 - r.o;
    let k = a.cross(r.d);
    let uu = tri.e2.dot(k);
    let vv = -tri.e1.dot(k);
    let tt = a.dot(tri.n);
    let sgn = det & Vf::splat(-0.0);
    let (us, vs, ts) = (uu ^ sgn, vv ^ sgn, tt ^ sgn);
    let ad = det.abs();
    let lo = Vf::splat(-MT_EDGE_SLACK) * ad;
    let hi = Vf::splat(1.0 + MT_EDGE_SLACK) * ad;
    let mask = active
        & us.simd_ge(lo)
        & vs.simd_ge(lo)
        & (us + vs).simd_le(hi)
        & ad.simd_gt(Vf::splat(0.0))
        & ts.simd_gt(r.tmin * ad)
        & ts.simd_lt(r.tmax * ad);
    MtDeferred {
        mask,
        tt,
        uu,
        vv,
        det,
    }
}

/// `a·b + c`, fused exactly when the lane types' `mul_add` fuses (the `fma` target feature), so
/// scalar twins reproduce the lane kernels' rounding bit for bit.
#[inline(always)]
pub(crate) fn fmadd1(a: f32, b: f32, c: f32) -> f32 {
    if cfg!(target_feature = "fma") {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

/// Scalar twin of `V3::dot` (same association and fusing).
#[inline(always)]
pub(crate) fn dot1(a: [f32; 3], b: [f32; 3]) -> f32 {
    fmadd1(a[0], b[0], fmadd1(a[1], b[1], a[2] * b[2]))
}

/// Scalar twin of `V3::cross`.
#[inline(always)]
pub(crate) fn cross1(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[inline(always)]
pub(crate) fn sub1(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
