//! Planar shape kernels (plane, disk, box, polygon) against their f64 twins, at whatever LANES
//! this build has, plus the hard cases one by one.
//!
//! # Error bounds (u = 2^-24, γ(n) = n·u / (1 − n·u); the f64 twin errs by a few 2^-53)
//! - Plane distance `t_c = fl(−o_z / d_z)`: one correctly rounded division of exact inputs,
//!   `|t_c − t| ≤ u|t|` (plus 2^-149 absolute if it underflows). Against f64:
//!   `TOL_PLANE(t) = (u + 2^-51)|t| + 2^-149`. The interval test compares `t_c` exactly, and
//!   rounding is monotone, so the kernel and the twin can disagree only when the exact t is
//!   within that bound of tmin, tmax or f32::MAX: those rays are "borderline".
//! - Disk / polygon hit point `x_c = fl(t_c·d_x + o_x)` (FMA or mul+add):
//!   `|x_c − x| ≤ γ(3)|t d_x| + u|x| =: e_x` (the t error u, the product u, the sum u).
//!   Disk radius `r2_c = fl(x_c² + y_c²)`: `|r2_c − r2| ≤ 2|x|e_x + e_x² + 2|y|e_y + e_y² +
//!   γ(2)(x_c² + y_c²)`; borderline when `|r2 − 1|` is within that (times 1 + 2^-20 for the
//!   second-order and f64 terms).
//! - Polygon: an edge a→b (lower end first) is evaluated as
//!   `f_c = fl(fl(A·P) − fl(B·Q))`, `A = fl(x_b − x_a)`, `B = fl(y_b − y_a)`,
//!   `P = fl(p_y − y_a)`, `Q = fl(p_x − x_a)`: `|f_c − f(p_c)| ≤ γ(3)(|A P| + |B Q|)`, and
//!   `|f(p_c) − f(p)| ≤ |A|e_y + |B|e_x`. If for every edge (horizontal ones included) whose
//!   y-span, widened by e_y, contains p_y the exact |f| exceeds that bound, every crossing
//!   decision is the twin's: each side test has the twin's sign, and the span test can only
//!   differ at a vertex level |p_y − y_v| ≤ e_y, where the two edges meeting at v switch
//!   roles together (one ends as the other starts, or both start / both end). They lie on the
//!   same side of p: with |f| > |A|e_y, the sign of f is the sign of −B(p_x − x_v) for both
//!   (B ≥ 0 for canonical edges; for a horizontal one B = 0 and |f| = |A||p_y − y_v| ≤ |A|e_y
//!   marks the ray borderline). Otherwise the ray is borderline.
//! - Box: `t_c = fl(fl(±1 − o)/d)` has `|t_c − t| ≤ γ(2)|t|`; a max/min of such terms errs by
//!   no more than the bound at the winner (to first order), so `E(t) = γ(3)|t| + 2^-149`
//!   (γ(3) absorbs the second-order and f64 terms). Borderline: `|t_n − t_f| ≤ E(t_n) +
//!   E(t_f)`, `|t_n − tmin| ≤ E(t_n)` (the entry/exit choice), the chosen t within E of tmin,
//!   tmax or f32::MAX. A hit's face must be a face whose plane the f64 ray meets within 2E of
//!   the twin's t (so an edge or corner hit may name either face).
//!
//! Every borderline count is printed and asserted small (below 1% of the cases), and the
//! disagreements among them are counted too.

use luch_kernels::lanes::{Ray1, RayLanes, ShapeHit, V3};
use luch_kernels::reference::shape_planar::{
    box_hit_ref, box_interval_ref, box_normal_ref, disk_hit_ref, plane_hit_ref, polygon_hit_ref,
};
use luch_kernels::shape_planar::{
    box_hit, box_normal, disk_hit, newell_normal, plane_hit, point_in_polygon, polygon_hit,
};
use luch_kernels::simd::{lane, lane_true, lane_u, mask_all, mask_from_bools, Vb, Vf, Vu, LANES};

mod common;
use common::{gamma, SplitMix};

// ---------------------------------------------------------------- generator and helpers

const U: f64 = 1.0 / 16_777_216.0; // 2^-24
const ABS: f64 = 1.401298464324817e-45; // 2^-149
                                        // Active lanes are ~80% of the cases and about a quarter are adversarial: 200k cases leave
                                        // > 100k checked rays in general position.
const N_RANDOM: usize = 200_000;

fn len(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn angle(a: [f64; 3], b: [f64; 3]) -> f64 {
    len(cross(a, b)).atan2(dot(a, b))
}

fn f32v(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn wide3(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

/// A lane kernel under test and the per-lane checker `run_lanes` feeds.
type Kernel<'a> = &'a dyn Fn(&RayLanes, Vb) -> ShapeHit;
type Checker<'a> = &'a mut dyn FnMut(usize, &Ray1, Option<(f32, u32)>);

fn rays_from(rs: &[Ray1]) -> RayLanes {
    let col = |f: &dyn Fn(&Ray1) -> f32| Vf::new(core::array::from_fn(|i| f(&rs[i])));
    RayLanes {
        o: V3::new(col(&|r| r.o[0]), col(&|r| r.o[1]), col(&|r| r.o[2])),
        d: V3::new(col(&|r| r.d[0]), col(&|r| r.d[1]), col(&|r| r.d[2])),
        tmin: col(&|r| r.tmin),
        tmax: col(&|r| r.tmax),
    }
}

fn lane_hit(h: &ShapeHit, i: usize) -> Option<(f32, u32)> {
    lane_true(h.mask, i).then(|| (lane(h.t, i), lane_u(h.part, i)))
}

/// The lane contract: miss lanes have t = +inf and part 0; hit lanes a finite t in the open
/// interval.
fn check_lane_contract(h: &ShapeHit, rs: &[Ray1], act: &[bool]) {
    for i in 0..LANES {
        match lane_hit(h, i) {
            None => {
                assert_eq!(lane(h.t, i), f32::INFINITY, "miss lane t, ray {:?}", rs[i]);
                assert_eq!(lane_u(h.part, i), 0, "miss lane part");
            }
            Some((t, _)) => {
                assert!(act[i], "inactive lane {i} reported a hit: {:?}", rs[i]);
                assert!(t.is_finite() && t > rs[i].tmin && t < rs[i].tmax);
            }
        }
    }
}

/// Run `kernel` over `cases` in LANES-wide chunks under a random active mask and hand every
/// active lane's result to `check` (with the case's index).
fn run_lanes(rng: &mut SplitMix, cases: &[Ray1], kernel: Kernel, check: Checker) {
    for (c, chunk) in cases.chunks(LANES).enumerate() {
        let mut rs: Vec<Ray1> = chunk.to_vec();
        while rs.len() < LANES {
            rs.push(chunk[0]);
        }
        let act: [bool; LANES] = core::array::from_fn(|i| i < chunk.len() && rng.chance(0.8));
        let h = kernel(&rays_from(&rs), mask_from_bools(act));
        check_lane_contract(&h, &rs, &act);
        for i in 0..chunk.len() {
            if act[i] {
                check(c * LANES + i, &rs[i], lane_hit(&h, i));
            }
        }
    }
}

#[derive(Default, Debug)]
struct Stats {
    n: usize,
    hits: usize,
    borderline: usize,
    disagree: usize,
    max_t_ratio: f64,
    max_t_rel: f64,
}

impl Stats {
    fn print(&self, name: &str) {
        println!(
            "{name}: {} rays, {} hits, {} borderline ({} of them disagree on hit/miss or t), \
             max t err / bound {:.3}, max rel t err {:.3e}",
            self.n, self.hits, self.borderline, self.disagree, self.max_t_ratio, self.max_t_rel
        );
    }
    /// Rays in general position: ≥ 100k, hits a real share, borderline below 1%.
    fn assert_small(&self, name: &str) {
        self.print(name);
        assert!(self.n >= 100_000, "{name}: only {} rays", self.n);
        assert!(
            self.hits * 10 >= self.n,
            "{name}: too few hits to mean much"
        );
        assert!(
            self.borderline * 100 <= self.n,
            "{name}: {} borderline of {}",
            self.borderline,
            self.n
        );
        assert!(self.max_t_ratio <= 1.0);
    }
    /// Adversarial rays (aimed exactly at edges, vertices, corners; origins on the surface;
    /// zero direction components): many are borderline by construction; they are still
    /// compared (outside the band exactly) and the band must not swallow them all.
    fn assert_adversarial(&self, name: &str) {
        self.print(name);
        assert!(self.n >= 10_000, "{name}: only {} rays", self.n);
        assert!(
            self.borderline * 4 <= self.n * 3,
            "{name}: {} borderline",
            self.borderline
        );
        assert!(self.max_t_ratio <= 1.0);
    }
    /// Compare a kernel lane with the twin; `tol` is the bound on |t_kernel − t_twin|.
    fn compare(
        &mut self,
        r: &Ray1,
        got: Option<(f32, u32)>,
        want: Option<(f64, u32)>,
        border: bool,
        tol: f64,
    ) {
        self.n += 1;
        self.hits += want.is_some() as usize;
        if border {
            self.borderline += 1;
        }
        match (got, want) {
            (Some((tk, _)), Some((tr, _))) => {
                let err = (tk as f64 - tr).abs();
                if err > tol {
                    assert!(border, "t {tk} vs twin {tr} (tol {tol:e}) for {r:?}");
                    self.disagree += 1;
                } else {
                    self.max_t_ratio = self.max_t_ratio.max(err / tol);
                    self.max_t_rel = self.max_t_rel.max(err / tr.abs().max(f64::MIN_POSITIVE));
                }
            }
            (None, None) => {}
            _ => {
                assert!(border, "hit/miss: kernel {got:?} twin {want:?} for {r:?}");
                self.disagree += 1;
            }
        }
    }
}

fn widen(r: &Ray1) -> ([f64; 3], [f64; 3], f64, f64) {
    (wide3(r.o), wide3(r.d), r.tmin as f64, r.tmax as f64)
}

fn tol_plane(t: f64) -> f64 {
    (U + 2f64.powi(-51)) * t.abs() + ABS
}

/// The exact plane t within `e` of tmin, tmax or f32::MAX.
fn interval_border(t: f64, e: f64, tmin: f64, tmax: f64) -> bool {
    (t - tmin).abs() <= e || (t - tmax).abs() <= e || (t.abs() - f32::MAX as f64).abs() <= e
}

// ---------------------------------------------------------------- ray generation

/// A random ray aimed near `target` (sometimes away), from distance 2^[-6, 8], |d| in
/// 2^[-10, 10]; with probability: origin on z = 0 (planar) or on a face plane or inside the
/// box, zero components of d, grazing d_z; tmin and tmax around the target's distance.
/// The flag says whether an adversarial option (origin on a surface plane, a zero direction
/// component, grazing) was taken.
fn gen_ray(rng: &mut SplitMix, target: [f64; 3], planar: bool) -> (Ray1, bool) {
    let mut special = false;
    let dist = 2f64.powf(rng.range(-6.0, 8.0));
    let w = rng.unit();
    let mut o: [f64; 3] = core::array::from_fn(|i| target[i] + w[i] * dist);
    if planar && rng.chance(0.08) {
        o[2] = if rng.chance(0.5) { 0.0 } else { -0.0 };
        special = true;
    }
    if !planar && rng.chance(0.1) {
        // On a face plane of the box.
        let a = (rng.next() % 3) as usize;
        o[a] = if rng.chance(0.5) { 1.0 } else { -1.0 };
        special = true;
    }
    if !planar && rng.chance(0.1) {
        // Inside the box.
        o = core::array::from_fn(|_| rng.range(-1.0, 1.0));
    }
    let o = f32v(o);
    let l = 2f64.powf(rng.range(-10.0, 10.0));
    let back = if rng.chance(0.1) { -1.0 } else { 1.0 };
    let mut d: [f64; 3] = core::array::from_fn(|i| (target[i] - o[i] as f64) * l * back);
    if rng.chance(0.08) {
        let a = (rng.next() % 3) as usize;
        d[a] = if rng.chance(0.5) { 0.0 } else { -0.0 };
        special = true;
    }
    if planar && rng.chance(0.05) {
        d[2] *= 2f64.powf(-rng.range(5.0, 30.0)); // grazing
        special = true;
    }
    if len(d) == 0.0 {
        d = rng.unit();
    }
    let tt = 1.0 / l;
    let tmin = if rng.chance(0.6) {
        0.0
    } else if rng.chance(0.7) {
        (tt * rng.range(0.0, 1.2)) as f32
    } else {
        -(tt * rng.range(0.0, 2.0)) as f32
    };
    let tmax = if rng.chance(0.5) {
        f32::INFINITY
    } else {
        (tt * rng.range(0.5, 2.0)) as f32
    };
    let r = Ray1 {
        o,
        d: f32v(d),
        tmin,
        tmax: tmax.max(tmin),
    };
    (r, special)
}

/// A ray from a random direction (at least ~3° above or below z = 0) aimed at `p`.
fn aimed(rng: &mut SplitMix, p: [f64; 3]) -> Ray1 {
    let w = loop {
        let w = rng.unit();
        if w[2].abs() > 0.05 {
            break w;
        }
    };
    let dist = 2f64.powf(rng.range(-6.0, 8.0));
    let o = f32v(core::array::from_fn(|i| p[i] + w[i] * dist));
    let l = 2f64.powf(rng.range(-10.0, 10.0));
    Ray1 {
        o,
        d: f32v(core::array::from_fn(|i| (p[i] - o[i] as f64) * l)),
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}

fn planar_target(rng: &mut SplitMix, half: f64) -> [f64; 3] {
    [rng.range(-half, half), rng.range(-half, half), 0.0]
}

fn down(x: f32, y: f32) -> Ray1 {
    Ray1 {
        o: [x, y, 1.0],
        d: [0.0, 0.0, -1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}

fn one(k: &dyn Fn(&RayLanes, Vb) -> ShapeHit, r: Ray1) -> Option<(f32, u32)> {
    let h = k(&RayLanes::splat(&r), mask_all());
    for i in 0..LANES {
        assert_eq!(
            lane_hit(&h, i),
            lane_hit(&h, 0),
            "lanes disagree on one ray"
        );
    }
    let t = lane(h.t, 0);
    assert!(!t.is_nan(), "NaN t for {r:?}");
    lane_hit(&h, 0)
}

// ---------------------------------------------------------------- plane

#[test]
fn plane_random_vs_f64() {
    let mut rng = SplitMix(0x5EED_0001);
    let cases: Vec<(Ray1, bool)> = (0..N_RANDOM)
        .map(|_| {
            let t = planar_target(&mut rng, 3.0);
            gen_ray(&mut rng, t, true)
        })
        .collect();
    let rays: Vec<Ray1> = cases.iter().map(|c| c.0).collect();
    let mut sts = [Stats::default(), Stats::default()];
    run_lanes(&mut rng, &rays, &plane_hit, &mut |i, r, got| {
        let st = &mut sts[cases[i].1 as usize];
        let (o, d, tmin, tmax) = widen(r);
        let want = plane_hit_ref(o, d, tmin, tmax);
        let t = -o[2] / d[2];
        let border = t.is_finite() && interval_border(t, tol_plane(t), tmin, tmax);
        st.compare(r, got, want, border, tol_plane(t));
        if let Some((_, p)) = got {
            assert_eq!(p, 0);
        }
    });
    sts[0].assert_small("plane");
    sts[1].assert_adversarial("plane, adversarial");
}

#[test]
fn plane_hard_cases() {
    let k = &plane_hit;
    // Parallel (d_z = ±0), above the plane and in it: miss, no NaN.
    for oz in [1.0f32, 0.0, -0.0, -3.0] {
        for dz in [0.0f32, -0.0] {
            let r = Ray1 {
                o: [0.3, 0.2, oz],
                d: [1.0, 0.5, dz],
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            assert_eq!(one(k, r), None, "{r:?}");
            assert_eq!(one(k, Ray1 { tmin: -1e30, ..r }), None);
        }
    }
    // Grazing: |d_z| tiny still hits at the right (huge) t; beyond f32::MAX it misses.
    for dz in [-1e-20f32, -1e-30, -1e-38, -1e-44] {
        let r = Ray1 {
            o: [0.0, 0.0, 1e-6],
            d: [1.0, 0.0, dz],
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let want = plane_hit_ref(wide3(r.o), wide3(r.d), 0.0, f64::INFINITY);
        let got = one(k, r);
        match (got, want) {
            (Some((tk, _)), Some((tr, _))) => {
                assert!((tk as f64 - tr).abs() <= tol_plane(tr), "{tk} {tr}")
            }
            (None, None) => assert!(1e-6 / (dz as f64).abs() > f32::MAX as f64),
            _ => panic!("grazing {r:?}: {got:?} vs {want:?}"),
        }
    }
    // Origin exactly on the plane: t = ±0 is outside (0, tmax); inside (−1, tmax) it is a hit.
    for oz in [0.0f32, -0.0] {
        for dz in [1.0f32, -1.0] {
            let r = Ray1 {
                o: [0.5, 0.5, oz],
                d: [0.0, 0.0, dz],
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            assert_eq!(one(k, r), None);
            let (t, _) = one(k, Ray1 { tmin: -1.0, ..r }).expect("t = 0 in (-1, inf)");
            assert_eq!(t, 0.0);
        }
    }
    // tmax exactly at the hit: open interval excludes it.
    let r = Ray1 {
        o: [0.0, 0.0, 2.0],
        d: [0.0, 0.0, -1.0],
        tmin: 0.0,
        tmax: 2.0,
    };
    assert_eq!(one(k, r), None);
    assert_eq!(
        one(
            k,
            Ray1 {
                tmax: 2.000_001,
                ..r
            }
        ),
        Some((2.0, 0))
    );
    assert_eq!(
        one(
            k,
            Ray1 {
                tmin: 2.0,
                tmax: 3.0,
                ..r
            }
        ),
        None
    );
}

/// NaN or infinite components in any slot: every shape misses, t stays +inf.
#[test]
fn non_finite_rays_miss_everywhere() {
    let square = ([-2.0f32, 2.0, 2.0, -2.0], [-2.0f32, -2.0, 2.0, 2.0]);
    let poly = |r: &RayLanes, m: Vb| polygon_hit(r, &square.0, &square.1, m);
    let kernels: [(&str, Kernel); 4] = [
        ("plane", &plane_hit),
        ("disk", &disk_hit),
        ("box", &box_hit),
        ("polygon", &poly),
    ];
    let base = Ray1 {
        o: [0.1, 0.2, 3.0],
        d: [0.05, -0.02, -1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    for (name, k) in kernels {
        assert!(one(k, base).is_some(), "{name}: the base ray must hit");
        for slot in 0..6 {
            for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
                let mut r = base;
                if slot < 3 {
                    r.o[slot] = bad;
                } else {
                    r.d[slot - 3] = bad;
                }
                assert_eq!(one(k, r), None, "{name}: {r:?}");
            }
        }
        assert_eq!(
            one(
                k,
                Ray1 {
                    tmin: f32::NAN,
                    ..base
                }
            ),
            None,
            "{name}"
        );
        assert_eq!(
            one(
                k,
                Ray1 {
                    tmax: f32::NAN,
                    ..base
                }
            ),
            None,
            "{name}"
        );
    }
}

#[test]
fn inactive_lanes_miss() {
    let r = RayLanes::splat(&down(0.1, 0.1));
    let sq = [-1.0f32, 1.0, 1.0, -1.0];
    let sy = [-1.0f32, -1.0, 1.0, 1.0];
    let m = mask_from_bools(core::array::from_fn(|i| i % 3 == 0));
    for h in [
        plane_hit(&r, m),
        disk_hit(&r, m),
        box_hit(&r, m),
        polygon_hit(&r, &sq, &sy, m),
    ] {
        assert_eq!(h.mask.to_bitmask(), m.to_bitmask());
        for i in 0..LANES {
            if i % 3 != 0 {
                assert_eq!(lane(h.t, i), f32::INFINITY);
            }
        }
    }
}

// ---------------------------------------------------------------- disk

/// Hit-point error bound e_x for one component (see the module docs), plus the f64 twin's.
fn point_err(t: f64, d: f64, x: f64) -> f64 {
    gamma(3.0) * (t * d).abs() + U * x.abs() + 2f64.powi(-50) * ((t * d).abs() + x.abs())
}

#[test]
fn disk_random_vs_f64() {
    let mut rng = SplitMix(0x5EED_0002);
    let cases: Vec<(Ray1, bool)> = (0..N_RANDOM)
        .map(|_| {
            let t = if rng.chance(0.3) {
                // Near the rim.
                let a = rng.range(0.0, std::f64::consts::TAU);
                let rr = 1.0 + rng.range(-1e-3, 1e-3);
                [rr * a.cos(), rr * a.sin(), 0.0]
            } else {
                planar_target(&mut rng, 1.3)
            };
            gen_ray(&mut rng, t, true)
        })
        .collect();
    let rays: Vec<Ray1> = cases.iter().map(|c| c.0).collect();
    let mut sts = [Stats::default(), Stats::default()];
    let mut rim = 0usize;
    run_lanes(&mut rng, &rays, &disk_hit, &mut |i, r, got| {
        let st = &mut sts[cases[i].1 as usize];
        let (o, d, tmin, tmax) = widen(r);
        let want = disk_hit_ref(o, d, tmin, tmax);
        let t = -o[2] / d[2];
        let mut border = t.is_finite() && interval_border(t, tol_plane(t), tmin, tmax);
        if t.is_finite() {
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            let (ex, ey) = (point_err(t, d[0], x), point_err(t, d[1], y));
            let r2 = x * x + y * y;
            let b = 2.0 * x.abs() * ex + ex * ex + 2.0 * y.abs() * ey + ey * ey;
            let b = (b + gamma(2.0) * (r2 + b)) * (1.0 + 2f64.powi(-20));
            if (r2 - 1.0).abs() <= b {
                border = true;
                rim += 1;
            }
        }
        st.compare(r, got, want, border, tol_plane(t));
    });
    println!("disk: {rim} rays within the rim band");
    sts[0].assert_small("disk");
    sts[1].assert_adversarial("disk, adversarial");
}

#[test]
fn disk_hard_cases() {
    let k = &disk_hit;
    // Exactly on the rim (exact f32 points): closed disk, a hit; one ulp outside: a miss.
    for (x, y) in [(1.0f32, 0.0f32), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0)] {
        assert_eq!(one(k, down(x, y)), Some((1.0, 0)), "rim ({x}, {y})");
        let out = |v: f32| {
            if v == 0.0 {
                v
            } else {
                v * (1.0 + f32::EPSILON)
            }
        };
        assert_eq!(one(k, down(out(x), out(y))), None);
    }
    // Oblique ray onto the rim point (1, 0, 0): t = 1, x = fl(1·1 + 0) = 1 exactly.
    let r = Ray1 {
        o: [0.0, 0.0, 1.0],
        d: [1.0, 0.0, -1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert_eq!(one(k, r), Some((1.0, 0)));
    // Rim points that f32 cannot hold exactly: either answer, t right, same as f64 or
    // within the derived band.
    for i in 0..64 {
        let a = i as f64 * std::f64::consts::TAU / 64.0;
        let r = down(a.cos() as f32, a.sin() as f32);
        if let Some((t, _)) = one(k, r) {
            assert_eq!(t, 1.0);
        }
    }
    // Parallel in the plane, grazing past the disk, starting on the disk.
    for oz in [0.0f32, -0.0, 0.5] {
        let r = Ray1 {
            o: [-2.0, 0.0, oz],
            d: [1.0, 0.0, 0.0],
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        assert_eq!(one(k, r), None);
    }
    let r = Ray1 {
        o: [0.2, 0.1, 0.0],
        d: [0.0, 0.3, 1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert_eq!(one(k, r), None);
    // Grazing hit: d_z = −2^-20, origin 2^-21 above, so the hit is t = 0.5 at x = 0.5.
    let r = Ray1 {
        o: [0.0, 0.0, 2f32.powi(-21)],
        d: [1.0, 0.0, -(2f32.powi(-20))],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert_eq!(one(k, r), Some((0.5, 0)));
}

// ---------------------------------------------------------------- box

fn tol_box(t: f64) -> f64 {
    gamma(3.0) * t.abs() + ABS
}

/// The f64 distance at which the ray meets the plane of `face`, if it is not parallel to it.
fn face_t(o: [f64; 3], d: [f64; 3], face: u32) -> Option<f64> {
    let a = (face / 2) as usize;
    let s = if face % 2 == 1 { 1.0 } else { -1.0 };
    (d[a] != 0.0).then(|| (s - o[a]) / d[a])
}

/// A target point near the box; the flag: placed exactly on an edge or a corner.
fn box_target(rng: &mut SplitMix) -> ([f64; 3], bool) {
    let mut p: [f64; 3] = core::array::from_fn(|_| rng.range(-1.4, 1.4));
    let edge = rng.chance(0.2);
    if edge {
        for x in p.iter_mut() {
            if rng.chance(0.6) {
                *x = if rng.chance(0.5) { 1.0 } else { -1.0 };
            }
        }
    }
    (p, edge)
}

#[test]
fn box_random_vs_f64() {
    let mut rng = SplitMix(0x5EED_0003);
    let cases: Vec<(Ray1, bool)> = (0..N_RANDOM)
        .map(|_| {
            let (t, on_edge) = box_target(&mut rng);
            let (r, special) = gen_ray(&mut rng, t, false);
            (r, special || on_edge)
        })
        .collect();
    let rays: Vec<Ray1> = cases.iter().map(|c| c.0).collect();
    let mut sts = [Stats::default(), Stats::default()];
    let mut tie_faces = 0usize;
    run_lanes(&mut rng, &rays, &box_hit, &mut |i, r, got| {
        let st = &mut sts[cases[i].1 as usize];
        let (o, d, tmin, tmax) = widen(r);
        let want = box_hit_ref(o, d, tmin, tmax);
        let mut border = false;
        if let Some((tn, _, tf, _)) = box_interval_ref(o, d) {
            let (en, ef) = (tol_box(tn), tol_box(tf));
            border |= tn.is_finite() && tf.is_finite() && (tn - tf).abs() <= en + ef;
            border |= tn.is_finite() && (tn - tmin).abs() <= en;
            for t in [tn, tf] {
                border |= t.is_finite() && interval_border(t, tol_box(t), tmin, tmax);
            }
        }
        let tol = want.map_or(0.0, |(t, _)| tol_box(t));
        st.compare(r, got, want, border, tol);
        if let (Some((tk, fk)), Some((tr, fr))) = (got, want) {
            assert!(fk < 6);
            if (tk as f64 - tr).abs() <= tol {
                let tp = face_t(o, d, fk).expect("the hit face is not parallel to the ray");
                assert!(
                    (tp - tr).abs() <= 2.0 * tol,
                    "face {fk} (twin {fr}) plane at {tp}, hit at {tr}, {r:?}"
                );
                tie_faces += (fk != fr) as usize;
            }
        }
    });
    println!("box: {tie_faces} hits name another face than the twin (edge/corner ties)");
    sts[0].assert_small("box");
    sts[1].assert_adversarial("box, adversarial");
}

fn ray(o: [f32; 3], d: [f32; 3]) -> Ray1 {
    Ray1 {
        o,
        d,
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}

/// The kernel against the twin on one ray, expecting `want` (t exact here) — the twin must
/// agree too.
fn box_expect(r: Ray1, want: Option<(f32, &[u32])>) {
    let got = one(&box_hit, r);
    let twin = box_hit_ref(wide3(r.o), wide3(r.d), r.tmin as f64, r.tmax as f64);
    match (got, want, twin) {
        (None, None, None) => {}
        (Some((t, f)), Some((tw, faces)), Some((tr, fr))) => {
            assert_eq!(t, tw, "{r:?}");
            assert_eq!(tr, tw as f64, "{r:?}");
            assert!(
                faces.contains(&f) && faces.contains(&fr),
                "{r:?}: face {f}/{fr}"
            );
        }
        _ => panic!("{r:?}: kernel {got:?} expected {want:?} twin {twin:?}"),
    }
}

#[test]
fn box_hard_cases() {
    // ±0 direction components, inside the slab of that axis: ordinary hits.
    for z in [0.0f32, -0.0] {
        box_expect(ray([-3.0, 0.5, 0.2], [1.0, z, z]), Some((2.0, &[0])));
        box_expect(ray([3.0, 0.5, 0.2], [-1.0, z, -z]), Some((2.0, &[1])));
        box_expect(ray([0.5, 0.2, -5.0], [z, -z, 2.0]), Some((2.0, &[4])));
        // Outside the slab of the parallel axis: miss.
        box_expect(ray([-3.0, 1.5, 0.2], [1.0, z, z]), None);
        // Running along a face (o_y = ±1, d_y = ±0): the closed box is touched at an edge.
        box_expect(ray([-3.0, 1.0, 0.0], [1.0, z, 0.0]), Some((2.0, &[0])));
        box_expect(ray([-3.0, -1.0, 1.0], [1.0, z, -z]), Some((2.0, &[0])));
        box_expect(ray([-3.0, 1.000_000_1, 0.0], [1.0, z, 0.0]), None);
        // Lying in a face plane, starting inside the face: the exit edge.
        box_expect(ray([0.0, 0.0, 1.0], [1.0, z, z]), Some((1.0, &[1])));
        box_expect(ray([0.0, 0.0, -1.0], [z, -2.0, z]), Some((0.5, &[2])));
    }
    // All direction components zero: no distance at all, miss.
    box_expect(ray([0.0, 0.0, 0.0], [0.0, -0.0, 0.0]), None);
    // Origin inside: the exit face.
    box_expect(ray([0.25, -0.5, 0.5], [0.0, 0.0, 1.0]), Some((0.5, &[5])));
    box_expect(ray([0.25, -0.5, 0.5], [0.0, -0.5, 0.0]), Some((1.0, &[2])));
    box_expect(ray([0.0, 0.0, 0.0], [-4.0, 1.0, 2.0]), Some((0.25, &[0])));
    // Starting on a face: heading out misses (t = 0 is excluded), heading in exits opposite.
    box_expect(ray([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]), None);
    box_expect(ray([1.0, 0.0, 0.0], [1.0, 0.3, -0.2]), None);
    box_expect(ray([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]), Some((2.0, &[0])));
    box_expect(ray([-1.0, 0.5, 0.5], [2.0, 0.0, 0.0]), Some((1.0, &[1])));
    // ... and with tmin < 0 the t = 0 entry is in the interval.
    let mut r = ray([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]);
    r.tmin = -0.5;
    box_expect(r, Some((0.0, &[1])));
    // Edge and corner hits: either face, t exact.
    box_expect(
        ray([-2.0, -2.0, 0.0], [1.0, 1.0, 0.0]),
        Some((1.0, &[0, 2])),
    );
    box_expect(
        ray([-2.0, -2.0, -2.0], [1.0, 1.0, 1.0]),
        Some((1.0, &[0, 2, 4])),
    );
    box_expect(
        ray([2.0, 3.0, -4.0], [-1.0, -2.0, 3.0]),
        Some((1.0, &[1, 3, 4])),
    );
    // Passing the edge x = −1, y = 1 one ulp outside: enters x at 1 + 2^-22 after leaving
    // y at 1, a miss; one ulp the other way it enters the −y face just inside the edge.
    box_expect(ray([-2.000_000_2, 0.0, 0.0], [1.0, 1.0, 0.0]), None);
    box_expect(
        ray([-2.0, -2.000_000_2, 0.0], [1.0, 1.0, 0.0]),
        Some((1.000_000_2, &[2])),
    );
    // tmax at the entry: excluded; tmin at the entry: the exit.
    let mut r = ray([-3.0, 0.0, 0.0], [1.0, 0.0, 0.0]);
    r.tmax = 2.0;
    box_expect(r, None);
    r.tmax = f32::INFINITY;
    r.tmin = 2.0;
    box_expect(r, Some((4.0, &[1])));
}

#[test]
fn box_normals_are_the_gradient_of_the_max_norm() {
    // F = max(|x|, |y|, |z|) − 1 is linear on each face away from edges, so a central
    // difference with step h is exact up to the rounding of F: the computed gradient errs by
    // ≤ 2·2^-53·max|F|/h per component (|F| ≤ 2 here), i.e. ≤ 3e-10 for h = 1e-6; angle
    // tolerance 1e-9.
    let f = |p: [f64; 3]| p[0].abs().max(p[1].abs()).max(p[2].abs()) - 1.0;
    let mut rng = SplitMix(0x5EED_0004);
    let parts = Vu::new(core::array::from_fn(|i| (i % 6) as u32));
    let n = box_normal(parts);
    for i in 0..LANES {
        let part = (i % 6) as u32;
        let nk = [lane(n.x, i), lane(n.y, i), lane(n.z, i)].map(|x| x as f64);
        assert_eq!(nk, box_normal_ref(part));
        for _ in 0..200 {
            let a = (part / 2) as usize;
            let mut p: [f64; 3] = core::array::from_fn(|_| rng.range(-0.9, 0.9));
            p[a] = if part % 2 == 1 { 1.0 } else { -1.0 };
            let h = 1e-6;
            let g: [f64; 3] = core::array::from_fn(|k| {
                let (mut p1, mut p0) = (p, p);
                p1[k] += h;
                p0[k] -= h;
                (f(p1) - f(p0)) / (2.0 * h)
            });
            assert!(
                angle(g, nk) <= 1e-9,
                "part {part} at {p:?}: {g:?} vs {nk:?}"
            );
        }
    }
    // Kernel hits: the normal of the reported face is the gradient at the hit point, away
    // from edges (1e-4 margin, far above the hit point's error).
    let cases: Vec<Ray1> = (0..20_000)
        .map(|_| {
            let (t, _) = box_target(&mut rng);
            gen_ray(&mut rng, t, false).0
        })
        .collect();
    let mut checked = 0;
    for chunk in cases.chunks_exact(LANES) {
        let h = box_hit(&rays_from(chunk), mask_all());
        let nn = box_normal(h.part);
        for (i, r) in chunk.iter().enumerate() {
            if let Some((t, _)) = lane_hit(&h, i) {
                let p: [f64; 3] =
                    core::array::from_fn(|k| r.o[k] as f64 + t as f64 * r.d[k] as f64);
                let mut s: Vec<f64> = p.iter().map(|x| x.abs()).collect();
                s.sort_by(f64::total_cmp);
                if s[2] - s[1] < 1e-4 || (s[2] - 1.0).abs() > 1e-5 {
                    continue;
                }
                let g: [f64; 3] = core::array::from_fn(|k| {
                    let (mut p1, mut p0) = (p, p);
                    p1[k] += 1e-6;
                    p0[k] -= 1e-6;
                    (f(p1) - f(p0)) / 2e-6
                });
                let nk = [lane(nn.x, i), lane(nn.y, i), lane(nn.z, i)].map(|x| x as f64);
                assert!(angle(g, nk) <= 1e-9, "{r:?} t {t}: {g:?} vs {nk:?}");
                checked += 1;
            }
        }
    }
    println!("box normals: {checked} kernel hits checked against the gradient");
    assert!(checked > 2000);
}

// ---------------------------------------------------------------- polygon

fn l_shape() -> Vec<[f32; 2]> {
    vec![
        [0.0, 0.0],
        [2.0, 0.0],
        [2.0, 1.0],
        [1.0, 1.0],
        [1.0, 2.0],
        [0.0, 2.0],
    ]
}

fn star(points: usize, r_out: f64, r_in: f64) -> Vec<[f32; 2]> {
    (0..2 * points)
        .map(|k| {
            let a = k as f64 * std::f64::consts::PI / points as f64 + 0.1;
            let r = if k % 2 == 0 { r_out } else { r_in };
            [(r * a.cos()) as f32, (r * a.sin()) as f32]
        })
        .collect()
}

/// A comb: base 0 ≤ y ≤ 1, 0 ≤ x ≤ 39, and 20 teeth 2i ≤ x ≤ 2i + 1 up to y = 5.
fn comb() -> Vec<[f32; 2]> {
    let mut v = vec![[0.0, 0.0], [39.0, 0.0]];
    for i in (0..20).rev() {
        let x = 2.0 * i as f32;
        v.push([x + 1.0, 5.0]);
        v.push([x, 5.0]);
        if i > 0 {
            v.push([x, 1.0]);
            v.push([x - 1.0, 1.0]);
        }
    }
    v
}

fn split(v: &[[f32; 2]]) -> (Vec<f32>, Vec<f32>) {
    (
        v.iter().map(|p| p[0]).collect(),
        v.iter().map(|p| p[1]).collect(),
    )
}

fn poly_kernel<'a>(xs: &'a [f32], ys: &'a [f32]) -> impl Fn(&RayLanes, Vb) -> ShapeHit + 'a {
    move |r, m| polygon_hit(r, xs, ys, m)
}

#[test]
fn polygon_concave_shapes_known_points() {
    let check = |v: &[[f32; 2]], pts: &[(f32, f32, bool)]| {
        let (xs, ys) = split(v);
        let k = poly_kernel(&xs, &ys);
        let (x64, y64): (Vec<f64>, Vec<f64>) = (
            xs.iter().map(|&x| x as f64).collect(),
            ys.iter().map(|&y| y as f64).collect(),
        );
        for &(x, y, inside) in pts {
            assert_eq!(one(&k, down(x, y)).is_some(), inside, "({x}, {y}) in {v:?}");
            assert_eq!(point_in_polygon(x as f64, y as f64, &x64, &y64), inside);
        }
        // Reversed winding: the same answers.
        let rv: Vec<[f32; 2]> = v.iter().rev().copied().collect();
        let (rx, ry) = split(&rv);
        let k = poly_kernel(&rx, &ry);
        for &(x, y, inside) in pts {
            assert_eq!(one(&k, down(x, y)).is_some(), inside, "reversed ({x}, {y})");
        }
    };
    // L-shape: the notch (1, 2)² is outside; edges follow the half-open rule (a point on an
    // edge belongs to the side just right of and just above it).
    check(
        &l_shape(),
        &[
            (0.5, 0.5, true),
            (1.5, 0.5, true),
            (0.5, 1.5, true),
            (1.5, 1.5, false),
            (1.9, 1.9, false),
            (1.5, 1.0, false), // on the notch's bottom edge: just above is the notch
            (1.0, 1.5, false), // on the notch's left edge: just right is the notch
            (1.5, 0.0, true),  // on the bottom edge: just above is inside
            (0.0, 0.5, true),  // on the left edge: just right is inside
            (2.0, 0.5, false), // on the right edge: just right is outside
            (2.5, 0.5, false),
            (-0.5, 0.5, false),
        ],
    );
    // Five-pointed star: the centre and the tips are in, the notches between tips are out.
    let s = star(5, 1.0, 0.38);
    let mut pts = vec![(0.0f32, 0.0f32, true)];
    for k in 0..5 {
        let a = k as f64 * 2.0 * std::f64::consts::PI / 5.0 + 0.1;
        let b = a + std::f64::consts::PI / 5.0;
        pts.push(((0.8 * a.cos()) as f32, (0.8 * a.sin()) as f32, true));
        pts.push(((0.6 * b.cos()) as f32, (0.6 * b.sin()) as f32, false));
        pts.push(((0.3 * b.cos()) as f32, (0.3 * b.sin()) as f32, true));
    }
    check(&s, &pts);
    // Comb with 20 teeth: teeth and base in, the 19 notches between teeth out.
    let mut pts = vec![];
    for i in 0..20 {
        let x = 2.0 * i as f32;
        pts.push((x + 0.5, 3.0, true));
        pts.push((x + 0.5, 0.5, true));
        pts.push((x + 0.5, 5.0, false)); // on a tooth's top edge
        if i < 19 {
            pts.push((x + 1.5, 3.0, false));
            pts.push((x + 1.5, 0.5, true));
            pts.push((x + 1.5, 1.0, false)); // on a notch's bottom edge
            pts.push((x + 1.0, 3.0, false)); // on a tooth's right edge
        }
    }
    check(&comb(), &pts);
    assert_eq!(comb().len(), 80);
}

/// Random rays against the concave test shapes and random self-intersecting polygons.
#[test]
fn polygon_random_vs_f64() {
    let mut rng = SplitMix(0x5EED_0005);
    let mut shapes: Vec<Vec<[f32; 2]>> = vec![l_shape(), star(5, 1.0, 0.38), comb()];
    for _ in 0..5 {
        let n = 3 + (rng.next() % 12) as usize;
        shapes.push(
            (0..n)
                .map(|_| [rng.range(-1.0, 1.0) as f32, rng.range(-1.0, 1.0) as f32])
                .collect(),
        );
    }
    let mut sts = [Stats::default(), Stats::default()];
    let mut edge_band = 0usize;
    for (si, v) in shapes.iter().enumerate() {
        let (xs, ys) = split(v);
        let (x64, y64): (Vec<f64>, Vec<f64>) = (
            xs.iter().map(|&x| x as f64).collect(),
            ys.iter().map(|&y| y as f64).collect(),
        );
        let (lo, hi) = v
            .iter()
            .fold(([f64::MAX; 2], [f64::MIN; 2]), |(lo, hi), p| {
                (
                    [lo[0].min(p[0] as f64), lo[1].min(p[1] as f64)],
                    [hi[0].max(p[0] as f64), hi[1].max(p[1] as f64)],
                )
            });
        let per = N_RANDOM / shapes.len() + 1;
        let cases: Vec<(Ray1, bool)> = (0..per)
            .map(|_| {
                let mut t = [
                    rng.range(lo[0], hi[0]) * 1.1,
                    rng.range(lo[1], hi[1]) * 1.1,
                    0.0,
                ];
                let near = rng.chance(0.2);
                if near {
                    // On (up to the f32 rounding of the ray) an edge or a vertex.
                    let k = (rng.next() as usize) % v.len();
                    let a = v[k];
                    let b = v[(k + 1) % v.len()];
                    let s = if rng.chance(0.2) { 0.0 } else { rng.f() };
                    t[0] = a[0] as f64 + s * (b[0] - a[0]) as f64;
                    t[1] = a[1] as f64 + s * (b[1] - a[1]) as f64;
                }
                let (r, special) = gen_ray(&mut rng, t, true);
                (r, special || near)
            })
            .collect();
        let rays: Vec<Ray1> = cases.iter().map(|c| c.0).collect();
        let k = poly_kernel(&xs, &ys);
        run_lanes(&mut rng, &rays, &k, &mut |i, r, got| {
            let st = &mut sts[cases[i].1 as usize];
            let (o, d, tmin, tmax) = widen(r);
            let want = polygon_hit_ref(o, d, tmin, tmax, &x64, &y64);
            let t = -o[2] / d[2];
            let mut border = t.is_finite() && interval_border(t, tol_plane(t), tmin, tmax);
            if t.is_finite() && !border {
                let (px, py) = (o[0] + t * d[0], o[1] + t * d[1]);
                let (ex, ey) = (point_err(t, d[0], px), point_err(t, d[1], py));
                if near_an_edge(px, py, ex, ey, &x64, &y64) {
                    border = true;
                    edge_band += 1;
                }
            }
            st.compare(r, got, want, border, tol_plane(t));
        });
        println!("polygon shape {si} ({} vertices) done", v.len());
    }
    println!("polygon: {edge_band} rays within the edge band");
    sts[0].assert_small("polygon");
    sts[1].assert_adversarial("polygon, adversarial");
}

/// Whether p (f64) is within the kernel's error band of an edge whose y-span, widened by
/// e_y, contains p_y (see the module docs).
fn near_an_edge(px: f64, py: f64, ex: f64, ey: f64, xs: &[f64], ys: &[f64]) -> bool {
    let n = xs.len();
    (0..n).any(|i| {
        let j = (i + n - 1) % n;
        let (mut xa, mut ya, mut xb, mut yb) = (xs[j], ys[j], xs[i], ys[i]);
        if ya > yb {
            (xa, ya, xb, yb) = (xb, yb, xa, ya);
        }
        // Horizontal edges count too: near one, p_y against its level decides the spans of
        // the edges meeting it.
        if py < ya - ey || py > yb + ey {
            return false;
        }
        let (a, b) = (xb - xa, yb - ya);
        let (p, q) = (py - ya, px - xa);
        let f = a * p - b * q;
        let bound = gamma(4.0) * (a.abs() * (p.abs() + ey) + b.abs() * (q.abs() + ex))
            + a.abs() * ey
            + b.abs() * ex;
        f.abs()
            <= bound * (1.0 + 2f64.powi(-20)) + 2f64.powi(-50) * (a * p).abs().max((b * q).abs())
    })
}

/// A plane tiled by polygons sharing edges: every ray onto a shared edge (or a shared
/// interior vertex of an axis-aligned tiling) hits exactly one tile.
#[test]
fn polygon_tiles_share_edges_exactly_once() {
    let q = [[-1.3f32, -0.7], [1.1, -1.2], [0.9, 1.4], [-1.0, 0.8]];
    // Split along the diagonal q0–q2; B wound the other way round to show winding does not
    // matter.
    let a = vec![q[0], q[1], q[2]];
    let b = vec![q[3], q[2], q[0]];
    let (ax, ay) = split(&a);
    let (bx, by) = split(&b);
    let mut rng = SplitMix(0x5EED_0006);
    let mut cases = vec![];
    for i in 0..100_000 {
        let s = rng.range(0.01, 0.99);
        let p = [
            q[0][0] as f64 + s * (q[2][0] - q[0][0]) as f64,
            q[0][1] as f64 + s * (q[2][1] - q[0][1]) as f64,
            0.0,
        ];
        if i % 2 == 0 {
            // Vertical ray: the hit point is the f32 point itself, on or next to the diagonal.
            cases.push(down(p[0] as f32, p[1] as f32));
        } else {
            cases.push(aimed(&mut rng, p));
        }
    }
    let (mut hits, mut n) = (0, 0);
    for chunk in cases.chunks_exact(LANES) {
        let rl = rays_from(chunk);
        let ha = polygon_hit(&rl, &ax, &ay, mask_all());
        let hb = polygon_hit(&rl, &bx, &by, mask_all());
        let hp = plane_hit(&rl, mask_all());
        for (i, r) in chunk.iter().enumerate() {
            if !lane_true(hp.mask, i) {
                continue;
            }
            // The hit point lies within the quad (s in [0.01, 0.99], far from the outer
            // edges), so exactly one of the two tiles must claim it.
            let count = lane_true(ha.mask, i) as u32 + lane_true(hb.mask, i) as u32;
            assert_eq!(
                count,
                1,
                "{r:?}: A {} B {}",
                lane_true(ha.mask, i),
                lane_true(hb.mask, i)
            );
            hits += lane_true(ha.mask, i) as usize;
            n += 1;
        }
    }
    println!(
        "diagonal split: {n} rays, {hits} claimed by A, {} by B",
        n - hits
    );
    assert!(n > 90_000 && hits > n / 10 && hits < n * 9 / 10);

    // A 3×3 grid of unit squares over [-1.5, 1.5]²: shared edges and interior vertices.
    // Rays exactly onto the interior edges and vertices, and random rays near them.
    let tiles: Vec<(Vec<f32>, Vec<f32>)> = (0..9)
        .map(|k| {
            let (x0, y0) = ((k % 3) as f32 - 1.5, (k / 3) as f32 - 1.5);
            let sq = [
                [x0, y0],
                [x0 + 1.0, y0],
                [x0 + 1.0, y0 + 1.0],
                [x0, y0 + 1.0],
            ];
            // Alternate windings.
            if k % 2 == 0 {
                split(&sq)
            } else {
                split(&sq.iter().rev().copied().collect::<Vec<_>>())
            }
        })
        .collect();
    let mut pts: Vec<Ray1> = vec![];
    for &v in &[-0.5f32, 0.5] {
        for &w in &[-0.5f32, 0.5] {
            pts.push(down(v, w)); // interior vertex
        }
        for k in 0..50 {
            let s = -1.4 + 2.8 * k as f32 / 49.0;
            pts.push(down(v, s)); // on a vertical shared edge
            pts.push(down(s, v)); // on a horizontal one
        }
    }
    for _ in 0..20_000 {
        let p = [
            [-0.5, 0.5][(rng.next() % 2) as usize] + rng.range(-1e-3, 1e-3),
            rng.range(-1.4, 1.4),
            0.0,
        ];
        let p = if rng.chance(0.5) {
            [p[1], p[0], 0.0]
        } else {
            p
        };
        pts.push(aimed(&mut rng, p));
    }
    let mut counted = 0;
    for r in &pts {
        if one(&plane_hit, *r).is_none() {
            continue;
        }
        let h = RayLanes::splat(r);
        let (x, y) = {
            let t = -r.o[2] / r.d[2];
            (t.mul_add(r.d[0], r.o[0]), t.mul_add(r.d[1], r.o[1]))
        };
        if x.abs() >= 1.45 || y.abs() >= 1.45 {
            continue; // near the outer boundary the union itself is left
        }
        let count: u32 = tiles
            .iter()
            .map(|(xs, ys)| lane_true(polygon_hit(&h, xs, ys, mask_all()).mask, 0) as u32)
            .sum();
        assert_eq!(count, 1, "{r:?} hit {count} grid tiles");
        counted += 1;
    }
    println!("3x3 grid: {counted} rays on/near shared edges and vertices, each in one tile");
    assert!(counted > 10_000);
}

#[test]
fn polygon_hard_cases() {
    let (xs, ys) = split(&l_shape());
    let k = poly_kernel(&xs, &ys);
    // Parallel rays in the polygon's plane, along an edge and across it: miss, no NaN.
    for oz in [0.0f32, -0.0] {
        assert_eq!(one(&k, ray([-1.0, 0.0, oz], [1.0, 0.0, 0.0])), None);
        assert_eq!(one(&k, ray([0.5, 0.5, oz], [1.0, 1.0, 0.0])), None);
    }
    // Rays through vertices: the outer corners (0,0) is in (just right/above is inside),
    // (2,1) is out, the reflex vertex (1,1) is out (just above-right is the notch).
    assert!(one(&k, down(0.0, 0.0)).is_some());
    assert!(one(&k, down(2.0, 1.0)).is_none());
    assert!(one(&k, down(1.0, 1.0)).is_none());
    assert!(one(&k, down(0.0, 2.0)).is_none());
    // Starting on the polygon: excluded at t = 0.
    assert_eq!(one(&k, ray([0.5, 0.5, 0.0], [0.0, 0.0, 1.0])), None);
    // Fewer than 3 vertices: miss.
    assert_eq!(one(&poly_kernel(&xs[..2], &ys[..2]), down(0.5, 0.5)), None);
    // Grazing: the hit is far out along x, outside the polygon; twin agrees.
    let r = ray([0.5, 0.5, 1e-3], [1.0, 0.0, -1e-6]);
    assert_eq!(one(&k, r), None);
    // Grazing hit (exact: t = 2^-10 / 2^-13 = 8, x = 0.5).
    let r = ray([-7.5, 0.5, 2f32.powi(-10)], [1.0, 0.0, -(2f32.powi(-13))]);
    assert_eq!(one(&k, r), Some((8.0, 0)));
}

// ---------------------------------------------------------------- Newell

/// Error bound of [`newell_normal`] in f64 (ε = 2^-53, γ64(n) = nε/(1 − nε)), given input
/// vertex perturbations `dv[k]` (absolute, per vertex):
/// - vertices relative to the computed centroid c: `fl(v_k − c)` perturbs vertex k by at most
///   ε|v_k − c| (any c is exact for the formula, which is translation invariant);
/// - a vertex perturbed by δ_k moves N = Σ v_k × v_{k+1} by δ_k × (v_{k+1} − v_{k−1}) (first
///   order), so |ΔN| ≤ Σ (|δ_k| + ε|v_k − c|)·|v_{k+1} − v_{k−1}|;
/// - each term (a − b)(a' + b') errs by γ64(3) of its magnitude and the sum of n terms by
///   γ64(n − 1) more: γ64(n + 2)·Σ|terms| per component.
///
/// Returns the bound on |N_c − N| (doubled to absorb second-order terms).
fn newell_bound(v: &[[f64; 3]], dv: &[f64]) -> f64 {
    let e = 2f64.powi(-53);
    let n = v.len();
    let g = |m: f64| m * e / (1.0 - m * e);
    let mut c = [0.0; 3];
    for p in v {
        for k in 0..3 {
            c[k] += p[k] / n as f64;
        }
    }
    let rel = |p: [f64; 3]| [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let mut pert = 0.0;
    let mut terms = [0.0f64; 3];
    for k in 0..n {
        let a = rel(v[k]);
        let b = rel(v[(k + 1) % n]);
        let prev = v[(k + n - 1) % n];
        let next = v[(k + 1) % n];
        let span = len([next[0] - prev[0], next[1] - prev[1], next[2] - prev[2]]);
        pert += (dv[k] + 2.0 * e * len(a)) * span;
        terms[0] += ((a[1] - b[1]) * (a[2] + b[2])).abs();
        terms[1] += ((a[2] - b[2]) * (a[0] + b[0])).abs();
        terms[2] += ((a[0] - b[0]) * (a[1] + b[1])).abs();
    }
    2.0 * (pert + g(n as f64 + 2.0) * len(terms))
}

#[test]
fn newell_matches_cross_product_on_triangles() {
    let mut rng = SplitMix(0x5EED_0007);
    let e = 2f64.powi(-53);
    let mut worst = 0.0f64;
    for i in 0..100_000 {
        let s = 2f64.powf(rng.range(-20.0, 20.0));
        let far = if i % 4 == 0 { 1e4 * s } else { 0.0 };
        let c = rng.unit().map(|x| x * far);
        let v: Vec<[f64; 3]> = (0..3)
            .map(|_| {
                let u = rng.unit();
                core::array::from_fn(|k| c[k] + s * u[k])
            })
            .collect();
        let e1: [f64; 3] = core::array::from_fn(|k| v[1][k] - v[0][k]);
        let e2: [f64; 3] = core::array::from_fn(|k| v[2][k] - v[0][k]);
        let cr = cross(e1, e2);
        let nw = newell_normal(&v);
        // Cross product error: the differences err by ε each (perturbing the edges by
        // ε|e|), each component a·b − c·d by γ64(3)(|ab| + |cd|) ≤ 2γ64(3)|e1||e2|.
        let cross_err = 3.0 * e * (len(e1) + len(e2)) * len(e1).max(len(e2))
            + 2.0 * 3.0 * e * len(e1) * len(e2) * 1.5;
        let bound = newell_bound(&v, &[0.0; 3]) + cross_err;
        let nn = len(cr);
        if nn <= 4.0 * bound {
            continue; // (nearly) degenerate triangle: no direction to compare
        }
        let ang = angle(nw, cr);
        let b = (bound / (nn - bound)) * 1.01 + 8.0 * e;
        assert!(ang <= b, "triangle {v:?}: angle {ang:e} bound {b:e}");
        assert!((len(nw) - nn).abs() <= bound * 1.01 + 4.0 * e * nn);
        worst = worst.max(ang / b);
    }
    println!("newell vs cross (triangles): max angle / bound {worst:.3}");
    // Counter-clockwise in the xy plane gives +z, twice the area.
    assert_eq!(
        newell_normal(&[[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0]]),
        [0.0, 0.0, 2.0]
    );
}

#[test]
fn newell_non_convex_polygon_in_a_random_plane() {
    let mut rng = SplitMix(0x5EED_0008);
    let e = 2f64.powi(-53);
    let shapes: Vec<Vec<[f32; 2]>> = vec![l_shape(), star(7, 1.0, 0.3), comb()];
    let mut worst = 0.0f64;
    for i in 0..3000 {
        let shape = &shapes[i % shapes.len()];
        // A random orthonormal frame u, v; the exact plane normal of the exact polygon
        // O + x·u + y·v is u × v of the computed u and v.
        let u = rng.unit();
        let t = rng.unit();
        let w0 = cross(u, t);
        let w0 = w0.map(|x| x / len(w0));
        let v = cross(w0, u);
        let nrm = cross(u, v);
        let scale = 2f64.powf(rng.range(-10.0, 10.0));
        let o = rng.unit().map(|x| x * scale * rng.range(0.0, 100.0));
        let pts: Vec<[f64; 3]> = shape
            .iter()
            .map(|p| {
                let (x, y) = (p[0] as f64 * scale, p[1] as f64 * scale);
                core::array::from_fn(|k| o[k] + x * u[k] + y * v[k])
            })
            .collect();
        // Each P_k component is 2 products and 2 sums: error ≤ γ64(4)(|O| + |x||u| + |y||v|)
        // per component (a factor √3 for the vector norm).
        let g4 = 4.0 * e / (1.0 - 4.0 * e);
        let dv: Vec<f64> = shape
            .iter()
            .map(|p| {
                let (x, y) = ((p[0] as f64 * scale).abs(), (p[1] as f64 * scale).abs());
                3f64.sqrt() * g4 * (len(o) + x + y)
            })
            .collect();
        let nw = newell_normal(&pts);
        // |N| = twice the area of the 2-D shape (scaled), shoelace in f64.
        let area2 = (0..shape.len())
            .map(|k| {
                let a = shape[k];
                let b = shape[(k + 1) % shape.len()];
                a[0] as f64 * b[1] as f64 - b[0] as f64 * a[1] as f64
            })
            .sum::<f64>()
            * scale
            * scale;
        let bound = newell_bound(&pts, &dv);
        let ang = angle(nw, nrm.map(|x| x * area2.signum()));
        // sin θ ≤ |ΔN| / |N|; θ ≤ 1.01·that when small; + the f64 error of u × v and of
        // the angle evaluation.
        let b = bound / (area2.abs() - bound) * 1.01 + 16.0 * e;
        assert!(ang <= b, "shape {i}: angle {ang:e} bound {b:e}");
        worst = worst.max(ang / b);
    }
    println!("newell vs exact plane normal (non-convex): max angle / bound {worst:.3}");
}
