#!/usr/bin/env bash
# Install Mitsuba 3.9.1 for the peer scripts in this folder, idempotently.
#
# - A virtual environment (default /tmp/luch-peers-venv, or $LUCH_PEERS_VENV: the same one that
#   mitsuba.py and embree.py create) with mitsuba==3.9.1, drjit==1.5.0 (the version it pins)
#   and numpy from PyPI. Skipped when the venv already imports those versions.
# - Debian's libllvm19 for the llvm_ad_rgb variant (LLVM 15 and 16 abort with "Cannot select
#   ... fminimum", see PEERS.md); `apt-get update` first. Skipped when the library is present;
#   needs root otherwise (without root the script says so and llvm_ad_rgb stays unavailable).
#
# Prints, as its last line, the environment to use:
#   export DRJIT_LIBLLVM_PATH=/usr/lib/x86_64-linux-gnu/libLLVM-19.so
# and checks that both variants load (scalar_rgb always; llvm_ad_rgb when libLLVM 19 is there).
set -euo pipefail

VENV="${LUCH_PEERS_VENV:-/tmp/luch-peers-venv}"
LLVM_LIB=/usr/lib/x86_64-linux-gnu/libLLVM-19.so
PY="$VENV/bin/python"
PROBE="import mitsuba, drjit, numpy; assert mitsuba.__version__ == '3.9.1', mitsuba.__version__; assert drjit.__version__ == '1.5.0', drjit.__version__"

if [ ! -x "$PY" ]; then
    echo "creating $VENV" >&2
    python3 -m venv "$VENV"
fi
# cwd=/ : `python -c` imports from the working directory, which may hold benches/peers/mitsuba.py.
if ! (cd / && "$PY" -c "$PROBE") 2>/dev/null; then
    echo "installing mitsuba==3.9.1 drjit==1.5.0 numpy into $VENV" >&2
    "$PY" -m pip install --quiet mitsuba==3.9.1 drjit==1.5.0 numpy
fi

if [ ! -e "$LLVM_LIB" ]; then
    if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null; then
        echo "installing Debian's libllvm19 for llvm_ad_rgb" >&2
        export DEBIAN_FRONTEND=noninteractive
        apt-get update >/dev/null
        apt-get install -y libllvm19 >/dev/null
    else
        echo "warning: $LLVM_LIB missing and not root: llvm_ad_rgb unavailable" >&2
    fi
fi

(cd / && "$PY" -c "import mitsuba as mi; mi.set_variant('scalar_rgb'); print('scalar_rgb ok, mitsuba', mi.__version__)")
if [ -e "$LLVM_LIB" ]; then
    (cd / && DRJIT_LIBLLVM_PATH="$LLVM_LIB" "$PY" -c "import mitsuba as mi; mi.set_variant('llvm_ad_rgb'); import drjit as dr; x = dr.llvm.Float([1, 2]) * 2; assert list(x) == [2, 4]; print('llvm_ad_rgb ok')")
fi
echo "python: $PY"
echo "export DRJIT_LIBLLVM_PATH=$LLVM_LIB"
