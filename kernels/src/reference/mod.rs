//! Scalar twins of the SIMD kernels, written for clarity and precision (f64 where precision is
//! the point), never for speed. Tests compare each kernel against its twin.

pub mod bsdf;
pub mod emitters;
pub mod envmap;
pub mod gather;
pub mod microfacet;
pub mod offset;
pub mod plastic;
pub mod quadric;
pub mod rng;
pub mod sampling;
pub mod sdf;
pub mod shape_planar;
pub mod shape_quadric;
pub mod slab;
pub mod sobol;
pub mod texture;
pub mod triangle;
