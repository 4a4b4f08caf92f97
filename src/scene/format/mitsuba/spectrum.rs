//! Spectra and named materials reduced to linear RGB the way Mitsuba 3's RGB variants reduce
//! them, so that a scene file gives luch the same colours it gives Mitsuba.
//!
//! A `<spectrum>` of wavelength:value pairs becomes RGB by Mitsuba's `spectrum_list_to_srgb`
//! (`src/core/spectrum.cpp`): 1000 wavelengths evenly spaced over [360, 830] nm (both ends
//! included), the spectrum linearly interpolated between its samples and zero outside them,
//! each sample weighted by the CIE 1931 colour-matching functions (linearly interpolated
//! between the 5 nm table entries) and, for everything but emitters, by the D65 illuminant
//! normalised so that ∫ȳ·D65 = 1 over the tables; the sum times (830 − 360)/1000, converted
//! by the XYZ → linear sRGB matrix, then clamped: to [0, 1] for reflectances, to ≥ 0 otherwise.
//! Emitters are not weighted by D65 (their spectrum is the emitted power itself). A uniform
//! spectrum `value="v"` is grey v, except in an emitter, where Mitsuba gives v times the sRGB
//! colour of XYZ (1, 1, 1) ("a uniform spectrum does not produce a uniform RGB response in
//! sRGB", `properties.cpp`).
//! The data tables are the CIE's (CIE 015:2004); the named conductors' η and k are the RGB
//! values Mitsuba 3.9.1 computes from its measured spectra (read off `mi.traverse` of a
//! `conductor` with that `material`; `benches/peers/mitsuba_facts.py` records them).

use super::props::{number, numbers};
use super::xml::Elem;
use crate::Result;

/// What a colour parameter is, which decides how a spectrum becomes RGB.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorUse {
    /// A reflectance or transmittance: D65-weighted, clamped to [0, 1].
    Reflectance,
    /// An emitter's radiance or intensity: unweighted, unbounded.
    Emission,
    /// Another unbounded quantity (a conductor's η and k): D65-weighted, clamped to ≥ 0.
    Unbounded,
}

/// The lowest and highest wavelength of the tables (nm).
pub const CIE_MIN: f64 = 360.0;
pub const CIE_MAX: f64 = 830.0;

/// XYZ → linear sRGB (IEC 61966-2-1, D65 white), the matrix Mitsuba uses.
const XYZ_TO_SRGB: [[f64; 3]; 3] = [
    [3.240479, -1.537150, -0.498535],
    [-0.969256, 1.875991, 0.041556],
    [0.055648, -0.204043, 1.057311],
];

pub fn xyz_to_srgb(c: [f64; 3]) -> [f64; 3] {
    XYZ_TO_SRGB.map(|r| r[0] * c[0] + r[1] * c[1] + r[2] * c[2])
}

/// Linear interpolation in a 5 nm table starting at CIE_MIN (zero outside).
fn table_at<const N: usize>(t: &[[f32; N]], w: f64) -> [f64; N] {
    let x = (w - CIE_MIN) / 5.0;
    if !(0.0..=(t.len() - 1) as f64).contains(&x) {
        return [0.0; N];
    }
    let i = (x.floor() as usize).min(t.len() - 2);
    let f = x - i as f64;
    core::array::from_fn(|k| f64::from(t[i][k]) * (1.0 - f) + f64::from(t[i + 1][k]) * f)
}

/// Mitsuba's normalisations (`MI_CIE_Y_NORMALIZATION`, `MI_CIE_D65_NORMALIZATION`; their
/// values, not re-derivations: the 1000-point rule over the 5 nm tables differs by 0.11 %, and
/// the colours must be Mitsuba's to the last digit it prints). Mitsuba's colour-matching
/// functions carry the first factor, so an emitter's spectrum of 1 everywhere has Y ≈ 1; its
/// D65 carries the second, so that together a reflectance of 1 has Y = 1.
const CIE_Y_NORMALIZATION: f64 = 0.009367658735689113;
const CIE_D65_NORMALIZATION: f64 = 0.010101273599490354;

/// Mitsuba's `spectrum_list_to_srgb(wavelengths, values, bounded, d65)`.
pub fn spectrum_to_srgb(wavelengths: &[f64], values: &[f64], use_: ColorUse) -> [f64; 3] {
    let d65 = use_ != ColorUse::Emission;
    let mut xyz = [0.0; 3];
    let (first, last) = (wavelengths[0], wavelengths[wavelengths.len() - 1]);
    for i in 0..1000 {
        let w = CIE_MIN + i as f64 / 999.0 * (CIE_MAX - CIE_MIN);
        if w < first || w > last {
            continue;
        }
        let k = wavelengths
            .partition_point(|&x| x <= w)
            .clamp(1, wavelengths.len() - 1)
            - 1;
        let (w0, w1, v0, v1) = (wavelengths[k], wavelengths[k + 1], values[k], values[k + 1]);
        let v = ((w - w1) * v0 + (w0 - w) * v1) / (w0 - w1);
        let cmf = table_at(&CIE_1931_5NM, w);
        let s = if d65 {
            table_at(&D65_ROWS, w)[0] * CIE_D65_NORMALIZATION
        } else {
            1.0
        };
        for c in 0..3 {
            xyz[c] += cmf[c] * v * s;
        }
    }
    let step = (CIE_MAX - CIE_MIN) / 1000.0 * CIE_Y_NORMALIZATION;
    let rgb = xyz_to_srgb(xyz.map(|x| x * step));
    match use_ {
        ColorUse::Reflectance => rgb.map(|x| x.clamp(0.0, 1.0)),
        _ => rgb.map(|x| x.max(0.0)),
    }
}

/// A `<spectrum>` element: `value="v"` (uniform), `value="λ:v, λ:v, …"` (increasing
/// wavelengths, at least two), or `filename="x.spd"` (lines "λ v", `#` comments).
pub fn parse(e: &Elem, use_: ColorUse) -> Result<[f64; 3]> {
    let (w, v) = if let Some(f) = e.attr("filename") {
        e.only_attrs(&["name", "filename"])?;
        let path = e.dir.join(f);
        let text = std::fs::read_to_string(&path)
            .map_err(|err| e.loc.fail(format!("cannot read {}: {err}", path.display())))?;
        let (mut w, mut v) = (Vec::new(), Vec::new());
        for (k, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let n = numbers(e, line).map_err(|_| {
                e.loc.fail(format!(
                    "{}:{}: expected \"wavelength value\", found {line:?}",
                    path.display(),
                    k + 1
                ))
            })?;
            match n.as_slice() {
                [a, b] => {
                    w.push(*a);
                    v.push(*b);
                }
                _ => {
                    return Err(e.loc.fail(format!(
                        "{}:{}: expected \"wavelength value\", found {line:?}",
                        path.display(),
                        k + 1
                    )))
                }
            }
        }
        (w, v)
    } else {
        e.only_attrs(&["name", "value"])?;
        let text = e.req("value")?;
        if !text.contains(':') {
            let g = number(e, text)?;
            return Ok(match use_ {
                ColorUse::Emission => xyz_to_srgb([1.0; 3]).map(|c| c * g),
                _ => [g; 3],
            });
        }
        let (mut w, mut v) = (Vec::new(), Vec::new());
        for pair in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (a, b) = pair.split_once(':').ok_or_else(|| {
                e.loc
                    .fail(format!("spectrum entry {pair:?} is not wavelength:value"))
            })?;
            w.push(number(e, a)?);
            v.push(number(e, b)?);
        }
        (w, v)
    };
    if w.len() < 2 {
        return Err(e
            .loc
            .fail("a spectrum needs at least two wavelength:value pairs"));
    }
    if let Some(k) = (1..w.len()).find(|&k| w[k] <= w[k - 1]) {
        return Err(e.loc.fail(format!(
            "spectrum wavelengths must increase: {} after {}",
            w[k],
            w[k - 1]
        )));
    }
    Ok(spectrum_to_srgb(&w, &v, use_))
}

/// A conductor's (η, k) by Mitsuba's material name.
pub fn named_conductor(name: &str) -> Option<([f64; 3], [f64; 3])> {
    NAMED_CONDUCTORS
        .iter()
        .find(|c| c.0 == name)
        .map(|c| (c.1, c.2))
}

/// D65 as one-column rows (for `table_at`).
const D65_ROWS: [[f32; 1]; 95] = {
    let mut r = [[0.0f32; 1]; 95];
    let mut i = 0;
    while i < 95 {
        r[i][0] = D65_5NM[i];
        i += 1;
    }
    r
};

/// The RGB η and k Mitsuba 3.9.1 uses for each named conductor (`material="…"`) in RGB mode:
/// its measured spectra (mostly Palik's handbook) reduced as above; "none" is Mitsuba's
/// perfect mirror (η = 0, k = 1).
pub const NAMED_CONDUCTORS: &[(&str, [f64; 3], [f64; 3])] = &[
    ("none", [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]),
    (
        "a-C",
        [2.9440458, 2.2271364, 1.9681617],
        [0.8874649, 0.7992985, 0.81529],
    ),
    (
        "Ag",
        [0.1552762, 0.11672796, 0.13838764],
        [4.8283544, 3.1222224, 2.1469011],
    ),
    (
        "Al",
        [1.6575009, 0.8804047, 0.52124447],
        [9.223811, 6.269502, 4.837004],
    ),
    (
        "AlAs",
        [3.605296, 3.2329378, 2.2163186],
        [0.00067944, 0.0, 0.00751271],
    ),
    (
        "AlAs_palik",
        [3.605296, 3.2329378, 2.2163186],
        [0.00067944, 0.0, 0.00751271],
    ),
    (
        "AlSb",
        [0.0, 4.1393747, 4.6692543],
        [0.0, 0.09400908, 1.30057],
    ),
    (
        "AlSb_palik",
        [0.0, 4.1393747, 4.6692543],
        [0.0, 0.09400908, 1.30057],
    ),
    (
        "Au",
        [0.14303598, 0.37530708, 1.4420453],
        [3.982997, 2.3855565, 1.6033592],
    ),
    (
        "Be",
        [4.1850123, 3.1850293, 2.7840612],
        [3.835466, 3.0101223, 2.868994],
    ),
    (
        "Be_palik",
        [4.1850123, 3.1850293, 2.7840612],
        [3.835466, 3.0101223, 2.868994],
    ),
    (
        "Cr",
        [4.3696675, 2.9165053, 1.6549046],
        [5.206547, 4.231306, 3.7546988],
    ),
    ("CsI", [2.1448996, 1.7023189, 1.6624272], [0.0, 0.0, 0.0]),
    (
        "CsI_palik",
        [2.1448996, 1.7023189, 1.6624272],
        [0.0, 0.0, 0.0],
    ),
    (
        "Cu",
        [0.20100547, 0.9237495, 1.1022154],
        [3.9132621, 2.4530451, 2.1420898],
    ),
    (
        "Cu_palik",
        [0.21322851, 0.9197154, 1.1024108],
        [3.9218733, 2.4573317, 2.136584],
    ),
    (
        "Cu2O",
        [3.5517726, 2.9498696, 2.7518754],
        [0.11420702, 0.19389686, 0.6061339],
    ),
    (
        "Cu2O_palik",
        [3.5517726, 2.9498696, 2.7518754],
        [0.11420702, 0.19389686, 0.6061339],
    ),
    (
        "CuO",
        [3.247541, 2.4478052, 2.2102196],
        [0.52108955, 0.57003075, 0.72217894],
    ),
    (
        "CuO_palik",
        [3.247541, 2.4478052, 2.2102196],
        [0.52108955, 0.57003075, 0.72217894],
    ),
    ("d-C", [2.7087197, 2.3188257, 2.2288976], [0.0, 0.0, 0.0]),
    (
        "d-C_palik",
        [2.7087197, 2.3188257, 2.2288976],
        [0.0, 0.0, 0.0],
    ),
    (
        "Hg",
        [2.3989387, 1.440028, 0.9095704],
        [6.327587, 4.371925, 3.4217637],
    ),
    (
        "Hg_palik",
        [2.3989387, 1.440028, 0.9095704],
        [6.327587, 4.371925, 3.4217637],
    ),
    (
        "HgTe",
        [4.77904, 3.2311962, 2.6599011],
        [1.6316127, 1.5808104, 1.7292874],
    ),
    (
        "HgTe_palik",
        [4.77904, 3.2311962, 2.6599011],
        [1.6316127, 1.5808104, 1.7292874],
    ),
    (
        "Ir",
        [3.0863, 2.0821905, 1.6179146],
        [5.592153, 4.067088, 3.267312],
    ),
    (
        "Ir_palik",
        [3.0863, 2.0821905, 1.6179146],
        [5.592153, 4.067088, 3.267312],
    ),
    (
        "K",
        [0.06404319, 0.04640977, 0.03818491],
        [2.1041996, 1.34894, 0.9131259],
    ),
    (
        "K_palik",
        [0.06404319, 0.04640977, 0.03818491],
        [2.1041996, 1.34894, 0.9131259],
    ),
    (
        "Li",
        [0.26579094, 0.19561832, 0.22094862],
        [3.540155, 2.3111234, 1.6686072],
    ),
    (
        "Li_palik",
        [0.26579094, 0.19561832, 0.22094862],
        [3.540155, 2.3111234, 1.6686072],
    ),
    ("MgO", [2.0895839, 1.6507235, 1.594879], [0.0, 0.0, 0.0]),
    (
        "MgO_palik",
        [2.0895839, 1.6507235, 1.594879],
        [0.0, 0.0, 0.0],
    ),
    (
        "Mo",
        [4.483974, 3.5251307, 2.7763104],
        [4.1114373, 3.420827, 3.1506073],
    ),
    (
        "Mo_palik",
        [4.483974, 3.5251307, 2.7763104],
        [4.1114373, 3.420827, 3.1506073],
    ),
    (
        "Na_palik",
        [0.06026936, 0.05614095, 0.06198843],
        [3.1792734, 2.1124904, 1.5790411],
    ),
    (
        "Nb",
        [3.420074, 2.7900932, 2.3956294],
        [3.4413946, 2.7376661, 2.5797458],
    ),
    (
        "Nb_palik",
        [3.420074, 2.7900932, 2.3956294],
        [3.4413946, 2.7376661, 2.5797458],
    ),
    (
        "Ni_palik",
        [2.3673046, 1.6633731, 1.4670781],
        [4.4988117, 3.050153, 2.3454392],
    ),
    (
        "Rh",
        [2.5857935, 1.8602164, 1.5542634],
        [6.7822604, 4.702987, 3.976073],
    ),
    (
        "Rh_palik",
        [2.5857935, 1.8602164, 1.5542634],
        [6.7822604, 4.702987, 3.976073],
    ),
    (
        "Se",
        [4.0583115, 2.842935, 2.8208535],
        [0.75404954, 0.6384435, 0.52180755],
    ),
    (
        "Se_palik",
        [4.0583115, 2.842935, 2.8208535],
        [0.75404954, 0.6384435, 0.52180755],
    ),
    (
        "SiC",
        [3.1723416, 2.5259717, 2.4793706],
        [0.00000075, 0.0, 0.00001019],
    ),
    (
        "SiC_palik",
        [3.1723416, 2.5259717, 2.4793706],
        [0.00000075, 0.0, 0.00001019],
    ),
    ("SnTe", [4.5242496, 1.981645, 1.2815913], [0.0, 0.0, 0.0]),
    (
        "SnTe_palik",
        [4.5242496, 1.981645, 1.2815913],
        [0.0, 0.0, 0.0],
    ),
    (
        "Ta",
        [2.062721, 2.3929389, 2.6279287],
        [2.4083598, 1.7414864, 1.9470278],
    ),
    (
        "Ta_palik",
        [2.062721, 2.3929389, 2.6279287],
        [2.4083598, 1.7414864, 1.9470278],
    ),
    (
        "Te",
        [7.3902335, 4.482105, 2.637106],
        [3.2560222, 3.5270588, 3.2920542],
    ),
    (
        "Te_palik",
        [7.3902335, 4.482105, 2.637106],
        [3.2560222, 3.5270588, 3.2920542],
    ),
    ("ThF4", [1.8307136, 1.4422286, 1.3876476], [0.0, 0.0, 0.0]),
    (
        "ThF4_palik",
        [1.8307136, 1.4422286, 1.3876476],
        [0.0, 0.0, 0.0],
    ),
    (
        "TiC",
        [3.7005284, 2.8374221, 2.582287],
        [3.265635, 2.3515892, 2.1727905],
    ),
    (
        "TiC_palik",
        [3.7005284, 2.8374221, 2.582287],
        [3.265635, 2.3515892, 2.1727905],
    ),
    (
        "TiN",
        [1.6484497, 1.150516, 1.3798234],
        [3.368328, 1.9434981, 1.1020677],
    ),
    (
        "TiN_palik",
        [1.6484497, 1.150516, 1.3798234],
        [3.368328, 1.9434981, 1.1020677],
    ),
    (
        "TiO2",
        [3.45661, 2.8017359, 2.905175],
        [0.00010526, 0.0, 0.00065289],
    ),
    (
        "TiO2_palik",
        [3.45661, 2.8017359, 2.905175],
        [0.00010526, 0.0, 0.00065289],
    ),
    (
        "VC",
        [3.657566, 2.752736, 2.532672],
        [3.0683007, 2.1986873, 1.9631927],
    ),
    (
        "VC_palik",
        [3.657566, 2.752736, 2.532672],
        [3.0683007, 2.1986873, 1.9631927],
    ),
    (
        "V_palik",
        [4.277582, 3.5129488, 2.7610714],
        [3.4913008, 2.8894548, 3.111522],
    ),
    (
        "VN",
        [2.8656023, 2.119189, 1.9400911],
        [3.0322425, 2.0561156, 1.6163063],
    ),
    (
        "VN_palik",
        [2.8656023, 2.119189, 1.9400911],
        [3.0322425, 2.0561156, 1.6163063],
    ),
    (
        "W",
        [4.3708167, 3.3002465, 2.9984074],
        [3.5006406, 2.604874, 2.2732332],
    ),
];

/// CIE 1931 2° colour-matching functions x̄, ȳ, z̄ at 360, 365, …, 830 nm (CIE 015:2004,
/// Table T.4, the 5 nm subset).
pub const CIE_1931_5NM: [[f32; 3]; 95] = [
    [0.0001299, 0.000003917, 0.0006061],
    [0.0002321, 0.000006965, 0.001086],
    [0.0004149, 0.00001239, 0.001946],
    [0.0007416, 0.00002202, 0.003486],
    [0.001368, 0.000039, 0.006450001],
    [0.002236, 0.000064, 0.01054999],
    [0.004243, 0.00012, 0.02005001],
    [0.00765, 0.000217, 0.03621],
    [0.01431, 0.000396, 0.06785001],
    [0.02319, 0.00064, 0.1102],
    [0.04351, 0.00121, 0.2074],
    [0.07763, 0.00218, 0.3713],
    [0.13438, 0.004, 0.6456],
    [0.21477, 0.0073, 1.0390501],
    [0.2839, 0.0116, 1.3856],
    [0.3285, 0.01684, 1.62296],
    [0.34828, 0.023, 1.74706],
    [0.34806, 0.0298, 1.7826],
    [0.3362, 0.038, 1.77211],
    [0.3187, 0.048, 1.7441],
    [0.2908, 0.06, 1.6692],
    [0.2511, 0.0739, 1.5281],
    [0.19536, 0.09098, 1.28764],
    [0.1421, 0.1126, 1.0419],
    [0.09564, 0.13902, 0.8129501],
    [0.05795001, 0.1693, 0.6162],
    [0.03201, 0.20802, 0.46518],
    [0.0147, 0.2586, 0.3533],
    [0.0049, 0.323, 0.272],
    [0.0024, 0.4073, 0.2123],
    [0.0093, 0.503, 0.1582],
    [0.0291, 0.6082, 0.1117],
    [0.06327, 0.71, 0.07824999],
    [0.1096, 0.7932, 0.05725001],
    [0.1655, 0.862, 0.04216],
    [0.2257499, 0.9148501, 0.02984],
    [0.2904, 0.954, 0.0203],
    [0.3597, 0.9803, 0.0134],
    [0.4334499, 0.9949501, 0.008749999],
    [0.5120501, 1.0, 0.005749999],
    [0.5945, 0.995, 0.0039],
    [0.6784, 0.9786, 0.002749999],
    [0.7621, 0.952, 0.0021],
    [0.8425, 0.9154, 0.0018],
    [0.9163, 0.87, 0.001650001],
    [0.9786, 0.8163, 0.0014],
    [1.0263, 0.757, 0.0011],
    [1.0567, 0.6949, 0.001],
    [1.0622, 0.631, 0.0008],
    [1.0456, 0.5668, 0.0006],
    [1.0026, 0.503, 0.00034],
    [0.9384, 0.4412, 0.00024],
    [0.8544499, 0.381, 0.00019],
    [0.7514, 0.321, 0.0001],
    [0.6424, 0.265, 0.00004999999],
    [0.5419, 0.217, 0.00003],
    [0.4479, 0.175, 0.00002],
    [0.3608, 0.1382, 0.00001],
    [0.2835, 0.107, 0.0],
    [0.2187, 0.0816, 0.0],
    [0.1649, 0.061, 0.0],
    [0.1212, 0.04458, 0.0],
    [0.0874, 0.032, 0.0],
    [0.0636, 0.0232, 0.0],
    [0.04677, 0.017, 0.0],
    [0.0329, 0.01192, 0.0],
    [0.0227, 0.00821, 0.0],
    [0.01584, 0.005723, 0.0],
    [0.01135916, 0.004102, 0.0],
    [0.008110916, 0.002929, 0.0],
    [0.005790346, 0.002091, 0.0],
    [0.004109457, 0.001484, 0.0],
    [0.002899327, 0.001047, 0.0],
    [0.00204919, 0.00074, 0.0],
    [0.001439971, 0.00052, 0.0],
    [0.0009999493, 0.0003611, 0.0],
    [0.0006900786, 0.0002492, 0.0],
    [0.0004760213, 0.0001719, 0.0],
    [0.0003323011, 0.00012, 0.0],
    [0.0002348261, 0.0000848, 0.0],
    [0.0001661505, 0.00006, 0.0],
    [0.000117413, 0.0000424, 0.0],
    [0.00008307527, 0.00003, 0.0],
    [0.00005870652, 0.0000212, 0.0],
    [0.00004150994, 0.00001499, 0.0],
    [0.00002935326, 0.0000106, 0.0],
    [0.00002067383, 0.0000074657, 0.0],
    [0.00001455977, 0.0000052578, 0.0],
    [0.00001025398, 0.0000037029, 0.0],
    [0.000007221456, 0.0000026078, 0.0],
    [0.000005085868, 0.0000018366, 0.0],
    [0.000003581652, 0.0000012934, 0.0],
    [0.000002522525, 0.00000091093, 0.0],
    [0.000001776509, 0.00000064153, 0.0],
    [0.000001251141, 0.00000045181, 0.0],
];
/// CIE standard illuminant D65 at the same wavelengths (CIE 015:2004.0, Table T.1).
pub const D65_5NM: [f32; 95] = [
    46.6383, 49.3637, 52.0891, 51.0323, 49.9755, 52.3118, 54.6482, 68.7015, 82.7549, 87.1204,
    91.486, 92.4589, 93.4318, 90.057, 86.6823, 95.7736, 104.865, 110.936, 117.008, 117.41, 117.812,
    116.336, 114.861, 115.392, 115.923, 112.367, 108.811, 109.082, 109.354, 108.578, 107.802,
    106.296, 104.79, 106.239, 107.689, 106.047, 104.405, 104.225, 104.046, 102.023, 100.0, 98.1671,
    96.3342, 96.0611, 95.788, 92.2368, 88.6856, 89.3459, 90.0062, 89.8026, 89.5991, 88.6489,
    87.6987, 85.4936, 83.2886, 83.4939, 83.6992, 81.863, 80.0268, 80.1207, 80.2146, 81.2462,
    82.2778, 80.281, 78.2842, 74.0027, 69.7213, 70.6652, 71.6091, 72.979, 74.349, 67.9765, 61.604,
    65.7448, 69.8856, 72.4863, 75.087, 69.3398, 63.5927, 55.0054, 46.4182, 56.6118, 66.8054,
    65.0941, 63.3828, 63.8434, 64.304, 61.8779, 59.4519, 55.7054, 51.959, 54.6998, 57.4406,
    58.8765, 60.3125,
];

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: [f64; 3], b: [f64; 3], tol: f64) {
        for c in 0..3 {
            assert!(
                (a[c] - b[c]).abs() <= tol * b[c].abs().max(1e-3),
                "{a:?} vs {b:?}"
            );
        }
    }

    /// Values Mitsuba 3.9.1 printed for `mi.spectrum_list_to_srgb` and `mi.xyz_to_srgb`
    /// (scalar_rgb; benches/peers/mitsuba_facts.py).
    #[test]
    fn matches_mitsubas_reduction() {
        close(
            spectrum_to_srgb(
                &[400.0, 500.0, 600.0, 700.0],
                &[0.78; 4],
                ColorUse::Reflectance,
            ),
            [0.776368, 0.779809, 0.776029],
            2e-5,
        );
        close(
            spectrum_to_srgb(
                &[400.0, 500.0, 600.0, 700.0],
                &[0.0, 16.0, 31.2, 36.8],
                ColorUse::Emission,
            ),
            [41.4216, 21.7093, 5.5423],
            2e-5,
        );
        close(xyz_to_srgb([1.0; 3]), [1.20479, 0.948291, 0.908916], 1e-5);
    }

    #[test]
    fn a_flat_spectrum_over_the_tables_is_grey() {
        let rgb = spectrum_to_srgb(&[CIE_MIN, CIE_MAX], &[0.5, 0.5], ColorUse::Reflectance);
        // The D65 white point of sRGB: grey within the matrix's 6-digit rounding.
        close(rgb, [0.5; 3], 2e-3);
    }

    #[test]
    fn named_conductors_are_mitsubas() {
        let (eta, k) = named_conductor("Au").unwrap();
        assert_eq!(eta, [0.14303598, 0.37530708, 1.4420453]);
        assert_eq!(k, [3.982997, 2.3855565, 1.6033592]);
        assert_eq!(named_conductor("none"), Some(([0.0; 3], [1.0; 3])));
        assert!(named_conductor("Unobtainium").is_none());
    }
}
