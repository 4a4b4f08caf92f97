#!/usr/bin/env bash
# Install Blender's Cycles for the peer scripts in this folder, idempotently: PyPI `bpy` 5.0.1
# (the newest for Python 3.11; Blender as a Python module, Cycles and the glTF 2.0 importer
# and exporter included) and numpy, in their own virtual environment (default
# /tmp/luch-cycles-venv, or $LUCH_CYCLES_VENV) because bpy pins its own numpy.
# Skipped when the venv already imports that version. Prints the interpreter as its last line.
set -euo pipefail

VENV="${LUCH_CYCLES_VENV:-/tmp/luch-cycles-venv}"
PY="$VENV/bin/python"
PROBE="import bpy; assert bpy.app.version_string.startswith('5.0.1'), bpy.app.version_string"

if [ ! -x "$PY" ]; then
    echo "creating $VENV" >&2
    python3.11 -m venv "$VENV"
fi
# bpy needs a few X/GL client libraries even headless (Debian names).
if ! (cd / && "$PY" -c "$PROBE") 2>/dev/null; then
    echo "installing bpy==5.0.1 numpy into $VENV" >&2
    "$PY" -m pip install --quiet bpy==5.0.1 numpy
fi
if ! (cd / && "$PY" -c "$PROBE") 2>/tmp/luch-cycles-probe.log; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq && apt-get install -y -qq libxrender1 libxxf86vm1 libxfixes3 libxi6 \
            libxkbcommon0 libsm6 libgl1 libegl1 libxext6 libx11-6 > /dev/null
    fi
    (cd / && "$PY" -c "$PROBE") || { cat /tmp/luch-cycles-probe.log >&2; exit 1; }
fi
echo "$PY"
