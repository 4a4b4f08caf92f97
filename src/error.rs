//! The error every command returns: one line saying what was wrong and where.

use std::fmt;

#[derive(Debug, Clone, PartialEq)]
pub struct Error(pub String);

pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub fn new(msg: impl Into<String>) -> Self {
        Self(msg.into())
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Error {}

impl From<String> for Error {
    fn from(s: String) -> Self {
        Self(s)
    }
}

impl From<&str> for Error {
    fn from(s: &str) -> Self {
        Self(s.to_string())
    }
}

/// Longest run of non-blank characters a message shows whole (long enough for any sensible
/// path): longer ones (a 5 MB token a parser quotes back) are cut to their first and last
/// characters and their length.
pub const MAX_TOKEN_CHARS: usize = 400;

/// `msg` with every run of more than [`MAX_TOKEN_CHARS`] non-whitespace characters elided in
/// the middle (`abc…[5000000 characters]…xyz`), so an error never floods the terminal with the
/// input it complains about (issue 19 item 12). Whitespace and shorter runs are kept as they are.
pub fn elide_long_tokens(msg: &str) -> String {
    let mut out = String::with_capacity(msg.len().min(4096));
    let mut run: Vec<char> = Vec::new();
    let flush = |run: &mut Vec<char>, out: &mut String| {
        if run.len() > MAX_TOKEN_CHARS {
            out.extend(&run[..160]);
            out.push_str(&format!("…[{} characters]…", run.len()));
            out.extend(&run[run.len() - 40..]);
        } else {
            out.extend(run.iter());
        }
        run.clear();
    };
    for c in msg.chars() {
        if c.is_whitespace() {
            flush(&mut run, &mut out);
            out.push(c);
        } else {
            run.push(c);
        }
    }
    flush(&mut run, &mut out);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_tokens_are_elided_and_short_ones_kept() {
        let short = "f.toml:2:9: invalid value 'abc', expected a number";
        assert_eq!(elide_long_tokens(short), short);
        let tok = format!("A{}Z", "x".repeat(5_000_000));
        let m = elide_long_tokens(&format!("f.toml:2:9: invalid value {tok}\nnext line"));
        assert!(m.len() < 500, "{}", m.len());
        assert!(m.starts_with("f.toml:2:9: invalid value Axxx"), "{m}");
        assert!(
            m.contains("…[5000002 characters]…") && m.ends_with("xxZ\nnext line"),
            "{m}"
        );
        let edge = "y".repeat(MAX_TOKEN_CHARS);
        assert_eq!(elide_long_tokens(&edge), edge);
        let multi = format!("é{}", "€".repeat(MAX_TOKEN_CHARS));
        assert!(elide_long_tokens(&multi).contains("[401 characters]"));
    }
}
