//! Helpers shared by the renderer's integration tests.
pub mod reference;
pub mod scene_builders;
