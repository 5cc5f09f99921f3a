# SPDX-License-Identifier: MIT
# The host's libcamera shim on libcamera's own vimc pipeline handler (vimc built out of tree, Debian's libcamera
# with its vimc IPA module): enumeration, then raw frames through `filtercam camera capture libcamera:0`.
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe vimc
udevadm settle --timeout=10 2>/dev/null || true
step "libcamera's own view (cam -l)"
cam -l 2>&1 | tee "$OUT/cam-l.txt"
expect_in "$OUT/cam-l.txt" "platform/vimc"
step "filtercam camera list / info / capture"
fc camera list | tee "$OUT/list.txt"
expect_in "$OUT/list.txt" "libcamera:"
fc camera info libcamera:0
fc camera capture libcamera:0 --frames 3 --out "$OUT/vimc.tif"
ls -l "$OUT"/vimc-*.tif
echo "libcamera-vimc: all checks passed"
