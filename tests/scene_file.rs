//! The TOML scene format: every element parses to the expected `SceneDesc`, every error class
//! gives its exact `file:line:column: key.path: …` prefix, the shipped scenes parse (and
//! `scenes/cornell.toml` is the built-in Cornell box), and no input panics.

use luch::scene::cornell;
use luch::scene::desc::*;
use luch::scene::format::toml::{
    frame, load_scene_desc, load_scene_file, parse_scene_desc, parse_scene_file, rotation,
};
use luch::scene::format::toml_reader as toml;
use std::path::Path;

fn parse(text: &str) -> SceneDesc {
    match parse_scene_desc("t.toml", text, Path::new("tests/data/scenes")) {
        Ok(d) => d,
        Err(e) => panic!("{e}\n--- input:\n{text}"),
    }
}

/// The scene and the file's settings tables.
fn parse_file(text: &str) -> SceneFile {
    match parse_scene_file("t.toml", text, Path::new("tests/data/scenes")) {
        Ok(d) => d,
        Err(e) => panic!("{e}\n--- input:\n{text}"),
    }
}

fn error(text: &str) -> String {
    match parse_scene_desc("t.toml", text, Path::new("tests/data/scenes")) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e.0,
    }
}

#[track_caller]
fn assert_prefix(text: &str, prefix: &str) {
    let e = error(text);
    assert!(e.starts_with(prefix), "\n got: {e}\nwant: {prefix}…");
}

/// A minimal valid scene to which a test appends.
const CAM: &str = "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
                   [materials.m]\ntype = \"diffuse\"\nreflectance = 0.5\n";

fn with_shape(shape: &str) -> String {
    format!("{CAM}[[shapes]]\nmaterial = \"m\"\n{shape}")
}

fn close(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() <= tol)
}

/// Round-off allowance for transforms built from a few products and sums of O(1) numbers in
/// f64: each entry carries at most a few ulps (k·2^-53, k < 20), so 1e-14 on O(1..10) values.
const TOL: f64 = 1e-13;

// -------------------------------------------------------------------------------------------
// Shipped scenes.

#[test]
fn every_shipped_scene_parses() {
    let mut n = 0;
    for e in std::fs::read_dir("scenes").unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            if p.ends_with("bunny-room.toml")
                && !std::path::Path::new("../shared/data/meshes/stanford-bunny.ply").exists()
            {
                eprintln!("skipping scenes/bunny-room.toml: ../shared/data is absent");
                continue;
            }
            let d = load_scene_desc(p.to_str().unwrap()).unwrap_or_else(|e| panic!("{e}"));
            assert!(!d.shapes.is_empty(), "{}", p.display());
            n += 1;
        }
    }
    // The primitives scene's polygons face the camera (+z side), and every primitive is there.
    let d = load_scene_desc("scenes/primitives.toml").unwrap();
    for name in ["hexagon", "star"] {
        let s = d.shapes.iter().find(|s| s.name == name).unwrap();
        assert!(matches!(s.geometry, Geometry::Polygon { .. }));
        assert!(s.to_world.vector([0.0, 0.0, 1.0])[2] > 0.99, "{name}");
    }
    let kinds: std::collections::BTreeSet<String> = d
        .shapes
        .iter()
        .map(|s| {
            format!("{:?}", s.geometry)
                .split([' ', '{'])
                .next()
                .unwrap()
                .to_string()
        })
        .collect();
    assert_eq!(
        kinds.into_iter().collect::<Vec<_>>(),
        [
            "Box",
            "Cone",
            "Disk",
            "Plane",
            "Polygon",
            "Sphere",
            "Triangles"
        ]
    );
    assert!(d.materials.iter().any(|m| m.is_emissive()) && !d.point_lights.is_empty());
    println!("{n} scenes parsed");
    assert!(n >= 5, "found {n} scenes");
}

#[test]
fn cornell_toml_is_the_builtin_cornell_box() {
    let SceneFile {
        scene: file,
        film,
        integrator,
    } = load_scene_file("scenes/cornell.toml").unwrap();
    let builtin_file = cornell::scene_file();
    let builtin = builtin_file.scene;
    assert_eq!(file.materials, builtin.materials);
    assert_eq!(file.shapes.len(), builtin.shapes.len());
    for (a, b) in file.shapes.iter().zip(&builtin.shapes) {
        assert_eq!(a.name, b.name);
        assert_eq!(a.material, b.material, "{}", a.name);
        assert_eq!(a.to_world, b.to_world, "{}", a.name);
        match (&a.geometry, &b.geometry) {
            (
                Geometry::Triangles {
                    positions: pa,
                    triangles: ta,
                    normals: na,
                    ..
                },
                Geometry::Triangles {
                    positions: pb,
                    triangles: tb,
                    normals: nb,
                    ..
                },
            ) => {
                // Bit-exact: quads rebuild the file's corners in f64 and round once.
                assert_eq!(pa, pb, "{}", a.name);
                assert_eq!(ta, tb, "{}", a.name);
                assert_eq!((na, nb), (&None, &None));
            }
            _ => panic!("{}: not triangles", a.name),
        }
    }
    assert_eq!(file.camera, builtin.camera);
    assert_eq!(integrator, builtin_file.integrator);
    assert_eq!(file.background, builtin.background);
    assert_eq!(file.point_lights, builtin.point_lights);
    assert_eq!(
        (film.width, film.height, film.filter),
        (512, 512, Filter::Box)
    );
    assert_eq!(film.sampler, PixelSampler::Random);
    assert_eq!(film.spp, 64);
    assert_eq!(file.base_dir, Path::new("scenes"));
}

#[test]
fn glass_toml_is_cornell_spheres() {
    let d = load_scene_desc("scenes/glass.toml").unwrap();
    let m = |n: &str| d.materials.iter().position(|m| m.name == n).unwrap() as u32;
    assert_eq!(
        d.materials[m("glass") as usize].kind,
        MaterialKind::Dielectric {
            ior: 1.5,
            ext_ior: 1.0
        }
    );
    assert_eq!(
        d.materials[m("mirror") as usize].kind,
        MaterialKind::Mirror {
            reflectance: [1.0; 3]
        }
    );
    let spheres: Vec<_> = d
        .shapes
        .iter()
        .filter(|s| s.geometry == Geometry::Sphere)
        .collect();
    assert_eq!(spheres.len(), 2);
    for (s, c, mat) in [
        (spheres[0], [-0.45, -0.65, -0.35], "mirror"),
        (spheres[1], [0.45, -0.65, 0.35], "glass"),
    ] {
        assert_eq!(s.material, m(mat));
        assert_eq!(s.to_world.translation, c);
        assert_eq!(
            s.to_world.linear,
            [[0.35, 0.0, 0.0], [0.0, 0.35, 0.0], [0.0, 0.0, 0.35]]
        );
    }
    // The room and light are the Cornell box's, without its blocks.
    let cb = cornell::desc();
    let room: Vec<_> = cb
        .shapes
        .iter()
        .filter(|s| !s.name.ends_with("_box"))
        .collect();
    let tris: Vec<_> = d
        .shapes
        .iter()
        .filter(|s| matches!(s.geometry, Geometry::Triangles { .. }))
        .collect();
    assert_eq!(tris.len(), room.len());
    for (a, b) in tris.iter().zip(room) {
        assert_eq!(
            (a.name.as_str(), &a.geometry_positions()),
            (b.name.as_str(), &b.geometry_positions())
        );
    }
}

trait Positions {
    fn geometry_positions(&self) -> Vec<[f32; 3]>;
}

impl Positions for ShapeDesc {
    fn geometry_positions(&self) -> Vec<[f32; 3]> {
        match &self.geometry {
            Geometry::Triangles { positions, .. } => positions.clone(),
            _ => Vec::new(),
        }
    }
}

#[test]
fn builtin_names_load_and_builtin_key_overrides() {
    assert_eq!(load_scene_desc("cornell").unwrap(), cornell::desc());
    let SceneFile { scene: d, film, .. } = parse_file(
        "builtin = \"cornell\"\n[film]\nspp = 9\nsampler = \"grid\"\n[camera]\nfov = 50\n\
         [materials.red]\ntype = \"diffuse\"\nreflectance = [0.9, 0.0, 0.0]\n\
         [[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 0.2\nmaterial = \"red\"\n",
    );
    let cb = cornell::desc();
    assert_eq!(film.sampler, PixelSampler::Grid { n: 3 });
    assert_eq!((film.spp, film.width), (9, 512));
    assert_eq!(d.camera.fov_y_deg, 50.0);
    assert_eq!(d.camera.eye, cb.camera.eye);
    // Same name: replaced in place, so the red wall turns to the new red.
    assert_eq!(d.materials.len(), cb.materials.len());
    assert_eq!(
        d.materials[2].kind,
        MaterialKind::Diffuse {
            reflectance: [0.9, 0.0, 0.0]
        }
    );
    assert_eq!(d.shapes.len(), cb.shapes.len() + 1);
    assert_eq!(d.shapes.last().unwrap().material, 2);
    assert_eq!(d.source, "t.toml");
}

// -------------------------------------------------------------------------------------------
// Elements.

#[test]
fn film_integrator_camera_background_and_lights() {
    let SceneFile {
        scene: d,
        film,
        integrator,
    } = parse_file(&format!(
        "{CAM}[film]\nwidth = 320\nheight = 2_40\nspp = 16\nfilter = {{ type = \"gaussian\", sigma = 0.75 }}\n\
         sampler = \"stratified\"\n[integrator]\ntype = \"whitted\"\nambient = [0.1, 0.2, 0.3]\n\
         min_weight = 0.01\n[background]\ntop = 1\nbottom = [0, 0, 0.5]\n\
         [[lights]]\ntype = \"point\"\nposition = [1, 2, 3]\nintensity = 5\n"
    ));
    assert_eq!(
        film,
        FilmDesc {
            width: 320,
            height: 240,
            spp: 16,
            filter: Filter::Gaussian { sigma: 0.75 },
            sampler: PixelSampler::Stratified { n: 4 },
            crop: None,
            tonemap: luch::film::ToneMap::Srgb,
        }
    );
    assert_eq!(
        integrator,
        IntegratorDesc {
            kind: IntegratorKind::Whitted,
            max_depth: Some(8),
            rr_depth: 5,
            ambient: [0.1, 0.2, 0.3],
            min_weight: 0.01,
            hide_emitters: false,
            sampler: None,
            light_sampling: None,
            texture_filter: None,
            sppm: Default::default(),
            mlt: Default::default(),
        }
    );
    assert_eq!(
        d.background,
        Background::Gradient {
            top: [1.0; 3],
            bottom: [0.0, 0.0, 0.5]
        }
    );
    assert_eq!(
        d.point_lights,
        vec![PointLight {
            position: [1.0, 2.0, 3.0],
            intensity: [5.0; 3]
        }]
    );
    assert_eq!(
        d.camera,
        CameraDesc {
            eye: [0.0, 0.0, 5.0],
            look_at: [0.0; 3],
            up: [0.0, 1.0, 0.0],
            fov_y_deg: 40.0,
            lens: None,
            clip: None
        }
    );
    let d = parse_file(&format!(
        "{CAM}[film]\nfilter = \"tent\"\n[integrator]\nmax_depth = -1\nrr_depth = 0\n"
    ));
    assert_eq!(d.film.filter, Filter::Tent { radius: 1.0 });
    assert_eq!(
        d.film,
        FilmDesc {
            filter: Filter::Tent { radius: 1.0 },
            ..FilmDesc::default()
        }
    );
    assert_eq!((d.integrator.max_depth, d.integrator.rr_depth), (None, 0));
    let d = parse(
        "[camera]\neye = [0, 1, 5]\nlook_at = [0, 1, 0]\nup = [1.0e0, 0, 0]\nfov = 30.5\n\
         aperture_radius = 0.1\nfocus_distance = 5\n",
    );
    assert_eq!(d.camera.up, [1.0, 0.0, 0.0]);
    assert_eq!(
        d.camera.lens,
        Some(ThinLens {
            aperture_radius: 0.1,
            focus_distance: 5.0
        })
    );
    assert_eq!(d.background, Background::Constant([0.0; 3]));
    assert!(d.shapes.is_empty() && d.materials.is_empty());
}

#[test]
fn materials_of_every_type_with_defaults() {
    let d = parse(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.d]\ntype = \"diffuse\"\nreflectance = [0.1, 0.2, 0.3]\ntwo_sided = true\n\
         [materials.p]\ntype = \"phong\"\ndiffuse = 0.5\nspecular = 0.25\nexponent = 20\n\
         [materials.p2]\ntype = \"phong\"\nambient = 0.1\ndiffuse = 0.5\nspecular = 0.25\nexponent = 0\n\
         [materials.mi]\ntype = \"mirror\"\n\
         [materials.g]\ntype = \"dielectric\"\nior = 1.33\n\
         [materials.gl]\ntype = \"glossy\"\nreflectance = 1\nroughness = 1\n\
         [materials.e]\ntype = \"emissive\"\nemission = [1, 2, 3]\n\
         [materials.\"lit diffuse\"]\ntype = \"diffuse\"\nreflectance = 0\nemission = 4\n",
    );
    let kinds: Vec<_> = d.materials.iter().map(|m| m.kind).collect();
    assert_eq!(
        kinds,
        vec![
            MaterialKind::Diffuse {
                reflectance: [0.1, 0.2, 0.3]
            },
            MaterialKind::Phong {
                ambient: [0.5; 3],
                diffuse: [0.5; 3],
                specular: [0.25; 3],
                exponent: 20.0
            },
            MaterialKind::Phong {
                ambient: [0.1; 3],
                diffuse: [0.5; 3],
                specular: [0.25; 3],
                exponent: 0.0
            },
            MaterialKind::Mirror {
                reflectance: [1.0; 3]
            },
            MaterialKind::Dielectric {
                ior: 1.33,
                ext_ior: 1.0
            },
            MaterialKind::Glossy {
                reflectance: [1.0; 3],
                roughness: 1.0
            },
            MaterialKind::Emissive,
            MaterialKind::Diffuse {
                reflectance: [0.0; 3]
            },
        ]
    );
    let names: Vec<_> = d.materials.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(names, ["d", "p", "p2", "mi", "g", "gl", "e", "lit diffuse"]);
    assert!(d.materials[0].two_sided && !d.materials[1].two_sided);
    assert_eq!(d.materials[6].emission, [1.0, 2.0, 3.0]);
    assert_eq!(d.materials[7].emission, [4.0; 3]);
    assert!(!d.materials[0].is_emissive());
}

/// The Mitsuba BSDFs written in a scene file give the same materials as the same BSDFs in a
/// Mitsuba XML scene (the importer's mapping: relative IOR int/ext, named conductors,
/// Beckmann by default, anisotropic α), with every parameter given.
#[test]
fn mitsuba_bsdfs_in_toml_are_the_xml_importers() {
    let toml = parse(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.c]\ntype = \"conductor\"\neta = [0.2, 0.9, 1.1]\nk = [3.9, 2.4, 2.1]\nspecular = 0.9\n\
         [materials.rc]\ntype = \"roughconductor\"\nmetal = \"Au\"\nalpha_u = 0.05\nalpha_v = 0.3\ndistribution = \"ggx\"\n\
         [materials.p]\ntype = \"plastic\"\ndiffuse = [0.1, 0.2, 0.3]\nspecular = 0.8\nior = 1.6\next_ior = 1.2\nnonlinear = true\n\
         [materials.rp]\ntype = \"roughplastic\"\ndiffuse = 0.4\nalpha = 0.25\n\
         [materials.rd]\ntype = \"roughdielectric\"\nior = 1.5\nalpha = 0.2\nspecular_transmittance = [0.9, 0.8, 0.7]\n\
         [materials.td]\ntype = \"thindielectric\"\nior = 1.33\nspecular_reflectance = 0.5\n",
    );
    let xml = r#"<scene version="3.0.0">
        <sensor type="perspective"><float name="fov" value="40"/></sensor>
        <bsdf type="conductor" id="c"><rgb name="eta" value="0.2, 0.9, 1.1"/>
            <rgb name="k" value="3.9, 2.4, 2.1"/><rgb name="specular_reflectance" value="0.9, 0.9, 0.9"/></bsdf>
        <bsdf type="roughconductor" id="rc"><string name="material" value="Au"/>
            <float name="alpha_u" value="0.05"/><float name="alpha_v" value="0.3"/>
            <string name="distribution" value="ggx"/></bsdf>
        <bsdf type="plastic" id="p"><rgb name="diffuse_reflectance" value="0.1, 0.2, 0.3"/>
            <rgb name="specular_reflectance" value="0.8, 0.8, 0.8"/><float name="int_ior" value="1.6"/>
            <float name="ext_ior" value="1.2"/><boolean name="nonlinear" value="true"/></bsdf>
        <bsdf type="roughplastic" id="rp"><rgb name="diffuse_reflectance" value="0.4, 0.4, 0.4"/>
            <float name="alpha" value="0.25"/><float name="ext_ior" value="1"/></bsdf>
        <bsdf type="roughdielectric" id="rd"><float name="int_ior" value="1.5"/><float name="ext_ior" value="1"/>
            <float name="alpha" value="0.2"/><rgb name="specular_transmittance" value="0.9, 0.8, 0.7"/></bsdf>
        <bsdf type="thindielectric" id="td"><float name="int_ior" value="1.33"/><float name="ext_ior" value="1"/>
            <rgb name="specular_reflectance" value="0.5, 0.5, 0.5"/></bsdf>
        <shape type="sphere"><ref id="c"/></shape>
        <shape type="sphere"><ref id="rc"/></shape>
        <shape type="sphere"><ref id="p"/></shape>
        <shape type="sphere"><ref id="rp"/></shape>
        <shape type="sphere"><ref id="rd"/></shape>
        <shape type="sphere"><ref id="td"/></shape>
    </scene>"#;
    let x = luch::scene::format::mitsuba::parse_scene_file("t.xml", xml, Path::new("."))
        .unwrap_or_else(|e| panic!("{e}"));
    let want: Vec<MaterialKind> = x.scene.materials.iter().map(|m| m.kind).collect();
    let got: Vec<MaterialKind> = toml.materials.iter().map(|m| m.kind).collect();
    assert_eq!(want.len(), 6, "{want:?}");
    assert_eq!(got, want);
    // Spot checks of the mapping itself, not only the agreement.
    assert_eq!(
        got[2],
        MaterialKind::Plastic {
            diffuse: [0.1, 0.2, 0.3],
            specular: [0.8; 3],
            eta: (1.6f64 / 1.2) as f32,
            nonlinear: true
        }
    );
    assert!(matches!(
        got[1],
        MaterialKind::RoughConductor { alpha_u, alpha_v, beckmann: false, .. }
            if alpha_u == 0.05 && alpha_v == 0.3
    ));
}

/// Their defaults are Mitsuba's (α 0.1 Beckmann, plastic IOR 1.49 over 1, conductor "none" =
/// η 0, k 1, colours 1, diffuse 0.5), and bad values are refused with the key named.
#[test]
fn mitsuba_bsdfs_in_toml_defaults_and_errors() {
    let d = parse(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
         [materials.rc]\ntype = \"roughconductor\"\n\
         [materials.rp]\ntype = \"roughplastic\"\n\
         [materials.rd]\ntype = \"roughdielectric\"\nior = 1.5\n",
    );
    assert_eq!(
        d.materials.iter().map(|m| m.kind).collect::<Vec<_>>(),
        vec![
            MaterialKind::RoughConductor {
                eta: [0.0; 3],
                k: [1.0; 3],
                specular: [1.0; 3],
                alpha_u: 0.1,
                alpha_v: 0.1,
                beckmann: true
            },
            MaterialKind::RoughPlastic {
                diffuse: [0.5; 3],
                specular: [1.0; 3],
                eta: 1.49,
                nonlinear: false,
                alpha: 0.1,
                beckmann: true
            },
            MaterialKind::RoughDielectric {
                eta: 1.5,
                alpha_u: 0.1,
                alpha_v: 0.1,
                beckmann: true,
                specular_r: [1.0; 3],
                specular_t: [1.0; 3]
            },
        ]
    );
    let m = |body: &str| format!("{CAM}[materials.x]\n{body}");
    assert_prefix(
        &m("type = \"roughconductor\"\nalpha = 0\n"),
        "t.toml:10:9: materials.x.alpha: expected a roughness α in (0, 1]",
    );
    assert_prefix(
        &m("type = \"roughconductor\"\nalpha = 0.1\nalpha_u = 0.2\nalpha_v = 0.2\n"),
        "t.toml:10:9: materials.x.alpha: give either 'alpha' or 'alpha_u' and 'alpha_v', not both",
    );
    assert_prefix(
        &m("type = \"roughconductor\"\nalpha_u = 0.2\n"),
        "t.toml:8:1: materials.x: missing key 'alpha_v'",
    );
    assert_prefix(
        &m("type = \"conductor\"\nmetal = \"Unobtainium\"\n"),
        "t.toml:10:9: materials.x.metal: unknown metal \"Unobtainium\" (known: ",
    );
    assert_prefix(
        &m("type = \"conductor\"\nmetal = \"Au\"\neta = 0.2\n"),
        "t.toml:10:9: materials.x.metal: give either 'metal' or 'eta' and 'k', not both",
    );
    assert_prefix(
        &m("type = \"roughplastic\"\ndistribution = \"phong\"\n"),
        "t.toml:10:16: materials.x.distribution: unknown microfacet distribution \"phong\" \
         (expected one of: beckmann, ggx)",
    );
    assert_prefix(
        &m("type = \"roughdielectric\"\nalpha = 0.1\n"),
        "t.toml:8:1: materials.x: missing key 'ior'",
    );
    assert_prefix(
        &m("type = \"plastic\"\nior = -1\n"),
        "t.toml:10:7: materials.x.ior: expected a positive number",
    );
    assert_prefix(
        &m("type = \"plastic\"\nroughness = 0.1\n"),
        "t.toml:10:1: materials.x: unknown key 'roughness' (expected one of: type, diffuse, \
         specular, ior, ext_ior, nonlinear, emission",
    );
}

fn one_shape(shape: &str) -> ShapeDesc {
    let d = parse(&with_shape(shape));
    assert_eq!(d.shapes.len(), 1);
    d.shapes.into_iter().next().unwrap()
}

#[test]
fn analytic_shapes_get_their_canonical_form_and_placement() {
    let s = one_shape("type = \"sphere\"\ncenter = [1, 2, 3]\nradius = 2\nname = \"ball\"\n");
    assert_eq!(
        (s.name.as_str(), &s.geometry, s.material),
        ("ball", &Geometry::Sphere, 0)
    );
    assert_eq!(s.to_world.point([1.0, 0.0, 0.0]), [3.0, 2.0, 3.0]);
    let s = one_shape("type = \"ellipsoid\"\ncenter = [0, 0, 0]\nradii = [1, 2, 3]\n");
    assert_eq!(s.name, "shapes[0]");
    assert_eq!(s.to_world.point([1.0, 1.0, 1.0]), [1.0, 2.0, 3.0]);
    assert_eq!(s.geometry, Geometry::Sphere);

    // Plane and disk: local +z goes to the normal, z = 0 passes through the point.
    let n = [1.0, 2.0, -2.0];
    let nn = [1.0 / 3.0, 2.0 / 3.0, -2.0 / 3.0];
    let s = one_shape("type = \"plane\"\npoint = [0, 1, 0]\nnormal = [1, 2, -2]\n");
    assert_eq!(s.geometry, Geometry::Plane);
    assert!(close(s.to_world.vector([0.0, 0.0, 1.0]), nn, TOL));
    assert_eq!(s.to_world.point([0.0; 3]), [0.0, 1.0, 0.0]);
    let s = one_shape("type = \"disk\"\ncenter = [1, 1, 1]\nnormal = [1, 2, -2]\nradius = 3\n");
    assert_eq!(s.geometry, Geometry::Disk);
    assert!(close(s.to_world.vector([0.0, 0.0, 1.0]), nn, TOL));
    for local in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]] {
        let w = s.to_world.vector(local);
        let len = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        assert!((len - 3.0).abs() < TOL, "{len}");
        assert!((w[0] * n[0] + w[1] * n[1] + w[2] * n[2]).abs() < TOL);
    }

    // Cylinder and cones: z ∈ [0, 1] spans base → top; radii stay in the geometry.
    let s = one_shape("type = \"cylinder\"\nbase = [0, 1, 0]\ntop = [0, 4, 0]\nradius = 0.5\n");
    assert_eq!(
        s.geometry,
        Geometry::Cone {
            r0: 0.5,
            r1: 0.5,
            cap_bottom: true,
            cap_top: true
        }
    );
    assert!(close(
        s.to_world.point([0.0, 0.0, 1.0]),
        [0.0, 4.0, 0.0],
        TOL
    ));
    assert!(close(s.to_world.point([0.0; 3]), [0.0, 1.0, 0.0], TOL));
    let s = one_shape(
        "type = \"cylinder\"\nbase = [0, 0, 0]\ntop = [0, 0, 2]\nradius = 1\ncaps = false\n",
    );
    assert!(matches!(
        s.geometry,
        Geometry::Cone {
            cap_bottom: false,
            cap_top: false,
            ..
        }
    ));
    let s = one_shape("type = \"cone\"\nbase = [0, 0, 0]\ntop = [2, 0, 0]\nradius = 1\n");
    assert_eq!(
        s.geometry,
        Geometry::Cone {
            r0: 1.0,
            r1: 0.0,
            cap_bottom: true,
            cap_top: false
        }
    );
    assert!(close(
        s.to_world.point([0.0, 0.0, 1.0]),
        [2.0, 0.0, 0.0],
        TOL
    ));
    let s = one_shape(
        "type = \"cone\"\nbase = [0, 0, 0]\ntop = [0, 1, 0]\nradius = 1\ntop_radius = 0.5\ncaps = \"top\"\n",
    );
    assert_eq!(
        s.geometry,
        Geometry::Cone {
            r0: 1.0,
            r1: 0.5,
            cap_bottom: false,
            cap_top: true
        }
    );

    let s = one_shape("type = \"box\"\nmin = [-1, 0, 2]\nmax = [3, 1, 4]\n");
    assert_eq!(s.geometry, Geometry::Box);
    assert_eq!(s.to_world.point([-1.0, -1.0, -1.0]), [-1.0, 0.0, 2.0]);
    assert_eq!(s.to_world.point([1.0, 1.0, 1.0]), [3.0, 1.0, 4.0]);
}

#[test]
fn transforms_apply_in_the_order_listed() {
    // scale 2, then rotate 90° about +z (x → y), then translate: (1,0,0) → (2,0,0) → (0,2,0)
    // → (0,2,5).
    let s = one_shape(
        "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         transform = [{ scale = 2 }, { rotate = { axis = [0, 0, 3], angle = 90 } }, { translate = [0, 0, 5] }]\n",
    );
    assert!(close(
        s.to_world.point([1.0, 0.0, 0.0]),
        [0.0, 2.0, 5.0],
        TOL
    ));
    // The reverse order: translate first, then scale it too.
    let s = one_shape(
        "type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ translate = [1, 0, 0] }, { scale = [2, 3, 4] }]\n",
    );
    assert_eq!(s.to_world.point([0.0; 3]), [2.0, 0.0, 0.0]);
    assert_eq!(s.to_world.point([0.0, 1.0, 0.0]), [2.0, 3.0, 0.0]);
    // A 3-row and a 4-row matrix (a shear) give the same affine map.
    for rows in [
        "[[1, 0.5, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3]]",
        "[[1, 0.5, 0, 1], [0, 1, 0, 2], [0, 0, 1, 3], [0, 0, 0, 1]]",
    ] {
        let s = one_shape(&format!(
            "type = \"box\"\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\ntransform = [{{ matrix = {rows} }}]\n"
        ));
        assert_eq!(
            s.to_world,
            Affine {
                linear: [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
                translation: [1.0, 2.0, 3.0]
            }
        );
    }
}

#[test]
fn rotation_and_frame_are_proper_rotations() {
    let mut rng = SplitMix(7);
    let mut worst: f64 = 0.0;
    for i in 0..20_000 {
        let n = match i {
            0 => [0.0, 0.0, -1.0],
            1 => [0.0, 0.0, 1.0],
            2 => [1e-12, 0.0, -1.0],
            3 => [0.0, -1e-300, -1.0],
            _ => [rng.sym(), rng.sym(), rng.sym()],
        };
        let r = frame(n);
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        // Column 2 is n/|n|; the columns are orthonormal; det = +1.
        let col = |j: usize| [r[0][j], r[1][j], r[2][j]];
        assert!(close(col(2), n.map(|x| x / l), 1e-15));
        for a in 0..3 {
            for b in 0..3 {
                let d: f64 = (0..3).map(|k| col(a)[k] * col(b)[k]).sum();
                let e = (d - f64::from(u8::from(a == b))).abs();
                worst = worst.max(e);
            }
        }
        let det = Affine {
            linear: r,
            translation: [0.0; 3],
        }
        .determinant();
        assert!((det - 1.0).abs() < 1e-14, "{n:?}: det {det}");
    }
    // Orthonormality to a few ulps: each dot product is 3 products of O(1) values plus the
    // frame's own few roundings, well under 1e-14.
    println!("frame: worst orthonormality error {worst:e}");
    assert!(worst < 1e-14, "{worst:e}");
    // Right-hand rule: 90° about +y takes +z to +x.
    let r = rotation([0.0, 2.0, 0.0], 90.0);
    let z = [r[0][2], r[1][2], r[2][2]];
    assert!(close(z, [1.0, 0.0, 0.0], 1e-15), "{z:?}");
}

#[test]
fn polygons_keep_their_shape_in_the_newell_frame() {
    // A concave L in the plane x + y + z = 1 (wound counter-clockwise seen from +n).
    let pts: [[f64; 3]; 6] = {
        let u = [1.0, -1.0, 0.0].map(|x: f64| x / 2f64.sqrt());
        let v = [1.0, 1.0, -2.0].map(|x: f64| x / 6f64.sqrt());
        let c = [1.0 / 3.0; 3];
        [[0., 0.], [2., 0.], [2., 1.], [1., 1.], [1., 2.], [0., 2.]]
            .map(|[a, b]| [0, 1, 2].map(|k| c[k] + a * u[k] + b * v[k]))
    };
    let list: Vec<String> = pts
        .iter()
        .map(|p| format!("[{:?}, {:?}, {:?}]", p[0], p[1], p[2]))
        .collect();
    let s = one_shape(&format!(
        "type = \"polygon\"\nvertices = [{}]\n",
        list.join(", ")
    ));
    let Geometry::Polygon { vertices } = &s.geometry else {
        panic!("{:?}", s.geometry)
    };
    assert_eq!(vertices.len(), 6);
    assert_eq!(vertices[0], [0.0, 0.0]);
    // Back to world: within the f32 rounding of the local coordinates (|x| ≤ 3, so
    // 3·2^-24 per coordinate, times |R| = 1) plus f64 noise.
    for (l, p) in vertices.iter().zip(&pts) {
        let w = s.to_world.point([f64::from(l[0]), f64::from(l[1]), 0.0]);
        assert!(close(w, *p, 3.0 * 2f64.powi(-24) * 2.0), "{w:?} vs {p:?}");
    }
    // Front normal: u × v = n = (1,1,1)/√3.
    let n = s.to_world.vector([0.0, 0.0, 1.0]);
    let k = 1.0 / 3f64.sqrt();
    assert!(close(n, [k, k, k], 1e-12), "{n:?}");
}

#[test]
fn quads_triangles_and_meshes_are_baked_to_world() {
    let s = one_shape(
        "type = \"quad\"\ncorner = [0, 0, 0]\nedge1 = [1, 0, 0]\nedge2 = [0, 2, 0]\n\
         transform = [{ translate = [0, 0, 1] }]\n",
    );
    assert_eq!(s.to_world, Affine::IDENTITY);
    let Geometry::Triangles {
        positions,
        triangles,
        normals,
        source,
        ..
    } = &s.geometry
    else {
        panic!()
    };
    assert_eq!(
        positions,
        &vec![
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 1.0],
            [1.0, 2.0, 1.0],
            [0.0, 2.0, 1.0]
        ]
    );
    assert_eq!(triangles, &vec![[0, 1, 2], [0, 2, 3]]);
    assert_eq!((normals, source.as_str()), (&None, "inline"));

    // Given normals go through the inverse transpose: a scale (1, 2, 1) turns the normal
    // (1, 1, 0)/√2 into (1, 1/2, 0) normalised; a mirror (det < 0) reverses the winding.
    let s = one_shape(
        "type = \"triangles\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nindices = [[0, 1, 2]]\n\
         normals = [[1, 1, 0], [0, 0, 1], [0, 0, 1]]\ntransform = [{ scale = [1, 2, -1] }]\n",
    );
    let Geometry::Triangles {
        positions,
        triangles,
        normals,
        ..
    } = &s.geometry
    else {
        panic!()
    };
    assert_eq!(
        positions,
        &vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]]
    );
    assert_eq!(triangles, &vec![[0, 2, 1]]);
    let n = normals.as_ref().unwrap();
    let k = 1.0 / 1.25f32.sqrt();
    assert!((n[0][0] - k).abs() < 1e-7 && (n[0][1] - 0.5 * k).abs() < 1e-7 && n[0][2] == 0.0);
    assert_eq!(n[1], [0.0, 0.0, -1.0]);
    // shading = "flat" drops given normals.
    let s = one_shape(
        "type = \"triangles\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nindices = [[0, 1, 2]]\n\
         normals = [[1, 1, 0], [0, 0, 1], [0, 0, 1]]\nshading = \"flat\"\n",
    );
    assert!(matches!(
        s.geometry,
        Geometry::Triangles { normals: None, .. }
    ));

    // A mesh file relative to the scene file, smooth normals computed in world space.
    let d = load_scene_desc("tests/data/scenes/mesh.toml").unwrap();
    let Geometry::Triangles {
        positions,
        triangles,
        normals,
        source,
        ..
    } = &d.shapes[0].geometry
    else {
        panic!()
    };
    assert_eq!(source, "pyramid.obj");
    assert_eq!(triangles.len(), 4);
    assert_eq!(
        positions[4],
        [0.0, 3.0, 0.0],
        "apex: scaled by 2, lifted by 1"
    );
    let n = normals.as_ref().unwrap();
    // The apex touches all four faces: their unit normals sum to +y.
    assert!((n[4][1] - 1.0).abs() < 1e-6 && n[4][0].abs() < 1e-6 && n[4][2].abs() < 1e-6);
    // A base corner: two faces, normals (0, 1, ∓2)/√5 and (∓2, 1, 0)/√5 for the scaled
    // pyramid of height 2 over half-width 2 → (−1, 1, −1)/√3 direction at (−2, 1, −2)... each
    // face normal is (0, 1, −1)/√2-like; the sum's y and horizontal parts must be equal.
    let c = n[0];
    assert!(
        (c[0] - c[2]).abs() < 1e-6 && c[0] < 0.0 && c[1] > 0.0,
        "{c:?}"
    );
    let len = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    assert!((len - 1.0).abs() < 1e-6);
    // No shading key and no normals in the file: flat.
    assert!(matches!(
        d.shapes[1].geometry,
        Geometry::Triangles { normals: None, .. }
    ));
    // A built-in mesh keeps its own normals when smooth.
    let s = one_shape("type = \"mesh\"\nfile = \"builtin:cube\"\nshading = \"smooth\"\n");
    let Geometry::Triangles {
        triangles,
        normals,
        source,
        ..
    } = &s.geometry
    else {
        panic!()
    };
    assert_eq!((triangles.len(), source.as_str()), (12, "builtin:cube"));
    assert!(normals.is_some());
}

// -------------------------------------------------------------------------------------------
// Errors: exact prefixes.

#[test]
fn unknown_keys_list_the_expected_ones() {
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov_deg = 40\n",
        "t.toml:4:1: camera: unknown key 'fov_deg' (expected one of: eye, look_at, up, fov, \
         aperture_radius, focus_distance, aperture)",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nradus = 2\n"),
        "t.toml:13:1: shapes[0]: unknown key 'radus' (expected one of: type, center, radius, \
         material, name, transform)",
    );
    assert_prefix(
        "cameras = 1\n",
        "t.toml:1:1: unknown key 'cameras' (expected one of: builtin,",
    );
    assert_prefix(
        &format!("{CAM}[materials.x]\ntype = \"mirror\"\nroughness = 0.1\n"),
        "t.toml:10:1: materials.x: unknown key 'roughness' (expected one of: type, reflectance, \
         emission, two_sided, bump, bump_scale, normal_map, opacity)",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ rotate = { axis = [0, 1, 0], angel = 3 } }]\n"),
        "t.toml:13:45: shapes[0].transform[0].rotate: unknown key 'angel' (expected one of: axis, angle)",
    );
}

#[test]
fn wrong_types_say_what_was_expected_and_found() {
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n"),
        "t.toml:12:10: shapes[0].radius: expected a positive number, found -1",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0]\nradius = 1\n"),
        "t.toml:11:10: shapes[0].center: expected 3 numbers [x, y, z], found an array of 2 values",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, \"a\", 0]\nradius = 1\n"),
        "t.toml:11:14: shapes[0].center[1]: expected a number, found \"a\"",
    );
    assert_prefix(
        &format!("{CAM}[film]\nspp = 1.5\n"),
        "t.toml:9:7: film.spp: expected a positive integer, found 1.5",
    );
    assert_prefix(
        &format!("{CAM}[film]\nwidth = 0\n"),
        "t.toml:9:9: film.width: expected an integer in 1..=65536, found 0",
    );
    assert_prefix(
        &format!("{CAM}[integrator]\nmax_depth = 0\n"),
        "t.toml:9:13: integrator.max_depth: expected -1 (unlimited) or a positive integer, found 0",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 180\n",
        "t.toml:4:7: camera.fov: expected a vertical field of view in degrees, 0 < fov < 180, found 180",
    );
    assert_prefix(
        &format!("{CAM}[materials.r]\ntype = \"diffuse\"\nreflectance = [0.5, 1.5, 0]\n"),
        "t.toml:10:21: materials.r.reflectance[1]: expected a colour [r, g, b] (or one number) \
         with components in [0, 1], found 1.5",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nname = 3\n"),
        "t.toml:13:8: shapes[0].name: expected a string, found 3",
    );
    assert_prefix(
        &format!("shapes = 3\n{CAM}"),
        "t.toml:1:10: shapes: expected an array, found 3",
    );
    assert_prefix(
        "camera = [1]\n",
        "t.toml:1:10: camera: expected a table, found an array of 1 values",
    );
    assert_prefix(
        &format!(
            "{CAM}[materials.d]\ntype = \"diffuse\"\nreflectance = 0.5\ntwo_sided = \"yes\"\n"
        ),
        "t.toml:11:13: materials.d.two_sided: expected true or false, found \"yes\"",
    );
    assert_prefix(
        &with_shape(
            "type = \"cone\"\nbase = [0, 0, 0]\ntop = [0, 1, 0]\nradius = 1\ncaps = \"side\"\n",
        ),
        "t.toml:14:8: shapes[0].caps: expected true, false, \"bottom\" or \"top\", found \"side\"",
    );
}

#[test]
fn missing_keys_point_at_the_table_header() {
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\n"),
        "t.toml:8:1: shapes[0]: missing key 'radius'",
    );
    assert_prefix(
        &format!("{CAM}[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n"),
        "t.toml:8:1: shapes[0]: missing key 'material'",
    );
    assert_prefix(
        &with_shape("center = [0, 0, 0]\n"),
        "t.toml:8:1: shapes[0]: missing key 'type'",
    );
    assert_prefix("[film]\nspp = 4\n", "t.toml:1:1: missing table 'camera'");
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nfov = 40\n",
        "t.toml:1:1: camera: missing key 'look_at'",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\naperture_radius = 0.1\n",
        "t.toml:1:1: camera: missing key 'focus_distance' (required when aperture_radius > 0)",
    );
    assert_prefix(
        &format!("{CAM}[materials.e]\ntype = \"emissive\"\n"),
        "t.toml:8:1: materials.e: missing key 'emission'",
    );
    // Inline tables: the position of their `{`.
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ rotate = { axis = [0, 1, 0] } }]\n"),
        "t.toml:13:25: shapes[0].transform[0].rotate: missing key 'angle'",
    );
}

#[test]
fn unknown_names_and_types() {
    assert_prefix(
        &format!("{CAM}[[shapes]]\ntype = \"sphere\"\nmaterial = \"glas\"\ncenter = [0, 0, 0]\nradius = 1\n"),
        "t.toml:10:12: shapes[0].material: unknown material \"glas\" (defined: m)",
    );
    assert_prefix(
        &with_shape("type = \"torus\"\n"),
        "t.toml:10:8: shapes[0].type: unknown shape type \"torus\" (expected one of: sdf, \
         sphere, ellipsoid, plane, disk, cylinder, cone, box, polygon, quad, triangles, mesh)",
    );
    assert_prefix(
        &format!("{CAM}[materials.x]\ntype = \"metal\"\n"),
        "t.toml:9:8: materials.x.type: unknown material type \"metal\" (expected one of: \
         diffuse, phong, mirror, dielectric, glossy, conductor, roughconductor, plastic, \
         roughplastic, roughdielectric, thindielectric, emissive, whitted)",
    );
    assert_prefix(
        &format!("{CAM}[[lights]]\ntype = \"area\"\n"),
        "t.toml:9:8: lights[0].type: unknown light type \"area\" (expected \"point\"; area lights \
         are shapes with an emissive material)",
    );
    assert_prefix(
        "builtin = \"kornell\"\n",
        "t.toml:1:11: builtin: unknown built-in scene \"kornell\" (expected one of: cornell)",
    );
    assert_prefix(
        &format!("{CAM}[film]\nfilter = \"mitchell\"\n"),
        "t.toml:9:10: film.filter: unknown filter \"mitchell\" (expected one of: box, tent, gaussian)",
    );
    assert_prefix(
        &format!("{CAM}[integrator]\ntype = \"erpt\"\n"),
        "t.toml:9:8: integrator.type: unknown integrator \"erpt\" (expected one of: path, whitted, sppm, bdpt, mlt)",
    );
    assert_prefix(
        &format!("{CAM}[integrator]\nambient = 0.1\n"),
        "t.toml:9:11: integrator.ambient: only used by type = \"whitted\"",
    );
}

#[test]
fn unreadable_mesh_files() {
    let e = load_scene_desc("tests/data/scenes/missing_mesh.toml")
        .unwrap_err()
        .0;
    let want = "tests/data/scenes/missing_mesh.toml:12:8: shapes[0].file: cannot load mesh: ";
    assert!(e.starts_with(want), "{e}");
    assert!(e.contains("no-such-mesh.obj"), "{e}");
    assert_prefix(
        &with_shape("type = \"mesh\"\nfile = \"builtin:teapot\"\n"),
        "t.toml:11:8: shapes[0].file: cannot load mesh: builtin:teapot: no such built-in mesh",
    );
    assert_prefix(
        &with_shape("type = \"mesh\"\nfile = \"pyramid.stl\"\n"),
        "t.toml:11:8: shapes[0].file: cannot load mesh: ",
    );
    let e = load_scene_desc("tests/data/scenes/nothing-here.toml")
        .unwrap_err()
        .0;
    assert!(
        e.starts_with("tests/data/scenes/nothing-here.toml: cannot read scene file"),
        "{e}"
    );
}

#[test]
fn non_finite_numbers_are_rejected_where_finite_is_required() {
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, nan, 0]\nradius = 1\n"),
        "t.toml:11:14: shapes[0].center[1]: expected a finite number, found nan",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = +inf\n"),
        "t.toml:12:10: shapes[0].radius: expected a positive number, found +inf",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ translate = [1e400, 0, 0] }]\n"),
        "t.toml:13:29: shapes[0].transform[0].translate[0]: expected a finite number, found 1e400",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = -nan\n",
        "t.toml:4:7: camera.fov: expected a vertical field of view",
    );
    assert_prefix(
        &format!(
            "{CAM}[[lights]]\ntype = \"point\"\nposition = [0, 0, 0]\nintensity = [1, inf, 1]\n"
        ),
        "t.toml:11:17: lights[0].intensity[1]: expected a colour",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1e39\n"),
        "t.toml:12:10: shapes[0].radius: expected a positive number, found 1e39",
    );
}

#[test]
fn singular_transforms_and_degenerate_shapes() {
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ translate = [1, 0, 0] }, { scale = [1, 0, 1] }]\n"),
        "t.toml:13:41: shapes[0].transform[1]: singular transform (not invertible)",
    );
    assert_prefix(
        &with_shape("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ntransform = [{ matrix = [[1, 2, 3, 0], [2, 4, 6, 0], [0, 0, 1, 0]] }]\n"),
        "t.toml:13:14: shapes[0].transform[0]: singular transform (not invertible)",
    );
    assert_prefix(
        &with_shape("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\ntransform = [{ matrix = [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1]] }]\n"),
        "t.toml:13:68: shapes[0].transform[0].matrix[3]: expected [0, 0, 0, 1] (affine transforms only)",
    );
    // Each factor is fine, the product collapses in f64 (1e-200 · 1e-200 underflows).
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ scale = [1e-200, 1, 1] }, { scale = [1e-200, 1, 1] }]\n"),
        "t.toml:13:13: shapes[0].transform: the shape's transform is singular",
    );
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\ntransform = [{ scale = 2, translate = [1, 0, 0] }]\n"),
        "t.toml:13:14: shapes[0].transform[0]: expected exactly one of scale, rotate, translate, \
         matrix per entry, found scale and translate",
    );
    assert_prefix(
        &with_shape("type = \"cylinder\"\nbase = [0, 0, 0]\ntop = [0, 0, 0]\nradius = 1\n"),
        "t.toml:12:7: shapes[0].top: top must differ from base",
    );
    assert_prefix(
        &with_shape("type = \"box\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]\n"),
        "t.toml:12:7: shapes[0].max: max must exceed min in every coordinate",
    );
    assert_prefix(
        &with_shape("type = \"quad\"\ncorner = [0, 0, 0]\nedge1 = [1, 0, 0]\nedge2 = [2, 0, 0]\n"),
        "t.toml:13:9: shapes[0].edge2: degenerate quad",
    );
    assert_prefix(
        &with_shape("type = \"disk\"\ncenter = [0, 0, 0]\nnormal = [0, 0, 0]\nradius = 1\n"),
        "t.toml:12:10: shapes[0].normal: expected a non-zero direction, found an array of 3 values",
    );
    assert_prefix(
        &with_shape("type = \"triangles\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nindices = [[0, 1, 3]]\n"),
        "t.toml:12:19: shapes[0].indices[0][2]: expected a vertex index in 0..=2, found 3",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nup = [0, 0, -2]\nfov = 40\n",
        "t.toml:4:6: camera.up: up must not be zero or parallel to the view direction",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 5]\nfov = 40\n",
        "t.toml:3:11: camera.look_at: look_at must differ from eye",
    );
}

#[test]
fn non_planar_polygons_name_the_vertex() {
    // An octagon with vertex 5 lifted 0.01 off its plane: the fitted plane tilts toward it, so
    // vertex 5 is 6.25e-3 away and every other less, all far above 1e-5 × diameter.
    let oct =
        "[2, 0, 0], [1.4, 1.4, 0], [0, 2, 0], [-1.4, 1.4, 0], [-2, 0, 0], [-1.4, -1.4, 0.01], \
               [0, -2, 0], [1.4, -1.4, 0]";
    let text = format!(
        "type = \"polygon\"\nvertices = [\n  {}\n]\n",
        oct.replace(", [", ",\n  [")
    );
    assert_prefix(
        &with_shape(&text),
        "t.toml:17:3: shapes[0].vertices[5]: polygon is not planar: vertex 5 is 6.250e-3 from the plane",
    );
    // 1e-6 off (under the 1.4e-5 allowance) is accepted.
    one_shape("type = \"polygon\"\nvertices = [[0, 0, 0], [1, 0, 0], [1, 1, 1e-6], [0, 1, 0]]\n");
    assert_prefix(
        &with_shape("type = \"polygon\"\nvertices = [[0, 0, 0], [1, 1, 1], [2, 2, 2]]\n"),
        "t.toml:11:12: shapes[0].vertices: degenerate polygon: zero area",
    );
}

#[test]
fn film_crop_is_a_window_inside_the_film() {
    let film = |t: &str| parse_file(&format!("{CAM}[film]\n{t}")).film;
    let f = film("width = 64\nheight = 48\ncrop = [10, 4, 54, 44]\n");
    assert_eq!((f.width, f.height), (64, 48));
    assert_eq!(
        f.crop,
        Some(Crop {
            x: 10,
            y: 4,
            width: 54,
            height: 44
        })
    );
    // Checked against the film's final size, whatever the key order; the default 512².
    let f = film("crop = [0, 0, 64, 1]\nwidth = 64\n");
    assert_eq!(f.crop.map(|c| (c.width, c.height)), Some((64, 1)));
    assert_eq!(film("crop = [511, 511, 1, 1]\n").crop.unwrap().x, 511);
    assert_eq!(film("spp = 4\n").crop, None);
    // The crop reaches the render settings.
    let s = luch::integrator::RenderSettings::from_file(
        &film("width = 8\nheight = 8\ncrop = [1, 2, 3, 4]\n"),
        &IntegratorDesc::default(),
    );
    assert_eq!(s.image_size(), (3, 4));
}

#[test]
fn film_crop_errors_name_the_value() {
    assert_prefix(
        &format!("{CAM}[film]\nwidth = 64\nheight = 48\ncrop = [10, 4, 55, 44]\n"),
        "t.toml:11:8: film.crop: the crop [10, 4, 55, 44] does not lie inside the 64x48 film \
         (need x + width <= 64 and y + height <= 48)",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [0, 0, 8, 8]\nheight = 4\n"),
        "t.toml:9:8: film.crop: the crop [0, 0, 8, 8] does not lie inside the 512x4 film",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [-1, 0, 8, 8]\n"),
        "t.toml:9:9: film.crop[0]: expected an integer in 0..=65536 (an offset into the film), \
         found -1",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [0, -5, 8, 8]\n"),
        "t.toml:9:12: film.crop[1]: expected an integer in 0..=65536 (an offset into the film), \
         found -5",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [0, 0, 0, 8]\n"),
        "t.toml:9:15: film.crop[2]: expected an integer in 1..=65536, found 0",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [0, 0, 8, 2.5]\n"),
        "t.toml:9:18: film.crop[3]: expected an integer in 1..=65536, found 2.5",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = [0, 0, 8]\n"),
        "t.toml:9:8: film.crop: expected 4 integers [x, y, width, height], found an array of 3 \
         values",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrop = \"0,0,8,8\"\n"),
        "t.toml:9:8: film.crop: expected 4 integers [x, y, width, height], found \"0,0,8,8\"",
    );
    assert_prefix(
        &format!("{CAM}[film]\ncrops = [0, 0, 8, 8]\n"),
        "t.toml:9:1: film: unknown key 'crops' (expected one of: width, height, spp, filter, \
         sampler, crop, tonemap)",
    );
}

#[test]
fn grid_and_stratified_need_a_square_spp() {
    assert_prefix(
        &format!("{CAM}[film]\nspp = 8\nsampler = \"grid\"\n"),
        "t.toml:10:11: film.sampler: sampler \"grid\" needs spp = n² (1, 4, 9, 16, 25, …), found spp = 8",
    );
    assert_prefix(
        &format!("{CAM}[film]\nspp = 2\nsampler = \"stratified\"\n"),
        "t.toml:10:11: film.sampler: sampler \"stratified\" needs spp = n²",
    );
    assert_eq!(
        parse_file(&format!("{CAM}[film]\nspp = 1\nsampler = \"grid\"\n"))
            .film
            .sampler,
        PixelSampler::Grid { n: 1 }
    );
}

#[test]
fn duplicate_keys_and_tables() {
    assert_prefix(
        &with_shape("type = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nradius = 2\n"),
        "t.toml:13:1: shapes[0].radius: duplicate key (first defined at 12:1)",
    );
    assert_prefix(
        &format!("{CAM}[camera]\nfov = 30\n"),
        "t.toml:8:2: camera: table defined twice (first at 1:1)",
    );
    assert_prefix(
        &format!("{CAM}[materials.m]\ntype = \"mirror\"\n"),
        "t.toml:8:12: materials.m: table defined twice (first at 5:1)",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nfov = 1\nlook_at = {x = 1, x = 2}\n",
        "t.toml:4:19: camera.look_at.x: duplicate key (first defined at 4:12)",
    );
}

#[test]
fn bad_toml_syntax() {
    let mut wrong = Vec::new();
    for (text, want) in [
        // Syntax messages are the toml crate's (positions as before, except where noted in
        // docs/scene-format.md); duplicates are ours, with the key path and first definition.
        ("[camera\n", "t.toml:1:8: unclosed table, expected `]`"),
        (
            "[[shapes]\n",
            "t.toml:1:10: unclosed array table, expected `]`",
        ),
        (
            "a = \n",
            "t.toml:1:5: expected a value (string, number, boolean, date, array or inline table)",
        ),
        (
            "a = \"abc\n",
            "t.toml:1:9: invalid basic string, expected `\"`",
        ),
        (
            "a = [1, 2\nb = 3\n",
            "t.toml:2:1: missing comma between array elements, expected `,`",
        ),
        (
            "a = {b = 1\n",
            "t.toml:1:11: unclosed inline table, expected `}`",
        ),
        ("a 1\n", "t.toml:1:3: key with no value, expected `=`"),
        ("= 1\n", "t.toml:1:1: unquoted keys cannot be empty"),
        ("a = 1.\n", "t.toml:1:7: invalid fraction, expected digits"),
        ("a = .5\n", "t.toml:1:5: invalid mantissa, expected digits"),
        ("a = 1e\n", "t.toml:1:7: invalid exponent, expected digits"),
        ("a = 007\n", "t.toml:1:5: unexpected leading zero"),
        ("a = 0x\n", "t.toml:1:5: invalid integer 0x"),
        (
            "a = -0x1f\n",
            "t.toml:1:5: integers with a radix cannot be signed",
        ),
        (
            "a = yes\n",
            "t.toml:1:5: invalid value yes (strings must be quoted: \"yes\")",
        ),
        (
            "a = \"\\q\"\n",
            "t.toml:1:7: missing escaped value, expected `b`, `e`",
        ),
        (
            "a = \"\\uD800\"\n",
            "t.toml:1:8: invalid value, expected unicode hexadecimal value",
        ),
        (
            "a = 1\r\n\rb = 2\n",
            "t.toml:2:2: carriage return must be followed by newline",
        ),
        (
            "a = 1 2\n",
            "t.toml:1:5: invalid value 1 2 (strings must be quoted",
        ),
        (
            "a = 99999999999999999999\n",
            "t.toml:1:5: integer 99999999999999999999 is out of range (64-bit)",
        ),
        (
            "a = 0xffff_ffff_ffff_ffff\n",
            "t.toml:1:5: integer 0xffff_ffff_ffff_ffff is out of range (64-bit)",
        ),
        (
            "[a]\nb = 1\n[a.b]\n",
            "t.toml:3:4: a.b: cannot be a table: already defined at 2:5",
        ),
        (
            "a = [1]\n[[a]]\n",
            "t.toml:2:3: a: cannot be an array of tables: already defined at 1:5",
        ),
        (
            "a.b = 1\na = 2\n",
            "t.toml:2:1: a: duplicate key (first defined at 1:1)",
        ),
        (
            "a = 1\na.b = 2\n",
            "t.toml:2:1: a: already defined at 1:5, cannot add dotted keys to it",
        ),
        (
            "x = {a = 1}\n[x.b]\n",
            "t.toml:2:2: x: cannot add to an inline table (defined at 1:5)",
        ),
        (
            "[a]\nb.c = 1\n[a.b]\n",
            "t.toml:3:4: a.b: table already defined by dotted keys at 2:1",
        ),
        (
            "[t]\n[t]\n",
            "t.toml:2:2: t: table defined twice (first at 1:1)",
        ),
        (
            "[[s]]\nx = 1\n[[s]]\nx = 1\nx = 2\n",
            "t.toml:5:1: s[1].x: duplicate key (first defined at 4:1)",
        ),
        (
            "[a]\n\"q k\" = 1\n'q k' = 2\n",
            "t.toml:3:1: a.\"q k\": duplicate key (first defined at 2:1)",
        ),
        (
            "# comment \u{1}\n",
            "t.toml:1:11: invalid comment character",
        ),
    ] {
        let e = toml::parse("t.toml", text).err().map(|e| e.0);
        let e = e.unwrap_or_else(|| format!("no error for {text:?}"));
        if !e.starts_with(want) {
            wrong.push(format!("input {text:?}\n  got: {e}\n want: {want}…"));
        }
    }
    assert!(wrong.is_empty(), "\n{}", wrong.join("\n"));
    // And through the scene loader, unchanged.
    assert_prefix("[camera\n", "t.toml:1:8: unclosed table, expected `]`");
}

#[test]
fn toml_subset_accepts_what_it_documents() {
    let d = toml::parse(
        "t.toml",
        "# c\n\"quoted key\" = 'C:\\path'\nbare-key_1 = \"tab\\t\\u00e9\\U0001F600\"\n\
         x.y.z = +1_000\nf = [-1.5e-3, 2E+2, -inf, +nan, 0.0,\n  # inside\n  7, ]\n\
         t = { a.b = true, c = [] }\n[s . \"q\"]\nk = false\n[[arr]]\n[[arr]]\nv = 1\r\n",
    )
    .unwrap();
    let r = d.root();
    assert_eq!(r.get("quoted key").unwrap().str().unwrap(), "C:\\path");
    assert_eq!(
        r.get("bare-key_1").unwrap().str().unwrap(),
        "tab\t\u{e9}\u{1F600}"
    );
    let z = r
        .get("x")
        .unwrap()
        .table()
        .unwrap()
        .get("y")
        .unwrap()
        .table()
        .unwrap();
    assert_eq!(z.get("z").unwrap().int().unwrap(), 1000);
    let f = r.get("f").unwrap().array().unwrap();
    let nums: Vec<f64> = f.iter().map(|v| v.number().unwrap()).collect();
    assert_eq!(nums[..3], [-1.5e-3, 200.0, f64::NEG_INFINITY]);
    assert!(nums[3].is_nan());
    assert_eq!(nums[4..], [0.0, 7.0]);
    assert_eq!(f[5].pos(), toml::Pos { line: 7, col: 3 });
    let t = r.get("t").unwrap().table().unwrap();
    assert!(t
        .get("a")
        .unwrap()
        .table()
        .unwrap()
        .get("b")
        .unwrap()
        .bool()
        .unwrap());
    assert!(t.get("c").unwrap().array().unwrap().is_empty());
    let s = r
        .get("s")
        .unwrap()
        .table()
        .unwrap()
        .get("q")
        .unwrap()
        .table()
        .unwrap();
    assert_eq!(s.path(), "s.q");
    assert!(!s.get("k").unwrap().bool().unwrap());
    let arr = r.get("arr").unwrap().array().unwrap();
    assert_eq!(arr.len(), 2);
    // Unknown keys are the unread ones.
    let t2 = arr[1].table().unwrap();
    t2.keys(&["w"]).unwrap_err();
    assert_eq!(
        t2.finish().unwrap_err().0,
        "t.toml:13:1: arr[1]: unknown key 'v' (expected one of: w)"
    );
    assert_eq!(t2.get("v").unwrap().path(), "arr[1].v");
    t2.finish().unwrap();
    r.finish().unwrap();
}

#[test]
fn toml_1_0_forms_load_as_the_plain_scene() {
    let plain = "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\n\
                 [film]\nwidth = 255\nheight = 16\nspp = 4\n\
                 [materials.m]\ntype = \"diffuse\"\nreflectance = 0.5\n\
                 [materials.\"two words\"]\ntype = \"mirror\"\n\
                 [[shapes]]\ntype = \"sphere\"\nmaterial = \"m\"\nname = \"ball\"\n\
                 center = [0, 0, 0]\nradius = 1\n\
                 [[shapes]]\ntype = \"box\"\nmaterial = \"two words\"\nmin = [-1, -1, -1]\n\
                 max = [1, 1, 1]\n";
    // Inline tables, dotted keys (at the root and in a header table), hexadecimal, octal and
    // binary integers, underscores, multi-line basic and literal strings (a newline right
    // after the opening quotes is dropped; a line-ending backslash joins lines).
    let fancy = "camera = { eye = [0, 0, 0x5], look_at = [0, 0, 0], fov = 4_0 }\n\
                 film.width = 0xff\nfilm.height = 0o20\nfilm.spp = 0b100\n\
                 materials.m.type = \"\"\"\ndiffuse\"\"\"\n\
                 materials.m.reflectance = 5e-1\n\
                 materials.'two words'.type = '''mirror'''\n\
                 [[shapes]]\ntype = 'sphere'\nmaterial = \"\"\"m\"\"\"\n\
                 name = \"\"\"\\\n      ball\"\"\"\n\
                 center = [0, 0b0, -0]\nradius = 1_0e-1\n\
                 [[shapes]]\ntype = \"box\"\nmaterial = \"two words\"\n\
                 min.x = 1 # not a box key: replaced below\n";
    // `min` must be an array: the dotted form is rejected with its path and position.
    assert_prefix(
        fancy,
        "t.toml:19:1: shapes[1].min: expected 3 numbers [x, y, z], found a table",
    );
    let fancy = fancy.replace(
        "min.x = 1 # not a box key: replaced below\n",
        "min = [\n  -1,\n  -1,\n  -1, # trailing comma\n]\nmax = [1, 1, 1]\n",
    );
    assert_eq!(parse(&fancy), parse(plain));
    // A date where a number is expected is a schema error that shows it.
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 1979-05-27\n",
        "t.toml:4:7: camera.fov: expected a number, found 1979-05-27",
    );
    assert_prefix(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 0]\nfov = 40\nup = 07:32:00\n",
        "t.toml:5:6: camera.up: expected 3 numbers [x, y, z], found 07:32:00",
    );
}

#[test]
fn all_unknown_keys_are_reported() {
    let e = error("[camera]\neye = [0, 0, 5]\nlok_at = [0, 0, 0]\nfov = 40\nfocus = 2\n");
    let want = "t.toml:3:1: camera: unknown key 'lok_at' (expected one of: eye, look_at, up, \
                fov, aperture_radius, focus_distance, aperture)\n\
                t.toml:5:1: camera: unknown key 'focus' (expected one of: eye, look_at, up, \
                fov, aperture_radius, focus_distance, aperture)";
    assert_eq!(e, want);
}

#[test]
fn positions_count_characters_after_a_bom_and_across_crlf() {
    // Columns count characters (é, ü and 😀 are one each); a byte-order mark is not a column;
    // a CR before LF is part of its line.
    let d = toml::parse(
        "t.toml",
        "\u{feff}a = 1\r\n\"é\" = 'ü' # \u{1F600}\r\nb = [\"😀\", 2]\r\n",
    )
    .unwrap();
    let r = d.root();
    assert_eq!(r.get("a").unwrap().pos(), toml::Pos { line: 1, col: 5 });
    assert_eq!(r.get("é").unwrap().pos(), toml::Pos { line: 2, col: 7 });
    let b = r.get("b").unwrap().array().unwrap();
    assert_eq!(b[1].pos(), toml::Pos { line: 3, col: 11 });
    assert_eq!(
        r.keys(&[]).unwrap_err().0,
        "t.toml:1:1: unknown key 'a' (this table takes no keys)\n\
         t.toml:2:1: unknown key '\"é\"' (this table takes no keys)\n\
         t.toml:3:1: unknown key 'b' (this table takes no keys)"
    );
}

/// Parse `text` with the reader, print how long it took (a measurement, not a bound).
fn timed(what: &str, text: &str) -> luch::Result<toml::Doc> {
    let t = std::time::Instant::now();
    let r = toml::parse("t.toml", text);
    println!(
        "{what}: {} bytes, {} in {:.1} ms",
        text.len(),
        if r.is_ok() { "parsed" } else { "rejected" },
        t.elapsed().as_secs_f64() * 1e3
    );
    r
}

#[test]
fn large_and_deep_inputs_parse_or_fail_cleanly() {
    // 100,000 keys in one table: parsed; lookups find each; the scene reader lists the first
    // unknown keys and counts the rest.
    let n = 100_000;
    let text: String = (0..n).map(|i| format!("k{i} = {i}\n")).collect();
    let d = timed("100,000-key table", &text).unwrap();
    let r = d.root();
    assert_eq!(r.entries().len(), n);
    for i in [0, 1, 4_999, 77_777, n - 1] {
        let v = r.get(&format!("k{i}")).unwrap();
        assert_eq!(v.int().unwrap(), i as i64);
        assert_eq!(
            v.pos(),
            toml::Pos {
                line: i as u32 + 1,
                col: format!("k{i} = ").len() as u32 + 1
            }
        );
    }
    let e = error(&text);
    assert!(
        e.starts_with("t.toml:1:1: unknown key 'k0' (expected one of: builtin,"),
        "{e}"
    );
    assert!(
        e.ends_with(&format!(
            "… and {} more unknown keys",
            n - toml::MAX_REPORTED
        )),
        "{e:.200}"
    );
    assert_eq!(e.lines().count(), toml::MAX_REPORTED + 1);

    // Nesting: MAX_DEPTH levels are accepted, one more is an error at the level that exceeds
    // it, whether the levels are arrays, inline tables, dotted-key parts or header parts.
    let m = toml::MAX_DEPTH;
    let arrays = |k: usize| format!("x = {}1{}\n", "[".repeat(k), "]".repeat(k));
    let inline = |k: usize| format!("x = {}1{}\n", "{a = ".repeat(k), "}".repeat(k));
    // k parts: k - 1 tables.
    let dotted = |k: usize| format!("{} = 1\n", vec!["a"; k].join("."));
    let header = |k: usize| format!("[{}]\nb = 1\n", vec!["a"; k].join("."));
    let deep = format!("nested deeper than {m} levels");
    for (what, text, col) in [
        ("arrays", arrays(m), None),
        ("arrays", arrays(m + 1), Some(5 + m)),
        ("inline tables", inline(m), None),
        ("inline tables", inline(m + 1), Some(5 + 5 * m)),
        ("dotted key", dotted(m + 1), None),
        ("dotted key", dotted(m + 2), Some(1 + 2 * m)),
        ("header", header(m), None),
        // The table a header defines stands at its `[` (a prefix table at its key part).
        ("header", header(m + 1), Some(1)),
    ] {
        match toml::parse("t.toml", &text) {
            Ok(_) => assert!(col.is_none(), "{what}: accepted {text}"),
            Err(e) => {
                let want = format!("t.toml:1:{}: {deep}", col.unwrap_or(0));
                assert!(
                    e.0.starts_with(&want),
                    "{what}:\n got: {}\nwant: {want}",
                    e.0
                );
            }
        }
    }
    // Far past the limit: a clean error (the crate stops at its recursion limit), no stack
    // overflow, no quadratic path.
    let k = 50_000;
    for (what, text) in [
        ("50,000 nested arrays", arrays(k)),
        ("50,000 nested inline tables", inline(k)),
        ("30,000-part dotted key", dotted(30_000)),
        ("30,000-part header", header(30_000)),
    ] {
        let e = timed(what, &text).unwrap_err().0;
        assert!(
            e.starts_with("t.toml:1:") && e.contains(&deep),
            "{what}: {e}"
        );
    }
    let e = timed("50,000 '[' header", &format!("{}\n", "[".repeat(k)))
        .unwrap_err()
        .0;
    assert!(e.starts_with("t.toml:1:3: "), "{e}");
}

// -------------------------------------------------------------------------------------------
// Fuzz: no input panics.

struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn sym(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
}

/// Bytes that matter to the grammar, to make mutations reach deep states.
const SPICE: &[&[u8]] = &[
    b"[",
    b"]",
    b"[[",
    b"]]",
    b"{",
    b"}",
    b"=",
    b",",
    b".",
    b"\"",
    b"'",
    b"\"\"\"",
    b"#",
    b"\n",
    b"\r",
    b"\\",
    b"\\u",
    b"nan",
    b"inf",
    b"-",
    b"+",
    b"_",
    b"e",
    b"0",
    b"1e400",
    b"true",
    b"a.b",
    b" ",
    b"\t",
    b"\xff",
    b"\xc3\xa9",
    b"0x",
    b"1979-05-27",
    b":",
    b"type = \"mesh\"",
    b"[[shapes]]\n",
    b"[materials.x]\n",
    b"transform = [{scale = 0}]\n",
];

fn mutate(rng: &mut SplitMix, base: &[u8]) -> Vec<u8> {
    let mut v = base.to_vec();
    for _ in 0..1 + rng.below(6) {
        let at = if v.is_empty() {
            0
        } else {
            rng.below(v.len() + 1)
        };
        match rng.below(5) {
            0 if !v.is_empty() => {
                let end = (at + 1 + rng.below(16)).min(v.len());
                v.drain(at.min(v.len())..end.max(at.min(v.len())));
            }
            1 => {
                let s = SPICE[rng.below(SPICE.len())];
                v.splice(at..at, s.iter().copied());
            }
            2 if !v.is_empty() => {
                let k = rng.below(v.len());
                v[k] = rng.next() as u8;
            }
            3 if v.len() > 2 => {
                // Duplicate a random slice (duplicate keys, tables, shapes).
                let a = rng.below(v.len());
                let b = (a + rng.below(64)).min(v.len());
                let piece: Vec<u8> = v[a..b].to_vec();
                v.splice(at..at, piece);
            }
            _ => v.insert(at, b"\n=[]{},.#\"'"[rng.below(11)]),
        }
    }
    v
}

#[test]
fn fuzz_no_panics() {
    let mut corpus: Vec<Vec<u8>> = Vec::new();
    for e in std::fs::read_dir("scenes").unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "toml") {
            let text = std::fs::read(&p).unwrap();
            // knot.toml loads a 50 000-triangle mesh per parse, the rooms a million triangles
            // (and bunny-room the shared data): not fuzzed (the others cover their syntax).
            let name = p.file_name().unwrap().to_string_lossy();
            if name != "knot.toml" && !name.ends_with("-room.toml") {
                corpus.push(text);
            }
        }
    }
    corpus.push(
        with_shape("type = \"polygon\"\nvertices = [[0, 0, 0], [1, 0, 0], [1, 1, 0]]\n")
            .into_bytes(),
    );
    corpus.push(with_shape("type = \"triangles\"\nvertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]\nindices = [[0, 1, 2]]\nnormals = [[0,0,1],[0,0,1],[0,0,1]]\nshading = \"smooth\"\n").into_bytes());
    corpus.push(with_shape("type = \"mesh\"\nfile = \"pyramid.obj\"\nshading = \"smooth\"\ntransform = [{ scale = [1, -1, 1] }]\n").into_bytes());
    let mut rng = SplitMix(0x5EED);
    let (mut ok, mut err, mut runs) = (0usize, 0usize, 0usize);
    let mut check = |bytes: &[u8], full: bool| {
        let text = String::from_utf8_lossy(bytes);
        let r = std::panic::catch_unwind(|| {
            let t = toml::parse("f.toml", &text).is_ok();
            if full {
                parse_scene_desc("f.toml", &text, Path::new("tests/data/scenes")).is_ok()
            } else {
                t
            }
        });
        match r {
            Ok(true) => ok += 1,
            Ok(false) => err += 1,
            Err(_) => panic!("panic on input:\n{text}"),
        }
        runs += 1;
    };
    // Random bytes (biased toward the grammar's characters).
    for _ in 0..20_000 {
        let n = rng.below(200);
        let bytes: Vec<u8> = (0..n)
            .map(|_| match rng.below(3) {
                0 => rng.next() as u8,
                _ => b"ab1=[]{},.\"'#\n -_e+"[rng.below(19)],
            })
            .collect();
        check(&bytes, true);
    }
    // Mutations of real scenes.
    for i in 0..30_000 {
        let base = &corpus[i % corpus.len()];
        let m = mutate(&mut rng, base);
        check(&m, true);
    }
    let knot = std::fs::read("scenes/knot.toml").unwrap();
    for _ in 0..5_000 {
        let m = mutate(&mut rng, &knot);
        check(&m, false);
    }
    println!("fuzz: {runs} inputs, {ok} parsed, {err} rejected with an error, 0 panics");
    assert!(
        ok > 100 && err > 1000,
        "the corpus must exercise both outcomes: {ok} ok, {err} errors"
    );
}

/// A scene with 100,000 materials and 100,000 shapes that use them by name: every shape gets
/// the material it names (the schema's name lookups are hashed, so this is linear; the time is
/// printed, not asserted — BENCHMARKS.md records it), and an unknown name lists only the first
/// 20 defined ones.
#[test]
fn a_hundred_thousand_materials_and_shapes_resolve_by_name() {
    let n = 100_000;
    let mut text = String::from(CAM);
    text += &(0..n)
        .map(|i| format!("[materials.x{i}]\ntype = \"diffuse\"\nreflectance = 0.5\n"))
        .collect::<String>();
    text += &(0..n)
        .map(|i| {
            let m = (i * 7919) % n;
            format!("[[shapes]]\ntype = \"sphere\"\ncenter = [{i}, 0, 0]\nradius = 0.25\nmaterial = \"x{m}\"\n")
        })
        .collect::<String>();
    let t = std::time::Instant::now();
    let d = parse(&text);
    println!(
        "{n} materials + {n} shapes: {} bytes parsed in {:.1} ms",
        text.len(),
        t.elapsed().as_secs_f64() * 1e3
    );
    // CAM defines material "m" first.
    assert_eq!((d.materials.len(), d.shapes.len()), (n + 1, n));
    for i in [0, 1, 4_999, 77_777, n - 1] {
        let m = (i * 7919) % n;
        let k = d.shapes[i].material as usize;
        assert_eq!(d.materials[k].name, format!("x{m}"), "shape {i}");
    }
    let e = error(&format!(
        "{text}[[shapes]]\ntype = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\nmaterial = \"nope\"\n"
    ));
    assert!(
        e.contains("unknown material \"nope\" (defined: m, x0, x1,"),
        "{e:.300}"
    );
    assert!(e.ends_with("x18, …)"), "{e:.300}");
}

/// A scene with one material `t` whose `type` and colour line are `material`.
fn with_material(material: &str) -> String {
    format!("{CAM}[materials.t]\n{material}\n")
}

#[test]
fn textures_give_a_diffuse_reflectance() {
    let d = parse(&with_material(
        "type = \"diffuse\"\nreflectance = { image = \"../mitsuba/textures/texels16x8.png\", \
         filter = \"nearest\", wrap = \"mirror\", scale = [2, 3], offset = 0.5 }",
    ));
    let m = d.materials.iter().find(|m| m.name == "t").unwrap();
    let TextureDesc::Bitmap {
        image,
        filter,
        wrap,
        to_uv,
    } = m.texture(TexSlot::Reflectance).unwrap()
    else {
        panic!("{:?}", m.textures)
    };
    assert_eq!((*filter, *wrap), (TexFilter::Nearest, [TexWrap::Mirror; 2]));
    assert_eq!(*to_uv, [[2.0, 0.0, 0.5], [0.0, 3.0, 0.5]]);
    assert_eq!((image.0.width, image.0.height, image.0.raw), (16, 8, false));
    // The constant in the slot is the image's mean luminance, as grey.
    assert_eq!(
        m.kind,
        MaterialKind::Diffuse {
            reflectance: [image.0.mean; 3]
        }
    );
    // Defaults: bilinear, repeat, identity map; a checkerboard.
    let d = parse(&with_material(
        "type = \"diffuse\"\nreflectance = { image = \"../mitsuba/textures/float4x2.hdr\", raw = true }",
    ));
    let t = d.materials.iter().find(|m| m.name == "t").unwrap();
    match t.texture(TexSlot::Reflectance).unwrap() {
        TextureDesc::Bitmap {
            filter,
            wrap,
            to_uv,
            image,
        } => {
            assert_eq!(
                (*filter, *wrap, *to_uv),
                (TexFilter::Bilinear, [TexWrap::Repeat; 2], IDENTITY_UV)
            );
            assert!(image.0.raw);
        }
        t => panic!("{t:?}"),
    }
    // A wrap mode per axis: [u, v].
    let d = parse(&with_material(
        "type = \"diffuse\"\nreflectance = { image = \"../mitsuba/textures/float4x2.hdr\", \
         wrap = [\"clamp\", \"mirror\"] }",
    ));
    let t = d.materials.iter().find(|m| m.name == "t").unwrap();
    match t.texture(TexSlot::Reflectance).unwrap() {
        TextureDesc::Bitmap { wrap, .. } => assert_eq!(*wrap, [TexWrap::Clamp, TexWrap::Mirror]),
        t => panic!("{t:?}"),
    }
    let d = parse(&with_material(
        "type = \"diffuse\"\nreflectance = { checker = [[0.8, 0.1, 0.1], 0.2], scale = 8 }",
    ));
    let t = d.materials.iter().find(|m| m.name == "t").unwrap();
    assert_eq!(
        t.texture(TexSlot::Reflectance),
        Some(&TextureDesc::Checkerboard {
            color0: [0.8, 0.1, 0.1],
            color1: [0.2; 3],
            to_uv: [[8.0, 0.0, 0.0], [0.0, 8.0, 0.0]],
        })
    );
}

#[test]
fn bad_textures_name_the_key() {
    let refl = |t: &str| with_material(&format!("type = \"diffuse\"\nreflectance = {t}"));
    let e = error(&refl("{ image = \"nope.png\" }"));
    assert!(
        e.starts_with("t.toml:10:25: materials.t.reflectance.image: cannot open ")
            && e.contains("nope.png"),
        "{e}"
    );
    let e = error(&refl("{ image = \"../mitsuba/meshes/pyramid_uv.obj\" }"));
    assert!(
        e.starts_with("t.toml:10:25: materials.t.reflectance.image: cannot ")
            && e.contains("pyramid_uv.obj"),
        "{e}"
    );
    assert_prefix(
        &refl("{ image = \"x.png\", wrapping = \"clamp\" }"),
        "t.toml:10:34: materials.t.reflectance: unknown key 'wrapping' (expected one of: image, \
         checker, filter, wrap, raw, scale, offset)",
    );
    assert_prefix(
        &refl("{ image = \"../mitsuba/textures/float4x2.hdr\", filter = \"cubic\" }"),
        "t.toml:10:70: materials.t.reflectance.filter: unknown filter \"cubic\" (expected one \
         of: bilinear, nearest)",
    );
    assert_prefix(
        &refl("{ image = \"../mitsuba/textures/float4x2.hdr\", wrap = \"border\" }"),
        "t.toml:10:68: materials.t.reflectance.wrap: unknown wrap mode \"border\" (expected one \
         of: repeat, mirror, clamp)",
    );
    assert_prefix(
        &refl("{ image = \"../mitsuba/textures/float4x2.hdr\", wrap = [\"clamp\"] }"),
        "t.toml:10:68: materials.t.reflectance.wrap: wrap: expected one mode or [u, v], got 1 \
         entries",
    );
    assert_prefix(
        &refl("{ image = \"../mitsuba/textures/float4x2.hdr\", wrap = [\"clamp\", \"edge\"] }"),
        "t.toml:10:78: materials.t.reflectance.wrap[1]: unknown wrap mode \"edge\"",
    );
    assert_prefix(
        &refl("{ scale = 2 }"),
        "t.toml:10:15: materials.t.reflectance: a texture needs 'image = \"file\"' or \
         'checker = [c0, c1]'",
    );
    assert_prefix(
        &refl("{ checker = [0.1, 0.9], wrap = \"clamp\" }"),
        "t.toml:10:46: materials.t.reflectance.wrap: 'wrap' is for image textures only",
    );
    assert_prefix(
        &refl("{ checker = [0.1, 1.5] }"),
        "t.toml:10:33: materials.t.reflectance.checker[1]: expected a colour [r, g, b] (or one \
         number) with components in [0, 1], found 1.5",
    );
    assert_prefix(
        &refl("{ checker = [0.1, 0.9], scale = [1, \"a\"] }"),
        "t.toml:10:51: materials.t.reflectance.scale[1]: expected a number, found \"a\"",
    );
    // Colours other than a diffuse reflectance take no texture (yet).
    assert_prefix(
        &with_material(
            "type = \"glossy\"\nreflectance = { checker = [0.1, 0.9] }\nroughness = 0.2",
        ),
        "t.toml:10:15: materials.t.reflectance: a texture here is not supported (textures give \
         a diffuse material's reflectance)",
    );
}
