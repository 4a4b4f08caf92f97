//! The local-space sphere and truncated-cone kernels (`shape_quadric`) against their f64 twins
//! (`reference::shape_quadric`), on random and adversarial rays, with derived error bounds.
//!
//! Bounds: running error analysis (Higham, Accuracy and Stability of Numerical Algorithms,
//! §3.3). Every kernel operation is replayed here in f64 by `E`, which carries the value v of the
//! exact formula and a rigorous bound e on |kernel f32 value − v|, propagated op by op for the
//! kernels' exact unfused operation order (u = 2^-24, the inputs are f32 and exact):
//!   x ± y: e_x + e_y + u(|v| + e_x + e_y)
//!   x · y: p = |x| e_y + |y| e_x + e_x e_y, then p + u(|v| + p)     (+ 2^-149 for underflow)
//!   x / y: p = (e_x + |v| e_y) / (|y| − e_y) (∞ if e_y >= |y|), then p + u(|v| + p)
//!   sqrt(max(x, 0)): p = min(sqrt(e_x), e_x / sqrt(x)) (|√a − √b| <= √|a − b| and
//!     <= |a − b| / √b; max(·, 0) is 1-Lipschitz), then p + u(√x + p).
//! v is itself computed in f64; its own error and the f64 twin's are the same analysis with
//! u = 2^-53, i.e. 2^-29 of e (first order), so every comparison widens e by REF = 1 + 2^-20.
//!
//! Judging a ray: each place the ray may meet the shape (a side root, a cap) is a candidate with
//! its decisions (discriminant >= 0, 0 <= z <= 1, x² + y² <= r², tmin < t < tmax). A decision is
//! certain when the reference quantity is farther from its threshold than the kernel's bound,
//! else it is in the band. A candidate is *sure* (all decisions certainly pass), *maybe* (none
//! certainly fails, one is in the band) or absent. Then, asserted for every ray:
//! - a kernel hit matches a candidate: same part and |t − t_c| <= e_c (even in the band: a
//!   reported t is always right), and no sure candidate is certainly nearer;
//! - a kernel miss means there is no sure candidate.
//!
//! So a ray without maybe candidates must agree exactly with the twin. Rays with a maybe
//! candidate are the band: their hit/miss disagreements with the twin are counted, printed and
//! asserted to be a small share.

use luch_kernels::lanes::{RayLanes, V3};
use luch_kernels::reference::shape_quadric as rf;
use luch_kernels::shape_quadric::{
    cone_hit, cone_normal, sphere_hit, sphere_normal, PART_BOTTOM, PART_SIDE, PART_TOP,
};
use luch_kernels::simd::{lane, lane_true, lane_u, mask_from_bools, Vf, Vu, LANES};

mod common;
use common::SplitMix;

const U: f64 = 1.0 / 16_777_216.0;
const REF: f64 = 1.0 + 1.0 / 1_048_576.0;
const TINY: f64 = 1.401_298_464_324_817e-45; // 2^-149, the f32 underflow quantum

fn len(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}
fn f32v(v: [f64; 3]) -> [f32; 3] {
    v.map(|x| x as f32)
}
fn f64v(v: [f32; 3]) -> [f64; 3] {
    v.map(|x| x as f64)
}

// ------------------------------------------------------------------------- running error

/// A kernel quantity: exact-formula value v and a bound e on the kernel's error.
#[derive(Clone, Copy, Debug)]
struct E {
    v: f64,
    e: f64,
}

fn x(v: f32) -> E {
    E {
        v: v as f64,
        e: 0.0,
    }
}

impl E {
    fn new(v: f64, e: f64) -> E {
        E {
            v,
            e: if e.is_nan() { f64::INFINITY } else { e },
        }
    }
    fn round(v: f64, p: f64) -> E {
        E::new(v, p + U * (v.abs() + p))
    }
    fn add(self, o: E) -> E {
        E::round(self.v + o.v, self.e + o.e)
    }
    fn sub(self, o: E) -> E {
        E::round(self.v - o.v, self.e + o.e)
    }
    fn mul(self, o: E) -> E {
        // An exact zero factor gives an exact zero (for a finite other factor).
        if (self.v == 0.0 && self.e == 0.0 && o.e.is_finite())
            || (o.v == 0.0 && o.e == 0.0 && self.e.is_finite())
        {
            return E::new(0.0, 0.0);
        }
        let p = self.v.abs() * o.e + o.v.abs() * self.e + self.e * o.e;
        let r = E::round(self.v * o.v, p);
        E::new(r.v, r.e + TINY)
    }
    fn div(self, o: E) -> E {
        let v = self.v / o.v;
        let den = o.v.abs() - o.e;
        let p = if den > 0.0 {
            (self.e + v.abs() * o.e) / den
        } else {
            f64::INFINITY
        };
        let r = E::round(v, p);
        E::new(r.v, r.e + TINY)
    }
    fn sqrt0(self) -> E {
        let v = self.v.max(0.0).sqrt();
        let p = if v > 0.0 {
            self.e.sqrt().min(self.e / v)
        } else {
            self.e.sqrt()
        };
        E::round(v, p)
    }
    fn neg(self) -> E {
        E::new(-self.v, self.e)
    }
    fn abs(self) -> E {
        E::new(self.v.abs(), self.e)
    }
}

/// A decision: certainly true (Some(true)), certainly false, or in the band (None).
/// `lhs <= rhs` when `le`, else `lhs >= rhs`; strict and non-strict are the same to the band.
fn decide(lhs: E, rhs: E, le: bool) -> Option<bool> {
    let gap = if le { rhs.v - lhs.v } else { lhs.v - rhs.v };
    let margin = (lhs.e + rhs.e) * REF;
    if gap > margin {
        Some(true)
    } else if gap < -margin {
        Some(false)
    } else {
        None
    }
}

#[derive(Clone, Copy, Debug)]
struct Cand {
    t: E,
    part: u32,
    sure: bool,
}

/// A candidate from its t and its decisions (None: certainly fails somewhere).
fn cand(t: E, part: u32, tmin: f32, tmax: f32, decisions: &[Option<bool>]) -> Option<Cand> {
    let mut all = decisions.to_vec();
    all.push(decide(t, x(tmin), false));
    all.push(decide(t, x(tmax), true));
    if all.contains(&Some(false)) {
        return None;
    }
    Some(Cand {
        t,
        part,
        sure: all.iter().all(|d| *d == Some(true)),
    })
}

/// The two roots t = q/A and t = C/q of A t² + 2b t + C with reduced discriminant disc, as the
/// kernels compute them (q = −(b + sign(b) sqrt(disc))). When b's sign is in doubt the kernel
/// may swap which formula yields which root: both then get the larger bound.
fn roots(a: E, b: E, c: E, disc: E) -> (Option<E>, Option<E>) {
    let s = disc.sqrt0();
    let qm = b.abs().add(s);
    let q = if b.v >= 0.0 { qm.neg() } else { qm };
    let (t_qa, t_cq) = (q.div(a), c.div(q));
    let (t_qa, t_cq) = if b.v.abs() <= b.e * REF {
        let e = t_qa.e.max(t_cq.e);
        (E::new(t_qa.v, e), E::new(t_cq.v, e))
    } else {
        (t_qa, t_cq)
    };
    // A divisor that is exactly 0 in the kernel too (error bound 0) gives ±inf or NaN there,
    // which the kernel rejects and the twin does not produce: no candidate.
    let exact_zero = |y: E| y.v == 0.0 && y.e == 0.0;
    (
        (!exact_zero(a)).then_some(t_qa),
        (!exact_zero(q)).then_some(t_cq),
    )
}

fn dot3(p: [E; 3], q: [E; 3]) -> E {
    p[0].mul(q[0]).add(p[1].mul(q[1])).add(p[2].mul(q[2]))
}

/// Candidates of one ray against the unit sphere, replaying `quadric::sphere_packet` (centre 0,
/// radius 1): a = d·d, b = o·d, k = b/a, l = o − k d, Δ = 1 − l·l, c = o·o − 1,
/// s = sqrt(max(aΔ, 0)). One refinement over plain propagation: the error of k moves l along
/// d, and l ⟂ d, so it changes |l|² only by (e_k |d|)² (second order): l is replayed with the
/// computed k taken as exact and e_k² a is added to l·l's bound.
fn sphere_cands(r: &Ray) -> (Vec<Cand>, E) {
    let o = r.o.map(x);
    let d = r.d.map(x);
    let a = dot3(d, d);
    let b = dot3(o, d);
    let k = b.div(a);
    let kx = E::new(k.v, 0.0);
    let l: [E; 3] = core::array::from_fn(|i| o[i].sub(d[i].mul(kx)));
    let ll = dot3(l, l);
    let ll = E::new(ll.v, ll.e + k.e * k.e * a.v * REF);
    let disc = x(1.0).sub(ll);
    let c = dot3(o, o).sub(x(1.0));
    let ad = a.mul(disc);
    let real = decide(disc, x(0.0), false);
    let (t1, t2) = roots(a, b, c, ad);
    let mut out = Vec::new();
    if real != Some(false) {
        for t in [t1, t2].into_iter().flatten() {
            out.extend(cand(t, PART_SIDE, r.tmin, r.tmax, &[real]));
        }
    }
    (out, disc)
}

fn and3(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(false), _) | (_, Some(false)) => Some(false),
        (Some(true), Some(true)) => Some(true),
        _ => None,
    }
}
fn or3(a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match (a, b) {
        (Some(true), _) | (_, Some(true)) => Some(true),
        (Some(false), Some(false)) => Some(false),
        _ => None,
    }
}
/// `if c { a } else { b }` in three-valued logic.
fn ite3(c: Option<bool>, a: Option<bool>, b: Option<bool>) -> Option<bool> {
    match c {
        Some(true) => a,
        Some(false) => b,
        None if a == b => a,
        None => None,
    }
}

/// Candidates of one ray against the cone, replaying `shape_quadric::cone_hit` operation by
/// operation (k = r1 − r0 rounded, ρ = r0 + k o_z, …, the cross-product discriminant) and its
/// decisions: a side root is kept when its t lies between the cap planes' t, a cap point when
/// its t lies where Q(t) <= 0 (from the roots and the signs of A and b).
/// A root whose bound is infinite (A within its error of 0: ray nearly parallel to a surface
/// line) is still known to be large: |t̃| >= (|q| − e_q)/(|A| + e_A) (1 − u) =: L. Against
/// anything certainly smaller than L it acts as ±∞, and Q <= 0 then reduces to the linear rule
/// (both signs of A give the same answer: the far root is on the side that keeps
/// {Q <= 0} continuous through A = 0).
fn cone_cands(r: &Ray, r0: f32, r1: f32, caps: u32) -> (Vec<Cand>, E) {
    let (o, d) = (r.o.map(x), r.d.map(x));
    let k = x(r1).sub(x(r0));
    let rho = x(r0).add(k.mul(o[2]));
    let kdz = k.mul(d[2]);
    let a = d[0].mul(d[0]).add(d[1].mul(d[1])).sub(kdz.mul(kdz));
    let b = o[0].mul(d[0]).add(o[1].mul(d[1])).sub(rho.mul(kdz));
    let c = o[0].mul(o[0]).add(o[1].mul(o[1])).sub(rho.mul(rho));
    let c1 = kdz.mul(o[0]).sub(rho.mul(d[0]));
    let c2 = kdz.mul(o[1]).sub(rho.mul(d[1]));
    let c3 = o[0].mul(d[1]).sub(o[1].mul(d[0]));
    let disc = c1.mul(c1).add(c2.mul(c2)).sub(c3.mul(c3));
    let real = decide(disc, x(0.0), false);
    let (t_qa, t_cq) = roots(a, b, c, disc);
    let zero = x(0.0);
    let exact_zero = |y: E| y.v == 0.0 && y.e == 0.0;
    // |t̃_qa| lower bound (see above); 0 when unknown.
    let big = match t_qa {
        Some(_) => {
            let s = disc.sqrt0();
            let qm = b.abs().add(s);
            ((qm.v - qm.e) / (a.v.abs() + a.e) * (1.0 - U)).max(0.0)
        }
        None => 0.0,
    };
    let huge = |t: &E| !t.e.is_finite();
    // Certainly smaller in magnitude than the big root.
    let below_big = |t: E| t.v.abs() + t.e * REF < big;

    let tp: [E; 2] = [zero.sub(o[2]).div(d[2]), x(1.0).sub(o[2]).div(d[2])];
    let flat = r.d[2] == 0.0;
    let up = r.d[2] > 0.0;
    let (slab_lo, slab_hi) = if up { (tp[0], tp[1]) } else { (tp[1], tp[0]) };
    let in_slab = |t: E| -> Option<bool> {
        if flat {
            return Some((0.0..=1.0).contains(&r.o[2]));
        }
        if huge(&t) {
            return if below_big(slab_lo) && below_big(slab_hi) {
                Some(false)
            } else {
                None
            };
        }
        and3(decide(t, slab_lo, false), decide(t, slab_hi, true))
    };
    let mut out = Vec::new();
    if real != Some(false) {
        for t in [t_qa, t_cq].into_iter().flatten() {
            out.extend(cand(t, PART_SIDE, r.tmin, r.tmax, &[real, in_slab(t)]));
        }
    }
    // Q(t) <= 0 as the kernel decides it.
    let lin_rule = |t: E| -> Option<bool> {
        if exact_zero(b) {
            return decide(c, zero, true);
        }
        let tl = t_cq?;
        ite3(
            decide(b, zero, false),
            decide(t, tl, true),
            decide(t, tl, false),
        )
    };
    let in_cone = |t: E| -> Option<bool> {
        let Some(tq) = t_qa else {
            return lin_rule(t); // A = 0 exactly
        };
        let tl = t_cq?;
        if huge(&tq) {
            return if below_big(t) && real == Some(true) {
                lin_rule(t)
            } else {
                None
            };
        }
        let (lo, hi) = if tq.v <= tl.v { (tq, tl) } else { (tl, tq) };
        let between = and3(decide(t, lo, false), decide(t, hi, true));
        let outside = or3(decide(t, lo, true), decide(t, hi, false));
        let apos = decide(a, zero, false);
        ite3(real, ite3(apos, between, outside), apos.map(|p| !p))
    };
    for (bit, part) in [(1u32, PART_BOTTOM), (2, PART_TOP)] {
        if caps & bit == 0 || flat {
            continue;
        }
        let t = tp[(bit - 1) as usize];
        out.extend(cand(t, part, r.tmin, r.tmax, &[in_cone(t)]));
    }
    (out, disc)
}

// ------------------------------------------------------------------------- judging

#[derive(Clone, Copy, Debug)]
struct Ray {
    o: [f32; 3],
    d: [f32; 3],
    tmin: f32,
    tmax: f32,
}

#[derive(Default, Debug)]
struct Stats {
    rays: usize,
    twin_hits: usize,
    band: usize,
    band_disagree: usize,
    unbounded: usize,
    max_rel: f64,
    max_ratio: f64,
    /// Max relative error over hits with |o| >= 100 outside the band.
    far_max_rel: f64,
    far_hits: usize,
}

impl Stats {
    fn add(&mut self, o: &Stats) {
        self.rays += o.rays;
        self.twin_hits += o.twin_hits;
        self.band += o.band;
        self.band_disagree += o.band_disagree;
        self.unbounded += o.unbounded;
        self.max_rel = self.max_rel.max(o.max_rel);
        self.max_ratio = self.max_ratio.max(o.max_ratio);
        self.far_max_rel = self.far_max_rel.max(o.far_max_rel);
        self.far_hits += o.far_hits;
    }
    fn print(&self, name: &str) {
        println!(
            "{name:28} | {:>7} rays | {:>6} twin hits | band {:>5}, disagree {:>4} | unbounded \
             {:>3} | max rel t err {:.2e} | max err/bound {:.3} | far: {} hits, max rel {:.2e}",
            self.rays,
            self.twin_hits,
            self.band,
            self.band_disagree,
            self.unbounded,
            self.max_rel,
            self.max_ratio,
            self.far_hits,
            self.far_max_rel
        );
    }
}

/// Judges one ray (see the module note); panics on a hard failure.
fn judge(
    r: &Ray,
    cands: &[Cand],
    kernel: Option<(f32, u32)>,
    twin: Option<(f64, u32)>,
    st: &mut Stats,
    what: &str,
) {
    let ctx = || format!("{what}: {r:?} kernel {kernel:?} twin {twin:?} cands {cands:?}");
    let matches = |t: f64, p: u32| -> Option<Cand> {
        cands
            .iter()
            .filter(|c| c.part == p && (t - c.t.v).abs() <= c.t.e * REF)
            .min_by(|a, b| a.t.e.total_cmp(&b.t.e))
            .copied()
    };
    let nearer_sure = |t: f64| cands.iter().any(|s| s.sure && s.t.v + s.t.e * REF < t);
    st.rays += 1;
    st.twin_hits += twin.is_some() as usize;
    let band = cands.iter().any(|c| !c.sure);
    st.band += band as usize;
    // The twin itself must be consistent with the candidates.
    match twin {
        Some((t, p)) => {
            assert!(matches(t, p).is_some(), "twin t not a candidate: {}", ctx());
            assert!(!nearer_sure(t), "twin skipped a sure hit: {}", ctx());
        }
        None => assert!(!cands.iter().any(|c| c.sure), "twin missed: {}", ctx()),
    }
    match kernel {
        Some((tk, pk)) => {
            let tk = tk as f64;
            assert!(!tk.is_nan(), "NaN t: {}", ctx());
            assert!(
                tk > r.tmin as f64 && tk < r.tmax as f64,
                "t outside: {}",
                ctx()
            );
            let c = matches(tk, pk).unwrap_or_else(|| panic!("kernel t wrong: {}", ctx()));
            assert!(!nearer_sure(tk), "kernel skipped a sure hit: {}", ctx());
            if !c.t.e.is_finite() {
                st.unbounded += 1;
            }
            if let Some((tt, pt)) = twin {
                if pt == pk && (tt - c.t.v).abs() <= c.t.e * REF && c.t.e.is_finite() {
                    let err = (tk - tt).abs();
                    let rel = err / tt.abs().max(f64::MIN_POSITIVE);
                    st.max_rel = st.max_rel.max(rel);
                    if c.t.e > 0.0 {
                        st.max_ratio = st.max_ratio.max(err / (c.t.e * REF));
                    }
                    if !band && len(f64v(r.o)) >= 100.0 {
                        st.far_hits += 1;
                        st.far_max_rel = st.far_max_rel.max(rel);
                    }
                }
            }
        }
        None => assert!(!cands.iter().any(|c| c.sure), "kernel missed: {}", ctx()),
    }
    if band && kernel.is_some() != twin.is_some() {
        st.band_disagree += 1;
    }
}

fn lanes_of(rs: &[Ray]) -> RayLanes {
    let c = |f: &dyn Fn(&Ray) -> f32| Vf::new(core::array::from_fn(|i| f(&rs[i])));
    RayLanes {
        o: V3::new(c(&|r| r.o[0]), c(&|r| r.o[1]), c(&|r| r.o[2])),
        d: V3::new(c(&|r| r.d[0]), c(&|r| r.d[1]), c(&|r| r.d[2])),
        tmin: c(&|r| r.tmin),
        tmax: c(&|r| r.tmax),
    }
}

#[derive(Clone, Copy, Debug)]
enum Shape {
    Sphere,
    Cone(f32, f32, u32),
}

/// Runs `rays` through the kernel LANES at a time (padding with copies), with a random active
/// mask on a second call whose inactive lanes must report nothing and whose active lanes must
/// equal the full call bit for bit. Returns the kernel's (t, part) per ray.
fn run_kernel(shape: Shape, rays: &[Ray], g: &mut SplitMix) -> Vec<Option<(f32, u32)>> {
    let mut out = Vec::with_capacity(rays.len());
    for chunk in rays.chunks(LANES) {
        let mut rs = [chunk[0]; LANES];
        rs[..chunk.len()].copy_from_slice(chunk);
        let rl = lanes_of(&rs);
        let call = |m| match shape {
            Shape::Sphere => sphere_hit(&rl, m),
            Shape::Cone(r0, r1, caps) => cone_hit(&rl, r0, r1, caps, m),
        };
        let full = call(mask_from_bools([true; LANES]));
        let some: [bool; LANES] = core::array::from_fn(|_| g.chance(0.5));
        let part = call(mask_from_bools(some));
        for (i, &on) in some.iter().enumerate() {
            if on {
                assert_eq!(lane_true(part.mask, i), lane_true(full.mask, i));
                assert_eq!(lane(part.t, i).to_bits(), lane(full.t, i).to_bits());
            } else {
                assert!(!lane_true(part.mask, i), "inactive lane reported a hit");
            }
            if !lane_true(full.mask, i) {
                assert_eq!(lane(full.t, i), f32::INFINITY);
            }
        }
        for i in 0..chunk.len() {
            out.push(lane_true(full.mask, i).then(|| (lane(full.t, i), lane_u(full.part, i))));
        }
    }
    out
}

fn twin(shape: Shape, r: &Ray) -> Option<(f64, u32)> {
    let (o, d) = (f64v(r.o), f64v(r.d));
    match shape {
        Shape::Sphere => rf::sphere_hit_ref(o, d, r.tmin as f64, r.tmax as f64),
        Shape::Cone(r0, r1, caps) => rf::cone_hit_ref(
            o,
            d,
            r.tmin as f64,
            r.tmax as f64,
            r0 as f64,
            r1 as f64,
            caps,
        ),
    }
}

fn cands(shape: Shape, r: &Ray) -> Vec<Cand> {
    match shape {
        Shape::Sphere => sphere_cands(r).0,
        Shape::Cone(r0, r1, caps) => cone_cands(r, r0, r1, caps).0,
    }
}

/// Judges every ray; returns the kernel's answers for case-specific assertions.
fn check(
    shape: Shape,
    rays: &[Ray],
    g: &mut SplitMix,
    st: &mut Stats,
    what: &str,
) -> Vec<Option<(f32, u32)>> {
    let k = run_kernel(shape, rays, g);
    for (r, kh) in rays.iter().zip(&k) {
        judge(r, &cands(shape, r), *kh, twin(shape, r), st, what);
    }
    k
}

/// A ray from o toward `target` with |d| = 10^U(-3, 3) (t scales by 1/|d|).
fn aimed(g: &mut SplitMix, o: [f64; 3], target: [f64; 3]) -> Ray {
    let dir = [target[0] - o[0], target[1] - o[1], target[2] - o[2]];
    let s = g.log(-3.0, 3.0) / len(dir);
    Ray {
        o: f32v(o),
        d: f32v(dir.map(|x| x * s)),
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}

fn random_dir_ray(g: &mut SplitMix, o: [f64; 3]) -> Ray {
    let s = g.log(-3.0, 3.0);
    Ray {
        o: f32v(o),
        d: f32v(g.unit().map(|x| x * s)),
        tmin: 0.0,
        tmax: f32::INFINITY,
    }
}

/// Sometimes a finite window (tmin, tmax) around the interesting range.
fn window(g: &mut SplitMix, mut r: Ray) -> Ray {
    if g.chance(0.15) {
        let scale = len(f64v(r.o)).max(1.0) / len(f64v(r.d));
        r.tmin = (g.range(0.0, 1.5) * scale) as f32;
        r.tmax = r.tmin + (g.log(-2.0, 0.5) * scale) as f32;
    }
    r
}

// ------------------------------------------------------------------------- sphere

#[test]
fn sphere_matches_twin_on_random_rays() {
    let mut g = SplitMix(0x5a4e_0001);
    let mut st = Stats::default();
    let mut rays = Vec::new();
    while rays.len() < 120_000 {
        let r = match g.below(5) {
            // Outside, near: aimed into a ball a little larger than the sphere.
            0 => {
                let o = g.unit().map(|x| x * g.range(1.05, 4.0));
                {
                    let t = g.ball(1.2);
                    aimed(&mut g, o, t)
                }
            }
            // Far away: |o| = 1e2 … 1e6.
            1 => {
                let o = g.unit().map(|x| x * g.log(2.0, 6.0));
                {
                    let t = g.ball(1.2);
                    aimed(&mut g, o, t)
                }
            }
            // Inside.
            2 => {
                let o = g.ball(0.999);
                random_dir_ray(&mut g, o)
            }
            // Near the surface, either side.
            3 => {
                let e = g.log(-7.0, -2.0) * if g.chance(0.5) { 1.0 } else { -1.0 };
                let o = g.unit().map(|x| x * (1.0 + e));
                random_dir_ray(&mut g, o)
            }
            // Random, anywhere in a box.
            _ => {
                let o: [f64; 3] = core::array::from_fn(|_| g.range(-3.0, 3.0));
                random_dir_ray(&mut g, o)
            }
        };
        rays.push(window(&mut g, r));
    }
    check(Shape::Sphere, &rays, &mut g, &mut st, "sphere random");
    st.print("sphere random");
    assert!(
        st.twin_hits > rays.len() / 3,
        "too few hits to test anything"
    );
    // Band: decisions within a few ulps of a boundary; rare for random rays.
    assert!(st.band_disagree * 1000 <= rays.len(), "band disagreements");
    assert_eq!(st.unbounded, 0);
    // The far-origin claim: |o| up to 1e6, relative t error <= 1e-5 outside the band (derived:
    // t = c/q with c = o·o − 1 good to γ(4) relative, q = |b| + s >= |o||d|(1 − 1/|o|), and s
    // off by at most |d| min(sqrt(e_Δ), e_Δ/sqrt(Δ)) with e_Δ <~ 6u|o| + 4u, so the relative
    // error is <~ γ(8) + sqrt(6u/|o|): 2.5e-5 at |o| = 100 in the worst, tangent, case, which
    // is in the band; the measured maximum must stay below 1e-5).
    assert!(st.far_hits > 10_000);
    assert!(st.far_max_rel <= 1e-5, "far rel error {:e}", st.far_max_rel);
}

#[test]
fn sphere_hard_cases() {
    let mut g = SplitMix(0x5a4e_0002);
    let n = 20_000;

    // Origin inside: every ray hits, at the far (positive) root.
    let mut st = Stats::default();
    let rays: Vec<Ray> = (0..n)
        .map(|_| {
            let o = g.ball(0.999);
            random_dir_ray(&mut g, o)
        })
        .collect();
    let k = check(Shape::Sphere, &rays, &mut g, &mut st, "inside");
    for (r, kh) in rays.iter().zip(&k) {
        // The judge has checked t against its bound; t > 0 > t0 makes it the far root.
        assert!(kh.is_some(), "a ray from inside must hit");
        let (t0, _) = rf::sphere_roots_ref(f64v(r.o), f64v(r.d)).unwrap();
        assert!(t0 < 0.0);
    }
    st.print("sphere inside");
    assert_eq!(st.band, 0);

    // Tangent rays: distance from the centre to the line 1 ± 10^-7 … 10^-1, from near and far.
    let mut st = Stats::default();
    let rays: Vec<Ray> = (0..n)
        .map(|_| {
            let dir = g.unit();
            let mut p = g.unit();
            let pd = p[0] * dir[0] + p[1] * dir[1] + p[2] * dir[2];
            p = core::array::from_fn(|i| p[i] - pd * dir[i]);
            let h = 1.0 + g.log(-7.0, -1.0) * if g.chance(0.5) { 1.0 } else { -1.0 };
            let p = p.map(|x| x * h / len(p));
            let back = g.log(-1.0, 2.0);
            let o: [f64; 3] = core::array::from_fn(|i| p[i] - back * dir[i]);
            aimed(&mut g, o, p)
        })
        .collect();
    check(Shape::Sphere, &rays, &mut g, &mut st, "tangent");
    st.print("sphere tangent");
    // By construction many of these rays are within their error of tangency (the band covers
    // |l| − 1 up to ~3u|o|); there either answer is right. Outside it none may disagree.
    assert!(st.band_disagree * 10 <= n);

    // Origin exactly on the sphere (the six axis points are the only f32 points with
    // |p| = 1 exactly, since a sum of three squares equal to 4^m has all terms even), tmin = 0:
    // the t = 0 root must never be reported; inward rays hit the far root −2 o·d/|d|², outward
    // and tangent rays miss.
    let mut st = Stats::default();
    let mut rays = Vec::new();
    for _ in 0..n {
        let axis = g.below(3);
        let sign = if g.chance(0.5) { 1.0f32 } else { -1.0 };
        let mut o = [0.0f32; 3];
        o[axis] = sign;
        let mut d = f32v(g.unit().map(|x| x * g.log(-3.0, 3.0)));
        if g.chance(0.1) {
            d[axis] = 0.0; // tangent
        }
        rays.push(Ray {
            o,
            d,
            tmin: 0.0,
            tmax: f32::INFINITY,
        });
    }
    let k = check(Shape::Sphere, &rays, &mut g, &mut st, "on sphere");
    for (r, kh) in rays.iter().zip(&k) {
        let od = (0..3).map(|i| r.o[i] as f64 * r.d[i] as f64).sum::<f64>();
        match kh {
            // t > 0 = tmin and t against its bound were checked by the judge; the t = 0 root
            // (c = 0 exactly) is never reported, so an outward ray cannot hit.
            Some((t, _)) => assert!(od < 0.0, "outward ray from the surface hit: {r:?} t {t}"),
            // An inward ray may miss only when it grazes (within its error of tangency).
            None => assert!(
                od >= 0.0 || cands(Shape::Sphere, r).iter().any(|c| !c.sure),
                "inward ray from the surface missed: {r:?}"
            ),
        }
    }
    st.print("sphere origin on surface");

    // Origins rounded onto the sphere (|o| = 1 within an ulp): the near root is within its
    // error of tmin = 0 (band); the answer must still be one of the roots.
    let mut st = Stats::default();
    let rays: Vec<Ray> = (0..n)
        .map(|_| {
            let o = g.unit();
            random_dir_ray(&mut g, o)
        })
        .collect();
    check(Shape::Sphere, &rays, &mut g, &mut st, "rounded onto sphere");
    st.print("sphere origin rounded onto");
}

#[test]
fn sphere_bad_inputs_miss_without_nan() {
    let mut g = SplitMix(0x5a4e_0003);
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let bad = [
        ([nan, 0.0, -5.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, -5.0], [0.0, nan, 1.0]),
        ([-inf, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([0.0, 0.0, -5.0], [0.0, 0.0, inf]),
        ([0.0, inf, 0.0], [0.0, -1.0, 0.0]),
        ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([3.0, 0.0, 0.0], [0.0, 0.0, 0.0]),
        ([0.0, 0.0, -5.0], [1e-30, 0.0, 1e-30]),
    ];
    let rays: Vec<Ray> = bad
        .iter()
        .map(|&(o, d)| Ray {
            o,
            d,
            tmin: -1.0,
            tmax: inf,
        })
        .collect();
    for kh in run_kernel(Shape::Sphere, &rays, &mut g) {
        assert!(kh.is_none(), "{kh:?}");
    }
    // NaN window: no hit.
    let r = Ray {
        o: [0.0, 0.0, -5.0],
        d: [0.0, 0.0, 1.0],
        tmin: nan,
        tmax: inf,
    };
    assert!(run_kernel(Shape::Sphere, &[r], &mut g)[0].is_none());
}

// ------------------------------------------------------------------------- cone

/// The shapes the cone tests cover: cylinder, cone (apex top), inverted cone (apex bottom),
/// frusta, a needle, and random radii.
fn random_cone(g: &mut SplitMix) -> (f32, f32, u32) {
    let caps = g.below(4) as u32;
    let (r0, r1) = match g.below(8) {
        0 => (1.0, 1.0),
        1 => (1.0, 0.0),
        2 => (0.0, 1.0),
        3 => (0.5, 2.0),
        4 => (2.0, 0.25),
        5 => (1e-3, 1e-3),
        6 => (g.log(-2.0, 1.0) as f32, g.log(-2.0, 1.0) as f32),
        _ => {
            let r = g.log(-2.0, 1.0) as f32;
            (r, r)
        }
    };
    (r0, r1, caps)
}

/// A random point inside the cone's solid, or near it.
fn cone_target(g: &mut SplitMix, r0: f32, r1: f32, grow: f64) -> [f64; 3] {
    let z = g.range(-0.1 * grow, 1.0 + 0.1 * grow);
    let rz = (r0 as f64 + (r1 as f64 - r0 as f64) * z.clamp(0.0, 1.0)).max(1e-3);
    let a = g.range(0.0, std::f64::consts::TAU);
    let rho = rz * g.f().sqrt() * (1.0 + 0.2 * grow);
    [rho * a.cos(), rho * a.sin(), z]
}

#[test]
fn cone_matches_twin_on_random_rays() {
    let mut g = SplitMix(0xc0_4e01);
    let names = [
        "near outside",
        "far 1e2..1e6",
        "inside",
        "box",
        "axis/slant dir",
    ];
    let mut sts: [Stats; 5] = Default::default();
    let mut total = 0;
    let mut normals = NormalStats::default();
    for _ in 0..250 {
        let (r0, r1, caps) = random_cone(&mut g);
        let rmax = r0.max(r1) as f64;
        let rays: Vec<(usize, Ray)> = (0..480)
            .map(|_| {
                let cat = g.below(5);
                let r = match cat {
                    0 => {
                        let dir = g.unit();
                        let o = core::array::from_fn(|i| {
                            dir[i] * g.range(1.2, 4.0) * rmax.max(1.0) + [0.0, 0.0, 0.5][i]
                        });
                        {
                            let t = cone_target(&mut g, r0, r1, 1.0);
                            aimed(&mut g, o, t)
                        }
                    }
                    1 => {
                        let o = g.unit().map(|x| x * g.log(2.0, 6.0));
                        {
                            let t = cone_target(&mut g, r0, r1, 1.0);
                            aimed(&mut g, o, t)
                        }
                    }
                    2 => {
                        let o = cone_target(&mut g, r0, r1, 0.0);
                        random_dir_ray(&mut g, o)
                    }
                    3 => {
                        let o: [f64; 3] = core::array::from_fn(|i| {
                            g.range(-1.5, 1.5) * if i == 2 { 1.0 } else { rmax }
                        });
                        random_dir_ray(&mut g, [o[0], o[1], o[2] + 0.5])
                    }
                    // Axis-parallel directions (the cylinder's A = 0) and slant-parallel ones.
                    _ => {
                        let o = g.unit().map(|x| x * g.range(1.0, 3.0) * rmax.max(1.0));
                        let mut r = {
                            let t = cone_target(&mut g, r0, r1, 1.0);
                            aimed(&mut g, o, t)
                        };
                        if g.chance(0.5) {
                            r.d[0] = 0.0;
                            r.d[1] = 0.0;
                        } else {
                            let k = r1 - r0;
                            r.d = [k * 0.6, k * 0.8, if g.chance(0.5) { 1.0 } else { -1.0 }];
                        }
                        r
                    }
                };
                (cat, window(&mut g, r))
            })
            .collect();
        total += rays.len();
        let shape = Shape::Cone(r0, r1, caps);
        let (cats, rays): (Vec<usize>, Vec<Ray>) = rays.into_iter().unzip();
        let kr = run_kernel(shape, &rays, &mut g);
        for ((r, kh), &cat) in rays.iter().zip(&kr).zip(&cats) {
            judge(
                r,
                &cands(shape, r),
                *kh,
                twin(shape, r),
                &mut sts[cat],
                names[cat],
            );
        }
        let k = kr;
        for (r, kh) in rays.iter().zip(&k) {
            if let (Some((_, pk)), Some((tt, pt))) = (kh, twin(shape, r)) {
                if *pk == pt {
                    let p = core::array::from_fn(|i| r.o[i] as f64 + tt * r.d[i] as f64);
                    normals.check(Shape::Cone(r0, r1, caps), f32v(p), pt);
                }
            }
        }
    }
    let mut st = Stats::default();
    for (s, name) in sts.iter().zip(names) {
        s.print(&format!("cone random, {name}"));
        st.add(s);
    }
    st.print("cone random, all");
    normals.print("cone normals");
    assert!(total >= 100_000);
    assert!(st.twin_hits > total / 4);
    assert!(st.band_disagree * 500 <= total, "band disagreements");
    assert!(st.unbounded * 1000 <= total);
    assert!(st.far_hits > 5_000);
    assert!(st.far_max_rel <= 1e-4, "far rel error {:e}", st.far_max_rel);
    assert!(normals.n > 50_000);
}

#[test]
fn cone_hard_cases() {
    let mut g = SplitMix(0xc0_4e02);
    let n = 10_000;

    // Rays along the axis, inside the smaller radius: the caps only, never the side; with the
    // caps off, a miss (no NaN: A = b = Δ = 0 for the cylinder).
    for &(r0, r1) in &[(1.0f32, 1.0f32), (1.0, 0.5), (0.25, 2.0), (3.0, 3.0)] {
        for caps in 0..4u32 {
            let mut st = Stats::default();
            let rays: Vec<Ray> = (0..n / 4)
                .map(|_| {
                    let rho = r0.min(r1) as f64 * 0.999 * g.f().sqrt();
                    let a = g.range(0.0, std::f64::consts::TAU);
                    let up = g.chance(0.5);
                    let z = if up {
                        g.range(-5.0, -0.01)
                    } else {
                        g.range(1.01, 6.0)
                    };
                    let s = g.log(-3.0, 3.0) as f32;
                    Ray {
                        o: f32v([rho * a.cos(), rho * a.sin(), z]),
                        d: [0.0, 0.0, if up { s } else { -s }],
                        tmin: 0.0,
                        tmax: f32::INFINITY,
                    }
                })
                .collect();
            let shape = Shape::Cone(r0, r1, caps);
            let k = check(shape, &rays, &mut g, &mut st, "axis");
            for (r, kh) in rays.iter().zip(&k) {
                let up = r.d[2] > 0.0;
                let first = if up { (PART_BOTTOM, 1) } else { (PART_TOP, 2) };
                let second = if up { (PART_TOP, 2) } else { (PART_BOTTOM, 1) };
                let want = [first, second].into_iter().find(|(_, bit)| caps & bit != 0);
                match (kh, want) {
                    (None, None) => {}
                    (Some((t, p)), Some((wp, _))) => {
                        assert_eq!(*p, wp, "{r:?} caps {caps}");
                        let zc = if wp == PART_BOTTOM { 0.0 } else { 1.0 };
                        let tw = (zc - r.o[2] as f64) / r.d[2] as f64;
                        assert!((*t as f64 - tw).abs() <= 2.0 * U * tw, "{t} vs {tw}");
                    }
                    _ => panic!("axis ray {r:?} caps {caps}: {kh:?}, want {want:?}"),
                }
            }
            if st.band != 0 {
                let r = rays
                    .iter()
                    .find(|r| cands(shape, r).iter().any(|c| !c.sure));
                panic!(
                    "axis band {} {:?} {:?}",
                    st.band,
                    r,
                    r.map(|r| cands(shape, r))
                );
            }
        }
    }

    // Apex hits: a cone (apex at z = 1) and an inverted one (apex at z = 0), rays aimed at the
    // apex from everywhere (the line through an apex is a double root: Δ = 0, band).
    for &(r0, r1) in &[(1.0f32, 0.0f32), (0.0, 1.0), (0.3, 0.0)] {
        let apex = if r1 == 0.0 { 1.0 } else { 0.0 };
        let mut st = Stats::default();
        let rays: Vec<Ray> = (0..n)
            .map(|_| {
                let o = g.unit().map(|x| x * g.log(-1.0, 1.0));
                aimed(&mut g, [o[0], o[1], o[2] + apex], [0.0, 0.0, apex])
            })
            .collect();
        let k = check(Shape::Cone(r0, r1, 3), &rays, &mut g, &mut st, "apex");
        let apex_hits = k.iter().filter(|h| h.is_some()).count();
        st.print(&format!("cone apex ({r0}, {r1})"));
        assert!(apex_hits > n / 10);
    }

    // Hits exactly on a cap rim (the rim points on the axes are exact in f32): either part is
    // acceptable, t must be right, and the ray must not pass through (it is aimed into the
    // solid, so it crosses the surface at the rim).
    for &(r0, r1) in &[(1.0f32, 1.0f32), (1.0, 0.5), (0.5, 2.0)] {
        let mut st = Stats::default();
        let mut rays = Vec::new();
        let mut want = Vec::new();
        for _ in 0..n {
            let top = g.chance(0.5);
            let rr = if top { r1 } else { r0 } as f64;
            let mut p = [0.0; 3];
            p[g.below(2)] = if g.chance(0.5) { rr } else { -rr };
            p[2] = if top { 1.0 } else { 0.0 };
            let q = cone_target(&mut g, r0, r1, 0.0);
            // From outside, through the rim, into the solid toward q.
            let back = g.range(0.5, 3.0);
            let o: [f64; 3] = core::array::from_fn(|i| p[i] + back * (p[i] - q[i]));
            let r = aimed(&mut g, o, p);
            want.push(len(core::array::from_fn(|i| p[i] - r.o[i] as f64)) / len(f64v(r.d)));
            rays.push(r);
        }
        let k = check(Shape::Cone(r0, r1, 3), &rays, &mut g, &mut st, "rim");
        let mut misses = 0;
        for (kh, tw) in k.iter().zip(&want) {
            match kh {
                // t was checked against its derived bound by the judge (a grazing ray's rim
                // point moves far along it when f32 rounding shifts the line).
                Some((t, _)) => assert!(*t as f64 > 0.5 * tw && (*t as f64) < 2.0 * tw),
                None => misses += 1,
            }
        }
        st.print(&format!("cone rim ({r0}, {r1})"));
        assert_eq!(misses, 0, "rays through a rim passed through");
    }

    // Rays parallel to the slant: A = 0 exactly ((3, 4, 5) k-scaled directions: 9 + 16 = 25),
    // one linear root; no NaN.
    for &(r0, r1) in &[(1.0f32, 0.0f32), (0.0, 1.0), (2.0, 1.0), (0.5, 1.5)] {
        let k = r1 - r0;
        let mut st = Stats::default();
        let rays: Vec<Ray> = (0..n)
            .map(|_| {
                // s a power of two and k = ±1 keep d exact, so A = 0 exactly.
                let s = 2f32.powi(g.below(13) as i32 - 6);
                let sx = if g.chance(0.5) { 1.0 } else { -1.0 };
                let sz = if g.chance(0.5) { 1.0 } else { -1.0 };
                let d = [3.0 * k * sx * s, 4.0 * k * s, 5.0 * sz * s];
                let q = cone_target(&mut g, r0, r1, 1.0);
                let back = g.range(0.5, 3.0) / s as f64;
                let o: [f64; 3] = core::array::from_fn(|i| q[i] - back * d[i] as f64);
                Ray {
                    o: f32v(o),
                    d,
                    tmin: 0.0,
                    tmax: f32::INFINITY,
                }
            })
            .collect();
        check(Shape::Cone(r0, r1, 3), &rays, &mut g, &mut st, "slant");
        st.print(&format!("cone slant-parallel ({r0}, {r1})"));
        assert!(st.twin_hits > n / 4);
    }
}

#[test]
fn cone_bad_inputs_miss_without_nan() {
    let mut g = SplitMix(0xc0_4e03);
    let (inf, nan) = (f32::INFINITY, f32::NAN);
    let bad = [
        ([nan, 0.0, -5.0], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, -5.0], [0.0, nan, 1.0]),
        ([-inf, 0.0, 0.5], [1.0, 0.0, 0.0]),
        ([0.0, 0.0, -5.0], [0.0, 0.0, inf]),
        ([0.0, 0.0, -inf], [0.0, 0.0, 1.0]),
        ([0.5, 0.0, 0.5], [inf, 0.0, 0.0]),
        ([0.0, 0.0, 0.5], [0.0, 0.0, 0.0]),
        ([3.0, 0.0, 0.5], [0.0, 0.0, 0.0]),
    ];
    let rays: Vec<Ray> = bad
        .iter()
        .map(|&(o, d)| Ray {
            o,
            d,
            tmin: -1.0,
            tmax: inf,
        })
        .collect();
    for &(r0, r1) in &[(1.0f32, 1.0f32), (1.0, 0.0), (0.0, 1.0)] {
        for kh in run_kernel(Shape::Cone(r0, r1, 3), &rays, &mut g) {
            assert!(kh.is_none(), "{kh:?}");
        }
    }
}

// ------------------------------------------------------------------------- normals

#[derive(Default)]
struct NormalStats {
    n: usize,
    max_angle: f64,
    max_ratio: f64,
}

/// An implicit function F of a shape (F = 0 on the surface), evaluated in f64.
type Implicit = Box<dyn Fn([f64; 3]) -> f64>;

impl NormalStats {
    /// Kernel normal at the f32 point p vs the normalised central-difference gradient of F at
    /// the same point, in f64. F is quadratic, so central differences are exact but for f64
    /// rounding: |error| <= 8·2^-53 (|p|² + r(z)² + 1)/(2h) per component.
    /// Kernel bound (angle <= |Δn|/|n| for an error Δn of the unnormalised n):
    /// sphere: n = p exactly: 0. Caps: exact. Side: n = (x, y, −k r(z))/ρ with x·(1/ρ), y·(1/ρ)
    /// one rounding each and k = fl(r1 − r0) (u|k|), r(z) = fl(r0 + fl(k z)) (2u|k z| + u|r|),
    /// fl(k r), ·(1/ρ): angle <= 2u + (4u|k r(z)| + 2u k² |z|)/ρ (the common 1/ρ scale does
    /// not turn n). The twin's normal is checked too.
    fn check(&mut self, shape: Shape, p: [f32; 3], part: u32) {
        let pv = V3::splat(p);
        let (nk, nt, f): (V3, [f64; 3], Implicit) = match shape {
            Shape::Sphere => (
                sphere_normal(&pv),
                rf::sphere_normal_ref(f64v(p)),
                Box::new(|q: [f64; 3]| q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - 1.0),
            ),
            Shape::Cone(r0, r1, _) => {
                let (r0, r1d) = (r0 as f64, r1 as f64);
                let k = r1d - r0;
                let f: Implicit = match part {
                    PART_BOTTOM => Box::new(|q: [f64; 3]| -q[2]),
                    PART_TOP => Box::new(|q: [f64; 3]| q[2]),
                    _ => Box::new(move |q: [f64; 3]| {
                        let rz = r0 + k * q[2];
                        q[0] * q[0] + q[1] * q[1] - rz * rz
                    }),
                };
                (
                    cone_normal(&pv, Vu::splat(part), r0 as f32, r1),
                    rf::cone_normal_ref(f64v(p), part, r0, r1d),
                    f,
                )
            }
        };
        let pd = f64v(p);
        let h = 1.0 / 1_048_576.0 * len(pd).max(1.0);
        let grad: [f64; 3] = core::array::from_fn(|i| {
            let (mut a, mut b) = (pd, pd);
            a[i] += h;
            b[i] -= h;
            (f(a) - f(b)) / (2.0 * h)
        });
        let (rz, k, rho) = match shape {
            Shape::Sphere => (1.0, 0.0, 1.0),
            Shape::Cone(r0, r1, _) => {
                let k = r1 as f64 - r0 as f64;
                (r0 as f64 + k * pd[2], k, pd[0].hypot(pd[1]))
            }
        };
        let gl = len(grad);
        if gl < 1e-6 {
            return; // an apex: any normal is right
        }
        let gerr = 8.0 * 1.1e-16 * (len(pd).powi(2) + rz * rz + 1.0) / (2.0 * h) * 3f64.sqrt();
        let nkv = [lane(nk.x, 0), lane(nk.y, 0), lane(nk.z, 0)].map(|v| v as f64);
        assert!(nkv.iter().all(|v| v.is_finite()), "normal {nkv:?} at {p:?}");
        let angle = |n: [f64; 3]| {
            let c = [
                n[1] * grad[2] - n[2] * grad[1],
                n[2] * grad[0] - n[0] * grad[2],
                n[0] * grad[1] - n[1] * grad[0],
            ];
            len(c).atan2(n[0] * grad[0] + n[1] * grad[1] + n[2] * grad[2])
        };
        let side = matches!(shape, Shape::Cone(..)) && part == PART_SIDE;
        let kb = if side {
            2.0 * U + (4.0 * U * (k * rz).abs() + 2.0 * U * k * k * pd[2].abs()) / rho
        } else {
            0.0
        };
        let bound = (kb + 2.0 * gerr / gl) * REF + 1e-15;
        let (ak, at) = (angle(nkv), angle(nt));
        assert!(
            ak <= bound,
            "normal angle {ak:e} > {bound:e} at {p:?} part {part}"
        );
        assert!(
            at <= 2.0 * gerr / gl + 1e-15,
            "twin normal angle {at:e} at {p:?}"
        );
        self.n += 1;
        self.max_angle = self.max_angle.max(ak);
        if bound > 0.0 {
            self.max_ratio = self.max_ratio.max(ak / bound);
        }
    }
    fn print(&self, name: &str) {
        println!(
            "{name:28} | {:>7} points | max angle {:.2e} rad | max angle/bound {:.3}",
            self.n, self.max_angle, self.max_ratio
        );
    }
}

#[test]
fn sphere_normals_match_the_gradient() {
    let mut g = SplitMix(0x5a4e_0004);
    let mut ns = NormalStats::default();
    for _ in 0..100_000 {
        // Points on the sphere (rounded to f32) and off it by up to 1%.
        let p = g.unit().map(|x| x * g.range(0.99, 1.01));
        ns.check(Shape::Sphere, f32v(p), PART_SIDE);
    }
    ns.print("sphere normals");
    assert!(ns.max_angle <= 1e-9);
}

#[test]
fn cone_normals_at_apex_and_caps_are_finite() {
    let p = [0.0f32, 0.0, 1.0];
    let n = cone_normal(&V3::splat(p), Vu::splat(PART_SIDE), 1.0, 0.0);
    assert_eq!([lane(n.x, 0), lane(n.y, 0), lane(n.z, 0)], [0.0, 0.0, 1.0]);
    let n = cone_normal(&V3::splat([0.0, 0.0, 0.0]), Vu::splat(PART_SIDE), 0.0, 1.0);
    assert_eq!([lane(n.x, 0), lane(n.y, 0), lane(n.z, 0)], [0.0, 0.0, -1.0]);
    for (part, z) in [(PART_BOTTOM, -1.0), (PART_TOP, 1.0)] {
        let n = cone_normal(&V3::splat([0.3, 0.2, 0.5]), Vu::splat(part), 1.0, 0.5);
        assert_eq!([lane(n.x, 0), lane(n.y, 0), lane(n.z, 0)], [0.0, 0.0, z]);
    }
    // Cylinder side at (1, 0, z): (1, 0, 0).
    let n = cone_normal(&V3::splat([1.0, 0.0, 0.5]), Vu::splat(PART_SIDE), 1.0, 1.0);
    assert_eq!([lane(n.x, 0), lane(n.y, 0), lane(n.z, 0)], [1.0, 0.0, 0.0]);
}
