//! Render tests of the wavefront path tracer: an analytic furnace, the Cornell box against the
//! Mitsuba reference (convergence rate, self-predicted error, per-pixel z-test), and against a
//! scalar recursive f64 path tracer written here.

// Per-channel loops index several parallel arrays at once; indices read clearer here.
#![allow(clippy::needless_range_loop)]

use luch::accel::soup::TriangleSoup;
use luch::film::{read_image, Film};
use luch::integrator::path::render;
use luch::integrator::RenderSettings;
use luch::scene::compiled::{Camera, CompiledScene, LightKind, Material, Shape};
use luch::scene::cornell;
use luch::scene::desc::SampleSequence;
use std::path::Path;

/// Render `world` on a `size`² film.
fn render_world(world: &CompiledScene, size: u32, spp: u32, seed: u64) -> Film {
    render_world_with(world, size, spp, seed, SampleSequence::DEFAULT)
}

fn render_world_with(
    world: &CompiledScene,
    size: u32,
    spp: u32,
    seed: u64,
    sequence: SampleSequence,
) -> Film {
    let tracer = TriangleSoup::new(world);
    let s = RenderSettings {
        width: size,
        height: size,
        spp,
        seed,
        sequence,
        ..RenderSettings::default()
    };
    render(world, &tracer, &s, None).expect("render").film
}

/// The Cornell box, to be rendered at a smaller size: the same camera, so a pixel of a `512/k`
/// image covers exactly k×k pixels of the 512² reference.
fn cornell_at(_size: u32) -> CompiledScene {
    cornell::world()
}

#[test]
fn cornell_geometry_is_the_files() {
    let w = cornell::world();
    assert_eq!(w.triangles.len(), 36);
    // Our winding gives the file's face normals (the one-sided BSDFs depend on it).
    let mut k = 0;
    for (name, _, tris, _, normals) in cornell::parts() {
        for (t, n) in tris.iter().zip(normals) {
            let _ = t;
            for c in 0..3 {
                assert!(
                    (w.normal[k][c] - n[c]).abs() < 1e-6,
                    "{name} triangle normal {k}"
                );
            }
            k += 1;
        }
    }
    // The light: two triangles of the 0.46 × 0.38 quad, facing down.
    let emitters: Vec<u32> = w
        .lights
        .iter()
        .filter_map(|l| match l.kind {
            LightKind::Triangle { prim } => Some(prim),
            _ => None,
        })
        .collect();
    assert_eq!((emitters.len(), w.lights.len()), (2, 2));
    let area: f64 = w.lights.iter().map(|l| l.area).sum();
    assert!((area - 0.46 * 0.38).abs() < 1e-6);
    for &e in &emitters {
        assert_eq!(w.normal[e as usize], [0.0, -1.0, 0.0]);
    }
    // Camera frame: image right is world +x (red wall, x = -1, on the left).
    assert_eq!(w.camera.right, [1.0, 0.0, 0.0]);
    assert_eq!(w.camera.up, [0.0, 1.0, 0.0]);
    assert_eq!(w.camera.forward, [0.0, 0.0, -1.0]);
}

// ---------------------------------------------------------------------------------------------
// White furnace

/// The furnace images are 32² pixels.
const FURNACE_SIZE: u32 = 32;

/// A closed box [-1,1]³, normals inward, every face diffuse with albedo ρ and emitting L_e.
fn furnace(rho: [f32; 3], le: [f32; 3]) -> CompiledScene {
    // Each face: corner order chosen so that (v1 − v0) × (v2 − v0) points into the box.
    let faces: [[[f32; 3]; 4]; 6] = [
        [
            [-1., -1., -1.],
            [1., -1., -1.],
            [1., -1., 1.],
            [-1., -1., 1.],
        ], // floor, +y
        [[-1., 1., -1.], [-1., 1., 1.], [1., 1., 1.], [1., 1., -1.]], // ceiling, -y
        [
            [-1., -1., -1.],
            [-1., 1., -1.],
            [1., 1., -1.],
            [1., -1., -1.],
        ], // back, +z
        [[-1., -1., 1.], [1., -1., 1.], [1., 1., 1.], [-1., 1., 1.]], // front, -z
        [
            [-1., -1., -1.],
            [-1., -1., 1.],
            [-1., 1., 1.],
            [-1., 1., -1.],
        ], // left, +x
        [[1., -1., -1.], [1., 1., -1.], [1., 1., 1.], [1., -1., 1.]], // right, -x
    ];
    let tris: [[u32; 3]; 2] = [[0, 1, 2], [0, 2, 3]];
    // Flip any face whose winding points out (the table lists corners in any cyclic order).
    let faces = faces.map(|f| {
        let (a, b, c) = (f[0], f[1], f[2]);
        let e1 = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let e2 = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        let out = n[0] * a[0] + n[1] * a[1] + n[2] * a[2] > 0.0;
        if out {
            [f[3], f[2], f[1], f[0]]
        } else {
            f
        }
    });
    let shapes: Vec<Shape> = faces
        .iter()
        .map(|f| Shape {
            name: "face",
            vertices: f,
            triangles: &tris,
            material: 0,
        })
        .collect();
    let cam = Camera::look_at([0.1, 0.2, 0.3], [0.5, -0.3, -1.0], [0.0, 1.0, 0.0], 90.0);
    let mats = vec![Material {
        reflectance: rho,
        emission: le,
    }];
    let w = CompiledScene::new(&shapes, mats, cam).unwrap();
    for (k, n) in w.normal.iter().enumerate() {
        let c = w.p0[k];
        let to_center = -(c[0] * n[0] + c[1] * n[1] + c[2] * n[2]);
        assert!(to_center > 0.0, "face {k} must face inward");
    }
    w
}

#[test]
fn white_furnace_radiance_is_le_over_one_minus_rho() {
    // Closed box, uniform ρ and L_e: L = L_e + ρ L everywhere, so L = L_e / (1 − ρ) exactly,
    // for every pixel, with NEE, MIS and Russian roulette all active (every face is a light).
    let rho = [0.5f32, 0.7, 0.3];
    let le = [1.0f32, 0.5, 2.0];
    let w = furnace(rho, le);
    let spp = 64;
    let film = render_world(&w, FURNACE_SIZE, spp, 7);
    let sums = film.sums();
    let n = (sums.len() as u64 * spp as u64) as f64;
    for c in 0..3 {
        let exact = le[c] as f64 / (1.0 - rho[c] as f64);
        let s: f64 = sums.iter().map(|p| p.sum_f64()[c]).sum();
        let s2: f64 = sums.iter().map(|p| p.sum_sq_f64()[c]).sum();
        let mean = s / n;
        let var = (s2 / n - mean * mean) * n / (n - 1.0);
        // Bound: the image mean averages N = 65,536 independent samples of one unbiased
        // estimator, so (mean − L) / sqrt(var / N) is ≈ N(0, 1) by the CLT; 5 standard
        // errors fail a correct renderer with probability < 6e-7. f32 rounding of the
        // per-sample sums (relative ~1e-6) is far below the standard error (~2e-3).
        let se = (var / n).sqrt();
        let z = (mean - exact) / se;
        println!("furnace channel {c}: mean {mean:.5}, exact {exact:.5}, se {se:.2e}, z {z:.2}");
        assert!(
            var > 0.0,
            "the estimator is noisy here (RR, NEE); zero variance means a bug"
        );
        assert!(
            z.abs() < 5.0,
            "channel {c}: mean {mean} vs exact {exact}, z = {z}"
        );
    }
}

#[test]
fn furnace_without_emission_is_black_and_back_faces_are_black() {
    // Same box seen from outside: every ray meets a back face first (one-sided BSDF: black).
    let mut w = furnace([0.5; 3], [1.0; 3]);
    w.camera = Camera::look_at([0.0, 0.0, 4.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 30.0);
    let film = render_world(&w, FURNACE_SIZE, 2, 1);
    assert!(film.mean().iter().all(|p| *p == [0.0; 3]));
    // Inside with no emission anywhere: black.
    let w = furnace([0.9; 3], [0.0; 3]);
    let film = render_world(&w, FURNACE_SIZE, 2, 1);
    assert!(film.mean().iter().all(|p| *p == [0.0; 3]));
}

// ---------------------------------------------------------------------------------------------
// Cornell box against the Mitsuba reference

struct Reference {
    /// Mean and variance of the mean, averaged down to `size`² (box filter over k×k blocks).
    mean: Vec<[f64; 3]>,
    var: Vec<[f64; 3]>,
    /// Variance of ONE sample of a small-image pixel (its sample spread over k×k reference
    /// pixels), from the reference's 8192-sample statistics: mean of (σ²_i + μ_i²) − μ².
    sample_var: Vec<[f64; 3]>,
}

/// Samples per pixel of the reference (cornell_box_ref.json).
const REF_SPP: f64 = 8192.0;

fn shared_dir() -> Option<&'static Path> {
    let p = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/data/cornell"
    ));
    p.join("cornell_box_ref.exr").exists().then_some(p)
}

/// Read a little-endian float32 .npy of shape (512, 512, 3).
fn read_npy_f32(path: &Path) -> Vec<f32> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..6], b"\x93NUMPY");
    let (hlen, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    let header = std::str::from_utf8(&b[start..start + hlen]).unwrap();
    assert!(
        header.contains("'<f4'") && header.contains("False") && header.contains("(512, 512, 3)")
    );
    b[start + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// The reference averaged over k×k blocks: with a box pixel filter, a pixel of the small
/// image has exactly the mean of its k² reference pixels as expectation; the variance of that
/// average is Σ var / k⁴ (the reference's pixels are independent estimates).
fn reference(size: u32) -> Option<Reference> {
    let dir = shared_dir()?;
    let (w, h, px) = read_image(&dir.join("cornell_box_ref.exr")).unwrap();
    assert_eq!((w, h), (512, 512));
    let var = read_npy_f32(&dir.join("cornell_box_ref_var.npy"));
    let k = (512 / size) as usize;
    let s = size as usize;
    let mut mean = vec![[0.0f64; 3]; s * s];
    let mut v = vec![[0.0f64; 3]; s * s];
    let mut m2 = vec![[0.0f64; 3]; s * s];
    let kk = (k * k) as f64;
    for y in 0..512 {
        for x in 0..512 {
            let o = (y / k) * s + x / k;
            for c in 0..3 {
                let mu = px[y * 512 + x][c] as f64;
                let vm = var[(y * 512 + x) * 3 + c] as f64;
                mean[o][c] += mu / kk;
                v[o][c] += vm / (kk * kk);
                // Second moment of one sample: σ² + μ², with σ² = REF_SPP × var(mean).
                m2[o][c] += (REF_SPP * vm + mu * mu) / kk;
            }
        }
    }
    let sample_var = m2
        .iter()
        .zip(&mean)
        .map(|(m, mu)| [0, 1, 2].map(|c| (m[c] - mu[c] * mu[c]).max(0.0)))
        .collect();
    Some(Reference {
        mean,
        var: v,
        sample_var,
    })
}

/// relMSE = mean over pixels and channels of (img − ref)² / (ref² + 0.01), its standard error
/// (from the spread of the per-term values), and the part the reference's own noise explains.
fn relmse(img: &[[f32; 3]], r: &Reference) -> (f64, f64, f64) {
    let mut terms = Vec::with_capacity(img.len() * 3);
    let mut ref_part = 0.0;
    for (i, p) in img.iter().enumerate() {
        for c in 0..3 {
            let d = p[c] as f64 - r.mean[i][c];
            let den = r.mean[i][c] * r.mean[i][c] + 0.01;
            terms.push(d * d / den);
            ref_part += r.var[i][c] / den;
        }
    }
    let m = terms.len() as f64;
    let mean = terms.iter().sum::<f64>() / m;
    let var = terms.iter().map(|t| (t - mean) * (t - mean)).sum::<f64>() / (m - 1.0);
    (mean, (var / m).sqrt(), ref_part / m)
}

#[test]
fn cornell_matches_mitsuba_reference() {
    let size = 128;
    let Some(r) = reference(size) else {
        println!("SKIPPED: ../shared/data/cornell (Mitsuba reference) not found beside the repo");
        return;
    };
    let w = cornell_at(size);
    let n = 16;
    // The variance model below (per-sample variance / N, pixels independent) is the
    // independent sampler's; the default Sobol sampler is checked against it as a bound in
    // `cornell_sobol_is_unbiased_and_below_the_independent_error`.
    let a = render_world_with(&w, size, n, 1, SampleSequence::Independent);
    let b = render_world_with(&w, size, 4 * n, 2, SampleSequence::Independent);
    let (ea, sa, refp) = relmse(&a.mean(), &r);
    let (eb, sb, _) = relmse(&b.mean(), &r);
    // Expected relMSE of an unbiased image at N spp = mean of (σ²_1 / N + var_ref) / den,
    // with σ²_1 the per-sample variance predicted from the reference's 8192 samples (exact up
    // to the reference's own noise). A bias adds bias² / den and shows up as an excess.
    let predict = |spp: u32| {
        let mut s = 0.0;
        for (i, v) in r.sample_var.iter().enumerate() {
            for c in 0..3 {
                s += (v[c] / spp as f64 + r.var[i][c]) / (r.mean[i][c] * r.mean[i][c] + 0.01);
            }
        }
        s / (r.sample_var.len() * 3) as f64
    };
    let (pa, pb) = (predict(n), predict(4 * n));
    // Ratio of the corrected errors: unbiased ⇒ 4. Its uncertainty by the delta method from the
    // two independent (different seeds) standard errors.
    let (ca, cb) = (ea - refp, eb - refp);
    let ratio = ca / cb;
    let sr = ratio * ((sa / ca).powi(2) + (sb / cb).powi(2)).sqrt();
    println!(
        "cornell {size}²: relMSE {n} spp = {ea:.4e} ± {sa:.1e} (predicted {pa:.4e}), {} spp = {eb:.4e} ± {sb:.1e} (predicted {pb:.4e}); reference part {refp:.2e}; ratio {ratio:.3} ± {sr:.3}",
        4 * n
    );
    assert!(
        (ratio - 4.0).abs() < 5.0 * sr,
        "error does not fall like 1/N: ratio {ratio} ± {sr}"
    );
    // Each relMSE must match the unbiased prediction within 5 of its standard errors (the
    // relMSE is a mean of 49,152 independent per-pixel terms: CLT). So the stated bound at
    // 64 spp, 128² is relMSE < predicted + 5 se (≈ 4.8e-3 + 3.4e-4).
    for (e, s, p) in [(ea, sa, pa), (eb, sb, pb)] {
        assert!(
            (e - p).abs() < 5.0 * s,
            "relMSE {e} vs unbiased prediction {p} (se {s})"
        );
    }

    // Per-pixel z-test (Mitsuba-style) at 4N spp: z = (img − ref) / sqrt(var_img + var_ref).
    // var_img is predicted from the reference's per-sample variance (8192 samples per pixel)
    // divided by our sample count, not from our own 64 samples: path-traced samples are
    // skewed (rare bright paths, e.g. on the ceiling), so a 64-sample variance is too small
    // exactly where the mean is low, which made z hugely negative there (measured: 491 of
    // 46,128 tests beyond 4σ, mean z −0.28, with the sample variance).
    let mean_b = b.mean();
    let spp_b = (4 * n) as f64;
    let mut count = 0usize;
    let mut big = 0usize;
    let mut low = 0usize;
    let mut sum_z = 0.0;
    for i in 0..mean_b.len() {
        for c in 0..3 {
            let v = r.sample_var[i][c] / spp_b + r.var[i][c];
            let d = mean_b[i][c] as f64 - r.mean[i][c];
            if v == 0.0 {
                assert!(
                    d.abs() < 1e-6,
                    "pixel {i} channel {c}: no variance but differs by {d}"
                );
                continue;
            }
            let z = d / v.sqrt();
            count += 1;
            sum_z += z;
            if z < -4.0 {
                low += 1;
            }
            if z.abs() > 4.0 {
                if big < 10 {
                    println!("|z| > 4: z {z:.1} at x {} y {} c {c}", i % 128, i / 128);
                }
                big += 1;
            }
        }
    }
    let mean_z = sum_z / count as f64;
    println!(
        "per-pixel z-test: {count} tests, {big} with |z| > 4 ({low} with z < -4), mean z {mean_z:.4}"
    );
    // Pixels are independent and z has variance 1 (its variance is predicted, not estimated),
    // so mean z ~ N(0, 1/count): 5/sqrt(count) fails a correct render with p < 6e-7.
    assert!(
        mean_z.abs() < 5.0 / (count as f64).sqrt(),
        "mean z {mean_z}"
    );
    // Lower tail: a pixel mean of right-skewed samples (rare bright paths) falls below its
    // expectation by 4σ less often than a Gaussian would; Gaussian: 3.2e-5 × 46k ≈ 1.5
    // expected, and P(Poisson(1.5) ≥ 12) < 1e-7. A darkening bias (lost energy) fails here.
    assert!(
        low < 12,
        "{low} pixels darker than the reference by more than 4 sigma"
    );
    // Upper tail: heavier than Gaussian because of those rare bright paths (measured 72 of
    // 46,128 = 0.16% at 64 spp). Not derived: a regression guard at 0.5%.
    assert!(
        big - low < count / 200,
        "{} pixels brighter by more than 4 sigma",
        big - low
    );
}

/// The default sampler (Owen-scrambled Sobol) on the Cornell box against the Mitsuba
/// reference. Its estimator is unbiased and its pixels independent (each pixel scrambles its
/// own sequence), but its variance is not the independent sampler's σ²/N: for the 2-D pairs
/// it is at most Owen's bound e·σ²/N (Owen 1997, scrambled (0, m, 2)-nets) and in practice far
/// below. So: (1) its relMSE must not exceed the unbiased *independent* prediction by more
/// than 5 of its standard errors (a bias adds bias²/den and would), at 16 and 64 spp; (2) the
/// mean of z = (img − ref)/σ_indep over the image is N(0, v/count) with v ≤ e, so it must lie
/// within 5·sqrt(e/count) of 0 (a darkening or brightening bias shifts it).
#[test]
fn cornell_sobol_is_unbiased_and_below_the_independent_error() {
    let size = 128;
    let Some(r) = reference(size) else {
        println!("SKIPPED: ../shared/data/cornell (Mitsuba reference) not found beside the repo");
        return;
    };
    let w = cornell_at(size);
    for (spp, seed) in [(16u32, 3u64), (64, 4)] {
        let img = render_world_with(&w, size, spp, seed, SampleSequence::Sobol).mean();
        let (e, se, refp) = relmse(&img, &r);
        let mut p = 0.0;
        let (mut sum_z, mut count) = (0.0, 0usize);
        for (i, v) in r.sample_var.iter().enumerate() {
            for c in 0..3 {
                let den = r.mean[i][c] * r.mean[i][c] + 0.01;
                p += (v[c] / spp as f64 + r.var[i][c]) / den;
                let var = v[c] / spp as f64 + r.var[i][c];
                if var > 0.0 {
                    sum_z += (img[i][c] as f64 - r.mean[i][c]) / var.sqrt();
                    count += 1;
                }
            }
        }
        let p = p / (r.sample_var.len() * 3) as f64;
        let mean_z = sum_z / count as f64;
        println!(
            "sobol {spp} spp: relMSE {e:.4e} ± {se:.1e} (independent prediction {p:.4e}, reference part {refp:.1e}); mean z {mean_z:.4} over {count}"
        );
        assert!(
            e < p + 5.0 * se,
            "relMSE {e} above the unbiased independent {p} (se {se})"
        );
        let bound = 5.0 * (std::f64::consts::E / count as f64).sqrt();
        assert!(mean_z.abs() < bound, "mean z {mean_z} beyond ±{bound}");
    }
}

// ---------------------------------------------------------------------------------------------
// A scalar recursive f64 path tracer, written independently of the wavefront code, same scene
// and same estimator (NEE + MIS power heuristic, one-sided Lambertian, RR from depth 5).

struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> f64 {
        (luch::kernels::rng::splitmix64(&mut self.0) >> 11) as f64 / (1u64 << 53) as f64
    }
}

type D3 = [f64; 3];
fn add(a: D3, b: D3) -> D3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn sub(a: D3, b: D3) -> D3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn mul(a: D3, s: f64) -> D3 {
    [a[0] * s, a[1] * s, a[2] * s]
}
fn dot(a: D3, b: D3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn cross(a: D3, b: D3) -> D3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
fn unit(a: D3) -> D3 {
    mul(a, 1.0 / dot(a, a).sqrt())
}

struct RefTri {
    p: [D3; 3],
    n: D3,
    rho: D3,
    le: D3,
    area: f64,
}

struct RefScene {
    tris: Vec<RefTri>,
    lights: Vec<usize>,
    light_area: f64,
}

impl RefScene {
    fn cornell() -> Self {
        let mut tris = Vec::new();
        for (name, v, t, m, _) in cornell::parts() {
            let rho = [cornell::WHITE, cornell::GREEN, cornell::RED, cornell::WHITE][m as usize];
            let le = if name == "light" {
                cornell::LIGHT_RADIANCE
            } else {
                [0.0; 3]
            };
            for tri in t {
                let p = tri.map(|i| v[i as usize].map(f64::from));
                let c = cross(sub(p[1], p[0]), sub(p[2], p[0]));
                let area = 0.5 * dot(c, c).sqrt();
                tris.push(RefTri {
                    p,
                    n: unit(c),
                    rho: rho.map(f64::from),
                    le: le.map(f64::from),
                    area,
                });
            }
        }
        let lights: Vec<usize> = (0..tris.len()).filter(|&i| tris[i].le[0] > 0.0).collect();
        let light_area = lights.iter().map(|&i| tris[i].area).sum();
        Self {
            tris,
            lights,
            light_area,
        }
    }

    /// Closest hit in (tmin, tmax): plain Möller–Trumbore in f64.
    fn hit(&self, o: D3, d: D3, tmin: f64, tmax: f64) -> Option<(f64, usize)> {
        let mut best = None;
        let mut tmax = tmax;
        for (k, t) in self.tris.iter().enumerate() {
            let e1 = sub(t.p[1], t.p[0]);
            let e2 = sub(t.p[2], t.p[0]);
            let pv = cross(d, e2);
            let det = dot(e1, pv);
            if det == 0.0 {
                continue;
            }
            let tv = sub(o, t.p[0]);
            let u = dot(tv, pv) / det;
            let qv = cross(tv, e1);
            let v = dot(d, qv) / det;
            let tt = dot(e2, qv) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && tt > tmin && tt < tmax {
                tmax = tt;
                best = Some((tt, k));
            }
        }
        best
    }

    /// Radiance along (o, d); `last_pdf` = solid-angle BSDF pdf of d (0 for camera rays),
    /// `thr` = path throughput so far (only for the roulette), `depth` = vertices so far.
    fn radiance(&self, o: D3, d: D3, last_pdf: f64, thr: D3, depth: u32, rng: &mut SplitMix) -> D3 {
        let Some((t, k)) = self.hit(o, d, 1e-7, f64::INFINITY) else {
            return [0.0; 3];
        };
        let tri = &self.tris[k];
        let cos_o = -dot(d, tri.n);
        if cos_o <= 0.0 {
            return [0.0; 3]; // back face: one-sided, black
        }
        let p = add(o, mul(d, t));
        let mut l = [0.0; 3];
        if tri.le[0] > 0.0 {
            let w = if last_pdf == 0.0 {
                1.0
            } else {
                let pl = t * t / (cos_o * self.light_area);
                last_pdf * last_pdf / (last_pdf * last_pdf + pl * pl)
            };
            l = add(l, mul(tri.le, w));
        }
        // Light sample: a light triangle ∝ area, uniform point on it.
        let u0 = rng.next() * self.light_area;
        let mut acc = 0.0;
        let mut li = *self.lights.last().unwrap();
        for &i in &self.lights {
            acc += self.tris[i].area;
            if u0 < acc {
                li = i;
                break;
            }
        }
        let lt = &self.tris[li];
        let (u1, u2) = (rng.next(), rng.next());
        let su = u1.sqrt();
        let q = add(
            lt.p[0],
            add(
                mul(sub(lt.p[1], lt.p[0]), 1.0 - su),
                mul(sub(lt.p[2], lt.p[0]), u2 * su),
            ),
        );
        let w = sub(q, p);
        let dist2 = dot(w, w);
        let wi = mul(w, 1.0 / dist2.sqrt());
        let cos_s = dot(tri.n, wi);
        let cos_l = -dot(lt.n, wi);
        if cos_s > 0.0
            && cos_l > 0.0
            && self.hit(p, wi, 1e-7, dist2.sqrt() * (1.0 - 1e-7)).is_none()
        {
            let pl = dist2 / (cos_l * self.light_area);
            let pb = cos_s / std::f64::consts::PI;
            let mis = pl * pl / (pl * pl + pb * pb);
            let f = cos_s / std::f64::consts::PI * mis / pl;
            for c in 0..3 {
                l[c] += tri.rho[c] * lt.le[c] * f;
            }
        }
        // BSDF sample, cosine-weighted.
        let (u3, u4) = (rng.next(), rng.next());
        let r = u3.sqrt();
        let phi = 2.0 * std::f64::consts::PI * u4;
        let z = (1.0 - u3).max(0.0).sqrt();
        let a = if tri.n[0].abs() > 0.5 {
            [0.0, 1.0, 0.0]
        } else {
            [1.0, 0.0, 0.0]
        };
        let t1 = unit(cross(a, tri.n));
        let t2 = cross(tri.n, t1);
        let wo = add(
            add(mul(t1, r * phi.cos()), mul(t2, r * phi.sin())),
            mul(tri.n, z),
        );
        if z <= 0.0 {
            return l;
        }
        let mut thr2 = [
            thr[0] * tri.rho[0],
            thr[1] * tri.rho[1],
            thr[2] * tri.rho[2],
        ];
        let mut scale = 1.0;
        if depth + 1 >= 5 {
            let q = thr2.iter().cloned().fold(0.0, f64::max).min(0.95);
            if rng.next() >= q {
                return l;
            }
            scale = 1.0 / q;
            thr2 = mul(thr2, scale);
        }
        let li = self.radiance(p, wo, z / std::f64::consts::PI, thr2, depth + 1, rng);
        for c in 0..3 {
            l[c] += tri.rho[c] * scale * li[c];
        }
        l
    }
}

#[test]
fn wavefront_matches_scalar_recursive_reference() {
    let size = 32u32;
    let spp = 256u32;
    let scene = RefScene::cornell();
    // Camera in f64 from the file's numbers: eye (0,0,3.9) looking at -z, +y up, fov 39.3077°.
    let tan = (39.3077f64.to_radians() * 0.5).tan();
    let eye = [0.0, 0.0, 3.9];
    let mut ref_sum = vec![[0.0f64; 3]; (size * size) as usize];
    let mut ref_sq = vec![[0.0f64; 3]; (size * size) as usize];
    for py in 0..size {
        for px in 0..size {
            let i = (py * size + px) as usize;
            let mut rng = SplitMix(0x1234_5678 ^ ((i as u64) << 20));
            for _ in 0..spp {
                let x = (2.0 * (px as f64 + rng.next()) / size as f64 - 1.0) * tan;
                let y = (1.0 - 2.0 * (py as f64 + rng.next()) / size as f64) * tan;
                let d = unit([x, y, -1.0]);
                let l = scene.radiance(eye, d, 0.0, [1.0; 3], 0, &mut rng);
                for c in 0..3 {
                    ref_sum[i][c] += l[c];
                    ref_sq[i][c] += l[c] * l[c];
                }
            }
        }
    }
    let w = cornell_at(size);
    let film = render_world(&w, size, spp, 11);
    let ours = film.sums();
    // Compare 4×4-pixel blocks (64 blocks × 3 channels), each the mean of 4096 samples per
    // renderer, so the CLT holds well even for the skewed ceiling pixels. z uses both
    // renderers' sample variances. Bonferroni over 192 tests at α = 1e-3: |z| < 4.7.
    let n = (16 * spp) as f64;
    let mut zmax: f64 = 0.0;
    for by in 0..size / 4 {
        for bx in 0..size / 4 {
            for c in 0..3 {
                let (mut a, mut a2, mut b, mut b2) = (0.0, 0.0, 0.0, 0.0);
                for y in by * 4..by * 4 + 4 {
                    for x in bx * 4..bx * 4 + 4 {
                        let i = (y * size + x) as usize;
                        a += ours[i].sum_f64()[c];
                        a2 += ours[i].sum_sq_f64()[c];
                        b += ref_sum[i][c];
                        b2 += ref_sq[i][c];
                    }
                }
                let (ma, mb) = (a / n, b / n);
                let va = (a2 / n - ma * ma) / (n - 1.0);
                let vb = (b2 / n - mb * mb) / (n - 1.0);
                if va + vb == 0.0 {
                    assert_eq!(ma, mb, "block ({bx}, {by}) channel {c}");
                    continue;
                }
                let z = (ma - mb) / (va + vb).sqrt();
                zmax = zmax.max(z.abs());
                assert!(
                    z.abs() < 4.7,
                    "block ({bx}, {by}) channel {c}: wavefront {ma} vs scalar {mb}, z = {z}"
                );
            }
        }
    }
    println!(
        "wavefront vs scalar reference, {size}² at {spp} spp: max |z| over 192 blocks = {zmax:.2}"
    );
}
