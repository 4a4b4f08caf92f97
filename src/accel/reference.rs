//! Brute-force f64 reference for traversal tests: every triangle against the ray, exact-ish
//! (f64 from the f32 inputs), each candidate carrying the error bound of the f32 kernel that
//! traversal used, so a test can tell a real disagreement from rounding at a boundary.
//!
//! # Error bounds (Higham, *Accuracy and Stability*, §3.1: γ(n) = n·u/(1 - n·u))
//! `u` below is `2^-24 + 2^-53`: the f32 kernel's unit roundoff plus the reference's own f64
//! one, so the bound also covers the reference's rounding of the same expressions. Absolute-
//! value polynomials (`|a| ×⁺ |b|`: the cross product with every term made positive) bound each
//! computed expression's rounding: an expression whose longest path has n roundings errs by at
//! most γ(n) times its absolute-value polynomial, first-order in the input roundings, which are
//! counted in n.
//!
//! **Möller–Trumbore** (luch_kernels::triangle, with e1, e2 computed from the vertices at the
//! test, one rounding each; the kernel arranges Cramer's rule around n = e1 × e2, k = a × d,
//! a = v0 - o): n has 3 roundings (edge, product, difference), det = d·n: 3 + 3 = γ6 ·
//! |d|·N where N = |e1| ×⁺ |e2|; U = e2·k and V = -e1·k: edge/a 1 + cross 2 + dot 3 = γ6 ·
//! |e2|·K, |e1|·K with K = |a| ×⁺ |d|; U + V: one more rounding, γ7. t = a·(n·(1/det)):
//! a 1, n 3, reciprocal 1, scaling 1, dot 3 ⇒ numerator within γ9 · |a|·N over the computed
//! det; with det's relative error β = γ6·|d|·N/|det| that gives
//! `|Δt| ≤ (γ9·|a|·N/|det| + |t|·β) / (1 - β)`. A boundary (U = 0, V = 0, U + V = det,
//! det = 0) is *ambiguous* when the exact value is within its bound of it.
//!
//! **Watertight** (luch_kernels::watertight): vertices translated (1 rounding), sheared
//! x' = x - Sx·z with Sx = dx/dz rounded (1) and the product and difference (2): ΔX = γ4 ·
//! (|x| + |Sx·z|), same for y; z' = Sz·z: γ3·|z'|. Edge functions E = p_x·q_y - p_y·q_x with
//! plain products: |ΔE| ≤ (1 + γ2)·[(|p_x| + ΔX_p)(|q_y| + ΔY_q) + (|p_y| + ΔY_p)(|q_x| +
//! ΔX_q)] - (|p_x q_y| + |p_y q_x|). det = U + V + W: two roundings. Barycentrics b = E/det
//! (reciprocal and product: γ2): |Δb| ≤ (1 + γ2)(ΔE + |b|·Δdet)/(|det| - Δdet) + γ2·|b|.
//! t = Σ b_i z'_i with an FMA chain (γ3): |Δt| ≤ Σ (|Δb_i|(|z'_i| + Δz'_i) + |b_i| Δz'_i) +
//! γ3 Σ (|b_i| + |Δb_i|)(|z'_i| + Δz'_i). An edge is ambiguous when |E| ≤ ΔE (its computed sign
//! may differ; the kernel's f64 fallback only fixes exact zeros).
//!
//! Both: t against (tmin, tmax) is ambiguous within Δt of either end.

use super::TriTest;
use glam::{DVec3, Vec3};
use luch_kernels::lanes::Ray1;

const U: f64 = 1.0 / 16_777_216.0 + 1.0 / 9_007_199_254_740_992.0;

/// γ(n) for the combined f32 + f64 unit roundoff.
pub fn gamma(n: u32) -> f64 {
    let nu = n as f64 * U;
    nu / (1.0 - nu)
}

/// How sure the reference is about a triangle's hit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    /// Inside by more than the kernel's error bound on every test.
    Hit,
    /// Within the error bound of an edge, a vertex, the t range ends, or det = 0: the kernel
    /// may report it or not.
    Ambiguous,
}

/// One triangle the ray hits or may hit.
#[derive(Clone, Copy, Debug)]
pub struct Candidate {
    pub prim: u32,
    /// Exact-ish distance (f64 from the f32 inputs).
    pub t: f64,
    /// Bound on |t_kernel - t| (may be +inf for near-parallel triangles).
    pub t_err: f64,
    pub class: Class,
}

type P = DVec3;

/// The f32 input in f64 (exact).
fn f(a: [f32; 3]) -> P {
    Vec3::from(a).as_dvec3()
}
/// |a| ×⁺ |b|.
fn cross_abs(a: P, b: P) -> P {
    let (a, b) = (a.abs(), b.abs());
    DVec3::new(
        a.y * b.z + a.z * b.y,
        a.z * b.x + a.x * b.z,
        a.x * b.y + a.y * b.x,
    )
}

/// Classify an exact value `x` with error bound `e` against `x > 0` (Some(true) surely
/// positive, Some(false) surely negative, None within the bound of 0).
fn sign(x: f64, e: f64) -> Option<bool> {
    if x > e {
        Some(true)
    } else if x < -e {
        Some(false)
    } else {
        None
    }
}

/// Classify t against the open interval (tmin, tmax): None = ambiguous, Some(in/out).
fn in_range(t: f64, err: f64, r: &Ray1) -> Option<bool> {
    let (lo, hi) = (r.tmin as f64, r.tmax as f64);
    if t - err > lo && t + err < hi {
        Some(true)
    } else if t + err <= lo || t - err >= hi || t.is_nan() {
        Some(false)
    } else {
        None
    }
}

/// The reference's view of `ray` against one triangle for the kernel `test`.
pub fn classify(ray: &Ray1, v: [[f32; 3]; 3], prim: u32, test: TriTest) -> Option<Candidate> {
    let o = f(ray.o);
    let d = f(ray.d);
    if !d.is_finite() || !o.is_finite() {
        return None;
    }
    let (v0, v1, v2) = (f(v[0]), f(v[1]), f(v[2]));
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let n = e1.cross(e2);
    let a = v0 - o;
    let det = d.dot(n);
    let nabs = cross_abs(e1, e2);
    let det_abs = d.abs().dot(nabs);
    match test {
        TriTest::Fast => {
            let det_err = gamma(6) * det_abs;
            if det_abs == 0.0 {
                return None; // zero-area or zero direction: the kernel's det is exactly 0
            }
            let k = a.cross(d);
            let kabs = cross_abs(a, d);
            let (uu, vv) = (e2.dot(k), -e1.dot(k));
            let (ue, ve) = (gamma(6) * e2.abs().dot(kabs), gamma(6) * e1.abs().dot(kabs));
            let s = if det < 0.0 { -1.0 } else { 1.0 };
            let w = det.abs() - s * (uu + vv);
            let we = gamma(7) * (e2.abs().dot(kabs) + e1.abs().dot(kabs)) + det_err;
            let tests = [sign(s * uu, ue), sign(s * vv, ve), sign(w, we)];
            if tests.contains(&Some(false)) {
                return None;
            }
            let parallel = det.abs() <= det_err;
            let t = a.dot(n) / det;
            let beta = det_err / det.abs();
            let t_err = if parallel || beta >= 1.0 {
                f64::INFINITY
            } else {
                (gamma(9) * a.abs().dot(nabs) / det.abs() + t.abs() * beta) / (1.0 - beta)
            };
            let range = if parallel {
                None
            } else {
                in_range(t, t_err, ray)
            };
            if range == Some(false) {
                return None;
            }
            let sure = !parallel && range == Some(true) && tests.iter().all(|x| *x == Some(true));
            Some(Candidate {
                prim,
                t: if parallel { f64::NAN } else { t },
                t_err,
                class: if sure { Class::Hit } else { Class::Ambiguous },
            })
        }
        TriTest::Watertight => watertight(ray, [v0, v1, v2], d, det, n, prim),
    }
}

fn watertight(ray: &Ray1, v: [P; 3], d: P, det_geo: f64, n: P, prim: u32) -> Option<Candidate> {
    let o = f(ray.o);
    let ad = d.abs();
    let kz = if ad[2] >= ad[0] && ad[2] >= ad[1] {
        2
    } else if ad[1] >= ad[0] {
        1
    } else {
        0
    };
    let (mut kx, mut ky) = ((kz + 1) % 3, (kz + 2) % 3);
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    if d[kz] == 0.0 {
        return None; // zero direction
    }
    let (sx, sy, sz) = (d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]);
    // Sheared vertices and their error bounds.
    let mut p = [[0.0f64; 3]; 3];
    let mut pe = [[0.0f64; 3]; 3];
    for i in 0..3 {
        let q = v[i] - o;
        let (x, y, z) = (q[kx], q[ky], q[kz]);
        p[i] = [x - sx * z, y - sy * z, sz * z];
        pe[i] = [
            gamma(4) * (x.abs() + (sx * z).abs()),
            gamma(4) * (y.abs() + (sy * z).abs()),
            gamma(3) * (sz * z).abs(),
        ];
    }
    let edge = |i: usize, j: usize| {
        // E = p_i.x * p_j.y - p_i.y * p_j.x
        let (px, py, qx, qy) = (p[i][0], p[i][1], p[j][0], p[j][1]);
        let (ex, ey, fx, fy) = (pe[i][0], pe[i][1], pe[j][0], pe[j][1]);
        let e = px * qy - py * qx;
        let exact_abs = (px * qy).abs() + (py * qx).abs();
        let pert = (px.abs() + ex) * (qy.abs() + fy) + (py.abs() + ey) * (qx.abs() + fx);
        let err = (1.0 + gamma(2)) * pert - exact_abs + gamma(1) * exact_abs;
        (e, err)
    };
    // Kernel: U = C×B, V = A×C, W = B×A (weights of v0, v1, v2).
    let (uu, ue) = edge(2, 1);
    let (vv, ve) = edge(0, 2);
    let (ww, we) = edge(1, 0);
    let su = [sign(uu, ue), sign(vv, ve), sign(ww, we)];
    let any_pos = su.contains(&Some(true));
    let any_neg = su.contains(&Some(false));
    if any_pos && any_neg {
        return None; // surely mixed signs: a miss
    }
    let det = uu + vv + ww;
    let det_e = ue + ve + we + gamma(2) * (uu.abs() + vv.abs() + ww.abs() + ue + ve + we);
    if det.abs() <= det_e {
        // Near-parallel (or zero-area): the kernel may report anything in range.
        if det_geo == 0.0 && n.dot(n) == 0.0 {
            return None;
        }
        return Some(Candidate {
            prim,
            t: f64::NAN,
            t_err: f64::INFINITY,
            class: Class::Ambiguous,
        });
    }
    let b = [uu / det, vv / det, ww / det];
    let be = [ue, ve, we];
    let mut t = 0.0;
    let mut t_err = 0.0;
    let mut comb = 0.0;
    for i in 0..3 {
        let db = (1.0 + gamma(2)) * (be[i] + b[i].abs() * det_e) / (det.abs() - det_e)
            + gamma(2) * b[i].abs();
        let z = p[i][2];
        let dz = pe[i][2];
        t += b[i] * z;
        t_err += db * (z.abs() + dz) + b[i].abs() * dz;
        comb += (b[i].abs() + db) * (z.abs() + dz);
    }
    t_err += gamma(3) * comb;
    let range = in_range(t, t_err, ray);
    if range == Some(false) {
        return None;
    }
    let sure = range == Some(true) && su.iter().all(|s| s.is_some());
    Some(Candidate {
        prim,
        t,
        t_err,
        class: if sure { Class::Hit } else { Class::Ambiguous },
    })
}

/// Every candidate of `ray` over the triangles `i` with `keep(i)`, nearest first (NaN-t
/// candidates last).
pub fn brute_force(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    keep: impl Fn(usize) -> bool,
    ray: &Ray1,
    test: TriTest,
) -> Vec<Candidate> {
    if !super::live(ray) {
        return Vec::new();
    }
    let mut out: Vec<Candidate> = triangles
        .iter()
        .enumerate()
        .filter(|(i, _)| keep(*i))
        .filter_map(|(i, t)| {
            let v = t.map(|j| positions[j as usize]);
            classify(ray, v, i as u32, test)
        })
        .collect();
    out.sort_by(|a, b| a.t.total_cmp(&b.t));
    out
}

/// How a traversal result compares with the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Same primitive as the reference's unambiguous nearest hit (or both miss), t in bound.
    Exact,
    /// The reference's nearest is ambiguous or tied (another candidate within error of it);
    /// the result is one of the admissible answers.
    Tie,
    /// The result is not admissible.
    Wrong,
}

/// Judge a closest-hit result (`prim` = `u32::MAX` for a miss) against the candidates.
///
/// Admissible: a miss when no candidate is a sure hit; a hit on a candidate whose t is within
/// its bound of the reported t and which can be the nearest (its lower bound does not exceed
/// the smallest upper bound over sure hits).
pub fn judge(cands: &[Candidate], prim: u32, t: f32) -> Verdict {
    let sure_min_hi = cands
        .iter()
        .filter(|c| c.class == Class::Hit)
        .map(|c| c.t + c.t_err)
        .fold(f64::INFINITY, f64::min);
    let admissible = if prim == u32::MAX {
        sure_min_hi == f64::INFINITY
    } else {
        cands.iter().any(|c| {
            c.prim == prim
                && (c.t_err.is_infinite() || (t as f64 - c.t).abs() <= c.t_err)
                && (c.t.is_nan() || c.t - c.t_err <= sure_min_hi)
        })
    };
    if !admissible {
        return Verdict::Wrong;
    }
    // Unambiguous case: no candidates at all, or the nearest is sure and separated.
    let clear = match cands.first() {
        None => true,
        Some(c0) => {
            c0.class == Class::Hit
                && cands[1..]
                    .iter()
                    .all(|c| !c.t.is_nan() && c.t - c.t_err > c0.t + c0.t_err)
        }
    };
    if !clear {
        return Verdict::Tie;
    }
    match cands.first() {
        None if prim == u32::MAX => Verdict::Exact,
        Some(c0) if c0.prim == prim => Verdict::Exact,
        _ => Verdict::Wrong,
    }
}

/// Judge an any-hit result: occluded must be true when some candidate is a sure hit, false
/// when there are no candidates; anything goes when only ambiguous candidates exist.
pub fn judge_any(cands: &[Candidate], occluded: bool) -> Verdict {
    let sure = cands.iter().any(|c| c.class == Class::Hit);
    match (sure, cands.is_empty(), occluded) {
        (true, _, true) | (false, true, false) => Verdict::Exact,
        (false, false, _) => Verdict::Tie,
        _ => Verdict::Wrong,
    }
}
