//! The `luch` command line: the clap (derive) definition of every subcommand, the conversion of
//! clap's parsed values into the commands' option structs, and the dispatch to
//! `crate::commands`.
//!
//! Each subcommand is one variant of `Sub` with an argument struct; a new subcommand is a new
//! variant, a new [`Command`] variant and its conversion in [`parse`]. Flags take their value as
//! the next argument or after `=` (`--threads 2`, `--threads=2`). clap's own error text is not
//! printed: `usage_error` turns its error kind and context into luch's one-line
//! [`UsageError`] (exit code 2, the message, then a usage hint), so every command shares the
//! same wording, including clap's did-you-mean suggestions.

use crate::commands::bench::BenchOptions;
use crate::commands::converge::ConvergeOptions;
use crate::commands::merge::MergeOptions;
use crate::commands::render::{CropFlag, RenderOptions, SampleRange};
use crate::commands::trace::TraceOptions;
use crate::integrator::aov::Aov;
use crate::scene::desc::Crop;
use crate::scene::desc::{LightSampling, SampleSequence, TextureFilter};
use crate::wavefront::shade::{ShadeOrder, SpawnOffset};
use clap::error::{ContextKind, ContextValue, ErrorKind};
use clap::{Args, CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use std::fmt;
use std::io::Write;
use std::path::PathBuf;

/// A parsed command line.
#[derive(Debug)]
pub enum Command {
    Render(RenderOptions),
    Trace(TraceOptions),
    Bench(BenchOptions),
    Converge(ConvergeOptions),
    Merge(MergeOptions),
    Version,
    /// Help for one subcommand, or the overview when `None`.
    Help(Option<&'static str>),
}

/// A bad command line: exit code 2, the message, then a usage hint.
#[derive(Debug, Clone, PartialEq)]
pub struct UsageError {
    /// One line naming the flag or argument and what was expected.
    pub message: String,
    /// The subcommand whose usage to show (`None`: the overview).
    pub command: Option<&'static str>,
}

impl UsageError {
    fn new(command: Option<&'static str>, message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            command,
        }
    }

    /// The line after the message: the usage and where to read more.
    pub fn hint(&self) -> String {
        match self.command.and_then(usage_of) {
            Some(usage) => format!(
                "usage: {usage} (run 'luch {} --help' for details)",
                self.command.unwrap_or_default()
            ),
            None => "usage: luch <command> [args] (run 'luch help' for the commands)".into(),
        }
    }
}

impl fmt::Display for UsageError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.command {
            Some(c) => write!(f, "{c}: {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// Every subcommand, in the order `luch help` lists them.
pub const COMMANDS: &[&str] = &[
    "render", "trace", "bench", "converge", "merge", "version", "help",
];

// The synopsis lines: clap would list every flag in its generated usage; these keep the
// required ones first and the flags grouped as the docs write them.
const RENDER_USAGE: &str = "luch render SCENE [--spp N] [--samples A:B | --shard I/N] \
    [--width W --height H] [--crop X,Y,W,H] [--max-depth D] [--seed S] [--threads N] [--out FILE] [--progressive SECONDS] \
    [--time-limit SECONDS] [--stats FILE.json] [--quiet] [--aov depth|prim --out FILE.exr|FILE.npy] [--aov albedo,normal,depth] \
    [--offset scale-aware|error-bound] [--shade-order queue|sorted] [--tracer auto|bvh|bvh-watertight|soup] \
    [--sampler independent|sobol] [--light-sampling auto|tree|fixed] [--texture-filter cone|bilinear] \
    [--integrator path|whitted|sppm|bdpt|mlt] [--passes N] [--photons-per-pass N] [--initial-radius R] \
    [--mlt-chains N] [--mlt-large-step P] [--mlt-sigma S] [--mlt-bootstrap N]";
const TRACE_USAGE: &str =
    "luch trace MESH --rays RAYS.npy --out HITS.npz [--occluded] [--threads N]";
const BENCH_USAGE: &str = "luch bench MESH|SCENE [--json] [--threads N] [--width W --height H] \
    [--runs N] [--dump-rays DIR] [--baseline PREV.json [--max-regression PCT]]";
const CONVERGE_USAGE: &str = "luch converge SCENE --reference REF.exr [--spp 1,2,4,...] \
    [--time-budget SECONDS] [--csv FILE] [--plot FILE.png] [--peer-csv FILE]... [--threads N] \
    [--seed S] [--width W --height H] [--sampler independent|sobol] [--light-sampling auto|tree|fixed] [--texture-filter cone|bilinear] \
    [--integrator path|whitted|sppm|bdpt|mlt] [--passes 1,2,4,...] [--photons-per-pass N] [--initial-radius R] \
    [--mlt-chains N] [--mlt-large-step P] [--mlt-sigma S] [--mlt-bootstrap N]";
const MERGE_USAGE: &str =
    "luch merge PART.lpart... --out IMAGE.exr|IMAGE.png|MERGED.lpart [--stats F.json] [--allow-gaps]";

/// The synopsis line of subcommand `name`.
fn usage_of(name: &str) -> Option<&'static str> {
    Some(match name {
        "render" => RENDER_USAGE,
        "trace" => TRACE_USAGE,
        "bench" => BENCH_USAGE,
        "converge" => CONVERGE_USAGE,
        "merge" => MERGE_USAGE,
        "version" => "luch version",
        "help" => "luch help [COMMAND]",
        _ => return None,
    })
}

const SUB_TEMPLATE: &str = "usage: {usage}\n\n{about}\n\n{all-args}{after-help}\n";

/// The command line as clap sees it.
#[derive(Parser, Debug)]
#[command(
    name = "luch",
    version,
    about = "a data-oriented SIMD wavefront ray tracer",
    override_usage = "luch <command> [args]",
    // luch's own `help` and `version` subcommands and `-V` print what luch wants (the SIMD
    // build in the version line), so clap's built-in ones are off.
    disable_help_subcommand = true,
    disable_version_flag = true,
    help_template = "{name} {version}: {about}\n\nusage: {usage}\n\ncommands:\n{subcommands}\n\n\
                     options:\n{options}\n\nrun 'luch <command> --help' for a command's flags\n"
)]
struct Cli {
    /// print the version and the SIMD build (ISA, lanes)
    #[arg(short = 'V', long)]
    version: bool,
    #[command(subcommand)]
    command: Option<Sub>,
}

#[derive(Subcommand, Debug)]
enum Sub {
    /// render a scene with the wavefront path tracer, write PNG or EXR
    #[command(override_usage = RENDER_USAGE, help_template = SUB_TEMPLATE)]
    Render(RenderArgs),
    /// trace rays from a .npy file against a mesh, write hits to a .npz
    #[command(override_usage = TRACE_USAGE, help_template = SUB_TEMPLATE)]
    Trace(TraceArgs),
    /// measure ray throughput (rays/s) on a mesh or scene
    #[command(override_usage = BENCH_USAGE, help_template = SUB_TEMPLATE)]
    Bench(BenchArgs),
    /// speed against error: render at increasing spp, compare with a reference
    #[command(
        override_usage = CONVERGE_USAGE,
        help_template = SUB_TEMPLATE,
        after_help = "Error metrics over all pixels and channels: RMSE, \
                      relMSE = mean((img-ref)^2/(ref^2+0.01)), MAE."
    )]
    Converge(ConvergeArgs),
    /// add up the partial films (.lpart) of a farm render into one image, exactly
    #[command(
        override_usage = MERGE_USAGE,
        help_template = SUB_TEMPLATE,
        after_help = "Parts that cover samples 0..S give the bytes (render time aside) of 'luch render \
                      --spp S' in one process, in any order and grouping (docs/distributed.md)."
    )]
    Merge(MergeArgs),
    /// print the version and the SIMD build (ISA, lanes)
    #[command(override_usage = "luch version", help_template = SUB_TEMPLATE)]
    Version,
    /// show this overview, or a command's flags: luch help COMMAND
    #[command(override_usage = "luch help [COMMAND]", help_template = SUB_TEMPLATE)]
    Help(HelpArgs),
}

/// `--aov` on the command line: `depth` or `prim` alone (a primary-hit image instead of the
/// render), or a comma list of `albedo`, `normal` and `depth` (images beside the render:
/// issue 19's `--aov albedo,normal,depth`).
#[derive(Clone, Copy, Debug)]
enum AovArg {
    Primary(Aov),
    Beside(crate::integrator::denoise::DenoiseSet),
}

fn aov_arg(v: &str) -> Result<AovArg, String> {
    let v = not_a_flag(v)?;
    if let Some(a) = Aov::parse(v) {
        return Ok(AovArg::Primary(a));
    }
    let mut set = crate::integrator::denoise::DenoiseSet::default();
    for part in v.split(',') {
        match part.trim() {
            "albedo" => set.albedo = true,
            "normal" => set.normal = true,
            "depth" => set.depth = true,
            "prim" => {
                return Err(
                    "'prim' replaces the render and goes alone (--aov prim); albedo, normal \
                     and depth are written beside it"
                        .into(),
                )
            }
            _ => return Err("expected depth, prim, or a list of albedo, normal and depth".into()),
        }
    }
    Ok(AovArg::Beside(set))
}

/// `--sampler` on the command line (mapped to [`SampleSequence`]).
#[derive(ValueEnum, Clone, Copy, Debug)]
enum SamplerArg {
    Independent,
    Sobol,
}

impl From<SamplerArg> for SampleSequence {
    fn from(a: SamplerArg) -> Self {
        match a {
            SamplerArg::Independent => SampleSequence::Independent,
            SamplerArg::Sobol => SampleSequence::Sobol,
        }
    }
}

/// `--light-sampling` on the command line.
#[derive(ValueEnum, Clone, Copy, Debug)]
enum LightSamplingArg {
    Auto,
    Fixed,
    Tree,
}

impl From<LightSamplingArg> for LightSampling {
    fn from(a: LightSamplingArg) -> Self {
        match a {
            LightSamplingArg::Auto => LightSampling::Auto,
            LightSamplingArg::Fixed => LightSampling::Fixed,
            LightSamplingArg::Tree => LightSampling::Tree,
        }
    }
}

/// `--texture-filter` on the command line.
#[derive(ValueEnum, Clone, Copy, Debug)]
enum TextureFilterArg {
    Cone,
    Bilinear,
}

impl From<TextureFilterArg> for TextureFilter {
    fn from(a: TextureFilterArg) -> Self {
        match a {
            TextureFilterArg::Cone => TextureFilter::Cone,
            TextureFilterArg::Bilinear => TextureFilter::Bilinear,
        }
    }
}

const TEXTURE_FILTER_HELP: &str = "how the path tracer filters image textures: cone (each\n\
    camera ray carries a ray cone, widened at bounces by curvature and\n\
    roughness, that picks a mip level: trilinear lookups) or bilinear (the\n\
    full-resolution image). Default: the scene's ([integrator]\n\
    texture_filter), else cone; scenes without textures are unaffected";

const LIGHT_SAMPLING_HELP: &str = "how the path tracer picks a light for each light sample: tree\n\
    (from the shading point, by a tree over the lights' bounds, power and\n\
    normal cones: most samples go to the lights that can reach the point),\n\
    fixed (the same probability everywhere: uniform over emitters, then by\n\
    area), or auto (tree with 8 or more emitters, else fixed). Default: the\n\
    scene's ([integrator] light_sampling), else auto";

/// `--integrator` on the command line.
#[derive(ValueEnum, Clone, Copy, Debug)]
enum IntegratorArg {
    Path,
    Whitted,
    Sppm,
    Bdpt,
    Mlt,
}

impl IntegratorArg {
    fn kind(self) -> crate::scene::desc::IntegratorKind {
        use crate::scene::desc::IntegratorKind as K;
        match self {
            IntegratorArg::Path => K::Path,
            IntegratorArg::Whitted => K::Whitted,
            IntegratorArg::Sppm => K::Sppm,
            IntegratorArg::Bdpt => K::Bdpt,
            IntegratorArg::Mlt => K::Mlt,
        }
    }
}

const SAMPLER_HELP: &str = "which numbers the path tracer's and BDPT's samples draw: sobol\n\
    (Owen-scrambled Sobol pairs per pixel: pixel jitter, lens, light and BSDF\n\
    samples; BDPT: of both subpaths' vertices) or\n\
    independent (a hash per sample and dimension). Default: the scene's\n\
    ([integrator] sampler; a Mitsuba <sampler>), else sobol.\n\
    Either is the same image for any thread count, tile or --samples shard";

fn integrator_flags(
    t: &TransportArgs,
    passes: bool,
) -> crate::integrator::settings::IntegratorFlags {
    let mlt = &t.mlt;
    crate::integrator::settings::IntegratorFlags {
        kind: t.integrator.map(IntegratorArg::kind),
        passes,
        photons_per_pass: t.photons_per_pass,
        initial_radius: t.initial_radius,
        mlt_chains: mlt.mlt_chains,
        mlt_large_step: mlt.mlt_large_step,
        mlt_sigma: mlt.mlt_sigma,
        mlt_bootstrap: mlt.mlt_bootstrap,
    }
}

/// The light-transport flags `luch render` and `luch converge` share: sampler, light
/// selection, texture filter, integrator and its SPPM and MLT settings. (`--passes` differs:
/// one count for render, a list for converge.)
#[derive(Args, Debug, Clone, Default)]
struct TransportArgs {
    #[arg(long, value_name = "independent|sobol", allow_hyphen_values = true,
          hide_possible_values = true, help = SAMPLER_HELP)]
    sampler: Option<SamplerArg>,
    #[arg(long, value_name = "auto|tree|fixed", allow_hyphen_values = true,
          hide_possible_values = true, help = LIGHT_SAMPLING_HELP)]
    light_sampling: Option<LightSamplingArg>,
    #[arg(long, value_name = "cone|bilinear", allow_hyphen_values = true,
          hide_possible_values = true, help = TEXTURE_FILTER_HELP)]
    texture_filter: Option<TextureFilterArg>,
    #[arg(
        long,
        value_name = "path|whitted|sppm|bdpt|mlt",
        allow_hyphen_values = true,
        hide_possible_values = true,
        help = "the integrator (default: the scene's): path tracing, Whitted ray\n\
                tracing, stochastic progressive photon mapping (--spp N: N passes),\n\
                bidirectional path tracing or Metropolis light transport over it\n\
                (--spp N: N mutations per pixel on average)"
    )]
    integrator: Option<IntegratorArg>,
    /// sppm: photons per pass (default: one per image pixel)
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = photon_count)]
    photons_per_pass: Option<u64>,
    /// sppm: initial gather radius in scene units (default: 2 pixel footprints)
    #[arg(long, value_name = "R", allow_hyphen_values = true, value_parser = positive_f32)]
    initial_radius: Option<f32>,
    #[command(flatten)]
    mlt: MltArgs,
}

/// The MLT flags of `luch render` and `luch converge`.
#[derive(Args, Debug, Clone, Default)]
struct MltArgs {
    /// mlt: Markov chains, run as wavefront lanes (default: the scene's, else 1024)
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = mlt_chains)]
    mlt_chains: Option<u32>,
    /// mlt: probability of a large step, in [0, 1] (default: the scene's, else 0.3)
    #[arg(long, value_name = "P", allow_hyphen_values = true, value_parser = unit_f32)]
    mlt_large_step: Option<f32>,
    /// mlt: small-step standard deviation (default: the scene's, else 0.01)
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = positive_f32)]
    mlt_sigma: Option<f32>,
    /// mlt: bootstrap samples for the normalisation (default: the scene's, else 100000)
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = mlt_bootstrap)]
    mlt_bootstrap: Option<u32>,
}

fn mlt_chains(v: &str) -> Result<u32, String> {
    match not_a_flag(v)?.parse::<u32>() {
        Ok(n) if (1..=crate::integrator::mlt::MAX_CHAINS).contains(&n) => Ok(n),
        _ => Err(format!(
            "not an integer in 1..={}",
            crate::integrator::mlt::MAX_CHAINS
        )),
    }
}

fn mlt_bootstrap(v: &str) -> Result<u32, String> {
    match not_a_flag(v)?.parse::<u32>() {
        Ok(n) if (1..=crate::integrator::mlt::MAX_BOOTSTRAP).contains(&n) => Ok(n),
        _ => Err(format!(
            "not an integer in 1..={}",
            crate::integrator::mlt::MAX_BOOTSTRAP
        )),
    }
}

/// A number in [0, 1].
fn unit_f32(v: &str) -> Result<f32, String> {
    match not_a_flag(v)?.parse::<f32>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        _ => Err("not a number in [0, 1]".into()),
    }
}

/// `--passes` beside `--spp` (issue 17's spelling of SPPM's pass count; one camera sample per
/// pixel a pass, so the same number): either alone, or both equal.
fn passes_or_spp<T: PartialEq + std::fmt::Debug>(
    spp: Option<T>,
    passes: Option<T>,
) -> Result<Option<T>, String> {
    match (spp, passes) {
        (Some(a), Some(b)) if a != b => {
            Err("--spp and --passes disagree (for sppm they are the same count: give one)".into())
        }
        (a, b) => Ok(a.or(b)),
    }
}

/// `--tracer`: one of the ray-query engines.
fn tracer_kind(v: &str) -> Result<crate::accel::tracer::TracerKind, String> {
    crate::accel::tracer::TracerKind::parse(not_a_flag(v)?)
        .ok_or_else(|| "expected auto, bvh, bvh-watertight or soup".to_string())
}

/// `--photons-per-pass`: 1..=2^31.
fn photon_count(v: &str) -> Result<u64, String> {
    match not_a_flag(v)?.parse::<u64>() {
        Ok(n) if (1..=crate::integrator::sppm::MAX_PHOTONS).contains(&n) => Ok(n),
        _ => Err("not an integer in 1..=2147483648".into()),
    }
}

/// A positive finite number.
fn positive_f32(v: &str) -> Result<f32, String> {
    match not_a_flag(v)?.parse::<f32>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err("not a positive number".into()),
    }
}

/// `--offset` on the command line (mapped to [`SpawnOffset`]).
#[derive(ValueEnum, Clone, Copy, Debug)]
enum OffsetArg {
    ScaleAware,
    ErrorBound,
}

/// `--shade-order` on the command line (mapped to [`ShadeOrder`]).
#[derive(ValueEnum, Clone, Copy, Debug)]
enum ShadeOrderArg {
    Queue,
    Sorted,
}

impl From<ShadeOrderArg> for ShadeOrder {
    fn from(a: ShadeOrderArg) -> Self {
        match a {
            ShadeOrderArg::Queue => ShadeOrder::Queue,
            ShadeOrderArg::Sorted => ShadeOrder::Sorted,
        }
    }
}

impl From<OffsetArg> for SpawnOffset {
    fn from(a: OffsetArg) -> Self {
        match a {
            OffsetArg::ScaleAware => SpawnOffset::ScaleAware,
            OffsetArg::ErrorBound => SpawnOffset::ErrorBound,
        }
    }
}

// Every value-taking flag accepts values that start with '-' (`--threads -3` is a bad number,
// not an unknown flag `-3`); the parsers below refuse `--...`, so a forgotten value followed
// by the next flag is reported as such. Extra positionals are collected (hidden) so that a
// repeated one gets luch's message, which names the first.

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct RenderArgs {
    /// a scene file (scenes/cornell.toml, a Mitsuba scene.xml) or a built-in name (cornell)
    #[arg(value_name = "SCENE", required = true)]
    scene: Option<String>,
    #[arg(hide = true)]
    extra: Vec<String>,
    /// a parameter of a Mitsuba XML scene (its $NAME; overrides the file's <default>); repeat
    #[arg(short = 'D', long = "define", value_name = "NAME=VALUE", value_parser = define)]
    define: Vec<(String, String)>,
    /// samples per pixel (default: the scene's)
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = positive_u32)]
    spp: Option<u32>,
    #[arg(
        long,
        value_name = "A:B",
        allow_hyphen_values = true,
        value_parser = sample_range,
        conflicts_with = "shard",
        help = "render only samples A..B-1 of every pixel (a farm shard; --out P.lpart\n\
                writes the partial film that 'luch merge' adds up exactly)"
    )]
    samples: Option<(u32, u32)>,
    #[arg(
        long,
        value_name = "I/N",
        allow_hyphen_values = true,
        value_parser = shard,
        help = "render shard I (0-based) of N of the samples 0..spp: samples\n\
                floor(I*spp/N) .. floor((I+1)*spp/N)-1 (with --spp S, or the scene's)"
    )]
    shard: Option<(u32, u32)>,
    /// image width in pixels (default: the scene's; alone, the height keeps the aspect)
    #[arg(long, value_name = "W", allow_hyphen_values = true, value_parser = film_side)]
    width: Option<u32>,
    /// image height in pixels (default: the scene's; alone, the width keeps the aspect)
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = film_side)]
    height: Option<u32>,
    #[arg(
        long,
        value_name = "X,Y,W,H",
        allow_hyphen_values = true,
        value_parser = crop,
        help = "render only the W x H pixels from column X, row Y of the film (the\n\
                image is W x H; the camera still sees the whole film, and each pixel\n\
                is the uncropped render's exactly); 'full' drops the scene's crop.\n\
                Default: the scene's. It must lie inside the film, also after\n\
                --width/--height (which size the full film)"
    )]
    crop: Option<CropFlag>,
    /// longest path in bounces (default: the scene's; unlimited for cornell)
    #[arg(long, value_name = "D", allow_hyphen_values = true, value_parser = positive_u32)]
    max_depth: Option<u32>,
    /// random seed (default 0); same seed, same image, any thread count
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = natural_u64)]
    seed: Option<u64>,
    /// worker threads (default: all cores)
    #[arg(long, value_name = "N", env = "LUCH_THREADS", allow_hyphen_values = true,
          value_parser = thread_count)]
    threads: Option<usize>,
    /// output image, .png (sRGB 8-bit) or .exr (linear float), or a partial film .lpart
    /// (default render.png)
    #[arg(short, long, value_name = "FILE", allow_hyphen_values = true, value_parser = path)]
    out: Option<PathBuf>,
    /// write the image so far every SECONDS seconds
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true, value_parser = seconds)]
    progressive: Option<f64>,
    #[arg(
        long,
        value_name = "SECONDS",
        allow_hyphen_values = true,
        value_parser = seconds,
        help = "stop at the last pass boundary that fits in SECONDS (counted from the\n\
                start of the render, BVH build included) and write the image with the\n\
                samples done so far (exit 0; the stderr note and --stats give its spp)"
    )]
    time_limit: Option<f64>,
    /// also write the stats table as JSON
    #[arg(long, value_name = "FILE.json", allow_hyphen_values = true, value_parser = path)]
    stats: Option<PathBuf>,
    /// no progress bar and no stats table
    #[arg(short, long)]
    quiet: bool,
    #[arg(
        long,
        value_name = "depth|prim|albedo,normal,depth",
        allow_hyphen_values = true,
        value_parser = aov_arg,
        help = "instead of rendering, write a primary-hit image: one camera ray per\n\
                pixel centre (no jitter, lens centre) through the renderer's own camera\n\
                and intersect stages; depth = distance to the first hit (+inf on a\n\
                miss), prim = its primitive id (triangles in scene order, then analytic\n\
                shapes). --out FILE.exr (float, the value in R, G and B; a missed prim\n\
                is -1) or FILE.npy (H x W float32 depth or uint32 ids, miss 4294967295).\n\
                Takes --width/--height/--crop/--threads/--quiet; not --spp, --max-depth,\n\
                --seed, --progressive, --stats, --offset.\n\
                albedo,normal[,depth] (any of them, with another): render as usual and also\n\
                write, beside --out, OUT.albedo.exr and OUT.normal.exr for a denoiser\n\
                (OIDN): per pixel, the mean over its samples of the first non-specular\n\
                hit's albedo (in [0,1]) and world-space shading normal (in [-1,1]); 0\n\
                where nothing is hit; and OUT.depth.exr, the pixel centre's depth (as\n\
                --aov depth)"
    )]
    aov: Option<AovArg>,
    #[arg(
        long,
        value_name = "METHOD",
        allow_hyphen_values = true,
        hide_possible_values = true,
        help = "how secondary rays leave a surface: error-bound (default: past a\n\
                bound on the hit point's error, from barycentrics on triangles,\n\
                reprojected on spheres; other analytic shapes step scale-aware; no\n\
                self-hits) or scale-aware (Waechter & Binder's step from o + t*d:\n\
                3-11 % cheaper, but self-shadows where the hit point's error exceeds\n\
                the step); see docs/robustness.md"
    )]
    offset: Option<OffsetArg>,
    /// path tracer: shade each bounce's rays sorted by their hit's material kind first
    /// (sorted, the default; only in scenes with several kinds, one of them microfacet) or as
    /// they come (queue); the image is the same (docs/render-profile.md)
    #[arg(
        long,
        value_name = "queue|sorted",
        allow_hyphen_values = true,
        hide_possible_values = true
    )]
    shade_order: Option<ShadeOrderArg>,
    /// ray queries: auto (brute force for scenes of at most 64 triangles and 8 analytic
    /// shapes, else the BVH), bvh (Möller–Trumbore leaves), bvh-watertight, or soup
    #[arg(long, value_name = "ENGINE", allow_hyphen_values = true, value_parser = tracer_kind)]
    tracer: Option<crate::accel::tracer::TracerKind>,
    #[command(flatten)]
    transport: TransportArgs,
    /// sppm: camera and photon passes (the same as --spp N for sppm; refused for others)
    #[arg(long, value_name = "N", allow_hyphen_values = true, value_parser = positive_u32)]
    passes: Option<u32>,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct MergeArgs {
    /// partial films written by 'luch render --samples A:B --out P.lpart' (or by a merge)
    #[arg(value_name = "PART.lpart", required = true)]
    parts: Vec<PathBuf>,
    /// the merged image (.exr, .png) or partial film (.lpart, to merge again later)
    #[arg(short, long, value_name = "FILE", allow_hyphen_values = true, value_parser = path)]
    out: Option<PathBuf>,
    /// also write what was merged as JSON (parts, ranges, spp, gaps, seconds)
    #[arg(long, value_name = "FILE.json", allow_hyphen_values = true, value_parser = path)]
    stats: Option<PathBuf>,
    /// merge even when samples of 0..S are missing (the image holds the spp that is there)
    #[arg(long)]
    allow_gaps: bool,
    /// no summary line
    #[arg(short, long)]
    quiet: bool,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct TraceArgs {
    /// what to trace against: a mesh (.ply, .obj, builtin:NAME, or the mesh.npz that
    /// `bench --dump-rays` writes beside its batches: the same triangles and ids), or the
    /// triangles of a scene file (.toml, .xml; analytic shapes left out)
    #[arg(value_name = "MESH", required = true)]
    mesh: Option<String>,
    #[arg(hide = true)]
    extra: Vec<String>,
    /// float32 array (N, 8): ox oy oz dx dy dz tmin tmax
    #[arg(long, value_name = "RAYS.npy", allow_hyphen_values = true, value_parser = path)]
    rays: Option<PathBuf>,
    /// where to write the hits (t, prim, u, v; or occluded)
    #[arg(short, long, value_name = "HITS.npz", allow_hyphen_values = true, value_parser = path)]
    out: Option<PathBuf>,
    /// any-hit occlusion queries instead of closest hits
    #[arg(long)]
    occluded: bool,
    /// worker threads (default: all cores)
    #[arg(long, value_name = "N", env = "LUCH_THREADS", allow_hyphen_values = true,
          value_parser = thread_count)]
    threads: Option<usize>,
    /// traversal: auto (the renderer's), single, packet, stream (single rays, several interleaved) or group (rays walked 32 of one direction octant at a time)
    #[arg(long, value_name = "MODE", value_enum)]
    traversal: Option<TraversalArg>,
    /// ray/triangle test: watertight (the renderer's) or fast (Möller–Trumbore, as Embree's
    /// non-robust mode)
    #[arg(
        long = "test",
        value_name = "TEST",
        value_enum,
        default_value = "watertight"
    )]
    tri_test: TriTestArg,
    /// time this many traces and report the median (the hits are the last run's)
    #[arg(long, value_name = "N", default_value_t = 1,
          value_parser = clap::value_parser!(u32).range(1..=1000))]
    runs: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum TriTestArg {
    Watertight,
    Fast,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum TraversalArg {
    Auto,
    Single,
    Packet,
    Stream,
    Group,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct BenchArgs {
    /// the mesh or scene to benchmark
    #[arg(value_name = "MESH", required = true)]
    mesh: Option<String>,
    #[arg(hide = true)]
    extra: Vec<String>,
    /// print the results as JSON instead of a table
    #[arg(long)]
    json: bool,
    /// worker threads (default: 1 and all cores)
    #[arg(long, value_name = "N", env = "LUCH_THREADS", allow_hyphen_values = true,
          value_parser = thread_count)]
    threads: Option<usize>,
    /// film width in pixels (default: 1024 for a mesh, the scene's own for a scene)
    #[arg(long, value_name = "W", allow_hyphen_values = true, value_parser = film_side)]
    width: Option<u32>,
    /// film height in pixels (one of the two alone keeps the aspect)
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = film_side)]
    height: Option<u32>,
    /// timed runs per figure; the median is reported
    #[arg(long, value_name = "N", default_value_t = 5, allow_hyphen_values = true,
          value_parser = positive_usize)]
    runs: usize,
    /// also write the benchmark's rays as .npy files into DIR
    #[arg(long, value_name = "DIR", allow_hyphen_values = true, value_parser = path)]
    dump_rays: Option<PathBuf>,
    /// compare with an earlier `luch bench --json` output; exit 1 on a regression
    #[arg(long, value_name = "PREV.json", allow_hyphen_values = true, value_parser = path)]
    baseline: Option<PathBuf>,
    /// percent below the baseline, beyond the runs' spread, that fails (default 10)
    #[arg(long, value_name = "PCT", allow_hyphen_values = true)]
    max_regression: Option<f64>,
}

#[derive(Args, Debug)]
#[command(allow_negative_numbers = true)]
struct ConvergeArgs {
    /// a scene file or a built-in name (cornell)
    #[arg(value_name = "SCENE", required = true)]
    scene: Option<String>,
    #[arg(hide = true)]
    extra: Vec<String>,
    #[arg(
        long,
        value_name = "REF",
        allow_hyphen_values = true,
        value_parser = path,
        help = "the reference image, linear float: .exr, or .pfm (float32, bottom row\n\
                first); the scene's size (make one with luch render --spp N --out ref.exr)"
    )]
    reference: Option<PathBuf>,
    /// sample counts to render, in order (default 1,2,4,...,64)
    #[arg(long, value_name = "1,2,4,...", allow_hyphen_values = true, value_parser = spp_list)]
    spp: Option<SppList>,
    #[arg(
        long,
        value_name = "SECONDS",
        allow_hyphen_values = true,
        value_parser = seconds,
        help = "render 1, 2, 4, ... spp (or the --spp list) while the predicted total\n\
                time stays within SECONDS"
    )]
    time_budget: Option<f64>,
    /// append one row per point to FILE (the columns of benches/peers/*.py)
    #[arg(long, value_name = "FILE", allow_hyphen_values = true, value_parser = path)]
    csv: Option<PathBuf>,
    /// write a log-log plot of RMSE and relMSE against wall time
    #[arg(long, value_name = "FILE.png", allow_hyphen_values = true, value_parser = path)]
    plot: Option<PathBuf>,
    /// also plot the rows of FILE (e.g. benches/peers/mitsuba.py --csv); repeatable
    #[arg(long, value_name = "FILE", allow_hyphen_values = true, value_parser = path)]
    peer_csv: Vec<PathBuf>,
    /// worker threads (default: all cores)
    #[arg(long, value_name = "N", env = "LUCH_THREADS", allow_hyphen_values = true,
          value_parser = thread_count)]
    threads: Option<usize>,
    /// random seed (default 0)
    #[arg(long, value_name = "S", allow_hyphen_values = true, value_parser = natural_u64)]
    seed: Option<u64>,
    /// image width in pixels (default: the scene's; alone, the height keeps the aspect); the
    /// reference must have the rendered size
    #[arg(long, value_name = "W", allow_hyphen_values = true, value_parser = film_side)]
    width: Option<u32>,
    /// image height in pixels (default: the scene's; alone, the width keeps the aspect)
    #[arg(long, value_name = "H", allow_hyphen_values = true, value_parser = film_side)]
    height: Option<u32>,
    #[command(flatten)]
    transport: TransportArgs,
    /// sppm: the pass counts to render (the same as --spp 1,2,4 for sppm; refused for others)
    #[arg(long, value_name = "1,2,4,...", allow_hyphen_values = true, value_parser = spp_list)]
    passes: Option<SppList>,
}

#[derive(Args, Debug)]
struct HelpArgs {
    /// the command whose flags to show
    #[arg(value_name = "COMMAND")]
    command: Option<String>,
}

/// `--spp 1,2,4` of converge. A newtype because clap reads a bare `Vec<u32>` field as a
/// repeated flag.
#[derive(Clone, Debug)]
struct SppList(Vec<u32>);

// The value parsers only decide; the message ("--flag expects WHAT, got ...") is built in
// `usage_error` from `expects`, so a value clap itself refuses reads the same.

/// A value that is really the next flag (`--rays --out h.npz`).
fn not_a_flag(v: &str) -> Result<&str, String> {
    if v.starts_with("--") {
        Err("a flag".into())
    } else {
        Ok(v)
    }
}

fn positive<T: std::str::FromStr + PartialOrd + From<u8>>(v: &str) -> Result<T, String> {
    match not_a_flag(v)?.parse::<T>() {
        Ok(n) if n >= T::from(1) => Ok(n),
        _ => Err("not a positive integer".into()),
    }
}

fn positive_u32(v: &str) -> Result<u32, String> {
    positive(v)
}

/// `NAME=VALUE` of `-D`.
fn define(v: &str) -> Result<(String, String), String> {
    match v.split_once('=') {
        Some((k, val))
            if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') =>
        {
            Ok((k.to_string(), val.to_string()))
        }
        _ => Err("expected NAME=VALUE (NAME: letters, digits, _)".into()),
    }
}

/// `X,Y,W,H` (offsets ≥ 0, sizes ≥ 1) or `full` of `--crop`.
fn crop(v: &str) -> Result<CropFlag, String> {
    let v = not_a_flag(v)?;
    if v == "full" {
        return Ok(CropFlag::Full);
    }
    let n: Vec<u32> = v
        .split(',')
        .map(|x| x.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| "not X,Y,W,H".to_string())?;
    match n[..] {
        [x, y, width, height] if width >= 1 && height >= 1 => Ok(CropFlag::Window(Crop {
            x,
            y,
            width,
            height,
        })),
        _ => Err("not X,Y,W,H".into()),
    }
}

fn positive_usize(v: &str) -> Result<usize, String> {
    positive(v)
}

/// An image side: 1..=65,536 (the scene file's limit; the total is capped too, see
/// `RenderSettings::validate`).
fn film_side(v: &str) -> Result<u32, String> {
    match positive::<u32>(v)? {
        n if n <= crate::integrator::settings::MAX_SIDE => Ok(n),
        _ => Err("too large".into()),
    }
}

/// `--threads`: 1..=1024 (`crate::integrator::MAX_THREADS`).
fn thread_count(v: &str) -> Result<usize, String> {
    match positive::<usize>(v)? {
        n if n <= crate::integrator::MAX_THREADS => Ok(n),
        _ => Err("too large".into()),
    }
}

/// `A:B` of `--samples`: 0 <= A < B.
fn sample_range(v: &str) -> Result<(u32, u32), String> {
    let v = not_a_flag(v)?;
    let (a, b) = v.split_once(':').ok_or("not A:B")?;
    let n = |x: &str| x.trim().parse::<u32>().map_err(|_| "not A:B".to_string());
    match (n(a)?, n(b)?) {
        (a, b) if a < b => Ok((a, b)),
        (a, b) => Err(format!(
            "the range {a}:{b} is empty (A must be less than B)"
        )),
    }
}

/// `I/N` of `--shard`: 0 <= I < N.
fn shard(v: &str) -> Result<(u32, u32), String> {
    let v = not_a_flag(v)?;
    let (i, n) = v.split_once('/').ok_or("not I/N")?;
    let p = |x: &str| x.trim().parse::<u32>().map_err(|_| "not I/N".to_string());
    match (p(i)?, p(n)?) {
        (i, n) if i < n => Ok((i, n)),
        (i, n) => Err(format!(
            "shard {i} of {n}: I counts from 0 and must be less than N"
        )),
    }
}

fn natural_u64(v: &str) -> Result<u64, String> {
    not_a_flag(v)?
        .parse()
        .map_err(|_| "not a non-negative integer".into())
}

fn seconds(v: &str) -> Result<f64, String> {
    match not_a_flag(v)?.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err("not a positive number".into()),
    }
}

fn path(v: &str) -> Result<PathBuf, String> {
    match not_a_flag(v)? {
        "" => Err("empty".into()),
        p => Ok(PathBuf::from(p)),
    }
}

fn spp_list(v: &str) -> Result<SppList, String> {
    crate::commands::converge::parse_spp_list(not_a_flag(v)?)
        .map(SppList)
        .ok_or_else(|| "not a list of positive integers".into())
}

/// What flag `flag` of subcommand `sub` expects, as the error messages say it.
fn expects(sub: &str, flag: &str) -> &'static str {
    match (sub, flag) {
        (_, "--spp" | "--passes") if sub == "converge" => "a list of positive integers (1,2,4)",
        (_, "--width" | "--height") => "an integer in 1..=65536",
        (_, "--threads") => "an integer in 1..=1024",
        (_, "--spp" | "--passes" | "--max-depth" | "--runs") => "a positive integer",
        (_, "--seed") => "a non-negative integer",
        (_, "--progressive" | "--time-budget" | "--time-limit") => "a positive number of seconds",
        ("render", "--out") => "an output image (.png or .exr) or partial film (.lpart)",
        ("merge", "--out") => "an output image (.png or .exr) or partial film (.lpart)",
        (_, "--samples") => "A:B, a sample range with 0 <= A < B",
        (_, "--shard") => "I/N, shard I of N with 0 <= I < N",
        ("trace", "--out") => "an output file (HITS.npz)",
        (_, "--stats") => "a JSON file (FILE.json)",
        (_, "--aov") => "'depth', 'prim', or a list of albedo and normal",
        (_, "--crop") => {
            "X,Y,W,H (non-negative integers, W and H at least 1: the crop's column, row, \
             width and height) or 'full'"
        }
        (_, "--offset") => "scale-aware or error-bound",
        (_, "--shade-order") => "queue or sorted",
        (_, "--sampler") => "independent or sobol",
        (_, "--light-sampling") => "auto, tree or fixed",
        (_, "--integrator") => "path, whitted, sppm or bdpt",
        (_, "--photons-per-pass") => "an integer in 1..=2147483648",
        (_, "--initial-radius") => "a positive number (scene units)",
        (_, "--rays") => "a ray file (RAYS.npy)",
        (_, "--dump-rays") => "a directory (DIR)",
        (_, "--reference") => "a reference image (.exr or .pfm)",
        (_, "--csv" | "--peer-csv") => "a CSV file",
        (_, "--plot") => "a PNG file (FILE.png)",
        _ => "a value",
    }
}

/// The overview (`luch help`) or one command's help (`luch help trace`).
pub fn help_text(command: Option<&str>) -> String {
    let Some(name) = command.filter(|n| COMMANDS.contains(n)) else {
        return Cli::command().render_help().to_string();
    };
    // clap renders a subcommand's help with its parent's context only while parsing it.
    match Cli::command().try_get_matches_from(["luch", name, "--help"]) {
        Err(e) if e.kind() == ErrorKind::DisplayHelp => e.render().to_string(),
        _ => unreachable!("'luch {name} --help' displays help"),
    }
}

/// Convert the process arguments (after the program name) to strings, refusing non-UTF-8.
pub fn collect_args(
    args: impl IntoIterator<Item = std::ffi::OsString>,
) -> Result<Vec<String>, UsageError> {
    args.into_iter()
        .enumerate()
        .map(|(i, a)| {
            a.into_string().map_err(|a| {
                UsageError::new(
                    None,
                    format!("argument {} ({a:?}) is not valid UTF-8", i + 1),
                )
            })
        })
        .collect()
}

/// The subcommand `args` start with, if they start with one.
fn subcommand_of(args: &[String]) -> Option<&'static str> {
    let first = args.first()?;
    COMMANDS.iter().copied().find(|c| *c == first.as_str())
}

/// Parse the arguments after the program name.
pub fn parse(args: &[String]) -> Result<Command, UsageError> {
    let sub = subcommand_of(args);
    // `--help` anywhere after the command wins, so `luch trace --rays --help` still helps
    // (clap would take `--help` as the value of `--rays`).
    if let Some(name) = sub.filter(|&n| n != "help") {
        if args[1..].iter().any(|s| s == "--help" || s == "-h") {
            return Ok(Command::Help(Some(name)));
        }
    }
    let matches = Cli::command()
        .try_get_matches_from(std::iter::once("luch").chain(args.iter().map(String::as_str)));
    let cli = match matches.and_then(|m| Cli::from_arg_matches(&m)) {
        Ok(cli) => cli,
        Err(e) if e.kind() == ErrorKind::DisplayHelp => return Ok(Command::Help(sub)),
        Err(e) => return Err(usage_error(&e, sub, args)),
    };
    let err = |message: String| UsageError::new(sub, message);
    let single = |what: &str, first: Option<String>, extra: &[String]| match (first, extra) {
        (Some(first), [v, ..]) => Err(err(format!(
            "unexpected argument '{v}' ({what} is already '{first}')"
        ))),
        (Some(first), []) => Ok(first),
        (None, _) => Err(err(format!("missing {}", describe(what)))),
    };
    let cmd = match cli.command {
        _ if cli.version => Command::Version,
        None => return Err(err("missing command".into())),
        Some(Sub::Version) => Command::Version,
        Some(Sub::Help(h)) => match h.command {
            None => Command::Help(None),
            Some(name) => match COMMANDS.iter().find(|c| **c == name) {
                Some(c) => Command::Help(Some(*c)),
                None => return Err(err(format!("unknown command '{name}'"))),
            },
        },
        Some(Sub::Render(a)) => {
            let (aov, beside) = match a.aov {
                Some(AovArg::Primary(x)) => (Some(x), Default::default()),
                Some(AovArg::Beside(set)) => (None, set),
                None => (None, Default::default()),
            };
            if aov.is_some() {
                // One ray per pixel centre: sampling and path flags would be silently
                // meaningless.
                let unused = [
                    ("--spp", a.spp.is_some()),
                    ("--passes", a.passes.is_some()),
                    ("--samples", a.samples.is_some()),
                    ("--shard", a.shard.is_some()),
                    ("--max-depth", a.max_depth.is_some()),
                    ("--seed", a.seed.is_some()),
                    ("--progressive", a.progressive.is_some()),
                    ("--time-limit", a.time_limit.is_some()),
                    ("--stats", a.stats.is_some()),
                    ("--offset", a.offset.is_some()),
                    ("--shade-order", a.shade_order.is_some()),
                    ("--sampler", a.transport.sampler.is_some()),
                    ("--light-sampling", a.transport.light_sampling.is_some()),
                    ("--texture-filter", a.transport.texture_filter.is_some()),
                ];
                if let Some((f, _)) = unused.iter().find(|x| x.1) {
                    return Err(err(format!(
                        "{f} does not apply to --aov (one ray per pixel centre)"
                    )));
                }
                if a.out.is_none() {
                    return Err(err("--aov needs --out FILE.exr or FILE.npy".into()));
                }
            }
            Command::Render(RenderOptions {
                scene: single("SCENE", a.scene, &a.extra)?,
                define: a.define,
                spp: passes_or_spp(a.spp, a.passes).map_err(err)?,
                range: match (a.samples, a.shard) {
                    (Some((start, end)), _) => Some(SampleRange::Samples { start, end }),
                    (None, Some((index, count))) => Some(SampleRange::Shard { index, count }),
                    (None, None) => None,
                },
                width: a.width,
                height: a.height,
                crop: a.crop,
                max_depth: a.max_depth,
                seed: a.seed.unwrap_or(0),
                threads: a.threads,
                out: a.out.unwrap_or_else(|| PathBuf::from("render.png")),
                progressive: a.progressive,
                time_limit: a.time_limit,
                stats: a.stats,
                quiet: a.quiet,
                aov,
                aov_beside: beside,
                offset: a.offset.map(SpawnOffset::from).unwrap_or_default(),
                shade_order: a.shade_order.map(ShadeOrder::from),
                tracer: a.tracer,
                sampler: a.transport.sampler.map(SampleSequence::from),
                light_sampling: a.transport.light_sampling.map(LightSampling::from),
                texture_filter: a.transport.texture_filter.map(TextureFilter::from),
                integrator: integrator_flags(&a.transport, a.passes.is_some()),
            })
        }
        Some(Sub::Trace(a)) => Command::Trace(TraceOptions {
            mesh: single("MESH", a.mesh, &a.extra)?,
            rays: a
                .rays
                .ok_or_else(|| err("missing --rays RAYS.npy".into()))?,
            out: a.out.ok_or_else(|| err("missing --out HITS.npz".into()))?,
            occluded: a.occluded,
            threads: a.threads,
            traversal: match a.traversal.unwrap_or(TraversalArg::Auto) {
                TraversalArg::Auto => crate::accel::Traversal::Auto,
                TraversalArg::Single => crate::accel::Traversal::Single,
                TraversalArg::Packet => crate::accel::Traversal::Packet,
                TraversalArg::Stream => crate::accel::Traversal::Stream,
                TraversalArg::Group => crate::accel::Traversal::Group,
            },
            tri_test: match a.tri_test {
                TriTestArg::Watertight => crate::accel::TriTest::Watertight,
                TriTestArg::Fast => crate::accel::TriTest::Fast,
            },
            runs: a.runs,
        }),
        Some(Sub::Bench(a)) => {
            if a.max_regression.is_some() && a.baseline.is_none() {
                return Err(err("--max-regression needs --baseline PREV.json".into()));
            }
            Command::Bench(BenchOptions {
                mesh: single("MESH", a.mesh, &a.extra)?,
                json: a.json,
                threads: a.threads,
                width: a.width,
                height: a.height,
                runs: a.runs,
                dump_rays: a.dump_rays,
                baseline: a.baseline,
                max_regression: a
                    .max_regression
                    .unwrap_or(crate::commands::bench::DEFAULT_MAX_REGRESSION),
            })
        }
        Some(Sub::Merge(a)) => Command::Merge(MergeOptions {
            parts: a.parts,
            out: a
                .out
                .ok_or_else(|| err("missing --out IMAGE.exr|IMAGE.png|MERGED.lpart".into()))?,
            stats: a.stats,
            allow_gaps: a.allow_gaps,
            quiet: a.quiet,
        }),
        Some(Sub::Converge(a)) => Command::Converge(ConvergeOptions {
            scene: single("SCENE", a.scene, &a.extra)?,
            reference: a
                .reference
                .ok_or_else(|| err("missing --reference REF.exr".into()))?,
            spp: passes_or_spp(a.spp.map(|l| l.0), a.passes.as_ref().map(|l| l.0.clone()))
                .map_err(err)?,
            time_budget: a.time_budget,
            csv: a.csv,
            plot: a.plot,
            peer_csv: a.peer_csv,
            threads: a.threads,
            seed: a.seed.unwrap_or(0),
            width: a.width,
            height: a.height,
            sampler: a.transport.sampler.map(SampleSequence::from),
            light_sampling: a.transport.light_sampling.map(LightSampling::from),
            texture_filter: a.transport.texture_filter.map(TextureFilter::from),
            integrator: integrator_flags(&a.transport, a.passes.is_some()),
        }),
    };
    Ok(cmd)
}

/// A positional's name with what it is, for "missing ..." messages.
fn describe(what: &str) -> &'static str {
    match what {
        "MESH" => "MESH (the mesh or scene file)",
        w if w.starts_with("PART") => "PART.lpart (one or more partial films to merge)",
        _ => "SCENE (a scene file or built-in name)",
    }
}

/// clap's refusal of the command line `args` as luch's one-line [`UsageError`]; `sub` is the
/// subcommand the arguments start with.
fn usage_error(e: &clap::Error, sub: Option<&'static str>, args: &[String]) -> UsageError {
    let context = |kind| match e.get(kind) {
        Some(ContextValue::String(s)) => Some(s.clone()),
        Some(ContextValue::Strings(v)) => v.first().cloned(),
        _ => None,
    };
    // clap names an argument as `--rays <RAYS.npy>`: keep the flag.
    let flag = context(ContextKind::InvalidArg)
        .map(|a| a.split([' ', '=']).next().unwrap_or_default().to_string())
        .unwrap_or_default();
    let did_you_mean = |kind| {
        context(kind)
            .map(|s| format!(" (did you mean '{s}'?)"))
            .unwrap_or_default()
    };
    let message = match e.kind() {
        ErrorKind::InvalidSubcommand => format!(
            "unknown command '{}'{}",
            context(ContextKind::InvalidSubcommand).unwrap_or_default(),
            did_you_mean(ContextKind::SuggestedSubcommand)
        ),
        ErrorKind::UnknownArgument if sub.is_none() && flag.starts_with('-') => {
            format!("unknown option '{flag}' (expected a command first)")
        }
        ErrorKind::UnknownArgument if flag.starts_with('-') => format!(
            "unknown flag '{flag}'{}",
            did_you_mean(ContextKind::SuggestedArg)
        ),
        ErrorKind::UnknownArgument => format!("unexpected argument '{flag}'"),
        ErrorKind::InvalidValue | ErrorKind::ValueValidation => {
            let what = expects(sub.unwrap_or_default(), &flag);
            let given = |a: &String| a == &flag || a.starts_with(&format!("{flag}="));
            let flag = if flag == "--threads" && !args.iter().any(given) {
                // The value came from the environment.
                format!("LUCH_THREADS (the default of {flag})")
            } else {
                flag.clone()
            };
            let inline_empty = args.iter().any(|a| *a == format!("{flag}="));
            match context(ContextKind::InvalidValue) {
                // clap's "no value" (the flag came last), unless it was `--flag=`.
                Some(v) if v.is_empty() && e.kind() == ErrorKind::InvalidValue && !inline_empty => {
                    format!("{flag} expects {what}, got nothing")
                }
                Some(v) if v.starts_with("--") => {
                    format!("{flag} expects {what}, got the flag '{v}'")
                }
                Some(v) => format!("{flag} expects {what}, got '{v}'"),
                None => format!("{flag} expects {what}, got nothing"),
            }
        }
        // The positional (SCENE, MESH): clap names it `<MESH>`.
        ErrorKind::MissingRequiredArgument => format!(
            "missing {}",
            describe(flag.trim_matches(|c| c == '<' || c == '>'))
        ),
        ErrorKind::TooManyValues => format!(
            "{flag} takes no value, got '{}'",
            context(ContextKind::InvalidValue).unwrap_or_default()
        ),
        ErrorKind::ArgumentConflict
            if context(ContextKind::PriorArg) == context(ContextKind::InvalidArg) =>
        {
            format!("{flag} given twice")
        }
        // Not expected from luch's definition; clap's own first line, without its prefix.
        _ => {
            let text = e.render().to_string();
            let line = text.lines().next().unwrap_or_default();
            line.strip_prefix("error: ").unwrap_or(line).to_string()
        }
    };
    UsageError::new(sub, message)
}

/// Run a parsed command; Ok gives the process's exit status (0, or 130/143 for a render that
/// SIGINT/SIGTERM stopped early and that wrote its image so far). Output that cannot be
/// written (a closed pipe) is ignored.
pub fn run(cmd: Command) -> crate::Result<u8> {
    match cmd {
        Command::Render(o) => crate::commands::render::run(&o),
        Command::Trace(o) => crate::commands::trace::run(&o).map(|()| 0),
        Command::Bench(o) => crate::commands::bench::run(&o).map(|()| 0),
        Command::Converge(o) => crate::commands::converge::run(&o).map(|()| 0),
        Command::Merge(o) => crate::commands::merge::run(&o).map(|()| 0),
        Command::Version => {
            let _ = writeln!(
                std::io::stdout(),
                "luch {} ({})",
                env!("CARGO_PKG_VERSION"),
                crate::cpu::describe()
            );
            Ok(0)
        }
        Command::Help(topic) => {
            let _ = write!(std::io::stdout(), "{}", help_text(topic));
            Ok(0)
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_clap_definition_is_consistent() {
        use clap::CommandFactory;
        super::Cli::command().debug_assert();
    }
}
