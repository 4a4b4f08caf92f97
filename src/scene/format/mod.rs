//! Scene front ends: the TOML scene format, Mitsuba's XML scenes, and the mesh files (PLY,
//! OBJ, Mitsuba `.serialized`) they reference. `load_scene_file` picks the front end by
//! extension.

pub mod gltf;
pub mod mitsuba;
pub mod mtl;
pub mod npz_mesh;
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
    load_scene_file_with(scene, &[])
}

/// [`load_scene_file`] with `$name` parameters for a Mitsuba scene (`luch render -D
/// name=value`: they override the file's `<default>`s).
pub fn load_scene_file_with(scene: &str, params: &[(String, String)]) -> Result<SceneFile> {
    let p = Path::new(scene);
    let ext = p
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if ext.as_deref() == Some("xml") {
        // Only a regular file of sensible size (crate::io::input); the XML reader then reads
        // it (and its includes) itself.
        crate::io::input::check_input(p, crate::io::input::MAX_SCENE_BYTES)
            .map_err(|e| crate::Error::new(format!("{scene}: cannot read scene file: {e}")))?;
        mitsuba::load_scene_file(p, params)
    } else if let Some((k, _)) = params.first() {
        Err(crate::Error::new(format!(
            "{scene}: -D {k}=…: parameters apply to Mitsuba XML scenes only"
        )))
    } else if matches!(ext.as_deref(), Some("gltf" | "glb")) {
        gltf::load_scene_file(p)
    } else if let Some(what) = ext.as_deref().and_then(not_a_luch_scene) {
        Err(crate::Error::new(format!(
            "{scene}: {what}; {SCENE_FORMATS}"
        )))
    } else if ext.as_deref() == Some("toml") || !p.exists() {
        toml::load_scene_file(scene)
    } else {
        // Any other extension is read as TOML; if that fails, say so, since the file may be
        // another renderer's format rather than a broken luch scene.
        toml::load_scene_file(scene).map_err(|e| {
            crate::Error::new(format!(
                "{e}\n  (read as a luch TOML scene because of its extension; {SCENE_FORMATS})"
            ))
        })
    }
}

/// What `luch render` reads, for messages about files it does not.
pub const SCENE_FORMATS: &str = "luch reads luch TOML scenes (.toml), Mitsuba 3 XML (.xml), \
     glTF 2.0 (.gltf, .glb) and the built-in scene names";

/// Files by extension that are known not to be scenes luch reads: what they are.
fn not_a_luch_scene(ext: &str) -> Option<&'static str> {
    Some(match ext {
        "pbrt" => "a pbrt scene file, which luch does not read",
        "blend" => "a Blender file, which luch does not read (export glTF 2.0 from Blender)",
        "usd" | "usda" | "usdc" | "usdz" => "a USD file, which luch does not read (export glTF 2.0)",
        "fbx" | "dae" | "3ds" | "abc" => "a scene interchange format luch does not read (convert it to glTF 2.0)",
        "ply" | "obj" | "serialized" | "npz" => "a mesh, not a scene: reference it from a scene file (TOML `[[shapes]] type = \"mesh\"`, or a Mitsuba `<shape>`), or trace rays against it with `luch bench` / `luch trace`",
        "exr" | "png" | "jpg" | "jpeg" | "hdr" | "pfm" => "an image, not a scene",
        _ => return None,
    })
}

/// The triangles of a mesh file, or of every triangle shape of a scene file (`.xml`, `.toml`)
/// in world space, as one mesh, for the command that replays ray batches on triangles
/// (`luch trace`; `luch bench` loads its meshes here and benchmarks scenes whole, with their
/// analytic shapes). A scene's analytic shapes are not triangles: they are left out, and the
/// message on stderr says how many.
pub fn load_triangles(spec: &str) -> Result<crate::scene::Mesh> {
    let ext = Path::new(spec)
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    if !matches!(ext.as_deref(), Some("xml" | "toml")) {
        return Ok(crate::scene::load_mesh(spec)?);
    }
    let file = load_scene_file(spec)?;
    let (mut positions, mut triangles) = (Vec::new(), Vec::new());
    let mut analytic = 0;
    for s in &file.scene.shapes {
        match &s.geometry {
            crate::scene::desc::Geometry::Triangles {
                positions: p,
                triangles: t,
                ..
            } => {
                let base = positions.len() as u32;
                positions.extend_from_slice(p);
                triangles.extend(t.iter().map(|tri| tri.map(|i| i + base)));
            }
            _ => analytic += 1,
        }
    }
    if analytic > 0 {
        eprintln!("{spec}: {analytic} analytic shape(s) left out (only triangles are measured)");
    }
    let name = crate::scene::mesh::file_name(spec);
    Ok(crate::scene::Mesh::new(name, positions, None, triangles))
}
