//! Alpha masks (issue 14, item 5; src/accel/alpha.rs): the any-hit alpha test inside
//! traversal, for closest-hit and shadow rays, in every engine.
//!
//! - A fully transparent mask renders bit for bit as if the object were absent.
//! - A constant 50 % mask stops half the rays (traversal, camera rays and shadow rays in a
//!   render), within 5 standard deviations of a Bernoulli(½) mean.
//! - Two stacked 50 % quads: the first stops ½, the second ¼ (traversal continues past a
//!   rejected hit).
//! - A binary texture mask hit by a grid of rays stops exactly the closed-form count.
//! - Packet, single-ray and brute-force engines take the same decision for the same ray.

use luch::accel::tracer::{make_tracer, BvhTracer, Tracer, TracerKind};
use luch::accel::{Traversal, TriTest};
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::compiled::CompiledScene;
use std::path::PathBuf;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-alpha-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn load(name: &str, toml: &str) -> (CompiledScene, luch::RenderSettings) {
    let file = scratch(name).join("scene.toml");
    std::fs::write(&file, toml).unwrap();
    luch::load_scene(file.to_str().unwrap()).unwrap()
}

const HEAD: &str = "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
                    [film]\nwidth = 8\nheight = 8\n\n";

/// A quad z = `z`, |x|, |y| ≤ 1, of material `m`.
fn quad(m: &str, z: f64) -> String {
    format!(
        "[[shapes]]\ntype = \"quad\"\nmaterial = \"{m}\"\n\
         corner = [-1, -1, {z}]\nedge1 = [2, 0, 0]\nedge2 = [0, 2, 0]\n\n"
    )
}

/// Every engine the renderer can pick, with its traversal modes.
fn engines(world: &CompiledScene) -> Vec<(String, Box<dyn Tracer>)> {
    let mut v: Vec<(String, Box<dyn Tracer>)> = Vec::new();
    for test in [TriTest::Fast, TriTest::Watertight] {
        for mode in Traversal::ALL {
            let mut t = BvhTracer::new(world, test).unwrap();
            t.traversal = mode;
            v.push((format!("bvh {test:?} {}", mode.name()), Box::new(t)));
        }
    }
    let (soup, _) = make_tracer(world, TracerKind::Soup).unwrap();
    v.push(("soup".into(), soup));
    v
}

/// Small deterministic generator (SplitMix64) for the rays.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` rays from z = 2 going down through |x|, |y| < 0.9 at z = 0, directions tilted a little
/// (coherent groups: the packet path runs for them).
fn down_rays(n: usize, seed: u64) -> RayQueue {
    let mut rng = Rng(seed);
    let mut q = RayQueue::with_capacity(n);
    for _ in 0..n {
        let (x, y) = (rng.next() * 1.8 - 0.9, rng.next() * 1.8 - 0.9);
        let (dx, dy) = (rng.next() * 0.02 - 0.01, rng.next() * 0.02 - 0.01);
        let o = [x as f32, y as f32, 2.0];
        q.push(o, [dx as f32, dy as f32, -1.0], 0.0, f32::INFINITY, 0);
    }
    q
}

fn trace(t: &dyn Tracer, q: &RayQueue) -> (HitQueue, Vec<u8>) {
    let mut hits = HitQueue::default();
    t.intersect_closest(q, &mut hits);
    let mut occ = vec![0u8; q.len() + 64];
    t.occluded(q, &mut occ);
    occ.truncate(q.len());
    (hits, occ)
}

/// |fraction − p| within 5σ of a Bernoulli(p) mean over n draws.
fn assert_fraction(what: &str, k: usize, n: usize, p: f64) {
    let f = k as f64 / n as f64;
    let bound = 5.0 * (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (f - p).abs() <= bound,
        "{what}: {k}/{n} = {f}, expected {p} ± {bound}"
    );
}

#[test]
fn constant_half_masks_stop_half_and_traversal_continues_past_them() {
    // Two stacked quads of opacity ½ over an opaque floor: the first stops ½ of the rays,
    // the second ½ of the rest (¼), the floor the last ¼; an any-hit ray is blocked by one of
    // the quads with probability ¾ when its tmax ends above the floor.
    let toml = format!(
        "{HEAD}[materials.leaf]\ntype = \"diffuse\"\nreflectance = 0.5\nopacity = 0.5\n\n\
         [materials.floor]\ntype = \"diffuse\"\nreflectance = 0.5\n\n{}{}{}",
        quad("leaf", 1.0),
        quad("leaf", 0.5),
        quad("floor", 0.0)
    );
    let (world, _) = load("half", &toml);
    let n = 20_000;
    let q = down_rays(n, 7);
    let mut short = down_rays(n, 7);
    for t in short.tmax.iter_mut().take(n) {
        *t = 1.9; // ends at z ≈ 0.1, above the floor
    }
    let mut reference: Option<(HitQueue, Vec<u8>)> = None;
    for (name, t) in engines(&world) {
        let (hits, _) = trace(t.as_ref(), &q);
        let (_, occ) = trace(t.as_ref(), &short);
        let count = |p: &[u32]| (0..n).filter(|&i| p.contains(&hits.prim[i])).count();
        // Triangles 0, 1: the upper quad; 2, 3 the lower; 4, 5 the floor.
        assert_fraction(&format!("{name}: upper"), count(&[0, 1]), n, 0.5);
        assert_fraction(&format!("{name}: lower"), count(&[2, 3]), n, 0.25);
        assert_fraction(&format!("{name}: floor"), count(&[4, 5]), n, 0.25);
        assert_eq!(
            count(&[NO_HIT]),
            0,
            "{name}: every ray ends on the floor at least"
        );
        let blocked = occ.iter().filter(|&&o| o == 1).count();
        assert_fraction(&format!("{name}: shadow"), blocked, n, 0.75);
        // Every engine takes the same decision for the same ray (the decision depends only
        // on the ray and the primitive; no ray here is near an edge).
        match &reference {
            None => reference = Some((hits, occ)),
            Some((h0, o0)) => {
                let same_prim = (0..n).filter(|&i| h0.prim[i] == hits.prim[i]).count();
                assert_eq!(
                    same_prim, n,
                    "{name}: hit primitives differ from the first engine"
                );
                assert_eq!(&occ, o0, "{name}: occlusion differs from the first engine");
            }
        }
    }
}

#[test]
fn binary_texture_mask_stops_the_closed_form_count() {
    // A 4×4 nearest-filtered raw mask, 5 opaque texels of 16; a 64×64 grid of vertical
    // rays, 16×16 per texel (none on a texel edge or the quad's diagonal): exactly 5·256 rays
    // stop on the quad, the rest reach the floor.
    let dir = scratch("binary");
    let opaque = [(0, 0), (3, 0), (1, 1), (2, 2), (1, 3)];
    let img = image::GrayImage::from_fn(4, 4, |x, y| {
        image::Luma([if opaque.contains(&(x, y)) { 255 } else { 0 }])
    });
    img.save(dir.join("mask.png")).unwrap();
    let toml = format!(
        "{HEAD}[materials.leaf]\ntype = \"diffuse\"\nreflectance = 0.5\n\
         opacity = {{ image = \"mask.png\", raw = true, filter = \"nearest\" }}\n\n\
         [materials.floor]\ntype = \"diffuse\"\nreflectance = 0.5\n\n{}{}",
        quad("leaf", 0.5),
        quad("floor", 0.0)
    );
    let file = dir.join("scene.toml");
    std::fs::write(&file, toml).unwrap();
    let (world, _) = luch::load_scene(file.to_str().unwrap()).unwrap();
    let mut q = RayQueue::with_capacity(64 * 64);
    let mut want = vec![false; 64 * 64];
    for j in 0..64 {
        for i in 0..64 {
            let u = (i as f64 + 0.5) / 64.0;
            let v = (j as f64 + 0.37) / 64.0;
            // corner (−1, −1) → (0, 0), edge1 = +x → u, edge2 = +y → v; texel row 0 at v = 0.
            let (x, y) = (-1.0 + 2.0 * u, -1.0 + 2.0 * v);
            q.push(
                [x as f32, y as f32, 2.0],
                [0.0, 0.0, -1.0],
                0.0,
                f32::INFINITY,
                0,
            );
            want[j * 64 + i] = opaque.contains(&((i / 16) as u32, (j / 16) as u32));
        }
    }
    for (name, t) in engines(&world) {
        let (hits, occ) = trace(t.as_ref(), &q);
        for k in 0..64 * 64 {
            let on_quad = hits.prim[k] < 2;
            assert_eq!(on_quad, want[k], "{name}: ray {k}");
            assert!(
                on_quad || hits.prim[k] < 4,
                "{name}: ray {k} missed the floor"
            );
            assert_eq!(occ[k], 1, "{name}: ray {k} reaches the floor at least");
        }
        assert_eq!(want.iter().filter(|&&w| w).count(), 5 * 256);
    }
}

fn render_mean(name: &str, toml: &str, spp: u32) -> (Vec<[f32; 3]>, f64) {
    let (world, mut settings) = load(name, toml);
    settings.spp = spp;
    let image = luch::render(&world, &settings, None).unwrap();
    let m = image.film().mean();
    let avg = m.iter().map(|p| p[0] as f64).sum::<f64>() / m.len() as f64;
    (m, avg)
}

#[test]
fn transparent_mask_renders_as_if_absent() {
    // A lit floor seen through a fully transparent quad (and with the quad removed): the
    // images are bit-identical (the quad is last, so the floor's primitive ids are kept).
    let base = format!(
        "{HEAD}[integrator]\nmax_depth = 4\n\n\
         [materials.floor]\ntype = \"diffuse\"\nreflectance = 0.7\n\n\
         [materials.ghost]\ntype = \"diffuse\"\nreflectance = 0.9\nopacity = 0\n\n\
         [[lights]]\ntype = \"point\"\nposition = [0.3, 0.2, 2]\nintensity = [5, 5, 5]\n\n{}",
        quad("floor", 0.0)
    );
    let with = format!("{base}{}", quad("ghost", 1.0));
    let (a, _) = render_mean("absent", &base, 4);
    let (b, _) = render_mean("ghost", &with, 4);
    assert!(a.iter().any(|p| p[0] > 0.0));
    let bits = |v: &[[f32; 3]]| v.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a), bits(&b));
}

#[test]
fn half_mask_transmits_half_of_camera_and_shadow_rays() {
    // Camera rays: a black quad of opacity ½ filling the view before a white background;
    // each sample is 1 (passed) or 0 (stopped), so the image mean is ½ within 5σ, σ =
    // ½/√(pixels·spp).
    let spp = 16;
    let cam = format!(
        "{HEAD}[background]\ncolor = [1, 1, 1]\n\n\
         [materials.black]\ntype = \"diffuse\"\nreflectance = 0\nopacity = 0.5\n\n\
         [[shapes]]\ntype = \"quad\"\nmaterial = \"black\"\n\
         corner = [-5, -5, 0]\nedge1 = [10, 0, 0]\nedge2 = [0, 10, 0]\n\n"
    );
    let (_, avg) = render_mean("cam", &cam, spp);
    assert_fraction_f("camera rays", avg, 64 * spp as usize, 0.5);
    // Shadow rays: a floor lit by a point light above a black quad of opacity ½ (behind the
    // camera, so no camera ray meets it; bounces end on it or the black background). Each
    // sample of a pixel is its unshadowed value times Bernoulli(½): the ratio to the render
    // without the quad is ½ within 5σ of the per-sample mean.
    let shadow = |occluder: &str| {
        format!(
            "[camera]\neye = [0, 0, 1]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
             [film]\nwidth = 8\nheight = 8\n\n[background]\ncolor = [0, 0, 0]\n\n\
             [materials.floor]\ntype = \"diffuse\"\nreflectance = 0.5\n\n\
             [materials.black]\ntype = \"diffuse\"\nreflectance = 0\nopacity = 0.5\n\n\
             [[lights]]\ntype = \"point\"\nposition = [0, 0, 3]\nintensity = [5, 5, 5]\n\n\
             [[shapes]]\ntype = \"quad\"\nmaterial = \"floor\"\n\
             corner = [-3, -3, 0]\nedge1 = [6, 0, 0]\nedge2 = [0, 6, 0]\n\n{occluder}"
        )
    };
    let occluder = "[[shapes]]\ntype = \"quad\"\nmaterial = \"black\"\n\
                    corner = [-5, -5, 2]\nedge1 = [10, 0, 0]\nedge2 = [0, 10, 0]\n\n";
    let (lit, _) = render_mean("lit", &shadow(""), spp);
    let (half, _) = render_mean("shadowed", &shadow(occluder), spp);
    // Per pixel, the unshadowed image is exact up to its own (tiny) pixel-filter noise:
    // compare the sums, weighting each pixel by its unshadowed value.
    let s_lit: f64 = lit.iter().map(|p| p[0] as f64).sum();
    let s_half: f64 = half.iter().map(|p| p[0] as f64).sum();
    let ratio = s_half / s_lit;
    assert_fraction_f("shadow rays", ratio, 64 * spp as usize, 0.5);
}

/// A mean `f` of n Bernoulli(p) draws (scaled to [0, 1]) within 5σ of p.
fn assert_fraction_f(what: &str, f: f64, n: usize, p: f64) {
    let bound = 5.0 * (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (f - p).abs() <= bound,
        "{what}: {f}, expected {p} ± {bound}"
    );
}

#[test]
fn bad_opacity_is_an_error_naming_the_key() {
    let toml = format!(
        "{HEAD}[materials.leaf]\ntype = \"diffuse\"\nreflectance = 0.5\nopacity = 1.5\n\n{}",
        quad("leaf", 0.0)
    );
    let file = scratch("bad").join("scene.toml");
    std::fs::write(&file, &toml).unwrap();
    let e = luch::load_scene(file.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(e.contains("materials.leaf.opacity"), "{e}");
    let toml = toml.replace(
        "opacity = 1.5",
        "opacity = { image = \"missing.png\", raw = true }",
    );
    std::fs::write(&file, &toml).unwrap();
    let e = luch::load_scene(file.to_str().unwrap())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("materials.leaf.opacity") && e.contains("missing.png"),
        "{e}"
    );
    // A masked analytic shape is refused, naming it.
    let toml = format!(
        "{HEAD}[materials.leaf]\ntype = \"diffuse\"\nreflectance = 0.5\nopacity = 0.5\n\n\
         [[shapes]]\ntype = \"sphere\"\nname = \"ball\"\nmaterial = \"leaf\"\n\
         center = [0, 0, 0]\nradius = 1\n"
    );
    std::fs::write(&file, &toml).unwrap();
    let r = luch::load_scene(file.to_str().unwrap()).and_then(|(w, s)| {
        luch::render(&w, &s, None)?;
        Ok(())
    });
    let e = r.unwrap_err().to_string();
    assert!(
        e.contains("ball") && e.contains("triangle meshes only"),
        "{e}"
    );
}
