//! f64 twins of `plastic.rs`, written as Mitsuba 3's plugins state the model (`plastic.cpp`,
//! `roughplastic.cpp`: the probabilities formed first, weights as f/pdf quotients, the fits of
//! `fresnel.h` term by term) so that they check the kernel's cancelled forms too.

use super::bsdf::{fresnel_dielectric_ref, BsdfSampleRef};
use super::sampling::cosine_hemisphere_ref;
use core::f64::consts::PI;

/// One lane of `plastic::Plastic`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlasticRef {
    pub diffuse: [f64; 3],
    pub specular: [f64; 3],
    pub eta: f64,
    pub nonlinear: bool,
    pub fdr_int: f64,
    pub spec_weight: f64,
}

const ZERO: [f64; 3] = [0.0; 3];

/// Egan & Hilgeman 1973 (η < 1) and d'Eon & Irving 2011 (η ≥ 1), as fresnel.h states them.
pub fn fresnel_diffuse_reflectance_ref(eta: f64) -> f64 {
    if eta < 1.0 {
        -1.4399 * eta * eta + 0.7099 * eta + 0.6681 + 0.0636 / eta
    } else {
        let x = 1.0 / eta;
        0.919317 - 3.4793 * x + 6.75335 * x.powi(2) - 7.80989 * x.powi(3) + 4.98554 * x.powi(4)
            - 1.36881 * x.powi(5)
    }
}

/// The quantity the fits approximate: 2∫₀¹ F(μ, η) μ dμ. Below the critical cosine μc (η < 1)
/// F = 1 and the piece is μc² exactly; above it F has a square-root kink at μc, so the rest is
/// integrated in t = sqrt(μ − μc) (in which cos θt = t·sqrt(2μc + t²)/η is smooth) by composite
/// 24-point Gauss–Legendre on 64 pieces: ~1e-15.
pub fn diffuse_reflectance_integral_ref(eta: f64) -> f64 {
    let (mut x, mut w) = ([0.0; 24], [0.0; 24]);
    crate::plastic::gauss_legendre(&mut x, &mut w);
    let mu_c = if eta < 1.0 {
        (1.0 - eta * eta).sqrt()
    } else {
        0.0
    };
    let t1 = (1.0 - mu_c).sqrt();
    let pieces = 64;
    let mut s = mu_c * mu_c;
    for j in 0..pieces {
        let (lo, hi) = (
            t1 * j as f64 / pieces as f64,
            t1 * (j + 1) as f64 / pieces as f64,
        );
        for q in 0..x.len() {
            let t = 0.5 * (lo + hi) + 0.5 * (hi - lo) * x[q];
            let mu = mu_c + t * t;
            s += 0.5 * (hi - lo) * w[q] * 2.0 * fresnel_dielectric_ref(mu, eta) * mu * 2.0 * t;
        }
    }
    s
}

fn base_albedo_ref(p: &PlasticRef) -> [f64; 3] {
    p.diffuse.map(|d| {
        let r = if p.nonlinear {
            d * p.fdr_int
        } else {
            p.fdr_int
        };
        d / (1.0 - r)
    })
}

/// (prob_specular, prob_diffuse) of Mitsuba's lobe choice for coat reflectance f; both 0 where
/// neither lobe carries energy (see the kernel).
pub fn lobe_probs_ref(f: f64, w: f64) -> (f64, f64) {
    let ps = f * w;
    let pd = (1.0 - f) * (1.0 - w);
    if ps + pd > 0.0 {
        (ps / (ps + pd), pd / (ps + pd))
    } else {
        (0.0, 0.0)
    }
}

/// `plastic::plastic_eval`.
pub fn plastic_eval_ref(p: &PlasticRef, wo: [f64; 3], wi: [f64; 3]) -> ([f64; 3], f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    let fo = fresnel_dielectric_ref(wo[2], p.eta);
    let fi = fresnel_dielectric_ref(wi[2], p.eta);
    let s = wi[2] / PI / (p.eta * p.eta) * (1.0 - fo) * (1.0 - fi);
    let f = base_albedo_ref(p).map(|d| d * s);
    (f, wi[2] / PI * lobe_probs_ref(fo, p.spec_weight).1)
}

/// `plastic::plastic_sample`: weights as Mitsuba forms them (value / probability).
pub fn plastic_sample_ref(
    p: &PlasticRef,
    wo: [f64; 3],
    u0: f64,
    u1: f64,
    u2: f64,
) -> BsdfSampleRef {
    let fo = fresnel_dielectric_ref(wo[2].max(0.0), p.eta);
    let (ps, _) = lobe_probs_ref(fo, p.spec_weight);
    let invalid = |wi| BsdfSampleRef {
        wi,
        weight: ZERO,
        pdf: 0.0,
        valid: false,
        transmitted: false,
        eta: 1.0,
    };
    if u0 < ps {
        let wi = [-wo[0], -wo[1], wo[2]];
        if wo[2] <= 0.0 {
            return invalid(wi);
        }
        return BsdfSampleRef {
            wi,
            weight: p.specular.map(|s| s * fo / ps),
            pdf: 0.0,
            valid: true,
            transmitted: false,
            eta: 1.0,
        };
    }
    let (wi, _) = cosine_hemisphere_ref(u1 as f32, u2 as f32);
    let (f, pdf) = plastic_eval_ref(p, wo, wi);
    if pdf <= 0.0 {
        return invalid(wi);
    }
    BsdfSampleRef {
        wi,
        weight: f.map(|x| x / pdf),
        pdf,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Rough plastic

use super::microfacet::{dot, MicrofacetRef, V};

/// Mitsuba's table cosines max(1e-6, i/63).
pub fn rough_table_mu_ref(i: usize) -> f64 {
    (i as f64 / 63.0).max(1e-6)
}

/// Snell refraction of wi (wi·m = c > 0) through m into relative index η, Mitsuba's
/// `refract(wi, m, cos_theta_t, eta_ti)` written through sin θt: wt = −wi/η + (c/η − cos θt)m,
/// None under TIR.
fn refract_ref(wi: V, m: V, eta: f64) -> Option<V> {
    let c = dot(wi, m);
    let sin2 = (1.0 - c * c) / (eta * eta);
    if sin2 >= 1.0 {
        return None;
    }
    let ct = (1.0 - sin2).sqrt();
    Some(core::array::from_fn(|k| {
        -wi[k] / eta + (c / eta - ct) * m[k]
    }))
}

/// The integrand of Mitsuba's `eval_transmittance` at the visible normal m of wi.
pub fn transmittance_integrand_ref(mf: &MicrofacetRef, wi: V, m: V, eta: f64) -> f64 {
    let c = dot(wi, m);
    match refract_ref(wi, m, eta) {
        Some(wt) if wt[2] * wi[2] < 0.0 => {
            mf.smith_g1(wt, m) * (1.0 - fresnel_dielectric_ref(c, eta))
        }
        _ => 0.0,
    }
}

/// The integrand of Mitsuba's `eval_reflectance` at the visible normal m of wi.
pub fn reflectance_integrand_ref(mf: &MicrofacetRef, wi: V, m: V, eta: f64) -> f64 {
    let c = dot(wi, m);
    let wr: V = core::array::from_fn(|k| 2.0 * c * m[k] - wi[k]);
    if wr[2] <= 0.0 || wi[2] <= 0.0 {
        return 0.0;
    }
    mf.smith_g1(wr, m) * fresnel_dielectric_ref(c, eta)
}

/// The product n-point Gauss–Legendre rule over the sampler's unit square, in f64 with the
/// twin sampler: what `plastic::roughplastic_tables` computes.
pub fn rough_rule_ref(
    mf: &MicrofacetRef,
    wi: V,
    eta: f64,
    n: usize,
    integrand: fn(&MicrofacetRef, V, V, f64) -> f64,
) -> f64 {
    let (mut x, mut w) = ([0.0; 128], [0.0; 128]);
    crate::plastic::gauss_legendre(&mut x[..n], &mut w[..n]);
    let mut s = 0.0;
    for k in 0..n {
        for j in 0..n {
            let (m, _) = mf.sample_visible(wi, 0.5 * x[j] + 0.5, 0.5 * x[k] + 0.5);
            s += integrand(mf, wi, m, eta) * w[j] * w[k] * 0.25;
        }
    }
    s
}

/// The tables of `plastic::roughplastic_tables` by the same rule in f64: (T(μ_i), r).
/// `n_t`, `n_r`: the rules' sizes (`plastic::rough_t_rule`, `rough_r_rule`).
pub fn roughplastic_tables_ref(
    alpha: f64,
    beckmann: bool,
    eta: f64,
    n_t: usize,
    n_r: usize,
) -> ([f64; 64], f64) {
    let mf = MicrofacetRef::new(alpha, alpha, beckmann);
    let mut t = [0.0; 64];
    let mut r = 0.0;
    for (i, ti) in t.iter_mut().enumerate() {
        let mu = rough_table_mu_ref(i);
        let wi = [(1.0 - mu * mu).sqrt(), 0.0, mu];
        *ti = rough_rule_ref(&mf, wi, eta, n_t, transmittance_integrand_ref);
        r += rough_rule_ref(&mf, wi, 1.0 / eta, n_r, reflectance_integrand_ref) * mu;
    }
    (t, r / 64.0 * 2.0)
}

/// The quantity itself, by brute force over the microfacet normals rather than through the
/// sampler: ∫ D_wi(m)·integrand(m) dω_m with the visible-normal density
/// D_wi(m) = G1(wi, m)·max(0, wi·m)·D(m)/cos θi, in (θm, φm) by composite 8-point
/// Gauss–Legendre on `pieces_t` × `pieces_p` cells (θm on [0, π/2), φm on [0, π] doubled: wi
/// lies in the xz plane, so the integrand is even in φm).
pub fn rough_brute_ref(
    mf: &MicrofacetRef,
    wi: V,
    eta: f64,
    integrand: fn(&MicrofacetRef, V, V, f64) -> f64,
    pieces_t: usize,
    pieces_p: usize,
) -> f64 {
    use core::f64::consts::FRAC_PI_2;
    let (mut x, mut w) = ([0.0; 8], [0.0; 8]);
    crate::plastic::gauss_legendre(&mut x, &mut w);
    let mut s = 0.0;
    for a in 0..pieces_t {
        let (t0, t1) = (
            FRAC_PI_2 * a as f64 / pieces_t as f64,
            FRAC_PI_2 * (a + 1) as f64 / pieces_t as f64,
        );
        for qa in 0..8 {
            let th = 0.5 * (t0 + t1) + 0.5 * (t1 - t0) * x[qa];
            let wt = 0.5 * (t1 - t0) * w[qa] * th.sin();
            for b in 0..pieces_p {
                let (p0, p1) = (
                    PI * b as f64 / pieces_p as f64,
                    PI * (b + 1) as f64 / pieces_p as f64,
                );
                for qb in 0..8 {
                    let ph = 0.5 * (p0 + p1) + 0.5 * (p1 - p0) * x[qb];
                    let m = [th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()];
                    let pdf = mf.pdf_visible(wi, m);
                    if pdf > 0.0 {
                        s += 2.0 * wt * 0.5 * (p1 - p0) * w[qb] * pdf * integrand(mf, wi, m, eta);
                    }
                }
            }
        }
    }
    s
}

fn lerp_table_ref(t: &[f64; 64], c: f64) -> f64 {
    let x = c.clamp(0.0, 1.0) * 63.0;
    let k = (x as usize).min(62);
    t[k] + (t[k + 1] - t[k]) * (x - k as f64)
}

/// `plastic::roughplastic_eval` in the plugin's form: the half vector normalised, D·G·F
/// over 4 cos θo, the probabilities formed first. `t` is the lane's table, `p.fdr_int` the
/// internal reflectance.
pub fn roughplastic_eval_ref(
    p: &PlasticRef,
    mf: &MicrofacetRef,
    t: &[f64; 64],
    wo: V,
    wi: V,
) -> ([f64; 3], f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    let hs: V = core::array::from_fn(|k| wo[k] + wi[k]);
    let l = dot(hs, hs).sqrt();
    let h = hs.map(|x| x / l);
    let d = mf.d(h);
    let f = fresnel_dielectric_ref(dot(wo, h), p.eta);
    let spec = f * d * mf.g(wo, wi, h) / (4.0 * wo[2]);
    let (t_o, t_i) = (lerp_table_ref(t, wo[2]), lerp_table_ref(t, wi[2]));
    let base = base_albedo_ref(p);
    let value = core::array::from_fn(|k| {
        p.specular[k] * spec + base[k] / PI / (p.eta * p.eta) * wi[2] * t_o * t_i
    });
    (value, roughplastic_pdf_ref(p, mf, t, wo, wi))
}

/// The density `plastic::roughplastic_sample` draws wi from, over the whole sphere (0 below
/// the horizon: under it neither lobe is counted, the coat's lost mass is not part of it).
pub fn roughplastic_pdf_ref(
    p: &PlasticRef,
    mf: &MicrofacetRef,
    t: &[f64; 64],
    wo: V,
    wi: V,
) -> f64 {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return 0.0;
    }
    let (ps, pd) = lobe_probs_ref(1.0 - lerp_table_ref(t, wo[2]), p.spec_weight);
    let hs: V = core::array::from_fn(|k| wo[k] + wi[k]);
    let l = dot(hs, hs).sqrt();
    let h = hs.map(|x| x / l);
    ps * mf.d(h) * mf.smith_g1(wo, h) / (4.0 * wo[2]) + pd * wi[2] / PI
}

/// The density of the sampler's raw draws over the whole sphere, for the chi-square test:
/// prob_specular times the reflected visible-normal density (which puts mass under the horizon
/// too), plus prob_diffuse·cos θi/π.
pub fn roughplastic_draw_pdf_ref(
    p: &PlasticRef,
    mf: &MicrofacetRef,
    t: &[f64; 64],
    wo: V,
    wi: V,
) -> f64 {
    let (ps, pd) = lobe_probs_ref(1.0 - lerp_table_ref(t, wo[2]), p.spec_weight);
    let hs: V = core::array::from_fn(|k| wo[k] + wi[k]);
    let l = dot(hs, hs).sqrt();
    let mut s = pd * wi[2].max(0.0) / PI;
    if l > 0.0 {
        let h = hs.map(|x| x / l);
        let oh = dot(wo, h);
        if oh > 0.0 {
            s += ps * mf.pdf_visible(wo, h) / (4.0 * oh);
        }
    }
    s
}

/// `plastic::roughplastic_sample` with the twin sampler: weight = f/pdf.
#[allow(clippy::too_many_arguments)]
pub fn roughplastic_sample_ref(
    p: &PlasticRef,
    mf: &MicrofacetRef,
    t: &[f64; 64],
    wo: V,
    u0: f64,
    u1: f64,
    u2: f64,
) -> BsdfSampleRef {
    let (ps, _) = lobe_probs_ref(1.0 - lerp_table_ref(t, wo[2].max(0.0)), p.spec_weight);
    let wi = if wo[2] > 0.0 && u0 < ps {
        let (m, _) = mf.sample_visible(wo, u1, u2);
        let c = dot(wo, m);
        core::array::from_fn(|k| 2.0 * c * m[k] - wo[k])
    } else {
        cosine_hemisphere_ref(u1 as f32, u2 as f32).0
    };
    let (f, pdf) = roughplastic_eval_ref(p, mf, t, wo, wi);
    if pdf <= 0.0 {
        return BsdfSampleRef {
            wi,
            weight: ZERO,
            pdf: 0.0,
            valid: false,
            transmitted: false,
            eta: 1.0,
        };
    }
    BsdfSampleRef {
        wi,
        weight: f.map(|x| x / pdf),
        pdf,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}
