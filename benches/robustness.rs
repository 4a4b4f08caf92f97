//! Speed against error (issue 7): throughput of the fast and the robust variant of each kernel
//! that has both — ray/triangle (Möller–Trumbore vs watertight, 1 ray × LANES triangles) and
//! ray/sphere roots (textbook vs stable) — on the inputs of the stability suite's hard cases.
//! The error and failure counts beside these figures come from `tests/stability/` (see
//! docs/robustness.md, which gives both commands).
//!
//! Run: `cargo bench -p luch-kernels --bench robustness`

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::quadric::{solve_quadratic, solve_quadratic_textbook, sphere_packet};
use luch_kernels::simd::{mask_all, Vf, LANES};
use luch_kernels::triangle::mt_1xn;
use luch_kernels::watertight::{wt_1xn, WtRay1};

/// xorshift32: fixed-seed bench inputs.
struct X(u32);
impl X {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 17;
        self.0 ^= self.0 << 5;
        (self.0 >> 8) as f32 / (1u32 << 24) as f32
    }
    fn v(&mut self) -> [f32; 3] {
        [
            self.f() * 2.0 - 1.0,
            self.f() * 2.0 - 1.0,
            self.f() * 2.0 - 1.0,
        ]
    }
}

fn lanes3(x: &mut X) -> V3 {
    V3::new(
        Vf::new(core::array::from_fn(|_| x.f() * 2.0 - 1.0)),
        Vf::new(core::array::from_fn(|_| x.f() * 2.0 - 1.0)),
        Vf::new(core::array::from_fn(|_| x.f() * 2.0 - 1.0)),
    )
}

fn triangles(c: &mut Criterion) {
    let mut x = X(0x1234_5678);
    // 256 rays from around (0, 0, -3) towards the unit cube, 64 blocks of LANES triangles.
    let rays: Vec<Ray1> = (0..256)
        .map(|_| {
            let o = [x.f() - 0.5, x.f() - 0.5, -3.0];
            let t = x.v();
            let d = [t[0] - o[0], t[1] - o[1], t[2] - o[2]];
            let l = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            Ray1 {
                o,
                d: d.map(|c| c / l),
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect();
    let blocks: Vec<[V3; 3]> = (0..64)
        .map(|_| {
            let v0 = lanes3(&mut x);
            let e1 = lanes3(&mut x) * Vf::splat(0.3);
            let e2 = lanes3(&mut x) * Vf::splat(0.3);
            [v0, e1, e2]
        })
        .collect();
    let tests = (rays.len() * blocks.len() * LANES) as u64;
    let mut g = c.benchmark_group("ray_triangle_1xN");
    g.throughput(Throughput::Elements(tests));
    g.bench_function("moller_trumbore", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for r in &rays {
                let rl = RayLanes::splat(r);
                for bl in &blocks {
                    n += mt_1xn(&rl, &bl[0], &bl[1], &bl[2], mask_all())
                        .mask
                        .to_bitmask()
                        .count_ones();
                }
            }
            black_box(n)
        })
    });
    // The watertight kernel takes vertices: v1 = v0 + e1, v2 = v0 + e2 (prepared once).
    let vblocks: Vec<[V3; 3]> = blocks
        .iter()
        .map(|b| [b[0], b[0] + b[1], b[0] + b[2]])
        .collect();
    g.bench_function("watertight", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for r in &rays {
                let wr = WtRay1::new(r);
                for bl in &vblocks {
                    n += wt_1xn(&wr, &bl[0], &bl[1], &bl[2], mask_all())
                        .mask
                        .to_bitmask()
                        .count_ones();
                }
            }
            black_box(n)
        })
    });
    g.finish();
}

fn quadrics(c: &mut Criterion) {
    let mut x = X(0x9abc_def0);
    let n = 1024;
    let coef: Vec<[Vf; 3]> = (0..n)
        .map(|_| {
            let a = Vf::new(core::array::from_fn(|_| 0.5 + x.f()));
            let b = Vf::new(core::array::from_fn(|_| (x.f() - 0.5) * 100.0));
            let cc = Vf::new(core::array::from_fn(|_| x.f() - 0.5));
            [a, b, cc]
        })
        .collect();
    let mut g = c.benchmark_group("quadratic_roots");
    g.throughput(Throughput::Elements((n * LANES) as u64));
    g.bench_function("textbook", |b| {
        b.iter(|| {
            let mut s = Vf::splat(0.0);
            for k in &coef {
                s += solve_quadratic_textbook(k[0], k[1], k[2]).1;
            }
            black_box(s)
        })
    });
    g.bench_function("stable", |b| {
        b.iter(|| {
            let mut s = Vf::splat(0.0);
            for k in &coef {
                s += solve_quadratic(k[0], k[1], k[2]).1;
            }
            black_box(s)
        })
    });
    g.finish();
    // The whole ray/sphere kernel (stable, Hearn–Baker discriminant), for scale.
    let rays: Vec<RayLanes> = (0..n)
        .map(|_| RayLanes {
            o: lanes3(&mut x) * Vf::splat(5.0),
            d: lanes3(&mut x),
            tmin: Vf::splat(0.0),
            tmax: Vf::splat(f32::INFINITY),
        })
        .collect();
    let mut g = c.benchmark_group("ray_sphere_packet");
    g.throughput(Throughput::Elements((n * LANES) as u64));
    g.bench_function("stable", |b| {
        b.iter(|| {
            let mut s = 0u32;
            for r in &rays {
                s += sphere_packet(r, [0.0; 3], 1.0, mask_all())
                    .0
                    .to_bitmask()
                    .count_ones();
            }
            black_box(s)
        })
    });
    g.finish();
}

criterion_group!(benches, triangles, quadrics);
criterion_main!(benches);
