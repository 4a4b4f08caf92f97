//! Helpers shared by the renderer's integration tests.
pub mod scene_builders;
