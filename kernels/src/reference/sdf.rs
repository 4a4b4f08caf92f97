//! f64 scalar twin of `sdf.rs`: the same programs evaluated one point at a time in double
//! precision, and the same march. Every f32 input is exact in f64; the distance functions are
//! a few dozen roundings deep, so the twin's error is ~2⁻⁵³·(|p| + sizes)·n_ops, far below the
//! f32 kernel's ~2⁻²⁴·(|p| + sizes)·n_ops that the tests bound.

use crate::sdf::{Arc, Domain, Exhaust, MarchParams, Sdf, SdfOp, MAX_STACK};

type P = [f64; 3];

fn len(p: P) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

fn local(dom: &Domain, p: P) -> P {
    let q: P = core::array::from_fn(|i| p[i] - dom.origin[i] as f64);
    let mut l: P = core::array::from_fn(|i| {
        let a = dom.linear[i];
        q[0] * a[0] as f64 + q[1] * a[1] as f64 + q[2] * a[2] as f64
    });
    for (c, &per) in l.iter_mut().zip(&dom.repeat) {
        if per > 0.0 {
            *c = c.abs() % per as f64;
        }
    }
    l
}

/// The 2-D glyph distance (segments and half-circles), in f64.
pub fn glyph_distance_2d(x: f64, y: f64, segs: &[[f32; 4]], arcs: &[Arc]) -> f64 {
    let mut best = f64::INFINITY;
    for s in segs {
        let s = s.map(|v| v as f64);
        let (ex, ey) = (s[2] - s[0], s[3] - s[1]);
        let ee = ex * ex + ey * ey;
        let (fx, fy) = (x - s[0], y - s[1]);
        let h = if ee > 0.0 {
            ((fx * ex + fy * ey) / ee).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((fx - ex * h).powi(2) + (fy - ey * h).powi(2));
    }
    let mut d = best.sqrt();
    for a in arcs {
        let (ox, oy) = (x - a.center[0] as f64, y - a.center[1] as f64);
        let r = a.radius as f64;
        let v = if ox * a.side as f64 > 0.0 {
            ((ox * ox + oy * oy).sqrt() - r).abs()
        } else {
            let ey = oy + if oy > 0.0 { -r } else { r };
            (ox * ox + ey * ey).sqrt()
        };
        d = d.min(v);
    }
    d
}

/// One primitive's local distance at the local point p, in f64.
pub fn primitive(op: &SdfOp, p: P, sdf: &Sdf) -> f64 {
    let f = |v: [f32; 3]| v.map(|x| x as f64);
    match *op {
        SdfOp::Sphere { radius } => len(p) - radius as f64,
        SdfOp::Box { half } => {
            let h = f(half);
            let q: P = core::array::from_fn(|i| p[i].abs() - h[i]);
            len(q.map(|x| x.max(0.0))) + q[0].max(q[1]).max(q[2]).min(0.0)
        }
        SdfOp::SlabBox { lo, hi } => (0..3)
            .map(|i| (lo[i] as f64 - p[i]).max(p[i] - hi[i] as f64))
            .fold(f64::NEG_INFINITY, f64::max),
        SdfOp::RoundBox { half, radius } => {
            let (h, r) = (f(half), radius as f64);
            let q: P = core::array::from_fn(|i| p[i].abs() - h[i] + r);
            len(q.map(|x| x.max(0.0))) + q[0].max(q[1]).max(q[2]).min(0.0) - r
        }
        SdfOp::Capsule { a, b, radius } => {
            let (a, b) = (f(a), f(b));
            let pa: P = core::array::from_fn(|i| p[i] - a[i]);
            let ba: P = core::array::from_fn(|i| b[i] - a[i]);
            let bb = ba[0] * ba[0] + ba[1] * ba[1] + ba[2] * ba[2];
            let h = if bb > 0.0 {
                ((pa[0] * ba[0] + pa[1] * ba[1] + pa[2] * ba[2]) / bb).clamp(0.0, 1.0)
            } else {
                0.0
            };
            len(core::array::from_fn(|i| pa[i] - ba[i] * h)) - radius as f64
        }
        SdfOp::Torus { major, minor } => {
            let qx = p[0].hypot(p[1]) - major as f64;
            qx.hypot(p[2]) - minor as f64
        }
        SdfOp::Plane { normal, h } => {
            let n = f(normal);
            p[0] * n[0] + p[1] * n[1] + p[2] * n[2] + h as f64
        }
        SdfOp::Glyphs {
            first,
            count,
            arc_first,
            arc_count,
            radius,
        } => {
            let segs = &sdf.segments[first as usize..(first + count) as usize];
            let arcs = &sdf.arcs[arc_first as usize..(arc_first + arc_count) as usize];
            let d = glyph_distance_2d(p[0], p[1], segs, arcs);
            (d.powi(8) + p[2].powi(8)).powf(0.125) - radius as f64
        }
        _ => 0.0,
    }
}

/// The program's value and material at p, in f64 (None: invalid program).
pub fn eval(sdf: &Sdf, p: P) -> Option<(f64, u32)> {
    let mut st = Stack {
        v: [(0.0, 0); MAX_STACK],
        n: 0,
    };
    for n in sdf.nodes {
        match n.op {
            SdfOp::Union | SdfOp::Intersection | SdfOp::Difference | SdfOp::SmoothUnion { .. } => {
                let (b, mb) = st.pop()?;
                let (a, ma) = st.pop()?;
                st.push(match n.op {
                    SdfOp::Union => {
                        if b < a {
                            (b, mb)
                        } else {
                            (a, ma)
                        }
                    }
                    SdfOp::Intersection => {
                        if b > a {
                            (b, mb)
                        } else {
                            (a, ma)
                        }
                    }
                    SdfOp::Difference => {
                        if -b > a {
                            (-b, mb)
                        } else {
                            (a, ma)
                        }
                    }
                    SdfOp::SmoothUnion { k } => {
                        let k = k as f64;
                        let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
                        (
                            b + (a - b) * h - k * h * (1.0 - h),
                            if b < a { mb } else { ma },
                        )
                    }
                    _ => unreachable!(),
                })?;
            }
            SdfOp::Complement => {
                let (a, m) = st.pop()?;
                st.push((-a, m))?;
            }
            ref op => {
                let v = primitive(op, local(&n.domain, p), sdf);
                st.push((v * n.domain.scale as f64, n.material))?;
            }
        }
    }
    if st.n == 1 {
        st.pop()
    } else {
        None
    }
}

/// A fixed operand stack (no allocation in this crate).
struct Stack {
    v: [(f64, u32); MAX_STACK],
    n: usize,
}

impl Stack {
    fn pop(&mut self) -> Option<(f64, u32)> {
        self.n = self.n.checked_sub(1)?;
        Some(self.v[self.n])
    }
    fn push(&mut self, x: (f64, u32)) -> Option<()> {
        *self.v.get_mut(self.n)? = x;
        self.n += 1;
        Some(())
    }
}

/// One march in f64: (t, material, evaluations) of the hit, or None.
pub fn march(
    sdf: &Sdf,
    o: P,
    d: P,
    tmin: f64,
    tmax: f64,
    p: &MarchParams,
) -> Option<(f64, u32, u32)> {
    let dl = len(d);
    if !(dl > 0.0 && dl.is_finite()) {
        return None;
    }
    let mut t = tmin;
    let mut misses = 0u32;
    let mut evals = 0u32;
    while t < tmax {
        let q: P = core::array::from_fn(|i| o[i] + d[i] * t);
        let (v, m) = eval(sdf, q)?;
        evals += 1;
        if v < p.hit_eps as f64 {
            return Some((t, m, evals));
        }
        if v.is_nan() {
            return None;
        }
        misses += 1;
        if misses >= p.max_steps {
            return (p.exhaust == Exhaust::Hit).then_some((t, m, evals));
        }
        t += v / dl;
    }
    None
}

/// The exact unit gradient of the program at p by central differences with step h in f64
/// (for judging the f32 normals).
pub fn gradient(sdf: &Sdf, p: P, h: f64) -> P {
    let e = |q: P| eval(sdf, q).map(|x| x.0).unwrap_or(f64::NAN);
    let g: P = core::array::from_fn(|i| {
        let (mut a, mut b) = (p, p);
        a[i] += h;
        b[i] -= h;
        e(a) - e(b)
    });
    let l = len(g);
    g.map(|x| x / l)
}
