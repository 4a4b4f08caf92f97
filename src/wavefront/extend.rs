//! Stage `compact_paths` (and its twin for shadow rays): routing. Rows whose `path` is
//! `NO_PATH` are dropped and the rest are packed, in order, into a dense queue — no holes, no
//! dead lanes for the next intersect stage. Order is kept so that the wave is the same
//! computation whatever its size.
//!
//! Packing goes LANES rows at a time: the live rows of a group are found from one mask
//! (`to_bitmask`), a fully live group is copied as whole vectors, and a partial one row by row
//! over its set bits only.

use super::paths::{PathRows, ShadowQueue};
use super::shade::NO_PATH;
use crate::ray::queue::RayQueue;
use luch_kernels::simd::{load_u, mask_f, Vu, LANES};

/// One bit per live row (`path != NO_PATH`) of the group starting at `base`.
#[inline(always)]
fn live_bits(path: &[u32], base: usize) -> u32 {
    mask_f(load_u(&path[base..]).simd_ne(Vu::splat(NO_PATH))).to_bitmask()
}

/// Copy rows of `cols` (pairs of from/to columns) for every set bit of `bits`, packing them
/// from `k` on; returns the new k.
macro_rules! pack_group {
    ($bits:expr, $base:expr, $k:expr, [$(($from:expr, $to:expr)),* $(,)?]) => {{
        let (bits, base, k): (u32, usize, usize) = ($bits, $base, $k);
        if bits == ((1u64 << LANES) - 1) as u32 {
            $( $to[k..k + LANES].copy_from_slice(&$from[base..base + LANES]); )*
            k + LANES
        } else {
            let mut b = bits;
            let mut k = k;
            while b != 0 {
                let i = base + b.trailing_zeros() as usize;
                b &= b - 1;
                $( $to[k] = $from[i]; )*
                k += 1;
            }
            k
        }
    }};
}

/// Pack the live rows of `from` (path != NO_PATH) and their path rows into `to`/`to_rows`;
/// returns how many. `carry_eta`: also the `eta2` column (only scenes with dielectrics use
/// it). `carry_cone`: also the ray cone's columns (`cone_w`, `cone_g`: only with cones).
pub fn compact_paths(
    from: &RayQueue,
    from_rows: &PathRows,
    to: &mut RayQueue,
    to_rows: &mut PathRows,
    carry_eta: bool,
    carry_cone: bool,
) -> usize {
    let n = from.len();
    // k <= base, so a whole-group copy at k stays inside the padded length of n.
    to.set_len(n);
    to_rows.set_len(n);
    let mut k = 0;
    for base in (0..n).step_by(LANES) {
        let bits = live_bits(&from.path, base);
        if carry_eta {
            // Same bits, base and k as the main copy below, so the rows land together.
            pack_group!(bits, base, k, [(from_rows.eta2, to_rows.eta2)]);
        }
        if carry_cone {
            pack_group!(
                bits,
                base,
                k,
                [
                    (from_rows.cone_w, to_rows.cone_w),
                    (from_rows.cone_g, to_rows.cone_g)
                ]
            );
        }
        k = pack_group!(
            bits,
            base,
            k,
            [
                (from.ox, to.ox),
                (from.oy, to.oy),
                (from.oz, to.oz),
                (from.dx, to.dx),
                (from.dy, to.dy),
                (from.dz, to.dz),
                (from.tmin, to.tmin),
                (from.tmax, to.tmax),
                (from.path, to.path),
                (from_rows.tr, to_rows.tr),
                (from_rows.tg, to_rows.tg),
                (from_rows.tb, to_rows.tb),
                (from_rows.depth, to_rows.depth),
                (from_rows.last_pdf, to_rows.last_pdf),
                (from_rows.rng, to_rows.rng),
            ]
        );
    }
    to.set_len(k);
    to_rows.set_len(k);
    k
}

/// Pack the real shadow rays of `from` into `to`, payload with them; returns how many.
pub fn compact_shadow_rays(from: &ShadowQueue, to: &mut ShadowQueue) -> usize {
    let n = from.len();
    to.set_len(n);
    let (fr, fp) = (&from.rays, &from.payload);
    let mut k = 0;
    for base in (0..n).step_by(LANES) {
        let bits = live_bits(&fr.path, base);
        let (tr, tp) = (&mut to.rays, &mut to.payload);
        k = pack_group!(
            bits,
            base,
            k,
            [
                (fr.ox, tr.ox),
                (fr.oy, tr.oy),
                (fr.oz, tr.oz),
                (fr.dx, tr.dx),
                (fr.dy, tr.dy),
                (fr.dz, tr.dz),
                (fr.tmin, tr.tmin),
                (fr.tmax, tr.tmax),
                (fr.path, tr.path),
                (fp.cr, tp.cr),
                (fp.cg, tp.cg),
                (fp.cb, tp.cb),
            ]
        );
    }
    to.set_len(k);
    k
}
