//! BSDF kernels against their f64 twins, plus statistical tests of the samplers.
//!
//! Notation: u = 2^-24 (f32 unit roundoff), γ(n) = n·u/(1 − n·u) (Higham §3.1: n successive
//! roundings). Error bounds are per input, from the kernel's operation count and the
//! problem's own conditioning (written next to each check). Statistical thresholds: chi-square
//! at significance 1e-4 (Wilson–Hilferty quantile), Monte Carlo means at k = 5 standard errors
//! (two-sided normal tail 5.7e-7).

// Lane loops index several per-lane arrays and the kernel's lanes in step.
#![allow(clippy::needless_range_loop)]

use luch_kernels::bsdf::*;
use luch_kernels::lanes::V3;
use luch_kernels::reference::bsdf::*;
use luch_kernels::simd::{lane, lane_true, Vf, LANES};

mod common;
use common::bsdf_support::*;
use common::{gamma, SplitMix};

impl SplitMix {
    /// A unit direction in the upper hemisphere, rounded to f32 per component; 10% grazing
    /// (z in [1e-5, 1e-2]), 5% within 1e-3 of the normal.
    fn upper(&mut self) -> [f32; 3] {
        let z = if self.chance(0.1) {
            10f64.powf(self.range(-5.0, -2.0))
        } else if self.chance(0.05) {
            1.0 - 10f64.powf(self.range(-7.0, -3.0))
        } else {
            self.f().max(1e-3)
        };
        let s = (1.0 - z * z).sqrt();
        let phi = self.range(0.0, std::f64::consts::TAU);
        [(s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32]
    }
    fn rgb(&mut self) -> [f32; 3] {
        [self.f() as f32, self.f() as f32, self.f() as f32]
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// |w|² − 1 of an f32-rounded unit vector (exact in f64): the input's own departure from unit
/// length, which the f64 twins see and the kernels' identities assume away.
fn unit_dev(w: [f32; 3]) -> f64 {
    (dot(d3(w), d3(w)) - 1.0).abs()
}

/// Worst ratio error/bound seen, for the report lines.
#[derive(Default)]
struct Worst {
    ratio: f64,
    err: f64,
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
        self.err = self.err.max(err);
        if bound > 0.0 {
            self.ratio = self.ratio.max(err / bound);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Kernels against their twins

#[test]
fn lambert_matches_reference() {
    let mut g = SplitMix(11);
    let (mut we, mut ws, mut wp) = (Worst::default(), Worst::default(), Worst::default());
    for _ in 0..N_RANDOM / LANES {
        let rho: Vec<[f32; 3]> = (0..LANES).map(|_| g.rgb()).collect();
        let wi: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = g.upper();
                if g.chance(0.2) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let u1: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let u2: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let (f, p) = lambert_eval(&v3(&rho), &v3(&wi));
        let s = lambert_sample(&v3(&rho), vf(&u1), vf(&u2));
        for i in 0..LANES {
            let (fr, pr) = lambert_eval_ref(d3(rho[i]), d3(wi[i]));
            // pdf = z·fl(1/π): the constant and the product round (γ(2)); f·cos one more.
            wp.check((lane(p, i) as f64 - pr).abs(), gamma(2.0) * pr, &|| {
                format!("lambert pdf wi {:?}", wi[i])
            });
            let fk = get(&f, i);
            for k in 0..3 {
                we.check((fk[k] - fr[k]).abs(), gamma(3.0) * fr[k], &|| {
                    format!("lambert f wi {:?}", wi[i])
                });
            }
            let sr = lambert_sample_ref(d3(rho[i]), u1[i] as f64, u2[i] as f64);
            assert_eq!(lane_true(s.valid, i), sr.valid);
            assert!(!lane_true(s.transmitted, i));
            if sr.valid {
                // The direction is cosine_hemisphere's (its bounds are proved in
                // rng_sampling.rs: |dx|, |dy| <= 4.5u + trig error, z relative γ(2)); here
                // the weight must be ρ exactly and the pdf z/π within γ(2)·z/π + γ(2).
                assert_eq!(get(&s.weight, i), d3(rho[i]));
                let wk = get(&s.wi, i);
                let e = (0..3).map(|k| (wk[k] - sr.wi[k]).abs()).fold(0.0, f64::max);
                ws.check(e, 16.0 * U, &|| format!("lambert wi u {} {}", u1[i], u2[i]));
                wp.check(
                    (lane(s.pdf, i) as f64 - sr.pdf).abs(),
                    gamma(5.0) * sr.pdf,
                    &|| "lambert sample pdf".into(),
                );
            }
        }
    }
    println!(
        "lambert: {} evals, max err/bound f {:.3} pdf {:.3}; {} samples, max |dwi| {:.2e}",
        we.n / 3,
        we.ratio,
        wp.ratio,
        ws.n,
        ws.err
    );
}

/// Relative error budget of wide's powf_simd (x^b = exp(b ln x) with a compensated product)
/// for an f32 x in (0, 1] and b in [0, 1000], results above 1e-30, measured by
/// `pow_error_budget`: 11.4 u at worst with FMA (at the smallest results, |b ln x| ≈ 69) and
/// 65.3 u on the x86-64 baseline, where wide's mul_add/mul_sub are a separate multiply and add
/// and the compensation loses the product's low part. Stated: 16 u and 96 u.
const POW_ULPS: f64 = if cfg!(target_feature = "fma") {
    16.0
} else {
    96.0
};

#[test]
fn pow_error_budget() {
    let mut g = SplitMix(5);
    let mut worst: f64 = 0.0;
    for _ in 0..N_RANDOM / LANES {
        let x: Vec<f32> = (0..LANES)
            .map(|_| (1.0 - g.f() * g.f() * g.f()) as f32)
            .collect();
        let b: Vec<f32> = (0..LANES)
            .map(|_| 10f64.powf(g.range(-1.0, 3.0)) as f32)
            .collect();
        let p = vf(&x).powf_simd(vf(&b));
        for i in 0..LANES {
            let r = (x[i] as f64).powf(b[i] as f64);
            if r > 1e-30 {
                worst = worst.max((lane(p, i) as f64 - r).abs() / r / U);
            }
        }
    }
    println!("powf_simd: max relative error {worst:.2} u (budget {POW_ULPS} u)");
    assert!(worst <= POW_ULPS, "powf_simd error {worst} u");
}

fn phong_inputs(g: &mut SplitMix) -> ([f32; 3], [f32; 3], f32) {
    let kd = g.rgb().map(|x| x * 0.6);
    let ks = g.rgb().map(|x| x * 0.4);
    let (kd, ks) = match g.next() % 6 {
        0 => ([0.0; 3], ks),
        1 => (kd, [0.0; 3]),
        _ => (kd, ks),
    };
    let b = match g.next() % 5 {
        0 => (g.next() % 1001) as f32,
        1 => 1.0,
        _ => 10f64.powf(g.range(0.0, 3.0)) as f32,
    };
    (kd, ks, b)
}

/// Per-channel error bounds of phong_eval's (f·cos, pdf) at (wo, wi), from the twin's values.
///
/// cos α = r(wo)·wi in f32 (two fmas and a product): |Δ| <= γ(3)·Σ|r_k wi_k| <= γ(3)(1 + dev)
/// absolutely, so cos^b has relative error expm1(b·γ(3)(1+dev)/cos α) (the lobe's own
/// conditioning) plus pow's budget. The rest is a fixed count of roundings: (b+2)·fl(1/2π)·pw
/// (3), ks· (1), kd·fl(1/π) + … (fma, 2 with the constant), ·cos θi (1): γ(8) of the whole.
/// The pdf: fl(1 − p_s) (p_s = ms/(md+ms): γ(2), so 1 − p_s is off by γ(3)·p_s absolutely),
/// z·fl(1/π) (2), (b+1)·fl(1/2π)·pw·p_s (4), fma (1).
fn phong_bounds(kd: [f64; 3], ks: [f64; 3], b: f64, wo: [f32; 3], wi: [f32; 3]) -> ([f64; 3], f64) {
    let (wo64, wi64) = (d3(wo), d3(wi));
    let (fr, pr) = phong_eval_ref(kd, ks, b, wo64, wi64);
    if pr == 0.0 {
        // Decided on exact inputs (the signs of wo.z, wi.z): the kernel returns 0 exactly.
        return ([0.0; 3], 0.0);
    }
    let ca = dot([-wo64[0], -wo64[1], wo64[2]], wi64);
    let dca = gamma(3.0) * (1.0 + unit_dev(wo) + unit_dev(wi));
    let pw_rel = if ca > 0.0 {
        (b * dca / ca).exp_m1() + POW_ULPS * U
    } else {
        0.0
    };
    // Where the exact cos α <= 0 the kernel may still see cos α ∈ (0, dca]: pw <= dca^b.
    let pw_abs = if ca <= dca { dca.max(0.0).powf(b) } else { 0.0 };
    let lobe = ca.max(0.0).powf(b) * (ca > 0.0) as u8 as f64;
    let spec_f = (b + 2.0) / (2.0 * std::f64::consts::PI) * wi64[2];
    let ps = phong_spec_prob_ref(kd, ks);
    let spec_p = (b + 1.0) / (2.0 * std::f64::consts::PI);
    let tiny = 1e-37 * (b + 2.0);
    let fb = core::array::from_fn(|k| {
        gamma(8.0) * fr[k] + ks[k] * spec_f * (lobe * pw_rel + pw_abs) * (1.0 + gamma(8.0)) + tiny
    });
    let pb = gamma(8.0) * pr
        + gamma(3.0) * ps * wi64[2] / std::f64::consts::PI
        + ps * spec_p * (lobe * pw_rel + pw_abs) * (1.0 + gamma(8.0))
        + tiny;
    (fb, pb)
}

#[test]
fn phong_matches_reference() {
    let mut g = SplitMix(12);
    let (mut we, mut wp, mut wd, mut ww) = (
        Worst::default(),
        Worst::default(),
        Worst::default(),
        Worst::default(),
    );
    let mut lobe_boundary = 0usize;
    let mut horizon_boundary = 0usize;
    // Samples whose pdf bound exceeds half the pdf (b = 0's step at cos α = 0, seen within
    // γ(3) of the step): the quotient has no meaningful bound there.
    let mut ill_conditioned = 0usize;
    let mut samples = 0usize;
    for _ in 0..N_RANDOM / LANES {
        let mut kd = [[0f32; 3]; LANES];
        let mut ks = [[0f32; 3]; LANES];
        let mut b = [0f32; LANES];
        for i in 0..LANES {
            (kd[i], ks[i], b[i]) = phong_inputs(&mut g);
        }
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        // wi: random, or close to the mirror direction (the lobe's peak), or under the horizon.
        let wi: Vec<[f32; 3]> = (0..LANES)
            .map(|i| match g.next() % 4 {
                0 => {
                    let w = g.upper();
                    [w[0], w[1], -w[2]]
                }
                1 => {
                    let r = [-wo[i][0] as f64, -wo[i][1] as f64, wo[i][2] as f64];
                    let e = 10f64.powf(g.range(-4.0, -1.0));
                    let p = [
                        r[0] + e * g.range(-1.0, 1.0),
                        r[1] + e * g.range(-1.0, 1.0),
                        r[2],
                    ];
                    let l = dot(p, p).sqrt();
                    [(p[0] / l) as f32, (p[1] / l) as f32, (p[2] / l) as f32]
                }
                _ => g.upper(),
            })
            .collect();
        let (f, p) = phong_eval(&v3(&kd), &v3(&ks), vf(&b), &v3(&wo), &v3(&wi));
        let u0: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let u1: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let u2: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let s = phong_sample(
            &v3(&kd),
            &v3(&ks),
            vf(&b),
            &v3(&wo),
            vf(&u0),
            vf(&u1),
            vf(&u2),
        );
        for i in 0..LANES {
            let (kd64, ks64, b64) = (d3(kd[i]), d3(ks[i]), b[i] as f64);
            let (fr, pr) = phong_eval_ref(kd64, ks64, b64, d3(wo[i]), d3(wi[i]));
            let (fb, pb) = phong_bounds(kd64, ks64, b64, wo[i], wi[i]);
            let ctx = || {
                format!(
                    "phong kd {:?} ks {:?} b {} wo {:?} wi {:?}",
                    kd[i], ks[i], b[i], wo[i], wi[i]
                )
            };
            let fk = get(&f, i);
            for k in 0..3 {
                we.check((fk[k] - fr[k]).abs(), fb[k], &ctx);
            }
            wp.check((lane(p, i) as f64 - pr).abs(), pb, &ctx);

            // Sampling: same lobe unless u0 is within p_s's rounding (γ(2)) of p_s.
            let sr = phong_sample_ref(
                kd64,
                ks64,
                b64,
                d3(wo[i]),
                u0[i] as f64,
                u1[i] as f64,
                u2[i] as f64,
            );
            let ps = phong_spec_prob_ref(kd64, ks64);
            if (u0[i] as f64 - ps).abs() <= gamma(2.0) * ps {
                lobe_boundary += 1;
                continue;
            }
            samples += 1;
            let wk = get(&s.wi, i);
            // Direction budget, absolute per component: the diffuse lobe is cosine_hemisphere
            // (<= 4.5u + trig, rng_sampling.rs); the specular one: cos α = exp(x) and
            // sin α = sqrt(−expm1(2x)) each within ~4u relative (x = ln_1p/(b+1): 2 roundings
            // plus ln_1p's), φ = fl(2π·u2) (absolute 2π·u) with sin_cos (2u), onb(r) (~4u per
            // component), then 3 fused terms: ≈ 4 + 6.3 + 2 + 4 + 3 ≈ 20u; 32u stated.
            let e = (0..3).map(|k| (wk[k] - sr.wi[k]).abs()).fold(0.0, f64::max);
            wd.check(e, 32.0 * U, &|| {
                format!("{} u {} {} {}", ctx(), u0[i], u1[i], u2[i])
            });
            if (sr.wi[2]).abs() <= 32.0 * U {
                horizon_boundary += 1;
                continue;
            }
            assert_eq!(lane_true(s.valid, i), sr.valid, "{}", ctx());
            if sr.valid && {
                let wik = [lane(s.wi.x, i), lane(s.wi.y, i), lane(s.wi.z, i)];
                let (_, pq) = phong_eval_ref(kd64, ks64, b64, d3(wo[i]), d3(wik));
                let (_, pbq) = phong_bounds(kd64, ks64, b64, wo[i], wik);
                let ill = pbq > 0.5 * pq;
                ill_conditioned += ill as usize;
                !ill
            } {
                // weight = f·cos/pdf at the kernel's own wi: against the twin's quotient there,
                // within the eval and pdf bounds (relative) plus the division's rounding.
                let wik = [lane(s.wi.x, i), lane(s.wi.y, i), lane(s.wi.z, i)];
                let (fq, pq) = phong_eval_ref(kd64, ks64, b64, d3(wo[i]), d3(wik));
                let (fbq, pbq) = phong_bounds(kd64, ks64, b64, wo[i], wik);
                let wgt = get(&s.weight, i);
                for k in 0..3 {
                    let want = fq[k] / pq;
                    let rel = fbq[k] / fq[k].max(1e-300) + pbq / pq;
                    let bound = want * (rel / (1.0 - pbq / pq) + gamma(1.0));
                    ww.check((wgt[k] - want).abs(), bound, &|| {
                        format!(
                            "{} weight: wi {wik:?} dev {:e} {:e} want {want:e}",
                            ctx(),
                            unit_dev(wo[i]),
                            unit_dev(wik)
                        )
                    });
                }
                let pk = lane(s.pdf, i) as f64;
                assert!((pk - pq).abs() <= pbq, "{}: sample pdf {pk} vs {pq}", ctx());
            }
        }
    }
    println!(
        "phong: {} evals, max err/bound f {:.3} pdf {:.3}; {samples} samples, max |dwi| {:.2e} \
         ({:.1} u), weight err/bound {:.3}; lobe-choice boundary cases {lobe_boundary}, \
         horizon boundary {horizon_boundary}, ill-conditioned weights {ill_conditioned}",
        wp.n,
        we.ratio,
        wp.ratio,
        wd.err,
        wd.err / U,
        ww.ratio
    );
    assert!(lobe_boundary <= 10 && horizon_boundary <= 50 && ill_conditioned <= 50);
}

#[test]
fn mirror_matches_reference_exactly() {
    let mut g = SplitMix(13);
    for _ in 0..N_RANDOM / LANES {
        let r: Vec<[f32; 3]> = (0..LANES).map(|_| g.rgb()).collect();
        let wo: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = g.upper();
                if g.chance(0.1) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let s = mirror_sample(&v3(&r), &v3(&wo));
        for i in 0..LANES {
            let sr = mirror_sample_ref(d3(r[i]), d3(wo[i]));
            assert_eq!(get(&s.wi, i), sr.wi);
            assert_eq!(get(&s.weight, i), sr.weight);
            assert_eq!(lane_true(s.valid, i), sr.valid);
            assert_eq!(lane(s.pdf, i), 0.0);
            assert!(!lane_true(s.transmitted, i));
        }
    }
}

/// Error bound of the kernel's Fresnel R for f32 inputs (c, η_i, η_t), one of η_i, η_t = 1.
///
/// g² = fma(η_i c, η_i c, (η_t − η_i)(η_t + η_i)): the factored difference rounds 3 times
/// (γ(3)·|η_t² − η_i²|), η_i·c once (2u·(η_i c)² after squaring), the fma once (u·|g²|):
/// |Δg²| <= ε = γ(4)·(|η_t² − η_i²| + (η_i c)²). Then |Δg| <= min(sqrt(ε), ε/g) + u·g (sqrt's
/// own rounding): the sqrt(ε) branch is the critical angle's infinite condition number.
/// R's derivative in g: |∂R/∂g| <= |rs|·2η_i c/(η_i c + g)² + |rp|·2η_t²η_i c/(η_t² c + η_i g)²;
/// the remaining roundings (rs: 3, rp: 4, the fma and the halving: 2) are relative to rs and rp
/// individually, so ≤ γ(10)·(rs² + rp²)/2·2 ≤ γ(10)·2R. Returned with the exact g.
fn fresnel_bound(c: f64, eta_i: f64, eta_t: f64) -> (f64, f64) {
    let d = eta_t * eta_t - eta_i * eta_i;
    let g2 = d + eta_i * eta_i * c * c;
    let eps = gamma(4.0) * (d.abs() + eta_i * eta_i * c * c);
    let g = g2.max(0.0).sqrt();
    if g2 + eps <= 0.0 {
        // Certain TIR: the kernel's g² <= 0 too, R = 1 exactly on both sides.
        return (0.0, 0.0);
    }
    // g' = sqrt(g² ± ε) (sqrt is monotone), plus the sqrt's own rounding.
    let gl = (g2 - eps).max(0.0).sqrt();
    let gh = (g2 + eps).sqrt() * (1.0 + U);
    let dg = (g - gl).max(gh - g);
    // Worst derivative over [gl, gh]: both terms are largest at the smallest g'.
    let ic = eta_i * c;
    let t2c = eta_t * eta_t * c;
    let drs = 2.0 * ic / (ic + gl).powi(2);
    let drp = 2.0 * t2c * eta_i / (t2c + eta_i * gl).powi(2);
    let rref = fresnel_dielectric_ref(c, eta_t / eta_i);
    // The kernel may decide TIR when gl = 0: then its error is 1 − R exactly.
    let dr = if gl == 0.0 {
        1.0 - rref
    } else {
        ((drs + drp) * dg).min(1.0)
    };
    (dr + gamma(10.0) * 2.0 * rref + 1e-15, g)
}

#[test]
fn fresnel_and_dielectric_match_reference() {
    let mut g = SplitMix(14);
    let (mut wr, mut wt) = (Worst::default(), Worst::default());
    let (mut decision_boundary, mut samples, mut tir_disagree) = (0usize, 0usize, 0usize);
    for _ in 0..N_RANDOM / LANES {
        let eta: Vec<f32> = (0..LANES)
            .map(|_| match g.next() % 4 {
                0 => 1.0,
                1 => g.range(1.0, 1.01) as f32,
                _ => 10f64.powf(g.range(-0.5, 0.5)) as f32,
            })
            .collect();
        let wo: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = g.upper();
                if g.chance(0.5) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let u: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let c: Vec<f32> = wo.iter().map(|w| w[2].abs()).collect();
        let r = fresnel_dielectric(vf(&c), vf(&eta));
        let s = dielectric_sample(vf(&eta), &v3(&wo), vf(&u));
        for i in 0..LANES {
            let (ci, e) = (c[i] as f64, eta[i] as f64);
            let ctx = || format!("eta {} wo {:?} u {}", eta[i], wo[i], u[i]);
            let (rb, _) = fresnel_bound(ci, 1.0, e);
            wr.check(
                (lane(r, i) as f64 - fresnel_dielectric_ref(ci, e)).abs(),
                rb,
                &ctx,
            );

            let inside = wo[i][2] < 0.0;
            let (ei, et) = if inside { (e, 1.0) } else { (1.0, e) };
            let (rb, gex) = fresnel_bound(ci, ei, et);
            let rref = fresnel_dielectric_ref(ci, et / ei);
            let sr = dielectric_sample_ref(e, d3(wo[i]), u[i] as f64);
            if (u[i] as f64 - rref).abs() <= rb {
                decision_boundary += 1;
                if (rref == 1.0) != (gex == 0.0) {
                    tir_disagree += 1;
                }
                continue;
            }
            samples += 1;
            assert!(lane_true(s.valid, i));
            assert_eq!(lane_true(s.transmitted, i), sr.transmitted, "{}", ctx());
            assert_eq!(lane(s.pdf, i), 0.0);
            let wk = get(&s.wi, i);
            let wgt = get(&s.weight, i);
            if sr.transmitted {
                // Exactly the documented f32 expressions.
                let (e32, e2) = (eta[i], eta[i] * eta[i]);
                let want = if inside { e2 } else { 1.0 / e2 };
                let _ = e32;
                assert_eq!(wgt, [want as f64; 3], "{}", ctx());
                // wi = −(η_i wo.x, η_i wo.y, ±g)/η_t: x, y round twice (2u relative); z is
                // g's error over η_t plus one rounding.
                let d = et * et - ei * ei;
                let g2 = d + ei * ei * ci * ci;
                let eps = gamma(4.0) * (d.abs() + ei * ei * ci * ci);
                let dg =
                    (gex - (g2 - eps).max(0.0).sqrt()).max((g2 + eps).sqrt() * (1.0 + U) - gex);
                for k in 0..2 {
                    wt.check((wk[k] - sr.wi[k]).abs(), gamma(2.0) * sr.wi[k].abs(), &ctx);
                }
                wt.check(
                    (wk[2] - sr.wi[2]).abs(),
                    (dg / et) * (1.0 + gamma(1.0)) + gamma(2.0) * sr.wi[2].abs() + 1e-15,
                    &ctx,
                );
            } else {
                assert_eq!(wgt, [1.0; 3]);
                assert_eq!(wk, sr.wi);
            }
        }
    }
    println!(
        "fresnel: {} values, max |dR| {:.2e} (err/bound {:.3}); dielectric: {samples} samples, \
         max |dwi| {:.2e} (err/bound {:.3}), reflect/refract boundary cases {decision_boundary} \
         (of which TIR-side disagreements {tir_disagree})",
        wr.n, wr.err, wr.ratio, wt.err, wt.ratio
    );
    assert!(decision_boundary <= N_RANDOM / 500);
}

/// Bound of ggx_eval's (f·cos, pdf) per channel at (wo, wi), from the twin.
///
/// Every quantity except Schlick's 1 − cos θd is a product/quotient/sqrt of sums of positive
/// terms, so its relative error is a count of roundings: H (1 per component, 3 for the sums
/// squared), |H|² (2 more), the D denominator α²Hz² + ρ² (α² 1, sums 2), q (1), q²·α²/π (4):
/// D ≤ γ(16); L = sqrt(z² + α²ρ²) ≤ γ(4); Lo zi + Li zo ≤ γ(7); ·zi/(2·den) and ·F: 3.
/// f·cos ≤ γ(30) relative besides F, pdf ≤ γ(22). Input non-unit length (|w|² = 1 + δ)
/// perturbs the identities the kernel uses (wo·h = |H|/2, L² = z² + α²ρ² for unit w) by
/// O(δ): counted as 4δ relative. Schlick: m = 1 − cos θd with cos θd = min(|H|/2, 1); its
/// departure from the twin's wo·h is computed exactly below; F changes by (1 − f0)·5m⁴·Δm.
fn ggx_bounds(f0: [f64; 3], alpha: f64, wo: [f32; 3], wi: [f32; 3]) -> ([f64; 3], f64) {
    let (wo64, wi64) = (d3(wo), d3(wi));
    let (fr, pr) = ggx_eval_ref(f0, alpha, wo64, wi64);
    if pr == 0.0 && fr == [0.0; 3] {
        return ([0.0; 3], 0.0);
    }
    let (s, _) = ggx_eval_ref([1.0; 3], alpha, wo64, wi64);
    let dev = 4.0 * (unit_dev(wo) + unit_dev(wi));
    let h: [f64; 3] = core::array::from_fn(|k| wo64[k] + wi64[k]);
    let hl = dot(h, h).sqrt();
    let cd = (dot(wo64, h) / hl).clamp(0.0, 1.0);
    let m = 1.0 - cd;
    // The kernel's cos θd is |H|/2 with H = fl(wo + wi): that value (exact in f64 from the
    // f32 sum) differs from the twin's wo·h by the inputs' non-unit length; then |H|²'s three
    // roundings, the sqrt's (γ(4) of cos θd) and 1 − cos θd's (u).
    let hk: [f64; 3] = core::array::from_fn(|k| (wo[k] + wi[k]) as f64);
    let cdk = (0.5 * dot(hk, hk).sqrt()).min(1.0);
    let dm = (cd - cdk).abs() + gamma(4.0) * cd + U;
    let mh = (m + dm).min(1.0);
    let fb = core::array::from_fn(|k| {
        let df = ((1.0 - f0[k]) * 5.0 * mh.powi(4) * dm).min(1.0);
        (gamma(30.0) + dev) * fr[k] + s[0] * df * (1.0 + gamma(30.0) + dev) + 1e-30
    });
    (fb, (gamma(22.0) + dev) * pr + 1e-30)
}

/// The disk point's height pz of Heitz's listing (steps 2–3), in f64.
fn ggx_pz(a: f64, wo: [f64; 3], u1: f64, u2: f64) -> f64 {
    let l = (a * a * (wo[0] * wo[0] + wo[1] * wo[1]) + wo[2] * wo[2]).sqrt();
    let vz = wo[2] / l;
    let r = u1.sqrt();
    let phi = std::f64::consts::TAU * u2;
    let (p1, p2) = (r * phi.cos(), r * phi.sin());
    let s = 0.5 * (1.0 + vz);
    let p2 = (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt() + s * p2;
    (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt()
}

/// A GGX roughness: log-uniform in [0.01, 1], sometimes an end.
fn ggx_alpha(g: &mut SplitMix) -> f32 {
    match g.next() % 6 {
        0 => 1.0,
        1 => 0.05,
        _ => 10f64.powf(g.range(-2.0, 0.0)) as f32,
    }
}

#[test]
fn ggx_matches_reference() {
    let mut g = SplitMix(15);
    let (mut we, mut wp, mut wd, mut ww) = (
        Worst::default(),
        Worst::default(),
        Worst::default(),
        Worst::default(),
    );
    let (mut samples, mut horizon_boundary) = (0usize, 0usize);
    for _ in 0..N_RANDOM / LANES {
        let f0: Vec<[f32; 3]> = (0..LANES)
            .map(|_| if g.chance(0.2) { [1.0; 3] } else { g.rgb() })
            .collect();
        let alpha: Vec<f32> = (0..LANES).map(|_| ggx_alpha(&mut g)).collect();
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        let wi: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let w = g.upper();
                if g.chance(0.1) {
                    [w[0], w[1], -w[2]]
                } else {
                    w
                }
            })
            .collect();
        let u1: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let u2: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let (f, p) = ggx_eval(&v3(&f0), vf(&alpha), &v3(&wo), &v3(&wi));
        let s = ggx_sample(&v3(&f0), vf(&alpha), &v3(&wo), vf(&u1), vf(&u2));
        for i in 0..LANES {
            let (f064, a64) = (d3(f0[i]), alpha[i] as f64);
            let ctx = || {
                format!(
                    "ggx f0 {:?} a {} wo {:?} wi {:?}",
                    f0[i], alpha[i], wo[i], wi[i]
                )
            };
            let (fr, pr) = ggx_eval_ref(f064, a64, d3(wo[i]), d3(wi[i]));
            let (fb, pb) = ggx_bounds(f064, a64, wo[i], wi[i]);
            let fk = get(&f, i);
            for k in 0..3 {
                we.check((fk[k] - fr[k]).abs(), fb[k], &ctx);
            }
            wp.check((lane(p, i) as f64 - pr).abs(), pb, &ctx);

            let sr = ggx_sample_ref(f064, a64, d3(wo[i]), u1[i] as f64, u2[i] as f64);
            let wk = get(&s.wi, i);
            // Direction budget (absolute per component). Before unstretching, Nh's absolute
            // error is a count of roundings: Vh (3 relative), T1, T2 (~4u), the disk point
            // (sqrt; fl(2π·u2) 6.3u; sin_cos 2u), the warp and the fused combination (~4u):
            // ≲ 24u; at the disk's rim pz = sqrt(1 − p1² − p2²) is small and its argument is
            // off by ≤ 4u, so Δpz ≤ min(2u/pz, 2 sqrt(u)). Unstretching (α Nh.xy, Nh.z) and
            // normalising divides absolute errors by its length ≥ α; the reflection
            // 2(wo·Ne)Ne − wo multiplies them by ≤ 4 (plus its own ~3u per component):
            // budget = 96u + 4·(24u + Δpz)/α.
            let pz = ggx_pz(a64, d3(wo[i]), u1[i] as f64, u2[i] as f64);
            let dpz = (2.0 * U / pz).min(2.0 * U.sqrt());
            let budget = 96.0 * U + 4.0 * (24.0 * U + dpz) / a64;
            let e = (0..3).map(|k| (wk[k] - sr.wi[k]).abs()).fold(0.0, f64::max);
            wd.check(e, budget, &|| format!("{} u {} {}", ctx(), u1[i], u2[i]));
            if sr.wi[2].abs() <= budget {
                horizon_boundary += 1;
                continue;
            }
            samples += 1;
            assert_eq!(lane_true(s.valid, i), sr.valid, "{}", ctx());
            if sr.valid {
                // Closed-form weight F·zi(zo + Lo)/(Lo zi + Li zo): γ(12) besides F; against
                // the twin's eval/pdf at the kernel's own wi.
                let wik = [lane(s.wi.x, i), lane(s.wi.y, i), lane(s.wi.z, i)];
                let (fq, pq) = ggx_eval_ref(f064, a64, d3(wo[i]), d3(wik));
                let (fbq, _) = ggx_bounds(f064, a64, wo[i], wik);
                let (sq, _) = ggx_eval_ref([1.0; 3], a64, d3(wo[i]), d3(wik));
                let wgt = get(&s.weight, i);
                for k in 0..3 {
                    let want = fq[k] / pq;
                    // F's absolute error (from fbq's F term) scaled by the weight without F.
                    let df = (fbq[k] - gamma(30.0) * fq[k]).max(0.0) / sq[0].max(1e-300);
                    let bound = want * (gamma(14.0) + 8.0 * (unit_dev(wo[i]) + unit_dev(wik)))
                        + df * (sq[0] / pq)
                        + 1e-12 * want;
                    ww.check((wgt[k] - want).abs(), bound, &|| {
                        format!(
                            "{} weight: wi {wik:?} dev {:e} {:e} want {want:e}",
                            ctx(),
                            unit_dev(wo[i]),
                            unit_dev(wik)
                        )
                    });
                }
                let pk = lane(s.pdf, i) as f64;
                let (_, pbq) = ggx_bounds(f064, a64, wo[i], wik);
                assert!((pk - pq).abs() <= pbq, "{}: sample pdf {pk} vs {pq}", ctx());
            }
        }
    }
    println!(
        "ggx: {} evals, max err/bound f {:.3} pdf {:.3}; {samples} samples, max |dwi| {:.2e} \
         ({:.1} u, err/budget {:.3}), weight err/bound {:.3}; horizon boundary {horizon_boundary}",
        wp.n,
        we.ratio,
        wp.ratio,
        wd.err,
        wd.err / U,
        wd.ratio,
        ww.ratio
    );
    assert!(horizon_boundary <= N_RANDOM / 1000);
}

// ---------------------------------------------------------------------------------------------
// 2. Chi-square of the samplers, and the pdf's normalisation

/// Bins `n` samples (directions over the whole sphere, drawn by `sample`) against the
/// probabilities ∫_bin pdf dω (adaptive quadrature of the f64 `pdf`), pools bins with
/// expected < 5, and asserts the statistic is below the 1e-4 quantile. Also asserts the pdf
/// integrates to 1 over the sphere and returns the mass under the horizon (the lost mass).
fn chi2_check(
    name: &str,
    n: usize,
    sample: &mut dyn FnMut(usize) -> [f32; 3],
    pdf: &dyn Fn([f64; 3]) -> f64,
) -> f64 {
    use std::f64::consts::TAU;
    let mut counts = vec![0f64; NC * NP];
    for k in 0..n {
        let w = d3(sample(k));
        let l = dot(w, w).sqrt();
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
    let lost: f64 = probs[..NC / 2 * NP].iter().sum();
    // Pool the smallest bins until every cell expects >= 5.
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
    println!("chi2 {name}: N {n}, {} cells, stat {stat:.1} < {q:.1}; ∫pdf {total:.7}, lost mass {lost:.5}", pooled.len());
    // The adaptive quadrature's accuracy on the narrowest lobes (b = 1000 off the pole) is
    // ~1.5e-5; N·1.5e-5 = 6 samples spread over the lobe's cells is far below their sqrt(E).
    assert!(
        (total - 1.0).abs() < 5e-5,
        "{name}: pdf integrates to {total}"
    );
    assert!(stat < q, "{name}: chi-square {stat} >= {q} (dof {dof})");
    lost
}

const N_CHI: usize = 400_000;

#[test]
fn chi2_lambert() {
    let mut g = SplitMix(21);
    let rho = V3::splat([0.5; 3]);
    let mut s = batched(&mut g, |_, u1, u2| lambert_sample(&rho, vf(u1), vf(u2)).wi);
    let lost = chi2_check("lambert", N_CHI, &mut s, &|w| {
        lambert_eval_ref([1.0; 3], w).1
    });
    assert!(lost < 1e-9);
}

#[test]
fn chi2_phong() {
    let mut g = SplitMix(22);
    for (b, kd, ks) in [
        (1.0, 0.5, 0.5),
        (10.0, 0.2, 0.8),
        (100.0, 0.0, 1.0),
        (1000.0, 0.5, 0.5),
        (1000.0, 0.0, 1.0),
        (30.0, 0.9, 0.1),
    ] {
        for theta in [0.0, 45.0, 80.0] {
            let wo = wo_at(theta);
            let (kd3, ks3) = ([kd as f32; 3], [ks as f32; 3]);
            let mut s = batched(&mut g, |u0, u1, u2| {
                phong_sample(
                    &V3::splat(kd3),
                    &V3::splat(ks3),
                    Vf::splat(b as f32),
                    &V3::splat(wo),
                    vf(u0),
                    vf(u1),
                    vf(u2),
                )
                .wi
            });
            let name = format!("phong b {b} kd {kd} ks {ks} θo {theta}°");
            chi2_check(&name, N_CHI, &mut s, &|w| {
                phong_pdf_ref(d3(kd3), d3(ks3), b, d3(wo), w)
            });
        }
    }
}

#[test]
fn chi2_ggx() {
    let mut g = SplitMix(23);
    for alpha in [0.05f32, 0.2, 0.5, 1.0] {
        for theta in [0.0, 40.0, 70.0, 88.0] {
            let wo = wo_at(theta);
            let mut s = batched(&mut g, |_, u1, u2| {
                ggx_sample(
                    &V3::splat([1.0; 3]),
                    Vf::splat(alpha),
                    &V3::splat(wo),
                    vf(u1),
                    vf(u2),
                )
                .wi
            });
            let name = format!("ggx α {alpha} θo {theta}°");
            chi2_check(&name, N_CHI, &mut s, &|w| {
                ggx_pdf_ref(alpha as f64, d3(wo), w)
            });
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 3–5. Weight consistency, white furnace, reciprocity

/// Mean and standard error of the sampled weight (channel 0), invalid samples counted as 0,
/// plus the worst |weight − f·cos/pdf| relative to the weight, evaluated by the kernel itself.
fn furnace(
    n: usize,
    g: &mut SplitMix,
    sample: &dyn Fn(Vf, Vf, Vf) -> (BsdfSample, V3, Vf),
) -> (f64, f64, f64) {
    let (mut s1, mut s2, mut worst) = (0.0, 0.0, 0.0f64);
    for _ in 0..n / LANES {
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let (s, fcos, pdf) = sample(vf(&u[0]), vf(&u[1]), vf(&u[2]));
        for i in 0..LANES {
            let w = lane(s.weight.x, i) as f64;
            assert!(w.is_finite() && w >= 0.0);
            s1 += w;
            s2 += w * w;
            if lane_true(s.valid, i) {
                let q = lane(fcos.x, i) as f64 / lane(pdf, i) as f64;
                worst = worst.max((w - q).abs() / w);
            }
        }
    }
    let m = s1 / n as f64;
    (m, ((s2 / n as f64 - m * m) / n as f64).sqrt(), worst)
}

#[test]
fn white_furnace_and_weight_consistency() {
    let mut g = SplitMix(31);
    let n = 400_000;
    let one = V3::splat([1.0; 3]);
    // Lambert and mirror: every valid weight exactly 1.
    for _ in 0..n / LANES {
        let (u1, u2) = (
            vf(&[g.u24(); LANES]),
            Vf::new(core::array::from_fn(|_| g.u24())),
        );
        let s = lambert_sample(&one, u1, u2);
        let m = mirror_sample(
            &one,
            &v3(&(0..LANES).map(|_| g.upper()).collect::<Vec<_>>()),
        );
        for i in 0..LANES {
            if lane_true(s.valid, i) {
                assert_eq!(get(&s.weight, i), [1.0; 3]);
                // Weight vs the kernel's own eval/pdf: ρ·pdf/pdf, two roundings.
                let (f, p) = lambert_eval(&one, &s.wi);
                assert!(((lane(f.x, i) / lane(p, i)) as f64 - 1.0).abs() <= gamma(2.0));
            }
            assert!(lane_true(m.valid, i) && get(&m.weight, i) == [1.0; 3]);
        }
    }
    // Phong with kd + ks = 1, GGX with f0 = 1: albedo <= 1 and equal to the quadrature within
    // k = 5 standard errors (plus the quadrature tolerance). The consistency bound of
    // weight against the kernel's own f·cos/pdf: Phong's weight IS that quotient (1 rounding);
    // GGX's is the closed form, so the sum of its bounds: weight γ(14), f·cos γ(30), pdf γ(22)
    // (see ggx_bounds) and F's conditioning at f0 = 1: none (F = 1 exactly).
    let k = 5.0;
    for (b, kd) in [(1.0f32, 0.5f32), (10.0, 0.0), (100.0, 0.3), (1000.0, 0.0)] {
        for theta in [0.0, 30.0, 60.0, 85.0] {
            let wo = wo_at(theta);
            let (kd3, ks3) = (V3::splat([kd; 3]), V3::splat([1.0 - kd; 3]));
            let (mean, se, worst) = furnace(n, &mut g, &|u0, u1, u2| {
                let s = phong_sample(&kd3, &ks3, Vf::splat(b), &V3::splat(wo), u0, u1, u2);
                let (f, p) = phong_eval(&kd3, &ks3, Vf::splat(b), &V3::splat(wo), &s.wi);
                (s, f, p)
            });
            let q = albedo_quad(&|w| {
                phong_eval_ref([kd as f64; 3], [1.0 - kd as f64; 3], b as f64, d3(wo), w).0[0]
            });
            println!("furnace phong b {b} kd {kd} θo {theta}°: MC {mean:.5} ± {se:.1e}, quadrature {q:.5}, weight/quotient {worst:.1e}");
            assert!(q <= 1.0 + 1e-6 && mean <= 1.0 + k * se);
            assert!(
                (mean - q).abs() <= k * se + 1e-6,
                "phong furnace: {mean} vs {q}"
            );
            assert!(worst <= gamma(1.0));
        }
    }
    for alpha in [0.05f32, 0.2, 0.5, 1.0] {
        for theta in [0.0, 30.0, 60.0, 85.0] {
            let wo = wo_at(theta);
            let (mean, se, worst) = furnace(n, &mut g, &|_, u1, u2| {
                let s = ggx_sample(&one, Vf::splat(alpha), &V3::splat(wo), u1, u2);
                let (f, p) = ggx_eval(&one, Vf::splat(alpha), &V3::splat(wo), &s.wi);
                (s, f, p)
            });
            let q = albedo_quad(&|w| ggx_eval_ref([1.0; 3], alpha as f64, d3(wo), w).0[0]);
            println!("furnace ggx α {alpha} θo {theta}°: MC {mean:.5} ± {se:.1e}, quadrature {q:.5}, weight/quotient {worst:.1e}");
            assert!(q <= 1.0 + 1e-6 && mean <= 1.0 + k * se);
            assert!(
                (mean - q).abs() <= k * se + 1e-5,
                "ggx furnace: {mean} vs {q}"
            );
            assert!(worst <= gamma(14.0) + gamma(30.0) + gamma(22.0) + 4.0 * gamma(2.0));
        }
    }
    // Dielectric: reflection frequency equals the mean R (binomial, k = 5), every weight is 1
    // or exactly the documented 1/η_rel², and weight·η_rel² for refraction is 1.
    for eta in [1.0f32, 1.33, 1.5, 2.4, 0.7] {
        let (mut refl, mut rsum, mut norm) = (0usize, 0.0, 0.0);
        let mut cnt = 0usize;
        for _ in 0..n / LANES {
            let wo: Vec<[f32; 3]> = (0..LANES)
                .map(|_| {
                    let w = g.upper();
                    if g.chance(0.5) {
                        [w[0], w[1], -w[2]]
                    } else {
                        w
                    }
                })
                .collect();
            let u: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
            let s = dielectric_sample(Vf::splat(eta), &v3(&wo), vf(&u));
            for i in 0..LANES {
                let inside = wo[i][2] < 0.0;
                let (ei, et) = if inside {
                    (eta as f64, 1.0)
                } else {
                    (1.0, eta as f64)
                };
                rsum += fresnel_dielectric_ref(wo[i][2].abs() as f64, et / ei);
                let w = lane(s.weight.x, i);
                let e2 = eta * eta;
                if lane_true(s.transmitted, i) {
                    let want = if inside { e2 } else { 1.0 / e2 };
                    assert_eq!(w, want);
                    norm += w as f64 * (et / ei) * (et / ei);
                } else {
                    assert_eq!(w, 1.0);
                    refl += 1;
                    norm += 1.0;
                }
                cnt += 1;
            }
        }
        let p = rsum / cnt as f64;
        let f = refl as f64 / cnt as f64;
        let se = (p * (1.0 - p) / cnt as f64).sqrt();
        let m = norm / cnt as f64;
        println!("furnace dielectric η {eta}: reflected {f:.5}, mean R {p:.5} ± {se:.1e}, mean normalised weight {m:.7}");
        assert!((f - p).abs() <= k * se + 1e-4);
        // weight·η_rel² in f64 of the f32 weight: 1 within the weight's rounding (γ(3)).
        assert!((m - 1.0).abs() <= gamma(3.0));
    }
}

#[test]
fn reciprocity() {
    let mut g = SplitMix(41);
    let (mut wp, mut wg) = (0.0f64, 0.0f64);
    for _ in 0..N_RANDOM / LANES {
        let mut kd = [[0f32; 3]; LANES];
        let mut ks = [[0f32; 3]; LANES];
        let mut b = [0f32; LANES];
        for i in 0..LANES {
            (kd[i], ks[i], b[i]) = phong_inputs(&mut g);
        }
        let a: Vec<f32> = (0..LANES).map(|_| ggx_alpha(&mut g)).collect();
        let f0: Vec<[f32; 3]> = (0..LANES).map(|_| g.rgb()).collect();
        let wo = v3(&(0..LANES).map(|_| g.upper()).collect::<Vec<_>>());
        let wi = v3(&(0..LANES).map(|_| g.upper()).collect::<Vec<_>>());
        let (l1, _) = lambert_eval(&v3(&kd), &wi);
        let (l2, _) = lambert_eval(&v3(&kd), &wo);
        let (p1, _) = phong_eval(&v3(&kd), &v3(&ks), vf(&b), &wo, &wi);
        let (p2, _) = phong_eval(&v3(&kd), &v3(&ks), vf(&b), &wi, &wo);
        let (g1, _) = ggx_eval(&v3(&f0), vf(&a), &wo, &wi);
        let (g2, _) = ggx_eval(&v3(&f0), vf(&a), &wi, &wo);
        for i in 0..LANES {
            let (zo, zi) = (lane(wo.z, i) as f64, lane(wi.z, i) as f64);
            let rel = |x: f64, y: f64| {
                if x == y {
                    0.0
                } else {
                    // Subnormal f·cos rounds absolutely (to 2^-149), not relatively.
                    ((x - y).abs() - 2f64.powi(-149) / zo.min(zi)).max(0.0) / x.abs().max(y.abs())
                }
            };
            // f = (f·cos)/cos, divided here in f64. Phong: f is computed bit for bit alike in
            // both orders, f·cos rounds once: each side within γ(1) of the same f, so 2γ(1)
            // apart. Lambert: ρ·fl(z·fl(1/π)) rounds twice after the constant: 2γ(2).
            for k in 0..3 {
                let (x, y) = (get(&l1, i)[k] / zi, get(&l2, i)[k] / zo);
                assert!(
                    rel(x, y) <= 2.0 * gamma(2.0) + 1e-15,
                    "lambert reciprocity {x} {y}"
                );
                let (x, y) = (get(&p1, i)[k] / zi, get(&p2, i)[k] / zo);
                wp = wp.max(rel(x, y));
                assert!(
                    rel(x, y) <= 2.0 * gamma(1.0) + 1e-15,
                    "phong reciprocity {x} {y}"
                );
                // GGX: F, D, L symmetric bit for bit; Lo·zi + Li·zo's fma rounds its two
                // products differently with the arguments swapped (γ(2) each side), and
                // F·(D·zi/(2 den)) rounds 3 more times: 2γ(5).
                let (x, y) = (get(&g1, i)[k] / zi, get(&g2, i)[k] / zo);
                wg = wg.max(rel(x, y));
                assert!(
                    rel(x, y) <= 2.0 * gamma(5.0) + 1e-15,
                    "ggx reciprocity {x} {y}"
                );
            }
            // The twins too (f64, on the inputs renormalised in f64 so that wo·h = wi·h holds to
            // f64 precision): within 1e-12.
            let (a64, f064) = (a[i] as f64, d3(f0[i]));
            let nz = |v: [f64; 3]| {
                let l = dot(v, v).sqrt();
                v.map(|x| x / l)
            };
            let (wo64, wi64) = (nz(get(&wo, i)), nz(get(&wi, i)));
            let (zo, zi) = (wo64[2], wi64[2]);
            let r1 = ggx_eval_ref(f064, a64, wo64, wi64).0[0] / zi;
            let r2 = ggx_eval_ref(f064, a64, wi64, wo64).0[0] / zo;
            assert!(rel(r1, r2) <= 1e-12);
        }
    }
    println!("reciprocity: max relative |f(wo,wi) − f(wi,wo)| phong {wp:.2e}, ggx {wg:.2e}");
}
