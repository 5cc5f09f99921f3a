#!/usr/bin/env bash
# SPDX-License-Identifier: MIT
# The one place that fetches the PyPI `gpiod` sdist, whose bundled libgpiod 2 C sources the GPIO tests build
# (cmake/Gpiod2Sdist.cmake) to test the v2 backend on systems that ship libgpiod 1.6. Run by scripts/setup.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
version=2.5.0   # bundles libgpiod 2.3
dest=build/downloads
python=.venv/bin/python
[ -x "$python" ] || python=python3
mkdir -p "$dest"
if [ ! -f "$dest/gpiod-$version.tar.gz" ]; then
  "$python" -m pip download -q --disable-pip-version-check --no-deps --no-binary :all: "gpiod==$version" -d "$dest"
fi
echo "fetch-gpiod-sdist: $dest/gpiod-$version.tar.gz"
