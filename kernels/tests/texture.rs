//! The checkerboard kernel (`luch_kernels::texture`) against its f64 twin
//! (`reference::texture`).
//!
//! The kernel forms u' = r0·u + r1·v + r2 with two fused multiply-adds, so |u' − u'_exact| ≤
//! γ(2)·(|r0 u| + |r1 v| + |r2|) (Higham, two roundings); frac(u') = u' − ⌊u'⌋ is exact for
//! u' ≥ 0 and rounds once for u' < 0 (−0.49999997 + 1 is not an f32), by at most ½ ulp(½) =
//! 2⁻²⁵ where it matters, next to ½ (Mitsuba's f32 variants round the same way). So wherever
//! the exact u' and v' lie farther than the sum of those bounds from every multiple of ½, the
//! kernel must pick the twin's colour; closer, either colour is right. With an exact map
//! (integers, halves) and exact inputs it must agree everywhere but within 2⁻²⁵ of an edge,
//! the edges themselves included.

use luch_kernels::lanes::V3;
use luch_kernels::reference::texture::checkerboard_ref;
use luch_kernels::simd::{lane, mask_all, mask_first, Vf, LANES};
use luch_kernels::texture::{checkerboard, UvMap};

mod common;
use common::SplitMix;

const U: f64 = 1.0 / 16_777_216.0;

fn gamma(n: f64) -> f64 {
    n * U / (1.0 - n * U)
}

/// Distance from x to the nearest multiple of ½.
fn to_half(x: f64) -> f64 {
    let y = 2.0 * x;
    (y - y.round()).abs() / 2.0
}

/// Run the kernel on LANES points with one map; colour 0 is (1, 1, 1), colour 1 (0, 0, 0).
fn kernel(us: &[f32; LANES], vs: &[f32; LANES], map: [[f32; 3]; 2]) -> [bool; LANES] {
    let m = UvMap {
        r0: map[0].map(Vf::splat),
        r1: map[1].map(Vf::splat),
    };
    let c = checkerboard(
        Vf::new(*us),
        Vf::new(*vs),
        &m,
        &V3::splat([1.0; 3]),
        &V3::splat([0.0; 3]),
        mask_all(),
    );
    std::array::from_fn(|i| lane(c.x, i) == 1.0)
}

#[test]
fn matches_twin_on_random_maps_away_from_edges() {
    let mut rng = SplitMix(0x7e57_c4ec);
    let (mut checked, mut near) = (0, 0);
    for _ in 0..20_000 {
        let scale = [1.0, 4.0, 10.0, 1e3][(rng.next() % 4) as usize];
        let map: [[f32; 3]; 2] =
            std::array::from_fn(|_| std::array::from_fn(|_| rng.range(-scale, scale) as f32));
        let us: [f32; LANES] = std::array::from_fn(|_| rng.range(-2.0, 2.0) as f32);
        let vs: [f32; LANES] = std::array::from_fn(|_| rng.range(-2.0, 2.0) as f32);
        let got = kernel(&us, &vs, map);
        for i in 0..LANES {
            let (u, v) = (us[i] as f64, vs[i] as f64);
            let m = map.map(|r| r.map(f64::from));
            let su = m[0][0] * u + m[0][1] * v + m[0][2];
            let sv = m[1][0] * u + m[1][1] * v + m[1][2];
            let bound = |r: [f64; 3]| {
                gamma(2.0) * (r[0].abs() * u.abs() + r[1].abs() * v.abs() + r[2].abs())
            };
            let frac = 2f64.powi(-25);
            if to_half(su) <= bound(m[0]) * 1.01 + frac || to_half(sv) <= bound(m[1]) * 1.01 + frac
            {
                near += 1;
                continue;
            }
            checked += 1;
            assert_eq!(got[i], checkerboard_ref(u, v, m), "u {u} v {v} map {m:?}");
        }
    }
    // Almost every point lies away from the edges, at any LANES.
    assert!(
        checked > 19_000 * LANES && near < checked / 100,
        "{checked} {near}"
    );
}

#[test]
fn exact_on_exact_maps_and_edges() {
    // Squares of side ½ and ⅛ with offsets, points on and next to the edges.
    let maps: [[[f32; 3]; 2]; 4] = [
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        [[4.0, 0.0, 0.5], [0.0, 4.0, -0.25]],
        [[0.0, 2.0, 0.0], [-2.0, 0.0, 1.0]],
        [[8.0, 8.0, 0.0], [8.0, -8.0, 0.0]],
    ];
    let edges = [
        0.0f32,
        0.5,
        1.0,
        -0.5,
        0.25,
        0.125,
        0.375,
        0.999_999_94,
        1e-30,
    ];
    let mut pts = Vec::new();
    for &a in &edges {
        for &b in &edges {
            for s in [1.0f32, -1.0] {
                pts.push((a * s, b));
                pts.push((a.next_up_f(), b));
            }
        }
    }
    let mut compared = 0;
    for map in maps {
        for chunk in pts.chunks(LANES) {
            let mut us = [0.0f32; LANES];
            let mut vs = [0.0f32; LANES];
            for (i, &(u, v)) in chunk.iter().enumerate() {
                (us[i], vs[i]) = (u, v);
            }
            let got = kernel(&us, &vs, map);
            for i in 0..chunk.len() {
                let m = map.map(|r| r.map(f64::from));
                // Points on an edge must agree exactly (their u', v' are exact: few
                // significant bits); next to one, within the rounding bounds, either is right.
                let (u, v) = (us[i] as f64, vs[i] as f64);
                let su = m[0][0] * u + m[0][1] * v + m[0][2];
                let sv = m[1][0] * u + m[1][1] * v + m[1][2];
                let bound = |r: [f64; 3]| {
                    gamma(2.0) * (r[0].abs() * u.abs() + r[1].abs() * v.abs() + r[2].abs())
                        + 2f64.powi(-25)
                };
                let close = |x: f64, b: f64| to_half(x) > 0.0 && to_half(x) <= b;
                if close(su, bound(m[0])) || close(sv, bound(m[1])) {
                    continue;
                }
                compared += 1;
                assert_eq!(
                    got[i],
                    checkerboard_ref(us[i] as f64, vs[i] as f64, m),
                    "u {} v {} map {m:?}",
                    us[i],
                    vs[i]
                );
            }
        }
    }
    // 4 maps × 324 points, of which the next_up neighbours of edges may be skipped.
    assert!(compared >= 4 * 162, "{compared}");
    // Inactive lanes get colour 1.
    let m = UvMap {
        r0: [1.0, 0.0, 0.0].map(Vf::splat),
        r1: [0.0, 1.0, 0.0].map(Vf::splat),
    };
    let c = checkerboard(
        Vf::splat(0.25),
        Vf::splat(0.25),
        &m,
        &V3::splat([1.0; 3]),
        &V3::splat([0.5; 3]),
        mask_first(1),
    );
    assert_eq!(lane(c.x, 0), 1.0);
    if LANES > 1 {
        assert_eq!(lane(c.x, 1), 0.5);
    }
}

trait NextUp {
    fn next_up_f(self) -> f32;
}

impl NextUp for f32 {
    fn next_up_f(self) -> f32 {
        if self == 0.0 {
            f32::from_bits(1)
        } else if self > 0.0 {
            f32::from_bits(self.to_bits() + 1)
        } else {
            f32::from_bits(self.to_bits() - 1)
        }
    }
}
