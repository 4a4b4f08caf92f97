#!/usr/bin/env python3
"""MSE of images against a reference over the whole image and over a pixel window.

Used for docs/converge.md, "SPPM (issue 17)": the glass scene's caustic under the glass sphere
is rows 108..121, columns 80..103 of the 128x128 image.

    python benches/peers/region_mse.py --reference tests/data/glass_ref_128.exr \
        --window 80,108,24,14 a.exr b.exr ...

With --reference A.exr,B.exr (independent renders of the same scene) the reference is their
mean, and the script prints that mean's own expected MSE, MSE(A, B)/4 (for two independent
unbiased images of variance v each, E[(A - B)^2] = 2v and the mean's variance is v/2): the
part of every MSE below that comes from the reference's noise. Used for docs/converge.md,
"SPPM on the caustic and gap scenes".

With --pairs, each argument is two independent renders A.exr,B.exr of the same estimator and
no reference is needed: the expected MSE of an unbiased estimator is its variance, estimated
as mean((A - B)^2)/2 (docs/converge.md, "Shadow segments before evaluations"):

    python benches/peers/region_mse.py --pairs path_1.exr,path_2.exr bdpt_1.exr,bdpt_2.exr

With --pairs and --reference R.exr (or R1.exr,R2.exr, their mean), the relative variance is
printed too, the expectation of luch converge's relMSE = mean((img - ref)^2 / (ref^2 + 0.01))
for an unbiased image: mean((A - B)^2 / 2 / (R^2 + 0.01)). R only weights the pixels (the same
weights for every estimator), so its own noise adds nothing. --top K names the K pixels that
hold most of each figure (x, y and their share).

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

# luch converge's relMSE epsilon (src/report/metrics.rs, RELMSE_EPSILON).
RELMSE_EPSILON = 0.01


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reference")
    ap.add_argument("--window", help="X,Y,W,H")
    ap.add_argument("--pairs", action="store_true", help="arguments are A.exr,B.exr pairs")
    ap.add_argument("--top", type=int, default=0, help="with --pairs: the K largest pixels")
    ap.add_argument("images", nargs="+")
    a = ap.parse_args()
    mi.set_variant("scalar_rgb")

    def rd(p):
        return np.array(mi.Bitmap(p), dtype=np.float64)[..., :3]

    if a.pairs:
        weight = None
        if a.reference is not None:
            refs = [rd(p) for p in a.reference.split(",")]
            weight = 1.0 / ((sum(refs) / len(refs)) ** 2 + RELMSE_EPSILON)

        def top(per_pixel):
            order = np.argsort(per_pixel, axis=None)[::-1][: a.top]
            total = per_pixel.sum()
            return ", ".join(
                f"({i % per_pixel.shape[1]}, {i // per_pixel.shape[1]}) "
                f"{per_pixel.flat[i] / total:.1%}"
                for i in order
            )

        for pair in a.images:
            ab = pair.split(",")
            if len(ab) != 2:
                sys.exit(f"--pairs: {pair!r} is not A.exr,B.exr")
            half_d2 = (rd(ab[0]) - rd(ab[1])) ** 2 / 2
            line = f"{pair}: variance of one render {np.mean(half_d2):.4e}"
            if weight is not None:
                line += f", relative variance {np.mean(half_d2 * weight):.4e}"
            print(line)
            if a.top > 0:
                print(f"  largest pixels, variance: {top(half_d2.sum(axis=2))}")
                if weight is not None:
                    print(f"  largest pixels, relative: {top((half_d2 * weight).sum(axis=2))}")
        return
    if a.reference is None or a.window is None:
        sys.exit("--reference and --window are needed (or --pairs)")

    refs = [rd(p) for p in a.reference.split(",")]
    ref = sum(refs) / len(refs)
    x, y, w, h = (int(v) for v in a.window.split(","))
    win = (slice(y, y + h), slice(x, x + w))
    if len(refs) == 2:
        d = refs[0] - refs[1]
        print(
            f"reference (mean of 2): its own expected MSE, whole image "
            f"{np.mean(d ** 2) / 4:.4e}, window {np.mean(d[win] ** 2) / 4:.4e}; "
            f"window mean {np.mean(ref[win]):.5f}"
        )
    elif len(refs) > 2:
        sys.exit("--reference: one image, or two independent renders A.exr,B.exr")
    for p in a.images:
        img = rd(p)
        whole = np.mean((img - ref) ** 2)
        part = np.mean((img[win] - ref[win]) ** 2)
        print(
            f"{p}: whole-image MSE {whole:.4e}, window MSE {part:.4e}, "
            f"window mean {np.mean(img[win]):.5f}"
        )


if __name__ == "__main__":
    main()
