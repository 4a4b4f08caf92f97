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
    f.microfacet() && f.bsdf_kinds().iter().filter(|k| k.0).count() >= 2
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

/// Sort the rows of `rays`/`hits`/`rows` by group into `to_rays`/`to_hits`/`to_rows`, stably,
/// every column (`soa!`'s `gather_rows`: also `eta2` and the cone's, 3 of the 19 columns,
/// which only some scenes read). Returns false, writing nothing, when fewer than two BSDF kinds
/// have rows (black rows and misses are cheap under a mask: the sort would not pay).
#[allow(clippy::too_many_arguments)]
pub fn sort_by_material(
    tables: &ShadeTables,
    rays: &RayQueue,
    hits: &HitQueue,
    rows: &PathRows,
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
    let perm = &perm[..];
    to_rays.gather_rows(rays, perm);
    to_hits.gather_rows(hits, perm);
    to_rows.gather_rows(rows, perm);
    true
}
