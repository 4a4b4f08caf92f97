//! The ray-query engines the stages trace through: the [`Tracer`] trait, the wide BVH as one
//! ([`BvhTracer`]), the world's analytic shapes as the accelerator takes them
//! ([`analytic_set`]), and the library's policy for choosing an engine ([`TracerKind`],
//! [`make_tracer`], [`DEFAULT_TRACER`]). The brute-force engine is in [`super::soup`].

use super::alpha::AlphaMasks;
use super::analytic::{AnalyticKind, AnalyticSet};
use super::soup::TriangleSoup;
use super::{BuildOptions, Bvh, Traversal, TriTest};
use crate::ray::queue::{HitQueue, RayQueue};
use crate::scene::compiled::CompiledScene;
use crate::scene::desc::Geometry;
use crate::{Error, Result};

/// Closest-hit and any-hit queries over a whole queue.
pub trait Tracer: Sync {
    /// For each ray row `0..rays.len()`: the closest hit with t in (tmin, tmax), or a miss
    /// (t = +inf, prim = NO_HIT). `hits` is resized to the ray count.
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue);
    /// For each ray row: `occluded[i] = 1` if anything lies at t in (tmin, tmax), else 0.
    /// `occluded` must hold at least the padded ray count.
    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]);
}

/// The world's analytic shapes as the accelerator and the shading stage use them (shape k of
/// `world.analytic` is entry k).
pub fn analytic_set(world: &CompiledScene) -> Result<AnalyticSet> {
    let mut set = AnalyticSet::new();
    for a in &world.analytic {
        if let Geometry::Sdf(sh) = &a.geometry {
            set.push_sdf(sh, &a.to_world)
                .map_err(|e| Error::new(format!("{}: shape '{}': {e}", world.source, a.name)))?;
            continue;
        }
        let (kind, poly): (AnalyticKind, &[[f32; 2]]) = match &a.geometry {
            Geometry::Sphere => (AnalyticKind::Sphere, &[]),
            Geometry::Plane => (AnalyticKind::Plane, &[]),
            Geometry::Disk => (AnalyticKind::Disk, &[]),
            Geometry::Box => (AnalyticKind::Box, &[]),
            Geometry::Cone {
                r0,
                r1,
                cap_bottom,
                cap_top,
            } => (
                AnalyticKind::Cone {
                    r0: *r0,
                    r1: *r1,
                    caps: u32::from(*cap_bottom) | (u32::from(*cap_top) << 1),
                },
                &[],
            ),
            Geometry::Polygon { vertices } => (
                AnalyticKind::Polygon {
                    first: 0,
                    count: vertices.len() as u32,
                },
                vertices.as_slice(),
            ),
            Geometry::Triangles { .. } => unreachable!("triangles are not analytic"),
            Geometry::Sdf(_) => unreachable!("pushed above"),
        };
        set.push(kind, &a.to_world, poly)
            .map_err(|e| Error::new(format!("{}: shape '{}': {e}", world.source, a.name)))?;
    }
    Ok(set)
}

/// The project's wide BVH (`crate::accel`) as a [`Tracer`]: `Auto` traversal (packet for
/// coherent LANES groups such as camera rays, single-ray otherwise, decided per group).
pub struct BvhTracer {
    pub bvh: Bvh,
    pub traversal: Traversal,
}

impl BvhTracer {
    /// Build over all triangles (validated non-degenerate) and analytic shapes of the world,
    /// in one tree.
    pub fn new(world: &CompiledScene, test: TriTest) -> Result<Self> {
        let opts = BuildOptions {
            tri_test: test,
            ..BuildOptions::default()
        };
        let (bvh, _) = if world.analytic.is_empty() {
            Bvh::build(&world.positions, &world.triangles, |_| true, &opts)
        } else {
            // A compiled world has checked every shape's f32 map (scene::shape_map), so this
            // cannot fail for one; a hand-made CompiledScene gets the error.
            let set = analytic_set(world)?;
            Bvh::build_scene(&world.positions, &world.triangles, |_| true, &set, &opts)
        };
        let mut bvh = bvh;
        bvh.set_alpha(AlphaMasks::from_world(world)?.map(std::sync::Arc::new));
        Ok(Self {
            bvh,
            traversal: Traversal::Auto,
        })
    }
}

impl Tracer for BvhTracer {
    fn intersect_closest(&self, rays: &RayQueue, hits: &mut HitQueue) {
        self.bvh.intersect(rays, hits, self.traversal);
    }

    fn occluded(&self, rays: &RayQueue, occluded: &mut [u8]) {
        self.bvh.occluded(rays, occluded, self.traversal);
    }
}

/// Which ray-query engine renders: the wide BVH or the brute-force triangle loop.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TracerKind {
    /// `crate::accel::Bvh`, Möller–Trumbore leaves.
    Bvh,
    /// `crate::accel::Bvh`, watertight leaves (Woop et al. 2013).
    BvhWatertight,
    /// Every ray against every triangle (for tiny scenes and as an oracle).
    Soup,
    /// Soup up to `SOUP_MAX_TRIANGLES` triangles, else the BVH.
    Auto,
}

/// Measured on the 36-triangle Cornell box, 512², 16 spp, 2 threads (loaded machine): the
/// brute-force loop 3.5 s, the BVH 5.9 s (Möller–Trumbore) / 7.4 s (watertight). Re-measured
/// after the wavefront speed-up (docs/render-profile.md): 256², 16 spp, 1 thread, median user
/// time of 5 interleaved runs, soup 0.27 s, BVH 0.65 s. The tree only pays once there are far
/// more triangles than a few LANES groups.
pub const SOUP_MAX_TRIANGLES: usize = 64;

impl TracerKind {
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "bvh" => Some(Self::Bvh),
            "bvh-watertight" => Some(Self::BvhWatertight),
            "soup" => Some(Self::Soup),
            "auto" => Some(Self::Auto),
            _ => None,
        }
    }
}

/// Most analytic shapes `Auto` still sends to the brute-force loop (with at most
/// [`SOUP_MAX_TRIANGLES`] triangles, and no signed-distance shape, whose march a BVH box
/// culls): each costs about one triangle group's test per LANES rays. Measured on the glass
/// scene (36 triangles, 2 spheres): see BENCHMARKS.md ("soup with analytic shapes").
pub const SOUP_MAX_ANALYTIC: usize = 8;

/// Whether `Auto` renders `world` with the brute-force loop.
pub fn soup_fits(world: &CompiledScene) -> bool {
    world.triangles.len() <= SOUP_MAX_TRIANGLES
        && world.analytic.len() <= SOUP_MAX_ANALYTIC
        && !world
            .analytic
            .iter()
            .any(|a| matches!(a.geometry, Geometry::Sdf(_)))
}

/// The default engine (see BENCHMARKS.md for the measurement behind it).
pub const DEFAULT_TRACER: TracerKind = TracerKind::Auto;

/// The engine `kind` asks for, built for `world`, and its name. `Auto` picks the soup for
/// small scenes ([`soup_fits`]) and the BVH otherwise; the soup traces the analytic shapes
/// too (every one against every ray group).
pub fn make_tracer(
    world: &CompiledScene,
    kind: TracerKind,
) -> Result<(Box<dyn Tracer>, &'static str)> {
    let analytic = !world.analytic.is_empty();
    let kind = match kind {
        TracerKind::Auto if soup_fits(world) => TracerKind::Soup,
        TracerKind::Auto => TracerKind::Bvh,
        k => k,
    };
    Ok(match kind {
        TracerKind::Bvh => (Box::new(BvhTracer::new(world, TriTest::Fast)?), "bvh"),
        TracerKind::BvhWatertight => (
            Box::new(BvhTracer::new(world, TriTest::Watertight)?),
            "bvh-watertight",
        ),
        TracerKind::Soup | TracerKind::Auto => (
            Box::new(
                if analytic {
                    TriangleSoup::with_analytic(world)?
                } else {
                    TriangleSoup::new(world)
                }
                .with_masks(world)?,
            ),
            "soup",
        ),
    })
}
