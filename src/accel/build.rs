//! Build: obvhs's PLOC binary BVH (Meister & Bittner 2018, with parallel reinsertion, Meister &
//! Bittner 2021), then a flattening pass that collapses it into `branch`-wide nodes and packs
//! the leaves' triangles into LANES-slot blocks.
//!
//! Collapse rule (the usual greedy one, e.g. Wald et al. 2008 "Getting rid of packets", Pinto
//! 2010 for BVH2 → BVHn): a wide node starts with the binary node's two children and repeatedly
//! opens the inner child of largest surface area until it has `branch` children or only leaves
//! remain. Leaf children keep obvhs's leaves (≤ `leaf` triangles each, set through
//! `max_prims_per_leaf`). Leaf packing: the leaf children of one node go into one block when
//! they fit together (so traversal tests them with one 1 × LANES call), else each leaf goes
//! into the current block if it fits or starts a new one. A leaf never straddles blocks.

use super::layout::{leaf_ref, Node, TriBlock, EMPTY};
use super::{BuildOptions, BuildStats, Bvh, Preset};
use crate::scene::mesh::triangle_area_is_zero;
use glam::Vec3A;
use luch_kernels::simd::LANES;
use obvhs::bvh2::builder::build_bvh2_from_tris;
use obvhs::bvh2::Bvh2;
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use std::time::{Duration, Instant};

impl Preset {
    /// obvhs's preset of the same name.
    pub fn params(self) -> BvhBuildParams {
        match self {
            Preset::FastestBuild => BvhBuildParams::fastest_build(),
            Preset::VeryFastBuild => BvhBuildParams::very_fast_build(),
            Preset::FastBuild => BvhBuildParams::fast_build(),
            Preset::MediumBuild => BvhBuildParams::medium_build(),
            Preset::SlowBuild => BvhBuildParams::slow_build(),
            Preset::VerySlowBuild => BvhBuildParams::very_slow_build(),
        }
    }
}

/// Build the flattened wide BVH over the triangles `i` with `keep(i)`.
pub(super) fn build(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    keep: impl Fn(usize) -> bool,
    opts: &BuildOptions,
) -> (Bvh, BuildStats) {
    let branch = opts.branch.clamp(2, LANES);
    let leaf = opts.leaf.clamp(1, LANES);
    let t0 = Instant::now();
    // kept[k] = input index of the k-th triangle handed to obvhs.
    // Zero-area triangles never enter the tree, whatever `keep` says: the watertight test can
    // report hits on exactly collinear triangles (docs/robustness.md, case 4), and no
    // ray should hit a triangle with no area.
    let kept: Vec<u32> = (0..triangles.len())
        .filter(|&i| {
            let [a, b, c] = triangles[i];
            let p = |j: u32| positions[j as usize];
            keep(i) && !triangle_area_is_zero(p(a), p(b), p(c))
        })
        .map(|i| i as u32)
        .collect();
    let tris: Vec<Triangle> = kept
        .iter()
        .map(|&i| {
            let [a, b, c] = triangles[i as usize];
            let p = |j: u32| Vec3A::from(positions[j as usize]);
            Triangle {
                v0: p(a),
                v1: p(b),
                v2: p(c),
            }
        })
        .collect();
    let mut bvh = Bvh::empty(opts);
    let mut stats = BuildStats {
        input_triangles: triangles.len(),
        kept_triangles: kept.len(),
        branch,
        leaf,
        ..BuildStats::default()
    };
    if tris.is_empty() {
        stats.obvhs_time = t0.elapsed();
        stats.bytes = bvh.bytes();
        return (bvh, stats);
    }
    let mut params = opts.preset.params();
    params.max_prims_per_leaf = leaf as u32;
    let bvh2 = build_bvh2_from_tris(&tris, params, &mut Duration::default());
    stats.obvhs_time = t0.elapsed();

    let t1 = Instant::now();
    flatten(&bvh2, &kept, &tris, branch, &mut bvh);
    stats.flatten_time = t1.elapsed();
    stats.nodes = bvh.nodes.len();
    stats.blocks = bvh.blocks.len();
    stats.slots_used = bvh
        .blocks
        .iter()
        .map(|b| b.prim.iter().filter(|&&p| p != u32::MAX).count())
        .sum();
    stats.stack_need = bvh.stack_need;
    stats.depth = depth(&bvh, 0);
    stats.bytes = bvh.bytes();
    stats.bytes_per_triangle = stats.bytes as f64 / kept.len() as f64;
    (bvh, stats)
}

/// Depth (number of inner levels) below node `n`.
fn depth(bvh: &Bvh, n: usize) -> usize {
    let node = &bvh.nodes[n];
    1 + node
        .child
        .iter()
        .filter(|&&c| c != EMPTY && !super::layout::is_leaf(c))
        .map(|&c| depth(bvh, c as usize))
        .max()
        .unwrap_or(0)
}

/// Leaf-slot allocator: fills blocks front to back.
struct Packer<'a> {
    blocks: &'a mut Vec<TriBlock>,
    /// Slots used in the last block (LANES = full / none yet).
    fill: usize,
}

impl Packer<'_> {
    /// Start a new block if fewer than `n` slots remain in the current one; return the global
    /// slot index where `n` consecutive slots are free.
    fn reserve(&mut self, n: usize) -> usize {
        if self.blocks.is_empty() || self.fill + n > LANES {
            self.blocks.push(TriBlock::empty());
            self.fill = 0;
        }
        let first = (self.blocks.len() - 1) * LANES + self.fill;
        self.fill += n;
        first
    }
}

fn flatten(bvh2: &Bvh2, kept: &[u32], tris: &[Triangle], branch: usize, out: &mut Bvh) {
    let n2 = &bvh2.nodes;
    out.nodes.push(Node::empty());
    let mut packer = Packer {
        blocks: &mut out.blocks,
        fill: LANES,
    };
    // (binary node, wide node index): the wide node collapses the binary subtree's top.
    let mut work: Vec<(usize, usize)> = vec![(0, 0)];
    while let Some((b, w)) = work.pop() {
        // Gather up to `branch` binary nodes under b.
        let mut kids: Vec<usize> = if n2[b].is_leaf() {
            vec![b]
        } else {
            let f = n2[b].first_index as usize;
            vec![f, f + 1]
        };
        while kids.len() < branch {
            let open = kids
                .iter()
                .enumerate()
                .filter(|(_, &k)| !n2[k].is_leaf())
                .max_by(|a, b| {
                    n2[*a.1]
                        .aabb()
                        .half_area()
                        .total_cmp(&n2[*b.1].aabb().half_area())
                })
                .map(|(i, _)| i);
            let Some(i) = open else { break };
            let f = n2[kids[i]].first_index as usize;
            kids[i] = f;
            kids.insert(i + 1, f + 1);
        }
        let leaf_total: usize = kids
            .iter()
            .filter(|&&k| n2[k].is_leaf())
            .map(|&k| n2[k].prim_count as usize)
            .sum();
        // Keep a node's leaves together in one block when they fit.
        if leaf_total > 0 && leaf_total <= LANES {
            let first = packer.reserve(leaf_total);
            packer.fill -= leaf_total;
            debug_assert_eq!(first % LANES, packer.fill);
        }
        let mut node = Node::empty();
        for (i, &k) in kids.iter().enumerate() {
            let bn = &n2[k];
            let bb = bn.aabb();
            for a in 0..3 {
                node.bmin[a][i] = bb.min[a];
                node.bmax[a][i] = bb.max[a];
            }
            if bn.is_leaf() {
                let count = bn.prim_count as usize;
                assert!(count <= LANES, "obvhs leaf larger than LANES");
                let first = packer.reserve(count);
                for j in 0..count {
                    let local = bvh2.primitive_indices[bn.first_index as usize + j] as usize;
                    let slot = first + j;
                    let blk = &mut packer.blocks[slot / LANES];
                    let l = slot % LANES;
                    let t = &tris[local];
                    for a in 0..3 {
                        blk.v0[a][l] = t.v0[a];
                        blk.v1[a][l] = t.v1[a];
                        blk.v2[a][l] = t.v2[a];
                    }
                    blk.prim[l] = kept[local];
                }
                node.child[i] = leaf_ref(first as u32, count as u32);
            } else {
                let idx = out.nodes.len();
                out.nodes.push(Node::empty());
                node.child[i] = idx as u32;
                work.push((k, idx));
            }
        }
        out.nodes[w] = node;
    }
    out.stack_need = stack_need(out, 0).max(1);
}

/// Largest stack the traversals can reach below node `n`: a visit pushes its k hit inner
/// children and pops the nearest at once, so a path adds Σ (k - 1); the deepest such sum, or
/// k itself at the last level.
fn stack_need(bvh: &Bvh, n: usize) -> usize {
    let node = &bvh.nodes[n];
    let inner: Vec<usize> = node
        .child
        .iter()
        .filter(|&&c| c != EMPTY && !super::layout::is_leaf(c))
        .map(|&c| c as usize)
        .collect();
    let k = inner.len();
    let below = inner.iter().map(|&c| stack_need(bvh, c)).max().unwrap_or(0);
    if k == 0 {
        0
    } else {
        k.max(k - 1 + below)
    }
}
