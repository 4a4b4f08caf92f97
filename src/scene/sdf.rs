//! Signed-distance shapes of a scene (issue 18): the program (`luch_kernels::sdf`), its glyph
//! data, its march parameters, and its local bounding box, which puts a bounded SDF in the BVH
//! as a leaf like any analytic shape (an unbounded one, e.g. with a plane or a complement, is
//! kept outside the tree as planes are).

use crate::scene::shape_map::Box3;
use luch_kernels::sdf::{validate, Arc, MarchParams, Sdf, SdfError, SdfNode, SdfOp};

/// An SDF shape in its local space (the shape's `to_world`, a similarity, places it).
#[derive(Clone, Debug, PartialEq)]
pub struct SdfShape {
    pub nodes: Vec<SdfNode>,
    pub segments: Vec<[f32; 4]>,
    pub arcs: Vec<Arc>,
    /// hit ε (local units), max steps, exhaustion rule.
    pub march: MarchParams,
    /// Step of the central-difference normal (local units).
    pub normal_h: f32,
    /// Per part id, the material a hit on that part shades with (`part_materials`); parts
    /// past the end, and every part when empty, shade with the shape's material.
    pub part_materials: Vec<u32>,
}

impl SdfShape {
    pub fn as_sdf(&self) -> Sdf<'_> {
        Sdf {
            nodes: &self.nodes,
            segments: &self.segments,
            arcs: &self.arcs,
        }
    }

    /// The program checked (`luch_kernels::sdf::validate`), as a message naming the node.
    pub fn check(&self) -> Result<(), String> {
        validate(&self.as_sdf()).map_err(|e| match e {
            SdfError::Empty => "sdf: the program is empty".into(),
            SdfError::Underflow(i) => format!("sdf: program[{i}] combines fewer than 2 values"),
            SdfError::TooDeep(i) => format!(
                "sdf: program[{i}] needs more than {} pending values",
                luch_kernels::sdf::MAX_STACK
            ),
            SdfError::Unfinished(n) => {
                format!("sdf: the program leaves {n} values (combine them into one)")
            }
            SdfError::GlyphRange(i) => format!("sdf: program[{i}]: no segments or arcs"),
            SdfError::Parameter(i) => format!("sdf: program[{i}]: a parameter is out of range"),
        })?;
        if !(self.march.hit_eps > 0.0 && self.march.hit_eps.is_finite()) {
            return Err("sdf: hit_eps must be > 0".into());
        }
        if self.march.max_steps == 0 {
            return Err("sdf: max_steps must be >= 1".into());
        }
        Ok(())
    }

    /// A local box containing the solid {d < hit_eps} (None: unbounded), from the program:
    /// primitives' boxes (moved by their centre; a repeated axis is unbounded), union = the
    /// box of both, intersection = the overlap (an unbounded side takes the other's), difference
    /// = the first operand's, smooth union = the union grown by k/4 (the most it subtracts),
    /// complement = unbounded. The result is grown by hit_eps.
    pub fn local_bound(&self) -> Option<Box3> {
        let mut st: Vec<Option<Box3>> = Vec::new();
        for n in &self.nodes {
            let b = match n.op {
                SdfOp::Union
                | SdfOp::SmoothUnion { .. }
                | SdfOp::Intersection
                | SdfOp::Difference => {
                    let b = st.pop()?;
                    let a = st.pop()?;
                    match n.op {
                        SdfOp::Union => union(a, b),
                        SdfOp::SmoothUnion { k } => union(a, b).map(|x| grow(x, k as f64 / 4.0)),
                        SdfOp::Intersection => match (a, b) {
                            (Some(a), Some(b)) => Some((
                                [0, 1, 2].map(|i| a.0[i].max(b.0[i])),
                                [0, 1, 2].map(|i| a.1[i].min(b.1[i])),
                            )),
                            (x, None) | (None, x) => x,
                        },
                        _ => a,
                    }
                }
                SdfOp::Complement => {
                    st.pop()?;
                    None
                }
                ref op => {
                    let b = primitive_box(op, self);
                    let d = &n.domain;
                    if d.repeat.iter().any(|&r| r > 0.0) || !is_translation(d) {
                        None
                    } else {
                        b.map(|(lo, hi)| {
                            let o = d.origin.map(f64::from);
                            let s = d.scale as f64;
                            (
                                [0, 1, 2].map(|i| o[i] + s * lo[i]),
                                [0, 1, 2].map(|i| o[i] + s * hi[i]),
                            )
                        })
                    }
                }
            };
            st.push(b);
        }
        let b = st.pop()??;
        Some(grow(b, self.march.hit_eps as f64))
    }
}

fn is_translation(d: &luch_kernels::sdf::Domain) -> bool {
    let id = luch_kernels::sdf::Domain::IDENTITY;
    d.linear == id.linear && d.scale == 1.0
}

fn grow(b: Box3, e: f64) -> Box3 {
    (b.0.map(|x| x - e), b.1.map(|x| x + e))
}

fn union(a: Option<Box3>, b: Option<Box3>) -> Option<Box3> {
    let (a, b) = (a?, b?);
    Some((
        [0, 1, 2].map(|i| a.0[i].min(b.0[i])),
        [0, 1, 2].map(|i| a.1[i].max(b.1[i])),
    ))
}

fn primitive_box(op: &SdfOp, s: &SdfShape) -> Option<Box3> {
    let f = |v: [f32; 3]| v.map(f64::from);
    let sym = |h: [f64; 3]| Some((h.map(|x| -x), h));
    match *op {
        SdfOp::Sphere { radius } => sym([radius as f64; 3]),
        SdfOp::Box { half } | SdfOp::RoundBox { half, .. } => sym(f(half)),
        SdfOp::SlabBox { lo, hi } => Some((f(lo), f(hi))),
        SdfOp::Capsule { a, b, radius } => {
            let r = radius as f64;
            Some((
                [0, 1, 2].map(|i| (a[i].min(b[i])) as f64 - r),
                [0, 1, 2].map(|i| (a[i].max(b[i])) as f64 + r),
            ))
        }
        SdfOp::Torus { major, minor } => {
            let (r, m) = (major as f64 + minor as f64, minor as f64);
            sym([r, r, m])
        }
        SdfOp::Plane { .. } => None,
        SdfOp::Glyphs {
            first,
            count,
            arc_first,
            arc_count,
            radius,
        } => {
            let r = radius as f64;
            let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
            let mut add = |x: f64, y: f64, e: f64| {
                lo = [lo[0].min(x - e), lo[1].min(y - e)];
                hi = [hi[0].max(x + e), hi[1].max(y + e)];
            };
            for g in s.segments.get(first as usize..(first + count) as usize)? {
                add(g[0] as f64, g[1] as f64, r);
                add(g[2] as f64, g[3] as f64, r);
            }
            for a in s
                .arcs
                .get(arc_first as usize..(arc_first + arc_count) as usize)?
            {
                add(a.center[0] as f64, a.center[1] as f64, a.radius as f64 + r);
            }
            // (d⁸ + z⁸)^(1/8) ≤ r implies d ≤ r and |z| ≤ r.
            Some(([lo[0], lo[1], -r], [hi[0], hi[1], r]))
        }
        _ => None,
    }
}
