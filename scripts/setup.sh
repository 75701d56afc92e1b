#!/usr/bin/env bash
# Installs what is missing and builds, idempotently: Debian packages, the .venv with the Python
# packages of requirements-dev.txt, and the CMake build in build/. Cheap when nothing changed.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

apt_packages=(libeigen3-dev libopenmesh-dev libgtest-dev python3-venv)
missing=()
for p in "${apt_packages[@]}"; do
  dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[setup] installing Debian packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then sudo=sudo; else sudo=; fi
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq "${missing[@]}" >/dev/null
fi

python_bin="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "[setup] creating .venv"
  "$python_bin" -m venv .venv
fi
req_hash="$(sha256sum requirements-dev.txt | cut -d' ' -f1)"
if [ "$(cat .venv/.requirements-hash 2>/dev/null)" != "$req_hash" ]; then
  echo "[setup] installing Python packages into .venv (bpy is large; first run takes a while)"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -r requirements-dev.txt
  echo "$req_hash" > .venv/.requirements-hash
fi

export PATH="$root/.venv/bin:$PATH"
if [ ! -f build/build.ninja ]; then
  echo "[setup] configuring build/"
  cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DPython_EXECUTABLE="$root/.venv/bin/python" >/dev/null
fi
echo "[setup] building (log: build/build.log)"
if ! cmake --build build -j "$(nproc)" > build/build.log 2>&1; then
  grep -E "error|Error" build/build.log | head -40 >&2
  echo "[setup] build failed; see build/build.log" >&2
  exit 1
fi
