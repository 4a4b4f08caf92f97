//! `luch bench --baseline PREV.json [--max-regression PCT]`: compare this run's figures with
//! an earlier run's `luch bench --json` output, for a CI job that must catch a slowdown on a
//! noisy (2-core, shared) machine.
//!
//! A *figure* is one `batch/variant/threads` row; each run gives it a min, median and max of
//! Mrays/s over `--runs` timed repetitions. For a figure with current (c_min, c_med, c_max) and
//! baseline (b_min, b_med, b_max):
//! * ratio r = c_med / b_med (< 1: slower now);
//! * spread: the ratio interval [lo, hi] = [c_min / b_max, c_max / b_min], every ratio the two
//!   runs' repetitions allow (it holds r);
//! * the figure **regressed** when hi < 1 − PCT/100: even the current run's fastest repetition
//!   against the baseline's slowest is more than PCT % below the baseline. That is "more than
//!   PCT % below, beyond the spread": noise within either run's min–max cannot cause it, and a
//!   run compared with its own figures never regresses (hi = c_max / c_min ≥ 1).
//!
//! The price of that guarantee: a slowdown is only caught once it exceeds PCT plus the runs'
//! spread (a 20 % slowdown at PCT = 10 needs max/min below 1.25 × 0.9 = 1.125 within the runs);
//! more `--runs` do not narrow a min–max, a quieter machine does.
//!
//! Whether two runs are comparable at all:
//! * another mesh (name or triangle count), another SIMD build (ISA or LANES), or another
//!   primary batch size (film width × height) is an **error**: the figures time different work
//!   or a different program, and a ratio of them says nothing about a regression;
//! * another secondary batch size (the same film, but the renderer's bounce or shadow rays
//!   changed) or another machine (CPU model or core count) is a **warning**: the comparison is
//!   made and counts, but mixes the change of workload or hardware into the ratios;
//! * a figure present on one side only is listed and does not count.

use crate::{Error, Result};
use serde_json::Value;
use std::path::Path;

/// One figure of a run.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    pub batch: String,
    pub variant: String,
    pub threads: usize,
    pub rays: usize,
    /// Mrays/s over the runs.
    pub min: f64,
    pub median: f64,
    pub max: f64,
}

impl Figure {
    /// `batch/variant/threads`, the name the report and `LUCH_BENCH_ONLY` use.
    pub fn key(&self) -> String {
        format!("{}/{}/{}", self.batch, self.variant, self.threads)
    }
}

/// What a comparison needs of a run (its `--json` output).
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub mesh: String,
    pub triangles: usize,
    pub isa: String,
    pub lanes: usize,
    /// Absent in files written before machine and commit were recorded.
    pub cpu: Option<String>,
    pub cores: Option<usize>,
    pub commit: Option<String>,
    pub figures: Vec<Figure>,
}

/// One figure on both sides.
#[derive(Clone, Debug, PartialEq)]
pub struct Compared {
    pub key: String,
    pub current: f64,
    pub baseline: f64,
    /// c_med / b_med and its interval [c_min / b_max, c_max / b_min].
    pub ratio: f64,
    pub lo: f64,
    pub hi: f64,
    pub regressed: bool,
}

/// The comparison of a run with its baseline.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Comparison {
    pub figures: Vec<Compared>,
    pub only_in_baseline: Vec<String>,
    pub only_in_run: Vec<String>,
    pub warnings: Vec<String>,
}

impl Comparison {
    pub fn regressed(&self) -> Vec<&Compared> {
        self.figures.iter().filter(|c| c.regressed).collect()
    }

    /// The report, one line per figure, then the missing figures and the warnings.
    pub fn report(&self, max_regression: f64) -> String {
        let mut s = format!(
            "{:<28} {:>10} {:>10} {:>7}  {:<15}  (Mrays/s median; regressed: the ratio's whole interval below {:.3})\n",
            "figure",
            "now",
            "baseline",
            "ratio",
            "interval",
            1.0 - max_regression / 100.0
        );
        for c in &self.figures {
            s += &format!(
                "{:<28} {:>10.2} {:>10.2} {:>7.3}  {:<15}{}\n",
                c.key,
                c.current,
                c.baseline,
                c.ratio,
                format!("{:.3}–{:.3}", c.lo, c.hi),
                if c.regressed { "  REGRESSED" } else { "" }
            );
        }
        for k in &self.only_in_baseline {
            s += &format!("{k:<28} missing from this run (only in the baseline)\n");
        }
        for k in &self.only_in_run {
            s += &format!("{k:<28} missing from the baseline (only in this run)\n");
        }
        for w in &self.warnings {
            s += &format!("warning: {w}\n");
        }
        s
    }
}

/// `--max-regression` must be a percentage in [0, 100).
pub fn check_max_regression(pct: f64) -> Result<()> {
    if pct.is_finite() && (0.0..100.0).contains(&pct) {
        Ok(())
    } else {
        Err(Error::new(format!(
            "--max-regression expects a percentage in [0, 100), got {pct}"
        )))
    }
}

/// Compare `run` with `base` (see the module docs): Err when they are not comparable,
/// otherwise every figure of both with its verdict at `max_regression` percent.
pub fn compare(base: &RunSummary, run: &RunSummary, max_regression: f64) -> Result<Comparison> {
    let refuse = |what: &str, b: &dyn std::fmt::Display, r: &dyn std::fmt::Display| {
        Err(Error::new(format!(
            "the baseline is of another {what} ({b}; this run: {r}): its figures time other \
             work, not comparable"
        )))
    };
    if base.mesh != run.mesh || base.triangles != run.triangles {
        return refuse(
            "mesh",
            &format!("{}, {} triangles", base.mesh, base.triangles),
            &format!("{}, {} triangles", run.mesh, run.triangles),
        );
    }
    if base.isa != run.isa || base.lanes != run.lanes {
        return refuse(
            "SIMD build",
            &format!("{}, {} lanes", base.isa, base.lanes),
            &format!("{}, {} lanes", run.isa, run.lanes),
        );
    }
    let mut out = Comparison::default();
    let batch_rays =
        |s: &RunSummary, batch: &str| s.figures.iter().find(|f| f.batch == batch).map(|f| f.rays);
    let mut batches: Vec<&str> = run.figures.iter().map(|f| f.batch.as_str()).collect();
    batches.dedup();
    for b in batches {
        if let (Some(x), Some(y)) = (batch_rays(base, b), batch_rays(run, b)) {
            if x != y {
                if b == "primary" {
                    return refuse(
                        "film (primary batch)",
                        &format!("{x} rays"),
                        &format!("{y} rays"),
                    );
                }
                out.warnings.push(format!(
                    "the {b} batch has {y} rays, the baseline's {x}: the renderer's rays \
                     changed, so the ratios mix that change with the speed"
                ));
            }
        }
    }
    let machine = |s: &RunSummary| {
        (
            s.cpu.clone().unwrap_or_else(|| "unknown CPU".into()),
            s.cores
                .map_or_else(|| "unknown".to_string(), |c| c.to_string()),
        )
    };
    let (bm, rm) = (machine(base), machine(run));
    if bm != rm {
        out.warnings.push(format!(
            "the baseline ran on another machine ({}, {} cores; this run: {}, {} cores): \
             the ratios compare machines as well as builds",
            bm.0, bm.1, rm.0, rm.1
        ));
    }
    let floor = 1.0 - max_regression / 100.0;
    for f in &run.figures {
        let key = f.key();
        match base.figures.iter().find(|b| b.key() == key) {
            None => out.only_in_run.push(key),
            Some(b) => {
                let hi = f.max / b.min;
                out.figures.push(Compared {
                    current: f.median,
                    baseline: b.median,
                    ratio: f.median / b.median,
                    lo: f.min / b.max,
                    hi,
                    regressed: hi < floor,
                    key,
                });
            }
        }
    }
    for b in &base.figures {
        if !run.figures.iter().any(|f| f.key() == b.key()) {
            out.only_in_baseline.push(b.key());
        }
    }
    Ok(out)
}

/// Read a baseline file (`luch bench --json` output).
pub fn read(path: &Path) -> Result<RunSummary> {
    let name = path.display().to_string();
    let text = crate::io::input::read_input_text(path, 64 << 20)
        .map_err(|e| Error::new(format!("{name}: cannot read baseline: {e}")))?;
    parse(&name, &text)
}

/// Parse `luch bench --json` output; errors name `file` and the field (`results[3].mrays_min`).
pub fn parse(file: &str, text: &str) -> Result<RunSummary> {
    let v: Value = serde_json::from_str(text.trim()).map_err(|e| {
        Error::new(format!(
            "{file}: not a luch bench JSON file: {e} (write one with luch bench ... --json)"
        ))
    })?;
    let bad = |field: &str, want: &str| {
        Error::new(format!(
            "{file}: baseline field '{field}': expected {want} (a luch bench --json file)"
        ))
    };
    if !v.is_object() {
        return Err(bad("(top level)", "an object"));
    }
    let get = |obj: &Value, path: &str, key: &str| -> Result<Value> {
        obj.get(key)
            .cloned()
            .ok_or_else(|| bad(&format!("{path}{key}"), "a value, but it is missing"))
    };
    let string = |obj: &Value, path: &str, key: &str| -> Result<String> {
        get(obj, path, key)?
            .as_str()
            .map(str::to_string)
            .ok_or_else(|| bad(&format!("{path}{key}"), "a string"))
    };
    let count = |obj: &Value, path: &str, key: &str| -> Result<usize> {
        get(obj, path, key)?
            .as_u64()
            .and_then(|n| usize::try_from(n).ok())
            .ok_or_else(|| bad(&format!("{path}{key}"), "a non-negative integer"))
    };
    let rate = |obj: &Value, path: &str, key: &str| -> Result<f64> {
        get(obj, path, key)?
            .as_f64()
            .filter(|x| x.is_finite() && *x > 0.0)
            .ok_or_else(|| bad(&format!("{path}{key}"), "a positive number of Mrays/s"))
    };
    let results = get(&v, "", "results")?;
    let rows = results
        .as_array()
        .ok_or_else(|| bad("results", "an array"))?;
    let mut figures = Vec::with_capacity(rows.len());
    for (i, r) in rows.iter().enumerate() {
        let path = format!("results[{i}].");
        if !r.is_object() {
            return Err(bad(&format!("results[{i}]"), "an object"));
        }
        let f = Figure {
            batch: string(r, &path, "batch")?,
            variant: string(r, &path, "variant")?,
            threads: count(r, &path, "threads")?,
            rays: count(r, &path, "rays")?,
            min: rate(r, &path, "mrays_min")?,
            median: rate(r, &path, "mrays_median")?,
            max: rate(r, &path, "mrays_max")?,
        };
        if !(f.min <= f.median && f.median <= f.max) {
            return Err(bad(
                &format!("results[{i}]"),
                &format!(
                    "mrays_min <= mrays_median <= mrays_max, got {} {} {}",
                    f.min, f.median, f.max
                ),
            ));
        }
        if figures.iter().any(|g: &Figure| g.key() == f.key()) {
            return Err(bad(
                &format!("results[{i}]"),
                &format!("one row per figure, but {} is there twice", f.key()),
            ));
        }
        figures.push(f);
    }
    let machine = v.get("machine");
    Ok(RunSummary {
        mesh: string(&v, "", "mesh")?,
        triangles: count(&v, "", "triangles")?,
        isa: string(&v, "", "isa")?,
        lanes: count(&v, "", "lanes")?,
        cpu: match machine {
            Some(m) => Some(string(m, "machine.", "cpu")?),
            None => None,
        },
        cores: match machine {
            Some(m) => Some(count(m, "machine.", "cores")?),
            None => None,
        },
        commit: match v.get("commit") {
            Some(_) => Some(string(&v, "", "commit")?),
            None => None,
        },
        figures,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig(key: &str, rays: usize, min: f64, median: f64, max: f64) -> Figure {
        let mut p = key.split('/');
        Figure {
            batch: p.next().unwrap().into(),
            variant: p.next().unwrap().into(),
            threads: p.next().unwrap().parse().unwrap(),
            rays,
            min,
            median,
            max,
        }
    }

    fn run(figures: Vec<Figure>) -> RunSummary {
        RunSummary {
            mesh: "builtin:sphere".into(),
            triangles: 100,
            isa: "avx2".into(),
            lanes: 8,
            cpu: Some("cpu".into()),
            cores: Some(2),
            commit: Some("abc".into()),
            figures,
        }
    }

    #[test]
    fn the_interval_and_the_verdict_are_the_documented_ones() {
        let base = run(vec![fig("primary/single/1", 10, 8.0, 10.0, 12.5)]);
        let cur = run(vec![fig("primary/single/1", 10, 6.0, 7.0, 7.0)]);
        let c = compare(&base, &cur, 10.0).unwrap();
        let f = &c.figures[0];
        assert_eq!((f.ratio, f.lo, f.hi), (0.7, 6.0 / 12.5, 7.0 / 8.0));
        // hi = 0.875 < 0.9: regressed at 10 %, not at 12.5 % (0.875 is not below 0.875).
        assert!(f.regressed);
        assert!(!compare(&base, &cur, 12.5).unwrap().figures[0].regressed);
        assert!(compare(&base, &cur, 12.4).unwrap().figures[0].regressed);
    }
}
