//! Analytic shapes and triangles in one BVH (luch::accel::analytic, `Bvh::build_scene`).
//!
//! What must hold:
//! - closest hit of every traversal mode (single, packet, auto; `intersect`, `intersect_with`
//!   both triangle tests, `intersect1`) equals a brute force over all primitives with the SAME
//!   per-primitive functions (the triangle lane kernel on one lane, `AnalyticSet::hit1`): same
//!   prim and bit-identical t, except exact ties (several primitives at the same t), which
//!   are counted, printed and bounded. Traversal only culls by conservative boxes and shrinks
//!   tmax, and the kernels' t does not depend on tmax, so nothing else may differ.
//! - analytic hits carry u = part, v = 0; any hit == "closest hit found" exactly;
//! - the shape kernels reached through the set agree with the f64 twins
//!   (luch_kernels::reference::shape_quadric) within the bound derived at `twin_t_bound`;
//! - a triangle-only scene never calls an analytic kernel (debug counter stays 0), and traces
//!   the same with `build` and `build_scene` (empty set);
//! - `validate` passes, including its analytic-leaf checks.

use luch::accel::analytic::{AnalyticKind, AnalyticSet};
use luch::accel::{BuildOptions, Bvh, Preset, Traversal, TriTest};
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::desc::Affine;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::reference::shape_quadric::{cone_hit_ref, sphere_hit_ref};
use luch_kernels::simd::{self as s, LANES};
use luch_kernels::triangle::mt_1xn;
use luch_kernels::watertight::{wt_1xn, WtRay1};
use rayon::prelude::*;
use std::sync::Mutex;

/// The analytic counter is global: tests of this file run one at a time.
static SERIAL: Mutex<()> = Mutex::new(());

/// SplitMix64 (Steele, Lea & Flood 2014): fixed-seed test inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
    fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [0; 3].map(|_| self.range(-1.0, 1.0));
            let l = norm(v);
            if l > 0.05 && l <= 1.0 {
                return v.map(|x| x / l);
            }
        }
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
fn f32s(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

/// A random rotation (Gram–Schmidt of two random directions) times `scale` per local axis,
/// optionally sheared, then translated.
fn random_map(rng: &mut Rng, scale: [f64; 3], shear: bool, at: [f64; 3]) -> Affine {
    let a = rng.unit();
    let mut b = rng.unit();
    let ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    b = [0, 1, 2].map(|i| b[i] - ab * a[i]);
    let bl = norm(b);
    if bl < 1e-3 {
        return random_map(rng, scale, shear, at);
    }
    b = b.map(|x| x / bl);
    let c = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    // Columns a, b, c scaled: linear = R · S (· H).
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        m[i] = [a[i] * scale[0], b[i] * scale[1], c[i] * scale[2]];
    }
    let mut lin = Affine {
        linear: m,
        translation: at,
    };
    if shear {
        let h = Affine {
            linear: [
                [1.0, rng.range(-0.8, 0.8), rng.range(-0.8, 0.8)],
                [0.0, 1.0, rng.range(-0.8, 0.8)],
                [0.0, 0.0, 1.0],
            ],
            translation: [0.0; 3],
        };
        lin = lin.then_after(&h);
    }
    lin
}

struct Scene {
    positions: Vec<[f32; 3]>,
    triangles: Vec<[u32; 3]>,
    keep: Vec<bool>,
    set: AnalyticSet,
    /// Local → world of each shape (to aim rays from inside).
    maps: Vec<Affine>,
}

/// A few hundred shapes of every kind in [-10, 10]³, two planes, and a holed icosphere mesh.
fn scene(rng: &mut Rng) -> Scene {
    let mut set = AnalyticSet::new();
    let mut maps = Vec::new();
    let mut add = |set: &mut AnalyticSet, kind, m: Affine, poly: &[[f32; 2]]| {
        set.push(kind, &m, poly).expect("valid shape");
        maps.push(m);
    };
    for i in 0..360 {
        let at = [0; 3].map(|_| rng.range(-10.0, 10.0));
        let r = rng.range(0.2, 1.2);
        match i % 9 {
            0 => add(
                &mut set,
                AnalyticKind::Sphere,
                random_map(rng, [r; 3], false, at),
                &[],
            ),
            1 => {
                let sc = [0; 3].map(|_| rng.range(0.1, 1.5));
                add(
                    &mut set,
                    AnalyticKind::Sphere,
                    random_map(rng, sc, false, at),
                    &[],
                );
            }
            2 | 3 => {
                let (r0, r1) = match rng.below(3) {
                    0 => (1.0, 1.0),                                               // cylinder
                    1 => (rng.range(0.2, 1.0) as f32, 0.0),                        // cone
                    _ => (rng.range(0.0, 1.0) as f32, rng.range(0.2, 1.0) as f32), // frustum
                };
                let caps = rng.below(4) as u32;
                let sc = [r, r, rng.range(0.3, 2.0)];
                let kind = AnalyticKind::Cone { r0, r1, caps };
                add(&mut set, kind, random_map(rng, sc, false, at), &[]);
            }
            4 | 5 => {
                let sc = [0; 3].map(|_| rng.range(0.1, 1.0));
                let shear = i % 9 == 5;
                add(
                    &mut set,
                    AnalyticKind::Box,
                    random_map(rng, sc, shear, at),
                    &[],
                );
            }
            6 => add(
                &mut set,
                AnalyticKind::Disk,
                random_map(rng, [r; 3], false, at),
                &[],
            ),
            _ => {
                // Star-shaped (concave for alternating radii) or self-overlapping polygons.
                let n = 3 + rng.below(10);
                let over = rng.below(4) == 0;
                let poly: Vec<[f32; 2]> = (0..n)
                    .map(|j| {
                        let turns = if over { 2.0 } else { 1.0 };
                        let a = turns * std::f64::consts::TAU * j as f64 / n as f64;
                        let rr = if j % 2 == 0 { 1.0 } else { rng.range(0.3, 1.0) };
                        [(rr * a.cos()) as f32, (rr * a.sin()) as f32]
                    })
                    .collect();
                let kind = AnalyticKind::Polygon { first: 0, count: 0 };
                add(&mut set, kind, random_map(rng, [r; 3], false, at), &poly);
            }
        }
    }
    // Two planes outside the shapes' region: a slightly tilted floor below it and a sheared
    // wall (local z → world −x) beside it.
    let floor = Affine {
        linear: [[1.0, 0.0, 0.05], [0.0, 1.0, -0.03], [0.0, 0.0, 1.0]],
        translation: [0.0, 0.0, -12.0],
    };
    add(&mut set, AnalyticKind::Plane, floor, &[]);
    let wall = Affine {
        linear: [[0.0, 0.3, -1.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]],
        translation: [16.0, 1.0, 0.0],
    };
    add(&mut set, AnalyticKind::Plane, wall, &[]);
    let mesh = luch::scene::procedural::builtin("sphere-small").expect("built-in mesh");
    let positions: Vec<[f32; 3]> = mesh
        .positions
        .iter()
        .map(|p| [p[0] * 4.0 + 2.0, p[1] * 4.0 - 1.0, p[2] * 4.0 + 0.5])
        .collect();
    // Every 4th triangle: a holed shell of 5,120 triangles (rays get in and out).
    let keep: Vec<bool> = (0..mesh.triangles.len()).map(|i| i % 4 == 0).collect();
    Scene {
        positions,
        triangles: mesh.triangles,
        keep,
        set,
        maps,
    }
}

fn ray(o: [f64; 3], d: [f64; 3], tmin: f32, tmax: f32) -> Ray1 {
    Ray1 {
        o: f32s(o),
        d: f32s(d),
        tmin,
        tmax,
    }
}

/// Coherent camera rays (row-major, so each LANES group is a short scanline), random rays in
/// and around the scene with long and short extents, and rays from inside shapes.
fn rays(sc: &Scene, rng: &mut Rng) -> Vec<Ray1> {
    let mut out = Vec::new();
    let (w, h) = (200, 200);
    let eye = [24.0, -18.0, 9.0];
    let fwd = [-eye[0], -eye[1], -eye[2]].map(|x: f64| x / norm(eye));
    let right = [fwd[1], -fwd[0], 0.0].map(|x| x / norm([fwd[1], -fwd[0], 0.0]));
    let up = [
        right[1] * fwd[2] - right[2] * fwd[1],
        right[2] * fwd[0] - right[0] * fwd[2],
        right[0] * fwd[1] - right[1] * fwd[0],
    ];
    for y in 0..h {
        for x in 0..w {
            let (u, v) = (
                (x as f64 + 0.5) / w as f64 - 0.5,
                (y as f64 + 0.5) / h as f64 - 0.5,
            );
            let d = [0, 1, 2].map(|i| fwd[i] + 0.9 * (u * right[i] + v * up[i]));
            out.push(ray(eye, d, 0.0, f32::INFINITY));
        }
    }
    for i in 0..40_000 {
        let o = [0; 3].map(|_| rng.range(-14.0, 14.0));
        let d = rng.unit().map(|x| x * rng.range(0.1, 3.0));
        let tmax = if i % 4 == 0 {
            rng.range(0.5, 10.0) as f32
        } else {
            f32::INFINITY
        };
        out.push(ray(o, d, 0.0, tmax));
    }
    // Aimed at the mesh shell (centre (2, -1, 0.5), radius 4) from around the scene.
    for _ in 0..10_000 {
        let o = [0; 3].map(|_| rng.range(-14.0, 14.0));
        let c = rng.unit();
        let target = [2.0 + 4.0 * c[0], -1.0 + 4.0 * c[1], 0.5 + 4.0 * c[2]];
        out.push(ray(
            o,
            [0, 1, 2].map(|a| target[a] - o[a]),
            0.0,
            f32::INFINITY,
        ));
    }
    for _ in 0..30_000 {
        let k = rng.below(sc.maps.len());
        let m = &sc.maps[k];
        // A local point inside (or, for flat shapes, on) the canonical shape.
        let p = match sc.set.kind(k as u32) {
            AnalyticKind::Cone { .. } => [0.0, 0.0, rng.range(0.1, 0.9)],
            AnalyticKind::Plane | AnalyticKind::Disk | AnalyticKind::Polygon { .. } => {
                [rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 0.0]
            }
            _ => rng.unit().map(|x| x * 0.5),
        };
        out.push(ray(m.point(p), rng.unit(), 0.0, f32::INFINITY));
    }
    out
}

fn to_queue(rays: &[Ray1]) -> RayQueue {
    let mut q = RayQueue::with_capacity(rays.len());
    for (i, r) in rays.iter().enumerate() {
        q.push(r.o, r.d, r.tmin, r.tmax, i as u32);
    }
    q
}

/// A brute-force closest hit: t, prim, u, v, and every prim at exactly that t.
#[derive(Clone, Debug)]
struct Want {
    t: f32,
    prim: u32,
    u: f32,
    v: f32,
    at_t: Vec<u32>,
}

/// Brute-force closest hit over every kept triangle and every shape.
fn brute(sc: &Scene, r: &Ray1, test: TriTest) -> Want {
    let mut best = Want {
        t: f32::INFINITY,
        prim: NO_HIT,
        u: 0.0,
        v: 0.0,
        at_t: Vec::new(),
    };
    let mut offer = |t: f32, p: u32, u: f32, v: f32| {
        if t < best.t {
            best = Want {
                t,
                prim: p,
                u,
                v,
                at_t: vec![p],
            };
        } else if t == best.t {
            best.at_t.push(p);
        }
    };
    let splat = RayLanes::splat(r);
    let wt = WtRay1::new(r);
    let one = s::mask_first(1);
    for (i, tri) in sc.triangles.iter().enumerate() {
        if !sc.keep[i] {
            continue;
        }
        let [a, b, c] = tri.map(|j| sc.positions[j as usize]);
        let h = match test {
            TriTest::Fast => {
                let sub = |p: [f32; 3], q: [f32; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                mt_1xn(
                    &splat,
                    &V3::splat(a),
                    &V3::splat(sub(b, a)),
                    &V3::splat(sub(c, a)),
                    one,
                )
            }
            TriTest::Watertight => wt_1xn(&wt, &V3::splat(a), &V3::splat(b), &V3::splat(c), one),
        };
        if s::lane_true(h.mask, 0) {
            offer(s::lane(h.t, 0), i as u32, s::lane(h.u, 0), s::lane(h.v, 0));
        }
    }
    let base = sc.triangles.len() as u32;
    for k in 0..sc.set.len() as u32 {
        if let Some((t, part)) = sc.set.hit1(k, r) {
            offer(t, base + k, part as f32, 0.0);
        }
    }
    best
}

#[derive(Default, Debug)]
struct Tally {
    hits: usize,
    analytic_hits: usize,
    ties: usize,
}

/// Every traversal of `bvh` against the brute force `want` (closest and any hit).
fn check_all(bvh: &Bvh, rays: &[Ray1], want: &[Want], test: TriTest) -> Tally {
    let q = to_queue(rays);
    let base = bvh.analytic_base();
    let mut tally = Tally::default();
    for w in want {
        if w.prim != NO_HIT {
            tally.hits += 1;
            tally.analytic_hits += usize::from(w.prim >= base);
            tally.ties += usize::from(w.at_t.len() > 1);
        }
    }
    for mode in Traversal::ALL {
        let mut hits = HitQueue::with_capacity(q.len());
        bvh.intersect_with(&q, &mut hits, mode, test);
        let mut occ = vec![0u8; q.len()];
        bvh.occluded_with(&q, &mut occ, mode, test);
        for (i, w) in want.iter().enumerate() {
            let (t, p, u, v) = (hits.t[i], hits.prim[i], hits.u[i], hits.v[i]);
            let ctx = || {
                format!(
                    "{} {test:?} ray {i} {:?}: got ({t}, {p}), want {w:?}",
                    mode.name(),
                    rays[i]
                )
            };
            if w.prim == NO_HIT {
                assert_eq!(p, NO_HIT, "{}", ctx());
                assert_eq!(t, f32::INFINITY, "{}", ctx());
            } else {
                assert_eq!(t.to_bits(), w.t.to_bits(), "{}", ctx());
                if w.at_t.len() == 1 {
                    assert_eq!(p, w.prim, "{}", ctx());
                    assert_eq!(
                        (u.to_bits(), v.to_bits()),
                        (w.u.to_bits(), w.v.to_bits()),
                        "{}",
                        ctx()
                    );
                } else {
                    // An exact tie: the prim must be one of those at t.
                    assert!(w.at_t.contains(&p), "{} (tie)", ctx());
                }
                if p >= base {
                    assert_eq!(v, 0.0, "{}", ctx());
                    assert_eq!(u.fract(), 0.0, "{}", ctx());
                }
            }
            assert_eq!(occ[i] == 1, w.prim != NO_HIT, "any-hit {}", ctx());
        }
    }
    // intersect1 (single-ray entry point) on a subset.
    for (i, r) in rays.iter().enumerate().step_by(7) {
        let h = bvh.intersect1(r, test);
        let w = &want[i];
        assert_eq!(h.t.to_bits(), w.t.to_bits(), "intersect1 ray {i}");
        assert!(
            w.at_t.contains(&h.prim) || w.prim == NO_HIT,
            "intersect1 ray {i}"
        );
        assert_eq!(h.prim == NO_HIT, w.prim == NO_HIT, "intersect1 ray {i}");
    }
    tally
}

/// The scene's tree with `opts`, structurally valid (the build config's name in the panic).
fn build_checked(sc: &Scene, name: &str, opts: &BuildOptions) -> (Bvh, luch::accel::BuildStats) {
    let (bvh, stats) =
        Bvh::build_scene(&sc.positions, &sc.triangles, |i| sc.keep[i], &sc.set, opts);
    bvh.validate(false)
        .unwrap_or_else(|e| panic!("{name}: {e}"));
    (bvh, stats)
}

fn configs() -> Vec<(&'static str, BuildOptions)> {
    let d = BuildOptions::default();
    vec![
        ("default", d),
        (
            "branch4-leaf2",
            BuildOptions {
                branch: 4,
                leaf: 2,
                preset: Preset::FastBuild,
                ..d
            },
        ),
        (
            "branch2-leaf-lanes",
            BuildOptions {
                branch: 2,
                leaf: LANES,
                preset: Preset::MediumBuild,
                packet_threshold: 0,
                ..d
            },
        ),
    ]
}

#[test]
fn mixed_scene_matches_brute_force() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(0x5EED_A11A);
    let sc = scene(&mut rng);
    let rays = rays(&sc, &mut rng);
    assert!(rays.len() >= 100_000);
    for test in [TriTest::Watertight, TriTest::Fast] {
        let want: Vec<_> = rays.par_iter().map(|r| brute(&sc, r, test)).collect();
        for (name, opts) in configs() {
            let (bvh, stats) = build_checked(&sc, name, &opts);
            assert_eq!(stats.analytic_shapes, sc.set.len() - 2);
            assert_eq!(stats.unbounded_shapes, 2);
            assert_eq!(bvh.analytic_base(), sc.triangles.len() as u32);
            let tally = check_all(&bvh, &rays, &want, test);
            println!(
                "{name} {test:?}: {tally:?} nodes {} blocks {}",
                stats.nodes, stats.blocks
            );
            // Real coverage: many hits of both kinds, few exact ties.
            assert!(tally.analytic_hits > rays.len() / 5, "{tally:?}");
            assert!(
                tally.hits - tally.analytic_hits > rays.len() / 50,
                "{tally:?}"
            );
            assert!(tally.ties <= rays.len() / 1000, "{tally:?}");
        }
    }
}

/// A sky dome (a sphere of radius 40 around everything) and a room box (a sheared box of
/// half-size ~30 around the shapes, its corners beyond the dome) cover the scene: they are tested beside
/// the tree, not in it (`covering_shapes`), and every traversal still finds the brute-force
/// closest hit and occlusion, now that no ray from inside escapes.
#[test]
fn covering_shapes_sit_outside_the_tree_and_match_brute_force() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(0xD0_4E5);
    let mut sc = scene(&mut rng);
    let dome = Affine {
        linear: [[40.0, 0.0, 0.0], [0.0, 40.0, 0.0], [0.0, 0.0, 40.0]],
        translation: [1.0, -2.0, 0.5],
    };
    let room = Affine {
        linear: [[30.0, 1.0, 0.0], [0.0, 30.0, 0.5], [0.0, 0.0, 31.0]],
        translation: [0.0, 0.0, 0.0],
    };
    for (kind, m) in [(AnalyticKind::Sphere, dome), (AnalyticKind::Box, room)] {
        sc.set.push(kind, &m, &[]).expect("valid shape");
        sc.maps.push(m);
    }
    let rays = rays(&sc, &mut rng);
    let test = TriTest::Watertight;
    let want: Vec<_> = rays.par_iter().map(|r| brute(&sc, r, test)).collect();
    for (name, opts) in configs() {
        let (bvh, stats) = build_checked(&sc, name, &opts);
        assert_eq!(stats.covering_shapes, 2, "{name}");
        assert_eq!(stats.unbounded_shapes, 2, "{name}");
        assert_eq!(stats.analytic_shapes, sc.set.len() - 4, "{name}");
        let tally = check_all(&bvh, &rays, &want, test);
        println!("{name}: {tally:?}");
        // Inside the room every ray hits something, and the room and dome are met often.
        assert!(tally.hits > rays.len() * 9 / 10, "{tally:?}");
        assert!(tally.ties <= rays.len() / 1000, "{tally:?}");
    }
}

// Reads the kernel counters, which exist only with debug assertions (the test profile): a
// release test build leaves this test out rather than failing to compile.
#[cfg(debug_assertions)]
#[test]
fn triangle_only_scene_runs_no_analytic_kernel() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(0xC0FFEE);
    let sc = scene(&mut rng);
    let rays = rays(&sc, &mut rng);
    let rays = &rays[..20_000];
    let q = to_queue(rays);
    let opts = BuildOptions::default();
    let (a, _) = Bvh::build(&sc.positions, &sc.triangles, |i| sc.keep[i], &opts);
    let (b, _) = Bvh::build_scene(
        &sc.positions,
        &sc.triangles,
        |i| sc.keep[i],
        &AnalyticSet::new(),
        &opts,
    );
    assert!(!b.has_analytic());
    b.validate(false).unwrap();
    luch::accel::counters::take_analytic();
    for mode in Traversal::ALL {
        let (mut ha, mut hb) = (
            HitQueue::with_capacity(q.len()),
            HitQueue::with_capacity(q.len()),
        );
        a.intersect(&q, &mut ha, mode);
        b.intersect(&q, &mut hb, mode);
        assert_eq!(ha.prim[..q.len()], hb.prim[..q.len()]);
        assert_eq!(ha.t[..q.len()], hb.t[..q.len()]);
        let mut occ = vec![0u8; q.len()];
        b.occluded(&q, &mut occ, mode);
        assert!(hb.prim.iter().take(q.len()).any(|&p| p != NO_HIT));
    }
    for r in rays.iter().take(1000) {
        b.intersect1(r, TriTest::Watertight);
    }
    assert_eq!(luch::accel::counters::take_analytic(), 0);
    // And the counter does count: the analytic scene calls the kernels.
    let (c, _) = Bvh::build_scene(&sc.positions, &sc.triangles, |i| sc.keep[i], &sc.set, &opts);
    let mut hc = HitQueue::with_capacity(q.len());
    c.intersect(&q, &mut hc, Traversal::Auto);
    assert!(luch::accel::counters::take_analytic() > 0);
}

/// Only planes, only shapes, nothing: traversal and validate handle each.
#[test]
fn planes_only_and_empty() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut set = AnalyticSet::new();
    set.push(AnalyticKind::Plane, &Affine::IDENTITY, &[])
        .unwrap();
    let opts = BuildOptions::default();
    let (bvh, _) = Bvh::build_scene(&[], &[], |_| true, &set, &opts);
    bvh.validate(false).unwrap();
    assert!(!bvh.is_empty());
    let down = Ray1 {
        o: [0.5, 0.5, 2.0],
        d: [0.0, 0.0, -1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let upr = Ray1 {
        d: [0.0, 0.0, 1.0],
        ..down
    };
    let q = to_queue(&[down, upr, down]);
    for mode in Traversal::ALL {
        let mut h = HitQueue::with_capacity(3);
        bvh.intersect(&q, &mut h, mode);
        assert_eq!((h.prim[0], h.t[0]), (0, 2.0));
        assert_eq!(h.prim[1], NO_HIT);
        let mut occ = vec![0u8; 3];
        bvh.occluded(&q, &mut occ, mode);
        assert_eq!(occ, [1, 0, 1]);
    }
    assert_eq!(bvh.intersect1(&down, TriTest::Fast).t, 2.0);
    let (n, p) = set.surface1(0, down.o, down.d, 2.0, 0);
    assert_eq!((n, p), ([0.0, 0.0, 1.0], [0.5, 0.5, 0.0]));
    let (e, _) = Bvh::build_scene(&[], &[], |_| true, &AnalyticSet::new(), &opts);
    assert!(e.is_empty());
    e.validate(false).unwrap();
    // Bad input is refused.
    let flat = Affine {
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
        ..Affine::IDENTITY
    };
    assert!(set.push(AnalyticKind::Sphere, &flat, &[]).is_err());
    let nan = Affine {
        translation: [f64::NAN, 0.0, 0.0],
        ..Affine::IDENTITY
    };
    assert!(set.push(AnalyticKind::Sphere, &nan, &[]).is_err());
    let poly = AnalyticKind::Polygon { first: 0, count: 0 };
    assert!(set
        .push(poly, &Affine::IDENTITY, &[[0.0, 0.0], [1.0, 0.0]])
        .is_err());
    assert_eq!(set.len(), 1);
}

/// Derived bound on |t_kernel − t_ref| for a root of a quadric or plane F(o + t d) = 0 reached
/// through the set, with (o, d) the f32 local ray the kernel saw (computed here by the same
/// `WorldToLocal::rays` arithmetic, so the map's own rounding is not part of the comparison):
///
/// The kernels are built from a fixed number of roundings of products and sums of the inputs
/// (sphere: Haines et al.'s Δ, ≤ 10 roundings on the longest path to t besides Δ; cone: the
/// cross-product Δ and the same stable root; caps/planes: one division). Each rounding is a
/// relative perturbation of at most u = 2^-24, so the computed root is the exact root of a
/// problem whose inputs and intermediate terms are perturbed relatively by at most γ(16)
/// (16 ≥ the longest chain, with room for the discriminant's). To first order a relative
/// perturbation ε of the terms of F moves the root by ε·(Σ|terms of ∇F·(o + t d)|)/|∇F·d|;
/// we bound Σ|terms| by |∇F|·(|o| + |t||d|) (+ |r|² scale 1 for the unit radius), giving
///   |Δt| ≤ γ(16) · |∇F|·(|o| + |t|·|d| + 1) / |∇F·d|   (+ the reference's own 2^-29 share).
/// Near tangency (|∇F·d| → 0) this blows up, as the true sensitivity does; rays whose
/// cosine there is below 1e-3 are counted as grazing instead (their hit/miss may differ).
fn twin_t_bound(grad: [f64; 3], o: [f64; 3], d: [f64; 3], t: f64) -> f64 {
    let u = 1.0 / 16_777_216.0;
    let g16 = 16.0 * u / (1.0 - 16.0 * u);
    let gd = (grad[0] * d[0] + grad[1] * d[1] + grad[2] * d[2]).abs();
    g16 * norm(grad) * (norm(o) + t.abs() * norm(d) + 1.0) / gd
}

/// The gradient of a shape's implicit function at a local point, for a part, in f64.
type Gradient = Box<dyn Fn([f64; 3], u32) -> [f64; 3]>;

#[test]
fn quadrics_through_the_set_match_f64_twins() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(0x7717);
    let mut set = AnalyticSet::new();
    for i in 0..200 {
        let at = [0; 3].map(|_| rng.range(-50.0, 50.0));
        let sc = [0; 3].map(|_| rng.range(0.05, 3.0));
        let kind = if i % 2 == 0 {
            AnalyticKind::Sphere
        } else {
            let r0 = [1.0, 0.7, 0.0][i % 3] as f32;
            let r1 = [1.0, 0.0, 0.9][(i / 3) % 3] as f32;
            let r1 = if r0 == 0.0 && r1 == 0.0 { 1.0 } else { r1 };
            AnalyticKind::Cone {
                r0,
                r1,
                caps: (i / 2 % 4) as u32,
            }
        };
        set.push(kind, &random_map(&mut rng, sc, false, at), &[])
            .unwrap();
    }
    let (mut n, mut hits, mut grazing, mut edge, mut worst) =
        (0usize, 0usize, 0usize, 0usize, 0f64);
    for _ in 0..100_000 {
        let k = rng.below(set.len()) as u32;
        let (lo, hi) = set.bounds(k).unwrap();
        let target = [0, 1, 2].map(|a| rng.range(lo[a] as f64, hi[a] as f64));
        let o = [0, 1, 2].map(|a| target[a] + rng.range(-30.0, 30.0));
        let d = [0, 1, 2].map(|a| target[a] - o[a]);
        let r = ray(o, d, 0.0, f32::INFINITY);
        n += 1;
        let got = set.hit1(k, &r);
        let lr = set.to_local(k).rays(&RayLanes::splat(&r));
        let lo64 = [s::lane(lr.o.x, 0), s::lane(lr.o.y, 0), s::lane(lr.o.z, 0)].map(f64::from);
        let ld64 = [s::lane(lr.d.x, 0), s::lane(lr.d.y, 0), s::lane(lr.d.z, 0)].map(f64::from);
        let (want, grad_at): (Option<(f64, u32)>, Gradient) = match set.kind(k) {
            AnalyticKind::Sphere => (
                sphere_hit_ref(lo64, ld64, 0.0, f64::INFINITY),
                Box::new(|p: [f64; 3], _| p),
            ),
            AnalyticKind::Cone { r0, r1, caps } => {
                let (r0, r1) = (r0 as f64, r1 as f64);
                (
                    cone_hit_ref(lo64, ld64, 0.0, f64::INFINITY, r0, r1, caps),
                    Box::new(move |p: [f64; 3], part| match part {
                        0 => [p[0], p[1], -(r1 - r0) * (r0 + (r1 - r0) * p[2])],
                        _ => [0.0, 0.0, 1.0],
                    }),
                )
            }
            _ => unreachable!(),
        };
        // Classify the reference's answer: grazing, or within the bound of a rim/edge.
        let near_edge = |t: f64, part: u32| -> bool {
            let p = [0, 1, 2].map(|a| lo64[a] + t * ld64[a]);
            let tol = twin_t_bound(grad_at(p, part), lo64, ld64, t) * norm(ld64) + 1e-6;
            match set.kind(k) {
                AnalyticKind::Cone { r0, r1, .. } => {
                    let rz = r0 as f64 + (r1 - r0) as f64 * p[2];
                    p[2].abs() < tol
                        || (p[2] - 1.0).abs() < tol
                        || ((p[0] * p[0] + p[1] * p[1]).sqrt() - rz).abs() < tol
                }
                _ => false,
            }
        };
        let cos = |t: f64, part: u32| {
            let g = grad_at([0, 1, 2].map(|a| lo64[a] + t * ld64[a]), part);
            (g[0] * ld64[0] + g[1] * ld64[1] + g[2] * ld64[2]).abs() / (norm(g) * norm(ld64))
        };
        match (got, want) {
            (Some((t, p)), Some((tw, pw))) => {
                hits += 1;
                if cos(tw, pw) < 1e-3 {
                    grazing += 1;
                    continue;
                }
                if p != pw
                    || ((t as f64) - tw).abs()
                        > twin_t_bound(
                            grad_at([0, 1, 2].map(|a| lo64[a] + tw * ld64[a]), pw),
                            lo64,
                            ld64,
                            tw,
                        )
                {
                    // A different part or root: only legitimate at a rim (cap edge).
                    assert!(
                        near_edge(tw, pw) || near_edge(t as f64, p),
                        "shape {k} {:?}: got ({t}, {p}) want ({tw}, {pw})",
                        set.kind(k)
                    );
                    edge += 1;
                    continue;
                }
                let b = twin_t_bound(
                    grad_at([0, 1, 2].map(|a| lo64[a] + tw * ld64[a]), pw),
                    lo64,
                    ld64,
                    tw,
                );
                worst = worst.max(((t as f64) - tw).abs() / b);
            }
            (None, None) => {}
            (Some((t, p)), None) => {
                let ok = cos(t as f64, p) < 1e-3 || near_edge(t as f64, p);
                assert!(
                    ok,
                    "shape {k} {:?}: kernel hit ({t}, {p}), reference miss",
                    set.kind(k)
                );
                edge += 1;
            }
            (None, Some((tw, pw))) => {
                let ok = cos(tw, pw) < 1e-3 || near_edge(tw, pw);
                assert!(
                    ok,
                    "shape {k} {:?}: kernel miss, reference ({tw}, {pw})",
                    set.kind(k)
                );
                edge += 1;
            }
        }
    }
    println!("twins: {n} rays, {hits} hits, {grazing} grazing, {edge} at rims, worst |Δt|/bound {worst:.3}");
    assert!(hits > n / 4);
    assert!(worst <= 1.0);
    assert!(
        grazing + edge <= n / 200,
        "{grazing} grazing + {edge} rim cases"
    );
}

// Interleaved walks (`Traversal::Stream`) over a scene of triangles, bounded shapes and
// planes give the same bits as single-ray traversal (the planes' hits shrink tmax first).
#[test]
fn stream_equals_single_bit_for_bit_with_shapes() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut rng = Rng(0x5EED_57EA);
    let sc = scene(&mut rng);
    let rays = rays(&sc, &mut rng);
    let q = to_queue(&rays);
    for test in [TriTest::Watertight, TriTest::Fast] {
        let (bvh, _) = Bvh::build_scene(
            &sc.positions,
            &sc.triangles,
            |i| sc.keep[i],
            &sc.set,
            &BuildOptions::default(),
        );
        let (mut a, mut b) = (HitQueue::default(), HitQueue::default());
        bvh.intersect_with(&q, &mut a, Traversal::Single, test);
        bvh.intersect_with(&q, &mut b, Traversal::Stream, test);
        let (mut oa, mut ob) = (vec![7u8; rays.len()], vec![9u8; rays.len()]);
        bvh.occluded_with(&q, &mut oa, Traversal::Single, test);
        bvh.occluded_with(&q, &mut ob, Traversal::Stream, test);
        let mut shapes = 0;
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
            assert_eq!(ha, hb, "{test:?} ray {i}");
            assert_eq!(oa[i], ob[i], "{test:?} occlusion of ray {i}");
            shapes += (a.prim[i] != NO_HIT && a.prim[i] >= bvh.analytic_base()) as usize;
        }
        assert!(shapes > rays.len() / 5, "{shapes} shape hits");
    }
}
