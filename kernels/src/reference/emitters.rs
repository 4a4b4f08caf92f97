//! f64 twins of `emitters.rs`. They take the kernels' f32 inputs and follow the textbook forms
//! (angles by atan2/asin-style geometry, pbrt's inverse CDFs) where those are accurate in f64,
//! and the same cancellation-free identities where f64 would otherwise lose the answer (the
//! cone of a far sphere: 1 − cos θ_max ~ 1e-12 is not recoverable from cos θ_max in f64 either).

use super::sampling::{cosine_hemisphere_ref, onb_ref};
use core::f64::consts::PI;

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn f64v(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

/// Osada's square-root map in f64.
pub fn triangle_point_ref(p0: [f32; 3], e1: [f32; 3], e2: [f32; 3], u1: f32, u2: f32) -> [f64; 3] {
    let (u1, u2) = (u1 as f64, u2 as f64);
    let s = u1.sqrt();
    let (b1, b2) = (s * (1.0 - u2), s * u2);
    core::array::from_fn(|i| p0[i] as f64 + b1 * e1[i] as f64 + b2 * e2[i] as f64)
}

/// Shirley–Chiu's concentric map in f64 (the four-wedge form of `cosine_hemisphere_ref`).
pub fn concentric_disk_ref(u1: f32, u2: f32) -> (f64, f64) {
    let (d, _) = cosine_hemisphere_ref(u1, u2);
    (d[0], d[1])
}

/// The concentric disk point in polar form: (ρ², 1 − ρ², φ).
fn disk_polar(u1: f32, u2: f32) -> (f64, f64, f64) {
    let (d, _) = cosine_hemisphere_ref(u1, u2);
    (d[0] * d[0] + d[1] * d[1], d[2] * d[2], d[1].atan2(d[0]))
}

/// What `sphere_light_sample_ref` computes, with the regime it chose.
#[derive(Clone, Copy, Debug)]
pub struct SphereSampleRef {
    pub point: [f64; 3],
    pub normal: [f64; 3],
    pub pdf: f64,
    pub valid: bool,
    /// p within the shell |p − c| ≤ r (1 + ε): area sampling was used.
    pub shell: bool,
    /// p strictly inside the sphere.
    pub inside: bool,
    /// Intermediates the tests' error bounds need: sin θ_max, cos θ_max, ξ, 1 − ξ, cos θ,
    /// k = sin²θ / sin²θ_max, cos α, sin α (cone); unused in the shell.
    pub s: f64,
    pub cm: f64,
    pub xi: f64,
    pub omxi: f64,
    pub cos_t: f64,
    pub k: f64,
    pub cos_a: f64,
    pub sin_a: f64,
}

/// The cone a sphere subtends from p: (sin θ_max, cos θ_max, 1 − cos θ_max) in f64.
fn cone_ref(p: [f64; 3], c: [f64; 3], r: f64) -> (f64, f64, f64, f64) {
    let d = dot(sub(p, c), sub(p, c)).sqrt();
    let s = r / d;
    let cm = ((d - r) * (d + r)).max(0.0).sqrt() / d;
    (d, s, cm, s * s / (1.0 + cm))
}

/// Area-sampling pdf in solid angle of the point q with outward unit normal n, seen from p,
/// and whether q is visible from p.
fn area_pdf_ref(p: [f64; 3], q: [f64; 3], n: [f64; 3], r: f64, inside: bool) -> (f64, bool) {
    let pq = sub(p, q);
    let dist2 = dot(pq, pq);
    let cosl = dot(n, pq) / dist2.sqrt();
    let visible = if inside { cosl < 0.0 } else { cosl > 0.0 };
    (dist2 / (cosl.abs() * 4.0 * PI * r * r), visible)
}

/// pbrt-v4's sphere sampling in f64: the cone direction at angle θ about the axis towards the
/// centre, then the centre angle α = asin(√k) − θ of the nearer hit (law of sines; asin by
/// atan2 so that it stays accurate as √k → 1), then the point c + r n. Within the shell
/// (|p − c| ≤ r (1 + ε), decided on the exact distance) uniform area sampling with the sphere
/// point z = 1 − 2ρ², φ of the concentric disk point.
pub fn sphere_light_sample_ref(
    p: [f32; 3],
    c: [f32; 3],
    r: f32,
    u1: f32,
    u2: f32,
) -> SphereSampleRef {
    let eps = crate::emitters::SPHERE_SHELL_EPS as f64;
    let (p, c, r) = (f64v(p), f64v(c), r as f64);
    let (xi, omxi, phi) = disk_polar(u1, u2);
    let (d, s, cm, w) = cone_ref(p, c, r);
    let shell = d <= r * (1.0 + eps);
    let inside = d < r;
    let mut out = SphereSampleRef {
        point: c,
        normal: [0.0, 0.0, 1.0],
        pdf: 0.0,
        valid: false,
        shell,
        inside,
        s,
        cm,
        xi,
        omxi,
        cos_t: 1.0,
        k: 0.0,
        cos_a: 1.0,
        sin_a: 0.0,
    };
    if r <= 0.0 || r.is_nan() {
        return out;
    }
    if shell {
        let z = 1.0 - 2.0 * xi;
        let rr = (1.0 - z * z).max(0.0).sqrt();
        let n = [rr * phi.cos(), rr * phi.sin(), z];
        let q: [f64; 3] = core::array::from_fn(|i| c[i] + r * n[i]);
        let (pdf, visible) = area_pdf_ref(p, q, n, r, inside);
        out.point = q;
        out.normal = n;
        out.valid = visible && pdf.is_finite();
        out.pdf = if out.valid { pdf } else { 0.0 };
        return out;
    }
    // cos θ = 1 − ξ (1 − cos θ_max), sin²θ = ξ w (2 − ξ w).
    let cos_t = 1.0 - xi * w;
    let sin_t = (xi * w * (2.0 - xi * w)).sqrt();
    let theta = sin_t.atan2(cos_t);
    // sin² θ_max − sin² θ = cos²θ − cos²θ_max = (cos θ − cos θ_max)(cos θ + cos θ_max), and
    // cos θ − cos θ_max = w (1 − ξ).
    let k = sin_t * sin_t / (s * s);
    let omk = w * omxi * (cos_t + cm) / (s * s);
    let beta = k.sqrt().atan2(omk.sqrt());
    let alpha = beta - theta;
    let a: [f64; 3] = sub(p, c).map(|x| x / d);
    let (t, b) = onb_ref(a);
    let (sa, ca) = alpha.sin_cos();
    let n: [f64; 3] =
        core::array::from_fn(|i| ca * a[i] + sa * (phi.cos() * t[i] + phi.sin() * b[i]));
    out.point = core::array::from_fn(|i| c[i] + r * n[i]);
    out.normal = n;
    out.cos_t = cos_t;
    out.k = k;
    out.cos_a = ca;
    out.sin_a = sa;
    let pdf = 1.0 / (2.0 * PI * w);
    out.valid = w > 0.0 && pdf.is_finite();
    out.pdf = if out.valid { pdf } else { 0.0 };
    out
}

/// 1 / (2π (1 − cos θ_max)) outside the shell, 0 within it or for r ≤ 0.
pub fn sphere_light_pdf_ref(p: [f32; 3], c: [f32; 3], r: f32) -> f64 {
    let eps = crate::emitters::SPHERE_SHELL_EPS as f64;
    let (p, c, r) = (f64v(p), f64v(c), r as f64);
    let (d, _, _, w) = cone_ref(p, c, r);
    if r <= 0.0 || d <= r * (1.0 + eps) || w <= 0.0 {
        return 0.0;
    }
    1.0 / (2.0 * PI * w)
}

/// The sampler's pdf for the point q: cone pdf outside the shell, area pdf (0 if invisible)
/// within it.
pub fn sphere_light_pdf_at_ref(p: [f32; 3], c: [f32; 3], r: f32, q: [f32; 3]) -> f64 {
    let eps = crate::emitters::SPHERE_SHELL_EPS as f64;
    let (pf, cf, rf) = (f64v(p), f64v(c), r as f64);
    let d = dot(sub(pf, cf), sub(pf, cf)).sqrt();
    if rf <= 0.0 {
        return 0.0;
    }
    if d > rf * (1.0 + eps) {
        return sphere_light_pdf_ref(p, c, r);
    }
    let qf = f64v(q);
    let qc = sub(qf, cf);
    let l = dot(qc, qc).sqrt();
    let n = qc.map(|x| x / l);
    let (pdf, visible) = area_pdf_ref(pf, qf, n, rf, d < rf);
    if visible && pdf.is_finite() {
        pdf
    } else {
        0.0
    }
}

/// u − 1/2 in f64.
pub fn filter_box_ref(u: f32) -> f64 {
    u as f64 - 0.5
}

/// pbrt's two-branch inverse CDF of the tent.
pub fn filter_tent_ref(u: f32, radius: f32) -> f64 {
    let (u, rad) = (u as f64, radius as f64);
    if u < 0.5 {
        rad * ((2.0 * u).sqrt() - 1.0)
    } else {
        rad * (1.0 - (2.0 - 2.0 * u).sqrt())
    }
}

/// The radially truncated Gaussian: r = σ sqrt(−2 ln(1 − ξ (1 − e^(−9/2)))) along the disk
/// point's angle, ξ = ρ².
pub fn filter_gaussian_ref(u1: f32, u2: f32, sigma: f32) -> (f64, f64) {
    let (xi, _, phi) = disk_polar(u1, u2);
    let mass = 1.0 - (-4.5f64).exp();
    let r = sigma as f64 * (-2.0 * (-xi * mass).ln_1p()).sqrt();
    if xi == 0.0 {
        return (0.0, 0.0);
    }
    (r * phi.cos(), r * phi.sin())
}

/// The concentric disk point scaled by the aperture radius.
pub fn lens_point_ref(u1: f32, u2: f32, aperture_radius: f32) -> (f64, f64) {
    let (x, y) = concentric_disk_ref(u1, u2);
    (x * aperture_radius as f64, y * aperture_radius as f64)
}

/// Mitsuba's spot falloff in f64 from the kernel's f32 cone parameters: cos θ = z/|local|, 1
/// for cos θ ≥ cos β, (γ − acos cos θ)/(γ − β) (by the given 1/(γ − β)) above cos γ, else 0.
pub fn spot_falloff_ref(
    local: [f64; 3],
    cos_cutoff: f32,
    cos_beam: f32,
    cutoff: f32,
    inv_transition: f32,
) -> f64 {
    let len = dot(local, local).sqrt();
    let c = local[2] / len;
    // A NaN cos θ (zero or non-finite `local`) is beyond the cutoff too.
    if c.is_nan() || c <= cos_cutoff as f64 {
        return 0.0;
    }
    if c >= cos_beam as f64 {
        return 1.0;
    }
    (cutoff as f64 - c.min(1.0).acos()) * inv_transition as f64
}

/// Twin of `filter_gaussian_mitsuba`: the root of the same CDF by bisection in f64 (60 steps
/// over [−4σ, 4σ], exact to the last bits of f64), with the f64 error function.
pub fn filter_gaussian_mitsuba_ref(u: f32, sigma: f32) -> f64 {
    use super::microfacet::erf_ref;
    let s = sigma as f64;
    let r = 4.0 * s;
    let b = (-8.0f64).exp();
    let cdf = |x: f64| {
        s * (PI / 2.0).sqrt()
            * (erf_ref(x / (s * core::f64::consts::SQRT_2))
                + erf_ref(r / (s * core::f64::consts::SQRT_2)))
            - b * (x + r)
    };
    let target = u as f64 * cdf(r);
    let (mut lo, mut hi) = (-r, r);
    for _ in 0..60 {
        let m = 0.5 * (lo + hi);
        if cdf(m) < target {
            lo = m;
        } else {
            hi = m;
        }
    }
    0.5 * (lo + hi)
}
