#!/usr/bin/env bash
# Kernel throughput at each SIMD width, measured in one session so the ratios are comparable:
# builds the kernel bench three ways (native AVX-512 16 lanes; AVX-512 with --features lanes8;
# AVX2 x86-64-v3 8 lanes), then runs the three binaries interleaved RUNS times and prints the
# median throughput (million tests per second) of each kernel per build.
#
#   bash benches/kernel-widths.sh [RUNS]      (default 3)
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-3}
out=${TMPDIR:-/tmp}/luch-kernel-widths
mkdir -p "$out"
build() { # name, extra cargo args..., with RUSTFLAGS/target dir from the environment
  local name=$1; shift
  local exe
  exe=$(cargo bench -p luch-kernels --bench kernels --no-run --message-format=json "$@" 2>/dev/null |
    python3 -c 'import sys,json
for l in sys.stdin:
    m=json.loads(l)
    if m.get("reason")=="compiler-artifact" and m.get("executable") and m["target"]["name"]=="kernels": print(m["executable"])' | tail -n 1)
  cp "$exe" "$out/$name"
}
build native16
build native8 --features lanes8
CARGO_TARGET_DIR=target/bench-v3 RUSTFLAGS="-C target-cpu=x86-64-v3" build avx2
for r in $(seq 1 "$runs"); do
  for b in native16 native8 avx2; do
    "$out/$b" --bench --noplot 2>/dev/null | grep -E '^ray_|thrpt: +\[[0-9]' | paste -d' ' - - |
      awk -v b="$b" '{n=split($1,p,"/"); v=$(NF-3); u=$(NF-2);
        if (u ~ /^G/) v *= 1000; else if (u ~ /^K/) v /= 1000; print b, p[1], p[n-1], v}' >> "$out/runs.txt.$r"
  done
done
cat "$out"/runs.txt.* | python3 -c '
import sys, statistics, collections
d = collections.defaultdict(list)
for line in sys.stdin:
    b, group, kernel, melem = line.split()
    d[(group, kernel, b)].append(float(melem))
kernels = sorted({(g, k) for g, k, _ in d})
print("| group | kernel | native16 | native8 | avx2 |")
print("|---|---|---|---|---|")
for g, k in kernels:
    cells = []
    for b in ("native16", "native8", "avx2"):
        v = d.get((g, k, b))
        cells.append("%.0f" % statistics.median(v) if v else "-")
    print("| %s | %s | %s |" % (g, k, " | ".join(cells)))
'
rm -f "$out"/runs.txt.*
