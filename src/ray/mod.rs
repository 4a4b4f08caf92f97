//! The leaf layer of ray, hit and queue types: the SoA column and its `soa!` macro, the ray and
//! hit queues. `accel`, `film`, the camera and the wavefront stages all import from here;
//! nothing here imports from any of them.

pub mod column;
pub mod queue;

pub use column::{padded, Column};
pub use queue::{HitQueue, RayQueue, NO_HIT};
