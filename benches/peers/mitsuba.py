#!/usr/bin/env python3
"""Render the shared Cornell box with Mitsuba 3 and measure its time against its error.

Builds the scene of `cornell_box.json` (../shared/data/cornell) exactly -- camera, 1-pixel box
filter, RGB diffuse materials, the one-sided area emitter, every triangle with flat normals --
renders it with Mitsuba's `path` integrator (max_depth=-1, rr_depth=5, independent sampler) at
each requested sample count with the `scalar_rgb` variant and, where Debian's libLLVM 19 is
present (or installable with apt-get as root), the `llvm_ad_rgb` variant; writes each image as
EXR, and prints wall time, Msamples/s and the error against a reference EXR (RMSE, relMSE =
mean((img-ref)^2/(ref^2+0.01)), MAE) as a table or JSON, appending rows to a CSV with the columns
of `luch converge --csv`. See README.md beside this file for every convention matched.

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
DEFAULT_SCENE = os.path.join(REPO, "..", "shared", "data", "cornell", "cornell_box.json")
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


def scene_dict(mi, np, desc, plydir, spp):
    cam, img = desc["camera"], desc["image"]
    if not cam["type"].startswith("pinhole"):
        fail(f"camera type '{cam['type']}' is not supported (expected pinhole)")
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
            "width": int(img["width"]),
            "height": int(img["height"]),
            # Box of 1 pixel: each sample lands uniformly in its own pixel with weight 1.
            "rfilter": {"type": "box"},
            "sample_border": False,
            "pixel_format": "rgb",
            "component_format": "float32",
        },
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }
    for name, m in desc["materials"].items():
        if m["type"] != "diffuse":
            fail(f"material '{name}': type '{m['type']}' is not supported (expected diffuse)")
        d[name] = {
            "type": "diffuse",
            "reflectance": {"type": "rgb", "value": [float(x) for x in m["reflectance_rgb"]]},
        }
    for s in desc["shapes"]:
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
            shape["emitter"] = {
                "type": "area",
                "radiance": {"type": "rgb", "value": [float(x) for x in e["radiance_rgb"]]},
            }
        d[s["name"]] = shape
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
        scene = mi.load_dict(scene_dict(mi, np, desc, plydir, args.pass_spp))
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
    p.add_argument("--scene", default=DEFAULT_SCENE, help="scene JSON (default: shared cornell_box.json)")
    p.add_argument("--reference", help="reference EXR (default: cornell_box_ref.exr beside the scene)")
    p.add_argument("--reference-var", help="per-pixel variance of the reference's mean, .npy "
                   "(default: cornell_box_ref_var.npy beside the scene, if present)")
    p.add_argument("--spp", type=parse_spp, default=[16, 64, 256], help="sample counts, e.g. 16,64,256")
    p.add_argument("--variants", default="scalar_rgb,llvm_ad_rgb",
                   help="comma-separated Mitsuba variants (default scalar_rgb,llvm_ad_rgb)")
    p.add_argument("--threads", type=int, default=2, help="worker threads (default 2)")
    p.add_argument("--pass-spp", type=int, default=32, help="samples per render pass (default 32)")
    p.add_argument("--seed", type=int, default=0, help="seed; pass k uses seed*1000003+k (default 0)")
    p.add_argument("--out-dir", default="/tmp/luch-mitsuba", help="where the EXR images go")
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

    try:
        with open(args.scene) as f:
            desc = json.load(f)
    except (OSError, ValueError) as e:
        fail(f"{args.scene}: cannot read scene: {e}")
    here = os.path.dirname(os.path.abspath(args.scene))
    ref_path = args.reference or os.path.join(here, "cornell_box_ref.exr")
    var_path = args.reference_var or os.path.join(here, "cornell_box_ref_var.npy")
    mi.set_variant("scalar_rgb")
    try:
        ref = np.array(mi.Bitmap(ref_path)).astype(np.float64)
    except Exception as e:  # Mitsuba raises RuntimeError subclasses with its own message
        fail(f"{ref_path}: cannot read reference: {e}")
    if ref.ndim != 3 or ref.shape[2] < 3:
        fail(f"{ref_path}: expected an RGB image, got shape {ref.shape}")
    ref = ref[:, :, :3]
    ref_var = None
    if os.path.exists(var_path) and (args.reference_var or args.reference is None):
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
