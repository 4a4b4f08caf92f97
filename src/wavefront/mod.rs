//! The wavefront: SoA queues and the stages that pass them along.

pub mod extend;
pub mod generate;
pub mod intersect;
pub mod occlude;
pub mod paths;

pub mod shade;
pub mod sort;
pub mod wave;
