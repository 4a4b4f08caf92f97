//! f64 twins of `shape_quadric.rs`, written for clarity.
//!
//! Precision: the inputs are f32 values, so products of two of them are exact in f64 and every
//! quantity below carries the same error bound as the f32 kernel's with u = 2^-53 instead of
//! 2^-24, i.e. 2^-29 of it (the tests widen their bounds by that factor). The same
//! precision-preserving discriminants as the kernels are used (in f64 they are not needed for
//! the tests' inputs, but they keep the reference accurate near tangency too).

/// Which part of a shape was hit (the kernel's `PART_*`).
pub const PART_SIDE: u32 = 0;
pub const PART_BOTTOM: u32 = 1;
pub const PART_TOP: u32 = 2;

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Roots (t0 <= t1) of a t² + 2 b t + c = 0 given its reduced discriminant disc = b² − ac
/// (computed by the caller in a stable form); a = 0 gives the linear root −c/(2b) once.
fn roots(a: f64, b: f64, c: f64, disc: f64) -> Option<(f64, f64)> {
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / (2.0 * b);
        return Some((t, t));
    }
    let q = -(b + disc.sqrt().copysign(b));
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (x, y) = (q / a, c / q);
    Some((x.min(y), x.max(y)))
}

/// The sphere's quadratic: (a = d·d, b = o·d, c = o·o − 1, Δ = 1 − |o − (b/a) d|²), the
/// reduced discriminant of Haines et al. (RTG ch. 7) divided by a.
pub fn sphere_coefficients(o: [f64; 3], d: [f64; 3]) -> (f64, f64, f64, f64) {
    let a = dot(d, d);
    let b = dot(o, d);
    let c = dot(o, o) - 1.0;
    let k = b / a;
    let l = [o[0] - k * d[0], o[1] - k * d[1], o[2] - k * d[2]];
    (a, b, c, 1.0 - dot(l, l))
}

/// Both sphere roots t0 <= t1, if real.
pub fn sphere_roots_ref(o: [f64; 3], d: [f64; 3]) -> Option<(f64, f64)> {
    let (a, b, c, disc) = sphere_coefficients(o, d);
    if a.is_nan() || a <= 0.0 {
        return None;
    }
    roots(a, b, c, a * disc)
}

/// Nearest t strictly inside (tmin, tmax) of the ray against the unit sphere, and part 0.
pub fn sphere_hit_ref(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Option<(f64, u32)> {
    let (t0, t1) = sphere_roots_ref(o, d)?;
    [t0, t1]
        .into_iter()
        .find(|&t| t > tmin && t < tmax)
        .map(|t| (t, PART_SIDE))
}

/// Outward normal ½∇(|p|² − 1) = p.
pub fn sphere_normal_ref(p: [f64; 3]) -> [f64; 3] {
    p
}

/// The cone side's quadratic A t² + 2b t + C = 0 and its reduced discriminant Δ = b² − AC in
/// the cross-product form of `shape_quadric::cone_hit` (returned as (A, b, C, Δ)).
pub fn cone_coefficients(o: [f64; 3], d: [f64; 3], r0: f64, r1: f64) -> (f64, f64, f64, f64) {
    let k = r1 - r0;
    let rho = r0 + k * o[2];
    let kdz = k * d[2];
    let a = d[0] * d[0] + d[1] * d[1] - kdz * kdz;
    let b = o[0] * d[0] + o[1] * d[1] - rho * kdz;
    let c = o[0] * o[0] + o[1] * o[1] - rho * rho;
    let c1 = kdz * o[0] - rho * d[0];
    let c2 = kdz * o[1] - rho * d[1];
    let c3 = o[0] * d[1] - o[1] * d[0];
    (a, b, c, c1 * c1 + c2 * c2 - c3 * c3)
}

/// Every place the ray meets the cone's surfaces (side roots with z in [0, 1], enabled caps
/// with x² + y² <= r²), with its part, in no particular order; None entries are absent.
pub fn cone_candidates_ref(
    o: [f64; 3],
    d: [f64; 3],
    r0: f64,
    r1: f64,
    caps: u32,
) -> [Option<(f64, u32)>; 4] {
    let mut out = [None; 4];
    let (a, b, c, disc) = cone_coefficients(o, d, r0, r1);
    let z_ok = |t: f64| {
        let z = o[2] + t * d[2];
        (0.0..=1.0).contains(&z)
    };
    if let Some((t0, t1)) = roots(a, b, c, disc) {
        if z_ok(t0) {
            out[0] = Some((t0, PART_SIDE));
        }
        if t1 != t0 && z_ok(t1) {
            out[1] = Some((t1, PART_SIDE));
        }
    }
    for (slot, bit, z_cap, radius, part) in
        [(2, 1, 0.0, r0, PART_BOTTOM), (3, 2, 1.0, r1, PART_TOP)]
    {
        if caps & bit != 0 && d[2] != 0.0 {
            let t = (z_cap - o[2]) / d[2];
            let (x, y) = (o[0] + t * d[0], o[1] + t * d[1]);
            if x * x + y * y <= radius * radius {
                out[slot] = Some((t, part));
            }
        }
    }
    out
}

/// Nearest t strictly inside (tmin, tmax) of the ray against the truncated cone
/// (caps: bit 0 bottom, bit 1 top), and the part hit.
pub fn cone_hit_ref(
    o: [f64; 3],
    d: [f64; 3],
    tmin: f64,
    tmax: f64,
    r0: f64,
    r1: f64,
    caps: u32,
) -> Option<(f64, u32)> {
    let mut best: Option<(f64, u32)> = None;
    for (t, part) in cone_candidates_ref(o, d, r0, r1, caps)
        .into_iter()
        .flatten()
    {
        if t > tmin && t < tmax && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, part));
        }
    }
    best
}

/// Outward normal of the cone at p on `part`: ½∇(x² + y² − r(z)²) = (x, y, −k r(z)) on the
/// side (at the apex, where it vanishes, the axis (0, 0, −sign k)); ∓z on the caps.
pub fn cone_normal_ref(p: [f64; 3], part: u32, r0: f64, r1: f64) -> [f64; 3] {
    let k = r1 - r0;
    match part {
        PART_BOTTOM => [0.0, 0.0, -1.0],
        PART_TOP => [0.0, 0.0, 1.0],
        _ => {
            if p[0] == 0.0 && p[1] == 0.0 {
                [0.0, 0.0, if k < 0.0 { 1.0 } else { -1.0 }]
            } else {
                [p[0], p[1], -k * (r0 + k * p[2])]
            }
        }
    }
}
