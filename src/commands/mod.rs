//! One module per `luch` subcommand; each takes its parsed options and returns `Result`.

pub mod bench;
pub mod converge;
pub mod merge;
pub mod render;
pub mod trace;
