//! One module per `luch` subcommand; each takes its parsed options and returns `Result`.

pub mod bench;
pub mod trace;
pub mod render;
