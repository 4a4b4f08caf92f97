//! The wavefront: SoA queues and the stages that pass them along.

pub mod column;
pub mod queue;
