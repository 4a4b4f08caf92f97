//! f64 twins of `bsdf.rs`, written from the textbook forms (tan θ in Smith's Λ, the normalised
//! half vector, D with α² − 1, Snell's law through sin θt, the Fresnel equations with cos θt)
//! so that they check the kernel's rewrites too. Uniforms are the kernel's f32 values as f64.

use super::sampling::{cosine_hemisphere_ref, onb_ref};
use core::f64::consts::PI;

/// One sample, as `bsdf::BsdfSample` for one lane.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfSampleRef {
    pub wi: [f64; 3],
    pub weight: [f64; 3],
    pub pdf: f64,
    pub valid: bool,
    pub transmitted: bool,
    /// η_t/η_i crossed by wi: 1 for reflection.
    pub eta: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    a.map(|x| x * s)
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / dot(a, a).sqrt())
}

fn max3(a: [f64; 3]) -> f64 {
    a[0].max(a[1]).max(a[2])
}

fn reflect_z(w: [f64; 3]) -> [f64; 3] {
    [-w[0], -w[1], w[2]]
}

const ZERO: [f64; 3] = [0.0; 3];

fn invalid(wi: [f64; 3]) -> BsdfSampleRef {
    BsdfSampleRef {
        wi,
        weight: ZERO,
        pdf: 0.0,
        valid: false,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Lambert

pub fn lambert_eval_ref(rho: [f64; 3], wi: [f64; 3]) -> ([f64; 3], f64) {
    if wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    (scale(rho, wi[2] / PI), wi[2] / PI)
}

pub fn lambert_sample_ref(rho: [f64; 3], u1: f64, u2: f64) -> BsdfSampleRef {
    let (wi, pdf) = cosine_hemisphere_ref(u1 as f32, u2 as f32);
    if pdf <= 0.0 {
        return invalid(wi);
    }
    let (f, p) = lambert_eval_ref(rho, wi);
    BsdfSampleRef {
        wi,
        weight: f.map(|x| x / p),
        pdf: p,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Phong

pub fn phong_spec_prob_ref(kd: [f64; 3], ks: [f64; 3]) -> f64 {
    let (d, s) = (max3(kd), max3(ks));
    if d + s > 0.0 {
        s / (d + s)
    } else {
        0.0
    }
}

/// The specular lobe's normalised density (b+1)/(2π)·max(0, cos α)^b about r(wo), over the
/// whole sphere (its mass under the horizon included).
pub fn phong_spec_density_ref(b: f64, wo: [f64; 3], wi: [f64; 3]) -> f64 {
    let ca = dot(reflect_z(wo), wi);
    if ca <= 0.0 {
        0.0
    } else {
        (b + 1.0) / (2.0 * PI) * ca.powf(b)
    }
}

/// f·cos θi and the pdf of the valid (upper-hemisphere) samples; see `bsdf::phong_eval`.
pub fn phong_eval_ref(
    kd: [f64; 3],
    ks: [f64; 3],
    b: f64,
    wo: [f64; 3],
    wi: [f64; 3],
) -> ([f64; 3], f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    let ca = dot(reflect_z(wo), wi).max(0.0);
    let lobe = if ca > 0.0 { ca.powf(b) } else { 0.0 };
    let f: [f64; 3] = core::array::from_fn(|k| kd[k] / PI + ks[k] * (b + 2.0) / (2.0 * PI) * lobe);
    (scale(f, wi[2]), phong_pdf_ref(kd, ks, b, wo, wi))
}

/// The density `phong_sample` draws wi from, over the whole sphere (for the statistical tests:
/// under the horizon only the specular lobe contributes).
pub fn phong_pdf_ref(kd: [f64; 3], ks: [f64; 3], b: f64, wo: [f64; 3], wi: [f64; 3]) -> f64 {
    let ps = phong_spec_prob_ref(kd, ks);
    (1.0 - ps) * wi[2].max(0.0) / PI + ps * phong_spec_density_ref(b, wo, wi)
}

pub fn phong_sample_ref(
    kd: [f64; 3],
    ks: [f64; 3],
    b: f64,
    wo: [f64; 3],
    u0: f64,
    u1: f64,
    u2: f64,
) -> BsdfSampleRef {
    let wi = if u0 < phong_spec_prob_ref(kd, ks) {
        // cos α = (1 − u1)^(1/(b+1)) (inverting the lobe's CDF in cos α), φ = 2π u2.
        let x = (-u1).ln_1p() / (b + 1.0);
        let ca = x.exp();
        // sin α from 1 − cos²α = −expm1(2x) (f64 also loses bits in 1 − cos² near b = 1000).
        let sa = (-(2.0 * x).exp_m1()).max(0.0).sqrt();
        let phi = 2.0 * PI * u2;
        let r = reflect_z(wo);
        let (t, bt) = onb_ref(r);
        let l = [sa * phi.cos(), sa * phi.sin(), ca];
        core::array::from_fn(|k| l[0] * t[k] + l[1] * bt[k] + l[2] * r[k])
    } else {
        cosine_hemisphere_ref(u1 as f32, u2 as f32).0
    };
    let (f, p) = phong_eval_ref(kd, ks, b, wo, wi);
    if p <= 0.0 {
        return invalid(wi);
    }
    BsdfSampleRef {
        wi,
        weight: f.map(|x| x / p),
        pdf: p,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Mirror

pub fn mirror_sample_ref(r: [f64; 3], wo: [f64; 3]) -> BsdfSampleRef {
    let valid = wo[2] > 0.0;
    BsdfSampleRef {
        wi: reflect_z(wo),
        weight: if valid { r } else { ZERO },
        pdf: 0.0,
        valid,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Dielectric

/// The Fresnel equations (Hecht, Optics, §4.6) with Snell's law sin θt = sin θi/η:
/// rs = (cos i − η cos t)/(cos i + η cos t), rp = (η cos i − cos t)/(η cos i + cos t),
/// R = (rs² + rp²)/2; 1 when sin θt ≥ 1. eta = η_t/η_i.
pub fn fresnel_dielectric_ref(cos_i: f64, eta: f64) -> f64 {
    let c = cos_i.clamp(0.0, 1.0);
    let sin_t2 = (1.0 - c * c) / (eta * eta);
    if sin_t2 >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - sin_t2).sqrt();
    let rs = (c - eta * ct) / (c + eta * ct);
    let rp = (eta * c - ct) / (eta * c + ct);
    0.5 * (rs * rs + rp * rp)
}

/// Transmittance from the Fresnel transmission amplitudes, independently of R:
/// T = (η cos t / cos i)·(ts² + tp²)/2, ts = 2 cos i/(cos i + η cos t),
/// tp = 2 cos i/(η cos i + cos t). R + T = 1 is then a test of both.
pub fn fresnel_transmittance_ref(cos_i: f64, eta: f64) -> f64 {
    let c = cos_i.clamp(0.0, 1.0);
    let sin_t2 = (1.0 - c * c) / (eta * eta);
    if sin_t2 >= 1.0 || c == 0.0 {
        return 0.0;
    }
    let ct = (1.0 - sin_t2).sqrt();
    let ts = 2.0 * c / (c + eta * ct);
    let tp = 2.0 * c / (eta * c + ct);
    eta * ct / c * 0.5 * (ts * ts + tp * tp)
}

/// See `bsdf::dielectric_sample`: eta = η_inside/η_outside, inside is −z.
pub fn dielectric_sample_ref(eta: f64, wo: [f64; 3], u: f64) -> BsdfSampleRef {
    if wo[2] == 0.0 {
        return invalid(reflect_z(wo));
    }
    let inside = wo[2] < 0.0;
    let eta_rel = if inside { 1.0 / eta } else { eta };
    let c = wo[2].abs();
    let r = fresnel_dielectric_ref(c, eta_rel);
    if u < r {
        return BsdfSampleRef {
            wi: reflect_z(wo),
            weight: [1.0; 3],
            pdf: 0.0,
            valid: true,
            transmitted: false,
            eta: 1.0,
        };
    }
    // Snell: wi = −wo/η + (cos i/η − cos t)·n_f, n_f the normal on wo's side.
    let nf = [0.0, 0.0, wo[2].signum()];
    let ct = (1.0 - (1.0 - c * c) / (eta_rel * eta_rel)).max(0.0).sqrt();
    let k = c / eta_rel - ct;
    let wi = core::array::from_fn(|i| -wo[i] / eta_rel + k * nf[i]);
    let w = 1.0 / (eta_rel * eta_rel);
    BsdfSampleRef {
        wi,
        weight: [w; 3],
        pdf: 0.0,
        valid: true,
        transmitted: true,
        eta: eta_rel,
    }
}

// ------------------------------------------------------------------------------------------
// GGX

pub const GGX_ALPHA_MIN_REF: f64 = 1e-4;

/// Trowbridge–Reitz D(h) = α²/(π (cos²θh (α² − 1) + 1)²) for unit h, 0 for h.z ≤ 0.
pub fn ggx_d_ref(alpha: f64, h: [f64; 3]) -> f64 {
    if h[2] <= 0.0 {
        return 0.0;
    }
    let a2 = alpha * alpha;
    let c2 = h[2] * h[2];
    let k = c2 * (a2 - 1.0) + 1.0;
    a2 / (PI * k * k)
}

/// Smith Λ(w) = (−1 + sqrt(1 + α² tan²θ))/2.
pub fn ggx_lambda_ref(alpha: f64, w: [f64; 3]) -> f64 {
    let c2 = w[2] * w[2];
    let tan2 = (1.0 - c2).max(0.0) / c2;
    0.5 * (-1.0 + (1.0 + alpha * alpha * tan2).sqrt())
}

fn schlick_ref(f0: [f64; 3], c: f64) -> [f64; 3] {
    let m = (1.0 - c).clamp(0.0, 1.0);
    f0.map(|f| f + (1.0 - f) * m.powi(5))
}

/// f·cos θi = F D G2/(4 cos θo) and the VNDF pdf; see `bsdf::ggx_eval`.
pub fn ggx_eval_ref(f0: [f64; 3], alpha: f64, wo: [f64; 3], wi: [f64; 3]) -> ([f64; 3], f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    let alpha = alpha.max(GGX_ALPHA_MIN_REF);
    let h = normalize(core::array::from_fn(|k| wo[k] + wi[k]));
    let d = ggx_d_ref(alpha, h);
    let g2 = 1.0 / (1.0 + ggx_lambda_ref(alpha, wo) + ggx_lambda_ref(alpha, wi));
    let f = schlick_ref(f0, dot(wo, h));
    let s = d * g2 / (4.0 * wo[2]);
    (scale(f, s), ggx_pdf_ref(alpha, wo, wi))
}

/// The density `ggx_sample` draws wi from, over the whole sphere: the visible-normal density
/// D_wo(h) = G1(wo)·max(0, wo·h)·D(h)/cos θo times the reflection Jacobian 1/(4 wo·h)
/// (Heitz 2018, eq. 17), for h = normalize(wo + wi).
pub fn ggx_pdf_ref(alpha: f64, wo: [f64; 3], wi: [f64; 3]) -> f64 {
    let alpha = alpha.max(GGX_ALPHA_MIN_REF);
    let s: [f64; 3] = core::array::from_fn(|k| wo[k] + wi[k]);
    if dot(s, s) == 0.0 || wo[2] <= 0.0 {
        return 0.0;
    }
    let h = normalize(s);
    let oh = dot(wo, h);
    if oh <= 0.0 {
        return 0.0;
    }
    let g1 = 1.0 / (1.0 + ggx_lambda_ref(alpha, wo));
    g1 * oh * ggx_d_ref(alpha, h) / wo[2] / (4.0 * oh)
}

/// Heitz 2018, listing 1, in f64; weight = eval/pdf.
pub fn ggx_sample_ref(f0: [f64; 3], alpha: f64, wo: [f64; 3], u1: f64, u2: f64) -> BsdfSampleRef {
    let a = alpha.max(GGX_ALPHA_MIN_REF);
    let vh = normalize([a * wo[0], a * wo[1], wo[2]]);
    let lensq = vh[0] * vh[0] + vh[1] * vh[1];
    let t1 = if lensq > 0.0 {
        scale([-vh[1], vh[0], 0.0], 1.0 / lensq.sqrt())
    } else {
        [1.0, 0.0, 0.0]
    };
    let t2 = [
        vh[1] * t1[2] - vh[2] * t1[1],
        vh[2] * t1[0] - vh[0] * t1[2],
        vh[0] * t1[1] - vh[1] * t1[0],
    ];
    let r = u1.sqrt();
    let phi = 2.0 * PI * u2;
    let p1 = r * phi.cos();
    let p2 = r * phi.sin();
    let s = 0.5 * (1.0 + vh[2]);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    let pz = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
    let nh: [f64; 3] = core::array::from_fn(|k| p1 * t1[k] + p2 * t2[k] + pz * vh[k]);
    let ne = normalize([a * nh[0], a * nh[1], nh[2].max(0.0)]);
    let k = 2.0 * dot(wo, ne);
    let wi = core::array::from_fn(|i| k * ne[i] - wo[i]);
    let (f, p) = ggx_eval_ref(f0, alpha, wo, wi);
    if p <= 0.0 {
        return invalid(wi);
    }
    BsdfSampleRef {
        wi,
        weight: f.map(|x| x / p),
        pdf: p,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}
