#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# Run every test: the C tests (ctest) of the host build and the Python tests (pytest) against the installed package.
# --unit: only the fast unit tier (ctest label "integration" and pytest marker "integration" left out).
set -euo pipefail
cd "$(dirname "$0")/.."

cmake --preset default >/dev/null
cmake --build --preset default
if [ "${1:-}" = "--unit" ]; then  # the fast tier alone (docs/style.md): no simulated sessions, no long sweeps
  ctest --preset unit
  exec .venv/bin/python -m pytest -q -m "not integration"
fi
ctest --preset default --parallel "$(nproc)"
.venv/bin/python -m pip install -q --disable-pip-version-check --no-deps .
.venv/bin/python -m pytest -q
