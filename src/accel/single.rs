//! Single-ray traversal of the wide BVH: one ray against all of a node's children at once
//! (`slab_1xn`, SIMD across children), then against a whole leaf block (`mt_1xn` / `wt_1xn`,
//! SIMD across triangles).
//!
//! Closest hit (the "if-if"-free variant of Wald et al. 2008 "Getting rid of packets" and
//! Embree's BVHN single-ray intersector): at each node, hit leaf children are tested at once
//! (merged per block), hit inner children are pushed and sorted so the nearest entry distance
//! is on top; popped entries farther than the current closest hit are skipped. The slab ray's
//! tmax shrinks with every hit, so later boxes are culled by the kernel itself. Any hit: the
//! same walk, returning at the first triangle hit.
//!
//! `A` (has analytic shapes) adds analytic leaves, tested shape by shape with
//! `AnalyticSet::hit1` and the ray's current tmax; `A = false` compiles to the triangle-only walk.

use super::layout::TriBlock;
use super::{for_each_leaf_block, live, mask_of_bits, nearest_lane, Bvh, Entry1, Hit1, LeafRun};
use luch_kernels::lanes::{Ray1, RayLanes};
use luch_kernels::simd::{self as s, Vb, Vf};
use luch_kernels::slab::{slab_1xn, SlabRay1};
use luch_kernels::triangle::{mt_1xn, mt_packet, TriHit};
use luch_kernels::watertight::{wt_1xn, wt_packet, WtRay1};

/// A triangle test in the two shapes traversal needs.
pub trait Tester {
    /// Whether leaf hits go through the BVH's alpha masks (`super::alpha::Masked`).
    const MASKED: bool = false;
    /// Per-ray precomputation for the 1 × LANES test.
    fn new(r: &Ray1) -> Self;
    /// This ray against the block's slots `active`.
    fn block(&self, b: &TriBlock, active: Vb) -> TriHit;
    /// LANES rays against slot `j` of a block.
    fn packet(rays: &RayLanes, b: &TriBlock, j: usize, active: Vb) -> TriHit;
}

/// Möller–Trumbore; edges computed from the stored vertices (same roundings as precomputing).
pub struct Fast(RayLanes);

impl Tester for Fast {
    #[inline(always)]
    fn new(r: &Ray1) -> Self {
        Fast(RayLanes::splat(r))
    }

    #[inline(always)]
    fn block(&self, b: &TriBlock, active: Vb) -> TriHit {
        let v0 = b.v0();
        let e1 = b.v1() - v0;
        let e2 = b.v2() - v0;
        mt_1xn(&self.0, &v0, &e1, &e2, active)
    }

    #[inline(always)]
    fn packet(rays: &RayLanes, b: &TriBlock, j: usize, active: Vb) -> TriHit {
        let [v0, v1, v2] = b.tri(j);
        let e1 = [v1[0] - v0[0], v1[1] - v0[1], v1[2] - v0[2]];
        let e2 = [v2[0] - v0[0], v2[1] - v0[1], v2[2] - v0[2]];
        mt_packet(rays, v0, e1, e2, active)
    }
}

/// Watertight test (Woop, Benthin & Wald 2013).
pub struct Wt(WtRay1);

impl Tester for Wt {
    #[inline(always)]
    fn new(r: &Ray1) -> Self {
        Wt(WtRay1::new(r))
    }

    #[inline(always)]
    fn block(&self, b: &TriBlock, active: Vb) -> TriHit {
        wt_1xn(&self.0, &b.v0(), &b.v1(), &b.v2(), active)
    }

    #[inline(always)]
    fn packet(rays: &RayLanes, b: &TriBlock, j: usize, active: Vb) -> TriHit {
        let [v0, v1, v2] = b.tri(j);
        wt_packet(rays, v0, v1, v2, active)
    }
}

/// Closest hit of `ray` below inner node `root`, improving on `hit` (whose `t` must start at
/// the ray's tmax or at a closer hit already found). `stack` needs `bvh.stack_need` entries.
pub(crate) fn closest1<T: Tester, const A: bool>(
    bvh: &Bvh,
    root: u32,
    ray: &Ray1,
    hit: &mut Hit1,
    stack: &mut [Entry1],
) {
    if !live(ray) || hit.t.partial_cmp(&ray.tmin) != Some(std::cmp::Ordering::Greater) {
        return;
    }
    let mut sray = SlabRay1::new(ray);
    sray.tmax = Vf::splat(hit.t);
    let test = T::new(ray);
    stack[0] = (root, f32::NEG_INFINITY);
    let mut sp = 1;
    while sp > 0 {
        sp -= 1;
        let (r, tn) = stack[sp];
        if tn > hit.t {
            continue;
        }
        let node = &bvh.nodes[r as usize];
        super::count!(NODES);
        let (m, tnear) = slab_1xn(&sray, &node.lo(), &node.hi());
        let tnear = *tnear.as_array();
        let base = sp;
        let mut found = false;
        for_each_leaf_block::<A>(
            node,
            s::bits(m),
            |c, i| {
                stack[sp] = (c, tnear[i]);
                sp += 1;
            },
            |run| {
                match run {
                    LeafRun::Tris(b, lanes) => {
                        let blk = &bvh.blocks[b];
                        super::count!(LEAF_TESTS);
                        let mut h = test.block(blk, mask_of_bits(lanes));
                        if let (true, Some(a)) = (T::MASKED, &bvh.alpha) {
                            h.mask = a.filter_block(ray, blk, &h);
                        }
                        let closer = h.mask & h.t.simd_lt(Vf::splat(hit.t));
                        if let Some((l, t)) = nearest_lane(h.t, s::bits(closer)) {
                            *hit = Hit1 {
                                t,
                                prim: blk.prim[l],
                                u: s::lane(h.u, l),
                                v: s::lane(h.v, l),
                            };
                            found = true;
                        }
                    }
                    LeafRun::Shapes(run) => {
                        for &k in &bvh.aprims[run] {
                            // tmax = the closest hit so far: the kernel's open interval
                            // then only reports nearer hits.
                            let r = Ray1 {
                                tmax: hit.t,
                                ..*ray
                            };
                            if let Some((t, part)) = bvh.analytic.hit1(k, &r) {
                                *hit = Hit1 {
                                    t,
                                    prim: bvh.analytic_base + k,
                                    u: part as f32,
                                    v: 0.0,
                                };
                                found = true;
                            }
                        }
                    }
                }
                false
            },
        );
        if found {
            sray.tmax = Vf::splat(hit.t);
        }
        sort_far_first(&mut stack[base..sp]);
    }
}

/// Whether `ray` hits anything below inner node `root`.
pub(crate) fn any1<T: Tester, const A: bool>(
    bvh: &Bvh,
    root: u32,
    ray: &Ray1,
    stack: &mut [Entry1],
) -> bool {
    if !live(ray) {
        return false;
    }
    let sray = SlabRay1::new(ray);
    let test = T::new(ray);
    stack[0] = (root, f32::NEG_INFINITY);
    let mut sp = 1;
    while sp > 0 {
        sp -= 1;
        let node = &bvh.nodes[stack[sp].0 as usize];
        super::count!(NODES);
        let (m, tnear) = slab_1xn(&sray, &node.lo(), &node.hi());
        let tnear = *tnear.as_array();
        let base = sp;
        let hit = for_each_leaf_block::<A>(
            node,
            s::bits(m),
            |c, i| {
                stack[sp] = (c, tnear[i]);
                sp += 1;
            },
            |run| match run {
                LeafRun::Tris(b, lanes) => {
                    super::count!(LEAF_TESTS);
                    let blk = &bvh.blocks[b];
                    let mut h = test.block(blk, mask_of_bits(lanes));
                    if let (true, Some(a)) = (T::MASKED, &bvh.alpha) {
                        h.mask = a.filter_block(ray, blk, &h);
                    }
                    s::bits(h.mask) != 0
                }
                LeafRun::Shapes(run) => bvh.aprims[run]
                    .iter()
                    .any(|&k| bvh.analytic.hit1(k, ray).is_some()),
            },
        );
        if hit {
            return true;
        }
        sort_far_first(&mut stack[base..sp]);
    }
    false
}

/// Insertion sort by entry distance, farthest first, so the nearest child is popped next
/// (at most `branch` entries: insertion sort is the cheapest here).
#[inline(always)]
pub(crate) fn sort_far_first(e: &mut [Entry1]) {
    for i in 1..e.len() {
        let x = e[i];
        let mut j = i;
        while j > 0 && e[j - 1].1 < x.1 {
            e[j] = e[j - 1];
            j -= 1;
        }
        e[j] = x;
    }
}
