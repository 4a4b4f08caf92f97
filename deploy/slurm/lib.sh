# shellcheck shell=bash
# Shared by submit.sh and rerun.sh (sourced, not run): submitting the merge stage of a render.
# Uses LUCH OUTDIR SHARDS OUTPUT FAN_IN MERGE_ARGS; sets GROUP_JOB (empty without a tree) and
# MERGE_JOB.

# submit_merges AFTER_JOB: the merge (or, with FAN_IN < SHARDS, the group merges as an array
# and the final merge after them) chained after AFTER_JOB with afterok.
submit_merges() {
    local after=$1 here
    here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
    if [ -n "${FAN_IN:-}" ] && [ "$FAN_IN" -lt "$SHARDS" ]; then
        local groups=$(((SHARDS + FAN_IN - 1) / FAN_IN))
        GROUP_JOB=$(sbatch --parsable --array=0-$((groups - 1)) --dependency=afterok:"$after" \
            --job-name=luch-merge-group --output="$OUTDIR/logs/group-%a.log" --open-mode=append \
            "$here/merge.sbatch" --fan-in "$FAN_IN" "$LUCH" "$OUTDIR" "$SHARDS" - "${MERGE_ARGS[@]}")
        GROUP_JOB=${GROUP_JOB%%;*} # --parsable prints "id" or "id;cluster"
        after=$GROUP_JOB
        MERGE_JOB=$(sbatch --parsable --dependency=afterok:"$after" \
            --output="$OUTDIR/logs/merge.log" --open-mode=append \
            "$here/merge.sbatch" --fan-in "$FAN_IN" "$LUCH" "$OUTDIR" "$SHARDS" "$OUTPUT" "${MERGE_ARGS[@]}")
    else
        GROUP_JOB=''
        MERGE_JOB=$(sbatch --parsable --dependency=afterok:"$after" \
            --output="$OUTDIR/logs/merge.log" --open-mode=append \
            "$here/merge.sbatch" "$LUCH" "$OUTDIR" "$SHARDS" "$OUTPUT" "${MERGE_ARGS[@]}")
    fi
    MERGE_JOB=${MERGE_JOB%%;*}
}

# save_job_env: write OUTDIR/job.env, which rerun.sh reads.
save_job_env() {
    local a
    {
        echo "# written by deploy/slurm/submit.sh or rerun.sh on $(date -u +%FT%TZ); read by rerun.sh"
        printf 'LUCH=%q\nSCENE=%q\nSHARDS=%q\nSPP=%q\nOUTDIR=%q\nOUTPUT=%q\nCPUS=%q\nFAN_IN=%q\n' \
            "$LUCH" "$SCENE" "$SHARDS" "$SPP" "$OUTDIR" "$OUTPUT" "$CPUS" "${FAN_IN:-}"
        printf 'EXTRA=('
        for a in "${EXTRA[@]}"; do printf ' %q' "$a"; done
        printf ' )\nMERGE_ARGS=('
        for a in "${MERGE_ARGS[@]}"; do printf ' %q' "$a"; done
        printf ' )\n'
        printf 'ARRAY_JOB=%q\nGROUP_JOB=%q\nMERGE_JOB=%q\n' "$ARRAY_JOB" "${GROUP_JOB:-}" "$MERGE_JOB"
    } >"$OUTDIR/job.env.tmp"
    mv "$OUTDIR/job.env.tmp" "$OUTDIR/job.env"
}
