//! Scene front ends: the TOML scene format, Mitsuba's XML scenes, and the mesh files (PLY,
//! OBJ, Mitsuba `.serialized`) they reference. `load_scene_file` picks the front end by
//! extension.

pub mod mitsuba;
pub mod obj;
pub mod ply;
pub mod serialized;
pub mod toml;
pub mod toml_reader;

use crate::scene::desc::SceneFile;
use crate::Result;
use std::path::Path;

/// Load a scene: a Mitsuba XML file (`.xml`), a TOML scene file, or a built-in scene's name.
pub fn load_scene_file(scene: &str) -> Result<SceneFile> {
    let p = Path::new(scene);
    let xml = p.extension().is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    if xml {
        mitsuba::load_scene_file(p, &[])
    } else {
        toml::load_scene_file(scene)
    }
}
