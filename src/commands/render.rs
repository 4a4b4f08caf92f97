//! `luch render SCENE`: render a scene with the wavefront path tracer, write PNG/EXR, print a
//! stats table (and optionally write it as JSON).

use crate::accel::TriTest;
use crate::film::{write_image, Film};
use crate::integrator::aov::{primary_hits, Aov};
use crate::integrator::path::Rendered;
use crate::integrator::whitted;
use crate::integrator::{self, Observer, RunOptions};
use crate::scene::format::toml::load_scene;
use crate::scene::World;
use crate::wavefront::intersect::{BvhTracer, Tracer, TriangleSoup};
use crate::wavefront::shade::SpawnOffset;
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

/// Options of `luch render` (parsed by the CLI).
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub scene: String,
    pub spp: Option<u32>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    pub max_depth: Option<u32>,
    pub seed: u64,
    pub threads: Option<usize>,
    pub out: PathBuf,
    /// Write the image so far every this many seconds.
    pub progressive: Option<f64>,
    pub stats: Option<PathBuf>,
    pub quiet: bool,
    /// Write this primary-hit image (`.exr` or `.npy`) instead of rendering.
    pub aov: Option<Aov>,
    /// How spawned rays leave their surface (path tracer).
    pub offset: SpawnOffset,
}

/// A progress line on stderr with ETA, redrawn at most 4 times a second; silent when stderr
/// is not a terminal or the user asked for quiet.
struct Progress {
    enabled: bool,
    start: Instant,
    last: Mutex<Instant>,
}

impl Progress {
    fn new(quiet: bool) -> Self {
        let now = Instant::now();
        Self {
            enabled: !quiet && std::io::stderr().is_terminal(),
            start: now,
            last: Mutex::new(now),
        }
    }

    fn update(&self, done: usize, total: usize) {
        if !self.enabled {
            return;
        }
        let Ok(mut last) = self.last.try_lock() else {
            return;
        };
        if last.elapsed().as_secs_f64() < 0.25 && done < total {
            return;
        }
        *last = Instant::now();
        let f = done as f64 / total.max(1) as f64;
        let el = self.start.elapsed().as_secs_f64();
        let eta = if f > 0.0 { el * (1.0 - f) / f } else { 0.0 };
        let w = 30;
        let filled = (f * w as f64) as usize;
        eprint!(
            "\r[{}{}] {:5.1}%  {:6.1}s elapsed  ETA {:6.1}s ",
            "#".repeat(filled),
            "-".repeat(w - filled),
            100.0 * f,
            el,
            eta
        );
        let _ = std::io::stderr().flush();
    }

    fn finish(&self) {
        if self.enabled {
            eprintln!();
        }
    }
}

/// Which ray-query engine renders: the wide BVH or the brute-force triangle loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TracerKind {
    /// `crate::accel::Bvh`, Möller–Trumbore leaves.
    Bvh,
    /// `crate::accel::Bvh`, watertight leaves (Woop et al. 2013).
    BvhWatertight,
    /// Every ray against every triangle (for tiny scenes and as an oracle).
    Soup,
    /// Soup up to `SOUP_MAX_TRIANGLES` triangles, else the BVH.
    Auto,
}

/// Measured on the 36-triangle Cornell box, 512², 16 spp, 2 threads (loaded machine): the
/// brute-force loop 3.5 s, the BVH 5.9 s (Möller–Trumbore) / 7.4 s (watertight). Re-measured
/// after the wavefront speed-up (docs/render-profile.md): 256², 16 spp, 1 thread, median user
/// time of 5 interleaved runs, soup 0.27 s, BVH 0.65 s. The tree only pays once there are far
/// more triangles than a few LANES groups.
pub const SOUP_MAX_TRIANGLES: usize = 64;

impl TracerKind {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "bvh" => Some(Self::Bvh),
            "bvh-watertight" => Some(Self::BvhWatertight),
            "soup" => Some(Self::Soup),
            "auto" => Some(Self::Auto),
            _ => None,
        }
    }
}

/// The default engine (see BENCHMARKS.md for the measurement behind it).
pub const DEFAULT_TRACER: TracerKind = TracerKind::Auto;

/// The engine `kind` asks for, built for `world`, and its name. `Auto` picks the soup for
/// small triangle-only scenes and the BVH otherwise; the soup cannot trace analytic shapes,
/// so asking for it on a scene with them is an error, not an image without them.
pub fn make_tracer(world: &World, kind: TracerKind) -> Result<(Box<dyn Tracer>, &'static str)> {
    let analytic = !world.analytic.is_empty();
    let kind = match kind {
        TracerKind::Auto if !analytic && world.triangles.len() <= SOUP_MAX_TRIANGLES => {
            TracerKind::Soup
        }
        TracerKind::Auto => TracerKind::Bvh,
        TracerKind::Soup if analytic => {
            return Err(Error::new(format!(
                "{}: the triangle soup cannot trace the scene's {} analytic shapes (use the BVH)",
                world.source,
                world.analytic.len()
            )))
        }
        k => k,
    };
    Ok(match kind {
        TracerKind::Bvh => (Box::new(BvhTracer::new(world, TriTest::Fast)), "bvh"),
        TracerKind::BvhWatertight => (
            Box::new(BvhTracer::new(world, TriTest::Watertight)),
            "bvh-watertight",
        ),
        TracerKind::Soup | TracerKind::Auto => (Box::new(TriangleSoup::new(world)), "soup"),
    })
}

pub fn run(opts: &RenderOptions) -> Result<()> {
    run_with(opts, DEFAULT_TRACER)
}

/// `run` with an explicit ray-query engine.
pub fn run_with(opts: &RenderOptions, kind: TracerKind) -> Result<()> {
    let mut world = load_scene(&opts.scene)?;
    if let Some(v) = opts.spp {
        world.spp = v.max(1);
    }
    if let Some(v) = opts.width {
        world.width = v;
    }
    if let Some(v) = opts.height {
        world.height = v;
    }
    if opts.max_depth.is_some() {
        world.max_depth = opts.max_depth;
    }
    if world.width == 0 || world.height == 0 {
        return Err(Error::new("image width and height must be positive"));
    }
    if let Some(aov) = opts.aov {
        return run_aov(opts, &world, aov, kind);
    }
    // Check the output format before spending time on the render.
    match opts
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") | Some("exr") => {}
        _ => {
            return Err(Error::new(format!(
                "{}: unknown image format (expected .png or .exr)",
                opts.out.display()
            )))
        }
    }
    let (tracer, kind) = make_tracer(&world, kind)?;
    if let Some(secs) = opts.progressive {
        if secs.is_nan() || secs <= 0.0 {
            return Err(Error::new(
                "--progressive needs a positive number of seconds",
            ));
        }
    }
    let run_opts = RunOptions {
        seed: opts.seed,
        threads: opts.threads,
        offset: opts.offset,
        spp: None,
        progressive: opts.progressive.is_some(),
    };
    let progress = Progress::new(opts.quiet);
    let tile_done = |d: usize, t: usize| progress.update(d, t);
    let mut last_write = Instant::now();
    let mut write_err: Option<Error> = None;
    let out = opts.out.clone();
    let mut pass_done = |film: &Film, _: &StageStats| {
        if let Some(secs) = opts.progressive {
            if last_write.elapsed().as_secs_f64() >= secs && write_err.is_none() {
                if let Err(e) = film.write(&out) {
                    write_err = Some(e);
                }
                last_write = Instant::now();
            }
        }
    };
    let run = integrator::render(
        &world,
        tracer.as_ref(),
        &run_opts,
        Some(Observer {
            tile_done: &tile_done,
            pass_done: &mut pass_done,
            cancel: None,
        }),
    )?;
    progress.finish();
    if let Some(e) = write_err {
        return Err(e);
    }
    let r = &run.rendered;
    r.film.write(&opts.out)?;
    let mut label = world_label(&opts.scene, &world);
    if run.rays.is_some() {
        label = label.replacen("max depth", "whitted, max hits per chain", 1);
    }
    if !opts.quiet {
        let table = stats_table(r, &label);
        match &run.rays {
            // Whitted: also the rays per kind per depth.
            Some(rays) => {
                println!("{table}\n{}ray queries: {kind}", rays.table());
                let skipped = whitted::unsupported_lights(&world);
                if skipped > 0 {
                    println!("note: {skipped} emissive triangles/disks are not Whitted lights (they only emit when seen)");
                }
            }
            None => println!("{table}\nray queries: {kind}"),
        }
        println!("wrote {}", opts.out.display());
    }
    if let Some(p) = &opts.stats {
        write_stats_json(p, r, &opts.scene)?;
    }
    Ok(())
}

/// `luch render --aov`: one camera ray per pixel centre through the renderer's generate and
/// intersect stages; the depth or primitive-id image as `.exr` (float, the value in R, G and B;
/// miss: depth +inf, id -1) or `.npy` (H×W float32 depth, or uint32 ids with 4294967295 for a
/// miss, exact for any id).
fn run_aov(opts: &RenderOptions, world: &World, aov: Aov, kind: TracerKind) -> Result<()> {
    let ext = opts
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if ext != "exr" && ext != "npy" {
        return Err(Error::new(format!(
            "{}: --aov writes .exr or .npy (float values), not '{ext}'",
            opts.out.display()
        )));
    }
    // f32 holds every integer up to 2^24 exactly; past that an EXR id could name the wrong
    // primitive.
    if aov == Aov::Prim && ext == "exr" && world.prims() > 1 << 24 {
        return Err(Error::new(format!(
            "{}: {} primitives do not all have an exact float id: write .npy",
            opts.out.display(),
            world.prims()
        )));
    }
    let (tracer, kind) = make_tracer(world, kind)?;
    let start = Instant::now();
    let h = primary_hits(world, tracer.as_ref(), opts.threads)?;
    let secs = start.elapsed().as_secs_f64();
    let (w, ht) = (world.width, world.height);
    if ext == "exr" {
        write_image(&opts.out, w, ht, &h.rgb(aov))?;
    } else {
        let shape = [ht as usize, w as usize];
        match aov {
            Aov::Depth => crate::io::npy::write_npy_file(&opts.out, &shape, &h.depth)?,
            Aov::Prim => crate::io::npy::write_npy_file(&opts.out, &shape, &h.prim)?,
        }
    }
    if !opts.quiet {
        let hits = h
            .prim
            .iter()
            .filter(|&&p| p != crate::ray::queue::NO_HIT)
            .count();
        println!(
            "{}: {w}x{ht}, {} AOV, one ray per pixel centre: {hits} hits, {} misses, {secs:.3} s\n\
             ray queries: {kind}\nwrote {}",
            opts.scene,
            match aov {
                Aov::Depth => "depth",
                Aov::Prim => "primitive-id",
            },
            h.prim.len() - hits,
            opts.out.display()
        );
    }
    Ok(())
}

fn world_label(scene: &str, w: &World) -> String {
    format!(
        "{scene}: {}x{}, {} spp, max depth {}\nscene uses: {}",
        w.width,
        w.height,
        w.spp,
        w.max_depth
            .map_or("unlimited".to_string(), |d| d.to_string()),
        w.features.names().join(", ")
    )
}

fn mrays(n: u64, secs: f64) -> f64 {
    if secs > 0.0 {
        n as f64 / secs / 1e6
    } else {
        0.0
    }
}

/// The stats table: per-stage time (share of worker time) and Mrays/s, rays per kind,
/// samples/s, paths alive per bounce.
pub fn stats_table(r: &Rendered, label: &str) -> String {
    let s = &r.stats;
    let total = s.t_stages().max(1e-12);
    let rays = s.rays_primary + s.rays_secondary + s.rays_shadow;
    let mut o = String::new();
    o += &format!(
        "{label}\n{} threads, {:.3} s wall, {:.3} Msamples/s, {:.2} Mrays/s overall\n",
        r.threads,
        r.wall_seconds,
        s.samples as f64 / r.wall_seconds / 1e6,
        mrays(rays, r.wall_seconds)
    );
    o += "stage        worker-s   share   rays         Mrays/s (per worker)\n";
    let rows = [
        ("generate", s.t_generate, s.rays_primary),
        (
            "intersect",
            s.t_intersect,
            s.rays_primary + s.rays_secondary,
        ),
        ("shade", s.t_shade, s.rays_primary + s.rays_secondary),
        ("occlude", s.t_occlude, s.rays_shadow),
        ("extend", s.t_extend, s.rays_primary + s.rays_secondary),
        ("accumulate", s.t_accumulate, s.samples),
    ];
    for (name, t, n) in rows {
        o += &format!(
            "{name:<12} {t:8.3}  {:5.1}%   {n:<12} {:8.2}\n",
            100.0 * t / total,
            mrays(n, t)
        );
    }
    o += &format!(
        "rays: primary {}, secondary {}, shadow {}; samples {}; non-finite samples {}\n",
        s.rays_primary, s.rays_secondary, s.rays_shadow, s.samples, s.non_finite
    );
    o += "paths alive per bounce:";
    for a in &s.alive_per_bounce {
        o += &format!(" {a}");
    }
    o += "\n";
    o += &shade_line(s);
    o
}

/// What shading ran: hits per material kind, light samples, analytic and smooth normals,
/// background lookups (zero counts are left out: those kernels never ran).
pub fn shade_line(s: &StageStats) -> String {
    const NAMES: [&str; 6] = [
        "diffuse",
        "phong",
        "mirror",
        "dielectric",
        "glossy",
        "black",
    ];
    let c = &s.shade;
    let mut parts: Vec<String> = NAMES
        .iter()
        .zip(c.by_material)
        .filter(|x| x.1 > 0)
        .map(|(n, k)| format!("{n} {k}"))
        .collect();
    for (n, k) in [
        ("light samples", c.light_samples),
        ("analytic normals", c.analytic),
        ("smooth normals", c.smooth),
        ("background", c.background),
    ] {
        if k > 0 {
            parts.push(format!("{n} {k}"));
        }
    }
    format!("shaded: {}", parts.join(", "))
}

/// The same figures as `stats_table`, as JSON.
pub fn stats_json(r: &Rendered, scene: &str) -> String {
    let s = &r.stats;
    let rays = s.rays_primary + s.rays_secondary + s.rays_shadow;
    let stage = |t: f64, n: u64| {
        format!(
            "{{\"worker_seconds\": {t}, \"rays\": {n}, \"mrays_per_s\": {}}}",
            mrays(n, t)
        )
    };
    let alive: Vec<String> = s.alive_per_bounce.iter().map(|a| a.to_string()).collect();
    let scene = scene.replace('\\', "\\\\").replace('"', "\\\"");
    format!(
        "{{\n  \"scene\": \"{scene}\",\n  \"width\": {},\n  \"height\": {},\n  \"spp\": {},\n  \"threads\": {},\n  \"wall_seconds\": {},\n  \"samples\": {},\n  \"samples_per_s\": {},\n  \"mrays_per_s\": {},\n  \"rays\": {{\"primary\": {}, \"secondary\": {}, \"shadow\": {}}},\n  \"stages\": {{\n    \"generate\": {},\n    \"intersect\": {},\n    \"shade\": {},\n    \"occlude\": {},\n    \"extend\": {},\n    \"accumulate\": {}\n  }},\n  \"paths_alive_per_bounce\": [{}],\n  \"non_finite_samples\": {}\n}}\n",
        r.film.width,
        r.film.height,
        r.film.spp,
        r.threads,
        r.wall_seconds,
        s.samples,
        s.samples as f64 / r.wall_seconds,
        mrays(rays, r.wall_seconds),
        s.rays_primary,
        s.rays_secondary,
        s.rays_shadow,
        stage(s.t_generate, s.rays_primary),
        stage(s.t_intersect, s.rays_primary + s.rays_secondary),
        stage(s.t_shade, s.rays_primary + s.rays_secondary),
        stage(s.t_occlude, s.rays_shadow),
        stage(s.t_extend, s.rays_primary + s.rays_secondary),
        stage(s.t_accumulate, s.samples),
        alive.join(", "),
        s.non_finite
    )
}

fn write_stats_json(p: &Path, r: &Rendered, scene: &str) -> Result<()> {
    std::fs::write(p, stats_json(r, scene))
        .map_err(|e| Error::new(format!("{}: cannot write stats: {e}", p.display())))
}
