//! Slab kernels against the f64 reference, at whatever LANES this build has.
//!
//! Error bounds (u = 2^-24, γ(n) = n·u / (1 - n·u); f64 reference error ≤ γ(2) in f64 ≈
//! 2^-52 relative, η = 2^-150 the absolute error of an f32 product that underflows):
//! - Each plane distance `t_c = fl(fl(b - o) · fl(1/d))` has `|t_c - t| <= γ(3)|t| + η`. The
//!   entry distance is a max of such terms and the exact `tmin`; whichever term wins, the max
//!   errs by no more than its own bound at the true maximum: `|tnear_c - n| <= γ(3)|n| + η`.
//!   Against the f64 reference: `TOL_T_REL = γ(3) + 2^-51` (covers γ(2) in f64 and the cross
//!   terms) and `TOL_T_ABS = 2^-149`.
//! - Conservative: shown in `slab.rs`'s module docs; asserted here with zero exceptions.
//! - A false positive needs `tnear_c <= tfar_c'` where `tnear_c >= n - γ(3)|n| - η` and the
//!   widened `tfar_c' = fl(fl(tfar_c (1 ± 8u)) + 2^-126)` with `tfar_c <= f + γ(3)|f| + η`, so
//!   `tfar_c' <= f + |f|(3u + 8u + 2u)(1 + O(u)) + 2^-126 (1 + u) + 2η` (both signs of `f`),
//!   i.e. `n - f <= 3u|n| + 13u|f| + 2^-126 + ...`. Rounded up to absorb the second-order and
//!   f64 terms: `BORDER = 4u|n| + 14u|f| + 2^-125`. A reference miss with `n - f <= BORDER` is
//!   "borderline"; every kernel false positive must be borderline, or "saturated": all
//!   non-parallel far distances and `tmax` at or beyond f32::MAX (so the kernel's far may be
//!   +inf), or the mirror image at -f32::MAX with `tmin` (see `slab.rs`).

use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::reference::slab::{slab_ref, slab_ref_interval};
use luch_kernels::simd::{bits, lane, lane_true, mask_from_bools, mask_none, Vb, Vf, LANES};
use luch_kernels::slab::{
    octant_of, slab_1xn, slab_1xn_octant, slab_packet, slab_scalar, OctantBoxes, SlabRay1, SlabRays,
};

const U: f64 = 1.0 / 16_777_216.0; // 2^-24

fn gamma(n: f64) -> f64 {
    n * U / (1.0 - n * U)
}

fn tol_t_rel() -> f64 {
    gamma(3.0) + 2f64.powi(-51)
}
const TOL_T_ABS: f64 = 1.401298464324817e-45; // 2^-149

fn border(n: f64, f: f64) -> f64 {
    4.0 * U * n.abs() + 14.0 * U * f.abs() + 2f64.powi(-125)
}

/// Whether the kernel's distances may saturate so that `tnear_c` and the widened `tfar_c'`
/// are the same infinity: `tmax` and every non-parallel exit at or beyond f32::MAX (up to
/// γ(3) rounding), or `tmin` and every non-parallel entry at or beyond -f32::MAX.
fn saturated(c: &Case) -> bool {
    let big = f32::MAX as f64 * (1.0 - 4.0 * U);
    if !(0..3).all(|a| c.bmin[a] <= c.bmax[a]) {
        return false; // empty boxes must never hit, saturated or not
    }
    let r = &c.ray;
    let (mut exit, mut entry) = (r.tmax as f64, r.tmin as f64);
    for a in 0..3 {
        if r.d[a] != 0.0 {
            let t0 = (c.bmin[a] as f64 - r.o[a] as f64) / r.d[a] as f64;
            let t1 = (c.bmax[a] as f64 - r.o[a] as f64) / r.d[a] as f64;
            exit = exit.min(t0.max(t1));
            entry = entry.max(t0.min(t1));
        }
    }
    exit >= big || entry <= -big
}

/// SplitMix64 (Steele, Lea & Flood 2014): small, fixed-seed, good enough for test inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        luch_kernels::rng::splitmix64(&mut self.0)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn uniform(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn coin(&mut self, p: f64) -> bool {
        self.unit() < p
    }
}

/// One test case: a ray (direction, not reciprocal) and a box.
#[derive(Clone, Copy, Debug)]
struct Case {
    ray: Ray1,
    bmin: [f32; 3],
    bmax: [f32; 3],
}

/// The next f32 below / above `x` (finite `x`), without relying on a newer std.
fn next_down(x: f32) -> f32 {
    if x == 0.0 {
        -f32::from_bits(1)
    } else if x > 0.0 {
        f32::from_bits(x.to_bits() - 1)
    } else {
        f32::from_bits(x.to_bits() + 1)
    }
}

fn next_up(x: f32) -> f32 {
    -next_down(-x)
}

fn inv(d: [f32; 3]) -> [f32; 3] {
    [1.0 / d[0], 1.0 / d[1], 1.0 / d[2]]
}

#[derive(Default, Debug)]
struct Stats {
    cases: u64,
    ref_hits: u64,
    false_pos: u64,
    borderline: u64,
    saturated_fp: u64,
    /// Largest |t_kernel - t_ref| / |t_ref| seen on hits, in units of u.
    max_t_err_u: f64,
}

impl Stats {
    /// Compare one kernel lane (hit, t) with the reference and with `slab_scalar`.
    fn check(&mut self, c: &Case, hit: bool, t: f32, what: &str) {
        let r = &c.ray;
        self.cases += 1;
        // slab_scalar must agree bit for bit.
        let s = slab_scalar(r.o, inv(r.d), r.tmin, r.tmax, c.bmin, c.bmax);
        match s {
            Some(ts) => assert!(
                hit && ts.to_bits() == t.to_bits(),
                "{what}: scalar Some({ts:e}) vs kernel ({hit}, {t:e}) for {c:?}"
            ),
            None => assert!(
                !hit && t == f32::INFINITY,
                "{what}: scalar None vs kernel ({hit}, {t:e}) for {c:?}"
            ),
        }
        let interval = slab_ref_interval(r.o, r.d, r.tmin, r.tmax, c.bmin, c.bmax);
        let reference = slab_ref(r.o, r.d, r.tmin, r.tmax, c.bmin, c.bmax);
        if let Some((n, f)) = interval {
            if n > f && n.is_finite() && f.is_finite() && n - f <= border(n, f) {
                self.borderline += 1;
            }
        }
        match reference {
            Some((n, _f)) => {
                self.ref_hits += 1;
                assert!(
                    hit,
                    "{what}: conservative test culled a hit box: {c:?}, ref {reference:?}"
                );
                assert!(t >= r.tmin, "{what}: entry {t:e} below tmin: {c:?}");
                let tol = tol_t_rel() * n.abs() + TOL_T_ABS;
                if t.is_infinite() {
                    // Saturated entry: the reference must be beyond f32::MAX, same side.
                    assert!(
                        n * t.signum() as f64 * (1.0 + tol_t_rel()) >= f32::MAX as f64,
                        "{what}: entry saturated to {t} but ref {n:e}: {c:?}"
                    );
                } else {
                    let err = (t as f64 - n).abs();
                    assert!(
                        err <= tol,
                        "{what}: entry {t:e} vs ref {n:e} (err {err:e} > {tol:e}): {c:?}"
                    );
                    // Relative error only where the absolute term cannot matter.
                    if n.abs() >= f32::MIN_POSITIVE as f64 {
                        self.max_t_err_u = self.max_t_err_u.max(err / n.abs() / U);
                    }
                }
            }
            None => {
                if hit {
                    self.false_pos += 1;
                    if saturated(c) {
                        self.saturated_fp += 1;
                    } else {
                        let (n, f) = interval.unwrap_or_else(|| {
                            panic!("{what}: hit an empty box or off-slab parallel ray: {c:?}")
                        });
                        assert!(
                            f.is_finite() && n - f <= border(n, f),
                            "{what}: false positive outside the bound: n={n:e} f={f:e} \
                             (n-f={:e} > {:e}): {c:?}",
                            n - f,
                            border(n, f)
                        );
                    }
                }
            }
        }
    }

    fn report(&self, name: &str) {
        println!(
            "{name} (LANES={LANES}): {} cases, {} reference hits, {} false positives \
             ({} saturated beyond f32::MAX), {} borderline reference misses, \
             max entry error {:.3} u",
            self.cases,
            self.ref_hits,
            self.false_pos,
            self.saturated_fp,
            self.borderline,
            self.max_t_err_u
        );
        // The per-case asserts already tie each false positive to a borderline or saturated
        // case; the counts themselves must agree with that.
        assert!(self.false_pos - self.saturated_fp <= self.borderline);
        assert!(self.max_t_err_u <= tol_t_rel() / U + 1e-9);
    }
}

// ---------------------------------------------------------------------------------------------
// Generators

fn dir_comp(rng: &mut Rng) -> f32 {
    match rng.below(10) {
        0 => 0.0,
        1 => -0.0,
        2 => [1.0, -1.0, 0.5, -0.25][rng.below(4) as usize],
        _ => {
            let v = rng.uniform(-1.0, 1.0);
            // Keep |d| well inside the documented domain [2^-126, 2^126].
            if v.abs() < 1e-6 {
                0.75
            } else {
                v as f32
            }
        }
    }
}

fn gen_dir(rng: &mut Rng) -> [f32; 3] {
    let mut d = [dir_comp(rng), dir_comp(rng), dir_comp(rng)];
    if d.iter().all(|&x| x == 0.0) {
        d[rng.below(3) as usize] = 1.0;
    }
    d
}

fn gen_interval(rng: &mut Rng) -> (f32, f32) {
    let tmin = if rng.coin(0.5) {
        0.0
    } else {
        rng.uniform(-1.0, 2.0) as f32
    };
    let tmax = match rng.below(20) {
        0..=3 => f32::INFINITY,
        4 => tmin,
        _ => tmin + rng.uniform(0.0, 8.0) as f32,
    };
    (tmin, tmax)
}

fn gen_ray(rng: &mut Rng) -> Ray1 {
    let o = [
        rng.uniform(-4.0, 4.0) as f32,
        rng.uniform(-4.0, 4.0) as f32,
        rng.uniform(-4.0, 4.0) as f32,
    ];
    let (tmin, tmax) = gen_interval(rng);
    Ray1 {
        o,
        d: gen_dir(rng),
        tmin,
        tmax,
    }
}

fn gen_extent(rng: &mut Rng) -> f32 {
    match rng.below(10) {
        0 => 0.0,
        1 => 1e-6,
        _ => rng.uniform(0.0, 4.0) as f32,
    }
}

fn gen_box(rng: &mut Rng) -> ([f32; 3], [f32; 3]) {
    let mut lo = [0f32; 3];
    let mut hi = [0f32; 3];
    for a in 0..3 {
        lo[a] = rng.uniform(-4.0, 3.0) as f32;
        hi[a] = lo[a] + gen_extent(rng);
    }
    (lo, hi)
}

/// Make `b` empty in one of the ways the kernels must reject.
fn make_empty(rng: &mut Rng, lo: &mut [f32; 3], hi: &mut [f32; 3]) {
    match rng.below(3) {
        0 => {
            *lo = [f32::INFINITY; 3];
            *hi = [f32::NEG_INFINITY; 3];
        }
        1 => {
            // Inverted by one ulp on one axis: the widening alone would accept this.
            let a = rng.below(3) as usize;
            lo[a] = hi[a];
            hi[a] = f32::from_bits(lo[a].to_bits().wrapping_sub(1));
            if hi[a] >= lo[a] {
                hi[a] = lo[a] - 1.0;
            }
        }
        _ => lo[rng.below(3) as usize] = f32::NAN,
    }
}

/// A box placed against `r`: faces through points of the ray (grazing corners, edges and
/// faces), through its origin, flat, empty, or just random.
fn gen_box_for_ray(rng: &mut Rng, r: &Ray1) -> ([f32; 3], [f32; 3]) {
    let (mut lo, mut hi) = gen_box(rng);
    match rng.below(10) {
        0..=4 => {
            let t = match rng.below(4) {
                0 => r.tmin,
                1 if r.tmax.is_finite() => r.tmax,
                _ => rng.uniform(-1.0, 8.0) as f32,
            };
            for a in 0..3 {
                let p = r.o[a] + t * r.d[a];
                let e = gen_extent(rng);
                match rng.below(4) {
                    0 => (lo[a], hi[a]) = (p, p + e),
                    1 => (lo[a], hi[a]) = (p - e, p),
                    2 => (lo[a], hi[a]) = (p - e, p + gen_extent(rng)),
                    _ => {}
                }
            }
        }
        5 => {
            let a = rng.below(3) as usize;
            let e = gen_extent(rng);
            if rng.coin(0.5) {
                (lo[a], hi[a]) = (r.o[a], r.o[a] + e);
            } else {
                (lo[a], hi[a]) = (r.o[a] - e, r.o[a]);
            }
        }
        6 => {
            let a = rng.below(3) as usize;
            hi[a] = lo[a];
        }
        7 => make_empty(rng, &mut lo, &mut hi),
        _ => {}
    }
    (lo, hi)
}

/// A ray placed against a box: through a corner, edge or face point (exactly or after f32
/// rounding of `q - t d`), starting on it, or random.
fn gen_ray_for_box(rng: &mut Rng, lo: [f32; 3], hi: [f32; 3]) -> Ray1 {
    let mut r = gen_ray(rng);
    if rng.coin(0.6) {
        let mut q = [0f32; 3];
        for a in 0..3 {
            q[a] = match rng.below(3) {
                0 => lo[a],
                1 => hi[a],
                _ => rng.uniform(lo[a] as f64, hi[a] as f64 + 1e-9) as f32,
            };
        }
        if rng.coin(0.3) {
            r.o = q;
        } else {
            let t = rng.uniform(0.0, 6.0) as f32;
            r.o = [0, 1, 2].map(|a| q[a] - t * r.d[a]);
        }
    }
    r
}

fn scale_case(c: &mut Case, pos: f32, dir: f32) {
    for a in 0..3 {
        c.ray.o[a] *= pos;
        c.bmin[a] *= pos;
        c.bmax[a] *= pos;
        c.ray.d[a] *= dir;
    }
    // Distances scale by pos / dir (in f64: the ratio may exceed f32; 0 stays 0).
    let s = pos as f64 / dir as f64;
    c.ray.tmin = (c.ray.tmin as f64 * s) as f32;
    c.ray.tmax = (c.ray.tmax as f64 * s) as f32;
}

fn v3(x: [f32; LANES], y: [f32; LANES], z: [f32; LANES]) -> V3 {
    V3::new(Vf::new(x), Vf::new(y), Vf::new(z))
}

/// Run LANES boxes against one ray through slab_1xn and check every lane.
fn run_1xn(ray: &Ray1, boxes: &[([f32; 3], [f32; 3]); LANES], stats: &mut Stats) {
    let mut b = [[[0f32; LANES]; 3]; 2];
    for (i, (lo, hi)) in boxes.iter().enumerate() {
        for a in 0..3 {
            b[0][a][i] = lo[a];
            b[1][a][i] = hi[a];
        }
    }
    let bmin = v3(b[0][0], b[0][1], b[0][2]);
    let bmax = v3(b[1][0], b[1][1], b[1][2]);
    let (hit, t) = slab_1xn(&SlabRay1::new(ray), &bmin, &bmax);
    same_as_octant(ray, &bmin, &bmax, hit, t);
    for (i, &(lo, hi)) in boxes.iter().enumerate() {
        let c = Case {
            ray: *ray,
            bmin: lo,
            bmax: hi,
        };
        stats.check(&c, lane_true(hit, i), lane(t, i), "slab_1xn");
    }
}

/// `slab_1xn_octant` with boxes arranged for the ray's own octant gives `slab_1xn`'s bits.
fn same_as_octant(ray: &Ray1, bmin: &V3, bmax: &V3, hit: Vf, t: Vf) {
    let sr = SlabRay1::new(ray);
    let inv = [
        lane(sr.inv_d.x, 0),
        lane(sr.inv_d.y, 0),
        lane(sr.inv_d.z, 0),
    ];
    let boxes = OctantBoxes::new(bmin, bmax, octant_of(inv));
    let (h2, t2) = slab_1xn_octant(&sr, &boxes);
    assert_eq!(
        bits(h2),
        bits(hit),
        "slab_1xn_octant hit mask differs: {ray:?}"
    );
    for i in 0..LANES {
        assert_eq!(
            lane(t2, i).to_bits(),
            lane(t, i).to_bits(),
            "slab_1xn_octant entry differs in lane {i}: {ray:?}"
        );
    }
}

fn ray_lanes(rays: &[Ray1; LANES]) -> RayLanes {
    let get = |f: &dyn Fn(&Ray1) -> f32| -> Vf {
        let mut a = [0f32; LANES];
        for (o, r) in a.iter_mut().zip(rays) {
            *o = f(r);
        }
        Vf::new(a)
    };
    RayLanes {
        o: V3::new(get(&|r| r.o[0]), get(&|r| r.o[1]), get(&|r| r.o[2])),
        d: V3::new(get(&|r| r.d[0]), get(&|r| r.d[1]), get(&|r| r.d[2])),
        tmin: get(&|r| r.tmin),
        tmax: get(&|r| r.tmax),
    }
}

/// Garbage for inactive lanes: NaN, infinities, random.
fn garbage_ray(rng: &mut Rng) -> Ray1 {
    let pick = |rng: &mut Rng| -> f32 {
        match rng.below(5) {
            0 => f32::NAN,
            1 => f32::INFINITY,
            2 => f32::NEG_INFINITY,
            3 => 0.0,
            _ => rng.uniform(-10.0, 10.0) as f32,
        }
    };
    Ray1 {
        o: [pick(rng), pick(rng), pick(rng)],
        d: [pick(rng), pick(rng), pick(rng)],
        tmin: pick(rng),
        tmax: pick(rng),
    }
}

/// Run LANES rays (active where `active[i]`) against one box through slab_packet; check the
/// active lanes, that inactive lanes report no hit, and that two different fillings of the
/// inactive lanes leave the active results bit-identical.
fn run_packet(
    rng: &mut Rng,
    rays: &[Ray1; LANES],
    active: [bool; LANES],
    lo: [f32; 3],
    hi: [f32; 3],
    stats: &mut Stats,
) {
    let mask: Vb = mask_from_bools(active);
    let mut results = Vec::with_capacity(2);
    for _ in 0..2 {
        let mut filled = *rays;
        for (r, &a) in filled.iter_mut().zip(active.iter()) {
            if !a {
                *r = garbage_ray(rng);
            }
        }
        let (hit, t) = slab_packet(&SlabRays::new(&ray_lanes(&filled)), lo, hi, mask);
        assert_eq!(bits(hit) & !bits(mask), 0, "inactive lane reported a hit");
        for (i, &a) in active.iter().enumerate() {
            if !a {
                assert_eq!(lane(t, i), f32::INFINITY, "inactive lane entry not +inf");
            }
        }
        results.push((bits(hit), t));
    }
    let (h0, t0) = results[0];
    let (h1, t1) = results[1];
    assert_eq!(h0, h1, "active results depend on inactive lanes");
    for i in 0..LANES {
        assert_eq!(lane(t0, i).to_bits(), lane(t1, i).to_bits());
    }
    for (i, r) in rays.iter().enumerate() {
        if active[i] {
            let c = Case {
                ray: *r,
                bmin: lo,
                bmax: hi,
            };
            stats.check(&c, (h0 >> i) & 1 == 1, lane(t0, i), "slab_packet");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Random tests

const RANDOM_PAIRS: usize = 200_000;

#[test]
fn random_1xn_against_reference() {
    let mut rng = Rng(0x5EED_51AB_0001);
    let mut stats = Stats::default();
    let mut scaled = Stats::default();
    let calls = RANDOM_PAIRS.div_ceil(LANES);
    for k in 0..calls {
        let ray = gen_ray(&mut rng);
        let mut boxes = [([0f32; 3], [0f32; 3]); LANES];
        for b in boxes.iter_mut() {
            *b = gen_box_for_ray(&mut rng, &ray);
        }
        run_1xn(&ray, &boxes, &mut stats);
        // Every 8th ray also at huge and tiny scales (positions and/or directions scaled).
        if k % 8 == 0 {
            for &(pos, dir) in &[
                (1e30, 1.0),
                (1e-30, 1.0),
                (1e30, 1e30),
                (1e-30, 1e-30),
                (1e30, 1e-30),
                (1e-30, 1e30),
            ] {
                let mut c0 = Case {
                    ray,
                    bmin: [0.0; 3],
                    bmax: [0.0; 3],
                };
                scale_case(&mut c0, pos, dir);
                let mut sb = boxes;
                for b in sb.iter_mut() {
                    let mut c = Case {
                        ray,
                        bmin: b.0,
                        bmax: b.1,
                    };
                    scale_case(&mut c, pos, dir);
                    *b = (c.bmin, c.bmax);
                }
                run_1xn(&c0.ray, &sb, &mut scaled);
            }
        }
    }
    stats.report("random slab_1xn");
    scaled.report("random slab_1xn, scales 1e±30");
    assert!(stats.cases >= RANDOM_PAIRS as u64);
    // The generator aims boxes at the ray: both outcomes must be well represented.
    assert!(stats.ref_hits > stats.cases / 10 && stats.ref_hits < stats.cases * 9 / 10);
}

#[test]
fn random_packet_against_reference() {
    let mut rng = Rng(0x5EED_51AB_0002);
    let mut stats = Stats::default();
    let mut scaled = Stats::default();
    let mut k = 0;
    while stats.cases < RANDOM_PAIRS as u64 {
        let (mut lo, mut hi) = gen_box(&mut rng);
        if rng.coin(0.05) {
            make_empty(&mut rng, &mut lo, &mut hi);
        }
        let mut rays = [gen_ray(&mut rng); LANES];
        for r in rays.iter_mut() {
            *r = gen_ray_for_box(&mut rng, lo, hi);
        }
        let mut active = [false; LANES];
        for a in active.iter_mut() {
            *a = rng.coin(0.7);
        }
        run_packet(&mut rng, &rays, active, lo, hi, &mut stats);
        if k % 8 == 0 {
            for &(pos, dir) in &[(1e30, 1.0), (1e-30, 1.0), (1e30, 1e-30), (1e-30, 1e30)] {
                let mut sr = rays;
                let mut b = (lo, hi);
                for (i, r) in sr.iter_mut().enumerate() {
                    let mut c = Case {
                        ray: *r,
                        bmin: lo,
                        bmax: hi,
                    };
                    scale_case(&mut c, pos, dir);
                    *r = c.ray;
                    if i == 0 {
                        b = (c.bmin, c.bmax);
                    }
                }
                run_packet(&mut rng, &sr, active, b.0, b.1, &mut scaled);
            }
        }
        k += 1;
    }
    stats.report("random slab_packet");
    scaled.report("random slab_packet, scales 1e±30");
    assert!(stats.ref_hits > stats.cases / 10 && stats.ref_hits < stats.cases * 9 / 10);
}

// ---------------------------------------------------------------------------------------------
// Adversarial tests

/// Boxes with exactly representable faces: a cube, an off-centre box, flat boxes, a point.
fn adversarial_boxes() -> Vec<([f32; 3], [f32; 3])> {
    vec![
        ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
        ([-1.0, 0.5, -3.0], [2.0, 0.75, -2.0]),
        ([0.0, 0.5, 0.0], [1.0, 0.5, 1.0]),
        ([0.25, 0.25, -1.0], [0.25, 0.25, 1.0]),
        ([0.5, 0.5, 0.5], [0.5, 0.5, 0.5]),
    ]
}

/// Origins on faces, edges, corners, just off them (one ulp) and off the box, combined with
/// directions whose components are ±0, ±1, ±0.5: axis-parallel rays, rays along faces, rays
/// through edges and corners exactly (integer steps from the faces), at several intervals
/// including tmin == tmax.
fn adversarial_cases(scale_pos: f32, scale_dir: f32) -> Vec<Case> {
    let comps: [f32; 7] = [0.0, -0.0, 1.0, -1.0, 0.5, -0.5, 2.0];
    let mut dirs = Vec::new();
    for &x in &comps {
        for &y in &comps {
            for &z in &comps {
                if x != 0.0 || y != 0.0 || z != 0.0 {
                    dirs.push([x, y, z]);
                }
            }
        }
    }
    let intervals: [(f32, f32); 5] = [
        (0.0, f32::INFINITY),
        (0.0, 1.0),
        (1.0, 1.0),
        (2.0, 2.0),
        (-1.0, 0.0),
    ];
    let mut out = Vec::new();
    for (lo, hi) in adversarial_boxes() {
        let coords = |a: usize| -> Vec<f32> {
            let (l, h) = (lo[a], hi[a]);
            vec![
                l - 1.0,
                next_down(l),
                l,
                (l + h) * 0.5,
                h,
                next_up(h),
                h + 1.0,
                h + 2.0,
            ]
        };
        let (cx, cy, cz) = (coords(0), coords(1), coords(2));
        for &x in &cx {
            for &y in &cy {
                for &z in &cz {
                    for (k, d) in dirs.iter().enumerate() {
                        // Every interval for a sample of directions, one rotating otherwise,
                        // to keep the case count in the low millions.
                        let all = k % 5 == 0;
                        for (j, &(tmin, tmax)) in intervals.iter().enumerate() {
                            if !all && j != k % intervals.len() {
                                continue;
                            }
                            let mut c = Case {
                                ray: Ray1 {
                                    o: [x, y, z],
                                    d: *d,
                                    tmin,
                                    tmax,
                                },
                                bmin: lo,
                                bmax: hi,
                            };
                            scale_case(&mut c, scale_pos, scale_dir);
                            out.push(c);
                        }
                    }
                }
            }
        }
    }
    out
}

/// Check a list of cases through both kernels: slab_1xn with each case's box in a rotating
/// lane (the other lanes empty child slots, which must miss), slab_packet with each ray in a
/// rotating lane (the other lanes inactive garbage).
fn run_cases(cases: &[Case], name: &str) -> (Stats, Stats) {
    let mut rng = Rng(0xAD5E_0001);
    let mut s1 = Stats::default();
    let mut sp = Stats::default();
    let empty = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
    for (k, c) in cases.iter().enumerate() {
        let i = k % LANES;
        let mut boxes = [empty; LANES];
        boxes[i] = (c.bmin, c.bmax);
        let mut b = [[[0f32; LANES]; 3]; 2];
        for (j, (lo, hi)) in boxes.iter().enumerate() {
            for a in 0..3 {
                b[0][a][j] = lo[a];
                b[1][a][j] = hi[a];
            }
        }
        let (hit, t) = slab_1xn(
            &SlabRay1::new(&c.ray),
            &v3(b[0][0], b[0][1], b[0][2]),
            &v3(b[1][0], b[1][1], b[1][2]),
        );
        assert_eq!(
            bits(hit) & !(1u32 << i),
            0,
            "an empty child slot was hit: {c:?}"
        );
        same_as_octant(
            &c.ray,
            &v3(b[0][0], b[0][1], b[0][2]),
            &v3(b[1][0], b[1][1], b[1][2]),
            hit,
            t,
        );
        s1.check(c, lane_true(hit, i), lane(t, i), "slab_1xn");

        let mut rays = [c.ray; LANES];
        let mut active = [false; LANES];
        active[i] = true;
        for (j, r) in rays.iter_mut().enumerate() {
            if j != i {
                *r = garbage_ray(&mut rng);
            }
        }
        let (hit, t) = slab_packet(
            &SlabRays::new(&ray_lanes(&rays)),
            c.bmin,
            c.bmax,
            mask_from_bools(active),
        );
        assert_eq!(bits(hit) & !(1u32 << i), 0, "inactive lane hit: {c:?}");
        sp.check(c, lane_true(hit, i), lane(t, i), "slab_packet");
    }
    s1.report(&format!("{name}, slab_1xn"));
    sp.report(&format!("{name}, slab_packet"));
    (s1, sp)
}

#[test]
fn adversarial_faces_edges_corners_parallel() {
    let cases = adversarial_cases(1.0, 1.0);
    let (s1, _) = run_cases(&cases, "adversarial unit scale");
    assert!(s1.cases > 100_000);
    // Most of these rays start off the box and point away; hits must still be plentiful.
    assert!(s1.ref_hits > s1.cases / 50);
}

#[test]
fn adversarial_huge_and_tiny_scales() {
    // Powers of two keep every face contact exact; 1e±30 adds rounding of the inputs.
    for &(pos, dir, name) in &[
        (2f32.powi(100), 1.0, "positions x2^100"),
        (2f32.powi(-100), 1.0, "positions x2^-100"),
        (1e30, 1.0, "positions x1e30"),
        (1e-30, 1.0, "positions x1e-30"),
        (1e30, 1e30, "positions and directions x1e30"),
        (
            1e-30,
            1e30,
            "positions x1e-30, directions x1e30 (distances underflow)",
        ),
        (
            1e30,
            1e-30,
            "positions x1e30, directions x1e-30 (distances overflow)",
        ),
    ] {
        let cases: Vec<Case> = adversarial_cases(pos, dir)
            .into_iter()
            .enumerate()
            .filter(|(k, _)| k % 7 == 0)
            .map(|(_, c)| c)
            .collect();
        run_cases(&cases, name);
    }
}

#[test]
fn exact_touching_is_hit() {
    // Hand-picked: each must hit (reference and kernels), with entry distance as given.
    let unit = ([0.0, 0.0, 0.0], [1.0, 1.0, 1.0]);
    let inf = f32::INFINITY;
    let cases: Vec<(Ray1, f32)> = vec![
        // Grazing the edge x = 1, y = 1 at t = 1.
        (
            Ray1 {
                o: [2.0, 2.0, 0.5],
                d: [-1.0, -1.0, 0.0],
                tmin: 0.0,
                tmax: inf,
            },
            1.0,
        ),
        // Through the corner (0,0,0) at t = 2.
        (
            Ray1 {
                o: [-2.0, -2.0, -2.0],
                d: [1.0, 1.0, 1.0],
                tmin: 0.0,
                tmax: inf,
            },
            2.0,
        ),
        // Lying in the face plane y = 0 (d.y = +0 and -0).
        (
            Ray1 {
                o: [-1.0, 0.0, 0.5],
                d: [1.0, 0.0, 0.0],
                tmin: 0.0,
                tmax: inf,
            },
            1.0,
        ),
        (
            Ray1 {
                o: [-1.0, 0.0, 0.5],
                d: [1.0, -0.0, 0.0],
                tmin: 0.0,
                tmax: inf,
            },
            1.0,
        ),
        // Lying in the face plane y = 1, along an edge line (z = 1 too).
        (
            Ray1 {
                o: [3.0, 1.0, 1.0],
                d: [-0.5, 0.0, -0.0],
                tmin: 0.0,
                tmax: inf,
            },
            4.0,
        ),
        // Origin on a corner, pointing out, tmin = 0: touches at t = 0.
        (
            Ray1 {
                o: [1.0, 1.0, 1.0],
                d: [1.0, 1.0, 1.0],
                tmin: 0.0,
                tmax: inf,
            },
            0.0,
        ),
        // Entry exactly at tmax.
        (
            Ray1 {
                o: [-1.0, 0.5, 0.5],
                d: [1.0, 0.0, 0.0],
                tmin: 0.0,
                tmax: 1.0,
            },
            1.0,
        ),
        // tmin == tmax inside the box.
        (
            Ray1 {
                o: [-1.0, 0.5, 0.5],
                d: [1.0, 0.0, 0.0],
                tmin: 1.5,
                tmax: 1.5,
            },
            1.5,
        ),
        // Exit exactly at tmin.
        (
            Ray1 {
                o: [-1.0, 0.5, 0.5],
                d: [1.0, 0.0, 0.0],
                tmin: 2.0,
                tmax: 3.0,
            },
            2.0,
        ),
    ];
    // Touching in the subnormal range (units of 2^-149): entry x = 9/6 = 1.5, exit y = 75/50
    // = 1.5, but fl(1/6) rounds up and fl(1/50) down, so the products round to 2 and 1. Only
    // the absolute widening (2^-126) keeps this box.
    let sub = |k: u32| f32::from_bits(k);
    {
        let ray = Ray1 {
            o: [0.0; 3],
            d: [6.0, 50.0, 0.0],
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let (lo, hi) = ([sub(9), -1.0, -1.0], [1.0, sub(75), 1.0]);
        assert!(slab_ref(ray.o, ray.d, ray.tmin, ray.tmax, lo, hi).is_some());
        assert_eq!(
            slab_scalar(ray.o, inv(ray.d), ray.tmin, ray.tmax, lo, hi),
            Some(sub(2))
        );
        let (s1, sp) = run_cases(
            &[Case {
                ray,
                bmin: lo,
                bmax: hi,
            }],
            "touching at subnormal distance",
        );
        assert_eq!((s1.ref_hits, sp.ref_hits), (1, 1));
    }
    let mut all = Vec::new();
    for (ray, t_expect) in &cases {
        let (lo, hi) = unit;
        assert!(
            slab_ref(ray.o, ray.d, ray.tmin, ray.tmax, lo, hi).is_some(),
            "{ray:?}"
        );
        let got = slab_scalar(ray.o, inv(ray.d), ray.tmin, ray.tmax, lo, hi);
        assert_eq!(got, Some(*t_expect), "{ray:?}");
        all.push(Case {
            ray: *ray,
            bmin: lo,
            bmax: hi,
        });
    }
    // And through both lane kernels (which also compare with slab_scalar bit for bit).
    let (s1, sp) = run_cases(&all, "touching");
    assert_eq!(
        (s1.ref_hits, sp.ref_hits),
        (all.len() as u64, all.len() as u64)
    );
}

#[test]
fn parallel_ray_off_slab_misses() {
    // d.y = ±0 with the origin just outside [0, 1] in y: a miss by any margin, even with
    // tmax = inf, and however close (one ulp).
    let (lo, hi) = ([0.0f32; 3], [1.0f32; 3]);
    for &oy in &[-1.0, -f32::MIN_POSITIVE, 1.0 + f32::EPSILON, 2.0] {
        for &dy in &[0.0f32, -0.0] {
            let ray = Ray1 {
                o: [-1.0, oy, 0.5],
                d: [1.0, dy, 0.0],
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            assert!(slab_ref(ray.o, ray.d, ray.tmin, ray.tmax, lo, hi).is_none());
            assert_eq!(
                slab_scalar(ray.o, inv(ray.d), 0.0, f32::INFINITY, lo, hi),
                None
            );
            let s = SlabRay1::new(&ray);
            let (hit, _) = slab_1xn(&s, &V3::splat(lo), &V3::splat(hi));
            assert_eq!(bits(hit), 0, "{ray:?}");
        }
    }
}

#[test]
fn empty_boxes_never_hit() {
    let mut rng = Rng(0xE3E3_0001);
    let mut n = 0u64;
    for _ in 0..20_000 {
        let (mut lo, mut hi) = gen_box(&mut rng);
        make_empty(&mut rng, &mut lo, &mut hi);
        let mut rays = [gen_ray(&mut rng); LANES];
        for r in rays.iter_mut() {
            // Aim at where the box would be, with the widest interval.
            *r = gen_ray_for_box(
                &mut rng,
                lo.map(|x| x.clamp(-4.0, 4.0)),
                hi.map(|x| x.clamp(-4.0, 4.0)),
            );
            r.tmin = -1e30;
            r.tmax = f32::INFINITY;
        }
        let (hit, t) = slab_packet(
            &SlabRays::new(&ray_lanes(&rays)),
            lo,
            hi,
            luch_kernels::simd::mask_all(),
        );
        assert_eq!(bits(hit), 0);
        for i in 0..LANES {
            assert_eq!(lane(t, i), f32::INFINITY);
        }
        let (hit, _) = slab_1xn(&SlabRay1::new(&rays[0]), &V3::splat(lo), &V3::splat(hi));
        assert_eq!(bits(hit), 0, "{:?} {lo:?} {hi:?}", rays[0]);
        for r in &rays {
            assert!(slab_ref(r.o, r.d, r.tmin, r.tmax, lo, hi).is_none());
            assert_eq!(slab_scalar(r.o, inv(r.d), r.tmin, r.tmax, lo, hi), None);
            n += 1;
        }
    }
    println!("empty boxes: {n} ray/box pairs, no hit");
}

#[test]
fn reciprocal_of_signed_zero() {
    let r = Ray1 {
        o: [0.0; 3],
        d: [0.0, -0.0, 2.0],
        tmin: 0.0,
        tmax: 1.0,
    };
    let s = SlabRay1::new(&r);
    for i in 0..LANES {
        assert_eq!(lane(s.inv_d.x, i), f32::INFINITY);
        assert_eq!(lane(s.inv_d.y, i), f32::NEG_INFINITY);
        assert_eq!(lane(s.inv_d.z, i), 0.5);
    }
    let p = SlabRays::new(&RayLanes::splat(&r));
    assert_eq!(lane(p.inv_d.y, LANES - 1), f32::NEG_INFINITY);
}

#[test]
fn no_active_lanes_no_hits() {
    let r = Ray1 {
        o: [-1.0, 0.5, 0.5],
        d: [1.0, 0.0, 0.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let rays = SlabRays::new(&RayLanes::splat(&r));
    let (hit, t) = slab_packet(&rays, [0.0; 3], [1.0; 3], mask_none());
    assert_eq!(bits(hit), 0);
    assert_eq!(lane(t, 0), f32::INFINITY);
    let (hit, _) = slab_packet(&rays, [0.0; 3], [1.0; 3], luch_kernels::simd::mask_all());
    assert_eq!(bits(hit), ((1u64 << LANES) - 1) as u32);
}
