//! Mitsuba films' crop window (`crop_offset_x/y`, `crop_width/height`) in the XML front end and
//! `luch render --crop`: a cropped file loads to the same camera as the uncropped one (the
//! field of view comes from the full film), renders an image of the crop's size whose pixels
//! are the uncropped render's bit for bit (with Mitsuba's default Gaussian filter, whose
//! footprint is wider than a pixel), and the command line's `--crop` and `--width/--height`
//! combine as documented. The refusals of bad crops are in tests/mitsuba_xml_errors.rs.

use luch::integrator::RenderSettings;
use luch::scene::desc::{Crop, SceneFile};
use luch::scene::format::mitsuba::parse_scene_file;
use luch::scene::CompiledScene;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A lit diffuse sphere seen by a perspective camera on a 24×16 film (default rfilter:
/// Mitsuba's Gaussian), 2 spp, with `crop` (film parameters) added.
fn scene(crop: &str) -> String {
    format!(
        r#"<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world">
            <lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="2"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="24"/>
            <integer name="height" value="16"/>
            {crop}
        </film>
    </sensor>
    <shape type="sphere"><bsdf type="diffuse"/></shape>
    <emitter type="point"><point name="position" x="2" y="3" z="3"/></emitter>
    <emitter type="constant"><rgb name="radiance" value="0.2"/></emitter>
</scene>"#
    )
}

const CROP: &str = r#"<integer name="crop_offset_x" value="5"/>
            <integer name="crop_offset_y" value="3"/>
            <integer name="crop_width" value="11"/>
            <integer name="crop_height" value="7"/>"#;

fn parse(text: &str) -> SceneFile {
    parse_scene_file("t.xml", text, Path::new(".")).unwrap()
}

fn render(file: &SceneFile) -> luch::Image {
    let world = CompiledScene::from_desc(&file.scene).unwrap();
    let s = RenderSettings::from_file(&file.film, &file.integrator);
    luch::render(&world, &s, None).unwrap()
}

#[test]
fn a_cropped_film_loads_with_the_full_films_camera() {
    let full = parse(&scene(""));
    let cropped = parse(&scene(CROP));
    assert_eq!(full.film.crop, None);
    assert_eq!(
        cropped.film.crop,
        Some(Crop {
            x: 5,
            y: 3,
            width: 11,
            height: 7
        })
    );
    assert_eq!((cropped.film.width, cropped.film.height), (24, 16));
    // fov, aspect and everything else of the camera come from the full film.
    assert_eq!(cropped.scene.camera, full.scene.camera);
    assert_eq!(
        (cropped.film.filter, cropped.film.spp),
        (full.film.filter, full.film.spp)
    );
    // A window that covers the film is no crop; the defaults (offset 0, the film's size)
    // fill in what is not given.
    let all = r#"<integer name="crop_width" value="24"/><integer name="crop_offset_y" value="0"/>"#;
    assert_eq!(parse(&scene(all)).film.crop, None);
    let rows =
        r#"<integer name="crop_offset_y" value="4"/><integer name="crop_height" value="12"/>"#;
    assert_eq!(
        parse(&scene(rows)).film.crop,
        Some(Crop {
            x: 0,
            y: 4,
            width: 24,
            height: 12
        })
    );
}

#[test]
fn a_cropped_film_renders_the_crop_of_the_full_image() {
    let a = render(&parse(&scene("")));
    let b = render(&parse(&scene(CROP)));
    assert_eq!((a.width(), a.height()), (24, 16));
    assert_eq!((b.width(), b.height()), (11, 7));
    assert_eq!(b.stats().samples, 11 * 7 * 2);
    let (fa, fb) = (a.film().sums(), b.film().sums());
    for y in 0..7 {
        for x in 0..11 {
            let (p, q) = (&fb[y * 11 + x], &fa[(y + 3) * 24 + x + 5]);
            assert_eq!(p.sum, q.sum, "pixel ({x}, {y})");
            assert_eq!(p.sum_sq, q.sum_sq);
        }
    }
    assert!(fb.iter().all(|p| p.sum[0] > 0), "sphere and sky are lit");
}

// ---------------------------------------------------------------------------------------------
// the command line

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-mitsuba-crop-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn luch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run luch")
}

/// `luch render crop.xml ARGS -o out.exr -q`: the image (width, height, pixels).
#[track_caller]
fn cli_render(dir: &Path, args: &[&str]) -> (u32, u32, Vec<[f32; 3]>) {
    let out = dir.join("out.exr");
    let _ = std::fs::remove_file(&out);
    let mut a = vec![
        "render",
        "crop.xml",
        "-q",
        "-o",
        "out.exr",
        "--threads",
        "2",
    ];
    a.extend_from_slice(args);
    let o = luch(dir, &a);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    luch::film::read_image(&out).unwrap()
}

#[test]
fn render_crop_flag_overrides_the_files_crop() {
    let dir = scratch("cli");
    std::fs::write(dir.join("crop.xml"), scene(CROP)).unwrap();
    let (w, h, cropped) = cli_render(&dir, &[]);
    assert_eq!((w, h), (11, 7));
    let (w, h, full) = cli_render(&dir, &["--crop", "full"]);
    assert_eq!((w, h), (24, 16));
    for y in 0..7 {
        for x in 0..11 {
            assert_eq!(
                cropped[y * 11 + x].map(f32::to_bits),
                full[(y + 3) * 24 + x + 5].map(f32::to_bits),
                "({x}, {y})"
            );
        }
    }
    let (w, h, corner) = cli_render(&dir, &["--crop", "20,12,4,4"]);
    assert_eq!((w, h), (4, 4));
    assert_eq!(corner[0], full[12 * 24 + 20]);
    assert_eq!(corner[15], full[15 * 24 + 23]);
    // --width/--height size the full film; the file's crop stays where it is when it fits.
    let (w, h, _) = cli_render(&dir, &["--width", "48", "--height", "32"]);
    assert_eq!((w, h), (11, 7));
    let (w, h, _) = cli_render(&dir, &["--width", "12", "--height", "8", "--crop", "full"]);
    assert_eq!((w, h), (12, 8));
    let (w, h, _) = cli_render(
        &dir,
        &["--width", "12", "--height", "8", "--crop", "1,1,10,6"],
    );
    assert_eq!((w, h), (10, 6));
    // ... and is refused when it no longer fits (never moved or clipped).
    for (args, message) in [
        (
            &["--width", "12", "--height", "8"][..],
            "luch: crop.xml: crop 5,3,11,7 (x,y,width,height) does not lie inside the 12x8 \
             film (the scene's crop; --width/--height size the full film: give --crop \
             X,Y,W,H inside it, or --crop full)\n",
        ),
        (
            &["--crop", "20,12,5,4"][..],
            "luch: crop.xml: crop 20,12,5,4 (x,y,width,height) does not lie inside the 24x16 \
             film (--crop)\n",
        ),
    ] {
        let mut a = vec!["render", "crop.xml", "-q", "-o", "bad.exr"];
        a.extend_from_slice(args);
        let o = luch(&dir, &a);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert_eq!(String::from_utf8_lossy(&o.stderr), message);
        assert!(!dir.join("bad.exr").exists());
    }
    // The AOV takes the crop too.
    let o = luch(
        &dir,
        &["render", "crop.xml", "-q", "--aov", "depth", "-o", "d.npy"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = luch::io::read_npy(&std::fs::read(dir.join("d.npy")).unwrap()).unwrap();
    assert_eq!(d.shape, vec![7, 11]);
}
