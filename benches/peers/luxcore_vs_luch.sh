#!/usr/bin/env bash
# LuxCore BIDIRCPU against luch's BDPT and MLT on scenes/caustic.toml and scenes/gap.toml at
# 128x96, in one interleaved run on the same machine, for docs/converge.md "LuxCore BIDIRCPU
# (issue 16)". Time is user CPU seconds (the machine is shared): /usr/bin/time %U for luch,
# getrusage(RUSAGE_SELF) in-process for LuxCore, split into start-up and render.
#
#   benches/peers/luxcore_vs_luch.sh [OUTDIR]      (default /tmp/luch-luxcore-cmp)
#
# Needs target/release/luch, the references /tmp/cau/{caustic,gap}_ref128_s10{1,2}.exr (see
# docs/converge.md "SPPM on the caustic and gap scenes"), the LuxCore venv
# (install-luxcore.sh) and the Mitsuba venv (install-mitsuba.sh, to read EXR). Writes
# OUTDIR/times.tsv and the images, then prints the table (luxcore_vs_luch_table.py).
set -euo pipefail
cd "$(dirname "$0")/../.."
OUT="${1:-/tmp/luch-luxcore-cmp}"
mkdir -p "$OUT"
LUCH=target/release/luch
LPY=$(benches/peers/install-luxcore.sh)
MPY="${LUCH_PEERS_VENV:-/tmp/luch-peers-venv}/bin/python"
export DRJIT_LIBLLVM_PATH="${DRJIT_LIBLLVM_PATH:-/usr/lib/x86_64-linux-gnu/libLLVM-19.so}"
TSV="$OUT/times.tsv"
printf 'scene\trenderer\trun\tseed\tstartup_user_s\trender_user_s\timage\n' > "$TSV"

luch() {  # scene integrator spp seed
    local img="$OUT/$1_luch_$2$3_$4.exr" t
    t=$( { /usr/bin/time -f '%U' "$LUCH" render "scenes/$1.toml" --width 128 --height 96 \
        --integrator "$2" --spp "$3" --seed "$4" -q -o "$img" --threads 2 >/dev/null; } 2>&1 | tail -1)
    printf '%s\tluch\t%s %s\t%s\t0\t%s\t%s\n' "$1" "$2" "$3" "$4" "$t" "$img" >> "$TSV"
    echo "$1 luch $2 $3 seed $4: $t s user" >&2
}
lux() {  # scene sampler spp seed [rr_depth]
    local rr="${5:-}" img="$OUT/$1_lux_$2$3${5:+_rr$5}_$4.exr" j
    j=$("$LPY" benches/peers/luxcore_scenes.py "scenes/$1.toml" --width 128 --height 96 \
        --sampler "$2" --spp "$3" --seed "$4" ${rr:+--rr-depth $rr} -o "$img" 2>"$OUT/lux.err" | grep '^{') \
        || { echo "luxcore_scenes.py failed on $1 $2 $3 seed $4:" >&2; tail "$OUT/lux.err" >&2; exit 1; }
    "$MPY" -c 'import json, sys; d = json.loads(sys.argv[1]); print("\t".join([sys.argv[2],
        "luxcore", sys.argv[3], sys.argv[4], "%.3f" % (d["startup_user_s"]),
        "%.3f" % d["render_user_s"], d["out"]]))' "$j" "$1" "BIDIRCPU $2 $3${rr:+ rr$rr}" "$4" >> "$TSV"
    echo "$1 luxcore $2 $3 ${rr:+rr$rr }seed $4: $(tail -1 "$TSV" | cut -f5,6) s user (start-up, render)" >&2
}

# Interleaved: each seed runs luch and LuxCore back to back, scene by scene.
for seed in 1 2; do
    luch caustic bdpt 512 $seed
    lux caustic SOBOL 64 $seed
    luch caustic mlt 512 $seed
    lux caustic METROPOLIS 64 $seed
    luch gap bdpt 64 $seed
    lux gap SOBOL 16 $seed
    luch gap mlt 64 $seed
    lux gap METROPOLIS 16 $seed
done
# Larger LuxCore budgets (one seed) for the slope, and the gap scene with Russian roulette
# from depth 30 instead of 5 (see docs/converge.md: LuxCore's BIDIRCPU is biased there with RR
# from depth 5).
lux caustic SOBOL 256 1
lux caustic METROPOLIS 256 1
lux gap SOBOL 8 1 30
lux gap SOBOL 48 1
lux gap SOBOL 16 2 30
lux caustic SOBOL 64 2 30
"$MPY" benches/peers/luxcore_vs_luch_table.py "$TSV"
