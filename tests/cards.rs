//! The two business-card scenes against their original programs' output
//! (../shared/data/cards/; every test skips with a message when that data is absent).
//! - Heckbert's minray (scenes/heckbert.toml): deterministic, so luch's 32×32 render is
//!   compared channel by channel with the program's printed output.
//! - Kensler's aek card (scenes/kensler-aek.toml): stochastic, compared pixel by pixel with the
//!   2048-spp reference mean under a bound derived from both images' noise.

// Per-channel loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::whitted::{render, WhittedRendered};
use luch::integrator::RenderSettings;
use luch::load_scene;
use luch::scene::compiled::CompiledScene;
use std::path::{Path, PathBuf};

fn cards_dir(card: &str) -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/data/cards")
        .join(card);
    if d.is_dir() {
        Some(d)
    } else {
        eprintln!(
            "SKIPPED: {} is absent (shared card data not mounted)",
            d.display()
        );
        None
    }
}

fn scene(name: &str) -> (CompiledScene, RenderSettings) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    load_scene(p.to_str().unwrap()).expect("scene loads")
}

fn render_world(
    (w, s): &(CompiledScene, RenderSettings),
    spp: u32,
    seed: u64,
    threads: Option<usize>,
) -> WhittedRendered {
    let (tracer, _) = make_tracer(w, TracerKind::Auto).expect("tracer");
    let mut s = s.clone();
    s.spp = spp;
    s.pass_spp = Some(spp);
    s.seed = seed;
    s.threads = threads;
    render(w, tracer.as_ref(), &s, None).expect("render")
}

/// minray's output: header `32 32`, then one `R G B` line per pixel from the top-left.
fn read_minray(p: &Path) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(p).expect("minray output");
    let mut lines = text.lines();
    assert_eq!(lines.next().map(str::trim), Some("32 32"));
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

/// Heckbert's card. The program prints printf("%.0f", 255·c) of a double computation; luch
/// computes in f32. The f32 error of a pixel is a few ulps per operation over ≤ 3 hits and ~6
/// lights (≲ 1e-5 relative, ≲ 3e-3 on the 0..255 scale), far from the ±1 allowed, so values
/// can only differ where a branch flips: a ray grazing a sphere (hit vs miss) or a shadow ray
/// grazing an occluder. The brief's bound: every channel within ±1 for ≥ 99 % of the values.
/// The f32 error bound of one value on the 0..255 scale: a chain of ≤ 3 hits, each a few
/// dozen f32 operations (intersection, normal, ≤ 5 light terms, reflection/refraction), with
/// relative error ≲ 100·2⁻²⁴ ≈ 6e-6 per hit level, on values ≤ 255: 3 · 6e-6 · 255 ≈ 5e-3.
/// Refraction through the glass ball amplifies direction errors (a ray bent twice can land on
/// a slightly different point of a neighbour), so allow 10× that: 0.05.
const F32_BOUND_255: f64 = 0.05;

#[test]
fn heckbert_minray_matches_the_original_output() {
    let Some(dir) = cards_dir("heckbert") else {
        return;
    };
    let want = read_minray(&dir.join("heckbert_minray.txt"));
    let full = read_minray(&dir.join("heckbert_minray_fullprec.txt"));
    assert_eq!(want.len(), 1024);
    let w = scene("heckbert.toml");
    let r = render_world(&w, 1, 0, None);
    let img = r.rendered.film.mean();
    let (mut within1, mut exact, mut max_unrounded) = (0usize, 0usize, 0.0f64);
    let mut above_f32 = 0usize;
    let mut far = Vec::new();
    for (k, (got, (o, f))) in img.iter().zip(want.iter().zip(&full)).enumerate() {
        for c in 0..3 {
            let v = 255.0 * got[c] as f64;
            let printed = v.round();
            if printed == o[c] {
                exact += 1;
            }
            if (printed - o[c]).abs() <= 1.0 {
                within1 += 1;
            } else {
                far.push((k % 32, k / 32, c, printed, o[c], f[c]));
            }
            max_unrounded = max_unrounded.max((v - f[c]).abs());
            if (v - f[c]).abs() > F32_BOUND_255 {
                above_f32 += 1;
            }
        }
    }
    println!(
        "heckbert: {exact}/3072 values exact, {within1}/3072 within ±1; max |255·c − original \
         unrounded| = {max_unrounded:.3e}; {above_f32} values beyond the f32 bound \
         {F32_BOUND_255:e} (branch flips)"
    );
    for (x, y, c, got, o, f) in &far {
        println!("  differs: pixel (col {x}, row {y}) channel {c}: luch {got}, original {o} (unrounded {f:.4})");
    }
    if let Ok(out) = std::env::var("CARDS_PNG_DIR") {
        // The card's encoding (255·c, linear), ×8 nearest neighbour: docs/img/heckbert-luch.png.
        let img8 = image::RgbImage::from_fn(256, 256, |x, y| {
            let p = img[(y / 8 * 32 + x / 8) as usize];
            image::Rgb(p.map(|c| (255.0 * c).round().clamp(0.0, 255.0) as u8))
        });
        img8.save(Path::new(&out).join("heckbert-luch.png"))
            .unwrap();
    }
    assert!(within1 * 100 >= 99 * 3072, "{within1}/3072 within ±1");
    // Measured: every value exact. Keep that up to 1 % of branch flips.
    assert!(exact * 100 >= 99 * 3072, "{exact}/3072 exact");
    assert!(
        above_f32 * 100 <= 3072,
        "{above_f32} values beyond the f32 bound"
    );
}

/// Kensler's card, statistically. luch renders S (the card's per-sample radiance) at 128×128
/// with 256 spp; the reference `aek_meanS_2048spp.pfm` (512², 2048 spp) is reduced to 128² by
/// averaging 4×4 blocks, which is the same estimand (a 128² pixel with the box filter covers
/// exactly its 4×4 block of 512² pixels). Per value, d = luch − ref has variance
/// σ²_luch + σ²_ref: σ²_luch is luch's own variance of the mean (`Film::variance_of_mean`);
/// the reference has 16·2048 = 32768 samples per reduced pixel against luch's 256, so with the
/// same per-sample variance σ²_ref = σ²_luch·256/32768, floored by the card's stated noise
/// (0.26 RMSE in byte units = 0.26/224 in S, divided by √16 for the block mean). Bound: |d| ≤
/// 5σ. A Gaussian would exceed it for 49152·5.7e-7 ≈ 0.03 values; measured are ~0.1 %, in a
/// few dark reflection pixels (see docs/whitted.md), so 0.3 % is allowed. The mean of d must be
/// within 5 standard errors of 0.
#[test]
fn kensler_aek_matches_the_reference_mean() {
    let Some(dir) = cards_dir("kensler-aek") else {
        return;
    };
    let (rw, rh, refimg) =
        luch::io::pfm::read_pfm(&dir.join("aek_meanS_2048spp.pfm")).expect("reference");
    assert_eq!((rw, rh), (512, 512));
    const F: usize = 4;
    let (w, h) = (128usize, 128usize);
    let mut world = scene("kensler-aek.toml");
    world.1.width = w as u32;
    world.1.height = h as u32;
    let spp = 256;
    let t0 = std::time::Instant::now();
    let r = render_world(&world, spp, 1, None);
    let secs = t0.elapsed().as_secs_f64();
    let img = r.rendered.film.mean();
    let var = r
        .rendered
        .film
        .variance_of_mean()
        .expect("this film's sums are per-pixel samples");
    let floor_var = (0.26f64 / 224.0).powi(2) / (F * F) as f64;
    let ratio = spp as f64 / (2048.0 * (F * F) as f64);
    let (mut beyond, mut sum_d, mut sum_var, mut max_z) = (0usize, 0.0f64, 0.0f64, 0.0f64);
    let mut worst = (0, 0, 0);
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            for c in 0..3 {
                let mut m = 0.0f64;
                for dy in 0..F {
                    for dx in 0..F {
                        m += refimg[(y * F + dy) * 512 + x * F + dx][c] as f64;
                    }
                }
                m /= (F * F) as f64;
                let d = img[k][c] as f64 - m;
                // luch's sample variance misses rare events (a penumbra pixel whose 256
                // samples are all shadowed has variance 0): floor it by the card's mean
                // per-sample σ, 0.26·√2048/224 ≈ 0.0525 in S, over luch's 256 samples.
                let luch_floor = (0.26f64 * 2048f64.sqrt() / 224.0).powi(2) / spp as f64 / 16.0;
                let v = var[k][c].max(luch_floor) + (var[k][c] * ratio).max(floor_var);
                let z = d.abs() / v.sqrt();
                if z > max_z {
                    max_z = z;
                    worst = (x, y, c);
                }
                if z > 5.0 {
                    beyond += 1;
                    if std::env::var("CARDS_VERBOSE").is_ok() {
                        println!(
                            "  beyond: ({x}, {y}) ch {c}: luch {:.4} ref {m:.4} z {z:.1}",
                            img[k][c]
                        );
                    }
                }
                sum_d += d;
                sum_var += v;
            }
        }
    }
    let n = (w * h * 3) as f64;
    let mean_d = sum_d / n;
    let se = sum_var.sqrt() / n;
    println!(
        "kensler: {w}x{h}, {spp} spp in {secs:.1} s; {beyond} of {n} values beyond 5σ; max z \
         {max_z:.2} at {worst:?}; mean d = {mean_d:.3e} (S units; ×224 = {:.4} bytes), standard \
         error {se:.3e}",
        mean_d * 224.0
    );
    print!("{}", r.rays.table());
    // Measured: 0.1 % of the values beyond 5σ (see docs/whitted.md: dark reflections at the
    // left edge where luch is darker than the card); allow 0.3 %.
    assert!(beyond as f64 <= 0.003 * n, "{beyond} values beyond 5σ");
    assert!(
        mean_d.abs() <= 5.0 * se,
        "bias: mean d {mean_d:e}, se {se:e}"
    );
    if let Ok(out) = std::env::var("CARDS_PNG_DIR") {
        // The full card at its 64 spp, in its encoding floor(13 + 224·S): docs/img/aek-luch.png.
        let full = scene("kensler-aek.toml");
        let r = render_world(&full, 64, 1, None);
        let m = r.rendered.film.mean();
        let png = image::RgbImage::from_fn(512, 512, |x, y| {
            let p = m[(y * 512 + x) as usize];
            image::Rgb(p.map(|c| (13.0 + 224.0 * c).floor().clamp(0.0, 255.0) as u8))
        });
        png.save(Path::new(&out).join("aek-luch.png")).unwrap();
    }
}
