//! Watertight kernels (`wt_1xn`, `wt_packet`, `wt_scalar`) against the exact classification,
//! plus the watertightness property on closed meshes (and Möller–Trumbore's leak count there).
//!
//! # Tolerances (derived)
//! γ_m = m·u/(1 - m·u), u = 2⁻²⁴. Exact sheared coordinates of a vertex A = v - o (permuted
//! by the kernel's kx, ky, kz, which is a choice, not an approximation): Ax = A_kx - Sx·A_kz,
//! Sx = d_kx/d_kz (likewise y), Az = A_kz/d_kz. The kernel rounds A (1), Sx (1), the product
//! (1) and the difference (1): |Ax~ - Ax| ≤ γ4·(|A_kx| + |Sx·A_kz|) =: ex, and Az~ = Az(1+θ3).
//! U = Cx·By - Cy·Bx rounds each product and the difference (or, in the f64 fallback, the
//! exact difference twice: to f64, then to f32 — still ≤ γ2 relative, plus 2⁻¹⁴⁹ absolute for
//! the kept-sign subnormal):
//!   |U~ - U| ≤ γ2(|Cx~By~| + |Cy~Bx~|) + (1+γ2)(|Cx|·eBy + |By|·eCx + eCx·eBy + (same for
//!   Cy, Bx)) + 2⁻¹⁴⁹ =: eU, likewise eV, eW;
//!   det = U + V + W (2 roundings): eDet = eU + eV + eW + γ2(|U| + |V| + |W| + eU + eV + eW).
//! t~ = Σ fl(U_i~·fl(1/det~))·Az_i~ summed (≤ 3 roundings): t~ = Σ U_i~·Az_i(1+θ8)/det~, so
//!   |t~ - t| ≤ (Σ eU_i|Az_i|(1+γ8) + γ8Σ|U_i Az_i| + |t|·eDet)/(|det| - eDet),
//!   |u~ - u| ≤ (eV + |u|·eDet)/(|det| - eDet)(1 + γ2) + γ2|u|  (u = V/det, v = W/det).
//! Borderline: U, V, W or det within its bound of 0, or t within its bound of tmin/tmax; the
//! exact U, V, W are E_0, E_1, E_2 of the reference divided by -|d_kz|. Outside the borderline
//! band hit/miss must equal the exact one. The f64 values used are computed by the same
//! formulas (own error ≈ 2⁻²⁹ of the f32 bound): bounds widened by 1 + 2⁻²⁰.
//!
//! The kernel's conservative t test (`t_error_bound` in watertight.rs) keeps a hit if
//! t > Δt = Z_m(3(1 + 2⁻¹⁸)e_E/|det| + 11u), e_E = 2(γ2 X_m Y_m + X_m e_y + Y_m e_x + e_x e_y),
//! e_x = γ6(X_m + 2|d_kx|Z_m), from its *computed* sheared values, and otherwise only if its
//! f64 certification (`t_positive_f64`) proves t > 0. Here an upper bound of that
//! Δt is formed from the exact values (X_m + ex, |det| - eDet, ...; ×(1 + 2⁻¹⁶) for Δt's own
//! f32 evaluation, ≤ 15 roundings): an exact hit outside the borderline band may be missed only
//! where t is within that bound ("conservative rejections", counted). Every reported hit must
//! have an exactly positive t and a non-zero exact det (asserted with the exact signs).

use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::reference::triangle::{f64v, tri_exact, tri_ref};
use luch_kernels::simd::{lane_true, mask_all, mask_first, LANES};
use luch_kernels::triangle::mt_1xn;
use luch_kernels::watertight::{wt_1xn, wt_1xn_rows, wt_packet, wt_scalar, WtRay1};

mod common;
use common::*;

/// Checks one watertight answer against the exact classification and the derived bounds.
/// Returns whether the case was borderline.
fn check(r: &Ray1, v: [[f32; 3]; 3], got: Option<(f32, f32, f32)>, st: &mut Stats) -> bool {
    st.n += 1;
    let ex = tri_exact(r.o, r.d, &[v[0]], &[v[1]], &[v[2]]);
    let k = WtRay1::new(r);
    let (o, d) = (f64v(r.o), f64v(r.d));
    let (dz, sx, sy) = (d[k.kz], d[k.kx] / d[k.kz], d[k.ky] / d[k.kz]);
    // Exact sheared coordinates [x, y, z] and their f32 error bounds [ex, ey].
    let sh = |p: [f32; 3]| {
        let a: [f64; 3] = core::array::from_fn(|i| p[i] as f64 - o[i]);
        let (x, y, z) = (a[k.kx] - sx * a[k.kz], a[k.ky] - sy * a[k.kz], a[k.kz] / dz);
        let ex = gamma(4.) * (a[k.kx].abs() + (sx * a[k.kz]).abs()) * REF;
        let ey = gamma(4.) * (a[k.ky].abs() + (sy * a[k.kz]).abs()) * REF;
        ([x, y, z], [ex, ey])
    };
    let (a, b, c) = (sh(v[0]), sh(v[1]), sh(v[2]));
    // Edge function p.x·q.y - p.y·q.x and its bound.
    let edge = |p: ([f64; 3], [f64; 2]), q: ([f64; 3], [f64; 2])| {
        let (p, ep, q, eq) = (p.0, p.1, q.0, q.1);
        let val = p[0] * q[1] - p[1] * q[0];
        let prod = (p[0].abs() + ep[0]) * (q[1].abs() + eq[1])
            + (p[1].abs() + ep[1]) * (q[0].abs() + eq[0]);
        let prop = p[0].abs() * eq[1]
            + q[1].abs() * ep[0]
            + ep[0] * eq[1]
            + p[1].abs() * eq[0]
            + q[0].abs() * ep[1]
            + ep[1] * eq[0];
        let err =
            (gamma(2.) * prod + (1.0 + gamma(2.)) * prop + f64::from(f32::from_bits(1))) * REF;
        (val, err)
    };
    let (uu, eu) = edge(c, b);
    let (vv, ev) = edge(a, c);
    let (ww, ew) = edge(b, a);
    let det = uu + vv + ww;
    let ed = (eu + ev + ew + gamma(2.) * (uu.abs() + vv.abs() + ww.abs() + eu + ev + ew)) * REF;
    let num = uu * a.0[2] + vv * b.0[2] + ww * c.0[2];
    let (t, u, vb) = (num / det, vv / det, ww / det);
    let det_ok = det.abs() > ed;
    let bt = if det_ok {
        let en = (eu * a.0[2].abs() + ev * b.0[2].abs() + ew * c.0[2].abs()) * (1.0 + gamma(8.))
            + gamma(8.) * ((uu * a.0[2]).abs() + (vv * b.0[2]).abs() + (ww * c.0[2]).abs());
        (en + t.abs() * ed) / (det.abs() - ed) * REF
    } else {
        f64::INFINITY
    };
    let bary = |x: f64, e: f64| {
        ((e + x.abs() * ed) / (det.abs() - ed) * (1.0 + gamma(2.)) + gamma(2.) * x.abs()) * REF
    };
    let (tmin, tmax) = (r.tmin as f64, r.tmax as f64);
    // Upper bound of the kernel's Δt (module doc); +inf when det is not surely non-zero.
    let dt_hi = if det_ok {
        let m = |k: usize, e: f64| a.0[k].abs().max(b.0[k].abs()).max(c.0[k].abs()) + e;
        let e_x = a.1[0].max(b.1[0]).max(c.1[0]);
        let e_y = a.1[1].max(b.1[1]).max(c.1[1]);
        let (xm, ym) = (m(0, e_x), m(1, e_y));
        let zm = m(2, 0.0) * (1.0 + gamma(4.));
        let kex = gamma(6.) * (xm + 2.0 * d[k.kx].abs() * zm);
        let key = gamma(6.) * (ym + 2.0 * d[k.ky].abs() * zm);
        let e_e = 2.0 * (gamma(2.) * xm * ym + xm * key + ym * kex + kex * key)
            + f64::from(f32::from_bits(16));
        zm * (3.0 * (1.0 + 2f64.powi(-18)) * e_e / (det.abs() - ed) + 11.0 * U32)
            * (1.0 + 2f64.powi(-16))
    } else {
        f64::INFINITY
    };
    let border = !det_ok
        || uu.abs() <= eu
        || vv.abs() <= ev
        || ww.abs() <= ew
        || (t - tmin).abs() <= bt
        || (t - tmax).abs() <= bt;
    let truth = ex.line_hits() && t > tmin && t < tmax;
    if let Some((tk, uk, vk)) = got {
        assert!(
            tk.is_finite() && uk.is_finite() && vk.is_finite(),
            "non-finite hit {got:?} {r:?} {v:?}"
        );
        assert!(
            tk > r.tmin && tk < r.tmax,
            "hit outside (tmin, tmax): {got:?} {r:?}"
        );
        // The conservative t test's guarantee, in exact signs.
        assert!(
            ex.s != 0 && ex.t > 0,
            "hit with exact det 0 or exact t <= 0: {r:?} {v:?} {got:?} {ex:?}"
        );
    }
    // The exact edge functions and the sheared ones have opposite signs (U = -E0/|d_kz|).
    if !border {
        for (s, e) in [(uu, ex.e[0]), (vv, ex.e[1]), (ww, ex.e[2])] {
            assert_eq!(
                -(s.signum() as i32),
                e,
                "sheared edge sign vs exact: {r:?} {v:?}"
            );
        }
    }
    if border {
        st.borderline += 1;
        st.disagree += (got.is_some() != truth) as usize;
    } else if truth && got.is_none() && t <= dt_hi {
        st.conservative += 1;
    } else {
        assert_eq!(
            got.is_some(),
            truth,
            "hit/miss differs from exact: {r:?} {v:?} got {got:?} exact {ex:?} t {t} \
             (Δt bound {dt_hi:e})"
        );
        let rf = tri_ref(r.o, r.d, r.tmin, r.tmax, v[0], v[1], v[2]);
        assert_eq!(
            rf.is_some(),
            truth,
            "tri_ref disagrees with exact: {r:?} {v:?}"
        );
    }
    if let (Some((tk, uk, vk)), true) = (got, det_ok) {
        st.hits += 1;
        let (et, eu_, ev_) = (
            (tk as f64 - t).abs(),
            (uk as f64 - u).abs(),
            (vk as f64 - vb).abs(),
        );
        let (bu, bv) = (bary(u, ev), bary(vb, ew));
        assert!(
            et <= bt,
            "t error {et:e} > bound {bt:e}: {r:?} {v:?} {got:?} t {t}"
        );
        assert!(
            eu_ <= bu,
            "u error {eu_:e} > bound {bu:e}: {r:?} {v:?} {got:?} u {u}"
        );
        assert!(
            ev_ <= bv,
            "v error {ev_:e} > bound {bv:e}: {r:?} {v:?} {got:?} v {vb}"
        );
        st.max_t_ratio = st.max_t_ratio.max(et / bt);
        st.max_u_ratio = st.max_u_ratio.max(eu_ / bu).max(ev_ / bv);
        st.max_t_rel = st.max_t_rel.max(et / t.abs());
        st.max_uv_abs = st.max_uv_abs.max(eu_).max(ev_);
    }
    border
}

/// All three watertight entry points on one case; asserts they agree bit for bit.
fn wt_all(r: &Ray1, v: [[f32; 3]; 3]) -> Option<(f32, f32, f32)> {
    let s = wt_scalar(r, v[0], v[1], v[2]);
    let p = wt_packet(&RayLanes::splat(r), v[0], v[1], v[2], mask_all());
    let (a, b, c) = (V3::splat(v[0]), V3::splat(v[1]), V3::splat(v[2]));
    let n = wt_1xn(&WtRay1::new(r), &a, &b, &c, mask_all());
    let row = |p: [f32; 3]| [[p[0]; LANES], [p[1]; LANES], [p[2]; LANES]];
    let nr = wt_1xn_rows(
        &WtRay1::new(r),
        &row(v[0]),
        &row(v[1]),
        &row(v[2]),
        mask_all(),
    );
    for i in 0..LANES {
        assert!(
            same_bits(lane_hit(&p, i), s),
            "wt_packet != wt_scalar: {r:?} {v:?}"
        );
        assert!(
            same_bits(lane_hit(&n, i), s),
            "wt_1xn != wt_scalar: {r:?} {v:?}"
        );
        assert!(
            same_bits(lane_hit(&nr, i), s),
            "wt_1xn_rows != wt_scalar: {r:?} {v:?}"
        );
    }
    s
}

const PAIRS: usize = 131_072;

#[test]
fn wt_packet_random_against_exact_and_reference() {
    let mut rng = SplitMix(0x7774_7061_636b);
    let mut st = Stats::default();
    for _ in 0..PAIRS / LANES {
        let (c, s) = frame(&mut rng);
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, s)));
        let rs: [Ray1; LANES] = core::array::from_fn(|_| {
            let (bu, bv) = (rng.range(-0.1, 1.0), rng.range(-0.1, 1.0));
            let aim = core::array::from_fn(|i| {
                p[0][i] as f64 * (1.0 - bu - bv) + p[1][i] as f64 * bu + p[2][i] as f64 * bv
            });
            let mut r = ray_towards(&mut rng, aim, s);
            // Some axis-aligned and tie directions, to exercise every permutation and swap.
            if rng.chance(0.05) {
                let ax = (rng.next() % 3) as usize;
                let l = r.d[ax].abs().max(1e-3);
                r.d[ax] = if rng.chance(0.5) { l } else { -l };
                r.d[(ax + 1) % 3] = if rng.chance(0.5) { l } else { 0.0 };
            }
            r
        });
        let rays = rays_from(&rs);
        let (act, m) = random_mask(&mut rng);
        let full = wt_packet(&rays, p[0], p[1], p[2], mask_all());
        let h = wt_packet(&rays, p[0], p[1], p[2], m);
        for i in 0..LANES {
            let scalar = wt_scalar(&rs[i], p[0], p[1], p[2]);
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
            check(&rs[i], p, scalar, &mut st);
        }
    }
    st.print("wt_packet random");
    assert!(st.disagree <= PAIRS / 1000, "{st:?}");
    assert!(st.hits > PAIRS / 5, "{st:?}");
}

#[test]
fn wt_1xn_random_against_exact_and_reference() {
    let mut rng = SplitMix(0x7774_316e);
    let mut st = Stats::default();
    for _ in 0..PAIRS / LANES {
        let (c, s) = frame(&mut rng);
        let aim = rand_point(&mut rng, c, s);
        let r = ray_towards(&mut rng, aim, s);
        let tris: [[[f32; 3]; 3]; LANES] =
            core::array::from_fn(|_| core::array::from_fn(|_| f32v(rand_point(&mut rng, aim, s))));
        let vs: [V3; 3] = core::array::from_fn(|k| v3_from(&core::array::from_fn(|i| tris[i][k])));
        let wr = WtRay1::new(&r);
        let (act, m) = random_mask(&mut rng);
        let full = wt_1xn(&wr, &vs[0], &vs[1], &vs[2], mask_all());
        let h = wt_1xn(&wr, &vs[0], &vs[1], &vs[2], m);
        let rows: [[[f32; LANES]; 3]; 3] = core::array::from_fn(|k| {
            core::array::from_fn(|a| core::array::from_fn(|i| tris[i][k][a]))
        });
        for (mask, want) in [(mask_all(), &full), (m, &h)] {
            let got = wt_1xn_rows(&wr, &rows[0], &rows[1], &rows[2], mask);
            for i in 0..LANES {
                assert!(
                    same_bits(lane_hit(&got, i), lane_hit(want, i)),
                    "wt_1xn_rows lane {i} != wt_1xn: {r:?}"
                );
            }
        }
        for i in 0..LANES {
            let scalar = wt_scalar(&r, tris[i][0], tris[i][1], tris[i][2]);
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
            check(&r, tris[i], scalar, &mut st);
        }
    }
    st.print("wt_1xn random");
    assert!(st.disagree <= PAIRS / 1000, "{st:?}");
    assert!(st.hits > PAIRS / 10, "{st:?}");
}

/// Small-integer cases aimed exactly at vertices and edge midpoints of one triangle: the
/// exact answer is "on the boundary" (borderline for a single triangle: watertightness is a
/// property of meshes, tested below), so values are checked against the bounds and hits
/// counted; reversed rays (t = -1) must miss.
#[test]
fn wt_edges_vertices_single_triangle() {
    let mut rng = SplitMix(0x7765_6467);
    let mut st = Stats::default();
    for _ in 0..4000 {
        let ri = |rng: &mut SplitMix| (rng.next() % 9) as f32 - 4.0;
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| [ri(&mut rng), ri(&mut rng), ri(&mut rng)]);
        let mid = |a: [f32; 3], b: [f32; 3]| -> [f32; 3] {
            core::array::from_fn(|i| (a[i] + b[i]) * 0.5)
        };
        let o = [
            ri(&mut rng) * 4.0 + 0.5,
            ri(&mut rng) * 4.0 + 0.25,
            ri(&mut rng) * 4.0 + 0.75,
        ];
        for tg in [
            p[0],
            p[1],
            p[2],
            mid(p[0], p[1]),
            mid(p[1], p[2]),
            mid(p[2], p[0]),
        ] {
            let d = sub32(tg, o);
            let r = Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            let ex = tri_exact(o, d, &[p[0]], &[p[1]], &[p[2]]);
            let got = wt_all(&r, p);
            // Exact det 0 (degenerate, or the ray in the plane): the shear rounds, so this is
            // only borderline for the watertight kernel (MT's integer arithmetic is exact).
            let border = check(&r, p, got, &mut st);
            assert!(ex.s != 0 || border);
            let rb = Ray1 {
                d: d.map(|x| -x),
                ..r
            };
            assert!(wt_all(&rb, p).is_none(), "t < 0 reported: {rb:?}");
        }
    }
    st.print("wt exact edges/vertices (single triangle)");
    // Power-of-two scale invariance: sheared coordinates scale exactly, so does everything.
    let p = [[0.0f32, 0.0, 1.0], [3.0, 0.0, 1.5], [0.0, 5.0, 0.75]];
    let r = Ray1 {
        o: [0.5, 0.7, -2.0],
        d: [0.1, 0.3, 1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    let (t, u, v) = wt_all(&r, p).expect("hit");
    for k in [-50, 50] {
        let sc = 2f32.powi(k);
        let r2 = Ray1 {
            o: r.o.map(|x| x * sc),
            ..r
        };
        let (t2, u2, v2) = wt_all(&r2, p.map(|q| q.map(|x| x * sc))).expect("scaled hit");
        assert_eq!(
            (t2, u2.to_bits(), v2.to_bits()),
            (t * sc, u.to_bits(), v.to_bits())
        );
    }
}

#[test]
fn wt_degenerate_in_plane_grazing_and_nan() {
    let mut rng = SplitMix(0x7764_6567);
    let mut st = Stats::default();
    for _ in 0..20_000 {
        let (c, s) = frame(&mut rng);
        let a = f32v(rand_point(&mut rng, c, s));
        let b = f32v(rand_point(&mut rng, c, s));
        let aim = rand_point(&mut rng, c, s);
        let mut r = ray_towards(&mut rng, aim, s);
        r.tmin = 0.0;
        r.tmax = f32::INFINITY;
        // Zero area and repeated vertices: the sheared coordinates repeat bitwise, so the edge
        // functions cancel exactly and det is 0.
        for v in [[a, a, a], [a, a, b], [a, b, a], [b, a, a]] {
            assert!(wt_all(&r, v).is_none(), "degenerate hit: {r:?} {v:?}");
            assert!(wt_all(
                &Ray1 {
                    o: a,
                    d: sub32(b, a),
                    ..r
                },
                v
            )
            .is_none());
        }
        // Collinear (third vertex on the segment, rounded in f32): exact sliver, check it.
        let s_ = rng.f() as f32;
        let m = core::array::from_fn(|i| a[i] + s_ * (b[i] - a[i]));
        let got = wt_all(&r, [a, b, m]);
        check(&r, [a, b, m], got, &mut st);
    }
    st.print("wt collinear-by-rounding");
    let mut st = Stats::default();
    for _ in 0..20_000 {
        // In an axis plane: det is exactly 0 (all sheared z... the edge functions of a ray in
        // the plane are collinear in the sheared 2-D view). Compare with the exact answer.
        let z0 = (rng.next() % 7) as f32 - 3.0;
        let p: [[f32; 3]; 3] =
            core::array::from_fn(|_| [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, z0]);
        let o = [rng.range(-3., 3.) as f32, rng.range(-3., 3.) as f32, z0];
        let d = [rng.range(-1., 1.) as f32, rng.range(-1., 1.) as f32, 0.0];
        let r = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let got = wt_all(&r, p);
        assert!(tri_exact(o, d, &[p[0]], &[p[1]], &[p[2]]).s == 0);
        assert!(
            check(&r, p, got, &mut st),
            "in-plane case must be borderline (det 0)"
        );
        assert!(got.is_none(), "in-plane ray hit: {r:?} {p:?}");
        // Grazing, as in the MT test.
        let k = rng.range(10.0, 60.0);
        let (bu, bv) = (rng.range(-0.1, 1.1), rng.range(-0.1, 1.1));
        let aim: [f64; 3] = core::array::from_fn(|i| {
            p[0][i] as f64 + bu * (p[1][i] - p[0][i]) as f64 + bv * (p[2][i] - p[0][i]) as f64
        });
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
        let got = wt_all(&r2, p);
        check(&r2, p, got, &mut st);
    }
    st.print("wt in-plane + grazing");
    assert!(st.disagree <= st.n / 100, "{st:?}");
    // NaN / infinite / zero inputs never hit.
    let tri = [[0.0f32, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]];
    let good = Ray1 {
        o: [0.2, 0.2, 0.0],
        d: [0.0, 0.0, 1.0],
        tmin: 0.0,
        tmax: f32::INFINITY,
    };
    assert!(wt_all(&good, tri).is_some());
    assert!(wt_all(
        &Ray1 {
            d: [0.0; 3],
            ..good
        },
        tri
    )
    .is_none());
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for i in 0..3 {
            let mut r = good;
            r.d[i] = bad;
            assert!(wt_all(&r, tri).is_none(), "{r:?}");
            let mut r = good;
            r.o[i] = bad;
            assert!(wt_all(&r, tri).is_none(), "{r:?}");
            let mut t2 = tri;
            t2[1][i] = bad;
            assert!(wt_all(&good, t2).is_none());
        }
    }
}

/// The conservative t test: a ray leaving a point *exactly* on an axis-aligned triangle (exact
/// plane distance t = 0, so with tmin = 0 it must miss) along a grazing direction, cos 1e-8 …
/// 0.3 to the plane, either side, never re-hits it. Before the t > Δt test the computed t of
/// these rays was rounding noise of either sign (the sheared vertices' rounding tilts the
/// plane by ~u·size, amplified by 1/cos), and the stability suite's spawn points on
/// axis-aligned planes re-hit their triangle 6,907 times (docs/robustness.md, case 2).
/// Control: the same ray started `s` back along -d must hit where the exact test says so
/// (outside the borderline band of `check`), so the rejection is not a blanket one.
#[test]
fn wt_grazing_rays_from_exact_points_never_rehit() {
    let mut rng = SplitMix(0x0067_7261_7a65);
    let (mut n, mut through, mut st) = (0usize, 0usize, Stats::default());
    for _ in 0..40_000 {
        let k = (rng.next() % 3) as usize;
        let s = 2f64.powi(rng.range(-10.0, 10.0) as i32);
        let mut centre: [f64; 3] = core::array::from_fn(|_| rng.range(-1e3, 1e3) * s);
        // The plane x_k = 0 or an f32 constant: every point below has that coordinate exactly.
        let plane = if rng.chance(0.3) {
            0.0
        } else {
            centre[k] as f32
        };
        centre[k] = plane as f64;
        let on_plane = |p: [f64; 3]| {
            let mut q = f32v(p);
            q[k] = plane;
            q
        };
        let (i, j) = ((k + 1) % 3, (k + 2) % 3);
        let v: [[f32; 3]; 3] = core::array::from_fn(|_| {
            let mut p = centre;
            p[i] += s * rng.range(-1.0, 1.0);
            p[j] += s * rng.range(-1.0, 1.0);
            on_plane(p)
        });
        // An interior point (weights >= 0.05), rounded in-plane: exactly on the plane.
        let w: [f64; 3] = core::array::from_fn(|_| rng.range(0.05, 1.0));
        let ws = w[0] + w[1] + w[2];
        let o = on_plane(core::array::from_fn(|c| {
            (0..3).map(|q| w[q] / ws * v[q][c] as f64).sum::<f64>()
        }));
        // Grazing: a unit in-plane direction tilted by ±10^-g (g in [0.5, 8]), or in the plane.
        let a = rng.range(0.0, core::f64::consts::TAU);
        let mut dir = [0.0; 3];
        dir[i] = a.cos();
        dir[j] = a.sin();
        if !rng.chance(0.1) {
            let tilt = 10f64.powf(-rng.range(0.5, 8.0));
            dir[k] = if rng.chance(0.5) { tilt } else { -tilt };
        }
        let l = len(dir);
        let d = f32v(dir.map(|x| x / l));
        let r = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let ex = tri_exact(o, d, &[v[0]], &[v[1]], &[v[2]]);
        if ex.s == 0 && d[k] != 0.0 {
            continue; // the rounded triangle collapsed
        }
        n += 1;
        through += ex.line_hits() as usize;
        assert_eq!(ex.t, 0, "origin not exactly on the plane: {r:?} {v:?}");
        let got = wt_all(&r, v);
        assert!(
            got.is_none(),
            "re-hit from an exact point: {r:?} {v:?} {got:?}"
        );
        // Control, judged by the exact classification and the derived bounds.
        let back = f32v(core::array::from_fn(|c| o[c] as f64 - s * d[c] as f64));
        let rc = Ray1 { o: back, ..r };
        let gc = wt_all(&rc, v);
        check(&rc, v, gc, &mut st);
    }
    st.print("wt grazing control (started s back)");
    println!("wt grazing from exact points: {n} rays, {through} with the line through the triangle, 0 re-hits");
    assert!(n >= 35_000 && through >= n / 2, "{n} {through}");
    assert!(st.hits >= n / 4, "{st:?}");
    assert!(st.disagree <= n / 100, "{st:?}");
}

#[test]
fn wt_huge_tiny_scales_and_t_interval() {
    for (seed, scale) in [(11u64, 1e15f64), (12, 1e-15), (13, 3.7e12), (14, 2.9e-13)] {
        let mut rng = SplitMix(seed);
        let mut st = Stats::default();
        for _ in 0..20_000 {
            let c = rng.unit().map(|x| x * scale * rng.range(0.0, 3.0));
            let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, scale)));
            let (bu, bv) = (rng.range(-0.1, 1.0), rng.range(-0.1, 1.0));
            let aim = core::array::from_fn(|i| {
                p[0][i] as f64 * (1.0 - bu - bv) + p[1][i] as f64 * bu + p[2][i] as f64 * bv
            });
            let r = ray_towards(&mut rng, aim, scale);
            let got = wt_all(&r, p);
            check(&r, p, got, &mut st);
        }
        st.print(&format!("wt scale {scale:e}"));
        assert!(st.hits > 4_000, "{st:?}");
        assert!(st.disagree <= 20, "{st:?}");
    }
    // Open interval (tmin, tmax).
    let mut rng = SplitMix(15);
    let mut n = 0;
    for _ in 0..20_000 {
        let (c, s) = frame(&mut rng);
        let p: [[f32; 3]; 3] = core::array::from_fn(|_| f32v(rand_point(&mut rng, c, s)));
        let aim =
            core::array::from_fn(|i| (p[0][i] as f64 + p[1][i] as f64 + p[2][i] as f64) / 3.0);
        let r = Ray1 {
            tmin: 0.0,
            tmax: f32::INFINITY,
            ..ray_towards(&mut rng, aim, s)
        };
        let Some((t, ..)) = wt_all(&r, p) else {
            continue;
        };
        n += 1;
        let with = |tmin: f32, tmax: f32| wt_all(&Ray1 { tmin, tmax, ..r }, p).map(|h| h.0);
        assert_eq!(with(0.0, t), None);
        assert_eq!(with(0.0, t.next_up()), Some(t));
        assert_eq!(with(t, f32::INFINITY), None);
        assert_eq!(with(t.next_down(), f32::INFINITY), Some(t));
    }
    assert!(n > 10_000, "{n}");
}

// ---------------------------------------------------------------- watertightness

struct Mesh {
    name: String,
    v: Vec<[f32; 3]>,
    tri: Vec<[usize; 3]>,
    /// A point well inside, and a radius of points around it that stay inside.
    inside: [f64; 3],
    inside_r: f64,
}

fn icosphere(level: usize, scale: f64) -> Mesh {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = vec![
        [-1., g, 0.],
        [1., g, 0.],
        [-1., -g, 0.],
        [1., -g, 0.],
        [0., -1., g],
        [0., 1., g],
        [0., -1., -g],
        [0., 1., -g],
        [g, 0., -1.],
        [g, 0., 1.],
        [-g, 0., -1.],
        [-g, 0., 1.],
    ];
    let mut tri: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(tri.len() * 4);
        for &[a, b, c] in &tri {
            let mut m = |i: usize, j: usize| {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    v.push(core::array::from_fn(|k| (v[i][k] + v[j][k]) / 2.0));
                    v.len() - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tri = next;
    }
    let v = v
        .iter()
        .map(|p| f32v(p.map(|x| x / len(*p) * scale)))
        .collect();
    Mesh {
        name: format!("icosphere {} tris x {scale:e}", tri.len()),
        v,
        tri,
        inside: [0.0; 3],
        inside_r: 0.5 * scale,
    }
}

fn cube(scale: f64) -> Mesh {
    let v = (0..8)
        .map(|i| {
            f32v(
                [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]
                    .map(|x| (2.0 * x - 1.0) * scale),
            )
        })
        .collect();
    let quads = [
        [0, 1, 3, 2],
        [4, 6, 7, 5],
        [0, 4, 5, 1],
        [2, 3, 7, 6],
        [0, 2, 6, 4],
        [1, 5, 7, 3],
    ];
    let tri = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        name: format!("cube x {scale:e}"),
        v,
        tri,
        inside: [0.0; 3],
        inside_r: 0.8 * scale,
    }
}

/// A cone: 64 triangles fanned around the apex, closed by 64 around the base centre.
fn cone(scale: f64) -> Mesh {
    let n = 64;
    let mut v = vec![f32v([0.0, 0.0, 1.7 * scale]), [0.0; 3]];
    for i in 0..n {
        let a = (i as f32) * core::f32::consts::TAU / n as f32;
        v.push([a.cos() * scale as f32, a.sin() * scale as f32, 0.0]);
    }
    let mut tri = Vec::new();
    for i in 0..n {
        let (b0, b1) = (2 + i, 2 + (i + 1) % n);
        tri.push([0, b0, b1]);
        tri.push([1, b1, b0]);
    }
    Mesh {
        name: format!("cone 128 tris x {scale:e}"),
        v,
        tri,
        inside: [0.0, 0.0, 0.5 * scale],
        inside_r: 0.25 * scale,
    }
}

#[derive(Default)]
struct Leaks {
    rays: usize,
    wt_1xn: usize,
    wt_packet: usize,
    wt_scalar: usize,
    mt_1xn: usize,
    mt_1xn_unit_d: usize,
}

/// Shoots `rays` rays from inside points at shared edges (points v_a + s(v_b - v_a) in f32)
/// and shared vertices; counts the rays no triangle hits, per kernel.
fn shoot(m: &Mesh, rays: usize, rng: &mut SplitMix) -> Leaks {
    let mut lk = Leaks::default();
    let nt = m.tri.len();
    let blocks = nt.div_ceil(LANES);
    // SoA leaf blocks of LANES triangles (the last padded with copies, masked off).
    let col = |b: usize, k: usize, e: bool| -> V3 {
        let vs: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            let t = m.tri[(b * LANES + i).min(nt - 1)];
            let p = m.v[t[k]];
            if e {
                sub32(p, m.v[t[0]])
            } else {
                p
            }
        });
        v3_from(&vs)
    };
    let vb: Vec<[V3; 3]> = (0..blocks)
        .map(|b| [col(b, 0, false), col(b, 1, false), col(b, 2, false)])
        .collect();
    let eb: Vec<[V3; 2]> = (0..blocks)
        .map(|b| [col(b, 1, true), col(b, 2, true)])
        .collect();
    let rays = rays / LANES * LANES;
    let mut batch: Vec<Ray1> = Vec::with_capacity(LANES);
    for _ in 0..rays {
        let w = rng.unit();
        let rr = m.inside_r * rng.f();
        let o = f32v(core::array::from_fn(|i| m.inside[i] + w[i] * rr));
        let t = m.tri[(rng.next() % nt as u64) as usize];
        let target = if rng.chance(0.25) {
            m.v[t[(rng.next() % 3) as usize]]
        } else {
            let k = (rng.next() % 3) as usize;
            let (a, b) = (m.v[t[k]], m.v[t[(k + 1) % 3]]);
            let s = rng.f() as f32;
            core::array::from_fn(|i| a[i] + s * (b[i] - a[i]))
        };
        let r = Ray1 {
            o,
            d: sub32(target, o),
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        lk.rays += 1;
        let wr = WtRay1::new(&r);
        let rl = RayLanes::splat(&r);
        // MT's det scales with |d|·size²: with d ~ size it leaves f32's range at sizes ~1e13
        // (and ~1e-13), so count it also with d normalised (f32) to see its rounding leaks.
        let l = len(f64v(r.d));
        let ru = Ray1 {
            d: f32v(f64v(r.d).map(|x| x / l)),
            ..r
        };
        let rlu = RayLanes::splat(&ru);
        let (mut hit_wt, mut hit_mt, mut hit_mtu) = (false, false, false);
        for b in 0..blocks {
            let act = mask_first(nt - b * LANES);
            hit_wt |= wt_1xn(&wr, &vb[b][0], &vb[b][1], &vb[b][2], act).mask.any();
            hit_mt |= mt_1xn(&rl, &vb[b][0], &eb[b][0], &eb[b][1], act).mask.any();
            hit_mtu |= mt_1xn(&rlu, &vb[b][0], &eb[b][0], &eb[b][1], act)
                .mask
                .any();
        }
        lk.wt_1xn += !hit_wt as usize;
        lk.mt_1xn += !hit_mt as usize;
        lk.mt_1xn_unit_d += !hit_mtu as usize;
        let hit_s = m
            .tri
            .iter()
            .any(|t| wt_scalar(&r, m.v[t[0]], m.v[t[1]], m.v[t[2]]).is_some());
        lk.wt_scalar += !hit_s as usize;
        batch.push(r);
        if batch.len() == LANES {
            let rs: [Ray1; LANES] = core::array::from_fn(|i| batch[i]);
            let pk = rays_from(&rs);
            let mut any = 0u32;
            for t in &m.tri {
                any |= wt_packet(&pk, m.v[t[0]], m.v[t[1]], m.v[t[2]], mask_all())
                    .mask
                    .to_bitmask();
            }
            lk.wt_packet += LANES - any.count_ones() as usize;
            batch.clear();
        }
    }
    println!(
        "{}: {} rays, leaks: wt_1xn {}, wt_packet {}, wt_scalar {}, mt_1xn {} (unit d: {})",
        m.name, lk.rays, lk.wt_1xn, lk.wt_packet, lk.wt_scalar, lk.mt_1xn, lk.mt_1xn_unit_d
    );
    lk
}

#[test]
fn watertight_closed_meshes_do_not_leak() {
    let mut rng = SplitMix(0x77_6174_6572);
    let meshes = [
        (icosphere(3, 1.0), 16_384),
        (icosphere(3, 3.7), 16_384),
        (icosphere(3, 1.37e15), 8_192),
        (icosphere(3, 2.3e-15), 8_192),
        (icosphere(4, 0.77), 8_192),
        (cube(1.0), 16_384),
        (cube(5.3e14), 8_192),
        (cone(1.0), 16_384),
        (cone(9.1e-14), 8_192),
    ];
    let mut total = Leaks::default();
    for (m, n) in &meshes {
        let lk = shoot(m, *n, &mut rng);
        total.rays += lk.rays;
        total.wt_1xn += lk.wt_1xn;
        total.wt_packet += lk.wt_packet;
        total.wt_scalar += lk.wt_scalar;
        total.mt_1xn += lk.mt_1xn;
        total.mt_1xn_unit_d += lk.mt_1xn_unit_d;
    }
    println!(
        "all meshes: {} rays, leaks: wt_1xn {}, wt_packet {}, wt_scalar {}, mt_1xn {} \
         (unit d: {}) (MT: reported only)",
        total.rays,
        total.wt_1xn,
        total.wt_packet,
        total.wt_scalar,
        total.mt_1xn,
        total.mt_1xn_unit_d
    );
    assert!(total.rays >= 100_000);
    assert_eq!(total.wt_1xn, 0, "wt_1xn leaked");
    assert_eq!(total.wt_packet, 0, "wt_packet leaked");
    assert_eq!(total.wt_scalar, 0, "wt_scalar leaked");
}
