//! `luch converge SCENE --reference REF.exr`: speed against error. Renders the scene at each
//! sample count (or at 1, 2, 4, ... spp while a time budget lasts) and reports, per point, the
//! wall time, samples/s, Mrays/s and the error against the reference (RMSE, relMSE with
//! ε = 0.01, MAE: `crate::report::metrics`), as a table, CSV rows (the columns the peer
//! scripts in `benches/peers/` write too) and a log-log plot of error against time that can
//! carry peer points from their CSV files.
//!
//! Each point is an independent render from sample 0 (same seed), timed from the first camera
//! ray to the finished film: scene loading and the acceleration build are done once before
//! and excluded, as the peers' scene loading and JIT warm-up are. Since samples are keyed by
//! (pixel, sample index), the image at N spp is the first N samples of the image at 2N spp:
//! the points are nested, as in one progressive render.

use crate::accel::tracer::{make_tracer, DEFAULT_TRACER};
use crate::integrator::{self, RenderSettings};
use crate::load_scene;
use crate::report::csv::{append_rows, read_rows, utc_now, Row};
use crate::report::metrics::{error_metrics, ErrorMetrics, RELMSE_EPSILON};
use crate::report::plot::{write_png, Chart, Panel};
use crate::report::reference::load_reference;
use crate::{Error, Result};
use std::io::Write;
use std::path::PathBuf;

/// Options of `luch converge` (parsed by the CLI).
#[derive(Clone, Debug, Default)]
pub struct ConvergeOptions {
    pub scene: String,
    /// The reference image: `.exr` or `.pfm`, linear RGB, the scene's size.
    pub reference: PathBuf,
    /// Sample counts to render, in order; None: 1, 2, 4, ... (up to 64 without a time budget).
    pub spp: Option<Vec<u32>>,
    /// Stop before a point whose predicted time would take the total past this many seconds.
    pub time_budget: Option<f64>,
    /// Append the points to this CSV.
    pub csv: Option<PathBuf>,
    /// Write a log-log plot of error against time (PNG).
    pub plot: Option<PathBuf>,
    /// CSV files (luch's columns) whose rows are drawn in the plot as further series.
    pub peer_csv: Vec<PathBuf>,
    pub threads: Option<usize>,
    pub seed: u64,
    /// `--width`/`--height`: the film's size (one alone keeps the aspect), as `luch render`'s.
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// `--sampler`: which numbers samples draw (None: the scene's, else the default).
    pub sampler: Option<crate::scene::desc::SampleSequence>,
    /// `--light-sampling`: how light samples pick a light (None: the scene's, else the default).
    pub light_sampling: Option<crate::scene::desc::LightSampling>,
    /// `--texture-filter`: cone or bilinear (None: the scene's, else cones).
    pub texture_filter: Option<crate::scene::desc::TextureFilter>,
    /// `--integrator`, `--photons-per-pass`, `--initial-radius`.
    pub integrator: crate::integrator::settings::IntegratorFlags,
}

/// Sample counts rendered when neither `--spp` nor `--time-budget` is given.
pub const DEFAULT_SPP: [u32; 7] = [1, 2, 4, 8, 16, 32, 64];
/// The largest sample count the time-budget schedule doubles up to.
pub const MAX_SPP: u32 = 1 << 20;

/// One measured point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConvergePoint {
    pub spp: u32,
    pub seconds: f64,
    pub samples_per_s: f64,
    pub mrays_per_s: f64,
    pub error: ErrorMetrics,
}

/// The result of a converge run.
#[derive(Clone, Debug)]
pub struct Converged {
    pub points: Vec<ConvergePoint>,
    /// The points as CSV rows (what `--csv` appended).
    pub rows: Vec<Row>,
    /// Rows read from `--peer-csv` files.
    pub peers: Vec<Row>,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    /// The ray-query engine used (`soup`, `bvh`).
    pub tracer: &'static str,
    /// Seconds spent building the ray-query structure (not part of any point).
    pub build_seconds: f64,
    /// Why the schedule stopped early, if it did.
    pub stopped: Option<String>,
}

/// Run `luch converge`: measure, then print the table (rows appear as they are measured).
pub fn run(opts: &ConvergeOptions) -> Result<()> {
    let mut out = std::io::stdout();
    let mut header_done = false;
    let mut on_point = |p: &ConvergePoint| {
        if !header_done {
            let _ = writeln!(out, "{}", table_header());
            header_done = true;
        }
        let _ = writeln!(out, "{}", table_row(p));
    };
    let c = converge_with(opts, &mut on_point)?;
    let _ = writeln!(
        out,
        "{}x{}, {} threads, ray queries: {} (built in {:.3} s, not counted); relMSE = mean((img-ref)^2/(ref^2+{RELMSE_EPSILON}))",
        c.width, c.height, c.threads, c.tracer, c.build_seconds
    );
    if let Some(why) = &c.stopped {
        let _ = writeln!(out, "stopped: {why}");
    }
    if let Some(p) = &opts.csv {
        let _ = writeln!(out, "appended {} rows to {}", c.rows.len(), p.display());
    }
    if let Some(p) = &opts.plot {
        let _ = writeln!(out, "wrote {}", p.display());
    }
    Ok(())
}

/// The table's header line.
pub fn table_header() -> String {
    format!(
        "{:>7} {:>10} {:>11} {:>9} {:>11} {:>11} {:>11} {:>11}",
        "spp", "seconds", "Msamples/s", "Mrays/s", "RMSE", "relMSE", "MAE", "1/(MSE*s)"
    )
}

/// One point as a table line.
pub fn table_row(p: &ConvergePoint) -> String {
    format!(
        "{:>7} {:>10.3} {:>11.3} {:>9.2} {:>11.4e} {:>11.4e} {:>11.4e} {:>11.1}",
        p.spp,
        p.seconds,
        p.samples_per_s / 1e6,
        p.mrays_per_s,
        p.error.rmse,
        p.error.relmse,
        p.error.mae,
        1.0 / (p.error.mse * p.seconds)
    )
}

/// Measure without printing (see [`converge_with`]).
pub fn converge(opts: &ConvergeOptions) -> Result<Converged> {
    converge_with(opts, &mut |_| {})
}

/// Measure every point, calling `on_point` after each; write the CSV and the plot if asked.
pub fn converge_with(
    opts: &ConvergeOptions,
    on_point: &mut dyn FnMut(&ConvergePoint),
) -> Result<Converged> {
    // Check everything cheap before spending time on renders.
    if let Some(list) = &opts.spp {
        if list.is_empty() || list.contains(&0) {
            return Err(Error::new(
                "--spp needs positive sample counts (e.g. 1,2,4)",
            ));
        }
    }
    if let Some(b) = opts.time_budget {
        if !(b.is_finite() && b > 0.0) {
            return Err(Error::new(
                "--time-budget needs a positive number of seconds",
            ));
        }
    }
    if let Some(p) = &opts.plot {
        let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("");
        if !ext.eq_ignore_ascii_case("png") {
            return Err(Error::new(format!(
                "{}: the plot is written as PNG (expected a .png file name)",
                p.display()
            )));
        }
    }
    // Every output must be writable before the first render (issue 19: `--csv nodir/x.csv`
    // used to fail after all of them).
    if let Some(p) = &opts.csv {
        crate::io::output::check_writable(p, "CSV")?;
    }
    if let Some(p) = &opts.plot {
        crate::io::output::check_writable(p, "plot")?;
    }
    let (world, mut settings) = load_scene(&opts.scene)?;
    settings.seed = opts.seed;
    settings.threads = opts.threads;
    if let Some(q) = opts.sampler {
        settings.sequence = q;
    }
    if let Some(l) = opts.light_sampling {
        settings.light_sampling = l;
    }
    if let Some(t) = opts.texture_filter {
        settings.texture_filter = t;
    }
    opts.integrator.apply(&mut settings)?;
    crate::commands::render::resize_film(&mut settings, opts.width, opts.height);
    if settings.width == 0 || settings.height == 0 {
        return Err(Error::new("image width and height must be positive"));
    }
    settings.check_crop(&opts.scene).map_err(|e| {
        if opts.width.is_some() || opts.height.is_some() {
            Error::new(format!("{e} (the scene's crop, after --width/--height)"))
        } else {
            e
        }
    })?;
    settings.validate(&opts.scene)?;
    // The image (the crop window's, if the file has one) is what the reference must match.
    let (width, height) = settings.image_size();
    let reference = load_reference(&opts.reference)?;
    reference.check_size(&opts.reference, width, height)?;
    let mut peers = Vec::new();
    for p in &opts.peer_csv {
        peers.extend(read_rows(p)?);
    }

    let t_build = std::time::Instant::now();
    let (tracer, tracer_name) = make_tracer(&world, DEFAULT_TRACER)?;
    let build_seconds = t_build.elapsed().as_secs_f64();

    let schedule: Vec<u32> = match (&opts.spp, opts.time_budget) {
        (Some(list), _) => list.clone(),
        (None, None) => DEFAULT_SPP.to_vec(),
        (None, Some(_)) => (0..=20)
            .map(|k| 1u32 << k)
            .filter(|&s| s <= MAX_SPP)
            .collect(),
    };
    let variant = format!(
        "{}-{}lanes-{tracer_name}-{}",
        format!("{:?}", settings.integrator).to_lowercase(),
        crate::kernels::simd::LANES,
        settings.sequence.name()
    );
    let pixels = width as f64 * height as f64;
    let mut points = Vec::new();
    let mut rows = Vec::new();
    let mut threads = 0;
    let mut spent = 0.0f64;
    let mut stopped = None;
    for &spp in &schedule {
        if let (Some(budget), Some(last)) = (opts.time_budget, points.last()) {
            let last: &ConvergePoint = last;
            // Time grows linearly with samples: predict this point from the last one.
            let predicted = last.seconds * spp as f64 / last.spp as f64;
            if spent + predicted > budget {
                stopped = Some(format!(
                    "{spp} spp would take about {predicted:.1} s more; {spent:.1} of {budget} s spent"
                ));
                break;
            }
        }
        let s = RenderSettings {
            spp,
            pass_spp: Some(spp),
            ..settings.clone()
        };
        let r = integrator::render(&world, tracer.as_ref(), &s, None)?.rendered;
        threads = r.threads;
        let img = r.film.mean();
        let error = error_metrics(&img, &reference.pixels)?;
        let st = &r.stats;
        let rays = st.rays_primary + st.rays_secondary + st.rays_shadow;
        let secs = r.wall_seconds.max(1e-9);
        let p = ConvergePoint {
            spp,
            seconds: r.wall_seconds,
            samples_per_s: pixels * spp as f64 / secs,
            mrays_per_s: rays as f64 / secs / 1e6,
            error,
        };
        spent += r.wall_seconds;
        on_point(&p);
        rows.push(Row {
            renderer: "luch".into(),
            variant: variant.clone(),
            scene: opts.scene.clone(),
            width,
            height,
            spp,
            threads,
            seed: opts.seed,
            seconds: p.seconds,
            msamples_per_s: p.samples_per_s / 1e6,
            mrays_per_s: Some(p.mrays_per_s),
            mse: error.mse,
            rmse: error.rmse,
            relmse: error.relmse,
            mae: error.mae,
            date: utc_now(),
        });
        points.push(p);
    }
    if let Some(p) = &opts.csv {
        append_rows(p, &rows)?;
    }
    if let Some(p) = &opts.plot {
        write_png(p, &chart(&rows, &peers))?;
    }
    Ok(Converged {
        points,
        rows,
        peers,
        width,
        height,
        threads,
        tracer: tracer_name,
        build_seconds,
        stopped,
    })
}

/// The plot: RMSE and relMSE against seconds, one series for this run and one per
/// (renderer, variant) of the peer rows, in order of first appearance. Peer rows of luch
/// itself are labelled "(csv)" so they are not confused with this run.
pub fn chart(own: &[Row], peers: &[Row]) -> Chart {
    let mut labels = vec![own
        .first()
        .map_or("luch".to_string(), |r| format!("{} (this run)", r.series()))];
    let mut groups: Vec<Vec<&Row>> = vec![own.iter().collect()];
    for r in peers {
        let label = if r.renderer == "luch" {
            format!("{} (csv)", r.series())
        } else {
            r.series()
        };
        match labels.iter().position(|l| *l == label) {
            Some(i) => groups[i].push(r),
            None => {
                labels.push(label);
                groups.push(vec![r]);
            }
        }
    }
    let panel = |title: &str, f: fn(&Row) -> f64| Panel {
        title: title.to_string(),
        x_label: "wall time (s)".to_string(),
        points: groups
            .iter()
            .map(|g| g.iter().map(|r| (r.seconds, f(r))).collect())
            .collect(),
    };
    Chart {
        series: labels,
        panels: vec![
            panel("RMSE vs time", |r| r.rmse),
            panel("relMSE vs time", |r| r.relmse),
        ],
    }
}

/// Parse `--spp` lists: `1,2,4,8`.
pub fn parse_spp_list(s: &str) -> Option<Vec<u32>> {
    let v: Option<Vec<u32>> = s
        .split(',')
        .map(|t| t.trim().parse::<u32>().ok().filter(|&n| n > 0))
        .collect();
    v.filter(|v| !v.is_empty())
}
