//! Issue 7, item 7: the smooth dielectric's hard cases (`bsdf::fresnel_dielectric`,
//! `bsdf::dielectric_sample`), each counted against its exact expected result:
//! the critical angle (the TIR rule: TIR iff the computed g² = η_t² − η_i² sin²θi ≤ 0, R = 1;
//! no NaN either side), IOR 1 (the refracted ray is the incident one bit for bit, R = 0),
//! leaving a glass sphere beyond the critical angle (TIR, R = 1, reflected, weight 1),
//! R + T = 1 with T from the transmission amplitudes (f64), and normal incidence
//! R = ((η − 1)/(η + 1))².

use crate::common::*;
use luch_kernels::bsdf::{dielectric_sample, fresnel_dielectric};
use luch_kernels::lanes::V3;
use luch_kernels::reference::bsdf::{fresnel_dielectric_ref, fresnel_transmittance_ref};
use luch_kernels::simd::{lane, lane_true, Vf, LANES};

fn vf(f: impl FnMut(usize) -> f32) -> Vf {
    Vf::new(core::array::from_fn(f))
}

fn row(case: &str, n: usize, fails: usize, err: f64) {
    println!("dielectric | {case} | {n} | {fails} | {err:.2e}");
}

/// Exact sign of g² = 1 − η² + (η c)² (leaving a medium of index η into index 1) for f32
/// η ∈ [1, 2) and c ∈ [0.5, 1), in integers: η = E·2^-23, c = C·2^-24.
fn exact_g2_sign(eta: f32, c: f32) -> i32 {
    let e = (eta as f64 * 8_388_608.0) as i128;
    let cc = (c as f64 * 16_777_216.0) as i128;
    // g²·2^94 = 2^94 − E²·2^48 + E²·C².
    let v = (1i128 << 94) - e * e * (1i128 << 48) + e * e * cc * cc;
    v.signum() as i32
}

#[test]
fn critical_angle() {
    let mut g = SplitMix(71);
    let (mut n, mut fails, mut disagree) = (0usize, 0usize, 0usize);
    let mut worst: f64 = 0.0;
    for _ in 0..2000 / LANES + 1 {
        let eta: [f32; LANES] = core::array::from_fn(|_| g.range(1.16, 1.99) as f32);
        // The f32 cosines nearest the critical cos θc = sqrt(1 − 1/η²), ±3 ulps.
        for d in -3i32..=3 {
            let c: [f32; LANES] = core::array::from_fn(|i| {
                let e = eta[i] as f64;
                let cc = ((1.0 - 1.0 / (e * e)).sqrt()) as f32;
                f32::from_bits((cc.to_bits() as i32 + d) as u32)
            });
            let s: [f32; LANES] =
                core::array::from_fn(|i| (1.0 - (c[i] as f64).powi(2)).sqrt() as f32);
            // From inside (wo.z < 0), η_rel = 1/η.
            let wo = V3::new(vf(|i| s[i]), Vf::splat(0.0), vf(|i| -c[i]));
            let u = Vf::splat(0.999_999_9);
            let smp = dielectric_sample(vf(|i| eta[i]), &wo, u);
            let r = fresnel_dielectric(vf(|i| c[i]), vf(|i| 1.0 / eta[i]));
            for i in 0..LANES {
                n += 1;
                let tir = !lane_true(smp.transmitted, i);
                let w = [lane(smp.wi.x, i), lane(smp.wi.y, i), lane(smp.wi.z, i)];
                let ok_nan = w.iter().all(|x| x.is_finite()) && lane(r, i).is_finite();
                // The rule: TIR ⇒ reflected, weight 1; else refracted out (wi.z > 0 side
                // change: wi.z >= 0), unit length within a few ulps, R < 1.
                let ok = if tir {
                    lane(smp.weight.x, i) == 1.0 && w == [-s[i], 0.0, -c[i]]
                } else {
                    let l = len(f64v(w));
                    worst = worst.max((l - 1.0).abs());
                    w[2] >= 0.0
                        && (l - 1.0).abs() < 1e-3
                        && lane(smp.weight.x, i) == eta[i] * eta[i]
                };
                if !(ok && ok_nan && lane_true(smp.valid, i)) {
                    fails += 1;
                }
                // The exact decision (integers), counted where the f32 rule differs. It may
                // differ only inside the rounding band of g² = fl(fl(ηc)² + fl((1 − η)(1 + η))):
                // fl(ηc), fl(1 + η) and the product round once each, 1 − η is exact (Sterbenz)
                // and the sum rounds once; with FMA fl(ηc)² is not rounded (γ(3) per term),
                // without it (x86-64 baseline: wide's mul_add is a·b + c) once more, so
                // ε = γ(4)·(|1 − η²| + (η c)²) bounds both builds (as kernels/tests/bsdf.rs
                // fresnel_bound). At the critical angle (η²c² = η² − 1, dg²/dc = 2η²c) the band
                // is ±4c ulps of c (c ∈ [0.5, 0.87): 2 to 3.5 ulps), so most of these inputs lie
                // in it and the count differs by build (FMA or not): outside it, a failure.
                let ex = exact_g2_sign(eta[i], c[i]);
                if (ex <= 0) != tir {
                    disagree += 1;
                    let (e, cc) = (eta[i] as f64, c[i] as f64);
                    let g2 = 1.0 - e * e + e * e * cc * cc;
                    let eps = gamma(4.0) * ((1.0 - e * e).abs() + e * e * cc * cc);
                    if g2.abs() > eps {
                        fails += 1;
                    }
                }
            }
        }
    }
    row(
        "critical angle ±3 ulp (TIR iff fl(g²) ≤ 0; no NaN)",
        n,
        fails,
        worst,
    );
    println!(
        "dielectric | critical angle: f32 rule vs exact integer decision, disagreements (all \
         inside the g² rounding band) | {n} | {disagree} | -"
    );
    assert_eq!(fails, 0);
}

#[test]
fn ior_one_passes_straight() {
    let mut g = SplitMix(72);
    let (mut n, mut fails) = (0usize, 0usize);
    for _ in 0..100_000 / LANES {
        let w: Vec<[f32; 3]> = (0..LANES)
            .map(|_| {
                let mut v = f32v(g.unit());
                if v[2].abs() < 1e-6 {
                    v[2] = 0.5;
                }
                v
            })
            .collect();
        let wo = V3::new(vf(|i| w[i][0]), vf(|i| w[i][1]), vf(|i| w[i][2]));
        let s = dielectric_sample(Vf::splat(1.0), &wo, vf(|_| g.f() as f32));
        let r = fresnel_dielectric(vf(|i| w[i][2].abs()), Vf::splat(1.0));
        for (i, wv) in w.iter().enumerate() {
            n += 1;
            let wi = [lane(s.wi.x, i), lane(s.wi.y, i), lane(s.wi.z, i)];
            let want = wv.map(|x| -x);
            if lane(r, i) != 0.0
                || wi != want
                || !lane_true(s.transmitted, i)
                || lane(s.weight.x, i) != 1.0
            {
                fails += 1;
            }
        }
    }
    row(
        "IOR 1: wi = −wo bit for bit, R = 0, weight 1",
        n,
        fails,
        0.0,
    );
    assert_eq!(fails, 0);
}

#[test]
fn leaving_a_glass_sphere_beyond_critical() {
    // Rays from inside a unit glass sphere (η = 1.5) to its surface; the local frame's +z is
    // the outward normal n, so wo = −d has wo.z = −(d·n) < 0 (inside). sin θ > 1/η by more
    // than 1e-6 must give TIR: R = 1, reflected, weight 1.
    let mut g = SplitMix(73);
    let eta = 1.5f64;
    let (mut n, mut fails) = (0usize, 0usize);
    while n < 100_000 {
        let p = g.unit(); // hit point = normal
        let d = norm(sub(p, g.ball()));
        let c = dot(d, p);
        if c <= 0.0 {
            continue;
        }
        let sin = (1.0 - c * c).sqrt();
        if sin <= 1.0 / eta + 1e-6 {
            continue;
        }
        // Local frame: (t, b, n); wo = −d in it.
        let t = norm(cross(
            if p[0].abs() < 0.9 {
                [1.0, 0.0, 0.0]
            } else {
                [0.0, 1.0, 0.0]
            },
            p,
        ));
        let b = cross(p, t);
        let wl = f32v([-dot(d, t), -dot(d, b), -c]);
        let wo = V3::splat(wl);
        let s = dielectric_sample(Vf::splat(eta as f32), &wo, Vf::splat(0.999_999_9));
        let r = fresnel_dielectric(Vf::splat(wl[2].abs()), Vf::splat((1.0 / eta) as f32));
        {
            let i = 0;
            n += 1;
            let wi = [lane(s.wi.x, i), lane(s.wi.y, i), lane(s.wi.z, i)];
            if lane(r, i) != 1.0
                || lane_true(s.transmitted, i)
                || wi != [-wl[0], -wl[1], wl[2]]
                || lane(s.weight.x, i) != 1.0
            {
                fails += 1;
            }
        }
    }
    row(
        "inside sphere η 1.5 beyond critical: TIR, R = 1",
        n,
        fails,
        0.0,
    );
    assert_eq!(fails, 0);
}

#[test]
fn reflectance_plus_transmittance_is_one() {
    let mut g = SplitMix(74);
    let (mut n, mut fails) = (0usize, 0usize);
    let (mut worst_k, mut worst_r): (f64, f64) = (0.0, 0.0);
    for _ in 0..(200_000 / LANES) {
        let c: [f32; LANES] = core::array::from_fn(|_| g.f() as f32);
        let e: [f32; LANES] = core::array::from_fn(|_| g.log(-0.5, 0.5) as f32);
        let r = fresnel_dielectric(vf(|i| c[i]), vf(|i| e[i]));
        for i in 0..LANES {
            n += 1;
            let (ci, ei) = (c[i] as f64, e[i] as f64);
            let t = fresnel_transmittance_ref(ci, ei);
            let rr = fresnel_dielectric_ref(ci, ei);
            worst_r = worst_r.max((rr + t - 1.0).abs());
            let k = (lane(r, i) as f64 + t - 1.0).abs();
            worst_k = worst_k.max(k);
            // Away from the critical angle (where R's condition number is infinite and the
            // kernel's error is O(sqrt(u)), see bsdf.rs), R is good to a few ulps.
            let g2 = ei * ei - 1.0 + ci * ci;
            let bound = if g2.abs() < 1e-3 {
                1e-2
            } else {
                64.0 * U / g2.abs().sqrt() + 64.0 * U
            };
            if k.is_nan() || k > bound {
                fails += 1;
            }
        }
    }
    row(
        "R (kernel) + T (f64 amplitudes) = 1, all angles",
        n,
        fails,
        worst_k,
    );
    row(
        "R + T = 1, both f64 (twin check)",
        n,
        (worst_r > 1e-12) as usize,
        worst_r,
    );
    assert_eq!(fails, 0);
    assert!(worst_r <= 1e-12);
}

#[test]
fn normal_incidence() {
    let mut g = SplitMix(75);
    let (mut n, mut fails) = (0usize, 0usize);
    let mut worst: f64 = 0.0;
    for _ in 0..(100_000 / LANES) {
        let e: [f32; LANES] = core::array::from_fn(|_| g.log(-1.0, 1.0) as f32);
        let r = fresnel_dielectric(Vf::splat(1.0), vf(|i| e[i]));
        for (i, &e32) in e.iter().enumerate() {
            n += 1;
            let ei = e32 as f64;
            let want = ((ei - 1.0) / (ei + 1.0)).powi(2);
            let err = (lane(r, i) as f64 - want).abs();
            worst = worst.max(err);
            // The kernel's g form: g = sqrt(fma(1, 1, (η−1)(η+1))) = η within γ(2) relative
            // (η+1, the product and the fma round; the sqrt halves that and rounds), so
            // rs = (1 − g)/(1 + g) is off by Δ ≤ γ(2)·g/(1 + g) + γ(3)|rs| absolutely (the
            // subtraction cancels near η = 1: R's relative error grows like u/|η − 1|), and
            // R = rs² (rs = rp at normal incidence) by 2|rs|Δ + Δ² + γ(3)·R.
            let rs = want.sqrt();
            let d = gamma(2.0) * ei / (1.0 + ei) + gamma(3.0) * rs;
            if err > 2.0 * rs * d + d * d + gamma(3.0) * want + 1e-30 {
                fails += 1;
            }
        }
    }
    row(
        "normal incidence R = ((η−1)/(η+1))², η in [0.1, 10]",
        n,
        fails,
        worst,
    );
    assert_eq!(fails, 0);
}
