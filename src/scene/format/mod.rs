//! Scene front ends: the TOML scene format and the mesh files (PLY, OBJ, Mitsuba `.serialized`).

pub mod obj;
pub mod ply;
pub mod serialized;
pub mod toml;
pub mod toml_reader;
