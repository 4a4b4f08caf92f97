//! `luch trace` (in progress)
