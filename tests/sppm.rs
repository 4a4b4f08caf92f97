//! Stochastic progressive photon mapping (issue 17): density estimation against a closed
//! form, bit-identical images for 1 and 2 threads, and consistency against the Mitsuba
//! references (the glass scene's in tests/data, the Cornell box's in the shared data set).

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::film::read_image;
use luch::integrator::sppm;
use luch::integrator::RenderSettings;
use luch::load_scene;
use luch::scene::desc::IntegratorKind;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-sppm-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .to_str()
        .unwrap()
        .to_string()
}

/// Render `scene` by SPPM at size² for `passes` passes.
fn render(
    scene: &str,
    size: u32,
    passes: u32,
    photons: u64,
    threads: usize,
) -> (Vec<[f32; 3]>, RenderSettings) {
    let (w, mut s) = load_scene(scene).unwrap();
    s.width = size;
    s.height = size;
    s.integrator = IntegratorKind::Sppm;
    s.spp = passes;
    s.threads = Some(threads);
    s.sppm.photons_per_pass = Some(photons);
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let (r, rep) = sppm::render_report(&w, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(r.stats.non_finite, 0);
    assert_eq!(r.film.spp, passes);
    assert_eq!(rep.options.photons_per_pass, photons);
    (r.film.mean(), s)
}

/// A diffuse plane (y = 0, ρ = 0.5, facing up, 40 × 40) under a point light of intensity I at
/// height h: irradiance E(d) = I·h / (h² + d²)^{3/2} at distance d from the foot of the light.
const PLANE_SCENE: &str = r#"
[film]
width = 8
height = 8
spp = 1
[integrator]
type = "sppm"
[camera]
eye = [0.0, 5.0, 0.01]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 40.0
[background]
color = 0.0
[materials.white]
type = "diffuse"
reflectance = 0.5
[[shapes]]
type = "quad"
material = "white"
corner = [-20.0, 0.0, 20.0]
edge1 = [40.0, 0.0, 0.0]
edge2 = [0.0, 0.0, -40.0]
[[lights]]
type = "point"
position = [0.0, 1.0, 0.0]
intensity = 2.0
"#;

/// E averaged over the disk of radius r about distance d (midpoint rule in polar
/// coordinates, 400 × 400: far below the statistical error).
fn disk_mean_irradiance(i: f64, h: f64, d: f64, r: f64) -> f64 {
    let (nr, na) = (400, 400);
    let mut sum = 0.0;
    for a in 0..nr {
        let rho = (a as f64 + 0.5) / nr as f64 * r;
        for b in 0..na {
            let th = (b as f64 + 0.5) / na as f64 * std::f64::consts::TAU;
            let (x, z) = (d + rho * th.cos(), rho * th.sin());
            let e = i * h / (h * h + x * x + z * z).powf(1.5);
            sum += e * rho;
        }
    }
    sum * (r / nr as f64) * (std::f64::consts::TAU / na as f64) / (std::f64::consts::PI * r * r)
}

#[test]
fn density_estimate_matches_the_point_light_irradiance_within_its_statistical_bound() {
    let dir = scratch("plane");
    let path = dir.join("plane.toml");
    std::fs::write(&path, PLANE_SCENE).unwrap();
    let (w, s) = load_scene(path.to_str().unwrap()).unwrap();
    assert_eq!(w.materials.len(), 1);
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let (i, h, rho, r) = (2.0f64, 1.0f64, 0.5f64, 0.05f64);
    let photons = 2_000_000u64;
    let ds = [0.0, 0.3, 0.6, 1.0, 1.5, 2.5];
    let points: Vec<([f32; 3], [f32; 3])> = ds
        .iter()
        .map(|&d| ([d as f32, 0.0, 0.0], [0.0, 1.0, 0.0]))
        .collect();
    let est = sppm::photon_estimate_at(&w, tracer.as_ref(), &s, &points, 0, r, photons, 0).unwrap();
    // Each photon leaves the light uniformly over the sphere with flux 4πI and lands in the
    // disk with probability p = πr²·Ē/(4πI): the photon count K ~ Binomial(N, p), and the
    // estimate L = (ρ/π)·4πI·K/(N·πr²) has mean (ρ/π)·Ē and standard deviation
    // (ρ/π)·4πI·sqrt(N p (1 − p))/(N·πr²).
    let area = std::f64::consts::PI * r * r;
    for (k, &d) in ds.iter().enumerate() {
        let e = disk_mean_irradiance(i, h, d, r);
        let p = area * e / (4.0 * std::f64::consts::PI * i);
        let n = photons as f64;
        let mean_k = n * p;
        let sd_k = (n * p * (1.0 - p)).sqrt();
        let (l, m) = est[k];
        println!(
            "d = {d}: M = {m} (expected {mean_k:.1} ± {sd_k:.1}), L = {:.6} vs {:.6}",
            l[0],
            rho / std::f64::consts::PI * e
        );
        assert!(
            (m as f64 - mean_k).abs() <= 4.0 * sd_k,
            "d = {d}: M = {m}, expected {mean_k:.1} ± {sd_k:.1}"
        );
        let expect = rho / std::f64::consts::PI * e;
        let sd = expect * sd_k / mean_k;
        for (c, &lc) in l.iter().enumerate() {
            assert!(
                (lc - expect).abs() <= 4.0 * sd,
                "d = {d}, channel {c}: L = {lc:.6}, expected {expect:.6} ± {sd:.6}"
            );
        }
        // Every photon carries the same flux here: L is exactly (ρ/π)·4πI·M/(N·πr²) up to
        // the fixed-point rounding of the sums (2^-32 of the light's power per deposit).
        let exact =
            rho / std::f64::consts::PI * 4.0 * std::f64::consts::PI * i * m as f64 / (n * area);
        assert!(
            (l[0] - exact).abs() <= 1e-6 * exact.max(1e-12),
            "d = {d}: L = {} but M gives {exact}",
            l[0]
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn images_are_bit_identical_for_one_and_two_threads() {
    let scene = repo("scenes/glass.toml");
    let (a, _) = render(&scene, 40, 6, 12_000, 1);
    let (b, _) = render(&scene, 40, 6, 12_000, 2);
    let bits = |v: &[[f32; 3]]| -> Vec<u32> { v.iter().flatten().map(|x| x.to_bits()).collect() };
    assert_eq!(bits(&a), bits(&b));
    // And the image is not trivially black: the caustic scene is lit.
    let mean: f64 = a.iter().flatten().map(|&x| x as f64).sum::<f64>() / (a.len() * 3) as f64;
    assert!(mean > 0.05, "mean {mean}");
}

/// Per-channel image means.
fn channel_means(img: &[[f32; 3]]) -> [f64; 3] {
    let n = img.len() as f64;
    [0, 1, 2].map(|c| img.iter().map(|p| p[c] as f64).sum::<f64>() / n)
}

fn relmse(img: &[[f32; 3]], r: &[[f32; 3]]) -> f64 {
    let mut s = 0.0;
    for (p, q) in img.iter().zip(r) {
        for c in 0..3 {
            let d = p[c] as f64 - q[c] as f64;
            s += d * d / ((q[c] as f64).powi(2) + 0.01);
        }
    }
    s / (img.len() * 3) as f64
}

#[test]
fn glass_scene_error_falls_with_passes_and_the_mean_is_within_one_percent() {
    let (w, h, reference) = read_image(Path::new(&repo("tests/data/glass_ref_128.exr"))).unwrap();
    assert_eq!((w, h), (128, 128));
    let scene = repo("scenes/glass.toml");
    let mut last = f64::INFINITY;
    let mut img = Vec::new();
    for passes in [2, 8, 32] {
        let (i, _) = render(&scene, 128, passes, 16_384, 2);
        let e = relmse(&i, &reference);
        println!("glass, {passes} passes: relMSE {e:.5}");
        assert!(e < last, "{passes} passes: relMSE {e} not below {last}");
        last = e;
        img = i;
    }
    // The reference's mean is known to 0.1 % (its noise); SPPM's bias (the gather radius)
    // and noise in the image mean stay within 1 % here.
    let m = channel_means(&img);
    let r = channel_means(&reference);
    for c in 0..3 {
        let rel = (m[c] - r[c]) / r[c];
        println!(
            "channel {c}: mean {:.5} vs reference {:.5}: {rel:+.4}",
            m[c], r[c]
        );
        assert!(
            rel.abs() < 0.01,
            "channel {c}: mean {} vs {}: {rel:+.4}",
            m[c],
            r[c]
        );
    }
}

#[test]
fn cornell_box_mean_matches_mitsuba_within_one_percent() {
    let shared = std::env::var_os("LUCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let p = shared.join("data/cornell/cornell_box_ref.exr");
    if !p.is_file() {
        println!(
            "SKIPPED: {} is absent (shared data not mounted; set LUCH_SHARED)",
            p.display()
        );
        return;
    }
    let (_, _, reference) = read_image(&p).unwrap();
    let r = channel_means(&reference);
    let (img, _) = render(&repo("scenes/cornell.toml"), 128, 32, 16_384, 2);
    let m = channel_means(&img);
    for c in 0..3 {
        let rel = (m[c] - r[c]) / r[c];
        println!(
            "channel {c}: mean {:.5} vs reference {:.5}: {rel:+.4}",
            m[c], r[c]
        );
        assert!(
            rel.abs() < 0.01,
            "channel {c}: mean {} vs {}: {rel:+.4}",
            m[c],
            r[c]
        );
    }
}

#[test]
fn sppm_refuses_what_it_cannot_light_and_farm_shards() {
    let dir = scratch("refuse");
    let path = dir.join("sky.toml");
    std::fs::write(&path, PLANE_SCENE.replace("color = 0.0", "color = 0.5")).unwrap();
    let (w, s) = load_scene(path.to_str().unwrap()).unwrap();
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let e = sppm::render(&w, tracer.as_ref(), &s, None)
        .err()
        .expect("a lit background is refused")
        .to_string();
    assert!(e.contains("sky.toml") && e.contains("background"), "{e}");
    let path = dir.join("plane.toml");
    std::fs::write(&path, PLANE_SCENE).unwrap();
    let (w, mut s) = load_scene(path.to_str().unwrap()).unwrap();
    s.spp = 4;
    s.first_sample = 2;
    let e = sppm::render(&w, tracer.as_ref(), &s, None)
        .err()
        .expect("a shard is refused")
        .to_string();
    assert!(e.contains("--samples/--shard"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn toml_mitsuba_and_cli_select_sppm_with_its_options() {
    let dir = scratch("select");
    // TOML: type and the three options.
    let toml = PLANE_SCENE.replace(
        "type = \"sppm\"",
        "type = \"sppm\"\nphotons_per_pass = 1234\ninitial_radius = 0.25\nalpha = 0.5\nmax_depth = 6",
    );
    let path = dir.join("opts.toml");
    std::fs::write(&path, &toml).unwrap();
    let (_, s) = load_scene(path.to_str().unwrap()).unwrap();
    assert_eq!(s.integrator, IntegratorKind::Sppm);
    assert_eq!(s.max_depth, Some(6));
    assert_eq!(s.sppm.photons_per_pass, Some(1234));
    assert_eq!(s.sppm.initial_radius, Some(0.25));
    assert_eq!(s.sppm.alpha, 0.5);
    // An SPPM key on another integrator, and α outside (0, 1), are refused at the key.
    let bad = toml.replace("type = \"sppm\"", "type = \"path\"");
    std::fs::write(&path, &bad).unwrap();
    let e = load_scene(path.to_str().unwrap()).err().unwrap().0;
    assert!(e.contains("photons_per_pass") && e.contains("sppm"), "{e}");
    std::fs::write(&path, toml.replace("alpha = 0.5", "alpha = 1.5")).unwrap();
    let e = load_scene(path.to_str().unwrap()).err().unwrap().0;
    assert!(e.contains("alpha") && e.contains("(0, 1)"), "{e}");

    // Mitsuba: <integrator type="sppm"> with photon_count, initial_radius, alpha, max_depth.
    let xml = r#"<scene version="3.0.0">
    <integrator type="sppm">
        <integer name="max_depth" value="7"/>
        <integer name="photon_count" value="5000"/>
        <float name="initial_radius" value="0.1"/>
        <float name="alpha" value="0.6"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="8"/>
            <integer name="height" value="6"/>
        </film>
    </sensor>
    <shape type="rectangle"><bsdf type="diffuse"/></shape>
</scene>
"#;
    let path = dir.join("s.xml");
    std::fs::write(&path, xml).unwrap();
    let (_, s) = load_scene(path.to_str().unwrap()).unwrap();
    assert_eq!(s.integrator, IntegratorKind::Sppm);
    assert_eq!(s.max_depth, Some(7));
    assert_eq!(s.sppm.photons_per_pass, Some(5000));
    assert_eq!(s.sppm.initial_radius, Some(0.1));
    assert_eq!(s.sppm.alpha, 0.6);
    std::fs::write(&path, xml.replace("\"0.6\"", "\"1.0\"")).unwrap();
    let e = load_scene(path.to_str().unwrap()).err().unwrap().0;
    assert!(e.contains("s.xml") && e.contains("alpha"), "{e}");

    // The command line: --integrator sppm with its flags; the SPPM flags alone are refused.
    use luch::cli::{parse, Command};
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let Ok(Command::Render(o)) = parse(&args(&[
        "render",
        "x.toml",
        "--integrator",
        "sppm",
        "--photons-per-pass",
        "777",
        "--initial-radius",
        "0.5",
    ])) else {
        panic!("render parses");
    };
    let mut s = RenderSettings::default();
    o.integrator.apply(&mut s).unwrap();
    assert_eq!(s.integrator, IntegratorKind::Sppm);
    assert_eq!(s.sppm.photons_per_pass, Some(777));
    assert_eq!(s.sppm.initial_radius, Some(0.5));
    let Ok(Command::Converge(o)) = parse(&args(&[
        "converge",
        "x.toml",
        "--reference",
        "r.exr",
        "--photons-per-pass",
        "5",
    ])) else {
        panic!("converge parses");
    };
    let e = o
        .integrator
        .apply(&mut RenderSettings::default())
        .unwrap_err()
        .0;
    assert!(
        e.contains("--photons-per-pass") && e.contains("sppm"),
        "{e}"
    );
    assert!(parse(&args(&["render", "x.toml", "--integrator", "metropolis"])).is_err());
    assert!(parse(&args(&["render", "x.toml", "--photons-per-pass", "0"])).is_err());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_depth_limit_means_what_it_means_for_the_path_tracer() {
    // Mitsuba's max_depth counts segments: 2 = direct light only (SPPM: the visible point's
    // light sample, no photons), 3 = one indirect bounce (photons after one scattering). Both
    // integrators take the same camera samples and the same first light sample for a seed, so
    // at equal spp the direct light's (large, heavy-tailed) noise is common to both: at depth
    // 2 the images agree to float rounding, at depth 3 they differ by the indirect bounce's
    // estimates only.
    let scene = repo("scenes/cornell.toml");
    for (depth, bound) in [(2u32, 1e-4), (3, 0.005)] {
        let (w, mut s) = load_scene(&scene).unwrap();
        s.width = 48;
        s.height = 48;
        s.max_depth = Some(depth);
        s.threads = Some(2);
        s.spp = 128;
        // Common random numbers need the same sequence: SPPM draws independent numbers.
        s.sequence = luch::scene::desc::SampleSequence::Independent;
        let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
        let p = luch::integrator::path::render(&w, tracer.as_ref(), &s, None).unwrap();
        let pm = channel_means(&p.film.mean());
        s.integrator = IntegratorKind::Sppm;
        s.sppm.photons_per_pass = Some(8_192);
        let q = sppm::render(&w, tracer.as_ref(), &s, None).unwrap();
        let qm = channel_means(&q.film.mean());
        for c in 0..3 {
            let rel = (qm[c] - pm[c]) / pm[c];
            println!(
                "max_depth {depth}, channel {c}: sppm {:.6}, path {:.6}: {rel:+.5}",
                qm[c], pm[c]
            );
            assert!(
                rel.abs() < bound,
                "max_depth {depth}, channel {c}: {rel:+.5}"
            );
        }
    }
}

/// The caustic scene's caustic (scenes/caustic.toml at 128×96: columns 66..91, rows 48..57,
/// the window of docs/converge.md, "SPPM on the caustic and gap scenes") by SPPM at a small
/// budget has the window mean of the path-traced reference within a derived bound.
///
/// The reference is two independent path-traced renders of 32,768 spp (seeds 101, 102;
/// tests/data/caustic_ref_128x96_{a,b}.exr). Its window mean's variance is estimated from
/// their per-pixel differences d (pixel noise is independent across pixels in path tracing):
/// Var(mean of (a + b)/2 over n pixels) = Σ (d/2)² / n². SPPM's noise is estimated from the
/// spread of `SEEDS` independent renders (its pixels are correlated: one photon feeds every
/// point within the radius). SPPM's bias at this budget is the gather disk's blur, which moves
/// light only between floor points closer than the radius: with the radius below one pixel
/// footprint at the caustic, at most the light of the one-pixel bands inside and outside the
/// window's border can cross it, so |bias| ≤ Σ_band ref / n. The test allows that plus 4
/// standard deviations of the difference (the scene is grey: one channel suffices).
#[test]
fn caustic_window_mean_matches_the_path_traced_reference_within_a_derived_bound() {
    const SEEDS: u64 = 4;
    let (x0, y0, ww, wh) = (66usize, 48usize, 26usize, 10usize);
    let (w, h) = (128usize, 96usize);
    let (aw, ah, a) = read_image(Path::new(&repo("tests/data/caustic_ref_128x96_a.exr"))).unwrap();
    let (_, _, b) = read_image(Path::new(&repo("tests/data/caustic_ref_128x96_b.exr"))).unwrap();
    assert_eq!((aw as usize, ah as usize), (w, h));
    let px = |img: &[[f32; 3]], x: usize, y: usize| img[y * w + x][0] as f64;
    let in_win = |x: usize, y: usize| x >= x0 && x < x0 + ww && y >= y0 && y < y0 + wh;
    let n = (ww * wh) as f64;
    let (mut ref_sum, mut var_sum, mut band) = (0.0, 0.0, 0.0);
    for y in 0..h {
        for x in 0..w {
            let r = 0.5 * (px(&a, x, y) + px(&b, x, y));
            // Within one pixel of the border, on either side.
            let near = (x + 1 >= x0 && x <= x0 + ww && y + 1 >= y0 && y <= y0 + wh)
                && !(x > x0 && x + 1 < x0 + ww && y > y0 && y + 1 < y0 + wh);
            if near {
                band += r;
            }
            if in_win(x, y) {
                ref_sum += r;
                let d = 0.5 * (px(&a, x, y) - px(&b, x, y));
                var_sum += d * d;
            }
        }
    }
    let ref_mean = ref_sum / n;
    let ref_var = var_sum / (n * n);
    let bias_bound = band / n;

    // A pixel footprint at the caustic (near (1.73, 0, 0)), from the scene's camera: eye
    // (0.6, 3.2, 6.5), vertical fov 34°, 96 rows; the radius is 0.4 of it.
    let d = ((1.73f64 - 0.6).powi(2) + 3.2f64.powi(2) + 6.5f64.powi(2)).sqrt();
    let footprint = 2.0 * d * (17.0f64.to_radians()).tan() / h as f64;
    let radius = 0.4 * footprint;
    let (world, mut s) = load_scene(&repo("scenes/caustic.toml")).unwrap();
    s.width = w as u32;
    s.height = h as u32;
    s.integrator = IntegratorKind::Sppm;
    s.spp = 32;
    s.threads = Some(2);
    s.sppm.photons_per_pass = Some(200_000);
    s.sppm.initial_radius = Some(radius as f32);
    let (tracer, _) = make_tracer(&world, TracerKind::Auto).unwrap();
    let means: Vec<f64> = (0..SEEDS)
        .map(|seed| {
            s.seed = seed + 1;
            let (r, _) = sppm::render_report(&world, tracer.as_ref(), &s, None).unwrap();
            assert_eq!(r.stats.non_finite, 0);
            let img = r.film.mean();
            let mut sum = 0.0;
            for y in y0..y0 + wh {
                for x in x0..x0 + ww {
                    sum += px(&img, x, y);
                }
            }
            sum / n
        })
        .collect();
    let k = SEEDS as f64;
    let m = means.iter().sum::<f64>() / k;
    let s2 = means.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (k - 1.0);
    let sd = (ref_var + s2 / k).sqrt();
    let bound = bias_bound + 4.0 * sd;
    println!(
        "caustic window: sppm {m:.4} (seeds {means:.4?}), reference {ref_mean:.4} ± {:.4}; \
         blur bound {bias_bound:.4}, allowed {bound:.4}",
        ref_var.sqrt()
    );
    assert!(
        (m - ref_mean).abs() <= bound,
        "caustic window mean: sppm {m}, reference {ref_mean}, allowed {bound}"
    );
}

fn luch_cli(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

#[test]
fn passes_is_sppms_spp_and_refused_elsewhere() {
    use luch::cli::{parse, Command};
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    // --passes N is --spp N (render) and --passes list is the --spp list (converge).
    let Ok(Command::Render(o)) = parse(&args(&[
        "render",
        "x.toml",
        "--integrator",
        "sppm",
        "--passes",
        "7",
    ])) else {
        panic!("render parses");
    };
    assert_eq!(o.spp, Some(7));
    let mut s = RenderSettings::default();
    o.integrator.apply(&mut s).unwrap();
    assert_eq!(s.integrator, IntegratorKind::Sppm);
    let Ok(Command::Render(o)) = parse(&args(&["render", "x.toml", "--passes", "3", "--spp", "3"]))
    else {
        panic!("equal --passes and --spp parse");
    };
    assert_eq!(o.spp, Some(3));
    let Ok(Command::Converge(o)) = parse(&args(&[
        "converge",
        "x.toml",
        "--reference",
        "r.exr",
        "--passes",
        "1,4,16",
    ])) else {
        panic!("converge parses");
    };
    assert_eq!(o.spp, Some(vec![1, 4, 16]));
    // Refused for the path tracer (the scene's or the flag's), named.
    let e = o
        .integrator
        .apply(&mut RenderSettings::default())
        .unwrap_err()
        .0;
    assert_eq!(
        e,
        "--passes applies only to the sppm integrator (--integrator sppm)"
    );
    // Both given and different: a usage error naming both.
    for v in [
        &["render", "x.toml", "--passes", "4", "--spp", "5"][..],
        &[
            "converge",
            "x.toml",
            "--reference",
            "r.exr",
            "--passes",
            "1,2",
            "--spp",
            "1,4",
        ],
    ] {
        let e = parse(&args(v)).err().unwrap().to_string();
        assert!(e.contains("--spp and --passes disagree"), "{e}");
    }
    assert!(parse(&args(&["render", "x.toml", "--passes", "0"])).is_err());
    // The binary: a path-traced scene with --passes exits 1 with the message, before work.
    let o = luch_cli(&["render", &repo("scenes/gap.toml"), "--passes", "2", "-q"]);
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--passes applies only to the sppm integrator"),
        "{err}"
    );
}

#[test]
fn a_time_limit_stops_sppm_between_passes_and_writes_what_it_has() {
    let dir = scratch("timelimit");
    let scene = dir.join("plane.toml");
    std::fs::write(&scene, PLANE_SCENE).unwrap();
    let out = dir.join("t.exr");
    const LONG: u32 = 10_000_000;
    let o = luch_cli(&[
        "render",
        scene.to_str().unwrap(),
        "--passes",
        &LONG.to_string(),
        "--time-limit",
        "1",
        "--threads",
        "2",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(0), "{err}");
    let line = err
        .lines()
        .find(|l| l.contains("--time-limit 1 s reached: wrote"))
        .unwrap_or_else(|| panic!("{err}"));
    // "... with N of 10000000 spp"
    let rest = &line[line.rfind(" with ").unwrap() + 6..];
    let words: Vec<&str> = rest.split_whitespace().collect();
    let n: u32 = words[0].parse().unwrap();
    assert_eq!(words[2], LONG.to_string());
    assert!((1..LONG).contains(&n), "{n}");
    // The image written is SPPM's after exactly n passes: bit for bit a render of n passes.
    let full = dir.join("n.exr");
    let o = luch_cli(&[
        "render",
        scene.to_str().unwrap(),
        "--passes",
        &n.to_string(),
        "--threads",
        "2",
        "-q",
        "--out",
        full.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        luch::film::untimed(&std::fs::read(&out).unwrap())
            == luch::film::untimed(&std::fs::read(&full).unwrap())
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// A thin wall: two two-sided diffuse planes 10^-3 apart (y = 0 and y = −10^-3, 40 × 40)
/// under a point light at height 1.
const THIN_WALL_SCENE: &str = r#"
[film]
width = 8
height = 8
spp = 1
[integrator]
type = "sppm"
[camera]
eye = [0.0, 5.0, 0.01]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 40.0
[background]
color = 0.0
[materials.white]
type = "diffuse"
reflectance = 0.5
two_sided = true
[[shapes]]
type = "quad"
material = "white"
corner = [-20.0, 0.0, 20.0]
edge1 = [40.0, 0.0, 0.0]
edge2 = [0.0, 0.0, -40.0]
[[shapes]]
type = "quad"
material = "white"
corner = [-20.0, -0.001, 20.0]
edge1 = [40.0, 0.0, 0.0]
edge2 = [0.0, 0.0, -40.0]
[[lights]]
type = "point"
position = [0.0, 1.0, 0.0]
intensity = 2.0
"#;

#[test]
fn a_thin_walls_dark_side_gathers_no_photons_from_its_lit_side() {
    let dir = scratch("thinwall");
    let path = dir.join("wall.toml");
    std::fs::write(&path, THIN_WALL_SCENE).unwrap();
    let (w, s) = load_scene(path.to_str().unwrap()).unwrap();
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    // Points on the dark face (y = −10^-3, facing down) and, above them, on the lit face: a
    // radius of 0.05, fifty times the wall's thickness, and the photons' first hits counted.
    let xs = [0.0f32, 0.3, 0.6];
    let mut points: Vec<([f32; 3], [f32; 3])> = xs
        .iter()
        .map(|&x| ([x, -0.001, 0.0], [0.0, -1.0, 0.0]))
        .collect();
    points.extend(xs.iter().map(|&x| ([x, 0.0, 0.0], [0.0, 1.0, 0.0])));
    let est =
        sppm::photon_estimate_at(&w, tracer.as_ref(), &s, &points, 0, 0.05, 200_000, 0).unwrap();
    for (k, &x) in xs.iter().enumerate() {
        let (dark, lit) = (est[k], est[k + xs.len()]);
        // Nothing reaches the dark side: exactly zero photons and zero radiance.
        assert_eq!(
            dark.1, 0,
            "x = {x}: the dark side gathered {} photons",
            dark.1
        );
        assert_eq!(dark.0, [0.0; 3], "x = {x}");
        // The lit side right above gathers (200,000 photons put ~60 in each disk: the
        // probability of none is e^-60).
        assert!(lit.1 > 10, "x = {x}: the lit side gathered {}", lit.1);
    }

    // The whole render: a wall of two planes 10^-3 apart (x = 0, x = 10^-3) standing on a
    // floor, lit from x < 0; the camera sees only the dark face's lowest 0.56, where a gather
    // disk of radius 0.1 reaches the lit floor across the wall. No light reaches x > 0 (the
    // wall is 100 × 100), so every pixel is exactly 0.
    let scene = r#"
[film]
width = 16
height = 16
spp = 4
[integrator]
type = "sppm"
photons_per_pass = 100000
initial_radius = 0.1
[camera]
eye = [5.0, 0.3, 0.0]
look_at = [0.0, 0.3, 0.0]
up = [0.0, 1.0, 0.0]
fov = 6.0
[background]
color = 0.0
[materials.white]
type = "diffuse"
reflectance = 0.8
two_sided = true
[[shapes]]
type = "quad"
material = "white"
corner = [-50.0, 0.0, 50.0]
edge1 = [100.0, 0.0, 0.0]
edge2 = [0.0, 0.0, -100.0]
[[shapes]]
type = "quad"
material = "white"
corner = [0.0, 0.0, -50.0]
edge1 = [0.0, 0.0, 100.0]
edge2 = [0.0, 100.0, 0.0]
[[shapes]]
type = "quad"
material = "white"
corner = [0.001, 0.0, -50.0]
edge1 = [0.0, 0.0, 100.0]
edge2 = [0.0, 100.0, 0.0]
[[lights]]
type = "point"
position = [-1.0, 1.0, 0.0]
intensity = 5.0
"#;
    let path = dir.join("lwall.toml");
    std::fs::write(&path, scene).unwrap();
    let (w, s) = load_scene(path.to_str().unwrap()).unwrap();
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let r = sppm::render(&w, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(r.film.spp, 4);
    let img = r.film.mean();
    let lit = img.iter().filter(|p| p.iter().any(|&c| c != 0.0)).count();
    assert_eq!(lit, 0, "{lit} of 256 pixels on the dark face got light");
    std::fs::remove_dir_all(&dir).ok();
}
