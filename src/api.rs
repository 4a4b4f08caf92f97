//! The library's front door: load a scene and its settings, then render (see the crate docs).

use crate::integrator::RenderSettings;
use crate::scene::format::toml::load_scene_file;
use crate::scene::CompiledScene;
use crate::Result;

/// Load `scene` (a TOML scene file, or the name of a built-in scene such as `cornell`) and
/// compile it: the scene the stages read, and the render settings its file asks for (the
/// defaults where it says nothing), ready to be overridden.
pub fn load_scene(scene: &str) -> Result<(CompiledScene, RenderSettings)> {
    let file = load_scene_file(scene)?;
    let settings = RenderSettings::from_file(&file.film, &file.integrator);
    settings.validate(&file.scene.source)?;
    Ok((CompiledScene::from_desc(&file.scene)?, settings))
}
