//! Acceleration structure: an obvhs-built binary BVH flattened into a wide BVH (SoA child
//! boxes, triangles in LANES-slot blocks), with single-ray, packet and hybrid traversal for
//! whole ray queues (closest hit and any hit), spread over rayon's pool in chunks.
//!
//! Width vocabulary: `LANES` (rays or boxes or triangles per kernel call), `branch` (children per
//! node, ≤ LANES), `leaf` (triangles per leaf, ≤ LANES). The choices and their measurements are
//! in docs/accel-sweep.md.
//!
//! Analytic shapes (src/accel/analytic.rs) live in the same tree as the triangles (leaves of
//! shape indices beside the triangle blocks); unbounded ones (planes) and those whose box
//! covers most of the scene (a sky dome: `build::covering_shapes`) are tested for every ray, a
//! packet per group, before the tree. Traversal is monomorphised on "has analytic shapes" (a `const A: bool`),
//! so a triangle-only BVH runs the triangle-only code and never calls an analytic kernel
//! (the debug counter `counters::ANALYTIC_TESTS` shows it).

pub mod alpha;
pub mod analytic;
mod build;
mod group;
pub mod layout;
pub mod packet;
pub mod reference;
pub mod single;
pub mod soup;
mod stream;
pub mod tracer;

use crate::ray::column::padded;
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use analytic::AnalyticSet;
use layout::{analytic_run, is_analytic, is_leaf, leaf_block, Node, TriBlock, EMPTY};
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::simd::{self as s, Vb, Vf, Vu, LANES};
use rayon::prelude::*;
use std::time::Duration;

/// Which traversal runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Traversal {
    /// One ray at a time against a node's children (SIMD over children).
    Single,
    /// LANES rays against one box at a time, dropping to single rays when few lanes remain
    /// active (the hybrid of Benthin et al. 2012).
    Packet,
    /// Any hit: every ray in octant groups (`Group`). Closest hit, per LANES rays: a packet when
    /// their directions lie in a narrow cone; otherwise single rays walked `Stream`-style
    /// (several interleaved) when the tree is larger than the last-level cache, and in octant
    /// groups when it fits (docs/accel-sweep.md has the measurements behind each choice).
    Auto,
    /// Single rays, several walks interleaved per thread with their next nodes prefetched
    /// (`stream.rs`): the same hits as `Single`, bit for bit; faster where the tree does not fit
    /// in the cache, slower where it does (docs/accel-sweep.md).
    Stream,
    /// Rays sorted into direction octants and walked up to 32 of one octant at a time with
    /// per-node ray masks (`group.rs`): one node fetch serves every ray of the group. The same
    /// answers as `Single` (any hit: bit for bit; closest: the same nearest distance, and the
    /// same triangle unless two tie exactly, where the visit order decides).
    Group,
}

impl Traversal {
    pub const ALL: [Traversal; 5] = [
        Traversal::Single,
        Traversal::Packet,
        Traversal::Auto,
        Traversal::Stream,
        Traversal::Group,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Traversal::Single => "single",
            Traversal::Packet => "packet",
            Traversal::Auto => "auto",
            Traversal::Stream => "stream",
            Traversal::Group => "group",
        }
    }
}

/// Which ray/triangle test leaves use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TriTest {
    /// Möller–Trumbore (Möller & Trumbore 1997).
    Fast,
    /// Watertight (Woop, Benthin & Wald 2013): no cracks at shared edges.
    Watertight,
}

/// obvhs 0.4's build presets (`BvhBuildParams::*_build()`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Preset {
    FastestBuild,
    VeryFastBuild,
    FastBuild,
    MediumBuild,
    SlowBuild,
    VerySlowBuild,
}

impl Preset {
    pub const ALL: [Preset; 6] = [
        Preset::FastestBuild,
        Preset::VeryFastBuild,
        Preset::FastBuild,
        Preset::MediumBuild,
        Preset::SlowBuild,
        Preset::VerySlowBuild,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Preset::FastestBuild => "fastest",
            Preset::VeryFastBuild => "very_fast",
            Preset::FastBuild => "fast",
            Preset::MediumBuild => "medium",
            Preset::SlowBuild => "slow",
            Preset::VerySlowBuild => "very_slow",
        }
    }
}

/// Build choices (defaults chosen by the sweep in docs/accel-sweep.md).
#[derive(Clone, Copy, Debug)]
pub struct BuildOptions {
    pub preset: Preset,
    /// Children per node (2..=LANES).
    pub branch: usize,
    /// Triangles per leaf at most (1..=LANES), obvhs's `max_prims_per_leaf`.
    pub leaf: usize,
    /// The triangle test `intersect`/`occluded` use.
    pub tri_test: TriTest,
    /// Packet traversal switches a subtree to single rays when at most this many lanes are
    /// still active.
    pub packet_threshold: usize,
}

impl Default for BuildOptions {
    fn default() -> Self {
        Self {
            preset: Preset::VeryFastBuild,
            branch: LANES,
            leaf: 8.min(LANES),
            // Zero leaks (docs/robustness.md, case 1) at a cost measured in BENCHMARKS.md.
            tri_test: TriTest::Watertight,
            packet_threshold: LANES / 4,
        }
    }
}

/// What the build did and what it costs.
#[derive(Clone, Debug, Default)]
pub struct BuildStats {
    pub input_triangles: usize,
    /// Triangles in the BVH (`keep` said yes).
    pub kept_triangles: usize,
    pub branch: usize,
    pub leaf: usize,
    pub nodes: usize,
    pub blocks: usize,
    /// Triangle slots holding a triangle (the rest of `blocks × LANES` is padding).
    pub slots_used: usize,
    /// Inner levels of the wide tree.
    pub depth: usize,
    /// Traversal stack entries needed at most.
    pub stack_need: usize,
    /// obvhs: triangle list + PLOC + reinsertion + leaf collapse.
    pub obvhs_time: Duration,
    /// Binary → wide collapse and triangle packing.
    pub flatten_time: Duration,
    /// Nodes + triangle blocks.
    pub bytes: usize,
    pub bytes_per_triangle: f64,
    /// Bounded analytic shapes in the tree.
    pub analytic_shapes: usize,
    /// Unbounded analytic shapes (planes), tested outside the tree.
    pub unbounded_shapes: usize,
    /// Bounded shapes covering the scene, tested outside the tree too.
    pub covering_shapes: usize,
}

/// One closest hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit1 {
    /// Distance (the ray's tmax when nothing was hit).
    pub t: f32,
    /// Input-order triangle index, or `analytic_base() + k` for analytic shape k; `NO_HIT` on
    /// a miss.
    pub prim: u32,
    /// Barycentric weights of v1 and v2; for an analytic hit, `u` = the shape's part as f32
    /// and `v` = 0.
    pub u: f32,
    pub v: f32,
}

impl Hit1 {
    pub fn none(tmax: f32) -> Self {
        Self {
            t: tmax,
            prim: NO_HIT,
            u: 0.0,
            v: 0.0,
        }
    }
}

/// The flattened wide BVH, its triangle blocks and its analytic shapes. Primitive ids:
/// triangles keep their input index i; analytic shape k has id `analytic_base() + k`.
#[derive(Clone, Debug)]
pub struct Bvh {
    pub(crate) nodes: Vec<Node>,
    pub(crate) blocks: Vec<TriBlock>,
    pub(crate) stack_need: usize,
    tri_test: TriTest,
    packet_threshold: usize,
    /// The scene's analytic shapes (empty for a triangle-only BVH).
    pub(crate) analytic: AnalyticSet,
    /// Shape indices named by analytic leaves (runs of ≤ LANES).
    pub(crate) aprims: Vec<u32>,
    /// Shapes tested before the tree for every ray: the unbounded ones (planes) and the
    /// bounded ones that cover the scene (`build::covering_shapes`).
    pub(crate) outside: Vec<u32>,
    /// Id of analytic shape 0 (the input triangle count).
    pub(crate) analytic_base: u32,
    /// The scene's alpha masks (None: no masked triangle, the plain traversal runs).
    pub(crate) alpha: Option<std::sync::Arc<alpha::AlphaMasks>>,
}

/// Traversal work counters (debug builds only, i.e. the test profile): node visits and leaf
/// block (single) or triangle (packet) tests, for the sweeps in docs/accel-sweep.md.
#[cfg(debug_assertions)]
pub mod counters {
    use std::sync::atomic::{AtomicU64, Ordering::Relaxed};
    pub static NODES: AtomicU64 = AtomicU64::new(0);
    pub static LEAF_TESTS: AtomicU64 = AtomicU64::new(0);
    pub static PACKET_NODES: AtomicU64 = AtomicU64::new(0);
    pub static PACKET_TRI_TESTS: AtomicU64 = AtomicU64::new(0);
    pub static FALLBACKS: AtomicU64 = AtomicU64::new(0);
    /// Analytic kernel calls (`AnalyticSet::hit_packet`, which `hit1` goes through too).
    pub static ANALYTIC_TESTS: AtomicU64 = AtomicU64::new(0);
    /// SDF leaf marches (one per `AnalyticSet::hit_packet` on an SDF shape).
    pub static SDF_MARCHES: AtomicU64 = AtomicU64::new(0);
    #[inline(always)]
    pub fn bump(c: &AtomicU64) {
        c.fetch_add(1, Relaxed);
    }
    /// Read and reset all: (nodes, leaf tests, packet nodes, packet triangle tests, fallbacks).
    pub fn take() -> [u64; 5] {
        [
            &NODES,
            &LEAF_TESTS,
            &PACKET_NODES,
            &PACKET_TRI_TESTS,
            &FALLBACKS,
        ]
        .map(|c| c.swap(0, Relaxed))
    }
    /// Read and reset the analytic kernel call count.
    pub fn take_analytic() -> u64 {
        ANALYTIC_TESTS.swap(0, Relaxed)
    }
    /// Read and reset the SDF march count.
    pub fn take_sdf() -> u64 {
        SDF_MARCHES.swap(0, Relaxed)
    }
}

macro_rules! count {
    ($c:ident) => {
        #[cfg(debug_assertions)]
        $crate::accel::counters::bump(&$crate::accel::counters::$c);
    };
}
pub(crate) use count;

/// Rays per rayon task: a multiple of LANES, big enough to amortise task overhead, small
/// enough that 2 workers balance on a few hundred thousand rays.
const CHUNK: usize = 1024;

/// Stack entries kept on the machine stack; deeper trees use one heap stack per chunk.
const INLINE_STACK: usize = 256;

/// A single-ray stack entry: node reference and the ray's entry distance into its box.
pub(crate) type Entry1 = (u32, f32);

/// A packet stack entry: node reference and each lane's entry distance (+inf where missed).
#[derive(Clone, Copy)]
pub(crate) struct EntryP {
    pub r: u32,
    pub t: Vf,
}

/// Call `self.$f::<T, A>(args)` with the triangle test `T` for `$test` (wrapped in
/// `alpha::Masked` when the BVH has alpha masks) and `A` = whether it has analytic shapes:
/// the one place the traversal variants are chosen.
macro_rules! dispatch {
    ($self:ident, $test:expr, $f:ident($($a:expr),*)) => {
        match ($test, $self.has_analytic(), $self.has_alpha()) {
            (TriTest::Fast, false, false) => $self.$f::<single::Fast, false>($($a),*),
            (TriTest::Watertight, false, false) => $self.$f::<single::Wt, false>($($a),*),
            (TriTest::Fast, true, false) => $self.$f::<single::Fast, true>($($a),*),
            (TriTest::Watertight, true, false) => $self.$f::<single::Wt, true>($($a),*),
            (TriTest::Fast, false, true) => {
                $self.$f::<alpha::Masked<single::Fast>, false>($($a),*)
            }
            (TriTest::Watertight, false, true) => {
                $self.$f::<alpha::Masked<single::Wt>, false>($($a),*)
            }
            (TriTest::Fast, true, true) => $self.$f::<alpha::Masked<single::Fast>, true>($($a),*),
            (TriTest::Watertight, true, true) => {
                $self.$f::<alpha::Masked<single::Wt>, true>($($a),*)
            }
        }
    };
}

impl Bvh {
    /// Whether the nodes and triangle blocks together exceed the last-level cache (where
    /// `Auto` streams single rays).
    pub fn exceeds_cache(&self) -> bool {
        let bytes = self.nodes.len() * std::mem::size_of::<Node>()
            + self.blocks.len() * std::mem::size_of::<TriBlock>();
        bytes > last_level_cache()
    }

    fn closest1_dispatch(&self, test: TriTest, ray: &Ray1, hit: &mut Hit1, st: &mut [Entry1]) {
        dispatch!(self, test, closest1_t(ray, hit, st))
    }

    fn closest1_t<T: single::Tester, const A: bool>(
        &self,
        ray: &Ray1,
        hit: &mut Hit1,
        st: &mut [Entry1],
    ) {
        single::closest1::<T, A>(self, 0, ray, hit, st)
    }

    fn empty(opts: &BuildOptions) -> Self {
        Self {
            nodes: Vec::new(),
            blocks: Vec::new(),
            stack_need: 1,
            tri_test: opts.tri_test,
            packet_threshold: opts.packet_threshold.min(LANES),
            analytic: AnalyticSet::new(),
            aprims: Vec::new(),
            outside: Vec::new(),
            analytic_base: 0,
            alpha: None,
        }
    }

    /// Filter hits through `masks` (triangle ids as built): traversal then runs its masked
    /// variant (`alpha::Masked`); None restores the plain one.
    pub fn set_alpha(&mut self, masks: Option<std::sync::Arc<alpha::AlphaMasks>>) {
        self.alpha = masks;
    }

    /// Whether traversal runs the alpha test.
    pub fn has_alpha(&self) -> bool {
        self.alpha.is_some()
    }

    /// Build over the triangles `i` of `triangles` for which `keep(i)` and that have non-zero
    /// area; `positions` are indexed by the triangles' vertex ids, which must be
    /// in range. Runs in the current rayon pool (obvhs builds serially without its `parallel`
    /// feature).
    pub fn build(
        positions: &[[f32; 3]],
        triangles: &[[u32; 3]],
        keep: impl Fn(usize) -> bool,
        opts: &BuildOptions,
    ) -> (Bvh, BuildStats) {
        build::build(positions, triangles, keep, opts)
    }

    /// `build` over the triangles and the analytic shapes together: bounded shapes in the
    /// same tree, planes in a list every ray tests. Triangle i keeps id i; shape k gets id
    /// `triangles.len() + k` (= `analytic_base() + k`). With an empty `analytic` this is
    /// `build` (and traverses as fast).
    pub fn build_scene(
        positions: &[[f32; 3]],
        triangles: &[[u32; 3]],
        keep: impl Fn(usize) -> bool,
        analytic: &AnalyticSet,
        opts: &BuildOptions,
    ) -> (Bvh, BuildStats) {
        build::build_scene(positions, triangles, keep, analytic, opts)
    }

    /// Id of analytic shape 0: shape k is primitive `analytic_base() + k`.
    pub fn analytic_base(&self) -> u32 {
        self.analytic_base
    }

    /// The analytic shapes the BVH was built with (for normals: `surface1`).
    pub fn analytic(&self) -> &AnalyticSet {
        &self.analytic
    }

    /// Whether traversal runs the analytic-aware code (any analytic shape at all).
    pub fn has_analytic(&self) -> bool {
        !self.aprims.is_empty() || !self.outside.is_empty()
    }

    /// Bytes of nodes, triangle blocks and analytic leaf runs (not the shape table).
    pub fn bytes(&self) -> usize {
        self.nodes.len() * std::mem::size_of::<Node>()
            + self.blocks.len() * std::mem::size_of::<TriBlock>()
            + self.aprims.len() * 4
    }

    /// Nothing to hit: no tree and no shape outside it.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty() && self.outside.is_empty()
    }

    pub fn tri_test(&self) -> TriTest {
        self.tri_test
    }

    pub fn set_tri_test(&mut self, t: TriTest) {
        self.tri_test = t;
    }

    pub fn packet_threshold(&self) -> usize {
        self.packet_threshold
    }

    pub fn set_packet_threshold(&mut self, n: usize) {
        self.packet_threshold = n.min(LANES);
    }

    /// Closest hits of the whole queue (`hits` resized to match), with the Bvh's triangle
    /// test. Misses: t = +inf, prim = `NO_HIT`, u = v = 0.
    pub fn intersect(&self, rays: &RayQueue, hits: &mut HitQueue, mode: Traversal) {
        self.intersect_with(rays, hits, mode, self.tri_test)
    }

    /// `intersect` with an explicit triangle test.
    pub fn intersect_with(
        &self,
        rays: &RayQueue,
        hits: &mut HitQueue,
        mode: Traversal,
        test: TriTest,
    ) {
        dispatch!(self, test, intersect_t(rays, hits, mode))
    }

    /// Any hit per ray: `out[i]` = 1 when ray i hits something in (tmin, tmax), else 0.
    /// `out` must hold at least `rays.len()` bytes.
    pub fn occluded(&self, rays: &RayQueue, out: &mut [u8], mode: Traversal) {
        self.occluded_with(rays, out, mode, self.tri_test)
    }

    /// `occluded` with an explicit triangle test.
    pub fn occluded_with(&self, rays: &RayQueue, out: &mut [u8], mode: Traversal, test: TriTest) {
        dispatch!(self, test, occluded_t(rays, out, mode))
    }

    /// Closest hit of one ray (single-ray traversal).
    pub fn intersect1(&self, ray: &Ray1, test: TriTest) -> Hit1 {
        let mut hit = Hit1::none(ray.tmax);
        if self.is_empty() || !live(ray) {
            return Hit1::none(f32::INFINITY);
        }
        if self.has_analytic() {
            self.outside_closest1(ray, &mut hit);
        }
        if !self.nodes.is_empty() {
            with_stack(self.stack_need, (0, 0.0), |st| {
                self.closest1_dispatch(test, ray, &mut hit, st)
            });
        }
        if hit.prim == NO_HIT {
            hit.t = f32::INFINITY;
        }
        hit
    }

    /// Ids of every filled triangle slot (each kept triangle once, unless obvhs pre-split it
    /// into several leaves), then of every analytic shape in the tree and of every one tested
    /// outside it (`analytic_base() + k`).
    pub fn prims(&self) -> Vec<u32> {
        self.blocks
            .iter()
            .flat_map(|b| b.prim.iter().copied())
            .filter(|&p| p != u32::MAX)
            .chain(
                self.aprims
                    .iter()
                    .chain(self.outside.iter())
                    .map(|&k| self.analytic_base + k),
            )
            .collect()
    }

    /// Structural check: child references in range and reached once, each leaf's slots filled
    /// and (without pre-splits) inside the leaf's box, each inner child's box containing its
    /// children's boxes; each analytic leaf's shapes bounded and inside its box, every bounded
    /// shape in exactly one leaf or in the outside list, every unbounded one in the outside list. `Err` names the
    /// first violation.
    pub fn validate(&self, allow_split: bool) -> Result<(), String> {
        let na = self.analytic.len();
        let mut in_tree = vec![0u32; na];
        let mut outside = vec![false; na];
        for &k in &self.outside {
            if k as usize >= na || outside[k as usize] {
                return Err(format!(
                    "outside list names shape {k}: out of range or twice"
                ));
            }
            outside[k as usize] = true;
        }
        let check_shapes = |in_tree: &[u32]| -> Result<(), String> {
            for k in 0..na as u32 {
                if self.analytic.bounds(k).is_none() && !outside[k as usize] {
                    return Err(format!("unbounded shape {k} not in the outside list"));
                }
                let want = u32::from(!outside[k as usize]);
                if in_tree[k as usize] != want {
                    return Err(format!(
                        "shape {k} is in {} analytic leaves, expected {want}",
                        in_tree[k as usize]
                    ));
                }
            }
            Ok(())
        };
        if self.nodes.is_empty() {
            return if !self.blocks.is_empty() {
                Err("blocks without nodes".into())
            } else if !self.aprims.is_empty() {
                Err("analytic leaves without nodes".into())
            } else {
                check_shapes(&in_tree)
            };
        }
        let mut seen = vec![false; self.nodes.len()];
        let mut work = vec![0usize];
        seen[0] = true;
        while let Some(n) = work.pop() {
            let node = &self.nodes[n];
            for i in 0..LANES {
                let c = node.child[i];
                if c == EMPTY {
                    if node.child[i..].iter().any(|&x| x != EMPTY) {
                        return Err(format!("node {n}: hole in child slots"));
                    }
                    break;
                }
                let (lo, hi) = node.child_box(i);
                let inside = |p: [f32; 3]| (0..3).all(|a| lo[a] <= p[a] && p[a] <= hi[a]);
                if is_leaf(c) && is_analytic(c) {
                    let run = analytic_run(c);
                    let ks = self
                        .aprims
                        .get(run.clone())
                        .ok_or(format!("node {n}: analytic run {run:?} out of range"))?;
                    for &k in ks {
                        if k as usize >= na {
                            return Err(format!("node {n}: shape {k} out of range"));
                        }
                        in_tree[k as usize] += 1;
                        let Some((a, b)) = self.analytic.bounds(k) else {
                            return Err(format!("node {n}: unbounded shape {k} in the tree"));
                        };
                        if !(inside(a) && inside(b)) {
                            return Err(format!("node {n}: shape {k} outside its leaf box"));
                        }
                    }
                } else if is_leaf(c) {
                    let (b, bits) = leaf_block(c);
                    let blk = self
                        .blocks
                        .get(b)
                        .ok_or(format!("node {n}: block {b} out of range"))?;
                    for j in 0..LANES {
                        if (bits >> j) & 1 == 1 {
                            if blk.prim[j] == u32::MAX {
                                return Err(format!("node {n}: leaf names an empty slot"));
                            }
                            if !allow_split && !blk.tri(j).iter().all(|&p| inside(p)) {
                                return Err(format!("node {n}: triangle outside its leaf box"));
                            }
                        }
                    }
                } else {
                    let ci = c as usize;
                    if ci >= self.nodes.len() || seen[ci] {
                        return Err(format!("node {n}: child {ci} out of range or shared"));
                    }
                    seen[ci] = true;
                    let cn = &self.nodes[ci];
                    for k in 0..LANES {
                        if cn.child[k] != EMPTY {
                            let (a, b) = cn.child_box(k);
                            if !(inside(a) && inside(b)) {
                                return Err(format!("node {ci}: child box outside parent's"));
                            }
                        }
                    }
                    work.push(ci);
                }
            }
        }
        if seen.iter().any(|&s| !s) {
            return Err("unreachable nodes".into());
        }
        check_shapes(&in_tree)
    }

    /// Closest hit of one ray among the shapes outside the tree, improving on `hit`.
    #[inline]
    fn outside_closest1(&self, ray: &Ray1, hit: &mut Hit1) {
        for &k in &self.outside {
            let r = Ray1 {
                tmax: hit.t,
                ..*ray
            };
            if let Some((t, part)) = self.analytic.hit1(k, &r) {
                *hit = Hit1 {
                    t,
                    prim: self.analytic_base + k,
                    u: part as f32,
                    v: 0.0,
                };
            }
        }
    }

    /// Closest hits of the lanes `active` among the shapes outside the tree: hit lanes written to
    /// `out`, and `rays.tmax` shrunk to them so the tree only looks for nearer hits.
    #[inline]
    fn outside_closest_packet(&self, rays: &mut RayLanes, active: Vb, out: &mut packet::HitLanes) {
        for &k in &self.outside {
            let h = self.analytic.hit_packet(k, rays, active);
            let m = h.mask & active;
            if s::bits(m) != 0 {
                rays.tmax = m.select(h.t, rays.tmax);
                out.t = m.select(h.t, out.t);
                out.prim = s::mask_u(m).select(Vu::splat(self.analytic_base + k), out.prim);
                out.u = m.select(s::u_as_i(h.part).round_float(), out.u);
                out.v = m.select(Vf::splat(0.0), out.v);
            }
        }
    }

    /// Lanes of `active` that hit a shape outside the tree (bit l = lane l).
    #[inline]
    fn outside_any_packet(&self, rays: &RayLanes, active: Vb) -> u32 {
        let mut occ = 0u32;
        let all = s::bits(active);
        for &k in &self.outside {
            let live = mask_of_bits(all & !occ);
            occ |= s::bits(self.analytic.hit_packet(k, rays, live).mask & live);
            if occ == all {
                break;
            }
        }
        occ
    }

    fn intersect_t<T: single::Tester, const A: bool>(
        &self,
        rays: &RayQueue,
        hits: &mut HitQueue,
        mode: Traversal,
    ) {
        let n = rays.len();
        hits.resize(n);
        let np = padded(n);
        // Closest hits stream under Auto where the tree exceeds the cache (any-hit walks end
        // early and gained nothing from interleaving: docs/accel-sweep.md).
        let streamed = match mode {
            Traversal::Stream => true,
            Traversal::Auto => self.exceeds_cache(),
            _ => false,
        };
        // Auto: the rest walk in octant groups where the tree fits the cache (measured faster
        // than single rays there, slower than the interleaved walks where it does not).
        let grouped = mode == Traversal::Group || (mode == Traversal::Auto && !streamed);
        let HitQueue { t, prim, u, v, .. } = hits;
        let (t, prim, u, v) = (&mut t[..np], &mut prim[..np], &mut u[..np], &mut v[..np]);
        t.par_chunks_mut(CHUNK)
            .zip(prim.par_chunks_mut(CHUNK))
            .zip(u.par_chunks_mut(CHUNK).zip(v.par_chunks_mut(CHUNK)))
            .enumerate()
            .for_each(|(ci, ((t, prim), (u, v)))| {
                let base = ci * CHUNK;
                with_stack(self.stack_need * stream::IN_FLIGHT, (0, 0.0), |sts| {
                    with_stack(
                        self.stack_need,
                        EntryP {
                            r: 0,
                            t: Vf::splat(0.0),
                        },
                        |stp| {
                            // Rays for single-ray traversal wait here (with their index in
                            // the chunk) and are walked IN_FLIGHT at a time (`stream`).
                            let mut pend = Pending::new();
                            // Only grouped modes pay for the bins (12 KB and a stack per chunk).
                            let mut bins = grouped.then(|| group::Bins::<T>::new(self));
                            for g in (0..t.len()).step_by(LANES) {
                                let i0 = base + g;
                                let (mut rl, active) = load_group(rays, i0, n);
                                let mut out = packet::HitLanes::none();
                                let mut deferred = 0u32; // lanes for the group walk
                                if A && s::bits(active) != 0 {
                                    // Planes first: their hits shrink tmax for the tree.
                                    self.outside_closest_packet(&mut rl, active, &mut out);
                                }
                                if !self.nodes.is_empty() && s::bits(active) != 0 {
                                    if use_packet(mode, &rl, active) {
                                        let st1 = &mut sts[..self.stack_need];
                                        packet::closest_packet::<T, A>(
                                            self, &rl, active, &mut out, stp, st1,
                                        );
                                    } else if grouped {
                                        deferred = s::bits(active);
                                    } else if streamed {
                                        for l in 0..LANES {
                                            if s::lane_true(active, l) {
                                                let r = ray_of(&rl, l);
                                                pend.push(g + l, r, Hit1::none(r.tmax));
                                            }
                                        }
                                    } else {
                                        for l in 0..LANES {
                                            if s::lane_true(active, l) {
                                                let r = ray_of(&rl, l);
                                                let mut h = Hit1::none(r.tmax);
                                                let st1 = &mut sts[..self.stack_need];
                                                single::closest1::<T, A>(self, 0, &r, &mut h, st1);
                                                out.set(l, &h);
                                            }
                                        }
                                    }
                                }
                                // Streamed lanes keep the planes' hits (or none) until their
                                // walk below improves on them.
                                out.store(&mut t[g..], &mut prim[g..], &mut u[g..], &mut v[g..]);
                                // Grouped lanes keep the planes' hits (or none) until their
                                // bin's walk improves on them.
                                let last = g + LANES >= t.len();
                                let mut sink = group::Hits {
                                    t: &mut *t,
                                    prim: &mut *prim,
                                    u: &mut *u,
                                    v: &mut *v,
                                };
                                if let Some(bins) = bins.as_mut() {
                                    bins.push_lanes::<A, _>(
                                        self, g, &rl, deferred, last, &mut sink,
                                    );
                                }
                                if pend.len > 0 && (pend.full() || g + LANES >= t.len()) {
                                    let k = pend.len;
                                    stream::stream::<single::Closest<T>, A>(
                                        self,
                                        &pend.ray[..k],
                                        &mut pend.hit[..k],
                                        sts,
                                    );
                                    for (&i, h) in pend.idx[..k].iter().zip(&pend.hit[..k]) {
                                        if h.prim != NO_HIT {
                                            let i = i as usize;
                                            (t[i], prim[i], u[i], v[i]) = (h.t, h.prim, h.u, h.v);
                                        }
                                    }
                                    pend.len = 0;
                                }
                            }
                        },
                    )
                })
            });
    }

    fn occluded_t<T: single::Tester, const A: bool>(
        &self,
        rays: &RayQueue,
        out: &mut [u8],
        mode: Traversal,
    ) {
        let n = rays.len();
        assert!(
            out.len() >= n,
            "occlusion output shorter than the ray queue"
        );
        // Auto walks every any-hit ray in octant groups: measured faster than packets, single
        // rays and interleaved walks on every scene of docs/accel-sweep.md.
        let grouped = matches!(mode, Traversal::Group | Traversal::Auto);
        out[..n]
            .par_chunks_mut(CHUNK)
            .enumerate()
            .for_each(|(ci, o)| {
                let base = ci * CHUNK;
                with_stack(self.stack_need * stream::IN_FLIGHT, (0, 0.0), |sts| {
                    with_stack(
                        self.stack_need,
                        EntryP {
                            r: 0,
                            t: Vf::splat(0.0),
                        },
                        |stp| {
                            let mut pend = Pending::new();
                            // Only grouped modes pay for the bins (12 KB and a stack per chunk).
                            let mut bins = grouped.then(|| group::Bins::<T>::new(self));
                            for g in (0..o.len()).step_by(LANES) {
                                let (rl, mut active) = load_group(rays, base + g, n);
                                let mut occ = 0u32;
                                let mut deferred = 0u32; // lanes for the group walk
                                if A && s::bits(active) != 0 {
                                    occ = self.outside_any_packet(&rl, active);
                                    active = mask_of_bits(s::bits(active) & !occ);
                                }
                                if !self.nodes.is_empty() && s::bits(active) != 0 {
                                    if grouped {
                                        deferred = s::bits(active);
                                    } else if use_packet(mode, &rl, active) {
                                        let st1 = &mut sts[..self.stack_need];
                                        occ |=
                                            packet::any_packet::<T, A>(self, &rl, active, stp, st1);
                                    } else if mode == Traversal::Stream {
                                        for l in 0..LANES {
                                            if s::lane_true(active, l) {
                                                let r = ray_of(&rl, l);
                                                pend.push(g + l, r, Hit1::none(r.tmax));
                                            }
                                        }
                                    } else {
                                        for l in 0..LANES {
                                            let st1 = &mut sts[..self.stack_need];
                                            if s::lane_true(active, l)
                                                && single::any1::<T, A>(
                                                    self,
                                                    0,
                                                    &ray_of(&rl, l),
                                                    st1,
                                                )
                                            {
                                                occ |= 1 << l;
                                            }
                                        }
                                    }
                                }
                                let m = (o.len() - g).min(LANES);
                                for (l, x) in o[g..g + m].iter_mut().enumerate() {
                                    *x = ((occ >> l) & 1) as u8;
                                }
                                // Grouped rays get their answers when their bins are walked
                                // (after the zeros above).
                                let last = g + LANES >= o.len();
                                if let Some(bins) = bins.as_mut() {
                                    let mut sink = group::Occluded(o);
                                    bins.push_lanes::<A, _>(
                                        self, g, &rl, deferred, last, &mut sink,
                                    );
                                }
                                if pend.len > 0 && (pend.full() || g + LANES >= o.len()) {
                                    let k = pend.len;
                                    stream::stream::<single::Any<T>, A>(
                                        self,
                                        &pend.ray[..k],
                                        &mut pend.occ[..k],
                                        sts,
                                    );
                                    for (&i, &hit) in pend.idx[..k].iter().zip(&pend.occ[..k]) {
                                        if hit {
                                            o[i as usize] = 1;
                                        }
                                    }
                                    pend.len = 0;
                                }
                            }
                        },
                    )
                })
            });
    }
}

/// Bytes of last-level cache: the size above which a tree's single-ray walks wait on memory
/// and interleaving them pays (sysfs `cpu0/cache/index3`, else 32 MiB: this project's
/// machines' L3).
fn last_level_cache() -> usize {
    static BYTES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *BYTES.get_or_init(|| {
        std::fs::read_to_string("/sys/devices/system/cpu/cpu0/cache/index3/size")
            .ok()
            .and_then(|v| {
                let v = v.trim();
                let (num, mul) = match v.strip_suffix('K') {
                    Some(k) => (k, 1024),
                    None => match v.strip_suffix('M') {
                        Some(m) => (m, 1024 * 1024),
                        None => (v, 1),
                    },
                };
                num.parse::<usize>().ok().map(|x| x * mul)
            })
            .filter(|&b| b > 0)
            .unwrap_or(32 << 20)
    })
}

/// Rays waiting for single-ray traversal in one chunk, walked `stream::IN_FLIGHT` at a time
/// once `PENDING` have gathered (or the chunk ends): batching them lets the interleaved walks
/// stay full instead of draining at every group of LANES.
struct Pending {
    len: usize,
    /// Index of each ray inside its chunk.
    idx: [u16; PENDING],
    ray: [Ray1; PENDING],
    hit: [Hit1; PENDING],
    occ: [bool; PENDING],
}

/// Rays gathered before a stream runs (a multiple of LANES, at most CHUNK).
const PENDING: usize = 128;
const _: () =
    assert!(PENDING.is_multiple_of(LANES) && PENDING <= CHUNK && CHUNK <= u16::MAX as usize);

/// A placeholder for ray slots not yet filled (an empty interval: no walk starts from it).
pub(crate) const NO_RAY: Ray1 = Ray1 {
    o: [0.0; 3],
    d: [0.0; 3],
    tmin: 0.0,
    tmax: 0.0,
};

impl Pending {
    fn new() -> Self {
        Self {
            len: 0,
            idx: [0; PENDING],
            ray: [NO_RAY; PENDING],
            hit: [Hit1::none(0.0); PENDING],
            occ: [false; PENDING],
        }
    }

    #[inline(always)]
    fn push(&mut self, i: usize, r: Ray1, h: Hit1) {
        self.idx[self.len] = i as u16;
        self.ray[self.len] = r;
        self.hit[self.len] = h;
        // Any-hit walks start from "not occluded" (a dead ray keeps it).
        self.occ[self.len] = false;
        self.len += 1;
    }

    /// No room for another group.
    #[inline(always)]
    fn full(&self) -> bool {
        self.len + LANES > PENDING
    }
}

/// Run `f` with a traversal stack of at least `need` entries: on the machine stack when small,
/// else one heap buffer for the whole chunk (never inside the traversal loop).
#[inline]
fn with_stack<E: Copy, R>(need: usize, fill: E, f: impl FnOnce(&mut [E]) -> R) -> R {
    if need <= INLINE_STACK {
        let mut a = [fill; INLINE_STACK];
        f(&mut a)
    } else {
        let mut v = vec![fill; need];
        f(&mut v)
    }
}

/// The LANES rays starting at queue index `i0`, and which of them are live: inside the queue
/// and with a non-empty interval tmin < tmax (false for NaN bounds).
#[inline(always)]
fn load_group(q: &RayQueue, i0: usize, n: usize) -> (RayLanes, Vb) {
    let rl = q.lanes(i0);
    let live = s::mask_first(n.saturating_sub(i0)) & rl.tmin.simd_lt(rl.tmax);
    (rl, live)
}

/// Whether a ray's interval (tmin, tmax) is non-empty (false when either is NaN).
#[inline(always)]
pub(crate) fn live(r: &Ray1) -> bool {
    r.tmin.partial_cmp(&r.tmax) == Some(std::cmp::Ordering::Less)
}

/// Lane `l` of a group as one ray.
#[inline(always)]
pub(crate) fn ray_of(r: &RayLanes, l: usize) -> Ray1 {
    Ray1 {
        o: [s::lane(r.o.x, l), s::lane(r.o.y, l), s::lane(r.o.z, l)],
        d: [s::lane(r.d.x, l), s::lane(r.d.y, l), s::lane(r.d.z, l)],
        tmin: s::lane(r.tmin, l),
        tmax: s::lane(r.tmax, l),
    }
}

/// Cosine of the widest angle between a group's directions and the first live one above which
/// `Auto` uses packets (see docs/accel-sweep.md).
pub const AUTO_COS: f32 = 0.98;

/// Whether a group goes through packet traversal.
#[inline(always)]
fn use_packet(mode: Traversal, r: &RayLanes, active: Vb) -> bool {
    match mode {
        Traversal::Single | Traversal::Stream | Traversal::Group => false,
        Traversal::Packet => true,
        Traversal::Auto => {
            let b = s::bits(active);
            if b.count_ones() as usize <= LANES / 2 {
                return false;
            }
            let l = b.trailing_zeros() as usize;
            let d0 = V3::splat([s::lane(r.d.x, l), s::lane(r.d.y, l), s::lane(r.d.z, l)]);
            // cos² of each lane's angle to d0 compared without square roots; a NaN anywhere
            // makes the test fail and the group go single.
            let dd = r.d.dot(d0);
            let lhs = dd * dd;
            let rhs = r.d.length_squared() * d0.length_squared() * Vf::splat(AUTO_COS * AUTO_COS);
            let ok = lhs.simd_ge(rhs) & dd.simd_gt(Vf::splat(0.0));
            s::bits(ok) & b == b
        }
    }
}

/// Lanes whose bit is set in `b` (bit i = lane i).
#[inline(always)]
pub(crate) fn mask_of_bits(b: u32) -> Vb {
    let pow = Vu::splat(1).unbounded_shl(s::lane_index());
    s::mask_f((pow & Vu::splat(b)).simd_eq(pow))
}

/// The nearest of the lanes `m` of a triangle-test result: (lane, t), or None.
#[inline(always)]
pub(crate) fn nearest_lane(t: Vf, m: u32) -> Option<(usize, f32)> {
    if m == 0 {
        return None;
    }
    let a = t.as_array();
    let mut bits = m;
    let mut best = (bits.trailing_zeros() as usize, f32::INFINITY);
    best.1 = a[best.0];
    bits &= bits - 1;
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        if a[i] < best.1 {
            best = (i, a[i]);
        }
    }
    Some(best)
}

/// A leaf run a node visit hands to traversal.
pub(crate) enum LeafRun {
    /// Block index and lane bits of its slots.
    Tris(usize, u32),
    /// A range of `Bvh::aprims` (only when `A`).
    Shapes(std::ops::Range<usize>),
}

/// Leaf references of a node visit, triangle leaves merged per block (leaves of one node share
/// blocks); with `A`, analytic leaves are handed over as they come. `leaf` returns true to
/// stop (any hit).
#[inline(always)]
pub(crate) fn for_each_leaf_block<const A: bool>(
    node: &Node,
    mut hit_bits: u32,
    mut inner: impl FnMut(u32, usize),
    mut leaf: impl FnMut(LeafRun) -> bool,
) -> bool {
    let mut cur = usize::MAX;
    let mut cur_bits = 0u32;
    while hit_bits != 0 {
        let i = hit_bits.trailing_zeros() as usize;
        hit_bits &= hit_bits - 1;
        let c = node.child[i];
        if c == EMPTY {
            continue;
        }
        if A && is_leaf(c) && is_analytic(c) {
            if leaf(LeafRun::Shapes(analytic_run(c))) {
                return true;
            }
        } else if is_leaf(c) {
            let (b, lb) = leaf_block(c);
            if b == cur {
                cur_bits |= lb;
            } else {
                if cur_bits != 0 && leaf(LeafRun::Tris(cur, cur_bits)) {
                    return true;
                }
                cur = b;
                cur_bits = lb;
            }
        } else {
            inner(c, i);
        }
    }
    cur_bits != 0 && leaf(LeafRun::Tris(cur, cur_bits))
}
