//! Quadric roots and ray/sphere intersection.
//!
//! Neither kernel uses fused multiply-add: `wide` fuses `mul_add` only on builds with FMA, so
//! plain `*`/`+` is what makes the packet kernels, their scalar twins and every ISA return the
//! same bits (`sqrt` and `/` are correctly rounded everywhere). The error bounds in
//! `tests/quadric.rs` are derived for this unfused arithmetic.

use crate::lanes::{Ray1, RayLanes, V3};
use crate::simd::{Vb, Vf};

/// `x·y` as three products and two sums, unfused and in a fixed order (see the module note).
#[inline(always)]
fn dot3(x: V3, y: V3) -> Vf {
    x.x * y.x + x.y * y.y + x.z * y.z
}

/// Scalar [`dot3`], the same operations in the same order.
#[inline(always)]
fn dot3_1(x: [f32; 3], y: [f32; 3]) -> f32 {
    x[0] * y[0] + x[1] * y[1] + x[2] * y[2]
}

/// Real roots of a t² + b t + c = 0, stably (q = -(b + sign(b)·sqrt(disc))/2, t0 = q/a,
/// t1 = c/q; Press et al., Numerical Recipes §5.6). Returns (real mask, t0 <= t1).
///
/// Changed from the book: `sign(±0)` is the sign bit of b (both choices are exact when b = 0);
/// q = 0 (b = 0 and disc = 0, a double root at 0) gives t1 = t0 instead of 0/0; a = 0 with b ≠ 0
/// is the linear equation and reports its one root as t0 = t1 = -c/b (which the c/q branch
/// computes exactly as it stands: q = -b). Lanes without a real root (disc < 0, a = b = 0, or a
/// NaN anywhere) report false and t0 = t1 = +inf, so a caller's `t < tmax` test rejects them.
/// Accuracy: each root has relative error about (b² + |4ac|)/disc · u/2 · sqrt(disc)/(|b| +
/// sqrt(disc)) + 3u (u = 2^-24), the bound `tests/quadric.rs` derives and checks; no
/// cancellation happens outside the discriminant itself.
#[inline]
pub fn solve_quadratic(a: Vf, b: Vf, c: Vf) -> (Vb, Vf, Vf) {
    let zero = Vf::splat(0.0);
    let inf = Vf::splat(f32::INFINITY);
    // 4a is exact (a power-of-two scale), so disc is rounded three times.
    let disc = b * b - Vf::splat(4.0) * a * c;
    let quadratic = a.simd_ne(zero);
    let linear = a.simd_eq(zero) & b.simd_ne(zero);
    let s = disc.max(zero).sqrt();
    // |b| and sqrt(disc) are added with the same sign: no cancellation.
    let q = Vf::splat(-0.5) * (b + s.copysign(b));
    let r0 = q / a;
    let r1 = q.simd_eq(zero).select(r0, c / q);
    let swap = r1.simd_lt(r0);
    let lo = linear.select(r1, swap.select(r1, r0));
    let hi = linear.select(r1, swap.select(r0, r1));
    // `lo <= hi` is false for NaN, which drops lanes with NaN inputs.
    let real = ((quadratic & disc.simd_ge(zero)) | linear) & lo.simd_le(hi);
    (real, real.select(lo, inf), real.select(hi, inf))
}

/// The textbook form (-b ± sqrt(disc)) / 2a, kept only to measure its error.
///
/// This is the seed's formula (NOTES.md: it "loses all precision when b² >> 4ac"): the root
/// where -b and ±sqrt(disc) have opposite signs cancels. a = 0 is reported as not real.
#[inline]
pub fn solve_quadratic_textbook(a: Vf, b: Vf, c: Vf) -> (Vb, Vf, Vf) {
    let zero = Vf::splat(0.0);
    let inf = Vf::splat(f32::INFINITY);
    let disc = b * b - Vf::splat(4.0) * a * c;
    let s = disc.max(zero).sqrt();
    let two_a = a + a;
    let r0 = (-b - s) / two_a;
    let r1 = (-b + s) / two_a;
    let lo = r0.min(r1);
    let hi = r0.max(r1);
    let real = a.simd_ne(zero) & disc.simd_ge(zero) & lo.simd_le(hi);
    (real, real.select(lo, inf), real.select(hi, inf))
}

/// LANES rays × 1 sphere: nearest t strictly inside (tmin, tmax) (origin inside the sphere
/// → the far root). Inactive lanes report no hit. Lanes without a hit report t = +inf.
///
/// Implements the precision-preserving discriminant of Haines, Günther and Akenine-Möller,
/// "Precision Improvements for Ray/Sphere Intersection" (Ray Tracing Gems, 2019, ch. 7, after
/// Hearn and Baker), with the stable roots of Numerical Recipes §5.6. With f = o - c, the
/// equation |f + t d|² = r² is a t² + 2b t + c = 0 with a = d·d, b = f·d, c = f·f - r². Its
/// reduced discriminant is
///   b² - a c = a (r² - (f·f - b²/a)) = a (r² - |l|²),   l = f - (b/a) d,
/// because l ⟂ d gives |l|² = f·f - 2b²/a + b²/a. |l| is the distance from the centre to the
/// line, computed from a vector difference instead of the difference f·f - b²/a of two numbers
/// of size |f|² (which is what destroys small or distant spheres: the error drops from about
/// u|f|² to u|f|r). Changed from the chapter: d is not normalised (a is kept), an error in b/a
/// moves l along d only and so changes |l|² at second order; roots are q = -(b + sign(b)
/// sqrt(a Δ)), t = q/a and t = c/q.
/// Degenerate inputs: |d|² below the smallest normal f32 (zero direction) → miss without NaN;
/// Δ < 0 → miss; Δ = 0 (tangent) → the one double root; NaN anywhere → miss. Inputs are assumed
/// small enough that |o - c|², |d|² and r² do not overflow (|·| < 1e18).
#[inline]
pub fn sphere_packet(rays: &RayLanes, center: [f32; 3], radius: f32, active: Vb) -> (Vb, Vf) {
    let zero = Vf::splat(0.0);
    let f = rays.o - V3::splat(center);
    let d = rays.d;
    let r2 = Vf::splat(radius * radius);
    let a = dot3(d, d);
    let b = dot3(f, d);
    let k = b / a;
    let l = f - d * k;
    let disc = r2 - dot3(l, l);
    let c = dot3(f, f) - r2;
    let s = (a * disc).max(zero).sqrt();
    let q = -(b + s.copysign(b));
    let t_qa = q / a;
    let t_cq = q.simd_eq(zero).select(t_qa, c / q);
    // Compare-and-swap rather than min/max: a NaN root must not be masked by NaN-aware min.
    let swap = t_cq.simd_lt(t_qa);
    let lo = swap.select(t_cq, t_qa);
    let hi = swap.select(t_qa, t_cq);
    let real =
        active & a.simd_ge(Vf::splat(f32::MIN_POSITIVE)) & disc.simd_ge(zero) & lo.simd_le(hi);
    let lo_in = lo.simd_gt(rays.tmin) & lo.simd_lt(rays.tmax);
    let hi_in = hi.simd_gt(rays.tmin) & hi.simd_lt(rays.tmax);
    let hit = real & (lo_in | hi_in);
    let t = lo_in.select(lo, hi);
    (hit, hit.select(t, Vf::splat(f32::INFINITY)))
}

/// One ray × one sphere: [`sphere_packet`]'s operations in scalar f32, so the two agree bit for
/// bit (tested).
#[inline]
pub fn sphere_scalar(r: &Ray1, center: [f32; 3], radius: f32) -> Option<f32> {
    let f = [r.o[0] - center[0], r.o[1] - center[1], r.o[2] - center[2]];
    let d = r.d;
    let r2 = radius * radius;
    let a = dot3_1(d, d);
    let b = dot3_1(f, d);
    let k = b / a;
    let l = [f[0] - d[0] * k, f[1] - d[1] * k, f[2] - d[2] * k];
    let disc = r2 - dot3_1(l, l);
    let c = dot3_1(f, f) - r2;
    // Written as !(…) so that NaN misses too.
    if !(a >= f32::MIN_POSITIVE && disc >= 0.0) {
        return None;
    }
    let s = (a * disc).sqrt();
    let q = -(b + s.copysign(b));
    let t_qa = q / a;
    let t_cq = if q == 0.0 { t_qa } else { c / q };
    let (lo, hi) = if t_cq < t_qa {
        (t_cq, t_qa)
    } else {
        (t_qa, t_cq)
    };
    if lo.is_nan() || hi.is_nan() {
        return None; // the packet's `lo <= hi` test, spelled out
    }
    let inside = |t: f32| t > r.tmin && t < r.tmax;
    if inside(lo) {
        Some(lo)
    } else if inside(hi) {
        Some(hi)
    } else {
        None
    }
}
