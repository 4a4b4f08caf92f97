//! f64 twins of `envmap.rs`: the same distribution (its f32 CDFs) inverted by a linear scan,
//! and the direction mapping, lookup and pdf in f64.

use core::f64::consts::PI;

/// Sample (s, t) and its density from the CDFs of `Pc2d` (linear scans, f64 arithmetic).
pub fn pc2d_sample_ref(
    nx: usize,
    ny: usize,
    marginal: &[f32],
    conditional: &[f32],
    u1: f32,
    u2: f32,
) -> (f64, f64, f64) {
    let pick = |cdf: &[f32], n: usize, u: f64| -> (usize, f64, f64) {
        // The last cell whose start is <= u (zero-width cells before a wide one are skipped
        // because the wide one's start is also <= u).
        let mut k = 0;
        for (c, &x) in cdf[..n].iter().enumerate() {
            if x as f64 <= u {
                k = c;
            }
        }
        let (a, b) = (cdf[k] as f64, cdf[k + 1] as f64);
        let f = if b > a {
            ((u - a) / (b - a)).clamp(0.0, 1.0)
        } else {
            0.5
        };
        (k, f, b - a)
    };
    let (j, fy, wm) = pick(marginal, ny, u2 as f64);
    let row = &conditional[j * (nx + 1)..][..nx + 1];
    let (i, fx, wc) = pick(row, nx, u1 as f64);
    (
        (i as f64 + fx) / nx as f64,
        (j as f64 + fy) / ny as f64,
        wm * ny as f64 * wc * nx as f64,
    )
}

/// The density at (s, t).
pub fn pc2d_pdf_ref(
    nx: usize,
    ny: usize,
    marginal: &[f32],
    conditional: &[f32],
    s: f64,
    t: f64,
) -> f64 {
    let i = ((s * nx as f64).floor().max(0.0) as usize).min(nx - 1);
    let j = ((t * ny as f64).floor().max(0.0) as usize).min(ny - 1);
    let row = &conditional[j * (nx + 1)..][..nx + 1];
    (marginal[j + 1] as f64 - marginal[j] as f64)
        * ny as f64
        * (row[i + 1] as f64 - row[i] as f64)
        * nx as f64
}

/// Local unit direction of cell coordinates (s, t) for a map `w` texels wide (Mitsuba:
/// φ = 2π(s + ½/w), θ = πt, d = (sin θ sin φ, cos θ, −sin θ cos φ)).
pub fn envmap_direction_ref(s: f64, t: f64, w: usize) -> [f64; 3] {
    let phi = 2.0 * PI * (s + 0.5 / w as f64);
    let th = PI * t;
    [th.sin() * phi.sin(), th.cos(), -th.sin() * phi.cos()]
}

/// Cell coordinates of a unit local direction.
pub fn envmap_st_ref(d: [f64; 3], w: usize) -> (f64, f64) {
    let u = d[0].atan2(-d[2]) / (2.0 * PI) - 0.5 / w as f64;
    (u - u.floor(), d[1].clamp(-1.0, 1.0).acos() / PI)
}

/// Solid-angle pdf of a unit local direction: p(s, t) / (2π² sin θ).
pub fn envmap_pdf_ref(
    nx: usize,
    ny: usize,
    marginal: &[f32],
    conditional: &[f32],
    d: [f64; 3],
) -> f64 {
    let (s, t) = envmap_st_ref(d, nx);
    let sin_t = d[0].hypot(d[2]);
    if sin_t == 0.0 {
        return 0.0;
    }
    pc2d_pdf_ref(nx, ny, marginal, conditional, s, t) / (2.0 * PI * PI * sin_t)
}

/// Bilinear lookup of a `w × h` image at (s, t), as Mitsuba's `eval` (wrapping in s).
pub fn envmap_lookup_ref(texels: &[[f32; 3]], w: usize, h: usize, s: f64, t: f64) -> [f64; 3] {
    let x = s * w as f64;
    let y = t * (h - 1) as f64;
    let px = (x.floor().max(0.0) as usize).min(w - 1);
    let py = (y.floor().max(0.0) as usize).min(h - 2);
    let (wx, wy) = (x - px as f64, y - py as f64);
    let tx = |i: usize, j: usize, k: usize| texels[j * w + i % w][k] as f64;
    core::array::from_fn(|k| {
        (1.0 - wy) * ((1.0 - wx) * tx(px, py, k) + wx * tx(px + 1, py, k))
            + wy * ((1.0 - wx) * tx(px, py + 1, k) + wx * tx(px + 1, py + 1, k))
    })
}
