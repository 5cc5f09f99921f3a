#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Set up a fresh Debian bookworm machine: system packages, the Python package in .venv, the host build in build/default.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install-deps.sh
# Debian's interpreter with its site packages: umockdev's GObject bindings (python3-gi) exist only there.
[ -x .venv/bin/python ] || /usr/bin/python3 -m venv --system-site-packages .venv
.venv/bin/python -m pip install -q --disable-pip-version-check '.[test]'
bash scripts/fetch-gpiod-sdist.sh
cmake --preset default >/dev/null
cmake --build --preset default
