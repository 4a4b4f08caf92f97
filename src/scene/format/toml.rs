//! The TOML scene format (specified in docs/scene-format.md): `parse_scene_file`,
//! `load_scene_file` → a [`SceneFile`] (the scene and the file's film and integrator tables);
//! `parse_scene_desc`, `load_scene_desc` → the scene alone.

use super::toml_reader::{self as toml, Tbl, Val};
use crate::scene::cornell;
use crate::scene::desc::{
    Affine, Background, CameraDesc, Crop, FilmDesc, Filter, Geometry, IntegratorDesc,
    IntegratorKind, LightSampling, MaterialDesc, MaterialKind, MaterialTexture, Opacity, Perturb,
    PixelSampler, PointLight, SampleSequence, SceneDesc, SceneFile, ShapeDesc, SharedImage,
    TexFilter, TexSlot, TexWrap, TextureDesc, TextureFilter, ThinLens,
};
use crate::scene::desc::{Checker, Compat, Sky, SquareLight, WhittedDesc, WhittedMaterial};
use crate::scene::image::ImageCache;
use crate::scene::load_mesh;
use crate::scene::mesh::{FaceMaterials, NO_MATERIAL};
use crate::{Error, Result};
use glam::DVec3;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

// ---------------------------------------------------------------------------------------------
// The TOML scene format → SceneDesc.

/// Names accepted by `builtin = "…"` and by `load_scene_desc`.
pub const BUILTIN_SCENES: &[&str] = &["cornell"];

/// A built-in scene (with its film and integrator settings) by name.
pub fn builtin_desc(name: &str) -> Option<SceneFile> {
    match name {
        "cornell" => Some(cornell::scene_file()),
        _ => None,
    }
}

/// Load `scene`: a TOML scene file, or the name of a built-in scene (when no such file exists).
/// Mesh paths in the file are relative to the file's directory.
pub fn load_scene_desc(scene: &str) -> Result<SceneDesc> {
    Ok(load_scene_file(scene)?.scene)
}

/// [`load_scene_desc`] with the file's film and integrator tables.
pub fn load_scene_file(scene: &str) -> Result<SceneFile> {
    let p = Path::new(scene);
    if !p.exists() {
        if let Some(d) = builtin_desc(scene) {
            return Ok(d);
        }
    }
    let text =
        crate::io::input::read_input_text(p, crate::io::input::MAX_SCENE_BYTES).map_err(|e| {
            Error::new(format!(
                "{scene}: cannot read scene file: {e} (built-in scenes: {})",
                BUILTIN_SCENES.join(", ")
            ))
        })?;
    let base = p.parent().filter(|d| !d.as_os_str().is_empty());
    parse_scene_file(scene, &text, base.unwrap_or(Path::new(".")))
}

/// Parse a TOML scene (docs/scene-format.md). `name` prefixes every error
/// (`name:line:column: key.path: …`); mesh files are looked up relative to `base_dir`.
pub fn parse_scene_desc(name: &str, text: &str, base_dir: &Path) -> Result<SceneDesc> {
    Ok(parse_scene_file(name, text, base_dir)?.scene)
}

/// [`parse_scene_desc`] with the file's film and integrator tables (the scene holds the
/// Whitted-mode extras, docs/scene-format.md, "Whitted mode": `whitted` materials, the sky,
/// square lights, the square aperture, compat rules).
pub fn parse_scene_file(name: &str, text: &str, base_dir: &Path) -> Result<SceneFile> {
    let mut wd = WhittedDesc::default();
    let doc = toml::parse(name, text)?;
    let root = doc.root();
    root.keys(&[
        "builtin",
        "film",
        "integrator",
        "camera",
        "background",
        "materials",
        "shapes",
        "lights",
    ])?;
    let base = match root.get("builtin") {
        Some(v) => {
            let s = v.str()?;
            Some(builtin_desc(s).ok_or_else(|| {
                v.fail(format!(
                    "unknown built-in scene {s:?} (expected one of: {})",
                    BUILTIN_SCENES.join(", ")
                ))
            })?)
        }
        None => None,
    };
    let camera = match (root.get("camera"), &base) {
        (Some(v), b) => read_camera(&v.table()?, b.as_ref().map(|b| &b.scene.camera), &mut wd)?,
        (None, Some(b)) => b.scene.camera,
        (None, None) => {
            return Err(root.fail("missing table 'camera' ([camera] eye, look_at, fov)"))
        }
    };
    let SceneFile {
        scene: mut desc,
        mut film,
        mut integrator,
    } = base.unwrap_or_else(|| SceneFile {
        scene: SceneDesc {
            source: String::new(),
            base_dir: PathBuf::new(),
            camera,
            background: Background::Constant([0.0; 3]),
            materials: Vec::new(),
            shapes: Vec::new(),
            point_lights: Vec::new(),
            delta_lights: Vec::new(),
            whitted: WhittedDesc::default(),
        },
        film: FilmDesc::default(),
        integrator: IntegratorDesc::default(),
    });
    desc.source = name.to_string();
    desc.base_dir = base_dir.to_path_buf();
    desc.camera = camera;
    if let Some(v) = root.get("film") {
        film = read_film(&v.table()?, film)?;
    }
    if let Some(v) = root.get("integrator") {
        integrator = read_integrator(&v.table()?, integrator, &mut wd)?;
    }
    if let Some(v) = root.get("background") {
        desc.background = read_background(&v.table()?, &mut wd, base_dir)?;
    }
    // Every image the materials name, each loaded once.
    let mut images = ImageCache::default();
    // Material names → index (a built-in's first): lookups stay O(1) however many there are.
    let mut material_index: HashMap<String, usize> = HashMap::new();
    for (k, m) in desc.materials.iter().enumerate() {
        material_index.entry(m.name.clone()).or_insert(k);
    }
    if let Some(v) = root.get("materials") {
        let t = v.table()?;
        for (key, mv) in t.entries() {
            let (m, wm) = read_material(key, &mv.table()?, base_dir, &mut images)?;
            wd.materials.resize(desc.materials.len(), None);
            match material_index.get(&m.name).copied() {
                // A built-in's material of the same name is replaced (its shapes keep it).
                Some(k) => {
                    desc.materials[k] = m;
                    wd.materials[k] = wm;
                }
                None => {
                    material_index.insert(m.name.clone(), desc.materials.len());
                    desc.materials.push(m);
                    wd.materials.push(wm);
                }
            }
        }
    }
    if let Some(v) = root.get("shapes") {
        let mut mtl = MtlMaterials::default();
        for (i, sv) in v.array()?.iter().enumerate() {
            let (shape, faces) =
                read_shape(&sv.table()?, i, &desc.materials, &material_index, base_dir)?;
            match faces {
                None => desc.shapes.push(shape),
                Some(f) => {
                    let per_triangle = mtl.resolve(
                        &f,
                        &mut desc.materials,
                        &mut material_index,
                        &mut images,
                        sv,
                    )?;
                    desc.shapes
                        .extend(split_by_material(shape, &per_triangle, sv)?);
                }
            }
        }
    }
    if let Some(v) = root.get("lights") {
        for lv in v.array()? {
            let t = lv.table()?;
            if t.get("type").and_then(|k| k.str().ok()) == Some("square") {
                if integrator.kind != IntegratorKind::Whitted {
                    return Err(
                        lv.fail("square lights are only used by [integrator] type = \"whitted\"")
                    );
                }
                wd.square_lights.push(read_square_light(&t)?);
            } else {
                desc.point_lights.push(read_light(&t)?);
            }
        }
    }
    root.finish()?;
    wd.materials.resize(desc.materials.len(), None);
    desc.whitted = wd;
    Ok(SceneFile {
        scene: desc,
        film,
        integrator,
    })
}

/// `[[lights]] type = "square"`: corner, edge1, edge2, intensity, falloff (default true).
fn read_square_light(t: &Tbl) -> Result<SquareLight> {
    t.keys(&["type", "corner", "edge1", "edge2", "intensity", "falloff"])?;
    let light = SquareLight {
        corner: t.req("corner")?.vec3()?,
        edge1: t.req("edge1")?.vec3()?,
        edge2: t.req("edge2")?.vec3()?,
        intensity: t.req("intensity")?.color(false)?,
        falloff: t.get("falloff").map_or(Ok(true), |v| v.bool())?,
    };
    t.finish()?;
    Ok(light)
}

/// A string among `options`, else `expected one of: …`.
fn one_of<'a>(v: &Val<'a>, what: &str, options: &[&str]) -> Result<&'a str> {
    let s = v.str()?;
    if options.contains(&s) {
        Ok(s)
    } else {
        Err(v.fail(format!(
            "unknown {what} {s:?} (expected one of: {})",
            options.join(", ")
        )))
    }
}

/// An integer in `lo..=hi`, else `expected {what}`.
fn int_in(v: &Val, lo: i64, hi: i64, what: &str) -> Result<i64> {
    match v.int() {
        Ok(i) if (lo..=hi).contains(&i) => Ok(i),
        _ => Err(v.expected(what)),
    }
}

fn read_film(t: &Tbl, base: FilmDesc) -> Result<FilmDesc> {
    t.keys(&[
        "width", "height", "spp", "filter", "sampler", "crop", "tonemap",
    ])?;
    let mut f = base;
    let size = "an integer in 1..=65536";
    if let Some(v) = t.get("width") {
        f.width = int_in(&v, 1, 65536, size)? as u32;
    }
    if let Some(v) = t.get("height") {
        f.height = int_in(&v, 1, 65536, size)? as u32;
    }
    if let Some(v) = t.get("crop") {
        f.crop = Some(read_crop(&v, f.width, f.height)?);
    }
    if let Some(v) = t.get("spp") {
        f.spp = int_in(&v, 1, u32::MAX.into(), "a positive integer")? as u32;
    }
    if let Some(v) = t.get("tonemap") {
        f.tonemap = match one_of(&v, "tonemap", &["srgb", "kensler-pixar"])? {
            "kensler-pixar" => crate::film::ToneMap::KenslerPixar,
            _ => crate::film::ToneMap::Srgb,
        };
    }
    if let Some(v) = t.get("filter") {
        f.filter = read_filter(&v)?;
    }
    let sampler = t.get("sampler");
    let kind = match &sampler {
        Some(v) => one_of(v, "sampler", &["random", "grid", "stratified"])?,
        None => match f.sampler {
            PixelSampler::Random => "random",
            PixelSampler::Grid { .. } => "grid",
            PixelSampler::Stratified { .. } => "stratified",
        },
    };
    // grid/stratified: n×n subpixels, so spp must be a square.
    let n = (f64::from(f.spp).sqrt().round()) as u32;
    let square = n.checked_mul(n) == Some(f.spp);
    f.sampler = match kind {
        "random" => PixelSampler::Random,
        _ if !square => {
            let msg = format!(
                "sampler {kind:?} needs spp = n² (1, 4, 9, 16, 25, …), found spp = {}",
                f.spp
            );
            return Err(match sampler.or_else(|| t.get("spp")) {
                Some(v) => v.fail(msg),
                None => t.fail(msg),
            });
        }
        "grid" => PixelSampler::Grid { n },
        _ => PixelSampler::Stratified { n },
    };
    t.finish()?;
    Ok(f)
}

/// `crop = [x, y, width, height]`: integers, offsets ≥ 0, sizes ≥ 1, inside the
/// `width × height` film.
fn read_crop(v: &Val, width: u32, height: u32) -> Result<Crop> {
    let what = "4 integers [x, y, width, height]";
    let items = v.array().map_err(|_| v.expected(what))?;
    if items.len() != 4 {
        return Err(v.expected(what));
    }
    let mut n = [0u32; 4];
    for (k, (item, lo)) in items.iter().zip([0, 0, 1, 1]).enumerate() {
        n[k] = int_in(
            item,
            lo,
            65536,
            if lo == 0 {
                "an integer in 0..=65536 (an offset into the film)"
            } else {
                "an integer in 1..=65536"
            },
        )? as u32;
    }
    let c = Crop {
        x: n[0],
        y: n[1],
        width: n[2],
        height: n[3],
    };
    if !c.fits(width, height) {
        return Err(v.fail(format!(
            "the crop [{}, {}, {}, {}] does not lie inside the {width}x{height} film \
             (need x + width <= {width} and y + height <= {height})",
            c.x, c.y, c.width, c.height
        )));
    }
    Ok(c)
}

fn read_filter(v: &Val) -> Result<Filter> {
    let kinds = ["box", "tent", "gaussian"];
    if !v.is_table() {
        return match one_of(v, "filter", &kinds)? {
            "box" => Ok(Filter::Box),
            "tent" => Ok(Filter::Tent { radius: 1.0 }),
            _ => Ok(Filter::Gaussian { sigma: 0.5 }),
        };
    }
    let t = v.table()?;
    let kind = one_of(&t.req("type")?, "filter", &kinds)?;
    let f = match kind {
        "box" => {
            t.keys(&["type"])?;
            Filter::Box
        }
        "tent" => {
            t.keys(&["type", "radius"])?;
            let radius = t.get("radius").map_or(Ok(1.0), |r| r.positive())?;
            Filter::Tent {
                radius: radius as f32,
            }
        }
        _ => {
            t.keys(&["type", "sigma"])?;
            let sigma = t.get("sigma").map_or(Ok(0.5), |r| r.positive())?;
            Filter::Gaussian {
                sigma: sigma as f32,
            }
        }
    };
    t.finish()?;
    Ok(f)
}

/// Whitted's default depth when a file switches to it without saying (unlimited depth would
/// only end on `min_weight`, which a perfect mirror pair never reaches).
const WHITTED_DEFAULT_DEPTH: u32 = 8;

fn read_integrator(t: &Tbl, base: IntegratorDesc, wd: &mut WhittedDesc) -> Result<IntegratorDesc> {
    t.keys(&[
        "type",
        "max_depth",
        "rr_depth",
        "ambient",
        "min_weight",
        "compat",
        "ray_epsilon",
        "sampler",
        "light_sampling",
        "texture_filter",
        "photons_per_pass",
        "initial_radius",
        "alpha",
        "chains",
        "large_step",
        "sigma",
        "bootstrap",
    ])?;
    let mut d = base;
    if let Some(v) = t.get("type") {
        let kind = match one_of(
            &v,
            "integrator",
            &["path", "whitted", "sppm", "bdpt", "mlt"],
        )? {
            "path" => IntegratorKind::Path,
            "mlt" => IntegratorKind::Mlt,
            "sppm" => IntegratorKind::Sppm,
            "bdpt" => IntegratorKind::Bdpt,
            _ => IntegratorKind::Whitted,
        };
        if kind == IntegratorKind::Whitted && d.kind != kind {
            d.max_depth = Some(WHITTED_DEFAULT_DEPTH);
        }
        d.kind = kind;
    }
    if let Some(v) = t.get("max_depth") {
        let what = "-1 (unlimited) or a positive integer";
        d.max_depth = match int_in(&v, -1, u32::MAX.into(), what)? {
            -1 => None,
            0 => return Err(v.expected(what)),
            k => Some(k as u32),
        };
    }
    let only = |key: &str, kind: IntegratorKind, name: &str| -> Result<()> {
        match t.get(key) {
            Some(v) if d.kind != kind => Err(v.fail(format!(
                "only used by type = \"{name}\" (this integrator is {:?})",
                format!("{:?}", d.kind).to_lowercase()
            ))),
            _ => Ok(()),
        }
    };
    if d.kind != IntegratorKind::Bdpt && d.kind != IntegratorKind::Mlt {
        only("rr_depth", IntegratorKind::Path, "path")?;
    }
    only("sampler", IntegratorKind::Path, "path")?;
    only("light_sampling", IntegratorKind::Path, "path")?;
    only("texture_filter", IntegratorKind::Path, "path")?;
    only("ambient", IntegratorKind::Whitted, "whitted")?;
    only("min_weight", IntegratorKind::Whitted, "whitted")?;
    only("compat", IntegratorKind::Whitted, "whitted")?;
    only("ray_epsilon", IntegratorKind::Whitted, "whitted")?;
    only("photons_per_pass", IntegratorKind::Sppm, "sppm")?;
    only("initial_radius", IntegratorKind::Sppm, "sppm")?;
    only("alpha", IntegratorKind::Sppm, "sppm")?;
    for key in ["chains", "large_step", "sigma", "bootstrap"] {
        only(key, IntegratorKind::Mlt, "mlt")?;
    }
    if let Some(v) = t.get("chains") {
        d.mlt.chains = int_in(
            &v,
            1,
            crate::integrator::mlt::MAX_CHAINS as i64,
            "a positive integer",
        )? as u32;
    }
    if let Some(v) = t.get("bootstrap") {
        d.mlt.bootstrap = int_in(
            &v,
            1,
            crate::integrator::mlt::MAX_BOOTSTRAP as i64,
            "a positive integer",
        )? as u32;
    }
    if let Some(v) = t.get("large_step") {
        d.mlt.large_step =
            v.finite_where("a number in [0, 1]", |x| (0.0..=1.0).contains(&x))? as f32;
    }
    if let Some(v) = t.get("sigma") {
        d.mlt.sigma = v.positive()? as f32;
    }
    if let Some(v) = t.get("photons_per_pass") {
        d.sppm.photons_per_pass = Some(int_in(
            &v,
            1,
            crate::integrator::sppm::MAX_PHOTONS as i64,
            "a positive integer",
        )? as u64);
    }
    if let Some(v) = t.get("initial_radius") {
        d.sppm.initial_radius = Some(v.positive()? as f32);
    }
    if let Some(v) = t.get("alpha") {
        let a = v.positive()?;
        if a >= 1.0 {
            return Err(v.expected("a number in (0, 1)"));
        }
        d.sppm.alpha = a as f32;
    }
    if let Some(v) = t.get("compat") {
        wd.compat = match one_of(&v, "compat", &["none", "heckbert", "kensler-pixar"])? {
            "heckbert" => Compat::Heckbert,
            "kensler-pixar" => Compat::KenslerPixar,
            _ => Compat::None,
        };
    }
    if let Some(v) = t.get("ray_epsilon") {
        wd.ray_epsilon = Some(v.positive()? as f32);
    }
    if let Some(v) = t.get("sampler") {
        let name = one_of(&v, "sampler", &SampleSequence::NAMES)?;
        d.sampler = SampleSequence::from_name(name);
    }
    if let Some(v) = t.get("light_sampling") {
        let name = one_of(&v, "light_sampling", &LightSampling::NAMES)?;
        d.light_sampling = LightSampling::from_name(name);
    }
    if let Some(v) = t.get("texture_filter") {
        let name = one_of(&v, "texture_filter", &TextureFilter::NAMES)?;
        d.texture_filter = TextureFilter::from_name(name);
    }
    if let Some(v) = t.get("rr_depth") {
        d.rr_depth = int_in(&v, 0, u32::MAX.into(), "a non-negative integer")? as u32;
    }
    if let Some(v) = t.get("ambient") {
        d.ambient = v.color(false)?;
    }
    if let Some(v) = t.get("min_weight") {
        d.min_weight = v.finite_where("a number in [0, 1]", |x| (0.0..=1.0).contains(&x))? as f32;
    }
    t.finish()?;
    Ok(d)
}

fn read_camera(t: &Tbl, base: Option<&CameraDesc>, wd: &mut WhittedDesc) -> Result<CameraDesc> {
    t.keys(&[
        "eye",
        "look_at",
        "up",
        "fov",
        "aperture_radius",
        "focus_distance",
        "aperture",
    ])?;
    if let Some(v) = t.get("aperture") {
        wd.square_aperture = one_of(&v, "aperture", &["disk", "square"])? == "square";
    }
    // A key is required unless a built-in scene supplies it.
    let field = |key: &str, from_base: Option<[f64; 3]>| -> Result<[f64; 3]> {
        match (t.get(key), from_base) {
            (Some(v), _) => v.vec3(),
            (None, Some(b)) => Ok(b),
            (None, None) => Err(t.fail(format!("missing key '{key}'"))),
        }
    };
    let eye = field("eye", base.map(|b| b.eye))?;
    let look_at = field("look_at", base.map(|b| b.look_at))?;
    let up = field("up", Some(base.map_or([0.0, 1.0, 0.0], |b| b.up)))?;
    let fov_y_deg = match (t.get("fov"), base) {
        (Some(v), _) => v
            .finite_where("a vertical field of view in degrees, 0 < fov < 180", |x| {
                x > 0.0 && x < 180.0
            })?,
        (None, Some(b)) => b.fov_y_deg,
        (None, None) => return Err(t.fail("missing key 'fov'")),
    };
    let forward = dv(look_at) - dv(eye);
    if forward.length() == 0.0 {
        let msg = "look_at must differ from eye";
        return Err(match t.get("look_at") {
            Some(v) => v.fail(msg),
            None => t.fail(msg),
        });
    }
    // The frame needs up × forward ≠ 0 (relative test: the angle must exceed ~1e-6 rad).
    if dv(up).cross(forward).length() <= 1e-6 * dv(up).length() * forward.length() {
        let msg = "up must not be zero or parallel to the view direction (look_at − eye)";
        return Err(match t.get("up") {
            Some(v) => v.fail(msg),
            None => t.fail(msg),
        });
    }
    let aperture = match t.get("aperture_radius") {
        Some(v) => v.non_negative()?,
        None => base
            .and_then(|b| b.lens)
            .map_or(0.0, |l| l.aperture_radius.into()),
    };
    let focus = match t.get("focus_distance") {
        Some(v) => Some(v.positive()?),
        None => base.and_then(|b| b.lens).map(|l| l.focus_distance.into()),
    };
    let lens = if aperture > 0.0 {
        let focus = focus.ok_or_else(|| {
            t.fail("missing key 'focus_distance' (required when aperture_radius > 0)")
        })?;
        Some(ThinLens {
            aperture_radius: aperture as f32,
            focus_distance: focus as f32,
        })
    } else {
        None
    };
    t.finish()?;
    Ok(CameraDesc {
        eye,
        look_at,
        up,
        fov_y_deg,
        lens,
        clip: None,
    })
}

fn read_background(t: &Tbl, wd: &mut WhittedDesc, base_dir: &Path) -> Result<Background> {
    t.keys(&["color", "top", "bottom", "sky", "map", "scale", "transform"])?;
    if let Some(mv) = t.get("map") {
        // An environment map (docs/scene-format.md): file, scale, and a rotation.
        if let Some(k) = ["color", "top", "bottom", "sky"].iter().find(|k| t.has(k)) {
            return Err(t
                .get(k)
                .expect("present")
                .fail("give either map or color, top and bottom, or sky"));
        }
        let path = base_dir.join(mv.str()?);
        let image = crate::scene::envmap::load_envmap(&path).map_err(|e| mv.fail(e))?;
        let scale = t.get("scale").map_or(Ok(1.0), |v| v.non_negative())? as f32;
        let to_world = match t.get("transform") {
            Some(v) => {
                let m = read_transform(&v)?;
                if m.translation != [0.0; 3] {
                    return Err(v.fail("an environment map takes rotations only (no translate)"));
                }
                m
            }
            None => Affine::IDENTITY,
        };
        let map = crate::scene::envmap::EnvMap {
            file: path,
            image: std::sync::Arc::new(image),
            scale,
            to_world,
        };
        if let Err(e) = map.rotation() {
            let v = t
                .get("transform")
                .expect("only a transform can be no rotation");
            return Err(v.fail(e));
        }
        t.finish()?;
        return Ok(Background::Map(map));
    }
    if let Some(k) = ["scale", "transform"].iter().find(|k| t.has(k)) {
        return Err(t
            .get(k)
            .expect("present")
            .fail("only an environment map (map = \"FILE\") takes this key"));
    }
    if let Some(v) = t.get("sky") {
        let st = v.table()?;
        st.keys(&["color", "exponent", "up"])?;
        let color = st.req("color")?.color(false)?;
        let up = st
            .get("up")
            .map_or(Ok([0.0, 0.0, 1.0]), |u| u.direction())?;
        let l = dv(up).length();
        let sky = Sky {
            color,
            exponent: st.req("exponent")?.non_negative()? as f32,
            up: f32x3(up.map(|c| c / l)),
        };
        st.finish()?;
        if t.get("color").is_some() || t.get("top").is_some() {
            return Err(v.fail("give either sky, color, or top and bottom"));
        }
        wd.sky = Some(sky);
        t.finish()?;
        // The path tracer sees the sky's colour as a constant background.
        return Ok(Background::Constant(color));
    }
    let bg = match (t.get("color"), t.get("top"), t.get("bottom")) {
        (Some(c), None, None) => Background::Constant(c.color(false)?),
        (None, Some(top), Some(bottom)) => Background::Gradient {
            top: top.color(false)?,
            bottom: bottom.color(false)?,
        },
        (Some(c), _, _) => return Err(c.fail("give either color or top and bottom, not both")),
        _ => return Err(t.fail("expected color = [r, g, b], or top and bottom (a gradient)")),
    };
    t.finish()?;
    Ok(bg)
}

const MATERIAL_TYPES: &[&str] = &[
    "diffuse",
    "phong",
    "mirror",
    "dielectric",
    "glossy",
    "conductor",
    "roughconductor",
    "plastic",
    "roughplastic",
    "roughdielectric",
    "thindielectric",
    "emissive",
    "whitted",
];

/// A `whitted` material (docs/scene-format.md): its coefficients, and the Phong material the
/// path tracer uses in its place (k_a·C, k_d·C, specular, exponent; emission k_l·C).
fn read_whitted_material(name: &str, t: &Tbl) -> Result<(MaterialDesc, WhittedMaterial)> {
    t.keys(&[
        "type", "color", "checker", "ka", "kd", "ks", "kt", "kl", "ir", "specular", "exponent",
        "fresnel",
    ])?;
    let coef = |key: &str, default: f64| -> Result<f32> {
        t.get(key)
            .map_or(Ok(default), |v| v.non_negative())
            .map(|x| x as f32)
    };
    let color = t.get("color").map_or(Ok([1.0; 3]), |v| v.color(false))?;
    let checker = match t.get("checker") {
        Some(v) => {
            let c = v.table()?;
            c.keys(&["size", "odd", "even"])?;
            let ch = Checker {
                size: c.req("size")?.positive()? as f32,
                odd: c.req("odd")?.color(false)?,
                even: c.req("even")?.color(false)?,
            };
            c.finish()?;
            Some(ch)
        }
        None => None,
    };
    let kd = coef("kd", 0.0)?;
    let ka = coef("ka", kd as f64)?;
    let kl = coef("kl", 0.0)?;
    let wm = WhittedMaterial {
        color,
        checker,
        ka: [ka; 3],
        kd: [kd; 3],
        ks: [coef("ks", 0.0)?; 3],
        kt: [coef("kt", 0.0)?; 3],
        specular: [coef("specular", 0.0)?; 3],
        exponent: coef("exponent", 1.0)?,
        ior: t.get("ir").map_or(Ok(1.0), |v| v.positive())? as f32,
        fresnel: t.get("fresnel").map_or(Ok(false), |v| v.bool())?,
    };
    t.finish()?;
    let c = checker.map_or(color, |c| c.even);
    let clamp = |k: f32| c.map(|x| (k * x).min(1.0));
    let md = MaterialDesc {
        name: name.to_string(),
        kind: MaterialKind::Phong {
            ambient: clamp(ka),
            diffuse: clamp(kd),
            specular: wm.specular.map(|x| x.min(1.0)),
            exponent: wm.exponent,
        },
        emission: color.map(|x| kl * x),
        two_sided: false,
        emits_both_sides: false,
        textures: Vec::new(),
        perturb: None,
        opacity: None,
    };
    Ok((md, wm))
}

/// A texture given where a colour may be (docs/scene-format.md, "Textures"): an inline table
/// `{ image = "file", filter, wrap, raw, scale, offset }` or `{ checker = [c0, c1], scale,
/// offset }`; (u', v') = (scale_u·u + offset_u, scale_v·v + offset_v).
fn read_texture(v: &Val, base_dir: &Path, images: &mut ImageCache) -> Result<TextureDesc> {
    let t = v.table()?;
    t.keys(&[
        "image", "checker", "filter", "wrap", "raw", "scale", "offset",
    ])?;
    let pair = |key: &str, default: f64| -> Result<[f32; 2]> {
        match t.get(key) {
            None => Ok([default as f32; 2]),
            Some(x) if x.is_number() => Ok([x.finite_f32()?; 2]),
            Some(x) => Ok(x.numbers::<2>("[u, v] (or one number)")?.map(|c| c as f32)),
        }
    };
    let scale = pair("scale", 1.0)?;
    let offset = pair("offset", 0.0)?;
    let to_uv = [[scale[0], 0.0, offset[0]], [0.0, scale[1], offset[1]]];
    if to_uv.iter().flatten().any(|x| !x.is_finite()) {
        return Err(t.fail("scale and offset must be finite in f32"));
    }
    let tex = match (t.get("image"), t.get("checker")) {
        (Some(iv), None) => {
            let file = iv.str()?;
            let filter = match t.get("filter") {
                None => TexFilter::Bilinear,
                Some(f) => match one_of(&f, "filter", &["bilinear", "nearest"])? {
                    "nearest" => TexFilter::Nearest,
                    _ => TexFilter::Bilinear,
                },
            };
            // One mode for both axes, or [u, v]: a mode per axis.
            let mode = |w: &Val| -> Result<TexWrap> {
                Ok(
                    match one_of(w, "wrap mode", &["repeat", "mirror", "clamp"])? {
                        "mirror" => TexWrap::Mirror,
                        "clamp" => TexWrap::Clamp,
                        _ => TexWrap::Repeat,
                    },
                )
            };
            let wrap = match t.get("wrap") {
                None => [TexWrap::Repeat; 2],
                Some(w) if w.is_array() => {
                    let a = w.array()?;
                    if a.len() != 2 {
                        return Err(w.fail(format!(
                            "wrap: expected one mode or [u, v], got {} entries",
                            a.len()
                        )));
                    }
                    [mode(&a[0])?, mode(&a[1])?]
                }
                Some(w) => [mode(&w)?; 2],
            };
            let raw = t.get("raw").map_or(Ok(false), |r| r.bool())?;
            let image = images
                .load(&base_dir.join(file), raw)
                .map_err(|e| iv.fail(e))?;
            TextureDesc::Bitmap {
                image: SharedImage(image),
                filter,
                wrap,
                to_uv,
            }
        }
        (None, Some(cv)) => {
            for key in ["filter", "wrap", "raw"] {
                if let Some(x) = t.get(key) {
                    return Err(x.fail(format!("'{key}' is for image textures only")));
                }
            }
            let items = cv.array()?;
            if items.len() != 2 {
                return Err(cv.expected("two colours [color0, color1]"));
            }
            TextureDesc::Checkerboard {
                color0: items[0].color(true)?,
                color1: items[1].color(true)?,
                to_uv,
            }
        }
        (Some(_), Some(c)) => return Err(c.fail("a texture has 'image' or 'checker', not both")),
        (None, None) => {
            return Err(t.fail("a texture needs 'image = \"file\"' or 'checker = [c0, c1]'"))
        }
    };
    t.finish()?;
    Ok(tex)
}

/// A material's `bump = <texture>` (with `bump_scale`, default 1) or `normal_map = <texture>`
/// (docs/scene-format.md, "Bump and normal maps").
fn read_perturb(t: &Tbl, base_dir: &Path, images: &mut ImageCache) -> Result<Option<Perturb>> {
    match (t.get("bump"), t.get("normal_map")) {
        (Some(_), Some(n)) => Err(n.fail("a material has 'bump' or 'normal_map', not both")),
        (Some(b), None) => {
            let texture = read_texture(&b, base_dir, images)?;
            if !matches!(texture, TextureDesc::Bitmap { .. }) {
                return Err(b.fail(
                    "a bump map must be an image texture (its gradient is the \
                                   bilinear image's)",
                ));
            }
            let scale = t.get("bump_scale").map_or(Ok(1.0), |v| v.finite_f32())?;
            Ok(Some(Perturb::Bump { texture, scale }))
        }
        (None, Some(n)) => {
            if let Some(s) = t.get("bump_scale") {
                return Err(s.fail("'bump_scale' needs a 'bump' texture"));
            }
            Ok(Some(Perturb::Normal {
                texture: read_texture(&n, base_dir, images)?,
            }))
        }
        (None, None) => match t.get("bump_scale") {
            Some(s) => Err(s.fail("'bump_scale' needs a 'bump' texture")),
            None => Ok(None),
        },
    }
}

/// A material's `opacity = value | <texture>` (docs/scene-format.md, "Alpha masks"): a number
/// in [0, 1] or a texture whose luminance is the opacity; 1 (or absent) = opaque.
fn read_opacity(t: &Tbl, base_dir: &Path, images: &mut ImageCache) -> Result<Option<Opacity>> {
    let Some(v) = t.get("opacity") else {
        return Ok(None);
    };
    if v.is_table() {
        let texture = read_texture(&v, base_dir, images)?;
        return Ok(Some(Opacity::Texture {
            texture,
            scale: 1.0,
        }));
    }
    let a = v.finite_where("an opacity in [0, 1] or a texture", |x| {
        (0.0..=1.0).contains(&x)
    })? as f32;
    Ok((a < 1.0).then_some(Opacity::Value(a)))
}

/// A microfacet BSDF's roughness: `distribution` ("beckmann", Mitsuba's default, or "ggx")
/// and `alpha` (default 0.1, as Mitsuba), or with `anisotropic` both `alpha_u` and `alpha_v`
/// instead; each α in (0, 1]. Returns (α_u, α_v, beckmann).
fn microfacet(t: &Tbl, anisotropic: bool) -> Result<(f32, f32, bool)> {
    let beckmann = match t.get("distribution") {
        Some(v) => one_of(&v, "microfacet distribution", &["beckmann", "ggx"])? == "beckmann",
        None => true,
    };
    let alpha = |v: Val| -> Result<f32> {
        Ok(v.finite_where("a roughness α in (0, 1]", |x| x > 0.0 && x <= 1.0)? as f32)
    };
    let (u, v) = (t.get("alpha_u"), t.get("alpha_v"));
    if anisotropic && (u.is_some() || v.is_some()) {
        if let Some(a) = t.get("alpha") {
            return Err(a.fail("give either 'alpha' or 'alpha_u' and 'alpha_v', not both"));
        }
        let (au, av) = (alpha(t.req("alpha_u")?)?, alpha(t.req("alpha_v")?)?);
        return Ok((au, av, beckmann));
    }
    let a = t.get("alpha").map_or(Ok(0.1), alpha)?;
    Ok((a, a, beckmann))
}

/// A conductor's complex IOR (η, k) relative to the outside: `eta` and `k` (colours, default
/// 0 and 1 when one of them is given), or `metal`, one of Mitsuba's named conductors ("Au",
/// "Cu", …; default "none", a perfect mirror), not both.
fn conductor_ior(t: &Tbl) -> Result<([f32; 3], [f32; 3])> {
    use super::mitsuba::spectrum::{named_conductor, NAMED_CONDUCTORS};
    let (eta, k) = (t.get("eta"), t.get("k"));
    if eta.is_some() || k.is_some() {
        if let Some(m) = t.get("metal") {
            return Err(m.fail("give either 'metal' or 'eta' and 'k', not both"));
        }
        let eta = eta.map_or(Ok([0.0; 3]), |v| v.color(false))?;
        let k = k.map_or(Ok([1.0; 3]), |v| v.color(false))?;
        return Ok((eta, k));
    }
    let (name, at) = match t.get("metal") {
        Some(v) => (v.str()?, Some(v)),
        None => ("none", None),
    };
    let Some((eta, k)) = named_conductor(name) else {
        let known: Vec<&str> = NAMED_CONDUCTORS.iter().map(|c| c.0).collect();
        let msg = format!("unknown metal {name:?} (known: {})", known.join(", "));
        return Err(at.map_or_else(|| t.fail(msg.clone()), |v| v.fail(msg.clone())));
    };
    let f = |c: [f64; 3]| c.map(|x| x as f32);
    Ok((f(eta), f(k)))
}

fn read_material(
    name: &str,
    t: &Tbl,
    base_dir: &Path,
    images: &mut ImageCache,
) -> Result<(MaterialDesc, Option<WhittedMaterial>)> {
    let kind_v = t.req("type")?;
    let kind = one_of(&kind_v, "material type", MATERIAL_TYPES)?;
    if kind == "whitted" {
        return read_whitted_material(name, t).map(|(m, w)| (m, Some(w)));
    }
    let own: &[&str] = match kind {
        "diffuse" | "mirror" => &["reflectance"],
        "phong" => &["ambient", "diffuse", "specular", "exponent"],
        "dielectric" => &["ior", "ext_ior"],
        "glossy" => &["reflectance", "roughness"],
        "conductor" => &["metal", "eta", "k", "specular"],
        "roughconductor" => &[
            "metal",
            "eta",
            "k",
            "specular",
            "distribution",
            "alpha",
            "alpha_u",
            "alpha_v",
        ],
        "plastic" => &["diffuse", "specular", "ior", "ext_ior", "nonlinear"],
        "roughplastic" => &[
            "diffuse",
            "specular",
            "ior",
            "ext_ior",
            "nonlinear",
            "distribution",
            "alpha",
        ],
        "roughdielectric" => &[
            "ior",
            "ext_ior",
            "specular_reflectance",
            "specular_transmittance",
            "distribution",
            "alpha",
            "alpha_u",
            "alpha_v",
        ],
        "thindielectric" => &[
            "ior",
            "ext_ior",
            "specular_reflectance",
            "specular_transmittance",
        ],
        _ => &[],
    };
    let keys: Vec<&str> = ["type"]
        .iter()
        .chain(own)
        .chain(&[
            "emission",
            "two_sided",
            "bump",
            "bump_scale",
            "normal_map",
            "opacity",
        ])
        .copied()
        .collect();
    t.keys(&keys)?;
    let perturb = read_perturb(t, base_dir, images)?;
    let opacity = read_opacity(t, base_dir, images)?;
    let reflectance = |key: &str| {
        let v = t.req(key)?;
        if v.is_table() {
            return Err(v.fail(
                "a texture here is not supported (textures give a diffuse material's \
                 reflectance)",
            ));
        }
        v.color(true)
    };
    // A reflectance with a default (the Mitsuba BSDFs' optional colours).
    let reflectance_or = |key: &str, default: f32| {
        if t.get(key).is_none() {
            return Ok([default; 3]);
        }
        reflectance(key)
    };
    // The relative IOR (inside over outside) of the Mitsuba BSDFs: `ior` (`default`, or
    // required when None) over `ext_ior` (default 1).
    let eta = |default: Option<f64>| -> Result<f32> {
        let ior = match (t.get("ior"), default) {
            (Some(v), _) => v.positive()?,
            (None, Some(d)) => d,
            (None, None) => t.req("ior")?.positive()?,
        };
        let ext = t.get("ext_ior").map_or(Ok(1.0), |v| v.positive())?;
        Ok((ior / ext) as f32)
    };
    let mut textures = Vec::new();
    let kind = match kind {
        "conductor" | "roughconductor" => {
            let (eta, k) = conductor_ior(t)?;
            let specular = reflectance_or("specular", 1.0)?;
            if kind == "conductor" {
                MaterialKind::Conductor { eta, k, specular }
            } else {
                let (alpha_u, alpha_v, beckmann) = microfacet(t, true)?;
                MaterialKind::RoughConductor {
                    eta,
                    k,
                    specular,
                    alpha_u,
                    alpha_v,
                    beckmann,
                }
            }
        }
        "plastic" | "roughplastic" => {
            let diffuse = reflectance_or("diffuse", 0.5)?;
            let specular = reflectance_or("specular", 1.0)?;
            let eta = eta(Some(1.49))?;
            let nonlinear = t.get("nonlinear").map_or(Ok(false), |v| v.bool())?;
            if kind == "plastic" {
                MaterialKind::Plastic {
                    diffuse,
                    specular,
                    eta,
                    nonlinear,
                }
            } else {
                let (alpha, _, beckmann) = microfacet(t, false)?;
                MaterialKind::RoughPlastic {
                    diffuse,
                    specular,
                    eta,
                    nonlinear,
                    alpha,
                    beckmann,
                }
            }
        }
        "roughdielectric" | "thindielectric" => {
            let eta = eta(None)?;
            let specular_r = reflectance_or("specular_reflectance", 1.0)?;
            let specular_t = reflectance_or("specular_transmittance", 1.0)?;
            if kind == "thindielectric" {
                MaterialKind::ThinDielectric {
                    eta,
                    specular_r,
                    specular_t,
                }
            } else {
                let (alpha_u, alpha_v, beckmann) = microfacet(t, true)?;
                MaterialKind::RoughDielectric {
                    eta,
                    alpha_u,
                    alpha_v,
                    beckmann,
                    specular_r,
                    specular_t,
                }
            }
        }
        "diffuse" => {
            let v = t.req("reflectance")?;
            let reflectance = if v.is_table() {
                let texture = read_texture(&v, base_dir, images)?;
                let mean = texture.mean();
                textures.push(MaterialTexture {
                    slot: TexSlot::Reflectance,
                    texture,
                });
                mean
            } else {
                v.color(true)?
            };
            MaterialKind::Diffuse { reflectance }
        }
        "phong" => {
            let diffuse = reflectance("diffuse")?;
            MaterialKind::Phong {
                ambient: t.get("ambient").map_or(Ok(diffuse), |v| v.color(true))?,
                diffuse,
                specular: reflectance("specular")?,
                exponent: t.req("exponent")?.non_negative()? as f32,
            }
        }
        "mirror" => MaterialKind::Mirror {
            reflectance: t
                .get("reflectance")
                .map_or(Ok([1.0; 3]), |v| v.color(true))?,
        },
        "dielectric" => MaterialKind::Dielectric {
            ior: t.req("ior")?.positive()? as f32,
            ext_ior: t.get("ext_ior").map_or(Ok(1.0), |v| v.positive())? as f32,
        },
        "glossy" => MaterialKind::Glossy {
            reflectance: reflectance("reflectance")?,
            roughness: t
                .req("roughness")?
                .finite_where("a roughness in (0, 1]", |x| x > 0.0 && x <= 1.0)?
                as f32,
        },
        _ => MaterialKind::Emissive,
    };
    let emission = match t.get("emission") {
        Some(v) => {
            let e = v.color(false)?;
            if kind == MaterialKind::Emissive && e == [0.0; 3] {
                return Err(v.expected("a non-zero emission for an emissive material"));
            }
            e
        }
        None if kind == MaterialKind::Emissive => return Err(t.fail("missing key 'emission'")),
        None => [0.0; 3],
    };
    let two_sided = t.get("two_sided").map_or(Ok(false), |v| v.bool())?;
    if perturb.is_some() && kind.transmits() {
        let key = t
            .get("bump")
            .or_else(|| t.get("normal_map"))
            .expect("one of them");
        return Err(key.fail("bump and normal maps are for reflecting materials, not dielectrics"));
    }
    t.finish()?;
    Ok((
        MaterialDesc {
            name: name.to_string(),
            kind,
            emission,
            two_sided,
            emits_both_sides: two_sided,
            textures,
            perturb,
            opacity,
        },
        None,
    ))
}

const SHAPE_TYPES: &[&str] = &[
    "sdf",
    "sphere",
    "ellipsoid",
    "plane",
    "disk",
    "cylinder",
    "cone",
    "box",
    "polygon",
    "quad",
    "triangles",
    "mesh",
];

/// An SDF shape's operations (`[[shapes]] type = "sdf"`, docs/scene-format.md).
const SDF_OPS: &[&str] = &[
    "sphere",
    "box",
    "slab_box",
    "round_box",
    "capsule",
    "torus",
    "plane",
    "glyphs",
    "union",
    "intersection",
    "difference",
    "smooth_union",
    "complement",
];

/// `type = "sdf"`: a postfix `program` of operation tables, march parameters, and
/// `part_materials` (material names by part id).
fn read_sdf(
    t: &Tbl,
    materials: &[MaterialDesc],
    material_index: &HashMap<String, usize>,
) -> Result<Geometry> {
    use crate::scene::sdf::SdfShape;
    use luch_kernels::sdf::{Arc as SdfArc, Domain, Exhaust, MarchParams, SdfNode, SdfOp};
    let mut march = MarchParams::default();
    if let Some(v) = t.get("hit_eps") {
        march.hit_eps = v.positive()? as f32;
    }
    if let Some(v) = t.get("max_steps") {
        let n = v.int()?;
        if !(1..=1_000_000).contains(&n) {
            return Err(v.expected("an integer in 1..=1000000"));
        }
        march.max_steps = n as u32;
    }
    if let Some(v) = t.get("exhaust") {
        march.exhaust = match one_of(&v, "exhaust", &["miss", "hit"])? {
            "hit" => Exhaust::Hit,
            _ => Exhaust::Miss,
        };
    }
    let normal_h = match t.get("normal_step") {
        Some(v) => v.positive()? as f32,
        None => march.hit_eps,
    };
    let mut shape = SdfShape {
        nodes: Vec::new(),
        segments: Vec::new(),
        arcs: Vec::new(),
        march,
        normal_h,
        part_materials: Vec::new(),
    };
    if let Some(v) = t.get("part_materials") {
        for m in v.array()? {
            let name = m.str()?;
            let k = material_index.get(name).copied().ok_or_else(|| {
                m.fail(format!(
                    "unknown material {name:?} (defined: {})",
                    materials
                        .iter()
                        .take(20)
                        .map(|m| m.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })?;
            shape.part_materials.push(k as u32);
        }
    }
    let prog = t.req("program")?;
    let f3 = |v: [f64; 3]| v.map(|x| x as f32);
    for nv in prog.array()? {
        let n = nv.table()?;
        let opv = n.req("op")?;
        let op = one_of(&opv, "sdf op", SDF_OPS)?;
        let own: &[&str] = match op {
            "sphere" => &["radius"],
            "box" => &["half"],
            "slab_box" => &["min", "max"],
            "round_box" => &["half", "radius"],
            "capsule" => &["a", "b", "radius"],
            "torus" => &["major", "minor"],
            "plane" => &["normal", "offset"],
            "glyphs" => &["segments", "arcs", "radius"],
            "smooth_union" => &["k"],
            _ => &[],
        };
        let prim = !matches!(
            op,
            "union" | "intersection" | "difference" | "smooth_union" | "complement"
        );
        let common: &[&str] = if prim {
            &["op", "center", "repeat", "part"]
        } else {
            &["op"]
        };
        let keys: Vec<&str> = common.iter().chain(own).copied().collect();
        n.keys(&keys)?;
        let pos = |k: &str| -> Result<f32> { Ok(n.req(k)?.positive()? as f32) };
        let sdf_op = match op {
            "sphere" => SdfOp::Sphere {
                radius: pos("radius")?,
            },
            "box" => SdfOp::Box {
                half: f3(n.req("half")?.vec3()?),
            },
            "slab_box" => {
                let lo = f3(n.req("min")?.vec3()?);
                let hv = n.req("max")?;
                let hi = f3(hv.vec3()?);
                if (0..3).any(|k| hi[k] < lo[k]) {
                    return Err(hv.fail("max must be >= min in every coordinate"));
                }
                SdfOp::SlabBox { lo, hi }
            }
            "round_box" => SdfOp::RoundBox {
                half: f3(n.req("half")?.vec3()?),
                radius: n.req("radius")?.non_negative()? as f32,
            },
            "capsule" => SdfOp::Capsule {
                a: f3(n.req("a")?.vec3()?),
                b: f3(n.req("b")?.vec3()?),
                radius: pos("radius")?,
            },
            "torus" => SdfOp::Torus {
                major: pos("major")?,
                minor: pos("minor")?,
            },
            "plane" => SdfOp::Plane {
                normal: f3(n.req("normal")?.direction()?),
                h: n.get("offset").map_or(Ok(0.0), |v| v.finite())? as f32,
            },
            "glyphs" => {
                let first = shape.segments.len() as u32;
                let arc_first = shape.arcs.len() as u32;
                if let Some(sv) = n.get("segments") {
                    for g in sv.array()? {
                        shape
                            .segments
                            .push(g.numbers::<4>("[x0, y0, x1, y1]")?.map(|x| x as f32));
                    }
                }
                if let Some(av) = n.get("arcs") {
                    for a in av.array()? {
                        let [cx, cy, r, side] =
                            a.numbers::<4>("[cx, cy, radius, side (+1 or -1)]")?;
                        if r < 0.0 || (side != 1.0 && side != -1.0) {
                            return Err(a.expected("[cx, cy, radius >= 0, side +1 or -1]"));
                        }
                        shape.arcs.push(SdfArc {
                            center: [cx as f32, cy as f32],
                            radius: r as f32,
                            side: side as f32,
                        });
                    }
                }
                let count = shape.segments.len() as u32 - first;
                let arc_count = shape.arcs.len() as u32 - arc_first;
                if count + arc_count == 0 {
                    return Err(n.fail("glyphs: needs segments or arcs"));
                }
                SdfOp::Glyphs {
                    first,
                    count,
                    arc_first,
                    arc_count,
                    radius: n.req("radius")?.non_negative()? as f32,
                }
            }
            "union" => SdfOp::Union,
            "intersection" => SdfOp::Intersection,
            "difference" => SdfOp::Difference,
            "smooth_union" => SdfOp::SmoothUnion { k: pos("k")? },
            _ => SdfOp::Complement,
        };
        let mut node = SdfNode::prim(sdf_op, 0);
        if prim {
            let mut d = Domain::IDENTITY;
            if let Some(v) = n.get("center") {
                d.origin = f3(v.vec3()?);
            }
            if let Some(v) = n.get("repeat") {
                let r = v.vec3()?;
                if r.iter().any(|&x| x < 0.0) {
                    return Err(v.expected("3 periods >= 0 (0 = no repeat)"));
                }
                d.repeat = f3(r);
            }
            node.domain = d;
            if let Some(v) = n.get("part") {
                let k = v.int()?;
                if !(0..=u32::MAX as i64).contains(&k) {
                    return Err(v.expected("a part id >= 0"));
                }
                node.material = k as u32;
            }
        }
        shape.nodes.push(node);
    }
    shape.check().map_err(|e| prog.fail(e))?;
    Ok(Geometry::Sdf(Box::new(shape)))
}

/// Planarity tolerance of polygons, relative to their diameter.
pub const POLYGON_PLANARITY: f64 = 1e-5;

fn read_shape(
    t: &Tbl,
    index: usize,
    materials: &[MaterialDesc],
    material_index: &HashMap<String, usize>,
    base_dir: &Path,
) -> Result<(ShapeDesc, Option<MeshFaces>)> {
    let kind_v = t.req("type")?;
    let kind = one_of(&kind_v, "shape type", SHAPE_TYPES)?;
    let own: &[&str] = match kind {
        "sdf" => &[
            "program",
            "hit_eps",
            "max_steps",
            "exhaust",
            "normal_step",
            "part_materials",
        ],
        "sphere" => &["center", "radius"],
        "ellipsoid" => &["center", "radii"],
        "plane" => &["point", "normal"],
        "disk" => &["center", "normal", "radius"],
        "cylinder" => &["base", "top", "radius", "caps"],
        "cone" => &["base", "top", "radius", "top_radius", "caps"],
        "box" => &["min", "max"],
        "polygon" => &["vertices"],
        "quad" => &["corner", "edge1", "edge2"],
        "triangles" => &["vertices", "indices", "normals", "shading"],
        _ => &["file", "shading", "mtl", "flip_tex_coords"],
    };
    let keys: Vec<&str> = ["type"]
        .iter()
        .chain(own)
        .chain(&["material", "name", "transform"])
        .copied()
        .collect();
    t.keys(&keys)?;
    let name = match t.get("name") {
        Some(v) => v.str()?.to_string(),
        None => format!("shapes[{index}]"),
    };
    // A mesh file with per-face materials (OBJ usemtl) may leave `material` out: it is then
    // needed only by faces before the first usemtl (checked once the file is read).
    let material = match t.get("material") {
        None if kind == "mesh" => None,
        _ => Some(read_shape_material(t, materials, material_index)?),
    };
    let user = match t.get("transform") {
        Some(v) => Some((read_transform(&v)?, v)),
        None => None,
    };
    let vec3 = |key: &str| t.req(key)?.vec3();
    let dir = |key: &str| t.req(key)?.direction();
    let positive = |key: &str| t.req(key)?.positive();
    let mut faces = None;
    let (geometry, placement) = match kind {
        "sdf" => (read_sdf(t, materials, material_index)?, Affine::IDENTITY),
        "sphere" => {
            let c = vec3("center")?;
            let r = positive("radius")?;
            (Geometry::Sphere, place(c, diag([r, r, r])))
        }
        "ellipsoid" => {
            let c = vec3("center")?;
            let rv = t.req("radii")?;
            let r = rv.vec3()?;
            if r.iter().any(|&x| x <= 0.0) {
                return Err(rv.expected("3 positive radii [rx, ry, rz]"));
            }
            (Geometry::Sphere, place(c, diag(r)))
        }
        "plane" => {
            let p = vec3("point")?;
            let n = dir("normal")?;
            (Geometry::Plane, place(p, frame(n)))
        }
        "disk" => {
            let c = vec3("center")?;
            let n = dir("normal")?;
            let r = positive("radius")?;
            (Geometry::Disk, place(c, mul(frame(n), diag([r, r, 1.0]))))
        }
        "cylinder" | "cone" => {
            let b = vec3("base")?;
            let topv = t.req("top")?;
            let axis = dv(topv.vec3()?) - dv(b);
            let h = axis.length();
            if h == 0.0 {
                return Err(topv.fail("top must differ from base"));
            }
            let r0 = t.req("radius")?;
            let (r0, r1) = if kind == "cylinder" {
                let r = r0.positive()?;
                (r, r)
            } else {
                let r0v = r0;
                let r0 = r0v.non_negative()?;
                let r1 = t.get("top_radius").map_or(Ok(0.0), |v| v.non_negative())?;
                if r0 == 0.0 && r1 == 0.0 {
                    return Err(r0v.fail("radius and top_radius cannot both be zero"));
                }
                (r0, r1)
            };
            let (bottom, top) = match t.get("caps") {
                None => (true, true),
                Some(v) if !matches!(v.value(), toml::Value::Str(_)) => {
                    let b = v
                        .bool()
                        .map_err(|_| v.expected("true, false, \"bottom\" or \"top\""))?;
                    (b, b)
                }
                Some(v) => match v.str()? {
                    "bottom" => (true, false),
                    "top" => (false, true),
                    _ => return Err(v.expected("true, false, \"bottom\" or \"top\"")),
                },
            };
            let geometry = Geometry::Cone {
                r0: r0 as f32,
                r1: r1 as f32,
                // A cap of radius zero is a point: there is nothing to close.
                cap_bottom: bottom && r0 > 0.0,
                cap_top: top && r1 > 0.0,
            };
            let axis = (axis / h).to_array();
            (geometry, place(b, mul(frame(axis), diag([1.0, 1.0, h]))))
        }
        "box" => {
            let lo = vec3("min")?;
            let hv = t.req("max")?;
            let hi = hv.vec3()?;
            if (0..3).any(|k| hi[k] <= lo[k]) {
                return Err(hv.fail("max must exceed min in every coordinate"));
            }
            let c = [0, 1, 2].map(|k| 0.5 * (lo[k] + hi[k]));
            let half = [0, 1, 2].map(|k| 0.5 * (hi[k] - lo[k]));
            (Geometry::Box, place(c, diag(half)))
        }
        "polygon" => read_polygon(&t.req("vertices")?)?,
        "quad" => {
            let c = vec3("corner")?;
            let e1 = vec3("edge1")?;
            let e2v = t.req("edge2")?;
            let e2 = e2v.vec3()?;
            if dv(e1).cross(dv(e2)).length() == 0.0 {
                return Err(e2v.fail("degenerate quad: edge1 and edge2 are parallel or zero"));
            }
            let (cv, e1, e2) = (dv(c), dv(e1), dv(e2));
            let p = [cv, cv + e1, cv + e1 + e2, cv + e2].map(|q| q.to_array());
            let tris = Geometry::Triangles {
                positions: p.iter().map(|&q| f32x3(q)).collect(),
                triangles: vec![[0, 1, 2], [0, 2, 3]],
                normals: None,
                // The quad's corner → (0,0), corner + edge1 → (1,0), … (as Mitsuba's
                // rectangle).
                tangents: None,
                uvs: Some(vec![
                    [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
                    [[0.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
                ]),
                source: "inline".into(),
            };
            (tris, Affine::IDENTITY)
        }
        "triangles" => (read_triangles(t)?, Affine::IDENTITY),
        _ => {
            let fv = t.req("file")?;
            let spec = fv.str()?;
            let path = if spec.starts_with("builtin:") {
                spec.to_string()
            } else {
                base_dir.join(spec).to_string_lossy().into_owned()
            };
            let mut mesh =
                load_mesh(&path).map_err(|e| fv.fail(format!("cannot load mesh: {e}")))?;
            for w in &mesh.warnings {
                eprintln!("luch: warning: {w}");
            }
            // Per-face materials unless `mtl = false`.
            let use_mtl = match t.get("mtl") {
                Some(v) => v.bool()?,
                None => true,
            };
            let file_faces = mesh
                .materials
                .take()
                .filter(|f| use_mtl && !f.names.is_empty());
            if file_faces.is_none() && material.is_none() {
                return Err(
                    t.fail("a shape needs a `material` (its mesh file assigns none with usemtl)")
                );
            }
            faces = file_faces.map(|f| MeshFaces {
                faces: f,
                mesh_file: path.clone(),
                shape_material: material,
            });
            let smooth = match t.get("shading") {
                Some(v) => one_of(&v, "shading", &["flat", "smooth"])? == "smooth",
                None => mesh.normals.is_some(),
            };
            let mut normals = if smooth { mesh.normals } else { None };
            if let Some(ns) = normals.as_mut() {
                // A zero normal in the file (an exporter's placeholder for "none") cannot be
                // normalised: the vertex takes the faces' average normal instead, and the file
                // is named (issue 19 item 12: the error used to name neither file nor vertex).
                let zero: Vec<usize> = (0..ns.len())
                    .filter(|&i| ns[i].iter().all(|&c| c == 0.0))
                    .collect();
                if !zero.is_empty() {
                    let computed = smooth_normals(&mesh.positions, &mesh.triangles);
                    for &i in &zero {
                        ns[i] = computed[i];
                    }
                    // Only vertices a triangle uses are worth a word: an OBJ's unused vertex
                    // (a UV sphere's spare pole copies) gets a zero normal from the loader
                    // and is never shaded.
                    let mut used = vec![false; ns.len()];
                    for t in &mesh.triangles {
                        for &v in t {
                            if let Some(u) = used.get_mut(v as usize) {
                                *u = true;
                            }
                        }
                    }
                    let shaded: Vec<usize> = zero.into_iter().filter(|&i| used[i]).collect();
                    if let Some(&first) = shaded.first() {
                        eprintln!(
                            "luch: warning: {path}: {} vertex normal(s) are (0, 0, 0) (first: \
                             vertex {first} of the loaded mesh); they take the average normal \
                             of their faces",
                            shaded.len()
                        );
                    }
                }
            }
            let tris = Geometry::Triangles {
                positions: mesh.positions,
                triangles: mesh.triangles,
                normals,
                tangents: None,
                uvs: {
                    // OBJ and PLY put v = 0 at the image's bottom, luch's (Mitsuba's) images
                    // at the top: v → 1 − v unless `flip_tex_coords = false` (Mitsuba's
                    // option and default).
                    let flip = match t.get("flip_tex_coords") {
                        Some(v) => v.bool()?,
                        None => true,
                    };
                    let mut uvs = mesh.uvs;
                    if flip {
                        for c in uvs.iter_mut().flatten().flatten() {
                            c[1] = 1.0 - c[1];
                        }
                    }
                    uvs
                },
                source: spec.to_string(),
            };
            // `smooth` without normals in the file: computed after the transform, below.
            let tris = if smooth { mark_smooth(tris) } else { tris };
            (tris, Affine::IDENTITY)
        }
    };
    let (to_world, at) = match &user {
        Some((m, v)) => (m.then_after(&placement), Some(v)),
        None => (placement, None),
    };
    let singular = |msg: &str| match at {
        Some(v) => v.fail(msg),
        None => t.fail(msg),
    };
    if to_world.inverse_linear().is_none() {
        return Err(singular(
            "the shape's transform is singular (not invertible)",
        ));
    }
    let (geometry, to_world) = match geometry {
        Geometry::Triangles {
            positions,
            triangles,
            normals,
            uvs,
            tangents,
            source,
        } => {
            let g = bake(
                positions, triangles, normals, uvs, tangents, source, &to_world,
            )
            .ok_or_else(|| singular("a transformed vertex or normal is not finite in f32"))?;
            (g, Affine::IDENTITY)
        }
        g => (g, to_world),
    };
    t.finish()?;
    Ok((
        ShapeDesc {
            name,
            // A mesh whose faces all come with their own material needs none (resolved later).
            material: material.unwrap_or(NO_MATERIAL),
            geometry,
            to_world,
            flip_normals: false,
        },
        faces,
    ))
}

/// A mesh shape's per-face materials, to resolve against its material libraries.
struct MeshFaces {
    faces: FaceMaterials,
    mesh_file: String,
    /// The shape's `material`, for faces before the first `usemtl`.
    shape_material: Option<u32>,
}

/// MTL libraries read so far (by path) and the materials made from them (by library and
/// name), so that shapes sharing a library share its materials.
#[derive(Default)]
struct MtlMaterials {
    libraries: HashMap<PathBuf, crate::scene::format::mtl::MtlLibrary>,
    made: HashMap<(PathBuf, String), u32>,
}

impl MtlMaterials {
    /// The material index of each triangle of `f`'s mesh: a material the scene file defines
    /// under the same name wins (a way to override an MTL material); else the first library
    /// (in `mtllib` order) that defines the name.
    fn resolve(
        &mut self,
        f: &MeshFaces,
        materials: &mut Vec<MaterialDesc>,
        material_index: &mut HashMap<String, usize>,
        images: &mut ImageCache,
        at: &Val,
    ) -> Result<Vec<u32>> {
        let file = &f.mesh_file;
        let dir = Path::new(file).parent().unwrap_or(Path::new("."));
        let mut libs = Vec::new();
        for (lib, line) in &f.faces.libraries {
            let path = dir.join(lib);
            if !self.libraries.contains_key(&path) {
                let bytes = crate::io::input::read_input(&path, crate::io::input::MAX_SCENE_BYTES)
                    .map_err(|e| {
                        at.fail(format!(
                            "{file}: line {line}: mtllib {lib}: cannot read {}: {e}",
                            path.display()
                        ))
                    })?;
                let parsed = crate::scene::format::mtl::parse(&path.to_string_lossy(), &bytes)
                    .map_err(|e| at.fail(format!("{file}: line {line}: mtllib {lib}: {e}")))?;
                for w in &parsed.warnings {
                    eprintln!("luch: warning: {w}");
                }
                self.libraries.insert(path.clone(), parsed);
            }
            libs.push(path);
        }
        let mut index = Vec::with_capacity(f.faces.names.len());
        for (name, line) in f.faces.names.iter().zip(&f.faces.first_use_line) {
            if let Some(&k) = material_index.get(name) {
                index.push(k as u32);
                continue;
            }
            let Some(lib) = libs.iter().find(|l| self.libraries[*l].get(name).is_some()) else {
                let searched = if libs.is_empty() {
                    "the file has no mtllib".to_string()
                } else {
                    format!(
                        "not in {}",
                        f.faces
                            .libraries
                            .iter()
                            .map(|(l, _)| l.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    )
                };
                return Err(at.fail(format!(
                    "{file}: line {line}: usemtl {name}: no such material ({searched}; or \
                     define [materials.{name:?}] in the scene file)"
                )));
            };
            let key = (lib.clone(), name.clone());
            let k = match self.made.get(&key) {
                Some(&k) => k,
                None => {
                    let m = self.libraries[lib].get(name).expect("found above");
                    let mut desc = m.to_material(name.clone());
                    attach_mtl_maps(m, &mut desc, lib, images)
                        .map_err(|e| at.fail(format!("{file}: usemtl {name}: {e}")))?;
                    let k = materials.len() as u32;
                    materials.push(desc);
                    self.made.insert(key, k);
                    k
                }
            };
            index.push(k);
        }
        f.faces
            .per_triangle
            .iter()
            .enumerate()
            .map(|(t, &m)| {
                if m == crate::scene::mesh::NO_MATERIAL {
                    f.shape_material.ok_or_else(|| {
                        at.fail(format!(
                            "{file}: triangle {t} comes before any usemtl: give the shape a \
                             `material` for such faces"
                        ))
                    })
                } else {
                    Ok(index[m as usize])
                }
            })
            .collect()
    }
}

/// An MTL material's `map_Kd` (the diffuse colour: `diffuse`, the plastic's diffuse) and
/// `map_Ks` (the specular colour: plastics, conductors) as bitmap textures, read relative to
/// the library; the image replaces the constant (whose slot then holds the image's mean).
/// A map whose material has no such colour (a dielectric's `map_Kd`) is warned about.
fn attach_mtl_maps(
    m: &crate::scene::format::mtl::MtlMaterial,
    desc: &mut MaterialDesc,
    lib: &Path,
    images: &mut ImageCache,
) -> std::result::Result<(), String> {
    use crate::scene::desc::{MaterialTexture, SharedImage, TexFilter, TexSlot, TexWrap};
    let dir = lib.parent().unwrap_or(Path::new("."));
    for (map, slot) in [
        (&m.map_kd, TexSlot::Reflectance),
        (&m.map_ks, TexSlot::Specular),
    ] {
        let Some(map) = map else { continue };
        let takes = match (&mut desc.kind, slot) {
            (MaterialKind::Diffuse { reflectance: c }, TexSlot::Reflectance)
            | (MaterialKind::RoughPlastic { diffuse: c, .. }, TexSlot::Reflectance)
            | (MaterialKind::RoughPlastic { specular: c, .. }, TexSlot::Specular)
            | (MaterialKind::Conductor { specular: c, .. }, TexSlot::Specular)
            | (MaterialKind::RoughConductor { specular: c, .. }, TexSlot::Specular) => Some(c),
            _ => None,
        };
        let Some(constant) = takes else {
            eprintln!(
                "luch: warning: {}: line {}: {} {}: the material ({}) has no such colour; ignored",
                lib.display(),
                map.line,
                if slot == TexSlot::Reflectance {
                    "map_Kd"
                } else {
                    "map_Ks"
                },
                map.file,
                m.name
            );
            continue;
        };
        let path = dir.join(&map.file);
        let image = images.load(&path, false).map_err(|e| {
            format!(
                "{}: line {}: cannot use texture {}: {e}",
                lib.display(),
                map.line,
                path.display()
            )
        })?;
        let texture = TextureDesc::Bitmap {
            image: SharedImage(image),
            filter: TexFilter::Bilinear,
            wrap: [if map.clamp {
                TexWrap::Clamp
            } else {
                TexWrap::Repeat
            }; 2],
            to_uv: [
                [map.scale[0], 0.0, map.offset[0]],
                [0.0, map.scale[1], map.offset[1]],
            ],
        };
        *constant = texture.mean();
        desc.textures.push(MaterialTexture { slot, texture });
    }
    let to_uv = |map: &crate::scene::format::mtl::MtlMap| {
        [
            [map.scale[0], 0.0, map.offset[0]],
            [0.0, map.scale[1], map.offset[1]],
        ]
    };
    let wrap = |map: &crate::scene::format::mtl::MtlMap| {
        [if map.clamp {
            TexWrap::Clamp
        } else {
            TexWrap::Repeat
        }; 2]
    };
    let cannot = |map: &crate::scene::format::mtl::MtlMap, path: &Path, e: String| {
        format!(
            "{}: line {}: cannot use texture {}: {e}",
            lib.display(),
            map.line,
            path.display()
        )
    };
    // `map_d`: the opacity is d times the image's alpha channel (or, without one, its raw
    // luminance); glass ignores it as it ignores d.
    if let Some(map) = &m.map_d {
        if desc.kind.transmits() {
            eprintln!(
                "luch: warning: {}: line {}: map_d {} on a transmitting material ({}) is \
                 ignored",
                lib.display(),
                map.line,
                map.file,
                m.name
            );
        } else {
            let path = dir.join(&map.file);
            let image = images
                .load_opacity(&path)
                .map_err(|e| cannot(map, &path, e))?;
            desc.opacity = Some(crate::scene::desc::Opacity::Texture {
                texture: TextureDesc::Bitmap {
                    image: SharedImage(image),
                    filter: TexFilter::Bilinear,
                    wrap: wrap(map),
                    to_uv: to_uv(map),
                },
                scale: m.dissolve,
            });
        }
    }
    // `map_Ns`: the exponent is Ns times the image's raw luminance t, so the roughness is
    // α = √(2/(Ns·t + 2)) (`alpha_of_exponent`), baked per texel into an α image and looked
    // up bilinearly. Only the rough conductor takes a roughness texture; elsewhere the
    // constant Ns is used, with a warning.
    if let Some(map) = &m.map_ns {
        if let MaterialKind::RoughConductor {
            alpha_u, alpha_v, ..
        } = &mut desc.kind
        {
            let path = dir.join(&map.file);
            let raw = images
                .load(&path, true)
                .map_err(|e| cannot(map, &path, e))?;
            let ns = m.ns.unwrap_or(0.0);
            let mut texels = Vec::with_capacity((raw.width * raw.height) as usize);
            for y in 0..raw.height {
                for x in 0..raw.width {
                    let t = crate::scene::image::luminance(raw.texel(x, y));
                    texels.push(crate::scene::format::mtl::alpha_of_exponent(ns * t));
                }
            }
            let mut alpha = crate::scene::image::Image::from_f32(raw.width, raw.height, 1, texels);
            alpha.path = raw.path.clone();
            let texture = TextureDesc::Bitmap {
                image: SharedImage(std::sync::Arc::new(alpha)),
                filter: TexFilter::Bilinear,
                wrap: wrap(map),
                to_uv: to_uv(map),
            };
            let mean = texture.mean()[0];
            (*alpha_u, *alpha_v) = (mean, mean);
            for slot in [TexSlot::AlphaU, TexSlot::AlphaV] {
                desc.textures.push(MaterialTexture {
                    slot,
                    texture: texture.clone(),
                });
            }
        } else {
            eprintln!(
                "luch: warning: {}: line {}: map_Ns {}: the material ({}) takes no roughness \
                 texture (only rough conductors do); the constant Ns is used",
                lib.display(),
                map.line,
                map.file,
                m.name
            );
        }
    }
    // Bump (`map_Bump`/`bump`, scale `-bm`) and normal (`norm`) maps, raw data; with both,
    // the normal map.
    for (map, bump) in [(&m.map_bump, true), (&m.norm, false)] {
        let Some(map) = map else { continue };
        if desc.kind.transmits() {
            eprintln!(
                "luch: warning: {}: line {}: {} on a transmitting material ({}) is not \
                 supported; ignored",
                lib.display(),
                map.line,
                map.file,
                m.name
            );
            continue;
        }
        let path = dir.join(&map.file);
        let image = images.load(&path, true).map_err(|e| {
            format!(
                "{}: line {}: cannot use texture {}: {e}",
                lib.display(),
                map.line,
                path.display()
            )
        })?;
        let texture = TextureDesc::Bitmap {
            image: SharedImage(image),
            filter: TexFilter::Bilinear,
            wrap: [if map.clamp {
                TexWrap::Clamp
            } else {
                TexWrap::Repeat
            }; 2],
            to_uv: [
                [map.scale[0], 0.0, map.offset[0]],
                [0.0, map.scale[1], map.offset[1]],
            ],
        };
        desc.perturb = Some(if bump {
            Perturb::Bump {
                texture,
                scale: map.bm,
            }
        } else {
            Perturb::Normal { texture }
        });
    }
    Ok(())
}

/// One shape per material of a baked triangle shape whose triangles carry their own
/// materials: each keeps only its triangles and the vertices they use (in order), named
/// `NAME/MATERIAL`.
fn split_by_material(shape: ShapeDesc, per_triangle: &[u32], at: &Val) -> Result<Vec<ShapeDesc>> {
    let Geometry::Triangles {
        positions,
        triangles,
        normals,
        uvs,
        tangents,
        source,
    } = shape.geometry
    else {
        return Err(at.fail("per-face materials on a shape that is not a mesh"));
    };
    if per_triangle.len() != triangles.len() {
        return Err(at.fail(format!(
            "{} per-face materials for {} triangles",
            per_triangle.len(),
            triangles.len()
        )));
    }
    let mut order: Vec<u32> = Vec::new();
    for &m in per_triangle {
        if !order.contains(&m) {
            order.push(m);
        }
    }
    if order.len() == 1 {
        return Ok(vec![ShapeDesc {
            material: order[0],
            geometry: Geometry::Triangles {
                positions,
                triangles,
                normals,
                uvs,
                tangents,
                source,
            },
            ..shape
        }]);
    }
    let mut out = Vec::with_capacity(order.len());
    let mut remap = vec![u32::MAX; positions.len()];
    for m in order {
        remap.iter_mut().for_each(|r| *r = u32::MAX);
        let (mut p, mut n, mut tris, mut tuv) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut ttan = Vec::new();
        for (k, tri) in triangles.iter().enumerate() {
            if per_triangle[k] != m {
                continue;
            }
            tris.push(tri.map(|i| {
                let r = &mut remap[i as usize];
                if *r == u32::MAX {
                    *r = p.len() as u32;
                    p.push(positions[i as usize]);
                    if let Some(ns) = &normals {
                        n.push(ns[i as usize]);
                    }
                }
                *r
            }));
            if let Some(u) = &uvs {
                tuv.push(u[k]);
            }
            if let Some(t) = &tangents {
                ttan.push(t[k]);
            }
        }
        out.push(ShapeDesc {
            name: format!("{}/{m}", shape.name),
            material: m,
            geometry: Geometry::Triangles {
                positions: p,
                triangles: tris,
                normals: normals.as_ref().map(|_| n),
                uvs: uvs.as_ref().map(|_| tuv),
                tangents: tangents.as_ref().map(|_| ttan),
                source: source.clone(),
            },
            to_world: shape.to_world,
            flip_normals: shape.flip_normals,
        });
    }
    Ok(out)
}

/// A shape's `material`: the index of the named material.
fn read_shape_material(
    t: &Tbl,
    materials: &[MaterialDesc],
    material_index: &HashMap<String, usize>,
) -> Result<u32> {
    let mv = t.req("material")?;
    let mname = mv.str()?;
    let material = material_index.get(mname).copied().ok_or_else(|| {
        // Name at most 20 of them: a file may define thousands.
        const SHOWN: usize = 20;
        let mut defined: Vec<&str> = materials
            .iter()
            .take(SHOWN)
            .map(|m| m.name.as_str())
            .collect();
        if materials.len() > SHOWN {
            defined.push("…");
        }
        mv.fail(format!(
            "unknown material {mname:?} (defined: {})",
            if defined.is_empty() {
                "none".to_string()
            } else {
                defined.join(", ")
            }
        ))
    })? as u32;
    Ok(material)
}

/// Marker for "smooth, normals to be computed": an empty normal list (never valid otherwise,
/// since a shape has vertices); `bake` replaces it.
fn mark_smooth(g: Geometry) -> Geometry {
    match g {
        Geometry::Triangles {
            positions,
            triangles,
            normals: None,
            uvs,
            tangents,
            source,
        } => Geometry::Triangles {
            positions,
            triangles,
            normals: Some(Vec::new()),
            uvs,
            tangents,
            source,
        },
        g => g,
    }
}

fn read_triangles(t: &Tbl) -> Result<Geometry> {
    let vv = t.req("vertices")?;
    let verts = vv.array()?;
    if verts.len() < 3 {
        return Err(vv.expected("at least 3 vertices [[x, y, z], …]"));
    }
    let positions = verts
        .iter()
        .map(|v| v.vec3().map(f32x3))
        .collect::<Result<Vec<_>>>()?;
    let n = positions.len();
    let iv = t.req("indices")?;
    let tris = iv.array()?;
    if tris.is_empty() {
        return Err(iv.expected("at least one triangle [[i, j, k], …]"));
    }
    let mut triangles = Vec::with_capacity(tris.len());
    for tv in &tris {
        let idx = tv.array()?;
        if idx.len() != 3 {
            return Err(tv.expected("3 vertex indices [i, j, k]"));
        }
        let mut tri = [0u32; 3];
        for (o, v) in tri.iter_mut().zip(&idx) {
            *o = int_in(
                v,
                0,
                n as i64 - 1,
                &format!("a vertex index in 0..={}", n - 1),
            )? as u32;
        }
        triangles.push(tri);
    }
    let given = match t.get("normals") {
        Some(nv) => {
            let ns = nv.array()?;
            if ns.len() != n {
                return Err(nv.expected(format!("{n} normals (one per vertex)")));
            }
            Some(
                ns.iter()
                    .map(|v| v.direction().map(f32x3))
                    .collect::<Result<Vec<_>>>()?,
            )
        }
        None => None,
    };
    let smooth = match t.get("shading") {
        Some(v) => one_of(&v, "shading", &["flat", "smooth"])? == "smooth",
        None => given.is_some(),
    };
    let g = Geometry::Triangles {
        positions,
        triangles,
        normals: if smooth { given } else { None },
        uvs: None,
        tangents: None,
        source: "inline".into(),
    };
    Ok(if smooth { mark_smooth(g) } else { g })
}

/// A planar polygon: its Newell normal, the planarity check, and its 2-D vertices in the frame
/// of that normal at vertex 0.
fn read_polygon(vv: &Val) -> Result<(Geometry, Affine)> {
    let verts = vv.array()?;
    if verts.len() < 3 {
        return Err(vv.expected("at least 3 vertices [[x, y, z], …]"));
    }
    let p = verts.iter().map(|v| v.vec3()).collect::<Result<Vec<_>>>()?;
    // Newell's method: the normal's components are the signed areas of the projections.
    let mut nn = [0.0f64; 3];
    for (i, a) in p.iter().enumerate() {
        let b = p[(i + 1) % p.len()];
        nn[0] += (a[1] - b[1]) * (a[2] + b[2]);
        nn[1] += (a[2] - b[2]) * (a[0] + b[0]);
        nn[2] += (a[0] - b[0]) * (a[1] + b[1]);
    }
    let len = dv(nn).length();
    if !len.is_finite() || len <= 0.0 {
        return Err(vv.fail("degenerate polygon: zero area (its Newell normal is zero)"));
    }
    let n = dv(nn) / len;
    let k = 1.0 / p.len() as f64;
    let centroid = p.iter().fold(DVec3::ZERO, |c, q| c + dv(*q) * k);
    let diameter = p
        .iter()
        .flat_map(|a| p.iter().map(move |b| (dv(*a) - dv(*b)).length()))
        .fold(0.0, f64::max);
    let (worst, dist) = p
        .iter()
        .map(|q| (dv(*q) - centroid).dot(n).abs())
        .enumerate()
        .fold((0, 0.0), |m, (i, d)| if d > m.1 { (i, d) } else { m });
    let limit = POLYGON_PLANARITY * diameter;
    if dist > limit {
        return Err(verts[worst].fail(format!(
            "polygon is not planar: vertex {worst} is {dist:.3e} from the plane of its Newell \
             normal (allowed: {POLYGON_PLANARITY:e} × diameter = {limit:.3e})"
        )));
    }
    let r = frame(n.to_array());
    let o = p[0];
    // Local = Rᵀ (q − o): R is orthonormal.
    let vertices = p
        .iter()
        .map(|q| {
            let d = dv(*q) - dv(o);
            let x = (0..3).map(|i| r[i][0] * d[i]).sum::<f64>();
            let y = (0..3).map(|i| r[i][1] * d[i]).sum::<f64>();
            [x as f32, y as f32]
        })
        .collect();
    Ok((Geometry::Polygon { vertices }, place(o, r)))
}

/// `transform = [ {scale = …}, {rotate = {axis, angle}}, {translate = …}, {matrix = …} ]`,
/// applied in the order listed: the result is T_n ∘ … ∘ T_1.
fn read_transform(v: &Val) -> Result<Affine> {
    let mut m = Affine::IDENTITY;
    for op in v.array()? {
        let t = op.table()?;
        let ops = ["scale", "rotate", "translate", "matrix"];
        t.keys(&ops)?;
        let given: Vec<&str> = ops.iter().copied().filter(|k| t.has(k)).collect();
        if given.len() != 1 {
            return Err(op.fail(format!(
                "expected exactly one of scale, rotate, translate, matrix per entry, found {}",
                if given.is_empty() {
                    "none".to_string()
                } else {
                    given.join(" and ")
                }
            )));
        }
        let a = match given[0] {
            "scale" => {
                let s = t.req("scale")?;
                let d = if s.is_number() {
                    let x = s.finite()?;
                    [x; 3]
                } else {
                    s.numbers::<3>("a number or 3 numbers [sx, sy, sz]")?
                };
                Affine {
                    linear: diag(d),
                    ..Affine::IDENTITY
                }
            }
            "rotate" => {
                let r = t.req("rotate")?.table()?;
                r.keys(&["axis", "angle"])?;
                let axis = r.req("axis")?.direction()?;
                let angle = r.req("angle")?.finite()?;
                r.finish()?;
                Affine {
                    linear: rotation(axis, angle),
                    ..Affine::IDENTITY
                }
            }
            "translate" => Affine {
                translation: t.req("translate")?.vec3()?,
                ..Affine::IDENTITY
            },
            _ => read_matrix(&t.req("matrix")?)?,
        };
        if a.inverse_linear().is_none() {
            return Err(op.fail("singular transform (not invertible)"));
        }
        t.finish()?;
        m = a.then_after(&m);
    }
    Ok(m)
}

fn read_matrix(v: &Val) -> Result<Affine> {
    let rows = v.array()?;
    if rows.len() != 3 && rows.len() != 4 {
        return Err(v.expected("3 or 4 rows of 4 numbers"));
    }
    let mut r = [[0.0; 4]; 3];
    for (o, row) in r.iter_mut().zip(&rows) {
        *o = row.numbers::<4>("a row of 4 numbers")?;
    }
    if let Some(last) = rows.get(3) {
        if last.numbers::<4>("a row of 4 numbers")? != [0.0, 0.0, 0.0, 1.0] {
            return Err(last.expected("[0, 0, 0, 1] (affine transforms only)"));
        }
    }
    Ok(Affine {
        linear: r.map(|row| [row[0], row[1], row[2]]),
        translation: [r[0][3], r[1][3], r[2][3]],
    })
}

fn read_light(t: &Tbl) -> Result<PointLight> {
    let kv = t.req("type")?;
    if kv.str()? != "point" {
        return Err(kv.fail(format!(
            "unknown light type {:?} (expected \"point\"; area lights are shapes with an \
             emissive material)",
            kv.str()?
        )));
    }
    t.keys(&["type", "position", "intensity"])?;
    let light = PointLight {
        position: t.req("position")?.vec3()?,
        intensity: t.req("intensity")?.color(false)?,
    };
    t.finish()?;
    Ok(light)
}

/// Bake `m` into world-space triangles: positions by `m`, given normals by its inverse
/// transpose; a mirroring `m` (det < 0) reverses the winding so the front side stays on the
/// same side of the surface. An empty normal list (`mark_smooth`) means "compute smooth
/// normals": the normalised sum of the adjacent faces' unit normals, in world space. None if a
/// result is not finite in f32.
pub(crate) fn bake(
    positions: Vec<[f32; 3]>,
    mut triangles: Vec<[u32; 3]>,
    normals: Option<Vec<[f32; 3]>>,
    mut uvs: Option<Vec<[[f32; 2]; 3]>>,
    mut tangents: Option<Vec<[[f32; 4]; 3]>>,
    source: String,
    m: &Affine,
) -> Option<Geometry> {
    let inv = m.inverse_linear()?;
    let identity = *m == Affine::IDENTITY;
    let positions: Vec<[f32; 3]> = if identity {
        positions
    } else {
        positions
            .iter()
            .map(|&p| f32x3(m.point(f64x3(p))))
            .collect()
    };
    if positions.iter().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    let mirror = m.determinant() < 0.0;
    if mirror {
        crate::scene::desc::reverse_winding(&mut triangles, &mut uvs);
    }
    // Tangents are directions along the surface: t' = M·t (normalised), and a mirroring M
    // turns the frame's handedness (w' = −w), with the corners in the winding's new order.
    if let Some(ts) = &mut tangents {
        let l = m.linear;
        for c in ts.iter_mut() {
            if mirror {
                c.swap(1, 2);
            }
            for t in c.iter_mut() {
                if t[3] == 0.0 {
                    continue;
                }
                let v = [0, 1, 2].map(|i| (0..3).map(|k| l[i][k] * t[k] as f64).sum::<f64>());
                let len = dv(v).length();
                if !(len > 0.0 && len.is_finite()) {
                    *t = [0.0; 4];
                    continue;
                }
                let w = if mirror { -t[3] } else { t[3] };
                *t = [
                    (v[0] / len) as f32,
                    (v[1] / len) as f32,
                    (v[2] / len) as f32,
                    w,
                ];
            }
        }
    }
    let normals = match normals {
        None => None,
        Some(ns) if ns.is_empty() => Some(smooth_normals(&positions, &triangles)),
        Some(ns) => Some(
            ns.iter()
                .map(|&n| {
                    let n = f64x3(n);
                    // Inverse transpose: (M⁻ᵀ n)_i = Σ_k inv[k][i] n_k.
                    let w = [0, 1, 2].map(|i| (0..3).map(|k| inv[k][i] * n[k]).sum::<f64>());
                    // A zero normal (an OBJ's unreferenced vertex) stays zero.
                    let l = dv(w).length();
                    f32x3(if l > 0.0 {
                        [w[0] / l, w[1] / l, w[2] / l]
                    } else {
                        w
                    })
                })
                .collect(),
        ),
    };
    if normals.iter().flatten().flatten().any(|x| !x.is_finite()) {
        return None;
    }
    Some(Geometry::Triangles {
        positions,
        triangles,
        normals,
        uvs,
        tangents,
        source,
    })
}

/// The seed's smooth normals: per vertex, the normalised sum of the unit normals of the
/// non-degenerate faces around it (a vertex whose sum cancels takes its first face's normal; a
/// vertex on no face gets +z, never used).
fn smooth_normals(p: &[[f32; 3]], tris: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut sum = vec![DVec3::ZERO; p.len()];
    let mut first = vec![None; p.len()];
    for t in tris {
        let [a, b, c] = t.map(|i| dv(f64x3(p[i as usize])));
        let n = (b - a).cross(c - a);
        let len = n.length();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let n = n / len;
        for &i in t {
            let i = i as usize;
            sum[i] += n;
            first[i].get_or_insert(n.to_array());
        }
    }
    sum.iter()
        .zip(&first)
        .map(|(s, f)| {
            let l = s.length();
            let n = if l > 1e-9 {
                (*s / l).to_array()
            } else {
                f.unwrap_or([0.0, 0.0, 1.0])
            };
            f32x3(n)
        })
        .collect()
}

/// A rotation taking +z to the unit vector `n` (its columns: tangent, bitangent, n), from Duff
/// et al. 2017, "Building an Orthonormal Basis, Revisited" (JCGT 6(1)); right-handed, and
/// continuous except across n_z = 0's sign flip.
pub fn frame(n: [f64; 3]) -> [[f64; 3]; 3] {
    let n = unit(n);
    let s = 1.0f64.copysign(n[2]);
    let a = -1.0 / (s + n[2]);
    let b = n[0] * n[1] * a;
    let t = [1.0 + s * n[0] * n[0] * a, s * b, -s * n[0]];
    let bt = [b, s + n[1] * n[1] * a, -n[1]];
    [
        [t[0], bt[0], n[0]],
        [t[1], bt[1], n[1]],
        [t[2], bt[2], n[2]],
    ]
}

/// Rotation by `deg` degrees about `axis`, counter-clockwise looking down the axis towards the
/// origin (right-hand rule; Rodrigues' formula).
pub fn rotation(axis: [f64; 3], deg: f64) -> [[f64; 3]; 3] {
    let k = unit(axis);
    let (s, c) = deg.to_radians().sin_cos();
    let t = 1.0 - c;
    [
        [
            c + t * k[0] * k[0],
            t * k[0] * k[1] - s * k[2],
            t * k[0] * k[2] + s * k[1],
        ],
        [
            t * k[1] * k[0] + s * k[2],
            c + t * k[1] * k[1],
            t * k[1] * k[2] - s * k[0],
        ],
        [
            t * k[2] * k[0] - s * k[1],
            t * k[2] * k[1] + s * k[0],
            c + t * k[2] * k[2],
        ],
    ]
}

fn place(translation: [f64; 3], linear: [[f64; 3]; 3]) -> Affine {
    Affine {
        linear,
        translation,
    }
}

fn diag(d: [f64; 3]) -> [[f64; 3]; 3] {
    [[d[0], 0.0, 0.0], [0.0, d[1], 0.0], [0.0, 0.0, d[2]]]
}

fn mul(a: [[f64; 3]; 3], b: [[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    m
}

fn dv(a: [f64; 3]) -> DVec3 {
    DVec3::from(a)
}

/// `a / |a|`, dividing each component (the rounding the scene format always had).
fn unit(a: [f64; 3]) -> [f64; 3] {
    let a = dv(a);
    (a / a.length()).to_array()
}

fn f32x3(a: [f64; 3]) -> [f32; 3] {
    a.map(|x| x as f32)
}

fn f64x3(a: [f32; 3]) -> [f64; 3] {
    a.map(f64::from)
}
