//! Traversal against the brute-force f64 reference (luch::accel::reference): every traversal
//! variant (single, packet, auto) × triangle test (fast, watertight) × several build shapes, on
//! more than 100,000 rays over several meshes (random rays in and around the bounds, coherent camera
//! rays in tiles, rays leaving surfaces, and adversarial rays aimed at vertices and edges).
//!
//! What must hold, per ray (see `reference::judge` for the exact rule):
//! - the reported primitive is one the reference hits or may hit, its t within the derived
//!   bound of the exact t (bounds derived in reference.rs from γ(n) counts of the kernels'
//!   roundings), and nothing the reference surely hits lies surely nearer;
//! - a miss only where the reference has no sure hit;
//! - where the reference's nearest is sure and separated from every other candidate by more
//!   than their error bounds, exactly that primitive ("exact"); the rest are "ties"
//!   (the nearest is within its bound of an edge, vertex or the t range, or two candidates'
//!   t overlap, as at shared edges), which are counted, printed and bounded;
//! - any-hit agrees with the closest hit's hit/miss exactly (same kernels, same boxes), and
//!   with the reference's sure hits.

use luch::accel::reference::{brute_force, judge, judge_any, Candidate, Verdict};
use luch::accel::{BuildOptions, Bvh, Preset, Traversal, TriTest};
use luch::integrator::batches::primary_rays;
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::Camera;
use luch_kernels::lanes::Ray1;
use luch_kernels::simd::LANES;
use rayon::prelude::*;

/// SplitMix64 (Steele, Lea & Flood 2014): a fixed-seed generator for test inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
    /// Uniform in [0, 1).
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.f()
    }
    fn unit(&mut self) -> [f32; 3] {
        loop {
            let v = [
                self.range(-1., 1.),
                self.range(-1., 1.),
                self.range(-1., 1.),
            ];
            let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if l > 0.05 && l <= 1.0 {
                return [v[0] / l, v[1] / l, v[2] / l];
            }
        }
    }
}

struct Mesh {
    name: &'static str,
    pos: Vec<[f32; 3]>,
    tri: Vec<[u32; 3]>,
}

impl Mesh {
    fn degenerate(&self, i: usize) -> bool {
        let [a, b, c] = self.tri[i].map(|j| self.pos[j as usize].map(|x| x as f64));
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        n == [0.0; 3]
    }
    fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.pos {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        (lo, hi)
    }
}

/// UV sphere with shared vertices (the pole rows repeat one point: zero-area triangles there).
fn sphere(stacks: u32, slices: u32, c: [f32; 3], r: f32) -> Mesh {
    let mut pos = Vec::new();
    for i in 0..=stacks {
        let th = std::f32::consts::PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let ph = 2.0 * std::f32::consts::PI * j as f32 / slices as f32;
            pos.push([
                c[0] + r * th.sin() * ph.cos(),
                c[1] + r * th.cos(),
                c[2] + r * th.sin() * ph.sin(),
            ]);
        }
    }
    let mut tri = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            let a = i * slices + j;
            let b = i * slices + (j + 1) % slices;
            let (c2, d) = (a + slices, b + slices);
            tri.push([a, c2, b]);
            tri.push([b, c2, d]);
        }
    }
    Mesh {
        name: "sphere",
        pos,
        tri,
    }
}

/// Random heightfield on an n × n grid (every interior edge shared by two triangles).
fn heightfield(n: u32, rng: &mut Rng) -> Mesh {
    let mut pos = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            pos.push([
                i as f32 / n as f32 * 4.0 - 2.0,
                rng.range(-0.3, 0.3),
                j as f32 / n as f32 * 4.0 - 2.0,
            ]);
        }
    }
    let mut tri = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let a = i * (n + 1) + j;
            let (b, c, d) = (a + 1, a + n + 1, a + n + 2);
            tri.push([a, b, c]);
            tri.push([b, d, c]);
        }
    }
    Mesh {
        name: "heightfield",
        pos,
        tri,
    }
}

/// Random triangle soup: overlapping, intersecting triangles of mixed sizes, some slivers.
fn soup(n: usize, rng: &mut Rng) -> Mesh {
    let mut pos = Vec::new();
    let mut tri = Vec::new();
    for i in 0..n {
        let c = [rng.range(-3., 3.), rng.range(-1., 1.), rng.range(-2., 2.)];
        let s = if i % 7 == 0 { 1.5 } else { 0.25 };
        for _ in 0..3 {
            let u = rng.unit();
            pos.push([c[0] + s * u[0], c[1] + s * u[1], c[2] + s * u[2]]);
        }
        if i % 11 == 0 {
            // Sliver: third vertex nearly on the first edge.
            let (a, b) = (pos[3 * i], pos[3 * i + 1]);
            pos[3 * i + 2] = [
                0.5 * (a[0] + b[0]) + 1e-4,
                0.5 * (a[1] + b[1]),
                0.5 * (a[2] + b[2]),
            ];
        }
        let k = 3 * i as u32;
        tri.push([k, k + 1, k + 2]);
    }
    Mesh {
        name: "soup",
        pos,
        tri,
    }
}

/// Random rays in and around the bounds; a quarter with a finite (tmin, tmax) window.
fn random_rays(m: &Mesh, n: usize, rng: &mut Rng) -> Vec<Ray1> {
    let (lo, hi) = m.bounds();
    (0..n)
        .map(|i| {
            let o = [0, 1, 2].map(|a| {
                let e = 0.3 * (hi[a] - lo[a]);
                rng.range(lo[a] - e, hi[a] + e)
            });
            let (tmin, tmax) = if i % 4 == 0 {
                let a = rng.range(0.0, 1.0);
                (a, a + rng.range(0.0, 3.0))
            } else {
                (0.0, f32::INFINITY)
            };
            Ray1 {
                o,
                d: rng.unit(),
                tmin,
                tmax,
            }
        })
        .collect()
}

fn camera_rays(m: &Mesh, w: u32, h: u32) -> Vec<Ray1> {
    let (lo, hi) = m.bounds();
    let q = primary_rays(&Camera::framing(lo, hi, [0.4, 0.8, 1.0], 50.0), w, h);
    queue_rays(&q)
}

/// Rays leaving random surface points, offset along the normal by 1e-4 × the mesh size (to
/// either side), directions uniform in that side's hemisphere.
fn surface_rays(m: &Mesh, keep: &[bool], n: usize, rng: &mut Rng) -> Vec<Ray1> {
    let (lo, hi) = m.bounds();
    let scale = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max);
    let ids: Vec<usize> = (0..m.tri.len()).filter(|&i| keep[i]).collect();
    (0..n)
        .map(|_| {
            let t = ids[(rng.next() % ids.len() as u64) as usize];
            let [a, b, c] = m.tri[t].map(|j| m.pos[j as usize]);
            let (mut u, mut v) = (rng.f(), rng.f());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let p = [0, 1, 2].map(|k| a[k] + u * (b[k] - a[k]) + v * (c[k] - a[k]));
            let e1 = [0, 1, 2].map(|k| b[k] - a[k]);
            let e2 = [0, 1, 2].map(|k| c[k] - a[k]);
            let nn = [
                e1[1] * e2[2] - e1[2] * e2[1],
                e1[2] * e2[0] - e1[0] * e2[2],
                e1[0] * e2[1] - e1[1] * e2[0],
            ];
            let l = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
            let side = if rng.f() < 0.5 { 1.0 } else { -1.0 };
            let nrm = nn.map(|x| side * x / l);
            let mut d = rng.unit();
            let dn = d[0] * nrm[0] + d[1] * nrm[1] + d[2] * nrm[2];
            if dn < 0.0 {
                d = [0, 1, 2].map(|k| d[k] - 2.0 * dn * nrm[k]);
            }
            Ray1 {
                o: [0, 1, 2].map(|k| p[k] + 1e-4 * scale * nrm[k]),
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

/// Adversarial: rays from outside aimed exactly at vertices and edge midpoints.
fn vertex_edge_rays(m: &Mesh, keep: &[bool], n: usize, rng: &mut Rng) -> Vec<Ray1> {
    let (lo, hi) = m.bounds();
    let ids: Vec<usize> = (0..m.tri.len()).filter(|&i| keep[i]).collect();
    (0..n)
        .map(|i| {
            let t = m.tri[ids[(rng.next() % ids.len() as u64) as usize]];
            let target = if i % 2 == 0 {
                m.pos[t[i % 3] as usize]
            } else {
                let (a, b) = (m.pos[t[0] as usize], m.pos[t[1] as usize]);
                [0, 1, 2].map(|k| 0.5 * (a[k] + b[k]))
            };
            let u = rng.unit();
            let r = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f32, f32::max) * 2.0;
            let o = [0, 1, 2].map(|k| target[k] + r * u[k]);
            Ray1 {
                o,
                d: [0, 1, 2].map(|k| target[k] - o[k]),
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

fn queue_rays(q: &RayQueue) -> Vec<Ray1> {
    (0..q.len())
        .map(|i| Ray1 {
            o: [q.ox[i], q.oy[i], q.oz[i]],
            d: [q.dx[i], q.dy[i], q.dz[i]],
            tmin: q.tmin[i],
            tmax: q.tmax[i],
        })
        .collect()
}

fn to_queue(rays: &[Ray1]) -> RayQueue {
    let mut q = RayQueue::with_capacity(rays.len());
    for (i, r) in rays.iter().enumerate() {
        q.push(r.o, r.d, r.tmin, r.tmax, i as u32);
    }
    q
}

#[derive(Default, Debug, Clone, Copy)]
struct Counts {
    exact: usize,
    tie: usize,
    wrong: usize,
}

/// Trace `rays` with every variant of `bvh` and judge each result against `cands`.
fn check(
    label: &str,
    bvh: &Bvh,
    rays: &[Ray1],
    cands: &[Vec<Candidate>],
    test: TriTest,
    max_tie_frac: f64,
) {
    let q = to_queue(rays);
    for mode in Traversal::ALL {
        let mut hits = HitQueue::default();
        bvh.intersect_with(&q, &mut hits, mode, test);
        assert_eq!(hits.len(), rays.len());
        let mut c = Counts::default();
        let mut first_wrong = None;
        for (i, cand) in cands.iter().enumerate() {
            match judge(cand, hits.prim[i], hits.t[i]) {
                Verdict::Exact => c.exact += 1,
                Verdict::Tie => c.tie += 1,
                Verdict::Wrong => {
                    c.wrong += 1;
                    first_wrong.get_or_insert(i);
                }
            }
            if hits.prim[i] == NO_HIT {
                assert_eq!(hits.t[i], f32::INFINITY);
            }
        }
        let mut occ = vec![0u8; rays.len()];
        bvh.occluded_with(&q, &mut occ, mode, test);
        let mut any_mismatch = 0;
        let mut any_wrong = 0;
        for i in 0..rays.len() {
            if (occ[i] == 1) != (hits.prim[i] != NO_HIT) {
                any_mismatch += 1;
            }
            if judge_any(&cands[i], occ[i] == 1) == Verdict::Wrong {
                any_wrong += 1;
            }
        }
        println!(
            "{label:<34} {test:?}/{mode:?}: {} rays, exact {}, ties {}, wrong {}; any-hit \
             mismatches {any_mismatch}, wrong {any_wrong}",
            rays.len(),
            c.exact,
            c.tie,
            c.wrong
        );
        if let Some(i) = first_wrong {
            panic!(
                "{label} {test:?}/{mode:?}: ray {i} {:?} got prim {} t {}; reference {:?}",
                rays[i], hits.prim[i], hits.t[i], cands[i]
            );
        }
        assert_eq!(
            any_mismatch, 0,
            "{label} {test:?}/{mode:?}: any-hit vs closest"
        );
        assert_eq!(
            any_wrong, 0,
            "{label} {test:?}/{mode:?}: any-hit vs reference"
        );
        let bound = (max_tie_frac * rays.len() as f64).ceil() as usize;
        assert!(
            c.tie <= bound,
            "{label} {test:?}/{mode:?}: {} ties > bound {bound}",
            c.tie
        );
    }
}

fn configs() -> Vec<(&'static str, BuildOptions)> {
    let d = BuildOptions::default();
    vec![
        ("default", d),
        (
            "b4-l4-pure-packet",
            BuildOptions {
                branch: 4,
                leaf: 4,
                packet_threshold: 0,
                preset: Preset::FastBuild,
                ..d
            },
        ),
        (
            "bLANES-lLANES-all-fallback",
            BuildOptions {
                branch: LANES,
                leaf: LANES,
                packet_threshold: LANES,
                preset: Preset::SlowBuild,
                ..d
            },
        ),
    ]
}

fn run_mesh(m: &Mesh, sets: Vec<(&str, Vec<Ray1>, f64)>) {
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    for test in [TriTest::Fast, TriTest::Watertight] {
        let refs: Vec<Vec<Vec<Candidate>>> = sets
            .iter()
            .map(|(_, rays, _)| {
                rays.par_iter()
                    .map(|r| brute_force(&m.pos, &m.tri, |i| keep[i], r, test))
                    .collect()
            })
            .collect();
        for (cname, opts) in configs() {
            let (bvh, stats) = Bvh::build(&m.pos, &m.tri, |i| keep[i], &opts);
            bvh.validate(opts.preset.params().pre_split).unwrap();
            if !opts.preset.params().pre_split {
                let mut p = bvh.prims();
                p.sort_unstable();
                let want: Vec<u32> = (0..m.tri.len() as u32)
                    .filter(|&i| keep[i as usize])
                    .collect();
                assert_eq!(p, want, "every kept triangle exactly once");
            }
            assert!(stats.bytes_per_triangle > 0.0 && stats.bytes_per_triangle < 200.0);
            for ((sname, rays, tie), cands) in sets.iter().zip(&refs) {
                check(
                    &format!("{}/{cname}/{sname}", m.name),
                    &bvh,
                    rays,
                    cands,
                    test,
                    *tie,
                );
            }
        }
    }
}

// Tie bounds: sets of generic rays may tie only where a ray passes within the error bound
// (≲ 1e-5 of a triangle's size) of an edge or where surfaces meet, so a handful per 10k; the
// bound is 1 % (two orders above what is measured, printed by the test). Rays aimed exactly at
// vertices and edges tie by construction: bound 100 %, only "wrong" is checked there.

#[test]
fn sphere_matches_reference() {
    let mut rng = Rng(0x5eed_0001);
    let m = sphere(24, 32, [0.3, -0.2, 0.1], 1.5);
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    let sets = vec![
        ("random", random_rays(&m, 15_000, &mut rng), 0.01),
        ("camera", camera_rays(&m, 128, 96), 0.01),
        ("surface", surface_rays(&m, &keep, 12_000, &mut rng), 0.01),
        (
            "vertex-edge",
            vertex_edge_rays(&m, &keep, 3_000, &mut rng),
            1.0,
        ),
    ];
    run_mesh(&m, sets);
}

#[test]
fn heightfield_matches_reference() {
    let mut rng = Rng(0x5eed_0002);
    let m = heightfield(24, &mut rng);
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    let sets = vec![
        ("random", random_rays(&m, 15_000, &mut rng), 0.01),
        ("camera", camera_rays(&m, 128, 96), 0.01),
        ("surface", surface_rays(&m, &keep, 12_000, &mut rng), 0.01),
        (
            "vertex-edge",
            vertex_edge_rays(&m, &keep, 3_000, &mut rng),
            1.0,
        ),
    ];
    run_mesh(&m, sets);
}

#[test]
fn soup_matches_reference() {
    let mut rng = Rng(0x5eed_0003);
    let m = soup(800, &mut rng);
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    let sets = vec![
        ("random", random_rays(&m, 15_000, &mut rng), 0.01),
        ("camera", camera_rays(&m, 96, 64), 0.01),
        ("surface", surface_rays(&m, &keep, 8_000, &mut rng), 0.01),
    ];
    run_mesh(&m, sets);
}

fn trace_all(bvh: &Bvh, rays: &[Ray1]) -> Vec<(Vec<u32>, Vec<f32>, Vec<u8>)> {
    let q = to_queue(rays);
    let mut out = Vec::new();
    for test in [TriTest::Fast, TriTest::Watertight] {
        for mode in Traversal::ALL {
            let mut hits = HitQueue::default();
            bvh.intersect_with(&q, &mut hits, mode, test);
            let mut occ = vec![7u8; rays.len()];
            bvh.occluded_with(&q, &mut occ, mode, test);
            out.push((
                hits.prim[..rays.len()].to_vec(),
                hits.t[..rays.len()].to_vec(),
                occ,
            ));
        }
    }
    out
}

#[test]
fn empty_single_and_degenerate_meshes() {
    let mut rng = Rng(0x5eed_0004);
    let rays: Vec<Ray1> = (0..LANES * 5 + 3)
        .map(|_| Ray1 {
            o: [rng.range(-2., 2.), rng.range(-2., 2.), -3.0],
            d: [rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), 1.0],
            tmin: 0.0,
            tmax: f32::INFINITY,
        })
        .collect();
    // Empty mesh: everything misses.
    let (bvh, stats) = Bvh::build(&[], &[], |_| true, &BuildOptions::default());
    assert_eq!(stats.kept_triangles, 0);
    bvh.validate(false).unwrap();
    for (p, t, o) in trace_all(&bvh, &rays) {
        assert!(p.iter().all(|&x| x == NO_HIT) && t.iter().all(|&x| x == f32::INFINITY));
        assert!(o.iter().all(|&x| x == 0));
    }
    // One big triangle covering the rays' footprint at z = 0: everything hits it at t = 3 / dz.
    let pos = vec![[-10.0, -10.0, 0.0], [10.0, -10.0, 0.0], [0.0, 10.0, 0.0]];
    let (bvh, _) = Bvh::build(&pos, &[[0, 1, 2]], |_| true, &BuildOptions::default());
    for (p, t, o) in trace_all(&bvh, &rays) {
        assert!(p.iter().all(|&x| x == 0));
        for (r, &t) in rays.iter().zip(&t) {
            assert!((t - 3.0 / r.d[2]).abs() <= 1e-5 * t, "{t}");
        }
        assert!(o.iter().all(|&x| x == 1));
    }
    // All-degenerate mesh offered to the build: zero-area triangles are dropped whatever
    // `keep` says (the watertight test may report hits on collinear ones), so nothing hits.
    let pos = vec![[0.0; 3], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.5, 0.5, 0.0]];
    let tris = vec![[0, 1, 2], [3, 3, 3], [0, 0, 1], [1, 2, 0]];
    let (bvh, stats) = Bvh::build(&pos, &tris, |_| true, &BuildOptions::default());
    assert_eq!(stats.kept_triangles, 0);
    let towards: Vec<Ray1> = (0..LANES * 2)
        .map(|i| Ray1 {
            o: [i as f32 / LANES as f32, 0.0, -1.0],
            d: [0.0, 0.0, 1.0],
            tmin: 0.0,
            tmax: f32::INFINITY,
        })
        .collect();
    for (p, _, o) in trace_all(&bvh, &towards) {
        assert!(p.iter().all(|&x| x == NO_HIT) && o.iter().all(|&x| x == 0));
    }
}

#[test]
fn nan_and_zero_directions_miss_without_panic() {
    let m = sphere(8, 12, [0.0; 3], 1.0);
    let (bvh, _) = Bvh::build(
        &m.pos,
        &m.tri,
        |i| !m.degenerate(i),
        &BuildOptions::default(),
    );
    let bad = [
        [0.0, 0.0, 0.0],
        [f32::NAN, 0.0, 1.0],
        [f32::NAN; 3],
        [0.0, f32::NAN, 0.0],
        [-0.0, 0.0, -0.0],
    ];
    let mut rays = Vec::new();
    for i in 0..LANES * 3 {
        rays.push(Ray1 {
            o: [0.0, 0.0, -3.0],
            d: bad[i % bad.len()],
            tmin: 0.0,
            tmax: f32::INFINITY,
        });
    }
    // And NaN / empty intervals on a good direction, and a NaN origin.
    rays.push(Ray1 {
        o: [0.0, 0.0, -3.0],
        d: [0.0, 0.0, 1.0],
        tmin: f32::NAN,
        tmax: f32::INFINITY,
    });
    rays.push(Ray1 {
        o: [0.0, 0.0, -3.0],
        d: [0.0, 0.0, 1.0],
        tmin: 0.0,
        tmax: f32::NAN,
    });
    rays.push(Ray1 {
        o: [0.0, 0.0, -3.0],
        d: [0.0, 0.0, 1.0],
        tmin: 5.0,
        tmax: 1.0,
    });
    rays.push(Ray1 {
        o: [f32::NAN, 0.0, -3.0],
        d: [0.0, 0.0, 1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    });
    for (p, t, o) in trace_all(&bvh, &rays) {
        assert!(p.iter().all(|&x| x == NO_HIT), "{p:?}");
        assert!(t.iter().all(|&x| x == f32::INFINITY));
        assert!(o.iter().all(|&x| x == 0), "{o:?}");
    }
}

/// Process CPU seconds (user + system) from /proc/self/stat: throughput per CPU second is far
/// less sensitive than wall time to other processes sharing the machine.
#[cfg(debug_assertions)]
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let after = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = after.split_whitespace().collect();
    let tick = 100.0; // USER_HZ on Linux
    match (f.get(11), f.get(12)) {
        (Some(u), Some(s)) => {
            (u.parse::<f64>().unwrap_or(0.0) + s.parse::<f64>().unwrap_or(0.0)) / tick
        }
        _ => 0.0,
    }
}

/// The build/traversal sweep behind docs/accel-sweep.md (not part of the normal run):
/// `LUCH_SWEEP="builtin:sphere builtin:knot" cargo test --test traversal sweep -- --ignored
/// --nocapture`. One worker thread; per configuration: build split and bytes per triangle,
/// per ray kind and variant the node visits and leaf tests per ray (debug counters) and Mrays
/// per CPU second.
// The sweep reads the traversal counters, which exist only with debug assertions (the test
// profile): a release test build leaves it out rather than failing to compile.
#[cfg(debug_assertions)]
#[test]
#[ignore]
fn sweep() {
    use luch::integrator::batches::make_batches;
    let meshes = std::env::var("LUCH_SWEEP").unwrap_or_else(|_| "builtin:sphere".into());
    let size: u32 = std::env::var("LUCH_SWEEP_SIZE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    let grid = std::env::var("LUCH_SWEEP_GRID").unwrap_or_else(|_| "shape".into());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    for spec in meshes.split_whitespace() {
        let mesh = luch::scene::load_mesh(spec).unwrap();
        let d = BuildOptions::default();
        let mut cfgs = Vec::new();
        match grid.as_str() {
            "preset" => {
                for p in Preset::ALL {
                    cfgs.push(BuildOptions { preset: p, ..d });
                }
            }
            "one" => cfgs.push(d),
            "threshold" => {
                for t in [0, 1, 2, 4, 6, 8, 12, 16] {
                    if t <= LANES {
                        cfgs.push(BuildOptions {
                            packet_threshold: t,
                            ..d
                        });
                    }
                }
            }
            _ => {
                for b in [4, 8, 16] {
                    for l in [4, 8, 16] {
                        if b <= LANES && l <= LANES {
                            cfgs.push(BuildOptions {
                                branch: b,
                                leaf: l,
                                ..d
                            });
                        }
                    }
                }
            }
        }
        for o in cfgs {
            let (bvh, st) = pool.install(|| {
                Bvh::build(
                    &mesh.positions,
                    &mesh.triangles,
                    |i| !mesh.is_degenerate(i),
                    &o,
                )
            });
            let b = pool.install(|| make_batches(&mesh, &bvh, size, size));
            print!(
                "{spec} {} b{} l{} thr{}: obvhs {:.2}s flatten {:.2}s {:.1} B/tri |",
                o.preset.name(),
                st.branch,
                st.leaf,
                o.packet_threshold,
                st.obvhs_time.as_secs_f64(),
                st.flatten_time.as_secs_f64(),
                st.bytes_per_triangle
            );
            for (kind, q, shadow) in [
                ("pri", &b.primary, false),
                ("dif", &b.diffuse, false),
                ("sha", &b.shadow, true),
            ] {
                for mode in [Traversal::Single, Traversal::Packet, Traversal::Auto] {
                    let mut hits = HitQueue::default();
                    let mut occ = vec![0u8; q.len()];
                    luch::accel::counters::take();
                    let c0 = cpu_seconds();
                    let reps = 3;
                    pool.install(|| {
                        for _ in 0..reps {
                            if shadow {
                                bvh.occluded(q, &mut occ, mode);
                            } else {
                                bvh.intersect(q, &mut hits, mode);
                            }
                        }
                    });
                    let cpu = (cpu_seconds() - c0).max(0.01);
                    let c = luch::accel::counters::take();
                    let n = (q.len() * reps) as f64;
                    print!(
                        " {kind}/{}: {:.1} Mr/cpu-s n{:.1} l{:.1} pn{:.2} pt{:.1} fb{:.2} |",
                        mode.name(),
                        n / cpu / 1e6,
                        c[0] as f64 / n,
                        c[1] as f64 / n,
                        c[2] as f64 / n,
                        c[3] as f64 / n,
                        c[4] as f64 / n
                    );
                }
            }
            println!();
        }
    }
}

/// Every hit (t, prim, u, v bits) and occlusion answer of `mode` equals `Single`'s.
fn assert_bitwise_as_single(label: &str, bvh: &Bvh, rays: &[Ray1], mode: Traversal) {
    let q = to_queue(rays);
    for test in [TriTest::Fast, TriTest::Watertight] {
        let (mut a, mut b) = (HitQueue::default(), HitQueue::default());
        bvh.intersect_with(&q, &mut a, Traversal::Single, test);
        bvh.intersect_with(&q, &mut b, mode, test);
        let (mut oa, mut ob) = (vec![7u8; rays.len()], vec![9u8; rays.len()]);
        bvh.occluded_with(&q, &mut oa, Traversal::Single, test);
        bvh.occluded_with(&q, &mut ob, mode, test);
        for i in 0..rays.len() {
            let ha = (
                a.t[i].to_bits(),
                a.prim[i],
                a.u[i].to_bits(),
                a.v[i].to_bits(),
            );
            let hb = (
                b.t[i].to_bits(),
                b.prim[i],
                b.u[i].to_bits(),
                b.v[i].to_bits(),
            );
            assert_eq!(ha, hb, "{label} {test:?} ray {i}: {:?}", rays[i]);
            assert_eq!(oa[i], ob[i], "{label} {test:?} occlusion of ray {i}");
        }
        // Real coverage: both hits and misses (on the larger batches).
        let hits = a.prim[..rays.len()]
            .iter()
            .filter(|&&p| p != NO_HIT)
            .count();
        assert!(
            rays.len() < 1000 || (hits > rays.len() / 10 && hits < rays.len()),
            "{label}: {hits} hits"
        );
    }
}

// The interleaved walks (`Traversal::Stream`) run the same visits as single-ray traversal, so
// they must give the same bits, whatever the mix of rays in flight: overlapping triangles
// (ties), slivers, rays aimed at vertices and edges, finite windows, NaN and zero directions,
// batch sizes that are not multiples of LANES, of the pending buffer or of the task chunk.
#[test]
fn stream_equals_single_bit_for_bit() {
    let mut rng = Rng(0x5eed_57ea);
    let m = soup(3000, &mut rng);
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    let mut rays = random_rays(&m, 9_000, &mut rng);
    rays.extend(vertex_edge_rays(&m, &keep, 3_000, &mut rng));
    rays.extend(surface_rays(&m, &keep, 3_000, &mut rng));
    for (i, r) in rays.iter_mut().enumerate().step_by(97) {
        match i % 3 {
            0 => r.d = [f32::NAN, 0.0, 1.0],
            1 => r.d = [0.0; 3],
            _ => r.tmax = r.tmin,
        }
    }
    for (name, opts) in configs() {
        let (bvh, _) = Bvh::build(&m.pos, &m.tri, |i| keep[i], &opts);
        for n in [rays.len(), 1, LANES + 3, 1031, 2 * 1024 + 5] {
            assert_bitwise_as_single(
                &format!("soup/{name}/{n}"),
                &bvh,
                &rays[..n.min(rays.len())],
                Traversal::Stream,
            );
        }
        // Auto streams closest hits only on trees larger than the last-level cache; either way
        // its single rays agree with packets' and Single's (checked against brute force above).
        assert!(!bvh.exceeds_cache(), "a 3000-triangle tree fits any cache");
    }
}

// Octant groups (`Traversal::Group`) visit nodes in another order than single rays but run the
// same box and triangle kernels on every ray, so occlusion answers and nearest distances must
// be bit-identical; only which of two triangles at exactly the same distance is reported may
// differ (the visit order decides ties). Rays of every octant are mixed (with ±0 direction
// components, NaN and zero directions, empty intervals) so that bins fill, flush part-full at a
// chunk's end and hold axis-parallel rays whose octant comes from a -0.0.
#[test]
fn group_matches_single() {
    let mut rng = Rng(0x6e0c_7a11);
    let m = soup(3000, &mut rng);
    let keep: Vec<bool> = (0..m.tri.len()).map(|i| !m.degenerate(i)).collect();
    let mut rays = random_rays(&m, 9_000, &mut rng);
    rays.extend(vertex_edge_rays(&m, &keep, 3_000, &mut rng));
    rays.extend(surface_rays(&m, &keep, 3_000, &mut rng));
    for (i, r) in rays.iter_mut().enumerate().step_by(53) {
        match i % 5 {
            0 => r.d = [f32::NAN, 0.0, 1.0],
            1 => r.d = [0.0; 3],
            2 => r.tmax = r.tmin,
            3 => r.d[0] = -0.0,
            _ => r.d[1] = 0.0,
        }
    }
    let octants: std::collections::HashSet<usize> = rays
        .iter()
        .map(|r| {
            (0..3)
                .map(|a| ((1.0 / r.d[a]) < 0.0) as usize)
                .fold(0, |o, b| o * 2 + b)
        })
        .collect();
    assert_eq!(octants.len(), 8, "rays of every octant");
    for (name, opts) in configs() {
        let (bvh, _) = Bvh::build(&m.pos, &m.tri, |i| keep[i], &opts);
        for n in [rays.len(), 1, LANES + 3, 33, 1031, 2 * 1024 + 5] {
            let rays = &rays[..n.min(rays.len())];
            let q = to_queue(rays);
            for test in [TriTest::Fast, TriTest::Watertight] {
                let label = format!("soup/{name}/{n}/{test:?}");
                let (mut a, mut b) = (HitQueue::default(), HitQueue::default());
                bvh.intersect_with(&q, &mut a, Traversal::Single, test);
                bvh.intersect_with(&q, &mut b, Traversal::Group, test);
                let (mut oa, mut ob) = (vec![7u8; rays.len()], vec![9u8; rays.len()]);
                bvh.occluded_with(&q, &mut oa, Traversal::Single, test);
                bvh.occluded_with(&q, &mut ob, Traversal::Group, test);
                let mut ties = 0;
                for i in 0..rays.len() {
                    assert_eq!(oa[i], ob[i], "{label} occlusion of ray {i}: {:?}", rays[i]);
                    assert_eq!(
                        a.t[i].to_bits(),
                        b.t[i].to_bits(),
                        "{label} t of ray {i}: {:?}",
                        rays[i]
                    );
                    assert_eq!(a.prim[i] == NO_HIT, b.prim[i] == NO_HIT, "{label} ray {i}");
                    if a.prim[i] == b.prim[i] {
                        assert_eq!(
                            (a.u[i].to_bits(), a.v[i].to_bits()),
                            (b.u[i].to_bits(), b.v[i].to_bits()),
                            "{label} u, v of ray {i}"
                        );
                    } else {
                        ties += 1;
                    }
                }
                // Exact ties need rays through shared edges or overlapping triangles: rare.
                assert!(ties * 200 <= rays.len().max(200), "{label}: {ties} ties");
            }
        }
    }
}
