//! Each BSDF (and shape convention) against Mitsuba 3.9.1 on a one-object scene: the Mitsuba
//! XML files of tests/data/mitsuba (a sphere or other shape on a grey floor under one
//! rectangle light, 64×48, path tracing to depth 6), rendered by luch from the same file and
//! compared with Mitsuba's 65,536-spp reference (benches/peers/mitsuba_bsdf_refs.py;
//! tests/data/mitsuba/README.md).
//!
//! The statistic is a z-score of means, not a per-pixel error (caustic scenes have heavy-tailed
//! pixels: H3's independent Mitsuba re-renders put per-pixel MSE ratios at 0.67–2.8 there,
//! while block means stay Gaussian): z = (Σ luch − Σ ref) / sqrt(Σ var_luch + Σ var_ref) over
//! the whole image and over each 8×8 block, per channel, with luch's variance of the mean
//! from its own samples (or Mitsuba's per-sample variance, where larger: see `compare`). A
//! correct renderer gives |z| > 5 with probability 6e-7 per test;
//! a 1 % bias in a diffuse-only scene gives z ≈ 17 at this sample count.

mod common;
use common::reference;
use std::path::{Path, PathBuf};

const SPP: u32 = 256;
const REF_SPP: f64 = 65536.0;

fn dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba")
}

/// (z of the image mean per channel, the largest |z| over 8×8 blocks and channels, how
/// many block tests exceed 5).
fn compare(name: &str) -> ([f64; 3], f64, usize) {
    let file = dir().join(format!("{name}.xml"));
    let (world, mut settings) = luch::load_scene(file.to_str().unwrap()).unwrap();
    settings.spp = SPP;
    settings.seed = 29;
    // Mitsuba's bitmaps are looked up bilinearly at the base level; ray-cone filtering (luch's
    // default in textured scenes) blurs by a footprint that only vanishes as spp grows, so at
    // this spp the two estimate different images. Compare the lookups that match.
    settings.texture_filter = luch::scene::desc::TextureFilter::Bilinear;
    let image = luch::render(&world, &settings, None).unwrap();
    let (w, h) = (image.width() as usize, image.height() as usize);
    let r = reference::load(
        &dir().join(format!("ref/{name}.exr")),
        &dir().join(format!("ref/{name}_var.npy")),
        REF_SPP,
        w,
    );
    let img = image.film().mean();
    let var = image
        .film()
        .variance_of_mean()
        .expect("this film's sums are per-pixel samples");
    assert!(
        img.iter().flatten().all(|x| x.is_finite()),
        "{name}: non-finite pixels"
    );
    let z_of = |pixels: &mut dyn Iterator<Item = usize>| -> [f64; 3] {
        let (mut d, mut v) = ([0.0; 3], [0.0; 3]);
        for i in pixels {
            for c in 0..3 {
                d[c] += img[i][c] as f64 - r.mean[i][c];
                // luch's variance of the mean from its own samples, or, where that is
                // smaller, Mitsuba's per-sample variance over luch's spp: rare bright paths
                // (a light seen through glass) that 256 samples miss make the sample
                // variance too small, never too large, and the same paths are sampled with
                // the same strategy by both renderers.
                let predicted = r.sample_var[i][c] / SPP as f64;
                v[c] += var[i][c].max(predicted) + r.var[i][c];
            }
        }
        [0, 1, 2].map(|c| if v[c] > 0.0 { d[c] / v[c].sqrt() } else { 0.0 })
    };
    let z_all = z_of(&mut (0..w * h));
    let (mut zmax, mut over) = (0.0f64, 0);
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let z = z_of(&mut (0..64).map(|k| (by * 8 + k / 8) * w + bx * 8 + k % 8));
            for zc in z {
                zmax = zmax.max(zc.abs());
                over += usize::from(zc.abs() > 5.0);
            }
        }
    }
    // Per pixel: textures are patterns a pixel wide, which block means could average away
    // (a checkerboard shifted by one square has the same mean); so also count single pixel
    // values beyond 5σ and the mean of z² (1 for a correct renderer, up to the variance
    // estimate's own noise).
    // Values with no variance on either side (black: no surface, or a surface no light
    // reaches) are exactly equal and left out of the mean.
    let (mut pix_over, mut z2, mut n2) = (0, 0.0, 0);
    for (i, (vl, vr)) in var.iter().zip(&r.var).enumerate() {
        let z = z_of(&mut std::iter::once(i));
        for (c, zc) in z.into_iter().enumerate() {
            pix_over += usize::from(zc.abs() > 5.0);
            if vl[c] > 0.0 || vr[c] > 0.0 {
                z2 += zc * zc;
                n2 += 1;
            }
        }
    }
    let z2 = z2 / n2.max(1) as f64;
    println!(
        "{name}: image z {z_all:+.2?}, block |z| max {zmax:.2}, {over} blocks beyond 5; \
         {pix_over} pixel values beyond 5, mean z² {z2:.3}"
    );
    PIXEL_STATS.with(|c| c.set((pix_over, z2)));
    (z_all, zmax, over)
}

thread_local! {
    /// The last `compare`'s per-pixel statistics (values beyond 5σ, mean z²).
    static PIXEL_STATS: std::cell::Cell<(usize, f64)> = const { std::cell::Cell::new((0, 0.0)) };
}

/// `assert_matches`, and per pixel: at most 2 of the 9,216 values beyond 5σ (a correct
/// renderer expects 0.006; 2 allows a rare firefly) and mean z² under 1.3 (a UV error puts
/// whole squares' edges at z of tens).
fn assert_matches_per_pixel(name: &str) {
    assert_matches(name);
    let (over, z2) = PIXEL_STATS.with(|c| c.get());
    assert!(over <= 2, "{name}: {over} pixel values beyond 5 sigma");
    assert!(z2 < 1.3, "{name}: mean z² {z2:.3} over pixels");
}

fn assert_matches(name: &str) {
    let (z, _, over) = compare(name);
    for (c, zc) in z.iter().enumerate() {
        assert!(
            zc.abs() < 5.0,
            "{name}: channel {c} image mean z = {zc:+.2}"
        );
    }
    assert_eq!(over, 0, "{name}: {over} 8×8 block means beyond 5 sigma");
}

macro_rules! cases {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                assert_matches(stringify!($name));
            }
        )*
    };
}

cases!(
    diffuse,
    disk,
    cylinder,
    cube,
    spectrum,
    conductor_au,
    roughconductor_ggx_cu,
    roughconductor_beckmann_aniso,
    plastic,
    roughplastic_ggx_nonlinear,
    roughplastic_beckmann_linear,
    dielectric,
    roughdielectric_ggx,
    thindielectric,
    twosided_roughplastic,
    blendbsdf,
    spot,
    directional,
    hide_emitters,
);

macro_rules! texture_cases {
    ($($name:ident),* $(,)?) => {
        $(
            #[test]
            fn $name() {
                assert_matches_per_pixel(stringify!($name));
            }
        )*
    };
}

texture_cases!(
    checker_sphere,
    checker_shapes,
    checker_obj_plastic,
    checker_conductor,
    bitmap_floor,
    bitmap_float,
    bitmap_raw_conductor,
    bitmap_alpha_conductor,
    envmap,
    envmap_rough,
    bumpmap_sphere,
    bumpmap_pyramid,
    normalmap_sphere,
);

/// `bitmap_floor` names one PNG in two textures (nearest + mirror on the floor, bilinear +
/// repeat on the sphere): the shading tables hold two texture rows and one image, of
/// 16×8×3 bytes; `bitmap_float` two images (a PNG and an HDR: 384 + 96 bytes).
#[test]
fn one_image_however_many_textures_name_it() {
    use luch::wavefront::shade::ShadeTables;
    let tables = |name: &str| {
        let (world, _) =
            luch::load_scene(dir().join(format!("{name}.xml")).to_str().unwrap()).unwrap();
        ShadeTables::new(&world)
    };
    let t = tables("bitmap_floor");
    assert_eq!((t.textures.len(), t.images.len()), (2, 1));
    assert_eq!(t.images[0].bytes(), 16 * 8 * 3);
    let t = tables("bitmap_float");
    assert_eq!((t.textures.len(), t.images.len()), (2, 2));
    let bytes: Vec<usize> = t.images.iter().map(|i| i.bytes()).collect();
    assert!(
        bytes.contains(&384) && bytes.contains(&(4 * 2 * 3 * 4)),
        "{bytes:?}"
    );
}
