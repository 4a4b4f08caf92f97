#!/usr/bin/env python3
"""Write luch's textured glTF test assets into tests/data/gltf/ (plain Python + numpy + zlib).

    python3 benches/peers/gltf_assets.py [OUT_DIR]

Files (every texel value is chosen here, so tests/gltf_textures.rs can state exact
expectations):
- textured.gltf: external PNGs (base.png RGBA, mr.png, normal.png), one image as a data: URI
  (the emissive texture), the buffer as a data: URI; a node tree with translation, rotation
  and scale; a camera; five quads, one per material (see MATERIALS below).
- textured.glb: the same scene as a binary glTF, its images in buffer views with mimeType.
- cornell_tex.glb: a Cornell-like room for the Cycles comparison (benches/peers/cycles_gltf.py):
  diffuse walls (KHR_materials_ior = 1: no specular coat, where luch's plastic and Cycles'
  Principled BSDF agree), a checker base colour texture on the floor, a normal-mapped back
  wall, a ceiling light with an emissive texture, a rough gold-coloured metal box (metallic 1,
  untextured) and a box with a striped base colour texture.
"""
import base64
import json
import math
import os
import struct
import sys
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(HERE, "..", "..", "tests", "data", "gltf")


def png(pixels):
    """PNG bytes of a uint8 array (h, w, c), c = 3 (RGB) or 4 (RGBA)."""
    h, w, c = pixels.shape
    color = {3: 2, 4: 6}[c]
    raw = b"".join(b"\x00" + pixels[y].tobytes() for y in range(h))

    def chunk(kind, data):
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, color, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw, 9)) + chunk(b"IEND", b""))


# --- textures of textured.gltf (values the tests restate) ---
BASE = np.array([
    [[255, 0, 0, 255], [0, 255, 0, 128], [0, 0, 255, 0], [128, 128, 128, 255]],
    [[255, 255, 255, 255], [64, 32, 16, 200], [10, 20, 30, 100], [0, 0, 0, 255]],
], dtype=np.uint8)                                  # 4×2 RGBA
MR = np.array([
    [[0, 255, 0], [0, 128, 255]],
    [[0, 64, 128], [7, 0, 255]],
], dtype=np.uint8)                                  # 2×2: G roughness, B metallic
NORMAL = np.array([[[204, 128, 230]]], dtype=np.uint8)  # 1×1 tangent-space normal
EMIT = np.array([[[255, 128, 0], [0, 64, 255]]], dtype=np.uint8)  # 2×1 RGB


class Builder:
    """Accumulates one binary buffer, its views and accessors, meshes and nodes."""

    def __init__(self):
        self.bin = bytearray()
        self.views, self.accessors, self.meshes = [], [], []

    def view(self, data, target=None):
        while len(self.bin) % 4:
            self.bin.append(0)
        v = {"buffer": 0, "byteOffset": len(self.bin), "byteLength": len(data)}
        if target:
            v["target"] = target
        self.bin.extend(data)
        self.views.append(v)
        return len(self.views) - 1

    def accessor(self, arr, kind, ctype):
        arr = np.ascontiguousarray(arr)
        view = self.view(arr.tobytes(), 34963 if ctype == 5123 else 34962)
        a = {"bufferView": view, "componentType": ctype, "count": int(arr.shape[0]), "type": kind}
        if kind == "VEC3":
            a["min"] = arr.min(axis=0).tolist()
            a["max"] = arr.max(axis=0).tolist()
        self.accessors.append(a)
        return len(self.accessors) - 1

    def mesh(self, quads, material, name):
        """A mesh of quads (p0, eu, ev): corners p0, p0+eu, p0+eu+ev, p0+ev, front normal
        eu × ev, uv = (s, 1 − t) at p0 + s·eu + t·ev (glTF's v runs down the image)."""
        pos, nor, uv, idx = [], [], [], []
        for p0, eu, ev in quads:
            p0, eu, ev = (np.array(x, dtype=np.float64) for x in (p0, eu, ev))
            n = np.cross(eu, ev)
            n /= np.linalg.norm(n)
            base = len(pos)
            for s, t in ((0, 0), (1, 0), (1, 1), (0, 1)):
                pos.append(p0 + s * eu + t * ev)
                nor.append(n)
                uv.append((s, 1 - t))
            idx += [base, base + 1, base + 2, base, base + 2, base + 3]
        attrs = {
            "POSITION": self.accessor(np.array(pos, dtype=np.float32), "VEC3", 5126),
            "NORMAL": self.accessor(np.array(nor, dtype=np.float32), "VEC3", 5126),
            "TEXCOORD_0": self.accessor(np.array(uv, dtype=np.float32), "VEC2", 5126),
        }
        ind = self.accessor(np.array(idx, dtype=np.uint16), "SCALAR", 5123)
        self.meshes.append({"name": name, "primitives": [
            {"attributes": attrs, "indices": ind, "material": material}]})
        return len(self.meshes) - 1


def glb(doc, bin_bytes):
    j = json.dumps(doc, separators=(",", ":")).encode()
    j += b" " * (-len(j) % 4)
    b = bytes(bin_bytes) + b"\x00" * (-len(bin_bytes) % 4)
    total = 12 + 8 + len(j) + 8 + len(b)
    return (b"glTF" + struct.pack("<II", 2, total) + struct.pack("<I", len(j)) + b"JSON" + j
            + struct.pack("<I", len(b)) + b"BIN\x00" + b)


UNIT_QUAD = [((-0.5, -0.5, 0), (1, 0, 0), (0, 1, 0))]  # facing +z, uv (0,1)..(1,0)

MATERIALS = [
    # 0: base colour texture × factor, alpha MASK (cutoff 0.4) from the texture's alpha × 0.8,
    #    nearest filtering, repeat.
    {"name": "base", "alphaMode": "MASK", "alphaCutoff": 0.4, "pbrMetallicRoughness": {
        "baseColorFactor": [0.5, 1.0, 0.25, 0.8], "metallicFactor": 0.0, "roughnessFactor": 0.5,
        "baseColorTexture": {"index": 0}}},
    # 1: metallic-roughness texture × (metallic 1, roughness 0.8), bilinear, clamp.
    {"name": "mr", "pbrMetallicRoughness": {
        "baseColorFactor": [0.9, 0.8, 0.7, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.8,
        "metallicRoughnessTexture": {"index": 1}}},
    # 2: a normal map of scale 0.5 on a diffuse (ior 1) surface.
    {"name": "bumpy", "normalTexture": {"index": 2, "scale": 0.5},
     "extensions": {"KHR_materials_ior": {"ior": 1.0}},
     "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.8, 0.8, 1.0], "metallicFactor": 0.0}},
    # 3: emissive texture (a data: URI) × (1, 0.5, 0.25) × strength 2, blended alpha.
    {"name": "glow", "emissiveFactor": [1.0, 0.5, 0.25], "alphaMode": "BLEND",
     "emissiveTexture": {"index": 3},
     "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 2.0}},
     "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 0.5], "metallicFactor": 0.0}},
    # 4: KHR_texture_transform (offset, rotation, scale) on the base colour, mirrored repeat.
    {"name": "moved", "pbrMetallicRoughness": {"metallicFactor": 0.0, "baseColorTexture": {
        "index": 4, "extensions": {"KHR_texture_transform": {
            "offset": [0.25, 0.5], "rotation": math.pi / 2, "scale": [2.0, 3.0]}}}}},
]


def textured(out_dir):
    b = Builder()
    meshes = [b.mesh(UNIT_QUAD, k, MATERIALS[k]["name"]) for k in range(len(MATERIALS))]
    nodes = [
        # The root: translated, rotated 90° about y, uniformly scaled by 2.
        {"name": "root", "translation": [1.0, 2.0, 3.0], "rotation": [0, 0.7071068, 0, 0.7071068],
         "scale": [2, 2, 2], "children": [1, 2, 3, 4, 5]},
    ] + [{"name": MATERIALS[k]["name"], "mesh": meshes[k], "translation": [1.5 * k, 0, 0]}
         for k in range(len(MATERIALS))] + [
        {"name": "eye", "camera": 0, "translation": [0, 0, 10]},
    ]
    samplers = [
        {"magFilter": 9728, "minFilter": 9728, "wrapS": 10497, "wrapT": 10497},  # nearest, repeat
        {"magFilter": 9729, "wrapS": 33071, "wrapT": 33071},                     # linear, clamp
        {"wrapS": 33648, "wrapT": 33648},                                         # mirrored repeat
    ]
    textures = [
        {"source": 0, "sampler": 0}, {"source": 1, "sampler": 1}, {"source": 2, "sampler": 1},
        {"source": 3, "sampler": 1}, {"source": 0, "sampler": 2},
    ]
    doc = {
        "asset": {"version": "2.0", "generator": "luch benches/peers/gltf_assets.py"},
        "extensionsUsed": ["KHR_texture_transform", "KHR_materials_emissive_strength",
                           "KHR_materials_ior"],
        "scene": 0, "scenes": [{"nodes": [0, len(nodes) - 1]}], "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {
            "yfov": 0.5, "aspectRatio": 1.5, "znear": 0.1, "zfar": 100}}],
        "meshes": b.meshes, "materials": MATERIALS, "samplers": samplers, "textures": textures,
        "accessors": b.accessors,
    }
    images = {"base.png": png(BASE), "mr.png": png(MR), "normal.png": png(NORMAL)}
    emit = png(EMIT)
    # .gltf: external files, the emissive image and the buffer as data: URIs.
    g = dict(doc)
    g["images"] = [{"uri": "base.png"}, {"uri": "mr.png"}, {"uri": "normal.png"},
                   {"uri": "data:image/png;base64," + base64.b64encode(emit).decode()}]
    g["bufferViews"] = b.views
    g["buffers"] = [{"byteLength": len(b.bin), "uri": "data:application/octet-stream;base64,"
                     + base64.b64encode(bytes(b.bin)).decode()}]
    for name, data in images.items():
        with open(os.path.join(out_dir, name), "wb") as f:
            f.write(data)
    with open(os.path.join(out_dir, "textured.gltf"), "w") as f:
        json.dump(g, f, indent=1)
        f.write("\n")
    # .glb: every image in a buffer view.
    img_views = []
    for data in (images["base.png"], images["mr.png"], images["normal.png"], emit):
        img_views.append(b.view(data))
    doc["images"] = [{"bufferView": v, "mimeType": "image/png"} for v in img_views]
    doc["bufferViews"] = b.views
    doc["buffers"] = [{"byteLength": len(b.bin)}]
    with open(os.path.join(out_dir, "textured.glb"), "wb") as f:
        f.write(glb(doc, b.bin))


def cornell(out_dir):
    """The Cycles comparison scene (y up, metres)."""
    b = Builder()
    n = 64
    # Floor: an 8×8 checker of two beiges, nearest-filtered at 64² (each square 8 texels).
    yy, xx = np.mgrid[0:n, 0:n]
    check = ((xx // 8 + yy // 8) % 2).astype(bool)
    floor_px = np.where(check[..., None], [200, 190, 160], [90, 110, 140]).astype(np.uint8)
    # Back wall normal map: bumps n ∝ (−a·2π·cos(2πx·k)/…): a height h = a·sin(2πkx)·sin(2πky)
    # gives the tangent-space normal (−∂h/∂x, −∂h/∂y, 1) normalised (y up in the image).
    k, a = 4, 0.03
    u = (xx + 0.5) / n
    v = (yy + 0.5) / n           # image rows run down: "up" is −v
    hx = a * 2 * math.pi * k * np.cos(2 * math.pi * k * u) * np.sin(2 * math.pi * k * v)
    hy = -a * 2 * math.pi * k * np.sin(2 * math.pi * k * u) * np.cos(2 * math.pi * k * v)
    nn = np.stack([-hx, -hy, np.ones_like(hx)], axis=-1)
    nn /= np.linalg.norm(nn, axis=-1, keepdims=True)
    normal_px = np.clip(np.round((nn * 0.5 + 0.5) * 255), 0, 255).astype(np.uint8)
    # Light: 2×2 warm/cool quarters.
    light_px = np.array([[[255, 220, 180], [180, 200, 255]],
                         [[230, 255, 200], [255, 255, 255]]], dtype=np.uint8)
    # Stripes for a box: 8 vertical stripes of blue and white.
    stripes = np.where(((xx // 8) % 2 == 0)[..., None], [40, 70, 200], [230, 230, 230]).astype(np.uint8)
    images = [png(floor_px), png(normal_px), png(light_px), png(stripes)]
    ior1 = {"KHR_materials_ior": {"ior": 1.0}}

    def diffuse(name, color, **extra):
        m = {"name": name, "extensions": dict(ior1), "pbrMetallicRoughness": {
            "baseColorFactor": list(color) + [1.0], "metallicFactor": 0.0, "roughnessFactor": 1.0}}
        for key, val in extra.items():
            if key == "base":
                m["pbrMetallicRoughness"]["baseColorTexture"] = val
            else:
                m[key] = val
        return m

    materials = [
        diffuse("white", (0.75, 0.75, 0.75)),
        diffuse("red", (0.65, 0.06, 0.05)),
        diffuse("green", (0.12, 0.45, 0.09)),
        diffuse("floor", (1, 1, 1), base={"index": 0}),
        diffuse("bumpy", (0.75, 0.75, 0.75), normalTexture={"index": 1, "scale": 1.0}),
        {"name": "light", "emissiveFactor": [1.0, 1.0, 1.0], "emissiveTexture": {"index": 2},
         "extensions": {"KHR_materials_emissive_strength": {"emissiveStrength": 12.0}, **ior1},
         "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0}},
        {"name": "gold", "pbrMetallicRoughness": {
            "baseColorFactor": [0.9, 0.7, 0.4, 1.0], "metallicFactor": 1.0, "roughnessFactor": 0.4}},
        diffuse("stripes", (1, 1, 1), base={"index": 3}),
    ]
    room = [
        ("white", [((-1, 2, -1), (2, 0, 0), (0, 0, 2))]),          # ceiling (faces down)
        ("bumpy", [((-1, 0, -1), (2, 0, 0), (0, 2, 0))]),          # back wall (faces +z)
        ("red", [((-1, 0, 1), (0, 0, -2), (0, 2, 0))]),            # left (faces +x)
        ("green", [((1, 0, -1), (0, 0, 2), (0, 2, 0))]),           # right (faces −x)
        ("floor", [((-1, 0, 1), (2, 0, 0), (0, 0, -2))]),          # floor (faces up)
        ("light", [((-0.35, 1.98, -0.35), (0.7, 0, 0), (0, 0, 0.7))]),
    ]
    names = [m["name"] for m in materials]
    # A unit cube [−0.5, 0.5]³ with outward faces.
    cube = [
        ((-0.5, -0.5, 0.5), (1, 0, 0), (0, 1, 0)), ((0.5, -0.5, -0.5), (-1, 0, 0), (0, 1, 0)),
        ((0.5, -0.5, 0.5), (0, 0, -1), (0, 1, 0)), ((-0.5, -0.5, -0.5), (0, 0, 1), (0, 1, 0)),
        ((-0.5, 0.5, 0.5), (1, 0, 0), (0, 0, -1)), ((-0.5, -0.5, -0.5), (1, 0, 0), (0, 0, 1)),
    ]
    nodes = []
    for name, quads in room:
        nodes.append({"name": name, "mesh": b.mesh(quads, names.index(name), name)})
    nodes.append({"name": "goldbox", "mesh": b.mesh(cube, names.index("gold"), "goldbox"),
                  "translation": [-0.35, 0.6, -0.3], "rotation": [0, 0.2588190, 0, 0.9659258],
                  "scale": [0.55, 1.2, 0.55]})
    nodes.append({"name": "stripebox", "mesh": b.mesh(cube, names.index("stripes"), "stripebox"),
                  "translation": [0.4, 0.3, 0.3], "rotation": [0, -0.2588190, 0, 0.9659258],
                  "scale": [0.6, 0.6, 0.6]})
    nodes.append({"name": "eye", "camera": 0, "translation": [0, 1, 3.6]})
    views = [b.view(data) for data in images]
    doc = {
        "asset": {"version": "2.0", "generator": "luch benches/peers/gltf_assets.py"},
        "extensionsUsed": ["KHR_materials_emissive_strength", "KHR_materials_ior"],
        "scene": 0, "scenes": [{"nodes": list(range(len(nodes)))}], "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {
            "yfov": 0.6981317, "aspectRatio": 4 / 3, "znear": 0.01}}],
        "meshes": b.meshes, "materials": materials,
        "samplers": [{"magFilter": 9728, "minFilter": 9728}, {"magFilter": 9729}],
        "textures": [{"source": 0, "sampler": 0}, {"source": 1, "sampler": 1},
                     {"source": 2, "sampler": 0}, {"source": 3, "sampler": 0}],
        "images": [{"bufferView": v, "mimeType": "image/png"} for v in views],
        "accessors": b.accessors, "bufferViews": b.views, "buffers": [{"byteLength": len(b.bin)}],
    }
    with open(os.path.join(out_dir, "cornell_tex.glb"), "wb") as f:
        f.write(glb(doc, b.bin))


if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    textured(OUT)
    cornell(OUT)
    for name in sorted(os.listdir(OUT)):
        print(name, os.path.getsize(os.path.join(OUT, name)))
