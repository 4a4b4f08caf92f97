//! The one home of the scene: its description (`desc`), its front ends (`format`: the TOML
//! scene format, PLY and OBJ meshes), the built-in scenes (`cornell`, `procedural` meshes), the
//! mesh validation (`mesh`) and the renderable world compiled from a description (`world`).

pub mod camera;
pub mod cornell;
pub mod desc;
pub mod format;
pub mod mesh;
pub mod procedural;
pub mod world;

pub use camera::Camera;
pub use mesh::{load_mesh, Mesh, MeshError, MeshStats};
pub use world::World;
