#!/usr/bin/env python3
"""The Markdown table of embree3_vs_luch.sh's results: per scene and ray kind, the median over
rounds of each round's figure (each a median of --runs 3), with the rounds' minimum beside it,
and the ratios best luch / best Embree 3 and best luch / Embree 3 single rays.

    python3 benches/peers/embree3_vs_luch_table.py [OUT]   (default /tmp/luch-embree3-vs)
"""

import csv
import glob
import json
import os
import statistics
import sys
from collections import defaultdict

OUT = sys.argv[1] if len(sys.argv) > 1 else "/tmp/luch-embree3-vs"
LUCH = [("single", "fast"), ("packet", "fast"), ("stream", "fast"), ("group", "fast"),
        ("auto", "fast"), ("auto", "watertight")]
EMBREE = ["single", "p4", "p8", "p16", "stream-inc", "stream-coh"]
KINDS = ["primary", "diffuse", "shadow"]

luch = defaultdict(list)
with open(os.path.join(OUT, "luch.csv")) as f:
    for row in csv.DictReader(f):
        if row["mrays"]:
            luch[(row["scene"], row["kind"], row["traversal"], row["test"])].append(float(row["mrays"]))

emb = defaultdict(list)
agree = {}
rays = {}
builds = defaultdict(list)
for path in sorted(glob.glob(os.path.join(OUT, "embree3-*.json"))):
    base = os.path.basename(path)[len("embree3-"):-len(".json")]
    scene, kind, _round = base.rsplit("-", 2)
    rep = json.load(open(path))
    for b in rep["builds"]:
        if not b["robust"]:
            builds[(scene, b["device_threads"])].append(b["seconds_median"])
            builds[(scene, "bytes")].append(b["bytes_per_triangle"])
    for r in rep["results"]:
        emb[(scene, kind, r["variant"])].append(r["mrays_per_s_2t"])
        rays[(scene, kind)] = r["rays"]
        if r["variant"] == "p16" and "agreement" in r:
            agree[(scene, kind)] = r["agreement"]

emb4 = defaultdict(list)
for path in sorted(glob.glob(os.path.join(OUT, "embree4-*.json"))):
    base = os.path.basename(path)[len("embree4-"):-len(".json")]
    scene, kind, _round = base.rsplit("-", 2)
    q = "occluded" if kind == "shadow" else "closest"
    for r in json.load(open(path))["results"]:
        if r["query"] == q and not r["robust"] and "mrays_per_s_2t" in r:
            emb4[(scene, kind)].append(r["mrays_per_s_2t"])


def fig(xs):
    return f"{statistics.median(xs):.2f} ({min(xs):.2f})" if xs else "–"


def med(xs):
    return statistics.median(xs) if xs else float("nan")


scenes = []
for (s, *_rest) in luch:
    if s not in scenes:
        scenes.append(s)
head = (["scene", "rays"] + [f"luch {t}" + (" wt" if test == "watertight" else "") for t, test in LUCH]
        + [f"E3 {v}" for v in EMBREE] + ["E4 single"] + ["best luch / best E3", "best luch / E3 single"])
print("| " + " | ".join(head) + " |")
print("| --- | --- |" + " ---: |" * (len(head) - 2))
for s in scenes:
    for k in KINDS:
        lv = [luch[(s, k, t, test)] for t, test in LUCH]
        ev = [emb[(s, k, v)] for v in EMBREE]
        best_l = max(med(x) for x in lv[:5] if x)
        best_e = max(med(x) for x in ev if x)
        cells = [s, f"{k} {rays.get((s, k), 0):,}"] + [fig(x) for x in lv] + [fig(x) for x in ev] + [fig(emb4[(s, k)])]
        cells += [f"**{best_l / best_e:.2f}×**", f"{best_l / med(ev[0]):.2f}×"]
        print("| " + " | ".join(cells) + " |")
print()
print("Agreement of Embree 3's 16-wide packets (robust off) with luch's auto/fast hits:")
for (s, k), a in sorted(agree.items()):
    if "same_prim" in a:
        print(f"- {s} {k}: same prim {100 * a['same_prim']:.4f} %, {a['t_ties']} ties in t, "
              f"{a['real_disagreements']} real, max rel dt {a['max_rel_t_diff']:.1e}")
    else:
        print(f"- {s} {k}: same occluded {100 * a['same_occluded']:.4f} %, {a['end_ties']} end ties, "
              f"{a['real_disagreements']} real")
print()
print("Embree 3 build (rtcCommitScene, robust off), median over the rounds' single builds:")
for s in scenes:
    b1, b2, by = builds.get((s, 1), []), builds.get((s, 2), []), builds.get((s, "bytes"), [])
    if b1:
        print(f"- {s}: 1 thread {med(b1):.3f} s, 2 threads {med(b2):.3f} s, "
              f"{med(by):.1f} bytes/triangle")
