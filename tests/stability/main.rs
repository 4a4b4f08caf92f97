//! luch's numerical-stability suite, renderer part (a test of the `luch` crate): the hard cases
//! of issue 7 that need the BVH (`luch::accel::Bvh`) or the renderer's secondary-ray offset
//! (`luch::kernels::offset::offset_ray_origin`), and case 9's image part (translation.rs:
//! whole scenes through `luch::integrator::aov`). The kernel cases are in `kernels.rs`.
//!
//! Run: `cargo test --profile test -p luch --test stability -- --nocapture`

mod bvh;
mod common;
mod offset;
mod translation;
