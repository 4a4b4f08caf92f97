//! Plastic and roughplastic kernels (Mitsuba 3's model) against their f64 twins, their tables
//! against brute-force integration and against Mitsuba 3.9.1's own tables, and statistical tests
//! of the samplers.
//!
//! Notation as in tests/bsdf.rs: u = 2^-24, γ(n) = n·u/(1 − n·u). Chi-square at significance
//! 1e-4 (Wilson–Hilferty), Monte Carlo means at k = 5 standard errors.

// Lane loops index several per-lane arrays and the kernel's lanes in step.
#![allow(clippy::needless_range_loop)]

use luch_kernels::bsdf::BsdfSample;
use luch_kernels::lanes::V3;
use luch_kernels::plastic::*;
use luch_kernels::reference::bsdf::fresnel_dielectric_ref;
use luch_kernels::reference::plastic::*;
use luch_kernels::simd::{lane, lane_true, mask_from_bools, Vf, LANES};

mod common;
use common::bsdf_support::*;
use common::{gamma, SplitMix};

/// A unit direction in the upper hemisphere, rounded to f32 per component; 10% grazing
/// (z in [1e-5, 1e-2]), 5% within 1e-3 of the normal (as tests/bsdf.rs draws them).
fn upper(g: &mut SplitMix) -> [f32; 3] {
    let z = if g.chance(0.1) {
        10f64.powf(g.range(-5.0, -2.0))
    } else if g.chance(0.05) {
        1.0 - 10f64.powf(g.range(-7.0, -3.0))
    } else {
        g.f().max(1e-3)
    };
    let s = (1.0 - z * z).sqrt();
    let phi = g.range(0.0, std::f64::consts::TAU);
    [(s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32]
}

fn rgb(g: &mut SplitMix) -> [f32; 3] {
    [g.f() as f32, g.f() as f32, g.f() as f32]
}

/// Worst ratio error/bound seen, for the report lines.
#[derive(Default)]
struct Worst {
    ratio: f64,
    n: usize,
}

impl Worst {
    fn check(&mut self, err: f64, bound: f64, ctx: &dyn Fn() -> String) {
        assert!(
            err.is_finite() && err <= bound,
            "{}: error {err:e} > bound {bound:e}",
            ctx()
        );
        self.n += 1;
        if bound > 0.0 {
            self.ratio = self.ratio.max(err / bound);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Setup: Gauss–Legendre, the diffuse Fresnel reflectance fit

#[test]
fn gauss_legendre_integrates_polynomials_exactly() {
    for n in [1usize, 2, 5, 24, 32, 128] {
        let (mut x, mut w) = (vec![0.0; n], vec![0.0; n]);
        gauss_legendre(&mut x, &mut w);
        assert!(x.windows(2).all(|p| p[0] < p[1]) && x[0] > -1.0 && x[n - 1] < 1.0);
        assert!(w.iter().all(|&w| w > 0.0));
        // The n-point rule is exact for degree ≤ 2n − 1: ∫ x^k = 2/(k+1) (k even), 0 (odd).
        // Each sum rounds n times on terms ≤ max w (and |x^k| ≤ 1): ≤ 2n·ε·Σw.
        let mut worst: f64 = 0.0;
        for k in 0..2 * n {
            let s: f64 = (0..n).map(|i| w[i] * x[i].powi(k as i32)).sum();
            let want = if k % 2 == 0 {
                2.0 / (k + 1) as f64
            } else {
                0.0
            };
            worst = worst.max((s - want).abs());
            assert!(
                (s - want).abs() <= 4.0 * n as f64 * f64::EPSILON,
                "n {n} k {k}: {s} vs {want}"
            );
        }
        // Degree 2n is the first it misses, by exactly E = 2^(2n+1)(n!)⁴/((2n+1)((2n)!)²)
        // for x^(2n) (A&S 25.4.29's remainder with f^(2n)/(2n)! = 1); large enough to see
        // against the rounding for n ≤ 10.
        if n <= 10 {
            let s: f64 = (0..n).map(|i| w[i] * x[i].powi(2 * n as i32)).sum();
            let fact = |m: usize| (1..=m).map(|k| k as f64).product::<f64>();
            let e = 2f64.powi(2 * n as i32 + 1) * fact(n).powi(4)
                / ((2 * n + 1) as f64 * fact(2 * n).powi(2));
            let miss = 2.0 / (2 * n + 1) as f64 - s;
            assert!(
                (miss - e).abs() <= 1e-9 * e + 8.0 * n as f64 * f64::EPSILON,
                "n {n}: {miss} vs {e}"
            );
        }
        println!("gauss–legendre n {n}: max error on x^k, k < 2n: {worst:.1e}");
    }
}

#[test]
fn fresnel_diffuse_reflectance_matches_twin_and_integral() {
    let mut worst_twin: f64 = 0.0;
    let (mut worst_int_lo, mut worst_int_hi): (f64, f64) = (0.0, 0.0);
    for k in 0..=2000 {
        let eta = (0.25 + 3.75 * k as f64 / 2000.0) as f32;
        let got = fresnel_diffuse_reflectance(eta) as f64;
        let want = fresnel_diffuse_reflectance_ref(eta as f64);
        // Horner in x = fl(1/η): each of the 5 steps rounds its fma once, error ≤ γ(5)·Σ|c_k x^k|
        // (Higham §5.1) — the same for the 3 fmas of the η < 1 branch; the rounded 1/η adds
        // |p'(x)|·u·x. Coefficients are f32 roundings of the decimal ones: u·Σ|c_k x^k| more.
        let x = 1.0 / eta as f64;
        let (mag, dmag) = if eta < 1.0 {
            let e = eta as f64;
            (
                1.4399 * e * e + 0.7099 * e + 0.6681 + 0.0636 * x,
                0.0636 * x,
            )
        } else {
            let c = [0.919317, 3.4793, 6.75335, 7.80989, 4.98554, 1.36881];
            (
                (0..6).map(|j| c[j] * x.powi(j as i32)).sum::<f64>(),
                (1..6)
                    .map(|j| j as f64 * c[j] * x.powi(j as i32))
                    .sum::<f64>(),
            )
        };
        let bound = gamma(6.0) * mag + U * dmag * 1.01;
        assert!(
            (got - want).abs() <= bound,
            "η {eta}: {got} vs {want} (bound {bound:e})"
        );
        worst_twin = worst_twin.max((got - want).abs() / bound);
        // Against the quantity the fits approximate, 2∫F(μ)μ dμ, on the IOR range fresnel.h
        // documents (|η| or |1/η| in [1, 2]).
        let exact = diffuse_reflectance_integral_ref(eta as f64);
        if (0.5..1.0).contains(&eta) {
            worst_int_lo = worst_int_lo.max((want - exact).abs());
        } else if (1.0..=2.0).contains(&eta) {
            worst_int_hi = worst_int_hi.max((want - exact).abs());
        }
    }
    println!(
        "fresnel_diffuse_reflectance: max err/bound vs twin {worst_twin:.3}; max |fit − 2∫Fμ| \
         η ∈ [0.5, 1): {worst_int_lo:.2e}, η ∈ [1, 2]: {worst_int_hi:.2e}"
    );
    // fresnel.h states Egan & Hilgeman's fit (η < 1) at 0.1%–0.6% relative for 1/η in [1, 2]
    // and d'Eon & Irving's (η > 1) at 0.1% for η in [1, 2]. Relative claims cannot hold at
    // η → 1, where the integral → 0 and the fits do not (0.000207 at η = 1): measured, the
    // absolute errors are 1.52e-3 and 2.07e-4; asserted at 2e-3 and 2.5e-4, and d'Eon & Irving's
    // 0.1% relative where the scenes use it (η in [1.3, 2]).
    assert!(worst_int_lo <= 2e-3);
    assert!(worst_int_hi <= 2.5e-4);
    for k in 0..=70 {
        let eta = 1.3 + 0.01 * k as f64;
        let (fit, exact) = (
            fresnel_diffuse_reflectance_ref(eta),
            diffuse_reflectance_integral_ref(eta),
        );
        assert!(
            (fit - exact).abs() <= 1e-3 * exact,
            "η {eta}: {fit} vs {exact}"
        );
    }
}

#[test]
fn diffuse_reflectance_integral_is_consistent() {
    // The integral twin itself: the reciprocity of the Fresnel equations gives
    // η²(1 − Fdr(1/η)) = 1 − Fdr(η) (Stokes: the diffuse transmittances from both sides relate by
    // η²), an identity independent of the quadrature; and Fdr(1) = 0.
    for eta in [1.0, 1.2, 1.33, 1.5, 1.9, 2.4, 3.0] {
        let ext = diffuse_reflectance_integral_ref(eta);
        let int = diffuse_reflectance_integral_ref(1.0 / eta);
        let lhs = eta * eta * (1.0 - int);
        assert!(
            (lhs - (1.0 - ext)).abs() < 1e-11,
            "η {eta}: {lhs} vs {}",
            1.0 - ext
        );
    }
    assert!(diffuse_reflectance_integral_ref(1.0).abs() < 1e-15);
}

#[test]
fn plastic_setup_is_mitsubas() {
    let (fdr, w) = plastic_setup([0.2, 0.4, 0.6], [1.0; 3], 1.5);
    assert_eq!(fdr, fresnel_diffuse_reflectance(1.0 / 1.5));
    assert_eq!(w, 1.0 / 1.4);
    let (_, w0) = plastic_setup([0.3; 3], [0.0; 3], 1.5);
    assert_eq!(w0, 0.0);
}

// ---------------------------------------------------------------------------------------------
// 2. Smooth plastic against its twin

/// Error bound of the kernels' Fresnel reflectance (`bsdf::fresnel_dielectric`, the g form) at
/// incidence cosine c into η (outside index 1), and its exact g: tests/bsdf.rs derives it
/// (`fresnel_bound`, copied here for η_i = 1: the Fresnel kernel is shared, its bound too).
fn fresnel_err(c: f64, eta: f64) -> f64 {
    let (eta_i, eta_t) = (1.0, eta);
    let d = eta_t * eta_t - eta_i * eta_i;
    let g2 = d + eta_i * eta_i * c * c;
    let eps = gamma(4.0) * (d.abs() + eta_i * eta_i * c * c);
    let g = g2.max(0.0).sqrt();
    if g2 + eps <= 0.0 {
        return 0.0;
    }
    let gl = (g2 - eps).max(0.0).sqrt();
    let gh = (g2 + eps).sqrt() * (1.0 + U);
    let dg = (g - gl).max(gh - g);
    let ic = eta_i * c;
    let t2c = eta_t * eta_t * c;
    let drs = 2.0 * ic / (ic + gl).powi(2);
    let drp = 2.0 * t2c * eta_i / (t2c + eta_i * gl).powi(2);
    let rref = fresnel_dielectric_ref(c, eta_t / eta_i);
    let dr = if gl == 0.0 {
        1.0 - rref
    } else {
        ((drs + drp) * dg).min(1.0)
    };
    dr + gamma(10.0) * 2.0 * rref + 1e-15
}

/// Random plastic parameters for one lane: η in [1.05, 2.5] (a tenth below 1: a coat less dense
/// than the outside, TIR from outside), reflectances in [0, 1] with black ones, both models.
fn plastic_params(g: &mut SplitMix) -> ([f32; 3], [f32; 3], f32, bool) {
    let eta = if g.chance(0.1) {
        g.range(0.6, 0.95)
    } else {
        g.range(1.05, 2.5)
    } as f32;
    let mut kd = rgb(g);
    let mut ks = if g.chance(0.7) { [1.0; 3] } else { rgb(g) };
    match g.below(8) {
        0 => kd = [0.0; 3],
        1 => ks = [0.0; 3],
        2 => kd = [1.0; 3],
        _ => {}
    }
    (kd, ks, eta, g.chance(0.5))
}

/// LANES random lanes: the kernel's parameters and each lane's twin.
fn plastic_lanes(g: &mut SplitMix) -> (Plastic, Vec<PlasticRef>) {
    let mut refs = Vec::new();
    let (mut kd, mut ks, mut eta, mut nl, mut fdr, mut w) =
        (vec![], vec![], vec![], [false; LANES], vec![], vec![]);
    for i in 0..LANES {
        let (d, s, e, n) = plastic_params(g);
        let (f, sw) = plastic_setup(d, s, e);
        // A black material (d̄ = s̄ = 0) has weight NaN in Mitsuba; the renderer never samples
        // it, the tests give it 1/2.
        let sw = if sw.is_nan() { 0.5 } else { sw };
        kd.push(d);
        ks.push(s);
        eta.push(e);
        nl[i] = n;
        fdr.push(f);
        w.push(sw);
        refs.push(PlasticRef {
            diffuse: d3(d),
            specular: d3(s),
            eta: e as f64,
            nonlinear: n,
            fdr_int: f as f64,
            spec_weight: sw as f64,
        });
    }
    let p = Plastic {
        diffuse: v3(&kd),
        specular: v3(&ks),
        eta: vf(&eta),
        nonlinear: mask_from_bools(nl),
        fdr_int: vf(&fdr),
        spec_weight: vf(&w),
    };
    (p, refs)
}

/// Relative rounding budget of ρ' = ρ/(1 − r·ρ) (or ρ/(1 − r)): the product, the subtraction
/// (relative to the difference: amplified by rρ/(1 − rρ)) and the quotient.
fn base_cond(p: &PlasticRef, k: usize) -> f64 {
    let rr = if p.nonlinear {
        p.diffuse[k] * p.fdr_int
    } else {
        p.fdr_int
    };
    3.0 + rr / (1.0 - rr)
}

/// Bounds on the kernel's diffuse-lobe f·cos (per channel) and pdf at (wo, wi), from the
/// twin's values: the roundings of the product (γ(10) beyond ρ', see `base_cond`) plus the
/// Fresnel errors propagated through (1 − F(θo))(1 − F(θi)) and through prob_diffuse, whose
/// derivative in F(θo) is −w(1 − w)/sum².
fn plastic_bounds(p: &PlasticRef, wo: [f64; 3], wi: [f64; 3]) -> ([f64; 3], f64) {
    let (f, pdf) = plastic_eval_ref(p, wo, wi);
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        // Outside the lobe both sides are exactly 0.
        return ([0.0; 3], 0.0);
    }
    let (dro, dri) = (fresnel_err(wo[2], p.eta), fresnel_err(wi[2], p.eta));
    let (fo, fi) = (
        fresnel_dielectric_ref(wo[2], p.eta),
        fresnel_dielectric_ref(wi[2], p.eta),
    );
    let w = p.spec_weight;
    let c = wi[2] / std::f64::consts::PI / (p.eta * p.eta);
    let bf = core::array::from_fn(|k| {
        let rho = if p.nonlinear {
            p.diffuse[k] / (1.0 - p.diffuse[k] * p.fdr_int)
        } else {
            p.diffuse[k] / (1.0 - p.fdr_int)
        };
        f[k] * gamma(10.0 + base_cond(p, k))
            + rho * c * (dro * (1.0 - fi) + dri * (1.0 - fo) + dro * dri)
            + 1e-40
    });
    let sum = fo * w + (1.0 - fo) * (1.0 - w);
    let bp = pdf * gamma(10.0)
        + if sum > 0.0 {
            wi[2] / std::f64::consts::PI * (dro * w * (1.0 - w) / (sum * sum)).min(1.0)
        } else {
            0.0
        };
    (bf, bp + 1e-40)
}

#[test]
fn plastic_matches_reference() {
    let mut g = SplitMix(51);
    let (mut we, mut wp, mut ws) = (Worst::default(), Worst::default(), Worst::default());
    let (mut boundary, mut spec_n) = (0usize, 0usize);
    for _ in 0..N_RANDOM / LANES {
        let (p, refs) = plastic_lanes(&mut g);
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| upper(&mut g)).collect();
        let wi: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = upper(&mut g);
                if g.chance(0.1) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let wo: Vec<[f32; 3]> = wo
            .iter()
            .map(|&w| {
                if g.chance(0.05) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let (f, pdf) = plastic_eval(&p, &v3(&wo), &v3(&wi));
        let s = plastic_sample(&p, &v3(&wo), vf(&u[0]), vf(&u[1]), vf(&u[2]));
        for i in 0..LANES {
            let r = &refs[i];
            let (o, w) = (d3(wo[i]), d3(wi[i]));
            let (fr, pr) = plastic_eval_ref(r, o, w);
            let (bf, bp) = plastic_bounds(r, o, w);
            let fk = get(&f, i);
            for k in 0..3 {
                we.check((fk[k] - fr[k]).abs(), bf[k], &|| {
                    format!("plastic f[{k}] {r:?} wo {o:?} wi {w:?}")
                });
            }
            wp.check((lane(pdf, i) as f64 - pr).abs(), bp, &|| {
                format!("plastic pdf {r:?} wo {o:?} wi {w:?}")
            });
            // Sampling: the lobe decision u0 < prob_specular, the kernel's prob_specular
            // within γ(6) and the Fresnel error through ∂ps/∂F = w(1 − w)/sum²; lanes closer
            // to the boundary than that are counted, not compared.
            let fo = fresnel_dielectric_ref(o[2].max(0.0), r.eta);
            let (ps, _) = lobe_probs_ref(fo, r.spec_weight);
            let sw = r.spec_weight;
            let sum = fo * sw + (1.0 - fo) * (1.0 - sw);
            let dps = gamma(6.0) * ps
                + if sum > 0.0 {
                    fresnel_err(o[2].max(0.0), r.eta) * sw * (1.0 - sw) / (sum * sum)
                } else {
                    0.0
                };
            if ((u[0][i] as f64) - ps).abs() <= dps {
                boundary += 1;
                continue;
            }
            let sr = plastic_sample_ref(r, o, u[0][i] as f64, u[1][i] as f64, u[2][i] as f64);
            assert_eq!(lane_true(s.valid, i), sr.valid, "valid {r:?} wo {o:?}");
            assert!(!lane_true(s.transmitted, i));
            if !sr.valid {
                assert_eq!(get(&s.weight, i), [0.0; 3]);
                assert_eq!(lane(s.pdf, i), 0.0);
                continue;
            }
            let (swi, sww) = (get(&s.wi, i), get(&s.weight, i));
            if sr.pdf == 0.0 {
                // The delta coat: exact mirror, weight specular·sum/w (= F/prob_specular):
                // γ(5) for the kernel's roundings, the Fresnel error through ∂(sum/w)/∂F.
                spec_n += 1;
                assert_eq!(swi, [-o[0], -o[1], o[2]]);
                assert_eq!(lane(s.pdf, i), 0.0);
                let dfo = fresnel_err(o[2], r.eta);
                for k in 0..3 {
                    let b = gamma(5.0) * sr.weight[k]
                        + r.specular[k] * dfo * (2.0 * sw - 1.0).abs() / sw;
                    ws.check((sww[k] - sr.weight[k]).abs(), b, &|| {
                        format!("plastic spec weight {r:?} wo {o:?}")
                    });
                }
            } else {
                // The diffuse lobe: the direction is cosine_hemisphere's (bounded in
                // tests/bsdf.rs: 16u per component); the weight and pdf are compared with the
                // twin's f/pdf and pdf at the kernel's own direction, whose f, pdf bounds are
                // plastic_bounds (the weight's relative bound: the sum of both, plus 1 division).
                let e = (0..3)
                    .map(|k| (swi[k] - sr.wi[k]).abs())
                    .fold(0.0, f64::max);
                assert!(e <= 16.0 * U, "plastic diffuse wi {swi:?} vs {:?}", sr.wi);
                let (fr, pr) = plastic_eval_ref(r, o, swi);
                let (bf, bp) = plastic_bounds(r, o, swi);
                wp.check((lane(s.pdf, i) as f64 - pr).abs(), bp, &|| {
                    format!("plastic sample pdf {r:?}")
                });
                for k in 0..3 {
                    let want = fr[k] / pr;
                    let b = want * (bf[k] / fr[k].max(1e-300) + bp / pr + gamma(2.0));
                    ws.check((sww[k] - want).abs(), b + 1e-30, &|| {
                        format!("plastic diffuse weight {r:?} wo {o:?} wi {swi:?}")
                    });
                }
            }
        }
    }
    println!(
        "plastic: {} evals, max err/bound f {:.3} pdf {:.3}; sample weights {:.3} ({} delta); \
         {boundary} lanes at the lobe decision's boundary",
        we.n / 3,
        we.ratio,
        wp.ratio,
        ws.ratio,
        spec_n
    );
    assert!(boundary <= N_RANDOM / 1000);
}

// ---------------------------------------------------------------------------------------------
// 3. Smooth plastic: white furnace against the model's closed form, reciprocity

/// Mean and standard error of `sample`'s weight (channel 0) over n samples of fresh uniforms,
/// invalid samples counted as 0; every weight finite and ≥ 0.
fn furnace(n: usize, g: &mut SplitMix, sample: &dyn Fn(Vf, Vf, Vf) -> BsdfSample) -> (f64, f64) {
    let (mut s1, mut s2) = (0.0, 0.0);
    for _ in 0..n / LANES {
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let s = sample(vf(&u[0]), vf(&u[1]), vf(&u[2]));
        for i in 0..LANES {
            let w = lane(s.weight.x, i) as f64;
            assert!(w.is_finite() && w >= 0.0, "weight {w}");
            s1 += w;
            s2 += w * w;
        }
    }
    let m = s1 / n as f64;
    (m, ((s2 / n as f64 - m * m) / n as f64).sqrt())
}

fn plastic_splat(kd: f32, ks: f32, eta: f32, nonlinear: bool) -> Plastic {
    let (fdr, w) = plastic_setup([kd; 3], [ks; 3], eta);
    Plastic {
        diffuse: V3::splat([kd; 3]),
        specular: V3::splat([ks; 3]),
        eta: Vf::splat(eta),
        nonlinear: mask_from_bools([nonlinear; LANES]),
        fdr_int: Vf::splat(fdr),
        spec_weight: Vf::splat(w),
    }
}

/// The smooth model's albedo for viewing cosine μo, in closed form: the coat reflects
/// ks·F(μo); the diffuse lobe integrates to ρ'·(1 − F(μo))·∫2μ(1 − F(μ))dμ/η² =
/// ρ'·(1 − F(μo))·(1 − Fdr(η))/η², and by η²(1 − Fdr(1/η)) = 1 − Fdr(η) (checked above) that is
/// ρ'·(1 − F(μo))·(1 − Fdr(1/η)): with ρ = 1 the linear model's albedo is 1 exactly where the
/// fit fdr_int equals the integral Fdr(1/η), and exceeds 1 by the fit's error otherwise.
fn plastic_albedo(kd: f64, ks: f64, eta: f64, fdr_fit: f64, nonlinear: bool, mu_o: f64) -> f64 {
    let fo = fresnel_dielectric_ref(mu_o, eta);
    let rho = kd / (1.0 - if nonlinear { kd * fdr_fit } else { fdr_fit });
    ks * fo + rho * (1.0 - fo) * (1.0 - diffuse_reflectance_integral_ref(eta)) / (eta * eta)
}

#[test]
fn plastic_white_furnace() {
    let mut g = SplitMix(61);
    let n = 400_000;
    let k = 5.0;
    for (kd, ks, eta, nl) in [
        (1.0f32, 1.0f32, 1.5f32, false),
        (1.0, 1.0, 1.5, true),
        (1.0, 1.0, 1.33, false),
        (1.0, 1.0, 2.2, false),
        (0.5, 1.0, 1.5, true),
        (0.8, 0.3, 1.5, false),
        (0.0, 1.0, 1.5, false),
    ] {
        let p = plastic_splat(kd, ks, eta, nl);
        let fdr = fresnel_diffuse_reflectance(1.0 / eta) as f64;
        for theta in [0.0, 30.0, 60.0, 85.0] {
            let wo = wo_at(theta);
            let (mean, se) = furnace(n, &mut g, &|u0, u1, u2| {
                plastic_sample(&p, &V3::splat(wo), u0, u1, u2)
            });
            let want = plastic_albedo(kd as f64, ks as f64, eta as f64, fdr, nl, wo[2] as f64);
            println!(
                "furnace plastic kd {kd} ks {ks} η {eta} nonlinear {nl} θo {theta}°: MC \
                 {mean:.5} ± {se:.1e}, model {want:.5}"
            );
            // The weights are within γ(16) of their exact values (plastic_matches_reference).
            assert!(
                (mean - want).abs() <= k * se + gamma(16.0) * want,
                "plastic furnace {mean} vs {want}"
            );
            // Energy: ≤ 1 up to the fit's own error, |fdr − Fdr(1/η)| ≤ 2e-3 for η ≤ 2 (asserted
            // above), which raises ρ' = 1/(1 − fdr) by at most 2e-3/(1 − fdr − 2e-3). (At
            // η = 2.2, outside the fit's documented range, Mitsuba's model gives 1.007.)
            if eta <= 2.0 {
                assert!(want <= 1.0 + 2e-3 / (1.0 - fdr - 2e-3));
            }
        }
    }
}

#[test]
fn plastic_reciprocity() {
    let mut g = SplitMix(71);
    let mut worst: f64 = 0.0;
    for _ in 0..N_RANDOM / LANES {
        let (p, _) = plastic_lanes(&mut g);
        let wo = v3(&(0..LANES).map(|_| upper(&mut g)).collect::<Vec<_>>());
        let wi = v3(&(0..LANES).map(|_| upper(&mut g)).collect::<Vec<_>>());
        let (f1, _) = plastic_eval(&p, &wo, &wi);
        let (f2, _) = plastic_eval(&p, &wi, &wo);
        for i in 0..LANES {
            let (zo, zi) = (lane(wo.z, i) as f64, lane(wi.z, i) as f64);
            for k in 0..3 {
                let (x, y) = (get(&f1, i)[k] / zi, get(&f2, i)[k] / zo);
                // (1 − F(θo))(1 − F(θi)) is the same product either way (commutative, bit for
                // bit); fl(z/π), the division by η² and the two products round differently: 2γ(5).
                let rel = if x == y {
                    0.0
                } else {
                    (x - y).abs() / x.abs().max(y.abs())
                };
                worst = worst.max(rel);
                assert!(rel <= 2.0 * gamma(5.0), "plastic reciprocity {x} {y}");
            }
        }
    }
    println!("plastic reciprocity: max relative |f(wo,wi) − f(wi,wo)| {worst:.2e}");
}

// ---------------------------------------------------------------------------------------------
// 4. Rough plastic: the tables

// Mitsuba 3.9.1's own tables (pip `mitsuba` 3.9.1, variant scalar_rgb), recovered through its
// public BSDF::eval: with specular_reflectance 0 and nonlinear, eval(wi = +z, wo at μ_j) =
// ρ/(1 − ρr)·μ_j·T(1)T(μ_j)/(πη²); the ratio of eval at ρ = 1 and ρ = 1/2 at μ = 1 gives r,
// then T(1) and each T(μ_j) (μ_j = j/63, the table's own nodes, where its lerp returns the
// entry). 7 digits printed; the recovery's own rounding is ~1e-7. The script (Python, run with
// `pip install mitsuba==3.9.1`):
//
//     import math, mitsuba as mi
//     mi.set_variant('scalar_rgb')
//     def bsdf(dist, alpha, eta, rho):
//         return mi.load_dict({'type': 'roughplastic', 'distribution': dist, 'alpha': alpha,
//             'int_ior': eta, 'ext_ior': 1.0, 'nonlinear': True,
//             'diffuse_reflectance': {'type': 'rgb', 'value': rho},
//             'specular_reflectance': {'type': 'rgb', 'value': 0.0}})
//     def ev(b, mu_i, mu_o):
//         si = mi.SurfaceInteraction3f(); si.sh_frame = mi.Frame3f([0, 0, 1])
//         si.wi = [math.sqrt(max(0, 1 - mu_i**2)), 0, mu_i]
//         return b.eval(mi.BSDFContext(), si, [math.sqrt(max(0, 1 - mu_o**2)), 0, mu_o])[0]
//     b1, bh = bsdf(dist, alpha, eta, 1.0), bsdf(dist, alpha, eta, 0.5)
//     q = ev(b1, 1, 1) / ev(bh, 1, 1); r = (q - 2) / (q - 1)
//     t1 = math.sqrt(ev(b1, 1, 1) * (1 - r) * math.pi * eta * eta)
//     t = [ev(b1, 1, max(1e-6, j / 63)) * (1 - r) * math.pi * eta**2 / max(1e-6, j / 63) / t1
//          for j in range(64)]
/// Mitsuba 3.9.1 roughplastic, beckmann α 0.3, int_ior 1.5, ext_ior 1: (T(μ_i), internal reflectance).
const MI_BECKMANN_03: ([f64; 64], f64) = (
    [
        0.6765784, 0.6855619, 0.6944515, 0.7032458, 0.7119445, 0.7205468, 0.7290488, 0.7374542,
        0.7457555, 0.7539534, 0.7620433, 0.7700223, 0.7778878, 0.7856353, 0.7932607, 0.8007593,
        0.8081258, 0.8153569, 0.8224448, 0.8293856, 0.8361731, 0.8428013, 0.8492639, 0.8555550,
        0.8616710, 0.8676038, 0.8733488, 0.8789010, 0.8842544, 0.8894076, 0.8943525, 0.8990907,
        0.9036169, 0.9079309, 0.9120317, 0.9159199, 0.9195974, 0.9230644, 0.9263257, 0.9293864,
        0.9322488, 0.9349207, 0.9374077, 0.9397178, 0.9418570, 0.9438332, 0.9456552, 0.9473285,
        0.9488632, 0.9502656, 0.9515429, 0.9527037, 0.9537544, 0.9547019, 0.9555529, 0.9563111,
        0.9569868, 0.9575823, 0.9581044, 0.9585571, 0.9589461, 0.9592754, 0.9595490, 0.9597718,
    ],
    0.52997085,
);

/// Mitsuba 3.9.1 roughplastic, ggx α 0.2, int_ior 1.5, ext_ior 1: (T(μ_i), internal reflectance).
const MI_GGX_02: ([f64; 64], f64) = (
    [
        0.6540758, 0.6635106, 0.6722874, 0.6807006, 0.6889796, 0.6972827, 0.7057133, 0.7143243,
        0.7231243, 0.7321007, 0.7412156, 0.7504187, 0.7596579, 0.7688793, 0.7780283, 0.7870582,
        0.7959276, 0.8045968, 0.8130386, 0.8212262, 0.8291406, 0.8367692, 0.8441017, 0.8511324,
        0.8578575, 0.8642766, 0.8703944, 0.8762126, 0.8817388, 0.8869783, 0.8919417, 0.8966335,
        0.9010687, 0.9052515, 0.9091956, 0.9129078, 0.9164021, 0.9196836, 0.9227644, 0.9256555,
        0.9283648, 0.9309003, 0.9332703, 0.9354868, 0.9375568, 0.9394849, 0.9412807, 0.9429528,
        0.9445061, 0.9459472, 0.9472825, 0.9485187, 0.9496610, 0.9507133, 0.9516817, 0.9525709,
        0.9533844, 0.9541263, 0.9548004, 0.9554084, 0.9559544, 0.9564393, 0.9568655, 0.9572299,
    ],
    0.48629858,
);

/// Mitsuba 3.9.1 roughplastic, ggx α 0.4, int_ior 1.5, ext_ior 1: (T(μ_i), internal reflectance).
const MI_GGX_04: ([f64; 64], f64) = (
    [
        0.5822875, 0.5997140, 0.6160870, 0.6314891, 0.6460044, 0.6597039, 0.6726573, 0.6849299,
        0.6965773, 0.7076550, 0.7182051, 0.7282716, 0.7378943, 0.7471035, 0.7559334, 0.7644047,
        0.7725452, 0.7803752, 0.7879104, 0.7951708, 0.8021643, 0.8089106, 0.8154167, 0.8216951,
        0.8277523, 0.8335987, 0.8392413, 0.8446870, 0.8499403, 0.8550108, 0.8599015, 0.8646185,
        0.8691675, 0.8735520, 0.8777783, 0.8818500, 0.8857716, 0.8895474, 0.8931837, 0.8966806,
        0.9000449, 0.9032816, 0.9063910, 0.9093791, 0.9122495, 0.9150043, 0.9176490, 0.9201854,
        0.9226166, 0.9249466, 0.9271760, 0.9293110, 0.9313496, 0.9332967, 0.9351545, 0.9369232,
        0.9386027, 0.9401946, 0.9416941, 0.9431011, 0.9444070, 0.9455979, 0.9466449, 0.9474761,
    ],
    0.34817052,
);

/// Mitsuba 3.9.1 roughplastic, beckmann α 0.2, int_ior 1.5, ext_ior 1: (T(μ_i), internal reflectance).
const MI_BECKMANN_02: ([f64; 64], f64) = (
    [
        0.5640059, 0.5774160, 0.5909011, 0.6044414, 0.6180185, 0.6316108, 0.6451942, 0.6587428,
        0.6722304, 0.6856275, 0.6989026, 0.7120240, 0.7249579, 0.7376733, 0.7501351, 0.7623123,
        0.7741749, 0.7856923, 0.7968378, 0.8075899, 0.8179272, 0.8278337, 0.8372955, 0.8463044,
        0.8548585, 0.8629539, 0.8705925, 0.8777842, 0.8845359, 0.8908601, 0.8967701, 0.9022833,
        0.9074148, 0.9121831, 0.9166059, 0.9207024, 0.9244893, 0.9279865, 0.9312092, 0.9341763,
        0.9369017, 0.9394020, 0.9416911, 0.9437849, 0.9456942, 0.9474322, 0.9490128, 0.9504438,
        0.9517380, 0.9529028, 0.9539487, 0.9548840, 0.9557180, 0.9564573, 0.9571071, 0.9576769,
        0.9581721, 0.9585956, 0.9589561, 0.9592570, 0.9595018, 0.9596980, 0.9598457, 0.9599523,
    ],
    0.56140460,
);

use luch_kernels::microfacet::Microfacet;
use luch_kernels::reference::microfacet::MicrofacetRef;
use luch_kernels::simd::Vu;

fn tables(alpha: f32, beckmann: bool, eta: f32) -> ([f32; ROUGH_T_RES], f32) {
    let mut t = [0.0; ROUGH_T_RES];
    let r = roughplastic_tables(alpha, beckmann, eta, &mut t);
    (t, r)
}

fn max_diff(a: &[f32; ROUGH_T_RES], b: &[f64; 64]) -> f64 {
    (0..64)
        .map(|i| (a[i] as f64 - b[i]).abs())
        .fold(0.0, f64::max)
}

/// This thread's time on a CPU in ns (Linux /proc/thread-self/schedstat), for the setup's
/// cost on a machine shared with other jobs; None elsewhere. Printed, never asserted.
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

#[test]
fn roughplastic_tables_match_mitsuba() {
    // The spaceship's materials (int_ior 1.5, α 0.2–0.4, both distributions). GGX: the rules
    // differ in the sampler's map of the unit square (Heitz 2018's polar disk here, Mitsuba's
    // concentric one), so the tables differ by the two quadrature errors — Mitsuba's is the
    // larger one (roughplastic_tables_match_brute_force measures ours: ≤ 1.5e-4); measured
    // ≤ 3.6e-4, asserted 5e-4. Beckmann: the same map (Jakob's inversion), but Mitsuba's G1 is
    // Walter's rational fit (≤ 0.35% off the exact G1 `Microfacet::smith_g1` computes, and
    // only where a = 1/(α tan θ) < 1.6): at α 0.2 the refracted rays almost never reach that
    // (measured 1.1e-6, asserted 5e-6), at α 0.3 they do (measured 2.5e-4, asserted 4e-4). r:
    // the smaller inner rule (rough_r_rule) and the same two causes; measured ≤ 2.3e-4 (Beckmann
    // 0.3), ≤ 5e-5 otherwise.
    for (name, alpha, beck, mi, tol_t, tol_r) in [
        ("ggx 0.2", 0.2f32, false, &MI_GGX_02, 5e-4, 1e-4),
        ("ggx 0.4", 0.4, false, &MI_GGX_04, 5e-4, 1e-4),
        ("beckmann 0.2", 0.2, true, &MI_BECKMANN_02, 5e-6, 2e-4),
        ("beckmann 0.3", 0.3, true, &MI_BECKMANN_03, 4e-4, 3e-4),
    ] {
        let t0 = std::time::Instant::now();
        let c0 = thread_cpu_ns();
        let (t, r) = tables(alpha, beck, 1.5);
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        let cpu_ms = thread_cpu_ns()
            .zip(c0)
            .map_or(f64::NAN, |(b, a)| (b - a) as f64 * 1e-6);
        let dt = max_diff(&t, &mi.0);
        let dr = (r as f64 - mi.1).abs();
        println!("tables {name} η 1.5: {ms:.1} ms wall, {cpu_ms:.1} ms on the CPU; max |T − T_mitsuba| {dt:.2e}, |r − r_mitsuba| {dr:.2e} (r {r:.7})");
        assert!(dt <= tol_t, "{name}: T differs from Mitsuba's by {dt:e}");
        assert!(dr <= tol_r, "{name}: r differs from Mitsuba's by {dr:e}");
    }
}

#[test]
fn roughplastic_tables_match_twin_rule() {
    // The same rules in f64 with the twin sampler (GGX: Heitz's listing in f64; Beckmann: the
    // exact inversion of the slope CDF by bisection, where the kernel takes three Newton steps).
    // Each table entry is a weighted mean (weights sum to 1) of integrand values in [0, 1], so
    // its error is at most the largest per-node difference of the integrand: the sampled m's
    // error (tests/microfacet.rs: ≤ ~1e-6 for these α) times the integrand's slope in m
    // (≤ ~2: F and G1 are Lipschitz away from TIR, where only the tiny R-side kinks sit), plus
    // the f32 sums (γ(LANES + n/LANES)·1 per row, rows added in f64): ≤ 2e-6 + 1e-6.
    for (alpha, beck, eta) in [
        (0.2f32, false, 1.5f32),
        (0.3, true, 1.5),
        (0.1, false, 1.33),
    ] {
        let (t, r) = tables(alpha, beck, eta);
        let (tr, rr) = roughplastic_tables_ref(
            alpha as f64,
            beck,
            eta as f64,
            rough_t_rule(eta),
            rough_r_rule(eta),
        );
        let dt = max_diff(&t, &tr);
        let dr = (r as f64 - rr).abs();
        println!("tables α {alpha} beckmann {beck} η {eta}: max |T − T_twin| {dt:.2e}, |r − r_twin| {dr:.2e}");
        assert!(dt <= 3e-6 && dr <= 3e-6);
    }
}

#[test]
fn roughplastic_internal_reflectance_matches_brute_force() {
    let (alpha, eta) = (0.2f32, 1.5f32);
    let (_, r) = tables(alpha, false, eta);
    let mf = MicrofacetRef::new(alpha as f64, alpha as f64, false);
    let mut sum = 0.0;
    for i in 0..64 {
        let mu = rough_table_mu_ref(i);
        let wi = [(1.0 - mu * mu).sqrt(), 0.0, mu];
        sum += rough_brute_ref(
            &mf,
            wi,
            1.0 / eta as f64,
            reflectance_integrand_ref,
            100,
            32,
        ) * mu;
    }
    let rb = sum / 64.0 * 2.0;
    println!("internal reflectance GGX α {alpha} η {eta}: tables {r:.7}, brute force {rb:.7}, Mitsuba 3.9.1 {:.7}", MI_GGX_02.1);
    assert!((r as f64 - rb).abs() <= 2e-4);
}

#[test]
fn roughplastic_tables_match_brute_force() {
    // The rules against the integrals themselves, brute force over the microfacet normals
    // (not through the sampler: composite 8-point Gauss–Legendre on 200 × 64 cells in (θm, φm)
    // of D_wi(m)·integrand). The brute force's own convergence: halving its cells in each
    // direction changes it by < 1e-8 (checked here). The remainder is the tables' quadrature
    // error, what Mitsuba's rule also carries: measured ≤ 7.5e-5 for T (32² rule), asserted
    // 1.5e-4. R(μ) (64² rule; TIR puts kinks inside the square) is off by up to 1.9e-3 at
    // grazing μ (Mitsuba's 128²: 1.8e-4), but r only takes R(μ)·μ: measured ≤ 7.2e-4,
    // asserted 1e-3; and r itself, errors of both signs averaging, against the 64-point mean
    // of the brute-force R(μ)μ (GGX α 0.2): measured below, asserted 2e-4.
    for (alpha, beck) in [(0.2f32, false), (0.3, true), (0.4, false)] {
        let eta = 1.5f32;
        let (t, _) = tables(alpha, beck, eta);
        let mf = MicrofacetRef::new(alpha as f64, alpha as f64, beck);
        let (mut wt, mut wr, mut wrm): (f64, f64, f64) = (0.0, 0.0, 0.0);
        for i in [0usize, 5, 21, 40, 63] {
            let mu = rough_table_mu_ref(i);
            let wi = [(1.0 - mu * mu).sqrt(), 0.0, mu];
            let bt = rough_brute_ref(&mf, wi, eta as f64, transmittance_integrand_ref, 200, 64);
            let bt2 = rough_brute_ref(&mf, wi, eta as f64, transmittance_integrand_ref, 100, 32);
            assert!(
                (bt - bt2).abs() < 1e-8,
                "brute force not converged: {bt} vs {bt2}"
            );
            let e = (t[i] as f64 - bt).abs();
            wt = wt.max(e);
            assert!(
                e <= 1.5e-4,
                "α {alpha} beckmann {beck} μ {mu}: T {} vs {bt}",
                t[i]
            );
            let inv = 1.0 / eta as f64;
            let rule = rough_rule_ref(&mf, wi, inv, rough_r_rule(eta), reflectance_integrand_ref);
            let br = rough_brute_ref(&mf, wi, inv, reflectance_integrand_ref, 200, 64);
            let e = (rule - br).abs();
            wr = wr.max(e);
            wrm = wrm.max(e * mu);
            assert!(
                e * mu <= 1e-3,
                "α {alpha} beckmann {beck} μ {mu}: R {rule} vs {br}"
            );
        }
        println!(
            "tables α {alpha} beckmann {beck}: max |T − ∫| {wt:.2e}, max |R(μ) rule − ∫| \
             {wr:.2e}, max μ·|R(μ) rule − ∫| {wrm:.2e}"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Rough plastic against its twin

/// Materials the random tests draw from: (α, Beckmann, η). Their tables are computed once.
const ROUGH_MATS: [(f32, bool, f32); 5] = [
    (0.2, false, 1.5),
    (0.3, true, 1.5),
    (0.05, false, 1.33),
    (0.6, true, 2.0),
    (0.4, false, 1.5),
];

fn rough_tables() -> (Vec<[f32; ROUGH_T_RES]>, Vec<f32>) {
    ROUGH_MATS.iter().map(|&(a, b, e)| tables(a, b, e)).unzip()
}

fn t64(t: &[f32; ROUGH_T_RES]) -> [f64; 64] {
    core::array::from_fn(|i| t[i] as f64)
}

/// LANES random rough lanes: kernel parameters, distribution, table index, and each lane's twins.
#[allow(clippy::type_complexity)]
fn rough_lanes(
    g: &mut SplitMix,
    r_int: &[f32],
) -> (
    Plastic,
    Microfacet,
    Vu,
    Vec<(PlasticRef, MicrofacetRef, usize)>,
) {
    let (p, mut refs) = plastic_lanes(g);
    let idx: Vec<usize> = (0..LANES).map(|_| g.below(ROUGH_MATS.len())).collect();
    let mut fdr = [0f32; LANES];
    let mut eta = [0f32; LANES];
    let mut alpha = [0f32; LANES];
    let mut beck = [false; LANES];
    let mut out = Vec::new();
    for i in 0..LANES {
        let (a, b, e) = ROUGH_MATS[idx[i]];
        fdr[i] = r_int[idx[i]];
        eta[i] = e;
        alpha[i] = a;
        beck[i] = b;
        refs[i].fdr_int = fdr[i] as f64;
        refs[i].eta = e as f64;
        out.push((refs[i], MicrofacetRef::new(a as f64, a as f64, b), idx[i]));
    }
    let p = Plastic {
        fdr_int: vf(&fdr),
        eta: vf(&eta),
        ..p
    };
    let mf = Microfacet {
        alpha_u: vf(&alpha),
        alpha_v: vf(&alpha),
        beckmann: mask_from_bools(beck),
    };
    let table = Vu::new(core::array::from_fn(|i| idx[i] as u32));
    (p, mf, table, out)
}

/// The coat's f·cos at half vector h (the twin's terms, h given).
fn coat_at(p: &PlasticRef, mf: &MicrofacetRef, wo: [f64; 3], wi: [f64; 3], h: [f64; 3]) -> f64 {
    let oh = wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2];
    fresnel_dielectric_ref(oh, p.eta) * mf.d(h) * mf.g(wo, wi, h) / (4.0 * wo[2])
}

/// Relative error bounds of the kernel's D and G1 against the twin's (tests/microfacet.rs's
/// d_bound and g1_bound: GGX γ(12) and γ(8); Beckmann γ(10) + E·γ(5) for D with E the exponent,
/// and G1's erfc-based Λ through G1²·ΔΛ).
fn d_rel(mf: &MicrofacetRef, m: [f64; 3]) -> f64 {
    if !mf.beckmann {
        return gamma(12.0);
    }
    let e = (m[0] * m[0] + m[1] * m[1]) / (mf.alpha_u * mf.alpha_u) / (m[2] * m[2]);
    gamma(10.0) + e * gamma(5.0)
}

fn g1_rel(mf: &MicrofacetRef, v: [f64; 3]) -> f64 {
    if !mf.beckmann {
        return gamma(8.0);
    }
    let r2 = v[0] * v[0] + v[1] * v[1];
    if r2 == 0.0 {
        return 0.0;
    }
    let a = v[2].abs() / (mf.alpha_u * r2.sqrt());
    let t = (-a * a).exp() / (a * std::f64::consts::PI.sqrt());
    let g1 = 1.0 / (1.0 + mf.lambda(v));
    gamma(2.0) + g1 * (gamma(8.0) * t + 1.3e-7 + gamma(12.0))
}

/// Bounds on the kernel's rough f·cos (per channel) and pdf at (wo, wi) against the twin fed the
/// same f32 table: the coat's terms by their relative bounds (D, both G1, F through
/// `fresnel_err`, γ(16) for the products and the normalisation), plus the coat's sensitivity to
/// the kernel's f32 half vector (|Δh| ≤ 4u·2/|wo + wi|: the sum, the norm, the quotient),
/// measured by moving the twin's h that far along both tangents; the base by γ(12) beyond ρ'
/// (`base_cond`) plus the lerp's rounded abscissa (63·c·u, times the table's slope).
fn rough_bounds(
    p: &PlasticRef,
    mf: &MicrofacetRef,
    t: &[f64; 64],
    wo: [f64; 3],
    wi: [f64; 3],
) -> ([f64; 3], f64) {
    if wo[2] <= 0.0 || wi[2] <= 0.0 {
        return ([0.0; 3], 0.0);
    }
    let (f, pdf) = roughplastic_eval_ref(p, mf, t, wo, wi);
    let hs: [f64; 3] = core::array::from_fn(|k| wo[k] + wi[k]);
    let l = (hs[0] * hs[0] + hs[1] * hs[1] + hs[2] * hs[2]).sqrt();
    let h = hs.map(|x| x / l);
    let coat = coat_at(p, mf, wo, wi, h);
    let oh = wo[0] * h[0] + wo[1] * h[1] + wo[2] * h[2];
    let fr = fresnel_dielectric_ref(oh, p.eta);
    let rel = d_rel(mf, h)
        + g1_rel(mf, wo)
        + g1_rel(mf, wi)
        + fresnel_err(oh.clamp(0.0, 1.0), p.eta) / fr
        + gamma(16.0);
    // Half-vector sensitivity by moving h (and, with it, the pdf's D·G1).
    let dh = 4.0 * U * 2.0 / l + 2.0 * U;
    let t1 = {
        let a = if h[0].abs() < 0.9 {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let c = [
            h[1] * a[2] - h[2] * a[1],
            h[2] * a[0] - h[0] * a[2],
            h[0] * a[1] - h[1] * a[0],
        ];
        let n = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
        c.map(|x| x / n)
    };
    let t2 = [
        h[1] * t1[2] - h[2] * t1[1],
        h[2] * t1[0] - h[0] * t1[2],
        h[0] * t1[1] - h[1] * t1[0],
    ];
    let (mut sens, mut psens): (f64, f64) = (0.0, 0.0);
    let q = |hh: [f64; 3]| mf.d(hh) * mf.smith_g1(wo, hh) / (4.0 * wo[2]);
    for (tt, s) in [(t1, 1.0), (t1, -1.0), (t2, 1.0), (t2, -1.0)] {
        let hp: [f64; 3] = core::array::from_fn(|k| h[k] + s * dh * tt[k]);
        let n = (hp[0] * hp[0] + hp[1] * hp[1] + hp[2] * hp[2]).sqrt();
        let hp = hp.map(|x| x / n);
        sens = sens.max((coat_at(p, mf, wo, wi, hp) - coat).abs());
        psens = psens.max((q(hp) - q(h)).abs());
    }
    let x = |c: f64| c.clamp(0.0, 1.0) * 63.0;
    let slope = |c: f64| {
        let k = (x(c) as usize).min(62);
        (t[k + 1] - t[k]).abs()
    };
    let (to, ti) = (luch_lerp(t, wo[2]), luch_lerp(t, wi[2]));
    let lerp_rel = (slope(wo[2]) * 64.0 * U + gamma(2.0) * to) / to
        + (slope(wi[2]) * 64.0 * U + gamma(2.0) * ti) / ti;
    let bf = core::array::from_fn(|k| {
        let spec = p.specular[k] * coat;
        let diff = f[k] - spec;
        spec * rel
            + p.specular[k] * sens * 1.01
            + diff.abs() * (gamma(12.0 + base_cond(p, k)) + lerp_rel)
            + 1e-35
    });
    let (ps, _) = lobe_probs_ref(1.0 - to, p.spec_weight);
    let bp = pdf * (gamma(12.0) + lerp_rel)
        + ps * (q(h) * (d_rel(mf, h) + g1_rel(mf, wo)) + psens * 1.01)
        + 1e-35;
    (bf, bp)
}

fn luch_lerp(t: &[f64; 64], c: f64) -> f64 {
    let x = c.clamp(0.0, 1.0) * 63.0;
    let k = (x as usize).min(62);
    t[k] + (t[k + 1] - t[k]) * (x - k as f64)
}

#[test]
fn roughplastic_matches_reference() {
    let (tabs, r_int) = rough_tables();
    let t64s: Vec<[f64; 64]> = tabs.iter().map(t64).collect();
    let mut g = SplitMix(81);
    let (mut we, mut wp, mut ws) = (Worst::default(), Worst::default(), Worst::default());
    let (mut boundary, mut spec_n, mut worst_dir) = (0usize, 0usize, 0.0f64);
    let n = N_RANDOM / 4;
    for _ in 0..n / LANES {
        let (p, mf, table, refs) = rough_lanes(&mut g, &r_int);
        let wo: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = upper(&mut g);
                if g.chance(0.05) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let wi: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = upper(&mut g);
                if g.chance(0.1) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let (f, pdf) = roughplastic_eval(&p, &mf, &tabs, table, &v3(&wo), &v3(&wi));
        let s = roughplastic_sample(
            &p,
            &mf,
            &tabs,
            table,
            &v3(&wo),
            vf(&u[0]),
            vf(&u[1]),
            vf(&u[2]),
        );
        for i in 0..LANES {
            let (r, m, ti) = (&refs[i].0, &refs[i].1, refs[i].2);
            let t = &t64s[ti];
            let (o, w) = (d3(wo[i]), d3(wi[i]));
            let (fr, pr) = roughplastic_eval_ref(r, m, t, o, w);
            let (bf, bp) = rough_bounds(r, m, t, o, w);
            let fk = get(&f, i);
            for k in 0..3 {
                we.check((fk[k] - fr[k]).abs(), bf[k], &|| {
                    format!(
                        "rough f[{k}] {r:?} {m:?} wo {o:?} wi {w:?}: {} vs {}",
                        fk[k], fr[k]
                    )
                });
            }
            wp.check((lane(pdf, i) as f64 - pr).abs(), bp, &|| {
                format!("rough pdf {r:?} {m:?} wo {o:?} wi {w:?}")
            });
            // Sampling: skip lanes at the lobe decision's boundary (prob_specular within
            // γ(8) and the lerp's error).
            let to = luch_lerp(t, o[2].max(0.0));
            let (ps, _) = lobe_probs_ref(1.0 - to, r.spec_weight);
            if ((u[0][i] as f64) - ps).abs() <= gamma(8.0) + 64.0 * U {
                boundary += 1;
                continue;
            }
            let sr =
                roughplastic_sample_ref(r, m, t, o, u[0][i] as f64, u[1][i] as f64, u[2][i] as f64);
            let swi = get(&s.wi, i);
            if o[2] > 0.0 {
                // The drawn direction: the same lobe, and the same map (the twin sampler's
                // accuracy is tests/microfacet.rs's; reflection doubles it): within 1e-4.
                let e = (0..3)
                    .map(|k| (swi[k] - sr.wi[k]).abs())
                    .fold(0.0, f64::max);
                worst_dir = worst_dir.max(e);
                assert!(
                    e <= 1e-4,
                    "rough wi {swi:?} vs {:?} ({r:?} {m:?} wo {o:?})",
                    sr.wi
                );
                if (u[0][i] as f64) < ps {
                    spec_n += 1;
                }
            }
            if !lane_true(s.valid, i) {
                assert_eq!(get(&s.weight, i), [0.0; 3]);
                assert_eq!(lane(s.pdf, i), 0.0);
                // The twin agrees where the direction is clearly invalid.
                if swi[2] < -1e-4 || o[2] <= 0.0 {
                    assert!(!sr.valid);
                }
                continue;
            }
            // Weight and pdf at the kernel's own direction, against the twin's f/pdf there.
            let (fr, pr) = roughplastic_eval_ref(r, m, t, o, swi);
            let (bf, bp) = rough_bounds(r, m, t, o, swi);
            wp.check((lane(s.pdf, i) as f64 - pr).abs(), bp, &|| {
                format!("rough sample pdf {r:?} {m:?} wo {o:?} wi {swi:?}")
            });
            let sw = get(&s.weight, i);
            for k in 0..3 {
                let want = fr[k] / pr;
                let b = (bf[k] + want * bp) / (pr - bp).max(1e-300) + want * gamma(1.0) + 1e-30;
                ws.check((sw[k] - want).abs(), b, &|| {
                    format!("rough weight {r:?} {m:?} wo {o:?} wi {swi:?}")
                });
            }
        }
    }
    println!(
        "roughplastic: {} evals, max err/bound f {:.3} pdf {:.3}; sample weights {:.3} \
         ({spec_n} coat samples), max |Δwi| {worst_dir:.1e}; {boundary} at the lobe boundary",
        we.n / 3,
        we.ratio,
        wp.ratio,
        ws.ratio
    );
    assert!(boundary <= n / 1000);
}

// ---------------------------------------------------------------------------------------------
// 6. Rough plastic: chi-square of the sampler, white furnace, reciprocity

/// tests/bsdf.rs's chi-square: `n` sampled directions binned over the sphere against
/// ∫_bin pdf (adaptive quadrature), bins pooled to expect ≥ 5, statistic below the 1e-4
/// quantile; also ∫ pdf = 1 over the sphere.
fn chi2_check(
    name: &str,
    n: usize,
    sample: &mut dyn FnMut(usize) -> [f32; 3],
    pdf: &dyn Fn([f64; 3]) -> f64,
) {
    use std::f64::consts::TAU;
    let mut counts = vec![0f64; NC * NP];
    for k in 0..n {
        let w = d3(sample(k));
        let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let c = (w[2] / l).clamp(-1.0, 1.0);
        let phi = w[1].atan2(w[0]).rem_euclid(TAU);
        let i = (((c + 1.0) / 2.0 * NC as f64) as usize).min(NC - 1);
        let j = ((phi / TAU * NP as f64) as usize).min(NP - 1);
        counts[i * NP + j] += 1.0;
    }
    let tol = 1e-9;
    let mut probs = vec![0f64; NC * NP];
    for i in 0..NC {
        let (c0, c1) = (
            -1.0 + 2.0 * i as f64 / NC as f64,
            -1.0 + 2.0 * (i + 1) as f64 / NC as f64,
        );
        for j in 0..NP {
            let (p0, p1) = (TAU * j as f64 / NP as f64, TAU * (j + 1) as f64 / NP as f64);
            probs[i * NP + j] = integrate(
                &|c| integrate(&|phi| pdf(dir(c, phi)), p0, p1, tol, 12),
                c0,
                c1,
                tol,
                8,
            );
        }
    }
    let total: f64 = probs.iter().sum();
    let mut cells: Vec<(f64, f64)> = probs
        .iter()
        .map(|p| p * n as f64)
        .zip(counts.iter().copied())
        .collect();
    cells.sort_by(|a, b| a.0.partial_cmp(&b.0).unwrap());
    let mut pooled: Vec<(f64, f64)> = Vec::new();
    let mut acc = (0.0, 0.0);
    for c in cells {
        if c.0 >= 5.0 && acc.0 == 0.0 {
            pooled.push(c);
        } else {
            acc = (acc.0 + c.0, acc.1 + c.1);
            if acc.0 >= 5.0 {
                pooled.push(acc);
                acc = (0.0, 0.0);
            }
        }
    }
    if acc.0 > 0.0 || acc.1 > 0.0 {
        if let Some(last) = pooled.last_mut() {
            last.0 += acc.0;
            last.1 += acc.1;
        }
    }
    let stat: f64 = pooled.iter().map(|(e, o)| (o - e) * (o - e) / e).sum();
    let dof = (pooled.len() - 1) as f64;
    let q = chi2_quantile(dof, Z_1E4);
    println!(
        "chi2 {name}: N {n}, {} cells, stat {stat:.1} < {q:.1}; ∫pdf {total:.7}",
        pooled.len()
    );
    assert!(
        (total - 1.0).abs() < 5e-5,
        "{name}: pdf integrates to {total}"
    );
    assert!(stat < q, "{name}: chi-square {stat} >= {q} (dof {dof})");
}

fn rough_splat(
    kd: f32,
    ks: f32,
    alpha: f32,
    beckmann: bool,
    eta: f32,
    nonlinear: bool,
) -> (
    Plastic,
    Microfacet,
    [f32; ROUGH_T_RES],
    PlasticRef,
    MicrofacetRef,
) {
    let (t, r) = tables(alpha, beckmann, eta);
    let w = specular_sampling_weight([kd; 3], [ks; 3]);
    let p = Plastic {
        diffuse: V3::splat([kd; 3]),
        specular: V3::splat([ks; 3]),
        eta: Vf::splat(eta),
        nonlinear: mask_from_bools([nonlinear; LANES]),
        fdr_int: Vf::splat(r),
        spec_weight: Vf::splat(w),
    };
    let mf = Microfacet {
        alpha_u: Vf::splat(alpha),
        alpha_v: Vf::splat(alpha),
        beckmann: mask_from_bools([beckmann; LANES]),
    };
    let pr = PlasticRef {
        diffuse: [kd as f64; 3],
        specular: [ks as f64; 3],
        eta: eta as f64,
        nonlinear,
        fdr_int: r as f64,
        spec_weight: w as f64,
    };
    (
        p,
        mf,
        t,
        pr,
        MicrofacetRef::new(alpha as f64, alpha as f64, beckmann),
    )
}

const N_CHI: usize = 400_000;

#[test]
fn chi2_roughplastic() {
    let mut g = SplitMix(91);
    for beck in [false, true] {
        for alpha in [0.1f32, 0.3, 0.6] {
            let (p, mf, t, pr, mr) = rough_splat(0.5, 1.0, alpha, beck, 1.5, false);
            let tabs = [t];
            let tt = t64(&t);
            for theta in [0.0, 50.0, 80.0] {
                let wo = wo_at(theta);
                let mut s = batched(&mut g, |u0, u1, u2| {
                    roughplastic_sample(
                        &p,
                        &mf,
                        &tabs,
                        Vu::splat(0),
                        &V3::splat(wo),
                        vf(u0),
                        vf(u1),
                        vf(u2),
                    )
                    .wi
                });
                let name = format!("roughplastic beckmann {beck} α {alpha} θo {theta}°");
                chi2_check(&name, N_CHI, &mut s, &|w| {
                    roughplastic_draw_pdf_ref(&pr, &mr, &tt, d3(wo), w)
                });
            }
        }
    }
}

#[test]
fn roughplastic_white_furnace() {
    let mut g = SplitMix(101);
    let n = 400_000;
    let k = 5.0;
    for (kd, ks, alpha, beck, nl) in [
        (1.0f32, 1.0f32, 0.2f32, false, false),
        (1.0, 1.0, 0.3, true, false),
        (1.0, 1.0, 0.6, false, true),
        (0.5, 1.0, 0.3, true, true),
        (0.0, 1.0, 0.4, false, false),
    ] {
        let (p, mf, t, pr, mr) = rough_splat(kd, ks, alpha, beck, 1.5, nl);
        let tabs = [t];
        let tt = t64(&t);
        for theta in [0.0, 45.0, 80.0] {
            let wo = wo_at(theta);
            let (mean, se) = furnace(n, &mut g, &|u0, u1, u2| {
                roughplastic_sample(&p, &mf, &tabs, Vu::splat(0), &V3::splat(wo), u0, u1, u2)
            });
            let q = albedo_quad(&|w| roughplastic_eval_ref(&pr, &mr, &tt, d3(wo), w).0[0]);
            // The model's own prediction of its diffuse share, from the tables alone:
            // ρ'·T(θo)·∫2μT(μ)dμ/η² (the lerped table integrated exactly: piecewise quadratic).
            let int_t = integrate(&|mu| 2.0 * mu * luch_lerp(&tt, mu), 0.0, 1.0, 1e-12, 63);
            let rho = kd as f64
                / (1.0
                    - if nl {
                        kd as f64 * pr.fdr_int
                    } else {
                        pr.fdr_int
                    });
            let diff = rho * luch_lerp(&tt, wo[2] as f64) * int_t / 2.25;
            let spec = albedo_quad(&|w| {
                let pr0 = PlasticRef {
                    diffuse: [0.0; 3],
                    ..pr
                };
                roughplastic_eval_ref(&pr0, &mr, &tt, d3(wo), w).0[0]
            });
            println!(
                "furnace roughplastic kd {kd} α {alpha} beckmann {beck} nonlinear {nl} θo \
                 {theta}°: MC {mean:.5} ± {se:.1e}, quadrature {q:.5} = coat {spec:.5} + base \
                 {diff:.5}"
            );
            assert!((mean - q).abs() <= k * se + 1e-5, "furnace {mean} vs {q}");
            assert!(
                (q - spec - diff).abs() <= 1e-6,
                "the base's share {} vs {diff}",
                q - spec
            );
            assert!(q <= 1.0 + 1e-6, "albedo {q}");
        }
    }
}

#[test]
fn roughplastic_reciprocity() {
    let (tabs, r_int) = rough_tables();
    let mut g = SplitMix(111);
    let mut worst: f64 = 0.0;
    for _ in 0..N_RANDOM / 4 / LANES {
        let (p, mf, table, refs) = rough_lanes(&mut g, &r_int);
        let wo = v3(&(0..LANES).map(|_| upper(&mut g)).collect::<Vec<_>>());
        let wi = v3(&(0..LANES).map(|_| upper(&mut g)).collect::<Vec<_>>());
        let (f1, _) = roughplastic_eval(&p, &mf, &tabs, table, &wo, &wi);
        let (f2, _) = roughplastic_eval(&p, &mf, &tabs, table, &wi, &wo);
        for i in 0..LANES {
            let (zo, zi) = (lane(wo.z, i) as f64, lane(wi.z, i) as f64);
            // h = (wo + wi)/|wo + wi| is the same bits either way (the sum commutes), but it is
            // not the exact bisector: |Δh| ≤ 8u/|wo + wi| (the f32 sum, the norm, the scale),
            // and (wo − wi)·Δh ≠ 0 makes the Fresnel cosines wo·h and wi·h differ by up to
            // 2|Δh|, besides the dots' roundings and the inputs' departure from unit length
            // (2γ(3) + 2u) — large for grazing opposite directions, where |wo + wi| is small;
            // through F's slope. The rest of F·D·G1·G1/(4 cos θo) and the base's products
            // round differently: 2γ(12).
            let eta = refs[i].0.eta;
            let (o, w) = (get(&wo, i), get(&wi, i));
            let hs: [f64; 3] = core::array::from_fn(|k| o[k] + w[k]);
            let l = (hs[0] * hs[0] + hs[1] * hs[1] + hs[2] * hs[2]).sqrt();
            let c = (o[0] * hs[0] + o[1] * hs[1] + o[2] * hs[2]) / l;
            let dc = 2.0 * gamma(3.0) + 2.0 * U + 2.0 * 8.0 * U / l;
            let fr = fresnel_dielectric_ref(c, eta);
            let slope = (fresnel_dielectric_ref((c + dc).min(1.0), eta)
                - fresnel_dielectric_ref((c - dc).max(0.0), eta))
            .abs();
            for k in 0..3 {
                let (x, y) = (get(&f1, i)[k] / zi, get(&f2, i)[k] / zo);
                let rel = if x == y {
                    0.0
                } else {
                    (x - y).abs() / x.abs().max(y.abs())
                };
                worst = worst.max(rel);
                assert!(
                    rel <= 2.0 * gamma(12.0) + slope / fr + 1e-15,
                    "roughplastic reciprocity {x} {y}"
                );
            }
        }
    }
    println!("roughplastic reciprocity: max relative |f(wo,wi) − f(wi,wo)| {worst:.2e}");
}

// ---------------------------------------------------------------------------------------------
// 7. Against Mitsuba 3.9.1's own BSDF::eval and BSDF::pdf

/// Mitsuba 3.9.1 (scalar_rgb) eval (f·cos θ of the light direction, RGB) and pdf, for
/// diffuse_reflectance (0.2, 0.5, 0.8), int_ior 1.5, ext_ior 1, no specular_reflectance: rows
/// (material, [θ, φ of si.wi = our wo, θ, φ of Mitsuba's wo = our wi] in degrees, eval, pdf).
/// Materials: plastic (linear, nonlinear), roughplastic GGX α 0.3 nonlinear, Beckmann α 0.2.
/// Made with `b.eval(mi.BSDFContext(), si, wo)` and `b.pdf(...)`, si as in the tables' script
/// above with si.wi and wo at the listed angles.
#[rustfmt::skip]
const MI_EVAL: [(&str, [f64; 4], [f64; 3], f64); 24] = [
    ("plastic", [0.0, 0.0, 0.0, 0.0], [6.46742582e-02, 1.61685631e-01, 2.58697033e-01], 2.93824494e-01),
    ("plastic", [30.0, 10.0, 45.0, 200.0], [4.51720431e-02, 1.12930112e-01, 1.80688173e-01], 2.07132488e-01),
    ("plastic", [60.0, 0.0, 60.0, 180.0], [2.91083604e-02, 7.27709010e-02, 1.16433442e-01], 1.33090526e-01),
    ("plastic", [75.0, 40.0, 20.0, 250.0], [4.72727604e-02, 1.18181907e-01, 1.89091042e-01], 1.78299144e-01),
    ("plastic", [85.0, 0.0, 10.0, 90.0], [2.56885979e-02, 6.42214939e-02, 1.02754392e-01], 7.52587318e-02),
    ("plastic", [45.0, 0.0, 45.0, 180.0], [4.47612032e-02, 1.11903012e-01, 1.79044813e-01], 2.03545019e-01),
    ("plastic_nl", [0.0, 0.0, 0.0, 0.0], [2.96102948e-02, 9.29167271e-02, 1.99604899e-01], 2.93824494e-01),
    ("plastic_nl", [30.0, 10.0, 45.0, 200.0], [2.06814520e-02, 6.48981333e-02, 1.39414996e-01], 2.07132488e-01),
    ("plastic_nl", [60.0, 0.0, 60.0, 180.0], [1.33268973e-02, 4.18196321e-02, 8.98374692e-02], 1.33090526e-01),
    ("plastic_nl", [75.0, 40.0, 20.0, 250.0], [2.16432400e-02, 6.79162070e-02, 1.45898476e-01], 1.78299144e-01),
    ("plastic_nl", [85.0, 0.0, 10.0, 90.0], [1.17612015e-02, 3.69064994e-02, 7.92830139e-02], 7.52587318e-02),
    ("plastic_nl", [45.0, 0.0, 45.0, 180.0], [2.04933546e-02, 6.43078834e-02, 1.38147026e-01], 2.03545019e-01),
    ("rough_ggx_03", [0.0, 0.0, 0.0, 0.0], [6.33992478e-02, 1.16451040e-01, 1.89268231e-01], 3.68950725e-01),
    ("rough_ggx_03", [30.0, 10.0, 45.0, 200.0], [4.88064513e-02, 8.50235522e-02, 1.34733990e-01], 2.73013920e-01),
    ("rough_ggx_03", [60.0, 0.0, 60.0, 180.0], [1.51574925e-01, 1.74517646e-01, 2.06008106e-01], 4.65827584e-01),
    ("rough_ggx_03", [75.0, 40.0, 20.0, 250.0], [3.33807915e-02, 7.50762150e-02, 1.32306024e-01], 2.72696227e-01),
    ("rough_ggx_03", [85.0, 0.0, 10.0, 90.0], [2.68139783e-02, 6.54891655e-02, 1.18573494e-01], 2.31792748e-01),
    ("rough_ggx_03", [45.0, 0.0, 45.0, 180.0], [7.89289027e-02, 1.14479646e-01, 1.63275465e-01], 3.59384000e-01),
    ("rough_beckmann_02", [0.0, 0.0, 0.0, 0.0], [1.39024884e-01, 2.28195980e-01, 3.17367077e-01], 4.47005510e-01),
    ("rough_beckmann_02", [30.0, 10.0, 45.0, 200.0], [1.02901079e-01, 1.64916918e-01, 2.26932764e-01], 3.20610672e-01),
    ("rough_beckmann_02", [60.0, 0.0, 60.0, 180.0], [3.81271839e-01, 4.20885682e-01, 4.60499525e-01], 8.22899163e-01),
    ("rough_beckmann_02", [75.0, 40.0, 20.0, 250.0], [4.53980975e-02, 1.13236696e-01, 1.81075305e-01], 1.91523343e-01),
    ("rough_beckmann_02", [85.0, 0.0, 10.0, 90.0], [3.89222689e-02, 9.73056778e-02, 1.55689076e-01], 1.46934137e-01),
    ("rough_beckmann_02", [45.0, 0.0, 45.0, 180.0], [1.82227850e-01, 2.43545443e-01, 3.04863036e-01], 4.87292796e-01),
];

#[test]
fn plastic_and_roughplastic_match_mitsuba_eval() {
    let d = |t: f64, p: f64| {
        let (t, p) = (t.to_radians(), p.to_radians());
        [
            (t.sin() * p.cos()) as f32,
            (t.sin() * p.sin()) as f32,
            t.cos() as f32,
        ]
    };
    let kd = [0.2f32, 0.5, 0.8];
    let (tg, rg) = tables(0.3, false, 1.5);
    let (tb, rb) = tables(0.2, true, 1.5);
    let tabs = [tg, tb];
    let mut worst = [0.0f64; 4];
    for &(name, a, e, pdf) in MI_EVAL.iter() {
        let (wo, wi) = (V3::splat(d(a[0], a[1])), V3::splat(d(a[2], a[3])));
        let (fdr, w) = plastic_setup(kd, [1.0; 3], 1.5);
        let nonlinear = name == "plastic_nl" || name == "rough_ggx_03";
        let mut p = Plastic {
            diffuse: V3::splat(kd),
            specular: V3::splat([1.0; 3]),
            eta: Vf::splat(1.5),
            nonlinear: mask_from_bools([nonlinear; LANES]),
            fdr_int: Vf::splat(fdr),
            spec_weight: Vf::splat(w),
        };
        // Which material, its tolerance (relative) and why:
        // - plastic: the same formulas in f32 both sides: 1e-5.
        // - GGX: the same coat; the tables differ by ≤ 3.6e-4 (roughplastic_tables_match_mitsuba),
        //   T(θo)·T(θi) by ≤ 1.2e-3 relative at these angles: 1.5e-3.
        // - Beckmann: Mitsuba's G1 is Walter's rational fit, within 0.35% of the exact G1 used
        //   here, twice in the coat's G, once in the pdf: 8e-3.
        let (k, (f, pd), tol) = match name {
            "plastic" | "plastic_nl" => (0, plastic_eval(&p, &wo, &wi), 1e-5),
            "rough_ggx_03" => {
                p.fdr_int = Vf::splat(rg);
                let mf = Microfacet {
                    alpha_u: Vf::splat(0.3),
                    alpha_v: Vf::splat(0.3),
                    beckmann: mask_from_bools([false; LANES]),
                };
                (
                    2,
                    roughplastic_eval(&p, &mf, &tabs, Vu::splat(0), &wo, &wi),
                    1.5e-3,
                )
            }
            _ => {
                p.fdr_int = Vf::splat(rb);
                let mf = Microfacet {
                    alpha_u: Vf::splat(0.2),
                    alpha_v: Vf::splat(0.2),
                    beckmann: mask_from_bools([true; LANES]),
                };
                (
                    3,
                    roughplastic_eval(&p, &mf, &tabs, Vu::splat(1), &wo, &wi),
                    8e-3,
                )
            }
        };
        let k = if name == "plastic_nl" { 1 } else { k };
        let got = get(&f, 0);
        for c in 0..3 {
            let rel = (got[c] - e[c]).abs() / e[c];
            worst[k] = worst[k].max(rel);
            assert!(
                rel <= tol,
                "{name} {a:?}: f[{c}] {} vs Mitsuba {}",
                got[c],
                e[c]
            );
        }
        let rel = (lane(pd, 0) as f64 - pdf).abs() / pdf;
        worst[k] = worst[k].max(rel);
        assert!(
            rel <= tol,
            "{name} {a:?}: pdf {} vs Mitsuba {pdf}",
            lane(pd, 0)
        );
    }
    println!(
        "vs Mitsuba 3.9.1 eval/pdf, max relative difference: plastic {:.1e}, nonlinear {:.1e}, \
         roughplastic GGX 0.3 {:.1e}, Beckmann 0.2 {:.1e}",
        worst[0], worst[1], worst[2], worst[3]
    );
}
