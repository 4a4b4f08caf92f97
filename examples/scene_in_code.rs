//! A scene built in code, not read from a file: a diffuse sphere on a diffuse disk under a
//! point light and a sky gradient, compiled once and rendered with two settings (a quick
//! preview and a final image) — the scene never changes, only the settings do.
//! `cargo run --release --example scene_in_code -- [OUT.png]`

use luch::scene::desc::{
    Affine, Background, CameraDesc, Geometry, MaterialDesc, MaterialKind, PointLight, SceneDesc,
    ShapeDesc,
};
use luch::{CompiledScene, RenderSettings};

fn main() -> luch::Result<()> {
    let out = std::env::args()
        .nth(1)
        .unwrap_or("scene_in_code.png".into());
    let material = |name: &str, kind| MaterialDesc {
        name: name.into(),
        kind,
        emission: [0.0; 3],
        two_sided: false,
        emits_both_sides: false,
        textures: Vec::new(),
        perturb: None,
        opacity: None,
    };
    let desc = SceneDesc {
        source: "scene_in_code".into(),
        base_dir: ".".into(),
        camera: CameraDesc {
            eye: [0.0, 1.0, 4.0],
            look_at: [0.0, 0.5, 0.0],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 40.0,
            lens: None,
            clip: None,
        },
        background: Background::Gradient {
            top: [0.6, 0.7, 1.0],
            bottom: [0.1, 0.1, 0.1],
        },
        materials: vec![
            material(
                "floor",
                MaterialKind::Diffuse {
                    reflectance: [0.7; 3],
                },
            ),
            material(
                "ball",
                MaterialKind::Diffuse {
                    reflectance: [0.8, 0.3, 0.2],
                },
            ),
        ],
        shapes: vec![
            ShapeDesc {
                name: "floor".into(),
                material: 0,
                geometry: Geometry::Disk,
                // The unit disk at z = 0 facing +z, turned to face +y and scaled to radius 5.
                to_world: Affine {
                    linear: [[5.0, 0.0, 0.0], [0.0, 0.0, 5.0], [0.0, -5.0, 0.0]],
                    translation: [0.0, 0.0, 0.0],
                },
                flip_normals: false,
            },
            ShapeDesc {
                name: "ball".into(),
                material: 1,
                geometry: Geometry::Sphere,
                to_world: Affine {
                    linear: [[0.5, 0.0, 0.0], [0.0, 0.5, 0.0], [0.0, 0.0, 0.5]],
                    translation: [0.0, 0.5, 0.0],
                },
                flip_normals: false,
            },
        ],
        point_lights: vec![PointLight {
            position: [2.0, 3.0, 2.0],
            intensity: [20.0; 3],
        }],
        delta_lights: Vec::new(),
        whitted: Default::default(),
    };
    let scene = CompiledScene::from_desc(&desc)?;
    let preview = RenderSettings {
        width: 160,
        height: 120,
        spp: 4,
        ..RenderSettings::default()
    };
    let quick = luch::render(&scene, &preview, None)?;
    println!(
        "preview: {} spp in {:.3} s",
        quick.spp(),
        quick.rendered.wall_seconds
    );
    let fine = RenderSettings {
        width: 640,
        height: 480,
        spp: 64,
        ..preview
    };
    let image = luch::render(&scene, &fine, None)?;
    image.write(&out)?;
    println!(
        "final: {} spp in {:.3} s: wrote {out}",
        image.spp(),
        image.rendered.wall_seconds
    );
    Ok(())
}
