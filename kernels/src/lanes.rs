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
