//! The sampler choice (issue 15 item 1): `[integrator] sampler` in TOML scenes, a Mitsuba
//! `<sampler>`, `--sampler` on the command line, and what it changes (the image, its identity
//! for the farm) and what it keeps (the expected image: both sequences converge to the same
//! mean). The point sets themselves are tested in kernels/tests/sobol.rs, determinism across
//! threads in tests/determinism.rs, shards in tests/farm.rs.

use luch::accel::soup::TriangleSoup;
use luch::integrator::path::render;
use luch::integrator::RenderSettings;
use luch::scene::cornell;
use luch::scene::desc::SampleSequence;
use std::path::Path;
use std::process::Command;

fn toml_file(integrator: &str) -> luch::Result<luch::scene::desc::SceneFile> {
    let text = format!(
        "builtin = \"cornell\"\n[film]\nwidth = 8\nheight = 8\n[integrator]\n{integrator}\n"
    );
    luch::scene::format::toml::parse_scene_file("t.toml", &text, Path::new("."))
}

#[test]
fn the_toml_integrator_table_names_the_sampler() {
    let q = |s: &str| toml_file(s).unwrap().integrator.sampler;
    assert_eq!(q(""), None);
    assert_eq!(q("sampler = \"sobol\""), Some(SampleSequence::Sobol));
    assert_eq!(
        q("sampler = \"independent\""),
        Some(SampleSequence::Independent)
    );
    let f = toml_file("sampler = \"independent\"").unwrap();
    let s = RenderSettings::from_file(&f.film, &f.integrator);
    assert_eq!(s.sequence, SampleSequence::Independent);
    let f = toml_file("").unwrap();
    let s = RenderSettings::from_file(&f.film, &f.integrator);
    assert_eq!(s.sequence, SampleSequence::DEFAULT);
    // Errors name the file, line and key.
    let e = toml_file("sampler = \"halton\"").unwrap_err().to_string();
    assert!(
        e.starts_with("t.toml:")
            && e.contains("unknown sampler \"halton\" (expected one of: independent, sobol)"),
        "{e}"
    );
    let e = toml_file("type = \"whitted\"\nsampler = \"sobol\"")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("sampler") && e.contains("only used by type = \"path\""),
        "{e}"
    );
}

fn xml(sampler: &str) -> luch::scene::desc::SceneFile {
    let text = format!(
        r#"<scene version="3.0.0">
  <sensor type="perspective">
    <float name="fov" value="40"/>
    {sampler}
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <shape type="rectangle"><bsdf type="diffuse"/></shape>
</scene>"#
    );
    luch::scene::format::mitsuba::parse_scene_file("t.xml", &text, Path::new(".")).unwrap()
}

#[test]
fn mitsuba_samplers_map_to_independent_or_sobol() {
    assert_eq!(xml("").integrator.sampler, None);
    let f =
        xml(r#"<sampler type="independent"><integer name="sample_count" value="9"/></sampler>"#);
    assert_eq!(
        (f.integrator.sampler, f.film.spp),
        (Some(SampleSequence::Independent), 9)
    );
    for kind in ["sobol", "multijitter", "ldsampler", "stratified", "zsobol"] {
        let f = xml(&format!(r#"<sampler type="{kind}"/>"#));
        assert_eq!(f.integrator.sampler, Some(SampleSequence::Sobol), "{kind}");
    }
}

#[test]
fn the_sampler_is_part_of_the_image_identity() {
    let a = RenderSettings::default();
    let b = RenderSettings {
        sequence: SampleSequence::Independent,
        ..a.clone()
    };
    assert_ne!(a.image_identity(), b.image_identity());
    // The sample range is not (farm parts of one image differ in it).
    let c = RenderSettings {
        first_sample: 3,
        ..a.clone()
    };
    assert_eq!(a.image_identity(), c.image_identity());
}

/// The 8×8 Cornell box's mean image and its variance of the mean, per pixel and channel.
fn cornell(sequence: SampleSequence, spp: u32, seed: u64) -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
    let w = cornell::world();
    let tracer = TriangleSoup::new(&w);
    let s = RenderSettings {
        width: 8,
        height: 8,
        spp,
        seed,
        threads: Some(2),
        sequence,
        ..RenderSettings::default()
    };
    let r = render(&w, &tracer, &s, None).unwrap();
    (
        r.film.mean(),
        r.film
            .variance_of_mean()
            .expect("this film's sums are per-pixel samples"),
    )
}

#[test]
fn sobol_and_independent_converge_to_the_same_image() {
    // The whole image's mean (64 pixels × 3 channels) of 1024 spp each way. The independent
    // estimate's standard error se is known from its sample variance; a scrambled (0, m, 2)-net
    // has at most e ≈ 2.72 times the Monte Carlo variance (Owen 1997), so |difference| <
    // 6·sqrt(1 + e)·se is a six-sigma bound for an unbiased pair.
    let (mi, vi) = cornell(SampleSequence::Independent, 1024, 1);
    let (ms, _) = cornell(SampleSequence::Sobol, 1024, 2);
    let n = (mi.len() * 3) as f64;
    let mean = |m: &[[f32; 3]]| m.iter().flatten().map(|&x| x as f64).sum::<f64>() / n;
    let se = (vi.iter().flatten().sum::<f64>() / (n * n)).sqrt();
    let (a, b) = (mean(&mi), mean(&ms));
    assert!(a > 0.05, "the image is not black ({a})");
    assert!(
        (a - b).abs() < 6.0 * (1.0 + std::f64::consts::E).sqrt() * se,
        "independent {a:.6}, sobol {b:.6}, se {se:.2e}"
    );
}

#[test]
fn sobol_lowers_the_error_of_the_pixel_means() {
    // Spread of the 8×8 image's per-pixel means over 8 seeds at 64 spp: the Sobol
    // sequence's is smaller than the independent one's (measured 0.09× when written: 0.206
    // against 2.29; pixels this large cover the light's and the walls' edges, where the
    // stratified pixel jitter pays most; the test asks only for < 0.9×).
    let spread = |q: SampleSequence| {
        let runs: Vec<Vec<[f32; 3]>> = (0..8).map(|s| cornell(q, 64, 100 + s).0).collect();
        let mut total = 0.0f64;
        for p in 0..runs[0].len() {
            for c in 0..3 {
                let xs: Vec<f64> = runs.iter().map(|r| r[p][c] as f64).collect();
                let m = xs.iter().sum::<f64>() / xs.len() as f64;
                total += xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (xs.len() - 1) as f64;
            }
        }
        total
    };
    let (si, ss) = (
        spread(SampleSequence::Independent),
        spread(SampleSequence::Sobol),
    );
    eprintln!("pixel-mean spread: sobol {ss:.4e}, independent {si:.4e}");
    assert!(ss < 0.9 * si, "sobol {ss:.4e}, independent {si:.4e}");
}

fn luch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

#[test]
fn the_sampler_flag_chooses_and_bad_values_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = |n: &str| dir.path().join(n).to_str().unwrap().to_string();
    let render = |extra: &[&str], o: &str| {
        let mut a = vec![
            "render", "cornell", "--width", "16", "--height", "12", "--spp", "4",
        ];
        a.extend(extra);
        a.extend(["--out", o, "-q"]);
        luch(&a)
    };
    let (a, b, c) = (out("a.exr"), out("b.exr"), out("c.exr"));
    assert!(render(&[], &a).status.success());
    assert!(render(&["--sampler", "sobol"], &b).status.success());
    assert!(render(&["--sampler", "independent"], &c).status.success());
    let px = |p: &str| luch::film::read_image(Path::new(p)).unwrap().2;
    assert_eq!(px(&a), px(&b), "the default is not sobol");
    assert_ne!(px(&b), px(&c));
    let o = render(&["--sampler", "halton"], &out("d.exr"));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("--sampler") && e.contains("independent or sobol"),
        "{e}"
    );
    assert!(!e.contains("panicked"), "{e}");
    let o = luch(&[
        "render",
        "cornell",
        "--aov",
        "prim",
        "--sampler",
        "sobol",
        "--out",
        &out("p.npy"),
    ]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("--sampler does not apply to --aov"),
        "{e}"
    );
}
