#!/usr/bin/env python3
"""The textured OBJ+MTL scene of issue 14 (scenes/textured/) and its Mitsuba 3 reference.

`assets` (the default; standard library only, deterministic) writes into scenes/textured/:

- four OBJ files, each with `mtllib textured.mtl` and one `usemtl`: `floor.obj` (an 8 x 8
  quad at y = 0, vt 0..1), `bumpy.obj` and `metal.obj` (UV spheres of radius 0.75, 40 x 20
  segments, smooth `vn`, `vt` = (phi/2pi, 1 - theta/pi) in OBJ's v-up convention, a seam of
  duplicated vertices at u = 0/1), `fence.obj` (a 2.2 x 1.5 quad standing at z = 1.2 facing
  the camera);
- `textured.mtl`: `floor` diffuse with `map_Kd -s 2 2 textures/tiles.png` (sRGB); `bumpy`
  diffuse Kd (0.75, 0.35, 0.2) with `bump -bm 0.1 textures/height.png` (raw); `metal`
  illum 3, Kd 0, Ks (0.95, 0.75, 0.45), Ns 400 with `map_Ns textures/rough.png`: luch's rough
  conductor (Mitsuba's `none`: eta 0, k 1; Beckmann) of alpha = sqrt(2/(Ns t + 2)), t the
  texel's raw luminance; `fence` diffuse Kd (0.3, 0.55, 0.2) with `map_d textures/leaves.png`
  (a binary 0/255 lattice mask);
- `textures/*.png` (8-bit, written with zlib), `textures/rough_alpha.pfm` (Mitsuba only: the
  same alpha baked per texel in float32 exactly as luch bakes it, since Mitsuba's
  roughconductor takes alpha, not an exponent), `sky.hdr` (64 x 32 lat-long Radiance RGBE:
  sky gradient, brown ground, a 2 x 2 sun of (80, 70, 55), an orange patch);
- `textured.toml` (luch: the OBJ files, their MTL, `[background] map = "sky.hdr"`),
  `untextured.toml` (the same geometry and light with the MTL materials replaced by
  constants: the price of textures) and `textured.xml` (Mitsuba 3: the same OBJ files with
  the equivalent plugins: diffuse + bitmap, bumpmap, roughconductor beckmann `none` with a
  bitmap alpha, mask with a `nearest` bitmap opacity, envmap).

`reference` renders textured.xml with `llvm_ad_rgb` in `--passes` independent passes of
`--pass-spp` (default 64 x 1024 = 65,536 spp) and writes tests/data/textured/ref.exr (the mean),
ref_var.npy (float32 H x W x 3, variance of that mean) and ref.json (settings, timing, image
mean and its standard error). `check N` renders Mitsuba's own N-spp images (32 passes with
other seeds) and records their relMSE against the reference next to the value predicted from
the reference variance (tests/mitsuba_textured.rs uses the prediction).

Conventions (each checked: see scenes/textured/README.md): OBJ v is flipped (v -> 1 - v) by
both (Mitsuba's `flip_tex_coords` default, luch's), so the textures' row 0 is at v' = 0;
`-s` is Mitsuba's to_uv scale; `-bm` is bumpmap's `scale`; 8-bit colour maps are sRGB, height,
roughness and mask maps raw; the env map is Mitsuba's lat-long with no transform in both.
The mask: luch looks `map_d` up bilinearly, so its opacity is fractional in a one-texel band
at each 0/255 edge; Mitsuba's opacity bitmap is `nearest` (exactly 0 or 1). The bilinear ramp
is symmetric about the nearest edge, so the two agree on any pixel that holds the whole
band (opacity enters linearly in luch's stochastic test), and Mitsuba's fractional-opacity
discrepancy (tests/data/mitsuba/README.md, `mask_*`) cannot arise.

    python3 benches/peers/mitsuba_textured.py                       # assets (no Mitsuba)
    nice -n 10 python3 benches/peers/mitsuba_textured.py reference  # ~5 min on 2 cores
    python3 benches/peers/mitsuba_textured.py check 256             # Mitsuba at 256 spp
    python3 benches/peers/mitsuba_textured.py bench                 # BENCHMARKS.md rows (~2 min)
"""

import argparse
import datetime
import json
import math
import os
import struct
import subprocess
import sys
import time
import zlib

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
SCENE_DIR = os.path.join(REPO, "scenes", "textured")
REF_DIR = os.path.join(REPO, "tests", "data", "textured")
VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
VARIANT = "llvm_ad_rgb"
SEED_BASE = 9_000_000
CHECK_SEED_BASE = 9_500_000
WARMUP_SEED = 0xFFFFFFF0

WIDTH, HEIGHT = 128, 96
MAX_DEPTH = 6
CAMERA = {"eye": (0.0, 2.0, 6.0), "look_at": (0.0, 0.7, 0.0), "fov_y": 38.0}
SPHERE_R = 0.75
BUMPY_C = (-1.3, 0.75, -0.3)
METAL_C = (1.3, 0.75, -0.3)
SEGMENTS, RINGS = 40, 20
FENCE = {"x": (-1.1, 1.1), "y": (0.0, 1.5), "z": 1.2}

KD_BUMPY = (0.75, 0.35, 0.2)
KD_FENCE = (0.3, 0.55, 0.2)
KS_METAL = (0.95, 0.75, 0.45)
NS_METAL = 400.0
BUMP_SCALE = 0.1
FLOOR_UV_SCALE = 2.0
# luch's LUMINANCE weights (src/scene/image.rs) and alpha_of_exponent (src/scene/format/mtl.rs).
LUMINANCE = (0.212671, 0.715160, 0.072169)


# ---------------------------------------------------------------------------------------------
# Files


def png_bytes(width, height, channels, rows):
    """An 8-bit PNG (colour type 0 grey, 2 RGB); rows[y] = flat list of bytes, row 0 = top."""
    kind = {1: 0, 3: 2}[channels]
    raw = b"".join(b"\x00" + bytes(r) for r in rows)

    def chunk(tag, data):
        return (struct.pack(">I", len(data)) + tag + data
                + struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))
    return (b"\x89PNG\r\n\x1a\n"
            + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, kind, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


def rgbe(c):
    """Radiance RGBE of an RGB triple (Ward's shared exponent)."""
    m = max(c)
    if m < 1e-32:
        return bytes([0, 0, 0, 0])
    _, e = math.frexp(m)
    scale = 256.0 / 2.0 ** e
    return bytes([int(x * scale) for x in c] + [e + 128])


def hdr_bytes(rows):
    """A flat (uncompressed) Radiance .hdr, rows top to bottom."""
    h, w = len(rows), len(rows[0])
    out = [b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n", f"-Y {h} +X {w}\n".encode()]
    out += [rgbe(c) for row in rows for c in row]
    return b"".join(out)


def pfm_bytes(width, height, values):
    """A one-channel little-endian PFM ("Pf"); values[y][x] with row 0 = top. PFM stores the
    bottom row first."""
    head = f"Pf\n{width} {height}\n-1.0\n".encode()
    body = b"".join(struct.pack("<%df" % width, *values[y]) for y in reversed(range(height)))
    return head + body


def f32(x):
    return struct.unpack("<f", struct.pack("<f", x))[0]


def luch_alpha(byte):
    """luch's alpha for a raw grey texel: t = luminance of (v, v, v) in f32, then
    alpha_of_exponent(Ns * t) = sqrt(2 / (Ns t + 2)) clamped to [0.001, 1], every step in
    f32 as in Rust (the `image` crate's u8 -> f32 is byte / 255)."""
    v = f32(byte / 255.0)
    t = f32(f32(f32(LUMINANCE[0]) * v) + f32(f32(LUMINANCE[1]) * v))
    t = f32(t + f32(f32(LUMINANCE[2]) * v))
    ns_t = f32(f32(NS_METAL) * t)
    a = f32(math.sqrt(f32(2.0 / f32(ns_t + 2.0))))
    return min(max(a, f32(0.001)), 1.0)


# ---------------------------------------------------------------------------------------------
# Textures


def tiles_texture():
    """128 x 128 RGB: 8 x 8 tiles of 16 texels, each its own colour (a fixed scramble of the
    tile index) shaded across the tile, with 2-texel dark grout: asymmetric in u and v."""
    rows = []
    for y in range(128):
        row = []
        for x in range(128):
            tx, ty, ix, iy = x // 16, y // 16, x % 16, y % 16
            if ix < 2 or iy < 2:
                row += [40, 36, 32]
                continue
            i = ty * 8 + tx
            base = (90 + (i * 37) % 140, 70 + (i * 91 + 17) % 150, 60 + (i * 53 + 101) % 130)
            f = 0.75 + 0.25 * (ix + 2 * iy) / 45.0
            row += [min(255, int(c * f)) for c in base]
        rows.append(row)
    return 128, 128, 3, rows


def height_texture():
    """64 x 64 grey heights (raw): 6 bumps around u, 3 along v, plus a diagonal ripple."""
    rows = []
    for y in range(64):
        row = []
        for x in range(64):
            u, v = (x + 0.5) / 64, (y + 0.5) / 64
            h = 0.5 + 0.3 * math.sin(2 * math.pi * 6 * u) * math.sin(2 * math.pi * 3 * v) \
                + 0.1 * math.sin(2 * math.pi * (4 * u + 5 * v))
            row.append(max(0, min(255, int(round(255 * h)))))
        rows.append(row)
    return 64, 64, 1, rows


def rough_texture():
    """64 x 32 grey (raw): 8 meridian bands around u alternating smooth and rough, each band
    graded along v, bytes 5..255 (t 0.02..1: alpha 0.45..0.07 with Ns 400)."""
    rows = []
    for y in range(32):
        row = []
        for x in range(64):
            band = x // 8
            g = y / 31.0
            t = (0.85 + 0.15 * g) if band % 2 == 0 else (0.02 + 0.2 * g)
            row.append(max(5, min(255, int(round(255 * t)))))
        rows.append(row)
    return 64, 32, 1, rows


def leaves_texture():
    """128 x 128 grey mask of exactly 0 and 255: a diagonal lattice (slats 10 texels wide,
    period 32) inside a 6-texel frame, with a round hole; binary, so no opacity is fractional
    except in luch's bilinear band at the edges."""
    rows = []
    for y in range(128):
        row = []
        for x in range(128):
            frame = x < 6 or x >= 122 or y < 6 or y >= 122
            slat = (x + y) % 32 < 10 or (x - y) % 32 < 10
            hole = (x - 80) ** 2 + (y - 44) ** 2 < 14 ** 2
            row.append(255 if (frame or slat) and not hole else 0)
        rows.append(row)
    return 128, 128, 1, rows


def sky_rows():
    """64 x 32 lat-long (row 0 = straight up): blue sky brightening to the horizon, a brown
    ground, a 2 x 2 sun of (80, 70, 55) at rows 8-9, columns 24-25 (theta ~ 50 deg, u ~ 0.39:
    in front of the scene on the +x side, so shadows fall back and left), and an orange patch
    low on the -x side behind."""
    rows = []
    for j in range(32):
        theta = math.pi * (j + 0.5) / 32
        row = []
        for i in range(64):
            if theta < math.pi / 2:
                k = theta / (math.pi / 2)
                c = (0.2 + 0.5 * k, 0.35 + 0.4 * k, 0.8 + 0.15 * k)
            else:
                c = (0.14, 0.1, 0.07)
            if j in (8, 9) and i in (24, 25):
                c = (80.0, 70.0, 55.0)
            if j in (13, 14) and 52 <= i <= 57:
                c = (2.0, 0.8, 0.2)
            row.append(c)
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------
# Geometry


def fmt(x):
    s = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def quad_obj(material, p, uv):
    """Two triangles (0,1,2), (0,2,3) of the corners p with texture coordinates uv."""
    lines = ["# written by benches/peers/mitsuba_textured.py", "mtllib textured.mtl",
             f"o {material}", f"usemtl {material}"]
    lines += ["v " + " ".join(fmt(c) for c in q) for q in p]
    lines += ["vt " + " ".join(fmt(c) for c in t) for t in uv]
    lines += ["f 1/1 2/2 3/3", "f 1/1 3/3 4/4"]
    return "\n".join(lines) + "\n"


def sphere_obj(material, center):
    """A UV sphere about +y: ring j at theta = pi j / RINGS from +y, segment i at
    phi = 2 pi i / SEGMENTS (x = sin theta sin phi, z = sin theta cos phi), so u = phi / 2pi
    runs along +x at the front (+z); OBJ vt = (u, 1 - j / RINGS). Faces wind
    counter-clockwise seen from outside; the pole triangles that would be degenerate are left
    out."""
    lines = ["# written by benches/peers/mitsuba_textured.py", "mtllib textured.mtl",
             f"o {material}", f"usemtl {material}"]
    idx = {}
    vs, vts, vns = [], [], []
    for j in range(RINGS + 1):
        th = math.pi * j / RINGS
        pole = j in (0, RINGS)
        # A pole has one vertex per segment, at u = (i + 1/2) / SEGMENTS (every vertex is
        # used); other rings one per segment boundary, the seam's twice (u = 0 and 1).
        for i in range(SEGMENTS if pole else SEGMENTS + 1):
            u = (i + 0.5) / SEGMENTS if pole else i / SEGMENTS
            ph = 2 * math.pi * u
            n = (math.sin(th) * math.sin(ph), math.cos(th), math.sin(th) * math.cos(ph))
            if pole:
                n = (0.0, 1.0 if j == 0 else -1.0, 0.0)
            idx[(j, i)] = len(vs) + 1
            vs.append(tuple(center[k] + SPHERE_R * n[k] for k in range(3)))
            vns.append(n)
            vts.append((u, 1.0 - j / RINGS))
    lines += ["v " + " ".join(fmt(c) for c in q) for q in vs]
    lines += ["vt " + " ".join(fmt(c) for c in t) for t in vts]
    lines += ["vn " + " ".join(fmt(c) for c in n) for n in vns]

    def f(*corners):
        return "f " + " ".join(f"{k}/{k}/{k}" for k in (idx[c] for c in corners))
    for j in range(RINGS):
        for i in range(SEGMENTS):
            a, b, c, d = (j, i), (j + 1, i), (j + 1, i + 1), (j, i + 1)
            if j == 0:
                lines.append(f((0, i), b, c))
            elif j == RINGS - 1:
                lines.append(f(a, (RINGS, i), d))
            else:
                lines.append(f(a, b, c))
                lines.append(f(a, c, d))
    return "\n".join(lines) + "\n"


def floor_obj():
    p = [(-4, 0, 4), (4, 0, 4), (4, 0, -4), (-4, 0, -4)]  # counter-clockwise from above
    return quad_obj("floor", p, [(0, 0), (1, 0), (1, 1), (0, 1)])


def fence_obj():
    (x0, x1), (y0, y1), z = FENCE["x"], FENCE["y"], FENCE["z"]
    p = [(x0, y0, z), (x1, y0, z), (x1, y1, z), (x0, y1, z)]  # front +z
    return quad_obj("fence", p, [(0, 0), (1, 0), (1, 1), (0, 1)])


def rgb(c):
    return " ".join(fmt(x) for x in c)


MTL = f"""# written by benches/peers/mitsuba_textured.py: luch maps these onto Mitsuba's BSDFs
# (docs/scene-format.md, "OBJ materials"); textured.xml holds the same in Mitsuba's plugins.
newmtl floor
illum 1
Kd 0.8 0.8 0.8
map_Kd -s {fmt(FLOOR_UV_SCALE)} {fmt(FLOOR_UV_SCALE)} textures/tiles.png

newmtl bumpy
illum 1
Kd {rgb(KD_BUMPY)}
bump -bm {fmt(BUMP_SCALE)} textures/height.png

newmtl metal
illum 3
Kd 0 0 0
Ks {rgb(KS_METAL)}
Ns {fmt(NS_METAL)}
map_Ns textures/rough.png

newmtl fence
illum 1
Kd {rgb(KD_FENCE)}
map_d textures/leaves.png
"""


def toml_scene(untextured):
    e, la = CAMERA["eye"], CAMERA["look_at"]
    head = ("# The same geometry and environment as textured.toml, every texture replaced by a\n"
            "# constant (written by benches/peers/mitsuba_textured.py): the price of textures.\n"
            "# The MTL materials are overridden by [materials] of the same names: the floor by\n"
            "# the tiles' mean colour, the fence opaque, the bump map dropped; the metal (a\n"
            "# Beckmann rough conductor the TOML format cannot write) by `glossy` (GGX, Schlick)\n"
            "# of the same colour and its mean roughness.\n"
            if untextured else
            "# Issue 14's textured OBJ+MTL scene (written by benches/peers/mitsuba_textured.py;\n"
            "# scenes/textured/README.md): a tiled floor (map_Kd), a bump-mapped sphere (bump),\n"
            "# a rough metal sphere whose roughness is a texture (map_Ns) and an alpha-cut\n"
            "# lattice (map_d), lit only by a lat-long HDR environment with a sun. textured.xml\n"
            "# is the same scene for Mitsuba 3 (reference: tests/data/textured/).\n")
    lines = [head, "[film]", f"width = {WIDTH}", f"height = {HEIGHT}", "spp = 64", "",
             "[integrator]", 'type = "path"', f"max_depth = {MAX_DEPTH}",
             'sampler = "independent"', "",
             "[camera]", f"eye = [{', '.join(fmt(x) for x in e)}]",
             f"look_at = [{', '.join(fmt(x) for x in la)}]", "up = [0, 1, 0]",
             f"fov = {fmt(CAMERA['fov_y'])}", "",
             "[background]", 'map = "sky.hdr"', ""]
    if untextured:
        tiles = tiles_texture()[3]
        mean = [0.0, 0.0, 0.0]
        for row in tiles:
            for x in range(128):
                for c in range(3):
                    v = row[3 * x + c] / 255.0
                    lin = v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4
                    mean[c] += lin / (128 * 128)
        rough = rough_texture()[3]
        alpha = sum(luch_alpha(b) for r in rough for b in r) / (64 * 32)
        lines += ["[materials.floor]", 'type = "diffuse"',
                  f"reflectance = [{', '.join(f'{m:.4f}' for m in mean)}]", "",
                  "[materials.bumpy]", 'type = "diffuse"', f"reflectance = [{', '.join(fmt(c) for c in KD_BUMPY)}]",
                  "",
                  "[materials.metal]", 'type = "glossy"',
                  f"reflectance = [{', '.join(fmt(c) for c in KS_METAL)}]", f"roughness = {alpha:.4f}", "",
                  "[materials.fence]", 'type = "diffuse"', f"reflectance = [{', '.join(fmt(c) for c in KD_FENCE)}]",
                  ""]
    for name in ("floor", "bumpy", "metal", "fence"):
        lines += ["[[shapes]]", f'name = "{name}"', 'type = "mesh"', f'file = "{name}.obj"', ""]
    return "\n".join(lines)


def xml_scene():
    e, la = CAMERA["eye"], CAMERA["look_at"]
    return f"""<?xml version="1.0" encoding="utf-8"?>
<!-- Issue 14's textured scene for Mitsuba 3 (written by benches/peers/mitsuba_textured.py):
     the OBJ files of textured.toml with the MTL materials as Mitsuba plugins (Mitsuba reads
     OBJ geometry, not MTL). Reference: tests/data/textured/ref.exr. -->
<scene version="3.0.0">
    <default name="spp" value="64"/>

    <integrator type="path">
        <integer name="max_depth" value="{MAX_DEPTH}"/>
    </integrator>

    <sensor type="perspective" id="camera">
        <float name="fov" value="{fmt(CAMERA['fov_y'])}"/>
        <string name="fov_axis" value="y"/>
        <transform name="to_world">
            <lookat origin="{', '.join(fmt(x) for x in e)}" target="{', '.join(fmt(x) for x in la)}" up="0, 1, 0"/>
        </transform>
        <sampler type="independent">
            <integer name="sample_count" value="$spp"/>
        </sampler>
        <film type="hdrfilm">
            <integer name="width" value="{WIDTH}"/>
            <integer name="height" value="{HEIGHT}"/>
            <rfilter type="box"/>
        </film>
    </sensor>

    <emitter type="envmap" id="sky">
        <string name="filename" value="sky.hdr"/>
    </emitter>

    <!-- floor: map_Kd -s 2 2 (sRGB, bilinear, repeat) -->
    <shape type="obj" id="floor">
        <string name="filename" value="floor.obj"/>
        <bsdf type="diffuse">
            <texture type="bitmap" name="reflectance">
                <string name="filename" value="textures/tiles.png"/>
                <transform name="to_uv">
                    <scale x="{fmt(FLOOR_UV_SCALE)}" y="{fmt(FLOOR_UV_SCALE)}"/>
                </transform>
            </texture>
        </bsdf>
    </shape>

    <!-- bumpy: bump -bm 0.1 (raw heights) around the diffuse Kd -->
    <shape type="obj" id="bumpy">
        <string name="filename" value="bumpy.obj"/>
        <bsdf type="bumpmap">
            <float name="scale" value="{fmt(BUMP_SCALE)}"/>
            <texture type="bitmap" name="height">
                <string name="filename" value="textures/height.png"/>
                <boolean name="raw" value="true"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="{', '.join(fmt(c) for c in KD_BUMPY)}"/>
            </bsdf>
        </bsdf>
    </shape>

    <!-- metal: illum 3, Kd 0, Ks, Ns 400, map_Ns: Beckmann, eta 0 k 1 (`none`), alpha baked
         per texel from rough.png as luch bakes it (rough_alpha.pfm, float32) -->
    <shape type="obj" id="metal">
        <string name="filename" value="metal.obj"/>
        <bsdf type="roughconductor">
            <string name="distribution" value="beckmann"/>
            <string name="material" value="none"/>
            <rgb name="specular_reflectance" value="{', '.join(fmt(c) for c in KS_METAL)}"/>
            <texture type="bitmap" name="alpha">
                <string name="filename" value="textures/rough_alpha.pfm"/>
                <boolean name="raw" value="true"/>
            </texture>
        </bsdf>
    </shape>

    <!-- fence: map_d, a binary mask looked up `nearest` (opacity exactly 0 or 1) -->
    <shape type="obj" id="fence">
        <string name="filename" value="fence.obj"/>
        <bsdf type="mask">
            <texture type="bitmap" name="opacity">
                <string name="filename" value="textures/leaves.png"/>
                <boolean name="raw" value="true"/>
                <string name="filter_type" value="nearest"/>
            </texture>
            <bsdf type="diffuse">
                <rgb name="reflectance" value="{', '.join(fmt(c) for c in KD_FENCE)}"/>
            </bsdf>
        </bsdf>
    </shape>
</scene>
"""


def write_assets():
    os.makedirs(os.path.join(SCENE_DIR, "textures"), exist_ok=True)
    files = {
        "floor.obj": floor_obj().encode(),
        "fence.obj": fence_obj().encode(),
        "bumpy.obj": sphere_obj("bumpy", BUMPY_C).encode(),
        "metal.obj": sphere_obj("metal", METAL_C).encode(),
        "textured.mtl": MTL.encode(),
        "textures/tiles.png": png_bytes(*tiles_texture()),
        "textures/height.png": png_bytes(*height_texture()),
        "textures/rough.png": png_bytes(*rough_texture()),
        "textures/leaves.png": png_bytes(*leaves_texture()),
        "sky.hdr": hdr_bytes(sky_rows()),
        "textured.toml": toml_scene(False).encode(),
        "untextured.toml": toml_scene(True).encode(),
        "textured.xml": xml_scene().encode(),
    }
    w, h, _, rough = rough_texture()
    files["textures/rough_alpha.pfm"] = pfm_bytes(w, h, [[luch_alpha(b) for b in r] for r in rough])
    for rel, data in files.items():
        with open(os.path.join(SCENE_DIR, rel), "wb") as f:
            f.write(data)
        print(f"{len(data):8d}  scenes/textured/{rel}")


# ---------------------------------------------------------------------------------------------
# Mitsuba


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


def import_mitsuba(threads):
    sys.path[:] = [d for d in sys.path if os.path.abspath(d or ".") != HERE]
    import drjit as dr
    import mitsuba as mi
    import numpy as np
    mi.set_variant(VARIANT)
    dr.set_thread_count(threads)
    return dr, mi, np


def render_passes(mi, np, passes, pass_spp, seed0):
    scene = mi.load_file(os.path.join(SCENE_DIR, "textured.xml"), spp=pass_spp)
    np.array(mi.render(scene, spp=pass_spp, seed=WARMUP_SEED))
    s = s2 = None
    t0 = time.perf_counter()
    for k in range(passes):
        a = np.array(mi.render(scene, spp=pass_spp, seed=seed0 + k))[:, :, :3].astype(np.float64)
        s = a if s is None else s + a
        s2 = a * a if s2 is None else s2 + a * a
    seconds = time.perf_counter() - t0
    mean = s / passes
    var_of_mean = np.maximum(s2 / passes - mean * mean, 0.0) * passes / (passes - 1) / passes
    return mean, var_of_mean, seconds


def rel_mse(np, img, ref):
    """Mean over pixels and channels of (img - ref)^2 / (ref^2 + 0.01): the relative MSE of
    tests/mitsuba_textured.rs (the 0.01 keeps black pixels from dividing by zero)."""
    return float(np.mean((img - ref) ** 2 / (ref * ref + 0.01)))


def reference(args):
    dr, mi, np = import_mitsuba(args.threads)
    mean, var, seconds = render_passes(mi, np, args.passes, args.pass_spp, SEED_BASE)
    os.makedirs(REF_DIR, exist_ok=True)
    mi.Bitmap(mean.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(
        os.path.join(REF_DIR, "ref.exr"))
    np.save(os.path.join(REF_DIR, "ref_var.npy"), var.astype(np.float32))
    n = mean.shape[0] * mean.shape[1]
    info = {
        "made_by": "benches/peers/mitsuba_textured.py reference",
        "scene": "scenes/textured/textured.xml",
        "mitsuba_version": mi.__version__, "drjit_version": dr.__version__,
        "variant": VARIANT, "threads": args.threads,
        "passes": args.passes, "pass_spp": args.pass_spp, "spp": args.passes * args.pass_spp,
        "seeds": f"pass k uses {SEED_BASE} + k; warm-up {WARMUP_SEED}",
        "exr": "mean of the passes, linear RGB float32, row 0 = top",
        "var_npy": "float32 HxWx3: unbiased variance of one pass image over the passes / passes",
        "seconds": round(seconds, 2),
        "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
        "width": mean.shape[1], "height": mean.shape[0],
        "mean_rgb": [float(mean[:, :, c].mean()) for c in range(3)],
        "mean_rgb_stderr": [float(np.sqrt(var[:, :, c].sum()) / n) for c in range(3)],
        "mean_var": float(var.mean()),
        "max_value": float(mean.max()),
    }
    with open(os.path.join(REF_DIR, "ref.json"), "w") as f:
        json.dump(info, f, indent=1)
        f.write("\n")
    print(json.dumps(info, indent=1), file=sys.stderr)


def check(args):
    """Mitsuba's own N-spp images (32 passes of N spp, seeds unlike the reference's) against
    the reference: the measured relMSE next to the prediction from the reference's variance,
    E[relMSE] = mean((s^2/N + var_R) / (R^2 + 0.01)), s^2 = var_R * spp_ref the per-sample
    variance."""
    dr, mi, np = import_mitsuba(args.threads)
    ref = np.array(mi.Bitmap(os.path.join(REF_DIR, "ref.exr"))).astype(np.float64)[:, :, :3]
    ref_var = np.load(os.path.join(REF_DIR, "ref_var.npy")).astype(np.float64)
    with open(os.path.join(REF_DIR, "ref.json")) as f:
        info = json.load(f)
    n_spp = args.check_spp
    scene = mi.load_file(os.path.join(SCENE_DIR, "textured.xml"), spp=n_spp)
    np.array(mi.render(scene, spp=n_spp, seed=WARMUP_SEED))
    d = ref * ref + 0.01
    predicted = float(np.mean((ref_var * info["spp"] / n_spp + ref_var) / d))
    measured, times = [], []
    for k in range(args.images):
        t0 = time.perf_counter()
        img = np.array(mi.render(scene, spp=n_spp, seed=CHECK_SEED_BASE + k))[:, :, :3]
        times.append(time.perf_counter() - t0)
        measured.append(rel_mse(np, img.astype(np.float64), ref))
    rec = {"spp": n_spp, "images": args.images, "first_seed": CHECK_SEED_BASE,
           "rel_mse_each": measured, "rel_mse_mean": float(np.mean(measured)),
           "rel_mse_predicted": predicted,
           "seconds_each": [round(t, 3) for t in times]}
    info.setdefault("checks", {})[str(n_spp)] = rec
    with open(os.path.join(REF_DIR, "ref.json"), "w") as f:
        json.dump(info, f, indent=1)
        f.write("\n")
    print(f"Mitsuba {n_spp} spp: relMSE {rec['rel_mse_mean']:.5g} (each "
          + " ".join(f"{m:.4g}" for m in measured) + f"), predicted {predicted:.5g}",
          file=sys.stderr)


def luch_run(scene, spp, out, extra=()):
    """One `luch render` at 2 threads: its --stats JSON (samples/s, render wall seconds) and
    `cpu_seconds`, the process's user + system CPU time (scene load included: ~0.05 s)."""
    import resource
    stats = out + ".json"
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    subprocess.check_call([os.path.join(REPO, "target", "release", "luch"), "render", scene,
                           "--spp", str(spp), "--threads", "2", "--seed", "1", "--quiet",
                           "--out", out, "--stats", stats, *extra])
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    with open(stats) as f:
        st = json.load(f)
    st["cpu_seconds"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return st


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if len(xs) % 2 else 0.5 * (xs[len(xs) // 2 - 1] + xs[len(xs) // 2])


def bench(args):
    """Issue 14's BENCHMARKS rows, in one invocation on 2 threads, everything interleaved in
    `--rounds` rounds, medians (wall seconds, and CPU seconds, which a machine shared with
    other jobs inflates less):
    (1) luch's samples/s on textured.toml (ray cones, the default; and bilinear) against
        untextured.toml at --bench-spp;
    (2) at each spp of --spp: luch (bilinear, seed 1) and Mitsuba llvm_ad_rgb (seed 1, after an
        untimed warm-up render at the same spp, so its JIT compile is excluded): render
        seconds (scene load excluded for both) and relMSE against the reference with the
        reference's own part removed; then Mitsuba's time at luch's error and luch's at
        Mitsuba's, log-log interpolated between bracketing points (relMSE ~ 1/time)."""
    dr, mi, np = import_mitsuba(2)
    tmp = args.tmp
    os.makedirs(tmp, exist_ok=True)
    tex = os.path.join(SCENE_DIR, "textured.toml")
    plain = os.path.join(SCENE_DIR, "untextured.toml")
    ref = np.array(mi.Bitmap(os.path.join(REF_DIR, "ref.exr"))).astype(np.float64)[:, :, :3]
    ref_var = np.load(os.path.join(REF_DIR, "ref_var.npy")).astype(np.float64)
    den = ref * ref + 0.01
    ref_part = float(np.mean(ref_var / den))

    def err(img):
        return float(np.mean((img - ref) ** 2 / den)) - ref_part

    scene = mi.load_file(os.path.join(SCENE_DIR, "textured.xml"))
    for spp in args.spp:
        np.array(mi.render(scene, spp=spp, seed=WARMUP_SEED))
    variants = {"textured (cone)": (tex, []), "textured (bilinear)":
                (tex, ["--texture-filter", "bilinear"]), "untextured": (plain, [])}
    speed = {k: [] for k in variants}
    pts = {("luch", spp): [] for spp in args.spp}
    pts.update({("mitsuba", spp): [] for spp in args.spp})
    errors = {}
    loads = []
    for rnd in range(args.rounds):
        loads.append(os.getloadavg()[0])
        for name, (sc, extra) in variants.items():
            st = luch_run(sc, args.bench_spp, f"{tmp}/v.exr", extra)
            speed[name].append((st["samples_per_s"], st["samples"] / st["cpu_seconds"]))
        for spp in args.spp:
            st = luch_run(tex, spp, f"{tmp}/l{spp}.exr", ["--texture-filter", "bilinear"])
            pts[("luch", spp)].append((st["wall_seconds"], st["cpu_seconds"]))
            if rnd == 0:
                img = np.array(mi.Bitmap(f"{tmp}/l{spp}.exr")).astype(np.float64)[:, :, :3]
                errors[("luch", spp)] = err(img)
            t0, c0 = time.perf_counter(), time.process_time()
            img = np.array(mi.render(scene, spp=spp, seed=1))[:, :, :3].astype(np.float64)
            pts[("mitsuba", spp)].append((time.perf_counter() - t0, time.process_time() - c0))
            if rnd == 0:
                errors[("mitsuba", spp)] = err(img)
        print(f"round {rnd + 1} done (load average {loads[-1]:.2f})", file=sys.stderr)
    loads.append(os.getloadavg()[0])
    result = {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
              "rounds": args.rounds, "bench_spp": args.bench_spp, "load_average_1min": loads,
              "samples_per_s": {}, "points": []}
    for name, v in speed.items():
        wall, cpu = median([a for a, _ in v]), median([b for _, b in v])
        result["samples_per_s"][name] = {"wall_median": wall, "per_cpu_s_median": cpu,
                                         "all": v}
        print(f"luch {name:20s} {args.bench_spp} spp: {wall / 1e6:.3f} Msamples/s wall, "
              f"{cpu / 1e6:.3f} Msamples per CPU-s (wall runs "
              + " ".join(f"{a / 1e6:.2f}" for a, _ in v) + ")", file=sys.stderr)
    table = {}
    for (who, spp), v in pts.items():
        wall, cpu = median([a for a, _ in v]), median([b for _, b in v])
        table[(who, spp)] = (wall, cpu, errors[(who, spp)])
        result["points"].append({"renderer": who, "spp": spp, "wall_s": wall, "cpu_s": cpu,
                                 "rel_mse": errors[(who, spp)], "all": v})

    def time_at(who, target, k):
        """Seconds (k = 0 wall, 1 CPU) for `who` to reach relMSE `target`."""
        p = sorted(((t[k], t[2]) for (w, _), t in table.items() if w == who))
        for (t0, e0), (t1, e1) in zip(p, p[1:]):
            if e0 >= target >= e1:
                f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
                return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
        t, e = min(p, key=lambda x: abs(math.log(x[1] / target)))
        return t * e / target

    for (who, spp), (wall, cpu, e) in sorted(table.items()):
        other = "mitsuba" if who == "luch" else "luch"
        ow, oc = time_at(other, e, 0), time_at(other, e, 1)
        result.setdefault("equal_error", []).append(
            {"renderer": who, "spp": spp, "rel_mse": e, "wall_s": wall, "cpu_s": cpu,
             "other": other, "other_wall_s": ow, "other_cpu_s": oc})
        print(f"{who:8s} {spp:5d} spp: relMSE {e:.4e}, {wall:7.3f} s wall {cpu:7.3f} s CPU; "
              f"{other} at that error: {ow:7.3f} s wall {oc:7.3f} s CPU", file=sys.stderr)
    with open(os.path.join(tmp, "bench.json"), "w") as f:
        json.dump(result, f, indent=1)
    print(f"wrote {tmp}/bench.json", file=sys.stderr)

def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", nargs="?", default="assets", choices=["assets", "reference", "check", "bench"])
    ap.add_argument("check_spp", nargs="?", type=int, default=256, help="check: Mitsuba's spp")
    ap.add_argument("--passes", type=int, default=64)
    ap.add_argument("--pass-spp", type=int, default=1024)
    ap.add_argument("--images", type=int, default=8, help="check: independent images")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--bench-spp", type=int, default=1024, help="bench: luch's samples/s runs")
    ap.add_argument("--spp", dest="spp", type=lambda t: [int(x) for x in t.split(",")],
                    default=[128, 256, 512, 1024], help="bench: the equal-error points")
    ap.add_argument("--rounds", type=int, default=3, help="bench: interleaved rounds")
    ap.add_argument("--tmp", default="/tmp/luch-textured-bench", help="bench: scratch folder")
    args = ap.parse_args()
    if args.what == "assets":
        write_assets()
        return
    ensure_env()
    if args.what == "reference":
        reference(args)
    elif args.what == "bench":
        bench(args)
    else:
        check(args)


if __name__ == "__main__":
    main()
