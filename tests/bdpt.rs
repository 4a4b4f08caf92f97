//! Bidirectional path tracing (issue 16): MIS weights sum to one, each strategy alone
//! converges to the path tracer's light of its path length, unbiasedness against the Mitsuba
//! references (Cornell box, shared data set; glass scene, tests/data), bit-identical images
//! for any thread count, tile or wave size.

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::film::read_image;
use luch::integrator::bdpt::{self, mis_weight, BdptOptions, PdfPair};
use luch::integrator::{path, RenderSettings};
use luch::load_scene;
use luch::scene::desc::{IntegratorKind, SampleSequence};
use luch::scene::CompiledScene;
use std::path::{Path, PathBuf};

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .to_str()
        .unwrap()
        .to_string()
}

fn scene(name: &str, w: u32, h: u32) -> (CompiledScene, RenderSettings) {
    let (world, mut s) = load_scene(&repo(name)).unwrap();
    s.width = w;
    s.height = h;
    s.threads = Some(2);
    (world, s)
}

/// BDPT's mean image (and the film's sums' spp).
fn render_bdpt(w: &CompiledScene, s: &RenderSettings, opts: &BdptOptions) -> Vec<[f32; 3]> {
    let mut s = s.clone();
    s.integrator = IntegratorKind::Bdpt;
    let (tracer, _) = make_tracer(w, TracerKind::Auto).unwrap();
    let r = bdpt::render_with(w, tracer.as_ref(), &s, opts, None).unwrap();
    assert_eq!(r.stats.non_finite, 0);
    assert_eq!(r.film.spp, s.spp);
    r.film.mean()
}

fn render_path(w: &CompiledScene, s: &RenderSettings) -> Vec<[f32; 3]> {
    let mut s = s.clone();
    s.integrator = IntegratorKind::Path;
    s.sequence = SampleSequence::Independent;
    let (tracer, _) = make_tracer(w, TracerKind::Auto).unwrap();
    path::render(w, tracer.as_ref(), &s, None)
        .unwrap()
        .film
        .mean()
}

/// A tiny deterministic generator for the weight test (not the renderer's).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The strategies BDPT evaluates for a full path: s light vertices joined to n − s camera
/// vertices, t ≥ 1, neither joined vertex delta; s = 0 only if the light is not a delta.
fn valid(v: &[PdfPair], s: usize, delta_light: bool) -> bool {
    let n = v.len();
    if s >= n {
        return false;
    }
    if s == 0 {
        return !delta_light && !v[0].delta;
    }
    !v[s - 1].delta && !v[s].delta
}

#[test]
fn mis_weights_sum_to_one_over_the_strategies_of_random_paths() {
    let mut g = Lcg(12345);
    let mut checked = 0;
    for trial in 0..20_000 {
        let n = 2 + (g.next() * 9.0) as usize;
        let mut v: Vec<PdfPair> = (0..n)
            .map(|_| {
                // pdfs over six decades, some zero (a delta neighbour's), some vertices delta.
                let pdf = |g: &mut Lcg| {
                    if g.next() < 0.1 {
                        0.0
                    } else {
                        (10f64.powf(6.0 * g.next() - 3.0)) as f32
                    }
                };
                PdfPair {
                    from_light: pdf(&mut g),
                    from_camera: pdf(&mut g),
                    delta: g.next() < 0.2,
                }
            })
            .collect();
        // The light and camera ends are never delta BSDF vertices.
        v[0].delta = false;
        v[n - 1].delta = false;
        let delta_light = g.next() < 0.3;
        let strategies: Vec<usize> = (0..n).filter(|&s| valid(&v, s, delta_light)).collect();
        if strategies.is_empty() {
            continue;
        }
        let sum: f64 = strategies
            .iter()
            .map(|&s| mis_weight(&v, s, delta_light) as f64)
            .sum();
        assert!(
            (sum - 1.0).abs() < 1e-4,
            "trial {trial}: n {n}, strategies {strategies:?}, weights sum to {sum}: {v:?}"
        );
        for &s in &strategies {
            let w = mis_weight(&v, s, delta_light);
            assert!((0.0..=1.0).contains(&w), "weight {w}");
        }
        checked += 1;
    }
    assert!(checked > 15_000, "only {checked} paths had a strategy");
    // Two strategies, exact: path of 2 vertices (light, camera), s = 0 (camera ray hits the
    // light, pdf 1·a) against s = 1 (light point, pdf b·1): weights a²/(a² + b²) and b²/(a²+b²)
    // in the ratio form p_1/p_0 = from_light[0]/from_camera[0].
    let v = [
        PdfPair {
            from_light: 3.0,
            from_camera: 2.0,
            delta: false,
        },
        PdfPair {
            from_light: 0.0,
            from_camera: 1.0,
            delta: false,
        },
    ];
    assert!((mis_weight(&v, 0, false) - 4.0 / 13.0).abs() < 1e-6);
    assert!((mis_weight(&v, 1, false) - 9.0 / 13.0).abs() < 1e-6);
    // A delta light cannot be hit: s = 1 alone.
    assert_eq!(mis_weight(&v, 1, true), 1.0);
}

/// Region means (k × k blocks) and the whole-image mean (entry k²) of an image, over channels.
fn regions(img: &[[f32; 3]], w: usize, h: usize, k: usize) -> Vec<f64> {
    let mut out = vec![0.0; k * k + 1];
    let mut cnt = vec![0usize; k * k + 1];
    for y in 0..h {
        for x in 0..w {
            let r = (y * k / h) * k + x * k / w;
            let v = img[y * w + x].iter().map(|&c| c as f64).sum::<f64>() / 3.0;
            out[r] += v;
            cnt[r] += 1;
            out[k * k] += v;
            cnt[k * k] += 1;
        }
    }
    out.iter().zip(&cnt).map(|(s, &c)| s / c as f64).collect()
}

/// Mean and variance of the mean of per-seed region values.
fn seed_stats(per_seed: &[Vec<f64>]) -> (Vec<f64>, Vec<f64>) {
    let k = per_seed.len() as f64;
    let m = per_seed[0].len();
    let mean: Vec<f64> = (0..m)
        .map(|r| per_seed.iter().map(|v| v[r]).sum::<f64>() / k)
        .collect();
    let var = (0..m)
        .map(|r| {
            per_seed
                .iter()
                .map(|v| (v[r] - mean[r]).powi(2))
                .sum::<f64>()
                / ((k - 1.0) * k)
        })
        .collect();
    (mean, var)
}

#[test]
fn each_strategy_alone_converges_to_the_path_tracers_light_of_its_length() {
    // The Cornell box (diffuse) at 24²: each strategy (s, t) alone, unweighted, estimates the
    // light carried by paths of exactly L = s + t − 1 edges, which is PT(L) − PT(L − 1) (the
    // path tracer at max_depth L and L − 1 with the same seed: identical numbers up to depth
    // L − 1, so the difference is its estimate of the length-L light). Per region (4 × 4
    // blocks) and for the image mean, |BDPT − PT| must stay within 6 standard errors of the
    // difference, each side's standard error estimated from 16 independent seeds (Student t
    // with 15 degrees of freedom: P(|t| > 6) = 2.4e-5 per comparison, 0.3 % over the 119
    // comparisons here).
    let (size, k, seeds, spp) = (24usize, 4usize, 16u64, 32u32);
    let (w, mut s) = scene("scenes/cornell.toml", size as u32, size as u32);
    s.spp = spp;
    let pt = |depth: u32, seed: u64| {
        let mut s = s.clone();
        s.max_depth = Some(depth);
        s.seed = seed;
        regions(&render_path(&w, &s), size, size, k)
    };
    let mut refs = Vec::new();
    for l in [2u32, 3] {
        let per: Vec<Vec<f64>> = (0..seeds)
            .map(|seed| {
                let a = pt(l, 100 + seed);
                let b = pt(l - 1, 100 + seed);
                a.iter().zip(&b).map(|(x, y)| x - y).collect()
            })
            .collect();
        refs.push(seed_stats(&per));
    }
    let mut worst = 0.0f64;
    for (li, l) in [2u32, 3].into_iter().enumerate() {
        let (rm, rv) = &refs[li];
        for t in 1..=l + 1 {
            let st = l + 1 - t;
            let opts = BdptOptions {
                strategy: Some((st, t)),
                ..BdptOptions::default()
            };
            let per: Vec<Vec<f64>> = (0..seeds)
                .map(|seed| {
                    let mut s = s.clone();
                    s.seed = 1000 + seed;
                    regions(&render_bdpt(&w, &s, &opts), size, size, k)
                })
                .collect();
            let (bm, bv) = seed_stats(&per);
            for r in 0..bm.len() {
                let se = (bv[r] + rv[r]).sqrt();
                let z = (bm[r] - rm[r]) / se;
                worst = worst.max(z.abs());
                if r == k * k {
                    println!(
                        "L = {l}, (s, t) = ({st}, {t}): mean {:.5} vs path {:.5} (se {se:.1e}, z {z:.2})",
                        bm[r], rm[r]
                    );
                }
                assert!(
                    z.abs() < 6.0,
                    "strategy ({st}, {t}), region {r}: {} vs {} (se {se}, z {z})",
                    bm[r],
                    rm[r]
                );
            }
            // The strategy carries light (none of them is empty on this scene).
            assert!(
                bm[k * k] > 0.01 * rm[k * k].max(1e-3),
                "({st}, {t}) is black"
            );
        }
    }
    println!("largest |z| over all regions: {worst:.2}");
}

// ---------------------------------------------------------------------------------------------
// References

fn shared_cornell() -> Option<PathBuf> {
    let shared = std::env::var_os("LUCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let p = shared.join("data/cornell");
    p.join("cornell_box_ref.exr").is_file().then_some(p)
}

/// Read a little-endian float32 .npy of shape (h, w, 3).
fn read_npy_f32(path: &Path) -> Vec<f32> {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..6], b"\x93NUMPY");
    let (hlen, start) = if b[6] == 1 {
        (u16::from_le_bytes([b[8], b[9]]) as usize, 10)
    } else {
        (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12)
    };
    let header = std::str::from_utf8(&b[start..start + hlen]).unwrap();
    assert!(header.contains("'<f4'") && header.contains("False"));
    b[start + hlen..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// A reference (mean image and per-pixel variance of its mean) averaged down by k × k blocks
/// (box filter: a small pixel's expectation is the mean of its k² reference pixels).
fn downsample(img: &[[f32; 3]], var: &[f32], w: usize, k: usize) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let h = img.len() / w;
    let (sw, sh) = (w / k, h / k);
    let kk = (k * k) as f64;
    let mut m = vec![[0.0; 3]; sw * sh];
    let mut v = vec![[0.0; 3]; sw * sh];
    for y in 0..h {
        for x in 0..w {
            let o = (y / k) * sw + x / k;
            for c in 0..3 {
                m[o][c] += img[y * w + x][c] as f64 / kk;
                v[o][c] += var[(y * w + x) * 3 + c] as f64 / (kk * kk);
            }
        }
    }
    (m, v)
}

/// relMSE = mean of (img − ref)² / (ref² + 0.01), its standard error, and the part of it the
/// reference's own noise explains.
fn relmse(img: &[[f32; 3]], m: &[[f64; 3]], v: &[[f64; 3]]) -> (f64, f64, f64) {
    let mut terms = Vec::with_capacity(img.len() * 3);
    let mut refp = 0.0;
    for (i, p) in img.iter().enumerate() {
        for c in 0..3 {
            let d = p[c] as f64 - m[i][c];
            let den = m[i][c] * m[i][c] + 0.01;
            terms.push(d * d / den);
            refp += v[i][c] / den;
        }
    }
    let n = terms.len() as f64;
    let mean = terms.iter().sum::<f64>() / n;
    let var = terms.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, (var / n).sqrt(), refp / n)
}

/// Both references' checks, for each sample sequence: the image mean within `tol` of the
/// reference's per channel, and the error (less the reference's own part) from N to 4N spp
/// falling by 4 ± 5σ with independent numbers (1/N: unbiased and consistent), by at least
/// 4 − 5σ with Owen-scrambled Sobol (its error may fall faster).
fn check_against(
    name: &str,
    w: &CompiledScene,
    s: &RenderSettings,
    m: &[[f64; 3]],
    v: &[[f64; 3]],
    n: u32,
    tol: f64,
) {
    for seq in [SampleSequence::Independent, SampleSequence::Sobol] {
        let mut s = s.clone();
        s.sequence = seq;
        check_sequence(&format!("{name} ({seq:?})"), w, &s, (m, v), n, tol);
    }
}

fn check_sequence(
    name: &str,
    w: &CompiledScene,
    s: &RenderSettings,
    (m, v): (&[[f64; 3]], &[[f64; 3]]),
    n: u32,
    tol: f64,
) {
    let mut sa = s.clone();
    sa.spp = n;
    sa.seed = 1;
    let a = render_bdpt(w, &sa, &BdptOptions::default());
    let mut sb = s.clone();
    sb.spp = 4 * n;
    sb.seed = 2;
    let b = render_bdpt(w, &sb, &BdptOptions::default());
    let (ea, sea, refp) = relmse(&a, m, v);
    let (eb, seb, _) = relmse(&b, m, v);
    let (ca, cb) = (ea - refp, eb - refp);
    let ratio = ca / cb;
    let sr = ratio * ((sea / ca).powi(2) + (seb / cb).powi(2)).sqrt();
    println!(
        "{name}: relMSE {n} spp {ea:.4e} ± {sea:.1e}, {} spp {eb:.4e} ± {seb:.1e}, reference part {refp:.2e}: ratio {ratio:.3} ± {sr:.3}",
        4 * n
    );
    if s.sequence == SampleSequence::Independent {
        assert!(
            (ratio - 4.0).abs() < 5.0 * sr,
            "{name}: the error does not fall like 1/N: ratio {ratio} ± {sr}"
        );
    } else {
        assert!(
            ratio > 4.0 - 5.0 * sr,
            "{name}: the error falls slower than 1/N: ratio {ratio} ± {sr}"
        );
    }
    let np = b.len() as f64;
    for c in 0..3 {
        let mi = b.iter().map(|p| p[c] as f64).sum::<f64>() / np;
        let mr = m.iter().map(|p| p[c]).sum::<f64>() / np;
        let rel = (mi - mr) / mr;
        println!("{name} channel {c}: mean {mi:.5} vs reference {mr:.5}: {rel:+.4}");
        assert!(
            rel.abs() < tol,
            "{name} channel {c}: mean {mi} vs {mr}: {rel:+.4}"
        );
    }
}

/// A reference image's per-pixel mean and variance of the mean.
type Reference = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The shared Mitsuba Cornell reference averaged down to 64² (mean, variance of the mean), or
/// None (with the skip message) without ../shared.
fn cornell_reference_64() -> Option<Reference> {
    let Some(dir) = shared_cornell() else {
        println!("SKIPPED: ../shared/data/cornell (Mitsuba reference) not found beside the repo");
        return None;
    };
    let (rw, rh, px) = read_image(&dir.join("cornell_box_ref.exr")).unwrap();
    assert_eq!((rw, rh), (512, 512));
    let var = read_npy_f32(&dir.join("cornell_box_ref_var.npy"));
    Some(downsample(&px, &var, 512, 8))
}

#[test]
fn cornell_matches_the_mitsuba_reference() {
    let Some((m, v)) = cornell_reference_64() else {
        return;
    };
    let (w, s) = scene("scenes/cornell.toml", 64, 64);
    // Mean bias < 0.5 % (the bound; the reference's own mean is known to ~0.05 %,
    // BDPT's 64² × 64 spp image mean to ~0.1 %).
    check_against("cornell", &w, &s, &m, &v, 16, 0.005);
}

#[test]
fn glass_scene_matches_its_reference() {
    let (rw, rh, px) = read_image(Path::new(&repo("tests/data/glass_ref_128.exr"))).unwrap();
    assert_eq!((rw, rh), (128, 128));
    let var = read_npy_f32(Path::new(&repo("tests/data/glass_ref_128_var.npy")));
    let (m, v) = downsample(&px, &var, 128, 2);
    let (w, s) = scene("scenes/glass.toml", 64, 64);
    check_against("glass", &w, &s, &m, &v, 16, 0.005);
}

#[test]
fn images_are_bit_identical_for_any_thread_count_tile_and_wave_size() {
    // The glass scene: delta chains, caustics through t = 1 splats, every strategy.
    for seq in [SampleSequence::Independent, SampleSequence::Sobol] {
        bit_identical(seq);
    }
}

fn bit_identical(seq: SampleSequence) {
    let (w, mut s) = scene("scenes/glass.toml", 40, 32);
    s.spp = 8;
    s.pass_spp = Some(4);
    s.sequence = seq;
    let base = {
        let mut s = s.clone();
        s.threads = Some(1);
        render_bdpt(&w, &s, &BdptOptions::default())
    };
    assert!(base.iter().any(|p| p[0] > 0.0));
    for (threads, tile, wave) in [(2, 16, 4096), (2, 7, 100), (1, 5, 33)] {
        let mut s = s.clone();
        s.threads = Some(threads);
        s.tile = tile;
        s.wave_paths = wave;
        let img = render_bdpt(&w, &s, &BdptOptions::default());
        assert!(
            img == base,
            "{seq:?}: {threads} threads, tile {tile}, wave {wave}: image differs"
        );
    }
}

#[test]
fn unsupported_scenes_are_refused_with_the_reason() {
    let (w, mut s) = scene("scenes/cornell.toml", 16, 16);
    s.spp = 1;
    s.filter = luch::scene::desc::Filter::Tent { radius: 1.0 };
    s.integrator = IntegratorKind::Bdpt;
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let e = match bdpt::render(&w, tracer.as_ref(), &s, None) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("a tent filter must be refused"),
    };
    assert!(
        e.contains("cornell.toml") && e.contains("box pixel filter"),
        "{e}"
    );
    let mut s2 = s.clone();
    s2.filter = luch::scene::desc::Filter::Box;
    s2.hide_emitters = true;
    let e = match bdpt::render(&w, tracer.as_ref(), &s2, None) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("hide_emitters must be refused"),
    };
    assert!(e.contains("hide_emitters"), "{e}");
}

/// The Sobol stream's pairs are (0, m, 2)-nets over a pixel's samples: 2^m samples of one
/// pixel put exactly one point in every elementary interval of area 2^-m, for the film
/// position and for a BSDF pair at a later vertex of either subpath; its 1-D numbers are
/// stratified the same way.
#[test]
fn the_sobol_stream_stratifies_each_pixels_samples() {
    use luch::kernels::simd::{Vu, LANES};
    use luch::wavefront::shade::bdpt::{
        SampleStream, SobolStream, StreamKey, SUB_CAMERA, SUB_LIGHT,
    };
    let m = LANES.trailing_zeros();
    let st = SobolStream;
    for (pixel, first) in [(0u32, 0u32), (12345, 0), (777, LANES as u32 * 3)] {
        let key = StreamKey {
            key: Vu::splat(luch::kernels::sobol::pixel_key(7, pixel)),
            index: Vu::new(std::array::from_fn(|i| first + i as u32)),
        };
        for (sub, vertex, dim) in [(SUB_CAMERA, 0, 0), (SUB_CAMERA, 3, 3), (SUB_LIGHT, 2, 3)] {
            let (x, y) = st.uniform2(key, sub, Vu::splat(vertex), dim);
            let (x, y) = (x.to_array(), y.to_array());
            for a in 0..=m {
                let (nx, ny) = (1usize << a, 1usize << (m - a));
                let mut seen = vec![0u32; nx * ny];
                for i in 0..LANES {
                    assert!((0.0..1.0).contains(&x[i]) && (0.0..1.0).contains(&y[i]));
                    let c = (x[i] * nx as f32) as usize + nx * (y[i] * ny as f32) as usize;
                    seen[c] += 1;
                }
                assert!(
                    seen.iter().all(|&k| k == 1),
                    "pixel {pixel}, samples {first}.., ({sub}, {vertex}, {dim}): {nx}x{ny} strata {seen:?}"
                );
            }
            let u = st.uniform(key, sub, Vu::splat(vertex), dim + 7).to_array();
            let mut seen = vec![0u32; LANES];
            for v in u {
                seen[(v * LANES as f32) as usize] += 1;
            }
            assert!(seen.iter().all(|&k| k == 1), "1-D: {seen:?}");
        }
    }
}

/// The per-pixel z-test (the path tracer's, tests/glass.rs and tests/cards.rs), with BDPT's
/// per-pixel variance taken between K independent renders: its film cannot give it (the
/// light-tracing splats land in pixels they were not sampled for, so `variance_of_mean` is
/// None). Per pixel of Cornell at 64² (the shared Mitsuba reference averaged 8 × 8), per
/// channel, t = (mean of K − reference) / √(s²/K + reference variance), s² the K renders'
/// sample variance: under "unbiased" t follows Student's t with K − 1 = 15 degrees of freedom
/// (the reference's own variance is < 3 % of s²/K), so E[t] = 0, E[t²] = ν/(ν − 2) = 1.154
/// and Var[t²] = 3ν²/((ν − 2)(ν − 4)) − E[t²]² = 3.39. Bounds: 5 standard errors of the
/// means over the 12,288 (pixel, channel) values, doubled for the channels' correlation
/// (channels of a pixel share their paths: 4,096 independent pixels, not 12,288), and the
/// share of |t| > 4 (P = 0.0012 for t₁₅) below 1 %.
#[test]
fn cornell_per_pixel_z_test_against_the_mitsuba_reference() {
    let Some((m, v)) = cornell_reference_64() else {
        return;
    };
    let (w, mut s) = scene("scenes/cornell.toml", 64, 64);
    s.spp = 16;
    const K: usize = 16;
    let renders: Vec<Vec<[f32; 3]>> = (0..K)
        .map(|k| {
            let mut s = s.clone();
            s.seed = 1000 + k as u64;
            render_bdpt(&w, &s, &BdptOptions::default())
        })
        .collect();
    let mut ts = Vec::with_capacity(m.len() * 3);
    for i in 0..m.len() {
        for c in 0..3 {
            let x: Vec<f64> = renders.iter().map(|r| r[i][c] as f64).collect();
            let mean = x.iter().sum::<f64>() / K as f64;
            let s2 = x.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (K - 1) as f64;
            let se2 = s2 / K as f64 + v[i][c];
            if se2 == 0.0 {
                // A pixel no light reaches (outside the box): both exactly black.
                assert!(
                    mean == 0.0 && m[i][c] == 0.0,
                    "pixel {i} channel {c}: {mean} against {}",
                    m[i][c]
                );
                continue;
            }
            ts.push((mean - m[i][c]) / se2.sqrt());
        }
    }
    let n = ts.len() as f64;
    let nu = (K - 1) as f64;
    let et2 = nu / (nu - 2.0);
    let vt2 = 3.0 * nu * nu / ((nu - 2.0) * (nu - 4.0)) - et2 * et2;
    let mean_t = ts.iter().sum::<f64>() / n;
    let mean_t2 = ts.iter().map(|t| t * t).sum::<f64>() / n;
    let far = ts.iter().filter(|t| t.abs() > 4.0).count() as f64 / n;
    let (bt, bt2) = (10.0 * (et2 / n).sqrt(), 10.0 * (vt2 / n).sqrt());
    println!(
        "BDPT Cornell per-pixel t: mean {mean_t:+.4} (bound ±{bt:.3}), mean t² {mean_t2:.4} \
         (expected {et2:.4} ± {bt2:.3}), |t| > 4: {:.3} %",
        100.0 * far
    );
    assert!(mean_t.abs() < bt, "mean t {mean_t}: biased");
    assert!(
        (mean_t2 - et2).abs() < bt2,
        "mean t² {mean_t2} against {et2}: the errors are not the renders' own noise"
    );
    assert!(
        far < 0.01,
        "{:.3} % of the values beyond |t| = 4",
        100.0 * far
    );
}

/// Integrators whose pixel sums are not per-pixel samples say so instead of giving a wrong
/// (zero or partial) variance: BDPT (splats), MLT (all splats) and SPPM (density estimates);
/// the path tracer's film gives it.
#[test]
fn films_without_per_pixel_samples_give_no_variance() {
    let (w, mut s) = scene("scenes/cornell.toml", 16, 16);
    s.spp = 4;
    for kind in [
        IntegratorKind::Path,
        IntegratorKind::Bdpt,
        IntegratorKind::Mlt,
        IntegratorKind::Sppm,
    ] {
        let mut s = s.clone();
        s.integrator = kind;
        let image = luch::render(&w, &s, None).unwrap();
        let var = image.variance_of_mean();
        assert_eq!(
            var.is_some(),
            kind == IntegratorKind::Path,
            "{kind:?}: variance {}",
            if var.is_some() { "given" } else { "withheld" }
        );
        if let Some(v) = var {
            assert!(v.iter().any(|p| p[0] > 0.0));
        }
    }
}

/// The first-hit split (`LevelParams::split_lanes`): on the caustic scene, pixel (27, 25) of
/// the 128×96 film sees the lamp reflected in the glass sphere (camera → glass → lamp, a path
/// only s = 0 reaches). Picking one lobe, a camera sample finds the reflection with
/// probability F (a few per cent at that angle); split, every sample meeting the sphere there
/// follows it, weighted F: the same mean, and a per-sample variance about F times the
/// picked one's (with c the share of the pixel's samples whose ray meets the sphere where it
/// mirrors the lamp, a picked sample finds radiance L with probability F·c, a split one F·L
/// with probability c: variances ≈ F·c·L² and F²·c·L²). At 512 spp a picked render finds
/// the reflection about once (each find adds 59 to the pixel), a split one about twenty
/// times (each adds F·59 ≈ 3.3: F ≈ 0.056). Both share a variance the split does not touch
/// (the pixel's other light, e.g. the lamp seen through the glass: about 230 of the split's
/// 450), so the ratio of the variances is ≈ (3,700 + 230) / (220 + 230) ≈ 8.7 rather than
/// 1/F; measured 8.4 (split 65.0 ± 1.9, picked 64.9 ± 5.4). Asserted over 128 seeds each:
/// the means agree within 4 standard errors, and the split's variance is below 1/2.5 of the
/// picked one's (128 seeds estimate the ratio to about ±25 %).
#[test]
fn the_first_hit_split_keeps_the_mean_and_cuts_the_variance_of_light_seen_in_glass() {
    let (w, mut s) = scene("scenes/caustic.toml", 128, 96);
    s.crop = Some(luch::scene::desc::Crop {
        x: 24,
        y: 22,
        width: 8,
        height: 8,
    });
    s.spp = 512;
    s.sequence = SampleSequence::Independent;
    let glint = 3 * 8 + 3;
    let seeds = 128;
    let mut stats = Vec::new();
    for pick_first_lobe in [false, true] {
        let opts = BdptOptions {
            pick_first_lobe,
            ..BdptOptions::default()
        };
        let vals: Vec<f64> = (0..seeds)
            .map(|k| {
                let mut s = s.clone();
                s.seed = 100 + k;
                let img = render_bdpt(&w, &s, &opts);
                img[glint][1] as f64
            })
            .collect();
        let m = vals.iter().sum::<f64>() / seeds as f64;
        let var = vals.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (seeds - 1) as f64;
        println!("pick_first_lobe {pick_first_lobe}: glint {m:.3}, variance {var:.3e}");
        stats.push((m, var));
    }
    let ((ms, vs), (mp, vp)) = (stats[0], stats[1]);
    let se = ((vs + vp) / seeds as f64).sqrt();
    assert!(
        (ms - mp).abs() < 4.0 * se,
        "split mean {ms} against picked {mp} (± {se})"
    );
    assert!(ms > 1.0, "the glint is missing: {ms}");
    assert!(
        vs < vp / 2.5,
        "the split's variance {vs:.3e} is not below 1/2.5 of the picked one's {vp:.3e}"
    );
}
