//! Environment maps end to end: Mitsuba's `envmap` lookup reproduced (values Mitsuba 3.9.1
//! gave for a 4 × 3 map with scale and to_world), closed forms (a constant map equals the
//! constant background; a map with one bright texel equals a directional light of the
//! irradiance it delivers), and the TOML front end with its errors.

mod common;
use common::scene_builders::{mat, scene, shape, TestScene};
use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::path::render;
use luch::integrator::RenderSettings;
use luch::scene::compiled::CompiledScene;
use luch::scene::desc::{
    Affine, Background, DeltaLight, DirectionalLight, Geometry, IntegratorDesc, MaterialKind,
};
use luch::scene::envmap::{load_envmap, EnvImage, EnvMap};
use luch::scene::format::toml::{parse_scene_desc, rotation};
use luch_kernels::reference::envmap::{envmap_direction_ref, envmap_lookup_ref};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use std::sync::Arc;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-envmap-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write_exr(path: &Path, w: u32, h: u32, texels: &[[f32; 3]]) {
    let raw: Vec<f32> = texels.iter().flatten().copied().collect();
    image::Rgb32FImage::from_raw(w, h, raw)
        .unwrap()
        .save(path)
        .unwrap();
}

fn map(image: EnvImage, scale: f32, linear: [[f64; 3]; 3]) -> EnvMap {
    EnvMap {
        file: "test".into(),
        image: Arc::new(image),
        scale,
        to_world: Affine {
            linear,
            translation: [0.0; 3],
        },
    }
}

/// The 4 × 3 map texel (i, j) = (1 + i + 10 j, 0.5 + i/4, 2 + j), written as EXR, loaded, with
/// scale 1.5 and to_world = rotate((0.6, 0.8, 0), 50°): the radiance along seven directions
/// against Mitsuba 3.9.1's `eval` of the same file and parameters (scalar_rgb; printed to 6
/// decimals), to 2e-6 relative (f32 lookups on both sides).
#[test]
fn lookup_matches_mitsuba() {
    let dir = scratch("mitsuba");
    let texels: Vec<[f32; 3]> = (0..3)
        .flat_map(|j| {
            (0..4).map(move |i| {
                [
                    1.0 + i as f32 + 10.0 * j as f32,
                    0.5 + 0.25 * i as f32,
                    2.0 + j as f32,
                ]
            })
        })
        .collect();
    let path = dir.join("t.exr");
    write_exr(&path, 4, 3, &texels);
    let img = load_envmap(&path).unwrap();
    assert_eq!((img.width, img.height), (4, 3));
    assert_eq!(img.texels, texels);
    let r = rotation([0.6, 0.8, 0.0], 50.0);
    // Mitsuba's matrix for the same rotation.
    let mi = [
        [0.77138406, 0.17146197, 0.6128356],
        [0.17146197, 0.8714035, -0.45962667],
        [-0.6128356, 0.45962667, 0.6427876],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert!((r[i][j] - mi[i][j]).abs() < 1e-7);
        }
    }
    let m = map(img, 1.5, r);
    let cases: [([f64; 3], [f32; 3]); 7] = [
        (
            [0.3635365687791837, 0.8642994870975385, 0.3476025888326926],
            [4.592101, 0.990818, 3.212883],
        ),
        (
            [-0.7905711288724153, 0.5492416292166215, 0.27079682961376483],
            [16.26355, 1.85229, 4.035439],
        ),
        (
            [0.47329008766654224, 0.04573436977451626, 0.8797186256627313],
            [13.655792, 1.35943, 3.971807],
        ),
        (
            [
                -0.8226902888403765,
                -0.18198612974348136,
                -0.538573799240853,
            ],
            [25.461502, 1.608116, 5.052903],
        ),
        ([0.0, 1.0, 0.0], [7.623416, 1.056777, 3.489631]),
        ([0.0, -1.0, 0.0], [29.194656, 1.397741, 5.510369]),
        ([0.6, 0.0, -0.8], [19.663748, 0.901083, 4.755942]),
    ];
    for (d, want) in cases {
        let got = m.eval(d.map(|x| x as f32));
        for k in 0..3 {
            assert!(
                (got[k] - want[k]).abs() <= 2e-6 * want[k] + 1e-6,
                "{d:?}: {got:?} vs Mitsuba {want:?}"
            );
        }
    }
}

/// Bad images: a missing file, a corrupt one, a non-HDR extension, a negative and a NaN
/// texel: errors naming the file (and the texel).
#[test]
fn loader_errors_name_the_file() {
    let dir = scratch("loader");
    let e = load_envmap(&dir.join("none.exr")).unwrap_err().0;
    assert!(e.contains("none.exr: cannot open environment map"), "{e}");
    std::fs::write(dir.join("bad.exr"), b"not an exr").unwrap();
    let e = load_envmap(&dir.join("bad.exr")).unwrap_err().0;
    assert!(e.contains("bad.exr: cannot read environment map"), "{e}");
    let e = load_envmap(&dir.join("sky.jpg")).unwrap_err().0;
    assert!(
        e.contains("sky.jpg: an environment map must be an OpenEXR"),
        "{e}"
    );
    let mut t = vec![[1.0f32; 3]; 8];
    t[5] = [1.0, -0.5, 1.0];
    write_exr(&dir.join("neg.exr"), 4, 2, &t);
    let e = load_envmap(&dir.join("neg.exr")).unwrap_err().0;
    assert!(
        e.contains("neg.exr: texel (1, 1) is [1.0, -0.5, 1.0]"),
        "{e}"
    );
    t[5] = [f32::NAN, 1.0, 1.0];
    write_exr(&dir.join("nan.exr"), 4, 2, &t);
    let e = load_envmap(&dir.join("nan.exr")).unwrap_err().0;
    assert!(
        e.contains("nan.exr: texel (1, 1)") && e.contains("finite"),
        "{e}"
    );
    write_exr(&dir.join("row.exr"), 4, 1, &t[..4]);
    let e = load_envmap(&dir.join("row.exr")).unwrap_err().0;
    assert!(
        e.contains("row.exr: an environment map needs at least 1 x 2 texels"),
        "{e}"
    );
}

fn render_scene(
    d: &TestScene,
    max_depth: Option<u32>,
    seed: u64,
) -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
    let w = CompiledScene::from_desc(&d.desc).expect("valid scene");
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).expect("tracer");
    let integ = IntegratorDesc {
        max_depth,
        ..IntegratorDesc::default()
    };
    let mut s = RenderSettings::from_file(&d.film, &integ);
    s.seed = seed;
    let r = render(&w, tracer.as_ref(), &s, None).expect("render");
    (
        r.film.mean(),
        r.film
            .variance_of_mean()
            .expect("this film's sums are per-pixel samples"),
    )
}

/// A unit diffuse sphere (ρ = 0.6, 0.4, 0.25) filling the whole view, lit by a uniform
/// environment L: every point's radiance is exactly ρ·L at any depth (a convex object alone:
/// every reflected ray escapes). The constant background's estimator is exact (cosine
/// sampling's weight is ρ; nothing is light-sampled): every pixel equals ρ·L to f32 rounding.
/// A constant map (light-sampled, MIS against BSDF sampling) must give the same within noise:
/// the image mean within 5 standard errors (from the film's own variance) and 2e-3, and every
/// 4 × 4 block within 5.
#[test]
fn constant_map_equals_the_constant_background() {
    let l = [0.8f32, 1.2, 2.0];
    let rho = [0.6f32, 0.4, 0.25];
    let mut d = scene([0.0, 0.0, 1.5], [0.0, 0.0, 0.0], 40.0, 16, 256);
    d.materials.push(mat(
        "ball",
        MaterialKind::Diffuse { reflectance: rho },
        [0.0; 3],
    ));
    d.shapes
        .push(shape("ball", 0, Geometry::Sphere, Affine::IDENTITY));
    let want: [f64; 3] = std::array::from_fn(|c| rho[c] as f64 * l[c] as f64);
    for depth in [Some(2), None] {
        d.background = Background::Constant(l);
        let (img, _) = render_scene(&d, depth, 3);
        for p in &img {
            for c in 0..3 {
                assert!(
                    (p[c] as f64 - want[c]).abs() <= 1e-6 * want[c],
                    "{p:?} vs {want:?}"
                );
            }
        }
        // An odd resolution and a rotation, so texel edges fall anywhere.
        let r = rotation([0.3, 1.0, 0.2], 37.0);
        d.background = Background::Map(map(EnvImage::constant(7, 5, l), 1.0, r));
        let (img, var) = render_scene(&d, depth, 3);
        let n = img.len() as f64;
        for c in 0..3 {
            let mean = img.iter().map(|p| p[c] as f64).sum::<f64>() / n;
            let se = (var.iter().map(|v| v[c]).sum::<f64>()).sqrt() / n;
            assert!(se > 0.0 && se < 1e-3 * want[c], "channel {c}: se {se}");
            assert!(
                (mean - want[c]).abs() < 5.0 * se && (mean - want[c]).abs() < 2e-3 * want[c],
                "depth {depth:?} channel {c}: {mean} vs {} (se {se})",
                want[c]
            );
            for by in 0..4 {
                for bx in 0..4 {
                    let idx = (0..16).map(|k| (by * 4 + k / 4) * 16 + bx * 4 + k % 4);
                    let (mut s, mut v) = (0.0, 0.0);
                    for i in idx {
                        s += img[i][c] as f64 - want[c];
                        v += var[i][c];
                    }
                    assert!(s.abs() < 5.0 * v.sqrt(), "block ({bx}, {by}) channel {c}");
                }
            }
        }
    }
}

/// ∫ f(s, t) · 2π² sin(πt) ds dt over the cells around texel (i, j) (the tent of its bilinear
/// footprint), by the midpoint rule with n × n points per cell: ∫ f dω in the map's frame.
fn integrate_tent(
    w: usize,
    h: usize,
    i: usize,
    j: usize,
    n: usize,
    f: &dyn Fn(f64, f64) -> f64,
) -> f64 {
    let (nx, ny) = (w, h - 1);
    let mut sum = 0.0;
    for cj in [j as i64 - 1, j as i64] {
        if cj < 0 || cj >= ny as i64 {
            continue;
        }
        for ci in [(i + nx - 1) % nx, i] {
            for b in 0..n {
                let t = (cj as f64 + (b as f64 + 0.5) / n as f64) / ny as f64;
                for a in 0..n {
                    let s = (ci as f64 + (a as f64 + 0.5) / n as f64) / nx as f64;
                    sum += f(s, t) * 2.0 * PI * PI * (PI * t).sin();
                }
            }
        }
    }
    sum / (n * n * nx * ny) as f64
}

/// One bright texel ≈ a directional light. A 96 × 49 map, black but texel (26, 14) of
/// V = (400, 300, 200), scale 0.5, rotated; a diffuse floor (ρ = 0.5, an upward disk of radius
/// 50) seen from above. The floor's radiance is exactly ρ/π · E with E = ∫ L(ω) (n·ω) dω over
/// the texel's bilinear footprint (2 × 2 cells; computed here in f64 from the twin's lookup,
/// 200² points a cell). The directional light along the texel's centre direction ω₀ with the
/// footprint's flux Φ = ∫ L dω (same quadrature) gives ρ/π · Φ (n·ω₀); the two agree to
/// |E − Φ n·ω₀| / E, derived here (< 0.4 % at this texel size: 3.75°). Asserted: the map's render
/// matches ρ/π·E (mean within 5 standard errors and 0.3 %), the directional render matches
/// ρ/π·Φ(n·ω₀) to 1e-5 (its estimator is exact), and the two renders agree to the derived
/// bound plus the noise.
#[test]
fn one_bright_texel_is_a_directional_light() {
    let (w, h, ti, tj) = (96usize, 49usize, 26usize, 14usize);
    let v = [400.0f32, 300.0, 200.0];
    let scale = 0.5f32;
    let mut texels = vec![[0.0f32; 3]; w * h];
    texels[tj * w + ti] = v;
    let r = rotation([0.2, 1.0, -0.4], 30.0);
    let rt =
        |d: [f64; 3]| -> [f64; 3] { std::array::from_fn(|i| (0..3).map(|k| r[i][k] * d[k]).sum()) };
    let n_local: [f64; 3] = std::array::from_fn(|j| r[1][j]); // Rᵀ·(0, 1, 0)
    let image = EnvImage::new(w, h, texels.clone(), "one texel").unwrap();
    let quad = |c: usize, with_cos: bool| -> f64 {
        integrate_tent(w, h, ti, tj, 200, &|s, t| {
            let l = envmap_lookup_ref(&texels, w, h, s, t)[c] * scale as f64;
            if with_cos {
                let d = envmap_direction_ref(s, t, w);
                l * (0..3).map(|k| d[k] * n_local[k]).sum::<f64>().max(0.0)
            } else {
                l
            }
        })
    };
    let e: [f64; 3] = std::array::from_fn(|c| quad(c, true));
    let phi: [f64; 3] = std::array::from_fn(|c| quad(c, false));
    // The texel's centre direction, world.
    let w0 = rt(envmap_direction_ref(
        (ti as f64 + 0.5) / w as f64 - 0.5 / w as f64,
        tj as f64 / (h - 1) as f64,
        w,
    ));
    let cos0 = w0[1];
    assert!(cos0 > 0.2, "the texel must light the floor (cos {cos0})");
    let approx = (e[0] - phi[0] * cos0).abs() / e[0];
    assert!(approx < 4e-3, "footprint vs directional: {approx}");

    let rho = 0.5f32;
    let mut d = scene([0.0, 1.0, 0.0], [0.0, 0.0, 0.01], 30.0, 16, 256);
    d.camera.up = [0.0, 0.0, -1.0];
    d.materials.push(mat(
        "floor",
        MaterialKind::Diffuse {
            reflectance: [rho; 3],
        },
        [0.0; 3],
    ));
    // The unit disk (normal +z) turned to face +y, radius 50.
    let up = Affine {
        linear: [[50.0, 0.0, 0.0], [0.0, 0.0, 50.0], [0.0, -50.0, 0.0]],
        translation: [0.0; 3],
    };
    d.shapes.push(shape("floor", 0, Geometry::Disk, up));
    d.background = Background::Map(map(image, scale, r));
    let (img, var) = render_scene(&d, Some(2), 5);
    let n = img.len() as f64;
    let mut env_mean = [0.0; 3];
    for c in 0..3 {
        let want = rho as f64 / PI * e[c];
        let mean = img.iter().map(|p| p[c] as f64).sum::<f64>() / n;
        let se = var.iter().map(|v| v[c]).sum::<f64>().sqrt() / n;
        assert!(
            (mean - want).abs() < 5.0 * se && (mean - want).abs() < 3e-3 * want,
            "channel {c}: {mean} vs rho/pi E = {want} (se {se})"
        );
        env_mean[c] = mean;
    }
    d.background = Background::Constant([0.0; 3]);
    d.delta_lights
        .push(DeltaLight::Directional(DirectionalLight {
            direction: w0.map(|x| -x),
            irradiance: std::array::from_fn(|c| phi[c] as f32),
        }));
    let (img, _) = render_scene(&d, Some(2), 5);
    for c in 0..3 {
        let want = rho as f64 / PI * phi[c] * cos0;
        for p in &img {
            assert!(
                (p[c] as f64 - want).abs() <= 1e-5 * want,
                "{} vs {want}",
                p[c]
            );
        }
        let rel = (env_mean[c] - want).abs() / want;
        println!("channel {c}: cos θ0 {cos0:.4}, |E − Φ cos θ0|/E {approx:.2e}, env vs directional {rel:.2e}");
        assert!(
            rel < approx + 3e-3,
            "channel {c}: env {} vs directional {want}",
            env_mean[c]
        );
    }
}

fn toml_scene(background: &str) -> String {
    format!(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.m]\ntype = \"diffuse\"\nreflectance = 0.5\n\
         [[shapes]]\nmaterial = \"m\"\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n[background]\n{background}"
    )
}

fn toml_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba")
}

/// `[background] map = FILE` with `scale` and a rotation `transform`; the map is the test
/// sky, looked up as Mitsuba would.
#[test]
fn toml_background_map() {
    let d = parse_scene_desc(
        "t.toml",
        &toml_scene(
            "map = \"envmaps/sky.hdr\"\nscale = 2\ntransform = [{ rotate = { axis = [0, 1, 0], angle = 90 } }]\n",
        ),
        &toml_dir(),
    )
    .unwrap();
    let Background::Map(m) = &d.background else {
        panic!("not a map: {:?}", d.background)
    };
    assert_eq!((m.image.width, m.image.height, m.scale), (32, 16, 2.0));
    assert_eq!(m.file, toml_dir().join("envmaps/sky.hdr"));
    // Straight up: row 0 (0.25, 0.449219, 0.898438), times 2, whatever the rotation about y.
    let up = m.eval([0.0, 1.0, 0.0]);
    for (g, want) in up.iter().zip([0.25f32, 0.44921875, 0.8984375]) {
        assert!((g - 2.0 * want).abs() < 1e-6, "{up:?}");
    }
    // The sun: texel (9, 3) is at u = 9.5/32 + 1/64, v = 3/15 in the map's frame; the map
    // turned 90° about +y puts local direction l at R·l.
    let l = envmap_direction_ref(9.0 / 32.0, 3.0 / 15.0, 32);
    let r = rotation([0.0, 1.0, 0.0], 90.0);
    let wd: [f32; 3] = std::array::from_fn(|i| (0..3).map(|k| r[i][k] * l[k]).sum::<f64>() as f32);
    let sun = m.eval(wd);
    assert!((sun[0] - 240.0).abs() < 1e-3, "{sun:?}");
    let w = CompiledScene::from_desc(&d).unwrap();
    assert!(w.features.env_map && w.features.background);
}

/// TOML errors: missing file, bad scale, a transform that is not a rotation (scale, or a
/// translate), mixing map with color, scale without map: each names the file, line and key.
#[test]
fn toml_background_map_errors() {
    let err = |bg: &str| {
        parse_scene_desc("t.toml", &toml_scene(bg), &toml_dir())
            .unwrap_err()
            .0
    };
    let e = err("map = \"envmaps/none.exr\"\n");
    assert!(
        e.starts_with("t.toml:14:7: background.map: ")
            && e.contains("none.exr: cannot open environment map"),
        "{e}"
    );
    let e = err("map = \"envmaps/sky.hdr\"\nscale = -1\n");
    assert!(e.starts_with("t.toml:15:9: background.scale: "), "{e}");
    let e = err("map = \"envmaps/sky.hdr\"\ntransform = [{ scale = 2 }]\n");
    assert!(
        e.starts_with("t.toml:15:13: background.transform: ") && e.contains("must be a rotation"),
        "{e}"
    );
    let e = err("map = \"envmaps/sky.hdr\"\ntransform = [{ translate = [1, 0, 0] }]\n");
    assert!(
        e.contains("background.transform: an environment map takes rotations only"),
        "{e}"
    );
    let e = err("map = \"envmaps/sky.hdr\"\ncolor = [1, 1, 1]\n");
    assert!(
        e.contains("background.color: give either map or color"),
        "{e}"
    );
    let e = err("color = [1, 1, 1]\nscale = 2\n");
    assert!(
        e.contains("background.scale: only an environment map"),
        "{e}"
    );
    let e = err("map = 3\n");
    assert!(e.starts_with("t.toml:14:7: background.map: "), "{e}");
}

/// An environment map with an infinite plane is refused at compile time (its shadow rays end
/// beyond the scene's bounding sphere, which a plane does not have).
#[test]
fn an_environment_map_needs_a_bounded_scene() {
    let mut d = scene([0.0, 1.0, 5.0], [0.0; 3], 40.0, 8, 1);
    d.materials.push(mat(
        "m",
        MaterialKind::Diffuse {
            reflectance: [0.5; 3],
        },
        [0.0; 3],
    ));
    d.shapes
        .push(shape("ground", 0, Geometry::Plane, Affine::IDENTITY));
    d.background = Background::Map(map(
        EnvImage::constant(4, 2, [1.0; 3]),
        1.0,
        Affine::IDENTITY.linear,
    ));
    let e = CompiledScene::from_desc(&d.desc).unwrap_err().0;
    assert!(
        e.contains("an environment map needs a bounded scene"),
        "{e}"
    );
}
