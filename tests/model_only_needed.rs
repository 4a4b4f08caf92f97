//! "Model only what a scene needs" (issue 5): the kernels and stages a scene does not use
//! never run. Proved from the stage statistics and the BVH's analytic-test counter; this file
//! is its own test binary because that counter is global (tests in one binary run in
//! parallel).

// The test reads the kernel counters, which exist only with debug assertions (the test
// profile): a release test build leaves the file out rather than failing to compile.
#![cfg(debug_assertions)]

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::path::render;
use luch::integrator::RenderSettings;
use luch::scene::desc::{Affine, Background, Geometry, MaterialKind, PointLight};

mod common;
use common::scene_builders::{mat, run, scene, shape};
use luch::wavefront::shade::tables::{
    MAT_DIELECTRIC, MAT_DIFFUSE, MAT_GLOSSY, MAT_MIRROR, MAT_PHONG,
};

#[test]
fn only_what_the_scene_needs_runs() {
    // 1. A triangle-only scene (the Cornell box): no analytic kernel is ever called.
    let _ = luch::accel::counters::take_analytic();
    let w = luch::scene::cornell::world();
    let (tracer, _) = make_tracer(&w, TracerKind::Bvh).unwrap();
    let s = RenderSettings {
        spp: 1,
        width: 32,
        height: 32,
        ..RenderSettings::default()
    };
    let small = w.clone();
    let r = render(&small, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(
        luch::accel::counters::take_analytic(),
        0,
        "analytic kernel in a triangle scene"
    );
    assert_eq!(r.stats.shade.analytic, 0);
    assert!(!small.features.analytic && !small.features.dielectric);
    // 2. No dielectric in the scene: the dielectric kernel never ran; with one it did.
    assert_eq!(r.stats.shade.by_material[MAT_DIELECTRIC as usize], 0);
    assert!(r.stats.shade.by_material[MAT_DIFFUSE as usize] > 0);
    let mut d = scene([0.0, 0.0, 4.0], [0.0; 3], 30.0, 16, 4);
    d.background = Background::Constant([1.0; 3]);
    d.materials.push(mat(
        "glass",
        MaterialKind::Dielectric {
            ior: 1.5,
            ext_ior: 1.0,
        },
        [0.0; 3],
    ));
    d.shapes
        .push(shape("ball", 0, Geometry::Sphere, Affine::IDENTITY));
    let (w, r) = run(&d, 1);
    assert!(w.features.dielectric && w.features.analytic);
    assert!(r.stats.shade.by_material[MAT_DIELECTRIC as usize] > 0);
    assert!(r.stats.shade.analytic > 0);
    for k in [MAT_DIFFUSE, MAT_MIRROR, MAT_PHONG, MAT_GLOSSY] {
        assert_eq!(r.stats.shade.by_material[k as usize], 0);
    }
    // 3. No lights: no light sample is taken (and no shadow ray traced).
    assert!(!w.features.nee());
    assert_eq!(r.stats.shade.light_samples, 0);
    assert_eq!(r.stats.rays_shadow, 0);
    // ... while the same scene with a diffuse ball and a point light takes them.
    d.materials[0].kind = MaterialKind::Diffuse {
        reflectance: [0.5; 3],
    };
    d.point_lights.push(PointLight {
        position: [0.0, 3.0, 3.0],
        intensity: [1.0; 3],
    });
    let (w, r) = run(&d, 1);
    assert!(w.features.nee());
    assert!(r.stats.shade.light_samples > 0 && r.stats.rays_shadow > 0);
}
