#!/usr/bin/env bash
# Re-run failed shards of a render submitted by deploy/slurm/submit.sh, alone, and let the merge
# go on after them:
#
#   deploy/slurm/rerun.sh OUTDIR K[,K...]      e.g. rerun.sh /shared/frame42 3,17
#
# Reads OUTDIR/job.env (written by submit.sh), submits `sbatch --array=K,... shard.sbatch` with
# the same arguments, then points the merge job at it: if the merge is still pending (after a
# failed shard its afterok dependency can never be satisfied), its dependency becomes
# afterok:<the re-run>; if it is gone (finished, failed or cancelled), a new merge job is
# submitted after the re-run. Give every failed shard in one call. Prints RERUN_JOB= and MERGE_JOB=.
# Only the re-run shards render again: the parts that exist are complete (luch writes them
# atomically) and are kept.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
die() { echo "rerun.sh: $*" >&2; exit 2; }

[ $# = 2 ] || die "usage: $0 OUTDIR K[,K...]"
OUTDIR=$1 LIST=$2
[ -f "$OUTDIR/job.env" ] || die "$OUTDIR/job.env not found: was this render submitted with submit.sh?"
# shellcheck source=/dev/null
. "$OUTDIR/job.env"
case $LIST in '' | *[!0-9,]* | ,* | *, | *,,*) die "shards must be a comma-separated list of integers, not '$LIST'" ;; esac
IFS=, read -r -a ks <<<"$LIST"
for k in "${ks[@]}"; do
    [ "$k" -lt "$SHARDS" ] || die "shard $k is out of range: this render has $SHARDS shards (0..$((SHARDS - 1)))"
done

RERUN_JOB=$(sbatch --parsable --array="$LIST" --cpus-per-task="$CPUS" \
    --output="$OUTDIR/logs/shard-%a.log" --open-mode=append \
    "$here/shard.sbatch" "$LUCH" "$SCENE" "$SHARDS" "$SPP" "$OUTDIR" "${EXTRA[@]}")
RERUN_JOB=${RERUN_JOB%%;*}

state=$(scontrol show job -o "$MERGE_JOB" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' || true)
if [ "$state" = PENDING ]; then
    scontrol update JobId="$MERGE_JOB" Dependency=afterok:"$RERUN_JOB"
    echo "rerun.sh: merge job $MERGE_JOB (pending) now waits for $RERUN_JOB" >&2
else
    old=$MERGE_JOB
    MERGE_JOB=$(sbatch --parsable --dependency=afterok:"$RERUN_JOB" \
        --output="$OUTDIR/logs/merge.log" --open-mode=append \
        "$here/merge.sbatch" "$LUCH" "$OUTDIR" "$SHARDS" "$OUTPUT" "${MERGE_ARGS[@]}")
    MERGE_JOB=${MERGE_JOB%%;*}
    echo "rerun.sh: merge job $old is ${state:-gone}: submitted merge job $MERGE_JOB after $RERUN_JOB" >&2
    sed -i "s/^MERGE_JOB=.*/MERGE_JOB=$MERGE_JOB/" "$OUTDIR/job.env"
fi
echo "RERUN_JOB=$RERUN_JOB"
echo "MERGE_JOB=$MERGE_JOB"
