#!/usr/bin/env bash
# Submit a luch render to Slurm as a job array of sample-range shards plus a merge job chained
# after it with --dependency=afterok. Prints the job ids (ARRAY_JOB=..., MERGE_JOB=...; `eval`-able).
#
#   deploy/slurm/submit.sh --scene SCENE --shards N --spp S --out-dir DIR --luch BIN \
#       [--output IMAGE] [--cpus-per-task C] [--max-running M] [--merge-arg ARG]... [-- EXTRA...]
#
#   --scene        scene file (on a filesystem every node sees)
#   --shards N     number of array tasks; task I renders samples [floor(I*S/N), floor((I+1)*S/N))
#   --spp S        samples per pixel in all
#   --out-dir DIR  shared directory: DIR/parts/*.lpart, DIR/logs/, DIR/stats/, DIR/job.env
#   --luch BIN     the luch binary the nodes run
#   --output IMAGE the merged image, .exr, .png or .lpart (default DIR/image.exr)
#   --cpus-per-task C  cores per shard, passed to luch as --threads (default 1)
#   --max-running M    at most M shards running at once (sbatch --array=0-(N-1)%M)
#   --merge-arg ARG    an argument for `luch merge` (e.g. --allow-gaps); repeatable
#   -- ...         passed to every `luch render` (e.g. --width 1920 --height 1080 --seed 7)
#
# Other sbatch options come from sbatch's own environment variables, which apply to both jobs:
# SBATCH_PARTITION, SBATCH_ACCOUNT, SBATCH_TIMELIMIT, SBATCH_QOS, ...
# The settings are saved to DIR/job.env so that deploy/slurm/rerun.sh DIR K re-runs shard K alone.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

usage() {
    sed -n '5,17p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}
die() { echo "submit.sh: $*" >&2; exit 2; }

SCENE='' SHARDS='' SPP='' OUTDIR='' LUCH='' OUTPUT='' CPUS=1 MAXRUN=''
MERGE_ARGS=()
while [ $# -gt 0 ]; do
    case $1 in
    --scene) SCENE=${2:?--scene needs a value}; shift 2 ;;
    --shards) SHARDS=${2:?--shards needs a value}; shift 2 ;;
    --spp) SPP=${2:?--spp needs a value}; shift 2 ;;
    --out-dir) OUTDIR=${2:?--out-dir needs a value}; shift 2 ;;
    --luch) LUCH=${2:?--luch needs a value}; shift 2 ;;
    --output) OUTPUT=${2:?--output needs a value}; shift 2 ;;
    --cpus-per-task) CPUS=${2:?--cpus-per-task needs a value}; shift 2 ;;
    --max-running) MAXRUN=${2:?--max-running needs a value}; shift 2 ;;
    --merge-arg) MERGE_ARGS+=("${2:?--merge-arg needs a value}"); shift 2 ;;
    --) shift; break ;;
    -h | --help) usage ;;
    *) die "unknown argument '$1' (see --help)" ;;
    esac
done
EXTRA=("$@")

for v in "$SCENE" "$SHARDS" "$SPP" "$OUTDIR" "$LUCH"; do
    [ -n "$v" ] || die "--scene, --shards, --spp, --out-dir and --luch are required (see --help)"
done
for v in "--shards=$SHARDS" "--spp=$SPP" "--cpus-per-task=$CPUS" ${MAXRUN:+"--max-running=$MAXRUN"}; do
    case ${v#*=} in '' | *[!0-9]* | 0) die "${v%%=*} must be a positive integer, not '${v#*=}'" ;; esac
done
[ "$SHARDS" -le "$SPP" ] || die "--shards $SHARDS is more than --spp $SPP: some shards would render no sample"
[ -f "$SCENE" ] || die "--scene $SCENE: no such file"
[ -x "$LUCH" ] || die "--luch $LUCH: not an executable file"
command -v sbatch >/dev/null || die "sbatch not found (is this a Slurm login node?)"

# Absolute paths: the jobs run from sbatch's spool with the submit directory as their cwd.
SCENE=$(realpath "$SCENE")
LUCH=$(realpath "$LUCH")
mkdir -p "$OUTDIR/parts" "$OUTDIR/logs" "$OUTDIR/stats"
OUTDIR=$(realpath "$OUTDIR")
OUTPUT=${OUTPUT:-$OUTDIR/image.exr}
mkdir -p "$(dirname "$OUTPUT")"
OUTPUT=$(realpath "$OUTPUT")

ARRAY_JOB=$(sbatch --parsable --array=0-$((SHARDS - 1))${MAXRUN:+%$MAXRUN} --cpus-per-task="$CPUS" \
    --output="$OUTDIR/logs/shard-%a.log" \
    "$here/shard.sbatch" "$LUCH" "$SCENE" "$SHARDS" "$SPP" "$OUTDIR" "${EXTRA[@]}")
ARRAY_JOB=${ARRAY_JOB%%;*} # --parsable prints "id" or "id;cluster"
MERGE_JOB=$(sbatch --parsable --dependency=afterok:"$ARRAY_JOB" \
    --output="$OUTDIR/logs/merge.log" \
    "$here/merge.sbatch" "$LUCH" "$OUTDIR" "$SHARDS" "$OUTPUT" "${MERGE_ARGS[@]}")
MERGE_JOB=${MERGE_JOB%%;*}

{
    echo "# written by deploy/slurm/submit.sh on $(date -u +%FT%TZ); read by deploy/slurm/rerun.sh"
    printf 'LUCH=%q\nSCENE=%q\nSHARDS=%q\nSPP=%q\nOUTDIR=%q\nOUTPUT=%q\nCPUS=%q\n' \
        "$LUCH" "$SCENE" "$SHARDS" "$SPP" "$OUTDIR" "$OUTPUT" "$CPUS"
    printf 'EXTRA=('; for a in "${EXTRA[@]}"; do printf ' %q' "$a"; done; printf ' )\n'
    printf 'MERGE_ARGS=('; for a in "${MERGE_ARGS[@]}"; do printf ' %q' "$a"; done; printf ' )\n'
    printf 'ARRAY_JOB=%q\nMERGE_JOB=%q\n' "$ARRAY_JOB" "$MERGE_JOB"
} >"$OUTDIR/job.env"

echo "ARRAY_JOB=$ARRAY_JOB"
echo "MERGE_JOB=$MERGE_JOB"
