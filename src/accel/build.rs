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
//!
//! Scenes with analytic shapes: obvhs's generic `build_bvh2` runs over the boxes of the kept
//! triangles and of the bounded shapes together, so both live in one tree. An obvhs leaf that
//! holds both kinds becomes two sibling leaves (a triangle leaf and an analytic leaf, each
//! with the box of its own primitives); the collapse counts such a leaf as two child slots.

use super::analytic::AnalyticSet;
use super::layout::{analytic_leaf_ref, leaf_ref, Node, TriBlock, EMPTY};
use super::{BuildOptions, BuildStats, Bvh, Preset};
use crate::ray::queue::NO_HIT;
use crate::scene::mesh::triangle_area_is_zero;
use glam::Vec3A;
use luch_kernels::simd::LANES;
use obvhs::aabb::Aabb;
use obvhs::bvh2::builder::{build_bvh2, build_bvh2_from_tris};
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

/// Input indices and obvhs triangles of the triangles `i` with `keep(i)` and non-zero area.
fn kept_triangles(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    keep: impl Fn(usize) -> bool,
) -> (Vec<u32>, Vec<Triangle>) {
    // kept[k] = input index of the k-th triangle handed to obvhs.
    // Zero-area triangles never enter the tree, whatever `keep` says: no ray should hit a
    // triangle with no area (both tests miss exactly degenerate ones, the watertight test by
    // its conservative t test: docs/robustness.md, case 4), and they would cost traversal work.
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
    (kept, tris)
}

/// Build the flattened wide BVH over the triangles `i` with `keep(i)`.
pub(super) fn build(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    keep: impl Fn(usize) -> bool,
    opts: &BuildOptions,
) -> (Bvh, BuildStats) {
    let t0 = Instant::now();
    let (kept, tris) = kept_triangles(positions, triangles, keep);
    build_kept(triangles.len(), &kept, &tris, opts, t0)
}

/// [`build`] over triangles already filtered by `kept_triangles` (`input`: the count before).
fn build_kept(
    input: usize,
    kept: &[u32],
    tris: &[Triangle],
    opts: &BuildOptions,
    t0: Instant,
) -> (Bvh, BuildStats) {
    let mut bvh = Bvh::empty(opts);
    bvh.analytic_base = input as u32;
    let mut stats = start_stats(input, kept.len(), opts);
    if tris.is_empty() {
        stats.obvhs_time = t0.elapsed();
        stats.bytes = bvh.bytes();
        return (bvh, stats);
    }
    let mut params = opts.preset.params();
    params.max_prims_per_leaf = stats.leaf as u32;
    let bvh2 = build_bvh2_from_tris(tris, params, &mut Duration::default());
    stats.obvhs_time = t0.elapsed();

    let t1 = Instant::now();
    flatten(&bvh2, kept, tris, &[], &[], stats.branch, &mut bvh);
    stats.flatten_time = t1.elapsed();
    finish_stats(&bvh, &mut stats);
    (bvh, stats)
}

/// Build one tree over the kept triangles and the bounded shapes of `analytic` (obvhs's
/// `build_bvh2` over both kinds' boxes); unbounded shapes (planes) and covering ones
/// ([`covering_shapes`]) go to `Bvh::outside`, tested for every ray beside the tree.
/// Without bounded shapes this is [`build`] (the same tree) plus the planes.
pub(super) fn build_scene(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    keep: impl Fn(usize) -> bool,
    analytic: &AnalyticSet,
    opts: &BuildOptions,
) -> (Bvh, BuildStats) {
    let nshapes = analytic.len() as u32;
    assert!(
        (triangles.len() as u64) + (nshapes as u64) < NO_HIT as u64,
        "too many primitives for u32 ids"
    );
    let t0 = Instant::now();
    let (kept, tris) = kept_triangles(positions, triangles, keep);
    let covering = covering_shapes(&tris, analytic);
    let bounded: Vec<u32> = (0..nshapes)
        .filter(|&k| analytic.bounds(k).is_some() && !covering.contains(&k))
        .collect();
    let outside: Vec<u32> = (0..nshapes)
        .filter(|&k| analytic.bounds(k).is_none() || covering.contains(&k))
        .collect();
    let attach = |bvh: &mut Bvh, stats: &mut BuildStats| {
        bvh.analytic = analytic.clone();
        bvh.outside = outside.clone();
        bvh.analytic_base = triangles.len() as u32;
        stats.analytic_shapes = bounded.len();
        stats.unbounded_shapes = outside.len() - covering.len();
        stats.covering_shapes = covering.len();
        stats.bytes = bvh.bytes();
    };
    if bounded.is_empty() {
        let (mut bvh, mut stats) = build_kept(triangles.len(), &kept, &tris, opts, t0);
        attach(&mut bvh, &mut stats);
        return (bvh, stats);
    }
    let boxes: Vec<Aabb> = bounded
        .iter()
        .map(|&k| {
            let (lo, hi) = analytic.bounds(k).expect("bounded shape");
            Aabb::new(Vec3A::from(lo), Vec3A::from(hi))
        })
        .collect();
    let prims: Vec<Aabb> = tris
        .iter()
        .map(|t| t.aabb())
        .chain(boxes.iter().copied())
        .collect();
    let mut bvh = Bvh::empty(opts);
    let mut stats = start_stats(triangles.len(), kept.len(), opts);
    let mut params = opts.preset.params();
    params.max_prims_per_leaf = stats.leaf as u32;
    let bvh2 = build_bvh2(&prims, params, &mut Duration::default());
    stats.obvhs_time = t0.elapsed();

    let t1 = Instant::now();
    flatten(
        &bvh2,
        &kept,
        &tris,
        &bounded,
        &boxes,
        stats.branch,
        &mut bvh,
    );
    stats.flatten_time = t1.elapsed();
    attach(&mut bvh, &mut stats);
    finish_stats(&bvh, &mut stats);
    (bvh, stats)
}

/// A bounded shape whose box has at least this fraction of the surface area of the box of
/// the whole scene is tested outside the tree.
const COVERING_AREA: f32 = 0.5;

/// Bounded shapes that cover the scene: a sky dome, a room given as one box, a floor disk
/// under everything. By the surface-area argument a ray through the scene's box meets the
/// shape's box with probability about area(shape box) / area(scene box), so such a shape is
/// tested by nearly every ray wherever the tree puts it — and the tree puts it badly: its box
/// contains most ray origins, so its entry distance is 0 and ordered traversal visits it
/// first, one single-ray test each (a full-width lane kernel for one ray). Tested as a packet
/// per group of LANES rays before the tree instead, as planes are, it costs a LANES-th of that
/// and its hit shrinks the rays' tmax for the walk (the spaceship scene's 100-radius dome: −15 %
/// of render time in the tree). The result is the same closest hit.
fn covering_shapes(tris: &[Triangle], analytic: &AnalyticSet) -> Vec<u32> {
    let mut scene = Aabb::empty();
    for t in tris {
        scene = scene.union(&t.aabb());
    }
    let boxes: Vec<(u32, Aabb)> = (0..analytic.len() as u32)
        .filter_map(|k| {
            analytic
                .bounds(k)
                .map(|(lo, hi)| (k, Aabb::new(Vec3A::from(lo), Vec3A::from(hi))))
        })
        .collect();
    for (_, b) in &boxes {
        scene = scene.union(b);
    }
    let area = |b: &Aabb| {
        let e = b.diagonal();
        e.x * e.y + e.y * e.z + e.z * e.x
    };
    let whole = area(&scene);
    if !(whole > 0.0 && whole.is_finite()) {
        return Vec::new();
    }
    boxes
        .iter()
        .filter(|(_, b)| area(b) >= COVERING_AREA * whole)
        .map(|&(k, _)| k)
        .collect()
}

fn start_stats(input: usize, kept: usize, opts: &BuildOptions) -> BuildStats {
    BuildStats {
        input_triangles: input,
        kept_triangles: kept,
        branch: opts.branch.clamp(2, LANES),
        leaf: opts.leaf.clamp(1, LANES),
        ..BuildStats::default()
    }
}

fn finish_stats(bvh: &Bvh, stats: &mut BuildStats) {
    stats.nodes = bvh.nodes.len();
    stats.blocks = bvh.blocks.len();
    stats.slots_used = bvh
        .blocks
        .iter()
        .map(|b| b.prim.iter().filter(|&&p| p != u32::MAX).count())
        .sum();
    stats.stack_need = bvh.stack_need;
    stats.depth = depth(bvh, 0);
    stats.bytes = bvh.bytes();
    stats.bytes_per_triangle = stats.bytes as f64 / stats.kept_triangles as f64;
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

/// Child slots a binary node takes in a wide node: 2 for a leaf holding both triangles and
/// shapes (it becomes a triangle leaf and an analytic leaf), else 1.
fn slots(bvh2: &Bvh2, k: usize, ntris: usize) -> usize {
    let n = &bvh2.nodes[k];
    if !n.is_leaf() || ntris == 0 {
        return 1;
    }
    let ix = &bvh2.primitive_indices[n.first_index as usize..][..n.prim_count as usize];
    let t = ix.iter().filter(|&&p| (p as usize) < ntris).count();
    if t > 0 && t < ix.len() {
        2
    } else {
        1
    }
}

/// Collapse `bvh2` into `out`. obvhs primitive p < `tris.len()` is triangle `kept[p]`; p ≥ that
/// is bounded shape `shapes[p - tris.len()]` (box `boxes[..]`).
fn flatten(
    bvh2: &Bvh2,
    kept: &[u32],
    tris: &[Triangle],
    shapes: &[u32],
    boxes: &[Aabb],
    branch: usize,
    out: &mut Bvh,
) {
    let n2 = &bvh2.nodes;
    let nt = tris.len();
    // Mixed leaves only exist when there are shapes; 0 makes `slots` return 1 at once.
    let mixed_nt = if shapes.is_empty() { 0 } else { nt };
    out.nodes.push(Node::empty());
    let mut packer = Packer {
        blocks: &mut out.blocks,
        fill: LANES,
    };
    // (binary node, wide node index): the wide node collapses the binary subtree's top.
    let mut work: Vec<(usize, usize)> = vec![(0, 0)];
    while let Some((b, w)) = work.pop() {
        // Gather binary nodes under b while their slots fit in `branch` (a mixed leaf takes
        // two; the first two children take at most 4 ≤ LANES slots whatever `branch` is).
        let mut kids: Vec<usize> = if n2[b].is_leaf() {
            vec![b]
        } else {
            let f = n2[b].first_index as usize;
            vec![f, f + 1]
        };
        let mut used: usize = kids.iter().map(|&k| slots(bvh2, k, mixed_nt)).sum();
        loop {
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
            let after = used - 1 + slots(bvh2, f, mixed_nt) + slots(bvh2, f + 1, mixed_nt);
            if after > branch {
                break;
            }
            used = after;
            kids[i] = f;
            kids.insert(i + 1, f + 1);
        }
        debug_assert!(used <= LANES);
        let is_tri = |p: u32| (p as usize) < nt;
        let leaf_prims = |k: usize| {
            let bn = &n2[k];
            &bvh2.primitive_indices[bn.first_index as usize..][..bn.prim_count as usize]
        };
        let leaf_total: usize = kids
            .iter()
            .filter(|&&k| n2[k].is_leaf())
            .map(|&k| leaf_prims(k).iter().filter(|&&p| is_tri(p)).count())
            .sum();
        // Keep a node's triangle leaves together in one block when they fit.
        if leaf_total > 0 && leaf_total <= LANES {
            let first = packer.reserve(leaf_total);
            packer.fill -= leaf_total;
            debug_assert_eq!(first % LANES, packer.fill);
        }
        let mut node = Node::empty();
        let mut slot = 0;
        let mut put = |node: &mut Node, bb: &Aabb, r: u32| {
            for a in 0..3 {
                node.bmin[a][slot] = bb.min[a];
                node.bmax[a][slot] = bb.max[a];
            }
            node.child[slot] = r;
            slot += 1;
        };
        for &k in &kids {
            let bn = &n2[k];
            if bn.is_leaf() {
                let ix = leaf_prims(k);
                let count = ix.iter().filter(|&&p| is_tri(p)).count();
                let na = ix.len() - count;
                assert!(ix.len() <= LANES, "obvhs leaf larger than LANES");
                let mixed = count > 0 && na > 0;
                if count > 0 {
                    let first = packer.reserve(count);
                    let mut bb = Aabb::INVALID;
                    for (j, &p) in ix.iter().filter(|&&p| is_tri(p)).enumerate() {
                        let local = p as usize;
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
                        bb = bb.union(&t.aabb());
                    }
                    // A pure leaf keeps obvhs's box; a mixed one's halves get their own.
                    let bb = if mixed { bb } else { *bn.aabb() };
                    put(&mut node, &bb, leaf_ref(first as u32, count as u32));
                }
                if na > 0 {
                    let first = out.aprims.len();
                    let mut bb = Aabb::INVALID;
                    for &p in ix.iter().filter(|&&p| !is_tri(p)) {
                        let j = p as usize - nt;
                        out.aprims.push(shapes[j]);
                        bb = bb.union(&boxes[j]);
                    }
                    let bb = if mixed { bb } else { *bn.aabb() };
                    put(&mut node, &bb, analytic_leaf_ref(first as u32, na as u32));
                }
            } else {
                let idx = out.nodes.len();
                out.nodes.push(Node::empty());
                put(&mut node, bn.aabb(), idx as u32);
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
