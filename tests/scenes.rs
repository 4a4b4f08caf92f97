//! Whole-image sanity (issue 7, case 10): every scene in scenes/ renders from the repository
//! through the `luch render` command, and no pixel of any of them is NaN or infinite (a
//! non-finite sample would also be counted in the stats: it must be 0).

use std::path::Path;
use std::process::Command;

#[test]
fn every_scene_renders_without_a_non_finite_pixel() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut scenes: Vec<_> = std::fs::read_dir(root.join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() >= 5, "scenes/ lost its scenes: {scenes:?}");
    let out = std::env::temp_dir().join(format!("luch-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    for s in &scenes {
        let name = s.file_stem().unwrap().to_string_lossy().to_string();
        // bunny-room reads the shared data beside the repository (../shared/data/meshes).
        if name == "bunny-room"
            && !root
                .join("../shared/data/meshes/stanford-bunny.ply")
                .exists()
        {
            println!("{name}: SKIPPED: ../shared/data is absent");
            continue;
        }
        let img = out.join(format!("{name}.exr"));
        let stats = out.join(format!("{name}.json"));
        let r = Command::new(env!("CARGO_BIN_EXE_luch"))
            .args([
                "render",
                s.to_str().unwrap(),
                "--spp",
                "4",
                "--width",
                "64",
                "--height",
                "48",
            ])
            .args([
                "--quiet",
                "--out",
                img.to_str().unwrap(),
                "--stats",
                stats.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(
            r.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&r.stderr)
        );
        let (w, h, px) = luch::film::read_image(&img).unwrap();
        assert_eq!((w, h), (64, 48), "{name}");
        let bad = px.iter().flatten().filter(|c| !c.is_finite()).count();
        assert_eq!(bad, 0, "{name}: {bad} non-finite pixel values");
        let j = std::fs::read_to_string(&stats).unwrap();
        assert!(j.contains("\"non_finite_samples\": 0"), "{name}: {j}");
        println!(
            "{name}: ok, mean {:.4}",
            px.iter().flatten().map(|&c| c as f64).sum::<f64>() / (px.len() * 3) as f64
        );
    }
    let _ = std::fs::remove_dir_all(&out);
}
