//! Case 9 (image part): a whole scene translated by T = (1e5, -1e5, 1e5) renders the same
//! primary-hit images (depth and primitive id, `luch::integrator::aov`) as the untranslated
//! scene, through the renderer's own camera stage and the tracer `accel::tracer::make_tracer` builds, within a
//! tolerance derived below. The translation is applied to the scene description
//! (`SceneDesc::translated`) before the world is built, so mesh vertices, shape origins and the
//! camera are rounded to f32 at the translated position, as in a user's translated scene.
//!
//! What differs between the two scenes (all measured relative to the ray origin, the eye):
//! - ε_g: every rounded geometry coordinate x moves by ≤ ½ulp(x + T) + ½ulp(x) (mesh vertices
//!   are f32 already, so only the first term; an analytic shape moves rigidly by its rounded
//!   origin, its f32 linear map has the same bits in both scenes). At 65536 ≤ |x + T| < 131072
//!   ½ulp = 2^-8, so ε_g ≈ √3·2^-8 per point.
//! - δo: the eye's rounding, fl(e + T) − T − fl(e), known exactly (the camera ray starts at
//!   the f32 eye). ε = ε_g + |δo| bounds how far any point of the translated geometry is from
//!   its untranslated twin, seen from the eye.
//! - α: the ray directions. The camera frame is built from fl(look_at) − fl(eye), which moves
//!   by δv = δa − δo; by the Dunkl–Williams inequality (|x/|x| − y/|y|| ≤ 2|x − y|/(|x| + |y|)
//!   in an inner-product space) forward moves by φ_f ≤ 2|δv|/(|v| + |v'|), left = up × f
//!   normalised by φ_l ≤ 2|up|φ_f/(2|up × f| − |up|φ_f), true up = f × left by φ_u ≤ φ_f + φ_l;
//!   each is rounded to f32 (≤ u per vector per scene). The unnormalised pixel direction
//!   f + x·right + y·up (x, y the same bits in both scenes, |x| ≤ X = aspect·tan, |y| ≤ Y = tan)
//!   then moves by D ≤ φ_f + Xφ_l + Yφ_u + 2u(1 + X + Y) + 2γ2(1 + X + Y) (two fused roundings
//!   per component in each scene) and its norm is ≥ m = 1 − 3γ3(1 + X + Y); normalising gives
//!   α = 2D/(2m − D) + 2γ8. The test checks that every measured |d' − d| ≤ α and o' − T − o = δo.
//!
//! Depth bound for a hit at distance t on the same primitive part with unit normal n,
//! c = |n·d|, b = ε + t·α: the translated surface lies within ε of the untranslated one, and the
//! point o + t'·d of the old ray is within t'·α of the new hit, so its distance from the old
//! surface's tangent plane at the old hit p is |Δt|·c ≤ b + |Δt|·α + κ·ℓ²/2, where the last term
//! bounds how far a surface of curvature ≤ κ leaves its tangent plane at distance
//! ℓ ≤ b + (1 + α)|Δt| from p (a convex surface whose curvature is ≤ κ contains the tangent ball
//! of radius 1/κ — Blaschke's rolling theorem — and a point outside that ball at distance ℓ from
//! p is at most ℓ²κ/2 below the tangent plane). Planar parts (triangles, box faces, disks,
//! polygons, planes, caps) have κ = 0: |Δt| ≤ b/(c − α). Curved parts: |Δt| ≤ the smallest
//! positive root x₁ of κ(b + (1 + α)x)²/2 − (c − α)x + b (Δt grows continuously from 0 with
//! the translation, so it cannot jump the infeasible gap past x₁). κ in world space is the
//! canonical shape's curvature times σmax/σmin² of the shape's linear map (the tangent ball
//! maps to an ellipsoid whose own rolling ball has that radius): unit sphere 1, a cone side
//! at height z √(1 + (r1 − r0)²)/r(z) (the radius of the ball centred on the axis and tangent
//! there). When no such root exists (c ≤ α, or grazing a curved part) the pixel is in the
//! grazing band. Each kernel adds its own error, ≤ γ64·(t + D)·κ(A)/(c − α) per scene with D the
//! size of the coordinates it works in (Σ|v − o| for a triangle, |o − c| + |p − c| for a
//! shape at origin c): ~1e-5 here, small beside ε ≈ 0.0135.
//!
//! A different part (or hit against miss) is allowed only where (a) the untranslated hit's
//! distance to its part's boundary (a triangle's edges, a face's or disk's or polygon's rim, a
//! cone side's rims; lower bounds from local coordinates × σmin) is ≤ ℓ_max = b + (1 + α)·tol,
//! the farthest the new ray can cross that surface from p, or the same holds for the translated
//! hit in the translated scene (an occluder's silhouette), or either is grazing; or (b) both hit
//! and |t − t'| ≤ tol + tol' (the two surfaces meet within the tolerance along this ray: a
//! contact line such as a ball resting on the floor; if neither hit is near a boundary, each
//! ray also crosses the other's surface within its tolerance, so the order can only flip then).

use crate::common::{gamma, U};
use luch::accel::analytic::{AnalyticKind, AnalyticSet};
use luch::accel::tracer::analytic_set;
use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::aov::{primary_hits, PrimaryHits};
use luch::integrator::RenderSettings;
use luch::kernels::shape_quadric::{PART_BOTTOM, PART_SIDE, PART_TOP};
use luch::scene::desc::{Geometry, SceneDesc};
use luch::scene::format::toml::load_scene_file;
use luch::scene::CompiledScene;

const T: [f64; 3] = [1e5, -1e5, 1e5];
const NO_HIT: u32 = u32::MAX;

fn v64(a: [f32; 3]) -> [f64; 3] {
    a.map(f64::from)
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn len(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// An upper bound on |fl32(x) − x|: half the f32 spacing at fl32(x) (≥ that at x).
fn half_ulp(x: f64) -> f64 {
    let f = (x as f32).abs();
    if f == 0.0 {
        return f64::from(f32::from_bits(1));
    }
    let e = ((f.to_bits() >> 23) & 0xff) as i32 - 127;
    2f64.powi(e - 24)
}

/// fl32(x + t) − t − fl32(x), exactly (the subtractions of nearby doubles are exact).
fn moved_rounding(x: f64, t: f64) -> f64 {
    ((x + t) as f32 as f64 - t) - (x as f32 as f64)
}

/// Largest and smallest singular values of a 3×3 matrix, from the eigenvalues of AᵀA in
/// closed form (O. K. Smith, "Eigenvalues of a symmetric 3×3 matrix", CACM 4(4), 1961),
/// widened by 1e-9 relative for the f64 rounding of this computation.
fn singular_range(a: &[[f64; 3]; 3]) -> (f64, f64) {
    let m: [[f64; 3]; 3] =
        std::array::from_fn(|i| std::array::from_fn(|j| (0..3).map(|k| a[k][i] * a[k][j]).sum()));
    let p1 = m[0][1].powi(2) + m[0][2].powi(2) + m[1][2].powi(2);
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    let p2 = (0..3).map(|i| (m[i][i] - q).powi(2)).sum::<f64>() + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let (hi, lo) = if p == 0.0 {
        (q, q)
    } else {
        let b: [[f64; 3]; 3] = std::array::from_fn(|i| {
            std::array::from_fn(|j| (m[i][j] - if i == j { q } else { 0.0 }) / p)
        });
        let det = b[0][0] * (b[1][1] * b[2][2] - b[1][2] * b[2][1])
            - b[0][1] * (b[1][0] * b[2][2] - b[1][2] * b[2][0])
            + b[0][2] * (b[1][0] * b[2][1] - b[1][1] * b[2][0]);
        let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
        let e1 = q + 2.0 * p * phi.cos();
        let e3 = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
        (e1, e3)
    };
    (hi.sqrt() * (1.0 + 1e-9), lo.max(0.0).sqrt() * (1.0 - 1e-9))
}

/// The a-priori bounds of the module comment for one scene and its translated twin.
#[derive(Clone, Copy, Debug)]
struct Bounds {
    /// |δo|: the eye's rounding difference (exact).
    eye: [f64; 3],
    /// ε = ε_g + |δo|.
    eps: f64,
    /// α: the direction bound.
    alpha: f64,
}

fn bounds(desc: &SceneDesc, film: &RenderSettings) -> Bounds {
    let c = &desc.camera;
    let eye: [f64; 3] = std::array::from_fn(|i| moved_rounding(c.eye[i], T[i]));
    let at: [f64; 3] = std::array::from_fn(|i| moved_rounding(c.look_at[i], T[i]));
    // ε_g: the largest per-component rounding of any geometry coordinate.
    let mut eg = [0f64; 3];
    for s in &desc.shapes {
        match &s.geometry {
            Geometry::Triangles { positions, .. } => {
                for v in positions {
                    eg = std::array::from_fn(|i| eg[i].max(half_ulp(f64::from(v[i]) + T[i])));
                }
            }
            _ => {
                let tr = s.to_world.translation;
                eg = std::array::from_fn(|i| eg[i].max(half_ulp(tr[i] + T[i]) + half_ulp(tr[i])));
            }
        }
    }
    let eps = len(eg) + len(eye);
    let v0 = sub(
        c.look_at.map(|x| x as f32 as f64),
        c.eye.map(|x| x as f32 as f64),
    );
    let dv = len(sub(at, eye));
    let lv = len(v0);
    let phi_f = 2.0 * dv / (2.0 * lv - dv);
    let up = len(c.up);
    let side = len(cross(c.up, v0)) / lv;
    let phi_l = 2.0 * up * phi_f / (2.0 * side - up * phi_f);
    let phi_u = phi_f + phi_l;
    let tan = (c.fov_y_deg.to_radians() * 0.5).tan();
    let aspect = f64::from(film.width) / f64::from(film.height);
    let (x, y) = (aspect * tan, tan);
    let s = 1.0 + x + y;
    let d = phi_f + x * phi_l + y * phi_u + 2.0 * U * s + 2.0 * gamma(2.0) * s;
    let m = 1.0 - 3.0 * gamma(3.0) * s;
    let alpha = 2.0 * d / (2.0 * m - d) + 2.0 * gamma(8.0);
    Bounds { eye, eps, alpha }
}

/// What one scene says about one pixel's hit.
#[derive(Clone, Copy, Debug)]
struct HitInfo {
    /// (primitive, part): the part is 0 for triangles.
    key: (u32, u32),
    t: f64,
    /// |Δt| bound; None = grazing (no bound from the first-order argument).
    tol: Option<f64>,
    /// The hit is within ℓ_max of its part's boundary (or grazing).
    near_boundary: bool,
    /// The primitive's kind, for the per-kind summary.
    kind: &'static str,
}

/// One world's view of its hits: the analytic set as the tracer built it.
struct Scene<'a> {
    world: &'a CompiledScene,
    set: AnalyticSet,
}

/// 2-D distance from (x, y) to the segment a–b.
fn seg_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let (px, py) = (p[0] - a[0], p[1] - a[1]);
    let l2 = ex * ex + ey * ey;
    let s = if l2 > 0.0 {
        ((px * ex + py * ey) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((px - s * ex).powi(2) + (py - s * ey).powi(2)).sqrt()
}

impl Scene<'_> {
    /// Pixel `px` of `h` (this scene's image).
    fn info(&self, b: &Bounds, h: &PrimaryHits, px: usize) -> Option<HitInfo> {
        let (o, d, t, prim, u, v) = (
            h.origin[px],
            h.dir[px],
            h.depth[px],
            h.prim[px],
            h.u[px],
            h.v[px],
        );
        if prim == NO_HIT {
            return None;
        }
        let w = self.world;
        let (o64, d64, t64) = (v64(o), v64(d), f64::from(t));
        let p: [f64; 3] = std::array::from_fn(|i| o64[i] + t64 * d64[i]);
        let nt = w.triangles.len() as u32;
        // Normal, curvature, the kernel's coordinate size D and condition number, the
        // boundary distance (world lower bound; +inf without a boundary), the part.
        let (normal, kappa, size, cond, boundary, part, kind) = if prim < nt {
            let k = prim as usize;
            let vs = w.triangles[k].map(|i| v64(w.positions[i as usize]));
            let e = [sub(vs[2], vs[1]), sub(vs[0], vs[2]), sub(vs[1], vs[0])];
            let n = cross(e[2], sub(vs[2], vs[0]));
            let area2 = len(n);
            let bary = [
                1.0 - f64::from(u) - f64::from(v),
                f64::from(u),
                f64::from(v),
            ];
            let edge = (0..3)
                .map(|j| bary[j].max(0.0) * area2 / len(e[j]))
                .fold(f64::INFINITY, f64::min);
            let size: f64 = vs.iter().map(|x| len(sub(*x, o64))).sum();
            (n.map(|x| x / area2), 0.0, size, 1.0, edge, 0, "triangle")
        } else {
            let k = prim - nt;
            let part = u as u32;
            let a = &w.analytic[k as usize].to_world.linear;
            let (smax, smin) = singular_range(a);
            let m = self.set.to_local(k);
            let origin = v64(m.origin);
            let rel = sub(p, origin);
            let pl: [f64; 3] = std::array::from_fn(|i| dot(v64(m.linear[i]), rel));
            let (nw, _) = self.set.surface1(k, o, d, t, part);
            let r_xy = (pl[0] * pl[0] + pl[1] * pl[1]).sqrt();
            let (kappa_local, boundary_local, kind) = match self.set.kind(k) {
                AnalyticKind::Sphere => (1.0, f64::INFINITY, "sphere/ellipsoid"),
                AnalyticKind::Plane => (0.0, f64::INFINITY, "plane"),
                AnalyticKind::Disk => (0.0, 1.0 - r_xy, "disk"),
                AnalyticKind::Box => {
                    let axis = (part / 2) as usize;
                    let rim = (0..3)
                        .filter(|&j| j != axis)
                        .map(|j| 1.0 - pl[j].abs())
                        .fold(f64::INFINITY, f64::min);
                    (0.0, rim, "box")
                }
                AnalyticKind::Cone { r0, r1, .. } => {
                    let (r0, r1) = (f64::from(r0), f64::from(r1));
                    match part {
                        PART_SIDE => {
                            let r = r0 + (r1 - r0) * pl[2].clamp(0.0, 1.0);
                            let kl = (1.0 + (r1 - r0).powi(2)).sqrt() / r;
                            (kl, pl[2].min(1.0 - pl[2]), "cone side")
                        }
                        PART_BOTTOM => (0.0, r0 - r_xy, "cone cap"),
                        PART_TOP => (0.0, r1 - r_xy, "cone cap"),
                        _ => panic!("cone part {part}"),
                    }
                }
                AnalyticKind::Polygon { .. } => {
                    let (xs, ys) = self.set.polygon(k);
                    let q = [pl[0], pl[1]];
                    let n = xs.len();
                    let rim = (0..n)
                        .map(|j| {
                            let a = [f64::from(xs[j]), f64::from(ys[j])];
                            let b = [f64::from(xs[(j + 1) % n]), f64::from(ys[(j + 1) % n])];
                            seg_dist(q, a, b)
                        })
                        .fold(f64::INFINITY, f64::min);
                    (0.0, rim, "polygon")
                }
                // The translation suite's scenes hold no SDF shapes.
                AnalyticKind::Sdf { .. } => panic!("no SDF shapes in the translation scenes"),
            };
            let size = len(sub(o64, origin)) + len(rel);
            (
                v64(nw),
                kappa_local * smax / (smin * smin),
                size,
                smax / smin,
                boundary_local.max(0.0) * smin,
                part,
                kind,
            )
        };
        let c = dot(normal, d64).abs();
        let bb = b.eps + t64 * b.alpha;
        let a = c - b.alpha;
        let geometric = if a <= 0.0 {
            None
        } else if kappa == 0.0 {
            Some(bb / a)
        } else {
            // Smallest positive root of A x² + B x + C with A = κ(1+α)²/2, B = κ(1+α)b − a,
            // C = b + κb²/2 (> 0), in the cancellation-free form 2C/(−B + √disc).
            let c1 = 1.0 + b.alpha;
            let qa = kappa * c1 * c1 / 2.0;
            let qb = kappa * c1 * bb - a;
            let qc = bb + kappa * bb * bb / 2.0;
            let disc = qb * qb - 4.0 * qa * qc;
            (qb < 0.0 && disc >= 0.0).then(|| 2.0 * qc / (-qb + disc.sqrt()))
        };
        let tol = geometric.map(|x| x + 2.0 * gamma(64.0) * (t64 + size) * cond / a);
        let near_boundary = match tol {
            None => true,
            Some(x) => boundary <= bb + (1.0 + b.alpha) * x,
        };
        Some(HitInfo {
            key: (prim, part),
            t: t64,
            tol,
            near_boundary,
            kind,
        })
    }
}

/// The counts of one comparison.
#[derive(Debug, Default)]
struct Tally {
    pixels: usize,
    both_miss: usize,
    same: usize,
    /// Same part, but grazing: no first-order bound (reported, not asserted).
    same_grazing: usize,
    max_dt: f64,
    max_ratio: f64,
    /// Different part or hit/miss, near a boundary (or grazing).
    diff_boundary: usize,
    /// Different part, both hits, within the contact allowance.
    diff_contact: usize,
    failures: Vec<String>,
    /// Per primitive kind: same-part pixels, max |Δt|, max |Δt|/t, max |Δt|/tol.
    by_kind: std::collections::BTreeMap<&'static str, (usize, f64, f64, f64)>,
    /// Same-part grazing pixels per kind.
    grazing: std::collections::BTreeMap<&'static str, usize>,
    /// Different part or hit/miss, per kind of the untranslated hit ("miss" if none).
    different: std::collections::BTreeMap<&'static str, usize>,
}

/// Compare `desc` with `moved` (its translation by T, or a deliberately wrong one).
fn compare(
    name: &str,
    (desc, film): (&SceneDesc, &RenderSettings),
    moved: &SceneDesc,
    kind: TracerKind,
) -> Tally {
    let b = bounds(desc, film);
    let w0 = CompiledScene::from_desc(desc).expect("scene builds");
    let w1 = CompiledScene::from_desc(moved).expect("translated scene builds");
    // Primitive ids name the same shapes only if both worlds kept the same triangles.
    assert_eq!(w0.prims(), w1.prims(), "{name}: primitive counts differ");
    assert_eq!(w0.dropped_triangles, w1.dropped_triangles, "{name}");
    let (tr0, k0) = make_tracer(&w0, kind).unwrap();
    let (tr1, k1) = make_tracer(&w1, kind).unwrap();
    assert_eq!(k0, k1);
    let h0 = primary_hits(&w0, tr0.as_ref(), film).unwrap();
    let h1 = primary_hits(&w1, tr1.as_ref(), film).unwrap();
    let s0 = Scene {
        world: &w0,
        set: analytic_set(&w0).unwrap(),
    };
    let s1 = Scene {
        world: &w1,
        set: analytic_set(&w1).unwrap(),
    };
    check_rays(name, &b, &h0, &h1);
    let mut tally = Tally::default();
    for p in 0..h0.depth.len() {
        tally.pixels += 1;
        for (t, which) in [(h0.depth[p], "untranslated"), (h1.depth[p], "translated")] {
            if t.is_nan() {
                tally
                    .failures
                    .push(format!("{name}: pixel {p}: NaN depth ({which})"));
            }
        }
        let i0 = s0.info(&b, &h0, p);
        let i1 = s1.info(&b, &h1, p);
        match (i0, i1) {
            (None, None) => tally.both_miss += 1,
            (Some(a), Some(c)) if a.key == c.key => {
                let dt = (a.t - c.t).abs();
                match a.tol.or(c.tol) {
                    Some(tol) => {
                        tally.same += 1;
                        tally.max_dt = tally.max_dt.max(dt);
                        tally.max_ratio = tally.max_ratio.max(dt / tol);
                        let e = tally.by_kind.entry(a.kind).or_default();
                        e.0 += 1;
                        e.1 = e.1.max(dt);
                        e.2 = e.2.max(dt / a.t);
                        e.3 = e.3.max(dt / tol);
                        if dt > tol {
                            tally.failures.push(format!(
                                "{name}: pixel {p} prim {:?}: t {} vs {} (|dt| {dt:.3e} > tol {tol:.3e})",
                                a.key, a.t, c.t
                            ));
                        }
                    }
                    None => {
                        tally.same_grazing += 1;
                        *tally.grazing.entry(a.kind).or_default() += 1;
                    }
                }
            }
            (a, c) => {
                *tally
                    .different
                    .entry(a.map_or("miss", |x| x.kind))
                    .or_default() += 1;
                let near = a.is_some_and(|x| x.near_boundary) || c.is_some_and(|x| x.near_boundary);
                let contact = match (a, c) {
                    (Some(a), Some(c)) => match (a.tol, c.tol) {
                        (Some(ta), Some(tc)) => (a.t - c.t).abs() <= ta + tc,
                        _ => false,
                    },
                    _ => false,
                };
                if near {
                    tally.diff_boundary += 1;
                } else if contact {
                    tally.diff_contact += 1;
                } else {
                    tally.failures.push(format!(
                        "{name}: pixel {p}: different hit away from any boundary: {a:?} vs {c:?}"
                    ));
                }
            }
        }
    }
    tally
}

/// The rays themselves: the same pixels, the eye moved by exactly δo, directions within α.
fn check_rays(name: &str, b: &Bounds, h0: &PrimaryHits, h1: &PrimaryHits) {
    let mut max_dd = 0f64;
    for p in 0..h0.dir.len() {
        let o0 = v64(h0.origin[p]);
        let o1 = v64(h1.origin[p]);
        let moved: [f64; 3] = std::array::from_fn(|i| o1[i] - T[i] - o0[i]);
        assert_eq!(moved, b.eye, "{name}: pixel {p}: eye rounding");
        let dd = len(sub(v64(h1.dir[p]), v64(h0.dir[p])));
        assert!(
            dd <= b.alpha,
            "{name}: pixel {p}: |d' - d| {dd:e} > alpha {:e}",
            b.alpha
        );
        max_dd = max_dd.max(dd);
    }
    println!(
        "case 9 (image) | {name}: eye rounding {:.2e}, eps {:.2e}, max |d' - d| {max_dd:.2e} (alpha {:.2e})",
        len(b.eye),
        b.eps,
        b.alpha
    );
}

/// The scene of `file` and its settings at `width` pixels wide (the file's aspect kept).
fn scene(file: &str, width: u32) -> (SceneDesc, RenderSettings) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/").to_string() + file;
    let f = load_scene_file(&path).expect("scene file");
    let mut s = RenderSettings::from_file(&f.film, &f.integrator);
    s.height = (u64::from(width) * u64::from(s.height) / u64::from(s.width)) as u32;
    s.width = width;
    (f.scene, s)
}

#[test]
fn case9_image_translation_by_1e5() {
    let cases = [
        ("cornell.toml", TracerKind::Auto),
        ("cornell.toml", TracerKind::Bvh),
        ("cornell.toml", TracerKind::BvhWatertight),
        ("primitives.toml", TracerKind::Auto),
        ("primitives.toml", TracerKind::BvhWatertight),
    ];
    let mut failures = Vec::new();
    for (file, kind) in cases {
        let (desc, film) = scene(file, 256);
        let name = format!("{file} {}x{} {kind:?}", film.width, film.height);
        let t = compare(&name, (&desc, &film), &desc.translated(T), kind);
        println!(
            "case 9 (image) | {name} translated by (1e5, -1e5, 1e5) | {} pixels, {} both miss, \
             same prim {} (max |dt| {:.2e}, max |dt|/tol {:.2}), same prim grazing {}, \
             different {} near an edge/silhouette + {} at contacts, {}",
            t.pixels,
            t.both_miss,
            t.same,
            t.max_dt,
            t.max_ratio,
            t.same_grazing,
            t.diff_boundary,
            t.diff_contact,
            if t.failures.is_empty() {
                "all within band".to_string()
            } else {
                format!("{} FAILURES", t.failures.len())
            }
        );
        for (kind, (n, dt, rel, ratio)) in &t.by_kind {
            println!(
                "  {kind:<16} {n:>6} same-part pixels, max |dt| {dt:.2e}, max |dt|/t {rel:.2e}, \
                 max |dt|/tol {ratio:.2}"
            );
        }
        println!(
            "  same part, grazing: {:?}; different part or hit/miss: {:?}",
            t.grazing, t.different
        );
        for f in t.failures.iter().take(10) {
            println!("  {f}");
        }
        assert!(
            t.same > (t.pixels - t.both_miss) / 2,
            "{name}: most hit pixels should see the same prim"
        );
        failures.extend(t.failures);
    }
    assert!(
        failures.is_empty(),
        "{} failures, first: {}",
        failures.len(),
        failures[0]
    );
}

/// The check is not vacuous: the same comparison with the geometry (not the camera) moved by a
/// further 4ε along z, an error the tolerance does not allow, reports failures on the Cornell
/// box's walls facing the camera (|Δt| ≈ 4ε/cos θ there, against a tolerance of about ε/cos θ).
#[test]
fn case9_image_detects_a_wrong_translation() {
    let (desc, film) = scene("cornell.toml", 64);
    let b = bounds(&desc, &film);
    let mut moved = desc.translated(T);
    moved.shapes = desc
        .translated([0.0, 0.0, 4.0 * b.eps])
        .translated(T)
        .shapes;
    let t = compare(
        "cornell.toml 64x64, geometry off by 4 eps",
        (&desc, &film),
        &moved,
        TracerKind::Auto,
    );
    println!(
        "case 9 (image) | negative control: geometry moved by a further 4 eps: {} of {} pixels fail",
        t.failures.len(),
        t.pixels
    );
    assert!(
        t.failures.len() > t.pixels / 4,
        "{} failures",
        t.failures.len()
    );
}
