//! Bump and normal maps (issue 14, item 4) keep the shading normal consistent with the
//! geometry (src/wavefront/shade/perturb.rs): a one-sided bumped or normal-mapped plane lit
//! only from behind stays exactly black, and a white diffuse bumped plane under a white sky
//! (a furnace) reflects no more than the sky, while the same plane unbumped reflects it
//! exactly. The Mitsuba comparisons are in tests/mitsuba_bsdfs.rs (`bumpmap_*`,
//! `normalmap_*`).

use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-bump-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn textures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba/textures")
}

/// A strong bump (scale 0.5 of the 8×8 height field over a 4×4 quad tiled 3×3: slopes up
/// to ~60°), or a normal map of tilts up to 40°, tiled 4×4.
fn perturb(kind: &str) -> String {
    let t = textures();
    match kind {
        "bump" => format!(
            "bump = {{ image = \"{}\", raw = true, scale = 3 }}\nbump_scale = 0.5\n",
            t.join("height8x8.png").display()
        ),
        "normal" => format!(
            "normal_map = {{ image = \"{}\", raw = true, scale = 4 }}\n",
            t.join("normal4x4.png").display()
        ),
        _ => String::new(),
    }
}

fn render(name: &str, toml: &str, spp: u32) -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
    let d = scratch(name);
    let file = d.join("scene.toml");
    std::fs::write(&file, toml).unwrap();
    let (world, mut settings) = luch::load_scene(file.to_str().unwrap()).unwrap();
    settings.spp = spp;
    let image = luch::render(&world, &settings, None).unwrap();
    (
        image.film().mean(),
        image
            .film()
            .variance_of_mean()
            .expect("this film's sums are per-pixel samples"),
    )
}

/// The quad z = 0, |x|, |y| ≤ 2, front +z, seen from the front; light only from behind: a
/// point light and an emitting quad facing the plane's back.
fn backlit(kind: &str) -> String {
    format!(
        "[camera]\neye = [0.5, 0.3, 3]\nlook_at = [0, 0, 0]\nfov = 60\n\n\
         [film]\nwidth = 24\nheight = 24\n\n\
         [integrator]\nmax_depth = 8\n\n\
         [materials.white]\ntype = \"diffuse\"\nreflectance = [0.9, 0.9, 0.9]\n{}\n\
         [materials.lamp]\ntype = \"emissive\"\nemission = [20, 20, 20]\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n\
         corner = [-2, -2, 0]\nedge1 = [4, 0, 0]\nedge2 = [0, 4, 0]\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"lamp\"\n\
         corner = [-1, -1, -1]\nedge1 = [2, 0, 0]\nedge2 = [0, 2, 0]\n\n\
         [[lights]]\ntype = \"point\"\nposition = [0.3, 0.2, -0.5]\nintensity = [50, 50, 50]\n",
        perturb(kind)
    )
}

#[test]
fn a_bumped_plane_lit_from_behind_stays_black() {
    for kind in ["bump", "normal"] {
        let (img, _) = render(&format!("backlit-{kind}"), &backlit(kind), 64);
        let lit = img.iter().flatten().filter(|&&x| x != 0.0).count();
        assert_eq!(lit, 0, "{kind}: {lit} channel values are not 0");
    }
    // The same light in front of the plane does light it (the test can see light).
    let front =
        backlit("bump").replace("position = [0.3, 0.2, -0.5]", "position = [0.3, 0.2, 0.5]");
    let (img, _) = render("frontlit-bump", &front, 16);
    let black = img.iter().filter(|p| p[0] == 0.0).count();
    assert!(black * 10 < img.len(), "front-lit: {black} black pixels");
}

/// A 40×40 quad under a white sky, looked at from above at an angle.
fn furnace(kind: &str) -> String {
    format!(
        "[camera]\neye = [0, 3, 2]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
         [film]\nwidth = 16\nheight = 16\n\n\
         [integrator]\nmax_depth = 16\nrr_depth = 16\n\n\
         [background]\ncolor = [1, 1, 1]\n\n\
         [materials.white]\ntype = \"diffuse\"\nreflectance = [1, 1, 1]\n{}\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"white\"\n\
         corner = [-20, 0, 20]\nedge1 = [40, 0, 0]\nedge2 = [0, 0, -40]\n",
        perturb(kind)
            .replace("scale = 3", "scale = 30")
            .replace("scale = 4", "scale = 40")
    )
}

#[test]
fn a_bumped_white_plane_under_a_white_sky_reflects_at_most_the_sky() {
    // Flat: every path's weight is f·cos/pdf = 1 and it ends in the sky: exactly 1 (up to
    // rounding of the weights).
    let (img, _) = render("furnace-flat", &furnace(""), 16);
    for p in &img {
        for &x in p {
            assert!((x - 1.0).abs() < 1e-5, "flat: pixel {x}");
        }
    }
    for kind in ["bump", "normal"] {
        let (img, var) = render(&format!("furnace-{kind}"), &furnace(kind), 256);
        let n = img.len() as f64;
        let mean: f64 = img.iter().map(|p| p[1] as f64).sum::<f64>() / n;
        let sd_mean = (var.iter().map(|v| v[1]).sum::<f64>()).sqrt() / n;
        // No pixel above the sky beyond 5σ, nor the image mean.
        for (p, v) in img.iter().zip(&var) {
            for c in 0..3 {
                let bound = 1.0 + 5.0 * v[c].sqrt() + 1e-5;
                assert!((p[c] as f64) <= bound, "{kind}: pixel {} > {bound}", p[c]);
            }
        }
        assert!(mean <= 1.0 + 5.0 * sd_mean + 1e-6, "{kind}: mean {mean}");
        // And the perturbation does something: tilted normals lose the rays they send below
        // the plane, and the shadowing term darkens grazing directions.
        assert!(
            mean < 0.99,
            "{kind}: mean {mean} (no visible perturbation?)"
        );
        println!("{kind}: furnace mean {mean:.4} ± {sd_mean:.4}");
    }
}

/// Bad `bump` / `normal_map` keys are errors naming the file, line and key.
#[test]
fn bad_bump_keys_name_the_key() {
    let h = textures().join("height8x8.png");
    let h = h.display();
    let cases = [
        (
            "bump = { checker = [0, 1] }".to_string(),
            "materials.m.bump: a bump map must be an image texture",
        ),
        (
            "bump_scale = 2".to_string(),
            "materials.m.bump_scale: 'bump_scale' needs a 'bump' texture",
        ),
        (
            format!("bump = {{ image = \"{h}\" }}\nnormal_map = {{ image = \"{h}\" }}"),
            "materials.m.normal_map: a material has 'bump' or 'normal_map', not both",
        ),
        (
            format!("bump = {{ image = \"{h}\" }}\nbump_scale = \"big\""),
            "materials.m.bump_scale",
        ),
    ];
    for (i, (keys, want)) in cases.iter().enumerate() {
        let d = scratch(&format!("err{i}"));
        let file = d.join("scene.toml");
        let toml = format!(
            "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
             [materials.m]\ntype = \"diffuse\"\nreflectance = 0.5\n{keys}\n"
        );
        std::fs::write(&file, toml).unwrap();
        let e = luch::load_scene(file.to_str().unwrap())
            .err()
            .map(|e| e.to_string())
            .expect("an error");
        assert!(e.contains("scene.toml:") && e.contains(want), "{keys}: {e}");
    }
    let d = scratch("err-glass");
    let file = d.join("scene.toml");
    let toml = format!(
        "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
         [materials.m]\ntype = \"dielectric\"\nior = 1.5\nbump = {{ image = \"{h}\" }}\n"
    );
    std::fs::write(&file, toml).unwrap();
    let e = luch::load_scene(file.to_str().unwrap())
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("materials.m.bump: bump and normal maps are for reflecting"),
        "{e}"
    );
}
