//! OBJ materials (`mtllib`, `usemtl`) through the TOML front end: a mesh's faces take the MTL
//! materials they name (a two-material quad used to render all one material), a scene-file
//! material of the same name overrides the library's, `mtl = false` ignores them, and every
//! broken reference is an error naming the OBJ file and line.

use luch::scene::desc::MaterialKind;
use std::path::{Path, PathBuf};

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-obj-mtl-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A 2×2 quad in z = 0 facing +z: its upper-left triangle uses `red`, the lower-right `blue`
/// (both black and emitting, so a pixel's value is its triangle's emission).
const QUAD_OBJ: &str = "mtllib quad.mtl\n\
v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
usemtl red\nf 1 3 4\nusemtl blue\nf 1 2 3\n";
const QUAD_MTL: &str = "# two emitters\nnewmtl red\nKd 0 0 0\nKe 1 0 0\n\
newmtl blue\nKd 0 0 0\nKe 0 0 1\nillum 1\n";

fn scene_toml(extra_shape: &str, extra: &str) -> String {
    format!(
        "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n\n\
         [film]\nwidth = 16\nheight = 16\nspp = 4\n\n{extra}\n\
         [[shapes]]\ntype = \"mesh\"\nfile = \"quad.obj\"\n{extra_shape}"
    )
}

fn write(dir: &Path, files: &[(&str, &str)]) -> String {
    for (n, t) in files {
        std::fs::write(dir.join(n), t).unwrap();
    }
    dir.join("scene.toml").to_string_lossy().into_owned()
}

fn render(path: &str) -> (Vec<[f32; 3]>, usize) {
    let (world, settings) = luch::load_scene(path).unwrap();
    let image = luch::render(&world, &settings, None).unwrap();
    (image.film().mean(), image.width() as usize)
}

#[test]
fn faces_take_their_mtl_materials() {
    let dir = scratch("faces");
    let path = write(
        &dir,
        &[
            ("quad.obj", QUAD_OBJ),
            ("quad.mtl", QUAD_MTL),
            ("scene.toml", &scene_toml("", "")),
        ],
    );
    let file = luch::scene::format::load_scene_file(&path).unwrap();
    let d = &file.scene;
    assert_eq!(d.shapes.len(), 2, "one shape per material");
    let names: Vec<&str> = d
        .shapes
        .iter()
        .map(|s| d.materials[s.material as usize].name.as_str())
        .collect();
    assert_eq!(names, ["red", "blue"]);
    assert_eq!(
        d.materials[d.shapes[0].material as usize].emission,
        [1.0, 0.0, 0.0]
    );
    assert!(matches!(
        d.materials[d.shapes[1].material as usize].kind,
        MaterialKind::Diffuse { reflectance } if reflectance == [0.0; 3]
    ));
    // Rendered: the quad fills the middle of the frame; its upper-left half is red, the
    // lower-right blue (rows run top-down), exactly the emission.
    let (img, w) = render(&path);
    let at = |x: usize, y: usize| img[y * w + x];
    assert_eq!(at(6, 6), [1.0, 0.0, 0.0]);
    assert_eq!(at(9, 9), [0.0, 0.0, 1.0]);
}

#[test]
fn scene_materials_override_and_mtl_false_ignores() {
    let dir = scratch("override");
    let green = "[materials.red]\ntype = \"emissive\"\nemission = [0, 1, 0]\n";
    let path = write(
        &dir,
        &[
            ("quad.obj", QUAD_OBJ),
            ("quad.mtl", QUAD_MTL),
            ("scene.toml", &scene_toml("", green)),
        ],
    );
    let (img, w) = render(&path);
    assert_eq!(img[6 * w + 6], [0.0, 1.0, 0.0]);
    assert_eq!(img[9 * w + 9], [0.0, 0.0, 1.0]);
    let path = write(
        &dir,
        &[(
            "scene.toml",
            &scene_toml("material = \"red\"\nmtl = false\n", green),
        )],
    );
    let file = luch::scene::format::load_scene_file(&path).unwrap();
    assert_eq!(file.scene.shapes.len(), 1);
    let (img, w) = render(&path);
    assert_eq!(img[9 * w + 9], [0.0, 1.0, 0.0]);
}

fn error(dir: &Path, obj: &str, mtl: Option<&str>, shape: &str) -> String {
    let _ = std::fs::remove_file(dir.join("quad.mtl"));
    let mut files = vec![("quad.obj", obj)];
    if let Some(m) = mtl {
        files.push(("quad.mtl", m));
    }
    let toml = scene_toml(
        shape,
        "[materials.grey]\ntype = \"diffuse\"\nreflectance = 0.5\n",
    );
    files.push(("scene.toml", &toml));
    let path = write(dir, &files);
    match luch::scene::format::load_scene_file(&path) {
        Ok(_) => panic!("loaded"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn broken_references_name_the_obj_line() {
    let dir = scratch("errors");
    let obj = dir.join("quad.obj").to_string_lossy().into_owned();
    let e = error(&dir, QUAD_OBJ, None, "");
    assert!(
        e.contains(&format!("{obj}: line 1: mtllib quad.mtl: cannot read")),
        "{e}"
    );
    let e = error(&dir, QUAD_OBJ, Some("newmtl red\nKd 1 0 0\n"), "");
    assert!(
        e.contains(&format!(
            "{obj}: line 8: usemtl blue: no such material (not in quad.mtl;"
        )),
        "{e}"
    );
    let e = error(&dir, &QUAD_OBJ.replace("mtllib quad.mtl\n", ""), None, "");
    assert!(
        e.contains("usemtl red: no such material (the file has no mtllib;"),
        "{e}"
    );
    let e = error(&dir, QUAD_OBJ, Some("newmtl red\nKd 1 x 0\n"), "");
    assert!(
        e.contains("mtllib quad.mtl:")
            && e.contains("quad.mtl: line 2: `Kd` value `x` is not a finite number"),
        "{e}"
    );
    // A face before any usemtl needs the shape's material.
    let early = QUAD_OBJ.replace("usemtl red\n", "");
    let e = error(&dir, &early, Some(QUAD_MTL), "");
    assert!(e.contains("triangle 0 comes before any usemtl"), "{e}");
    let file_ok = error_free(&dir, &early, QUAD_MTL, "material = \"grey\"\n");
    assert_eq!(file_ok, 2);
    // No usemtl at all and no material.
    let e = error(&dir, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", None, "");
    assert!(e.contains("needs a `material`"), "{e}");
}

fn error_free(dir: &Path, obj: &str, mtl: &str, shape: &str) -> usize {
    let toml = scene_toml(
        shape,
        "[materials.grey]\ntype = \"diffuse\"\nreflectance = 0.5\n",
    );
    let path = write(
        dir,
        &[("quad.obj", obj), ("quad.mtl", mtl), ("scene.toml", &toml)],
    );
    luch::scene::format::load_scene_file(&path)
        .unwrap()
        .scene
        .shapes
        .len()
}

/// Mutations of an MTL library (bytes flipped, lines cut, digits changed) parse or fail with
/// an error; none panics. Deterministic.
#[test]
fn mutated_libraries_never_panic() {
    let good = format!(
        "{QUAD_MTL}newmtl glass\nNi 1.5\nillum 7\nd 0.3\nNs 40\nKs 0.5 0.5 0.5\nmap_Kd a.png\n"
    );
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let rounds: usize = std::env::var("LUCH_FUZZ_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3000);
    let (mut ok, mut err) = (0, 0);
    for _ in 0..rounds {
        let mut b = good.clone().into_bytes();
        for _ in 0..1 + next() % 3 {
            let i = (next() as usize) % b.len();
            match next() % 3 {
                0 => b[i] ^= 1 << (next() % 8),
                1 => b[i] = b"0123456789.-e \n"[(next() % 15) as usize],
                _ => b.truncate(i.max(1)),
            }
        }
        match luch::scene::format::mtl::parse("m.mtl", &b) {
            Ok(l) => {
                ok += 1;
                for m in &l.materials {
                    let d = m.to_material(m.name.clone());
                    assert!(d.emission.iter().all(|x| x.is_finite() && *x >= 0.0));
                }
            }
            Err(_) => err += 1,
        }
    }
    assert!(ok > 0 && err > 0, "{ok} {err}");
}

/// `map_Kd` through the TOML front end: a 2×2 PNG on a quad whose `vt` put v = 0 at the
/// bottom (OBJ's convention): flipped as Mitsuba flips, the image's top-left texel (red) lands
/// on the quad's top-left. Under a uniform sky of radiance 1 a one-bounce diffuse path gives
/// exactly the reflectance, so each quadrant's dominant channel is its texel's.
#[test]
fn map_kd_textures_the_faces() {
    let dir = scratch("map_kd");
    let mut img = image::RgbImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgb([255, 0, 0]));
    img.put_pixel(1, 0, image::Rgb([0, 255, 0]));
    img.put_pixel(0, 1, image::Rgb([0, 0, 255]));
    img.put_pixel(1, 1, image::Rgb([255, 255, 255]));
    img.save(dir.join("tex.png")).unwrap();
    let obj = "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl tex\nf 1/1 2/2 3/3 4/4\n";
    let mtl = "newmtl tex\nKd 1 1 1\nmap_Kd -clamp on tex.png\n";
    let toml = scene_toml("", "[background]\ncolor = 1\n[integrator]\nmax_depth = 2\n");
    let path = write(
        &dir,
        &[("quad.obj", obj), ("quad.mtl", mtl), ("scene.toml", &toml)],
    );
    let file = luch::scene::format::load_scene_file(&path).unwrap();
    let m = &file.scene.materials[file.scene.shapes[0].material as usize];
    assert_eq!(m.textures.len(), 1);
    let (img, w) = render(&path);
    let dominant = |p: [f32; 3]| (0..3).max_by(|&a, &b| p[a].total_cmp(&p[b])).unwrap();
    // Top-left red, top-right green, bottom-left blue (image rows run top-down).
    assert_eq!(dominant(img[5 * w + 5]), 0, "{:?}", img[5 * w + 5]);
    assert_eq!(dominant(img[5 * w + 10]), 1, "{:?}", img[5 * w + 10]);
    assert_eq!(dominant(img[10 * w + 5]), 2, "{:?}", img[10 * w + 5]);
    let white = img[10 * w + 10];
    assert!(white.iter().all(|&x| x > 0.5), "{white:?}");
    // A missing image is an error naming the library line.
    let e = {
        let path = write(&dir, &[("quad.mtl", "newmtl tex\nmap_Kd nothere.png\n")]);
        luch::scene::format::load_scene_file(&path)
            .unwrap_err()
            .to_string()
    };
    assert!(
        e.contains("usemtl tex:") && e.contains("quad.mtl: line 2: cannot use texture"),
        "{e}"
    );
}

/// `map_Bump`/`bump` (with `-bm`) and `norm` become the material's bump (scale = `-bm`) and
/// normal map, read raw (a grey byte 128 is 128/255, not sRGB-decoded); the bump changes the
/// image of a point-lit quad, and a missing file is an error naming the library line.
#[test]
fn bump_and_norm_perturb_the_faces() {
    use luch::scene::desc::Perturb;
    let dir = scratch("bump");
    let mut img = image::GrayImage::new(4, 4);
    for (x, y, p) in img.enumerate_pixels_mut() {
        *p = image::Luma([if (x + y) % 2 == 0 { 40 } else { 128 }]);
    }
    img.save(dir.join("h.png")).unwrap();
    let obj = "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3 4/4\n";
    let toml = scene_toml(
        "",
        "[[lights]]\ntype = \"point\"\nposition = [0.5, 0.5, 1]\nintensity = [5, 5, 5]\n",
    );
    let load = |mtl: &str| {
        let path = write(
            &dir,
            &[("quad.obj", obj), ("quad.mtl", mtl), ("scene.toml", &toml)],
        );
        let file = luch::scene::format::load_scene_file(&path).unwrap();
        let m = file.scene.materials[file.scene.shapes[0].material as usize].clone();
        (m, render(&path).0)
    };
    let (flat, flat_img) = load("newmtl m\nKd 0.8 0.8 0.8\n");
    assert_eq!(flat.perturb, None);
    for statement in ["map_Bump -bm 0.4 h.png", "bump -bm 0.4 h.png"] {
        let (m, img) = load(&format!("newmtl m\nKd 0.8 0.8 0.8\n{statement}\n"));
        let Some(Perturb::Bump {
            scale,
            texture: luch::scene::desc::TextureDesc::Bitmap { image, .. },
        }) = &m.perturb
        else {
            panic!("{statement}: {:?}", m.perturb);
        };
        assert_eq!(*scale, 0.4, "{statement}");
        assert_eq!(image.0.texel(1, 0)[0], 128.0 / 255.0, "{statement}: raw");
        let differ = img
            .iter()
            .zip(&flat_img)
            .filter(|(a, b)| (a[0] - b[0]).abs() > 1e-3)
            .count();
        assert!(
            differ > img.len() / 4,
            "{statement}: {differ} pixels changed"
        );
    }
    let (m, _) = load("newmtl m\nKd 0.8 0.8 0.8\nnorm h.png\n");
    assert!(
        matches!(m.perturb, Some(Perturb::Normal { .. })),
        "{:?}",
        m.perturb
    );
    let path = write(&dir, &[("quad.mtl", "newmtl m\nbump nothere.png\n")]);
    let e = luch::scene::format::load_scene_file(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("usemtl m:") && e.contains("quad.mtl: line 2: cannot use texture"),
        "{e}"
    );
}

/// `map_d` cuts the faces out (issue 14, item 5): with an RGBA image its alpha channel is the
/// opacity (times `d`), and where the mask is 0 the white background shows through a black
/// quad, where it is 1 the quad stays black; `d` alone is a constant opacity; glass ignores
/// it. `map_Ns` on a rough conductor becomes α = √(2/(Ns·t + 2)) per texel. A missing mask
/// image is an error naming the library line.
#[test]
fn map_d_and_map_ns() {
    use luch::scene::desc::{Opacity, TexSlot, TextureDesc};
    let dir = scratch("map_d");
    // Left column opaque, right column transparent (alpha), colours irrelevant.
    let mut img = image::RgbaImage::new(2, 2);
    for y in 0..2 {
        img.put_pixel(0, y, image::Rgba([10, 200, 30, 255]));
        img.put_pixel(1, y, image::Rgba([10, 200, 30, 0]));
    }
    img.save(dir.join("mask.png")).unwrap();
    let ns = image::GrayImage::from_fn(2, 1, |x, _| image::Luma([if x == 0 { 255 } else { 51 }]));
    ns.save(dir.join("ns.png")).unwrap();
    let obj = "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n\
               vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl cut\nf 1/1 2/2 3/3 4/4\n";
    let mtl = "newmtl cut\nKd 0 0 0\nd 0.9\nmap_d -clamp on mask.png\n\
               newmtl metal\nKd 0 0 0\nKs 1 1 1\nillum 3\nNs 100\nmap_Ns ns.png\n\
               newmtl glass\nillum 4\nd 0.5\n";
    let toml = scene_toml("", "[background]\ncolor = 1\n[integrator]\nmax_depth = 2\n");
    let path = write(
        &dir,
        &[("quad.obj", obj), ("quad.mtl", mtl), ("scene.toml", &toml)],
    );
    let file = luch::scene::format::load_scene_file(&path).unwrap();
    let mats = &file.scene.materials;
    let cut = &mats[file.scene.shapes[0].material as usize];
    let Some(Opacity::Texture {
        texture: TextureDesc::Bitmap { image, .. },
        scale,
    }) = &cut.opacity
    else {
        panic!("{:?}", cut.opacity)
    };
    assert_eq!(*scale, 0.9);
    assert_eq!(
        (
            image.0.channels,
            image.0.texel(0, 0)[0],
            image.0.texel(1, 1)[0]
        ),
        (1, 1.0, 0.0)
    );
    let (img, w) = render(&path);
    // Left half: stopped with probability 0.9 by a black surface (0.1 of the white sky);
    // right half: the sky.
    let left: f32 = (0..16).map(|y| img[y * w + 3][0]).sum::<f32>() / 16.0;
    let right: f32 = (0..16).map(|y| img[y * w + 12][0]).sum::<f32>() / 16.0;
    assert_eq!(right, 1.0);
    // 64 Bernoulli(0.1) samples (16 pixels × 4 spp): 5σ = 5·√(0.09/64) ≈ 0.19.
    assert!((left - 0.1).abs() < 0.19, "{left}");
    assert!(left < 1.0, "{left}");
    // The library's other materials, read directly.
    let lib = luch::scene::format::mtl::parse("quad.mtl", mtl.as_bytes()).unwrap();
    assert_eq!(
        lib.get("glass").unwrap().to_material("g".into()).opacity,
        None
    );
    let obj_metal = obj.replace("usemtl cut", "usemtl metal");
    let path = write(&dir, &[("quad.obj", &obj_metal)]);
    let file = luch::scene::format::load_scene_file(&path).unwrap();
    let metal = &file.scene.materials[file.scene.shapes[0].material as usize];
    let Some(TextureDesc::Bitmap { image, .. }) = metal.texture(TexSlot::AlphaU) else {
        panic!("{:?}", metal.textures)
    };
    let a = |t: f32| (2.0 / (100.0 * t + 2.0)).sqrt();
    assert!((image.0.texel(0, 0)[0] - a(1.0)).abs() < 1e-6);
    assert!((image.0.texel(1, 0)[0] - a(0.2)).abs() < 1e-6);
    assert!(metal.texture(TexSlot::AlphaV).is_some());
    let path = write(
        &dir,
        &[
            ("quad.obj", obj),
            ("quad.mtl", "newmtl cut\nmap_d gone.png\n"),
        ],
    );
    let e = luch::scene::format::load_scene_file(&path)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("quad.mtl: line 2: cannot use texture") && e.contains("gone.png"),
        "{e}"
    );
}
