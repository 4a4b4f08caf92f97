//! SDF shapes in scenes (issue 18): `[[shapes]] type = "sdf"` parses, sits in the BVH with
//! meshes and quadrics, renders what the analytic shape of the same form renders, a scene
//! without an SDF marches nothing, and a bad program is a clear error.

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::path::render;
use luch::load_scene;
use luch::scene::format::toml::parse_scene_desc;
use std::path::Path;

const HEAD: &str = r#"
[film]
width = 64
height = 48
spp = 16
[integrator]
type = "path"
max_depth = 4
[camera]
eye = [0, 2, 7]
look_at = [0, 1, 0]
up = [0, 1, 0]
fov = 40
[background]
color = 0.3
[materials.white]
type = "diffuse"
reflectance = 0.7
[materials.red]
type = "diffuse"
reflectance = [0.7, 0.1, 0.1]
[[lights]]
type = "point"
position = [3, 5, 4]
intensity = 40
[[shapes]]
type = "quad"
corner = [-5, 0, -5]
edge1 = [0, 0, 10]
edge2 = [10, 0, 0]
material = "white"
"#;

/// Held by every render of this file: the SDF march counter (debug builds) is process-wide, so
/// a test that reads it must not overlap another test's SDF render.
static RENDERS: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn render_text(text: &str) -> Vec<[f32; 3]> {
    let _one_at_a_time = RENDERS.lock().unwrap_or_else(|e| e.into_inner());
    render_text_unlocked(text)
}

/// [`render_text`] for a caller that holds `RENDERS`.
fn render_text_unlocked(text: &str) -> Vec<[f32; 3]> {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, text).unwrap();
    let (w, s) = load_scene(p.to_str().unwrap()).expect("scene loads");
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let mut s = s.clone();
    s.seed = 3;
    s.threads = Some(1);
    let r = render(&w, tracer.as_ref(), &s, None).unwrap();
    r.film.mean()
}

/// Per-pixel relative differences of two images (over the pixel's channel sum), sorted.
fn rel_diffs(a: &[[f32; 3]], b: &[[f32; 3]]) -> Vec<f64> {
    let mut d: Vec<f64> = a
        .iter()
        .zip(b)
        .map(|(x, y)| {
            let (sx, sy) = (x.iter().sum::<f32>() as f64, y.iter().sum::<f32>() as f64);
            (sx - sy).abs() / sx.max(sy).max(1e-3)
        })
        .collect();
    d.sort_by(f64::total_cmp);
    d
}

/// An SDF sphere and box against the analytic sphere and box of the same size, same seed:
/// camera rays and random numbers are the same, hits differ by < hit_eps (1e-4 of a unit
/// shape) and normals by ~1e-4 rad, so only silhouette pixels (where a camera sample falls
/// in the ε band) and paths that branch on those can differ. Measured (64×48, 16 spp): median
/// 0, p95 3.7e-5, max 5.1e-2 (a silhouette pixel), image means 1.6e-5 apart; the bounds are
/// ~30× that.
#[test]
fn sdf_shapes_render_as_the_analytic_ones() {
    let analytic = format!(
        "{HEAD}
[[shapes]]
type = \"sphere\"
center = [-1.2, 1, 0]
radius = 1
material = \"red\"
[[shapes]]
type = \"box\"
min = [0.5, 0, -0.5]
max = [1.5, 1, 0.5]
material = \"white\"
"
    );
    let sdf = format!(
        "{HEAD}
[[shapes]]
type = \"sdf\"
hit_eps = 1e-4
program = [{{ op = \"sphere\", radius = 1, center = [-1.2, 1, 0] }}]
material = \"red\"
[[shapes]]
type = \"sdf\"
hit_eps = 1e-4
program = [{{ op = \"box\", half = [0.5, 0.5, 0.5], center = [1, 0.5, 0] }}]
material = \"white\"
"
    );
    let a = render_text(&analytic);
    let b = render_text(&sdf);
    assert!(b.iter().flatten().all(|x| x.is_finite()));
    let d = rel_diffs(&a, &b);
    let n = d.len();
    let (med, p95, max) = (d[n / 2], d[n * 95 / 100], d[n - 1]);
    let mean = |img: &[[f32; 3]]| img.iter().flatten().map(|&x| x as f64).sum::<f64>();
    let rel_mean = (mean(&a) - mean(&b)).abs() / mean(&a);
    println!(
        "sdf vs analytic: median {med:.2e}, p95 {p95:.2e}, max {max:.2e}, mean rel {rel_mean:.2e}"
    );
    assert!(med <= 1e-4, "median {med}");
    assert!(p95 <= 1e-3, "p95 {p95}");
    assert!(max <= 0.5, "max {max}");
    assert!(rel_mean <= 5e-4, "image mean differs by {rel_mean}");
}

/// Per-part materials (`part_materials`): one SDF shape, a union of two spheres whose parts
/// name red and blue, renders as two SDF shapes of those materials (the same seed: only the
/// march's ε-level differences remain); without `part_materials` it is all the shape's white.
#[test]
fn sdf_parts_shade_with_their_own_materials() {
    let blue = "[materials.blue]\ntype = \"diffuse\"\nreflectance = [0.1, 0.1, 0.7]\n";
    let union = |parts: &str| {
        format!(
            "{HEAD}{blue}
[[shapes]]
type = \"sdf\"
material = \"white\"
{parts}
program = [
  {{ op = \"sphere\", radius = 0.9, center = [-1.1, 1, 0], part = 1 }},
  {{ op = \"sphere\", radius = 0.9, center = [1.1, 1, 0], part = 2 }},
  {{ op = \"union\" }},
]
"
        )
    };
    let separate = format!(
        "{HEAD}{blue}
[[shapes]]
type = \"sdf\"
material = \"red\"
program = [{{ op = \"sphere\", radius = 0.9, center = [-1.1, 1, 0] }}]
[[shapes]]
type = \"sdf\"
material = \"blue\"
program = [{{ op = \"sphere\", radius = 0.9, center = [1.1, 1, 0] }}]
"
    );
    let parts = render_text(&union("part_materials = [\"white\", \"red\", \"blue\"]"));
    let two = render_text(&separate);
    let d = rel_diffs(&parts, &two);
    let n = d.len();
    let (med, p95) = (d[n / 2], d[n * 95 / 100]);
    println!("parts vs two shapes: median {med:.2e}, p95 {p95:.2e}");
    assert!(med <= 1e-4 && p95 <= 1e-3, "median {med}, p95 {p95}");
    // The sphere centres' pixels (64x48, camera at (0, 2, 7) towards (0, 1, 0)): left red,
    // right blue; without part_materials both are the shape's white (grey: r = g = b).
    let px = |img: &[[f32; 3]], x: usize, y: usize| img[y * 64 + x];
    let (l, r) = (px(&parts, 19, 26), px(&parts, 44, 26));
    assert!(
        l[0] > 3.0 * l[2] && r[2] > 3.0 * r[0],
        "left {l:?} right {r:?}"
    );
    let white = render_text(&union(""));
    let w = px(&white, 19, 26);
    assert!((w[0] - w[2]).abs() <= 0.05 * w[0], "{w:?}");
    // An unknown material name is an error naming it.
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, union("part_materials = [\"white\", \"nope\"]")).unwrap();
    let e = load_scene(p.to_str().unwrap()).unwrap_err().to_string();
    assert!(
        e.contains("part_materials") && e.contains("\"nope\""),
        "{e}"
    );
}

/// A mesh, a quadric and bounded and unbounded SDFs (a torus, a smooth union, a capsule
/// minus a sphere, an SDF plane) in one tree: renders with no NaN, and the torus is there
/// (its centre pixel sees the floor through the hole, its ring pixel sees red). With debug
/// assertions (the test profile) the SDF march counter shows that a scene without an SDF
/// marches nothing.
// Reads the kernel counters, which exist only with debug assertions (the test profile): a
// release test build leaves this test out rather than failing to compile.
#[cfg(debug_assertions)]
#[test]
fn mixed_scene_and_only_what_is_needed() {
    let mixed = format!(
        "{HEAD}
[[shapes]]
type = \"cylinder\"
base = [-2.5, 0, -1]
top = [-2.5, 1.5, -1]
radius = 0.3
material = \"white\"
[[shapes]]
type = \"sdf\"
program = [{{ op = \"torus\", major = 0.8, minor = 0.25, center = [0, 1, 0] }}]
material = \"red\"
[[shapes]]
type = \"sdf\"
program = [
  {{ op = \"sphere\", radius = 0.4, center = [2, 0.4, 0] }},
  {{ op = \"round_box\", half = [0.3, 0.6, 0.3], radius = 0.1, center = [2, 0.6, 0.5] }},
  {{ op = \"smooth_union\", k = 0.3 }},
  {{ op = \"capsule\", a = [-1, 0.3, 1.5], b = [1, 0.3, 1.5], radius = 0.2 }},
  {{ op = \"sphere\", radius = 0.25, center = [0, 0.3, 1.5] }},
  {{ op = \"difference\" }},
  {{ op = \"union\" }},
]
material = \"white\"
[[shapes]]
type = \"sdf\"
program = [{{ op = \"plane\", normal = [0, 0, 1], offset = 3 }}]
material = \"white\"
"
    );
    // No other test of this file renders (and marches) while the counter is read.
    let _counting = RENDERS.lock().unwrap_or_else(|e| e.into_inner());
    #[cfg(debug_assertions)]
    let _ = luch::accel::counters::take_sdf();
    let img = render_text_unlocked(&mixed);
    #[cfg(debug_assertions)]
    assert!(luch::accel::counters::take_sdf() > 0);
    assert!(img.iter().flatten().all(|x| x.is_finite()));
    let plain = render_text_unlocked(HEAD);
    #[cfg(debug_assertions)]
    assert_eq!(
        luch::accel::counters::take_sdf(),
        0,
        "SDF code ran in a scene without one"
    );
    // The torus's ring crosses the image centre column (32) a little above and below the
    // centre; it is red (r ≫ g) where the plain scene there is not.
    let red = |p: [f32; 3]| p[0] > 2.0 * p[1] + 1e-3;
    let col: Vec<usize> = (0..48).filter(|&y| red(img[y * 64 + 32])).collect();
    assert!(!col.is_empty(), "no red torus pixel in the centre column");
    assert!(col.iter().all(|&y| !red(plain[y * 64 + 32])));
}

#[test]
fn bad_programs_are_clear_errors() {
    let cases = [
        (
            "program = [{ op = \"union\" }]",
            "combines fewer than 2 values",
        ),
        ("program = [{ op = \"blob\" }]", "sdf op"),
        (
            "program = [{ op = \"sphere\", radius = 1 }, { op = \"sphere\", radius = 1 }]",
            "leaves 2 values",
        ),
        ("program = [{ op = \"sphere\", radius = -1 }]", "radius"),
        (
            "program = [{ op = \"glyphs\", radius = 0.5 }]",
            "needs segments or arcs",
        ),
        (
            "program = [{ op = \"sphere\", radius = 1, size = 2 }]",
            "size",
        ),
    ];
    for (prog, want) in cases {
        let text = format!("{HEAD}\n[[shapes]]\ntype = \"sdf\"\nmaterial = \"red\"\n{prog}\n");
        let e = parse_scene_desc("t.toml", &text, Path::new("."))
            .expect_err(prog)
            .0;
        assert!(e.starts_with("t.toml:"), "{e}");
        assert!(e.contains(want), "{prog}: {e}");
    }
    // A non-similarity transform is refused when the world is built.
    let text = format!(
        "{HEAD}\n[[shapes]]\ntype = \"sdf\"\nmaterial = \"red\"\nprogram = [{{ op = \"sphere\", radius = 1 }}]\ntransform = [{{ scale = [1, 2, 1] }}]\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("s.toml");
    std::fs::write(&p, text).unwrap();
    let e = match load_scene(p.to_str().unwrap()) {
        Ok((w, _)) => make_tracer(&w, TracerKind::Auto)
            .err()
            .expect("refused")
            .to_string(),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("similarity"), "{e}");
}
