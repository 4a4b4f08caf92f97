#!/usr/bin/env bash
# luch and Embree 3.13 on the same ray batches, interleaved in one session, 2 threads.
#
#   benches/peers/embree3_vs_luch.sh LUCH ROUNDS NAME=SCENE [NAME=SCENE ...]
#   e.g. benches/peers/embree3_vs_luch.sh /tmp/ab/embree3/luch 5 \
#          bunny=../shared/data/meshes/stanford-bunny.ply knot-room=scenes/knot-room.toml
#
# For each scene: `luch bench SCENE --width 1024 --height 1024 --runs 3 --dump-rays D` makes
# the batches once (primary, diffuse, shadow). Then ROUNDS rounds, each tracing every batch
# with luch (`trace --traversal single|packet|stream|group|auto --test fast`, and auto with the
# renderer's watertight test; --runs 3) and then with embree3.sh (robust off, all six APIs,
# --runs 3; closest for primary and diffuse, occlusion for shadow; agreement with luch's
# auto/fast hits). Results go to $OUT (default /tmp/luch-embree3-vs) as luch.csv and
# embree3-*.json (and, for the first $EMBREE4_ROUNDS rounds, default 0, Embree 4 single rays
# through embree.py as embree4-*.json); embree3_vs_luch_table.py turns them into the table. Pause other work on the
# machine yourself (the fuzzer: pkill -STOP -f fuzzbin) and resume it afterwards;
# WAIT_FOR_BUILDS=1 waits before each batch's block until the machine is < 25 % busy (at most
# WAIT_MAX=300 s; the log says whether it was). FIRST_ROUND=K resumes a series (appends to luch.csv).
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
L="$1"
ROUNDS="$2"
shift 2
OUT="${OUT:-/tmp/luch-embree3-vs}"
THREADS="${THREADS:-2}"
mkdir -p "$OUT"
[ -f "$OUT/luch.csv" ] || echo "scene,kind,round,traversal,test,mrays" > "$OUT/luch.csv"

for spec in "$@"; do
    name="${spec%%=*}"
    scene="${spec#*=}"
    D="$OUT/$name"
    mkdir -p "$D"
    if [ ! -f "$D/shadow.npy" ]; then
        "$L" bench "$scene" --width 1024 --height 1024 --runs 3 --threads "$THREADS" --dump-rays "$D" \
            > "$D/bench.txt"
    fi
done

luch_trace() { # scene dir kind traversal test -> prints Mrays/s
    local D="$1" kind="$2" trav="$3" test="$4" occ=() out
    out="$D/${kind}_hits_${trav}_${test}.npz"
    [ "$kind" = shadow ] && occ=(--occluded)
    "$L" trace "$D/mesh.npz" --rays "$D/$kind.npy" --out "$out" "${occ[@]}" --threads "$THREADS" \
        --traversal "$trav" --test "$test" --runs 3 | sed -n 's/.* \([0-9.]*\) Mrays\/s.*/\1/p'
}

busy_percent() { # CPU busy over one second, all cores, percent (/proc/stat)
    local a b
    a=($(head -1 /proc/stat)); sleep 1; b=($(head -1 /proc/stat))
    local idle=$(( (b[4] + b[5]) - (a[4] + a[5]) )) total=0 i
    for i in 1 2 3 4 5 6 7 8; do total=$(( total + b[i] - a[i] )); done
    echo $(( 100 * (total - idle) / (total > 0 ? total : 1) ))
}
wait_idle() { # until the machine is < 25 % busy without us (at most WAIT_MAX seconds)
    local t=0 p
    idle=no
    while [ "$t" -lt "${WAIT_MAX:-300}" ]; do
        p=$(busy_percent)
        if [ "$p" -lt 25 ]; then idle="yes ($p % busy, waited ${t} s)"; return; fi
        sleep 4; t=$((t + 5))
    done
    idle="no ($p % busy after ${t} s)"
}
idle=unchecked

for r in $(seq "${FIRST_ROUND:-1}" "$ROUNDS"); do
    for spec in "$@"; do
        name="${spec%%=*}"
        D="$OUT/$name"
        for kind in primary diffuse shadow; do
            # On a shared machine, wait until nobody compiles (cargo/rustc) before each block of
            # luch + Embree on one batch, and log when a compile started during the block.
            if [ "${WAIT_FOR_BUILDS:-0}" = 1 ]; then
                wait_idle
            fi
            for trav in single packet stream group auto; do
                m=$(luch_trace "$D" "$kind" "$trav" fast)
                echo "$name,$kind,$r,$trav,fast,$m" >> "$OUT/luch.csv"
            done
            m=$(luch_trace "$D" "$kind" auto watertight)
            echo "$name,$kind,$r,auto,watertight,$m" >> "$OUT/luch.csv"
            q=closest
            [ "$kind" = shadow ] && q=occluded
            "$HERE/embree3.sh" --mesh "$D/mesh.npz" --rays "$D/$kind.npy" \
                --hits "$D/${kind}_hits_auto_fast.npz" --query "$q" --robust off \
                --threads "$THREADS" --runs 3 --build-runs 1 --json \
                > "$OUT/embree3-$name-$kind-r$r.json"
            if [ "$r" -le "${EMBREE4_ROUNDS:-0}" ]; then
                python3 "$HERE/embree.py" --mesh "$D/mesh.npz" --rays "$D/$kind.npy" --runs 3 --json \
                    > "$OUT/embree4-$name-$kind-r$r.json"
            fi
            echo "round $r $name $kind done $(date +%T), load $(cut -d' ' -f1 /proc/loadavg), idle before: $idle" >&2
        done
    done
done
