//! The render driver (`luch::integrator::driver`): its pass plan, the order in which it hands
//! tile outputs to an integrator (what makes splatting deterministic), and its cancel flag, on
//! a toy integrator written against the public trait and on the real path and Whitted
//! integrators.

use luch::accel::soup::TriangleSoup;
use luch::accel::tracer::{make_tracer, TracerKind};
use luch::film::{Film, PixelSums, Tile};
use luch::integrator::driver::{drive, DriverSettings, Integrator, Observer, Pass};
use luch::integrator::path::render;
use luch::integrator::whitted;
use luch::integrator::{self as integ, RenderSettings};
use luch::load_scene;
use luch::scene::cornell;
use luch::wavefront::wave::StageStats;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

fn bits(s: &[PixelSums]) -> Vec<[i128; 6]> {
    s.iter()
        .map(|p| {
            let mut b = [0i128; 6];
            b[..3].copy_from_slice(&p.sum);
            b[3..].copy_from_slice(&p.sum_sq);
            b
        })
        .collect()
}

#[test]
fn passes_cut_the_samples_into_runs() {
    let plan = |spp, pass_spp| {
        DriverSettings {
            first_sample: 0,
            spp,
            pass_spp,
            threads: None,
        }
        .passes()
        .into_iter()
        .map(|p| (p.index, p.samples))
        .collect::<Vec<_>>()
    };
    assert_eq!(plan(10, 4), vec![(0, 0..4), (1, 4..8), (2, 8..10)]);
    assert_eq!(plan(3, 3), vec![(0, 0..3)]);
    // pass_spp is clamped to 1..=spp.
    assert_eq!(plan(2, 0), vec![(0, 0..1), (1, 1..2)]);
    assert_eq!(plan(2, 9), vec![(0, 0..2)]);
    assert_eq!(plan(0, 4), vec![]);
}

/// A light-tracer-shaped toy: every sample of pixel p "splats" a value to pixel
/// (7p + s) mod n (an arbitrary pixel, usually in another tile), carried out of the tile in
/// its output and added to the film in `end_pass`. (The film's sums are integers, so their
/// order cannot matter; what this checks is that every splat arrives exactly once.)
struct Splatter {
    width: u32,
    height: u32,
    /// (pass index, tile count) at each begin_pass and end_pass.
    log: Mutex<Vec<String>>,
    stats: StageStats,
}

impl Integrator for Splatter {
    type Worker = usize;
    type TileOut = Vec<(u32, f64)>;

    fn film(&self) -> Film {
        Film::new(self.width, self.height, 3)
    }

    fn worker(&self) -> usize {
        0
    }

    fn begin_pass(&mut self, pass: &Pass, pool: &rayon::ThreadPool) -> luch::Result<()> {
        assert!(pool.current_num_threads() >= 1);
        self.log
            .lock()
            .unwrap()
            .push(format!("begin {} {:?}", pass.index, pass.samples));
        Ok(())
    }

    fn render_tile(&self, tiles_done: &mut usize, pass: &Pass, tile: &mut Tile) -> Self::TileOut {
        *tiles_done += 1;
        let n = self.width * self.height;
        let mut out = Vec::new();
        for (j, &p) in tile.pixels.iter().enumerate() {
            for s in pass.samples.clone() {
                let x = 1.0 / 3.0 + 10f64.powi((p % 7) as i32) * (s + 1) as f64;
                tile.sums[j].add_sample([x as f32, 0.0, 0.0]);
                out.push(((7 * p + s) % n, x / 7.0));
            }
        }
        out
    }

    fn end_pass(&mut self, pass: &Pass, film: &mut Film, outs: Vec<Self::TileOut>) {
        assert_eq!(film.spp, pass.samples.end);
        assert_eq!(outs.len(), film.tiles.len());
        let mut at = vec![(0usize, 0usize); (self.width * self.height) as usize];
        for (t, tile) in film.tiles.iter().enumerate() {
            for (j, &p) in tile.pixels.iter().enumerate() {
                at[p as usize] = (t, j);
            }
        }
        for out in &outs {
            for &(p, x) in out {
                let (t, j) = at[p as usize];
                film.tiles[t].sums[j].add_sample([0.0, x as f32, 0.0]);
            }
        }
        self.stats.samples += outs.iter().map(|o| o.len() as u64).sum::<u64>();
        self.log
            .lock()
            .unwrap()
            .push(format!("end {} {:?}", pass.index, pass.samples));
    }

    fn stats(&self) -> &StageStats {
        &self.stats
    }
}

fn splatter() -> Splatter {
    Splatter {
        width: 11,
        height: 7,
        log: Mutex::new(Vec::new()),
        stats: StageStats::default(),
    }
}

#[test]
fn splats_merge_in_tile_order_whatever_the_threads() {
    let run = |threads| {
        let mut it = splatter();
        let s = DriverSettings {
            first_sample: 0,
            spp: 5,
            pass_spp: 2,
            threads: Some(threads),
        };
        let d = drive(&mut it, &s, None).unwrap();
        assert!(!d.cancelled);
        assert_eq!(d.film.spp, 5);
        assert_eq!(it.stats.samples, 77 * 5);
        assert_eq!(
            *it.log.lock().unwrap(),
            [
                "begin 0 0..2",
                "end 0 0..2",
                "begin 1 2..4",
                "end 1 2..4",
                "begin 2 4..5",
                "end 2 4..5"
            ]
        );
        bits(&d.film.sums())
    };
    let one = run(1);
    assert_eq!(one, run(2));
    assert_eq!(one, run(3));
    // The splats went where they were sent: recompute serially.
    let mut want = vec![PixelSums::default(); 77];
    for s0 in [0u32, 2, 4] {
        let s1 = (s0 + 2).min(5);
        let mut splats = Vec::new();
        for tile in luch::film::tile_pixels(11, 7, 3, 3) {
            for &p in &tile {
                for s in s0..s1 {
                    let x = 1.0 / 3.0 + 10f64.powi((p % 7) as i32) * (s + 1) as f64;
                    want[p as usize].add_sample([x as f32, 0.0, 0.0]);
                    splats.push(((7 * p + s) % 77, x / 7.0));
                }
            }
        }
        for (p, x) in splats {
            want[p as usize].add_sample([0.0, x as f32, 0.0]);
        }
    }
    assert_eq!(one, bits(&want));
}

#[test]
fn cancel_stops_between_passes() {
    let mut it = splatter();
    let cancel = AtomicBool::new(false);
    let tiles = AtomicUsize::new(0);
    let tile_done = |_: usize, total: usize| {
        assert_eq!(total, 12 * 3);
        tiles.fetch_add(1, Ordering::Relaxed);
    };
    let mut passes = 0;
    let mut pass_done = |film: &Film, _: &StageStats| {
        passes += 1;
        assert_eq!(film.spp, 2);
        // Asked during pass 0: pass 1 never starts.
        cancel.store(true, Ordering::Relaxed);
    };
    let s = DriverSettings {
        first_sample: 0,
        spp: 5,
        pass_spp: 2,
        threads: Some(2),
    };
    let d = drive(
        &mut it,
        &s,
        Some(Observer {
            tile_done: &tile_done,
            pass_done: &mut pass_done,
            cancel: Some(&cancel),
        }),
    )
    .unwrap();
    assert!(d.cancelled);
    assert_eq!(d.film.spp, 2);
    assert_eq!(passes, 1);
    assert_eq!(tiles.load(Ordering::Relaxed), 12);
    assert_eq!(*it.log.lock().unwrap(), ["begin 0 0..2", "end 0 0..2"]);
    // Cancelled before the first pass: an empty film.
    let mut it = splatter();
    let cancel = AtomicBool::new(true);
    let mut nothing = |_: &Film, _: &StageStats| panic!("no pass may run");
    let d = drive(
        &mut it,
        &s,
        Some(Observer {
            tile_done: &|_, _| panic!("no tile may run"),
            pass_done: &mut nothing,
            cancel: Some(&cancel),
        }),
    )
    .unwrap();
    assert!(d.cancelled);
    assert_eq!(d.film.spp, 0);
    assert!(d.film.sums().iter().all(|p| *p == PixelSums::default()));
}

#[test]
fn a_cancelled_path_render_is_the_render_of_its_passes() {
    let w = cornell::world();
    let tracer = TriangleSoup::new(&w);
    let mut s = RenderSettings {
        width: 24,
        height: 20,
        ..RenderSettings::default()
    };
    s.spp = 6;
    s.pass_spp = Some(2);
    s.seed = 3;
    s.threads = Some(2);
    let cancel = AtomicBool::new(false);
    let mut pass_done = |film: &Film, _: &StageStats| {
        if film.spp == 4 {
            cancel.store(true, Ordering::Relaxed);
        }
    };
    let r = render(
        &w,
        &tracer,
        &s,
        Some(Observer {
            tile_done: &|_, _| {},
            pass_done: &mut pass_done,
            cancel: Some(&cancel),
        }),
    )
    .unwrap();
    assert!(r.cancelled);
    assert_eq!(r.film.spp, 4);
    assert_eq!(r.stats.samples, 24 * 20 * 4);
    s.spp = 4;
    let full = render(&w, &tracer, &s, None).unwrap();
    assert!(!full.cancelled);
    assert_eq!(bits(&r.film.sums()), bits(&full.film.sums()));
}

#[test]
fn whitted_passes_and_the_dispatch_give_the_same_film() {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/kensler-aek.toml");
    let (w, mut s) = load_scene(p.to_str().unwrap()).unwrap();
    s.width = 24;
    s.height = 24;
    let (tracer, _) = make_tracer(&w, TracerKind::Auto).unwrap();
    s.spp = 3;
    s.pass_spp = Some(3);
    s.seed = 5;
    s.threads = Some(1);
    let whole = whitted::render(&w, tracer.as_ref(), &s, None).unwrap();
    s.pass_spp = Some(1);
    s.threads = Some(2);
    let passes = whitted::render(&w, tracer.as_ref(), &s, None).unwrap();
    assert_eq!(
        bits(&whole.rendered.film.sums()),
        bits(&passes.rendered.film.sums())
    );
    assert_eq!(whole.rays, passes.rays);
    // The one dispatch picks Whitted for this scene, with the same film and ray counts.
    let o = RenderSettings {
        seed: 5,
        threads: Some(2),
        spp: 3,
        pass_spp: None,
        ..s.clone()
    };
    let run = integ::render(&w, tracer.as_ref(), &o, None).unwrap();
    assert_eq!(run.rays.as_ref(), Some(&whole.rays));
    assert_eq!(
        bits(&run.rendered.film.sums()),
        bits(&whole.rendered.film.sums())
    );
    assert!(run.rays.unwrap().total(whitted::KIND_SHADOW) > 0);
}
