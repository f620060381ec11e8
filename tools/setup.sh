#!/usr/bin/env bash
# Idempotent set-up on Debian 12 (as root): the apt packages that are missing, a virtual
# environment in .venv, and the build + install of ptmocap into it (C++ engine, bindings, tests).
# Re-running only rebuilds what changed (the CMake build lives in build/release).
set -euo pipefail
cd "$(dirname "$0")/.."

PKGS=(build-essential cmake ninja-build git python3 python3-venv python3-dev
      libeigen3-dev libopencv-dev libceres-dev libmodbus-dev pybind11-dev
      libgtest-dev libgmock-dev libbenchmark-dev
      libaravis-dev libusb-1.0-0-dev aravis-tools aravis-tools-cli
      openmpi-bin libopenmpi-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing Debian packages: ${missing[*]}"
  if [ "$(id -u)" -ne 0 ]; then
    echo "setup: need root to install ${missing[*]} (run as root, or install them first)" >&2
    exit 1
  fi
  apt-get update -q
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $($PY --version)"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "scikit-build-core>=0.10" "pybind11>=2.12" "ninja>=1.11"
echo "setup: building ptmocap (C++ engine + bindings), this takes a few minutes the first time"
CMAKE_BUILD_PARALLEL_LEVEL=${CMAKE_BUILD_PARALLEL_LEVEL:-$(nproc)} \
  .venv/bin/python -m pip install -q --no-build-isolation \
  -Ccmake.define.PTM_WERROR="${PTM_WERROR:-OFF}" ".[test]"
