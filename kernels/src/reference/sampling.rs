//! f64 twins of `sampling.rs`, written from the papers' original forms (four wedges for
//! Shirley-Chiu, r and phi per wedge) so they check the kernel's rewrites too.

use core::f64::consts::{FRAC_PI_4, PI};

/// Shirley-Chiu concentric map of (u1, u2) ∈ [0,1)² to the unit disk, then Malley's lift.
/// Returns the direction and its pdf cos θ / π.
pub fn cosine_hemisphere_ref(u1: f32, u2: f32) -> ([f64; 3], f64) {
    let (u1, u2) = (u1 as f64, u2 as f64);
    let a = 2.0 * u1 - 1.0;
    let b = 2.0 * u2 - 1.0;
    // 1 - |a| and 1 - |b| from the uniforms directly (exact in f64 for f32 inputs): 2u - 1
    // rounds in f64 too once u < 2^-30, and both the wedge and z depend on these near the rim.
    let m1 = 2.0 * u1.min(1.0 - u1);
    let m2 = 2.0 * u2.min(1.0 - u2);
    // The four wedges of the paper (JGT 1997, figure 2 and its code), told apart exactly:
    // |a| > |b| is m1 < m2, and the sign of a is u1 > 1/2.
    let (r, one_minus_r, phi) = if m1 < m2 {
        if u1 > 0.5 {
            (a, m1, FRAC_PI_4 * (b / a))
        } else {
            (-a, m1, FRAC_PI_4 * (4.0 + b / a))
        }
    } else if u2 > 0.5 {
        (b, m2, FRAC_PI_4 * (2.0 - a / b))
    } else if u2 < 0.5 {
        (-b, m2, FRAC_PI_4 * (6.0 - a / b))
    } else {
        (0.0, 1.0, 0.0)
    };
    let x = r * phi.cos();
    let y = r * phi.sin();
    // Malley: z = sqrt(1 - x² - y²) = sqrt(1 - r²) = sqrt((1 - r)(1 + r)).
    let z = (one_minus_r * (2.0 - one_minus_r)).max(0.0).sqrt();
    ([x, y, z], z / PI)
}

/// Duff et al. (2017) basis in f64: (tangent, bitangent) for unit n.
pub fn onb_ref(n: [f64; 3]) -> ([f64; 3], [f64; 3]) {
    let sign = 1.0f64.copysign(n[2]);
    let a = -1.0 / (sign + n[2]);
    let b = n[0] * n[1] * a;
    (
        [1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0]],
        [b, sign + n[1] * n[1] * a, -n[1]],
    )
}

/// `l.x t + l.y b + l.z n` in f64.
pub fn local_to_world_ref(l: [f64; 3], t: [f64; 3], b: [f64; 3], n: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| l[0] * t[i] + l[1] * b[i] + l[2] * n[i])
}
