#!/usr/bin/env bash
# luch and Embree 3.13 on the same ray batches, interleaved in one session, 2 threads.
#
#   benches/peers/embree3_vs_luch.sh LUCH ROUNDS NAME=SCENE [NAME=SCENE ...]
#   e.g. benches/peers/embree3_vs_luch.sh /tmp/ab/embree3/luch 5 \
#          bunny=../shared/data/meshes/stanford-bunny.ply knot-room=scenes/knot-room.toml
#
# For each scene: `luch bench SCENE --width 1024 --height 1024 --runs 3 --dump-rays D` makes
# the batches once (primary, diffuse, shadow). Then ROUNDS rounds, each tracing every batch
# with luch (`trace --traversal single|packet|stream|auto --test fast`, and auto with the
# renderer's watertight test; --runs 3) and then with embree3.sh (robust off, all six APIs,
# --runs 3; closest for primary and diffuse, occlusion for shadow; agreement with luch's
# auto/fast hits). Results go to $OUT (default /tmp/luch-embree3-vs) as luch.csv and
# embree3-*.json (and, for the first $EMBREE4_ROUNDS rounds, default 0, Embree 4 single rays
# through embree.py as embree4-*.json); embree3_vs_luch_table.py turns them into the table. Pause other work on the
# machine yourself (the fuzzer: pkill -STOP -f fuzzbin) and resume it afterwards.
set -euo pipefail
HERE="$(cd "$(dirname "$0")" && pwd)"
L="$1"
ROUNDS="$2"
shift 2
OUT="${OUT:-/tmp/luch-embree3-vs}"
THREADS="${THREADS:-2}"
mkdir -p "$OUT"
echo "scene,kind,round,traversal,test,mrays" > "$OUT/luch.csv"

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

for r in $(seq 1 "$ROUNDS"); do
    for spec in "$@"; do
        name="${spec%%=*}"
        D="$OUT/$name"
        for kind in primary diffuse shadow; do
            for trav in single packet stream auto; do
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
            echo "round $r $name $kind done" >&2
        done
    done
done
