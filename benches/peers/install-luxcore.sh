#!/usr/bin/env bash
# Install LuxCoreRender for benches/peers/luxcore_scenes.py, idempotently: PyPI `pyluxcore`
# 2.11.2 (cp311 manylinux_2_28 wheel: LuxCore with its own TBB, OIDN, Embree and OpenImageIO;
# EXR is written by LuxCore itself) and numpy, in their own virtual environment (default
# /tmp/luch-luxcore-venv, or $LUCH_LUXCORE_VENV). EXR is read back by the Mitsuba venv
# (install-mitsuba.sh, region_mse.py). Skipped when the venv already imports that version.
# Prints the interpreter as its last line. (numpy is imported before pyluxcore everywhere: the
# other order aborts with "free(): invalid pointer", probably pyluxcore's bundled tbbmalloc_proxy.)
set -euo pipefail

VENV="${LUCH_LUXCORE_VENV:-/tmp/luch-luxcore-venv}"
PY="$VENV/bin/python"
PROBE="import numpy, pyluxcore; assert pyluxcore.Version() == '2.11.2', pyluxcore.Version()"

if [ ! -x "$PY" ]; then
    echo "creating $VENV" >&2
    python3.11 -m venv "$VENV"
fi
if ! (cd / && "$PY" -c "$PROBE") >/dev/null 2>&1; then
    echo "installing pyluxcore==2.11.2 numpy into $VENV" >&2
    "$PY" -m pip install --quiet pyluxcore==2.11.2 numpy
fi
if ! (cd / && "$PY" -c "$PROBE") >/dev/null 2>/tmp/luch-luxcore-probe.log; then
    # the wheel bundles its libraries (TBB, OpenMP, Embree, OIDN, OIIO); libatomic, libstdc++ and
    # libgcc_s come from the system (Debian names)
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq && apt-get install -y -qq libatomic1 libstdc++6 libgcc-s1 > /dev/null
    fi
    (cd / && "$PY" -c "$PROBE") >/dev/null || { cat /tmp/luch-luxcore-probe.log >&2; exit 1; }
fi
echo "$PY"
