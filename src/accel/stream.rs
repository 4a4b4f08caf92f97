//! Single rays traversed several at a time: `IN_FLIGHT` walks per thread, one node visit each
//! in turn, with the next node of each walk prefetched as soon as it is known.
//!
//! Why: on scenes far larger than the caches (a million triangles is ~70 MB of nodes and
//! blocks), a single ray's walk is a chain of dependent loads — the next node's address is
//! known only when the current one has been tested — so one walk spends much of its time
//! waiting on memory (docs/accel-sweep.md, the knot-room profile). Interleaving independent
//! walks turns that chain into `IN_FLIGHT` chains whose fetches overlap: while one walk's next
//! node streams in, the core tests the others'. Each walk runs exactly the same
//! [`Closest::visit`] / [`Any::visit`] as `closest1` / `any1`, so every ray's hit is bit-identical
//! to single-ray traversal (tested in tests/traversal.rs).

use super::layout::{leaf_block, Node};
use super::single::{Any, Closest, Tester};
use super::{Bvh, Entry1, Hit1};
use luch_kernels::lanes::Ray1;

/// Walks interleaved per thread: enough to cover a DRAM fetch with the others' node visits,
/// few enough that their states (~740 B each at 16 lanes) and stacks stay in L1. 4, 8 and 16
/// measured on the knot room: 8 and 16 equal, 4 less (docs/accel-sweep.md).
pub(crate) const IN_FLIGHT: usize = 8;

/// Ask for every cache line of `x` (a node or a leaf block) without waiting for it.
#[inline(always)]
pub(crate) fn prefetch<X>(x: &X) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
        let p = x as *const X as *const i8;
        let mut off = 0;
        while off < std::mem::size_of::<X>() {
            // SAFETY: a prefetch never faults and reads nothing architecturally; the address
            // lies inside `x` (SSE, which has the instruction, is part of x86-64's baseline).
            unsafe { _mm_prefetch::<_MM_HINT_T0>(p.add(off)) };
            off += 64;
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = x;
}

/// A slot's next-node value while its walk waits for the leaf blocks it prefetched (no node
/// has this index: references with the top bit set are leaves).
const PROBED: u32 = u32::MAX;

/// Prefetch the blocks of node `r`'s triangle leaves `leaves` (bit i = child i), once per
/// block (a node's leaves usually share one).
#[inline(always)]
fn prefetch_leaves(bvh: &Bvh, r: u32, mut leaves: u32) {
    let node = node_of(bvh, r);
    let mut last = usize::MAX;
    while leaves != 0 {
        let i = leaves.trailing_zeros() as usize;
        leaves &= leaves - 1;
        let (b, _) = leaf_block(node.child[i]);
        if b != last {
            prefetch(&bvh.blocks[b]);
            last = b;
        }
    }
}

#[inline(always)]
fn node_of(bvh: &Bvh, r: u32) -> &Node {
    &bvh.nodes[r as usize]
}

/// One walk as the interleaving loop drives it: [`Closest`] and [`Any`] with their result.
pub(crate) trait Walk: Sized {
    /// What a walk produces (and, for closest hits, improves on).
    type Out: Copy;
    /// The walk of `ray` starting from `out`, or None when it cannot change `out`.
    fn begin(ray: &Ray1, out: Self::Out) -> Option<Self>;
    fn probe(&mut self, bvh: &Bvh, r: u32) -> u32;
    fn finish<const A: bool>(&mut self, bvh: &Bvh, stack: &mut [Entry1]) -> Option<u32>;
    fn out(&self) -> Self::Out;
}

impl<T: Tester> Walk for Closest<T> {
    type Out = Hit1;
    #[inline(always)]
    fn begin(ray: &Ray1, hit: Hit1) -> Option<Self> {
        Closest::new(ray, hit)
    }
    #[inline(always)]
    fn probe(&mut self, bvh: &Bvh, r: u32) -> u32 {
        Closest::probe(self, bvh, r)
    }
    #[inline(always)]
    fn finish<const A: bool>(&mut self, bvh: &Bvh, stack: &mut [Entry1]) -> Option<u32> {
        Closest::finish::<A>(self, bvh, stack)
    }
    #[inline(always)]
    fn out(&self) -> Hit1 {
        self.hit
    }
}

impl<T: Tester> Walk for Any<T> {
    type Out = bool;
    #[inline(always)]
    fn begin(ray: &Ray1, _: bool) -> Option<Self> {
        Any::new(ray)
    }
    #[inline(always)]
    fn probe(&mut self, bvh: &Bvh, r: u32) -> u32 {
        Any::probe(self, bvh, r)
    }
    #[inline(always)]
    fn finish<const A: bool>(&mut self, bvh: &Bvh, stack: &mut [Entry1]) -> Option<u32> {
        Any::finish::<A>(self, bvh, stack)
    }
    #[inline(always)]
    fn out(&self) -> bool {
        self.hit
    }
}

/// Walk `rays` below the root, `IN_FLIGHT` at a time: `outs[i]` is ray i's starting value
/// (for closest hits its tmax or a closer hit already found; for any hit false) and receives
/// its result. `stacks` holds `IN_FLIGHT` stacks of `bvh.stack_need` entries each.
pub(crate) fn stream<W: Walk, const A: bool>(
    bvh: &Bvh,
    rays: &[Ray1],
    outs: &mut [W::Out],
    stacks: &mut [Entry1],
) {
    debug_assert_eq!(rays.len(), outs.len());
    let need = stacks.len() / IN_FLIGHT;
    // A walk in flight: its state, the node it visits next, and its ray's index.
    let mut slots: [Option<(W, u32, usize)>; IN_FLIGHT] = std::array::from_fn(|_| None);
    let mut next = 0;
    let start = |next: &mut usize, outs: &[W::Out]| {
        while *next < rays.len() {
            let i = *next;
            *next += 1;
            if let Some(w) = W::begin(&rays[i], outs[i]) {
                return Some((w, 0u32, i));
            }
        }
        None
    };
    let mut running = 0;
    for s in slots.iter_mut() {
        *s = start(&mut next, outs);
        running += s.is_some() as usize;
    }
    while running > 0 {
        for (k, s) in slots.iter_mut().enumerate() {
            let Some((walk, r, i)) = s else { continue };
            let stack = &mut stacks[k * need..(k + 1) * need];
            // r: the node to probe next, or PROBED when the walk waits for its leaf blocks.
            if *r != PROBED {
                let leaves = walk.probe(bvh, *r);
                if leaves != 0 {
                    prefetch_leaves(bvh, *r, leaves);
                    *r = PROBED;
                    continue;
                }
            }
            match walk.finish::<A>(bvh, stack) {
                Some(n) => {
                    prefetch(node_of(bvh, n));
                    *r = n;
                }
                None => {
                    outs[*i] = walk.out();
                    *s = start(&mut next, outs);
                    running -= s.is_none() as usize;
                }
            }
        }
    }
}
