//! The image is a function of (scene, seed, spp) only: bit-identical for 1 or 2 threads, any
//! tile size, any wave (queue) size and any split of the samples into passes.

use luch::accel::soup::TriangleSoup;
use luch::film::PixelSums;
use luch::integrator::path::render;
use luch::integrator::RenderSettings;
use luch::scene::cornell;
use luch::scene::desc::SampleSequence;

fn sums(threads: usize, tile: u32, wave_paths: usize, pass_spp: u32, seed: u64) -> Vec<PixelSums> {
    sums_with(
        SampleSequence::DEFAULT,
        threads,
        tile,
        wave_paths,
        pass_spp,
        seed,
    )
}

fn sums_with(
    sequence: SampleSequence,
    threads: usize,
    tile: u32,
    wave_paths: usize,
    pass_spp: u32,
    seed: u64,
) -> Vec<PixelSums> {
    let w = cornell::world();
    let tracer = TriangleSoup::new(&w);
    let mut s = RenderSettings {
        width: 48,
        height: 40,
        sequence,
        ..RenderSettings::default()
    };
    s.spp = 6;
    s.seed = seed;
    s.threads = Some(threads);
    s.tile = tile;
    s.wave_paths = wave_paths;
    s.pass_spp = Some(pass_spp);
    render(&w, &tracer, &s, None).unwrap().film.sums()
}

fn same_bits(a: &[PixelSums], b: &[PixelSums]) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|(x, y)| (0..3).all(|c| x.sum[c] == y.sum[c] && x.sum_sq[c] == y.sum_sq[c]))
}

#[test]
fn bit_identical_across_threads_tiles_waves_and_passes() {
    let base = sums(1, 16, 4096, 6, 3);
    assert!(base.iter().any(|p| p.sum[0] > 0), "the render is not black");
    let variants = [
        ("2 threads", sums(2, 16, 4096, 6, 3)),
        ("tile 7 (ragged), 2 threads", sums(2, 7, 4096, 6, 3)),
        ("tile 64 (one tile)", sums(2, 64, 4096, 6, 3)),
        ("waves of 100 paths", sums(2, 16, 100, 6, 3)),
        ("waves of 1 path", sums(1, 5, 1, 6, 3)),
        ("passes of 1 spp", sums(2, 16, 4096, 1, 3)),
        ("passes of 4 spp, waves of 333", sums(2, 9, 333, 4, 3)),
    ];
    for (name, v) in &variants {
        assert!(
            same_bits(&base, v),
            "{name}: image differs from 1 thread, tile 16"
        );
    }
    // And the seed matters (the test could not pass with a constant image).
    assert!(
        !same_bits(&base, &sums(2, 16, 4096, 6, 4)),
        "another seed gives the same image"
    );
}

#[test]
fn both_samplers_are_bit_identical_across_threads_waves_and_passes() {
    // Issue 15: the default (sobol) and the independent sequence each give one image for any
    // split of the work, and they are different images.
    for q in [SampleSequence::Sobol, SampleSequence::Independent] {
        let base = sums_with(q, 1, 16, 4096, 6, 3);
        for (name, v) in [
            ("2 threads, tile 7", sums_with(q, 2, 7, 4096, 6, 3)),
            ("waves of 37, passes of 1", sums_with(q, 2, 16, 37, 1, 3)),
            ("passes of 4", sums_with(q, 2, 64, 4096, 4, 3)),
        ] {
            assert!(same_bits(&base, &v), "{q:?}, {name}: image differs");
        }
    }
    assert!(!same_bits(
        &sums_with(SampleSequence::Sobol, 2, 16, 4096, 6, 3),
        &sums_with(SampleSequence::Independent, 2, 16, 4096, 6, 3)
    ));
}
