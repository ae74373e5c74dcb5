#!/usr/bin/env bash
# Installs the KLfD workstation with everything its tests and benchmarks use.
# On Debian as root it also installs Chromium (browser test of the letters
# page) and Mesa's Vulkan drivers (headless Rerun screenshots); elsewhere the
# tests that need them are skipped with the reason.
set -euo pipefail
cd "$(dirname "$0")"

if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  if ! command -v chromium >/dev/null 2>&1 || ! dpkg -s mesa-vulkan-drivers >/dev/null 2>&1; then
    apt-get update -q
    DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends chromium mesa-vulkan-drivers
  fi
fi

python3 -m pip install -q --disable-pip-version-check -e '.[test,bench]'

# Compile the DTW kernels ahead of time into klfd/dtw/_dtw_ahead_*.so (imported
# without numba) and into numba's on-disk cache (klfd/__pycache__ of this
# checkout, or numba's user cache if that is read-only), so the first
# 'klfd learn' compiles nothing (docs/cold-start.md).
python3 -c "from klfd.dtw.distance import compile_kernels; compile_kernels()"

# Byte-compile the project's modules now: an editable install leaves them
# as source, and compiling them cost the first command about 0.3 CPU s (and
# every command where PYTHONDONTWRITEBYTECODE is set).
python3 -m compileall -q klfd recorder evaluation viewer_blueprints workstation ros_packages

# Foxglove's MCAP and ROS 2 message libraries, for the test that reads the
# recordings as Foxglove does (skipped where there is no npm)
if command -v npm >/dev/null 2>&1; then
  npm ci --silent --no-audit --no-fund --prefix tests/recorder/files/foxglove_reader
fi
