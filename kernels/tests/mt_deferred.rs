//! `mt_deferred` (the brute-force loop's Möller–Trumbore, division deferred, edges widened by
//! `MT_EDGE_SLACK`) against its scalar twin `mt_deferred1` (bit for bit, every lane, with
//! masks) and against the f64 decision `mt_deferred_ref`, on random and adversarial inputs.
//!
//! # Tolerances (derived)
//! γ_m = m·u/(1 − m·u), u = 2⁻²⁴; bounds by absolute-value polynomials (Higham, Accuracy and
//! Stability of Numerical Algorithms, §3.1). The kernel computes a = p0 − o (1 rounding),
//! n = e1 × e2 (the record, 2), k = a × d (2), dot products (3, fused or not), so:
//!   |det~ − det| ≤ γ5·AD,  AD = Σ|d_i|(|e1_j e2_k| + |e1_k e2_j|)
//!   |U~ − U|     ≤ γ6·AU,  AU = Σ|e2_i|(|a_j d_k| + |a_k d_j|)   (V: e1 for e2)
//!   |T~ − T|     ≤ γ6·AT,  AT = Σ|a_i|(|e1_j e2_k| + |e1_k e2_j|)
//! Decisions, with σ = sign(det) and s = MT_EDGE_SLACK (a power of two: −s·|det~| is exact
//! barring underflow, covered by an absolute 2⁻¹⁴⁹):
//! * σU ≥ −s|det|: off by at most errU + s·errD + 2⁻¹⁴⁹ (V alike);
//! * σ(U + V) ≤ (1 + s)|det|: the sum and (1 + s)·|det~| round once each, so off by at most
//!   errU + errV + (1 + s)·errD + γ1·(|U| + |V| + errU + errV) + γ1·(1 + s)·(|det| + errD);
//! * σT > tmin·|det| (and < tmax·|det|): the product rounds once, so off by at most
//!   errT + |tmin|·errD + γ1·|tmin|·(|det| + errD) (tmax = ∞ decides exactly);
//! * det ≠ 0: borderline when |det| ≤ errD.
//!
//! A case is borderline when an exact quantity is within its bound of its threshold; elsewhere
//! the kernel's hit/miss must equal the f64 decision. The caller's values t = fl(tt/det),
//! u = fl(uu·fl(1/det)) are within (errT + |t|·errD)/(|det| − errD)·(1 + γ1) + γ1·|t| and
//! (errU + |u|·errD)/(|det| − errD)·(1 + γ2) + γ2·|u| of T/det, U/det. The f64 values carry
//! their own error, about 2⁻²⁹ of these bounds: every bound is widened by REF = 1 + 2⁻²⁰.
//! T scales with size³ (the kernel's stated range): the generated frames keep |d| ≈ 1 and
//! sizes within 2^±36 ([`frame36`]), so T stays inside f32's range; products that underflow
//! add at most 2⁻¹⁴⁹ each, covered by an absolute 16·2⁻¹⁴⁹ on every band.

use luch_kernels::lanes::{Ray1, RayLanes};
use luch_kernels::reference::triangle::{f64v, mt_deferred1, mt_deferred_ref};
use luch_kernels::simd::{lane, lane_true, mask_all, LANES};
use luch_kernels::triangle::{mt_deferred, mt_deferred_record, MtDeferred, MtTri, MT_EDGE_SLACK};

mod common;
use common::*;

/// Σ|x_i|(|y_j z_k| + |y_k z_j|): the absolute-value polynomial of x·(y × z).
fn abs_triple(x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> f64 {
    (0..3)
        .map(|i| {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            x[i].abs() * ((y[j] * z[k]).abs() + (y[k] * z[j]).abs())
        })
        .sum()
}

/// Lane `i` of a kernel result: Some([tt, uu, vv, det]) where it hit.
fn lane_of(h: &MtDeferred, i: usize) -> Option<[f32; 4]> {
    lane_true(h.mask, i).then(|| [lane(h.tt, i), lane(h.uu, i), lane(h.vv, i), lane(h.det, i)])
}

fn same(a: Option<[f32; 4]>, b: Option<[f32; 4]>) -> bool {
    a.map(|x| x.map(f32::to_bits)) == b.map(|x| x.map(f32::to_bits))
}

/// Runs the lane kernel with the ray in every lane and checks every lane against the scalar
/// twin; returns the twin's answer.
fn run(r: &Ray1, v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> Option<[f32; 4]> {
    let rec = mt_deferred_record(v0, e1, e2);
    let s = mt_deferred1(r, &rec);
    let h = mt_deferred(&RayLanes::splat(r), &MtTri::splat(&rec), mask_all());
    for i in 0..LANES {
        assert!(
            same(lane_of(&h, i), s),
            "lane {i} != twin: {r:?} {v0:?} {e1:?} {e2:?}"
        );
    }
    s
}

/// The derived bounds for one case.
struct Bounds {
    /// Some exact quantity within its bound of its threshold.
    border: bool,
    /// The f64 decision.
    truth: bool,
    /// |det| > errD: the value bounds below are finite.
    det_ok: bool,
    bt: f64,
    bu: f64,
    bv: f64,
    t: f64,
    u: f64,
    v: f64,
}

fn bounds(r: &Ray1, v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> Bounds {
    let rf = mt_deferred_ref(r.o, r.d, r.tmin, r.tmax, v0, e1, e2);
    let (o, d, e1f, e2f) = (f64v(r.o), f64v(r.d), f64v(e1), f64v(e2));
    let a: [f64; 3] = core::array::from_fn(|i| v0[i] as f64 - o[i]);
    let s = MT_EDGE_SLACK as f64;
    let tiny = 16.0 * f64::from(f32::from_bits(1));
    let err_d = gamma(5.) * abs_triple(d, e1f, e2f) * REF;
    let err_u = gamma(6.) * abs_triple(e2f, a, d) * REF;
    let err_v = gamma(6.) * abs_triple(e1f, a, d) * REF;
    let err_t = gamma(6.) * abs_triple(a, e1f, e2f) * REF;
    let (det, uu, vv, tt) = (rf.det, rf.uu, rf.vv, rf.tt);
    let (sg, ad) = (det.signum(), det.abs());
    let det_ok = ad > err_d;
    let band_u = (err_u + s * err_d + tiny) * REF;
    let band_v = (err_v + s * err_d + tiny) * REF;
    let band_w = (err_u
        + err_v
        + (1.0 + s) * err_d
        + gamma(1.) * (uu.abs() + vv.abs() + err_u + err_v)
        + gamma(1.) * (1.0 + s) * (ad + err_d))
        * REF;
    let band_t = |tl: f32| -> (f64, f64) {
        let tl = tl as f64;
        (
            sg * tt - tl * ad,
            (err_t + tl.abs() * err_d + gamma(1.) * tl.abs() * (ad + err_d) + tiny) * REF,
        )
    };
    let (dmin, bmin) = band_t(r.tmin);
    let tmax_border = if r.tmax.is_finite() {
        let (dmax, bmax) = band_t(r.tmax);
        dmax.abs() <= bmax
    } else {
        false
    };
    let border = !det_ok
        || (sg * uu + s * ad).abs() <= band_u
        || (sg * vv + s * ad).abs() <= band_v
        || ((1.0 + s) * ad - sg * (uu + vv)).abs() <= band_w
        || dmin.abs() <= bmin
        || tmax_border;
    let (t, u, v) = (tt / det, uu / det, vv / det);
    let div = |e: f64, x: f64, g: f64| {
        ((e + x.abs() * err_d) / (ad - err_d) * (1.0 + g) + g * x.abs()) * REF
    };
    Bounds {
        border,
        truth: rf.hit,
        det_ok,
        bt: div(err_t, t, gamma(1.)),
        bu: div(err_u, u, gamma(2.)),
        bv: div(err_v, v, gamma(2.)),
        t,
        u,
        v,
    }
}

/// Checks one answer against the f64 decision and the value bounds; returns whether the case
/// was borderline.
fn check(
    r: &Ray1,
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    got: Option<[f32; 4]>,
    st: &mut Stats,
) -> bool {
    st.n += 1;
    let b = bounds(r, v0, e1, e2);
    if b.border {
        st.borderline += 1;
        st.disagree += usize::from(got.is_some() != b.truth);
    } else {
        assert_eq!(
            got.is_some(),
            b.truth,
            "hit/miss differs from the f64 decision: {r:?} v0 {v0:?} e1 {e1:?} e2 {e2:?} \
             got {got:?} f64 t {} u {} v {}",
            b.t,
            b.u,
            b.v
        );
    }
    if let (Some([tt, uu, vv, det]), true) = (got, b.det_ok) {
        st.hits += 1;
        // The soup's normalisation: one division for t, one reciprocal for u and v.
        let inv = 1.0 / det;
        let (tk, uk, vk) = (tt / det, uu * inv, vv * inv);
        let (et, eu, ev) = (
            (tk as f64 - b.t).abs(),
            (uk as f64 - b.u).abs(),
            (vk as f64 - b.v).abs(),
        );
        assert!(
            et <= b.bt,
            "t error {et:e} > bound {:e}: {r:?} {v0:?} {e1:?} {e2:?} t {}",
            b.bt,
            b.t
        );
        assert!(
            eu <= b.bu && ev <= b.bv,
            "u, v error {eu:e}, {ev:e} > bounds {:e}, {:e}: {r:?} {v0:?} {e1:?} {e2:?}",
            b.bu,
            b.bv
        );
        st.max_t_ratio = st.max_t_ratio.max(et / b.bt);
        st.max_u_ratio = st.max_u_ratio.max(eu / b.bu).max(ev / b.bv);
        st.max_t_rel = st.max_t_rel.max(et / b.t.abs());
        st.max_uv_abs = st.max_uv_abs.max(eu).max(ev);
    }
    b.border
}

const PAIRS: usize = 131_072;

/// `common::frame` with the scale exponent in ±36 instead of ±50 (see the module doc).
fn frame36(rng: &mut SplitMix) -> ([f64; 3], f64) {
    frame_within(rng, 36.0)
}

/// LANES different rays against one triangle per call, with a random active mask: every lane
/// equals the twin bit for bit (inactive lanes miss), and the twin's decisions and values are
/// within the derived bounds of the f64 decision.
#[test]
fn mt_deferred_random_against_twin_and_reference() {
    let mut rng = SplitMix(0x006d_7464_6566_6572);
    let mut st = Stats::default();
    for _ in 0..PAIRS / LANES {
        let (c, s) = frame36(&mut rng);
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, s)));
        let (v0, e1, e2) = (p[0], sub32(p[1], p[0]), sub32(p[2], p[0]));
        let rs: [Ray1; LANES] = core::array::from_fn(|_| {
            let (bu, bv) = (rng.range(-0.1, 1.0), rng.range(-0.1, 1.0));
            let aim = core::array::from_fn(|i| {
                p[0][i] as f64 * (1.0 - bu - bv) + p[1][i] as f64 * bu + p[2][i] as f64 * bv
            });
            ray_towards(&mut rng, aim, s)
        });
        let rays = rays_from(&rs);
        let rec = mt_deferred_record(v0, e1, e2);
        let (act, m) = random_mask(&mut rng);
        let full = mt_deferred(&rays, &MtTri::splat(&rec), mask_all());
        let h = mt_deferred(&rays, &MtTri::splat(&rec), m);
        for i in 0..LANES {
            let twin = mt_deferred1(&rs[i], &rec);
            assert!(
                same(lane_of(&full, i), twin),
                "lane {i} != twin: {:?}",
                rs[i]
            );
            if act[i] {
                assert!(
                    same(lane_of(&h, i), twin),
                    "masked run changed an active lane"
                );
            } else {
                assert!(!lane_true(h.mask, i), "inactive lane {i} reported a hit");
            }
            check(&rs[i], v0, e1, e2, twin, &mut st);
        }
    }
    st.print("mt_deferred random");
    assert!(
        st.disagree <= PAIRS / 1000,
        "too many borderline disagreements: {st:?}"
    );
    assert!(st.hits > PAIRS / 5, "too few hits to mean anything: {st:?}");
}

/// Small-integer triangles and rays through their vertices and edge midpoints: every
/// operation is exact (so U, V or W is exactly 0 and the slack is not needed), and such rays
/// must hit; reversed they must miss (t = −1).
#[test]
fn mt_deferred_exact_edges_and_vertices() {
    let mut rng = SplitMix(0x6465_6564_6765);
    let mut st = Stats::default();
    let mut count = 0;
    for _ in 0..4000 {
        let ri = |rng: &mut SplitMix| (rng.next() % 9) as f32 - 4.0;
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| [ri(&mut rng), ri(&mut rng), ri(&mut rng)]);
        let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
        let mid = |a: [f32; 3], b: [f32; 3]| -> [f32; 3] {
            core::array::from_fn(|i| (a[i] + b[i]) * 0.5)
        };
        let targets = [
            p[0],
            p[1],
            p[2],
            mid(p[0], p[1]),
            mid(p[1], p[2]),
            mid(p[2], p[0]),
        ];
        let o = [
            ri(&mut rng) * 4.0 + 0.5,
            ri(&mut rng) * 4.0 + 0.25,
            ri(&mut rng) * 4.0 + 0.75,
        ];
        for tg in targets {
            let d = sub32(tg, o);
            let r = Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            let rf = mt_deferred_ref(o, d, 0.0, f32::INFINITY, p[0], e1, e2);
            let got = run(&r, p[0], e1, e2);
            if rf.det == 0.0 {
                assert!(got.is_none(), "det 0 must miss: {r:?} {p:?}");
                continue;
            }
            let [tt, _, _, det] =
                got.unwrap_or_else(|| panic!("edge/vertex ray missed: {r:?} {p:?}"));
            // Exact arithmetic: the ray reaches its target at t = 1 exactly.
            assert_eq!(tt / det, 1.0, "{r:?} {p:?}");
            check(&r, p[0], e1, e2, got, &mut st);
            count += 1;
            let rb = Ray1 {
                d: d.map(|x| -x),
                ..r
            };
            assert!(run(&rb, p[0], e1, e2).is_none(), "t < 0 reported: {rb:?}");
        }
    }
    st.print("mt_deferred exact edges/vertices");
    assert!(count > 10_000, "{count}");
}

/// What the slack is for: two triangles sharing an edge, given from different corners (so
/// their roundings differ), and rays aimed at points of the shared edge from a few triangle
/// sizes away. No ray may pass between them where the slack covers the edge test's error
/// bound (the containing triangle's band is below s·|det|), and that condition must hold for
/// most such rays (measured: 59 %; the rest are far or grazing enough for the worst-case
/// bound to exceed the slack).
#[test]
fn mt_deferred_shared_edges_do_not_leak() {
    let mut rng = SplitMix(0x7368_6172_6564);
    let (mut n, mut covered) = (0usize, 0usize);
    for _ in 0..100_000 {
        let (c, s) = frame36(&mut rng);
        let q: [[f32; 3]; 4] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, s)));
        // Triangles (q0, q1, q2) and (q2, q3, q0): the shared edge q0–q2.
        let ta = (q[0], sub32(q[1], q[0]), sub32(q[2], q[0]));
        let tb = (q[2], sub32(q[3], q[2]), sub32(q[0], q[2]));
        let f = rng.f();
        let aim: [f64; 3] =
            core::array::from_fn(|i| q[0][i] as f64 * (1.0 - f) + q[2][i] as f64 * f);
        let mut r = ray_towards(&mut rng, aim, s);
        r.tmin = 0.0;
        r.tmax = f32::INFINITY;
        if r.d
            .iter()
            .zip(r.o)
            .any(|(d, o)| !d.is_finite() || !o.is_finite())
        {
            continue;
        }
        let ha = run(&r, ta.0, ta.1, ta.2);
        let hb = run(&r, tb.0, tb.1, tb.2);
        let (ba, bb) = (bounds(&r, ta.0, ta.1, ta.2), bounds(&r, tb.0, tb.1, tb.2));
        // The line crosses the plane of the (possibly non-planar) quad near the edge; where
        // one triangle's f64 decision is a hit away from its band, that triangle must hit.
        let forward = ba.t > 0.0 || bb.t > 0.0;
        if !forward {
            continue;
        }
        n += 1;
        if (ba.truth && !ba.border) || (bb.truth && !bb.border) {
            covered += 1;
            assert!(
                ha.is_some() || hb.is_some(),
                "ray leaked through a shared edge: {r:?} {q:?}"
            );
        }
    }
    println!("shared edges: {n} forward rays, {covered} covered by the slack");
    assert!(
        covered * 2 > n,
        "the slack covers too few: {covered} of {n}"
    );
}

/// Exactly degenerate triangles (zero edges, repeated vertices, e2 = ±2^k·e1) and rays in the
/// triangle's plane: det is exactly 0, so they miss, whatever the slack.
#[test]
fn mt_deferred_degenerate_and_in_plane_miss() {
    let mut rng = SplitMix(0x0064_6567_656e);
    let mut st = Stats::default();
    for _ in 0..20_000 {
        let (c, s) = frame36(&mut rng);
        let a = f32v(rand_point(&mut rng, c, s));
        let b = f32v(rand_point(&mut rng, c, s));
        let e = sub32(b, a);
        let aim = rand_point(&mut rng, c, s);
        let mut r = ray_towards(&mut rng, aim, s);
        r.tmin = 0.0;
        r.tmax = f32::INFINITY;
        for (e1, e2) in degenerate_edge_pairs(e) {
            assert!(
                run(&r, a, e1, e2).is_none(),
                "degenerate hit: {r:?} {a:?} {e1:?} {e2:?}"
            );
        }
        // Collinear up to rounding (e2 = fl(3·e1)): |det| ≤ γ5·AD, always borderline.
        let thrice = e.map(|x| x * 3.0);
        let got = run(&r, a, e, thrice);
        assert!(
            check(&r, a, e, thrice, got, &mut st),
            "fl(3e) sliver not borderline"
        );
        // In an axis plane z = z0 with the ray inside it: det is exactly 0.
        let z0 = (rng.next() % 7) as f32 - 3.0;
        let p: [[f32; 3]; 3] =
            core::array::from_fn(|_| [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, z0]);
        let inplane = Ray1 {
            o: [rng.range(-3., 3.) as f32, rng.range(-3., 3.) as f32, z0],
            d: [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, 0.0],
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        assert!(run(&inplane, p[0], sub32(p[1], p[0]), sub32(p[2], p[0])).is_none());
    }
    st.print("mt_deferred collinear-by-rounding");
}

/// Grazing rays (tilted out of the triangle's plane by 2^-k, k up to 60) and the largest and
/// smallest scales of the kernel's range, classified against the f64 decision like the random test.
#[test]
fn mt_deferred_grazing_and_scales() {
    let mut rng = SplitMix(0x6772_617a);
    let mut st = Stats::default();
    for _ in 0..20_000 {
        let z0 = (rng.next() % 7) as f32 - 3.0;
        let p: [[f32; 3]; 3] =
            core::array::from_fn(|_| [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, z0]);
        let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
        let d = [rng.range(-1., 1.), rng.range(-1., 1.)];
        let k = rng.range(10.0, 60.0);
        let (bu, bv) = (rng.range(-0.1, 1.1), rng.range(-0.1, 1.1));
        let aim: [f64; 3] =
            core::array::from_fn(|i| p[0][i] as f64 + bu * e1[i] as f64 + bv * e2[i] as f64);
        let dist = rng.range(1.0, 100.0);
        let dir = [d[0], d[1], -(2f64.powf(-k))];
        let l = len(dir);
        let r = Ray1 {
            o: f32v(core::array::from_fn(|i| aim[i] - dir[i] / l * dist)),
            d: f32v(core::array::from_fn(|i| dir[i] / l)),
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let got = run(&r, p[0], e1, e2);
        check(&r, p[0], e1, e2, got, &mut st);
    }
    st.print("mt_deferred grazing");
    assert!(st.disagree <= st.n / 100, "{st:?}");
    for (seed, scale) in [(1u64, 1e11f64), (2, 1e-11), (3, 3.7e10), (4, 2.9e-11)] {
        let mut rng = SplitMix(seed);
        let mut st = Stats::default();
        for _ in 0..20_000 {
            let c = rng.unit().map(|x| x * scale * rng.range(0.0, 3.0));
            let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, scale)));
            let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
            let (bu, bv) = (rng.range(-0.1, 1.0), rng.range(-0.1, 1.0));
            let aim = core::array::from_fn(|i| {
                p[0][i] as f64 * (1.0 - bu - bv) + p[1][i] as f64 * bu + p[2][i] as f64 * bv
            });
            let r = ray_towards(&mut rng, aim, scale);
            let got = run(&r, p[0], e1, e2);
            check(&r, p[0], e1, e2, got, &mut st);
        }
        st.print(&format!("mt_deferred scale {scale:e}"));
        assert!(st.hits > 4_000, "{st:?}");
        assert!(st.disagree <= 20, "{st:?}");
    }
}

/// The open interval (tmin, tmax), decided unnormalised: axis-aligned power-of-two triangles
/// and axis rays, where T, det and tmin·|det| are exact, so t exactly at either end misses and
/// one ulp inside hits.
#[test]
fn mt_deferred_t_at_tmin_and_tmax() {
    let mut rng = SplitMix(0x746d_696e);
    for _ in 0..20_000 {
        let k = (rng.next() % 41) as i32 - 20;
        let sc = 2f32.powi(k);
        let z0 = rng.range(0.25, 4.0) as f32 * sc * if rng.chance(0.5) { 1.0 } else { -1.0 };
        let ax = rng.below(3);
        let (i, j) = ((ax + 1) % 3, (ax + 2) % 3);
        let mut v0 = [0.0f32; 3];
        v0[i] = -sc;
        v0[j] = -sc;
        v0[ax] = z0;
        let (mut e1, mut e2) = ([0.0f32; 3], [0.0f32; 3]);
        e1[i] = 4.0 * sc;
        e2[j] = 4.0 * sc;
        if rng.chance(0.5) {
            core::mem::swap(&mut e1, &mut e2);
        }
        let mut o = [0.0f32; 3];
        o[i] = rng.range(-0.5, 0.5) as f32 * sc;
        o[j] = rng.range(-0.5, 0.5) as f32 * sc;
        let mut d = [0.0f32; 3];
        d[ax] = if z0 > 0.0 { 1.0 } else { -1.0 } * 2f32.powi((rng.next() % 5) as i32 - 2);
        let t = z0 / d[ax];
        assert!(t > 0.0);
        let with =
            |tmin: f32, tmax: f32| run(&Ray1 { o, d, tmin, tmax }, v0, e1, e2).map(|h| h[0] / h[3]);
        assert_eq!(with(0.0, f32::INFINITY), Some(t), "{o:?} {d:?} {v0:?}");
        assert_eq!(with(0.0, t), None);
        assert_eq!(with(0.0, t.next_up()), Some(t));
        assert_eq!(with(t, f32::INFINITY), None);
        assert_eq!(with(t.next_down(), f32::INFINITY), Some(t));
        assert_eq!(with(t.next_down(), t.next_up()), Some(t));
        assert_eq!(with(t.next_up(), f32::INFINITY), None);
    }
}

/// NaN and infinite inputs never hit; a zero direction never hits.
#[test]
fn mt_deferred_nan_and_infinite_inputs_never_hit() {
    assert_non_finite_inputs_never_hit(run);
}
