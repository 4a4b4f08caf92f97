//! Mitsuba XML scenes of ../shared/data/scenes rendered by luch against Mitsuba 3.9.1's own
//! references (llvm_ad_rgb, 4096 spp, with the per-pixel variance of the mean): issue 13's
//! acceptance, at a quarter of the resolution to keep CI fast (the reference averaged over
//! 4×4 blocks, which is exact in expectation with the box pixel filter both files use).
//!
//! Asserted per scene: no non-finite pixel; the image mean within 1 % of the reference's per
//! channel; and the relMSE with the reference's noise removed within 1.25× of what Mitsuba
//! itself has at the same spp and resolution (its per-sample variance is known from the
//! reference: 4096 × the variance of the mean).

mod common;
use common::reference::{self, mean_rgb};
use std::path::{Path, PathBuf};

fn scenes_dir() -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/scenes");
    p.join("cbox/cbox.xml").exists().then_some(p)
}

fn check(scene: &str, name: &str, width: usize, spp: u32) {
    let Some(dir) = scenes_dir() else {
        println!("SKIPPED: ../shared/data/scenes (Mitsuba scenes and references) not found beside the repo");
        return;
    };
    let r = reference::load(
        &dir.join(format!("{scene}/ref/{name}_ref.exr")),
        &dir.join(format!("{scene}/ref/{name}_var.npy")),
        4096.0,
        width,
    );
    let file = dir.join(format!("{scene}/{name}.xml"));
    let (world, mut settings) = luch::load_scene(file.to_str().unwrap()).unwrap();
    settings.width = r.width as u32;
    settings.height = r.height as u32;
    settings.spp = spp;
    settings.seed = 13;
    let image = luch::render(&world, &settings, None).unwrap();
    let img = image.film().mean();
    let bad = img.iter().flatten().filter(|x| !x.is_finite()).count();
    assert_eq!(bad, 0, "{name}: non-finite pixel values");
    let (m, mr) = (mean_rgb(&img), r.mean_rgb());
    let bias = [0, 1, 2].map(|c| m[c] / mr[c] - 1.0);
    // The standard error of each channel's image mean (relative), from the reference's
    // per-sample variance at this spp.
    let n = (r.width * r.height) as f64;
    let se = [0, 1, 2].map(|c| {
        let v: f64 = r.sample_var.iter().map(|s| s[c] / spp as f64).sum();
        v.sqrt() / n / mr[c]
    });
    let (e, refpart) = r.relmse(&img);
    let ours = e - refpart;
    let peer = r.peer_relmse(spp);
    println!(
        "{name} {}x{} {spp} spp: mean {m:.5?} vs {mr:.5?} (bias {bias:+.4?}, se {se:.4?}); relMSE {e:.4e} − \
         reference part {refpart:.2e} = {ours:.4e}; Mitsuba at {spp} spp: {peer:.4e} (ratio {:.3})",
        r.width,
        r.height,
        ours / peer
    );
    for (c, b) in bias.iter().enumerate() {
        assert!(b.abs() < 0.01, "{name}: channel {c} mean is off by {b:+.4}");
    }
    assert!(
        ours <= 1.25 * peer,
        "{name}: relMSE {ours:.4e} exceeds 1.25 × Mitsuba's {peer:.4e}"
    );
}

#[test]
fn cbox_matches_mitsuba() {
    check("cbox", "cbox", 128, 128);
}

#[test]
fn spaceship_matches_mitsuba() {
    // 128 spp: at 64 the image mean's standard error is about 0.3 %, too close to the 1 %
    // bound; relMSE is compared with Mitsuba's at the same 128 spp.
    check("spaceship", "spaceship", 160, 128);
}
