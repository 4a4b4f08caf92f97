//! Render the Cornell box through `commands::render::run` (for manual runs until the CLI
//! wires `luch render`): `cargo run --release --example render_cornell -- [SPP] [OUT] [THREADS] [auto|bvh|bvh-watertight|soup]`.

use luch::accel::tracer::{TracerKind, DEFAULT_TRACER};
use luch::commands::render::{run_with, RenderOptions};
use std::path::PathBuf;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let opts = RenderOptions {
        scene: concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml").to_string(),
        spp: args
            .first()
            .map(|s| s.parse().expect("SPP must be an integer")),
        width: None,
        height: None,
        max_depth: None,
        seed: 0,
        threads: args
            .get(2)
            .map(|s| s.parse().expect("THREADS must be an integer")),
        out: PathBuf::from(args.get(1).map_or("cornell.png", String::as_str)),
        progressive: None,
        stats: None,
        quiet: false,
        aov: None,
        offset: Default::default(),
    };
    let kind = args.get(3).map_or(DEFAULT_TRACER, |s| {
        TracerKind::parse(s).expect("tracer: auto, bvh, bvh-watertight or soup")
    });
    if let Err(e) = run_with(&opts, kind) {
        eprintln!("render_cornell: {e}");
        std::process::exit(1);
    }
}
