//! `luch merge PART... --out IMAGE.exr|IMAGE.png|MERGED.lpart`: add up the partial films of a
//! farm render (`luch render --samples A:B --out P.lpart`). Parts are read and added one at a
//! time ([`Merger`]), so memory stays at two films whatever the number of parts. The sums are
//! integers: the result does not depend on the order of the parts or on how they were grouped
//! into earlier merges, and parts covering samples 0..S give the bytes of `luch render --spp S`.
//! A merged `.lpart` may leave samples out (it is one branch of a tree of merges, or a farm
//! render to be continued); an image must hold them all, unless `--allow-gaps`.

use crate::film::part::{ranges_text, Merger};
use crate::film::write_image_meta;
use crate::{Error, Result};
use std::path::PathBuf;
use std::time::Instant;

/// Options of `luch merge` (parsed by the CLI).
#[derive(Clone, Debug)]
pub struct MergeOptions {
    pub parts: Vec<PathBuf>,
    pub out: PathBuf,
    pub stats: Option<PathBuf>,
    pub allow_gaps: bool,
    pub quiet: bool,
}

pub fn run(opts: &MergeOptions) -> Result<()> {
    let ext = opts
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if !matches!(ext.as_str(), "png" | "exr" | "lpart") {
        return Err(Error::new(format!(
            "{}: unknown output format '{ext}' (expected .exr, .png, or .lpart)",
            opts.out.display()
        )));
    }
    crate::io::output::check_writable(&opts.out, "merged output")?;
    if let Some(p) = &opts.stats {
        crate::io::output::check_writable(p, "stats")?;
    }
    // The same file twice is a duplicate, whatever the spelling of its path.
    let mut seen = std::collections::HashMap::new();
    for p in &opts.parts {
        if let Ok(c) = std::fs::canonicalize(p) {
            if let Some(first) = seen.insert(c, p) {
                return Err(Error::new(format!(
                    "{}: given twice (also as {}): every part may be merged once",
                    p.display(),
                    first.display()
                )));
            }
        }
    }
    let start = Instant::now();
    let mut merger = Merger::new();
    let mut bytes = 0u64;
    for p in &opts.parts {
        bytes += merger.add_file(p)?;
    }
    // A merged part may be partial (one branch of a tree of merges): only an image must hold
    // every sample, unless --allow-gaps.
    let (merged, report) = merger.finish(opts.allow_gaps || ext == "lpart")?;
    let h = &merged.header;
    if ext == "lpart" {
        merged.write(&opts.out)?;
    } else {
        let meta = h.image_meta();
        write_image_meta(&opts.out, h.width, h.height, &merged.mean(), Some(&meta))?;
    }
    let seconds = start.elapsed().as_secs_f64();
    if !report.gaps.is_empty() && ext != "lpart" {
        eprintln!(
            "luch: merge: --allow-gaps: samples {} of 0:{} are missing; {} holds {} spp",
            ranges_text(&report.gaps),
            report.total,
            opts.out.display(),
            h.spp()
        );
    }
    if !opts.quiet {
        println!(
            "merged {} parts of {} ({}x{}): samples {} = {} spp in {seconds:.3} s\nwrote {}",
            opts.parts.len(),
            h.scene,
            h.width,
            h.height,
            h.ranges_text(),
            h.spp(),
            opts.out.display()
        );
    }
    if let Some(p) = &opts.stats {
        let json = serde_json::json!({
            "scene": h.scene,
            "scene_hash": h.scene_hash,
            "settings_hash": h.settings_hash,
            "width": h.width,
            "height": h.height,
            "parts": opts.parts.len(),
            "bytes_read": bytes,
            "ranges": h.ranges,
            "spp": h.spp(),
            "total_spp": report.total,
            "gaps": report.gaps,
            "seconds": seconds,
        });
        let mut text = serde_json::to_string_pretty(&json).expect("plain values");
        text.push('\n');
        crate::io::output::write_atomic(p, "stats", text.as_bytes())?;
    }
    Ok(())
}
