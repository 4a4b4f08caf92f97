//! Kensler's Pixar postcard (scenes/kensler-pixar.toml, `compat = "kensler-pixar"`) against the
//! card's 128-spp linear mean (../shared/data/cards/kensler-pixar/pixar_linear_mean_128spp.pfm;
//! skipped with a message when the shared data is absent).
//!
//! The fast test renders the card at 240×135 (a quarter of 960×540 per axis: the card's camera
//! keeps its field of view at any width, so a reduced pixel is exactly the mean of its 4×4
//! block of full pixels — the same estimand as the reference reduced by 4×4 block means) and
//! compares the statistics: whole-image mean per channel, and the means of 60×60-pixel
//! blocks (15×15 reduced pixels; 16×9 = 144 blocks), median and 95th percentile of their
//! relative difference. At the fast test's 64 spp the blocks are judged by z-scores derived
//! from the measured variance (see `pixar_matches_the_reference_mean`); the absolute
//! thresholds (0.5 %, 1 %, 3 %) are asserted by the ignored `pixar_256spp_quarter` and
//! `pixar_full_128spp` (the issue's own check).

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::whitted::render;
use luch::load_scene;
use std::path::{Path, PathBuf};

fn card_dir() -> Option<PathBuf> {
    // ../shared beside the repository (or two levels up, for a git worktree in a subfolder).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = root.join("../shared/data/cards/kensler-pixar");
    let d2 = root.join("../../shared/data/cards/kensler-pixar");
    if d.is_dir() {
        Some(d)
    } else if d2.is_dir() {
        Some(d2)
    } else {
        eprintln!(
            "SKIPPED: {} is absent (shared card data not mounted)",
            d.display()
        );
        None
    }
}

struct Stats {
    mean_rel: [f64; 3],
    /// Per-channel whole-image mean difference over its standard error.
    mean_z: [f64; 3],
    /// |block difference| / its standard error (luch's variance of the block mean plus the
    /// reference's share): median and 95th percentile.
    z_median: f64,
    z_p95: f64,
    block_median: f64,
    block_p95: f64,
    nan: usize,
    secs: f64,
}

/// Render the card at (960/f)×(540/f) with `spp` and compare with the reference reduced by f.
fn compare(f: usize, spp: u32, seed: u64) -> Option<Stats> {
    let dir = card_dir()?;
    let (rw, rh, refimg) =
        luch::io::pfm::read_pfm(&dir.join("pixar_linear_mean_128spp.pfm")).expect("reference");
    assert_eq!((rw, rh), (960, 540));
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/kensler-pixar.toml");
    let (world, mut s) = load_scene(p.to_str().unwrap()).expect("scene loads");
    let (w, h) = (960 / f, 540 / f);
    s.width = w as u32;
    s.height = h as u32;
    s.spp = spp;
    s.seed = seed;
    let (tracer, _) = make_tracer(&world, TracerKind::Auto).unwrap();
    let t0 = std::time::Instant::now();
    let r = render(&world, tracer.as_ref(), &s, None).expect("render");
    let secs = t0.elapsed().as_secs_f64();
    let img = r.rendered.film.mean();
    let var = r
        .rendered
        .film
        .variance_of_mean()
        .expect("this film's sums are per-pixel samples");
    // Per pixel: σ of the channel sum, bounded by Σ σ_c (Cauchy–Schwarz: the channels of one
    // path are correlated), and σ_c² per channel.
    let sig_sum: Vec<f64> = var
        .iter()
        .map(|v| v.iter().map(|x| x.sqrt()).sum())
        .collect();
    // The reference's samples per reduced pixel: 128·f² against luch's spp.
    let ref_share = spp as f64 / (128.0 * (f * f) as f64);
    let nan = img.iter().flatten().filter(|x| !x.is_finite()).count();
    // The reference reduced by f×f block means.
    let red: Vec<[f64; 3]> = (0..w * h)
        .map(|k| {
            let (x, y) = (k % w, k / w);
            let mut m = [0.0; 3];
            for dy in 0..f {
                for dx in 0..f {
                    let q = refimg[(y * f + dy) * 960 + x * f + dx];
                    for c in 0..3 {
                        m[c] += q[c] as f64 / (f * f) as f64;
                    }
                }
            }
            m
        })
        .collect();
    let mut mean_rel = [0.0; 3];
    let mut mean_z = [0.0; 3];
    for c in 0..3 {
        let a: f64 = img.iter().map(|p| p[c] as f64).sum::<f64>();
        let b: f64 = red.iter().map(|p| p[c]).sum::<f64>();
        mean_rel[c] = (a - b) / b;
        let v: f64 = var.iter().map(|v| v[c]).sum::<f64>() * (1.0 + ref_share);
        mean_z[c] = (a - b) / v.sqrt();
    }
    // 60×60 full pixels = (60/f)² reduced ones; relative difference of the block's mean
    // radiance (the channel sum).
    let bs = 60 / f;
    let mut rel = Vec::new();
    let mut zs = Vec::new();
    for by in 0..h / bs {
        for bx in 0..w / bs {
            let (mut a, mut b, mut v) = (0.0, 0.0, 0.0);
            for y in by * bs..(by + 1) * bs {
                for x in bx * bs..(bx + 1) * bs {
                    a += img[y * w + x].iter().map(|&v| v as f64).sum::<f64>();
                    b += red[y * w + x].iter().sum::<f64>();
                    v += sig_sum[y * w + x].powi(2);
                }
            }
            rel.push((a - b).abs() / b);
            zs.push((a - b).abs() / (v * (1.0 + ref_share)).sqrt());
        }
    }
    rel.sort_by(f64::total_cmp);
    zs.sort_by(f64::total_cmp);
    let n = rel.len();
    let st = Stats {
        mean_rel,
        mean_z,
        z_median: zs[n / 2],
        z_p95: zs[(n * 95).div_ceil(100) - 1],
        block_median: rel[n / 2],
        block_p95: rel[(n * 95).div_ceil(100) - 1],
        nan,
        secs,
    };
    println!(
        "pixar {w}x{h} {spp} spp (seed {seed}) in {secs:.1} s: image mean rel diff {:+.4} {:+.4} \
         {:+.4} %; 60×60 blocks ({n}): median {:.3} %, p95 {:.3} %, max {:.3} %; |z| median {:.2}, p95 {:.2}, image z {:+.2} {:+.2} {:+.2}; {nan} non-finite",
        100.0 * mean_rel[0],
        100.0 * mean_rel[1],
        100.0 * mean_rel[2],
        100.0 * st.block_median,
        100.0 * st.block_p95,
        100.0 * rel[n - 1],
        st.z_median,
        st.z_p95,
        st.mean_z[0],
        st.mean_z[1],
        st.mean_z[2],
    );
    Some(st)
}

fn check(st: &Stats, mean_tol: f64, median_tol: f64, p95_tol: f64) {
    assert_eq!(st.nan, 0);
    for c in 0..3 {
        assert!(
            st.mean_rel[c].abs() <= mean_tol,
            "channel {c}: mean off by {:e}",
            st.mean_rel[c]
        );
    }
    assert!(
        st.block_median <= median_tol,
        "block median {}",
        st.block_median
    );
    assert!(st.block_p95 <= p95_tol, "block p95 {}", st.block_p95);
}

/// The fast test: 240×135 at 64 spp (~5 s on 2 cores), i.e. 64·15² = 14,400 samples per 60×60
/// block against the reference's 460,800. At that count the block thresholds (1 %,
/// 3 %, stated for a 128-spp render) are below the noise (measured: block median 1.04 %, p95
/// 3.7 %; at 256 spp 0.53 % and 2.0 %, halving with 4× the samples — noise, not bias, and the
/// card's own 16-spp figures are 0.5 % and 2.0 %). So the blocks are judged by their z-scores:
/// |d| over the standard error of the difference, from luch's measured variance of each block
/// mean (per pixel σ of the channel sum ≤ Σ_c σ_c) plus the reference's share (its 128·16
/// samples per reduced pixel). If luch's estimand is the card's, z is about N(0, 1): median
/// |z| 0.674, p95 1.96; measured 0.67 and 1.86 (seed 1). Bounds: median ≤ 1.0 and p95 ≤ 3.0
/// (margin for the heavy firefly tails and the noise of the variance estimate itself). The
/// whole-image mean must be within the 0.5 % per channel (measured < 0.08 %) and 4
/// standard errors.
#[test]
fn pixar_matches_the_reference_mean() {
    let spp: u32 = std::env::var("PIXAR_SPP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(64);
    let Some(st) = compare(4, spp, 1) else {
        return;
    };
    assert_eq!(st.nan, 0);
    for c in 0..3 {
        assert!(
            st.mean_rel[c].abs() <= 0.005,
            "channel {c}: mean off by {:e}",
            st.mean_rel[c]
        );
        assert!(
            st.mean_z[c].abs() <= 4.0,
            "channel {c}: mean z {}",
            st.mean_z[c]
        );
    }
    assert!(st.z_median <= 1.0, "block |z| median {}", st.z_median);
    assert!(st.z_p95 <= 3.0, "block |z| p95 {}", st.z_p95);
    let _ = st.secs;
}

/// The absolute thresholds at 240×135, 256 spp (~20 s: the card's 16-spp sample count
/// per block). Measured: median 0.53 %, p95 2.05 %.
#[test]
#[ignore]
fn pixar_256spp_quarter() {
    let Some(st) = compare(4, 256, 2) else {
        return;
    };
    check(&st, 0.005, 0.01, 0.03);
}

/// The check at full size and 128 spp (~2.5 min on 2 cores).
#[test]
#[ignore]
fn pixar_full_128spp() {
    let Some(st) = compare(1, 128, 7) else {
        return;
    };
    check(&st, 0.005, 0.01, 0.03);
}

/// The card's tone map (`[film] tonemap = "kensler-pixar"`): the shared 128-spp PNG is that
/// mean tone-mapped by the card's formula, so luch's encoder must reproduce it byte for byte.
#[test]
fn the_cards_tone_map_reproduces_its_png() {
    let Some(dir) = card_dir() else {
        return;
    };
    let (w, h, m) =
        luch::io::pfm::read_pfm(&dir.join("pixar_linear_mean_128spp.pfm")).expect("reference");
    let png = image::open(dir.join("pixar_128spp.png"))
        .expect("png")
        .to_rgb8();
    assert_eq!(png.dimensions(), (w, h));
    let mut differ = 0;
    for (k, p) in m.iter().enumerate() {
        let q = png.get_pixel(k as u32 % w, k as u32 / w);
        for c in 0..3 {
            if luch::film::tonemap_kensler_pixar(p[c]) != q[c] {
                differ += 1;
            }
        }
    }
    assert_eq!(luch::film::tonemap_kensler_pixar(0.0), 14);
    assert_eq!(differ, 0, "{differ} bytes differ");
}

/// The compat mode refuses a scene that is not one untransformed SDF shape, with the file and
/// the reason (no shared data needed).
#[test]
fn compat_needs_one_sdf_shape() {
    let scene = |shapes: &str| {
        format!(
            "[integrator]\ntype = \"whitted\"\ncompat = \"kensler-pixar\"\n[camera]\neye = [0, 1, 5]\n\
             look_at = [0, 1, 0]\nfov = 30\n[materials.m]\ntype = \"diffuse\"\nreflectance = 0.5\n{shapes}"
        )
    };
    let sdf = "[[shapes]]\ntype = \"sdf\"\nmaterial = \"m\"\nprogram = [{ op = \"sphere\", radius = 1 }]\n";
    let sphere =
        "[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"m\"\n";
    let moved = format!("{sdf}transform = [{{ translate = [1, 0, 0] }}]\n");
    let dir = tempfile::tempdir().unwrap();
    for (shapes, want) in [
        (format!("{sdf}{sphere}"), "exactly one SDF shape"),
        (sphere.to_string(), "of type \"sdf\""),
        (moved, "must not be transformed"),
    ] {
        let p = dir.path().join("c.toml");
        std::fs::write(&p, scene(&shapes)).unwrap();
        let (world, mut s) = load_scene(p.to_str().unwrap()).expect("loads");
        s.width = 8;
        s.height = 8;
        s.spp = 1;
        let (tracer, _) = make_tracer(&world, TracerKind::Auto).unwrap();
        let e = match render(&world, tracer.as_ref(), &s, None) {
            Ok(_) => panic!("rendered: {shapes}"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains("c.toml") && e.contains(want), "{e}");
    }
    // And a valid one renders: an SDF sphere of part 0 under the card's rules is black (part 0
    // is none of the card's materials: the path ends), with no NaN.
    let p = dir.path().join("ok.toml");
    std::fs::write(&p, scene(sdf)).unwrap();
    let (world, mut s) = load_scene(p.to_str().unwrap()).unwrap();
    s.width = 8;
    s.height = 8;
    s.spp = 2;
    let (tracer, _) = make_tracer(&world, TracerKind::Auto).unwrap();
    let r = render(&world, tracer.as_ref(), &s, None).unwrap();
    assert!(r.rendered.film.mean().iter().flatten().all(|&x| x == 0.0));
    assert_eq!(r.rays.total(luch::integrator::whitted::KIND_PRIMARY), 128);
}
