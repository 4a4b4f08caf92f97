//! The brute-force engine with analytic shapes (`TriangleSoup::with_analytic`, which `Auto`
//! picks for scenes of at most 64 triangles and 8 analytic shapes) against the BVH on the same
//! rays: the same primitive (and part) and the same t up to rounding, the same occlusion.
//! Scenes: scenes/glass.toml (36 triangles, a mirror and a glass sphere) and
//! scenes/primitives.toml (every analytic kind, a mesh, a plane), traced with the soup
//! explicitly.

use luch::accel::soup::TriangleSoup;
use luch::accel::tracer::{soup_fits, BvhTracer, Tracer};
use luch::accel::TriTest;
use luch::commands::trace::queue_from_rows;
use luch::ray::queue::{HitQueue, NO_HIT};

struct SplitMix(u64);
impl SplitMix {
    fn f(&mut self) -> f32 {
        (luch::kernels::rng::splitmix64(&mut self.0) >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Rays from random points in the scene's box (and from the camera) in random directions,
/// with random finite or infinite tmax, as (N, 8) rows.
fn rays(lo: [f32; 3], hi: [f32; 3], eye: [f32; 3], n: usize, seed: u64) -> Vec<f32> {
    let mut g = SplitMix(seed);
    let mut v = Vec::with_capacity(n * 8);
    for i in 0..n {
        let o = if i % 4 == 0 {
            eye
        } else {
            std::array::from_fn(|a| lo[a] + (hi[a] - lo[a]) * g.f())
        };
        let d: [f32; 3] = loop {
            let d = [2.0 * g.f() - 1.0, 2.0 * g.f() - 1.0, 2.0 * g.f() - 1.0];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            if l > 0.1 && l <= 1.0 {
                break d.map(|x| x / l);
            }
        };
        let ext = (0..3).map(|a| hi[a] - lo[a]).fold(0.0, f32::max);
        let tmax = if i % 3 == 0 {
            f32::INFINITY
        } else {
            ext * g.f()
        };
        v.extend_from_slice(&[o[0], o[1], o[2], d[0], d[1], d[2], 0.0, tmax]);
    }
    v
}

fn check(scene: &str, expect_auto_soup: bool) {
    let (world, _) = luch::load_scene(scene).unwrap();
    assert_eq!(soup_fits(&world), expect_auto_soup, "{scene}");
    assert!(!world.analytic.is_empty(), "{scene} has analytic shapes");
    let soup = TriangleSoup::with_analytic(&world).unwrap();
    let bvh = BvhTracer::new(&world, TriTest::Fast).unwrap();
    let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for p in &world.positions {
        for a in 0..3 {
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let eye = world.camera.eye;
    let n = 40_000;
    let q = queue_from_rows(&rays(lo, hi, eye, n, 0x50_0b), n);
    let (mut hs, mut hb) = (HitQueue::default(), HitQueue::default());
    soup.intersect_closest(&q, &mut hs);
    bvh.intersect_closest(&q, &mut hb);
    let (mut same, mut hits, mut differ) = (0, 0, Vec::new());
    let (mut worst, mut worst_a) = (0.0f64, 0.0f64);
    for i in 0..n {
        if hs.prim[i] == hb.prim[i] {
            same += 1;
            if hs.prim[i] != NO_HIT {
                hits += 1;
                let (a, b) = (hs.t[i] as f64, hb.t[i] as f64);
                let rel = (a - b).abs() / b.abs().max(1e-30);
                if hs.prim[i] as usize >= world.triangles.len() {
                    assert_eq!(hs.u[i], hb.u[i], "{scene} ray {i}: analytic part differs");
                    worst_a = worst_a.max(rel);
                } else {
                    // Both are Möller–Trumbore, with the division in different places: their
                    // t errors scale like u / |cos θ| (θ: the ray to the normal), so compare
                    // rel · |cos θ|, a bound that does not grow at grazing hits.
                    // The error is absolute, in units of the problem's size: the origin's
                    // distance to the corner, the edges and t itself.
                    let k = hs.prim[i] as usize;
                    let nrm = world.normal[k];
                    let d = [q.dx[i], q.dy[i], q.dz[i]];
                    let c = (nrm[0] * d[0] + nrm[1] * d[1] + nrm[2] * d[2]).abs() as f64;
                    let len = |v: [f32; 3]| {
                        ((v[0] as f64).powi(2) + (v[1] as f64).powi(2) + (v[2] as f64).powi(2))
                            .sqrt()
                    };
                    let o = [q.ox[i], q.oy[i], q.oz[i]];
                    let p0 = world.p0[k];
                    let size = len([o[0] - p0[0], o[1] - p0[1], o[2] - p0[2]])
                        + len(world.e1[k])
                        + len(world.e2[k])
                        + b;
                    worst = worst.max((a - b).abs() * c / size);
                }
            }
        } else {
            differ.push(i);
        }
    }
    // Another primitive is allowed only as a tie: both engines report (nearly) the same t (a
    // shared edge, or a shape touching a triangle).
    for &i in &differ {
        let (a, b) = (hs.t[i] as f64, hb.t[i] as f64);
        assert!(
            (a - b).abs() <= 1e-4 * b.abs().max(1e-30),
            "{scene} ray {i}: soup prim {} t {a}, BVH prim {} t {b}",
            hs.prim[i],
            hb.prim[i]
        );
    }
    println!(
        "{scene}: {same} of {n} same primitive ({hits} hits), {} ties, max rel dt {worst:.2e} \
         (triangles: |dt| |cos θ| / size), {worst_a:.2e} (analytic)",
        differ.len()
    );
    assert!(
        hits > n / 4,
        "{scene}: too few hits ({hits}) to say anything"
    );
    assert!(differ.len() < n / 1000, "{scene}: {} ties", differ.len());
    // Triangles: two Möller–Trumbore forms (division deferred or not), whose t errors are
    // a few u times the problem's size (|o − p0| + |e1| + |e2| + t) over |cos θ|. Analytic
    // shapes: the soup uses the packet kernels, single-ray BVH traversal the one-ray ones,
    // twins within the running error bounds of docs/robustness.md (relative t error up to
    // 4.1e-4 on near-tangent rays, case 3).
    assert!(
        worst < 64.0 * f32::EPSILON as f64,
        "{scene}: dt measure {worst} on triangles"
    );
    assert!(
        worst_a < 1e-3,
        "{scene}: max rel dt {worst_a} on analytic shapes"
    );
    let pad = n.div_ceil(luch::kernels::simd::LANES) * luch::kernels::simd::LANES
        + luch::kernels::simd::LANES;
    let (mut os, mut ob) = (vec![0u8; pad], vec![0u8; pad]);
    soup.occluded(&q, &mut os);
    bvh.occluded(&q, &mut ob);
    let disagree = (0..n).filter(|&i| os[i] != ob[i]).count();
    assert!(
        disagree <= differ.len() + n / 10_000,
        "{scene}: {disagree} occlusions differ"
    );
}

#[test]
fn soup_with_analytic_shapes_traces_what_the_bvh_traces() {
    check("scenes/glass.toml", true);
    check("scenes/primitives.toml", false);
}
