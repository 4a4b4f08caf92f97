//! Mitsuba's `spot` and `directional` emitters and the path integrator's `hide_emitters` in
//! the XML front end: what each parses to, what is refused, and renders with a known answer
//! (a directional light's NEE is deterministic: one delta sample per vertex). The images
//! against Mitsuba 3.9.1 itself are `spot`, `directional` and `hide_emitters` in
//! tests/mitsuba_bsdfs.rs.

use luch::integrator::RenderSettings;
use luch::scene::desc::{DeltaLight, SceneFile};
use luch::scene::format::mitsuba::parse_scene_file;
use luch::scene::CompiledScene;
use std::path::Path;

/// A scene seen from (0, 10, 0) looking straight down at a 40×40 grey (ρ = 0.5) diffuse floor
/// at y = 0, 16×16 pixels, fov 60, direct light only (max_depth 2), plus `body`.
fn scene(integrator_extra: &str, body: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="2"/>
        {integrator_extra}
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="60"/>
        <transform name="to_world">
            <lookat origin="0, 10, 0" target="0, 0, 0" up="0, 0, 1"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="16"/>
            <integer name="height" value="16"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="20"/>
            <rotate x="1" angle="-90"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.5"/></bsdf>
    </shape>
    {body}
</scene>"#
    )
}

fn parse(text: &str) -> luch::Result<SceneFile> {
    parse_scene_file("t.xml", text, Path::new("."))
}

fn err(text: &str) -> String {
    match parse(text) {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn render(text: &str, spp: u32) -> Vec<[f32; 3]> {
    let file = parse(text).unwrap();
    let world = CompiledScene::from_desc(&file.scene).unwrap();
    let mut s = RenderSettings::from_file(&file.film, &file.integrator);
    s.spp = spp;
    luch::render(&world, &s, None).unwrap().film().mean()
}

#[test]
fn spot_parses_with_mitsubas_defaults() {
    let f = parse(&scene(
        "",
        r#"<emitter type="spot">
            <transform name="to_world"><translate x="1" y="2" z="3"/></transform>
            <rgb name="intensity" value="4, 5, 6"/>
        </emitter>
        <emitter type="spot"><float name="cutoff_angle" value="40"/><float name="beam_width" value="10"/></emitter>"#,
    ))
    .unwrap();
    let [DeltaLight::Spot(a), DeltaLight::Spot(b)] = f.scene.delta_lights[..] else {
        panic!("two spots: {:?}", f.scene.delta_lights)
    };
    assert_eq!(a.to_world.translation, [1.0, 2.0, 3.0]);
    assert_eq!(a.intensity, [4.0, 5.0, 6.0]);
    // Mitsuba: cutoff 20°, beam cutoff · 3/4.
    assert_eq!((a.cutoff_angle_deg, a.beam_width_deg), (20.0, 15.0));
    assert_eq!(b.intensity, [1.0; 3]);
    assert_eq!((b.cutoff_angle_deg, b.beam_width_deg), (40.0, 10.0));
}

#[test]
fn directional_parses_direction_or_to_world() {
    let f = parse(&scene(
        "",
        r#"<emitter type="directional"><vector name="direction" x="0" y="-3" z="4"/></emitter>
        <emitter type="directional">
            <transform name="to_world"><rotate x="1" angle="90"/></transform>
            <rgb name="irradiance" value="2"/>
        </emitter>"#,
    ))
    .unwrap();
    let [DeltaLight::Directional(a), DeltaLight::Directional(b)] = f.scene.delta_lights[..] else {
        panic!("two directional lights: {:?}", f.scene.delta_lights)
    };
    // Normalised (in f64: 3/5 and 4/5 to an ulp).
    let close = |v: [f64; 3], w: [f64; 3]| (0..3).all(|k| (v[k] - w[k]).abs() <= 1e-15);
    assert!(close(a.direction, [0.0, -0.6, 0.8]), "{:?}", a.direction);
    assert_eq!(a.irradiance, [1.0; 3]);
    // +z turned 90° about x: −y.
    assert!((b.direction[1] + 1.0).abs() < 1e-12 && b.direction[0] == 0.0);
    assert!(b.direction[2].abs() < 1e-12);
    assert_eq!(b.irradiance, [2.0; 3]);
}

#[test]
fn bad_emitters_are_refused_with_their_position() {
    let both = err(&scene(
        "",
        r#"<emitter type="directional">
            <vector name="direction" x="0" y="-1" z="0"/>
            <transform name="to_world"><rotate x="1" angle="90"/></transform>
        </emitter>"#,
    ));
    assert!(
        both.contains("t.xml:25:5:") && both.contains("not both"),
        "{both}"
    );
    let scaled = err(&scene(
        "",
        r#"<emitter type="directional"><transform name="to_world"><scale value="2"/></transform></emitter>"#,
    ));
    assert!(scaled.contains("length 2"), "{scaled}");
    let zero = err(&scene(
        "",
        r#"<emitter type="directional"><vector name="direction" x="0" y="0" z="0"/></emitter>"#,
    ));
    assert!(zero.contains("non-zero"), "{zero}");
    let wide_beam = err(&scene(
        "",
        r#"<emitter type="spot"><float name="cutoff_angle" value="10"/><float name="beam_width" value="12"/></emitter>"#,
    ));
    assert!(wide_beam.contains("beam_width 12"), "{wide_beam}");
    let texture = err(&scene(
        "",
        r#"<emitter type="spot"><texture type="checkerboard" name="texture"/></emitter>"#,
    ));
    assert!(texture.contains("projected texture"), "{texture}");
    let unknown = err(&scene("", r#"<emitter type="projector"/>"#));
    assert!(unknown.contains("spot, directional"), "{unknown}");
}

#[test]
fn hide_emitters_reaches_the_settings() {
    for (extra, want) in [
        ("", false),
        (r#"<boolean name="hide_emitters" value="true"/>"#, true),
        (r#"<boolean name="hide_emitters" value="false"/>"#, false),
    ] {
        let f = parse(&scene(extra, "")).unwrap();
        assert_eq!(f.integrator.hide_emitters, want);
        let s = RenderSettings::from_file(&f.film, &f.integrator);
        assert_eq!(s.hide_emitters, want);
    }
}

/// A directional light straight down (irradiance 3) on the ρ = 0.5 floor: every lit pixel is
/// exactly ρE/π (one delta light sample, cos = 1; the BSDF-sampled rays find no emitter) in
/// f32, and a roof at y = 40, far above the camera and out of its view, shadows the half
/// x < 0: the shadow ray must reach past the whole scene, not only to the camera.
#[test]
fn directional_light_gives_the_exact_radiance_and_distant_shadows() {
    let text = scene(
        "",
        r#"<emitter type="directional">
            <vector name="direction" x="0" y="-1" z="0"/>
            <rgb name="irradiance" value="3"/>
        </emitter>
        <shape type="rectangle">
            <transform name="to_world">
                <scale x="10" y="20"/>
                <rotate x="1" angle="90"/>
                <translate x="-10" y="40"/>
            </transform>
        </shape>"#,
    );
    let img = render(&text, 4);
    let want = 0.5 * 3.0 / std::f64::consts::PI;
    let (mut lit, mut dark, mut edge) = (0, 0, 0);
    for p in &img {
        let v = p[0] as f64;
        assert!(p[0] == p[1] && p[1] == p[2], "grey: {p:?}");
        if v == 0.0 {
            dark += 1;
        } else if (v - want).abs() <= 1e-6 * want {
            lit += 1;
        } else {
            // Pixels straddling x = 0 (the shadow's edge) average both.
            assert!(v > 0.0 && v < want, "pixel {v} vs {want}");
            edge += 1;
        }
    }
    println!("directional: {lit} lit, {dark} shadowed, {edge} edge pixels");
    assert!(lit >= 7 * 16 && dark >= 7 * 16 && edge <= 2 * 16);
}

/// A spot light 5 above the floor pointing down (intensity 10, cutoff 30°, beam 20°): the
/// central 2×2 pixels (|x|, |z| ≤ 0.72 on the floor, θ ≤ 11.5°: inside the beam) lie between
/// the extremes of ρ/π · I cos³θ / h² over their footprint, and every pixel whose footprint is
/// entirely beyond the cutoff's radius 5 tan 30° is exactly black.
#[test]
fn spot_light_is_full_in_the_beam_and_black_beyond_the_cutoff() {
    let text = scene(
        "",
        r#"<emitter type="spot">
            <transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 0" up="0, 0, 1"/></transform>
            <rgb name="intensity" value="10"/>
            <float name="cutoff_angle" value="30"/>
            <float name="beam_width" value="20"/>
        </emitter>"#,
    );
    let img = render(&text, 64);
    // The floor spans 2 · 10 tan 30° across 16 pixels.
    let pix = 2.0 * 10.0 * (30f64).to_radians().tan() / 16.0;
    let at = |i: usize, j: usize| img[j * 16 + i][0] as f64;
    let peak = 0.5 / std::f64::consts::PI * 10.0 / 25.0;
    let theta_max = ((2.0f64).sqrt() * pix / 5.0).atan();
    let low = peak * theta_max.cos().powi(3);
    for (i, j) in [(7, 7), (7, 8), (8, 7), (8, 8)] {
        let v = at(i, j);
        assert!(
            v >= low * (1.0 - 1e-5) && v <= peak * (1.0 + 1e-5),
            "{v} not in [{low}, {peak}]"
        );
    }
    let r_cut = 5.0 * (30f64).to_radians().tan();
    let mut black = 0;
    for j in 0..16 {
        for i in 0..16 {
            // The footprint's nearest point to the axis.
            let near = |k: usize| {
                let (a, b) = ((k as f64 - 8.0) * pix, (k as f64 - 7.0) * pix);
                if a <= 0.0 && b >= 0.0 {
                    0.0
                } else {
                    a.abs().min(b.abs())
                }
            };
            if near(i).hypot(near(j)) > r_cut * 1.001 {
                assert_eq!(at(i, j), 0.0, "pixel ({i}, {j}) beyond the cutoff");
                black += 1;
            }
        }
    }
    assert!(black > 50, "{black} pixels beyond the cutoff");
}

/// `CompiledScene` checks delta lights given in code (not only through the XML front end):
/// a non-unit or NaN direction, a negative intensity, a beam wider than the cutoff, and a
/// directional light in a scene with an unbounded plane (its shadow rays end beyond the
/// scene's bounding sphere, which a plane does not have) are refused, naming the light.
#[test]
fn compiled_scene_refuses_bad_delta_lights() {
    use luch::scene::desc::{Affine, DirectionalLight, Geometry, ShapeDesc, SpotLight};
    let base = parse(&scene("", "")).unwrap().scene;
    let compile = |l: DeltaLight, plane: bool| {
        let mut d = base.clone();
        d.delta_lights.push(l);
        if plane {
            d.shapes.push(ShapeDesc {
                name: "ground".into(),
                material: 0,
                geometry: Geometry::Plane,
                to_world: Affine::IDENTITY,
                flip_normals: false,
            });
        }
        CompiledScene::from_desc(&d)
            .map(|_| ())
            .map_err(|e| e.to_string())
    };
    let dir = |direction: [f64; 3]| {
        DeltaLight::Directional(DirectionalLight {
            direction,
            irradiance: [1.0; 3],
        })
    };
    let spot = |intensity: f32, cutoff: f32, beam: f32| {
        DeltaLight::Spot(SpotLight {
            to_world: Affine::IDENTITY,
            intensity: [intensity; 3],
            cutoff_angle_deg: cutoff,
            beam_width_deg: beam,
        })
    };
    assert_eq!(compile(dir([0.0, -1.0, 0.0]), false), Ok(()));
    assert_eq!(compile(spot(1.0, 20.0, 15.0), false), Ok(()));
    for bad in [dir([0.0, -2.0, 0.0]), dir([f64::NAN, 0.0, 1.0])] {
        let e = compile(bad, false).unwrap_err();
        assert!(e.contains("finite unit direction"), "{e}");
    }
    for bad in [
        spot(-1.0, 20.0, 15.0),
        spot(1.0, 20.0, 25.0),
        spot(1.0, 0.0, 0.0),
    ] {
        let e = compile(bad, false).unwrap_err();
        assert!(e.contains("spot light at"), "{e}");
    }
    let e = compile(dir([0.0, -1.0, 0.0]), true).unwrap_err();
    assert!(e.contains("infinite plane"), "{e}");
    // A spot light does not need bounds.
    assert_eq!(compile(spot(1.0, 20.0, 15.0), true), Ok(()));
}
