#!/usr/bin/env python3
"""Write the leaf-heavy alpha-mask benchmark scene (issue 14, item 5) into a directory.

A "bush" of N alpha-cut leaf quads (default 4096, deterministic: an LCG seeds every position
and orientation) scattered in a ball of radius 1.2 above a floor, lit by a point light, seen
by a camera from the side. Writes into OUT (default /tmp/luch-leaves):

- leaves.obj: the quads (v, vt, f; each quad's (u, v) spans [0, 1]^2);
- leaf.png: a 64x64 grey mask, read raw: an ellipse with a notch (a leaf; 255 inside, 0
  outside, the edge anti-aliased over about three texels), 43 % opaque;
- leaves.toml: the masked scene (material `leaf`: diffuse, `opacity` = the mask);
- leaves-opaque.toml: the same scene without the mask (the price of the alpha test is
  leaves.toml against this one).

Nothing is committed but this script (docs/accel-sweep.md, "Alpha masks", has the numbers):

    python3 benches/scale/leaves.py [--n 4096] [--out /tmp/luch-leaves]
    target/release/luch bench /tmp/luch-leaves/leaves.toml
    target/release/luch bench /tmp/luch-leaves/leaves-opaque.toml
"""

import argparse
import math
import os
import struct
import zlib


def png_grey(width, height, rows):
    """An 8-bit grey PNG (no filter) from rows of byte values."""
    raw = b"".join(b"\x00" + bytes(r) for r in rows)

    def chunk(tag, data):
        c = struct.pack(">I", len(data)) + tag + data
        return c + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9))
            + chunk(b"IEND", b""))


def leaf_mask(n=64):
    """A leaf: the ellipse ((x-½)/0.48)² + ((y-½)/0.3)² < 1 minus a notch at its tip."""
    rows = []
    for j in range(n):
        row = []
        for i in range(n):
            x, y = (i + 0.5) / n, (j + 0.5) / n
            d = math.sqrt(((x - 0.5) / 0.48) ** 2 + ((y - 0.5) / 0.3) ** 2)
            a = min(max((1.0 - d) * n * 0.3 + 0.5, 0.0), 1.0)
            if x > 0.85 and abs(y - 0.5) < 0.08:
                a = 0.0
            row.append(int(round(255 * a)))
        rows.append(row)
    return rows


class Lcg:
    def __init__(self, seed):
        self.s = seed

    def next(self):
        self.s = (self.s * 6364136223846793005 + 1442695040888963407) % (1 << 64)
        return (self.s >> 11) / float(1 << 53)


def leaves_obj(n, seed=12345):
    rng = Lcg(seed)
    lines = ["# luch alpha-mask benchmark: %d leaf quads (benches/scale/leaves.py)" % n,
             "vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    faces = []
    for k in range(n):
        # A point in the ball of radius 1.2 around (0, 1.4, 0), by rejection.
        while True:
            p = [rng.next() * 2 - 1 for _ in range(3)]
            if sum(c * c for c in p) <= 1:
                break
        c = [1.2 * p[0], 1.4 + 1.2 * p[1], 1.2 * p[2]]
        # A random orientation: two orthonormal edge directions.
        th, ph, ro = rng.next() * math.tau, math.acos(2 * rng.next() - 1), rng.next() * math.tau
        nrm = [math.sin(ph) * math.cos(th), math.sin(ph) * math.sin(th), math.cos(ph)]
        a = [1, 0, 0] if abs(nrm[0]) < 0.9 else [0, 1, 0]
        t = [a[1] * nrm[2] - a[2] * nrm[1], a[2] * nrm[0] - a[0] * nrm[2],
             a[0] * nrm[1] - a[1] * nrm[0]]
        tl = math.sqrt(sum(x * x for x in t))
        t = [x / tl for x in t]
        b = [nrm[1] * t[2] - nrm[2] * t[1], nrm[2] * t[0] - nrm[0] * t[2],
             nrm[0] * t[1] - nrm[1] * t[0]]
        e1 = [math.cos(ro) * t[i] + math.sin(ro) * b[i] for i in range(3)]
        e2 = [-math.sin(ro) * t[i] + math.cos(ro) * b[i] for i in range(3)]
        hw, hh = 0.16, 0.1
        for (su, sv) in [(-1, -1), (1, -1), (1, 1), (-1, 1)]:
            q = [c[i] + su * hw * e1[i] + sv * hh * e2[i] for i in range(3)]
            lines.append("v %.6f %.6f %.6f" % tuple(q))
        v0 = 4 * k + 1
        faces.append("f %d/1 %d/2 %d/3" % (v0, v0 + 1, v0 + 2))
        faces.append("f %d/1 %d/3 %d/4" % (v0, v0 + 2, v0 + 3))
    return "\n".join(lines + faces) + "\n"


def scene(masked):
    opacity = ('opacity = { image = "leaf.png", raw = true }\n' if masked else "")
    return f"""# luch alpha-mask benchmark (benches/scale/leaves.py): {'' if masked else 'NOT '}masked
[camera]
eye = [0, 1.6, 5.5]
look_at = [0, 1.3, 0]
fov = 40

[film]
width = 320
height = 240
spp = 16

[integrator]
max_depth = 6

[background]
color = [0.6, 0.7, 0.9]

[materials.leaf]
type = "diffuse"
reflectance = [0.25, 0.55, 0.15]
two_sided = true
{opacity}
[materials.ground]
type = "diffuse"
reflectance = 0.5

[[shapes]]
type = "mesh"
file = "leaves.obj"
material = "leaf"
mtl = false

[[shapes]]
type = "quad"
material = "ground"
corner = [-6, 0, 6]
edge1 = [12, 0, 0]
edge2 = [0, 0, -12]

[[lights]]
type = "point"
position = [2, 6, 4]
intensity = [60, 60, 60]
"""


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=4096, help="leaf quads (default 4096)")
    p.add_argument("--out", default="/tmp/luch-leaves", help="directory to write")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    with open(os.path.join(a.out, "leaves.obj"), "w") as f:
        f.write(leaves_obj(a.n))
    with open(os.path.join(a.out, "leaf.png"), "wb") as f:
        f.write(png_grey(64, 64, leaf_mask()))
    for name, masked in [("leaves.toml", True), ("leaves-opaque.toml", False)]:
        with open(os.path.join(a.out, name), "w") as f:
            f.write(scene(masked))
    m = leaf_mask()
    cover = sum(sum(r) for r in m) / (255.0 * 64 * 64)
    print(f"{a.out}: {a.n} quads, mask coverage {cover:.3f}")


if __name__ == "__main__":
    main()
