//! Microfacet kernels (`microfacet.rs`) against their f64 twins, plus statistical tests:
//! D's normalisation, the visible-normal pdf's normalisation, chi-square of the samplers
//! against their pdfs, white furnaces and reciprocity.
//!
//! Notation: u = 2^-24 (f32 unit roundoff), γ(n) = n·u/(1 − n·u). Statistical thresholds:
//! chi-square at significance 1e-4 (Wilson–Hilferty quantile), Monte Carlo means at k = 5
//! standard errors (two-sided normal tail 5.7e-7). Every roughness pair is anisotropic
//! (α_u ≠ α_v) unless a test says otherwise.

#![allow(clippy::needless_range_loop)]

use luch_kernels::lanes::V3;
use luch_kernels::microfacet::*;
use luch_kernels::reference::microfacet::*;
use luch_kernels::simd::{lane, lane_true, mask_from_bools, Vf, LANES};

mod common;
use common::bsdf_support::*;
use common::SplitMix;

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

impl SplitMix {
    /// A unit direction in the upper hemisphere, rounded to f32; 10% grazing (z in
    /// [1e-4, 1e-2]), 5% within 1e-3 of the normal, a few exactly at the pole.
    fn upper(&mut self) -> [f32; 3] {
        if self.chance(0.01) {
            return [0.0, 0.0, 1.0];
        }
        let z = if self.chance(0.1) {
            10f64.powf(self.range(-4.0, -2.0))
        } else if self.chance(0.05) {
            1.0 - 10f64.powf(self.range(-7.0, -3.0))
        } else {
            self.f().max(1e-3)
        };
        let s = (1.0 - z * z).sqrt();
        let phi = self.range(0.0, std::f64::consts::TAU);
        [(s * phi.cos()) as f32, (s * phi.sin()) as f32, z as f32]
    }
    fn sphere(&mut self) -> [f32; 3] {
        let w = self.upper();
        if self.chance(0.5) {
            [w[0], w[1], -w[2]]
        } else {
            w
        }
    }
    /// A roughness: log-uniform in [0.02, 1], sometimes an end or below ALPHA_MIN.
    fn alpha(&mut self) -> f32 {
        match self.next() % 10 {
            0 => 1.0,
            1 => 0.05,
            2 => 1e-5,
            _ => 10f64.powf(self.range(-1.7, 0.0)) as f32,
        }
    }
}

/// LANES random distributions: anisotropic α pairs (one in eight isotropic), half Beckmann.
fn random_mf(g: &mut SplitMix) -> (Microfacet, Vec<MicrofacetRef>) {
    let au: Vec<f32> = (0..LANES).map(|_| g.alpha()).collect();
    let av: Vec<f32> = (0..LANES)
        .map(|i| if g.chance(0.125) { au[i] } else { g.alpha() })
        .collect();
    let b: Vec<bool> = (0..LANES).map(|_| g.chance(0.5)).collect();
    let mf = Microfacet {
        alpha_u: vf(&au),
        alpha_v: vf(&av),
        beckmann: mask_from_bools(core::array::from_fn(|i| b[i])),
    };
    let r = (0..LANES)
        .map(|i| MicrofacetRef::new(au[i] as f64, av[i] as f64, b[i]))
        .collect();
    (mf, r)
}

fn one_mf(au: f32, av: f32, beckmann: bool) -> Microfacet {
    Microfacet {
        alpha_u: Vf::splat(au),
        alpha_v: Vf::splat(av),
        beckmann: mask_from_bools([beckmann; LANES]),
    }
}

// ---------------------------------------------------------------------------------------------
// Quadrature and chi-square machinery (as in tests/bsdf.rs)

// (`integrate`: common::bsdf_support.)

/// ∫ over the sphere of f by adaptive quadrature in (θ, φ), θ split at θ_c (the lobe's
/// extent for lobes about +z) so that the lobe is resolved: for the f64 twins.
fn sphere_integral(f: &dyn Fn([f64; 3]) -> f64, theta_c: f64, tol: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let ring = |th: f64| {
        let s = th.sin();
        s * integrate(&|phi| f(dir(th.cos(), phi)), 0.0, TAU, tol, 16)
    };
    integrate(&ring, 0.0, theta_c, tol, 32) + integrate(&ring, theta_c, PI, tol, 32)
}

/// ∫ over the sphere of a kernel's lanes by a fixed rule (adaptive quadrature would chase the
/// f32 rounding noise forever): composite Simpson in θ with 4096 intervals on [0, θ_c] and
/// 1024 on [θ_c, π], the periodic trapezoid rule with 512 points in φ (spectrally accurate for
/// smooth periodic integrands), LANES points per call.
fn sphere_grid(f: &dyn Fn(&V3) -> Vf, theta_c: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let np = 512;
    let ring = |th: f64| -> f64 {
        let (s, c) = th.sin_cos();
        let mut sum = 0.0;
        let mut buf = [[0f32; 3]; LANES];
        let mut k = 0;
        for j in 0..np {
            let phi = TAU * (j as f64 + 0.5) / np as f64;
            buf[k] = [(s * phi.cos()) as f32, (s * phi.sin()) as f32, c as f32];
            k += 1;
            if k == LANES || j == np - 1 {
                let r = f(&v3(&buf));
                for i in 0..k {
                    sum += lane(r, i) as f64;
                }
                k = 0;
            }
        }
        s * sum * TAU / np as f64
    };
    let simpson = |a: f64, b: f64, n: usize| {
        let h = (b - a) / n as f64;
        let mut acc = ring(a) + ring(b);
        for i in 1..n {
            acc += ring(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        acc * h / 3.0
    };
    simpson(0.0, theta_c, 4096) + simpson(theta_c, PI, 1024)
}

/// A twin function evaluated per lane on the f32 directions of `m` (for `sphere_grid`).
fn lanes_of(f: &dyn Fn([f64; 3]) -> f64, m: &V3) -> Vf {
    Vf::new(core::array::from_fn(|i| f(get(m, i)) as f32))
}

/// Pearson's statistic of observed against expected counts, the smallest cells pooled until
/// each expects ≥ 5; asserts it is below the 1e-4 quantile.
fn chi2_assert(name: &str, expected: &[f64], counts: &[f64]) {
    let mut cells: Vec<(f64, f64)> = expected
        .iter()
        .copied()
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
        "chi2 {name}: {} cells, stat {stat:.1} < {q:.1}",
        pooled.len()
    );
    assert!(stat < q, "{name}: chi-square {stat} >= {q} (dof {dof})");
}

/// Bins directions on the sphere in (θ, φ): NT bins of θ over [0, θ_c] (θ_c the lobe's
/// extent), NT over [θ_c, π], NP of φ. Returns the bin of w.
const NT: usize = 10;
const NP: usize = 16;
fn bin_of(w: [f64; 3], theta_c: f64) -> usize {
    use std::f64::consts::{PI, TAU};
    let l = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    let th = (w[2] / l).clamp(-1.0, 1.0).acos();
    let i = if th < theta_c {
        ((th / theta_c * NT as f64) as usize).min(NT - 1)
    } else {
        NT + (((th - theta_c) / (PI - theta_c) * NT as f64) as usize).min(NT - 1)
    };
    let phi = w[1].atan2(w[0]).rem_euclid(TAU);
    let j = ((phi / TAU * NP as f64) as usize).min(NP - 1);
    i * NP + j
}

/// Expected probability of each bin of `bin_of` under density `pdf` (solid angle), and their
/// sum (the pdf's integral over the sphere).
fn bin_probs(pdf: &dyn Fn([f64; 3]) -> f64, theta_c: f64) -> (Vec<f64>, f64) {
    use std::f64::consts::{PI, TAU};
    let tol = 1e-10;
    let mut p = vec![0.0; 2 * NT * NP];
    for i in 0..2 * NT {
        let (t0, t1) = if i < NT {
            (
                theta_c * i as f64 / NT as f64,
                theta_c * (i + 1) as f64 / NT as f64,
            )
        } else {
            let k = (i - NT) as f64;
            (
                theta_c + (PI - theta_c) * k / NT as f64,
                theta_c + (PI - theta_c) * (k + 1.0) / NT as f64,
            )
        };
        for j in 0..NP {
            let (p0, p1) = (TAU * j as f64 / NP as f64, TAU * (j + 1) as f64 / NP as f64);
            p[i * NP + j] = integrate(
                &|th| th.sin() * integrate(&|phi| pdf(dir(th.cos(), phi)), p0, p1, tol, 4),
                t0,
                t1,
                tol,
                4,
            );
        }
    }
    let total = p.iter().sum();
    (p, total)
}

/// Draws `n` directions from `sample` (LANES per call, from fresh uniforms u0, u1, u2), bins
/// them and checks them against `pdf` by chi-square; also asserts ∫ pdf = `mass` within
/// `mass_tol` (1 for a sampler that never fails; less where samples are lost).
#[allow(clippy::too_many_arguments)]
fn chi2_sampler(
    name: &str,
    g: &mut SplitMix,
    n: usize,
    theta_c: f64,
    sample: &dyn Fn(Vf, Vf, Vf) -> (V3, luch_kernels::simd::Vb),
    pdf: &dyn Fn([f64; 3]) -> f64,
) -> f64 {
    let mut counts = vec![0.0; 2 * NT * NP];
    let mut lost = 0usize;
    for _ in 0..n / LANES {
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let (w, valid) = sample(vf(&u[0]), vf(&u[1]), vf(&u[2]));
        for i in 0..LANES {
            if luch_kernels::simd::lane_true(valid, i) {
                counts[bin_of(get(&w, i), theta_c)] += 1.0;
            } else {
                lost += 1;
            }
        }
    }
    let (probs, total) = bin_probs(pdf, theta_c);
    let n_eff = (n / LANES * LANES) as f64;
    let expected: Vec<f64> = probs.iter().map(|p| p * n_eff).collect();
    // Invalid samples form one more cell, expected (1 − ∫pdf)·N.
    let mut e2 = expected.clone();
    let mut c2 = counts.clone();
    e2.push((1.0 - total).max(0.0) * n_eff);
    c2.push(lost as f64);
    println!(
        "{name}: ∫pdf {total:.7}, invalid fraction {:.5}",
        lost as f64 / n_eff
    );
    chi2_assert(name, &e2, &c2);
    total
}

// ---------------------------------------------------------------------------------------------
// 1. erf, erfc, erfinv

#[test]
fn erf_family_matches_reference() {
    let mut g = SplitMix(101);
    let (mut we, mut wc, mut wi) = (Worst::default(), Worst::default(), Worst::default());
    for _ in 0..200_000 / LANES {
        let x: Vec<f32> = (0..LANES)
            .map(|_| match g.next() % 4 {
                0 => g.range(-6.0, 6.0) as f32,
                1 => (g.sign() * g.log(-8.0, 0.0)) as f32,
                _ => g.range(-2.0, 2.0) as f32,
            })
            .collect();
        let y: Vec<f32> = (0..LANES)
            .map(|_| match g.next() % 3 {
                0 => (g.sign() * (1.0 - g.log(-7.0, 0.0))) as f32,
                _ => g.range(-1.0, 1.0) as f32,
            })
            .collect();
        let e = erf(vf(&x));
        let c = erfc_pos(vf(&x).abs());
        let ei = erfinv(vf(&y));
        for i in 0..LANES {
            let xr = x[i] as f64;
            let er = erf_ref(xr);
            // erf: the fits' own error (Taylor tail 1.1e-9 relative; NR's erfcc 1.2e-7 relative
            // to erfc ≤ 0.16 for |x| ≥ 1) and ~12 roundings of a result ≤ 1: 2e-8 + γ(12)·|erf|
            // + γ(4)·erfc.
            let cr = erfc_ref(xr.abs());
            we.check(
                (lane(e, i) as f64 - er).abs(),
                2e-8 + gamma(12.0) * er.abs() + 1.3e-7 * cr,
                &|| format!("erf({})", x[i]),
            );
            // erfc relative: 1.2e-7 (fit) + exp's and the polynomial's roundings (~20 u) above
            // 1; 1 − erf(x) below 1, whose absolute error γ(12) is relative to erfc ≥ 0.157.
            wc.check(
                (lane(c, i) as f64 - cr).abs(),
                (1.3e-7 + 24.0 * U) * cr + gamma(12.0),
                &|| format!("erfc({})", x[i].abs()),
            );
            // erfinv after one Newton step: the residual is erf's absolute error (2e-8 +
            // γ(12)) and the input's rounding, divided by erf's derivative 2/√π e^{−y²}
            // at the root, plus the step's own roundings (relative ~8u).
            let yr = y[i] as f64;
            let ir = erfinv_ref(yr);
            if ir.is_finite() && ir.abs() < 3.5 {
                let deriv = 2.0 / std::f64::consts::PI.sqrt() * (-ir * ir).exp();
                let b =
                    (2e-8 + gamma(12.0) + 1.3e-7 * erfc_ref(ir.abs())) / deriv + 8.0 * U * ir.abs();
                wi.check((lane(ei, i) as f64 - ir).abs(), b, &|| {
                    format!("erfinv({})", y[i])
                });
            }
        }
    }
    println!(
        "erf max err {:.2e} (err/bound {:.3}), erfc {:.2e} ({:.3}), erfinv {:.2e} ({:.3})",
        we.err, we.ratio, wc.err, wc.ratio, wi.err, wi.ratio
    );
}

fn gamma(m: f64) -> f64 {
    m * U / (1.0 - m * U)
}

// ---------------------------------------------------------------------------------------------
// 2. The distribution against its twin

/// Relative error bound of the kernel's D against the twin's, for unit-ish m: GGX's
/// q = x²/α_u² + y²/α_v² + z² (the twin's z²(1 + tan²θ·(cos²φ/α_u² + sin²φ/α_v²)) is the same
/// sum) takes 2 divisions and 3 fused/plain roundings, 1/(π α_u α_v q²) 5 more: γ(12).
/// Beckmann: the exponent E = s²/z² carries γ(5) relative, i.e. E·γ(5) absolute into exp
/// (whose own error is ≤ 2u here), the normalisation γ(6).
fn d_bound(mr: &MicrofacetRef, m: [f64; 3], d: f64) -> f64 {
    if !mr.beckmann {
        return gamma(12.0) * d;
    }
    let e = (m[0] * m[0] / (mr.alpha_u * mr.alpha_u) + m[1] * m[1] / (mr.alpha_v * mr.alpha_v))
        / (m[2] * m[2]);
    (gamma(10.0) + e * gamma(5.0)) * d
}

/// Absolute error bound of the kernel's G1: GGX 2|z|/(|z| + sqrt(z² + α²ρ²)), all positive
/// terms: γ(8)·G1. Beckmann: Λ = (T − erfc a)/2 with T = e^{−a²}/(a√π); T carries γ(8)
/// relative (a's 4 roundings enter as dΛ/da·Δa = T/2·γ(4)), erfc its fit's 1.3e-7 relative
/// (γ(12) absolute below 1); G1 = 1/(1 + Λ) turns ΔΛ into G1²·ΔΛ, plus its own γ(2).
fn g1_bound(mr: &MicrofacetRef, v: [f64; 3], g1: f64) -> f64 {
    if !mr.beckmann {
        return gamma(8.0) * g1;
    }
    let r2 = v[0] * v[0] + v[1] * v[1];
    if r2 == 0.0 {
        return 0.0;
    }
    let xy2 = mr.alpha_u * mr.alpha_u * v[0] * v[0] + mr.alpha_v * mr.alpha_v * v[1] * v[1];
    let a = v[2].abs() / xy2.sqrt();
    let t = (-a * a).exp() / (a * std::f64::consts::PI.sqrt());
    let dl = gamma(8.0) * t + 1.3e-7 * erfc_ref(a) + if a < 1.0 { gamma(12.0) } else { 0.0 };
    gamma(2.0) * g1 + g1 * g1 * dl
}

#[test]
fn distribution_matches_reference() {
    let mut g = SplitMix(102);
    let (mut wd, mut wg, mut wp) = (Worst::default(), Worst::default(), Worst::default());
    let mut skipped = 0usize;
    for _ in 0..200_000 / LANES {
        let (mf, mr) = random_mf(&mut g);
        let m: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        let w: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let (mk, wk) = (v3(&m), v3(&w));
        let d = mf.d(&mk);
        let g1 = mf.smith_g1(&wk, &mk);
        let gg = mf.g(&wk, &mk, &mk);
        let p = mf.pdf_visible(&wk, &mk);
        for i in 0..LANES {
            let (m64, w64, r) = (d3(m[i]), d3(w[i]), &mr[i]);
            let ctx = || format!("{r:?} m {:?} w {:?}", m[i], w[i]);
            let dr = r.d(m64);
            let db = d_bound(r, m64, dr);
            // Mitsuba's cut-off D·cos θm > 1e-20 may fall either way within the bound.
            if (dr * m64[2] - 1e-20).abs() <= 2.0 * db * m64[2] + 1e-30 {
                skipped += 1;
                continue;
            }
            wd.check((lane(d, i) as f64 - dr).abs(), db, &ctx);
            // The orientation test (w·m)·w.z > 0: the kernel's fused dot product is within
            // γ(3) of the exact one.
            let wm = m64[0] * w64[0] + m64[1] * w64[1] + m64[2] * w64[2];
            if wm.abs() <= gamma(3.0) {
                skipped += 1;
                continue;
            }
            let gr = r.smith_g1(w64, m64);
            let gb = g1_bound(r, w64, gr);
            wg.check((lane(g1, i) as f64 - gr).abs(), gb, &ctx);
            // G = G1(w)·G1(m) (m as its own direction: G1(m, m) exercises the pole too).
            let gm = r.smith_g1(m64, m64);
            let ggr = gr * gm;
            let ggb = gb * gm + gr * g1_bound(r, m64, gm) + gamma(1.0) * ggr;
            wg.check((lane(gg, i) as f64 - ggr).abs(), ggb, &ctx);
            // pdf = D·G1·(w·m)/w.z: the three relative errors, (w·m)'s γ(3) absolute and
            // two roundings.
            let pr = r.pdf_visible(w64, m64);
            if pr > 0.0 {
                let rel = db / dr + gb / gr + gamma(3.0) / wm.abs() + gamma(3.0);
                wp.check((lane(p, i) as f64 - pr).abs(), rel * pr + 1e-35, &ctx);
            } else {
                assert_eq!(lane(p, i), 0.0, "{}", ctx());
            }
        }
    }
    println!(
        "distribution: {} D (max err/bound {:.3}), {} G (err/bound {:.3}), {} pdf (err/bound {:.3}); skipped at a decision {skipped}",
        wd.n, wd.ratio, wg.n, wg.ratio, wp.n, wp.ratio
    );
    assert!(skipped < 200_000 / 500);
}

/// ∫ D(m) cos θm dω = 1: the twin by adaptive quadrature to 1e-6, and the kernel's D by a
/// fixed rule equals the twin's by the same rule within 1e-6 (the rule's own error cancels;
/// the kernel's relative error is ≤ γ(12) + the Beckmann exponent term, ~1e-6 on the lobe).
#[test]
fn d_is_normalised() {
    for beckmann in [false, true] {
        for (au, av) in [(0.1f32, 0.4f32), (0.5, 0.05), (1.0, 0.3), (0.02, 0.02)] {
            let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
            let mf = one_mf(au, av, beckmann);
            let th = (8.0 * au.max(av) as f64).atan();
            let twin = sphere_integral(&|m| r.d(m) * m[2].max(0.0), th, 1e-9);
            let kern = sphere_grid(&|m| mf.d(m) * m.z.max(Vf::splat(0.0)), th);
            let grid = sphere_grid(&|m| lanes_of(&|m| r.d(m) * m[2].max(0.0), m), th);
            println!("∫D cos: beckmann {beckmann} α ({au}, {av}): twin {twin:.9}, kernel {kern:.9} (twin by the same rule {grid:.9})");
            assert!((twin - 1.0).abs() < 1e-6, "twin D integrates to {twin}");
            assert!((kern - grid).abs() < 1e-6, "kernel D integrates to {kern}");
        }
    }
}

/// ∫ D_w(m) dm = 1 for views from the pole to grazing (the visible-normal pdf is a density:
/// this is what needs the exact Smith G1): the twin to 1e-6 by adaptive quadrature, the
/// kernel against the twin under the same fixed rule within 2e-6 (their pointwise bound, from
/// `distribution_matches_reference`, is a few 1e-7 relative away from (w·m) = 0).
#[test]
fn visible_pdf_is_normalised() {
    for beckmann in [false, true] {
        for (au, av) in [(0.1f32, 0.4f32), (0.6, 0.15), (1.0, 0.5)] {
            for theta in [0.0f64, 35.0, 70.0, 87.0] {
                let t = theta.to_radians();
                let w = [t.sin() * 0.7f64.cos(), t.sin() * 0.7f64.sin(), t.cos()];
                let w32 = w.map(|x| x as f32);
                let w64 = d3(w32);
                let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                let mf = one_mf(au, av, beckmann);
                let th = (8.0 * au.max(av) as f64).atan();
                let twin = sphere_integral(&|m| r.pdf_visible(w64, m), th, 1e-9);
                let kern = sphere_grid(&|m| mf.pdf_visible(&V3::splat(w32), m), th);
                let grid = sphere_grid(&|m| lanes_of(&|m| r.pdf_visible(w64, m), m), th);
                println!("∫D_w: beckmann {beckmann} α ({au}, {av}) θ {theta}: twin {twin:.9}, kernel {kern:.9} (twin by the same rule {grid:.9})");
                assert!((twin - 1.0).abs() < 1e-6, "twin D_w integrates to {twin}");
                assert!(
                    (kern - grid).abs() < 2e-6,
                    "kernel D_w integrates to {kern}"
                );
            }
        }
    }
}

const N_CHI: usize = 400_000;

/// The sampled visible normals against `pdf_visible` (the twin's) by chi-square, binned in
/// (θ, φ) with θ's bins concentrated on the lobe.
#[test]
fn chi2_sample_visible() {
    let mut g = SplitMix(103);
    for beckmann in [false, true] {
        for (au, av) in [(0.1f32, 0.4f32), (0.6, 0.15), (1.0, 0.5), (0.3, 0.3)] {
            for theta in [0.0f64, 40.0, 75.0, 88.0] {
                let t = theta.to_radians();
                let w = [t.sin() * 0.7f64.cos(), t.sin() * 0.7f64.sin(), t.cos()];
                let w32 = w.map(|x| x as f32);
                let w64 = d3(w32);
                let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                let mf = one_mf(au, av, beckmann);
                let th = (4.0 * au.max(av) as f64).atan();
                let name = format!("vndf beckmann {beckmann} α ({au}, {av}) θ {theta}");
                let total = chi2_sampler(
                    &name,
                    &mut g,
                    N_CHI,
                    th,
                    &|_, u1, u2| {
                        let (m, p) = mf.sample_visible(&V3::splat(w32), u1, u2);
                        (m, p.simd_gt(Vf::splat(0.0)))
                    },
                    &|m| r.pdf_visible(w64, m),
                );
                assert!((total - 1.0).abs() < 1e-6);
            }
        }
    }
}

/// The sampled normal against the twin's for the same uniforms, and the returned pdf against
/// the twin's pdf at the kernel's normal.
#[test]
fn sample_visible_matches_reference() {
    let mut g = SplitMix(104);
    let (mut wg, mut wb, mut wp) = (Worst::default(), Worst::default(), Worst::default());
    for _ in 0..200_000 / LANES {
        let (mf, mr) = random_mf(&mut g);
        let w: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        let u1: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let u2: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let (m, p) = mf.sample_visible(&v3(&w), vf(&u1), vf(&u2));
        for i in 0..LANES {
            let r = &mr[i];
            let w64 = d3(w[i]);
            let (mref, _) = r.sample_visible(w64, u1[i] as f64, u2[i] as f64);
            let mk = get(&m, i);
            let e = (0..3).map(|k| (mk[k] - mref[k]).abs()).fold(0.0, f64::max);
            let amin = r.alpha_u.min(r.alpha_v);
            let amax = r.alpha_u.max(r.alpha_v);
            let ctx = || format!("{r:?} w {:?} u {} {}", w[i], u1[i], u2[i]);
            if r.beckmann {
                // Slope error: the CDF's error in the erf domain (erf's 2e-7 absolute, the
                // target's roundings) over its derivative 1 − s·tan θ, mapped to slopes by
                // erfinv's derivative (√π/2)e^{s²}; the cross slope likewise. A normal
                // (−αx, −αy, 1)/|…| moves by at most α_max·Δs.
                let vh = {
                    let v = [r.alpha_u * w64[0], r.alpha_v * w64[1], w64[2]];
                    let l = dot(v, v).sqrt();
                    v.map(|x| x / l)
                };
                let (c, s) = (vh[2], (vh[0] * vh[0] + vh[1] * vh[1]).sqrt());
                let (sx, sy) = beckmann_slopes_11_ref(c, s, u1[i] as f64, u2[i] as f64);
                let sp = std::f64::consts::PI.sqrt() / 2.0;
                // The CDF's values are ~ its total mass 1 + erf(cot θ) + tan θ e^{−cot²θ}/√π,
                // whose roundings (≲ 8u of it) add to erf's absolute error.
                let mass = 2.0 + s / c * (-(c / s).powi(2)).exp() / std::f64::consts::PI.sqrt();
                let eps = 4e-7 + 8.0 * U * mass;
                let dx = eps / (1.0 - sx * s / c).max(1e-3) * sp * (sx * sx).exp();
                let dy = 4e-7 * sp * (sy * sy).exp();
                let b = amax * (dx + dy) + 16.0 * U;
                wb.check(e, b, &ctx);
            } else {
                // As tests/bsdf.rs's GGX direction budget: ≲ 24u in the stretched normal plus
                // the disk rim's Δpz, divided by the unstretched length ≥ α_min.
                let pz = {
                    let v = [r.alpha_u * w64[0], r.alpha_v * w64[1], w64[2]];
                    let l = dot(v, v).sqrt();
                    let vz = v[2] / l;
                    let rr = (u1[i] as f64).sqrt();
                    let phi = std::f64::consts::TAU * u2[i] as f64;
                    let (p1, p2) = (rr * phi.cos(), rr * phi.sin());
                    let sh = 0.5 * (1.0 + vz);
                    let p2 = (1.0 - sh) * (1.0 - p1 * p1).max(0.0).sqrt() + sh * p2;
                    (1.0 - p1 * p1 - p2 * p2).max(0.0).sqrt()
                };
                let dpz = (2.0 * U / pz).min(2.0 * U.sqrt());
                let b = 16.0 * U + 2.0 * (24.0 * U + dpz) / amin;
                wg.check(e, b, &ctx);
            }
            // The returned pdf is the kernel's pdf_visible at its own m: against the twin's
            // there, at the distribution_matches_reference bounds.
            let pr = r.pdf_visible(w64, mk);
            let pk = lane(p, i) as f64;
            if pr > 0.0 {
                let wm = dot(w64, mk);
                let dr = r.d(mk);
                let gr = r.smith_g1(w64, mk);
                let rel = d_bound(r, mk, dr) / dr
                    + g1_bound(r, w64, gr) / gr
                    + gamma(3.0) / wm.abs()
                    + gamma(3.0)
                    // m is unit only to f32 rounding: D and w·m see |m|² = 1 ± 3u.
                    + 12.0 * U * (1.0 + dr.ln().abs());
                wp.check((pk - pr).abs(), rel * pr + 1e-30, &ctx);
            }
        }
    }
    println!(
        "sample_visible: GGX max |dm| {:.2e} (err/bound {:.3}), Beckmann {:.2e} ({:.3}); pdf err/bound {:.3}",
        wg.err, wg.ratio, wb.err, wb.ratio, wp.ratio
    );
}

// ---------------------------------------------------------------------------------------------
// 3. Conductors

/// A conductor channel: η in [0.05, 5] and k in [0, 10] (metals' RGB values lie inside:
/// Au (0.14, 0.38, 1.4) + i (3.9, 2.4, 1.6) roughly), a few k = 0 and η = 1.
fn eta_k(g: &mut SplitMix) -> (f32, f32) {
    match g.next() % 8 {
        0 => (g.range(0.2, 3.0) as f32, 0.0),
        1 => (1.0, 0.0),
        _ => (g.log(-1.3, 0.7) as f32, g.range(0.0, 10.0) as f32),
    }
}

/// Absolute error budget of `fresnel_conductor` for R in [0, 1]: about 30 roundings in the
/// closed form, amplified where it cancels: a = sqrt((A + t)/2) loses |t|/(A + t) relative
/// when t = η² − k² − s² < 0 (A + t is then the small 4η²k²/(A − t)), and R_s, R_p's
/// numerators A + c² − 2ac lose (A + c²)/(numerator). Stated as γ(32) times those two
/// condition numbers (computed exactly here from the f64 twin's intermediate values).
fn fresnel_conductor_bound(c: f64, eta: f64, k: f64) -> f64 {
    let s2 = 1.0 - c * c;
    let t = eta * eta - k * k - s2;
    let a2b2 = (t * t + 4.0 * eta * eta * k * k).sqrt();
    let a = (0.5 * (a2b2 + t)).max(0.0).sqrt();
    let cond_a = if a2b2 + t > 0.0 {
        1.0 + t.abs() / (a2b2 + t)
    } else {
        1.0
    };
    let n1 = a2b2 + c * c;
    let d1 = (n1 - 2.0 * a * c).abs().max(1e-300);
    let cond_s = 1.0 + n1 / d1.max(n1 * 1e-30);
    // t's own rounding (≲ γ(4)·(|η² − 1| + k² + c²) absolute: the kernel forms it as
    // (η − 1)(η + 1) − k² + c²) is what near the critical angle of
    // a k ≈ 0 channel (t ≈ 0, where R has an infinite derivative) dominates: taken as the
    // spread of the exact R over cos θ values whose s² moves by that much.
    let et = gamma(4.0) * ((eta * eta - 1.0).abs() + k * k + c * c);
    let r0 = fresnel_conductor_ref(c, eta, k);
    let spread = [-et, et]
        .iter()
        .map(|d| {
            let c2 = (c * c + d).clamp(0.0, 1.0);
            (fresnel_conductor_ref(c2.sqrt(), eta, k) - r0).abs()
        })
        .fold(0.0, f64::max);
    gamma(32.0) * cond_a * cond_s.min(1e6) + gamma(8.0) + spread
}

#[test]
fn fresnel_conductor_matches_reference() {
    let mut g = SplitMix(201);
    let mut w = Worst::default();
    let (mut wk0, mut wn) = (0.0f64, 0.0f64);
    for _ in 0..200_000 / LANES {
        let ek: Vec<[(f32, f32); 3]> = (0..LANES)
            .map(|_| [eta_k(&mut g), eta_k(&mut g), eta_k(&mut g)])
            .collect();
        let c: Vec<f32> = (0..LANES)
            .map(|_| match g.next() % 8 {
                0 => 1.0,
                1 => 0.0,
                2 => g.log(-5.0, -1.0) as f32,
                _ => g.f() as f32,
            })
            .collect();
        let eta = v3(&ek
            .iter()
            .map(|e| [e[0].0, e[1].0, e[2].0])
            .collect::<Vec<_>>());
        let k = v3(&ek
            .iter()
            .map(|e| [e[0].1, e[1].1, e[2].1])
            .collect::<Vec<_>>());
        let r = fresnel_conductor(vf(&c), &eta, &k);
        let rd = luch_kernels::bsdf::fresnel_dielectric(vf(&c), eta.x);
        for i in 0..LANES {
            let rk = get(&r, i);
            let ci = c[i] as f64;
            for j in 0..3 {
                let (e, kk) = (ek[i][j].0 as f64, ek[i][j].1 as f64);
                let rr = fresnel_conductor_ref(ci, e, kk);
                assert!(
                    (0.0..=1.0 + 1e-12).contains(&rr),
                    "twin R {rr} at cos {ci} η {e} k {kk}"
                );
                w.check(
                    (rk[j] - rr).abs(),
                    fresnel_conductor_bound(ci, e, kk),
                    &|| format!("F_c(cos {}, η {e}, k {kk})", c[i]),
                );
                if kk == 0.0 && j == 0 {
                    // k = 0: the dielectric Fresnel of η, twin against twin (1e-12) and kernel
                    // against kernel (both within their bounds of the same R).
                    let rdr = luch_kernels::reference::bsdf::fresnel_dielectric_ref(ci, e);
                    wk0 = wk0.max((rr - rdr).abs());
                    assert!((rr - rdr).abs() <= 1e-12, "k = 0: {rr} vs {rdr}");
                    assert!(
                        (rk[0] - lane(rd, i) as f64).abs()
                            <= fresnel_conductor_bound(ci, e, 0.0) + 1e-5,
                        "kernel k = 0 vs dielectric: {} {}",
                        rk[0],
                        lane(rd, i)
                    );
                }
                if c[i] == 1.0 {
                    // Normal incidence: ((η − 1)² + k²)/((η + 1)² + k²).
                    let n = ((e - 1.0).powi(2) + kk * kk) / ((e + 1.0).powi(2) + kk * kk);
                    wn = wn.max((rr - n).abs());
                    assert!((rr - n).abs() <= 1e-13, "normal incidence {rr} vs {n}");
                }
            }
        }
    }
    println!(
        "fresnel_conductor: max err {:.2e} (err/bound {:.3}); twin k = 0 vs dielectric {wk0:.1e}, normal incidence {wn:.1e}",
        w.err, w.ratio
    );
}

fn random_conductor(g: &mut SplitMix) -> (Conductor, Vec<ConductorRef>) {
    let ek: Vec<[(f32, f32); 3]> = (0..LANES).map(|_| [eta_k(g), eta_k(g), eta_k(g)]).collect();
    let spec: Vec<[f32; 3]> = (0..LANES)
        .map(|_| {
            if g.chance(0.5) {
                [1.0; 3]
            } else {
                [g.f() as f32, g.f() as f32, g.f() as f32]
            }
        })
        .collect();
    let c = Conductor {
        eta: v3(&ek
            .iter()
            .map(|e| [e[0].0, e[1].0, e[2].0])
            .collect::<Vec<_>>()),
        k: v3(&ek
            .iter()
            .map(|e| [e[0].1, e[1].1, e[2].1])
            .collect::<Vec<_>>()),
        specular: v3(&spec),
    };
    let r = (0..LANES)
        .map(|i| ConductorRef {
            eta: core::array::from_fn(|j| ek[i][j].0 as f64),
            k: core::array::from_fn(|j| ek[i][j].1 as f64),
            specular: d3(spec[i]),
        })
        .collect();
    (c, r)
}

/// Σ_i max_± |f(h ± Δ e_i) − f(h)|: like `h_sensitivity` but by the perturbation itself, not
/// the derivative (at a lobe's peak the derivative vanishes while f still drops over Δ).
fn h_spread(f: &dyn Fn([f64; 3]) -> f64, h: [f64; 3], delta: f64) -> f64 {
    let f0 = f(h);
    (0..3)
        .map(|i| {
            let mut a = h;
            let mut b = h;
            a[i] += delta;
            b[i] -= delta;
            (f(a) - f0).abs().max((f(b) - f0).abs())
        })
        .sum()
}

/// Sum over h's components of |∂f/∂h_i|·Δ, by central differences of the twin (the error the
/// kernel's normalised half vector, off by Δ per component, carries into f).
fn h_sensitivity(f: &dyn Fn([f64; 3]) -> f64, h: [f64; 3], delta: f64) -> f64 {
    let e = 1e-7;
    (0..3)
        .map(|i| {
            let mut a = h;
            let mut b = h;
            a[i] += e;
            b[i] -= e;
            ((f(a) - f(b)) / (2.0 * e)).abs() * delta
        })
        .sum()
}

#[test]
fn conductors_match_reference() {
    let mut g = SplitMix(202);
    let (mut we, mut wp, mut ws) = (Worst::default(), Worst::default(), Worst::default());
    let mut samples = 0usize;
    for _ in 0..200_000 / LANES {
        let (c, cr) = random_conductor(&mut g);
        let (mf, mr) = random_mf(&mut g);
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
        let (u1, u2): (Vec<f32>, Vec<f32>) = (0..LANES).map(|_| (g.u24(), g.u24())).unzip();
        let (fk, pk) = roughconductor_eval(&c, &mf, &v3(&wo), &v3(&wi));
        let s = roughconductor_sample(&c, &mf, &v3(&wo), vf(&u1), vf(&u2));
        let sm = conductor_sample(&c, &v3(&wo));
        for i in 0..LANES {
            let (r, m, wo64, wi64) = (&cr[i], &mr[i], d3(wo[i]), d3(wi[i]));
            let ctx = || format!("{r:?} {m:?} wo {:?} wi {:?}", wo[i], wi[i]);
            // Smooth conductor: the exact mirror, weight within the Fresnel bound.
            let smr = conductor_sample_ref(r, wo64);
            assert_eq!(get(&sm.wi, i), smr.wi);
            assert_eq!(lane(sm.eta, i), 1.0);
            for j in 0..3 {
                let b = fresnel_conductor_bound(wo64[2], r.eta[j], r.k[j]) + gamma(1.0);
                assert!(
                    (get(&sm.weight, i)[j] - smr.weight[j]).abs() <= b,
                    "{}",
                    ctx()
                );
            }
            // Rough: eval against the twin. Pieces: F (its bound), D, G1, G1 (their bounds),
            // the kernel's h off by ≤ 4u per component (its sensitivity by differences), the
            // products and quotients γ(8), the f32 inputs' non-unit length (≤ 3u) through
            // h.
            let (fr, pr) = roughconductor_eval_ref(r, m, wo64, wi64);
            if pr == 0.0 {
                assert_eq!(lane(pk, i), 0.0, "{}", ctx());
                continue;
            }
            let hr = {
                let s = [wo64[0] + wi64[0], wo64[1] + wi64[1], wo64[2] + wi64[2]];
                let l = dot(s, s).sqrt();
                s.map(|x| x / l)
            };
            let dr = m.d(hr);
            let (g1o, g1i) = (m.smith_g1(wo64, hr), m.smith_g1(wi64, hr));
            // The kernel's decisions (D's cut-off, the G1 orientation) at a boundary: skip.
            if (dr * hr[2] - 1e-20).abs() <= 1e-6 * dr * hr[2] + 1e-30 {
                continue;
            }
            let dh = 8.0 * U;
            let q = |h: [f64; 3]| m.d(h) * m.smith_g1(wo64, h) / (4.0 * wo64[2]);
            let rel_q = d_bound(m, hr, dr) / dr + g1_bound(m, wo64, g1o) / g1o + gamma(4.0);
            let pb = rel_q * pr + h_sensitivity(&q, hr, dh);
            wp.check((lane(pk, i) as f64 - pr).abs(), pb, &ctx);
            let fk3 = get(&fk, i);
            for j in 0..3 {
                let fj = |h: [f64; 3]| {
                    r.specular[j]
                        * fresnel_conductor_ref(dot(wo64, h), r.eta[j], r.k[j])
                        * m.d(h)
                        * m.g(wo64, wi64, h)
                        / (4.0 * wo64[2])
                };
                let fres = fresnel_conductor_ref(dot(wo64, hr), r.eta[j], r.k[j]);
                let sc = r.specular[j] * dr * g1o * g1i / (4.0 * wo64[2]);
                let b = fr[j] * (rel_q + g1_bound(m, wi64, g1i) / g1i + gamma(4.0))
                    + sc * fresnel_conductor_bound(dot(wo64, hr), r.eta[j], r.k[j])
                    + h_sensitivity(&fj, hr, dh)
                    + 1e-30;
                let _ = fres;
                we.check((fk3[j] - fr[j]).abs(), b, &ctx);
            }
            // The sample: its weight against the twin's eval/pdf at the kernel's own wi (the
            // direction itself is the reflection of sample_visible's m, tested above).
            let wik = get(&s.wi, i);
            let (fq, pq) = roughconductor_eval_ref(r, m, wo64, wik);
            if lane_true(s.valid, i) && pq > 0.0 {
                samples += 1;
                let wgt = get(&s.weight, i);
                let mk = {
                    let sm = [wo64[0] + wik[0], wo64[1] + wik[1], wo64[2] + wik[2]];
                    let l = dot(sm, sm).sqrt();
                    sm.map(|x| x / l)
                };
                let g1 = m.smith_g1(wik, mk);
                for j in 0..3 {
                    let want = fq[j] / pq;
                    // weight = spec·F·G1(wi): F's bound, G1's, and the kernel's m (its own
                    // sample, not the half vector of its rounded wi: wo + wi = 2(wo·m)m plus
                    // wi's roundings (≲ 4u), so ≲ 16u + 8u/(wo·m) apart) through F and G1 by
                    // differences.
                    let wf = |h: [f64; 3]| {
                        r.specular[j]
                            * fresnel_conductor_ref(dot(wo64, h), r.eta[j], r.k[j])
                            * m.smith_g1(wik, h)
                    };
                    let b = r.specular[j]
                        * (fresnel_conductor_bound(dot(wo64, mk), r.eta[j], r.k[j])
                            + g1_bound(m, wik, g1))
                        + h_sensitivity(&wf, mk, 16.0 * U + 8.0 * U / dot(wo64, mk).abs())
                        + gamma(4.0) * want
                        + 1e-30;
                    ws.check((wgt[j] - want).abs(), b, &ctx);
                }
            }
        }
    }
    println!(
        "roughconductor: {} evals, f err/bound {:.3}, pdf err/bound {:.3}; {samples} samples, weight err/bound {:.3}",
        we.n / 3, we.ratio, wp.ratio, ws.ratio
    );
}

/// Gold-like RGB conductor (η, k per channel) and a white perfect reflector (k = 10⁴: F = 1
/// to f32 precision, checked below).
const GOLD: ([f32; 3], [f32; 3]) = ([0.143, 0.374, 1.442], [3.983, 2.386, 1.603]);

fn conductor(eta: [f32; 3], k: [f32; 3], spec: f32) -> (Conductor, ConductorRef) {
    (
        Conductor {
            eta: V3::splat(eta),
            k: V3::splat(k),
            specular: V3::splat([spec; 3]),
        },
        ConductorRef {
            eta: d3(eta),
            k: d3(k),
            specular: [spec as f64; 3],
        },
    )
}

#[test]
fn chi2_roughconductor() {
    let mut g = SplitMix(203);
    let (c, cr) = conductor(GOLD.0, GOLD.1, 1.0);
    for beckmann in [false, true] {
        for (au, av) in [(0.1f32, 0.4f32), (0.6, 0.15), (1.0, 0.5)] {
            for theta in [0.0f64, 45.0, 80.0] {
                let wo = wo_at(theta);
                let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                let mf = one_mf(au, av, beckmann);
                let name = format!("roughconductor beckmann {beckmann} α ({au}, {av}) θo {theta}");
                chi2_sampler(
                    &name,
                    &mut g,
                    N_CHI,
                    std::f64::consts::FRAC_PI_2,
                    &|_, u1, u2| {
                        let s = roughconductor_sample(&c, &mf, &V3::splat(wo), u1, u2);
                        (s.wi, s.valid)
                    },
                    &|w| roughconductor_eval_ref(&cr, &r, d3(wo), w).1,
                );
            }
        }
    }
}

/// ∫ f·cos dωi over the upper hemisphere by adaptive quadrature, φ about wo's azimuth.
fn albedo_quad(f: &dyn Fn([f64; 3]) -> f64) -> f64 {
    use std::f64::consts::TAU;
    integrate(
        &|c| integrate(&|phi| f(dir(c, phi)), 0.0, TAU, 1e-8, 64),
        0.0,
        1.0,
        1e-8,
        64,
    )
}

/// Mean and standard error of the sampled weight's channel `ch` (invalid samples count 0).
fn furnace(n: usize, g: &mut SplitMix, ch: usize, sample: &dyn Fn(Vf, Vf, Vf) -> V3) -> (f64, f64) {
    let (mut s1, mut s2) = (0.0, 0.0);
    for _ in 0..n / LANES {
        let u: Vec<Vec<f32>> = (0..3)
            .map(|_| (0..LANES).map(|_| g.u24()).collect())
            .collect();
        let w = sample(vf(&u[0]), vf(&u[1]), vf(&u[2]));
        for i in 0..LANES {
            let x = get(&w, i)[ch];
            assert!(x.is_finite() && x >= 0.0);
            s1 += x;
            s2 += x * x;
        }
    }
    let n = (n / LANES * LANES) as f64;
    let m = s1 / n;
    (m, ((s2 / n - m * m) / n).sqrt())
}

/// White furnace: with F = 1 (k = 10⁴, specular 1) the sampler's mean weight is the G-only
/// energy ∫ D·G/(4 cos θo) dωi ≤ 1 (quadrature of the twin, k = 5 standard errors); with gold
/// it is the twin's ∫ f·cos (the weight is unbiased for the albedo, channel by channel).
#[test]
fn white_furnace_roughconductor() {
    let mut g = SplitMix(204);
    let n = 400_000;
    let k = 5.0;
    // F = 1 to f32 precision for the perfect reflector, every angle.
    let big = V3::splat([1e4; 3]);
    for i in 0..=1000 {
        let f = fresnel_conductor(Vf::splat(i as f32 / 1000.0), &V3::splat([1.0; 3]), &big);
        assert!(lane(f.x, 0) >= 1.0 - 1e-6 && lane(f.x, 0) <= 1.0);
    }
    let (white, _) = conductor([1.0; 3], [1e4; 3], 1.0);
    let (gold, goldr) = conductor(GOLD.0, GOLD.1, 0.8);
    for beckmann in [false, true] {
        for (au, av) in [(0.1f32, 0.4f32), (0.6, 0.15), (1.0, 0.5)] {
            for theta in [0.0f64, 45.0, 80.0] {
                let wo = wo_at(theta);
                let wo64 = d3(wo);
                let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                let mf = one_mf(au, av, beckmann);
                let energy = albedo_quad(&|wi| {
                    if wi[2] <= 0.0 {
                        return 0.0;
                    }
                    let s = [wo64[0] + wi[0], wo64[1] + wi[1], wo64[2] + wi[2]];
                    let l = dot(s, s).sqrt();
                    let h = s.map(|x| x / l);
                    r.d(h) * r.g(wo64, wi, h) / (4.0 * wo64[2])
                });
                let (mean, se) = furnace(n, &mut g, 0, &|_, u1, u2| {
                    roughconductor_sample(&white, &mf, &V3::splat(wo), u1, u2).weight
                });
                println!("furnace roughconductor F = 1, beckmann {beckmann} α ({au}, {av}) θo {theta}: MC {mean:.5} ± {se:.1e}, G-only energy {energy:.5}");
                assert!(energy <= 1.0 + 1e-6 && mean <= 1.0 + k * se);
                assert!((mean - energy).abs() <= k * se + 1e-6 + 1e-6 * energy);
                for ch in [0, 2] {
                    let q = albedo_quad(&|wi| roughconductor_eval_ref(&goldr, &r, wo64, wi).0[ch]);
                    let (mean, se) = furnace(n / 4, &mut g, ch, &|_, u1, u2| {
                        roughconductor_sample(&gold, &mf, &V3::splat(wo), u1, u2).weight
                    });
                    assert!(
                        (mean - q).abs() <= k * se + 1e-6,
                        "gold channel {ch}: MC {mean} ± {se} vs {q}"
                    );
                }
            }
        }
    }
}

/// f(wo, wi) = f(wi, wo): the kernel in both orders (h, D bit for bit alike; G1·G1 and the
/// divisions round differently, γ(8) each side; F at wo·h vs wi·h, equal for unit inputs and
/// off here by the dot products' roundings and the f32 inputs' lengths, through F's slope by
/// differences), and the twin on renormalised inputs to 1e-9 relative (F's square-root
/// singularity at a k ≈ 0 channel's critical angle turns f64 roundings of wo·h − wi·h into
/// up to ~1e-10; measured worst printed).
#[test]
fn roughconductor_reciprocity() {
    let mut g = SplitMix(205);
    let mut worst = 0.0f64;
    for _ in 0..200_000 / LANES {
        let (c, cr) = random_conductor(&mut g);
        let (mf, mr) = random_mf(&mut g);
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        let wi: Vec<[f32; 3]> = (0..LANES).map(|_| g.upper()).collect();
        let (f1, _) = roughconductor_eval(&c, &mf, &v3(&wo), &v3(&wi));
        let (f2, _) = roughconductor_eval(&c, &mf, &v3(&wi), &v3(&wo));
        for i in 0..LANES {
            let (wo64, wi64, r, m) = (d3(wo[i]), d3(wi[i]), &cr[i], &mr[i]);
            let s = [wo64[0] + wi64[0], wo64[1] + wi64[1], wo64[2] + wi64[2]];
            let l = dot(s, s).sqrt();
            let h = s.map(|x| x / l);
            let dc = gamma(4.0) + (dot(wo64, wo64) - dot(wi64, wi64)).abs() / l;
            for j in 0..3 {
                let x = get(&f1, i)[j] / wi64[2];
                let y = get(&f2, i)[j] / wo64[2];
                let fr = |cc: f64| fresnel_conductor_ref(cc, r.eta[j], r.k[j]);
                let oh = dot(wo64, h);
                let slope = (fr((oh + 1e-7).min(1.0)) - fr((oh - 1e-7).max(0.0))).abs() / 2e-7;
                let rest = r.specular[j] * m.d(h) * m.g(wo64, wi64, h) / (4.0 * wo64[2] * wi64[2]);
                let b = 2.0 * gamma(8.0) * x.abs().max(y.abs())
                    + rest * (slope * dc + 2.0 * fresnel_conductor_bound(oh, r.eta[j], r.k[j]))
                    + 2f64.powi(-149) / wo64[2].min(wi64[2]);
                assert!(
                    (x - y).abs() <= b,
                    "reciprocity {r:?} {m:?} wo {:?} wi {:?}: {x} vs {y}",
                    wo[i],
                    wi[i]
                );
                if x.max(y) > 1e-20 && fr(oh) > 1e-3 {
                    worst = worst.max((x - y).abs() / x.max(y));
                }
                let nz = |v: [f64; 3]| {
                    let l = dot(v, v).sqrt();
                    v.map(|x| x / l)
                };
                let (a, b2) = (nz(wo64), nz(wi64));
                // Mitsuba's cut-off D·cos θh > 1e-20 may fall either way for the two f64 h.
                if (m.d(h) * h[2] - 1e-20).abs() <= 1e-26 {
                    continue;
                }
                let t1 = roughconductor_eval_ref(r, m, a, b2).0[j] / b2[2];
                let t2 = roughconductor_eval_ref(r, m, b2, a).0[j] / a[2];
                // F's slope (infinite at a k ≈ 0 channel's critical angle) times the f64
                // difference of wo·h and wi·h (≲ 1e-15); R ≲ 1e-28 is rounding noise of the
                // twin's complex form where R = 0 (η = 1, k = 0).
                assert!(
                    (t1 - t2).abs()
                        <= 1e-9 * t1.abs().max(t2.abs()) + rest * (slope * 1e-14 + 1e-28),
                    "twin reciprocity {t1} vs {t2}: {m:?} wo {a:?} wi {b2:?} D {} g {} {}",
                    m.d(h),
                    m.smith_g1(a, h),
                    m.smith_g1(b2, h)
                );
            }
        }
    }
    println!("roughconductor reciprocity: max relative |f(wo,wi) − f(wi,wo)| {worst:.2e} (where F > 1e-3)");
}

// ---------------------------------------------------------------------------------------------
// 4. Dielectrics

fn dielectric(eta: f32, sr: f32, st: f32) -> (Dielectric, DielectricRef) {
    (
        Dielectric {
            eta: Vf::splat(eta),
            specular_r: V3::splat([sr; 3]),
            specular_t: V3::splat([st; 3]),
        },
        DielectricRef {
            eta: eta as f64,
            specular_r: [sr as f64; 3],
            specular_t: [st as f64; 3],
        },
    )
}

/// Chi-square of roughdielectric_sample's wi over the whole sphere against the twin's pdf
/// (both lobes), from outside and from inside, η above and below 1 (TIR from the denser side).
#[test]
fn chi2_roughdielectric() {
    let mut g = SplitMix(301);
    for eta in [1.5f32, 0.7] {
        let (d, dr) = dielectric(eta, 1.0, 1.0);
        for beckmann in [false, true] {
            for (au, av) in [(0.15f32, 0.4f32), (0.8, 0.3)] {
                for theta in [0.0f64, 50.0, 85.0, 130.0, 170.0] {
                    let wo = wo_at(theta);
                    let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                    let mf = one_mf(au, av, beckmann);
                    let name = format!(
                        "roughdielectric η {eta} beckmann {beckmann} α ({au}, {av}) θo {theta}"
                    );
                    chi2_sampler(
                        &name,
                        &mut g,
                        N_CHI,
                        std::f64::consts::FRAC_PI_2,
                        &|u0, u1, u2| {
                            let s = roughdielectric_sample(&d, &mf, &V3::splat(wo), u0, u1, u2);
                            (s.wi, s.valid)
                        },
                        &|w| roughdielectric_eval_ref(&dr, &r, d3(wo), w).1,
                    );
                }
            }
        }
    }
}

/// ∫ over the sphere (both hemispheres) by adaptive quadrature in cos θ and φ.
fn sphere_quad(f: &dyn Fn([f64; 3]) -> f64) -> f64 {
    use std::f64::consts::TAU;
    let ring = |c: f64| integrate(&|phi| f(dir(c, phi)), 0.0, TAU, 1e-8, 32);
    integrate(&ring, -1.0, 0.0, 1e-8, 48) + integrate(&ring, 0.0, 1.0, 1e-8, 48)
}

/// Furnace: the sampler's mean weight equals the twin's ∫ f·|cos θi| over the sphere (the
/// weight is unbiased), and with the radiance factor undone (weight·η_it² on refraction, the
/// energy actually carried) the total is ≤ 1: reflected + transmitted energy of a lossless
/// interface, short of 1 by the masking-shadowing loss only. k = 5 standard errors.
#[test]
fn white_furnace_roughdielectric() {
    let mut g = SplitMix(302);
    let n = 200_000;
    let k = 5.0;
    for eta in [1.5f32, 0.7] {
        let (d, dr) = dielectric(eta, 1.0, 1.0);
        for beckmann in [false, true] {
            for (au, av) in [(0.15f32, 0.4f32), (0.8, 0.3)] {
                for theta in [0.0f64, 50.0, 85.0, 130.0] {
                    let wo = wo_at(theta);
                    let wo64 = d3(wo);
                    let r = MicrofacetRef::new(au as f64, av as f64, beckmann);
                    let mf = one_mf(au, av, beckmann);
                    // η_t/η_i of a refraction from wo's side.
                    let e_rel = if wo64[2] > 0.0 {
                        eta as f64
                    } else {
                        1.0 / eta as f64
                    };
                    let q = sphere_quad(&|w| roughdielectric_eval_ref(&dr, &r, wo64, w).0[0]);
                    let qe = sphere_quad(&|w| {
                        let f = roughdielectric_eval_ref(&dr, &r, wo64, w).0[0];
                        if w[2] * wo64[2] < 0.0 {
                            f * e_rel * e_rel
                        } else {
                            f
                        }
                    });
                    let (mut s1, mut s2, mut e1, mut e2) = (0.0, 0.0, 0.0, 0.0);
                    for _ in 0..n / LANES {
                        let u: Vec<Vec<f32>> = (0..3)
                            .map(|_| (0..LANES).map(|_| g.u24()).collect())
                            .collect();
                        let s = roughdielectric_sample(
                            &d,
                            &mf,
                            &V3::splat(wo),
                            vf(&u[0]),
                            vf(&u[1]),
                            vf(&u[2]),
                        );
                        for i in 0..LANES {
                            let w = lane(s.weight.x, i) as f64;
                            assert!(w.is_finite() && w >= 0.0);
                            let et = lane(s.eta, i) as f64;
                            if lane_true(s.transmitted, i) {
                                assert!((et - e_rel).abs() <= gamma(1.0) * e_rel);
                            } else {
                                assert_eq!(et, 1.0);
                            }
                            let we = w * et * et;
                            s1 += w;
                            s2 += w * w;
                            e1 += we;
                            e2 += we * we;
                        }
                    }
                    let nn = (n / LANES * LANES) as f64;
                    let (m, me) = (s1 / nn, e1 / nn);
                    let se = ((s2 / nn - m * m) / nn).sqrt();
                    let see = ((e2 / nn - me * me) / nn).sqrt();
                    println!("furnace roughdielectric η {eta} beckmann {beckmann} α ({au}, {av}) θo {theta}: weight MC {m:.5} ± {se:.1e} vs ∫f·cos {q:.5}; energy MC {me:.5} ± {see:.1e} vs {qe:.5}");
                    assert!((m - q).abs() <= k * se + 1e-5, "weight mean {m} vs {q}");
                    assert!((me - qe).abs() <= k * see + 1e-5, "energy {me} vs {qe}");
                    assert!(qe <= 1.0 + 1e-5 && me <= 1.0 + k * see);
                }
            }
        }
    }
}

/// Generalised reciprocity of the radiance-mode BSDF (Veach 1997, §5.2):
/// f(wo, wi)/η_o² = f(wi, wo)/η_i², with η_o, η_i the refractive indices of the media wo and
/// wi lie in (outside 1, inside η); f = (f·|cos θi|)/|cos θi|. Twin: 1e-9 relative (F's
/// square-root singularity near TIR amplifies f64 roundings, as for conductors); kernel:
/// 1e-5 relative plus twice the sensitivities of D and of F (or 1 − F) to the kernel's
/// rounding of h and of the cosines (steep lobes, the critical angle; by differences of the
/// twin), where f > 1e-6.
#[test]
fn roughdielectric_reciprocity() {
    let mut g = SplitMix(303);
    let (mut worst, mut worst_t, mut cnt) = (0.0f64, 0.0f64, 0usize);
    let (mut worst_ratio, mut worst_plain) = (0.0f64, 0.0f64);
    for _ in 0..100_000 / LANES {
        let (mf, mr) = random_mf(&mut g);
        let eta: Vec<f32> = (0..LANES)
            .map(|_| if g.chance(0.5) { g.range(1.05, 2.5) } else { g.range(0.4, 0.95) } as f32)
            .collect();
        let d = Dielectric {
            eta: vf(&eta),
            specular_r: V3::splat([1.0; 3]),
            specular_t: V3::splat([1.0; 3]),
        };
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let wi: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let (f1, _) = roughdielectric_eval(&d, &mf, &v3(&wo), &v3(&wi));
        let (f2, _) = roughdielectric_eval(&d, &mf, &v3(&wi), &v3(&wo));
        for i in 0..LANES {
            let (wo64, wi64) = (d3(wo[i]), d3(wi[i]));
            let n_of = |w: [f64; 3]| if w[2] > 0.0 { 1.0 } else { eta[i] as f64 };
            let (no, ni) = (n_of(wo64), n_of(wi64));
            let x = lane(f1.x, i) as f64 / wi64[2].abs() / (no * no);
            let y = lane(f2.x, i) as f64 / wo64[2].abs() / (ni * ni);
            let dr = DielectricRef {
                eta: eta[i] as f64,
                specular_r: [1.0; 3],
                specular_t: [1.0; 3],
            };
            let nz = |v: [f64; 3]| {
                let l = dot(v, v).sqrt();
                v.map(|x| x / l)
            };
            let (a, b) = (nz(wo64), nz(wi64));
            let t1 = roughdielectric_eval_ref(&dr, &mr[i], a, b).0[0] / b[2].abs() / (no * no);
            let t2 = roughdielectric_eval_ref(&dr, &mr[i], b, a).0[0] / a[2].abs() / (ni * ni);
            if t1.max(t2) < 1e-6 {
                continue;
            }
            // The side filters may differ where a facet is seen edge-on: skip those.
            if t1 == 0.0 || t2 == 0.0 {
                continue;
            }
            let rt = (t1 - t2).abs() / t1.max(t2);
            worst_t = worst_t.max(rt);
            assert!(
                rt <= 1e-9,
                "twin reciprocity {t1} vs {t2}: {:?} η {} wo {a:?} wi {b:?}",
                mr[i],
                eta[i]
            );
            if x == 0.0 || y == 0.0 {
                continue;
            }
            cnt += 1;
            let rk = (x - y).abs() / x.max(y);
            worst = worst.max(rk);
            // Each order's h is off by ≲ 8u·(1 + η_r)/|wo + η_r wi| per component (the sum's
            // and the normalisation's roundings over its length); D's relative change for
            // that, by differences of the twin, is what dominates in steep lobes (Beckmann's
            // tails); the rest (F, G1, the products) ≲ 1e-5.
            let e_r = if a[2] > 0.0 {
                eta[i] as f64
            } else {
                1.0 / eta[i] as f64
            };
            let refl = a[2] * b[2] > 0.0;
            let k_r = if refl { 1.0 } else { e_r };
            let hs: [f64; 3] = core::array::from_fn(|j| a[j] + k_r * b[j]);
            let hl = dot(hs, hs).sqrt();
            let h = hs.map(|x| x / hl * hs[2].signum());
            let dh = 8.0 * U * (1.0 + k_r) / hl;
            let dd = mr[i].d(h);
            let sens = h_spread(&|h| mr[i].d(h), h, dh) / dd;
            // F (or 1 − F) at either side's cosine, off by ≲ 8u + dh: its relative change by
            // differences (1 − F's derivative is infinite at the critical angle).
            let fsens = [a, b]
                .iter()
                .map(|w| {
                    let c = dot(*w, h);
                    let e_side = if c * w[2] > 0.0 && w[2] > 0.0 {
                        eta[i] as f64
                    } else {
                        1.0 / eta[i] as f64
                    };
                    let fr = |c: f64| {
                        use luch_kernels::reference::bsdf::fresnel_dielectric_ref;
                        let f = fresnel_dielectric_ref(c.abs(), e_side);
                        if refl {
                            f
                        } else {
                            1.0 - f
                        }
                    };
                    let dc = 8.0 * U + dh;
                    (fr(c.abs() + dc) - fr((c.abs() - dc).max(0.0))).abs() / fr(c.abs()).max(1e-300)
                })
                .fold(0.0, f64::max);
            let bound = 1e-5 + 2.0 * (sens + fsens);
            worst_ratio = worst_ratio.max(rk / bound);
            if fsens < 1e-4 && sens < 1e-4 {
                worst_plain = worst_plain.max(rk);
            }
            assert!(
                rk <= bound,
                "kernel reciprocity {x} vs {y}: {:?} η {} wo {:?} wi {:?}",
                mr[i],
                eta[i],
                wo[i],
                wi[i]
            );
        }
    }
    println!("roughdielectric reciprocity: {cnt} pairs, max relative difference kernel {worst:.2e} (err/bound {worst_ratio:.3}; {worst_plain:.2e} where both sensitivities < 1e-4), twin {worst_t:.2e}");
}

/// Relative error budget of `roughdielectric_eval` at (wo, wi) against the twin: the kernel's
/// h is off by ≲ 8u·(1 + η_r)/|wo + η_r wi| per component, which moves D and F (or 1 − F)
/// (their relative sensitivities by differences of the twin: steep lobes, the critical
/// angle); den = wo·h + η_r wi·h (= |wo + η_r wi| exactly) sums opposite signs, losing
/// 4u·(|wo·h| + η_r|wi·h|)/|hs| relative, twice (squared); G1's bounds; ~30 roundings.
fn dielectric_bound(m: &MicrofacetRef, eta: f64, a: [f64; 3], b: [f64; 3], extra: bool) -> f64 {
    use luch_kernels::reference::bsdf::fresnel_dielectric_ref;
    let refl = a[2] * b[2] > 0.0;
    let e_r = if a[2] > 0.0 { eta } else { 1.0 / eta };
    let k_r = if refl { 1.0 } else { e_r };
    let hs: [f64; 3] = core::array::from_fn(|j| a[j] + k_r * b[j]);
    let hl = dot(hs, hs).sqrt();
    let h = hs.map(|x| x / hl * hs[2].signum());
    let oh = dot(a, h);
    // `extra`: h is a sampler's m, and (wo, wi) its reflection/refraction rounded: the half
    // vector of the rounded pair is ≲ 16u/|wo·m| further off.
    let dh = 8.0 * U * (1.0 + k_r) / hl + if extra { 16.0 * U / oh.abs() } else { 0.0 };
    let dd = m.d(h);
    let sens = h_spread(&|h| m.d(h), h, dh) / dd;
    let ih = dot(b, h);
    let e_side = if oh >= 0.0 { eta } else { 1.0 / eta };
    let fr = |c: f64| {
        let f = fresnel_dielectric_ref(c.abs(), e_side);
        if refl {
            f
        } else {
            1.0 - f
        }
    };
    let dc = 8.0 * U + dh;
    let fsens = (fr(oh.abs() + dc) - fr((oh.abs() - dc).max(0.0))).abs() / fr(oh).max(1e-300);
    let den = if refl {
        0.0
    } else {
        8.0 * U * (oh.abs() + k_r * ih.abs()) / hl
    };
    let g1o = m.smith_g1(a, h);
    let g1i = m.smith_g1(b, h);
    let ag = |v: [f64; 3]| [v[0], v[1], v[2].abs()];
    let gb = g1_bound(m, ag(a), g1o) / g1o.max(1e-300) + g1_bound(m, ag(b), g1i) / g1i.max(1e-300);
    gamma(30.0) + sens + fsens + den + 2.0 * gb + d_bound(m, h, dd) / dd.max(1e-300)
}

/// Values below this are compared absolutely: deep in Beckmann's tails (exp(−E), E ≳ 60) the
/// relative bound E·γ(5) is itself meaningless and f·cos ≲ 1e-20 carries no energy.
const FLOOR: f64 = 1e-20;

#[test]
fn roughdielectric_matches_reference() {
    let mut g = SplitMix(304);
    let (mut wf, mut wp, mut ww) = (Worst::default(), Worst::default(), Worst::default());
    let (mut skipped, mut ill, mut samples, mut refracted) = (0usize, 0usize, 0usize, 0usize);
    for _ in 0..200_000 / LANES {
        let (mf, mr) = random_mf(&mut g);
        let eta: Vec<f32> = (0..LANES)
            .map(|_| match g.next() % 6 {
                0 => 1.0,
                1 | 2 => g.range(0.4, 0.95) as f32,
                _ => g.range(1.05, 2.5) as f32,
            })
            .collect();
        let sr: Vec<[f32; 3]> = (0..LANES).map(|_| [g.f() as f32, 1.0, 0.5]).collect();
        let st: Vec<[f32; 3]> = (0..LANES).map(|_| [1.0, g.f() as f32, 0.25]).collect();
        let d = Dielectric {
            eta: vf(&eta),
            specular_r: v3(&sr),
            specular_t: v3(&st),
        };
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let wi: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let u: Vec<[f32; 3]> = (0..LANES).map(|_| [g.u24(), g.u24(), g.u24()]).collect();
        let (fk, pk) = roughdielectric_eval(&d, &mf, &v3(&wo), &v3(&wi));
        let s = roughdielectric_sample(
            &d,
            &mf,
            &v3(&wo),
            Vf::new(core::array::from_fn(|i| u[i][0])),
            Vf::new(core::array::from_fn(|i| u[i][1])),
            Vf::new(core::array::from_fn(|i| u[i][2])),
        );
        for i in 0..LANES {
            let (m, wo64, wi64) = (&mr[i], d3(wo[i]), d3(wi[i]));
            let dr = DielectricRef {
                eta: eta[i] as f64,
                specular_r: d3(sr[i]),
                specular_t: d3(st[i]),
            };
            let ctx = || format!("{m:?} η {} wo {:?} wi {:?}", eta[i], wo[i], wi[i]);
            let (fr, pr) = roughdielectric_eval_ref(&dr, m, wo64, wi64);
            if pr == 0.0 || fr[0] == 0.0 {
                // Zero in the twin: the kernel is zero too unless a side filter or D's cut-off
                // is at its boundary (counted).
                if lane(pk, i) != 0.0 {
                    skipped += 1;
                }
            } else {
                let rel = dielectric_bound(m, eta[i] as f64, wo64, wi64, false);
                if rel.is_nan() || rel > 0.1 {
                    ill += 1;
                } else {
                    let fk3 = get(&fk, i);
                    for j in 0..3 {
                        wf.check((fk3[j] - fr[j]).abs(), rel * fr[j] + FLOOR, &ctx);
                    }
                    wp.check((lane(pk, i) as f64 - pr).abs(), rel * pr + FLOOR, &ctx);
                }
            }
            // The sample, against the twin's eval/pdf at the kernel's own wi.
            if lane_true(s.valid, i) {
                let wik = get(&s.wi, i);
                let tr = lane_true(s.transmitted, i);
                assert_eq!(tr, wik[2] * wo64[2] < 0.0, "{}", ctx());
                let e_rel = if wo64[2] > 0.0 { eta[i] } else { 1.0 / eta[i] };
                assert_eq!(lane(s.eta, i), if tr { e_rel } else { 1.0 }, "{}", ctx());
                if eta[i] == 1.0 && tr {
                    // Index matched: refraction is the straight pass wi = −wo, the generalised
                    // half vector is undefined (wo + wi = 0) and the pdf is that of a delta
                    // (infinite or huge): nothing for eval to compare against.
                    let e = (0..3).map(|k| (wik[k] + wo64[k]).abs()).fold(0.0, f64::max);
                    assert!(e <= 8.0 * U, "{}: η = 1 refraction {wik:?}", ctx());
                    continue;
                }
                let (_, pq) = roughdielectric_eval_ref(&dr, m, wo64, wik);
                let rel = dielectric_bound(m, eta[i] as f64, wo64, wik, true);
                if pq == 0.0 {
                    skipped += 1;
                    continue;
                }
                if rel.is_nan() || rel > 0.1 {
                    ill += 1;
                    continue;
                }
                samples += 1;
                refracted += tr as usize;
                // weight = specular·G1(wi, m)·(1/η_r² on refraction): against the twin's G1 at
                // the pair's half vector (G1 depends on it only through the side test), within
                // G1's bound and 4 roundings.
                let hs: [f64; 3] = core::array::from_fn(|k| {
                    wo64[k] + if tr { e_rel as f64 } else { 1.0 } * wik[k]
                });
                let hl = dot(hs, hs).sqrt();
                let h = hs.map(|x| x / hl * hs[2].signum());
                let g1 = m.smith_g1(wik, h);
                let ag = [wik[0], wik[1], wik[2].abs()];
                let wgt = get(&s.weight, i);
                for j in 0..3 {
                    let spec = if tr {
                        dr.specular_t[j]
                    } else {
                        dr.specular_r[j]
                    };
                    let fac = if tr {
                        1.0 / (e_rel as f64 * e_rel as f64)
                    } else {
                        1.0
                    };
                    let want = spec * g1 * fac;
                    let b = spec * fac * g1_bound(m, ag, g1) + gamma(6.0) * want + 1e-30;
                    ww.check((wgt[j] - want).abs(), b, &ctx);
                }
                wp.check((lane(s.pdf, i) as f64 - pq).abs(), rel * pq + FLOOR, &ctx);
            }
        }
    }
    println!(
        "roughdielectric: {} evals, f err/bound {:.3}, pdf err/bound {:.3}; {samples} samples ({refracted} refracted), weight err/bound {:.3}; skipped: {skipped} at a side/cut-off boundary, {ill} with a relative bound > 0.1 (lobes steeper than h's rounding: α ≲ 1e-3, grazing)",
        wp.n, wf.ratio, wp.ratio, ww.ratio
    );
    assert!(skipped < 200_000 / 200 && ill < 200_000 / 20);
}

/// thindielectric: the reflection frequency is R' = 2R/(1 + R) (binomial, k = 5), each lane
/// against the twin exactly (directions are negations, weights the specular factors).
#[test]
fn thindielectric_matches_reference() {
    let mut g = SplitMix(305);
    let mut boundary = 0usize;
    for eta in [1.5f32, 1.33, 0.7, 1.0] {
        let (mut refl, mut rsum, mut cnt) = (0usize, 0.0, 0usize);
        let d = Dielectric {
            eta: Vf::splat(eta),
            specular_r: V3::splat([0.9, 1.0, 0.5]),
            specular_t: V3::splat([1.0, 0.8, 0.25]),
        };
        let dr = DielectricRef {
            eta: eta as f64,
            specular_r: [0.9f32 as f64, 1.0, 0.5],
            specular_t: [1.0, 0.8f32 as f64, 0.25],
        };
        for _ in 0..200_000 / LANES {
            let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
            let u: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
            let s = thindielectric_sample(&d, &v3(&wo), vf(&u));
            for i in 0..LANES {
                let wo64 = d3(wo[i]);
                let rp = thin_reflectance_ref(wo64[2], eta as f64);
                rsum += rp;
                cnt += 1;
                assert!(lane_true(s.valid, i));
                assert_eq!(lane(s.pdf, i), 0.0);
                assert_eq!(lane(s.eta, i), 1.0);
                let r = lane_true(s.transmitted, i);
                refl += (!r) as usize;
                // R' has the dielectric Fresnel's error (tests/bsdf.rs) plus 3 roundings:
                // decisions within 1e-5 of u may go either way.
                if (u[i] as f64 - rp).abs() <= 1e-5 {
                    boundary += 1;
                    continue;
                }
                let sr = thindielectric_sample_ref(&dr, wo64, u[i] as f64);
                assert_eq!(r, sr.transmitted);
                assert_eq!(get(&s.wi, i), sr.wi);
                assert_eq!(get(&s.weight, i), sr.weight);
            }
        }
        let p = rsum / cnt as f64;
        let f = refl as f64 / cnt as f64;
        let se = (p * (1.0 - p) / cnt as f64).sqrt();
        println!("thindielectric η {eta}: reflected {f:.5}, mean R' {p:.5} ± {se:.1e}");
        assert!((f - p).abs() <= 5.0 * se + 1e-6);
    }
    assert!(boundary < 100);
    // Normal incidence, η = 1.5: R = 0.04, R' = 0.08/1.04.
    assert!((thin_reflectance_ref(1.0, 1.5) - 0.08 / 1.04).abs() < 1e-15);
}

/// `BsdfSample::eta` of the existing kernels (bsdf.rs): η_t/η_i of a refraction, exactly the
/// f32 eta entering and 1/eta leaving (Mitsuba's `bs.eta`), 1 for reflection and for every
/// reflection-only lobe.
#[test]
fn bsdf_sample_eta() {
    use luch_kernels::bsdf::*;
    let mut g = SplitMix(306);
    let one = V3::splat([1.0; 3]);
    for _ in 0..20_000 / LANES {
        let eta: Vec<f32> = (0..LANES).map(|_| g.range(0.5, 2.5) as f32).collect();
        let wo: Vec<[f32; 3]> = (0..LANES).map(|_| g.sphere()).collect();
        let u: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
        let s = dielectric_sample(vf(&eta), &v3(&wo), vf(&u));
        for i in 0..LANES {
            let want = if !lane_true(s.transmitted, i) {
                1.0
            } else if wo[i][2] > 0.0 {
                eta[i]
            } else {
                1.0 / eta[i]
            };
            assert_eq!(lane(s.eta, i), want);
        }
        let w = v3(&wo);
        let (u1, u2) = (vf(&u), vf(&u).mul_add(Vf::splat(0.5), Vf::splat(0.25)));
        for e in [
            lambert_sample(&one, u1, u2).eta,
            phong_sample(&one, &one, Vf::splat(10.0), &w, u1, u1, u2).eta,
            mirror_sample(&one, &w).eta,
            ggx_sample(&one, Vf::splat(0.3), &w, u1, u2).eta,
        ] {
            assert!((0..LANES).all(|i| lane(e, i) == 1.0));
        }
    }
}
