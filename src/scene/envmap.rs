//! Environment maps: latitude–longitude HDR images (OpenEXR or Radiance RGBE `.hdr`) lighting
//! the scene from infinitely far away, with Mitsuba 3's `envmap` conventions
//! (`luch_kernels::envmap`; docs/mitsuba-import.md): the image loader (kept linear, RGB; a
//! non-finite or negative texel is refused naming the file and texel), the description
//! (`EnvMap`: image, `scale`, rotation `to_world`) and the sampling tables built once per
//! render (`EnvTables`: the 2-D piecewise-constant distribution's CDFs).
//!
//! This module holds its own loader (not the bitmap textures' one: image textures are another
//! part of issue 14 and decode 8-bit sRGB too; an environment map is HDR data only).

use super::desc::Affine;
use crate::{Error, Result};
use luch_kernels::envmap::{build_pc2d, build_pc2d_guides, envmap_cell_weights, lookup1, Pc2d};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A linear RGB image, row-major, row 0 at the top (v = 0: the map's up direction).
#[derive(Clone, PartialEq)]
pub struct EnvImage {
    pub width: usize,
    pub height: usize,
    pub texels: Vec<[f32; 3]>,
}

impl EnvImage {
    /// An image from texels (for tests and scenes built in code): at least 1 × 2 texels,
    /// finite and non-negative.
    pub fn new(width: usize, height: usize, texels: Vec<[f32; 3]>, what: &str) -> Result<Self> {
        if width < 1 || height < 2 || texels.len() != width * height {
            return Err(Error::new(format!(
                "{what}: an environment map needs at least 1 x 2 texels (got {width} x {height}, \
                 {} texels)",
                texels.len()
            )));
        }
        if let Some(k) = texels
            .iter()
            .position(|c| c.iter().any(|x| !(x.is_finite() && *x >= 0.0)))
        {
            return Err(Error::new(format!(
                "{what}: texel ({}, {}) is {:?}: environment map texels must be finite and \
                 non-negative",
                k % width,
                k / width,
                texels[k]
            )));
        }
        Ok(Self {
            width,
            height,
            texels,
        })
    }

    /// A constant map (every texel `c`).
    pub fn constant(width: usize, height: usize, c: [f32; 3]) -> Self {
        Self::new(width, height, vec![c; width * height], "constant map").expect("valid")
    }
}

/// Load a lat-long map from an OpenEXR (`.exr`) or Radiance (`.hdr`) file, linear RGB (alpha
/// dropped); errors name the file.
pub fn load_envmap(path: &Path) -> Result<EnvImage> {
    let name = path.display();
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let format = match ext.as_str() {
        "exr" => image::ImageFormat::OpenExr,
        "hdr" | "rgbe" | "pic" => image::ImageFormat::Hdr,
        _ => {
            return Err(Error::new(format!(
                "{name}: an environment map must be an OpenEXR (.exr) or Radiance HDR (.hdr) \
                 file (linear radiance; got extension '{ext}')"
            )))
        }
    };
    let file = std::fs::File::open(path)
        .map_err(|e| Error::new(format!("{name}: cannot open environment map: {e}")))?;
    let img = image::load(std::io::BufReader::new(file), format)
        .map_err(|e| Error::new(format!("{name}: cannot read environment map: {e}")))?;
    let rgb = img.to_rgb32f();
    let (w, h) = (rgb.width() as usize, rgb.height() as usize);
    let texels = rgb.pixels().map(|p| p.0).collect();
    EnvImage::new(w, h, texels, &name.to_string())
}

/// Its size and a CRC-32 of its texels' bits, not millions of numbers (Debug is what
/// [`crate::scene::CompiledScene::content_hash`] hashes).
impl std::fmt::Debug for EnvImage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let mut crc = crc32fast::Hasher::new();
        for t in &self.texels {
            for x in t {
                crc.update(&x.to_bits().to_le_bytes());
            }
        }
        write!(
            f,
            "EnvImage({}x{}, texels crc32 {:08x})",
            self.width,
            self.height,
            crc.finalize()
        )
    }
}

/// An environment map as a scene holds it: the image, a radiance scale, and the map's frame
/// (`to_world`: a rotation; its translation is ignored, as directions have none).
#[derive(Clone, PartialEq)]
pub struct EnvMap {
    /// Where the image came from (for messages).
    pub file: PathBuf,
    pub image: Arc<EnvImage>,
    pub scale: f32,
    pub to_world: Affine,
}

impl EnvMap {
    /// The local→world rotation's rows (checked: orthonormal to 1e-6), or an error naming the
    /// map.
    pub fn rotation(&self) -> Result<[[f32; 3]; 3]> {
        let m = &self.to_world.linear;
        let mut ok = m.iter().flatten().all(|x| x.is_finite());
        for i in 0..3 {
            for j in 0..3 {
                let d: f64 = (0..3).map(|k| m[k][i] * m[k][j]).sum();
                ok &= (d - if i == j { 1.0 } else { 0.0 }).abs() <= 1e-6;
            }
        }
        if !ok {
            return Err(Error::new(format!(
                "{}: the environment map's to_world must be a rotation (its linear part is \
                 {:?})",
                self.file.display(),
                m
            )));
        }
        Ok(m.map(|r| r.map(|x| x as f32)))
    }

    /// The radiance seen along world direction d (scalar; the Whitted integrator and tests).
    pub fn eval(&self, d: [f32; 3]) -> [f32; 3] {
        let r = self.to_world.linear;
        // local = Rᵀ·d.
        let l: [f64; 3] = std::array::from_fn(|j| (0..3).map(|k| r[k][j] * d[k] as f64).sum());
        let n = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
        let l = l.map(|x| x / n);
        let img = &self.image;
        let u = l[0].atan2(-l[2]) / (2.0 * std::f64::consts::PI) - 0.5 / img.width as f64;
        let s = (u - u.floor()) as f32;
        let t = (l[1].clamp(-1.0, 1.0).acos() / std::f64::consts::PI) as f32;
        lookup1(&img.texels, img.width, img.height, s, t).map(|x| x * self.scale)
    }
}

impl std::fmt::Debug for EnvMap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        // The file's name, not its directory: the same map mounted elsewhere is the same.
        let name = self.file.file_name().map(|n| n.to_string_lossy());
        f.debug_struct("EnvMap")
            .field("file", &name)
            .field("image", &self.image)
            .field("scale", &self.scale)
            .field("to_world", &self.to_world)
            .finish()
    }
}

/// What shading needs of an environment map: its image, scale, rotation and the sampling
/// distribution's CDFs (built once per render).
#[derive(Clone)]
pub struct EnvTables {
    pub width: usize,
    pub height: usize,
    pub image: Arc<EnvImage>,
    pub scale: f32,
    /// Rows of the local→world rotation R (world = R·local, local = Rᵀ·world).
    pub rot: [[f32; 3]; 3],
    pub marginal: Vec<f32>,
    pub conditional: Vec<f32>,
    /// Their guide tables (`luch_kernels::envmap::build_guide`): the sampler's search in
    /// about one step instead of log₂(width) + log₂(height) dependent loads.
    pub marginal_guide: Vec<u32>,
    pub conditional_guide: Vec<u32>,
    /// Sum of the cells' sampling weights (0: the map is black).
    pub total: f64,
}

/// The tables follow from the image, scale and rotation: Debug shows those, not the CDFs.
impl std::fmt::Debug for EnvTables {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvTables")
            .field("image", &self.image)
            .field("scale", &self.scale)
            .field("rot", &self.rot)
            .field("total", &self.total)
            .finish()
    }
}

impl EnvTables {
    pub fn new(m: &EnvMap) -> Result<Self> {
        let rot = m.rotation()?;
        let img = &m.image;
        let (nx, ny) = (img.width, img.height - 1);
        let mut weights = vec![0.0f32; nx * ny];
        envmap_cell_weights(&img.texels, img.width, img.height, &mut weights);
        let mut marginal = vec![0.0f32; ny + 1];
        let mut conditional = vec![0.0f32; ny * (nx + 1)];
        let total = build_pc2d(&weights, nx, ny, &mut marginal, &mut conditional);
        let mut marginal_guide = vec![0u32; ny + 1];
        let mut conditional_guide = vec![0u32; ny * (nx + 1)];
        build_pc2d_guides(
            nx,
            ny,
            &marginal,
            &conditional,
            &mut marginal_guide,
            &mut conditional_guide,
        );
        Ok(Self {
            width: img.width,
            height: img.height,
            image: m.image.clone(),
            scale: m.scale,
            rot,
            marginal,
            conditional,
            marginal_guide,
            conditional_guide,
            total: total * m.scale as f64,
        })
    }

    pub fn dist(&self) -> Pc2d<'_> {
        Pc2d {
            nx: self.width,
            ny: self.height - 1,
            marginal: &self.marginal,
            conditional: &self.conditional,
            marginal_guide: &self.marginal_guide,
            conditional_guide: &self.conditional_guide,
        }
    }
}
