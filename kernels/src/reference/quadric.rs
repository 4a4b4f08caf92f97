//! f64 twins of `quadric.rs`.
//!
//! Precision statement (why f64 is enough here): every input is an f32, whose 24-bit significand
//! squared or multiplied by another needs at most 48 bits, so in f64 the products b², 4ac, a·r²,
//! d_i·f_j are exact and the discriminant b² - 4ac is rounded once, with relative error
//! <= 2^-53 of the discriminant itself: no cancellation is left in the reference. The roots then
//! carry a few f64 ulps. For the sphere, o - c is exact in f64 whenever the exponents of o_i and
//! c_i differ by less than 29 (always, in the tests), after which a handful of f64 roundings
//! give the reference discriminant an error ~2^-53 (r² + 5|l|² + 4|l||f|) (the f32 analysis in
//! `tests/quadric.rs` with u = 2^-53), 2^29 times smaller than the f32 kernel's.

/// Real roots (t0 <= t1) of a t² + b t + c = 0 in f64, stable form; `a = 0, b != 0` gives the
/// linear root twice (the kernel's convention); None when there is no real root.
pub fn solve_quadratic_ref(a: f64, b: f64, c: f64) -> Option<(f64, f64)> {
    if a == 0.0 {
        if b == 0.0 {
            return None;
        }
        let t = -c / b;
        return Some((t, t));
    }
    let disc = b * b - 4.0 * a * c;
    if disc.is_nan() || disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    let q = -0.5 * (b + if b < 0.0 { -s } else { s });
    if q == 0.0 {
        return Some((0.0, 0.0));
    }
    let (r0, r1) = (q / a, c / q);
    Some((r0.min(r1), r0.max(r1)))
}

/// The f64 ray/sphere quantities the tests need to judge the f32 kernel.
#[derive(Clone, Copy, Debug)]
pub struct SphereRef {
    /// |d|².
    pub a: f64,
    /// Half b: (o - c)·d.
    pub b: f64,
    /// (o - c)·(o - c) - r².
    pub c: f64,
    /// Δ = r² - |l|², l = (o - c) - (b/a) d: the hit/miss discriminant (hit iff Δ >= 0).
    pub disc: f64,
    /// |l|, the distance from the centre to the ray's line.
    pub h: f64,
    /// |o - c|.
    pub f_len: f64,
    /// Both roots, t0 <= t1, when Δ >= 0 and a > 0.
    pub roots: Option<(f64, f64)>,
}

/// Ray (o, d) against the sphere (center, radius), all given in f32 and evaluated in f64.
pub fn sphere_quantities(o: [f32; 3], d: [f32; 3], center: [f32; 3], radius: f32) -> SphereRef {
    let f: [f64; 3] = core::array::from_fn(|i| o[i] as f64 - center[i] as f64);
    let d: [f64; 3] = core::array::from_fn(|i| d[i] as f64);
    let r = radius as f64;
    let dot = |x: &[f64; 3], y: &[f64; 3]| x[0] * y[0] + x[1] * y[1] + x[2] * y[2];
    let a = dot(&d, &d);
    let b = dot(&f, &d);
    let ff = dot(&f, &f);
    let c = ff - r * r;
    let (disc, h, roots) = if a > 0.0 {
        let k = b / a;
        let l: [f64; 3] = core::array::from_fn(|i| f[i] - k * d[i]);
        let hh = dot(&l, &l);
        let disc = r * r - hh;
        let roots = if disc >= 0.0 {
            // t = -b/a ± sqrt(Δ/a), in the stable arrangement.
            let s = (a * disc).sqrt();
            let q = -(b + if b < 0.0 { -s } else { s });
            let (r0, r1) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
            Some((r0.min(r1), r0.max(r1)))
        } else {
            None
        };
        (disc, hh.sqrt(), roots)
    } else {
        (f64::NEG_INFINITY, ff.sqrt(), None)
    };
    SphereRef {
        a,
        b,
        c,
        disc,
        h,
        f_len: ff.sqrt(),
        roots,
    }
}

/// Nearest t strictly inside (tmin, tmax) of the ray against the sphere, in f64.
pub fn sphere_ref(
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
    center: [f32; 3],
    radius: f32,
) -> Option<f64> {
    let (t0, t1) = sphere_quantities(o, d, center, radius).roots?;
    let inside = |t: f64| t > tmin as f64 && t < tmax as f64;
    if inside(t0) {
        Some(t0)
    } else if inside(t1) {
        Some(t1)
    } else {
        None
    }
}
