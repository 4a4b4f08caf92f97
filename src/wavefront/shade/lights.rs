//! Light sampling for next-event estimation and the light pdf of emitter hits (for MIS).
//!
//! A light is picked with probability `pick` (∝ power, `CompiledScene::collect_lights`), then a point
//! on it: uniform by area on triangles and disks (area pdf 1/A, converted to solid angle by
//! d²/cos θ_l), uniform in the cone a sphere subtends (solid-angle pdf), the point or spot
//! light's position (a delta: no MIS, contribution I/d², times the spot's falloff), or the
//! direction a directional light comes from (a delta at infinity: contribution E), or a
//! direction of the environment map by its 2-D piecewise-constant distribution
//! (`luch_kernels::envmap`: solid-angle pdf p(s, t)/(2π² sin θ); MIS with BSDF sampling both
//! ways, `env_pdf` giving misses their weight).

use super::tables::{
    LightRow, ShadeTables, LIGHT_DIRECTIONAL, LIGHT_DISK, LIGHT_ENV, LIGHT_POINT, LIGHT_SPHERE,
    LIGHT_SPOT, LIGHT_TRIANGLE, NO_TEXTURE,
};
use crate::scene::compiled::Features;
use crate::scene::compiled::NO_LIGHT;
use crate::scene::envmap::EnvTables;
use luch_kernels::emitters::{
    concentric_disk, sphere_light_in_shell, sphere_light_pdf, sphere_light_sample, spot_falloff,
    triangle_point, SpotCone,
};
use luch_kernels::envmap::{envmap_lookup, envmap_pdf, envmap_pdf_st, envmap_sample, envmap_st};
use luch_kernels::lanes::V3;
use luch_kernels::offset::offset_ray_origin;
use luch_kernels::offset::{sphere_point_with_error, triangle_point_error};
use luch_kernels::sampling::{cosine_hemisphere, local_to_world, onb};
use luch_kernels::simd::{mask_f, mask_u, Vb, Vf, Vu, LANES};
use luch_kernels::texture::UvMap;

/// Up to this many lights, a lane's light is chosen by LANES-wide compares and selects over
/// all of them (no per-lane lookups); past it, by a per-lane binary search and lookup.
pub const SELECT_LIGHTS: usize = 8;

/// LANES lights.
#[derive(Clone, Copy, Debug)]
pub struct Lights {
    pub kind: Vu,
    pub p: V3,
    pub u: V3,
    pub v: V3,
    pub n: V3,
    pub le: V3,
    pub radius: Vf,
    pub inv_area: Vf,
    pub pick: Vf,
    pub two_sided: Vb,
    /// Sphere lights whose front side is the inside (Mitsuba's `flip_normals`).
    pub inward: Vb,
    /// Spot lights' `LightRow::cone`.
    pub cone: [Vf; 4],
    /// `LightRow::tex` and `LightRow::prim` (textured triangle emitters).
    pub tex: Vu,
    pub prim: Vu,
}

impl Lights {
    fn splat(l: &LightRow) -> Self {
        Self {
            kind: Vu::splat(l.kind),
            p: V3::splat(l.p),
            u: V3::splat(l.u),
            v: V3::splat(l.v),
            n: V3::splat(l.n),
            le: V3::splat(l.le),
            radius: Vf::splat(l.radius),
            inv_area: Vf::splat(l.inv_area),
            pick: Vf::splat(l.pick),
            two_sided: mask_f(Vu::splat(l.two_sided)),
            inward: mask_f(Vu::splat(l.inward)),
            cone: l.cone.map(Vf::splat),
            tex: Vu::splat(l.tex),
            prim: Vu::splat(l.prim),
        }
    }

    fn select(m: Vb, a: &Self, b: &Self) -> Self {
        Self {
            kind: mask_u(m).select(a.kind, b.kind),
            p: V3::select(m, a.p, b.p),
            u: V3::select(m, a.u, b.u),
            v: V3::select(m, a.v, b.v),
            n: V3::select(m, a.n, b.n),
            le: V3::select(m, a.le, b.le),
            radius: m.select(a.radius, b.radius),
            inv_area: m.select(a.inv_area, b.inv_area),
            pick: m.select(a.pick, b.pick),
            two_sided: m.select(a.two_sided, b.two_sided),
            inward: m.select(a.inward, b.inward),
            cone: [0, 1, 2, 3].map(|k| m.select(a.cone[k], b.cone[k])),
            tex: mask_u(m).select(a.tex, b.tex),
            prim: mask_u(m).select(a.prim, b.prim),
        }
    }

    #[inline(always)]
    pub fn is(&self, kind: u32) -> Vb {
        mask_f(self.kind.simd_eq(Vu::splat(kind)))
    }
}

/// The lights of LANES indices (lanes outside `m` read light 0); by selects over all lights
/// when there are few (see `materials::SELECT_MATERIALS` for why).
pub fn gather_lights(t: &[LightRow], idx: Vu, m: Vb) -> Lights {
    let idx = mask_u(m).select(idx, Vu::splat(0));
    if t.len() <= SELECT_LIGHTS {
        let mut out = Lights::splat(&t[0]);
        for (k, l) in t.iter().enumerate().skip(1) {
            let mk = mask_f(idx.simd_eq(Vu::splat(k as u32)));
            if mk.to_bitmask() != 0 {
                out = Lights::select(mk, &Lights::splat(l), &out);
            }
        }
        return out;
    }
    let mut f = [[0.0f32; LANES]; 22];
    let mut kind = [0u32; LANES];
    let mut two = [0u32; LANES];
    let mut inward = [0u32; LANES];
    let mut tex = [0u32; LANES];
    let mut prim = [0u32; LANES];
    for (i, &k) in idx.as_array().iter().enumerate() {
        let l = &t[k as usize];
        kind[i] = l.kind;
        (tex[i], prim[i]) = (l.tex, l.prim);
        two[i] = l.two_sided;
        inward[i] = l.inward;
        for (j, v) in [l.p, l.u, l.v, l.n, l.le].iter().enumerate() {
            for c in 0..3 {
                f[3 * j + c][i] = v[c];
            }
        }
        f[15][i] = l.radius;
        f[16][i] = l.inv_area;
        f[17][i] = l.pick;
        for k in 0..4 {
            f[18 + k][i] = l.cone[k];
        }
    }
    let v = |c: usize| V3::new(Vf::new(f[c]), Vf::new(f[c + 1]), Vf::new(f[c + 2]));
    Lights {
        kind: Vu::new(kind),
        p: v(0),
        u: v(3),
        v: v(6),
        n: v(9),
        le: v(12),
        radius: Vf::new(f[15]),
        inv_area: Vf::new(f[16]),
        pick: Vf::new(f[17]),
        two_sided: mask_f(Vu::new(two)),
        inward: mask_f(Vu::new(inward)),
        cone: [0, 1, 2, 3].map(|k| Vf::new(f[18 + k])),
        tex: Vu::new(tex),
        prim: Vu::new(prim),
    }
}

/// The index of the light the fixed pick chooses with `u`: the number of cdf entries <= u,
/// at most len − 1.
#[inline]
pub fn light_index(t: &ShadeTables, u: f32) -> u32 {
    t.light_cdf
        .partition_point(|&c| c <= u)
        .min(t.lights.len() - 1) as u32
}

/// The light each lane picks with `u` (the number of cdf entries <= u, at most len − 1).
pub fn pick_lights(t: &ShadeTables, u: Vf) -> Lights {
    let nl = t.lights.len();
    if nl <= SELECT_LIGHTS {
        let mut pick = Vu::splat(0);
        for &c in &t.light_cdf[..nl - 1] {
            pick += mask_u(Vf::splat(c).simd_le(u)) & Vu::splat(1);
        }
        let mut out = Lights::splat(&t.lights[0]);
        for (k, l) in t.lights.iter().enumerate().skip(1) {
            let m = mask_f(pick.simd_eq(Vu::splat(k as u32)));
            if m.to_bitmask() != 0 {
                out = Lights::select(m, &Lights::splat(l), &out);
            }
        }
        out
    } else {
        let mut idx = [0u32; LANES];
        for (i, &ui) in u.as_array().iter().enumerate() {
            idx[i] = light_index(t, ui);
        }
        gather_lights(&t.lights, Vu::new(idx), mask_f(Vu::splat(u32::MAX)))
    }
}

/// Where and which way light leaves LANES lights (photons, light subpaths).
pub struct Emission {
    /// The point on the light (the position of point and spot lights).
    pub q: V3,
    /// The emitting side's unit normal at q (area lights).
    pub nl: V3,
    /// Unit direction of the emitted ray.
    pub dir: V3,
    /// Where the ray starts: q offset off the surface along nl (the position for points).
    pub origin: V3,
    /// cos(nl, dir) for area lights (the cosine-hemisphere sample's z).
    pub cos_l: Vf,
    /// Point and spot lights.
    pub point: Vb,
    /// The spot's falloff along dir (1 elsewhere).
    pub fall: Vf,
    /// Lanes of `m` with an emission (area lights: a positive cosine and area; points: a
    /// positive falloff).
    pub valid: Vb,
}

/// Sample an emission from each lane's light `l` (lanes `m`): a point uniform by area on
/// triangles, disks and spheres (u1, u2), for two-sided emitters either side with probability
/// 1/2 (us), a cosine-distributed direction about that side's normal (d1, d2); uniform
/// directions (d1, d2) from point and spot lights. The caller forms the weights (photon flux,
/// a light subpath's pdfs).
#[allow(clippy::too_many_arguments)]
pub fn sample_emission(
    f: &Features,
    l: &Lights,
    m: Vb,
    u1: Vf,
    u2: Vf,
    us: Vf,
    d1: Vf,
    d2: Vf,
) -> Emission {
    let zero = Vf::splat(0.0);
    let one = Vf::splat(1.0);
    let two_pi = Vf::splat(2.0 * std::f32::consts::PI);
    let mut q = triangle_point(&l.p, &l.u, &l.v, u1, u2);
    let mut nl = l.n;
    if f.disk_lights {
        let k = l.is(LIGHT_DISK);
        if k.to_bitmask() != 0 {
            let (x, y) = concentric_disk(u1, u2);
            q = V3::select(k, l.u.mul_add(x, l.v.mul_add(y, l.p)), q);
        }
    }
    if f.sphere_lights {
        let k = l.is(LIGHT_SPHERE);
        if k.to_bitmask() != 0 {
            let z = one - Vf::splat(2.0) * u1;
            let r = (one - z * z).max(zero).sqrt();
            let phi = two_pi * u2;
            let nrm = V3::new(r * phi.cos(), r * phi.sin(), z);
            q = V3::select(k, nrm.mul_add(l.radius, l.p), q);
            nl = V3::select(k, V3::select(l.inward, -nrm, nrm), nl);
        }
    }
    let back = l.two_sided & us.simd_lt(Vf::splat(0.5));
    nl = V3::select(back, -nl, nl);
    let (local, _) = cosine_hemisphere(d1, d2);
    let (t1, t2) = onb(&nl);
    let mut dir = local_to_world(&local, &t1, &t2, &nl);
    let mut valid = m & local.z.simd_gt(zero) & l.inv_area.simd_gt(zero);
    let mut origin = offset_ray_origin(q, nl);
    let point = l.is(LIGHT_POINT) | l.is(LIGHT_SPOT);
    let mut fall = one;
    if (f.point_lights || f.spot_lights) && point.to_bitmask() != 0 {
        let z = one - Vf::splat(2.0) * d1;
        let r = (one - z * z).max(zero).sqrt();
        let phi = two_pi * d2;
        let w = V3::new(r * phi.cos(), r * phi.sin(), z);
        if f.spot_lights {
            let k = l.is(LIGHT_SPOT);
            if k.to_bitmask() != 0 {
                let local = V3::new(l.u.dot(w), l.v.dot(w), l.n.dot(w));
                let cone = SpotCone {
                    cos_cutoff: l.cone[0],
                    cos_beam: l.cone[1],
                    cutoff: l.cone[2],
                    inv_transition: l.cone[3],
                };
                fall = k.select(spot_falloff(&local, &cone), one);
            }
        }
        dir = V3::select(point, w, dir);
        origin = V3::select(point, l.p, origin);
        q = V3::select(point, l.p, q);
        valid = point.select(m & fall.simd_gt(zero), valid);
    }
    Emission {
        q,
        nl,
        dir,
        origin,
        cos_l: local.z,
        point,
        fall,
        valid,
    }
}

/// A light sample seen from p.
pub struct LightSample {
    /// The point on the light (for the shadow ray; for a directional light a point beyond the
    /// scene's bounding sphere) and the light's unit normal there (zero for delta lights).
    pub q: V3,
    pub nl: V3,
    /// Unit direction p → q and the squared distance.
    pub wi: V3,
    pub dist2: Vf,
    /// Radiance arriving along wi (I/d² for point lights, times the falloff for spot lights,
    /// E for directional lights).
    pub li: V3,
    /// Solid-angle pdf of the sample including the pick probability (for point lights the
    /// pick probability alone: divide by it, no MIS).
    pub pdf: Vf,
    /// Delta lights (point, spot, directional): MIS weight 1.
    pub delta: Vb,
    /// Samples whose `q` is no surface point (delta lights, the environment map): the shadow
    /// ray ends at q itself, not offset.
    pub far: Vb,
    pub valid: Vb,
}

/// World directions d in the map's local frame (Rᵀ·d).
#[inline(always)]
fn to_local(e: &EnvTables, d: &V3) -> V3 {
    let r = &e.rot;
    let c = |j: usize| V3::splat([r[0][j], r[1][j], r[2][j]]);
    V3::new(c(0).dot(*d), c(1).dot(*d), c(2).dot(*d))
}

/// The environment map's radiance along unit world directions d (lanes `m`; others 0) and,
/// if it is light-sampled and `with_pdf`, its light-sampling pdf there (solid angle, pick
/// included; else 0): one (s, t) for both.
pub fn env_radiance(t: &ShadeTables, d: &V3, m: Vb, with_pdf: bool) -> (V3, Vf) {
    let e = t
        .env
        .as_ref()
        .expect("an environment map background has tables");
    let local = to_local(e, d);
    let (s, tt) = envmap_st(&local, e.width);
    let l = envmap_lookup(&e.image.texels, e.width, e.height, s, tt, m) * Vf::splat(e.scale);
    let pdf = if with_pdf && t.env_pick > 0.0 {
        envmap_pdf_st(&e.dist(), &local, s, tt, m) * Vf::splat(t.env_pick)
    } else {
        Vf::splat(0.0)
    };
    (l, pdf)
}

/// The light-sampling pdf (solid angle, pick included) of unit world directions d towards
/// the environment map (lanes `m`; 0 elsewhere or without an environment light).
pub fn env_pdf(t: &ShadeTables, d: &V3, m: Vb) -> Vf {
    match &t.env {
        Some(e) if t.env_pick > 0.0 => {
            envmap_pdf(&e.dist(), &to_local(e, d), m) * Vf::splat(t.env_pick)
        }
        _ => Vf::splat(0.0),
    }
}

/// The radiance of textured triangle emitters (`LightRow::tex`) at the point
/// `triangle_point` draws with (u1, u2): barycentrics b1 = √u1·(1 − u2), b2 = √u1·u2 give the
/// point's (u, v) from its triangle's corners, where the texture is looked up bilinearly at
/// the base level (a light sample has no ray cone). Other lanes keep `le`.
pub fn textured_radiance(t: &ShadeTables, l: &Lights, u1: Vf, u2: Vf, m: Vb, le: V3) -> V3 {
    let k = m & l.is(LIGHT_TRIANGLE) & mask_f(l.tex.simd_ne(Vu::splat(NO_TEXTURE)));
    let mut bits = k.to_bitmask();
    if bits == 0 {
        return le;
    }
    let s = u1.sqrt();
    let (b1, b2) = (s * (Vf::splat(1.0) - u2), s * u2);
    let (mut c, mut e1, mut e2) = (
        [[0.0f32; LANES]; 2],
        [[0.0f32; LANES]; 2],
        [[0.0f32; LANES]; 2],
    );
    let mut map = [[[0.0f32; LANES]; 3]; 2];
    let (prim, tex) = (l.prim.as_array(), l.tex.as_array());
    while bits != 0 {
        let i = bits.trailing_zeros() as usize;
        bits &= bits - 1;
        let uv = &t.tri_uv[prim[i] as usize];
        for a in 0..2 {
            c[a][i] = uv[0][a];
            e1[a][i] = uv[1][a] - uv[0][a];
            e2[a][i] = uv[2][a] - uv[0][a];
        }
        let row = &t.textures[tex[i] as usize];
        for (lanes, r) in map.iter_mut().zip(&row.to_uv) {
            for (lane, &x) in lanes.iter_mut().zip(r) {
                lane[i] = x;
            }
        }
    }
    let at = |a: usize| Vf::new(e1[a]).mul_add(b1, Vf::new(e2[a]).mul_add(b2, Vf::new(c[a])));
    let map = UvMap {
        r0: map[0].map(Vf::new),
        r1: map[1].map(Vf::new),
    };
    let (su, sv) = map.apply(at(0), at(1));
    let col = super::materials::bitmap_lookup(su, sv, &t.textures, &t.images, l.tex, k);
    V3::select(k, col, le)
}

/// Sample each lane's light `l` from p with uniforms (u1, u2), for lanes `m`.
pub fn sample_lights(t: &ShadeTables, l: &Lights, p: &V3, u1: Vf, u2: Vf, m: Vb) -> LightSample {
    let f = &t.features;
    let zero = Vf::splat(0.0);
    // Triangles and disks: uniform by area, then the same conversion to solid angle.
    let mut q = triangle_point(&l.p, &l.u, &l.v, u1, u2);
    let mut nl = l.n;
    if f.disk_lights {
        let k = m & l.is(LIGHT_DISK);
        if k.to_bitmask() != 0 {
            let (x, y) = concentric_disk(u1, u2);
            q = V3::select(k, l.u.mul_add(x, l.v.mul_add(y, l.p)), q);
        }
    }
    let w = q - *p;
    let mut dist2 = w.length_squared();
    let mut wi = w * (Vf::splat(1.0) / dist2.sqrt());
    // Two-sided emitters light both sides.
    let cos_l = -nl.dot(wi);
    let cos_l = l.two_sided.select(cos_l.abs(), cos_l);
    // Area pdf 1/A → solid angle: d² / (cos θ_l · A).
    let mut pdf = l.pick * l.inv_area * dist2 / cos_l;
    let mut valid = m & cos_l.simd_gt(zero) & dist2.simd_gt(zero);
    let mut li = l.le;
    if f.textured {
        li = textured_radiance(t, l, u1, u2, m, li);
    }
    let mut delta = mask_f(Vu::splat(0));
    if f.sphere_lights {
        let k = m & l.is(LIGHT_SPHERE);
        if k.to_bitmask() != 0 {
            let s = sphere_light_sample(p, &l.p, l.radius, u1, u2);
            let w = s.point - *p;
            let d2 = w.length_squared();
            let wi_s = w * (Vf::splat(1.0) / d2.sqrt());
            // The kernel's `valid` means "faces p" for points outside the sphere (its cone
            // samples always do). Decided here instead, for both kinds of emitter: a one-sided
            // sphere emits outward (the point's outward normal must face p), a two-sided one
            // both ways; whether the sphere itself blocks the segment is the shadow ray's job.
            // (p on the sphere's surface is common: a shading point on the emitter itself.)
            // The emitting side's normal: outward, or inward for a flipped sphere.
            let front_n = V3::select(l.inward, -s.normal, s.normal);
            let faces = (-front_n.dot(wi_s)).simd_gt(zero);
            let lit = l.two_sided | faces;
            q = V3::select(k, s.point, q);
            nl = V3::select(k, front_n, nl);
            dist2 = k.select(d2, dist2);
            wi = V3::select(k, wi_s, wi);
            // Inside or on the sphere (the shell), the kernel samples uniformly by area but
            // zeroes the pdf of points that do not face p; a two-sided emitter needs the pdf
            // of every point: d² / (|cos θ_q| A), as `emitter_pdf` computes it for hits.
            let shell = sphere_light_in_shell(p, &l.p, l.radius);
            let pa = l.inv_area * d2 / s.normal.dot(wi_s).abs();
            let ps = shell.select(pa, s.pdf);
            pdf = k.select(l.pick * ps, pdf);
            valid = k.select(lit & d2.simd_gt(zero) & ps.simd_gt(zero), valid);
        }
    }
    if f.point_lights {
        let k = m & l.is(LIGHT_POINT);
        if k.to_bitmask() != 0 {
            let w = l.p - *p;
            let d2 = w.length_squared();
            q = V3::select(k, l.p, q);
            nl = V3::select(k, V3::splat([0.0; 3]), nl);
            dist2 = k.select(d2, dist2);
            wi = V3::select(k, w * (Vf::splat(1.0) / d2.sqrt()), wi);
            li = V3::select(k, l.le * (Vf::splat(1.0) / d2), li);
            pdf = k.select(l.pick, pdf);
            valid = k.select(d2.simd_gt(zero), valid);
            delta |= k;
        }
    }
    if f.spot_lights {
        let k = m & l.is(LIGHT_SPOT);
        if k.to_bitmask() != 0 {
            // As a point light, times Mitsuba's falloff towards the shading point in the
            // light's frame (`spot.cpp` sample_direction: local_d = to_world⁻¹ · (−ds.d)).
            let w = l.p - *p;
            let d2 = w.length_squared();
            let wi_s = w * (Vf::splat(1.0) / d2.sqrt());
            let local = V3::new(-l.u.dot(wi_s), -l.v.dot(wi_s), -l.n.dot(wi_s));
            let cone = SpotCone {
                cos_cutoff: l.cone[0],
                cos_beam: l.cone[1],
                cutoff: l.cone[2],
                inv_transition: l.cone[3],
            };
            let fall = spot_falloff(&local, &cone);
            q = V3::select(k, l.p, q);
            nl = V3::select(k, V3::splat([0.0; 3]), nl);
            dist2 = k.select(d2, dist2);
            wi = V3::select(k, wi_s, wi);
            li = V3::select(k, l.le * (fall / d2), li);
            pdf = k.select(l.pick, pdf);
            valid = k.select(d2.simd_gt(zero) & fall.simd_gt(zero), valid);
            delta |= k;
        }
    }
    if f.directional_lights {
        let k = m & l.is(LIGHT_DIRECTIONAL);
        if k.to_bitmask() != 0 {
            // Towards where the light comes from, to 2·max(R, |p − c|) away: past the
            // bounding sphere from any p (Mitsuba's `directional.cpp` sample_direction).
            let wi_d = -l.n;
            let c = V3::splat(t.bound_center);
            let dist =
                Vf::splat(2.0) * Vf::splat(t.bound_radius).max((*p - c).length_squared().sqrt());
            q = V3::select(k, wi_d.mul_add(dist, *p), q);
            nl = V3::select(k, V3::splat([0.0; 3]), nl);
            dist2 = k.select(dist * dist, dist2);
            wi = V3::select(k, wi_d, wi);
            li = V3::select(k, l.le, li);
            pdf = k.select(l.pick, pdf);
            valid = k.select(mask_f(Vu::splat(u32::MAX)), valid);
            delta |= k;
        }
    }
    let mut far = delta;
    if f.env_map {
        let k = m & l.is(LIGHT_ENV);
        if k.to_bitmask() != 0 {
            let e = t.env.as_ref().expect("an environment light has tables");
            let (dl, s, tt, pw) = envmap_sample(&e.dist(), u1, u2, k);
            // world = R·local.
            let r = &e.rot;
            let row = |i: usize| V3::splat(r[i]);
            let wi_e = V3::new(row(0).dot(dl), row(1).dot(dl), row(2).dot(dl));
            let le = envmap_lookup(&e.image.texels, e.width, e.height, s, tt, k);
            // As a directional light: to 2·max(R, |p − c|) away, past the bounding sphere.
            let c = V3::splat(t.bound_center);
            let dist =
                Vf::splat(2.0) * Vf::splat(t.bound_radius).max((*p - c).length_squared().sqrt());
            q = V3::select(k, wi_e.mul_add(dist, *p), q);
            nl = V3::select(k, V3::splat([0.0; 3]), nl);
            dist2 = k.select(dist * dist, dist2);
            wi = V3::select(k, wi_e, wi);
            li = V3::select(k, le * l.le.x, li);
            pdf = k.select(l.pick * pw, pdf);
            valid = k.select(pw.simd_gt(zero), valid);
            far |= k;
        }
    }
    LightSample {
        q,
        nl,
        wi,
        dist2,
        li,
        pdf,
        delta,
        far,
        valid: valid & pdf.simd_gt(zero),
    }
}

/// Light-sampling pdf (solid angle, pick included) of reaching the emitter hit by a ray from
/// `o` at distance `t` with cosine `cos_o` at the emitter, for lanes `m` whose primitive is
/// light `light` (NO_LIGHT: not light-sampled, pdf 0 → full MIS weight).
pub fn emitter_pdf(tables: &ShadeTables, light: Vu, o: &V3, t: Vf, cos_o: Vf, m: Vb) -> Vf {
    let sampled = m & mask_f(light.simd_ne(Vu::splat(NO_LIGHT)));
    if sampled.to_bitmask() == 0 {
        return Vf::splat(0.0);
    }
    let mut l = gather_lights(&tables.lights, light, sampled);
    if let Some(tree) = &tables.light_tree {
        // The probability the tree gave this light from where the ray left.
        l.pick = tree.pick_pdf(light, o, sampled, &tables.lights);
    }
    let mut pdf = l.pick * l.inv_area * t * t / cos_o.abs();
    if tables.features.sphere_lights {
        let k = sampled & l.is(LIGHT_SPHERE);
        if k.to_bitmask() != 0 {
            // From the shell (o inside or on the sphere) sampling was by area (the pdf above);
            // from outside, uniform in the cone.
            let shell = sphere_light_in_shell(o, &l.p, l.radius);
            pdf = k.select(
                shell.select(pdf, l.pick * sphere_light_pdf(o, &l.p, l.radius)),
                pdf,
            );
        }
    }
    sampled.select(pdf, Vf::splat(0.0))
}

/// The sampled light point of `ls` and a per-component bound on its error, for the
/// error-bound offset of a shadow ray's far end (lanes of `m`; point lights are not moved).
/// Triangle and disk lights evaluate q = p + b1·u + b2·v as `triangle_point_error`'s form with
/// |b1|, |b2| ≤ 1 (barycentrics of a sample; the concentric map's x, y exceed 1 by a few ulps
/// at most, far inside the γ(7) constant's slack), so the bound with b = 1 covers them. Sphere
/// lights reproject q onto the sphere with the reprojection's bound.
pub fn light_point_with_error(f: &Features, l: &Lights, ls: &LightSample, m: Vb) -> (V3, V3) {
    let one = Vf::splat(1.0);
    let mut q = ls.q;
    let mut err = triangle_point_error(&l.p, &l.u, &l.v, one, one);
    if f.sphere_lights {
        let k = m & l.is(LIGHT_SPHERE);
        if k.to_bitmask() != 0 {
            let (qs, es) = sphere_point_with_error(&ls.q, &l.p, k.select(l.radius, one));
            q = V3::select(k, qs, q);
            err = V3::select(k, es, err);
        }
    }
    (q, err)
}
