//! Built-in procedural meshes (`builtin:NAME`), deterministic and needing no files. All are
//! closed, consistently oriented (counter-clockwise seen from outside) triangle meshes.
//!
//! - `sphere` / `sphere-small`: geodesic icospheres of radius 1 — each icosahedron face split
//!   into n² triangles by an n-frequency grid, projected on the sphere; 20n² triangles
//!   (n = 224: 1,003,520; n = 32: 20,480), with unit normals.
//! - `knot` / `knot-small`: a tube of radius 0.2 around the (2,3) torus knot on the torus of
//!   radii 1 and 0.4, with a Gram–Schmidt frame; segments × sides × 2 triangles (2000 × 250:
//!   1,000,000; 500 × 50: 50,000), with analytic tube normals.
//! - `cube`: [-1, 1]³, 8 vertices, 12 triangles, no normals.

use glam::DVec3;
use std::collections::HashMap;
use std::f64::consts::TAU;

use super::mesh::Mesh;

const NAMES: &[&str] = &["sphere", "sphere-small", "knot", "knot-small", "cube"];

/// Names accepted by `builtin` (and by `load_mesh` after `builtin:`).
pub fn builtin_names() -> &'static [&'static str] {
    NAMES
}

/// A built-in mesh by name (with or without the `builtin:` prefix).
pub fn builtin(name: &str) -> Option<Mesh> {
    let name = name.strip_prefix("builtin:").unwrap_or(name);
    let mesh = match name {
        "sphere" => icosphere(224),
        "sphere-small" => icosphere(32),
        "knot" => torus_knot(2000, 250),
        "knot-small" => torus_knot(500, 50),
        "cube" => cube(),
        _ => return None,
    };
    Some(Mesh {
        name: format!("builtin:{name}"),
        ..mesh
    })
}

/// The 12 vertices of an icosahedron (cyclic permutations of (0, ±1, ±φ)) and its 20 faces,
/// found as the vertex triples at pairwise edge distance 2 and oriented outward — derived here
/// rather than typed in, so no face can be mistyped.
fn icosahedron() -> ([DVec3; 12], Vec<[usize; 3]>) {
    let phi = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v = [DVec3::ZERO; 12];
    let mut n = 0;
    for axis in 0..3 {
        for (a, b) in [(-1.0, -phi), (-1.0, phi), (1.0, -phi), (1.0, phi)] {
            let mut p = DVec3::ZERO;
            p[(axis + 1) % 3] = a;
            p[(axis + 2) % 3] = b;
            v[n] = p;
            n += 1;
        }
    }
    let edge = |i: usize, j: usize| {
        ((0..3).map(|k| (v[i][k] - v[j][k]).powi(2)).sum::<f64>() - 4.0).abs() < 1e-9
    };
    let mut faces = Vec::new();
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                if edge(i, j) && edge(j, k) && edge(i, k) {
                    let (a, b, c) = (v[i], v[j], v[k]);
                    let nrm = (b - a).cross(c - a);
                    let out = nrm.dot(a + b + c);
                    faces.push(if out > 0.0 { [i, j, k] } else { [i, k, j] });
                }
            }
        }
    }
    (v, faces)
}

/// Geodesic sphere of frequency n: 10n² + 2 vertices, 20n² triangles.
fn icosphere(n: u32) -> Mesh {
    let (corners, faces) = icosahedron();
    let mut positions: Vec<[f32; 3]> = Vec::new();
    // Grid points on an icosahedron edge or corner are shared between faces: key them by their
    // barycentric weights on sorted corner ids, so both faces find the same vertex.
    let mut shared: HashMap<([usize; 3], [u32; 3]), u32> = HashMap::new();
    let mut vertex = |ids: [usize; 3], w: [u32; 3], positions: &mut Vec<[f32; 3]>| -> u32 {
        let mut key: Vec<(usize, u32)> = ids.iter().copied().zip(w).filter(|e| e.1 > 0).collect();
        key.sort_unstable();
        let make = |positions: &mut Vec<[f32; 3]>| {
            let mut p = DVec3::ZERO;
            for &(id, wt) in &key {
                p += corners[id] * wt as f64;
            }
            // Divided by the length (not multiplied by its reciprocal, as `normalize` does):
            // the vertices keep their bits.
            let len = p.length();
            positions.push((p / len).as_vec3().to_array());
            positions.len() as u32 - 1
        };
        if key.len() == 3 {
            return make(positions); // interior of a face: never shared
        }
        let mut k = ([usize::MAX; 3], [0u32; 3]);
        for (slot, &(id, wt)) in key.iter().enumerate() {
            k.0[slot] = id;
            k.1[slot] = wt;
        }
        if let Some(&i) = shared.get(&k) {
            return i;
        }
        let i = make(positions);
        shared.insert(k, i);
        i
    };
    let mut triangles = Vec::with_capacity(20 * (n * n) as usize);
    for f in &faces {
        // Grid point (i, j) = a + (b − a)·i/n + (c − a)·j/n; a row-major index table per face.
        let mut grid = vec![0u32; ((n + 1) * (n + 2) / 2) as usize];
        let at = |i: u32, j: u32| (i * (n + 1) - i * (i.saturating_sub(1)) / 2 + j) as usize;
        for i in 0..=n {
            for j in 0..=n - i {
                grid[at(i, j)] = vertex(*f, [n - i - j, i, j], &mut positions);
            }
        }
        for i in 0..n {
            for j in 0..n - i {
                // "Up" triangle keeps the face's orientation; "down" fills the gap beside it.
                triangles.push([grid[at(i, j)], grid[at(i + 1, j)], grid[at(i, j + 1)]]);
                if i + j + 2 <= n {
                    triangles.push([
                        grid[at(i + 1, j)],
                        grid[at(i + 1, j + 1)],
                        grid[at(i, j + 1)],
                    ]);
                }
            }
        }
    }
    let normals = positions.clone();
    Mesh::new("builtin:sphere", positions, Some(normals), triangles)
}

/// Point on the (p, q) = (2, 3) torus knot and its derivative.
fn knot_curve(t: f64) -> (DVec3, DVec3) {
    let (big_r, r, p, q) = (1.0, 0.4, 2.0, 3.0);
    let ring = big_r + r * (q * t).cos();
    let d_ring = -r * q * (q * t).sin();
    let pos = DVec3::new(
        ring * (p * t).cos(),
        ring * (p * t).sin(),
        r * (q * t).sin(),
    );
    let der = DVec3::new(
        d_ring * (p * t).cos() - ring * p * (p * t).sin(),
        d_ring * (p * t).sin() + ring * p * (p * t).cos(),
        r * q * (q * t).cos(),
    );
    (pos, der)
}

/// Tube radius of the knot (strands of the curve stay ≥ 0.8 apart and its radius of
/// curvature ≥ 0.76, so a 0.2 tube does not touch itself; tested).
pub(crate) const KNOT_TUBE: f64 = 0.2;

/// Tube around the torus knot: `segments` rings of `sides` vertices, periodic in both
/// directions (the curve and its frame are 2π-periodic, so the tube closes exactly).
fn torus_knot(segments: u32, sides: u32) -> Mesh {
    let mut positions = Vec::with_capacity((segments * sides) as usize);
    let mut normals = Vec::with_capacity((segments * sides) as usize);
    for i in 0..segments {
        let t = TAU * i as f64 / segments as f64;
        let (c, d) = knot_curve(t);
        // glam's normalize multiplies by 1/|d|, as the helper it replaces did.
        let tan = d.normalize();
        // Frame: N from the vector between the torus core circle and the curve (never parallel
        // to the tangent here), made orthogonal to T; B = T × N.
        let core = DVec3::new((2.0 * t).cos(), (2.0 * t).sin(), 0.0);
        let u = c - core;
        let nrm = (u - tan * u.dot(tan)).normalize();
        let bin = tan.cross(nrm);
        for j in 0..sides {
            let phi = TAU * j as f64 / sides as f64;
            let out = nrm * phi.cos() + bin * phi.sin();
            positions.push((c + out * KNOT_TUBE).as_vec3().to_array());
            normals.push(out.as_vec3().to_array());
        }
    }
    let id = |i: u32, j: u32| (i % segments) * sides + (j % sides);
    let mut triangles = Vec::with_capacity((2 * segments * sides) as usize);
    for i in 0..segments {
        for j in 0..sides {
            // ∂/∂φ × ∂/∂t points outward, so go around the quad (i,j) → (i,j+1) → (i+1,j).
            let (a, b, c, d) = (id(i, j), id(i, j + 1), id(i + 1, j), id(i + 1, j + 1));
            triangles.push([a, b, c]);
            triangles.push([c, b, d]);
        }
    }
    Mesh::new("builtin:knot", positions, Some(normals), triangles)
}

/// [-1, 1]³: vertex i has x = ±1 by bit 0, y by bit 1, z by bit 2.
fn cube() -> Mesh {
    let positions: Vec<[f32; 3]> = (0..8)
        .map(|i| [0, 1, 2].map(|b| if i >> b & 1 == 1 { 1.0 } else { -1.0 }))
        .collect();
    let mut triangles = Vec::with_capacity(12);
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in 0..2u32 {
            // Counter-clockwise in (u, v) faces +axis (e_u × e_v = e_axis); reversed for −axis.
            let mut quad =
                [(0, 0), (1, 0), (1, 1), (0, 1)].map(|(a, b)| (side << axis) | (a << u) | (b << v));
            if side == 0 {
                quad.reverse();
            }
            triangles.push([quad[0], quad[1], quad[2]]);
            triangles.push([quad[0], quad[2], quad[3]]);
        }
    }
    Mesh::new("builtin:cube", positions, None, triangles)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn icosahedron_has_20_outward_faces() {
        let (v, f) = icosahedron();
        assert_eq!(f.len(), 20);
        for t in &f {
            let n = (v[t[1]] - v[t[0]]).cross(v[t[2]] - v[t[0]]);
            assert!(n.dot(v[t[0]]) > 0.0);
        }
    }

    #[test]
    fn knot_tube_does_not_touch_itself() {
        // Points of the curve more than 1/8 of the period apart (other strands) must be more
        // than two tube radii apart, and the radius of curvature must exceed the tube radius.
        let n = 2000;
        let pts: Vec<DVec3> = (0..n)
            .map(|i| knot_curve(TAU * i as f64 / n as f64).0)
            .collect();
        let mut min_far = f64::INFINITY;
        for i in 0..n {
            for j in i + 1..n {
                if (j - i).min(n - (j - i)) > n / 8 {
                    min_far = min_far.min((pts[i] - pts[j]).length());
                }
            }
        }
        let mut min_curv = f64::INFINITY;
        for i in 0..n {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            let (ab, bc, ca) = (b - a, c - b, a - c);
            let area2 = ab.cross(bc).length();
            let circum = (ab.dot(ab) * bc.dot(bc) * ca.dot(ca)).sqrt() / (2.0 * area2);
            min_curv = min_curv.min(circum);
        }
        println!("knot: strand distance {min_far:.4}, curvature radius {min_curv:.4}");
        assert!(min_far > 2.0 * KNOT_TUBE * 1.5, "{min_far}");
        assert!(min_curv > KNOT_TUBE * 2.0, "{min_curv}");
    }

    #[test]
    fn names_resolve() {
        for n in builtin_names() {
            if n.starts_with("sphere-") || n.starts_with("knot-") || *n == "cube" {
                let m = builtin(n).unwrap();
                assert_eq!(m.name, format!("builtin:{n}"));
                m.validate().unwrap();
            }
        }
        assert!(builtin("teapot").is_none());
        assert_eq!(builtin("builtin:cube").unwrap().triangles.len(), 12);
    }
}
