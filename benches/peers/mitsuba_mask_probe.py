#!/usr/bin/env python3
"""What Mitsuba 3.9.1 does with a fractional `mask` (issue 14; scenes/textured/README.md).

A 2x2 rectangle facing the camera, diffuse 0.5, either opaque or inside a `mask` of constant
opacity 0.4, lit by one light (directional, area, constant, envmap), with or without a black
backdrop 0.5 behind it; rendered by the `path` (max_depth 2, 3 or 6) and `direct`
integrators. Prints the centre's mean (16x16 of 32x32 pixels, 1024 spp) and masked/opaque.
A correct renderer gives 0.4 for the lit surface seen through nothing else (plus, with an
environment, 0.6 of what lies behind).

    python3 benches/peers/mitsuba_mask_probe.py     # ~30 s
"""

import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
VENV = os.environ.get("LUCH_PEERS_VENV", "/tmp/luch-peers-venv")
LLVM_PATH = "/usr/lib/x86_64-linux-gnu/libLLVM-19.so"
SKY = os.path.join(os.path.dirname(os.path.dirname(HERE)), "scenes", "textured", "sky.hdr")


def ensure_env():
    if (os.path.realpath(sys.prefix) == os.path.realpath(VENV)
            and os.environ.get("DRJIT_LIBLLVM_PATH") == LLVM_PATH):
        return
    subprocess.check_call(["bash", os.path.join(HERE, "install-mitsuba.sh")],
                          stdout=subprocess.DEVNULL)
    py = os.path.join(VENV, "bin", "python")
    os.environ["DRJIT_LIBLLVM_PATH"] = LLVM_PATH
    os.execv(py, [py, os.path.abspath(__file__), *sys.argv[1:]])


def main():
    ensure_env()
    sys.path[:] = [d for d in sys.path if os.path.abspath(d or ".") != HERE]
    import drjit as dr
    import mitsuba as mi
    import numpy as np
    mi.set_variant("llvm_ad_rgb")
    dr.set_thread_count(2)
    T = mi.ScalarTransform4f

    def scene(alpha, light, integrator, depth, backdrop):
        bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.5}}
        if alpha is not None:
            bsdf = {"type": "mask", "opacity": alpha, "bsdf": bsdf}
        d = {"type": "scene",
             "integrator": ({"type": "path", "max_depth": depth} if integrator == "path"
                            else {"type": "direct"}),
             "sensor": {"type": "perspective", "fov": 20,
                        "to_world": T().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                        "film": {"type": "hdrfilm", "width": 32, "height": 32,
                                 "rfilter": {"type": "box"}},
                        "sampler": {"type": "independent", "sample_count": 1024}},
             "rect": {"type": "rectangle", "bsdf": bsdf}}
        if backdrop:
            d["back"] = {"type": "rectangle", "to_world": T().translate([0, 0, -0.5]).scale(3),
                         "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": 0.0}}}
        if light == "directional":
            d["L"] = {"type": "directional", "direction": [0, 0, -1],
                      "irradiance": {"type": "rgb", "value": 1.0}}
        elif light == "area":
            d["L"] = {"type": "rectangle",
                      "to_world": T().look_at(origin=[2.5, 0, 2.5], target=[0, 0, 0],
                                              up=[0, 1, 0]).scale(0.5),
                      "emitter": {"type": "area", "radiance": {"type": "rgb", "value": 10.0}}}
        elif light == "constant":
            d["L"] = {"type": "constant", "radiance": {"type": "rgb", "value": 1.0}}
        else:
            d["L"] = {"type": "envmap", "filename": SKY}
        return mi.load_dict(d)

    for backdrop in (False, True):
        for light in ("directional", "area", "constant", "envmap"):
            for integrator, depth in (("path", 2), ("path", 6), ("direct", 0)):
                v = {}
                for a in (None, 0.4):
                    img = np.array(mi.render(scene(a, light, integrator, depth, backdrop), seed=3))
                    v[a] = float(img[8:24, 8:24, 0].mean())
                name = integrator + (f" {depth}" if depth else "")
                print(f"backdrop {'yes' if backdrop else 'no ':3s} {light:11s} {name:7s} "
                      f"opaque {v[None]:.5f} masked {v[0.4]:.5f} ratio {v[0.4] / v[None]:.4f}")


if __name__ == "__main__":
    main()
