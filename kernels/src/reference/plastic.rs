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
    }
}
