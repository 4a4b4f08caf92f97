//! Three-component vectors of lanes (`V3`: LANES points or directions, SoA), the vocabulary the
//! kernels share. Scalar `[f32; 3]` values are broadcast with `V3::splat`.

use crate::simd::{Vb, Vf};
use core::ops::{Add, Mul, Neg, Sub};

/// LANES three-component vectors, one `Vf` per component.
#[derive(Clone, Copy, Debug)]
pub struct V3 {
    pub x: Vf,
    pub y: Vf,
    pub z: Vf,
}

impl V3 {
    #[inline(always)]
    pub fn new(x: Vf, y: Vf, z: Vf) -> Self {
        Self { x, y, z }
    }

    /// The same vector in every lane.
    #[inline(always)]
    pub fn splat(v: [f32; 3]) -> Self {
        Self::new(Vf::splat(v[0]), Vf::splat(v[1]), Vf::splat(v[2]))
    }

    #[inline(always)]
    pub fn dot(self, o: Self) -> Vf {
        self.x.mul_add(o.x, self.y.mul_add(o.y, self.z * o.z))
    }

    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// `self * s + o`, per component.
    #[inline(always)]
    pub fn mul_add(self, s: Vf, o: Self) -> Self {
        Self::new(
            self.x.mul_add(s, o.x),
            self.y.mul_add(s, o.y),
            self.z.mul_add(s, o.z),
        )
    }

    #[inline(always)]
    pub fn length_squared(self) -> Vf {
        self.dot(self)
    }

    /// Per lane: `a` where `m` is true, `b` elsewhere.
    #[inline(always)]
    pub fn select(m: Vb, a: Self, b: Self) -> Self {
        Self::new(m.select(a.x, b.x), m.select(a.y, b.y), m.select(a.z, b.z))
    }

    /// Component `axis` (0, 1, 2).
    #[inline(always)]
    pub fn axis(self, axis: usize) -> Vf {
        match axis {
            0 => self.x,
            1 => self.y,
            _ => self.z,
        }
    }
}

impl Add for V3 {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for V3 {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<Vf> for V3 {
    type Output = Self;
    #[inline(always)]
    fn mul(self, s: Vf) -> Self {
        Self::new(self.x * s, self.y * s, self.z * s)
    }
}

impl Neg for V3 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

/// LANES rays: origins, directions and the open interval (tmin, tmax) a hit must lie in.
#[derive(Clone, Copy, Debug)]
pub struct RayLanes {
    pub o: V3,
    pub d: V3,
    pub tmin: Vf,
    pub tmax: Vf,
}

/// One ray in scalar form (for 1-ray × LANES-primitive kernels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray1 {
    pub o: [f32; 3],
    pub d: [f32; 3],
    pub tmin: f32,
    pub tmax: f32,
}

impl RayLanes {
    /// One ray broadcast to every lane (for 1-ray × LANES-primitive kernels).
    #[inline(always)]
    pub fn splat(r: &Ray1) -> Self {
        Self {
            o: V3::splat(r.o),
            d: V3::splat(r.d),
            tmin: Vf::splat(r.tmin),
            tmax: Vf::splat(r.tmax),
        }
    }
}

/// A closest hit of LANES rays against one analytic shape: `t` inside the ray's (tmin, tmax)
/// where `mask` is set, and which part of the shape was hit (e.g. a cone's side or a cap, a
/// box's face) so that the normal can be evaluated later without re-deciding it.
#[derive(Clone, Copy, Debug)]
pub struct ShapeHit {
    pub mask: Vb,
    pub t: Vf,
    pub part: crate::simd::Vu,
}

/// World → local map of an analytic shape, stored as `local = linear · (world − origin)`:
/// subtracting the shape's origin first keeps a small shape far from the world origin
/// accurate (the difference is exact when the ray is near the shape, Sterbenz), where a
/// folded 3×4 matrix would cancel catastrophically. Directions map by `linear` alone and are
/// not renormalised, so t is the same in both spaces.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldToLocal {
    pub origin: [f32; 3],
    /// Row-major.
    pub linear: [[f32; 3]; 3],
}

impl WorldToLocal {
    #[inline(always)]
    pub fn vector(&self, v: &V3) -> V3 {
        let r = |i: usize| {
            let a = self.linear[i];
            v.x.mul_add(
                Vf::splat(a[0]),
                v.y.mul_add(Vf::splat(a[1]), v.z * Vf::splat(a[2])),
            )
        };
        V3::new(r(0), r(1), r(2))
    }

    #[inline(always)]
    pub fn point(&self, p: &V3) -> V3 {
        self.vector(&(*p - V3::splat(self.origin)))
    }

    /// The rays in local space (same tmin, tmax).
    #[inline(always)]
    pub fn rays(&self, r: &RayLanes) -> RayLanes {
        RayLanes {
            o: self.point(&r.o),
            d: self.vector(&r.d),
            tmin: r.tmin,
            tmax: r.tmax,
        }
    }

    /// A local normal (gradient) back in world space: the transpose of `linear` (the inverse
    /// transpose of local → world), not normalised.
    #[inline(always)]
    pub fn normal_to_world(&self, n: &V3) -> V3 {
        let a = &self.linear;
        let c = |j: usize| {
            n.x.mul_add(
                Vf::splat(a[0][j]),
                n.y.mul_add(Vf::splat(a[1][j]), n.z * Vf::splat(a[2][j])),
            )
        };
        V3::new(c(0), c(1), c(2))
    }
}
