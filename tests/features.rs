//! Render tests of the scene-description features (issue 5): every material in a white furnace,
//! point, disk and sphere lights against their closed-form irradiance, analytic shapes inside
//! an emitting sphere, the thin lens and the pixel samplers, and "model only what the scene
//! needs" is in tests/model_only_needed.rs (its own binary: it reads global counters).
//!
//! Scenes are built as `SceneDesc` values here, so these tests do not depend on the file
//! format (tests/scene_file.rs covers that).

use luch::integrator::path::Rendered;
use luch::scene::desc::{
    Affine, Background, Geometry, MaterialKind, PixelSampler, PointLight, ThinLens,
};

mod common;
use common::scene_builders::{mat, run, scale_translate, scene, shape, TestScene};

/// Mean and standard error of channel c over the pixels `sel` (per-pixel means are
/// independent, each the mean of spp samples).
fn region_mean(r: &Rendered, sel: &[usize], c: usize) -> (f64, f64) {
    let sums = r.film.sums();
    let spp = r.film.spp as f64;
    let n = sel.len() as f64 * spp;
    let s: f64 = sel.iter().map(|&i| sums[i].sum_f64()[c]).sum();
    let s2: f64 = sel.iter().map(|&i| sums[i].sum_sq_f64()[c]).sum();
    let mean = s / n;
    let var = (s2 / n - mean * mean).max(0.0) * n / (n - 1.0);
    (mean, (var / n).sqrt())
}

/// Pixels whose centre lies within `radius` pixels of the image centre.
fn centre_pixels(size: u32, radius: f64) -> Vec<usize> {
    let c = size as f64 / 2.0;
    (0..(size * size) as usize)
        .filter(|&i| {
            let (x, y) = (
                (i as u32 % size) as f64 + 0.5,
                (i as u32 / size) as f64 + 0.5,
            );
            (x - c).hypot(y - c) <= radius
        })
        .collect()
}

#[test]
fn white_furnace_per_material() {
    // A sphere under a uniform white sky, seen from outside. A convex object scatters each
    // path once (or, for glass, through itself) before it escapes to the sky, so with
    // lossless materials every pixel's expectation is exactly 1: mirror and diffuse ρ = 1 give
    // 1 for every sample (the sphere covers the middle of the image), glass gives 1 in
    // expectation (each crossing's 1/η² is undone on the way out; Russian roulette keeps the
    // mean), and energy-normalised Phong and GGX lose energy at grazing angles but never
    // create it: their mean must not exceed 1 (by more than 5 standard errors).
    let kinds: [(&str, MaterialKind, bool); 5] = [
        (
            "diffuse",
            MaterialKind::Diffuse {
                reflectance: [1.0; 3],
            },
            true,
        ),
        (
            "mirror",
            MaterialKind::Mirror {
                reflectance: [1.0; 3],
            },
            true,
        ),
        (
            "glass",
            MaterialKind::Dielectric {
                ior: 1.5,
                ext_ior: 1.0,
            },
            true,
        ),
        (
            "phong",
            MaterialKind::Phong {
                ambient: [0.0; 3],
                diffuse: [0.5; 3],
                specular: [0.5; 3],
                exponent: 20.0,
            },
            false,
        ),
        (
            "glossy",
            MaterialKind::Glossy {
                reflectance: [1.0; 3],
                roughness: 0.3,
            },
            false,
        ),
    ];
    for (name, kind, exact) in kinds {
        let mut d = scene([0.0, 0.0, 4.0], [0.0; 3], 20.0, 24, 64);
        d.background = Background::Constant([1.0; 3]);
        d.materials.push(mat(name, kind, [0.0; 3]));
        d.shapes
            .push(shape("ball", 0, Geometry::Sphere, Affine::IDENTITY));
        let (w, r) = run(&d, 3);
        assert!(w.features.analytic && !w.features.nee());
        let sel = centre_pixels(24, 4.0);
        for c in 0..3 {
            let (m, se) = region_mean(&r, &sel, c);
            println!("furnace {name} channel {c}: mean {m:.5} ± {se:.2e}");
            if exact {
                assert!((m - 1.0).abs() <= 5.0 * se + 1e-5, "{name}: {m} ± {se}");
            } else {
                assert!(
                    m <= 1.0 + 5.0 * se + 1e-5,
                    "{name} creates energy: {m} ± {se}"
                );
                assert!(m > 0.5, "{name} loses far too much: {m}");
            }
        }
        assert_eq!(r.stats.non_finite, 0, "{name}");
    }
}

#[test]
fn inside_an_emitting_sphere_radiance_is_le_over_one_minus_rho() {
    // The analytic twin of render.rs's box furnace: inside a closed emitting diffuse sphere of
    // albedo ρ, L = L_e / (1 − ρ) everywhere. The sphere is also a light, sampled from inside
    // (the area fallback of the cone sampler) and MIS-weighted on BSDF hits: any error in the
    // pdfs shows up as a biased mean. Twice: a two-sided material (reflects and emits on its
    // inner side too), and a one-sided one on a sphere with flipped normals (its inside is
    // the front: Mitsuba's sky sphere).
    let rho = [0.5f32, 0.25, 0.75];
    let le = [1.0f32, 2.0, 0.5];
    for flip in [false, true] {
        let mut d = scene([0.2, -0.1, 0.3], [1.0, 0.5, -2.0], 70.0, 16, 64);
        d.materials
            .push(mat("wall", MaterialKind::Diffuse { reflectance: rho }, le));
        d.materials[0].two_sided = !flip;
        d.materials[0].emits_both_sides = !flip;
        let mut s = shape(
            "shell",
            0,
            Geometry::Sphere,
            scale_translate([3.0; 3], [0.0; 3]),
        );
        s.flip_normals = flip;
        d.shapes.push(s);
        let (w, r) = run(&d, 11);
        assert!(w.features.sphere_lights && w.features.nee());
        let all: Vec<usize> = (0..256).collect();
        for c in 0..3 {
            let exact = le[c] as f64 / (1.0 - rho[c] as f64);
            let (m, se) = region_mean(&r, &all, c);
            println!(
                "sphere furnace (flipped: {flip}) channel {c}: {m:.5} ± {se:.2e}, exact {exact:.5}"
            );
            assert!(se > 0.0);
            assert!(
                (m - exact).abs() <= 5.0 * se,
                "flipped {flip}, channel {c}: {m} ± {se} vs {exact}"
            );
        }
    }
}

/// A diffuse disk of albedo ρ at z = 0 facing +z, seen straight down from height 4 through a
/// narrow field: the centre pixels see the disk's centre region.
fn receiver(rho: f32) -> TestScene {
    let mut d = scene([0.0, 0.0, 4.0], [0.0; 3], 5.0, 16, 16);
    d.camera.up = [0.0, 1.0, 0.0];
    d.materials.push(mat(
        "floor",
        MaterialKind::Diffuse {
            reflectance: [rho; 3],
        },
        [0.0; 3],
    ));
    d.shapes.push(shape(
        "floor",
        0,
        Geometry::Disk,
        scale_translate([10.0, 10.0, 1.0], [0.0; 3]),
    ));
    d
}

/// Where the centre ray of pixel k of `receiver`'s 16×16 image meets the floor z = 0 (the eye
/// is at z = 4), in f64.
fn receiver_point(cam: &luch::scene::compiled::Camera, k: usize) -> [f64; 3] {
    let (x, y) = ((k % 16) as f64 + 0.5, (k / 16) as f64 + 0.5);
    let t = cam.tan_half_fov as f64;
    let sx = (2.0 * x / 16.0 - 1.0) * t;
    let sy = (1.0 - 2.0 * y / 16.0) * t;
    let dir: Vec<f64> = (0..3)
        .map(|c| cam.forward[c] as f64 + sx * cam.right[c] as f64 + sy * cam.up[c] as f64)
        .collect();
    let s = 4.0 / -dir[2];
    [dir[0] * s, dir[1] * s, 0.0]
}

#[test]
fn point_light_gives_the_inverse_square_law_exactly() {
    // L = ρ/π · I cos θ / d² at the point seen; one sample per pixel at its centre (grid 1×1),
    // no other paths (the background is black, nothing else reflects), so each pixel is
    // deterministic: compare with the closed form at the seen point, to f32 rounding.
    let (rho, i, h) = (0.6f32, 5.0f32, 2.0f64);
    let mut d = receiver(rho);
    d.film.sampler = PixelSampler::Grid { n: 1 };
    d.film.spp = 1;
    d.point_lights.push(PointLight {
        position: [0.3, -0.2, h],
        intensity: [i; 3],
    });
    let (w, r) = run(&d, 1);
    assert!(w.features.point_lights && !w.features.area_lights);
    let img = r.film.mean();
    let cam = w.camera;
    let mut checked = 0;
    for (k, px) in img.iter().enumerate() {
        // The pixel centre's ray and its hit on z = 0.
        let p = receiver_point(&cam, k);
        let l = [0.3 - p[0], -0.2 - p[1], h];
        let d2 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
        let cos = h / d2.sqrt();
        let want = rho as f64 / std::f64::consts::PI * i as f64 * cos / d2;
        assert!(
            (px[0] as f64 - want).abs() <= 1e-5 * want,
            "pixel {k}: {} vs {want}",
            px[0]
        );
        checked += 1;
    }
    assert_eq!(checked, 256);
    assert_eq!(r.stats.shade.light_samples, 256);
}

#[test]
fn disk_and_sphere_lights_give_their_closed_form_irradiance() {
    // At the receiver's centre: a disk light of radius R at height h facing down gives
    // E = π L R² / (h² + R²); a sphere light of radius r at distance h gives E = π L (r/h)².
    // Pixel value L_o = ρ/π · E. Both are sampled by NEE and hit by BSDF rays (MIS).
    let (rho, le) = (0.8f32, 3.0f32);
    let cases: [(&str, Geometry, Affine, f64); 2] = [
        (
            "disk",
            Geometry::Disk,
            // Radius 0.5 at height 1.5, normal flipped to face down (scale z by −1 is a
            // reflection: use a rotation by π about x instead).
            Affine {
                linear: [[0.5, 0.0, 0.0], [0.0, -0.5, 0.0], [0.0, 0.0, -1.0]],
                translation: [0.0, 0.0, 1.5],
            },
            rho as f64 * le as f64 * 0.25 / (1.5 * 1.5 + 0.25),
        ),
        (
            "sphere",
            Geometry::Sphere,
            scale_translate([0.3; 3], [0.0, 0.0, 1.5]),
            rho as f64 * le as f64 * (0.3f64 / 1.5).powi(2),
        ),
    ];
    for (name, g, t, want) in cases {
        let mut d = receiver(rho);
        d.camera.fov_y_deg = 0.2;
        d.film.spp = 256;
        d.materials
            .push(mat("lamp", MaterialKind::Emissive, [le; 3]));
        d.shapes.push(shape("lamp", 1, g, t));
        // Look past the lamp: it sits between the camera and the floor only for the disk...
        // move the camera below the lamp's shadow instead: camera at height 1.0 looking down.
        d.camera.eye = [0.0, 0.0, 1.0];
        let (w, r) = run(&d, 5);
        assert!(w.features.area_lights);
        let all: Vec<usize> = (0..256).collect();
        let (m, se) = region_mean(&r, &all, 0);
        // The field of 0.2° sees a disk of radius ~2e-3 around the centre: the irradiance
        // varies by O((2e-3/h)²) ≈ 2e-6 relative there, far below the tolerance.
        println!("{name} light: {m:.5} ± {se:.2e}, closed form {want:.5}");
        assert!(
            (m - want).abs() <= 5.0 * se + 1e-4 * want,
            "{name}: {m} ± {se} vs {want}"
        );
    }
}

#[test]
fn thin_lens_keeps_the_focus_plane_sharp_and_blurs_the_rest() {
    // A small emitter at the focus distance images to the same pixels with a wide aperture as
    // with a pinhole; one at twice the distance spreads over many more pixels.
    let lit = |dist: f64, aperture: f32| -> usize {
        let mut d = scene([0.0; 3], [0.0, 0.0, -1.0], 20.0, 32, 64);
        d.camera.lens = (aperture > 0.0).then_some(ThinLens {
            aperture_radius: aperture,
            focus_distance: 4.0,
        });
        d.materials
            .push(mat("lamp", MaterialKind::Emissive, [1.0; 3]));
        d.shapes.push(shape(
            "dot",
            0,
            Geometry::Sphere,
            scale_translate([0.05; 3], [0.0, 0.0, -dist]),
        ));
        let (_, r) = run(&d, 2);
        r.film.mean().iter().filter(|p| p[0] > 0.0).count()
    };
    let (pin, focus, far) = (lit(4.0, 0.0), lit(4.0, 0.5), lit(8.0, 0.5));
    println!("lit pixels: pinhole {pin}, in focus {focus}, out of focus {far}");
    assert!(
        pin > 0 && focus <= pin + 4,
        "in focus must stay sharp: {focus} vs {pin}"
    );
    assert!(far > 3 * pin, "out of focus must blur: {far} vs {pin}");
}

#[test]
fn grid_sampler_is_the_seeds_regular_supersampling() {
    // With the 2×2 grid, 4 spp are the 4 subpixel centres whatever the seed: with no other
    // randomness in the scene (a mirror ball under a gradient sky), the image is the same for
    // two seeds.
    let mut d = scene([0.0, 0.0, 4.0], [0.0; 3], 30.0, 8, 4);
    d.film.sampler = PixelSampler::Grid { n: 2 };
    d.background = Background::Gradient {
        top: [1.0, 0.5, 0.0],
        bottom: [0.0, 0.2, 1.0],
    };
    d.materials.push(mat(
        "white",
        MaterialKind::Mirror {
            reflectance: [0.9; 3],
        },
        [0.0; 3],
    ));
    d.shapes
        .push(shape("ball", 0, Geometry::Sphere, Affine::IDENTITY));
    let (_, a) = run(&d, 1);
    let (_, b) = run(&d, 99);
    assert_eq!(
        a.film.mean(),
        b.film.mean(),
        "the grid does not depend on the seed"
    );
    let mean = a.film.mean();
    assert!(mean.iter().all(|p| p.iter().all(|c| c.is_finite())));
}

#[test]
fn smooth_triangles_shade_with_their_interpolated_normals() {
    // A floor of two triangles whose vertex normals are all tilted by a = 40° about y: with
    // smooth shading every hit's shading normal is n_s = (sin a, 0, cos a) (the interpolation
    // of equal normals, renormalised), so the point light's closed form becomes
    // L = ρ/π · I · max(0, n_s·l̂) / d² (the geometric side, ng·l̂ > 0, holds everywhere here).
    // The flat floor gives the inverse-square law with ng = +z. Deterministic (grid 1×1,
    // black background), so compared to f32 rounding; the stats count the smooth hits.
    let (rho, i, h, a) = (0.6f32, 5.0f32, 2.0f64, 40f64.to_radians());
    let ns = [a.sin(), 0.0, a.cos()];
    let floor = |normals: Option<Vec<[f32; 3]>>| {
        let mut d = receiver(rho);
        d.film.sampler = PixelSampler::Grid { n: 1 };
        d.film.spp = 1;
        d.shapes[0].geometry = Geometry::Triangles {
            positions: vec![
                [-10.0, -10.0, 0.0],
                [10.0, -10.0, 0.0],
                [10.0, 10.0, 0.0],
                [-10.0, 10.0, 0.0],
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            normals,
            uvs: None,
            tangents: None,
            source: "inline".into(),
        };
        d.shapes[0].to_world = Affine::IDENTITY;
        d.point_lights.push(PointLight {
            position: [0.3, -0.2, h],
            intensity: [i; 3],
        });
        d
    };
    let tilted = vec![ns.map(|x| x as f32); 4];
    for (normals, n, smooth_hits) in [(None, [0.0, 0.0, 1.0], 0), (Some(tilted), ns, 256)] {
        let (w, r) = run(&floor(normals), 1);
        assert_eq!(r.stats.shade.smooth, smooth_hits);
        let img = r.film.mean();
        let cam = w.camera;
        for (k, px) in img.iter().enumerate() {
            let p = receiver_point(&cam, k);
            let l = [0.3 - p[0], -0.2 - p[1], h];
            let d2 = l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
            let cos = (n[0] * l[0] + n[1] * l[1] + n[2] * l[2]).max(0.0) / d2.sqrt();
            let want = rho as f64 / std::f64::consts::PI * i as f64 * cos / d2;
            assert!(
                (px[0] as f64 - want).abs() <= 1e-5 * want,
                "pixel {k} (smooth hits {smooth_hits}): {} vs {want}",
                px[0]
            );
        }
    }
}
