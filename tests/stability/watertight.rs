//! Case 1, watertightness (kernel level): rays aimed exactly at shared edges and shared
//! vertices of closed meshes, from inside and from outside, against every triangle of the mesh
//! (no acceleration structure: nothing can hide a leak or cause one).
//!
//! Expected (exact): every ray hits at least one triangle. From inside the exact ray must leave
//! the closed mesh; from outside the exact segment (0, 1] ends strictly inside, so it must cross
//! the surface (see `common::aimed_ray`). The watertight kernel (Woop, Benthin & Wald 2013)
//! guarantees this for any f32 input — no rounding tolerance applies, so zero misses is asserted,
//! for unit-length directions (as the renderer uses) and for the raw `target - origin` ones.
//! Möller–Trumbore has no such guarantee: its misses are counted and reported, not asserted.

use crate::common::*;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::simd::{mask_first, LANES};
use luch_kernels::triangle::mt_1xn;
use luch_kernels::watertight::{wt_1xn, WtRay1};

/// SoA leaf blocks of LANES triangles: (v0, v1, v2, e1, e2) and the active mask's length.
struct Blocks {
    v: Vec<[V3; 5]>,
    n: Vec<usize>,
}

fn blocks(m: &Mesh) -> Blocks {
    let nt = m.tri.len();
    let nb = nt.div_ceil(LANES);
    let col = |b: usize, f: &dyn Fn([usize; 3]) -> [f32; 3]| {
        let a: [[f32; 3]; LANES] = core::array::from_fn(|i| f(m.tri[(b * LANES + i).min(nt - 1)]));
        V3::new(
            luch_kernels::simd::Vf::new(a.map(|p| p[0])),
            luch_kernels::simd::Vf::new(a.map(|p| p[1])),
            luch_kernels::simd::Vf::new(a.map(|p| p[2])),
        )
    };
    Blocks {
        v: (0..nb)
            .map(|b| {
                [
                    col(b, &|t| m.v[t[0]]),
                    col(b, &|t| m.v[t[1]]),
                    col(b, &|t| m.v[t[2]]),
                    col(b, &|t| sub32(m.v[t[1]], m.v[t[0]])),
                    col(b, &|t| sub32(m.v[t[2]], m.v[t[0]])),
                ]
            })
            .collect(),
        n: (0..nb).map(|b| (nt - b * LANES).min(LANES)).collect(),
    }
}

fn wt_hits(bl: &Blocks, r: &Ray1) -> bool {
    let wr = WtRay1::new(r);
    bl.v.iter()
        .zip(&bl.n)
        .any(|(b, &n)| wt_1xn(&wr, &b[0], &b[1], &b[2], mask_first(n)).mask.any())
}

fn mt_hits(bl: &Blocks, r: &Ray1) -> bool {
    let rl = RayLanes::splat(r);
    bl.v.iter()
        .zip(&bl.n)
        .any(|(b, &n)| mt_1xn(&rl, &b[0], &b[3], &b[4], mask_first(n)).mask.any())
}

/// Misses per kernel and direction convention, split by origin inside / outside.
#[derive(Default, Clone, Copy)]
pub struct Leaks {
    pub rays: usize,
    pub inside: usize,
    pub wt_unit: usize,
    pub wt_raw: usize,
    pub mt_unit: usize,
    pub mt_raw: usize,
    pub mt_unit_inside: usize,
}

fn shoot(m: &Mesh, n: usize, g: &mut SplitMix) -> Leaks {
    let bl = blocks(m);
    let edges = m.edges();
    let mut lk = Leaks::default();
    for _ in 0..n {
        let (o, d, tmax, inside) = aimed_ray(m, &edges, g);
        let raw = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax,
        };
        // As a renderer does: unit direction, t rescaled by the length.
        let l = len(f64v(d));
        let unit = Ray1 {
            o,
            d: normalize32(d),
            tmin: 0.0,
            tmax: (tmax as f64 * l) as f32,
        };
        lk.rays += 1;
        lk.inside += inside as usize;
        lk.wt_unit += !wt_hits(&bl, &unit) as usize;
        lk.wt_raw += !wt_hits(&bl, &raw) as usize;
        let mu = !mt_hits(&bl, &unit);
        lk.mt_unit += mu as usize;
        lk.mt_unit_inside += (mu && inside) as usize;
        lk.mt_raw += !mt_hits(&bl, &raw) as usize;
    }
    lk
}

#[test]
fn case1_watertight_closed_meshes_edges_and_vertices() {
    let mut g = SplitMix(0x5eed_0001);
    let meshes = [
        (icosphere(2, 1.0, [0.0; 3]), 250_000),
        (icosphere(2, 37.0, [331.7, -170.3, 90.1]), 150_000),
        (cube(1.0, [0.0; 3]), 200_000),
        (cube(1e3, [5e3, -2.5e3, 1.25e3]), 100_000),
        (fan64(1.0, [0.0; 3]), 200_000),
        (fan64(0.01, [0.37, -1.91, 2.03]), 100_000),
    ];
    let mut tot = Leaks::default();
    for (m, n) in &meshes {
        let lk = shoot(m, *n, &mut g);
        println!(
            "case 1 | {:48} | {:>7} rays ({} inside) | misses: watertight unit-d {}, raw-d {} | \
             MT unit-d {} ({} from inside), raw-d {}",
            m.name,
            lk.rays,
            lk.inside,
            lk.wt_unit,
            lk.wt_raw,
            lk.mt_unit,
            lk.mt_unit_inside,
            lk.mt_raw
        );
        tot.rays += lk.rays;
        tot.inside += lk.inside;
        tot.wt_unit += lk.wt_unit;
        tot.wt_raw += lk.wt_raw;
        tot.mt_unit += lk.mt_unit;
        tot.mt_unit_inside += lk.mt_unit_inside;
        tot.mt_raw += lk.mt_raw;
    }
    println!(
        "case 1 | TOTAL (LANES = {LANES}) | {} rays ({} inside) | misses: watertight unit-d {}, \
         raw-d {} | MT unit-d {} ({} from inside), raw-d {} (MT: reported only)",
        tot.rays, tot.inside, tot.wt_unit, tot.wt_raw, tot.mt_unit, tot.mt_unit_inside, tot.mt_raw
    );
    assert!(tot.rays >= 1_000_000);
    assert!(tot.inside > tot.rays / 3 && tot.inside < tot.rays * 2 / 3);
    assert_eq!(tot.wt_unit, 0, "watertight kernel leaked (unit directions)");
    assert_eq!(tot.wt_raw, 0, "watertight kernel leaked (raw directions)");
}
