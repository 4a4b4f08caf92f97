#!/usr/bin/env bash
# A luch render farm on one workstation: the sample-range shards run as parallel processes with
# `xargs -P`, then `luch merge` adds them up (the same bytes as one `luch render --spp S`).
#
#   deploy/local/render.sh --scene SCENE --shards N --spp S --out-dir DIR \
#       [--luch BIN] [--jobs P] [--output IMAGE] [--resume] [-- EXTRA LUCH RENDER ARGS...]
#
#   --jobs P   shards at once (default: the number of cores); each gets cores/P threads (>= 1)
#   --luch     the luch binary (default: luch on PATH, else target/release/luch)
#   --output   the merged image, .exr/.png/.lpart (default DIR/image.exr)
#   --resume   keep the parts already in DIR/parts (luch writes them atomically: a part that
#              exists is complete) and render only the missing shards, e.g. after a crash
#   -- ...     passed to every `luch render` (e.g. --width 1920 --height 1080)
#
# Why several processes on one machine, when luch's threads already use every core? Mostly
# you would not: this is the smallest farm, to try the design, or to use a few workstations'
# worth of parts with a shared directory. Part I is DIR/parts/part-IIIII-of-NNNNN.lpart and
# its log DIR/logs/shard-I.log.
set -euo pipefail
die() { echo "render.sh: $*" >&2; exit 2; }

SCENE='' SHARDS='' SPP='' OUTDIR='' LUCH='' JOBS=$(nproc) OUTPUT='' RESUME=0
while [ $# -gt 0 ]; do
    case $1 in
    --scene) SCENE=${2:?--scene needs a value}; shift 2 ;;
    --shards) SHARDS=${2:?--shards needs a value}; shift 2 ;;
    --spp) SPP=${2:?--spp needs a value}; shift 2 ;;
    --out-dir) OUTDIR=${2:?--out-dir needs a value}; shift 2 ;;
    --luch) LUCH=${2:?--luch needs a value}; shift 2 ;;
    --jobs) JOBS=${2:?--jobs needs a value}; shift 2 ;;
    --output) OUTPUT=${2:?--output needs a value}; shift 2 ;;
    --resume) RESUME=1; shift ;;
    --) shift; break ;;
    -h | --help) sed -n '5,15p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2 ;;
    *) die "unknown argument '$1' (see --help)" ;;
    esac
done
for v in "$SCENE" "$SHARDS" "$SPP" "$OUTDIR"; do
    [ -n "$v" ] || die "--scene, --shards, --spp and --out-dir are required (see --help)"
done
for v in "--shards=$SHARDS" "--spp=$SPP" "--jobs=$JOBS"; do
    case ${v#*=} in '' | *[!0-9]* | 0) die "${v%%=*} must be a positive integer, not '${v#*=}'" ;; esac
done
[ "$SHARDS" -le "$SPP" ] || die "--shards $SHARDS is more than --spp $SPP: some shards would render no sample"
if [ -z "$LUCH" ]; then
    LUCH=$(command -v luch || echo target/release/luch)
fi
[ -x "$LUCH" ] || die "luch binary '$LUCH' is not executable (give --luch)"
[ -f "$SCENE" ] || die "--scene $SCENE: no such file"
OUTPUT=${OUTPUT:-$OUTDIR/image.exr}
THREADS=$(($(nproc) / JOBS))
[ "$THREADS" -ge 1 ] || THREADS=1

mkdir -p "$OUTDIR/parts" "$OUTDIR/logs"
part_of() { printf '%s/parts/part-%05d-of-%05d.lpart' "$OUTDIR" "$1" "$SHARDS"; }
if [ $RESUME = 0 ]; then
    rm -f "$OUTDIR"/parts/part-*-of-*.lpart
fi
todo=()
for ((i = 0; i < SHARDS; i++)); do
    [ -f "$(part_of "$i")" ] || todo+=("$i")
done
echo "render.sh: ${#todo[@]} of $SHARDS shards to render, $JOBS at once, $THREADS threads each"

# One shard; run by xargs in a child bash (so its variables and itself are exported).
shard() {
    local i=$1 part
    part=$(part_of "$i")
    if "$LUCH" render "$SCENE" --shard "$i/$SHARDS" --spp "$SPP" --threads "$THREADS" --quiet \
        --out "$part" "${EXTRA[@]}" >"$OUTDIR/logs/shard-$i.log" 2>&1; then
        echo "render.sh: shard $i/$SHARDS done"
    else
        echo "render.sh: shard $i/$SHARDS FAILED (exit $?): $OUTDIR/logs/shard-$i.log:" >&2
        tail -n 5 "$OUTDIR/logs/shard-$i.log" >&2
        return 1
    fi
}
EXTRA=("$@")
# Arrays cannot be exported: pass the extra arguments as one quoted string.
EXTRA_Q=''
for a in "${EXTRA[@]}"; do EXTRA_Q+="$(printf '%q' "$a") "; done
export LUCH SCENE SHARDS SPP THREADS OUTDIR EXTRA_Q
export -f shard part_of
status=0
if [ ${#todo[@]} -gt 0 ]; then
    # shellcheck disable=SC2016 # $EXTRA_Q and $1 are expanded by the child bash
    printf '%s\n' "${todo[@]}" |
        xargs -P "$JOBS" -I{} bash -c 'eval "EXTRA=($EXTRA_Q)"; shard "$1"' _ {} || status=$?
fi
missing=()
for ((i = 0; i < SHARDS; i++)); do
    [ -f "$(part_of "$i")" ] || missing+=("$i")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "render.sh: shards ${missing[*]} failed (xargs exit $status); run again with --resume to render only those" >&2
    exit 1
fi

parts=()
for ((i = 0; i < SHARDS; i++)); do parts+=("$(part_of "$i")"); done
"$LUCH" merge "${parts[@]}" --out "$OUTPUT" --stats "$OUTDIR/merge-stats.json"
echo "render.sh: merged $SHARDS parts into $OUTPUT"
