#!/usr/bin/env bash
# Two luch builds, interleaved on the same machine in the same session (issue 12's "performance
# unchanged" check): `luch render scenes/cornell.toml` (wall and user seconds) and
# `luch bench builtin:sphere` (Mrays/s of the 2-thread `auto` variant per ray kind), ROUNDS
# rounds alternating A and B; and, since the two builds' benches may make different rays, both
# builds tracing the same batches (B's `--dump-rays`) with `luch trace` (Mrays/s, 2 threads).
# Prints the median of each and the ratio B / A.
#   usage: bash benches/interleave-self.sh A_BIN B_BIN [ROUNDS=5]
set -euo pipefail
a=$1; b=$2; rounds=${3:-5}
root="$(cd "$(dirname "$0")/.." && pwd)"
tmp=$(mktemp -d)
"$b" bench builtin:sphere --threads 2 --runs 1 --dump-rays "$tmp/rays" > /dev/null 2>&1
for r in $(seq "$rounds"); do
  for side in a b; do
    bin=${!side}
    /usr/bin/time -f "%e %U" -o "$tmp/t" "$bin" render "$root/scenes/cornell.toml" \
      --out "$tmp/c.png" --quiet --threads 2
    echo "$side render $(cat "$tmp/t")" >> "$tmp/log"
    "$bin" bench builtin:sphere --threads 2 --runs 3 2>/dev/null \
      | awk -v s="$side" '$2 == "auto" && $3 == 2 { print s, "bench", $1, $5 }' >> "$tmp/log"
    for kind in primary diffuse shadow; do
      occ=(); [ "$kind" = shadow ] && occ=(--occluded)
      "$bin" trace builtin:sphere --rays "$tmp/rays/$kind.npy" --out "$tmp/h.npz" --threads 2 \
        "${occ[@]}" 2>&1 | sed -n 's/.*, \([0-9.]*\) Mrays\/s.*/\1/p' \
        | awk -v s="$side" -v k="$kind" '{ print s, "trace", k, $1 }' >> "$tmp/log"
    done
  done
done
python3 - "$tmp/log" <<'PY'
import sys, statistics as st
rows = [l.split() for l in open(sys.argv[1])]
def med(side, *key):
    if key[0] == "render":
        return [st.median(float(r[2 + k]) for r in rows if r[0] == side and r[1] == "render") for k in (0, 1)]
    return st.median(float(r[3]) for r in rows if r[0] == side and r[1] == key[0] and r[2] == key[1])
n = sum(1 for r in rows if r[0] == "a" and r[1] == "render")
print(f"{n} rounds, medians (A = first binary, B = second)")
(aw, au), (bw, bu) = med("a", "render"), med("b", "render")
print(f"render cornell.toml wall s   A {aw:8.3f}  B {bw:8.3f}  B/A {bw/aw:.3f}")
print(f"render cornell.toml user s   A {au:8.3f}  B {bu:8.3f}  B/A {bu/au:.3f}")
for kind in ("primary", "diffuse", "shadow"):
    x, y = med("a", "bench", kind), med("b", "bench", kind)
    print(f"bench sphere {kind:8} Mrays/s A {x:8.2f}  B {y:8.2f}  B/A {y/x:.3f}")
for kind in ("primary", "diffuse", "shadow"):
    x, y = med("a", "trace", kind), med("b", "trace", kind)
    print(f"trace same rays {kind:8} Mrays/s A {x:8.2f}  B {y:8.2f}  B/A {y/x:.3f}")
PY
rm -rf "$tmp"
