//! Texture filtering by ray cones (issue 14 item 8): each camera ray of the path tracer
//! carries a cone, and each image lookup reads the mip level whose texels match the cone's
//! footprint (trilinear: bilinear at ⌊λ⌋ and ⌈λ⌉, blended).
//!
//! The cone (Amanatides 1984; Akenine-Möller et al. 2019, "Texture Level of Detail Strategies
//! for Real-Time Ray Tracing", Ray Tracing Gems ch. 20, and their 2021 follow-up, "Improved
//! Shader and Texture Level of Detail Using Ray Cones", JCGT 10(1)): width w and spread angle
//! γ, kept per path in `PathRows::cone_w` / `cone_g` (8 bytes a path, carried only when
//! cones are on).
//! - Camera rays: w = 0, γ0 = atan(2·tan(fov/2)/H)/√N, the angle a pixel subtends at the
//!   image centre (H the film's height in pixels) shared among the render's N samples per
//!   pixel: N samples each stand for 1/N of the pixel's area, so the footprint a lookup
//!   averages is the sample's, not the whole pixel's (the pixel filter averages the rest).
//!   With the whole pixel's cone every sample averages the pixel footprint and the pixel then
//!   averages those again: a blur that does not vanish as N grows (measured: on
//!   scenes/grazing.toml the error stopped falling at 4 spp, docs/converge.md); with the
//!   share it goes to 0 as N grows, and 1 spp is unchanged.
//! - Along a segment of length t: w ← w + γ·t.
//! - At a hit, λ = Δ0 + log2(|w| / |n_g·d|) (`luch_kernels::texture::cone_lambda`), with
//!   Δ0 = ½·log2(t_a / p_a) split into the triangle's part ½·log2(uv area / world area)
//!   (`ConeTables::tri`, precomputed here) and the texture's ½·log2(W·H·|det M|) (its image
//!   size and the 2×2 part M of its `to_uv` map, `ConeTables::tex_bias`).
//! - At a bounce: γ ← γ + 2·κ·|w| + 2·α, where κ is the triangle's curvature estimate from
//!   its vertex normals (the mean over its edges of |Δn·Δp| / |Δp|², 0 for flat triangles)
//!   and α the BSDF's roughness: the microfacet α (mean of α_u, α_v) for rough conductors and
//!   dielectrics and `glossy`, 0 for delta BSDFs, 1 for BSDFs with a diffuse lobe (diffuse,
//!   Phong, plastics). The factor 2 in both terms: a reflected direction turns by twice the
//!   normal's (or microfacet normal's, whose spread tan θ_m ≈ α for GGX) tilt. γ is capped
//!   at π.
//!
//! Where it applies: colour and roughness textures (`apply_textures`), normal maps and bump
//! maps' gradients (`perturb`), on triangles. Analytic shapes (spheres…) have no triangle
//! area, so their lookups keep the base level; nearest-filtered textures too (the user asked
//! for texels). Other integrators (SPPM, BDPT, Whitted) keep bilinear base-level lookups; the
//! alpha test inside traversal does as well (it runs before any cone is known).

use super::materials::{bilinear, bilinear_gradient, level_taps, Mats};
use super::tables::{
    ShadeTables, TextureRow, MAT_DIFFUSE, MAT_GLOSSY, MAT_PHONG, MAT_PLASTIC, MAT_ROUGH_CONDUCTOR,
    MAT_ROUGH_DIELECTRIC, MAT_ROUGH_PLASTIC, TEX_BITMAP,
};
use crate::scene::compiled::{CompiledScene, Features};
use crate::scene::image::Image;
use luch_kernels::lanes::V3;
use luch_kernels::simd::{mask_f, Vb, Vf, Vu, LANES};
use luch_kernels::texture::mip_select;
use std::sync::Arc;

pub use crate::scene::desc::TextureFilter;

/// What the cones need from the scene, built once per render.
pub struct ConeTables {
    /// The camera rays' spread angle γ0.
    pub gamma0: f32,
    /// Per primitive (triangles first): (½·log2(uv area / world area), curvature κ); NaN for
    /// analytic shapes (their lookups keep the base level).
    pub tri: Vec<[f32; 2]>,
    /// Per texture row: ½·log2(W·H·|det M|) (0 for checkerboards, unused).
    pub tex_bias: Vec<f32>,
}

/// γ0 = atan(2·tan(fov/2)/H): the angle of one pixel row at the image centre.
pub fn camera_spread(tan_half_fov: f32, height: u32) -> f32 {
    (2.0 * tan_half_fov as f64 / height.max(1) as f64).atan() as f32
}

/// The texture part of Δ0: ½·log2(W·H·|det M|) for an image of W×H texels mapped by `to_uv`.
pub fn texture_bias(row: &TextureRow, images: &[Arc<Image>]) -> f32 {
    if row.kind != TEX_BITMAP {
        return 0.0;
    }
    let im = &images[row.image as usize];
    let m = &row.to_uv;
    let det = (m[0][0] as f64 * m[1][1] as f64 - m[0][1] as f64 * m[1][0] as f64).abs();
    (0.5 * (im.width as f64 * im.height as f64 * det).log2()) as f32
}

/// The triangle part of Δ0 for corners `p` and their (u, v): ½·log2(|Δuv₁ × Δuv₂| /
/// |Δp₁ × Δp₂|) (both doubled areas), in f64.
pub fn triangle_delta(p: [[f64; 3]; 3], uv: [[f64; 2]; 3]) -> f64 {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let (e1, e2) = (sub(p[1], p[0]), sub(p[2], p[0]));
    let c = [
        e1[1] * e2[2] - e1[2] * e2[1],
        e1[2] * e2[0] - e1[0] * e2[2],
        e1[0] * e2[1] - e1[1] * e2[0],
    ];
    let pa = (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt();
    let ta = ((uv[1][0] - uv[0][0]) * (uv[2][1] - uv[0][1])
        - (uv[2][0] - uv[0][0]) * (uv[1][1] - uv[0][1]))
        .abs();
    0.5 * (ta / pa).log2()
}

/// The curvature estimate of a triangle with corners `p` and unit vertex normals `n`: the
/// mean over its three edges of |(n_j − n_i)·(p_j − p_i)| / |p_j − p_i|² (1/radius on a
/// sphere's tessellation; 0 where the normals agree).
pub fn triangle_curvature(p: [[f64; 3]; 3], n: [[f64; 3]; 3]) -> f64 {
    let mut k = 0.0;
    for (i, j) in [(0, 1), (1, 2), (2, 0)] {
        let dp: [f64; 3] = std::array::from_fn(|c| p[j][c] - p[i][c]);
        let dn: [f64; 3] = std::array::from_fn(|c| n[j][c] - n[i][c]);
        let l2 = dp.iter().map(|x| x * x).sum::<f64>();
        if l2 > 0.0 {
            k += (dn[0] * dp[0] + dn[1] * dp[1] + dn[2] * dp[2]).abs() / l2;
        }
    }
    k / 3.0
}

impl ConeTables {
    /// The tables of `w` for `tables` (its texture rows and images) and a film `height`
    /// pixels high seen through `tan_half_fov`, rendered at `spp` samples per pixel: each
    /// sample's cone is a 1/√spp share of the pixel's (γ0 / √spp).
    pub fn build(
        w: &CompiledScene,
        tables: &ShadeTables,
        height: u32,
        tan_half_fov: f32,
        spp: u32,
    ) -> Self {
        let nt = w.triangles.len();
        let f3 = |a: [f32; 3]| a.map(|x| x as f64);
        let mut tri: Vec<[f32; 2]> = (0..nt)
            .map(|k| {
                let p0 = f3(w.p0[k]);
                let add = |e: [f32; 3]| std::array::from_fn(|c| p0[c] + e[c] as f64);
                let p = [p0, add(w.e1[k]), add(w.e2[k])];
                let uv = w
                    .tri_uv
                    .get(k)
                    .map_or([[0.0; 2]; 3], |c| c.map(|q| q.map(|x| x as f64)));
                let kappa = if w.tri_smooth.get(k).copied().unwrap_or(false) {
                    let vn = w.triangles[k].map(|i| f3(w.vertex_normals[i as usize]));
                    let pv = w.triangles[k].map(|i| f3(w.positions[i as usize]));
                    triangle_curvature(pv, vn)
                } else {
                    0.0
                };
                [triangle_delta(p, uv) as f32, kappa as f32]
            })
            .collect();
        tri.extend(w.analytic.iter().map(|_| [f32::NAN, 0.0]));
        Self {
            gamma0: camera_spread(tan_half_fov, height) / (spp.max(1) as f32).sqrt(),
            tri,
            tex_bias: tables
                .textures
                .iter()
                .map(|r| texture_bias(r, &tables.images))
                .collect(),
        }
    }

    /// Per lane of `hit`: the triangle parts (Δ, κ) of primitives `prim`.
    #[inline(always)]
    pub fn gather(&self, prim: Vu, hit: Vb) -> (Vf, Vf) {
        let (mut d, mut k) = ([f32::NAN; LANES], [0.0f32; LANES]);
        let pa = prim.as_array();
        let mut bits = hit.to_bitmask();
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            [d[i], k[i]] = self.tri[pa[i] as usize];
        }
        (Vf::new(d), Vf::new(k))
    }
}

/// The roughness α a bounce widens the cone by (`γ += 2·α`, see the module docs), per lane.
#[inline(always)]
pub fn roughness(f: &Features, mat: &Mats, m: Vb) -> Vf {
    let half = Vf::splat(0.5);
    let mut a = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    if f.diffuse {
        a = mat.is(MAT_DIFFUSE, m).select(one, a);
    }
    if f.phong {
        a = mat.is(MAT_PHONG, m).select(one, a);
    }
    if f.plastic {
        a = mat.is(MAT_PLASTIC, m).select(one, a);
    }
    if f.rough_plastic {
        a = mat.is(MAT_ROUGH_PLASTIC, m).select(one, a);
    }
    if f.glossy {
        a = mat.is(MAT_GLOSSY, m).select(mat.s, a);
    }
    if f.rough_conductor {
        a = mat
            .is(MAT_ROUGH_CONDUCTOR, m)
            .select((mat.s + mat.t) * half, a);
    }
    if f.rough_dielectric {
        a = mat
            .is(MAT_ROUGH_DIELECTRIC, m)
            .select((mat.t + mat.u) * half, a);
    }
    a
}

/// The level of detail of an image lookup: λ without the texture's part (per lane), and the
/// texture parts by texture row (`ConeTables::tex_bias`).
#[derive(Clone, Copy)]
pub struct Lod<'a> {
    pub lambda: Vf,
    pub tex_bias: &'a [f32],
}

/// Each lane's λ with its texture's part, and the pyramid's levels (nearest lanes: the base).
fn lambda_and_levels(
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
    lod: &Lod,
) -> (Vu, Vu, Vf) {
    let ia = idx.as_array();
    let mut bias = [0.0f32; LANES];
    let mut levels = [1.0f32; LANES];
    let mut bits = m.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let t = &textures[ia[i] as usize];
        bias[i] = lod.tex_bias[ia[i] as usize];
        levels[i] = if t.nearest != 0 {
            1.0
        } else {
            images[t.image as usize].levels() as f32
        };
    }
    mip_select(lod.lambda + Vf::new(bias), Vf::new(levels))
}

/// `materials::bitmap_lookup` at the level of detail `lod`: trilinear, (1 − t)·bilinear(l0)
/// + t·bilinear(l1) with (l0, l1, t) from `mip_select`. Lanes outside `m` get black.
pub fn bitmap_lookup_lod(
    u: Vf,
    v: Vf,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
    lod: &Lod,
) -> V3 {
    let (l0, l1, t) = lambda_and_levels(textures, images, idx, m, lod);
    let one = Vf::splat(1.0);
    let blend = |level: Vu| {
        let (taps, tx, _, _) = level_taps(u, v, textures, images, idx, m, level);
        bilinear(&taps, &tx)
    };
    let mut c = blend(l0);
    let upper = m & t.simd_gt(Vf::splat(0.0));
    if upper.to_bitmask() != 0 {
        let b = blend(l1);
        c = V3::new(
            (one - t) * c.x + t * b.x,
            (one - t) * c.y + t * b.y,
            (one - t) * c.z + t * b.z,
        );
    }
    V3::select(m, c, V3::splat([0.0; 3]))
}

/// `materials::bitmap_gradient` at the level of detail `lod`: the gradients of the two
/// levels' bilinear interpolants (each in its own texel units, times its own size), blended
/// as the values are, (1 − t)·∇(l0) + t·∇(l1). Zero for nearest lanes and outside `m`.
pub fn bitmap_gradient_lod(
    u: Vf,
    v: Vf,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
    lod: &Lod,
) -> (Vf, Vf) {
    let (l0, l1, t) = lambda_and_levels(textures, images, idx, m, lod);
    let one = Vf::splat(1.0);
    let mut near = [0u32; LANES];
    for (i, n) in near.iter_mut().enumerate() {
        if m.to_bitmask() & (1 << i) != 0 {
            *n = textures[idx.as_array()[i] as usize].nearest;
        }
    }
    let live = m & !mask_f(Vu::new(near));
    let grad = |level: Vu| {
        let (taps, tx, wv, hv) = level_taps(u, v, textures, images, idx, live, level);
        let (dx, dy) = bilinear_gradient(&taps, &tx);
        (wv * dx, hv * dy)
    };
    let (mut gx, mut gy) = grad(l0);
    if (live & t.simd_gt(Vf::splat(0.0))).to_bitmask() != 0 {
        let (bx, by) = grad(l1);
        gx = (one - t) * gx + t * bx;
        gy = (one - t) * gy + t * by;
    }
    let zero = Vf::splat(0.0);
    (live.select(gx, zero), live.select(gy, zero))
}
