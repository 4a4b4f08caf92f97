//! Every shipped scene (scenes/*.toml) renders the same image, bit for bit, as before the
//! architecture rework of issue 12 (World split into scene and settings, one driver, crates
//! for the plumbing): `luch render SCENE --width 96 --height 64 --spp 4 --seed 7 --threads 2`
//! (the path or Whitted integrator the file names) and `--aov prim` (primitive ids at pixel
//! centres). The recorded values are CRC-32s of the decoded pixels (f32 bits, little-endian)
//! and of the ids, taken from renders of commit 9a30339 (before the rework).
//!
//! Floating-point results depend on the instruction set: `wide` fuses multiply-adds when the
//! build has FMA and not otherwise, so the values hold for builds with FMA at 8 lanes (the
//! AVX2 machines, and AVX-512 machines built with `--features lanes8`). Other builds skip
//! with a message saying why; their determinism is covered by tests/determinism.rs.

use luch::io::read_npy;
use std::path::{Path, PathBuf};
use std::process::Command;

/// (scene file, CRC-32 of the 96×64 image's f32 pixels, CRC-32 of the primitive-id image).
/// The images are rendered with `--sampler independent` (the values predate the Sobol
/// sampler of issue 15, which changed the default; its determinism is tests/sampler.rs').
/// Issue 13 changed the path-traced images on purpose (ids and Whitted images unchanged): the
/// error-bound spawn offset became the default and lights are picked uniformly per emitter.
const GOLDEN: &[(&str, u32, u32)] = &[
    // Issue 21 (new scenes; values from their first renders).
    ("bunny-room.toml", 0x4F18_CDAE, 0x0493_B110),
    // Issue 16 item 4 (new scenes; values from their first renders).
    ("caustic.toml", 0x1391_5C84, 0x3445_F44D),
    ("cornell.toml", 0x6BC4_DC19, 0x2C4F_8940),
    // Issue 19 item 15 moved the camera so the nearest sphere is in frame.
    ("dof.toml", 0xEA24_1EB9, 0x5FEF_FADB),
    ("gap.toml", 0x3A2B_F0CC, 0xD95B_5CE8),
    // Issue 15: `Auto` traces the glass scene (36 triangles, 2 spheres) with the brute-force
    // loop now; its triangle test rounds differently from the BVH leaves', and 39 of the
    // 6,144 id pixels take the other triangle of a tie at a shared edge (depth equal to
    // 4.8e-7).
    ("glass.toml", 0x1DA0_45FE, 0x43A6_62D7),
    // Issue 14 item 8 (new scene; values from its first render, ray cones on).
    ("grazing.toml", 0x9170_8430, 0x55B2_00E8),
    ("heckbert.toml", 0x95DF_28B8, 0x957E_4F27),
    ("kensler-aek.toml", 0x3D53_E2CB, 0x0591_E565),
    // Issue 18 (new scenes; values from their first renders).
    ("kensler-pixar-pbr.toml", 0x7569_B169, 0xEC90_BF96),
    ("kensler-pixar.toml", 0x9FB2_7351, 0x6EBE_D2EE),
    ("knot-room.toml", 0xF61F_174E, 0x79D7_038B),
    ("knot.toml", 0x1E0D_8523, 0x4B71_B294),
    ("many-lights.toml", 0xD1FC_6C65, 0xF1E0_7DC1),
    // Mitsuba's BSDFs in a scene file (new scene; values from its first render).
    ("materials.toml", 0x8538_06F8, 0x6A18_3976),
    ("primitives.toml", 0x8753_2273, 0x0BFD_E250),
];

fn crc_f32(values: impl Iterator<Item = f32>) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for v in values {
        h.update(&v.to_le_bytes());
    }
    h.finalize()
}

fn crc_u32(values: &[u32]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for v in values {
        h.update(&v.to_le_bytes());
    }
    h.finalize()
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-golden-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn luch(args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_luch"))
        .args(args)
        .output()
        .expect("run luch");
    assert!(
        o.status.success(),
        "luch {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The image and id CRCs of `scene` as this build renders it.
fn render_crcs(dir: &Path, scene: &str) -> (u32, u32) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(scene);
    let path = path.to_str().unwrap();
    let exr = dir.join(format!("{scene}.exr"));
    let npy = dir.join(format!("{scene}.npy"));
    let size = ["--width", "96", "--height", "64"];
    luch(
        &[
            &["render", path][..],
            &size,
            &["--spp", "4", "--seed", "7", "--threads", "2", "--quiet"],
            &["--sampler", "independent"],
            &["--out", exr.to_str().unwrap()],
        ]
        .concat(),
    );
    luch(
        &[
            &["render", path][..],
            &size,
            &["--aov", "prim", "--quiet", "--out", npy.to_str().unwrap()],
        ]
        .concat(),
    );
    let (w, h, px) = luch::film::read_image(&exr).expect("image");
    assert_eq!((w, h), (96, 64), "{scene}");
    let ids = read_npy(&std::fs::read(&npy).unwrap())
        .expect("ids")
        .to_vec::<u32>()
        .expect("u32 ids");
    (crc_f32(px.iter().flatten().copied()), crc_u32(&ids))
}

#[test]
fn shipped_scenes_render_the_images_they_rendered_before() {
    let lanes = luch::kernels::simd::LANES;
    let fma = cfg!(target_feature = "fma");
    // Every scene file is listed: a new one must get its values here.
    let mut files: Vec<String> = std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    files.sort();
    let listed: Vec<&str> = GOLDEN.iter().map(|g| g.0).collect();
    assert_eq!(files, listed, "scenes/*.toml and GOLDEN differ");
    if !(lanes == 8 && fma) {
        eprintln!(
            "SKIPPED: the golden values are for 8-lane builds with FMA; this build has {lanes} \
             lanes, FMA {fma} (build with --features lanes8 on an AVX-512 machine to check)"
        );
        return;
    }
    let dir = scratch();
    let mut wrong = Vec::new();
    for &(scene, img, ids) in GOLDEN {
        if scene == "bunny-room.toml"
            && !Path::new(concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../shared/data/meshes"
            ))
            .exists()
        {
            eprintln!("skipping {scene}: it reads ../shared/data, which is absent");
            continue;
        }
        let got = render_crcs(&dir, scene);
        println!("{scene}: image {:#010X}, ids {:#010X}", got.0, got.1);
        if got != (img, ids) {
            wrong.push(format!(
                "{scene}: image {:#010X} (want {img:#010X}), ids {:#010X} (want {ids:#010X})",
                got.0, got.1
            ));
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    assert!(wrong.is_empty(), "changed images:\n{}", wrong.join("\n"));
}
