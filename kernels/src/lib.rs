//! luch's kernels: pure functions over structure-of-arrays lanes.
//!
//! Rules of this crate: no allocation, no threads, no scene types. Each kernel takes an active
//! mask where it works on LANES rays, leaves inactive lanes untouched, and has a scalar twin in
//! [`reference`](mod@reference) (f64 where precision is the point) that the tests compare it against.
//! Only [`simd`] names `wide`.

pub mod bsdf;
pub mod emitters;
pub mod envmap;
pub mod lanes;
pub mod microfacet;
pub mod offset;
pub mod plastic;
pub mod quadric;
pub mod reference;
pub mod rng;
pub mod sampling;
pub mod sdf;
pub mod shape_planar;
pub mod shape_quadric;
pub mod simd;
pub mod slab;
pub mod sobol;
pub mod texture;
pub mod triangle;
pub mod watertight;
