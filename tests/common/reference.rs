//! Mitsuba references as the tests read them: a mean image (EXR) with the per-pixel variance
//! of that mean (float32 .npy, H × W × 3), averaged down to the test's resolution, and the
//! relMSE figures the issues define (mean over pixels and channels of (img − ref)² /
//! (ref² + 0.01)).
// Each test binary that includes this module uses its own subset.
#![allow(dead_code)]
// Pixels index several per-pixel arrays by channel in step.
#![allow(clippy::needless_range_loop)]

use luch::film::read_image;
use luch::io::npy::read_npy;
use std::path::Path;

/// relMSE's ε (as `luch converge` and ../shared's figures).
pub const REL_EPS: f64 = 0.01;

pub struct Reference {
    pub width: usize,
    pub height: usize,
    /// Per pixel: the reference mean.
    pub mean: Vec<[f64; 3]>,
    /// Per pixel: the variance of that mean.
    pub var: Vec<[f64; 3]>,
    /// Per pixel: the variance of one sample of the reference's renderer (its spp × the
    /// variance of its mean, averaged over the k² pixels merged into one).
    pub sample_var: Vec<[f64; 3]>,
}

/// `ref_exr` and `var_npy` (the variance of the mean at `ref_spp` samples per pixel), averaged
/// over k×k blocks (k = full width / `width`). With a box pixel filter the small image's pixel
/// has exactly the mean of its k² reference pixels as expectation; the variance of that
/// average is Σ var / k⁴ (the pixels are independent estimates).
pub fn load(ref_exr: &Path, var_npy: &Path, ref_spp: f64, width: usize) -> Reference {
    let (w, h, px) = read_image(ref_exr).unwrap();
    let (w, h) = (w as usize, h as usize);
    let npy = read_npy(&std::fs::read(var_npy).unwrap()).unwrap();
    assert_eq!(npy.shape, [h, w, 3], "{}", var_npy.display());
    let var: Vec<f32> = npy.to_vec().unwrap();
    assert_eq!(
        w % width,
        0,
        "reference width {w} is not a multiple of {width}"
    );
    let k = w / width;
    assert_eq!(h % k, 0);
    let (sw, sh) = (width, h / k);
    let kk = (k * k) as f64;
    let mut mean = vec![[0.0f64; 3]; sw * sh];
    let mut v = vec![[0.0f64; 3]; sw * sh];
    let mut sample_var = vec![[0.0f64; 3]; sw * sh];
    for y in 0..h {
        for x in 0..w {
            let o = (y / k) * sw + x / k;
            for c in 0..3 {
                let vm = var[(y * w + x) * 3 + c] as f64;
                mean[o][c] += px[y * w + x][c] as f64 / kk;
                v[o][c] += vm / (kk * kk);
                sample_var[o][c] += ref_spp * vm / kk;
            }
        }
    }
    Reference {
        width: sw,
        height: sh,
        mean,
        var: v,
        sample_var,
    }
}

impl Reference {
    fn den(&self, i: usize, c: usize) -> f64 {
        self.mean[i][c] * self.mean[i][c] + REL_EPS
    }

    /// relMSE of `img` against the reference, and the part of it the reference's own noise
    /// explains (subtract it to compare renderers).
    pub fn relmse(&self, img: &[[f32; 3]]) -> (f64, f64) {
        assert_eq!(img.len(), self.mean.len());
        let (mut e, mut r) = (0.0, 0.0);
        for (i, p) in img.iter().enumerate() {
            for c in 0..3 {
                let d = p[c] as f64 - self.mean[i][c];
                e += d * d / self.den(i, c);
                r += self.var[i][c] / self.den(i, c);
            }
        }
        let n = (img.len() * 3) as f64;
        (e / n, r / n)
    }

    /// The relMSE (reference noise removed) the reference's renderer has at `spp` samples
    /// per pixel at this resolution: mean of σ²₁ / spp / den.
    pub fn peer_relmse(&self, spp: u32) -> f64 {
        let mut s = 0.0;
        for (i, v) in self.sample_var.iter().enumerate() {
            for c in 0..3 {
                s += v[c] / spp as f64 / self.den(i, c);
            }
        }
        s / (self.sample_var.len() * 3) as f64
    }

    /// Image mean per channel.
    pub fn mean_rgb(&self) -> [f64; 3] {
        mean_rgb_f64(&self.mean)
    }
}

pub fn mean_rgb_f64(px: &[[f64; 3]]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in px {
        for c in 0..3 {
            m[c] += p[c];
        }
    }
    m.map(|x| x / px.len() as f64)
}

pub fn mean_rgb(px: &[[f32; 3]]) -> [f64; 3] {
    let mut m = [0.0; 3];
    for p in px {
        for c in 0..3 {
            m[c] += p[c] as f64;
        }
    }
    m.map(|x| x / px.len() as f64)
}
