#!/usr/bin/env python3
"""A third opinion on scenes/caustic.toml and scenes/gap.toml: the same scene built as a
Mitsuba 3 dict (quads as `rectangle`, spheres as analytic `sphere`, diffuse -> `diffuse`
(in `twosided` where luch's is two-sided), dielectric -> `dielectric`, emissive -> a black
`diffuse` with an `area` emitter of that radiance; `perspective` camera with fov_axis "y",
box pixel filter, path tracer with luch's max_depth and rr_depth), rendered with Mitsuba's
path tracer and written as EXR, for docs/converge.md "LuxCore BIDIRCPU (issue 16)": used to
decide whether luch or LuxCore is off where the two disagree.

    DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so /tmp/luch-peers-venv/bin/python \
        benches/peers/mitsuba_toml_mean.py scenes/gap.toml --spp 1024 --seed 1 -o gap_mi.exr

Prints the image mean and the mean of rows 0..29.
"""
import argparse
import os
import sys
import tomllib

_here = os.path.dirname(os.path.abspath(__file__))
sys.path = [p for p in sys.path if os.path.abspath(p or ".") != _here]
import mitsuba as mi  # noqa: E402
import numpy as np  # noqa: E402


def rgbv(v):
    return [float(v)] * 3 if isinstance(v, (int, float)) else [float(x) for x in v]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("scene")
    ap.add_argument("--width", type=int, default=128)
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--spp", type=int, default=1024)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variant", default="llvm_ad_rgb")
    ap.add_argument("-o", "--out", required=True)
    a = ap.parse_args()
    mi.set_variant(a.variant)
    T = mi.ScalarTransform4f
    with open(a.scene, "rb") as fh:
        doc = tomllib.load(fh)
    cam = doc["camera"]
    integ = doc.get("integrator", {})
    scene = {
        "type": "scene",
        "integrator": {"type": "path", "max_depth": int(integ.get("max_depth", -1)),
                       "rr_depth": int(integ.get("rr_depth", 5))},
        "sensor": {
            "type": "perspective", "fov": float(cam["fov"]), "fov_axis": "y",
            "to_world": T().look_at(origin=cam["eye"], target=cam["look_at"], up=cam["up"]),
            "sampler": {"type": "independent", "sample_count": a.spp},
            "film": {"type": "hdrfilm", "width": a.width, "height": a.height,
                     "rfilter": {"type": "box"}, "pixel_format": "rgb"},
        },
    }
    assert rgbv(doc.get("background", {}).get("color", 0.0)) == [0.0] * 3
    bsdfs = {}
    emit = {}
    for name, m in doc["materials"].items():
        if m["type"] == "diffuse":
            b = {"type": "diffuse", "reflectance": {"type": "rgb", "value": rgbv(m["reflectance"])}}
            if m.get("two_sided"):
                b = {"type": "twosided", "bsdf": b}
        elif m["type"] == "dielectric":
            b = {"type": "dielectric", "int_ior": float(m["ior"]),
                 "ext_ior": float(m.get("ext_ior", 1.0))}
        elif m["type"] == "emissive":
            b = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.0] * 3}}
        else:
            sys.exit(f"{a.scene}: materials.{name}.type = {m['type']!r} not translated")
        bsdfs[name] = b
        if "emission" in m:
            emit[name] = {"type": "area", "radiance": {"type": "rgb", "value": rgbv(m["emission"])}}
    for i, s in enumerate(doc["shapes"]):
        if s["type"] == "quad":
            c, e1, e2 = (np.array(s[k], dtype=float) for k in ("corner", "edge1", "edge2"))
            n = np.cross(e1, e2)
            n /= np.linalg.norm(n)
            ctr = c + 0.5 * (e1 + e2)
            M = np.eye(4)
            M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = 0.5 * e1, 0.5 * e2, n, ctr
            shape = {"type": "rectangle", "to_world": T(M.tolist())}
        elif s["type"] == "sphere":
            shape = {"type": "sphere", "center": [float(x) for x in s["center"]],
                     "radius": float(s["radius"])}
        else:
            sys.exit(f"{a.scene}: shapes[{i}].type = {s['type']!r} not translated")
        shape["bsdf"] = bsdfs[s["material"]]
        if s["material"] in emit:
            shape["emitter"] = emit[s["material"]]
        scene[f"shape{i}"] = shape
    sc = mi.load_dict(scene)
    img = np.array(mi.render(sc, seed=a.seed), dtype=np.float64)[..., :3]
    mi.Bitmap(img.astype(np.float32), mi.Bitmap.PixelFormat.RGB).write(a.out)
    print(f"{a.out}: mean {img.mean():.5f} (r g b {img.mean(axis=(0, 1))}), rows 0..29 "
          f"{img[:30].mean():.5f}")


if __name__ == "__main__":
    main()
