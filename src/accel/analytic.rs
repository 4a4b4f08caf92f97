//! Analytic shapes in the BVH: each kept in its canonical local form (src/scene/desc.rs) with a
//! world → local map, tested by the lane kernels of `luch_kernels::shape_quadric` and
//! `luch_kernels::shape_planar` on rays carried into local space.
//!
//! The table is SoA-ish: one row per shape of kind, map and world bounds, and the polygons'
//! vertices in two shared rows (x, y) that a `Polygon { first, count }` slices. Rays are mapped
//! with [`WorldToLocal`] (local = linear·(world − origin), directions not renormalised), so a
//! kernel's t is the world t and no conversion is needed on the way back.

use crate::scene::desc::Affine;
use crate::scene::sdf::SdfShape;
use crate::scene::shape_map::{cone_box, f32_map, polygon_box};
use luch_kernels::lanes::{Ray1, RayLanes, ShapeHit, WorldToLocal, V3};
use luch_kernels::sdf::{march, normal_central};
use luch_kernels::shape_planar::{box_hit, box_normal, disk_hit, plane_hit, polygon_hit};
use luch_kernels::shape_quadric::{cone_hit, cone_normal, sphere_hit, sphere_normal};
use luch_kernels::simd::{self as s, Vb, Vf, Vu};

/// An f32 local box (lo, hi).
type LocalBox = ([f32; 3], [f32; 3]);

/// A canonical shape (see src/scene/desc.rs for each one's local form).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AnalyticKind {
    /// |p| = 1.
    Sphere,
    /// z = 0, front normal +z, unbounded (kept outside the tree).
    Plane,
    /// z = 0, x² + y² ≤ 1, front normal +z.
    Disk,
    /// Side x² + y² = (r0 + (r1 − r0)·z)², 0 ≤ z ≤ 1; `caps` bit 0 = bottom, bit 1 = top.
    Cone { r0: f32, r1: f32, caps: u32 },
    /// [−1, 1]³, part = face 0..5 (−x, +x, −y, +y, −z, +z).
    Box,
    /// z = 0 polygon (even-odd rule) whose vertices are `count` entries of the set's vertex
    /// rows from `first` (`push` fills these in; the values passed to it are ignored).
    Polygon { first: u32, count: u32 },
    /// A signed-distance shape `sdfs[id]` (src/scene/sdf.rs), sphere-traced in local space
    /// from where the ray enters its local bound; part = the material id of the nearest
    /// program part at the hit.
    Sdf { id: u32 },
}

/// The analytic shapes of a scene. Shape `k` is the k-th `push`.
#[derive(Clone, Debug, Default)]
pub struct AnalyticSet {
    kind: Vec<AnalyticKind>,
    to_local: Vec<WorldToLocal>,
    bounds: Vec<Option<([f32; 3], [f32; 3])>>,
    /// Polygon vertex rows (x and y), shared by every polygon.
    xs: Vec<f32>,
    ys: Vec<f32>,
    /// SDF shapes and their local bounds (None: unbounded).
    sdfs: Vec<(SdfShape, Option<LocalBox>)>,
}

impl AnalyticSet {
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a shape with its local → world map (f64, from src/scene/desc.rs::Affine); computes
    /// the f32 WorldToLocal (origin = to_world's translation, linear = inverse linear part) and
    /// conservative world bounds (None for the plane). Err(String) if the map is singular or
    /// not finite, or polygon vertices < 3. Returns the shape's index k.
    pub fn push(
        &mut self,
        kind: AnalyticKind,
        to_world: &Affine,
        polygon: &[[f32; 2]],
    ) -> Result<u32, String> {
        let mut kind = kind;
        // The shape's local bounding box (None: the unbounded plane).
        let local = match &mut kind {
            AnalyticKind::Sphere | AnalyticKind::Box => Some(([-1.0; 3], [1.0; 3])),
            AnalyticKind::Plane => None,
            AnalyticKind::Disk => Some(([-1.0, -1.0, 0.0], [1.0, 1.0, 0.0])),
            AnalyticKind::Cone { r0, r1, caps } => {
                if *caps > 3 {
                    return Err(format!("cone: caps must be 0..=3 (got {caps})"));
                }
                Some(cone_box(*r0, *r1)?)
            }
            AnalyticKind::Sdf { .. } => return Err("sdf: use push_sdf".into()),
            AnalyticKind::Polygon { .. } => {
                if self.xs.len() + polygon.len() > u32::MAX as usize {
                    return Err("polygon: too many vertices in the scene".into());
                }
                Some(polygon_box(polygon)?)
            }
        };
        let map = f32_map(to_world, local)?;
        if self.kind.len() >= u32::MAX as usize {
            return Err("too many analytic shapes".into());
        }
        if let AnalyticKind::Polygon { first, count } = &mut kind {
            *first = self.xs.len() as u32;
            *count = polygon.len() as u32;
            self.xs.extend(polygon.iter().map(|v| v[0]));
            self.ys.extend(polygon.iter().map(|v| v[1]));
        }
        self.kind.push(kind);
        self.to_local.push(WorldToLocal {
            origin: map.origin,
            linear: map.linear,
        });
        self.bounds.push(map.bounds);
        Ok(self.kind.len() as u32 - 1)
    }

    /// Add an SDF shape with its local → world map, which must be a similarity (rotation,
    /// uniform scale, translation: distances scale by one factor, so the march stays safe).
    pub fn push_sdf(&mut self, shape: &SdfShape, to_world: &Affine) -> Result<u32, String> {
        shape.check()?;
        let l = &to_world.linear;
        let col = |j: usize| [l[0][j], l[1][j], l[2][j]];
        let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let s2 = dot(col(0), col(0));
        let similar = (0..3).all(|i| {
            (0..3).all(|j| {
                let want = if i == j { s2 } else { 0.0 };
                (dot(col(i), col(j)) - want).abs() <= 1e-6 * s2
            })
        });
        if !similar {
            return Err(
                "sdf: the transform must be a similarity (rotation, uniform scale, translation)"
                    .into(),
            );
        }
        let local = shape.local_bound();
        let map = f32_map(to_world, local)?;
        if self.kind.len() >= u32::MAX as usize {
            return Err("too many analytic shapes".into());
        }
        let lb = local.map(|(lo, hi)| (lo.map(|x| x as f32), hi.map(|x| x as f32)));
        self.kind.push(AnalyticKind::Sdf {
            id: self.sdfs.len() as u32,
        });
        self.sdfs.push((shape.clone(), lb));
        self.to_local.push(WorldToLocal {
            origin: map.origin,
            linear: map.linear,
        });
        self.bounds.push(map.bounds);
        Ok(self.kind.len() as u32 - 1)
    }

    pub fn len(&self) -> usize {
        self.kind.len()
    }

    pub fn is_empty(&self) -> bool {
        self.kind.is_empty()
    }

    /// Shape k's kind (a polygon's first/count as stored).
    pub fn kind(&self, k: u32) -> AnalyticKind {
        self.kind[k as usize]
    }

    /// For an SDF shape k: its hit ε in world units (local ε × the map's scale), the distance
    /// within which a march's hit point lies from the surface; None for other kinds.
    pub fn sdf_eps_world(&self, k: u32) -> Option<f32> {
        match self.kind[k as usize] {
            AnalyticKind::Sdf { id } => {
                let r = self.to_local[k as usize].linear[0];
                let inv_scale = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
                Some(self.sdfs[id as usize].0.march.hit_eps / inv_scale)
            }
            _ => None,
        }
    }

    /// For an SDF shape k hit on part `part`: the material its `part_materials` gives that
    /// part (None: the shape's own material, and for other kinds).
    pub fn sdf_part_material(&self, k: u32, part: u32) -> Option<u32> {
        match self.kind[k as usize] {
            AnalyticKind::Sdf { id } => self.sdfs[id as usize]
                .0
                .part_materials
                .get(part as usize)
                .copied(),
            _ => None,
        }
    }

    /// Shape k's world → local map.
    pub fn to_local(&self, k: u32) -> &WorldToLocal {
        &self.to_local[k as usize]
    }

    /// A polygon's vertex rows (x, y); empty for other kinds.
    pub fn polygon(&self, k: u32) -> (&[f32], &[f32]) {
        match self.kind[k as usize] {
            AnalyticKind::Polygon { first, count } => {
                let r = first as usize..(first + count) as usize;
                (&self.xs[r.clone()], &self.ys[r])
            }
            _ => (&[], &[]),
        }
    }

    /// LANES world rays against shape k: transform to local, dispatch on the kind.
    #[inline]
    pub fn hit_packet(&self, k: u32, rays: &RayLanes, active: Vb) -> ShapeHit {
        super::count!(ANALYTIC_TESTS);
        let k = k as usize;
        let r = self.to_local[k].rays(rays);
        match self.kind[k] {
            AnalyticKind::Sphere => sphere_hit(&r, active),
            AnalyticKind::Plane => plane_hit(&r, active),
            AnalyticKind::Disk => disk_hit(&r, active),
            AnalyticKind::Cone { r0, r1, caps } => cone_hit(&r, r0, r1, caps, active),
            AnalyticKind::Box => box_hit(&r, active),
            AnalyticKind::Polygon { first, count } => {
                let v = first as usize..(first + count) as usize;
                polygon_hit(&r, &self.xs[v.clone()], &self.ys[v], active)
            }
            AnalyticKind::Sdf { id } => {
                let (shape, bound) = &self.sdfs[id as usize];
                sdf_hit(shape, bound, &r, active)
            }
        }
    }

    /// One ray against shape k: lane 0 of the packet kernel (the same arithmetic as a packet
    /// lane, so single-ray and packet traversal agree bit for bit). A separate scalar path
    /// would have to be kept identical to six lane kernels; the broadcast costs the same
    /// instructions as one packet test.
    #[inline]
    pub fn hit1(&self, k: u32, ray: &Ray1) -> Option<(f32, u32)> {
        let h = self.hit_packet(k, &RayLanes::splat(ray), s::mask_first(1));
        if s::lane_true(h.mask, 0) {
            Some((s::lane(h.t, 0), s::lane_u(h.part, 0)))
        } else {
            None
        }
    }

    /// CompiledScene-space unit geometric normal (outward / front side) and the hit point at distance
    /// t along the world ray (o, d) for part `part`, returned as `(normal, point)`: the normal
    /// is evaluated in local space at o_l + t·d_l, mapped by `WorldToLocal::normal_to_world`
    /// and normalised; the point is o + t·d (world). A zero-length normal (t not at the
    /// surface, e.g. a sphere's centre) comes back as NaN.
    pub fn surface1(
        &self,
        k: u32,
        o: [f32; 3],
        d: [f32; 3],
        t: f32,
        part: u32,
    ) -> ([f32; 3], [f32; 3]) {
        let m = &self.to_local[k as usize];
        let (ow, dw) = (V3::splat(o), V3::splat(d));
        let tv = Vf::splat(t);
        let pl = m.vector(&dw).mul_add(tv, m.point(&ow));
        let z = Vf::splat(0.0);
        let up = V3::new(z, z, Vf::splat(1.0));
        let nl = match self.kind[k as usize] {
            AnalyticKind::Sphere => sphere_normal(&pl),
            AnalyticKind::Cone { r0, r1, .. } => cone_normal(&pl, Vu::splat(part), r0, r1),
            AnalyticKind::Box => box_normal(Vu::splat(part)),
            AnalyticKind::Sdf { id } => {
                let sh = &self.sdfs[id as usize].0;
                normal_central(&sh.as_sdf(), &pl, sh.normal_h)
            }
            AnalyticKind::Plane | AnalyticKind::Disk | AnalyticKind::Polygon { .. } => up,
        };
        let nw = m.normal_to_world(&nl);
        let n = [s::lane(nw.x, 0), s::lane(nw.y, 0), s::lane(nw.z, 0)];
        // Normalise in f64: a strongly scaled map can push |n|² out of f32 range.
        let len = n
            .iter()
            .map(|&x| (x as f64) * (x as f64))
            .sum::<f64>()
            .sqrt();
        let n = n.map(|x| (x as f64 / len) as f32);
        let p = dw.mul_add(tv, ow);
        (n, [s::lane(p.x, 0), s::lane(p.y, 0), s::lane(p.z, 0)])
    }

    /// The surface parameterisation (u, v) of shape k at the point o + t·d of the world ray
    /// (o, d), as Mitsuba 3 defines it where it has the shape, from the local point:
    /// - sphere: (φ/2π, θ/π), θ from the local +z pole, φ = atan2(y, x) in [0, 2π);
    /// - disk: (r, φ/2π);
    /// - cone (Mitsuba's cylinder; luch's caps likewise): (φ/2π, z);
    /// - plane, polygon (luch only): (x, y); box (luch only): the face's two other
    ///   coordinates mapped to [0, 1].
    pub fn uv1(&self, k: u32, o: [f32; 3], d: [f32; 3], t: f32, part: u32) -> [f32; 2] {
        use std::f64::consts::PI;
        let m = &self.to_local[k as usize];
        let pl = m
            .vector(&V3::splat(d))
            .mul_add(Vf::splat(t), m.point(&V3::splat(o)));
        let p = [pl.x, pl.y, pl.z].map(|c| s::lane(c, 0) as f64);
        let phi = || {
            let a = p[1].atan2(p[0]);
            if a < 0.0 {
                a + 2.0 * PI
            } else {
                a
            }
        };
        let uv = match self.kind[k as usize] {
            AnalyticKind::Sphere => {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                let z = if r > 0.0 {
                    (p[2] / r).clamp(-1.0, 1.0)
                } else {
                    1.0
                };
                [phi() / (2.0 * PI), z.acos() / PI]
            }
            AnalyticKind::Disk => [p[0].hypot(p[1]), phi() / (2.0 * PI)],
            AnalyticKind::Cone { .. } => [phi() / (2.0 * PI), p[2]],
            AnalyticKind::Plane | AnalyticKind::Polygon { .. } | AnalyticKind::Sdf { .. } => {
                [p[0], p[1]]
            }
            AnalyticKind::Box => {
                let axis = (part / 2) as usize % 3;
                let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                [0.5 * (p[a] + 1.0), 0.5 * (p[b] + 1.0)]
            }
        };
        uv.map(|x| x as f32)
    }

    /// The world derivatives (dp/du, dp/dv) of shape k's parameterisation (`uv1`) at the
    /// point o + t·d of the world ray (o, d): the local ones mapped by the inverse of the
    /// world → local map (Mitsuba's values for its sphere, disk and cylinder). None where the
    /// parameterisation has none (cone caps, SDF shapes, a pole or centre, a singular map):
    /// shading then takes any tangent.
    pub fn dpduv1(
        &self,
        k: u32,
        o: [f32; 3],
        d: [f32; 3],
        t: f32,
        part: u32,
    ) -> Option<([f32; 3], [f32; 3])> {
        use std::f64::consts::PI;
        let m = &self.to_local[k as usize];
        let pl = m
            .vector(&V3::splat(d))
            .mul_add(Vf::splat(t), m.point(&V3::splat(o)));
        let p = [pl.x, pl.y, pl.z].map(|c| s::lane(c, 0) as f64);
        let rho = p[0].hypot(p[1]);
        let around = [-2.0 * PI * p[1], 2.0 * PI * p[0], 0.0];
        let (du, dv) = match self.kind[k as usize] {
            AnalyticKind::Sphere => {
                let r = (rho * rho + p[2] * p[2]).sqrt();
                if rho == 0.0 || r == 0.0 {
                    return None;
                }
                let z = p[2] / r;
                (
                    around,
                    [PI * z * p[0] / rho, PI * z * p[1] / rho, -PI * rho],
                )
            }
            AnalyticKind::Disk => {
                if rho == 0.0 {
                    return None;
                }
                ([p[0] / rho, p[1] / rho, 0.0], around)
            }
            AnalyticKind::Cone { r0, r1, .. } => {
                if part != 0 || rho == 0.0 {
                    return None;
                }
                let k = (r1 - r0) as f64;
                (around, [k * p[0] / rho, k * p[1] / rho, 1.0])
            }
            AnalyticKind::Plane | AnalyticKind::Polygon { .. } => {
                ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
            }
            AnalyticKind::Box => {
                let axis = (part / 2) as usize % 3;
                let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                let mut du = [0.0; 3];
                let mut dv = [0.0; 3];
                du[a] = 2.0;
                dv[b] = 2.0;
                (du, dv)
            }
            AnalyticKind::Sdf { .. } => return None,
        };
        // local = A·(world − origin), so world vectors are A⁻¹·local (the adjugate over det).
        let a = m.linear.map(|r| r.map(f64::from));
        let cof = |i: usize, j: usize| {
            let (i1, i2) = ((i + 1) % 3, (i + 2) % 3);
            let (j1, j2) = ((j + 1) % 3, (j + 2) % 3);
            a[i1][j1] * a[i2][j2] - a[i1][j2] * a[i2][j1]
        };
        let det = a[0][0] * cof(0, 0) + a[0][1] * cof(0, 1) + a[0][2] * cof(0, 2);
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        // (A⁻¹)[r][c] = cof(c, r) / det.
        let to_world = |l: [f64; 3]| {
            [0, 1, 2].map(|r| ((0..3).map(|c| cof(c, r) * l[c]).sum::<f64>() / det) as f32)
        };
        Some((to_world(du), to_world(dv)))
    }

    /// Conservative world bounds of shape k (None for unbounded shapes: planes).
    pub fn bounds(&self, k: u32) -> Option<([f32; 3], [f32; 3])> {
        self.bounds[k as usize]
    }
}

/// LANES local rays against an SDF shape: clipped to its local bound (if any), marched from
/// 2·hit_eps past the clipped start (the spawn offset of `luch_kernels::sdf::spawn_offset`: a
/// ray leaving the surface must not stop on it at once; hits closer than that to a ray's
/// origin are not reported), hits strictly inside (tmin, tmax).
#[inline]
fn sdf_hit(shape: &SdfShape, bound: &Option<LocalBox>, r: &RayLanes, active: Vb) -> ShapeHit {
    super::count!(SDF_MARCHES);
    let mut tn = r.tmin;
    let mut tf = r.tmax;
    if let Some((lo, hi)) = bound {
        for a in 0..3 {
            let (o, d) = (r.o.axis(a), r.d.axis(a));
            let inv = Vf::splat(1.0) / d;
            let t0 = (Vf::splat(lo[a]) - o) * inv;
            let t1 = (Vf::splat(hi[a]) - o) * inv;
            let near = t0.simd_lt(t1).select(t0, t1);
            let far = t0.simd_lt(t1).select(t1, t0);
            // NaN (0·inf: an origin on a slab plane of a parallel ray) imposes nothing.
            tn = near.simd_gt(tn).select(near, tn);
            tf = far.simd_lt(tf).select(far, tf);
        }
    }
    let dl = r.d.dot(r.d).sqrt();
    let start = tn + Vf::splat(2.0 * shape.march.hit_eps) / dl;
    let live = active & tn.simd_le(tf) & start.simd_lt(tf);
    let rays = RayLanes {
        o: r.o,
        d: r.d,
        tmin: start,
        tmax: tf,
    };
    let h = march(&shape.as_sdf(), &rays, live, &shape.march);
    let m = h.mask & h.t.simd_gt(r.tmin) & h.t.simd_lt(r.tmax);
    ShapeHit {
        mask: m,
        t: m.select(h.t, Vf::splat(f32::INFINITY)),
        part: s::mask_u(m).select(h.material, Vu::splat(0)),
    }
}
