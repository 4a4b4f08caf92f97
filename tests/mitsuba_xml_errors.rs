//! Bad Mitsuba XML input (issue 13, "Bad input"): every class of fault gives an error that
//! starts with the exact `file:line:col:` of the offending element and names what was wrong
//! (the plugin, the parameter, what is supported), through `luch::load_scene` — and, for a
//! few, `luch render FILE.xml` exits 1 with exactly that message on stderr. Never a panic.
//!
//! Expected positions are derived from the test's own text ([`pos`]: the 1-based line and
//! column of a needle, the `<` of the offending element), never read back from the parser.
//!
//! Then a fuzz test: 20k deterministic mutations of the repository's Mitsuba scenes (and the
//! shared Cornell box when it is present) parse to `Ok` or to an `Err` that starts with a
//! position (or names a file), never a panic; and deep nesting, huge attributes and entity
//! expansion are refused or parsed quickly.

use luch::scene::format::mitsuba::parse_scene_file;
use luch::scene::format::serialized::{write_serialized, SerializedMesh};
use luch::CompiledScene;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

// ---------------------------------------------------------------------------------------------
// helpers

/// A fresh directory for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("luch-xml-errors-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The 1-based (line, column) of the first occurrence of `needle` in `text` (columns count
/// characters, as roxmltree's do).
fn pos(text: &str, needle: &str) -> (u32, u32) {
    pos_nth(text, needle, 0)
}

/// The 1-based (line, column) of the n-th (0-based) occurrence of `needle` in `text`.
fn pos_nth(text: &str, needle: &str, n: usize) -> (u32, u32) {
    let at = text
        .match_indices(needle)
        .nth(n)
        .unwrap_or_else(|| panic!("{needle:?} occurs fewer than {} times", n + 1))
        .0;
    let before = &text[..at];
    let line = before.matches('\n').count() as u32 + 1;
    let col = before[before.rfind('\n').map_or(0, |i| i + 1)..]
        .chars()
        .count() as u32
        + 1;
    (line, col)
}

/// A camera, a film and a sampler every scene below shares: 8×6 pixels, 1 spp.
const SENSOR: &str = r#"    <sensor type="perspective">
        <float name="fov" value="40"/>
        <transform name="to_world">
            <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="1"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="8"/>
            <integer name="height" value="6"/>
            <rfilter type="box"/>
        </film>
    </sensor>
"#;

/// A version-3 scene with [`SENSOR`] and `body`.
fn scene(body: &str) -> String {
    format!("<scene version=\"3.0.0\">\n{SENSOR}{body}\n</scene>\n")
}

/// Write `text` as `name` in `dir`; the path as the string the loader is given.
fn put(dir: &Path, name: &str, text: impl AsRef<[u8]>) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

/// `luch::load_scene(path)`, which must fail (without a panic): its message.
fn load_err(path: &str) -> String {
    match luch::load_scene(path) {
        Ok(_) => panic!("{path} loaded, expected an error"),
        Err(e) => e.0,
    }
}

/// Assert that loading `path` fails with a message that starts with `file:line:col: ` (`file`
/// the path given, or `file` when that names another file) and contains every one of `words`.
#[track_caller]
fn assert_fails_at(path: &str, file: &str, (line, col): (u32, u32), words: &[&str]) -> String {
    let msg = load_err(path);
    let prefix = format!("{file}:{line}:{col}: ");
    assert!(
        msg.starts_with(&prefix),
        "expected the message to start with {prefix:?}, got {msg:?}"
    );
    for w in words {
        assert!(msg.contains(w), "expected {w:?} in {msg:?}");
    }
    assert!(!msg.contains('\n'), "one line: {msg:?}");
    msg
}

/// Write a scene with `body`, load it, assert the fault is at `needle` (its n-th occurrence
/// in the whole file) with `words` in the message. Returns (path, message).
#[track_caller]
fn check(dir: &Path, body: &str, needle: &str, words: &[&str]) -> (String, String) {
    check_nth(dir, body, needle, 0, words)
}

#[track_caller]
fn check_nth(dir: &Path, body: &str, needle: &str, n: usize, words: &[&str]) -> (String, String) {
    let text = scene(body);
    let path = put(dir, "scene.xml", &text);
    let msg = assert_fails_at(&path, &path, pos_nth(&text, needle, n), words);
    (path, msg)
}

fn luch_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_luch"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run luch")
}

/// `luch render PATH -o out.png` exits 1, prints exactly `luch: MESSAGE` (the library's
/// message) on stderr, nothing on stdout, and writes no image.
#[track_caller]
fn assert_cli_fails(dir: &Path, path: &str, message: &str) {
    let out = luch_in(dir, &["render", path, "-o", "out.png"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {err}");
    assert_eq!(err, format!("luch: {message}\n"));
    assert!(
        out.stdout.is_empty(),
        "{:?}",
        String::from_utf8_lossy(&out.stdout)
    );
    assert!(!dir.join("out.png").exists(), "no image on failure");
}

/// The body of a valid scene: one diffuse sphere under a point light.
const SPHERE: &str = r#"    <shape type="sphere">
        <float name="radius" value="1"/>
        <bsdf type="diffuse"/>
    </shape>
    <emitter type="point">
        <point name="position" x="0" y="3" z="3"/>
    </emitter>"#;

// ---------------------------------------------------------------------------------------------
// the scaffold itself is valid

#[test]
fn the_scaffold_scene_loads() {
    let dir = scratch("scaffold");
    let path = put(&dir, "ok.xml", scene(SPHERE));
    let (_, settings) = luch::load_scene(&path).unwrap();
    assert_eq!((settings.width, settings.height, settings.spp), (8, 6, 1));
}

// ---------------------------------------------------------------------------------------------
// malformed XML

#[test]
fn an_unclosed_tag_names_the_position_where_xml_breaks() {
    let dir = scratch("unclosed");
    // <shape> is never closed: the parser notices at the </scene> that closes over it.
    let text = scene("    <shape type=\"sphere\">\n        <bsdf type=\"diffuse\"/>");
    let path = put(&dir, "scene.xml", &text);
    let (l, c) = pos(&text, "</scene>");
    let msg = assert_fails_at(&path, &path, (l, c), &["malformed XML", "shape", "scene"]);
    assert_eq!(
        msg,
        format!("{path}:{l}:{c}: malformed XML: expected 'shape' tag, not 'scene'")
    );
    assert_cli_fails(&dir, &path, &msg);
}

#[test]
fn an_unquoted_attribute_is_malformed_xml() {
    let dir = scratch("attr");
    let text = scene("    <shape type=sphere/>");
    let path = put(&dir, "scene.xml", &text);
    // roxmltree points at the character where a quote was expected.
    assert_fails_at(
        &path,
        &path,
        pos(&text, "sphere/>"),
        &["malformed XML", "quote"],
    );
}

#[test]
fn a_duplicated_attribute_is_malformed_xml() {
    let dir = scratch("dupattr");
    let text = scene("    <shape type=\"sphere\" type=\"cube\"/>");
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(
        &path,
        &path,
        pos_nth(&text, "type=", 5),
        &["malformed XML: attribute 'type' is already defined"],
    );
}

#[test]
fn non_utf8_text_names_the_line_and_column_of_the_bad_byte() {
    let dir = scratch("utf8");
    let text = scene("    <shape type=\"sph@re\"/>");
    let (line, col) = pos(&text, "@");
    let mut bytes = text.into_bytes();
    let at = bytes.iter().position(|&b| b == b'@').unwrap();
    bytes[at] = 0xff;
    let path = put(&dir, "scene.xml", &bytes);
    let msg = assert_fails_at(
        &path,
        &path,
        (line, col),
        &["not UTF-8", &format!("byte {at}")],
    );
    assert_cli_fails(&dir, &path, &msg);
}

#[test]
fn a_wrong_root_element_is_refused() {
    let dir = scratch("root");
    let path = put(
        &dir,
        "scene.xml",
        "<?xml version=\"1.0\"?>\n<scen version=\"3.0.0\"/>\n",
    );
    assert_fails_at(
        &path,
        &path,
        (2, 1),
        &["root element is <scen>", "expected <scene>"],
    );
}

#[test]
fn a_missing_or_invalid_version_is_refused() {
    let dir = scratch("version");
    let path = put(&dir, "scene.xml", "\n  <scene>\n</scene>");
    assert_fails_at(&path, &path, (2, 3), &["<scene> needs a 'version'"]);
    for v in ["three", "3.0.0.1", "3..0", "-1", ""] {
        let path = put(&dir, "scene.xml", format!("<scene version=\"{v}\"/>"));
        assert_fails_at(
            &path,
            &path,
            (1, 1),
            &[&format!("<scene version=\"{v}\">"), "expected a version"],
        );
    }
}

#[test]
fn an_unknown_top_level_tag_is_refused() {
    let dir = scratch("toptag");
    check(
        &dir,
        "    <shapes type=\"sphere\"/>",
        "<shapes",
        &[
            "unknown tag <shapes> in <scene>",
            "expected sensor, integrator, shape",
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// unknown plugins of every object kind

#[test]
fn an_unknown_bsdf_names_the_plugin_and_the_supported_ones() {
    let dir = scratch("bsdf");
    check(
        &dir,
        "    <bsdf type=\"velvet\" id=\"v\"/>",
        "<bsdf type=\"velvet\"",
        &[
            "BSDF \"velvet\" is not supported",
            "supported: diffuse, conductor",
        ],
    );
    // Nested in a shape, and in a twosided.
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <bsdf type=\"velvet\"/>\n    </shape>",
        "<bsdf type=\"velvet\"",
        &["BSDF \"velvet\" is not supported"],
    );
    check(
        &dir,
        "    <bsdf type=\"twosided\">\n        <bsdf type=\"velvet\"/>\n    </bsdf>",
        "<bsdf type=\"velvet\"",
        &["BSDF \"velvet\" is not supported"],
    );
}

#[test]
fn an_unknown_shape_is_refused() {
    let dir = scratch("shape");
    let (path, msg) = check(
        &dir,
        "    <shape type=\"torus\"/>",
        "<shape type=\"torus\"",
        &[
            "shape \"torus\" is not supported",
            "supported: obj, ply, serialized",
        ],
    );
    assert_cli_fails(&dir, &path, &msg);
}

#[test]
fn an_unknown_emitter_is_refused_at_top_level_and_in_a_shape() {
    let dir = scratch("emitter");
    check(
        &dir,
        "    <emitter type=\"sunsky\"/>",
        "<emitter type=\"sunsky\"",
        &[
            "emitter \"sunsky\" is not supported",
            "point, spot, directional, constant",
        ],
    );
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <emitter type=\"point\"/>\n    </shape>",
        "<emitter type=\"point\"",
        &["emitter \"point\" inside a shape", "only \"area\""],
    );
}

#[test]
fn an_unknown_sensor_is_refused() {
    let dir = scratch("sensor");
    let text = scene("").replace("perspective", "orthographic");
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(
        &path,
        &path,
        pos(&text, "<sensor"),
        &[
            "sensor \"orthographic\" is not supported",
            "perspective, thinlens",
        ],
    );
}

#[test]
fn an_unknown_film_rfilter_or_sampler_is_refused() {
    let dir = scratch("film");
    for (from, to, needle, words) in [
        (
            "hdrfilm",
            "specfilm",
            "<film",
            &["film \"specfilm\" is not supported", "hdrfilm, ldrfilm"][..],
        ),
        (
            "\"box\"",
            "\"lanczos\"",
            "<rfilter",
            &[
                "rfilter \"lanczos\" is not supported",
                "box, tent, gaussian",
            ][..],
        ),
        (
            "independent",
            "sobolev",
            "<sampler",
            &[
                "sampler \"sobolev\" is not known",
                "independent, stratified",
            ][..],
        ),
    ] {
        let text = scene(SPHERE).replace(from, to);
        let path = put(&dir, "scene.xml", &text);
        assert_fails_at(&path, &path, pos(&text, needle), words);
    }
}

#[test]
fn a_crop_window_outside_the_film_or_negative_is_refused_at_its_parameter() {
    let dir = scratch("crop");
    let film = |crop: &str| {
        scene(SPHERE).replace(
            "            <rfilter type=\"box\"/>",
            &format!("            {crop}\n            <rfilter type=\"box\"/>"),
        )
    };
    let int = |name: &str, v: i64| format!("<integer name=\"{name}\" value=\"{v}\"/>");
    for (crop, needle, words) in [
        (
            int("crop_offset_x", -1),
            "<integer name=\"crop_offset_x\"",
            &["crop_offset_x = -1 must be at least 0"][..],
        ),
        (
            int("crop_offset_y", -3),
            "<integer name=\"crop_offset_y\"",
            &["crop_offset_y = -3 must be at least 0"][..],
        ),
        (
            int("crop_width", 0),
            "<integer name=\"crop_width\"",
            &["crop_width = 0 must be at least 1"][..],
        ),
        (
            int("crop_height", -2),
            "<integer name=\"crop_height\"",
            &["crop_height = -2 must be at least 1"][..],
        ),
        // Past the film's right edge (8 wide), at the size that overflows.
        (
            format!("{}{}", int("crop_offset_x", 3), int("crop_width", 6)),
            "<integer name=\"crop_width\"",
            &["the crop window does not lie inside the film: crop_offset_x 3 + crop_width 6 > film width 8"][..],
        ),
        (
            format!("{}{}", int("crop_height", 7), int("crop_offset_y", 0)),
            "<integer name=\"crop_height\"",
            &["crop_offset_y 0 + crop_height 7 > film height 6"][..],
        ),
        // An offset alone keeps the default size (the film's), as in Mitsuba: it overflows,
        // and the offset is named.
        (
            int("crop_offset_y", 1),
            "<integer name=\"crop_offset_y\"",
            &["crop_offset_y 1 + crop_height 6 (default: the film's) > film height 6"][..],
        ),
        // Huge values do not wrap.
        (
            format!("{}{}", int("crop_offset_x", i64::MAX), int("crop_width", 2)),
            "<integer name=\"crop_width\"",
            &["does not lie inside the film"][..],
        ),
        (
            "<float name=\"crop_width\" value=\"4\"/>".to_string(),
            "<float name=\"crop_width\"",
            &["crop_width"][..],
        ),
    ] {
        let text = film(&crop);
        let path = put(&dir, "scene.xml", &text);
        assert_fails_at(&path, &path, pos(&text, needle), words);
    }
    // One inside the film loads, with the film's size and the crop's window.
    let text = film(&format!(
        "{}{}{}",
        int("crop_offset_x", 7),
        int("crop_width", 1),
        int("crop_height", 6)
    ));
    let path = put(&dir, "ok.xml", &text);
    let (_, s) = luch::load_scene(&path).unwrap();
    assert_eq!((s.width, s.height, s.image_size()), (8, 6, (1, 6)));
}

#[test]
fn unknown_and_unsupported_integrators_are_refused() {
    let dir = scratch("integrator");
    for kind in ["erpt", "ptracer", "aov", "pathh"] {
        let body = format!("    <integrator type=\"{kind}\"/>\n{SPHERE}");
        check(
            &dir,
            &body,
            "<integrator",
            &[
                &format!("integrator \"{kind}\" is not supported"),
                "supported: path",
                "direct",
            ],
        );
    }
    // A supported integrator with an option of the wrong type.
    check(
        &dir,
        "    <integrator type=\"path\">\n        <string name=\"hide_emitters\" value=\"yes\"/>\n    </integrator>",
        "<string",
        &["hide_emitters", "must be <boolean>"],
    );
}

#[test]
fn a_misspelt_attribute_is_refused_with_a_suggestion() {
    let dir = scratch("attrname");
    check(
        &dir,
        "    <shape tpye=\"sphere\"/>",
        "<shape tpye",
        &[
            "<shape>: unknown attribute 'tpye'; did you mean 'type'?",
            "expected: type, id, name",
        ],
    );
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <float name=\"radius\" vlaue=\"2\"/>\n    </shape>",
        "<float name=\"radius\"",
        &["<float>: unknown attribute 'vlaue'; did you mean 'value'?"],
    );
}

#[test]
fn a_scene_needs_exactly_one_sensor() {
    let dir = scratch("sensors");
    let text = format!("<scene version=\"3.0.0\">\n{SPHERE}\n</scene>\n");
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(&path, &path, (1, 1), &["the scene has no <sensor>"]);
    let text = scene(SENSOR);
    let path = put(&dir, "scene.xml", &text);
    let (l, c) = pos(&text, "<sensor");
    let msg = assert_fails_at(
        &path,
        &path,
        pos_nth(&text, "<sensor", 1),
        &["a second <sensor>", "luch renders one sensor"],
    );
    assert!(
        msg.contains(&format!("(the first is at {path}:{l}:{c})")),
        "{msg}"
    );
}

#[test]
fn a_shape_with_two_bsdfs_or_a_ref_to_the_wrong_kind_is_refused_at_the_ref() {
    let dir = scratch("shapeobjs");
    let body = "    <bsdf type=\"diffuse\" id=\"d\"/>\n    <shape type=\"sphere\">\n        <bsdf type=\"diffuse\"/>\n        <ref id=\"d\"/>\n    </shape>";
    check(&dir, body, "<ref", &["a shape with two BSDFs"]);
    // A <ref> to a shape inside a shape: reported at the <ref>, not at the shape it names.
    let body = "    <shape type=\"sphere\" id=\"s\"/>\n    <shape type=\"cube\">\n        <ref id=\"s\"/>\n    </shape>";
    check(
        &dir,
        body,
        "<ref",
        &["<shape> (by reference) inside a shape", "expected <bsdf>"],
    );
    let body = "    <shape type=\"sphere\" id=\"s\"/>\n    <bsdf type=\"twosided\">\n        <ref id=\"s\"/>\n    </bsdf>";
    check(
        &dir,
        body,
        "<ref",
        &["<shape> (by reference) inside a twosided BSDF"],
    );
}

#[test]
fn a_bsdf_that_refers_to_itself_is_refused() {
    let dir = scratch("bsdfcycle");
    let body = "    <bsdf type=\"twosided\" id=\"t\">\n        <ref id=\"t\"/>\n    </bsdf>";
    check(
        &dir,
        body,
        "<bsdf type=\"twosided\"",
        &["BSDFs nest deeper than 8 levels", "refer back"],
    );
}

// ---------------------------------------------------------------------------------------------
// parameters

#[test]
fn a_misspelt_parameter_is_refused_with_a_suggestion() {
    let dir = scratch("alpah");
    let body = r#"    <bsdf type="roughconductor" id="metal">
        <float name="alpah" value="0.2"/>
    </bsdf>"#;
    let (path, msg) = check(
        &dir,
        body,
        "<float name=\"alpah\"",
        &[
            "unknown parameter 'alpah' of <bsdf type=\"roughconductor\">",
            "did you mean 'alpha'?",
            "supported: material, eta, k",
        ],
    );
    assert_cli_fails(&dir, &path, &msg);
    // No suggestion when nothing is close.
    let (_, msg) = check(
        &dir,
        "    <shape type=\"sphere\">\n        <float name=\"temperature\" value=\"1\"/>\n    </shape>",
        "<float name=\"temperature\"",
        &["unknown parameter 'temperature' of <shape type=\"sphere\">"],
    );
    assert!(!msg.contains("did you mean"), "{msg}");
}

#[test]
fn a_parameter_of_the_wrong_type_is_refused() {
    let dir = scratch("wrongtype");
    let body = r#"    <bsdf type="roughconductor" id="metal">
        <string name="alpha" value="0.2"/>
    </bsdf>"#;
    check(
        &dir,
        body,
        "<string",
        &[
            "parameter 'alpha' of <bsdf type=\"roughconductor\">",
            "must be <float> or <integer>, found <string>",
        ],
    );
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <rgb name=\"radius\" value=\"1\"/>\n    </shape>",
        "<rgb",
        &[
            "parameter 'radius' of <shape type=\"sphere\">",
            "found <rgb>",
        ],
    );
    check(
        &dir,
        "    <integrator type=\"path\">\n        <float name=\"max_depth\" value=\"3\"/>\n    </integrator>",
        "<float name=\"max_depth\"",
        &["parameter 'max_depth' of <integrator type=\"path\"> must be <integer>, found <float>"],
    );
}

#[test]
fn a_float_that_is_not_a_finite_number_is_refused() {
    let dir = scratch("float");
    for (v, what) in [
        ("abc", "is not a number"),
        ("", "is not a number"),
        ("1,5", "is not a number"),
        ("nan", "is not finite"),
        ("NaN", "is not finite"),
        ("inf", "is not finite"),
        ("-infinity", "is not finite"),
        ("1e400", "is not finite"),
    ] {
        let body = format!(
            "    <shape type=\"sphere\">\n        <float name=\"radius\" value=\"{v}\"/>\n    </shape>"
        );
        check(
            &dir,
            &body,
            "<float name=\"radius\"",
            &[&format!("parameter 'radius': {v:?} {what}")],
        );
    }
    // An integer that is not one.
    let text = scene(SPHERE).replace("value=\"8\"", "value=\"8.5\"");
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(
        &path,
        &path,
        pos(&text, "<integer name=\"width\""),
        &["parameter 'width': \"8.5\" is not an integer"],
    );
    // In a colour and in a transform operation.
    check(
        &dir,
        "    <bsdf type=\"diffuse\">\n        <rgb name=\"reflectance\" value=\"0.5, nan, 0.5\"/>\n    </bsdf>",
        "<rgb",
        &["parameter 'reflectance': \"nan\" is not finite"],
    );
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <transform name=\"to_world\">\n            <translate x=\"1\" y=\"inf\"/>\n        </transform>\n    </shape>",
        "<translate",
        &["<translate>: \"inf\" is not finite"],
    );
}

#[test]
fn a_nan_or_inf_in_a_matrix_is_refused() {
    let dir = scratch("matrix");
    for bad in ["nan", "inf", "-inf", "1e999"] {
        let body = format!(
            "    <shape type=\"sphere\">\n        <transform name=\"to_world\">\n            <matrix value=\"1 0 0 0 0 {bad} 0 0 0 0 1 0 0 0 0 1\"/>\n        </transform>\n    </shape>"
        );
        check(
            &dir,
            &body,
            "<matrix",
            &[&format!("<matrix>: {bad:?} is not finite")],
        );
    }
}

#[test]
fn a_matrix_with_15_numbers_is_refused() {
    let dir = scratch("matrix15");
    let body = "    <shape type=\"sphere\">\n        <transform name=\"to_world\">\n            <matrix value=\"1 0 0 0 0 1 0 0 0 0 1 0 0 0 0\"/>\n        </transform>\n    </shape>";
    check(
        &dir,
        body,
        "<matrix",
        &["<matrix> needs 16 (or 9) numbers, found 15"],
    );
    let body = body.replace("0 0 0 0\"", "0 0 0 2\"");
    let body = body.replace(
        "1 0 0 0 0 1 0 0 0 0 1 0 0 0 2",
        "1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 2",
    );
    check(
        &dir,
        &body,
        "<matrix",
        &["last row is [0.0, 0.0, 0.0, 2.0]", "projective"],
    );
}

#[test]
fn a_singular_to_world_is_refused_on_every_kind_of_object() {
    let dir = scratch("singular");
    let flat = "        <transform name=\"to_world\">\n            <scale x=\"1\" y=\"0\" z=\"1\"/>\n        </transform>\n";
    // Analytic and built-in triangle shapes.
    for kind in ["sphere", "rectangle", "cube", "disk", "cylinder"] {
        let body = format!("    <shape type=\"{kind}\">\n{flat}    </shape>");
        check_nth(
            &dir,
            &body,
            "<transform name=\"to_world\">",
            1,
            &[&format!("to_world of <shape type=\"{kind}\"> is singular")],
        );
    }
    // A mesh.
    std::fs::write(dir.join("tri.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let body = format!(
        "    <shape type=\"obj\">\n        <string name=\"filename\" value=\"tri.obj\"/>\n{flat}    </shape>"
    );
    check_nth(
        &dir,
        &body,
        "<transform name=\"to_world\">",
        1,
        &["to_world of <shape type=\"obj\"> is singular"],
    );
    // The sensor: a zero x scale used to be reported as a mirrored image.
    let text = scene(SPHERE).replace(
        "<lookat origin=\"0, 0, 5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>",
        "<scale x=\"0\"/>\n            <lookat origin=\"0, 0, 5\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>",
    );
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(
        &path,
        &path,
        pos(&text, "<transform name=\"to_world\">"),
        &["to_world of <sensor type=\"perspective\"> is singular"],
    );
    // A point light's to_world only moves a point: a singular one is fine there (Mitsuba
    // uses only its translation), so it loads.
}

// ---------------------------------------------------------------------------------------------
// references, ids, parameters, includes

#[test]
fn a_ref_to_a_missing_id_is_refused() {
    let dir = scratch("ref");
    let (path, msg) = check(
        &dir,
        "    <shape type=\"sphere\">\n        <ref id=\"gold\"/>\n    </shape>",
        "<ref",
        &["<ref id=\"gold\">: no object has id \"gold\""],
    );
    assert_cli_fails(&dir, &path, &msg);
}

#[test]
fn a_duplicate_id_names_both_places() {
    let dir = scratch("dupid");
    let body = "    <bsdf type=\"diffuse\" id=\"a\"/>\n    <bsdf type=\"conductor\" id=\"a\"/>";
    let text = scene(body);
    let (l, c) = pos(&text, "<bsdf type=\"diffuse\"");
    let (path, _) = check(
        &dir,
        body,
        "<bsdf type=\"conductor\"",
        &["id \"a\" is used twice"],
    );
    let msg = load_err(&path);
    assert!(
        msg.ends_with(&format!("(first at {path}:{l}:{c})")),
        "{msg}"
    );
}

#[test]
fn an_undefined_parameter_is_refused() {
    let dir = scratch("param");
    let (path, msg) = check(
        &dir,
        "    <shape type=\"sphere\">\n        <float name=\"radius\" value=\"$r\"/>\n    </shape>",
        "<float name=\"radius\"",
        &[
            "parameter $r is not defined",
            "<default name=\"r\"",
            "-D r=",
        ],
    );
    assert_cli_fails(&dir, &path, &msg);
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <float name=\"radius\" value=\"$\"/>\n    </shape>",
        "<float name=\"radius\"",
        &["'$' without a parameter name"],
    );
    // With the parameter given on the command line, the same file loads.
    let text = scene(&SPHERE.replace("value=\"1\"", "value=\"$r\""));
    let path = put(&dir, "scene.xml", &text);
    assert!(luch::load_scene(&path).is_err());
    luch::load_scene_with(&path, &[("r".into(), "2".into())]).unwrap();
    let out = luch_in(&dir, &["render", &path, "-D", "r=2", "-o", "ok.png", "-q"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(dir.join("ok.png").is_file());
}

#[test]
fn an_include_of_a_missing_file_is_refused() {
    let dir = scratch("incmissing");
    let (_, msg) = check(
        &dir,
        "    <include filename=\"parts/absent.xml\"/>",
        "<include",
        &["cannot read", "absent.xml"],
    );
    assert!(
        msg.contains(&dir.join("parts/absent.xml").display().to_string()),
        "{msg}"
    );
}

#[test]
fn an_include_cycle_is_refused_and_its_files_named() {
    let dir = scratch("inccycle");
    let a = "<scene version=\"3.0.0\">\n    <include filename=\"b.xml\"/>\n</scene>\n";
    let b = "<scene version=\"3.0.0\">\n\n    <include filename=\"a.xml\"/>\n</scene>\n";
    put(&dir, "b.xml", b);
    let pa = put(&dir, "a.xml", a);
    // The include that closes the cycle, in b.xml, is where it is reported.
    let pb = dir.join("b.xml").to_str().unwrap().to_string();
    assert_fails_at(
        &pa,
        &pb,
        (3, 5),
        &["cycle of includes", "a.xml → ", "b.xml → ", "a.xml"],
    );
    // A file that includes itself.
    let pc = put(
        &dir,
        "c.xml",
        "<scene version=\"3.0.0\"><include filename=\"c.xml\"/></scene>",
    );
    assert_fails_at(&pc, &pc, (1, 24), &["includes itself"]);
}

#[test]
fn faults_inside_an_included_file_name_that_file() {
    let dir = scratch("incfault");
    let part = "<scene version=\"3.0.0\">\n    <bsdf type=\"velvet\"/>\n</scene>\n";
    let pp = put(&dir, "part.xml", part);
    let text = scene("    <include filename=\"part.xml\"/>");
    let path = put(&dir, "scene.xml", &text);
    assert_fails_at(&path, &pp, (2, 5), &["BSDF \"velvet\" is not supported"]);
    // Malformed XML in the included file: the include's position, then the file's own.
    put(
        &dir,
        "part.xml",
        "<scene version=\"3.0.0\">\n    <bsdf type=\"diffuse\">\n</scene>\n",
    );
    let msg = assert_fails_at(&path, &path, pos(&text, "<include"), &["malformed XML"]);
    assert!(msg.contains(&format!("{pp}:3:")), "{msg}");
    // Non-UTF-8 included file: both positions.
    put(
        &dir,
        "part.xml",
        b"<scene version=\"3.0.0\">\n  <!-- \xfe -->\n</scene>\n",
    );
    let msg = assert_fails_at(&path, &path, pos(&text, "<include"), &["not UTF-8"]);
    assert!(msg.contains(&format!("{pp}:2:8: not UTF-8")), "{msg}");
}

// ---------------------------------------------------------------------------------------------
// meshes

#[test]
fn a_missing_mesh_file_is_refused() {
    let dir = scratch("nomesh");
    for kind in ["obj", "ply", "serialized"] {
        let body = format!(
            "    <shape type=\"{kind}\">\n        <string name=\"filename\" value=\"meshes/gone.{kind}\"/>\n    </shape>"
        );
        let (path, msg) = check(
            &dir,
            &body,
            &format!("<shape type=\"{kind}\""),
            &[&format!("<shape type=\"{kind}\">"), "gone.", "No such file"],
        );
        if kind == "obj" {
            assert_cli_fails(&dir, &path, &msg);
        }
    }
    check(
        &dir,
        "    <shape type=\"obj\"/>",
        "<shape",
        &["<shape type=\"obj\"> needs a 'filename'"],
    );
}

fn triangle_mesh(name: &str) -> SerializedMesh {
    SerializedMesh {
        name: name.into(),
        positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0]],
        triangles: vec![[0, 1, 2], [2, 1, 3]],
        ..Default::default()
    }
}

#[test]
fn a_truncated_or_corrupt_serialized_file_is_refused() {
    let dir = scratch("serialized");
    let bytes = write_serialized(&[triangle_mesh("quad")], false);
    let body = "    <shape type=\"serialized\">\n        <string name=\"filename\" value=\"m.serialized\"/>\n    </shape>";
    std::fs::write(dir.join("m.serialized"), &bytes).unwrap();
    let ok = put(&dir, "scene.xml", scene(body));
    luch::load_scene(&ok).unwrap();
    let mesh = dir.join("m.serialized").display().to_string();
    // Cut at every length: each one is an error naming the shape, the file and mesh 0.
    for cut in 0..bytes.len() - 12 {
        std::fs::write(dir.join("m.serialized"), &bytes[..cut]).unwrap();
        check(
            &dir,
            body,
            "<shape",
            &[
                "<shape type=\"serialized\">",
                &format!("{mesh}: mesh 0: byte "),
            ],
        );
    }
    // A flipped byte inside the compressed stream.
    let mut bad = bytes.clone();
    bad[10] ^= 0x40;
    std::fs::write(dir.join("m.serialized"), &bad).unwrap();
    check(&dir, body, "<shape", &[&format!("{mesh}: mesh 0: byte ")]);
    // Not a .serialized file at all.
    std::fs::write(dir.join("m.serialized"), b"ply\nformat ascii 1.0\n").unwrap();
    check(
        &dir,
        body,
        "<shape",
        &[&format!("{mesh}: mesh 0: byte 0"), "0x041C"],
    );
}

#[test]
fn a_mesh_index_out_of_range_is_refused() {
    let dir = scratch("index");
    // shape_index past the file's meshes.
    let bytes = write_serialized(&[triangle_mesh("a"), triangle_mesh("b")], false);
    std::fs::write(dir.join("m.serialized"), &bytes).unwrap();
    let mesh = dir.join("m.serialized").display().to_string();
    let body = |i: i64| {
        format!("    <shape type=\"serialized\">\n        <string name=\"filename\" value=\"m.serialized\"/>\n        <integer name=\"shape_index\" value=\"{i}\"/>\n    </shape>")
    };
    luch::load_scene(&put(&dir, "scene.xml", scene(&body(1)))).unwrap();
    check(
        &dir,
        &body(2),
        "<shape",
        &[&format!("{mesh}: mesh 2: byte "), "2 meshes"],
    );
    check(
        &dir,
        &body(-1),
        "<integer name=\"shape_index\"",
        &["shape_index -1 is out of range"],
    );
    // A triangle index ≥ the vertex count inside a .serialized mesh.
    let mut m = triangle_mesh("bad");
    m.triangles[1] = [2, 1, 4];
    std::fs::write(dir.join("m.serialized"), write_serialized(&[m], false)).unwrap();
    check(
        &dir,
        &body(0),
        "<shape",
        &[&format!("{mesh}: mesh 0: "), "4", "vertex"],
    );
    // An OBJ face index out of range.
    std::fs::write(dir.join("bad.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n").unwrap();
    let body = "    <shape type=\"obj\">\n        <string name=\"filename\" value=\"bad.obj\"/>\n    </shape>";
    check(
        &dir,
        body,
        "<shape",
        &[
            "<shape type=\"obj\">",
            "bad.obj: line 4: ",
            "vertex index 4",
            "3 vertices",
        ],
    );
}

// ---------------------------------------------------------------------------------------------
// what luch refuses by design

#[test]
fn an_area_emitter_at_top_level_is_refused() {
    let dir = scratch("area");
    check(
        &dir,
        "    <emitter type=\"area\">\n        <rgb name=\"radiance\" value=\"1\"/>\n    </emitter>",
        "<emitter",
        &["an area emitter must be inside the <shape> that emits"],
    );
}

/// A diffuse BSDF whose reflectance is a bitmap with `params` (inside a shape).
fn bitmap_shape(params: &str) -> String {
    format!(
        "    <shape type=\"sphere\">\n        <bsdf type=\"diffuse\">\n            <texture type=\"bitmap\" name=\"reflectance\">\n{params}\n            </texture>\n        </bsdf>\n    </shape>"
    )
}

/// 2×1 RGB PNG bytes (texels (255, 0, 0) and (0, 0, 255)), made with the image crate.
fn tiny_png() -> Vec<u8> {
    let img = image::RgbImage::from_fn(2, 1, |x, _| {
        image::Rgb(if x == 0 { [255, 0, 0] } else { [0, 0, 255] })
    });
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

#[test]
fn bitmaps_load_relative_to_the_scene_file_once_per_file() {
    let dir = scratch("bitmap-ok");
    std::fs::create_dir_all(dir.join("tex")).unwrap();
    std::fs::write(dir.join("tex/t.png"), tiny_png()).unwrap();
    let file = "<string name=\"filename\" value=\"tex/t.png\"/>";
    // Two shapes name the file (one as ../DIR/tex/./t.png): one image; `raw` decodes anew.
    let other = format!(
        "<string name=\"filename\" value=\"../{}/tex/./t.png\"/>\
         <string name=\"wrap_mode\" value=\"clamp\"/>",
        dir.file_name().unwrap().to_str().unwrap()
    );
    let body = format!(
        "{}\n{}\n{}",
        bitmap_shape(file),
        bitmap_shape(&other),
        bitmap_shape(&format!("{file}<boolean name=\"raw\" value=\"true\"/>")),
    );
    let text = scene(&body);
    // Loaded from another working directory: the path is the XML file's directory's.
    let sf = parse_scene_file("scene.xml", &text, &dir).unwrap();
    let images: Vec<_> = sf
        .scene
        .materials
        .iter()
        .map(|m| match &m.textures[0].texture {
            luch::scene::desc::TextureDesc::Bitmap { image, .. } => image.0.clone(),
            t => panic!("{t:?}"),
        })
        .collect();
    assert_eq!(images.len(), 3);
    assert!(std::sync::Arc::ptr_eq(&images[0], &images[1]));
    assert!(!std::sync::Arc::ptr_eq(&images[0], &images[2]));
    // The sRGB decode and raw: 255 → 1 either way, the material's constant the mean luminance.
    assert_eq!(images[0].texel(0, 0), [1.0, 0.0, 0.0]);
    assert_eq!(images[2].texel(1, 0), [0.0, 0.0, 1.0]);
    let mean = (0.212671 + 0.072169) / 2.0;
    assert!((images[0].mean - mean).abs() < 1e-6);
}

#[test]
fn bad_bitmaps_are_refused_at_their_texture() {
    let dir = scratch("bitmap");
    std::fs::write(dir.join("t.png"), tiny_png()).unwrap();
    std::fs::write(dir.join("bad.png"), b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR broken").unwrap();
    let name = |f: &str| format!("<string name=\"filename\" value=\"{f}\"/>");
    let (path, msg) = check(
        &dir,
        &bitmap_shape(&name("nope.png")),
        "<texture",
        &["texture \"bitmap\": cannot open", "nope.png"],
    );
    // The command line prints the same message and exits 1.
    assert_cli_fails(&dir, &path, &msg);
    check(
        &dir,
        &bitmap_shape(&name("bad.png")),
        "<texture",
        &["texture \"bitmap\": cannot decode image", "bad.png"],
    );
    check(
        &dir,
        &bitmap_shape(""),
        "<texture",
        &["texture \"bitmap\" needs a 'filename'"],
    );
    check(
        &dir,
        &bitmap_shape(&format!(
            "{}<string name=\"filter\" value=\"nearest\"/>",
            name("t.png")
        )),
        "<string name=\"filter\"",
        &["unknown parameter 'filter'"],
    );
    check(
        &dir,
        &bitmap_shape(&format!(
            "{}<string name=\"filter_type\" value=\"trilinear\"/>",
            name("t.png")
        )),
        "<string name=\"filter_type\"",
        &[
            "parameter 'filter_type'",
            "\"trilinear\" is not supported",
            "bilinear, nearest",
        ],
    );
    check(
        &dir,
        &bitmap_shape(&format!(
            "{}<string name=\"wrap_mode\" value=\"border\"/>",
            name("t.png")
        )),
        "<string name=\"wrap_mode\"",
        &["parameter 'wrap_mode'", "repeat, mirror, clamp"],
    );
    check(
        &dir,
        &bitmap_shape(&format!(
            "{}<string name=\"format\" value=\"fp16\"/>",
            name("t.png")
        )),
        "<string name=\"format\"",
        &["parameter 'format'", "\"fp16\" is not supported"],
    );
    check(
        &dir,
        &bitmap_shape(&format!(
            "{}<boolean name=\"raw\" value=\"maybe\"/>",
            name("t.png")
        )),
        "<boolean name=\"raw\"",
        &["parameter 'raw'", "not a boolean"],
    );
    // A broken top-level bitmap is reported even when nothing uses it.
    check(
        &dir,
        &format!(
            "    <texture type=\"bitmap\" id=\"t\">\n        {}\n    </texture>",
            name("gone.exr")
        ),
        "<texture",
        &["cannot open", "gone.exr"],
    );
    // The rough plastic's alpha (its tables need one α; Mitsuba refuses it too): not a
    // silently ignored object.
    check(
        &dir,
        "    <bsdf type=\"roughplastic\">\n        <texture type=\"checkerboard\" name=\"alpha\"/>\n    </bsdf>",
        "<texture",
        &["<texture> in <bsdf type=\"roughplastic\">", "(parameter 'alpha')", "rough dielectrics' alpha"],
    );
    // Both alpha and alpha_u, one of them a texture.
    check(
        &dir,
        "    <bsdf type=\"roughconductor\">\n        <float name=\"alpha\" value=\"0.2\"/>\n        <texture type=\"checkerboard\" name=\"alpha_u\"/>\n    </bsdf>",
        "<float name=\"alpha\"",
        &["give either 'alpha' or 'alpha_u' and 'alpha_v', not both"],
    );
}

#[test]
fn bad_checkerboards_are_refused() {
    let dir = scratch("checkerboard");
    let in_diffuse = |tex: &str| format!("    <bsdf type=\"diffuse\">\n        {tex}\n    </bsdf>");
    check(
        &dir,
        &in_diffuse("<texture type=\"wood\" name=\"reflectance\"/>"),
        "<texture",
        &["texture \"wood\" is not supported (supported: bitmap, checkerboard)"],
    );
    check(
        &dir,
        &in_diffuse(
            "<texture type=\"checkerboard\" name=\"reflectance\"><rgb name=\"colour0\" value=\"1\"/></texture>",
        ),
        "<rgb",
        &["unknown parameter 'colour0'", "did you mean 'color0'"],
    );
    // A texture inside a texture.
    check(
        &dir,
        &in_diffuse(
            "<texture type=\"checkerboard\" name=\"reflectance\"><texture type=\"checkerboard\" name=\"color0\"/></texture>",
        ),
        "<texture type=\"checkerboard\" name=\"color0\"",
        &["parameter 'color0'", "textures are not supported"],
    );
    check(
        &dir,
        &in_diffuse(
            "<texture type=\"checkerboard\" name=\"reflectance\"><transform name=\"to_uv\"><scale x=\"nan\"/></transform></texture>",
        ),
        "<scale",
        &["nan"],
    );
    // A <ref> to something that is not a texture.
    check(
        &dir,
        "    <bsdf type=\"diffuse\" id=\"b\"/>\n    <shape type=\"sphere\">\n        <bsdf type=\"diffuse\">\n            <ref name=\"reflectance\" id=\"b\"/>\n        </bsdf>\n    </shape>",
        "<ref",
        &["parameter 'reflectance'", "<bsdf> is not a texture"],
    );
    // The smooth dielectric has no tint to texture.
    check(
        &dir,
        "    <bsdf type=\"dielectric\">\n        <texture type=\"checkerboard\" name=\"specular_reflectance\"/>\n    </bsdf>",
        "<bsdf",
        &["dielectric with specular_reflectance or specular_transmittance"],
    );
}

/// `mask` (issue 14 item 5) needs its nested BSDF and an opacity in [0, 1].
#[test]
fn mask_needs_a_bsdf_and_an_opacity_in_range() {
    let dir = scratch("issue14");
    check(
        &dir,
        "    <bsdf type=\"mask\"/>",
        "<bsdf",
        &["mask needs a nested <bsdf>"],
    );
    check(
        &dir,
        "    <bsdf type=\"mask\">\n        <float name=\"opacity\" value=\"1.5\"/>\n        <bsdf type=\"diffuse\"/>\n    </bsdf>",
        "<bsdf",
        &["mask 'opacity' must be in [0, 1], found 1.5"],
    );
}

/// `bumpmap` / `normalmap` without their nested BSDF or texture, with a texture that is not a
/// bitmap, around a dielectric or another bump map, or inside a blend: errors at the element.
#[test]
fn bump_and_normal_map_errors_name_the_element() {
    let dir = scratch("bumpmap");
    let tex = "<texture type=\"checkerboard\"/>";
    let bmp = "<texture type=\"bitmap\"><string name=\"filename\" value=\"h.png\"/></texture>";
    image::GrayImage::new(2, 2).save(dir.join("h.png")).unwrap();
    let diffuse = "<bsdf type=\"diffuse\"/>";
    for kind in ["bumpmap", "normalmap"] {
        check(
            &dir,
            &format!("    <bsdf type=\"{kind}\">{tex}</bsdf>"),
            "<bsdf",
            &[&format!("{kind} needs a nested <bsdf>")],
        );
        check(
            &dir,
            &format!("    <bsdf type=\"{kind}\">{diffuse}</bsdf>"),
            "<bsdf",
            &[&format!("{kind} needs a nested <texture>")],
        );
        check(
            &dir,
            &format!("    <bsdf type=\"{kind}\">{bmp}<bsdf type=\"dielectric\"/></bsdf>"),
            "<bsdf",
            &["around a transmitting BSDF is not supported"],
        );
        check(
            &dir,
            &format!(
                "    <bsdf type=\"{kind}\">{bmp}<bsdf type=\"bumpmap\">{bmp}{diffuse}</bsdf></bsdf>"
            ),
            "<bsdf",
            &["around another bump or normal map"],
        );
    }
    check(
        &dir,
        &format!("    <bsdf type=\"bumpmap\">{tex}{diffuse}</bsdf>"),
        "<texture",
        &["a bumpmap's texture must be a bitmap"],
    );
    check(
        &dir,
        &format!(
            "    <bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.5\"/>{diffuse}\
             <bsdf type=\"bumpmap\">{bmp}{diffuse}</bsdf></bsdf>"
        ),
        "<bsdf type=\"bumpmap",
        &["a bumpmap or normalmap inside blendbsdf is not supported"],
    );
}

/// `envmap` errors: a missing, unreadable or non-HDR file, a negative scale, a to_world that
/// is no rotation, mis_compensation, an unknown parameter, a second environment; each at the
/// `<emitter>` (or the offending property), naming the file where there is one.
#[test]
fn envmap_errors_name_the_file_and_element() {
    let dir = scratch("envmap");
    let sky = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba/envmaps/sky.hdr");
    std::fs::copy(&sky, dir.join("sky.hdr")).unwrap();
    put(
        &dir,
        "broken.hdr",
        "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 4 +X 8\n\x01\x02",
    );
    put(&dir, "sky.png", "not a png");
    let env = |inner: &str| format!("    <emitter type=\"envmap\">\n{inner}\n    </emitter>");
    let missing = dir.join("nope.exr");
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"nope.exr\"/>"),
        "<emitter",
        &[
            "envmap: ",
            &missing.display().to_string(),
            "cannot open environment map",
        ],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"broken.hdr\"/>"),
        "<emitter",
        &["broken.hdr", "cannot read environment map"],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"sky.png\"/>"),
        "<emitter",
        &[
            "sky.png",
            "must be an OpenEXR (.exr) or Radiance HDR (.hdr) file",
        ],
    );
    check(
        &dir,
        &env("        <float name=\"scale\" value=\"1\"/>"),
        "<emitter",
        &["envmap: needs a 'filename'"],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"sky.hdr\"/>\n        <float name=\"scale\" value=\"-2\"/>"),
        "<float name=\"scale\"",
        &["envmap: scale -2 must be finite and >= 0"],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"sky.hdr\"/>\n        <transform name=\"to_world\"><scale value=\"2\"/></transform>"),
        "<emitter",
        &["sky.hdr", "to_world must be a rotation"],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"sky.hdr\"/>\n        <boolean name=\"mis_compensation\" value=\"true\"/>"),
        "<boolean name=\"mis",
        &["mis_compensation is not supported"],
    );
    check(
        &dir,
        &env("        <string name=\"filename\" value=\"sky.hdr\"/>\n        <float name=\"gamma\" value=\"2\"/>"),
        "<float name=\"gamma\"",
        &["unknown parameter 'gamma'", "filename, scale, to_world"],
    );
    let two = format!(
        "{}\n{}",
        env("        <string name=\"filename\" value=\"sky.hdr\"/>"),
        "    <emitter type=\"constant\"/>"
    );
    check(
        &dir,
        &two,
        "<emitter type=\"constant\"",
        &["a second environment emitter"],
    );
}

#[test]
fn media_are_refused() {
    let dir = scratch("media");
    for tag in ["medium", "phase", "volume"] {
        check(
            &dir,
            &format!("    <{tag} type=\"homogeneous\" id=\"m\"/>"),
            &format!("<{tag}"),
            &[&format!("<{tag}>: participating media are not supported")],
        );
    }
    check(
        &dir,
        "    <shape type=\"sphere\">\n        <medium type=\"homogeneous\" name=\"interior\"/>\n    </shape>",
        "<medium",
        &["media (interior/exterior) are not supported"],
    );
}

// ---------------------------------------------------------------------------------------------
// fuzz

/// SplitMix64 (Steele, Lea, Flood 2014): a fixed seed gives the same mutations on every run.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        luch::kernels::rng::splitmix64(&mut self.0)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

/// Strings that matter to the grammar and to the semantic layer, inserted at random.
const SPICE: &[&str] = &[
    "<",
    ">",
    "/>",
    "</",
    "\"",
    "'",
    "=",
    "&",
    "&amp;",
    "&#0;",
    "&#x110000;",
    "<!--",
    "-->",
    "<![CDATA[",
    "]]>",
    "<?",
    "?>",
    "$",
    "$spp",
    " ",
    "\n",
    ",",
    ":",
    "nan",
    "inf",
    "-1",
    "1e400",
    "0",
    "-0",
    "<ref id=\"x\"/>",
    "<shape type=\"sphere\"/>",
    "<include filename=\"nope.xml\"/>",
    "<default name=\"a\" value=\"$a\"/>",
    "<transform name=\"to_world\"><scale value=\"0\"/></transform>",
    "\u{feff}",
    "é",
];

/// Tag names to rename elements to.
const TAGS: &[&str] = &[
    "scene",
    "shape",
    "bsdf",
    "emitter",
    "sensor",
    "film",
    "rfilter",
    "sampler",
    "integrator",
    "texture",
    "medium",
    "ref",
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "spectrum",
    "point",
    "vector",
    "transform",
    "matrix",
    "lookat",
    "translate",
    "rotate",
    "scale",
    "default",
    "include",
    "lookAt",
    "srgb",
    "x",
];

/// One random edit of `v`.
fn mutate_once(rng: &mut Rng, v: &mut Vec<u8>) {
    let at = rng.below(v.len() + 1);
    match rng.below(8) {
        // Byte flip.
        0 if !v.is_empty() => {
            let k = rng.below(v.len());
            v[k] ^= 1 << rng.below(8);
        }
        // Deletion of a short span.
        1 if !v.is_empty() => {
            let end = (at + 1 + rng.below(24)).min(v.len());
            v.drain(at.min(end)..end);
        }
        // A duplicated span (duplicate elements, attributes, ids).
        2 if v.len() > 2 => {
            let a = rng.below(v.len());
            let b = (a + rng.below(200)).min(v.len());
            let piece = v[a..b].to_vec();
            v.splice(at..at, piece);
        }
        // Two attribute values swapped.
        3 => swap_values(rng, v),
        // A number replaced by nan, 1e400 or -1.
        4 => replace_number(rng, v),
        // A tag renamed.
        5 => rename_tag(rng, v),
        // Spice.
        _ => {
            let s = SPICE[rng.below(SPICE.len())];
            v.splice(at..at, s.bytes());
        }
    }
}

/// The spans (start, end) of every quoted attribute value.
fn values(v: &[u8]) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut i = 0;
    while i + 1 < v.len() {
        if v[i] == b'=' && v[i + 1] == b'"' {
            if let Some(len) = v[i + 2..].iter().position(|&b| b == b'"') {
                out.push((i + 2, i + 2 + len));
                i += 2 + len;
            }
        }
        i += 1;
    }
    out
}

fn swap_values(rng: &mut Rng, v: &mut Vec<u8>) {
    let spans = values(v);
    if spans.len() < 2 {
        return;
    }
    let (mut a, mut b) = (spans[rng.below(spans.len())], spans[rng.below(spans.len())]);
    if a.0 > b.0 {
        std::mem::swap(&mut a, &mut b);
    }
    if a.1 > b.0 {
        return;
    }
    let (va, vb) = (v[a.0..a.1].to_vec(), v[b.0..b.1].to_vec());
    v.splice(b.0..b.1, va);
    v.splice(a.0..a.1, vb);
}

fn replace_number(rng: &mut Rng, v: &mut Vec<u8>) {
    let starts: Vec<usize> = (0..v.len())
        .filter(|&i| v[i].is_ascii_digit() && (i == 0 || !v[i - 1].is_ascii_digit()))
        .collect();
    if starts.is_empty() {
        return;
    }
    let s = starts[rng.below(starts.len())];
    let e = s + v[s..]
        .iter()
        .position(|b| !(b.is_ascii_digit() || *b == b'.' || *b == b'e' || *b == b'-'))
        .unwrap_or(v.len() - s);
    let with = [
        "nan",
        "1e400",
        "-1",
        "inf",
        "0",
        "-nan",
        "1e-400",
        "4294967296",
    ][rng.below(8)];
    v.splice(s..e, with.bytes());
}

fn rename_tag(rng: &mut Rng, v: &mut Vec<u8>) {
    let starts: Vec<usize> = (0..v.len().saturating_sub(1))
        .filter(|&i| v[i] == b'<' && v[i + 1].is_ascii_alphabetic())
        .collect();
    if starts.is_empty() {
        return;
    }
    let s = starts[rng.below(starts.len())] + 1;
    let e = s + v[s..]
        .iter()
        .position(|b| !b.is_ascii_alphanumeric())
        .unwrap_or(v.len() - s);
    v.splice(s..e, TAGS[rng.below(TAGS.len())].bytes());
}

/// A scene that uses every plugin and feature the front end has (includes, defaults, refs,
/// every shape including `.serialized` and OBJ meshes, every BSDF, emitter, sensor, film,
/// rfilter and transform operation), written with its files into `dir`, so that mutations
/// reach every reader.
fn kitchen_sink(dir: &Path) -> Vec<u8> {
    let mesh = |n: &str| SerializedMesh {
        name: n.into(),
        positions: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        normals: Some(vec![[0.0, 0.0, 1.0]; 3]),
        uvs: Some(vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
        triangles: vec![[0, 1, 2]],
        ..Default::default()
    };
    std::fs::write(
        dir.join("m.serialized"),
        write_serialized(&[mesh("a"), mesh("b")], false),
    )
    .unwrap();
    std::fs::write(
        dir.join("tri.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("part.xml"),
        r#"<scene version="3.0.0">
    <bsdf type="roughplastic" id="rp">
        <float name="alpha" value="$r"/>
        <string name="distribution" value="ggx"/>
        <boolean name="nonlinear" value="true"/>
        <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.4"/>
    </bsdf>
</scene>
"#,
    )
    .unwrap();
    std::fs::write(dir.join("white.spd"), "# lambda value\n400 0.5\n700 0.6\n").unwrap();
    r#"<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <default name="spp" value="4"/>
    <default name="r" value="0.25"/>
    <include filename="part.xml"/>
    <integrator type="direct">
        <integer name="emitter_samples" value="2"/>
    </integrator>
    <sensor type="thinlens">
        <float name="fov" value="45"/>
        <string name="fov_axis" value="diagonal"/>
        <float name="aperture_radius" value="0.01"/>
        <float name="focus_distance" value="5"/>
        <transform name="to_world">
            <scale x="1" y="1" z="1"/>
            <rotate y="1" angle="10"/>
            <translate x="0.1" y="0" z="0"/>
            <matrix value="1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1"/>
            <lookat origin="0, 1, 6" target="0, 0, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="stratified">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="ldrfilm">
            <integer name="width" value="16"/>
            <integer name="height" value="12"/>
            <integer name="crop_offset_x" value="2"/>
            <integer name="crop_offset_y" value="1"/>
            <integer name="crop_width" value="10"/>
            <integer name="crop_height" value="9"/>
            <rfilter type="gaussian">
                <float name="stddev" value="0.4"/>
            </rfilter>
        </film>
    </sensor>
    <bsdf type="twosided" id="ts">
        <bsdf type="roughconductor">
            <string name="material" value="Au"/>
            <string name="distribution" value="ggx"/>
            <float name="alpha_u" value="0.1"/>
            <float name="alpha_v" value="0.3"/>
        </bsdf>
    </bsdf>
    <bsdf type="dielectric" id="glass">
        <string name="int_ior" value="bk7"/>
        <float name="ext_ior" value="1.0"/>
    </bsdf>
    <shape type="serialized">
        <string name="filename" value="m.serialized"/>
        <integer name="shape_index" value="1"/>
        <boolean name="face_normals" value="true"/>
        <ref id="ts"/>
    </shape>
    <shape type="obj">
        <string name="filename" value="tri.obj"/>
        <boolean name="flip_normals" value="true"/>
        <ref id="rp"/>
        <emitter type="area">
            <spectrum name="radiance" value="400:1, 500:2, 600:3, 700:4"/>
        </emitter>
    </shape>
    <shape type="cylinder">
        <point name="p0" x="0" y="0" z="0"/>
        <point name="p1" value="0, 1, 0"/>
        <float name="radius" value="0.2"/>
        <bsdf type="thindielectric">
            <float name="int_ior" value="1.33"/>
        </bsdf>
    </shape>
    <shape type="disk">
        <bsdf type="conductor">
            <rgb name="eta" value="0.2, 0.9, 1.1"/>
            <rgb name="k" value="3.9, 2.4, 2.2"/>
        </bsdf>
    </shape>
    <shape type="cube">
        <transform name="to_world">
            <scale value="0.3"/>
            <translate value="1, 0, 0"/>
        </transform>
        <bsdf type="plastic">
            <spectrum name="diffuse_reflectance" filename="white.spd"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-1" y="0" z="0"/>
        <float name="radius" value="0.4"/>
        <ref id="glass"/>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <rotate x="1" angle="90"/>
            <translate y="3"/>
        </transform>
        <bsdf type="roughdielectric">
            <float name="alpha" value="0.2"/>
        </bsdf>
        <emitter type="area">
            <rgb name="radiance" value="5"/>
        </emitter>
    </shape>
    <emitter type="point">
        <point name="position" x="0" y="4" z="0"/>
        <spectrum name="intensity" value="10"/>
    </emitter>
    <emitter type="constant">
        <rgb name="radiance" value="0.1, 0.1, 0.2"/>
    </emitter>
</scene>
"#
    .as_bytes()
    .to_vec()
}

/// The shared Cornell box (`../shared/data/scenes/cbox/cbox.xml`, or under `$LUCH_SHARED` when
/// that names the shared directory elsewhere), if it is mounted.
fn shared_cbox() -> Option<PathBuf> {
    let shared = std::env::var_os("LUCH_SHARED")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared"));
    let p = shared.join("data/scenes/cbox/cbox.xml");
    if p.is_file() {
        Some(p)
    } else {
        println!(
            "SKIPPED in the fuzz corpus: {} is absent (shared scene data not mounted)",
            p.display()
        );
        None
    }
}

/// 20k mutations of every Mitsuba XML file of tests/data/mitsuba (and the shared Cornell box):
/// each parses (and compiles) or fails with a message that starts with `NAME:LINE:COL: ` (NAME
/// the name it was parsed as, or an included file); none panics.
#[test]
fn fuzz_mutated_scenes_never_panic() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/mitsuba");
    let mut corpus: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    for e in std::fs::read_dir(&data).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "xml") {
            corpus.push((data.clone(), std::fs::read(&p).unwrap()));
        }
    }
    corpus.sort();
    assert!(corpus.len() >= 10, "tests/data/mitsuba has its scenes");
    let sink = scratch("fuzz-sink");
    corpus.push((sink.clone(), kitchen_sink(&sink)));
    if let Some(p) = shared_cbox() {
        corpus.push((
            p.parent().unwrap().to_path_buf(),
            std::fs::read(&p).unwrap(),
        ));
    }
    // Every unmutated file parses and compiles, or (a plugin this front end does not have
    // yet) fails with a position; its mutations are fuzzed all the same.
    for (dir, text) in &corpus {
        match parse_scene_file("fuzz.xml", std::str::from_utf8(text).unwrap(), dir) {
            Ok(s) => {
                CompiledScene::from_desc(&s.scene).unwrap();
            }
            Err(e) if *dir == sink => panic!("the kitchen-sink scene must load: {e}"),
            Err(e) => {
                assert!(has_position(&e.0, "fuzz.xml"), "{e}");
                println!(
                    "fuzz corpus: a file of {} does not load unmutated: {e}",
                    dir.display()
                );
            }
        }
    }
    let start = Instant::now();
    let mut rng = Rng(0x000D_EC0D_E5EE_D013);
    let (mut ok, mut err, mut positioned) = (0usize, 0usize, 0usize);
    // `LUCH_FUZZ_N` runs more (a long hunt, by hand); the test itself runs 20k.
    let n: usize = std::env::var("LUCH_FUZZ_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(20_000);
    for i in 0..n {
        let (dir, base) = &corpus[i % corpus.len()];
        let mut v = base.clone();
        for _ in 0..1 + rng.below(4) {
            mutate_once(&mut rng, &mut v);
        }
        let text = String::from_utf8_lossy(&v);
        let r = std::panic::catch_unwind(|| {
            parse_scene_file("fuzz.xml", &text, dir)
                .and_then(|s| CompiledScene::from_desc(&s.scene).map(|_| ()))
        });
        match r {
            Err(_) => panic!(
                "panic on mutation {i} of a file in {}:\n{text}",
                dir.display()
            ),
            Ok(Ok(())) => ok += 1,
            Ok(Err(e)) => {
                err += 1;
                let m = &e.0;
                if has_position(m, "fuzz.xml") {
                    positioned += 1;
                } else {
                    assert!(
                        names_a_file(m, dir),
                        "mutation {i}: the error has no file:line:col: {m:?}\n{text}"
                    );
                    if err - positioned <= 3 {
                        println!("fuzz: an error in an included file: {m}");
                    }
                }
            }
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "fuzz: {n} mutations of {} files in {secs:.2} s: {ok} Ok, {err} Err ({positioned} at \
         fuzz.xml:line:col, {} at an included file's line:col), 0 panics",
        corpus.len(),
        err - positioned
    );
    // Both outcomes occur: the mutations reach the semantic checks, and not all are fatal.
    assert!(ok > 500 && err > 5000, "{ok} Ok, {err} Err");
}

/// `NAME:LINE:COL: ` with LINE and COL positive integers.
fn has_position(m: &str, name: &str) -> bool {
    let Some(rest) = m.strip_prefix(name).and_then(|r| r.strip_prefix(':')) else {
        return false;
    };
    let mut it = rest.splitn(3, ':');
    let num = |s: Option<&str>| s.is_some_and(|s| s.parse::<u32>().is_ok_and(|n| n > 0));
    num(it.next()) && num(it.next()) && it.next().is_some_and(|r| r.starts_with(' '))
}

/// The message starts with `FILE:LINE:COL: `, FILE a file under `dir` (an included file).
fn names_a_file(m: &str, dir: &Path) -> bool {
    let d = dir.display().to_string();
    m.strip_prefix(&d)
        .and_then(|rest| rest.find(':'))
        .is_some_and(|i| has_position(m, &m[..d.len() + i]))
}

// ---------------------------------------------------------------------------------------------
// resource limits

/// 10 000 nested elements: refused at the nesting limit, no stack overflow, fast.
#[test]
fn deep_nesting_is_refused_quickly() {
    let n = 10_000;
    let mut text = String::from("<scene version=\"3.0.0\">\n");
    for _ in 0..n {
        text.push_str("<shape type=\"sphere\">");
    }
    for _ in 0..n {
        text.push_str("</shape>");
    }
    text.push_str("\n</scene>\n");
    let t = Instant::now();
    let e = parse_scene_file("deep.xml", &text, Path::new(".")).unwrap_err();
    let secs = t.elapsed().as_secs_f64();
    let limit = luch::scene::format::mitsuba::xml::MAX_ELEMENT_DEPTH;
    // The first element past the limit: depth 0 is <scene>, so it is the (limit+1)-th shape.
    let col = 1 + limit * "<shape type=\"sphere\">".len();
    assert_eq!(
        e.0,
        format!("deep.xml:2:{col}: elements nest deeper than {limit} levels")
    );
    println!("10k nested elements refused in {secs:.4} s");
    assert!(secs < 1.0, "{secs} s");
}

/// A 64 MiB attribute value and a 1-million-number spectrum parse in linear time; a 16 MiB
/// `<default>` substituted into many attributes is bounded by the scene's own size.
#[test]
fn huge_attributes_are_handled_in_linear_time() {
    let big = "x".repeat(64 << 20);
    let text = scene(&format!("    <shape type=\"sphere\" id=\"{big}\"/>"));
    let t = Instant::now();
    let r = parse_scene_file("big.xml", &text, Path::new("."));
    let secs = t.elapsed().as_secs_f64();
    // The id is a valid (if long) name: the scene loads, with it as the shape's name.
    assert!(r.is_ok_and(|s| s.scene.shapes[0].name.len() == 64 << 20));
    println!("64 MiB attribute parsed in {secs:.3} s");
    assert!(secs < 5.0, "{secs} s");
}

/// Entity expansion ("billion laughs") in a DTD is refused by roxmltree's limits, quickly.
#[test]
fn entity_expansion_is_bounded() {
    let mut dtd =
        String::from("<?xml version=\"1.0\"?>\n<!DOCTYPE scene [\n<!ENTITY a0 \"lol\">\n");
    for k in 1..10 {
        let refs = format!("&a{};", k - 1).repeat(10);
        dtd.push_str(&format!("<!ENTITY a{k} \"{refs}\">\n"));
    }
    dtd.push_str("]>\n<scene version=\"3.0.0\"><shape type=\"sphere\" id=\"&a9;\"/></scene>\n");
    let t = Instant::now();
    let e = parse_scene_file("lol.xml", &dtd, Path::new(".")).unwrap_err();
    let secs = t.elapsed().as_secs_f64();
    println!("entity expansion: {:?} in {secs:.4} s", e.0);
    assert!(e.0.starts_with("lol.xml:"), "{e}");
    assert!(secs < 1.0, "{secs} s");
}

/// Six files, each including the next ten times, would expand 10^5 + … files: the scene is
/// refused at the include past the limit (found here by walking the same include tree in the
/// same order), quickly.
#[test]
fn an_include_fan_out_is_bounded() {
    let dir = scratch("fanout");
    let (levels, fan) = (6usize, 10usize);
    for k in 0..levels {
        let mut t = String::from("<scene version=\"3.0.0\">\n");
        if k + 1 < levels {
            for _ in 0..fan {
                t.push_str(&format!("    <include filename=\"f{}.xml\"/>\n", k + 1));
            }
        }
        t.push_str("</scene>\n");
        put(&dir, &format!("f{k}.xml"), t);
    }
    let limit = luch::scene::format::mitsuba::xml::MAX_INCLUDES;
    // Pre-order walk: the (file, line) of the include whose expansion is number limit + 1.
    fn walk(
        k: usize,
        levels: usize,
        fan: usize,
        count: &mut usize,
        limit: usize,
    ) -> Option<(usize, usize)> {
        if k + 1 == levels {
            return None;
        }
        for i in 0..fan {
            *count += 1;
            if *count > limit {
                return Some((k, 2 + i));
            }
            if let Some(hit) = walk(k + 1, levels, fan, count, limit) {
                return Some(hit);
            }
        }
        None
    }
    let (file, line) = walk(0, levels, fan, &mut 0, limit).unwrap();
    let t = Instant::now();
    let root = dir.join("f0.xml").to_str().unwrap().to_string();
    let at = dir
        .join(format!("f{file}.xml"))
        .to_str()
        .unwrap()
        .to_string();
    assert_fails_at(
        &root,
        &at,
        (line as u32, 5),
        &[&format!("more than {limit} <include>s in all")],
    );
    let secs = t.elapsed().as_secs_f64();
    println!("include fan-out refused after {limit} includes in {secs:.3} s");
    assert!(secs < 5.0, "{secs} s");
}

/// A 1 MiB `<default>` substituted into 300 attributes would write 300 MiB: the 257th use is
/// refused (256 MiB is the limit), quickly.
#[test]
fn substitution_output_is_bounded() {
    let limit = luch::scene::format::mitsuba::xml::MAX_SUBSTITUTED;
    let big = "7".repeat(1 << 20);
    let mut body = format!("    <default name=\"big\" value=\"{big}\"/>\n");
    for _ in 0..300 {
        body.push_str("    <float name=\"x\" value=\"$big\"/>\n");
    }
    let text = scene(&body);
    let uses = limit / (1 << 20) + 1;
    let t = Instant::now();
    let e = parse_scene_file("subst.xml", &text, Path::new(".")).unwrap_err();
    let secs = t.elapsed().as_secs_f64();
    let (l, c) = pos_nth(&text, "<float name=\"x\"", uses - 1);
    assert_eq!(
        e.0,
        format!(
            "subst.xml:{l}:{c}: $big: parameter substitution writes more than {} MiB of \
             attribute text in all",
            limit >> 20
        )
    );
    println!("substitution refused at use {uses} in {secs:.3} s");
    assert!(secs < 5.0, "{secs} s");
}

/// A UTF-8 byte-order mark (Windows editors write one) is not an error, and does not shift
/// the columns of the first line.
#[test]
fn a_byte_order_mark_is_accepted() {
    let dir = scratch("bom");
    let text = scene(SPHERE);
    let path = put(&dir, "scene.xml", format!("\u{feff}{text}"));
    luch::load_scene(&path).unwrap();
    let path = put(&dir, "scene.xml", "\u{feff}<scen version=\"3.0.0\"/>");
    assert_fails_at(&path, &path, (1, 1), &["the root element is <scen>"]);
    let path = put(&dir, "scene.xml", b"\xef\xbb\xbf<scene version=\"\xff\"/>");
    assert_fails_at(&path, &path, (1, 17), &["not UTF-8 text (byte 19)"]);
}
