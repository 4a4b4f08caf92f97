//! `luch trace MESH --rays RAYS.npy --out HITS.npz [--occluded] [--threads N]`: replay a ray
//! batch (float32 (N, 8): ox, oy, oz, dx, dy, dz, tmin, tmax) and write the hits (`t` float32,
//! +inf on miss; `prim` uint32 input-order triangle, 4294967295 on miss; `u`, `v` float32), or
//! with `--occluded` one uint8 array `occluded`, so any tool can compare with luch hit for hit.

use crate::accel::{BuildOptions, Bvh, Traversal, TriTest};
use crate::io::npy::read_f32_matrix;
use crate::io::npz::NpzWriter;
use crate::ray::queue::{HitQueue, RayQueue};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, PartialEq)]
pub struct TraceOptions {
    pub mesh: String,
    pub rays: PathBuf,
    pub out: PathBuf,
    pub occluded: bool,
    pub threads: Option<usize>,
    /// The traversal to time (the renderer uses `Auto`).
    pub traversal: Traversal,
    /// The ray/triangle test (the renderer uses `Watertight`).
    pub tri_test: TriTest,
    /// Timed repetitions; the median is reported.
    pub runs: u32,
}

/// A rayon pool of `threads` workers (all cores when None).
pub(crate) fn pool(threads: Option<usize>) -> crate::Result<rayon::ThreadPool> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        b = b.num_threads(n.max(1));
    }
    b.build()
        .map_err(|e| crate::Error::new(format!("cannot start the thread pool: {e}")))
}

/// A ray queue from an (N, 8) row-major matrix.
pub fn queue_from_rows(data: &[f32], n: usize) -> RayQueue {
    let mut q = RayQueue::with_capacity(n);
    q.resize(n);
    for (i, r) in data.chunks_exact(8).take(n).enumerate() {
        q.ox[i] = r[0];
        q.oy[i] = r[1];
        q.oz[i] = r[2];
        q.dx[i] = r[3];
        q.dy[i] = r[4];
        q.dz[i] = r[5];
        q.tmin[i] = r[6];
        q.tmax[i] = r[7];
        q.path[i] = i as u32;
    }
    q
}

pub fn run(opts: &TraceOptions) -> crate::Result<()> {
    // The output must be writable before the load and the trace (issue 19).
    crate::io::output::check_writable(&opts.out, "hits")?;
    let pool = pool(opts.threads)?;
    let t0 = Instant::now();
    let mesh = crate::scene::format::load_triangles(&opts.mesh)?;
    let (rows, n) = read_f32_matrix(&opts.rays, 8)?;
    let load = t0.elapsed();
    let (bvh, stats) = pool.install(|| {
        Bvh::build(
            &mesh.positions,
            &mesh.triangles,
            |i| !mesh.is_degenerate(i),
            &BuildOptions {
                tri_test: opts.tri_test,
                ..BuildOptions::default()
            },
        )
    });
    let rays = queue_from_rows(&rows, n);
    drop(rows);
    let mut hits = HitQueue::default();
    let mut occ = Vec::new();
    let mut times = Vec::with_capacity(opts.runs as usize);
    for _ in 0..opts.runs.max(1) {
        let t1 = Instant::now();
        pool.install(|| {
            if opts.occluded {
                occ = vec![0u8; n];
                bvh.occluded(&rays, &mut occ, opts.traversal);
            } else {
                bvh.intersect(&rays, &mut hits, opts.traversal);
            }
        });
        times.push(t1.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let trace = std::time::Duration::from_secs_f64(times[times.len() / 2]);
    let mut w = NpzWriter::new();
    if opts.occluded {
        w.add_u8("occluded", &[n], &occ)?;
    } else {
        w.add_f32("t", &[n], &hits.t[..n])?;
        w.add_u32("prim", &[n], &hits.prim[..n])?;
        w.add_f32("u", &[n], &hits.u[..n])?;
        w.add_f32("v", &[n], &hits.v[..n])?;
    }
    w.finish(&opts.out)?;
    println!(
        "load {:.3} s ({} triangles, {} rays); build {:.3} s (obvhs {:.3} s + flatten {:.3} s, \
         {:.1} bytes/triangle); trace {:.3} s, {:.2} Mrays/s ({}, {}, {}, {} threads{})",
        load.as_secs_f64(),
        mesh.triangles.len(),
        n,
        (stats.obvhs_time + stats.flatten_time).as_secs_f64(),
        stats.obvhs_time.as_secs_f64(),
        stats.flatten_time.as_secs_f64(),
        stats.bytes_per_triangle,
        trace.as_secs_f64(),
        n as f64 / trace.as_secs_f64().max(1e-9) / 1e6,
        if opts.occluded {
            "any hit"
        } else {
            "closest hit"
        },
        opts.traversal.name(),
        match opts.tri_test {
            TriTest::Fast => "fast test",
            TriTest::Watertight => "watertight test",
        },
        pool.current_num_threads(),
        if times.len() > 1 {
            format!(", median of {} runs", times.len())
        } else {
            String::new()
        },
    );
    Ok(())
}
