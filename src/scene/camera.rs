//! The one camera: Mitsuba's `look_at` convention with the image frame precomputed, pinhole or
//! thin lens. The renderer's generate stage, `luch bench` (which frames its mesh with
//! [`Camera::framing`]) and the AOV pass all use it.

use super::desc::CameraDesc;
use crate::{Error, Result};
use glam::DVec3;

fn d3(a: [f32; 3]) -> DVec3 {
    DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64)
}

fn f3(a: DVec3) -> [f32; 3] {
    [a.x as f32, a.y as f32, a.z as f32]
}

/// `a / |a|`, dividing each component (not multiplying by 1/|a|: the frame keeps the rounding
/// it always had, so images stay bit-identical).
fn unit(a: DVec3) -> DVec3 {
    a / a.dot(a).sqrt()
}

/// A camera in Mitsuba's `look_at` convention, with the image frame precomputed: `right`
/// points along increasing image column, `up` along decreasing image row. A thin lens when
/// `lens_radius > 0` (focused at `focus_distance` along `forward`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: [f32; 3],
    pub forward: [f32; 3],
    pub right: [f32; 3],
    pub up: [f32; 3],
    /// tan(vertical fov / 2).
    pub tan_half_fov: f32,
    pub lens_radius: f32,
    pub focus_distance: f32,
    /// Near and far clip distances along `forward` (0 and ∞ without clipping).
    pub near: f32,
    pub far: f32,
}

impl Camera {
    /// `look_at(eye, target, up)` with a vertical field of view in degrees, pinhole. Computed in
    /// f64 so the frame is orthonormal to f32 rounding.
    pub fn look_at(eye: [f32; 3], target: [f32; 3], up: [f32; 3], fov_y_deg: f64) -> Self {
        let e = d3(eye);
        let f = unit(d3(target) - e);
        // Mitsuba: camera +x = left = normalize(up × forward); the image's right is its negation.
        let left = unit(d3(up).cross(f));
        let true_up = f.cross(left);
        Self {
            eye,
            forward: f3(f),
            right: f3(-left),
            up: f3(true_up),
            tan_half_fov: (fov_y_deg.to_radians() * 0.5).tan() as f32,
            lens_radius: 0.0,
            focus_distance: 1.0,
            near: 0.0,
            far: f32::INFINITY,
        }
    }

    /// A pinhole camera that frames the box `bmin..bmax`: it looks at the box's centre from
    /// direction `from` (need not be unit), far enough that the box's bounding sphere fills
    /// the vertical field of view `fov_y_deg` with a 5 % margin, with +y up (+z when `from` is
    /// along ±y). An empty or non-finite box frames the unit sphere at the origin. Used by
    /// `luch bench` to look at an arbitrary mesh (`integrator::batches`).
    pub fn framing(bmin: [f32; 3], bmax: [f32; 3], from: [f32; 3], fov_y_deg: f64) -> Self {
        let (lo, hi) = (d3(bmin), d3(bmax));
        let ok = lo.is_finite() && hi.is_finite() && lo.cmple(hi).all();
        let (center, radius) = if ok {
            ((lo + hi) * 0.5, ((hi - lo).length() * 0.5).max(1e-6))
        } else {
            (DVec3::ZERO, 1.0)
        };
        // The half angle is kept away from 0 so that the distance stays finite.
        let half = (fov_y_deg.to_radians() * 0.5).max(1e-3);
        let dist = radius * 1.05 / half.sin();
        let dir = d3(from).try_normalize().unwrap_or(DVec3::Z);
        let up = if dir.cross(DVec3::Y).length_squared() < 1e-6 {
            DVec3::Z
        } else {
            DVec3::Y
        };
        Camera::look_at(f3(center + dir * dist), f3(center), f3(up), fov_y_deg)
    }

    /// The camera a description asks for; errors when its frame is undefined.
    pub fn from_desc(c: &CameraDesc, source: &str) -> Result<Self> {
        let (eye, look_at, up) = (
            DVec3::from(c.eye),
            DVec3::from(c.look_at),
            DVec3::from(c.up),
        );
        let f = look_at - eye;
        let side = up.cross(f);
        let bad = |what: &str| Err(Error::new(format!("{source}: camera: {what}")));
        // The camera is f32: a point past f32's range would become infinite.
        for (name, v) in [("eye", c.eye), ("look_at", c.look_at), ("up", c.up)] {
            if v.iter().any(|x| !(*x as f32).is_finite()) {
                return bad(&format!(
                    "{name} {v:?} is not a finite f32 (each coordinate within ±{:e})",
                    f32::MAX
                ));
            }
        }
        if f.dot(f).sqrt() <= 0.0 || !f.dot(f).is_finite() {
            return bad("eye and look_at coincide (no viewing direction)");
        }
        let s2 = side.dot(side);
        if s2.is_nan() || s2 <= 1e-24 * f.dot(f) * up.dot(up) {
            return bad("up is parallel to the viewing direction");
        }
        if !(c.fov_y_deg > 0.0 && c.fov_y_deg < 180.0) {
            return bad(&format!("fov {} is outside (0, 180) degrees", c.fov_y_deg));
        }
        let mut cam = Camera::look_at(f3(eye), f3(look_at), f3(up), c.fov_y_deg);
        if let Some(l) = c.lens {
            if !(l.aperture_radius >= 0.0 && l.aperture_radius.is_finite()) {
                return bad("aperture_radius must be a finite number >= 0");
            }
            if !(l.focus_distance > 0.0 && l.focus_distance.is_finite()) {
                return bad("focus_distance must be a positive finite number");
            }
            cam.lens_radius = l.aperture_radius;
            cam.focus_distance = l.focus_distance;
        }
        if let Some([near, far]) = c.clip {
            if !(near >= 0.0 && far > near) || near.is_nan() {
                return bad(&format!(
                    "clip distances {near}, {far}: need 0 <= near < far"
                ));
            }
            (cam.near, cam.far) = (near as f32, far as f32);
        }
        Ok(cam)
    }
}
