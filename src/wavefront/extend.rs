//! Stage `compact_paths` (and its twin for shadow rays): routing. Rows whose `path` is
//! `NO_PATH` are dropped and the rest are packed, in order, into a dense queue — no holes, no
//! dead lanes for the next intersect stage. Order is kept so that the wave is the same
//! computation whatever its size.

use super::paths::ShadowQueue;
use super::queue::RayQueue;
use super::shade::NO_PATH;

/// Pack the live rows of `from` (path != NO_PATH) into `to`; returns how many.
pub fn compact_paths(from: &RayQueue, to: &mut RayQueue) -> usize {
    let n = from.len();
    to.resize(n);
    let mut k = 0;
    for i in 0..n {
        if from.path[i] != NO_PATH {
            copy_ray(from, i, to, k);
            k += 1;
        }
    }
    to.resize(k);
    k
}

/// Pack the real shadow rays of `from` into `to`, payload with them; returns how many.
pub fn compact_shadow_rays(from: &ShadowQueue, to: &mut ShadowQueue) -> usize {
    let n = from.len();
    to.resize(n);
    let mut k = 0;
    for i in 0..n {
        if from.rays.path[i] != NO_PATH {
            copy_ray(&from.rays, i, &mut to.rays, k);
            to.payload.cr[k] = from.payload.cr[i];
            to.payload.cg[k] = from.payload.cg[i];
            to.payload.cb[k] = from.payload.cb[i];
            k += 1;
        }
    }
    to.resize(k);
    k
}

#[inline(always)]
fn copy_ray(from: &RayQueue, i: usize, to: &mut RayQueue, k: usize) {
    to.ox[k] = from.ox[i];
    to.oy[k] = from.oy[i];
    to.oz[k] = from.oz[i];
    to.dx[k] = from.dx[i];
    to.dy[k] = from.dy[i];
    to.dz[k] = from.dz[i];
    to.tmin[k] = from.tmin[i];
    to.tmax[k] = from.tmax[i];
    to.path[k] = from.path[i];
}
