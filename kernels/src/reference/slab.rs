//! f64 reference for the slab test ([`crate::slab`]): Kay & Kajiya's slabs computed in f64
//! from the f32 inputs, dividing by the direction (no reciprocal), with a zero direction
//! component handled explicitly per axis (inside the closed slab: no constraint; outside:
//! miss), so no infinity or NaN arises from `1/0`.
//!
//! Precision: `b - o` of two f32 values and one division in f64 err by at most
//! `γ(2) ≈ 2^-52` relative (f64 unit roundoff `2^-53`), far below the f32 kernel's `γ(3)`, so
//! the tests treat this as exact up to that term.

/// The slab interval `(tnear, tfar)` of the ray clipped to `[tmin, tmax]`, before deciding
/// hit or miss: `None` when the box is empty (`bmin > bmax` or NaN on some axis) or a
/// zero-direction axis has its origin outside the closed slab (a miss by any margin).
/// Otherwise `Some((tnear, tfar))`; the box is hit iff `tnear <= tfar`, and `tnear - tfar`
/// says how far a miss is from touching.
pub fn slab_ref_interval(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    bmin: [f32; 3],
    bmax: [f32; 3],
) -> Option<(f64, f64)> {
    let mut tnear = tmin as f64;
    let mut tfar = tmax as f64;
    for a in 0..3 {
        let (lo, hi, oa, da) = (bmin[a] as f64, bmax[a] as f64, o[a] as f64, d[a] as f64);
        if lo > hi || lo.is_nan() || hi.is_nan() {
            return None;
        }
        if da == 0.0 {
            // Parallel to the slab: a ray in a face plane counts as inside (closed slab).
            if oa < lo || oa > hi {
                return None;
            }
            continue;
        }
        let t_lo = (lo - oa) / da;
        let t_hi = (hi - oa) / da;
        let (near, far) = if da > 0.0 { (t_lo, t_hi) } else { (t_hi, t_lo) };
        tnear = tnear.max(near);
        tfar = tfar.min(far);
    }
    Some((tnear, tfar))
}

/// The exact (to f64 rounding) slab test: `Some((tnear, tfar))` when the ray's interval in the
/// box overlaps `[tmin, tmax]` (touching counts), with `tnear = max(tmin, entry)` and
/// `tfar = min(tmax, exit)`; `None` otherwise.
pub fn slab_ref(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    bmin: [f32; 3],
    bmax: [f32; 3],
) -> Option<(f64, f64)> {
    slab_ref_interval(o, d, tmin, tmax, bmin, bmax).filter(|&(n, f)| n <= f)
}
