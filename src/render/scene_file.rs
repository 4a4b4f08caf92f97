//! A minimal scene-file loader: `key = value` lines (a TOML subset: integers, quoted strings,
//! `#` comments), naming a built-in scene and overriding its render settings:
//!
//! ```toml
//! builtin = "cornell"   # the only built-in so far
//! spp = 64
//! width = 512
//! height = 512
//! max_depth = -1        # -1 = unlimited (Mitsuba's convention)
//! rr_depth = 5
//! ```
//! Every error names the file, the line and the key, and says what was expected. The
//! scene-file issue replaces this with the full format.

use super::cornell;
use super::world::World;
use crate::{Error, Result};
use std::path::Path;

enum Value {
    Int(i64),
    Str(String),
}

fn parse_value(raw: &str) -> Option<Value> {
    let raw = raw.trim();
    if let Some(s) = raw.strip_prefix('"') {
        let s = s.strip_suffix('"')?;
        if s.contains('"') || s.contains('\\') {
            return None;
        }
        return Some(Value::Str(s.to_string()));
    }
    raw.replace('_', "").parse::<i64>().ok().map(Value::Int)
}

/// Strip a `#` comment that is not inside a string.
fn strip_comment(line: &str) -> &str {
    let mut in_str = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => in_str = !in_str,
            '#' if !in_str => return &line[..i],
            _ => {}
        }
    }
    line
}

/// Parse scene text (`name` is used in error messages).
pub fn parse_scene(name: &str, text: &str) -> Result<World> {
    let mut builtin: Option<(String, usize)> = None;
    let mut sets: Vec<(String, i64, usize)> = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = strip_comment(raw).trim();
        if line.is_empty() {
            continue;
        }
        let err = |msg: String| Error::new(format!("{name}:{line_no}: {msg}"));
        let (key, value) = line
            .split_once('=')
            .ok_or_else(|| err(format!("expected `key = value`, found `{line}`")))?;
        let key = key.trim();
        let value = parse_value(value).ok_or_else(|| {
            err(format!(
                "key '{key}': expected an integer or a \"quoted string\", found `{}`",
                value.trim()
            ))
        })?;
        match (key, value) {
            ("builtin", Value::Str(s)) => builtin = Some((s, line_no)),
            ("builtin", Value::Int(_)) => {
                return Err(err("key 'builtin': expected a quoted scene name".into()))
            }
            ("spp" | "width" | "height" | "max_depth" | "rr_depth", Value::Int(v)) => {
                if sets.iter().any(|(k, _, _)| k == key) {
                    return Err(err(format!("key '{key}' is set twice")));
                }
                sets.push((key.to_string(), v, line_no));
            }
            ("spp" | "width" | "height" | "max_depth" | "rr_depth", Value::Str(_)) => {
                return Err(err(format!("key '{key}': expected an integer")))
            }
            _ => {
                return Err(err(format!(
                "unknown key '{key}' (expected builtin, spp, width, height, max_depth, rr_depth)"
            )))
            }
        }
    }
    let (b, line_no) = builtin.ok_or_else(|| {
        Error::new(format!(
            "{name}: missing key 'builtin' (e.g. builtin = \"cornell\")"
        ))
    })?;
    let mut world = builtin_scene(&b).ok_or_else(|| {
        Error::new(format!(
            "{name}:{line_no}: key 'builtin': unknown scene '{b}' (expected \"cornell\")"
        ))
    })?;
    for (key, v, line_no) in sets {
        let err = |what: &str| {
            Error::new(format!(
                "{name}:{line_no}: key '{key}': expected {what}, found {v}"
            ))
        };
        let positive = |v: i64| u32::try_from(v).ok().filter(|&x| x > 0);
        match key.as_str() {
            "spp" => world.spp = positive(v).ok_or_else(|| err("a positive integer"))?,
            "width" => {
                world.width = positive(v)
                    .filter(|&x| x <= 65536)
                    .ok_or_else(|| err("1..=65536"))?
            }
            "height" => {
                world.height = positive(v)
                    .filter(|&x| x <= 65536)
                    .ok_or_else(|| err("1..=65536"))?
            }
            "max_depth" => {
                world.max_depth = match v {
                    -1 => None,
                    _ => Some(
                        positive(v).ok_or_else(|| err("-1 (unlimited) or a positive integer"))?,
                    ),
                }
            }
            "rr_depth" => {
                world.rr_depth = u32::try_from(v).map_err(|_| err("a non-negative integer"))?
            }
            _ => unreachable!("keys were checked above"),
        }
    }
    Ok(world)
}

/// A built-in scene by name.
pub fn builtin_scene(name: &str) -> Option<World> {
    match name {
        "cornell" => Some(cornell::world()),
        _ => None,
    }
}

/// Load `scene`: a scene file path, or the name of a built-in scene.
pub fn load_scene(scene: &str) -> Result<World> {
    let p = Path::new(scene);
    if !p.exists() {
        if let Some(w) = builtin_scene(scene) {
            return Ok(w);
        }
    }
    let text = std::fs::read_to_string(p)
        .map_err(|e| Error::new(format!("{scene}: cannot read scene file: {e}")))?;
    parse_scene(scene, &text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_apply_and_errors_name_line_and_key() {
        let w = parse_scene(
            "s.toml",
            "builtin = \"cornell\" # box\nspp = 8\nmax_depth = 3\n",
        )
        .unwrap();
        assert_eq!((w.spp, w.max_depth, w.width), (8, Some(3), 512));
        let w = parse_scene("s.toml", "builtin = \"cornell\"\nmax_depth = -1\n").unwrap();
        assert_eq!(w.max_depth, None);
        let e = parse_scene("s.toml", "builtin = \"cornell\"\n\nspp = \"x\"\n").unwrap_err();
        assert!(e.0.starts_with("s.toml:3: key 'spp'"), "{e}");
        let e = parse_scene("s.toml", "builtin = \"cornell\"\nfoo = 1\n").unwrap_err();
        assert!(e.0.starts_with("s.toml:2: unknown key 'foo'"), "{e}");
        let e = parse_scene("s.toml", "builtin = \"cornell\"\nwidth = 0\n").unwrap_err();
        assert!(e.0.starts_with("s.toml:2: key 'width'"), "{e}");
        let e = parse_scene("s.toml", "builtin = \"nope\"\n").unwrap_err();
        assert!(e.0.starts_with("s.toml:1: key 'builtin'"), "{e}");
        let e = parse_scene("s.toml", "spp = 4\n").unwrap_err();
        assert!(e.0.contains("missing key 'builtin'"), "{e}");
        let e = parse_scene("s.toml", "builtin \"cornell\"\n").unwrap_err();
        assert!(e.0.starts_with("s.toml:1: expected `key = value`"), "{e}");
    }
}
