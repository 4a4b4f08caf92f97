#!/usr/bin/env python3
"""The table of benches/peers/luxcore_vs_luch.sh: MSE of every image against the mean of the
two path-traced references (whole image and the window of docs/converge.md: caustic
66,48,26,10, gap 0,0,128,30), less the reference's own expected MSE (MSE(A, B)/4, as
region_mse.py prints it), and the time LuxCore would need to reach luch BDPT's error, as a
ratio to BDPT's time, assuming MSE less the reference's part falls as 1/render time (checked
in the table by LuxCore's two budgets). Run in the Mitsuba venv (reads EXR with mi.Bitmap).

    python benches/peers/luxcore_vs_luch_table.py OUTDIR/times.tsv
"""
import csv
import os
import sys

_here = os.path.dirname(os.path.abspath(__file__))
sys.path = [p for p in sys.path if os.path.abspath(p or ".") != _here]
import mitsuba as mi  # noqa: E402
import numpy as np  # noqa: E402

WINDOWS = {"caustic": (66, 48, 26, 10), "gap": (0, 0, 128, 30)}
REFS = "/tmp/cau/{}_ref128_s101.exr,/tmp/cau/{}_ref128_s102.exr"


def rd(p):
    return np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]


def main():
    mi.set_variant("scalar_rgb")
    rows = list(csv.DictReader(open(sys.argv[1]), delimiter="\t"))
    refs_tmpl = os.environ.get("LUCH_LUXCORE_REFS", REFS)
    print("| scene | renderer | run | seed | start-up user s | render user s | image mean "
          "(ref) | window mean (ref) | whole MSE − ref's | window MSE − ref's |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    res = {}
    for scene in ("caustic", "gap"):
        a, b = (rd(p) for p in refs_tmpl.format(scene, scene).split(","))
        ref = (a + b) / 2
        x, y, w, h = WINDOWS[scene]
        win = (slice(y, y + h), slice(x, x + w))
        own_whole = np.mean((a - b) ** 2) / 4
        own_win = np.mean((a - b)[win] ** 2) / 4
        print(f"| {scene} | reference (mean of 2) | its own MSE | | | | {ref.mean():.4f} | "
              f"{ref[win].mean():.4f} | {own_whole:.3e} | {own_win:.3e} |")
        for r in rows:
            if r["scene"] != scene:
                continue
            img = rd(r["image"])
            ew = np.mean((img - ref) ** 2) - own_whole
            en = np.mean((img[win] - ref[win]) ** 2) - own_win
            t0, t1 = float(r["startup_user_s"]), float(r["render_user_s"])
            res.setdefault(scene, []).append((r["renderer"], r["run"], t0, t1, ew, en))
            extra = ""
            if scene == "caustic":
                # pixel (27, 25): the lamp's reflection in the sphere, see docs/converge.md
                m = np.ones(ref.shape[:2], bool)
                m[25, 27] = False
                eg = np.mean(((img - ref) ** 2)[m]) - np.mean(((a - b) ** 2)[m]) / 4
                extra = f" (without pixel (27, 25): {eg:.3e}; that pixel {img[25, 27].mean():.1f})"
            print(f"| {scene} | {r['renderer']} | {r['run']} | {r['seed']} | {t0:.2f} | "
                  f"{t1:.2f} | {img.mean():.4f} | {img[win].mean():.4f} | {ew:.3e}{extra} | "
                  f"{en:.3e} |")
    print()
    print("Time for LuxCore to reach luch BDPT's error (mean over seeds of each run), as a "
          "ratio to BDPT's user time; 'render' leaves LuxCore's start-up out, 'all' counts it:")
    print()
    print("| scene | LuxCore run | whole: render | whole: all | window: render | window: all |")
    print("| --- | --- | --- | --- | --- | --- |")
    for scene, lst in res.items():
        def mean_of(renderer, run):
            sel = [v for v in lst if v[0] == renderer and v[1] == run]
            return tuple(np.mean([v[i] for v in sel]) for i in range(2, 6))

        bt0, bt1, bw, bn = mean_of("luch", next(v[1] for v in lst if v[1].startswith("bdpt")))
        for run in dict.fromkeys(v[1] for v in lst if v[0] == "luxcore"):
            t0, t1, ew, en = mean_of("luxcore", run)
            cells = []
            for e, be in ((ew, bw), (en, bn)):
                t_eq = t1 * e / be  # render seconds to BDPT's error, MSE ~ 1/t
                cells += [f"{t_eq / bt1:.1f}", f"{(t_eq + t0) / bt1:.1f}"]
            print(f"| {scene} | {run} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
