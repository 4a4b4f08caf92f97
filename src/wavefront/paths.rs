//! Path state and the shadow queue, declared once with `soa!`.
//!
//! Paths are indexed by their slot in the wave (not compacted); rays carry the slot in
//! `RayQueue::path`, so only the ray queues are compacted between bounces.

use super::queue::RayQueue;
use crate::soa;

soa! {
    /// One camera sample in flight: throughput, radiance gathered so far, where it goes on the
    /// film, and what the MIS weight of the next emitter hit needs (the BSDF pdf, in solid
    /// angle, of the direction that left the previous vertex; 0 = not sampled by a BSDF, i.e.
    /// a camera ray, which gets full weight).
    pub struct PathState {
        pub tr: f32 = 0.0,
        pub tg: f32 = 0.0,
        pub tb: f32 = 0.0,
        pub lr: f32 = 0.0,
        pub lg: f32 = 0.0,
        pub lb: f32 = 0.0,
        pub pixel: u32 = u32::MAX,
        pub sample: u32 = 0,
        /// Vertices found so far (0 while the camera ray is in flight).
        pub depth: u32 = 0,
        pub last_pdf: f32 = 0.0,
    }
}

soa! {
    /// What an unoccluded shadow ray adds to its path's radiance (already MIS-weighted and
    /// multiplied by the throughput).
    pub struct ShadowPayload {
        pub cr: f32 = 0.0,
        pub cg: f32 = 0.0,
        pub cb: f32 = 0.0,
    }
}

/// Shadow rays (ray + payload, row i of both belongs together; `rays.path` is the path slot).
#[derive(Default, Debug)]
pub struct ShadowQueue {
    pub rays: RayQueue,
    pub payload: ShadowPayload,
}

impl ShadowQueue {
    pub fn len(&self) -> usize {
        self.rays.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rays.is_empty()
    }

    /// Set both parts to `n` rows (padding inert).
    pub fn resize(&mut self, n: usize) {
        self.rays.resize(n);
        self.payload.resize(n);
    }
}
