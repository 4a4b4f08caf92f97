//! f64 twins of `microfacet.rs`, written from the textbook forms so that they check the
//! kernels' rewrites too: D and Λ through tan θ and the azimuth's projected roughness, erf from
//! its series and continued fraction, the Beckmann visible slope by bisection of its exact CDF,
//! the conductor Fresnel in complex arithmetic, Snell's law through sin θt. Uniforms are the
//! kernel's f32 values as f64.

use super::bsdf::{fresnel_dielectric_ref, BsdfSampleRef};
use core::f64::consts::PI;

pub type V = [f64; 3];

pub fn dot(a: V, b: V) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn scale(a: V, s: f64) -> V {
    a.map(|x| x * s)
}

fn normalize(a: V) -> V {
    scale(a, 1.0 / dot(a, a).sqrt())
}

fn add(a: V, b: V) -> V {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

const ZERO: V = [0.0; 3];

// ------------------------------------------------------------------------------------------
// erf

/// erf by A&S 7.1.6 (erf x = 2/√π e^{−x²} Σ 2ⁿ x^{2n+1}/(1·3···(2n+1)), positive terms, no
/// cancellation) for |x| < 3, and 1 − erfc by its continued fraction (A&S 7.1.14) beyond.
pub fn erf_ref(x: f64) -> f64 {
    let a = x.abs();
    if a >= 3.0 {
        return (1.0 - erfc_cf(a)).copysign(x);
    }
    let mut term = a;
    let mut sum = a;
    let mut n = 0.0;
    while term > 1e-18 * sum {
        n += 1.0;
        term *= 2.0 * a * a / (2.0 * n + 1.0);
        sum += term;
    }
    (2.0 / PI.sqrt() * (-a * a).exp() * sum).copysign(x)
}

/// erfc(z) = e^{−z²}/√π · 1/(z + (1/2)/(z + 1/(z + (3/2)/(z + ...)))) for z ≥ 3 (200 levels,
/// evaluated from the bottom).
fn erfc_cf(z: f64) -> f64 {
    let mut f = z;
    for k in (1..200).rev() {
        f = z + (k as f64 / 2.0) / f;
    }
    (-z * z).exp() / PI.sqrt() / f
}

/// erfc(z) for z ≥ 0 with full relative precision in the tail.
pub fn erfc_ref(z: f64) -> f64 {
    if z >= 3.0 {
        erfc_cf(z)
    } else {
        1.0 - erf_ref(z)
    }
}

/// erf⁻¹ by bisection of `erf_ref` on [−7, 7] (to the last bit), ±∞ at ±1.
pub fn erfinv_ref(y: f64) -> f64 {
    if y <= -1.0 {
        return f64::NEG_INFINITY;
    }
    if y >= 1.0 {
        return f64::INFINITY;
    }
    let (mut lo, mut hi) = (-7.0f64, 7.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if erf_ref(mid) < y {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

// ------------------------------------------------------------------------------------------
// The distribution

/// One lane of `microfacet::Microfacet`.
#[derive(Clone, Copy, Debug)]
pub struct MicrofacetRef {
    pub alpha_u: f64,
    pub alpha_v: f64,
    pub beckmann: bool,
}

pub const ALPHA_MIN_REF: f64 = 1e-4;

impl MicrofacetRef {
    pub fn new(alpha_u: f64, alpha_v: f64, beckmann: bool) -> Self {
        Self {
            alpha_u: alpha_u.max(ALPHA_MIN_REF),
            alpha_v: alpha_v.max(ALPHA_MIN_REF),
            beckmann,
        }
    }

    /// cos²φ/α_u² + sin²φ/α_v² of direction m's azimuth (0/0 at the pole: 1/α_u²).
    fn inv_alpha2(&self, m: V) -> f64 {
        let r2 = m[0] * m[0] + m[1] * m[1];
        if r2 == 0.0 {
            return 1.0 / (self.alpha_u * self.alpha_u);
        }
        let (c2, s2) = (m[0] * m[0] / r2, m[1] * m[1] / r2);
        c2 / (self.alpha_u * self.alpha_u) + s2 / (self.alpha_v * self.alpha_v)
    }

    /// D(m) in the slope form: tan²θ·(cos²φ/α_u² + sin²φ/α_v²) (Walter et al. 2007, eqs. 25,
    /// 33), Mitsuba's 1e-20 cut-off on D·cos θ.
    pub fn d(&self, m: V) -> f64 {
        if m[2] <= 0.0 {
            return 0.0;
        }
        let c2 = m[2] * m[2];
        let tan2 = (m[0] * m[0] + m[1] * m[1]) / c2;
        let e = tan2 * self.inv_alpha2(m);
        let norm = PI * self.alpha_u * self.alpha_v * c2 * c2;
        let d = if self.beckmann {
            (-e).exp() / norm
        } else {
            1.0 / (norm * (1.0 + e) * (1.0 + e))
        };
        if d * m[2] > 1e-20 {
            d
        } else {
            0.0
        }
    }

    /// Smith Λ(v) with the projected roughness α(φ)² = cos²φ α_u² + sin²φ α_v² (Heitz 2014).
    pub fn lambda(&self, v: V) -> f64 {
        let r2 = v[0] * v[0] + v[1] * v[1];
        if r2 == 0.0 {
            return 0.0;
        }
        let a2 = (v[0] * v[0] * self.alpha_u * self.alpha_u
            + v[1] * v[1] * self.alpha_v * self.alpha_v)
            / r2;
        let tan = r2.sqrt() / v[2].abs();
        let a = 1.0 / (a2.sqrt() * tan);
        if self.beckmann {
            0.5 * (erf_ref(a) - 1.0) + (-a * a).exp() / (2.0 * a * PI.sqrt())
        } else {
            0.5 * (-1.0 + (1.0 + 1.0 / (a * a)).sqrt())
        }
    }

    pub fn smith_g1(&self, v: V, m: V) -> f64 {
        if dot(v, m) * v[2] <= 0.0 {
            return 0.0;
        }
        1.0 / (1.0 + self.lambda(v))
    }

    pub fn g(&self, wi: V, wo: V, m: V) -> f64 {
        self.smith_g1(wi, m) * self.smith_g1(wo, m)
    }

    pub fn pdf_visible(&self, w: V, m: V) -> f64 {
        if w[2] <= 0.0 {
            return 0.0;
        }
        self.d(m) * self.smith_g1(w, m) * dot(w, m).max(0.0) / w[2]
    }

    /// See `Microfacet::sample_visible`: GGX by Heitz 2018's listing in f64; Beckmann by the
    /// exact inversion of the visible-slope CDF (bisection), not by Newton steps.
    pub fn sample_visible(&self, w: V, u1: f64, u2: f64) -> (V, f64) {
        let (au, av) = (self.alpha_u, self.alpha_v);
        let vh = normalize([au * w[0], av * w[1], w[2]]);
        let rxy = (vh[0] * vh[0] + vh[1] * vh[1]).sqrt();
        let (c, s) = if rxy > 0.0 {
            (vh[0] / rxy, vh[1] / rxy)
        } else {
            (1.0, 0.0)
        };
        let m = if self.beckmann {
            let (sx, sy) = beckmann_slopes_11_ref(vh[2], rxy, u1, u2);
            let gx = (c * sx - s * sy) * au;
            let gy = (s * sx + c * sy) * av;
            normalize([-gx, -gy, 1.0])
        } else {
            let t1 = [-s, c, 0.0];
            let t2 = [
                vh[1] * t1[2] - vh[2] * t1[1],
                vh[2] * t1[0] - vh[0] * t1[2],
                vh[0] * t1[1] - vh[1] * t1[0],
            ];
            let r = u1.sqrt();
            let phi = 2.0 * PI * u2;
            let p1 = r * phi.cos();
            let p2 = r * phi.sin();
            let sh = 0.5 * (1.0 + vh[2]);
            let p2 = (1.0 - sh) * (1.0 - p1 * p1).max(0.0).sqrt() + sh * p2;
            let pz = (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt();
            let nh: V = core::array::from_fn(|k| p1 * t1[k] + p2 * t2[k] + pz * vh[k]);
            normalize([au * nh[0], av * nh[1], nh[2].max(0.0)])
        };
        (m, self.pdf_visible(w, m))
    }
}

/// The visible slope CDF for α = 1 (unnormalised): C(x) = 1 + erf x + tan θ e^{−x²}/√π on
/// x ≤ cot θ, inverted by bisection at u1·C(cot θ); the cross slope erfinv(2u₂ − 1). Uniforms
/// clamped to [1e-6, 1 − 1e-6] as the kernel (and Mitsuba).
pub fn beckmann_slopes_11_ref(c: f64, s: f64, u1: f64, u2: f64) -> (f64, f64) {
    let u1 = u1.clamp(1e-6, 1.0 - 1e-6);
    let u2 = u2.clamp(1e-6, 1.0 - 1e-6);
    let tan = s / c;
    let cdf = |x: f64| {
        let t = if s > 0.0 {
            tan * (-x * x).exp() / PI.sqrt()
        } else {
            0.0
        };
        // 1 + erf x, as erfc(−x) for x < 0 (keeps the tail's precision).
        let e1 = if x < 0.0 {
            erfc_ref(-x)
        } else {
            1.0 + erf_ref(x)
        };
        e1 + t
    };
    let cot = if s > 0.0 { c / s } else { f64::INFINITY };
    let hi0 = cot.min(8.0);
    let target = u1 * cdf(hi0);
    let (mut lo, mut hi) = (-8.0f64, hi0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if cdf(mid) < target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi), erfinv_ref(2.0 * u2 - 1.0))
}

// ------------------------------------------------------------------------------------------
// Conductors

/// Unpolarised reflectance of a conductor of complex IOR n = η + ik, in complex arithmetic
/// (Born & Wolf §14.2): cos θt = sqrt(1 − sin²θi/n²), r_s = (cos i − n cos t)/(cos i + n cos t),
/// r_p = (n cos i − cos t)/(n cos i + cos t), R = (|r_s|² + |r_p|²)/2.
pub fn fresnel_conductor_ref(cos_i: f64, eta: f64, k: f64) -> f64 {
    #[derive(Clone, Copy)]
    struct C(f64, f64);
    let mul = |a: C, b: C| C(a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
    let div = |a: C, b: C| {
        let d = b.0 * b.0 + b.1 * b.1;
        C((a.0 * b.0 + a.1 * b.1) / d, (a.1 * b.0 - a.0 * b.1) / d)
    };
    let sqrt = |a: C| {
        // Principal root, Re ≥ 0.
        let r = (a.0 * a.0 + a.1 * a.1).sqrt();
        let re = ((r + a.0) / 2.0).max(0.0).sqrt();
        let im = ((r - a.0) / 2.0).max(0.0).sqrt().copysign(a.1);
        C(re, im)
    };
    let c = cos_i.clamp(0.0, 1.0);
    let n = C(eta, k);
    let s2 = 1.0 - c * c;
    let n2 = mul(n, n);
    let q = div(C(s2, 0.0), n2);
    let ct = sqrt(C(1.0 - q.0, -q.1));
    let nct = mul(n, ct);
    let nci = C(n.0 * c, n.1 * c);
    let rs = div(C(c - nct.0, -nct.1), C(c + nct.0, nct.1));
    let rp = div(C(nci.0 - ct.0, nci.1 - ct.1), C(nci.0 + ct.0, nci.1 + ct.1));
    0.5 * (rs.0 * rs.0 + rs.1 * rs.1 + rp.0 * rp.0 + rp.1 * rp.1)
}

/// One lane of `microfacet::Conductor`.
#[derive(Clone, Copy, Debug)]
pub struct ConductorRef {
    pub eta: V,
    pub k: V,
    pub specular: V,
}

fn conductor_f(c: &ConductorRef, cos: f64) -> V {
    core::array::from_fn(|j| c.specular[j] * fresnel_conductor_ref(cos, c.eta[j], c.k[j]))
}

pub fn conductor_sample_ref(c: &ConductorRef, wo: V) -> BsdfSampleRef {
    let valid = wo[2] > 0.0;
    BsdfSampleRef {
        wi: [-wo[0], -wo[1], wo[2]],
        weight: if valid { conductor_f(c, wo[2]) } else { ZERO },
        pdf: 0.0,
        valid,
        transmitted: false,
        eta: 1.0,
    }
}

/// Mitsuba's `roughconductor::eval`/`pdf`: f·cos θi = F(wo·h)·D(h)·G(wo, wi, h)/(4 cos θo),
/// pdf = D_wo(h)/(4 wo·h), h = normalize(wo + wi); 0 unless both are above the surface.
pub fn roughconductor_eval_ref(c: &ConductorRef, mf: &MicrofacetRef, wo: V, wi: V) -> (V, f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return (ZERO, 0.0);
    }
    let h = normalize(add(wo, wi));
    let d = mf.d(h);
    if d == 0.0 {
        return (ZERO, 0.0);
    }
    let s = d * mf.g(wo, wi, h) / (4.0 * wo[2]);
    let f = conductor_f(c, dot(wo, h));
    let pdf = mf.pdf_visible(wo, h) / (4.0 * dot(wo, h));
    (scale(f, s), pdf)
}

/// Reflection of wo about the sampled visible normal; weight = eval/pdf.
pub fn roughconductor_sample_ref(
    c: &ConductorRef,
    mf: &MicrofacetRef,
    wo: V,
    u1: f64,
    u2: f64,
) -> BsdfSampleRef {
    let (m, _) = mf.sample_visible(wo, u1, u2);
    let wi: V = core::array::from_fn(|k| 2.0 * dot(wo, m) * m[k] - wo[k]);
    let (f, p) = roughconductor_eval_ref(c, mf, wo, wi);
    if wo[2] <= 0.0 || wi[2] <= 0.0 || p <= 0.0 {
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
        weight: f.map(|x| x / p),
        pdf: p,
        valid: true,
        transmitted: false,
        eta: 1.0,
    }
}

// ------------------------------------------------------------------------------------------
// Dielectrics

/// One lane of `microfacet::Dielectric`.
#[derive(Clone, Copy, Debug)]
pub struct DielectricRef {
    /// η_int/η_ext.
    pub eta: f64,
    pub specular_r: V,
    pub specular_t: V,
}

/// Mitsuba's `roughdielectric::eval_pdf` in radiance mode, both sides; see the kernel.
/// Reflection: h = normalize(wo + wi); transmission: h = normalize(wo + η wi) with η the
/// relative IOR η_t/η_i of wo's side, flipped to +z. f·|cos θi| and the pdf
/// D_{wo'}(h)·(F or 1 − F)·|dh/dwi|, wo' = wo flipped to +z.
pub fn roughdielectric_eval_ref(d: &DielectricRef, mf: &MicrofacetRef, wo: V, wi: V) -> (V, f64) {
    let (ci, co) = (wo[2], wi[2]);
    if ci == 0.0 || co == 0.0 {
        return (ZERO, 0.0);
    }
    let reflect = ci * co > 0.0;
    let eta = if ci > 0.0 { d.eta } else { 1.0 / d.eta };
    let mut h = normalize(if reflect {
        add(wo, wi)
    } else {
        add(wo, scale(wi, eta))
    });
    if h[2] < 0.0 {
        h = scale(h, -1.0);
    }
    let (oh, ih) = (dot(wo, h), dot(wi, h));
    if oh * ci <= 0.0 || ih * co <= 0.0 {
        return (ZERO, 0.0);
    }
    let dd = mf.d(h);
    // F at the microfacet, seen from wo's side.
    let f = fresnel_dielectric_ref(oh.abs(), if oh > 0.0 { d.eta } else { 1.0 / d.eta });
    let g = mf.g(wo, wi, h);
    let wo_up = if ci > 0.0 { wo } else { scale(wo, -1.0) };
    let pm = mf.pdf_visible(wo_up, h);
    if reflect {
        let v = f * dd * g / (4.0 * ci.abs());
        let pdf = pm * f / (4.0 * ih.abs());
        (scale(d.specular_r, v), pdf)
    } else {
        let den = oh + eta * ih;
        let v = ((1.0 - f) * dd * g * eta * eta * oh * ih / (ci * den * den)).abs() / (eta * eta);
        let pdf = pm * (1.0 - f) * (eta * eta * ih / (den * den)).abs();
        (scale(d.specular_t, v), pdf)
    }
}

/// u0 picks reflection (u0 ≤ F(wo·m)) or refraction through the sampled visible normal m;
/// the refracted direction by Snell's law through sin θt (textbook vector form).
pub fn roughdielectric_sample_ref(
    d: &DielectricRef,
    mf: &MicrofacetRef,
    wo: V,
    u0: f64,
    u1: f64,
    u2: f64,
) -> BsdfSampleRef {
    let invalid = |wi| BsdfSampleRef {
        wi,
        weight: ZERO,
        pdf: 0.0,
        valid: false,
        transmitted: false,
        eta: 1.0,
    };
    if wo[2] == 0.0 {
        return invalid(wo);
    }
    let sgn = wo[2].signum();
    let (m, _) = mf.sample_visible(scale(wo, sgn), u1, u2);
    let oh = dot(wo, m);
    let eta_rel = if oh > 0.0 { d.eta } else { 1.0 / d.eta };
    let f = fresnel_dielectric_ref(oh.abs(), eta_rel);
    let (wi, eta_out, transmitted) = if u0 <= f {
        (
            core::array::from_fn(|k| 2.0 * oh * m[k] - wo[k]),
            1.0,
            false,
        )
    } else {
        // Snell: the tangential part scales by 1/η_rel, the normal part is cos θt on the far side.
        let c = oh.abs();
        let sin2_t = (1.0 - c * c) / (eta_rel * eta_rel);
        let ct = (1.0 - sin2_t).max(0.0).sqrt();
        let nf = scale(m, oh.signum());
        let wi: V = core::array::from_fn(|k| -wo[k] / eta_rel + (c / eta_rel - ct) * nf[k]);
        (wi, eta_rel, true)
    };
    let (fc, p) = roughdielectric_eval_ref(d, mf, wo, wi);
    if p <= 0.0 || (wi[2] * wo[2] > 0.0) == transmitted {
        return invalid(wi);
    }
    BsdfSampleRef {
        wi,
        weight: fc.map(|x| x / p),
        pdf: p,
        valid: true,
        transmitted,
        eta: eta_out,
    }
}

/// Mitsuba's `thindielectric`: R' = R + T²R/(1 − R²) = 2R/(1 + R) (the inter-reflection
/// series), u0 ≤ R' reflects (weight specular_r), else wi = −wo (weight specular_t).
pub fn thindielectric_sample_ref(d: &DielectricRef, wo: V, u0: f64) -> BsdfSampleRef {
    let refl = u0 <= thin_reflectance_ref(wo[2], d.eta);
    BsdfSampleRef {
        wi: if refl {
            [-wo[0], -wo[1], wo[2]]
        } else {
            scale(wo, -1.0)
        },
        weight: if refl { d.specular_r } else { d.specular_t },
        pdf: 0.0,
        valid: true,
        transmitted: !refl,
        eta: 1.0,
    }
}

/// R' of `thindielectric_sample_ref` (for the tests' frequency checks).
pub fn thin_reflectance_ref(cos: f64, eta: f64) -> f64 {
    let r = fresnel_dielectric_ref(cos.abs(), eta);
    if r >= 1.0 {
        1.0
    } else {
        r + (1.0 - r) * (1.0 - r) * r / (1.0 - r * r)
    }
}
