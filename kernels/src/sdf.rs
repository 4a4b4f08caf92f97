//! Signed-distance shapes and sphere tracing (Hart 1996, "Sphere tracing: a geometric method
//! for the antialiased ray tracing of implicit surfaces").
//!
//! A shape is a postfix program of [`SdfNode`]s: primitives push (distance, material id) on a
//! fixed stack of [`MAX_STACK`] entries, combinations pop two (or one) and push the result. No
//! allocation: the program, the glyph segments and the arcs are slices the caller owns.
//!
//! Step rule: every primitive and combination here is a *distance bound* with Lipschitz
//! constant L ≤ 1 (exact Euclidean distances for sphere, box, rounded box, capsule, torus,
//! plane; the slab box and the p-norm extrusion underestimate it; union and intersection of
//! bounds are bounds; difference max(a, −b) is one; the quadratic smooth union has gradient
//! h∇a + (1−h)∇b with h ∈ [0, 1], so |∇| ≤ 1; a similarity map with scale s multiplies the local
//! distance by s). So a step t += d(p) can never cross the surface, and the march is the
//! unrelaxed one (`step_scale` = 1 in [`MarchParams`]; an over-relaxed step is not offered: it
//! was not measured safe on thin features).
//!
//! A lane hits when d(p) < `hit_eps`, misses when t ≥ tmax; after `max_steps` evaluations
//! without either, [`Exhaust`] decides (Kensler's card calls it a hit, the ordinary rule is a
//! miss). Each lane marches its own ray; the active mask shrinks as lanes finish, and the loop
//! ends when it is empty.
//!
//! Materials: each primitive carries a material id; a union keeps the id of the nearer operand
//! (`b` replaces `a` only if strictly nearer, the card's rule), an intersection / difference the
//! id of the operand that decides the value.

use crate::lanes::{RayLanes, V3};
use crate::simd::{bits, mask_u, Vb, Vf, Vu};

/// Deepest operand stack a program may need (checked by [`validate`]).
pub const MAX_STACK: usize = 8;

/// World → local similarity map of a primitive: `local = linear · (world − origin)` with
/// `linear` = R / s (R a rotation), then each axis with `repeat[i] > 0` is folded
/// `x ↦ fmod(|x|, repeat[i])` (mirror-repeat, as the card's ceiling planks). World distance =
/// `scale` · local distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    pub origin: [f32; 3],
    /// Row-major.
    pub linear: [[f32; 3]; 3],
    pub scale: f32,
    pub repeat: [f32; 3],
}

impl Domain {
    pub const IDENTITY: Domain = Domain {
        origin: [0.0; 3],
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        scale: 1.0,
        repeat: [0.0; 3],
    };

    /// Whether the map is the identity (then `point` is skipped).
    pub fn is_identity(&self) -> bool {
        *self == Self::IDENTITY
    }

    #[inline(always)]
    fn point(&self, p: &V3) -> V3 {
        if self.is_identity() {
            return *p;
        }
        let q = *p - V3::splat(self.origin);
        let r = |i: usize| {
            let a = self.linear[i];
            q.x * Vf::splat(a[0]) + q.y * Vf::splat(a[1]) + q.z * Vf::splat(a[2])
        };
        let mut l = [r(0), r(1), r(2)];
        for (c, &per) in l.iter_mut().zip(&self.repeat) {
            if per > 0.0 {
                *c = fmod_pos(c.abs(), per);
            }
        }
        V3::new(l[0], l[1], l[2])
    }
}

/// `x mod m` for x ≥ 0, m > 0, as C's fmodf: x − m·trunc(x/m), corrected into [0, m).
#[inline(always)]
fn fmod_pos(x: Vf, m: f32) -> Vf {
    let mv = Vf::splat(m);
    let r = x - (x / mv).trunc() * mv;
    let r = r.simd_lt(Vf::splat(0.0)).select(r + mv, r);
    r.simd_ge(mv).select(r - mv, r)
}

/// A 2-D half-circle of a glyph: centre, radius, and which side of the centre's vertical the
/// arc lies on (`side` = +1: x > cx, the card's P and R bowls; −1: x < cx). Its ends are
/// (cx, cy ± r).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Arc {
    pub center: [f32; 2],
    pub radius: f32,
    pub side: f32,
}

/// One instruction of a shape program.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SdfOp {
    /// |p| − r.
    Sphere { radius: f32 },
    /// Axis-aligned box of half extents `half` centred at 0 (exact distance).
    Box { half: [f32; 3] },
    /// max over axes of the slab distances to [lo, hi]: exact inside, a bound outside (the
    /// card's `B`, and cheaper than `Box`).
    SlabBox { lo: [f32; 3], hi: [f32; 3] },
    /// Box of half extents `half` with edges rounded by `radius` (≤ min half extent).
    RoundBox { half: [f32; 3], radius: f32 },
    /// Points within `radius` of the segment a–b.
    Capsule {
        a: [f32; 3],
        b: [f32; 3],
        radius: f32,
    },
    /// Ring of radius `major` around the z axis, tube radius `minor`.
    Torus { major: f32, minor: f32 },
    /// n·p + h (n unit): the solid is n·p + h < 0.
    Plane { normal: [f32; 3], h: f32 },
    /// 2-D segments (`segments[first..first+count]`, each [x0, y0, x1, y1]) and half-circles
    /// (`arcs[arc_first..arc_first+arc_count]`) in the z = 0 plane, extruded as a tube of
    /// rounded-square profile: (d⁸ + z⁸)^(1/8) − radius, d the 2-D distance (Kensler's letters).
    Glyphs {
        first: u32,
        count: u32,
        arc_first: u32,
        arc_count: u32,
        radius: f32,
    },
    /// Pop b, a; push min (b's material if b < a strictly).
    Union,
    /// Pop b, a; push max.
    Intersection,
    /// Pop b, a; push max(a, −b).
    Difference,
    /// Pop b, a; push the quadratic smooth minimum with width k (material of the nearer).
    SmoothUnion { k: f32 },
    /// Pop a; push −a (the outside becomes the solid).
    Complement,
}

/// A program node: the operation, and for primitives their domain map and material id.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SdfNode {
    pub op: SdfOp,
    pub domain: Domain,
    pub material: u32,
}

impl SdfNode {
    pub fn prim(op: SdfOp, material: u32) -> Self {
        Self {
            op,
            domain: Domain::IDENTITY,
            material,
        }
    }
    pub fn combine(op: SdfOp) -> Self {
        Self::prim(op, 0)
    }
    pub fn is_primitive(&self) -> bool {
        !matches!(
            self.op,
            SdfOp::Union
                | SdfOp::Intersection
                | SdfOp::Difference
                | SdfOp::SmoothUnion { .. }
                | SdfOp::Complement
        )
    }
}

/// A shape: its program and the glyph data it refers to.
#[derive(Clone, Copy, Debug)]
pub struct Sdf<'a> {
    pub nodes: &'a [SdfNode],
    pub segments: &'a [[f32; 4]],
    pub arcs: &'a [Arc],
}

/// Why a program is not valid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdfError {
    Empty,
    /// A combination at this node finds too few operands.
    Underflow(usize),
    /// The stack would exceed [`MAX_STACK`] at this node.
    TooDeep(usize),
    /// The program leaves more than one value.
    Unfinished(usize),
    /// A glyph range beyond the segment / arc slices at this node.
    GlyphRange(usize),
    /// A non-finite or out-of-range parameter at this node.
    Parameter(usize),
}

/// Checks that the program evaluates to exactly one value within [`MAX_STACK`], that glyph
/// ranges lie inside the slices and that parameters are finite (radii ≥ 0, scale > 0).
pub fn validate(sdf: &Sdf) -> Result<(), SdfError> {
    if sdf.nodes.is_empty() {
        return Err(SdfError::Empty);
    }
    let mut depth = 0usize;
    for (i, n) in sdf.nodes.iter().enumerate() {
        let fin = |v: &[f32]| v.iter().all(|x| x.is_finite());
        let ok = match n.op {
            SdfOp::Sphere { radius } => radius.is_finite() && radius >= 0.0,
            SdfOp::Box { half } => fin(&half) && half.iter().all(|&h| h >= 0.0),
            SdfOp::SlabBox { lo, hi } => fin(&lo) && fin(&hi) && (0..3).all(|k| lo[k] <= hi[k]),
            SdfOp::RoundBox { half, radius } => {
                fin(&half) && radius >= 0.0 && half.iter().all(|&h| h >= radius)
            }
            SdfOp::Capsule { a, b, radius } => fin(&a) && fin(&b) && radius >= 0.0,
            SdfOp::Torus { major, minor } => major.is_finite() && minor >= 0.0 && major >= 0.0,
            SdfOp::Plane { normal, h } => {
                let l2 = normal.iter().map(|x| x * x).sum::<f32>();
                fin(&normal) && h.is_finite() && (l2 - 1.0).abs() < 1e-4
            }
            SdfOp::Glyphs {
                first,
                count,
                arc_first,
                arc_count,
                radius,
            } => {
                if first as usize + count as usize > sdf.segments.len()
                    || arc_first as usize + arc_count as usize > sdf.arcs.len()
                    || count + arc_count == 0
                {
                    return Err(SdfError::GlyphRange(i));
                }
                radius.is_finite() && radius >= 0.0
            }
            SdfOp::SmoothUnion { k } => k.is_finite() && k > 0.0,
            _ => true,
        };
        let d = &n.domain;
        let dom_ok = fin(&d.origin)
            && d.linear.iter().all(|r| fin(r))
            && d.scale.is_finite()
            && d.scale > 0.0
            && d.repeat.iter().all(|&r| r.is_finite() && r >= 0.0);
        if !ok || !dom_ok {
            return Err(SdfError::Parameter(i));
        }
        match n.op {
            SdfOp::Union | SdfOp::Intersection | SdfOp::Difference | SdfOp::SmoothUnion { .. } => {
                if depth < 2 {
                    return Err(SdfError::Underflow(i));
                }
                depth -= 1;
            }
            SdfOp::Complement => {
                if depth < 1 {
                    return Err(SdfError::Underflow(i));
                }
            }
            _ => {
                depth += 1;
                if depth > MAX_STACK {
                    return Err(SdfError::TooDeep(i));
                }
            }
        }
    }
    if depth != 1 {
        return Err(SdfError::Unfinished(depth));
    }
    Ok(())
}

#[inline(always)]
fn len3(v: V3) -> Vf {
    (v.x * v.x + v.y * v.y + v.z * v.z).sqrt()
}

/// The glyphs' 2-D distance d at (x, y) (the card's letter function before extrusion).
#[inline(always)]
fn glyph_distance_2d(x: Vf, y: Vf, segs: &[[f32; 4]], arcs: &[Arc]) -> Vf {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let mut best = Vf::splat(f32::INFINITY);
    for s in segs {
        let (ex, ey) = (s[2] - s[0], s[3] - s[1]);
        let ee = ex * ex + ey * ey;
        let (fx, fy) = (x - Vf::splat(s[0]), y - Vf::splat(s[1]));
        let h = if ee > 0.0 {
            ((fx * Vf::splat(ex) + fy * Vf::splat(ey)) * Vf::splat(1.0 / ee))
                .max(zero)
                .min(one)
        } else {
            zero
        };
        let (dx, dy) = (fx - Vf::splat(ex) * h, fy - Vf::splat(ey) * h);
        best = best.min(dx * dx + dy * dy);
    }
    let mut d = best.sqrt();
    for a in arcs {
        let ox = x - Vf::splat(a.center[0]);
        let oy = y - Vf::splat(a.center[1]);
        let on_side = (ox * Vf::splat(a.side)).simd_gt(zero);
        let r = Vf::splat(a.radius);
        let ring = ((ox * ox + oy * oy).sqrt() - r).abs();
        let ey = oy + oy.simd_gt(zero).select(-r, r);
        let ends = (ox * ox + ey * ey).sqrt();
        d = d.min(on_side.select(ring, ends));
    }
    d
}

/// (a⁸ + b⁸)^(1/8) for a, b ≥ 0, scaled by max(a, b) so that it neither overflows nor
/// underflows.
#[inline(always)]
fn norm8(a: Vf, b: Vf) -> Vf {
    let m = a.max(b);
    let safe = m.simd_gt(Vf::splat(0.0));
    let inv = safe.select(Vf::splat(1.0) / m, Vf::splat(0.0));
    let (x, y) = (a * inv, b * inv);
    let (x2, y2) = (x * x, y * y);
    let (x4, y4) = (x2 * x2, y2 * y2);
    let s = x4 * x4 + y4 * y4;
    safe.select(m * s.sqrt().sqrt().sqrt(), Vf::splat(0.0))
}

/// One primitive's local distance at local points `p`.
#[inline(always)]
fn primitive(op: &SdfOp, p: &V3, sdf: &Sdf) -> Vf {
    let zero = Vf::splat(0.0);
    match *op {
        SdfOp::Sphere { radius } => len3(*p) - Vf::splat(radius),
        SdfOp::Box { half } => {
            let q = V3::new(
                p.x.abs() - Vf::splat(half[0]),
                p.y.abs() - Vf::splat(half[1]),
                p.z.abs() - Vf::splat(half[2]),
            );
            let out = len3(V3::new(q.x.max(zero), q.y.max(zero), q.z.max(zero)));
            out + q.x.max(q.y).max(q.z).min(zero)
        }
        SdfOp::SlabBox { lo, hi } => {
            let ax = |c: Vf, l: f32, h: f32| (Vf::splat(l) - c).max(c - Vf::splat(h));
            ax(p.x, lo[0], hi[0])
                .max(ax(p.y, lo[1], hi[1]))
                .max(ax(p.z, lo[2], hi[2]))
        }
        SdfOp::RoundBox { half, radius } => {
            let r = Vf::splat(radius);
            let q = V3::new(
                p.x.abs() - Vf::splat(half[0]) + r,
                p.y.abs() - Vf::splat(half[1]) + r,
                p.z.abs() - Vf::splat(half[2]) + r,
            );
            let out = len3(V3::new(q.x.max(zero), q.y.max(zero), q.z.max(zero)));
            out + q.x.max(q.y).max(q.z).min(zero) - r
        }
        SdfOp::Capsule { a, b, radius } => {
            let pa = *p - V3::splat(a);
            let ba = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let bb = ba[0] * ba[0] + ba[1] * ba[1] + ba[2] * ba[2];
            let bav = V3::splat(ba);
            let h = if bb > 0.0 {
                ((pa.x * bav.x + pa.y * bav.y + pa.z * bav.z) * Vf::splat(1.0 / bb))
                    .max(zero)
                    .min(Vf::splat(1.0))
            } else {
                zero
            };
            len3(pa - bav * h) - Vf::splat(radius)
        }
        SdfOp::Torus { major, minor } => {
            let qx = (p.x * p.x + p.y * p.y).sqrt() - Vf::splat(major);
            (qx * qx + p.z * p.z).sqrt() - Vf::splat(minor)
        }
        SdfOp::Plane { normal, h } => {
            p.x * Vf::splat(normal[0])
                + p.y * Vf::splat(normal[1])
                + p.z * Vf::splat(normal[2])
                + Vf::splat(h)
        }
        SdfOp::Glyphs {
            first,
            count,
            arc_first,
            arc_count,
            radius,
        } => {
            let segs = &sdf.segments[first as usize..(first + count) as usize];
            let arcs = &sdf.arcs[arc_first as usize..(arc_first + arc_count) as usize];
            let d = glyph_distance_2d(p.x, p.y, segs, arcs);
            norm8(d, p.z.abs()) - Vf::splat(radius)
        }
        _ => zero,
    }
}

/// The distance bound and the material id of the nearest part at LANES points. The program
/// must be valid ([`validate`]); an invalid one returns +inf and material 0 where the stack
/// runs out.
#[inline]
pub fn eval(sdf: &Sdf, p: &V3) -> (Vf, Vu) {
    let zero = Vf::splat(0.0);
    let mut d = [zero; MAX_STACK];
    let mut m = [Vu::splat(0); MAX_STACK];
    let mut top = 0usize;
    for n in sdf.nodes {
        match n.op {
            SdfOp::Union | SdfOp::Intersection | SdfOp::Difference | SdfOp::SmoothUnion { .. } => {
                if top < 2 {
                    return (Vf::splat(f32::INFINITY), Vu::splat(0));
                }
                let (a, b) = (d[top - 2], d[top - 1]);
                let (ma, mb) = (m[top - 2], m[top - 1]);
                let (v, take_b) = match n.op {
                    SdfOp::Union => {
                        let tb = b.simd_lt(a);
                        (tb.select(b, a), tb)
                    }
                    SdfOp::Intersection => {
                        let tb = b.simd_gt(a);
                        (tb.select(b, a), tb)
                    }
                    SdfOp::Difference => {
                        let nb = -b;
                        let tb = nb.simd_gt(a);
                        (tb.select(nb, a), tb)
                    }
                    SdfOp::SmoothUnion { k } => {
                        let kv = Vf::splat(k);
                        let h = (Vf::splat(0.5) + Vf::splat(0.5) * (b - a) / kv)
                            .max(zero)
                            .min(Vf::splat(1.0));
                        // mix(b, a, h) − k h (1 − h) (Quilez); in the blend 0 < h < 1 it equals
                        // b − k h², whose gradient h∇a + (1 − h)∇b has length ≤ 1.
                        let v = b + (a - b) * h - kv * h * (Vf::splat(1.0) - h);
                        (v, b.simd_lt(a))
                    }
                    _ => unreachable!(),
                };
                top -= 1;
                d[top - 1] = v;
                m[top - 1] = mask_u(take_b).select(mb, ma);
            }
            SdfOp::Complement => {
                if top < 1 {
                    return (Vf::splat(f32::INFINITY), Vu::splat(0));
                }
                d[top - 1] = -d[top - 1];
            }
            ref op => {
                if top >= MAX_STACK {
                    return (Vf::splat(f32::INFINITY), Vu::splat(0));
                }
                let dom = &n.domain;
                let v = primitive(op, &dom.point(p), sdf);
                d[top] = if dom.scale == 1.0 {
                    v
                } else {
                    v * Vf::splat(dom.scale)
                };
                m[top] = Vu::splat(n.material);
                top += 1;
            }
        }
    }
    if top == 0 {
        return (Vf::splat(f32::INFINITY), Vu::splat(0));
    }
    (d[top - 1], m[top - 1])
}

/// What a lane does after `max_steps` evaluations found neither a hit nor t ≥ tmax.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Exhaust {
    /// A miss (the ordinary rule).
    Miss,
    /// A hit at the current point (Kensler's card: `++noHitCount > 99` returns the hit).
    Hit,
}

/// Sphere-tracing parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MarchParams {
    /// A lane hits where d(p) < `hit_eps`.
    pub hit_eps: f32,
    /// Evaluations with d ≥ hit_eps before `exhaust` decides (the card: 100).
    pub max_steps: u32,
    pub exhaust: Exhaust,
}

impl Default for MarchParams {
    fn default() -> Self {
        Self {
            hit_eps: 1e-4,
            max_steps: 256,
            exhaust: Exhaust::Miss,
        }
    }
}

/// LANES marches: where `mask`, t (≥ the ray's tmin, < tmax) of the hit, the distance `d` found
/// there (for forward-difference normals), the material id; `steps` counts the evaluations
/// each lane made (for statistics).
#[derive(Clone, Copy, Debug)]
pub struct MarchHit {
    pub mask: Vb,
    pub t: Vf,
    pub d: Vf,
    pub material: Vu,
    pub steps: Vu,
}

/// Sphere-trace LANES rays, each from its tmin: t ← t + d(o + t·d) until d < hit_eps (hit),
/// t ≥ tmax (miss) or `max_steps` evaluations (see [`Exhaust`]). The direction need not be
/// unit: steps are divided by |d| so that t stays the ray parameter. Inactive lanes, lanes with
/// a zero, non-finite direction or a NaN distance report no hit (t = +inf). The program must be
/// valid.
#[inline]
pub fn march(sdf: &Sdf, rays: &RayLanes, active: Vb, p: &MarchParams) -> MarchHit {
    let zero = Vf::splat(0.0);
    let inf = Vf::splat(f32::INFINITY);
    let dl = len3(rays.d);
    let inv_len = Vf::splat(1.0) / dl;
    let ok = dl.simd_gt(zero) & dl.simd_lt(inf);
    let mut live = active & ok & rays.tmin.simd_lt(rays.tmax);
    let mut t = live.select(rays.tmin, zero);
    let mut hit = Vf::splat(0.0);
    let mut hit_t = inf;
    let mut hit_d = zero;
    let mut hit_m = Vu::splat(0);
    let mut steps = Vu::splat(0);
    let mut misses = Vu::splat(0);
    let eps = Vf::splat(p.hit_eps);
    let cap = Vu::splat(p.max_steps);
    while bits(live) != 0 {
        let pos = rays.d.mul_add(t, rays.o);
        let (d, m) = eval(sdf, &pos);
        steps += mask_u(live) & Vu::splat(1);
        let close = d.simd_lt(eps);
        // Count only evaluations that did not hit (the card's `++noHitCount` after `||`).
        let not_close = live & !close;
        misses += mask_u(not_close) & Vu::splat(1);
        let exhausted = not_close & mask_f_u(misses.simd_ge(cap));
        let done_hit = live
            & (close
                | if p.exhaust == Exhaust::Hit {
                    exhausted
                } else {
                    zero
                });
        hit |= done_hit;
        hit_t = done_hit.select(t, hit_t);
        hit_d = done_hit.select(d, hit_d);
        hit_m = mask_u(done_hit).select(m, hit_m);
        // A NaN distance ends the lane as a miss (d < eps and d ≥ eps are both false).
        let nan = live & d.simd_ne(d);
        live = live & !done_hit & !exhausted & !nan;
        t = live.select(t + d * inv_len, t);
        live &= t.simd_lt(rays.tmax);
    }
    MarchHit {
        mask: hit,
        t: hit_t,
        d: hit_d,
        material: hit_m,
        steps,
    }
}

#[inline(always)]
fn mask_f_u(m: Vu) -> Vb {
    crate::simd::mask_f(m)
}

/// Forward-difference normal at p (the card's): (d(p + h eᵢ) − d(p))ᵢ normalised, with `d_p`
/// the value at p (from [`MarchHit::d`]). Three evaluations. A zero or non-finite gradient
/// (a point where the field is flat, e.g. a sphere's centre) returns +z, never NaN.
#[inline]
pub fn normal_forward(sdf: &Sdf, p: &V3, d_p: Vf, h: f32) -> V3 {
    let hv = Vf::splat(h);
    let gx = eval(sdf, &V3::new(p.x + hv, p.y, p.z)).0 - d_p;
    let gy = eval(sdf, &V3::new(p.x, p.y + hv, p.z)).0 - d_p;
    let gz = eval(sdf, &V3::new(p.x, p.y, p.z + hv)).0 - d_p;
    normalise_or_z(V3::new(gx, gy, gz))
}

/// Central-difference normal at p: (d(p + h eᵢ) − d(p − h eᵢ))ᵢ normalised (six evaluations;
/// second-order accurate). Flat or non-finite gradients return +z.
#[inline]
pub fn normal_central(sdf: &Sdf, p: &V3, h: f32) -> V3 {
    let hv = Vf::splat(h);
    let e = |q: V3| eval(sdf, &q).0;
    let gx = e(V3::new(p.x + hv, p.y, p.z)) - e(V3::new(p.x - hv, p.y, p.z));
    let gy = e(V3::new(p.x, p.y + hv, p.z)) - e(V3::new(p.x, p.y - hv, p.z));
    let gz = e(V3::new(p.x, p.y, p.z + hv)) - e(V3::new(p.x, p.y, p.z - hv));
    normalise_or_z(V3::new(gx, gy, gz))
}

#[inline(always)]
fn normalise_or_z(g: V3) -> V3 {
    let l2 = g.x * g.x + g.y * g.y + g.z * g.z;
    let ok = l2.simd_gt(Vf::splat(0.0)) & l2.simd_lt(Vf::splat(f32::INFINITY));
    let inv = ok.select(Vf::splat(1.0) / l2.sqrt(), Vf::splat(0.0));
    let z = Vf::splat(0.0);
    V3::select(ok, g * inv, V3::new(z, z, Vf::splat(1.0)))
}

/// A spawn origin for a march leaving the surface at p (|d(p)| < hit_eps) along normal n:
/// p + δ·n with δ ≥ 2·hit_eps. Where the surface is flat on the scale δ the field there is
/// d(p) + δ > hit_eps, so the next march does not stop at once on the surface it leaves; at a
/// concave crease closer than δ it may stop on the other face, which is a real hit. The card
/// uses δ = 0.1 = 10 ε, along the new direction for bounces and along n for its shadow rays.
#[inline]
pub fn spawn_offset(p: &V3, n: &V3, hit_eps: f32, delta: f32) -> V3 {
    let dl = Vf::splat(delta.max(2.0 * hit_eps));
    n.mul_add(dl, *p)
}
