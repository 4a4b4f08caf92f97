#!/bin/bash
# luch and Mitsuba 3 (llvm_ad_rgb) on the same scene, interleaved in one session (ratios are
# what matters on a shared machine). Usage: benches/peers/interleave.sh [ROUNDS]
# Needs: target/release/luch (cargo build --release), the venv of benches/peers/mitsuba.py
# (the script installs it), ../shared/data/cornell, and the glass reference made by
#   python3 benches/peers/mitsuba.py --scene glass --make-reference /work/refs/glass_ref_512.exr ...
# (see benches/peers/README.md). Writes CSVs to ${OUT:-/tmp/luch-interleave}.
set -eu
cd "$(dirname "$0")/../.."
ROUNDS=${1:-3}
OUT=${OUT:-/tmp/luch-interleave}
PY=${PY:-/tmp/luch-peers-venv/bin/python}
CREF=../shared/data/cornell/cornell_box_ref.exr
GREF=${GLASS_REF:-/work/refs/glass_ref_512.exr}
mkdir -p "$OUT"
rm -f "$OUT"/*.csv
for r in $(seq 1 "$ROUNDS"); do
  target/release/luch converge scenes/cornell.toml --reference "$CREF" --spp 64 --threads 2 --seed "$r" --csv "$OUT/cornell_luch.csv" | tail -3
  "$PY" benches/peers/mitsuba.py --spp 64 --variants llvm_ad_rgb --threads 2 --seed "$r" --csv "$OUT/cornell_mitsuba.csv" 2>&1 | tail -2
  target/release/luch converge scenes/glass.toml --reference "$GREF" --spp 64 --threads 2 --seed "$r" --csv "$OUT/glass_luch.csv" | tail -3
  "$PY" benches/peers/mitsuba.py --scene glass --spp 64 --variants llvm_ad_rgb --threads 2 --seed "$r" --csv "$OUT/glass_mitsuba.csv" 2>&1 | tail -2
done
