//! PLY reader (Greg Turk's polygon file format, as documented with the original `ply` library
//! and by Paul Bourke): `format ascii 1.0`, `binary_little_endian 1.0`, `binary_big_endian 1.0`.
//!
//! Reads element `vertex` (scalar x, y, z of any type, in any order, optional nx, ny, nz and
//! texture coordinates u, v — or s, t, texture_u, texture_v, texture_s, texture_t — kept per
//! triangle corner; other properties skipped) and element `face` (list `vertex_indices` or `vertex_index` of any
//! integer count and index types; polygons fan-triangulated in order). Other elements are
//! skipped, in binary by their declared layout. ASCII bodies are read one element per line.
//! Header counts are checked against the body size before anything is allocated, so a hostile
//! header gives an error, not an out-of-memory abort; a short body is reported at the record
//! where it ends. Data after the last element is ignored.

use crate::scene::mesh::{check_finite_at, file_name, At, Attribute, Fault, Mesh, MeshError};

/// Read a PLY file's bytes; `file` names it in errors.
pub fn parse(file: &str, bytes: &[u8]) -> Result<Mesh, MeshError> {
    let header = parse_header(file, bytes)?;
    check_counts(file, &header, bytes.len() - header.body_start)?;
    let plan = Plan::new(file, &header)?;
    let body = Body {
        file,
        header: &header,
        plan: &plan,
    };
    let mut mesh = match header.encoding {
        Encoding::Ascii => body.read(Ascii::new(file, bytes, header.body_start, header.lines))?,
        Encoding::Binary { big } => body.read(Binary {
            file,
            data: bytes,
            pos: header.body_start,
            big,
            record: header.body_start,
            element: String::new(),
            index: 0,
            count: 0,
        })?,
    };
    mesh.name = file_name(file);
    if mesh.triangles.is_empty() {
        return Err(MeshError::at(file, At::Whole, Fault::NoTriangles));
    }
    mesh.validate()?;
    Ok(mesh)
}

/// PLY scalar types (both the classic names and the sized aliases).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Scalar::I8,
            "uchar" | "uint8" => Scalar::U8,
            "short" | "int16" => Scalar::I16,
            "ushort" | "uint16" => Scalar::U16,
            "int" | "int32" => Scalar::I32,
            "uint" | "uint32" => Scalar::U32,
            "float" | "float32" => Scalar::F32,
            "double" | "float64" => Scalar::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Scalar::I8 | Scalar::U8 => 1,
            Scalar::I16 | Scalar::U16 => 2,
            Scalar::I32 | Scalar::U32 | Scalar::F32 => 4,
            Scalar::F64 => 8,
        }
    }

    fn is_int(self) -> bool {
        !matches!(self, Scalar::F32 | Scalar::F64)
    }

    fn range(self) -> (i64, i64) {
        match self {
            Scalar::I8 => (i8::MIN as i64, i8::MAX as i64),
            Scalar::U8 => (0, u8::MAX as i64),
            Scalar::I16 => (i16::MIN as i64, i16::MAX as i64),
            Scalar::U16 => (0, u16::MAX as i64),
            Scalar::I32 => (i32::MIN as i64, i32::MAX as i64),
            Scalar::U32 => (0, u32::MAX as i64),
            Scalar::F32 | Scalar::F64 => (i64::MIN, i64::MAX),
        }
    }
}

#[derive(Debug, Clone, Copy)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: u64,
    props: Vec<Property>,
    /// Header line declaring it, for count errors.
    line: usize,
}

impl Element {
    /// Record size when it has no lists.
    fn fixed_size(&self) -> Option<usize> {
        self.props
            .iter()
            .map(|p| match p.kind {
                Kind::Scalar(s) => Some(s.size()),
                Kind::List { .. } => None,
            })
            .sum()
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Encoding {
    Ascii,
    Binary { big: bool },
}

#[derive(Debug)]
struct Header {
    encoding: Encoding,
    elements: Vec<Element>,
    body_start: usize,
    /// Lines in the header, so ASCII body lines are numbered in the whole file.
    lines: usize,
}

fn parse_header(file: &str, bytes: &[u8]) -> Result<Header, MeshError> {
    let bad = |line: usize, msg: String| MeshError::at(file, At::Line(line), Fault::BadHeader(msg));
    let mut pos = 0;
    let mut line_no = 0;
    let mut encoding = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        let Some(len) = bytes[pos..].iter().position(|&b| b == b'\n') else {
            let what = if line_no == 0 && !bytes.starts_with(b"ply") {
                "not a PLY file (the first line is not `ply`)"
            } else {
                "the header has no `end_header` line"
            };
            return Err(bad(line_no.max(1), what.to_string()));
        };
        line_no += 1;
        let raw = &bytes[pos..pos + len];
        pos += len + 1;
        let Ok(text) = std::str::from_utf8(raw) else {
            return Err(bad(line_no, "a header line is not text".to_string()));
        };
        let text = text.trim_end_matches('\r');
        if line_no == 1 {
            if text.trim_end() != "ply" {
                return Err(bad(
                    1,
                    "not a PLY file (the first line is not `ply`)".to_string(),
                ));
            }
            continue;
        }
        let mut words = text.split_ascii_whitespace();
        let Some(keyword) = words.next() else {
            continue;
        };
        let words: Vec<&str> = words.collect();
        match keyword {
            "comment" | "obj_info" => {}
            "format" => {
                if encoding.is_some() {
                    return Err(bad(line_no, "a second `format` line".to_string()));
                }
                encoding = Some(match words.as_slice() {
                    ["ascii", "1.0"] => Encoding::Ascii,
                    ["binary_little_endian", "1.0"] => Encoding::Binary { big: false },
                    ["binary_big_endian", "1.0"] => Encoding::Binary { big: true },
                    _ => {
                        return Err(MeshError::at(
                            file,
                            At::Line(line_no),
                            Fault::UnknownFormat(words.join(" ")),
                        ))
                    }
                });
            }
            "element" => {
                let [name, count] = words.as_slice() else {
                    return Err(bad(line_no, "expected `element NAME COUNT`".to_string()));
                };
                let Ok(count) = count.parse::<u64>() else {
                    return Err(bad(
                        line_no,
                        format!("element count `{count}` is not a count"),
                    ));
                };
                if let Some(prev) = elements.last() {
                    check_has_props(file, prev)?;
                }
                if elements.iter().any(|e| e.name == *name) {
                    return Err(bad(line_no, format!("a second `{name}` element")));
                }
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                    line: line_no,
                });
            }
            "property" => {
                let Some(element) = elements.last_mut() else {
                    return Err(bad(line_no, "a property before any element".to_string()));
                };
                let ty = |name: &str| {
                    Scalar::from_name(name)
                        .ok_or_else(|| bad(line_no, format!("unknown property type `{name}`")))
                };
                let (kind, name) =
                    match words.as_slice() {
                        ["list", count, item, name] => {
                            let count = ty(count)?;
                            if !count.is_int() {
                                return Err(bad(
                                    line_no,
                                    format!("list `{name}` has a non-integer count type"),
                                ));
                            }
                            (
                                Kind::List {
                                    count,
                                    item: ty(item)?,
                                },
                                name,
                            )
                        }
                        [t, name] if *t != "list" => (Kind::Scalar(ty(t)?), name),
                        _ => return Err(bad(
                            line_no,
                            "expected `property TYPE NAME` or `property list COUNT_TYPE TYPE NAME`"
                                .to_string(),
                        )),
                    };
                if element.props.iter().any(|p| p.name == *name) {
                    return Err(bad(line_no, format!("a second property `{name}`")));
                }
                element.props.push(Property {
                    name: name.to_string(),
                    kind,
                });
            }
            "end_header" => {
                if let Some(last) = elements.last() {
                    check_has_props(file, last)?;
                }
                let Some(encoding) = encoding else {
                    return Err(bad(
                        line_no,
                        "no `format` line before `end_header`".to_string(),
                    ));
                };
                return Ok(Header {
                    encoding,
                    elements,
                    body_start: pos,
                    lines: line_no,
                });
            }
            other => {
                return Err(bad(line_no, format!("unknown keyword `{other}`")));
            }
        }
    }
}

/// An element with no properties would make every record empty (and ASCII records unreadable).
fn check_has_props(file: &str, e: &Element) -> Result<(), MeshError> {
    if e.props.is_empty() && e.count > 0 {
        return Err(MeshError::at(
            file,
            At::Line(e.line),
            Fault::BadHeader(format!("element `{}` has no properties", e.name)),
        ));
    }
    Ok(())
}

/// Refuse absurd counts before allocating: every record takes at least one byte (binary
/// elements have at least one property; ASCII records are non-blank lines), so all counts
/// together cannot exceed the body size. Shortfalls below that are found while reading and
/// reported as `Truncated` with the record where the data ends; allocations are capped by the
/// body size as well (`Body::read`).
fn check_counts(file: &str, header: &Header, body_len: usize) -> Result<(), MeshError> {
    let mut need: u128 = 0;
    for e in &header.elements {
        need += e.count as u128;
        if need > body_len as u128 {
            return Err(MeshError::at(
                file,
                At::Line(e.line),
                Fault::CountTooLarge {
                    element: e.name.clone(),
                    count: e.count,
                    bytes: body_len as u64,
                },
            ));
        }
    }
    Ok(())
}

/// What each property of the vertex and face elements is used for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    Position(usize),
    Normal(usize),
    Uv(usize),
    Indices,
    Skip,
}

struct Plan {
    vertex: usize,
    face: usize,
    vertex_roles: Vec<Role>,
    face_roles: Vec<Role>,
    has_normals: bool,
    has_uvs: bool,
}

/// The names PLY writers give texture coordinates (Blender `s`/`t`, others `u`/`v`,
/// `texture_u`/`texture_v`, `texture_s`/`texture_t`), first pair found wins.
const UV_NAMES: [[&str; 2]; 4] = [
    ["u", "v"],
    ["s", "t"],
    ["texture_u", "texture_v"],
    ["texture_s", "texture_t"],
];

impl Plan {
    fn new(file: &str, header: &Header) -> Result<Self, MeshError> {
        let whole = |fault| MeshError::at(file, At::Whole, fault);
        let find = |name: &'static str| {
            header
                .elements
                .iter()
                .position(|e| e.name == name)
                .ok_or_else(|| whole(Fault::MissingElement(name)))
        };
        let vertex = find("vertex")?;
        let face = find("face")?;
        let (ve, fe) = (&header.elements[vertex], &header.elements[face]);
        if ve.count > u32::MAX as u64 {
            return Err(MeshError::at(
                file,
                At::Line(ve.line),
                Fault::TooManyVertices { count: ve.count },
            ));
        }
        let scalar = |p: &Property| matches!(p.kind, Kind::Scalar(_));
        let mut vertex_roles = vec![Role::Skip; ve.props.len()];
        let mut normals = 0;
        for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let Some(i) = ve.props.iter().position(|p| p.name == axis && scalar(p)) else {
                return Err(whole(Fault::MissingProperty {
                    element: "vertex",
                    property: axis,
                }));
            };
            vertex_roles[i] = Role::Position(k);
        }
        for (k, axis) in ["nx", "ny", "nz"].into_iter().enumerate() {
            if let Some(i) = ve.props.iter().position(|p| p.name == axis && scalar(p)) {
                vertex_roles[i] = Role::Normal(k);
                normals += 1;
            }
        }
        // Normals only when all three components are there.
        if normals < 3 {
            for r in &mut vertex_roles {
                if matches!(r, Role::Normal(_)) {
                    *r = Role::Skip;
                }
            }
        }
        let mut has_uvs = false;
        for pair in UV_NAMES {
            let found = pair.map(|n| ve.props.iter().position(|p| p.name == n && scalar(p)));
            if let [Some(iu), Some(iv)] = found {
                vertex_roles[iu] = Role::Uv(0);
                vertex_roles[iv] = Role::Uv(1);
                has_uvs = true;
                break;
            }
        }
        let mut face_roles = vec![Role::Skip; fe.props.len()];
        let Some(i) = fe.props.iter().position(|p| {
            matches!(p.kind, Kind::List { item, .. } if item.is_int())
                && (p.name == "vertex_indices" || p.name == "vertex_index")
        }) else {
            return Err(whole(Fault::MissingProperty {
                element: "face",
                property: "vertex_indices",
            }));
        };
        face_roles[i] = Role::Indices;
        Ok(Plan {
            vertex,
            face,
            vertex_roles,
            face_roles,
            has_normals: normals == 3,
            has_uvs,
        })
    }
}

/// A record source: ASCII lines or a binary cursor. Errors carry the current record's place.
trait Source {
    /// Start reading record `index` of `count` of `element`.
    fn begin(&mut self, element: &str, index: u64, count: u64) -> Result<(), MeshError>;
    /// An integer-typed value (list count or index).
    fn int(&mut self, ty: Scalar, what: &str) -> Result<i64, MeshError>;
    /// A coordinate, correctly rounded to f32 (value before rounding returned for messages).
    fn coord(&mut self, ty: Scalar, what: &str) -> Result<(f32, f64), MeshError>;
    fn skip(&mut self, ty: Scalar, what: &str) -> Result<(), MeshError>;
    /// Finish the record (ASCII: no values left over).
    fn end(&mut self) -> Result<(), MeshError>;
    /// Skip a whole element; `fixed` is its record size when it has no lists.
    fn skip_element(&mut self, e: &Element, fixed: Option<usize>) -> Result<(), MeshError>;
    fn place(&self) -> At;
    fn file(&self) -> &str;
}

struct Body<'a> {
    file: &'a str,
    header: &'a Header,
    plan: &'a Plan,
}

impl Body<'_> {
    fn read<S: Source>(&self, mut src: S) -> Result<Mesh, MeshError> {
        // Capacity from the header, capped by what the body could hold (check_counts).
        let vcount = self.header.elements[self.plan.vertex].count as usize;
        let fcount = self.header.elements[self.plan.face].count as usize;
        let mut mesh = Mesh::new(self.file, Vec::with_capacity(vcount), None, Vec::new());
        let mut normals = Vec::with_capacity(if self.plan.has_normals { vcount } else { 0 });
        let mut uvs: Vec<[f32; 2]> = Vec::with_capacity(if self.plan.has_uvs { vcount } else { 0 });
        mesh.triangles.reserve(fcount);
        for (ei, e) in self.header.elements.iter().enumerate() {
            if ei == self.plan.vertex {
                for i in 0..e.count {
                    src.begin(&e.name, i, e.count)?;
                    let (mut p, mut n, mut uv) = ([0.0f32; 3], [0.0f32; 3], [0.0f32; 2]);
                    let (mut praw, mut nraw) = ([0.0f64; 3], [0.0f64; 3]);
                    for (prop, role) in e.props.iter().zip(&self.plan.vertex_roles) {
                        match (*role, prop.kind) {
                            (Role::Position(k), Kind::Scalar(t)) => {
                                (p[k], praw[k]) = src.coord(t, &prop.name)?
                            }
                            (Role::Normal(k), Kind::Scalar(t)) => {
                                (n[k], nraw[k]) = src.coord(t, &prop.name)?
                            }
                            (Role::Uv(k), Kind::Scalar(t)) => {
                                let (x, raw) = src.coord(t, &prop.name)?;
                                if !x.is_finite() {
                                    let raw = if raw.abs() >= 1e16 {
                                        format!("{raw:e}")
                                    } else {
                                        format!("{raw}")
                                    };
                                    return Err(MeshError::at(
                                        self.file,
                                        src.place(),
                                        Fault::Syntax(format!(
                                            "vertex {i} has texture coordinate {} = {raw}, \
                                             which is not a finite f32",
                                            prop.name
                                        )),
                                    ));
                                }
                                uv[k] = x;
                            }
                            _ => skip_property(&mut src, prop)?,
                        }
                    }
                    src.end()?;
                    let place = src.place();
                    check_finite_at(self.file, place, i as usize, Attribute::Position, p, praw)?;
                    mesh.positions.push(p);
                    if self.plan.has_normals {
                        check_finite_at(self.file, place, i as usize, Attribute::Normal, n, nraw)?;
                        normals.push(n);
                    }
                    if self.plan.has_uvs {
                        uvs.push(uv);
                    }
                }
            } else if ei == self.plan.face {
                for i in 0..e.count {
                    src.begin(&e.name, i, e.count)?;
                    for (prop, role) in e.props.iter().zip(&self.plan.face_roles) {
                        match (*role, prop.kind) {
                            (Role::Indices, Kind::List { count, item }) => {
                                self.read_polygon(&mut src, &mut mesh, i as usize, count, item)?
                            }
                            _ => skip_property(&mut src, prop)?,
                        }
                    }
                    src.end()?;
                }
            } else {
                src.skip_element(e, e.fixed_size())?;
            }
        }
        if self.plan.has_normals {
            mesh.normals = Some(normals);
        }
        if self.plan.has_uvs {
            // Indices were checked against the vertex count when read.
            let per_corner = mesh
                .triangles
                .iter()
                .map(|t| t.map(|k| uvs[k as usize]))
                .collect();
            mesh.uvs = Some(per_corner);
        }
        Ok(mesh)
    }

    /// Read one `vertex_indices` list and fan-triangulate it: (v0, v1, v2), (v0, v2, v3), …
    fn read_polygon<S: Source>(
        &self,
        src: &mut S,
        mesh: &mut Mesh,
        face: usize,
        count_ty: Scalar,
        item: Scalar,
    ) -> Result<(), MeshError> {
        let vertices = self.header.elements[self.plan.vertex].count as usize;
        let corners = list_len(src, count_ty)?;
        if corners < 3 {
            return Err(MeshError::at(
                src.file(),
                src.place(),
                Fault::FaceTooSmall {
                    face,
                    corners: corners as usize,
                },
            ));
        }
        let (mut first, mut prev) = (0u32, 0u32);
        for k in 0..corners {
            let index = src.int(item, "vertex_indices")?;
            if index < 0 || index as u64 >= vertices as u64 {
                return Err(MeshError::at(
                    src.file(),
                    src.place(),
                    Fault::IndexOutOfRange {
                        face,
                        index,
                        vertices,
                    },
                ));
            }
            let index = index as u32;
            match k {
                0 => first = index,
                1 => {}
                _ => mesh.triangles.push([first, prev, index]),
            }
            prev = index;
        }
        if corners > 3 {
            mesh.polygons_split += 1;
        }
        Ok(())
    }
}

fn list_len<S: Source>(src: &mut S, ty: Scalar) -> Result<u64, MeshError> {
    let n = src.int(ty, "list count")?;
    u64::try_from(n).map_err(|_| {
        MeshError::at(
            src.file(),
            src.place(),
            Fault::Syntax(format!("negative list count {n}")),
        )
    })
}

fn skip_property<S: Source>(src: &mut S, prop: &Property) -> Result<(), MeshError> {
    match prop.kind {
        Kind::Scalar(t) => src.skip(t, &prop.name),
        Kind::List { count, item } => {
            for _ in 0..list_len(src, count)? {
                src.skip(item, &prop.name)?;
            }
            Ok(())
        }
    }
}

// ---------------------------------------------------------------------------------------------
// ASCII bodies: one record per line, whitespace-separated values.

struct Ascii<'a> {
    file: &'a str,
    data: &'a [u8],
    pos: usize,
    /// 1-based number of the line being read.
    line: usize,
    /// Unread rest of the current line.
    rest: &'a [u8],
    element: String,
    index: u64,
}

impl<'a> Ascii<'a> {
    fn new(file: &'a str, data: &'a [u8], pos: usize, header_lines: usize) -> Self {
        Ascii {
            file,
            data,
            pos,
            line: header_lines,
            rest: &[],
            element: String::new(),
            index: 0,
        }
    }

    fn err(&self, fault: Fault) -> MeshError {
        MeshError::at(self.file, At::Line(self.line), fault)
    }

    /// Next non-blank line, or None at the end of the data.
    fn next_line(&mut self) -> Option<&'a [u8]> {
        while self.pos < self.data.len() {
            let rest = &self.data[self.pos..];
            let len = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
            self.pos += (len + 1).min(rest.len());
            self.line += 1;
            let line = &rest[..len];
            if line.iter().any(|b| !b.is_ascii_whitespace()) {
                return Some(line);
            }
        }
        None
    }

    fn token(&mut self, what: &str) -> Result<&'a str, MeshError> {
        let start = self.rest.iter().position(|b| !b.is_ascii_whitespace());
        let Some(start) = start else {
            return Err(self.err(Fault::Syntax(format!(
                "{} {} ends before its `{what}` value",
                self.element, self.index
            ))));
        };
        let rest = &self.rest[start..];
        let len = rest
            .iter()
            .position(|b| b.is_ascii_whitespace())
            .unwrap_or(rest.len());
        self.rest = &rest[len..];
        std::str::from_utf8(&rest[..len]).map_err(|_| {
            self.err(Fault::Syntax(format!(
                "{} {}: `{what}` is not text",
                self.element, self.index
            )))
        })
    }

    fn bad_value(&self, what: &str, tok: &str, expected: &str) -> MeshError {
        self.err(Fault::Syntax(format!(
            "{} {}: `{what}` is `{tok}`, expected {expected}",
            self.element, self.index
        )))
    }
}

impl Source for Ascii<'_> {
    fn begin(&mut self, element: &str, index: u64, count: u64) -> Result<(), MeshError> {
        if self.element != element {
            self.element = element.to_string();
        }
        self.index = index;
        match self.next_line() {
            Some(line) => {
                self.rest = line;
                Ok(())
            }
            None => Err(self.err(Fault::Truncated {
                element: element.to_string(),
                index,
                count,
            })),
        }
    }

    fn int(&mut self, ty: Scalar, what: &str) -> Result<i64, MeshError> {
        let tok = self.token(what)?;
        self.int_of(tok, ty, what)
    }

    fn coord(&mut self, ty: Scalar, what: &str) -> Result<(f32, f64), MeshError> {
        let tok = self.token(what)?;
        if ty.is_int() {
            let v = self.int_of(tok, ty, what)?;
            return Ok((v as f32, v as f64));
        }
        // Parse straight to f32 (one correct rounding from decimal); the f64 is for messages.
        match (tok.parse::<f32>(), tok.parse::<f64>()) {
            (Ok(v), Ok(raw)) => Ok((v, raw)),
            _ => Err(self.bad_value(what, tok, "a number")),
        }
    }

    fn skip(&mut self, ty: Scalar, what: &str) -> Result<(), MeshError> {
        let tok = self.token(what)?;
        let ok = if ty.is_int() {
            tok.parse::<i64>().is_ok()
        } else {
            tok.parse::<f64>().is_ok()
        };
        if ok {
            Ok(())
        } else {
            Err(self.bad_value(what, tok, "a number"))
        }
    }

    fn end(&mut self) -> Result<(), MeshError> {
        if self.rest.iter().any(|b| !b.is_ascii_whitespace()) {
            return Err(self.err(Fault::Syntax(format!(
                "{} {} has more values than its properties",
                self.element, self.index
            ))));
        }
        Ok(())
    }

    fn skip_element(&mut self, e: &Element, _fixed: Option<usize>) -> Result<(), MeshError> {
        // Read the values anyway: a record with the wrong number of values means the lines
        // are misaligned, which must not go unnoticed.
        for i in 0..e.count {
            self.begin(&e.name, i, e.count)?;
            for p in &e.props {
                skip_property(self, p)?;
            }
            self.end()?;
        }
        Ok(())
    }

    fn place(&self) -> At {
        At::Line(self.line)
    }

    fn file(&self) -> &str {
        self.file
    }
}

impl Ascii<'_> {
    fn int_of(&self, tok: &str, ty: Scalar, what: &str) -> Result<i64, MeshError> {
        let (lo, hi) = ty.range();
        match tok.parse::<i64>() {
            Ok(v) if (lo..=hi).contains(&v) => Ok(v),
            _ => Err(self.bad_value(what, tok, &format!("an integer of type {ty:?}"))),
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Binary bodies.

struct Binary<'a> {
    file: &'a str,
    data: &'a [u8],
    pos: usize,
    big: bool,
    /// Offset of the current record, for messages.
    record: usize,
    element: String,
    index: u64,
    count: u64,
}

impl Binary<'_> {
    fn truncated(&self) -> MeshError {
        MeshError::at(
            self.file,
            At::Byte(self.record as u64),
            Fault::Truncated {
                element: self.element.clone(),
                index: self.index,
                count: self.count,
            },
        )
    }

    fn take<const N: usize>(&mut self) -> Result<[u8; N], MeshError> {
        let bytes = self
            .data
            .get(self.pos..self.pos + N)
            .ok_or_else(|| self.truncated())?;
        self.pos += N;
        let mut out = [0u8; N];
        out.copy_from_slice(bytes);
        if self.big {
            out.reverse();
        }
        Ok(out)
    }

    /// Read any scalar; integers exactly as i64, floats as f64 (f32 widened exactly).
    fn value(&mut self, ty: Scalar) -> Result<Value, MeshError> {
        Ok(match ty {
            Scalar::I8 => Value::Int(i8::from_le_bytes(self.take()?) as i64),
            Scalar::U8 => Value::Int(u8::from_le_bytes(self.take()?) as i64),
            Scalar::I16 => Value::Int(i16::from_le_bytes(self.take()?) as i64),
            Scalar::U16 => Value::Int(u16::from_le_bytes(self.take()?) as i64),
            Scalar::I32 => Value::Int(i32::from_le_bytes(self.take()?) as i64),
            Scalar::U32 => Value::Int(u32::from_le_bytes(self.take()?) as i64),
            Scalar::F32 => Value::Float(f32::from_le_bytes(self.take()?) as f64),
            Scalar::F64 => Value::Float(f64::from_le_bytes(self.take()?)),
        })
    }
}

enum Value {
    Int(i64),
    Float(f64),
}

impl Source for Binary<'_> {
    fn begin(&mut self, element: &str, index: u64, count: u64) -> Result<(), MeshError> {
        if self.element != element {
            self.element = element.to_string();
        }
        self.index = index;
        self.count = count;
        self.record = self.pos;
        Ok(())
    }

    fn int(&mut self, ty: Scalar, what: &str) -> Result<i64, MeshError> {
        match self.value(ty)? {
            Value::Int(v) => Ok(v),
            // The header check only lets integer types through here.
            Value::Float(_) => Err(MeshError::at(
                self.file,
                At::Byte(self.record as u64),
                Fault::Syntax(format!("`{what}` is not an integer")),
            )),
        }
    }

    fn coord(&mut self, ty: Scalar, _what: &str) -> Result<(f32, f64), MeshError> {
        Ok(match self.value(ty)? {
            Value::Int(v) => (v as f32, v as f64),
            Value::Float(v) => (v as f32, v),
        })
    }

    fn skip(&mut self, ty: Scalar, _what: &str) -> Result<(), MeshError> {
        let n = ty.size();
        if self.data.len() - self.pos < n {
            return Err(self.truncated());
        }
        self.pos += n;
        Ok(())
    }

    fn end(&mut self) -> Result<(), MeshError> {
        Ok(())
    }

    fn skip_element(&mut self, e: &Element, fixed: Option<usize>) -> Result<(), MeshError> {
        if let Some(size) = fixed.filter(|&s| s > 0) {
            // No lists: jump over the whole element at once.
            let left = self.data.len() - self.pos;
            let total = e.count as u128 * size as u128;
            if total > left as u128 {
                // Report the first record that does not fit.
                let whole = left / size;
                self.begin(&e.name, whole as u64, e.count)?;
                self.record = self.pos + whole * size;
                return Err(self.truncated());
            }
            self.pos += total as usize;
            return Ok(());
        }
        for i in 0..e.count {
            self.begin(&e.name, i, e.count)?;
            for p in &e.props {
                skip_property(self, p)?;
            }
        }
        Ok(())
    }

    fn place(&self) -> At {
        At::Byte(self.record as u64)
    }

    fn file(&self) -> &str {
        self.file
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> String {
        parse("t.ply", text.as_bytes()).unwrap_err().to_string()
    }

    const HEAD: &str = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n\
                        property float y\nproperty float z\nelement face 1\n\
                        property list uchar int vertex_indices\nend_header\n";

    #[test]
    fn texture_coordinates() {
        let head = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\n\
                    property float y\nproperty float z\nproperty float s\nproperty float t\n\
                    element face 1\nproperty list uchar int vertex_indices\nend_header\n";
        let m = parse(
            "t.ply",
            format!("{head}0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 0.5\n4 0 1 2 3\n").as_bytes(),
        )
        .unwrap();
        assert_eq!(
            m.uvs,
            Some(vec![
                [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]],
                [[0.0, 0.0], [1.0, 1.0], [0.0, 0.5]],
            ])
        );
        // Only one of a pair: no texture coordinates.
        let head = HEAD.replace("property float z\n", "property float z\nproperty float u\n");
        let m = parse(
            "t.ply",
            format!("{head}0 0 0 0\n1 0 0 1\n0 1 0 0\n3 0 1 2\n").as_bytes(),
        );
        assert_eq!(m.unwrap().uvs, None);
        let head = HEAD.replace(
            "property float z\n",
            "property float z\nproperty double u\nproperty double v\n",
        );
        let e = err(&format!(
            "{head}0 0 0 0 0\n1 0 0 1e39 0\n0 1 0 0 0\n3 0 1 2\n"
        ));
        assert!(
            e.contains("vertex 1 has texture coordinate u = 1e39"),
            "{e}"
        );
    }

    #[test]
    fn minimal_ascii() {
        let m = parse(
            "dir/t.ply",
            format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes(),
        )
        .unwrap();
        assert_eq!(m.name, "t.ply");
        assert_eq!(m.triangles, vec![[0, 1, 2]]);
        assert_eq!(m.normals, None);
    }

    #[test]
    fn ascii_value_errors_name_the_line() {
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n")),
            "t.ply: line 11: vertex 1: `y` is `zero`, expected a number"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n0 1 0 7\n3 0 1 2\n")),
            "t.ply: line 12: vertex 2 has more values than its properties"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n3 0 1\n")),
            "t.ply: line 13: face 0 ends before its `vertex_indices` value"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n300 0 1 2\n")),
            "t.ply: line 13: face 0: `list count` is `300`, expected an integer of type U8"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n0 1 0\n2 0 1\n")),
            "t.ply: line 13: face 0 has 2 corners (need at least 3)"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n")),
            "t.ply: line 11: the file ends inside vertex 2 (of 3)"
        );
        assert_eq!(
            err(&format!("{HEAD}0 0 0\n1 0 0\n0 1e39 0\n3 0 1 2\n")),
            "t.ply: line 12: vertex 2 has coordinate y = 1e39, which is not a finite f32"
        );
    }

    #[test]
    fn header_errors() {
        assert_eq!(
            err("ply\nformat ascii 1.0\nelement vertex 1\nproperty flot x\nend_header\n"),
            "t.ply: line 4: bad header: unknown property type `flot`"
        );
        assert_eq!(
            err("ply\nformat ascii 1.0\nproperty float x\nend_header\n"),
            "t.ply: line 3: bad header: a property before any element"
        );
        assert_eq!(
            err("ply\nformat ascii 1.0\nelement vertex 1\n"),
            "t.ply: line 3: bad header: the header has no `end_header` line"
        );
        assert_eq!(
            err("PLY\n"),
            "t.ply: line 1: bad header: not a PLY file (the first line is not `ply`)"
        );
        assert_eq!(
            err(""),
            "t.ply: line 1: bad header: not a PLY file (the first line is not `ply`)"
        );
        assert_eq!(
            err("ply\nformat ascii 2.0\nend_header\n"),
            "t.ply: line 2: unknown format `ascii 2.0` (expected ascii, binary_little_endian \
             or binary_big_endian 1.0)"
        );
        assert_eq!(
            err("ply\nelement vertex 0\nproperty float x\nend_header\n"),
            "t.ply: line 4: bad header: no `format` line before `end_header`"
        );
        assert_eq!(
            err("ply\nformat ascii 1.0\nelement vertex 2\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"),
            "t.ply: line 3: bad header: element `vertex` has no properties"
        );
        assert_eq!(
            err("ply\r\nformat ascii 1.0\r\nelement face 0\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"),
            "t.ply: the file has no `vertex` element"
        );
        assert_eq!(
            err("ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty list uchar float y\nproperty float z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n"),
            "t.ply: element `vertex` has no scalar property `y`"
        );
    }

    #[test]
    fn hostile_counts_are_errors_not_allocations() {
        let text = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
                    property float x\nproperty float y\nproperty float z\nelement face 1\n\
                    property list uchar int vertex_indices\nend_header\n\0\0\0\0";
        assert_eq!(
            err(text),
            "t.ply: line 3: the header declares 4000000000 `vertex` elements but the body has \
             only 4 bytes"
        );
        let text = "ply\nformat binary_little_endian 1.0\nelement vertex 3\n\
                    property float x\nproperty float y\nproperty float z\nelement face 18446744073709551615\n\
                    property list uchar int vertex_indices\nend_header\n";
        let text = format!("{text}{}", "\0".repeat(40));
        assert_eq!(
            err(&text),
            "t.ply: line 7: the header declares 18446744073709551615 `face` elements but the \
             body has only 40 bytes"
        );
    }
}
