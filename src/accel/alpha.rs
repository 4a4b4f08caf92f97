//! Alpha masks inside traversal (any-hit filtering): a candidate hit on a masked triangle is
//! accepted only when a per-(ray, primitive) uniform number falls below the surface's opacity
//! at the hit's (u, v); otherwise traversal goes on past it, for closest-hit and shadow rays
//! alike. This is the stochastic alpha test of Mitsuba 3's `mask` BSDF and of glTF's
//! `alphaMode: BLEND` read as coverage: a constant opacity α stops a fraction α of the rays
//! and lets 1 − α through.
//!
//! The number is `unit_from_bits1` of the lowbias32 chain (`luch_kernels::rng::hash_step`)
//! over the ray's origin and direction bits and the primitive id: it depends only on the ray
//! itself, never on its queue slot, tile or thread, so images stay bit-identical for any
//! thread count and tile size, and the single-ray, packet and brute-force engines take the
//! same decision for the same ray (their barycentrics may differ in the last bit, which only
//! matters where a texture's value is within that of the ray's number).
//!
//! Cost: nothing in scenes without a mask. Traversal is monomorphised on the triangle test
//! (`single::Tester`); [`Masked`] wraps a test with `MASKED = true`, and each traversal kind
//! has one `if T::MASKED` line after its leaf test, compiled out for the plain tests. The
//! engines only pick the masked variant when the scene has a masked material.

use super::layout::TriBlock;
use super::single::Tester;
use crate::scene::compiled::CompiledScene;
use crate::scene::desc::{Opacity, TexFilter, TexWrap, TextureDesc};
use crate::scene::image::luminance;
use crate::{Error, Result};
use luch_kernels::lanes::{Ray1, RayLanes, V3};
use luch_kernels::rng::{hash_step, unit_from_bits1};
use luch_kernels::simd::{self as s, Vb, Vf, Vu};
use luch_kernels::texture::{bitmap_taps, checkerboard, UvMap, WRAP_CLAMP, WRAP_MIRROR};
use luch_kernels::triangle::TriHit;

/// `tri_mask` entry of an opaque triangle.
pub const OPAQUE: u32 = u32::MAX;

/// The masked triangles of a scene: which mask each uses and their corner (u, v)s.
#[derive(Clone, Debug)]
pub struct AlphaMasks {
    /// Per triangle (input order = BVH primitive id): index into `masks`, or `OPAQUE`.
    tri_mask: Vec<u32>,
    /// Per triangle, its corners' (u, v) (the scene's `tri_uv`).
    uv: Vec<[[f32; 2]; 3]>,
    masks: Vec<Opacity>,
}

/// The opacity of material `m`, when it has a mask that is not fully opaque.
fn masked(world: &CompiledScene, m: u32) -> Option<&Opacity> {
    world
        .materials
        .get(m as usize)
        .and_then(|d| d.opacity.as_ref())
        .filter(|o| !matches!(o, Opacity::Value(v) if *v >= 1.0))
}

impl AlphaMasks {
    /// Refuse a masked analytic shape (an error naming it): masks are for triangles.
    pub fn check_analytic(world: &CompiledScene) -> Result<()> {
        for a in &world.analytic {
            if masked(world, a.material).is_some() {
                return Err(Error::new(format!(
                    "{}: shape '{}': opacity masks are supported on triangle meshes only \
                     (give the shape as a mesh)",
                    world.source, a.name
                )));
            }
        }
        Ok(())
    }

    /// The world's masks, or None when no triangle has one (the engines then run the plain
    /// traversal). A masked analytic shape is an error naming it.
    pub fn from_world(world: &CompiledScene) -> Result<Option<AlphaMasks>> {
        Self::check_analytic(world)?;
        let mut index = vec![OPAQUE; world.materials.len()];
        let mut masks = Vec::new();
        for (k, slot) in index.iter_mut().enumerate() {
            if let Some(o) = masked(world, k as u32) {
                *slot = masks.len() as u32;
                masks.push(o.clone());
            }
        }
        if masks.is_empty() {
            return Ok(None);
        }
        let tri_mask: Vec<u32> = world
            .tri_material
            .iter()
            .map(|&m| index.get(m as usize).copied().unwrap_or(OPAQUE))
            .collect();
        if tri_mask.iter().all(|&m| m == OPAQUE) {
            return Ok(None);
        }
        let uv = if world.tri_uv.len() == world.triangles.len() {
            world.tri_uv.clone()
        } else {
            vec![crate::scene::desc::DEFAULT_CORNER_UVS; world.triangles.len()]
        };
        Ok(Some(AlphaMasks {
            tri_mask,
            uv,
            masks,
        }))
    }

    /// Masks for hand-made tests: triangle i uses `masks[tri_mask[i]]` (or none), with corner
    /// (u, v)s `uv`.
    pub fn new(tri_mask: Vec<u32>, uv: Vec<[[f32; 2]; 3]>, masks: Vec<Opacity>) -> Self {
        assert_eq!(tri_mask.len(), uv.len());
        Self {
            tri_mask,
            uv,
            masks,
        }
    }

    /// The opacity of triangle `prim` at barycentrics (b1, b2) of its second and third corner
    /// (1 for an unmasked triangle).
    pub fn opacity(&self, prim: u32, b1: f32, b2: f32) -> f32 {
        let Some(&m) = self.tri_mask.get(prim as usize) else {
            return 1.0;
        };
        if m == OPAQUE {
            return 1.0;
        }
        let c = &self.uv[prim as usize];
        let b0 = 1.0 - b1 - b2;
        let q = [0, 1].map(|j| c[2][j].mul_add(b2, c[1][j].mul_add(b1, c[0][j] * b0)));
        match &self.masks[m as usize] {
            Opacity::Value(a) => *a,
            Opacity::Texture { texture, scale } => {
                (luminance(eval_texture1(texture, q[0], q[1])) * scale).clamp(0.0, 1.0)
            }
            Opacity::Cutoff {
                texture,
                scale,
                cutoff,
            } => {
                let a = luminance(eval_texture1(texture, q[0], q[1])) * scale;
                if a >= *cutoff {
                    1.0
                } else {
                    0.0
                }
            }
        }
    }

    /// Whether the hit of the ray (origin `o`, direction `d`) on `prim` at (b1, b2) stops it.
    #[inline]
    pub fn stops(&self, o: [f32; 3], d: [f32; 3], prim: u32, b1: f32, b2: f32) -> bool {
        if self
            .tri_mask
            .get(prim as usize)
            .is_none_or(|&m| m == OPAQUE)
        {
            return true;
        }
        decision(o, d, prim) < self.opacity(prim, b1, b2)
    }

    /// The lanes of a single-ray block test `h` (slots of `b`) whose hits stop `ray`.
    #[inline(never)]
    pub fn filter_block(&self, ray: &Ray1, b: &TriBlock, h: &TriHit) -> Vb {
        let mut bits = s::bits(h.mask);
        let mut keep = 0u32;
        let (u, v) = (h.u.as_array(), h.v.as_array());
        while bits != 0 {
            let l = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if self.stops(ray.o, ray.d, b.prim[l], u[l], v[l]) {
                keep |= 1 << l;
            }
        }
        super::mask_of_bits(keep)
    }

    /// The lanes of `m` whose hits on `prim` at barycentrics (u, v) stop the rays of `rays`
    /// (packet and brute-force engines: one triangle against LANES rays).
    #[inline(never)]
    pub fn filter_lanes(&self, rays: &RayLanes, prim: u32, u: Vf, v: Vf, m: Vb) -> Vb {
        if self
            .tri_mask
            .get(prim as usize)
            .is_none_or(|&k| k == OPAQUE)
        {
            return m;
        }
        let mut bits = s::bits(m);
        let mut keep = 0u32;
        let (ua, va) = (u.as_array(), v.as_array());
        while bits != 0 {
            let l = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let r = super::ray_of(rays, l);
            if self.stops(r.o, r.d, prim, ua[l], va[l]) {
                keep |= 1 << l;
            }
        }
        super::mask_of_bits(keep)
    }
}

/// The uniform number in [0, 1) that decides whether the ray (o, d) stops at `prim`: the
/// lowbias32 chain over the bits of o, d and the primitive id (module doc).
#[inline]
pub fn decision(o: [f32; 3], d: [f32; 3], prim: u32) -> f32 {
    let mut h = 0x5bd1_e995u32;
    for x in o.iter().chain(d.iter()) {
        h = hash_step(h, x.to_bits());
    }
    unit_from_bits1(hash_step(h, prim))
}

/// A texture's linear RGB at surface (u, v) (before its `to_uv`), as the shading stage's
/// lookups compute it (`luch_kernels::texture`), for one point.
pub fn eval_texture1(t: &TextureDesc, u: f32, v: f32) -> [f32; 3] {
    let m = t.to_uv();
    let map = UvMap {
        r0: m[0].map(Vf::splat),
        r1: m[1].map(Vf::splat),
    };
    let (u, v) = (Vf::splat(u), Vf::splat(v));
    match t {
        TextureDesc::Checkerboard { color0, color1, .. } => {
            let c = checkerboard(
                u,
                v,
                &map,
                &V3::splat(*color0),
                &V3::splat(*color1),
                s::mask_all(),
            );
            [s::lane(c.x, 0), s::lane(c.y, 0), s::lane(c.z, 0)]
        }
        TextureDesc::Bitmap {
            image,
            filter,
            wrap,
            ..
        } => {
            let im = &image.0;
            let (su, sv) = map.apply(u, v);
            let wrap = wrap.map(|w| match w {
                TexWrap::Repeat => 0,
                TexWrap::Mirror => WRAP_MIRROR,
                TexWrap::Clamp => WRAP_CLAMP,
            });
            let nearest = if *filter == TexFilter::Nearest {
                s::mask_all()
            } else {
                s::mask_none()
            };
            let taps = bitmap_taps(
                su,
                sv,
                Vf::splat(im.width as f32),
                Vf::splat(im.height as f32),
                wrap.map(Vu::splat),
                nearest,
            );
            let x = [s::lane_u(taps.x[0], 0), s::lane_u(taps.x[1], 0)];
            let y = [s::lane_u(taps.y[0], 0), s::lane_u(taps.y[1], 0)];
            let (wx, wy) = (s::lane(taps.wx, 0), s::lane(taps.wy, 0));
            let t00 = im.texel(x[0], y[0]);
            let t10 = im.texel(x[1], y[0]);
            let t01 = im.texel(x[0], y[1]);
            let t11 = im.texel(x[1], y[1]);
            std::array::from_fn(|c| {
                let top = (1.0 - wx) * t00[c] + wx * t10[c];
                let bottom = (1.0 - wx) * t01[c] + wx * t11[c];
                (1.0 - wy) * top + wy * bottom
            })
        }
    }
}

/// A triangle test with the alpha test after it: `MASKED` makes traversal filter its leaf
/// hits through the BVH's [`AlphaMasks`].
pub struct Masked<T>(T);

impl<T: Tester> Tester for Masked<T> {
    const MASKED: bool = true;

    #[inline(always)]
    fn new(r: &Ray1) -> Self {
        Masked(T::new(r))
    }

    #[inline(always)]
    fn block(&self, b: &TriBlock, active: Vb) -> TriHit {
        self.0.block(b, active)
    }

    #[inline(always)]
    fn packet(rays: &RayLanes, b: &TriBlock, j: usize, active: Vb) -> TriHit {
        T::packet(rays, b, j, active)
    }
}
