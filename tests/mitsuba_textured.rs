//! Issue 14's first "Done when": the textured OBJ+MTL scene of scenes/textured/ (a tiled floor
//! from `map_Kd`, a bump-mapped sphere from `bump`, a rough metal sphere whose roughness is a
//! `map_Ns` texture, an alpha-cut lattice from `map_d`, lit only by a lat-long HDR sky with a
//! sun) rendered by luch from textured.toml, against Mitsuba 3.9.1's render of the same OBJ
//! files and images (textured.xml, the MTL materials as Mitsuba plugins): 65,536 spp,
//! llvm_ad_rgb, with the per-pixel variance of the mean (benches/peers/mitsuba_textured.py
//! writes the assets and the reference, tests/data/textured/).
//!
//! luch looks textures up bilinearly here (`TextureFilter::Bilinear`), as Mitsuba's `bitmap`
//! does: ray cones, the default in textured scenes, blur by a footprint that vanishes only as
//! spp grows, so at a finite spp the two would estimate different images.
//!
//! Asserted, at N = 256 spp (independent sampler in both):
//! - every pixel finite;
//! - the image mean within 1 % of the reference's per channel; its standard error (from
//!   Mitsuba's per-sample variance at N spp) is 0.04–0.11 % (asserted below 0.2 %) and the
//!   reference's under 0.01 %, so a correct renderer stays within 0.55 % (5σ) and the 1 %
//!   bound fails only on a bias;
//! - relMSE (mean over pixels and channels of (L − R)² / (R² + 0.01)) with the reference's
//!   own part removed ≤ 1.25 × Mitsuba's expected relMSE at N spp: E[relMSE] =
//!   mean(σ²₁/N / (R² + 0.01)) for an unbiased renderer of per-sample variance σ²₁, which for
//!   Mitsuba is known from the reference (σ²₁ = 65,536 × its variance of the mean); a bias b
//!   adds mean(b² / (R² + 0.01));
//! - the z-score of the image mean and of every 8×8 block mean, per channel, |z| < 5
//!   (z = Σ(L − R) / sqrt(Σ var_L + Σ var_R), var_L the larger of luch's own variance of the
//!   mean and Mitsuba's per-sample variance / N: 192 blocks × 3 channels, each beyond 5 with
//!   probability 6e-7 for a correct renderer);
//! - per pixel (textures are patterns a pixel wide that a block mean could average away): at
//!   most 3 of the 36,864 values beyond 5σ and mean z² < 1.3.
//!
//! Skips, saying so, when the reference is missing (run the script's `reference` step).

mod common;
use common::reference::{self, mean_rgb};
use std::path::{Path, PathBuf};

const SPP: u32 = 256;
const REF_SPP: f64 = 65536.0;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ref_paths() -> Option<(PathBuf, PathBuf)> {
    let d = root().join("tests/data/textured");
    let (exr, var) = (d.join("ref.exr"), d.join("ref_var.npy"));
    (exr.exists() && var.exists()).then_some((exr, var))
}

struct Outcome {
    bias: [f64; 3],
    se: [f64; 3],
    ours: f64,
    peer: f64,
    z_all: [f64; 3],
    z_block_max: f64,
    blocks_over: usize,
    pixels_over: usize,
    mean_z2: f64,
}

fn compare(scene: &Path, exr: &Path, var_npy: &Path) -> Outcome {
    let (world, mut settings) = luch::load_scene(scene.to_str().unwrap()).unwrap();
    settings.spp = SPP;
    settings.seed = 14;
    settings.texture_filter = luch::scene::desc::TextureFilter::Bilinear;
    let image = luch::render(&world, &settings, None).unwrap();
    let (w, h) = (image.width() as usize, image.height() as usize);
    let r = reference::load(exr, var_npy, REF_SPP, w);
    assert_eq!((r.width, r.height), (w, h), "reference size");
    let img = image.film().mean();
    let var = image
        .film()
        .variance_of_mean()
        .expect("this film's sums are per-pixel samples");
    let bad = img.iter().flatten().filter(|x| !x.is_finite()).count();
    assert_eq!(bad, 0, "{}: non-finite pixel values", scene.display());

    let (m, mr) = (mean_rgb(&img), r.mean_rgb());
    let bias = [0, 1, 2].map(|c| m[c] / mr[c] - 1.0);
    let n = (w * h) as f64;
    let se = [0, 1, 2].map(|c| {
        let v: f64 = r.sample_var.iter().map(|s| s[c] / SPP as f64).sum();
        v.sqrt() / n / mr[c]
    });
    let (e, refpart) = r.relmse(&img);
    let ours = e - refpart;
    let peer = r.peer_relmse(SPP);

    let z_of = |pixels: &mut dyn Iterator<Item = usize>| -> [f64; 3] {
        let (mut d, mut v) = ([0.0; 3], [0.0; 3]);
        for i in pixels {
            for c in 0..3 {
                d[c] += img[i][c] as f64 - r.mean[i][c];
                // luch's variance of the mean from its own samples, or Mitsuba's per-sample
                // variance over N where larger: rare bright paths (the sun in the rough
                // metal) that N samples miss make a sample variance too small, never too
                // large.
                let predicted = r.sample_var[i][c] / SPP as f64;
                v[c] += (var[i][c] as f64).max(predicted) + r.var[i][c];
            }
        }
        [0, 1, 2].map(|c| if v[c] > 0.0 { d[c] / v[c].sqrt() } else { 0.0 })
    };
    let z_all = z_of(&mut (0..w * h));
    let (mut z_block_max, mut blocks_over) = (0.0f64, 0);
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let z = z_of(&mut (0..64).map(|k| (by * 8 + k / 8) * w + bx * 8 + k % 8));
            for zc in z {
                z_block_max = z_block_max.max(zc.abs());
                blocks_over += usize::from(zc.abs() > 5.0);
            }
        }
    }
    let (mut pixels_over, mut z2, mut n2) = (0, 0.0, 0);
    for (i, (vl, vr)) in var.iter().zip(&r.var).enumerate() {
        for (c, zc) in z_of(&mut std::iter::once(i)).into_iter().enumerate() {
            pixels_over += usize::from(zc.abs() > 5.0);
            if vl[c] > 0.0 || vr[c] > 0.0 {
                z2 += zc * zc;
                n2 += 1;
            }
        }
    }
    let mean_z2 = z2 / n2.max(1) as f64;
    let out = Outcome {
        bias,
        se,
        ours,
        peer,
        z_all,
        z_block_max,
        blocks_over,
        pixels_over,
        mean_z2,
    };
    println!(
        "{} {w}x{h} {SPP} spp: mean {m:.5?} vs {mr:.5?} (bias {bias:+.4?}, se {se:.4?}); \
         relMSE {e:.4e} − reference part {refpart:.2e} = {ours:.4e}; Mitsuba at {SPP} spp \
         {peer:.4e} (ratio {:.3}); image z {z_all:+.2?}; block |z| max {z_block_max:.2}, \
         {blocks_over} beyond 5; {pixels_over} pixel values beyond 5, mean z² {mean_z2:.3}",
        scene.display(),
        ours / peer
    );
    out
}

#[test]
fn textured_obj_mtl_scene_matches_mitsuba() {
    let Some((exr, var)) = ref_paths() else {
        println!(
            "SKIPPED: tests/data/textured/ref.exr or ref_var.npy is missing \
             (python3 benches/peers/mitsuba_textured.py reference writes them)"
        );
        return;
    };
    let scene = root().join("scenes/textured/textured.toml");
    let o = compare(&scene, &exr, &var);
    for c in 0..3 {
        assert!(
            o.se[c] < 0.002,
            "channel {c}: the mean's standard error {:.4} leaves the 1 % bound no margin",
            o.se[c]
        );
        assert!(
            o.bias[c].abs() < 0.01,
            "channel {c}: image mean off by {:+.4}",
            o.bias[c]
        );
        assert!(
            o.z_all[c].abs() < 5.0,
            "channel {c}: image mean z = {:+.2}",
            o.z_all[c]
        );
    }
    assert!(
        o.ours <= 1.25 * o.peer,
        "relMSE {:.4e} exceeds 1.25 × Mitsuba's {:.4e} at {SPP} spp",
        o.ours,
        o.peer
    );
    assert_eq!(
        o.blocks_over, 0,
        "{} 8×8 block means beyond 5σ (max |z| {:.2})",
        o.blocks_over, o.z_block_max
    );
    assert!(
        o.pixels_over <= 3,
        "{} pixel values beyond 5σ",
        o.pixels_over
    );
    assert!(o.mean_z2 < 1.3, "mean z² {:.3} over pixels", o.mean_z2);
}
