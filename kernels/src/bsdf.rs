//! BSDF sampling and evaluation kernels: Lambert, energy-normalised Phong, mirror, smooth
//! dielectric and GGX glossy reflection.
//!
//! Everything is in the local shading frame, normal = +z. `wo` is the unit direction towards the
//! viewer, `wi` the unit direction towards the light (both leaving the surface). Material
//! parameters are per lane (one call may mix materials).
//!
//! Masks: these kernels store nothing and every lane is computed on its own, so they take no
//! `active` mask: the caller selects the lanes it wants from the results. A lane with garbage
//! input (NaN, a zero vector) may produce NaN in that lane only; any lane with finite unit
//! inputs produces finite results. Lanes where a lobe does not apply (a direction under the
//! horizon, `wo.z <= 0` for the reflection-only lobes) return f·cos = 0 and pdf = 0, and samples
//! there have `valid` false and weight 0 (the sampled `wi` is still returned: it is the
//! direction the sampler drew, which the statistical tests bin).
//!
//! The reflection-only lobes (Lambert, Phong, mirror, GGX) are one-sided: `wo.z > 0` is
//! required, a caller shading a two-sided material flips its frame first.

use crate::lanes::V3;
use crate::sampling::{cosine_hemisphere, local_to_world, onb};
use crate::simd::{mask_none, Vb, Vf};
use core::f32::consts::{FRAC_1_PI, TAU};

/// One BSDF sample per lane.
#[derive(Clone, Copy, Debug)]
pub struct BsdfSample {
    pub wi: V3,
    /// f·|cos θi| / pdf (the throughput factor); for delta lobes the discrete weight.
    pub weight: V3,
    /// Solid-angle pdf of wi; 0 for delta lobes (mirror, dielectric).
    pub pdf: Vf,
    /// Lanes where a direction was produced (e.g. false when wi fell below the horizon).
    pub valid: Vb,
    /// Lanes where wi went through the surface (dielectric refraction).
    pub transmitted: Vb,
    /// Relative index of refraction η_t/η_i crossed by wi (Mitsuba's `bs.eta`): 1 for
    /// reflection and for lanes that produced no direction.
    pub eta: Vf,
}

/// Smallest GGX roughness used: α below this is raised to it (α² stays far from underflow and
/// D's peak 1/(πα²) from overflow). A perfectly smooth conductor is the mirror.
pub const GGX_ALPHA_MIN: f32 = 1e-4;

#[inline(always)]
fn splat(x: f32) -> Vf {
    Vf::splat(x)
}

#[inline(always)]
fn v3_scale(v: &V3, s: Vf) -> V3 {
    V3::new(v.x * s, v.y * s, v.z * s)
}

/// Per component a / s (one rounding each, where a multiply by 1/s would round twice).
#[inline(always)]
fn v3_div(a: &V3, s: Vf) -> V3 {
    V3::new(a.x / s, a.y / s, a.z / s)
}

#[inline(always)]
fn v3_zero() -> V3 {
    V3::splat([0.0; 3])
}

#[inline(always)]
fn max3(v: &V3) -> Vf {
    v.x.max(v.y).max(v.z)
}

/// Mirror direction about +z: (-x, -y, z). Exact.
#[inline(always)]
fn reflect_z(w: &V3) -> V3 {
    V3::new(-w.x, -w.y, w.z)
}

// ------------------------------------------------------------------------------------------
// Lambert

/// Lambert (f = ρ/π): f·cos θi = ρ·max(0, cos θi)/π and the cosine pdf max(0, cos θi)/π.
#[inline]
pub fn lambert_eval(rho: &V3, wi: &V3) -> (V3, Vf) {
    // max() is NaN-aware: a NaN cosine gives 0, not NaN.
    let pdf = wi.z.max(splat(0.0)) * splat(FRAC_1_PI);
    (v3_scale(rho, pdf), pdf)
}

/// Lambert sampling by the cosine-weighted hemisphere (`sampling::cosine_hemisphere`, Malley's
/// method): weight = f·cos/pdf = ρ exactly. Invalid only at the exact rim (pdf 0, probability
/// 2^-24 per lane with 24-bit uniforms).
#[inline]
pub fn lambert_sample(rho: &V3, u1: Vf, u2: Vf) -> BsdfSample {
    let (wi, pdf) = cosine_hemisphere(u1, u2);
    let valid = pdf.simd_gt(splat(0.0));
    BsdfSample {
        wi,
        weight: V3::select(valid, *rho, v3_zero()),
        pdf: valid.select(pdf, splat(0.0)),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}

// ------------------------------------------------------------------------------------------
// Phong

/// Probability of choosing the specular lobe, max(ks)/(max(kd)+max(ks)); 0 for a black
/// material (so that nothing divides by zero).
#[inline(always)]
fn phong_spec_prob(kd: &V3, ks: &V3) -> Vf {
    let ms = max3(ks);
    let sum = max3(kd) + ms;
    sum.simd_gt(splat(0.0)).select(ms / sum, splat(0.0))
}

/// Energy-normalised Phong (Lafortune & Willems 1994, "Using the modified Phong reflectance
/// model for physically based rendering", CW 197, KU Leuven):
/// f = kd/π + ks·(b+2)/(2π)·max(0,cos α)^b, α the angle between wi and the mirror direction of
/// wo. Returns f·cos θi and the mixture pdf
/// (1−p_s)·cos θi/π + p_s·(b+1)/(2π)·max(0,cos α)^b with p_s = max(ks)/(max(kd)+max(ks)),
/// the density `phong_sample` draws from; both are 0 unless wo.z > 0 and wi.z > 0.
///
/// Changed from the paper: none in the model. cos α = r(wo)·wi is computed as the same fused
/// dot product whichever argument comes first, so f(wo, wi) = f(wi, wo) holds bit for bit
/// before the final multiply by cos θi. The specular lobe's mass that the sampler puts under
/// the horizon (up to half of it at grazing wo) is lost: those samples are invalid (weight 0),
/// which keeps the estimator unbiased; the returned pdf is that of the valid directions.
#[inline]
pub fn phong_eval(kd: &V3, ks: &V3, b: Vf, wo: &V3, wi: &V3) -> (V3, Vf) {
    let zero = splat(0.0);
    let up = wo.z.simd_gt(zero) & wi.z.simd_gt(zero);
    let cos_a = reflect_z(wo).dot(*wi);
    let lobe = cos_a.simd_gt(zero);
    // cos^b via exp(b ln x) (wide's powf_simd); lanes with cos α <= 0 are masked out (pow of a
    // negative base would be NaN there).
    let pw = lobe.select(cos_a.max(zero).powf_simd(b), zero);
    let inv_2pi = splat(0.5 * FRAC_1_PI);
    let spec = (b + splat(2.0)) * inv_2pi * pw;
    let f = kd.mul_add(splat(FRAC_1_PI), v3_scale(ks, spec));
    let fcos = v3_scale(&f, wi.z);
    let ps = phong_spec_prob(kd, ks);
    let pdf_d = wi.z * splat(FRAC_1_PI);
    let pdf_s = (b + splat(1.0)) * inv_2pi * pw;
    let pdf = (splat(1.0) - ps).mul_add(pdf_d, ps * pdf_s);
    (V3::select(up, fcos, v3_zero()), up.select(pdf, zero))
}

/// Samples energy-normalised Phong (see `phong_eval`): the specular lobe with probability p_s
/// (u0 < p_s), else the cosine-weighted diffuse lobe (u1, u2). The specular lobe is sampled
/// exactly ∝ cos^b α about the mirror direction r (Lafortune & Willems 1994, §4):
/// cos α = (1−u1)^(1/(b+1)), φ = 2π·u2, in the frame of `sampling::onb(r)`.
///
/// Changed from the paper: cos α = exp(x) with x = ln(1−u1)/(b+1) taken by `ln_1p(−u1)` (no
/// rounding of 1 − u1), and sin α = sqrt(−expm1(2x)), not sqrt(1 − cos²α), which for large b
/// (cos α within a few ulps of 1) would lose every bit. weight = f·cos/pdf with the mixture
/// pdf, so MIS sees the same density as `phong_eval`.
#[inline]
pub fn phong_sample(kd: &V3, ks: &V3, b: Vf, wo: &V3, u0: Vf, u1: Vf, u2: Vf) -> BsdfSample {
    let zero = splat(0.0);
    let ps = phong_spec_prob(kd, ks);
    let pick_spec = u0.simd_lt(ps);
    let (wd, _) = cosine_hemisphere(u1, u2);
    let x = (-u1).ln_1p() / (b + splat(1.0));
    let cos_a = x.exp();
    let sin_a = (-(x + x).exp_m1()).max(zero).sqrt();
    let (s, c) = (splat(TAU) * u2).sin_cos();
    let local = V3::new(sin_a * c, sin_a * s, cos_a);
    let r = reflect_z(wo);
    let (t, bt) = onb(&r);
    let ws = local_to_world(&local, &t, &bt, &r);
    let wi = V3::select(pick_spec, ws, wd);
    let (fcos, pdf) = phong_eval(kd, ks, b, wo, &wi);
    let valid = pdf.simd_gt(zero);
    BsdfSample {
        wi,
        weight: V3::select(valid, v3_div(&fcos, pdf), v3_zero()),
        pdf: valid.select(pdf, zero),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}

// ------------------------------------------------------------------------------------------
// Mirror

/// Perfect mirror: wi = (−wo.x, −wo.y, wo.z) (exact), weight r, pdf 0 (delta lobe); valid
/// where wo.z > 0.
#[inline]
pub fn mirror_sample(r: &V3, wo: &V3) -> BsdfSample {
    let valid = wo.z.simd_gt(splat(0.0));
    BsdfSample {
        wi: reflect_z(wo),
        weight: V3::select(valid, *r, v3_zero()),
        pdf: splat(0.0),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}

// ------------------------------------------------------------------------------------------
// Dielectric

/// Fresnel for incidence cosine c ≥ 0 from medium η_i into η_t. Returns (R, g, tir) with
/// g = η_t·cos θt (≥ 0; 0 under TIR).
///
/// Written in Cook–Torrance's g form (Cook & Torrance 1982; Walter et al. 2007, eq. 22 uses the
/// same g), scaled by η_i so that neither η is divided: g² = (η_t−η_i)(η_t+η_i) + (η_i c)²
/// (= η_t² − η_i² sin²θi), rs = (η_i c − g)/(η_i c + g), rp = (η_t² c − η_i g)/(η_t² c + η_i g),
/// R = (rs² + rp²)/2. The factored η_t² − η_i² does not cancel for η_t ≈ η_i, and with
/// η_t = η_i (IOR 1) g = sqrt(fl(c²)) = c exactly, so R = 0 and the refracted ray is the
/// incident one, bit for bit.
///
/// TIR rule: total internal reflection iff the computed g² ≤ 0 (also taking NaN there): at
/// exactly the critical angle g = 0, the refracted ray would be tangent, and R = 1 is also the
/// limit of the formula, so R is continuous across the rule. Near the critical angle R(c) has
/// an infinite derivative (g ~ sqrt(c − c_crit)): the computed R is the exact R of a c within
/// a few ulps (backward stable), and its forward error there is O(sqrt(u)).
#[inline(always)]
fn fresnel_parts(c: Vf, eta_i: Vf, eta_t: Vf) -> (Vf, Vf, Vb) {
    let zero = splat(0.0);
    let ic = eta_i * c;
    let g2 = ic.mul_add(ic, (eta_t - eta_i) * (eta_t + eta_i));
    let tir = !g2.simd_gt(zero);
    let g = g2.max(zero).sqrt();
    let rs = (ic - g) / (ic + g);
    let t2c = eta_t * eta_t * c;
    let ig = eta_i * g;
    let rp = (t2c - ig) / (t2c + ig);
    let r = splat(0.5) * rs.mul_add(rs, rp * rp);
    (tir.select(splat(1.0), r), tir.select(zero, g), tir)
}

/// Exact unpolarised Fresnel reflectance for a dielectric interface; cos_i ≥ 0 on the incident
/// side (clamped to [0, 1]), eta = η_t/η_i. Returns 1 under total internal reflection (the
/// rule and the formula are documented on `fresnel_parts` above: g form, TIR iff g² ≤ 0).
#[inline]
pub fn fresnel_dielectric(cos_i: Vf, eta: Vf) -> Vf {
    let c = cos_i.max(splat(0.0)).min(splat(1.0));
    fresnel_parts(c, splat(1.0), eta).0
}

/// Smooth dielectric: `eta` = η_inside/η_outside where inside is −z. wo.z < 0 means the ray
/// arrives from inside. Reflect with probability R (u < R), else refract by Snell's law;
/// weight 1 for reflection and 1/η_rel² for refraction (radiance scaling, η_rel = η_t/η_i of
/// this crossing), pdf 0, transmitted set on refraction.
///
/// Snell's law in vector form (e.g. Heckbert's "Writing a ray tracer", 1989; pbrt-v4 §9.3):
/// wi = −wo/η_rel + (cos θi/η_rel − cos θt)·n_f with n_f the normal on wo's side. In the local
/// frame this is wi = −(η_i·wo.x, η_i·wo.y, sign(wo.z)·g)/η_t with g = η_t cos θt from the
/// Fresnel computation: one of η_i, η_t is 1 (the outside is the unit of `eta`), so each
/// component rounds once and no 1/eta is formed. The refraction weight is 1/(eta·eta) entering
/// and eta·eta leaving, exactly those f32 expressions.
///
/// Valid where wo.z ≠ 0 (a grazing wo has no side). At exactly the critical angle the TIR rule
/// of `fresnel_dielectric` applies: R = 1, reflection.
#[inline]
pub fn dielectric_sample(eta: Vf, wo: &V3, u: Vf) -> BsdfSample {
    let zero = splat(0.0);
    let one = splat(1.0);
    let inside = wo.z.simd_lt(zero);
    let valid = !wo.z.simd_eq(zero);
    let c = wo.z.abs().min(one);
    let eta_i = inside.select(eta, one);
    let eta_t = inside.select(one, eta);
    let (r, g, _) = fresnel_parts(c, eta_i, eta_t);
    // TIR gives R = 1 > u for every u in [0, 1).
    let reflect = u.simd_lt(r);
    let wt = V3::new(
        -(eta_i * wo.x) / eta_t,
        -(eta_i * wo.y) / eta_t,
        -g.copysign(wo.z) / eta_t,
    );
    let wi = V3::select(reflect, reflect_z(wo), wt);
    let e2 = eta * eta;
    let wt_weight = inside.select(e2, one / e2);
    let w = reflect.select(one, wt_weight);
    let w = valid.select(w, zero);
    BsdfSample {
        wi,
        weight: V3::new(w, w, w),
        pdf: zero,
        valid,
        transmitted: valid & !reflect,
        // η_t/η_i of the crossing: eta entering, 1/eta leaving.
        eta: (valid & !reflect).select(inside.select(one / eta, eta), one),
    }
}

// ------------------------------------------------------------------------------------------
// GGX

/// sqrt(z² + α²(x² + y²)) = |z|·sqrt(1 + α² tan²θ): Smith's Λ(w) = (L/|z| − 1)/2 without the
/// division or the cancellation of 1 − z².
#[inline(always)]
fn ggx_len(a2: Vf, w: &V3) -> Vf {
    a2.mul_add(w.x.mul_add(w.x, w.y * w.y), w.z * w.z).sqrt()
}

/// Everything `ggx_eval` and `ggx_sample` share: (F, D, Lo, Li, up) for wo, wi.
#[inline(always)]
fn ggx_parts(f0: &V3, a2: Vf, wo: &V3, wi: &V3) -> (V3, Vf, Vf, Vf, Vb) {
    let zero = splat(0.0);
    let one = splat(1.0);
    let up = wo.z.simd_gt(zero) & wi.z.simd_gt(zero);
    // Unnormalised half vector H = wo + wi (symmetric in its arguments).
    let h = *wo + *wi;
    let rho2 = h.x.mul_add(h.x, h.y * h.y);
    let hz2 = h.z * h.z;
    let h2 = rho2 + hz2;
    // D(h) = α² / (π (cos²θh (α²−1) + 1)²) = α² |H|⁴ / (π (α² Hz² + Hx² + Hy²)²): a sum of
    // positive terms, no α² − 1.
    let q = h2 / a2.mul_add(hz2, rho2);
    let d = a2 * q * q * splat(FRAC_1_PI);
    // Schlick with cos θd = wo·h = |wo + wi|/2 for unit wo, wi (symmetric).
    let cos_d = (splat(0.5) * h2.sqrt()).min(one);
    let m = one - cos_d;
    let m2 = m * m;
    let m5 = m2 * m2 * m;
    let f = V3::new(
        (one - f0.x).mul_add(m5, f0.x),
        (one - f0.y).mul_add(m5, f0.y),
        (one - f0.z).mul_add(m5, f0.z),
    );
    (f, d, ggx_len(a2, wo), ggx_len(a2, wi), up)
}

/// GGX (Trowbridge–Reitz) microfacet reflection, roughness α (isotropic), Smith height-
/// correlated masking-shadowing, Schlick Fresnel with F0 = f0. Returns f·cos θi and the pdf of
/// `ggx_sample` (visible normals): both 0 unless wo.z > 0 and wi.z > 0.
///
/// Walter, Marschner, Li, Torrance 2007 ("Microfacet Models for Refraction through Rough
/// Surfaces"): f = F·D·G2/(4 cos θo cos θi); Heitz 2014 ("Understanding the Masking-Shadowing
/// Function", eq. 99) for the height-correlated G2 = 1/(1 + Λ(wo) + Λ(wi)); Schlick 1994.
/// Changed: with L(w) = sqrt(z² + α²(x²+y²)), 1 + Λo + Λi = (Lo/zo + Li/zi)/2, so
/// f = F·D/(2 (Lo·zi + Li·zo)) and pdf = G1(wo)·D/(4 zo) = D/(2 (zo + Lo)) — sums of positive
/// terms only, no tan θ, exact reciprocity of f before the cos θi. α is raised to
/// `GGX_ALPHA_MIN`.
#[inline]
pub fn ggx_eval(f0: &V3, alpha: Vf, wo: &V3, wi: &V3) -> (V3, Vf) {
    let zero = splat(0.0);
    let a = alpha.max(splat(GGX_ALPHA_MIN));
    let a2 = a * a;
    let (f, d, lo, li, up) = ggx_parts(f0, a2, wo, wi);
    let den = lo.mul_add(wi.z, li * wo.z);
    let s = d * wi.z / (splat(2.0) * den);
    let pdf = d / (splat(2.0) * (wo.z + lo));
    (
        V3::select(up, v3_scale(&f, s), v3_zero()),
        up.select(pdf, zero),
    )
}

/// Samples GGX by its distribution of visible normals (Heitz 2018, "Sampling the GGX
/// Distribution of Visible Normals", JCGT 7(4), listing 1): stretch wo by α, sample the
/// projected hemisphere of the stretched view (a disk warped towards the visible half),
/// unstretch the normal, reflect wo about it. pdf = G1(wo)·D(h)/(4 zo) as in `ggx_eval`.
///
/// Changed from the listing: the first tangent T1 = (−wo.y, wo.x, 0)/|wo.xy| is taken from wo
/// directly (the stretch scales x and y alike), and the weight is the closed form
/// f·cos/pdf = F·G2/G1(wo) = F·zi·(zo + Lo)/(Lo·zi + Li·zo), not a quotient of eval and pdf
/// (D cancels: no error from it). Samples reflected under the horizon are invalid (weight 0);
/// that mass, ∫ of the VNDF density over the lower hemisphere, is lost by design (it is the
/// masking the sampler does not shadow).
#[inline]
pub fn ggx_sample(f0: &V3, alpha: Vf, wo: &V3, u1: Vf, u2: Vf) -> BsdfSample {
    let zero = splat(0.0);
    let one = splat(1.0);
    let a = alpha.max(splat(GGX_ALPHA_MIN));
    let a2 = a * a;
    // Stretched view direction Vh = (α wo.x, α wo.y, wo.z)/Lo.
    let lo = ggx_len(a2, wo);
    let vh = V3::new(a * wo.x / lo, a * wo.y / lo, wo.z / lo);
    let rxy2 = wo.x.mul_add(wo.x, wo.y * wo.y);
    let has_xy = rxy2.simd_gt(zero);
    let rxy = rxy2.sqrt();
    let t1 = V3::new(
        has_xy.select(-wo.y / rxy, one),
        has_xy.select(wo.x / rxy, zero),
        zero,
    );
    let t2 = vh.cross(t1);
    // Uniform disk point, warped: t2 blends towards the visible half-disk.
    let r = u1.sqrt();
    let (s, c) = (splat(TAU) * u2).sin_cos();
    let p1 = r * c;
    let p2 = r * s;
    let sh = splat(0.5) * (one + vh.z);
    let p2 = (one - sh) * (one - p1 * p1).max(zero).sqrt() + sh * p2;
    let pz = (one - p1 * p1 - p2 * p2).max(zero).sqrt();
    let nh = t1.mul_add(p1, t2.mul_add(p2, vh * pz));
    // Unstretch and normalise.
    let ne = V3::new(a * nh.x, a * nh.y, nh.z.max(zero));
    let ne = v3_scale(&ne, one / ne.length_squared().sqrt());
    let wi = ne.mul_add(splat(2.0) * wo.dot(ne), -*wo);
    let (f, d, lo2, li, up) = ggx_parts(f0, a2, wo, &wi);
    let pdf = d / (splat(2.0) * (wo.z + lo2));
    let den = lo2.mul_add(wi.z, li * wo.z);
    let wscale = wi.z * (wo.z + lo2) / den;
    let valid = up & pdf.simd_gt(zero) & den.simd_gt(zero);
    BsdfSample {
        wi,
        weight: V3::select(valid, v3_scale(&f, wscale), v3_zero()),
        pdf: valid.select(pdf, zero),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}
