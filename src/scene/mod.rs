//! Scene input: triangle meshes from PLY and OBJ files or built-in procedural meshes, validated
//! before anything is built from them.

pub mod mesh;
pub mod obj;
pub mod ply;
pub mod procedural;

pub use mesh::{load_mesh, Mesh, MeshError, MeshStats};
