//! `luch bench MESH [--json] [--threads N] [--width W --height H] [--runs R] [--dump-rays DIR]`:
//! the throughput profile. Three batches, built once by `integrator::batches` with the
//! renderer's camera, sampling and spawn offset: primary rays through every pixel centre,
//! diffuse bounces and point-light shadow rays from their hits (see that module).
//!
//! Each batch is traced with each traversal variant at 1 thread and at all threads, `runs`
//! times (at least 5); the table reports Mrays/s median, min and max. The environment variable
//! `LUCH_BENCH_ONLY` (space-separated `batch/variant/threads` prefixes, e.g. `diffuse/single/1`)
//! restricts the table to matching rows, for profiling one configuration.

use super::trace::pool;
use crate::accel::{BuildOptions, BuildStats, Bvh, Traversal, TriTest};
use crate::integrator::batches::{make_batches, write_rays};
use crate::io::npz::NpzWriter;
use crate::ray::queue::{HitQueue, RayQueue};
use std::path::PathBuf;
use std::time::Instant;

#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    pub mesh: String,
    pub json: bool,
    pub threads: Option<usize>,
    pub width: u32,
    pub height: u32,
    pub runs: usize,
    pub dump_rays: Option<PathBuf>,
}

/// One measured configuration.
#[derive(Clone, Debug)]
pub struct Row {
    pub batch: &'static str,
    pub variant: String,
    pub threads: usize,
    pub rays: usize,
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// Trace `q` (closest hit, or any hit when `shadow`) `runs` times; Mrays/s (median, min, max).
pub fn measure(
    bvh: &Bvh,
    q: &RayQueue,
    shadow: bool,
    mode: Traversal,
    test: TriTest,
    runs: usize,
) -> (f64, f64, f64) {
    let n = q.len();
    let mut hits = HitQueue::with_capacity(n);
    let mut occ = vec![0u8; n];
    let mut rates: Vec<f64> = (0..runs.max(1))
        .map(|_| {
            let t = Instant::now();
            if shadow {
                bvh.occluded_with(q, &mut occ, mode, test);
            } else {
                bvh.intersect_with(q, &mut hits, mode, test);
            }
            n as f64 / t.elapsed().as_secs_f64().max(1e-9) / 1e6
        })
        .collect();
    rates.sort_by(f64::total_cmp);
    (rates[rates.len() / 2], rates[0], rates[rates.len() - 1])
}

/// What `luch bench --json` prints: the mesh, the build and one entry per [`Row`].
pub struct BenchJson<'a> {
    pub mesh: &'a str,
    pub triangles: usize,
    pub kept_triangles: usize,
    pub isa: &'a str,
    pub lanes: usize,
    pub width: u32,
    pub height: u32,
    pub runs: usize,
    /// Seconds to load the mesh.
    pub load_s: f64,
    pub stats: &'a BuildStats,
    pub rows: &'a [Row],
}

/// `report` as one line of JSON. Times and rates keep the table's precision (4 decimals,
/// bytes per triangle 2); a non-finite number (none is expected: rates divide by at least
/// 1 ns) is written as `null`, which is how serde_json writes NaN and infinities.
pub fn bench_json(report: &BenchJson) -> String {
    use serde::Serialize;
    #[derive(Serialize)]
    struct Build {
        obvhs_s: f64,
        flatten_s: f64,
        nodes: usize,
        blocks: usize,
        bytes: usize,
        bytes_per_triangle: f64,
        branch: usize,
        leaf: usize,
    }
    #[derive(Serialize)]
    struct Figure<'a> {
        batch: &'a str,
        variant: &'a str,
        threads: usize,
        rays: usize,
        mrays_median: f64,
        mrays_min: f64,
        mrays_max: f64,
    }
    #[derive(Serialize)]
    struct Report<'a> {
        mesh: &'a str,
        triangles: usize,
        kept_triangles: usize,
        isa: &'a str,
        lanes: usize,
        width: u32,
        height: u32,
        runs: usize,
        load_s: f64,
        build: Build,
        results: Vec<Figure<'a>>,
    }
    let s = report.stats;
    let r = Report {
        mesh: report.mesh,
        triangles: report.triangles,
        kept_triangles: report.kept_triangles,
        isa: report.isa,
        lanes: report.lanes,
        width: report.width,
        height: report.height,
        runs: report.runs,
        load_s: decimals(report.load_s, 4),
        build: Build {
            obvhs_s: decimals(s.obvhs_time.as_secs_f64(), 4),
            flatten_s: decimals(s.flatten_time.as_secs_f64(), 4),
            nodes: s.nodes,
            blocks: s.blocks,
            bytes: s.bytes,
            bytes_per_triangle: decimals(s.bytes_per_triangle, 2),
            branch: s.branch,
            leaf: s.leaf,
        },
        results: report
            .rows
            .iter()
            .map(|r| Figure {
                batch: r.batch,
                variant: &r.variant,
                threads: r.threads,
                rays: r.rays,
                mrays_median: decimals(r.median, 4),
                mrays_min: decimals(r.min, 4),
                mrays_max: decimals(r.max, 4),
            })
            .collect(),
    };
    serde_json::to_string(&r).expect("plain structs of numbers and strings serialise")
}

/// `x` rounded as `format!("{x:.n$}")` prints it (the precision the hand-written JSON had).
fn decimals(x: f64, n: usize) -> f64 {
    if x.is_finite() {
        format!("{x:.n$}").parse().unwrap_or(x)
    } else {
        x
    }
}

pub fn run(opts: &BenchOptions) -> crate::Result<()> {
    let all = pool(opts.threads)?;
    let one = pool(Some(1))?;
    let nthreads = all.current_num_threads();
    // As many timed runs as asked (issue 19: `--runs 1` used to run 5 without a word).
    let runs = opts.runs.max(1);
    let pixels = opts.width as u64 * opts.height as u64;
    if pixels > crate::integrator::settings::MAX_PIXELS {
        return Err(crate::Error::new(format!(
            "a {}x{} ray batch is {pixels} rays, more than {}",
            opts.width,
            opts.height,
            crate::integrator::settings::MAX_PIXELS
        )));
    }
    // --dump-rays: the directory exists and takes files before any work (issue 19).
    if let Some(dir) = &opts.dump_rays {
        std::fs::create_dir_all(dir).map_err(|e| {
            crate::Error::new(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
        crate::io::output::check_writable(&dir.join("mesh.npz"), "rays")?;
    }
    let t0 = Instant::now();
    let mesh = crate::scene::format::load_triangles(&opts.mesh)?;
    let load = t0.elapsed().as_secs_f64();
    let (bvh, stats): (Bvh, BuildStats) = all.install(|| {
        Bvh::build(
            &mesh.positions,
            &mesh.triangles,
            |i| !mesh.is_degenerate(i),
            &BuildOptions::default(),
        )
    });
    let batches = all.install(|| make_batches(&mesh, &bvh, opts.width, opts.height));
    if let Some(dir) = &opts.dump_rays {
        write_rays(&dir.join("primary.npy"), &batches.primary)?;
        write_rays(&dir.join("diffuse.npy"), &batches.diffuse)?;
        write_rays(&dir.join("shadow.npy"), &batches.shadow)?;
        let verts: Vec<f32> = mesh.positions.iter().flatten().copied().collect();
        let tris: Vec<u32> = mesh.triangles.iter().flatten().copied().collect();
        let mut w = NpzWriter::new();
        w.add_f32("vertices", &[mesh.positions.len(), 3], &verts)?;
        w.add_u32("triangles", &[mesh.triangles.len(), 3], &tris)?;
        w.finish(&dir.join("mesh.npz"))?;
    }
    let variants: [(&str, Traversal, TriTest); 4] = [
        ("single", Traversal::Single, TriTest::Fast),
        ("packet", Traversal::Packet, TriTest::Fast),
        ("auto", Traversal::Auto, TriTest::Fast),
        ("auto-watertight", Traversal::Auto, TriTest::Watertight),
    ];
    let only: Vec<String> = std::env::var("LUCH_BENCH_ONLY")
        .map(|v| v.split_whitespace().map(str::to_string).collect())
        .unwrap_or_default();
    let wanted = |key: &str| only.is_empty() || only.iter().any(|p| key.starts_with(p.as_str()));
    let mut rows = Vec::new();
    let mut thread_counts = vec![1];
    if nthreads > 1 {
        thread_counts.push(nthreads);
    }
    for (batch, q, shadow) in [
        ("primary", &batches.primary, false),
        ("diffuse", &batches.diffuse, false),
        ("shadow", &batches.shadow, true),
    ] {
        for &(name, mode, test) in &variants {
            for &th in &thread_counts {
                if !wanted(&format!("{batch}/{name}/{th}")) {
                    continue;
                }
                let p = if th == 1 { &one } else { &all };
                let (median, min, max) = p.install(|| measure(&bvh, q, shadow, mode, test, runs));
                rows.push(Row {
                    batch,
                    variant: name.to_string(),
                    threads: th,
                    rays: q.len(),
                    median,
                    min,
                    max,
                });
            }
        }
    }
    if opts.json {
        let report = BenchJson {
            mesh: &mesh.name,
            triangles: mesh.triangles.len(),
            kept_triangles: stats.kept_triangles,
            isa: luch_kernels::simd::ISA,
            lanes: luch_kernels::simd::LANES,
            width: opts.width,
            height: opts.height,
            runs,
            load_s: load,
            stats: &stats,
            rows: &rows,
        };
        println!("{}", bench_json(&report));
    } else {
        println!(
            "{}: {} triangles ({} in BVH), {}, {} lanes; load {:.2} s; build {:.3} s (obvhs {:.3} s + flatten {:.3} s), {:.1} bytes/triangle",
            mesh.name,
            mesh.triangles.len(),
            stats.kept_triangles,
            luch_kernels::simd::ISA,
            luch_kernels::simd::LANES,
            load,
            (stats.obvhs_time + stats.flatten_time).as_secs_f64(),
            stats.obvhs_time.as_secs_f64(),
            stats.flatten_time.as_secs_f64(),
            stats.bytes_per_triangle
        );
        println!(
            "{:<8} {:<16} {:>7} {:>9} {:>10} {:>8} {:>8}   (Mrays/s, {} runs, {}x{})",
            "batch",
            "variant",
            "threads",
            "rays",
            "median",
            "min",
            "max",
            runs,
            opts.width,
            opts.height
        );
        for r in &rows {
            println!(
                "{:<8} {:<16} {:>7} {:>9} {:>10.2} {:>8.2} {:>8.2}",
                r.batch, r.variant, r.threads, r.rays, r.median, r.min, r.max
            );
        }
    }
    Ok(())
}
