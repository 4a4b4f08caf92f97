//! Stage `trace_shadow_rays`: any-hit over the dense shadow queue; every unoccluded shadow ray
//! adds its payload to its path's radiance.

use super::paths::{PathState, ShadowQueue};
use crate::accel::tracer::Tracer;

/// Trace `shadow` (dense: every row is a real shadow ray) and add the contributions of the
/// unblocked ones to the slot radiance. `occluded` is scratch of at least the padded queue
/// length. Each path has at most one shadow ray per bounce, and this stage runs after the
/// bounce's emission was added, so the additions per path happen in bounce order whatever the
/// queue layout (determinism).
pub fn trace_shadow_rays(
    tracer: &dyn Tracer,
    shadow: &ShadowQueue,
    occluded: &mut Vec<u8>,
    paths: &mut PathState,
) {
    let n = shadow.len();
    if n == 0 {
        return;
    }
    let padded = shadow.rays.ox.len();
    // Grows once per worker, then only overwritten (the tracer writes every row).
    if occluded.len() < padded {
        occluded.resize(padded, 1);
    }
    tracer.occluded(&shadow.rays, occluded);
    let pay = &shadow.payload;
    for (i, &occ) in occluded[..n].iter().enumerate() {
        if occ == 0 {
            paths.add_radiance(
                shadow.rays.path[i] as usize,
                [pay.cr[i], pay.cg[i], pay.cb[i]],
            );
        }
    }
}
