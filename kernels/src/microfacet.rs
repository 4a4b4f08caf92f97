//! Microfacet BSDF kernels after Mitsuba 3's plugins: the GGX / Beckmann distribution with
//! visible-normal sampling (`include/mitsuba/render/microfacet.h`), the conductor Fresnel
//! (`include/mitsuba/render/fresnel.h`), and the `conductor`, `roughconductor`,
//! `roughdielectric` and `thindielectric` BSDFs (`src/bsdfs/*.cpp`).
//!
//! Conventions are those of [`crate::bsdf`] (read its module docs): local shading frame with the
//! normal +z, `wo` towards the viewer (Mitsuba's `si.wi`), `wi` towards the light (Mitsuba's
//! `wo`), eval returns f·|cos θi| and the solid-angle pdf of the sampler, zero where the lobe
//! does not apply; no active masks (lanes are independent, the caller selects). The roughness is
//! per lane, as is the choice GGX / Beckmann, so one call may mix materials.
//!
//! The model follows Mitsuba 3 formula by formula, with one documented exception: Beckmann's
//! Smith G1 is the exact erf form, not Mitsuba's rational fit (< 0.35 % apart, see
//! [`Microfacet::smith_g1`]), so that the visible-normal pdf is the density the sampler draws.

use crate::bsdf::{fresnel_dielectric, BsdfSample};
use crate::lanes::V3;
use crate::simd::{mask_none, Vb, Vf};
use core::f32::consts::{PI, TAU};

/// Smallest roughness: α below it is raised to it, as Mitsuba's `MicrofacetDistribution::
/// configure` does (a perfectly smooth surface is the smooth plugin's business).
pub const ALPHA_MIN: f32 = 1e-4;

/// 1/√π.
const INV_SQRT_PI: f32 = 0.564_189_6;

#[inline(always)]
fn splat(x: f32) -> Vf {
    Vf::splat(x)
}

#[inline(always)]
fn v3_scale(v: &V3, s: Vf) -> V3 {
    V3::new(v.x * s, v.y * s, v.z * s)
}

#[inline(always)]
fn v3_mul(a: &V3, b: &V3) -> V3 {
    V3::new(a.x * b.x, a.y * b.y, a.z * b.z)
}

#[inline(always)]
fn v3_zero() -> V3 {
    V3::splat([0.0; 3])
}

#[inline(always)]
fn normalize(v: &V3) -> V3 {
    v3_scale(v, splat(1.0) / v.length_squared().sqrt())
}

// ------------------------------------------------------------------------------------------
// erf, erfc, erfinv (f32 lanes)

/// Taylor polynomial of erf(x)/x in x² about 0, through x^20 (A&S 7.1.5:
/// erf x = 2/√π Σ (−1)^n x^(2n+1)/(n!(2n+1))); the first omitted term is below 1.1e-9·|x| for
/// |x| ≤ 1.
#[inline(always)]
fn erf_taylor(x: Vf) -> Vf {
    // c_n = 2/√π · (−1)^n/(n!(2n+1)), n = 0..=10, evaluated by Horner in x².
    const C: [f32; 11] = [
        core::f32::consts::FRAC_2_SQRT_PI,
        -0.376_126_4,
        0.112_837_92,
        -0.026_866_17,
        0.005_223_977,
        -8.548_327e-4,
        1.205_533_6e-4,
        -1.492_565e-5,
        1.646_211_4e-6,
        -1.636_584_5e-7,
        1.480_719_3e-8,
    ];
    let x2 = x * x;
    let mut p = splat(C[10]);
    for &c in C[..10].iter().rev() {
        p = p.mul_add(x2, splat(c));
    }
    x * p
}

/// erfc(z) for z ≥ 1: Numerical Recipes' Chebyshev fit `erfcc` (Press et al., Numerical
/// Recipes in C, 2nd ed., §6.2), relative error < 1.2e-7 everywhere.
#[inline(always)]
fn erfc_tail(z: Vf) -> Vf {
    const C: [f32; 10] = [
        -1.265_512_2,
        1.000_023_7,
        0.374_091_96,
        0.096_784_18,
        -0.186_288_06,
        0.278_868_07,
        -1.135_204,
        1.488_515_9,
        -0.822_152_23,
        0.170_872_77,
    ];
    let t = splat(1.0) / splat(0.5).mul_add(z, splat(1.0));
    let mut p = splat(C[9]);
    for &c in C[..9].iter().rev() {
        p = p.mul_add(t, splat(c));
    }
    t * (p - z * z).exp()
}

/// erfc(z) for z ≥ 0 (relative error ~1e-7: the Taylor form below 1, `erfc_tail` above).
#[inline]
pub fn erfc_pos(z: Vf) -> Vf {
    let small = z.simd_lt(splat(1.0));
    small.select(splat(1.0) - erf_taylor(z), erfc_tail(z.max(splat(1.0))))
}

/// The error function, absolute error ~1e-7 (odd; `erf_taylor` for |x| < 1, 1 − `erfc_tail`
/// beyond).
#[inline]
pub fn erf(x: Vf) -> Vf {
    let a = x.abs();
    let small = a.simd_lt(splat(1.0));
    let big = (splat(1.0) - erfc_tail(a.max(splat(1.0)))).copysign(x);
    small.select(erf_taylor(x), big)
}

/// Inverse error function on (−1, 1): Giles' single-precision approximation (M. Giles,
/// "Approximating the erfinv function", GPU Computing Gems Jade, 2011: a polynomial in
/// w = −ln(1 − x²) on two ranges), then one Newton step on [`erf`] (which removes the fit's
/// error; what is left is erf's own). ±1 give ±∞ (−ln 0), NaN outside.
#[inline]
pub fn erfinv(x: Vf) -> Vf {
    const LO: [f32; 9] = [
        1.501_409_4,
        0.246_640_73,
        -0.004_177_681_6,
        -0.001_253_725,
        2.185_808_7e-4,
        -4.391_506_5e-6,
        -3.523_387_7e-6,
        3.432_739_4e-7,
        2.810_226_4e-8,
    ];
    const HI: [f32; 9] = [
        2.832_976_8,
        1.001_674,
        0.009_438_870_5,
        -0.007_622_461_3,
        0.005_739_507_7,
        -0.003_673_428_4,
        0.001_349_343_2,
        1.009_505_6e-4,
        -2.002_142_6e-4,
    ];
    let one = splat(1.0);
    // (1 − x)(1 + x): 1 − |x| is exact for |x| ≥ 1/2 (Sterbenz), so the product keeps the
    // tail's relative precision.
    let a = x.abs();
    let w = -((one - a) * (one + a)).ln();
    let lo = w.simd_lt(splat(5.0));
    let wl = w - splat(2.5);
    let wh = w.sqrt() - splat(3.0);
    let t = lo.select(wl, wh);
    let mut p = lo.select(splat(LO[8]), splat(HI[8]));
    for k in (0..8).rev() {
        p = p.mul_add(t, lo.select(splat(LO[k]), splat(HI[k])));
    }
    let y = p * x;
    // Newton on erf(y) = x: y −= (erf(y) − x)·(√π/2)·e^{y²}. Skipped where the derivative
    // overflows or y is infinite (|x| within an ulp of 1: the fit is as good as erf there).
    let e = (y * y).exp();
    let step = (erf(y) - x) * splat(0.5 / INV_SQRT_PI) * e;
    let ok = y.abs().simd_lt(splat(3.5));
    ok.select(y - step, y)
}

// ------------------------------------------------------------------------------------------
// The distribution

/// Per-lane microfacet distribution: GGX where !beckmann. α_u along the local x axis.
///
/// Mitsuba 3's `MicrofacetDistribution` (`include/mitsuba/render/microfacet.h`) with
/// `sample_visible = true`; after Walter, Marschner, Li, Torrance 2007 ("Microfacet Models for
/// Refraction through Rough Surfaces") for D and the separable Smith G, Heitz 2014
/// ("Understanding the Masking-Shadowing Function") for the anisotropic G1 and visible normals.
/// α below [`ALPHA_MIN`] is raised to it in every method.
#[derive(Clone, Copy, Debug)]
pub struct Microfacet {
    pub alpha_u: Vf,
    pub alpha_v: Vf,
    pub beckmann: Vb,
}

impl Microfacet {
    /// An isotropic GGX distribution.
    #[inline]
    pub fn ggx(alpha: Vf) -> Self {
        Self {
            alpha_u: alpha,
            alpha_v: alpha,
            beckmann: mask_none(),
        }
    }

    #[inline(always)]
    fn alphas(&self) -> (Vf, Vf) {
        (
            self.alpha_u.max(splat(ALPHA_MIN)),
            self.alpha_v.max(splat(ALPHA_MIN)),
        )
    }

    /// D(m), normalised so that ∫ D(m) cos θm dω = 1.
    ///
    /// GGX: 1/(π α_u α_v (x²/α_u² + y²/α_v² + z²)²); Beckmann:
    /// exp(−(x²/α_u² + y²/α_v²)/z²)/(π α_u α_v z⁴) (Walter et al. 2007, eqs. 25 and 33, in
    /// Mitsuba's anisotropic form). Like Mitsuba, D is 0 where D·cos θm ≤ 1e-20, which includes
    /// every m with m.z ≤ 0.
    #[inline]
    pub fn d(&self, m: &V3) -> Vf {
        let (au, av) = self.alphas();
        let sx = m.x / au;
        let sy = m.y / av;
        let s2 = sx.mul_add(sx, sy * sy);
        let z2 = m.z * m.z;
        let norm = splat(PI) * au * av;
        let q = s2 + z2;
        let ggx = splat(1.0) / (norm * q * q);
        let beck = (-(s2 / z2)).exp() / (norm * z2 * z2);
        let d = self.beckmann.select(beck, ggx);
        (d * m.z).simd_gt(splat(1e-20)).select(d, splat(0.0))
    }

    /// Smith's G1(v, m) for the anisotropic distribution (Heitz 2014, §5.3: the projected
    /// roughness α(φ) gives a = 1/(α tan θ) with α² tan² θ = (α_u² x² + α_v² y²)/z²).
    ///
    /// GGX: 2/(1 + sqrt(1 + α² tan² θ)), as Mitsuba. Beckmann: the exact 1/(1 + Λ(a)),
    /// Λ(a) = (e^{−a²}/(a√π) − erfc a)/2 (Walter et al. 2007, eq. 27's integrand closed form).
    /// Mitsuba uses Walter's rational fit (3.535a + 2.181a²)/(1 + 2.276a + 2.577a²) (1 for
    /// a ≥ 1.6) instead, within 0.35 % of the exact value; we keep the exact form because the
    /// visible-normal pdf `pdf_visible` then integrates to 1 and is exactly the density that
    /// `sample_visible` draws from.
    ///
    /// As Mitsuba: 1 at normal incidence (x = y = 0), and 0 where (v·m)·v.z ≤ 0 (a facet is not
    /// seen from its back side).
    #[inline]
    pub fn smith_g1(&self, v: &V3, m: &V3) -> Vf {
        let (au, av) = self.alphas();
        let zero = splat(0.0);
        let one = splat(1.0);
        let ax = au * v.x;
        let ay = av * v.y;
        let xy2 = ax.mul_add(ax, ay * ay);
        let vz = v.z.abs();
        // GGX in the division-free form 2|z|/(|z| + sqrt(z² + xy2)).
        let l = v.z.mul_add(v.z, xy2).sqrt();
        let ggx = (vz + vz) / (vz + l);
        // Beckmann: a = |z|/sqrt(xy2).
        let a = vz / xy2.sqrt();
        let lambda = splat(0.5) * ((-(a * a)).exp() * splat(INV_SQRT_PI) / a - erfc_pos(a));
        let beck = one / (one + lambda.max(zero));
        let g = self.beckmann.select(beck, ggx);
        let g = xy2.simd_eq(zero).select(one, g);
        (v.dot(*m) * v.z).simd_gt(zero).select(g, zero)
    }

    /// Smith's separable shadowing-masking G1(wi, m)·G1(wo, m) (Mitsuba's `G`).
    #[inline]
    pub fn g(&self, wi: &V3, wo: &V3, m: &V3) -> Vf {
        self.smith_g1(wi, m) * self.smith_g1(wo, m)
    }

    /// Visible normals of direction w (w.z > 0): (m, pdf of m = G1(w)·max(0, w·m)·D(m)/w.z).
    ///
    /// GGX: Heitz 2018 ("Sampling the GGX Distribution of Visible Normals", JCGT 7(4),
    /// listing 1): stretch w by (α_u, α_v, 1), sample the projected hemisphere of the
    /// stretched view (uniform disk warped towards its visible half), unstretch the normal.
    /// Beckmann: Heitz & d'Eon 2014 ("Importance Sampling Microfacet-Based BSDFs using the
    /// Distribution of Visible Normals") with Jakob's numerical inversion (W. Jakob 2014, "An
    /// Improved Visible Normal Sampling Routine for the Beckmann Distribution"), as Mitsuba:
    /// in the stretched configuration (α = 1) the visible slope along the view's azimuth has
    /// CDF C(x) = (1 + erf x)/2 + tan θ e^{−x²}/(2√π) for x ≤ cot θ; it is inverted for
    /// e = erf x by five Newton steps from the θ = π/2 solution, the cross slope is an
    /// independent Gaussian erfinv(2u₂ − 1); slopes are rotated to the view's azimuth and
    /// unstretched, m = normalize(−x, −y, 1).
    ///
    /// Changed from Mitsuba: five Newton steps, not three. Measured in f64 over a 199 × 399
    /// grid of (cos θ, u₁), three steps leave the erf-domain root off by up to 1.0e-5 (near
    /// u₁ → 1, where the visible density vanishes at x = cot θ), four by 8.6e-10, five reach
    /// the f64 fixed point (3e-15); the f32 kernel's remaining error is that of `erf`.
    ///
    /// The pdf is `pdf_visible(w, m)` of the returned m. Where w.z ≤ 0 the pdf is 0.
    #[inline]
    pub fn sample_visible(&self, w: &V3, u1: Vf, u2: Vf) -> (V3, Vf) {
        let (au, av) = self.alphas();
        let zero = splat(0.0);
        let one = splat(1.0);
        // Stretched view direction (shared by both distributions).
        let vh = normalize(&V3::new(au * w.x, av * w.y, w.z));
        let rxy2 = vh.x.mul_add(vh.x, vh.y * vh.y);
        let has_xy = rxy2.simd_gt(zero);
        let rxy = rxy2.sqrt();
        // Azimuth of the stretched view: (cos φ, sin φ); (1, 0) at normal incidence.
        let cphi = has_xy.select(vh.x / rxy, one);
        let sphi = has_xy.select(vh.y / rxy, zero);

        // --- GGX: Heitz 2018 in the frame (T1, T2, Vh), T1 = (−sin φ, cos φ, 0).
        let t1 = V3::new(-sphi, cphi, zero);
        let t2 = vh.cross(t1);
        let r = u1.sqrt();
        let (s, c) = (splat(TAU) * u2).sin_cos();
        let p1 = r * c;
        let p2 = r * s;
        let sh = splat(0.5) * (one + vh.z);
        let p2 = (one - sh) * (one - p1 * p1).max(zero).sqrt() + sh * p2;
        let pz = (one - p1 * p1 - p2 * p2).max(zero).sqrt();
        let nh = t1.mul_add(p1, t2.mul_add(p2, vh * pz));
        let m_ggx = V3::new(au * nh.x, av * nh.y, nh.z.max(zero));

        // --- Beckmann: slopes (x along the view's azimuth, y across), α = 1.
        let (sx, sy) = beckmann_slopes_11(vh.z, rxy, u1, u2);
        // Rotate by φ and unstretch: the normal is (−slope_x, −slope_y, 1).
        let gx = (cphi * sx - sphi * sy) * au;
        let gy = (sphi * sx + cphi * sy) * av;
        let m_beck = V3::new(-gx, -gy, one);

        let m = normalize(&V3::select(self.beckmann, m_beck, m_ggx));
        (m, self.pdf_visible(w, &m))
    }

    /// The density of `sample_visible`: D_w(m) = G1(w, m)·max(0, w·m)·D(m)/w.z (Heitz & d'Eon
    /// 2014, eq. 2), 0 where w.z ≤ 0.
    #[inline]
    pub fn pdf_visible(&self, w: &V3, m: &V3) -> Vf {
        let zero = splat(0.0);
        let wm = w.dot(*m).max(zero);
        let p = self.d(m) * self.smith_g1(w, m) * wm / w.z;
        w.z.simd_gt(zero).select(p, zero)
    }
}

/// Beckmann visible slopes for α = 1 and a view of cos θ = `c`, sin θ = `s` (both ≥ 0): the
/// slope x̃ along the view's azimuth (Jakob 2014's inversion in the erf domain, see
/// `Microfacet::sample_visible`) and the independent cross slope ỹ. Uniforms are clamped to
/// [1e-6, 1 − 1e-6] as Mitsuba does (the inversion's end points are infinite slopes).
#[inline(always)]
fn beckmann_slopes_11(c: Vf, s: Vf, u1: Vf, u2: Vf) -> (Vf, Vf) {
    let one = splat(1.0);
    let lo = splat(1e-6);
    let hi = splat(1.0 - 1e-6);
    let u1 = u1.max(lo).min(hi);
    let u2 = u2.max(lo).min(hi);
    // tan θ and cot θ; at normal incidence (s = 0) cot = ∞, erf(cot) = 1, tan·e^{−cot²} = 0.
    let tan = s / c;
    let cot = c / s;
    let maxval = erf(cot);
    let tail = splat(INV_SQRT_PI) * tan * (-(cot * cot)).exp();
    let tail = s.simd_gt(splat(0.0)).select(tail, splat(0.0));
    // Initial guess (Jakob 2014, as Mitsuba): exact in the limit θ → π/2, where the CDF is
    // dominated by its e^{−x²} term.
    let mut x = maxval - (maxval + one) * erf((-u1.ln()).sqrt());
    // The CDF scaled by its total mass 1 + maxval + tail (C is in units of 2·C here).
    let target = u1 * (one + maxval + tail);
    for _ in 0..5 {
        let slope = erfinv(x);
        let value = one + x + splat(INV_SQRT_PI) * tan * (-(slope * slope)).exp() - target;
        let deriv = one - slope * tan;
        // Kept inside the bracket (−1, erf cot] (Mitsuba does not clamp; a step past −1
        // would make erfinv NaN).
        x = (x - value / deriv)
            .max(splat(-1.0 + 1.0 / 16_777_216.0))
            .min(maxval);
    }
    let sx = erfinv(x);
    let sy = erfinv(splat(2.0).mul_sub(u2, one));
    (sx, sy)
}

// ------------------------------------------------------------------------------------------
// Conductors

/// Exact unpolarised Fresnel reflectance of a conductor of complex IOR η + ik (per channel).
///
/// The closed form of Mitsuba's `fresnel_conductor` (after K. D. Moeller, "Optics", 1988):
/// with s² = sin²θ, t = η² − k² − s², A = sqrt(t² + 4η²k²) (= a² + b², |n² − s²|) and
/// a = sqrt((A + t)/2), R_s = (A + c² − 2ac)/(A + c² + 2ac) and
/// R_p = R_s·(A c² + s⁴ − 2acs²)/(A c² + s⁴ + 2acs²), R = (R_s + R_p)/2. cos_i is clamped to
/// [0, 1] (light from outside the metal, as Mitsuba assumes). s² = (1 − c)(1 + c) keeps its
/// relative precision at normal incidence, and t is formed as (η − 1)(η + 1) − k² + c² so that
/// η² and s² never cancel. k = 0 is the dielectric Fresnel of η (tested), and η = 1, k = 0
/// gives R = 0 (R = 1 at exactly cos θ = 0, the grazing limit).
#[inline]
pub fn fresnel_conductor(cos_i: Vf, eta: &V3, k: &V3) -> V3 {
    let one = splat(1.0);
    let c = cos_i.max(splat(0.0)).min(one);
    let c2 = c * c;
    let s2 = (one - c) * (one + c);
    let s4 = s2 * s2;
    let chan = |e: Vf, kk: Vf| {
        // t = η² − k² − s² as (η − 1)(η + 1) − k² + c²: no cancellation of η² against s² ≈ 1
        // (η = 1, k = 0 gives t = c², R = 0 down to grazing).
        let t = ((e - one) * (e + one)).mul_add(one, -(kk * kk)) + c2;
        let ek = e * kk;
        let a2b2 = t.mul_add(t, splat(4.0) * ek * ek).sqrt();
        let a = (splat(0.5) * (a2b2 + t)).max(splat(0.0)).sqrt();
        let t1 = a2b2 + c2;
        let t2 = splat(2.0) * c * a;
        // t1 + t2 = 0 only for n² = sin²θ = 1 (η = 1, k = 0 at grazing): R = 1 there, the
        // grazing limit and what `bsdf::fresnel_dielectric` returns for η = 1 at cos θ = 0.
        let den = t1 + t2;
        let rs = den.simd_gt(splat(0.0)).select((t1 - t2) / den, splat(1.0));
        let t3 = a2b2.mul_add(c2, s4);
        let t4 = t2 * s2;
        let rp = rs * (t3 - t4) / (t3 + t4);
        splat(0.5) * (rs + rp)
    };
    V3::new(chan(eta.x, k.x), chan(eta.y, k.y), chan(eta.z, k.z))
}

/// A conductor: complex IOR η + ik per channel and Mitsuba's `specular_reflectance` factor.
#[derive(Clone, Copy, Debug)]
pub struct Conductor {
    pub eta: V3,
    pub k: V3,
    pub specular: V3,
}

/// Mitsuba's `conductor` (smooth): wi = (−wo.x, −wo.y, wo.z), weight = specular·F(cos θo),
/// pdf 0 (delta lobe); valid where wo.z > 0.
#[inline]
pub fn conductor_sample(c: &Conductor, wo: &V3) -> BsdfSample {
    let valid = wo.z.simd_gt(splat(0.0));
    let f = v3_mul(&fresnel_conductor(wo.z, &c.eta, &c.k), &c.specular);
    BsdfSample {
        wi: V3::new(-wo.x, -wo.y, wo.z),
        weight: V3::select(valid, f, v3_zero()),
        pdf: splat(0.0),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}

/// Mitsuba's `roughconductor::eval`/`pdf`: f·cos θi = specular·F(wo·h)·D(h)·G(wo, wi, h)/
/// (4 cos θo) with h = normalize(wo + wi) and the separable Smith G (Walter et al. 2007,
/// eq. 20), and the pdf of `roughconductor_sample`, D_wo(h)/(4 wo·h) = D(h)·G1(wo, h)/
/// (4 cos θo) (the visible-normal pdf through the reflection Jacobian, Heitz & d'Eon 2014,
/// eq. 17, with wo·h cancelled). Both 0 unless wo.z > 0 and wi.z > 0 and D(h) > 0.
#[inline]
pub fn roughconductor_eval(c: &Conductor, mf: &Microfacet, wo: &V3, wi: &V3) -> (V3, Vf) {
    let zero = splat(0.0);
    let h = normalize(&(*wo + *wi));
    let d = mf.d(&h);
    let g1o = mf.smith_g1(wo, &h);
    let g1i = mf.smith_g1(wi, &h);
    let ok = wo.z.simd_gt(zero) & wi.z.simd_gt(zero) & d.simd_gt(zero);
    let f = v3_mul(&fresnel_conductor(wo.dot(h), &c.eta, &c.k), &c.specular);
    let q = d * g1o / (splat(4.0) * wo.z);
    (
        V3::select(ok, v3_scale(&f, q * g1i), v3_zero()),
        ok.select(q, zero),
    )
}

/// Samples `roughconductor` as Mitsuba (visible normals): m from `Microfacet::sample_visible`
/// of wo, wi = 2(wo·m)m − wo, weight = specular·F(wo·m)·G1(wi, m) (f·cos/pdf with D and
/// G1(wo) cancelled), pdf = D_wo(m)/(4 wo·m). Invalid (weight 0, pdf 0) where wo.z ≤ 0 or wi
/// falls under the horizon: that is the VNDF mass the sampler loses, which the estimator
/// accounts for by being unbiased over the valid samples.
#[inline]
pub fn roughconductor_sample(
    c: &Conductor,
    mf: &Microfacet,
    wo: &V3,
    u1: Vf,
    u2: Vf,
) -> BsdfSample {
    let zero = splat(0.0);
    let (m, pm) = mf.sample_visible(wo, u1, u2);
    let om = wo.dot(m);
    let wi = m.mul_add(splat(2.0) * om, -*wo);
    let g1i = mf.smith_g1(&wi, &m);
    let pdf = pm / (splat(4.0) * om);
    let valid = wo.z.simd_gt(zero) & wi.z.simd_gt(zero) & pdf.simd_gt(zero) & g1i.simd_gt(zero);
    let f = v3_mul(&fresnel_conductor(om, &c.eta, &c.k), &c.specular);
    BsdfSample {
        wi,
        weight: V3::select(valid, v3_scale(&f, g1i), v3_zero()),
        pdf: valid.select(pdf, zero),
        valid,
        transmitted: mask_none(),
        eta: splat(1.0),
    }
}

// ------------------------------------------------------------------------------------------
// Dielectrics

/// A dielectric interface: η = η_int/η_ext (inside is −z) and Mitsuba's
/// `specular_reflectance` / `specular_transmittance` factors.
#[derive(Clone, Copy, Debug)]
pub struct Dielectric {
    pub eta: Vf,
    pub specular_r: V3,
    pub specular_t: V3,
}

/// Both hemispheres: wo.z < 0 means the ray arrives from inside. Includes transmission lobe
/// (wi on the other side), with Mitsuba's radiance-mode 1/η² factor.
///
/// Mitsuba's `roughdielectric::eval_pdf` (radiance mode), after Walter et al. 2007: with
/// η_r = η_t/η_i of wo's side (η entering from outside, 1/η from inside), the half vector is
/// h = normalize(wo + wi) for reflection (wo.z·wi.z > 0) and the generalised
/// h = normalize(wo + η_r wi) for transmission (eq. 16), flipped to +z. Both lobes require
/// (wo·h)·wo.z > 0 and (wi·h)·wi.z > 0 (Mitsuba's side filter). F = F(|wo·h|) of the side
/// wo·h is on.
/// - reflection: f·|cos θi| = specular_r·F·D·G/(4|cos θo|) (eq. 20),
///   pdf = D_{wo'}(h)·F/(4|wi·h|);
/// - transmission: Mitsuba's value (1/η_r²)·|(1 − F)·D·G·η_r²·(wo·h)(wi·h)/(cos θo·den²)|
///   (eq. 21 with the radiance 1/η_r² "missing term"), den = wo·h + η_r·(wi·h): the two η_r²
///   cancel exactly, so it is computed as |(1 − F)·D·G·(wo·h)(wi·h)/(cos θo·den²)|;
///   pdf = D_{wo'}(h)·(1 − F)·η_r²|wi·h|/den² (eq. 17's Jacobian),
///
/// where wo' = wo flipped to +z and D_{wo'} the visible-normal pdf. Both 0 where wo.z = 0
/// (Mitsuba ignores grazing configurations), and where h is undefined (η = 1, wi = −wo).
#[inline]
pub fn roughdielectric_eval(d: &Dielectric, mf: &Microfacet, wo: &V3, wi: &V3) -> (V3, Vf) {
    let zero = splat(0.0);
    let one = splat(1.0);
    let (ci, co) = (wo.z, wi.z);
    let reflect = (ci * co).simd_gt(zero);
    let outside = ci.simd_gt(zero);
    let inv_eta = one / d.eta;
    let eta_r = outside.select(d.eta, inv_eta);
    let hs = wi.mul_add(reflect.select(one, eta_r), *wo);
    let hl2 = hs.length_squared();
    let h = v3_scale(&hs, (one / hl2.sqrt()).copysign(hs.z));
    let oh = wo.dot(h);
    let ih = wi.dot(h);
    let ok =
        !ci.simd_eq(zero) & hl2.simd_gt(zero) & (oh * ci).simd_gt(zero) & (ih * co).simd_gt(zero);
    let dd = mf.d(&h);
    let f = fresnel_dielectric(oh.abs(), oh.simd_ge(zero).select(d.eta, inv_eta));
    let g = mf.g(wo, wi, &h);
    let wo_up = v3_scale(wo, one.copysign(ci));
    let pm = mf.pdf_visible(&wo_up, &h);
    // Reflection.
    let vr = f * dd * g / (splat(4.0) * ci.abs());
    let pr = pm * f / (splat(4.0) * ih.abs());
    // Transmission.
    let den = eta_r.mul_add(ih, oh);
    let den2 = den * den;
    let vt = ((one - f) * dd * g * oh * ih / (ci * den2)).abs();
    let pt = pm * (one - f) * (eta_r * eta_r * ih).abs() / den2;
    let fr = v3_scale(&d.specular_r, vr);
    let ft = v3_scale(&d.specular_t, vt);
    let fc = V3::select(reflect, fr, ft);
    let pdf = reflect.select(pr, pt);
    let ok = ok & pdf.simd_gt(zero);
    (V3::select(ok, fc, v3_zero()), ok.select(pdf, zero))
}

/// Samples `roughdielectric` as Mitsuba: m from the visible normals of wo' (wo flipped to +z),
/// F = F(|wo·m|) on wo·m's side; reflection where u0 ≤ F (wi = 2(wo·m)m − wo), else
/// refraction through m by Mitsuba's `refract`: wi = m·((wo·m)/η_it + cos θt) − wo/η_it with
/// η_it = η_t/η_i of the crossing and cos θt = −sign(wo·m)·sqrt(1 − (1 − (wo·m)²)/η_it²)
/// (TIR gives F = 1: always reflection). weight = specular·G1(wi, m), times 1/η_it² on
/// refraction (radiance mode); pdf = D_{wo'}(m)·(F or 1 − F)·|dh/dwi| as in
/// `roughdielectric_eval`; `eta` = η_it on refraction, 1 on reflection. Invalid (weight 0, pdf
/// 0) where wo.z = 0 or wi lands on the wrong side of m for its hemisphere (G1(wi, m) = 0).
#[inline]
pub fn roughdielectric_sample(
    d: &Dielectric,
    mf: &Microfacet,
    wo: &V3,
    u0: Vf,
    u1: Vf,
    u2: Vf,
) -> BsdfSample {
    let zero = splat(0.0);
    let one = splat(1.0);
    let ci = wo.z;
    let sgn = one.copysign(ci);
    let wo_up = V3::new(wo.x * sgn, wo.y * sgn, ci.abs());
    let (m, pm) = mf.sample_visible(&wo_up, u1, u2);
    let om = wo.dot(m);
    let front = om.simd_ge(zero);
    let eta_it = front.select(d.eta, one / d.eta);
    let f = fresnel_dielectric(om.abs(), eta_it);
    let reflect = u0.simd_le(f);
    // Refraction (Mitsuba's `fresnel` cos θt with the sign of the far side, then `refract`).
    let eta_ti = one / eta_it;
    // cos²θt = 1 − (1 − (wo·m)²)/η_it², formed as (1 − 1/η_it)(1 + 1/η_it) + ((wo·m)/η_it)²:
    // no cancellation of 1 against sin²θt (η_it = 1 gives cos θt = |wo·m| and wi = −wo).
    let om_t = om * eta_ti;
    let ct2 = ((one - eta_ti) * (one + eta_ti)).mul_add(one, om_t * om_t);
    let ct = ct2.max(zero).sqrt();
    let ct = -ct.copysign(om);
    let wt = m.mul_add(om.mul_add(eta_ti, ct), -(*wo * eta_ti));
    let wr = m.mul_add(splat(2.0) * om, -*wo);
    let wi = V3::select(reflect, wr, wt);
    let im = wi.dot(m);
    let g1i = mf.smith_g1(&wi, &m);
    let den = eta_it.mul_add(im, om);
    let dwh_r = one / (splat(4.0) * im);
    let dwh_t = eta_it * eta_it * im / (den * den);
    let dwh = reflect.select(dwh_r, dwh_t).abs();
    let pdf = pm * reflect.select(f, one - f) * dwh;
    let valid = !ci.simd_eq(zero) & pdf.simd_gt(zero) & g1i.simd_gt(zero);
    let w = g1i * reflect.select(one, eta_ti * eta_ti);
    let spec = V3::select(reflect, d.specular_r, d.specular_t);
    BsdfSample {
        wi,
        weight: V3::select(valid, v3_scale(&spec, w), v3_zero()),
        pdf: valid.select(pdf, zero),
        valid,
        transmitted: valid & !reflect,
        eta: (valid & !reflect).select(eta_it, one),
    }
}

/// Mitsuba's thindielectric (delta reflection or straight pass-through, with its inter-reflection sum).
///
/// R = F(|cos θo|, η) of one interface, R' = R + T²R + T²R³ + … = 2R/(1 + R) for the two
/// interfaces of a thin slab with T = 1 − R; reflect where u0 ≤ R' (wi = (−wo.x, −wo.y, wo.z),
/// weight specular_r), else pass straight through (wi = −wo, weight specular_t, `transmitted`
/// set, `eta` 1: the ray leaves into the medium it came from). pdf 0 (delta lobes); every lane
/// valid, both sides alike.
#[inline]
pub fn thindielectric_sample(d: &Dielectric, wo: &V3, u0: Vf) -> BsdfSample {
    let one = splat(1.0);
    let r = fresnel_dielectric(wo.z.abs(), d.eta);
    let r2 = (r + r) / (one + r);
    let reflect = u0.simd_le(r2);
    let wi = V3::select(reflect, V3::new(-wo.x, -wo.y, wo.z), -*wo);
    BsdfSample {
        wi,
        weight: V3::select(reflect, d.specular_r, d.specular_t),
        pdf: splat(0.0),
        valid: crate::simd::mask_all(),
        transmitted: !reflect,
        eta: one,
    }
}
