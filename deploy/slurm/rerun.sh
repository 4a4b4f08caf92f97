#!/usr/bin/env bash
# Re-run failed shards of a render submitted by deploy/slurm/submit.sh, alone, and let the merge
# go on after them:
#
#   deploy/slurm/rerun.sh OUTDIR K[,K...]      e.g. rerun.sh /shared/frame42 3,17
#
# Reads OUTDIR/job.env (written by submit.sh), submits `sbatch --array=K,... shard.sbatch` with
# the same arguments, then points the merge at it: if the job after the shards (the merge, or
# the group merges of a --fan-in tree) is still pending (after a failed shard its afterok
# dependency can never be satisfied), its dependency becomes afterok:<the re-run>; if it is gone
# (finished, failed or cancelled), the merge stage is submitted again after the re-run. Give
# every failed shard in one call. Prints RERUN_JOB=, GROUP_JOB= and MERGE_JOB=.
# Only the re-run shards render again: the parts that exist are complete (luch writes them
# atomically) and are kept.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
# shellcheck source-path=SCRIPTDIR source=lib.sh
. "$here/lib.sh"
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

# The job right after the shards: the group merges of a tree, else the merge.
next=${GROUP_JOB:-$MERGE_JOB}
state=$(scontrol show job -o "$next" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort -u | tr '\n' ' ' || true)
if [ "$state" = "PENDING " ]; then
    scontrol update JobId="$next" Dependency=afterok:"$RERUN_JOB"
    echo "rerun.sh: job $next (pending) now waits for $RERUN_JOB" >&2
else
    # Gone (finished, failed, cancelled) or partly run: the merge stage again, after the re-run.
    old=$next
    for j in ${GROUP_JOB:-} "$MERGE_JOB"; do scancel "$j" 2>/dev/null || true; done
    submit_merges "$RERUN_JOB"
    echo "rerun.sh: job $old was '${state:-gone}': submitted the merge again after $RERUN_JOB (${GROUP_JOB:+groups $GROUP_JOB, }merge $MERGE_JOB)" >&2
fi
save_job_env
echo "RERUN_JOB=$RERUN_JOB"
echo "GROUP_JOB=$GROUP_JOB"
echo "MERGE_JOB=$MERGE_JOB"
