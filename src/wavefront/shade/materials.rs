//! Per-lane material dispatch for the shading stage: gather each lane's material record, then
//! run each BSDF kernel (`luch_kernels::bsdf`) only for the kinds the scene has
//! (`Features`) and only when some lane of the group has that kind, merging results by mask.
//! All directions are in the local shading frame (normal = +z).

use super::tables::{MaterialRow, MAT_DIELECTRIC, MAT_DIFFUSE, MAT_GLOSSY, MAT_MIRROR, MAT_PHONG};
use crate::scene::compiled::Features;
use luch_kernels::bsdf::{
    dielectric_sample, ggx_eval, ggx_sample, lambert_eval, lambert_sample, mirror_sample,
    phong_eval, phong_sample, BsdfSample,
};
use luch_kernels::lanes::V3;
use luch_kernels::simd::{mask_f, mask_none, mask_u, Vb, Vf, Vu, LANES};

/// LANES materials.
#[derive(Clone, Copy, Debug)]
pub struct Mats {
    pub kind: Vu,
    pub two_sided: Vb,
    pub a: V3,
    pub b: V3,
    pub s: Vf,
    pub emission: V3,
}

impl Mats {
    /// Lanes in `m` whose material is `kind`.
    #[inline(always)]
    pub fn is(&self, kind: u32, m: Vb) -> Vb {
        m & mask_f(self.kind.simd_eq(Vu::splat(kind)))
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
        d
    }
}

/// Up to this many materials, a lane's material is assembled by LANES-wide compares and
/// selects over all of them; past it, by per-lane lookups. Per-lane lookups write the lanes
/// one scalar at a time and then read them back as a vector, which stalls store-to-load
/// forwarding (it was the hottest spot of shading in the Cornell profile).
pub const SELECT_MATERIALS: usize = 8;

impl Mats {
    fn splat(r: &MaterialRow) -> Self {
        Self {
            kind: Vu::splat(r.kind),
            two_sided: mask_f(Vu::splat(r.two_sided.wrapping_neg())),
            a: V3::splat(r.a),
            b: V3::splat(r.b),
            s: Vf::splat(r.s),
            emission: V3::splat(r.emission),
        }
    }

    fn select(m: Vb, x: &Self, y: &Self) -> Self {
        Self {
            kind: mask_u(m).select(x.kind, y.kind),
            two_sided: m.select(x.two_sided, y.two_sided),
            a: V3::select(m, x.a, y.a),
            b: V3::select(m, x.b, y.b),
            s: m.select(x.s, y.s),
            emission: V3::select(m, x.emission, y.emission),
        }
    }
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
    let mut f = [[0.0f32; LANES]; 10];
    let mut kind = [0u32; LANES];
    let mut two = [0u32; LANES];
    for (i, &k) in idx.as_array().iter().enumerate() {
        let r = &t[k as usize];
        kind[i] = r.kind;
        two[i] = r.two_sided.wrapping_neg();
        for c in 0..3 {
            f[c][i] = r.a[c];
            f[3 + c][i] = r.b[c];
            f[6 + c][i] = r.emission[c];
        }
        f[9][i] = r.s;
    }
    let v = |c: usize| V3::new(Vf::new(f[c]), Vf::new(f[c + 1]), Vf::new(f[c + 2]));
    Mats {
        kind: Vu::new(kind),
        two_sided: mask_f(Vu::new(two)),
        a: v(0),
        b: v(3),
        s: Vf::new(f[9]),
        emission: v(6),
    }
}

/// f·cos θi and the solid-angle pdf of `wi` for the non-delta materials of lanes `m` (zero on
/// other lanes, and for directions below the horizon).
#[inline(always)]
pub fn eval(f: &Features, mat: &Mats, wo: &V3, wi: &V3, m: Vb) -> (V3, Vf) {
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
    (fc, pdf)
}

/// A BSDF sample for every lane of `m`, from uniforms (u0: lobe choice, u1, u2).
#[inline(always)]
pub fn sample(f: &Features, mat: &Mats, wo: &V3, u: [Vf; 3], m: Vb) -> BsdfSample {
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
    out.valid &= m;
    out
}
