//! Latitude–longitude environment maps with Mitsuba 3's `envmap` conventions: the direction ↔
//! texture mapping, the bilinear lookup, and importance sampling by a 2-D piecewise-constant
//! distribution over the lookup's cells.
//!
//! Conventions (Mitsuba 3 `emitters/envmap.cpp`, checked against Mitsuba 3.9.1's `eval` in
//! docs/mitsuba-import.md): in the map's local frame (up = +y) a unit direction d has
//! u = atan2(d.x, −d.z) / 2π and v = acos(d.y) / π, so v = 0 is straight up (the first image
//! row), u = 0 is −z and u = 1/4 is +x. A W × H image is looked up bilinearly with texel
//! column i centred at u = (i + ½)/W (wrapping in u: column W is column 0 again) and row j at
//! v = j/(H − 1) (the first and last rows sit on the poles). Between those centres lie the
//! W × (H − 1) cells of the bilinear lookup; this module calls a cell's coordinates
//! s = frac(u − ½/W) and t = v (cell (i, j) covers s ∈ [i/W, (i+1)/W), t ∈ [j/(H−1),
//! (j+1)/(H−1))), and samples them by a piecewise-constant distribution over cells.
//!
//! The distribution is given as CDFs (`Pc2d`); the pdf is computed from the same CDFs the
//! sampler inverts (a cell's density is its marginal width times its conditional width), so
//! a cell whose probability rounded to zero in f32 is never sampled and has pdf 0: sampling
//! and pdf agree exactly, which MIS needs. The solid-angle pdf of a direction is
//! p(s, t) / (2π² sin θ) (dω = sin θ dθ dφ, θ = πt, φ = 2πu).

use crate::lanes::V3;
use crate::simd::{Vb, Vf, LANES};
use core::f32::consts::PI;

/// A piecewise-constant distribution over `nx × ny` equal cells of [0, 1)², as the CDFs its
/// sampler inverts (pure arrays: built by the caller once per render).
#[derive(Clone, Copy, Debug)]
pub struct Pc2d<'a> {
    pub nx: usize,
    pub ny: usize,
    /// Over rows: ny + 1 non-decreasing entries, 0 first and exactly 1 last.
    pub marginal: &'a [f32],
    /// Per row j, `conditional[j·(nx+1) ..][..nx+1]`: the CDF over its cells (0 … 1).
    pub conditional: &'a [f32],
    /// Guide tables (`build_guide`) of `marginal` (ny + 1 entries) and of every row of
    /// `conditional` (laid out as it), or empty: the sampler then searches the whole CDF.
    /// They change how fast a cell is found, never which (`find_guided` = `find`).
    pub marginal_guide: &'a [u32],
    pub conditional_guide: &'a [u32],
}

/// The cell index k of the largest CDF entry `cdf[k] <= u` among the first n (a cell whose
/// width is zero is never returned for u in [0, 1) unless every later cell has zero width).
#[inline]
pub fn find(cdf: &[f32], n: usize, u: f32) -> usize {
    cdf[..n + 1].partition_point(|&c| c <= u).clamp(1, n) - 1
}

/// The guide table of a CDF over n cells (n + 1 entries): `guide[b] = find(cdf, n, b/n)`,
/// the cell holding the start of each of n equal intervals of u (Chen & Asau's index table
/// for inversion by search).
pub fn build_guide(cdf: &[f32], n: usize, guide: &mut [u32]) {
    for (b, g) in guide[..n + 1].iter_mut().enumerate() {
        *g = find(cdf, n, b as f32 / n as f32) as u32;
    }
}

/// `find(cdf, n, u)` through its guide table: u lies in interval b = ⌊u·n⌋ (clamped), so
/// its cell is between `guide[b − 1]` and `guide[b + 2]` — one interval of slack each side
/// for the rounding of u·n and b/n in f32 (both within 2⁻²⁴ relative of exact, far less than
/// an interval for n < 2²⁴) — and is found by searching that range only: about one step
/// where `find` takes log₂ n dependent loads. The same cell as `find` for every u (negative,
/// NaN and ≥ 1 included: tests/envmap.rs).
#[inline]
pub fn find_guided(cdf: &[f32], n: usize, guide: &[u32], u: f32) -> usize {
    if guide.is_empty() {
        return find(cdf, n, u);
    }
    let b = cell(u, n);
    let lo = if b == 0 { 0 } else { guide[b - 1] as usize };
    let hi = guide[(b + 2).min(n)] as usize;
    lo + cdf[lo + 1..=hi].partition_point(|&c| c <= u)
}

/// x in cell k of n (x·n rounds down to k in f32, as `cell` computes it): (k + f)/n nudged
/// by ulps where rounding moved it out.
#[inline]
fn place(k: usize, f: f32, n: usize) -> f32 {
    let mut x = ((k as f32 + f) / n as f32).min(1.0 - f32::EPSILON / 2.0);
    for _ in 0..4 {
        let c = cell(x, n);
        if c < k {
            x = f32::from_bits(x.to_bits() + 1);
        } else if c > k {
            x = f32::from_bits(x.to_bits() - 1);
        } else {
            break;
        }
    }
    x
}

/// The cell of x in [0, 1] among n (clamped).
#[inline]
fn cell(x: f32, n: usize) -> usize {
    ((x * n as f32) as usize).min(n - 1)
}

impl Pc2d<'_> {
    /// Sample (s, t) from uniforms (u1 → column, u2 → row) in [0, 1): the point and its
    /// density on the unit square (0 if the distribution is empty).
    pub fn sample1(&self, u1: f32, u2: f32) -> (f32, f32, f32) {
        let (nx, ny) = (self.nx, self.ny);
        let j = find_guided(self.marginal, ny, self.marginal_guide, u2);
        let (m0, m1) = (self.marginal[j], self.marginal[j + 1]);
        let wm = m1 - m0;
        let fy = if wm > 0.0 {
            ((u2 - m0) / wm).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let row = &self.conditional[j * (nx + 1)..][..nx + 1];
        let guide = match self.conditional_guide.is_empty() {
            true => &[][..],
            false => &self.conditional_guide[j * (nx + 1)..][..nx + 1],
        };
        let i = find_guided(row, nx, guide, u1);
        let wc = row[i + 1] - row[i];
        let fx = if wc > 0.0 {
            ((u1 - row[i]) / wc).clamp(0.0, 1.0)
        } else {
            0.5
        };
        let pdf = wm * ny as f32 * wc * nx as f32;
        (place(i, fx, nx), place(j, fy, ny), pdf)
    }

    /// The density at (s, t) in [0, 1]².
    pub fn pdf1(&self, s: f32, t: f32) -> f32 {
        let (nx, ny) = (self.nx, self.ny);
        let (i, j) = (cell(s, nx), cell(t, ny));
        let row = &self.conditional[j * (nx + 1)..][..nx + 1];
        (self.marginal[j + 1] - self.marginal[j]) * ny as f32 * (row[i + 1] - row[i]) * nx as f32
    }
}

/// The cell coordinates (s, t) of unit local directions d (module docs), for a map of width
/// `w` texels.
#[inline]
pub fn envmap_st(d: &V3, w: usize) -> (Vf, Vf) {
    let one = Vf::splat(1.0);
    let u = d.x.atan2(-d.z) * Vf::splat(0.5 / PI) - Vf::splat(0.5 / w as f32);
    let s = u - u.floor();
    let t = d.y.max(-one).min(one).acos() * Vf::splat(1.0 / PI);
    (s, t)
}

/// The unit local direction of cell coordinates (s, t) and sin θ.
#[inline]
pub fn envmap_direction(s: Vf, t: Vf, w: usize) -> (V3, Vf) {
    let phi = (s + Vf::splat(0.5 / w as f32)) * Vf::splat(2.0 * PI);
    let (st, ct) = (t * Vf::splat(PI)).sin_cos();
    let (sp, cp) = phi.sin_cos();
    let st = st.max(Vf::splat(0.0));
    (V3::new(st * sp, ct, -(st * cp)), st)
}

/// Bilinear lookup of a `w × h` RGB image (row-major, row 0 at v = 0) at cell coordinates
/// (s, t), for lanes `m` (others get 0): Mitsuba's `eval` (x = s·w, y = t·(h − 1), cell
/// (⌊x⌋, ⌊y⌋) clamped to the last, its right column wrapping to column 0).
pub fn envmap_lookup(texels: &[[f32; 3]], w: usize, h: usize, s: Vf, t: Vf, m: Vb) -> V3 {
    let mut out = [[0.0f32; LANES]; 3];
    let bits = m.to_bitmask();
    let (sa, ta) = (s.as_array(), t.as_array());
    for i in 0..LANES {
        if bits & (1 << i) != 0 {
            let c = lookup1(texels, w, h, sa[i], ta[i]);
            for k in 0..3 {
                out[k][i] = c[k];
            }
        }
    }
    V3::new(Vf::new(out[0]), Vf::new(out[1]), Vf::new(out[2]))
}

/// One lane of `envmap_lookup`.
#[inline]
pub fn lookup1(texels: &[[f32; 3]], w: usize, h: usize, s: f32, t: f32) -> [f32; 3] {
    let x = s * w as f32;
    let y = t * (h - 1) as f32;
    let px = (x.max(0.0) as usize).min(w - 1);
    let py = (y.max(0.0) as usize).min(h - 2);
    let (wx, wy) = (x - px as f32, y - py as f32);
    let qx = if px + 1 == w { 0 } else { px + 1 };
    let a = &texels[py * w + px];
    let b = &texels[py * w + qx];
    let c = &texels[(py + 1) * w + px];
    let d = &texels[(py + 1) * w + qx];
    let (vx, vy) = (1.0 - wx, 1.0 - wy);
    core::array::from_fn(|k| vy * (vx * a[k] + wx * b[k]) + wy * (vx * c[k] + wx * d[k]))
}

/// Sample directions (local frame) from the map's distribution with uniforms (u1, u2), for
/// lanes `m`: the direction, its cell coordinates and its solid-angle pdf (0 where the
/// sample is unusable: an empty distribution, or a pole where sin θ = 0).
pub fn envmap_sample(dist: &Pc2d, u1: Vf, u2: Vf, m: Vb) -> (V3, Vf, Vf, Vf) {
    let mut s = [0.5f32; LANES];
    let mut t = [0.5f32; LANES];
    let mut p = [0.0f32; LANES];
    let bits = m.to_bitmask();
    let (a1, a2) = (u1.as_array(), u2.as_array());
    for i in 0..LANES {
        if bits & (1 << i) != 0 {
            (s[i], t[i], p[i]) = dist.sample1(a1[i], a2[i]);
        }
    }
    let (s, t) = (Vf::new(s), Vf::new(t));
    let (d, sin_t) = envmap_direction(s, t, dist.nx);
    let ok = sin_t.simd_gt(Vf::splat(0.0));
    let pdf = ok.select(
        Vf::new(p) / (Vf::splat(2.0 * PI * PI) * ok.select(sin_t, Vf::splat(1.0))),
        Vf::splat(0.0),
    );
    (d, s, t, pdf)
}

/// The solid-angle pdf with which `envmap_sample` picks unit local directions d (lanes `m`;
/// others 0).
pub fn envmap_pdf(dist: &Pc2d, d: &V3, m: Vb) -> Vf {
    let (s, t) = envmap_st(d, dist.nx);
    envmap_pdf_st(dist, d, s, t, m)
}

/// `envmap_pdf` for directions d whose cell coordinates (s, t) (`envmap_st`) are known (a
/// miss looks the radiance up at the same (s, t)).
pub fn envmap_pdf_st(dist: &Pc2d, d: &V3, s: Vf, t: Vf, m: Vb) -> Vf {
    let mut p = [0.0f32; LANES];
    let bits = m.to_bitmask();
    let (sa, ta) = (s.as_array(), t.as_array());
    for i in 0..LANES {
        if bits & (1 << i) != 0 {
            p[i] = dist.pdf1(sa[i], ta[i]);
        }
    }
    // sin θ from x and z (accurate near the poles, where 1 − y² cancels).
    let sin_t = d.x.mul_add(d.x, d.z * d.z).sqrt();
    let ok = sin_t.simd_gt(Vf::splat(0.0));
    ok.select(
        Vf::new(p) / (Vf::splat(2.0 * PI * PI) * ok.select(sin_t, Vf::splat(1.0))),
        Vf::splat(0.0),
    )
}

/// Rec. 709 luminance of linear RGB (Mitsuba's `luminance` for RGB variants).
#[inline]
pub fn luminance(c: &[f32; 3]) -> f32 {
    0.212671 * c[0] + 0.715160 * c[1] + 0.072169 * c[2]
}

/// The sampling weight of each of the W × (H − 1) cells of a `w × h` map (row-major into
/// `out`): the luminance of the mean of its four corner texels (the mean of the bilinear
/// lookup over the cell) times sin θ at the cell's centre row.
pub fn envmap_cell_weights(texels: &[[f32; 3]], w: usize, h: usize, out: &mut [f32]) {
    let ny = h - 1;
    for j in 0..ny {
        let sin_t = (PI * (j as f32 + 0.5) / ny as f32).sin();
        for i in 0..w {
            let q = if i + 1 == w { 0 } else { i + 1 };
            let c = [
                &texels[j * w + i],
                &texels[j * w + q],
                &texels[(j + 1) * w + i],
                &texels[(j + 1) * w + q],
            ];
            let mean: [f32; 3] =
                core::array::from_fn(|k| 0.25 * (c[0][k] + c[1][k] + c[2][k] + c[3][k]));
            out[j * w + i] = luminance(&mean).max(0.0) * sin_t;
        }
    }
}

/// Fill the CDFs of a `Pc2d` over `nx × ny` cells from non-negative finite cell weights
/// (row-major), summing in f64; returns the weights' sum (0: an empty distribution, whose
/// CDFs are then uniform and whose sampler must not be used). `marginal` has ny + 1 entries,
/// `conditional` ny·(nx + 1).
pub fn build_pc2d(
    weights: &[f32],
    nx: usize,
    ny: usize,
    marginal: &mut [f32],
    conditional: &mut [f32],
) -> f64 {
    let mut total = 0.0f64;
    marginal[0] = 0.0;
    for j in 0..ny {
        let row = &weights[j * nx..][..nx];
        let cdf = &mut conditional[j * (nx + 1)..][..nx + 1];
        let sum: f64 = row.iter().map(|&x| x as f64).sum();
        cdf[0] = 0.0;
        let mut c = 0.0f64;
        for i in 0..nx {
            c += row[i] as f64;
            cdf[i + 1] = if sum > 0.0 {
                (c / sum) as f32
            } else {
                (i + 1) as f32 / nx as f32
            };
        }
        cdf[nx] = 1.0;
        total += sum;
    }
    let mut c = 0.0f64;
    for j in 0..ny {
        let row: f64 = weights[j * nx..][..nx].iter().map(|&x| x as f64).sum();
        c += row;
        marginal[j + 1] = if total > 0.0 {
            (c / total) as f32
        } else {
            (j + 1) as f32 / ny as f32
        };
    }
    marginal[ny] = 1.0;
    total
}

/// Fill the guide tables of `build_pc2d`'s CDFs: `marginal_guide` has ny + 1 entries,
/// `conditional_guide` ny·(nx + 1) (one table per row, laid out as the rows).
pub fn build_pc2d_guides(
    nx: usize,
    ny: usize,
    marginal: &[f32],
    conditional: &[f32],
    marginal_guide: &mut [u32],
    conditional_guide: &mut [u32],
) {
    build_guide(marginal, ny, marginal_guide);
    for j in 0..ny {
        let k = j * (nx + 1);
        build_guide(
            &conditional[k..][..nx + 1],
            nx,
            &mut conditional_guide[k..][..nx + 1],
        );
    }
}
