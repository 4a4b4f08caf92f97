//! Single-ray traversal of the wide BVH: one ray against all of a node's children at once
//! (`slab_1xn`, SIMD across children), then against a whole leaf block (`mt_1xn` / `wt_1xn_rows`,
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

use super::layout::{Node, TriBlock, ANALYTIC_BIT, LEAF_BIT};
use super::{for_each_leaf_block, live, mask_of_bits, nearest_lane, Bvh, Entry1, Hit1, LeafRun};
use luch_kernels::lanes::{Ray1, RayLanes};
use luch_kernels::simd::{self as s, Vb, Vf, Vu, LANES};
use luch_kernels::slab::{slab_1xn, SlabRay1};
use luch_kernels::triangle::{mt_1xn, mt_packet, TriHit};
use luch_kernels::watertight::{wt_1xn_rows, wt_packet, WtRay1};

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
        wt_1xn_rows(&self.0, &b.v0, &b.v1, &b.v2, active)
    }

    #[inline(always)]
    fn packet(rays: &RayLanes, b: &TriBlock, j: usize, active: Vb) -> TriHit {
        let [v0, v1, v2] = b.tri(j);
        wt_packet(rays, v0, v1, v2, active)
    }
}

/// One ray's closest-hit walk between node visits, as a value: `closest1` runs one of these
/// to the end, `stream` interleaves several so that one ray's node fetch overlaps the others'
/// work. Both run the same `visit`, so a ray gets the same hit either way (bit for bit).
pub(crate) struct Closest<T> {
    sray: SlabRay1,
    test: T,
    ray: Ray1,
    /// The closest hit so far (starts at the ray's tmax or a hit already found).
    pub hit: Hit1,
    /// Entries of this ray's stack in use.
    sp: usize,
    /// The node probed last, which of its children the ray hit, and where it enters them.
    node: u32,
    bits: u32,
    tnear: [f32; LANES],
}

impl<T: Tester> Closest<T> {
    /// The walk of `ray` improving on `hit`, or None when the ray cannot improve on it
    /// (empty or NaN interval, or `hit.t` not beyond tmin).
    #[inline(always)]
    pub fn new(ray: &Ray1, hit: Hit1) -> Option<Self> {
        if !live(ray) || hit.t.partial_cmp(&ray.tmin) != Some(std::cmp::Ordering::Greater) {
            return None;
        }
        let mut sray = SlabRay1::new(ray);
        sray.tmax = Vf::splat(hit.t);
        Some(Self {
            sray,
            test: T::new(ray),
            ray: *ray,
            hit,
            sp: 0,
            node: 0,
            bits: 0,
            tnear: [0.0; LANES],
        })
    }

    /// Visit inner node `r`: test its hit leaves (merged per block), push its hit inner
    /// children nearest on top, and return the next node to visit (entries farther than the
    /// closest hit skipped), or None when the walk is over.
    #[inline(always)]
    pub fn visit<const A: bool>(&mut self, bvh: &Bvh, r: u32, stack: &mut [Entry1]) -> Option<u32> {
        self.probe(bvh, r);
        self.finish::<A>(bvh, stack)
    }

    /// First half of a visit: test the ray against node `r`'s child boxes. Returns the
    /// triangle blocks `finish` will read (bit i: child i is a hit triangle leaf), so that an
    /// interleaving caller can prefetch them first.
    #[inline(always)]
    pub fn probe(&mut self, bvh: &Bvh, r: u32) -> u32 {
        let node = &bvh.nodes[r as usize];
        super::count!(NODES);
        let (m, tnear) = slab_1xn(&self.sray, &node.lo(), &node.hi());
        self.node = r;
        self.bits = s::bits(m);
        self.tnear = *tnear.as_array();
        self.bits & leaf_bits(node)
    }

    /// Second half of a visit (after `probe`): test the hit leaves, push the hit inner
    /// children nearest on top, and return the next node to visit (entries farther than the
    /// closest hit skipped), or None when the walk is over.
    #[inline(always)]
    pub fn finish<const A: bool>(&mut self, bvh: &Bvh, stack: &mut [Entry1]) -> Option<u32> {
        let node = &bvh.nodes[self.node as usize];
        let (m, tnear) = (self.bits, &self.tnear);
        let base = self.sp;
        let mut sp = self.sp;
        let mut found = false;
        let (hit, test, ray) = (&mut self.hit, &self.test, &self.ray);
        for_each_leaf_block::<A>(
            node,
            m,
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
            self.sray.tmax = Vf::splat(self.hit.t);
        }
        sort_far_first(&mut stack[base..sp]);
        while sp > 0 {
            sp -= 1;
            let (r, tn) = stack[sp];
            if tn > self.hit.t {
                continue;
            }
            self.sp = sp;
            return Some(r);
        }
        self.sp = 0;
        None
    }
}

/// Closest hit of `ray` below inner node `root`, improving on `hit` (whose `t` must start at
/// the ray's tmax or at a closer hit already found). `stack` needs `bvh.stack_need` entries.
#[inline]
pub(crate) fn closest1<T: Tester, const A: bool>(
    bvh: &Bvh,
    root: u32,
    ray: &Ray1,
    hit: &mut Hit1,
    stack: &mut [Entry1],
) {
    let Some(mut walk) = Closest::<T>::new(ray, *hit) else {
        return;
    };
    let mut r = root;
    while let Some(next) = walk.visit::<A>(bvh, r, stack) {
        r = next;
    }
    *hit = walk.hit;
}

/// One ray's any-hit walk between node visits (see [`Closest`]).
pub(crate) struct Any<T> {
    sray: SlabRay1,
    test: T,
    ray: Ray1,
    /// Set when the walk found a hit.
    pub hit: bool,
    sp: usize,
    /// As in [`Closest`].
    node: u32,
    bits: u32,
    tnear: [f32; LANES],
}

impl<T: Tester> Any<T> {
    /// The walk of `ray`, or None when its interval is empty (it hits nothing).
    #[inline(always)]
    pub fn new(ray: &Ray1) -> Option<Self> {
        if !live(ray) {
            return None;
        }
        Some(Self {
            sray: SlabRay1::new(ray),
            test: T::new(ray),
            ray: *ray,
            hit: false,
            sp: 0,
            node: 0,
            bits: 0,
            tnear: [0.0; LANES],
        })
    }

    /// Visit inner node `r`: test its hit leaves, stopping at the first hit; push its hit
    /// inner children nearest on top and return the next node, or None when the walk is over
    /// (`hit` says how).
    #[inline(always)]
    pub fn visit<const A: bool>(&mut self, bvh: &Bvh, r: u32, stack: &mut [Entry1]) -> Option<u32> {
        self.probe(bvh, r);
        self.finish::<A>(bvh, stack)
    }

    /// As [`Closest::probe`].
    #[inline(always)]
    pub fn probe(&mut self, bvh: &Bvh, r: u32) -> u32 {
        let node = &bvh.nodes[r as usize];
        super::count!(NODES);
        let (m, tnear) = slab_1xn(&self.sray, &node.lo(), &node.hi());
        self.node = r;
        self.bits = s::bits(m);
        self.tnear = *tnear.as_array();
        self.bits & leaf_bits(node)
    }

    /// As [`Closest::finish`], stopping at the first hit.
    #[inline(always)]
    pub fn finish<const A: bool>(&mut self, bvh: &Bvh, stack: &mut [Entry1]) -> Option<u32> {
        let node = &bvh.nodes[self.node as usize];
        let (m, tnear) = (self.bits, &self.tnear);
        let base = self.sp;
        let mut sp = self.sp;
        let (test, ray) = (&self.test, &self.ray);
        let hit = for_each_leaf_block::<A>(
            node,
            m,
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
            self.hit = true;
            self.sp = 0;
            return None;
        }
        sort_far_first(&mut stack[base..sp]);
        if sp == 0 {
            self.sp = 0;
            return None;
        }
        self.sp = sp - 1;
        Some(stack[sp - 1].0)
    }
}

/// Whether `ray` hits anything below inner node `root`.
#[inline]
pub(crate) fn any1<T: Tester, const A: bool>(
    bvh: &Bvh,
    root: u32,
    ray: &Ray1,
    stack: &mut [Entry1],
) -> bool {
    let Some(mut walk) = Any::<T>::new(ray) else {
        return false;
    };
    let mut r = root;
    while let Some(next) = walk.visit::<A>(bvh, r, stack) {
        r = next;
    }
    walk.hit
}

/// Bit i set when child i of `node` is a triangle leaf (not an inner node, an analytic leaf
/// or an empty slot, which has both leaf bits set).
#[inline(always)]
pub(crate) fn leaf_bits(node: &Node) -> u32 {
    let c = Vu::new(node.child);
    let kind = c & Vu::splat(LEAF_BIT | ANALYTIC_BIT);
    s::bits(s::mask_f(kind.simd_eq(Vu::splat(LEAF_BIT))))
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
