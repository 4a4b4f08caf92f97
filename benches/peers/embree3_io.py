#!/usr/bin/env python3
"""Driver for the Embree 3 peer (embree3.c): converts luch's .npz/.npy files to the raw
little-endian files the C program reads, runs it, and has a self-test on synthetic data.

Python standard library only (zipfile, struct, array): no numpy needed. Run it through
embree3.sh, which installs libembree-dev and compiles embree3.c first and passes the binary
as --bin. Options after the ones below are passed to the C program unchanged (--runs,
--build-runs, --threads, --robust, --query, --variants, --stream-chunk, --json).
"""

import argparse
import array
import ast
import json
import os
import random
import shutil
import struct
import subprocess
import sys
import tempfile
import zipfile


def fail(msg):
    print(f"embree3: {msg}", file=sys.stderr)
    sys.exit(1)


# ------------------------------------------------------------------ .npy / .npz, stdlib only

def parse_npy(data, where):
    """(descr, shape, payload bytes) of one .npy file's bytes (format versions 1-3)."""
    if data[:6] != b"\x93NUMPY":
        fail(f"{where}: not an .npy file")
    major = data[6]
    if major == 1:
        (hlen,), start = struct.unpack_from("<H", data, 8), 10
    else:
        (hlen,), start = struct.unpack_from("<I", data, 8), 12
    header = ast.literal_eval(data[start:start + hlen].decode("latin1"))
    if header.get("fortran_order"):
        fail(f"{where}: Fortran-order arrays are not supported")
    return header["descr"], tuple(header["shape"]), memoryview(data)[start + hlen:]


def npy_bytes(descr, shape, payload):
    """An .npy (version 1.0) file's bytes; the header is padded so the data is 64-byte aligned."""
    head = "{'descr': '%s', 'fortran_order': False, 'shape': %s, }" % (descr, repr(tuple(shape)))
    pad = 64 - (10 + len(head) + 1) % 64
    head = head + " " * (pad % 64) + "\n"
    return b"\x93NUMPY\x01\x00" + struct.pack("<H", len(head)) + head.encode("latin1") + payload


def read_npz(path):
    try:
        with zipfile.ZipFile(path) as z:
            return {n[:-4] if n.endswith(".npy") else n: parse_npy(z.read(n), f"{path}:{n}")
                    for n in z.namelist()}
    except (OSError, zipfile.BadZipFile) as e:
        fail(f"{path}: cannot read: {e}")


def write_npz(path, arrays):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as z:
        for name, (descr, shape, payload) in arrays.items():
            z.writestr(name + ".npy", npy_bytes(descr, shape, payload))


def raw(arr, want, where, out, cols=None):
    """Write one array's payload to `out` as little-endian `want` ('f4', 'u4' or 'u1');
    returns its row count. Same-kind wider or narrower ints are converted, floats only f4."""
    descr, shape, payload = arr
    if cols is not None and (len(shape) != 2 or shape[1] != cols):
        fail(f"{where}: expected shape (N, {cols}), found {shape}")
    if cols is None and len(shape) != 1:
        fail(f"{where}: expected shape (N,), found {shape}")
    kind, size = descr[1], int(descr[2:])
    if descr[0] == ">":
        fail(f"{where}: big-endian arrays are not supported")
    if want == "f4" and descr[1:] != "f4":
        fail(f"{where}: expected float32, found {descr}")
    if want == "u4" and kind not in "ui":
        fail(f"{where}: expected an integer array, found {descr}")
    if want == "u1" and kind not in "uib":
        fail(f"{where}: expected a u8/bool array, found {descr}")
    n = shape[0]
    if descr[1:] == want or (want == "u1" and size == 1):
        data = bytes(payload)
    else:
        codes = {("u", 1): "B", ("i", 1): "b", ("u", 2): "H", ("i", 2): "h", ("u", 4): "I",
                 ("i", 4): "i", ("u", 8): "Q", ("i", 8): "q"}
        src = array.array(codes[(kind, size)])
        src.frombytes(bytes(payload))
        if want == "u1":
            dst = array.array("B", (1 if x else 0 for x in src))
        else:
            dst = array.array("I", (x & 0xFFFFFFFF for x in src))
        data = dst.tobytes()
    with open(out, "wb") as f:
        f.write(data)
    return n


# ------------------------------------------------------------------ the comparison

def run(args, passthrough, capture=False):
    if args.hits and len(args.hits) != len(args.rays):
        fail(f"--hits given {len(args.hits)} times for {len(args.rays)} --rays files")
    work = tempfile.mkdtemp(prefix="luch-embree3-")
    try:
        mesh = read_npz(args.mesh)
        for key in ("vertices", "triangles"):
            if key not in mesh:
                fail(f"{args.mesh}: missing array '{key}' (found {', '.join(mesh)})")
        cmd = [args.bin,
               "--verts", os.path.join(work, "v.f32"), "--tris", os.path.join(work, "t.u32")]
        raw(mesh["vertices"], "f4", f"{args.mesh}:vertices", cmd[2], cols=3)
        raw(mesh["triangles"], "u4", f"{args.mesh}:triangles", cmd[4], cols=3)
        for i, rays_path in enumerate(args.rays):
            name = os.path.splitext(os.path.basename(rays_path))[0]
            if any(name == os.path.splitext(os.path.basename(r))[0] for r in args.rays[:i]):
                name += f"#{i + 1}"
            try:
                with open(rays_path, "rb") as f:
                    arr = parse_npy(f.read(), rays_path)
            except OSError as e:
                fail(f"{rays_path}: cannot read: {e}")
            rp = os.path.join(work, f"r{i}.f32")
            n = raw(arr, "f4", rays_path, rp, cols=8)
            cmd += ["--batch", name, rp, rays_path]
            if args.hits:
                hits = read_npz(args.hits[i])
                for key, want, opt in (("prim", "u4", "--hits-prim"), ("t", "f4", "--hits-t"),
                                       ("u", "f4", "--hits-u"), ("v", "f4", "--hits-v"),
                                       ("occluded", "u1", "--hits-occ")):
                    if key in hits:
                        hp = os.path.join(work, f"h{i}.{key}")
                        if raw(hits[key], want, f"{args.hits[i]}:{key}", hp) != n:
                            fail(f"{args.hits[i]}: '{key}' has a different length from {rays_path}")
                        cmd += [opt, hp]
        cmd += passthrough
        out = subprocess.run(cmd, capture_output=capture, text=True)
        if out.returncode != 0:
            fail(f"{args.bin} failed ({out.returncode})" + (f":\n{out.stderr}" if capture else ""))
        return out.stdout
    finally:
        shutil.rmtree(work, ignore_errors=True)


# ------------------------------------------------------------------ self-test

def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def self_test(args, directory):
    """A 4x4 grid of unit squares at z = 0 (32 triangles) and downward rays with known answers,
    written as luch's files; every Embree variant must agree with them exactly."""
    os.makedirs(directory, exist_ok=True)
    n = 4
    verts = array.array("f")
    for j in range(n + 1):
        for i in range(n + 1):
            verts.extend([i, j, 0.0])
    tris = array.array("I")
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            tris.extend([a, a + 1, a + n + 2, a, a + n + 2, a + n + 1])
    mesh = os.path.join(directory, "mesh.npz")
    write_npz(mesh, {"vertices": ("<f4", (len(verts) // 3, 3), verts.tobytes()),
                     "triangles": ("<u4", (len(tris) // 3, 3), tris.tobytes())})

    rng = random.Random(5)
    rays, prim, t, u, v, occ = array.array("f"), array.array("I"), array.array("f"), \
        array.array("f"), array.array("f"), array.array("B")
    m = 0
    # 2,003 rays: not a multiple of 4, 8 or 16, so every packet width has a masked tail.
    while m < 2003:
        sq, lower = rng.randrange(n * n), rng.randrange(2)
        s, r = rng.uniform(0.1, 0.9), rng.uniform(0.05, 0.95)
        lx, ly = (max(s, r), min(s, r)) if lower == 0 else (min(s, r), max(s, r))
        if abs(lx - ly) <= 0.02:  # keep away from the diagonal edge
            continue
        px, py, h = sq % n + lx, sq // n + ly, rng.uniform(1.0, 5.0)
        kind = rng.random()
        tmin, tmax = 0.0, float("inf")
        if kind < 0.3:
            tmin = 0.5 * h  # starts part-way down: still hits
        elif kind < 0.45:
            tmax = 0.5 * h + 0.25  # stops short: misses
        elif kind < 0.6:
            tmin = h + 0.5  # starts below the surface: misses (tnear is honoured, no shift)
        elif kind < 0.7:
            px += n + 1  # beside the grid: misses
        tmin, tmax = f32(tmin), f32(tmax) if tmax != float("inf") else tmax
        hit = kind >= 0.7 or kind < 0.3
        rays.extend([px, py, h, 0.0, 0.0, -1.0, tmin, tmax])
        prim.append(2 * sq + lower if hit else 0xFFFFFFFF)
        t.append(f32(h) if hit else float("inf"))
        # Embree's barycentrics: point = (1-u-v)·p0 + u·p1 + v·p2.
        u.append((lx - ly if lower == 0 else lx) if hit else 0.0)
        v.append((ly if lower == 0 else ly - lx) if hit else 0.0)
        occ.append(1 if hit else 0)
        m += 1
    rays_path = os.path.join(directory, "rays.npy")
    with open(rays_path, "wb") as f:
        f.write(npy_bytes("<f4", (m, 8), rays.tobytes()))
    hits_path = os.path.join(directory, "hits.npz")
    write_npz(hits_path, {"t": ("<f4", (m,), t.tobytes()), "prim": ("<u4", (m,), prim.tobytes()),
                          "u": ("<f4", (m,), u.tobytes()), "v": ("<f4", (m,), v.tobytes())})
    # luch writes closest hits and occlusion to separate files; a file with both also works.
    both_path = os.path.join(directory, "hits_and_occ.npz")
    write_npz(both_path, {"t": ("<f4", (m,), t.tobytes()), "prim": ("<u4", (m,), prim.tobytes()),
                          "occluded": ("|u1", (m,), occ.tobytes())})

    args.mesh, args.rays, args.hits = mesh, [rays_path, rays_path], [hits_path, both_path]
    rep = json.loads(run(args, ["--runs", "2", "--build-runs", "1", "--stream-chunk", "100",
                                "--json"], capture=True))
    expect = sum(occ) / m
    rows = 0
    for row in rep["results"]:
        a = row.get("agreement")
        assert abs(row["hit_fraction"] - expect) < 1e-12, (row, expect)
        assert row["differs_from_single"] in (0, -1), row
        assert row["mrays_per_s_1t"] > 0 and row["mrays_per_s_2t"] > 0, row
        if a and "same_prim" in a:
            assert a["same_prim"] == 1.0 and a["real_disagreements"] == 0, row
            assert a["max_rel_t_diff"] < 1e-6, row  # no origin shift: t is Embree's own
            if row["batch"] == "rays":  # the file with u, v
                assert a["max_uv_diff"] < 1e-5, row
        elif a:
            assert a["same_occluded"] == 1.0 and a["real_disagreements"] == 0, row
        rows += 1
    # 2 batches x 2 queries x 2 robust settings x 6 variants; the first batch's hits have no
    # occlusion answers, so 12 of its rows are not compared.
    compared = sum(1 for r in rep["results"] if r.get("agreement"))
    assert rows == 48 and compared == 36, (rows, compared)
    for b in rep["builds"]:
        assert b["seconds_median"] > 0 and b["bytes"] > 0, b
    print(f"self-test passed: {m} rays, {len(tris) // 3} triangles, {100 * expect:.1f}% hits; "
          f"every variant (single, 4/8/16 packets, incoherent and coherent streams, robust off "
          f"and on, 1 and 2 threads) gives the expected triangle, t, u, v and occlusion answer for every ray (Embree {rep['embree_version']})")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bin", required=True, help="the compiled embree3.c")
    p.add_argument("--mesh", help="mesh .npz: vertices float32 (V,3), triangles uint32 (T,3)")
    p.add_argument("--rays", action="append", default=[], help="rays .npy float32 (N,8); repeatable")
    p.add_argument("--hits", action="append", default=[],
                   help="luch's hits .npz for the matching --rays (t, prim, u, v or occluded)")
    p.add_argument("--self-test", metavar="DIR", help="end-to-end test on synthetic data in DIR")
    args, passthrough = p.parse_known_args()
    if args.self_test:
        self_test(args, args.self_test)
        return
    if not args.mesh or not args.rays:
        p.error("--mesh and at least one --rays are required (or --self-test DIR)")
    run(args, passthrough)


if __name__ == "__main__":
    main()
