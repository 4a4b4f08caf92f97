//! Environment-map sampling (`luch_kernels::envmap`) against its f64 twin
//! (`reference::envmap`), and its sampling density against its pdf: the pdf integrates to 1
//! (exactly over cells, and by Monte Carlo over the sphere), samples never land where the pdf
//! is 0, and a chi-square test of sampled directions in solid-angle bins not aligned with the
//! cells, on random and adversarial maps (one non-zero texel, all zero but one row, a dynamic
//! range of 10^±30).
#![allow(clippy::needless_range_loop)] // lanes, texels and twins are indexed side by side

use luch_kernels::envmap::{
    build_guide, build_pc2d, build_pc2d_guides, envmap_cell_weights, envmap_direction,
    envmap_lookup, envmap_pdf, envmap_sample, envmap_st, find, find_guided, Pc2d,
};
use luch_kernels::lanes::V3;
use luch_kernels::reference::envmap::{
    envmap_direction_ref, envmap_lookup_ref, envmap_pdf_ref, envmap_st_ref, pc2d_pdf_ref,
    pc2d_sample_ref,
};
use luch_kernels::simd::{lane, mask_all, Vf, LANES};
use std::f64::consts::PI;

mod common;
use common::bsdf_support::{chi2_quantile, Z_1E4};
use common::SplitMix;

/// A map and its distribution.
struct Map {
    w: usize,
    h: usize,
    texels: Vec<[f32; 3]>,
    marginal: Vec<f32>,
    conditional: Vec<f32>,
    marginal_guide: Vec<u32>,
    conditional_guide: Vec<u32>,
    total: f64,
}

impl Map {
    fn new(w: usize, h: usize, texels: Vec<[f32; 3]>) -> Map {
        let (nx, ny) = (w, h - 1);
        let mut weights = vec![0.0; nx * ny];
        envmap_cell_weights(&texels, w, h, &mut weights);
        let mut marginal = vec![0.0; ny + 1];
        let mut conditional = vec![0.0; ny * (nx + 1)];
        let total = build_pc2d(&weights, nx, ny, &mut marginal, &mut conditional);
        let mut marginal_guide = vec![0; ny + 1];
        let mut conditional_guide = vec![0; ny * (nx + 1)];
        build_pc2d_guides(
            nx,
            ny,
            &marginal,
            &conditional,
            &mut marginal_guide,
            &mut conditional_guide,
        );
        Map {
            w,
            h,
            texels,
            marginal,
            conditional,
            marginal_guide,
            conditional_guide,
            total,
        }
    }
    /// The distribution as the renderer samples it (with guide tables).
    fn dist(&self) -> Pc2d<'_> {
        Pc2d {
            nx: self.w,
            ny: self.h - 1,
            marginal: &self.marginal,
            conditional: &self.conditional,
            marginal_guide: &self.marginal_guide,
            conditional_guide: &self.conditional_guide,
        }
    }
    /// The same without guide tables (plain binary search).
    fn unguided(&self) -> Pc2d<'_> {
        Pc2d {
            marginal_guide: &[],
            conditional_guide: &[],
            ..self.dist()
        }
    }
    /// The probability of cell (i, j).
    fn cell_p(&self, i: usize, j: usize) -> f64 {
        let nx = self.w;
        let row = &self.conditional[j * (nx + 1)..];
        (self.marginal[j + 1] as f64 - self.marginal[j] as f64)
            * (row[i + 1] as f64 - row[i] as f64)
    }
}

fn random_map(g: &mut SplitMix, w: usize, h: usize) -> Map {
    let texels = (0..w * h)
        .map(|_| {
            let s = g.log(-2.0, 2.0);
            [0, 1, 2].map(|_| (s * g.range(0.2, 1.0)) as f32)
        })
        .collect();
    Map::new(w, h, texels)
}

fn one_texel(w: usize, h: usize, i: usize, j: usize) -> Map {
    let mut t = vec![[0.0; 3]; w * h];
    t[j * w + i] = [5.0, 2.0, 1.0];
    Map::new(w, h, t)
}

fn one_row(w: usize, h: usize, j: usize) -> Map {
    let mut t = vec![[0.0; 3]; w * h];
    for i in 0..w {
        t[j * w + i] = [1.0 + i as f32, 1.0, 0.5];
    }
    Map::new(w, h, t)
}

fn huge_range(g: &mut SplitMix, w: usize, h: usize) -> Map {
    let t = (0..w * h)
        .map(|_| {
            let v = g.log(-30.0, 30.0) as f32;
            [v, v, v]
        })
        .collect();
    Map::new(w, h, t)
}

fn maps() -> Vec<(&'static str, Map)> {
    let mut g = SplitMix(0x5eed_e4f0);
    vec![
        ("random 16x8", random_map(&mut g, 16, 8)),
        ("random 7x5", random_map(&mut g, 7, 5)),
        ("random 1x2", random_map(&mut g, 1, 2)),
        ("one texel", one_texel(12, 9, 5, 3)),
        ("one texel at the seam", one_texel(12, 9, 11, 4)),
        ("one texel at the pole", one_texel(8, 6, 2, 0)),
        ("one row", one_row(10, 7, 2)),
        ("huge range", huge_range(&mut g, 9, 6)),
    ]
}

/// Kernel and twin agree: sampled (s, t) within 4 ulps of 1 (the kernel's (k + f)/n and the
/// nudge into cell k), in the same cell, with the same density (f32 products of the same
/// CDF differences: 1e-6 relative); directions within 1e-5 (wide's trig); solid-angle pdfs
/// within 1e-4 relative away from the poles.
#[test]
fn sampling_matches_the_f64_twin() {
    let mut g = SplitMix(7);
    for (name, m) in maps() {
        let d = m.dist();
        for _ in 0..2000 / LANES {
            let u1: [f32; LANES] = core::array::from_fn(|_| g.u24());
            let u2: [f32; LANES] = core::array::from_fn(|_| g.u24());
            let (dir, s, t, pdf) = envmap_sample(&d, Vf::new(u1), Vf::new(u2), mask_all());
            let pk = envmap_pdf(&d, &dir, mask_all());
            for i in 0..LANES {
                let (sr, tr, pr) =
                    pc2d_sample_ref(d.nx, d.ny, &m.marginal, &m.conditional, u1[i], u2[i]);
                let (sk, tk) = (lane(s, i) as f64, lane(t, i) as f64);
                assert!(
                    (sk - sr).abs() < 5e-7 && (tk - tr).abs() < 5e-7,
                    "{name}: ({sk}, {tk}) vs ({sr}, {tr})"
                );
                // Same cell as the twin, unless the twin's point lies within 1e-6 of an edge.
                let cell = |x: f64, n: usize| ((x * n as f64) as usize).min(n - 1);
                let near = |x: f64, n: usize| {
                    let f = (x * n as f64).fract();
                    f < 1e-6 * n as f64 || f > 1.0 - 1e-6 * n as f64
                };
                if !near(sr, d.nx) && !near(tr, d.ny) {
                    assert_eq!(
                        (cell(sk, d.nx), cell(tk, d.ny)),
                        (cell(sr, d.nx), cell(tr, d.ny)),
                        "{name}: cell"
                    );
                    let dens = pc2d_pdf_ref(d.nx, d.ny, &m.marginal, &m.conditional, sk, tk);
                    assert!(
                        (dens - pr).abs() <= 1e-6 * pr,
                        "{name}: density {dens} vs {pr}"
                    );
                }
                let dens = pc2d_pdf_ref(d.nx, d.ny, &m.marginal, &m.conditional, sk, tk);
                assert!(dens > 0.0, "{name}: sampled a cell of density 0");
                let dr = envmap_direction_ref(sk, tk, d.nx);
                let dk = [lane(dir.x, i), lane(dir.y, i), lane(dir.z, i)];
                for c in 0..3 {
                    assert!(
                        (dk[c] as f64 - dr[c]).abs() < 1e-5,
                        "{name}: {dk:?} vs {dr:?}"
                    );
                }
                let sin_t = (1.0 - dr[1] * dr[1]).sqrt();
                if sin_t > 1e-2 {
                    let pref = envmap_pdf_ref(d.nx, d.ny, &m.marginal, &m.conditional, dr);
                    let p = lane(pdf, i) as f64;
                    assert!((p - pref).abs() <= 1e-4 * pref, "{name}: pdf {p} vs {pref}");
                    // The pdf of the sampled direction is the sampling pdf.
                    let q = lane(pk, i) as f64;
                    assert!((q - p).abs() <= 1e-4 * p, "{name}: pdf(sample) {q} vs {p}");
                }
            }
        }
    }
}

/// Direction ↔ (s, t) and the bilinear lookup against the twin on random directions.
#[test]
fn mapping_and_lookup_match_the_f64_twin() {
    let mut g = SplitMix(11);
    for (name, m) in maps() {
        for _ in 0..1000 / LANES {
            let ds: Vec<[f64; 3]> = (0..LANES)
                .map(|_| {
                    let y = g.range(-1.0, 1.0);
                    let phi = g.range(0.0, 2.0 * PI);
                    let r = (1.0 - y * y).sqrt();
                    [r * phi.cos(), y, r * phi.sin()]
                })
                .collect();
            let v = V3::new(
                Vf::new(core::array::from_fn(|i| ds[i][0] as f32)),
                Vf::new(core::array::from_fn(|i| ds[i][1] as f32)),
                Vf::new(core::array::from_fn(|i| ds[i][2] as f32)),
            );
            let (s, t) = envmap_st(&v, m.w);
            let c = envmap_lookup(&m.texels, m.w, m.h, s, t, mask_all());
            let (back, _) = envmap_direction(s, t, m.w);
            for i in 0..LANES {
                let (sr, tr) = envmap_st_ref(ds[i], m.w);
                let (sk, tk) = (lane(s, i) as f64, lane(t, i) as f64);
                // s wraps at 1: compare on the circle.
                let ds_ = (sk - sr).abs().min(1.0 - (sk - sr).abs());
                assert!(ds_ < 2e-6 && (tk - tr).abs() < 2e-6, "{name}: st");
                let cr = envmap_lookup_ref(&m.texels, m.w, m.h, sk, tk);
                let ck = [lane(c.x, i), lane(c.y, i), lane(c.z, i)];
                let max = m.texels.iter().flatten().fold(0.0f32, |a, &b| a.max(b)) as f64;
                for k in 0..3 {
                    assert!(
                        (ck[k] as f64 - cr[k]).abs() <= 1e-6 * max,
                        "{name}: lookup {ck:?} vs {cr:?}"
                    );
                }
                for k in 0..3 {
                    let b = [lane(back.x, i), lane(back.y, i), lane(back.z, i)][k] as f64;
                    assert!((b - ds[i][k]).abs() < 2e-5, "{name}: round trip");
                }
            }
        }
    }
}

/// The lookup reproduces the texels at their centres, wraps in u, and the cells' weights
/// vanish exactly where the lookup does (so the sampler skips no lit cell).
#[test]
fn lookup_hits_texel_centres_and_wraps() {
    let m = random_map(&mut SplitMix(3), 6, 4);
    for j in 0..m.h {
        for i in 0..m.w {
            let s = i as f32 / m.w as f32;
            let t = j as f32 / (m.h - 1) as f32;
            let c = envmap_lookup(&m.texels, m.w, m.h, Vf::splat(s), Vf::splat(t), mask_all());
            let want = m.texels[j * m.w + i];
            for (k, x) in [c.x, c.y, c.z].iter().enumerate() {
                assert!(
                    (lane(*x, 0) - want[k]).abs() <= 1e-6 * want[k],
                    "texel ({i}, {j})"
                );
            }
        }
    }
    // s = 1 − ε is (almost) column 0 again (the duplicate column).
    let c = envmap_lookup(
        &m.texels,
        m.w,
        m.h,
        Vf::splat(0.99999994),
        Vf::splat(0.0),
        mask_all(),
    );
    // Weight 6·2^-24 on column 5, the rest on column 0.
    let (a, b) = (m.texels[0][0], m.texels[5][0]);
    assert!(
        (lane(c.x, 0) - a).abs() <= 1e-6 * (a + b),
        "{} vs {a}",
        lane(c.x, 0)
    );
    let one = one_texel(12, 9, 5, 3);
    for j in 0..8 {
        for i in 0..12 {
            let lit = (i == 4 || i == 5) && (j == 2 || j == 3);
            assert_eq!(one.cell_p(i, j) > 0.0, lit, "cell ({i}, {j})");
        }
    }
}

/// The pdf integrates to 1: exactly over cells (their probabilities sum to 1 within f32
/// rounding of the CDFs), and over the sphere by Monte Carlo with uniform directions
/// (E[4π·pdf] = 1; the bound is 5 standard errors of the estimate, measured).
#[test]
fn pdf_integrates_to_one() {
    let mut g = SplitMix(5);
    for (name, m) in maps() {
        let d = m.dist();
        let sum: f64 = (0..d.ny)
            .flat_map(|j| (0..d.nx).map(move |i| (i, j)))
            .map(|(i, j)| m.cell_p(i, j))
            .sum();
        assert!((sum - 1.0).abs() < 1e-6, "{name}: cells sum to {sum}");
        assert!(m.total > 0.0);
        if name.starts_with("one texel") {
            continue; // a tiny support: Monte Carlo with uniform directions is hopeless there
        }
        let n = 400_000 / LANES;
        let (mut s1, mut s2) = (0.0f64, 0.0f64);
        for _ in 0..n {
            let ds: [[f32; 3]; LANES] = core::array::from_fn(|_| {
                let y = g.range(-1.0, 1.0);
                let phi = g.range(0.0, 2.0 * PI);
                let r = (1.0 - y * y).sqrt();
                [(r * phi.cos()) as f32, y as f32, (r * phi.sin()) as f32]
            });
            let v = V3::new(
                Vf::new(core::array::from_fn(|i| ds[i][0])),
                Vf::new(core::array::from_fn(|i| ds[i][1])),
                Vf::new(core::array::from_fn(|i| ds[i][2])),
            );
            let p = envmap_pdf(&d, &v, mask_all());
            for i in 0..LANES {
                let x = 4.0 * PI * lane(p, i) as f64;
                s1 += x;
                s2 += x * x;
            }
        }
        let k = (n * LANES) as f64;
        let mean = s1 / k;
        let se = ((s2 / k - mean * mean) / k).sqrt();
        assert!(
            (mean - 1.0).abs() < 5.0 * se + 1e-4,
            "{name}: ∫pdf = {mean} ± {se}"
        );
    }
}

/// The probability of the (s, t) rectangle [s0, s1) × [t0, t1) (s may wrap: s0 > s1), exact
/// for the piecewise-constant density.
fn rect_p(m: &Map, s0: f64, s1: f64, t0: f64, t1: f64) -> f64 {
    if s0 > s1 {
        return rect_p(m, s0, 1.0, t0, t1) + rect_p(m, 0.0, s1, t0, t1);
    }
    let (nx, ny) = (m.w, m.h - 1);
    let mut p = 0.0;
    for j in 0..ny {
        let (a, b) = (j as f64 / ny as f64, (j + 1) as f64 / ny as f64);
        let ot = (b.min(t1) - a.max(t0)).max(0.0) * ny as f64;
        if ot == 0.0 {
            continue;
        }
        for i in 0..nx {
            let (c, e) = (i as f64 / nx as f64, (i + 1) as f64 / nx as f64);
            let os = (e.min(s1) - c.max(s0)).max(0.0) * nx as f64;
            p += m.cell_p(i, j) * ot * os;
        }
    }
    p
}

/// Chi-square of sampled directions in 10 bands of equal solid angle (in y) × 14 sectors of φ
/// (neither aligned with the cells), expected counts from the exact bin probabilities; bins
/// expected below 5 are pooled, a sample in a bin of probability 0 fails at once. Threshold:
/// the chi-square 1 − 1e-4 quantile (Wilson–Hilferty) for the bins' degrees of freedom.
#[test]
fn sampled_directions_pass_chi_square() {
    const NB: usize = 10;
    const NS: usize = 14;
    const N: usize = 300_000;
    let mut g = SplitMix(13);
    for (name, m) in maps() {
        let d = m.dist();
        let mut count = [[0u64; NS]; NB];
        for _ in 0..N / LANES {
            let u1: [f32; LANES] = core::array::from_fn(|_| g.u24());
            let u2: [f32; LANES] = core::array::from_fn(|_| g.u24());
            let (dir, _, _, pdf) = envmap_sample(&d, Vf::new(u1), Vf::new(u2), mask_all());
            for i in 0..LANES {
                if lane(pdf, i) <= 0.0 {
                    continue; // a pole sample (probability ~2^-24)
                }
                let y = lane(dir.y, i) as f64;
                let phi = (lane(dir.x, i) as f64).atan2(-lane(dir.z, i) as f64);
                let u = (phi / (2.0 * PI)).rem_euclid(1.0);
                let b = (((1.0 - y) / 2.0 * NB as f64) as usize).min(NB - 1);
                let s = ((u * NS as f64) as usize).min(NS - 1);
                count[b][s] += 1;
            }
        }
        let total: u64 = count.iter().flatten().sum();
        let shift = 0.5 / m.w as f64;
        let (mut chi2, mut dof) = (0.0, 0usize);
        let (mut pool_e, mut pool_o) = (0.0, 0.0);
        let mut psum = 0.0;
        for (b, row) in count.iter().enumerate() {
            // Band b: y from 1 − 2b/NB down to 1 − 2(b+1)/NB, t = acos(y)/π.
            let t0 = (1.0 - 2.0 * b as f64 / NB as f64).clamp(-1.0, 1.0).acos() / PI;
            let t1 = (1.0 - 2.0 * (b + 1) as f64 / NB as f64)
                .clamp(-1.0, 1.0)
                .acos()
                / PI;
            for (s, &o) in row.iter().enumerate() {
                let u0 = s as f64 / NS as f64;
                let u1 = (s + 1) as f64 / NS as f64;
                let (s0, s1) = ((u0 - shift).rem_euclid(1.0), (u1 - shift).rem_euclid(1.0));
                let p = rect_p(&m, s0, if s1 == 0.0 { 1.0 } else { s1 }, t0, t1);
                psum += p;
                let e = p * total as f64;
                if p == 0.0 {
                    assert_eq!(
                        o, 0,
                        "{name}: {o} samples in bin ({b}, {s}) of probability 0"
                    );
                } else if e < 5.0 {
                    pool_e += e;
                    pool_o += o as f64;
                } else {
                    chi2 += (o as f64 - e).powi(2) / e;
                    dof += 1;
                }
            }
        }
        assert!((psum - 1.0).abs() < 1e-6, "{name}: bins sum to {psum}");
        if pool_e > 0.0 {
            chi2 += (pool_o - pool_e).powi(2) / pool_e;
            dof += 1;
        }
        if dof < 2 {
            continue; // one bin holds everything: nothing to test beyond the zero bins
        }
        let limit = chi2_quantile((dof - 1) as f64, Z_1E4);
        assert!(
            chi2 < limit,
            "{name}: chi² {chi2:.1} over {dof} bins (limit {limit:.1})"
        );
    }
}

/// A distribution whose cells' probabilities round to 0 in f32 (weights 10^-30 next to 10^30)
/// never samples them and gives them pdf 0: sampling and pdf agree.
#[test]
fn rounded_away_cells_are_neither_sampled_nor_weighted() {
    let mut w = vec![1e-30f32; 8 * 4];
    w[9] = 1e30;
    let (mut m, mut c) = (vec![0.0; 5], vec![0.0; 4 * 9]);
    build_pc2d(&w, 8, 4, &mut m, &mut c);
    let (mut mg, mut cg) = (vec![0; 5], vec![0; 4 * 9]);
    build_pc2d_guides(8, 4, &m, &c, &mut mg, &mut cg);
    let d = Pc2d {
        nx: 8,
        ny: 4,
        marginal: &m,
        conditional: &c,
        marginal_guide: &mg,
        conditional_guide: &cg,
    };
    let mut g = SplitMix(17);
    for _ in 0..10_000 {
        let (s, t, p) = d.sample1(g.u24(), g.u24());
        assert_eq!((((s * 8.0) as usize), ((t * 4.0) as usize)), (1, 1));
        assert_eq!(p, d.pdf1(s, t));
        assert!((p - 32.0).abs() < 1e-3, "density {p}");
    }
    assert_eq!(d.pdf1(0.05, 0.05), 0.0);
}

/// The guide tables change how a cell is found, never which: `find_guided` equals `find` on
/// random CDFs (zero-width runs, one spike holding nearly all the mass, many cells) at random
/// u and at every adversarial u (each CDF entry and its f32 neighbours, each interval start
/// b/n and its neighbours, 0, −0, 1, 1 − ε, values past either end, NaN); and the guided
/// sampler returns bit for bit what the unguided one does.
#[test]
fn guide_tables_find_the_same_cell_as_binary_search() {
    let mut g = SplitMix(0x6d1de);
    let mut checked = 0u64;
    for case in 0..400 {
        let n = [1usize, 2, 3, 5, 16, 64, 257, 1000][case % 8];
        let mut w: Vec<f64> = (0..n)
            .map(|_| match g.next() % 4 {
                0 => 0.0,
                1 => g.u24() as f64 * 1e-20,
                _ => g.u24() as f64,
            })
            .collect();
        if case % 5 == 0 {
            let k = (g.next() % n as u64) as usize;
            w[k] = 1e12;
        }
        let sum: f64 = w.iter().sum();
        let mut cdf = vec![0.0f32; n + 1];
        let mut c = 0.0;
        for i in 0..n {
            c += w[i];
            cdf[i + 1] = if sum > 0.0 {
                (c / sum) as f32
            } else {
                (i + 1) as f32 / n as f32
            };
        }
        cdf[n] = 1.0;
        let mut guide = vec![0u32; n + 1];
        build_guide(&cdf, n, &mut guide);
        let up = |x: f32| f32::from_bits(x.to_bits() + 1);
        let down = |x: f32| {
            if x > 0.0 {
                f32::from_bits(x.to_bits() - 1)
            } else {
                -f32::MIN_POSITIVE
            }
        };
        let mut us: Vec<f32> = vec![
            0.0,
            -0.0,
            1.0,
            1.0 - f32::EPSILON / 2.0,
            -1.0,
            2.0,
            f32::NAN,
        ];
        for &x in &cdf {
            us.extend([x, up(x), down(x)]);
        }
        for b in 0..=n {
            let x = b as f32 / n as f32;
            us.extend([x, up(x), down(x)]);
        }
        us.extend((0..200).map(|_| g.u24()));
        for u in us {
            assert_eq!(
                find_guided(&cdf, n, &guide, u),
                find(&cdf, n, u),
                "n {n}, u {u:e}, cdf {:?}",
                &cdf[..cdf.len().min(12)]
            );
            checked += 1;
        }
    }
    assert!(checked > 100_000, "{checked}");
    // The sampler: guided and unguided agree bit for bit.
    for (w, h) in [(64usize, 33usize), (7, 5), (256, 129)] {
        let texels: Vec<[f32; 3]> = (0..w * h)
            .map(|k| {
                let x = if k % 97 == 0 { 1e4 } else { g.u24() * g.u24() };
                [x, 0.5 * x, 0.25 * x]
            })
            .collect();
        let m = Map::new(w, h, texels);
        let (a, b) = (m.dist(), m.unguided());
        for _ in 0..20_000 {
            let (u1, u2) = (g.u24(), g.u24());
            let (sa, ta, pa) = a.sample1(u1, u2);
            let (sb, tb, pb) = b.sample1(u1, u2);
            assert_eq!(
                (sa.to_bits(), ta.to_bits(), pa.to_bits()),
                (sb.to_bits(), tb.to_bits(), pb.to_bits()),
                "{w}×{h} at ({u1}, {u2})"
            );
        }
    }
}
