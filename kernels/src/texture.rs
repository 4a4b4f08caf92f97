//! Texture kernels: a colour as a function of the surface's (u, v), per lane.

use crate::lanes::V3;
use crate::simd::{Vb, Vf};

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
