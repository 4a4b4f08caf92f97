//! Wavefront MTL material libraries (the `mtllib` of an OBJ): `newmtl`, `Kd`, `Ks`, `Ka`,
//! `Ns`, `Ni`, `d`, `Tr`, `Ke`, `illum`, and the texture statements (`map_Kd`, `map_Ks`,
//! `map_Ns`, `map_d`, `map_Bump`/`bump`, `norm`, `map_Ka`, `disp`, `refl`), mapped onto luch's
//! (Mitsuba's) BSDFs so that a Mitsuba scene with the same BSDFs renders the same image.
//!
//! The mapping (MTL is Phong-like; docs/scene-format.md, "OBJ materials"):
//! - `illum` 4, 6, 7 or 9 (refraction / glass): `dielectric` with η = `Ni` (1.5 if absent).
//! - `illum` 3 or 5 (ray-traced reflection) with a black `Kd`: a mirror-like conductor of
//!   reflectance `Ks` — `conductor` (Mitsuba's `none`: η 0, k 1) when `Ns` ≥ 1000, else
//!   `roughconductor` (Beckmann) with α from `Ns`.
//! - Otherwise, a non-black `Ks` (with `illum` ≠ 0, 1): `roughplastic` (Beckmann) of diffuse
//!   `Kd`, specular `Ks`, η = `Ni` (1.5 if absent or ≤ 1), α = √(2/(Ns + 2)) (the Phong exponent →
//!   Beckmann roughness of Walter et al., "Microfacet Models for Refraction", EGSR 2007, §5.2),
//!   clamped to [0.001, 1].
//! - Else `diffuse` with `Kd` (default 0.8 grey, as the format's).
//! - `Ke` is emission (front side, one-sided as Mitsuba's area emitters).
//! - `Ka` is ignored (a path tracer has no ambient term), silently: it is in almost every file.
//!
//! `map_Kd` and `map_Ks` are image textures on the diffuse and specular colours (options `-s`,
//! `-o`, `-clamp`; the front end loads them); `map_Bump` / `bump` is a bump map (height field,
//! read raw, `-bm` its scale) and `norm` a tangent-space normal map (read raw), as Mitsuba's
//! `bumpmap` and `normalmap`. What luch cannot honour yet is warned about, once
//! per library and statement, with the line: dissolve (`d` < 1, `Tr` > 0: alpha comes with
//! issue 14), the other maps (roughness, alpha, …), and unknown statements. Errors (a value that is not a number, a statement
//! before `newmtl`) name the file and line.

use crate::scene::desc::{MaterialDesc, MaterialKind, Opacity};
use crate::{Error, Result};

/// One `newmtl` block.
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMaterial {
    pub name: String,
    /// Line of its `newmtl`.
    pub line: usize,
    pub kd: [f32; 3],
    pub ks: [f32; 3],
    pub ke: [f32; 3],
    pub ns: Option<f32>,
    pub ni: Option<f32>,
    pub dissolve: f32,
    pub illum: u32,
    /// `map_Kd` and `map_Ks`: the image (as written, relative to the library) and its options.
    pub map_kd: Option<MtlMap>,
    pub map_ks: Option<MtlMap>,
    /// `map_Bump` / `bump` (a height field, its `-bm` the bump scale) and `norm` (a
    /// tangent-space normal map).
    pub map_bump: Option<MtlMap>,
    pub norm: Option<MtlMap>,
    /// `map_Ns` (the specular exponent as a texture: roughness) and `map_d` (dissolve:
    /// opacity).
    pub map_ns: Option<MtlMap>,
    pub map_d: Option<MtlMap>,
}

/// A texture statement's image and the options luch applies: `-s` (scale) and `-o` (offset)
/// of (u, v), `-clamp on`.
#[derive(Clone, Debug, PartialEq)]
pub struct MtlMap {
    pub file: String,
    pub line: usize,
    pub scale: [f32; 2],
    pub offset: [f32; 2],
    pub clamp: bool,
    /// `-bm`: the bump multiplier (1 if absent).
    pub bm: f32,
}

/// A parsed library: its materials and what it could not honour.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MtlLibrary {
    pub materials: Vec<MtlMaterial>,
    pub warnings: Vec<String>,
}

impl MtlLibrary {
    pub fn get(&self, name: &str) -> Option<&MtlMaterial> {
        self.materials.iter().find(|m| m.name == name)
    }
}

/// Texture statements: accepted, not applied yet (warned about).
const MAPS: &[&str] = &[
    "map_Ka", "map_Ke", "disp", "decal", "refl", "map_Pr", "map_Pm",
];

/// Options of a texture statement and how many arguments each takes (MTL spec).
const MAP_OPTIONS: &[(&str, usize)] = &[
    ("-blendu", 1),
    ("-blendv", 1),
    ("-bm", 1),
    ("-boost", 1),
    ("-cc", 1),
    ("-clamp", 1),
    ("-imfchan", 1),
    ("-mm", 2),
    ("-o", 3),
    ("-s", 3),
    ("-t", 3),
    ("-texres", 1),
    ("-type", 1),
];

/// Parse an MTL file's bytes; `file` names it in messages.
pub fn parse(file: &str, bytes: &[u8]) -> Result<MtlLibrary> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut lib = MtlLibrary::default();
    let mut warned: Vec<String> = Vec::new();
    let mut warn = |lib: &mut MtlLibrary, key: &str, line: usize, what: String| {
        if !warned.iter().any(|w| w == key) {
            warned.push(key.to_string());
            lib.warnings.push(format!("{file}: line {line}: {what}"));
        }
    };
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line = k + 1;
        let text = String::from_utf8_lossy(raw);
        let text = text.split('#').next().unwrap_or("").trim();
        let mut words = text.split_ascii_whitespace();
        let Some(key) = words.next() else { continue };
        let rest: Vec<&str> = words.collect();
        let err = |msg: String| Error::new(format!("{file}: line {line}: {msg}"));
        if key == "newmtl" {
            if rest.is_empty() {
                return Err(err("`newmtl` needs a name".into()));
            }
            // The name is the rest of the line (names may hold spaces).
            let name = text["newmtl".len()..].trim().to_string();
            if lib.materials.iter().any(|m| m.name == name) {
                return Err(err(format!("material `{name}` is defined twice")));
            }
            lib.materials.push(MtlMaterial {
                name,
                line,
                kd: [0.8; 3],
                ks: [0.0; 3],
                ke: [0.0; 3],
                ns: None,
                ni: None,
                dissolve: 1.0,
                illum: 2,
                map_kd: None,
                map_ks: None,
                map_bump: None,
                norm: None,
                map_ns: None,
                map_d: None,
            });
            continue;
        }
        let Some(m) = lib.materials.last_mut() else {
            return Err(err(format!("`{key}` before any `newmtl`")));
        };
        let short = |s: &str| s.chars().take(40).collect::<String>();
        let num = |s: &str| -> Result<f32> {
            match s.parse::<f32>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(err(format!(
                    "`{key}` value `{}` is not a finite number",
                    short(s)
                ))),
            }
        };
        let color = |rest: &[&str]| -> Result<[f32; 3]> {
            match rest {
                [g] => Ok([num(g)?; 3]),
                [r, g, b, ..] => Ok([num(r)?, num(g)?, num(b)?]),
                [r, g] => Err(err(format!(
                    "`{key}` needs 1 or 3 numbers, found `{} {}`",
                    short(r),
                    short(g)
                ))),
                [] => Err(err(format!("`{key}` needs a colour"))),
            }
        };
        let nonneg = |c: [f32; 3]| -> Result<[f32; 3]> {
            if c.iter().any(|&x| x < 0.0) {
                Err(err(format!("`{key}` {c:?} has a negative component")))
            } else {
                Ok(c)
            }
        };
        let one = |rest: &[&str]| -> Result<f32> {
            rest.first()
                .ok_or_else(|| err(format!("`{key}` needs a number")))
                .and_then(|s| num(s))
        };
        match key {
            "Kd" => {
                if rest.first() == Some(&"spectral") || rest.first() == Some(&"xyz") {
                    return Err(err(format!(
                        "`{key} {}` is not supported (give r g b)",
                        rest[0]
                    )));
                }
                m.kd = nonneg(color(&rest)?)?
            }
            "Ks" => m.ks = nonneg(color(&rest)?)?,
            "Ke" => m.ke = nonneg(color(&rest)?)?,
            "Ka" => {
                color(&rest)?;
            }
            "Ns" => m.ns = Some(one(&rest)?.max(0.0)),
            "Ni" => m.ni = Some(one(&rest)?),
            "d" => {
                // `d -halo f` is a variant; take the last number.
                let v = num(rest
                    .last()
                    .ok_or_else(|| err("`d` needs a number".into()))?)?;
                m.dissolve = v;
            }
            "Tr" => m.dissolve = 1.0 - one(&rest)?,
            "illum" => {
                let v = one(&rest)?;
                if !(0.0..=10.0).contains(&v) || v.fract() != 0.0 {
                    return Err(err(format!(
                        "`illum` {v} is not an illumination model 0–10"
                    )));
                }
                m.illum = v as u32;
            }
            // Known and without effect here: transmission filter, sharpness, the PBR
            // extension's sheen/clearcoat/anisotropy.
            "Tf" | "sharpness" | "Ps" | "Pc" | "Pcr" | "aniso" | "anisor" => {}
            "Pr" | "Pm" => warn(
                &mut lib,
                key,
                line,
                format!("`{key}` (PBR extension) is not supported; the Phong-like values are used"),
            ),
            "map_Kd" | "map_Ks" => {
                let map = read_map(&rest, line).map_err(|m| err(format!("`{key}`: {m}")))?;
                if key == "map_Kd" {
                    m.map_kd = Some(map);
                } else {
                    m.map_ks = Some(map);
                }
            }
            "map_Ns" | "map_d" => {
                let map = read_map(&rest, line).map_err(|m| err(format!("`{key}`: {m}")))?;
                if key == "map_Ns" {
                    m.map_ns = Some(map);
                } else {
                    m.map_d = Some(map);
                }
            }
            "map_Bump" | "map_bump" | "bump" | "norm" => {
                let map = read_map(&rest, line).map_err(|m| err(format!("`{key}`: {m}")))?;
                if key == "norm" {
                    m.norm = Some(map);
                } else {
                    m.map_bump = Some(map);
                }
            }
            k if MAPS.contains(&k) => warn(
                &mut lib,
                k,
                line,
                format!("`{k}` is not supported; ignored (the constant is used)"),
            ),
            other => warn(
                &mut lib,
                other,
                line,
                format!(
                    "unknown statement `{}` ignored (further ones not reported)",
                    short(other)
                ),
            ),
        }
    }
    for m in &lib.materials {
        if !(0.0..=1.0).contains(&m.dissolve) {
            return Err(Error::new(format!(
                "{file}: line {}: material `{}`: dissolve {} is not in [0, 1]",
                m.line, m.name, m.dissolve
            )));
        }
    }
    Ok(lib)
}

/// A texture statement's words: options (`-s u [v [w]]`, `-o u [v [w]]`, `-clamp on|off`; the
/// others skipped with their arguments), then the file name (the rest, which may hold spaces).
fn read_map(words: &[&str], line: usize) -> std::result::Result<MtlMap, String> {
    let mut map = MtlMap {
        file: String::new(),
        line,
        scale: [1.0; 2],
        offset: [0.0; 2],
        clamp: false,
        bm: 1.0,
    };
    let mut k = 0;
    while k < words.len() && words[k].starts_with('-') && words[k].len() > 1 {
        let opt = words[k];
        let Some(&(_, max)) = MAP_OPTIONS.iter().find(|(o, _)| *o == opt) else {
            return Err(format!(
                "unknown option {}",
                opt.chars().take(20).collect::<String>()
            ));
        };
        k += 1;
        // Numeric options take up to `max` numbers; the others exactly one word.
        let mut args = Vec::new();
        while args.len() < max && k < words.len() {
            let numeric = words[k].parse::<f32>().is_ok_and(|x| x.is_finite());
            if matches!(opt, "-o" | "-s" | "-t" | "-mm") && !numeric {
                break;
            }
            args.push(words[k]);
            k += 1;
        }
        if args.is_empty() {
            return Err(format!("option {opt} needs a value"));
        }
        let num = |i: usize, d: f32| args.get(i).and_then(|a| a.parse::<f32>().ok()).unwrap_or(d);
        match opt {
            "-s" => map.scale = [num(0, 1.0), num(1, 1.0)],
            "-o" => map.offset = [num(0, 0.0), num(1, 0.0)],
            "-clamp" => map.clamp = args[0] == "on",
            "-bm" => map.bm = num(0, 1.0),
            _ => {}
        }
    }
    if k >= words.len() {
        return Err("needs an image file name".into());
    }
    map.file = words[k..].join(" ");
    Ok(map)
}

/// The Phong exponent → Beckmann roughness (module doc), clamped to [0.001, 1].
pub fn alpha_of_exponent(ns: f32) -> f32 {
    (2.0 / (ns + 2.0)).sqrt().clamp(0.001, 1.0)
}

impl MtlMaterial {
    /// The luch material this MTL material maps to (module doc), named `name`.
    pub fn to_material(&self, name: String) -> MaterialDesc {
        let black = |c: [f32; 3]| c.iter().all(|&x| x == 0.0);
        let clamp = |c: [f32; 3]| c.map(|x| x.min(1.0));
        let ns = self.ns.unwrap_or(0.0);
        let kind = match self.illum {
            4 | 6 | 7 | 9 => MaterialKind::Dielectric {
                ior: self.ni.filter(|&n| n > 0.0).unwrap_or(1.5),
                ext_ior: 1.0,
            },
            3 | 5 if black(self.kd) && !black(self.ks) => {
                if ns >= 1000.0 {
                    MaterialKind::Conductor {
                        eta: [0.0; 3],
                        k: [1.0; 3],
                        specular: clamp(self.ks),
                    }
                } else {
                    let a = alpha_of_exponent(ns);
                    MaterialKind::RoughConductor {
                        eta: [0.0; 3],
                        k: [1.0; 3],
                        specular: clamp(self.ks),
                        alpha_u: a,
                        alpha_v: a,
                        beckmann: true,
                    }
                }
            }
            i if i >= 2 && !black(self.ks) => MaterialKind::RoughPlastic {
                diffuse: clamp(self.kd),
                specular: clamp(self.ks),
                eta: self.ni.filter(|&n| n > 1.0).unwrap_or(1.5),
                nonlinear: false,
                alpha: alpha_of_exponent(ns),
                beckmann: true,
            },
            _ => MaterialKind::Diffuse {
                reflectance: clamp(self.kd),
            },
        };
        // Dissolve is opacity, except on glass (where exporters use it to mark the glass
        // itself): `map_d` is attached by the front end that loads images.
        let glass = matches!(self.illum, 4 | 6 | 7 | 9);
        MaterialDesc {
            name,
            kind,
            emission: self.ke,
            two_sided: false,
            emits_both_sides: false,
            textures: Vec::new(),
            perturb: None,
            opacity: (!glass && self.dissolve < 1.0).then_some(Opacity::Value(self.dissolve)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lib(text: &str) -> MtlLibrary {
        parse("t.mtl", text.as_bytes()).unwrap()
    }

    fn err(text: &str) -> String {
        parse("t.mtl", text.as_bytes()).unwrap_err().to_string()
    }

    #[test]
    fn mapping() {
        let l = lib(
            "\u{feff}newmtl red wall\nKd 0.8 0.1 0.1\nKa 1 1 1\nillum 1\n\
                     newmtl shiny\nKd 0.2 0.2 0.2\nKs 0.5 0.5 0.5\nNs 98\nNi 1.6\n\
                     newmtl mirror\nKd 0 0 0\nKs 0.9\nNs 1000\nillum 3\n\
                     newmtl brushed\nKd 0 0 0\nKs 0.9\nNs 18\nillum 5\n\
                     newmtl glass\nNi 1.45\nillum 7\nd 0.2\n\
                     newmtl lamp\nKd 0 0 0\nKe 10 9 8\n",
        );
        let kinds: Vec<MaterialKind> = lib_kinds(&l);
        assert_eq!(
            kinds[0],
            MaterialKind::Diffuse {
                reflectance: [0.8, 0.1, 0.1]
            }
        );
        assert_eq!(l.materials[0].name, "red wall");
        // α = √(2/100) = 0.1414…
        assert_eq!(
            kinds[1],
            MaterialKind::RoughPlastic {
                diffuse: [0.2; 3],
                specular: [0.5; 3],
                eta: 1.6,
                nonlinear: false,
                alpha: (0.02f32).sqrt(),
                beckmann: true
            }
        );
        assert!(
            matches!(kinds[2], MaterialKind::Conductor { specular, .. } if specular == [0.9; 3])
        );
        assert!(
            matches!(kinds[3], MaterialKind::RoughConductor { alpha_u, .. } if alpha_u == 0.1f32.sqrt())
        );
        assert_eq!(
            kinds[4],
            MaterialKind::Dielectric {
                ior: 1.45,
                ext_ior: 1.0
            }
        );
        assert_eq!(
            l.materials[5].to_material("x".into()).emission,
            [10.0, 9.0, 8.0]
        );
        // Glass with d < 1 is not warned about (dissolve is how exporters mark glass).
        assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    }

    fn lib_kinds(l: &MtlLibrary) -> Vec<MaterialKind> {
        l.materials
            .iter()
            .map(|m| m.to_material(m.name.clone()).kind)
            .collect()
    }

    #[test]
    fn warnings_once_with_lines() {
        let l = lib("newmtl a\nmap_Ka a.png\nmap_Ka b.png\nfoo 1\nfoo 2\nd 0.5\n");
        assert_eq!(
            l.warnings,
            vec![
                "t.mtl: line 2: `map_Ka` is not supported; ignored (the constant is used)",
                "t.mtl: line 4: unknown statement `foo` ignored (further ones not reported)",
            ]
        );
        // Dissolve is the opacity (glass excepted); `Tr` its complement; out of [0, 1] an
        // error naming the material's line.
        assert_eq!(
            l.materials[0].to_material("a".into()).opacity,
            Some(Opacity::Value(0.5))
        );
        let l = lib("newmtl g\nillum 4\nd 0.5\nnewmtl t\nTr 0.25\nnewmtl o\nd 1\n");
        let ops: Vec<_> = l
            .materials
            .iter()
            .map(|m| m.to_material(m.name.clone()).opacity)
            .collect();
        assert_eq!(ops, vec![None, Some(Opacity::Value(0.75)), None]);
        assert_eq!(
            err("newmtl a\nd 1.5\n"),
            "t.mtl: line 1: material `a`: dissolve 1.5 is not in [0, 1]"
        );
        // map_d and map_Ns are read (the front end loads their images).
        let l = lib("newmtl a\nmap_d -clamp on leaf mask.png\nmap_Ns -s 2 ns.png\n");
        let m = &l.materials[0];
        assert_eq!(
            m.map_d.as_ref().map(|x| (x.file.as_str(), x.clamp)),
            Some(("leaf mask.png", true))
        );
        assert_eq!(
            m.map_ns.as_ref().map(|x| (x.file.as_str(), x.scale)),
            Some(("ns.png", [2.0, 1.0]))
        );
        assert!(l.warnings.is_empty(), "{:?}", l.warnings);
    }

    #[test]
    fn texture_statements_and_their_options() {
        let l =
            lib("newmtl a\nmap_Kd -s 2 3 1 -o 0.5 0 -bm 0.2 -clamp on my wood.png\nmap_Ks s.jpg\n");
        let m = &l.materials[0];
        assert_eq!(
            m.map_kd,
            Some(MtlMap {
                file: "my wood.png".into(),
                line: 2,
                scale: [2.0, 3.0],
                offset: [0.5, 0.0],
                clamp: true,
                bm: 0.2,
            })
        );
        assert_eq!(m.map_ks.as_ref().map(|x| x.file.as_str()), Some("s.jpg"));
        assert_eq!(
            err("newmtl a\nmap_Kd -s 2\n"),
            "t.mtl: line 2: `map_Kd`: needs an image file name"
        );
        assert_eq!(
            err("newmtl a\nmap_Kd -q 1 a.png\n"),
            "t.mtl: line 2: `map_Kd`: unknown option -q"
        );
    }

    #[test]
    fn errors_name_the_line() {
        assert_eq!(err("Kd 1 1 1\n"), "t.mtl: line 1: `Kd` before any `newmtl`");
        assert_eq!(
            err("newmtl a\nKd 1 x 1\n"),
            "t.mtl: line 2: `Kd` value `x` is not a finite number"
        );
        assert_eq!(
            err("newmtl a\nKs 1 1\n"),
            "t.mtl: line 2: `Ks` needs 1 or 3 numbers, found `1 1`"
        );
        assert_eq!(
            err("newmtl a\nNs nan\n"),
            "t.mtl: line 2: `Ns` value `nan` is not a finite number"
        );
        assert_eq!(
            err("newmtl a\nnewmtl a\n"),
            "t.mtl: line 2: material `a` is defined twice"
        );
        assert_eq!(
            err("newmtl a\nillum 2.5\n"),
            "t.mtl: line 2: `illum` 2.5 is not an illumination model 0–10"
        );
        assert_eq!(
            err("newmtl a\nKd -1 0 0\n"),
            "t.mtl: line 2: `Kd` [-1.0, 0.0, 0.0] has a negative component"
        );
        assert_eq!(err("newmtl\n"), "t.mtl: line 1: `newmtl` needs a name");
    }
}
