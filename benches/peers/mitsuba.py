#!/usr/bin/env python3
"""Render the shared Cornell scenes with Mitsuba 3 and measure time against error, or make references.

Builds the scene of `cornell_box.json` (../shared/data/cornell; `--scene cornell`, the default)
or of `cornell_spheres.json` (`--scene glass`: the same room and light with a perfect mirror
sphere and a smooth glass sphere, IOR 1.5 inside and exactly 1.0 outside, as Mitsuba's analytic
`sphere` shapes) exactly -- camera, 1-pixel box filter, RGB diffuse materials, `conductor`
material "none" (Fresnel 1) for the mirror, `dielectric` int_ior 1.5 / ext_ior 1.0 for the glass,
the one-sided area emitter, every triangle with flat normals, one-sided BSDFs -- renders it
with Mitsuba's `path` integrator (max_depth=-1, rr_depth=5, independent sampler) at each
requested sample count with the `scalar_rgb` variant and, where Debian's libLLVM 19 is present
(or installable with apt-get as root), the `llvm_ad_rgb` variant; writes each image as EXR, and
prints wall time, Msamples/s and the error against a reference EXR (RMSE, relMSE =
mean((img-ref)^2/(ref^2+0.01)), MAE) as a table or JSON, appending rows to a CSV with the columns
of `luch converge --csv`. With `--make-reference OUT.exr` it renders a reference instead
(OUT.exr, the per-pixel variance of its mean OUT_var.npy from independent passes, and OUT.json
with its settings and own error). See README.md beside this file for every convention matched.

The first run creates a virtual environment (default /tmp/luch-peers-venv, shared with
embree.py) with mitsuba 3.9.1, drjit 1.5.0 and numpy from PyPI and re-runs itself inside it.
"""

import argparse
import datetime
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time

DEFAULT_VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
PACKAGES = ["mitsuba==3.9.1", "drjit==1.5.0", "numpy"]
PROBE = "import mitsuba, drjit, numpy; assert mitsuba.__version__ == '3.9.1', mitsuba.__version__"
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CORNELL_DIR = os.path.join(REPO, "..", "shared", "data", "cornell")
REFS_DIR = os.environ.get("LUCH_REFS", os.path.join(REPO, "..", "refs"))
# --scene NAME: the scene file and its default reference (EXR, variance .npy). A path to any other
# scene JSON takes `<stem>_ref.exr` / `<stem>_ref_var.npy` beside it.
SCENES = {
    "cornell": (os.path.join(CORNELL_DIR, "cornell_box.json"),
                os.path.join(CORNELL_DIR, "cornell_box_ref.exr"),
                os.path.join(CORNELL_DIR, "cornell_box_ref_var.npy")),
    "glass": (os.path.join(CORNELL_DIR, "cornell_spheres.json"),
              os.path.join(REFS_DIR, "glass_ref_512.exr"),
              os.path.join(REFS_DIR, "glass_ref_512_var.npy")),
}
# Seeds of reference passes start here (seed*1000003 + REF_SEED_BASE + k), so that a reference
# and the timed renders (seed*1000003 + k) never share a pass seed.
REF_SEED_BASE = 100000
# The relMSE epsilon, as in `luch converge` and the shared reference's figures.
REL_EPS = 0.01
# The CSV columns of `luch converge --csv` (src/report/csv.rs): keep the two in step.
CSV_COLUMNS = [
    "renderer", "variant", "scene", "width", "height", "spp", "threads", "seed", "seconds",
    "msamples_per_s", "mrays_per_s", "mse", "rmse", "relmse", "mae", "date",
]


def ensure_venv(venv):
    """Re-exec inside `venv` (creating it and installing PACKAGES first) unless already there."""
    if os.path.realpath(sys.prefix) == os.path.realpath(venv):
        return
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        print(f"creating {venv} and installing {' '.join(PACKAGES)} ...", file=sys.stderr)
        subprocess.check_call([sys.executable, "-m", "venv", venv])
    # cwd="/": `python -c` imports from the working directory, which may hold this mitsuba.py.
    probe = subprocess.run([py, "-c", PROBE], capture_output=True, cwd="/")
    if probe.returncode != 0:
        print(f"installing {' '.join(PACKAGES)} into {venv} ...", file=sys.stderr)
        subprocess.check_call([py, "-m", "pip", "install", "--quiet", *PACKAGES])
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def fail(msg):
    print(f"mitsuba.py: {msg}", file=sys.stderr)
    sys.exit(1)


def ensure_llvm(may_install):
    """The libLLVM that llvm_ad_rgb needs, or None. LLVM 15/16 abort on `fminimum` (PEERS.md), so
    only 19 is used; as root, Debian's `libllvm19` is installed when missing and allowed."""
    if os.path.exists(LLVM_PATH):
        return LLVM_PATH
    if not may_install or os.geteuid() != 0 or shutil.which("apt-get") is None:
        return None
    print("installing Debian's libllvm19 for llvm_ad_rgb ...", file=sys.stderr)
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "libllvm19"]):
        if subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL).returncode != 0:
            print(f"'{' '.join(cmd)}' failed: skipping llvm_ad_rgb", file=sys.stderr)
            return None
    return LLVM_PATH if os.path.exists(LLVM_PATH) else None


def parse_resolution(text):
    try:
        parts = [int(x) for x in text.lower().split("x")]
    except ValueError:
        parts = []
    if len(parts) == 1:
        parts *= 2
    if len(parts) != 2 or min(parts) < 1:
        raise argparse.ArgumentTypeError(f"expected WxH or N, got '{text}'")
    return tuple(parts)


def parse_spp(text):
    try:
        spp = [int(s) for s in text.split(",") if s.strip()]
    except ValueError:
        spp = []
    if not spp or min(spp) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers like 16,64,256, got '{text}'")
    return spp


# ---------------------------------------------------------------------------------------------
# The scene


def write_ply(path, vertices, triangles):
    """ASCII PLY with positions only: Mitsuba then has no vertex normals to smooth with."""
    with open(path, "w") as f:
        f.write("ply\nformat ascii 1.0\n")
        f.write(f"element vertex {len(vertices)}\nproperty float x\nproperty float y\nproperty float z\n")
        f.write(f"element face {len(triangles)}\nproperty list uchar int vertex_indices\nend_header\n")
        for v in vertices:
            f.write(" ".join(repr(float(c)) for c in v) + "\n")
        for t in triangles:
            f.write("3 " + " ".join(str(int(i)) for i in t) + "\n")


def check_winding(np, shape):
    """Mitsuba's face normal is (p1-p0) x (p2-p0) normalised; it decides which side emits and
    which side the one-sided BSDF reflects on, so it must be the file's face normal."""
    v = np.asarray(shape["vertices"], dtype=np.float64)
    for tri, want in zip(shape["triangles"], shape["face_normals"]):
        p0, p1, p2 = v[tri[0]], v[tri[1]], v[tri[2]]
        n = np.cross(p1 - p0, p2 - p0)
        n /= np.linalg.norm(n)
        if np.dot(n, want) < 0.999:
            fail(f"{shape['name']}: winding gives normal {n} but the file says {want}")


def rgb(values):
    return {"type": "rgb", "value": [float(x) for x in values]}


def bsdf_dict(name, m):
    """The file's material as a Mitsuba BSDF. Diffuse and conductor are one-sided (black from
    behind), as the file wants; the dielectric works from both sides, as glass must."""
    if m["type"] == "diffuse":
        return {"type": "diffuse", "reflectance": rgb(m["reflectance_rgb"])}
    if m["type"] == "mirror":
        # Perfect specular reflector without Fresnel: a conductor with material "none" has
        # Fresnel reflectance exactly 1, times specular_reflectance (the file's, 1 1 1).
        return {"type": "conductor", "material": "none",
                "specular_reflectance": rgb(m.get("reflectance_rgb", [1.0, 1.0, 1.0]))}
    if m["type"] == "dielectric":
        # Smooth dielectric, exact unpolarised Fresnel; ext_ior must be given: Mitsuba's default
        # is 1.000277 (air), the file's outside is exactly 1.0. Inside = the side opposite the
        # shape's normal, which points out of Mitsuba's sphere (flip_normals off).
        return {"type": "dielectric", "int_ior": float(m["ior_inside"]),
                "ext_ior": float(m["ior_outside"])}
    fail(f"material '{name}': type '{m['type']}' is not supported (diffuse, mirror, dielectric)")


def scene_dict(mi, np, desc, plydir, spp, size=None):
    """The Mitsuba scene dict of the file's scene; `size` = (width, height) overrides the film
    (same camera and vertical fov: a smaller square film sees the same picture in bigger pixels)."""
    cam, img = desc["camera"], desc["image"]
    if not cam["type"].startswith("pinhole"):
        fail(f"camera type '{cam['type']}' is not supported (expected pinhole)")
    width, height = size if size else (int(img["width"]), int(img["height"]))
    d = {"type": "scene"}
    d["integrator"] = {"type": "path", "max_depth": -1, "rr_depth": 5, "hide_emitters": False}
    d["sensor"] = {
        "type": "perspective",
        "fov": float(cam["fov_deg"]),
        "fov_axis": "y" if cam["fov_axis"].startswith("vertical") else "x",
        "near_clip": float(cam["near_clip"]),
        "far_clip": float(cam["far_clip"]),
        "to_world": mi.ScalarTransform4f().look_at(
            origin=cam["eye"], target=cam["target"], up=cam["up"]
        ),
        "film": {
            "type": "hdrfilm",
            "width": width,
            "height": height,
            # Box of 1 pixel: each sample lands uniformly in its own pixel with weight 1.
            "rfilter": {"type": "box"},
            "sample_border": False,
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }
    for name, m in desc["materials"].items():
        d[name] = bsdf_dict(name, m)
    spheres = desc.get("spheres", [])
    for s in desc["shapes"]:
        if s["type"] == "sphere_tessellation" and spheres and s.get("use_only_if_no_analytic_spheres"):
            continue  # the analytic sphere of the same name is used instead
        if s["type"] != "triangles":
            fail(f"shape '{s['name']}': type '{s['type']}' is not supported (expected triangles)")
        check_winding(np, s)
        ply = os.path.join(plydir, s["name"] + ".ply")
        write_ply(ply, s["vertices"], s["triangles"])
        shape = {
            "type": "ply",
            "filename": ply,
            # Flat shading with the geometric normal, as the file says.
            "face_normals": True,
            "bsdf": {"type": "ref", "id": s["material"]},
        }
        if "emitter" in s:
            e = s["emitter"]
            if e["type"] != "area" or not e["sides"].startswith("front"):
                fail(f"shape '{s['name']}': only one-sided (front) area emitters are supported")
            # Mitsuba's area emitter is one-sided: it emits on the side of the face normal.
            shape["emitter"] = {"type": "area", "radiance": rgb(e["radiance_rgb"])}
        d[s["name"]] = shape
    for sp in spheres:
        # Mitsuba's analytic sphere: exact ray/sphere intersection, normal = (p - c)/r outward,
        # shading normal = geometric normal.
        d[sp["name"]] = {
            "type": "sphere",
            "center": [float(x) for x in sp["center"]],
            "radius": float(sp["radius"]),
            "bsdf": {"type": "ref", "id": sp["material"]},
        }
    return d


# ---------------------------------------------------------------------------------------------
# Rendering and error


def metrics(np, img, ref):
    """Over all pixels and channels, in float64."""
    d = img.astype(np.float64) - ref
    mse = float(np.mean(d * d))
    return {
        "mse": mse,
        "rmse": math.sqrt(mse),
        "relmse": float(np.mean(d * d / (ref * ref + REL_EPS))),
        "mae": float(np.mean(np.abs(d))),
    }


def render_passes(mi, np, scene, spp, pass_spp, seed_base):
    """Render `spp` samples in passes of `pass_spp` (seeds seed_base, seed_base+1, ...), return the
    sample-weighted mean image, the wall seconds, and the per-pixel variance of the mean
    estimated from the passes (None unless >= 2 passes of equal size)."""
    acc = acc_sq = None
    sizes = []
    t0 = time.perf_counter()
    done = 0
    while done < spp:
        n = min(pass_spp, spp - done)
        # np.array() forces the (lazy, for llvm) image to be computed: part of the timed work.
        a = np.array(mi.render(scene, spp=n, seed=(seed_base + len(sizes)) & 0xFFFFFFFF))
        a = a[:, :, :3].astype(np.float64)
        acc = a * n if acc is None else acc + a * n
        acc_sq = a * a if acc_sq is None else acc_sq + a * a
        sizes.append(n)
        done += n
    seconds = time.perf_counter() - t0
    mean = acc / spp
    var = None
    p = len(sizes)
    if p >= 2 and len(set(sizes)) == 1:
        pass_var = np.maximum(acc_sq / p - (acc / spp) ** 2, 0.0) * p / (p - 1)
        var = pass_var / p
    return mean, seconds, var


def statistical_check(np, img, var, ref, ref_var):
    """Does the image match the reference up to noise? With both images' variance of the mean,
    E[MSE] = mean(var + ref_var) for an unbiased renderer of the same scene, and the difference
    of the image means over N pixels has standard error sqrt(sum(var + ref_var)) / N."""
    tot = var + (ref_var if ref_var is not None else 0.0)
    d = img - ref
    out = {"mse_over_expected": float(np.mean(d * d) / max(np.mean(tot), 1e-300))}
    z = [float(np.sum(d[:, :, c]) / max(math.sqrt(np.sum(tot[:, :, c])), 1e-300)) for c in range(3)]
    out["mean_z_rgb"] = z
    out["mean_rel_diff_rgb"] = [float(np.sum(d[:, :, c]) / np.sum(ref[:, :, c])) for c in range(3)]
    zp = np.abs(d) / np.sqrt(np.maximum(tot, 1e-30))
    out["pixels_abs_z_gt_4"] = float(np.mean(zp > 4.0))
    return out


def run_variant(mi, dr, np, variant, args, desc, ref, ref_var):
    mi.set_variant(variant)
    dr.set_thread_count(args.threads)
    rows = []
    with tempfile.TemporaryDirectory(prefix="luch-mitsuba-") as plydir:
        scene = mi.load_dict(scene_dict(mi, np, desc, plydir, args.pass_spp, args.size))
    warm = None
    if variant.startswith("llvm"):
        # The first render traces and JIT-compiles the kernel: keep it out of the timings.
        t0 = time.perf_counter()
        np.array(mi.render(scene, spp=min(args.pass_spp, max(args.spp)), seed=0xFFFFFFF0))
        warm = time.perf_counter() - t0
        print(f"{variant}: warm-up render (JIT compile) {warm:.2f} s", file=sys.stderr)
    for spp in args.spp:
        img, seconds, var = render_passes(mi, np, scene, spp, args.pass_spp, args.seed * 1_000_003)
        h, w = img.shape[:2]
        if ref.shape != img.shape:
            fail(f"reference is {ref.shape[1]}x{ref.shape[0]} but Mitsuba rendered {w}x{h}")
        exr = os.path.join(args.out_dir, f"mitsuba_{variant}_{spp}spp.exr")
        mi.Bitmap(img.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(exr)
        row = {
            "renderer": "mitsuba",
            "variant": variant,
            "scene": desc.get("name", "scene"),
            "width": w,
            "height": h,
            "spp": spp,
            "threads": args.threads,
            "seed": args.seed,
            "seconds": seconds,
            "msamples_per_s": w * h * spp / seconds / 1e6,
            "mrays_per_s": "",  # Mitsuba does not count its rays
            **metrics(np, img, ref),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
            "exr": exr,
            "warmup_seconds": warm,
        }
        if var is not None:
            row["check"] = statistical_check(np, img, var, ref, ref_var)
        rows.append(row)
        print(f"{variant} {spp} spp: {seconds:.2f} s, RMSE {row['rmse']:.4g}", file=sys.stderr)
    return rows


def make_reference(mi, dr, np, args, desc, scene_name):
    """Render a reference: `--spp` samples (one count) in equal passes of `--pass-spp`, stopping
    early after `--max-seconds` at an even number of passes; write the mean as EXR, the
    per-pixel variance of the mean from the passes as float32 .npy, and a JSON with the settings
    and the reference's own error estimated two ways (pass variance; two independent halves)."""
    if len(args.spp) != 1:
        fail("--make-reference takes one --spp count (the most samples to render)")
    variant = args.variants.split(",")[0].strip()
    spp_max = args.spp[0]
    if spp_max % args.pass_spp or spp_max // args.pass_spp < 2:
        fail("--make-reference: --spp must be a multiple of --pass-spp with at least 2 passes")
    mi.set_variant(variant)
    dr.set_thread_count(args.threads)
    with tempfile.TemporaryDirectory(prefix="luch-mitsuba-") as plydir:
        scene = mi.load_dict(scene_dict(mi, np, desc, plydir, args.pass_spp, args.size))
    t0 = time.perf_counter()
    np.array(mi.render(scene, spp=args.pass_spp, seed=0xFFFFFFF0))
    warm = time.perf_counter() - t0
    print(f"{variant}: warm-up render {warm:.2f} s", file=sys.stderr)
    seed_base = args.seed * 1_000_003 + REF_SEED_BASE
    # Sums over the even-numbered and the odd-numbered passes (the two independent halves) and
    # of the squared pass images (the pass variance); all passes have pass_spp samples.
    half = [None, None]
    acc_sq = None
    passes = 0
    t0 = time.perf_counter()
    last_report = t0
    while passes * args.pass_spp < spp_max:
        seed = (seed_base + passes) & 0xFFFFFFFF
        a = np.array(mi.render(scene, spp=args.pass_spp, seed=seed))[:, :, :3].astype(np.float64)
        k = passes % 2
        half[k] = a if half[k] is None else half[k] + a
        acc_sq = a * a if acc_sq is None else acc_sq + a * a
        passes += 1
        now = time.perf_counter()
        if now - last_report > 30:
            last_report = now
            print(f"  {passes} passes ({passes * args.pass_spp} spp) in {now - t0:.0f} s",
                  file=sys.stderr)
        if args.max_seconds and now - t0 >= args.max_seconds and passes % 2 == 0:
            break
    seconds = time.perf_counter() - t0
    p = passes
    spp = p * args.pass_spp
    mean = (half[0] + half[1]) / p
    # Unbiased variance of one pass image, divided by the number of passes: variance of the mean.
    var = np.maximum(acc_sq / p - mean * mean, 0.0) * p / (p - 1) / p
    h, w = mean.shape[:2]
    a_half, b_half = half[0] / (p // 2), half[1] / (p // 2)
    denom = mean * mean + REL_EPS
    # Var(A - B) = 2 Var(A) = 4 Var(mean): the halves' squared difference over 4 estimates the
    # mean's own squared error.
    dh = a_half - b_half
    out = os.path.abspath(args.make_reference)
    stem = out[:-4] if out.endswith(".exr") else out
    os.makedirs(os.path.dirname(out), exist_ok=True)
    mi.Bitmap(mean.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(stem + ".exr")
    np.save(stem + "_var.npy", var.astype(np.float32))
    info = {
        "scene": os.path.basename(args.scene_file),
        "scene_name": scene_name,
        "variant": variant,
        "spheres": "analytic" if desc.get("spheres") else "none",
        "width": w,
        "height": h,
        "spp": spp,
        "passes": p,
        "pass_spp": args.pass_spp,
        "sampler": "independent",
        "seeds": f"{seed_base}+pass",
        "integrator": "path, max_depth=-1, rr_depth=5, hide_emitters=False",
        "filter": "box (1 pixel, sample_border off)",
        "threads": args.threads,
        "nice": os.nice(0),
        "wall_seconds": seconds,
        "warmup_seconds": warm,
        "stopped_by_time_budget": spp < spp_max,
        "msamples_per_s": w * h * spp / seconds / 1e6,
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "llvm": os.environ.get("DRJIT_LIBLLVM_PATH") if variant.startswith("llvm") else None,
        "ref_mean_rgb": [float(mean[:, :, c].mean()) for c in range(3)],
        "ref_mse_from_pass_variance": float(var.mean()),
        "ref_rmse_from_pass_variance": math.sqrt(float(var.mean())),
        "ref_relmse_from_pass_variance": float(np.mean(var / denom)),
        "halves_mse": float(np.mean(dh * dh)),
        "ref_mse_from_halves": float(np.mean(dh * dh)) / 4.0,
        "ref_relmse_from_halves": float(np.mean(dh * dh / denom)) / 4.0,
        "halves_mean_rel_diff": float(np.sum(dh) / np.sum(mean)),
        "relmse_definition": "mean over pixels and channels of (img-ref)^2/(ref^2+0.01)",
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "files": [stem + ".exr", stem + "_var.npy"],
    }
    with open(stem + ".json", "w") as f:
        json.dump(info, f, indent=1)
        f.write("\n")
    print(json.dumps(info, indent=1))


def append_csv(path, rows):
    new = not os.path.exists(path) or os.path.getsize(path) == 0
    if not new:
        with open(path) as f:
            header = f.readline().strip()
        if header != ",".join(CSV_COLUMNS):
            fail(f"{path}: existing header '{header}' is not '{','.join(CSV_COLUMNS)}'")
    with open(path, "a") as f:
        if new:
            f.write(",".join(CSV_COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(fmt_csv(r[c]) for c in CSV_COLUMNS) + "\n")


def fmt_csv(v):
    if isinstance(v, float):
        return repr(v)
    s = str(v)
    if any(ch in s for ch in ',"\n'):
        s = '"' + s.replace('"', '""') + '"'
    return s


def print_table(rows):
    print(f"{'variant':<12} {'spp':>6} {'seconds':>9} {'Msamples/s':>11} {'RMSE':>10} "
          f"{'relMSE':>10} {'MAE':>10} {'1/(MSE*s)':>10}  check (MSE/E[MSE], mean z r g b)")
    for r in rows:
        chk = r.get("check")
        c = (f"{chk['mse_over_expected']:.3f}, " + " ".join(f"{z:+.1f}" for z in chk["mean_z_rgb"])
             if chk else "-")
        print(f"{r['variant']:<12} {r['spp']:>6} {r['seconds']:>9.3f} {r['msamples_per_s']:>11.3f} "
              f"{r['rmse']:>10.4g} {r['relmse']:>10.4g} {r['mae']:>10.4g} "
              f"{1.0 / (r['mse'] * r['seconds']):>10.1f}  {c}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scene", default="cornell",
                   help="'cornell' (shared cornell_box.json), 'glass' (shared cornell_spheres.json: "
                   "mirror and glass spheres) or a path to a scene JSON (default cornell)")
    p.add_argument("--resolution", type=parse_resolution,
                   help="film WxH or N (square) instead of the file's; same camera and fov")
    p.add_argument("--reference", help="reference EXR (default: cornell -> shared "
                   "cornell_box_ref.exr; glass -> ../refs/glass_ref_<W>.exr; path -> <stem>_ref.exr)")
    p.add_argument("--reference-var", help="per-pixel variance of the reference's mean, .npy "
                   "(default: the reference's name with _var.npy, if present)")
    p.add_argument("--make-reference", metavar="OUT.exr",
                   help="render a reference instead (first of --variants, one --spp count): writes "
                   "OUT.exr, OUT_var.npy and OUT.json")
    p.add_argument("--max-seconds", type=float,
                   help="with --make-reference: stop after this many render seconds (at an even "
                   "number of passes) even if --spp is not reached")
    p.add_argument("--spp", type=parse_spp, default=[16, 64, 256], help="sample counts, e.g. 16,64,256")
    p.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb",
                   help="comma-separated Mitsuba variants (default scalar_rgb,llvm_ad_rgb)")
    p.add_argument("--threads", type=int, default=2, help="worker threads (default 2)")
    p.add_argument("--pass-spp", type=int, default=32, help="samples per render pass (default 32)")
    p.add_argument("--seed", type=int, default=0, help="seed; pass k uses seed*1000003+k (default 0)")
    p.add_argument("--out-dir", help="where the EXR images go (default /tmp/luch-mitsuba, "
                   "for glass /tmp/luch-mitsuba-glass)")
    p.add_argument("--csv", help="append one row per render to this CSV (luch converge's columns)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--no-install", action="store_true", help="never apt-get install libllvm19")
    p.add_argument("--venv", default=DEFAULT_VENV, help=f"virtual environment (default {DEFAULT_VENV})")
    args = p.parse_args()
    if args.threads < 1 or args.pass_spp < 1:
        fail("--threads and --pass-spp must be positive")
    ensure_venv(args.venv)

    variants = [v.strip() for v in args.variants.split(",") if v.strip()]
    for v in variants:
        if v not in ("scalar_rgb", "llvm_ad_rgb"):
            fail(f"unsupported variant '{v}' (expected scalar_rgb or llvm_ad_rgb)")
    notes = []
    if "llvm_ad_rgb" in variants:
        llvm = ensure_llvm(not args.no_install)
        if llvm is None:
            variants.remove("llvm_ad_rgb")
            notes.append(f"llvm_ad_rgb skipped: {LLVM_PATH} missing")
            print(notes[-1], file=sys.stderr)
        else:
            # Must be set before drjit initialises its LLVM backend.
            os.environ["DRJIT_LIBLLVM_PATH"] = llvm

    # This file is itself called mitsuba.py: drop its directory from the path so that the
    # import finds the package.
    here_dir = os.path.dirname(os.path.abspath(__file__))
    sys.path[:] = [d for d in sys.path if os.path.abspath(d or ".") != here_dir]
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    if args.scene in SCENES:
        scene_name = args.scene
        args.scene_file, default_ref, default_var = SCENES[args.scene]
    else:
        scene_name = os.path.splitext(os.path.basename(args.scene))[0]
        args.scene_file = args.scene
        stem = os.path.splitext(os.path.abspath(args.scene))[0]
        default_ref, default_var = stem + "_ref.exr", stem + "_ref_var.npy"
    try:
        with open(args.scene_file) as f:
            desc = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"{args.scene_file}: cannot read scene: {e}")
    args.size = args.resolution
    if scene_name == "glass" and args.size:
        # The glass references are made per resolution: glass_ref_128.exr, glass_ref_512.exr.
        default_ref = os.path.join(REFS_DIR, f"glass_ref_{args.size[0]}.exr")
        default_var = os.path.join(REFS_DIR, f"glass_ref_{args.size[0]}_var.npy")
    if args.out_dir is None:
        args.out_dir = "/tmp/luch-mitsuba" if scene_name == "cornell" else f"/tmp/luch-mitsuba-{scene_name}"
    if args.make_reference:
        make_reference(mi, dr, np, args, desc, scene_name)
        return
    ref_path = args.reference or default_ref
    var_path = args.reference_var or (ref_path[:-4] + "_var.npy" if args.reference and
                                      ref_path.endswith(".exr") else default_var)
    mi.set_variant("scalar_rgb")
    try:
        ref = np.array(mi.Bitmap(ref_path)).astype(np.float64)
    except Exception as e:  # Mitsuba raises RuntimeError subclasses with its own message
        fail(f"{ref_path}: cannot read reference: {e}")
    if ref.ndim != 3 or ref.shape[2] < 3:
        fail(f"{ref_path}: expected an RGB image, got shape {ref.shape}")
    ref = ref[:, :, :3]
    ref_var = None
    if os.path.exists(var_path):
        ref_var = np.load(var_path).astype(np.float64)
        if ref_var.shape != ref.shape:
            fail(f"{var_path}: shape {ref_var.shape} does not match the reference {ref.shape}")
    os.makedirs(args.out_dir, exist_ok=True)

    rows = []
    for v in variants:
        rows += run_variant(mi, dr, np, v, args, desc, ref, ref_var)
    if args.csv:
        append_csv(args.csv, rows)
    if args.json:
        info = {"mitsuba": mi.__version__, "drjit": dr.__version__, "threads": args.threads,
                "pass_spp": args.pass_spp, "reference": ref_path, "notes": notes, "rows": rows}
        print(json.dumps(info, indent=1))
    else:
        print(f"Mitsuba {mi.__version__} (drjit {dr.__version__}), {args.threads} threads, "
              f"passes of {args.pass_spp} spp, reference {ref_path}")
        print_table(rows)
        for n in notes:
            print(n)


if __name__ == "__main__":
    main()
