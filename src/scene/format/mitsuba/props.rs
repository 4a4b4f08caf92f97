//! A Mitsuba plugin's parameters as the semantic layer reads them: typed getters with
//! defaults, the nested objects, and a check that every parameter given was used (Mitsuba 3
//! refuses unreferenced properties too, so a misspelt name never silently changes the image).

use super::spectrum::{self, ColorUse};
use super::xml::Elem;
use crate::scene::desc::Affine;
use crate::Result;
use std::cell::Cell;

/// Property tags (everything else inside a plugin is a nested object or `<ref>`).
const PROPERTY_TAGS: &[&str] = &[
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "vector",
    "point",
    "transform",
];

/// Object tags that may appear inside a plugin.
pub const OBJECT_TAGS: &[&str] = &[
    "bsdf",
    "emitter",
    "shape",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "integrator",
    "texture",
    "medium",
    "phase",
    "volume",
];

/// One plugin element (`<bsdf type="…">` …) and its parameters.
pub struct Props<'a> {
    pub elem: &'a Elem,
    pub kind: &'a str,
    props: Vec<(&'a Elem, &'a str, Cell<bool>)>,
    /// Nested objects and refs, with whether the plugin took them.
    objects: Vec<(&'a Elem, Cell<bool>)>,
}

impl<'a> Props<'a> {
    /// The parameters of plugin element `e` (its `type` attribute is the plugin name).
    pub fn new(e: &'a Elem) -> Result<Self> {
        // A misspelt attribute (`tpye`, `nmae`, `vlaue`) is refused as Mitsuba refuses it,
        // rather than read as absent.
        e.only_attrs(&["type", "id", "name"])?;
        let kind = e.req("type")?;
        let mut props: Vec<(&Elem, &str, Cell<bool>)> = Vec::new();
        let mut objects = Vec::new();
        for c in &e.children {
            if PROPERTY_TAGS.contains(&c.tag.as_str()) {
                if matches!(c.tag.as_str(), "float" | "integer" | "boolean" | "string") {
                    c.only_attrs(&["name", "value"])?;
                }
                let name = c.req("name")?;
                if let Some((prev, _, _)) = props.iter().find(|(_, n, _)| *n == name) {
                    return Err(c.loc.fail(format!(
                        "parameter '{name}' given twice in <{} type=\"{kind}\"> (first at {})",
                        e.tag, prev.loc
                    )));
                }
                props.push((c, name, Cell::new(false)));
            } else if OBJECT_TAGS.contains(&c.tag.as_str()) || c.tag == "ref" {
                objects.push((c, Cell::new(false)));
            } else {
                return Err(c.loc.fail(format!(
                    "unknown tag <{}> in <{} type=\"{kind}\"> (expected a property: {}; an object: {}; or <ref>)",
                    c.tag,
                    e.tag,
                    PROPERTY_TAGS.join(", "),
                    OBJECT_TAGS.join(", ")
                )));
            }
        }
        Ok(Self {
            elem: e,
            kind,
            props,
            objects,
        })
    }

    pub fn what(&self) -> String {
        format!("<{} type=\"{}\">", self.elem.tag, self.kind)
    }

    /// The property element named `name`, marked used.
    pub fn get(&self, name: &str) -> Option<&'a Elem> {
        self.props
            .iter()
            .find(|(_, n, _)| *n == name)
            .map(|(e, _, used)| {
                used.set(true);
                *e
            })
    }

    pub fn has(&self, name: &str) -> bool {
        self.props.iter().any(|(_, n, _)| *n == name)
    }

    fn expect_tag(&self, e: &Elem, tags: &[&str]) -> Result<()> {
        if tags.contains(&e.tag.as_str()) {
            return Ok(());
        }
        Err(e.loc.fail(format!(
            "parameter '{}' of {} must be <{}>, found <{}>",
            e.attr("name").unwrap_or("?"),
            self.what(),
            tags.join("> or <"),
            e.tag
        )))
    }

    pub fn float(&self, name: &str, default: f64) -> Result<f64> {
        match self.get(name) {
            None => Ok(default),
            Some(e) => {
                self.expect_tag(e, &["float", "integer"])?;
                number(e, e.req("value")?)
            }
        }
    }

    pub fn float_opt(&self, name: &str) -> Result<Option<f64>> {
        if self.has(name) {
            self.float(name, 0.0).map(Some)
        } else {
            Ok(None)
        }
    }

    pub fn int(&self, name: &str, default: i64) -> Result<i64> {
        match self.get(name) {
            None => Ok(default),
            Some(e) => {
                self.expect_tag(e, &["integer"])?;
                let v = e.req("value")?;
                v.trim().parse::<i64>().map_err(|_| {
                    e.loc
                        .fail(format!("parameter '{name}': {v:?} is not an integer"))
                })
            }
        }
    }

    pub fn bool(&self, name: &str, default: bool) -> Result<bool> {
        match self.get(name) {
            None => Ok(default),
            Some(e) => {
                self.expect_tag(e, &["boolean"])?;
                match e.req("value")?.trim() {
                    "true" | "1" => Ok(true),
                    "false" | "0" => Ok(false),
                    v => Err(e.loc.fail(format!(
                        "parameter '{name}': {v:?} is not a boolean (true or false)"
                    ))),
                }
            }
        }
    }

    pub fn string(&self, name: &str, default: &str) -> Result<String> {
        match self.get(name) {
            None => Ok(default.to_string()),
            Some(e) => {
                self.expect_tag(e, &["string"])?;
                Ok(e.req("value")?.to_string())
            }
        }
    }

    /// A string parameter that must be one of `allowed`.
    pub fn choice(&self, name: &str, default: &str, allowed: &[&str]) -> Result<String> {
        let v = self.string(name, default)?;
        if allowed.contains(&v.as_str()) {
            return Ok(v);
        }
        let at = self.get(name).map(|e| e.loc.clone()).unwrap();
        Err(at.fail(format!(
            "parameter '{name}' of {}: {v:?} is not supported (expected one of: {})",
            self.what(),
            allowed.join(", ")
        )))
    }

    /// A `<point>` or `<vector>` (attributes x, y, z, or value="x, y, z").
    pub fn vec3(&self, name: &str, default: [f64; 3]) -> Result<[f64; 3]> {
        match self.get(name) {
            None => Ok(default),
            Some(e) => {
                self.expect_tag(e, &["point", "vector"])?;
                xyz(e, 0.0)
            }
        }
    }

    /// A colour parameter: `<rgb>`, `<spectrum>`, `<float>` (grey), reduced to linear RGB as
    /// Mitsuba's RGB mode does (`use_` says whether it is a reflectance, an emitter's radiance
    /// or an unbounded quantity such as η).
    pub fn color(&self, name: &str, default: [f64; 3], use_: ColorUse) -> Result<[f64; 3]> {
        if let Some(e) = self.get(name) {
            return match e.tag.as_str() {
                "rgb" => {
                    let v = e.req("value")?;
                    let c = numbers(e, v)?;
                    let c = match c.as_slice() {
                        [g] => [*g; 3],
                        [r, g, b] => [*r, *g, *b],
                        _ => {
                            return Err(e.loc.fail(format!(
                                "parameter '{name}': <rgb value={v:?}> needs 1 or 3 numbers"
                            )))
                        }
                    };
                    check_color(e, name, c, use_)
                }
                "spectrum" => {
                    let c = spectrum::parse(e, use_)?;
                    check_color(e, name, c, use_)
                }
                "float" | "integer" => {
                    let g = number(e, e.req("value")?)?;
                    check_color(e, name, [g; 3], use_)
                }
                _ => Err(e.loc.fail(format!(
                    "parameter '{name}' of {} must be <rgb>, <spectrum> or <float>, found <{}>",
                    self.what(),
                    e.tag
                ))),
            };
        }
        // A texture given as a nested object or a <ref name=…>.
        if let Some((o, _)) = self.named_object(name) {
            return Err(o.loc.fail(format!(
                "parameter '{name}' of {}: textures are not supported here (give an <rgb>, \
                 <spectrum> or <float>; luch takes bitmap and checkerboard textures for BSDF \
                 colours and the rough conductors' and rough dielectrics' alpha; more come \
                 with issue 14)",
                self.what()
            )));
        }
        Ok(default)
    }

    /// The `<texture>` (or `<ref>`) given for parameter `name`, marked used; None when the
    /// parameter is absent or a plain value.
    pub fn texture_object(&self, name: &str) -> Option<&'a Elem> {
        if self.get(name).is_some() {
            return None;
        }
        let (o, used) = self.named_object(name)?;
        if !matches!(o.tag.as_str(), "texture" | "ref") {
            return None;
        }
        used.set(true);
        Some(o)
    }

    /// A `<transform name=…>` as an affine map (identity when absent).
    pub fn transform(&self, name: &str) -> Result<Affine> {
        match self.get(name) {
            None => Ok(Affine::IDENTITY),
            Some(e) => {
                self.expect_tag(e, &["transform"])?;
                transform(e)
            }
        }
    }

    /// A `<transform name=…>` that must be invertible (a shape's or a sensor's placement):
    /// a singular one is refused at the `<transform>`, naming the plugin.
    pub fn invertible_transform(&self, name: &str) -> Result<Affine> {
        let m = self.transform(name)?;
        if m.inverse_linear().is_none() {
            let at = self.get(name).map_or(&self.elem.loc, |e| &e.loc);
            return Err(at.fail(format!(
                "{name} of {} is singular (determinant {:e}: an axis collapses to zero)",
                self.what(),
                m.determinant()
            )));
        }
        Ok(m)
    }

    /// A nested object or `<ref>` whose `name` attribute is `name`.
    fn named_object(&self, name: &str) -> Option<(&'a Elem, &Cell<bool>)> {
        self.objects
            .iter()
            .find(|(o, _)| o.attr("name") == Some(name))
            .map(|(o, c)| (*o, c))
    }

    /// The nested objects (and refs), in order, marked used: the caller resolves them.
    pub fn objects(&self) -> Vec<&'a Elem> {
        self.objects
            .iter()
            .map(|(o, used)| {
                used.set(true);
                *o
            })
            .collect()
    }

    /// Refuse parameters nobody read, naming them and what the plugin supports.
    pub fn finish(&self, supported: &[&str]) -> Result<()> {
        for (e, name, used) in &self.props {
            if !used.get() {
                let hint = suggestion(name, supported)
                    .map(|s| format!("; did you mean '{s}'?"))
                    .unwrap_or_default();
                return Err(e.loc.fail(format!(
                    "unknown parameter '{name}' of {}{hint} (supported: {})",
                    self.what(),
                    if supported.is_empty() {
                        "none".to_string()
                    } else {
                        supported.join(", ")
                    }
                )));
            }
        }
        for (o, used) in &self.objects {
            if !used.get() {
                if o.tag == "texture" {
                    // Otherwise a texture given for a float parameter (a roughness) would
                    // read as a stray object.
                    return Err(o.loc.fail(format!(
                        "<texture> in {}{}: textures are not supported here (give a <float>, \
                         <rgb> or <spectrum>; luch takes bitmap and checkerboard textures for \
                         BSDF colours and the rough conductors' and rough dielectrics' alpha; \
                         more come with issue 14)",
                        self.what(),
                        o.attr("name")
                            .map(|n| format!(" (parameter '{n}')"))
                            .unwrap_or_default()
                    )));
                }
                return Err(o.loc.fail(format!(
                    "<{}> is not expected inside {}",
                    o.tag,
                    self.what()
                )));
            }
        }
        Ok(())
    }
}

fn check_color(e: &Elem, name: &str, c: [f64; 3], _use: ColorUse) -> Result<[f64; 3]> {
    if c.iter().any(|x| !x.is_finite()) {
        return Err(e
            .loc
            .fail(format!("parameter '{name}': {c:?} is not finite")));
    }
    if c.iter().any(|&x| x < 0.0) {
        return Err(e.loc.fail(format!(
            "parameter '{name}': {c:?} has a negative component"
        )));
    }
    Ok(c)
}

/// A finite number. Errors name the parameter (`parameter 'alpha': …`) or, for elements
/// without a name such as `<matrix>` or `<translate>`, the tag.
pub fn number(e: &Elem, v: &str) -> Result<f64> {
    let what = match e.attr("name") {
        Some(n) if PROPERTY_TAGS.contains(&e.tag.as_str()) => format!("parameter '{n}'"),
        _ => format!("<{}>", e.tag),
    };
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        Ok(_) => Err(e.loc.fail(format!("{what}: {v:?} is not finite"))),
        Err(_) => Err(e.loc.fail(format!("{what}: {v:?} is not a number"))),
    }
}

/// The supported name closest to `name` when it is a likely misspelling: at most one edit
/// (insertion, deletion, substitution or a swap of neighbours) per three characters.
pub(crate) fn suggestion<'s>(name: &str, supported: &[&'s str]) -> Option<&'s str> {
    let limit = (name.chars().count() / 3).max(1);
    supported
        .iter()
        .map(|s| (edit_distance(name, s), *s))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, s)| s)
}

/// Optimal-string-alignment distance (Levenshtein plus transpositions of neighbours).
fn edit_distance(a: &str, b: &str) -> usize {
    let (a, b): (Vec<char>, Vec<char>) = (a.chars().collect(), b.chars().collect());
    let w = b.len() + 1;
    let mut d = vec![0usize; (a.len() + 1) * w];
    for i in 0..=a.len() {
        for j in 0..=b.len() {
            d[i * w + j] = if i == 0 || j == 0 {
                i + j
            } else {
                let cost = usize::from(a[i - 1] != b[j - 1]);
                let mut v = (d[(i - 1) * w + j] + 1)
                    .min(d[i * w + j - 1] + 1)
                    .min(d[(i - 1) * w + j - 1] + cost);
                if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                    v = v.min(d[(i - 2) * w + j - 2] + 1);
                }
                v
            };
        }
    }
    d[a.len() * w + b.len()]
}

/// Numbers separated by commas and/or whitespace.
pub fn numbers(e: &Elem, v: &str) -> Result<Vec<f64>> {
    v.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|s| !s.is_empty())
        .map(|s| number(e, s))
        .collect()
}

/// x, y, z attributes (each defaulting to `default`), or a `value="x, y, z"` attribute.
fn xyz(e: &Elem, default: f64) -> Result<[f64; 3]> {
    if let Some(v) = e.attr("value") {
        e.only_attrs(&["name", "value"])?;
        let n = numbers(e, v)?;
        return match n.as_slice() {
            [a, b, c] => Ok([*a, *b, *c]),
            [a] => Ok([*a; 3]),
            _ => Err(e
                .loc
                .fail(format!("<{} value={v:?}> needs 3 numbers", e.tag))),
        };
    }
    e.only_attrs(&["name", "x", "y", "z"])?;
    let mut out = [default; 3];
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        if let Some(v) = e.attr(a) {
            out[k] = number(e, v)?;
        }
    }
    Ok(out)
}

/// A 3-vector attribute such as `origin="1, 2, 3"`.
fn vec_attr(e: &Elem, name: &str) -> Result<[f64; 3]> {
    let v = e.req(name)?;
    match numbers(e, v)?.as_slice() {
        [a, b, c] => Ok([*a, *b, *c]),
        _ => Err(e
            .loc
            .fail(format!("<{} {name}={v:?}> needs 3 numbers", e.tag))),
    }
}

fn linear(m: [[f64; 3]; 3]) -> Affine {
    Affine {
        linear: m,
        translation: [0.0; 3],
    }
}

/// `<transform>`: its operations in order, each applied after the ones before (Mitsuba's
/// convention: the matrix is the product with the last operation leftmost).
pub fn transform(t: &Elem) -> Result<Affine> {
    t.only_attrs(&["name"])?;
    let mut m = Affine::IDENTITY;
    for op in &t.children {
        let step = match op.tag.as_str() {
            "translate" => Affine {
                translation: xyz(op, 0.0)?,
                ..Affine::IDENTITY
            },
            "scale" => {
                let s = xyz(op, 1.0)?;
                linear([[s[0], 0.0, 0.0], [0.0, s[1], 0.0], [0.0, 0.0, s[2]]])
            }
            "rotate" => {
                let angle = number(op, op.req("angle")?)?;
                let axis = if let Some(v) = op.attr("value") {
                    op.only_attrs(&["value", "angle"])?;
                    match numbers(op, v)?.as_slice() {
                        [a, b, c] => [*a, *b, *c],
                        _ => return Err(op.loc.fail("<rotate value=…> needs 3 numbers")),
                    }
                } else {
                    op.only_attrs(&["x", "y", "z", "angle"])?;
                    let mut a = [0.0; 3];
                    for (k, n) in ["x", "y", "z"].iter().enumerate() {
                        if let Some(v) = op.attr(n) {
                            a[k] = number(op, v)?;
                        }
                    }
                    a
                };
                let len = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
                if len.is_nan() || len == 0.0 {
                    return Err(op.loc.fail("<rotate> needs a nonzero axis (x, y, z)"));
                }
                linear(crate::scene::format::toml::rotation(axis, angle))
            }
            "matrix" => {
                op.only_attrs(&["value"])?;
                let v = numbers(op, op.req("value")?)?;
                match v.len() {
                    16 => {
                        let r = |i: usize| [v[4 * i], v[4 * i + 1], v[4 * i + 2]];
                        if v[12] != 0.0 || v[13] != 0.0 || v[14] != 0.0 || v[15] != 1.0 {
                            return Err(op.loc.fail(format!(
                                "<matrix>: the last row is {:?}, not 0 0 0 1 (projective \
                                 transforms are not supported)",
                                &v[12..]
                            )));
                        }
                        Affine {
                            linear: [r(0), r(1), r(2)],
                            translation: [v[3], v[7], v[11]],
                        }
                    }
                    9 => linear([[v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]]),
                    n => {
                        return Err(op
                            .loc
                            .fail(format!("<matrix> needs 16 (or 9) numbers, found {n}")))
                    }
                }
            }
            "lookat" => {
                op.only_attrs(&["origin", "target", "up"])?;
                let o = glam::DVec3::from(vec_attr(op, "origin")?);
                let target = glam::DVec3::from(vec_attr(op, "target")?);
                let up = match op.attr("up") {
                    Some(_) => glam::DVec3::from(vec_attr(op, "up")?),
                    None => glam::DVec3::Y,
                };
                let dir = (target - o).normalize();
                let left = up.cross(dir);
                let ll = left.length();
                if !dir.is_finite() || ll.is_nan() || ll < 1e-12 * up.length() {
                    return Err(op.loc.fail(
                        "<lookat>: origin and target coincide, or up is parallel to the view \
                         direction",
                    ));
                }
                let left = left / ll;
                let new_up = dir.cross(left);
                let c = [left, new_up, dir];
                Affine {
                    linear: [0, 1, 2].map(|i| [c[0][i], c[1][i], c[2][i]]),
                    translation: o.to_array(),
                }
            }
            other => {
                return Err(op.loc.fail(format!(
                    "unknown transform operation <{other}> (expected translate, rotate, scale, \
                     matrix or lookat)"
                )))
            }
        };
        m = step.then_after(&m);
    }
    if m.linear.iter().flatten().any(|x| !x.is_finite())
        || m.translation.iter().any(|x| !x.is_finite())
    {
        return Err(t.loc.fail("<transform> is not finite"));
    }
    Ok(m)
}
