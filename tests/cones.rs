//! Texture filtering by ray cones (issue 14 item 8; src/wavefront/shade/cones.rs): the level
//! of detail a camera cone picks on a plane equals the f64 footprint derivation, a triangle's
//! curvature estimate is 1/r on a sphere, a constant texture renders the same either way, and
//! on the grazing plane (scenes/grazing.toml) cones at 1 spp land closer to the converged
//! image than bilinear lookups.

use luch::kernels::reference::texture::mip_select_ref;
use luch::kernels::simd::{lane, lane_u, Vf};
use luch::kernels::texture::{cone_lambda, mip_select};
use luch::scene::desc::TextureFilter;
use luch::wavefront::shade::cones::{triangle_curvature, ConeTables};
use luch::wavefront::shade::ShadeTables;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-cones-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(dir: &Path, toml: &str) -> (luch::CompiledScene, luch::RenderSettings) {
    let file = dir.join("scene.toml");
    std::fs::write(&file, toml).unwrap();
    luch::load_scene(file.to_str().unwrap()).unwrap()
}

/// A textured 8 × 8 quad y = 0 (x and z in [−4, 4]) seen from (0, h, 0) looking θ below the
/// horizon, with a W × H image tiled `scale` times.
fn plane(img: &Path, h: f64, theta_deg: f64, (sw, sh): (f64, f64), film: (u32, u32)) -> String {
    let z = -h / theta_deg.to_radians().tan();
    format!(
        "[camera]\neye = [0, {h}, 0]\nlook_at = [0, 0, {z}]\nup = [0, 1, 0]\nfov = 30\n\n\
         [film]\nwidth = {}\nheight = {}\nspp = 1\n\n\
         [materials.ground]\ntype = \"diffuse\"\n\
         reflectance = {{ image = \"{}\", scale = [{sw}, {sh}] }}\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"ground\"\n\
         corner = [-4, 0, 4]\nedge1 = [8, 0, 0]\nedge2 = [0, 0, -8]\n",
        film.0,
        film.1,
        img.display()
    )
}

#[test]
fn a_camera_cone_on_a_plane_picks_the_level_whose_texel_matches_its_footprint() {
    // Derivation: the centre ray leaves the eye with width 0 and spread γ0 = atan(2·tan(fov/2)
    // / H_film), and meets the plane at t = h / sin θ with n·d = sin θ, where its footprint
    // is w/|n·d| = γ0·t / sin θ long (in the plane, across the tilt). The texture has
    // W·s_u / 8 texels per unit length along x and H·s_v / 8 along z, so a footprint covers
    // F = (w/|n·d|)·√(W·s_u/8 · H·s_v/8) base texels (geometric mean of the axes), and the
    // level whose texels are F base texels wide is λ = log2 F: level ⌊λ⌋ has texels no wider
    // than the footprint, level ⌊λ⌋ + 1 texels wider.
    let d = scratch("lambda");
    let img = d.join("tex64x32.png");
    image::GrayImage::from_fn(64, 32, |x, y| image::Luma([((x * 7 + y * 13) % 256) as u8]))
        .save(&img)
        .unwrap();
    let (film_w, film_h) = (64u32, 48u32);
    let scale = (12.0, 8.0);
    let mut checked = 0;
    for h in [0.25, 1.0, 3.0] {
        for theta in [8.0f64, 25.0, 60.0, 90.0 - 1e-3] {
            let (world, settings) = load(&d, &plane(&img, h, theta, scale, (film_w, film_h)));
            let tables = ShadeTables::new(&world);
            let fs = settings.film_sampling(&world);
            let cones = ConeTables::build(&world, &tables, film_h, fs.camera.tan_half_fov, 1);
            // Both triangles of the quad have the same mapping, so the same Δ.
            assert_eq!(cones.tri.len(), 2);
            assert_eq!(cones.tri[0][0], cones.tri[1][0]);
            assert_eq!(
                (cones.tri[0][1], cones.tri[1][1]),
                (0.0, 0.0),
                "flat: no curvature"
            );
            let th = theta.to_radians();
            let t = h / th.sin();
            let gamma0 = (2.0 * (15f64).to_radians().tan() / film_h as f64).atan();
            assert!((cones.gamma0 as f64 - gamma0).abs() < 1e-7 * gamma0);
            let tpl: f64 = ((64.0 * scale.0 / 8.0) * (32.0 * scale.1 / 8.0)).sqrt();
            let want = (gamma0 * t / th.sin() * tpl).log2();
            // The renderer's λ: its triangle and texture parts, the width γ0·t, cos = sin θ.
            let got = cone_lambda(
                Vf::splat(cones.tri[0][0] + cones.tex_bias[0]),
                Vf::splat(cones.gamma0 * t as f32),
                Vf::splat(th.sin() as f32),
            );
            let got = lane(got, 0) as f64;
            assert!(
                (got - want).abs() < 1e-4,
                "h {h} θ {theta}: λ {got} vs {want}"
            );
            // The level it reads: the texel widths bracket the footprint.
            let levels = 7; // 64×32 → … → 1×1
            let (l0, l1, tw) = mip_select(Vf::splat(got as f32), Vf::splat(levels as f32));
            let (w0, w1, wt) = mip_select_ref(want, levels);
            if (want - want.round()).abs() > 1e-3 {
                assert_eq!((lane_u(l0, 0), lane_u(l1, 0)), (w0, w1), "h {h} θ {theta}");
                assert!((lane(tw, 0) as f64 - wt).abs() < 1e-4);
                if want > 0.0 && want < (levels - 1) as f64 {
                    let f = 2f64.powf(want);
                    assert!(2f64.powi(w0 as i32) <= f && f < 2f64.powi(w0 as i32 + 1));
                    checked += 1;
                }
            }
        }
    }
    // Most of the cases land inside the pyramid (not clamped), so the bracket was tested.
    assert!(checked >= 6, "{checked}");
}

#[test]
fn curvature_of_a_sphere_triangle_is_one_over_the_radius() {
    // On a sphere of radius r with normals p/r: (n_j − n_i)·(p_j − p_i) = |p_j − p_i|²/r
    // for every edge, so the estimate is exactly 1/r (to f64 rounding); flat triangles 0.
    let mut s = 0x1234_5678_u64;
    let mut u = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..200 {
        let r = 0.01 + 100.0 * u();
        let c = [u() * 10.0, u() * 10.0, u() * 10.0];
        let pt = |u: &mut dyn FnMut() -> f64| {
            let (z, phi) = (2.0 * u() - 1.0, 2.0 * std::f64::consts::PI * u());
            let q = (1.0 - z * z).sqrt();
            [q * phi.cos(), q * phi.sin(), z]
        };
        let n: [[f64; 3]; 3] = [pt(&mut u), pt(&mut u), pt(&mut u)];
        let p = n.map(|v| std::array::from_fn(|k| c[k] + r * v[k]));
        let k = triangle_curvature(p, n);
        assert!((k * r - 1.0).abs() < 1e-9, "r {r}: κ {k}");
    }
    let flat = [[0.0, 0.0, 1.0]; 3];
    assert_eq!(
        triangle_curvature([[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], flat),
        0.0
    );
}

fn render(world: &luch::CompiledScene, s: &luch::RenderSettings) -> Vec<[f32; 3]> {
    luch::render(world, s, None).unwrap().film().mean()
}

#[test]
fn a_constant_texture_renders_the_same_with_cones_and_bilinear() {
    // Every mip level of a constant image is the same byte (the mean of equal values is the
    // value, whose nearest byte is itself), so a trilinear lookup (1 − t)·c + t·c is c within
    // 2 roundings: the images agree within 1e-6 relative. Paths bounce (floor, wall, a
    // second bounce off the floor) with Russian roulette off, so no decision can flip.
    let d = scratch("constant");
    let img = d.join("grey.png");
    image::GrayImage::from_pixel(8, 8, image::Luma([150u8]))
        .save(&img)
        .unwrap();
    let toml = format!(
        "[camera]\neye = [0, 1, 3]\nlook_at = [0, 0.3, 0]\nfov = 50\n\n\
         [film]\nwidth = 32\nheight = 24\nspp = 4\n\n\
         [integrator]\nmax_depth = 4\nrr_depth = 10\n\n\
         [background]\ncolor = 0.3\n\n\
         [materials.t]\ntype = \"diffuse\"\nreflectance = {{ image = \"{}\", scale = 5 }}\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"t\"\n\
         corner = [-3, 0, 3]\nedge1 = [6, 0, 0]\nedge2 = [0, 0, -6]\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"t\"\n\
         corner = [-3, 0, -1]\nedge1 = [6, 0, 0]\nedge2 = [0, 3, 0]\n\n\
         [[lights]]\ntype = \"point\"\nposition = [0.5, 2, 1]\nintensity = [5, 5, 5]\n",
        img.display()
    );
    let (world, mut s) = load(&d, &toml);
    s.texture_filter = TextureFilter::Cone;
    let a = render(&world, &s);
    s.texture_filter = TextureFilter::Bilinear;
    let b = render(&world, &s);
    let mut lit = 0;
    for (p, q) in a.iter().zip(&b) {
        for c in 0..3 {
            let m = p[c].abs().max(q[c].abs());
            assert!((p[c] - q[c]).abs() <= 1e-6 * m, "{p:?} vs {q:?}");
            lit += (m > 0.0) as usize;
        }
    }
    assert!(lit > a.len() * 2, "the scene is lit");
}

fn mse(a: &[[f32; 3]], b: &[[f32; 3]]) -> f64 {
    let s: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| {
            (0..3)
                .map(|c| (p[c] as f64 - q[c] as f64).powi(2))
                .sum::<f64>()
        })
        .sum();
    s / (3 * a.len()) as f64
}

#[test]
fn on_the_grazing_plane_cones_at_1_spp_are_closer_to_the_reference_than_bilinear() {
    // scenes/grazing.toml at 128×72: the reference is bilinear at 1024 spp (the pixel
    // integral of the texture). Measured at 1 spp (seed 0): cone MSE / bilinear MSE = 0.093
    // (4.785e-3 / 5.168e-2; docs/converge.md has the full-size table); the test asks for
    // below 0.25, a margin of 2.7×.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/grazing.toml");
    let (world, mut s) = luch::load_scene(scene.to_str().unwrap()).unwrap();
    (s.width, s.height) = (128, 72);
    s.texture_filter = TextureFilter::Bilinear;
    s.spp = 1024;
    let reference = render(&world, &s);
    s.spp = 1;
    let bilinear = render(&world, &s);
    s.texture_filter = TextureFilter::Cone;
    let cone = render(&world, &s);
    let (eb, ec) = (mse(&bilinear, &reference), mse(&cone, &reference));
    eprintln!(
        "1 spp MSE: bilinear {eb:.3e}, cone {ec:.3e}, ratio {:.3}",
        ec / eb
    );
    assert!(ec < 0.25 * eb, "cone {ec} vs bilinear {eb}");
}

#[test]
fn the_scene_file_chooses_the_filter_and_bad_names_are_errors_naming_the_key() {
    let d = scratch("toml");
    let base = "[camera]\neye = [0, 1, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n[integrator]\n";
    let (_, s) = load(&d, base);
    assert_eq!(s.texture_filter, TextureFilter::Cone, "the default");
    let (_, s) = load(&d, &format!("{base}texture_filter = \"bilinear\"\n"));
    assert_eq!(s.texture_filter, TextureFilter::Bilinear);
    let file = d.join("bad.toml");
    std::fs::write(&file, format!("{base}texture_filter = \"trilinear\"\n")).unwrap();
    let e = luch::load_scene(file.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.toml:7:") && e.contains("texture_filter") && e.contains("cone"),
        "{e}"
    );
    std::fs::write(
        &file,
        format!("{base}type = \"sppm\"\ntexture_filter = \"cone\"\n"),
    )
    .unwrap();
    let e = luch::load_scene(file.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("texture_filter") && e.contains("path"), "{e}");
}
