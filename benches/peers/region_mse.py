#!/usr/bin/env python3
"""MSE of images against a reference over the whole image and over a pixel window.

Used for docs/converge.md, "SPPM (issue 17)": the glass scene's caustic under the glass sphere
is rows 108..121, columns 80..103 of the 128x128 image.

    python benches/peers/region_mse.py --reference tests/data/glass_ref_128.exr \
        --window 80,108,24,14 a.exr b.exr ...

Reads EXR through Mitsuba's Bitmap (the peers venv, benches/peers/install-mitsuba.sh).
"""
import argparse
import os
import sys

# benches/peers/mitsuba.py would shadow the package: drop this directory from the path.
_here = os.path.dirname(os.path.abspath(__file__))
sys.path = [p for p in sys.path if os.path.abspath(p or ".") != _here]
import mitsuba as mi  # noqa: E402
import numpy as np  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference", required=True)
    ap.add_argument("--window", required=True, help="X,Y,W,H")
    ap.add_argument("images", nargs="+")
    a = ap.parse_args()
    mi.set_variant("scalar_rgb")

    def rd(p):
        return np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]

    ref = rd(a.reference)
    x, y, w, h = (int(v) for v in a.window.split(","))
    win = (slice(y, y + h), slice(x, x + w))
    for p in a.images:
        img = rd(p)
        whole = np.mean((img - ref) ** 2)
        part = np.mean((img[win] - ref[win]) ** 2)
        print(f"{p}: whole-image MSE {whole:.4e}, window MSE {part:.4e}")


if __name__ == "__main__":
    main()
