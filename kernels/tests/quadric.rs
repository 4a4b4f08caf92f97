//! Quadratic roots and ray/sphere against f64 references, with derived error bounds.
//!
//! Notation: u = 2^-24 (f32 unit roundoff), gamma(n) = n u / (1 - n u) (Higham: the relative
//! error of n successive roundings). The kernels use unfused arithmetic (see quadric.rs), so
//! every bound below counts one rounding per `*`, `+`, `/`, `sqrt`; 4a and the negation are
//! exact. The f64 references run the same algorithms with u = 2^-53 on inputs whose products
//! are exact in f64 (reference/quadric.rs), so their error is the f32 bound times 2^-29: every
//! bound is multiplied by (1 + 2^-29) for it.
//!
//! Outcomes are judged three ways per case:
//! - well conditioned: hit/miss must agree and |t - t_ref| <= the bound;
//! - boundary ("band"): the reference's decision quantity (discriminant, or t against tmin/tmax)
//!   lies within the kernel's derived error of the decision boundary, so either answer is
//!   correct; disagreements there are counted and printed, and the count is asserted small;
//! - ill conditioned: the derived relative error of the discriminant exceeds 1/2 (nothing can
//!   be promised in f32: e.g. a 1e-3 sphere 1e6 away, where one ulp of the coordinates is 60
//!   radii); counted, and only sanity is asserted (no NaN, a reported t lies in (tmin, tmax)).

use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::quadric::{
    solve_quadratic, solve_quadratic_textbook, sphere_packet, sphere_scalar,
};
use luch_kernels::reference::quadric::{
    solve_quadratic_ref, sphere_quantities, sphere_ref, SphereRef,
};
use luch_kernels::simd::{bits, lane, lane_true, mask_all, mask_from_bools, Vb, Vf, LANES};

mod common;
use common::{gamma, SplitMix};

const U: f64 = 1.0 / 16_777_216.0;
const REF: f64 = 1.0 + 1.0 / 536_870_912.0; // 1 + 2^-29

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn vf(f: impl FnMut(usize) -> f32) -> Vf {
    Vf::new(core::array::from_fn(f))
}

// ---------------------------------------------------------------------------------------------
// Quadratic

/// Relative error bound of either stable root of a t² + b t + c (f32 inputs, unfused):
///   disc = fl(fl(b·b) - fl(4a·c)): |d disc| <= gamma(2) (b² + |4ac|) =: rho · disc.
///   sqrt of a value within rho: relative 1 - sqrt(1 - rho) = rho / (1 + sqrt(1 - rho)), then
///   the sqrt's own rounding: e_s.
///   |b| + s adds same-signed terms: relative (s / (|b| + s)) e_s, then one rounding: e_q.
///   t0 = q / a: (1 + e_q)(1 + u) - 1.  t1 = c / q: (1 + u) / (1 - e_q) - 1.
/// Returns None when rho >= 1/2 (ill conditioned: the discriminant's sign itself is uncertain
/// or its square root has no correct digit).
fn quadratic_bound(a: f64, b: f64, c: f64) -> Option<f64> {
    if a == 0.0 {
        return Some(gamma(1.0)); // -c/b: one rounding
    }
    let disc = b * b - 4.0 * a * c;
    let rho = gamma(2.0) * (b * b + (4.0 * a * c).abs()) / disc;
    if !(0.0..0.5).contains(&rho) {
        return None;
    }
    let s = disc.sqrt();
    let e_s = (1.0 + rho / (1.0 + (1.0 - rho).sqrt())) * (1.0 + U) - 1.0;
    let e_q = (1.0 + s / (b.abs() + s) * e_s) * (1.0 + U) - 1.0;
    let e_t0 = (1.0 + e_q) * (1.0 + U) - 1.0;
    let e_t1 = (1.0 + U) / (1.0 - e_q) - 1.0;
    Some(e_t0.max(e_t1) * REF)
}

/// The discriminant band: |disc| <= its derived error (either real/not-real answer is right).
fn quadratic_in_band(a: f64, b: f64, c: f64) -> bool {
    let disc = b * b - 4.0 * a * c;
    a != 0.0 && disc.abs() <= gamma(2.0) * (b * b + (4.0 * a * c).abs()) * REF
}

#[derive(Default, Debug)]
struct QuadStats {
    cases: usize,
    band: usize,
    band_disagree: usize,
    ill: usize,
    stable_max_rel: f64,
    stable_max_ratio: f64,
    textbook_max_rel: f64,
    textbook_disagree: usize,
}

fn run_quadratics(name: &str, cases: &[(f32, f32, f32)], stats: &mut QuadStats) {
    for chunk in cases.chunks(LANES) {
        let get = |k: usize| chunk[k % chunk.len()];
        let a = vf(|i| get(i).0);
        let b = vf(|i| get(i).1);
        let c = vf(|i| get(i).2);
        let (real, t0, t1) = solve_quadratic(a, b, c);
        let (treal, tt0, tt1) = solve_quadratic_textbook(a, b, c);
        for (i, &(af, bf, cf)) in chunk.iter().enumerate() {
            stats.cases += 1;
            let (a64, b64, c64) = (af as f64, bf as f64, cf as f64);
            let reference = solve_quadratic_ref(a64, b64, c64);
            let got = lane_true(real, i);
            let ctx = format!("{name}: a={af:e} b={bf:e} c={cf:e}");
            if quadratic_in_band(a64, b64, c64) {
                stats.band += 1;
                stats.band_disagree += (got != reference.is_some()) as usize;
                continue;
            }
            assert_eq!(got, reference.is_some(), "{ctx}: real mask");
            let Some((r0, r1)) = reference else {
                assert_eq!(lane(t0, i), f32::INFINITY);
                continue;
            };
            let Some(bound) = quadratic_bound(a64, b64, c64) else {
                stats.ill += 1;
                continue;
            };
            let (k0, k1) = (lane(t0, i) as f64, lane(t1, i) as f64);
            assert!(k0 <= k1, "{ctx}: order");
            for (k, r) in [(k0, r0), (k1, r1)] {
                let err = (k - r).abs();
                let rel = if r != 0.0 { err / r.abs() } else { err };
                assert!(
                    err <= bound * r.abs(),
                    "{ctx}: root {k:e} vs {r:e}: rel {rel:e} > bound {bound:e}"
                );
                stats.stable_max_rel = stats.stable_max_rel.max(rel);
                if bound > 0.0 && r != 0.0 {
                    stats.stable_max_ratio = stats.stable_max_ratio.max(rel / bound);
                }
            }
            // The textbook form on the same well-conditioned cases (a = 0 is not its domain).
            if a64 != 0.0 {
                if lane_true(treal, i) {
                    for (k, r) in [(lane(tt0, i) as f64, r0), (lane(tt1, i) as f64, r1)] {
                        let rel = if r != 0.0 {
                            (k - r).abs() / r.abs()
                        } else {
                            (k - r).abs()
                        };
                        stats.textbook_max_rel = stats.textbook_max_rel.max(rel);
                    }
                } else {
                    stats.textbook_disagree += 1;
                }
            }
        }
    }
}

fn f32_of(x: f64) -> f32 {
    x as f32
}

#[test]
fn stable_roots_meet_the_bound_and_textbook_does_not() {
    let mut g = SplitMix(11);
    // Random coefficients over 6 decades each, and quadratics built from random real roots.
    let mut random = Vec::new();
    for k in 0..150_000 {
        if k % 2 == 0 {
            random.push((
                f32_of(g.sign() * g.log(-3.0, 3.0)),
                f32_of(g.sign() * g.log(-3.0, 3.0)),
                f32_of(g.sign() * g.log(-3.0, 3.0)),
            ));
        } else {
            let (x0, x1) = (g.sign() * g.log(-3.0, 3.0), g.sign() * g.log(-3.0, 3.0));
            let a = g.sign() * g.log(-2.0, 2.0);
            random.push((f32_of(a), f32_of(-a * (x0 + x1)), f32_of(a * x0 * x1)));
        }
    }
    // b² >> 4ac: one root tiny, the other huge (the seed's failure case).
    let mut separated = Vec::new();
    for _ in 0..20_000 {
        let small = g.sign() * g.log(-4.0, -1.0);
        let big = g.sign() * g.log(2.0, 5.0);
        let a = g.sign() * g.log(-1.0, 1.0);
        separated.push((
            f32_of(a),
            f32_of(-a * (small + big)),
            f32_of(a * small * big),
        ));
    }
    let mut rs = QuadStats::default();
    run_quadratics("random", &random, &mut rs);
    let mut ss = QuadStats::default();
    run_quadratics("b²>>4ac", &separated, &mut ss);
    for (name, s) in [("random", &rs), ("b²>>4ac", &ss)] {
        println!(
            "quadratic {name}: {} cases, {} in the discriminant band ({} disagree), {} ill \
             conditioned; stable max rel err {:.2e} (max err/bound {:.2}); textbook max rel \
             err {:.2e}, {} textbook real-mask misses",
            s.cases,
            s.band,
            s.band_disagree,
            s.ill,
            s.stable_max_rel,
            s.stable_max_ratio,
            s.textbook_max_rel,
            s.textbook_disagree
        );
    }
    assert!(rs.cases + ss.cases >= 100_000);
    // Band cases need |disc| within ~1e-7 relative of b² + |4ac|: rare for random inputs.
    assert!(rs.band <= rs.cases / 1000, "{} band cases", rs.band);
    // The comparison is real: on the separated set the textbook form is orders of magnitude
    // worse than the stable one (the tiny root cancels), and the stable one is ~ulp-accurate.
    assert!(ss.stable_max_rel <= 4.0 * U);
    assert!(
        ss.textbook_max_rel > 1000.0 * ss.stable_max_rel,
        "textbook {:e} vs stable {:e}",
        ss.textbook_max_rel,
        ss.stable_max_rel
    );
}

#[test]
fn quadratic_special_cases() {
    let one = |a: f32, b: f32, c: f32| {
        let (r, t0, t1) = solve_quadratic(Vf::splat(a), Vf::splat(b), Vf::splat(c));
        (lane_true(r, 0), lane(t0, 0), lane(t1, 0))
    };
    // Double root from a zero discriminant: (t + 1)².
    assert_eq!(one(1.0, 2.0, 1.0), (true, -1.0, -1.0));
    // b = 0, c = 0: double root at 0 (q = 0 must not give 0/0).
    assert_eq!(one(3.0, 0.0, 0.0), (true, 0.0, 0.0));
    // b = 0: ±sqrt(-c/a).
    assert_eq!(one(1.0, 0.0, -4.0), (true, -2.0, 2.0));
    assert_eq!(one(-1.0, 0.0, 4.0), (true, -2.0, 2.0));
    // b = -0.0 behaves like b = 0.
    assert_eq!(one(1.0, -0.0, -4.0), (true, -2.0, 2.0));
    // Linear: a = 0 gives the one root -c/b twice.
    assert_eq!(one(0.0, 2.0, -6.0), (true, 3.0, 3.0));
    // No root: a = b = 0, negative discriminant, NaN anywhere; t = +inf then.
    let inf = f32::INFINITY;
    assert_eq!(one(0.0, 0.0, 1.0), (false, inf, inf));
    assert_eq!(one(1.0, 0.0, 1.0), (false, inf, inf));
    for (a, b, c) in [
        (f32::NAN, 1.0, -1.0),
        (1.0, f32::NAN, -1.0),
        (1.0, 1.0, f32::NAN),
        (0.0, 1.0, f32::NAN),
    ] {
        let (r, t0, t1) = one(a, b, c);
        assert!(!r && t0 == inf && t1 == inf, "{a} {b} {c}");
    }
    // Roots of opposite sign and negative a keep t0 <= t1.
    assert_eq!(one(-2.0, 2.0, 4.0), (true, -1.0, 2.0));
    // Textbook: a = 0 is not real; the double root agrees.
    let (r, ..) = solve_quadratic_textbook(Vf::splat(0.0), Vf::splat(2.0), Vf::splat(-6.0));
    assert!(!lane_true(r, 0));
    let (r, t0, t1) = solve_quadratic_textbook(Vf::splat(1.0), Vf::splat(2.0), Vf::splat(1.0));
    assert!(lane_true(r, 0) && lane(t0, 0) == -1.0 && lane(t1, 0) == -1.0);
}

// ---------------------------------------------------------------------------------------------
// Sphere

/// One test case: LANES rays against one sphere.
struct Batch {
    rays: [Ray1; LANES],
    center: [f32; 3],
    radius: f32,
    /// The construction makes o - c, d·d, (o - c)·d, b/a and l exact in f32 (axis-aligned
    /// rays at exactly representable offsets); see `sphere_bound`.
    exact_l: bool,
}

/// Derived error bounds of the kernel on one ray (first-order terms with their second-order
/// companions carried in the gamma(n) and (1 + u) factors).
///   f = o - c: componentwise u, so |df| <= u|f| =: e_f (0 when exact).
///   a = d·d: gamma(3) relative (three non-negative products, two sums).
///   b = f·d: |db| <= gamma(3) |f||d| + e_f |d| <= gamma(4) |f||d|.
///   k = b/a: |dk| |d| <= 2 gamma(4) |f| (k's error moves l along d: it changes |l|² only by
///     (dk |d|)², because l ⟂ d).
///   l_i = f_i - fl(k d_i): per component u |k d_i| + u |l_i|, plus f's error: |dl| <= e :=
///     u (|f| (1 + 8u) + |l|) + e_f.
///   |l|² = l·l: |d(l·l)| <= 2|l| e + e² + (dk |d|)² + gamma(3) (|l| + e)².
///   Δ = fl(fl(r²) - l·l): |dΔ| <= u r² + |d(l·l)| + u (|Δ| + u r² + |d(l·l)|) =: e_Δ.
///   s = sqrt(a Δ): a Δ within rho = (1 + gamma(3))(1 + e_Δ/Δ)(1 + u) - 1, so s within
///     rho / (1 + sqrt(1 - rho)), and one more rounding: e_s.
///   q = -(b + sign(b) s): |b| + s adds same-signed terms: e_q = (1 + (|db| + s e_s)/(|b| + s))
///     (1 + u) - 1.
///   t = q/a: |t| ((1 + e_q)(1 + gamma(3))(1 + u) - 1).
///   t = c/q, c = fl(fl(f·f) - r²): |dc| <= dc1 + u(|c| + dc1), dc1 = (2u + u²)|f|² +
///     gamma(3)(1 + u)²|f|² + u r²; then |c/q - ĉ/q̂| <= (|dc| + |c| e_q)/(|q|(1 - e_q)) =: x,
///     and the division's rounding: x + u(|t| + x).
/// With exact_l the f, a, b, k, l terms vanish (e_f = e = dk = db = 0, a exact).
struct SphereBound {
    e_disc: f64,
    /// rho >= 1/2: the discriminant has no reliable digit (or a = 0 / Δ < 0).
    ill: bool,
    t_qa: f64,
    t_cq: f64,
    b_qa: f64,
    b_cq: f64,
}

fn sphere_bound(q: &SphereRef, radius: f32, exact_l: bool) -> SphereBound {
    let r = radius as f64;
    let (f, d, h, disc) = (q.f_len, q.a.sqrt(), q.h, q.disc);
    let (e_f, e, dk, db, da) = if exact_l {
        (0.0, 0.0, 0.0, 0.0, 0.0)
    } else {
        let e_f = U * f;
        (
            e_f,
            U * (f * (1.0 + 8.0 * U) + h) + e_f,
            2.0 * gamma(4.0) * f,
            gamma(4.0) * f * d,
            gamma(3.0),
        )
    };
    let dll = 2.0 * h * e + e * e + dk * dk + gamma(3.0) * (h + e).powi(2);
    let e0 = U * r * r + dll;
    let e_disc = (e0 + U * (disc.abs() + e0)) * REF;
    let mut out = SphereBound {
        e_disc,
        ill: true,
        t_qa: f64::NAN,
        t_cq: f64::NAN,
        b_qa: f64::INFINITY,
        b_cq: f64::INFINITY,
    };
    if !(q.a > 0.0 && disc > 0.0) {
        return out;
    }
    let rho = (1.0 + da) * (1.0 + e_disc / disc) * (1.0 + U) - 1.0;
    if rho >= 0.5 {
        return out;
    }
    let s = (q.a * disc).sqrt();
    let e_s = (1.0 + rho / (1.0 + (1.0 - rho).sqrt())) * (1.0 + U) - 1.0;
    let qabs = q.b.abs() + s;
    let e_q = (1.0 + (db + s * e_s) / qabs) * (1.0 + U) - 1.0;
    let qv = -(q.b + if q.b < 0.0 { -s } else { s });
    out.t_qa = qv / q.a;
    out.b_qa = out.t_qa.abs() * ((1.0 + e_q) * (1.0 + da) * (1.0 + U) - 1.0) * REF;
    let dc1 =
        ((2.0 * U + U * U) * (e_f > 0.0) as u8 as f64 + gamma(3.0) * (1.0 + U).powi(2)) * f * f
            + U * r * r;
    let dc = dc1 + U * (q.c.abs() + dc1);
    out.t_cq = q.c / qv;
    let x = (dc + q.c.abs() * e_q) / (qabs * (1.0 - e_q));
    out.b_cq = (x + U * (out.t_cq.abs() + x)) * REF;
    out.ill = false;
    out
}

#[derive(Default, Debug)]
struct SphereStats {
    rays: usize,
    hits: usize,
    misses: usize,
    band: usize,
    band_disagree: usize,
    ill: usize,
    max_rel: f64,
    max_ratio: f64,
    /// Hits whose derived relative bound is <= 1e-5 (well conditioned), and their max rel error.
    well: usize,
    well_max_rel: f64,
    /// Hit/miss disagreements outside the band, and max rel error where both hit, for the
    /// textbook sphere (b = 2 f·d, disc = b² - 4ac, (-b ± sqrt) / 2a) and for stable roots of
    /// those same naive coefficients.
    textbook_disagree: usize,
    textbook_max_rel: f64,
    naive_stable_disagree: usize,
    naive_stable_max_rel: f64,
}

fn dot_v(x: V3, y: V3) -> Vf {
    x.x * y.x + x.y * y.y + x.z * y.z
}

/// The seed's sphere: full-b coefficients from the same f32 f = o - c, roots by `solver`.
fn sphere_naive(
    rays: &RayLanes,
    center: [f32; 3],
    radius: f32,
    solver: fn(Vf, Vf, Vf) -> (Vb, Vf, Vf),
) -> (Vb, Vf) {
    let f = rays.o - V3::splat(center);
    let a = dot_v(rays.d, rays.d);
    let b = Vf::splat(2.0) * dot_v(f, rays.d);
    let c = dot_v(f, f) - Vf::splat(radius * radius);
    let (real, t0, t1) = solver(a, b, c);
    let in0 = t0.simd_gt(rays.tmin) & t0.simd_lt(rays.tmax);
    let in1 = t1.simd_gt(rays.tmin) & t1.simd_lt(rays.tmax);
    let hit = real & (in0 | in1);
    (hit, in0.select(t0, t1))
}

fn lanes_of(rays: &[Ray1; LANES]) -> RayLanes {
    RayLanes {
        o: V3::new(
            vf(|i| rays[i].o[0]),
            vf(|i| rays[i].o[1]),
            vf(|i| rays[i].o[2]),
        ),
        d: V3::new(
            vf(|i| rays[i].d[0]),
            vf(|i| rays[i].d[1]),
            vf(|i| rays[i].d[2]),
        ),
        tmin: vf(|i| rays[i].tmin),
        tmax: vf(|i| rays[i].tmax),
    }
}

fn run_sphere_batch(batch: &Batch, g: &mut SplitMix, st: &mut SphereStats) {
    let rl = lanes_of(&batch.rays);
    let (hit, t) = sphere_packet(&rl, batch.center, batch.radius, mask_all());
    // Inactive lanes: no hit, t = inf; active lanes identical to the full-mask call.
    let mask_bools: [bool; LANES] = core::array::from_fn(|_| g.next() & 1 == 1);
    let (mhit, mt) = sphere_packet(&rl, batch.center, batch.radius, mask_from_bools(mask_bools));
    let (th, tt) = sphere_naive(&rl, batch.center, batch.radius, solve_quadratic_textbook);
    let (nh, nt) = sphere_naive(&rl, batch.center, batch.radius, solve_quadratic);
    for (i, ray) in batch.rays.iter().enumerate() {
        st.rays += 1;
        let (kh, kt) = (lane_true(hit, i), lane(t, i));
        if mask_bools[i] {
            assert_eq!(lane_true(mhit, i), kh);
            assert_eq!(lane(mt, i).to_bits(), kt.to_bits());
        } else {
            assert!(!lane_true(mhit, i) && lane(mt, i) == f32::INFINITY);
        }
        // The scalar twin gives the same answer, bit for bit (±0 compare equal).
        let sc = sphere_scalar(ray, batch.center, batch.radius);
        assert_eq!(sc.is_some(), kh, "scalar twin, ray {ray:?}");
        if let Some(ts) = sc {
            assert!(ts == kt, "scalar {ts} vs packet {kt}");
        } else {
            assert_eq!(kt, f32::INFINITY);
        }
        assert!(!kt.is_nan());
        let q = sphere_quantities(ray.o, ray.d, batch.center, batch.radius);
        let sb = sphere_bound(&q, batch.radius, batch.exact_l);
        let expect = sphere_ref(ray.o, ray.d, ray.tmin, ray.tmax, batch.center, batch.radius);
        let ctx = format!(
            "ray {ray:?} sphere {:?} r {} (Δ {:e} ± {:e})",
            batch.center, batch.radius, q.disc, sb.e_disc
        );
        let (tmin, tmax) = (ray.tmin as f64, ray.tmax as f64);
        let near = |x: f64, b: f64| (x - tmin).abs() <= b || (x - tmax).abs() <= b;
        let in_band = (q.a > 0.0 && q.disc.abs() <= sb.e_disc)
            || (!sb.ill && (near(sb.t_qa, sb.b_qa) || near(sb.t_cq, sb.b_cq)));
        if in_band {
            st.band += 1;
            st.band_disagree += (kh != expect.is_some()) as usize;
            continue;
        }
        if sb.ill && expect.is_some() {
            st.ill += 1;
            if kh {
                assert!(kt > ray.tmin && kt < ray.tmax, "{ctx}: t = {kt}");
            }
            continue;
        }
        assert_eq!(
            kh,
            expect.is_some(),
            "{ctx}: hit/miss (t_ref {expect:?}, t {kt})"
        );
        let textbook_hit = lane_true(th, i);
        let naive_hit = lane_true(nh, i);
        st.textbook_disagree += (textbook_hit != kh) as usize;
        st.naive_stable_disagree += (naive_hit != kh) as usize;
        let Some(tr) = expect else {
            st.misses += 1;
            continue;
        };
        st.hits += 1;
        // Which formula produced the reference root decides its bound (both if they coincide).
        let bound = if (sb.t_qa - sb.t_cq).abs() <= sb.b_qa + sb.b_cq {
            sb.b_qa.max(sb.b_cq)
        } else if (tr - sb.t_qa).abs() < (tr - sb.t_cq).abs() {
            sb.b_qa
        } else {
            sb.b_cq
        };
        let err = (kt as f64 - tr).abs();
        assert!(
            err <= bound,
            "{ctx}: t {kt:e} vs {tr:e}: err {err:e} > bound {bound:e}"
        );
        let rel = err / tr.abs().max(f64::MIN_POSITIVE);
        st.max_rel = st.max_rel.max(rel);
        if bound > 0.0 {
            st.max_ratio = st.max_ratio.max(err / bound);
        }
        if bound <= 1e-5 * tr.abs() {
            st.well += 1;
            st.well_max_rel = st.well_max_rel.max(rel);
        }
        if textbook_hit {
            let r = (lane(tt, i) as f64 - tr).abs() / tr.abs().max(f64::MIN_POSITIVE);
            st.textbook_max_rel = st.textbook_max_rel.max(r);
        }
        if naive_hit {
            let r = (lane(nt, i) as f64 - tr).abs() / tr.abs().max(f64::MIN_POSITIVE);
            st.naive_stable_max_rel = st.naive_stable_max_rel.max(r);
        }
    }
}

fn f3(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}

fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}

/// A unit vector perpendicular to unit `d`.
fn perp(d: [f64; 3], g: &mut SplitMix) -> [f64; 3] {
    let v = g.unit();
    let p = add(v, d, -dot(v, d));
    let n = dot(p, p).sqrt();
    p.map(|x| x / n)
}

fn ray(o: [f64; 3], d: [f64; 3], tmin: f64, tmax: f64) -> Ray1 {
    Ray1 {
        o: f3(o),
        d: f3(d),
        tmin: tmin as f32,
        tmax: tmax as f32,
    }
}

/// (tmin, tmax): mostly (0, inf), sometimes a finite window.
fn window(g: &mut SplitMix, scale: f64) -> (f64, f64) {
    match g.next() % 4 {
        0 => (g.range(0.0, 0.5) * scale, f64::INFINITY),
        1 => (0.0, g.range(0.5, 2.0) * scale),
        _ => (0.0, f64::INFINITY),
    }
}

fn report(name: &str, s: &SphereStats) {
    println!(
        "sphere {name}: {} rays, {} checked hits, {} checked misses, {} band ({} disagree), {} ill conditioned; \
         stable max rel err {:.2e} (max err/bound {:.3}; {} hits with bound <= 1e-5 relative: \
         max rel err {:.2e}); textbook: {} hit/miss wrong, max rel \
         {:.2e}; naive coefficients + stable roots: {} wrong, max rel {:.2e}",
        s.rays,
        s.hits,
        s.misses,
        s.band,
        s.band_disagree,
        s.ill,
        s.max_rel,
        s.max_ratio,
        s.well,
        s.well_max_rel,
        s.textbook_disagree,
        s.textbook_max_rel,
        s.naive_stable_disagree,
        s.naive_stable_max_rel
    );
}

#[test]
fn sphere_matches_reference_on_random_and_hard_cases() {
    let mut g = SplitMix(21);
    let mut total = 0usize;

    // 1. Random spheres and rays, half aimed inside the sphere's silhouette.
    let mut random = SphereStats::default();
    for _ in 0..120_000 / LANES {
        let c = [
            g.range(-10.0, 10.0),
            g.range(-10.0, 10.0),
            g.range(-10.0, 10.0),
        ];
        let r = g.log(-1.0, 0.7);
        let rays = core::array::from_fn(|_| {
            let o = [
                g.range(-20.0, 20.0),
                g.range(-20.0, 20.0),
                g.range(-20.0, 20.0),
            ];
            let dir = if g.next() & 1 == 0 {
                let target = add(c, g.unit(), 1.5 * r * g.f());
                let v = add(target, o, -1.0);
                let n = dot(v, v).sqrt();
                v.map(|x| x / n)
            } else {
                g.unit()
            };
            let (tmin, tmax) = window(&mut g, 20.0);
            // Unnormalised directions: |d| in [0.1, 10] (t scales by 1/|d|).
            let scale = g.log(-1.0, 1.0);
            ray(o, dir.map(|x| x * scale), tmin / scale, tmax / scale)
        });
        let b = Batch {
            rays,
            center: f3(c),
            radius: r as f32,
            exact_l: false,
        };
        run_sphere_batch(&b, &mut g, &mut random);
    }
    report("random", &random);
    total += random.rays;
    // Band cases need Δ or t within ~1e-6 relative of a boundary: rare for random rays.
    assert!(
        random.band <= random.rays / 100,
        "{} band cases",
        random.band
    );
    assert!(
        random.ill <= random.rays / 1000,
        "{} ill-conditioned",
        random.ill
    );
    // Most random hits are well conditioned (bound <= 1e-5 relative); the rest are origins
    // close to the surface, where the tiny near root has only a small absolute error.
    assert!(
        random.well >= random.hits * 9 / 10,
        "{} of {}",
        random.well,
        random.hits
    );

    // 2. Small spheres far away (r = 1e-3 at 1e2 … 1e6): b² ≈ 4ac, the textbook discriminant
    //    cancels. Generic rays (exact up to f32 input rounding) and axis-aligned exact ones.
    let mut far = SphereStats::default();
    let mut far_exact = SphereStats::default();
    for k in 0..40_000 / LANES {
        let dist = g.log(2.0, 6.0);
        let r = 1e-3;
        if k % 2 == 0 {
            let c = g.unit().map(|x| x * dist);
            let rays = core::array::from_fn(|_| {
                let o = [g.range(-1.0, 1.0), g.range(-1.0, 1.0), g.range(-1.0, 1.0)];
                let v = add(c, o, -1.0);
                let n = dot(v, v).sqrt();
                let dir = v.map(|x| x / n);
                let off = perp(dir, &mut g);
                let target = add(c, off, 1.5 * r * g.f());
                let v = add(target, o, -1.0);
                let n = dot(v, v).sqrt();
                ray(o, v.map(|x| x / n), 0.0, f64::INFINITY)
            });
            let b = Batch {
                rays,
                center: f3(c),
                radius: r as f32,
                exact_l: false,
            };
            run_sphere_batch(&b, &mut g, &mut far);
        } else {
            // o = (0, y, z), d = +x, c = (dist, 0, 0): f, a, b, k and l are exact in f32.
            let cx = (dist as f32) as f64;
            let rays = core::array::from_fn(|_| {
                let (y, z) = (g.range(-1.5, 1.5) * r, g.range(-1.5, 1.5) * r);
                ray([0.0, y, z], [1.0, 0.0, 0.0], 0.0, f64::INFINITY)
            });
            let b = Batch {
                rays,
                center: [cx as f32, 0.0, 0.0],
                radius: r as f32,
                exact_l: true,
            };
            run_sphere_batch(&b, &mut g, &mut far_exact);
        }
    }
    report("far-small (generic)", &far);
    report("far-small (exact axis-aligned)", &far_exact);
    total += far.rays + far_exact.rays;
    // The precision-preserving discriminant decides every exact far ray correctly; the
    // textbook one is wrong on a large share of them (it sees a tangent where the ray misses
    // by up to half a radius), and on the generic set too.
    assert_eq!(far_exact.ill, 0);
    assert!(far_exact.textbook_disagree > far_exact.rays / 10);
    // On the generic set the kernel is wrong on no ray outside its band; the textbook form is
    // wrong on a large share of those same decided rays.
    let decided = far.rays - far.band - far.ill;
    assert!(
        far.textbook_disagree > decided / 10,
        "{} of {decided}",
        far.textbook_disagree
    );

    // 3. Huge spheres seen from near their surface (b² >> 4ac: the near root is tiny).
    let mut huge = SphereStats::default();
    for _ in 0..30_000 / LANES {
        let r = g.log(3.0, 5.0);
        let c = [
            g.range(-10.0, 10.0),
            g.range(-10.0, 10.0),
            g.range(-10.0, 10.0),
        ];
        let rays = core::array::from_fn(|_| {
            let n = g.unit();
            let height = g.log(-2.0, 2.0);
            let o = add(c, n, r + height);
            // Toward the surface (d·n < 0) or grazing away from it.
            let mut d = g.unit();
            if dot(d, n) > 0.0 && !g.next().is_multiple_of(4) {
                d = d.map(|x| -x);
            }
            let (tmin, tmax) = window(&mut g, 100.0);
            ray(o, d, tmin, tmax)
        });
        let b = Batch {
            rays,
            center: f3(c),
            radius: r as f32,
            exact_l: false,
        };
        run_sphere_batch(&b, &mut g, &mut huge);
    }
    report("huge, near surface", &huge);
    total += huge.rays;

    // 4. Tangent rays: distance from the centre to the line = r (1 ± 10^-7 … 10^-1).
    let mut tangent = SphereStats::default();
    for _ in 0..30_000 / LANES {
        let c = [g.range(-5.0, 5.0), g.range(-5.0, 5.0), g.range(-5.0, 5.0)];
        let r = g.log(-1.0, 1.0);
        let rays = core::array::from_fn(|_| {
            let d = g.unit();
            let p = perp(d, &mut g);
            let h = r * (1.0 + g.sign() * g.log(-7.0, -1.0));
            let o = add(add(c, p, h), d, -g.log(0.0, 1.5) * r);
            ray(o, d, 0.0, f64::INFINITY)
        });
        let b = Batch {
            rays,
            center: f3(c),
            radius: r as f32,
            exact_l: false,
        };
        run_sphere_batch(&b, &mut g, &mut tangent);
    }
    report("tangent", &tangent);
    total += tangent.rays;

    // 5. Origin on the sphere (rounded to f32) and 6. origin inside: the far root is the hit.
    let mut on = SphereStats::default();
    let mut inside = SphereStats::default();
    for k in 0..40_000 / LANES {
        let c = [g.range(-5.0, 5.0), g.range(-5.0, 5.0), g.range(-5.0, 5.0)];
        let r = g.log(-1.0, 1.0);
        let on_surface = k % 2 == 0;
        let rays = core::array::from_fn(|_| {
            let o = add(
                c,
                g.unit(),
                if on_surface {
                    r
                } else {
                    r * g.f().sqrt() * 0.999
                },
            );
            // tmin 0 (the root at ~0 is then a boundary case) or a small offset.
            let tmin = if g.next() & 1 == 0 { 0.0 } else { 1e-3 * r };
            ray(o, g.unit(), tmin, f64::INFINITY)
        });
        let b = Batch {
            rays,
            center: f3(c),
            radius: r as f32,
            exact_l: false,
        };
        run_sphere_batch(&b, &mut g, if on_surface { &mut on } else { &mut inside });
    }
    report("origin on sphere", &on);
    report("origin inside", &inside);
    total += on.rays + inside.rays;
    // From inside, every ray hits (the far root); none is near a boundary or ill conditioned.
    assert_eq!(inside.hits + inside.band, inside.rays);
    assert!(inside.band <= inside.rays / 100);

    println!("sphere: {total} rays in all (LANES = {LANES})");
    assert!(total >= 100_000);
}

#[test]
fn sphere_degenerate_inputs_miss_without_nan() {
    let r1 = |o: [f32; 3], d: [f32; 3]| Ray1 {
        o,
        d,
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let cases = [
        // Zero direction (a = 0), from outside and from inside.
        (r1([0.0, 0.0, -5.0], [0.0, 0.0, 0.0]), false),
        (r1([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), false),
        // Direction so short that |d|² underflows.
        (r1([0.0, 0.0, -5.0], [0.0, 0.0, 1e-30]), false),
        // NaN in origin or direction.
        (r1([f32::NAN, 0.0, -5.0], [0.0, 0.0, 1.0]), false),
        (r1([0.0, 0.0, -5.0], [0.0, f32::NAN, 1.0]), false),
        // Ray pointing away, and a clean miss.
        (r1([0.0, 0.0, -5.0], [0.0, 0.0, -1.0]), false),
        (r1([0.0, 3.0, -5.0], [0.0, 0.0, 1.0]), false),
        // Exactly tangent: Δ = 0, one double root at t = 5.
        (r1([0.0, 1.0, -5.0], [0.0, 0.0, 1.0]), true),
        // Head-on and from the centre.
        (r1([0.0, 0.0, -5.0], [0.0, 0.0, 2.0]), true),
        (r1([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), true),
    ];
    let expect_t = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 5.0, 2.0, 1.0];
    for ((ray, hit), want) in cases.iter().zip(expect_t) {
        let rl = RayLanes::splat(ray);
        let (h, t) = sphere_packet(&rl, [0.0; 3], 1.0, mask_all());
        assert_eq!(bits(h) != 0, *hit, "{ray:?}");
        assert!(!lane(t, 0).is_nan(), "{ray:?}");
        assert_eq!(sphere_scalar(ray, [0.0; 3], 1.0).is_some(), *hit);
        if *hit {
            assert_eq!(lane(t, 0), want, "{ray:?}");
        } else {
            assert_eq!(lane(t, 0), f32::INFINITY);
        }
    }
    // An all-false mask reports nothing, even for rays that hit.
    let rl = RayLanes::splat(&cases[8].0);
    let (h, t) = sphere_packet(&rl, [0.0; 3], 1.0, Vf::splat(0.0));
    assert_eq!(bits(h), 0);
    assert_eq!(lane(t, 0), f32::INFINITY);
}
