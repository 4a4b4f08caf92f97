//! Twins of `offset.rs`: the exact points the error bounds are about, in f64, and scalar f32
//! twins of the two offsets (same operations, same fusing, so the bits agree).
//!
//! Precision statement: the inputs are f32, so v_k − v0 is exact in f64 (24-bit operands whose
//! exponents differ by < 29), b·e has ≤ 49 significant bits (exact), and each point below is
//! rounded ≤ 2 times in f64: relative error ≤ 2^-52 of the terms' magnitudes, 2^28 times below
//! the f32 bounds being checked.

use crate::triangle::fmadd1;

/// The exact (to f64 rounding) point v0 + b1 (v1 − v0) + b2 (v2 − v0) for the given f32 inputs.
pub fn triangle_point_ref(v0: [f32; 3], v1: [f32; 3], v2: [f32; 3], b1: f32, b2: f32) -> [f64; 3] {
    core::array::from_fn(|k| {
        let a = v0[k] as f64;
        a + b1 as f64 * (v1[k] as f64 - a) + b2 as f64 * (v2[k] as f64 - a)
    })
}

/// The exact o + t d (one f64 rounding of an exact product, then one of the sum).
pub fn ray_point_ref(o: [f32; 3], d: [f32; 3], t: f32) -> [f64; 3] {
    core::array::from_fn(|k| o[k] as f64 + t as f64 * d[k] as f64)
}

/// The point c + r q/|q| of the exact sphere (centre c, radius r) along q (a direction given in
/// f32, e.g. the computed p − c).
pub fn sphere_project_ref(q: [f32; 3], c: [f32; 3], r: f32) -> [f64; 3] {
    let q = q.map(|x| x as f64);
    let l = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
    core::array::from_fn(|k| c[k] as f64 + r as f64 * q[k] / l)
}

/// Signed distance of p from the plane through the three f32 vertices (f64 normal from the
/// exact edge differences).
pub fn plane_distance_ref(v: [[f32; 3]; 3], p: [f32; 3]) -> f64 {
    let d = |a: [f32; 3], b: [f32; 3]| -> [f64; 3] {
        core::array::from_fn(|k| a[k] as f64 - b[k] as f64)
    };
    let (e1, e2, q) = (d(v[1], v[0]), d(v[2], v[0]), d(p, v[0]));
    let n = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
    ((q[0] * n[0] + q[1] * n[1] + q[2] * n[2]) / l).abs()
}

/// Scalar f32 twin of `offset::offset_origin` (bit-identical: same operation order and fusing).
pub fn offset_origin_ref(p: [f32; 3], err: [f32; 3], n: [f32; 3], w: [f32; 3]) -> [f32; 3] {
    let eta = 1.0 / 1_048_576.0f32;
    let an = n.map(|x| x.abs() + eta);
    let dot = |a: [f32; 3], b: [f32; 3]| fmadd1(a[0], b[0], fmadd1(a[1], b[1], a[2] * b[2]));
    let mut d = fmadd1(dot(an, err), 1.0 + 1.0 / 262_144.0, f32::from_bits(8));
    if dot(n, w) < 0.0 {
        d = -d;
    }
    core::array::from_fn(|k| {
        let off = n[k] * d;
        let po = p[k] + off;
        if !po.is_finite() || off == 0.0 || off.is_nan() {
            po
        } else {
            // The neighbouring float away from the surface (f32::next_up is newer than the MSRV).
            let x = po + 0.0;
            let away = (x > 0.0) == (off > 0.0);
            if x == 0.0 {
                f32::from_bits(1).copysign(off)
            } else if away {
                f32::from_bits(x.to_bits() + 1)
            } else {
                f32::from_bits(x.to_bits() - 1)
            }
        }
    })
}

/// Scalar f32 twin of `offset::offset_ray_origin` (Wächter & Binder's scale-aware step),
/// bit-identical for |n_k| < 2^23 (beyond, the lanes' `trunc_int` and `as i32` saturate
/// differently; unit normals are far inside). Also what `luch bench` spawns its secondary
/// rays with.
pub fn offset_ray_origin1(p: [f32; 3], n: [f32; 3]) -> [f32; 3] {
    core::array::from_fn(|k| {
        let (p, n) = (p[k], n[k]);
        if p.abs() < 1.0 / 32.0 {
            fmadd1(n, 1.0 / 65536.0, p)
        } else {
            // A number of ulps proportional to n: away from zero when n has p's sign.
            let of = (256.0 * n) as i32;
            let step = if p < 0.0 { of.wrapping_neg() } else { of };
            f32::from_bits((p.to_bits() as i32).wrapping_add(step) as u32)
        }
    })
}
