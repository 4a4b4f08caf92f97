//! The Mitsuba scene format (XML, versions 0.5/0.6 and 3.x): `load_scene_file` → a
//! [`SceneFile`]. docs/mitsuba-import.md lists what is supported and what is refused.

pub mod build;
pub mod props;
pub mod spectrum;
pub mod xml;

use crate::scene::desc::SceneFile;
use crate::Result;
use std::path::Path;

/// Load a Mitsuba XML scene; `params` are `$name` values given on the command line (they
/// override the file's `<default>`s).
pub fn load_scene_file(path: &Path, params: &[(String, String)]) -> Result<SceneFile> {
    let doc = xml::load(path, params)?;
    let base = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    build::build(&doc, &path.to_string_lossy(), base)
}

/// Parse Mitsuba XML text (`name` for messages, relative paths against `base_dir`).
pub fn parse_scene_file(name: &str, text: &str, base_dir: &Path) -> Result<SceneFile> {
    let doc = xml::parse(name, text, base_dir, &[])?;
    build::build(&doc, name, base_dir)
}
