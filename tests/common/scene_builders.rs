//! Scene descriptions built in code for render tests (tests/features.rs,
//! tests/model_only_needed.rs): materials, shapes, an empty scene seen by a pinhole, and a
//! render through the renderer's own tracer choice.
// Each test binary that includes this module uses its own subset.
#![allow(dead_code)]

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::path::{render, Rendered};
use luch::integrator::RenderSettings;
use luch::scene::compiled::CompiledScene;
use luch::scene::desc::{
    Affine, Background, CameraDesc, FilmDesc, Filter, Geometry, IntegratorDesc, MaterialDesc,
    MaterialKind, PixelSampler, SceneDesc, ShapeDesc,
};

pub fn scale_translate(s: [f64; 3], t: [f64; 3]) -> Affine {
    Affine {
        linear: [[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]],
        translation: t,
    }
}

pub fn mat(name: &str, kind: MaterialKind, emission: [f32; 3]) -> MaterialDesc {
    MaterialDesc {
        name: name.into(),
        kind,
        emission,
        two_sided: false,
        emits_both_sides: false,
        textures: Vec::new(),
        perturb: None,
        opacity: None,
    }
}

pub fn shape(name: &str, material: u32, geometry: Geometry, to_world: Affine) -> ShapeDesc {
    ShapeDesc {
        name: name.into(),
        material,
        geometry,
        to_world,
        flip_normals: false,
    }
}

/// A scene and its film: derefs to the scene, so tests edit `d.shapes` and `d.film` alike.
pub struct TestScene {
    pub desc: SceneDesc,
    pub film: FilmDesc,
}

impl std::ops::Deref for TestScene {
    type Target = SceneDesc;
    fn deref(&self) -> &SceneDesc {
        &self.desc
    }
}

impl std::ops::DerefMut for TestScene {
    fn deref_mut(&mut self) -> &mut SceneDesc {
        &mut self.desc
    }
}

/// A scene seen by a pinhole at `eye` looking at `look_at`, `size`² pixels.
pub fn scene(eye: [f64; 3], look_at: [f64; 3], fov: f64, size: u32, spp: u32) -> TestScene {
    let film = FilmDesc {
        width: size,
        height: size,
        spp,
        filter: Filter::Box,
        sampler: PixelSampler::Random,
        crop: None,
        tonemap: luch::film::ToneMap::Srgb,
    };
    let desc = SceneDesc {
        source: "test".into(),
        base_dir: ".".into(),
        camera: CameraDesc {
            eye,
            look_at,
            up: [0.0, 1.0, 0.0],
            fov_y_deg: fov,
            lens: None,
            clip: None,
        },
        background: Background::Constant([0.0; 3]),
        materials: Vec::new(),
        shapes: Vec::new(),
        point_lights: Vec::new(),
        delta_lights: Vec::new(),
        whitted: Default::default(),
    };
    TestScene { desc, film }
}

pub fn run(d: &TestScene, seed: u64) -> (CompiledScene, Rendered) {
    let w = CompiledScene::from_desc(&d.desc).expect("valid scene");
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).expect("tracer");
    let mut s = RenderSettings::from_file(&d.film, &IntegratorDesc::default());
    s.seed = seed;
    let r = render(&w, tracer.as_ref(), &s, None).expect("render");
    (w, r)
}
