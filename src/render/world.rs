//! The renderable scene: triangles with material ids, diffuse/emissive materials, the emitter
//! list for light sampling, a pinhole camera, a constant background and the film size.
//!
//! Everything the path tracer needs per triangle (corner, edges, unit geometric normal) is
//! precomputed once here, so the stages only gather by primitive id.

use crate::{Error, Result};

/// A one-sided Lambertian surface that may also emit (Mitsuba's `diffuse` + `area`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Diffuse reflectance ρ per RGB channel (linear).
    pub reflectance: [f32; 3],
    /// Emitted radiance on the front side (linear RGB); zero for non-emitters.
    pub emission: [f32; 3],
}

impl Material {
    pub fn is_emissive(&self) -> bool {
        self.emission.iter().any(|&e| e > 0.0)
    }
}

/// A pinhole camera in Mitsuba's `look_at` convention, with the image frame precomputed:
/// `right` points along increasing image column, `up` along decreasing image row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: [f32; 3],
    pub forward: [f32; 3],
    pub right: [f32; 3],
    pub up: [f32; 3],
    /// tan(vertical fov / 2).
    pub tan_half_fov: f32,
}

impl Camera {
    /// `look_at(eye, target, up)` with a vertical field of view in degrees. Computed in f64 so
    /// the frame is orthonormal to f32 rounding.
    pub fn look_at(eye: [f32; 3], target: [f32; 3], up: [f32; 3], fov_y_deg: f64) -> Self {
        let e = v64(eye);
        let f = norm(sub(v64(target), e));
        // Mitsuba: camera +x = left = normalize(up × forward); the image's right is its negation.
        let left = norm(cross(v64(up), f));
        let true_up = cross(f, left);
        Self {
            eye,
            forward: v32(f),
            right: v32([-left[0], -left[1], -left[2]]),
            up: v32(true_up),
            tan_half_fov: (fov_y_deg.to_radians() * 0.5).tan() as f32,
        }
    }
}

/// The scene as the path tracer sees it.
#[derive(Clone, Debug)]
pub struct World {
    /// Vertex positions (for the BVH build and the tests).
    pub positions: Vec<[f32; 3]>,
    /// Triangles as vertex indices; the primitive id of a hit indexes this list.
    pub triangles: Vec<[u32; 3]>,
    /// Material of each triangle.
    pub tri_material: Vec<u32>,
    pub materials: Vec<Material>,
    /// Per triangle: first corner, the two edges from it, unit geometric normal
    /// (normalize((p1-p0) × (p2-p0)), computed in f64) and area.
    pub p0: Vec<[f32; 3]>,
    pub e1: Vec<[f32; 3]>,
    pub e2: Vec<[f32; 3]>,
    pub normal: Vec<[f32; 3]>,
    pub area: Vec<f64>,
    /// Emissive triangles and the cumulative area fractions used to pick one ∝ area.
    pub emitters: Vec<u32>,
    pub emitter_cdf: Vec<f32>,
    /// Total emitting area: light samples have area pdf 1 / this.
    pub emitter_area: f64,
    pub camera: Camera,
    pub background: [f32; 3],
    pub width: u32,
    pub height: u32,
    /// Default render settings of the scene (overridable on the command line).
    pub spp: u32,
    /// Maximum path depth in Mitsuba's convention (1 = only directly seen emitters); None =
    /// unlimited.
    pub max_depth: Option<u32>,
    /// Russian roulette starts once this many bounces are done (Mitsuba's `rr_depth`).
    pub rr_depth: u32,
}

/// One named group of triangles with a material, as scene descriptions list them.
pub struct Shape<'a> {
    pub name: &'a str,
    pub vertices: &'a [[f32; 3]],
    pub triangles: &'a [[u32; 3]],
    pub material: u32,
}

impl World {
    /// Build a world from shapes; validates indices, finite vertices and non-degenerate
    /// triangles so that traversal never sees NaN normals.
    pub fn new(
        shapes: &[Shape],
        materials: Vec<Material>,
        camera: Camera,
        width: u32,
        height: u32,
    ) -> Result<Self> {
        let mut w = World {
            positions: Vec::new(),
            triangles: Vec::new(),
            tri_material: Vec::new(),
            materials,
            p0: Vec::new(),
            e1: Vec::new(),
            e2: Vec::new(),
            normal: Vec::new(),
            area: Vec::new(),
            emitters: Vec::new(),
            emitter_cdf: Vec::new(),
            emitter_area: 0.0,
            camera,
            background: [0.0; 3],
            width,
            height,
            spp: 16,
            max_depth: None,
            rr_depth: 5,
        };
        if width == 0 || height == 0 {
            return Err(Error::new(format!("image size {width}x{height} is empty")));
        }
        for s in shapes {
            if s.material as usize >= w.materials.len() {
                return Err(Error::new(format!(
                    "shape '{}': material {} does not exist",
                    s.name, s.material
                )));
            }
            let base = w.positions.len() as u32;
            for v in s.vertices {
                if v.iter().any(|c| !c.is_finite()) {
                    return Err(Error::new(format!(
                        "shape '{}': vertex {v:?} is not finite",
                        s.name
                    )));
                }
            }
            w.positions.extend_from_slice(s.vertices);
            for (k, t) in s.triangles.iter().enumerate() {
                if t.iter().any(|&i| i as usize >= s.vertices.len()) {
                    return Err(Error::new(format!(
                        "shape '{}': triangle {k} indexes a vertex past {}",
                        s.name,
                        s.vertices.len()
                    )));
                }
                let [a, b, c] = t.map(|i| v64(s.vertices[i as usize]));
                let (e1, e2) = (sub(b, a), sub(c, a));
                let n = cross(e1, e2);
                let len = dot(n, n).sqrt();
                if len.is_nan() || len <= 0.0 {
                    return Err(Error::new(format!(
                        "shape '{}': triangle {k} is degenerate (zero area)",
                        s.name
                    )));
                }
                w.triangles.push(t.map(|i| i + base));
                w.tri_material.push(s.material);
                w.p0.push(v32(a));
                w.e1.push(v32(e1));
                w.e2.push(v32(e2));
                w.normal.push(v32([n[0] / len, n[1] / len, n[2] / len]));
                w.area.push(0.5 * len);
            }
        }
        // Emitters: every triangle whose material emits, picked with probability ∝ area.
        let mut acc = 0.0f64;
        let mut cum = Vec::new();
        for (i, &m) in w.tri_material.iter().enumerate() {
            if w.materials[m as usize].is_emissive() {
                w.emitters.push(i as u32);
                acc += w.area[i];
                cum.push(acc);
            }
        }
        w.emitter_area = acc;
        w.emitter_cdf = cum.iter().map(|&c| (c / acc) as f32).collect();
        if let Some(last) = w.emitter_cdf.last_mut() {
            *last = 1.0;
        }
        Ok(w)
    }

    /// Emitted radiance of triangle `prim`'s material.
    pub fn emission(&self, prim: u32) -> [f32; 3] {
        self.materials[self.tri_material[prim as usize] as usize].emission
    }

    /// Diffuse reflectance of triangle `prim`'s material.
    pub fn reflectance(&self, prim: u32) -> [f32; 3] {
        self.materials[self.tri_material[prim as usize] as usize].reflectance
    }

    /// Index into `emitters` of the emitter picked by `u` ∈ [0, 1) (probability ∝ area).
    pub fn pick_emitter(&self, u: f32) -> usize {
        let k = self.emitter_cdf.partition_point(|&c| c <= u);
        k.min(self.emitter_cdf.len().saturating_sub(1))
    }

    pub fn pixels(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

fn v64(a: [f32; 3]) -> [f64; 3] {
    a.map(f64::from)
}
fn v32(a: [f64; 3]) -> [f32; 3] {
    a.map(|x| x as f32)
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn norm(a: [f64; 3]) -> [f64; 3] {
    let l = dot(a, a).sqrt();
    [a[0] / l, a[1] / l, a[2] / l]
}
