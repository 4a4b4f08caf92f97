#!/usr/bin/env bash
# CI test of deploy/slurm/ on a real scheduler: starts a one-node Slurm cluster on this machine
# (ci-cluster.sh), renders scenes/cornell.toml at 128x128 as 4 shards of 4 spp with the job array
# and the merge job that submit.sh submits, and checks that the merged EXR is byte-identical to
# `luch render --spp 16` in one process (but for the render time that luch writes into every
# image: deploy/image_cmp.py), also when merged as a tree (--fan-in 2). Then the failure model:
# a shard that fails makes the merge wait (DependencyNeverSatisfied); rerun.sh re-runs that
# shard alone and the merge then gives the same bytes. Needs root (apt-get, daemons as root).
# Exits non-zero, saying why, if the daemons cannot start, a job fails or times out, or the
# images differ.
#
#   deploy/slurm/ci-test.sh            # builds target/release/luch if needed (cargo build --release)
#   LUCH=/path/to/luch deploy/slurm/ci-test.sh
set -uo pipefail
cd "$(dirname "$0")/../.." || exit 1
here=deploy/slurm
JOB_TIMEOUT=${LUCH_SLURM_JOB_TIMEOUT:-180} # seconds for one submission to finish
SIZE=(--width 128 --height 128)
SHARDS=4
SPP=16

passed=0 failed=0
# same A B: the same bytes but for the render time that luch writes into every image
# (renderSeconds, the one field a merge and a one-process render differ in; deploy/image_cmp.py).
same() { python3 deploy/image_cmp.py "$1" "$2"; }
ok() { echo "ci-test: ok: $*"; passed=$((passed + 1)); }
bad() { echo "ci-test: FAILED: $*"; failed=$((failed + 1)); }
finish() {
    echo "ci-test: stopping the cluster"
    "$here/ci-cluster.sh" stop || true
    echo
    echo "slurm: $passed passed, $failed failed"
    [ "$failed" = 0 ] && [ "$passed" -gt 0 ]
}
abort() {
    bad "$*"
    finish
    exit 1
}

if [ -z "${LUCH:-}" ]; then
    echo "ci-test: cargo build --release"
    cargo build --release -q || { echo "ci-test: FAILED: cargo build --release"; exit 1; }
    LUCH=$PWD/target/release/luch
fi
if ! "$LUCH" merge --help >/dev/null 2>&1; then
    echo "ci-test: FAILED: $LUCH has no 'merge' command (this luch cannot shard renders)"
    exit 1
fi

"$here/ci-cluster.sh" install || { echo "ci-test: FAILED: could not install slurm-wlm and munge"; exit 1; }
if ! "$here/ci-cluster.sh" start; then
    echo "ci-test: FAILED: the Slurm daemons could not start on this machine (logs above)"
    "$here/ci-cluster.sh" stop || true
    exit 1
fi
eval "$("$here/ci-cluster.sh" env)"
export SLURM_CONF

work=$(mktemp -d /tmp/luch-slurm-ci.XXXXXX)

# job_state ID: the JobState of every record of job ID (one per array task), space-separated.
job_state() {
    scontrol show job -o "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | sort -u | tr '\n' ' '
}
job_reason() { scontrol show job -o "$1" 2>/dev/null | sed -n 's/.*Reason=\([^ ]*\).*/\1/p' | head -n 1; }

dump() { # dump OUTDIR JOB...: what a failure report needs
    local d=$1
    shift
    echo "----- squeue -----"
    squeue 2>&1
    for j in "$@"; do
        echo "----- scontrol show job $j -----"
        scontrol show job "$j" 2>&1 | head -n 40
    done
    for f in "$d"/logs/*.log; do
        [ -f "$f" ] && { echo "----- $f -----"; tail -n 30 "$f"; }
    done
    "$here/ci-cluster.sh" logs
}

# wait_until SECONDS COND...: poll COND every second; 0 when it holds, 1 at the timeout.
wait_until() {
    local deadline=$(($(date +%s) + $1))
    shift
    until "$@"; do
        [ "$(date +%s)" -ge "$deadline" ] && return 1
        sleep 1
    done
}
finished() { case "$(job_state "$1")" in PENDING* | RUNNING* | CONFIGURING* | COMPLETING* | REQUEUED* | "") return 1 ;; esac; }
never_satisfied() { [ "$(job_reason "$1")" = DependencyNeverSatisfied ]; }

echo "ci-test: one-process reference: luch render scenes/cornell.toml --spp $SPP ${SIZE[*]}"
if ! "$LUCH" render scenes/cornell.toml --spp "$SPP" "${SIZE[@]}" --quiet --out "$work/reference.exr"; then
    abort "the one-process render failed"
fi

# --- 1: 4 shards of 4 spp, merged after the array ---------------------------------------------
t0=$(date +%s)
out=$work/farm
ids=$("$here/submit.sh" --scene scenes/cornell.toml --shards $SHARDS --spp $SPP --out-dir "$out" \
    --luch "$LUCH" --max-running 2 -- "${SIZE[@]}") || abort "submit.sh failed"
echo "$ids"
eval "$ids"
if ! wait_until "$JOB_TIMEOUT" finished "$MERGE_JOB"; then
    dump "$out" "$ARRAY_JOB" "$MERGE_JOB"
    scancel "$ARRAY_JOB" "$MERGE_JOB" 2>/dev/null
    abort "the array $ARRAY_JOB and merge $MERGE_JOB did not finish in ${JOB_TIMEOUT}s"
fi
if [ "$(job_state "$ARRAY_JOB")" != "COMPLETED " ] || [ "$(job_state "$MERGE_JOB")" != "COMPLETED " ]; then
    dump "$out" "$ARRAY_JOB" "$MERGE_JOB"
    abort "array $ARRAY_JOB is '$(job_state "$ARRAY_JOB")', merge $MERGE_JOB is '$(job_state "$MERGE_JOB")', not COMPLETED"
fi
echo "ci-test: array + merge finished in $(($(date +%s) - t0)) s"
if same "$work/reference.exr" "$out/image.exr"; then
    ok "merge of $SHARDS Slurm array shards is byte-identical to the one-process render but for renderSeconds ($(stat -c %s "$out/image.exr") bytes)"
else
    bad "merged $out/image.exr differs from the one-process $work/reference.exr"
fi

# --- 2: the same shards merged as a tree (--fan-in 2: two group merges, then theirs) ----------
out=$work/tree
ids=$("$here/submit.sh" --scene scenes/cornell.toml --shards $SHARDS --spp $SPP --out-dir "$out" \
    --luch "$LUCH" --fan-in 2 -- "${SIZE[@]}") || abort "submit.sh --fan-in 2 failed"
echo "$ids"
eval "$ids"
if ! wait_until "$JOB_TIMEOUT" finished "$MERGE_JOB"; then
    dump "$out" "$ARRAY_JOB" "$GROUP_JOB" "$MERGE_JOB"
    scancel "$ARRAY_JOB" "$GROUP_JOB" "$MERGE_JOB" 2>/dev/null
    abort "the tree merge ($ARRAY_JOB, $GROUP_JOB, $MERGE_JOB) did not finish in ${JOB_TIMEOUT}s"
fi
if [ "$(job_state "$GROUP_JOB")" = "COMPLETED " ] && [ "$(job_state "$MERGE_JOB")" = "COMPLETED " ] &&
    [ -f "$out/groups/group-00001-of-00002.lpart" ] && grep -q '"parts": 2' "$out/merge-stats.json" &&
    same "$work/reference.exr" "$out/image.exr"; then
    ok "a tree of merges (2 groups of 2 parts, then the 2 groups) gives the same bytes"
else
    dump "$out" "$ARRAY_JOB" "$GROUP_JOB" "$MERGE_JOB"
    bad "tree merge: groups '$(job_state "$GROUP_JOB")', merge '$(job_state "$MERGE_JOB")', or its image differs"
fi

# --- 3: a failed shard is re-run alone ---------------------------------------------------------
# A luch that fails shard 1 while $flag exists (as a node that dies would), else is the real one.
flag=$work/fail-shard-1
touch "$flag"
cat >"$work/flaky-luch" <<FLAKY
#!/usr/bin/env bash
if [ -e '$flag' ]; then
    for a in "\$@"; do [ "\$a" = 1/$SHARDS ] && { echo "flaky-luch: shard 1 fails on purpose" >&2; exit 3; }; done
fi
exec '$LUCH' "\$@"
FLAKY
chmod +x "$work/flaky-luch"
out=$work/rerun
ids=$("$here/submit.sh" --scene scenes/cornell.toml --shards $SHARDS --spp $SPP --out-dir "$out" \
    --luch "$work/flaky-luch" -- "${SIZE[@]}") || abort "submit.sh failed"
echo "$ids"
eval "$ids"
if wait_until "$JOB_TIMEOUT" never_satisfied "$MERGE_JOB"; then
    ok "a failed shard leaves the merge $MERGE_JOB pending (DependencyNeverSatisfied); array: $(job_state "$ARRAY_JOB")"
else
    dump "$out" "$ARRAY_JOB" "$MERGE_JOB"
    scancel "$ARRAY_JOB" "$MERGE_JOB" 2>/dev/null
    abort "merge $MERGE_JOB is '$(job_state "$MERGE_JOB")' ($(job_reason "$MERGE_JOB")), not waiting on a never-satisfied dependency"
fi
if [ -e "$out/parts/part-00001-of-00004.lpart" ]; then
    bad "the failed shard 1 left a part"
fi
rm -f "$flag"
rids=$("$here/rerun.sh" "$out" 1) || abort "rerun.sh failed"
echo "$rids"
eval "$rids"
if ! wait_until "$JOB_TIMEOUT" finished "$MERGE_JOB"; then
    dump "$out" "$RERUN_JOB" "$MERGE_JOB"
    scancel "$RERUN_JOB" "$MERGE_JOB" 2>/dev/null
    abort "the re-run $RERUN_JOB and merge $MERGE_JOB did not finish in ${JOB_TIMEOUT}s"
fi
if [ "$(job_state "$RERUN_JOB")" != "COMPLETED " ] || [ "$(job_state "$MERGE_JOB")" != "COMPLETED " ]; then
    dump "$out" "$RERUN_JOB" "$MERGE_JOB"
    abort "re-run $RERUN_JOB is '$(job_state "$RERUN_JOB")', merge $MERGE_JOB is '$(job_state "$MERGE_JOB")', not COMPLETED"
fi
n_runs=$(grep -c "^luch shard 0/$SHARDS of " "$out/logs/shard-0.log")
[ "$n_runs" = 1 ] || bad "shard 0 ran $n_runs times: only the failed shard should run again"
if same "$work/reference.exr" "$out/image.exr"; then
    ok "after re-running shard 1 alone the merge is byte-identical to the one-process render"
else
    bad "merged $out/image.exr after the re-run differs from $work/reference.exr"
fi

if [ "$failed" = 0 ]; then rm -rf "$work"; else echo "ci-test: files kept in $work"; fi
finish
