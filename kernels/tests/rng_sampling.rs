//! Counter-based RNG and direction sampling against their references, plus statistical tests.
//!
//! Notation: u = 2^-24 (f32 unit roundoff), gamma(n) = n u / (1 - n u) (Higham's bound on n
//! successive roundings). Statistical thresholds are set at p = 1e-6 (one false alarm in a
//! million runs): a failure is a real defect, not bad luck.

use luch_kernels::lanes::V3;
use luch_kernels::reference::rng::{hash_ref, uniform_ref};
use luch_kernels::reference::sampling::{cosine_hemisphere_ref, local_to_world_ref, onb_ref};
use luch_kernels::rng::{
    hash_continue, hash_key, hash_lanes, hash_prefix, hash_prefix_lanes, hash_step,
    hash_step_lanes, uniform, uniform_dim_lanes, uniform_lanes, unit_from_bits, unit_from_bits1,
};
use luch_kernels::sampling::{cosine_hemisphere, local_to_world, onb};
use luch_kernels::simd::{lane, lane_u, Vf, Vu, LANES};

mod common;
use common::{gamma, SplitMix};

const U: f64 = 1.0 / 16_777_216.0;

fn vu(f: impl FnMut(usize) -> u32) -> Vu {
    Vu::new(core::array::from_fn(f))
}

fn vf(f: impl FnMut(usize) -> f32) -> Vf {
    Vf::new(core::array::from_fn(f))
}

/// Upper (z > 0) or lower (z < 0) p-quantile of chi-square with k degrees of freedom, by
/// Wilson-Hilferty: (X/k)^(1/3) is normal with mean 1 - 2/(9k) and variance 2/(9k); accurate
/// to well under 1% at k = 255.
fn chi2_quantile(k: f64, z: f64) -> f64 {
    let v = 2.0 / (9.0 * k);
    k * (1.0 - v + z * v.sqrt()).powi(3)
}

/// Standard normal quantile for a one-sided tail of 1e-6.
const Z_1E6: f64 = 4.753_424;

fn chi_square(counts: &[u64], expected: f64) -> f64 {
    counts
        .iter()
        .map(|&c| (c as f64 - expected).powi(2) / expected)
        .sum()
}

// ---------------------------------------------------------------------------------------------
// RNG

#[test]
fn lanes_scalar_and_reference_hash_agree_bit_for_bit() {
    let mut g = SplitMix(1);
    let mut checked = 0usize;
    // Random keys, plus structured ones: all-zero, all-ones, consecutive counters.
    for round in 0..20_000 {
        let seed = match round {
            0 => 0,
            1 => u32::MAX,
            _ => g.u32(),
        };
        let dim = match round % 3 {
            0 => round as u32 % 8,
            1 => u32::MAX,
            _ => g.u32(),
        };
        let (pixel, sample, bounce) = match round {
            0 => (Vu::splat(0), Vu::splat(0), Vu::splat(0)),
            1 => (
                Vu::splat(u32::MAX),
                Vu::splat(u32::MAX),
                Vu::splat(u32::MAX),
            ),
            r if r % 2 == 0 => (
                vu(|i| (r * LANES + i) as u32),
                vu(|_| r as u32 / 7),
                vu(|i| (i % 4) as u32),
            ),
            _ => (vu(|_| g.u32()), vu(|_| g.u32()), vu(|_| g.u32())),
        };
        let h = hash_lanes(seed, pixel, sample, bounce, dim);
        let f = uniform_lanes(seed, pixel, sample, bounce, dim);
        for i in 0..LANES {
            let (p, s, b) = (lane_u(pixel, i), lane_u(sample, i), lane_u(bounce, i));
            let want = hash_ref(seed, p, s, b, dim);
            assert_eq!(
                lane_u(h, i),
                want,
                "lane {i} of key {seed} {p} {s} {b} {dim}"
            );
            assert_eq!(hash_key(seed, p, s, b, dim), want);
            let uf = uniform_ref(seed, p, s, b, dim);
            assert_eq!(lane(f, i).to_bits(), uf.to_bits());
            assert_eq!(uniform(seed, p, s, b, dim).to_bits(), uf.to_bits());
            checked += 1;
        }
    }
    println!("hash: {checked} keys equal in lanes, scalar and reference (LANES = {LANES})");
    assert!(checked >= 100_000);
}

#[test]
fn split_hash_equals_the_whole_key_hash() {
    // hash_prefix/hash_step/hash_continue (and their lanes) are the chain of hash_key stopped
    // and resumed: they must equal the reference bit for bit on every key, no tolerance.
    let mut g = SplitMix(2);
    let mut checked = 0usize;
    for round in 0..20_000u32 {
        let seed = match round {
            0 => 0,
            1 => u32::MAX,
            _ => g.u32(),
        };
        let (pixel, sample, bounce) = match round {
            0 => (Vu::splat(0), Vu::splat(0), Vu::splat(0)),
            1 => (
                Vu::splat(u32::MAX),
                Vu::splat(u32::MAX),
                Vu::splat(u32::MAX),
            ),
            r if r % 2 == 0 => (
                vu(|i| r * LANES as u32 + i as u32),
                vu(|_| r / 7),
                vu(|i| (i % 4) as u32),
            ),
            _ => (vu(|_| g.u32()), vu(|_| g.u32()), vu(|_| g.u32())),
        };
        let dim = if round % 2 == 0 { round % 8 } else { g.u32() };
        let pre = hash_prefix_lanes(seed, pixel, sample);
        let hb = hash_step_lanes(pre, bounce);
        let h = hash_step_lanes(hb, Vu::splat(dim));
        let f = uniform_dim_lanes(hb, dim);
        let whole = uniform_lanes(seed, pixel, sample, bounce, dim);
        for i in 0..LANES {
            let (p, s, b) = (lane_u(pixel, i), lane_u(sample, i), lane_u(bounce, i));
            let want = hash_ref(seed, p, s, b, dim);
            assert_eq!(lane_u(h, i), want, "lanes, key {seed} {p} {s} {b} {dim}");
            assert_eq!(lane_u(pre, i), hash_prefix(seed, p, s));
            assert_eq!(hash_continue(hash_prefix(seed, p, s), b, dim), want);
            assert_eq!(hash_step(hash_step(hash_prefix(seed, p, s), b), dim), want);
            assert_eq!(hash_key(seed, p, s, b, dim), want);
            assert_eq!(lane(f, i).to_bits(), lane(whole, i).to_bits());
            assert_eq!(
                lane(f, i).to_bits(),
                uniform_ref(seed, p, s, b, dim).to_bits()
            );
            checked += 1;
        }
    }
    println!("split hash: {checked} keys equal to hash_key and the reference (LANES = {LANES})");
    assert!(checked >= 100_000);
}

#[test]
fn uniform_is_in_unit_interval_and_never_one() {
    // The largest possible value: all 32 bits set.
    let top = 1.0 - 1.0 / 16_777_216.0f32;
    assert_eq!(unit_from_bits1(u32::MAX), top);
    assert!(unit_from_bits1(u32::MAX) < 1.0);
    assert_eq!(unit_from_bits1(0), 0.0);
    // Every 32-bit pattern with the top 24 bits set maps to the same largest value, in lanes too.
    for lo in 0..=255u32 {
        let bits = 0xffff_ff00 | lo;
        assert_eq!(unit_from_bits1(bits), top);
        assert_eq!(lane(unit_from_bits(Vu::splat(bits)), 0), top);
    }
    // Lanes conversion equals scalar on random patterns, and values are multiples of 2^-24.
    let mut g = SplitMix(2);
    for _ in 0..10_000 {
        let bits = vu(|_| g.u32());
        let f = unit_from_bits(bits);
        for i in 0..LANES {
            let x = lane(f, i);
            assert_eq!(x, unit_from_bits1(lane_u(bits, i)));
            assert!((0.0..1.0).contains(&x));
            assert_eq!((x as f64 * 16_777_216.0).fract(), 0.0);
        }
    }
}

/// 2^20 uniforms from one stream (the varying key word given by `key`), binned into 256.
fn stream_chi_square(key: impl Fn(u32) -> (u32, u32, u32, u32)) -> (f64, f32) {
    const N: u32 = 1 << 20;
    let mut counts = [0u64; 256];
    let mut max = 0.0f32;
    for base in (0..N).step_by(LANES) {
        let keys: [(u32, u32, u32, u32); LANES] = core::array::from_fn(|i| key(base + i as u32));
        // The dim word is scalar in the lanes API: streams that vary dim use the scalar path,
        // which the bit-equality test ties to the lanes path.
        if keys.iter().all(|k| k.3 == keys[0].3) {
            let f = uniform_lanes(
                7,
                vu(|i| keys[i].0),
                vu(|i| keys[i].1),
                vu(|i| keys[i].2),
                keys[0].3,
            );
            for i in 0..LANES {
                let x = lane(f, i);
                max = max.max(x);
                counts[(x * 256.0) as usize] += 1;
            }
        } else {
            for k in keys {
                let x = uniform(7, k.0, k.1, k.2, k.3);
                max = max.max(x);
                counts[(x * 256.0) as usize] += 1;
            }
        }
    }
    (chi_square(&counts, N as f64 / 256.0), max)
}

#[test]
fn uniform_passes_chi_square_on_every_key_word() {
    // 255 degrees of freedom; two-sided at p = 1e-6 per tail (too uniform is also a defect).
    let hi = chi2_quantile(255.0, Z_1E6);
    let lo = chi2_quantile(255.0, -Z_1E6);
    type Key = fn(u32) -> (u32, u32, u32, u32);
    let streams: [(&str, Key); 4] = [
        ("pixel", |i| (i, 3, 1, 0)),
        ("sample", |i| (12_345, i, 0, 2)),
        ("bounce", |i| (i >> 6, 5, i & 63, 1)),
        ("dim", |i| (i >> 10, 0, 0, i & 1023)),
    ];
    for (name, key) in streams {
        let (chi2, max) = stream_chi_square(key);
        println!("chi-square over {name}: {chi2:.1} (accept {lo:.1}..{hi:.1}), max {max}");
        assert!(chi2 < hi && chi2 > lo, "{name}: chi-square {chi2}");
        assert!(max < 1.0);
    }
}

/// Pearson correlation of pairs.
fn correlation(pairs: &[(f64, f64)]) -> f64 {
    let n = pairs.len() as f64;
    let (mx, my) = pairs
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x / n, b + y / n));
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for &(x, y) in pairs {
        sxy += (x - mx) * (y - my);
        sxx += (x - mx) * (x - mx);
        syy += (y - my) * (y - my);
    }
    sxy / (sxx * syy).sqrt()
}

#[test]
fn neighbouring_keys_are_uncorrelated() {
    // For independent pairs the sample correlation is ~ N(0, 1/N); two-sided p = 1e-6 is
    // |r| < 4.89 / sqrt(N).
    const N: u32 = 1 << 20;
    let bound = 4.89 / (N as f64).sqrt();
    type Pair = fn(u32) -> ((u32, u32, u32, u32), (u32, u32, u32, u32));
    let cases: [(&str, Pair); 4] = [
        ("dim d / d+1", |i| ((i, 0, 0, 4), (i, 0, 0, 5))),
        ("sample s / s+1", |i| ((99, i, 1, 0), (99, i + 1, 1, 0))),
        ("bounce b / b+1", |i| ((i, 7, 2, 3), (i, 7, 3, 3))),
        ("pixel p / p+1", |i| ((i, 1, 0, 0), (i + 1, 1, 0, 0))),
    ];
    for (name, pair) in cases {
        let pairs: Vec<(f64, f64)> = (0..N)
            .map(|i| {
                let (k0, k1) = pair(i);
                (
                    uniform(11, k0.0, k0.1, k0.2, k0.3) as f64,
                    uniform(11, k1.0, k1.1, k1.2, k1.3) as f64,
                )
            })
            .collect();
        let r = correlation(&pairs);
        println!("correlation {name}: {r:+.2e} (bound {bound:.2e})");
        assert!(r.abs() < bound, "{name}: r = {r}");
    }
}

#[test]
fn one_key_bit_flips_half_the_output_bits() {
    // Ideal: the output difference is uniform, popcount ~ Binomial(32, 1/2), mean 16, variance
    // 8. The mean over N keys has sigma sqrt(8/N); with 160 input bits tested, a family-wise
    // p = 1e-6 needs |z| < 6.1 per bit (two-sided 3.1e-9), so |mean - 16| < 6.1 sqrt(8/N).
    const N: usize = 4096;
    let band = 6.1 * (8.0 / N as f64).sqrt();
    let mut g = SplitMix(3);
    let mut worst = 0.0f64;
    for word in 0..5 {
        for bit in 0..32 {
            let mut flips = 0u64;
            for _ in 0..N {
                let k: [u32; 5] = core::array::from_fn(|_| g.u32());
                let mut k2 = k;
                k2[word] ^= 1 << bit;
                let h = |k: [u32; 5]| hash_key(k[0], k[1], k[2], k[3], k[4]);
                flips += (h(k) ^ h(k2)).count_ones() as u64;
            }
            let mean = flips as f64 / N as f64;
            worst = worst.max((mean - 16.0).abs());
            assert!(
                (mean - 16.0).abs() < band,
                "word {word} bit {bit}: mean {mean} bits flipped"
            );
        }
    }
    println!("avalanche: worst |mean flipped - 16| = {worst:.3} bits (bound {band:.3})");
}

// ---------------------------------------------------------------------------------------------
// sin_cos accuracy (the sampling kernel evaluates it on [-pi/4, pi/4] only)

/// Absolute error bound of `Vf::sin_cos` on [-pi/4, pi/4], against f64 sin/cos of the same f32
/// input. Stated from the measurement below (max seen 7.4e-8 natively, about one f32 ulp of 0.7): the
/// sampling bounds use this figure, and the test pins it so a `wide` change cannot loosen it
/// silently.
const TRIG_ERR: f64 = 1.2e-7;

#[test]
fn wide_sin_cos_is_accurate_on_the_sampling_range() {
    let mut g = SplitMix(4);
    let (mut es, mut ec) = (0.0f64, 0.0f64);
    let n = 1 << 20;
    let quarter = core::f64::consts::FRAC_PI_4;
    for k in 0..n / LANES {
        // Half evenly spaced (endpoints included), half random.
        let x = vf(|i| {
            let j = k * LANES + i;
            if j.is_multiple_of(2) {
                (-quarter + 2.0 * quarter * j as f64 / (n - 2) as f64) as f32
            } else {
                ((g.f() * 2.0 - 1.0) * quarter) as f32
            }
        });
        let (s, c) = x.sin_cos();
        for i in 0..LANES {
            let xi = lane(x, i) as f64;
            es = es.max((lane(s, i) as f64 - xi.sin()).abs());
            ec = ec.max((lane(c, i) as f64 - xi.cos()).abs());
        }
    }
    println!(
        "sin_cos on [-pi/4, pi/4]: max |err| sin {es:.2e}, cos {ec:.2e} (bound {TRIG_ERR:.1e})"
    );
    assert!(es <= TRIG_ERR && ec <= TRIG_ERR);
}

// ---------------------------------------------------------------------------------------------
// Cosine hemisphere

/// Error bound per x or y component (derivation, first order, then rounded up):
///   a = 2u1 - 1 is exact for u1 >= 1/4 (Sterbenz) and within u/2 otherwise; same for b.
///   psi = pi/4 · (num/r): pi/4 in f32 (rel 0.64u), the quotient (u) and the product (u) give
///     |r| |psi| 2.64u <= 2.08u; the input errors give |r| · pi/4 · (u/2 + |num/r| u/2)/|r|
///     <= pi/4 · u = 0.79u.
///   x = r · cos psi: |dr| <= u/2, |r| · (2.08u + 0.79u) via the slope |d cos/d psi| <= 1,
///     the sin_cos error TRIG_ERR, and the final product u.
/// Sum: 4.37u + TRIG_ERR, taken as 4.5u + TRIG_ERR; plus 1e-15 for the f64 reference.
fn xy_bound() -> f64 {
    4.5 * U + TRIG_ERR + 1e-15
}

/// z = sqrt(m (2 - m)) with m exact: (2 - m) and the product round once each (gamma(2)),
/// the sqrt halves that and rounds once: relative gamma(2)/2 + u <= gamma(2).
fn z_bound(z: f64) -> f64 {
    gamma(2.0) * z + 1e-15
}

fn hemisphere_case(u1: Vf, u2: Vf, worst: &mut [f64; 4]) {
    let (w, pdf) = cosine_hemisphere(u1, u2);
    for i in 0..LANES {
        let (ra, rpdf) = cosine_hemisphere_ref(lane(u1, i), lane(u2, i));
        let k = [lane(w.x, i), lane(w.y, i), lane(w.z, i)].map(|x| x as f64);
        let ex = (k[0] - ra[0]).abs().max((k[1] - ra[1]).abs());
        let ez = (k[2] - ra[2]).abs();
        let ctx = format!("u = ({}, {})", lane(u1, i), lane(u2, i));
        assert!(ex <= xy_bound(), "{ctx}: x/y error {ex:e}");
        assert!(ez <= z_bound(ra[2]), "{ctx}: z error {ez:e}");
        assert!(k[2] >= 0.0 && k[2] <= 1.0, "{ctx}: z = {}", k[2]);
        // |w| - 1 <= |w - w_ref| (w_ref is a unit vector to f64 precision).
        let len = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
        let len_bound = (2.0 * xy_bound().powi(2) + z_bound(1.0).powi(2)).sqrt() + 1e-15;
        assert!((len - 1.0).abs() <= len_bound, "{ctx}: |w| = {len}");
        // pdf = z · (1/pi) in f32: z's error, 1/pi's (u) and the product's (u).
        let p = lane(pdf, i) as f64;
        assert_eq!(lane(pdf, i), lane(w.z, i) * core::f32::consts::FRAC_1_PI);
        let ep = (p - rpdf).abs();
        assert!(ep <= (z_bound(ra[2]) + gamma(2.0) * ra[2]) / core::f64::consts::PI);
        let rel_z = if ra[2] > 0.0 { ez / ra[2] } else { 0.0 };
        for (wst, e) in worst.iter_mut().zip([ex, rel_z, (len - 1.0).abs(), ep]) {
            *wst = wst.max(e);
        }
    }
}

#[test]
fn cosine_hemisphere_matches_reference() {
    let mut worst = [0.0f64; 4];
    let mut n = 0usize;
    // 24-bit uniforms from the project's own RNG (what the renderer feeds it).
    for k in 0..(1 << 18) / LANES as u32 {
        let pixel = vu(|i| k * LANES as u32 + i as u32);
        let u1 = uniform_lanes(5, pixel, Vu::splat(0), Vu::splat(0), 0);
        let u2 = uniform_lanes(5, pixel, Vu::splat(0), Vu::splat(0), 1);
        hemisphere_case(u1, u2, &mut worst);
        n += LANES;
    }
    // Arbitrary f32 (not on the 2^-24 grid: 2u - 1 rounds below 1/4).
    let mut g = SplitMix(6);
    for _ in 0..(1 << 16) / LANES {
        let u1 = vf(|_| g.f() as f32 * 0.999_999);
        let u2 = vf(|_| g.f() as f32 * 0.999_999);
        hemisphere_case(u1, u2, &mut worst);
        n += LANES;
    }
    // Adversarial: centre, edges, corners, diagonals (wedge boundaries), tiny and near-1 values.
    let top = 1.0 - 1.0 / 16_777_216.0f32;
    let special = [
        0.0,
        1e-30,
        1e-8,
        0.125,
        0.25,
        0.25 + 1e-7,
        0.5 - 1e-7,
        0.5,
        0.5 + 6e-8,
        0.75,
        0.9,
        top,
    ];
    for &x in &special {
        for &y in &special {
            hemisphere_case(Vf::splat(x), Vf::splat(y), &mut worst);
            hemisphere_case(Vf::splat(x), Vf::splat(1.0 - x), &mut worst);
            n += 2 * LANES;
        }
    }
    println!(
        "cosine_hemisphere over {n} samples: max |dx|,|dy| {:.2e} (bound {:.2e}), max rel dz \
         {:.2e} (bound {:.2e}), max ||w|-1| {:.2e}, max |dpdf| {:.2e}",
        worst[0],
        xy_bound(),
        worst[1],
        gamma(2.0),
        worst[2],
        worst[3]
    );
    assert!(n >= 100_000);
}

#[test]
fn cosine_hemisphere_distribution_passes_chi_square() {
    // For pdf cos(theta)/pi, cos²(theta) = z² is uniform on [0, 1] and phi is uniform and
    // independent, so a 16 × 16 grid in (z², phi) has 256 cells of probability 1/256 each.
    const N: u32 = 1 << 20;
    let mut counts = [0u64; 256];
    let mut min_pdf_ratio = f64::INFINITY;
    let mut max_pdf_ratio = 0.0f64;
    for k in 0..N / LANES as u32 {
        let pixel = vu(|i| k * LANES as u32 + i as u32);
        let u1 = uniform_lanes(9, pixel, Vu::splat(3), Vu::splat(1), 0);
        let u2 = uniform_lanes(9, pixel, Vu::splat(3), Vu::splat(1), 1);
        let (w, pdf) = cosine_hemisphere(u1, u2);
        for i in 0..LANES {
            let (x, y, z) = (
                lane(w.x, i) as f64,
                lane(w.y, i) as f64,
                lane(w.z, i) as f64,
            );
            let iz = ((z * z * 16.0) as usize).min(15);
            let phi = y.atan2(x) + core::f64::consts::PI;
            let ip = ((phi / core::f64::consts::TAU * 16.0) as usize).min(15);
            counts[iz * 16 + ip] += 1;
            if z > 1e-3 {
                let ratio = lane(pdf, i) as f64 * core::f64::consts::PI / z;
                min_pdf_ratio = min_pdf_ratio.min(ratio);
                max_pdf_ratio = max_pdf_ratio.max(ratio);
            }
        }
    }
    let chi2 = chi_square(&counts, N as f64 / 256.0);
    let (lo, hi) = (chi2_quantile(255.0, -Z_1E6), chi2_quantile(255.0, Z_1E6));
    println!("hemisphere chi-square 16x16 (z², phi): {chi2:.1} (accept {lo:.1}..{hi:.1})");
    assert!(chi2 > lo && chi2 < hi, "chi-square {chi2}");
    // pdf · pi / z is 1 up to the two f32 roundings of z · (1/pi) (gamma(2)).
    assert!((min_pdf_ratio - 1.0).abs() <= gamma(2.0) && (max_pdf_ratio - 1.0).abs() <= gamma(2.0));
}

// ---------------------------------------------------------------------------------------------
// Orthonormal basis

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Per-component error bound of the f32 basis against the same formula in f64 on the same
/// (f32) normal. a = -1/(sign + z): the sum never cancels (|sign + z| = 1 + |z|), so a carries
/// gamma(2). t.x = 1 + sign x² a: x², the product with a and a's own error give gamma(4) on a
/// term of size x²/(1 + |z|) <= 1, and the final sum u on a result <= 1: gamma(5). b = x y a
/// likewise gamma(4) on |xy|/(1 + |z|) <= 1/2. t.z = -sign x and b.z = -y are exact.
/// So every component is within gamma(5) (+1e-15 for the f64 formula's own roundings).
fn onb_component_bound() -> f64 {
    gamma(5.0) + 1e-15
}

fn to_v3(v: [[f32; 3]; LANES]) -> V3 {
    V3::new(vf(|i| v[i][0]), vf(|i| v[i][1]), vf(|i| v[i][2]))
}

fn from_v3(v: &V3, i: usize) -> [f64; 3] {
    [lane(v.x, i), lane(v.y, i), lane(v.z, i)].map(|x| x as f64)
}

/// Checks a batch of normals; returns the worst (component error, orthonormality defect).
fn onb_case(normals: [[f32; 3]; LANES], g: &mut SplitMix) -> (f64, f64) {
    let n = to_v3(normals);
    let (t, b) = onb(&n);
    // A random local direction to check local_to_world too.
    let l = to_v3(core::array::from_fn(|_| {
        let v = [g.f() - 0.5, g.f() - 0.5, g.f()];
        let s = norm(v);
        v.map(|x| (x / s) as f32)
    }));
    let w = local_to_world(&l, &t, &b, &n);
    let (mut worst_c, mut worst_o) = (0.0f64, 0.0f64);
    let cb = onb_component_bound();
    // |v_kernel - v_ref| <= sqrt(2) cb: two of the three components carry error.
    let vb = 2f64.sqrt() * cb;
    for (i, &ni) in normals.iter().enumerate() {
        let nf = ni.map(|x| x as f64);
        let (tr, br) = onb_ref(nf);
        let (tk, bk) = (from_v3(&t, i), from_v3(&b, i));
        for c in 0..3 {
            let e = (tk[c] - tr[c]).abs().max((bk[c] - br[c]).abs());
            worst_c = worst_c.max(e);
            assert!(e <= cb, "n = {ni:?}: component {c} error {e:e}");
        }
        // The exact formula is orthonormal only for |n| = 1; the f32 normal is not quite unit,
        // so each defect is bounded by the reference's own defect plus the propagated error.
        let checks = [
            ("|t|", norm(tk) - 1.0, norm(tr) - 1.0, vb),
            ("|b|", norm(bk) - 1.0, norm(br) - 1.0, vb),
            ("t.n", dot(tk, nf), dot(tr, nf), vb * norm(nf)),
            ("b.n", dot(bk, nf), dot(br, nf), vb * norm(nf)),
            (
                "t.b",
                dot(tk, bk),
                dot(tr, br),
                vb * (norm(tr) + norm(br) + vb),
            ),
            (
                "t x b - n",
                norm(sub(cross(tk, bk), nf)),
                norm(sub(cross(tr, br), nf)),
                vb * (norm(tr) + norm(br) + vb),
            ),
        ];
        for (name, got, ref_defect, prop) in checks {
            worst_o = worst_o.max(got.abs());
            assert!(
                got.abs() <= ref_defect.abs() + prop + 1e-15,
                "n = {ni:?}: {name} = {got:e} (reference {ref_defect:e})"
            );
            // A well-rounded unit normal (| |n| - 1 | <= 2u) gives an orthonormal basis to
            // better than 1e-6 (prop ~ 4e-7, the reference defect ~ 3|n|² - 1| ~ 4e-7).
            if (norm(nf) - 1.0).abs() <= 2.0 * U {
                assert!(got.abs() < 1e-6, "n = {ni:?}: {name} = {got:e}");
            }
        }
        // local_to_world: each component is a 3-term dot product (gamma(3) on sum |terms|).
        let lf = from_v3(&l, i);
        let wr = local_to_world_ref(lf, tk, bk, nf);
        let wk = from_v3(&w, i);
        for c in 0..3 {
            let mag = (lf[0] * tk[c]).abs() + (lf[1] * bk[c]).abs() + (lf[2] * nf[c]).abs();
            assert!((wk[c] - wr[c]).abs() <= gamma(3.0) * mag + 1e-15);
        }
    }
    (worst_c, worst_o)
}

#[test]
fn onb_is_orthonormal_everywhere() {
    let mut g = SplitMix(8);
    let (mut wc, mut wo) = (0.0f64, 0.0f64);
    let mut count = 0usize;
    let unit = |v: [f64; 3]| {
        let s = norm(v);
        v.map(|x| (x / s) as f32)
    };
    // Random unit normals (f64-normalised, then rounded to f32).
    for _ in 0..(1 << 17) / LANES {
        let ns = core::array::from_fn(|_| {
            unit([g.f() * 2.0 - 1.0, g.f() * 2.0 - 1.0, g.f() * 2.0 - 1.0])
        });
        let (c, o) = onb_case(ns, &mut g);
        (wc, wo) = (wc.max(c), wo.max(o));
        count += LANES;
    }
    // Poles, signed zeros, near-poles (1 - z down to 2^-24), the equator, the axes.
    let mut special: Vec<[f32; 3]> = vec![
        [0.0, 0.0, 1.0],
        [0.0, 0.0, -1.0],
        [-0.0, -0.0, -1.0],
        [-0.0, 0.0, -1.0],
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [0.0, -1.0, 0.0],
        [0.0, 1.0, -0.0],
        [1e-20, 0.0, -1.0],
        [0.0, 1e-20, 1.0],
    ];
    for k in 1..=24 {
        let dz = 2f64.powi(-k);
        for &sz in &[1.0, -1.0] {
            for &ang in &[0.0, 0.7, 2.5, 4.0] {
                let z = sz * (1.0 - dz);
                let rho = (1.0 - z * z).sqrt();
                special.push(unit([rho * f64::cos(ang), rho * f64::sin(ang), z]));
            }
        }
        // Just off the equator on both sides.
        special.push(unit([0.6, 0.8, dz * 1e-3]));
        special.push(unit([0.6, -0.8, -dz * 1e-3]));
    }
    for chunk in special.chunks(LANES) {
        let ns = core::array::from_fn(|i| chunk[i % chunk.len()]);
        let (c, o) = onb_case(ns, &mut g);
        (wc, wo) = (wc.max(c), wo.max(o));
        count += LANES;
    }
    println!(
        "onb over {count} normals: max component error {wc:.2e} (bound {:.2e}), max \
         orthonormality defect {wo:.2e}",
        onb_component_bound()
    );
    // Exact cases: the basis of ±z is the exact axes.
    let (t, b) = onb(&V3::splat([0.0, 0.0, 1.0]));
    assert_eq!((lane(t.x, 0), lane(t.y, 0), lane(t.z, 0)), (1.0, 0.0, 0.0));
    assert_eq!((lane(b.x, 0), lane(b.y, 0), lane(b.z, 0)), (0.0, 1.0, 0.0));
    let (t, b) = onb(&V3::splat([0.0, 0.0, -1.0]));
    assert_eq!((lane(t.x, 0), lane(t.y, 0), lane(t.z, 0)), (1.0, 0.0, 0.0));
    assert_eq!((lane(b.x, 0), lane(b.y, 0), lane(b.z, 0)), (0.0, -1.0, 0.0));
}
