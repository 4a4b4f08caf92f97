//! Case 2, self-intersection: secondary rays leaving hit points, two origin methods side by side.
//!
//! (a) the renderer's current one (`luch::kernels::offset::offset_ray_origin`, Wächter &
//!     Binder, Ray Tracing Gems ch. 6: 256·n ulps per coordinate, or n/65536 absolute where
//!     |p| < 1/32) from p = o + t·d in f32 (`d.mul_add(t, o)`, as shade.rs);
//! (b) the error-bound offset (`luch::kernels::offset`, pbrt-v4 §6.8): p from the hit's
//!     barycentrics with its error box (`triangle_point_with_error`; for the sphere, p = o + t d
//!     reprojected, `sphere_point_with_error`), moved out of the box along n (`offset_origin`).
//!
//! Cases (every secondary kind: reflection, cosine-lobe diffuse, shadow segments t ∈ (0, 1),
//! transmission, and grazing rays leaving at cos 1e-5 … 1e-2 on either side):
//! * single triangles of size 1e-4 … 1e5 at up to 1e6 from the origin, random orientation or
//!   axis-aligned in a plane x_k = 0 or x_k = an f32 constant (a quarter of them), seen from
//!   1 … 10 sizes away: a false self-hit is any hit of the same triangle (both kernels);
//! * closed convex meshes (icosphere 320 tris, cube 12 tris), size 1e-3 … 1e4 at up to 1e6,
//!   primary rays aimed anywhere, a third within 1e-7 … 1e-2 (barycentric) of an edge: a false
//!   hit is, for a ray leaving outward, any hit of the mesh (the exact ray from outside a convex
//!   body, moving away from its own face's plane, hits nothing), and for a ray going inward, a
//!   closest hit on a face it *enters* (m_f·w < 0: the origin was outside that face's plane, the
//!   own face or a neighbour) — a closest hit on a face it exits is legitimate at any t;
//! * spheres of radius 1e-3 … 1e4 at up to 1e6 (the f32 kernel's t, p = o + t d, reprojected):
//!   judged by the f64 sphere of `reference::quadric` — an outgoing ray must start strictly
//!   outside and hit nothing; a transmitted one must start strictly inside.
//!
//! Legitimate near hits (single triangles, non-grazing rays cos ≥ 0.05): a parallel triangle at
//! height δ above the exact hit point must be hit. For (b), δ_b = 2·d + 4·ulp(max|p_i|), d =
//! (|n| + 2^-20)·err the offset's length: the origin lies at most d (the box) + d (the move) +
//! ~2 ulps (the final steps, Σ|n_i| ≤ √3 of them) above the true plane, and the near triangle's
//! own rounded vertices shift its plane by ≤ ½ ulp. For (a), δ_a = 2Δ, Δ = 2^-14·max|p_i| +
//! 2^-16 (its stated bound).

use crate::common::*;
use luch::kernels::lanes::{Ray1, V3};
use luch::kernels::offset::{
    offset_origin, offset_ray_origin, ray_point_error, sphere_point_with_error,
    triangle_point_with_error,
};
use luch::kernels::quadric::sphere_scalar;
use luch::kernels::reference::offset::triangle_point_ref;
use luch::kernels::reference::quadric::sphere_quantities;
use luch::kernels::simd::{lane, Vf};
use luch::kernels::triangle::mt_scalar;
use luch::kernels::watertight::wt_scalar;

const ETA: f64 = 1.0 / 1_048_576.0;

fn l0(v: &V3) -> [f32; 3] {
    [lane(v.x, 0), lane(v.y, 0), lane(v.z, 0)]
}

/// (a): Wächter–Binder from p, n already on the leaving side.
fn origin_a(p: [f32; 3], n_side: [f32; 3]) -> [f32; 3] {
    l0(&offset_ray_origin(V3::splat(p), V3::splat(n_side)))
}

/// (b) for a triangle: point and box from the barycentrics, then the offset (n unoriented).
fn origin_b(v: &[[f32; 3]; 3], b1: f32, b2: f32, n: [f32; 3], w: [f32; 3]) -> ([f32; 3], f64) {
    let (p, err) = triangle_point_with_error(
        &V3::splat(v[0]),
        &V3::splat(v[1]),
        &V3::splat(v[2]),
        Vf::splat(b1),
        Vf::splat(b2),
    );
    let (p, err) = (l0(&p), l0(&err));
    let o = l0(&offset_origin(
        &V3::splat(p),
        &V3::splat(err),
        &V3::splat(n),
        &V3::splat(w),
    ));
    let d = (0..3)
        .map(|k| (n[k].abs() as f64 + ETA) * err[k] as f64)
        .sum();
    (o, d)
}

fn ulp(x: f32) -> f64 {
    let a = x.abs();
    (f32::from_bits(a.to_bits() + 1) - a) as f64
}

/// Per case and method: rays, false self-hits (watertight, MT), near-surface rays and misses.
#[derive(Default, Clone, Copy)]
struct Tally {
    rays: usize,
    self_wt: usize,
    self_mt: usize,
    near: usize,
    near_miss: usize,
}

fn row(case: &str, method: &str, t: &Tally, bound: &str) {
    println!(
        "case 2 | {case} | {method} | {} | {} (MT {}) | {} of {} | {bound}",
        t.rays, t.self_wt, t.self_mt, t.near_miss, t.near
    );
}

/// A secondary direction of kind k (0 reflect, 1 diffuse, 2 shadow segment, 3 transmit,
/// 4 grazing out, 5 grazing in) about the unit normal n of the side the primary ray came
/// from; returns (direction in f32, +1 leaving on n's side / -1 below, tmax).
fn direction(g: &mut SplitMix, k: usize, d: [f64; 3], n: [f64; 3], s: f64) -> ([f32; 3], f64, f32) {
    for _ in 0..1000 {
        let (dir, up, tmax) = match k {
            0 => (sub(d, n.map(|x| 2.0 * dot(d, n) * x)), 1.0, f32::INFINITY),
            1 => (norm(add(g.unit(), n, 1.0 + 1e-3)), 1.0, f32::INFINITY),
            2 => {
                let dir = norm(add(g.unit(), n, 1.0 + 1e-3));
                (dir.map(|x| x * s * g.log(-1.0, 1.0)), 1.0, 1.0)
            }
            3 => (norm(add(g.unit(), n, -1.0 - 1e-3)), -1.0, f32::INFINITY),
            _ => {
                let up = if k == 4 { 1.0 } else { -1.0 };
                let t = norm(cross(n, g.unit()));
                (norm(add(t, n, up * g.log(-5.0, -2.0))), up, f32::INFINITY)
            }
        };
        let dir32 = if k == 2 {
            f32v(dir)
        } else {
            normalize32(f32v(dir))
        };
        // The rounded direction must still leave on the intended side (exactly, in f64).
        if dot(f64v(dir32), n) * up > 0.0 && dir32.iter().all(|x| x.is_finite()) {
            return (dir32, up, tmax);
        }
    }
    panic!("no direction of kind {k} about {n:?}");
}

fn wt_hit(o: [f32; 3], d: [f32; 3], tmax: f32, v: &[[f32; 3]; 3]) -> Option<(f32, f32, f32)> {
    let r = Ray1 {
        o,
        d,
        tmin: 0.0,
        tmax,
    };
    wt_scalar(&r, v[0], v[1], v[2])
}

fn mt_hit(o: [f32; 3], d: [f32; 3], tmax: f32, v: &[[f32; 3]; 3]) -> Option<f32> {
    let r = Ray1 {
        o,
        d,
        tmin: 0.0,
        tmax,
    };
    mt_scalar(&r, v[0], sub32(v[1], v[0]), sub32(v[2], v[0])).map(|h| h.0)
}

/// Where a ray met a triangle: the exact point `pe`, the unit normal `n` on the side the next
/// ray leaves to, the unit in-plane `t1`, `t2` and the triangle's size `s`.
struct HitFrame {
    pe: [f64; 3],
    n: [f64; 3],
    t1: [f64; 3],
    t2: [f64; 3],
    s: f64,
}

impl HitFrame {
    /// The triangle parallel to the hit one at height h above `pe` (half-size about s + 40 h),
    /// rounded to f32.
    fn near_tri(&self, h: f64) -> [[f32; 3]; 3] {
        let base = add(self.pe, self.n, h);
        let big = self.s + 40.0 * h;
        [
            f32v(add(add(base, self.t1, -big), self.t2, -big)),
            f32v(add(base, self.t1, 2.0 * big)),
            f32v(add(add(base, self.t1, -big), self.t2, 2.0 * big)),
        ]
    }
}

/// Does a ray from `o` hit the parallel triangle at height h (watertight test)?
fn near_hit(o: [f32; 3], d: [f32; 3], f: &HitFrame, h: f64) -> bool {
    wt_hit(o, d, f32::INFINITY, &f.near_tri(h)).is_some()
}

/// The same with Möller-Trumbore.
fn near_hit_mt(o: [f32; 3], d: [f32; 3], f: &HitFrame, h: f64) -> bool {
    mt_hit(o, d, f32::INFINITY, &f.near_tri(h)).is_some()
}

#[test]
fn case2_secondary_rays_do_not_self_intersect() {
    let mut g = SplitMix(0x5eed_0002);
    let (mut ta, mut tb) = (Tally::default(), Tally::default());
    let mut diag = [[0usize; 6]; 2];
    let mut diag_near_mt = 0usize;
    let (mut tb_tight, mut ratio_sum, mut ratio_max, mut ratio_n) = (0usize, 0f64, 0f64, 0usize);
    for _ in 0..32_000 {
        let s = g.log(-4.0, 5.0);
        let dist = if g.chance(0.2) { 0.0 } else { g.log(-3.0, 6.0) };
        let mut c = add([0.0; 3], g.unit(), dist);
        let axis = g.chance(0.25).then(|| g.below(3));
        let (nrm, t1) = if let Some(k) = axis {
            // Axis-aligned in x_k = 0 or an f32 constant: exact coordinate, exact normal.
            c[k] = if g.chance(0.5) {
                0.0
            } else {
                c[k] as f32 as f64
            };
            let mut n = [0.0; 3];
            n[k] = 1.0;
            let mut t = g.unit();
            t[k] = 0.0;
            (n, norm(t))
        } else {
            let nrm = g.unit();
            (nrm, norm(cross(nrm, g.unit())))
        };
        let t2 = cross(nrm, t1);
        let v = [
            f32v(add(add(c, t1, -s), t2, -s)),
            f32v(add(c, t1, 1.5 * s)),
            f32v(add(add(c, t1, -s), t2, 1.2 * s)),
        ];
        let gn = norm(cross(
            sub(f64v(v[1]), f64v(v[0])),
            sub(f64v(v[2]), f64v(v[0])),
        ));
        if !gn.iter().all(|x| x.is_finite()) {
            continue; // collapsed by rounding
        }
        // In-plane directions of the rounded triangle (not the designed t1, t2: a small
        // triangle far from the origin is turned by its vertices' rounding), so that the near
        // surface below is parallel to the plane the ray actually left.
        let q1 = norm(sub(f64v(v[1]), f64v(v[0])));
        let q2 = cross(gn, q1);
        let aim = add(
            add(c, t1, 0.3 * s * g.range(-1.0, 1.0)),
            t2,
            0.3 * s * g.range(-1.0, 1.0),
        );
        let side = if g.chance(0.5) { 1.0 } else { -1.0 };
        let from = add(
            aim,
            norm(add(g.unit(), gn, 1.5 * side)),
            s * g.range(1.0, 10.0),
        );
        let o = f32v(from);
        let d = normalize32(sub32(f32v(aim), o));
        let Some((t, b1, b2)) = wt_hit(o, d, f32::INFINITY, &v) else {
            continue;
        };
        let p_td = l0(&V3::splat(d).mul_add(Vf::splat(t), V3::splat(o)));
        let pe = triangle_point_ref(v[0], v[1], v[2], b1, b2);
        let n = if dot(gn, f64v(d)) < 0.0 {
            gn
        } else {
            gn.map(|x| -x)
        };
        let n32 = f32v(gn);
        let pm = p_td.iter().fold(0f32, |a, x| a.max(x.abs()));
        let delta_a = 2f64.powi(-14) * pm as f64 + 2f64.powi(-16);
        // Each kind of outgoing ray, with its count of (b) rays hitting their own triangle.
        for (kind, self_hits) in diag[axis.is_some() as usize].iter_mut().enumerate() {
            let (dir, up, tmax) = direction(&mut g, kind, f64v(d), n, s);
            let oa = origin_a(p_td, f32v(n.map(|x| x * up)));
            let (ob, db) = origin_b(&v, b1, b2, n32, dir);
            if wt_hit(ob, dir, tmax, &v).is_some() {
                *self_hits += 1;
            }
            for (tal, orig) in [(&mut ta, oa), (&mut tb, ob)] {
                tal.rays += 1;
                tal.self_wt += wt_hit(orig, dir, tmax, &v).is_some() as usize;
                tal.self_mt += mt_hit(orig, dir, tmax, &v).is_some() as usize;
            }
            ratio_sum += db / delta_a;
            ratio_max = ratio_max.max(db / delta_a);
            ratio_n += 1;
            if kind < 2 || kind == 3 {
                if dot(f64v(dir), n) * up < 0.05 {
                    continue;
                }
                let frame = HitFrame {
                    pe,
                    n: n.map(|x| x * up),
                    t1: q1,
                    t2: q2,
                    s,
                };
                let pmb = pe.iter().fold(0f64, |a, x| a.max(x.abs())) as f32;
                // The near triangle's vertices reach |pe| + 3(s + 40 h): their rounding counts too.
                let hb = 2.0 * db + 4.0 * ulp(pmb + (3.0 * (s + 80.0 * db)) as f32);
                let hs = [(2.0 * delta_a, oa, &mut ta), (hb, ob, &mut tb)];
                for (h, orig, tal) in hs {
                    tal.near += 1;
                    tal.near_miss += !near_hit(orig, dir, &frame, h) as usize;
                }
                // How tight: (b) at the offset's length alone (not asserted).
                tb_tight += !near_hit(ob, dir, &frame, db) as usize;
                diag_near_mt += !near_hit_mt(ob, dir, &frame, hb) as usize;
            }
        }
    }
    row(
        "triangles 1e-4..1e5 at <=1e6",
        "(a) Wächter–Binder",
        &ta,
        "2Δ, Δ = 2^-14 max|p| + 2^-16",
    );
    row(
        "triangles 1e-4..1e5 at <=1e6",
        "(b) error bound",
        &tb,
        "2d + 4 ulp(max|p|), d = (|n|+2^-20)·err",
    );
    println!(
        "case 2 | triangles | (b) offset length d / Δ: mean {:.4}, max {ratio_max:.3}; (b) \
         surface at d alone missed {tb_tight} of {}",
        ratio_sum / ratio_n as f64,
        tb.near
    );
    println!(
        "case 2 | triangles | (b) watertight self-hits by [random orientation, axis-aligned] × \
         kind [reflect, diffuse, shadow, transmit, graze out, graze in]: {diag:?}; (b) near \
         surfaces missed by MT {diag_near_mt}"
    );
    assert!(tb.rays >= 150_000, "{}", tb.rays);
    // (b)'s origin is past the error box (MT, whose t is the plane distance, never re-hits).
    assert_eq!(tb.self_mt, 0, "(b) must never self-hit (MT)");
    // The watertight kernel's conservative t test (t > Δt, watertight.rs `t_error_bound`) makes
    // it as safe as MT here: before it, 6,907 (b) rays re-hit axis-aligned triangles, whose
    // spawn points are exact (err ~ 0 along n) while the sheared t erred by ~u·size/cos.
    assert_eq!(
        tb.self_wt, 0,
        "(b) must never self-hit (watertight): {diag:?}"
    );
    assert!(tb.near >= 50_000);
    // Near surfaces: a surface 2d + 4 ulp in front of the exact hit point is always hit.
    assert_eq!(tb.near_miss, 0, "(b) missed near surfaces");
    // (a) is the known failure (docs/robustness.md): it does self-hit here.
    assert!(ta.self_wt > 0);
}

/// Outward unit normals of a closed convex mesh's faces (f64, from the f32 vertices).
fn face_normals(m: &Mesh) -> Vec<[f64; 3]> {
    m.tri
        .iter()
        .map(|t| {
            let v = t.map(|i| f64v(m.v[i]));
            let n = norm(cross(sub(v[1], v[0]), sub(v[2], v[0])));
            let cen = [0, 1, 2].map(|k| (v[0][k] + v[1][k] + v[2][k]) / 3.0);
            if dot(n, sub(cen, m.inside)) < 0.0 {
                n.map(|x| -x)
            } else {
                n
            }
        })
        .collect()
}

/// Closest hit of a ray over the whole mesh: (t, triangle) for each kernel.
fn mesh_closest(m: &Mesh, o: [f32; 3], d: [f32; 3], tmax: f32) -> [Option<(f32, usize)>; 2] {
    let mut best: [Option<(f32, usize)>; 2] = [None, None];
    for (i, t) in m.tri.iter().enumerate() {
        let v = t.map(|k| m.v[k]);
        let hits = [wt_hit(o, d, tmax, &v).map(|h| h.0), mt_hit(o, d, tmax, &v)];
        for (b, h) in best.iter_mut().zip(hits) {
            if let Some(th) = h {
                if b.is_none_or(|x| th < x.0) {
                    *b = Some((th, i));
                }
            }
        }
    }
    best
}

#[test]
fn case2_closed_meshes_no_self_or_neighbour_hits() {
    let mut g = SplitMix(0x5eed_0012);
    let mut mdiag = [[0usize; 6]; 2];
    let (mut ta, mut tb) = (Tally::default(), Tally::default());
    for it in 0..5_000 {
        let size = g.log(-3.0, 4.0);
        let dist = if g.chance(0.2) { 0.0 } else { g.log(-3.0, 6.0) };
        let c = add([0.0; 3], g.unit(), dist);
        let m = if it % 2 == 0 {
            icosphere(2, size, c)
        } else {
            cube(size, c)
        };
        let fnrm = face_normals(&m);
        if fnrm.iter().any(|n| !n.iter().all(|x| x.is_finite())) {
            continue; // collapsed by rounding (tiny mesh far away)
        }
        for _ in 0..4 {
            // Aim at a random face point; a third within 1e-7..1e-2 of an edge.
            let f = g.below(m.tri.len());
            let tv = m.tri[f].map(|i| f64v(m.v[i]));
            let (mut b1, mut b2) = (g.f(), g.f());
            if b1 + b2 > 1.0 {
                (b1, b2) = (1.0 - b1, 1.0 - b2);
            }
            if g.chance(0.33) {
                let e = g.log(-7.0, -2.0);
                match g.below(3) {
                    0 => b1 = e,
                    1 => b2 = e,
                    _ => b1 = 1.0 - b2 - e,
                }
            }
            let aim = [0, 1, 2]
                .map(|k| tv[0][k] + b1 * (tv[1][k] - tv[0][k]) + b2 * (tv[2][k] - tv[0][k]));
            let o = f32v(add(
                aim,
                norm(add(g.unit(), fnrm[f], 1.5)),
                size * g.range(1.0, 10.0),
            ));
            let d = normalize32(sub32(f32v(aim), o));
            let [Some((t, hf)), _] = mesh_closest(&m, o, d, f32::INFINITY) else {
                continue;
            };
            let v = m.tri[hf].map(|i| m.v[i]);
            let (_, b1, b2) = wt_hit(o, d, f32::INFINITY, &v).unwrap();
            let p_td = l0(&V3::splat(d).mul_add(Vf::splat(t), V3::splat(o)));
            let n = fnrm[hf];
            if dot(n, f64v(d)) >= 0.0 {
                continue; // hit from inside: cannot happen for an outside origin, skip
            }
            for kind in [0, 1, 3, 4, 5] {
                let (dir, up, tmax) = direction(&mut g, kind, f64v(d), n, size);
                let oa = origin_a(p_td, f32v(n.map(|x| x * up)));
                let (ob, _) = origin_b(&v, b1, b2, f32v(n), dir);
                for (tal, orig) in [(&mut ta, oa), (&mut tb, ob)] {
                    tal.rays += 1;
                    let h = mesh_closest(&m, orig, dir, tmax);
                    let bad = |h: Option<(f32, usize)>| match h {
                        None => false,
                        Some(_) if up > 0.0 => true,
                        Some((_, j)) => dot(fnrm[j], f64v(dir)) < 0.0,
                    };
                    tal.self_wt += bad(h[0]) as usize;
                    tal.self_mt += bad(h[1]) as usize;
                    if orig == ob && bad(h[0]) {
                        let j = h[0].unwrap().1;
                        mdiag[(j != hf) as usize][kind] += 1;
                    }
                }
            }
        }
    }
    println!(
        "case 2 | closed meshes | (b) watertight false hits by [own face, neighbour] × kind \
         [reflect, diffuse, -, transmit, graze out, graze in]: {mdiag:?}"
    );
    let case = "closed meshes (icosphere 320, cube 12) 1e-3..1e4 at <=1e6";
    row(case, "(a) Wächter–Binder", &ta, "any t (convex)");
    row(case, "(b) error bound", &tb, "any t (convex)");
    assert!(tb.rays >= 80_000, "{}", tb.rays);
    // Outgoing rays never hit a neighbour; own-face hits are the watertight t issue (cube faces
    // are axis-aligned); inward rays near an edge can start outside the neighbour's plane (the
    // box is pushed along n only, not away from the edge): reported, not yet zero.
    for k in [0, 1, 4] {
        assert_eq!(mdiag[1][k], 0, "(b) outgoing ray hit a neighbour");
    }
    assert!(tb.self_mt <= ta.self_mt);
}

#[test]
fn case2_spheres_no_self_hits() {
    let mut g = SplitMix(0x5eed_0022);
    // Outgoing (reflect, diffuse, shadow, grazing out) and transmitted (transmit, grazing in).
    let (mut out_a, mut out_b, mut in_a, mut in_b) = (0usize, 0usize, 0usize, 0usize);
    let (mut n_out, mut n_in, mut unresolved, mut worst_err_r) = (0usize, 0usize, 0usize, 0f64);
    for _ in 0..30_000 {
        let r = g.log(-3.0, 4.0) as f32;
        let dist = if g.chance(0.2) { 0.0 } else { g.log(-3.0, 6.0) };
        let c = f32v(add([0.0; 3], g.unit(), dist));
        let rr = r as f64;
        // Aim at a point of the visible disk, from 1..10 radii away.
        let from_dir = g.unit();
        let o = f32v(add(f64v(c), from_dir, rr * g.range(2.0, 11.0)));
        let t1 = norm(cross(from_dir, g.unit()));
        let t2 = cross(from_dir, t1);
        let (a, b) = (g.range(-0.95, 0.95), g.range(-0.95, 0.95));
        let aim = add(add(f64v(c), t1, a * 0.7 * rr), t2, b * 0.7 * rr);
        let d = normalize32(sub32(f32v(aim), o));
        let pr = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        let Some(t) = sphere_scalar(&pr, c, r) else {
            continue;
        };
        let pv = V3::splat(d).mul_add(Vf::splat(t), V3::splat(o));
        let p_td = l0(&pv);
        let _ = ray_point_error(&V3::splat(o), &V3::splat(d), Vf::splat(t));
        let (pp, err) = sphere_point_with_error(&pv, &V3::splat(c), Vf::splat(r));
        let (pp, err) = (l0(&pp), l0(&err));
        let q = sub(f64v(pp), f64v(c));
        if !(len(q) > 0.0 && len(q).is_finite()) {
            unresolved += 1;
            continue;
        }
        let n = norm(q);
        if dot(n, f64v(d)) >= 0.0 {
            continue; // the far side (the near root was not taken): not a front hit
        }
        let n32 = f32v(n);
        // The error box against the radius: beyond ~2^-10 r the sphere is below f32's grid
        // there (the normal at the box's far corner differs from n by > η).
        let err_r = len(f64v(err)) / rr;
        worst_err_r = worst_err_r.max(err_r);
        for kind in 0..6 {
            let (dir, up, tmax) = direction(&mut g, kind, f64v(d), n, rr);
            let oa = origin_a(p_td, f32v(n.map(|x| x * up)));
            let ob = l0(&offset_origin(
                &V3::splat(pp),
                &V3::splat(err),
                &V3::splat(n32),
                &V3::splat(dir),
            ));
            let judge = |orig: [f32; 3]| {
                let sq = sphere_quantities(orig, dir, c, r);
                if up > 0.0 {
                    // Strictly outside, and no hit in (0, tmax).
                    let hit = sq.roots.is_some_and(|(t0, t1)| {
                        (t0 > 0.0 && t0 < tmax as f64) || (t1 > 0.0 && t1 < tmax as f64)
                    });
                    sq.c <= 0.0 || hit
                } else {
                    sq.c >= 0.0
                }
            };
            if err_r > 1.0 / 1024.0 {
                continue;
            }
            let (ba, bb) = (judge(oa) as usize, judge(ob) as usize);
            if up > 0.0 {
                n_out += 1;
                out_a += ba;
                out_b += bb;
            } else {
                n_in += 1;
                in_a += ba;
                in_b += bb;
            }
        }
    }
    let case = "spheres r 1e-3..1e4 at <=1e6";
    println!("case 2 | {case}, outgoing | (a) Wächter–Binder | {n_out} | {out_a} | - | -");
    println!("case 2 | {case}, outgoing | (b) error bound | {n_out} | {out_b} | - | -");
    println!("case 2 | {case}, transmitted | (a) Wächter–Binder | {n_in} | {in_a} | - | -");
    println!("case 2 | {case}, transmitted | (b) error bound | {n_in} | {in_b} | - | -");
    println!("case 2 | spheres: {unresolved} hit points collapsed onto the centre; worst |err|/r {worst_err_r:e}");
    assert!(n_out >= 60_000 && n_in >= 30_000, "{n_out} {n_in}");
    assert_eq!((out_b, in_b), (0, 0));
}
