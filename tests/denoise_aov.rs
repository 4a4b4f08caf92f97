//! Denoiser AOVs (issue 19): `luch render --aov albedo,normal` writes, beside the beauty image,
//! the first non-specular hit's albedo and shading normal averaged over each pixel's samples.

use luch::film::read_image;
use std::path::PathBuf;
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-denoise-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn luch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch")
}

/// scenes/cornell.toml's red wall: reflectance and normal (the wall at x = −1 faces +x).
const RED: [f32; 3] = [0.570068, 0.0430135, 0.0443706];
const GREEN: [f32; 3] = [0.105421, 0.37798, 0.076425];
const WHITE: [f32; 3] = [0.885809, 0.698859, 0.666422];

#[test]
fn cornell_albedo_and_normal_are_the_walls_own_beside_the_beauty_image() {
    let d = scratch("cornell");
    let out = d.join("c.exr");
    let run = |threads: &str| {
        let o = luch(&[
            "render",
            "cornell",
            "--width",
            "64",
            "--height",
            "64",
            "--spp",
            "8",
            "--threads",
            threads,
            "--aov",
            "albedo,normal",
            "-q",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let a = std::fs::read(d.join("c.albedo.exr")).unwrap();
        let n = std::fs::read(d.join("c.normal.exr")).unwrap();
        (a, n)
    };
    let (a2, n2) = run("2");
    assert!(out.exists(), "the beauty image is written too");
    let (w, h, albedo) = read_image(&d.join("c.albedo.exr")).unwrap();
    let (_, _, normal) = read_image(&d.join("c.normal.exr")).unwrap();
    assert_eq!((w, h), (64, 64));
    // Pixels well inside the red (left) wall, the green (right) wall, the floor and the
    // ceiling: every sample of the pixel hits that Lambertian wall, whose BSDF sample weight
    // is exactly ρ; the normal is the wall's, unit length.
    type Check = ((usize, usize), [f32; 3], [f32; 3]);
    let checks: [Check; 4] = [
        ((5, 32), RED, [1.0, 0.0, 0.0]),
        ((58, 32), GREEN, [-1.0, 0.0, 0.0]),
        ((32, 60), WHITE, [0.0, 1.0, 0.0]),
        ((20, 5), WHITE, [0.0, -1.0, 0.0]),
    ];
    for ((x, y), rho, nrm) in checks {
        let (a, n) = (albedo[y * 64 + x], normal[y * 64 + x]);
        for c in 0..3 {
            assert!(
                (a[c] - rho[c]).abs() <= 1e-5,
                "({x}, {y}): albedo {a:?}, wall {rho:?}"
            );
            assert!(
                (n[c] - nrm[c]).abs() <= 1e-5,
                "({x}, {y}): normal {n:?}, wall {nrm:?}"
            );
        }
        let len = (n.iter().map(|v| v * v).sum::<f32>()).sqrt();
        assert!((len - 1.0).abs() <= 1e-5, "({x}, {y}): |n| = {len}");
    }
    // Everywhere: albedo in [0, 1], normals in [-1, 1] and at most unit length.
    assert!(albedo.iter().flatten().all(|&v| (0.0..=1.0).contains(&v)));
    for n in &normal {
        let len2: f32 = n.iter().map(|v| v * v).sum();
        assert!(len2 <= 1.0 + 1e-5, "{n:?}");
    }
    // Deterministic: the same files for one thread.
    let (a1, n1) = run("1");
    assert!(a1 == a2 && n1 == n2, "AOVs differ between 1 and 2 threads");
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn aov_spellings_are_checked() {
    use luch::cli::{parse, Command};
    let args = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let Ok(Command::Render(o)) = parse(&args(&["render", "x.toml", "--aov", "normal,albedo"]))
    else {
        panic!("parses");
    };
    assert!(o.aov.is_none() && o.aov_beside.albedo && o.aov_beside.normal);
    let Ok(Command::Render(o)) = parse(&args(&[
        "render", "x.toml", "--aov", "albedo", "--spp", "4",
    ])) else {
        panic!("parses: albedo takes the render's flags");
    };
    assert!(o.aov_beside.albedo && !o.aov_beside.normal && o.spp == Some(4));
    // The primary-hit AOVs keep their meaning.
    let Ok(Command::Render(o)) = parse(&args(&[
        "render", "x.toml", "--aov", "depth", "-o", "d.exr",
    ])) else {
        panic!("parses");
    };
    assert_eq!(o.aov, Some(luch::integrator::aov::Aov::Depth));
    let Ok(Command::Render(o)) =
        parse(&args(&["render", "x.toml", "--aov", "albedo,normal,depth"]))
    else {
        panic!("parses: issue 19's spelling");
    };
    assert!(o.aov.is_none() && o.aov_beside.albedo && o.aov_beside.normal && o.aov_beside.depth);
    for bad in ["prim,albedo", "albedo,bogus", ""] {
        let e = parse(&args(&["render", "x.toml", "--aov", bad]))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("--aov"), "{bad}: {e}");
    }
    // Beside a partial film: refused before rendering, exit 1.
    let d = scratch("lpart");
    let o = luch(&[
        "render",
        "cornell",
        "--aov",
        "albedo",
        "--samples",
        "0:2",
        "-q",
        "--out",
        d.join("p.lpart").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a partial film"));
    std::fs::remove_dir_all(&d).ok();
}

/// `--aov albedo,normal,depth` (issue 19's spelling): the depth beside the render is the
/// primary-hit depth `--aov depth` writes alone, byte for byte.
#[test]
fn depth_beside_the_render_is_the_primary_hit_depth() {
    let d = scratch("depth");
    let beside = d.join("b.exr");
    let alone = d.join("a.exr");
    let o = luch(&[
        "render",
        "cornell",
        "--width",
        "32",
        "--height",
        "32",
        "--spp",
        "2",
        "--aov",
        "albedo,normal,depth",
        "-q",
        "--out",
        beside.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = luch(&[
        "render",
        "cornell",
        "--width",
        "32",
        "--height",
        "32",
        "--aov",
        "depth",
        "-q",
        "--out",
        alone.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(d.join("b.albedo.exr").exists() && d.join("b.normal.exr").exists());
    let a = std::fs::read(d.join("b.depth.exr")).unwrap();
    let b = std::fs::read(&alone).unwrap();
    assert!(a == b, "the depth beside differs from --aov depth");
    std::fs::remove_dir_all(&d).ok();
}
