//! The mip-map kernels (`luch_kernels::texture`: `box_taps`, `mip_select`, `cone_lambda`)
//! against their f64 twins (`reference::texture`).

use luch_kernels::reference::texture::{box_weights_ref, cone_lambda_ref, mip_select_ref};
use luch_kernels::simd::{lane, lane_u, Vf, LANES};
use luch_kernels::texture::{box_taps, cone_lambda, mip_select, mip_side};

mod common;
use common::SplitMix;

#[test]
fn box_taps_equal_the_integrated_box_for_every_side_up_to_300() {
    // Weights are num/n with integer overlaps: exact rationals. The twin integrates the box
    // in f64: its end points i·n/m (up to n) round by ½ ulp(n) each, so they agree within
    // 2·n·ε (over a width ≥ 2).
    for n in 1..=300u32 {
        let m = mip_side(n);
        assert_eq!(m, if n == 1 { 1 } else { n / 2 });
        let mut covered = vec![0u64; n as usize];
        for i in 0..m {
            let (j0, num) = box_taps(n, i);
            assert_eq!(num.iter().sum::<u32>(), n, "n {n} i {i}: weights sum to 1");
            let want = box_weights_ref(n as usize, i as usize);
            for (j, w) in want.iter().enumerate() {
                let k = j as i64 - j0 as i64;
                let got = if (0..3).contains(&k) {
                    num[k as usize] as f64 / n as f64
                } else {
                    0.0
                };
                assert!(
                    (got - w).abs() <= 2.0 * n as f64 * f64::EPSILON,
                    "n {n} i {i} j {j}: {got} vs {w}"
                );
                if (0..3).contains(&k) {
                    covered[j] += num[k as usize] as u64;
                }
            }
        }
        // Every input texel is covered exactly once over all outputs (m/… units: m each).
        assert!(covered.iter().all(|&c| c == m as u64), "n {n}: {covered:?}");
    }
}

fn select(l: [f32; LANES], levels: [f32; LANES]) -> [(u32, u32, f32); LANES] {
    let (l0, l1, t) = mip_select(Vf::new(l), Vf::new(levels));
    std::array::from_fn(|i| (lane_u(l0, i), lane_u(l1, i), lane(t, i)))
}

#[test]
fn mip_select_equals_twin_exactly_on_random_and_adversarial_lambda() {
    // Clamp and floor are exact in f32, and λ − ⌊λ⌋ is exact (Sterbenz for λ ≥ 1): so the
    // levels and the weight must equal the f64 twin's bit for bit.
    let mut rng = SplitMix(0x6d19_5e1e);
    let special = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        -0.0,
        0.0,
        1.0,
        0.99999994,
        2.0,
        12.999999,
        13.0,
        1e30,
        -1e30,
        f32::MIN_POSITIVE,
    ];
    for round in 0..5000 {
        let l: [f32; LANES] = std::array::from_fn(|i| {
            if round % 4 == 0 {
                special[(i + round) % special.len()]
            } else {
                rng.range(-4.0, 20.0) as f32
            }
        });
        let levels: [f32; LANES] = std::array::from_fn(|_| (1 + rng.next() % 14) as f32);
        let got = select(l, levels);
        for i in 0..LANES {
            let (a, b, t) = mip_select_ref(l[i] as f64, levels[i] as u32);
            assert_eq!(got[i], (a, b, t as f32), "λ {} levels {}", l[i], levels[i]);
            assert!(got[i].1 < levels[i] as u32);
        }
    }
}

#[test]
fn cone_lambda_matches_twin_within_ln_error() {
    // wide's ln is within 2 ulps; λ = Δ + ln(r)·log2(e) then errs by a few f32 ulps of
    // |Δ| + |log2 r| (inputs are exact f32 in both).
    let mut rng = SplitMix(0xc0de_17a0);
    for _ in 0..20_000 {
        let d: [f32; LANES] = std::array::from_fn(|_| rng.range(-12.0, 12.0) as f32);
        let w: [f32; LANES] = std::array::from_fn(|_| (rng.sign() * rng.log(-8.0, 3.0)) as f32);
        let c: [f32; LANES] = std::array::from_fn(|_| (rng.sign() * rng.log(-4.0, 0.0)) as f32);
        let got = cone_lambda(Vf::new(d), Vf::new(w), Vf::new(c));
        for i in 0..LANES {
            let want = cone_lambda_ref(d[i] as f64, w[i] as f64, c[i] as f64);
            let bound = 4.0 * f32::EPSILON as f64 * (d[i].abs() as f64 + want.abs() + 1.0);
            assert!(
                (lane(got, i) as f64 - want).abs() <= bound,
                "Δ {} w {} cos {}: {} vs {want}",
                d[i],
                w[i],
                c[i],
                lane(got, i)
            );
        }
    }
    // A zero width is the base level, a zero cosine the coarsest, whatever Δ.
    let z = cone_lambda(Vf::splat(3.0), Vf::splat(0.0), Vf::splat(0.5));
    let (l0, _, t) = mip_select(z, Vf::splat(9.0));
    assert_eq!((lane_u(l0, 0), lane(t, 0)), (0, 0.0));
    let g = cone_lambda(Vf::splat(-3.0), Vf::splat(1e-3), Vf::splat(0.0));
    let (l0, l1, t) = mip_select(g, Vf::splat(9.0));
    assert_eq!((lane_u(l0, 0), lane_u(l1, 0), lane(t, 0)), (8, 8, 0.0));
}
