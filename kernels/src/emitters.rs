//! Light and lens sampling: uniform points on triangles and disks, sphere lights sampled by the
//! cone of directions they subtend, film offsets by filter importance sampling, thin-lens points.
//!
//! Every function is lane-wise pure: output lane i depends only on input lane i, so there is
//! nothing to leave untouched and no mask argument. Callers keep their own active mask (and
//! `SpherePointSample::valid`) and select on it.
//!
//! Everything that needs an angle takes it from the concentric map of `sampling.rs` (Shirley &
//! Chiu 1997, via `cosine_hemisphere`), which only evaluates sin/cos on [-π/4, π/4]: a uniform
//! disk point (x, y) gives ρ² = x² + y² uniform on [0, 1) independent of the (uniform) angle,
//! and the Malley lift z = sqrt(1 − ρ²) of the same call gives 1 − ρ² = z² to a few ulps even
//! where 1 − (x² + y²) would cancel. Cone, sphere and Gaussian samples are built from that pair
//! and never divide by ρ.

use crate::lanes::V3;
use crate::sampling::{cosine_hemisphere, local_to_world, onb};
use crate::simd::{Vb, Vf};
use core::f32::consts::{PI, TAU};

/// Relative width of the shell around a sphere light inside which `sphere_light_sample` stops
/// sampling the cone: for |p − c| ≤ r (1 + ε) the cone's cos θ_max = sqrt(1 − r²/|p − c|²) is
/// below sqrt(2ε) ≈ 0.044 and carries the cancellation of |p − c|² − r² (relative error about
/// 3u/ε ≈ 2e-4 at the shell's edge), so the area fallback takes over.
pub const SPHERE_SHELL_EPS: f32 = 1.0 / 1024.0;

/// Uniform point on a triangle p0 + b1 e1 + b2 e2 with (b1, b2) from (u1, u2) by the square-root
/// map (Osada et al. 2002). Area pdf 1/area.
///
/// Osada, Funkhouser, Chazelle, Dobkin, "Shape distributions" (ACM TOG 21(4), 2002), eq. 1:
/// P = (1 − √u1) A + √u1 (1 − u2) B + √u1 u2 C, written here relative to A = p0 with
/// B − A = e1, C − A = e2. b1 + b2 = √u1 ≤ 1 and both are ≥ 0, so the point is inside (up to
/// the final two roundings). Unchanged from the paper except for the fused multiply-adds.
#[inline]
pub fn triangle_point(p0: &V3, e1: &V3, e2: &V3, u1: Vf, u2: Vf) -> V3 {
    let s = u1.sqrt();
    // 1 − u2 is exact for u2 ≥ 1/2 (Sterbenz) and within u/2 below, where it is ≥ 1/2.
    let b1 = s * (Vf::splat(1.0) - u2);
    let b2 = s * u2;
    e1.mul_add(b1, e2.mul_add(b2, *p0))
}

/// Concentric map (Shirley & Chiu 1997) of the unit square onto the unit disk: (x, y).
///
/// Shirley and Chiu, "A Low Distortion Map Between Disk and Square" (JGT 2(3), 1997). This is
/// the x, y of `sampling::cosine_hemisphere` (which documents the two-wedge rewrite and its
/// error, ≤ 4.5u + sin_cos error per component); the unused lift is dead code once inlined.
/// Area-preserving up to the factor π: the Jacobian of (u1, u2) ↦ (x, y) is π everywhere.
#[inline]
pub fn concentric_disk(u1: Vf, u2: Vf) -> (Vf, Vf) {
    let (d, _) = cosine_hemisphere(u1, u2);
    (d.x, d.y)
}

/// A point sampled on a sphere light: the point, its outward unit normal, the solid-angle pdf
/// at the shading point, and whether the sample is usable (pdf 0 where it is not).
#[derive(Clone, Copy, Debug)]
pub struct SpherePointSample {
    pub point: V3,
    pub normal: V3,
    pub pdf: Vf,
    pub valid: Vb,
}

/// The quantities of the cone a sphere subtends from p, shared by the sampler and the pdf so
/// that both round identically.
struct Cone {
    /// p − c.
    pc: V3,
    /// |p − c|².
    dd: Vf,
    /// 1 / |p − c|.
    inv_d: Vf,
    /// p is within the shell |p − c| ≤ r (1 + ε): area sampling.
    shell: Vb,
    /// sin θ_max = r / |p − c|.
    s: Vf,
    /// cos² θ_max and cos θ_max.
    c2: Vf,
    cm: Vf,
    /// 1 + cos θ_max.
    opcm: Vf,
    /// 1 − cos θ_max = sin² θ_max / (1 + cos θ_max) (no cancellation).
    w: Vf,
    /// Cone sampling is usable: r > 0, p outside the shell, and 1 − cos θ_max is a normal f32
    /// (below that, a sphere smaller than ~1e-19 of its distance, the pdf is meaningless).
    ok: Vb,
}

#[inline(always)]
fn cone(p: &V3, c: &V3, r: Vf) -> Cone {
    let one = Vf::splat(1.0);
    let pc = *p - *c;
    let dd = pc.length_squared();
    let inv_d = one / dd.sqrt();
    let rs = r * Vf::splat(1.0 + SPHERE_SHELL_EPS);
    let shell = dd.simd_le(rs * rs);
    let s = r * inv_d;
    // cos² θ_max = 1 − s² with one rounding (the fma keeps s² exact).
    let c2 = (-s).mul_add(s, one).max(Vf::splat(0.0));
    let cm = c2.sqrt();
    let opcm = one + cm;
    let w = (s * s) / opcm;
    let ok = !shell & r.simd_gt(Vf::splat(0.0)) & w.simd_ge(Vf::splat(f32::MIN_POSITIVE));
    Cone {
        pc,
        dd,
        inv_d,
        shell,
        s,
        c2,
        cm,
        opcm,
        w,
        ok,
    }
}

/// Sphere light of centre c, radius r (uniform scale only) seen from points p: sample the cone
/// of directions subtended (uniform in solid angle), return the point on the sphere, its
/// outward unit normal, and the solid-angle pdf. For p inside or on the sphere
/// (|p − c| ≤ r (1 + ε), ε = [`SPHERE_SHELL_EPS`]) fall back to uniform area sampling converted
/// to solid angle, flagged valid only where the point is visible from p. No NaN for p at the
/// surface or the shell's edge; r = 0 (or r < 0, or a sphere too small to resolve) gives
/// valid = false and pdf = 0.
///
/// Cone: pbrt-v4's `Sphere::Sample(ctx, u)` (Pharr, Jakob, Humphreys, "Physically Based
/// Rendering", 4th ed., §6.2.4; the point-on-sphere form follows Shirley & Wang's cone
/// sampling): cos θ = 1 − ξ (1 − cos θ_max), then the angle α at the centre between p's
/// direction and the sampled point, cos α = sin²θ / sin θ_max + cos θ sqrt(1 − sin²θ/sin²θ_max).
/// Changed: (ξ, φ) come from the concentric map (ξ = ρ², and 1 − ξ = z² of the Malley lift);
/// pbrt's small-angle Taylor switch is replaced by exact rewrites that never cancel:
///   1 − cos θ_max = s² / (1 + cos θ_max),
///   k = sin²θ/s² = ξ (2 − ξ w) / (1 + cos θ_max),
///   1 − k = (1 − ξ)(cos θ + cos θ_max) / (1 + cos θ_max),
///   sin α = ρ · cos²θ_max sqrt((2 − ξ w)/(1 + cos θ_max)) / (cos θ + s sqrt(1 − k))
/// (the last from α = asin √k − θ, law of sines), so near the rim (ξ → 1), for far lights
/// (s → 0) and near the shell (cos θ_max → 0) every factor keeps its relative accuracy.
/// Shell/inside: the concentric disk lifted to the sphere by the equal-area map (Clarberg, "Fast
/// Equal-Area Mapping of the (Hemi)Sphere using SIMD", JGT 13(3), 2008):
/// n = (2 x z, 2 y z, z² − ρ²), pdf = |p − q|² / (|cos at q| · 4π r²). A point is visible from p
/// when p is strictly inside (every point of the inner surface is seen) or, p being outside in
/// the shell, when it faces p (n · (p − q) > 0). The normal is always the outward one: whether
/// the inner side emits is the light's business.
#[inline]
pub fn sphere_light_sample(p: &V3, c: &V3, r: Vf, u1: Vf, u2: Vf) -> SpherePointSample {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let two = Vf::splat(2.0);
    let k0 = cone(p, c, r);
    let (h, _) = cosine_hemisphere(u1, u2);
    // ξ = ρ² (uniform) and 1 − ξ, each where it is accurate.
    let xi = h.x.mul_add(h.x, h.y * h.y);
    let omxi = h.z * h.z;

    // Cone: the angle α at the centre, in the frame of a = (p − c)/|p − c|.
    let a = k0.pc * k0.inv_d;
    let (t, b) = onb(&a);
    let xw = xi * k0.w;
    let cos_t = one - xw;
    let two_m = two - xw;
    let k = xi * two_m / k0.opcm;
    let omk = omxi * (cos_t + k0.cm) / k0.opcm;
    let somk = omk.sqrt();
    let cos_a = k0.s.mul_add(k, cos_t * somk);
    // g = sin α / ρ.
    let g = k0.c2 * (two_m / k0.opcm).sqrt() / k0.s.mul_add(somk, cos_t);
    let n_cone = local_to_world(&V3::new(h.x * g, h.y * g, cos_a), &t, &b, &a);

    // Shell and inside: uniform on the sphere.
    let n_area = V3::new(two * h.x * h.z, two * h.y * h.z, omxi - xi);

    let n = V3::select(k0.shell, n_area, n_cone);
    // Normalise; a zero or non-finite n (only from |p − c|² overflowing f32, where a = 0 and
    // the lane is invalid anyway) becomes +z so that no output is NaN.
    let len2 = n.length_squared();
    let finite = len2.simd_gt(zero) & len2.simd_lt(Vf::splat(f32::INFINITY));
    let n = V3::select(finite, n * (one / len2.sqrt()), V3::splat([0.0, 0.0, 1.0]));
    let q = n.mul_add(r, *c);

    // Area pdf converted to solid angle: (|p − q| / r)² / (4π |cos at q|).
    let pq = *p - q;
    let dist = pq.length_squared().sqrt();
    let dotn = n.dot(pq);
    let cos_l = dotn / dist;
    let ratio = dist / r;
    let pdf_area = ratio * ratio / (Vf::splat(4.0 * PI) * cos_l.abs());
    let inside = k0.dd.simd_lt(r * r);
    let visible = inside.select(dotn.simd_lt(zero), dotn.simd_gt(zero));
    let area_ok = k0.shell & visible & r.simd_gt(zero) & pdf_area.simd_lt(Vf::splat(f32::INFINITY));

    let pdf_cone = one / (Vf::splat(TAU) * k0.w);
    let valid = k0.ok | area_ok;
    let pdf = valid.select(k0.shell.select(pdf_area, pdf_cone), zero);
    SpherePointSample {
        point: q,
        normal: n,
        pdf,
        valid,
    }
}

/// The solid-angle pdf sphere_light_sample would give for a direction that hits the sphere
/// from p (for MIS when a BSDF-sampled ray hits a sphere light): 1 / (2π (1 − cos θ_max)),
/// bit-identical to the sampler's. Where the sampler falls back to area sampling (p within the
/// shell) the pdf depends on the point hit, which this signature does not know: it returns 0
/// there (as for r = 0); use [`sphere_light_pdf_at`] when p may be that close.
#[inline]
pub fn sphere_light_pdf(p: &V3, c: &V3, r: Vf) -> Vf {
    let k0 = cone(p, c, r);
    k0.ok
        .select(Vf::splat(1.0) / (Vf::splat(TAU) * k0.w), Vf::splat(0.0))
}

/// The pdf sphere_light_sample gives for the point q on the sphere (a BSDF-sampled ray from p
/// hit the light at q): the cone pdf outside the shell (bit-identical to
/// [`sphere_light_pdf`]), the area pdf converted to solid angle within it, 0 where the sampler
/// would flag q invisible or cannot sample.
#[inline]
pub fn sphere_light_pdf_at(p: &V3, c: &V3, r: Vf, q: &V3) -> Vf {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let k0 = cone(p, c, r);
    let qc = *q - *c;
    let n = qc * (one / qc.length_squared().sqrt());
    let pq = *p - *q;
    let dist = pq.length_squared().sqrt();
    let dotn = n.dot(pq);
    let cos_l = dotn / dist;
    let ratio = dist / r;
    let pdf_area = ratio * ratio / (Vf::splat(4.0 * PI) * cos_l.abs());
    let inside = k0.dd.simd_lt(r * r);
    let visible = inside.select(dotn.simd_lt(zero), dotn.simd_gt(zero));
    let area_ok = k0.shell & visible & r.simd_gt(zero) & pdf_area.simd_lt(Vf::splat(f32::INFINITY));
    let pdf_cone = one / (Vf::splat(TAU) * k0.w);
    k0.ok.select(pdf_cone, area_ok.select(pdf_area, zero))
}

/// Where p is within the shell |p − c| ≤ r (1 + ε) of a sphere light, i.e. where
/// `sphere_light_sample` area-samples and `sphere_light_pdf` returns 0 (the same rounding).
#[inline]
pub fn sphere_light_in_shell(p: &V3, c: &V3, r: Vf) -> Vb {
    cone(p, c, r).shell
}

/// Box filter importance sampling: u − 1/2. Exact for every u on the 2⁻²⁴ grid (the result is
/// a multiple of 2⁻²⁴ of magnitude ≤ 1/2, which f32 holds), so uniform over [−1/2, 1/2).
#[inline]
pub fn filter_box(u: Vf) -> Vf {
    u - Vf::splat(0.5)
}

/// Tent filter of radius ρ, pdf (ρ − |x|)/ρ², by its inverse CDF
/// x = ρ (√(2u) − 1) for u < 1/2, ρ (1 − √(2 − 2u)) otherwise (pbrt-v4 `SampleTent`, §A.4).
/// Changed: one branch-free form without the cancellation at u → 1/2:
/// x = ρ t / (1 + √m), t = 2u − 1, m = 1 − |t| = 2 min(u, 1 − u) (exact, Sterbenz), using
/// 1 − √m = (1 − m)/(1 + √m). The quotient is ≤ 1 before rounding, hence after, so |x| ≤ ρ.
#[inline]
pub fn filter_tent(u: Vf, radius: f32) -> Vf {
    let one = Vf::splat(1.0);
    let two = Vf::splat(2.0);
    let t = u * two - one;
    let m = two * u.min(one - u);
    Vf::splat(radius) * (t / (one + m.sqrt()))
}

/// 1 − e^(−9/2): the mass of a 2-D Gaussian within 3σ.
const GAUSS_MASS_3SIGMA: f64 = 0.988_891_003_461_757_7;

/// A 2-D Gaussian of standard deviation σ pixels truncated radially at 3σ, by the inverse
/// radial CDF: F(r) = (1 − e^(−r²/2σ²)) / (1 − e^(−9/2)), r = σ sqrt(−2 ln(1 − ξ (1 − e^(−9/2)))),
/// ξ uniform (pbrt-v4 samples a Gaussian filter by tabulation; this is the closed form for the
/// radially truncated one), the angle uniform.
/// Changed: ξ = ρ² of the concentric disk point (x, y), and the offset is (x, y)·σ sqrt(2 C L)
/// with C = 1 − e^(−9/2) and L = ln(w)/(w − 1), w = 1 − C ρ², which is Kahan's log1p identity
/// (Goldberg 1991, theorem 4): accurate as ρ → 0 and never divides by ρ. A clamp of r² at
/// 9σ²(1 − 2⁻²⁰) absorbs the last roundings so |offset| ≤ 3σ always; the untruncated map stays
/// below 3σ(1 − 2.3e-6) for every ξ < 1 − 2⁻²², so the clamp only touches rounding overshoot.
#[inline]
pub fn filter_gaussian(u1: Vf, u2: Vf, sigma: f32) -> (Vf, Vf) {
    let one = Vf::splat(1.0);
    let (x, y) = concentric_disk(u1, u2);
    let rho2 = x.mul_add(x, y * y);
    let w = Vf::splat(-(GAUSS_MASS_3SIGMA as f32)).mul_add(rho2, one);
    let wm1 = w - one;
    let l = wm1.simd_eq(Vf::splat(0.0)).select(one, w.ln() / wm1);
    let s2 = sigma as f64 * sigma as f64;
    let f2 = Vf::splat((2.0 * s2 * GAUSS_MASS_3SIGMA) as f32) * l;
    // rho2 = 0 gives +inf here, which the min ignores.
    let cap = Vf::splat((9.0 * s2 * (1.0 - 1.0 / 1_048_576.0)) as f32) / rho2;
    let f = f2.min(cap).sqrt();
    (x * f, y * f)
}

/// Mitsuba 3's `gaussian` reconstruction filter, one axis, by importance sampling: the offset
/// x ∈ [−4σ, 4σ] (pixels) with density ∝ f(x) = max(0, e^(−x²/2σ²) − e^(−8)), Mitsuba's
/// windowed Gaussian (`src/rfilters/gaussian.cpp`: radius 4σ, the value at the radius
/// subtracted); the film's filter is the product of two (separable, as Mitsuba evaluates it).
/// By symmetry only the lower half is solved, v = min(u, 1 − u), x = ±that root: the CDF
/// from the left edge, F(x) = σ√(π/2)(erfc(−x/σ√2) − erfc(2√2)) − e^(−8)(x + 4σ) for x ≤ 0,
/// is a difference of small numbers there with no cancellation against 1, so the tail keeps
/// its relative accuracy. Newton's method from the truncated Gaussian's quantile
/// σ√2·erfinv((2v − 1)·erf(2√2)): 4 steps, each clamped to [−4σ, 0].
#[inline]
pub fn filter_gaussian_mitsuba(u: Vf, sigma: f32) -> Vf {
    use crate::microfacet::{erfc_pos, erfinv};
    let s = sigma as f64;
    let r = 4.0 * s;
    let b = (-8.0f64).exp();
    let k = s * (core::f64::consts::PI / 2.0).sqrt();
    let erfc_r = 6.334_248_366_623_977e-5; // erfc(2√2)
    let half_z = k * (1.0 - erfc_r) - b * r; // F(0): half the filter's integral
    let one = Vf::splat(1.0);
    let upper = u.simd_gt(Vf::splat(0.5));
    let v = upper.select(one - u, u);
    let target = v * Vf::splat((2.0 * half_z) as f32);
    let inv = Vf::splat((1.0 / (s * core::f64::consts::SQRT_2)) as f32);
    let (lo, zero) = (Vf::splat(-r as f32), Vf::splat(0.0));
    let e = 1.0 - erfc_r;
    let mut x = (Vf::splat((s * core::f64::consts::SQRT_2) as f32)
        * erfinv(v.mul_add(Vf::splat(2.0 * e as f32), Vf::splat(-e as f32))))
    .max(lo)
    .min(zero);
    let (kk, bb, br) = (
        Vf::splat(k as f32),
        Vf::splat(b as f32),
        Vf::splat((b * r) as f32),
    );
    let ke = Vf::splat((k * erfc_r) as f32);
    let alpha = Vf::splat((-1.0 / (2.0 * s * s)) as f32);
    for _ in 0..4 {
        let g = kk * erfc_pos(-x * inv) - ke - bb * x - br - target;
        let f = (alpha * x * x).exp() - bb;
        let step = f.simd_gt(Vf::splat(1e-12)).select(g / f, zero);
        x = (x - step).max(lo).min(zero);
    }
    upper.select(-x, x)
}

/// Thin lens (Kolb, Mitchell, Hanrahan, "A Realistic Camera Model for Computer Graphics",
/// SIGGRAPH 1995; pbrt's `PerspectiveCamera`): a point on the lens disk of the aperture radius
/// from (u1, u2) by the concentric map. Unchanged except for lanes.
#[inline]
pub fn lens_point(u1: Vf, u2: Vf, aperture_radius: f32) -> (Vf, Vf) {
    let (x, y) = concentric_disk(u1, u2);
    let r = Vf::splat(aperture_radius);
    (x * r, y * r)
}

/// A spot light's cone, as Mitsuba 3's `spot` emitter parameterises it: the cutoff angle γ
/// (radians; black beyond it), the cosines of γ and of the beam width β ≤ γ (full intensity
/// within β), and 1/(γ − β) (+∞ when β = γ: a hard edge).
#[derive(Clone, Copy, Debug)]
pub struct SpotCone {
    pub cos_cutoff: Vf,
    pub cos_beam: Vf,
    pub cutoff: Vf,
    pub inv_transition: Vf,
}

/// The falloff of a spot light towards `local` (the direction from the light, in the light's
/// own frame where it shines along +z; any length): 1 within the beam (cos θ ≥ cos β), the
/// ramp (γ − θ)/(γ − β) linear in the angle between the beam and the cutoff, 0 at and beyond
/// the cutoff (cos θ ≤ cos γ), behind the light and for a zero or non-finite `local` (its cos θ
/// is NaN, which fails both compares).
///
/// Mitsuba 3, `src/emitters/spot.cpp` (`falloff_curve`): the same profile and the same
/// comparisons (≥ at the beam, strict > at the cutoff), so a light's cone edges fall where
/// Mitsuba puts them. The ramp's select never lets acos see |cos θ| > 1 (rounding of the
/// normalisation can give 1 + 1 ulp only inside the beam). The radiant intensity towards
/// `local` is the light's intensity times this factor (no cosine: a point source).
#[inline]
pub fn spot_falloff(local: &V3, c: &SpotCone) -> Vf {
    let cos_theta = local.z / local.length_squared().sqrt();
    let ramp = (c.cutoff - cos_theta.acos()) * c.inv_transition;
    let beam = cos_theta.simd_ge(c.cos_beam).select(Vf::splat(1.0), ramp);
    cos_theta.simd_gt(c.cos_cutoff).select(beam, Vf::splat(0.0))
}

/// The f32 cone parameters (cos γ, cos β, γ, 1/(γ − β)) of a spot light with cutoff γ and beam
/// width β ≤ γ given in degrees, as Mitsuba 3's `spot` computes them (angles converted to
/// radians, then cosines and the inverse transition width; here each in f64 and rounded once).
pub fn spot_cone_params(cutoff_deg: f32, beam_deg: f32) -> [f32; 4] {
    let g = (cutoff_deg as f64).to_radians() as f32;
    let b = (beam_deg as f64).to_radians() as f32;
    let (gd, bd) = (g as f64, b as f64);
    [
        gd.cos() as f32,
        bd.cos() as f32,
        g,
        (1.0 / (gd - bd)) as f32,
    ]
}
