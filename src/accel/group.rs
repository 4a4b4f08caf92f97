//! Ray groups: up to [`GROUP`] rays whose directions share an octant walk the tree together,
//! one node fetch serving all of them. At each node every active ray of the group is tested
//! against all children (`slab_1xn`, one ray × LANES boxes, as single-ray traversal does) and
//! each child collects the mask of rays that hit it; the walk descends into one hit child with
//! its mask and pushes the others with theirs. Hit triangle leaves are tested at once, per ray,
//! merged per block (the ray's hit leaves in one block cost one 1 × LANES test).
//!
//! Why: a single ray's walk pays a node's memory latency for itself alone; rays that start
//! close together and point the same way (shadow rays towards one light, a bounce off one
//! surface) pass through largely the same nodes, so a group pays each fetch once. This is the
//! ray-stream traversal of Tsakok ("Faster incoherent rays: multi-BVH ray stream tracing",
//! HPG 2009) and of Embree 3's incoherent occlusion streams (`rtcOccluded1M`, which sorts rays
//! into octants and walks up to 32 of one octant with per-node ray masks); the masks here are
//! a u32 per child, accumulated with one vector OR per ray.
//!
//! Exactness: every ray sees exactly the box and triangle tests single-ray traversal gives it
//! (the same kernels on the same values), and a ray leaves the walk only when a triangle test
//! reports a hit, so each ray's answer is the one `any1` gives, bit for bit (tested in
//! tests/traversal.rs through `Traversal::ALL`). Only the order of the visits differs.

use super::layout::{analytic_run, is_analytic, is_leaf, leaf_block, Node, EMPTY};
use super::packet::sort_far_first_p;
use super::single::{leaf_bits, Tester};
use super::{live, mask_of_bits, nearest_lane, ray_of, Bvh, Hit1};
use crate::ray::queue::NO_HIT;
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::simd::{self as s, Vf, Vu, LANES};
use luch_kernels::slab::{octant_of, slab_1xn_octant, OctantBoxes, SlabRay1};

/// Rays per group: a u32 mask each (Embree's incoherent streams use 32 as well).
pub(crate) const GROUP: usize = 32;

/// One member of a group: what the slab test needs, kept as scalars (splatted at each node
/// visit: broadcasts from L1 instead of 256 bytes of splatted rows per ray), the ray's
/// prepared triangle test, and (closest hits) the nearest hit so far, whose distance is the
/// slab test's tmax.
struct Member<T> {
    o: [f32; 3],
    inv_d: [f32; 3],
    tmin: f32,
    tmax: f32,
    test: T,
    ray: Ray1,
    hit: Hit1,
}

impl<T: Tester> Member<T> {
    #[inline(always)]
    fn new(ray: &Ray1, hit: Hit1) -> Self {
        // The same reciprocals SlabRay1::new computes (true divisions).
        Self {
            o: ray.o,
            inv_d: [1.0 / ray.d[0], 1.0 / ray.d[1], 1.0 / ray.d[2]],
            tmin: ray.tmin,
            tmax: hit.t,
            test: T::new(ray),
            ray: *ray,
            hit,
        }
    }

    #[inline(always)]
    fn slab(&self) -> SlabRay1 {
        SlabRay1 {
            o: V3::splat(self.o),
            inv_d: V3::splat(self.inv_d),
            tmin: Vf::splat(self.tmin),
            tmax: Vf::splat(self.tmax),
        }
    }
}

/// The octant a ray is grouped by: bit a set when its reciprocal direction's component a is
/// negative, the per-axis choice the slab test makes ([`octant_of`]).
#[inline(always)]
pub(crate) fn octant(d: &[f32; 3]) -> usize {
    let n = octant_of([1.0 / d[0], 1.0 / d[1], 1.0 / d[2]]);
    n[0] as usize | (n[1] as usize) << 1 | (n[2] as usize) << 2
}

/// Walk the group `members` (bit i of `todo`: member i takes part; all of one [`octant`]).
/// Any hit (`CLOSEST = false`): a member leaves `todo` at its first hit, and the returned mask
/// is the members that hit something. Closest hit: each member's `hit` (and slab tmax) shrinks
/// with every nearer hit; returns 0. `stack` needs `bvh.stack_need` entries.
fn walk<T: Tester, const A: bool, const CLOSEST: bool>(
    bvh: &Bvh,
    members: &mut [Member<T>; GROUP],
    mut todo: u32,
    neg: [bool; 3],
    stack: &mut [(u32, u32, f32)],
) -> u32 {
    let all = todo;
    let mut keys = [0f32; LANES];
    stack[0] = (0, todo, f32::NEG_INFINITY);
    let mut sp = 1;
    while sp > 0 && todo != 0 {
        sp -= 1;
        let (mut r, mut m, key) = stack[sp];
        m &= todo;
        if CLOSEST {
            // Drop the rays whose nearest hit is already nearer than any ray's entry here.
            let mut b = m;
            while b != 0 {
                let i = b.trailing_zeros() as usize;
                b &= b - 1;
                if key > members[i].tmax {
                    m &= !(1 << i);
                }
            }
        }
        while m != 0 {
            let node = &bvh.nodes[r as usize];
            super::count!(NODES);
            let boxes = OctantBoxes::new(&node.lo(), &node.hi(), neg);
            // Bit i of lane c: ray i hits child c; lane c of `near`: the nearest entry into
            // child c over the rays that hit it (the kernel gives +inf where a ray misses).
            let mut acc = Vu::splat(0);
            let mut near = Vf::splat(f32::INFINITY);
            let mut bits = m;
            while bits != 0 {
                let i = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let (hit, t) = slab_1xn_octant(&members[i].slab(), &boxes);
                acc |= s::mask_u(hit) & Vu::splat(1 << i);
                near = near.fast_min(t);
            }
            // Children hit by some ray, split by kind with lane ops (empty slots never hit:
            // their boxes are empty).
            let hit_any = s::bits(s::mask_f(acc.simd_ne(Vu::splat(0))));
            if hit_any == 0 {
                break;
            }
            let near = near.to_array();
            let masks = acc.to_array();
            let tri_leaves = leaf_bits(node);
            let leaves = hit_any & tri_leaves;
            let mut inner = 0u32;
            let mut other = hit_any & !tri_leaves;
            while other != 0 {
                let c = other.trailing_zeros() as usize;
                other &= other - 1;
                let ch = node.child[c];
                if !is_leaf(ch) {
                    inner |= 1 << c;
                } else if A && is_analytic(ch) && ch != EMPTY {
                    let mut b = masks[c] & todo;
                    while b != 0 {
                        let i = b.trailing_zeros() as usize;
                        b &= b - 1;
                        let mb = &mut members[i];
                        for &k in &bvh.aprims[analytic_run(ch)] {
                            if CLOSEST {
                                // tmax = the closest hit so far, as in single::Closest.
                                let ray = Ray1 {
                                    tmax: mb.hit.t,
                                    ..mb.ray
                                };
                                if let Some((t, part)) = bvh.analytic.hit1(k, &ray) {
                                    mb.hit = Hit1 {
                                        t,
                                        prim: bvh.analytic_base + k,
                                        u: part as f32,
                                        v: 0.0,
                                    };
                                    mb.tmax = t;
                                }
                            } else if bvh.analytic.hit1(k, &mb.ray).is_some() {
                                todo &= !(1 << i);
                                break;
                            }
                        }
                    }
                }
            }
            if leaves != 0 {
                todo &= !test_leaves::<T, CLOSEST>(bvh, node, &masks, leaves, todo, members);
            }
            // Push the hit inner children farthest first, then descend into the nearest.
            let base = sp;
            let mut b = inner;
            while b != 0 {
                let c = b.trailing_zeros() as usize;
                b &= b - 1;
                let cm = masks[c] & todo;
                if cm != 0 {
                    keys[sp - base] = near[c];
                    stack[sp] = (node.child[c], cm, near[c]);
                    sp += 1;
                }
            }
            if sp == base {
                break;
            }
            sort_far_first_p(&mut stack[base..sp], &mut keys[..sp - base]);
            sp -= 1;
            (r, m, _) = stack[sp];
        }
    }
    if CLOSEST {
        0
    } else {
        all & !todo
    }
}

/// Test the triangle leaves `leaves` (bit c: child c) of `node` for the rays of `todo` that
/// hit them (`masks[c]`), each ray once per block against the union of its hit leaves' slots
/// there (as `for_each_leaf_block` merges them for a single ray). Any hit: returns the rays
/// that hit something. Closest hit: updates each ray's nearest hit exactly as
/// `single::Closest` does, returns 0.
#[inline(always)]
fn test_leaves<T: Tester, const CLOSEST: bool>(
    bvh: &Bvh,
    node: &Node,
    masks: &[u32; LANES],
    leaves: u32,
    todo: u32,
    members: &mut [Member<T>; GROUP],
) -> u32 {
    let mut hit = 0u32;
    let mut left = leaves;
    while left != 0 {
        // The block of the first leaf left, and every leaf of the node in that block.
        let c0 = left.trailing_zeros() as usize;
        let (b, _) = leaf_block(node.child[c0]);
        let mut same = 0u32;
        let mut rays = 0u32;
        let mut l = left;
        while l != 0 {
            let c = l.trailing_zeros() as usize;
            l &= l - 1;
            if leaf_block(node.child[c]).0 == b {
                same |= 1 << c;
                rays |= masks[c];
            }
        }
        left &= !same;
        let blk = &bvh.blocks[b];
        let mut rb = rays & todo & !hit;
        while rb != 0 {
            let i = rb.trailing_zeros() as usize;
            rb &= rb - 1;
            let mut lanes = 0u32;
            let mut q = same;
            while q != 0 {
                let c = q.trailing_zeros() as usize;
                q &= q - 1;
                if masks[c] & (1 << i) != 0 {
                    lanes |= leaf_block(node.child[c]).1;
                }
            }
            super::count!(LEAF_TESTS);
            let mb = &mut members[i];
            let mut h = mb.test.block(blk, mask_of_bits(lanes));
            if let (true, Some(a)) = (T::MASKED, &bvh.alpha) {
                h.mask = a.filter_block(&mb.ray, blk, &h);
            }
            if CLOSEST {
                let closer = h.mask & h.t.simd_lt(Vf::splat(mb.hit.t));
                if let Some((l, t)) = nearest_lane(h.t, s::bits(closer)) {
                    mb.hit = Hit1 {
                        t,
                        prim: blk.prim[l],
                        u: s::lane(h.u, l),
                        v: s::lane(h.v, l),
                    };
                    mb.tmax = t;
                }
            } else if s::bits(h.mask) != 0 {
                hit |= 1 << i;
            }
        }
    }
    hit
}

/// Where a group walk's answers go.
pub(crate) trait Sink {
    /// Closest hits (else any hit).
    const CLOSEST: bool;
    /// Ray `i`'s answer: occluded (any hit) or its nearest hit (closest; `prim` is `NO_HIT`
    /// when the walk found nothing nearer than the hit it started from).
    fn put(&mut self, i: usize, occluded: bool, hit: &Hit1);
}

/// Any-hit answers: 1 where occluded (entries of rays that are not are left as they are).
pub(crate) struct Occluded<'a>(pub &'a mut [u8]);

impl Sink for Occluded<'_> {
    const CLOSEST: bool = false;
    #[inline(always)]
    fn put(&mut self, i: usize, occluded: bool, _: &Hit1) {
        if occluded {
            self.0[i] = 1;
        }
    }
}

/// Closest-hit answers, written where the walk found a hit.
pub(crate) struct Hits<'a> {
    pub t: &'a mut [f32],
    pub prim: &'a mut [u32],
    pub u: &'a mut [f32],
    pub v: &'a mut [f32],
}

impl Sink for Hits<'_> {
    const CLOSEST: bool = true;
    #[inline(always)]
    fn put(&mut self, i: usize, _: bool, h: &Hit1) {
        if h.prim != NO_HIT {
            (self.t[i], self.prim[i], self.u[i], self.v[i]) = (h.t, h.prim, h.u, h.v);
        }
    }
}

/// Rays waiting for a group walk, one bin per octant (Embree's incoherent streams gather the
/// same way): a bin is walked as soon as it holds [`GROUP`] rays, the rest when the caller's
/// batch ends, so groups are full wherever the batch has rays to fill them. One per task chunk;
/// the walk's members and stack are kept here between walks.
pub(crate) struct Bins<T> {
    len: [usize; 8],
    idx: [[u32; GROUP]; 8],
    ray: [[Ray1; GROUP]; 8],
    hit: [[Hit1; GROUP]; 8],
    members: [Member<T>; GROUP],
    stack: Vec<(u32, u32, f32)>,
}

impl<T: Tester> Bins<T> {
    pub(crate) fn new(bvh: &Bvh) -> Self {
        let none = super::NO_RAY;
        Self {
            len: [0; 8],
            idx: [[0; GROUP]; 8],
            ray: [[none; GROUP]; 8],
            hit: [[Hit1::none(0.0); GROUP]; 8],
            members: std::array::from_fn(|_| Member::new(&none, Hit1::none(0.0))),
            stack: vec![(0, 0, 0.0); bvh.stack_need.max(1)],
        }
    }

    /// Add ray `ray` (closest hits: improving on `hit`, whose `t` is the ray's tmax or a nearer
    /// hit already found), whose answer goes to `sink` as ray `i`; walks its bin when that fills.
    #[inline]
    pub(crate) fn push<const A: bool, S: Sink>(
        &mut self,
        bvh: &Bvh,
        i: usize,
        ray: Ray1,
        hit: Hit1,
        sink: &mut S,
    ) {
        let k = octant(&ray.d);
        let n = self.len[k];
        self.idx[k][n] = i as u32;
        self.ray[k][n] = ray;
        self.hit[k][n] = hit;
        self.len[k] = n + 1;
        if n + 1 == GROUP {
            self.walk::<A, S>(bvh, k, sink);
        }
    }

    /// Add the lanes `lanes` (bit l) of the LANES rays `rl` that start at index `g` of the
    /// caller's batch (closest hits: from no hit), and walk every bin when `last` (the batch's
    /// final group).
    #[inline]
    pub(crate) fn push_lanes<const A: bool, S: Sink>(
        &mut self,
        bvh: &Bvh,
        g: usize,
        rl: &RayLanes,
        mut lanes: u32,
        last: bool,
        sink: &mut S,
    ) {
        while lanes != 0 {
            let l = lanes.trailing_zeros() as usize;
            lanes &= lanes - 1;
            let r = ray_of(rl, l);
            self.push::<A, S>(bvh, g + l, r, Hit1::none(r.tmax), sink);
        }
        if last {
            self.flush::<A, S>(bvh, sink);
        }
    }

    /// Walk every bin that holds rays.
    pub(crate) fn flush<const A: bool, S: Sink>(&mut self, bvh: &Bvh, sink: &mut S) {
        for k in 0..8 {
            if self.len[k] > 0 {
                self.walk::<A, S>(bvh, k, sink);
            }
        }
    }

    fn walk<const A: bool, S: Sink>(&mut self, bvh: &Bvh, k: usize, sink: &mut S) {
        let n = self.len[k];
        self.len[k] = 0;
        if bvh.nodes.is_empty() {
            return;
        }
        // The walks' start conditions of single::Closest::new and single::Any::new.
        let mut todo = 0u32;
        for j in 0..n {
            let (r, h) = (&self.ray[k][j], &self.hit[k][j]);
            if live(r)
                && (!S::CLOSEST || h.t.partial_cmp(&r.tmin) == Some(std::cmp::Ordering::Greater))
            {
                self.members[j] = Member::new(r, *h);
                todo |= 1 << j;
            }
        }
        if todo == 0 {
            return;
        }
        let neg = [k & 1 != 0, k & 2 != 0, k & 4 != 0];
        let (members, stack) = (&mut self.members, &mut self.stack[..]);
        let hit = if S::CLOSEST {
            walk::<T, A, true>(bvh, members, todo, neg, stack)
        } else {
            walk::<T, A, false>(bvh, members, todo, neg, stack)
        };
        let mut b = todo;
        while b != 0 {
            let j = b.trailing_zeros() as usize;
            b &= b - 1;
            sink.put(
                self.idx[k][j] as usize,
                hit & (1 << j) != 0,
                &self.members[j].hit,
            );
        }
    }
}
