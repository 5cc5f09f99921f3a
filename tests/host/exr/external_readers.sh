#!/bin/sh
# SPDX-License-Identifier: MIT
# The OpenEXR tools read what fc_exr_write and the tile writer write: exrheader lists every attribute with its type, exrinfo (also on
# OpenEXRCore, strict) accepts the file. Usage: external_readers.sh TEST_EXR_BINARY
set -eu
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
"$1" "$dir/sample.exr" "$(dirname "$0")/incompressible_chunk.f32"
exrheader "$dir/sample.exr" > "$dir/header.txt"
for want in 'filtercam:position (type v2i): (4 -2)' 'filtercam:pass (type int): -3' \
            'filtercam:calibration (type string): "cal-2026-12-21"' 'filtercam:timestamps_ns (type int64Vector' \
            'filtercam:exposures_s (type doubleVector' 'compression (type compression): zip' \
            'E, 32-bit floating-point' 'H, 16-bit floating-point' 'raw, 32-bit unsigned integer' \
            'dataWindow (type box2i): (0 0) - (36 22)'; do
  grep -qF "$want" "$dir/header.txt" || { echo "exrheader output lacks: $want"; cat "$dir/header.txt"; exit 1; }
done
exrinfo -v "$dir/sample.exr" > "$dir/info.txt"
grep -q "filtercam:position" "$dir/info.txt" || { cat "$dir/info.txt"; exit 1; }
exrheader "$dir/sample.exr.tiled.exr" > "$dir/tiled.txt"
for want in 'tiles (type tiledesc)' 'single level' 'tile size 10 by 7 pixels' 'lineOrder (type lineOrder): random y' \
            'filtercam:position (type v2i): (4 -2)' 'type (type string): "tiledimage"'; do
  grep -qF "$want" "$dir/tiled.txt" || { echo "exrheader output of the tiled file lacks: $want"; cat "$dir/tiled.txt"; exit 1; }
done
exrinfo -v "$dir/sample.exr.tiled.exr" | grep -q "tiledimage" || { echo "exrinfo refuses the tiled file"; exit 1; }
echo "exrheader and exrinfo read the files (scanline and tiled)"
