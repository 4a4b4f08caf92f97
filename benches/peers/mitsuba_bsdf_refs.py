#!/usr/bin/env python3
"""Render Mitsuba 3 references of the one-object BSDF scenes in tests/data/mitsuba/*.xml.

For each scene file (all of them, or those named with --scenes) renders with `llvm_ad_rgb` in
`--passes` independent passes of `--pass-spp` samples (pass k of scene i uses the seed
SEED_BASE + 1000*i + k, so no two passes of any scene share a seed; an untimed one-pass
warm-up with another seed JIT-compiles first) and writes into tests/data/mitsuba/ref/:

- `NAME.exr`: the mean of the passes, linear RGB float32, row 0 = top (Mitsuba's Bitmap);
- `NAME_var.npy`: float32 H x W x 3, the per-pixel, per-channel variance **of that mean**:
  the unbiased sample variance of one pass image over the P passes, divided by P;
- `refs.json`: spp, passes, pass spp, seeds, render seconds, Mitsuba/drjit versions, variant,
  threads, and per scene the image mean RGB, its standard error (from the variance file), the
  mean of the variance, the halves check (even passes against odd passes: the mean squared
  difference over 4 estimates the same mean variance), the largest pixel value and the
  number of pixels that are exactly black in all three channels.

Scenes are loaded with `mi.load_file(path, spp=PASS_SPP)`: the files take their sample count
from `$spp`. The film, filter, integrator and everything else are the file's own.

The run installs what it needs first (benches/peers/install-mitsuba.sh: the venv
/tmp/luch-peers-venv with mitsuba 3.9.1 and Debian's libLLVM 19) and re-runs itself in that
venv with DRJIT_LIBLLVM_PATH set. Typical use, niced on the shared machine:

    nice -n 10 python3 benches/peers/mitsuba_bsdf_refs.py            # every scene
    python3 benches/peers/mitsuba_bsdf_refs.py --scenes diffuse,disk  # some, refs.json merged
"""

import argparse
import datetime
import glob
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SCENE_DIR = os.path.join(REPO, "tests", "data", "mitsuba")
REF_DIR = os.path.join(SCENE_DIR, "ref")
VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
SEED_BASE = 7_000_000
WARMUP_SEED = 0xFFFFFFF0
VARIANT = "llvm_ad_rgb"


def ensure_env():
    """Run install-mitsuba.sh and re-exec in its venv, unless already there with libLLVM set."""
    if (os.path.realpath(sys.prefix) == os.path.realpath(VENV)
            and os.environ.get("DRJIT_LIBLLVM_PATH") == LLVM_PATH):
        return
    subprocess.check_call(["bash", os.path.join(HERE, "install-mitsuba.sh")],
                          stdout=subprocess.DEVNULL)
    py = os.path.join(VENV, "bin", "python")
    os.environ["DRJIT_LIBLLVM_PATH"] = LLVM_PATH
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def render_scene(mi, np, path, index, passes, pass_spp):
    """Mean, variance of the mean, halves and timing of one scene over `passes` passes."""
    scene = mi.load_file(path, spp=pass_spp)
    np.array(mi.render(scene, spp=pass_spp, seed=WARMUP_SEED))
    acc = [None, None]  # sums over the even and the odd passes
    acc_sq = None
    seeds = []
    t0 = time.perf_counter()
    for k in range(passes):
        seed = SEED_BASE + 1000 * index + k
        seeds.append(seed)
        a = np.array(mi.render(scene, spp=pass_spp, seed=seed))[:, :, :3].astype(np.float64)
        h = k % 2
        acc[h] = a if acc[h] is None else acc[h] + a
        acc_sq = a * a if acc_sq is None else acc_sq + a * a
    seconds = time.perf_counter() - t0
    p = passes
    mean = (acc[0] + acc[1]) / p
    var_of_mean = np.maximum(acc_sq / p - mean * mean, 0.0) * p / (p - 1) / p
    half_a, half_b = acc[0] / (p // 2), acc[1] / (p // 2)
    return mean, var_of_mean, half_a - half_b, seconds, seeds


def variant_check(mi, dr, np, args):
    """Independent renders against the stored references: `llvm_ad_rgb` again with other seeds
    (the references' own consistency), or `scalar_rgb` (no JIT: another code path and sampler
    seeding), in 32 passes. For an unbiased, independent pair E[(S-R)^2] = var_S + var_R, so
    `mse_over_expected` should be near 1 and the channel means' z-scores within a few units."""
    if args.check_variant not in ("scalar_rgb", "llvm_ad_rgb"):
        sys.exit("mitsuba_bsdf_refs.py: --check-variant must be scalar_rgb or llvm_ad_rgb")
    mi.set_variant(args.check_variant)
    dr.set_thread_count(args.threads)
    passes = 32
    if args.check % passes:
        sys.exit("mitsuba_bsdf_refs.py: --check SPP must be a multiple of 32")
    json_path = os.path.join(REF_DIR, "refs.json")
    with open(json_path) as f:
        info = json.load(f)
    all_names = sorted(info["scenes"])
    names = all_names if not args.scenes else [s.strip() for s in args.scenes.split(",")]
    for name in names:
        ref = np.array(mi.Bitmap(os.path.join(REF_DIR, name + ".exr"))).astype(np.float64)[:, :, :3]
        ref_var = np.load(os.path.join(REF_DIR, name + "_var.npy")).astype(np.float64)
        # Seeds far from the references' (7000000 + ...): independent samples.
        mean, var, _, seconds, seeds = render_scene(
            mi, np, os.path.join(SCENE_DIR, name + ".xml"), all_names.index(name) + 500,
            passes, args.check // passes)
        d = mean - ref
        expected = var + ref_var
        n = d.shape[0] * d.shape[1]
        z = [float(d[:, :, c].sum() / np.sqrt(expected[:, :, c].sum())) for c in range(3)]
        rec = {"spp": args.check, "passes": passes, "first_seed": seeds[0],
               "seconds": round(seconds, 2),
               "mse_over_expected": float(np.mean(d * d) / np.mean(expected)),
               "mean_z_rgb": z,
               "mean_rel_diff_rgb": [float(d[:, :, c].sum() / ref[:, :, c].sum()) for c in range(3)],
               "pixels_beyond_4_sigma": int(np.sum(np.abs(d) > 4 * np.sqrt(expected + 1e-30))),
               "values": n * 3}
        info["scenes"][name].setdefault("checks", {})[args.check_variant] = rec
        print(f"{name:32s} {args.check_variant} {args.check} spp {seconds:6.1f} s  MSE/E[MSE] "
              f"{rec['mse_over_expected']:.3f}  z " + " ".join(f"{v:+.2f}" for v in z),
              file=sys.stderr)
        with open(json_path, "w") as f:
            json.dump(info, f, indent=1)
            f.write("\n")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", help="comma-separated scene names (default: every *.xml)")
    ap.add_argument("--passes", type=int, default=64, help="independent passes (default 64)")
    ap.add_argument("--pass-spp", type=int, default=1024, help="samples per pass (default 1024: with 64 passes the 65,536 spp of the stored references)")
    ap.add_argument("--threads", type=int, default=2, help="drjit threads (default 2)")
    ap.add_argument("--check", type=int, metavar="SPP",
                    help="instead of rendering references: render each scene with --check-variant "
                    "at SPP samples (32 passes, seeds unlike the references') and compare with the "
                    "stored reference; the result goes into refs.json as scenes.NAME.checks.VARIANT")
    ap.add_argument("--check-variant", default="scalar_rgb",
                    help="variant for --check: scalar_rgb (default) or llvm_ad_rgb")
    args = ap.parse_args()
    if args.passes < 2 or args.passes % 2 or args.pass_spp < 1:
        sys.exit("mitsuba_bsdf_refs.py: --passes must be even and >= 2, --pass-spp >= 1")
    ensure_env()

    # Drop this folder from the path: it holds a mitsuba.py that would shadow the package.
    sys.path[:] = [d for d in sys.path if os.path.abspath(d or ".") != HERE]
    import drjit as dr
    import mitsuba as mi
    import numpy as np

    if args.check:
        variant_check(mi, dr, np, args)
        return
    mi.set_variant(VARIANT)
    dr.set_thread_count(args.threads)
    all_names = sorted(os.path.splitext(os.path.basename(f))[0]
                       for f in glob.glob(os.path.join(SCENE_DIR, "*.xml")))
    names = all_names if not args.scenes else [s.strip() for s in args.scenes.split(",")]
    for n in names:
        if n not in all_names:
            sys.exit(f"mitsuba_bsdf_refs.py: no scene {n}.xml in {SCENE_DIR}")
    os.makedirs(REF_DIR, exist_ok=True)
    json_path = os.path.join(REF_DIR, "refs.json")
    info = {}
    if os.path.exists(json_path):
        with open(json_path) as f:
            info = json.load(f)
    settings = {
        "made_by": "benches/peers/mitsuba_bsdf_refs.py",
        "mitsuba_version": mi.__version__,
        "drjit_version": dr.__version__,
        "variant": VARIANT,
        "llvm": os.environ.get("DRJIT_LIBLLVM_PATH"),
        "threads": args.threads,
        "passes": args.passes,
        "pass_spp": args.pass_spp,
        "spp": args.passes * args.pass_spp,
        "sampler": "independent",
        "seeds": f"pass k of scene i (i = index in the sorted list of all scene names) uses "
                 f"{SEED_BASE} + 1000*i + k; warm-up pass seed {WARMUP_SEED}",
        "exr": "mean of the passes, linear RGB float32, row 0 = top",
        "var_npy": "float32 HxWx3: unbiased variance of one pass image over the passes / passes "
                   "= variance of the mean",
    }
    if info and any(info.get(k) != v for k, v in settings.items() if k != "llvm"):
        print("note: settings differ from the existing refs.json; rewriting it", file=sys.stderr)
        info = {}
    info.update(settings)
    per_scene = info.setdefault("scenes", {})
    total = 0.0
    for name in names:
        index = all_names.index(name)
        path = os.path.join(SCENE_DIR, name + ".xml")
        mean, var, dh, seconds, seeds = render_scene(mi, np, path, index, args.passes,
                                                     args.pass_spp)
        total += seconds
        h, w = mean.shape[:2]
        mi.Bitmap(mean.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(
            os.path.join(REF_DIR, name + ".exr"))
        np.save(os.path.join(REF_DIR, name + "_var.npy"), var.astype(np.float32))
        n = h * w
        per_scene[name] = {
            "width": w,
            "height": h,
            "seconds": round(seconds, 2),
            "first_seed": seeds[0],
            "mean_rgb": [float(mean[:, :, c].mean()) for c in range(3)],
            # Standard error of the image mean: pixels are independent, so Var = sum var / n^2.
            "mean_rgb_stderr": [float(np.sqrt(var[:, :, c].sum()) / n) for c in range(3)],
            "mean_var": float(var.mean()),
            "halves_mse_over_4": float(np.mean(dh * dh) / 4.0),
            "max_value": float(mean.max()),
            "black_pixels": int(np.sum(np.all(mean == 0.0, axis=2))),
        }
        r = per_scene[name]
        print(f"{name:32s} {seconds:6.1f} s  mean {r['mean_rgb'][0]:.5f} {r['mean_rgb'][1]:.5f} "
              f"{r['mean_rgb'][2]:.5f}  var {r['mean_var']:.3g} halves {r['halves_mse_over_4']:.3g}",
              file=sys.stderr)
        info["date"] = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
        info["scenes"] = dict(sorted(per_scene.items()))
        info["total_seconds"] = round(sum(s["seconds"] for s in info["scenes"].values()), 1)
        with open(json_path, "w") as f:
            json.dump(info, f, indent=1)
            f.write("\n")
    print(f"rendered {len(names)} scenes in {total:.1f} s; wrote {REF_DIR}", file=sys.stderr)


if __name__ == "__main__":
    main()
