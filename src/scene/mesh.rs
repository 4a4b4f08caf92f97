//! Triangle meshes as loaded from files or built in code: the `Mesh` type, its validation and
//! statistics, the loader error type, and `load_mesh` (dispatch by extension or `builtin:` name).
//!
//! Degeneracy is decided exactly: a triangle has zero area iff all three components of
//! `cross(v1 - v0, v2 - v0)` are zero, and each component is a 2×2 determinant of f32
//! differences, which we evaluate with a floating-point filter and, when the filter cannot
//! decide, with exact expansion arithmetic (Shewchuk 1997, "Adaptive Precision Floating-Point
//! Arithmetic and Fast Robust Geometric Predicates", TwoSum / TwoProduct / Grow-Expansion).

use std::fmt;
use std::path::Path;

/// A triangle mesh. Positions are shared by index; `triangles` holds every triangle in input
/// order (polygons fan-triangulated in place), degenerate ones included, so that the triangle
/// index is the primitive id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// File name (without directories) or built-in name (`builtin:sphere`).
    pub name: String,
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals, when the input has them (same length as `positions`).
    pub normals: Option<Vec<[f32; 3]>>,
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, its corners' texture coordinates (u, v), when the input has them (OBJ
    /// `vt`, PLY `u`/`v`, Mitsuba `.serialized`). Kept per corner, not per vertex: an OBJ
    /// position may carry different (u, v) on different faces (a seam).
    pub uvs: Option<Vec<[[f32; 2]; 3]>>,
    /// Per-face materials named by the file (OBJ `usemtl`, with its `mtllib`s), if any.
    pub materials: Option<FaceMaterials>,
    /// What the reader skipped that the user should know about (unknown statements), one
    /// line each with the file and line; front ends print them.
    pub warnings: Vec<String>,
    /// Input faces with more than three corners that the loader fan-triangulated (0 for meshes
    /// built in code). Kept here because the triangles alone cannot tell it.
    pub polygons_split: usize,
}

/// `FaceMaterials::per_triangle` of a face before any `usemtl`: the shape's own material.
pub const NO_MATERIAL: u32 = u32::MAX;

/// Materials a mesh file assigns per face (OBJ `usemtl`), by name; the names are resolved in
/// the material libraries (`mtllib`) by the front end.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FaceMaterials {
    /// Library file names as written (relative to the mesh file), with their lines.
    pub libraries: Vec<(String, usize)>,
    /// Material names in order of first use, and the line of that first use.
    pub names: Vec<String>,
    pub first_use_line: Vec<usize>,
    /// Per triangle: index into `names`, or NO_MATERIAL.
    pub per_triangle: Vec<u32>,
}

/// Counts reported for a mesh (`Mesh::stats`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MeshStats {
    pub vertices: usize,
    pub triangles: usize,
    pub degenerate: usize,
    pub polygons_split: usize,
}

impl fmt::Display for MeshStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} vertices, {} triangles ({} degenerate, {} polygons split)",
            self.vertices, self.triangles, self.degenerate, self.polygons_split
        )
    }
}

impl Mesh {
    /// A mesh built in code (no polygons were split).
    pub fn new(
        name: impl Into<String>,
        positions: Vec<[f32; 3]>,
        normals: Option<Vec<[f32; 3]>>,
        triangles: Vec<[u32; 3]>,
    ) -> Self {
        Self {
            name: name.into(),
            positions,
            normals,
            triangles,
            uvs: None,
            materials: None,
            warnings: Vec::new(),
            polygons_split: 0,
        }
    }

    /// The same mesh with per-corner texture coordinates (one triple per triangle).
    pub fn with_uvs(mut self, uvs: Vec<[[f32; 2]; 3]>) -> Self {
        self.uvs = Some(uvs);
        self
    }

    /// Zero area: a repeated index, or `cross(v1 - v0, v2 - v0) == 0` exactly.
    ///
    /// Exact, not approximate: the f32 differences are formed in f64 as TwoSum pairs (exact,
    /// since f32 values are f64 values and no f32 difference overflows f64), the products as
    /// TwoProduct pairs (exact with FMA: every term is a multiple of 2^-298, far above the f64
    /// underflow threshold 2^-1074, and below 2^256), and each component's 16 terms are summed
    /// into a nonoverlapping expansion, which is zero iff all its components are. A cheap f64
    /// filter (bound derived in `det2_is_zero`) settles almost every triangle before that.
    ///
    /// Panics if `tri` or one of its indices is out of range (call `validate` first).
    pub fn is_degenerate(&self, tri: usize) -> bool {
        let [i0, i1, i2] = self.triangles[tri];
        if i0 == i1 || i1 == i2 || i0 == i2 {
            return true;
        }
        let p = |i: u32| self.positions[i as usize];
        triangle_area_is_zero(p(i0), p(i1), p(i2))
    }

    pub fn stats(&self) -> MeshStats {
        MeshStats {
            vertices: self.positions.len(),
            triangles: self.triangles.len(),
            degenerate: (0..self.triangles.len())
                .filter(|&t| self.is_degenerate(t))
                .count(),
            polygons_split: self.polygons_split,
        }
    }

    /// Axis-aligned bounds of all positions (referenced or not). An empty mesh gives the
    /// empty box `([inf; 3], [-inf; 3])`, the identity of box union.
    pub fn bounds(&self) -> ([f32; 3], [f32; 3]) {
        let mut lo = [f32::INFINITY; 3];
        let mut hi = [f32::NEG_INFINITY; 3];
        for p in &self.positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// Check indices in range, at most 2^32 - 1 vertices, all coordinates finite, and normals
    /// (if any) one per position and finite. Called by the loaders before returning, and usable
    /// for procedural meshes. The error names the first offending triangle or vertex.
    pub fn validate(&self) -> Result<(), MeshError> {
        let fault = |fault| MeshError::Fault {
            file: self.name.clone(),
            at: At::Whole,
            fault,
        };
        let n = self.positions.len();
        if n > u32::MAX as usize {
            return Err(fault(Fault::TooManyVertices { count: n as u64 }));
        }
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as usize >= n) {
                return Err(fault(Fault::TriangleIndex {
                    triangle: t,
                    index: bad,
                    vertices: n,
                }));
            }
        }
        check_finite(&self.positions, Attribute::Position).map_err(fault)?;
        if let Some(normals) = &self.normals {
            if normals.len() != n {
                return Err(fault(Fault::NormalCount {
                    normals: normals.len(),
                    vertices: n,
                }));
            }
            check_finite(normals, Attribute::Normal).map_err(fault)?;
        }
        if let Some(uvs) = &self.uvs {
            if uvs.len() != self.triangles.len() {
                return Err(fault(Fault::UvCount {
                    uvs: uvs.len(),
                    triangles: self.triangles.len(),
                }));
            }
            if let Some(t) = uvs
                .iter()
                .position(|c| c.iter().flatten().any(|x| !x.is_finite()))
            {
                return Err(fault(Fault::Syntax(format!(
                    "triangle {t} has a texture coordinate that is not a finite f32"
                ))));
            }
        }
        Ok(())
    }
}

/// Loader-side finiteness check of one vertex, with its place in the file; `raw` is the value
/// before rounding to f32, for the message (1e39 is finite in a double but not as f32).
pub(crate) fn check_finite_at(
    file: &str,
    at: At,
    vertex: usize,
    what: Attribute,
    v: [f32; 3],
    raw: [f64; 3],
) -> Result<(), MeshError> {
    match (0..3).find(|&k| !v[k].is_finite()) {
        None => Ok(()),
        Some(axis) => Err(MeshError::at(
            file,
            at,
            Fault::NonFinite {
                vertex,
                what,
                axis,
                value: raw[axis],
            },
        )),
    }
}

fn check_finite(values: &[[f32; 3]], what: Attribute) -> Result<(), Fault> {
    for (v, p) in values.iter().enumerate() {
        if let Some(axis) = (0..3).find(|&k| !p[k].is_finite()) {
            return Err(Fault::NonFinite {
                vertex: v,
                what,
                axis,
                value: p[axis] as f64,
            });
        }
    }
    Ok(())
}

/// Load a mesh: `builtin:NAME` for a procedural mesh, else a `.ply` or `.obj` file (extension
/// case-insensitive). The result has been validated.
pub fn load_mesh(spec: &str) -> Result<Mesh, MeshError> {
    if let Some(name) = spec.strip_prefix("builtin:") {
        return super::procedural::builtin(name).ok_or_else(|| MeshError::UnknownBuiltin {
            name: name.to_string(),
        });
    }
    let path = Path::new(spec);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    let parse = match ext.as_deref() {
        Some("ply") => super::format::ply::parse,
        Some("obj") => super::format::obj::parse,
        Some("npz") => super::format::npz_mesh::parse,
        _ => {
            return Err(MeshError::UnknownExtension {
                file: spec.to_string(),
            })
        }
    };
    let bytes =
        crate::io::input::read_input(path, crate::io::input::MAX_MESH_BYTES).map_err(|e| {
            MeshError::Io {
                file: spec.to_string(),
                message: e.to_string(),
            }
        })?;
    parse(spec, &bytes)
}

/// The file-name part of a path, for `Mesh::name`.
pub(crate) fn file_name(file: &str) -> String {
    Path::new(file)
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| file.to_string())
}

// ---------------------------------------------------------------------------------------------
// Errors

/// Where in a file a fault is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum At {
    /// 1-based line of a text file or of a PLY header.
    Line(usize),
    /// Byte offset (from the start of the file) of the binary PLY record at fault.
    Byte(u64),
    /// The mesh as a whole (validation after loading, or a fault with no single place).
    Whole,
}

/// Which per-vertex attribute a `NonFinite` fault is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Attribute {
    Position,
    Normal,
}

/// What is wrong. Face and vertex numbers count from 0 in file order (OBJ: the n-th `f`/`v`
/// statement), matching primitive ids.
#[derive(Debug, Clone, PartialEq)]
pub enum Fault {
    /// A malformed or unsupported header (not `ply`, unknown keyword or type, no `end_header`).
    BadHeader(String),
    /// `format` is not ascii / binary_little_endian / binary_big_endian 1.0.
    UnknownFormat(String),
    /// A required element (`vertex`, `face`) is absent.
    MissingElement(&'static str),
    /// A required property is absent or has the wrong kind (e.g. `x` as a list).
    MissingProperty {
        element: &'static str,
        property: &'static str,
    },
    /// The header declares more elements than the file has bytes to hold (checked before
    /// anything is allocated).
    CountTooLarge {
        element: String,
        count: u64,
        bytes: u64,
    },
    /// More vertices than u32 indices can address.
    TooManyVertices { count: u64 },
    /// The body ends inside (or before) element `index` of `count`.
    Truncated {
        element: String,
        index: u64,
        count: u64,
    },
    /// A malformed value or statement.
    Syntax(String),
    /// A face refers to a vertex that does not exist (`index` as written in the file).
    IndexOutOfRange {
        face: usize,
        index: i64,
        vertices: usize,
    },
    /// An OBJ face's negative (relative) `index` reaches back past the first vertex.
    RelativeIndexOutOfRange {
        face: usize,
        index: i64,
        preceding: usize,
    },
    /// An OBJ face refers to a normal that does not exist.
    NormalIndexOutOfRange {
        face: usize,
        index: i64,
        normals: usize,
    },
    /// OBJ index 0 (OBJ counts from 1).
    ZeroIndex { face: usize },
    /// A face with fewer than three corners.
    FaceTooSmall { face: usize, corners: usize },
    /// A coordinate that is NaN, infinite, or outside the f32 range.
    NonFinite {
        vertex: usize,
        what: Attribute,
        axis: usize,
        value: f64,
    },
    /// The file has no triangles at all.
    NoTriangles,
    /// Validation: a triangle index is out of range.
    TriangleIndex {
        triangle: usize,
        index: u32,
        vertices: usize,
    },
    /// Validation: `normals` and `positions` differ in length.
    NormalCount { normals: usize, vertices: usize },
    /// Validation: per-corner texture coordinates not one triple per triangle.
    UvCount { uvs: usize, triangles: usize },
}

impl fmt::Display for Fault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Fault::BadHeader(m) => write!(f, "bad header: {m}"),
            Fault::UnknownFormat(m) => write!(
                f,
                "unknown format `{m}` (expected ascii, binary_little_endian or binary_big_endian 1.0)"
            ),
            Fault::MissingElement(e) => write!(f, "the file has no `{e}` element"),
            Fault::MissingProperty { element, property } => {
                write!(f, "element `{element}` has no scalar property `{property}`")
            }
            Fault::CountTooLarge {
                element,
                count,
                bytes,
            } => write!(
                f,
                "the header declares {count} `{element}` elements but the body has only {bytes} bytes"
            ),
            Fault::TooManyVertices { count } => write!(
                f,
                "{count} vertices is more than 32-bit indices can address"
            ),
            Fault::Truncated {
                element,
                index,
                count,
            } => write!(f, "the file ends inside {element} {index} (of {count})"),
            Fault::Syntax(m) => f.write_str(m),
            Fault::RelativeIndexOutOfRange {
                face,
                index,
                preceding,
            } => write!(
                f,
                "face {face} has relative vertex index {index} but only {preceding} vertices precede it"
            ),
            Fault::IndexOutOfRange {
                face,
                index,
                vertices,
            } => write!(
                f,
                "face {face} has vertex index {index} but the file has {vertices} vertices"
            ),
            Fault::NormalIndexOutOfRange {
                face,
                index,
                normals,
            } => write!(
                f,
                "face {face} has normal index {index} but the file has {normals} normals at that point"
            ),
            Fault::ZeroIndex { face } => {
                write!(f, "face {face} has index 0 (OBJ indices start at 1)")
            }
            Fault::FaceTooSmall { face, corners } => {
                write!(f, "face {face} has {corners} corners (need at least 3)")
            }
            Fault::NonFinite {
                vertex,
                what,
                axis,
                value,
            } => {
                let (kind, axes) = match what {
                    Attribute::Position => ("coordinate", ["x", "y", "z"]),
                    Attribute::Normal => ("normal", ["nx", "ny", "nz"]),
                };
                let axis = axes.get(*axis).copied().unwrap_or("?");
                // Short form for huge values (Display of 1e39_f64 spells out 40 digits).
                let value = if value.is_finite() && value.abs() >= 1e16 {
                    format!("{value:e}")
                } else {
                    format!("{value}")
                };
                write!(
                    f,
                    "vertex {vertex} has {kind} {axis} = {value}, which is not a finite f32"
                )
            }
            Fault::NoTriangles => f.write_str("the file has no triangles"),
            Fault::TriangleIndex {
                triangle,
                index,
                vertices,
            } => write!(
                f,
                "triangle {triangle} has vertex index {index} but the mesh has {vertices} vertices"
            ),
            Fault::NormalCount { normals, vertices } => {
                write!(f, "{normals} normals for {vertices} vertices")
            }
            Fault::UvCount { uvs, triangles } => {
                write!(f, "{uvs} texture-coordinate triples for {triangles} triangles")
            }
        }
    }
}

/// A mesh input error. Displays as one line: `file: line 12: fault`, `file: byte 345: fault`
/// or `file: fault`.
#[derive(Debug, Clone, PartialEq)]
pub enum MeshError {
    /// The file could not be read.
    Io { file: String, message: String },
    /// The extension is neither `.ply` nor `.obj`.
    UnknownExtension { file: String },
    /// `builtin:NAME` with an unknown NAME.
    UnknownBuiltin { name: String },
    /// A fault in the content, with its place.
    Fault { file: String, at: At, fault: Fault },
}

impl MeshError {
    pub(crate) fn at(file: &str, at: At, fault: Fault) -> Self {
        MeshError::Fault {
            file: file.to_string(),
            at,
            fault,
        }
    }

    /// The content fault, if this is one (for callers and tests that branch on the kind).
    pub fn fault(&self) -> Option<&Fault> {
        match self {
            MeshError::Fault { fault, .. } => Some(fault),
            _ => None,
        }
    }
}

impl fmt::Display for MeshError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            MeshError::Io { file, message } => write!(f, "{file}: cannot read: {message}"),
            MeshError::UnknownExtension { file } => write!(
                f,
                "{file}: unknown mesh format (expected a .ply, .obj or mesh .npz file, or builtin:NAME)"
            ),
            MeshError::UnknownBuiltin { name } => write!(
                f,
                "builtin:{name}: no such built-in mesh (available: {})",
                super::procedural::builtin_names()
                    .iter()
                    .map(|n| format!("builtin:{n}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            MeshError::Fault { file, at, fault } => match at {
                At::Line(l) => write!(f, "{file}: line {l}: {fault}"),
                At::Byte(b) => write!(f, "{file}: byte {b}: {fault}"),
                At::Whole => write!(f, "{file}: {fault}"),
            },
        }
    }
}

impl std::error::Error for MeshError {}

impl From<MeshError> for crate::Error {
    fn from(e: MeshError) -> Self {
        crate::Error::new(e.to_string())
    }
}

// ---------------------------------------------------------------------------------------------
// Exact zero-area test

/// True iff the triangle (a, b, c) has exactly zero area: all three components of
/// `cross(b - a, c - a)` are zero (each is a 2×2 determinant of coordinate differences, i.e.
/// an orient2d of the triangle projected on a coordinate plane).
pub fn triangle_area_is_zero(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> bool {
    // cross_k = e1[u]·e2[v] − e1[v]·e2[u] with (u, v) = (k+1, k+2) mod 3.
    (0..3).all(|k| {
        let (u, v) = ((k + 1) % 3, (k + 2) % 3);
        det2_is_zero([b[u], a[u]], [c[v], a[v]], [b[v], a[v]], [c[u], a[u]])
    })
}

/// Is (p1 − p0)(q1 − q0) − (r1 − r0)(s1 − s0) exactly zero, for f32 inputs?
///
/// Filter: with u = 2^-53, each difference is computed with relative error ≤ u and each
/// product with ≤ γ3 = 3u/(1−3u) relative to the exact product, so with S = |P| + |Q| of the
/// computed products the exact determinant differs from P − Q by at most γ3/(1−γ3)·S, and
/// fl(P − Q) by at most another factor (1 + u). If |fl(P − Q)| > 4u·fl(S) (4u(1−u)S ≥
/// 3.0001u·S, above that bound), the exact value cannot be zero. No underflow or overflow is
/// possible: products of f32 differences lie in [2^-298, 2^257]. Otherwise decide exactly.
fn det2_is_zero(p: [f32; 2], q: [f32; 2], r: [f32; 2], s: [f32; 2]) -> bool {
    let d = |x: [f32; 2]| x[0] as f64 - x[1] as f64;
    let big_p = d(p) * d(q);
    let big_q = d(r) * d(s);
    let det = big_p - big_q;
    let bound = 4.0 * (f64::EPSILON / 2.0) * (big_p.abs() + big_q.abs());
    if det.abs() > bound {
        return false;
    }
    if bound == 0.0 {
        // Both products are exactly zero (a zero difference makes its product exactly 0, and a
        // nonzero product of f32 differences is ≥ 2^-298, never rounded to 0).
        return true;
    }
    exact_det2_is_zero(p, q, r, s)
}

/// Error-free sum: a + b = s + e exactly (Knuth's TwoSum; round-to-nearest).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bv = s - a;
    let av = s - bv;
    (s, (a - av) + (b - bv))
}

/// Error-free product: a·b = p + e exactly, with a correctly rounded FMA (exact while the
/// error term does not underflow; see `Mesh::is_degenerate`).
fn two_product(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

fn exact_det2_is_zero(p: [f32; 2], q: [f32; 2], r: [f32; 2], s: [f32; 2]) -> bool {
    let diff = |x: [f32; 2]| two_sum(x[0] as f64, -(x[1] as f64));
    let (ph, pl) = diff(p);
    let (qh, ql) = diff(q);
    let (rh, rl) = diff(r);
    let (sh, sl) = diff(s);
    let mut terms = [0.0f64; 16];
    let mut n = 0;
    for (sign, (a, b)) in [(1.0, ((ph, pl), (qh, ql))), (-1.0, ((rh, rl), (sh, sl)))] {
        for x in [a.0, a.1] {
            for y in [b.0, b.1] {
                let (hi, lo) = two_product(x, y);
                terms[n] = sign * hi;
                terms[n + 1] = sign * lo;
                n += 2;
            }
        }
    }
    // Grow-Expansion (Shewchuk's Theorem 10): adding one double at a time to a nonoverlapping
    // expansion keeps it nonoverlapping, and such an expansion is zero iff every component is.
    let mut e = [0.0f64; 16];
    for (m, &b) in terms.iter().enumerate() {
        let mut acc = b;
        for c in e.iter_mut().take(m) {
            let (sum, err) = two_sum(acc, *c);
            *c = err;
            acc = sum;
        }
        e[m] = acc;
    }
    e.iter().all(|&c| c == 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    struct SplitMix(u64);
    impl SplitMix {
        fn next(&mut self) -> u64 {
            crate::kernels::rng::splitmix64(&mut self.0)
        }
        /// A multiple of 2^-20 with `bits` significant bits (below 2^(bits-21) in size), rounded
        /// to f32 (which keeps it on the 2^-20 grid).
        fn coord(&mut self, bits: u32) -> f32 {
            let m = (self.next() >> (64 - bits)) as i64 - (1i64 << (bits - 1));
            (m as f64 * 2f64.powi(-20)) as f32
        }
    }

    /// Reference: every coordinate here is an integer multiple of 2^-40 below 2^10 in size (f32
    /// values in that range with ulp ≥ 2^-40), so scaled by 2^40 the cross product is an exact
    /// i128 computation (|diff| < 2^51, products < 2^102).
    fn reference_zero(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> bool {
        let int = |x: f32| {
            let s = x as f64 * 2f64.powi(40);
            assert_eq!(s.fract(), 0.0, "test input off the 2^-40 grid");
            s as i128
        };
        let (a, b, c) = (a.map(int), b.map(int), c.map(int));
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        (0..3).all(|k| {
            let (u, v) = ((k + 1) % 3, (k + 2) % 3);
            e1[u] * e2[v] - e1[v] * e2[u] == 0
        })
    }

    #[test]
    fn exact_zero_area_matches_integer_reference() {
        let mut rng = SplitMix(0x5EED_0001);
        let (mut zero, mut exact_path) = (0usize, 0usize);
        for i in 0..200_000 {
            // Mix of: random triangles (30-bit coordinates), small-grid triangles (4 bits: often
            // collinear by chance), and exactly collinear ones (16-bit coordinates, so
            // c = a + k(b − a) is exact in f32), half of them nudged off the line by one
            // grid step (still exact in f32).
            let bits = [30, 4, 16][i % 3];
            let a = [(); 3].map(|_| rng.coord(bits));
            let b = [(); 3].map(|_| rng.coord(bits));
            let mut c = [(); 3].map(|_| rng.coord(bits));
            if i % 3 == 2 {
                let k = (rng.next() % 5) as f32 - 2.0;
                c = [0, 1, 2].map(|j| a[j] + k * (b[j] - a[j]));
                if rng.next() & 1 == 0 {
                    let j = (rng.next() % 3) as usize;
                    c[j] += 2f32.powi(-20);
                }
            }
            let got = triangle_area_is_zero(a, b, c);
            assert_eq!(got, reference_zero(a, b, c), "{a:?} {b:?} {c:?}");
            zero += got as usize;
            let (u, v) = (1, 2);
            let e = |x: [f32; 3], y: [f32; 3], k: usize| x[k] as f64 - y[k] as f64;
            let pp = e(b, a, u) * e(c, a, v);
            let qq = e(b, a, v) * e(c, a, u);
            exact_path += ((pp - qq).abs() <= 4.0 * f64::EPSILON / 2.0 * (pp.abs() + qq.abs())
                && pp != 0.0) as usize;
        }
        println!(
            "zero-area: {zero} of 200000; x-component cases sent to the exact path: {exact_path}"
        );
        assert!(zero > 30_000, "too few collinear cases exercised: {zero}");
        assert!(
            exact_path > 10_000,
            "exact path barely exercised: {exact_path}"
        );
    }

    #[test]
    fn exact_zero_area_beats_naive_f64() {
        // (2^-100, 0), (1, 1), (2, 2): naive f64 rounds 1 − 2^-100 to 1 and calls it collinear;
        // the exact determinant is −2^-100.
        let t = 2f32.powi(-100);
        let (a, b, c) = ([t, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 2.0, 0.0]);
        let naive = (b[0] as f64 - a[0] as f64) * (c[1] as f64 - a[1] as f64)
            - (b[1] as f64 - a[1] as f64) * (c[0] as f64 - a[0] as f64);
        assert_eq!(naive, 0.0);
        assert!(!triangle_area_is_zero(a, b, c));
        // Exactly collinear across a huge exponent range: on the line y = x.
        let big = 2f32.powi(100);
        assert!(triangle_area_is_zero(
            [t, t, 5.0],
            [1.0, 1.0, 5.0],
            [big, big, 5.0]
        ));
        // Extreme magnitudes: no overflow or underflow in the exact path.
        let (m, s) = (f32::MAX, f32::from_bits(1));
        assert!(!triangle_area_is_zero(
            [-m, -m, 0.0],
            [m, s, 0.0],
            [s, m, 0.0]
        ));
        assert!(triangle_area_is_zero(
            [-m, -m, 0.0],
            [m, m, 0.0],
            [s, s, 0.0]
        ));
        assert!(!triangle_area_is_zero(
            [0.0; 3],
            [s, 0.0, 0.0],
            [0.0, s, 0.0]
        ));
        assert!(triangle_area_is_zero([0.0; 3], [s, s, s], [-s, -s, -s]));
        // Coincident points.
        assert!(triangle_area_is_zero([1.5; 3], [1.5; 3], [0.0, 2.0, 3.0]));
    }

    #[test]
    fn stats_bounds_validate() {
        let mut m = Mesh::new(
            "t",
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [2.0, 0.0, 0.0],
            ],
            None,
            vec![[0, 1, 2], [0, 1, 1], [0, 1, 3], [2, 1, 0]],
        );
        let s = m.stats();
        assert_eq!((s.vertices, s.triangles, s.degenerate), (4, 4, 2));
        assert_eq!(m.bounds(), ([0.0; 3], [2.0, 1.0, 0.0]));
        assert!(m.validate().is_ok());
        assert_eq!(
            Mesh::default().bounds(),
            ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3])
        );
        m.triangles.push([0, 4, 1]);
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "t: triangle 4 has vertex index 4 but the mesh has 4 vertices"
        );
        m.triangles.pop();
        m.positions[3][1] = f32::NAN;
        assert_eq!(
            m.validate().unwrap_err().to_string(),
            "t: vertex 3 has coordinate y = NaN, which is not a finite f32"
        );
        m.positions[3][1] = 0.0;
        m.normals = Some(vec![[0.0, 0.0, 1.0]; 3]);
        assert!(m.validate().is_err());
        m.normals = Some(vec![[0.0, 0.0, f32::INFINITY]; 4]);
        assert!(m
            .validate()
            .unwrap_err()
            .to_string()
            .contains("normal nz = inf"));
    }
}
