//! Crop windows: a cropped render is the same pixels of the uncropped one, bit for bit (camera
//! rays from the full film's pixel, random numbers keyed by the full film's pixel index,
//! filters with a footprint wider than a pixel sampling the full film's coordinates), for the
//! path tracer, the Whitted integrator and the primary-hit AOV; the image, the statistics and
//! the samples are the crop's; and bit-identical across threads, tiles and waves as before.

use luch::film::PixelSums;
use luch::integrator::aov::primary_hits;
use luch::integrator::RenderSettings;
use luch::scene::desc::{Crop, Filter, IntegratorKind, PixelSampler};
use luch::scene::CompiledScene;

const CROP: Crop = Crop {
    x: 7,
    y: 5,
    width: 19,
    height: 13,
};

fn same_bits(a: &PixelSums, b: &PixelSums) -> bool {
    (0..3).all(|c| a.sum[c] == b.sum[c] && a.sum_sq[c] == b.sum_sq[c])
}

/// Render `s` uncropped (1 thread, tile 16) and cropped to `crop` (2 threads, ragged tiles of
/// 7, waves of 333 paths, passes of 1 spp); assert the crop's image is the crop's size, each
/// of its pixels is the full film's pixel (x + crop.x, y + crop.y) bit for bit, and the
/// samples counted are the crop's. Returns how many of the crop's pixels are not black.
#[track_caller]
fn assert_crop_is_the_full_films(
    what: &str,
    world: &CompiledScene,
    s: &RenderSettings,
    crop: Crop,
) -> usize {
    let full = RenderSettings {
        crop: None,
        threads: Some(1),
        tile: 16,
        ..s.clone()
    };
    let cropped = RenderSettings {
        crop: Some(crop),
        threads: Some(2),
        tile: 7,
        wave_paths: 333,
        pass_spp: Some(1),
        ..s.clone()
    };
    let a = luch::render(world, &full, None).unwrap();
    let b = luch::render(world, &cropped, None).unwrap();
    assert_eq!((a.width(), a.height()), (s.width, s.height), "{what}");
    assert_eq!((b.width(), b.height()), (crop.width, crop.height), "{what}");
    assert_eq!(b.spp(), s.spp, "{what}");
    let crop_pixels = u64::from(crop.width * crop.height);
    assert_eq!(b.stats().samples, crop_pixels * u64::from(s.spp), "{what}");
    assert_eq!(
        b.stats().rays_primary,
        crop_pixels * u64::from(s.spp),
        "{what}"
    );
    let (fa, fb) = (a.film().sums(), b.film().sums());
    let mut lit = 0;
    for y in 0..crop.height {
        for x in 0..crop.width {
            let p = &fb[(y * crop.width + x) as usize];
            let q = &fa[((y + crop.y) * s.width + x + crop.x) as usize];
            assert!(
                same_bits(p, q),
                "{what}: crop pixel ({x}, {y}) {p:?} differs from film pixel ({}, {}) {q:?}",
                x + crop.x,
                y + crop.y
            );
            lit += usize::from(p.sum.iter().any(|&v| v > 0));
        }
    }
    lit
}

#[test]
fn a_path_traced_crop_is_the_full_films_pixels_bit_for_bit() {
    let (world, base) = luch::load_scene("cornell").unwrap();
    let base = RenderSettings {
        width: 40,
        height: 30,
        spp: 4,
        seed: 11,
        ..base
    };
    for (name, filter, sampler) in [
        ("box", Filter::Box, PixelSampler::Random),
        // Footprints wider than a pixel: samples of the crop's edge pixels land outside the
        // crop, where the full film would put them.
        (
            "tent 1.5",
            Filter::Tent { radius: 1.5 },
            PixelSampler::Random,
        ),
        (
            "gaussian",
            Filter::Gaussian { sigma: 0.8 },
            PixelSampler::Random,
        ),
        (
            "mitsuba gaussian",
            Filter::MitsubaGaussian { stddev: 0.5 },
            PixelSampler::Stratified { n: 2 },
        ),
        ("grid", Filter::Box, PixelSampler::Grid { n: 2 }),
    ] {
        let s = RenderSettings {
            filter,
            sampler,
            ..base.clone()
        };
        let lit = assert_crop_is_the_full_films(name, &world, &s, CROP);
        assert!(lit > 100, "{name}: the crop is mostly black ({lit} lit)");
    }
    // Crops at the film's corners and edges, one pixel, one row, the whole film.
    for crop in [
        Crop {
            x: 0,
            y: 0,
            width: 1,
            height: 1,
        },
        Crop {
            x: 39,
            y: 29,
            width: 1,
            height: 1,
        },
        Crop {
            x: 0,
            y: 17,
            width: 40,
            height: 1,
        },
        Crop {
            x: 33,
            y: 0,
            width: 7,
            height: 30,
        },
        Crop::full(40, 30),
    ] {
        assert_crop_is_the_full_films(&format!("crop {crop}"), &world, &base, crop);
    }
}

#[test]
fn a_thin_lens_crop_is_the_full_films_pixels() {
    let (world, s) = luch::load_scene("scenes/dof.toml").unwrap();
    let s = RenderSettings {
        width: 32,
        height: 24,
        spp: 2,
        ..s
    };
    let lit = assert_crop_is_the_full_films("dof", &world, &s, CROP);
    assert!(lit > 200, "{lit} lit");
}

#[test]
fn a_whitted_crop_is_the_full_films_pixels_bit_for_bit() {
    // Heckbert's card: grid sampler with the half-pixel compat shift; Kensler's: random
    // jitter and the square aperture's lens samples, keyed by the pixel.
    for (scene, size, spp) in [
        ("scenes/heckbert.toml", 32, 1),
        ("scenes/kensler-aek.toml", 40, 2),
    ] {
        let (world, s) = luch::load_scene(scene).unwrap();
        assert_eq!(s.integrator, IntegratorKind::Whitted);
        let s = RenderSettings {
            width: size,
            height: size - 4,
            spp,
            ..s
        };
        let lit = assert_crop_is_the_full_films(scene, &world, &s, CROP);
        assert!(lit > 0, "{scene}: the crop is black");
    }
}

#[test]
fn a_cropped_aov_is_the_full_films_pixels() {
    let (world, s) = luch::load_scene("cornell").unwrap();
    let s = RenderSettings {
        width: 40,
        height: 30,
        threads: Some(2),
        ..s
    };
    let (tracer, _) = luch::accel::tracer::make_tracer(&world, s.tracer).unwrap();
    let full = primary_hits(&world, tracer.as_ref(), &s).unwrap();
    let c = CROP;
    let cropped = RenderSettings {
        crop: Some(c),
        ..s.clone()
    };
    let h = primary_hits(&world, tracer.as_ref(), &cropped).unwrap();
    assert_eq!((h.width, h.height), (c.width, c.height));
    assert_eq!(h.depth.len(), (c.width * c.height) as usize);
    for y in 0..c.height {
        for x in 0..c.width {
            let i = (y * c.width + x) as usize;
            let j = ((y + c.y) * s.width + x + c.x) as usize;
            assert_eq!(h.depth[i].to_bits(), full.depth[j].to_bits(), "({x}, {y})");
            assert_eq!(h.prim[i], full.prim[j], "({x}, {y})");
            assert_eq!(h.dir[i], full.dir[j], "({x}, {y})");
        }
    }
    // A crop outside the film is refused, not clipped.
    let bad = RenderSettings {
        crop: Some(Crop {
            x: 30,
            y: 0,
            width: 11,
            height: 1,
        }),
        ..s
    };
    let e = primary_hits(&world, tracer.as_ref(), &bad)
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("crop 30,0,11,1 (x,y,width,height) does not lie inside the 40x30 film"),
        "{e}"
    );
}

#[test]
fn a_crop_that_does_not_fit_is_refused_by_render() {
    let (world, s) = luch::load_scene("cornell").unwrap();
    for (crop, words) in [
        (
            Crop {
                x: 0,
                y: 0,
                width: 33,
                height: 8,
            },
            "does not lie inside the 32x32 film",
        ),
        (
            Crop {
                x: 0,
                y: 32,
                width: 1,
                height: 1,
            },
            "does not lie inside the 32x32 film",
        ),
        (
            Crop {
                x: 4,
                y: 4,
                width: 0,
                height: 8,
            },
            "is empty",
        ),
    ] {
        let s = RenderSettings {
            width: 32,
            height: 32,
            spp: 1,
            crop: Some(crop),
            ..s.clone()
        };
        let e = luch::render(&world, &s, None).err().unwrap().to_string();
        assert!(
            e.starts_with("builtin:cornell: crop ") && e.contains(words),
            "{e}"
        );
    }
}
