#!/usr/bin/env bash
# The merge of a luch job array's parts, chained after it (deploy/slurm/submit.sh submits it):
#
#   sbatch --dependency=afterok:ARRAY_JOB_ID merge.sbatch LUCH OUTDIR N OUTPUT [EXTRA MERGE ARGS...]
#
# afterok on an array job waits for every task to succeed; if one fails, this job stays pending
# (reason DependencyNeverSatisfied) until the failed shard is re-run and the dependency is
# pointed at the re-run (deploy/slurm/rerun.sh does both), or it is cancelled.
# It merges OUTDIR/parts/part-00000-of-NNNNN.lpart ... part-(N-1) into OUTPUT (.exr, .png or
# .lpart, by luch merge) and writes OUTDIR/merge-stats.json. Every part is named on the command
# line, so a missing one is an error naming the shard, not a silently smaller image
# (EXTRA MERGE ARGS may say --allow-gaps to merge what is there on purpose).
#
# A tree of merges, for many shards (merging is associative: the same bytes):
#   sbatch --array=0-(G-1) --dependency=afterok:ARRAY merge.sbatch --fan-in K LUCH OUTDIR N -
#       task g merges parts [g*K, min((g+1)*K, N)) into OUTDIR/groups/group-GGGGG-of-GGGGG.lpart
#       (G = ceil(N/K)), its stats into OUTDIR/stats/group-GGGGG.json;
#   sbatch --dependency=afterok:GROUPS merge.sbatch --fan-in K LUCH OUTDIR N OUTPUT
#       (not an array task) merges the G groups into OUTPUT.
#SBATCH --job-name=luch-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail

FAN_IN=''
if [ "${1:-}" = --fan-in ]; then
    FAN_IN=${2:-}
    shift 2 || true
fi
if [ $# -lt 4 ]; then
    echo "usage: sbatch --dependency=afterok:JOBID $0 [--fan-in K] LUCH OUTDIR N OUTPUT [EXTRA MERGE ARGS...]" >&2
    exit 2
fi
LUCH=$1 OUTDIR=$2 SHARDS=$3 OUTPUT=$4
shift 4
for v in "N=$SHARDS" ${FAN_IN:+"--fan-in=$FAN_IN"}; do
    case ${v#*=} in '' | *[!0-9]* | 0)
        echo "merge.sbatch: ${v%%=*} must be a positive integer, not '${v#*=}'" >&2
        exit 2
        ;;
    esac
done

allow_gaps=0
for a in "$@"; do [ "$a" = --allow-gaps ] && allow_gaps=1; done

part_of() { printf '%s/parts/part-%05d-of-%05d.lpart' "$OUTDIR" "$1" "$SHARDS"; }
group_of() { printf '%s/groups/group-%05d-of-%05d.lpart' "$OUTDIR" "$1" "$GROUPS_N"; }

# The inputs of this merge: what (shards or groups), the file of index i, and the index range.
if [ -z "$FAN_IN" ]; then
    what=shards file_of=part_of lo=0 hi=$SHARDS
    out=$OUTPUT stats=$OUTDIR/merge-stats.json
else
    GROUPS_N=$(((SHARDS + FAN_IN - 1) / FAN_IN))
    if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
        g=$SLURM_ARRAY_TASK_ID
        if [ "$g" -ge "$GROUPS_N" ]; then
            echo "merge.sbatch: group $g is out of range: $SHARDS shards in groups of $FAN_IN make $GROUPS_N" >&2
            exit 2
        fi
        what=shards file_of=part_of lo=$((g * FAN_IN)) hi=$(((g + 1) * FAN_IN))
        [ "$hi" -le "$SHARDS" ] || hi=$SHARDS
        out=$(group_of "$g") stats=$(printf '%s/stats/group-%05d.json' "$OUTDIR" "$g")
        mkdir -p "$OUTDIR/groups" "$OUTDIR/stats"
    else
        what=groups file_of=group_of lo=0 hi=$GROUPS_N
        out=$OUTPUT stats=$OUTDIR/merge-stats.json
    fi
fi

inputs=()
missing=()
for ((i = lo; i < hi; i++)); do
    p=$($file_of "$i")
    if [ -f "$p" ]; then inputs+=("$p"); else missing+=("$i"); fi
done
if [ ${#missing[@]} -gt 0 ]; then
    list=$(IFS=,; echo "${missing[*]}")
    if [ $allow_gaps = 0 ]; then
        echo "merge.sbatch: ${#missing[@]} of $((hi - lo)) $what missing: $list ($OUTDIR)" >&2
        [ $what = shards ] && echo "merge.sbatch: re-run them with deploy/slurm/rerun.sh $OUTDIR $list" >&2
        exit 1
    fi
    echo "merge.sbatch: --allow-gaps: merging ${#inputs[@]} of $((hi - lo)) $what (missing $list)" >&2
    if [ ${#inputs[@]} = 0 ]; then
        if [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
            echo "merge.sbatch: --allow-gaps: group ${SLURM_ARRAY_TASK_ID} has no part: no group file" >&2
            exit 0
        fi
        echo "merge.sbatch: nothing to merge" >&2
        exit 1
    fi
fi

mkdir -p "$(dirname "$out")"
echo "luch merge of ${#inputs[@]} $what ($lo..$((hi - 1))) on $(hostname) -> $out"
start=$(date +%s.%N)
"$LUCH" merge "${inputs[@]}" --out "$out" --stats "$stats" "$@"
end=$(date +%s.%N)
echo "luch merge done in $(awk "BEGIN { printf \"%.2f\", $end - $start }") s: $(stat -c %s "$out") bytes"
