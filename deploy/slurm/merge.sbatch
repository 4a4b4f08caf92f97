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
#SBATCH --job-name=luch-merge
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ $# -lt 4 ]; then
    echo "usage: sbatch --dependency=afterok:JOBID $0 LUCH OUTDIR N OUTPUT [EXTRA MERGE ARGS...]" >&2
    exit 2
fi
LUCH=$1 OUTDIR=$2 SHARDS=$3 OUTPUT=$4
shift 4
case $SHARDS in '' | *[!0-9]* | 0)
    echo "merge.sbatch: N must be a positive integer, not '$SHARDS'" >&2
    exit 2
    ;;
esac

allow_gaps=0
for a in "$@"; do [ "$a" = --allow-gaps ] && allow_gaps=1; done
parts=()
missing=()
for ((i = 0; i < SHARDS; i++)); do
    p=$(printf '%s/parts/part-%05d-of-%05d.lpart' "$OUTDIR" "$i" "$SHARDS")
    if [ -f "$p" ]; then
        parts+=("$p")
    else
        missing+=("$i")
    fi
done
if [ ${#missing[@]} -gt 0 ]; then
    list=$(IFS=,; echo "${missing[*]}")
    if [ $allow_gaps = 0 ] || [ ${#parts[@]} = 0 ]; then
        echo "merge.sbatch: ${#missing[@]} of $SHARDS parts missing in $OUTDIR/parts: shards $list" >&2
        echo "merge.sbatch: re-run them with: sbatch --array=$list shard.sbatch <the same arguments>" >&2
        exit 1
    fi
    echo "merge.sbatch: --allow-gaps: merging ${#parts[@]} of $SHARDS parts (missing shards $list)" >&2
fi

mkdir -p "$(dirname "$OUTPUT")"
echo "luch merge of ${#parts[@]} parts on $(hostname) -> $OUTPUT"
start=$(date +%s.%N)
"$LUCH" merge "${parts[@]}" --out "$OUTPUT" --stats "$OUTDIR/merge-stats.json" "$@"
end=$(date +%s.%N)
echo "luch merge done in $(awk "BEGIN { printf \"%.2f\", $end - $start }") s: $(stat -c %s "$OUTPUT") bytes"
