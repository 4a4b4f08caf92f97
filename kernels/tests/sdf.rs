//! Signed-distance programs and sphere tracing (`luch_kernels::sdf`) against closed forms, the
//! f64 twin (`reference::sdf`) and the analytic sphere / box kernels.
//!
//! Error model: u = 2⁻²⁴. A distance function is at most ~30 f32 roundings deep on values of
//! size ≤ M = |p| + (the primitive's extent), so |d₃₂ − d₆₄| ≤ 64·u·M (`dist_bound`; the f64
//! twin's own error is 2²⁹ times smaller). A march stops where d₃₂ < ε, so the hit point's true
//! distance lies in [−s, ε + s] with s = `dist_bound` at the hit point (it cannot be deeper:
//! each step is at most the f32 distance, which exceeds the true one by at most s); for a
//! sphere or box that puts t between the entry into the shape inflated by ε + s and the true
//! entry plus s / cos θ.

// Lane loops index several parallel arrays at once.
#![allow(clippy::needless_range_loop)]

use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::quadric::sphere_packet;
use luch_kernels::reference::sdf as rf;
use luch_kernels::sdf::{
    eval, march, normal_central, normal_forward, validate, Arc, Domain, Exhaust, MarchParams, Sdf,
    SdfError, SdfNode, SdfOp,
};
use luch_kernels::shape_planar::box_hit;
use luch_kernels::simd::{lane, lane_true, lane_u, mask_all, Vf, LANES};

mod common;
use common::SplitMix;

const U: f64 = 1.0 / 16_777_216.0;

fn dist_bound(m: f64) -> f64 {
    64.0 * U * m
}

fn vf(f: impl FnMut(usize) -> f32) -> Vf {
    Vf::new(core::array::from_fn(f))
}

fn pts(p: &[[f32; 3]; LANES]) -> V3 {
    V3::new(vf(|i| p[i][0]), vf(|i| p[i][1]), vf(|i| p[i][2]))
}

fn one(op: SdfOp) -> [SdfNode; 1] {
    [SdfNode::prim(op, 1)]
}

fn sdf(nodes: &[SdfNode]) -> Sdf<'_> {
    Sdf {
        nodes,
        segments: &[],
        arcs: &[],
    }
}

fn d64(s: &Sdf, p: [f64; 3]) -> f64 {
    rf::eval(s, p).unwrap().0
}

/// Kensler's letters (pixar_card.md: 15 segments coded as 4 characters, then 2 half-circles, R
/// first).
fn card_segments() -> Vec<[f32; 4]> {
    let code = "5O5_5W9W5_9_COC_AOEOA_E_IOQ_I_QOUOY_Y_]OWW[WaOa_aWeWa_e_cWiO";
    code.as_bytes()
        .chunks(4)
        .map(|c| core::array::from_fn(|k| (c[k] as f32 - 79.0) * 0.5))
        .collect()
}

fn card_arcs() -> Vec<Arc> {
    [11.0f32, -11.0]
        .map(|cx| Arc {
            center: [cx, 6.0],
            radius: 2.0,
            side: 1.0,
        })
        .to_vec()
}

/// The card's whole world as a program: letters (m 1), room (m 2), sun (m 3).
fn card_program() -> Vec<SdfNode> {
    let mut planks = SdfNode::prim(
        SdfOp::SlabBox {
            lo: [1.5, 18.5, -25.0],
            hi: [6.5, 20.0, 25.0],
        },
        2,
    );
    planks.domain = Domain {
        repeat: [8.0, 0.0, 0.0],
        ..Domain::IDENTITY
    };
    vec![
        SdfNode::prim(
            SdfOp::Glyphs {
                first: 0,
                count: 15,
                arc_first: 0,
                arc_count: 2,
                radius: 0.5,
            },
            1,
        ),
        SdfNode::prim(
            SdfOp::SlabBox {
                lo: [-30.0, -0.5, -30.0],
                hi: [30.0, 18.0, 30.0],
            },
            2,
        ),
        SdfNode::combine(SdfOp::Complement),
        SdfNode::prim(
            SdfOp::SlabBox {
                lo: [-25.0, 17.0, -25.0],
                hi: [25.0, 20.0, 25.0],
            },
            2,
        ),
        SdfNode::combine(SdfOp::Difference),
        planks,
        SdfNode::combine(SdfOp::Union),
        SdfNode::combine(SdfOp::Union),
        SdfNode::prim(
            SdfOp::Plane {
                normal: [0.0, -1.0, 0.0],
                h: 19.9,
            },
            3,
        ),
        SdfNode::combine(SdfOp::Union),
    ]
}

/// The card's `S(p, &m)` transcribed directly from pixar_card.md, in f64.
fn card_s(p: [f64; 3]) -> (f64, u32) {
    let segs = card_segments();
    let mut best = f64::INFINITY;
    for s in &segs {
        let s = s.map(|v| v as f64);
        let e = [s[2] - s[0], s[3] - s[1]];
        let f = [p[0] - s[0], p[1] - s[1]];
        let h = ((f[0] * e[0] + f[1] * e[1]) / (e[0] * e[0] + e[1] * e[1])).clamp(0.0, 1.0);
        let v = (f[0] - e[0] * h).powi(2) + (f[1] - e[1] * h).powi(2);
        if v < best {
            best = v;
        }
    }
    let mut d = best.sqrt();
    for c in [[11.0, 6.0], [-11.0, 6.0]] {
        let mut o = [p[0] - c[0], p[1] - c[1]];
        let v = if o[0] > 0.0 {
            (o[0].hypot(o[1]) - 2.0).abs()
        } else {
            o[1] += if o[1] > 0.0 { -2.0 } else { 2.0 };
            o[0].hypot(o[1])
        };
        d = d.min(v);
    }
    d = (d.powi(8) + p[2].powi(8)).powf(0.125) - 0.5;
    let mut m = 1;
    let b = |q: [f64; 3], lo: [f64; 3], hi: [f64; 3]| {
        -(q[0] - lo[0])
            .min(hi[0] - q[0])
            .min((q[1] - lo[1]).min(hi[1] - q[1]))
            .min((q[2] - lo[2]).min(hi[2] - q[2]))
    };
    let r = (-(b(p, [-30.0, -0.5, -30.0], [30.0, 18.0, 30.0]).min(b(
        p,
        [-25.0, 17.0, -25.0],
        [25.0, 20.0, 25.0],
    ))))
    .min(b(
        [p[0].abs() % 8.0, p[1], p[2]],
        [1.5, 18.5, -25.0],
        [6.5, 20.0, 25.0],
    ));
    if r < d {
        d = r;
        m = 2;
    }
    let s = 19.9 - p[1];
    if s < d {
        d = s;
        m = 3;
    }
    (d, m)
}

#[test]
fn primitives_match_closed_forms() {
    let s2 = 2f64.sqrt();
    let cases: Vec<(SdfOp, [f64; 3], f64)> = vec![
        (SdfOp::Sphere { radius: 2.0 }, [3.0, 4.0, 0.0], 3.0),
        (SdfOp::Sphere { radius: 2.0 }, [0.0, 0.0, 0.5], -1.5),
        (
            SdfOp::Box {
                half: [1.0, 2.0, 3.0],
            },
            [4.0, 0.0, 0.0],
            3.0,
        ),
        (
            SdfOp::Box {
                half: [1.0, 1.0, 1.0],
            },
            [2.0, 2.0, 0.0],
            s2,
        ),
        (
            SdfOp::Box {
                half: [1.0, 1.0, 1.0],
            },
            [2.0, 2.0, 2.0],
            3f64.sqrt(),
        ),
        (
            SdfOp::Box {
                half: [1.0, 2.0, 3.0],
            },
            [0.5, 0.0, 0.0],
            -0.5,
        ),
        (
            SdfOp::SlabBox {
                lo: [-1.0; 3],
                hi: [1.0; 3],
            },
            [2.0, 2.0, 0.0],
            1.0,
        ),
        (
            SdfOp::RoundBox {
                half: [1.0; 3],
                radius: 0.25,
            },
            [2.0, 2.0, 0.0],
            // Distance to the rounded edge: centre (0.75, 0.75), radius 0.25.
            (2.0 * 1.25f64 * 1.25).sqrt() - 0.25,
        ),
        (
            SdfOp::RoundBox {
                half: [1.0; 3],
                radius: 0.25,
            },
            [3.0, 0.0, 0.0],
            2.0,
        ),
        (
            SdfOp::Capsule {
                a: [0.0, 0.0, 0.0],
                b: [0.0, 0.0, 4.0],
                radius: 1.0,
            },
            [3.0, 0.0, 2.0],
            2.0,
        ),
        (
            SdfOp::Capsule {
                a: [0.0, 0.0, 0.0],
                b: [0.0, 0.0, 4.0],
                radius: 1.0,
            },
            [0.0, 0.0, 7.0],
            2.0,
        ),
        (
            SdfOp::Torus {
                major: 3.0,
                minor: 1.0,
            },
            [3.0, 0.0, 2.0],
            1.0,
        ),
        (
            SdfOp::Torus {
                major: 3.0,
                minor: 1.0,
            },
            [0.0, 0.0, 0.0],
            2.0,
        ),
        (
            SdfOp::Plane {
                normal: [0.0, 1.0, 0.0],
                h: -2.0,
            },
            [5.0, 7.0, -1.0],
            5.0,
        ),
    ];
    for (op, p, want) in cases {
        let nodes = one(op);
        let s = sdf(&nodes);
        validate(&s).unwrap();
        let got = d64(&s, p);
        assert!(
            (got - want).abs() < 1e-12,
            "{op:?} at {p:?}: {got} vs {want}"
        );
        let mut q = [[0f32; 3]; LANES];
        q[0] = p.map(|x| x as f32);
        let (d, m) = eval(&s, &pts(&q));
        let e = dist_bound(common::len(p) + 4.0);
        assert!(
            (lane(d, 0) as f64 - want).abs() <= e,
            "{op:?} f32 {}",
            lane(d, 0)
        );
        assert_eq!(lane_u(m, 0), 1);
    }
}

#[test]
fn the_card_program_is_the_cards_s() {
    let (segs, arcs, prog) = (card_segments(), card_arcs(), card_program());
    // The decoded segments of pixar_card.md's table.
    assert_eq!(segs[0], [-13.0, 0.0, -13.0, 8.0]);
    assert_eq!(segs[14], [10.0, 4.0, 13.0, 0.0]);
    let s = Sdf {
        nodes: &prog,
        segments: &segs,
        arcs: &arcs,
    };
    validate(&s).unwrap();
    // Points on the letters: P's stem, X's crossing, R's bowl (radius 2 around (11, 6)).
    for (p, want) in [
        ([-13.0, 4.0, 0.0], -0.5),
        ([-1.0, 4.0, 0.0], -0.5),
        ([13.0, 6.0, 0.0], -0.5),
        ([-13.0, 4.0, 1.5], 1.0),
    ] {
        let (d, m) = rf::eval(&s, p).unwrap();
        assert!((d - want).abs() < 1e-12, "{p:?}: {d}");
        assert_eq!(m, 1);
    }
    let mut rng = SplitMix(18);
    let mut lanes = [[0f32; 3]; LANES];
    let mut want = [(0.0, 0); LANES];
    let mut mismatched_m = 0;
    for k in 0..20_000 {
        let p = [
            rng.range(-31.0, 31.0),
            rng.range(-1.0, 21.0),
            rng.range(-31.0, 31.0),
        ];
        // (x/8 is exact in f32, so the planks' fold is the same in both precisions.)
        let p = p.map(|x| x as f32);
        let pd = p.map(|x| x as f64);
        let (d_card, m_card) = card_s(pd);
        let (d_prog, m_prog) = rf::eval(&s, pd).unwrap();
        // 1e-6: the card's sun 19.9 − y is a double; the program's 19.9 is the nearest f32
        // (3.8e-7 below).
        assert!(
            (d_card - d_prog).abs() < 1e-6,
            "{pd:?}: card {d_card} program {d_prog}"
        );
        if m_card != m_prog {
            // Only on ties (two parts at the same distance to 1e-9).
            mismatched_m += 1;
        }
        lanes[k % LANES] = p;
        want[k % LANES] = (d_card, m_card);
        if k % LANES == LANES - 1 {
            let (d, m) = eval(&s, &pts(&lanes));
            for i in 0..LANES {
                let err = (lane(d, i) as f64 - want[i].0).abs();
                let mm = common::len(lanes[i].map(|x| x as f64)) + 30.0;
                assert!(
                    err <= dist_bound(mm),
                    "{:?}: f32 {} vs {}",
                    lanes[i],
                    lane(d, i),
                    want[i].0
                );
                // The material may differ only where two parts tie within the f32 error.
                if lane_u(m, i) != want[i].1 {
                    mismatched_m += 1;
                }
            }
        }
    }
    // Ties need two parts equidistant to ~1e-5 at a uniform random point: a handful at most.
    assert!(mismatched_m <= 20, "{mismatched_m} material mismatches");
}

/// Random programs over every primitive and combination: the f32 kernel against the f64 twin.
#[test]
fn kernel_matches_the_f64_twin_on_random_programs() {
    let mut rng = SplitMix(7);
    let mut mat_diff = 0;
    let segs = card_segments();
    let arcs = card_arcs();
    for _ in 0..300 {
        let mut nodes = Vec::new();
        let prim = |rng: &mut SplitMix, m: u32| {
            let r = |rng: &mut SplitMix| rng.range(0.2, 2.0) as f32;
            let v = |rng: &mut SplitMix| [0, 1, 2].map(|_| rng.range(-2.0, 2.0) as f32);
            let op = match rng.below(8) {
                0 => SdfOp::Sphere { radius: r(rng) },
                1 => SdfOp::Box {
                    half: [r(rng), r(rng), r(rng)],
                },
                2 => SdfOp::SlabBox {
                    lo: [-1.0, -0.5, -2.0],
                    hi: [r(rng), r(rng), r(rng)],
                },
                3 => {
                    let h = [r(rng) + 0.2, r(rng) + 0.2, r(rng) + 0.2];
                    SdfOp::RoundBox {
                        half: h,
                        radius: 0.2,
                    }
                }
                4 => SdfOp::Capsule {
                    a: v(rng),
                    b: v(rng),
                    radius: r(rng),
                },
                5 => SdfOp::Torus {
                    major: r(rng) + 1.0,
                    minor: r(rng) * 0.5,
                },
                6 => SdfOp::Plane {
                    normal: [0.6, 0.0, 0.8],
                    h: r(rng),
                },
                _ => SdfOp::Glyphs {
                    first: rng.below(10) as u32,
                    count: 5,
                    arc_first: 0,
                    arc_count: 2,
                    radius: 0.5,
                },
            };
            let mut n = SdfNode::prim(op, m);
            if rng.chance(0.5) {
                // A similarity map: rotation about z by a, scale s, offset.
                let (a, sc) = (rng.range(0.0, 6.0), rng.range(0.5, 2.0));
                let (c, s) = ((a.cos() / sc) as f32, (a.sin() / sc) as f32);
                n.domain = Domain {
                    origin: v(rng),
                    linear: [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0 / sc as f32]],
                    scale: sc as f32,
                    repeat: [0.0; 3],
                };
            }
            n
        };
        nodes.push(prim(&mut rng, 1));
        for m in 2..5 {
            nodes.push(prim(&mut rng, m));
            if rng.chance(0.3) {
                nodes.push(SdfNode::combine(SdfOp::Complement));
            }
            nodes.push(SdfNode::combine(match rng.below(4) {
                0 => SdfOp::Union,
                1 => SdfOp::Intersection,
                2 => SdfOp::Difference,
                _ => SdfOp::SmoothUnion { k: 0.5 },
            }));
        }
        let s = Sdf {
            nodes: &nodes,
            segments: &segs,
            arcs: &arcs,
        };
        validate(&s).unwrap();
        let p: [[f32; 3]; LANES] =
            core::array::from_fn(|_| [0, 1, 2].map(|_| rng.range(-20.0, 20.0) as f32));
        let (d, m) = eval(&s, &pts(&p));
        for i in 0..LANES {
            let pd = p[i].map(|x| x as f64);
            let (want, wm) = rf::eval(&s, pd).unwrap();
            let got = lane(d, i) as f64;
            assert!(!got.is_nan());
            // Extents up to ~15 (glyphs), coordinates up to 35; a scale ≤ 2 doubles the bound.
            let e = 2.0 * dist_bound(common::len(pd) + 20.0);
            assert!(
                (got - want).abs() <= e,
                "{nodes:?} at {pd:?}: {got} vs {want}"
            );
            if lane_u(m, i) != wm {
                // Only a tie within the f32 error of two operands can pick the other id.
                mat_diff += 1;
            }
        }
    }
    // 300 × LANES points; ties within ~1e-5 of two random parts are rare: allow 0.5 %.
    assert!(
        mat_diff * 200 <= 300 * LANES,
        "{mat_diff} material ids differ"
    );
}

#[test]
fn invalid_programs_are_rejected() {
    let u = SdfNode::combine(SdfOp::Union);
    let sp = SdfNode::prim(SdfOp::Sphere { radius: 1.0 }, 0);
    assert_eq!(validate(&sdf(&[])), Err(SdfError::Empty));
    assert_eq!(validate(&sdf(&[sp, u])), Err(SdfError::Underflow(1)));
    assert_eq!(validate(&sdf(&[sp, sp])), Err(SdfError::Unfinished(2)));
    assert_eq!(validate(&sdf(&[sp; 9])), Err(SdfError::TooDeep(8)));
    let bad = SdfNode::prim(SdfOp::Sphere { radius: f32::NAN }, 0);
    assert_eq!(validate(&sdf(&[bad])), Err(SdfError::Parameter(0)));
    let g = SdfNode::prim(
        SdfOp::Glyphs {
            first: 0,
            count: 3,
            arc_first: 0,
            arc_count: 0,
            radius: 0.5,
        },
        0,
    );
    assert_eq!(validate(&sdf(&[g])), Err(SdfError::GlyphRange(0)));
}

fn rays(o: &[[f32; 3]; LANES], d: &[[f32; 3]; LANES], tmax: f32) -> RayLanes {
    RayLanes {
        o: pts(o),
        d: pts(d),
        tmin: Vf::splat(0.0),
        tmax: Vf::splat(tmax),
    }
}

/// Random rays at a sphere: hit/miss as the analytic kernel decides for the sphere inflated by
/// ε (misses beyond it, hits inside the true sphere), and t between the inflated entry and the
/// true entry.
#[test]
fn sphere_hits_agree_with_the_analytic_kernel() {
    let eps = 1e-3f32;
    let r = 1.5f32;
    let c = [0.5f32, -0.25, 1.0];
    let mut node = SdfNode::prim(SdfOp::Sphere { radius: r }, 4);
    node.domain.origin = c;
    node.domain.linear = Domain::IDENTITY.linear;
    let nodes = [node];
    let s = sdf(&nodes);
    let mp = MarchParams {
        hit_eps: eps,
        max_steps: 2000,
        exhaust: Exhaust::Miss,
    };
    let mut rng = SplitMix(3);
    let (mut hits, mut band) = (0, 0);
    for _ in 0..400 {
        let o: [[f32; 3]; LANES] = core::array::from_fn(|_| {
            let u = rng.unit();
            common::f32v(u.map(|x| x * rng.range(3.0, 10.0)))
        });
        // Aim near the centre, some rays grazing or missing.
        let d: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            let aim = rng.ball(2.2);
            common::f32v(core::array::from_fn(|k| {
                c[k] as f64 + aim[k] - o[i][k] as f64
            }))
        });
        let rl = rays(&o, &d, 100.0);
        let h = march(&s, &rl, mask_all(), &mp);
        let (m_true, t_true) = sphere_packet(&rl, c, r, mask_all());
        // Inflated by ε plus the f32 distance error at the hit (|p| ≤ 12).
        let slack = dist_bound(15.0) as f32;
        let (m_fat, t_fat) = sphere_packet(&rl, c, r + eps + slack, mask_all());
        for i in 0..LANES {
            let got = lane_true(h.mask, i);
            assert!(!lane(h.t, i).is_nan());
            if lane_true(m_true, i) {
                assert!(got, "lane {i}: the sphere is hit but the march missed");
            }
            if !lane_true(m_fat, i) {
                assert!(
                    !got,
                    "lane {i}: the inflated sphere is missed but the march hit"
                );
            }
            if lane_true(m_fat, i) && !lane_true(m_true, i) {
                band += 1;
            }
            if got {
                hits += 1;
                let t = lane(h.t, i);
                let dl = common::len(d[i].map(|x| x as f64)) as f32;
                assert!(
                    t >= lane(t_fat, i) * (1.0 - 1e-6),
                    "t {t} below the ε-entry {}",
                    lane(t_fat, i)
                );
                if lane_true(m_true, i) {
                    // cos θ is unbounded near grazing: allow s/cos θ via the true distance.
                    let p: [f64; 3] =
                        core::array::from_fn(|k| o[i][k] as f64 + d[i][k] as f64 * t as f64);
                    let true_d =
                        common::len(core::array::from_fn(|k| p[k] - c[k] as f64)) - r as f64;
                    assert!(
                        true_d >= -(slack as f64) && true_d < (eps + slack) as f64,
                        "true distance {true_d}"
                    );
                    assert!(
                        t <= lane(t_true, i) + slack / dl * 1e3,
                        "t {t} beyond the entry {}",
                        lane(t_true, i)
                    );
                }
                assert_eq!(lane_u(h.material, i), 4);
                // The f64 twin agrees on the outcome away from the band.
                let tw = rf::march(
                    &s,
                    o[i].map(|x| x as f64),
                    d[i].map(|x| x as f64),
                    0.0,
                    100.0,
                    &mp,
                );
                if lane_true(m_true, i) {
                    let (tt, m, _) = tw.expect("twin hits too");
                    assert_eq!(m, 4);
                    assert!((tt - t as f64).abs() <= (eps as f64 + 1e-4) * 100.0 / dl as f64);
                }
            }
        }
    }
    println!("sphere: {hits} hits, {band} rays in the ε band");
    assert!(hits > 1000);
}

/// Rays at a box: t between the entry into the box inflated by ε (the Minkowski sum is inside
/// the inflated box) and the true entry (the analytic slab kernel).
#[test]
fn box_hits_agree_with_the_analytic_kernel() {
    let eps = 1e-3f32;
    let nodes = one(SdfOp::Box { half: [1.0; 3] });
    let s = sdf(&nodes);
    let mp = MarchParams {
        hit_eps: eps,
        max_steps: 2000,
        exhaust: Exhaust::Miss,
    };
    let mut rng = SplitMix(5);
    let mut hits = 0;
    let slack = dist_bound(12.0) as f32;
    let fat = 1.0 + eps + slack;
    for _ in 0..400 {
        let o: [[f32; 3]; LANES] =
            core::array::from_fn(|_| common::f32v(rng.unit().map(|x| x * rng.range(3.0, 8.0))));
        let d: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            let aim = [0, 1, 2].map(|_| rng.range(-1.4, 1.4));
            common::f32v(core::array::from_fn(|k| aim[k] - o[i][k] as f64))
        });
        let rl = rays(&o, &d, 100.0);
        let h = march(&s, &rl, mask_all(), &mp);
        let t_box = box_hit(&rl, mask_all());
        let scaled = RayLanes {
            o: rl.o * Vf::splat(1.0 / fat),
            d: rl.d * Vf::splat(1.0 / fat),
            ..rl
        };
        let t_fat = box_hit(&scaled, mask_all());
        for i in 0..LANES {
            let got = lane_true(h.mask, i);
            if lane_true(t_box.mask, i) {
                assert!(got, "box hit missed");
            }
            if !lane_true(t_fat.mask, i) {
                assert!(!got, "inflated box missed but the march hit");
            }
            if got {
                hits += 1;
                let t = lane(h.t, i);
                assert!(t >= lane(t_fat.t, i) * (1.0 - 1e-6));
                if lane_true(t_box.mask, i) {
                    assert!(
                        t <= lane(t_box.t, i) * (1.0 + 1e-5),
                        "t {t} > {}",
                        lane(t_box.t, i)
                    );
                }
            }
        }
    }
    assert!(hits > 1000);
}

/// Tangent rays: passing ε/2 from a sphere they hit (the band), passing 2ε they miss, and a
/// grazing march does not run out of steps before it gets past.
#[test]
fn grazing_rays() {
    let eps = 1e-3f32;
    let nodes = one(SdfOp::Sphere { radius: 1.0 });
    let s = sdf(&nodes);
    let mp = MarchParams {
        hit_eps: eps,
        max_steps: 500,
        exhaust: Exhaust::Miss,
    };
    for (h, want) in [
        (1.0 + 0.5 * eps, true),
        (1.0 + 2.0 * eps, false),
        (1.0 + 1e-5, true),
    ] {
        let o: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            let a = i as f32 * 0.4;
            [-10.0, h * a.cos(), h * a.sin()]
        });
        let d = [[1.0f32, 0.0, 0.0]; LANES];
        let m = march(&s, &rays(&o, &d, 100.0), mask_all(), &mp);
        for i in 0..LANES {
            assert_eq!(lane_true(m.mask, i), want, "h = {h}, lane {i}");
            if want {
                // Within the ε band around the tangent point x = 0: |x| ≤ sqrt((1+ε)² − h²).
                let half = ((1.0 + eps as f64).powi(2) - (h as f64).powi(2)).sqrt();
                let x = lane(m.t, i) as f64 - 10.0;
                assert!(x.abs() <= half + 1e-3, "x {x} half-band {half}");
            } else {
                assert!(lane_u(m.steps, i) < 500, "a grazing miss used every step");
            }
        }
    }
}

/// A plate 2·10⁻³ thick (twice ε... and far thinner than most steps) and a torus with a
/// 10⁻³ tube are hit, never tunnelled through, from every direction.
#[test]
fn thin_features_are_not_tunnelled() {
    let eps = 1e-4f32;
    let plate = one(SdfOp::Box {
        half: [3.0, 3.0, 1e-3],
    });
    let torus = one(SdfOp::Torus {
        major: 2.0,
        minor: 1e-3,
    });
    let mp = MarchParams {
        hit_eps: eps,
        max_steps: 100_000,
        exhaust: Exhaust::Miss,
    };
    let mut rng = SplitMix(11);
    for _ in 0..100 {
        // Plate: from above/below at random slopes, aimed at |x|, |y| < 2.5.
        let o: [[f32; 3]; LANES] = core::array::from_fn(|_| {
            let z = rng.range(1.0, 10.0) * rng.sign();
            [
                rng.range(-5.0, 5.0) as f32,
                rng.range(-5.0, 5.0) as f32,
                z as f32,
            ]
        });
        let d: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            [
                rng.range(-2.5, 2.5) as f32 - o[i][0],
                rng.range(-2.5, 2.5) as f32 - o[i][1],
                -o[i][2],
            ]
        });
        let h = march(&sdf(&plate), &rays(&o, &d, 100.0), mask_all(), &mp);
        for i in 0..LANES {
            assert!(lane_true(h.mask, i), "plate tunnelled: lane {i}");
            // The hit is within ε (+ f32) of the plate's face: |z| ≤ 1e-3 + ε + slack.
            let z = o[i][2] + d[i][2] * lane(h.t, i);
            assert!(z.abs() <= 1e-3 + eps + 1e-5, "z {z}");
        }
        // Torus: rays through points of the ring from random directions.
        let o: [[f32; 3]; LANES] =
            core::array::from_fn(|_| common::f32v(rng.unit().map(|x| x * 6.0)));
        let d: [[f32; 3]; LANES] = core::array::from_fn(|i| {
            let a = rng.range(0.0, std::f64::consts::TAU);
            [
                2.0 * a.cos() as f32 - o[i][0],
                2.0 * a.sin() as f32 - o[i][1],
                -o[i][2],
            ]
        });
        let h = march(&sdf(&torus), &rays(&o, &d, 100.0), mask_all(), &mp);
        for i in 0..LANES {
            assert!(lane_true(h.mask, i), "torus tunnelled");
            assert!(
                lane(h.t, i) <= 1.0 + 1e-4,
                "hit beyond the ring point: t {}",
                lane(h.t, i)
            );
        }
    }
}

/// The card's exhaustion rule: after max_steps evaluations a lane is a hit (Exhaust::Hit) or
/// a miss (Exhaust::Miss); a lane's step count is its own.
#[test]
fn exhaustion_rule_and_lane_independence() {
    let nodes = one(SdfOp::Sphere { radius: 1.0 });
    let s = sdf(&nodes);
    // Lane i starts 2 + i away and marches towards the sphere: one evaluation each to reach
    // it exactly (d = 2 + i - 1 then 0): 2 evaluations. With max_steps 1 the first
    // non-hitting evaluation exhausts.
    let o: [[f32; 3]; LANES] = core::array::from_fn(|i| [2.0 + i as f32, 0.0, 0.0]);
    let d = [[-1.0f32, 0.0, 0.0]; LANES];
    let rl = rays(&o, &d, 100.0);
    for (exhaust, want) in [(Exhaust::Hit, true), (Exhaust::Miss, false)] {
        let mp = MarchParams {
            hit_eps: 1e-3,
            max_steps: 1,
            exhaust,
        };
        let h = march(&s, &rl, mask_all(), &mp);
        for i in 0..LANES {
            assert_eq!(lane_true(h.mask, i), want);
            assert_eq!(lane_u(h.steps, i), 1);
            if want {
                assert_eq!(lane(h.t, i), 0.0);
            }
        }
    }
    let h = march(&s, &rl, mask_all(), &MarchParams::default());
    for i in 0..LANES {
        assert!(lane_true(h.mask, i));
        assert_eq!(lane(h.t, i), 1.0 + i as f32);
        assert_eq!(lane_u(h.steps, i), 2);
    }
    // An inactive lane is untouched: no hit, no step.
    let h = march(
        &s,
        &rl,
        luch_kernels::simd::mask_first(1),
        &MarchParams::default(),
    );
    assert!(lane_true(h.mask, 0));
    for i in 1..LANES {
        assert!(!lane_true(h.mask, i));
        assert_eq!(lane_u(h.steps, i), 0);
        assert_eq!(lane(h.t, i), f32::INFINITY);
    }
}

/// Normals at sphere points: forward differences err by ~h/(2r) (curvature) plus the f32
/// cancellation 2·dist_bound/h; central ones by O(h²/r²) plus the same cancellation.
#[test]
fn normals_by_differences() {
    let r = 2.0f32;
    let nodes = one(SdfOp::Sphere { radius: r });
    let s = sdf(&nodes);
    let h = 1e-2f32;
    let mut rng = SplitMix(9);
    let canc = 2.0 * dist_bound(4.0) / h as f64;
    for _ in 0..200 {
        let n: [[f64; 3]; LANES] = core::array::from_fn(|_| rng.unit());
        let p: [[f32; 3]; LANES] =
            core::array::from_fn(|i| common::f32v(n[i].map(|x| x * r as f64)));
        let pv = pts(&p);
        let (dp, _) = eval(&s, &pv);
        let nf = normal_forward(&s, &pv, dp, h);
        let nc = normal_central(&s, &pv, h);
        for i in 0..LANES {
            let ang = |v: &V3| {
                let g = [lane(v.x, i), lane(v.y, i), lane(v.z, i)].map(|x| x as f64);
                let c = g[0] * n[i][0] + g[1] * n[i][1] + g[2] * n[i][2];
                c.clamp(-1.0, 1.0).acos()
            };
            assert!(
                ang(&nf) <= h as f64 / r as f64 + canc,
                "forward {}",
                ang(&nf)
            );
            assert!(
                ang(&nc) <= (h as f64 / r as f64).powi(2) + canc,
                "central {}",
                ang(&nc)
            );
            let g = rf::gradient(&s, n[i].map(|x| x * r as f64), 1e-6);
            let c = g[0] * n[i][0] + g[1] * n[i][1] + g[2] * n[i][2];
            assert!(c > 1.0 - 1e-9);
        }
    }
    // At the centre the field is flat in no direction but symmetric: central differences
    // cancel to 0, which comes back as +z, not NaN.
    let z = pts(&[[0.0; 3]; LANES]);
    let nc = normal_central(&s, &z, h);
    assert_eq!(
        (lane(nc.x, 0), lane(nc.y, 0), lane(nc.z, 0)),
        (0.0, 0.0, 1.0)
    );
}

/// No NaN from adversarial points (centres, glyph vertices and arc ends, far points, the
/// fold of a repeat) or rays (zero, NaN or infinite directions, NaN origins).
#[test]
fn no_nan() {
    let (segs, arcs, prog) = (card_segments(), card_arcs(), card_program());
    let s = Sdf {
        nodes: &prog,
        segments: &segs,
        arcs: &arcs,
    };
    let mut special: Vec<[f32; 3]> = vec![[0.0; 3], [8.0, 19.0, 0.0], [16.0, 18.5, 25.0]];
    for g in &segs {
        special.push([g[0], g[1], 0.0]);
        special.push([g[2], g[3], 0.5]);
    }
    for a in &arcs {
        special.push([a.center[0], a.center[1], 0.0]);
        special.push([a.center[0], a.center[1] + 2.0, 0.0]);
    }
    special.extend([
        [1e18, -1e18, 1e18],
        [-1e18, 0.0, 0.0],
        [1e-30, 1e-30, 1e-30],
    ]);
    let all_ops = [
        SdfOp::Sphere { radius: 1.0 },
        SdfOp::Box { half: [1.0; 3] },
        SdfOp::RoundBox {
            half: [1.0; 3],
            radius: 1.0,
        },
        SdfOp::Capsule {
            a: [0.0; 3],
            b: [0.0; 3],
            radius: 1.0,
        },
        SdfOp::Torus {
            major: 0.0,
            minor: 0.0,
        },
    ];
    for chunk in special.chunks(LANES) {
        let mut p = [[0f32; 3]; LANES];
        p[..chunk.len()].copy_from_slice(chunk);
        let pv = pts(&p);
        let (d, _) = eval(&s, &pv);
        let n = normal_forward(&s, &pv, d, 0.01);
        let nc = normal_central(&s, &pv, 0.01);
        for i in 0..LANES {
            assert!(!lane(d, i).is_nan(), "{:?}", p[i]);
            for v in [n, nc] {
                assert!(!(lane(v.x, i).is_nan() || lane(v.y, i).is_nan() || lane(v.z, i).is_nan()));
            }
        }
        for op in all_ops {
            let nodes = one(op);
            let (d, _) = eval(&sdf(&nodes), &pv);
            let n = normal_central(&sdf(&nodes), &pv, 0.01);
            for i in 0..LANES {
                assert!(!lane(d, i).is_nan(), "{op:?} at {:?}", p[i]);
                assert!(!lane(n.x, i).is_nan() && !lane(n.z, i).is_nan());
            }
        }
    }
    let mut o = [[0.0f32, 5.0, 20.0]; LANES];
    let mut d = [[0.3f32, 0.1, -1.0]; LANES];
    d[0] = [0.0; 3];
    d[1] = [f32::NAN, 0.0, 1.0];
    d[2] = [f32::INFINITY, 0.0, 0.0];
    o[3] = [f32::NAN; 3];
    let h = march(
        &s,
        &rays(&o, &d, 100.0),
        mask_all(),
        &MarchParams::default(),
    );
    for i in 0..4 {
        assert!(!lane_true(h.mask, i), "lane {i}");
        assert_eq!(lane(h.t, i), f32::INFINITY);
    }
    for i in 4..LANES {
        assert!(lane_true(h.mask, i));
        assert!(lane(h.t, i).is_finite());
    }
}
