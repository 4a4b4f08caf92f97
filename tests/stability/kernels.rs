//! luch's numerical-stability suite, kernel part (a test of the `luch-kernels` crate, so it
//! builds without the renderer): the hard cases of issue 7 with their exact expected results.
//! The BVH and renderer cases are in `main.rs` (a test of the `luch` crate). Every case prints
//! its measured figures (`cargo test ... -- --nocapture`); docs/robustness.md tabulates them.
//!
//! Run: `cargo test --profile test -p luch-kernels --test stability -- --nocapture`

mod analytic;
mod common;
mod degenerate;
mod dielectric;
mod grazing;
mod quadric;
mod slab;
mod sliver;
mod watertight;
