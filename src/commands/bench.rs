//! `luch bench MESH|SCENE [--json] [--threads N] [--width W --height H] [--runs R]
//! [--dump-rays DIR] [--baseline PREV.json [--max-regression PCT]]`: the throughput profile.
//! Three batches, built once by `integrator::batches` with the renderer's camera, sampling and
//! spawn offset: primary rays through every pixel centre, diffuse bounces and shadow rays from
//! their hits (see that module). A mesh (`.ply`, `.obj`, `builtin:NAME`) is framed by the bench
//! camera and lit by the bench's point light, on a 1024 × 1024 film; a scene file (`.toml`,
//! `.xml`, `.gltf`/`.glb`, or a built-in scene's name) is seen by its own camera on its own
//! film size, its bounce and shadow rays made by the renderer's shading stage on the scene made
//! two-sided diffuse (`batches::scene_batches`), traced through its full accelerator
//! (triangles and analytic shapes). `--width`/`--height` override the film; one of them alone
//! keeps the aspect, as for `luch render`.
//!
//! Each batch is traced with each traversal variant at 1 thread and at all threads, `runs`
//! times; the table reports Mrays/s median, min and max. The environment variable
//! `LUCH_BENCH_ONLY` (space-separated `batch/variant/threads` prefixes, e.g. `diffuse/single/1`)
//! restricts the table to matching rows, for profiling one configuration.
//!
//! `--baseline PREV.json` compares the figures with an earlier `--json` run's and fails with
//! exit status 1 when one fell more than `--max-regression` percent (default 10) below it
//! beyond the runs' spread; `commands::baseline` defines it.

use super::baseline;
use super::trace::pool;
use crate::accel::tracer::analytic_set;
use crate::accel::{BuildOptions, BuildStats, Bvh, Traversal, TriTest};
use crate::integrator::batches::{diffuse_scene, make_batches, scene_batches, write_rays, Batches};
use crate::io::npz::NpzWriter;
use crate::ray::queue::{HitQueue, RayQueue};
use std::path::PathBuf;
use std::time::Instant;

/// The film a mesh is benchmarked on when no size is given.
pub const MESH_FILM: u32 = 1024;

/// The default of `--max-regression` (percent).
pub const DEFAULT_MAX_REGRESSION: f64 = 10.0;

#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    pub mesh: String,
    pub json: bool,
    pub threads: Option<usize>,
    /// Film size (None: 1024 for a mesh, the scene's own for a scene; one side alone keeps the
    /// aspect).
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub runs: usize,
    pub dump_rays: Option<PathBuf>,
    /// An earlier run's `--json` output to compare with.
    pub baseline: Option<PathBuf>,
    /// Percent below the baseline (beyond the spread) that fails the run.
    pub max_regression: f64,
}

impl Default for BenchOptions {
    fn default() -> Self {
        Self {
            mesh: String::new(),
            json: false,
            threads: None,
            width: None,
            height: None,
            runs: 5,
            dump_rays: None,
            baseline: None,
            max_regression: DEFAULT_MAX_REGRESSION,
        }
    }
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

/// What `luch bench --json` prints: the mesh or scene, the machine, the binary, the build of
/// the accelerator, the batches and one entry per [`Row`].
pub struct BenchJson<'a> {
    /// The mesh's (or scene's) name, as the baseline comparison matches it.
    pub mesh: &'a str,
    /// The file or name given on the command line.
    pub source: &'a str,
    /// "mesh" or "scene".
    pub kind: &'a str,
    pub triangles: usize,
    pub kept_triangles: usize,
    /// Analytic shapes in the accelerator (scenes only).
    pub analytic_shapes: usize,
    pub isa: &'a str,
    pub lanes: usize,
    /// The x86 features the binary is compiled for.
    pub features: &'a [&'a str],
    /// `git describe` of the build, or "unknown".
    pub commit: &'a str,
    pub cpu: &'a str,
    pub cores: usize,
    /// The thread count of the all-threads rows.
    pub threads: usize,
    pub width: u32,
    pub height: u32,
    pub runs: usize,
    /// Rays in the primary, diffuse and shadow batches.
    pub batch_rays: [usize; 3],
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
    struct Machine<'a> {
        cpu: &'a str,
        cores: usize,
    }
    #[derive(Serialize)]
    struct BatchRays {
        primary: usize,
        diffuse: usize,
        shadow: usize,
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
        source: &'a str,
        kind: &'a str,
        triangles: usize,
        kept_triangles: usize,
        analytic_shapes: usize,
        isa: &'a str,
        lanes: usize,
        features: &'a [&'a str],
        version: &'a str,
        commit: &'a str,
        machine: Machine<'a>,
        threads: usize,
        width: u32,
        height: u32,
        runs: usize,
        batches: BatchRays,
        load_s: f64,
        build: Build,
        results: Vec<Figure<'a>>,
    }
    let s = report.stats;
    let r = Report {
        mesh: report.mesh,
        source: report.source,
        kind: report.kind,
        triangles: report.triangles,
        kept_triangles: report.kept_triangles,
        analytic_shapes: report.analytic_shapes,
        isa: report.isa,
        lanes: report.lanes,
        features: report.features,
        version: env!("CARGO_PKG_VERSION"),
        commit: report.commit,
        machine: Machine {
            cpu: report.cpu,
            cores: report.cores,
        },
        threads: report.threads,
        width: report.width,
        height: report.height,
        runs: report.runs,
        batches: BatchRays {
            primary: report.batch_rays[0],
            diffuse: report.batch_rays[1],
            shadow: report.batch_rays[2],
        },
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

/// What the baseline comparison reads of this run: the figures as `--json` writes them.
fn summary(r: &BenchJson) -> baseline::RunSummary {
    baseline::RunSummary {
        mesh: r.mesh.to_string(),
        triangles: r.triangles,
        isa: r.isa.to_string(),
        lanes: r.lanes,
        cpu: Some(r.cpu.to_string()),
        cores: Some(r.cores),
        commit: Some(r.commit.to_string()),
        figures: r
            .rows
            .iter()
            .map(|row| baseline::Figure {
                batch: row.batch.to_string(),
                variant: row.variant.clone(),
                threads: row.threads,
                rays: row.rays,
                min: decimals(row.min, 4),
                median: decimals(row.median, 4),
                max: decimals(row.max, 4),
            })
            .collect(),
    }
}

/// Whether `spec` names a mesh (`builtin:NAME`, `.ply`, `.obj`) rather than a scene.
pub fn is_mesh(spec: &str) -> bool {
    if spec.starts_with("builtin:") {
        return true;
    }
    let ext = std::path::Path::new(spec)
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    matches!(ext.as_deref(), Some("ply" | "obj" | "npz"))
}

/// The film size: `given` sides over `default` ones; one side alone keeps the default's
/// aspect (rounded to the nearest pixel, within 1..=MAX_SIDE), as `luch render` does.
pub fn film_size(given: (Option<u32>, Option<u32>), default: (u32, u32)) -> (u32, u32) {
    let keep = |g: u32, this: u32, other: u32| -> u32 {
        let v = (g as u64 * other as u64 + this as u64 / 2) / (this as u64).max(1);
        v.clamp(1, crate::integrator::settings::MAX_SIDE as u64) as u32
    };
    let (dw, dh) = default;
    match given {
        (Some(w), Some(h)) => (w, h),
        (Some(w), None) => (w, keep(w, dw, dh)),
        (None, Some(h)) => (keep(h, dh, dw), h),
        (None, None) => (dw, dh),
    }
}

/// What is benchmarked: the accelerator, its batches and what the report says of them.
struct Subject {
    name: String,
    kind: &'static str,
    triangles: usize,
    analytic: usize,
    width: u32,
    height: u32,
    load_s: f64,
    bvh: Bvh,
    stats: BuildStats,
    batches: Batches,
    /// The triangles, for `--dump-rays`'s mesh.npz.
    positions: Vec<[f32; 3]>,
    tris: Vec<[u32; 3]>,
}

/// Refuse a film over the pixel cap (before any work).
fn check_film(width: u32, height: u32) -> crate::Result<()> {
    let pixels = width as u64 * height as u64;
    if pixels > crate::integrator::settings::MAX_PIXELS {
        return Err(crate::Error::new(format!(
            "a {width}x{height} ray batch is {pixels} rays, more than {}",
            crate::integrator::settings::MAX_PIXELS
        )));
    }
    Ok(())
}

/// Load `opts.mesh`, build its accelerator and make its batches in `pool`.
fn load_subject(opts: &BenchOptions, pool: &rayon::ThreadPool) -> crate::Result<Subject> {
    let t0 = Instant::now();
    if is_mesh(&opts.mesh) {
        let (width, height) = film_size((opts.width, opts.height), (MESH_FILM, MESH_FILM));
        check_film(width, height)?;
        let mesh = crate::scene::format::load_triangles(&opts.mesh)?;
        let load_s = t0.elapsed().as_secs_f64();
        let (bvh, stats) = pool.install(|| {
            Bvh::build(
                &mesh.positions,
                &mesh.triangles,
                |i| !mesh.is_degenerate(i),
                &BuildOptions::default(),
            )
        });
        let batches = pool.install(|| make_batches(&mesh, &bvh, width, height));
        return Ok(Subject {
            name: mesh.name.clone(),
            kind: "mesh",
            triangles: mesh.triangles.len(),
            analytic: 0,
            width,
            height,
            load_s,
            bvh,
            stats,
            batches,
            positions: mesh.positions,
            tris: mesh.triangles,
        });
    }
    let file = crate::scene::format::load_scene_file(&opts.mesh)?;
    let (width, height) = film_size(
        (opts.width, opts.height),
        (file.film.width, file.film.height),
    );
    if width == 0 || height == 0 {
        return Err(crate::Error::new(format!(
            "{}: image size {width}x{height} is empty",
            opts.mesh
        )));
    }
    check_film(width, height)?;
    let world = crate::scene::CompiledScene::from_desc(&diffuse_scene(&file.scene))?;
    let load_s = t0.elapsed().as_secs_f64();
    let set = analytic_set(&world)?;
    let (mut bvh, stats) = pool.install(|| {
        Bvh::build_scene(
            &world.positions,
            &world.triangles,
            |_| true,
            &set,
            &BuildOptions::default(),
        )
    });
    // Alpha-masked scenes are timed with their alpha test, as they render.
    bvh.set_alpha(crate::accel::alpha::AlphaMasks::from_world(&world)?.map(std::sync::Arc::new));
    let batches = pool.install(|| scene_batches(&world, &bvh, width, height));
    Ok(Subject {
        name: crate::scene::mesh::file_name(&opts.mesh),
        kind: "scene",
        triangles: world.triangles.len(),
        analytic: world.analytic.len(),
        width,
        height,
        load_s,
        bvh,
        stats,
        batches,
        positions: world.positions,
        tris: world.triangles,
    })
}

pub fn run(opts: &BenchOptions) -> crate::Result<()> {
    let all = pool(opts.threads)?;
    let one = pool(Some(1))?;
    let nthreads = all.current_num_threads();
    // As many timed runs as asked (issue 19: `--runs 1` used to run 5 without a word).
    let runs = opts.runs.max(1);
    // The baseline is read before any work: a bad file fails at once.
    baseline::check_max_regression(opts.max_regression)?;
    let base = opts.baseline.as_deref().map(baseline::read).transpose()?;
    // --dump-rays: the directory exists and takes files before any work (issue 19).
    if let Some(dir) = &opts.dump_rays {
        std::fs::create_dir_all(dir).map_err(|e| {
            crate::Error::new(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
        crate::io::output::check_writable(&dir.join("mesh.npz"), "rays")?;
    }
    let sub = load_subject(opts, &all)?;
    let (bvh, stats, batches) = (&sub.bvh, &sub.stats, &sub.batches);
    if let Some(dir) = &opts.dump_rays {
        write_rays(&dir.join("primary.npy"), &batches.primary)?;
        write_rays(&dir.join("diffuse.npy"), &batches.diffuse)?;
        write_rays(&dir.join("shadow.npy"), &batches.shadow)?;
        let verts: Vec<f32> = sub.positions.iter().flatten().copied().collect();
        let tris: Vec<u32> = sub.tris.iter().flatten().copied().collect();
        let mut w = NpzWriter::new();
        w.add_f32("vertices", &[sub.positions.len(), 3], &verts)?;
        w.add_u32("triangles", &[sub.tris.len(), 3], &tris)?;
        w.finish(&dir.join("mesh.npz"))?;
        if sub.analytic > 0 {
            eprintln!(
                "{}: mesh.npz holds the triangles only; the {} analytic shape(s) the batches \
                 were traced against are not in it",
                opts.mesh, sub.analytic
            );
        }
    }
    if batches.shadow.is_empty() && sub.kind == "scene" {
        eprintln!(
            "{}: no light to sample: the shadow batch is empty, its rows are left out",
            opts.mesh
        );
    }
    let variants: [(&str, Traversal, TriTest); 6] = [
        ("single", Traversal::Single, TriTest::Fast),
        ("packet", Traversal::Packet, TriTest::Fast),
        ("stream", Traversal::Stream, TriTest::Fast),
        ("group", Traversal::Group, TriTest::Fast),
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
        if q.is_empty() {
            continue;
        }
        for &(name, mode, test) in &variants {
            for &th in &thread_counts {
                if !wanted(&format!("{batch}/{name}/{th}")) {
                    continue;
                }
                let p = if th == 1 { &one } else { &all };
                let (median, min, max) = p.install(|| measure(bvh, q, shadow, mode, test, runs));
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
    let features = crate::cpu::compiled_features();
    let cpu = crate::cpu::cpu_model();
    let report = BenchJson {
        mesh: &sub.name,
        source: &opts.mesh,
        kind: sub.kind,
        triangles: sub.triangles,
        kept_triangles: stats.kept_triangles,
        analytic_shapes: sub.analytic,
        isa: luch_kernels::simd::ISA,
        lanes: luch_kernels::simd::LANES,
        features: &features,
        commit: crate::cpu::commit(),
        cpu: &cpu,
        cores: crate::cpu::cores(),
        threads: nthreads,
        width: sub.width,
        height: sub.height,
        runs,
        batch_rays: [
            batches.primary.len(),
            batches.diffuse.len(),
            batches.shadow.len(),
        ],
        load_s: sub.load_s,
        stats,
        rows: &rows,
    };
    if opts.json {
        println!("{}", bench_json(&report));
    } else {
        println!(
            "{}: {} triangles ({} in BVH){}, {}, {} lanes; load {:.2} s; build {:.3} s (obvhs {:.3} s + flatten {:.3} s), {:.1} bytes/triangle",
            sub.name,
            sub.triangles,
            stats.kept_triangles,
            if sub.analytic > 0 {
                format!(" and {} analytic shapes", sub.analytic)
            } else {
                String::new()
            },
            luch_kernels::simd::ISA,
            luch_kernels::simd::LANES,
            sub.load_s,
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
            sub.width,
            sub.height
        );
        for r in &rows {
            println!(
                "{:<8} {:<16} {:>7} {:>9} {:>10.2} {:>8.2} {:>8.2}",
                r.batch, r.variant, r.threads, r.rays, r.median, r.min, r.max
            );
        }
    }
    if let (Some(base), Some(path)) = (base, &opts.baseline) {
        let file = path.display();
        let current = summary(&report);
        let cmp = baseline::compare(&base, &current, opts.max_regression)
            .map_err(|e| crate::Error::new(format!("{file}: {e}")))?;
        let text = format!(
            "against {file} (commit {}):\n{}",
            base.commit.as_deref().unwrap_or("unknown"),
            cmp.report(opts.max_regression)
        );
        // With --json, stdout holds only the JSON.
        if opts.json {
            eprint!("{text}");
        } else {
            print!("\n{text}");
        }
        let bad = cmp.regressed();
        if !bad.is_empty() {
            return Err(crate::Error::new(format!(
                "{} of {} figures fell more than {} % below {file} beyond the runs' spread: {}",
                bad.len(),
                cmp.figures.len(),
                opts.max_regression,
                bad.iter()
                    .map(|c| format!("{} ({:.3}, at most {:.3})", c.key, c.ratio, c.hi))
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
    }
    Ok(())
}
