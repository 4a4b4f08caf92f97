//! The one home of the scene: its description (`desc`: what a scene is, whatever file it came
//! from), its front ends (`format`: the TOML scene format, PLY and OBJ meshes), the one camera
//! (`camera`), the built-in scenes (`cornell`, `procedural` meshes), the mesh validation
//! (`mesh`), image textures (`image`: decoding and the per-scene cache) and the compile step (`compiled`: a description turned into the tables the stages
//! read). How to render is not here: that is `integrator::RenderSettings`.

pub mod camera;
pub mod compiled;
pub mod cornell;
pub mod desc;
pub mod envmap;
pub mod format;
pub mod image;
pub mod mesh;
pub mod procedural;
pub mod sdf;
pub mod shape_map;

pub use camera::Camera;
pub use compiled::CompiledScene;
pub use mesh::{load_mesh, Mesh, MeshError, MeshStats};
