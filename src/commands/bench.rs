//! `luch bench` (in progress)
