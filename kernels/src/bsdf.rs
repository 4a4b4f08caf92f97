//! BSDF sampling and evaluation kernels. Being written.
