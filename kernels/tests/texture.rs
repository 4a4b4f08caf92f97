//! The texture kernels (`luch_kernels::texture`: checkerboard, image addressing) against
//! their f64 twins (`reference::texture`).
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
use luch_kernels::reference::texture::{bitmap_taps_ref, checkerboard_ref, wrap_index_ref};
use luch_kernels::simd::{lane, lane_u, mask_all, mask_first, mask_none, Vf, Vu, LANES};
use luch_kernels::texture::{
    bitmap_taps, checkerboard, wrap_index, UvMap, WRAP_CLAMP, WRAP_MIRROR, WRAP_REPEAT,
};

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

// ---------------------------------------------------------------------------------------
// Image addressing (`bitmap_taps`, `wrap_index`) against `bitmap_taps_ref`.
//
// The kernel forms pos = u·n − ½ with one fused multiply-add (nearest: u·n, one rounding),
// so |pos − pos_exact| ≤ ½ ulp(pos). Wherever the exact pos lies farther than that from
// every integer, ⌊pos⌋ agrees and the texel indices must equal the twin's exactly; the
// weight pos − ⌊pos⌋ adds at most ½ ulp(1) more (for −1 < pos < 0), so
// |w − w_ref| ≤ ulp(max(|pos|, 1)). Closer to an integer either neighbouring index is
// right; every index must lie in the image whatever the input (NaN, ±∞, 1e30 included).

fn ulp(x: f64) -> f64 {
    2f64.powi(x.abs().max(1.0).log2().floor() as i32 - 23)
}

fn taps(
    us: &[f32; LANES],
    vs: &[f32; LANES],
    w: u32,
    h: u32,
    wrap: [u32; 2],
    nearest: bool,
) -> Vec<([u32; 2], [u32; 2], f32, f32)> {
    let t = bitmap_taps(
        Vf::new(*us),
        Vf::new(*vs),
        Vf::splat(w as f32),
        Vf::splat(h as f32),
        wrap.map(Vu::splat),
        if nearest { mask_all() } else { mask_none() },
    );
    (0..LANES)
        .map(|i| {
            (
                [lane_u(t.x[0], i), lane_u(t.x[1], i)],
                [lane_u(t.y[0], i), lane_u(t.y[1], i)],
                lane(t.wx, i),
                lane(t.wy, i),
            )
        })
        .collect()
}

/// Compare one axis; returns whether it was compared exactly (not next to an integer).
fn check_axis(t: f32, n: u32, nearest: bool, got: ([u32; 2], f32), want: ([i64; 2], f64)) -> bool {
    assert!(
        got.0[0] < n && got.0[1] < n,
        "t {t} n {n}: {got:?} out of range"
    );
    let t = t as f64;
    let pos = if nearest {
        t * n as f64
    } else {
        t * n as f64 - 0.5
    };
    if !pos.is_finite() || pos.abs() >= 16_777_216.0 {
        return false;
    }
    let d = (pos - pos.round()).abs();
    if d != 0.0 && d <= ulp(pos) {
        return false;
    }
    assert_eq!(
        got.0.map(i64::from),
        want.0,
        "t {t} n {n} nearest {nearest}"
    );
    assert!(
        (got.1 as f64 - want.1).abs() <= ulp(pos),
        "t {t} n {n}: weight {} want {}",
        got.1,
        want.1
    );
    true
}

#[test]
fn bitmap_taps_match_twin_on_random_uv() {
    let mut rng = SplitMix(0xb17_3a9);
    let (mut exact, mut all) = (0, 0);
    for _ in 0..6_000 {
        let w = [1, 2, 3, 16, 17, 640][(rng.next() % 6) as usize];
        let h = [1, 5, 8, 64, 480][(rng.next() % 5) as usize];
        // Each axis its own mode (glTF's wrapS and wrapT differ).
        let wrap = [(rng.next() % 3) as u32, (rng.next() % 3) as u32];
        let nearest = rng.chance(0.5);
        let r = [1.0, 3.0, 100.0, 1e3][(rng.next() % 4) as usize];
        let us: [f32; LANES] = std::array::from_fn(|_| rng.range(-r, r) as f32);
        let vs: [f32; LANES] = std::array::from_fn(|_| rng.range(-r, r) as f32);
        let got = taps(&us, &vs, w, h, wrap, nearest);
        for i in 0..LANES {
            let (x, y, wx, wy) = bitmap_taps_ref(
                us[i] as f64,
                vs[i] as f64,
                w as i64,
                h as i64,
                wrap,
                nearest,
            );
            all += 2;
            exact += check_axis(us[i], w, nearest, (got[i].0, got[i].2), (x, wx)) as usize;
            exact += check_axis(vs[i], h, nearest, (got[i].1, got[i].3), (y, wy)) as usize;
        }
    }
    // Only |pos| ≳ 2¹⁹ (u = ±1e3 on the 640- and 480-texel axes) leaves many next to an integer.
    assert!(exact > all * 98 / 100, "{exact} of {all}");
}

#[test]
fn bitmap_taps_exact_at_centres_edges_and_out_of_range() {
    // Power-of-two sizes make texel centres (i + ½)/n and edges i/n exact in f32.
    for (n, wrap, nearest) in (0..3u32).flat_map(|w| {
        [1u32, 4, 16]
            .into_iter()
            .flat_map(move |n| [(n, w, false), (n, w, true)])
    }) {
        let mut ts: Vec<f32> = Vec::new();
        for i in -3 * n as i32..=3 * n as i32 {
            ts.push((i as f32 + 0.5) / n as f32);
            ts.push(i as f32 / n as f32);
        }
        for chunk in ts.chunks(LANES) {
            let mut us = [0.0f32; LANES];
            us[..chunk.len()].copy_from_slice(chunk);
            let got = taps(&us, &us, n, n, [wrap; 2], nearest);
            for (i, &t) in chunk.iter().enumerate() {
                let (x, _, wx, _) =
                    bitmap_taps_ref(t as f64, t as f64, n as i64, n as i64, [wrap; 2], nearest);
                assert!(check_axis(t, n, nearest, (got[i].0, got[i].2), (x, wx)));
                // Bilinear: a centre reads its own texel with weight 0, an edge both
                // neighbours with weight ½.
                let s = t as f64 * n as f64;
                if !nearest {
                    let want = if s.fract() == 0.0 { 0.5 } else { 0.0 };
                    assert_eq!(got[i].2 as f64, want, "t {t} n {n}");
                }
            }
        }
    }
    // Mitsuba 3.9.1, a 4-wide image (`BitmapTexture::eval`, scalar_rgb and llvm_ad_rgb):
    // column(s) and weight at u for each wrap mode.
    let cases: [(f32, bool, u32, [u32; 2], f32); 9] = [
        (1.0, true, WRAP_REPEAT, [0, 0], 0.0),
        (1.0, true, WRAP_MIRROR, [3, 3], 0.0),
        (1.0, true, WRAP_CLAMP, [3, 3], 0.0),
        (-0.125, true, WRAP_REPEAT, [3, 3], 0.0),
        (-0.125, true, WRAP_MIRROR, [0, 0], 0.0),
        (0.0, false, WRAP_REPEAT, [3, 0], 0.5),
        (0.0, false, WRAP_MIRROR, [0, 0], 0.5),
        (-0.3, false, WRAP_MIRROR, [1, 0], 0.3),
        (2.3, false, WRAP_REPEAT, [0, 1], 0.7),
    ];
    for (u, nearest, wrap, x, wx) in cases {
        let got = taps(&[u; LANES], &[0.5; LANES], 4, 2, [wrap; 2], nearest);
        assert_eq!(got[0].0, x, "u {u} wrap {wrap} nearest {nearest}");
        assert!((got[0].2 - wx).abs() < 1e-6, "u {u}: {}", got[0].2);
    }
    // Columns and rows wrap by their own modes: u = v = −0.25 on a 4×4 image (nearest)
    // is column 3 when u repeats, 0 when it mirrors or clamps; the same for rows.
    for (wu, x) in [(WRAP_REPEAT, 3), (WRAP_MIRROR, 0), (WRAP_CLAMP, 0)] {
        for (wv, y) in [(WRAP_REPEAT, 3), (WRAP_MIRROR, 0), (WRAP_CLAMP, 0)] {
            let got = taps(&[-0.25; LANES], &[-0.25; LANES], 4, 4, [wu, wv], true);
            assert_eq!((got[0].0, got[0].1), ([x; 2], [y; 2]), "wrap ({wu}, {wv})");
        }
    }
    // Bilinear at u = v = −0.1 on 4×4 (pos −0.9: texels −1 and 0): repeat reads column 3
    // then 0, clamp 0 and 0, on each axis independently.
    let got = taps(
        &[-0.1; LANES],
        &[-0.1; LANES],
        4,
        4,
        [WRAP_REPEAT, WRAP_CLAMP],
        false,
    );
    assert_eq!((got[0].0, got[0].1), ([3, 0], [0, 0]));
    // Anything at all lands in the image.
    let odd = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        3e7,
        -16_777_217.0,
        f32::MAX,
    ];
    for wrap in 0..3 {
        for nearest in [false, true] {
            let mut us = [0.0f32; LANES];
            for (k, u) in us.iter_mut().enumerate() {
                *u = odd[k % odd.len()];
            }
            for (x, y, _, _) in taps(&us, &us, 17, 3, [wrap; 2], nearest) {
                assert!(
                    x.iter().all(|&c| c < 17) && y.iter().all(|&c| c < 3),
                    "{x:?} {y:?}"
                );
            }
        }
    }
}

#[test]
fn wrap_index_matches_twin_for_every_integer_near_zero() {
    for n in [1u32, 2, 3, 7, 16] {
        for wrap in 0..3 {
            let is: Vec<i64> = (-40..40)
                .chain([-16_777_215, 16_777_215, -9_999_999])
                .collect();
            for chunk in is.chunks(LANES) {
                let mut a = [0.0f32; LANES];
                for (k, &i) in chunk.iter().enumerate() {
                    a[k] = i as f32;
                }
                let r = wrap_index(Vf::new(a), Vf::splat(n as f32), Vu::splat(wrap));
                for (k, &i) in chunk.iter().enumerate() {
                    assert_eq!(
                        lane(r, k) as i64,
                        wrap_index_ref(i, n as i64, wrap),
                        "i {i} n {n} wrap {wrap}"
                    );
                }
            }
        }
    }
}
