//! The `luch` command line: a small hand-written parser (no dependency) and the dispatch to
//! `crate::commands`.
//!
//! Each subcommand is one row of [`COMMANDS`]: its name, a one-line summary, its usage text and
//! a parse function from its arguments to a [`Command`]. A new subcommand (`render`,
//! `converge`) is a new row, a new `Command` variant and its parse function; the flag scanner
//! ([`Args`]) and the error reporting are shared. Flags take their value as the next argument
//! or after `=` (`--threads 2`, `--threads=2`).

use crate::commands::bench::BenchOptions;
use crate::commands::converge::ConvergeOptions;
use crate::commands::render::RenderOptions;
use crate::commands::trace::TraceOptions;
use crate::wavefront::shade::SpawnOffset;
use std::fmt;
use std::io::Write;
use std::path::PathBuf;
use std::str::FromStr;

/// A parsed command line.
#[derive(Debug)]
pub enum Command {
    Render(RenderOptions),
    Trace(TraceOptions),
    Bench(BenchOptions),
    Converge(ConvergeOptions),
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
        match self.command.and_then(find) {
            Some(c) => format!(
                "usage: {} (run 'luch {} --help' for details)",
                c.usage, c.name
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

/// One subcommand of `luch`.
pub struct Subcommand {
    pub name: &'static str,
    pub summary: &'static str,
    /// The synopsis line (`luch trace MESH --rays RAYS.npy ...`).
    pub usage: &'static str,
    /// The flag list shown by `--help`.
    pub details: &'static str,
    parse: fn(&mut Args) -> Result<Command, UsageError>,
}

/// Every subcommand, in the order `luch help` lists them.
pub const COMMANDS: &[Subcommand] = &[
    Subcommand {
        name: "render",
        summary: "render a scene with the wavefront path tracer, write PNG or EXR",
        usage: "luch render SCENE [--spp N] [--width W --height H] [--max-depth D] [--seed S] \
                [--threads N] [--out FILE] [--progressive SECONDS] [--stats FILE.json] [--quiet] \
                [--aov depth|prim --out FILE.exr|FILE.npy] [--offset scale-aware|error-bound]",
        details:
            "  SCENE                 a scene file (scenes/cornell.toml) or a built-in name (cornell)
  --spp N               samples per pixel (default: the scene's)
  --width W, --height H image size in pixels (default: the scene's)
  --max-depth D         longest path in bounces (default: the scene's; unlimited for cornell)
  --seed S              random seed (default 0); same seed, same image, any thread count
  --threads N           worker threads (default: all cores)
  --out FILE            output image, .png (sRGB 8-bit) or .exr (linear float) (default render.png)
  --progressive SECONDS write the image so far every SECONDS seconds
  --stats FILE.json     also write the stats table as JSON
  --quiet               no progress bar and no stats table
  --aov depth|prim      instead of rendering, write a primary-hit image: one camera ray per
                        pixel centre (no jitter, lens centre) through the renderer's own camera
                        and intersect stages; depth = distance to the first hit (+inf on a
                        miss), prim = its primitive id (triangles in scene order, then analytic
                        shapes). --out FILE.exr (float, the value in R, G and B; a missed prim
                        is -1) or FILE.npy (H x W float32 depth or uint32 ids, miss 4294967295).
                        Takes --width/--height/--threads/--quiet; not --spp, --max-depth,
                        --seed, --progressive, --stats, --offset
  --offset METHOD       how secondary rays leave a surface: scale-aware (default: Waechter
                        & Binder's step from o + t*d) or error-bound (past a bound on the hit
                        point's error, from barycentrics on triangles, reprojected on
                        spheres; other analytic shapes step scale-aware; no self-hits, costs
                        3-11 %); see docs/robustness.md",
        parse: parse_render,
    },
    Subcommand {
        name: "trace",
        summary: "trace rays from a .npy file against a mesh, write hits to a .npz",
        usage: "luch trace MESH --rays RAYS.npy --out HITS.npz [--occluded] [--threads N]",
        details: "  MESH              the mesh or scene to trace against
  --rays RAYS.npy   float32 array (N, 8): ox oy oz dx dy dz tmin tmax
  --out HITS.npz    where to write the hits (t, prim, u, v; or occluded)
  --occluded        any-hit occlusion queries instead of closest hits
  --threads N       worker threads (default: all cores)",
        parse: parse_trace,
    },
    Subcommand {
        name: "bench",
        summary: "measure ray throughput (rays/s) on a mesh or scene",
        usage: "luch bench MESH [--json] [--threads N] [--width W --height H] [--runs N] \
                [--dump-rays DIR]",
        details: "  MESH              the mesh or scene to benchmark
  --json            print the results as JSON instead of a table
  --threads N       worker threads (default: 1 and all cores)
  --width W         image width in pixels (default 1024)
  --height H        image height in pixels (default 1024)
  --runs N          timed runs per figure; the median is reported (default 5)
  --dump-rays DIR   also write the benchmark's rays as .npy files into DIR",
        parse: parse_bench,
    },
    Subcommand {
        name: "converge",
        summary: "speed against error: render at increasing spp, compare with a reference",
        usage: "luch converge SCENE --reference REF.exr [--spp 1,2,4,...] [--time-budget SECONDS] \
                [--csv FILE] [--plot FILE.png] [--peer-csv FILE]... [--threads N] [--seed S]",
        details: "  SCENE                 a scene file or a built-in name (cornell)
  --reference REF       the reference image, linear float: .exr, or .pfm (float32, bottom row
                        first); the scene's size (make one with luch render --spp N --out ref.exr)
  --spp 1,2,4,...       sample counts to render, in order (default 1,2,4,...,64)
  --time-budget SECONDS render 1, 2, 4, ... spp (or the --spp list) while the predicted total
                        time stays within SECONDS
  --csv FILE            append one row per point to FILE (the columns of benches/peers/*.py)
  --plot FILE.png       write a log-log plot of RMSE and relMSE against wall time
  --peer-csv FILE       also plot the rows of FILE (e.g. benches/peers/mitsuba.py --csv); repeatable
  --threads N           worker threads (default: all cores)
  --seed S              random seed (default 0)
  Error metrics over all pixels and channels: RMSE, relMSE = mean((img-ref)^2/(ref^2+0.01)), MAE.",
        parse: parse_converge,
    },
    Subcommand {
        name: "version",
        summary: "print the version and the SIMD build (ISA, lanes)",
        usage: "luch version",
        details: "",
        parse: parse_version,
    },
    Subcommand {
        name: "help",
        summary: "show this overview, or a command's flags: luch help COMMAND",
        usage: "luch help [COMMAND]",
        details: "",
        parse: parse_help,
    },
];

fn find(name: &str) -> Option<&'static Subcommand> {
    COMMANDS.iter().find(|c| c.name == name)
}

/// The overview (`luch help`) or one command's help (`luch help trace`).
pub fn help_text(command: Option<&str>) -> String {
    match command.and_then(find) {
        Some(c) if c.details.is_empty() => format!("usage: {}\n\n{}\n", c.usage, c.summary),
        Some(c) => format!("usage: {}\n\n{}\n\n{}\n", c.usage, c.summary, c.details),
        None => {
            let mut s = format!(
                "luch {}: a data-oriented SIMD wavefront ray tracer\n\n\
                 usage: luch <command> [args]\n\ncommands:\n",
                env!("CARGO_PKG_VERSION")
            );
            for c in COMMANDS {
                s += &format!("  {:<9} {}\n", c.name, c.summary);
            }
            s += "\nrun 'luch <command> --help' for a command's flags\n";
            s
        }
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

/// Parse the arguments after the program name.
pub fn parse(args: &[String]) -> Result<Command, UsageError> {
    let Some(first) = args.first() else {
        return Err(UsageError::new(None, "missing command"));
    };
    let sub = match first.as_str() {
        "-h" | "--help" => return Ok(Command::Help(None)),
        "-V" | "--version" => return Ok(Command::Version),
        name => find(name).ok_or_else(|| {
            let msg = if name.starts_with('-') {
                format!("unknown option '{name}' (expected a command first)")
            } else {
                format!("unknown command '{name}'")
            };
            UsageError::new(None, msg)
        })?,
    };
    let mut a = Args {
        command: sub.name,
        items: &args[1..],
        pos: 0,
    };
    // `--help` anywhere after the command wins, so `luch trace --rays --help` still helps.
    if sub.name != "help" && a.items.iter().any(|s| s == "--help" || s == "-h") {
        return Ok(Command::Help(Some(sub.name)));
    }
    (sub.parse)(&mut a)
}

/// Run a parsed command. Output that cannot be written (a closed pipe) is ignored.
pub fn run(cmd: Command) -> crate::Result<()> {
    match cmd {
        Command::Render(o) => crate::commands::render::run(&o),
        Command::Trace(o) => crate::commands::trace::run(&o),
        Command::Bench(o) => crate::commands::bench::run(&o),
        Command::Converge(o) => crate::commands::converge::run(&o),
        Command::Version => {
            let _ = writeln!(
                std::io::stdout(),
                "luch {} ({})",
                env!("CARGO_PKG_VERSION"),
                crate::cpu::describe()
            );
            Ok(())
        }
        Command::Help(topic) => {
            let _ = write!(std::io::stdout(), "{}", help_text(topic));
            Ok(())
        }
    }
}

/// One argument as the scanner sees it.
enum Arg<'a> {
    /// `--name` with its `=value` part, if any.
    Flag(&'a str, Option<&'a str>),
    Positional(&'a str),
}

/// A cursor over one subcommand's arguments.
pub struct Args<'a> {
    command: &'static str,
    items: &'a [String],
    pos: usize,
}

impl<'a> Args<'a> {
    fn err(&self, message: impl Into<String>) -> UsageError {
        UsageError::new(Some(self.command), message)
    }

    fn next(&mut self) -> Option<Arg<'a>> {
        let s = self.items.get(self.pos)?.as_str();
        self.pos += 1;
        Some(match s.strip_prefix("--") {
            Some(body) if !body.is_empty() => match body.split_once('=') {
                Some((name, v)) => Arg::Flag(&s[..2 + name.len()], Some(v)),
                None => Arg::Flag(s, None),
            },
            _ if s.len() > 1 && s.starts_with('-') && !is_number(s) => Arg::Flag(s, None),
            _ => Arg::Positional(s),
        })
    }

    /// The value of `flag`: its `=value`, else the next argument unless that is a flag.
    fn value(
        &mut self,
        flag: &str,
        inline: Option<&'a str>,
        what: &str,
    ) -> Result<&'a str, UsageError> {
        if let Some(v) = inline {
            return Ok(v);
        }
        match self.items.get(self.pos) {
            Some(v) if !v.starts_with("--") => {
                self.pos += 1;
                Ok(v)
            }
            Some(v) => Err(self.err(format!("{flag} expects {what}, got the flag '{v}'"))),
            None => Err(self.err(format!("{flag} expects {what}, got nothing"))),
        }
    }

    /// A positive integer value of `flag`.
    fn positive<T: FromStr + PartialOrd + From<u8>>(
        &mut self,
        flag: &str,
        inline: Option<&'a str>,
    ) -> Result<T, UsageError> {
        const WHAT: &str = "a positive integer";
        let v = self.value(flag, inline, WHAT)?;
        match v.parse::<T>() {
            Ok(n) if n >= T::from(1) => Ok(n),
            _ => Err(self.err(format!("{flag} expects {WHAT}, got '{v}'"))),
        }
    }

    /// A non-negative integer value of `flag`.
    fn natural<T: FromStr>(
        &mut self,
        flag: &str,
        inline: Option<&'a str>,
    ) -> Result<T, UsageError> {
        const WHAT: &str = "a non-negative integer";
        let v = self.value(flag, inline, WHAT)?;
        v.parse::<T>()
            .map_err(|_| self.err(format!("{flag} expects {WHAT}, got '{v}'")))
    }

    /// A positive, finite number of seconds.
    fn seconds(&mut self, flag: &str, inline: Option<&'a str>) -> Result<f64, UsageError> {
        const WHAT: &str = "a positive number of seconds";
        let v = self.value(flag, inline, WHAT)?;
        match v.parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
            _ => Err(self.err(format!("{flag} expects {WHAT}, got '{v}'"))),
        }
    }

    /// A path value of `flag`.
    fn path(
        &mut self,
        flag: &str,
        inline: Option<&'a str>,
        what: &str,
    ) -> Result<PathBuf, UsageError> {
        let v = self.value(flag, inline, what)?;
        if v.is_empty() {
            return Err(self.err(format!("{flag} expects {what}, got ''")));
        }
        Ok(PathBuf::from(v))
    }

    fn unknown(&self, flag: &str) -> UsageError {
        self.err(format!("unknown flag '{flag}'"))
    }

    fn no_value(&self, flag: &str, inline: Option<&str>) -> Result<(), UsageError> {
        match inline {
            Some(v) => Err(self.err(format!("{flag} takes no value, got '{v}'"))),
            None => Ok(()),
        }
    }
}

/// `-1`, `-0.5`: values that start with '-' but are not flags.
fn is_number(s: &str) -> bool {
    s.parse::<f64>().is_ok()
}

/// Store `v` into `slot`, refusing a flag given twice.
fn once<T>(a: &Args, slot: &mut Option<T>, flag: &str, v: T) -> Result<(), UsageError> {
    if slot.is_some() {
        return Err(a.err(format!("{flag} given twice")));
    }
    *slot = Some(v);
    Ok(())
}

/// Store the single positional argument `what`.
fn positional(a: &Args, slot: &mut Option<String>, what: &str, v: &str) -> Result<(), UsageError> {
    match slot {
        Some(first) => Err(a.err(format!(
            "unexpected argument '{v}' ({what} is already '{first}')"
        ))),
        None => {
            *slot = Some(v.to_string());
            Ok(())
        }
    }
}

const MESH: &str = "MESH (the mesh or scene file)";

fn parse_render(a: &mut Args) -> Result<Command, UsageError> {
    let (mut scene, mut spp, mut width, mut height, mut depth) = (None, None, None, None, None);
    let (mut seed, mut threads, mut out, mut progressive, mut stats) =
        (None, None, None, None, None);
    let mut quiet = false;
    let mut offset = None;
    let mut aov = None;
    while let Some(arg) = a.next() {
        match arg {
            Arg::Positional(v) => positional(a, &mut scene, "SCENE", v)?,
            Arg::Flag(f @ "--aov", i) => {
                const WHAT: &str = "'depth' or 'prim'";
                let v = a.value(f, i, WHAT)?;
                let x = crate::integrator::aov::Aov::parse(v)
                    .ok_or_else(|| a.err(format!("{f} expects {WHAT}, got '{v}'")))?;
                once(a, &mut aov, f, x)?
            }
            Arg::Flag(f @ "--offset", i) => {
                const WHAT: &str = "scale-aware or error-bound";
                let v = a.value(f, i, WHAT)?;
                let m = SpawnOffset::parse(v)
                    .ok_or_else(|| a.err(format!("{f} expects {WHAT}, got '{v}'")))?;
                once(a, &mut offset, f, m)?
            }
            Arg::Flag(f @ "--spp", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut spp, f, v)?
            }
            Arg::Flag(f @ "--width", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut width, f, v)?
            }
            Arg::Flag(f @ "--height", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut height, f, v)?
            }
            Arg::Flag(f @ "--max-depth", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut depth, f, v)?
            }
            Arg::Flag(f @ "--seed", i) => {
                let v = a.natural(f, i)?;
                once(a, &mut seed, f, v)?
            }
            Arg::Flag(f @ "--threads", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut threads, f, v)?
            }
            Arg::Flag(f @ "--out", i) => {
                let v = a.path(f, i, "an output image (.png or .exr)")?;
                once(a, &mut out, f, v)?
            }
            Arg::Flag(f @ "--progressive", i) => {
                let v = a.seconds(f, i)?;
                once(a, &mut progressive, f, v)?
            }
            Arg::Flag(f @ "--stats", i) => {
                let v = a.path(f, i, "a JSON file (FILE.json)")?;
                once(a, &mut stats, f, v)?
            }
            Arg::Flag(f @ "--quiet", i) => {
                a.no_value(f, i)?;
                quiet = true;
            }
            Arg::Flag(f, _) => return Err(a.unknown(f)),
        }
    }
    if aov.is_some() {
        // One ray per pixel centre: sampling and path flags would be silently meaningless.
        let unused = [
            ("--spp", spp.is_some()),
            ("--max-depth", depth.is_some()),
            ("--seed", seed.is_some()),
            ("--progressive", progressive.is_some()),
            ("--stats", stats.is_some()),
            ("--offset", offset.is_some()),
        ];
        if let Some((f, _)) = unused.iter().find(|x| x.1) {
            return Err(a.err(format!(
                "{f} does not apply to --aov (one ray per pixel centre)"
            )));
        }
        if out.is_none() {
            return Err(a.err("--aov needs --out FILE.exr or FILE.npy"));
        }
    }
    Ok(Command::Render(RenderOptions {
        scene: scene.ok_or_else(|| a.err("missing SCENE (a scene file or built-in name)"))?,
        spp,
        width,
        height,
        max_depth: depth,
        seed: seed.unwrap_or(0),
        threads,
        out: out.unwrap_or_else(|| PathBuf::from("render.png")),
        progressive,
        stats,
        quiet,
        aov,
        offset: offset.unwrap_or_default(),
    }))
}

fn parse_trace(a: &mut Args) -> Result<Command, UsageError> {
    let (mut mesh, mut rays, mut out, mut threads) = (None, None, None, None);
    let mut occluded = false;
    while let Some(arg) = a.next() {
        match arg {
            Arg::Positional(v) => positional(a, &mut mesh, "MESH", v)?,
            Arg::Flag(f @ "--rays", i) => {
                let v = a.path(f, i, "a ray file (RAYS.npy)")?;
                once(a, &mut rays, f, v)?
            }
            Arg::Flag(f @ "--out", i) => {
                let v = a.path(f, i, "an output file (HITS.npz)")?;
                once(a, &mut out, f, v)?
            }
            Arg::Flag(f @ "--threads", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut threads, f, v)?
            }
            Arg::Flag(f @ "--occluded", i) => {
                a.no_value(f, i)?;
                occluded = true;
            }
            Arg::Flag(f, _) => return Err(a.unknown(f)),
        }
    }
    Ok(Command::Trace(TraceOptions {
        mesh: mesh.ok_or_else(|| a.err(format!("missing {MESH}")))?,
        rays: rays.ok_or_else(|| a.err("missing --rays RAYS.npy"))?,
        out: out.ok_or_else(|| a.err("missing --out HITS.npz"))?,
        occluded,
        threads,
    }))
}

fn parse_bench(a: &mut Args) -> Result<Command, UsageError> {
    let (mut mesh, mut threads, mut width, mut height, mut runs, mut dump) =
        (None, None, None, None, None, None);
    let mut json = false;
    while let Some(arg) = a.next() {
        match arg {
            Arg::Positional(v) => positional(a, &mut mesh, "MESH", v)?,
            Arg::Flag(f @ "--json", i) => {
                a.no_value(f, i)?;
                json = true;
            }
            Arg::Flag(f @ "--threads", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut threads, f, v)?
            }
            Arg::Flag(f @ "--width", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut width, f, v)?
            }
            Arg::Flag(f @ "--height", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut height, f, v)?
            }
            Arg::Flag(f @ "--runs", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut runs, f, v)?
            }
            Arg::Flag(f @ "--dump-rays", i) => {
                let v = a.path(f, i, "a directory (DIR)")?;
                once(a, &mut dump, f, v)?
            }
            Arg::Flag(f, _) => return Err(a.unknown(f)),
        }
    }
    Ok(Command::Bench(BenchOptions {
        mesh: mesh.ok_or_else(|| a.err(format!("missing {MESH}")))?,
        json,
        threads,
        width: width.unwrap_or(1024),
        height: height.unwrap_or(1024),
        runs: runs.unwrap_or(5),
        dump_rays: dump,
    }))
}

fn parse_converge(a: &mut Args) -> Result<Command, UsageError> {
    let (mut scene, mut reference, mut spp, mut budget, mut csv, mut plot) =
        (None, None, None, None, None, None);
    let (mut threads, mut seed) = (None, None);
    let mut peer_csv = Vec::new();
    while let Some(arg) = a.next() {
        match arg {
            Arg::Positional(v) => positional(a, &mut scene, "SCENE", v)?,
            Arg::Flag(f @ "--reference", i) => {
                let v = a.path(f, i, "a reference image (.exr or .pfm)")?;
                once(a, &mut reference, f, v)?
            }
            Arg::Flag(f @ "--spp", i) => {
                const WHAT: &str = "a list of positive integers (1,2,4)";
                let v = a.value(f, i, WHAT)?;
                let list = crate::commands::converge::parse_spp_list(v)
                    .ok_or_else(|| a.err(format!("{f} expects {WHAT}, got '{v}'")))?;
                once(a, &mut spp, f, list)?
            }
            Arg::Flag(f @ "--time-budget", i) => {
                let v = a.seconds(f, i)?;
                once(a, &mut budget, f, v)?
            }
            Arg::Flag(f @ "--csv", i) => {
                let v = a.path(f, i, "a CSV file")?;
                once(a, &mut csv, f, v)?
            }
            Arg::Flag(f @ "--plot", i) => {
                let v = a.path(f, i, "a PNG file (FILE.png)")?;
                once(a, &mut plot, f, v)?
            }
            Arg::Flag(f @ "--peer-csv", i) => peer_csv.push(a.path(f, i, "a CSV file")?),
            Arg::Flag(f @ "--threads", i) => {
                let v = a.positive(f, i)?;
                once(a, &mut threads, f, v)?
            }
            Arg::Flag(f @ "--seed", i) => {
                let v = a.natural(f, i)?;
                once(a, &mut seed, f, v)?
            }
            Arg::Flag(f, _) => return Err(a.unknown(f)),
        }
    }
    Ok(Command::Converge(ConvergeOptions {
        scene: scene.ok_or_else(|| a.err("missing SCENE (a scene file or built-in name)"))?,
        reference: reference.ok_or_else(|| a.err("missing --reference REF.exr"))?,
        spp,
        time_budget: budget,
        csv,
        plot,
        peer_csv,
        threads,
        seed: seed.unwrap_or(0),
    }))
}

fn parse_version(a: &mut Args) -> Result<Command, UsageError> {
    match a.next() {
        None => Ok(Command::Version),
        Some(Arg::Flag(f, _)) => Err(a.unknown(f)),
        Some(Arg::Positional(v)) => Err(a.err(format!("unexpected argument '{v}'"))),
    }
}

fn parse_help(a: &mut Args) -> Result<Command, UsageError> {
    let topic = match a.next() {
        None => return Ok(Command::Help(None)),
        Some(Arg::Positional(name)) => find(name)
            .map(|c| c.name)
            .ok_or_else(|| a.err(format!("unknown command '{name}'")))?,
        Some(Arg::Flag("--help" | "-h", None)) => return Ok(Command::Help(Some("help"))),
        Some(Arg::Flag(f, _)) => return Err(a.unknown(f)),
    };
    match a.next() {
        None => Ok(Command::Help(Some(topic))),
        Some(Arg::Flag(f, _)) => Err(a.unknown(f)),
        Some(Arg::Positional(v)) => Err(a.err(format!("unexpected argument '{v}'"))),
    }
}
