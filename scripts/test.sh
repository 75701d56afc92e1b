#!/usr/bin/env bash
# The whole test suite: C++ (GoogleTest through ctest), Python (pytest on the module) and
# Blender (pytest driving the real add-on in headless bpy). Installs and builds first.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
bash scripts/setup.sh || exit 1
export PATH="$root/.venv/bin:$PATH"
export PYTHONPATH="$root/build/python:$root${PYTHONPATH:+:$PYTHONPATH}"
export PARAGRAPH_CLI="$root/build/paragraph"

status=0
echo "== C++ tests (ctest)"
(cd build && ctest --output-on-failure -j "$(nproc)") || status=1
echo "== Python and Blender tests (pytest)"
python -m pytest -q tests/python tests/blender "$@" || status=1
exit $status
