//! The flattened wide-BVH layout the traversal reads.
//!
//! * [`Node`]: up to `BRANCH` (≤ LANES) children with their boxes stored SoA, one LANES-wide row
//!   per bound component, so one `slab_1xn` call tests a ray against every child. Rows are
//!   always LANES wide whatever the build's `branch` (unused slots hold empty boxes and
//!   [`EMPTY`]); `branch` only changes how far the binary tree is collapsed.
//! * [`TriBlock`]: LANES triangle slots, v0, v1, v2 stored SoA (a row per component), plus the
//!   input-order primitive id of each slot. The edges e1 = v1 - v0, e2 = v2 - v0 that
//!   Möller–Trumbore wants are computed at the test (6 lane subtractions per block, the same
//!   IEEE roundings as precomputing them), so one copy of the vertices serves both the fast and
//!   the watertight test: 40 bytes per slot.
//! * A leaf is a run of `count` ≤ LANES consecutive slots inside one block; several leaves
//!   (typically the leaf children of one node) share a block, so a node's hit leaves cost one
//!   1 × LANES triangle test per block, not one per leaf.
//! * An analytic leaf ([`ANALYTIC_BIT`]) is a run of ≤ LANES shape indices in `Bvh::aprims`;
//!   an obvhs leaf holding both triangles and shapes becomes two sibling leaves.

use luch_kernels::lanes::V3;
use luch_kernels::simd::{Vf, LANES};

/// A child slot that holds nothing.
pub const EMPTY: u32 = u32::MAX;

/// Set on a child reference that is a leaf.
pub const LEAF_BIT: u32 = 1 << 31;

/// Set (with [`LEAF_BIT`]) on a leaf of analytic shapes: a run of `count` entries of
/// `Bvh::aprims` (shape indices) instead of triangle slots. Triangle leaves never have it set
/// (their slot index is at most [`MAX_SLOT`]), so triangle-only traversal decodes them as
/// before and never looks at this bit.
pub const ANALYTIC_BIT: u32 = 1 << 30;

/// Bits of a leaf reference holding `count - 1` (so a leaf holds 1..=16 triangles).
const COUNT_BITS: u32 = 4;

/// Largest triangle-slot (or analytic-run) index a leaf reference can name (26 bits: 67M
/// slots, i.e. meshes up to about 60M triangles at typical slot use).
pub const MAX_SLOT: u32 = (ANALYTIC_BIT >> COUNT_BITS) - 1;

const _: () = assert!(LANES <= 1 << COUNT_BITS, "leaf count field too narrow");

/// A wide BVH node: child boxes SoA, one LANES row per component.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct Node {
    pub bmin: [[f32; LANES]; 3],
    pub bmax: [[f32; LANES]; 3],
    /// Child references: an inner node index, a leaf (`LEAF_BIT | slot << 4 | count - 1`), or
    /// [`EMPTY`].
    pub child: [u32; LANES],
}

impl Node {
    /// A node with every slot empty: boxes with bmin = +inf > bmax = -inf, which the slab
    /// kernels reject explicitly; traversal also skips slots whose child is [`EMPTY`].
    pub fn empty() -> Self {
        Self {
            bmin: [[f32::INFINITY; LANES]; 3],
            bmax: [[f32::NEG_INFINITY; LANES]; 3],
            child: [EMPTY; LANES],
        }
    }

    /// The children's lower corners as lanes.
    #[inline(always)]
    pub fn lo(&self) -> V3 {
        V3::new(
            Vf::new(self.bmin[0]),
            Vf::new(self.bmin[1]),
            Vf::new(self.bmin[2]),
        )
    }

    /// The children's upper corners as lanes.
    #[inline(always)]
    pub fn hi(&self) -> V3 {
        V3::new(
            Vf::new(self.bmax[0]),
            Vf::new(self.bmax[1]),
            Vf::new(self.bmax[2]),
        )
    }

    /// Bit i set when slot i holds a child.
    pub fn occupied_bits(&self) -> u32 {
        let mut b = 0;
        for (i, &c) in self.child.iter().enumerate() {
            if c != EMPTY {
                b |= 1 << i;
            }
        }
        b
    }

    /// Child i's box as scalars (for packet traversal).
    #[inline(always)]
    pub fn child_box(&self, i: usize) -> ([f32; 3], [f32; 3]) {
        (
            [self.bmin[0][i], self.bmin[1][i], self.bmin[2][i]],
            [self.bmax[0][i], self.bmax[1][i], self.bmax[2][i]],
        )
    }
}

/// LANES triangle slots, SoA.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct TriBlock {
    pub v0: [[f32; LANES]; 3],
    pub v1: [[f32; LANES]; 3],
    pub v2: [[f32; LANES]; 3],
    /// Input-order triangle index of each slot (`u32::MAX` for unused slots).
    pub prim: [u32; LANES],
}

impl TriBlock {
    /// A block of unused slots: zero-area triangles at the origin (every test rejects them,
    /// and traversal never activates their lanes anyway).
    pub fn empty() -> Self {
        Self {
            v0: [[0.0; LANES]; 3],
            v1: [[0.0; LANES]; 3],
            v2: [[0.0; LANES]; 3],
            prim: [u32::MAX; LANES],
        }
    }

    #[inline(always)]
    pub fn v0(&self) -> V3 {
        row3(&self.v0)
    }

    #[inline(always)]
    pub fn v1(&self) -> V3 {
        row3(&self.v1)
    }

    #[inline(always)]
    pub fn v2(&self) -> V3 {
        row3(&self.v2)
    }

    /// Slot j's vertices as scalars (for packet traversal).
    #[inline(always)]
    pub fn tri(&self, j: usize) -> [[f32; 3]; 3] {
        [
            [self.v0[0][j], self.v0[1][j], self.v0[2][j]],
            [self.v1[0][j], self.v1[1][j], self.v1[2][j]],
            [self.v2[0][j], self.v2[1][j], self.v2[2][j]],
        ]
    }
}

#[inline(always)]
fn row3(r: &[[f32; LANES]; 3]) -> V3 {
    V3::new(Vf::new(r[0]), Vf::new(r[1]), Vf::new(r[2]))
}

/// Encode a leaf of `count` (1..=LANES) slots starting at global slot `first`.
#[inline]
pub fn leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=LANES as u32).contains(&count));
    assert!(
        first <= MAX_SLOT,
        "mesh too large for the leaf reference encoding"
    );
    LEAF_BIT | (first << COUNT_BITS) | (count - 1)
}

/// Encode a leaf of `count` (1..=LANES) analytic shapes: `Bvh::aprims[first..first + count]`.
#[inline]
pub fn analytic_leaf_ref(first: u32, count: u32) -> u32 {
    debug_assert!((1..=LANES as u32).contains(&count));
    assert!(
        first <= MAX_SLOT,
        "too many analytic shapes for the leaf reference encoding"
    );
    LEAF_BIT | ANALYTIC_BIT | (first << COUNT_BITS) | (count - 1)
}

/// Whether a leaf reference names analytic shapes (only meaningful when `is_leaf`).
#[inline(always)]
pub fn is_analytic(r: u32) -> bool {
    r & ANALYTIC_BIT != 0
}

/// An analytic leaf reference's range of `Bvh::aprims`.
#[inline(always)]
pub fn analytic_run(r: u32) -> std::ops::Range<usize> {
    let first = ((r & !(LEAF_BIT | ANALYTIC_BIT)) >> COUNT_BITS) as usize;
    let count = (r & ((1 << COUNT_BITS) - 1)) as usize + 1;
    first..first + count
}

/// Whether a child reference is a leaf.
#[inline(always)]
pub fn is_leaf(r: u32) -> bool {
    r & LEAF_BIT != 0
}

/// A leaf reference's (block index, lane bits of its slots in that block).
#[inline(always)]
pub fn leaf_block(r: u32) -> (usize, u32) {
    let first = (r & !LEAF_BIT) >> COUNT_BITS;
    let count = (r & ((1 << COUNT_BITS) - 1)) + 1;
    let block = first as usize / LANES;
    let off = first % LANES as u32;
    // count + off ≤ LANES ≤ 16, so the shift cannot overflow a u32.
    let bits = (((1u64 << count) - 1) << off) as u32;
    (block, bits)
}
