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
/// (u·w, v·h) (both taps equal, weights zero). Each index goes through `wrap_index`, columns
/// with `wrap[0]` and rows with `wrap[1]` (glTF's `wrapS` and `wrapT` may differ).
#[inline(always)]
pub fn bitmap_taps(u: Vf, v: Vf, w: Vf, h: Vf, wrap: [Vu; 2], nearest: Vb) -> Taps {
    let half = nearest.select(Vf::splat(0.0), Vf::splat(0.5));
    let zero = Vf::splat(0.0);
    let axis = |t: Vf, n: Vf, wrap: Vu| {
        let pos = t.mul_add(n, -half);
        let f = pos.floor();
        let wt = nearest.select(zero, pos - f);
        let i0 = wrap_index(f, n, wrap);
        let i1 = nearest.select(i0, wrap_index(f + Vf::splat(1.0), n, wrap));
        let to_u = |x: Vf| i_as_u(x.trunc_int());
        ([to_u(i0), to_u(i1)], wt)
    };
    let (x, wx) = axis(u, w, wrap[0]);
    let (y, wy) = axis(v, h, wrap[1]);
    Taps { x, y, wx, wy }
}

/// The side of the next mip level of an `n`-texel side: max(1, ⌊n/2⌋). Odd sides shrink by
/// a little more than 2 (`box_taps` spreads each output texel over up to three inputs).
#[inline(always)]
pub fn mip_side(n: u32) -> u32 {
    (n / 2).max(1)
}

/// The 1-D box filter from an `n`-texel axis to `m = mip_side(n)` texels: output texel `i`
/// covers the input interval [i·n/m, (i + 1)·n/m) (so a 2×2 box for even n, and for odd n a
/// box of width n/m = 2 + 1/m across three texels), each input texel weighted by its overlap.
/// Returns the first input texel j0 and the overlaps of texels j0, j0 + 1, j0 + 2 in units
/// of 1/m texel (integers, exact): weight k is `num[k] / n` (they sum to n). Unused taps have
/// overlap 0 (and may lie past the axis: their index must not be read).
#[inline]
pub fn box_taps(n: u32, i: u32) -> (u32, [u32; 3]) {
    let m = mip_side(n) as u64;
    let (n64, i64_) = (n as u64, i as u64);
    // Scaled by m: the interval is [i·n, (i + 1)·n), texel j is [j·m, (j + 1)·m).
    let (s, e) = (i64_ * n64, (i64_ + 1) * n64);
    let j0 = s / m;
    let mut num = [0u32; 3];
    for (k, w) in num.iter_mut().enumerate() {
        let j = j0 + k as u64;
        let (a, b) = (j * m, (j + 1) * m);
        let lo = a.max(s);
        let hi = b.min(e);
        if hi > lo && j < n64 {
            *w = (hi - lo) as u32;
        }
    }
    (j0 as u32, num)
}

/// The trilinear lookup's two levels at level of detail `lambda` in a pyramid of `levels`
/// levels (≥ 1): λ clamped to [0, levels − 1] (NaN and −∞ to 0: a zero-width footprint is
/// the base level), level l0 = ⌊λ⌋, l1 = min(l0 + 1, levels − 1) and the weight t = λ − l0
/// of l1 (the value is (1 − t)·bilinear(l0) + t·bilinear(l1)).
#[inline(always)]
pub fn mip_select(lambda: Vf, levels: Vf) -> (Vu, Vu, Vf) {
    let zero = Vf::splat(0.0);
    let top = levels - Vf::splat(1.0);
    // `max` returns the other operand for NaN.
    let l = lambda.max(zero).min(top);
    let f = l.floor();
    let t = l - f;
    let l1 = (f + Vf::splat(1.0)).min(top);
    let to_u = |x: Vf| i_as_u(x.trunc_int());
    (to_u(f), to_u(l1), t)
}

/// The ray-cone level of detail (Akenine-Möller et al. 2019, "Texture Level of Detail
/// Strategies for Real-Time Ray Tracing", Ray Tracing Gems ch. 20, eq. 34):
/// λ = Δ + log2(|w| / |cos|), with `delta` the triangle's and texture's Δ0 = ½·log2(texel
/// area / world area), `w` the cone's width at the hit and `cos` = n·d. A zero width gives
/// −∞ (the base level after `mip_select`); a zero cosine +∞ (the coarsest).
#[inline(always)]
pub fn cone_lambda(delta: Vf, w: Vf, cos: Vf) -> Vf {
    let r = w.abs() / cos.abs();
    delta + r.ln() * Vf::splat(std::f32::consts::LOG2_E)
}
