//! Case 3, quadric precision: ray/sphere t against the f64 reference
//! (`luch_kernels::reference::quadric`, itself exact to ~2^-29 of the f32 bounds below), for the
//! stable kernel (`sphere_packet`: Hearn–Baker discriminant, Numerical Recipes roots) and, beside
//! it, the textbook form (b = 2 f·d, Δ = b² - 4ac, (-b ± √Δ)/2a), built here from the kernel
//! crate's `solve_quadratic_textbook`.
//!
//! Bounds (u = 2^-24, γ(n) as in `common`), derived per family next to each test.

use crate::common::*;
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::quadric::{solve_quadratic_textbook, sphere_packet};
use luch_kernels::reference::quadric::{sphere_quantities, sphere_ref};
use luch_kernels::simd::{lane, lane_true, mask_all, Vf, LANES};

/// LANES rays (o, d, tmax) as lanes.
fn lanes(rs: &[([f32; 3], [f32; 3]); LANES]) -> RayLanes {
    let c = |f: &dyn Fn(usize) -> f32| Vf::new(core::array::from_fn(f));
    RayLanes {
        o: V3::new(c(&|i| rs[i].0[0]), c(&|i| rs[i].0[1]), c(&|i| rs[i].0[2])),
        d: V3::new(c(&|i| rs[i].1[0]), c(&|i| rs[i].1[1]), c(&|i| rs[i].1[2])),
        tmin: Vf::splat(0.0),
        tmax: Vf::splat(f32::INFINITY),
    }
}

/// The textbook sphere from the same f32 inputs (what the seed did).
fn textbook(r: &RayLanes, c: [f32; 3], radius: f32) -> ([bool; LANES], [f32; LANES]) {
    let f = r.o - V3::splat(c);
    let dot = |x: V3, y: V3| x.x * y.x + x.y * y.y + x.z * y.z;
    let a = dot(r.d, r.d);
    let b = Vf::splat(2.0) * dot(f, r.d);
    let cc = dot(f, f) - Vf::splat(radius * radius);
    let (real, t0, t1) = solve_quadratic_textbook(a, b, cc);
    let mut hit = [false; LANES];
    let mut t = [f32::INFINITY; LANES];
    for i in 0..LANES {
        let (t0, t1) = (lane(t0, i), lane(t1, i));
        if lane_true(real, i) && (t0 > 0.0 || t1 > 0.0) {
            hit[i] = true;
            t[i] = if t0 > 0.0 { t0 } else { t1 };
        }
    }
    (hit, t)
}

#[derive(Default, Debug)]
struct Row {
    rays: usize,
    ref_hits: usize,
    band: usize,
    stable_wrong: usize,
    stable_max_rel: f64,
    stable_max_ratio: f64,
    stable_max_abs_ulps: f64,
    text_wrong: usize,
    text_max_rel: f64,
    text_max_abs_ulps: f64,
}

/// Runs one batch: `bound(i)` gives the derived absolute t bound (None: only report), and
/// `band(i)` whether the reference is within the kernel's error of the hit/miss boundary.
fn run(
    rs: &[([f32; 3], [f32; 3]); LANES],
    c: [f32; 3],
    radius: f32,
    bound: &dyn Fn(usize, f64) -> Option<f64>,
    band: &dyn Fn(usize) -> bool,
    row: &mut Row,
) {
    let rl = lanes(rs);
    let (hit, t) = sphere_packet(&rl, c, radius, mask_all());
    let (th, tt) = textbook(&rl, c, radius);
    for i in 0..LANES {
        let (o, d) = rs[i];
        let tr = sphere_ref(o, d, 0.0, f32::INFINITY, c, radius);
        let scale = U * len(sub(f64v(o), f64v(c))).max(radius as f64) / len(f64v(d));
        row.rays += 1;
        row.ref_hits += tr.is_some() as usize;
        let bd = band(i);
        row.band += bd as usize;
        let kh = lane_true(hit, i);
        let tk = lane(t, i);
        assert!(!tk.is_nan() && !tt[i].is_nan());
        if kh != tr.is_some() && !bd {
            row.stable_wrong += 1;
        }
        if th[i] != tr.is_some() && !bd {
            row.text_wrong += 1;
        }
        if let Some(tr) = tr {
            if kh {
                let e = (tk as f64 - tr).abs();
                row.stable_max_rel = row.stable_max_rel.max(e / tr.abs());
                row.stable_max_abs_ulps = row.stable_max_abs_ulps.max(e / scale);
                if let Some(b) = bound(i, tr) {
                    assert!(
                        e <= b,
                        "t {tk} vs {tr}: error {e:e} > bound {b:e} ({o:?} {d:?})"
                    );
                    row.stable_max_ratio = row.stable_max_ratio.max(e / b);
                }
            }
            if th[i] {
                let e = (tt[i] as f64 - tr).abs();
                row.text_max_rel = row.text_max_rel.max(e / tr.abs());
                row.text_max_abs_ulps = row.text_max_abs_ulps.max(e / scale);
            }
        }
    }
}

fn print(name: &str, r: &Row) {
    println!(
        "case 3 | {name:34} | {:>6} rays, {:>6} hit (ref), {:>4} band | stable: wrong {}, max rel \
         {:.2e}, max |dt|/(u|f|) {:.1}, max err/bound {:.2} | textbook: wrong {}, max rel {:.2e}, \
         max |dt|/(u|f|) {:.1}",
        r.rays,
        r.ref_hits,
        r.band,
        r.stable_wrong,
        r.stable_max_rel,
        r.stable_max_abs_ulps,
        r.stable_max_ratio,
        r.text_wrong,
        r.text_max_rel,
        r.text_max_abs_ulps
    );
}

/// 3a. A sphere of radius 1e-3 at distance D = 1e2 … 1e6 from the ray origin, seen along a
/// coordinate axis (either sign, any axis), at fixed fractions ρ = |l|/r of the radius
/// (0 … 0.999 hit, 1.001 … 1.5 miss). Generic directions cannot be used: an f32 direction at
/// distance 1e6 resolves only u·1e6 ≈ 0.06 = 60 radii sideways (the kernel crate's tests count
/// those as ill-conditioned); an axis direction with an exact lateral origin offset resolves any.
///
/// Bound: d = ±e_k, so a = 1, b = ±f_k, k = b/a and l = f - d k are exact (products with 0 and
/// 1, one exact subtraction) once f = o - c is rounded (one rounding per component, which the
/// reference does not have: f~ = f(1 + δ), |δ| ≤ u). Then Δ~ = fl(r2 - fl(l·l)) errs by
/// ≤ γ4(r² + |l|²) + 2u|l|² ≤ γ6·2r²  (|l| ≤ 1.5 r), so |s~ - s| ≤ sqrt(2γ6)·r (√ is
/// 1/2-Hölder); q = |b| + s errs by ≤ u|b| + sqrt(2γ6) r + u q, c = f·f - r2 by ≤ γ6(|f|² + r²),
/// and t = c/q (one more rounding) has |t~ - t| ≤ (γ6(|f|² + r²) + |t|(γ2|q| + sqrt(2γ6) r)) /
/// (|q|(1 - γ2) - sqrt(2γ6) r) + u|t|, widened by 2^-20 for the reference's own error.
#[test]
fn case3_small_sphere_far_away() {
    let mut g = SplitMix(0x5eed_0003);
    let fracs = [0.0, 0.5, 0.9, 0.99, 0.999, 1.001, 1.01, 1.1, 1.5];
    let radius = 1e-3f32;
    let r = radius as f64;
    let mut all = Row::default();
    for e in 2..=6 {
        let dist = 10f64.powi(e);
        let mut row = Row::default();
        for _ in 0..4_000 / LANES {
            let c = f32v([
                g.range(-10.0, 10.0),
                g.range(-10.0, 10.0),
                g.range(-10.0, 10.0),
            ]);
            let k = g.below(3);
            let sgn = if g.chance(0.5) { 1.0f32 } else { -1.0 };
            let rs: [([f32; 3], [f32; 3]); LANES] = core::array::from_fn(|_| {
                let rho = fracs[g.below(fracs.len())];
                let phi = g.range(0.0, std::f64::consts::TAU);
                let mut o = [0f32; 3];
                let mut d = [0f32; 3];
                d[k] = sgn;
                o[k] = (c[k] as f64 - sgn as f64 * dist) as f32;
                o[(k + 1) % 3] = (c[(k + 1) % 3] as f64 + rho * r * phi.cos()) as f32;
                o[(k + 2) % 3] = (c[(k + 2) % 3] as f64 + rho * r * phi.sin()) as f32;
                (o, d)
            });
            let bound = |i: usize, t: f64| {
                let q = sphere_quantities(rs[i].0, rs[i].1, c, radius);
                let s2 = (2.0 * gamma(6.0)).sqrt() * r;
                let qq = q.b.abs() + q.disc.max(0.0).sqrt();
                let ff = q.f_len * q.f_len + r * r;
                let x = (gamma(6.0) * ff + t.abs() * (gamma(2.0) * qq + s2))
                    / (qq * (1.0 - gamma(2.0)) - s2)
                    + U * t.abs();
                Some(x * (1.0 + 1.0 / 1_048_576.0))
            };
            // Band: Δ within its bound 2γ6 r² of 0 (the fractions keep |1 - ρ| ≥ 1e-3 ≫ 6u,
            // but f32 rounding of the lateral offset moves ρ a little).
            let band = |i: usize| {
                sphere_quantities(rs[i].0, rs[i].1, c, radius).disc.abs()
                    <= 2.0 * gamma(6.0) * r * r
            };
            run(&rs, c, radius, &bound, &band, &mut row);
        }
        print(&format!("r 1e-3 at D 1e{e}, axis rays"), &row);
        assert_eq!(row.stable_wrong, 0);
        assert_eq!(row.band, 0);
        all.rays += row.rays;
        all.text_wrong += row.text_wrong;
    }
    // The textbook discriminant cancels (b² ≈ 4ac ≈ 4D², Δ ≈ 4r²): it must get many wrong.
    assert!(
        all.text_wrong > all.rays / 10,
        "textbook wrong on {}",
        all.text_wrong
    );
}

/// 3b. Huge spheres (R = 1e2 … 1e6) seen from heights h = 1e-4 R … 1e-1 R above the surface,
/// rays within 45° of straight down (so |b| ≥ 0.7|f|, and every ray hits: the horizon is at
/// ≥ 56° for h ≤ 0.2 R; grazing rays are 3c).
/// The coordinates are rounded to f32, so h itself is only known to ~u·R: the guarantee is
/// scale-aware (absolute, in units of u·|f|), and the relative error grows like R/h.
///
/// Bound: the near root is t = c/q. c = f·f - r2 from f~ (3 component roundings) errs by
/// ≤ γ6(|f|² + r²); q = |b| + s ≥ |b| ≥ |f|/2 errs relatively by e_q ≤ 100u (b: γ4|f|; s: Δ ≥
/// R² - 0.5(R + h)² ≥ R²/4 so s ≥ R/2, and Δ's error ≤ γ12·3(R + h)² gives ≤ 41uR; / q);
/// so |t~ - t| ≤ (γ6(|f|² + r²) + |t| e_q)/(|q|(1 - e_q)) + u|t|, ≤ ~24 u|f| for small t.
#[test]
fn case3_huge_sphere_near_surface() {
    let mut g = SplitMix(0x5eed_0033);
    for e in [2, 4, 6] {
        let big = 10f64.powi(e);
        for hk in [1, 2, 3, 4] {
            let mut row = Row::default();
            for _ in 0..2_048 / LANES {
                let c = f32v([
                    g.range(-10.0, 10.0),
                    g.range(-10.0, 10.0),
                    g.range(-10.0, 10.0),
                ]);
                let radius = big as f32;
                let rs: [([f32; 3], [f32; 3]); LANES] = core::array::from_fn(|_| {
                    let n = g.unit();
                    let h = big * 10f64.powi(-hk) * g.range(1.0, 2.0);
                    let o = f32v(add(f64v(c), n, big + h));
                    // Within 45° of -n.
                    let d = loop {
                        let w = g.unit();
                        if dot(w, n) < -std::f64::consts::FRAC_1_SQRT_2 {
                            break w;
                        }
                    };
                    (o, f32v(d))
                });
                let bound = |i: usize, t: f64| {
                    let q = sphere_quantities(rs[i].0, rs[i].1, c, radius);
                    let e_q = 100.0 * U;
                    let qq = q.b.abs() + (q.a * q.disc.max(0.0)).sqrt();
                    let ff = q.f_len * q.f_len + big * big;
                    let x = (gamma(6.0) * ff + t.abs() * e_q) / (qq * (1.0 - e_q)) + U * t.abs();
                    // Only meaningful for rays the reference sees as well outside (c > 0).
                    (q.c > 0.0 && q.b < 0.0).then_some(x * (1.0 + 1.0 / 1_048_576.0))
                };
                run(&rs, c, radius, &bound, &|_| false, &mut row);
            }
            print(&format!("R 1e{e}, h ~1e-{hk} R, within 45 deg"), &row);
            assert_eq!(row.stable_wrong, 0);
            assert_eq!(row.ref_hits, row.rays);
        }
    }
}

/// 3c. Tangent rays: the line passes at |l| = r(1 ± 10^-k), k = 1 … 7, from 1 to 30 radii away.
/// Hit/miss is asserted outside the band |Δ| ≤ 32u(|f| r + r²): Δ = r² - |l|² errs by
/// 2|l| e_l + e_l² + γ3(r² + |l|²) with e_l ≤ 8u|f| (l = f - d(b/a): f rounded once, b/a and
/// the product ≤ γ6 relative, one subtraction), i.e. ≤ 16u|f||l| + 2γ3 r² + O(u²) ≤ the band.
/// t is only reported: near Δ = 0 it moves by √(error of Δ) — ill-conditioned by nature.
#[test]
fn case3_tangent_rays() {
    let mut g = SplitMix(0x5eed_0303);
    for k in 1..=7 {
        let mut row = Row::default();
        for _ in 0..4_096 / LANES {
            let c = f32v([g.range(-5.0, 5.0), g.range(-5.0, 5.0), g.range(-5.0, 5.0)]);
            let radius = g.log(-1.0, 1.0) as f32;
            let r = radius as f64;
            let rs: [([f32; 3], [f32; 3]); LANES] = core::array::from_fn(|_| {
                let d = g.unit();
                let p = norm(cross(d, g.unit()));
                let sgn = if g.chance(0.5) { 1.0 } else { -1.0 };
                let h = r * (1.0 + sgn * 10f64.powi(-k));
                let o = add(add(f64v(c), p, h), d, -g.log(0.0, 1.5) * r);
                (f32v(o), f32v(d))
            });
            let band = |i: usize| {
                let q = sphere_quantities(rs[i].0, rs[i].1, c, radius);
                q.disc.abs() <= 32.0 * U * (q.f_len * r + r * r)
            };
            run(&rs, c, radius, &|_, _| None, &band, &mut row);
        }
        print(&format!("tangent, |l| = r(1 +- 1e-{k})"), &row);
        assert_eq!(row.stable_wrong, 0);
        // Band cases appear only where 10^-k approaches the band's 32u·31 ≈ 6e-5 relative.
        if k <= 3 {
            assert_eq!(row.band, 0);
        }
    }
}
