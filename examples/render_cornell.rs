//! Render the Cornell box through the library facade (`luch::load_scene`, `luch::render`),
//! printing each pass and cancelling after a time budget (the render stops after that pass):
//! `cargo run --release --example render_cornell -- [SPP] [OUT] [THREADS] [auto|bvh|bvh-watertight|soup] [SECONDS]`.

use luch::accel::tracer::TracerKind;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

fn main() -> luch::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cornell.toml");
    let (scene, mut settings) = luch::load_scene(scene)?;
    if let Some(s) = args.first() {
        settings.spp = s.parse().expect("SPP must be an integer");
    }
    let out = args.get(1).map_or("cornell.png", String::as_str);
    settings.threads = args
        .get(2)
        .map(|s| s.parse().expect("THREADS must be an integer"));
    if let Some(s) = args.get(3) {
        settings.tracer = TracerKind::parse(s).expect("tracer: auto, bvh, bvh-watertight or soup");
    }
    // A time budget: the render stops after the pass in which it runs out.
    let budget: f64 = args.get(4).map_or(f64::INFINITY, |s| {
        s.parse().expect("SECONDS must be a number")
    });
    settings.pass_spp = Some((settings.spp / 16).max(1));
    let start = Instant::now();
    let cancel = AtomicBool::new(false);
    let mut pass_done = |film: &luch::film::Film, _: &luch::wavefront::wave::StageStats| {
        eprintln!("{:6.2} s: {} spp", start.elapsed().as_secs_f64(), film.spp);
        if start.elapsed().as_secs_f64() > budget {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let image = luch::render(
        &scene,
        &settings,
        Some(luch::Observer {
            tile_done: &|_, _| {},
            pass_done: &mut pass_done,
            cancel: Some(&cancel),
        }),
    )?;
    image.write(out)?;
    println!(
        "{}x{}, {} spp{} in {:.2} s on {} threads ({}): wrote {out}",
        image.width(),
        image.height(),
        image.spp(),
        if image.cancelled() {
            " (budget reached)"
        } else {
            ""
        },
        image.rendered.wall_seconds,
        image.rendered.threads,
        image.tracer
    );
    Ok(())
}
