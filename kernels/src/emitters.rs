//! Light and lens sampling kernels. Being written.
