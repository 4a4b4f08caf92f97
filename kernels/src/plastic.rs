//! Mitsuba 3's `plastic` and `roughplastic` BSDFs: a dielectric coat (smooth, or a GGX/Beckmann
//! microfacet interface) over a Lambertian base, with the base's internal scattering under the
//! coat summed in closed form.
//!
//! The model is Mitsuba 3's (`src/bsdfs/plastic.cpp`, `src/bsdfs/roughplastic.cpp`; the tables
//! of `include/mitsuba/render/microfacet.h`, `eval_reflectance`/`eval_transmittance`, and
//! `fresnel_diffuse_reflectance` of `include/mitsuba/render/fresnel.h`), carried over from
//! Mitsuba 0.5's plugins of the same names. The diffuse lobe of both is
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
use crate::microfacet::Microfacet;
use crate::sampling::cosine_hemisphere;
use crate::simd::{bits, mask_all, mask_none, Vb, Vf, Vu, LANES};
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
        eta: splat(1.0),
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

// ------------------------------------------------------------------------------------------
// Rough plastic: the tables

/// Resolution of the external-transmittance table over cos θ (Mitsuba's
/// `MI_ROUGH_TRANSMITTANCE_RES`): entry i holds T(μ_i), μ_i = max(1e-6, i/63).
pub const ROUGH_T_RES: usize = 64;

/// Largest Gauss–Legendre rule the tables use.
const GL_MAX: usize = 128;

/// Points per axis of the product rule for the external transmittance at relative index η:
/// Mitsuba's `eval_transmittance` resolution, 32 where η > 1, else 128 (the η < 1 side has
/// total internal reflection, a kink in the integrand).
pub fn rough_t_rule(eta: f32) -> usize {
    if eta > 1.0 {
        32
    } else {
        128
    }
}

/// Points per axis for the internal reflectance (`eval_reflectance` at 1/η): 32 where 1/η > 1
/// as Mitsuba, else 64 where Mitsuba takes 128. Changed for speed: the 128² rule is 94% of
/// the setup's work, and with 64² a material's tables take 10–16 ms of CPU time (measured in
/// tests/plastic.rs on the project's AVX-512 machine; about 3.5× that with 128²). The internal
/// reflectance stays within 3e-5 of the brute-force value and of Mitsuba 3.9.1's own for GGX
/// (5e-5), measured in tests/plastic.rs: the base's albedo ρ/(1 − r) moves by ≤ 1e-4
/// relative.
pub fn rough_r_rule(eta: f32) -> usize {
    if 1.0 / eta > 1.0 {
        32
    } else {
        64
    }
}

/// The `n`-point rule of Mitsuba's `eval_reflectance`/`eval_transmittance` on [0, 1]: nodes
/// mapped in f32 (`fmadd(node, .5, .5)`), weights halved per axis (the product rule's
/// w_j·w_k/4).
fn gl_rule(n: usize, u: &mut [f32; GL_MAX], w: &mut [f32; GL_MAX]) {
    let (mut x, mut wx) = ([0.0f64; GL_MAX], [0.0f64; GL_MAX]);
    gauss_legendre(&mut x[..n], &mut wx[..n]);
    for j in 0..n {
        u[j] = (x[j] as f32).mul_add(0.5, 0.5);
        w[j] = (wx[j] * 0.5) as f32;
    }
}

/// Fresnel reflectance at incidence cosine c ≥ 0 into relative index η and the refracted
/// direction's cos θt = −sqrt(1 − (1 − c²)/η²) (≤ 0: below the interface; 0 under TIR),
/// for Mitsuba's `refract(wi, m, cos_theta_t, eta_ti)`.
#[inline(always)]
fn fresnel_cos_t(c: Vf, eta: Vf) -> (Vf, Vf) {
    let one = splat(1.0);
    let f = fresnel_dielectric(c, eta);
    let s2 = (one - c * c) / (eta * eta);
    (f, -(one - s2).max(splat(0.0)).sqrt())
}

/// The product Gauss–Legendre rule (nodes `u`, weights `w` per axis) over the visible-normal
/// sampler's unit square for direction wi: Σ_jk w_j w_k·f(m_jk, wi·m_jk), m_jk =
/// `sample_visible(wi, u_j, u_k)` — the loop of Mitsuba's `eval_reflectance` and
/// `eval_transmittance` (microfacet.h). LANES nodes per call along the first coordinate, one
/// row of the second at a time, each row's f32 sum (≤ 128/LANES terms) added in f64.
#[inline(always)]
fn visible_normal_quad(
    mf: &Microfacet,
    wi: &V3,
    u: &[f32],
    w: &[f32],
    f: impl Fn(&V3, Vf) -> Vf,
) -> f64 {
    let n = u.len();
    let mut total = 0.0f64;
    for k in 0..n {
        let mut row = splat(0.0);
        for j in (0..n).step_by(LANES) {
            let (m, _) = mf.sample_visible(wi, crate::simd::load(&u[j..]), splat(u[k]));
            row = f(&m, wi.dot(m)).mul_add(crate::simd::load(&w[j..]), row);
        }
        total += (row * splat(w[k]))
            .as_array()
            .iter()
            .map(|&x| x as f64)
            .sum::<f64>();
    }
    total
}

/// Mitsuba's `eval_transmittance(distr, wi, eta)` for one direction: the rule over
/// G1(wt, m)·(1 − F(wi·m)), wt the refraction of wi through the sampled m, counted where wt
/// leaves on the other side. The integral is the coat's transmittance into the base, masking
/// of the refracted ray included (the visible-normal density carries G1(wi) and wi·m/cos θi).
fn transmittance_quad(mf: &Microfacet, wi: [f32; 3], eta: f32, u: &[f32], w: &[f32]) -> f64 {
    let wv = V3::splat(wi);
    let (eta_v, eta_ti) = (splat(eta), splat(1.0 / eta));
    visible_normal_quad(mf, &wv, u, w, |m, c| {
        let (f, cos_t) = fresnel_cos_t(c, eta_v);
        // refract(wi, m, cos θt, η_ti) = m·(c·η_ti + cos θt) − wi·η_ti.
        let wt = m.mul_add(c.mul_add(eta_ti, cos_t), -(wv * eta_ti));
        let val = mf.smith_g1(&wt, m) * (splat(1.0) - f);
        (wt.z * wv.z).simd_lt(splat(0.0)).select(val, splat(0.0))
    })
}

/// Mitsuba's `eval_reflectance(distr, wi, eta)` for one direction: the rule over
/// G1(wr, m)·F(wi·m), wr the mirror of wi about m, counted where wr is above the surface.
fn reflectance_quad(mf: &Microfacet, wi: [f32; 3], eta: f32, u: &[f32], w: &[f32]) -> f64 {
    let wv = V3::splat(wi);
    let eta_v = splat(eta);
    visible_normal_quad(mf, &wv, u, w, |m, c| {
        let wr = m.mul_add(c + c, -wv);
        let val = mf.smith_g1(&wr, m) * fresnel_dielectric(c, eta_v);
        wr.z.simd_gt(splat(0.0)).select(val, splat(0.0))
    })
}

/// The table's cosines, Mitsuba's `max(1e-6, linspace(0, 1, 64))` in f32.
#[inline]
pub fn rough_table_mu(i: usize) -> f32 {
    (i as f32 * (1.0 / (ROUGH_T_RES - 1) as f32)).max(1e-6)
}

/// Setup (scalar, per material, at scene load; no allocation: fills `external_t`): returns the
/// internal reflectance (Mitsuba's `m_internal_reflectance`) and fills the table
/// (`m_external_transmittance`), as roughplastic.cpp's `parameters_changed`:
/// T(μ_i) = eval_transmittance(wi_i, η) for wi_i = (sqrt(1 − μ_i²), 0, μ_i), and
/// r = 2·mean_i(eval_reflectance(wi_i, 1/η)·μ_i) — Mitsuba's 64-point average of the
/// coat's internal reflectance over cos θ, kept as it is (not a better quadrature of the
/// same integral) because the image must match Mitsuba's; the inner rule of that average is
/// smaller than Mitsuba's ([`rough_r_rule`]). α is raised to 1e-4 as Mitsuba's
/// `MicrofacetDistribution` does.
///
/// The sampler is `Microfacet::sample_visible`: for Beckmann that is Mitsuba's own map of
/// the unit square (Jakob's inversion), for GGX Heitz 2018's polar form where Mitsuba uses
/// its concentric variant, so GGX tables differ from Mitsuba's by the two rules' quadrature
/// errors only (≤ 3.6e-4 at α 0.2–0.4, Mitsuba's concentric map being the less accurate rule;
/// measured in tests/plastic.rs). Beckmann tables differ from Mitsuba's by its G1 too: Mitsuba
/// uses Walter's rational fit, `Microfacet::smith_g1` the exact form (≤ 2.5e-4 at α 0.3, 1e-6
/// at α ≤ 0.2). Cost: 64 × (32² + 64²) visible-normal samples for η > 1, LANES at a time.
pub fn roughplastic_tables(
    alpha: f32,
    beckmann: bool,
    eta: f32,
    external_t: &mut [f32; ROUGH_T_RES],
) -> f32 {
    let a = splat(alpha.max(1e-4));
    let mf = Microfacet {
        alpha_u: a,
        alpha_v: a,
        beckmann: if beckmann { mask_all() } else { mask_none() },
    };
    let (mut ut, mut wt) = ([0.0f32; GL_MAX], [0.0f32; GL_MAX]);
    let nt = rough_t_rule(eta);
    gl_rule(nt, &mut ut, &mut wt);
    let inv_eta = 1.0 / eta;
    let (mut ur, mut wr) = ([0.0f32; GL_MAX], [0.0f32; GL_MAX]);
    let nr = rough_r_rule(eta);
    gl_rule(nr, &mut ur, &mut wr);
    let mut r_sum = 0.0f64;
    for (i, t) in external_t.iter_mut().enumerate() {
        let mu = rough_table_mu(i);
        let wi = [(1.0 - mu * mu).sqrt(), 0.0, mu];
        *t = transmittance_quad(&mf, wi, eta, &ut[..nt], &wt[..nt]) as f32;
        r_sum += reflectance_quad(&mf, wi, inv_eta, &ur[..nr], &wr[..nr]) * mu as f64;
    }
    (r_sum / ROUGH_T_RES as f64 * 2.0) as f32
}

// ------------------------------------------------------------------------------------------
// Rough plastic: eval and sample

/// Mitsuba's `lerp_gather` of the lane's table at cosine c: x = 63c, i = min(⌊x⌋, 62),
/// T = lerp(T_i, T_{i+1}, x − i). c is clamped to [0, 1] first (garbage lanes stay in
/// bounds; for the valid cosines it changes nothing). One scalar load pair per lane.
#[inline(always)]
fn lerp_table(tables: &[[f32; ROUGH_T_RES]], table: Vu, c: Vf) -> Vf {
    let x = c.max(splat(0.0)).min(splat(1.0)) * splat((ROUGH_T_RES - 1) as f32);
    let xs = x.to_array();
    let ts = table.to_array();
    let out: [f32; LANES] = core::array::from_fn(|l| {
        let k = (xs[l] as usize).min(ROUGH_T_RES - 2);
        let t = &tables[ts[l] as usize];
        let f = xs[l] - k as f32;
        (t[k + 1] - t[k]).mul_add(f, t[k])
    });
    Vf::new(out)
}

/// Both lobes of roughplastic at (wo, wi), with the viewer's transmittance t_o already
/// looked up: (f·cos θi, pdf). Mitsuba `roughplastic::eval_pdf`.
#[inline(always)]
fn rough_eval_with(
    p: &Plastic,
    mf: &Microfacet,
    tables: &[[f32; ROUGH_T_RES]],
    table: Vu,
    t_o: Vf,
    wo: &V3,
    wi: &V3,
) -> (V3, Vf) {
    let zero = splat(0.0);
    let one = splat(1.0);
    let up = wo.z.simd_gt(zero) & wi.z.simd_gt(zero);
    let (ps, pd, _) = lobe_probs(one - t_o, p.spec_weight);
    // The coat: F·D·G/(4 cos θo), G = G1(wo)·G1(wi) (Mitsuba's separable `G`).
    let hs = *wo + *wi;
    let h = hs * (one / hs.length_squared().sqrt());
    let d = mf.d(&h);
    let g1o = mf.smith_g1(wo, &h);
    let g1i = mf.smith_g1(wi, &h);
    let f = fresnel_dielectric(wo.dot(h), p.eta);
    let q = d * g1o / (splat(4.0) * wo.z);
    let spec = v3_scale(&p.specular, f * g1i * q);
    // The base: ρ'·(1/π)(1/η²)·cos θi·t_o·t_i.
    let t_i = lerp_table(tables, table, wi.z);
    let cos_pdf = wi.z * splat(FRAC_1_PI);
    let diff = v3_scale(&base_albedo(p), cos_pdf / (p.eta * p.eta) * (t_o * t_i));
    let pdf = ps.mul_add(q, pd * cos_pdf);
    (V3::select(up, spec + diff, v3_zero()), up.select(pdf, zero))
}

/// Rough plastic (Mitsuba `roughplastic`, `eval_pdf` with `sample_visible = true`): f·cos θi
/// is the coat's specular·F(wo·h)·D(h)·G1(wo, h)·G1(wi, h)/(4 cos θo) plus the base's
/// ρ'·cos θi/π·(1/η²)·T(θo)·T(θi), h = normalize(wo + wi), T the lane's external-transmittance
/// table (`tables[table[lane]]`, a gather; lanes of other materials pass a valid index, e.g.
/// 0), ρ' with `p.fdr_int` = the internal reflectance from [`roughplastic_tables`]. The pdf is
/// prob_specular·D(h)·G1(wo, h)/(4 cos θo) plus prob_diffuse·cos θi/π, with prob_specular ∝
/// (1 − T(θo))·w and prob_diffuse ∝ T(θo)·(1 − w). Both 0 unless wo.z > 0 and wi.z > 0.
#[inline]
pub fn roughplastic_eval(
    p: &Plastic,
    mf: &Microfacet,
    tables: &[[f32; ROUGH_T_RES]],
    table: Vu,
    wo: &V3,
    wi: &V3,
) -> (V3, Vf) {
    let t_o = lerp_table(tables, table, wo.z);
    rough_eval_with(p, mf, tables, table, t_o, wo, wi)
}

/// Samples rough plastic (Mitsuba `roughplastic::sample`): the coat's visible normals
/// (`Microfacet::sample_visible(wo, u1, u2)`, wi the mirror of wo about m) with probability
/// prob_specular (u0 < it), else the cosine-weighted hemisphere (u1, u2); pdf and weight are
/// the mixture's (`roughplastic_eval` at the drawn wi: weight = f·cos/pdf). Samples under the
/// horizon are invalid (weight 0), as in Mitsuba where their pdf is 0.
#[allow(clippy::too_many_arguments)] // The API the shading stage calls: material, tables, wo, uniforms.
#[inline]
pub fn roughplastic_sample(
    p: &Plastic,
    mf: &Microfacet,
    tables: &[[f32; ROUGH_T_RES]],
    table: Vu,
    wo: &V3,
    u0: Vf,
    u1: Vf,
    u2: Vf,
) -> BsdfSample {
    let zero = splat(0.0);
    let one = splat(1.0);
    let front = wo.z.simd_gt(zero);
    let t_o = lerp_table(tables, table, wo.z);
    let (ps, _, _) = lobe_probs(one - t_o, p.spec_weight);
    let spec = u0.simd_lt(ps) & front;
    // Each lobe's sampler runs only if some lane takes it (as Mitsuba's `any_or` branches).
    let ws = if bits(spec) != 0 {
        let (m, _) = mf.sample_visible(wo, u1, u2);
        let c = wo.dot(m);
        m.mul_add(c + c, -*wo)
    } else {
        v3_zero()
    };
    let wd = if bits(!spec) != 0 {
        cosine_hemisphere(u1, u2).0
    } else {
        v3_zero()
    };
    let wi = V3::select(spec, ws, wd);
    let (f, pdf) = rough_eval_with(p, mf, tables, table, t_o, wo, &wi);
    let valid = front & pdf.simd_gt(zero);
    let weight = V3::new(f.x / pdf, f.y / pdf, f.z / pdf);
    BsdfSample {
        wi,
        weight: V3::select(valid, weight, v3_zero()),
        pdf: valid.select(pdf, zero),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}
