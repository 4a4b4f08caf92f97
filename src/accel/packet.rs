//! Packet traversal: LANES rays against one child box at a time (`slab_packet`) with an active
//! mask, leaves tested one triangle against all lanes (`mt_packet` / `wt_packet`), and the
//! hybrid fallback of Benthin, Wald, Woop, Ernst & Mark 2012 ("Combining single and packet-ray
//! tracing for arbitrary ray distributions on the Intel MIC architecture") as in Embree's hybrid
//! kernels: when a popped subtree has at most `packet_threshold` active lanes, each of them
//! finishes that subtree with single-ray traversal.
//!
//! Changed from the paper: the stack holds each lane's entry distance (NaN where the lane
//! missed the box), so a popped entry's active lanes are those whose entry is nearer than their
//! current closest hit; children are visited nearest-first by the smallest entry distance over
//! the lanes that hit them. Hit leaves are tested at once, before the inner children are pushed.
//!
//! `A` (has analytic shapes) adds analytic leaves: each shape of the run is tested against the
//! leaf's hit lanes with `AnalyticSet::hit_packet` (rays in local space, tmax = each lane's
//! closest hit so far); `A = false` compiles to the triangle-only walk.

use super::layout::{analytic_run, is_analytic, is_leaf, leaf_block, EMPTY};
use super::single::{any1, closest1, Tester};
use super::{ray_of, Bvh, Entry1, EntryP, Hit1};
use crate::ray::queue::NO_HIT;
use luch_kernels::lanes::RayLanes;
use luch_kernels::simd::{self as s, Vb, Vf, Vu, LANES};
use luch_kernels::slab::{slab_packet, SlabRays};

/// Closest hits of LANES rays, as lanes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HitLanes {
    pub t: Vf,
    pub prim: Vu,
    pub u: Vf,
    pub v: Vf,
}

impl HitLanes {
    pub fn none() -> Self {
        Self {
            t: Vf::splat(f32::INFINITY),
            prim: Vu::splat(NO_HIT),
            u: Vf::splat(0.0),
            v: Vf::splat(0.0),
        }
    }

    /// Put a single-ray result (hit or miss) in lane `l`.
    pub fn set(&mut self, l: usize, h: &Hit1) {
        if h.prim == NO_HIT {
            return;
        }
        let m = super::mask_of_bits(1 << l);
        self.t = m.select(Vf::splat(h.t), self.t);
        self.prim = s::mask_u(m).select(Vu::splat(h.prim), self.prim);
        self.u = m.select(Vf::splat(h.u), self.u);
        self.v = m.select(Vf::splat(h.v), self.v);
    }

    /// Write as many lanes as the slices hold (up to LANES).
    pub fn store(&self, t: &mut [f32], prim: &mut [u32], u: &mut [f32], v: &mut [f32]) {
        let k = t.len().min(LANES);
        t[..k].copy_from_slice(&self.t.as_array()[..k]);
        prim[..k].copy_from_slice(&self.prim.as_array()[..k]);
        u[..k].copy_from_slice(&self.u.as_array()[..k]);
        v[..k].copy_from_slice(&self.v.as_array()[..k]);
    }
}

const NAN: f32 = f32::NAN;

/// Smallest entry distance over the lanes `b`.
#[inline(always)]
fn min_over(t: Vf, b: u32) -> f32 {
    let a = t.as_array();
    let mut bits = b;
    let mut m = f32::INFINITY;
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        m = m.min(a[i]);
    }
    m
}

/// Farthest first by key (nearest popped next): stack entries of packets and of octant groups.
#[inline(always)]
pub(crate) fn sort_far_first_p<E: Copy>(e: &mut [E], keys: &mut [f32]) {
    for i in 1..e.len() {
        let (x, k) = (e[i], keys[i]);
        let mut j = i;
        while j > 0 && keys[j - 1] < k {
            e[j] = e[j - 1];
            keys[j] = keys[j - 1];
            j -= 1;
        }
        e[j] = x;
        keys[j] = k;
    }
}

/// Closest hits of the lanes `active` of `rays` (the others are left as they are in `out`).
pub(crate) fn closest_packet<T: Tester, const A: bool>(
    bvh: &Bvh,
    rays: &RayLanes,
    active: Vb,
    out: &mut HitLanes,
    stack: &mut [EntryP],
    stack1: &mut [Entry1],
) {
    let threshold = bvh.packet_threshold();
    let neg_inf = Vf::splat(f32::NEG_INFINITY);
    // Inactive lanes get tmax = -inf: no kernel reports anything for them.
    let mut best = active.select(rays.tmax, neg_inf);
    let mut r = *rays;
    r.tmax = best;
    let mut sr = SlabRays::new(&r);
    let mut prim = Vu::splat(NO_HIT);
    let (mut u, mut v) = (Vf::splat(0.0), Vf::splat(0.0));
    let mut keys = [0f32; LANES];
    stack[0] = EntryP {
        r: 0,
        t: active.select(neg_inf, Vf::splat(NAN)),
    };
    let mut sp = 1;
    while sp > 0 {
        sp -= 1;
        let e = stack[sp];
        let act = e.t.simd_lt(best) & active;
        let ab = s::bits(act);
        if ab == 0 {
            continue;
        }
        if (ab.count_ones() as usize) <= threshold {
            // Hybrid: the few remaining lanes finish this subtree one at a time.
            super::count!(FALLBACKS);
            let mut b = ab;
            while b != 0 {
                let l = b.trailing_zeros() as usize;
                b &= b - 1;
                let ray = ray_of(&r, l);
                let mut h = Hit1 {
                    t: s::lane(best, l),
                    prim: s::lane_u(prim, l),
                    u: s::lane(u, l),
                    v: s::lane(v, l),
                };
                closest1::<T, A>(bvh, e.r, &ray, &mut h, stack1);
                let m = super::mask_of_bits(1 << l);
                best = m.select(Vf::splat(h.t), best);
                prim = s::mask_u(m).select(Vu::splat(h.prim), prim);
                u = m.select(Vf::splat(h.u), u);
                v = m.select(Vf::splat(h.v), v);
            }
            r.tmax = best;
            sr.tmax = best;
            continue;
        }
        let node = &bvh.nodes[e.r as usize];
        super::count!(PACKET_NODES);
        let base = sp;
        for i in 0..LANES {
            let c = node.child[i];
            if c == EMPTY {
                // Children fill slots from 0: the first empty slot ends the node.
                break;
            }
            let (lo, hi) = node.child_box(i);
            let (hm, tn) = slab_packet(&sr, lo, hi, act);
            let hm = hm & act;
            let hb = s::bits(hm);
            if hb == 0 {
                continue;
            }
            if A && is_leaf(c) && is_analytic(c) {
                for &k in &bvh.aprims[analytic_run(c)] {
                    let h = bvh.analytic.hit_packet(k, &r, hm);
                    let closer = h.mask & h.t.simd_lt(best) & hm;
                    if s::bits(closer) != 0 {
                        best = closer.select(h.t, best);
                        prim = s::mask_u(closer).select(Vu::splat(bvh.analytic_base + k), prim);
                        u = closer.select(s::u_as_i(h.part).round_float(), u);
                        v = closer.select(Vf::splat(0.0), v);
                        r.tmax = best;
                    }
                }
                sr.tmax = best;
            } else if is_leaf(c) {
                let (bi, mut lanes) = leaf_block(c);
                let blk = &bvh.blocks[bi];
                while lanes != 0 {
                    let j = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    super::count!(PACKET_TRI_TESTS);
                    let mut h = T::packet(&r, blk, j, hm);
                    if let (true, Some(a)) = (T::MASKED, &bvh.alpha) {
                        h.mask = a.filter_lanes(&r, blk.prim[j], h.u, h.v, h.mask & hm);
                    }
                    let closer = h.mask & h.t.simd_lt(best) & hm;
                    if s::bits(closer) != 0 {
                        best = closer.select(h.t, best);
                        prim = s::mask_u(closer).select(Vu::splat(blk.prim[j]), prim);
                        u = closer.select(h.u, u);
                        v = closer.select(h.v, v);
                        r.tmax = best;
                    }
                }
                sr.tmax = best;
            } else {
                keys[sp - base] = min_over(tn, hb);
                stack[sp] = EntryP {
                    r: c,
                    t: hm.select(tn, Vf::splat(NAN)),
                };
                sp += 1;
            }
        }
        sort_far_first_p(&mut stack[base..sp], &mut keys[..sp - base]);
    }
    let hit = s::mask_f(prim.simd_ne(Vu::splat(NO_HIT))) & active;
    out.t = hit.select(best, out.t);
    out.prim = s::mask_u(hit).select(prim, out.prim);
    out.u = hit.select(u, out.u);
    out.v = hit.select(v, out.v);
}

/// Any-hit for the lanes `active` of `rays`: bit l set when lane l hits something.
pub(crate) fn any_packet<T: Tester, const A: bool>(
    bvh: &Bvh,
    rays: &RayLanes,
    active: Vb,
    stack: &mut [EntryP],
    stack1: &mut [Entry1],
) -> u32 {
    let threshold = bvh.packet_threshold();
    let r = *rays;
    let sr = SlabRays::new(&r);
    let all = s::bits(active);
    let mut occ = 0u32;
    let mut keys = [0f32; LANES];
    stack[0] = EntryP {
        r: 0,
        t: active.select(Vf::splat(f32::NEG_INFINITY), Vf::splat(NAN)),
    };
    let mut sp = 1;
    while sp > 0 && occ != all {
        sp -= 1;
        let e = stack[sp];
        // Non-NaN entry = the lane hit this box; occluded lanes are done.
        let ab = s::bits(e.t.simd_eq(e.t) & active) & !occ;
        if ab == 0 {
            continue;
        }
        if (ab.count_ones() as usize) <= threshold {
            let mut b = ab;
            while b != 0 {
                let l = b.trailing_zeros() as usize;
                b &= b - 1;
                if any1::<T, A>(bvh, e.r, &ray_of(&r, l), stack1) {
                    occ |= 1 << l;
                }
            }
            continue;
        }
        let act = super::mask_of_bits(ab);
        let node = &bvh.nodes[e.r as usize];
        super::count!(PACKET_NODES);
        let base = sp;
        for i in 0..LANES {
            let c = node.child[i];
            if c == EMPTY {
                break;
            }
            let (lo, hi) = node.child_box(i);
            let (hm, tn) = slab_packet(&sr, lo, hi, act);
            let hb = s::bits(hm & act) & !occ;
            if hb == 0 {
                continue;
            }
            let hm = super::mask_of_bits(hb);
            if A && is_leaf(c) && is_analytic(c) {
                let mut live = hm;
                for &k in &bvh.aprims[analytic_run(c)] {
                    let hit = s::bits(bvh.analytic.hit_packet(k, &r, live).mask & live);
                    if hit != 0 {
                        occ |= hit;
                        live = super::mask_of_bits(s::bits(live) & !hit);
                        if s::bits(live) == 0 {
                            break;
                        }
                    }
                }
            } else if is_leaf(c) {
                let (bi, mut lanes) = leaf_block(c);
                let blk = &bvh.blocks[bi];
                let mut live = hm;
                while lanes != 0 {
                    let j = lanes.trailing_zeros() as usize;
                    lanes &= lanes - 1;
                    super::count!(PACKET_TRI_TESTS);
                    let mut h = T::packet(&r, blk, j, live);
                    if let (true, Some(a)) = (T::MASKED, &bvh.alpha) {
                        h.mask = a.filter_lanes(&r, blk.prim[j], h.u, h.v, h.mask & live);
                    }
                    let hit = s::bits(h.mask & live);
                    if hit != 0 {
                        occ |= hit;
                        live = super::mask_of_bits(s::bits(live) & !hit);
                        if s::bits(live) == 0 {
                            break;
                        }
                    }
                }
            } else {
                keys[sp - base] = min_over(tn, hb);
                stack[sp] = EntryP {
                    r: c,
                    t: hm.select(tn, Vf::splat(NAN)),
                };
                sp += 1;
            }
        }
        sort_far_first_p(&mut stack[base..sp], &mut keys[..sp - base]);
    }
    occ & all
}
