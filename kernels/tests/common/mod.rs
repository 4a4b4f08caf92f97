//! Helpers shared by the kernel tests: a seeded generator (every test file), and for the
//! ray/triangle tests (triangle.rs, watertight.rs) f64 vector helpers, closed test meshes and ray builders.
#![allow(dead_code)]

use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::simd::{lane, lane_true, mask_from_bools, Vb, Vf, LANES};
use luch_kernels::triangle::TriHit;

/// SplitMix64 (Steele, Lea, Flood 2014): the tests' fixed-seed input generator.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next(&mut self) -> u64 {
        luch_kernels::rng::splitmix64(&mut self.0)
    }
    /// Uniform in [0, 1).
    pub fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.f()
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.f() < p
    }
    /// A 24-bit uniform in [0, 1) (what the renderer's RNG produces), exact in f32.
    pub fn u24(&mut self) -> f32 {
        (self.next() >> 40) as f32 / 16_777_216.0
    }
    pub fn u32(&mut self) -> u32 {
        (self.next() >> 32) as u32
    }
    /// 10^U(lo, hi).
    pub fn log(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.range(lo, hi))
    }
    /// ±1 with equal probability.
    pub fn sign(&mut self) -> f64 {
        if self.next() & 1 == 0 {
            1.0
        } else {
            -1.0
        }
    }
    /// Uniform in 0..n.
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    /// Uniform in the ball of radius r.
    pub fn ball(&mut self, r: f64) -> [f64; 3] {
        let s = self.f().cbrt() * r;
        self.unit().map(|x| x * s)
    }
    pub fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1., 1.),
                self.range(-1., 1.),
                self.range(-1., 1.),
            ];
            let l = len(v);
            if l > 0.1 && l <= 1.0 {
                return [v[0] / l, v[1] / l, v[2] / l];
            }
        }
    }
}

pub fn len(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

pub fn f32v(v: [f64; 3]) -> [f32; 3] {
    [v[0] as f32, v[1] as f32, v[2] as f32]
}

pub fn sub32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

// ---------------------------------------------------------------- case generation

/// A scene frame: centre and size (size 2^±50 in a fifth of the cases).
pub fn frame(rng: &mut SplitMix) -> ([f64; 3], f64) {
    frame_within(rng, 50.0)
}

/// [`frame`] with the size's binary exponent within ±`max_exp`.
pub fn frame_within(rng: &mut SplitMix, max_exp: f64) -> ([f64; 3], f64) {
    let r = rng.f();
    if r < 0.6 {
        ([0.0; 3], 1.0)
    } else if r < 0.8 {
        let s = 2f64.powf(rng.range(-max_exp, max_exp));
        let c = rng.unit();
        let k = rng.range(0.0, 4.0) * s;
        ([c[0] * k, c[1] * k, c[2] * k], s)
    } else {
        let c = rng.unit();
        let k = rng.range(0.0, 1000.0);
        ([c[0] * k, c[1] * k, c[2] * k], 1.0)
    }
}

pub fn rand_point(rng: &mut SplitMix, c: [f64; 3], s: f64) -> [f64; 3] {
    core::array::from_fn(|i| c[i] + s * rng.range(-1.0, 1.0))
}

/// A ray towards `p` from distance ~s (sometimes pointing away), |d| in [0.5, 2].
pub fn ray_towards(rng: &mut SplitMix, p: [f64; 3], s: f64) -> Ray1 {
    let dist = s * rng.range(0.5, 4.0);
    let w = rng.unit();
    let o = f32v(core::array::from_fn(|i| p[i] + w[i] * dist));
    let dl = rng.range(0.5, 2.0);
    let back = rng.chance(0.15);
    let dir: [f64; 3] = core::array::from_fn(|i| {
        let x = -w[i] * dl;
        if back {
            -x
        } else {
            x
        }
    });
    let t_p = dist / dl;
    let tmin = if rng.chance(0.7) {
        0.0
    } else {
        (t_p * rng.range(0.0, 1.5)) as f32
    };
    let tmax = if rng.chance(0.5) {
        f32::INFINITY
    } else {
        (t_p * rng.range(0.7, 2.0)) as f32
    };
    Ray1 {
        o,
        d: f32v(dir),
        tmin,
        tmax,
    }
}

// ---------------------------------------------------------------- checking

pub const U32: f64 = 1.0 / (1u64 << 24) as f64;

pub fn gamma(m: f64) -> f64 {
    m * U32 / (1.0 - m * U32)
}

/// Widening for the f64 reference's own rounding (see the module doc).
pub const REF: f64 = 1.0 + 1.0 / (1u64 << 20) as f64;

#[derive(Default, Debug)]
pub struct Stats {
    pub n: usize,
    pub hits: usize,
    pub borderline: usize,
    pub disagree: usize,
    /// Exact hits outside the borderline band that a conservative t test rejected (watertight).
    pub conservative: usize,
    pub max_t_ratio: f64,
    pub max_u_ratio: f64,
    pub max_t_rel: f64,
    pub max_uv_abs: f64,
}

impl Stats {
    pub fn print(&self, name: &str) {
        println!(
            "{name}: {} cases, {} hits, {} borderline, {} borderline disagreements, {} \
             conservative t rejections, max err/bound t {:.3e} u,v {:.3e}, max rel t err {:.3e}, \
             max abs u,v err {:.3e}",
            self.n,
            self.hits,
            self.borderline,
            self.disagree,
            self.conservative,
            self.max_t_ratio,
            self.max_u_ratio,
            self.max_t_rel,
            self.max_uv_abs
        );
    }
}

pub fn lane_hit(h: &TriHit, i: usize) -> Option<(f32, f32, f32)> {
    lane_true(h.mask, i).then(|| (lane(h.t, i), lane(h.u, i), lane(h.v, i)))
}

pub fn same_bits(a: Option<(f32, f32, f32)>, b: Option<(f32, f32, f32)>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(x), Some(y)) => {
            x.0.to_bits() == y.0.to_bits()
                && x.1.to_bits() == y.1.to_bits()
                && x.2.to_bits() == y.2.to_bits()
        }
        _ => false,
    }
}

pub fn rays_from(rs: &[Ray1; LANES]) -> RayLanes {
    let col = |f: &dyn Fn(&Ray1) -> f32| Vf::new(core::array::from_fn(|i| f(&rs[i])));
    RayLanes {
        o: V3::new(col(&|r| r.o[0]), col(&|r| r.o[1]), col(&|r| r.o[2])),
        d: V3::new(col(&|r| r.d[0]), col(&|r| r.d[1]), col(&|r| r.d[2])),
        tmin: col(&|r| r.tmin),
        tmax: col(&|r| r.tmax),
    }
}

pub fn v3_from(vs: &[[f32; 3]; LANES]) -> V3 {
    V3::new(
        Vf::new(core::array::from_fn(|i| vs[i][0])),
        Vf::new(core::array::from_fn(|i| vs[i][1])),
        Vf::new(core::array::from_fn(|i| vs[i][2])),
    )
}

pub fn random_mask(rng: &mut SplitMix) -> ([bool; LANES], Vb) {
    let b: [bool; LANES] = core::array::from_fn(|_| rng.chance(0.75));
    (b, mask_from_bools(b))
}

/// Edge pairs (e1, e2) that make an exactly degenerate triangle from one edge `e`: zero edges,
/// repeated vertices, e2 = ±2^k·e1 (scaling by a power of two is exact, so det is exactly 0).
pub fn degenerate_edge_pairs(e: [f32; 3]) -> [([f32; 3], [f32; 3]); 6] {
    let zero = [0.0f32; 3];
    let twice = e.map(|x| x * 2.0);
    let minus_half = e.map(|x| x * -0.5);
    [
        (zero, zero),
        (e, zero),
        (zero, e),
        (e, e),
        (e, twice),
        (minus_half, e),
    ]
}

/// A ray/triangle test `hit(ray, v0, e1, e2)` hits a plain case and misses once any ray or edge
/// component is NaN or ±inf, or the direction is zero (every comparison with NaN is false, so
/// a kernel that lets one through has a branch that does not compare).
pub fn assert_non_finite_inputs_never_hit<T: std::fmt::Debug>(
    hit: impl Fn(&Ray1, [f32; 3], [f32; 3], [f32; 3]) -> Option<T>,
) {
    let tri = ([0.0f32, 0.0, 1.0], [1.0f32, 0.0, 0.0], [0.0f32, 1.0, 0.0]);
    let good = Ray1 {
        o: [0.2, 0.2, 0.0],
        d: [0.0, 0.0, 1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert!(hit(&good, tri.0, tri.1, tri.2).is_some());
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for i in 0..3 {
            let mut r = good;
            r.d[i] = bad;
            assert!(hit(&r, tri.0, tri.1, tri.2).is_none(), "{r:?}");
            let mut r = good;
            r.o[i] = bad;
            assert!(hit(&r, tri.0, tri.1, tri.2).is_none(), "{r:?}");
            let mut e = tri.1;
            e[i] = bad;
            assert!(hit(&good, tri.0, e, tri.2).is_none());
        }
    }
    let still = Ray1 {
        d: [0.0; 3],
        ..good
    };
    assert!(hit(&still, tri.0, tri.1, tri.2).is_none());
}
pub mod bsdf_support;
