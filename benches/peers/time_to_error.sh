#!/bin/bash
# Issue 8's target, measured directly: the error Mitsuba 3's best variant (llvm_ad_rgb) reaches in
# about 60 s of wall time, and the wall time luch needs to reach the same error, on the same
# 2 threads, in one session (Mitsuba first, then luch, then Mitsuba again to see drift).
# Usage: benches/peers/time_to_error.sh [cornell|glass128]
#   cornell : scenes/cornell.toml, 512x512, against ../shared/data/cornell/cornell_box_ref.exr
#   glass128: scenes/glass.toml at 128x128, against tests/data/glass_ref_128.exr (22016 spp)
# Needs target/release/luch and the venv of benches/peers/mitsuba.py (the script makes it).
# Env: SPP_M (Mitsuba's sample count, default chosen for ~60 s), LUCH_SPP (luch's list),
# SAMPLER (luch's --sampler: sobol, the default since issue 15, or independent; the default
# LUCH_SPP lists bracket Mitsuba's error for each), OUT (CSV directory, default /tmp/luch-target),
# CYCLES_SPP (cornell only: also render with Blender's Cycles at these sample counts, between
# luch and the second Mitsuba run, with benches/peers/cycles_cornell.py; e.g. 64,128,256).
set -eu
cd "$(dirname "$0")/../.."
SCENE=${1:-cornell}
OUT=${OUT:-/tmp/luch-target}
SAMPLER=${SAMPLER:-sobol}
PY=${PY:-/tmp/luch-peers-venv/bin/python}
[ -x "$PY" ] || PY=python3
mkdir -p "$OUT"
case "$SCENE" in
  cornell)
    REF=../shared/data/cornell/cornell_box_ref.exr
    LUCH_SCENE=scenes/cornell.toml
    MARGS=(--scene cornell)
    SPP_M=${SPP_M:-256}
    if [ "$SAMPLER" = sobol ]; then LUCH_SPP=${LUCH_SPP:-32,48,64,96,128}
    else LUCH_SPP=${LUCH_SPP:-192,224,256,288,320}; fi
    ;;
  glass128)
    REF=tests/data/glass_ref_128.exr
    LUCH_SCENE="$OUT/glass128.toml"
    sed 's/^width = 512/width = 128/; s/^height = 512/height = 128/' scenes/glass.toml >"$LUCH_SCENE"
    MARGS=(--scene glass --resolution 128 --reference "$REF")
    SPP_M=${SPP_M:-2560}
    if [ "$SAMPLER" = sobol ]; then LUCH_SPP=${LUCH_SPP:-896,1280,1792,2560}
    else LUCH_SPP=${LUCH_SPP:-1792,2560,3328}; fi
    ;;
  *) echo "unknown scene '$SCENE' (cornell or glass128)" >&2; exit 2 ;;
esac
# luch converge reads the scene's relative paths from the scene's own directory; glass.toml has none.
rm -f "$OUT/${SCENE}_luch.csv" "$OUT/${SCENE}_mitsuba.csv"
"$PY" benches/peers/mitsuba.py "${MARGS[@]}" --spp "$SPP_M" --variants llvm_ad_rgb --threads 2 \
  --seed 1 --csv "$OUT/${SCENE}_mitsuba.csv" 2>&1 | tail -2
target/release/luch converge "$LUCH_SCENE" --reference "$REF" --spp "$LUCH_SPP" --threads 2 \
  --seed 1 --sampler "$SAMPLER" --csv "$OUT/${SCENE}_luch.csv"
rm -f "$OUT/${SCENE}_cycles.csv"
if [ -n "${CYCLES_SPP:-}" ] && [ "$SCENE" = cornell ]; then
  python3 -W ignore benches/peers/cycles_cornell.py --spp "$CYCLES_SPP" --threads 2 --seed 1 \
    --out "$OUT/cycles" --csv "$OUT/${SCENE}_cycles.csv" 2>&1 | grep -A20 '^ *spp'
fi
"$PY" benches/peers/mitsuba.py "${MARGS[@]}" --spp "$SPP_M" --variants llvm_ad_rgb --threads 2 \
  --seed 2 --csv "$OUT/${SCENE}_mitsuba.csv" 2>&1 | tail -2
# luch's time at Mitsuba's RMSE: log-log interpolation between the bracketing luch points.
python3 - "$OUT/${SCENE}_mitsuba.csv" "$OUT/${SCENE}_luch.csv" "$OUT/${SCENE}_cycles.csv" <<'PYEOF'
import csv, math, os, sys


def points(path):
    rows = sorted(csv.DictReader(open(path)), key=lambda r: float(r["seconds"]))
    return [(float(x["seconds"]), float(x["rmse"])) for x in rows]


def time_at(pts, target):
    """Seconds to reach RMSE `target`, log-log between the bracketing points (None if none)."""
    for (t0, e0), (t1, e1) in zip(pts, pts[1:]):
        if e0 >= target >= e1:
            f = (math.log(target) - math.log(e0)) / (math.log(e1) - math.log(e0))
            return math.exp(math.log(t0) + f * (math.log(t1) - math.log(t0)))
    return None


m = list(csv.DictReader(open(sys.argv[1])))
luch = points(sys.argv[2])
cycles = points(sys.argv[3]) if os.path.exists(sys.argv[3]) else None
for r in m:
    target, ms = float(r["rmse"]), float(r["seconds"])
    head = f"Mitsuba seed {r['seed']}: RMSE {target:.5g} in {ms:.1f} s"
    if cycles is not None:
        t = time_at(cycles, target)
        if t is None:
            print(f"{head}; Cycles' points do not bracket it "
                  f"({', '.join(f'{e:.5g} in {s:.1f} s' for s, e in cycles)})")
        else:
            print(f"{head}; Cycles reaches it in {t:.1f} s (Mitsuba/Cycles {ms / t:.2f}x)")
    t = time_at(luch, target)
    if t is None:
        print(f"{head}; luch's points do not bracket it")
    else:
        print(f"{head}; luch reaches it in {t:.1f} s "
              f"(ratio {ms / t:.2f}x; scaled to a 60-s Mitsuba run: {60 * t / ms:.1f} s)")
PYEOF
