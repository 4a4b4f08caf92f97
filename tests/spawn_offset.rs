//! Spawned rays in the shading stage (`luch::wavefront::shade`, `SpawnOffset`).
//!
//! What must hold:
//! - a hit's barycentrics (u, v) weight the world triangle's vertices v1, v2 in the order the
//!   shading table stores them, for every tracer (the error-bound offset rebuilds the hit
//!   point from them): v0 + u (v1 − v0) + v (v2 − v0) is the ray's point o + t·d up to
//!   rounding;
//! - with the error-bound offset (`--offset error-bound`) no BSDF continuation and no shadow ray spawned
//!   by `shade_hits` hits the triangle it leaves from, and no shadow ray reaches the triangle
//!   light it ends at, on the Cornell box scaled and moved far from the origin and seen from
//!   far away (long primary rays: the case the scale-aware offset gets wrong). The scale-aware
//!   offset's count on the same rays is printed for comparison.

use luch::accel::soup::TriangleSoup;
use luch::accel::tracer::{BvhTracer, Tracer};
use luch::accel::TriTest;
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::compiled::NO_LIGHT;
use luch::scene::desc::{Geometry, SceneDesc};
use luch::scene::format::toml::builtin_desc;
use luch::scene::CompiledScene;
use luch::wavefront::paths::{PathRows, PathState, ShadowQueue};
use luch::wavefront::shade::{
    shade_hits, ShadeCounts, ShadeIo, ShadeParams, ShadeTables, SpawnOffset, NO_PATH,
};

/// SplitMix64 (Steele, Lea & Flood 2014): fixed-seed inputs.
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
    fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [0; 3].map(|_| self.range(-1.0, 1.0));
            let l = dot(v, v).sqrt();
            if l > 0.05 && l <= 1.0 {
                return v.map(|x| x / l);
            }
        }
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The built-in Cornell box with every vertex mapped to `scale`·x + `at` (in f64, then f32).
fn cornell_at(scale: f64, at: [f64; 3]) -> CompiledScene {
    let mut desc: SceneDesc = builtin_desc("cornell").expect("built-in cornell").scene;
    for s in &mut desc.shapes {
        if let Geometry::Triangles { positions, .. } = &mut s.geometry {
            for p in positions.iter_mut() {
                *p = [0, 1, 2].map(|k| (p[k] as f64 * scale + at[k]) as f32);
            }
        }
    }
    CompiledScene::from_desc(&desc).expect("valid scene")
}

/// Bounds (lo, hi) of the world's vertices.
fn bounds(w: &CompiledScene) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in &w.positions {
        for k in 0..3 {
            lo[k] = lo[k].min(p[k] as f64);
            hi[k] = hi[k].max(p[k] as f64);
        }
    }
    (lo, hi)
}

/// `n` rays from a sphere of radius `far`·(box diagonal) around the box, aimed at random
/// points inside it (about half enter through the open front and hit walls from inside).
fn rays_from_afar(w: &CompiledScene, far: f64, n: usize, rng: &mut Rng) -> RayQueue {
    let (lo, hi) = bounds(w);
    let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
    let diag = dot(
        [0, 1, 2].map(|k| hi[k] - lo[k]),
        [0, 1, 2].map(|k| hi[k] - lo[k]),
    )
    .sqrt();
    let mut q = RayQueue::with_capacity(n);
    for i in 0..n {
        let s = rng.unit();
        let o = [0, 1, 2].map(|k| c[k] + s[k] * far * diag);
        let target = [0, 1, 2].map(|k| rng.range(lo[k], hi[k]));
        let d = [0, 1, 2].map(|k| target[k] - o[k]);
        let l = dot(d, d).sqrt();
        q.push(
            o.map(|x| x as f32),
            d.map(|x| (x / l) as f32),
            0.0,
            f32::INFINITY,
            i as u32,
        );
    }
    q
}

/// Barycentrics against the vertices: |v0 + u e1 + v e2 − (o + t d)| ≤ 2^-12 (|o| + t +
/// max|v_i|) / |cos θ| for rays at |cos θ| ≥ 0.05 to the triangle. Derivation (loose on
/// purpose): Möller–Trumbore and the watertight test solve a 3 × 3 system whose condition is
/// ~1/|cos θ|; each of t, u, v carries an error of a few tens of u relative to the coordinates'
/// magnitude times that condition, far below 2^-12 = 4096u. A wrong vertex order puts the two
/// points an edge length apart (≥ 1/10 of the box here, i.e. > 2^-12 of the scale times 20):
/// caught with a margin of ~100.
#[test]
fn barycentrics_name_the_stored_vertices() {
    let mut rng = Rng(0x5ba0_0001);
    for (scale, at) in [(1.0, [0.0; 3]), (1e-2, [3e3, -2e3, 1e3])] {
        let w = cornell_at(scale, at);
        let tracers: Vec<(&str, Box<dyn Tracer>)> = vec![
            ("soup", Box::new(TriangleSoup::new(&w))),
            ("bvh", Box::new(BvhTracer::new(&w, TriTest::Fast).unwrap())),
            (
                "bvh-watertight",
                Box::new(BvhTracer::new(&w, TriTest::Watertight).unwrap()),
            ),
        ];
        let rays = rays_from_afar(&w, 2.0, 20_000, &mut rng);
        for (name, tr) in &tracers {
            let mut hits = HitQueue::with_capacity(rays.len());
            hits.resize(rays.len());
            tr.intersect_closest(&rays, &mut hits);
            let (mut checked, mut worst) = (0usize, 0f64);
            for i in 0..rays.len() {
                let prim = hits.prim[i];
                if prim == NO_HIT {
                    continue;
                }
                let tri = w.triangles[prim as usize];
                let v = tri.map(|k| w.positions[k as usize].map(f64::from));
                let o = [rays.ox[i], rays.oy[i], rays.oz[i]].map(f64::from);
                let d = [rays.dx[i], rays.dy[i], rays.dz[i]].map(f64::from);
                let n = w.normal[prim as usize].map(f64::from);
                let cos = dot(n, d).abs();
                if cos < 0.05 {
                    continue;
                }
                let (t, u, vv) = (hits.t[i] as f64, hits.u[i] as f64, hits.v[i] as f64);
                let pb =
                    [0, 1, 2].map(|k| v[0][k] + u * (v[1][k] - v[0][k]) + vv * (v[2][k] - v[0][k]));
                let pr = [0, 1, 2].map(|k| o[k] + t * d[k]);
                let diff = [0, 1, 2].map(|k| pb[k] - pr[k]);
                let dist = dot(diff, diff).sqrt();
                let vmax = v.iter().map(|p| dot(*p, *p).sqrt()).fold(0.0, f64::max);
                let bound = (dot(o, o).sqrt() + t + vmax) / cos / 4096.0;
                assert!(
                    dist <= bound,
                    "{name}: ray {i} prim {prim}: barycentric point {pb:?} is {dist:e} from the \
                     ray point {pr:?} (bound {bound:e})"
                );
                worst = worst.max(dist / bound);
                checked += 1;
            }
            println!("{name} (scale {scale:e}): {checked} hits, max distance / bound {worst:.2e}");
            assert!(checked > 5_000, "{name}: only {checked} hits checked");
        }
    }
}

/// What one shading pass spawned from `rays`, traced: (continuations traced, continuations
/// that hit the triangle they leave, shadow rays traced, shadow rays that hit their own
/// triangle or the light triangle they end at).
fn spawned_self_hits(
    w: &CompiledScene,
    rays: &RayQueue,
    offset: SpawnOffset,
) -> (usize, usize, usize, usize) {
    let tracer = TriangleSoup::new(w);
    let tables = ShadeTables::new(w);
    let n = rays.len();
    let mut hits = HitQueue::with_capacity(n);
    hits.resize(n);
    tracer.intersect_closest(rays, &mut hits);
    let mut rows = PathRows::with_capacity(n);
    rows.resize(n);
    for i in 0..n {
        rows.tr[i] = 1.0;
        rows.tg[i] = 1.0;
        rows.tb[i] = 1.0;
        rows.rng[i] = (i as u32).wrapping_mul(0x9E37_79B9);
    }
    let mut paths = PathState::with_capacity(n);
    paths.resize(n);
    let mut next = RayQueue::with_capacity(n);
    let mut next_rows = PathRows::with_capacity(n);
    let mut shadow = ShadowQueue::default();
    let mut counts = ShadeCounts::default();
    let params = ShadeParams {
        seed: 7,
        max_depth: u32::MAX,
        rr_depth: u32::MAX,
        offset,
        hide_emitters: false,
        sequence: luch::scene::desc::SampleSequence::Independent,
        order: Default::default(),
    };
    shade_hits(
        &tables,
        &params,
        ShadeIo {
            rays,
            hits: &hits,
            rows: &rows,
            paths: &mut paths,
            next: &mut next,
            next_rows: &mut next_rows,
            shadow: &mut shadow,
            counts: &mut counts,
        },
    );
    // Trace what was spawned (inert rows have an empty interval and miss).
    let mut next_hits = HitQueue::with_capacity(n);
    next_hits.resize(n);
    tracer.intersect_closest(&next, &mut next_hits);
    let mut shadow_hits = HitQueue::with_capacity(n);
    shadow_hits.resize(n);
    tracer.intersect_closest(&shadow.rays, &mut shadow_hits);
    let (mut nc, mut sc, mut ns, mut ss) = (0, 0, 0, 0);
    for i in 0..n {
        let own = hits.prim[i];
        if next.path[i] != NO_PATH {
            nc += 1;
            sc += usize::from(next_hits.prim[i] == own);
        }
        if shadow.rays.path[i] != NO_PATH {
            ns += 1;
            let h = shadow_hits.prim[i];
            // A hit on an emitting triangle is the light the segment ends at (the Cornell box
            // has one light, a quad of two triangles; nothing lies between its halves).
            let on_light = h != NO_HIT && w.prim_light[h as usize] != NO_LIGHT;
            ss += usize::from(h == own || on_light);
        }
    }
    (nc, sc, ns, ss)
}

#[test]
fn error_bound_spawns_never_self_intersect() {
    let mut rng = Rng(0x5ba0_0002);
    let mut totals = [0usize; 4];
    for (scale, at, far) in [
        (1.0, [0.0; 3], 30.0),
        (1e-3, [0.0; 3], 300.0),
        (1e-2, [1e4, -1e4, 3e3], 50.0),
        (10.0, [-2e5, 1e5, 0.0], 10.0),
    ] {
        let w = cornell_at(scale, at);
        let rays = rays_from_afar(&w, far, 40_000, &mut rng);
        let eb = spawned_self_hits(&w, &rays, SpawnOffset::ErrorBound);
        let sa = spawned_self_hits(&w, &rays, SpawnOffset::ScaleAware);
        println!(
            "scale {scale:e} at {at:?}, rays from {far}x the box: error-bound: {} / {} \
             continuations and {} / {} shadow rays self-hit; scale-aware: {} / {} and {} / {}",
            eb.1, eb.0, eb.3, eb.2, sa.1, sa.0, sa.3, sa.2
        );
        assert_eq!((eb.1, eb.3), (0, 0), "error-bound spawns self-intersected");
        for (t, x) in totals.iter_mut().zip([eb.0, eb.1, eb.2, eb.3]) {
            *t += x;
        }
    }
    assert!(
        totals[0] > 25_000 && totals[2] > 15_000,
        "too few spawned rays: {totals:?}"
    );
}
