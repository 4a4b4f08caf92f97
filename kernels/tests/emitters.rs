//! Light and lens sampling kernels (`luch_kernels::emitters`) against their f64 twins
//! (`reference::emitters`), plus the statistics of what they sample.
//!
//! # Notation and tolerances
//! U = 2⁻²⁴ (f32 unit roundoff), γ(n) = nU/(1 − nU). Error budgets are first-order sums of
//! relative errors along each kernel's operations (one U per rounding, Higham §3), written next
//! to the step they bound; the sums are widened by 5% for second-order terms, and a tiny
//! absolute slack covers the f64 reference (which evaluates the same well-conditioned forms, so
//! its own error is the same budget scaled by 2⁻²⁹). Two facts are taken from
//! `tests/rng_sampling.rs`, which pins them: the concentric map's x, y are within
//! XY_ERR·ρ of the f64 map per component (4.5U + TRIG_ERR, and proportional to ρ since every
//! term of that derivation scales with |r|), and `wide`'s sin_cos on [−π/4, π/4] is within
//! TRIG_ERR = 1.2e-7 absolute.
//!
//! Statistical tests: chi-square statistics are compared with the upper 1e-4 quantile of
//! chi-square (Wilson–Hilferty approximation: (X/k)^(1/3) ~ N(1 − 2/(9k), 2/(9k)), good to
//! well under 1% at these k), and Monte-Carlo means with kσ̂/√N, k = 5 (two-sided p ≈ 6e-7),
//! plus the derived f32 bias bound where it matters. Fixed seeds throughout.

use core::f64::consts::PI;
use luch_kernels::emitters::{
    concentric_disk, filter_box, filter_gaussian, filter_gaussian_mitsuba, filter_tent, lens_point,
    sphere_light_in_shell, sphere_light_pdf, sphere_light_pdf_at, sphere_light_sample,
    spot_cone_params, spot_falloff, triangle_point, SpotCone, SPHERE_SHELL_EPS,
};
use luch_kernels::lanes::V3;
use luch_kernels::reference::emitters::{
    concentric_disk_ref, filter_box_ref, filter_gaussian_mitsuba_ref, filter_gaussian_ref,
    filter_tent_ref, lens_point_ref, sphere_light_pdf_at_ref, sphere_light_sample_ref,
    spot_falloff_ref, triangle_point_ref, SphereSampleRef,
};
use luch_kernels::reference::sampling::onb_ref;
use luch_kernels::simd::{lane, lane_true, Vf, LANES};

mod common;
use common::{gamma, SplitMix};

const U: f64 = 1.0 / 16_777_216.0;
const TRIG_ERR: f64 = 1.2e-7;
/// Per-component error of the concentric map relative to ρ (see the module doc).
const XY_ERR: f64 = 4.5 * U + TRIG_ERR;
/// Relative error of the kernel's ρ² = x² + y² against the f64 map's: r rounds (2U once
/// squared), cos² + sin² of the computed angle is 1 within 2√2·TRIG_ERR, x and y round (2U),
/// the square and the fused sum (2U).
const XI_ERR: f64 = 6.0 * U + 2.0 * core::f64::consts::SQRT_2 * TRIG_ERR;
/// The largest uniform (24-bit grid).
const TOP: f32 = 1.0 - 1.0 / 16_777_216.0;

fn vf(f: impl FnMut(usize) -> f32) -> Vf {
    Vf::new(core::array::from_fn(f))
}

fn v3(v: [[f32; 3]; LANES]) -> V3 {
    V3::new(vf(|i| v[i][0]), vf(|i| v[i][1]), vf(|i| v[i][2]))
}

fn get(v: &V3, i: usize) -> [f64; 3] {
    [lane(v.x, i), lane(v.y, i), lane(v.z, i)].map(|x| x as f64)
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn f64v(a: [f32; 3]) -> [f64; 3] {
    a.map(|x| x as f64)
}

fn chi2_upper(k: f64) -> f64 {
    // Upper 1e-4 standard normal quantile.
    let z = 3.719_016;
    let v = 2.0 / (9.0 * k);
    k * (1.0 - v + z * v.sqrt()).powi(3)
}

fn chi_square(counts: &[u64], expected: &[f64]) -> f64 {
    counts
        .iter()
        .zip(expected)
        .map(|(&c, &e)| (c as f64 - e).powi(2) / e)
        .sum()
}

/// Chi-square of `counts` against equal expected counts, asserted at 1e-4.
fn assert_uniform(name: &str, counts: &[u64]) {
    let n: u64 = counts.iter().sum();
    let e = vec![n as f64 / counts.len() as f64; counts.len()];
    let chi2 = chi_square(counts, &e);
    let hi = chi2_upper(counts.len() as f64 - 1.0);
    println!(
        "{name}: chi-square {chi2:.1} over {} cells (accept < {hi:.1})",
        counts.len()
    );
    assert!(chi2 < hi, "{name}: chi-square {chi2}");
}

/// Random uniforms with the edges mixed in: 0, the largest, 1/2, wedge diagonals.
fn uniforms(g: &mut SplitMix) -> (Vf, Vf) {
    let special = [0.0, TOP, 0.5, 0.25, 0.75, 1.0 / 16_777_216.0];
    let pick = |g: &mut SplitMix| {
        if g.next().is_multiple_of(16) {
            special[(g.next() % special.len() as u64) as usize]
        } else {
            g.u24()
        }
    };
    let a: [f32; LANES] = core::array::from_fn(|_| pick(g));
    let b: [f32; LANES] = core::array::from_fn(|i| {
        if g.next().is_multiple_of(8) {
            a[i]
        } else {
            pick(g)
        }
    });
    (vf(|i| a[i]), vf(|i| b[i]))
}

// ---------------------------------------------------------------------------------------------
// Triangle

#[test]
fn triangle_point_matches_reference() {
    // b1 = √u1 (1 − u2): sqrt (U), 1 − u2 (exact for u2 ≥ 1/2, else ≤ U/2 on a value ≥ 1/2: U),
    // product (U) → 3U; b2 = √u1 u2: 2U. t = fma(e2, b2, p0) rounds once (U|t|), the outer fma
    // once (U|q|). So |Δq_i| ≤ 3U|b1 e1_i| + 2U|b2 e2_i| + U|t_i| + U|q_i|, widened by 5%.
    let mut g = SplitMix(11);
    let mut worst = 0.0f64;
    let mut n = 0usize;
    for _ in 0..(1 << 17) / LANES {
        let scale = 2f64.powf(g.range(-20.0, 20.0));
        let off = g.unit().map(|x| x * scale * g.range(0.0, 100.0));
        let tri: [[[f32; 3]; 3]; LANES] = core::array::from_fn(|_| {
            let p0 = core::array::from_fn(|i| (off[i] + g.range(-1.0, 1.0) * scale) as f32);
            let e1 = g.unit().map(|x| (x * scale * g.range(0.01, 2.0)) as f32);
            let e2 = g.unit().map(|x| (x * scale * g.range(0.01, 2.0)) as f32);
            [p0, e1, e2]
        });
        let (u1, u2) = uniforms(&mut g);
        let col = |k: usize| v3(core::array::from_fn(|i| tri[i][k]));
        let q = triangle_point(&col(0), &col(1), &col(2), u1, u2);
        for (i, t) in tri.iter().enumerate() {
            let (a, b) = (lane(u1, i), lane(u2, i));
            let r = triangle_point_ref(t[0], t[1], t[2], a, b);
            let qk = get(&q, i);
            let s = (a as f64).sqrt();
            let (b1, b2) = (s * (1.0 - b as f64), s * b as f64);
            for c in 0..3 {
                let tt = t[0][c] as f64 + b2 * t[2][c] as f64;
                let bound = 1.05
                    * (3.0 * U * (b1 * t[1][c] as f64).abs()
                        + 2.0 * U * (b2 * t[2][c] as f64).abs()
                        + U * tt.abs()
                        + U * r[c].abs())
                    + 1e-300;
                let e = (qk[c] - r[c]).abs();
                worst = worst.max(e / bound);
                assert!(
                    e <= bound,
                    "u = ({a}, {b}), tri {t:?}: comp {c} err {e:e} > {bound:e}"
                );
            }
            n += 1;
        }
    }
    println!("triangle_point: {n} samples, max err/bound {worst:.3}");
    assert!(n >= 100_000);
}

#[test]
fn triangle_point_is_uniform_over_equal_area_cells() {
    // 16² congruent sub-triangles of the barycentric grid (each 1/256 of the area): cell
    // (i, j) with i = ⌊16 b1⌋, j = ⌊16 b2⌋, upright or inverted by the fractional parts.
    let p0 = [0.3f32, -1.2, 2.0];
    let e1 = [1.7f32, 0.4, -0.2];
    let e2 = [-0.3f32, 1.1, 0.9];
    let (p0f, e1f, e2f) = (f64v(p0), f64v(e1), f64v(e2));
    let mut counts = vec![0u64; 256];
    let mut g = SplitMix(12);
    let n_side = 16.0;
    let (d11, d12, d22) = (dot(e1f, e1f), dot(e1f, e2f), dot(e2f, e2f));
    let det = d11 * d22 - d12 * d12;
    for _ in 0..(1 << 20) / LANES {
        let u1 = vf(|_| g.u24());
        let u2 = vf(|_| g.u24());
        let q = triangle_point(&V3::splat(p0), &V3::splat(e1), &V3::splat(e2), u1, u2);
        for i in 0..LANES {
            let w = sub(get(&q, i), p0f);
            let (w1, w2) = (dot(w, e1f), dot(w, e2f));
            let b1 = (d22 * w1 - d12 * w2) / det;
            let b2 = (d11 * w2 - d12 * w1) / det;
            let (x, y) = (b1 * n_side, b2 * n_side);
            let (ci, cj) = (x.floor().clamp(0.0, 15.0), y.floor().clamp(0.0, 15.0));
            // Row ci has cells: upright (fx + fy < 1) for cj ≤ 15 − ci, inverted for cj < 15 − ci.
            let upper = (x - ci) + (y - cj) >= 1.0 && ci + cj < 15.0;
            let (ci, cj) = (ci as usize, cj as usize);
            let row_start: usize = (0..ci).map(|r| 2 * (16 - r) - 1).sum();
            let idx = row_start + 2 * cj.min(15 - ci) + upper as usize;
            counts[idx.min(255)] += 1;
        }
    }
    assert_uniform("triangle barycentric cells", &counts);
}

// ---------------------------------------------------------------------------------------------
// Concentric disk and lens

#[test]
fn concentric_disk_and_lens_match_reference_and_stay_in_the_disk() {
    // x, y within XY_ERR·ρ per component (the module doc); the lens multiplies by R once (U).
    // |(x, y)| ≤ |r| sqrt(c² + s²)(1 + U)... ≤ 1 + √2·TRIG_ERR + 2U, then ·R (1 + U).
    let mut g = SplitMix(13);
    let mut worst = 0.0f64;
    let mut max_rho = 0.0f64;
    let mut n = 0;
    for _ in 0..(1 << 17) / LANES {
        let (u1, u2) = uniforms(&mut g);
        let radius = g.range(0.001, 3.0) as f32;
        let (x, y) = concentric_disk(u1, u2);
        let (lx, ly) = lens_point(u1, u2, radius);
        for i in 0..LANES {
            let (a, b) = (lane(u1, i), lane(u2, i));
            let (rx, ry) = concentric_disk_ref(a, b);
            let rho = (rx * rx + ry * ry).sqrt();
            let bound = XY_ERR * rho + 1e-15;
            let e = (lane(x, i) as f64 - rx)
                .abs()
                .max((lane(y, i) as f64 - ry).abs());
            assert!(e <= bound, "u = ({a}, {b}): disk err {e:e}");
            let (rlx, rly) = lens_point_ref(a, b, radius);
            let lb = (XY_ERR + U) * rho * radius as f64 + 1e-15;
            let el = (lane(lx, i) as f64 - rlx)
                .abs()
                .max((lane(ly, i) as f64 - rly).abs());
            assert!(el <= lb, "u = ({a}, {b}): lens err {el:e}");
            worst = worst.max(e / bound).max(el / lb);
            let kr = (lane(x, i) as f64).hypot(lane(y, i) as f64);
            max_rho = max_rho.max(kr);
            assert!(kr <= 1.0 + core::f64::consts::SQRT_2 * TRIG_ERR + 2.0 * U);
            let lr = (lane(lx, i) as f64).hypot(lane(ly, i) as f64);
            assert!(lr <= radius as f64 * (1.0 + core::f64::consts::SQRT_2 * TRIG_ERR + 3.0 * U));
            n += 1;
        }
    }
    println!(
        "concentric_disk/lens_point: {n} samples, max err/bound {worst:.3}, max |xy| {max_rho}"
    );
    assert!(n >= 100_000);
}

/// Equal-area rings (ρ² in 16 equal steps) × 16 sectors of the unit disk.
fn disk_cell(x: f64, y: f64) -> usize {
    let ring = ((x * x + y * y) * 16.0).floor().clamp(0.0, 15.0) as usize;
    let sector = ((y.atan2(x) + PI) / (2.0 * PI) * 16.0)
        .floor()
        .clamp(0.0, 15.0) as usize;
    ring * 16 + sector
}

#[test]
fn disk_and_lens_points_are_uniform() {
    let mut g = SplitMix(14);
    let mut disk = vec![0u64; 256];
    let mut lens = vec![0u64; 256];
    let radius = 0.37f32;
    for _ in 0..(1 << 20) / LANES {
        let u1 = vf(|_| g.u24());
        let u2 = vf(|_| g.u24());
        let (x, y) = concentric_disk(u1, u2);
        let (lx, ly) = lens_point(u1, vf(|_| g.u24()), radius);
        for i in 0..LANES {
            disk[disk_cell(lane(x, i) as f64, lane(y, i) as f64)] += 1;
            let r = radius as f64;
            lens[disk_cell(lane(lx, i) as f64 / r, lane(ly, i) as f64 / r)] += 1;
        }
    }
    assert_uniform("concentric disk rings x sectors", &disk);
    assert_uniform("lens rings x sectors", &lens);
}

#[test]
fn concentric_map_preserves_area_up_to_pi() {
    // Central differences of the f64 map, h = 1e-5, at points at least 0.2 from the centre
    // (|a|, |b| measured from the middle) and 1e-3 from the wedge diagonals and edges.
    // Truncation: |f'''| h²/6 per partial with |f'''| ≤ (π/4)³·6/|a|³ + 6·π/4/|a|² ≲ 300 at
    // |a| ≥ 0.2, so 5e-9 per partial; four partials of size ≤ 2(1 + π/4) < 3.6 make the
    // determinant's error ≤ 4·3.6·5e-9 < 1e-7, and f64 rounding adds 2·2⁻⁵³/h·3.6·4 < 1e-9.
    // The f32 kernel at h = 2⁻⁹: each partial errs by ≤ 2·XY_ERR/(2h) from rounding plus
    // truncation 300·h²/6 (1.9e-4 + 1.9e-4), so the determinant by ≤ 4·3.6·3.8e-4 < 6e-3.
    let mut g = SplitMix(15);
    let (mut worst_ref, mut worst_k) = (0.0f64, 0.0f64);
    let mut n = 0;
    while n < 20_000 {
        let (u1, u2) = (g.range(0.01, 0.99), g.range(0.01, 0.99));
        let (a, b) = (2.0 * u1 - 1.0, 2.0 * u2 - 1.0);
        if a.abs().max(b.abs()) < 0.2 || (a.abs() - b.abs()).abs() < 2e-3 {
            continue;
        }
        let map = |x: f64, y: f64| concentric_disk_ref(x as f32, y as f32);
        // f32 inputs: step from f32-rounded points so that the difference is exactly h.
        // Multiples of 2⁻²⁰, so that u ± 2⁻¹⁷ and u ± 2⁻⁹ are exact f32 values.
        let grid = |u: f64| (u * 1_048_576.0).round() / 1_048_576.0;
        let (u1, u2) = (grid(u1), grid(u2));
        let h = 1.0 / 131_072.0; // 2⁻¹⁷ ≈ 7.6e-6, exactly representable.
        let d = |du: f64, dv: f64| {
            let p = map(u1 + du, u2 + dv);
            let m = map(u1 - du, u2 - dv);
            ((p.0 - m.0) / (2.0 * h), (p.1 - m.1) / (2.0 * h))
        };
        let (xu, yu) = d(h, 0.0);
        let (xv, yv) = d(0.0, h);
        let det = (xu * yv - xv * yu).abs();
        worst_ref = worst_ref.max((det - PI).abs());
        assert!((det - PI).abs() < 1e-6, "u = ({u1}, {u2}): |J| = {det}");
        // The kernel, at f32 grid steps.
        let hk = 1.0 / 512.0;
        if a.abs().max(b.abs()) < 0.3 || (a.abs() - b.abs()).abs() < 0.02 {
            n += 1;
            continue;
        }
        let k = |du: f64, dv: f64| {
            let (x, y) = concentric_disk(Vf::splat((u1 + du) as f32), Vf::splat((u2 + dv) as f32));
            (lane(x, 0) as f64, lane(y, 0) as f64)
        };
        let dk = |du: f64, dv: f64| {
            let (p, m) = (k(du, dv), k(-du, -dv));
            ((p.0 - m.0) / (2.0 * hk), (p.1 - m.1) / (2.0 * hk))
        };
        let (xu, yu) = dk(hk, 0.0);
        let (xv, yv) = dk(0.0, hk);
        let detk = (xu * yv - xv * yu).abs();
        worst_k = worst_k.max((detk - PI).abs());
        assert!(
            (detk - PI).abs() < 6e-3,
            "kernel u = ({u1}, {u2}): |J| = {detk}"
        );
        n += 1;
    }
    println!("concentric Jacobian: max |J - pi| reference {worst_ref:.2e} (< 1e-6), kernel {worst_k:.2e} (< 6e-3)");
}

// ---------------------------------------------------------------------------------------------
// Sphere light

/// Derived error budget of the kernel's cone sample against the reference: (relative error of
/// the pdf, absolute error of the unit normal). One line per kernel step (see emitters.rs).
fn cone_bounds(rf: &SphereSampleRef) -> (f64, f64) {
    let (s, cm) = (rf.s, rf.cm);
    let c2 = cm * cm;
    // p − c (U per component), |p−c|² by fmas (γ(3) on positive terms, 2U from p − c): 5U;
    // sqrt: 3.5U; 1/d: 4.5U; s = r/d: 5.5U.
    let e_s = 5.5 * U;
    // c2 = fma(−s, s, 1): |Δ| ≤ 2 e_s s² + U c2.
    let e_c2 = 2.0 * e_s * s * s / c2 + U;
    let e_cm = e_c2 / 2.0 + U;
    let e_op = cm * e_cm / (1.0 + cm) + U;
    // w = (s·s)/(1 + cm): s² (2e_s + U), the division (U).
    let e_w = 2.0 * e_s + U + e_op + U;
    // pdf = 1/(fl(2π)·w): 2π to f32 (0.5U), product and quotient (2U).
    let e_pdf = e_w + 2.5 * U;
    let xi = rf.xi;
    let xw = xi * s * s / (1.0 + cm);
    let e_xw = XI_ERR + e_w + U;
    let cos_t = rf.cos_t;
    let e_ct = xw * e_xw / cos_t + U;
    let e_2m = xw * e_xw / (2.0 - xw) + U;
    let e_k = XI_ERR + e_2m + e_op + 2.0 * U;
    let e_cpc = e_ct.max(e_cm) + U;
    // 1 − ξ = z² (z within γ(2)): 5U.
    let e_omk = 5.0 * U + e_cpc + e_op + 2.0 * U;
    let e_somk = e_omk / 2.0 + U;
    let e_ca = (e_s + e_k).max(e_ct + e_somk + U) + U;
    let e_den = (e_s + e_somk).max(e_ct) + U;
    let e_g = e_c2 + (e_2m + e_op + U) / 2.0 + 2.0 * U + e_den + U;
    // The frame: a = (p − c)/d within 6.5U (direction U, length 5.5U); the Duff basis is
    // Lipschitz with constant √7 < 2.65 in a (its Jacobian's Frobenius norm on |a| ≈ 1) and
    // rounds within γ(5) per component (rng_sampling.rs): |ΔT|, |ΔB| ≤ 2.65·6.5U + √3 γ(5).
    let e_a = 6.5 * U;
    let e_t = 2.65 * e_a + 3f64.sqrt() * gamma(5.0);
    let sq2 = core::f64::consts::SQRT_2;
    // n = cos α a + g x T + g y B: local components (x, y within XY_ERR·ρ, g, the products),
    // the frame, local_to_world's three fmas per component (γ(3)·√3 per component, 9U as a
    // vector), then the normalisation (length to 4.5U, direction U).
    let pre = rf.cos_a * (e_ca + e_a) + rf.sin_a * (sq2 * XY_ERR + e_g + U + sq2 * e_t) + 9.0 * U;
    (1.05 * e_pdf + 1e-13, 1.05 * (pre + 5.5 * U) + 1e-13)
}

/// Error of the kernel's shell/inside normal (2xz, 2yz, z² − ρ²) against the reference's:
/// x, y within XY_ERR·ρ and z within γ(2): the first two components within 2zρ(√2 XY_ERR +
/// 3U) as a pair, the third within 5U z² + XI_ERR ρ² + U; then the normalisation (5.5U).
fn area_normal_bound(rf: &SphereSampleRef) -> f64 {
    let (rho, z) = (rf.xi.sqrt(), rf.omxi.sqrt());
    let xy = 2.0 * z * rho * (core::f64::consts::SQRT_2 * XY_ERR + 3.0 * U);
    let zc = 5.0 * U * rf.omxi + XI_ERR * rf.xi + U;
    1.05 * ((xy * xy + zc * zc).sqrt() + 5.5 * U) + 1e-13
}

/// Relative error bound of the area pdf (|p−q|/r)²/(4π|cos|), given the normal's error e_n,
/// and the absolute error bound of n·(p − q) (for the visibility decision).
fn area_pdf_bound(p: [f64; 3], rf: &SphereSampleRef, r: f64, e_n: f64) -> (f64, f64) {
    let q = rf.point;
    let pq = sub(p, q);
    let dist = norm(pq);
    // q = fma(n, r, c): r·e_n + U|q|; p − q adds U·dist; |p − q|: (Δpq/dist + γ(3)/2 + U).
    let dq = r * e_n + U * norm(q);
    let dpq = dq + U * dist;
    let e_dist = dpq / dist + 2.5 * U;
    let e_ratio = e_dist + U;
    // n·(p − q): e_n·dist + |n|·Δpq + γ(3)·Σ|n_i||pq_i| (≤ γ(3)·dist·(1 + 4.5U)).
    let ddot = e_n * dist + dpq + gamma(3.0) * dist * (1.0 + 5.0 * U);
    let dotr = dot(rf.normal, pq);
    let e_cos = ddot / dotr.abs() + e_dist + U;
    (
        1.05 * (2.0 * e_ratio + e_cos + 4.0 * U) + 1e-13,
        1.05 * ddot + 1e-300,
    )
}

/// A random sphere light and shading points around it: (c, r, p per lane).
fn sphere_case(g: &mut SplitMix) -> ([f32; 3], f32, [[f32; 3]; LANES]) {
    let scale = 2f64.powf(g.range(-10.0, 10.0));
    let far = if g.next().is_multiple_of(4) {
        g.range(0.0, 1000.0)
    } else {
        0.0
    };
    let c = g
        .unit()
        .map(|x| (x * scale * far + g.range(-1.0, 1.0) * scale) as f32);
    let r = (scale * g.range(0.1, 1.0)) as f32;
    let eps = SPHERE_SHELL_EPS as f64;
    let ps = core::array::from_fn(|_| {
        let dir = g.unit();
        let rr = r as f64;
        let d = match g.next() % 20 {
            0..=2 => rr * g.f(),
            3 => rr * (1.0 + eps * g.f()),
            4..=5 => rr * (1.0 + eps * g.range(1.0, 4.0)),
            6..=14 => rr * 2f64.powf(g.range(0.01, 10.0)),
            _ => rr * 2f64.powf(g.range(10.0, 50.0)),
        };
        core::array::from_fn(|k| (c[k] as f64 + dir[k] * d) as f32)
    });
    (c, r, ps)
}

#[derive(Default, Debug)]
struct SphereStats {
    n: usize,
    cone: usize,
    shell: usize,
    inside: usize,
    borderline: usize,
    ill_conditioned_pdf: usize,
    grazing_within_bound: usize,
    grazing_random: usize,
    worst_pdf: f64,
    worst_n: f64,
    worst_q: f64,
    worst_on_sphere: f64,
}

#[test]
fn sphere_light_sample_matches_reference() {
    let mut g = SplitMix(21);
    let mut st = SphereStats::default();
    let eps = SPHERE_SHELL_EPS as f64;
    for _ in 0..(1 << 17) / LANES {
        let (c, r, ps) = sphere_case(&mut g);
        let (u1, u2) = uniforms(&mut g);
        let pv = v3(ps);
        let (cv, rv) = (V3::splat(c), Vf::splat(r));
        let smp = sphere_light_sample(&pv, &cv, rv, u1, u2);
        let pdf_only = sphere_light_pdf(&pv, &cv, rv);
        let shell_v = sphere_light_in_shell(&pv, &cv, rv);
        for (i, &p) in ps.iter().enumerate() {
            st.n += 1;
            let (a, b) = (lane(u1, i), lane(u2, i));
            let rf = sphere_light_sample_ref(p, c, r, a, b);
            let (pf, cf, rr) = (f64v(p), f64v(c), r as f64);
            let ctx = format!("p {p:?} c {c:?} r {r} u ({a}, {b})");
            let qk = get(&smp.point, i);
            let nk = get(&smp.normal, i);
            let pk = lane(smp.pdf, i) as f64;
            let valid = lane_true(smp.valid, i);
            for x in qk.iter().chain(&nk).chain([&pk]) {
                assert!(x.is_finite(), "{ctx}: non-finite output");
            }
            // On the sphere: |n| − 1 ≤ 4.5U after the normalisation, q = fma(n, r, c) rounds
            // each component once.
            let on = (norm(sub(qk, cf)) - rr).abs();
            let on_bound = 1.01 * (4.5 * U * rr + U * norm(qk)) + 1e-300;
            assert!(
                on <= on_bound,
                "{ctx}: | |q-c| - r | = {on:e} > {on_bound:e}"
            );
            st.worst_on_sphere = st.worst_on_sphere.max(on / on_bound);
            // The regime decision (|p−c|² vs (r(1+ε))², ≤ 8U relative apart) may differ only
            // where the exact distance is that close to the shell's edge.
            let d = norm(sub(pf, cf));
            let shell_k = lane_true(shell_v, i);
            let near_edge =
                (d / (rr * (1.0 + eps)) - 1.0).abs() <= 8.0 * U || (d / rr - 1.0).abs() <= 8.0 * U;
            if near_edge {
                st.borderline += 1;
                continue;
            }
            assert_eq!(shell_k, rf.shell);
            if !rf.shell {
                st.cone += 1;
                let (e_pdf, e_n) = cone_bounds(&rf);
                assert_eq!(valid, rf.valid, "{ctx}: validity");
                assert_eq!(
                    lane(pdf_only, i).to_bits(),
                    lane(smp.pdf, i).to_bits(),
                    "{ctx}"
                );
                if !valid {
                    assert_eq!(pk, 0.0);
                    continue;
                }
                let ep = (pk / rf.pdf - 1.0).abs();
                assert!(ep <= e_pdf, "{ctx}: pdf rel err {ep:e} > {e_pdf:e}");
                let en = norm(sub(nk, rf.normal));
                assert!(en <= e_n, "{ctx}: normal err {en:e} > {e_n:e} ({rf:?})");
                let eq = norm(sub(qk, rf.point));
                let q_bound = rr * e_n + U * norm(qk) * 1.01;
                assert!(eq <= q_bound, "{ctx}: point err {eq:e} > {q_bound:e}");
                st.worst_pdf = st.worst_pdf.max(ep / e_pdf);
                st.worst_n = st.worst_n.max(en / e_n);
                st.worst_q = st.worst_q.max(eq / q_bound);
                // Visible from p: (q − c)·(p − q) ≥ 0 for the exact sample; the f32 point is
                // within q_bound of it, which moves the product by ≤ q_bound (|p−q| + r + q_bound).
                let vis = dot(sub(qk, cf), sub(pf, qk));
                let dist = norm(sub(pf, qk));
                // The exact sample's margin is r |p − q| cos at q = r |p − q| sqrt(1 − k).
                let tol = q_bound * (dist + rr + q_bound);
                let margin = rr * norm(sub(pf, rf.point)) * (1.0 - rf.k).max(0.0).sqrt();
                if margin > tol {
                    assert!(vis > 0.0, "{ctx}: sampled point faces away ({vis:e})");
                } else {
                    st.grazing_within_bound += 1;
                    // The rim (ρ = 1) is reached exactly by u = 0 or 1 − 2⁻²⁴ in either
                    // coordinate, which `uniforms` injects on purpose; random grid uniforms
                    // get within rounding of it with probability ~1e-4.
                    let special = |x: f32| x == 0.0 || x == TOP || x == U as f32;
                    if !special(a) && !special(b) {
                        st.grazing_random += 1;
                    }
                }
            } else {
                st.shell += 1;
                st.inside += rf.inside as usize;
                assert_eq!(lane(pdf_only, i), 0.0);
                let e_n = area_normal_bound(&rf);
                let en = norm(sub(nk, rf.normal));
                assert!(en <= e_n, "{ctx}: area normal err {en:e} > {e_n:e}");
                st.worst_n = st.worst_n.max(en / e_n);
                let (e_pdf, ddot) = area_pdf_bound(pf, &rf, rr, e_n);
                let dotr = dot(rf.normal, sub(pf, rf.point));
                if dotr.abs() <= ddot || e_pdf > 0.5 {
                    // q is within rounding of p's horizon (or of p): visibility and pdf are
                    // decided by rounding.
                    st.ill_conditioned_pdf += 1;
                    continue;
                }
                assert_eq!(valid, rf.valid, "{ctx}: area validity ({rf:?})");
                if valid {
                    let ep = (pk / rf.pdf - 1.0).abs();
                    assert!(ep <= e_pdf, "{ctx}: area pdf rel err {ep:e} > {e_pdf:e}");
                    st.worst_pdf = st.worst_pdf.max(ep / e_pdf);
                } else {
                    assert_eq!(pk, 0.0);
                }
            }
        }
    }
    println!("sphere_light_sample: {st:?}");
    assert!(st.n >= 100_000 && st.cone > 50_000 && st.shell > 10_000 && st.inside > 5_000);
    // Borderline cases need the distance within 8U of r or r(1 + ε): probability ~1e-6 each.
    assert!(st.borderline <= 10, "{} borderline", st.borderline);
    // Ill-conditioned area samples: q within ~1e-5 r of p or of its horizon; only samples
    // from p within the shell outside the sphere, in a cap of relative area ~ε/4 ... bounded.
    assert!(st.ill_conditioned_pdf * 200 <= st.shell, "{st:?}");
    assert!(st.grazing_random * 1000 <= st.cone, "{st:?}");
}

#[test]
fn sphere_pdf_at_matches_reference_and_the_sampler() {
    // pdf_at(q) for the sampler's own q: outside the shell bit-equal to sphere_light_pdf (same
    // code); within it against the f64 pdf at the same f32 q, with the area-pdf budget (the
    // normal recomputed from q: |q − c| normalised, ≤ 4.5U·... taken as 6U + U|q|/r).
    let mut g = SplitMix(22);
    let (mut n, mut shell, mut skipped) = (0usize, 0usize, 0usize);
    let mut worst = 0.0f64;
    for _ in 0..(1 << 15) / LANES {
        let (c, r, ps) = sphere_case(&mut g);
        let (u1, u2) = uniforms(&mut g);
        let pv = v3(ps);
        let (cv, rv) = (V3::splat(c), Vf::splat(r));
        let smp = sphere_light_sample(&pv, &cv, rv, u1, u2);
        let at = sphere_light_pdf_at(&pv, &cv, rv, &smp.point);
        let only = sphere_light_pdf(&pv, &cv, rv);
        let in_shell = sphere_light_in_shell(&pv, &cv, rv);
        for (i, &p) in ps.iter().enumerate() {
            n += 1;
            let qk: [f32; 3] = [
                lane(smp.point.x, i),
                lane(smp.point.y, i),
                lane(smp.point.z, i),
            ];
            if !lane_true(in_shell, i) {
                assert_eq!(lane(at, i).to_bits(), lane(only, i).to_bits());
                continue;
            }
            shell += 1;
            let want = sphere_light_pdf_at_ref(p, c, r, qk);
            // Reuse the area budget with the reference quantities at the f32 point.
            let (pf, cf, rr) = (f64v(p), f64v(c), r as f64);
            let qf = f64v(qk);
            let nrm = sub(qf, cf).map(|x| x / norm(sub(qf, cf)));
            let e_n = 6.0 * U + 2.0 * U * norm(qf) / rr;
            let fake = SphereSampleRef {
                point: qf,
                normal: nrm,
                ..sphere_light_sample_ref(p, c, r, 0.0, 0.0)
            };
            let (e_pdf, ddot) = area_pdf_bound(pf, &fake, rr, e_n);
            let dotr = dot(nrm, sub(pf, qf));
            if dotr.abs() <= ddot || e_pdf > 0.5 {
                skipped += 1;
                continue;
            }
            let got = lane(at, i) as f64;
            if want == 0.0 {
                assert_eq!(got, 0.0);
            } else {
                let e = (got / want - 1.0).abs();
                worst = worst.max(e / e_pdf);
                assert!(
                    e <= e_pdf,
                    "p {p:?} q {qk:?}: pdf_at rel err {e:e} > {e_pdf:e}"
                );
                // And it agrees with the sampler's own pdf within both budgets.
                let sp = lane(smp.pdf, i) as f64;
                if sp > 0.0 {
                    assert!((got / sp - 1.0).abs() <= 3.0 * e_pdf);
                }
            }
        }
    }
    println!("sphere_light_pdf_at: {n} samples, {shell} in the shell, {skipped} ill-conditioned, max err/bound {worst:.3}");
    assert!(skipped * 100 <= shell);
}

/// (direction ω, pdf, valid, the uniforms (u1, u2)).
type Sample = ([f64; 3], f64, bool, (f32, f32));

/// Samples `n` directions from `p` towards the sphere (c, r); returns per sample
/// (ω, pdf, valid, q).
fn sphere_samples(p: [f32; 3], c: [f32; 3], r: f32, n: usize, seed: u64) -> Vec<Sample> {
    let mut g = SplitMix(seed);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n / LANES {
        let u1 = vf(|_| g.u24());
        let u2 = vf(|_| g.u24());
        let s = sphere_light_sample(&V3::splat(p), &V3::splat(c), Vf::splat(r), u1, u2);
        for i in 0..LANES {
            let q = get(&s.point, i);
            let w = sub(q, f64v(p));
            let l = norm(w);
            out.push((
                w.map(|x| x / l),
                lane(s.pdf, i) as f64,
                lane_true(s.valid, i),
                (lane(u1, i), lane(u2, i)),
            ));
        }
    }
    out
}

#[test]
fn sphere_cone_directions_are_uniform_in_solid_angle() {
    // Uniform in the cone: (1 − cos θ)/(1 − cos θ_max) is uniform on [0, 1] and φ is uniform
    // and independent: 16 × 16 equal-probability cells.
    let cases: [([f32; 3], [f32; 3], f32); 3] = [
        ([0.0, 0.0, 0.0], [0.5, 2.0, -1.0], 0.8),
        ([0.1, 0.2, 0.3], [100.0, -20.0, 3.0], 1.0),
        // Just outside the shell: cos θ_max ≈ 0.06.
        ([1.0 + 2.0 / 1024.0, 0.0, 0.0], [0.0, 0.0, 0.0], 1.0),
    ];
    for (p, c, r) in cases {
        let (pf, cf) = (f64v(p), f64v(c));
        let d = norm(sub(cf, pf));
        let axis = sub(cf, pf).map(|x| x / d);
        let s = r as f64 / d;
        let cm = (1.0 - s * s).sqrt();
        let w = s * s / (1.0 + cm);
        let (t, b) = onb_ref(axis);
        let mut counts = vec![0u64; 256];
        let mut pdf_dev = 0.0f64;
        for (om, pdf, valid, _) in sphere_samples(p, c, r, 1 << 20, 31) {
            assert!(valid);
            // 1 − cos θ without cancellation: |ω − axis|²/2.
            let omc = norm(sub(om, axis)).powi(2) / 2.0;
            let i = ((omc / w * 16.0).floor() as usize).min(15);
            let phi = dot(om, b).atan2(dot(om, t)) + PI;
            let j = ((phi / (2.0 * PI) * 16.0).floor() as usize).min(15);
            counts[i * 16 + j] += 1;
            pdf_dev = pdf_dev.max((pdf * 2.0 * PI * w - 1.0).abs());
        }
        assert_uniform(&format!("cone directions p {p:?} c {c:?} r {r}"), &counts);
        // The pdf is the uniform-cone density within its derived budget.
        let (e_pdf, _) = cone_bounds(&sphere_light_sample_ref(p, c, r, 0.5, 0.5));
        println!("  pdf max rel deviation {pdf_dev:.2e} (budget {e_pdf:.2e})");
        assert!(pdf_dev <= e_pdf, "pdf deviates by {pdf_dev}");
    }
}

#[test]
fn sphere_light_irradiance_matches_the_analytic_value() {
    // A sphere of radiance L fully above the horizon of p (normal +z) at polar angle θ:
    // E = π L (r/d)² cos θ. Estimator L max(0, ω·n)/pdf; tolerance 5σ̂/√N plus the f32 bias
    // (per-sample relative error ≤ the pdf budget + the direction's, far below σ here).
    let lum = 2.5;
    let cases: [([f32; 3], f32); 3] = [
        ([1.0, 0.5, 3.0], 1.2),
        ([30.0, -10.0, 60.0], 2.0),
        ([0.0, 0.0, 1.5], 1.0),
    ];
    for (c, r) in cases {
        let cf = f64v(c);
        let d = norm(cf);
        let cos_theta = cf[2] / d;
        let s = r as f64 / d;
        assert!(cos_theta.acos() + s.asin() < PI / 2.0);
        let exact = PI * lum * s * s * cos_theta;
        let n = 1 << 20;
        let samples = sphere_samples([0.0; 3], c, r, n, 41);
        let vals: Vec<f64> = samples
            .iter()
            .map(|(om, pdf, valid, _)| {
                assert!(*valid);
                lum * om[2].max(0.0) / pdf
            })
            .collect();
        let mean = vals.iter().sum::<f64>() / n as f64;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        // f32 bias: per sample the pdf is within its budget e_pdf (cone_bounds) and ω·n within
        // |Δω| ≤ 2|Δq|/|p − q| ≤ 2(r·E_n + U|q|)/|p − q|, so the mean is biased by at most
        // the mean of value·(e_pdf + |Δω|/(ω·n)).
        let bias = samples
            .iter()
            .zip(&vals)
            .map(|(&(om, _, _, (a, b)), &v)| {
                let rf = sphere_light_sample_ref([0.0; 3], c, r, a, b);
                let (e_pdf, e_n) = cone_bounds(&rf);
                let dq = r as f64 * e_n + U * norm(rf.point);
                v * (e_pdf + 2.0 * dq / norm(rf.point) / om[2])
            })
            .sum::<f64>()
            / n as f64;
        let tol = 5.0 * (var / n as f64).sqrt() + bias;
        println!(
            "irradiance c {c:?} r {r}: MC {mean:.6} exact {exact:.6} (|diff| {:.2e}, tol {tol:.2e})",
            (mean - exact).abs()
        );
        assert!((mean - exact).abs() <= tol);
    }
}

#[test]
fn sphere_fallback_covers_the_right_solid_angle() {
    // Area sampling from within the shell: E[valid/pdf] is the solid angle of the visible part:
    // 4π from inside, 2π(1 − cos θ_max) from the shell outside the sphere. Tolerance 5σ̂/√N.
    // Outside, the valid fraction is the visible cap's area fraction (1 − r/d)/2 exactly:
    // binomial, |count − Np| ≤ 5 sqrt(Np(1 − p)).
    let r = 1.5f32;
    let c = [0.25f32, -0.5, 1.0];
    let n = 1 << 20;
    let eps = SPHERE_SHELL_EPS as f64;
    for (frac, dir) in [
        (0.0, [1.0, 0.0, 0.0]),
        (0.5, [0.0, 0.6, 0.8]),
        (0.9, [0.48, -0.6, 0.64]),
        (1.0 + eps / 2.0, [0.0, 0.0, 1.0]),
    ] {
        let p: [f32; 3] = core::array::from_fn(|k| (c[k] as f64 + dir[k] * frac * r as f64) as f32);
        let d = norm(sub(f64v(p), f64v(c)));
        let rr = r as f64;
        let samples = sphere_samples(p, c, r, n, 51);
        let vals: Vec<f64> = samples
            .iter()
            .map(|&(_, pdf, valid, _)| if valid { 1.0 / pdf } else { 0.0 })
            .collect();
        let count = samples.iter().filter(|s| s.2).count() as f64;
        let mean = vals.iter().sum::<f64>() / n as f64;
        let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n as f64 - 1.0);
        // Plus the f32 bias: the mean of the per-sample derived bounds |Δ(1/pdf)|.
        let bias = samples
            .iter()
            .filter(|s| s.2)
            .map(|&(_, pdf, _, (a, b))| {
                let rf = sphere_light_sample_ref(p, c, r, a, b);
                let e_n = area_normal_bound(&rf);
                area_pdf_bound(f64v(p), &rf, rr, e_n).0 / pdf
            })
            .sum::<f64>()
            / n as f64;
        let tol = 5.0 * (var / n as f64).sqrt() + bias;
        let (want, want_frac) = if d < rr {
            (4.0 * PI, 1.0)
        } else {
            let cm = (1.0 - (rr / d).powi(2)).sqrt();
            (2.0 * PI * (1.0 - cm), (1.0 - rr / d) / 2.0)
        };
        let ef = n as f64 * want_frac;
        let ftol = 5.0 * (ef * (1.0 - want_frac)).sqrt() + 1.0;
        println!(
            "fallback |p-c|/r = {:.6}: solid angle {mean:.4} (want {want:.4}, tol {tol:.3}), valid {count} (want {ef:.1} ± {ftol:.1})",
            d / rr
        );
        assert!((mean - want).abs() <= tol, "solid angle {mean} vs {want}");
        assert!((count - ef).abs() <= ftol, "valid count {count} vs {ef}");
    }
}

#[test]
fn sphere_light_adversarial_inputs_give_no_nan() {
    let top = TOP;
    let us = [0.0, top, 0.5, 1.0 / 16_777_216.0];
    let r = 0.75f32;
    let c = [1.0f32, -2.0, 0.5];
    let eps = SPHERE_SHELL_EPS;
    let mut ps: Vec<([f32; 3], f32)> = vec![
        ([c[0] + r, c[1], c[2]], r),               // on the surface, exactly
        ([c[0], c[1] - r, c[2]], r),               // on the surface, exactly
        (c, r),                                    // at the centre
        ([c[0] + r * (1.0 + eps), c[1], c[2]], r), // the shell's edge
        ([c[0] + r * (1.0 + eps) * (1.0 + 1e-6), c[1], c[2]], r), // just outside it
        ([c[0] + 0.6 * r, c[1] + 0.8 * r, c[2]], r), // on the surface, rounded
        ([5.0, 5.0, 5.0], 0.0),                    // r = 0
        (c, 0.0),                                  // r = 0 at the centre
        ([1e20, 0.0, 0.0], 1e-30),                 // too small to resolve
        ([1e19, 1e19, 1e19], 1.0),                 // |p − c|² overflows
    ];
    // Points on the sphere at random directions.
    let mut g = SplitMix(61);
    for _ in 0..64 {
        let d = g.unit();
        ps.push((
            core::array::from_fn(|k| (c[k] as f64 + d[k] * r as f64) as f32),
            r,
        ));
    }
    let mut checked = 0;
    for &(p, rad) in &ps {
        for &a in &us {
            for &b in &us {
                let s = sphere_light_sample(
                    &V3::splat(p),
                    &V3::splat(c),
                    Vf::splat(rad),
                    Vf::splat(a),
                    Vf::splat(b),
                );
                let (q, nn) = (get(&s.point, 0), get(&s.normal, 0));
                let pdf = lane(s.pdf, 0) as f64;
                let ctx = format!("p {p:?} r {rad} u ({a}, {b})");
                assert!(!pdf.is_nan() && pdf >= 0.0, "{ctx}: pdf {pdf}");
                assert!(
                    q.iter().chain(&nn).all(|x| !x.is_nan()),
                    "{ctx}: NaN point/normal"
                );
                let valid = lane_true(s.valid, 0);
                if rad == 0.0 || rad == 1e-30 {
                    assert!(
                        !valid && pdf == 0.0,
                        "{ctx}: degenerate light must be invalid"
                    );
                }
                if valid {
                    assert!(pdf > 0.0 && pdf.is_finite(), "{ctx}");
                    assert!((norm(nn) - 1.0).abs() < 1e-6, "{ctx}");
                } else {
                    assert_eq!(pdf, 0.0);
                }
                let pa = sphere_light_pdf(&V3::splat(p), &V3::splat(c), Vf::splat(rad));
                let pat =
                    sphere_light_pdf_at(&V3::splat(p), &V3::splat(c), Vf::splat(rad), &s.point);
                assert!(!lane(pa, 0).is_nan() && !lane(pat, 0).is_nan(), "{ctx}");
                checked += 1;
            }
        }
    }
    println!("sphere adversarial: {checked} cases, no NaN");
}

// ---------------------------------------------------------------------------------------------
// Filters

#[test]
fn box_filter_is_exact_on_every_uniform() {
    // Every one of the 2²⁴ grid values maps exactly to u − 1/2, so the offsets are exactly the
    // uniform grid on [−1/2, 1/2): nothing statistical left to test, but bin them anyway.
    let mut counts = vec![0u64; 256];
    for k in (0u32..1 << 24).step_by(LANES) {
        let u = vf(|i| (k + i as u32) as f32 / 16_777_216.0);
        let x = filter_box(u);
        for i in 0..LANES {
            let want = filter_box_ref(lane(u, i));
            assert_eq!(lane(x, i) as f64, want);
            counts[((want + 0.5) * 256.0) as usize] += 1;
        }
    }
    assert!(
        counts.iter().all(|&c| c == 65_536),
        "box bins not exactly equal"
    );
    assert_eq!(filter_box(Vf::splat(0.0)).as_array()[0], -0.5);
    assert_eq!(filter_box(Vf::splat(TOP)).as_array()[0] as f64, 0.5 - U);
}

#[test]
fn tent_filter_matches_reference_stays_in_support_and_follows_the_tent() {
    // Kernel x = ρ t/(1 + √m): t = 2u − 1 (exact for u ≥ 1/4, else ≤ U/2 on |t| > 1/2: U), m
    // exact, √m (U), 1 + √m (≤ 2U relative), the quotient and ·ρ (2U): 5U relative; the f64
    // reference's two-branch form cancels near u = 1/2 to ≤ 4·2⁻⁵³·ρ absolute.
    let mut g = SplitMix(71);
    let mut worst = 0.0f64;
    let radius = 1.7f32;
    let rad = radius as f64;
    let bins = 64;
    let mut counts = vec![0u64; bins];
    let n = 1 << 20;
    for k in 0..n / LANES {
        let u = if k < 16 {
            vf(|i| {
                [
                    0.0,
                    TOP,
                    0.5,
                    U as f32,
                    0.25,
                    0.75,
                    0.5 - U as f32,
                    0.5 + U as f32,
                ][i % 8]
            })
        } else {
            vf(|_| g.u24())
        };
        let x = filter_tent(u, radius);
        for i in 0..LANES {
            let xk = lane(x, i) as f64;
            let want = filter_tent_ref(lane(u, i), radius);
            let bound = 5.0 * U * want.abs() * 1.05 + 4.0 * f64::EPSILON * rad;
            let e = (xk - want).abs();
            worst = worst.max(e / bound);
            assert!(e <= bound, "u {}: tent err {e:e}", lane(u, i));
            assert!(
                xk.abs() <= rad,
                "u {}: tent {xk} outside ±{rad}",
                lane(u, i)
            );
            if k >= 16 {
                counts[(((xk + rad) / (2.0 * rad) * bins as f64) as usize).min(bins - 1)] += 1;
            }
        }
    }
    // Expected counts from the tent's CDF F(x) = (1 + x/ρ)²/2 for x ≤ 0, 1 − (1 − x/ρ)²/2 above.
    let cdf = |x: f64| {
        let t = x / rad;
        if t <= 0.0 {
            (1.0 + t).powi(2) / 2.0
        } else {
            1.0 - (1.0 - t).powi(2) / 2.0
        }
    };
    let total: u64 = counts.iter().sum();
    let expected: Vec<f64> = (0..bins)
        .map(|j| {
            let lo = -rad + 2.0 * rad * j as f64 / bins as f64;
            let hi = -rad + 2.0 * rad * (j + 1) as f64 / bins as f64;
            total as f64 * (cdf(hi) - cdf(lo))
        })
        .collect();
    let chi2 = chi_square(&counts, &expected);
    let hi = chi2_upper(bins as f64 - 1.0);
    println!(
        "tent: max err/bound {worst:.3}; chi-square {chi2:.1} over {bins} bins (accept < {hi:.1})"
    );
    assert!(chi2 < hi);
    // Edges: u = 0 is exactly −ρ.
    assert_eq!(lane(filter_tent(Vf::splat(0.0), radius), 0), -radius);
}

/// Relative error bound of `wide`'s ln(w)/(w − 1) on [e^(−4.5), 1), as measured below and
/// pinned by it (the Gaussian's budget uses it).
const LN_RATIO_ERR: f64 = 4.0 * U;

#[test]
fn wide_ln_ratio_is_accurate_on_the_gaussian_range() {
    let mut g = SplitMix(72);
    let mut worst = 0.0f64;
    let lo = (-4.5f64).exp();
    for _ in 0..(1 << 18) / LANES {
        let w = vf(|_| g.range(lo, 1.0) as f32);
        let l = w.ln() / (w - Vf::splat(1.0));
        for i in 0..LANES {
            let wi = lane(w, i) as f64;
            if wi == 1.0 {
                continue;
            }
            let want = wi.ln() / (wi - 1.0);
            worst = worst.max((lane(l, i) as f64 / want - 1.0).abs());
        }
    }
    println!(
        "ln(w)/(w-1) on [e^-4.5, 1): max rel err {:.2}U (bound {:.1}U)",
        worst / U,
        LN_RATIO_ERR / U
    );
    assert!(worst <= LN_RATIO_ERR);
}

#[test]
fn gaussian_filter_matches_reference_stays_within_3_sigma_and_is_gaussian() {
    // Budget (relative to the offset): the disk point's direction and length (√2 XY_ERR),
    // f = sqrt(fl(2σ²C)·L): the constant (U), L's evaluation (LN_RATIO_ERR), the product (U),
    // halved by the sqrt (+U), and L's sensitivity to w = 1 − Cρ²: Δw ≤ Cρ²(XI_ERR + U) + U w,
    // times |d ln L/dw| = |1/(w ln w) − 1/(w − 1)|, halved. Then x·f (U).
    let sigma = 0.6f32;
    let s = sigma as f64;
    let mass = 1.0 - (-4.5f64).exp();
    let mut g = SplitMix(73);
    let mut worst = 0.0f64;
    let mut max_r = 0.0f64;
    let (rb, ab) = (16usize, 16usize);
    let mut counts = vec![0u64; rb * ab];
    let n = 1 << 20;
    for k in 0..n / LANES {
        let (u1, u2) = if k < 64 {
            uniforms(&mut g)
        } else {
            (vf(|_| g.u24()), vf(|_| g.u24()))
        };
        let (x, y) = filter_gaussian(u1, u2, sigma);
        for i in 0..LANES {
            let (a, b) = (lane(u1, i), lane(u2, i));
            let (rx, ry) = filter_gaussian_ref(a, b, sigma);
            let (kx, ky) = (lane(x, i) as f64, lane(y, i) as f64);
            let (dx, dy) = concentric_disk_ref(a, b);
            let xi = dx * dx + dy * dy;
            let w = 1.0 - mass * xi;
            let sens = if w < 1.0 {
                (1.0 / (w * w.ln()) - 1.0 / (w - 1.0)).abs()
            } else {
                0.5
            };
            let dw = mass * xi * (XI_ERR + U) + U * w;
            let rel = core::f64::consts::SQRT_2 * XY_ERR
                + (U + LN_RATIO_ERR + U + sens * dw) / 2.0
                + 2.0 * U;
            let rr = rx.hypot(ry);
            let bound = 1.05 * rel * rr + 1e-14 * s;
            let e = (kx - rx).hypot(ky - ry);
            worst = worst.max(e / bound);
            assert!(e <= bound, "u ({a}, {b}): gaussian err {e:e} > {bound:e}");
            let kr = kx.hypot(ky);
            max_r = max_r.max(kr / s);
            assert!(kr <= 3.0 * s, "u ({a}, {b}): |offset| {kr} > 3 sigma");
            if k >= 64 {
                // Radial cells of equal probability: F(r) = (1 − e^(−r²/2σ²))/C.
                let f = -(-(kr / s).powi(2) / 2.0).exp_m1() / mass;
                let ri = ((f * rb as f64) as usize).min(rb - 1);
                let phi = ky.atan2(kx) + PI;
                let ai = ((phi / (2.0 * PI) * ab as f64) as usize).min(ab - 1);
                counts[ri * ab + ai] += 1;
            }
        }
    }
    println!("gaussian: max err/bound {worst:.3}, max |offset|/sigma {max_r:.7}");
    assert_uniform("gaussian radial CDF x angle cells", &counts);
}

// ---------------------------------------------------------------------------------------------
// Spot light falloff

/// `wide`'s f32 acos against f64 over [−1, 1] (pinned here, used by the spot bounds): at most
/// this far from acos in absolute terms. Measured 3.0e-7 (about 1.25 ulp of π, near x = −1).
const ACOS_ERR: f64 = 4.0e-7;

#[test]
fn acos_error_is_pinned() {
    let n = 1 << 20;
    let mut worst = 0.0f64;
    let mut k = 0;
    while k <= n {
        let x = vf(|i| {
            let j = (k + i).min(n);
            (-1.0 + 2.0 * j as f64 / n as f64) as f32
        });
        let a = x.acos();
        for i in 0..LANES {
            let xi = lane(x, i) as f64;
            worst = worst.max((lane(a, i) as f64 - xi.acos()).abs());
        }
        k += LANES;
    }
    for x in [1.0f32, -1.0, 0.0, 0.5, -0.5, 1.0 - 6e-8, -1.0 + 6e-8] {
        let a = lane(Vf::splat(x).acos(), 0) as f64;
        worst = worst.max((a - (x as f64).acos()).abs());
    }
    println!("acos: largest absolute error {worst:.3e}");
    assert!(worst <= ACOS_ERR, "acos error {worst:e}");
}

fn cone_of(p: [f32; 4]) -> SpotCone {
    SpotCone {
        cos_cutoff: Vf::splat(p[0]),
        cos_beam: Vf::splat(p[1]),
        cutoff: Vf::splat(p[2]),
        inv_transition: Vf::splat(p[3]),
    }
}

/// The direction at angle θ from +z and azimuth φ, times `len`.
fn spot_dir(theta: f64, phi: f64, len: f64) -> [f32; 3] {
    [
        (len * theta.sin() * phi.cos()) as f32,
        (len * theta.sin() * phi.sin()) as f32,
        (len * theta.cos()) as f32,
    ]
}

/// Error bound of the kernel's falloff against the twin at the f32 direction `d` (f64 copy
/// `d64`): the kernel's cos θ = z/sqrt(x² + y² + z²) is within 4U relative of the exact one
/// (squares and sum 3U to first order, halved by the root, the root and the quotient one
/// each: 3.5U), which moves θ by δθ = 4U|cos θ|/sin θ (acos's condition); acos adds ACOS_ERR,
/// γ − acos rounds (U·γ), and the product rounds (U·|ramp|). Near the two compares the kernel
/// and the twin may take different branches; the ramp is continuous there up to the jumps
/// |1 − ramp(cos β)| and |ramp(cos γ)| of the f32 parameters, which are added.
fn spot_bound(d64: [f64; 3], p: [f32; 4]) -> f64 {
    let len = norm(d64);
    let c = (d64[2] / len).clamp(-1.0, 1.0);
    let s = (1.0 - c * c).sqrt().max(1e-300);
    let inv = p[3] as f64;
    if !inv.is_finite() {
        // β = γ: a hard edge, 0 or 1; only a cos θ within 4U of cos γ may differ.
        return if (c - p[0] as f64).abs() <= 4.0 * U * c.abs() + 1e-300 {
            1.0
        } else {
            0.0
        };
    }
    let ramp = |x: f64| (p[2] as f64 - x.clamp(-1.0, 1.0).acos()) * inv;
    let jumps = (1.0 - ramp(p[1] as f64)).abs() + ramp(p[0] as f64).abs();
    let dtheta = 4.0 * U * c.abs() / s;
    1.05 * (inv * (dtheta + ACOS_ERR + U * p[2] as f64) + U) + jumps
}

#[test]
fn spot_falloff_matches_reference() {
    let mut g = SplitMix(0x5707_1157);
    let mut worst = 0.0f64;
    let mut ramp_lanes = 0usize;
    for round in 0..4000 {
        // Cutoffs from 0.5° to 170°, beams from 0 to the cutoff (Mitsuba's default 3/4 often).
        let cutoff = g.range(0.5, 170.0) as f32;
        let beam = match round % 4 {
            0 => cutoff * 3.0 / 4.0,
            1 => cutoff,
            2 => 0.0,
            _ => (g.f() * cutoff as f64) as f32,
        };
        let p = spot_cone_params(cutoff, beam);
        let gamma_rad = p[2] as f64;
        let dirs: [[f32; 3]; LANES] = core::array::from_fn(|_| {
            let theta = if g.chance(0.8) {
                g.range(0.0, (1.2 * gamma_rad).min(PI))
            } else {
                g.range(0.0, PI)
            };
            spot_dir(theta, g.range(0.0, 2.0 * PI), g.log(-3.0, 3.0))
        });
        let f = spot_falloff(&v3(dirs), &cone_of(p));
        for (i, d) in dirs.iter().enumerate() {
            let d64 = f64v(*d);
            let want = spot_falloff_ref(d64, p[0], p[1], p[2], p[3]);
            let got = lane(f, i) as f64;
            let err = (got - want).abs();
            let bound = spot_bound(d64, p);
            assert!(
                err <= bound,
                "cutoff {cutoff} beam {beam} dir {d:?}: {got} vs {want} (bound {bound:e})"
            );
            assert!(
                (0.0..=1.0 + 1e-6).contains(&got),
                "falloff {got} out of [0, 1]"
            );
            if want > 0.0 && want < 1.0 {
                ramp_lanes += 1;
                worst = worst.max(err / bound);
            }
        }
    }
    println!("spot falloff: {ramp_lanes} lanes on the ramp, largest error/bound {worst:.3}");
    assert!(ramp_lanes > 10_000);
}

#[test]
fn spot_falloff_exact_values() {
    // Mitsuba's default cone: cutoff 20°, beam 15°.
    let p = spot_cone_params(20.0, 15.0);
    let c = cone_of(p);
    let at = |d: [f32; 3]| lane(spot_falloff(&V3::splat(d), &c), 0);
    // Inside the beam: exactly 1, for any length.
    for theta in [0.0f64, 1.0, 7.5, 14.9] {
        for len in [1e-3, 1.0, 1e4] {
            assert_eq!(at(spot_dir(theta.to_radians(), 0.7, len)), 1.0, "θ {theta}");
        }
    }
    // At and beyond the cutoff, behind the light, and without a direction: exactly 0.
    for theta in [20.1f64, 45.0, 90.0, 135.0, 180.0] {
        assert_eq!(at(spot_dir(theta.to_radians(), 2.0, 3.0)), 0.0, "θ {theta}");
    }
    assert_eq!(at([0.0; 3]), 0.0);
    assert_eq!(at([f32::NAN, 0.0, 1.0]), 0.0);
    assert_eq!(at([0.0, 0.0, f32::INFINITY]), 0.0);
    // The compares are Mitsuba's: cos θ = cos β exactly gives 1, cos θ = cos γ exactly 0
    // (directions (√(1 − c²), 0, c) normalise to c within an ulp, so the compare is tested
    // on the lane the kernel computes: a local direction of z = c and length 1).
    let on = |c: f32| [((1.0 - c as f64 * c as f64).sqrt()) as f32, 0.0, c];
    let cos_at = |d: [f32; 3]| {
        let v = V3::splat(d);
        lane(v.z / v.length_squared().sqrt(), 0)
    };
    if cos_at(on(p[1])) == p[1] {
        assert_eq!(at(on(p[1])), 1.0);
    }
    if cos_at(on(p[0])) == p[0] {
        assert_eq!(at(on(p[0])), 0.0);
    }
    // Linear in the angle: halfway through the transition, 1/2; a quarter in, 3/4.
    for (theta, want) in [(17.5f64, 0.5), (16.25, 0.75), (18.75, 0.25)] {
        let got = at(spot_dir(theta.to_radians(), 0.3, 2.0)) as f64;
        assert!((got - want).abs() < 2e-5, "θ {theta}: {got} vs {want}");
    }
    // Beam = cutoff: a hard edge, only 0 and 1.
    let hard = cone_of(spot_cone_params(30.0, 30.0));
    for k in 0..=3000 {
        let d = spot_dir((k as f64 * 0.02).to_radians(), 0.0, 1.0);
        let f = lane(spot_falloff(&V3::splat(d), &hard), 0);
        assert!(f == 0.0 || f == 1.0, "hard edge: {f} at step {k}");
        assert_eq!(f == 1.0, k * 2 < 3000, "hard edge at step {k}");
    }
}

/// The spot's radiant power over its intensity, ∫ falloff dω: 2π(1 − cos β) from the beam
/// plus 2π/(γ − β) ∫_β^γ (γ − θ) sin θ dθ = 2π((γ − β) cos β + sin β − sin γ)/(γ − β) from the
/// ramp, i.e. 2π(1 + (sin β − sin γ)/(γ − β)). Checked by midpoint quadrature in θ of the
/// kernel (2·10⁵ steps: the rule's error at the two kinks is O(h²·|Δf'|) ≈ 1e-8 here, far
/// below the f32 evaluation's ~1e-6 relative), at two azimuths (the profile must not depend
/// on them) and for Mitsuba's default beam.
#[test]
fn spot_falloff_integrates_to_the_closed_form_power() {
    for (cutoff, beam) in [
        (20.0f32, 15.0f32),
        (45.0, 10.0),
        (90.0, 60.0),
        (120.0, 90.0),
    ] {
        let p = spot_cone_params(cutoff, beam);
        let c = cone_of(p);
        let (g, b) = (p[2] as f64, (beam as f64).to_radians() as f32 as f64);
        let want = 2.0 * PI * (1.0 + (b.sin() - g.sin()) / (g - b));
        for phi in [0.3, 4.0] {
            let n = 200_000;
            let h = PI / n as f64;
            let mut sum = 0.0;
            let mut k = 0;
            while k < n {
                let dirs: [[f32; 3]; LANES] = core::array::from_fn(|i| {
                    spot_dir(((k + i).min(n - 1) as f64 + 0.5) * h, phi, 1.0)
                });
                let f = spot_falloff(&v3(dirs), &c);
                for i in 0..LANES.min(n - k) {
                    let theta = ((k + i) as f64 + 0.5) * h;
                    sum += lane(f, i) as f64 * theta.sin() * h;
                }
                k += LANES;
            }
            let got = 2.0 * PI * sum;
            println!("spot {cutoff}/{beam} φ {phi}: power/I {got:.7} vs {want:.7}");
            assert!((got - want).abs() <= 2e-6 * want, "{got} vs {want}");
        }
    }
}

/// Mitsuba's windowed Gaussian filter sampler against its f64 twin (bisection of the same CDF)
/// on random and edge uniforms, and its samples against the density by chi-square.
#[test]
fn mitsuba_gaussian_filter_matches_twin_and_density() {
    let mut g = SplitMix(0x6a05_5151);
    let mut worst = 0.0f64;
    for sigma in [0.25f32, 0.5, 1.0, 2.0] {
        for _ in 0..2000 {
            let (u, _) = uniforms(&mut g);
            let x = filter_gaussian_mitsuba(u, sigma);
            for i in 0..LANES {
                let r = filter_gaussian_mitsuba_ref(lane(u, i), sigma);
                let k = lane(x, i) as f64;
                assert!(k.abs() <= 4.0 * sigma as f64, "outside the support: {k}");
                // f32 erfc (relative error ~1e-7) over the density f(x) ≥ 3e-4·… : the root
                // errs by δF/f; within 3σ f ≥ e^(−4.5) and |F| ≤ 0.63σ, so 1e-7·0.63/0.011
                // ≈ 6e-6 σ, bounded here by 2e-5 σ; beyond 3σ, where f falls to 0 at the
                // window's edge and F is quadratic in the distance to it (Newton converges only
                // linearly there), by 0.05 σ: the mass beyond 3σ is 2.4e-3 of the filter's,
                // beyond 3.9σ 1e-6, so the sampled density's error there is immaterial.
                let d = (k - r).abs() / sigma as f64;
                let tail = r.abs() > 3.0 * sigma as f64;
                assert!(
                    d <= if tail { 5e-2 } else { 2e-5 },
                    "sigma {sigma} u {}: {k} vs {r}",
                    lane(u, i)
                );
                if !tail {
                    worst = worst.max(d);
                }
            }
        }
    }
    println!("mitsuba gaussian: worst |x − twin| / σ inside 3σ: {worst:.2e}");
    // Chi-square: 40 equal-width bins over [−4σ, 4σ], expected counts from the exact CDF.
    let sigma = 0.5f32;
    let n_bins = 40;
    let n = 400_000 / LANES;
    let mut counts = vec![0u64; n_bins];
    let r = 4.0 * sigma as f64;
    for _ in 0..n {
        let u = vf(|_| g.u24());
        let x = filter_gaussian_mitsuba(u, sigma);
        for i in 0..LANES {
            let b = (((lane(x, i) as f64 + r) / (2.0 * r)) * n_bins as f64) as usize;
            counts[b.min(n_bins - 1)] += 1;
        }
    }
    let total = (n * LANES) as f64;
    let cdf = |x: f64| {
        // The bisection twin's CDF, normalised: u such that the twin returns x.
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..40 {
            let m = 0.5 * (lo + hi);
            if filter_gaussian_mitsuba_ref(m, sigma) < x {
                lo = m;
            } else {
                hi = m;
            }
        }
        0.5 * (lo + hi) as f64
    };
    let edges: Vec<f64> = (0..=n_bins)
        .map(|k| cdf(-r + 2.0 * r * k as f64 / n_bins as f64))
        .collect();
    let expected: Vec<f64> = (0..n_bins)
        .map(|k| (edges[k + 1] - edges[k]) * total)
        .collect();
    // Pool the tail bins with expected < 5 into their neighbours.
    let (mut c2, mut e2) = (Vec::new(), Vec::new());
    let (mut cc, mut ee) = (0u64, 0.0);
    for k in 0..n_bins {
        cc += counts[k];
        ee += expected[k];
        if ee >= 5.0 {
            c2.push(cc);
            e2.push(ee);
            (cc, ee) = (0, 0.0);
        }
    }
    if let (Some(lc), Some(le)) = (c2.last_mut(), e2.last_mut()) {
        *lc += cc;
        *le += ee;
    }
    let chi2 = chi_square(&c2, &e2);
    let hi = chi2_upper(c2.len() as f64 - 1.0);
    println!(
        "mitsuba gaussian: chi-square {chi2:.1} over {} cells (accept < {hi:.1})",
        c2.len()
    );
    assert!(chi2 < hi);
}
