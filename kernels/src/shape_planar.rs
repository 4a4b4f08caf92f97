//! Ray / canonical planar shapes in local space: the plane z = 0, the unit disk in it, the box
//! [−1, 1]³ and a polygon in z = 0 given by its 2-D vertices. LANES rays per call, directions
//! of any length (local directions are not renormalised, so t is the world t).
//!
//! # Semantics shared by every kernel here
//! - A hit is a `t` in the OPEN interval `(tmin, tmax)`: a ray starting on a surface with
//!   `tmin = 0` does not hit it at `t = 0`.
//! - A ray with any NaN or infinite origin or direction component misses (checked up front,
//!   so no NaN reaches `t`).
//! - Miss lanes (and inactive lanes) have `mask` false, `t = +inf`, `part = 0`.
//! - A distance beyond `f32::MAX` rounds to ±inf and so is a miss (the f64 twins say so too).
//! - Shapes are closed sets: the disk's rim, the box's faces, edges and corners, and the
//!   polygon's edges under the half-open crossing rule below count as hits.
//!
//! The plane distance `t = −o_z / d_z` is one correctly rounded division, so it is the exact
//! distance to within one ulp: `|t_c − t| ≤ u|t|`, `u = 2^-24`. `d_z = ±0` gives `±inf` (or
//! NaN when `o_z = 0` too), which no open interval accepts: a ray parallel to the plane misses,
//! even when it lies in it.

use crate::lanes::{RayLanes, ShapeHit, V3};
use crate::simd::{mask_f, mask_none, mask_u, Vb, Vf, Vu};
use core::cmp::Ordering;

#[inline(always)]
fn finite3(v: &V3) -> Vb {
    // `abs < inf` is false for NaN and ±inf.
    let inf = Vf::splat(f32::INFINITY);
    v.x.abs().simd_lt(inf) & v.y.abs().simd_lt(inf) & v.z.abs().simd_lt(inf)
}

/// Lanes whose origin and direction are finite (NaN/inf rays miss every shape here).
#[inline(always)]
fn finite_rays(r: &RayLanes) -> Vb {
    finite3(&r.o) & finite3(&r.d)
}

#[inline(always)]
fn miss() -> ShapeHit {
    ShapeHit {
        mask: mask_none(),
        t: Vf::splat(f32::INFINITY),
        part: Vu::splat(0),
    }
}

/// Distance to z = 0 and the lanes where it lies in the open (tmin, tmax).
#[inline(always)]
fn plane_t(r: &RayLanes, active: Vb) -> (Vf, Vb) {
    let t = -r.o.z / r.d.z;
    let m = active & finite_rays(r) & t.simd_gt(r.tmin) & t.simd_lt(r.tmax);
    (t, m)
}

/// Hit point (x, y) in z = 0 at distance t: `fl(t·d + o)` per component (one FMA where the
/// build has it, a multiply and an add otherwise; the error bound covers both:
/// `|x_c − x| ≤ u|t d_x|(1 + u) + u|x|` given `|t_c − t| ≤ u|t|`).
#[inline(always)]
fn plane_point(r: &RayLanes, t: Vf) -> (Vf, Vf) {
    (t.mul_add(r.d.x, r.o.x), t.mul_add(r.d.y, r.o.y))
}

/// Ray / infinite plane z = 0 (front normal +z); part 0.
///
/// Implements the textbook ray–plane distance `t = (p0 − o)·n / (d·n)` (e.g. pbrt-v4 §6.1)
/// with `n = +z`, `p0 = 0`, i.e. `t = −o_z / d_z`; unchanged except that a parallel ray
/// (`d_z = ±0`) is rejected by the open interval test instead of a separate branch.
pub fn plane_hit(r: &RayLanes, active: Vb) -> ShapeHit {
    let (t, m) = plane_t(r, active);
    ShapeHit {
        mask: m,
        t: m.select(t, Vf::splat(f32::INFINITY)),
        part: Vu::splat(0),
    }
}

/// Ray / unit disk z = 0, x² + y² ≤ 1 (closed: the rim is a hit), front normal +z; part 0.
///
/// The plane distance as in [`plane_hit`], then the hit point's squared radius against 1
/// (pbrt-v4 §6.4 disk with inner radius 0, height 0; the φ range test is dropped).
pub fn disk_hit(r: &RayLanes, active: Vb) -> ShapeHit {
    let (t, m0) = plane_t(r, active);
    let (x, y) = plane_point(r, t);
    let r2 = x.mul_add(x, y * y);
    let m = m0 & r2.simd_le(Vf::splat(1.0));
    ShapeHit {
        mask: m,
        t: m.select(t, Vf::splat(f32::INFINITY)),
        part: Vu::splat(0),
    }
}

/// Face numbers of the box: `2·axis` is the −axis face, `2·axis + 1` the +axis face.
pub const FACE_NEG_X: u32 = 0;
pub const FACE_POS_X: u32 = 1;
pub const FACE_NEG_Y: u32 = 2;
pub const FACE_POS_Y: u32 = 3;
pub const FACE_NEG_Z: u32 = 4;
pub const FACE_POS_Z: u32 = 5;

/// One axis of the box slab test: (near, far, near face, far face).
#[inline(always)]
fn box_axis(o: Vf, d: Vf, axis: u32) -> (Vf, Vf, Vu, Vu) {
    let one = Vf::splat(1.0);
    let inf = Vf::splat(f32::INFINITY);
    // Division, not a reciprocal multiply: two roundings per distance instead of three.
    let ta = (-one - o) / d; // the −axis face
    let tb = (one - o) / d; // the +axis face
    let neg = d.simd_lt(Vf::splat(0.0));
    let mut near = neg.select(tb, ta);
    let mut far = neg.select(ta, tb);
    // A parallel axis (d = ±0) puts no constraint on t inside the closed slab |o| ≤ 1 and
    // empties the interval outside it. Set explicitly: the divisions gave ±inf or 0/0 = NaN.
    let par = d.simd_eq(Vf::splat(0.0));
    let inside = o.abs().simd_le(one);
    near = par.select(inside.select(-inf, inf), near);
    far = par.select(inside.select(inf, -inf), far);
    let negu = mask_u(neg);
    let (fm, fp) = (Vu::splat(2 * axis), Vu::splat(2 * axis + 1));
    (near, far, negu.select(fp, fm), negu.select(fm, fp))
}

/// Ray / box [−1, 1]³ (closed), outward face normals; part = face 0 −x, 1 +x, 2 −y, 3 +y,
/// 4 −z, 5 +z. The closest t in (tmin, tmax): the entry when it is in the interval, else the
/// exit (origin inside, or on the boundary heading in: the exit face).
///
/// Kay & Kajiya's slabs ("Ray tracing complex scenes", SIGGRAPH 1986) with the near/far plane
/// per axis chosen by the sign of the direction (Williams et al., JGT 2005), specialised to
/// the fixed box [−1, 1]³, and returning the face that bounds the chosen distance. Changed:
/// distances by division (`(±1 − o)/d`, 2 roundings); parallel axes handled by an explicit
/// rule rather than relying on NaN-ignoring min/max:
/// - `d_a = ±0`, `|o_a| ≤ 1`: the axis imposes nothing (a ray lying in a face plane is inside
///   the closed slab: it may hit the box at an edge, or from inside, at the exit face);
/// - `d_a = ±0`, `|o_a| > 1`: miss.
///
/// Ties (edges, corners) go to the lowest axis among the tied ones. The reference
/// [`crate::reference::shape_planar::box_hit_ref`] follows the same rules in f64.
pub fn box_hit(r: &RayLanes, active: Vb) -> ShapeHit {
    let (nx, fx, nfx, ffx) = box_axis(r.o.x, r.d.x, 0);
    let (ny, fy, nfy, ffy) = box_axis(r.o.y, r.d.y, 1);
    let (nz, fz, nfz, ffz) = box_axis(r.o.z, r.d.z, 2);
    // tnear = max of the nears, tfar = min of the fars (no NaN here: see box_axis), keeping
    // the face that attains it; strict comparisons keep the lower axis on ties.
    let gy = mask_u(ny.simd_gt(nx));
    let mut tn = ny.simd_gt(nx).select(ny, nx);
    let mut fn_ = gy.select(nfy, nfx);
    let gz = nz.simd_gt(tn);
    tn = gz.select(nz, tn);
    fn_ = mask_u(gz).select(nfz, fn_);
    let ly = fy.simd_lt(fx);
    let mut tf = ly.select(fy, fx);
    let mut ff = mask_u(ly).select(ffy, ffx);
    let lz = fz.simd_lt(tf);
    tf = lz.select(fz, tf);
    ff = mask_u(lz).select(ffz, ff);
    let use_near = tn.simd_gt(r.tmin);
    let t = use_near.select(tn, tf);
    let face = mask_u(use_near).select(fn_, ff);
    let m = active & finite_rays(r) & tn.simd_le(tf) & t.simd_gt(r.tmin) & t.simd_lt(r.tmax);
    ShapeHit {
        mask: m,
        t: m.select(t, Vf::splat(f32::INFINITY)),
        part: mask_u(m).select(face, Vu::splat(0)),
    }
}

/// Unnormalised (here: unit) outward local normal of box face `part` (0 −x, 1 +x, 2 −y, 3 +y,
/// 4 −z, 5 +z): the gradient of F = max(|x|, |y|, |z|) − 1 on that face. Parts above 5 give 0.
pub fn box_normal(part: Vu) -> V3 {
    let axis: Vu = part >> 1u32;
    let plus = mask_f((part & Vu::splat(1)).simd_eq(Vu::splat(1)));
    let sign = plus.select(Vf::splat(1.0), Vf::splat(-1.0));
    let zero = Vf::splat(0.0);
    let on = |a: u32| mask_f(axis.simd_eq(Vu::splat(a))).select(sign, zero);
    V3::new(on(0), on(1), on(2))
}

/// Ray / polygon in z = 0 with vertices `(xs[k], ys[k])`, `k = 0..n` (n ≥ 3; `xs` and `ys`
/// the same length), simple or not, concave or not, under the even-odd rule; front normal +z;
/// part 0. Fewer than 3 vertices: miss.
///
/// The plane distance as in [`plane_hit`], then the crossing-number test of the hit point
/// (Haines, "Point in Polygon Strategies", Graphics Gems IV, 1994: cast a ray towards +x and
/// count edge crossings). Changed to make it exactly consistent between polygons that share
/// an edge (a tessellated plane):
/// - each edge is first put in a canonical upward order (a = the lower-y end, b = the upper),
///   so the two polygons sharing an edge evaluate bit-identical arithmetic whatever their
///   winding;
/// - half-open rule: the edge spans `y_a ≤ p_y < y_b` (an upward edge includes its start and
///   excludes its end; horizontal edges never cross), and it is crossed when p is strictly
///   left of the upward edge: `(x_b − x_a)(p_y − y_a) − (y_b − y_a)(p_x − x_a) > 0`. A point
///   exactly on an edge is treated as just right of it, so a point on a shared edge lies in
///   exactly one of the two polygons;
/// - the side test uses two separate roundings (no FMA), so monotone rounding can turn a
///   nonzero exact sign into 0 but never into the opposite sign when the differences are
///   exact, and a point exactly at a vertex gets the exact answer (`fl(A·B) − fl(B·A) = 0`).
///
/// Cost: one loop over the n edges, each edge handled for all LANES rays at once (2 compares,
/// 2 subtracts, 2 multiplies, 1 subtract, 1 compare, and/xor: ~10 lane ops), plus a few
/// scalar ops per edge for the canonical order; so ~10·n lane ops per LANES rays. The loop is
/// skipped when no lane's plane distance is in its interval.
pub fn polygon_hit(r: &RayLanes, xs: &[f32], ys: &[f32], active: Vb) -> ShapeHit {
    debug_assert_eq!(
        xs.len(),
        ys.len(),
        "polygon_hit: xs and ys differ in length"
    );
    let n = xs.len().min(ys.len());
    let (t, m0) = plane_t(r, active);
    if n < 3 || m0.to_bitmask() == 0 {
        return miss();
    }
    let (px, py) = plane_point(r, t);
    let mut inside = mask_none();
    let mut j = n - 1;
    for i in 0..n {
        let (mut xa, mut ya, mut xb, mut yb) = (xs[j], ys[j], xs[i], ys[i]);
        j = i;
        if ya > yb {
            core::mem::swap(&mut xa, &mut xb);
            core::mem::swap(&mut ya, &mut yb);
        }
        // Horizontal edges never cross (and an edge with a NaN end fails `ya < yb`).
        if ya.partial_cmp(&yb) != Some(Ordering::Less) {
            continue;
        }
        let (vya, vyb) = (Vf::splat(ya), Vf::splat(yb));
        let spans = py.simd_ge(vya) & py.simd_lt(vyb);
        let f = Vf::splat(xb - xa) * (py - vya) - Vf::splat(yb - ya) * (px - Vf::splat(xa));
        inside ^= spans & f.simd_gt(Vf::splat(0.0));
    }
    let m = m0 & inside;
    ShapeHit {
        mask: m,
        t: m.select(t, Vf::splat(f32::INFINITY)),
        part: Vu::splat(0),
    }
}

/// Newell's method (Sutherland, Sproull & Schumacker, "A characterization of ten hidden-surface
/// algorithms", Computing Surveys 1974; also Tampieri, "Newell's method for computing the plane
/// equation of a polygon", Graphics Gems III): the unnormalised normal of a planar 3-D polygon
/// with vertices `v[0..n]`, in f64, pointing to the side from which the vertices run
/// counter-clockwise; its length is twice the polygon's area.
///
/// `N_x = Σ (y_i − y_j)(z_i + z_j)`, `N_y = Σ (z_i − z_j)(x_i + x_j)`,
/// `N_z = Σ (x_i − x_j)(y_i + y_j)`, `j = i + 1 mod n` (each term pairs vertex i with the
/// NEXT vertex, and the difference is i minus next, which gives +z for a counter-clockwise
/// polygon in the xy plane). Changed: the vertices are taken relative to their centroid
/// first (the formula is translation invariant), so a small polygon far from the origin does
/// not lose its normal to cancellation. Fewer than 3 vertices: the zero vector.
pub fn newell_normal(v: &[[f64; 3]]) -> [f64; 3] {
    let n = v.len();
    if n < 3 {
        return [0.0; 3];
    }
    let mut c = [0.0f64; 3];
    for p in v {
        for k in 0..3 {
            c[k] += p[k];
        }
    }
    let c = c.map(|s| s / n as f64);
    let mut nrm = [0.0f64; 3];
    for i in 0..n {
        let a = v[i];
        let b = v[(i + 1) % n];
        let (ax, ay, az) = (a[0] - c[0], a[1] - c[1], a[2] - c[2]);
        let (bx, by, bz) = (b[0] - c[0], b[1] - c[1], b[2] - c[2]);
        nrm[0] += (ay - by) * (az + bz);
        nrm[1] += (az - bz) * (ax + bx);
        nrm[2] += (ax - bx) * (ay + by);
    }
    nrm
}

/// Even-odd (crossing-number) test of the point (px, py) against the polygon with vertices
/// `(xs[k], ys[k])`, in f64, with exactly the rule of [`polygon_hit`]: canonical upward edges,
/// `y_a ≤ p_y < y_b`, crossed when p is strictly left of the edge. Used by the reference and
/// usable by scene code (scalar).
pub fn point_in_polygon(px: f64, py: f64, xs: &[f64], ys: &[f64]) -> bool {
    let n = xs.len().min(ys.len());
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (mut xa, mut ya, mut xb, mut yb) = (xs[j], ys[j], xs[i], ys[i]);
        j = i;
        if ya > yb {
            core::mem::swap(&mut xa, &mut xb);
            core::mem::swap(&mut ya, &mut yb);
        }
        // Not `ya < yb`: also skips edges with a NaN end, as the kernel does.
        if ya.partial_cmp(&yb) != Some(Ordering::Less) {
            continue;
        }
        if py >= ya && py < yb && (xb - xa) * (py - ya) - (yb - ya) * (px - xa) > 0.0 {
            inside = !inside;
        }
    }
    inside
}
