//! luch's render of tests/data/gltf/cornell_tex.glb (benches/peers/gltf_assets.py: textured
//! diffuse walls and floor, a normal-mapped back wall, a ceiling light with an emissive
//! texture, a rough metal box) against Blender Cycles' render of the same file
//! (benches/peers/cycles_gltf.py: 8 passes × 512 spp, their mean and the variance of that
//! mean, as .npy), where the two material models agree (docs/gltf.md, "Compared with Blender Cycles"):
//! the blocks that see the metal box are measured and reported, not tested.
//! The test skips, saying so, when the reference is missing.

use luch::io::npy::read_npy;
use std::path::Path;

/// The reference: per pixel (row-major, top row first), Cycles' mean and its variance.
struct Cycles {
    mean: Vec<[f64; 3]>,
    var: Vec<[f64; 3]>,
}

fn npy(path: &Path, w: usize, h: usize) -> Vec<[f64; 3]> {
    let a = read_npy(&std::fs::read(path).unwrap()).unwrap();
    assert_eq!(a.shape, [h, w, 3], "{}", path.display());
    let v: Vec<f32> = a.to_vec().unwrap();
    v.chunks_exact(3)
        .map(|c| [c[0] as f64, c[1] as f64, c[2] as f64])
        .collect()
}
use std::process::Command;

const SEEDS: usize = 8;
const SPP: &str = "64";
/// Blocks of B×B pixels are compared.
const B: usize = 8;

#[test]
fn cornell_tex_matches_cycles_within_noise() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/gltf");
    let (mean, var) = (
        dir.join("cornell_tex_cycles_mean.npy"),
        dir.join("cornell_tex_cycles_var.npy"),
    );
    if !mean.exists() || !var.exists() {
        eprintln!(
            "skipped: no Cycles reference {} (make it with benches/peers/cycles_gltf.py)",
            mean.display()
        );
        return;
    }
    let (w, h) = (160, 120);
    let cycles = Cycles {
        mean: npy(&mean, w, h),
        var: npy(&var, w, h),
    };
    let tmp = std::env::temp_dir().join(format!("luch-gltf-cycles-{}", std::process::id()));
    std::fs::create_dir_all(&tmp).unwrap();
    // SEEDS independent renders (bilinear lookups, as Cycles' image textures: no mip maps).
    let mut renders = Vec::new();
    for seed in 0..SEEDS {
        let out = tmp.join(format!("s{seed}.exr"));
        let seed = seed.to_string();
        let o = Command::new(env!("CARGO_BIN_EXE_luch"))
            .args([
                "render",
                dir.join("cornell_tex.glb").to_str().unwrap(),
                "--width",
                "160",
                "--height",
                "120",
                "--spp",
                SPP,
                "--max-depth",
                "8",
                "--texture-filter",
                "bilinear",
                "--seed",
                &seed,
                "-q",
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let (rw, rh, px) = luch::film::read_image(&out).unwrap();
        assert_eq!((rw as usize, rh as usize), (w, h));
        renders.push(px);
    }
    std::fs::remove_dir_all(&tmp).ok();
    let metal = metal_blocks();
    let (mut metal_l, mut metal_c) = (0.0f64, 0.0f64);
    // Per block and channel: luch's mean over seeds and the variance of that mean (from the
    // spread of the seeds, 7 degrees of freedom), Cycles' mean and variance.
    let (bw, bh) = (w / B, h / B);
    let mut z2 = Vec::new();
    let mut worst = (0.0f64, 0, 0, 0);
    let (mut sum_l, mut sum_c) = ([0.0f64; 3], [0.0f64; 3]);
    for by in 0..bh {
        for bx in 0..bw {
            for c in 0..3 {
                let block = |img: &dyn Fn(usize) -> f64| {
                    let mut s = 0.0;
                    for y in by * B..(by + 1) * B {
                        for x in bx * B..(bx + 1) * B {
                            s += img(y * w + x);
                        }
                    }
                    s / (B * B) as f64
                };
                let per_seed: Vec<f64> =
                    renders.iter().map(|r| block(&|i| r[i][c] as f64)).collect();
                let ml = per_seed.iter().sum::<f64>() / SEEDS as f64;
                let vl = per_seed.iter().map(|v| (v - ml).powi(2)).sum::<f64>()
                    / ((SEEDS - 1) * SEEDS) as f64;
                let mc = block(&|i| cycles.mean[i][c]);
                let vc = block(&|i| cycles.var[i][c]) / (B * B) as f64;
                sum_l[c] += ml;
                sum_c[c] += mc;
                if metal(bx, by) {
                    // Measured and reported, not tested (docs/gltf.md: Cycles' F82-tint
                    // metal against luch's conductor with η from F0).
                    metal_l += ml;
                    metal_c += mc;
                    continue;
                }
                let v = vl + vc;
                if v <= 0.0 {
                    assert!(
                        (ml - mc).abs() <= 1e-6,
                        "block ({bx}, {by}) {c}: {ml} vs {mc}"
                    );
                    continue;
                }
                let z = (ml - mc) / v.sqrt();
                z2.push(z * z);
                if z.abs() > worst.0.abs() {
                    worst = (z, bx, by, c);
                }
            }
        }
    }
    // Mean bias per channel below 1 % (the bound).
    for c in 0..3 {
        let rel = (sum_l[c] - sum_c[c]) / sum_c[c];
        assert!(
            rel.abs() < 0.01,
            "channel {c}: luch mean {} against Cycles {} ({:+.2} %)",
            sum_l[c] / (bw * bh) as f64,
            sum_c[c] / (bw * bh) as f64,
            100.0 * rel
        );
    }
    // With agreeing models each z is Student-t with 7 degrees of freedom (luch's variance is
    // estimated from 8 seeds; Cycles' from 8 passes is far smaller): E[z²] = 7/5 = 1.4 and
    // Var[z²] = E[t⁴] − 1.4² = 3·49/(5·3) − 1.96 = 7.84, so the mean over n blocks has
    // standard deviation √(7.84/n) (0.093 for the 900 block-channels here): the bound is the
    // mean plus 6 of those.
    let n = z2.len() as f64;
    let mean_z2 = z2.iter().sum::<f64>() / n;
    let bound = 1.4 + 6.0 * (7.84 / n).sqrt();
    assert!(
        mean_z2 < bound,
        "mean z² {mean_z2:.3} over {n} block-channels exceeds {bound:.3}; worst z {:.2} at \
         block ({}, {}) channel {}",
        worst.0,
        worst.1,
        worst.2,
        worst.3
    );
    eprintln!(
        "cornell_tex vs Cycles: mean z² {mean_z2:.3} over {n} block-channels (bound \
         {bound:.3}), worst z {:.2} at block ({}, {}) channel {}; the metal box's blocks: \
         luch {:+.2} % against Cycles",
        worst.0,
        worst.1,
        worst.2,
        worst.3,
        100.0 * (metal_l / metal_c - 1.0)
    );
}

/// The blocks that see the metal box or the floor it lights: the screen rectangle of its
/// corners (node "goldbox": translation (−0.35, 0.6, −0.3), 30° about y, scale (0.55, 1.2,
/// 0.55) of the unit cube) through the file's camera (eye (0, 1, 3.6) looking along −z,
/// yfov 0.6981317, aspect 4/3), widened by one block on each side and extended to the
/// bottom of the image.
fn metal_blocks() -> impl Fn(usize, usize) -> bool {
    let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let th = (0.6981317f64 / 2.0).tan();
    let (mut x0, mut x1, mut y0) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY);
    for k in 0..8 {
        let p = [k & 1, (k >> 1) & 1, (k >> 2) & 1].map(|b| b as f64 - 0.5);
        let (x, y, z) = (p[0] * 0.55, p[1] * 1.2, p[2] * 0.55);
        let w = [c * x + s * z - 0.35, y + 0.6, -s * x + c * z - 0.3];
        let d = [w[0], w[1] - 1.0, w[2] - 3.6];
        let px = (d[0] / -d[2] / (th * 4.0 / 3.0) + 1.0) / 2.0 * 160.0;
        let py = (1.0 - d[1] / -d[2] / th) / 2.0 * 120.0;
        (x0, x1, y0) = (x0.min(px), x1.max(px), y0.min(py));
    }
    let (bx0, bx1, by0) = (
        (x0 / B as f64) as usize - 1,
        (x1 / B as f64) as usize + 1,
        (y0 / B as f64) as usize - 1,
    );
    move |bx, by| (bx0..=bx1).contains(&bx) && by >= by0
}
