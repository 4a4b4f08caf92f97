#!/usr/bin/env python3
"""Trace luch's ray files with Embree (through the `embreex` bindings) for a peer comparison.

Given a mesh (`--mesh M.npz`: `vertices` float32 (V, 3), `triangles` uint32 (T, 3)) and one or
more ray files (`--rays R.npy`: float32 (N, 8) = ox oy oz dx dy dz tmin tmax), this traces every
ray with Embree for closest hit and for occlusion, with the ROBUST scene flag off and on, and
prints the throughput (median of --runs timed runs after a warm-up that builds the BVH) and,
given luch's hits for the same rays (`--hits H.npz` with `t`, `prim`, `u`, `v`, or `occluded`),
how well the two agree. See README.md beside this file for conventions and caveats.

The first run creates a virtual environment (default /tmp/luch-peers-venv) with embreex and
numpy from PyPI and re-runs itself inside it.
"""

import argparse
import json
import os
import subprocess
import sys
import time

DEFAULT_VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
PACKAGES = ["embreex", "numpy"]


def ensure_venv(venv):
    """Re-exec inside `venv` (creating it and installing PACKAGES first) unless already there."""
    if os.path.realpath(sys.prefix) == os.path.realpath(venv):
        return
    py = os.path.join(venv, "bin", "python")
    if not os.path.exists(py):
        print(f"creating {venv} and installing {' '.join(PACKAGES)} ...", file=sys.stderr)
        subprocess.check_call([sys.executable, "-m", "venv", venv])
    probe = subprocess.run([py, "-c", "import embreex, numpy"], capture_output=True)
    if probe.returncode != 0:
        subprocess.check_call([py, "-m", "pip", "install", "--quiet", *PACKAGES])
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def fail(msg):
    print(f"embree.py: {msg}", file=sys.stderr)
    sys.exit(1)


def np_load(np, path, npz):
    """np.load with one-line errors; `npz` says whether an archive or a single array is wanted."""
    try:
        x = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as e:
        fail(f"{path}: cannot read: {e}")
    if hasattr(x, "files") != npz:
        fail(f"{path}: expected {'an .npz archive' if npz else 'an .npy array'}")
    return x


def load_mesh(np, path):
    with np_load(np, path, True) as z:
        for key in ("vertices", "triangles"):
            if key not in z.files:
                fail(f"{path}: missing array '{key}' (found {', '.join(z.files)})")
        v, t = z["vertices"], z["triangles"]
    if v.dtype != np.float32 or v.ndim != 2 or v.shape[1] != 3:
        fail(f"{path}: expected vertices float32 (V, 3), found {v.dtype.str} {v.shape}")
    if t.dtype != np.uint32 or t.ndim != 2 or t.shape[1] != 3:
        fail(f"{path}: expected triangles uint32 (T, 3), found {t.dtype.str} {t.shape}")
    if t.size and int(t.max()) >= len(v):
        fail(f"{path}: triangle index {int(t.max())} out of range for {len(v)} vertices")
    return np.ascontiguousarray(v), np.ascontiguousarray(t)


def load_rays(np, path):
    r = np_load(np, path, False)
    if r.dtype.kind != "f" or r.dtype.itemsize != 4 or r.ndim != 2 or r.shape[1] != 8:
        fail(f"{path}: expected float32 array of shape (N, 8), found {r.dtype.str} shape {r.shape}")
    r = r.astype(np.float32, copy=False)
    tmin, tmax = r[:, 6], r[:, 7]
    # embreex's run() fixes tnear = 0: start the ray at o + tmin·d instead (t' = t - tmin).
    org = np.ascontiguousarray(r[:, 0:3] + tmin[:, None] * r[:, 3:6])
    dirs = np.ascontiguousarray(r[:, 3:6])
    tfar = np.ascontiguousarray(tmax - tmin, dtype=np.float32)
    return org, dirs, tfar, tmin.copy()


def build_scene(rs, mc, verts, tris, robust):
    scene = rs.EmbreeScene(robust=robust)
    mc.TriangleMesh(scene, verts, tris)
    return scene


def trace(scene, org, dirs, tfar, query):
    """One Embree call over all rays; returns (prim int32, t', u, v) or the occluded mask."""
    if query == "closest":
        r = scene.run(org, dirs, dists=tfar.copy(), output=True)
        return r["primID"], r["tfar"], r["u"], r["v"]
    return scene.run(org, dirs, dists=tfar.copy(), query="OCCLUDED") >= 0


def chunks(n, k):
    step = -(-n // k)
    return [(i, min(n, i + step)) for i in range(0, n, step)]


def timed(np, scene, org, dirs, tfar, query, threads, runs, pool):
    """Median seconds of `runs` traces of all rays split into `threads` chunks."""
    parts = [(org[a:b], dirs[a:b], tfar[a:b]) for a, b in chunks(len(org), threads)]
    trace(scene, org[:4096], dirs[:4096], tfar[:4096], query)  # untimed: page in the BVH
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        if threads == 1:
            trace(scene, *parts[0], query)
        else:
            list(pool.map(lambda p: trace(scene, *p, query), parts))
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def gil_released(np, scene, threading):
    """Does embreex's run() let other Python threads run? Count iterations of a Python loop
    while a worker traces, against the same loop while the worker sleeps: a held GIL stops the
    loop for the whole call. Timing-independent, so it works on a busy machine."""
    n = 400_000
    org = np.tile(np.float32([[0.0, 0.0, 1e6]]), (n, 1))
    dirs = np.tile(np.float32([[0.0, 0.0, 1.0]]), (n, 1))

    def count(work):
        done = threading.Event()
        out = {}

        def worker():
            t0 = time.perf_counter()
            work()
            out["dt"] = time.perf_counter() - t0
            done.set()

        th = threading.Thread(target=worker)
        th.start()
        k = 0
        while not done.is_set():
            k += 1
        th.join()
        return k / max(out["dt"], 1e-9)

    busy = count(lambda: scene.run(org, dirs, output=True))
    idle = count(lambda: time.sleep(0.2))
    return busy > 0.2 * idle


# A shadow ray that ends on a surface (the renderer's segment to a point sampled on a light)
# has its nearest hit at t = tmax up to rounding; whether that hit counts as inside [tmin, tmax)
# is a tie, not a disagreement. Tolerance relative to tmax: the largest |t - tmax| / tmax seen on
# the shadow batches (spaceship, bunny room) was 8.1e-5, from the light's own triangles.
END_TIE_REL = 1e-4


def compare_closest(np, hits, prim, t, u, v, tmin):
    """Agreement with luch's closest hits. Misses: prim == 0xFFFFFFFF (luch u32::MAX, Embree -1)."""
    ours = hits["prim"].astype(np.uint32)
    theirs = prim.astype(np.int64).astype(np.uint32)
    same = ours == theirs
    hit = same & (theirs != 0xFFFFFFFF)
    t_e = t.astype(np.float64) + tmin  # back to luch's t, from the original origin
    t_l = hits["t"].astype(np.float64)
    rel = np.abs(t_e[hit] - t_l[hit]) / np.maximum(np.abs(t_l[hit]), 1e-30)
    out = {
        "rays": int(len(ours)),
        "same_prim": float(same.mean()) if len(ours) else 1.0,
        "hit_by_luch_only": int(((ours != 0xFFFFFFFF) & (theirs == 0xFFFFFFFF)).sum()),
        "hit_by_embree_only": int(((ours == 0xFFFFFFFF) & (theirs != 0xFFFFFFFF)).sum()),
        "max_rel_t_diff": float(rel.max()) if rel.size else 0.0,
    }
    # Different triangles at the same distance (a shared edge or vertex, coplanar overlap) are
    # ties; a real disagreement is a different distance (or a hit against a miss).
    diff = ~same
    both = diff & (ours != 0xFFFFFFFF) & (theirs != 0xFFFFFFFF)
    tie = both & (np.abs(t_e - t_l) <= END_TIE_REL * np.maximum(np.abs(t_l), 1e-30))
    out["t_ties"] = int(tie.sum())
    out["real_disagreements"] = int((diff & ~tie).sum())
    if "u" in hits and "v" in hits:
        du = np.abs(hits["u"][hit] - u[hit])
        dv = np.abs(hits["v"][hit] - v[hit])
        out["max_uv_diff"] = float(max(du.max(), dv.max())) if du.size else 0.0
    return out




def compare_occluded(np, hits, occ, nearest_t=None, tmax=None):
    """Agreement of occlusion; `nearest_t` (Embree's closest hit along each whole ray, in luch's
    t) classifies each disagreement as a tie at the segment's end or a real one."""
    ours = hits["occluded"].astype(bool)
    differ = ours != occ
    out = {
        "rays": int(len(ours)),
        "same_occluded": float((~differ).mean()) if len(ours) else 1.0,
        "occluded_by_luch_only": int((ours & ~occ).sum()),
        "occluded_by_embree_only": int((~ours & occ).sum()),
    }
    if nearest_t is not None:
        idx = np.where(differ)[0]
        tm = tmax[idx].astype(np.float64)
        tie = np.abs(nearest_t[idx] - tm) <= END_TIE_REL * np.maximum(np.abs(tm), 1e-30)
        out["end_ties"] = int(tie.sum())
        out["real_disagreements"] = int((~tie).sum())
    return out


def run(args):
    import threading
    from concurrent.futures import ThreadPoolExecutor

    import numpy as np
    from embreex import mesh_construction as mc
    from embreex import rtcore_scene as rs

    if args.hits and len(args.hits) != len(args.rays):
        fail(f"--hits given {len(args.hits)} times for {len(args.rays)} --rays files")
    verts, tris = load_mesh(np, args.mesh)
    report = {
        "peer": "embree",
        "embreex": __import__("embreex").__version__,
        "mesh": args.mesh,
        "triangles": int(len(tris)),
        "runs": args.runs,
        "results": [],
    }
    scenes = {}
    for robust in (False, True):
        t0 = time.perf_counter()
        scenes[robust] = build_scene(rs, mc, verts, tris, robust)
        # Warm-up: the first run() commits the scene, i.e. builds the BVH.
        scenes[robust].run(np.zeros((1, 3), np.float32), np.float32([[0, 0, 1]]))
        report[f"build_seconds_robust_{'on' if robust else 'off'}"] = time.perf_counter() - t0
    report["gil_released"] = bool(gil_released(np, scenes[False], threading))
    thread_counts = [1, 2] if report["gil_released"] else [1]
    pool = ThreadPoolExecutor(max(thread_counts))
    for i, rays_path in enumerate(args.rays):
        org, dirs, tfar, tmin = load_rays(np, rays_path)
        hits = None
        if args.hits:
            with np_load(np, args.hits[i], True) as z:
                hits = {k: z[k] for k in z.files}
                for k, a in hits.items():
                    if len(a) != len(org):
                        fail(f"{args.hits[i]}: '{k}' has {len(a)} entries for {len(org)} rays")
        for robust in (False, True):
            scene = scenes[robust]
            for query in ("closest", "occluded"):
                row = {
                    "rays_file": rays_path,
                    "rays": int(len(org)),
                    "query": query,
                    "robust": robust,
                }
                for th in thread_counts:
                    sec = timed(np, scene, org, dirs, tfar, query, th, args.runs, pool)
                    row[f"mrays_per_s_{th}t"] = len(org) / sec / 1e6 if sec > 0 else float("inf")
                res = trace(scene, org, dirs, tfar, query)
                if query == "closest":
                    prim, t, u, v = res
                    row["hit_fraction"] = float((prim >= 0).mean()) if len(prim) else 0.0
                    if hits is not None and "prim" in hits and "t" in hits:
                        row["agreement"] = compare_closest(np, hits, prim, t, u, v, tmin)
                else:
                    row["hit_fraction"] = float(res.mean()) if len(res) else 0.0
                    if hits is not None and "occluded" in hits:
                        far = np.full(len(org), np.float32(3.0e38))
                        p, t_near, _, _ = trace(scene, org, dirs, far, "closest")
                        t_near = np.where(p >= 0, t_near.astype(np.float64) + tmin, np.inf)
                        row["agreement"] = compare_occluded(
                            np, hits, res, t_near, tfar.astype(np.float64) + tmin)
                report["results"].append(row)
    pool.shutdown()
    return report


def print_table(rep):
    print(f"Embree (embreex {rep['embreex']}) on {rep['mesh']}: {rep['triangles']} triangles, "
          f"median of {rep['runs']} runs")
    print(f"BVH build (incl. commit): robust off {rep['build_seconds_robust_off']:.3f} s, "
          f"on {rep['build_seconds_robust_on']:.3f} s")
    gil = "released: 2-thread figures are 2 chunks in a thread pool" if rep["gil_released"] \
        else "HELD by run(): 1-thread figures only"
    print(f"GIL during run(): {gil}")
    head = f"{'rays file':<28} {'query':<9} {'robust':<6} {'hit %':>7} {'Mrays/s 1t':>11}"
    if rep["gil_released"]:
        head += f" {'Mrays/s 2t':>11}"
    head += "  agreement with luch"
    print(head)
    for r in rep["results"]:
        line = (f"{os.path.basename(r['rays_file']):<28} {r['query']:<9} "
                f"{'on' if r['robust'] else 'off':<6} {100 * r['hit_fraction']:>7.2f} "
                f"{r['mrays_per_s_1t']:>11.3f}")
        if rep["gil_released"]:
            line += f" {r['mrays_per_s_2t']:>11.3f}"
        a = r.get("agreement")
        if a is None:
            line += "  -"
        elif r["query"] == "closest":
            line += (f"  same prim {100 * a['same_prim']:.4f}%, max rel dt {a['max_rel_t_diff']:.2e}"
                     f" (luch-only hits {a['hit_by_luch_only']}, embree-only {a['hit_by_embree_only']})")
            if "t_ties" in a:
                line += (f"; other prim: {a['t_ties']} ties in t (<= {END_TIE_REL:g} t),"
                         f" {a['real_disagreements']} real")
            if "max_uv_diff" in a:
                line += f", max |du|,|dv| {a['max_uv_diff']:.2e}"
        else:
            line += (f"  same {100 * a['same_occluded']:.4f}% (luch-only {a['occluded_by_luch_only']},"
                     f" embree-only {a['occluded_by_embree_only']})")
            if "end_ties" in a:
                line += (f"; of the differences {a['end_ties']} are ties at the segment end"
                         f" (|t - tmax| <= {END_TIE_REL:g} tmax), {a['real_disagreements']} real")
        print(line)


def self_test(directory):
    """Write a tiny mesh, rays with known answers and matching 'luch' hits, run the comparison
    end to end, and check every figure. Exit 0 only if all checks pass."""
    import numpy as np

    os.makedirs(directory, exist_ok=True)
    # A 4x4 grid of unit squares at z = 0, two triangles each (32 triangles).
    n = 4
    xs = np.arange(n + 1, dtype=np.float32)
    gx, gy = np.meshgrid(xs, xs)
    verts = np.stack([gx.ravel(), gy.ravel(), np.zeros(gx.size, np.float32)], 1).astype(np.float32)
    tris = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            tris += [[a, a + 1, a + n + 2], [a, a + n + 2, a + n + 1]]
    tris = np.array(tris, np.uint32)
    mesh = os.path.join(directory, "mesh.npz")
    np.savez(mesh, vertices=verts, triangles=tris)

    rng = np.random.default_rng(5)
    m = 2000
    # Targets strictly inside a triangle (away from edges): pick a square and a triangle.
    sq = rng.integers(0, n * n, m)
    lower = rng.integers(0, 2, m)  # 0: triangle (a, a+1, a+n+2), below the diagonal y = x
    s, r = rng.uniform(0.1, 0.9, m), rng.uniform(0.05, 0.95, m)
    lx = np.where(lower == 0, np.maximum(s, r), np.minimum(s, r))
    ly = np.where(lower == 0, np.minimum(s, r), np.maximum(s, r))
    keep = np.abs(lx - ly) > 0.02
    sq, lower, lx, ly = sq[keep], lower[keep], lx[keep], ly[keep]
    m = len(sq)
    px = (sq % n) + lx
    py = (sq // n) + ly
    height = rng.uniform(1.0, 5.0, m)
    org = np.stack([px, py, height], 1)
    d = np.tile([[0.0, 0.0, -1.0]], (m, 1))
    tmin = np.where(rng.random(m) < 0.5, 0.0, 0.5 * height)  # half start part-way down
    tmax = np.where(rng.random(m) < 0.2, 0.5 * height + 0.25, np.inf)  # some stop short
    tmax = np.maximum(tmax, tmin)
    rays = np.concatenate([org, d, tmin[:, None], tmax[:, None]], 1).astype(np.float32)
    rays_path = os.path.join(directory, "rays.npy")
    np.save(rays_path, rays)

    hit = tmax >= height
    prim = np.where(hit, 2 * sq + lower, 0xFFFFFFFF).astype(np.uint32)
    t = np.where(hit, height, np.inf).astype(np.float32)
    # Embree's barycentrics: point = (1-u-v)·p0 + u·p1 + v·p2.
    u = np.where(lower == 0, lx - ly, lx).astype(np.float32)
    v = np.where(lower == 0, ly, ly - lx).astype(np.float32)
    hits_path = os.path.join(directory, "hits.npz")
    np.savez(hits_path, t=t, prim=prim, u=np.where(hit, u, 0), v=np.where(hit, v, 0))
    occ_path = os.path.join(directory, "occ.npz")
    np.savez(occ_path, occluded=hit.astype(np.uint8))

    out = subprocess.run(
        [sys.executable, os.path.abspath(__file__), "--mesh", mesh, "--rays", rays_path,
         "--rays", rays_path, "--hits", hits_path, "--hits", occ_path, "--runs", "2", "--json"],
        capture_output=True, text=True)
    if out.returncode != 0:
        fail(f"self-test run failed:\n{out.stderr}")
    rep = json.loads(out.stdout)
    checks = 0
    for row in rep["results"]:
        a = row.get("agreement")
        if row["query"] == "closest" and "same_prim" in (a or {}):
            assert a["same_prim"] == 1.0, row
            # f32 ray setup: origin shift o + tmin·d and Embree's t' both round (a few ulps).
            assert a["max_rel_t_diff"] < 1e-5, row
            assert a["max_uv_diff"] < 1e-5, row
            checks += 1
        elif row["query"] == "occluded" and "same_occluded" in (a or {}):
            assert a["same_occluded"] == 1.0, row
            checks += 1
        assert row["mrays_per_s_1t"] > 0, row
        expect = float(hit.mean())
        assert abs(row["hit_fraction"] - expect) < 1e-12, (row, expect)
    assert checks == 4, f"expected 4 compared rows (2 queries x 2 robust), got {checks}"
    print(f"self-test passed: {m} rays, {len(tris)} triangles, "
          f"{100 * hit.mean():.1f}% hits, GIL released: {rep['gil_released']}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--mesh", help="mesh .npz: vertices float32 (V,3), triangles uint32 (T,3)")
    p.add_argument("--rays", action="append", default=[], help="rays .npy float32 (N,8); repeatable")
    p.add_argument("--hits", action="append", default=[],
                   help="luch's hits .npz for the matching --rays (t, prim, u, v or occluded)")
    p.add_argument("--runs", type=int, default=5, help="timed runs per figure (median)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--venv", default=DEFAULT_VENV, help=f"virtual environment (default {DEFAULT_VENV})")
    p.add_argument("--self-test", metavar="DIR", help="end-to-end test on synthetic data in DIR")
    args = p.parse_args()
    ensure_venv(args.venv)
    if args.self_test:
        self_test(args.self_test)
        return
    if not args.mesh or not args.rays:
        p.error("--mesh and at least one --rays are required (or --self-test DIR)")
    if args.runs < 1:
        p.error("--runs must be at least 1")
    rep = run(args)
    if args.json:
        json.dump(rep, sys.stdout, indent=2)
        print()
    else:
        print_table(rep)


if __name__ == "__main__":
    main()
