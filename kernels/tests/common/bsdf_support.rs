//! Helpers the BSDF kernel tests share (tests/bsdf.rs, microfacet.rs, plastic.rs): lane
//! packing, directions, adaptive quadrature, the chi-square quantile, batched sampling.
// Each test binary that includes this module uses its own subset.
#![allow(dead_code)]

use super::SplitMix;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{lane, Vf, LANES};

pub const U: f64 = 1.0 / 16_777_216.0;

/// Standard normal upper 1e-4 quantile.
pub const Z_1E4: f64 = 3.719_016;

pub fn d3(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

pub fn dir(c: f64, phi: f64) -> [f64; 3] {
    let s = (1.0 - c * c).max(0.0).sqrt();
    [s * phi.cos(), s * phi.sin(), c]
}

pub fn get(v: &V3, i: usize) -> [f64; 3] {
    [lane(v.x, i), lane(v.y, i), lane(v.z, i)].map(|x| x as f64)
}

pub fn v3(a: &[[f32; 3]]) -> V3 {
    V3::new(
        Vf::new(core::array::from_fn(|i| a[i][0])),
        Vf::new(core::array::from_fn(|i| a[i][1])),
        Vf::new(core::array::from_fn(|i| a[i][2])),
    )
}

pub fn vf(a: &[f32]) -> Vf {
    Vf::new(core::array::from_fn(|i| a[i]))
}

pub fn wo_at(theta_deg: f64) -> [f32; 3] {
    let t = theta_deg.to_radians();
    [
        (t.sin() * 0.6f64.cos()) as f32,
        (t.sin() * 0.6f64.sin()) as f32,
        t.cos() as f32,
    ]
}

pub const NC: usize = 20; // cos θ bins over [−1, 1]
pub const NP: usize = 20; // φ bins over [0, 2π)

/// Upper p-quantile of chi-square with k degrees of freedom by the Wilson–Hilferty
/// approximation ((X/k)^(1/3) ≈ normal, mean 1 − 2/(9k), variance 2/(9k)).
pub fn chi2_quantile(k: f64, z: f64) -> f64 {
    let v = 2.0 / (9.0 * k);
    k * (1.0 - v + z * v.sqrt()).powi(3)
}

pub const N_RANDOM: usize = 200_000;

/// Runs `f` over batches of LANES samples with fresh uniforms, yielding lane k.
pub fn batched<'a, F: FnMut(&[f32], &[f32], &[f32]) -> V3 + 'a>(
    g: &'a mut SplitMix,
    mut f: F,
) -> impl FnMut(usize) -> [f32; 3] + 'a {
    let mut cur: Option<V3> = None;
    move |k| {
        let i = k % LANES;
        if i == 0 || cur.is_none() {
            let u0: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
            let u1: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
            let u2: Vec<f32> = (0..LANES).map(|_| g.u24()).collect();
            cur = Some(f(&u0, &u1, &u2));
        }
        let v = cur.unwrap();
        [lane(v.x, i), lane(v.y, i), lane(v.z, i)]
    }
}

/// ∫ f·cos dω over the upper hemisphere by adaptive quadrature (the albedo for wo).
pub fn albedo_quad(f: &dyn Fn([f64; 3]) -> f64) -> f64 {
    use std::f64::consts::TAU;
    integrate(
        &|c| integrate(&|phi| f(dir(c, phi)), 0.0, TAU, 1e-9, 64),
        0.0,
        1.0,
        1e-9,
        64,
    )
}

/// Adaptive Simpson on [a, b] to absolute tolerance `tol` (Lyness 1969), after `split` equal
/// pieces so that narrow lobes are seen.
pub fn integrate(f: &dyn Fn(f64) -> f64, a: f64, b: f64, tol: f64, split: usize) -> f64 {
    #[allow(clippy::too_many_arguments)] // Simpson's recursion carries its evaluated points.
    fn rec(
        f: &dyn Fn(f64) -> f64,
        a: f64,
        b: f64,
        fa: f64,
        fm: f64,
        fb: f64,
        whole: f64,
        tol: f64,
        depth: u32,
    ) -> f64 {
        let m = 0.5 * (a + b);
        let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
        let (flm, frm) = (f(lm), f(rm));
        let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
        let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
        if depth == 0 || (left + right - whole).abs() <= 15.0 * tol {
            left + right + (left + right - whole) / 15.0
        } else {
            rec(f, a, m, fa, flm, fm, left, tol / 2.0, depth - 1)
                + rec(f, m, b, fm, frm, fb, right, tol / 2.0, depth - 1)
        }
    }
    let h = (b - a) / split as f64;
    (0..split)
        .map(|k| {
            let (x0, x1) = (a + k as f64 * h, a + (k + 1) as f64 * h);
            let (f0, fm, f1) = (f(x0), f(0.5 * (x0 + x1)), f(x1));
            rec(
                f,
                x0,
                x1,
                f0,
                fm,
                f1,
                h / 6.0 * (f0 + 4.0 * fm + f1),
                tol / split as f64,
                18,
            )
        })
        .sum()
}
