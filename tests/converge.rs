//! `luch converge` and its parts: error metrics, PFM, references, the CSV, the plot, the CLI.

use luch::accel::soup::TriangleSoup;
use luch::cli::{parse, Command};
use luch::commands::converge::{chart, converge, ConvergeOptions};
use luch::integrator::path::render;
use luch::io::pfm::{decode_pfm, encode_pfm, read_pfm, write_pfm};
use luch::load_scene;
use luch::report::csv::{append_rows, iso8601, parse_rows, read_rows, Row, COLUMNS};
use luch::report::plot::{draw, PALETTE};
use luch::report::{error_metrics, load_reference, RELMSE_EPSILON};
use std::path::{Path, PathBuf};

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-converge-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// splitmix64, for test data only.
struct SplitMix(u64);
impl SplitMix {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
    fn f32(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

#[test]
fn metrics_match_hand_computed_values() {
    // Values exact in binary, so the only rounding is in the f64 arithmetic.
    let img = [[1.0, 2.0, 3.0], [0.25, 0.0, 0.5]];
    let reference = [[1.0, 1.0, 1.0], [0.5, 0.0, 0.0]];
    // d = (0, 1, 2, -0.25, 0, 0.5); d² = (0, 1, 4, 0.0625, 0, 0.25); |d| sums to 3.75.
    let mse = (1.0 + 4.0 + 0.0625 + 0.25) / 6.0;
    let eps = RELMSE_EPSILON;
    let relmse = (1.0 / (1.0 + eps) + 4.0 / (1.0 + eps) + 0.0625 / (0.25 + eps) + 0.25 / eps) / 6.0;
    let mae = 3.75 / 6.0;
    let m = error_metrics(&img, &reference).unwrap();
    // Each figure is a sum of 6 terms of at most 3 rounded operations each, then one division:
    // relative error <= (3 + 6 + 1)·2^-53 < 1.2e-15; 2e-15 leaves room for the sqrt's half ulp.
    let close = |a: f64, b: f64| (a - b).abs() <= 2e-15 * b.abs();
    assert!(close(m.mse, mse), "{} vs {mse}", m.mse);
    assert!(close(m.rmse, mse.sqrt()), "{} vs {}", m.rmse, mse.sqrt());
    assert!(close(m.relmse, relmse), "{} vs {relmse}", m.relmse);
    assert!(close(m.mae, mae), "{} vs {mae}", m.mae);
    assert_eq!(RELMSE_EPSILON, 0.01);
    // Identical images: all zero.
    let z = error_metrics(&img, &img).unwrap();
    assert_eq!((z.mse, z.rmse, z.relmse, z.mae), (0.0, 0.0, 0.0, 0.0));
    // A non-finite pixel is not hidden.
    let bad = [[f32::NAN, 0.0, 0.0], [0.0; 3]];
    assert!(error_metrics(&bad, &reference).unwrap().mse.is_nan());
    let e = error_metrics(&img[..1], &reference).unwrap_err();
    assert!(e.0.contains("1 pixels") && e.0.contains("2"), "{e}");
}

#[test]
fn pfm_round_trip_and_layout() {
    let (w, h) = (7u32, 5u32);
    let mut rng = SplitMix(7);
    let img: Vec<[f32; 3]> = (0..w * h)
        .map(|_| [rng.f32() * 10.0, -rng.f32(), rng.f32() * 1e-30])
        .collect();
    let dir = scratch("pfm");
    let p = dir.join("a.pfm");
    write_pfm(&p, w, h, &img).unwrap();
    let (w2, h2, back) = read_pfm(&p).unwrap();
    assert_eq!((w2, h2), (w, h));
    assert!(back
        .iter()
        .flatten()
        .zip(img.iter().flatten())
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // Layout: little-endian (negative scale), bottom row first.
    let bytes = std::fs::read(&p).unwrap();
    let header = b"PF\n7 5\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    assert_eq!(bytes.len(), header.len() + (w * h * 12) as usize);
    let first = f32::from_le_bytes(bytes[header.len()..header.len() + 4].try_into().unwrap());
    assert_eq!(
        first,
        img[((h - 1) * w) as usize][0],
        "first value = bottom-left red"
    );
    // A big-endian grey map written by hand: 2x2, rows bottom (1, 2) then top (3, 4).
    let mut be = b"Pf\n2 2\n1.0\n".to_vec();
    for v in [1.0f32, 2.0, 3.0, 4.0] {
        be.extend_from_slice(&v.to_be_bytes());
    }
    let (_, _, g) = decode_pfm(&be).unwrap();
    assert_eq!(g, vec![[3.0; 3], [4.0; 3], [1.0; 3], [2.0; 3]]);
    // Errors say what was expected.
    let e = decode_pfm(&be[..be.len() - 1]).unwrap_err();
    assert!(e.0.contains("15 bytes, expected 16"), "{e}");
    let e = decode_pfm(b"P6\n2 2\n255\n").unwrap_err();
    assert!(e.0.contains("'PF' or 'Pf'"), "{e}");
    let e = decode_pfm(b"PF\n2 x\n-1\n").unwrap_err();
    assert!(e.0.contains("height 'x'"), "{e}");
    let e = decode_pfm(b"PF\n2 2\n").unwrap_err();
    assert!(e.0.contains("before the scale"), "{e}");
    assert!(encode_pfm(2, 2, &img[..3]).is_err());
    let e = read_pfm(&dir.join("missing.pfm")).unwrap_err();
    assert!(e.0.contains("missing.pfm"), "{e}");
}

#[test]
fn references_of_the_wrong_format_or_content_are_refused() {
    let dir = scratch("refs");
    let e = load_reference(&dir.join("ref.png")).unwrap_err();
    assert!(e.0.contains("'png'") && e.0.contains(".exr or .pfm"), "{e}");
    let e = load_reference(&dir.join("ref")).unwrap_err();
    assert!(e.0.contains("no extension"), "{e}");
    let p = dir.join("nan.pfm");
    write_pfm(&p, 2, 1, &[[0.0, f32::NAN, 0.0], [f32::INFINITY, 0.0, 0.0]]).unwrap();
    let e = load_reference(&p).unwrap_err();
    assert!(e.0.contains("2 non-finite"), "{e}");
    // EXR and PFM of the same image load the same.
    let img = [
        [0.5, 1.5, 2.5],
        [3.0, 0.0, 0.125],
        [7.0, 8.0, 9.0],
        [1.0, 2.0, 3.0],
    ];
    luch::film::write_image(&dir.join("a.exr"), 2, 2, &img).unwrap();
    write_pfm(&dir.join("a.pfm"), 2, 2, &img).unwrap();
    let a = load_reference(&dir.join("a.exr")).unwrap();
    let b = load_reference(&dir.join("a.pfm")).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.pixels, img.to_vec());
}

/// A Cornell box scene file at `size`² in `dir`.
fn small_cornell(dir: &Path, size: u32) -> String {
    let p = dir.join("cornell.toml");
    std::fs::write(
        &p,
        format!("builtin = \"cornell\"\n[film]\nwidth = {size}\nheight = {size}\n[integrator]\nmax_depth = -1\n"),
    )
    .unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn a_reference_of_the_wrong_size_is_an_error_naming_both_sizes() {
    let dir = scratch("size");
    let scene = small_cornell(&dir, 16);
    let r = dir.join("ref.pfm");
    write_pfm(&r, 8, 12, &vec![[0.1; 3]; 96]).unwrap();
    let opts = ConvergeOptions {
        scene,
        reference: r,
        spp: Some(vec![1]),
        ..Default::default()
    };
    let e = converge(&opts).unwrap_err();
    assert!(e.0.contains("8x12") && e.0.contains("16x16"), "{e}");
}

#[test]
fn width_and_height_size_the_film_as_render_does() {
    // Issue 19 item 20: converge had no --width/--height. A 16x16 scene converged at 12x9
    // against a 12x9 reference; one side alone keeps the aspect (16x16 → 10x10).
    let dir = scratch("sized");
    let scene = small_cornell(&dir, 16);
    let (world, mut s) = load_scene(&scene).unwrap();
    (s.width, s.height, s.spp, s.threads) = (12, 9, 8, Some(2));
    let r = render(&world, &TriangleSoup::new(&world), &s, None).unwrap();
    let reference = dir.join("ref12x9.exr");
    r.film.write(&reference).unwrap();
    let opts = ConvergeOptions {
        scene: scene.clone(),
        reference: reference.clone(),
        spp: Some(vec![1, 2]),
        threads: Some(2),
        width: Some(12),
        height: Some(9),
        ..Default::default()
    };
    let c = converge(&opts).unwrap();
    assert_eq!((c.width, c.height), (12, 9));
    assert!(c.rows.iter().all(|r| (r.width, r.height) == (12, 9)));
    // Without the flags the scene's 16x16 does not match the reference.
    let e = converge(&ConvergeOptions {
        width: None,
        height: None,
        ..opts.clone()
    })
    .unwrap_err();
    assert!(e.0.contains("12x9") && e.0.contains("16x16"), "{e}");
    let e = converge(&ConvergeOptions {
        width: Some(10),
        height: None,
        ..opts
    })
    .unwrap_err();
    assert!(e.0.contains("10x10"), "{e}");
}

#[test]
fn a_cropped_scene_converges_against_a_reference_of_the_crops_size() {
    let dir = scratch("crop");
    let p = dir.join("cornell.toml");
    std::fs::write(
        &p,
        "builtin = \"cornell\"\n[film]\nwidth = 16\nheight = 16\ncrop = [3, 4, 10, 6]\n",
    )
    .unwrap();
    let scene = p.to_str().unwrap().to_string();
    let (world, mut s) = load_scene(&scene).unwrap();
    (s.spp, s.threads) = (8, Some(2));
    let r = render(&world, &TriangleSoup::new(&world), &s, None).unwrap();
    assert_eq!((r.film.width, r.film.height), (10, 6));
    let reference = dir.join("ref.exr");
    r.film.write(&reference).unwrap();
    let opts = ConvergeOptions {
        scene: scene.clone(),
        reference,
        spp: Some(vec![1, 2]),
        threads: Some(2),
        ..Default::default()
    };
    let c = converge(&opts).unwrap();
    assert_eq!((c.width, c.height), (10, 6));
    assert!(c.rows.iter().all(|r| (r.width, r.height) == (10, 6)));
    // The full film's size is the wrong size.
    let full = dir.join("full.pfm");
    write_pfm(&full, 16, 16, &vec![[0.1; 3]; 256]).unwrap();
    let e = converge(&ConvergeOptions {
        scene,
        reference: full,
        spp: Some(vec![1]),
        ..Default::default()
    })
    .unwrap_err();
    assert!(e.0.contains("16x16") && e.0.contains("10x6"), "{e}");
}

fn row(renderer: &str, variant: &str, seconds: f64, rmse: f64) -> Row {
    Row {
        renderer: renderer.into(),
        variant: variant.into(),
        scene: "a, \"quoted\" scene".into(),
        width: 16,
        height: 16,
        spp: 4,
        threads: 2,
        seed: 3,
        seconds,
        msamples_per_s: 0.1 + seconds,
        mrays_per_s: if renderer == "luch" { Some(12.5) } else { None },
        mse: rmse * rmse,
        rmse,
        relmse: 0.3 * rmse,
        mae: 0.5 * rmse,
        date: iso8601(0),
    }
}

#[test]
fn csv_round_trips_and_refuses_foreign_headers() {
    assert_eq!(iso8601(0), "1970-01-01T00:00:00Z");
    // 2000-02-29 12:34:56 UTC (a leap day in a year divisible by 400).
    assert_eq!(iso8601(951_827_696), "2000-02-29T12:34:56Z");
    let dir = scratch("csv");
    let p = dir.join("points.csv");
    let rows = vec![
        row("luch", "x", 1.5, 0.1),
        row("mitsuba", "llvm_ad_rgb", 3.25, 0.07),
    ];
    append_rows(&p, &rows[..1]).unwrap();
    append_rows(&p, &rows[1..]).unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().next().unwrap(), COLUMNS.join(","));
    assert_eq!(text.lines().count(), 3, "one header, two rows:\n{text}");
    assert_eq!(read_rows(&p).unwrap(), rows);
    // The row format of benches/peers/mitsuba.py (Python repr floats, empty mrays_per_s).
    let py = format!(
        "{}\nmitsuba,scalar_rgb,cornell_box,512,512,16,2,0,3.2689,1.283,,0.0017414,0.04173,0.01898,0.01367,2025-01-01T00:00:00Z\n",
        COLUMNS.join(",")
    );
    let r = parse_rows(&py).unwrap();
    assert_eq!(r.len(), 1);
    assert_eq!((r[0].spp, r[0].mrays_per_s, r[0].rmse), (16, None, 0.04173));
    assert_eq!(r[0].series(), "mitsuba scalar_rgb");
    // Errors name the line and the column.
    let bad = py.replace("3.2689", "fast");
    let e = parse_rows(&bad).unwrap_err();
    assert!(e.0.starts_with("2: column 'seconds'"), "{e}");
    let e = parse_rows("renderer,variant\nluch,x\n").unwrap_err();
    assert!(e.0.contains("missing column 'scene'"), "{e}");
    let q = dir.join("other.csv");
    std::fs::write(&q, "a,b,c\n1,2,3\n").unwrap();
    let e = append_rows(&q, &rows).unwrap_err();
    assert!(e.0.contains("other.csv:1: header 'a,b,c'"), "{e}");
}

#[test]
fn the_plot_shows_every_series() {
    let own = vec![row("luch", "x", 0.5, 0.2), row("luch", "x", 2.0, 0.1)];
    let peers = vec![
        row("mitsuba", "llvm_ad_rgb", 1.0, 0.3),
        row("mitsuba", "llvm_ad_rgb", 4.0, 0.15),
        row("mitsuba", "scalar_rgb", 3.0, 0.3),
        row("luch", "x", 1.0, 0.12),
    ];
    let c = chart(&own, &peers);
    assert_eq!(
        c.series,
        [
            "luch x (this run)",
            "mitsuba llvm_ad_rgb",
            "mitsuba scalar_rgb",
            "luch x (csv)"
        ]
    );
    assert_eq!(c.panels.len(), 2);
    assert_eq!(c.panels[0].points[1], vec![(1.0, 0.3), (4.0, 0.15)]);
    assert_eq!(
        c.panels[1].points[0],
        vec![(0.5, 0.2 * 0.3), (2.0, 0.1 * 0.3)]
    );
    let img = draw(&c);
    for (i, col) in PALETTE.iter().take(4).enumerate() {
        let n = img.pixels().filter(|p| p.0 == *col).count();
        // Each series has at least a legend marker (about 80 px) and a marker per point.
        assert!(n > 100, "series {i}: {n} pixels of its colour");
    }
    let colours = PALETTE[4..].iter();
    for col in colours {
        assert_eq!(img.pixels().filter(|p| p.0 == *col).count(), 0);
    }
}

#[test]
fn a_tiny_converge_run_reduces_error_and_writes_csv_and_plot() {
    let dir = scratch("run");
    let scene = small_cornell(&dir, 24);
    // A reference from luch itself at 2048 spp with another seed (independent samples).
    let (world, mut s) = load_scene(&scene).unwrap();
    (s.spp, s.pass_spp, s.seed, s.threads) = (2048, Some(2048), 12345, Some(2));
    let r = render(&world, &TriangleSoup::new(&world), &s, None).unwrap();
    let reference = dir.join("ref.exr");
    r.film.write(&reference).unwrap();
    let peer = dir.join("peer.csv");
    append_rows(&peer, &[row("mitsuba", "scalar_rgb", 0.2, 0.1)]).unwrap();
    let opts = ConvergeOptions {
        scene: scene.clone(),
        reference: reference.clone(),
        spp: Some(vec![1, 4, 16, 64]),
        csv: Some(dir.join("out.csv")),
        plot: Some(dir.join("plot.png")),
        peer_csv: vec![peer],
        threads: Some(2),
        seed: 1,
        ..Default::default()
    };
    let c = converge(&opts).unwrap();
    let mse: Vec<f64> = c.points.iter().map(|p| p.error.mse).collect();
    println!("MSE at 1, 4, 16, 64 spp: {mse:?}");
    assert_eq!(
        c.points.iter().map(|p| p.spp).collect::<Vec<_>>(),
        [1, 4, 16, 64]
    );
    assert!(mse.windows(2).all(|w| w[1] < w[0]), "{mse:?}");
    // Unbiased and independent of the reference: E[MSE(N)] = σ²/N + σ²/2048 (σ² the per-sample
    // variance, averaged over pixels), so MSE(1)/MSE(64) ≈ (1 + 1/2048)/(1/64 + 1/2048) ≈ 62.
    // The estimate over 24²·3 values of a heavy-tailed sample distribution fluctuates, so
    // only a factor 4 of that is asserted: 16 (a biased or broken renderer stays near 1).
    assert!(mse[0] / mse[3] > 16.0, "MSE ratio {}", mse[0] / mse[3]);
    for p in &c.points {
        assert!(
            p.seconds > 0.0 && p.samples_per_s > 0.0 && p.mrays_per_s > 0.0,
            "{p:?}"
        );
        assert!((p.error.rmse - p.error.mse.sqrt()).abs() <= 1e-12);
    }
    // CSV: header and one row per point.
    let rows = read_rows(&dir.join("out.csv")).unwrap();
    assert_eq!(rows, c.rows);
    assert_eq!(rows.len(), 4);
    assert!(rows
        .iter()
        .all(|r| r.renderer == "luch" && r.width == 24 && r.seed == 1));
    // Plot: a PNG of the drawn size with luch's colour and the peer's.
    let png = image::open(dir.join("plot.png")).unwrap().into_rgb8();
    assert_eq!(
        png.dimensions(),
        draw(&chart(&c.rows, &c.peers)).dimensions()
    );
    for col in &PALETTE[..2] {
        assert!(png.pixels().any(|p| p.0 == *col), "colour {col:?} missing");
    }
    // A time budget too small for a second point stops after the first.
    let opts = ConvergeOptions {
        scene,
        reference,
        time_budget: Some(1e-6),
        threads: Some(1),
        ..Default::default()
    };
    let c = converge(&opts).unwrap();
    assert_eq!(c.points.len(), 1);
    assert_eq!(c.points[0].spp, 1);
    assert!(
        c.stopped.as_deref().unwrap().contains("2 spp"),
        "{:?}",
        c.stopped
    );
}

#[test]
fn the_cli_parses_converge() {
    let args = |s: &str| s.split(' ').map(String::from).collect::<Vec<_>>();
    let c = parse(&args(
        "converge scenes/cornell.toml --reference r.exr --spp 1,2,8 --time-budget=2.5 --csv o.csv \
         --plot p.png --peer-csv a.csv --peer-csv b.csv --threads 2 --seed 7",
    ))
    .unwrap();
    let Command::Converge(o) = c else {
        panic!("not converge: {c:?}")
    };
    assert_eq!(o.scene, "scenes/cornell.toml");
    assert_eq!(o.reference, PathBuf::from("r.exr"));
    assert_eq!(o.spp, Some(vec![1, 2, 8]));
    assert_eq!(o.time_budget, Some(2.5));
    assert_eq!(o.csv, Some(PathBuf::from("o.csv")));
    assert_eq!(o.plot, Some(PathBuf::from("p.png")));
    assert_eq!(o.peer_csv, [PathBuf::from("a.csv"), PathBuf::from("b.csv")]);
    assert_eq!((o.threads, o.seed), (Some(2), 7));
    let e = parse(&args("converge cornell --reference r.exr --spp 1,0")).unwrap_err();
    assert!(e.message.contains("--spp expects a list"), "{}", e.message);
    let e = parse(&args("converge cornell")).unwrap_err();
    assert!(e.message.contains("missing --reference"), "{}", e.message);
    let e = parse(&args(
        "converge cornell --reference a.exr --reference b.exr",
    ))
    .unwrap_err();
    assert!(e.message.contains("given twice"), "{}", e.message);
    let e = parse(&args("converge --reference a.exr")).unwrap_err();
    assert!(e.message.contains("missing SCENE"), "{}", e.message);
    // A plot that is not PNG is refused before any rendering.
    let o = ConvergeOptions {
        scene: "cornell".into(),
        reference: "r.exr".into(),
        plot: Some("p.svg".into()),
        ..Default::default()
    };
    assert!(converge(&o).unwrap_err().0.contains("expected a .png"));
}
