//! Scalar twin. Being written.
