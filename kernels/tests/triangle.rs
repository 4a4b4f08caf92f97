//! Möller–Trumbore kernels (`mt_packet`, `mt_1xn`, `mt_scalar`) against the exact
//! classification and the f64 reference (`luch_kernels::reference::triangle`).
//!
//! # Tolerances (derived, see also the kernel's module doc)
//! γ_m = m·u/(1 - m·u), u = 2⁻²⁴. With a = v0 - o, n = e1 × e2, k = a × d the kernel computes
//! det = d·n, U = e2·k, V = -(e1·k), t = a·(n/det). Counting roundings along the longest path
//! (difference 1, cross product 2, dot product 3, with or without fused multiply-add; 1/det 1,
//! scaling 1), and bounding each by the absolute-value polynomial (Higham, Accuracy and
//! Stability of Numerical Algorithms, §3.1):
//!   |det~ - det| ≤ γ5·AD,  AD = Σ|d_i|(|e1_j e2_k| + |e1_k e2_j|)
//!   |U~ - U|     ≤ γ6·AU,  AU = Σ|e2_i|(|a_j d_k| + |a_k d_j|)   (V: e1 for e2)
//!   t~ = (T + εT)/det~ with |εT| ≤ γ8·AT,  AT = Σ|a_i|(|e1_j e2_k| + |e1_k e2_j|)
//! so |t~ - t| ≤ (γ8·AT + |t|·γ5·AD)/(|det| - γ5·AD) and, with u~ = U~·(1/det~) (2 more
//! roundings), |u~ - u| ≤ (γ6·AU + |u|·γ5·AD)/(|det| - γ5·AD)·(1 + γ2) + γ2·|u|.
//! The test u + v ≤ 1 (`fl(U~ + V~) ≤ |det~|`, signs flipped exactly) errs by at most
//! errU + errV + errD + γ1·(|U| + |V| + errU + errV).
//! A case is *borderline* when an exact quantity is within its bound of a decision boundary
//! (U, V, W = det - U - V or det within its error of 0, or t within its error of tmin/tmax);
//! elsewhere the kernel's hit/miss must equal the exact one. The f64 values used for t, u, v
//! are computed by the same formulas, so their own error is the same polynomial times
//! γ(f64) ≈ 2⁻²⁹ of the f32 bound: the bounds are widened by the factor 1 + 2⁻²⁰ for it.
//! The bounds assume no f32 underflow or overflow: the generated scales keep |d| ≈ 1 and sizes
//! within 2^±50, so the products (~size²) stay inside f32's normal range.

use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::reference::triangle::{f64v, tri_exact, tri_ref_edges};
use luch_kernels::simd::{bits, lane_true, mask_all, LANES};
use luch_kernels::triangle::{mt_1xn, mt_packet, mt_scalar};

mod common;
use common::*;

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Σ|x_i|(|y_j z_k| + |y_k z_j|): the absolute-value polynomial of x·(y × z).
fn abs_triple(x: [f64; 3], y: [f64; 3], z: [f64; 3]) -> f64 {
    (0..3)
        .map(|i| {
            let (j, k) = ((i + 1) % 3, (i + 2) % 3);
            x[i].abs() * ((y[j] * z[k]).abs() + (y[k] * z[j]).abs())
        })
        .sum()
}

/// Checks one kernel answer against the exact classification and the derived bounds.
/// Returns whether the case was borderline.
fn check(
    r: &Ray1,
    v0: [f32; 3],
    e1: [f32; 3],
    e2: [f32; 3],
    got: Option<(f32, f32, f32)>,
    st: &mut Stats,
) -> bool {
    st.n += 1;
    let ex = tri_exact(r.o, r.d, &[v0], &[v0, e1], &[v0, e2]);
    let (o, d) = (f64v(r.o), f64v(r.d));
    let (e1f, e2f) = (f64v(e1), f64v(e2));
    let a: [f64; 3] = core::array::from_fn(|i| v0[i] as f64 - o[i]);
    let n = cross(e1f, e2f);
    let det = dot(d, n);
    let k = cross(a, d);
    let (uu, vv) = (dot(e2f, k), -dot(e1f, k));
    let ww = det - uu - vv;
    let (t, u, v) = (dot(a, n) / det, uu / det, vv / det);
    let err_d = gamma(5.) * abs_triple(d, e1f, e2f) * REF;
    let err_u = gamma(6.) * abs_triple(e2f, a, d) * REF;
    let err_v = gamma(6.) * abs_triple(e1f, a, d) * REF;
    let err_w = (err_u + err_v + err_d + gamma(1.) * (uu.abs() + vv.abs() + err_u + err_v)) * REF;
    let err_t_num = gamma(8.) * abs_triple(a, e1f, e2f) * REF;
    let det_ok = det.abs() > err_d;
    let bt = if det_ok {
        (err_t_num + t.abs() * err_d) / (det.abs() - err_d) * REF
    } else {
        f64::INFINITY
    };
    let bary = |x: f64, ex: f64| -> f64 {
        ((ex + x.abs() * err_d) / (det.abs() - err_d) * (1.0 + gamma(2.)) + gamma(2.) * x.abs())
            * REF
    };
    let (tmin, tmax) = (r.tmin as f64, r.tmax as f64);
    let border = !det_ok
        || uu.abs() <= err_u
        || vv.abs() <= err_v
        || ww.abs() <= err_w
        || (t - tmin).abs() <= bt
        || (t - tmax).abs() <= bt;
    let truth = ex.line_hits() && t > tmin && t < tmax;
    if let Some((tk, uk, vk)) = got {
        assert!(
            tk.is_finite() && uk.is_finite() && vk.is_finite(),
            "non-finite hit {got:?} for {r:?} {v0:?} {e1:?} {e2:?}"
        );
        assert!(
            tk > r.tmin && tk < r.tmax,
            "hit outside (tmin, tmax): {got:?} {r:?}"
        );
    }
    if border {
        st.borderline += 1;
        if got.is_some() != truth {
            st.disagree += 1;
        }
    } else {
        assert_eq!(
            got.is_some(),
            truth,
            "hit/miss differs from exact: {r:?} v0 {v0:?} e1 {e1:?} e2 {e2:?} got {got:?} \
             exact {ex:?} f64 t {t} u {u} v {v}"
        );
        // The f64 reference (Plücker form) must agree too outside the borderline band.
        let rf = tri_ref_edges(r.o, r.d, r.tmin, r.tmax, v0, e1, e2);
        assert_eq!(
            rf.is_some(),
            truth,
            "tri_ref disagrees with exact: {r:?} {v0:?} {e1:?} {e2:?}"
        );
    }
    if let (Some((tk, uk, vk)), true) = (got, det_ok) {
        st.hits += 1;
        let (et, eu, ev) = (
            (tk as f64 - t).abs(),
            (uk as f64 - u).abs(),
            (vk as f64 - v).abs(),
        );
        let (bu, bv) = (bary(u, err_u), bary(v, err_v));
        assert!(
            et <= bt,
            "t error {et:e} > bound {bt:e}: {r:?} {v0:?} {e1:?} {e2:?} {got:?} t {t}"
        );
        assert!(
            eu <= bu,
            "u error {eu:e} > bound {bu:e}: {r:?} {v0:?} {e1:?} {e2:?} {got:?} u {u}"
        );
        assert!(
            ev <= bv,
            "v error {ev:e} > bound {bv:e}: {r:?} {v0:?} {e1:?} {e2:?} {got:?} v {v}"
        );
        st.max_t_ratio = st.max_t_ratio.max(et / bt);
        st.max_u_ratio = st.max_u_ratio.max(eu / bu).max(ev / bv);
        st.max_t_rel = st.max_t_rel.max(et / t.abs());
        st.max_uv_abs = st.max_uv_abs.max(eu).max(ev);
    }
    border
}

const PAIRS: usize = 131_072;

// ---------------------------------------------------------------- random tests

#[test]
fn mt_packet_random_against_exact_and_reference() {
    let mut rng = SplitMix(0x6d74_7061_636b);
    let mut st = Stats::default();
    for _ in 0..PAIRS / LANES {
        let (c, s) = frame(&mut rng);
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
        let (act, m) = random_mask(&mut rng);
        let full = mt_packet(&rays, v0, e1, e2, mask_all());
        let h = mt_packet(&rays, v0, e1, e2, m);
        for i in 0..LANES {
            let scalar = mt_scalar(&rs[i], v0, e1, e2);
            assert!(
                same_bits(lane_hit(&full, i), scalar),
                "packet lane {i} != scalar: {:?}",
                rs[i]
            );
            if act[i] {
                assert!(
                    same_bits(lane_hit(&h, i), scalar),
                    "masked run changed an active lane"
                );
            } else {
                assert!(!lane_true(h.mask, i), "inactive lane {i} reported a hit");
            }
            check(&rs[i], v0, e1, e2, scalar, &mut st);
        }
    }
    st.print("mt_packet random");
    assert!(
        st.disagree <= PAIRS / 1000,
        "too many borderline disagreements: {st:?}"
    );
    assert!(st.hits > PAIRS / 5, "too few hits to mean anything: {st:?}");
}

#[test]
fn mt_1xn_random_against_exact_and_reference() {
    let mut rng = SplitMix(0x6d74_316e);
    let mut st = Stats::default();
    for _ in 0..PAIRS / LANES {
        let (c, s) = frame(&mut rng);
        let aim = rand_point(&mut rng, c, s);
        let r = ray_towards(&mut rng, aim, s);
        // Triangles scattered around the aim point: about a third contain it.
        let tris: [[[f32; 3]; 3]; LANES] =
            core::array::from_fn(|_| core::array::from_fn(|_| f32v(rand_point(&mut rng, aim, s))));
        let v0s: [[f32; 3]; LANES] = core::array::from_fn(|i| tris[i][0]);
        let e1s: [[f32; 3]; LANES] = core::array::from_fn(|i| sub32(tris[i][1], tris[i][0]));
        let e2s: [[f32; 3]; LANES] = core::array::from_fn(|i| sub32(tris[i][2], tris[i][0]));
        let (v0, e1, e2) = (v3_from(&v0s), v3_from(&e1s), v3_from(&e2s));
        let rl = RayLanes::splat(&r);
        let (act, m) = random_mask(&mut rng);
        let full = mt_1xn(&rl, &v0, &e1, &e2, mask_all());
        let h = mt_1xn(&rl, &v0, &e1, &e2, m);
        for i in 0..LANES {
            let scalar = mt_scalar(&r, v0s[i], e1s[i], e2s[i]);
            assert!(
                same_bits(lane_hit(&full, i), scalar),
                "1xn lane {i} != scalar: {r:?}"
            );
            if act[i] {
                assert!(
                    same_bits(lane_hit(&h, i), scalar),
                    "masked run changed an active lane"
                );
            } else {
                assert!(!lane_true(h.mask, i), "inactive lane {i} reported a hit");
            }
            check(&r, v0s[i], e1s[i], e2s[i], scalar, &mut st);
        }
    }
    st.print("mt_1xn random");
    assert!(
        st.disagree <= PAIRS / 1000,
        "too many borderline disagreements: {st:?}"
    );
    assert!(
        st.hits > PAIRS / 10,
        "too few hits to mean anything: {st:?}"
    );
}

// ---------------------------------------------------------------- adversarial

/// Runs all three MT entry points on one case and returns the (agreed) scalar answer.
fn mt_all(r: &Ray1, v0: [f32; 3], e1: [f32; 3], e2: [f32; 3]) -> Option<(f32, f32, f32)> {
    let s = mt_scalar(r, v0, e1, e2);
    let p = mt_packet(&RayLanes::splat(r), v0, e1, e2, mask_all());
    let n = mt_1xn(
        &RayLanes::splat(r),
        &V3::splat(v0),
        &V3::splat(e1),
        &V3::splat(e2),
        mask_all(),
    );
    for i in 0..LANES {
        assert!(same_bits(lane_hit(&p, i), s) && same_bits(lane_hit(&n, i), s));
    }
    s
}

/// Small-integer triangles and rays: every operation up to the division is exact, so rays
/// through edges and vertices must hit (closed triangle), and power-of-two scalings give
/// bit-scaled answers.
#[test]
fn mt_exact_edges_vertices_and_power_of_two_scales() {
    let mut rng = SplitMix(0x6564_6765);
    let mut st = Stats::default();
    let mut count = 0;
    for _ in 0..4000 {
        let ri = |rng: &mut SplitMix| (rng.next() % 9) as f32 - 4.0;
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| [ri(&mut rng), ri(&mut rng), ri(&mut rng)]);
        let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
        // Targets: the vertices and the edge midpoints (exact: halves of small integers).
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
            let d = sub32(tg, o); // exact: small dyadic values
            let r = Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            let ex = tri_exact(o, d, &[p[0]], &[p[1]], &[p[2]]);
            let got = mt_all(&r, p[0], e1, e2);
            if ex.s == 0 {
                // Degenerate triangle or ray in its plane: exact det is 0 and so is the kernel's.
                assert!(got.is_none(), "det 0 must miss: {r:?} {p:?}");
                continue;
            }
            assert!(ex.on_boundary() && ex.hits_forward());
            let (t, u, v) = got.unwrap_or_else(|| panic!("edge/vertex ray missed: {r:?} {p:?}"));
            // Values within the derived bounds (the case itself is borderline: U, V or W is 0).
            check(&r, p[0], e1, e2, got, &mut st);
            count += 1;
            // The same case scaled by 2^±50 (exact; all products stay normal): same u, v, t·2^k.
            for k in [-50i32, 50] {
                let sc = 2f32.powi(k);
                let scl = |a: [f32; 3]| a.map(|x| x * sc);
                let r2 = Ray1 {
                    o: scl(o),
                    d,
                    tmin: 0.0,
                    tmax: f32::INFINITY,
                };
                let g2 = mt_all(&r2, scl(p[0]), scl(e1), scl(e2)).expect("scaled edge ray missed");
                assert_eq!(g2.1.to_bits(), u.to_bits());
                assert_eq!(g2.2.to_bits(), v.to_bits());
                assert_eq!(g2.0, t * sc);
            }
            // Reversed: t = -1 must miss.
            let rb = Ray1 {
                o,
                d: d.map(|x| -x),
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            assert!(
                mt_all(&rb, p[0], e1, e2).is_none(),
                "t < 0 reported: {rb:?}"
            );
        }
    }
    println!("mt exact edge/vertex hits: {count}");
    st.print("mt exact edges/vertices");
    assert!(count > 10_000);
}

#[test]
fn mt_degenerate_triangles_miss_and_never_nan() {
    let mut rng = SplitMix(0x64_6567_656e);
    let mut st = Stats::default();
    for _ in 0..20_000 {
        let (c, s) = frame(&mut rng);
        let a = f32v(rand_point(&mut rng, c, s));
        let b = f32v(rand_point(&mut rng, c, s));
        let e = sub32(b, a);
        let aim = rand_point(&mut rng, c, s);
        let mut r = ray_towards(&mut rng, aim, s);
        r.tmin = 0.0;
        r.tmax = f32::INFINITY;
        // Exactly degenerate as given to MT: zero area, repeated vertices, e2 = ±2^k·e1.
        for (e1, e2) in degenerate_edge_pairs(e) {
            assert!(
                mt_all(&r, a, e1, e2).is_none(),
                "degenerate hit: {r:?} {a:?} {e1:?} {e2:?}"
            );
        }
        // Collinear up to rounding: e2 = fl(3·e1), or the third vertex on the segment in f32.
        // The exact triangle is a sliver; any hit must be borderline and finite.
        // fl(3·e1) is within 2^-24 relative of 3·e1, so |det| <= γ5·AD: always borderline.
        let thrice = e.map(|x| x * 3.0);
        let got = mt_all(&r, a, e, thrice);
        assert!(
            check(&r, a, e, thrice, got, &mut st),
            "fl(3e) sliver not borderline"
        );
        let s_ = rng.f() as f32;
        let onseg = sub32(core::array::from_fn(|i| a[i] + s_ * e[i]), a);
        let got = mt_all(&r, a, e, onseg);
        check(&r, a, e, onseg, got, &mut st);
        // Rays aimed along the degenerate segment itself.
        let along = Ray1 {
            o: a,
            d: e,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        for (e1, e2) in [(e, [0.0f32; 3]), (e, e), (e, e.map(|x| x * 2.0))] {
            assert!(mt_all(&along, a, e1, e2).is_none());
        }
    }
    st.print("mt collinear-by-rounding");
}

#[test]
fn mt_rays_in_the_plane_and_grazing() {
    let mut rng = SplitMix(0x70_6c61_6e65);
    let mut st = Stats::default();
    let mut grazing_hits = 0;
    for _ in 0..20_000 {
        // Axis plane z = z0 with the ray inside it: det is exactly 0.
        let z0 = (rng.next() % 7) as f32 - 3.0;
        let p: [[f32; 3]; 3] =
            core::array::from_fn(|_| [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, z0]);
        let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
        let o = [rng.range(-3., 3.) as f32, rng.range(-3., 3.) as f32, z0];
        let d = [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, 0.0];
        let r = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        assert!(
            mt_all(&r, p[0], e1, e2).is_none(),
            "in-plane ray hit: {r:?} {p:?}"
        );
        // Grazing: direction tilted out of the plane by 2^-k (k up to 60), aimed at the
        // triangle, from far away. Classified against the exact result like the random test.
        let k = rng.range(10.0, 60.0);
        let (bu, bv) = (rng.range(-0.1, 1.1), rng.range(-0.1, 1.1));
        let aim: [f64; 3] =
            core::array::from_fn(|i| p[0][i] as f64 + bu * e1[i] as f64 + bv * e2[i] as f64);
        let dist = rng.range(1.0, 100.0);
        let dir = [d[0] as f64, d[1] as f64, -(2f64.powf(-k))];
        let l = len(dir);
        let o2 = f32v(core::array::from_fn(|i| aim[i] - dir[i] / l * dist));
        let r2 = Ray1 {
            o: o2,
            d: f32v(core::array::from_fn(|i| dir[i] / l)),
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let got = mt_all(&r2, p[0], e1, e2);
        grazing_hits += got.is_some() as usize;
        check(&r2, p[0], e1, e2, got, &mut st);
    }
    st.print("mt grazing");
    println!("mt grazing hits: {grazing_hits}");
    assert!(st.disagree <= st.n / 100, "{st:?}");
}

#[test]
fn mt_huge_and_tiny_scales() {
    for (seed, scale) in [(1u64, 1e15f64), (2, 1e-15), (3, 3.7e12), (4, 2.9e-13)] {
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
            let got = mt_all(&r, p[0], e1, e2);
            check(&r, p[0], e1, e2, got, &mut st);
        }
        st.print(&format!("mt scale {scale:e}"));
        assert!(st.hits > 4_000, "{st:?}");
        assert!(st.disagree <= 20, "{st:?}");
    }
}

/// The open interval (tmin, tmax): t exactly at either end misses, one ulp inside hits.
#[test]
fn mt_t_at_tmin_and_tmax() {
    let mut rng = SplitMix(0x746d6178);
    let mut n = 0;
    for _ in 0..20_000 {
        let (c, s) = frame(&mut rng);
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, s)));
        let (e1, e2) = (sub32(p[1], p[0]), sub32(p[2], p[0]));
        let aim =
            core::array::from_fn(|i| (p[0][i] as f64 + p[1][i] as f64 + p[2][i] as f64) / 3.0);
        let mut r = ray_towards(&mut rng, aim, s);
        r.tmin = 0.0;
        r.tmax = f32::INFINITY;
        let Some((t, ..)) = mt_all(&r, p[0], e1, e2) else {
            continue;
        };
        n += 1;
        let with =
            |tmin: f32, tmax: f32| mt_all(&Ray1 { tmin, tmax, ..r }, p[0], e1, e2).map(|h| h.0);
        assert_eq!(with(0.0, t), None);
        assert_eq!(with(0.0, t.next_up()), Some(t));
        assert_eq!(with(t, f32::INFINITY), None);
        assert_eq!(with(t.next_down(), f32::INFINITY), Some(t));
        assert_eq!(with(t.next_down(), t.next_up()), Some(t));
    }
    assert!(n > 10_000, "{n}");
    // Bits of the mask are only the lanes that hit.
    assert_eq!(
        bits(
            mt_packet(
                &RayLanes::splat(&Ray1 {
                    o: [0.; 3],
                    d: [0., 0., 1.],
                    tmin: 0.,
                    tmax: 1.
                }),
                [0., 0., 2.],
                [1., 0., 0.],
                [0., 1., 0.],
                mask_all()
            )
            .mask
        ),
        0
    );
}

#[test]
fn mt_nan_and_infinite_inputs_never_hit() {
    assert_non_finite_inputs_never_hit(mt_all);
}
