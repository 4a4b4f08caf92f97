//! The built-in Cornell box: exactly the numbers of `shared/data/cornell/cornell_box.json`
//! (Mitsuba 3.9's `cornell_box()`, box pixel filter, 512×512, unlimited depth, Russian
//! roulette from depth 5, black background). Vertices are the file's, written out in full;
//! the file's face normals are kept too so a test can check that our winding gives them.

// The vertex digits are the file's, kept verbatim (more than f32 holds; rounding is the
// compiler's, to nearest).
#![allow(clippy::excessive_precision)]

use super::compiled::{Camera, CompiledScene, Material, Shape};
use super::desc::{
    Affine, Background, CameraDesc, FilmDesc, Geometry, IntegratorDesc, MaterialDesc, MaterialKind,
    SceneDesc, SceneFile, ShapeDesc, WhittedDesc,
};

/// One part of the box: (name, vertices, triangles, material id, the file's face normals).
pub type Part = (
    &'static str,
    &'static [[f32; 3]],
    &'static [[u32; 3]],
    u32,
    &'static [[f32; 3]],
);

/// Reflectances of the file's materials (linear RGB).
pub const WHITE: [f32; 3] = [0.885809, 0.698859, 0.666422];
pub const GREEN: [f32; 3] = [0.105421, 0.37798, 0.076425];
pub const RED: [f32; 3] = [0.570068, 0.0430135, 0.0443706];
/// Radiance of the area light (front side, -y).
pub const LIGHT_RADIANCE: [f32; 3] = [18.387, 13.9873, 6.75357];

/// Material ids in the world this module builds.
pub const MAT_WHITE: u32 = 0;
pub const MAT_GREEN: u32 = 1;
pub const MAT_RED: u32 = 2;
pub const MAT_LIGHT: u32 = 3;

/// The camera of the file: eye (0,0,3.9) looking at the origin, +y up, vertical fov 39.3077°.
pub fn camera() -> Camera {
    Camera::look_at([0.0, 0.0, 3.9], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 39.3077)
}

/// The shapes in the file's order: (name, vertices, triangles, material, face normals).
pub fn parts() -> [Part; 8] {
    [
        ("floor", &FLOOR_V, &FLOOR_T, MAT_WHITE, &FLOOR_N),
        ("ceiling", &CEILING_V, &CEILING_T, MAT_WHITE, &CEILING_N),
        ("back", &BACK_V, &BACK_T, MAT_WHITE, &BACK_N),
        (
            "green_wall",
            &GREEN_WALL_V,
            &GREEN_WALL_T,
            MAT_GREEN,
            &GREEN_WALL_N,
        ),
        ("red_wall", &RED_WALL_V, &RED_WALL_T, MAT_RED, &RED_WALL_N),
        ("short_box", &SHORT_BOX_V, &BOX_T, MAT_WHITE, &SHORT_BOX_N),
        ("tall_box", &TALL_BOX_V, &BOX_T, MAT_WHITE, &TALL_BOX_N),
        ("light", &LIGHT_V, &LIGHT_T, MAT_LIGHT, &LIGHT_N),
    ]
}

/// The Cornell box world (its settings, 512×512, 16 spp, unlimited depth, RR from depth 5,
/// are `RenderSettings::default()`; [`scene_file`] states them).
pub fn world() -> CompiledScene {
    let materials = vec![
        Material {
            reflectance: WHITE,
            emission: [0.0; 3],
        },
        Material {
            reflectance: GREEN,
            emission: [0.0; 3],
        },
        Material {
            reflectance: RED,
            emission: [0.0; 3],
        },
        // The light quad also carries the white diffuse BSDF (the file's note).
        Material {
            reflectance: WHITE,
            emission: LIGHT_RADIANCE,
        },
    ];
    let parts = parts();
    let shapes: Vec<Shape> = parts
        .iter()
        .map(|&(name, vertices, triangles, material, _)| Shape {
            name,
            vertices,
            triangles,
            material,
        })
        .collect();
    let mut w = CompiledScene::new(&shapes, materials, camera())
        .expect("the built-in Cornell box is valid");
    w.background = super::desc::Background::Constant([0.0; 3]);
    w
}

/// The Cornell box as a scene description: the same parts, materials (names white, green, red,
/// light: the light also reflects as white diffuse), camera and settings as `world()`; each
/// part is one flat-shaded `Triangles` shape in world space.
pub fn desc() -> SceneDesc {
    let diffuse = |name: &str, reflectance, emission| MaterialDesc {
        name: name.to_string(),
        kind: MaterialKind::Diffuse { reflectance },
        emission,
        two_sided: false,
        emits_both_sides: false,
        textures: Vec::new(),
        perturb: None,
        opacity: None,
    };
    let materials = vec![
        diffuse("white", WHITE, [0.0; 3]),
        diffuse("green", GREEN, [0.0; 3]),
        diffuse("red", RED, [0.0; 3]),
        diffuse("light", WHITE, LIGHT_RADIANCE),
    ];
    let shapes = parts()
        .iter()
        .map(|&(name, vertices, triangles, material, _)| ShapeDesc {
            name: name.to_string(),
            material,
            geometry: Geometry::Triangles {
                positions: vertices.to_vec(),
                triangles: triangles.to_vec(),
                normals: None,
                uvs: None,
                tangents: None,
                source: "builtin:cornell".to_string(),
            },
            to_world: Affine::IDENTITY,
            flip_normals: false,
        })
        .collect();
    SceneDesc {
        source: "builtin:cornell".to_string(),
        base_dir: std::path::PathBuf::from("."),
        camera: CameraDesc {
            eye: [0.0, 0.0, 3.9],
            look_at: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 39.3077,
            lens: None,
            clip: None,
        },
        background: Background::Constant([0.0; 3]),
        materials,
        shapes,
        point_lights: Vec::new(),
        delta_lights: Vec::new(),
        whitted: WhittedDesc::default(),
    }
}

/// The Cornell box as a scene file gives it: [`desc`] and the file's settings (512×512,
/// 16 spp, the path tracer with unlimited depth and RR from depth 5).
pub fn scene_file() -> SceneFile {
    SceneFile {
        scene: desc(),
        film: FilmDesc {
            spp: 16,
            ..FilmDesc::default()
        },
        integrator: IntegratorDesc::default(),
    }
}

const FLOOR_V: [[f32; 3]; 4] = [
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, -1.0, -1.0],
    [-1.0, -1.0, -1.0],
];
const FLOOR_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const FLOOR_N: [[f32; 3]; 2] = [[0.0, 1.0, 0.0], [0.0, 1.0, 0.0]];
const CEILING_V: [[f32; 3]; 4] = [
    [-1.0, 1.0, -1.0],
    [1.0, 1.0, -1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];
const CEILING_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const CEILING_N: [[f32; 3]; 2] = [[0.0, -1.0, 0.0], [0.0, -1.0, 0.0]];
const BACK_V: [[f32; 3]; 4] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
];
const BACK_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const BACK_N: [[f32; 3]; 2] = [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]];
const GREEN_WALL_V: [[f32; 3]; 4] = [
    [1.0, -1.0, -1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [1.0, 1.0, -1.0],
];
const GREEN_WALL_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const GREEN_WALL_N: [[f32; 3]; 2] = [[-1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]];
const RED_WALL_V: [[f32; 3]; 4] = [
    [-1.0, -1.0, 1.0],
    [-1.0, -1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, 1.0, 1.0],
];
const RED_WALL_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const RED_WALL_N: [[f32; 3]; 2] = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]];
const SHORT_BOX_V: [[f32; 3]; 24] = [
    [0.709602938, -1.0, 0.180820085],
    [0.534179915, -1.0, 0.754602938],
    [-0.0396029382, -1.0, 0.579179915],
    [0.135820085, -1.0, 0.00539706179],
    [0.709602938, -0.4, 0.180820085],
    [0.135820085, -0.4, 0.00539706179],
    [-0.0396029382, -0.4, 0.579179915],
    [0.534179915, -0.4, 0.754602938],
    [0.709602938, -1.0, 0.180820085],
    [0.709602938, -0.4, 0.180820085],
    [0.534179915, -0.4, 0.754602938],
    [0.534179915, -1.0, 0.754602938],
    [0.534179915, -1.0, 0.754602938],
    [0.534179915, -0.4, 0.754602938],
    [-0.0396029382, -0.4, 0.579179915],
    [-0.0396029382, -1.0, 0.579179915],
    [-0.0396029382, -1.0, 0.579179915],
    [-0.0396029382, -0.4, 0.579179915],
    [0.135820085, -0.4, 0.00539706179],
    [0.135820085, -1.0, 0.00539706179],
    [0.709602938, -0.4, 0.180820085],
    [0.709602938, -1.0, 0.180820085],
    [0.135820085, -1.0, 0.00539706179],
    [0.135820085, -0.4, 0.00539706179],
];
/// Both boxes index their 24 corners the same way (file order, two triangles per face).
const BOX_T: [[u32; 3]; 12] = [
    [0, 1, 2],
    [3, 0, 2],
    [4, 5, 6],
    [7, 4, 6],
    [8, 9, 10],
    [11, 8, 10],
    [12, 13, 14],
    [15, 12, 14],
    [16, 17, 18],
    [19, 16, 18],
    [20, 21, 22],
    [23, 20, 22],
];
const SHORT_BOX_N: [[f32; 3]; 12] = [
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.956304756, 0.0, 0.292371705],
    [0.956304756, 0.0, 0.292371705],
    [-0.292371705, 0.0, 0.956304756],
    [-0.292371705, 0.0, 0.956304756],
    [-0.956304756, 0.0, -0.292371705],
    [-0.956304756, 0.0, -0.292371705],
    [0.292371706, 0.0, -0.956304756],
    [0.292371706, 0.0, -0.956304756],
];
const TALL_BOX_V: [[f32; 3]; 24] = [
    [-0.139039404, -1.01, -0.65885888],
    [0.0488588798, -1.01, -0.0890394041],
    [-0.520960596, -1.01, 0.0988588798],
    [-0.70885888, -1.01, -0.470960596],
    [-0.139039404, 0.21, -0.65885888],
    [-0.70885888, 0.21, -0.470960596],
    [-0.520960596, 0.21, 0.0988588798],
    [0.0488588798, 0.21, -0.0890394041],
    [-0.139039404, -1.01, -0.65885888],
    [-0.139039404, 0.21, -0.65885888],
    [0.0488588798, 0.21, -0.0890394041],
    [0.0488588798, -1.01, -0.0890394041],
    [0.0488588798, -1.01, -0.0890394041],
    [0.0488588798, 0.21, -0.0890394041],
    [-0.520960596, 0.21, 0.0988588798],
    [-0.520960596, -1.01, 0.0988588798],
    [-0.520960596, -1.01, 0.0988588798],
    [-0.520960596, 0.21, 0.0988588798],
    [-0.70885888, 0.21, -0.470960596],
    [-0.70885888, -1.01, -0.470960596],
    [-0.139039404, 0.21, -0.65885888],
    [-0.139039404, -1.01, -0.65885888],
    [-0.70885888, -1.01, -0.470960596],
    [-0.70885888, 0.21, -0.470960596],
];
const TALL_BOX_N: [[f32; 3]; 12] = [
    [0.0, -1.0, 0.0],
    [0.0, -1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.949699126, 0.0, -0.313163806],
    [0.949699126, 0.0, -0.313163806],
    [0.313163806, 0.0, 0.949699126],
    [0.313163806, 0.0, 0.949699126],
    [-0.949699126, 0.0, 0.313163807],
    [-0.949699126, 0.0, 0.313163807],
    [-0.313163807, 0.0, -0.949699126],
    [-0.313163807, 0.0, -0.949699126],
];
const LIGHT_V: [[f32; 3]; 4] = [
    [-0.23, 0.99, -0.18],
    [0.23, 0.99, -0.18],
    [0.23, 0.99, 0.2],
    [-0.23, 0.99, 0.2],
];
const LIGHT_T: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
const LIGHT_N: [[f32; 3]; 2] = [[0.0, -1.0, 0.0], [0.0, -1.0, 0.0]];
