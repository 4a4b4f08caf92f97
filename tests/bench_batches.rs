//! `luch bench`'s ray batches (`integrator::batches`) are the renderer's rays: the render
//! camera framing the mesh, the camera stage's pixel-centre rays in LANES-pixel tiles, the
//! path tracer's first diffuse bounce (kernels' cosine sampling keyed by (seed, pixel, sample,
//! bounce, dimension), its spawn offset) and shadow rays toward the bench light from where the
//! renderer would sample it; and the ray files `--dump-rays` writes. For a scene file
//! (`scene_batches`): its own camera and film, the shading stage's bounce and light sample on the
//! scene made two-sided diffuse, through the accelerator with its analytic shapes, and
//! `luch bench SCENE.toml|SCENE.xml` reporting those batches.

use glam::Vec3;
use luch::accel::tracer::analytic_set;
use luch::accel::{BuildOptions, Bvh, Traversal};
use luch::film::tile_shape;
use luch::integrator::batches::{
    bench_camera, bench_light, diffuse_scene, make_batches, primary_rays, scene_batches,
    write_rays, Batches, BENCH_FOV_Y_DEG, BENCH_SEED, BENCH_VIEW_FROM,
};
use luch::kernels::offset::offset_ray_origin;
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::compiled::{CompiledScene, LightKind};
use luch::scene::format::load_scene_file;
use luch::scene::{load_mesh, Camera, Mesh};
use luch::wavefront::generate::seed_word;
use luch::wavefront::shade::{DIM_BSDF_U, DIM_BSDF_V};
use luch_kernels::lanes::V3;
use luch_kernels::rng::uniform;
use luch_kernels::sampling::{cosine_hemisphere, local_to_world, onb};
use luch_kernels::simd::{Vf, LANES};

fn v(a: [f32; 3]) -> Vec3 {
    Vec3::from(a)
}

fn ray(q: &RayQueue, i: usize) -> (Vec3, Vec3) {
    (
        Vec3::new(q.ox[i], q.oy[i], q.oz[i]),
        Vec3::new(q.dx[i], q.dy[i], q.dz[i]),
    )
}

fn lane0(a: &V3) -> [f32; 3] {
    [a.x.to_array()[0], a.y.to_array()[0], a.z.to_array()[0]]
}

fn built(spec: &str) -> (Mesh, Bvh) {
    let mesh = load_mesh(spec).expect("built-in mesh");
    let (bvh, _) = Bvh::build(
        &mesh.positions,
        &mesh.triangles,
        |i| !mesh.is_degenerate(i),
        &BuildOptions::default(),
    );
    (mesh, bvh)
}

/// The geometric normal of a hit triangle as the renderer's world has it (f64, rounded), turned
/// to face the ray direction `d`.
fn facing_normal(mesh: &Mesh, prim: u32, d: Vec3) -> Vec3 {
    let [a, b, c] = mesh.triangles[prim as usize].map(|j| v(mesh.positions[j as usize]).as_dvec3());
    let n = (b - a).cross(c - a);
    let n = (n / n.dot(n).sqrt()).as_vec3();
    if d.dot(n) < 0.0 {
        n
    } else {
        -n
    }
}

#[test]
fn framing_looks_at_the_box_centre_and_fits_its_bounding_sphere() {
    let (lo, hi, from) = ([-1.0; 3], [3.0; 3], [0.3, 0.5, 1.0]);
    let c = Camera::framing(lo, hi, from, 45.0);
    let centre = Vec3::splat(1.0);
    let radius = 12f32.sqrt();
    let half = 22.5f32.to_radians();
    let eye = v(c.eye);
    // Distance: the bounding sphere (radius √12) fills the half angle with a 5 % margin.
    let want = radius * 1.05 / half.sin();
    assert!(((eye - centre).length() - want).abs() <= 1e-5 * want);
    let dir = v(from).normalize();
    assert!((v(c.forward) + dir).length() < 1e-6, "{:?}", c.forward);
    assert!((c.tan_half_fov - half.tan()).abs() < 1e-6);
    assert!(v(c.up).y > 0.0 && v(c.right).dot(v(c.up)).abs() < 1e-6);
    // The ray through the centre pixel of an odd-sized image goes through the box centre.
    let (w, h) = (37, 21);
    let q = primary_rays(&c, w, h);
    let i = (0..q.len()).find(|&i| q.path[i] == 10 * w + 18).unwrap();
    let (o, d) = ray(&q, i);
    assert!(d.dot((centre - o).normalize()) > 1.0 - 1e-6, "{d:?}");
    // Every corner of the box is inside the image (|NDC| < 1 on both axes).
    let t = c.tan_half_fov;
    let aspect = w as f32 / h as f32;
    for k in 0..8 {
        let p = Vec3::new(
            [lo[0], hi[0]][k & 1],
            [lo[1], hi[1]][(k >> 1) & 1],
            [lo[2], hi[2]][k >> 2],
        );
        let r = p - eye;
        let z = r.dot(v(c.forward));
        let (x, y) = (r.dot(v(c.right)) / z / (t * aspect), r.dot(v(c.up)) / z / t);
        assert!(x.abs() < 1.0 && y.abs() < 1.0, "corner {p} at ({x}, {y})");
    }
    // Straight down +y: +z is up; an empty box frames the unit sphere at the origin.
    let c = Camera::framing(lo, hi, [0.0, 2.0, 0.0], 45.0);
    assert!(c.right.iter().chain(&c.up).all(|x| x.is_finite()));
    assert!((v(c.forward) + Vec3::Y).length() < 1e-6 && v(c.up).dot(Vec3::Z) > 0.999);
    let c = Camera::framing([f32::INFINITY; 3], [f32::NEG_INFINITY; 3], from, 45.0);
    assert!((v(c.eye).length() - 1.05 / half.sin()).abs() < 1e-5);
}

#[test]
fn primary_rays_are_pixel_centres_in_tiles_of_lanes_pixels() {
    let (tw, th) = tile_shape();
    assert_eq!((tw * th) as usize, LANES);
    let c = Camera::framing([-1.0; 3], [3.0; 3], [0.3, 0.5, 1.0], 50.0);
    for (w, h) in [(37, 21), (16, 8), (1, 1)] {
        let q = primary_rays(&c, w, h);
        assert_eq!(q.len(), (w * h) as usize);
        let mut seen = vec![false; (w * h) as usize];
        for i in 0..q.len() {
            let p = q.path[i];
            assert!(!seen[p as usize], "pixel {p} twice");
            seen[p as usize] = true;
            // The pinhole model of generate_camera_rays at the pixel centre.
            let (x, y) = ((p % w) as f32 + 0.5, (p / w) as f32 + 0.5);
            let (t, a) = (c.tan_half_fov, w as f32 / h as f32);
            let want = (v(c.forward)
                + v(c.right) * ((2.0 * x / w as f32 - 1.0) * a * t)
                + v(c.up) * ((1.0 - 2.0 * y / h as f32) * t))
                .normalize();
            let (o, d) = ray(&q, i);
            assert_eq!(o, v(c.eye));
            assert!((d - want).length() < 1e-6, "pixel {p}: {d} vs {want}");
            assert!((q.tmin[i], q.tmax[i]) == (0.0, f32::INFINITY));
        }
        assert!(seen.iter().all(|&s| s), "{w}x{h}");
        // Tile-aligned images: each LANES group of the queue is one tw × th tile.
        if w % tw == 0 && h % th == 0 {
            for g in q.path[..q.len()].chunks(LANES) {
                let (x0, y0) = (g[0] % w, g[0] / w);
                assert!(x0 % tw == 0 && y0 % th == 0);
                assert!(g.iter().all(|&p| p % w - x0 < tw && p / w - y0 < th));
            }
        }
    }
}

/// The primary hits of `b` (traced again: the batches keep only rays).
fn primary_hits(bvh: &Bvh, b: &Batches) -> HitQueue {
    let mut hits = HitQueue::default();
    bvh.intersect(&b.primary, &mut hits, Traversal::Auto);
    hits
}

#[test]
fn diffuse_rays_are_the_path_tracers_first_bounce() {
    let (mesh, bvh) = built("builtin:sphere");
    let (w, h) = (96, 64);
    let b = make_batches(&mesh, &bvh, w, h);
    let cam = bench_camera(&mesh);
    let (lo, hi) = mesh.bounds();
    assert_eq!(
        cam,
        Camera::framing(lo, hi, BENCH_VIEW_FROM, BENCH_FOV_Y_DEG)
    );
    // The primary batch is the camera's.
    let q = primary_rays(&cam, w, h);
    for (a, b) in [
        (&q.ox, &b.primary.ox),
        (&q.dx, &b.primary.dx),
        (&q.dy, &b.primary.dy),
        (&q.dz, &b.primary.dz),
    ] {
        assert_eq!(a[..q.len()], b[..q.len()]);
    }
    let hits = primary_hits(&bvh, &b);
    let hit_rows: Vec<usize> = (0..q.len()).filter(|&i| hits.prim[i] != NO_HIT).collect();
    // The unit sphere seen from 1.05·√3 / sin(22.5°) = 4.75 subtends 12.2° of the 22.5° half
    // field: π (tan 12.2° / tan 22.5°)² / (4 · 1.5) = 14 % of a 3:2 image.
    let frac = hit_rows.len() as f64 / q.len() as f64;
    assert!((0.12..0.16).contains(&frac), "{frac}");
    // One diffuse ray per hit, in primary order (a sample is rejected only at the exact rim of
    // the disk: probability 2^-24 per ray).
    assert_eq!(b.diffuse.len(), hit_rows.len());
    let seed = seed_word(BENCH_SEED);
    let mut sum_cos = 0.0f64;
    for (j, &i) in hit_rows.iter().enumerate() {
        let pix = b.primary.path[i];
        assert_eq!(b.diffuse.path[j], pix);
        let (o, d) = ray(&b.primary, i);
        let n = facing_normal(&mesh, hits.prim[i], d);
        // The renderer's spawn origin: its scale-aware offset of o + t·d along the normal.
        let p = V3::splat(d.into()).mul_add(Vf::splat(hits.t[i]), V3::splat(o.into()));
        let po = lane0(&offset_ray_origin(p, V3::splat(n.into())));
        let (od, dd) = ray(&b.diffuse, j);
        assert_eq!(od, v(po), "pixel {pix}");
        assert!(
            (od - v(lane0(&p))).dot(n) > 0.0,
            "pixel {pix}: origin behind the surface"
        );
        // Its random numbers: the scalar hash of (seed, pixel, sample 0, bounce 1, dimension).
        let u1 = uniform(seed, pix, 0, 1, DIM_BSDF_U);
        let u2 = uniform(seed, pix, 0, 1, DIM_BSDF_V);
        let (local, _) = cosine_hemisphere(Vf::splat(u1), Vf::splat(u2));
        let nn = V3::splat(n.into());
        let (t1, t2) = onb(&nn);
        assert_eq!(
            dd,
            v(lane0(&local_to_world(&local, &t1, &t2, &nn))),
            "pixel {pix}"
        );
        assert!((dd.length() - 1.0).abs() < 1e-5);
        let cos = dd.dot(n);
        assert!(cos > 0.0, "pixel {pix}: diffuse ray below the surface");
        sum_cos += cos as f64;
        assert!((b.diffuse.tmin[j], b.diffuse.tmax[j]) == (0.0, f32::INFINITY));
    }
    // Cosine-distributed: E[cos θ] = 2/3, Var = 1/2 − 4/9 = 1/18; five standard errors.
    let m = hit_rows.len() as f64;
    let mean = sum_cos / m;
    assert!(
        (mean - 2.0 / 3.0).abs() < 5.0 * (1.0f64 / 18.0).sqrt() / m.sqrt(),
        "mean cos {mean}"
    );
}

#[test]
fn shadow_rays_go_to_the_light_from_the_lit_side() {
    let (mesh, bvh) = built("builtin:sphere");
    let b = make_batches(&mesh, &bvh, 96, 64);
    let hits = primary_hits(&bvh, &b);
    let light = v(bench_light(&mesh));
    let (lo, hi) = mesh.bounds();
    let (centre, radius) = ((v(lo) + v(hi)) * 0.5, (v(hi) - v(lo)).length() * 0.5);
    assert!((light - centre - Vec3::new(0.3, 2.5, 0.2) * radius).length() < 1e-5 * radius);
    let (mut j, mut lit, mut unlit) = (0, 0, 0);
    for i in 0..b.primary.len() {
        if hits.prim[i] == NO_HIT {
            continue;
        }
        let (o, d) = ray(&b.primary, i);
        let n = facing_normal(&mesh, hits.prim[i], d);
        let p = o + d * hits.t[i];
        let side = n.dot(light - p);
        let has = j < b.shadow.len() && b.shadow.path[j] == b.primary.path[i];
        // Away from the terminator (where rounding may decide either way) the light is
        // sampled exactly where it is in front of the surface.
        if side.abs() > 1e-4 * radius {
            assert_eq!(has, side > 0.0, "pixel {}: side {side}", b.primary.path[i]);
        }
        if !has {
            unlit += 1;
            continue;
        }
        lit += 1;
        let (os, ds) = ray(&b.shadow, j);
        // The diffuse ray of the same hit leaves from the same origin.
        let k = (0..b.diffuse.len())
            .find(|&k| b.diffuse.path[k] == b.shadow.path[j])
            .unwrap();
        assert_eq!(os, ray(&b.diffuse, k).0);
        assert!((ds.length() - 1.0).abs() < 1e-5);
        assert!((os + ds * b.shadow.tmax[j] - light).length() < 1e-4 * radius);
        assert_eq!(b.shadow.tmin[j], 0.0);
        j += 1;
    }
    assert_eq!(j, b.shadow.len(), "shadow rays out of primary order");
    assert!(lit > 0 && unlit > 0, "lit {lit}, unlit {unlit}");
}

#[test]
fn batches_are_deterministic_across_thread_counts() {
    let (mesh, bvh) = built("builtin:knot");
    let make = |threads| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| make_batches(&mesh, &bvh, 64, 48))
    };
    let (a, b) = (make(1), make(2));
    for (x, y) in [
        (&a.primary, &b.primary),
        (&a.diffuse, &b.diffuse),
        (&a.shadow, &b.shadow),
    ] {
        assert_eq!(x.len(), y.len());
        let n = x.len();
        for (c, d) in [
            (&x.ox, &y.ox),
            (&x.oy, &y.oy),
            (&x.oz, &y.oz),
            (&x.dx, &y.dx),
            (&x.dy, &y.dy),
            (&x.dz, &y.dz),
            (&x.tmax, &y.tmax),
        ] {
            assert!(c[..n]
                .iter()
                .zip(&d[..n])
                .all(|(p, q)| p.to_bits() == q.to_bits()));
        }
        assert_eq!(x.path[..n], y.path[..n]);
    }
}

#[test]
fn ray_files_hold_origin_direction_and_interval() {
    let (mesh, bvh) = built("builtin:sphere");
    let b = make_batches(&mesh, &bvh, 32, 24);
    let dir = std::env::temp_dir().join(format!("luch-bench-batches-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("shadow.npy");
    write_rays(&path, &b.shadow).unwrap();
    let (rows, n) = luch::io::npy::read_f32_matrix(&path, 8).unwrap();
    std::fs::remove_dir_all(&dir).ok();
    let q = &b.shadow;
    assert_eq!(n, q.len());
    for i in 0..n {
        let want = [
            q.ox[i], q.oy[i], q.oz[i], q.dx[i], q.dy[i], q.dz[i], q.tmin[i], q.tmax[i],
        ];
        assert_eq!(rows[i * 8..i * 8 + 8], want, "row {i}");
    }
}

// ---------------------------------------------------------------------------------------------
// Scene files (issue 21 item 4): the scene's camera, film and lights, its full accelerator.

/// A scene as `luch bench` benchmarks it: its file, the diffuse world and the accelerator over
/// its triangles and analytic shapes.
fn scene(spec: &str) -> (luch::scene::desc::SceneFile, CompiledScene, Bvh) {
    let file = load_scene_file(spec).unwrap();
    let world = CompiledScene::from_desc(&diffuse_scene(&file.scene)).unwrap();
    let set = analytic_set(&world).unwrap();
    let (bvh, _) = Bvh::build_scene(
        &world.positions,
        &world.triangles,
        |_| true,
        &set,
        &BuildOptions::default(),
    );
    (file, world, bvh)
}

/// Whether `p` lies on one of the world's emissive triangles (within `tol` of its plane and
/// inside its edges by `tol`).
fn on_triangle_light(w: &CompiledScene, p: Vec3, tol: f32) -> bool {
    w.lights.iter().any(|l| match l.kind {
        LightKind::Triangle { prim } => {
            let k = prim as usize;
            let (a, e1, e2, n) = (v(w.p0[k]), v(w.e1[k]), v(w.e2[k]), v(w.normal[k]));
            let q = p - a;
            if n.dot(q).abs() > tol {
                return false;
            }
            // Barycentrics of q in the plane (e1, e2).
            let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
            let (q1, q2) = (q.dot(e1), q.dot(e2));
            let det = d11 * d22 - d12 * d12;
            let (b1, b2) = ((d22 * q1 - d12 * q2) / det, (d11 * q2 - d12 * q1) / det);
            let slack = tol / e1.length().min(e2.length());
            b1 >= -slack && b2 >= -slack && b1 + b2 <= 1.0 + slack
        }
        _ => false,
    })
}

/// What every scene's batches satisfy: primary = one ray per pixel of the film, every pixel
/// once; one diffuse bounce per primary hit (every surface is a two-sided Lambertian), in
/// primary order, from next to the hit point, on the camera's side of a hit triangle; shadow
/// rays are the renderer's segments (tmin 0, tmax 1) from the same origin as the same pixel's
/// bounce, in primary order.
fn check_scene_batches(w: &CompiledScene, bvh: &Bvh, b: &Batches, width: u32, height: u32) {
    let n = (width * height) as usize;
    assert_eq!(b.primary.len(), n);
    let mut pixels = b.primary.path[..n].to_vec();
    pixels.sort_unstable();
    assert!(pixels.iter().copied().eq(0..n as u32), "every pixel once");
    let hits = primary_hits(bvh, b);
    let hit: Vec<usize> = (0..n).filter(|&i| hits.prim[i] != NO_HIT).collect();
    assert!(!hit.is_empty());
    assert_eq!(b.diffuse.len(), hit.len(), "one bounce per primary hit");
    for (k, &i) in hit.iter().enumerate() {
        assert_eq!(b.diffuse.path[k], b.primary.path[i], "primary order");
        let (o, d) = ray(&b.diffuse, k);
        let (po, pd) = ray(&b.primary, i);
        assert!((d.length() - 1.0).abs() < 1e-5);
        let p = po + pd * hits.t[i];
        assert!((o - p).length() <= 1e-3 * (1.0 + p.length()), "{o} vs {p}");
        assert_eq!((b.diffuse.tmin[k], b.diffuse.tmax[k]), (0.0, f32::INFINITY));
        let prim = hits.prim[i] as usize;
        if prim < w.triangles.len() {
            let ng = v(w.normal[prim]);
            let facing = if ng.dot(pd) < 0.0 { ng } else { -ng };
            assert!(d.dot(facing) > 0.0, "pixel {}", b.diffuse.path[k]);
        }
    }
    let mut k = 0;
    for j in 0..b.shadow.len() {
        let pix = b.shadow.path[j];
        while b.diffuse.path[k] != pix {
            k += 1;
        }
        assert_eq!(ray(&b.shadow, j).0, ray(&b.diffuse, k).0, "pixel {pix}");
        assert_eq!((b.shadow.tmin[j], b.shadow.tmax[j]), (0.0, 1.0));
    }
}

#[test]
fn a_toml_scene_benches_its_own_camera_and_its_area_lights() {
    let (file, w, bvh) = scene("scenes/cornell.toml");
    // The renderer's camera: the file's eye, no lens.
    let (width, height) = (40, 30);
    let b = scene_batches(&w, &bvh, width, height);
    check_scene_batches(&w, &bvh, &b, width, height);
    for i in 0..b.primary.len() {
        assert_eq!(ray(&b.primary, i).0, v(w.camera.eye));
    }
    assert_eq!(w.camera.eye, file.scene.camera.eye.map(|x| x as f32));
    // Only an area light: every shadow ray ends on it (the sampled point, offset off it).
    assert!(w
        .lights
        .iter()
        .all(|l| matches!(l.kind, LightKind::Triangle { .. })));
    let scale = w
        .positions
        .iter()
        .map(|p| v(*p).abs().max_element())
        .fold(0.0f32, f32::max);
    assert!(b.shadow.len() > b.diffuse.len() / 4, "{}", b.shadow.len());
    for j in 0..b.shadow.len() {
        let (o, d) = ray(&b.shadow, j);
        assert!(on_triangle_light(&w, o + d, 1e-4 * scale), "{}", o + d);
    }
    // Deterministic: the same batches again.
    let again = scene_batches(&w, &bvh, width, height);
    assert_eq!(again.shadow.dx[..], b.shadow.dx[..]);
    assert_eq!(again.diffuse.dz[..], b.diffuse.dz[..]);
}

#[test]
fn a_mitsuba_scene_benches_its_analytic_shapes_too() {
    let (file, w, bvh) = scene("tests/data/mitsuba/cylinder.xml");
    assert_eq!((file.film.width, file.film.height), (64, 48));
    assert_eq!(w.analytic.len(), 1);
    assert!(bvh.has_analytic());
    let b = scene_batches(&w, &bvh, 64, 48);
    check_scene_batches(&w, &bvh, &b, 64, 48);
    let hits = primary_hits(&bvh, &b);
    let on_cylinder = (0..b.primary.len())
        .filter(|&i| hits.prim[i] != NO_HIT && hits.prim[i] >= bvh.analytic_base())
        .count();
    assert!(
        on_cylinder > 0,
        "the cylinder is in the accelerator and seen"
    );
    assert!(!b.shadow.is_empty());
    for j in 0..b.shadow.len() {
        let (o, d) = ray(&b.shadow, j);
        assert!(on_triangle_light(&w, o + d, 1e-4), "{}", o + d);
    }
}

fn bench_json(args: &[&str]) -> serde_json::Value {
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_luch"))
        .arg("bench")
        .args(args)
        .args(["--json", "--runs", "1", "--threads", "1"])
        .env(
            "LUCH_BENCH_ONLY",
            "primary/auto/1 diffuse/auto/1 shadow/auto/1",
        )
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{args:?}: {err}");
    assert!(!err.contains("left out"), "{err}");
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn luch_bench_takes_toml_and_mitsuba_scenes() {
    for (spec, args, (width, height)) in [
        (
            "scenes/cornell.toml",
            vec!["--width", "40", "--height", "30"],
            (40, 30),
        ),
        // The file's own film; one side alone keeps its aspect.
        ("tests/data/mitsuba/cylinder.xml", vec![], (64, 48)),
        (
            "tests/data/mitsuba/cylinder.xml",
            vec!["--width", "32"],
            (32, 24),
        ),
    ] {
        let mut a = vec![spec];
        a.extend(&args);
        let j = bench_json(&a);
        let (_, w, bvh) = scene(spec);
        let b = scene_batches(&w, &bvh, width, height);
        assert_eq!(j["kind"], "scene");
        assert_eq!(j["source"], spec);
        assert_eq!(
            (j["width"].as_u64(), j["height"].as_u64()),
            (Some(width as u64), Some(height as u64))
        );
        assert_eq!(j["analytic_shapes"].as_u64(), Some(w.analytic.len() as u64));
        assert_eq!(j["triangles"].as_u64(), Some(w.triangles.len() as u64));
        let want = [b.primary.len(), b.diffuse.len(), b.shadow.len()];
        assert_eq!(want[0], (width * height) as usize);
        assert_eq!(
            [
                j["batches"]["primary"].as_u64().unwrap() as usize,
                j["batches"]["diffuse"].as_u64().unwrap() as usize,
                j["batches"]["shadow"].as_u64().unwrap() as usize,
            ],
            want,
            "{spec} {args:?}"
        );
        let rows = j["results"].as_array().unwrap();
        assert_eq!(rows.len(), 3, "{spec}");
        for r in rows {
            assert_eq!(r["rays"], j["batches"][r["batch"].as_str().unwrap()]);
        }
    }
}
