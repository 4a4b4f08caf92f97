//! Shared by both stability harnesses (`kernels.rs` for luch-kernels, `main.rs` for luch):
//! the input generator, small f64 vector helpers, and closed test meshes built in f64 and
//! rounded once to f32.

#![allow(dead_code)] // each harness uses a different subset

/// f32 unit roundoff u = 2^-24.
pub const U: f64 = 1.0 / 16_777_216.0;

/// γ(n) = n·u / (1 - n·u) (Higham, Accuracy and Stability of Numerical Algorithms, §3.1):
/// the relative error of n successive f32 roundings.
pub fn gamma(n: f64) -> f64 {
    n * U / (1.0 - n * U)
}

/// SplitMix64 (Steele, Lea & Flood 2014): small, fixed-seed input generator.
pub struct SplitMix(pub u64);

impl SplitMix {
    pub fn next(&mut self) -> u64 {
        luch_kernels::rng::splitmix64(&mut self.0)
    }
    /// Uniform in [0, 1).
    pub fn f(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }
    /// 10^U(lo, hi).
    pub fn log(&mut self, lo: f64, hi: f64) -> f64 {
        10f64.powf(self.range(lo, hi))
    }
    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    pub fn chance(&mut self, p: f64) -> bool {
        self.f() < p
    }
    /// Uniform on the unit sphere (rejection from the cube).
    pub fn unit(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            ];
            let n = len(v);
            if n > 0.1 && n <= 1.0 {
                return v.map(|x| x / n);
            }
        }
    }
    /// Uniform in the unit ball.
    pub fn ball(&mut self) -> [f64; 3] {
        let r = self.f().cbrt();
        self.unit().map(|x| x * r)
    }
}

pub fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
pub fn len(v: [f64; 3]) -> f64 {
    dot(v, v).sqrt()
}
pub fn add(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    core::array::from_fn(|i| a[i] + s * b[i])
}
pub fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    core::array::from_fn(|i| a[i] - b[i])
}
pub fn norm(v: [f64; 3]) -> [f64; 3] {
    let l = len(v);
    v.map(|x| x / l)
}
pub fn f32v(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}
pub fn f64v(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}
/// a - b in f32 (as a renderer computes it).
pub fn sub32(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    core::array::from_fn(|i| a[i] - b[i])
}
/// v / |v| rounded to f32 (length in f64, so the only error is the final rounding).
pub fn normalize32(v: [f32; 3]) -> [f32; 3] {
    f32v(norm(f64v(v)))
}

/// A closed, convex triangle mesh and a ball strictly inside it.
pub struct Mesh {
    pub name: String,
    pub v: Vec<[f32; 3]>,
    pub tri: Vec<[usize; 3]>,
    pub inside: [f64; 3],
    pub inside_r: f64,
    /// A vertex to aim extra rays at (the fan's hub), if any.
    pub hub: Option<usize>,
}

impl Mesh {
    /// Edges shared by two triangles (every edge of a closed mesh), as vertex pairs.
    pub fn edges(&self) -> Vec<(usize, usize)> {
        let mut e: Vec<(usize, usize)> = self
            .tri
            .iter()
            .flat_map(|t| (0..3).map(move |k| (t[k].min(t[(k + 1) % 3]), t[k].max(t[(k + 1) % 3]))))
            .collect();
        e.sort_unstable();
        e.dedup();
        e
    }
}

/// Icosphere: the icosahedron subdivided `level` times, projected to radius `r` about `c`.
pub fn icosphere(level: usize, r: f64, c: [f64; 3]) -> Mesh {
    let g = (1.0 + 5f64.sqrt()) / 2.0;
    let mut v: Vec<[f64; 3]> = Vec::new();
    // Cyclic permutations of (0, ±1, ±g).
    for axis in 0..3 {
        for (a, b) in [(-1.0, -g), (-1.0, g), (1.0, -g), (1.0, g)] {
            let mut p = [0.0; 3];
            p[(axis + 1) % 3] = a;
            p[(axis + 2) % 3] = b;
            v.push(p);
        }
    }
    // Faces: triples of mutually adjacent vertices (edge length 2), oriented outward.
    let mut tri = Vec::new();
    let adj = |i: usize, j: usize| (len(sub(v[i], v[j])) - 2.0).abs() < 1e-9;
    for i in 0..12 {
        for j in i + 1..12 {
            for k in j + 1..12 {
                if adj(i, j) && adj(j, k) && adj(i, k) {
                    let n = cross(sub(v[j], v[i]), sub(v[k], v[i]));
                    tri.push(if dot(n, v[i]) > 0.0 {
                        [i, j, k]
                    } else {
                        [i, k, j]
                    });
                }
            }
        }
    }
    assert_eq!(tri.len(), 20);
    for _ in 0..level {
        let mut mid = std::collections::HashMap::new();
        let mut next = Vec::with_capacity(tri.len() * 4);
        for &[a, b, c] in &tri {
            let mut m = |i: usize, j: usize| {
                *mid.entry((i.min(j), i.max(j))).or_insert_with(|| {
                    v.push(core::array::from_fn(|k| (v[i][k] + v[j][k]) / 2.0));
                    v.len() - 1
                })
            };
            let (ab, bc, ca) = (m(a, b), m(b, c), m(c, a));
            next.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        tri = next;
    }
    let v = v.iter().map(|p| f32v(add(c, norm(*p), r))).collect();
    Mesh {
        name: format!("icosphere {} tris, r {r:e} at {c:?}", tri.len()),
        v,
        tri,
        inside: c,
        inside_r: 0.5 * r,
        hub: None,
    }
}

/// The cube c + [-s, s]³, two triangles per face (the diagonal is a shared edge too).
pub fn cube(s: f64, c: [f64; 3]) -> Mesh {
    let v = (0..8)
        .map(|i| {
            f32v(core::array::from_fn(|k| {
                c[k] + s * (2.0 * ((i >> k) & 1) as f64 - 1.0)
            }))
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tri = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    Mesh {
        name: format!("cube 12 tris, half-size {s:e} at {c:?}"),
        v,
        tri,
        inside: c,
        inside_r: 0.8 * s,
        hub: None,
    }
}

/// A fan of 64 triangles around one hub vertex (the apex of a 64-gon pyramid, height 1.3 r),
/// closed by a second fan of 64 around the base's far apex (a bipyramid, 128 triangles).
pub fn fan64(r: f64, c: [f64; 3]) -> Mesh {
    let n = 64;
    let mut v = vec![
        f32v(add(c, [0.0, 0.0, 1.3], r)),
        f32v(add(c, [0.0, 0.0, -0.4], r)),
    ];
    for i in 0..n {
        let a = i as f64 * std::f64::consts::TAU / n as f64;
        v.push(f32v(add(c, [a.cos(), a.sin(), 0.0], r)));
    }
    let mut tri = Vec::new();
    for i in 0..n {
        let (b0, b1) = (2 + i, 2 + (i + 1) % n);
        tri.push([0, b0, b1]);
        tri.push([1, b1, b0]);
    }
    Mesh {
        name: format!("fan 64 (+64) tris, r {r:e} at {c:?}"),
        v,
        tri,
        inside: add(c, [0.0, 0.0, 0.2], r),
        inside_r: 0.15 * r,
        hub: Some(0),
    }
}

/// A ray aimed exactly at a shared vertex or at a point of a shared edge of `m`.
/// From inside: origin in the inner ball, d = target - origin, t unbounded (the exact ray must
/// leave the closed mesh). From outside: an inner point q, the origin beyond the target on the
/// line from q (o = q + k (target - q), k in [1.5, 6]: outside, the mesh being convex), d = q - o
/// and t in (0, 1] (the exact segment ends inside, so it must cross the surface).
/// Returns (o, d, tmax, inside?).
pub fn aimed_ray(
    m: &Mesh,
    edges: &[(usize, usize)],
    g: &mut SplitMix,
) -> ([f32; 3], [f32; 3], f32, bool) {
    let hub = m.hub.filter(|_| g.chance(0.3));
    let target: [f32; 3] = if let Some(h) = hub {
        m.v[h]
    } else if g.chance(0.35) {
        m.v[g.below(m.v.len())]
    } else {
        let (a, b) = edges[g.below(edges.len())];
        let (a, b) = (m.v[a], m.v[b]);
        // s = 1/2 half the time (exact midpoints on axis-aligned edges), else random.
        let s = if g.chance(0.5) { 0.5 } else { g.f() as f32 };
        core::array::from_fn(|i| a[i] + s * (b[i] - a[i]))
    };
    let q = add(m.inside, g.ball(), m.inside_r);
    if g.chance(0.5) {
        let o = f32v(q);
        (o, sub32(target, o), f32::INFINITY, true)
    } else {
        let k = g.range(1.5, 6.0);
        let o = f32v(add(q, sub(f64v(target), q), k));
        (o, sub32(f32v(q), o), 1.0, false)
    }
}
