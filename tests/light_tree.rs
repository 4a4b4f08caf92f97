//! Spatially-aware light selection (issue 15 item 3, `wavefront::shade::light_tree`): the
//! tree changes which light a sample goes to, never the expected image. On the many-lights
//! hall (48 emitters) the tree's and the fixed pick's images agree pixel by pixel within
//! their standard errors, the tree's error is lower at equal samples, and its image is the
//! same for any thread count. The unit tests beside the tree hold the pmf (sums, sampling
//! frequencies, lanes = scalar walk bit for bit).

use luch::accel::tracer::{make_tracer, TracerKind};
use luch::integrator::path;
use luch::load_scene;
use luch::scene::desc::{LightSampling, SampleSequence};
use std::path::Path;

fn repo(p: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(p)
        .to_str()
        .unwrap()
        .to_string()
}

/// (pixel means, variances of the means) of the hall at 64×32.
fn render(
    mode: LightSampling,
    spp: u32,
    seed: u64,
    threads: usize,
) -> (Vec<[f32; 3]>, Vec<[f64; 3]>) {
    let (w, mut s) = load_scene(&repo("scenes/many-lights.toml")).unwrap();
    s.width = 64;
    s.height = 32;
    s.spp = spp;
    s.seed = seed;
    s.threads = Some(threads);
    s.sequence = SampleSequence::Independent;
    s.light_sampling = mode;
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    let r = path::render(&w, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(r.stats.non_finite, 0);
    (
        r.film.mean(),
        r.film
            .variance_of_mean()
            .expect("this film's sums are per-pixel samples"),
    )
}

/// Both estimators are unbiased: per pixel and channel, z = (a − b)/sqrt(va + vb) is a
/// standard normal (the CLT at 256 samples), so over 64×32×3 values |z| > 5 has probability
/// ~1e-6·6144 < 1 % even with heavy-tailed pixels, and the mean of z² is 1 within a few
/// 1/sqrt(6144)-sized steps (bounded at 1.3, a far wider margin than the 0.05 sampling
/// error, for pixels whose variance estimate is itself noisy). The whole-image means agree
/// within 4 of their standard errors.
#[test]
fn tree_and_fixed_pick_agree() {
    let (a, va) = render(LightSampling::Fixed, 256, 1, 2);
    let (b, vb) = render(LightSampling::Tree, 256, 2, 2);
    let mut z2 = 0.0;
    let mut n = 0usize;
    let mut worst = 0.0f64;
    let (mut ma, mut mb, mut vm) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..a.len() {
        for c in 0..3 {
            let v = va[i][c] + vb[i][c];
            ma += f64::from(a[i][c]);
            mb += f64::from(b[i][c]);
            vm += v;
            if v > 0.0 {
                let z = (f64::from(a[i][c]) - f64::from(b[i][c])) / v.sqrt();
                z2 += z * z;
                n += 1;
                worst = worst.max(z.abs());
            }
        }
    }
    let m = (a.len() * 3) as f64;
    let (ma, mb, se) = (ma / m, mb / m, vm.sqrt() / m);
    assert!(n > 5000, "{n} pixel channels with variance");
    assert!(worst < 6.0, "worst |z| {worst}");
    assert!(z2 / n as f64 <= 1.3, "mean z² {}", z2 / n as f64);
    assert!(
        (ma - mb).abs() < 4.0 * se,
        "image means {ma} vs {mb} (se {se})"
    );
}

/// The point of the tree: at equal samples, lower error. With the default (Sobol) numbers
/// the per-pixel variance is estimated from the spread of 6 independently seeded renders
/// (16 spp each); measured at 256×128 the tree's MSE is 0.56× the fixed pick's with Sobol and
/// 0.80× with independent numbers (docs/converge.md, "Many lights"); at this test's 64×32
/// the variance ratio measured 0.84. The bound 0.92 is several times the estimate's own
/// noise (a sum over 6144 pixel channels of 5-degree-of-freedom variances: ~1 %) above
/// that, and far below the 1.0 of a tree that does not help.
#[test]
fn tree_lowers_the_error_on_many_lights() {
    let spread = |mode: LightSampling| {
        let (w, base) = load_scene(&repo("scenes/many-lights.toml")).unwrap();
        let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
        let runs: Vec<Vec<[f32; 3]>> = (0..6)
            .map(|seed| {
                let mut s = base.clone();
                s.width = 64;
                s.height = 32;
                s.spp = 16;
                s.seed = 100 + seed;
                s.threads = Some(2);
                s.sequence = SampleSequence::Sobol;
                s.light_sampling = mode;
                path::render(&w, tracer.as_ref(), &s, None)
                    .unwrap()
                    .film
                    .mean()
            })
            .collect();
        let n = runs.len() as f64;
        let mut total = 0.0;
        for i in 0..runs[0].len() {
            for c in 0..3 {
                let m = runs.iter().map(|r| f64::from(r[i][c])).sum::<f64>() / n;
                total += runs
                    .iter()
                    .map(|r| (f64::from(r[i][c]) - m).powi(2))
                    .sum::<f64>()
                    / (n - 1.0);
            }
        }
        total
    };
    let ratio = spread(LightSampling::Tree) / spread(LightSampling::Fixed);
    assert!(ratio < 0.92, "tree / fixed variance {ratio}");
}

/// The same image, bit for bit, for 1 and 2 threads.
#[test]
fn tree_images_do_not_depend_on_threads() {
    let (a, _) = render(LightSampling::Tree, 8, 5, 1);
    let (b, _) = render(LightSampling::Tree, 8, 5, 2);
    assert!(a == b, "1 and 2 threads differ");
}
