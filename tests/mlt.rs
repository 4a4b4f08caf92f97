//! Metropolis light transport (issue 16 item 2): the primary-sample-space sampler's mechanics
//! (large steps are fresh uniform numbers, a rejection restores the state exactly, lazy
//! coordinates equal eager updating bit for bit), unbiasedness against the Mitsuba references
//! (Cornell box, shared data set; glass scene, tests/data) with the start-up error of the
//! bootstrap normalisation stated and bounded, and bit-identical images for 1 and 2 threads.

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::film::read_image;
use luch::integrator::mlt::{
    self, fresh_uniform, large_step_key, perturbation, wrap, MltReport, MltSampler,
};
use luch::integrator::RenderSettings;
use luch::load_scene;
use luch::scene::desc::IntegratorKind;
use luch::scene::CompiledScene;
use std::path::{Path, PathBuf};

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .to_str()
        .unwrap()
        .to_string()
}

fn scene(name: &str, w: u32, h: u32) -> (CompiledScene, RenderSettings) {
    let (world, mut s) = load_scene(&repo(name)).unwrap();
    s.width = w;
    s.height = h;
    s.threads = Some(2);
    s.integrator = IntegratorKind::Mlt;
    (world, s)
}

fn render_mlt(w: &CompiledScene, s: &RenderSettings) -> (Vec<[f32; 3]>, MltReport) {
    let (tracer, _) = make_tracer(w, TracerKind::Auto).unwrap();
    let (r, rep) = mlt::render_report(w, tracer.as_ref(), s, None).unwrap();
    assert_eq!(r.stats.non_finite, 0);
    assert_eq!(r.film.spp, s.spp);
    (r.film.mean(), rep)
}

/// A tiny deterministic generator for the access patterns (not the renderer's).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

// ---------------------------------------------------------------------------------------------
// The sampler

#[test]
fn a_large_step_gives_fresh_uniform_numbers() {
    let (chain, start) = (0x1234_5678, 0x9abc_def0);
    let mut s = MltSampler::new(chain, start, 0.01, 0.3);
    // The start state is the fresh vector of the start key.
    for i in 0..32 {
        assert_eq!(s.get(i).to_bits(), fresh_uniform(start, i).to_bits());
    }
    // Some accepted small steps, then large steps: every coordinate read is the large step's
    // fresh number, whatever the state was.
    let mut values = Vec::new();
    for it in 0..4000 {
        let large = it % 4 == 3;
        s.start_iteration_with(large);
        for i in 0..8 {
            let v = s.get(i);
            if large {
                let key = large_step_key(chain, s.iteration());
                assert_eq!(v.to_bits(), fresh_uniform(key, i).to_bits());
                assert_ne!(v.to_bits(), s.state_value(i).to_bits());
                values.push(v as f64);
            }
        }
        if it % 2 == 0 {
            s.accept();
        } else {
            s.reject();
        }
    }
    // Uniform on [0, 1): Kolmogorov–Smirnov at the 0.1 % level (8000 values).
    values.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = values.len() as f64;
    let d = values
        .iter()
        .enumerate()
        .map(|(k, &x)| ((k + 1) as f64 / n - x).max(x - k as f64 / n))
        .fold(0.0, f64::max);
    assert!(d < 1.95 / n.sqrt(), "KS statistic {d} for {n} values");
    assert!(values.iter().all(|&x| (0.0..1.0).contains(&x)));
    // The chain's own large-step decision: about 30 % of 20,000 iterations (±5σ).
    let mut large = 0;
    for _ in 0..20_000 {
        s.start_iteration();
        large += s.is_large_step() as u32;
        s.reject();
    }
    let sd = (20_000.0f64 * 0.3 * 0.7).sqrt();
    assert!(
        (large as f64 - 6000.0).abs() < 5.0 * sd,
        "{large} large steps"
    );
}

#[test]
fn a_rejected_proposal_restores_exactly_the_previous_vector() {
    let mut s = MltSampler::new(7, 11, 0.05, 0.3);
    let mut r = Lcg(3);
    for it in 0..3000 {
        let before: Vec<u32> = (0..40).map(|i| s.state_value(i).to_bits()).collect();
        s.start_iteration_with(r.next() < 0.3);
        let mut changed = false;
        for i in 0..40 {
            if r.next() < 0.5 {
                changed |= s.get(i).to_bits() != before[i as usize];
            }
        }
        if it % 3 == 0 {
            s.accept();
            continue;
        }
        s.reject();
        let after: Vec<u32> = (0..40).map(|i| s.state_value(i).to_bits()).collect();
        assert_eq!(
            before, after,
            "iteration {it}: the state changed on rejection"
        );
        // The next proposal starts from the restored values.
        s.start_iteration_with(false);
        let g = s.iteration();
        for i in 0..40 {
            let want = wrap(
                f32::from_bits(before[i as usize]),
                perturbation(7, g, i, 0.05),
            );
            assert_eq!(s.get(i).to_bits(), want.to_bits());
        }
        s.reject();
        assert!(changed || it < 3, "proposals must change some coordinate");
    }
}

#[test]
fn lazy_coordinates_equal_eager_updating() {
    // Eager: every coordinate proposed at every iteration (fresh numbers for a large step,
    // the wrapped perturbation for a small one), kept on acceptance. Lazy: the sampler, whose
    // coordinates are read at random, some not for hundreds of iterations.
    const N: u32 = 48;
    let (chain, start, sigma) = (0xdead_beef, 0x0bad_cafe, 0.02);
    let mut lazy = MltSampler::new(chain, start, sigma, 0.25);
    let mut x: Vec<f32> = (0..N).map(|i| fresh_uniform(start, i)).collect();
    let mut r = Lcg(99);
    let mut compared = 0u64;
    for _ in 0..20_000 {
        lazy.start_iteration();
        let g = lazy.iteration();
        let proposal: Vec<f32> = (0..N)
            .map(|i| {
                if lazy.is_large_step() {
                    fresh_uniform(large_step_key(chain, g), i)
                } else {
                    wrap(x[i as usize], perturbation(chain, g, i, sigma))
                }
            })
            .collect();
        // Low coordinates read often, high ones rarely.
        for i in 0..N {
            if r.next() < 0.9f64.powi(i as i32) {
                assert_eq!(lazy.get(i).to_bits(), proposal[i as usize].to_bits());
                compared += 1;
            }
        }
        if r.next() < 0.6 {
            lazy.accept();
            x = proposal;
        } else {
            lazy.reject();
        }
        if r.next() < 0.05 {
            for i in 0..N {
                assert_eq!(lazy.state_value(i).to_bits(), x[i as usize].to_bits());
            }
        }
    }
    assert!(compared > 100_000, "{compared}");
}

// ---------------------------------------------------------------------------------------------
// References

fn shared_cornell() -> Option<PathBuf> {
    let shared = std::env::var_os("LUCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let p = shared.join("data/cornell");
    p.join("cornell_box_ref.exr").is_file().then_some(p)
}

/// A reference averaged down by k × k blocks (box filter).
fn downsample(img: &[[f32; 3]], w: usize, k: usize) -> Vec<[f64; 3]> {
    let h = img.len() / w;
    let (sw, sh) = (w / k, h / k);
    let kk = (k * k) as f64;
    let mut m = vec![[0.0; 3]; sw * sh];
    for y in 0..h {
        for x in 0..w {
            for c in 0..3 {
                m[(y / k) * sw + x / k][c] += img[y * w + x][c] as f64 / kk;
            }
        }
    }
    m
}

fn luminance(c: [f64; 3]) -> f64 {
    0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]
}

/// MLT at `spp` mutations per pixel against the reference `m`: the image mean within `tol`
/// per channel; the normalisation b (= the luminance of the image mean) within 5 of its own
/// standard errors of the reference's plus `tol_b`; its stated start-up error below
/// `max_b_err`; 4 × 4-pixel regions' relative error below `region_tol` (RMS over regions).
#[allow(clippy::too_many_arguments)]
fn check_against(
    name: &str,
    w: &CompiledScene,
    s: &RenderSettings,
    m: &[[f64; 3]],
    spp: u32,
    tol: f64,
    max_b_err: f64,
    region_tol: f64,
) {
    let mut s = s.clone();
    s.spp = spp;
    s.seed = 1;
    let (img, rep) = render_mlt(w, &s);
    let np = img.len() as f64;
    let mean_ref: Vec<f64> = (0..3)
        .map(|c| m.iter().map(|p| p[c]).sum::<f64>() / np)
        .collect();
    let lref = luminance([mean_ref[0], mean_ref[1], mean_ref[2]]);
    println!(
        "{name}: {} chains, {} bootstrap, acceptance {:.3}; b {:.6} ± {:.2e} (relative), reference {lref:.6}: {:+.4}",
        rep.chains,
        rep.bootstrap,
        rep.acceptance,
        rep.b,
        rep.b_rel_error,
        rep.b / lref - 1.0
    );
    assert!(
        rep.b_rel_error < max_b_err,
        "{name}: start-up error {} above {max_b_err}",
        rep.b_rel_error
    );
    assert!(
        (rep.b / lref - 1.0).abs() < 5.0 * rep.b_rel_error + 0.002,
        "{name}: b {} vs the reference's {lref}",
        rep.b
    );
    for c in 0..3 {
        let mi = img.iter().map(|p| p[c] as f64).sum::<f64>() / np;
        let rel = (mi - mean_ref[c]) / mean_ref[c];
        println!(
            "{name} channel {c}: mean {mi:.5} vs reference {:.5}: {rel:+.4}",
            mean_ref[c]
        );
        assert!(rel.abs() < tol, "{name} channel {c}: {rel:+.4}");
    }
    let wpx = s.width as usize;
    let a = downsample(&img, wpx, 4);
    let r = downsample(
        &m.iter()
            .map(|p| p.map(|x| x as f32))
            .collect::<Vec<[f32; 3]>>(),
        wpx,
        4,
    );
    let mut sq = 0.0;
    for (p, q) in a.iter().zip(&r) {
        let (lp, lq) = (luminance(*p), luminance(*q));
        sq += ((lp - lq) / (lq + 0.01)).powi(2);
    }
    let rms = (sq / a.len() as f64).sqrt();
    println!("{name}: RMS relative error of 4×4 regions {rms:.4}");
    assert!(rms < region_tol, "{name}: regions' RMS error {rms}");
}

#[test]
fn cornell_matches_the_mitsuba_reference() {
    let Some(dir) = shared_cornell() else {
        println!("SKIPPED: ../shared/data/cornell (Mitsuba reference) not found beside the repo");
        return;
    };
    let (rw, rh, px) = read_image(&dir.join("cornell_box_ref.exr")).unwrap();
    assert_eq!((rw, rh), (512, 512));
    let m = downsample(&px, 512, 8);
    let (w, s) = scene("scenes/cornell.toml", 64, 64);
    // The default 100,000 bootstrap samples: b's relative standard error is ~1.2e-3 here, so
    // the start-up error of the image's scale is bounded well below the 1 % of the issue.
    check_against("cornell", &w, &s, &m, 32, 0.01, 0.0025, 0.10);
}

#[test]
fn glass_scene_matches_its_reference() {
    let (rw, rh, px) = read_image(Path::new(&repo("tests/data/glass_ref_128.exr"))).unwrap();
    assert_eq!((rw, rh), (128, 128));
    let m = downsample(&px, 128, 2);
    let (w, mut s) = scene("scenes/glass.toml", 64, 64);
    // The caustics make f vary more than on the Cornell box: 300,000 bootstrap samples bound
    // the start-up error of the scale to ~0.3 %.
    s.mlt.bootstrap = 300_000;
    check_against("glass", &w, &s, &m, 32, 0.01, 0.0035, 0.15);
}

#[test]
fn images_are_bit_identical_for_1_and_2_threads() {
    let (w, mut s) = scene("scenes/glass.toml", 40, 32);
    s.spp = 8;
    s.mlt.chains = 100;
    s.mlt.bootstrap = 4000;
    s.threads = Some(1);
    let (base, rep) = render_mlt(&w, &s);
    assert!(base.iter().any(|p| p[0] > 0.0));
    assert!(rep.acceptance > 0.0 && rep.acceptance < 1.0);
    for (threads, wave) in [(2, 4096), (2, 7), (1, 33)] {
        let mut s = s.clone();
        s.threads = Some(threads);
        s.wave_paths = wave;
        let (img, r) = render_mlt(&w, &s);
        assert_eq!(r, rep);
        assert!(img == base, "{threads} threads, wave {wave}: image differs");
    }
    // Another seed is another image.
    s.seed = 5;
    assert!(render_mlt(&w, &s).0 != base);
}

#[test]
fn unsupported_scenes_and_options_are_refused_with_the_reason() {
    let (w, mut s) = scene("scenes/cornell.toml", 16, 16);
    s.spp = 1;
    s.mlt.bootstrap = 100;
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let err = |s: &RenderSettings| match mlt::render(&w, tracer.as_ref(), s, None) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("must be refused"),
    };
    let mut s1 = s.clone();
    s1.filter = luch::scene::desc::Filter::Tent { radius: 1.0 };
    let e = err(&s1);
    assert!(
        e.contains("cornell.toml") && e.contains("mlt splats") && e.contains("box pixel filter"),
        "{e}"
    );
    let mut s2 = s.clone();
    s2.hide_emitters = true;
    assert!(err(&s2).contains("mlt does not support hide_emitters"));
    let mut s3 = s.clone();
    s3.mlt.large_step = 1.5;
    assert!(err(&s3).contains("large_step 1.5 must be in [0, 1]"));
    let mut s4 = s.clone();
    s4.first_sample = 1;
    s4.spp = 2;
    assert!(err(&s4).contains("--samples"));
}

#[test]
fn scene_files_select_mlt_with_its_keys() {
    let dir = std::env::temp_dir().join(format!("luch_mlt_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let base = std::fs::read_to_string(repo("scenes/cornell.toml")).unwrap();
    let cornell_dir = repo("scenes");
    let with = |integrator: &str| {
        let text = base.replace(
            "[integrator]\ntype = \"path\"",
            &format!("[integrator]\n{integrator}"),
        );
        // Relative mesh paths resolve beside the file: keep it in scenes/'s terms.
        let text = text.replace("\"meshes/", &format!("\"{cornell_dir}/meshes/"));
        let p = dir.join("s.toml");
        std::fs::write(&p, text).unwrap();
        load_scene(p.to_str().unwrap()).map(|(_, s)| s)
    };
    let s = with("type = \"mlt\"\nchains = 64\nlarge_step = 0.5\nsigma = 0.02\nbootstrap = 1000")
        .unwrap();
    assert_eq!(s.integrator, IntegratorKind::Mlt);
    assert_eq!(
        (s.mlt.chains, s.mlt.large_step, s.mlt.sigma, s.mlt.bootstrap),
        (64, 0.5, 0.02, 1000)
    );
    assert_eq!(s.rr_depth, 5);
    let e = with("type = \"path\"\nchains = 64")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("chains") && e.contains("only used by type = \"mlt\""),
        "{e}"
    );
    let e = with("type = \"mlt\"\nlarge_step = 2")
        .unwrap_err()
        .to_string();
    assert!(e.contains("large_step") && e.contains("[0, 1]"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mitsuba_pssmlt_maps_to_mlt() {
    let dir = std::env::temp_dir().join(format!("luch_mlt_xml_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let xml = |integrator: &str| {
        format!(
            r#"<scene version="3.0.0">
    {integrator}
    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <film type="hdrfilm">
            <integer name="width" value="8"/>
            <integer name="height" value="6"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="sphere">
        <float name="radius" value="1"/>
        <bsdf type="diffuse"/>
    </shape>
    <emitter type="point">
        <point name="position" x="0" y="3" z="3"/>
    </emitter>
</scene>
"#
        )
    };
    let load = |integrator: &str| {
        let p = dir.join("s.xml");
        std::fs::write(&p, xml(integrator)).unwrap();
        load_scene(p.to_str().unwrap()).map(|(_, s)| s)
    };
    let s = load(
        r#"<integrator type="pssmlt">
        <integer name="max_depth" value="6"/>
        <integer name="rr_depth" value="3"/>
        <float name="p_large" value="0.25"/>
        <integer name="luminance_samples" value="5000"/>
        <integer name="direct_samples" value="16"/>
    </integrator>"#,
    )
    .unwrap();
    assert_eq!(s.integrator, IntegratorKind::Mlt);
    assert_eq!((s.max_depth, s.rr_depth), (Some(6), 3));
    assert_eq!((s.mlt.large_step, s.mlt.bootstrap), (0.25, 5000));
    assert_eq!((s.mlt.chains, s.mlt.sigma), (1024, 0.01));
    let e = load(
        r#"<integrator type="pssmlt"><boolean name="bidirectional" value="false"/></integrator>"#,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("s.xml:2:") && e.contains("bidirectional = false"),
        "{e}"
    );
    let e = load(r#"<integrator type="pssmlt"><float name="p_large" value="1.5"/></integrator>"#)
        .unwrap_err()
        .to_string();
    assert!(e.contains("p_large 1.5"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn mlt_flags_override_the_file_and_are_refused_for_other_integrators() {
    use luch::integrator::settings::IntegratorFlags;
    let mut s = RenderSettings::default();
    let flags = IntegratorFlags {
        kind: Some(IntegratorKind::Mlt),
        mlt_chains: Some(77),
        mlt_large_step: Some(0.5),
        mlt_sigma: Some(0.03),
        mlt_bootstrap: Some(1234),
        ..IntegratorFlags::default()
    };
    flags.apply(&mut s).unwrap();
    assert_eq!(s.integrator, IntegratorKind::Mlt);
    assert_eq!(
        (s.mlt.chains, s.mlt.large_step, s.mlt.sigma, s.mlt.bootstrap),
        (77, 0.5, 0.03, 1234)
    );
    let mut p = RenderSettings::default();
    let e = IntegratorFlags {
        mlt_sigma: Some(0.03),
        ..IntegratorFlags::default()
    }
    .apply(&mut p)
    .unwrap_err()
    .to_string();
    assert_eq!(
        e,
        "--mlt-sigma applies only to the mlt integrator (--integrator mlt)"
    );
}
