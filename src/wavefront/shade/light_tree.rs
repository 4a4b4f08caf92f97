//! Spatially-aware light selection for scenes with many lights (issue 15 item 3): a binary
//! tree over the bounded lights (triangles, spheres, disks, points, spots), each node holding
//! its lights' bounding box, the cone of their emitting normals and their summed power φ
//! (`power`: the distance² in the importance needs power, not the scene's fixed pick — a
//! sky sphere around the scene would otherwise be starved). From a shading
//! point p a light is chosen by descending the tree, taking each child with probability
//! proportional to its *importance* — φ times a bound on the cosine at the emitter over a
//! distance² — as Conty Estevez & Kulla 2018 and pbrt-v4's `BVHLightSampler` do. The
//! probability of any light at any point is the product of those choices, recomputed from p
//! alone (no receiver normal), so an emitter hit reached by BSDF sampling gets its exact MIS
//! weight from the ray's origin. Infinite lights (directional, environment) keep their share
//! of the scene's pick and are chosen outside the tree.
//!
//! The importance is a conservative bound: it is 0 only where every light under the node
//! sends nothing toward p (p behind all of their one-sided emitting surfaces), so a lane whose
//! root importance is 0 has no light that could reach it and takes no light sample.

use super::tables::{
    LightRow, LIGHT_DIRECTIONAL, LIGHT_DISK, LIGHT_ENV, LIGHT_SPHERE, LIGHT_TRIANGLE,
};
use crate::scene::compiled::{EmitterId, NO_LIGHT};
use luch_kernels::lanes::V3;
use luch_kernels::simd::{mask_f, mask_u, Vb, Vf, Vu, LANES};

/// A node's child field marking a leaf: `light` is then its light's index.
const LEAF: u32 = u32::MAX;

/// One node: bounds of its lights, their normal cone, their summed weight.
#[derive(Clone, Copy, Debug)]
pub struct LightNode {
    pub lo: [f32; 3],
    pub hi: [f32; 3],
    /// Cone of emitting directions: unit axis and cos of its half-angle (−1: every
    /// direction: two-sided, spheres, points and spots).
    pub axis: [f32; 3],
    pub cos_o: f32,
    pub phi: f32,
    /// Children (first, second), or `[LEAF, light]`.
    pub child: [u32; 2],
}

/// The tree and, per light, the leaf holding it and each node's parent (for the pmf of a
/// given light: the path from the root to its leaf).
#[derive(Clone, Debug)]
pub struct LightTree {
    pub nodes: Vec<LightNode>,
    /// Node k as the importance reads it, one record (a lane's gather reads one cache
    /// line): box centre, squared half diagonal, cone axis, cos and sin of its half-angle, φ
    /// (the `R_*` indices).
    rec: Vec<[f32; 10]>,
    pub parent: Vec<u32>,
    /// Per light row: its leaf node, or `NO_LIGHT` for infinite lights (not in the tree).
    pub leaf_of: Vec<u32>,
    /// Leaf clusters: leaf `c` (child `[LEAF, c]`) holds lights
    /// `cluster_lights[cluster_start[c]..cluster_start[c + 1]]`, chosen among themselves by
    /// `cluster_cdf` (their scene picks, normalised: by area within an emitter).
    pub cluster_start: Vec<u32>,
    pub cluster_lights: Vec<u32>,
    pub cluster_cdf: Vec<f32>,
    /// Per light row: its probability within its cluster (what `cluster_cdf` steps by).
    pub in_cluster: Vec<f32>,
    /// Probability of taking the tree (1 − the infinite lights' pick).
    pub p_tree: f32,
    /// The infinite lights' rows and cumulative picks (rescaled to sum to 1 − p_tree).
    pub infinite: Vec<u32>,
    pub infinite_cdf: Vec<f32>,
}

/// Fields of a `LightTree::rec` record.
const R_CX: usize = 0;
const R_CY: usize = 1;
const R_CZ: usize = 2;
const R_R2: usize = 3;
const R_AX: usize = 4;
const R_AY: usize = 5;
const R_AZ: usize = 6;
const R_COS_O: usize = 7;
const R_SIN_O: usize = 8;
const R_PHI: usize = 9;

/// Scenes with fewer bounded lights than this keep the scene's fixed pick (a tree of one
/// light is that pick).
pub const MIN_TREE_LIGHTS: usize = 2;

/// A node whose lights all belong to one emitter (one mesh or shape) becomes a leaf cluster
/// once it holds at most this many: inside an emitter the tree would only re-derive its
/// area-proportional pick at the cost of a level per halving (the Spaceship's 1,280-triangle
/// emitter made the walk 11 levels deep and the render 1.5× slower for an 11 % lower MSE).
pub const CLUSTER_MAX: usize = 256;

/// Deepest tree the per-lane walks handle (a median split of 2^32 lights is 32 deep).
const MAX_DEPTH: usize = 64;

fn row_bounds(l: &LightRow) -> ([f32; 3], [f32; 3], [f32; 3], f32) {
    let add = |a: [f32; 3], b: [f32; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
    let (mut lo, mut hi) = (l.p, l.p);
    let mut grow = |q: [f32; 3]| {
        for c in 0..3 {
            lo[c] = lo[c].min(q[c]);
            hi[c] = hi[c].max(q[c]);
        }
    };
    let mut one_sided = false;
    match l.kind {
        LIGHT_TRIANGLE => {
            grow(add(l.p, l.u));
            grow(add(l.p, l.v));
            one_sided = l.two_sided == 0;
        }
        LIGHT_DISK => {
            for c in 0..3 {
                let r = l.u[c].abs() + l.v[c].abs();
                lo[c] = l.p[c] - r;
                hi[c] = l.p[c] + r;
            }
            one_sided = l.two_sided == 0;
        }
        LIGHT_SPHERE => {
            for c in 0..3 {
                lo[c] = l.p[c] - l.radius;
                hi[c] = l.p[c] + l.radius;
            }
        }
        _ => {}
    }
    // Pad by a relative 1e-6 so that f32 rounding of points on the light stays inside.
    for c in 0..3 {
        let pad = 1e-6 * (lo[c].abs().max(hi[c].abs()) + 1e-30);
        lo[c] -= pad;
        hi[c] += pad;
    }
    if one_sided {
        (lo, hi, l.n, 1.0)
    } else {
        (lo, hi, [0.0, 0.0, 1.0], -1.0)
    }
}

/// The smallest cone (approximately: pbrt-v4's `Union`) holding both cones (unit axes, cos
/// of the half-angles), in f64.
fn cone_union(a: ([f64; 3], f64), b: ([f64; 3], f64)) -> ([f64; 3], f64) {
    let (wa, ca) = a;
    let (wb, cb) = b;
    if ca <= -1.0 || cb <= -1.0 {
        return ([0.0, 0.0, 1.0], -1.0);
    }
    let ta = ca.clamp(-1.0, 1.0).acos();
    let tb = cb.clamp(-1.0, 1.0).acos();
    let dot = (wa[0] * wb[0] + wa[1] * wb[1] + wa[2] * wb[2]).clamp(-1.0, 1.0);
    let td = dot.acos();
    let pi = std::f64::consts::PI;
    if (td + tb).min(pi) <= ta {
        return a;
    }
    if (td + ta).min(pi) <= tb {
        return b;
    }
    let to = (ta + td + tb) / 2.0;
    if to >= pi {
        return ([0.0, 0.0, 1.0], -1.0);
    }
    // Rotate a's axis toward b's by θr = θo − θa about wa × wb.
    let tr = to - ta;
    let k = [
        wa[1] * wb[2] - wa[2] * wb[1],
        wa[2] * wb[0] - wa[0] * wb[2],
        wa[0] * wb[1] - wa[1] * wb[0],
    ];
    let kl = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
    if kl < 1e-12 {
        return ([0.0, 0.0, 1.0], -1.0);
    }
    let k = k.map(|x| x / kl);
    let (s, c) = tr.sin_cos();
    let kxw = [
        k[1] * wa[2] - k[2] * wa[1],
        k[2] * wa[0] - k[0] * wa[2],
        k[0] * wa[1] - k[1] * wa[0],
    ];
    let kdw = k[0] * wa[0] + k[1] * wa[1] + k[2] * wa[2];
    let w: [f64; 3] = [0, 1, 2].map(|i| wa[i] * c + kxw[i] * s + k[i] * kdw * (1.0 - c));
    let wl = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    // Widen by a hair so the f32 copy of the cone still holds every member's normal.
    (w.map(|x| x / wl), (to + 1e-6).min(pi).cos())
}

/// A light's emitted power (luminance of its radiance times area and π, doubled when it
/// emits from both sides; 4π·I for point and spot lights): what the importance divides by
/// the distance². Not the scene's `pick`: a sky sphere of radius 100 around the scene has 1/N
/// of the pick like any emitter, and its importance from inside (p within its bounds, so the
/// distance is its radius) must not fall with its size — with power ∝ R² it does not.
fn power(l: &LightRow) -> f32 {
    let lum = 0.2126 * l.le[0] + 0.7152 * l.le[1] + 0.0722 * l.le[2];
    let lum = lum.max(0.0);
    match l.kind {
        LIGHT_TRIANGLE | LIGHT_DISK | LIGHT_SPHERE => {
            let area = if l.inv_area > 0.0 {
                1.0 / l.inv_area
            } else {
                0.0
            };
            let sides = if l.two_sided != 0 { 2.0 } else { 1.0 };
            std::f32::consts::PI * area * lum * sides
        }
        _ => 4.0 * std::f32::consts::PI * lum,
    }
}

impl LightTree {
    /// The tree over `lights`' bounded rows, or `None` when there are fewer than
    /// [`MIN_TREE_LIGHTS`] of them.
    /// `group[k]`: which emitter light row k belongs to (rows of one emitter may share a
    /// leaf cluster).
    pub fn build(lights: &[LightRow], group: &[EmitterId]) -> Option<Self> {
        assert_eq!(lights.len(), group.len(), "one group per light row");
        let bounded: Vec<u32> = (0..lights.len() as u32)
            .filter(|&k| {
                let kind = lights[k as usize].kind;
                kind != LIGHT_DIRECTIONAL && kind != LIGHT_ENV
            })
            .collect();
        if bounded.len() < MIN_TREE_LIGHTS {
            return None;
        }
        let infinite: Vec<u32> = (0..lights.len() as u32)
            .filter(|k| !bounded.contains(k))
            .collect();
        let p_inf: f64 = infinite
            .iter()
            .map(|&k| f64::from(lights[k as usize].pick))
            .sum();
        let mut c = 0.0;
        let infinite_cdf = infinite
            .iter()
            .map(|&k| {
                c += f64::from(lights[k as usize].pick);
                c as f32
            })
            .collect();
        let mut t = LightTree {
            nodes: Vec::with_capacity(2 * bounded.len()),
            rec: Vec::new(),
            parent: Vec::new(),
            leaf_of: vec![NO_LIGHT; lights.len()],
            cluster_start: vec![0],
            cluster_lights: Vec::new(),
            cluster_cdf: Vec::new(),
            in_cluster: vec![0.0; lights.len()],
            p_tree: (1.0 - p_inf).clamp(0.0, 1.0) as f32,
            infinite,
            infinite_cdf,
        };
        let mut items: Vec<(u32, [f32; 3])> = bounded
            .iter()
            .map(|&k| {
                let (lo, hi, _, _) = row_bounds(&lights[k as usize]);
                (k, [0, 1, 2].map(|c| 0.5 * (lo[c] + hi[c])))
            })
            .collect();
        t.split(lights, group, &mut items, u32::MAX);
        t.rec = t
            .nodes
            .iter()
            .map(|n| {
                let h = [0, 1, 2].map(|c| 0.5 * (n.hi[c] - n.lo[c]));
                let mut r = [0.0f32; 10];
                r[R_CX] = 0.5 * (n.lo[0] + n.hi[0]);
                r[R_CY] = 0.5 * (n.lo[1] + n.hi[1]);
                r[R_CZ] = 0.5 * (n.lo[2] + n.hi[2]);
                r[R_R2] = h[0] * h[0] + h[1] * h[1] + h[2] * h[2];
                r[R_AX] = n.axis[0];
                r[R_AY] = n.axis[1];
                r[R_AZ] = n.axis[2];
                r[R_COS_O] = n.cos_o;
                r[R_SIN_O] = (1.0 - n.cos_o * n.cos_o).max(0.0).sqrt();
                r[R_PHI] = n.phi;
                r
            })
            .collect();
        Some(t)
    }

    /// Build the subtree over `items` (median split on the widest centroid axis, down to one
    /// emitter's lights, at most [`CLUSTER_MAX`]); returns its node index.
    fn split(
        &mut self,
        lights: &[LightRow],
        group: &[EmitterId],
        items: &mut [(u32, [f32; 3])],
        parent: u32,
    ) -> u32 {
        let at = self.nodes.len() as u32;
        self.parent.push(parent);
        let one_emitter = items
            .iter()
            .all(|&(k, _)| group[k as usize] == group[items[0].0 as usize]);
        if items.len() == 1 || (one_emitter && items.len() <= CLUSTER_MAX) {
            let c = self.cluster_start.len() as u32 - 1;
            let total: f64 = items
                .iter()
                .map(|&(k, _)| f64::from(lights[k as usize].pick))
                .sum();
            let (mut lo, mut hi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
            let mut cone: Option<([f64; 3], f64)> = None;
            let mut phi = 0.0f32;
            let mut acc = 0.0f64;
            // Sorted by light index: the cluster does not depend on the build's sort.
            let mut members: Vec<u32> = items.iter().map(|&(k, _)| k).collect();
            members.sort_unstable();
            for (j, &k) in members.iter().enumerate() {
                let l = &lights[k as usize];
                let (llo, lhi, axis, cos_o) = row_bounds(l);
                for a in 0..3 {
                    lo[a] = lo[a].min(llo[a]);
                    hi[a] = hi[a].max(lhi[a]);
                }
                let lc = (axis.map(f64::from), f64::from(cos_o));
                cone = Some(match cone {
                    None => lc,
                    Some(c) => cone_union(c, lc),
                });
                phi += power(l);
                let p = if total > 0.0 {
                    f64::from(l.pick) / total
                } else {
                    1.0 / members.len() as f64
                };
                acc += p;
                self.in_cluster[k as usize] = p as f32;
                self.cluster_lights.push(k);
                self.cluster_cdf.push(if j + 1 == members.len() {
                    1.0
                } else {
                    acc as f32
                });
                self.leaf_of[k as usize] = at;
            }
            self.cluster_start.push(self.cluster_lights.len() as u32);
            let (axis, cos_o) = cone.expect("a cluster has a light");
            self.nodes.push(LightNode {
                lo,
                hi,
                axis: axis.map(|x| x as f32),
                cos_o: cos_o as f32,
                phi,
                child: [LEAF, c],
            });
            return at;
        }
        self.nodes.push(LightNode {
            lo: [0.0; 3],
            hi: [0.0; 3],
            axis: [0.0; 3],
            cos_o: 0.0,
            phi: 0.0,
            child: [0, 0],
        });
        let (mut clo, mut chi) = ([f32::INFINITY; 3], [f32::NEG_INFINITY; 3]);
        for (_, c) in items.iter() {
            for a in 0..3 {
                clo[a] = clo[a].min(c[a]);
                chi[a] = chi[a].max(c[a]);
            }
        }
        let axis = (0..3)
            .max_by(|&a, &b| (chi[a] - clo[a]).total_cmp(&(chi[b] - clo[b])))
            .unwrap();
        // Ties broken by the light's index: the tree does not depend on the sort's internals.
        items.sort_by(|x, y| x.1[axis].total_cmp(&y.1[axis]).then(x.0.cmp(&y.0)));
        let mid = items.len() / 2;
        let (left, right) = items.split_at_mut(mid);
        let a = self.split(lights, group, left, at);
        let b = self.split(lights, group, right, at);
        let (na, nb) = (self.nodes[a as usize], self.nodes[b as usize]);
        let to64 = |v: [f32; 3]| v.map(f64::from);
        let (axis, cos_o) = cone_union(
            (to64(na.axis), f64::from(na.cos_o)),
            (to64(nb.axis), f64::from(nb.cos_o)),
        );
        self.nodes[at as usize] = LightNode {
            lo: [0, 1, 2].map(|c| na.lo[c].min(nb.lo[c])),
            hi: [0, 1, 2].map(|c| na.hi[c].max(nb.hi[c])),
            axis: axis.map(|x| x as f32),
            cos_o: cos_o as f32,
            phi: na.phi + nb.phi,
            child: [a, b],
        };
        at
    }

    /// Node `n`'s importance seen from p: φ · cos θ' / d², θ' the smallest angle between the
    /// emitting cone and the direction to p allowed by the node's bounds, d the distance to
    /// the box centre, clamped below by the box's half diagonal (inside or near a box the
    /// distance tells nothing). `importance_lanes` is the same operations in the same
    /// order, LANES at a time: the two agree bit for bit (tested), so the pmf recomputed for
    /// an emitter hit is the one sampling used.
    #[inline]
    pub fn importance(&self, n: u32, p: [f32; 3]) -> f32 {
        let r = &self.rec[n as usize];
        let (wx, wy, wz) = (p[0] - r[R_CX], p[1] - r[R_CY], p[2] - r[R_CZ]);
        let d2 = wx * wx + wy * wy + wz * wz;
        let r2 = r[R_R2];
        let dist2 = d2.max(r2);
        let near = r[R_PHI] / dist2;
        let cos_o = r[R_COS_O];
        if cos_o <= -1.0 || d2 <= r2 {
            // Every direction possible: a full cone, or p inside the box's bounding sphere.
            return near;
        }
        // θw: angle between the cone axis and the direction centre → p.
        let inv = 1.0 / d2.sqrt();
        let cos_w = (r[R_AX] * wx + r[R_AY] * wy + r[R_AZ] * wz) * inv;
        let sin_w = (1.0 - cos_w * cos_w).max(0.0).sqrt();
        // θb: half-angle the bounding sphere subtends from p.
        let sin2_b = r2 / d2;
        let cos_b = (1.0 - sin2_b).max(0.0).sqrt();
        let sin_b = sin2_b.sqrt();
        let sin_o = r[R_SIN_O];
        // cos(max(0, θw − θo)), then cos(max(0, θx − θb)).
        let (cos_x, sin_x) = if cos_w >= cos_o {
            (1.0, 0.0)
        } else {
            (
                cos_w * cos_o + sin_w * sin_o,
                (sin_w * cos_o - cos_w * sin_o).max(0.0),
            )
        };
        let cos_p = if cos_x >= cos_b {
            1.0
        } else {
            cos_x * cos_b + sin_x * sin_b
        };
        // Surfaces emit into the hemisphere of their normal: beyond 90° nothing arrives.
        if cos_p <= 0.0 {
            return 0.0;
        }
        r[R_PHI] * cos_p / dist2
    }

    /// [`Self::importance`] of nodes `n` (lanes `m`; others read node 0) from points p.
    #[inline]
    fn importance_lanes(&self, n: Vu, p: &V3, m: Vb) -> Vf {
        let bits = m.to_bitmask();
        let na = n.as_array();
        // Lanes outside m keep zeros (their result is not used).
        let mut g = [[0.0f32; LANES]; 10];
        for i in 0..LANES {
            if bits >> i & 1 != 0 {
                let q = &self.rec[na[i] as usize];
                for f in 0..10 {
                    g[f][i] = q[f];
                }
            }
        }
        let [cx, cy, cz, r2, ax, ay, az, cos_o, sin_o, phi] = g.map(Vf::new);
        let (zero, one) = (Vf::splat(0.0), Vf::splat(1.0));
        let (wx, wy, wz) = (p.x - cx, p.y - cy, p.z - cz);
        let d2 = wx * wx + wy * wy + wz * wz;
        let dist2 = d2.max(r2);
        let near = phi / dist2;
        let full = cos_o.simd_le(Vf::splat(-1.0)) | d2.simd_le(r2);
        let inv = one / d2.sqrt();
        let cos_w = (ax * wx + ay * wy + az * wz) * inv;
        let sin_w = (one - cos_w * cos_w).max(zero).sqrt();
        let sin2_b = r2 / d2;
        let cos_b = (one - sin2_b).max(zero).sqrt();
        let sin_b = sin2_b.sqrt();
        let inside_o = cos_w.simd_ge(cos_o);
        let cos_x = inside_o.select(one, cos_w * cos_o + sin_w * sin_o);
        let sin_x = inside_o.select(zero, (sin_w * cos_o - cos_w * sin_o).max(zero));
        let inside_b = cos_x.simd_ge(cos_b);
        let cos_p = inside_b.select(one, cos_x * cos_b + sin_x * sin_b);
        let far = cos_p.simd_le(zero).select(zero, phi * cos_p / dist2);
        full.select(near, far)
    }

    /// Choose a bounded light from p with u in [0, 1): (light row, probability of choosing
    /// it among the bounded lights), or None where no light can reach p.
    pub fn sample1(&self, p: [f32; 3], mut u: f32) -> Option<(u32, f32)> {
        let mut n = 0u32;
        let mut pmf = 1.0f32;
        loop {
            let node = &self.nodes[n as usize];
            if node.child[0] == LEAF {
                let k = self.in_leaf(node.child[1], u);
                return Some((k, pmf * self.in_cluster[k as usize]));
            }
            let [a, b] = node.child;
            let (ia, ib) = (self.importance(a, p), self.importance(b, p));
            let sum = ia + ib;
            if sum.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !sum.is_finite() {
                return None;
            }
            let pa = ia / sum;
            if u < pa {
                u = (u / pa).min(ONE_BELOW);
                pmf *= pa;
                n = a;
            } else {
                let pb = ib / sum;
                u = ((u - pa) / pb).clamp(0.0, ONE_BELOW);
                pmf *= pb;
                n = b;
            }
        }
    }

    /// The probability [`Self::sample1`] chooses bounded light `light` from p (the same
    /// products in the same order: root first).
    pub fn pmf1(&self, p: [f32; 3], light: u32) -> f32 {
        let Some(&leaf) = self.leaf_of.get(light as usize) else {
            return 0.0;
        };
        if leaf == NO_LIGHT {
            return 0.0;
        }
        let mut path = [0u32; MAX_DEPTH];
        let mut len = 0;
        let mut n = leaf;
        while self.parent[n as usize] != u32::MAX && len < MAX_DEPTH {
            path[len] = n;
            len += 1;
            n = self.parent[n as usize];
        }
        let mut pmf = 1.0f32;
        for &child in path[..len].iter().rev() {
            let par = &self.nodes[self.parent[child as usize] as usize];
            let [a, b] = par.child;
            let (ia, ib) = (self.importance(a, p), self.importance(b, p));
            let sum = ia + ib;
            if sum.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !sum.is_finite() {
                return 0.0;
            }
            pmf *= if child == a { ia / sum } else { ib / sum };
        }
        pmf * self.in_cluster[light as usize]
    }

    /// The light of cluster `c` that the (rescaled) uniform u selects.
    #[inline]
    fn in_leaf(&self, c: u32, u: f32) -> u32 {
        let (a, b) = (
            self.cluster_start[c as usize] as usize,
            self.cluster_start[c as usize + 1] as usize,
        );
        let j = self.cluster_cdf[a..b]
            .partition_point(|&x| x <= u)
            .min(b - a - 1);
        self.cluster_lights[a + j]
    }

    /// LANES picks from points p with uniforms u (lanes `m`): each lane's light row and its
    /// probability of being picked (the whole light-selection pmf: tree or infinite lights),
    /// and the lanes that have a light. The tree is walked by all lanes at once (one level
    /// per step, importances LANES-wide), each lane exactly as [`Self::sample1`] walks it.
    pub fn pick(&self, p: &V3, u: Vf, m: Vb) -> (Vu, Vf, Vb) {
        let mut idx = [0u32; LANES];
        let mut pick = [0.0f32; LANES];
        let mut ok = [0u32; LANES];
        // The infinite lights' share [p_tree, 1): their cdf, offset by p_tree (per lane).
        let infinite = if self.infinite.is_empty() {
            mask_f(Vu::splat(0))
        } else {
            m & u.simd_ge(Vf::splat(self.p_tree))
        };
        let ib = infinite.to_bitmask();
        if ib != 0 {
            let ua = u.as_array();
            for i in 0..LANES {
                if ib >> i & 1 == 0 {
                    continue;
                }
                let v = ua[i] - self.p_tree;
                let j = self
                    .infinite_cdf
                    .partition_point(|&c| c <= v)
                    .min(self.infinite.len() - 1);
                let prev = if j == 0 {
                    0.0
                } else {
                    self.infinite_cdf[j - 1]
                };
                idx[i] = self.infinite[j];
                pick[i] = self.infinite_cdf[j] - prev;
                ok[i] = u32::MAX;
            }
        }
        let mut walking = m & !infinite;
        let one_below = Vf::splat(ONE_BELOW);
        let mut uu = (u / Vf::splat(self.p_tree)).min(one_below);
        let mut node = Vu::splat(0);
        let mut pmf = Vf::splat(1.0);
        let mut failed = mask_f(Vu::splat(0));
        for _ in 0..MAX_DEPTH {
            // Lanes at an interior node step down; lanes at a leaf are done.
            let bits = walking.to_bitmask();
            if bits == 0 {
                break;
            }
            let na = node.as_array();
            let (mut a, mut b) = ([0u32; LANES], [0u32; LANES]);
            let mut interior = [0u32; LANES];
            for i in 0..LANES {
                if bits >> i & 1 != 0 {
                    let k = na[i] as usize;
                    let [c0, c1] = self.nodes[k].child;
                    a[i] = c0;
                    b[i] = c1;
                    interior[i] = if c0 == LEAF { 0 } else { u32::MAX };
                }
            }
            walking &= mask_f(Vu::new(interior));
            if walking.to_bitmask() == 0 {
                break;
            }
            let (a, b) = (Vu::new(a), Vu::new(b));
            let ia = self.importance_lanes(a, p, walking);
            let ib = self.importance_lanes(b, p, walking);
            let sum = ia + ib;
            let good = sum.simd_gt(Vf::splat(0.0)) & sum.simd_lt(Vf::splat(f32::INFINITY));
            failed |= walking & !good;
            walking &= good;
            let pa = ia / sum;
            let pb = ib / sum;
            let go_a = uu.simd_lt(pa);
            let ua = (uu / pa).min(one_below);
            let ub = ((uu - pa) / pb).max(Vf::splat(0.0)).min(one_below);
            uu = walking.select(go_a.select(ua, ub), uu);
            pmf = walking.select(pmf * go_a.select(pa, pb), pmf);
            node = mask_u(walking).select(mask_u(go_a).select(a, b), node);
        }
        let tree = m & !infinite & !failed;
        let tb = tree.to_bitmask();
        let na = node.as_array();
        let pa = pmf.as_array();
        let ua_left = uu.as_array();
        for i in 0..LANES {
            if tb >> i & 1 == 0 {
                continue;
            }
            let k = self.in_leaf(self.nodes[na[i] as usize].child[1], ua_left[i]);
            idx[i] = k;
            pick[i] = pa[i] * self.in_cluster[k as usize] * self.p_tree;
            ok[i] = if pick[i] > 0.0 { u32::MAX } else { 0 };
        }
        (Vu::new(idx), Vf::new(pick), mask_f(Vu::new(ok)))
    }

    /// The light-selection probability of light rows `light` from points p (lanes `m`;
    /// NO_LIGHT lanes and others 0): what [`Self::pick`] gives them.
    pub fn pick_pdf(&self, light: Vu, p: &V3, m: Vb, rows: &[LightRow]) -> Vf {
        let (px, py, pz) = (p.x.as_array(), p.y.as_array(), p.z.as_array());
        let la = light.as_array();
        let bits = m.to_bitmask();
        let mut out = [0.0f32; LANES];
        for i in 0..LANES {
            if bits >> i & 1 == 0 || la[i] == NO_LIGHT {
                continue;
            }
            let k = la[i];
            out[i] = if self.leaf_of[k as usize] == NO_LIGHT {
                rows[k as usize].pick
            } else {
                self.pmf1([px[i], py[i], pz[i]], k) * self.p_tree
            };
        }
        Vf::new(out)
    }
}

/// The largest f32 below 1.
const ONE_BELOW: f32 = 1.0 - f32::EPSILON / 2.0;

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(p: [f32; 3], n_up: bool, pick: f32) -> LightRow {
        let (u, v, n) = if n_up {
            ([0.1, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 1.0])
        } else {
            ([0.0, 0.1, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, -1.0])
        };
        LightRow {
            kind: LIGHT_TRIANGLE,
            p,
            u,
            v,
            n,
            pick,
            le: [1.0, 2.0, 0.5],
            inv_area: 200.0,
            ..Default::default()
        }
    }

    /// Every third light in one emitter for odd n, each its own for even n.
    fn groups(rows: &[LightRow], n: usize) -> Vec<EmitterId> {
        (0..rows.len() as u32)
            .map(|k| (0, if n % 2 == 1 { k / 3 } else { k }))
            .collect()
    }

    struct Lcg(u64);
    impl Lcg {
        fn f(&mut self) -> f32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 40) as f32 / (1u64 << 24) as f32
        }
    }

    fn scene(n: usize, rng: &mut Lcg) -> Vec<LightRow> {
        let mut v: Vec<LightRow> = (0..n)
            .map(|_| {
                let p = [rng.f() * 10.0 - 5.0, rng.f() * 10.0 - 5.0, rng.f() * 4.0];
                tri(p, rng.f() < 0.5, 0.0)
            })
            .collect();
        // A sphere, a point light, a two-sided triangle, and an environment light.
        v.push(LightRow {
            kind: LIGHT_SPHERE,
            p: [1.0, 2.0, 3.0],
            radius: 0.5,
            le: [3.0; 3],
            inv_area: 1.0 / std::f32::consts::PI,
            ..Default::default()
        });
        v.push(LightRow {
            kind: super::super::tables::LIGHT_POINT,
            p: [-2.0, 0.0, 1.0],
            le: [0.5; 3],
            ..Default::default()
        });
        let mut t2 = tri([0.0, 0.0, 2.0], true, 0.0);
        t2.two_sided = u32::MAX;
        v.push(t2);
        v.push(LightRow {
            kind: LIGHT_ENV,
            ..Default::default()
        });
        let m = v.len() as f32;
        for l in &mut v {
            l.pick = 1.0 / m;
        }
        v
    }

    /// Over all lights the picks sum to 1 wherever some light is possible, and each light's
    /// pmf is what sampling returns for it.
    #[test]
    fn pmf_sums_to_one_and_matches_sampling() {
        let mut rng = Lcg(7);
        for n in [1usize, 2, 3, 7, 40] {
            let rows = scene(n, &mut rng);
            let t = LightTree::build(&rows, &groups(&rows, n)).unwrap();
            for _ in 0..200 {
                let p = [
                    rng.f() * 14.0 - 7.0,
                    rng.f() * 14.0 - 7.0,
                    rng.f() * 8.0 - 2.0,
                ];
                let total: f64 = (0..rows.len() as u32)
                    .map(|k| {
                        if t.leaf_of[k as usize] == NO_LIGHT {
                            f64::from(rows[k as usize].pick)
                        } else {
                            f64::from(t.pmf1(p, k) * t.p_tree)
                        }
                    })
                    .sum();
                // At most 1: a walk can end at a node whose children both bound zero while
                // it did not (the parent's bound is looser): that sample is lost, never
                // biased, as long as every light that reaches p has a pmf above 0.
                assert!(total <= 1.0 + 1e-5, "n {n} p {p:?}: {total}");
                for (k, l) in rows.iter().enumerate() {
                    if t.leaf_of[k] == NO_LIGHT {
                        continue;
                    }
                    let reaches = l.kind != LIGHT_TRIANGLE
                        || l.two_sided != 0
                        || (0..3).map(|c| (p[c] - l.p[c]) * l.n[c]).sum::<f32>() > 1e-4;
                    if reaches {
                        assert!(
                            t.pmf1(p, k as u32) > 0.0,
                            "n {n} p {p:?}: light {k} unreachable"
                        );
                    }
                }
                for _ in 0..20 {
                    let u = rng.f();
                    if let Some((k, pm)) = t.sample1(p, u) {
                        assert_eq!(pm, t.pmf1(p, k), "n {n} p {p:?} light {k}");
                    }
                }
            }
        }
    }

    /// Sampling frequencies follow the pmf (chi-square over the lights at one point).
    #[test]
    fn sampling_frequencies_follow_the_pmf() {
        let mut rng = Lcg(11);
        let rows = scene(31, &mut rng);
        let t = LightTree::build(&rows, &groups(&rows, 31)).unwrap();
        let p = [0.5, -0.3, 1.0];
        let n = 200_000;
        let mut counts = vec![0u64; rows.len()];
        let mut lost = 0u64;
        for i in 0..n {
            let u = (i as f32 + 0.5) / n as f32;
            match t.sample1(p, u) {
                Some((k, _)) => counts[k as usize] += 1,
                None => lost += 1,
            }
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        let mut total = 0.0;
        for k in 0..rows.len() as u32 {
            if t.leaf_of[k as usize] != NO_LIGHT {
                total += f64::from(t.pmf1(p, k));
            }
        }
        let e_lost = (1.0 - total).max(0.0) * n as f64;
        assert!(
            (lost as f64 - e_lost).abs() <= 1.0 + 1e-3 * n as f64,
            "lost {lost} vs {e_lost}"
        );
        for k in 0..rows.len() as u32 {
            if t.leaf_of[k as usize] == NO_LIGHT {
                continue;
            }
            let e = f64::from(t.pmf1(p, k)) * n as f64;
            if e > 0.0 {
                chi2 += (counts[k as usize] as f64 - e).powi(2) / e;
                dof += 1;
            } else {
                assert_eq!(counts[k as usize], 0, "light {k} has pmf 0 but was sampled");
            }
        }
        // Stratified u: far below the chi-square's 99.9 % point for dof ≤ 33 (≈ 63).
        assert!(chi2 < 63.0, "chi2 {chi2} over {dof} lights");
    }

    /// A light facing away from p is never picked; one facing it is.
    #[test]
    fn lights_facing_away_get_nothing() {
        let rows = vec![
            tri([0.0, 0.0, 1.0], false, 0.5), // faces down
            tri([0.0, 0.0, -1.0], true, 0.5), // faces up
        ];
        let t = LightTree::build(&rows, &[(0, 0), (0, 1)]).unwrap();
        // Above both: only the upward-facing one (below p) can reach p.
        let p = [0.0, 0.0, 3.0];
        assert_eq!(t.pmf1(p, 0), 0.0);
        assert_eq!(t.pmf1(p, 1), 1.0);
        // Between them: both.
        let p = [0.03, 0.03, 0.0];
        assert!(t.pmf1(p, 0) > 0.0 && t.pmf1(p, 1) > 0.0);
    }

    /// Every member's normal lies inside the union cone.
    #[test]
    fn cone_union_holds_both() {
        let mut rng = Lcg(3);
        for _ in 0..2000 {
            let mut dir = || {
                let v = [rng.f() - 0.5, rng.f() - 0.5, rng.f() - 0.5].map(f64::from);
                let l = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                v.map(|x| x / l)
            };
            let (a, b) = (dir(), dir());
            let (ca, cb) = (f64::from(rng.f()), f64::from(rng.f() * 2.0 - 1.0));
            let (w, c) = cone_union((a, ca), (b, cb));
            if c <= -1.0 {
                continue;
            }
            let ang = |x: [f64; 3], y: [f64; 3]| {
                (x[0] * y[0] + x[1] * y[1] + x[2] * y[2])
                    .clamp(-1.0, 1.0)
                    .acos()
            };
            let t = c.acos();
            assert!(ang(w, a) + ca.acos() <= t + 1e-5, "a inside");
            assert!(ang(w, b) + cb.acos() <= t + 1e-5, "b inside");
        }
    }

    /// The LANES-wide walk and importance agree bit for bit with the scalar ones, and the
    /// pmf recomputed for a light (`pick_pdf`, used at emitter hits) is the one sampled.
    #[test]
    #[allow(clippy::needless_range_loop)] // lanes index several arrays at once
    fn lane_walk_equals_scalar_walk() {
        let mut rng = Lcg(5);
        for n in [2usize, 5, 40, 201, 900] {
            let rows = scene(n, &mut rng);
            let t = LightTree::build(&rows, &groups(&rows, n)).unwrap();
            for _ in 0..200 {
                let mut pts = [[0.0f32; 3]; LANES];
                let mut us = [0.0f32; LANES];
                for i in 0..LANES {
                    pts[i] = [
                        rng.f() * 14.0 - 7.0,
                        rng.f() * 14.0 - 7.0,
                        rng.f() * 8.0 - 2.0,
                    ];
                    us[i] = rng.f();
                }
                let p = V3::new(
                    Vf::new(pts.map(|q| q[0])),
                    Vf::new(pts.map(|q| q[1])),
                    Vf::new(pts.map(|q| q[2])),
                );
                let all = mask_f(Vu::splat(u32::MAX));
                let (idx, pick, ok) = t.pick(&p, Vf::new(us), all);
                let back = t.pick_pdf(idx, &p, ok, &rows);
                let okb = ok.to_bitmask();
                for i in 0..LANES {
                    let k = idx.as_array()[i];
                    if us[i] >= t.p_tree {
                        assert_eq!(pick.as_array()[i], rows[k as usize].pick);
                        continue;
                    }
                    let v = (us[i] / t.p_tree).min(ONE_BELOW);
                    match t.sample1(pts[i], v) {
                        Some((ks, pm)) => {
                            assert!(okb >> i & 1 != 0);
                            assert_eq!(k, ks, "n {n} lane {i}");
                            assert_eq!(pick.as_array()[i], pm * t.p_tree, "n {n} lane {i}");
                            assert_eq!(back.as_array()[i], pick.as_array()[i], "n {n} lane {i}");
                        }
                        None => assert_eq!(okb >> i & 1, 0, "n {n} lane {i}"),
                    }
                }
                // The lane importance equals the scalar one for every node.
                for node in 0..t.nodes.len() as u32 {
                    let v = t.importance_lanes(Vu::splat(node), &p, all);
                    for i in 0..LANES {
                        assert_eq!(
                            v.as_array()[i].to_bits(),
                            t.importance(node, pts[i]).to_bits(),
                            "node {node} lane {i}"
                        );
                    }
                }
            }
        }
    }
}
