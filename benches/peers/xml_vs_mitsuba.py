#!/usr/bin/env python3
"""luch and Mitsuba 3 (llvm_ad_rgb) on the same Mitsuba XML scene, interleaved: wall time and
relMSE against a reference, at the same spp, on this machine.

    python3 benches/peers/xml_vs_mitsuba.py --luch target/release/luch \
        --scene ../shared/data/scenes/spaceship/spaceship.xml \
        --mitsuba-scene ../shared/data/scenes/spaceship/spaceship-mitsuba3.xml \
        --ref ../shared/data/scenes/spaceship/ref/spaceship_ref.exr \
        --var ../shared/data/scenes/spaceship/ref/spaceship_var.npy --spp 64 --rounds 3

With `--luch-spp 16,24,32 --luch-arg=--sampler --luch-arg=sobol`, luch renders each count per
round and the time it needs to reach Mitsuba's median relMSE is interpolated (log-log) between
the counts that bracket it: the time-to-error ratio of issue 15.

Each round renders Mitsuba once (after a 1-spp warm-up render of the loaded scene, which
compiles its kernels: the JIT time is reported apart, as ../shared/PEERS.md asks) and luch once
(`luch render --stats`: its render wall time, scene loading excluded as Mitsuba's is), with
distinct seeds per round. relMSE = mean((img - ref)^2 / (ref^2 + 0.01)) minus the part the
reference's own noise explains (mean(var / (ref^2 + 0.01))). Prints a table and the medians;
`--json` writes them. Runs inside the peers venv (benches/peers/install-mitsuba.sh).
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"


def reexec_in_venv():
    py = os.path.join(VENV, "bin", "python")
    if os.path.realpath(sys.prefix) == os.path.realpath(VENV) or os.environ.get("LUCH_IN_VENV"):
        return
    if not os.path.exists(py):
        subprocess.check_call(["bash", os.path.join(HERE, "install-mitsuba.sh")])
    env = dict(os.environ, LUCH_IN_VENV="1", DRJIT_LIBLLVM_PATH=LLVM_PATH)
    os.execve(py, [py] + sys.argv, env)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--luch", required=True)
    ap.add_argument("--scene", required=True, help="the XML luch renders")
    ap.add_argument("--mitsuba-scene", help="the XML Mitsuba renders (default: --scene)")
    ap.add_argument("--ref", required=True)
    ap.add_argument("--var", required=True)
    ap.add_argument("--spp", type=int, default=64, help="Mitsuba's samples per pixel (and luch's)")
    ap.add_argument("--luch-spp", help="luch's sample counts, comma-separated (default: --spp); "
                    "with several, luch's time to Mitsuba's median relMSE is interpolated (log-log)")
    ap.add_argument("--luch-arg", action="append", default=[],
                    help="extra argument for luch render, repeatable (e.g. --luch-arg=--sampler "
                    "--luch-arg=sobol)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args()
    luch_spp = [int(x) for x in (a.luch_spp or str(a.spp)).split(",")]
    reexec_in_venv()
    # This folder holds mitsuba.py (the Cornell peer script): keep it from shadowing the package.
    sys.path[:] = [p for p in sys.path if os.path.abspath(p or ".") != HERE]
    import numpy as np
    import mitsuba as mi

    mi.set_variant("llvm_ad_rgb")
    mi.set_log_level(mi.LogLevel.Error)
    ref = np.array(mi.Bitmap(a.ref))[..., :3].astype(np.float64)
    var = np.load(a.var).astype(np.float64)
    den = ref * ref + 0.01
    ref_part = float(np.mean(var / den))

    def relmse(img):
        d = img[..., :3].astype(np.float64) - ref
        return float(np.mean(d * d / den)) - ref_part

    t0 = time.time()
    scene = mi.load_file(a.mitsuba_scene or a.scene)
    load_s = time.time() - t0
    t0 = time.time()
    mi.render(scene, spp=1, seed=0)
    jit_s = time.time() - t0
    rows = []
    tmp = tempfile.mkdtemp(prefix="luch-xml-vs-mi-")
    for r in range(a.rounds):
        t0 = time.time()
        img = np.array(mi.render(scene, spp=a.spp, seed=1000 + r))
        mi_s = time.time() - t0
        mi_e = relmse(img)
        for n in luch_spp:
            out = os.path.join(tmp, f"luch{r}_{n}.exr")
            stats = os.path.join(tmp, f"luch{r}_{n}.json")
            subprocess.check_call([a.luch, "render", a.scene, "--spp", str(n), "--seed", str(r + 1),
                                   "--threads", str(a.threads), "-o", out, "--stats", stats, "-q",
                                   *a.luch_arg])
            luch_s = json.load(open(stats))["wall_seconds"]
            luch_e = relmse(np.array(mi.Bitmap(out)))
            rows.append({"round": r, "luch_spp": n, "mitsuba_s": mi_s, "mitsuba_relmse": mi_e,
                         "luch_s": luch_s, "luch_relmse": luch_e})
            print(f"round {r}: Mitsuba {a.spp} spp {mi_s:7.2f} s relMSE {mi_e:.4e} | luch {n} spp "
                  f"{luch_s:7.2f} s relMSE {luch_e:.4e}", flush=True)
    med = lambda k, rs=rows: float(np.median([x[k] for x in rs]))
    per_n = {n: [x for x in rows if x["luch_spp"] == n] for n in luch_spp}
    summary = {
        "scene": a.scene, "spp": a.spp, "luch_spp": luch_spp, "luch_args": a.luch_arg,
        "rounds": a.rounds, "threads": a.threads, "mitsuba_load_s": load_s, "mitsuba_jit_s": jit_s,
        "median": {"mitsuba_s": med("mitsuba_s"), "mitsuba_relmse": med("mitsuba_relmse")},
        "luch_median": {str(n): {"luch_s": med("luch_s", rs), "luch_relmse": med("luch_relmse", rs)}
                        for n, rs in per_n.items()},
        "rounds_detail": rows,
    }
    ms, me = summary["median"]["mitsuba_s"], summary["median"]["mitsuba_relmse"]
    for n, d in summary["luch_median"].items():
        print(f"median: Mitsuba {a.spp} spp {ms:.2f} s / {me:.4e}; luch {n} spp {d['luch_s']:.2f} s / "
              f"{d['luch_relmse']:.4e}; efficiency (1/(relMSE*s)) ratio luch/Mitsuba "
              f"{me * ms / (d['luch_relmse'] * d['luch_s']):.3f}")
    pts = sorted((d["luch_s"], d["luch_relmse"]) for d in summary["luch_median"].values())
    t = None
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if e0 >= me >= e1 and e0 > 0 and e1 > 0:
            f = (np.log(me) - np.log(e0)) / (np.log(e1) - np.log(e0))
            t = float(np.exp(np.log(t0) + f * (np.log(t1) - np.log(t0))))
    if t is not None:
        summary["luch_time_to_mitsuba_error_s"] = t
        print(f"luch reaches Mitsuba's median relMSE {me:.4e} in {t:.2f} s: {ms / t:.2f}x faster")
    elif len(pts) > 1:
        print("luch's points do not bracket Mitsuba's median relMSE")
    if a.json:
        json.dump(summary, open(a.json, "w"), indent=1)


if __name__ == "__main__":
    main()
