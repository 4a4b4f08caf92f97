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
use common::{gamma, SplitMix};

const U: f64 = 1.0 / 16_777_216.0;

fn d3(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

fn v3(a: &[[f32; 3]]) -> V3 {
    V3::new(
        Vf::new(core::array::from_fn(|i| a[i][0])),
        Vf::new(core::array::from_fn(|i| a[i][1])),
        Vf::new(core::array::from_fn(|i| a[i][2])),
    )
}

fn vf(a: &[f32]) -> Vf {
    Vf::new(core::array::from_fn(|i| a[i]))
}

fn get(v: &V3, i: usize) -> [f64; 3] {
    [lane(v.x, i), lane(v.y, i), lane(v.z, i)].map(|x| x as f64)
}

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

const N_RANDOM: usize = 200_000;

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

fn wo_at(theta_deg: f64) -> [f32; 3] {
    let t = theta_deg.to_radians();
    [
        (t.sin() * 0.6f64.cos()) as f32,
        (t.sin() * 0.6f64.sin()) as f32,
        t.cos() as f32,
    ]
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
