//! The Mitsuba 3 references of the one-object BSDF scenes (tests/data/mitsuba/, made by
//! benches/peers/mitsuba_bsdf_refs.py; tests/data/mitsuba/README.md) are whole and read the
//! way they were written: every scene file has its image and variance, both of the film's
//! size, finite and non-negative; the image mean, mean variance and black-pixel count that
//! refs.json recorded from the float64 passes agree with what luch's `read_image` and this
//! test's .npy reader get back from the float32 files; and the image is upright and not
//! mirrored (the top rows see only the black background beyond the floor, the light stands
//! on the +x side, which Mitsuba's `lookat` camera puts on the image's right).
//!
//! A regenerated scene without its reference, or a reference left from another run of the
//! scene files, fails here before any BSDF comparison uses it.

use luch::film::read_image;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

const W: usize = 64;
const H: usize = 48;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba")
}

/// Scene names: the `*.xml` files of tests/data/mitsuba.
fn scenes() -> BTreeSet<String> {
    std::fs::read_dir(dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "xml"))
        .map(|p| p.file_stem().unwrap().to_str().unwrap().to_string())
        .collect()
}

/// A float32 little-endian C-order .npy of shape (H, W, 3), as numpy writes it.
fn read_var(path: &Path) -> Vec<f32> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..6], b"\x93NUMPY", "{}", path.display());
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
    assert!(
        header.contains("'<f4'")
            && header.contains("'fortran_order': False")
            && header.contains(&format!("({H}, {W}, 3)")),
        "{}: {header}",
        path.display()
    );
    let v: Vec<f32> = b[10 + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    assert_eq!(v.len(), W * H * 3, "{}", path.display());
    v
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()).max(1e-30)
}

#[test]
fn every_mitsuba_scene_has_a_whole_upright_reference() {
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir().join("ref/refs.json")).unwrap())
            .unwrap();
    let recorded: BTreeSet<String> = json["scenes"]
        .as_object()
        .unwrap()
        .keys()
        .cloned()
        .collect();
    let names = scenes();
    assert_eq!(names.len(), 34, "{names:?}");
    assert_eq!(recorded, names, "refs.json scenes vs the XML files");
    assert_eq!(json["variant"], "llvm_ad_rgb");
    assert_eq!(json["mitsuba_version"], "3.9.1");
    let spp = json["spp"].as_u64().unwrap();
    assert_eq!(
        spp,
        json["passes"].as_u64().unwrap() * json["pass_spp"].as_u64().unwrap()
    );

    for name in &names {
        let rec = &json["scenes"][name];
        let (w, h, px) = read_image(&dir().join(format!("ref/{name}.exr"))).unwrap();
        assert_eq!((w as usize, h as usize), (W, H), "{name}");
        assert!(
            px.iter().flatten().all(|v| v.is_finite() && *v >= 0.0),
            "{name}: a negative or non-finite pixel"
        );
        let var = read_var(&dir().join(format!("ref/{name}_var.npy")));
        assert!(
            var.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{name}: a negative or non-finite variance"
        );

        // The recorded statistics came from the float64 mean; the files hold float32, whose
        // rounding (relative 6e-8 per value) moves a mean over 3072 values by far less than
        // 1e-6 of it.
        for c in 0..3 {
            let m = px.iter().map(|p| p[c] as f64).sum::<f64>() / (W * H) as f64;
            let want = rec["mean_rgb"][c].as_f64().unwrap();
            assert!(
                close(m, want, 1e-6),
                "{name} channel {c}: mean {m} vs {want}"
            );
        }
        let mv = var.iter().map(|&v| v as f64).sum::<f64>() / var.len() as f64;
        let want = rec["mean_var"].as_f64().unwrap();
        assert!(
            close(mv, want, 1e-5),
            "{name}: mean variance {mv} vs {want}"
        );
        let black = px.iter().filter(|p| p.iter().all(|&v| v == 0.0)).count();
        assert_eq!(
            black as u64,
            rec["black_pixels"].as_u64().unwrap(),
            "{name}: black pixels"
        );
        // A black pixel saw nothing in any sample: its variance is exactly zero.
        for (i, p) in px.iter().enumerate() {
            if p.iter().all(|&v| v == 0.0) {
                assert_eq!(&var[i * 3..i * 3 + 3], &[0.0; 3], "{name} pixel {i}");
            }
        }

        // Upright: the top six rows see only the background beyond the floor's far edge (black,
        // or for the environment-map scenes the blue sky: bluer than red everywhere, where
        // the ground below the horizon is browner); the bottom row sees the lit floor
        // everywhere.
        if name.starts_with("envmap") {
            assert!(
                px[..6 * W].iter().all(|p| p[2] > p[0] && p[0] > 0.0),
                "{name}: the top rows are not sky (image upside down?)"
            );
        } else {
            assert!(
                px[..6 * W].iter().flatten().all(|&v| v == 0.0),
                "{name}: the top rows are not black (image upside down?)"
            );
        }
        assert!(
            px[(H - 1) * W..].iter().all(|p| p.iter().any(|&v| v > 0.0)),
            "{name}: the bottom row is not all lit floor"
        );
        // Not mirrored: the light at x = +3 lights the right half of the near floor more (the
        // references show about 1.5 times; 1.2 leaves room for noise and the object's shadow).
        // The emitter cases' lights are on the +x side too (spot 1.28×, hide_emitters 1.57×);
        // the directional light lights the near floor evenly and casts the sphere's shadow to
        // the left, so its whole image is compared (1.24×). The environment maps' sun is at +x
        // behind the sphere (1.32×, 1.33×).
        let y0 = if name == "directional" { 0 } else { H - 8 };
        let half = |x0: usize| {
            let mut s = 0.0f64;
            for y in y0..H {
                for x in x0..x0 + W / 2 {
                    s += px[y * W + x].iter().map(|&v| v as f64).sum::<f64>();
                }
            }
            s
        };
        let (left, right) = (half(0), half(W / 2));
        assert!(
            right > 1.2 * left,
            "{name}: near floor left {left} right {right} (mirrored?)"
        );
    }
}
