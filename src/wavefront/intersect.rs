//! Stage `intersect_closest`: the closest hit of every ray in a queue.
//!
//! The stage talks to geometry through [`Tracer`] (`crate::accel::tracer`), so the wave loop
//! does not care whether a BVH or a brute-force loop answers.

use crate::accel::tracer::Tracer;
use crate::ray::queue::{HitQueue, RayQueue};

/// The verb the wave loop calls.
pub fn intersect_closest(tracer: &dyn Tracer, rays: &RayQueue, hits: &mut HitQueue) {
    tracer.intersect_closest(rays, hits);
}
