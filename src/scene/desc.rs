//! The scene description: everything a scene file (or a built-in scene) says, validated and in
//! canonical form, before anything is built from it. The scene-file loader produces it;
//! `CompiledScene::from_desc` turns it into the tables the stages read.
//!
//! Canonical shapes (local space; a shape's `to_world` maps local to world):
//! - `Sphere`: |p| = 1. An ellipsoid is a sphere with a non-uniform scale.
//! - `Plane`: z = 0, front normal +z. Unbounded: it is tested outside the BVH.
//! - `Disk`: z = 0, x² + y² ≤ 1, front normal +z.
//! - `Cone`: the side x² + y² = r(z)², r(z) = r0 + (r1 − r0)·z, 0 ≤ z ≤ 1, with an optional
//!   bottom cap (z = 0, radius r0, normal −z) and top cap (z = 1, radius r1, normal +z). A
//!   cylinder is r0 = r1 = 1, a cone r1 = 0 (apex at z = 1).
//! - `Box`: [−1, 1]³; a parallelepiped is a box with a sheared `to_world`.
//! - `Polygon`: a simple or self-overlapping polygon in z = 0 given by its 2-D vertices (even-odd
//!   rule, so concave polygons work), front normal +z. A file's 3-D planar polygon is brought
//!   to this form with the frame of its Newell normal.
//! - `Triangles`: world-space triangles (no transform applied at render time: the loader bakes
//!   `to_world` into the vertices), flat or smooth shaded.

use std::path::PathBuf;
use std::sync::Arc;

use crate::scene::image::Image;

/// An affine map x ↦ linear·x + translation, in f64 (the loader composes transforms in f64 and
/// rounds once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine {
    /// Row-major 3×3 linear part.
    pub linear: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl Affine {
    pub const IDENTITY: Affine = Affine {
        linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        translation: [0.0; 3],
    };

    /// `self ∘ inner`: apply `inner` first.
    pub fn then_after(&self, inner: &Affine) -> Affine {
        let a = &self.linear;
        let b = &inner.linear;
        let mut linear = [[0.0; 3]; 3];
        for (i, row) in linear.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        Affine {
            linear,
            translation: self.point(inner.translation),
        }
    }

    pub fn point(&self, p: [f64; 3]) -> [f64; 3] {
        let v = self.vector(p);
        [
            v[0] + self.translation[0],
            v[1] + self.translation[1],
            v[2] + self.translation[2],
        ]
    }

    pub fn vector(&self, v: [f64; 3]) -> [f64; 3] {
        let a = &self.linear;
        [0, 1, 2].map(|i| a[i][0] * v[0] + a[i][1] * v[1] + a[i][2] * v[2])
    }

    pub fn determinant(&self) -> f64 {
        let a = &self.linear;
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    }

    /// The inverse linear part, or None when it is singular or not finite: |det| must exceed
    /// 1e-12 × the product of the row norms (a scale-free test, so a uniformly tiny scale is
    /// fine but a collapsed axis is not).
    pub fn inverse_linear(&self) -> Option<[[f64; 3]; 3]> {
        let a = &self.linear;
        if a.iter().flatten().any(|x| !x.is_finite()) {
            return None;
        }
        let det = self.determinant();
        let scale: f64 = a
            .iter()
            .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
            .product();
        if det.is_nan() || det.abs() <= 1e-12 * scale {
            return None;
        }
        let c = |i: usize, j: usize| a[i % 3][j % 3];
        let mut inv = [[0.0; 3]; 3];
        for (i, row) in inv.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                // Cofactor of (j, i), i.e. the adjugate's (i, j).
                *x = (c(j + 1, i + 1) * c(j + 2, i + 2) - c(j + 1, i + 2) * c(j + 2, i + 1)) / det;
            }
        }
        Some(inv)
    }
}

/// `p + t`, in f64.
fn moved(p: [f64; 3], t: [f64; 3]) -> [f64; 3] {
    [p[0] + t[0], p[1] + t[1], p[2] + t[2]]
}

impl SceneDesc {
    /// The same scene moved by `t` (issue 7, case 9): every shape's map gets `t` added to its
    /// translation (rounded to f32 only when the world is built, as a file's transform is),
    /// world-space mesh vertices become the f32 nearest to `v + t` (so they land on the f32
    /// grid at the new position, as a translated file's vertices would), and point and spot lights, the
    /// camera's eye and look-at move; directions (up, normals, shape axes) stay as they are.
    pub fn translated(&self, t: [f64; 3]) -> SceneDesc {
        let mut d = self.clone();
        for s in &mut d.shapes {
            match &mut s.geometry {
                Geometry::Triangles { positions, .. } => {
                    for v in positions.iter_mut() {
                        *v = moved(v.map(f64::from), t).map(|x| x as f32);
                    }
                }
                _ => s.to_world.translation = moved(s.to_world.translation, t),
            }
        }
        for l in &mut d.point_lights {
            l.position = moved(l.position, t);
        }
        for l in &mut d.delta_lights {
            if let DeltaLight::Spot(s) = l {
                s.to_world.translation = moved(s.to_world.translation, t);
            }
        }
        d.camera.eye = moved(d.camera.eye, t);
        d.camera.look_at = moved(d.camera.look_at, t);
        d.whitted = self.whitted.translated(t);
        d
    }
}

impl WhittedDesc {
    /// The Whitted extras moved by `t` with their scene ([`SceneDesc::translated`]): the square
    /// lights' corners move. A checker is a function of absolute world x and y with no offset
    /// of its own, so its pattern does not move (it changes colours, not depth or hits).
    pub fn translated(&self, t: [f64; 3]) -> WhittedDesc {
        let mut d = self.clone();
        for l in &mut d.square_lights {
            l.corner = moved(l.corner, t);
        }
        d
    }
}

/// Pixel reconstruction filter, applied by filter importance sampling (each sample's film
/// position is drawn from the filter; all weights equal).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Uniform over the pixel (radius 0.5 pixel).
    Box,
    /// Tent of the given radius in pixels.
    Tent { radius: f32 },
    /// Gaussian of standard deviation `sigma` pixels, truncated at 3σ.
    Gaussian { sigma: f32 },
    /// Mitsuba's `gaussian` rfilter: separable, each axis ∝ max(0, e^(−x²/2σ²) − e^(−8)) on
    /// |x| ≤ 4σ (`luch_kernels::emitters::filter_gaussian_mitsuba`).
    MitsubaGaussian { stddev: f32 },
}

/// Where in the pixel the samples go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelSampler {
    /// Independent uniform jitter per sample.
    Random,
    /// The seed's regular n×n subpixel grid (n² = spp, each subpixel centre, weight 1/n²).
    Grid { n: u32 },
    /// Stratified: one jittered sample per subpixel of the n×n grid.
    Stratified { n: u32 },
}

/// Which numbers a sample draws (`[integrator] sampler`, `--sampler`): every number is a pure
/// function of (seed, pixel, sample index, bounce, dimension) either way, so images do not
/// depend on threads, tiles, waves or sample ranges.
/// How image textures are filtered (`--texture-filter`, `[integrator] texture_filter`;
/// `wavefront::shade::cones`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TextureFilter {
    /// Ray cones selecting a mip level (the path tracer; others keep bilinear).
    #[default]
    Cone,
    /// Bilinear lookups of the base level (as Mitsuba 3's `bitmap`).
    Bilinear,
}

impl TextureFilter {
    pub const NAMES: [&'static str; 2] = ["cone", "bilinear"];

    pub fn name(self) -> &'static str {
        match self {
            TextureFilter::Cone => "cone",
            TextureFilter::Bilinear => "bilinear",
        }
    }

    pub fn from_name(name: &str) -> Option<TextureFilter> {
        match name {
            "cone" => Some(TextureFilter::Cone),
            "bilinear" => Some(TextureFilter::Bilinear),
            _ => None,
        }
    }
}

/// How the path tracer's next-event estimation picks a light.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LightSampling {
    /// `Tree` in scenes with at least `AUTO_TREE_EMITTERS` bounded emitters (meshes,
    /// shapes, point lights), else `Fixed`: measured (docs/converge.md, "Many lights"), the
    /// tree's walk costs more than its lower error gains with a handful of emitters.
    Auto,
    /// A fixed probability per light (uniform over emitters, then by area within one),
    /// wherever the shading point is.
    Fixed,
    /// By a tree over the lights' bounds, power and normal cones, from the shading point
    /// (`wavefront::shade::light_tree`): the fixed probabilities redistributed toward the
    /// lights that can reach the point. Scenes with one bounded light keep `Fixed`.
    Tree,
}

impl LightSampling {
    /// The default when neither the scene file nor the command line says.
    pub const DEFAULT: LightSampling = LightSampling::Auto;

    /// `Auto` takes the tree from this many bounded emitters on.
    pub const AUTO_TREE_EMITTERS: usize = 8;

    /// The names of the scene format and the command line.
    pub const NAMES: [&'static str; 3] = ["auto", "fixed", "tree"];

    pub fn name(self) -> &'static str {
        match self {
            LightSampling::Auto => "auto",
            LightSampling::Fixed => "fixed",
            LightSampling::Tree => "tree",
        }
    }

    pub fn from_name(name: &str) -> Option<LightSampling> {
        match name {
            "auto" => Some(LightSampling::Auto),
            "fixed" => Some(LightSampling::Fixed),
            "tree" => Some(LightSampling::Tree),
            _ => None,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleSequence {
    /// The counter-based hash of `luch_kernels::rng`: independent uniform numbers.
    Independent,
    /// Owen-scrambled Sobol 2-D pairs per dimension (`luch_kernels::sobol`): (0, m, 2)-nets
    /// over each pixel's first 2^m samples in every pair (pixel jitter, lens, light sample,
    /// BSDF sample).
    Sobol,
}

impl SampleSequence {
    /// The default when neither the scene file nor the command line says.
    pub const DEFAULT: SampleSequence = SampleSequence::Sobol;

    /// The names of the scene format and the command line.
    pub const NAMES: [&'static str; 2] = ["independent", "sobol"];

    pub fn name(self) -> &'static str {
        match self {
            SampleSequence::Independent => "independent",
            SampleSequence::Sobol => "sobol",
        }
    }

    pub fn from_name(name: &str) -> Option<SampleSequence> {
        match name {
            "independent" => Some(SampleSequence::Independent),
            "sobol" => Some(SampleSequence::Sobol),
            _ => None,
        }
    }
}

/// A crop window of the film (Mitsuba's `crop_offset_x/y`, `crop_width/height`): the image
/// holds the pixels [x, x + width) × [y, y + height) of the full film, rendered with the full
/// film's camera (its field of view and aspect come from the full size), each pixel exactly
/// as the uncropped render gives it (same film position, same random numbers).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Crop {
    pub x: u32,
    pub y: u32,
    pub width: u32,
    pub height: u32,
}

impl Crop {
    /// The whole `width × height` film.
    pub fn full(width: u32, height: u32) -> Crop {
        Crop {
            x: 0,
            y: 0,
            width,
            height,
        }
    }

    /// Non-empty and inside a `width × height` film.
    pub fn fits(&self, width: u32, height: u32) -> bool {
        self.width >= 1
            && self.height >= 1
            && u64::from(self.x) + u64::from(self.width) <= u64::from(width)
            && u64::from(self.y) + u64::from(self.height) <= u64::from(height)
    }
}

impl std::fmt::Display for Crop {
    /// `x,y,width,height`, as `--crop` and the TOML `crop` take it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{},{},{},{}", self.x, self.y, self.width, self.height)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmDesc {
    /// The full film's size (the camera's aspect and pixel grid).
    pub width: u32,
    pub height: u32,
    pub spp: u32,
    pub filter: Filter,
    pub sampler: PixelSampler,
    /// The part of the film that is rendered and written (None: all of it).
    pub crop: Option<Crop>,
    /// How a PNG is encoded from the linear image (EXR is always linear).
    pub tonemap: crate::film::ToneMap,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IntegratorKind {
    /// Unidirectional path tracing with next-event estimation and MIS.
    Path,
    /// The seed's backward ray tracing (issue 6).
    Whitted,
    /// Stochastic progressive photon mapping (issue 17).
    Sppm,
    /// Bidirectional path tracing (issue 16).
    Bdpt,
    /// Primary-sample-space Metropolis light transport over BDPT (issue 16).
    Mlt,
}

/// Metropolis light transport's options (`[integrator] type = "mlt"`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MltDesc {
    /// Markov chains, run as wavefront lanes.
    pub chains: u32,
    /// Probability of a large step (fresh uniform numbers).
    pub large_step: f32,
    /// Standard deviation of a small step's normal perturbation (wrapped to [0, 1)).
    pub sigma: f32,
    /// Bootstrap samples estimating the normalisation b and seeding the chains.
    pub bootstrap: u32,
}

impl Default for MltDesc {
    fn default() -> Self {
        Self {
            chains: 1024,
            large_step: 0.3,
            sigma: 0.01,
            bootstrap: 100_000,
        }
    }
}

/// Stochastic progressive photon mapping's options (`[integrator] type = "sppm"`); None:
/// the defaults `integrator::sppm` derives (photons: one per image pixel; radius: from the
/// pixel footprint).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SppmDesc {
    pub photons_per_pass: Option<u64>,
    pub initial_radius: Option<f32>,
    /// The radius reduction α in (0, 1) (Hachisuka & Jensen 2009; 2/3).
    pub alpha: f32,
}

impl Default for SppmDesc {
    fn default() -> Self {
        Self {
            photons_per_pass: None,
            initial_radius: None,
            alpha: 2.0 / 3.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IntegratorDesc {
    pub kind: IntegratorKind,
    /// Mitsuba's convention (1 = only directly seen emitters); None = unlimited.
    pub max_depth: Option<u32>,
    /// Russian roulette starts once this many bounces are done.
    pub rr_depth: u32,
    /// Whitted mode: the ambient light L_a of the seed's Phong model.
    pub ambient: [f32; 3],
    /// Whitted mode: a ray whose weight falls below this is not traced.
    pub min_weight: f32,
    /// Path tracer: emitters are not seen directly (Mitsuba's `hide_emitters`).
    pub hide_emitters: bool,
    /// Path tracer: which numbers samples draw (None: the file does not say, the default
    /// [`SampleSequence::DEFAULT`] applies).
    pub sampler: Option<SampleSequence>,
    /// Path tracer: how next-event estimation picks a light (None: the default
    /// [`LightSampling::DEFAULT`]).
    pub light_sampling: Option<LightSampling>,
    /// Path tracer: how image textures are filtered (None: the default, cones).
    pub texture_filter: Option<TextureFilter>,
    /// SPPM's options.
    pub sppm: SppmDesc,
    /// MLT's options.
    pub mlt: MltDesc,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinLens {
    pub aperture_radius: f32,
    pub focus_distance: f32,
}

/// The seed's pinhole (eye, look-at, up, vertical field of view; aspect from the resolution),
/// optionally with a thin lens.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraDesc {
    pub eye: [f64; 3],
    pub look_at: [f64; 3],
    pub up: [f64; 3],
    pub fov_y_deg: f64,
    pub lens: Option<ThinLens>,
    /// Mitsuba's near and far clip distances, measured along the view direction: camera rays
    /// start at the near plane and end at the far one. None = from the eye, unbounded.
    pub clip: Option<[f64; 2]>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Background {
    Constant([f32; 3]),
    /// Linear in the direction's y: L = bottom + (top − bottom)·(d_y + 1)/2.
    Gradient {
        top: [f32; 3],
        bottom: [f32; 3],
    },
    /// A latitude–longitude environment map (Mitsuba's `envmap`): seen on misses and
    /// light-sampled (importance-sampled by its luminance, MIS against BSDF sampling).
    Map(super::envmap::EnvMap),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MaterialKind {
    /// Lambert: f = ρ/π.
    Diffuse { reflectance: [f32; 3] },
    /// The seed's Phong model: ambient m_a, diffuse k_d, specular k_s, exponent b. Whitted mode
    /// uses it as written; path mode its energy-normalized form
    /// f = k_d/π + k_s·(b+2)/(2π)·max(0, cos α)^b.
    Phong {
        ambient: [f32; 3],
        diffuse: [f32; 3],
        specular: [f32; 3],
        exponent: f32,
    },
    /// Perfect specular reflection.
    Mirror { reflectance: [f32; 3] },
    /// Smooth dielectric: exact unpolarised Fresnel, Snell's law, total internal reflection.
    /// `ior` inside (against the normal), `ext_ior` outside.
    Dielectric { ior: f32, ext_ior: f32 },
    /// Rough conductor-like lobe: GGX microfacets of roughness α, Schlick Fresnel with
    /// F0 = reflectance.
    Glossy {
        reflectance: [f32; 3],
        roughness: f32,
    },
    /// Black surface that only emits (its `emission`).
    Emissive,
    /// Mitsuba's `conductor`: perfect specular reflection scaled by the exact conductor
    /// Fresnel term of complex IOR η + ik (relative to the outside), times `specular`.
    Conductor {
        eta: [f32; 3],
        k: [f32; 3],
        specular: [f32; 3],
    },
    /// Mitsuba's `roughconductor`: microfacet reflection (GGX or Beckmann, anisotropic α_u
    /// along the shading frame's first tangent) with the conductor Fresnel term.
    RoughConductor {
        eta: [f32; 3],
        k: [f32; 3],
        specular: [f32; 3],
        alpha_u: f32,
        alpha_v: f32,
        beckmann: bool,
    },
    /// Mitsuba's `plastic`: a smooth dielectric coat (relative IOR `eta`) over a diffuse base
    /// with internal scattering; `nonlinear` is Mitsuba's flag of the same name.
    Plastic {
        diffuse: [f32; 3],
        specular: [f32; 3],
        eta: f32,
        nonlinear: bool,
    },
    /// Mitsuba's `roughplastic`: the same with a microfacet coat of roughness α.
    RoughPlastic {
        diffuse: [f32; 3],
        specular: [f32; 3],
        eta: f32,
        nonlinear: bool,
        alpha: f32,
        beckmann: bool,
    },
    /// Mitsuba's `roughdielectric`: microfacet reflection and refraction, relative IOR `eta`
    /// (inside over outside).
    RoughDielectric {
        eta: f32,
        alpha_u: f32,
        alpha_v: f32,
        beckmann: bool,
        specular_r: [f32; 3],
        specular_t: [f32; 3],
    },
    /// Mitsuba's `thindielectric`: a thin slab (reflection, or straight pass-through).
    ThinDielectric {
        eta: f32,
        specular_r: [f32; 3],
        specular_t: [f32; 3],
    },
    /// Mitsuba's `blendbsdf`: (1 − weight)·`first` + weight·`second` (indices into
    /// `SceneDesc::materials`; their emission and sidedness are not used). Shading picks one
    /// of the two per vertex with those probabilities (unbiased: the vertex then uses that
    /// BSDF for both its light sample and its continuation).
    Blend {
        weight: f32,
        first: u32,
        second: u32,
    },
}

impl MaterialKind {
    /// Whether the BSDF transmits (light crosses the surface): such surfaces never flip their
    /// normal towards the ray, the side decides the IOR.
    pub fn transmits(&self) -> bool {
        matches!(
            self,
            MaterialKind::Dielectric { .. }
                | MaterialKind::RoughDielectric { .. }
                | MaterialKind::ThinDielectric { .. }
        )
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct MaterialDesc {
    pub name: String,
    pub kind: MaterialKind,
    /// Radiance emitted on the front side (linear RGB); zero for non-emitters.
    pub emission: [f32; 3],
    /// Reflect from the back side too (the normal flips to face the ray). Default false: the
    /// back of a one-sided surface is black, as in Mitsuba.
    pub two_sided: bool,
    /// Emit from the back side too. The TOML format ties it to `two_sided`; Mitsuba's area
    /// emitters are one-sided whatever the BSDF (a `twosided` BSDF reflects on both sides but
    /// emits on the front only).
    pub emits_both_sides: bool,
    /// Colour parameters given by a texture instead of a constant (at most one per slot).
    /// The kind's constant in that slot holds the texture's mean (what precomputations such
    /// as the plastics' specular sampling weight use, as Mitsuba's `Texture::mean`).
    pub textures: Vec<MaterialTexture>,
    /// A perturbation of the shading normal (Mitsuba's `bumpmap` / `normalmap`), if any.
    pub perturb: Option<Perturb>,
    /// An alpha mask (Mitsuba's `mask`, MTL `d`/`map_d`, TOML `opacity`, glTF `alphaMode`):
    /// None = opaque. Tested inside traversal (`crate::accel::alpha`), triangles only.
    pub opacity: Option<Opacity>,
}

/// How opaque a masked surface is at a hit: a ray crossing it is stopped with this
/// probability (in [0, 1]), decided by a hash of the ray and the primitive
/// (`crate::accel::alpha`), and passes through untouched otherwise.
#[derive(Clone, Debug, PartialEq)]
pub enum Opacity {
    /// The same opacity everywhere.
    Value(f32),
    /// A texture's value at the hit's (u, v): its luminance (Mitsuba's `eval_1`), clamped
    /// to [0, 1], times `scale` (glTF's `baseColorFactor` alpha; 1 elsewhere).
    Texture { texture: TextureDesc, scale: f32 },
    /// glTF `alphaMode: MASK`: opaque where the texture value times `scale` is at least
    /// `cutoff`, transparent elsewhere.
    Cutoff {
        texture: TextureDesc,
        scale: f32,
        cutoff: f32,
    },
}

/// How a material perturbs its shading normal at each hit, in the shading frame whose
/// tangent is dp/du (Gram–Schmidt against the normal) and whose second axis is n × dp/du
/// (Mitsuba 3.9's `bumpmap` and `normalmap`; the shading stage's correction is described at
/// `wavefront::shade::perturb`).
#[derive(Clone, Debug, PartialEq)]
pub enum Perturb {
    /// A height field: the texture's luminance h(u, v) displaces the surface along its
    /// shading normal n by `scale`·h, so the perturbed normal is
    /// (dp/du + n·(scale·∂h/∂u − n·dp/du)) × (dp/dv + n·(scale·∂h/∂v − n·dp/dv)),
    /// turned to the geometric normal's side. Bitmaps only (their bilinear gradient, zero
    /// for nearest filtering, as Mitsuba's `eval_1_grad`).
    Bump { texture: TextureDesc, scale: f32 },
    /// A tangent-space normal map: the texel colour c in [0, 1]³ is the normal 2c − 1 in the
    /// shading frame (tangent, bitangent, normal).
    Normal { texture: TextureDesc },
}

impl Perturb {
    pub fn texture(&self) -> &TextureDesc {
        match self {
            Perturb::Bump { texture, .. } | Perturb::Normal { texture } => texture,
        }
    }
}

/// The corner (u, v) that Mitsuba gives a mesh without texture coordinates: interpolated,
/// they are the hit's barycentrics of the second and third vertex.
pub const DEFAULT_CORNER_UVS: [[f32; 2]; 3] = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];

/// Reverse every triangle's winding (swap its second and third corner), with its texture
/// coordinates; a mesh without them gets Mitsuba's default ones first, so each point keeps
/// its (u, v).
pub fn reverse_winding(triangles: &mut [[u32; 3]], uvs: &mut Option<Vec<[[f32; 2]; 3]>>) {
    let uv = uvs.get_or_insert_with(|| vec![DEFAULT_CORNER_UVS; triangles.len()]);
    for (t, c) in triangles.iter_mut().zip(uv.iter_mut()) {
        t.swap(1, 2);
        c.swap(1, 2);
    }
}

/// The tangent frames of `Geometry::Triangles::tangents` from the triangles' corner (u, v):
/// per triangle t = dp/du (Mitsuba's, `wavefront::shade::dp_duv`) at every corner, and the
/// handedness w that makes w·(n × t) point along −dp/dv (toward decreasing v, the image's
/// up: glTF's normal-map +Y, as MikkTSpace gives it), with n the triangle's geometric normal.
/// w = 0 where the (u, v) are degenerate (dp/du undefined). For glTF files without `TANGENT`:
/// mirrored (u, v) then keep their normal map's green pointing up the image.
pub fn uv_tangents(
    positions: &[[f32; 3]],
    triangles: &[[u32; 3]],
    uvs: &[[[f32; 2]; 3]],
) -> Vec<[[f32; 4]; 3]> {
    let d = |a: [f32; 3]| glam::DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
    triangles
        .iter()
        .zip(uvs)
        .map(|(t, c)| {
            let [p0, p1, p2] = t.map(|i| d(positions[i as usize]));
            let (e1, e2) = (p1 - p0, p2 - p0);
            let (du1, dv1) = ((c[1][0] - c[0][0]) as f64, (c[1][1] - c[0][1]) as f64);
            let (du2, dv2) = ((c[2][0] - c[0][0]) as f64, (c[2][1] - c[0][1]) as f64);
            let det = du1 * dv2 - dv1 * du2;
            let n = e1.cross(e2);
            if det == 0.0 || !det.is_finite() || n.length_squared() == 0.0 {
                return [[0.0; 4]; 3];
            }
            let dpdu = (e1 * dv2 - e2 * dv1) / det;
            let dpdv = (e2 * du1 - e1 * du2) / det;
            let l = dpdu.length();
            let side = n.cross(dpdu).dot(dpdv);
            if !(l > 0.0 && l.is_finite()) || side == 0.0 || !side.is_finite() {
                return [[0.0; 4]; 3];
            }
            let w = if side < 0.0 { 1.0 } else { -1.0 };
            let t = dpdu / l;
            [[t.x as f32, t.y as f32, t.z as f32, w]; 3]
        })
        .collect()
}

impl MaterialDesc {
    pub fn is_emissive(&self) -> bool {
        self.emission.iter().any(|&e| e > 0.0)
    }

    /// The texture of `slot`, if one is bound.
    pub fn texture(&self, slot: TexSlot) -> Option<&TextureDesc> {
        self.textures
            .iter()
            .find(|t| t.slot == slot)
            .map(|t| &t.texture)
    }
}

/// Which parameter of a material a texture drives (colours, and the microfacet roughness).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexSlot {
    /// `Diffuse::reflectance`, the plastics' `diffuse`.
    Reflectance,
    /// The conductors' and plastics' `specular`, the rough and thin dielectrics' `specular_r`.
    Specular,
    /// The rough and thin dielectrics' `specular_t`.
    Transmittance,
    /// The rough conductors' and rough dielectrics' α_u (`alpha` gives α_u and α_v): a float
    /// texture, the texel colour's luminance (Mitsuba's `Texture::eval_1`).
    AlphaU,
    /// Their α_v.
    AlphaV,
    /// A blend's weight of its second material (`MaterialKind::Blend::weight`): a float
    /// texture, the luminance as for `AlphaU` (glTF's metallic channel).
    Weight,
    /// The emitted radiance (`MaterialDesc::emission`, which then holds the texture's mean,
    /// what light selection weighs the emitter by); any kind. The path tracer's light samples
    /// evaluate it at the sampled point (`wavefront::shade::lights`).
    Emission,
}

#[derive(Clone, Debug, PartialEq)]
pub struct MaterialTexture {
    pub slot: TexSlot,
    pub texture: TextureDesc,
}

/// A texture: a colour as a function of the surface's (u, v) parameterisation.
#[derive(Clone, Debug, PartialEq)]
pub enum TextureDesc {
    /// Mitsuba's `checkerboard`: with (u', v') = `to_uv`·(u, v, 1), `color0` where
    /// frac(u') > ½ and frac(v') > ½ agree (both or neither), `color1` elsewhere.
    Checkerboard {
        color0: [f32; 3],
        color1: [f32; 3],
        /// Rows of the 2×3 affine map applied to (u, v).
        to_uv: [[f32; 3]; 2],
    },
    /// Mitsuba's `bitmap`: the image at (u', v') = `to_uv`·(u, v, 1), texel (i, j) centred at
    /// ((i + ½)/w, (j + ½)/h), v' = 0 at the image's first (top) row
    /// (`luch_kernels::texture::bitmap_taps`).
    Bitmap {
        /// Shared by every texture that names the same file (`ImageCache`); two bitmaps
        /// are equal when they hold the same image (`Arc::ptr_eq`) and the same options.
        image: SharedImage,
        filter: TexFilter,
        /// Wrap modes of u (columns) and v (rows).
        wrap: [TexWrap; 2],
        to_uv: [[f32; 3]; 2],
    },
}

/// An image shared between textures; compares by identity (one `ImageCache` loads a file
/// once, so equal paths and options give the same `Arc`).
#[derive(Clone, Debug)]
pub struct SharedImage(pub Arc<Image>);

impl PartialEq for SharedImage {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

/// Mitsuba's `filter_type`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexFilter {
    Bilinear,
    Nearest,
}

/// Mitsuba's `wrap_mode`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexWrap {
    Repeat,
    Mirror,
    Clamp,
}

/// The identity `to_uv`.
pub const IDENTITY_UV: [[f32; 3]; 2] = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

impl TextureDesc {
    /// What the material's constant in the texture's slot holds (precomputations such as
    /// the plastics' specular sampling weight read it): Mitsuba's `Texture::mean`, the mean
    /// colour of a checkerboard and, for a bitmap, the mean luminance of its texels as grey
    /// (Mitsuba's bitmap `mean()` is that scalar).
    pub fn mean(&self) -> [f32; 3] {
        match self {
            TextureDesc::Checkerboard { color0, color1, .. } => {
                [0, 1, 2].map(|c| 0.5 * (color0[c] + color1[c]))
            }
            TextureDesc::Bitmap { image, .. } => [image.0.mean; 3],
        }
    }

    /// The (u, v) map.
    pub fn to_uv(&self) -> [[f32; 3]; 2] {
        match self {
            TextureDesc::Checkerboard { to_uv, .. } | TextureDesc::Bitmap { to_uv, .. } => *to_uv,
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    Sphere,
    Plane,
    Disk,
    Cone {
        r0: f32,
        r1: f32,
        cap_bottom: bool,
        cap_top: bool,
    },
    Box,
    Polygon {
        /// 2-D vertices in the local z = 0 plane, in order.
        vertices: Vec<[f32; 2]>,
    },
    /// A signed-distance shape, found by sphere tracing (src/scene/sdf.rs).
    Sdf(Box<crate::scene::sdf::SdfShape>),
    Triangles {
        positions: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        /// Per-vertex shading normals (given, or the sum of adjacent face normals), None =
        /// flat shading.
        normals: Option<Vec<[f32; 3]>>,
        /// Per triangle, its corners' texture coordinates (u, v), in the order of the
        /// triangle's vertices; None = Mitsuba's default, (u, v) = the barycentrics of the
        /// second and third vertex.
        uvs: Option<Vec<[[f32; 2]; 3]>>,
        /// Per triangle, its corners' tangent frames for normal maps (glTF's `TANGENT`, or
        /// its derived frame): (x, y, z) a tangent along +u, w = ±1 the handedness (the
        /// frame's second axis is w·(n × t)), w = 0 for none (the shading takes dp/du and
        /// n × dp/du, as Mitsuba). None for every loader but glTF.
        tangents: Option<Vec<[[f32; 4]; 3]>>,
        /// Where the triangles came from (mesh file, or `inline`), for messages.
        source: String,
    },
}

#[derive(Clone, Debug, PartialEq)]
pub struct ShapeDesc {
    pub name: String,
    /// Index into `SceneDesc::materials`.
    pub material: u32,
    pub geometry: Geometry,
    /// Local → world (identity for `Triangles`, whose vertices are already in world space).
    pub to_world: Affine,
    /// The front side is the other one (Mitsuba's `flip_normals`) for analytic shapes; a
    /// loader flips triangles itself (winding and normals), so it is false for `Triangles`.
    pub flip_normals: bool,
}

/// A point light of radiant intensity `intensity` (W/sr per channel): irradiance I·cos/d².
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: [f64; 3],
    pub intensity: [f32; 3],
}

/// A spot light (Mitsuba 3's `spot`): at `to_world`'s origin, shining along its +z axis with
/// radiant intensity `intensity` (W/sr per channel) at the centre, full within `beam_width_deg`
/// of the axis, falling linearly in angle to 0 at `cutoff_angle_deg` (0 < beam ≤ cutoff; the
/// angles are measured in the light's own frame: Mitsuba maps world directions back through
/// `to_world`'s inverse, so a scaled frame narrows or widens the cone as it does there).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpotLight {
    pub to_world: Affine,
    pub intensity: [f32; 3],
    pub cutoff_angle_deg: f32,
    pub beam_width_deg: f32,
}

/// A directional light (Mitsuba 3's `directional`): a delta light at infinity whose light
/// travels along the unit vector `direction`, with irradiance `irradiance` (W/m² per channel)
/// on a surface facing it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DirectionalLight {
    pub direction: [f64; 3],
    pub irradiance: [f32; 3],
}

/// Delta lights other than point lights (issue 13: Mitsuba's `spot` and `directional`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum DeltaLight {
    Spot(SpotLight),
    Directional(DirectionalLight),
}

#[derive(Clone, Debug, PartialEq)]
pub struct SceneDesc {
    /// The file it came from (or `builtin:NAME`), for messages.
    pub source: String,
    /// The directory mesh paths are relative to.
    pub base_dir: PathBuf,
    pub camera: CameraDesc,
    pub background: Background,
    pub materials: Vec<MaterialDesc>,
    pub shapes: Vec<ShapeDesc>,
    pub point_lights: Vec<PointLight>,
    /// Spot and directional lights.
    pub delta_lights: Vec<DeltaLight>,
    /// The Whitted-mode extras (materials' coefficients, sky, square lights, compat rules).
    pub whitted: WhittedDesc,
}

/// A scene as a front end reads it: the scene, and what its file says about rendering it (the
/// `[film]` and `[integrator]` tables). Those are settings, not scene: they become the defaults
/// of `integrator::RenderSettings`, which the command line overrides; the scene never holds
/// them.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneFile {
    pub scene: SceneDesc,
    pub film: FilmDesc,
    pub integrator: IntegratorDesc,
}

impl Default for FilmDesc {
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            spp: 16,
            filter: Filter::Box,
            sampler: PixelSampler::Random,
            crop: None,
            tonemap: crate::film::ToneMap::Srgb,
        }
    }
}

impl Default for IntegratorDesc {
    fn default() -> Self {
        Self {
            kind: IntegratorKind::Path,
            max_depth: None,
            rr_depth: 5,
            ambient: [0.0; 3],
            min_weight: 1e-3,
            hide_emitters: false,
            sampler: None,
            light_sampling: None,
            texture_filter: None,
            sppm: SppmDesc::default(),
            mlt: MltDesc::default(),
        }
    }
}

/// Whitted-mode scene data (issue 6): the part of a [`SceneDesc`] only the `whitted`
/// integrator reads.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WhittedDesc {
    /// Per material of `SceneDesc::materials` (same index): the coefficients a `whitted`
    /// material gave; None = derived from the material's kind (`WhittedMaterial::of_kind`).
    pub materials: Vec<Option<WhittedMaterial>>,
    /// A sky that replaces the background in Whitted mode.
    pub sky: Option<Sky>,
    /// Lights that are a random point of a parallelogram per shading point (Kensler's card).
    pub square_lights: Vec<SquareLight>,
    /// Compatibility rules of a reference program.
    pub compat: Compat,
    /// The camera's aperture is a square of half side `aperture_radius` (in the camera's
    /// right/up plane) instead of a disk.
    pub square_aperture: bool,
    /// Secondary rays start exactly at the hit point with this tmin (no offset), instead of the
    /// scale-aware origin offset.
    pub ray_epsilon: Option<f32>,
}

/// Which reference program's rules the Whitted integrator follows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compat {
    #[default]
    None,
    /// Heckbert's minray (1987): samples at integer pixel offsets (no half-pixel shift) and
    /// sphere lights without distance falloff (E = L_e·cos θ; the shadow ray is aimed at the
    /// centre, as for every sphere light). Refraction needs no switch: minray's N points
    /// inward, so its η is the physical n_i/n_t (1/ir entering), not "ir on entry".
    Heckbert,
    /// Kensler's Pixar postcard: the card's own path rules over one SDF shape whose parts 1,
    /// 2, 3 are its letters, room and sun (`src/integrator/pixar.rs`).
    KenslerPixar,
}

/// The Whitted material of the seed and of the business cards:
/// L = e + C⊙k_a⊙L_a + Σ_lights vis·E_l⊙(C⊙k_d·max(0, n·l) + k_spec·max(0, r·l)^b)
///     + k_s⊙L(reflected) + k_t⊙L(refracted),
/// with C the colour (or the checker's colour at the hit), e the material's emission. With
/// `fresnel`, the transmitted part k_t is split by the exact dielectric Fresnel factor F into
/// F·k_t reflected and (1 − F)·k_t refracted (all of it reflected under total internal
/// reflection); without it, k_s and k_t are fixed and total internal reflection adds nothing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WhittedMaterial {
    pub color: [f32; 3],
    pub checker: Option<Checker>,
    pub ka: [f32; 3],
    pub kd: [f32; 3],
    pub ks: [f32; 3],
    pub kt: [f32; 3],
    pub specular: [f32; 3],
    pub exponent: f32,
    /// Relative index of refraction inside/outside.
    pub ior: f32,
    pub fresnel: bool,
}

impl WhittedMaterial {
    /// The Whitted reading of a path-tracer material: diffuse ρ → C = ρ, k_a = 1, k_d = 1/π (a
    /// point light then gives ρ/π·I·cos/d², as in the path tracer); Phong as written (k_a, k_d,
    /// k_s of the seed's formula, no 1/π); mirror and glossy → k_s = reflectance; dielectric →
    /// k_t = 1 with Fresnel; emissive → black.
    pub fn of_kind(kind: &MaterialKind) -> Self {
        let base = WhittedMaterial {
            color: [1.0; 3],
            checker: None,
            ka: [0.0; 3],
            kd: [0.0; 3],
            ks: [0.0; 3],
            kt: [0.0; 3],
            specular: [0.0; 3],
            exponent: 1.0,
            ior: 1.0,
            fresnel: false,
        };
        match *kind {
            MaterialKind::Diffuse { reflectance } => WhittedMaterial {
                color: reflectance,
                ka: [1.0; 3],
                kd: [std::f32::consts::FRAC_1_PI; 3],
                ..base
            },
            MaterialKind::Phong {
                ambient,
                diffuse,
                specular,
                exponent,
            } => WhittedMaterial {
                ka: ambient,
                kd: diffuse,
                specular,
                exponent,
                ..base
            },
            MaterialKind::Mirror { reflectance } | MaterialKind::Glossy { reflectance, .. } => {
                WhittedMaterial {
                    ks: reflectance,
                    ..base
                }
            }
            MaterialKind::Dielectric { ior, ext_ior } => WhittedMaterial {
                kt: [1.0; 3],
                ior: ior / ext_ior,
                fresnel: true,
                ..base
            },
            MaterialKind::Emissive => base,
            // Mitsuba's materials read as their nearest Whitted terms: a conductor reflects
            // its specular tint, a plastic is its diffuse base, a dielectric refracts.
            MaterialKind::Conductor { specular, .. }
            | MaterialKind::RoughConductor { specular, .. } => WhittedMaterial {
                ks: specular,
                ..base
            },
            MaterialKind::Plastic { diffuse, .. } | MaterialKind::RoughPlastic { diffuse, .. } => {
                WhittedMaterial {
                    color: diffuse,
                    ka: [1.0; 3],
                    kd: [std::f32::consts::FRAC_1_PI; 3],
                    ..base
                }
            }
            MaterialKind::Blend { .. } => base,
            MaterialKind::RoughDielectric { eta, .. }
            | MaterialKind::ThinDielectric { eta, .. } => WhittedMaterial {
                kt: [1.0; 3],
                ior: eta,
                fresnel: true,
                ..base
            },
        }
    }
}

/// A checkerboard in world x and y (squares of side `size`): Kensler's rule, square
/// (ceil(x/size) + ceil(y/size)) odd → `odd`, else `even`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Checker {
    pub size: f32,
    pub odd: [f32; 3],
    pub even: [f32; 3],
}

/// L(d) = color·(1 − d·up)^exponent (Kensler's sky: (0.7, 0.6, 1)·(1 − d_z)^4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sky {
    pub color: [f32; 3],
    pub exponent: f32,
    pub up: [f32; 3],
}

/// A light at a uniformly random point corner + ξ₁·edge1 + ξ₂·edge2, drawn anew at every
/// shading point; irradiance I·cos θ/d² (`falloff`) or I·cos θ (no falloff, Kensler's card).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SquareLight {
    pub corner: [f64; 3],
    pub edge1: [f64; 3],
    pub edge2: [f64; 3],
    pub intensity: [f32; 3],
    pub falloff: bool,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn translation_moves_every_position_and_keeps_directions() {
        let t = [1e5, -1e5, 1e5];
        let tri = ShapeDesc {
            name: "tri".into(),
            material: 0,
            geometry: Geometry::Triangles {
                positions: vec![[0.1, 0.2, 0.3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
                triangles: vec![[0, 1, 2]],
                normals: Some(vec![[0.0, 0.0, 1.0]; 3]),
                uvs: None,
                tangents: None,
                source: "inline".into(),
            },
            to_world: Affine::IDENTITY,
            flip_normals: false,
        };
        let sphere = ShapeDesc {
            name: "ball".into(),
            material: 0,
            geometry: Geometry::Sphere,
            to_world: Affine {
                linear: [[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]],
                translation: [0.5, 0.25, -3.6],
            },
            flip_normals: false,
        };
        let desc = SceneDesc {
            source: "test".into(),
            base_dir: ".".into(),
            camera: CameraDesc {
                eye: [0.0, 3.5, 11.0],
                look_at: [0.0, 0.6, 0.0],
                up: [0.0, 1.0, 0.0],
                fov_y_deg: 40.0,
                lens: None,
                clip: None,
            },
            background: Background::Constant([0.0; 3]),
            materials: Vec::new(),
            shapes: vec![tri, sphere],
            point_lights: vec![PointLight {
                position: [1.0, 2.0, 3.0],
                intensity: [1.0; 3],
            }],
            delta_lights: Vec::new(),
            whitted: WhittedDesc::default(),
        };
        let m = desc.translated(t);
        let Geometry::Triangles {
            positions, normals, ..
        } = &m.shapes[0].geometry
        else {
            panic!("triangles stay triangles")
        };
        // 0.1 + 1e5 rounds to the f32 grid of spacing 2^-7 there: 12800013/128 = 100000.1015625.
        let grid = [12_800_013, -12_799_974, 12_800_038].map(|k: i32| k as f32 / 128.0);
        assert_eq!(positions[0], grid);
        assert_eq!(positions[1], [100_001.0, -100_000.0, 100_000.0]);
        assert_eq!(normals.as_ref().unwrap()[0], [0.0, 0.0, 1.0]);
        assert_eq!(m.shapes[0].to_world, Affine::IDENTITY);
        assert_eq!(m.shapes[1].to_world.linear, desc.shapes[1].to_world.linear);
        assert_eq!(
            m.shapes[1].to_world.translation,
            [0.5 + 1e5, 0.25 - 1e5, -3.6 + 1e5]
        );
        assert_eq!(
            m.point_lights[0].position,
            [1.0 + 1e5, 2.0 - 1e5, 3.0 + 1e5]
        );
        assert_eq!(m.camera.eye, [1e5, 3.5 - 1e5, 11.0 + 1e5]);
        assert_eq!(m.camera.look_at, [1e5, 0.6 - 1e5, 1e5]);
        assert_eq!(m.camera.up, desc.camera.up);
        // Translating back by -t restores the analytic shapes and the camera (f64, exact here
        // up to the last bit of the sums).
        let back = m.translated([-1e5, 1e5, -1e5]);
        for (a, b) in back.camera.eye.iter().zip(desc.camera.eye) {
            assert!((a - b).abs() <= 1e-10);
        }
    }

    #[test]
    fn affine_inverse_and_composition() {
        let a = Affine {
            linear: [[2.0, 1.0, 0.0], [0.0, 3.0, 0.5], [1.0, 0.0, 4.0]],
            translation: [1.0, -2.0, 3.0],
        };
        let inv = a.inverse_linear().unwrap();
        #[allow(clippy::needless_range_loop)]
        for i in 0..3 {
            for j in 0..3 {
                let x: f64 = (0..3).map(|k| inv[i][k] * a.linear[k][j]).sum();
                assert!(
                    (x - f64::from(u8::from(i == j))).abs() < 1e-14,
                    "{i}{j}: {x}"
                );
            }
        }
        let t = Affine {
            translation: [5.0, 0.0, 0.0],
            ..Affine::IDENTITY
        };
        assert_eq!(t.then_after(&a).point([0.0; 3]), [6.0, -2.0, 3.0]);
        assert_eq!(a.then_after(&t).point([0.0; 3]), a.point([5.0, 0.0, 0.0]));
        let flat = Affine {
            linear: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]],
            ..Affine::IDENTITY
        };
        assert!(flat.inverse_linear().is_none());
        let tiny = Affine {
            linear: [[1e-9, 0.0, 0.0], [0.0, 1e-9, 0.0], [0.0, 0.0, 1e-9]],
            ..Affine::IDENTITY
        };
        assert!(tiny.inverse_linear().is_some());
    }
}
