//! Case 1 through the BVH (closed meshes, watertight and fast leaves) and case 9's BVH part
//! (the same mesh translated by 1e5: hit ids and t agree within a derived tolerance).

use crate::common::*;
use luch::accel::{BuildOptions, Bvh, TriTest};
use luch::kernels::lanes::Ray1;
use luch::scene::load_mesh;

const NO_HIT: u32 = u32::MAX;

fn build(m: &Mesh) -> Bvh {
    let tris: Vec<[u32; 3]> = m.tri.iter().map(|t| t.map(|i| i as u32)).collect();
    let opts = BuildOptions {
        tri_test: TriTest::Watertight,
        ..BuildOptions::default()
    };
    Bvh::build(&m.v, &tris, |_| true, &opts).0
}

/// A built-in closed mesh (all are star-shaped about the origin with the unit ball… for the
/// sphere and the cube) as a test mesh.
fn builtin(name: &str, inside_r: f64) -> Mesh {
    let bm = load_mesh(name).expect("builtin mesh");
    Mesh {
        name: bm.name.clone(),
        v: bm.positions.clone(),
        tri: bm.triangles.iter().map(|t| t.map(|i| i as usize)).collect(),
        inside: [0.0; 3],
        inside_r,
        hub: None,
    }
}

#[test]
fn case1_bvh_closed_meshes_do_not_leak() {
    let mut g = SplitMix(0x5eed_1001);
    let meshes = [
        (builtin("builtin:sphere-small", 0.5), 100_000),
        (builtin("builtin:cube", 0.8), 100_000),
        (icosphere(4, 3.0, [12.5, -7.25, 3.0]), 100_000),
        (fan64(2.0, [-1.0, 2.0, 0.5]), 100_000),
    ];
    let (mut total, mut wt_miss_total) = (0usize, 0usize);
    for (m, n) in &meshes {
        let bvh = build(m);
        bvh.validate(true).expect("valid BVH");
        let edges = m.edges();
        let (mut wt_miss, mut mt_miss) = (0usize, 0usize);
        for _ in 0..*n {
            let (o, d, tmax, _) = aimed_ray(m, &edges, &mut g);
            let l = len(f64v(d));
            let r = Ray1 {
                o,
                d: normalize32(d),
                tmin: 0.0,
                tmax: (tmax as f64 * l) as f32,
            };
            wt_miss += (bvh.intersect1(&r, TriTest::Watertight).prim == NO_HIT) as usize;
            mt_miss += (bvh.intersect1(&r, TriTest::Fast).prim == NO_HIT) as usize;
        }
        println!(
            "case 1 (BVH) | {:50} | {n} rays | misses: watertight {wt_miss}, fast (MT) {mt_miss}",
            m.name
        );
        total += n;
        wt_miss_total += wt_miss;
    }
    assert!(total >= 400_000);
    assert_eq!(wt_miss_total, 0, "BVH with watertight leaves leaked");
}

/// Case 9 (BVH part). The tolerance: translating by T = (1e5, -1e5, 1e5) rounds every vertex
/// and the ray origin to the f32 grid there (spacing 2^-7 for 65536 ≤ |x| < 131072), so
/// relative to the ray each vertex moves by ≤ 2^-8 + 2^-8 per component, ε = √3·2^-7 in length.
/// Every point of the triangle then moves by ≤ ε, so the hit point along the ray moves by
/// ≤ ε/|cos θ| (θ between ray and normal), and t by that plus both kernels' own errors
/// (≤ γ16·(t + |o - v|) each, the watertight kernel's t being a convex combination of sheared
/// coordinates of size ≤ |o - v|; v - o is exact in the translated frame by Sterbenz's lemma).
/// A different primitive (or hit vs miss) is allowed only where the untranslated hit point lies
/// within ε(1 + 1/|cos θ|) of an edge of its triangle; such rays are counted.
#[test]
fn case9_translation_by_1e5() {
    let mut g = SplitMix(0x5eed_1009);
    let m = builtin("builtin:sphere-small", 0.5);
    let tr = [1e5f64, -1e5, 1e5];
    let moved = Mesh {
        name: "moved".into(),
        v: m.v.iter().map(|p| f32v(add(f64v(*p), tr, 1.0))).collect(),
        tri: m.tri.clone(),
        inside: add(m.inside, tr, 1.0),
        inside_r: m.inside_r,
        hub: None,
    };
    let (b0, b1) = (build(&m), build(&moved));
    let eps = 3f64.sqrt() / 128.0;
    let (mut n, mut hits, mut diff_id, mut max_dt_ratio) = (0usize, 0usize, 0usize, 0f64);
    let mut max_dt = 0f64;
    for _ in 0..100_000 {
        // Camera-like rays from 2.5 … 6 radii away towards the sphere's silhouette.
        let o = f32v(g.unit().map(|x| x * g.range(2.5, 6.0)));
        let target = g.ball().map(|x| x * 1.05);
        let d = f32v(norm(sub(target, f64v(o))));
        let r0 = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let r1 = Ray1 {
            o: f32v(add(f64v(o), tr, 1.0)),
            ..r0
        };
        let h0 = b0.intersect1(&r0, TriTest::Watertight);
        let h1 = b1.intersect1(&r1, TriTest::Watertight);
        n += 1;
        if h0.prim == NO_HIT && h1.prim == NO_HIT {
            continue;
        }
        // The triangle seen by whichever hit (the untranslated one if both).
        let (h, mesh) = if h0.prim != NO_HIT {
            (&h0, &m)
        } else {
            (&h1, &moved)
        };
        let t = mesh.tri[h.prim as usize].map(|i| f64v(mesh.v[i]));
        let e = [sub(t[2], t[1]), sub(t[0], t[2]), sub(t[1], t[0])];
        let nrm = cross(e[2], sub(t[2], t[0]));
        let area2 = len(nrm);
        let cos = (dot(nrm, f64v(d)) / area2).abs();
        let bary = [1.0 - h.u as f64 - h.v as f64, h.u as f64, h.v as f64];
        let edge_dist = (0..3)
            .map(|k| bary[k].abs() * area2 / len(e[k]))
            .fold(f64::INFINITY, f64::min);
        let near_edge = edge_dist <= eps * (1.0 + 1.0 / cos);
        if h0.prim != h1.prim {
            diff_id += 1;
            assert!(
                near_edge,
                "different hit away from an edge: {h0:?} vs {h1:?}"
            );
            continue;
        }
        hits += 1;
        let dt = (h0.t as f64 - h1.t as f64).abs();
        let far = len(sub(t[0], f64v(o))) + len(sub(t[1], f64v(o))) + len(sub(t[2], f64v(o)));
        let tol = eps / cos + 2.0 * gamma(16.0) * (h0.t as f64 + far);
        assert!(dt <= tol, "t {} vs {} (tol {tol:e})", h0.t, h1.t);
        max_dt = max_dt.max(dt);
        max_dt_ratio = max_dt_ratio.max(dt / tol);
    }
    println!(
        "case 9 (BVH) | sphere-small translated by (1e5, -1e5, 1e5) | {n} rays, {hits} same hit, \
         {diff_id} different id or hit/miss (all within eps(1 + 1/cos) of an edge) | max |dt| \
         {max_dt:.2e} (eps = {eps:.2e}), max |dt|/tol {max_dt_ratio:.2}"
    );
    // The vertex rounding (ε ≈ 0.0135) is a third of this mesh's edge length (~0.04), so many
    // hits are near an edge: all such id changes were checked above to be near an edge.
    assert!(hits > n / 2);
}
