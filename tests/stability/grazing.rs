//! The price of the watertight kernel's conservative t test (watertight.rs, `t_error_bound`):
//! a hit is kept if t > Δt ≈ Z_m·3e_E/|det|, and e_E (the edge functions' error bound) grows
//! with the vertices' distance D along the ray (f32 positions relative to a far origin are
//! known to ~u·D), while |det| shrinks with the cosine to the plane. So for a triangle seen
//! nearly edge-on from far away f32 cannot certify t > 0 although the exact ray hits it; such
//! hits go to the f64 certification (`t_positive_f64`). This case checks that it keeps them.
//!
//! Cases: well-shaped triangles (equilateral, circumradius s = 2^-5 … 2^5, random orientation
//! and place within 10 s of the origin), rays aimed at interior points (barycentric weights
//! ≥ 0.1) from D = ratio·s away, at cos θ to the plane; 2,000 rays per (ratio, cos). Expected
//! (exact, `tri_exact`): every ray hits. Counted: misses of the watertight and MT kernels.
//! The remaining misses come from the f32 edge functions (at cos ≲ u·D/s the rounded
//! projected triangle is all rounding noise: MT misses there too), not from the t test.
//! Without the f64 certification the t test alone missed from cos ≈ 20·u·ratio on (12,650
//! misses here, 2,424 of case 8's 50,000 far-corner rays). Asserted: no watertight miss where
//! cos ≥ 2000·u·ratio, and none for ratio ≤ 100.

use crate::common::*;
use luch_kernels::lanes::Ray1;
use luch_kernels::reference::triangle::tri_exact;
use luch_kernels::triangle::mt_scalar;
use luch_kernels::watertight::wt_scalar;

#[test]
fn conservative_t_far_grazing_misses() {
    let mut g = SplitMix(0x6772_617a_6531);
    let ratios: [f64; 6] = [1e0, 1e1, 1e2, 1e3, 1e4, 1e5];
    let coses: [f64; 5] = [0.3, 1e-1, 1e-2, 1e-3, 1e-4];
    let mut total = 0usize;
    for &ratio in &ratios {
        let mut line = format!("conservative t | D/s {ratio:>6.0e} | misses of 2000, wt (MT):");
        for &cos in &coses {
            let (mut n, mut wt_miss, mut mt_miss) = (0usize, 0usize, 0usize);
            while n < 2000 {
                let s = 2f64.powi(g.range(-5.0, 5.0) as i32);
                let c = add([0.0; 3], g.unit(), 10.0 * s * g.f());
                let nrm = g.unit();
                let t1 = norm(cross(nrm, g.unit()));
                let t2 = cross(nrm, t1);
                let v: [[f32; 3]; 3] = core::array::from_fn(|k| {
                    let a = k as f64 * core::f64::consts::TAU / 3.0;
                    f32v(add(add(c, t1, s * a.cos()), t2, s * a.sin()))
                });
                let w: [f64; 3] = core::array::from_fn(|_| g.range(0.1, 1.0));
                let ws = w[0] + w[1] + w[2];
                let aim: [f64; 3] =
                    core::array::from_fn(|k| (0..3).map(|q| w[q] / ws * v[q][k] as f64).sum());
                let tin = norm(add(
                    add([0.0; 3], t1, g.range(-1.0, 1.0)),
                    t2,
                    g.range(-1.0, 1.0),
                ));
                let side = if g.chance(0.5) { 1.0 } else { -1.0 };
                let dir = add(tin.map(|x| x * (1.0 - cos * cos).sqrt()), nrm, side * cos);
                let o = f32v(add(aim, dir, -ratio * s));
                let d = normalize32(f32v(dir));
                let ex = tri_exact(o, d, &[v[0]], &[v[1]], &[v[2]]);
                if !ex.hits_forward() || ex.on_boundary() {
                    continue;
                }
                n += 1;
                let r = Ray1 {
                    o,
                    d,
                    tmin: 0.0,
                    tmax: f32::INFINITY,
                };
                wt_miss += wt_scalar(&r, v[0], v[1], v[2]).is_none() as usize;
                mt_miss +=
                    mt_scalar(&r, v[0], sub32(v[1], v[0]), sub32(v[2], v[0])).is_none() as usize;
            }
            line += &format!(" cos {cos:e}: {wt_miss} ({mt_miss});");
            total += wt_miss;
            if cos >= 2000.0 * U * ratio || ratio <= 100.0 {
                assert_eq!(wt_miss, 0, "ratio {ratio:e}, cos {cos:e}");
            }
        }
        println!("{line}");
    }
    println!("conservative t | total watertight misses of exact hits: {total}");
}
