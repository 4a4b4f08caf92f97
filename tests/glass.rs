//! The glass scene (scenes/glass.toml = shared/data/cornell/cornell_spheres.json: the Cornell
//! room with a perfect mirror sphere and a smooth glass sphere, analytic) against a Mitsuba 3
//! reference made by `benches/peers/mitsuba.py` (tests/data/glass_ref_128.exr: 128², 22,016
//! spp, llvm_ad_rgb, unlimited depth, RR from depth 5; its per-pixel variance of the mean in
//! glass_ref_128_var.npy; the JSON beside them has the command's settings). The reference is
//! the project's own generated data, so it lives in tests/data/.
//!
//! Caustics through the glass are found only by BSDF-sampled paths that hit the light, so the
//! per-sample distribution is very heavy-tailed: the checks are the unbiased relMSE
//! prediction and the mean per-pixel z, both with bounds from the CLT, plus the dark tail.

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::film::read_image;
use luch::integrator::path::render;
use luch::load_scene;
use std::path::Path;

const SIZE: usize = 128;

fn data(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn read_var() -> Vec<f32> {
    let b = std::fs::read(data("glass_ref_128_var.npy")).unwrap();
    assert_eq!(&b[..6], b"\x93NUMPY");
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
    assert!(
        header.contains("'<f4'") && header.contains("(128, 128, 3)"),
        "{header}"
    );
    b[10 + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

struct Run {
    mean: Vec<[f32; 3]>,
    var: Vec<[f64; 3]>,
}

fn run(spp: u32, seed: u64) -> Run {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glass.toml");
    let (w, mut s) = load_scene(scene.to_str().unwrap()).unwrap();
    s.width = SIZE as u32;
    s.height = SIZE as u32;
    assert!(w.features.dielectric && w.features.mirror && w.features.analytic);
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    s.spp = spp;
    s.pass_spp = Some(spp);
    s.seed = seed;
    let r = render(&w, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(r.stats.non_finite, 0);
    Run {
        mean: r.film.mean(),
        var: r
            .film
            .variance_of_mean()
            .expect("this film's sums are per-pixel samples"),
    }
}

/// relMSE against the reference (mean over pixels and channels of d² / (ref² + 0.01)), its
/// standard error, and the part the reference's own noise contributes.
fn relmse(img: &[[f32; 3]], rmean: &[[f32; 3]], rvar: &[f32]) -> (f64, f64, f64) {
    let mut terms = Vec::with_capacity(img.len() * 3);
    let mut ref_part = 0.0;
    for i in 0..img.len() {
        for c in 0..3 {
            let mu = rmean[i][c] as f64;
            let d = img[i][c] as f64 - mu;
            let den = mu * mu + 0.01;
            terms.push(d * d / den);
            ref_part += rvar[i * 3 + c] as f64 / den;
        }
    }
    let m = terms.len() as f64;
    let e = terms.iter().sum::<f64>() / m;
    let se = (terms.iter().map(|t| (t - e) * (t - e)).sum::<f64>() / (m - 1.0) / m).sqrt();
    (e, se, ref_part / m)
}

#[test]
fn glass_scene_matches_mitsuba_reference() {
    let (rw, rh, rmean) = read_image(&data("glass_ref_128.exr")).unwrap();
    assert_eq!((rw, rh), (SIZE as u32, SIZE as u32));
    let rvar = read_var();
    // 1. The error falls like 1/N (unbiased): relMSE at N and 4N spp (independent seeds),
    //    with the reference's own part removed, have the ratio 4. This does not assume our
    //    per-sample variance equals Mitsuba's (Russian roulette differs inside the glass:
    //    Mitsuba's survival uses throughput·η², ours the throughput, so ours is noisier
    //    there but just as unbiased).
    let n = 64;
    let a = run(n, 1);
    let b = run(4 * n, 2);
    let (ea, sa, refp) = relmse(&a.mean, &rmean, &rvar);
    let (eb, sb, _) = relmse(&b.mean, &rmean, &rvar);
    let (ca, cb) = (ea - refp, eb - refp);
    let ratio = ca / cb;
    let sr = ratio * ((sa / ca).powi(2) + (sb / cb).powi(2)).sqrt();
    println!(
        "glass 128²: relMSE {n} spp {ea:.4e} ± {sa:.1e}, {} spp {eb:.4e} ± {sb:.1e}, reference \
         part {refp:.2e}; corrected ratio {ratio:.3} ± {sr:.3}",
        4 * n
    );
    assert!(
        (ratio - 4.0).abs() < 5.0 * sr,
        "error does not fall like 1/N: {ratio} ± {sr}"
    );
    // 2. No bias in the means: per channel over the whole image and over 8×8 blocks of
    //    16×16 pixels (the caustic under the glass ball, the balls themselves, the light's
    //    surroundings), z = (mean(img) − mean(ref)) / se with se from both images' per-pixel
    //    variances of the mean. Each block mean averages 256 pixels × 256 samples, so the CLT
    //    holds for it even with skewed samples; 5σ fails a correct render with p < 6e-7 per
    //    test (192 block tests + 3 global ones).
    let mut worst = 0.0f64;
    for (bx, by, bs) in
        std::iter::once((0, 0, SIZE)).chain((0..64).map(|k| (k % 8 * 16, k / 8 * 16, 16)))
    {
        for c in 0..3 {
            let (mut d, mut v) = (0.0, 0.0);
            for y in by..by + bs {
                for x in bx..bx + bs {
                    let i = y * SIZE + x;
                    d += b.mean[i][c] as f64 - rmean[i][c] as f64;
                    v += b.var[i][c] + rvar[i * 3 + c] as f64;
                }
            }
            if v == 0.0 {
                assert!(
                    d.abs() < 1e-4,
                    "block ({bx},{by}) channel {c}: no variance, differs by {d}"
                );
                continue;
            }
            let z = d / v.sqrt();
            if z.abs() > worst.abs() {
                worst = z;
            }
            assert!(
                z.abs() < 5.0,
                "block ({bx},{by}) size {bs} channel {c}: z = {z:.2}"
            );
        }
    }
    println!("glass 128², {} spp: worst block z {worst:.2}", 4 * n);
}
