//! Texture kernels: a colour as a function of the surface's (u, v), per lane.

use crate::lanes::V3;
use crate::simd::{i_as_u, mask_f, Vb, Vf, Vu};

/// A 2-D affine map per lane: (u, v) ↦ (r0·(u, v, 1), r1·(u, v, 1)).
#[derive(Clone, Copy, Debug)]
pub struct UvMap {
    pub r0: [Vf; 3],
    pub r1: [Vf; 3],
}

impl UvMap {
    #[inline(always)]
    pub fn apply(&self, u: Vf, v: Vf) -> (Vf, Vf) {
        let row = |r: &[Vf; 3]| r[0].mul_add(u, r[1].mul_add(v, r[2]));
        (row(&self.r0), row(&self.r1))
    }
}

/// Mitsuba 3's `checkerboard`: with (u', v') = map(u, v), `c0` where frac(u') > ½ and
/// frac(v') > ½ agree (both or neither), `c1` elsewhere (frac(x) = x − ⌊x⌋). Lanes outside
/// `m` return `c1`.
#[inline(always)]
pub fn checkerboard(u: Vf, v: Vf, map: &UvMap, c0: &V3, c1: &V3, m: Vb) -> V3 {
    let (su, sv) = map.apply(u, v);
    let half = Vf::splat(0.5);
    let hu = (su - su.floor()).simd_gt(half);
    let hv = (sv - sv.floor()).simd_gt(half);
    // Equal masks: both all-ones or both zero, so their xor is zero.
    let same = !(hu ^ hv) & m;
    V3::select(same, *c0, *c1)
}

/// `bitmap_taps` wrap modes (Mitsuba's `wrap_mode`).
pub const WRAP_REPEAT: u32 = 0;
pub const WRAP_MIRROR: u32 = 1;
pub const WRAP_CLAMP: u32 = 2;

/// The texels an image lookup reads, per lane: columns `x[0]`, `x[1]` and rows `y[0]`, `y[1]`
/// (each in `0..width` / `0..height`), and the weights of the second column and row: the
/// value is (1 − wy)·((1 − wx)·T(x0, y0) + wx·T(x1, y0)) + wy·((1 − wx)·T(x0, y1) + wx·T(x1, y1)).
/// Row 0 is the image's first (top) row.
#[derive(Clone, Copy, Debug)]
pub struct Taps {
    pub x: [Vu; 2],
    pub y: [Vu; 2],
    pub wx: Vf,
    pub wy: Vf,
}

/// An integer-valued coordinate `i` wrapped into `0..n` (`n` ≥ 1, an integer below 2²⁴).
/// Exact for |i| < 2²⁴; beyond (where f32 no longer tells texels apart), NaN or ±∞, some
/// index in range.
#[inline(always)]
pub fn wrap_index(i: Vf, n: Vf, wrap: Vu) -> Vf {
    let zero = Vf::splat(0.0);
    let mirror = mask_f(wrap.simd_eq(Vu::splat(WRAP_MIRROR)));
    let clamp = mask_f(wrap.simd_eq(Vu::splat(WRAP_CLAMP)));
    // Repeat has period n, mirror 2n (then folded back): r = i − p·⌊i/p⌋, which the rounded
    // quotient may leave one period out; one correction each way makes it exact.
    let p = mirror.select(n + n, n);
    let mut r = i - p * (i / p).floor();
    r = r.simd_lt(zero).select(r + p, r);
    r = r.simd_ge(p).select(r - p, r);
    r = (mirror & r.simd_ge(n)).select(p - Vf::splat(1.0) - r, r);
    r = clamp.select(i, r);
    // `max` returns the other operand for NaN: every lane lands in 0..n.
    r.max(zero).min(n - Vf::splat(1.0))
}

/// Mitsuba 3's `bitmap` addressing at (u, v) (already through `to_uv`) in a `w`×`h` image:
/// texel (i, j) has its centre at ((i + ½)/w, (j + ½)/h) and row 0 at v = 0. Bilinear lanes
/// read the four texels around (u·w − ½, v·h − ½); `nearest` lanes the one texel holding
/// (u·w, v·h) (both taps equal, weights zero). Each index goes through `wrap_index`.
#[inline(always)]
pub fn bitmap_taps(u: Vf, v: Vf, w: Vf, h: Vf, wrap: Vu, nearest: Vb) -> Taps {
    let half = nearest.select(Vf::splat(0.0), Vf::splat(0.5));
    let zero = Vf::splat(0.0);
    let axis = |t: Vf, n: Vf| {
        let pos = t.mul_add(n, -half);
        let f = pos.floor();
        let wt = nearest.select(zero, pos - f);
        let i0 = wrap_index(f, n, wrap);
        let i1 = nearest.select(i0, wrap_index(f + Vf::splat(1.0), n, wrap));
        let to_u = |x: Vf| i_as_u(x.trunc_int());
        ([to_u(i0), to_u(i1)], wt)
    };
    let (x, wx) = axis(u, w);
    let (y, wy) = axis(v, h);
    Taps { x, y, wx, wy }
}
