//! The renderable scene (`world`), the built-in scenes, and the minimal scene-file loader.

pub mod cornell;
pub mod desc;
pub mod scene_file;
pub mod toml;
pub mod world;

pub use world::World;
