#!/usr/bin/env bash
# Submit a luch render to Slurm as a job array of sample-range shards plus a merge job chained
# after it with --dependency=afterok. Prints the job ids (ARRAY_JOB=..., MERGE_JOB=...; `eval`-able).
#
#   deploy/slurm/submit.sh --scene SCENE --shards N --spp S --out-dir DIR --luch BIN \
#       [--output IMAGE] [--cpus-per-task C] [--max-running M] [--fan-in K] [--merge-arg ARG]...
#       [-- EXTRA...]
#
#   --scene        scene file (on a filesystem every node sees)
#   --shards N     number of array tasks; task I renders samples [floor(I*S/N), floor((I+1)*S/N))
#   --spp S        samples per pixel in all
#   --out-dir DIR  shared directory: DIR/parts/*.lpart, DIR/logs/, DIR/stats/, DIR/job.env
#   --luch BIN     the luch binary the nodes run
#   --output IMAGE the merged image, .exr, .png or .lpart (default DIR/image.exr)
#   --cpus-per-task C  cores per shard, passed to luch as --threads (default 1)
#   --max-running M    at most M shards running at once (sbatch --array=0-(N-1)%M)
#   --fan-in K         merge as a tree: an array of ceil(N/K) merges of K parts each, then the
#                      merge of those (the same bytes; for many shards). Default: one merge
#   --merge-arg ARG    an argument for `luch merge` (e.g. --allow-gaps); repeatable
#   -- ...         passed to every `luch render` (e.g. --width 1920 --height 1080 --seed 7)
#
# Other sbatch options come from sbatch's own environment variables, which apply to both jobs:
# SBATCH_PARTITION, SBATCH_ACCOUNT, SBATCH_TIMELIMIT, SBATCH_QOS, ...
# The settings are saved to DIR/job.env so that deploy/slurm/rerun.sh DIR K re-runs shard K alone.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source-path=SCRIPTDIR source=lib.sh
. "$here/lib.sh"

usage() {
    sed -n '5,20p' "$0" | sed 's/^# \{0,1\}//' >&2
    exit 2
}
die() { echo "submit.sh: $*" >&2; exit 2; }

SCENE='' SHARDS='' SPP='' OUTDIR='' LUCH='' OUTPUT='' CPUS=1 MAXRUN='' FAN_IN=''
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
    --fan-in) FAN_IN=${2:?--fan-in needs a value}; shift 2 ;;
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
for v in "--shards=$SHARDS" "--spp=$SPP" "--cpus-per-task=$CPUS" ${MAXRUN:+"--max-running=$MAXRUN"} ${FAN_IN:+"--fan-in=$FAN_IN"}; do
    case ${v#*=} in '' | *[!0-9]* | 0) die "${v%%=*} must be a positive integer, not '${v#*=}'" ;; esac
done
[ -z "$FAN_IN" ] || [ "$FAN_IN" -ge 2 ] || die "--fan-in must be at least 2"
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
submit_merges "$ARRAY_JOB"
save_job_env

echo "ARRAY_JOB=$ARRAY_JOB"
echo "GROUP_JOB=$GROUP_JOB"
echo "MERGE_JOB=$MERGE_JOB"
