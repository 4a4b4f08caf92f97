#!/usr/bin/env bash
# Trace luch's ray batches with Embree 3.13 (Debian's libembree-dev): single rays, 4/8/16-wide
# packets and ray streams, closest hit and occlusion, robust off and on, 1 and 2 threads.
#
#   benches/peers/embree3.sh --self-test /tmp/luch-embree3-selftest
#   benches/peers/embree3.sh --mesh D/mesh.npz --rays D/primary.npy --hits D/primary_hits.npz \
#       --rays D/shadow.npy --hits D/shadow_occ.npz [--runs 5] [--threads 1,2] [--json] ...
#
# Installs libembree-dev with apt-get if its header is missing (needs root), compiles
# embree3.c into $LUCH_EMBREE3_CACHE (default /tmp/luch-embree3) when the source is newer than
# the binary, and runs embree3_io.py (Python standard library only), which converts the .npz/
# .npy files to raw arrays and runs the binary. See README.md beside this file.
set -euo pipefail

HERE="$(cd "$(dirname "$0")" && pwd)"
CACHE="${LUCH_EMBREE3_CACHE:-/tmp/luch-embree3}"
BIN="$CACHE/embree3"

if [ ! -f /usr/include/embree3/rtcore.h ]; then
    if [ "$(id -u)" != 0 ]; then
        echo "embree3.sh: libembree-dev is not installed and this is not root: apt-get install libembree-dev" >&2
        exit 1
    fi
    echo "embree3.sh: installing libembree-dev (Debian's Embree 3.13)" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libembree-dev >&2
fi

mkdir -p "$CACHE"
if [ ! -x "$BIN" ] || [ "$HERE/embree3.c" -nt "$BIN" ]; then
    echo "embree3.sh: compiling $BIN" >&2
    cc -O3 -march=native -std=c11 -Wall -Wextra -o "$BIN.tmp" "$HERE/embree3.c" \
        -lembree3 -lpthread -lm
    mv "$BIN.tmp" "$BIN"
fi

exec python3 "$HERE/embree3_io.py" --bin "$BIN" "$@"
