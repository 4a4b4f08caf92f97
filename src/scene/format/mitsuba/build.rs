//! Mitsuba plugins → luch's scene description and settings: sensors and films, the
//! integrator, shapes with their BSDFs and area emitters, and the scene-wide emitters. Every
//! plugin and parameter luch supports is listed in docs/mitsuba-import.md; anything else is an
//! error naming the file, line, column, plugin and what is supported.
//!
//! Conventions follow Mitsuba 3 so that the same file gives the same expected image:
//! - one-sided BSDFs (the back of a surface is black unless the BSDF is `twosided`) and
//!   one-sided area emitters (they emit on the front only, whatever the BSDF);
//! - a shape without a BSDF gets `diffuse` with reflectance 0.5;
//! - `rectangle` is [−1, 1]² in z = 0 with normal +z, `disk` the unit disk there, `cube`
//!   [−1, 1]³, `cylinder` the open tube of `radius` from `p0` to `p1`;
//! - meshes without normals (or with `face_normals`) are flat unless they carry normals;
//!   `face_normals = false` on a mesh without normals computes angle-weighted vertex normals
//!   as Mitsuba does (Thürmer & Wüthrich 1998);
//! - the camera looks along its local +z with +y up and +x to the image's left; `fov` is
//!   along `fov_axis` (default x);
//! - colours are linear RGB; spectra are reduced as Mitsuba's RGB mode reduces them
//!   (`spectrum.rs`).

use super::props::Props;
use super::spectrum::ColorUse;
use super::xml::{Document, Elem};
use crate::scene::desc::{
    Affine, Background, CameraDesc, Crop, DeltaLight, DirectionalLight, FilmDesc, Filter, Geometry,
    IntegratorDesc, IntegratorKind, MaterialDesc, MaterialKind, MaterialTexture, Opacity, Perturb,
    PixelSampler, PointLight, SampleSequence, SceneDesc, SceneFile, ShapeDesc, SharedImage,
    SpotLight, TexFilter, TexSlot, TexWrap, TextureDesc, ThinLens, WhittedDesc,
};
use crate::scene::format::toml::bake;
use crate::scene::image::{luminance, ImageCache};
use crate::Result;
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

/// Mitsuba's default outside IOR (air at standard conditions).
const AIR: f64 = 1.000277;

/// The named IORs Mitsuba accepts for `int_ior`/`ext_ior` (its documentation's table).
const NAMED_IOR: &[(&str, f64)] = &[
    ("vacuum", 1.0),
    ("helium", 1.000036),
    ("hydrogen", 1.000132),
    ("air", 1.000277),
    ("carbon dioxide", 1.00045),
    ("water", 1.3330),
    ("acetone", 1.36),
    ("ethanol", 1.361),
    ("carbon tetrachloride", 1.461),
    ("glycerol", 1.4729),
    ("benzene", 1.501),
    ("silicone oil", 1.52045),
    ("bromine", 1.661),
    ("water ice", 1.31),
    ("fused quartz", 1.458),
    ("pyrex", 1.470),
    ("acrylic glass", 1.49),
    ("polypropylene", 1.49),
    ("bk7", 1.5046),
    ("sodium chloride", 1.544),
    ("amber", 1.55),
    ("pet", 1.5750),
    ("diamond", 2.419),
];

/// Build the scene file (scene + its film and integrator settings) of a parsed document.
pub fn build(doc: &Document, source: &str, base_dir: &Path) -> Result<SceneFile> {
    let mut b = Builder {
        ids: HashMap::new(),
        materials: Vec::new(),
        material_keys: HashMap::new(),
        shapes: Vec::new(),
        point_lights: Vec::new(),
        delta_lights: Vec::new(),
        background: None,
        bsdf_cache: HashMap::new(),
        images: ImageCache::default(),
    };
    index_ids(&doc.root, &mut b.ids)?;
    let root = &doc.root;
    root.only_attrs(&["version"])?;
    let mut sensor = None;
    let mut integrator = None;
    for e in &root.children {
        match e.tag.as_str() {
            "sensor" => {
                if let Some((_, first)) = &sensor {
                    return Err(e.loc.fail(format!(
                        "a second <sensor> (the first is at {first}); luch renders one sensor"
                    )));
                }
                sensor = Some((read_sensor(e)?, e.loc.clone()));
            }
            "integrator" => {
                if integrator.is_some() {
                    return Err(e.loc.fail("a second <integrator>"));
                }
                integrator = Some(read_integrator(e)?);
            }
            "shape" => b.shape(e)?,
            "emitter" => b.scene_emitter(e)?,
            // Top-level BSDFs and textures are instantiated where they are referenced (and
            // checked here so that a broken unused one is still reported, as Mitsuba does).
            "bsdf" => {
                b.bsdf(e)?;
            }
            "texture" => {
                read_texture(e, &mut b.images)?;
            }
            "medium" | "phase" | "volume" => {
                return Err(e.loc.fail(format!(
                    "<{}>: participating media are not supported (luch renders surfaces only)",
                    e.tag
                )))
            }
            "ref" => return Err(e.loc.fail("<ref> at the top level refers to nothing")),
            other => {
                return Err(e.loc.fail(format!(
                    "unknown tag <{other}> in <scene> (expected sensor, integrator, shape, \
                     emitter, bsdf, texture, default, include)"
                )))
            }
        }
    }
    let ((camera, film, sequence), _) = sensor.ok_or_else(|| {
        root.loc
            .fail("the scene has no <sensor> (luch needs a perspective or thinlens camera)")
    })?;
    let mut integrator = integrator.unwrap_or_else(|| IntegratorDesc {
        // Mitsuba's default integrator is `path` with max_depth −1 (unlimited).
        max_depth: None,
        ..IntegratorDesc::default()
    });
    integrator.sampler = sequence;
    Ok(SceneFile {
        scene: SceneDesc {
            source: source.to_string(),
            base_dir: base_dir.to_path_buf(),
            camera,
            background: b.background.unwrap_or(Background::Constant([0.0; 3])),
            materials: b.materials,
            shapes: b.shapes,
            point_lights: b.point_lights,
            delta_lights: b.delta_lights,
            whitted: WhittedDesc::default(),
        },
        film,
        integrator,
    })
}

/// Every element with an `id`, document-wide (ids are global in Mitsuba).
fn index_ids<'a>(e: &'a Elem, ids: &mut HashMap<String, &'a Elem>) -> Result<()> {
    for c in &e.children {
        if c.tag != "ref" {
            if let Some(id) = c.attr("id") {
                if let Some(prev) = ids.insert(id.to_string(), c) {
                    return Err(c
                        .loc
                        .fail(format!("id \"{id}\" is used twice (first at {})", prev.loc)));
                }
            }
        }
        index_ids(c, ids)?;
    }
    Ok(())
}

struct Builder<'a> {
    ids: HashMap<String, &'a Elem>,
    materials: Vec<MaterialDesc>,
    /// Material index by its content (kind, sidedness, emission), so shapes sharing a BSDF
    /// and an emission share one material.
    material_keys: HashMap<String, u32>,
    shapes: Vec<ShapeDesc>,
    point_lights: Vec<PointLight>,
    delta_lights: Vec<DeltaLight>,
    background: Option<Background>,
    /// Built BSDFs by element position (a BSDF referenced many times is read once).
    bsdf_cache: HashMap<(String, u32, u32), Bsdf>,
    /// Every image the scene's bitmaps name, each loaded once.
    images: ImageCache,
}

/// A BSDF as luch models it: the material kind and whether it is two-sided.
#[derive(Clone, Debug, PartialEq)]
struct Bsdf {
    kind: MaterialKind,
    two_sided: bool,
    name: String,
    /// Colour parameters given by textures (the kind holds their means there).
    textures: Vec<MaterialTexture>,
    /// A bumpmap's or normalmap's perturbation of the shading normal.
    perturb: Option<Perturb>,
    /// A mask's opacity.
    opacity: Option<Opacity>,
}

impl<'a> Builder<'a> {
    fn resolve(&self, r: &'a Elem) -> Result<&'a Elem> {
        r.only_attrs(&["id", "name"])?;
        let id = r.req("id")?;
        self.ids.get(id).copied().ok_or_else(|| {
            r.loc
                .fail(format!("<ref id=\"{id}\">: no object has id \"{id}\""))
        })
    }

    fn bsdf(&mut self, e: &'a Elem) -> Result<Bsdf> {
        let key = (e.loc.file.to_string(), e.loc.line, e.loc.col);
        if let Some(b) = self.bsdf_cache.get(&key) {
            return Ok(b.clone());
        }
        let b = self.read_bsdf(e, 0)?;
        self.bsdf_cache.insert(key, b.clone());
        Ok(b)
    }

    fn read_bsdf(&mut self, e: &'a Elem, depth: usize) -> Result<Bsdf> {
        if depth > 8 {
            return Err(e.loc.fail(
                "BSDFs nest deeper than 8 levels (does a <ref> inside this BSDF refer back to \
                 it?)",
            ));
        }
        let p = Props::new(e)?;
        let name = e
            .attr("id")
            .map(str::to_string)
            .unwrap_or_else(|| format!("{}@{}:{}", p.kind, e.loc.line, e.loc.col));
        let mut textures = Vec::new();
        let kind = match p.kind {
            "twosided" => {
                let inner = p.objects();
                let mut bs = Vec::new();
                for o in inner {
                    // Faults are reported where the file says it: at the <ref>, if one.
                    let at = &o.loc;
                    let (o, via_ref) = if o.tag == "ref" {
                        (self.resolve(o)?, " (by reference)")
                    } else {
                        (o, "")
                    };
                    if o.tag != "bsdf" {
                        return Err(at.fail(format!(
                            "<{}>{via_ref} inside a twosided BSDF (expected <bsdf>)",
                            o.tag
                        )));
                    }
                    bs.push(self.read_bsdf(o, depth + 1)?);
                }
                p.finish(&[])?;
                let b = match bs.as_slice() {
                    [b] => b.clone(),
                    [f, back] if f.kind == back.kind && f.textures == back.textures => f.clone(),
                    [_, _] => {
                        return Err(e.loc.fail(
                            "a twosided BSDF with different front and back BSDFs is not \
                             supported (luch shades both sides with one BSDF)",
                        ))
                    }
                    _ => {
                        return Err(e
                            .loc
                            .fail("a twosided BSDF needs one nested <bsdf> (or two)"))
                    }
                };
                if b.kind.transmits() {
                    return Err(e.loc.fail(
                        "twosided around a transmitting BSDF (dielectrics are two-sided \
                         already; Mitsuba refuses it too)",
                    ));
                }
                return Ok(Bsdf {
                    two_sided: true,
                    name,
                    ..b
                });
            }
            "bumpmap" | "normalmap" => {
                // One nested BSDF and one texture: any name for bumpmap's height field,
                // 'normalmap' for the normal map.
                let mut inner = None;
                let mut tex = None;
                for o in p.objects() {
                    let at = &o.loc;
                    let o = if o.tag == "ref" { self.resolve(o)? } else { o };
                    match o.tag.as_str() {
                        "bsdf" if inner.is_none() => inner = Some(self.read_bsdf(o, depth + 1)?),
                        "texture" if tex.is_none() => {
                            tex = Some((read_texture(o, &mut self.images)?, at))
                        }
                        "bsdf" | "texture" => {
                            return Err(at.fail(format!(
                                "{} takes one nested <bsdf> and one <texture>",
                                p.kind
                            )))
                        }
                        t => {
                            return Err(at.fail(format!(
                                "<{t}> inside a {} BSDF (expected a <bsdf> and a <texture>)",
                                p.kind
                            )))
                        }
                    }
                }
                let scale = p.float("scale", 1.0)? as f32;
                p.finish(if p.kind == "bumpmap" { &["scale"] } else { &[] })?;
                let Some(b) = inner else {
                    return Err(e.loc.fail(format!("{} needs a nested <bsdf>", p.kind)));
                };
                let Some((texture, at)) = tex else {
                    return Err(e.loc.fail(format!("{} needs a nested <texture>", p.kind)));
                };
                if b.perturb.is_some() {
                    return Err(e.loc.fail(format!(
                        "{} around another bump or normal map is not supported",
                        p.kind
                    )));
                }
                if b.kind.transmits() {
                    return Err(e.loc.fail(format!(
                        "{} around a transmitting BSDF is not supported yet (reflecting BSDFs \
                         only)",
                        p.kind
                    )));
                }
                let perturb = if p.kind == "bumpmap" {
                    if !matches!(texture, TextureDesc::Bitmap { .. }) {
                        return Err(at.fail(
                            "a bumpmap's texture must be a bitmap (luch takes the bilinear \
                             image's gradient)",
                        ));
                    }
                    Perturb::Bump { texture, scale }
                } else {
                    Perturb::Normal { texture }
                };
                return Ok(Bsdf {
                    name,
                    perturb: Some(perturb),
                    ..b
                });
            }
            "mask" => {
                // One nested BSDF; `opacity` a float or a texture (Mitsuba's default 0.5).
                let mut inner = None;
                for o in p.objects() {
                    if o.attr("name") == Some("opacity") {
                        continue;
                    }
                    let at = &o.loc;
                    let o = if o.tag == "ref" { self.resolve(o)? } else { o };
                    match o.tag.as_str() {
                        "bsdf" if inner.is_none() => inner = Some(self.read_bsdf(o, depth + 1)?),
                        t => {
                            return Err(at.fail(format!(
                                "<{t}> inside a mask BSDF (expected one <bsdf> and an \
                                 'opacity' float or texture)"
                            )))
                        }
                    }
                }
                let opacity = match self.texture_param(&p, "opacity")? {
                    Some(texture) => Opacity::Texture {
                        texture,
                        scale: 1.0,
                    },
                    None => {
                        let a = p.float("opacity", 0.5)?;
                        if !(0.0..=1.0).contains(&a) {
                            return Err(e
                                .loc
                                .fail(format!("mask 'opacity' must be in [0, 1], found {a}")));
                        }
                        Opacity::Value(a as f32)
                    }
                };
                p.finish(&["opacity"])?;
                let Some(b) = inner else {
                    return Err(e.loc.fail("mask needs a nested <bsdf>"));
                };
                if b.opacity.is_some() {
                    return Err(e.loc.fail("a mask around another mask is not supported"));
                }
                let opaque = matches!(opacity, Opacity::Value(a) if a >= 1.0);
                return Ok(Bsdf {
                    name,
                    opacity: (!opaque).then_some(opacity),
                    ..b
                });
            }
            "blendbsdf" => {
                let w = p.float("weight", f64::NAN)?;
                if !(0.0..=1.0).contains(&w) {
                    return Err(e.loc.fail(format!(
                        "blendbsdf needs a 'weight' in [0, 1] (a number; textures come with \
                         issue 14), found {w}"
                    )));
                }
                let mut parts = Vec::new();
                for o in p.objects() {
                    let o = if o.tag == "ref" { self.resolve(o)? } else { o };
                    if o.tag != "bsdf" {
                        return Err(o
                            .loc
                            .fail(format!("<{}> inside a blendbsdf (expected <bsdf>)", o.tag)));
                    }
                    let b = self.read_bsdf(o, depth + 1)?;
                    if b.perturb.is_some() {
                        return Err(o.loc.fail(
                            "a bumpmap or normalmap inside blendbsdf is not supported (put it \
                             around the blend)",
                        ));
                    }
                    if b.two_sided || b.kind.transmits() {
                        return Err(o.loc.fail(
                            "a twosided or transmitting BSDF inside blendbsdf is not supported \
                             (put twosided around the blend)",
                        ));
                    }
                    parts.push(self.material(&b, [0.0; 3]));
                }
                p.finish(&["weight"])?;
                let [first, second] = parts[..] else {
                    return Err(e.loc.fail(format!(
                        "blendbsdf needs exactly two nested BSDFs, found {}",
                        parts.len()
                    )));
                };
                MaterialKind::Blend {
                    weight: w as f32,
                    first,
                    second,
                }
            }
            "diffuse" => {
                let reflectance = self.color(
                    &p,
                    "reflectance",
                    [0.5; 3],
                    TexSlot::Reflectance,
                    &mut textures,
                )?;
                p.finish(&["reflectance"])?;
                MaterialKind::Diffuse {
                    reflectance: f3(reflectance),
                }
            }
            "conductor" | "roughconductor" => {
                let (eta, k) = conductor_ior(&p)?;
                let specular = self.color(
                    &p,
                    "specular_reflectance",
                    [1.0; 3],
                    TexSlot::Specular,
                    &mut textures,
                )?;
                let mut names = vec!["material", "eta", "k", "ext_eta", "specular_reflectance"];
                let kind = if p.kind == "conductor" {
                    MaterialKind::Conductor {
                        eta: f3(eta),
                        k: f3(k),
                        specular: f3(specular),
                    }
                } else {
                    let (alpha_u, alpha_v, beckmann) = self.microfacet(&p, true, &mut textures)?;
                    names.extend([
                        "distribution",
                        "alpha",
                        "alpha_u",
                        "alpha_v",
                        "sample_visible",
                    ]);
                    MaterialKind::RoughConductor {
                        eta: f3(eta),
                        k: f3(k),
                        specular: f3(specular),
                        alpha_u,
                        alpha_v,
                        beckmann,
                    }
                };
                p.finish(&names)?;
                kind
            }
            "plastic" | "roughplastic" => {
                let eta = ior_ratio(&p, 1.49)?;
                let diffuse = self.color(
                    &p,
                    "diffuse_reflectance",
                    [0.5; 3],
                    TexSlot::Reflectance,
                    &mut textures,
                )?;
                let specular = self.color(
                    &p,
                    "specular_reflectance",
                    [1.0; 3],
                    TexSlot::Specular,
                    &mut textures,
                )?;
                let nonlinear = p.bool("nonlinear", false)?;
                let mut names = vec![
                    "int_ior",
                    "ext_ior",
                    "diffuse_reflectance",
                    "specular_reflectance",
                    "nonlinear",
                ];
                let kind = if p.kind == "plastic" {
                    MaterialKind::Plastic {
                        diffuse: f3(diffuse),
                        specular: f3(specular),
                        eta,
                        nonlinear,
                    }
                } else {
                    let (alpha, _, beckmann) = microfacet(&p, false, &[])?;
                    names.extend(["distribution", "alpha", "sample_visible"]);
                    MaterialKind::RoughPlastic {
                        diffuse: f3(diffuse),
                        specular: f3(specular),
                        eta,
                        nonlinear,
                        alpha,
                        beckmann,
                    }
                };
                p.finish(&names)?;
                kind
            }
            "dielectric" | "roughdielectric" | "thindielectric" => {
                let eta = ior_ratio(&p, 1.5046)?;
                let specular_r = self.color(
                    &p,
                    "specular_reflectance",
                    [1.0; 3],
                    TexSlot::Specular,
                    &mut textures,
                )?;
                let specular_t = self.color(
                    &p,
                    "specular_transmittance",
                    [1.0; 3],
                    TexSlot::Transmittance,
                    &mut textures,
                )?;
                let mut names = vec![
                    "int_ior",
                    "ext_ior",
                    "specular_reflectance",
                    "specular_transmittance",
                ];
                let kind = match p.kind {
                    "dielectric" => {
                        if specular_r != [1.0; 3] || specular_t != [1.0; 3] || !textures.is_empty()
                        {
                            // The smooth dielectric kernel has no tint; the rough one at its
                            // smallest α would not be the same BSDF.
                            return Err(e.loc.fail(
                                "dielectric with specular_reflectance or specular_transmittance \
                                 other than 1 is not supported yet",
                            ));
                        }
                        MaterialKind::Dielectric {
                            ior: eta,
                            ext_ior: 1.0,
                        }
                    }
                    "thindielectric" => MaterialKind::ThinDielectric {
                        eta,
                        specular_r: f3(specular_r),
                        specular_t: f3(specular_t),
                    },
                    _ => {
                        let (alpha_u, alpha_v, beckmann) =
                            self.microfacet(&p, true, &mut textures)?;
                        names.extend([
                            "distribution",
                            "alpha",
                            "alpha_u",
                            "alpha_v",
                            "sample_visible",
                        ]);
                        MaterialKind::RoughDielectric {
                            eta,
                            alpha_u,
                            alpha_v,
                            beckmann,
                            specular_r: f3(specular_r),
                            specular_t: f3(specular_t),
                        }
                    }
                };
                p.finish(&names)?;
                kind
            }
            other => {
                return Err(e.loc.fail(format!(
                    "BSDF \"{other}\" is not supported (supported: diffuse, conductor, \
                     roughconductor, plastic, roughplastic, dielectric, roughdielectric, \
                     thindielectric, twosided, blendbsdf, bumpmap, normalmap, mask)"
                )));
            }
        };
        Ok(Bsdf {
            kind,
            two_sided: false,
            name,
            textures,
            perturb: None,
            opacity: None,
        })
    }

    /// A texturable colour parameter: a constant (`Props::color`), or a nested or referenced
    /// `<texture>`, which is bound to `slot` in `textures`; the kind gets its mean.
    fn color(
        &mut self,
        p: &Props<'a>,
        name: &str,
        default: [f64; 3],
        slot: TexSlot,
        textures: &mut Vec<MaterialTexture>,
    ) -> Result<[f64; 3]> {
        let Some(texture) = self.texture_param(p, name)? else {
            return p.color(name, default, ColorUse::Reflectance);
        };
        let mean = texture.mean().map(f64::from);
        textures.push(MaterialTexture { slot, texture });
        Ok(mean)
    }

    /// The texture given for parameter `name` (nested, or a `<ref>` to a top-level one), read;
    /// None when the parameter is absent or a plain value.
    fn texture_param(&mut self, p: &Props<'a>, name: &str) -> Result<Option<TextureDesc>> {
        let Some(o) = p.texture_object(name) else {
            return Ok(None);
        };
        let at = &o.loc;
        let o = if o.tag == "ref" { self.resolve(o)? } else { o };
        if o.tag != "texture" {
            return Err(at.fail(format!(
                "parameter '{name}' of {}: <{}> is not a texture",
                p.what(),
                o.tag
            )));
        }
        read_texture(o, &mut self.images).map(Some)
    }

    /// `microfacet` with `alpha`, `alpha_u`, `alpha_v` possibly textures (rough conductors
    /// and rough dielectrics, as in Mitsuba; not the rough plastic, whose tables need one
    /// α): each texture is bound to the slots it drives and counts as its mean luminance.
    fn microfacet(
        &mut self,
        p: &Props<'a>,
        anisotropic: bool,
        textures: &mut Vec<MaterialTexture>,
    ) -> Result<(f32, f32, bool)> {
        let mut textured = Vec::new();
        let names: &[(&str, &[TexSlot])] = &[
            ("alpha", &[TexSlot::AlphaU, TexSlot::AlphaV]),
            ("alpha_u", &[TexSlot::AlphaU]),
            ("alpha_v", &[TexSlot::AlphaV]),
        ];
        for &(name, slots) in names {
            let Some(texture) = self.texture_param(p, name)? else {
                continue;
            };
            textured.push((name, luminance(texture.mean()) as f64));
            for &slot in slots {
                textures.push(MaterialTexture {
                    slot,
                    texture: texture.clone(),
                });
            }
        }
        microfacet(p, anisotropic, &textured)
    }

    /// The material index for a BSDF with an emission (shared by content).
    fn material(&mut self, b: &Bsdf, emission: [f32; 3]) -> u32 {
        let key = format!(
            "{:?}|{}|{:?}|{:?}|{:?}|{:?}",
            b.kind, b.two_sided, emission, b.textures, b.perturb, b.opacity
        );
        if let Some(&k) = self.material_keys.get(&key) {
            return k;
        }
        let k = self.materials.len() as u32;
        let name = if emission.iter().any(|&x| x > 0.0) {
            format!("{}+emitter", b.name)
        } else {
            b.name.clone()
        };
        self.materials.push(MaterialDesc {
            name,
            kind: b.kind,
            emission,
            two_sided: b.two_sided,
            emits_both_sides: false,
            textures: b.textures.clone(),
            perturb: b.perturb.clone(),
            opacity: b.opacity.clone(),
        });
        self.material_keys.insert(key, k);
        k
    }

    fn shape(&mut self, e: &'a Elem) -> Result<()> {
        let p = Props::new(e)?;
        let to_world = p.invertible_transform("to_world")?;
        let flip = p.bool("flip_normals", false)?;
        let mut bsdf = None;
        let mut emission = None;
        for o in p.objects() {
            // Faults of the shape's structure are reported at the <ref>, if one; faults of
            // the object itself at the object.
            let at = &o.loc;
            let (o, via_ref) = if o.tag == "ref" {
                (self.resolve(o)?, true)
            } else {
                (o, false)
            };
            match o.tag.as_str() {
                "bsdf" => {
                    if bsdf.is_some() {
                        return Err(at.fail("a shape with two BSDFs"));
                    }
                    bsdf = Some(self.bsdf(o)?);
                }
                "emitter" => {
                    if emission.is_some() {
                        return Err(at.fail("a shape with two emitters"));
                    }
                    emission = Some(area_emitter(o)?);
                }
                "medium" => {
                    return Err(at.fail(
                        "media (interior/exterior) are not supported (luch renders surfaces \
                         only)",
                    ))
                }
                t => {
                    return Err(at.fail(format!(
                        "<{t}>{} inside a shape (expected <bsdf>, <emitter> or a <ref> to a BSDF)",
                        if via_ref { " (by reference)" } else { "" }
                    )))
                }
            }
        }
        // Mitsuba's default BSDF: black on an emitter, diffuse 0.5 elsewhere.
        let bsdf = match bsdf {
            Some(b) => b,
            None if emission.is_some() => Bsdf {
                kind: MaterialKind::Diffuse {
                    reflectance: [0.0; 3],
                },
                two_sided: false,
                name: "default-black".into(),
                textures: Vec::new(),
                perturb: None,
                opacity: None,
            },
            None => Bsdf {
                kind: MaterialKind::Diffuse {
                    reflectance: [0.5; 3],
                },
                two_sided: false,
                name: "default-diffuse".into(),
                textures: Vec::new(),
                perturb: None,
                opacity: None,
            },
        };
        let emission = emission.unwrap_or([0.0; 3]);
        let material = self.material(&bsdf, emission);
        let name = e
            .attr("id")
            .map(str::to_string)
            .unwrap_or_else(|| format!("{}@{}:{}", p.kind, e.loc.line, e.loc.col));
        let common = ["to_world", "flip_normals"];
        let (geometry, local): (Geometry, Affine) = match p.kind {
            "obj" | "ply" | "serialized" => {
                let file = p.string("filename", "")?;
                if file.is_empty() {
                    return Err(e
                        .loc
                        .fail(format!("<shape type=\"{}\"> needs a 'filename'", p.kind)));
                }
                let face_normals = p.bool("face_normals", false)?;
                // Mitsuba's default: v' = 1 − v (image rows run top-down).
                let flip_tex = p.bool("flip_tex_coords", true)?;
                let mut names = vec!["filename", "face_normals", "flip_tex_coords"];
                let path = e.dir.join(&file);
                let mesh = if p.kind == "serialized" {
                    names.push("shape_index");
                    let idx = p.int("shape_index", 0)?;
                    if idx < 0 || idx > u32::MAX as i64 {
                        let at = p.get("shape_index").map_or(&e.loc, |i| &i.loc);
                        return Err(at.fail(format!("shape_index {idx} is out of range")));
                    }
                    let m = crate::scene::format::serialized::load_serialized(&path, idx as u32)
                        .map_err(|err| e.loc.fail(format!("<shape type=\"serialized\">: {err}")))?;
                    // Mitsuba 3 ignores the file's face-normals hint: only the shape's
                    // `face_normals` decides.
                    let corner_uvs = m.uvs.as_ref().map(|uv| {
                        m.triangles
                            .iter()
                            .map(|t| t.map(|k| uv[k as usize]))
                            .collect::<Vec<_>>()
                    });
                    let mesh = crate::scene::Mesh::new(m.name, m.positions, m.normals, m.triangles);
                    match corner_uvs {
                        Some(uv) => mesh.with_uvs(uv),
                        None => mesh,
                    }
                } else {
                    crate::scene::load_mesh(&path.to_string_lossy())
                        .map_err(|err| e.loc.fail(format!("<shape type=\"{}\">: {err}", p.kind)))?
                };
                let mut mesh = mesh;
                // Mitsuba ignores an OBJ's usemtl materials (the shape's BSDF applies), as does
                // this front end; what the reader skipped is said.
                for w in &mesh.warnings {
                    eprintln!("luch: warning: {w}");
                }
                if flip_tex {
                    for c in mesh.uvs.iter_mut().flatten().flatten() {
                        c[1] = 1.0 - c[1];
                    }
                }
                p.finish(&[&common[..], &names[..]].concat())?;
                let geometry = mesh_geometry(mesh, face_normals, flip, &to_world)
                    .ok_or_else(|| e.loc.fail("the mesh is not finite after to_world"))?;
                self.shapes.push(ShapeDesc {
                    name,
                    material,
                    geometry,
                    to_world: Affine::IDENTITY,
                    flip_normals: false,
                });
                return Ok(());
            }
            "rectangle" => {
                p.finish(&common)?;
                let positions = vec![
                    [-1.0, -1.0, 0.0],
                    [1.0, -1.0, 0.0],
                    [1.0, 1.0, 0.0],
                    [-1.0, 1.0, 0.0],
                ];
                let triangles = vec![[0, 1, 2], [2, 3, 0]];
                // Mitsuba's parameterisation: (u, v) = (x + 1, y + 1) / 2.
                let uvs = triangles
                    .iter()
                    .map(|t: &[u32; 3]| {
                        t.map(|k| {
                            let q: [f32; 3] = positions[k as usize];
                            [0.5 * (q[0] + 1.0), 0.5 * (q[1] + 1.0)]
                        })
                    })
                    .collect();
                (
                    Geometry::Triangles {
                        positions,
                        triangles,
                        normals: None,
                        uvs: Some(uvs),
                        tangents: None,
                        source: name.clone(),
                    },
                    Affine::IDENTITY,
                )
            }
            "cube" => {
                p.finish(&common)?;
                let (positions, triangles, uvs) = cube();
                (
                    Geometry::Triangles {
                        positions,
                        triangles,
                        normals: None,
                        uvs: Some(uvs),
                        tangents: None,
                        source: name.clone(),
                    },
                    Affine::IDENTITY,
                )
            }
            "disk" => {
                p.finish(&common)?;
                (Geometry::Disk, Affine::IDENTITY)
            }
            "sphere" => {
                let c = p.vec3("center", [0.0; 3])?;
                let r = p.float("radius", 1.0)?;
                p.finish(&[&common[..], &["center", "radius"][..]].concat())?;
                if r.is_nan() || r <= 0.0 {
                    return Err(e.loc.fail(format!("sphere radius {r} must be positive")));
                }
                (
                    Geometry::Sphere,
                    Affine {
                        linear: [[r, 0.0, 0.0], [0.0, r, 0.0], [0.0, 0.0, r]],
                        translation: c,
                    },
                )
            }
            "cylinder" => {
                let p0 = DVec3::from(p.vec3("p0", [0.0; 3])?);
                let p1 = DVec3::from(p.vec3("p1", [0.0, 0.0, 1.0])?);
                let r = p.float("radius", 1.0)?;
                p.finish(&[&common[..], &["p0", "p1", "radius"][..]].concat())?;
                let axis = p1 - p0;
                if r.is_nan() || r <= 0.0 || axis.length() == 0.0 {
                    return Err(e
                        .loc
                        .fail("cylinder needs a positive radius and distinct end points p0, p1"));
                }
                // Local z along p0 → p1, x and y of length r.
                let f = crate::scene::format::toml::frame(axis.normalize().to_array());
                let col = |j: usize| DVec3::new(f[0][j], f[1][j], f[2][j]);
                let (x, y) = (col(0) * r, col(1) * r);
                (
                    Geometry::Cone {
                        r0: 1.0,
                        r1: 1.0,
                        cap_bottom: false,
                        cap_top: false,
                    },
                    Affine {
                        linear: [0, 1, 2].map(|i| [x[i], y[i], axis[i]]),
                        translation: p0.to_array(),
                    },
                )
            }
            other => {
                return Err(e.loc.fail(format!(
                    "shape \"{other}\" is not supported (supported: obj, ply, serialized, \
                     rectangle, cube, disk, sphere, cylinder)"
                )))
            }
        };
        let m = to_world.then_after(&local);
        if m.inverse_linear().is_none() {
            return Err(e
                .loc
                .fail("to_world is singular (a collapsed axis) or not finite"));
        }
        let shape = match geometry {
            Geometry::Triangles {
                positions,
                triangles,
                source,
                uvs,
                ..
            } => {
                let mut mesh = crate::scene::Mesh::new(source, positions, None, triangles);
                mesh.uvs = uvs;
                ShapeDesc {
                    name,
                    material,
                    geometry: mesh_geometry(mesh, true, flip, &m)
                        .ok_or_else(|| e.loc.fail("the shape is not finite after to_world"))?,
                    to_world: Affine::IDENTITY,
                    flip_normals: false,
                }
            }
            g => ShapeDesc {
                name,
                material,
                geometry: g,
                to_world: m,
                flip_normals: flip,
            },
        };
        self.shapes.push(shape);
        Ok(())
    }

    fn scene_emitter(&mut self, e: &'a Elem) -> Result<()> {
        let p = Props::new(e)?;
        match p.kind {
            "point" => {
                let to_world = p.transform("to_world")?;
                let pos = p.vec3("position", [0.0; 3])?;
                let intensity = p.color("intensity", [1.0; 3], ColorUse::Emission)?;
                p.finish(&["position", "intensity", "to_world"])?;
                self.point_lights.push(PointLight {
                    position: to_world.point(pos),
                    intensity: f3(intensity),
                });
            }
            "spot" => {
                // Mitsuba 3 `spot.cpp`: intensity (default 1), cutoff_angle (default 20°),
                // beam_width (default cutoff · 3/4), to_world; a projected texture is refused.
                if let Some(t) = e
                    .children
                    .iter()
                    .find(|c| c.attr("name") == Some("texture"))
                {
                    return Err(t.loc.fail(
                        "spot: a projected texture is not supported (textures come with \
                         issue 14)",
                    ));
                }
                let to_world = p.transform("to_world")?;
                let intensity = p.color("intensity", [1.0; 3], ColorUse::Emission)?;
                let cutoff = p.float("cutoff_angle", 20.0)? as f32;
                let beam = p.float("beam_width", (cutoff * 3.0 / 4.0) as f64)? as f32;
                p.finish(&["intensity", "cutoff_angle", "beam_width", "to_world"])?;
                if !(cutoff > 0.0 && cutoff <= 180.0 && beam >= 0.0 && beam <= cutoff) {
                    return Err(e.loc.fail(format!(
                        "spot: cutoff_angle {cutoff} and beam_width {beam} must satisfy \
                         0 <= beam_width <= cutoff_angle <= 180 (degrees), cutoff_angle > 0"
                    )));
                }
                if to_world.inverse_linear().is_none() {
                    return Err(e.loc.fail("spot: to_world is singular"));
                }
                self.delta_lights.push(DeltaLight::Spot(SpotLight {
                    to_world,
                    intensity: f3(intensity),
                    cutoff_angle_deg: cutoff,
                    beam_width_deg: beam,
                }));
            }
            "directional" => {
                // Mitsuba 3 `directional.cpp`: irradiance (default 1) and either `direction`
                // (normalised) or `to_world` (the light travels along its +z axis).
                let irradiance = p.color("irradiance", [1.0; 3], ColorUse::Emission)?;
                let d = if p.has("direction") {
                    if p.has("to_world") {
                        return Err(e.loc.fail(
                            "directional: give either 'direction' or 'to_world', not both \
                             (as Mitsuba requires)",
                        ));
                    }
                    let v = DVec3::from(p.vec3("direction", [0.0, 0.0, 1.0])?);
                    if !(v.length() > 0.0 && v.is_finite()) {
                        return Err(e
                            .loc
                            .fail("directional: 'direction' must be finite and non-zero"));
                    }
                    v.normalize()
                } else {
                    // Mitsuba uses to_world·(0, 0, 1) unnormalised, which scales the light by
                    // its length where a BSDF sees the direction: refused unless it is unit.
                    let v = DVec3::from(p.transform("to_world")?.vector([0.0, 0.0, 1.0]));
                    if !v.is_finite() || (v.length() - 1.0).abs() > 1e-5 {
                        return Err(e.loc.fail(format!(
                            "directional: to_world maps +z to a vector of length {} (Mitsuba \
                             would scale the light by it; use a rotation or 'direction')",
                            v.length()
                        )));
                    }
                    v.normalize()
                };
                p.finish(&["irradiance", "direction", "to_world"])?;
                self.delta_lights
                    .push(DeltaLight::Directional(DirectionalLight {
                        direction: d.to_array(),
                        irradiance: f3(irradiance),
                    }));
            }
            "constant" => {
                let radiance = p.color("radiance", [1.0; 3], ColorUse::Emission)?;
                p.finish(&["radiance"])?;
                if self.background.is_some() {
                    return Err(e.loc.fail("a second environment emitter"));
                }
                self.background = Some(Background::Constant(f3(radiance)));
            }
            "area" => {
                return Err(e.loc.fail(
                    "an area emitter must be inside the <shape> that emits (it has no shape here)",
                ))
            }
            "envmap" => {
                // Mitsuba 3 `envmap.cpp`: filename (lat-long, up = +y), scale (default 1),
                // to_world; mis_compensation only at its default (false).
                let file = p.string("filename", "")?;
                if file.is_empty() {
                    return Err(e.loc.fail("envmap: needs a 'filename'"));
                }
                let scale = p.float("scale", 1.0)?;
                if !(scale.is_finite() && scale >= 0.0) {
                    let at = p.get("scale").map_or(&e.loc, |s| &s.loc);
                    return Err(at.fail(format!("envmap: scale {scale} must be finite and >= 0")));
                }
                if p.bool("mis_compensation", false)? {
                    let at = p.get("mis_compensation").map_or(&e.loc, |s| &s.loc);
                    return Err(at.fail("envmap: mis_compensation is not supported"));
                }
                let to_world = p.transform("to_world")?;
                p.finish(&["filename", "scale", "to_world", "mis_compensation"])?;
                let path = e.dir.join(&file);
                let image = crate::scene::envmap::load_envmap(&path)
                    .map_err(|err| e.loc.fail(format!("envmap: {err}")))?;
                let map = crate::scene::envmap::EnvMap {
                    file: path,
                    image: std::sync::Arc::new(image),
                    scale: scale as f32,
                    to_world,
                };
                map.rotation()
                    .map_err(|err| e.loc.fail(format!("envmap: {err}")))?;
                if self.background.is_some() {
                    return Err(e.loc.fail("a second environment emitter"));
                }
                self.background = Some(Background::Map(map));
            }
            other => {
                return Err(e.loc.fail(format!(
                    "emitter \"{other}\" is not supported (supported: area inside a shape, \
                     point, spot, directional, constant, envmap)"
                )));
            }
        }
        Ok(())
    }
}

/// An `area` emitter's radiance.
fn area_emitter(e: &Elem) -> Result<[f32; 3]> {
    let p = Props::new(e)?;
    if p.kind != "area" {
        return Err(e.loc.fail(format!(
            "emitter \"{}\" inside a shape (only \"area\" emitters attach to shapes)",
            p.kind
        )));
    }
    let l = p.color("radiance", [1.0; 3], ColorUse::Emission)?;
    p.finish(&["radiance"])?;
    Ok(f3(l))
}

/// The microfacet parameters: (α_u, α_v, beckmann). `anisotropic` allows alpha_u/alpha_v.
/// The distribution and α_u, α_v of a microfacet BSDF; `textured` holds the values of the
/// alpha parameters given by textures (their means), which count as given.
fn microfacet(p: &Props, anisotropic: bool, textured: &[(&str, f64)]) -> Result<(f32, f32, bool)> {
    let dist = p.choice("distribution", "beckmann", &["beckmann", "ggx"])?;
    let _ = p.bool("sample_visible", true)?;
    let tex = |n: &str| textured.iter().find(|(m, _)| *m == n).map(|&(_, v)| v);
    let has = |n: &str| p.has(n) || tex(n).is_some();
    let float = |n: &str| tex(n).map_or_else(|| p.float(n, 0.1), Ok);
    let (au, av) = if anisotropic && (has("alpha_u") || has("alpha_v")) {
        if has("alpha") {
            let e = p.get("alpha").map_or(&p.elem.loc, |e| &e.loc);
            return Err(e.fail("give either 'alpha' or 'alpha_u' and 'alpha_v', not both"));
        }
        (float("alpha_u")?, float("alpha_v")?)
    } else {
        let a = float("alpha")?;
        (a, a)
    };
    for (n, a) in [("alpha", au), ("alpha", av)] {
        if a.is_nan() || a < 0.0 {
            return Err(p
                .elem
                .loc
                .fail(format!("{n} {a} must be a non-negative number")));
        }
    }
    Ok((au as f32, av as f32, dist == "beckmann"))
}

/// int_ior / ext_ior, each a number or one of Mitsuba's named materials.
fn ior_ratio(p: &Props, int_default: f64) -> Result<f32> {
    let ior = |name: &str, default: f64| -> Result<f64> {
        let Some(e) = p.get(name) else {
            return Ok(default);
        };
        let v = match e.tag.as_str() {
            "float" | "integer" => super::props::number(e, e.req("value")?)?,
            "string" => {
                let s = e.req("value")?;
                NAMED_IOR
                    .iter()
                    .find(|(n, _)| n.eq_ignore_ascii_case(s))
                    .map(|(_, v)| *v)
                    .ok_or_else(|| {
                        e.loc.fail(format!(
                            "unknown IOR name {s:?} (known: {})",
                            NAMED_IOR
                                .iter()
                                .map(|(n, _)| *n)
                                .collect::<Vec<_>>()
                                .join(", ")
                        ))
                    })?
            }
            t => {
                return Err(e
                    .loc
                    .fail(format!("'{name}' must be a float or a name, found <{t}>")))
            }
        };
        if v.is_nan() || v <= 0.0 {
            return Err(e.loc.fail(format!("{name} {v} must be positive")));
        }
        Ok(v)
    };
    let (i, x) = (ior("int_ior", int_default)?, ior("ext_ior", AIR)?);
    Ok((i / x) as f32)
}

/// A conductor's η and k: given (`eta`, `k`), or by `material` name; relative to `ext_eta`.
fn conductor_ior(p: &Props) -> Result<([f64; 3], [f64; 3])> {
    let (eta, k) = if p.has("eta") || p.has("k") {
        if p.has("material") {
            let e = p.get("material").unwrap();
            return Err(e
                .loc
                .fail("give either 'material' or 'eta' and 'k', not both"));
        }
        (
            p.color("eta", [0.0; 3], ColorUse::Unbounded)?,
            p.color("k", [1.0; 3], ColorUse::Unbounded)?,
        )
    } else {
        let name = p.string("material", "none")?;
        super::spectrum::named_conductor(&name).ok_or_else(|| {
            let at = p
                .get("material")
                .map(|e| e.loc.clone())
                .unwrap_or(p.elem.loc.clone());
            at.fail(format!(
                "unknown conductor material {name:?} (known: {})",
                super::spectrum::NAMED_CONDUCTORS
                    .iter()
                    .map(|c| c.0)
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        })?
    };
    // Mitsuba 0.5's exterior IOR of a conductor: the relative η and k are divided by it.
    let ext = p.float("ext_eta", 1.0)?;
    if ext.is_nan() || ext <= 0.0 {
        return Err(p.elem.loc.fail(format!("ext_eta {ext} must be positive")));
    }
    Ok((eta.map(|x| x / ext), k.map(|x| x / ext)))
}

/// Triangles in world space from a mesh: `to_world` baked in; flat (`face_normals`, or no
/// normals in the file and Mitsuba's default of computed vertex normals below) or smooth.
fn mesh_geometry(
    mesh: crate::scene::Mesh,
    face_normals: bool,
    flip: bool,
    to_world: &Affine,
) -> Option<Geometry> {
    let given = if face_normals { None } else { mesh.normals };
    let compute = !face_normals && given.is_none();
    let mut triangles = mesh.triangles;
    let mut uvs = mesh.uvs;
    if flip {
        crate::scene::desc::reverse_winding(&mut triangles, &mut uvs);
    }
    let given = given.map(|ns| {
        if flip {
            ns.iter().map(|n| n.map(|x| -x)).collect()
        } else {
            ns
        }
    });
    let g = bake(
        mesh.positions,
        triangles,
        given,
        uvs,
        None,
        mesh.name,
        to_world,
    )?;
    Some(match g {
        Geometry::Triangles {
            positions,
            triangles,
            normals,
            uvs,
            tangents,
            source,
        } => {
            let normals = if compute {
                Some(angle_weighted_normals(&positions, &triangles))
            } else {
                normals
            };
            Geometry::Triangles {
                positions,
                triangles,
                normals,
                uvs,
                tangents,
                source,
            }
        }
        g => g,
    })
}

/// Vertex normals as Mitsuba computes them when a mesh has none: the sum of the adjacent
/// faces' unit normals weighted by the face's angle at the vertex (Thürmer & Wüthrich,
/// "Computing Vertex Normals from Polygonal Facets", JGT 3(1), 1998). A vertex whose sum
/// vanishes gets its first face's normal (+z if on no face).
fn angle_weighted_normals(p: &[[f32; 3]], tris: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let d = |i: u32| DVec3::from(p[i as usize].map(f64::from));
    let mut sum = vec![DVec3::ZERO; p.len()];
    let mut first: Vec<Option<DVec3>> = vec![None; p.len()];
    for t in tris {
        let v = t.map(d);
        let n = (v[1] - v[0]).cross(v[2] - v[0]);
        let len = n.length();
        if len.is_nan() || len <= 0.0 {
            continue;
        }
        let n = n / len;
        for k in 0..3 {
            let e1 = (v[(k + 1) % 3] - v[k]).normalize();
            let e2 = (v[(k + 2) % 3] - v[k]).normalize();
            let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
            let i = t[k] as usize;
            sum[i] += n * angle;
            first[i].get_or_insert(n);
        }
    }
    sum.iter()
        .zip(&first)
        .map(|(s, f)| {
            let l = s.length();
            let n = if l > 1e-12 {
                *s / l
            } else {
                f.unwrap_or(DVec3::Z)
            };
            [n.x as f32, n.y as f32, n.z as f32]
        })
        .collect()
}

/// [−1, 1]³ as 12 outward-facing triangles.
/// Mitsuba 3's `cube` mesh: [−1, 1]³, four vertices per face (−y, +y, +x, +z, −x, −z, in
/// Mitsuba's order), faces wound outward, each face's corners at (0, 1), (1, 1), (1, 0),
/// (0, 0) in uv (so a texture lands on each face as it does in Mitsuba). Returns positions,
/// triangles and per-corner (u, v).
#[allow(clippy::type_complexity)]
fn cube() -> (Vec<[f32; 3]>, Vec<[u32; 3]>, Vec<[[f32; 2]; 3]>) {
    const P: [[f32; 3]; 24] = [
        [1.0, -1.0, -1.0],
        [1.0, -1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, 1.0, 1.0],
        [1.0, 1.0, 1.0],
        [1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [1.0, 1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, -1.0, 1.0],
        [1.0, 1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, -1.0, 1.0],
        [-1.0, 1.0, 1.0],
        [-1.0, 1.0, -1.0],
        [-1.0, -1.0, -1.0],
        [1.0, 1.0, -1.0],
        [1.0, -1.0, -1.0],
        [-1.0, -1.0, -1.0],
        [-1.0, 1.0, -1.0],
    ];
    const UV: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let mut triangles = Vec::new();
    for f in 0..6u32 {
        let b = 4 * f;
        triangles.push([b, b + 1, b + 2]);
        triangles.push([b + 3, b, b + 2]);
    }
    let uvs = triangles
        .iter()
        .map(|t| t.map(|k| UV[k as usize % 4]))
        .collect();
    (P.to_vec(), triangles, uvs)
}

/// A `<texture>`: Mitsuba's `checkerboard` with constant colours (`bitmap` comes with issue
/// 14).
fn read_texture(e: &Elem, images: &mut ImageCache) -> Result<TextureDesc> {
    let p = Props::new(e)?;
    match p.kind {
        "checkerboard" => {
            // Mitsuba 3's defaults.
            let color0 = p.color("color0", [0.4; 3], ColorUse::Reflectance)?;
            let color1 = p.color("color1", [0.2; 3], ColorUse::Reflectance)?;
            let m = p.transform("to_uv")?;
            p.finish(&["color0", "color1", "to_uv"])?;
            let to_uv = to_uv_rows(e, &m, "checkerboard")?;
            Ok(TextureDesc::Checkerboard {
                color0: f3(color0),
                color1: f3(color1),
                to_uv,
            })
        }
        "bitmap" => {
            let file = p.string("filename", "")?;
            if file.is_empty() {
                return Err(e.loc.fail("texture \"bitmap\" needs a 'filename'"));
            }
            let filter = match p
                .choice("filter_type", "bilinear", &["bilinear", "nearest"])?
                .as_str()
            {
                "nearest" => TexFilter::Nearest,
                _ => TexFilter::Bilinear,
            };
            let wrap = match p
                .choice("wrap_mode", "repeat", &["repeat", "mirror", "clamp"])?
                .as_str()
            {
                "mirror" => TexWrap::Mirror,
                "clamp" => TexWrap::Clamp,
                _ => TexWrap::Repeat,
            };
            let raw = p.bool("raw", false)?;
            // Storage precision: luch keeps 8-bit data as bytes and the rest as f32, which
            // is what `variant` and `fp32` give in the single-precision variants (fp16 would
            // round the texels: not supported).
            p.choice("format", "variant", &["variant", "fp32"])?;
            // Mitsuba's hardware-texture switch: no effect on the values.
            p.bool("accel", true)?;
            let m = p.transform("to_uv")?;
            p.finish(&[
                "filename",
                "filter_type",
                "wrap_mode",
                "raw",
                "to_uv",
                "format",
                "accel",
            ])?;
            let to_uv = to_uv_rows(e, &m, "bitmap")?;
            let image = images
                .load(&e.dir.join(&file), raw)
                .map_err(|err| e.loc.fail(format!("texture \"bitmap\": {err}")))?;
            Ok(TextureDesc::Bitmap {
                image: SharedImage(image),
                filter,
                wrap: [wrap; 2],
                to_uv,
            })
        }
        other => Err(e.loc.fail(format!(
            "texture \"{other}\" is not supported (supported: bitmap, checkerboard)"
        ))),
    }
}

/// Mitsuba reduces a texture's 4×4 `to_uv` to a 2-D affine map by dropping z.
fn to_uv_rows(e: &Elem, m: &Affine, what: &str) -> Result<[[f32; 3]; 2]> {
    let row = |i: usize| [m.linear[i][0], m.linear[i][1], m.translation[i]];
    let to_uv = [row(0), row(1)].map(|r| r.map(|x| x as f32));
    if to_uv.iter().flatten().any(|x| !x.is_finite()) {
        return Err(e.loc.fail(format!("{what}: to_uv is not finite in f32")));
    }
    Ok(to_uv)
}

/// The camera, the film, and the sequence the sensor's `<sampler>` asks for (None: no sampler).
type Sensor = (CameraDesc, FilmDesc, Option<SampleSequence>);

fn read_sensor(e: &Elem) -> Result<Sensor> {
    let p = Props::new(e)?;
    if !matches!(p.kind, "perspective" | "thinlens") {
        return Err(e.loc.fail(format!(
            "sensor \"{}\" is not supported (supported: perspective, thinlens)",
            p.kind
        )));
    }
    let mut film = FilmDesc {
        width: 768,
        height: 576,
        spp: 4,
        ..FilmDesc::default()
    };
    let mut have_film = false;
    let mut sequence = None;
    for o in p.objects() {
        match o.tag.as_str() {
            "film" => {
                read_film(o, &mut film)?;
                have_film = true;
            }
            "sampler" => sequence = Some(read_sampler(o, &mut film)?),
            t => {
                return Err(o.loc.fail(format!(
                    "<{t}> inside a sensor (expected <film> or <sampler>)"
                )))
            }
        }
    }
    let _ = have_film;
    let to_world = p.invertible_transform("to_world")?;
    let fov = p.float("fov", f64::NAN)?;
    let fov = if fov.is_nan() {
        if p.has("focal_length") {
            let f = p.string("focal_length", "50mm")?;
            focal_length_to_fov(e, &f)?
        } else {
            // Mitsuba's default: focal_length 50mm on a 36 mm film, along x.
            focal_length_to_fov(e, "50mm")?
        }
    } else {
        fov
    };
    if !(fov > 0.0 && fov < 180.0) {
        return Err(e.loc.fail(format!("fov {fov} must be in (0, 180) degrees")));
    }
    let axis = p.choice(
        "fov_axis",
        "x",
        &["x", "y", "diagonal", "smaller", "larger"],
    )?;
    let near = p.float("near_clip", 1e-2)?;
    let far = p.float("far_clip", 1e4)?;
    if !(near >= 0.0 && far > near) {
        return Err(e.loc.fail(format!(
            "near_clip {near} and far_clip {far}: need 0 <= near_clip < far_clip"
        )));
    }
    let focus = p.float("focus_distance", 0.0)?;
    let (w, h) = (film.width as f64, film.height as f64);
    let t = (fov.to_radians() / 2.0).tan();
    let t_y = match axis.as_str() {
        "y" => t,
        "x" => t * h / w,
        "diagonal" => t * h / (w * w + h * h).sqrt(),
        "smaller" if w < h => t * h / w,
        "smaller" => t,
        "larger" if w > h => t * h / w,
        _ => t,
    };
    let fov_y_deg = 2.0 * t_y.atan().to_degrees();
    let lens = if p.kind == "thinlens" {
        let r = p.float("aperture_radius", 0.0)?;
        if r.is_nan() || r < 0.0 || focus.is_nan() || focus <= 0.0 {
            return Err(e
                .loc
                .fail("thinlens needs aperture_radius >= 0 and focus_distance > 0"));
        }
        Some(ThinLens {
            aperture_radius: r as f32,
            focus_distance: focus as f32,
        })
    } else {
        None
    };
    let mut names = vec![
        "to_world",
        "fov",
        "focal_length",
        "fov_axis",
        "near_clip",
        "far_clip",
        "focus_distance",
    ];
    if p.kind == "thinlens" {
        names.push("aperture_radius");
    }
    p.finish(&names)?;
    // Mitsuba's camera frame: local +z forward, +y up, +x = the image's left.
    let o = DVec3::from(to_world.point([0.0; 3]));
    let fwd = DVec3::from(to_world.vector([0.0, 0.0, 1.0]));
    let up = DVec3::from(to_world.vector([0.0, 1.0, 0.0]));
    let left = DVec3::from(to_world.vector([1.0, 0.0, 0.0]));
    if fwd.length() == 0.0 || up.length() == 0.0 || !fwd.is_finite() {
        return Err(e.loc.fail("the sensor's to_world is singular"));
    }
    // luch's camera derives the image's left as up × forward: a to_world whose x axis points
    // the other way would mirror the image.
    if up.cross(fwd).dot(left) <= 0.0 {
        return Err(e.loc.fail(
            "the sensor's to_world mirrors the image (its x axis is not up × forward); \
             mirrored cameras are not supported",
        ));
    }
    let camera = CameraDesc {
        eye: o.to_array(),
        look_at: (o + fwd.normalize()).to_array(),
        up: up.normalize().to_array(),
        fov_y_deg,
        lens,
        clip: Some([near, far]),
    };
    Ok((camera, film, sequence))
}

/// Mitsuba's `focal_length` ("50mm") → horizontal fov for a 36 mm wide film.
fn focal_length_to_fov(e: &Elem, f: &str) -> Result<f64> {
    let v = f.trim().trim_end_matches("mm");
    let mm: f64 = v
        .trim()
        .parse()
        .ok()
        .filter(|x: &f64| *x > 0.0 && x.is_finite())
        .ok_or_else(|| {
            e.loc
                .fail(format!("focal_length {f:?} is not a length such as 50mm"))
        })?;
    Ok(2.0 * (18.0 / mm).atan().to_degrees())
}

/// The film's crop window (Mitsuba's `crop_offset_x/y`, default 0, and `crop_width/height`,
/// default the film's size): it must lie inside the `w × h` film, offsets ≥ 0, sizes ≥ 1,
/// as Mitsuba requires. None when it covers the film.
fn read_crop(p: &Props, e: &Elem, w: i64, h: i64) -> Result<Option<Crop>> {
    let at = |name: &str| p.get(name).map(|x| x.loc.clone()).unwrap_or(e.loc.clone());
    let mut v = [0i64; 4];
    for (k, (name, default, min)) in [
        ("crop_offset_x", 0, 0),
        ("crop_offset_y", 0, 0),
        ("crop_width", w, 1),
        ("crop_height", h, 1),
    ]
    .into_iter()
    .enumerate()
    {
        v[k] = p.int(name, default)?;
        if v[k] < min {
            return Err(at(name).fail(format!(
                "{name} = {} must be {}",
                v[k],
                if min == 0 {
                    "at least 0 (an offset into the film)"
                } else {
                    "at least 1"
                }
            )));
        }
    }
    let [cx, cy, cw, ch] = v;
    for (axis, off, size, full, size_name) in [
        ("x", cx, cw, w, "crop_width"),
        ("y", cy, ch, h, "crop_height"),
    ] {
        if off.saturating_add(size) > full {
            let side = if axis == "x" { "width" } else { "height" };
            let name = if p.has(size_name) {
                size_name.to_string()
            } else {
                format!("crop_offset_{axis}")
            };
            return Err(at(&name).fail(format!(
                "the crop window does not lie inside the film: crop_offset_{axis} {off} + \
                 {size_name} {size}{} > film {side} {full}",
                if p.has(size_name) {
                    ""
                } else {
                    " (default: the film's)"
                }
            )));
        }
    }
    if (cx, cy, cw, ch) == (0, 0, w, h) {
        return Ok(None);
    }
    Ok(Some(Crop {
        x: cx as u32,
        y: cy as u32,
        width: cw as u32,
        height: ch as u32,
    }))
}

fn read_film(e: &Elem, film: &mut FilmDesc) -> Result<()> {
    let p = Props::new(e)?;
    if !matches!(p.kind, "hdrfilm" | "ldrfilm") {
        return Err(e.loc.fail(format!(
            "film \"{}\" is not supported (supported: hdrfilm, ldrfilm)",
            p.kind
        )));
    }
    let w = p.int("width", 768)?;
    let h = p.int("height", 576)?;
    if !(1..=1 << 16).contains(&w) || !(1..=1 << 16).contains(&h) {
        return Err(e
            .loc
            .fail(format!("film size {w}×{h}: each side must be 1 to 65536")));
    }
    film.crop = read_crop(&p, e, w, h)?;
    for (n, d) in [
        ("file_format", "openexr"),
        ("pixel_format", "rgb"),
        ("component_format", "float16"),
        ("tonemap_method", "gamma"),
    ] {
        let _ = p.string(n, d)?;
    }
    for n in [
        "banner",
        "high_quality_edges",
        "attach_log",
        "sample_border",
    ] {
        let _ = p.bool(n, false)?;
    }
    // ldrfilm's tone mapping: luch writes linear EXR or sRGB PNG by the output's extension;
    // an exposure or a gamma other than sRGB's would change the image, so they are refused.
    for (name, default) in [("gamma", -1.0), ("exposure", 0.0)] {
        let v = p.float(name, default)?;
        if v != default {
            let at = p.get(name).map(|x| x.loc.clone()).unwrap_or(e.loc.clone());
            return Err(at.fail(format!(
                "{} {name} = {v} is not supported (luch writes linear EXR or sRGB PNG; give \
                 the default {default} and tone-map afterwards)",
                p.kind
            )));
        }
    }
    film.width = w as u32;
    film.height = h as u32;
    // Mitsuba's default reconstruction filter.
    film.filter = Filter::MitsubaGaussian { stddev: 0.5 };
    for o in p.objects() {
        if o.tag != "rfilter" {
            return Err(o
                .loc
                .fail(format!("<{}> inside a film (expected <rfilter>)", o.tag)));
        }
        let f = Props::new(o)?;
        film.filter = match f.kind {
            "box" => {
                f.finish(&[])?;
                Filter::Box
            }
            "tent" => {
                let r = f.float("radius", 1.0)?;
                f.finish(&["radius"])?;
                if !(r > 0.0 && r.is_finite()) {
                    return Err(o.loc.fail(format!("tent radius {r} must be positive")));
                }
                Filter::Tent { radius: r as f32 }
            }
            "gaussian" => {
                let s = f.float("stddev", 0.5)?;
                f.finish(&["stddev"])?;
                if !(s > 0.0 && s.is_finite()) {
                    return Err(o.loc.fail(format!("gaussian stddev {s} must be positive")));
                }
                Filter::MitsubaGaussian { stddev: s as f32 }
            }
            other => {
                return Err(o.loc.fail(format!(
                    "rfilter \"{other}\" is not supported (supported: box, tent, gaussian)"
                )))
            }
        };
    }
    p.finish(&[
        "width",
        "height",
        "crop_offset_x",
        "crop_offset_y",
        "crop_width",
        "crop_height",
        "file_format",
        "pixel_format",
        "component_format",
        "tonemap_method",
        "banner",
        "high_quality_edges",
        "attach_log",
        "sample_border",
        "gamma",
        "exposure",
    ])?;
    Ok(())
}

/// A sensor's `<sampler>`: its sample count into `film`, and the sequence luch draws for it:
/// `independent` stays independent; the stratified and low-discrepancy ones (stratified,
/// multijitter, orthogonal, ldsampler, sobol, zsobol, halton, hammersley) become luch's
/// Owen-scrambled Sobol.
fn read_sampler(e: &Elem, film: &mut FilmDesc) -> Result<SampleSequence> {
    let p = Props::new(e)?;
    const SAMPLERS: &[&str] = &[
        "independent",
        "stratified",
        "multijitter",
        "orthogonal",
        "ldsampler",
        "sobol",
        "zsobol",
        "halton",
        "hammersley",
    ];
    if !SAMPLERS.contains(&p.kind) {
        return Err(e.loc.fail(format!(
            "sampler \"{}\" is not known (known: {})",
            p.kind,
            SAMPLERS.join(", ")
        )));
    }
    let n = p.int("sample_count", 4)?;
    if !(1..=1 << 24).contains(&n) {
        return Err(e
            .loc
            .fail(format!("sample_count {n} must be 1 to 16777216")));
    }
    let _ = p.int("seed", 0)?;
    let _ = p.bool("jitter", true)?;
    let _ = p.bool("randomize", true)?;
    let _ = p.int("dimension", 0)?;
    let _ = p.int("scramble_type", 0)?;
    p.finish(&[
        "sample_count",
        "seed",
        "jitter",
        "randomize",
        "dimension",
        "scramble_type",
    ])?;
    // Every sampler is unbiased, so luch's own samplers give the same expected image (the
    // noise differs). The pixel positions come from the sequence (no separate pixel grid).
    film.spp = n as u32;
    film.sampler = PixelSampler::Random;
    Ok(if p.kind == "independent" {
        SampleSequence::Independent
    } else {
        SampleSequence::Sobol
    })
}

fn read_integrator(e: &Elem) -> Result<IntegratorDesc> {
    let p = Props::new(e)?;
    let max_depth = |p: &Props| -> Result<Option<u32>> {
        let d = p.int("max_depth", -1)?;
        match d {
            -1 => Ok(None),
            d if (0..=u32::MAX as i64 - 1).contains(&d) => Ok(Some(d as u32)),
            d => Err(p.get("max_depth").unwrap().loc.fail(format!(
                "max_depth {d}: expected −1 (unlimited) or a depth >= 0"
            ))),
        }
    };
    let d = match p.kind {
        // volpath without media is the path tracer.
        "path" | "volpath" | "volpathmis" => {
            let max_depth = max_depth(&p)?;
            let rr = p.int("rr_depth", 5)?;
            let hide = p.bool("hide_emitters", false)?;
            if !(0..=u32::MAX as i64).contains(&rr) {
                return Err(e.loc.fail(format!("rr_depth {rr} must be >= 0")));
            }
            p.finish(&["max_depth", "rr_depth", "hide_emitters"])?;
            IntegratorDesc {
                kind: IntegratorKind::Path,
                max_depth,
                rr_depth: rr as u32,
                hide_emitters: hide,
                ..IntegratorDesc::default()
            }
        }
        // Bidirectional path tracing (pbrt's and Mitsuba 0.6's `bdpt`: max_depth, rr_depth;
        // Mitsuba 0.6's lightImage/sampleDirect are what luch's BDPT always does).
        "bdpt" => {
            let max_depth = max_depth(&p)?;
            let rr = p.int("rr_depth", 5)?;
            if !(0..=u32::MAX as i64).contains(&rr) {
                return Err(e.loc.fail(format!("rr_depth {rr} must be >= 0")));
            }
            let _ = p.bool("light_image", true)?;
            let _ = p.bool("sample_direct", true)?;
            p.finish(&["max_depth", "rr_depth", "light_image", "sample_direct"])?;
            IntegratorDesc {
                kind: IntegratorKind::Bdpt,
                max_depth,
                rr_depth: rr as u32,
                ..IntegratorDesc::default()
            }
        }
        // Primary-sample-space MLT (Mitsuba 0.6's `pssmlt`: maxDepth, rrDepth, pLarge,
        // luminanceSamples (the bootstrap), bidirectional = true (over BDPT, as luch's);
        // directSamples and twoStage change only the efficiency, not the image's expectation).
        "pssmlt" => {
            let max_depth = max_depth(&p)?;
            let rr = p.int("rr_depth", 5)?;
            if !(0..=u32::MAX as i64).contains(&rr) {
                return Err(e.loc.fail(format!("rr_depth {rr} must be >= 0")));
            }
            let p_large = p.float("p_large", 0.3)?;
            if !(0.0..=1.0).contains(&p_large) {
                return Err(e
                    .loc
                    .fail(format!("p_large {p_large}: expected a number in [0, 1]")));
            }
            let boot = p.int("luminance_samples", 100_000)?;
            if !(1..=crate::integrator::mlt::MAX_BOOTSTRAP as i64).contains(&boot) {
                return Err(e.loc.fail(format!(
                    "luminance_samples {boot}: expected 1 to {}",
                    crate::integrator::mlt::MAX_BOOTSTRAP
                )));
            }
            if !p.bool("bidirectional", true)? {
                return Err(e.loc.fail(
                    "pssmlt with bidirectional = false (over a unidirectional path tracer) is \
                     not supported: luch's MLT runs over BDPT"
                        .to_string(),
                ));
            }
            let _ = p.int("direct_samples", 16)?;
            let _ = p.bool("two_stage", false)?;
            p.finish(&[
                "max_depth",
                "rr_depth",
                "p_large",
                "luminance_samples",
                "bidirectional",
                "direct_samples",
                "two_stage",
            ])?;
            IntegratorDesc {
                kind: IntegratorKind::Mlt,
                max_depth,
                rr_depth: rr as u32,
                mlt: crate::scene::desc::MltDesc {
                    large_step: p_large as f32,
                    bootstrap: boot as u32,
                    ..Default::default()
                },
                ..IntegratorDesc::default()
            }
        }
        // Direct illumination: emitters seen directly and one bounce of light, both with MIS,
        // which is the path tracer stopped at depth 2 (same expectation, any sample counts).
        "direct" => {
            let _ = p.int("emitter_samples", 1)?;
            let _ = p.int("bsdf_samples", 1)?;
            // Mitsuba's `direct` hides emitters by the same rule (camera rays skip area
            // emitters, no environment).
            let hide = p.bool("hide_emitters", false)?;
            p.finish(&["emitter_samples", "bsdf_samples", "hide_emitters"])?;
            IntegratorDesc {
                kind: IntegratorKind::Path,
                max_depth: Some(2),
                rr_depth: u32::MAX,
                hide_emitters: hide,
                ..IntegratorDesc::default()
            }
        }
        // Stochastic progressive photon mapping (Mitsuba 0.6's `sppm`: photonCount,
        // initialRadius (0 = automatic), alpha, maxDepth; Mitsuba 3 has none).
        "sppm" => {
            let max_depth = max_depth(&p)?;
            let count = p.int("photon_count", 250_000)?;
            if !(1..=crate::integrator::sppm::MAX_PHOTONS as i64).contains(&count) {
                return Err(e.loc.fail(format!(
                    "photon_count {count}: expected 1 to {}",
                    crate::integrator::sppm::MAX_PHOTONS
                )));
            }
            let radius = p.float("initial_radius", 0.0)?;
            let alpha = p.float("alpha", 0.7)?;
            if !(radius >= 0.0 && radius.is_finite()) {
                return Err(e
                    .loc
                    .fail(format!("initial_radius {radius}: expected >= 0")));
            }
            if !(alpha > 0.0 && alpha < 1.0) {
                return Err(e
                    .loc
                    .fail(format!("alpha {alpha}: expected a number in (0, 1)")));
            }
            let _ = p.int("granularity", 0)?;
            let _ = p.int("rr_depth", 5)?;
            let _ = p.int("max_passes", -1)?;
            p.finish(&[
                "max_depth",
                "photon_count",
                "initial_radius",
                "alpha",
                "granularity",
                "rr_depth",
                "max_passes",
            ])?;
            IntegratorDesc {
                kind: IntegratorKind::Sppm,
                max_depth,
                sppm: crate::scene::desc::SppmDesc {
                    photons_per_pass: Some(count as u64),
                    initial_radius: (radius > 0.0).then_some(radius as f32),
                    alpha: alpha as f32,
                },
                ..IntegratorDesc::default()
            }
        }
        other => {
            return Err(e.loc.fail(format!(
                "integrator \"{other}\" is not supported (supported: path, volpath without \
                 media, direct, sppm, bdpt, pssmlt)"
            )))
        }
    };
    Ok(d)
}

fn f3(c: [f64; 3]) -> [f32; 3] {
    c.map(|x| x as f32)
}
