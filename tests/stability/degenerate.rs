//! Case 4, degenerate input, across every kernel: zero-area, collinear and repeated-vertex
//! triangles; rays with a zero direction; NaN or infinite ray components (origin, direction,
//! tmin, tmax); an empty interval (tmin >= tmax).
//!
//! Expected (defined behaviour, asserted for every kernel entry point):
//! * ray/triangle (MT and watertight, packet, 1xN, scalar): **miss**, never NaN in a hit;
//! * ray/sphere: **miss** with t = +inf;
//! * slab: a box is never *culled* wrongly, and the entry t of a reported hit is never NaN.
//!   With a NaN in the ray the slab has nothing to compare against: it may report the box hit
//!   (conservative: traversal continues and the triangle/sphere test rejects the ray). The BVH
//!   entry points reject such rays before traversal (`tmin < tmax` must hold, NaN fails it).
//!
//! Meshes with NaN/inf coordinates are rejected at load (`Mesh::validate`, tested in the
//! renderer's mesh tests); degenerate triangles are kept or skipped by the BVH's `keep`.

use crate::common::*;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::quadric::{sphere_packet, sphere_scalar};
use luch_kernels::simd::{bits, lane, mask_all, LANES};
use luch_kernels::slab::{slab_1xn, slab_scalar, SlabRay1};
use luch_kernels::triangle::{mt_1xn, mt_packet, mt_scalar, TriHit};
use luch_kernels::watertight::{wt_1xn, wt_packet, wt_scalar, WtRay1};

fn no_nan_hit(h: &TriHit) -> bool {
    (0..LANES).all(|i| {
        (bits(h.mask) >> i) & 1 == 0
            || !(lane(h.t, i).is_nan() || lane(h.u, i).is_nan() || lane(h.v, i).is_nan())
    })
}

/// Every triangle kernel on (ray, triangle): does any report a hit?
fn tri_any(r: &Ray1, v: [[f32; 3]; 3]) -> (bool, bool) {
    let e1 = sub32(v[1], v[0]);
    let e2 = sub32(v[2], v[0]);
    let rl = RayLanes::splat(r);
    let mp = mt_packet(&rl, v[0], e1, e2, mask_all());
    let m1 = mt_1xn(
        &rl,
        &V3::splat(v[0]),
        &V3::splat(e1),
        &V3::splat(e2),
        mask_all(),
    );
    let wp = wt_packet(&rl, v[0], v[1], v[2], mask_all());
    let w1 = wt_1xn(
        &WtRay1::new(r),
        &V3::splat(v[0]),
        &V3::splat(v[1]),
        &V3::splat(v[2]),
        mask_all(),
    );
    for h in [&mp, &m1, &wp, &w1] {
        assert!(no_nan_hit(h), "NaN in a hit: {r:?} {v:?}");
    }
    let ms = mt_scalar(r, v[0], e1, e2);
    let ws = wt_scalar(r, v[0], v[1], v[2]);
    for (t, u, w) in ms.into_iter().chain(ws) {
        assert!(!(t.is_nan() || u.is_nan() || w.is_nan()));
    }
    (
        mp.mask.any() || m1.mask.any() || ms.is_some(),
        wp.mask.any() || w1.mask.any() || ws.is_some(),
    )
}

#[test]
fn case4_degenerate_triangles_and_rays() {
    let mut g = SplitMix(0x5eed_0004);
    let (nan, inf) = (f32::NAN, f32::INFINITY);
    // Degenerate triangles at several scales and places (coordinates exact in f32).
    let degenerate = |s: f32, c: [f32; 3]| -> Vec<(&'static str, [[f32; 3]; 3])> {
        let p = |x: f32, y: f32, z: f32| [c[0] + s * x, c[1] + s * y, c[2] + s * z];
        vec![
            (
                "zero-area (one point)",
                [p(1., 2., 3.), p(1., 2., 3.), p(1., 2., 3.)],
            ),
            ("collinear", [p(0., 0., 0.), p(1., 2., -1.), p(2., 4., -2.)]),
            (
                "collinear (vertex between)",
                [p(2., 4., -2.), p(0., 0., 0.), p(1., 2., -1.)],
            ),
            (
                "repeated v0 = v1",
                [p(0., 0., 0.), p(0., 0., 0.), p(1., 1., 0.)],
            ),
            (
                "repeated v1 = v2",
                [p(0., 0., 0.), p(1., 1., 0.), p(1., 1., 0.)],
            ),
            (
                "repeated v0 = v2",
                [p(1., 0., 1.), p(0., 1., 0.), p(1., 0., 1.)],
            ),
        ]
    };
    let mut rows: Vec<(&str, usize, usize, usize)> = Vec::new();
    let mut bump = |name: &'static str, mt: bool, wt: bool| {
        if let Some(r) = rows.iter_mut().find(|r| r.0 == name) {
            r.1 += 1;
            r.2 += mt as usize;
            r.3 += wt as usize;
        } else {
            rows.push((name, 1, mt as usize, wt as usize));
        }
    };
    for _ in 0..2_000 {
        // A power-of-two scale and a centre on its grid: every vertex coordinate is exact, so
        // the triangles are exactly degenerate in f32 too.
        let s = 2f64.powi(g.range(-13.0, 13.0) as i32);
        let c = [0; 3].map(|_| ((g.range(-1e3, 1e3) / s).round() * s) as f32);
        let s = s as f32;
        for (name, v) in degenerate(s, c) {
            // Rays through the degenerate triangle's points, its line, and random ones; also
            // rays lying in its line.
            for k in 0..8 {
                let target = if k < 3 {
                    v[k]
                } else {
                    f32v(add(f64v(v[0]), sub(f64v(v[2]), f64v(v[0])), g.f()))
                };
                let o = if k == 7 {
                    f32v(add(f64v(v[0]), sub(f64v(v[0]), f64v(v[1])), 1.0))
                } else {
                    f32v(add(f64v(target), g.unit(), s as f64 * g.range(0.5, 10.0)))
                };
                let r = Ray1 {
                    o,
                    d: normalize32(sub32(target, o)),
                    tmin: 0.0,
                    tmax: inf,
                };
                if r.d.iter().any(|x| x.is_nan()) {
                    continue;
                }
                let (mt, wt) = tri_any(&r, v);
                bump(name, mt, wt);
            }
        }
    }
    // Bad rays against a good triangle (and a sphere, and a box, all containing the target).
    let good = [[-1.0f32, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]];
    let o = [0.0f32, 0.0, -2.0];
    let d = [0.0f32, 0.0, 1.0];
    let bad: Vec<(&'static str, Ray1)> = vec![
        (
            "zero direction",
            Ray1 {
                o,
                d: [0.0; 3],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "zero direction (-0)",
            Ray1 {
                o,
                d: [-0.0, 0.0, -0.0],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "NaN origin",
            Ray1 {
                o: [0.0, nan, -2.0],
                d,
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "NaN direction",
            Ray1 {
                o,
                d: [0.0, 0.0, nan],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "NaN direction (x)",
            Ray1 {
                o,
                d: [nan, 0.0, 1.0],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "inf origin",
            Ray1 {
                o: [0.0, 0.0, -inf],
                d,
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "inf origin (x)",
            Ray1 {
                o: [inf, 0.0, -2.0],
                d,
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "inf direction",
            Ray1 {
                o,
                d: [0.0, 0.0, inf],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "inf direction (x)",
            Ray1 {
                o,
                d: [inf, 0.0, 1.0],
                tmin: 0.0,
                tmax: inf,
            },
        ),
        (
            "NaN tmin",
            Ray1 {
                o,
                d,
                tmin: nan,
                tmax: inf,
            },
        ),
        (
            "NaN tmax",
            Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: nan,
            },
        ),
        (
            "tmin = tmax",
            Ray1 {
                o,
                d,
                tmin: 2.0,
                tmax: 2.0,
            },
        ),
        (
            "tmin > tmax",
            Ray1 {
                o,
                d,
                tmin: 3.0,
                tmax: 1.0,
            },
        ),
    ];
    let mut slab_hits = Vec::new();
    for (name, r) in &bad {
        let (mt, wt) = tri_any(r, good);
        bump(name, mt, wt);
        let rl = RayLanes::splat(r);
        let (sh, st) = sphere_packet(&rl, [0.0, 0.0, 0.0], 0.5, mask_all());
        assert!(
            !sh.any() && (0..LANES).all(|i| lane(st, i) == f32::INFINITY),
            "sphere: {name}"
        );
        assert!(
            sphere_scalar(r, [0.0; 3], 0.5).is_none(),
            "sphere scalar: {name}"
        );
        let (bh, bt) = slab_1xn(
            &SlabRay1::new(r),
            &V3::splat([-1.0; 3]),
            &V3::splat([1.0; 3]),
        );
        let s = slab_scalar(
            r.o,
            r.d.map(|x| 1.0 / x),
            r.tmin,
            r.tmax,
            [-1.0; 3],
            [1.0; 3],
        );
        assert_eq!(s.is_some(), bh.any(), "slab scalar vs lanes: {name}");
        assert!(
            s.is_none_or(|t| !t.is_nan()) && !lane(bt, 0).is_nan(),
            "slab NaN t: {name}"
        );
        if bh.any() {
            slab_hits.push(*name);
        }
    }
    for (name, n, mt, wt) in &rows {
        println!("case 4 | {name:28} | {n:>6} cases | hits: MT {mt}, watertight {wt}");
    }
    println!("case 4 | slab reports the box hit (conservative) for: {slab_hits:?}");
    // MT: det = d·(e1 × e2) is exactly 0 for every exactly degenerate triangle → always a miss.
    // Watertight: zero-area and repeated-vertex triangles miss (the sheared vertices repeat
    // bitwise, det = 0). An exactly *collinear* triangle's sheared 2-D vertices are rounded
    // independently, so the computed det need not be 0, but its exact det is, and the
    // conservative t test rejects every hit whose det's sign is not certain (watertight.rs,
    // `t_error_bound`): before that test 2,230 + 2,240 of these 32,000 rays reported a hit.
    for r in &rows {
        assert_eq!(r.2, 0, "MT hit a degenerate case: {}", r.0);
        assert_eq!(r.3, 0, "watertight hit a degenerate case: {}", r.0);
    }
    assert!(rows.iter().map(|r| r.1).sum::<usize>() >= 90_000);
}
