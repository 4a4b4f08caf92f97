//! The f32 form of an analytic shape's transform, shared by the scene compiler (which checks it
//! once, so a scene that compiles never fails later) and the accelerator (which stores it):
//! the world → local map (origin, inverse linear part) and padded world bounds, all finite
//! f32. Validation in f64 alone is not enough: a radius of 1e-40, a centre at 1e39 or a scale
//! of 1e-39 are fine f64 maps whose f32 inverse or translation overflows.

use super::desc::{Affine, Geometry};

/// An analytic shape's transform as the f32 kernels use it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct F32Map {
    /// The local origin in world space (to_world's translation, rounded to f32).
    pub origin: [f32; 3],
    /// World → local linear part (the inverse of to_world's, rounded to f32).
    pub linear: [[f32; 3]; 3],
    /// Conservative world bounds (None: no local box, the unbounded plane).
    pub bounds: Option<([f32; 3], [f32; 3])>,
}

/// An axis-aligned box (lo, hi) in f64.
pub type Box3 = ([f64; 3], [f64; 3]);

/// The local bounding box of a canonical shape (None for the plane, which is unbounded), or
/// why the shape's own parameters are unusable (cone radii, polygon vertices).
pub fn local_box(g: &Geometry) -> Result<Option<Box3>, String> {
    Ok(Some(match g {
        Geometry::Sphere | Geometry::Box => ([-1.0; 3], [1.0; 3]),
        Geometry::Plane => return Ok(None),
        Geometry::Disk => ([-1.0, -1.0, 0.0], [1.0, 1.0, 0.0]),
        Geometry::Cone { r0, r1, .. } => cone_box(*r0, *r1)?,
        Geometry::Polygon { vertices } => polygon_box(vertices)?,
        Geometry::Sdf(s) => {
            s.check()?;
            match s.local_bound() {
                Some(b) => b,
                None => return Ok(None),
            }
        }
        Geometry::Triangles { .. } => return Err("triangles are not an analytic shape".into()),
    }))
}

/// The local box of a cone with radii r0 (z = 0) and r1 (z = 1).
pub fn cone_box(r0: f32, r1: f32) -> Result<Box3, String> {
    let ok = |r: f32| r.is_finite() && r >= 0.0;
    if !ok(r0) || !ok(r1) || r0.max(r1) <= 0.0 {
        return Err(format!(
            "cone: radii must be finite, >= 0 and not both 0 (got {r0}, {r1})"
        ));
    }
    let r = r0.max(r1) as f64;
    Ok(([-r, -r, 0.0], [r, r, 1.0]))
}

/// The local box of a z = 0 polygon.
pub fn polygon_box(vertices: &[[f32; 2]]) -> Result<Box3, String> {
    if vertices.len() < 3 {
        return Err(format!(
            "polygon: needs at least 3 vertices (got {})",
            vertices.len()
        ));
    }
    if vertices.iter().flatten().any(|x| !x.is_finite()) {
        return Err("polygon: vertex is not finite".into());
    }
    let mut lo = [f64::INFINITY, f64::INFINITY, 0.0];
    let mut hi = [f64::NEG_INFINITY, f64::NEG_INFINITY, 0.0];
    for v in vertices {
        for a in 0..2 {
            lo[a] = lo[a].min(v[a] as f64);
            hi[a] = hi[a].max(v[a] as f64);
        }
    }
    Ok((lo, hi))
}

/// The f32 map of `to_world` for a shape with local box `local` (None: unbounded), or what is
/// wrong with it: a translation or linear part that is not finite or overflows f32, a
/// singular linear part, an inverse that overflows f32 or whose f32 rounding is itself not
/// invertible within f32 (entries so small they lost their precision), or world bounds that
/// overflow f32.
pub fn f32_map(to_world: &Affine, local: Option<([f64; 3], [f64; 3])>) -> Result<F32Map, String> {
    if to_world.translation.iter().any(|x| !x.is_finite()) {
        return Err("shape transform: translation is not finite".into());
    }
    let origin = to_world.translation.map(|x| x as f32);
    if origin.iter().any(|x| !x.is_finite()) {
        return Err(format!(
            "shape transform: translation {:?} overflows f32 (|x| > {:e})",
            to_world.translation,
            f32::MAX
        ));
    }
    let inv = to_world
        .inverse_linear()
        .ok_or("shape transform: linear part is singular or not finite")?;
    if to_world
        .linear
        .iter()
        .flatten()
        .any(|x| !(x.abs() as f32).is_finite())
    {
        return Err("shape transform: linear part overflows f32".into());
    }
    let linear = inv.map(|r| r.map(|x| x as f32));
    if linear.iter().flatten().any(|x| !x.is_finite()) {
        return Err(
            "shape transform: its inverse overflows f32 (the shape is too small or too thin \
             for f32: a scale below about 1e-38)"
                .into(),
        );
    }
    // The f32 inverse must be invertible in f32 as well: subnormal entries (an axis scaled by
    // more than about 1e38) carry too few bits, and the map back would overflow.
    let back = Affine {
        linear: linear.map(|r| r.map(f64::from)),
        translation: [0.0; 3],
    }
    .inverse_linear();
    let normal = |x: &f32| *x == 0.0 || x.is_normal();
    if !linear.iter().flatten().all(normal)
        || !back.is_some_and(|b| b.iter().flatten().all(|x| (*x as f32).is_finite()))
    {
        return Err(
            "shape transform: its f32 inverse is not invertible in f32 (the shape is too large \
             for f32: a scale above about 1e38)"
                .into(),
        );
    }
    let bounds = match local {
        None => None,
        Some((lo, hi)) => Some(world_bounds(to_world, &inv, lo, hi)?),
    };
    Ok(F32Map {
        origin,
        linear,
        bounds,
    })
}

/// Relative padding of the world bounds per unit of the map's condition number.
///
/// Why: the kernels decide a hit on local coordinates computed in f32 from the world ray. The
/// map's f32 rounding (origin: ½ ulp of the translation; the inverse: ½ ulp per entry) and the
/// transform itself (3 roundings per component, γ(3) relative to |linear|·|p − origin|) move a
/// point by a few ulps of (shape size + distance from the world origin) in world space, times
/// κ = ‖A‖∞·‖A⁻¹‖∞ (the map's condition number) when going back and forth. 2^-16 is 256 such
/// ulps, far above those few while growing a box by a negligible amount, so a hit the kernel
/// reports is never culled by its box.
const PAD_REL: f64 = 1.0 / 65_536.0;

/// The world box of the local box [lo, hi] under `to_world`, padded (see [`PAD_REL`]) and
/// rounded outward to f32.
fn world_bounds(
    to_world: &Affine,
    inv: &[[f64; 3]; 3],
    lo: [f64; 3],
    hi: [f64; 3],
) -> Result<([f32; 3], [f32; 3]), String> {
    let mut wlo = [f64::INFINITY; 3];
    let mut whi = [f64::NEG_INFINITY; 3];
    for c in 0..8 {
        let p = [0, 1, 2].map(|a| if (c >> a) & 1 == 0 { lo[a] } else { hi[a] });
        let w = to_world.point(p);
        for a in 0..3 {
            wlo[a] = wlo[a].min(w[a]);
            whi[a] = whi[a].max(w[a]);
        }
    }
    let norm = |m: &[[f64; 3]; 3]| {
        m.iter()
            .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let kappa = (norm(&to_world.linear) * norm(inv)).max(1.0);
    let size = (0..3)
        .map(|a| (whi[a] - wlo[a]).max(wlo[a].abs()).max(whi[a].abs()))
        .fold(0.0, f64::max);
    let pad = PAD_REL * kappa * size;
    let mut bl = [0f32; 3];
    let mut bh = [0f32; 3];
    for a in 0..3 {
        bl[a] = down(wlo[a] - pad);
        bh[a] = up(whi[a] + pad);
    }
    if bl.iter().chain(bh.iter()).any(|x| !x.is_finite()) {
        return Err("shape transform: world bounds overflow f32".into());
    }
    Ok((bl, bh))
}

/// The largest f32 ≤ x (x finite).
fn down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x {
        step(f, false)
    } else {
        f
    }
}

/// The smallest f32 ≥ x (x finite).
fn up(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) < x {
        step(f, true)
    } else {
        f
    }
}

/// The neighbouring f32 of a non-NaN `f` towards +inf (`up`) or −inf (by its bits: the
/// magnitude's bits are ordered like the values).
fn step(f: f32, up: bool) -> f32 {
    if f == 0.0 {
        let tiny = f32::from_bits(1);
        return if up { tiny } else { -tiny };
    }
    let b = f.to_bits();
    // Away from zero = +1 on the magnitude's bits.
    let away = (f > 0.0) == up;
    f32::from_bits(if away { b + 1 } else { b - 1 })
}
