//! Ray / canonical quadric shapes in local space: the unit sphere and the truncated cone
//! (cylinder, cone, frustum) with optional caps. See `src/scene/desc.rs` for the canonical
//! forms. Rays come from [`crate::lanes::WorldToLocal::rays`]: directions have any length and t
//! is the world-space t.
//!
//! Like `quadric.rs`, these kernels use no fused multiply-add (`wide` fuses `mul_add` only on
//! builds with FMA): plain `*`/`+` gives the same bits on every ISA, and the error bounds in
//! `kernels/tests/shape_quadric.rs` are derived for exactly this unfused operation order.

use crate::lanes::{RayLanes, ShapeHit, V3};
use crate::quadric::sphere_packet;
use crate::simd::{mask_f, mask_none, mask_u, Vb, Vf, Vu};

/// `ShapeHit::part` of a cone's side (and of the sphere).
pub const PART_SIDE: u32 = 0;
/// `ShapeHit::part` of a cone's bottom cap (z = 0, normal −z).
pub const PART_BOTTOM: u32 = 1;
/// `ShapeHit::part` of a cone's top cap (z = 1, normal +z).
pub const PART_TOP: u32 = 2;

/// `cone_hit`'s `caps` bit for the bottom cap.
pub const CAP_BOTTOM: u32 = 1;
/// `cone_hit`'s `caps` bit for the top cap.
pub const CAP_TOP: u32 = 2;

/// Closest hit t in (r.tmin, r.tmax) of LANES local-space rays (directions of any length)
/// against the unit sphere; part = 0.
///
/// This is `quadric::sphere_packet` with centre 0 and radius 1: the precision-preserving
/// discriminant of Haines, Günther and Akenine-Möller, "Precision Improvements for Ray/Sphere
/// Intersection" (Ray Tracing Gems, 2019, ch. 7): Δ = 1 − |o − (o·d/d·d) d|² instead of
/// b² − ac, and the stable roots q = −(b + sign(b)·sqrt(aΔ)), t = q/a, t = c/q (Numerical Recipes
/// §5.6). Changed from the chapter: d is not normalised. With centre 0, o − c is exact, so the
/// only input error is none at all. Derived accuracy (tests/shape_quadric.rs): relative t error
/// ≤ γ(10) + |d|·min(sqrt(e_Δ), e_Δ/sqrt(Δ))/|q| with e_Δ ≈ 6u|o|·|l| + 4u, i.e. about 1e-6
/// for a ray from |o| = 1e6. Lanes without a hit, inactive lanes and NaN/inf inputs: mask
/// false, t = +inf.
#[inline]
pub fn sphere_hit(r: &RayLanes, active: Vb) -> ShapeHit {
    let (mask, t) = sphere_packet(r, [0.0; 3], 1.0, active & finite(r));
    ShapeHit {
        mask,
        t,
        part: Vu::splat(PART_SIDE),
    }
}

/// Lanes whose origin and direction are finite: x·0 is 0 for finite x and NaN for ±inf or NaN,
/// and NaN propagates through the sum. Without it, d_z = inf could put a cap "hit" at t = 0.
#[inline(always)]
fn finite(r: &RayLanes) -> Vb {
    let z = Vf::splat(0.0);
    let s = r.o.x * z + r.o.y * z + r.o.z * z + r.d.x * z + r.d.y * z + r.d.z * z;
    s.simd_eq(z)
}

/// One candidate root: take it when it is valid and nearer than the best so far.
#[inline(always)]
fn take(best: &mut Vf, part: &mut Vu, hit: &mut Vb, t: Vf, ok: Vb, tmin: Vf, which: u32) {
    // NaN t fails both comparisons, so a NaN root is never taken.
    let m = ok & t.simd_gt(tmin) & t.simd_lt(*best);
    *best = m.select(t, *best);
    *part = mask_u(m).select(Vu::splat(which), *part);
    *hit |= m;
}

/// Closest hit against the truncated cone x² + y² = r(z)², r(z) = r0 + (r1 − r0) z, 0 ≤ z ≤ 1
/// (r0, r1 ≥ 0, not both 0); caps: bit 0 = bottom (z = 0, radius r0), bit 1 = top (z = 1,
/// radius r1). `part` tells which of [`PART_SIDE`], [`PART_BOTTOM`], [`PART_TOP`] was hit.
///
/// Side: with k = r1 − r0 and ρ = r(o_z) = r0 + k o_z (the radius at the origin's height), the
/// side is the quadric Q(w + t d) = 0 of the form Q(v) = v_x² + v_y² − k² v_z² about the apex,
/// i.e. A t² + 2b t + C = 0 with A = d_x² + d_y² − (k d_z)², b = o_x d_x + o_y d_y − ρ k d_z,
/// C = o_x² + o_y² − ρ². The reduced discriminant is not formed as b² − AC (which cancels
/// catastrophically for distant origins, the sphere's problem in Haines et al., RTG ch. 7) but
/// by the Lagrange-type identity of a diagonal form diag(λ): b² − AC =
/// −Σ_{i<j} λ_i λ_j (w_i d_j − w_j d_i)², here
///   Δ = (k o_x d_z − ρ d_x)² + (k o_y d_z − ρ d_y)² − (o_x d_y − o_y d_x)²,
/// three 2×2 cross terms of size |miss distance|·|d| instead of |o|²|d|² (for k = 0, the
/// cylinder, this is the 2-D Haines form r0²|d_xy|² − (o × d)_z²). Roots as in Numerical
/// Recipes §5.6: q = −(b + sign(b) sqrt(Δ)), t = q/A and t = C/q. Side roots with z outside
/// [0, 1] are rejected.
/// Degenerate cases without NaN: A = 0 (ray parallel to a surface line, or along the cylinder
/// axis) leaves q/A = ±inf or NaN, rejected, while C/q = −C/(2b) is the one linear root; along
/// the axis of a cylinder b = Δ = 0 too and both roots are rejected (caps only). The apex
/// (r = 0) is an ordinary point of the double cone (Δ ≥ 0, roots finite).
/// Caps: the disk tests t = (z_cap − o_z)/d_z, x² + y² ≤ r_cap² (d_z = 0 gives ±inf/NaN,
/// rejected). A hit exactly on a rim may report either part; t is right either way.
/// Lanes without a hit, inactive lanes and NaN/inf inputs: mask false, t = +inf.
#[inline]
pub fn cone_hit(r: &RayLanes, r0: f32, r1: f32, caps: u32, active: Vb) -> ShapeHit {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let active = active & finite(r);
    let (o, d) = (r.o, r.d);
    let k = Vf::splat(r1 - r0);
    let rho = Vf::splat(r0) + k * o.z;
    let kdz = k * d.z;
    let a = d.x * d.x + d.y * d.y - kdz * kdz;
    let b = o.x * d.x + o.y * d.y - rho * kdz;
    let c = o.x * o.x + o.y * o.y - rho * rho;
    let c1 = kdz * o.x - rho * d.x;
    let c2 = kdz * o.y - rho * d.y;
    let c3 = o.x * d.y - o.y * d.x;
    let disc = c1 * c1 + c2 * c2 - c3 * c3;
    let s = disc.max(zero).sqrt();
    let q = -(b + s.copysign(b));
    let t_qa = q / a;
    let t_cq = c / q;
    // `disc >= 0` is false for NaN, which drops NaN rays from the side.
    let real = active & disc.simd_ge(zero);
    let swap = t_cq.simd_lt(t_qa);
    let (lo, hi) = (swap.select(t_cq, t_qa), swap.select(t_qa, t_cq));

    // Watertight rims: the side's 0 <= z <= 1 and a cap's x² + y² <= r² are decided by
    // comparing the same computed t values (side roots against the cap planes' t), so at a rim
    // exactly one of the two accepts (or both, at the same t), never neither.
    // Side root in the slab <=> t between the planes' t (d_z = 0: z = o_z throughout).
    let tp0 = (zero - o.z) / d.z;
    let tp1 = (one - o.z) / d.z;
    let up = d.z.simd_gt(zero);
    let flat = d.z.simd_eq(zero);
    let (slab_lo, slab_hi) = (up.select(tp0, tp1), up.select(tp1, tp0));
    let flat_in = o.z.simd_ge(zero) & o.z.simd_le(one);
    let in_slab = |t: Vf| flat.select(flat_in, t.simd_ge(slab_lo) & t.simd_le(slab_hi));
    // A cap point is inside its disk <=> it is inside the (double) cone, Q(t) <= 0: between the
    // roots for A > 0, outside them for A < 0, everywhere/nowhere without real roots, and for
    // A = 0 on the side of the linear root t = C/q given by the sign of b. (The slab [0, 1]
    // never contains the apex's other nappe, since r0, r1 >= 0.)
    let linear = a.simd_eq(zero);
    let in_cone = |t: Vf| {
        let between = t.simd_ge(lo) & t.simd_le(hi);
        let outside = t.simd_le(lo) | t.simd_ge(hi);
        let quad = real.select(a.simd_gt(zero).select(between, outside), a.simd_lt(zero));
        let lin = b.simd_gt(zero).select(
            t.simd_le(t_cq),
            b.simd_lt(zero).select(t.simd_ge(t_cq), c.simd_le(zero)),
        );
        linear.select(lin, quad)
    };

    let mut best = r.tmax;
    let mut part = Vu::splat(PART_SIDE);
    let mut hit = mask_none();
    // Nearer root first, so that a tie keeps it (strict `<` in `take`).
    take(
        &mut best,
        &mut part,
        &mut hit,
        lo,
        real & in_slab(lo),
        r.tmin,
        PART_SIDE,
    );
    take(
        &mut best,
        &mut part,
        &mut hit,
        hi,
        real & in_slab(hi),
        r.tmin,
        PART_SIDE,
    );
    if caps & CAP_BOTTOM != 0 {
        let ok = active & in_cone(tp0);
        take(&mut best, &mut part, &mut hit, tp0, ok, r.tmin, PART_BOTTOM);
    }
    if caps & CAP_TOP != 0 {
        let ok = active & in_cone(tp1);
        take(&mut best, &mut part, &mut hit, tp1, ok, r.tmin, PART_TOP);
    }
    ShapeHit {
        mask: hit,
        t: hit.select(best, Vf::splat(f32::INFINITY)),
        part: mask_u(hit).select(part, Vu::splat(PART_SIDE)),
    }
}

/// Unnormalised outward local normal of the unit sphere at p: p itself (½ the gradient of
/// F(p) = |p|² − 1).
#[inline]
pub fn sphere_normal(p: &V3) -> V3 {
    *p
}

/// Unnormalised outward local normal of the truncated cone at p on `part`.
///
/// Side: the gradient of F = x² + y² − r(z)² is 2 (x, y, −k r(z)); it is returned divided by
/// 2ρ, ρ = sqrt(x² + y²) (the same direction, of length about sqrt(1 + k²) on the surface), so
/// that points near an apex do not give a vector whose square underflows. At ρ = 0 (the apex,
/// where the gradient vanishes and any normal is as good) it is the axis (0, 0, −sign k): −z at
/// a bottom apex, +z at a top one (−z for a cylinder, where ρ = 0 is not on the side).
/// Caps: (0, 0, −1) bottom, (0, 0, 1) top.
#[inline]
pub fn cone_normal(p: &V3, part: Vu, r0: f32, r1: f32) -> V3 {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let k = r1 - r0;
    let kv = Vf::splat(k);
    let rz = Vf::splat(r0) + kv * p.z;
    let rho = (p.x * p.x + p.y * p.y).sqrt();
    let ok = rho.simd_gt(zero);
    let inv = ok.select(one / rho, zero);
    let axis = Vf::splat(if k < 0.0 { 1.0 } else { -1.0 });
    let side = V3::new(p.x * inv, p.y * inv, ok.select(-(kv * rz) * inv, axis));
    let bottom = mask_f(part.simd_eq(Vu::splat(PART_BOTTOM)));
    let top = mask_f(part.simd_eq(Vu::splat(PART_TOP)));
    let capz = bottom.select(-one, one);
    let is_cap = bottom | top;
    V3::new(
        is_cap.select(zero, side.x),
        is_cap.select(zero, side.y),
        is_cap.select(capz, side.z),
    )
}
