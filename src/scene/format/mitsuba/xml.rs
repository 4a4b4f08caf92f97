//! Mitsuba scene XML as a tree of elements with positions: parsing (the `roxmltree` crate),
//! `<include>` expansion, `<default>` and `$name` substitution, and the upgrade of legacy
//! 0.5/0.6 files to Mitsuba 3's names. The semantic layer (`super::build`) reads the result.
//!
//! What the upgrade does (Mitsuba 3's `xml.cpp`, `upgrade_tree`, for files whose `version` is
//! below 2.0): every `name` attribute goes from camelCase to snake_case (`toWorld` →
//! `to_world`, `intIOR` → `int_ior`, `sampleCount` → `sample_count`, `fovAxis` →
//! `fov_axis`), and the `<lookAt>` and `<srgb>` tags become `<lookat>` and `<rgb>` (Mitsuba 3
//! itself rejects `<lookAt>`; accepting it loses nothing).
//!
//! Limits, so that no file can overflow the stack, hang or exhaust memory: includes nest at most
//! [`MAX_INCLUDE_DEPTH`] deep, may not form a cycle, and a scene expands at most
//! [`MAX_INCLUDES`] of them in all (a file that includes the next one ten times, sixteen deep,
//! would otherwise expand 10^16 files); elements nest at most [`MAX_ELEMENT_DEPTH`] deep
//! (roxmltree's parser is iterative and has no depth limit of its own, so this check, made
//! before recursing, is what bounds the stack); `$name` substitution does not recurse (a
//! default's value is taken as written) and writes at most [`MAX_SUBSTITUTED`] bytes in all
//! (a huge `<default>` used in every attribute would otherwise grow quadratically).
//! roxmltree itself bounds DTD entity expansion ("billion laughs" is refused as an entity
//! reference loop).

use crate::{Error, Result};
use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Includes nested deeper than this are refused (a cycle is reported as such before).
pub const MAX_INCLUDE_DEPTH: usize = 16;
/// Elements nested deeper than this are refused.
pub const MAX_ELEMENT_DEPTH: usize = 64;
/// Included files a scene may expand in all (counting each `<include>` expanded).
pub const MAX_INCLUDES: usize = 4096;
/// Bytes `$name` substitution may write into attributes, in all.
pub const MAX_SUBSTITUTED: usize = 256 << 20;

/// Where an element or attribute is: file, 1-based line and column.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Loc {
    pub file: Rc<str>,
    pub line: u32,
    pub col: u32,
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.col)
    }
}

impl Loc {
    /// An error at this location: `file:line:col: message`.
    pub fn fail(&self, msg: impl fmt::Display) -> Error {
        Error::new(format!("{self}: {msg}"))
    }
}

/// One element: tag (after the upgrade), attributes in file order (after substitution),
/// children, and where it starts. The directory of the file it came from resolves relative
/// paths (`filename`) inside it.
#[derive(Clone, Debug)]
pub struct Elem {
    pub tag: String,
    pub attrs: Vec<(String, String)>,
    pub children: Vec<Elem>,
    pub loc: Loc,
    pub dir: Rc<Path>,
}

impl Elem {
    pub fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    /// A required attribute, or an error naming the element and the attribute.
    pub fn req(&self, name: &str) -> Result<&str> {
        self.attr(name).ok_or_else(|| {
            self.loc
                .fail(format!("<{}> needs a '{name}' attribute", self.tag))
        })
    }

    /// Refuse attributes other than `allowed`.
    pub fn only_attrs(&self, allowed: &[&str]) -> Result<()> {
        for (k, _) in &self.attrs {
            if !allowed.contains(&k.as_str()) {
                let hint = super::props::suggestion(k, allowed)
                    .map(|s| format!("; did you mean '{s}'?"))
                    .unwrap_or_default();
                return Err(self.loc.fail(format!(
                    "<{}>: unknown attribute '{k}'{hint} (expected: {})",
                    self.tag,
                    allowed.join(", ")
                )));
            }
        }
        Ok(())
    }
}

/// The parsed scene: its root `<scene>` element with includes spliced in, and the file
/// version (major, minor, patch).
#[derive(Clone, Debug)]
pub struct Document {
    pub root: Elem,
    pub version: (u32, u32, u32),
}

/// Parse the scene file at `path`, with `params` as command-line parameters (they take
/// precedence over the file's `<default>` values, as in Mitsuba).
pub fn load(path: &Path, params: &[(String, String)]) -> Result<Document> {
    let text = read_text(path, None)?;
    parse(&path.to_string_lossy(), &text, dir_of(path), params)
}

/// Parse scene text named `name` (for messages); includes and relative paths are resolved
/// against `dir`.
pub fn parse(name: &str, text: &str, dir: &Path, params: &[(String, String)]) -> Result<Document> {
    let mut cx = Expander {
        params: params.iter().cloned().collect(),
        from_command_line: params.iter().map(|(k, _)| k.clone()).collect(),
        stack: vec![canonical(Path::new(name))],
        version: None,
        included: 0,
        substituted: 0,
    };
    let root = cx.parse_file(name, text, dir, None)?;
    let version = cx.version.unwrap_or((3, 0, 0));
    Ok(Document { root, version })
}

fn dir_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

fn canonical(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
}

fn read_text(path: &Path, at: Option<&Loc>) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| {
        let msg = format!("cannot read {}: {e}", path.display());
        match at {
            Some(l) => l.fail(msg),
            None => Error::new(msg),
        }
    })?;
    String::from_utf8(bytes).map_err(|e| {
        // The position of the first bad byte, as roxmltree would count it (characters).
        let k = e.utf8_error().valid_up_to();
        let valid = std::str::from_utf8(&e.as_bytes()[..k]).unwrap_or_default();
        let valid = valid.strip_prefix('\u{feff}').unwrap_or(valid);
        let line = valid.matches('\n').count() + 1;
        let col = valid[valid.rfind('\n').map_or(0, |i| i + 1)..]
            .chars()
            .count()
            + 1;
        let msg = format!("{}:{line}:{col}: not UTF-8 text (byte {k})", path.display());
        match at {
            Some(l) => l.fail(format!("in the included file: {msg}")),
            None => Error::new(msg),
        }
    })
}

struct Expander {
    /// `<default>` values and command-line parameters, by name.
    params: HashMap<String, String>,
    /// Names set on the command line: a `<default>` does not replace them.
    from_command_line: Vec<String>,
    /// The files being expanded, outermost first (for cycle detection).
    stack: Vec<PathBuf>,
    /// The version of the outermost file.
    version: Option<(u32, u32, u32)>,
    /// Includes expanded so far.
    included: usize,
    /// Bytes written by `$name` substitution so far.
    substituted: usize,
}

impl Expander {
    fn parse_file(&mut self, name: &str, text: &str, dir: &Path, at: Option<&Loc>) -> Result<Elem> {
        let file: Rc<str> = Rc::from(name);
        // A byte-order mark (Windows editors write one) would count as column 1 of line 1.
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let opts = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        let doc = roxmltree::Document::parse_with_options(text, opts).map_err(|e| {
            let p = e.pos();
            // roxmltree's messages repeat the position ("… at 4:1"): it leads the line already.
            let what = e
                .to_string()
                .replacen(&format!(" at {}:{}", p.row, p.col), "", 1);
            let msg = format!("{name}:{}:{}: malformed XML: {what}", p.row, p.col);
            match at {
                Some(l) => l.fail(format!("in the included file: {msg}")),
                None => Error::new(msg),
            }
        })?;
        let root = doc.root_element();
        let loc_of = |n: roxmltree::Node| {
            let p = doc.text_pos_at(n.range().start);
            Loc {
                file: file.clone(),
                line: p.row,
                col: p.col,
            }
        };
        let rloc = loc_of(root);
        if root.tag_name().name() != "scene" {
            return Err(rloc.fail(format!(
                "the root element is <{}>, expected <scene>",
                root.tag_name().name()
            )));
        }
        let version = match root.attribute("version") {
            Some(v) => parse_version(v).ok_or_else(|| {
                rloc.fail(format!(
                    "<scene version=\"{v}\">: expected a version such as 3.0.0 or 0.5.0"
                ))
            })?,
            None => return Err(rloc.fail("<scene> needs a 'version' attribute (e.g. 3.0.0)")),
        };
        if self.version.is_none() {
            self.version = Some(version);
        }
        let legacy = version.0 < 2;
        let dir: Rc<Path> = Rc::from(dir);
        self.convert(root, &loc_of, legacy, &dir, 0)
    }

    fn convert(
        &mut self,
        n: roxmltree::Node,
        loc_of: &dyn Fn(roxmltree::Node) -> Loc,
        legacy: bool,
        dir: &Rc<Path>,
        depth: usize,
    ) -> Result<Elem> {
        let loc = loc_of(n);
        if depth > MAX_ELEMENT_DEPTH {
            return Err(loc.fail(format!(
                "elements nest deeper than {MAX_ELEMENT_DEPTH} levels"
            )));
        }
        let mut tag = n.tag_name().name().to_string();
        if legacy {
            tag = match tag.as_str() {
                "lookAt" => "lookat".into(),
                "srgb" => "rgb".into(),
                _ => tag,
            };
        }
        let mut attrs = Vec::new();
        for a in n.attributes() {
            let mut v = self.substitute(a.value(), &loc)?;
            if legacy && a.name() == "name" {
                v = snake_case(&v);
            }
            attrs.push((a.name().to_string(), v));
        }
        let mut children = Vec::new();
        for c in n.children() {
            if c.is_text() {
                if let Some(t) = c.text() {
                    if !t.trim().is_empty() {
                        return Err(loc_of(c).fail(format!(
                            "unexpected text {:?} inside <{tag}>",
                            t.trim().chars().take(40).collect::<String>()
                        )));
                    }
                }
                continue;
            }
            if !c.is_element() {
                continue; // comments, processing instructions
            }
            let e = self.convert(c, loc_of, legacy, dir, depth + 1)?;
            match e.tag.as_str() {
                "default" => {
                    e.only_attrs(&["name", "value"])?;
                    let (k, v) = (e.req("name")?.to_string(), e.req("value")?.to_string());
                    if !self.from_command_line.contains(&k) {
                        self.params.entry(k).or_insert(v);
                    }
                }
                "include" => {
                    e.only_attrs(&["filename"])?;
                    let name = e.req("filename")?;
                    children.extend(self.include(name, &dir.join(name), &e.loc)?);
                }
                _ => children.push(e),
            }
        }
        Ok(Elem {
            tag,
            attrs,
            children,
            loc,
            dir: dir.clone(),
        })
    }

    /// The children of the included file's `<scene>`, spliced in place of the `<include>`
    /// (`name` as written in it, `path` resolved).
    fn include(&mut self, name: &str, path: &Path, at: &Loc) -> Result<Vec<Elem>> {
        let key = canonical(path);
        if let Some(i) = self.stack.iter().position(|p| *p == key) {
            if i + 1 == self.stack.len() {
                return Err(at.fail(format!(
                    "<include filename=\"{name}\"> includes itself (a cycle of includes)"
                )));
            }
            let chain: Vec<String> = self.stack[i..]
                .iter()
                .chain([&key])
                .map(|p| p.display().to_string())
                .collect();
            return Err(at.fail(format!(
                "<include filename=\"{name}\"> closes a cycle of includes: {}",
                chain.join(" → ")
            )));
        }
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            return Err(at.fail(format!(
                "includes nest deeper than {MAX_INCLUDE_DEPTH} files"
            )));
        }
        self.included += 1;
        if self.included > MAX_INCLUDES {
            return Err(at.fail(format!(
                "the scene expands more than {MAX_INCLUDES} <include>s in all"
            )));
        }
        let text = read_text(path, Some(at))?;
        self.stack.push(key);
        let root = self.parse_file(&path.to_string_lossy(), &text, dir_of(path), Some(at));
        self.stack.pop();
        Ok(root?.children)
    }

    /// Replace every `$name` (name: letters, digits, `_`) by its parameter value.
    fn substitute(&mut self, v: &str, loc: &Loc) -> Result<String> {
        if !v.contains('$') {
            return Ok(v.to_string());
        }
        let mut out = String::with_capacity(v.len());
        let mut rest = v;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let after = &rest[i + 1..];
            let len = after
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(after.len());
            let name = &after[..len];
            if name.is_empty() {
                return Err(loc.fail(format!("'$' without a parameter name in {v:?}")));
            }
            match self.params.get(name) {
                Some(p) => {
                    self.substituted += p.len();
                    if self.substituted > MAX_SUBSTITUTED {
                        return Err(loc.fail(format!(
                            "${name}: parameter substitution writes more than {} MiB of \
                             attribute text in all",
                            MAX_SUBSTITUTED >> 20
                        )));
                    }
                    out.push_str(p)
                }
                None => {
                    return Err(loc.fail(format!(
                        "parameter ${name} is not defined (give it with <default name=\"{name}\" \
                         value=\"…\"/> or on the command line with -D {name}=…)"
                    )))
                }
            }
            rest = &after[len..];
        }
        out.push_str(rest);
        Ok(out)
    }
}

fn parse_version(v: &str) -> Option<(u32, u32, u32)> {
    let mut it = v.trim().split('.');
    let mut next = || -> Option<u32> {
        match it.next() {
            Some(s) => s.parse().ok(),
            None => Some(0),
        }
    };
    let version = (next()?, next()?, next()?);
    it.next().is_none().then_some(version)
}

/// camelCase → snake_case as Mitsuba 3 upgrades legacy names: an underscore before an
/// uppercase letter that follows a lowercase letter or digit, then all lowercase
/// (`intIOR` → `int_ior`, `toWorld` → `to_world`, `uvscale` stays).
pub fn snake_case(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 4);
    let mut prev_lower = false;
    for c in s.chars() {
        if c.is_ascii_uppercase() && prev_lower {
            out.push('_');
        }
        prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        out.push(c.to_ascii_lowercase());
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn doc(text: &str) -> Result<Document> {
        parse("t.xml", text, Path::new("."), &[])
    }

    #[test]
    fn snake_case_matches_mitsubas_upgrade() {
        for (a, b) in [
            ("toWorld", "to_world"),
            ("intIOR", "int_ior"),
            ("extEta", "ext_eta"),
            ("sampleCount", "sample_count"),
            ("fovAxis", "fov_axis"),
            ("maxDepth", "max_depth"),
            ("diffuseReflectance", "diffuse_reflectance"),
            ("faceNormals", "face_normals"),
            ("radiance", "radiance"),
            ("alpha", "alpha"),
        ] {
            assert_eq!(snake_case(a), b);
        }
    }

    #[test]
    fn legacy_names_are_upgraded_and_new_ones_kept() {
        let d = doc(r#"<scene version="0.5.0"><shape type="obj" id="x"><boolean name="faceNormals" value="true"/><transform name="toWorld"><lookAt origin="0,0,0" target="0,0,1" up="0,1,0"/></transform></shape></scene>"#).unwrap();
        assert_eq!(d.version, (0, 5, 0));
        let s = &d.root.children[0];
        assert_eq!(s.children[0].attr("name"), Some("face_normals"));
        assert_eq!(s.children[1].attr("name"), Some("to_world"));
        assert_eq!(s.children[1].children[0].tag, "lookat");
        let d =
            doc(r#"<scene version="3.0.0"><integer name="maxDepth" value="1"/></scene>"#).unwrap();
        assert_eq!(d.root.children[0].attr("name"), Some("maxDepth"));
    }

    #[test]
    fn defaults_substitute_and_command_line_wins() {
        let t = r#"<scene version="3.0.0"><default name="spp" value="16"/><default name="w" value="1"/><integer name="x" value="$spp"/><float name="y" value="$w.5"/></scene>"#;
        let d = doc(t).unwrap();
        assert_eq!(d.root.children[0].attr("value"), Some("16"));
        assert_eq!(d.root.children[1].attr("value"), Some("1.5"));
        let d = parse("t.xml", t, Path::new("."), &[("spp".into(), "4".into())]).unwrap();
        assert_eq!(d.root.children[0].attr("value"), Some("4"));
        let e =
            doc(r#"<scene version="3.0.0"><integer name="x" value="$nope"/></scene>"#).unwrap_err();
        assert!(
            e.0.starts_with("t.xml:1:24: parameter $nope is not defined"),
            "{e}"
        );
    }

    #[test]
    fn malformed_xml_and_bad_roots_name_the_position() {
        let e = doc("<scene version=\"3.0.0\">\n  <shape type=\"obj\">\n</scene>").unwrap_err();
        assert!(e.0.starts_with("t.xml:3:"), "{e}");
        assert!(e.0.contains("malformed XML"), "{e}");
        let e = doc("<scen version=\"3.0.0\"/>").unwrap_err();
        assert_eq!(
            e.0,
            "t.xml:1:1: the root element is <scen>, expected <scene>"
        );
        let e = doc("<scene/>").unwrap_err();
        assert!(e.0.contains("needs a 'version'"), "{e}");
        let e = doc("<scene version=\"three\"/>").unwrap_err();
        assert!(e.0.contains("expected a version"), "{e}");
        let e = doc("<scene version=\"3.0.0\">stray</scene>").unwrap_err();
        assert!(e.0.contains("unexpected text \"stray\""), "{e}");
    }

    #[test]
    fn includes_splice_and_cycles_are_refused() {
        let dir = std::env::temp_dir().join(format!("luch-xml-inc-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(
            dir.join("part.xml"),
            r#"<scene version="3.0.0"><bsdf type="diffuse" id="a"/></scene>"#,
        )
        .unwrap();
        std::fs::write(
            dir.join("loop.xml"),
            r#"<scene version="3.0.0"><include filename="loop.xml"/></scene>"#,
        )
        .unwrap();
        let d = parse(
            "main.xml",
            r#"<scene version="3.0.0"><include filename="part.xml"/><shape type="sphere"/></scene>"#,
            &dir,
            &[],
        )
        .unwrap();
        let tags: Vec<_> = d.root.children.iter().map(|e| e.tag.as_str()).collect();
        assert_eq!(tags, ["bsdf", "shape"]);
        assert_eq!(&*d.root.children[0].dir, dir.as_path());
        let e = load(&dir.join("loop.xml"), &[]).unwrap_err();
        assert!(e.0.contains("a cycle of includes"), "{e}");
        let e = parse(
            "main.xml",
            r#"<scene version="3.0.0"><include filename="missing.xml"/></scene>"#,
            &dir,
            &[],
        )
        .unwrap_err();
        assert!(e.0.starts_with("main.xml:1:24: cannot read"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
