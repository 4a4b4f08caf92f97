//! Case 6, analytic edge cases: the local-space sphere and truncated-cone kernels
//! (`shape_quadric`) on hard rays whose answer is known exactly by construction (dyadic inputs
//! that make every intermediate exact, or exact up to named roundings). N rays per case; a
//! failure is a wrong hit/miss, a wrong part, a NaN, or t off by more than the stated bound.
//! Prints `case | N | failures | max rel err` per case.

use crate::common::*;
use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::shape_quadric::{cone_hit, sphere_hit, PART_BOTTOM, PART_SIDE, PART_TOP};
use luch_kernels::simd::{lane, lane_true, lane_u, mask_all, Vf, LANES};

/// One ray and its exact expected result: None = miss, Some((t, allowed parts)).
struct Case {
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    want: Option<(f64, &'static [u32])>,
    /// A per-ray relative bound, used when larger than the case's.
    rel: f64,
}

enum Shape {
    Sphere,
    Cone(f32, f32, u32),
}

/// Runs the cases LANES at a time; returns (failures, max rel err), asserting nothing itself.
fn run(shape: &Shape, cases: &[Case], bound: f64) -> (usize, f64) {
    let (mut fail, mut max_rel) = (0, 0.0f64);
    for ch in cases.chunks(LANES) {
        let c = |f: &dyn Fn(&Case) -> f32| Vf::new(core::array::from_fn(|i| f(&ch[i % ch.len()])));
        let r = RayLanes {
            o: V3::new(c(&|x| x.o[0]), c(&|x| x.o[1]), c(&|x| x.o[2])),
            d: V3::new(c(&|x| x.d[0]), c(&|x| x.d[1]), c(&|x| x.d[2])),
            tmin: c(&|x| x.tmin),
            tmax: Vf::splat(f32::INFINITY),
        };
        let h = match shape {
            Shape::Sphere => sphere_hit(&r, mask_all()),
            Shape::Cone(r0, r1, caps) => cone_hit(&r, *r0, *r1, *caps, mask_all()),
        };
        for (i, case) in ch.iter().enumerate() {
            let (hit, t, part) = (lane_true(h.mask, i), lane(h.t, i) as f64, lane_u(h.part, i));
            let ok = match case.want {
                None => !hit,
                Some((tw, parts)) => {
                    let rel = (t - tw).abs() / tw;
                    if hit {
                        max_rel = max_rel.max(rel);
                    }
                    hit && !t.is_nan() && parts.contains(&part) && rel <= bound.max(case.rel)
                }
            };
            fail += !ok as usize;
        }
    }
    (fail, max_rel)
}

fn report(name: &str, shape: &Shape, cases: &[Case], bound: f64) {
    let (fail, rel) = run(shape, cases, bound);
    println!(
        "case 6 | {name:44} | {:>6} | {fail:>3} | {rel:.2e}",
        cases.len()
    );
    assert_eq!(fail, 0, "{name}: {fail} failures");
}

/// A power of two 2^[lo, hi].
fn pow2(g: &mut SplitMix, lo: i32, hi: i32) -> f32 {
    2f32.powi(lo + g.below((hi - lo + 1) as usize) as i32)
}

fn sign(g: &mut SplitMix) -> f32 {
    if g.chance(0.5) {
        1.0
    } else {
        -1.0
    }
}

const SIDE: &[u32] = &[PART_SIDE];
const N: usize = 4096;

#[test]
fn case6_analytic_edge_cases() {
    let mut g = SplitMix(0x5eed_0006);
    println!("case 6 | case | N | failures | max rel err");

    // Origin inside the sphere, on an axis at ±2^-j, ray along that axis: the far root
    // t = (1 ∓ x)/s. 1 ∓ x and the division are the kernel's only roundings; the stable root
    // t = c/q with c = x² − 1, q = -(b + sign(b)·s·1) is exact but for the final division, and
    // t = q/a likewise: relative bound u (2u allowed for the two paths' one rounding each).
    let cases: Vec<Case> = (0..N)
        .map(|_| {
            let (axis, s, x) = (
                g.below(3),
                sign(&mut g) * pow2(&mut g, -8, 8),
                pow2(&mut g, -10, -1),
            );
            let x = x * sign(&mut g);
            let (mut o, mut d) = ([0.0f32; 3], [0.0f32; 3]);
            o[axis] = x;
            d[axis] = s;
            let t = (1.0 - (x * s.signum()) as f64) / s.abs() as f64;
            Case {
                o,
                d,
                tmin: 0.0,
                want: Some((t, SIDE)),
                rel: 0.0,
            }
        })
        .collect();
    report(
        "sphere: origin inside (far root)",
        &Shape::Sphere,
        &cases,
        2.0 * U,
    );

    // Tangent rays: o = (−D, y, 0), d = (s, 0, 0), y = 1 ∓ 2^-10 (y² exact in f32, so
    // Δ = 1 − y² is exact): hit at t = (D − sqrt(1 − y²))/s, or a miss. Roundings: sqrt, the sum
    // in q (same signs), c = D² + y² − 1 (two), the division: γ(5) relative.
    let cases: Vec<Case> = (0..N)
        .map(|_| {
            let (big, s) = (pow2(&mut g, 0, 12), pow2(&mut g, -6, 6));
            let hit = g.chance(0.5);
            let y = if hit {
                1.0 - 2f32.powi(-10)
            } else {
                1.0 + 2f32.powi(-10)
            };
            let want =
                hit.then(|| (big as f64 - (1.0 - (y as f64) * (y as f64)).sqrt()) / s as f64);
            Case {
                o: [-big, y, 0.0],
                d: [s, 0.0, 0.0],
                tmin: 0.0,
                want: want.map(|t| (t, SIDE)),
                rel: 0.0,
            }
        })
        .collect();
    report(
        "sphere: tangent ±2^-10 of the radius",
        &Shape::Sphere,
        &cases,
        gamma(5.0),
    );

    // Origin exactly on the sphere (an axis point), tmin = 0: the t = 0 root is never
    // reported; inward rays d = (−a, b, 0)·sign hit the far root 2a/(a² + b²), outward miss.
    // a, b dyadic with few bits: every step exact but the divisions: 2u.
    let cases: Vec<Case> = (0..N)
        .map(|_| {
            let axis = g.below(3);
            let sg = sign(&mut g);
            let a = (1 + g.below(15)) as f32 / 8.0;
            let b = g.below(16) as f32 / 8.0 * sign(&mut g);
            let inward = g.chance(0.5);
            let (mut o, mut d) = ([0.0f32; 3], [0.0f32; 3]);
            o[axis] = sg;
            d[axis] = if inward { -a * sg } else { a * sg };
            d[(axis + 1) % 3] = b;
            let t = 2.0 * a as f64 / (a as f64 * a as f64 + b as f64 * b as f64);
            Case {
                o,
                d,
                tmin: 0.0,
                want: inward.then_some((t, SIDE)),
                // Off-axis rays: k = b/a rounds, and Δ = cos²θ (θ from the axis) carries
                // ~γ(6) absolute error, so s = sqrt(aΔ) is good to γ(6)/(2 cos²θ) relative,
                // and t = q/a, q ≈ 2|b|, to about half of that plus two roundings:
                // γ(8)/cos²θ, cos²θ = a²/(a² + b²).
                rel: gamma(8.0) * (a as f64 * a as f64 + b as f64 * b as f64)
                    / (a as f64 * a as f64),
            }
        })
        .collect();
    report(
        "sphere: origin on the surface, tmin = 0",
        &Shape::Sphere,
        &cases,
        2.0 * U,
    );

    // Cone apex hits: cone (1, 0), apex (0, 0, 1); o = apex − h d with d = (dx, dy, −1)·s,
    // dx, dy ∈ k/8, h, s powers of two: all exact, Δ = 0 exactly, the double root t = h.
    // Rays outside the nappe angle only touch the apex; inside it they enter there (the bottom
    // cap, enabled, is farther).
    let cases: Vec<Case> = (0..N)
        .map(|_| {
            let s = pow2(&mut g, -4, 4);
            // Not along a surface line (dx² + dy² = 1: the ray would lie on the cone).
            let (dx, dy) = loop {
                let (dx, dy) = (g.below(17) as f32 / 8.0, g.below(17) as f32 / 8.0);
                if dx * dx + dy * dy != 1.0 {
                    break (dx, dy);
                }
            };
            let d = [dx * sign(&mut g) * s, dy * sign(&mut g) * s, -s];
            let h = pow2(&mut g, -3, 3);
            let o = [-h * d[0], -h * d[1], 1.0 - h * d[2]];
            Case {
                o,
                d,
                tmin: 0.0,
                want: Some((h as f64, SIDE)),
                rel: 0.0,
            }
        })
        .collect();
    report(
        "cone (1, 0): rays through the apex",
        &Shape::Cone(1.0, 0.0, 3),
        &cases,
        0.0,
    );

    // Rays along the axis of a cylinder and of a frustum, inside the smaller radius: the caps
    // only, never the side, t = (z_cap − o_z)/d_z (one rounding: u); with caps off, a miss.
    for (r0, r1) in [(1.0f32, 1.0f32), (1.0, 0.5)] {
        for caps in [0u32, 3] {
            let cases: Vec<Case> = (0..N)
                .map(|_| {
                    let rr = r0.min(r1) as f64 * 0.999 * g.f().sqrt();
                    let a = g.range(0.0, std::f64::consts::TAU);
                    let up = g.chance(0.5);
                    let z = if up {
                        g.range(-5.0, -0.01)
                    } else {
                        g.range(1.01, 6.0)
                    } as f32;
                    let s = pow2(&mut g, -6, 6) * if up { 1.0 } else { -1.0 };
                    let (zc, part) = if up {
                        (0.0, &[PART_BOTTOM][..])
                    } else {
                        (1.0, &[PART_TOP][..])
                    };
                    let want = (caps != 0).then(|| ((zc - z as f64) / s as f64, part));
                    Case {
                        o: [(rr * a.cos()) as f32, (rr * a.sin()) as f32, z],
                        d: [0.0, 0.0, s],
                        tmin: 0.0,
                        want,
                        rel: 0.0,
                    }
                })
                .collect();
            let name = format!("cone ({r0}, {r1}) caps {caps}: rays along the axis");
            report(&name, &Shape::Cone(r0, r1, caps), &cases, U);
        }
    }

    // Hits exactly on a cap rim: p = (±r, 0, z_cap) or (0, ±r, z_cap), o = p − h d with d
    // dyadic pointing into the solid: t = h exactly, either part (side or that cap).
    for (r0, r1) in [(1.0f32, 1.0f32), (1.0, 0.5)] {
        let cases: Vec<Case> = (0..N)
            .map(|_| {
                let top = g.chance(0.5);
                let (rr, zc) = if top { (r1, 1.0f32) } else { (r0, 0.0) };
                let axis = g.below(2);
                let sg = sign(&mut g);
                let mut p = [0.0f32; 3];
                p[axis] = rr * sg;
                p[2] = zc;
                // Into the solid: inward radially, and into the slab.
                let s = pow2(&mut g, -4, 4);
                let mut d = [0.0f32; 3];
                d[axis] = -sg * (1 + g.below(8)) as f32 / 8.0 * s;
                d[1 - axis] = g.below(8) as f32 / 32.0 * sign(&mut g) * s;
                d[2] = if top { -1.0 } else { 1.0 } * (1 + g.below(8)) as f32 / 8.0 * s;
                let h = pow2(&mut g, -3, 2);
                let o = core::array::from_fn(|i| p[i] - h * d[i]);
                let parts: &[u32] = if top {
                    &[PART_SIDE, PART_TOP]
                } else {
                    &[PART_SIDE, PART_BOTTOM]
                };
                Case {
                    o,
                    d,
                    tmin: 0.0,
                    want: Some((h as f64, parts)),
                    rel: 0.0,
                }
            })
            .collect();
        let name = format!("cone ({r0}, {r1}): rays through a cap rim");
        report(&name, &Shape::Cone(r0, r1, 3), &cases, 0.0);
    }

    // Rays parallel to the slant of the cone (1, 0) (A = 0 exactly: d = (3, 4, 5)/8·s with
    // k = −1) through the side point P = (1 − z, 0, z), z ∈ k/8; caps off so that P is the
    // only hit: the linear root t = h, exact.
    let cases: Vec<Case> = (0..N)
        .map(|_| {
            let z = (1 + g.below(7)) as f32 / 8.0;
            let p = [1.0 - z, 0.0, z];
            let s = pow2(&mut g, -4, 4);
            let d = [
                3.0 / 8.0 * s * sign(&mut g),
                4.0 / 8.0 * s * sign(&mut g),
                5.0 / 8.0 * s * sign(&mut g),
            ];
            let h = pow2(&mut g, -3, 2);
            let o = core::array::from_fn(|i| p[i] - h * d[i]);
            Case {
                o,
                d,
                tmin: 0.0,
                want: Some((h as f64, SIDE)),
                rel: 0.0,
            }
        })
        .collect();
    report(
        "cone (1, 0): rays parallel to the slant",
        &Shape::Cone(1.0, 0.0, 0),
        &cases,
        0.0,
    );

    // NaN / inf ray components: a miss, never a NaN t.
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let bad: Vec<Case> = (0..N)
        .map(|i| {
            let mut o = [0.0f32, 0.0, -5.0];
            let mut d = [0.0f32, 0.0, 1.0];
            let v = [nan, inf, -inf][i % 3];
            if (i / 3) % 2 == 0 {
                o[(i / 6) % 3] = v;
            } else {
                d[(i / 6) % 3] = v;
            }
            Case {
                o,
                d,
                tmin: -1.0,
                want: None,
                rel: 0.0,
            }
        })
        .collect();
    report("sphere: NaN/inf in the ray", &Shape::Sphere, &bad, 0.0);
    report(
        "cone (1, 0.5) capped: NaN/inf in the ray",
        &Shape::Cone(1.0, 0.5, 3),
        &bad,
        0.0,
    );
}
