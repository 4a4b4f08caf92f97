//! Case 8: sliver triangles (aspect ratio 1e6) and the far corner of a very large mesh.
//!
//! Both are watertightness questions with an exact answer, checked against every triangle:
//! * Slivers: a quad [0, L] × [0, L·1e-6] split along its diagonal into two triangles of aspect
//!   ratio 1e6, in a coordinate plane (axes permuted and signs flipped, both exact), at L from
//!   1e-3 to 1e3 and offsets up to 1e3·L. Rays aimed at points of the shared diagonal (x, y = x/1e6
//!   rounded: off the diagonal by at most ulp(y) ≪ the quad's width there) along nearly normal
//!   directions (±1 on the normal axis, components ≤ 1e-3 L… sideways: the f32 origin's rounding
//!   moves the crossing by ≤ u·|o| along the long side, and by ≤ ulp(y)-sized amounts across).
//!   Expected: every ray hits one of the two triangles, at t = |o_n - plane| / |d_n| (exact in
//!   f64).
//! * Far corner: the 16 × 16-cell corner patch (cells of size 1, two triangles each) at
//!   (1e5 - 16 … 1e5)² of a 2e5-wide ground mesh, seen from its centre 1e4 above it. Rays aimed
//!   at the vertices and edges of the inner 8 × 8 cells: the f32 direction's rounding moves
//!   the crossing by ≤ ~4u·1.4e5/0.07 ≈ 0.05 cells, so the exact ray hits the patch.

use crate::common::*;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::simd::{lane, mask_first, Vf, LANES};
use luch_kernels::triangle::mt_1xn;
use luch_kernels::watertight::{wt_1xn, WtRay1};

/// Nearest hit t over all triangles (as LANES-blocks) for both kernels: (watertight, MT).
fn nearest(tris: &[[[f32; 3]; 3]], r: &Ray1) -> (Option<f32>, Option<f32>) {
    let wr = WtRay1::new(r);
    let rl = RayLanes::splat(r);
    let (mut wt, mut mt) = (None::<f32>, None::<f32>);
    for chunk in tris.chunks(LANES) {
        let col = |k: usize, e: bool| {
            let p: [[f32; 3]; LANES] = core::array::from_fn(|i| {
                let t = chunk[i.min(chunk.len() - 1)];
                if e {
                    sub32(t[k], t[0])
                } else {
                    t[k]
                }
            });
            V3::new(
                Vf::new(p.map(|x| x[0])),
                Vf::new(p.map(|x| x[1])),
                Vf::new(p.map(|x| x[2])),
            )
        };
        let act = mask_first(chunk.len());
        let w = wt_1xn(&wr, &col(0, false), &col(1, false), &col(2, false), act);
        let m = mt_1xn(&rl, &col(0, false), &col(1, true), &col(2, true), act);
        for i in 0..LANES {
            if (w.mask.to_bitmask() >> i) & 1 == 1 {
                wt = Some(wt.map_or(lane(w.t, i), |x| x.min(lane(w.t, i))));
            }
            if (m.mask.to_bitmask() >> i) & 1 == 1 {
                mt = Some(mt.map_or(lane(m.t, i), |x| x.min(lane(m.t, i))));
            }
        }
    }
    (wt, mt)
}

#[derive(Default)]
struct Tally {
    rays: usize,
    wt_miss: usize,
    mt_miss: usize,
    wt_rel: f64,
    mt_rel: f64,
}

impl Tally {
    fn add(&mut self, (wt, mt): (Option<f32>, Option<f32>), t_ref: f64) {
        self.rays += 1;
        match wt {
            None => self.wt_miss += 1,
            Some(t) => self.wt_rel = self.wt_rel.max((t as f64 - t_ref).abs() / t_ref),
        }
        match mt {
            None => self.mt_miss += 1,
            Some(t) => self.mt_rel = self.mt_rel.max((t as f64 - t_ref).abs() / t_ref),
        }
    }
    fn print(&self, name: &str) {
        println!(
            "case 8 | {name:40} | {} rays | misses: watertight {}, MT {} | max rel t error \
             (vs exact plane t): watertight {:.2e}, MT {:.2e}",
            self.rays, self.wt_miss, self.mt_miss, self.wt_rel, self.mt_rel
        );
    }
}

#[test]
fn case8_sliver_triangles_aspect_1e6() {
    let mut g = SplitMix(0x5eed_0008);
    let mut all = Tally::default();
    for _ in 0..2_000 {
        let l = g.log(-3.0, 3.0);
        let h = l * 1e-6;
        let ax = g.below(3);
        let ay = (ax + 1 + g.below(2)) % 3;
        let an = 3 - ax - ay;
        let (sx, sy) = (
            if g.chance(0.5) { 1.0 } else { -1.0 },
            if g.chance(0.5) { 1.0 } else { -1.0 },
        );
        // Far offsets along the long side and the normal; across the short side (width h) an
        // offset would round the quad away (ulp(1e3 L) ≫ h).
        let mut c = f32v([
            g.range(-1e3, 1e3) * l,
            g.range(-1e3, 1e3) * l,
            g.range(-1e3, 1e3) * l,
        ]);
        c[ay] = (g.range(-10.0, 10.0) * h) as f32;
        // Point (x, y) of the quad in 3-D (the normal coordinate is c[an]).
        let at = |x: f64, y: f64| -> [f32; 3] {
            let mut p = c;
            p[ax] = (c[ax] as f64 + sx * x) as f32;
            p[ay] = (c[ay] as f64 + sy * y) as f32;
            p
        };
        let (p00, p10, p11, p01) = (at(0.0, 0.0), at(l, 0.0), at(l, h), at(0.0, h));
        let tris = [[p00, p10, p11], [p00, p11, p01]];
        for _ in 0..LANES * 2 {
            let s = g.range(0.05, 0.95);
            let target = at(s * l, s * h);
            // The rounded quad: recompute where the target sits relative to the f32 corners.
            let up = if g.chance(0.5) { 1.0 } else { -1.0 };
            let z0 = l * g.log(-2.0, 1.0);
            let mut d = [0f32; 3];
            d[an] = -up as f32;
            d[ax] = (g.range(-1e-3, 1e-3)) as f32;
            d[ay] = (g.range(-1e-9, 1e-9)) as f32;
            let mut o = target;
            o[an] = (c[an] as f64 + up * z0) as f32;
            o[ax] = (target[ax] as f64 - d[ax] as f64 * z0) as f32;
            o[ay] = (target[ay] as f64 - d[ay] as f64 * z0) as f32;
            // Is the exact crossing inside the f32 quad? Its short side spans [p00, p01] in ay.
            let t_ref = ((o[an] as f64 - c[an] as f64) / d[an] as f64).abs();
            let cx = o[ay] as f64 + d[ay] as f64 * t_ref;
            let lo = (p00[ay] as f64).min(p01[ay] as f64);
            let hi = (p00[ay] as f64).max(p01[ay] as f64);
            assert!(
                cx > lo && cx < hi,
                "test construction: crossing off the quad"
            );
            let r = Ray1 {
                o,
                d,
                tmin: 0.0,
                tmax: f32::INFINITY,
            };
            all.add(nearest(&tris, &r), t_ref);
        }
    }
    all.print("slivers 1e6:1, rays at the shared diagonal");
    assert_eq!(all.wt_miss, 0);
}

#[test]
fn case8_far_corner_of_a_large_mesh() {
    let mut g = SplitMix(0x5eed_0088);
    let (n, x0) = (16usize, 1e5 - 16.0);
    let vid = |i: usize, j: usize| [(x0 + i as f64) as f32, (x0 + j as f64) as f32, 0.0f32];
    let mut tris = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (a, b, c, d) = (vid(i, j), vid(i + 1, j), vid(i + 1, j + 1), vid(i, j + 1));
            // Alternate the diagonal so vertices are shared by 4, 6 or 8 triangles.
            if (i + j) % 2 == 0 {
                tris.extend([[a, b, c], [a, c, d]]);
            } else {
                tris.extend([[a, b, d], [b, c, d]]);
            }
        }
    }
    let mut all = Tally::default();
    for _ in 0..50_000 {
        let (i, j) = (4 + g.below(9), 4 + g.below(9));
        let target = match g.below(3) {
            0 => vid(i, j),
            1 => f32v([x0 + i as f64 + g.f(), x0 + j as f64, 0.0]),
            // A cell centre (a point of a cell's diagonal).
            _ => f32v([x0 + i as f64 + 0.5, x0 + j as f64 + 0.5, 0.0]),
        };
        let o = f32v([g.range(-10.0, 10.0), g.range(-10.0, 10.0), 1e4]);
        let d = normalize32(sub32(target, o));
        let t_ref = -(o[2] as f64) / d[2] as f64;
        let r = Ray1 {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        };
        all.add(nearest(&tris, &r), t_ref);
    }
    all.print("far corner (1e5, 1e5) of a 2e5 mesh");
    assert_eq!(all.wt_miss, 0);
}
