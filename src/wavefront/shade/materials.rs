//! Per-lane material dispatch for the shading stage: gather each lane's material record, then
//! run each BSDF kernel (`luch_kernels::bsdf`) only for the kinds the scene has
//! (`Features`) and only when some lane of the group has that kind, merging results by mask.
//! All directions are in the local shading frame (normal = +z).

use super::tables::{
    MaterialRow, TextureRow, EMISSION_FIELD, MATF_BECKMANN, MATF_NONLINEAR, MAT_CONDUCTOR,
    MAT_DIELECTRIC, MAT_DIFFUSE, MAT_GLOSSY, MAT_MIRROR, MAT_PHONG, MAT_PLASTIC,
    MAT_ROUGH_CONDUCTOR, MAT_ROUGH_DIELECTRIC, MAT_ROUGH_PLASTIC, MAT_THIN_DIELECTRIC, NO_TEXTURE,
    TEX_BITMAP, TEX_FIELDS,
};
use crate::scene::compiled::Features;
use crate::scene::image::{Image, LUMINANCE as LUM};
use luch_kernels::bsdf::{
    dielectric_sample, ggx_eval, ggx_sample, lambert_eval, lambert_sample, mirror_sample,
    phong_eval, phong_sample, BsdfSample,
};
use luch_kernels::lanes::V3;
use luch_kernels::microfacet::{
    conductor_sample, roughconductor_eval, roughconductor_sample, roughdielectric_eval,
    roughdielectric_sample, thindielectric_sample, Conductor, Dielectric, Microfacet,
};
use luch_kernels::plastic::{
    plastic_eval, plastic_sample, roughplastic_eval, roughplastic_sample, Plastic, ROUGH_T_RES,
};
use luch_kernels::simd::{mask_f, mask_none, mask_u, Vb, Vf, Vu, LANES};
use luch_kernels::texture::{bitmap_taps, checkerboard, Taps, UvMap};
use std::sync::Arc;

/// LANES materials: `MaterialRow`'s fields as lanes (its table says which field holds what
/// for each kind).
#[derive(Clone, Copy, Debug)]
pub struct Mats {
    pub kind: Vu,
    pub two_sided: Vb,
    pub emits_back: Vb,
    pub flags: Vu,
    pub table: Vu,
    pub a: V3,
    pub b: V3,
    pub c: V3,
    pub s: Vf,
    pub t: Vf,
    pub u: Vf,
    pub w: Vf,
    pub x: Vf,
    pub emission: V3,
}

impl Mats {
    /// Lanes in `m` whose material is `kind`.
    #[inline(always)]
    pub fn is(&self, kind: u32, m: Vb) -> Vb {
        m & mask_f(self.kind.simd_eq(Vu::splat(kind)))
    }

    /// Lanes whose `flags` have `flag`.
    #[inline(always)]
    pub fn has(&self, flag: u32) -> Vb {
        mask_f((self.flags & Vu::splat(flag)).simd_ne(Vu::splat(0)))
    }

    /// Lanes with a delta BSDF (no light sampling, no MIS).
    #[inline(always)]
    pub fn delta(&self, f: &Features, m: Vb) -> Vb {
        let mut d = mask_none();
        if f.mirror {
            d |= self.is(MAT_MIRROR, m);
        }
        if f.dielectric {
            d |= self.is(MAT_DIELECTRIC, m);
        }
        if f.conductor {
            d |= self.is(MAT_CONDUCTOR, m);
        }
        if f.thin_dielectric {
            d |= self.is(MAT_THIN_DIELECTRIC, m);
        }
        d
    }

    /// Lanes whose BSDF transmits (their normal never flips to the ray: the side is the
    /// medium).
    #[inline(always)]
    pub fn transmits(&self, f: &Features, m: Vb) -> Vb {
        let mut d = mask_none();
        if f.dielectric {
            d |= self.is(MAT_DIELECTRIC, m);
        }
        if f.rough_dielectric {
            d |= self.is(MAT_ROUGH_DIELECTRIC, m);
        }
        if f.thin_dielectric {
            d |= self.is(MAT_THIN_DIELECTRIC, m);
        }
        d
    }
}

/// Up to this many materials, a lane's material is assembled by LANES-wide compares and
/// selects over all of them; past it, by per-lane lookups. Per-lane lookups write the lanes
/// one scalar at a time and then read them back as a vector, which stalls store-to-load
/// forwarding (it was the hottest spot of shading in the Cornell profile).
pub const SELECT_MATERIALS: usize = 8;

/// Scalar fields of a row in the order the per-lane gather writes them.
const ROW_FLOATS: usize = 17;

fn row_floats(r: &MaterialRow) -> [f32; ROW_FLOATS] {
    let mut f = [0.0; ROW_FLOATS];
    f[0..3].copy_from_slice(&r.a);
    f[3..6].copy_from_slice(&r.b);
    f[6..9].copy_from_slice(&r.c);
    f[9..12].copy_from_slice(&r.emission);
    f[12..].copy_from_slice(&[r.s, r.t, r.u, r.w, r.x]);
    f
}

/// Integer fields of a row in the order the per-lane gather writes them (texture indices are
/// not among them: only textured scenes read those, in `apply_textures`).
const ROW_WORDS: usize = 5;

fn row_words(r: &MaterialRow) -> [u32; ROW_WORDS] {
    [
        r.kind,
        r.two_sided.wrapping_neg(),
        r.emits_back.wrapping_neg(),
        r.flags,
        r.table,
    ]
}

impl Mats {
    fn from_lanes(f: &[Vf; ROW_FLOATS], w: &[Vu; ROW_WORDS]) -> Self {
        let v = |k: usize| V3::new(f[k], f[k + 1], f[k + 2]);
        Self {
            kind: w[0],
            two_sided: mask_f(w[1]),
            emits_back: mask_f(w[2]),
            flags: w[3],
            table: w[4],
            a: v(0),
            b: v(3),
            c: v(6),
            emission: v(9),
            s: f[12],
            t: f[13],
            u: f[14],
            w: f[15],
            x: f[16],
        }
    }

    fn splat(r: &MaterialRow) -> Self {
        let (f, w) = (row_floats(r), row_words(r));
        Self::from_lanes(&f.map(Vf::splat), &w.map(Vu::splat))
    }

    /// `x` where `m`, else `y`.
    pub fn select_material(m: Vb, x: &Self, y: &Self) -> Self {
        Self::select(m, x, y)
    }

    fn select(m: Vb, x: &Self, y: &Self) -> Self {
        let mu = mask_u(m);
        Self {
            kind: mu.select(x.kind, y.kind),
            two_sided: m.select(x.two_sided, y.two_sided),
            emits_back: m.select(x.emits_back, y.emits_back),
            flags: mu.select(x.flags, y.flags),
            table: mu.select(x.table, y.table),
            a: V3::select(m, x.a, y.a),
            b: V3::select(m, x.b, y.b),
            c: V3::select(m, x.c, y.c),
            s: m.select(x.s, y.s),
            t: m.select(x.t, y.t),
            u: m.select(x.u, y.u),
            w: m.select(x.w, y.w),
            x: m.select(x.x, y.x),
            emission: V3::select(m, x.emission, y.emission),
        }
    }
}

/// Replace each textured colour of the lanes in `m` by its texture's value at their (u, v)
/// (`luch_kernels::texture`). `material` is each lane's final material (after blends
/// resolve), whose row says which colours are textured; `lod`: image lookups at that level
/// of detail (ray cones), else bilinear at the base level. Only textured scenes call this, so
/// the texture indices stay out of `Mats` (gathering them cost untextured scenes ~1 %).
#[allow(clippy::too_many_arguments)]
pub fn apply_textures(
    mat: &mut Mats,
    rows: &[MaterialRow],
    material: Vu,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    (u, v): (Vf, Vf),
    m: Vb,
    lod: Option<&super::cones::Lod>,
) {
    let mut tex = [[NO_TEXTURE; LANES]; TEX_FIELDS];
    let mut bits = m.to_bitmask();
    let ma = material.as_array();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let r = &rows[ma[i] as usize];
        for (lanes, &t) in tex.iter_mut().zip(&r.tex) {
            lanes[i] = t;
        }
    }
    for (field, lanes) in tex.iter().enumerate() {
        let idx = Vu::new(*lanes);
        let has = m & mask_f(idx.simd_ne(Vu::splat(NO_TEXTURE)));
        let mut bits = has.to_bitmask();
        if bits == 0 {
            continue;
        }
        // Per-lane gathers of the texture rows (a scene has few textures; the rows are small).
        let mut c0 = [[0.0f32; LANES]; 3];
        let mut c1 = [[0.0f32; LANES]; 3];
        let mut map = [[[0.0f32; LANES]; 3]; 2];
        let mut bitmap = [0u32; LANES];
        let ia = idx.as_array();
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            let t = &textures[ia[i] as usize];
            for c in 0..3 {
                c0[c][i] = t.color0[c];
                c1[c][i] = t.color1[c];
                map[0][c][i] = t.to_uv[0][c];
                map[1][c][i] = t.to_uv[1][c];
            }
            bitmap[i] = if t.kind == TEX_BITMAP { u32::MAX } else { 0 };
        }
        let v3 = |a: &[[f32; LANES]; 3]| V3::new(Vf::new(a[0]), Vf::new(a[1]), Vf::new(a[2]));
        let map = UvMap {
            r0: map[0].map(Vf::new),
            r1: map[1].map(Vf::new),
        };
        let is_bitmap = has & mask_f(Vu::new(bitmap));
        let checker = has & !is_bitmap;
        let mut col = V3::splat([0.0; 3]);
        if checker.to_bitmask() != 0 {
            col = checkerboard(u, v, &map, &v3(&c0), &v3(&c1), checker);
        }
        if is_bitmap.to_bitmask() != 0 {
            let (su, sv) = map.apply(u, v);
            let b = match lod {
                None => bitmap_lookup(su, sv, textures, images, idx, is_bitmap),
                Some(l) => {
                    super::cones::bitmap_lookup_lod(su, sv, textures, images, idx, is_bitmap, l)
                }
            };
            col = V3::select(is_bitmap, b, col);
        }
        let dst = match field {
            0 => &mut mat.a,
            1 => &mut mat.b,
            2 => &mut mat.c,
            EMISSION_FIELD => &mut mat.emission,
            _ => {
                // A scalar (roughness): the colour's luminance, Mitsuba's `eval_1`.
                let y = Vf::splat(LUM[0]) * col.x
                    + Vf::splat(LUM[1]) * col.y
                    + Vf::splat(LUM[2]) * col.z;
                let s = match field {
                    3 => &mut mat.s,
                    4 => &mut mat.t,
                    _ => &mut mat.u,
                };
                *s = has.select(y, *s);
                continue;
            }
        };
        *dst = V3::select(has, col, *dst);
    }
}

/// The colours of the image textures `idx` (rows of `textures`, all bitmaps where `m`) at
/// the mapped (u, v) of each lane in `m`: `bitmap_taps` gives each lane's texels and
/// weights, the texels are gathered per lane, and the lanes blend them
/// (1 − wy)·((1 − wx)·T00 + wx·T10) + wy·((1 − wx)·T01 + wx·T11). Other lanes get black.
pub fn bitmap_lookup(
    u: Vf,
    v: Vf,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
) -> V3 {
    let (taps, t, _, _) = level_taps(u, v, textures, images, idx, m, Vu::splat(0));
    V3::select(m, bilinear(&taps, &t), V3::splat([0.0; 3]))
}

/// Texels (`[tap][channel][lane]`, taps 00, 10, 01, 11) and addressing of mip level `level`
/// of the image textures `idx` at (u, v), lanes `m`; also the level's sizes.
#[allow(clippy::type_complexity)]
pub(super) fn level_taps(
    u: Vf,
    v: Vf,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
    level: Vu,
) -> (Taps, [[[f32; LANES]; 3]; 4], Vf, Vf) {
    let ia = idx.as_array();
    let la = level.as_array();
    let mut w = [1.0f32; LANES];
    let mut h = [1.0f32; LANES];
    let mut wrap = [[0u32; LANES]; 2];
    let mut nearest = [0u32; LANES];
    let mut bits = m.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let t = &textures[ia[i] as usize];
        let (lw, lh) = images[t.image as usize].level_size(la[i]);
        (w[i], h[i]) = (lw as f32, lh as f32);
        (wrap[0][i], wrap[1][i], nearest[i]) = (t.wrap[0], t.wrap[1], t.nearest);
    }
    let (wv, hv) = (Vf::new(w), Vf::new(h));
    let taps = bitmap_taps(u, v, wv, hv, wrap.map(Vu::new), mask_f(Vu::new(nearest)));
    let (x0, x1) = (taps.x[0].as_array(), taps.x[1].as_array());
    let (y0, y1) = (taps.y[0].as_array(), taps.y[1].as_array());
    let mut t = [[[0.0f32; LANES]; 3]; 4];
    let mut bits = m.to_bitmask();
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let im = &images[textures[ia[i] as usize].image as usize];
        let taps = [
            (x0[i], y0[i]),
            (x1[i], y0[i]),
            (x0[i], y1[i]),
            (x1[i], y1[i]),
        ];
        for (k, &(x, y)) in taps.iter().enumerate() {
            let c = im.texel_at(la[i], x, y);
            for ch in 0..3 {
                t[k][ch][i] = c[ch];
            }
        }
    }
    (taps, t, wv, hv)
}

/// The bilinear blend (1 − wy)·((1 − wx)·T00 + wx·T10) + wy·((1 − wx)·T01 + wx·T11) of the
/// taps `tx` (`[tap][channel][lane]`) with the weights of `taps`.
pub(super) fn bilinear(taps: &Taps, tx: &[[[f32; LANES]; 3]; 4]) -> V3 {
    let one = Vf::splat(1.0);
    let (wx, wy) = (taps.wx, taps.wy);
    let ch = |c: usize| {
        let tap = |k: usize| Vf::new(tx[k][c]);
        let top = (one - wx) * tap(0) + wx * tap(1);
        let bottom = (one - wx) * tap(2) + wx * tap(3);
        (one - wy) * top + wy * bottom
    };
    V3::new(ch(0), ch(1), ch(2))
}

/// The bilinear interpolant's gradient in texel units, (∂/∂x, ∂/∂y), of the taps' luminance.
pub(super) fn bilinear_gradient(taps: &Taps, tx: &[[[f32; LANES]; 3]; 4]) -> (Vf, Vf) {
    let one = Vf::splat(1.0);
    let lum = |k: usize| {
        Vf::splat(LUM[0]) * Vf::new(tx[k][0])
            + Vf::splat(LUM[1]) * Vf::new(tx[k][1])
            + Vf::splat(LUM[2]) * Vf::new(tx[k][2])
    };
    let (wx, wy) = (taps.wx, taps.wy);
    let dx = (one - wy) * (lum(1) - lum(0)) + wy * (lum(3) - lum(2));
    let dy = (one - wx) * (lum(2) - lum(0)) + wx * (lum(3) - lum(1));
    (dx, dy)
}

/// The materials of LANES lanes (`idx` read only where `m`; other lanes read material 0).
#[inline(always)]
pub fn gather_materials(t: &[MaterialRow], idx: Vu, m: Vb) -> Mats {
    let idx = mask_u(m).select(idx, Vu::splat(0));
    if t.len() <= SELECT_MATERIALS {
        let mut out = Mats::splat(&t[0]);
        for (k, r) in t.iter().enumerate().skip(1) {
            let mk = mask_f(idx.simd_eq(Vu::splat(k as u32)));
            if mk.to_bitmask() != 0 {
                out = Mats::select(mk, &Mats::splat(r), &out);
            }
        }
        return out;
    }
    let mut f = [[0.0f32; LANES]; ROW_FLOATS];
    let mut w = [[0u32; LANES]; ROW_WORDS];
    for (i, &k) in idx.as_array().iter().enumerate() {
        let r = &t[k as usize];
        for (j, x) in row_floats(r).into_iter().enumerate() {
            f[j][i] = x;
        }
        for (j, x) in row_words(r).into_iter().enumerate() {
            w[j][i] = x;
        }
    }
    Mats::from_lanes(&f.map(Vf::new), &w.map(Vu::new))
}

impl Mats {
    fn microfacet(&self, alpha_u: Vf, alpha_v: Vf) -> Microfacet {
        Microfacet {
            alpha_u,
            alpha_v,
            beckmann: self.has(MATF_BECKMANN),
        }
    }

    fn conductor(&self) -> Conductor {
        Conductor {
            eta: self.a,
            k: self.b,
            specular: self.c,
        }
    }

    fn plastic(&self) -> Plastic {
        Plastic {
            diffuse: self.a,
            specular: self.b,
            eta: self.s,
            nonlinear: self.has(MATF_NONLINEAR),
            fdr_int: self.w,
            spec_weight: self.x,
        }
    }

    fn dielectric(&self) -> Dielectric {
        Dielectric {
            eta: self.s,
            specular_r: self.b,
            specular_t: self.c,
        }
    }
}

/// f·cos θi and the solid-angle pdf of `wi` for the non-delta materials of lanes `m` (zero on
/// other lanes, and for directions below the horizon; rough dielectrics on both sides).
/// `rough_t`: the rough plastics' transmittance tables.
#[inline(always)]
pub fn eval(
    f: &Features,
    mat: &Mats,
    rough_t: &[[f32; ROUGH_T_RES]],
    wo: &V3,
    wi: &V3,
    m: Vb,
) -> (V3, Vf) {
    let zero = V3::splat([0.0; 3]);
    let (mut fc, mut pdf) = (zero, Vf::splat(0.0));
    let mut merge = |k: Vb, (c, p): (V3, Vf)| {
        fc = V3::select(k, c, fc);
        pdf = k.select(p, pdf);
    };
    if f.diffuse {
        let k = mat.is(MAT_DIFFUSE, m);
        if k.to_bitmask() != 0 {
            merge(k, lambert_eval(&mat.a, wi));
        }
    }
    if f.phong {
        let k = mat.is(MAT_PHONG, m);
        if k.to_bitmask() != 0 {
            merge(k, phong_eval(&mat.a, &mat.b, mat.s, wo, wi));
        }
    }
    if f.glossy {
        let k = mat.is(MAT_GLOSSY, m);
        if k.to_bitmask() != 0 {
            merge(k, ggx_eval(&mat.a, mat.s, wo, wi));
        }
    }
    if f.rough_conductor {
        let k = mat.is(MAT_ROUGH_CONDUCTOR, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.s, mat.t);
            merge(k, roughconductor_eval(&mat.conductor(), &mf, wo, wi));
        }
    }
    if f.plastic {
        let k = mat.is(MAT_PLASTIC, m);
        if k.to_bitmask() != 0 {
            merge(k, plastic_eval(&mat.plastic(), wo, wi));
        }
    }
    if f.rough_plastic {
        let k = mat.is(MAT_ROUGH_PLASTIC, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.t, mat.t);
            let table = mask_u(k).select(mat.table, Vu::splat(0));
            merge(
                k,
                roughplastic_eval(&mat.plastic(), &mf, rough_t, table, wo, wi),
            );
        }
    }
    if f.rough_dielectric {
        let k = mat.is(MAT_ROUGH_DIELECTRIC, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.t, mat.u);
            merge(k, roughdielectric_eval(&mat.dielectric(), &mf, wo, wi));
        }
    }
    (fc, pdf)
}

/// A BSDF sample for every lane of `m`, from uniforms (u0: lobe choice, u1, u2).
#[inline(always)]
pub fn sample(
    f: &Features,
    mat: &Mats,
    rough_t: &[[f32; ROUGH_T_RES]],
    wo: &V3,
    u: [Vf; 3],
    m: Vb,
) -> BsdfSample {
    let [u0, u1, u2] = u;
    let mut out = BsdfSample {
        wi: V3::splat([0.0, 0.0, 1.0]),
        weight: V3::splat([0.0; 3]),
        pdf: Vf::splat(0.0),
        valid: mask_none(),
        transmitted: mask_none(),
        eta: Vf::splat(1.0),
    };
    let mut merge = |k: Vb, s: BsdfSample| {
        out.wi = V3::select(k, s.wi, out.wi);
        out.weight = V3::select(k, s.weight, out.weight);
        out.pdf = k.select(s.pdf, out.pdf);
        out.valid = k.select(s.valid, out.valid);
        out.transmitted = k.select(s.transmitted, out.transmitted);
        out.eta = k.select(s.eta, out.eta);
    };
    if f.diffuse {
        let k = mat.is(MAT_DIFFUSE, m);
        if k.to_bitmask() != 0 {
            merge(k, lambert_sample(&mat.a, u1, u2));
        }
    }
    if f.phong {
        let k = mat.is(MAT_PHONG, m);
        if k.to_bitmask() != 0 {
            merge(k, phong_sample(&mat.a, &mat.b, mat.s, wo, u0, u1, u2));
        }
    }
    if f.glossy {
        let k = mat.is(MAT_GLOSSY, m);
        if k.to_bitmask() != 0 {
            merge(k, ggx_sample(&mat.a, mat.s, wo, u1, u2));
        }
    }
    if f.mirror {
        let k = mat.is(MAT_MIRROR, m);
        if k.to_bitmask() != 0 {
            merge(k, mirror_sample(&mat.a, wo));
        }
    }
    if f.dielectric {
        let k = mat.is(MAT_DIELECTRIC, m);
        if k.to_bitmask() != 0 {
            merge(k, dielectric_sample(mat.s, wo, u0));
        }
    }
    if f.conductor {
        let k = mat.is(MAT_CONDUCTOR, m);
        if k.to_bitmask() != 0 {
            merge(k, conductor_sample(&mat.conductor(), wo));
        }
    }
    if f.rough_conductor {
        let k = mat.is(MAT_ROUGH_CONDUCTOR, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.s, mat.t);
            merge(k, roughconductor_sample(&mat.conductor(), &mf, wo, u1, u2));
        }
    }
    if f.plastic {
        let k = mat.is(MAT_PLASTIC, m);
        if k.to_bitmask() != 0 {
            merge(k, plastic_sample(&mat.plastic(), wo, u0, u1, u2));
        }
    }
    if f.rough_plastic {
        let k = mat.is(MAT_ROUGH_PLASTIC, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.t, mat.t);
            let table = mask_u(k).select(mat.table, Vu::splat(0));
            merge(
                k,
                roughplastic_sample(&mat.plastic(), &mf, rough_t, table, wo, u0, u1, u2),
            );
        }
    }
    if f.rough_dielectric {
        let k = mat.is(MAT_ROUGH_DIELECTRIC, m);
        if k.to_bitmask() != 0 {
            let mf = mat.microfacet(mat.t, mat.u);
            merge(
                k,
                roughdielectric_sample(&mat.dielectric(), &mf, wo, u0, u1, u2),
            );
        }
    }
    if f.thin_dielectric {
        let k = mat.is(MAT_THIN_DIELECTRIC, m);
        if k.to_bitmask() != 0 {
            merge(k, thindielectric_sample(&mat.dielectric(), wo, u0));
        }
    }
    out.valid &= m;
    out
}

/// The gradient (∂h/∂u', ∂h/∂v') of the luminance h of the image textures `idx` (bitmaps
/// where `m`) at the mapped (u', v') of each lane, as Mitsuba 3's bitmap `eval_1_grad`: the
/// derivative of the bilinear interpolant inside the texel cell holding the point,
/// (w·((1 − wy)·(T10 − T00) + wy·(T11 − T01)), h·((1 − wx)·(T01 − T00) + wx·(T11 − T10)))
/// for a w×h image; zero for nearest filtering and for lanes outside `m`.
pub fn bitmap_gradient(
    u: Vf,
    v: Vf,
    textures: &[TextureRow],
    images: &[Arc<Image>],
    idx: Vu,
    m: Vb,
) -> (Vf, Vf) {
    let mut near = [0u32; LANES];
    let ia = idx.as_array();
    for (i, n) in near.iter_mut().enumerate() {
        if m.to_bitmask() & (1 << i) != 0 {
            *n = textures[ia[i] as usize].nearest;
        }
    }
    let live = m & !mask_f(Vu::new(near));
    let (taps, t, wv, hv) = level_taps(u, v, textures, images, idx, live, Vu::splat(0));
    let (dx, dy) = bilinear_gradient(&taps, &t);
    let zero = Vf::splat(0.0);
    (live.select(wv * dx, zero), live.select(hv * dy, zero))
}
