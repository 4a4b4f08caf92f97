#!/usr/bin/env python3
"""Record what Mitsuba 3.9.1 itself does with scene parameters, for luch's loader and kernel tests.

Writes tests/data/mitsuba/facts.json (and tests/data/mitsuba/cie1931_d65_1000.csv) from Mitsuba's
Python API in the `scalar_rgb` variant (`mi.load_dict`, `mi.load_file`, `mi.traverse`, the
plugins' own `str()`, `BSDF.eval`/`pdf`/`sample`). Nothing in the JSON is typed in by hand
except the inputs: every value is what Mitsuba returned. Sections:

- `conventions`: the local shading frame and the meaning of wi/wo/eval/pdf/sample (checked
  below on the diffuse BSDF: eval = rho/pi * cos(theta_o), pdf = cos(theta_o)/pi);
- `conductors`: for every conductor `material` name (the docs' table, the data files Mitsuba
  ships and "none"), the RGB eta and k a `conductor` gets in RGB mode;
- `ior_table`: every named IOR Mitsuba's dielectrics accept (its `ior.h` table), as the float
  it uses (measured as the `eta` of a dielectric with ext_ior "vacuum");
- `spectra`: the RGB of each `<spectrum>` of ../shared/data/scenes/cbox/cbox-mitsuba3.xml and of
  tests/data/mitsuba/spectrum.xml as loaded, against Mitsuba's `spectrum_list_to_srgb` with each
  (bounded, d65) choice and against this script's own re-computation from the CSV table, so
  the rule (reflectances: D65 factor and clamped to [0,1]; emitters: no D65 factor, only
  clamped at 0) and the table are both confirmed by values;
- `defaults`: for each plugin of issue 13, Mitsuba's description (`str()`) and parameters
  (`mi.traverse`) with nothing set, and for each documented default a probe: the plugin
  loaded with the parameter set to the stated default must describe itself exactly as without
  it ("confirmed"), while a different value must change the description (else the probe is
  "not observable" and says so);
- `scene_parameters`: `mi.traverse` of every tests/data/mitsuba/*.xml scene as loaded (what the
  loader must reproduce: eta = int_ior/ext_ior, alpha, RGB values, transforms);
- `bsdf_points`: eval/pdf at fixed (wi, wo) pairs and `sample` at fixed random numbers for
  the BSDFs of the scenes and a few more (GGX/Beckmann, anisotropic, conductor Fresnel,
  rough dielectric reflection and transmission);
- `albedo`: the directional albedo of each of those BSDFs at a few incident angles, from
  2^22 of Mitsuba's own samples (in llvm_ad_rgb, to vectorise), with standard errors.

Run: `python3 benches/peers/mitsuba_facts.py` (installs Mitsuba first through
install-mitsuba.sh and re-runs itself in its venv).
"""

import datetime
import glob
import json
import math
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DATA = os.path.join(REPO, "tests", "data", "mitsuba")
VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"


def shared_dir():
    """../shared beside the repository (a checkout) or /work/shared (the worktrees' layout)."""
    for d in (os.path.join(REPO, "..", "shared"), os.path.join(REPO, "..", "..", "shared"),
              "/work/shared"):
        if os.path.isdir(os.path.join(d, "data", "scenes", "cbox")):
            return os.path.abspath(d)
    return None


def ensure_env():
    if (os.path.realpath(sys.prefix) == os.path.realpath(VENV)
            and os.environ.get("DRJIT_LIBLLVM_PATH") == LLVM_PATH):
        return
    subprocess.check_call(["bash", os.path.join(HERE, "install-mitsuba.sh")],
                          stdout=subprocess.DEVNULL)
    py = os.path.join(VENV, "bin", "python")
    os.environ["DRJIT_LIBLLVM_PATH"] = LLVM_PATH  # the albedos use llvm_ad_rgb
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


ensure_env()
sys.path[:] = [d for d in sys.path if os.path.abspath(d or ".") != HERE]
import drjit as dr  # noqa: E402
import mitsuba as mi  # noqa: E402

mi.set_variant("scalar_rgb")
mi.set_log_level(mi.LogLevel.Error)  # spectrum_list_to_srgb warns on every clamp


def js(v):
    """A Mitsuba/drjit value as plain JSON (floats as Python floats: float32 widened exactly)."""
    if isinstance(v, (bool, int, str)) or v is None:
        return v
    if isinstance(v, float):
        return v
    if isinstance(v, mi.ScalarTransform4f) or type(v).__name__.startswith("Transform") or \
            type(v).__name__.startswith("AffineTransform"):
        m = v.matrix
        return [[float(m[i][j]) for j in range(4)] for i in range(4)]
    try:
        n = len(v)
    except TypeError:
        try:
            return float(v)
        except (TypeError, ValueError):
            return str(v)
    return [js(v[i]) for i in range(n)]


def params(obj):
    p = mi.traverse(obj)
    out = {}
    for k in p.keys():
        try:
            out[k] = js(p[k])
        except Exception as e:  # some parameters (mesh buffers) are large: keep a summary
            out[k] = f"<{type(p[k]).__name__}: {e}>"
    return out


def compact_params(obj):
    """traverse() without large mesh buffers (vertex/face arrays): their length instead."""
    out = {}
    p = mi.traverse(obj)
    for k in p.keys():
        v = p[k]
        if any(s in k for s in ("vertex_", "faces")):
            out[k] = f"<{len(v)} values>"
        else:
            out[k] = js(v)
    return out


# ----------------------------------------------------------------------------------------------
# Conductors and IORs

DOCS_CONDUCTORS = [
    "a-C", "Ag", "Al", "AlAs", "AlAs_palik", "AlSb", "AlSb_palik", "Au", "Be", "Be_palik", "Cr",
    "CsI", "CsI_palik", "Cu", "Cu_palik", "Cu2O", "Cu2O_palik", "CuO", "CuO_palik", "d-C",
    "d-C_palik", "Hg", "Hg_palik", "HgTe", "HgTe_palik", "Ir", "Ir_palik", "K", "K_palik", "Li",
    "Li_palik", "MgO", "MgO_palik", "Mo", "Mo_palik", "Na_palik", "Nb", "Nb_palik", "Ni_palik",
    "Rh", "Rh_palik", "Se", "Se_palik", "SiC", "SiC_palik", "SnTe", "SnTe_palik", "Ta",
    "Ta_palik", "Te", "Te_palik", "ThF4", "ThF4_palik", "TiC", "TiC_palik", "TiN", "TiN_palik",
    "TiO2", "TiO2_palik", "VC", "VC_palik", "V_palik", "VN", "VN_palik", "W", "none",
]

# Mitsuba 3's ior.h table (names are matched case-insensitively).
IOR_NAMES = [
    "vacuum", "helium", "hydrogen", "air", "carbon dioxide", "water", "acetone", "ethanol",
    "carbon tetrachloride", "glycerol", "benzene", "silicone oil", "bromine", "water ice",
    "fused quartz", "pyrex", "acrylic glass", "polypropylene", "bk7", "sodium chloride", "amber",
    "pet", "diamond",
]


def conductors():
    ior_dir = os.path.join(os.path.dirname(mi.__file__), "data", "ior")
    shipped = sorted({f.split(".")[0] for f in os.listdir(ior_dir) if f.endswith(".spd")})
    names = sorted(set(DOCS_CONDUCTORS) | set(shipped) | {"none"}, key=str.lower)
    out = {}
    for n in names:
        rec = {"in_docs_table": n in DOCS_CONDUCTORS,
               "data_files": n in shipped}
        try:
            b = mi.load_dict({"type": "conductor", "material": n})
            p = mi.traverse(b)
            rec["eta"] = js(p["eta.value"])
            rec["k"] = js(p["k.value"])
            # roughconductor resolves the name the same way
            r = mi.traverse(mi.load_dict({"type": "roughconductor", "material": n}))
            rec["roughconductor_same"] = js(r["eta.value"]) == rec["eta"] and \
                js(r["k.value"]) == rec["k"]
        except Exception as e:
            rec["error"] = str(e).splitlines()[-1]
        out[n] = rec
    return {
        "how": "mi.traverse(load_dict({'type': 'conductor', 'material': NAME})): eta.value, "
               "k.value. In RGB mode Mitsuba reduces the material's eta and k spectra "
               "(data/ior/NAME.eta.spd, .k.spd) with spectrum_list_to_srgb(bounded=false, "
               "d65=false) to srgb textures with unbounded=true (ior.h complex_ior_from_file). "
               "'none' is eta 0, k 1 (a uniform texture each): Fresnel = 1, a perfect mirror. "
               "The default material of conductor and roughconductor is 'none'.",
        "materials": out,
    }


def ior_table():
    out = {}
    for n in IOR_NAMES:
        b = mi.load_dict({"type": "dielectric", "int_ior": n, "ext_ior": "vacuum"})
        out[n] = js(mi.traverse(b)["eta"])
    upper = js(mi.traverse(mi.load_dict({"type": "dielectric", "int_ior": "BK7",
                                         "ext_ior": "vacuum"}))["eta"])
    return {
        "how": "eta of load_dict({'type': 'dielectric', 'int_ior': NAME, 'ext_ior': 'vacuum'}) "
               "(vacuum = 1.0 exactly), i.e. the float32 value of the name",
        "case_insensitive": upper == out["bk7"],
        "defaults": {"dielectric, roughdielectric, thindielectric": {"int_ior": "bk7",
                                                                      "ext_ior": "air"},
                     "plastic, roughplastic": {"int_ior": "polypropylene", "ext_ior": "air"}},
        "values": out,
    }


# ----------------------------------------------------------------------------------------------
# Spectra

CIE_STEPS = 1000


def cie_table():
    """Mitsuba's CIE 1931 x,y,z and normalised D65 at the 1000 wavelengths that
    spectrum_list_to_srgb samples (w_i = 360 + i*(830-360)/999)."""
    rows = []
    lo, hi = float(mi.MI_CIE_MIN), float(mi.MI_CIE_MAX)
    for i in range(CIE_STEPS):
        w = lo + (i / (CIE_STEPS - 1)) * (hi - lo)
        x = mi.cie1931_xyz(w)
        rows.append((w, float(x[0]), float(x[1]), float(x[2]), float(mi.cie_d65(w))))
    return rows


def xyz_to_srgb_matrix():
    cols = [js(mi.xyz_to_srgb(mi.Color3f(*e))) for e in ((1, 0, 0), (0, 1, 0), (0, 0, 1))]
    return [[cols[j][i] for j in range(3)] for i in range(3)]


def own_spectrum_to_rgb(table, matrix, wl, vals, bounded, d65):
    """Re-computation of the rule (from the table): linear interpolation of the pairs at each
    table wavelength inside [first, last] pair, zero outside; sum of cie*value*(d65), times
    (830-360)/1000 * MI_CIE_Y_NORMALIZATION (with or without the D65 factor); XYZ -> linear
    sRGB; clamp to [0,1] (bounded) or at 0."""
    xyz = [0.0, 0.0, 0.0]
    for (w, x, y, z, d) in table:
        if w < wl[0] or w > wl[-1]:
            continue
        i = max(j for j in range(len(wl) - 1) if wl[j] <= w) if w < wl[-1] else len(wl) - 2
        t = (w - wl[i]) / (wl[i + 1] - wl[i])
        v = vals[i] * (1 - t) + vals[i + 1] * t
        f = v * (d if d65 else 1.0)
        xyz[0] += x * f
        xyz[1] += y * f
        xyz[2] += z * f
    s = (float(mi.MI_CIE_MAX) - float(mi.MI_CIE_MIN)) / CIE_STEPS * float(mi.MI_CIE_Y_NORMALIZATION)
    xyz = [c * s for c in xyz]
    rgb = [sum(matrix[r][c] * xyz[c] for c in range(3)) for r in range(3)]
    return [min(max(c, 0.0), 1.0) if bounded else max(c, 0.0) for c in rgb]


def parse_spectrum(text):
    wl, vals = [], []
    for tok in text.replace(",", " ").split():
        a, b = tok.split(":")
        wl.append(float(a))
        vals.append(float(b))
    return wl, vals


def spectra(table, matrix):
    import xml.etree.ElementTree as ET
    out = {"how": "Each <spectrum> of wavelength:value pairs as the loaded scene holds it "
                  "(mi.traverse of the owning <bsdf>, or <emitter> on a rectangle, parsed alone with mi.load_string in the file's version), and mi.spectrum_list_to_srgb(wavelengths, values, bounded, d65) "
                  "for each choice: the choice equal to the loaded value is the rule. "
                  "'own' is this script's re-computation from cie1931_d65_1000.csv and "
                  "xyz_to_srgb (below); max_abs_diff_own says it reproduces Mitsuba.",
           "xyz_to_srgb": matrix,
           "cie_constants": {"MI_CIE_MIN": float(mi.MI_CIE_MIN), "MI_CIE_MAX": float(mi.MI_CIE_MAX),
                             "MI_CIE_Y_NORMALIZATION": float(mi.MI_CIE_Y_NORMALIZATION),
                             "MI_CIE_D65_NORMALIZATION": float(mi.MI_CIE_D65_NORMALIZATION),
                             "steps": CIE_STEPS},
           "table_file": "cie1931_d65_1000.csv (wavelength nm, x, y, z, d65: mi.cie1931_xyz and "
                         "mi.cie_d65 at the 1000 wavelengths spectrum_list_to_srgb sums over)",
           "files": {}}
    files = []
    sh = shared_dir()
    if sh:
        files.append(("cbox-mitsuba3.xml", os.path.join(sh, "data", "scenes", "cbox",
                                                       "cbox-mitsuba3.xml")))
    files.append(("spectrum.xml", os.path.join(DATA, "spectrum.xml")))
    worst_own = 0.0
    for label, path in files:
        root = ET.parse(path).getroot()
        version = root.get("version", "3.0.0")
        entries = []
        parent = {c: pnode for pnode in root.iter() for c in pnode}
        for node in root.iter("spectrum"):
            owner = parent[node]
            text = node.get("value")
            wl, vals = parse_spectrum(text) if ":" in text else (None, [float(text)])
            emitter = owner.tag == "emitter"
            name = node.get("name")
            # Load the owning element alone through Mitsuba's XML parser (same file version):
            # a bsdf as itself, an emitter on a rectangle.
            elem = ET.fromstring(ET.tostring(owner))
            elem.attrib.pop("id", None)
            if emitter:
                xml = f'<shape type="rectangle" version="{version}">' + \
                    ET.tostring(elem, encoding="unicode") + "</shape>"
                key = "emitter." + name + ".value"
            else:
                elem.set("version", version)
                xml = ET.tostring(elem, encoding="unicode")
                key = name + ".value"
            loaded = js(mi.traverse(mi.load_string(xml))[key])
            rec = {"owner": owner.tag + (f" id={owner.get('id')}" if owner.get("id") else ""),
                   "parameter": name, "value": text if len(text) < 120 else text[:117] + "...",
                   "emitter": emitter}
            rec["loaded"] = loaded
            if wl is not None:
                combos = {}
                for bounded in (True, False):
                    for d65 in (True, False):
                        c = js(mi.spectrum_list_to_srgb(wl, vals, bounded, d65))
                        combos[f"bounded={bounded},d65={d65}"] = c
                rec["spectrum_list_to_srgb"] = combos
                if loaded is not None and isinstance(loaded, list):
                    match = [k for k, c in combos.items()
                             if max(abs(a - b) for a, b in zip(c, loaded)) <= 1e-6 * max(1.0, max(loaded))]
                    rec["matches"] = match
                    b, d = (False, False) if emitter else (True, True)
                    own = own_spectrum_to_rgb(table, matrix, wl, vals, b, d)
                    rec["own_rgb"] = own
                    diff = max(abs(a - c) for a, c in zip(own, loaded))
                    rec["max_abs_diff_own"] = diff
                    worst_own = max(worst_own, diff / max(1.0, max(loaded)))
            entries.append(rec)
        out["files"][label] = entries
    out["worst_relative_diff_own"] = worst_own
    # Uniform spectra: a bare value on an emitter becomes value * xyz_to_srgb(1,1,1) (the sRGB
    # of the equal-energy white, not grey); on a reflectance it stays the value.
    e = mi.load_dict({"type": "rectangle", "emitter": {"type": "area", "radiance":
                                                      {"type": "spectrum", "value": 10.0}}})
    d = mi.load_dict({"type": "diffuse", "reflectance": {"type": "spectrum", "value": 0.5}})
    # Out-of-gamut spectra: which clamp applies (a narrow green band is outside sRGB, the red
    # plateau of 3 is above 1).
    spike = "400:0, 500:0, 520:1, 540:0, 600:3, 700:3"
    wl, vals = parse_spectrum(spike)
    oog = {"spectrum": spike}
    for label, xml, key in (
            ("reflectance", f'<bsdf type="diffuse" version="3.0.0"><spectrum name="reflectance" '
                            f'value="{spike}"/></bsdf>', "reflectance.value"),
            ("emitter_radiance", f'<shape type="rectangle" version="3.0.0"><emitter type="area">'
                                 f'<spectrum name="radiance" value="{spike}"/></emitter></shape>',
             "emitter.radiance.value")):
        loaded = js(mi.traverse(mi.load_string(xml))[key])
        combos = {f"bounded={b},d65={d}": js(mi.spectrum_list_to_srgb(wl, vals, b, d))
                  for b in (True, False) for d in (True, False)}
        oog[label] = {"loaded": loaded, "matches": [k for k, c in combos.items() if max(
            abs(a - b) for a, b in zip(c, loaded)) <= 1e-6 * max(1.0, max(loaded))],
            "spectrum_list_to_srgb": combos}
    out["out_of_gamut"] = oog
    out["uniform"] = {
        "emitter_radiance_spectrum_10": js(mi.traverse(e)["emitter.radiance.value"]),
        "ten_times_xyz_to_srgb_111": [10.0 * c for c in js(mi.xyz_to_srgb(mi.Color3f(1, 1, 1)))],
        "reflectance_spectrum_0.5": js(mi.traverse(d)["reflectance.value"]),
        "emitter_rgb_10": js(mi.traverse(mi.load_dict({"type": "rectangle", "emitter": {
            "type": "area", "radiance": {"type": "rgb", "value": [10.0, 10.0, 10.0]}}}))[
            "emitter.radiance.value"]),
        "note": "In RGB variants a uniform <spectrum value=\"v\"/> on an emitter is "
                "v * xyz_to_srgb(1,1,1) (Mitsuba: 'so that RGB variants match spectral "
                "ones'); on a BSDF parameter it is the plain value v; <rgb> is taken as given.",
    }
    return out


# ----------------------------------------------------------------------------------------------
# Plugin defaults

def describe(d):
    o = mi.load_dict(d)
    return o, str(o), params(o)


def radius_of(o):
    try:
        return float(o.radius())
    except Exception:
        return None


# plugin name -> (base dict, [(parameter, stated default, a different value)], docs note)
DEFAULT_PROBES = {
    "diffuse": ({"type": "diffuse"}, [("reflectance", 0.5, 0.3)], ""),
    "conductor": ({"type": "conductor"}, [("material", "none", "Au"),
                                          ("specular_reflectance", 1.0, 0.5)], ""),
    "roughconductor": ({"type": "roughconductor"}, [
        ("material", "none", "Au"), ("distribution", "beckmann", "ggx"), ("alpha", 0.1, 0.3),
        ("sample_visible", True, False), ("specular_reflectance", 1.0, 0.5)],
        "alpha sets alpha_u = alpha_v; alpha_u/alpha_v give anisotropy"),
    "plastic": ({"type": "plastic"}, [
        ("diffuse_reflectance", 0.5, 0.3), ("specular_reflectance", 1.0, 0.5),
        ("int_ior", "polypropylene", 1.5), ("ext_ior", "air", 1.0), ("nonlinear", False, True)],
        ""),
    "roughplastic": ({"type": "roughplastic"}, [
        ("distribution", "beckmann", "ggx"), ("alpha", 0.1, 0.3), ("sample_visible", True, False),
        ("diffuse_reflectance", 0.5, 0.3), ("specular_reflectance", 1.0, 0.5),
        ("int_ior", "polypropylene", 1.5), ("ext_ior", "air", 1.0), ("nonlinear", False, True)],
        "isotropic only (alpha_u/alpha_v are refused)"),
    "dielectric": ({"type": "dielectric"}, [
        ("int_ior", "bk7", 1.5), ("ext_ior", "air", 1.0), ("specular_reflectance", 1.0, 0.5),
        ("specular_transmittance", 1.0, 0.5)], ""),
    "roughdielectric": ({"type": "roughdielectric"}, [
        ("distribution", "beckmann", "ggx"), ("alpha", 0.1, 0.3), ("sample_visible", True, False),
        ("int_ior", "bk7", 1.5), ("ext_ior", "air", 1.0), ("specular_reflectance", 1.0, 0.5),
        ("specular_transmittance", 1.0, 0.5)], ""),
    "thindielectric": ({"type": "thindielectric"}, [
        ("int_ior", "bk7", 1.5), ("ext_ior", "air", 1.0), ("specular_reflectance", 1.0, 0.5),
        ("specular_transmittance", 1.0, 0.5)], ""),
    "twosided": ({"type": "twosided", "a": {"type": "diffuse"}}, [],
                 "one nested BSDF: used on both sides; two: front (first) and back (second)"),
    "blendbsdf": ({"type": "blendbsdf", "weight": 0.3, "a": {"type": "diffuse"},
                   "b": {"type": "conductor"}}, [],
                  "weight has no default (loading without it fails); result = (1-weight) * "
                  "first + weight * second"),
    "area": ({"type": "rectangle", "emitter": {"type": "area"}}, [
        ("emitter.radiance", 1.0, 2.0)], "probed on a rectangle; the shape's BSDF defaults to "
                                         "black diffuse when it carries an emitter"),
    "point": ({"type": "point"}, [("intensity", 1.0, 2.0), ("position", [0.0, 0.0, 0.0],
                                                            [1.0, 0.0, 0.0])], ""),
    "spot": ({"type": "spot"}, [("intensity", 1.0, 2.0), ("cutoff_angle", 20.0, 30.0),
                                ("beam_width", 15.0, 10.0)],
             "beam_width defaults to 3/4 of cutoff_angle"),
    "directional": ({"type": "directional"}, [("irradiance", 1.0, 2.0)],
                    "direction (0,0,1) unless 'direction' or to_world is given"),
    "constant": ({"type": "constant"}, [("radiance", 1.0, 2.0)], ""),
    "perspective": ({"type": "perspective", "fov": 40.0}, [
        ("fov_axis", "x", "y"), ("near_clip", 0.01, 0.1), ("far_clip", 10000.0, 100.0)],
        "without fov, focal_length '50mm' (35 mm film) gives the fov"),
    "thinlens": ({"type": "thinlens", "fov": 40.0, "aperture_radius": 0.1}, [
        ("fov_axis", "x", "y"), ("near_clip", 0.01, 0.1), ("far_clip", 10000.0, 100.0)],
        "aperture_radius has no default (required)"),
    "hdrfilm": ({"type": "hdrfilm"}, [
        ("width", 768, 64), ("height", 576, 48), ("pixel_format", "rgb", "rgba"),
        ("component_format", "float16", "float32"), ("sample_border", False, True)],
        "rfilter defaults to gaussian (stddev 0.5, radius 4*stddev = 2)"),
    "box": ({"type": "box"}, [], "radius 0.5 (one pixel), see 'radius'"),
    "tent": ({"type": "tent"}, [("radius", 1.0, 2.0)], ""),
    "gaussian": ({"type": "gaussian"}, [("stddev", 0.5, 0.25)], "radius = 4 * stddev"),
    "path": ({"type": "path"}, [("max_depth", -1, 6), ("rr_depth", 5, 3),
                                ("hide_emitters", False, True)],
             "max_depth -1 = unlimited (shown as 2^32-1); 1 = emitters seen directly only, "
             "2 = direct illumination; a path ends at depth max_depth"),
    "direct": ({"type": "direct"}, [("emitter_samples", 1, 2), ("bsdf_samples", 1, 2),
                                    ("hide_emitters", False, True)],
               "shading_samples sets both"),
    "independent": ({"type": "independent"}, [("sample_count", 4, 16), ("seed", 0, 7)], ""),
    "sphere": ({"type": "sphere"}, [("center", [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
                                    ("radius", 1.0, 2.0), ("flip_normals", False, True)],
               "center/radius become to_world (scale radius, translate center)"),
    "rectangle": ({"type": "rectangle"}, [("flip_normals", False, True)], "[-1,1]^2 in z=0"),
    "disk": ({"type": "disk"}, [("flip_normals", False, True)], "unit disk in z=0"),
    "cylinder": ({"type": "cylinder"}, [("radius", 1.0, 2.0), ("p0", [0.0, 0.0, 0.0],
                                                                  [0.0, 0.0, -1.0]),
                                        ("p1", [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]),
                                        ("flip_normals", False, True)],
                 "open tube (no caps) from p0 to p1"),
    "cube": ({"type": "cube"}, [("flip_normals", False, True)], "[-1,1]^3, 12 triangles"),
}


def set_path(d, key, value):
    d = json.loads(json.dumps(d))
    parts = key.split(".")
    cur = d
    for p in parts[:-1]:
        cur = cur[p]
    cur[parts[-1]] = value
    return d


def _flat(v):
    """A traverse value as a list of floats (scalars broadcast to RGB), or None."""
    if isinstance(v, bool):
        return [float(v)] * 3
    if isinstance(v, (int, float)):
        return [float(v)] * 3
    if isinstance(v, list) and all(isinstance(x, (int, float)) for x in v):
        return [float(x) for x in v] if len(v) != 1 else [float(v[0])] * 3
    if isinstance(v, list):
        return [x for row in v for x in (_flat(row) or [])]
    return None


def _same_values(a, b, default):
    """Traverse dicts a (nothing set) and b (the default set) hold the same values; a key only
    in b (Mitsuba traverses a parameter once it is given) must hold the default."""
    if set(a) - set(b):
        return False
    for k in b:
        va = _flat(a[k]) if k in a else _flat(default)
        vb = _flat(b[k])
        if va is None or vb is None:
            if (a.get(k) if k in a else default) != b[k]:
                return False
        elif len(va) != len(vb) or any(abs(x - y) > 1e-7 * max(1.0, abs(x)) for x, y in zip(va, vb)):
            return False
    return True


def probe_status(text, prm, t_def, p_def, t_oth, p_oth, default):
    """'confirmed': with the default set the plugin has the same values and describes itself
    the same (or only adds the line of the now-given parameter); 'confirmed by value': same
    values, another texture type in str() (e.g. an emitter's float becomes an sRGB colour);
    a probe whose other value changes nothing is 'not observable'."""
    if not (t_oth != text or p_oth != prm):
        return "not observable through str()/traverse (docs value)"
    if not _same_values(prm, p_def, default):
        return "WRONG: setting the stated default changes the plugin's values"
    base_lines = set(text.splitlines())
    if t_def == text or base_lines <= set(t_def.splitlines()):
        return "confirmed"
    return "confirmed by value (str() shows another texture type)"


def defaults():
    out = {}
    for name, (base, probes, note) in DEFAULT_PROBES.items():
        o, text, prm = describe(base)
        rec = {"loaded_with": base, "str": text.splitlines(), "traverse": prm}
        r = radius_of(o)
        if r is not None:
            rec["radius"] = r
        if note:
            rec["note"] = note
        checks = {}
        for key, default, other in probes:
            try:
                _, t_def, p_def = describe(set_path(base, key, default))
                _, t_oth, p_oth = describe(set_path(base, key, other))
            except Exception as e:
                checks[key] = {"default": default, "status": "error: " + str(e).splitlines()[-1]}
                continue
            status = probe_status(text, prm, t_def, p_def, t_oth, p_oth, default)
            checks[key] = {"default": default, "status": status}
        rec["defaults"] = checks
        out[name] = rec
    # A few conventions that need more than one probe.
    out["_derived"] = derived_conventions()
    return out


def derived_conventions():
    res = {}
    # fov_axis: the x_fov Mitsuba derives from fov 40 on a 64x48 film for each axis choice.
    xf = {}
    for axis in ("x", "y", "diagonal", "smaller", "larger"):
        s = mi.load_dict({"type": "perspective", "fov": 40.0, "fov_axis": axis,
                          "film": {"type": "hdrfilm", "width": 64, "height": 48}})
        xf[axis] = js(mi.traverse(s)["x_fov"])
    res["x_fov_for_fov40_on_64x48"] = xf
    s = mi.load_dict({"type": "perspective",
                      "film": {"type": "hdrfilm", "width": 64, "height": 48}})
    res["x_fov_default_focal_length_50mm_on_64x48"] = js(mi.traverse(s)["x_fov"])
    # Filters' radii.
    res["filter_radius"] = {f: float(mi.load_dict({"type": f}).radius())
                            for f in ("box", "tent", "gaussian")}
    # Default BSDF of a shape.
    res["shape_default_bsdf_reflectance"] = js(mi.traverse(mi.load_dict({"type": "sphere"}))[
        "bsdf.reflectance.value"])
    res["emitter_shape_default_bsdf_reflectance"] = js(mi.traverse(mi.load_dict(
        {"type": "sphere", "emitter": {"type": "area"}}))["bsdf.reflectance.value"])
    # Shapes' local geometry.
    res["rectangle"] = str(mi.load_dict({"type": "rectangle"})).splitlines()
    res["disk"] = str(mi.load_dict({"type": "disk"})).splitlines()
    res["cylinder"] = str(mi.load_dict({"type": "cylinder"})).splitlines()
    res["cube_bbox"] = [js(mi.load_dict({"type": "cube"}).bbox().min),
                        js(mi.load_dict({"type": "cube"}).bbox().max)]
    res["thindielectric"] = thindielectric_probe()
    res["shape_hits"] = shape_hits()
    res["vndf_edge_case"] = vndf_edge_case()
    res["ldrfilm"] = "not a Mitsuba 3 plugin: load_dict({'type': 'ldrfilm'}) fails: " + \
        _error_of({"type": "ldrfilm"})
    res["blendbsdf_without_weight"] = _error_of({"type": "blendbsdf", "a": {"type": "diffuse"},
                                                 "b": {"type": "diffuse"}})
    res["thinlens_without_aperture_radius"] = _error_of({"type": "thinlens"})
    res["roughplastic_anisotropic"] = _error_of({"type": "roughplastic", "alpha_u": 0.1,
                                                 "alpha_v": 0.2})
    res["rgb_reflectance_above_1"] = _error_of({"type": "diffuse", "reflectance":
                                                {"type": "rgb", "value": [1.5, 0.5, 0.5]}})
    return res


def vndf_edge_case():
    """Mitsuba 3.9.1's visible-normal sampling at exactly normal incidence, wi = (0, 0, 1),
    with sample2.y == 0 (a value a float32 uniform generator can return) gives wo and pdf NaN
    (the albedo probe met one such sample in blendbsdf's GGX lobe). A kernel should not copy
    that: its result there is a test case, not a reference."""
    out = {"note": " ".join(vndf_edge_case.__doc__.split()), "cases": []}
    for dist in ("ggx", "beckmann"):
        b = mi.load_dict({"type": "roughconductor", "distribution": dist, "alpha": 0.2})
        for wi in ((0.0, 0.0, 1.0), (0.01, 0.0, math.sqrt(1 - 1e-4))):
            for s2 in ((0.5, 0.0), (0.5, 1e-7)):
                bs, w = b.sample(mi.BSDFContext(), interaction(wi), 0.5, mi.Point2f(*s2))
                out["cases"].append({"distribution": dist, "wi": list(wi), "sample2": list(s2),
                                     "wo": [str(x) for x in js(bs.wo)], "pdf": str(float(bs.pdf)),
                                     "weight": [str(x) for x in js(w)]})
    return out


def shape_hits():
    """Where rays hit each analytic shape (default placement) and the local frame Mitsuba
    builds there: geometric normal n, shading frame s/n, uv, dp/du, dp/dv; with flip_normals
    too. The shading tangent s (= normalised dp/du) is the x axis of the BSDF frame, so it
    orients anisotropic roughness (alpha_u along s). The area emitter's side: eval of an
    `area` emitter on a rectangle seen from +z and from -z."""
    rays = {
        "sphere": [((0, 0, 3), (0, 0, -1)), ((3, 0, 0), (-1, 0, 0)), ((0, 3, 0.5), (0, -1, 0)),
                   ((0.3, -3, 0.2), (0, 1, 0))],
        "rectangle": [((0.3, 0.2, 2), (0, 0, -1)), ((0.3, 0.2, -2), (0, 0, 1))],
        "disk": [((0.3, 0.2, 2), (0, 0, -1)), ((0.3, 0.2, -2), (0, 0, 1))],
        "cylinder": [((3, 0, 0.5), (-1, 0, 0)), ((0, 3, 0.25), (0, -1, 0)),
                     ((0, 0, 0.5), (1, 0, 0))],
        "cube": [((0.2, 0.3, 3), (0, 0, -1)), ((3, 0.2, 0.3), (-1, 0, 0))],
    }
    out = {}
    for shape, rs in rays.items():
        for flip in (False, True):
            sc = mi.load_dict({"type": "scene", "s": {"type": shape, "flip_normals": flip}})
            hits = []
            for o, d in rs:
                si = sc.ray_intersect(mi.Ray3f(mi.Point3f(*o), mi.Vector3f(*d)))
                if not si.is_valid():
                    hits.append({"o": list(o), "d": list(d), "hit": False})
                    continue
                hits.append({"o": list(o), "d": list(d), "t": float(si.t), "p": js(si.p),
                             "n": js(si.n), "sh_n": js(si.sh_frame.n), "sh_s": js(si.sh_frame.s),
                             "uv": js(si.uv), "dp_du": js(si.dp_du), "dp_dv": js(si.dp_dv),
                             "wi_local": js(si.wi)})
            out[f"{shape}{' flip_normals' if flip else ''}"] = hits
    sc = mi.load_dict({"type": "scene", "s": {"type": "rectangle", "emitter": {
        "type": "area", "radiance": {"type": "rgb", "value": [1.0, 2.0, 3.0]}}}})
    side = {}
    for label, z, dz in (("seen_from_+z", 2.0, -1.0), ("seen_from_-z", -2.0, 1.0)):
        si = sc.ray_intersect(mi.Ray3f(mi.Point3f(0.1, 0.2, z), mi.Vector3f(0, 0, dz)))
        side[label] = js(si.emitter(sc).eval(si))
    out["area_emitter_on_rectangle_radiance_rgb_1_2_3"] = side
    out["note"] = " ".join(shape_hits.__doc__.split())
    return out


def thindielectric_probe():
    """Mitsuba 3.9.1 flags thindielectric's straight-through transmission as a Null lobe. Two
    consequences measured on tests/data/mitsuba/thindielectric.xml: shadow rays are blocked by
    it like by any surface (scene.ray_test through the sphere), and each crossing is a path
    vertex that counts toward max_depth (the floor seen through the sphere appears only from
    max_depth 4: camera, front crossing, back crossing, floor + light sample)."""
    import numpy as np
    path = os.path.join(DATA, "thindielectric.xml")
    src = open(path).read()
    scene = mi.load_file(path, spp=1)
    blocked = bool(scene.ray_test(mi.Ray3f(mi.Point3f(0, 1, 3), mi.Vector3f(0, 0, -1))))
    depth = {}
    for d in (2, 3, 4, 5):
        sc = mi.load_string(src.replace('<integer name="max_depth" value="6"/>',
                                        f'<integer name="max_depth" value="{d}"/>'), spp=64)
        img = np.array(mi.render(sc, spp=64, seed=3))
        depth[str(d)] = float(img[18:26, 28:36, :3].mean())
    b = mi.load_dict({"type": "thindielectric", "int_ior": 1.5, "ext_ior": 1.0})
    return {"component_flags": [flags_names(int(b.flags(i))) for i in range(b.component_count())],
            "shadow_ray_through_sphere_blocked": blocked,
            "sphere_centre_block_mean_by_max_depth (rows 18-25, cols 28-35, 64 spp)": depth,
            "note": " ".join(thindielectric_probe.__doc__.split())}


def _error_of(d):
    try:
        mi.load_dict(d)
        return "loads without error"
    except Exception as e:
        return str(e).splitlines()[-1]


# ----------------------------------------------------------------------------------------------
# Scenes' parameters

def scene_parameters():
    out = {}
    for path in sorted(glob.glob(os.path.join(DATA, "*.xml"))):
        name = os.path.splitext(os.path.basename(path))[0]
        scene = mi.load_file(path, spp=16)
        out[name] = compact_params(scene)
        sensor = scene.sensors()[0]
        out[name]["_sensor_to_world"] = js(sensor.world_transform())
    return out


# ----------------------------------------------------------------------------------------------
# BSDF evaluations

def sph(theta_deg, phi_deg):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


def refract_dir(wi_theta, wi_phi, eta):
    """The refracted direction of wi (theta, phi in degrees, upper side) into a medium eta,
    as (theta, phi) on the lower side."""
    st = math.sin(math.radians(wi_theta)) / eta
    return 180.0 - math.degrees(math.asin(st)), wi_phi + 180.0


# (wi theta, wi phi) -> (wo theta, wo phi), degrees; theta > 90 is below the surface.
PAIRS = [
    ((30, 20), (30, 200)),    # exact mirror direction
    ((30, 20), (40, 190)),    # near mirror
    ((60, 110), (55, 300)),   # near mirror, oblique
    ((0, 0), (10, 45)),       # normal incidence
    ((45, 0), (20, 90)),      # off-specular
    ((80, 200), (75, 15)),    # grazing, near mirror
    ((30, 20), (60, 20)),     # back-scattering side
    ((70, 0), (70, 90)),      # anisotropy: same angles, perpendicular planes
    ((70, 90), (70, 0)),      # ... swapped (reciprocity of the reflection part)
    ((30, 20), refract_dir(30, 20, 1.5)),    # exact refraction into eta 1.5
    ((30, 20), (150, 190)),   # near refraction
    ((60, 110), refract_dir(60, 110, 1.5)),
    ((150, 20), (150, 200)),  # from inside: internal reflection side
    ((160, 20), (20, 200)),   # from inside: out through the surface
    ((30, 20), (120, 20)),    # transmission well away from refraction
]

# (wi theta, wi phi, sample1, sample2 x, sample2 y)
SAMPLES = [
    (0, 0, 0.5, 0.3, 0.7), (30, 20, 0.1, 0.25, 0.5), (30, 20, 0.9, 0.6, 0.1),
    (60, 110, 0.35, 0.8, 0.9), (80, 200, 0.7, 0.05, 0.45), (89, 0, 0.2, 0.5, 0.5),
    (150, 20, 0.3, 0.4, 0.6), (150, 20, 0.95, 0.4, 0.6),
]

RGB = lambda *c: {"type": "rgb", "value": list(c)}  # noqa: E731

BSDFS = {
    "diffuse": {"type": "diffuse", "reflectance": RGB(0.2, 0.5, 0.8)},
    "conductor_au": {"type": "conductor", "material": "Au"},
    "conductor_none": {"type": "conductor"},
    "conductor_rgb": {"type": "conductor", "eta": RGB(0.2, 0.9, 1.1), "k": RGB(3.9, 2.4, 2.2)},
    "roughconductor_ggx_cu": {"type": "roughconductor", "distribution": "ggx", "alpha": 0.3,
                              "material": "Cu"},
    "roughconductor_beckmann_al": {"type": "roughconductor", "distribution": "beckmann",
                                   "alpha": 0.2, "material": "Al"},
    "roughconductor_beckmann_aniso": {"type": "roughconductor", "distribution": "beckmann",
                                      "alpha_u": 0.05, "alpha_v": 0.4, "eta": RGB(0.2, 0.9, 1.1),
                                      "k": RGB(3.9, 2.4, 2.2)},
    "roughconductor_ggx_aniso": {"type": "roughconductor", "distribution": "ggx",
                                 "alpha_u": 0.05, "alpha_v": 0.4, "material": "Ag"},
    "roughconductor_ggx_cu_no_vndf": {"type": "roughconductor", "distribution": "ggx",
                                      "alpha": 0.3, "material": "Cu", "sample_visible": False},
    "plastic": {"type": "plastic", "diffuse_reflectance": RGB(0.3, 0.1, 0.05)},
    "plastic_nonlinear": {"type": "plastic", "diffuse_reflectance": RGB(0.3, 0.1, 0.05),
                          "nonlinear": True},
    "roughplastic_ggx_nonlinear": {"type": "roughplastic", "distribution": "ggx", "alpha": 0.2,
                                   "nonlinear": True, "diffuse_reflectance": RGB(0.1, 0.3, 0.5),
                                   "int_ior": 1.5, "ext_ior": 1.0},
    "roughplastic_beckmann_linear": {"type": "roughplastic", "distribution": "beckmann",
                                     "alpha": 0.4, "nonlinear": False,
                                     "diffuse_reflectance": RGB(0.5, 0.3, 0.1),
                                     "int_ior": "bk7", "ext_ior": 1.0},
    "dielectric": {"type": "dielectric", "int_ior": 1.5, "ext_ior": 1.0},
    "roughdielectric_ggx": {"type": "roughdielectric", "distribution": "ggx", "alpha": 0.2,
                            "int_ior": 1.5, "ext_ior": 1.0},
    "roughdielectric_beckmann": {"type": "roughdielectric", "distribution": "beckmann",
                                 "alpha": 0.3, "int_ior": 1.5, "ext_ior": 1.0},
    "thindielectric": {"type": "thindielectric", "int_ior": 1.5, "ext_ior": 1.0},
    "twosided_roughplastic": {"type": "twosided", "b": {
        "type": "roughplastic", "distribution": "ggx", "alpha": 0.3,
        "diffuse_reflectance": RGB(0.2, 0.4, 0.6), "int_ior": 1.5, "ext_ior": 1.0}},
    "blendbsdf": {"type": "blendbsdf", "weight": 0.3,
                  "a": {"type": "diffuse", "reflectance": RGB(0.2, 0.5, 0.8)},
                  "b": {"type": "roughconductor", "distribution": "ggx", "alpha": 0.2,
                        "material": "Au"}},
}


def interaction(wi):
    si = mi.SurfaceInteraction3f()
    si.p = mi.Point3f(0, 0, 0)
    si.n = mi.Normal3f(0, 0, 1)
    si.sh_frame = mi.Frame3f(mi.Vector3f(1, 0, 0), mi.Vector3f(0, 1, 0), mi.Vector3f(0, 0, 1))
    si.uv = mi.Point2f(0.5, 0.5)
    si.wi = mi.Vector3f(*wi)
    si.t = 1.0
    return si


def flags_names(f):
    names = []
    for n in ("DiffuseReflection", "DiffuseTransmission", "GlossyReflection",
              "GlossyTransmission", "DeltaReflection", "DeltaTransmission", "Null"):
        if f & int(getattr(mi.BSDFFlags, n)):
            names.append(n)
    return names


def bsdf_points():
    ctx = mi.BSDFContext()  # TransportMode.Radiance, all lobes
    out = {}
    for name, d in BSDFS.items():
        b = mi.load_dict(d)
        evals = []
        for (ti, pi), (to, po) in PAIRS:
            wi, wo = sph(ti, pi), sph(to, po)
            si = interaction(wi)
            f = js(b.eval(ctx, si, mi.Vector3f(*wo)))
            pdf = float(b.pdf(ctx, si, mi.Vector3f(*wo)))
            evals.append({"wi": wi, "wo": wo, "wi_theta_phi_deg": [ti, pi],
                          "wo_theta_phi_deg": [to, po], "eval": f, "pdf": pdf})
        samples = []
        for (ti, pi, s1, s2x, s2y) in SAMPLES:
            wi = sph(ti, pi)
            si = interaction(wi)
            bs, w = b.sample(ctx, si, s1, mi.Point2f(s2x, s2y))
            rec = {"wi": wi, "wi_theta_phi_deg": [ti, pi], "sample1": s1, "sample2": [s2x, s2y],
                   "wo": js(bs.wo), "pdf": float(bs.pdf), "eta": float(bs.eta),
                   "sampled_type": flags_names(int(bs.sampled_type)),
                   "sampled_component": int(bs.sampled_component), "weight": js(w)}
            if float(bs.pdf) > 0 and not (int(bs.sampled_type) & (
                    int(mi.BSDFFlags.DeltaReflection) | int(mi.BSDFFlags.DeltaTransmission) |
                    int(mi.BSDFFlags.Null))):
                # For smooth lobes: eval/pdf at the sampled wo (must give weight = eval/pdf).
                rec["eval_at_wo"] = js(b.eval(ctx, si, bs.wo))
                rec["pdf_at_wo"] = float(b.pdf(ctx, si, bs.wo))
            samples.append(rec)
        out[name] = {"bsdf": d, "str": str(b).splitlines(), "flags": flags_names(int(b.flags())),
                     "eval_pdf": evals, "sample": samples}
    return out


CONVENTIONS = {
    "variant": "scalar_rgb (float32), BSDFContext() = TransportMode.Radiance with every lobe",
    "frame": "All directions are unit vectors in the local shading frame: x = s (the shading "
             "tangent, dp/du direction for the analytic shapes; alpha_u acts along x), y = t, "
             "z = n (the shading normal, which for a one-sided BSDF is the front side). "
             "si.sh_frame = (x, y, z) here.",
    "wi": "si.wi: the direction toward where the path came from (the camera side), pointing "
          "away from the surface. wi.z <= 0 means the path arrives from the back side: "
          "one-sided BSDFs return 0 there, twosided flips both directions, dielectrics treat "
          "it as coming from inside (eta inverted).",
    "wo": "the other direction (toward the light in emitter sampling, the sampled continuation "
          "in sample()), pointing away from the surface; wo.z < 0 is transmission.",
    "eval": "f(wi, wo) * |cos(theta_o)|, i.e. the BSDF times the foreshortening of wo (Mitsuba's "
            "BSDF::eval doc: 'multiply by the cosine foreshortening term'); RGB. Dirac "
            "(smooth conductor/dielectric/thindielectric/plastic's coat) lobes give 0 in eval.",
    "pdf": "solid-angle density of sample() producing wo given wi (smooth lobes only; Dirac "
           "lobes are not included in pdf)",
    "sample": "sample(ctx, si, sample1, sample2) -> (BSDFSample3f, weight): weight = "
              "eval/pdf for smooth lobes, the lobe's value divided by its discrete probability "
              "for Dirac lobes; eta = the relative IOR crossed (1 for reflection). sample1 "
              "picks the lobe, sample2 the direction.",
    "radiance_transport": "In Radiance mode Mitsuba's dielectric transmission includes the "
                          "1/eta^2 radiance scaling (eta = relative IOR of the side wo lies on).",
    "angles": "wi_theta_phi_deg/wo_theta_phi_deg: the same directions as polar angles from +z "
              "and azimuth from +x toward +y, in degrees (theta > 90: below the surface)",
}


def check_conventions():
    """The diffuse BSDF pins the meaning of eval and pdf: rho/pi*cos and cos/pi."""
    b = mi.load_dict(BSDFS["diffuse"])
    si = interaction(sph(30, 20))
    wo = sph(45, 200)
    f = js(b.eval(mi.BSDFContext(), si, mi.Vector3f(*wo)))
    pdf = float(b.pdf(mi.BSDFContext(), si, mi.Vector3f(*wo)))
    c = math.cos(math.radians(45))
    expect = [r / math.pi * c for r in (0.2, 0.5, 0.8)]
    assert all(abs(a - e) < 1e-6 for a, e in zip(f, expect)), (f, expect)
    assert abs(pdf - c / math.pi) < 1e-6, pdf
    return {"diffuse_eval": f, "rho_over_pi_cos": expect, "diffuse_pdf": pdf,
            "cos_over_pi": c / math.pi}


ALBEDO_SAMPLES = 1 << 22
ALBEDO_THETAS = (0, 30, 60, 80, 89)
ALBEDO_THETAS_INSIDE = (150, 170)


def albedos():
    """Directional albedo a(wi) = integral of eval(wi, wo) dwo (eval includes the cosine) =
    E[sample weight], per RGB channel, by Mitsuba's own sample() over 2^22 independent uniform
    (sample1, sample2) triples (numpy default_rng(seed 1)); in llvm_ad_rgb to vectorise (same
    plugins as scalar_rgb). With its standard error (sample std / sqrt(N)). For a kernel: the
    white-furnace-style check a(wi) against these values, within a few standard errors plus the
    kernel's own. Transmissive BSDFs also from inside (theta 150, 170)."""
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(2)
    rng = np.random.default_rng(1)
    n = ALBEDO_SAMPLES
    out = {"how": " ".join(albedos.__doc__.split()), "samples": n, "phi_deg": 0,
           "bsdfs": {}}
    for name, d in BSDFS.items():
        b = mi.load_dict(d)
        trans = bool(int(b.flags()) & (int(mi.BSDFFlags.Transmission) | int(mi.BSDFFlags.Null)))
        rec = {}
        for theta in ALBEDO_THETAS + (ALBEDO_THETAS_INSIDE if trans else ()):
            si = dr.zeros(mi.SurfaceInteraction3f, n)
            si.n = mi.Normal3f(0, 0, 1)
            si.sh_frame = mi.Frame3f(mi.Vector3f(1, 0, 0), mi.Vector3f(0, 1, 0),
                                     mi.Vector3f(0, 0, 1))
            si.uv = mi.Point2f(0.5, 0.5)
            wi = sph(theta, 0)
            si.wi = mi.Vector3f(*wi)
            u1 = rng.random(n, dtype=np.float32)
            u2, u3 = rng.random(n, dtype=np.float32), rng.random(n, dtype=np.float32)
            bs, w = b.sample(mi.BSDFContext(), si, mi.Float(u1), mi.Point2f(u2, u3))
            w = np.array(w).astype(np.float64)
            if w.shape[0] != 3:
                w = w.T
            bad = ~np.isfinite(w).all(axis=0)
            r = {"wi": wi}
            if bad.any():
                # Kept apart (counted as 0 in the albedo) and shown: an edge case of Mitsuba's.
                i = int(np.nonzero(bad)[0][0])
                wo = np.array(bs.wo)
                wo = wo if wo.shape[0] == 3 else wo.T
                r["non_finite_samples"] = int(bad.sum())
                r["first_non_finite"] = {"sample1": float(u1[i]), "sample2": [float(u2[i]),
                                                                             float(u3[i])],
                                         "weight": [str(x) for x in w[:, i]],
                                         "wo": [float(x) for x in wo[:, i]],
                                         "pdf": float(np.array(bs.pdf).reshape(-1)[i])}
                w[:, bad] = 0.0
            r["albedo_rgb"] = [float(w[c].mean()) for c in range(3)]
            r["stderr_rgb"] = [float(w[c].std() / math.sqrt(n)) for c in range(3)]
            rec[str(theta)] = r
        out["bsdfs"][name] = rec
    mi.set_variant("scalar_rgb")
    return out


def main():
    table = cie_table()
    matrix = xyz_to_srgb_matrix()
    with open(os.path.join(DATA, "cie1931_d65_1000.csv"), "w") as f:
        f.write("# Mitsuba 3.9.1 mi.cie1931_xyz(w) and mi.cie_d65(w) at the 1000 wavelengths "
                "spectrum_list_to_srgb sums over (benches/peers/mitsuba_facts.py)\n")
        f.write("wavelength_nm,x,y,z,d65\n")
        for row in table:
            f.write(",".join(repr(v) for v in row) + "\n")
    facts = {
        "made_by": "benches/peers/mitsuba_facts.py",
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "variant": "scalar_rgb",
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "conventions": dict(CONVENTIONS, check=check_conventions()),
        "conductors": conductors(),
        "ior_table": ior_table(),
        "spectra": spectra(table, matrix),
        "defaults": defaults(),
        "scene_parameters": scene_parameters(),
        "bsdf_points": bsdf_points(),
        "albedo": albedos(),
    }
    path = os.path.join(DATA, "facts.json")
    with open(path, "w") as f:
        json.dump(facts, f, indent=1)
        f.write("\n")
    print(f"wrote {path} ({os.path.getsize(path)} bytes)", file=sys.stderr)


if __name__ == "__main__":
    main()
