//! Stage `sort_by_material` (issue 15 item 2, `ShadeOrder::Sorted`): before shading, a stable
//! counting sort of the queue's rows by the material kind of their hit (`MAT_*` of the hit
//! primitive's material row; misses and empty rows in a group of their own), so that shading's
//! LANES-row groups mostly hold one kind and run one BSDF's code instead of each kind present
//! under a mask.
//!
//! What moves: the ray and hit columns and the `PathRows` columns that travel with them (all
//! indexed by queue position; `PathState` stays by slot). Shading writes its outputs row for row,
//! so the next queue follows the sorted order; every path's numbers are keyed by (pixel,
//! sample, bounce) and its radiance adds are per slot, in bounce order, so the image is the same
//! bit for bit (tests/shade_order.rs).
//!
//! The key is the material row's own kind: a blend is its own group (its component is picked
//! per vertex inside shading), and an SDF part with a material of its own sorts by its
//! primitive's (both only lose coherence, never change a number).

use super::paths::PathRows;
use super::shade::tables::{MATERIAL_KINDS, MAT_BLACK, W_MATERIAL};
use super::shade::{ShadeTables, NO_PATH};
use crate::ray::queue::{HitQueue, RayQueue, NO_HIT};
use crate::scene::compiled::Features;

/// Whether sorting can pay in a scene with these features: only with at least two BSDF kinds
/// (black, which only ends paths, not counted) one of which is a microfacet BSDF (rough
/// conductor, dielectric or plastic: the expensive code a mask would run over lanes of other
/// kinds). Measured (docs/render-profile.md, "Material-coherent shading"): the spaceship
/// shades 17–33 % faster sorted; a scene of one kind (Cornell) has nothing to gain, and one of
/// cheap kinds only (scenes/primitives.toml: diffuse, Phong, mirror, glass, glossy) gained
/// less in shading than the sort cost. Those shade as the queue comes, with no time in the
/// sort.
pub fn worth_sorting(f: &Features) -> bool {
    if !(f.rough_conductor || f.rough_dielectric || f.rough_plastic) {
        return false;
    }
    let kinds = [
        f.diffuse,
        f.phong,
        f.mirror,
        f.dielectric,
        f.glossy,
        f.conductor,
        f.rough_conductor,
        f.plastic,
        f.rough_plastic,
        f.rough_dielectric,
        f.thin_dielectric,
        f.blend,
    ];
    kinds.iter().filter(|&&k| k).count() >= 2
}

/// Sort groups: one per material kind, then misses (and rows without a path).
pub const SORT_GROUPS: usize = MATERIAL_KINDS + 1;

/// Reused buffers of the sort (no allocation once grown).
#[derive(Default)]
pub struct SortScratch {
    key: Vec<u8>,
    /// `perm[k]`: the source row of sorted row k.
    perm: Vec<u32>,
}

/// Group of each material row's kind, per primitive: looked up through the primitive's
/// material (`tables.prims[prim][W_MATERIAL]`, then `tables.materials[..].kind`).
#[inline(always)]
fn group(tables: &ShadeTables, prim: u32, path: u32) -> u8 {
    if prim == NO_HIT || path == NO_PATH {
        return MATERIAL_KINDS as u8;
    }
    let m = tables.prims[prim as usize].0[W_MATERIAL] as usize;
    (tables.materials[m].kind as usize).min(MATERIAL_KINDS - 1) as u8
}

/// Copy column rows through `perm` (`to[k] = from[perm[k]]`).
macro_rules! gather_cols {
    ($perm:expr, [$(($from:expr, $to:expr)),* $(,)?]) => {{
        let perm: &[u32] = $perm;
        $(
            for (d, &s) in $to[..perm.len()].iter_mut().zip(perm) {
                *d = $from[s as usize];
            }
        )*
    }};
}

/// Sort the rows of `rays`/`hits`/`rows` by group into `to_rays`/`to_hits`/`to_rows`, stably.
/// `carry_eta`/`carry_cone`: also the `eta2` and cone columns (read only in scenes that have
/// them, as in `compact_paths`). Returns false, writing nothing, when fewer than two BSDF
/// kinds have rows (black rows and misses are cheap under a mask: the sort would not pay).
#[allow(clippy::too_many_arguments)]
pub fn sort_by_material(
    tables: &ShadeTables,
    rays: &RayQueue,
    hits: &HitQueue,
    rows: &PathRows,
    carry_eta: bool,
    carry_cone: bool,
    scratch: &mut SortScratch,
    to_rays: &mut RayQueue,
    to_hits: &mut HitQueue,
    to_rows: &mut PathRows,
) -> bool {
    let n = rays.len();
    let SortScratch { key, perm } = scratch;
    key.clear();
    key.extend(
        hits.prim[..n]
            .iter()
            .zip(&rays.path[..n])
            .map(|(&p, &s)| group(tables, p, s)),
    );
    let mut count = [0u32; SORT_GROUPS];
    for &k in key.iter() {
        count[k as usize] += 1;
    }
    let bsdf_groups = (0..MATERIAL_KINDS)
        .filter(|&k| k != MAT_BLACK as usize && count[k] > 0)
        .count();
    if bsdf_groups < 2 {
        return false;
    }
    let mut start = [0u32; SORT_GROUPS];
    let mut acc = 0;
    for (s, c) in start.iter_mut().zip(count) {
        *s = acc;
        acc += c;
    }
    perm.clear();
    perm.resize(n, 0);
    for (i, &k) in key.iter().enumerate() {
        let at = &mut start[k as usize];
        perm[*at as usize] = i as u32;
        *at += 1;
    }
    to_rays.set_len(n);
    to_hits.set_len(n);
    to_rows.set_len(n);
    let perm = &perm[..];
    gather_cols!(
        perm,
        [
            (rays.ox, to_rays.ox),
            (rays.oy, to_rays.oy),
            (rays.oz, to_rays.oz),
            (rays.dx, to_rays.dx),
            (rays.dy, to_rays.dy),
            (rays.dz, to_rays.dz),
            (rays.tmin, to_rays.tmin),
            (rays.tmax, to_rays.tmax),
            (rays.path, to_rays.path),
            (hits.t, to_hits.t),
            (hits.prim, to_hits.prim),
            (hits.u, to_hits.u),
            (hits.v, to_hits.v),
            (rows.tr, to_rows.tr),
            (rows.tg, to_rows.tg),
            (rows.tb, to_rows.tb),
            (rows.depth, to_rows.depth),
            (rows.last_pdf, to_rows.last_pdf),
            (rows.rng, to_rows.rng),
        ]
    );
    if carry_eta {
        gather_cols!(perm, [(rows.eta2, to_rows.eta2)]);
    }
    if carry_cone {
        gather_cols!(
            perm,
            [(rows.cone_w, to_rows.cone_w), (rows.cone_g, to_rows.cone_g)]
        );
    }
    true
}
