//! Bump and normal maps: the shading frame of LANES hits perturbed by their material's height
//! field or tangent-space normal map, as Mitsuba 3.9's `bumpmap` and `normalmap` do
//! (`PerturbedBSDF`), so renders match it.
//!
//! The base frame is Mitsuba's `sh_frame`: the shading normal n, the tangent s = dp/du made
//! orthogonal to n (Gram–Schmidt) and t = n × s. A perturbation gives a normal p in that frame:
//! - normal map: p = 2c − 1 for the texel colour c;
//! - bump map: with (g_u, g_v) = scale·∇h (the height's bilinear gradient),
//!   p = (dp/du + n·(g_u − n·dp/du)) × (dp/dv + n·(g_v − n·dp/dv)), turned to the geometric
//!   normal's side (a mirrored parameterisation would point it inwards).
//!
//! A two-sided material hit from behind keeps p's coordinates in the frame (s, t, −n), which
//! mirrors it through the tangent plane (Mitsuba's `twosided` negates local z).
//!
//! Consistency with the geometry (what keeps light from leaking and energy bounded):
//! 1. Schüßler et al. 2017's flip (Mitsuba's `flip_invalid_normals`): where the outgoing
//!    direction wo lies below p (cos θ(wo)·(wo·p) ≤ 0 in the base frame), p becomes
//!    (−p_x, −p_y, p_z), rotated half a turn about n, so wo sees its front.
//! 2. A direction ω (light sample or BSDF sample) counts only if it lies on the same side of
//!    the base frame as of the perturbed one (cos θ(ω)·cos θ_p(ω) > 0), besides the shading
//!    stage's own test against the geometric normal (which a one-sided surface lit from
//!    behind fails, so it stays black).
//! 3. Estevez et al. 2019's shadowing term ("A Microfacet-Based Shadowing Function to Solve
//!    the Bump Terminator Problem", Ray Tracing Gems): the BSDF value (not its pdf) is scaled
//!    by 2 / (1 + √(1 + α²·tan²θ(ω))) with α² = min(tan²θ(p) / 8, 1), θ taken in the base
//!    frame. It is at most 1, so a bumped surface reflects no more than the flat one: a white
//!    diffuse one under a white sky stays at or below the sky (tests/bump.rs).

use super::cones::{bitmap_gradient_lod, bitmap_lookup_lod, Lod};
use super::materials::{bitmap_gradient, bitmap_lookup};
use super::tables::{ShadeTables, PERTURB_BUMP, PERTURB_NONE, PERTURB_NORMAL, TEX_BITMAP};
use super::Surfaces;
use luch_kernels::lanes::V3;
use luch_kernels::sampling::onb;
use luch_kernels::simd::{mask_f, Vb, Vf, Vu, LANES};
use luch_kernels::texture::{checkerboard, UvMap};

/// The perturbed frames of the lanes in `m` (elsewhere the inputs' values).
pub(crate) struct Perturbed {
    pub m: Vb,
    /// The perturbed shading frame in world space (normal, tangent, bitangent).
    pub n: V3,
    pub s: V3,
    pub t: V3,
    /// The base frame's normal, turned as the ray sees it (the frame cosines are taken in).
    pub base_n: V3,
    /// α² of the shadowing term.
    pub alpha2: Vf,
}

impl Perturbed {
    /// Estevez et al.'s shadowing term for a direction whose cosine in the base frame is
    /// `cos` (1 outside `m`).
    #[inline(always)]
    pub fn shadowing(&self, cos: Vf) -> Vf {
        let one = Vf::splat(1.0);
        let c2 = cos * cos;
        let tan2 = (one - c2) / c2;
        let g = Vf::splat(2.0) / (one + (one + self.alpha2 * tan2).sqrt());
        // cos = 0: tan² = ∞, g = 0 (the direction is rejected anyway).
        self.m.select(g, one)
    }
}

/// The texture colours of rows `idx` (checkerboards or bitmaps) at (u, v), lanes `m`.
fn texture_color(t: &ShadeTables, u: Vf, v: Vf, idx: Vu, m: Vb, lod: Option<&Lod>) -> V3 {
    let ia = idx.as_array();
    let mut c0 = [[0.0f32; LANES]; 3];
    let mut c1 = [[0.0f32; LANES]; 3];
    let mut map = [[[0.0f32; LANES]; 3]; 2];
    let mut bitmap = [0u32; LANES];
    let mut bits = m.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let r = &t.textures[ia[i] as usize];
        for c in 0..3 {
            c0[c][i] = r.color0[c];
            c1[c][i] = r.color1[c];
            map[0][c][i] = r.to_uv[0][c];
            map[1][c][i] = r.to_uv[1][c];
        }
        bitmap[i] = if r.kind == TEX_BITMAP { u32::MAX } else { 0 };
    }
    let v3 = |a: &[[f32; LANES]; 3]| V3::new(Vf::new(a[0]), Vf::new(a[1]), Vf::new(a[2]));
    let map = UvMap {
        r0: map[0].map(Vf::new),
        r1: map[1].map(Vf::new),
    };
    let is_bitmap = m & mask_f(Vu::new(bitmap));
    let checker = m & !is_bitmap;
    let mut col = V3::splat([0.0; 3]);
    if checker.to_bitmask() != 0 {
        col = checkerboard(u, v, &map, &v3(&c0), &v3(&c1), checker);
    }
    if is_bitmap.to_bitmask() != 0 {
        let (su, sv) = map.apply(u, v);
        let b = match lod {
            None => bitmap_lookup(su, sv, &t.textures, &t.images, idx, is_bitmap),
            Some(l) => bitmap_lookup_lod(su, sv, &t.textures, &t.images, idx, is_bitmap, l),
        };
        col = V3::select(is_bitmap, b, col);
    }
    col
}

fn normalize_or(v: V3, fallback: V3) -> V3 {
    let l2 = v.length_squared();
    let inv = Vf::splat(1.0) / l2.sqrt();
    let ok = l2.simd_gt(Vf::splat(0.0)) & inv.simd_lt(Vf::splat(f32::INFINITY));
    V3::select(ok, v * inv, fallback)
}

/// The perturbed shading frames of the hits `hit` whose material has a bump or normal map:
/// `s` gives the surface (base normal, dp/du, dp/dv, (u, v), geometric normal), `nf` the
/// base normal as the ray sees it (−n on a two-sided material's back), `wo` the direction
/// back along the ray.
pub(crate) fn perturb(t: &ShadeTables, s: &Surfaces, nf: &V3, wo: &V3, hit: Vb) -> Perturbed {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let mut kind = [PERTURB_NONE; LANES];
    let mut tex = [0u32; LANES];
    let mut scale = [0.0f32; LANES];
    let ma = s.material.as_array();
    let mut bits = hit.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let r = &t.perturb[ma[i] as usize];
        (kind[i], tex[i], scale[i]) = (r.kind, r.texture, r.scale);
    }
    let kind = Vu::new(kind);
    let idx = Vu::new(tex);
    let bump = hit & mask_f(kind.simd_eq(Vu::splat(PERTURB_BUMP)));
    let normal = hit & mask_f(kind.simd_eq(Vu::splat(PERTURB_NORMAL)));
    let m = bump | normal;
    let (n0, dpdu, dpdv) = (s.ns, s.dpdu, s.dpdv);
    // The base frame (Mitsuba's sh_frame from dp/du; any tangent where dp/du ∥ n). Where
    // the mesh carries a tangent frame (glTF's TANGENT, or its (u, v)-derived one with
    // MikkTSpace's handedness) it takes that tangent and t = w·(n × s): a mirrored
    // parameterisation keeps its normal map's +y pointing where the file says.
    let (o1, _) = onb(&n0);
    let mut s0 = normalize_or(dpdu - n0 * n0.dot(dpdu), o1);
    let mut t0 = n0.cross(s0);
    let framed = m & s.handed.simd_ne(zero);
    if framed.to_bitmask() != 0 {
        let ft = s.file_tangent;
        s0 = V3::select(framed, normalize_or(ft - n0 * n0.dot(ft), s0), s0);
        t0 = V3::select(framed, n0.cross(s0) * s.handed, t0);
    }
    let (u, v) = s.uv;
    // Ray cones: lookups at the hit's level of detail.
    let lod = match (s.lod, &t.cones) {
        (Some(lambda), Some(c)) => Some(Lod {
            lambda,
            tex_bias: &c.tex_bias,
        }),
        _ => None,
    };
    let mut p = V3::new(zero, zero, one);
    if normal.to_bitmask() != 0 {
        let c = texture_color(t, u, v, idx, normal, lod.as_ref());
        let two = Vf::splat(2.0);
        let q = V3::new(
            c.x.mul_add(two, -one),
            c.y.mul_add(two, -one),
            c.z.mul_add(two, -one),
        );
        p = V3::select(normal, q, p);
    }
    if bump.to_bitmask() != 0 {
        // ∇h in the texture's (u', v'), then through its affine map to (u, v).
        let ia = idx.as_array();
        let mut map = [[[0.0f32; LANES]; 3]; 2];
        let mut bits = bump.to_bitmask();
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let r = &t.textures[ia[i] as usize];
            for (row, uv) in map.iter_mut().zip(&r.to_uv) {
                for (lanes, &x) in row.iter_mut().zip(uv) {
                    lanes[i] = x;
                }
            }
        }
        let map = UvMap {
            r0: map[0].map(Vf::new),
            r1: map[1].map(Vf::new),
        };
        let (su, sv) = map.apply(u, v);
        let (gx, gy) = match &lod {
            None => bitmap_gradient(su, sv, &t.textures, &t.images, idx, bump),
            Some(l) => bitmap_gradient_lod(su, sv, &t.textures, &t.images, idx, bump, l),
        };
        // ∂h/∂u = ∂h/∂u'·∂u'/∂u + ∂h/∂v'·∂v'/∂u (and likewise for v).
        let k = Vf::new(scale);
        let gu = k * gx.mul_add(map.r0[0], gy * map.r1[0]);
        let gv = k * gx.mul_add(map.r0[1], gy * map.r1[1]);
        let du = n0.mul_add(gu - n0.dot(dpdu), dpdu);
        let dv = n0.mul_add(gv - n0.dot(dpdv), dpdv);
        let nw = du.cross(dv);
        let nw = V3::select(nw.dot(s.ng).simd_lt(zero), -nw, nw);
        let q = V3::new(nw.dot(s0), nw.dot(t0), nw.dot(n0));
        p = V3::select(bump, q, p);
    }
    // A two-sided back: p keeps its coordinates in the frame (s0, t0, nf = −n0), which
    // mirrors it through the tangent plane (Mitsuba's `twosided` negates local z).
    // Schüßler et al.'s flip: keep wo above p.
    let wl = V3::new(wo.dot(s0), wo.dot(t0), wo.dot(*nf));
    let flip = (wl.z * wl.dot(p)).simd_le(zero);
    p.x = flip.select(-p.x, p.x);
    p.y = flip.select(-p.y, p.y);
    let p = normalize_or(p, V3::new(zero, zero, one));
    // The local frame: s = x made orthogonal to p (Mitsuba's choice), t = p × s.
    let sl = normalize_or(
        V3::new(one - p.x * p.x, -p.x * p.y, -p.x * p.z),
        V3::new(zero, one, zero),
    );
    let tl = p.cross(sl);
    let world = |l: V3| s0 * l.x + t0 * l.y + *nf * l.z;
    let z2 = p.z * p.z;
    let alpha2 = ((one - z2) / z2 * Vf::splat(0.125)).min(one);
    Perturbed {
        m,
        n: V3::select(m, world(p), *nf),
        s: world(sl),
        t: world(tl),
        base_n: *nf,
        alpha2: m.select(alpha2, zero),
    }
}
