//! The speed-against-error CSV: one row per render, written by `luch converge --csv` and by the
//! peer scripts (`benches/peers/mitsuba.py` writes the same [`COLUMNS`]), read back for plots.
//!
//! Files are appended to, so luch and its peers can collect their points in one file; a file
//! whose header is not [`COLUMNS`] is refused rather than mixed. Fields are RFC 4180: a field
//! holding a comma, a quote or a newline is quoted, quotes doubled. Numbers are written with
//! Rust's shortest round-trip formatting; `mrays_per_s` is empty for renderers that do not
//! count rays.

use crate::{Error, Result};
use std::path::Path;

/// The header, in order.
pub const COLUMNS: [&str; 16] = [
    "renderer",
    "variant",
    "scene",
    "width",
    "height",
    "spp",
    "threads",
    "seed",
    "seconds",
    "msamples_per_s",
    "mrays_per_s",
    "mse",
    "rmse",
    "relmse",
    "mae",
    "date",
];

/// One render's point: who rendered what, how long it took, and its error.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// `luch`, `mitsuba`, ...
    pub renderer: String,
    /// The renderer's build or mode (`path-16lanes-soup`, `llvm_ad_rgb`).
    pub variant: String,
    pub scene: String,
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub threads: usize,
    pub seed: u64,
    /// Wall-clock seconds of the render (scene loading and JIT warm-up excluded).
    pub seconds: f64,
    pub msamples_per_s: f64,
    /// None when the renderer does not count its rays.
    pub mrays_per_s: Option<f64>,
    pub mse: f64,
    pub rmse: f64,
    pub relmse: f64,
    pub mae: f64,
    /// UTC, ISO 8601 (`2025-01-31T12:00:00Z`).
    pub date: String,
}

impl Row {
    /// The name of the series this row belongs to in a plot: renderer and variant.
    pub fn series(&self) -> String {
        format!("{} {}", self.renderer, self.variant)
    }

    /// The row as one CSV line (no newline).
    pub fn record(&self) -> String {
        let fields = [
            quote(&self.renderer),
            quote(&self.variant),
            quote(&self.scene),
            self.width.to_string(),
            self.height.to_string(),
            self.spp.to_string(),
            self.threads.to_string(),
            self.seed.to_string(),
            self.seconds.to_string(),
            self.msamples_per_s.to_string(),
            self.mrays_per_s.map_or(String::new(), |v| v.to_string()),
            self.mse.to_string(),
            self.rmse.to_string(),
            self.relmse.to_string(),
            self.mae.to_string(),
            quote(&self.date),
        ];
        fields.join(",")
    }
}

fn quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// Append `rows` to the CSV at `path`, writing the header first if the file is new or empty.
pub fn append_rows(path: &Path, rows: &[Row]) -> Result<()> {
    let fail = |e: std::io::Error| Error::new(format!("{}: cannot write CSV: {e}", path.display()));
    let existing = match crate::io::input::read_input_text(path, crate::io::input::MAX_CSV_BYTES) {
        Ok(s) => s,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(fail(e)),
    };
    let mut text = existing.clone();
    if existing.trim().is_empty() {
        text.clear();
        text += &COLUMNS.join(",");
        text.push('\n');
    } else {
        let header = existing.lines().next().unwrap_or("").trim_end();
        if header != COLUMNS.join(",") {
            return Err(Error::new(format!(
                "{}:1: header '{header}' is not luch's ({}); refusing to mix formats",
                path.display(),
                COLUMNS.join(",")
            )));
        }
        if !existing.ends_with('\n') {
            text.push('\n');
        }
    }
    for r in rows {
        text += &r.record();
        text.push('\n');
    }
    // The old rows plus the new ones, replacing the file atomically (crate::io::output): a
    // reader never sees half a row, and a failed write leaves the old file.
    crate::io::output::write_atomic_io(path, text.as_bytes()).map_err(fail)
}

/// Read every row of a CSV with luch's columns (in any order; extra columns are ignored).
/// Errors name the file, the line and the column.
pub fn read_rows(path: &Path) -> Result<Vec<Row>> {
    let text = crate::io::input::read_input_text(path, crate::io::input::MAX_CSV_BYTES)
        .map_err(|e| Error::new(format!("{}: cannot read CSV: {e}", path.display())))?;
    parse_rows(&text).map_err(|e| Error::new(format!("{}:{e}", path.display())))
}

/// Parse CSV text (see [`read_rows`]); errors start with the line number.
pub fn parse_rows(text: &str) -> Result<Vec<Row>> {
    let records = split_records(text)?;
    let Some((_, header)) = records.first() else {
        return Err(Error::new("1: empty file (expected a header line)"));
    };
    let mut at = [0usize; COLUMNS.len()];
    for (k, name) in COLUMNS.iter().enumerate() {
        at[k] = header
            .iter()
            .position(|h| h.trim() == *name)
            .ok_or_else(|| {
                Error::new(format!(
                    "1: missing column '{name}' (expected the columns {})",
                    COLUMNS.join(",")
                ))
            })?;
    }
    let mut rows = Vec::new();
    for (line, fields) in &records[1..] {
        if fields.len() == 1 && fields[0].trim().is_empty() {
            continue;
        }
        let get = |k: usize| -> Result<&str> {
            fields.get(at[k]).map(|s| s.trim()).ok_or_else(|| {
                Error::new(format!(
                    "{line}: {} fields, missing column '{}'",
                    fields.len(),
                    COLUMNS[k]
                ))
            })
        };
        fn num<T: std::str::FromStr>(line: usize, name: &str, v: &str) -> Result<T> {
            v.parse().map_err(|_| {
                Error::new(format!(
                    "{line}: column '{name}': expected a number, got '{v}'"
                ))
            })
        }
        let n = |k: usize| -> Result<f64> { num(*line, COLUMNS[k], get(k)?) };
        let mrays = match get(10)? {
            "" => None,
            v => Some(num(*line, COLUMNS[10], v)?),
        };
        rows.push(Row {
            renderer: get(0)?.to_string(),
            variant: get(1)?.to_string(),
            scene: get(2)?.to_string(),
            width: num(*line, COLUMNS[3], get(3)?)?,
            height: num(*line, COLUMNS[4], get(4)?)?,
            spp: num(*line, COLUMNS[5], get(5)?)?,
            threads: num(*line, COLUMNS[6], get(6)?)?,
            seed: num(*line, COLUMNS[7], get(7)?)?,
            seconds: n(8)?,
            msamples_per_s: n(9)?,
            mrays_per_s: mrays,
            mse: n(11)?,
            rmse: n(12)?,
            relmse: n(13)?,
            mae: n(14)?,
            date: get(15)?.to_string(),
        });
    }
    Ok(rows)
}

/// Split RFC 4180 text into records of fields, each with its (1-based) starting line.
fn split_records(text: &str) -> Result<Vec<(usize, Vec<String>)>> {
    let mut records = Vec::new();
    let (mut fields, mut field) = (Vec::new(), String::new());
    let (mut line, mut start_line) = (1usize, 1usize);
    let mut quoted = false;
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        match (quoted, c) {
            (true, '"') if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            (true, '"') => quoted = false,
            (true, c) => {
                if c == '\n' {
                    line += 1;
                }
                field.push(c)
            }
            (false, '"') if field.is_empty() => quoted = true,
            (false, ',') => fields.push(std::mem::take(&mut field)),
            (false, '\r') if chars.peek() == Some(&'\n') => {}
            (false, '\n') => {
                fields.push(std::mem::take(&mut field));
                records.push((start_line, std::mem::take(&mut fields)));
                line += 1;
                start_line = line;
            }
            (false, c) => field.push(c),
        }
    }
    if quoted {
        return Err(Error::new(format!(
            "{start_line}: a quoted field is not closed"
        )));
    }
    if !field.is_empty() || !fields.is_empty() {
        fields.push(field);
        records.push((start_line, fields));
    }
    Ok(records)
}

/// The current UTC time as ISO 8601 (`YYYY-MM-DDThh:mm:ssZ`), from the system clock.
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    iso8601(secs)
}

/// Seconds since 1970-01-01 UTC as ISO 8601. Days to a civil date by Hinnant's
/// `civil_from_days` (<http://howardhinnant.github.io/date_algorithms.html>).
pub fn iso8601(unix_seconds: u64) -> String {
    let days = (unix_seconds / 86_400) as i64;
    let sod = unix_seconds % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z",
        sod / 3600,
        sod / 60 % 60,
        sod % 60
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The two behaviours the `csv` crate would change (ARCHITECTURE.md, "Plumbing crates").
    #[test]
    fn errors_name_the_line_in_crlf_files_and_unclosed_quotes_are_refused() {
        let header = COLUMNS.join(",");
        let crlf = format!("{header}\r\nluch,x,s,1,1,1,1,0,fast,1,,1,1,1,1,d\r\n");
        let e = parse_rows(&crlf).unwrap_err();
        assert!(e.0.starts_with("2: column 'seconds'"), "{e}");
        let ok = crlf.replace("fast", "1.5");
        assert_eq!(parse_rows(&ok).unwrap()[0].seconds, 1.5);
        let e = parse_rows(&format!("{header}\n\"luch,x\n")).unwrap_err();
        assert_eq!(e.0, "2: a quoted field is not closed");
    }
}
