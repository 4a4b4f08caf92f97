//! The Owen-scrambled Sobol sampler (`luch_kernels::sobol`) against its scalar twin
//! (`reference::sobol`), and the properties it is built for: (0, m, 2)-nets for every power of
//! two of samples (unscrambled and scrambled), index shuffles that keep aligned blocks, pairs
//! decorrelated from each other, uniform marginals across pixels.

use luch_kernels::reference::sobol::{
    laine_karras_ref, nested_scramble_ref, reverse_ref, sobol1_columns_ref, sobol_1d_ref,
    sobol_pair_ref, sobol_ref,
};
use luch_kernels::rng::unit_from_bits1;
use luch_kernels::simd::{lane, lane_u, Vu, LANES};
use luch_kernels::sobol::{
    dim_key_lanes, laine_karras_lanes, nested_scramble_lanes, pixel_key, pixel_key_lanes,
    reverse_bits_lanes, sobol0_lanes, sobol1_lanes, sobol_1d_bits_lanes, sobol_pair_bits_lanes,
    VertexDims,
};

mod common;
use common::SplitMix;

fn vu(f: impl FnMut(usize) -> u32) -> Vu {
    Vu::new(core::array::from_fn(f))
}

/// Random words, and the adversarial ones: 0, all ones, single bits, consecutive counters.
fn word(g: &mut SplitMix, round: usize, lane: usize) -> u32 {
    match round % 8 {
        0 => 0,
        1 => u32::MAX,
        2 => 1u32 << ((round / 8 + lane) % 32),
        3 => (round * LANES + lane) as u32,
        4 => u32::MAX - lane as u32,
        _ => g.u32(),
    }
}

#[test]
fn sobol_dimension_1_has_the_published_direction_numbers() {
    // m_k = 1, 3, 5, 15, 17, 51, 85, 255 (Sobol 1967; Joe & Kuo's dimension 2).
    let cols = sobol1_columns_ref();
    let m = [1u32, 3, 5, 15, 17, 51, 85, 255];
    for (k, &mk) in m.iter().enumerate() {
        assert_eq!(cols[k], mk << (31 - k), "column {k}");
    }
}

#[test]
fn lanes_and_reference_agree_bit_for_bit() {
    let mut g = SplitMix(15);
    for round in 0..4000 {
        let seed = word(&mut g, round, 0);
        let pixel = vu(|l| word(&mut g, round + 1, l));
        let index = vu(|l| word(&mut g, round + 2, l));
        let bounce = vu(|l| word(&mut g, round + 3, l) % 64);
        let dim = (round % 11) as u32;
        let x = vu(|l| word(&mut g, round + 5, l));
        let s = vu(|l| word(&mut g, round + 6, l));
        let rev = reverse_bits_lanes(x);
        let lk = laine_karras_lanes(x, s);
        let ns = nested_scramble_lanes(x, s);
        let (s0, s1) = (sobol0_lanes(x), sobol1_lanes(x));
        let key = dim_key_lanes(pixel_key_lanes(seed, pixel), bounce, dim);
        let (px, py) = sobol_pair_bits_lanes(index, key);
        let p1 = sobol_1d_bits_lanes(index, key);
        let vd = VertexDims::sobol(pixel_key_lanes(seed, pixel), bounce, index);
        let (ux, uy) = vd.get2(dim, dim + 1);
        let u1 = vd.get1(dim);
        for l in 0..LANES {
            let (xl, sl) = (lane_u(x, l), lane_u(s, l));
            let (p, i, b) = (lane_u(pixel, l), lane_u(index, l), lane_u(bounce, l));
            assert_eq!(lane_u(rev, l), reverse_ref(xl));
            assert_eq!(lane_u(lk, l), laine_karras_ref(xl, sl));
            assert_eq!(lane_u(ns, l), nested_scramble_ref(xl, sl));
            assert_eq!(lane_u(s0, l), sobol_ref(xl, 0));
            assert_eq!(lane_u(s1, l), sobol_ref(xl, 1), "sobol1 of {xl:#x}");
            let want = sobol_pair_ref(seed, p, i, b, dim);
            assert_eq!(
                (lane_u(px, l), lane_u(py, l)),
                want,
                "key {seed} {p} {i} {b} {dim}"
            );
            assert_eq!(lane_u(p1, l), sobol_1d_ref(seed, p, i, b, dim));
            assert_eq!(lane_u(key, l), {
                let h = pixel_key(seed, p);
                luch_kernels::rng::hash_step(luch_kernels::rng::hash_step(h, b), dim)
            });
            assert_eq!(
                (lane(ux, l), lane(uy, l)),
                (unit_from_bits1(want.0), unit_from_bits1(want.1))
            );
            assert_eq!(lane(u1, l), unit_from_bits1(want.0));
        }
    }
}

/// True when the points (32-bit fractions) form a (0, m, 2)-net, n = 2^m: for every a + b = m,
/// the 2^a × 2^b elementary intervals each hold exactly one point.
fn is_net(pts: &[(u32, u32)], m: u32) -> bool {
    assert_eq!(pts.len(), 1 << m);
    (0..=m).all(|a| {
        let b = m - a;
        let mut seen = vec![false; 1 << m];
        pts.iter().all(|&(x, y)| {
            let cx = if a == 0 { 0 } else { (x >> (32 - a)) as usize };
            let cy = if b == 0 { 0 } else { (y >> (32 - b)) as usize };
            let c = (cx << b) | cy;
            !std::mem::replace(&mut seen[c], true)
        })
    })
}

/// The same, on the renderer's f32 numbers (floor(u·2^a) picks the interval).
fn is_net_f32(pts: &[(f32, f32)], m: u32) -> bool {
    let bits: Vec<(u32, u32)> = pts
        .iter()
        .map(|&(x, y)| {
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            (
                (x as f64 * 2f64.powi(32)) as u32,
                (y as f64 * 2f64.powi(32)) as u32,
            )
        })
        .collect();
    is_net(&bits, m)
}

#[test]
fn unscrambled_points_are_nets_for_every_aligned_block() {
    for m in 0..=12u32 {
        for block in [0u32, 1, 7, (1 << (20 - m.min(20))) - 1] {
            let start = block << m;
            let pts: Vec<(u32, u32)> = (0..1u32 << m)
                .map(|i| (sobol_ref(start + i, 0), sobol_ref(start + i, 1)))
                .collect();
            assert!(is_net(&pts, m), "m = {m}, block {block}");
        }
    }
    // The test can fail: dimension 0 paired with itself is no net past m = 1.
    let diag: Vec<(u32, u32)> = (0..4u32)
        .map(|i| (sobol_ref(i, 0), sobol_ref(i, 0)))
        .collect();
    assert!(!is_net(&diag, 2));
}

#[test]
fn scrambled_points_of_a_pixel_are_nets_for_every_power_of_two_and_shard() {
    let mut g = SplitMix(2);
    for trial in 0..12 {
        let seed = if trial == 0 { 0 } else { g.u32() };
        let pixel = g.u32() % 4_000_000;
        let (bounce, dim) = (trial % 4, trial % 8);
        for m in 0..=12u32 {
            // Samples 0..2^m (a render of 2^m spp), and a shard starting at a multiple of it.
            for start in [0u32, 3 << m] {
                let pts: Vec<(u32, u32)> = (0..1u32 << m)
                    .map(|i| sobol_pair_ref(seed, pixel, start + i, bounce, dim))
                    .collect();
                assert!(is_net(&pts, m), "trial {trial}, m = {m}, start {start}");
            }
        }
        // The lanes version's f32 numbers, as the renderer draws them.
        let pk = pixel_key_lanes(seed, Vu::splat(pixel));
        let m = 10u32;
        let mut pts = Vec::new();
        for i0 in (0..1u32 << m).step_by(LANES) {
            let vd = VertexDims::sobol(pk, Vu::splat(bounce), vu(|l| i0 + l as u32));
            let (x, y) = vd.get2(dim, dim + 1);
            pts.extend((0..LANES).map(|l| (lane(x, l), lane(y, l))));
        }
        assert!(is_net_f32(&pts, m), "trial {trial} (f32)");
    }
}

#[test]
fn the_index_shuffle_maps_aligned_blocks_onto_aligned_blocks() {
    let mut g = SplitMix(3);
    for _ in 0..20 {
        let s = g.u32();
        for m in [0u32, 1, 5, 10, 14] {
            let start = (g.u32() >> m) << m;
            let mut low = vec![false; 1 << m];
            let high = nested_scramble_ref(start, s) >> m;
            for i in 0..1u32 << m {
                let j = nested_scramble_ref(start + i, s);
                assert_eq!(j >> m, high, "m = {m}");
                let k = (j & ((1u64 << m) - 1) as u32) as usize;
                assert!(!std::mem::replace(&mut low[k], true));
            }
        }
    }
}

#[test]
fn different_dimensions_of_a_pixel_are_not_correlated() {
    // 1024 samples of two dimensions' first coordinates on a 32 × 32 grid. Independent points
    // fill 1024·(1 − (1 − 1/1024)^1024) ≈ 647 cells (s.d. ≈ 9); without the per-dimension
    // index shuffle both coordinates would be functions of the index's low 5 bits: 32 cells.
    let mut g = SplitMix(4);
    for _ in 0..16 {
        let (seed, pixel) = (g.u32(), g.u32());
        let (da, db) = (g.u32() % 16, 16 + g.u32() % 16);
        let mut cells = vec![false; 1024];
        for i in 0..1024u32 {
            let xa = sobol_1d_ref(seed, pixel, i, 1, da) >> 27;
            let xb = sobol_pair_ref(seed, pixel, i, 1, db).1 >> 27;
            cells[(xa * 32 + xb) as usize] = true;
        }
        let filled = cells.iter().filter(|&&c| c).count();
        assert!((560..=740).contains(&filled), "{filled} cells of 1024");
    }
}

#[test]
fn each_sample_is_uniform_across_pixels() {
    // Chi-square over 256 bins of 65,536 pixels' numbers at fixed sample indices; the bound
    // is the 1e-6 upper quantile of chi-square with 255 degrees of freedom (Wilson–Hilferty).
    let k = 255.0f64;
    let v = 2.0 / (9.0 * k);
    let bound = k * (1.0 - v + 4.753_424 * v.sqrt()).powi(3);
    for index in [0u32, 1, 2, 37, 1 << 20] {
        let mut cx = vec![0u64; 256];
        let mut cy = vec![0u64; 256];
        for p in 0..65_536u32 {
            let (x, y) = sobol_pair_ref(7, p, index, 2, 3);
            cx[(x >> 24) as usize] += 1;
            cy[(y >> 24) as usize] += 1;
        }
        for c in [&cx, &cy] {
            let chi: f64 = c.iter().map(|&n| (n as f64 - 256.0).powi(2) / 256.0).sum();
            assert!(chi < bound, "index {index}: chi-square {chi} >= {bound}");
        }
    }
}
