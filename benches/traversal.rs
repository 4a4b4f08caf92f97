//! Traversal throughput (rays/s) on the built-in procedural meshes: primary, diffuse and shadow
//! batches (as `luch bench` makes them, `integrator::batches`) with each traversal variant, on
//! rayon's global pool.
//!
//! `cargo bench --bench traversal`; `LUCH_BENCH_MESHES="builtin:sphere builtin:knot"` (the
//! default) picks the meshes, `LUCH_BENCH_SIZE=512` the image side.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use luch::accel::{BuildOptions, Bvh, Traversal};
use luch::integrator::batches::make_batches;
use luch::ray::queue::HitQueue;
use std::time::Duration;

fn traversal(c: &mut Criterion) {
    let meshes =
        std::env::var("LUCH_BENCH_MESHES").unwrap_or_else(|_| "builtin:sphere builtin:knot".into());
    let size: u32 = std::env::var("LUCH_BENCH_SIZE")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(512);
    for spec in meshes.split_whitespace() {
        let mesh = luch::scene::load_mesh(spec).expect("built-in mesh");
        let (bvh, _) = Bvh::build(
            &mesh.positions,
            &mesh.triangles,
            |i| !mesh.is_degenerate(i),
            &BuildOptions::default(),
        );
        let b = make_batches(&mesh, &bvh, size, size);
        for (kind, q, shadow) in [
            ("primary", &b.primary, false),
            ("diffuse", &b.diffuse, false),
            ("shadow", &b.shadow, true),
        ] {
            let mut g = c.benchmark_group(format!("traversal/{kind}"));
            g.throughput(Throughput::Elements(q.len() as u64));
            g.sample_size(10);
            g.warm_up_time(Duration::from_millis(300));
            g.measurement_time(Duration::from_secs(2));
            for mode in Traversal::ALL {
                let mut hits = HitQueue::with_capacity(q.len());
                let mut occ = vec![0u8; q.len()];
                g.bench_function(BenchmarkId::new(mode.name(), spec), |bch| {
                    bch.iter(|| {
                        if shadow {
                            bvh.occluded(q, &mut occ, mode);
                        } else {
                            bvh.intersect(q, &mut hits, mode);
                        }
                    })
                });
            }
            g.finish();
        }
    }
}

criterion_group!(benches, traversal);
criterion_main!(benches);
