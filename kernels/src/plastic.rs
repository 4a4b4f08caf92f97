//! Mitsuba 3's `plastic` and `roughplastic` BSDFs: a dielectric coat (smooth, or a GGX/Beckmann
//! microfacet interface) over a Lambertian base, with the base's internal scattering under the
//! coat summed in closed form.
//!
//! The model is Mitsuba 3's (`src/bsdfs/plastic.cpp`, `src/bsdfs/roughplastic.cpp`; the tables
//! of `include/mitsuba/render/microfacet.h`, `eval_reflectance`/`eval_transmittance`, and
//! `fresnel_diffuse_reflectance` of `include/mitsuba/render/fresnel.h`), which follows Weidlich
//! and Wilkie 2007 ("Arbitrarily layered micro-facet surfaces") and Mitsuba 0.5's plugins. The
//! diffuse lobe of both is
//!
//! f·cos θi = ρ' · (1/π) · (1/η²) · cos θi · T(θo) · T(θi),   ρ' = ρ / (1 − r·(nonlinear ? ρ : 1))
//!
//! with T the coat's transmittance (1 − Fresnel for the smooth coat, a table for the rough one)
//! and r the coat's reflectance for light diffusely incident from inside (the fit `fdr_int` for
//! the smooth coat, `m_internal_reflectance` from a quadrature for the rough one): the geometric
//! series of bounces between base and coat. The coat's own lobe is the mirror (smooth) or the
//! microfacet lobe F·D·G/(4 cos θo) (rough, Smith's separable G as Mitsuba's `G`), scaled by
//! `specular`.
//!
//! Conventions of [`crate::bsdf`]: the local frame has the normal at +z, `wo` points to the
//! viewer (Mitsuba's `si.wi`), `wi` to the light (Mitsuba's `wo`); eval returns f·cos θi and the
//! solid-angle pdf of the sampler, both 0 unless wo.z > 0 and wi.z > 0 (one-sided, as Mitsuba's
//! `FrontSide` components); the delta coat of `plastic` is not part of eval, and its samples have
//! pdf 0. No active mask: nothing is stored, each lane is its own.

use crate::bsdf::{fresnel_dielectric, BsdfSample};
use crate::lanes::V3;
use crate::sampling::cosine_hemisphere;
use crate::simd::{mask_none, Vb, Vf};
use core::f32::consts::FRAC_1_PI;

/// Per-lane plastic parameters. `fdr_int`: internal diffuse Fresnel reflectance (Mitsuba:
/// `fresnel_diffuse_reflectance(1/η)` for `plastic`, `m_internal_reflectance` from
/// [`roughplastic_tables`] for `roughplastic`); `spec_weight`: Mitsuba's
/// `specular_sampling_weight`. η = int_ior/ext_ior.
#[derive(Clone, Copy, Debug)]
pub struct Plastic {
    pub diffuse: V3,
    pub specular: V3,
    pub eta: Vf,
    pub nonlinear: Vb,
    pub fdr_int: Vf,
    pub spec_weight: Vf,
}

#[inline(always)]
fn splat(x: f32) -> Vf {
    Vf::splat(x)
}

#[inline(always)]
fn v3_zero() -> V3 {
    V3::splat([0.0; 3])
}

#[inline(always)]
fn v3_scale(v: &V3, s: Vf) -> V3 {
    V3::new(v.x * s, v.y * s, v.z * s)
}

/// Mirror direction about +z: (−x, −y, z). Exact.
#[inline(always)]
fn reflect_z(w: &V3) -> V3 {
    V3::new(-w.x, -w.y, w.z)
}

// ------------------------------------------------------------------------------------------
// Setup (scalar, per material)

/// Mitsuba 3's `fresnel_diffuse_reflectance(eta)` (fresnel.h): the fraction of diffuse light
/// that a smooth dielectric interface of relative index `eta` reflects, 2∫₀¹ F(μ, η) μ dμ, by
/// the fits it uses: Egan and Hilgeman 1973 for η < 1 (the quadratic in η plus 0.0636/η), d'Eon
/// and Irving 2011 (a quintic in 1/η) for η ≥ 1. Same coefficients and the same evaluation
/// order (fused multiply-adds, Horner), so the f32 result is Mitsuba's; the fits' own error
/// against the integral is measured in `tests/plastic.rs`.
pub fn fresnel_diffuse_reflectance(eta: f32) -> f32 {
    let inv = 1.0 / eta;
    if eta < 1.0 {
        0.0636f32.mul_add(inv, eta.mul_add(eta.mul_add(-1.4399, 0.7099), 0.6681))
    } else {
        let c = [0.919317f32, -3.4793, 6.75335, -7.80989, 4.98554, -1.36881];
        c.iter().rev().fold(0.0f32, |acc, &k| acc.mul_add(inv, k))
    }
}

/// Mitsuba's `specular_sampling_weight` s̄/(d̄ + s̄), with d̄, s̄ the means of the RGB
/// reflectances (`Texture::mean` of an RGB constant). A material without a specular
/// reflectance passes [1, 1, 1] (Mitsuba's s̄ = 1 default).
pub fn specular_sampling_weight(diffuse: [f32; 3], specular: [f32; 3]) -> f32 {
    let mean = |c: [f32; 3]| (c[0] + c[1] + c[2]) / 3.0;
    let (d, s) = (mean(diffuse), mean(specular));
    s / (d + s)
}

/// Setup (scalar, per material, at scene load): (fdr_int, spec_weight) for smooth plastic,
/// Mitsuba's `m_fdr_int = fresnel_diffuse_reflectance(1/η)` and `m_specular_sampling_weight`.
pub fn plastic_setup(diffuse: [f32; 3], specular: [f32; 3], eta: f32) -> (f32, f32) {
    (
        fresnel_diffuse_reflectance(1.0 / eta),
        specular_sampling_weight(diffuse, specular),
    )
}

// ------------------------------------------------------------------------------------------
// The shared diffuse part

/// ρ' = ρ / (1 − r·ρ) (nonlinear) or ρ / (1 − r): the base's albedo after its inter-reflections
/// with the coat (Mitsuba: `diff /= 1 - (m_nonlinear ? diff * r : r)`).
#[inline(always)]
fn base_albedo(p: &Plastic) -> V3 {
    let one = splat(1.0);
    let r = p.fdr_int;
    let den = |c: Vf| one - p.nonlinear.select(c * r, r);
    V3::new(
        p.diffuse.x / den(p.diffuse.x),
        p.diffuse.y / den(p.diffuse.y),
        p.diffuse.z / den(p.diffuse.z),
    )
}

/// (prob_specular, prob_diffuse) = (F·w, (1 − F)(1 − w)) / their sum, Mitsuba's lobe choice for
/// coat reflectance F (smooth: Fresnel at θo; rough: 1 − T(θo)) and weight w. Where the sum is 0
/// (F = 1 with w = 0, or F = 0 with w = 1: neither lobe carries any energy) both are 0, so that
/// the lane's samples are invalid instead of NaN. Also returns the sum.
#[inline(always)]
fn lobe_probs(f: Vf, w: Vf) -> (Vf, Vf, Vf) {
    let zero = splat(0.0);
    let one = splat(1.0);
    let ps = f * w;
    let pd = (one - f) * (one - w);
    let sum = ps + pd;
    let ok = sum.simd_gt(zero);
    (ok.select(ps / sum, zero), ok.select(pd / sum, zero), sum)
}

// ------------------------------------------------------------------------------------------
// Smooth plastic

/// Smooth plastic's diffuse lobe (Mitsuba `plastic`, `eval_pdf`): f·cos θi =
/// ρ'·cos θi/π·(1/η²)·(1 − F(θo))(1 − F(θi)) and its pdf, the cosine density times the
/// probability of choosing the diffuse lobe (the delta coat is not part of eval). Both 0 unless
/// wo.z > 0 and wi.z > 0.
#[inline]
pub fn plastic_eval(p: &Plastic, wo: &V3, wi: &V3) -> (V3, Vf) {
    let zero = splat(0.0);
    let one = splat(1.0);
    let up = wo.z.simd_gt(zero) & wi.z.simd_gt(zero);
    let fo = fresnel_dielectric(wo.z, p.eta);
    let fi = fresnel_dielectric(wi.z, p.eta);
    let (_, pd, _) = lobe_probs(fo, p.spec_weight);
    let cos_pdf = wi.z * splat(FRAC_1_PI);
    let s = cos_pdf / (p.eta * p.eta) * ((one - fo) * (one - fi));
    let f = v3_scale(&base_albedo(p), s);
    (V3::select(up, f, v3_zero()), up.select(cos_pdf * pd, zero))
}

/// Samples smooth plastic (Mitsuba `plastic::sample`): the delta coat with probability
/// prob_specular (u0 < it), wi the mirror direction, pdf 0, weight specular·F/prob_specular;
/// else the cosine-weighted hemisphere (u1, u2), pdf prob_diffuse·cos θi/π, weight
/// f·cos/pdf. Valid where wo.z > 0 (and the diffuse direction is above the horizon).
///
/// Changed from the plugin: the weights are the quotients with the common factors cancelled,
/// F/prob_specular = sum/w and ρ'(1 − F(θo))(1 − F(θi))/(η² prob_diffuse) =
/// ρ'(1 − F(θi))·sum/((1 − w) η²) with sum = F(θo)w + (1 − F(θo))(1 − w): no division by a
/// small probability that was itself a quotient.
#[inline]
pub fn plastic_sample(p: &Plastic, wo: &V3, u0: Vf, u1: Vf, u2: Vf) -> BsdfSample {
    let zero = splat(0.0);
    let one = splat(1.0);
    let front = wo.z.simd_gt(zero);
    let fo = fresnel_dielectric(wo.z, p.eta);
    let (ps, pd, sum) = lobe_probs(fo, p.spec_weight);
    let spec = u0.simd_lt(ps);
    let (wd, cos_pdf) = cosine_hemisphere(u1, u2);
    let fi = fresnel_dielectric(wd.z, p.eta);
    let w_spec = v3_scale(&p.specular, sum / p.spec_weight);
    let w_diff = v3_scale(
        &base_albedo(p),
        (one - fi) * sum / ((one - p.spec_weight) * (p.eta * p.eta)),
    );
    let diff_ok = cos_pdf.simd_gt(zero) & pd.simd_gt(zero);
    let valid = front & (spec | diff_ok);
    let weight = V3::select(spec, w_spec, w_diff);
    BsdfSample {
        wi: V3::select(spec, reflect_z(wo), wd),
        weight: V3::select(valid, weight, v3_zero()),
        pdf: (valid & !spec).select(cos_pdf * pd, zero),
        valid,
        transmitted: mask_none(),
    }
}

// ------------------------------------------------------------------------------------------
// Gauss–Legendre nodes (for the rough coat's tables)

/// Gauss–Legendre nodes and weights on [−1, 1] for `n` points (n = nodes.len() = weights.len()),
/// ascending, in f64: Newton's iteration on P_n from Tricomi's initial guess
/// cos(π(i + 3/4)/(n + 1/2)), P_n and P_n' by the three-term recurrence, w = 2/((1 − x²)P_n'²)
/// (Abramowitz & Stegun 25.4.29; Golub & Welsch 1969 for the rule). Converges to f64 precision
/// in a few steps for every n used here (≤ 128); the nodes are symmetric by construction.
pub fn gauss_legendre(nodes: &mut [f64], weights: &mut [f64]) {
    let n = nodes.len();
    debug_assert_eq!(n, weights.len());
    let nf = n as f64;
    for i in 0..n.div_ceil(2) {
        let mut x = (core::f64::consts::PI * (i as f64 + 0.75) / (nf + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            // P_0 = 1, P_1 = x, (k+1) P_{k+1} = (2k+1) x P_k − k P_{k−1}.
            let (mut p0, mut p1) = (1.0f64, x);
            for k in 1..n {
                let kf = k as f64;
                let p2 = ((2.0 * kf + 1.0) * x * p1 - kf * p0) / (kf + 1.0);
                p0 = p1;
                p1 = p2;
            }
            // P_n' = n (x P_n − P_{n−1}) / (x² − 1).
            dp = nf * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() <= 1e-16 {
                break;
            }
        }
        let w = 2.0 / ((1.0 - x * x) * dp * dp);
        // x is the i-th largest root: place it and its mirror image.
        nodes[n - 1 - i] = x;
        nodes[i] = -x;
        weights[n - 1 - i] = w;
        weights[i] = w;
    }
    if n % 2 == 1 {
        nodes[n / 2] = 0.0;
    }
}
