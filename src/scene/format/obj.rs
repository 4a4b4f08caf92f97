//! Wavefront OBJ reader: `v`, `vt`, `vn` and `f` statements (corner forms `v`, `v/vt`,
//! `v//vn`, `v/vt/vn`; negative indices count back from the last vertex defined before the
//! face; polygons of any size fan-triangulated in order). Texture coordinates are kept per
//! triangle corner (`Mesh::uvs`, as written: u and v, no flip) when every corner has one;
//! a file where only some corners have one keeps none. Every other
//! statement (`o`, `g`, `s`, `usemtl`, `mtllib`, `l`, `p`, …) and `#` comments are ignored.
//! Positive indices may refer to vertices defined later in the file (checked at the end).
//!
//! Normals: OBJ indexes normals separately from positions, but `Mesh` has one normal per
//! position. If every corner has a normal and every position is used with a single normal
//! value (bit-identical, whatever its index), the normals are kept per vertex (unreferenced
//! positions get a zero normal); otherwise they are dropped and smooth shading can recompute
//! them from the triangles.

use crate::scene::mesh::{check_finite_at, file_name, At, Attribute, Fault, Mesh, MeshError};

/// Read an OBJ file's bytes; `file` names it in errors.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let mut r = Reader {
        file,
        line: 0,
        positions: Vec::new(),
        normals: Vec::new(),
        texcoords: Vec::new(),
        triangles: Vec::new(),
        tri_normals: Vec::new(),
        tri_texcoords: Vec::new(),
        all_have_texcoords: true,
        all_have_normals: true,
        faces: 0,
        forward: Vec::new(),
        polygons_split: 0,
        libraries: Vec::new(),
        material_names: Vec::new(),
        material_lines: Vec::new(),
        current_material: NO_MATERIAL,
        tri_material: Vec::new(),
        warned: Vec::new(),
        warnings: Vec::new(),
    };
    // A UTF-8 byte-order mark is not part of the first statement (it would turn `v` into an
    // unknown word and shift every index after it).
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    for raw in bytes.split(|&b| b == b'\n') {
        r.line += 1;
        // Strip the comment, then split into words (bytes: names in ignored statements may be
        // in any encoding).
        let raw = match raw.iter().position(|&b| b == b'#') {
            Some(k) => &raw[..k],
            None => raw,
        };
        let mut words = raw
            .split(|b| b.is_ascii_whitespace())
            .filter(|w| !w.is_empty());
        match words.next() {
            Some(b"v") => {
                let (p, rawp) = r.vec3(&mut words, "v")?;
                let place = At::Line(r.line);
                check_finite_at(file, place, r.positions.len(), Attribute::Position, p, rawp)?;
                r.positions.push(p);
            }
            Some(b"vn") => {
                let (n, rawn) = r.vec3(&mut words, "vn")?;
                let place = At::Line(r.line);
                check_finite_at(file, place, r.normals.len(), Attribute::Normal, n, rawn)?;
                r.normals.push(n);
            }
            Some(b"vt") => {
                let u = words
                    .next()
                    .ok_or_else(|| r.syntax("`vt` needs a u value"))?;
                let (u, _) = r.number(u, "vt")?;
                // v is optional (OBJ allows `vt u`), as is w (ignored).
                let v = match words.next() {
                    Some(v) => r.number(v, "vt")?.0,
                    None => 0.0,
                };
                if !(u.is_finite() && v.is_finite()) {
                    return Err(r.syntax("`vt` value is not a finite f32"));
                }
                r.texcoords.push([u, v]);
            }
            Some(b"f") => r.face(words)?,
            Some(b"mtllib") => {
                let names: Vec<String> = words
                    .map(|w| String::from_utf8_lossy(w).into_owned())
                    .collect();
                if names.is_empty() {
                    return Err(r.syntax("`mtllib` needs a file name"));
                }
                for n in names {
                    r.libraries.push((n, r.line));
                }
            }
            Some(b"usemtl") => {
                // The name is the rest of the line (names may hold spaces).
                let first = words
                    .next()
                    .ok_or_else(|| r.syntax("`usemtl` needs a name"))?;
                let start = first.as_ptr() as usize - raw.as_ptr() as usize;
                let name = String::from_utf8_lossy(&raw[start..]).trim().to_string();
                r.current_material = match r.material_names.iter().position(|n| *n == name) {
                    Some(k) => k as u32,
                    None => {
                        r.material_names.push(name);
                        r.material_lines.push(r.line);
                        (r.material_names.len() - 1) as u32
                    }
                };
            }
            // Statements that do not change triangle geometry: object and group names,
            // smoothing groups (luch smooths by the normals it has), points and lines,
            // free-form geometry's parameter-space vertices.
            Some(b"o" | b"g" | b"s" | b"l" | b"p" | b"vp" | b"mg") => {}
            Some(other) => {
                let word = String::from_utf8_lossy(other).into_owned();
                r.warn_unknown(word);
            }
            None => {}
        }
    }
    r.finish()
}

/// Index of a vertex defined later than the face that names it, checked at the end.
struct Forward {
    line: usize,
    face: usize,
    index: i64,
    kind: IndexKind,
}

/// What an OBJ index refers to.
#[derive(Clone, Copy, PartialEq, Eq)]
enum IndexKind {
    Position,
    TexCoord,
    Normal,
}

struct Reader<'a> {
    file: &'a str,
    line: usize,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    texcoords: Vec<[f32; 2]>,
    triangles: Vec<[u32; 3]>,
    /// Normal index of each triangle corner (`NONE` when the corner has none).
    tri_normals: Vec<[u32; 3]>,
    /// Texture-coordinate index of each triangle corner (`NONE` when it has none).
    tri_texcoords: Vec<[u32; 3]>,
    all_have_texcoords: bool,
    all_have_normals: bool,
    faces: usize,
    forward: Vec<Forward>,
    polygons_split: usize,
    /// `mtllib` file names as written, with their lines.
    libraries: Vec<(String, usize)>,
    /// `usemtl` names in order of first use, and the line of that first use.
    material_names: Vec<String>,
    material_lines: Vec<usize>,
    current_material: u32,
    tri_material: Vec<u32>,
    /// Unknown statements warned about (once each) and the warnings.
    warned: Vec<String>,
    warnings: Vec<String>,
}

const NONE: u32 = u32::MAX;
use crate::scene::mesh::{FaceMaterials, NO_MATERIAL};

impl Reader<'_> {
    /// Warn once per unknown statement keyword, with the line of its first use (names are
    /// cut at 40 characters: a binary file must not flood stderr).
    fn warn_unknown(&mut self, word: String) {
        let word: String = word.chars().take(40).collect();
        if !self.warned.contains(&word) {
            self.warnings.push(format!(
                "{}: line {}: unknown statement `{word}` ignored (further ones not reported)",
                self.file, self.line
            ));
            self.warned.push(word);
        }
    }

    fn err(&self, fault: Fault) -> MeshError {
        MeshError::at(self.file, At::Line(self.line), fault)
    }

    fn syntax(&self, msg: &str) -> MeshError {
        self.err(Fault::Syntax(msg.to_string()))
    }

    fn number(&self, word: &[u8], what: &str) -> Result<(f32, f64), MeshError> {
        let text = std::str::from_utf8(word).unwrap_or("?");
        // Parse straight to f32 (one correct rounding); the f64 is for messages.
        match (text.parse::<f32>(), text.parse::<f64>()) {
            (Ok(v), Ok(raw)) => Ok((v, raw)),
            _ => Err(self.syntax(&format!("`{what}` value `{text}` is not a number"))),
        }
    }

    /// Three numbers; more are allowed (`v x y z w`, or vertex colours) and ignored.
    fn vec3<'w>(
        &self,
        words: &mut impl Iterator<Item = &'w [u8]>,
        what: &str,
    ) -> Result<([f32; 3], [f64; 3]), MeshError> {
        let (mut v, mut raw) = ([0.0f32; 3], [0.0f64; 3]);
        for k in 0..3 {
            let w = words
                .next()
                .ok_or_else(|| self.syntax(&format!("`{what}` needs 3 numbers")))?;
            (v[k], raw[k]) = self.number(w, what)?;
        }
        Ok((v, raw))
    }

    /// Resolve a 1-based or negative index against the `defined` items so far. Positive
    /// indices past the end are kept (forward references) and checked in `finish`.
    fn resolve(&mut self, word: &[u8], defined: usize, kind: IndexKind) -> Result<u32, MeshError> {
        let face = self.faces;
        let text = std::str::from_utf8(word).unwrap_or("?");
        let Ok(raw) = text.parse::<i64>() else {
            return Err(self.syntax(&format!("face {face}: index `{text}` is not an integer")));
        };
        let range_err = |index| {
            if kind == IndexKind::TexCoord {
                texcoord_range(face, index, defined)
            } else if kind == IndexKind::Normal {
                Fault::NormalIndexOutOfRange {
                    face,
                    index,
                    normals: defined,
                }
            } else if index < 0 {
                Fault::RelativeIndexOutOfRange {
                    face,
                    index,
                    preceding: defined,
                }
            } else {
                Fault::IndexOutOfRange {
                    face,
                    index,
                    vertices: defined,
                }
            }
        };
        let index = match raw {
            0 => return Err(self.err(Fault::ZeroIndex { face })),
            r if r < 0 => {
                let i = defined as i64 + r;
                if i < 0 {
                    return Err(self.err(range_err(r)));
                }
                i
            }
            r => r - 1,
        };
        if index >= u32::MAX as i64 {
            return Err(self.err(range_err(raw)));
        }
        if index as usize >= defined {
            self.forward.push(Forward {
                line: self.line,
                face,
                index: raw,
                kind,
            });
        }
        Ok(index as u32)
    }

    fn face<'w>(&mut self, words: impl Iterator<Item = &'w [u8]>) -> Result<(), MeshError> {
        let (mut first, mut prev) = ((0, NONE, NONE), (0, NONE, NONE));
        let mut corners = 0;
        for w in words {
            let mut parts = w.split(|&b| b == b'/');
            let v = parts.next().unwrap_or(b"");
            let vt = parts.next();
            let vn = parts.next();
            if parts.next().is_some() || v.is_empty() {
                let text = String::from_utf8_lossy(w);
                return Err(self.syntax(&format!(
                    "face {}: corner `{text}` is not v, v/vt, v//vn or v/vt/vn",
                    self.faces
                )));
            }
            let p = self.resolve(v, self.positions.len(), IndexKind::Position)?;
            let tc = match vt.filter(|t| !t.is_empty()) {
                Some(vt) => self.resolve(vt, self.texcoords.len(), IndexKind::TexCoord)?,
                None => {
                    self.all_have_texcoords = false;
                    NONE
                }
            };
            let n = match vn.filter(|n| !n.is_empty()) {
                Some(vn) => self.resolve(vn, self.normals.len(), IndexKind::Normal)?,
                None => {
                    self.all_have_normals = false;
                    NONE
                }
            };
            match corners {
                0 => first = (p, n, tc),
                1 => {}
                _ => {
                    self.triangles.push([first.0, prev.0, p]);
                    self.tri_normals.push([first.1, prev.1, n]);
                    self.tri_texcoords.push([first.2, prev.2, tc]);
                    self.tri_material.push(self.current_material);
                }
            }
            prev = (p, n, tc);
            corners += 1;
        }
        if corners < 3 {
            return Err(self.err(Fault::FaceTooSmall {
                face: self.faces,
                corners,
            }));
        }
        if corners > 3 {
            self.polygons_split += 1;
        }
        self.faces += 1;
        Ok(())
    }

    fn finish(self) -> Result<Mesh, MeshError> {
        for f in &self.forward {
            let (defined, index) = (
                match f.kind {
                    IndexKind::Position => self.positions.len(),
                    IndexKind::TexCoord => self.texcoords.len(),
                    IndexKind::Normal => self.normals.len(),
                },
                f.index,
            );
            if (index - 1) as usize >= defined {
                let fault = if f.kind == IndexKind::TexCoord {
                    texcoord_range(f.face, index, defined)
                } else if f.kind == IndexKind::Normal {
                    Fault::NormalIndexOutOfRange {
                        face: f.face,
                        index,
                        normals: defined,
                    }
                } else {
                    Fault::IndexOutOfRange {
                        face: f.face,
                        index,
                        vertices: defined,
                    }
                };
                return Err(MeshError::at(self.file, At::Line(f.line), fault));
            }
        }
        if self.triangles.is_empty() {
            return Err(MeshError::at(self.file, At::Whole, Fault::NoTriangles));
        }
        let normals = self.per_vertex_normals();
        let uvs = (self.all_have_texcoords && !self.texcoords.is_empty()).then(|| {
            self.tri_texcoords
                .iter()
                .map(|c| c.map(|k| self.texcoords[k as usize]))
                .collect::<Vec<_>>()
        });
        let mut mesh = Mesh::new(
            file_name(self.file),
            self.positions,
            normals,
            self.triangles,
        );
        mesh.uvs = uvs;
        mesh.polygons_split = self.polygons_split;
        mesh.warnings = self.warnings;
        if !self.material_names.is_empty() || !self.libraries.is_empty() {
            mesh.materials = Some(FaceMaterials {
                libraries: self.libraries,
                names: self.material_names,
                first_use_line: self.material_lines,
                per_triangle: self.tri_material,
            });
        }
        mesh.validate()?;
        Ok(mesh)
    }

    /// Per-position normals when every corner has one and each position has a single normal
    /// value; None otherwise (see the module doc).
    fn per_vertex_normals(&self) -> Option<Vec<[f32; 3]>> {
        if !self.all_have_normals || self.normals.is_empty() {
            return None;
        }
        let mut out: Vec<Option<[u32; 3]>> = vec![None; self.positions.len()];
        for (tri, nrm) in self.triangles.iter().zip(&self.tri_normals) {
            for k in 0..3 {
                let bits = self.normals[nrm[k] as usize].map(f32::to_bits);
                match &mut out[tri[k] as usize] {
                    slot @ None => *slot = Some(bits),
                    Some(have) if *have == bits => {}
                    Some(_) => return None,
                }
            }
        }
        Some(
            out.into_iter()
                .map(|n| n.map_or([0.0; 3], |b| b.map(f32::from_bits)))
                .collect(),
        )
    }
}

/// A texture index past the `vt` statements (or, negative, before the first).
fn texcoord_range(face: usize, index: i64, defined: usize) -> Fault {
    Fault::Syntax(format!(
        "face {face} has texture index {index} but the file has {defined} texture coordinates \
         at that point"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse("t.obj", text.as_bytes()).unwrap_err().to_string()
    }

    const V4: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n";

    #[test]
    fn forms_and_fans() {
        let m = parse(
            "t.obj",
            format!("# c\no x\n{V4}vt 0 0\nvn 0 0 1\nf 1/1/1 2//1 3/1/1 -1//-1\ns off\n")
                .as_bytes(),
        )
        .unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.polygons_split, 1);
        assert_eq!(m.normals, Some(vec![[0.0, 0.0, 1.0]; 4]));
    }

    #[test]
    fn byte_order_mark_is_not_a_statement() {
        // Before the fix the BOM turned the first `v` into an unknown word: the first vertex
        // was dropped and index 1 named the second.
        let m = parse("t.obj", format!("\u{feff}{V4}f 1 2 3\n").as_bytes()).unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.positions[0], [0.0, 0.0, 0.0]);
        assert!(m.warnings.is_empty(), "{:?}", m.warnings);
    }

    #[test]
    fn unknown_statements_warned_once_with_the_line() {
        let m = parse(
            "t.obj",
            format!("{V4}V 1 2 3\nF 1 2 3\nV 4 5 6\nf 1 2 3\ng x\ns 1\n").as_bytes(),
        )
        .unwrap();
        assert_eq!(
            m.warnings,
            vec![
                "t.obj: line 5: unknown statement `V` ignored (further ones not reported)",
                "t.obj: line 6: unknown statement `F` ignored (further ones not reported)",
            ]
        );
    }

    #[test]
    fn usemtl_per_face_with_libraries() {
        let text = format!(
            "mtllib a.mtl b c.mtl\n{V4}f 1 2 3\nusemtl red paint\nf 1 3 4 2\nusemtl blue\nf 2 3 4\n\
             usemtl red paint\nf 1 2 4\n"
        );
        let m = parse("t.obj", text.as_bytes()).unwrap();
        let f = m.materials.unwrap();
        assert_eq!(
            f.libraries,
            vec![("a.mtl".into(), 1), ("b".into(), 1), ("c.mtl".into(), 1)]
        );
        assert_eq!(f.names, vec!["red paint".to_string(), "blue".to_string()]);
        assert_eq!(f.first_use_line, vec![7, 9]);
        // The quad splits into two triangles, both red.
        assert_eq!(f.per_triangle, vec![NO_MATERIAL, 0, 0, 1, 0]);
        assert!(err("usemtl\n").contains("`usemtl` needs a name"));
        assert!(err("mtllib\n").contains("`mtllib` needs a file name"));
    }

    #[test]
    fn texture_coordinates_per_corner() {
        // A seam: position 1 has (0, 0) on the first face and (1, 1) on the second; a
        // negative index and a `vt u` without v.
        let text = format!("{V4}vt 0 0\nvt 1 0\nvt 1 1\nvt 0.25\nf 1/1 2/2 3/3\nf 1/-2 3/3 4/4\n");
        let m = parse("t.obj", text.as_bytes()).unwrap();
        assert_eq!(
            m.uvs,
            Some(vec![
                [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
                [[1.0, 1.0], [1.0, 1.0], [0.25, 0.0]],
            ])
        );
        // One corner without a texture index: none kept.
        let text = format!("{V4}vt 0 0\nf 1/1 2/1 3/1\nf 1 3 4\n");
        assert_eq!(parse("t.obj", text.as_bytes()).unwrap().uvs, None);
        assert!(err(&format!("{V4}vt 0 0\nf 1/1 2/2 3/1\n"))
            .contains("face 0 has texture index 2 but the file has 1 texture coordinates"));
        assert!(err(&format!("{V4}vt 0 nan\nf 1/1 2/1 3/1\n")).contains("not a finite f32"));
    }

    #[test]
    fn normals_dropped_when_a_position_has_two() {
        let text = format!("{V4}vn 0 0 1\nvn 0 1 0\nf 1//1 2//1 3//1\nf 1//2 3//1 4//1\n");
        let m = parse("t.obj", text.as_bytes()).unwrap();
        assert_eq!(m.normals, None);
        // Same value under two indices is still one normal.
        let text = format!("{V4}vn 0 0 1\nvn 0 0 1\nf 1//1 2//1 3//1\nf 1//2 3//1 4//2\n");
        assert!(parse("t.obj", text.as_bytes()).unwrap().normals.is_some());
        // A corner without a normal drops them.
        let text = format!("{V4}vn 0 0 1\nf 1//1 2//1 3//1\nf 1 3//1 4//1\n");
        assert_eq!(parse("t.obj", text.as_bytes()).unwrap().normals, None);
    }

    #[test]
    fn errors_name_line_and_fault() {
        assert_eq!(
            err(&format!("{V4}f 1 2 0\n")),
            "t.obj: line 5: face 0 has index 0 (OBJ indices start at 1)"
        );
        assert_eq!(
            err(&format!("{V4}f 1 2 3\nf -5 -1 -2\n")),
            "t.obj: line 6: face 1 has relative vertex index -5 but only 4 vertices precede it"
        );
        assert_eq!(
            err(&format!("{V4}f 1 2 3\n\nf 1 2 9\n")),
            "t.obj: line 7: face 1 has vertex index 9 but the file has 4 vertices"
        );
        assert_eq!(
            err(&format!("{V4}vn 0 0 1\nf 1//1 2//2 3//1\n")),
            "t.obj: line 6: face 0 has normal index 2 but the file has 1 normals at that point"
        );
        assert_eq!(err("v 0 0\n"), "t.obj: line 1: `v` needs 3 numbers");
        assert_eq!(
            err("v 0 nan 0\n"),
            "t.obj: line 1: vertex 0 has coordinate y = NaN, which is not a finite f32"
        );
        assert_eq!(
            err("v 0 0 x1\n"),
            "t.obj: line 1: `v` value `x1` is not a number"
        );
        assert_eq!(
            err(&format!("{V4}f 1 2\n")),
            "t.obj: line 5: face 0 has 2 corners (need at least 3)"
        );
        assert_eq!(
            err(&format!("{V4}f 1 2 3/1/1/1\n")),
            "t.obj: line 5: face 0: corner `3/1/1/1` is not v, v/vt, v//vn or v/vt/vn"
        );
        assert_eq!(err(V4), "t.obj: the file has no triangles");
    }

    #[test]
    fn forward_references_allowed() {
        let m = parse("t.obj", b"f 1 2 3\nv 0 0 0\nv 1 0 0\nv 0 1 0\n").unwrap();
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(
            err("f 1 2 4\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"),
            "t.obj: line 1: face 0 has vertex index 4 but the file has 3 vertices"
        );
    }
}
