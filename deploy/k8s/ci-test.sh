#!/usr/bin/env bash
# CI check of the Kubernetes manifests (there is no cluster here): installs the PyPI package
# kubernetes-validate (it ships the Kubernetes OpenAPI schemas, so validation is offline) into a
# venv, then runs deploy/k8s/check_manifests.py: strict schema validation, the design's fields,
# and the pods' own commands run here with target/release/luch (byte-identical merge).
#
#   deploy/k8s/ci-test.sh              # builds target/release/luch if needed
#   LUCH=/path/to/luch deploy/k8s/ci-test.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
VENV=${LUCH_K8S_VENV:-target/deploy-venv}
PKG=kubernetes-validate==1.37.0

if ! "$VENV/bin/python" -c "import kubernetes_validate, yaml" 2>/dev/null; then
    echo "k8s ci-test: installing $PKG into $VENV (PyPI)"
    rm -rf "$VENV"
    python3 -m venv "$VENV" || { echo "k8s ci-test: FAILED: python3 -m venv $VENV"; exit 1; }
    timeout 600 "$VENV/bin/pip" install -q --disable-pip-version-check "$PKG" ||
        { echo "k8s ci-test: FAILED: pip install $PKG"; exit 1; }
fi
if [ -z "${LUCH:-}" ]; then
    echo "k8s ci-test: cargo build --release"
    cargo build --release -q
    LUCH=target/release/luch
fi
exec "$VENV/bin/python" deploy/k8s/check_manifests.py --luch "$LUCH"
