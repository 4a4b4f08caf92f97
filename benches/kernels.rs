//! Kernel throughput: ray/box and ray/triangle (and ray/sphere) tests per second for each SIMD
//! kernel at the build's width, against the plain scalar version of the same test.
//!
//! Run: `cargo bench --bench kernels` (16 lanes on AVX-512), `cargo bench --bench kernels
//! --features lanes8` (8 lanes), `RUSTFLAGS="-C target-cpu=x86-64-v3" cargo bench --bench
//! kernels` (AVX2). Criterion reports elements/s where one element is one ray/primitive test.

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::quadric::{sphere_packet, sphere_scalar};
use luch_kernels::simd::{bits, load, mask_all, Vf, ISA, LANES};
use luch_kernels::slab::{slab_1xn, slab_packet, slab_scalar, SlabRay1, SlabRays};
use luch_kernels::triangle::{mt_1xn, mt_packet, mt_scalar};
use luch_kernels::watertight::{wt_1xn, wt_packet, wt_scalar, WtRay1};

/// Number of rays (and of primitives) per benchmark iteration: large enough to amortise the
/// loop, small enough (a few hundred KiB) to stay in L2 so the kernels, not memory, are timed.
const N: usize = 4096;

struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        (luch_kernels::rng::splitmix64(&mut self.0) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn v(&mut self, s: f32) -> [f32; 3] {
        [
            (self.f() - 0.5) * s,
            (self.f() - 0.5) * s,
            (self.f() - 0.5) * s,
        ]
    }
}

/// Rays from a shell around the unit cube aimed at random points inside it, so roughly half
/// the box and triangle tests hit (a realistic branch mix).
fn rays(rng: &mut Rng) -> Vec<Ray1> {
    (0..N)
        .map(|_| {
            let o = rng.v(8.0);
            let target = rng.v(1.0);
            let d = [target[0] - o[0], target[1] - o[1], target[2] - o[2]];
            Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            }
        })
        .collect()
}

/// SoA columns of a set of primitives (boxes or triangles), padded to LANES.
struct Soa {
    c: Vec<[Vec<f32>; 3]>,
}
impl Soa {
    fn new(points: usize, n: usize, mut gen: impl FnMut(usize) -> [f32; 3]) -> Self {
        let mut c: Vec<[Vec<f32>; 3]> = (0..points)
            .map(|_| [vec![0.0; n], vec![0.0; n], vec![0.0; n]])
            .collect();
        for i in 0..n {
            for (p, col) in c.iter_mut().enumerate() {
                let v = gen(p * n + i);
                for a in 0..3 {
                    col[a][i] = v[a];
                }
            }
        }
        Self { c }
    }
    fn v3(&self, p: usize, i: usize) -> V3 {
        V3::new(
            load(&self.c[p][0][i..]),
            load(&self.c[p][1][i..]),
            load(&self.c[p][2][i..]),
        )
    }
    fn a(&self, p: usize, i: usize) -> [f32; 3] {
        [self.c[p][0][i], self.c[p][1][i], self.c[p][2][i]]
    }
}

fn ray_lanes(rays: &[Ray1], i: usize) -> RayLanes {
    let g = |f: fn(&Ray1) -> f32| {
        let mut a = [0.0f32; LANES];
        for (l, x) in a.iter_mut().enumerate() {
            *x = f(&rays[i + l]);
        }
        Vf::new(a)
    };
    RayLanes {
        o: V3::new(g(|r| r.o[0]), g(|r| r.o[1]), g(|r| r.o[2])),
        d: V3::new(g(|r| r.d[0]), g(|r| r.d[1]), g(|r| r.d[2])),
        tmin: g(|r| r.tmin),
        tmax: g(|r| r.tmax),
    }
}

fn boxes(rng: &mut Rng) -> Soa {
    // Box p = 0 (min) and p = 1 (max): a small random box inside the unit cube.
    let mins: Vec<[f32; 3]> = (0..N).map(|_| rng.v(1.0)).collect();
    let sizes: Vec<[f32; 3]> = (0..N)
        .map(|_| [rng.f() * 0.5, rng.f() * 0.5, rng.f() * 0.5])
        .collect();
    Soa::new(2, N, |k| {
        let (p, i) = (k / N, k % N);
        let m = mins[i];
        if p == 0 {
            m
        } else {
            [m[0] + sizes[i][0], m[1] + sizes[i][1], m[2] + sizes[i][2]]
        }
    })
}

fn triangles(rng: &mut Rng) -> (Soa, Soa) {
    // Vertices (v0, v1, v2) and the MT form (v0, e1, e2) of the same triangles.
    let verts: Vec<[[f32; 3]; 3]> = (0..N)
        .map(|_| {
            let c = rng.v(1.0);
            let a = rng.v(0.6);
            let b = rng.v(0.6);
            [
                c,
                [c[0] + a[0], c[1] + a[1], c[2] + a[2]],
                [c[0] + b[0], c[1] + b[1], c[2] + b[2]],
            ]
        })
        .collect();
    let vs = Soa::new(3, N, |k| verts[k % N][k / N]);
    let es = Soa::new(3, N, |k| {
        let t = verts[k % N];
        match k / N {
            0 => t[0],
            p => [t[p][0] - t[0][0], t[p][1] - t[0][1], t[p][2] - t[0][2]],
        }
    });
    (vs, es)
}

fn bench_boxes(c: &mut Criterion) {
    let mut rng = Rng(1);
    let rays = rays(&mut rng);
    let bx = boxes(&mut rng);
    let mut g = c.benchmark_group(format!("ray_box/{ISA}x{LANES}"));
    g.throughput(Throughput::Elements((N * LANES) as u64));
    // 1 ray × LANES boxes: every ray against LANES boxes (one wide node).
    g.bench_function(BenchmarkId::new("slab_1xn", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                let sr = SlabRay1::new(r);
                let i = (k * LANES) % N;
                let (m, _) = slab_1xn(&sr, &bx.v3(0, i), &bx.v3(1, i));
                hits += bits(m).count_ones();
            }
            black_box(hits)
        })
    });
    // LANES rays × 1 box: each packet of LANES rays against LANES successive boxes.
    g.bench_function(BenchmarkId::new("slab_packet", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for p in (0..N).step_by(LANES) {
                let sr = SlabRays::new(&ray_lanes(&rays, p));
                for j in 0..LANES {
                    let i = (p + j) % N;
                    let (m, _) = slab_packet(&sr, bx.a(0, i), bx.a(1, i), mask_all());
                    hits += bits(m).count_ones();
                }
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("slab_scalar", 1), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                let inv = [1.0 / r.d[0], 1.0 / r.d[1], 1.0 / r.d[2]];
                for j in 0..LANES {
                    let i = (k * LANES + j) % N;
                    hits += slab_scalar(r.o, inv, r.tmin, r.tmax, bx.a(0, i), bx.a(1, i)).is_some()
                        as u32;
                }
            }
            black_box(hits)
        })
    });
    g.finish();
}

fn bench_triangles(c: &mut Criterion) {
    let mut rng = Rng(2);
    let rays = rays(&mut rng);
    let (vs, es) = triangles(&mut rng);
    let mut g = c.benchmark_group(format!("ray_triangle/{ISA}x{LANES}"));
    g.throughput(Throughput::Elements((N * LANES) as u64));
    g.bench_function(BenchmarkId::new("mt_1xn", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                let rl = RayLanes::splat(r);
                let i = (k * LANES) % N;
                let h = mt_1xn(&rl, &es.v3(0, i), &es.v3(1, i), &es.v3(2, i), mask_all());
                hits += bits(h.mask).count_ones();
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("mt_packet", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for p in (0..N).step_by(LANES) {
                let rl = ray_lanes(&rays, p);
                for j in 0..LANES {
                    let i = (p + j) % N;
                    let h = mt_packet(&rl, es.a(0, i), es.a(1, i), es.a(2, i), mask_all());
                    hits += bits(h.mask).count_ones();
                }
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("mt_scalar", 1), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                for j in 0..LANES {
                    let i = (k * LANES + j) % N;
                    hits += mt_scalar(r, es.a(0, i), es.a(1, i), es.a(2, i)).is_some() as u32;
                }
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("wt_1xn", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                let wr = WtRay1::new(r);
                let i = (k * LANES) % N;
                let h = wt_1xn(&wr, &vs.v3(0, i), &vs.v3(1, i), &vs.v3(2, i), mask_all());
                hits += bits(h.mask).count_ones();
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("wt_packet", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for p in (0..N).step_by(LANES) {
                let rl = ray_lanes(&rays, p);
                for j in 0..LANES {
                    let i = (p + j) % N;
                    let h = wt_packet(&rl, vs.a(0, i), vs.a(1, i), vs.a(2, i), mask_all());
                    hits += bits(h.mask).count_ones();
                }
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("wt_scalar", 1), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                for j in 0..LANES {
                    let i = (k * LANES + j) % N;
                    hits += wt_scalar(r, vs.a(0, i), vs.a(1, i), vs.a(2, i)).is_some() as u32;
                }
            }
            black_box(hits)
        })
    });
    g.finish();
}

fn bench_spheres(c: &mut Criterion) {
    let mut rng = Rng(3);
    let rays = rays(&mut rng);
    let centers: Vec<[f32; 3]> = (0..N).map(|_| rng.v(1.0)).collect();
    let mut g = c.benchmark_group(format!("ray_sphere/{ISA}x{LANES}"));
    g.throughput(Throughput::Elements((N * LANES) as u64));
    g.bench_function(BenchmarkId::new("sphere_packet", LANES), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for p in (0..N).step_by(LANES) {
                let rl = ray_lanes(&rays, p);
                for j in 0..LANES {
                    let (m, _) = sphere_packet(&rl, centers[(p + j) % N], 0.2, mask_all());
                    hits += bits(m).count_ones();
                }
            }
            black_box(hits)
        })
    });
    g.bench_function(BenchmarkId::new("sphere_scalar", 1), |b| {
        b.iter(|| {
            let mut hits = 0u32;
            for (k, r) in rays.iter().enumerate() {
                for j in 0..LANES {
                    hits += sphere_scalar(r, centers[(k * LANES + j) % N], 0.2).is_some() as u32;
                }
            }
            black_box(hits)
        })
    });
    g.finish();
}

criterion_group! {
    name = kernels;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = bench_boxes, bench_triangles, bench_spheres
}
criterion_main!(kernels);
