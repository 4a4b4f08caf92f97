#!/usr/bin/env python3
"""Measure the terms of docs/distributed.md's cost model for one scene on this machine.

    python3 deploy/cost_model.py [--luch target/release/luch] [--scene scenes/cornell.toml]
        [--width 512 --height 512] [--spp 64] [--threads N] [--merge-parts 2,8,32] [--dir DIR]

Prints a Markdown table: t0 (process start + scene load + BVH build + film setup: a shard of
one sample of one pixel, `--crop 0,0,1,1`, the fastest of 3), r (render seconds per sample per
pixel per thread, from a one-process `--spp S` render's own wall time), B (bytes of one partial
film at W x H; it does not depend on the range), and the merge's time for N parts of one
sample each (`luch merge --stats` seconds, and per part). Then the N at which the fixed cost
N*t0 is 10 % of the render time, and the time to read N parts at a given filesystem bandwidth.
Needs only Python's standard library; writes its parts in --dir (default a temporary directory,
removed after), which needs (max N + 2) * B bytes.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def run(cmd):
    t = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True)
    dt = time.perf_counter() - t
    if r.returncode != 0:
        sys.exit(f"cost_model: {' '.join(cmd)} exited {r.returncode}:\n{r.stderr}")
    return dt


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--luch", default=str(REPO / "target/release/luch"))
    ap.add_argument("--scene", default=str(REPO / "scenes/cornell.toml"))
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--height", type=int, default=512)
    ap.add_argument("--spp", type=int, default=64, help="samples of the one-process render")
    ap.add_argument("--threads", type=int, default=os.cpu_count())
    ap.add_argument("--merge-parts", default="2,8,32", help="part counts to time the merge on")
    ap.add_argument("--bandwidth", type=float, default=500.0, help="shared filesystem MB/s")
    ap.add_argument("--dir", help="where to write parts (default: a temporary directory)")
    a = ap.parse_args()
    ns = sorted({int(x) for x in a.merge_parts.split(",")})
    size = ["--width", str(a.width), "--height", str(a.height)]
    common = [a.luch, "render", a.scene, *size, "--threads", str(a.threads), "-q"]

    with tempfile.TemporaryDirectory(prefix="luch-cost.", dir=a.dir) as tmp:
        d = Path(tmp)
        # t0: everything but the samples.
        t0 = min(run(common + ["--samples", "0:1", "--crop", "0,0,1,1", "--out", str(d / "t0.lpart")])
                 for _ in range(3))
        # r: the render's own wall time (stats), per sample per pixel per thread.
        stats = d / "one.json"
        wall = run(common + ["--spp", str(a.spp), "--stats", str(stats), "--out", str(d / "one.exr")])
        render_s = json.loads(stats.read_text())["wall_seconds"]
        r = render_s * a.threads / (a.width * a.height * a.spp)
        # B: one part at W x H.
        run(common + ["--samples", "0:1", "--out", str(d / "b.lpart")])
        b = (d / "b.lpart").stat().st_size
        # m: merge of N parts of one sample each.
        merges = []
        for n in ns:
            parts = []
            for i in range(n):
                p = d / f"m-{i:05d}.lpart"
                if not p.exists():
                    run(common + ["--shard", f"{i}/{max(ns)}", "--spp", str(max(ns)), "--out", str(p)])
                parts.append(str(p))
            ms = d / f"merge-{n}.json"
            mwall = run([a.luch, "merge", *parts, "--out", str(d / f"merge-{n}.lpart"), "--stats", str(ms), "-q",
                         "--allow-gaps"])
            m = json.loads(ms.read_text())["seconds"]
            merges.append((n, m, mwall))

    px = a.width * a.height
    print(f"luch cost model: {Path(a.scene).name} at {a.width}x{a.height}, {a.threads} threads, "
          f"on {os.cpu_count()} cores ({time.strftime('%Y-%m-%d')})\n")
    print("| term | value | how |")
    print("|---|---|---|")
    print(f"| t0, fixed cost per shard | {t0:.3f} s | fastest of 3: `luch render SCENE --samples 0:1 --crop 0,0,1,1 "
          f"--out t0.lpart` (process start, scene load, BVH build) |")
    print(f"| r, per sample per pixel per thread | {r * 1e9:.0f} ns | `luch render --spp {a.spp} --stats`: "
          f"wall_seconds {render_s:.3f} s x {a.threads} threads / ({px} px x {a.spp} spp); process {wall:.3f} s |")
    print(f"| B, bytes per partial film | {b:,} ({b / px:.1f} per pixel) | `stat -c %s` of a "
          f"{a.width}x{a.height} part |")
    for n, m, mwall in merges:
        print(f"| merge of {n} parts | {m:.3f} s ({m / n * 1e3:.1f} ms per part, {n * b / m / 1e6:.0f} MB/s); "
              f"process {mwall:.3f} s | `luch merge` {n} parts `--stats` seconds |")
    # Where the fixed cost is 10 % of the work, for this spp: N t0 = 0.1 * render time on one machine.
    one_machine = r * px * a.spp / a.threads
    n10 = 0.1 * one_machine / t0 if t0 > 0 else float("inf")
    print(f"\nAt {a.spp} spp one machine renders this in {one_machine:.2f} s; N shards add N x t0 = "
          f"{t0:.3f} N s of machine time, 10 % of the render at N = {n10:.1f} (scale with spp and pixels).")
    print(f"Reading N parts at {a.bandwidth:.0f} MB/s takes {b / a.bandwidth / 1e6:.3f} N s.")


if __name__ == "__main__":
    main()
