//! `luch render SCENE`: render a scene with the wavefront path tracer, write PNG/EXR, print a
//! stats table (and optionally write it as JSON).

use crate::accel::tracer::{make_tracer, TracerKind, DEFAULT_TRACER};
use crate::film::part::{encode, hex, sha256_hex, PartHeader};
use crate::film::{write_image, write_image_meta, Film};
use crate::integrator::aov::{primary_hits, Aov};
use crate::integrator::path::Rendered;
use crate::integrator::whitted;
use crate::integrator::{Observer, RenderSettings};
use crate::load_scene_with;
use crate::scene::desc::Crop;
use crate::scene::desc::IntegratorKind;
use crate::scene::CompiledScene;
use crate::wavefront::shade::SpawnOffset;
use crate::wavefront::wave::StageStats;
use crate::{Error, Result};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// Options of `luch render` (parsed by the CLI).
#[derive(Clone, Debug)]
pub struct RenderOptions {
    pub scene: String,
    /// `-D name=value`: parameters of a Mitsuba XML scene.
    pub define: Vec<(String, String)>,
    pub spp: Option<u32>,
    /// `--samples A:B` or `--shard I/N`: render only these samples of every pixel.
    pub range: Option<SampleRange>,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// `--crop`: a window of the film, or the whole film (None: the scene's crop, if any).
    pub crop: Option<CropFlag>,
    pub max_depth: Option<u32>,
    pub seed: u64,
    pub threads: Option<usize>,
    pub out: PathBuf,
    /// Write the image so far every this many seconds.
    pub progressive: Option<f64>,
    /// Stop at the last pass boundary before this many seconds and write the image.
    pub time_limit: Option<f64>,
    pub stats: Option<PathBuf>,
    pub quiet: bool,
    /// Write this primary-hit image (`.exr` or `.npy`) instead of rendering.
    pub aov: Option<Aov>,
    /// `--aov albedo,normal`: denoiser images written beside the render.
    pub aov_beside: crate::integrator::denoise::DenoiseSet,
    /// How spawned rays leave their surface (path tracer).
    pub offset: SpawnOffset,
    /// `--shade-order`: the path tracer's shading order (None: the default).
    pub shade_order: Option<crate::wavefront::shade::ShadeOrder>,
    /// `--tracer`: the ray-query engine (None: `DEFAULT_TRACER`).
    pub tracer: Option<TracerKind>,
    /// `--sampler`: which numbers samples draw (None: the scene's, else the default).
    pub sampler: Option<crate::scene::desc::SampleSequence>,
    /// `--light-sampling`: how light samples pick a light (None: the scene's, else the default).
    pub light_sampling: Option<crate::scene::desc::LightSampling>,
    /// `--texture-filter`: cone or bilinear (None: the scene's, else cones).
    pub texture_filter: Option<crate::scene::desc::TextureFilter>,
    /// `--integrator`, `--photons-per-pass`, `--initial-radius`.
    pub integrator: crate::integrator::settings::IntegratorFlags,
}

/// `--width`/`--height` over a film: both set the size; one side alone keeps the film's aspect
/// (issue 19: `--width 8` gave 8x512), rounded to the nearest pixel, at least 1 and at most
/// MAX_SIDE. The crop, if any, stays where it is (checked by the caller).
pub fn resize_film(s: &mut RenderSettings, width: Option<u32>, height: Option<u32>) {
    let keep = |given: u32, this: u32, other: u32| -> u32 {
        let v = (given as u64 * other as u64 + this as u64 / 2) / (this as u64).max(1);
        v.clamp(1, crate::integrator::settings::MAX_SIDE as u64) as u32
    };
    match (width, height) {
        (Some(w), Some(h)) => (s.width, s.height) = (w, h),
        (Some(w), None) => (s.width, s.height) = (w, keep(w, s.width, s.height)),
        (None, Some(h)) => (s.width, s.height) = (keep(h, s.height, s.width), h),
        (None, None) => {}
    }
}

/// Which samples of every pixel a (farm) render takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleRange {
    /// `--samples A:B`: sample indices A..B.
    Samples { start: u32, end: u32 },
    /// `--shard I/N`: the I-th (0-based) of N near-equal runs of 0..spp:
    /// floor(I·spp/N)..floor((I+1)·spp/N).
    Shard { index: u32, count: u32 },
}

impl SampleRange {
    /// The samples [start, end) of a render of `spp` samples per pixel.
    pub fn resolve(self, spp: u32) -> (u32, u32) {
        match self {
            SampleRange::Samples { start, end } => (start, end),
            SampleRange::Shard { index, count } => {
                let at = |i: u32| (i as u64 * spp as u64 / count.max(1) as u64) as u32;
                (at(index), at(index + 1))
            }
        }
    }
}

/// `--crop X,Y,W,H` or `--crop full`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CropFlag {
    /// Render this window of the film.
    Window(Crop),
    /// Render the whole film, whatever crop the scene file gives.
    Full,
}

impl RenderOptions {
    /// The command line's choices over the file's settings (a flag wins over the file).
    /// `--width`/`--height` size the full film and leave the file's crop where it is (in the
    /// new film's pixels); a crop that no longer fits is refused by [`RenderOptions::check`],
    /// never moved or clipped.
    pub fn apply(&self, s: &mut RenderSettings) {
        if let Some(v) = self.spp {
            s.spp = v.max(1);
        }
        if let Some(r) = self.range {
            // `check` refuses an empty range (more shards than samples).
            (s.first_sample, s.spp) = r.resolve(s.spp);
        }
        resize_film(s, self.width, self.height);
        match self.crop {
            Some(CropFlag::Window(c)) => s.crop = Some(c),
            Some(CropFlag::Full) => s.crop = None,
            None => {}
        }
        if self.max_depth.is_some() {
            s.max_depth = self.max_depth;
        }
        s.seed = self.seed;
        s.threads = self.threads;
        s.offset = self.offset;
        if let Some(o) = self.shade_order {
            s.shade_order = o;
        }
        if let Some(q) = self.sampler {
            s.sequence = q;
        }
        if let Some(l) = self.light_sampling {
            s.light_sampling = l;
        }
        if let Some(t) = self.texture_filter {
            s.texture_filter = t;
        }
    }

    /// The whole render's spp when it is known (`scene_spp`: the scene file's, before
    /// `apply`): `--spp` or the scene's for a shard or a render of all samples; None for
    /// `--samples A:B`, a range of a render of unknown size.
    pub fn total_spp(&self, scene_spp: u32) -> Option<u32> {
        match self.range {
            Some(SampleRange::Samples { .. }) => None,
            _ => Some(self.spp.unwrap_or(scene_spp).max(1)),
        }
    }

    /// Checks the settings `apply` gave: a positive film size and a crop inside it (the
    /// message says which flag to change when the flags made the crop not fit).
    pub fn check(&self, s: &RenderSettings) -> Result<()> {
        if s.width == 0 || s.height == 0 {
            return Err(Error::new("image width and height must be positive"));
        }
        if let Some(SampleRange::Shard { index, count }) = self.range {
            if s.first_sample >= s.spp {
                return Err(Error::new(format!(
                    "--shard {index}/{count}: shard {index} of {count} holds no samples \
                     (more shards than samples per pixel: use fewer shards or more --spp)"
                )));
            }
        }
        s.check_crop(&self.scene).map_err(|e| {
            let sized = self.width.is_some() || self.height.is_some();
            match self.crop {
                None if sized => Error::new(format!(
                    "{e} (the scene's crop; --width/--height size the full film: give \
                     --crop X,Y,W,H inside it, or --crop full)"
                )),
                None => e,
                Some(_) => Error::new(format!("{e} (--crop)")),
            }
        })?;
        // The size caps (crate::integrator::settings::MAX_SIDE, MAX_PIXELS).
        s.validate(&self.scene)
    }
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

/// How `luch render` ended when it wrote its image: the process's exit status (0, or the
/// shell's 128 + signal number after SIGINT or SIGTERM stopped the render early).
pub type ExitStatus = u8;

pub fn run(opts: &RenderOptions) -> Result<ExitStatus> {
    run_with(opts, opts.tracer.unwrap_or(DEFAULT_TRACER))
}

/// The image format `--out` names, checked before any work: true for a partial film.
fn check_image_out(out: &Path) -> Result<bool> {
    match out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("png") | Some("exr") => Ok(false),
        Some("lpart") => Ok(true),
        _ => Err(Error::new(format!(
            "{}: unknown image format (expected .png, .exr, or .lpart for a partial film)",
            out.display()
        ))),
    }
}

/// Where the render goes: an image or a partial film, with the header every write of it
/// shares (its ranges and time are the film's; an image carries its provenance).
struct Output {
    path: PathBuf,
    to_part: bool,
    header: PartHeader,
}

impl Output {
    fn write(&self, film: &Film, seconds: f64) -> Result<()> {
        let first = film.first_sample;
        let header = PartHeader {
            ranges: vec![[first, first + film.spp]],
            render_seconds: seconds,
            ..self.header.clone()
        };
        match self.to_part {
            false => write_image_meta(
                &self.path,
                film.width,
                film.height,
                &film.mean(),
                Some(&header.image_meta()),
                header.png_tonemap(),
            ),
            true => {
                let bytes = encode(&header, |put| {
                    for t in &film.tiles {
                        for (&p, s) in t.pixels.iter().zip(&t.sums) {
                            put(p as usize, s);
                        }
                    }
                });
                crate::io::output::write_atomic(&self.path, "partial film", &bytes)
            }
        }
    }
}

/// The header of the partial films of `world` rendered with `settings` (ranges to fill in).
pub fn part_header(
    scene: &str,
    world: &CompiledScene,
    settings: &RenderSettings,
    total_spp: Option<u32>,
) -> PartHeader {
    let (width, height) = settings.image_size();
    let identity = settings.image_identity();
    PartHeader {
        luch_version: env!("CARGO_PKG_VERSION").to_string(),
        build: crate::cpu::describe(),
        scene: scene.to_string(),
        scene_hash: hex(&world.content_hash()),
        settings_hash: sha256_hex(&identity),
        settings: identity,
        width,
        height,
        ranges: Vec::new(),
        total_spp,
        render_seconds: 0.0,
        tonemap: match settings.tonemap {
            crate::film::ToneMap::Srgb => "srgb",
            crate::film::ToneMap::KenslerPixar => "kensler-pixar",
        }
        .to_string(),
    }
}

/// SIGINT and SIGTERM during a render: the first one raises `stop` (the driver finishes the
/// pass it is in, and the image so far is written); a second one ends the process at once
/// with the shell's status for it (130, 143). Handlers are removed on drop.
struct Interrupt {
    /// Raised by either signal (and by `--time-limit`): the driver's cancel flag.
    stop: Arc<AtomicBool>,
    /// Which signal came (0: none).
    signal: Arc<AtomicUsize>,
    ids: Vec<signal_hook::SigId>,
}

impl Interrupt {
    fn install() -> Result<Self> {
        use signal_hook::consts::{SIGINT, SIGTERM};
        let stop = Arc::new(AtomicBool::new(false));
        let signal = Arc::new(AtomicUsize::new(0));
        let signalled = Arc::new(AtomicBool::new(false));
        let mut ids = Vec::new();
        let fail = |e: std::io::Error| Error::new(format!("cannot install signal handlers: {e}"));
        for sig in [SIGINT, SIGTERM] {
            // One action per signal, registered at once: with one registration per flag a
            // signal landing between them ran only the ones already there (a SIGINT in that
            // window set no stop flag, and the render ran to its end with exit 0).
            let (stop, signal, signalled) = (
                Arc::clone(&stop),
                Arc::clone(&signal),
                Arc::clone(&signalled),
            );
            // SAFETY: the action only uses atomics and `low_level::exit` (`_exit`), which are
            // async-signal-safe, and allocates nothing.
            let id = unsafe {
                signal_hook::low_level::register(sig, move || {
                    // A second signal stops at once.
                    if signalled.swap(true, Ordering::SeqCst) {
                        signal_hook::low_level::exit(128 + sig);
                    }
                    signal.store(sig as usize, Ordering::SeqCst);
                    stop.store(true, Ordering::SeqCst);
                })
            }
            .map_err(fail)?;
            ids.push(id);
        }
        Ok(Self { stop, signal, ids })
    }

    /// The signal that came, if any: (name, exit status).
    fn received(&self) -> Option<(&'static str, ExitStatus)> {
        match self.signal.load(Ordering::SeqCst) as i32 {
            0 => None,
            signal_hook::consts::SIGINT => Some(("SIGINT", 130)),
            signal_hook::consts::SIGTERM => Some(("SIGTERM", 143)),
            s => Some(("a signal", (128 + s) as ExitStatus)),
        }
    }

    /// A signal that came before the render started: say so and give the exit status.
    fn before_render(&self) -> Option<ExitStatus> {
        let (name, status) = self.received()?;
        eprintln!("luch: interrupted by {name} before the render: nothing written");
        Some(status)
    }
}

impl Drop for Interrupt {
    fn drop(&mut self) {
        for id in self.ids.drain(..) {
            signal_hook::low_level::unregister(id);
        }
    }
}

/// Samples per pass when no `--progressive` asks for small ones: passes are where a render can
/// stop (a signal, `--time-limit`), so there should be several, but each tile's pass must
/// still fill a wave (`wave_paths` paths: 16 spp for 16×16 tiles and 4096-path waves) or the
/// render slows down (passes of 1 spp cost the Cornell box 25 %). At most 64 passes.
fn stop_pass_spp(s: &RenderSettings) -> u32 {
    let fill = (s.wave_paths / (s.tile as usize * s.tile as usize).max(1)).max(1) as u32;
    let n = s.spp - s.first_sample.min(s.spp);
    fill.max(n.div_ceil(64)).min(n.max(1))
}

/// `run` with an explicit ray-query engine.
pub fn run_with(opts: &RenderOptions, kind: TracerKind) -> Result<ExitStatus> {
    // Signals are caught from here on (so that none lands between the creation and the
    // removal of the writability check's temporary file); one that comes before the render
    // starts ends the run once the step it interrupted is done, with nothing written.
    let interrupt = Interrupt::install()?;
    // Everything cheap first: the output's format and that it can be written (a missing
    // directory fails now, not after the render), then the scene.
    let to_part = if let Some(aov) = opts.aov {
        check_aov_out(opts, aov)?;
        false
    } else {
        check_image_out(&opts.out)?
    };
    crate::io::output::check_writable(&opts.out, "image")?;
    if opts.aov_beside.any() {
        if to_part {
            return Err(Error::new(format!(
                "{}: --aov albedo/normal/depth is written beside an image, not a partial film",
                opts.out.display()
            )));
        }
        for (name, p) in opts.aov_beside.paths(&opts.out) {
            crate::io::output::check_writable(&p, name)?;
        }
    }
    if let Some(p) = &opts.stats {
        crate::io::output::check_writable(p, "stats")?;
    }
    if let Some(t) = opts.time_limit {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::new(
                "--time-limit needs a positive number of seconds",
            ));
        }
    }
    let (world, mut settings) = load_scene_with(&opts.scene, &opts.define)?;
    let total_spp = opts.total_spp(settings.spp);
    opts.apply(&mut settings);
    opts.integrator.apply(&mut settings)?;
    opts.check(&settings)?;
    if let Some(status) = interrupt.before_render() {
        return Ok(status);
    }
    let (iw, ih) = settings.image_size();
    let pixels = iw as u64 * ih as u64;
    if pixels >= 1 << 24 && !opts.quiet {
        use crate::integrator::settings::BYTES_PER_PIXEL;
        eprintln!(
            "luch: a {iw}x{ih} image: about {:.1} GiB of memory for the film",
            (pixels * BYTES_PER_PIXEL) as f64 / (1u64 << 30) as f64
        );
    }
    // A path-traced scene that nothing lights renders black: say so (issue 19, item 18).
    let f = &world.features;
    let lit = !world.lights.is_empty() || f.emission || f.background || f.env_map;
    if !lit && settings.integrator == IntegratorKind::Path && !opts.quiet && opts.aov.is_none() {
        eprintln!(
            "luch: warning: {}: nothing emits light (no lights, emissive surfaces or \
             background): the image will be black",
            opts.scene
        );
    }
    if let Some(aov) = opts.aov {
        run_aov(opts, &world, &settings, aov, kind)?;
        return Ok(interrupt.received().map_or(0, |(_, status)| status));
    }
    settings.tracer = kind;
    if let Some(secs) = opts.progressive {
        if secs.is_nan() || secs <= 0.0 {
            return Err(Error::new(
                "--progressive needs a positive number of seconds",
            ));
        }
        // Small passes so that an image exists every few seconds.
        let n = settings.spp - settings.first_sample;
        settings.pass_spp = Some(1.max(n / 64).min(n));
    } else {
        settings.pass_spp = Some(stop_pass_spp(&settings));
    }
    let progress = Progress::new(opts.quiet);
    let announced = AtomicBool::new(false);
    let tile_done = |d: usize, t: usize| {
        if let Some((name, _)) = interrupt.received() {
            if !announced.swap(true, Ordering::Relaxed) {
                progress.finish();
                eprintln!(
                    "luch: {name}: finishing the current pass, then writing the image so far \
                     (send it again to stop at once)"
                );
            }
        }
        progress.update(d, t)
    };
    let output = Output {
        path: opts.out.clone(),
        to_part,
        header: part_header(&opts.scene, &world, &settings, total_spp),
    };
    let start = Instant::now();
    let mut last_write = Instant::now();
    let mut last_pass = Instant::now();
    let mut write_err: Option<Error> = None;
    let mut timed_out = false;
    let stop = Arc::clone(&interrupt.stop);
    let mut pass_done = |film: &Film, _: &StageStats| {
        let pass_seconds = last_pass.elapsed().as_secs_f64();
        last_pass = Instant::now();
        if let Some(limit) = opts.time_limit {
            // Stop at this boundary if the next pass (as long as this one) would end past
            // the limit.
            if film.spp < settings.spp - settings.first_sample
                && start.elapsed().as_secs_f64() + pass_seconds > limit
            {
                timed_out = true;
                stop.store(true, Ordering::SeqCst);
            }
        }
        if let Some(secs) = opts.progressive {
            if last_write.elapsed().as_secs_f64() >= secs && write_err.is_none() {
                if let Err(e) = output.write(film, start.elapsed().as_secs_f64()) {
                    // Stop now: the render would be lost anyway.
                    write_err = Some(e);
                    stop.store(true, Ordering::SeqCst);
                }
                last_write = Instant::now();
            }
        }
    };
    let run = crate::render(
        &world,
        &settings,
        Some(Observer {
            tile_done: &tile_done,
            pass_done: &mut pass_done,
            cancel: Some(&interrupt.stop),
        }),
    )?;
    progress.finish();
    if let Some(e) = write_err {
        return Err(Error::new(format!(
            "{e} (--progressive; the render was stopped)"
        )));
    }
    let (r, kind) = (&run.rendered, run.tracer);
    if r.film.spp == 0 {
        // Stopped before the first pass ended (a signal during the BVH build): no image.
        let (name, status) = interrupt.received().unwrap_or(("a stop", 1));
        eprintln!("luch: interrupted by {name} before the first pass ended: nothing written");
        return Ok(status);
    }
    output.write(&r.film, r.wall_seconds)?;
    if opts.aov_beside.any() {
        write_denoise_aovs(opts, &world, &settings, r.film.spp, settings.tracer)?;
    }
    let mut label = world_label(&opts.scene, &world, &settings);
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
        if let Some(rep) = &run.sppm {
            let o = rep.options;
            println!(
                "sppm: {} passes of {} photons, initial radius {}, alpha {}; {:.1} MB beside the \
                 film ({} bytes per visible point, plus the grid)",
                r.film.spp,
                o.photons_per_pass,
                o.initial_radius,
                o.alpha,
                rep.bytes as f64 / 1e6,
                crate::integrator::sppm::BYTES_PER_VISIBLE_POINT
            );
        }
        if let Some(m) = &run.mlt {
            println!(
                "mlt: {} chains, {} mutations (large step {}, sigma {}), acceptance {:.3}; \
                 b = {:.6} from {} bootstrap samples (relative standard error {:.2e})",
                m.chains,
                m.mutations,
                m.large_step,
                m.sigma,
                m.acceptance,
                m.b,
                m.bootstrap,
                m.b_rel_error
            );
        }
        println!("wrote {}", opts.out.display());
    }
    if let Some(p) = &opts.stats {
        write_stats_json(p, r, &opts.scene)?;
    }
    let signal = interrupt.received();
    if r.cancelled || signal.is_some() {
        let why = match signal {
            Some((name, _)) => format!("interrupted by {name}"),
            None if timed_out => format!(
                "--time-limit {} s reached",
                opts.time_limit.unwrap_or_default()
            ),
            None => "stopped".into(),
        };
        eprintln!(
            "luch: {why}: wrote {} with {} of {} spp",
            opts.out.display(),
            r.film.spp,
            settings.spp - settings.first_sample
        );
    }
    Ok(signal.map_or(0, |(_, status)| status))
}

/// `--out`'s extension, lower case ("" without one).
fn out_extension(opts: &RenderOptions) -> String {
    opts.out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default()
}

/// `--aov albedo,normal,depth`: the denoiser images of the `spp` samples the beauty image
/// has and the pixel centres' depth, beside it (`DenoiseSet::paths`), linear float EXR.
fn write_denoise_aovs(
    opts: &RenderOptions,
    world: &CompiledScene,
    settings: &RenderSettings,
    spp: u32,
    kind: TracerKind,
) -> Result<()> {
    let (tracer, _) = make_tracer(world, kind)?;
    let mut s = settings.clone();
    s.spp = s.first_sample + spp.max(1);
    let set = opts.aov_beside;
    let a = if set.albedo || set.normal {
        Some(crate::integrator::denoise::denoiser_aovs(
            world,
            tracer.as_ref(),
            &s,
        )?)
    } else {
        None
    };
    let samples = |n: u32| format!("{n} samples a pixel");
    for (name, p) in set.paths(&opts.out) {
        let depth;
        let (w, h, img, what): (u32, u32, &[[f32; 3]], String) = match (name, &a) {
            ("albedo", Some(a)) => (a.width, a.height, &a.albedo, samples(a.samples)),
            ("normal", Some(a)) => (a.width, a.height, &a.normal, samples(a.samples)),
            _ => {
                let hits = primary_hits(world, tracer.as_ref(), &s)?;
                depth = hits.rgb(Aov::Depth);
                (
                    hits.width,
                    hits.height,
                    &depth,
                    "the pixel centre's first hit".into(),
                )
            }
        };
        write_image(&p, w, h, img)?;
        if !opts.quiet {
            println!("wrote {} ({name}, {what})", p.display());
        }
    }
    Ok(())
}

/// `--aov`'s output: `.exr` or `.npy`.
fn check_aov_out(opts: &RenderOptions, _aov: Aov) -> Result<()> {
    let ext = out_extension(opts);
    if ext != "exr" && ext != "npy" {
        return Err(Error::new(format!(
            "{}: --aov writes .exr or .npy (float values), not '{ext}'",
            opts.out.display()
        )));
    }
    Ok(())
}

/// `luch render --aov`: one camera ray per pixel centre through the renderer's generate and
/// intersect stages; the depth or primitive-id image as `.exr` (float, the value in R, G and B;
/// miss: depth +inf, id -1) or `.npy` (H×W float32 depth, or uint32 ids with 4294967295 for a
/// miss, exact for any id).
fn run_aov(
    opts: &RenderOptions,
    world: &CompiledScene,
    settings: &RenderSettings,
    aov: Aov,
    kind: TracerKind,
) -> Result<()> {
    // `check_aov_out` made sure it is one of these.
    let ext = out_extension(opts);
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
    let h = primary_hits(world, tracer.as_ref(), settings)?;
    let secs = start.elapsed().as_secs_f64();
    let (w, ht) = (h.width, h.height);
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

fn world_label(scene: &str, w: &CompiledScene, s: &RenderSettings) -> String {
    let (iw, ih) = s.image_size();
    let crop = match s.crop {
        Some(c) => format!(" (crop {c} of the {}x{} film)", s.width, s.height),
        None => String::new(),
    };
    let spp = match s.first_sample {
        0 => format!("{} spp", s.spp),
        a => format!("{} spp (samples {a}:{})", s.spp - a, s.spp),
    };
    format!(
        "{scene}: {iw}x{ih}{crop}, {spp}, max depth {}\nscene uses: {}",
        s.max_depth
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
        ("sort", s.t_sort, s.rays_primary + s.rays_secondary),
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
    use crate::wavefront::shade::tables::MATERIAL_NAMES as NAMES;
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

/// The same figures as `stats_table`, as JSON (pretty-printed, one key a line). A rate over a
/// zero wall time is written as `null` (serde_json's NaN and infinity), so the file always
/// parses; stage rates over a zero stage time are 0, as in the table.
pub fn stats_json(r: &Rendered, scene: &str) -> String {
    use serde::Serialize;
    #[derive(Serialize)]
    struct Stage {
        worker_seconds: f64,
        rays: u64,
        mrays_per_s: f64,
    }
    #[derive(Serialize)]
    struct Rays {
        primary: u64,
        secondary: u64,
        shadow: u64,
    }
    #[derive(Serialize)]
    struct Stages {
        generate: Stage,
        intersect: Stage,
        shade: Stage,
        sort: Stage,
        occlude: Stage,
        extend: Stage,
        accumulate: Stage,
    }
    #[derive(Serialize)]
    struct Stats<'a> {
        scene: &'a str,
        width: u32,
        height: u32,
        spp: u32,
        first_sample: u32,
        threads: usize,
        wall_seconds: f64,
        samples: u64,
        samples_per_s: f64,
        mrays_per_s: f64,
        rays: Rays,
        stages: Stages,
        paths_alive_per_bounce: &'a [u64],
        non_finite_samples: u64,
    }
    let s = &r.stats;
    let rays = s.rays_primary + s.rays_secondary + s.rays_shadow;
    let stage = |t: f64, n: u64| Stage {
        worker_seconds: t,
        rays: n,
        mrays_per_s: mrays(n, t),
    };
    let hit_rays = s.rays_primary + s.rays_secondary;
    let stats = Stats {
        scene,
        width: r.film.width,
        height: r.film.height,
        spp: r.film.spp,
        first_sample: r.film.first_sample,
        threads: r.threads,
        wall_seconds: r.wall_seconds,
        samples: s.samples,
        samples_per_s: s.samples as f64 / r.wall_seconds,
        mrays_per_s: mrays(rays, r.wall_seconds),
        rays: Rays {
            primary: s.rays_primary,
            secondary: s.rays_secondary,
            shadow: s.rays_shadow,
        },
        stages: Stages {
            generate: stage(s.t_generate, s.rays_primary),
            intersect: stage(s.t_intersect, hit_rays),
            shade: stage(s.t_shade, hit_rays),
            sort: stage(s.t_sort, hit_rays),
            occlude: stage(s.t_occlude, s.rays_shadow),
            extend: stage(s.t_extend, hit_rays),
            accumulate: stage(s.t_accumulate, s.samples),
        },
        paths_alive_per_bounce: &s.alive_per_bounce,
        non_finite_samples: s.non_finite,
    };
    let mut text =
        serde_json::to_string_pretty(&stats).expect("plain structs of numbers and strings");
    text.push('\n');
    text
}

fn write_stats_json(p: &Path, r: &Rendered, scene: &str) -> Result<()> {
    crate::io::output::write_atomic(p, "stats", stats_json(r, scene).as_bytes())
}
