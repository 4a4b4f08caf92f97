//! Scalar f64 twins of [`crate::shape_planar`]: the same rules (open interval (tmin, tmax),
//! NaN/inf rays miss, closed shapes, the box's parallel-axis rule, the polygon's half-open
//! crossing rule), computed in f64 from the f32 inputs widened exactly. Written for clarity:
//! every result is the f64 evaluation of the exact formula, with relative error of a few
//! 2^-53 (see the tests for how that enters the tolerances).
//!
//! Each returns `Some((t, part))` for a hit, `None` for a miss. A distance beyond `f32::MAX`
//! is a miss, as in the kernels (there it rounds to ±inf, which the open interval excludes).

use crate::shape_planar::point_in_polygon;

/// `t` in the open (tmin, tmax) and representable as a finite f32.
fn in_interval(t: f64, tmin: f64, tmax: f64) -> bool {
    t > tmin && t < tmax && t.abs() <= f32::MAX as f64
}

fn finite(o: [f64; 3], d: [f64; 3]) -> bool {
    o.iter().chain(d.iter()).all(|x| x.is_finite())
}

/// Distance to z = 0 when it lies in the open (tmin, tmax).
fn plane_t(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Option<f64> {
    if !finite(o, d) || d[2] == 0.0 {
        return None;
    }
    let t = -o[2] / d[2];
    in_interval(t, tmin, tmax).then_some(t)
}

/// Twin of [`crate::shape_planar::plane_hit`].
pub fn plane_hit_ref(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Option<(f64, u32)> {
    plane_t(o, d, tmin, tmax).map(|t| (t, 0))
}

/// Twin of [`crate::shape_planar::disk_hit`]: closed unit disk in z = 0.
pub fn disk_hit_ref(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Option<(f64, u32)> {
    let t = plane_t(o, d, tmin, tmax)?;
    let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
    (x * x + y * y <= 1.0).then_some((t, 0))
}

/// Twin of [`crate::shape_planar::box_hit`]: closed box [−1, 1]³, faces 0 −x, 1 +x, 2 −y,
/// 3 +y, 4 −z, 5 +z. A parallel axis (`d_a = 0`) imposes nothing when `|o_a| ≤ 1` and misses
/// otherwise; ties go to the lowest axis; the entry if it is in (tmin, tmax), else the exit.
pub fn box_hit_ref(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Option<(f64, u32)> {
    let (tn, fnear, tf, ffar) = box_interval_ref(o, d)?;
    if tn > tf {
        return None;
    }
    let (t, face) = if tn > tmin { (tn, fnear) } else { (tf, ffar) };
    in_interval(t, tmin, tmax).then_some((t, face))
}

/// The box's slab interval for the whole line: `(t_near, near face, t_far, far face)`, or
/// `None` when the ray is not finite or a parallel axis misses. The interval may be empty
/// (`t_near > t_far`: the line misses the box). With every direction component 0 inside the
/// box: `(−inf, 0, +inf, 0)`.
pub fn box_interval_ref(o: [f64; 3], d: [f64; 3]) -> Option<(f64, u32, f64, u32)> {
    if !finite(o, d) {
        return None;
    }
    let (mut tn, mut fnear) = (f64::NEG_INFINITY, 0u32);
    let (mut tf, mut ffar) = (f64::INFINITY, 0u32);
    for a in 0..3 {
        let fm = 2 * a as u32;
        let (near, far, nf, ff) = if d[a] == 0.0 {
            if o[a].abs() <= 1.0 {
                continue;
            }
            return None;
        } else if d[a] > 0.0 {
            ((-1.0 - o[a]) / d[a], (1.0 - o[a]) / d[a], fm, fm + 1)
        } else {
            ((1.0 - o[a]) / d[a], (-1.0 - o[a]) / d[a], fm + 1, fm)
        };
        if near > tn {
            (tn, fnear) = (near, nf);
        }
        if far < tf {
            (tf, ffar) = (far, ff);
        }
    }
    Some((tn, fnear, tf, ffar))
}

/// Twin of [`crate::shape_planar::polygon_hit`]: polygon in z = 0, even-odd rule.
pub fn polygon_hit_ref(
    o: [f64; 3],
    d: [f64; 3],
    tmin: f64,
    tmax: f64,
    xs: &[f64],
    ys: &[f64],
) -> Option<(f64, u32)> {
    let t = plane_t(o, d, tmin, tmax)?;
    let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
    point_in_polygon(x, y, xs, ys).then_some((t, 0))
}

/// Twin of [`crate::shape_planar::box_normal`] for one part.
pub fn box_normal_ref(part: u32) -> [f64; 3] {
    let mut n = [0.0; 3];
    if part < 6 {
        n[(part / 2) as usize] = if part % 2 == 1 { 1.0 } else { -1.0 };
    }
    n
}
