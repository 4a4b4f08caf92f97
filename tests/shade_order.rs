//! Material-coherent shading (issue 15 item 2): sorting each bounce's queue by the material
//! kind of its hits (`ShadeOrder::Sorted`) changes only the order the rows are shaded in, never
//! a number: every path's random numbers are keyed by (pixel, sample, bounce) and its radiance
//! is added per slot in bounce order. So the image must be bit-identical to the queue order's,
//! for any thread count, wave size and sample sequence, on a scene with the spaceship's mix of
//! kinds (diffuse with a texture, rough conductor, rough dielectric, rough plastic, a blend, a
//! smooth dielectric, an emitter); and the sort itself must group rows by kind, stably, moving
//! every column of a row together.

use luch::film::PixelSums;
use luch::integrator::RenderSettings;
use luch::ray::queue::{HitQueue, RayQueue, NO_HIT};
use luch::scene::desc::SampleSequence;
use luch::scene::CompiledScene;
use luch::wavefront::paths::PathRows;
use luch::wavefront::shade::tables::{MATERIAL_KINDS, MATERIAL_NAMES, MAT_BLACK, W_MATERIAL};
use luch::wavefront::shade::{ShadeOrder, ShadeTables, NO_PATH};
use luch::wavefront::sort::{sort_by_material, SortScratch, SORT_GROUPS};
use std::path::{Path, PathBuf};

const MIX_XML: &str = r#"<?xml version="1.0" encoding="utf-8"?>
<scene version="3.0.0">
    <integrator type="path">
        <integer name="max_depth" value="8"/>
        <integer name="rr_depth" value="3"/>
    </integrator>
    <sensor type="perspective">
        <float name="fov" value="50"/>
        <transform name="to_world">
            <lookat origin="0, 2.5, 7" target="0, 0.8, 0" up="0, 1, 0"/>
        </transform>
        <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="48"/>
            <integer name="height" value="32"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <shape type="rectangle">
        <transform name="to_world"><scale value="5"/><rotate x="1" angle="-90"/></transform>
        <bsdf type="diffuse">
            <texture type="checkerboard" name="reflectance">
                <rgb name="color0" value="0.8, 0.8, 0.8"/>
                <rgb name="color1" value="0.1, 0.2, 0.1"/>
                <transform name="to_uv"><scale x="6" y="6"/></transform>
            </texture>
        </bsdf>
    </shape>
    <shape type="rectangle">
        <transform name="to_world">
            <scale value="0.8"/>
            <lookat origin="2, 5, 3" target="0, 1, 0" up="0, 1, 0"/>
        </transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0, 0, 0"/></bsdf>
        <emitter type="area"><rgb name="radiance" value="25, 25, 25"/></emitter>
    </shape>
    <shape type="sphere">
        <point name="center" x="-2.2" y="0.8" z="0"/><float name="radius" value="0.8"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.25"/>
            <string name="material" value="Cu"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="-0.6" y="0.8" z="0.4"/><float name="radius" value="0.8"/>
        <bsdf type="roughdielectric">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.15"/>
            <float name="int_ior" value="1.5"/>
            <float name="ext_ior" value="1.0"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="1.0" y="0.8" z="0"/><float name="radius" value="0.8"/>
        <bsdf type="roughplastic">
            <string name="distribution" value="beckmann"/>
            <float name="alpha" value="0.3"/>
            <rgb name="diffuse_reflectance" value="0.6, 0.2, 0.1"/>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="2.4" y="0.6" z="0.8"/><float name="radius" value="0.6"/>
        <bsdf type="blendbsdf">
            <float name="weight" value="0.4"/>
            <bsdf type="diffuse"><rgb name="reflectance" value="0.2, 0.5, 0.8"/></bsdf>
            <bsdf type="roughconductor">
                <string name="distribution" value="ggx"/>
                <float name="alpha" value="0.2"/>
                <string name="material" value="Au"/>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="sphere">
        <point name="center" x="0.2" y="0.4" z="1.8"/><float name="radius" value="0.4"/>
        <bsdf type="dielectric">
            <float name="int_ior" value="1.5"/>
            <float name="ext_ior" value="1.0"/>
        </bsdf>
    </shape>
</scene>
"#;

/// The mix scene, written once per test process.
fn mix_scene() -> (CompiledScene, RenderSettings) {
    let dir = std::env::temp_dir().join(format!("luch-shade-order-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("mix.xml");
    std::fs::write(&file, MIX_XML).unwrap();
    luch::load_scene(file.to_str().unwrap()).unwrap()
}

fn same_bits(a: &[PixelSums], b: &[PixelSums]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| x.sum == y.sum && x.sum_sq == y.sum_sq)
}

/// (film sums, shade counts per kind) of a render with `order`.
fn render(
    scene: &CompiledScene,
    base: &RenderSettings,
    order: ShadeOrder,
    threads: usize,
    wave_paths: usize,
) -> (Vec<PixelSums>, [u64; MATERIAL_KINDS]) {
    let mut s = base.clone();
    s.shade_order = order;
    s.threads = Some(threads);
    s.wave_paths = wave_paths;
    let image = luch::render(scene, &s, None).unwrap();
    let t_sort = image.stats().t_sort;
    let sorts =
        order == ShadeOrder::Sorted && luch::wavefront::sort::worth_sorting(&scene.features);
    assert_eq!(t_sort > 0.0, sorts, "{order:?}: time in the sort {t_sort}");
    (image.film().sums(), image.stats().shade.by_material)
}

#[test]
fn sorted_shading_is_bit_identical_to_queue_order() {
    let (scene, mut base) = mix_scene();
    base.spp = 4;
    base.seed = 11;
    for sequence in [SampleSequence::Independent, SampleSequence::Sobol] {
        base.sequence = sequence;
        let (want, kinds) = render(&scene, &base, ShadeOrder::Queue, 1, 4096);
        assert!(want.iter().any(|p| p.sum[0] > 0), "the render is black");
        // The mix the test is about: at least five kinds shaded.
        let shaded: Vec<_> = (0..MATERIAL_KINDS)
            .filter(|&k| kinds[k] > 0)
            .map(|k| MATERIAL_NAMES[k])
            .collect();
        for k in [
            "diffuse",
            "roughconductor",
            "roughdielectric",
            "roughplastic",
        ] {
            assert!(shaded.contains(&k), "{k} not shaded: {shaded:?}");
        }
        for (threads, wave) in [(1, 4096), (2, 4096), (2, 333), (1, 16)] {
            let (got, got_kinds) = render(&scene, &base, ShadeOrder::Sorted, threads, wave);
            assert!(
                same_bits(&want, &got),
                "{sequence:?}: sorted, {threads} threads, waves of {wave}: image differs"
            );
            assert_eq!(got_kinds, kinds, "{sequence:?}: other shade counts");
        }
        let (q2, _) = render(&scene, &base, ShadeOrder::Queue, 2, 4096);
        assert!(same_bits(&want, &q2), "queue order, 2 threads differs");
    }
    // The comparison can fail: another seed is another image.
    base.seed = 12;
    let (other, _) = render(&scene, &base, ShadeOrder::Sorted, 2, 4096);
    base.seed = 11;
    let (want, _) = render(&scene, &base, ShadeOrder::Sorted, 2, 4096);
    assert!(
        !same_bits(&want, &other),
        "another seed gives the same image"
    );
}

/// The spaceship itself (shared data; skipped where it is absent), at 1/4 size.
#[test]
fn sorted_shading_is_bit_identical_on_the_spaceship() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let file: PathBuf = root.join("../shared/data/scenes/spaceship/spaceship-mitsuba3.xml");
    let file = if file.exists() {
        file
    } else {
        PathBuf::from("/work/shared/data/scenes/spaceship/spaceship-mitsuba3.xml")
    };
    if !file.exists() {
        println!("spaceship: SKIPPED: the shared data is absent");
        return;
    }
    let (scene, mut base) = luch::load_scene(file.to_str().unwrap()).unwrap();
    (base.width, base.height, base.spp) = (160, 90, 2);
    let (want, kinds) = render(&scene, &base, ShadeOrder::Queue, 1, 4096);
    assert!(kinds.iter().filter(|&&c| c > 0).count() >= 3, "{kinds:?}");
    for threads in [1, 2] {
        let (got, _) = render(&scene, &base, ShadeOrder::Sorted, threads, 4096);
        assert!(
            same_bits(&want, &got),
            "spaceship: sorted, {threads} threads: image differs"
        );
    }
}

/// The sort's own contract on a hand-made queue: rows grouped by kind (misses and empty rows
/// last), stable within a group, every column of a row moved together; one group only: no
/// sort (false).
#[test]
fn sort_groups_rows_by_kind_stably_and_moves_whole_rows() {
    let (scene, _) = mix_scene();
    let t = ShadeTables::new(&scene);
    let kind_of = |p: u32| t.materials[t.prims[p as usize].0[W_MATERIAL] as usize].kind;
    // One primitive per kind the scene has.
    let mut by_kind: Vec<(u32, u32)> = Vec::new();
    for p in 0..t.prims.len() as u32 {
        if !by_kind.iter().any(|&(k, _)| k == kind_of(p)) {
            by_kind.push((kind_of(p), p));
        }
    }
    assert!(by_kind.len() >= 5, "kinds {by_kind:?}");
    // 103 rows (not a multiple of the lanes): kinds cycling with a stride, misses and an
    // empty row among them; every column tagged with the row number.
    let n = 103usize;
    let (mut rays, mut hits, mut rows) = (
        RayQueue::default(),
        HitQueue::default(),
        PathRows::default(),
    );
    rays.set_len(n);
    hits.set_len(n);
    rows.set_len(n);
    for i in 0..n {
        let f = i as f32;
        (rays.ox[i], rays.oy[i], rays.oz[i]) = (f, f + 0.25, f + 0.5);
        (rays.dx[i], rays.dy[i], rays.dz[i]) = (-f, -f - 0.25, -f - 0.5);
        (rays.tmin[i], rays.tmax[i]) = (f * 1e-3, f * 10.0);
        rays.path[i] = if i == 50 { NO_PATH } else { 1000 + i as u32 };
        hits.prim[i] = if i % 7 == 3 {
            NO_HIT
        } else {
            by_kind[(i * 5) % by_kind.len()].1
        };
        (hits.t[i], hits.u[i], hits.v[i]) = (f * 2.0, f * 0.001, f * 0.002);
        (rows.tr[i], rows.tg[i], rows.tb[i]) = (f * 3.0, f * 4.0, f * 5.0);
        rows.depth[i] = i as u32 * 7;
        rows.last_pdf[i] = f * 6.0;
        rows.rng[i] = i as u32 * 11;
        rows.eta2[i] = f * 8.0;
        (rows.cone_w[i], rows.cone_g[i]) = (f * 9.0, f * 10.0);
    }
    let group = |i: usize| -> usize {
        if hits.prim[i] == NO_HIT || rays.path[i] == NO_PATH {
            MATERIAL_KINDS
        } else {
            kind_of(hits.prim[i]) as usize
        }
    };
    // The expected order: by group, then by row.
    let mut want: Vec<usize> = (0..n).collect();
    want.sort_by_key(|&i| (group(i), i));
    assert!(
        want != (0..n).collect::<Vec<_>>(),
        "the test queue is sorted already"
    );
    let mut scratch = SortScratch::default();
    let (mut sr, mut sh, mut sw) = (
        RayQueue::default(),
        HitQueue::default(),
        PathRows::default(),
    );
    // Twice: the second sort reuses the buffers the first one grew.
    for _ in 0..2 {
        assert!(sort_by_material(
            &t,
            &rays,
            &hits,
            &rows,
            &mut scratch,
            &mut sr,
            &mut sh,
            &mut sw
        ));
        assert_eq!((sr.len(), sh.len(), sw.len()), (n, n, n));
        for (k, &i) in want.iter().enumerate() {
            let f = i as f32;
            assert_eq!(
                (sr.ox[k], sr.oy[k], sr.oz[k], sr.dx[k], sr.dy[k], sr.dz[k]),
                (rays.ox[i], rays.oy[i], rays.oz[i], rays.dx[i], rays.dy[i], rays.dz[i]),
                "row {k} (from {i})"
            );
            assert_eq!(
                (sr.tmin[k], sr.tmax[k], sr.path[k]),
                (f * 1e-3, f * 10.0, rays.path[i])
            );
            assert_eq!(
                (sh.t[k], sh.prim[k], sh.u[k], sh.v[k]),
                (hits.t[i], hits.prim[i], hits.u[i], hits.v[i])
            );
            assert_eq!(
                (
                    sw.tr[k],
                    sw.tg[k],
                    sw.tb[k],
                    sw.depth[k],
                    sw.last_pdf[k],
                    sw.rng[k]
                ),
                (
                    f * 3.0,
                    f * 4.0,
                    f * 5.0,
                    i as u32 * 7,
                    f * 6.0,
                    i as u32 * 11
                )
            );
            assert_eq!(
                (sw.eta2[k], sw.cone_w[k], sw.cone_g[k]),
                (f * 8.0, f * 9.0, f * 10.0)
            );
        }
        // Groups come in MAT_* order, misses last.
        let groups: Vec<usize> = want.iter().map(|&i| group(i)).collect();
        assert!(groups.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(*groups.last().unwrap(), SORT_GROUPS - 1);
    }
    // One BSDF kind (and misses): nothing to sort.
    let p0 = by_kind.iter().find(|&&(k, _)| k != MAT_BLACK).unwrap().1;
    for i in 0..n {
        if hits.prim[i] != NO_HIT {
            hits.prim[i] = p0;
        }
    }
    assert!(!sort_by_material(
        &t,
        &rays,
        &hits,
        &rows,
        &mut scratch,
        &mut sr,
        &mut sh,
        &mut sw
    ));
}

/// A scene of one BSDF kind (Cornell: diffuse, and a black light) never sorts: no time in
/// the sort, the same image.
#[test]
fn one_kind_scenes_do_not_sort() {
    let (scene, mut base) = luch::load_scene("cornell").unwrap();
    assert!(!luch::wavefront::sort::worth_sorting(&scene.features));
    (base.width, base.height, base.spp) = (32, 32, 2);
    let (want, _) = render(&scene, &base, ShadeOrder::Queue, 2, 4096);
    let (got, _) = render(&scene, &base, ShadeOrder::Sorted, 2, 4096);
    assert!(same_bits(&want, &got), "cornell: sorted differs");
    let (mix, _) = mix_scene();
    assert!(luch::wavefront::sort::worth_sorting(&mix.features));
    // Several kinds but no microfacet one: not sorted either (measured not to pay).
    let prims = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/primitives.toml");
    let (prims, _) = luch::load_scene(prims.to_str().unwrap()).unwrap();
    assert!(prims.features.diffuse && prims.features.mirror && prims.features.dielectric);
    assert!(!luch::wavefront::sort::worth_sorting(&prims.features));
    // The default sorts.
    assert_eq!(RenderSettings::default().shade_order, ShadeOrder::Sorted);
}
