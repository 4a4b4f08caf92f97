//! Self-intersection-free origins for secondary rays: carry a conservative bound on the error
//! of each hit point and push the new origin out of that error box along the normal.
//!
//! Method: M. Pharr, W. Jakob, G. Humphreys, *Physically Based Rendering*, 4th ed. (pbrt-v4),
//! §6.8 "Managing Rounding Error": the running-error bounds of §6.8.1 (γ(n) = n·u/(1 − n·u),
//! u = 2^-24, Higham §3.1), the triangle point from barycentrics (§6.8.5), the sphere's
//! reprojection (§6.8.5) and `OffsetRayOrigin` (§6.8.6). What is changed, and why:
//! * The triangle point is `v0 + b1 (v1 − v0) + b2 (v2 − v0)` (pbrt: `b0 v0 + b1 v1 + b2 v2`):
//!   for any b1, b2 its exact value lies on the triangle's plane (pbrt's rounded b0 = 1 − b1 −
//!   b2 leaves the weights off a sum of 1 and the point off the plane by ~u·|v|), and it needs a
//!   smaller bound. Measured in this module's tests (distance to the plane, f64): see
//!   `barycentric_forms_compared`.
//! * Every constant is derived for both roundings of `mul_add` (fused on FMA builds, a product
//!   and a sum elsewhere), and the bounds are themselves computed in f32, so each constant
//!   carries the rounding of its own evaluation (the derivations are next to the code).
//! * The sphere is reprojected in world space, p ← c + r (p − c)/|p − c| (pbrt does it in object
//!   space, where its bound is γ(5)|p|); the world-space bound is γ(8)·|r (p − c)/|p − c||
//!   + γ(2)·|p| per component ([`sphere_point_with_error`]).
//! * The offset distance d = (|n| + η)·err·(1 + 2^-18) covers a unit normal that is itself
//!   rounded (componentwise error ≤ η = 2^-20, length within 2^-21 of 1) and the rounding of
//!   d and of d·n (pbrt: d = |n|·err).
//!
//! Beside it, the renderer's default spawn step, Wächter & Binder's scale-aware offset
//! ([`offset_ray_origin`]), which needs no error bound and guarantees none.
//!
//! These are value functions (no state is written): a caller keeps inactive lanes by selecting
//! with its mask. No NaN is created from finite inputs; non-finite coordinates pass through
//! unstepped.

use crate::lanes::V3;
use crate::simd::{f_from_bits, i_as_u, mask_u, to_bits, u_as_i, Vf, Vu};

/// f32 unit roundoff.
const U: f32 = 1.0 / 16_777_216.0;

/// γ(n) = n·u / (1 − n·u), rounded to f32 (the derivations below keep a margin of more than one
/// rounding, so a downward-rounded constant is still large enough).
const fn gamma(n: f32) -> f32 {
    n * U / (1.0 - n * U)
}

/// An absolute floor for the bounds: 2^-146, above four subnormal roundings (≤ 2^-150 each)
/// when products underflow, and it keeps d > 0 so that the origin always moves off the surface.
const TINY: f32 = f32::from_bits(8);

/// Componentwise |v|.
#[inline(always)]
fn abs3(v: &V3) -> V3 {
    V3::new(v.x.abs(), v.y.abs(), v.z.abs())
}

/// Hit point from barycentrics, p = v0 + b1 (v1 − v0) + b2 (v2 − v0), with a conservative
/// per-component absolute error bound (pbrt-v4 §6.8.5, re-derived for this form): for the
/// given b1, b2 the exact point lies within `err` of `p` in every component.
///
/// Derivation (per component, δ's are roundings |δ| ≤ u): e_k = (v_k − v0)(1 + δ), then
/// `e2.mul_add(b2, v0)` and `e1.mul_add(b1, ·)`. Unfused (the worst case) the b1 e1 term takes
/// 3 roundings, b2 e2 takes 4 and v0 2, so |p − p_exact| ≤ γ(4)(|b1 ê1| + |b2 ê2|) + γ(2)|v0|
/// with exact ê; |ê| ≤ |e|/(1 − u) bounds it by γ(5)·S, S = |v0| + |b1 e1| + |b2 e2| in the
/// computed e. S itself is evaluated with ≤ 3 roundings down and the product with γ with one:
/// the constant must be ≥ 5u/((1 − 5u)(1 − u)^4) < 5u/(1 − 9u) < γ(7). Measured worst case on
/// random inputs: 0.3 of the bound (tests below).
#[inline]
pub fn triangle_point_with_error(v0: &V3, v1: &V3, v2: &V3, b1: Vf, b2: Vf) -> (V3, V3) {
    let e1 = *v1 - *v0;
    let e2 = *v2 - *v0;
    let p = e1.mul_add(b1, e2.mul_add(b2, *v0));
    (p, triangle_point_error(v0, &e1, &e2, b1, b2))
}

/// The error bound of [`triangle_point_with_error`] for a point evaluated from given edges as
/// `e1.mul_add(b1, e2.mul_add(b2, v0))` (e.g. a sampled light point): the exact
/// `v0 + b1 e1 + b2 e2` lies within it per component. With exact edges the evaluation takes
/// fewer roundings than the derivation above allows for (≤ 3 on any term: γ(3)·S suffices), so
/// γ(7) holds with room. S grows with |b1|, |b2|: passing upper bounds of them (such as 1 for
/// barycentrics of a sample) gives a valid, larger bound.
#[inline]
pub fn triangle_point_error(v0: &V3, e1: &V3, e2: &V3, b1: Vf, b2: Vf) -> V3 {
    let (ab1, ab2) = (b1.abs(), b2.abs());
    let s = abs3(e1).mul_add(ab1, abs3(e2).mul_add(ab2, abs3(v0)));
    let g = Vf::splat(gamma(7.0));
    let tiny = Vf::splat(TINY);
    V3::new(
        s.x.mul_add(g, tiny),
        s.y.mul_add(g, tiny),
        s.z.mul_add(g, tiny),
    )
}

/// Error bound of p = o + t d computed in f32 as `d.mul_add(t, o)` (shade.rs), per component:
/// the rounding of the evaluation only (for analytic shapes, before any refinement). The error
/// of t itself moves p along d and is not included: reproject onto the surface (e.g.
/// [`sphere_point_with_error`]) or add |d|·|Δt|.
///
/// Derivation: unfused, fl(fl(t d) + o) = (t d (1 + δ) + o)(1 + δ'), so |error| ≤ γ(2)(|o| +
/// |t d|); the bound is evaluated as |t|·|d| + |o| (≤ 2 roundings down) times γ (one more), so
/// the constant must be ≥ 2u/((1 − 2u)(1 − u)^3) < 2u/(1 − 5u) < γ(3).
#[inline]
pub fn ray_point_error(o: &V3, d: &V3, t: Vf) -> V3 {
    let at = t.abs();
    let s = abs3(d).mul_add(at, abs3(o));
    let g = Vf::splat(gamma(3.0));
    let tiny = Vf::splat(TINY);
    V3::new(
        s.x.mul_add(g, tiny),
        s.y.mul_add(g, tiny),
        s.z.mul_add(g, tiny),
    )
}

/// Reproject a point near a sphere onto it, p' = c + r (p − c)/|p − c| in f32, with a
/// per-component bound `err` such that a point of the exact sphere (centre c, radius r, as
/// given in f32) lies within `err` of p'. Returns (p', err); the unit normal is (p' − c)/r up
/// to its own rounding.
///
/// Derivation (the reference point on the sphere is S = c + r q/|q|, q = fl(p − c) as
/// computed): |q|² takes ≤ 3 roundings (γ(3)), its square root one more, r/|q| one and q_i·k
/// one, so m_i = fl(q_i k) is within γ(6)|M_i| of M_i = r q_i/|q|, i.e. within γ(7)|m_i|; then
/// p'_i = fl(c_i + m_i) adds u|c_i + m_i| ≤ γ(1)|p'_i|. Evaluating γ(7)|m_i| + γ(1)|p'_i| in f32
/// rounds down at most twice: the constants γ(8) and γ(2) cover that (7u/((1 − 7u)(1 − u)²) <
/// γ(8)). pbrt's γ(5)|p| is the object-space (c = 0) form of the same bound.
/// Degenerate p = c gives NaN (no direction to project along): callers never hit the centre.
#[inline]
pub fn sphere_point_with_error(p: &V3, center: &V3, radius: Vf) -> (V3, V3) {
    let q = *p - *center;
    let k = radius / q.length_squared().sqrt();
    let m = q * k;
    let pr = *center + m;
    let (g8, g2, tiny) = (
        Vf::splat(gamma(8.0)),
        Vf::splat(gamma(2.0)),
        Vf::splat(TINY),
    );
    let e = |m: Vf, p: Vf| m.abs().mul_add(g8, p.abs().mul_add(g2, tiny));
    (pr, V3::new(e(m.x, pr.x), e(m.y, pr.y), e(m.z, pr.z)))
}

/// Per lane: the next f32 after `x` toward +inf where `dir > 0`, toward −inf where `dir < 0`,
/// `x` itself where `dir` is ±0 or NaN or `x` is not finite.
#[inline(always)]
fn step_away(x: Vf, dir: Vf) -> Vf {
    let zero = Vf::splat(0.0);
    // −0 + 0 = +0: one representation of zero, so that the bit steps below are uniform.
    let x0 = x + zero;
    let up = dir.simd_gt(zero);
    let down = dir.simd_lt(zero);
    let pos = x0.simd_ge(zero);
    let is_zero = x0.simd_eq(zero);
    // Away from zero: +1 on the bits; toward zero: −1; from +0 downward: the smallest negative.
    let inc = (pos & up) | (!pos & down);
    let dec = (pos & down & !is_zero) | (!pos & up);
    let one = Vu::splat(1);
    let b = to_bits(x0) + (mask_u(inc) & one) - (mask_u(dec) & one);
    let b = mask_u(is_zero & down).select(Vu::splat(0x8000_0001), b);
    let finite = x.abs().simd_lt(Vf::splat(f32::INFINITY));
    finite.select(f_from_bits(b), x)
}

/// Spawn point (pbrt-v4 `OffsetRayOrigin`, §6.8.6): p moved along the unit geometric normal n
/// (flipped to the side of w, the new direction) by d = (|n| + η)·err, then each component
/// rounded one float further away from the surface. Returns the new origin.
///
/// Why it is enough: the exact surface point P lies in the box p ± err, so the true normal m
/// (within η of n per component) sees m·(p − P) ≥ −(|n| + η)·err. The move gives
/// m·(po − p) ≥ d·(|n|² − η|n|₁) ≥ d·(1 − 0.69·2^-18) (|n|² ≥ 1 − 2^-20 when n is a rounded
/// unit vector), and the factor (1 + 2^-18) covers that and the ≤ 6 roundings down of d and
/// d·n_i ((1 + 2^-18)(1 − u)^6 > 1/(1 − 0.69·2^-18)); the final step past fl(p_i + d n_i)
/// leaves po_i at or beyond the exact sum. So m·(po − P) > 0: the origin is strictly on w's
/// side of the plane through P. The move is at most d|n_i| + 1.5 ulps of po_i per component
/// (the sum's rounding, then the step); d ≥ 2^-146 even for err = 0, so the origin always
/// leaves the surface.
#[inline]
pub fn offset_origin(p: &V3, err: &V3, n: &V3, w: &V3) -> V3 {
    let eta = Vf::splat(1.0 / 1_048_576.0);
    let an = V3::new(n.x.abs() + eta, n.y.abs() + eta, n.z.abs() + eta);
    let d = an
        .dot(*err)
        .mul_add(Vf::splat(1.0 + 1.0 / 262_144.0), Vf::splat(TINY));
    // Flip to w's side: d takes the sign, so the offset is d·n.
    let d = n.dot(*w).simd_lt(Vf::splat(0.0)).select(-d, d);
    let off = *n * d;
    let po = *p + off;
    V3::new(
        step_away(po.x, off.x),
        step_away(po.y, off.y),
        step_away(po.z, off.z),
    )
}

/// Wächter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection" (Ray Tracing
/// Gems, ch. 6, 2019): move `p` off its surface along the normal `n` (pointing to the side the
/// new ray leaves from) by a fixed number of ulps of each coordinate (scale-aware: the error of
/// a computed hit point grows with |p|), or by a small absolute step near the origin where ulps
/// vanish. Constants as in the chapter: origin 1/32, float scale 1/65536, int scale 256.
/// Cheaper than [`offset_origin`] and carries no error bound: the step is a fixed count of
/// ulps, so it can fall short for points computed with a larger error (docs/robustness.md
/// counts the self-hits). Scalar twin: `reference::offset::offset_ray_origin1` (bit-identical
/// for |n| < 2^23 per component, the range where `trunc_int` and `as i32` agree).
#[inline(always)]
pub fn offset_ray_origin(p: V3, n: V3) -> V3 {
    #[inline(always)]
    fn one(p: Vf, n: Vf) -> Vf {
        let of_i = (Vf::splat(256.0) * n).trunc_int();
        let neg = u_as_i(mask_u(p.simd_lt(Vf::splat(0.0))));
        // Step the bits away from zero in the direction of n: -of_i for negative p.
        let step = (neg & -of_i) | (!neg & of_i);
        let p_i = f_from_bits(i_as_u(u_as_i(to_bits(p)) + step));
        let near = p.abs().simd_lt(Vf::splat(1.0 / 32.0));
        near.select(n.mul_add(Vf::splat(1.0 / 65536.0), p), p_i)
    }
    V3::new(one(p.x, n.x), one(p.y, n.y), one(p.z, n.z))
}

#[cfg(test)]
mod tests {
    //! Kernels against their f64 twins (`reference::offset`) on random and adversarial inputs.
    //! The assertion in each is the kernel's own stated bound (derived in its doc comment), so a
    //! failure means the derivation or the code is wrong, not a tolerance.
    use super::*;
    use crate::reference::offset::*;
    use crate::simd::{lane, LANES};

    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> u64 {
            // SplitMix64.
            crate::rng::splitmix64(&mut self.0)
        }
        fn f(&mut self) -> f64 {
            (self.next() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.f()
        }
        fn log(&mut self, lo: f64, hi: f64) -> f64 {
            10f64.powf(self.range(lo, hi))
        }
        fn v(&mut self, s: f64) -> [f64; 3] {
            [0; 3].map(|_| self.range(-s, s))
        }
        /// Coordinates with adversarial structure: exact zeros, axis-aligned sets, huge/tiny.
        fn coord(&mut self, scale: f64, base: f64) -> f64 {
            match self.next() % 8 {
                0 => 0.0,
                1 => base,
                _ => base + self.range(-scale, scale),
            }
        }
    }

    fn lanes_of(v: &V3, i: usize) -> [f32; 3] {
        [lane(v.x, i), lane(v.y, i), lane(v.z, i)]
    }

    fn gather(a: &[[f32; 3]]) -> V3 {
        let c = |k: usize| {
            let mut x = [0f32; LANES];
            for (o, v) in x.iter_mut().zip(a) {
                *o = v[k];
            }
            Vf::new(x)
        };
        V3::new(c(0), c(1), c(2))
    }

    fn gather1(a: &[f32]) -> Vf {
        let mut x = [0f32; LANES];
        x[..a.len()].copy_from_slice(a);
        Vf::new(x)
    }

    /// 100,000+ triangles of size 1e-6 … 1e6 at up to 1e7 (with exact zeros and shared
    /// coordinates), barycentrics in [0, 1] (and exactly 0/1): the exact point is within err.
    #[test]
    fn triangle_point_within_bound() {
        let mut g = Rng(0x0ff5_e701);
        let (mut n, mut worst) = (0usize, 0f64);
        while n < 120_000 {
            let mut vs = [[[0f32; 3]; 3]; LANES];
            let mut bs = [[0f32; 2]; LANES];
            for l in 0..LANES {
                let s = g.log(-6.0, 6.0);
                let base = if g.f() < 0.2 { 0.0 } else { g.log(-3.0, 7.0) };
                let b: [f64; 3] = [0; 3].map(|_| g.coord(s, base));
                for v in vs[l].iter_mut() {
                    *v = [0, 1, 2].map(|k| g.coord(s, b[k]) as f32);
                }
                let (b1, b2) = match g.next() % 6 {
                    0 => (0.0, g.f() as f32),
                    1 => (1.0, 0.0),
                    _ => {
                        let (x, y) = (g.f() as f32, g.f() as f32);
                        if x + y > 1.0 {
                            (1.0 - x, 1.0 - y)
                        } else {
                            (x, y)
                        }
                    }
                };
                bs[l] = [b1, b2];
            }
            let v0 = gather(&vs.map(|v| v[0]));
            let v1 = gather(&vs.map(|v| v[1]));
            let v2 = gather(&vs.map(|v| v[2]));
            let b1 = gather1(&bs.map(|b| b[0]));
            let b2 = gather1(&bs.map(|b| b[1]));
            let (p, err) = triangle_point_with_error(&v0, &v1, &v2, b1, b2);
            for l in 0..LANES {
                let exact = triangle_point_ref(vs[l][0], vs[l][1], vs[l][2], bs[l][0], bs[l][1]);
                let (pl, el) = (lanes_of(&p, l), lanes_of(&err, l));
                for k in 0..3 {
                    let e = (pl[k] as f64 - exact[k]).abs();
                    assert!(
                        e <= el[k] as f64,
                        "component {k}: |error| {e:e} > bound {:e} ({:?}, b {:?})",
                        el[k],
                        vs[l],
                        bs[l]
                    );
                    if e > 0.0 {
                        worst = worst.max(e / el[k] as f64);
                    }
                }
                n += 1;
            }
        }
        println!("triangle_point_with_error: {n} points, max |error|/bound {worst:.3}");
        assert!(worst > 0.0, "the bound is exercised");
    }

    /// Given edges (a light sample's form): the exact v0 + b1 e1 + b2 e2 is within the bound,
    /// both for the actual b and for the upper bound b = 1 the renderer passes for samples.
    #[test]
    fn triangle_point_from_edges_within_bound() {
        let mut g = Rng(0x0ff5_e706);
        let (mut n, mut worst) = (0usize, 0f64);
        while n < 120_000 {
            let mut vs = [[[0f32; 3]; 3]; LANES];
            let mut bs = [[0f32; 2]; LANES];
            for l in 0..LANES {
                let s = g.log(-6.0, 6.0);
                let base = if g.f() < 0.2 { 0.0 } else { g.log(-3.0, 7.0) };
                vs[l][0] = [0; 3].map(|_| g.coord(s, base) as f32);
                vs[l][1] = [0; 3].map(|_| g.coord(s, 0.0) as f32);
                vs[l][2] = [0; 3].map(|_| g.coord(s, 0.0) as f32);
                // Barycentrics of a triangle sample, or disk coordinates in [-1, 1].
                bs[l] = if g.f() < 0.5 {
                    [g.f() as f32, g.f() as f32 * 0.5]
                } else {
                    [g.range(-1.0, 1.0) as f32, g.range(-1.0, 1.0) as f32]
                };
            }
            let (v0, e1, e2) = (
                gather(&vs.map(|v| v[0])),
                gather(&vs.map(|v| v[1])),
                gather(&vs.map(|v| v[2])),
            );
            let (b1, b2) = (gather1(&bs.map(|b| b[0])), gather1(&bs.map(|b| b[1])));
            let p = e1.mul_add(b1, e2.mul_add(b2, v0));
            let err = triangle_point_error(&v0, &e1, &e2, b1, b2);
            let one = Vf::splat(1.0);
            let err1 = triangle_point_error(&v0, &e1, &e2, one, one);
            for l in 0..LANES {
                let [a, e, f] = vs[l].map(|v| v.map(f64::from));
                let (x, y) = (bs[l][0] as f64, bs[l][1] as f64);
                let (pl, el, el1) = (lanes_of(&p, l), lanes_of(&err, l), lanes_of(&err1, l));
                for k in 0..3 {
                    let exact = a[k] + x * e[k] + y * f[k];
                    let d = (pl[k] as f64 - exact).abs();
                    assert!(d <= el[k] as f64, "{d:e} > {:e}", el[k]);
                    assert!(el[k] <= el1[k]);
                    if d > 0.0 {
                        worst = worst.max(d / el[k] as f64);
                    }
                }
                n += 1;
            }
        }
        println!("triangle_point_error (edges): {n} points, max |error|/bound {worst:.3}");
        assert!(worst > 0.0);
    }

    /// Which barycentric form is more accurate: distance of the rounded point from the plane
    /// through the f32 vertices (f64), in units of u·max|v|, and the bound each needs.
    #[test]
    fn barycentric_forms_compared() {
        let mut g = Rng(0x0ff5_e702);
        let (mut sum_a, mut sum_b, mut max_a, mut max_b) = (0f64, 0f64, 0f64, 0f64);
        let n = 100_000;
        for _ in 0..n {
            let s = g.log(-3.0, 3.0);
            let cs = g.log(-2.0, 6.0);
            let c = g.v(cs);
            let v: [[f32; 3]; 3] = [0; 3].map(|_| {
                let d = g.v(s);
                [0, 1, 2].map(|k| (c[k] + d[k]) as f32)
            });
            let (x, y) = (g.f() as f32, g.f() as f32);
            let (b1, b2) = if x + y > 1.0 {
                (1.0 - x, 1.0 - y)
            } else {
                (x, y)
            };
            let (p, _) = triangle_point_with_error(
                &V3::splat(v[0]),
                &V3::splat(v[1]),
                &V3::splat(v[2]),
                Vf::splat(b1),
                Vf::splat(b2),
            );
            let pa = lanes_of(&p, 0);
            let b0 = 1.0 - b1 - b2;
            let pb: [f32; 3] = [0, 1, 2].map(|k| b0 * v[0][k] + b1 * v[1][k] + b2 * v[2][k]);
            let scale = v
                .iter()
                .flatten()
                .fold(0f64, |a, &x| a.max((x as f64).abs()))
                * (1.0 / 16_777_216.0);
            let da = plane_distance_ref(v, pa) / scale;
            let db = plane_distance_ref(v, pb) / scale;
            if !(da.is_finite() && db.is_finite()) {
                continue; // a triangle collapsed by rounding its vertices: no plane
            }
            sum_a += da;
            sum_b += db;
            max_a = max_a.max(da);
            max_b = max_b.max(db);
        }
        println!(
            "plane distance of the rounded point / (u·max|v|): v0 + b1 e1 + b2 e2: mean {:.3} \
             max {max_a:.2}; b0 v0 + b1 v1 + b2 v2: mean {:.3} max {max_b:.2}",
            sum_a / n as f64,
            sum_b / n as f64
        );
        // The chosen form is the more accurate one on average (measured on every build; its
        // worst case is the larger without FMA: 3.10 vs 2.68, and the smaller with FMA).
        assert!(sum_a < sum_b);
    }

    /// p = o + t d: the exact value is within ray_point_error of the f32 evaluation.
    #[test]
    fn ray_point_within_bound() {
        let mut g = Rng(0x0ff5_e703);
        let (mut n, mut worst) = (0usize, 0f64);
        while n < 120_000 {
            let mut os = [[0f32; 3]; LANES];
            let mut ds = [[0f32; 3]; LANES];
            let mut ts = [0f32; LANES];
            for l in 0..LANES {
                let s = g.log(-4.0, 7.0);
                os[l] = [0; 3].map(|_| g.coord(s, 0.0) as f32);
                ds[l] = [0; 3].map(|_| g.coord(1.0, 0.0) as f32);
                ts[l] = if g.f() < 0.05 {
                    0.0
                } else {
                    g.log(-6.0, 7.0) as f32
                };
            }
            let (o, d, t) = (gather(&os), gather(&ds), gather1(&ts));
            let p = d.mul_add(t, o);
            let err = ray_point_error(&o, &d, t);
            for l in 0..LANES {
                let exact = ray_point_ref(os[l], ds[l], ts[l]);
                let (pl, el) = (lanes_of(&p, l), lanes_of(&err, l));
                for k in 0..3 {
                    let e = (pl[k] as f64 - exact[k]).abs();
                    assert!(e <= el[k] as f64, "{e:e} > {:e}", el[k]);
                    if e > 0.0 {
                        worst = worst.max(e / el[k] as f64);
                    }
                }
                n += 1;
            }
        }
        println!("ray_point_error: {n} points, max |error|/bound {worst:.3}");
        assert!(worst > 0.0);
    }

    /// Sphere reprojection: a point of the exact sphere (S = c + r q/|q|, q = fl(p - c)) lies
    /// within err of the result, and the result is within |n|·err of the sphere (f64).
    #[test]
    fn sphere_point_within_bound() {
        let mut g = Rng(0x0ff5_e704);
        let (mut n, mut worst, mut worst_radial) = (0usize, 0f64, 0f64);
        while n < 120_000 {
            let mut ps = [[0f32; 3]; LANES];
            let mut cs = [[0f32; 3]; LANES];
            let mut rs = [0f32; LANES];
            for l in 0..LANES {
                let r = g.log(-4.0, 5.0);
                let dist = if g.f() < 0.2 { 0.0 } else { g.log(-3.0, 7.0) };
                cs[l] = [0; 3].map(|_| g.coord(dist, 0.0) as f32);
                rs[l] = r as f32;
                let dir = g.v(1.0);
                let len = (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
                // A point near the sphere (as from p = o + t d): within 1e-3 r.
                let h = r * (1.0 + g.range(-1e-3, 1e-3));
                ps[l] = [0, 1, 2].map(|k| (cs[l][k] as f64 + dir[k] / len * h) as f32);
            }
            let (p, c, r) = (gather(&ps), gather(&cs), gather1(&rs));
            let (pr, err) = sphere_point_with_error(&p, &c, r);
            for l in 0..LANES {
                let q: [f32; 3] = [0, 1, 2].map(|k| ps[l][k] - cs[l][k]);
                if q == [0.0; 3] {
                    continue;
                }
                let s = sphere_project_ref(q, cs[l], rs[l]);
                let (pl, el) = (lanes_of(&pr, l), lanes_of(&err, l));
                for k in 0..3 {
                    let e = (pl[k] as f64 - s[k]).abs();
                    assert!(e <= el[k] as f64, "{e:e} > {:e}", el[k]);
                    if e > 0.0 {
                        worst = worst.max(e / el[k] as f64);
                    }
                }
                // Radial: | |p' - c| - r | <= |n|·err.
                let f = [0, 1, 2].map(|k| pl[k] as f64 - cs[l][k] as f64);
                let fl = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                let ne: f64 = (0..3).map(|k| (f[k] / fl).abs() * el[k] as f64).sum();
                let rad = (fl - rs[l] as f64).abs();
                assert!(rad <= ne, "radial {rad:e} > {ne:e}");
                worst_radial = worst_radial.max(rad / ne);
                n += 1;
            }
        }
        println!(
            "sphere_point_with_error: {n} points, max |error|/bound {worst:.3}, radial \
             {worst_radial:.3}"
        );
        assert!(worst > 0.0);
    }

    /// The offset: the same bits as the scalar twin; strictly on w's side of every plane
    /// through the error box (f64, true normal m with n = fl(m)); at most d|n_i| + 1 ulp away.
    #[test]
    fn offset_leaves_the_error_box() {
        let mut g = Rng(0x0ff5_e705);
        let (mut n, mut min_margin) = (0usize, f64::INFINITY);
        while n < 150_000 {
            let mut ps = [[0f32; 3]; LANES];
            let mut es = [[0f32; 3]; LANES];
            let mut ns = [[0f32; 3]; LANES];
            let mut ms = [[0f64; 3]; LANES];
            let mut ws = [[0f32; 3]; LANES];
            for l in 0..LANES {
                let s = g.log(-6.0, 7.0);
                ps[l] = [0; 3].map(|_| g.coord(s, 0.0) as f32);
                es[l] = match g.next() % 5 {
                    0 => [0.0; 3],
                    1 => [f32::from_bits(1); 3],
                    _ => [0; 3].map(|_| (g.f() * s * 1e-5) as f32),
                };
                // True unit normal m (axis-aligned a quarter of the time), n = fl(m).
                let m = if g.next().is_multiple_of(4) {
                    let mut a = [0.0; 3];
                    a[(g.next() % 3) as usize] = if g.f() < 0.5 { 1.0 } else { -1.0 };
                    a
                } else {
                    let v = g.v(1.0);
                    let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                    v.map(|x| x / l)
                };
                ms[l] = m;
                ns[l] = m.map(|x| x as f32);
                // w on either side, grazing down to cos 1e-5.
                let side = if g.f() < 0.5 { 1.0 } else { -1.0 };
                let cos = side * g.log(-5.0, 0.0);
                let t = g.v(1.0);
                ws[l] = [0, 1, 2].map(|k| (t[k] + m[k] * cos * 4.0) as f32);
            }
            let (p, e, nn, w) = (gather(&ps), gather(&es), gather(&ns), gather(&ws));
            let po = offset_origin(&p, &e, &nn, &w);
            for l in 0..LANES {
                let got = lanes_of(&po, l);
                let twin = offset_origin_ref(ps[l], es[l], ns[l], ws[l]);
                assert_eq!(got.map(f32::to_bits), twin.map(f32::to_bits));
                let m = ms[l];
                let wside = (0..3).map(|k| ns[l][k] * ws[l][k]).sum::<f32>();
                let sgn = if wside < 0.0 { -1.0 } else { 1.0 };
                // Worst exact point of the box: m·(P - p) up to |m|·err toward w's side.
                let box_reach: f64 = (0..3).map(|k| m[k].abs() * es[l][k] as f64).sum();
                let moved: f64 = (0..3)
                    .map(|k| sgn * m[k] * (got[k] as f64 - ps[l][k] as f64))
                    .sum();
                assert!(
                    moved > box_reach,
                    "origin not past the error box: {moved:e} <= {box_reach:e}"
                );
                if box_reach > 0.0 {
                    min_margin = min_margin.min(moved / box_reach);
                }
                // Not further than d|n_i| + 2 ulps of po_i (the sum's rounding, then the step).
                let d: f64 = (0..3)
                    .map(|k| (ns[l][k].abs() as f64 + 1.0 / 1_048_576.0) * es[l][k] as f64)
                    .sum::<f64>()
                    * (1.0 + 1.0 / 131_072.0)
                    + TINY as f64
                    // d and d·n_i rounded in the subnormal range: absolute, not relative.
                    + 2.0 * f32::from_bits(1) as f64;
                for k in 0..3 {
                    let step = (got[k] as f64 - ps[l][k] as f64).abs();
                    let ulp = (f32::from_bits(got[k].abs().to_bits() + 1) - got[k].abs()) as f64;
                    assert!(
                        step <= d * ns[l][k].abs() as f64 + 2.0 * ulp,
                        "{step:e} {d:e} {ulp:e} p {:?} e {:?} n {:?} got {got:?}",
                        ps[l],
                        es[l],
                        ns[l]
                    );
                }
                n += 1;
            }
        }
        println!("offset_origin: {n} origins, min moved/box reach {min_margin:.4}");
        assert!(min_margin >= 1.0);
    }

    #[test]
    fn offset_adversarial() {
        let z = [0.0f32; 3];
        let up = [0.0, 1.0, 0.0];
        // Exact point, zero error: still moves off the plane (by one float at least).
        let po = offset_origin_ref(z, z, up, up);
        assert!(po[1] > 0.0 && po[0] == 0.0 && po[2] == 0.0);
        let po = offset_origin_ref(z, z, up, [0.0, -1.0, 0.0]);
        assert!(po[1] < 0.0);
        // −0 input steps to the right side too.
        let po = offset_origin_ref([0.0, -0.0, 0.0], z, up, up);
        assert!(po[1] > 0.0);
        // Huge coordinates: at least one ulp in the normal's direction, no inf.
        let big = [3.0e38f32, -3.0e38, 1.0];
        let po = offset_origin_ref(big, z, [0.6, -0.8, 0.0], [1.0, 0.0, 0.0]);
        assert!(po[0] > big[0] && po[1] < big[1] && po[0].is_finite());
        // Non-finite inputs pass through, no panic.
        let po = offset_origin_ref([f32::INFINITY, f32::NAN, 0.0], z, up, up);
        assert!(po[0] == f32::INFINITY && po[1].is_nan());
        // The lanes agree with the twin on these.
        for (p, n, w) in [(z, up, up), (big, [0.6, -0.8, 0.0], [1.0, 0.0, 0.0])] {
            let l = offset_origin(&V3::splat(p), &V3::splat(z), &V3::splat(n), &V3::splat(w));
            assert_eq!(
                lanes_of(&l, LANES - 1).map(f32::to_bits),
                offset_origin_ref(p, z, n, w).map(f32::to_bits)
            );
        }
    }

    /// The scale-aware offset against its scalar twin, bit for bit, on coordinates across
    /// scales (including both sides of the 1/32 switch, zeros of both signs and the largest
    /// finite values) and normals of every sign; and where it moves: each component a fixed
    /// count of ulps (trunc(256 n)) away from zero along n far from the origin, n/65536 within
    /// 1/32 of it.
    #[test]
    fn offset_ray_origin_matches_twin_and_moves_along_n() {
        let mut rng = Rng(0x7762_6f66);
        let mut ps = Vec::new();
        let mut ns = Vec::new();
        for _ in 0..64 * LANES {
            let p: [f32; 3] = core::array::from_fn(|_| {
                let x = match rng.next() % 8 {
                    0 => 0.0,
                    1 => -0.0,
                    2 => (1.0f32 / 32.0) as f64,
                    3 => ((1.0f32 / 32.0).next_down()) as f64,
                    4 => f32::MAX as f64,
                    _ => rng.log(-12.0, 12.0),
                };
                (if rng.next() & 1 == 0 { x } else { -x }) as f32
            });
            let n = rng.v(1.0).map(|x| x as f32);
            ps.push(p);
            ns.push(n);
        }
        for (pc, nc) in ps.chunks(LANES).zip(ns.chunks(LANES)) {
            let o = offset_ray_origin(gather(pc), gather(nc));
            for l in 0..LANES {
                let (p, n) = (pc[l], nc[l]);
                let got = lanes_of(&o, l);
                let twin = offset_ray_origin1(p, n);
                assert_eq!(
                    got.map(f32::to_bits),
                    twin.map(f32::to_bits),
                    "p {p:?} n {n:?}"
                );
                for k in 0..3 {
                    let (x, y) = (p[k], got[k]);
                    if x.abs() < 1.0 / 32.0 {
                        // n/65536 is exact (a power of two), so only the sum rounds.
                        assert_eq!(y, x + n[k] / 65536.0, "near origin: {x} {n:?}");
                    } else {
                        let steps = (256.0 * n[k]) as i32;
                        let moved = y.to_bits() as i64 - x.to_bits() as i64;
                        let sign = if x < 0.0 { -1 } else { 1 };
                        assert_eq!(moved, (sign * steps) as i64, "ulps: {x} {n:?}");
                        if steps != 0 && y.is_finite() {
                            assert_eq!(y > x, n[k] > 0.0, "not along n: {x} -> {y}, n {n:?}");
                        }
                    }
                }
            }
        }
    }
}
