//! Case 5, the slab test's hard cases: axis-parallel rays with +0 and -0 direction components,
//! origins exactly on a box face (or edge, or corner), rays running along a face — the 0·∞
//! case — and rays aimed exactly at box edges and corners.
//!
//! Expected, from `slab.rs`'s documented semantics (the closed box, touching counts, a ray lying
//! in a face plane is inside that slab): computed exactly here, because every input is a small
//! dyadic number (each t = (b - o)/d is exact in f64). The robust kernels (`slab_scalar`,
//! `slab_1xn`, `slab_packet`) must match exactly, hit/miss and entry t; the "fast" column is the
//! textbook slab (Williams et al. 2005) with Rust's NaN-ignoring `f32::min/max` and no
//! widening, written here only to count what the robust kernel fixes.

use crate::common::*;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::reference::slab::slab_ref;
use luch_kernels::simd::{lane, lane_true, mask_all, Vf, LANES};
use luch_kernels::slab::{slab_1xn, slab_packet, slab_scalar, SlabRay1, SlabRays};

/// The textbook slab: no widening, NaN-ignoring min/max (0·∞ = NaN then drops to ±∞).
fn naive(o: [f32; 3], d: [f32; 3], tmin: f32, tmax: f32, lo: [f32; 3], hi: [f32; 3]) -> bool {
    let (mut n, mut f) = (tmin, tmax);
    for a in 0..3 {
        let inv = 1.0 / d[a];
        let (t0, t1) = ((lo[a] - o[a]) * inv, (hi[a] - o[a]) * inv);
        n = n.max(t0.min(t1));
        f = f.min(t0.max(t1));
    }
    n <= f
}

/// Exact expected result (all inputs dyadic, so f64 is exact): Some(entry) or None.
fn expected(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    lo: [f32; 3],
    hi: [f32; 3],
) -> Option<f64> {
    let (mut n, mut f) = (tmin as f64, tmax as f64);
    for a in 0..3 {
        let (oa, da, l, h) = (o[a] as f64, d[a] as f64, lo[a] as f64, hi[a] as f64);
        if da == 0.0 {
            if oa < l || oa > h {
                return None;
            }
        } else {
            let (t0, t1) = ((l - oa) / da, (h - oa) / da);
            n = n.max(t0.min(t1));
            f = f.min(t0.max(t1));
        }
    }
    (n <= f).then_some(n)
}

#[test]
fn case5_axis_parallel_on_face_and_along_face() {
    let boxes = [
        ([-1.0f32, -1.0, -1.0], [1.0f32, 1.0, 1.0]),
        ([2.5, -3.0, 0.125], [7.25, -0.5, 4.0]),
    ];
    let comps = [0.0f32, -0.0, 1.0, -1.0, 0.5];
    let (mut n, mut parallel, mut on_face, mut fails, mut naive_fails) = (0, 0, 0, 0, 0);
    let mut sat = 0;
    for (lo, hi) in boxes {
        // Per axis: outside below, on the low face, inside, on the high face, outside above.
        let coords = |a: usize| {
            [
                lo[a] - 1.0,
                lo[a],
                (lo[a] + hi[a]) / 2.0,
                hi[a],
                hi[a] + 1.0,
            ]
        };
        let mut rays = Vec::new();
        for i in 0..125 {
            let o = [coords(0)[i % 5], coords(1)[(i / 5) % 5], coords(2)[i / 25]];
            for j in 0..125 {
                let d = [comps[j % 5], comps[(j / 5) % 5], comps[j / 25]];
                for (tmin, tmax) in [(0.0f32, f32::INFINITY), (0.0, 0.5), (-2.0, 0.0)] {
                    rays.push(Ray1 { o, d, tmin, tmax });
                }
            }
        }
        for chunk in rays.chunks(LANES) {
            let rs: [Ray1; LANES] = core::array::from_fn(|i| chunk[i.min(chunk.len() - 1)]);
            let c = |f: &dyn Fn(&Ray1) -> f32| Vf::new(rs.map(|r| f(&r)));
            let pk = SlabRays::new(&RayLanes {
                o: V3::new(c(&|r| r.o[0]), c(&|r| r.o[1]), c(&|r| r.o[2])),
                d: V3::new(c(&|r| r.d[0]), c(&|r| r.d[1]), c(&|r| r.d[2])),
                tmin: c(&|r| r.tmin),
                tmax: c(&|r| r.tmax),
            });
            let (ph, pt) = slab_packet(&pk, lo, hi, mask_all());
            for (i, r) in chunk.iter().enumerate() {
                n += 1;
                let par = r.d.contains(&0.0);
                let face = (0..3).any(|a| r.o[a] == lo[a] || r.o[a] == hi[a]);
                parallel += par as usize;
                on_face += face as usize;
                let want = expected(r.o, r.d, r.tmin, r.tmax, lo, hi);
                let inv = r.d.map(|x| 1.0 / x);
                let s = slab_scalar(r.o, inv, r.tmin, r.tmax, lo, hi);
                let (h1, t1) = slab_1xn(&SlabRay1::new(r), &V3::splat(lo), &V3::splat(hi));
                let p = lane_true(ph, i).then(|| lane(pt, i));
                let one = lane_true(h1, 0).then(|| lane(t1, 0));
                let ok = |x: Option<f32>| match (x, want) {
                    (None, None) => true,
                    (Some(t), Some(w)) => t as f64 == w,
                    _ => false,
                };
                // slab.rs's documented saturation case: tmax = +inf and no non-parallel axis
                // left to bound the far distance, so the box may be reported hit at +inf even
                // though a parallel axis misses it (conservative; costs traversal only).
                let saturated = want.is_none()
                    && r.tmax == f32::INFINITY
                    && [s, p, one]
                        .iter()
                        .all(|x| x.is_none_or(|t| t == f32::INFINITY));
                if saturated && [s, p, one].iter().any(|x| x.is_some()) {
                    sat += 1;
                    continue;
                }
                if !(ok(s) && ok(p) && ok(one)) {
                    fails += 1;
                    println!("case 5 mismatch: {r:?} box {lo:?} {hi:?}: want {want:?}, scalar {s:?}, packet {p:?}, 1xn {one:?}");
                }
                naive_fails += (naive(r.o, r.d, r.tmin, r.tmax, lo, hi) != want.is_some()) as usize;
            }
        }
    }
    println!(
        "case 5 | axis-parallel (+-0), on face, along face: {n} rays ({parallel} with a zero \
         component, {on_face} starting on a face plane) | robust (scalar, 1xN, packet) wrong: \
         {fails}, documented +inf saturation hits {sat} | textbook slab wrong: {naive_fails}"
    );
    assert_eq!(fails, 0);
    assert!(
        naive_fails > 0,
        "the textbook slab should fail the 0*inf cases"
    );
}

/// Rays aimed exactly at a box's corners and edge points from random directions (unit d):
/// the exact (f64, `reference::slab`) answer decides; the robust kernel must never miss a box
/// the exact ray touches (zero false misses); its false hits must lie within the widening's
/// band (≤ 4u|n| + 14u|f| + 2^-125 short of touching, as derived in kernels/tests/slab.rs).
#[test]
fn case5_rays_at_box_corners_and_edges() {
    let mut g = SplitMix(0x5eed_0005);
    let (mut n, mut miss, mut fh, mut fh_out, mut naive_miss) = (0, 0, 0, 0, 0);
    for _ in 0..200_000 {
        let c = [g.range(-1e3, 1e3), g.range(-1e3, 1e3), g.range(-1e3, 1e3)];
        let s = g.log(-3.0, 3.0);
        let lo = f32v(add(c, [-s, -s * 0.5, -s * 2.0], 1.0));
        let hi = f32v(add(c, [s, s * 0.5, s * 2.0], 1.0));
        // A corner, or a point on an edge (two coordinates at bounds).
        let mut p: [f32; 3] = core::array::from_fn(|a| if g.chance(0.5) { lo[a] } else { hi[a] });
        if g.chance(0.6) {
            let a = g.below(3);
            p[a] = (lo[a] as f64 + g.f() * (hi[a] - lo[a]) as f64) as f32;
        }
        let o = f32v(add(f64v(p), g.unit(), s * g.range(1.0, 20.0)));
        let d = normalize32(sub32(p, o));
        let r = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        n += 1;
        let want = slab_ref(o, d, 0.0, f32::INFINITY, lo, hi);
        let got = slab_scalar(o, d.map(|x| 1.0 / x), 0.0, f32::INFINITY, lo, hi);
        let (h1, _) = slab_1xn(&SlabRay1::new(&r), &V3::splat(lo), &V3::splat(hi));
        assert_eq!(got.is_some(), lane_true(h1, 0));
        match (want, got) {
            (Some(_), None) => miss += 1,
            (None, Some(_)) => {
                fh += 1;
                let iv = luch_kernels::reference::slab::slab_ref_interval(
                    o,
                    d,
                    0.0,
                    f32::INFINITY,
                    lo,
                    hi,
                );
                if let Some((nn, ff)) = iv {
                    if nn - ff > 4.0 * U * nn.abs() + 14.0 * U * ff.abs() + 2f64.powi(-125) {
                        fh_out += 1;
                    }
                } else {
                    fh_out += 1;
                }
            }
            _ => {}
        }
        naive_miss += (want.is_some() && !naive(o, d, 0.0, f32::INFINITY, lo, hi)) as usize;
    }
    println!(
        "case 5 | rays at box corners/edges: {n} rays | robust: false misses {miss}, false hits \
         {fh} (outside band {fh_out}) | textbook slab: false misses {naive_miss}"
    );
    assert_eq!(miss, 0);
    assert_eq!(fh_out, 0);
}
