//! Direction sampling: cosine-weighted hemisphere and orthonormal bases.

use crate::lanes::V3;
use crate::simd::Vf;
use core::f32::consts::{FRAC_1_PI, FRAC_PI_4};

/// Cosine-weighted hemisphere about +z (Malley's method: concentric disk (Shirley-Chiu 1997)
/// lifted to the hemisphere). Returns the local direction and pdf = cos(theta)/pi.
///
/// Shirley and Chiu, "A Low Distortion Map Between Disk and Square" (JGT 1997), then Malley's
/// lift z = sqrt(1 - x² - y²). Changed from the paper: its four wedges are folded into two with
/// a signed radius (r = a, φ = π/4 · b/a when |a| > |b|; r = b, φ = π/2 - π/4 · a/b otherwise,
/// the rewrite usually credited to Dave Cline), and the second wedge uses cos(π/2 - ψ) = sin ψ,
/// so sin/cos are only ever evaluated on ψ ∈ [-π/4, π/4] (where `wide`'s `sin_cos` needs no
/// range reduction; its accuracy there is measured in `tests/rng_sampling.rs`). z is not
/// computed as sqrt(1 - x² - y²), which near the rim loses every bit (and 2u - 1 itself rounds
/// for u < 1/4): 1 - |r| = 2 min(u, 1 - u) is exact in f32 (Sterbenz), so
/// z = sqrt(m (2 - m)) with m = 2 min(u, 1 - u) has relative error <= 2u (u = 2^-24).
/// At the exact rim (u = 0) z = pdf = 0; callers that divide by the pdf must expect that
/// (probability 2^-24 per lane with 24-bit uniforms).
#[inline]
pub fn cosine_hemisphere(u1: Vf, u2: Vf) -> (V3, Vf) {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let two = Vf::splat(2.0);
    // Map [0,1)² to [-1,1)². These round for u < 1/4 (by at most 2^-25); everything that needs
    // 1 - |a| or 1 - |b| exactly takes it from u instead.
    let a = u1 * two - one;
    let b = u2 * two - one;
    // m = 1 - |2u - 1| = 2 min(u, 1 - u), exact (1 - u is exact for u >= 1/2 by Sterbenz).
    let m1 = two * u1.min(one - u1);
    let m2 = two * u2.min(one - u2);
    // Wedge |a| > |b| (left/right) or not (top/bottom), decided on the exact m: the rounded
    // a, b could pick the wrong wedge, whose z would then not belong to its x, y.
    let first = m1.simd_lt(m2);
    let r = first.select(a, b);
    let num = first.select(b, a);
    // r = 0 only at the centre (a = b = 0), where any angle will do; the clamp keeps psi in
    // [-pi/4, pi/4] when rounding makes |num| exceed |r| by an ulp.
    let ratio = r.simd_eq(zero).select(zero, (num / r).max(-one).min(one));
    let (s, c) = (Vf::splat(FRAC_PI_4) * ratio).sin_cos();
    let x = r * first.select(c, s);
    let y = r * first.select(s, c);
    // 1 - r² = m (2 - m) for the wedge's m.
    let m = first.select(m1, m2);
    let z = (m * (two - m)).sqrt();
    (V3::new(x, y, z), z * Vf::splat(FRAC_1_PI))
}

/// An orthonormal basis around unit normal n (Duff et al. 2017, "Building an Orthonormal
/// Basis, Revisited") and the local→world transform.
///
/// Duff, Burgess, Christensen, Hery, Kensler, Liani, Villemin, JCGT 6(1), 2017, listing 3:
/// branch-free, continuous except across z = 0's sign, no cancellation (sign + n.z never sums
/// opposite signs; copysign makes n.z = -0 take the negative branch, which is exact too).
/// Returns (tangent, bitangent) with tangent × bitangent = n. Unchanged from the paper except
/// for lanes.
#[inline]
pub fn onb(n: &V3) -> (V3, V3) {
    let one = Vf::splat(1.0);
    let sign = one.copysign(n.z);
    let a = Vf::splat(-1.0) / (sign + n.z);
    let b = n.x * n.y * a;
    let t = V3::new((sign * n.x * n.x).mul_add(a, one), sign * b, -(sign * n.x));
    let bt = V3::new(b, (n.y * n.y).mul_add(a, sign), -n.y);
    (t, bt)
}

/// `local.x · t + local.y · b + local.z · n`: a direction in the basis (t, b, n) to world.
#[inline]
pub fn local_to_world(local: &V3, t: &V3, b: &V3, n: &V3) -> V3 {
    let w = *n * local.z;
    let w = b.mul_add(local.y, w);
    t.mul_add(local.x, w)
}
