//! Scalar references for the ray/triangle kernels ([`crate::triangle`], [`crate::watertight`]).
//!
//! Two tools, for two questions:
//!
//! * [`tri_ref`] / [`tri_ref64`]: the intersection in f64 (t, u, v), from the edge functions
//!   `E_i = d · ((v_j - o) × (v_k - o))` (Plücker form; `E_i` is proportional to the
//!   barycentric weight of `v_i`). Used for the *values* (t, u, v) the kernels are compared with.
//!   Each f64 quantity carries a relative error of at most about γ₁₀(f64) ≈ 1.1e-15 of its
//!   absolute-value polynomial, negligible beside the f32 kernels' bounds; the tests add it.
//! * [`triple_sign_exact`] and [`tri_exact`]: the *exact* sign of a scalar triple product
//!   `a · (b × c)` whose vectors are exact sums of f32 vectors (so `v0 + e1` or `v - o` need not
//!   be rounded). Used to classify hit/miss without any tolerance: which side of each edge the
//!   ray's line passes, whether the triangle is exactly degenerate, whether t > 0.
//!
//! What is exact and what is not: the product of two f32 values is exact in f64 (24 + 24 ≤ 53
//! significand bits), so a 2-D edge function `ax·by - ay·bx` of f32 inputs has an exactly
//! signed f64 result (one correctly rounded subtraction of two exact products: zero iff equal,
//! and sign-correct) — that is [`edge2_sign_exact`], the same fact the watertight kernel's f64
//! fallback relies on. A 3-D triple product has products of three factors (72 bits) and
//! differences of f32 values (up to 24 + exponent-gap bits), which f64 does not hold. So
//! [`triple_sign_exact`] uses expansion arithmetic (Shewchuk, "Adaptive Precision
//! Floating-Point Arithmetic and Fast Robust Geometric Predicates", 1997: Two-Sum, Two-Product
//! via FMA, Grow-Expansion): every value is kept as an unevaluated sum of non-overlapping f64
//! terms, so nothing is rounded. It is exact for all finite f32 inputs: the largest product is
//! below (6.8e38)³·6 ≈ 2e117 (no overflow) and the smallest non-zero term is above
//! 2^(-149·3 - 106·2) = 2^-659 (no underflow below f64's 2^-1022 normal range).

/// The three-vector scalar triple product sign's inputs: each vector is the exact sum of the
/// listed f32 vectors (negate a vector to subtract it: f32 negation is exact).
pub type VecSum<'a> = &'a [[f32; 3]];

/// f64 intersection of the ray `o + t·d`, `t` in the open interval (tmin, tmax), with the
/// triangle (v0, v1, v2), from f32 inputs. Returns (t, u, v), u and v the barycentric weights
/// of v1 and v2. Two-sided; a triangle with zero f64 determinant misses.
pub fn tri_ref(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    v0: [f32; 3],
    v1: [f32; 3],
    v2: [f32; 3],
) -> Option<(f64, f64, f64)> {
    tri_ref64(
        f64v(o),
        f64v(d),
        tmin as f64,
        tmax as f64,
        f64v(v0),
        f64v(v1),
        f64v(v2),
    )
}

/// Like [`tri_ref`] with the triangle given as v0 and edges e1, e2 (as the Möller–Trumbore
/// kernels take it): the vertices `v0 + e1`, `v0 + e2` are formed in f64, exactly unless the
/// exponents of v0 and the edge differ by more than 29 (then correctly rounded to f64).
pub fn tri_ref_edges(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
) -> Option<(f64, f64, f64)> {
    let (a, b, c) = edge_vertices(v0, e1, e2);
    tri_ref64(f64v(o), f64v(d), tmin as f64, tmax as f64, a, b, c)
}

/// The f64 vertices (v0, v0 + e1, v0 + e2).
pub fn edge_vertices(v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let a = f64v(v0);
    let b = add(a, f64v(e1));
    let c = add(a, f64v(e2));
    (a, b, c)
}

/// The f64 quantities of one ray/triangle pair: the edge functions, their sum, and t.
#[derive(Clone, Copy, Debug)]
pub struct RefTri {
    /// `E_i = d · ((v_j - o) × (v_k - o))`, (i, j, k) cyclic: proportional to the weight of v_i.
    pub e: [f64; 3],
    /// `E_0 + E_1 + E_2 = d · ((v1 - v0) × (v2 - v0))` (computed from the edges, not summed).
    pub s: f64,
    /// The ray parameter of the plane crossing (NaN when `s == 0`).
    pub t: f64,
    /// Barycentric weights of v1 and v2 (NaN when `s == 0`).
    pub u: f64,
    pub v: f64,
}

/// The f64 edge functions and plane crossing of a ray and a triangle (no range test).
pub fn tri_terms64(o: [f64; 3], d: [f64; 3], v0: [f64; 3], v1: [f64; 3], v2: [f64; 3]) -> RefTri {
    let a = sub(v0, o);
    let b = sub(v1, o);
    let c = sub(v2, o);
    let e = [
        dot(d, cross(b, c)),
        dot(d, cross(c, a)),
        dot(d, cross(a, b)),
    ];
    let s = dot(d, cross(sub(v1, v0), sub(v2, v0)));
    let (u, v) = (e[1] / s, e[2] / s);
    let w = 1.0 - u - v;
    // On the line, P - o = w·a + u·b + v·c = t·d, so t = (P - o)·d / d·d: a convex
    // combination of the vertices' distances along d (well conditioned once u, v are known).
    let t = (w * dot(a, d) + u * dot(b, d) + v * dot(c, d)) / dot(d, d);
    RefTri { e, s, t, u, v }
}

/// f64 intersection (see [`tri_ref`]) from f64 inputs.
pub fn tri_ref64(
    o: [f64; 3],
    d: [f64; 3],
    tmin: f64,
    tmax: f64,
    v0: [f64; 3],
    v1: [f64; 3],
    v2: [f64; 3],
) -> Option<(f64, f64, f64)> {
    let r = tri_terms64(o, d, v0, v1, v2);
    if r.s == 0.0 || !r.s.is_finite() {
        return None;
    }
    let inside = r.e.iter().all(|&x| x * r.s.signum() >= 0.0);
    (inside && r.t > tmin && r.t < tmax).then_some((r.t, r.u, r.v))
}

/// Exact sign (-1, 0, 1) of the 2-D edge function `ax·by - ay·bx` for f32 inputs: both
/// products are exact in f64, and one correctly rounded subtraction keeps the sign.
pub fn edge2_sign_exact(ax: f32, ay: f32, bx: f32, by: f32) -> i32 {
    let x = ax as f64 * by as f64 - ay as f64 * bx as f64;
    sign(x)
}

/// Exact sign (-1, 0, 1) of `a · (b × c)`, each vector the exact sum of its f32 vectors.
pub fn triple_sign_exact(a: VecSum, b: VecSum, c: VecSum) -> i32 {
    let a = exact_vec(a);
    let b = exact_vec(b);
    let c = exact_vec(c);
    let mut acc = Expansion::default();
    for (i, ai) in a.iter().enumerate() {
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        // a_i · (b_j c_k - b_k c_j)
        let bc = b[j].mul(&c[k]).sub(&b[k].mul(&c[j]));
        acc = acc.add(&ai.mul(&bc));
    }
    acc.sign()
}

/// Exact classification of a ray and a triangle whose vertices are exact sums of f32 vectors.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TriExact {
    /// Signs of the edge functions E_0, E_1, E_2 (see [`RefTri::e`]).
    pub e: [i32; 3],
    /// Sign of `d · ((v1 - v0) × (v2 - v0))`: 0 iff the ray is parallel to the triangle's
    /// plane or the triangle is degenerate.
    pub s: i32,
    /// Sign of t (0 when the plane contains the origin or `s == 0`).
    pub t: i32,
}

impl TriExact {
    /// The ray's line meets the closed triangle at a single point.
    pub fn line_hits(&self) -> bool {
        self.s != 0 && self.e.iter().all(|&x| x * self.s >= 0)
    }

    /// The line meets the triangle exactly on an edge or a vertex.
    pub fn on_boundary(&self) -> bool {
        self.line_hits() && self.e.contains(&0)
    }

    /// A hit in exact arithmetic with tmin = 0, tmax = ∞.
    pub fn hits_forward(&self) -> bool {
        self.line_hits() && self.t > 0
    }
}

/// Exact classification of the ray (o, d) against the triangle (v0, v1, v2), each vertex the
/// exact sum of its f32 vectors (e.g. `&[v0, e1]` for `v0 + e1` unrounded).
pub fn tri_exact(o: [f32; 3], d: [f32; 3], v0: VecSum, v1: VecSum, v2: VecSum) -> TriExact {
    let no = neg(o);
    let rel = |v: VecSum| -> Vec<[f32; 3]> {
        let mut r = v.to_vec();
        r.push(no);
        r
    };
    let diff = |p: VecSum, q: VecSum| -> Vec<[f32; 3]> {
        let mut r = p.to_vec();
        r.extend(q.iter().map(|&x| neg(x)));
        r
    };
    let (a, b, c) = (rel(v0), rel(v1), rel(v2));
    let dd = [d];
    let e = [
        triple_sign_exact(&dd, &b, &c),
        triple_sign_exact(&dd, &c, &a),
        triple_sign_exact(&dd, &a, &b),
    ];
    let (e1, e2) = (diff(v1, v0), diff(v2, v0));
    let s = triple_sign_exact(&dd, &e1, &e2);
    // t = ((v0 - o) · n) / (d · n), n = e1 × e2
    let t = triple_sign_exact(&a, &e1, &e2) * s;
    TriExact { e, s, t }
}

// ---- expansion arithmetic (Shewchuk 1997) ----

/// An exact value as a sum of non-overlapping f64 terms, increasing in magnitude, no zeros.
#[derive(Clone, Debug, Default)]
struct Expansion(Vec<f64>);

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    // f64::mul_add is a fused multiply-add on every target (software if need be): exact error.
    (p, a.mul_add(b, -p))
}

impl Expansion {
    /// Grow-Expansion: add one f64 exactly.
    fn grow(&mut self, b: f64) {
        if b == 0.0 {
            return;
        }
        let mut q = b;
        let mut out = Vec::with_capacity(self.0.len() + 1);
        for &x in &self.0 {
            let (s, e) = two_sum(q, x);
            if e != 0.0 {
                out.push(e);
            }
            q = s;
        }
        if q != 0.0 {
            out.push(q);
        }
        self.0 = out;
    }

    fn from_terms(t: impl IntoIterator<Item = f64>) -> Self {
        let mut e = Self::default();
        for x in t {
            e.grow(x);
        }
        e
    }

    fn add(&self, o: &Self) -> Self {
        let mut e = self.clone();
        for &x in &o.0 {
            e.grow(x);
        }
        e
    }

    fn sub(&self, o: &Self) -> Self {
        let mut e = self.clone();
        for &x in &o.0 {
            e.grow(-x);
        }
        e
    }

    fn mul(&self, o: &Self) -> Self {
        let mut e = Self::default();
        for &a in &self.0 {
            for &b in &o.0 {
                let (p, r) = two_prod(a, b);
                e.grow(r);
                e.grow(p);
            }
        }
        e
    }

    /// The sign of the largest term is the sign of the sum (terms do not overlap).
    fn sign(&self) -> i32 {
        self.0.last().map_or(0, |&x| sign(x))
    }
}

fn exact_vec(v: VecSum) -> [Expansion; 3] {
    core::array::from_fn(|i| Expansion::from_terms(v.iter().map(|p| p[i] as f64)))
}

fn sign(x: f64) -> i32 {
    if x > 0.0 {
        1
    } else if x < 0.0 {
        -1
    } else {
        0
    }
}

// ---- small f64 vector helpers ----

/// f32 vector to f64 (exact).
pub fn f64v(a: [f32; 3]) -> [f64; 3] {
    [a[0] as f64, a[1] as f64, a[2] as f64]
}

fn neg(a: [f32; 3]) -> [f32; 3] {
    [-a[0], -a[1], -a[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_sign_sees_what_f64_rounds_away() {
        // a·(b×c) with b×c = (1e-30-ish residue): b and c nearly parallel; f64 loses it.
        let a = [[1.0f32, 0.0, 0.0]];
        let b = [[0.0f32, 1.0, 3.0e7]];
        let c = [[0.0f32, 1.0, 3.0e7], [0.0, 0.0, 1.0]];
        // b×c x-component = 1·(3e7 + 1) - 3e7·1 = 1 > 0
        assert_eq!(triple_sign_exact(&a, &b, &c), 1);
        assert_eq!(triple_sign_exact(&a, &c, &b), -1);
        assert_eq!(triple_sign_exact(&a, &b, &b), 0);
        assert_eq!(edge2_sign_exact(3.0, 1.0, 6.0, 2.0), 0);
        assert_eq!(
            edge2_sign_exact(16777215.0, 16777213.0, 16777214.0, 16777212.0),
            -1
        );
    }

    #[test]
    fn reference_hits_a_unit_triangle() {
        let (t, u, v) = tri_ref(
            [0.25, 0.5, 1.0],
            [0.0, 0.0, -2.0],
            0.0,
            f32::INFINITY,
            [0.0; 3],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0],
        )
        .expect("hit");
        assert_eq!((t, u, v), (0.5, 0.25, 0.5));
        let x = tri_exact(
            [0.0, 0.0, 1.0],
            [0.0, 0.0, -1.0],
            &[[0.0; 3]],
            &[[1.0, 0.0, 0.0]],
            &[[0.0, 1.0, 0.0]],
        );
        assert!(x.on_boundary() && x.hits_forward());
    }
}

/// Scalar f32 twin of [`crate::triangle::mt_deferred`] (bit-identical: the same operations in
/// the same order, fused exactly where the lane kernel fuses): Some((tt, uu, vv, det)) for a
/// hit, t = tt/det, u = uu/det, v = vv/det.
pub fn mt_deferred1(r: &crate::lanes::Ray1, tri: &crate::triangle::MtRecord) -> Option<[f32; 4]> {
    use crate::triangle::{cross1, dot1, sub1, MT_EDGE_SLACK};
    let [p0, e1, e2, n] = *tri;
    let det = dot1(r.d, n);
    let a = sub1(p0, r.o);
    let k = cross1(a, r.d);
    let uu = dot1(e2, k);
    let vv = -dot1(e1, k);
    let tt = dot1(a, n);
    // Multiply by sign(det): a sign-bit flip, as the lane kernel's `^ sgn`.
    let flip = |x: f32| f32::from_bits(x.to_bits() ^ (det.to_bits() & 0x8000_0000));
    let (us, vs, ts) = (flip(uu), flip(vv), flip(tt));
    let ad = det.abs();
    let lo = -MT_EDGE_SLACK * ad;
    let hi = (1.0 + MT_EDGE_SLACK) * ad;
    let hit =
        us >= lo && vs >= lo && us + vs <= hi && ad > 0.0 && ts > r.tmin * ad && ts < r.tmax * ad;
    hit.then_some([tt, uu, vv, det])
}

/// The quantities of [`crate::triangle::mt_deferred`]'s decision for f32 inputs, evaluated in
/// f64 from the exact n = e1 × e2 (each within about 2^-50 relative of its absolute-value
/// polynomial; the f32 kernel's bounds are γ5..γ6 ≈ 2^-21.7 of the same polynomials).
#[derive(Clone, Copy, Debug)]
pub struct MtDeferredRef {
    /// d · n.
    pub det: f64,
    /// U = e2 · k, V = −e1 · k, k = (p0 − o) × d.
    pub uu: f64,
    pub vv: f64,
    /// T = (p0 − o) · n.
    pub tt: f64,
    /// Whether the exact decision (on these values) is a hit: σU ≥ −s|det|, σV ≥ −s|det|,
    /// σ(U + V) ≤ (1 + s)|det|, det ≠ 0, tmin < T/det < tmax (σ = sign det, s the slack).
    pub hit: bool,
}

/// f64 twin of [`crate::triangle::mt_deferred`]'s decision (see [`MtDeferredRef`]); the
/// triangle is given as p0 and edges e1, e2, like the kernel's record without n.
pub fn mt_deferred_ref(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    p0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
) -> MtDeferredRef {
    let s = crate::triangle::MT_EDGE_SLACK as f64;
    let (o, d, p0, e1, e2) = (f64v(o), f64v(d), f64v(p0), f64v(e1), f64v(e2));
    let n = cross(e1, e2);
    let det = dot(d, n);
    let a = sub(p0, o);
    let k = cross(a, d);
    let uu = dot(e2, k);
    let vv = -dot(e1, k);
    let tt = dot(a, n);
    let sg = det.signum();
    let ad = det.abs();
    let t = tt / det;
    let hit = det != 0.0
        && sg * uu >= -s * ad
        && sg * vv >= -s * ad
        && sg * (uu + vv) <= (1.0 + s) * ad
        && t > tmin as f64
        && t < tmax as f64;
    MtDeferredRef {
        det,
        uu,
        vv,
        tt,
        hit,
    }
}
