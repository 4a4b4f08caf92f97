//! Ray/box slab tests: 1 ray × LANES boxes (a wide BVH node), LANES rays × 1 box (a packet),
//! and a plain scalar f32 twin (the benchmark baseline, bit-identical to the lane kernels).
//!
//! The method is Kay & Kajiya's slabs ("Ray tracing complex scenes", SIGGRAPH 1986) with the
//! per-axis near/far plane chosen by the sign of the reciprocal direction (Williams et al., "An
//! efficient and robust ray-box intersection algorithm", JGT 2005), made conservative as in
//! Ize, "Robust BVH Ray Traversal" (JCGT 2(2), 2013): the far distance is widened so rounding
//! never culls a box the exact ray hits.
//!
//! # Semantics (what a "hit" is)
//! A box `[bmin, bmax]` is hit when the closed interval of the ray inside it overlaps the closed
//! interval `[tmin, tmax]`. Touching counts (a ray through an edge or corner, a box whose entry
//! is exactly `tmax`).
//! - **Axis-parallel rays** (a direction component `+0.0` or `-0.0`, so `inv_d = ±inf`): the
//!   axis puts no constraint on `t` when `bmin <= o <= bmax` (closed: a ray lying in a face
//!   plane of the box counts as inside the slab, the conservative choice), and rejects the box
//!   otherwise. On the plane, `(b - o) * inv_d = 0 * inf = NaN`; the accumulation below ignores
//!   NaN, and the other plane of the same axis gives `-inf` (near) or `+inf` (far), which is
//!   ignored too. Off the slab both planes give the same infinity, which rejects.
//! - **Empty boxes** (`bmin > bmax` on some axis, e.g. unused child slots filled with
//!   `+inf`/`-inf`, or any NaN bound) never hit: checked explicitly, because the widening alone
//!   would accept a box that is empty by a few ulps.
//! - **Flat boxes** (`bmin == bmax` on an axis) are ordinary boxes.
//! - The entry distance returned is `max(tmin, tnear)` for hit lanes and `+inf` elsewhere.
//! - Distances beyond `f32::MAX` saturate to `±inf`. When `tmax >= f32::MAX` and every
//!   non-parallel far distance overflows, the box may be reported hit with entry `+inf` (even
//!   when a parallel axis misses it); likewise at `-inf` when `tmin <= -f32::MAX`. Such
//!   false positives are conservative and cost only traversal work; a box is never culled
//!   because of saturation.
//!
//! # Why the widening is `2^-21` relative plus `2^-126` absolute
//! Each distance `t = (b - o) * inv_d` is three roundings of exact quantities (`1/d`, `b - o`,
//! the product), so `t_c = t (1 + θ)` with `|θ| <= γ(3)`, `γ(n) = n u / (1 - n u)`,
//! `u = 2^-24` (Higham, *Accuracy and Stability of Numerical Algorithms*, Lemma 3.1), as long
//! as `1/d` and the product are normal. For a hit `near <= far` (of any two axes, or against
//! `tmin`/`tmax`) the computed values can cross by at most the factor
//! `(1 + γ(3)) / (1 - γ(3)) = 1 / (1 - 6u)`. Ize multiplies the far distance by `1 + 2γ(3)`;
//! that constant is not an f32 (`1 + 6u` is just below it) and the multiplication rounds once
//! more, so we widen by `8u = 2^-21` (the next f32 step above `2γ(3)`): `(1 + 8u)(1 - u) >=
//! 1 / (1 - 6u)`. The widened far is `fl(tfar · (1 ± 2^-21)) + 2^-126`, the sign chosen so it
//! always grows (`1 - 2^-21` for `tfar < 0`, used when `tmin < 0`: Ize's factor alone would
//! shrink a negative distance), `(1 - 8u)(1 + u) <= 1 - 6u` covering that side. A multiply,
//! not `tfar + |tfar|·2^-21`, keeps `-inf` from turning into NaN; a plain multiply and add
//! (no FMA) keeps the lane kernels and [`slab_scalar`] bit-identical on every build. The
//! absolute `2^-126 = f32::MIN_POSITIVE` covers distances that underflow (an underflowing
//! product errs by up to `2^-150`) and is negligible (rounded away) beyond tiny distances. The
//! widening is applied once, to `min(tmax, far_x, far_y, far_z)` (rounding is monotone, so this
//! equals widening each term), which also covers an entry that is exactly `tmax`.
//!
//! Input domain of the guarantee: direction components are `±0` or have magnitudes in
//! `[2^-126, 2^126]` (so `1/d` is a normal f32), no NaN in rays, `tmin <= tmax`.
//!
//! # min/max and NaN
//! The near/far accumulators start at `tmin`/`tmax` (never NaN) and fold each plane distance
//! in with a NaN-*ignoring* max/min, so a `0 * inf` plane drops out. On x86 that is one
//! instruction: `maxps(a, b)` returns `b` when either operand is NaN, so `x.fast_max(acc)`
//! keeps `acc` when `x` is NaN (wide's `fast_*` map straight to `maxps`/`minps` on SSE, AVX and
//! AVX-512). `wide`'s NaN-aware `.max` costs a compare and a blend more; it is used on other
//! architectures, where `fast_*` propagates NaN. The scalar twin spells out the same `a > b ?
//! a : b` so results match bit for bit, signed zeros included.

use crate::lanes::{Ray1, RayLanes, V3};
use crate::simd::{mask_none, Vb, Vf};

/// Relative widening of the far distance: `8u = 2^-21`, 2·γ(3) rounded up to the f32 grid
/// plus room for its own rounding (see the module docs).
pub const FAR_WIDEN_REL: f32 = 4.0 * f32::EPSILON;
/// Absolute widening of the far distance: covers distances that underflow.
pub const FAR_WIDEN_ABS: f32 = f32::MIN_POSITIVE;

/// One ray prepared for the slab test, broadcast to every lane: origin and reciprocal
/// direction (exact IEEE 1/d, so d = +0 gives +inf and d = -0 gives -inf), interval.
#[derive(Clone, Copy, Debug)]
pub struct SlabRay1 {
    pub o: V3,
    pub inv_d: V3,
    pub tmin: Vf,
    pub tmax: Vf,
}

impl SlabRay1 {
    #[inline]
    pub fn new(r: &Ray1) -> Self {
        // A true division (not `recip`): the error bound assumes a correctly rounded 1/d.
        Self {
            o: V3::splat(r.o),
            inv_d: V3::splat([1.0 / r.d[0], 1.0 / r.d[1], 1.0 / r.d[2]]),
            tmin: Vf::splat(r.tmin),
            tmax: Vf::splat(r.tmax),
        }
    }
}

/// LANES rays prepared for the slab test (packet).
#[derive(Clone, Copy, Debug)]
pub struct SlabRays {
    pub o: V3,
    pub inv_d: V3,
    pub tmin: Vf,
    pub tmax: Vf,
}

impl SlabRays {
    #[inline]
    pub fn new(r: &RayLanes) -> Self {
        let one = Vf::splat(1.0);
        Self {
            o: r.o,
            inv_d: V3::new(one / r.d.x, one / r.d.y, one / r.d.z),
            tmin: r.tmin,
            tmax: r.tmax,
        }
    }
}

/// `max(acc, x)` ignoring a NaN `x` (`acc` is never NaN).
#[inline(always)]
fn max_keep(acc: Vf, x: Vf) -> Vf {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        // maxps(x, acc) = x > acc ? x : acc: the second operand wins on NaN.
        x.fast_max(acc)
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        acc.max(x)
    }
}

/// `min(acc, x)` ignoring a NaN `x` (`acc` is never NaN).
#[inline(always)]
fn min_keep(acc: Vf, x: Vf) -> Vf {
    #[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
    {
        // minps(x, acc) = x < acc ? x : acc.
        x.fast_min(acc)
    }
    #[cfg(not(any(target_arch = "x86", target_arch = "x86_64")))]
    {
        acc.min(x)
    }
}

/// Distances to the near and far plane of one axis' slab.
#[inline(always)]
fn axis_near_far(o: Vf, inv_d: Vf, lo: Vf, hi: Vf) -> (Vf, Vf) {
    // Negative direction: the ray meets `hi` first. `-inf` (d = -0) counts as negative, so the
    // on-plane NaN always lands on the side that the accumulators ignore harmlessly.
    let neg = inv_d.simd_lt(Vf::splat(0.0));
    let near = (neg.select(hi, lo) - o) * inv_d;
    let far = (neg.select(lo, hi) - o) * inv_d;
    (near, far)
}

/// The shared lane kernel: ray and box lanes already broadcast as needed. Returns the hit
/// mask and `max(tmin, tnear)` in every lane (callers blank the lanes that miss).
#[inline(always)]
fn slab_lanes(o: &V3, inv_d: &V3, tmin: Vf, tmax: Vf, bmin: &V3, bmax: &V3) -> (Vb, Vf) {
    let (nx, fx) = axis_near_far(o.x, inv_d.x, bmin.x, bmax.x);
    let (ny, fy) = axis_near_far(o.y, inv_d.y, bmin.y, bmax.y);
    let (nz, fz) = axis_near_far(o.z, inv_d.z, bmin.z, bmax.z);
    let tnear = max_keep(max_keep(max_keep(tmin, nx), ny), nz);
    let tfar = min_keep(min_keep(min_keep(tmax, fx), fy), fz);
    // Conservative widening (module docs): away from zero for tfar >= 0, toward zero for
    // tfar < 0 (a multiply, not `tfar + |tfar| * w`, so that -inf stays -inf, not NaN).
    let k = tfar.simd_lt(Vf::splat(0.0)).select(
        Vf::splat(1.0 - FAR_WIDEN_REL),
        Vf::splat(1.0 + FAR_WIDEN_REL),
    );
    let tfar = tfar * k + Vf::splat(FAR_WIDEN_ABS);
    // Comparisons are false on NaN bounds, so NaN boxes count as empty.
    let nonempty = bmin.x.simd_le(bmax.x) & bmin.y.simd_le(bmax.y) & bmin.z.simd_le(bmax.z);
    (tnear.simd_le(tfar) & nonempty, tnear)
}

/// 1 ray × LANES boxes (a wide BVH node: SoA child bounds). Returns the mask of boxes whose
/// slab interval overlaps [tmin, tmax] and the entry distance max(tmin, tnear) per box
/// (`+inf` for boxes not hit). Empty child slots (`bmin = +inf`, `bmax = -inf`) never hit.
#[inline]
pub fn slab_1xn(ray: &SlabRay1, bmin: &V3, bmax: &V3) -> (Vb, Vf) {
    let (hit, t) = slab_lanes(&ray.o, &ray.inv_d, ray.tmin, ray.tmax, bmin, bmax);
    (hit, hit.select(t, Vf::splat(f32::INFINITY)))
}

/// A wide node's child boxes arranged for the rays of one direction octant: per axis, the
/// row of planes such a ray meets first (`near`: `bmax` where the ray's reciprocal direction is
/// negative, else `bmin`) and the row it meets last (`far`), and which boxes are non-empty.
/// Built once per node visit for a whole ray group ([`slab_1xn_octant`]), it takes the
/// per-ray selects and emptiness tests out of [`slab_1xn`].
#[derive(Clone, Copy, Debug)]
pub struct OctantBoxes {
    pub near: V3,
    pub far: V3,
    pub nonempty: Vb,
}

/// The octant [`OctantBoxes`] and [`slab_1xn_octant`] speak of: axis a is negative when
/// `inv_d[a] < 0` (so a `-0.0` direction component, whose reciprocal is `-inf`, is negative,
/// and a NaN one is not), exactly the choice [`slab_1xn`] makes per axis.
#[inline(always)]
pub fn octant_of(inv_d: [f32; 3]) -> [bool; 3] {
    [inv_d[0] < 0.0, inv_d[1] < 0.0, inv_d[2] < 0.0]
}

impl OctantBoxes {
    #[inline(always)]
    pub fn new(bmin: &V3, bmax: &V3, neg: [bool; 3]) -> Self {
        let pick = |n: bool, lo: Vf, hi: Vf| if n { (hi, lo) } else { (lo, hi) };
        let (nx, fx) = pick(neg[0], bmin.x, bmax.x);
        let (ny, fy) = pick(neg[1], bmin.y, bmax.y);
        let (nz, fz) = pick(neg[2], bmin.z, bmax.z);
        let nonempty = bmin.x.simd_le(bmax.x) & bmin.y.simd_le(bmax.y) & bmin.z.simd_le(bmax.z);
        Self {
            near: V3::new(nx, ny, nz),
            far: V3::new(fx, fy, fz),
            nonempty,
        }
    }
}

/// [`slab_1xn`] for a ray whose octant ([`octant_of`] its `inv_d`) is the one `boxes` were
/// arranged for: the same operations on the same values in the same order, so the same bits
/// out (tested against `slab_1xn` in kernels/tests/slab.rs), without the per-ray plane selects
/// and emptiness test.
#[inline(always)]
pub fn slab_1xn_octant(ray: &SlabRay1, boxes: &OctantBoxes) -> (Vb, Vf) {
    let (o, inv_d) = (&ray.o, &ray.inv_d);
    let nx = (boxes.near.x - o.x) * inv_d.x;
    let fx = (boxes.far.x - o.x) * inv_d.x;
    let ny = (boxes.near.y - o.y) * inv_d.y;
    let fy = (boxes.far.y - o.y) * inv_d.y;
    let nz = (boxes.near.z - o.z) * inv_d.z;
    let fz = (boxes.far.z - o.z) * inv_d.z;
    let tnear = max_keep(max_keep(max_keep(ray.tmin, nx), ny), nz);
    let tfar = min_keep(min_keep(min_keep(ray.tmax, fx), fy), fz);
    let k = tfar.simd_lt(Vf::splat(0.0)).select(
        Vf::splat(1.0 - FAR_WIDEN_REL),
        Vf::splat(1.0 + FAR_WIDEN_REL),
    );
    let tfar = tfar * k + Vf::splat(FAR_WIDEN_ABS);
    let hit = tnear.simd_le(tfar) & boxes.nonempty;
    (hit, hit.select(tnear, Vf::splat(f32::INFINITY)))
}

/// LANES rays × 1 box; inactive lanes report no hit (entry `+inf`) and do not affect the
/// others (every operation is lane-wise).
#[inline]
pub fn slab_packet(rays: &SlabRays, bmin: [f32; 3], bmax: [f32; 3], active: Vb) -> (Vb, Vf) {
    // One box: reject an empty one before any lane work.
    if !(bmin[0] <= bmax[0] && bmin[1] <= bmax[1] && bmin[2] <= bmax[2]) {
        return (mask_none(), Vf::splat(f32::INFINITY));
    }
    let (hit, t) = slab_lanes(
        &rays.o,
        &rays.inv_d,
        rays.tmin,
        rays.tmax,
        &V3::splat(bmin),
        &V3::splat(bmax),
    );
    let hit = hit & active;
    (hit, hit.select(t, Vf::splat(f32::INFINITY)))
}

/// Plain scalar f32 version of the same test (the benchmark's baseline): the same operations
/// in the same order as the lane kernels, so the results are bit-identical. Returns the entry
/// distance `max(tmin, tnear)` on a hit.
#[inline]
pub fn slab_scalar(
    o: [f32; 3],
    inv_d: [f32; 3],
    tmin: f32,
    tmax: f32,
    bmin: [f32; 3],
    bmax: [f32; 3],
) -> Option<f32> {
    if !(bmin[0] <= bmax[0] && bmin[1] <= bmax[1] && bmin[2] <= bmax[2]) {
        return None;
    }
    let mut tnear = tmin;
    let mut tfar = tmax;
    for a in 0..3 {
        let (lo, hi) = if inv_d[a] < 0.0 {
            (bmax[a], bmin[a])
        } else {
            (bmin[a], bmax[a])
        };
        let near = (lo - o[a]) * inv_d[a];
        let far = (hi - o[a]) * inv_d[a];
        // maxps/minps semantics: a NaN `near`/`far` keeps the accumulator.
        tnear = if near > tnear { near } else { tnear };
        tfar = if far < tfar { far } else { tfar };
    }
    let k = if tfar < 0.0 {
        1.0 - FAR_WIDEN_REL
    } else {
        1.0 + FAR_WIDEN_REL
    };
    let tfar = tfar * k + FAR_WIDEN_ABS;
    if tnear <= tfar {
        Some(tnear)
    } else {
        None
    }
}
