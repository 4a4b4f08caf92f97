//! Scene front ends: the TOML scene format and the mesh files (PLY, OBJ) it references.

pub mod obj;
pub mod ply;
pub mod toml;
pub mod toml_reader;
