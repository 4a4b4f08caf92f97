//! `luch bench MESH [--json] [--threads N] [--width W --height H] [--runs R] [--dump-rays DIR]`:
//! the throughput profile. Three batches, built once with a fixed seed:
//! * primary: one ray per pixel through a pinhole camera framing the mesh's bounds, in tiles of
//!   LANES pixels (camera.rs);
//! * diffuse: at each primary hit, a cosine-distributed direction about the geometric normal
//!   (facing the incoming ray), from a per-pixel counter-based generator (seed ^ pixel);
//! * shadow: from each primary hit toward a point light above the mesh (tmax = the distance).
//!
//! Secondary origins are the barycentric hit point pushed off the surface along the normal
//! with Wächter & Binder's scale-aware offset ("A Fast and Robust Method for Avoiding
//! Self-Intersection", Ray Tracing Gems ch. 6): a fixed number of ulps (256 × n, per component,
//! on the float's integer representation) far from the origin, a small absolute step
//! (n / 65536) within 1/32 of it, where ulps get too small. tmin = 0.
//!
//! Each batch is traced with each traversal variant at 1 thread and at all threads, `runs`
//! times (at least 5); the table reports Mrays/s median, min and max. The environment variable
//! `LUCH_BENCH_ONLY` (space-separated `batch/variant/threads` prefixes, e.g. `diffuse/single/1`)
//! restricts the table to matching rows, for profiling one configuration.

use super::trace::pool;
use crate::accel::{BuildOptions, BuildStats, Bvh, Traversal, TriTest};
use crate::camera::Camera;
use crate::io::npy::write_npy_file;
use crate::io::npz::NpzWriter;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::Mesh;
use glam::Vec3;
use std::path::{Path, PathBuf};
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

/// The three ray batches of a bench.
pub struct Batches {
    pub primary: RayQueue,
    pub diffuse: RayQueue,
    pub shadow: RayQueue,
}

/// The bench's camera: the mesh's bounds framed from above front-right, 45° vertical FOV.
pub fn bench_camera(mesh: &Mesh, width: u32, height: u32) -> Camera {
    let (lo, hi) = mesh.bounds();
    Camera::framing(lo, hi, [0.45, 0.55, 1.0], width, height, 45.0)
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): a counter-based generator, keyed by pixel.
fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Two uniforms in [0, 1) for key `k`.
fn uniform2(k: u64) -> (f32, f32) {
    let a = mix(k.wrapping_mul(0x9E37_79B9_7F4A_7C15).wrapping_add(1));
    let b = mix(a ^ 0xD1B5_4A32_D192_ED03);
    (
        (a >> 40) as f32 / (1u64 << 24) as f32,
        (b >> 40) as f32 / (1u64 << 24) as f32,
    )
}

/// Cosine-weighted direction about unit `n` (Malley's method: uniform disk, projected up), in
/// the branchless orthonormal basis of Duff et al. 2017 ("Building an Orthonormal Basis,
/// Revisited", JCGT 6(1)).
fn cosine_dir(n: Vec3, u1: f32, u2: f32) -> Vec3 {
    let r = u1.sqrt();
    let phi = std::f32::consts::TAU * u2;
    let (x, y, z) = (r * phi.cos(), r * phi.sin(), (1.0 - u1).max(0.0).sqrt());
    let sign = 1f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t * x + bt * y + n * z).normalize()
}

/// Wächter & Binder's offset of surface point `p` along unit normal `n` (see module docs): the
/// renderer's kernel in its scalar form (`luch_kernels::reference::offset::offset_ray_origin1`,
/// bit-identical to the lane kernel `luch_kernels::offset::offset_ray_origin`).
pub fn offset_origin(p: Vec3, n: Vec3) -> Vec3 {
    Vec3::from(luch_kernels::reference::offset::offset_ray_origin1(
        p.into(),
        n.into(),
    ))
}

/// Generate the primary batch, trace it, and derive the diffuse and shadow batches from its
/// hits (in the primary order, compacted: one secondary ray per primary hit).
pub fn make_batches(mesh: &Mesh, bvh: &Bvh, width: u32, height: u32) -> Batches {
    let cam = bench_camera(mesh, width, height);
    let primary = cam.primary_rays();
    let mut hits = HitQueue::default();
    bvh.intersect(&primary, &mut hits, Traversal::Auto);
    let (lo, hi) = mesh.bounds();
    let (lo, hi) = (Vec3::from(lo), Vec3::from(hi));
    let center = (lo + hi) * 0.5;
    let radius = ((hi - lo).length() * 0.5).max(1e-6);
    let light = center + Vec3::new(0.3, 2.5, 0.2) * radius;
    let mut diffuse = RayQueue::with_capacity(primary.len());
    let mut shadow = RayQueue::with_capacity(primary.len());
    for i in 0..primary.len() {
        let p = hits.prim[i];
        if p == NO_HIT {
            continue;
        }
        let [a, b, c] = mesh.triangles[p as usize].map(|j| Vec3::from(mesh.positions[j as usize]));
        let (u, v) = (hits.u[i], hits.v[i]);
        let x = a * (1.0 - u - v) + b * u + c * v;
        let d = Vec3::new(primary.dx[i], primary.dy[i], primary.dz[i]);
        let mut n = (b - a).cross(c - a).normalize_or_zero();
        if n == Vec3::ZERO {
            continue;
        }
        if n.dot(d) > 0.0 {
            n = -n;
        }
        let o = offset_origin(x, n);
        let pix = primary.path[i];
        let (u1, u2) = uniform2(0x6c75_6368 ^ ((pix as u64) << 8));
        let dd = cosine_dir(n, u1, u2);
        diffuse.push(o.into(), dd.into(), 0.0, f32::INFINITY, pix);
        let to_l = light - o;
        let dist = to_l.length();
        shadow.push(o.into(), (to_l / dist).into(), 0.0, dist, pix);
    }
    Batches {
        primary,
        diffuse,
        shadow,
    }
}

/// Write a queue as float32 (N, 8): ox, oy, oz, dx, dy, dz, tmin, tmax.
pub fn write_rays(path: &Path, q: &RayQueue) -> crate::Result<()> {
    let n = q.len();
    let mut rows = Vec::with_capacity(n * 8);
    for i in 0..n {
        rows.extend_from_slice(&[
            q.ox[i], q.oy[i], q.oz[i], q.dx[i], q.dy[i], q.dz[i], q.tmin[i], q.tmax[i],
        ]);
    }
    write_npy_file(path, &[n, 8], &rows)?;
    Ok(())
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
    let runs = opts.runs.max(5);
    let t0 = Instant::now();
    let mesh = crate::scene::load_mesh(&opts.mesh)?;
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
        std::fs::create_dir_all(dir).map_err(|e| {
            crate::Error::new(format!("{}: cannot create directory: {e}", dir.display()))
        })?;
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
