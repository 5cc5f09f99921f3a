# SPDX-License-Identifier: MIT
# The host's libcamera shim on libcamera's own vimc pipeline handler (vimc built out of tree, Debian's libcamera
# 0.0.3 with its vimc IPA module from libcamera-ipa): enumeration through the shim, the camera's description, and a
# capture request. libcamera 0.0.3's vimc handler offers processed RGB streams only, no raw stream role, so the
# shim must say the camera cannot measure and refuse to capture with a clear error (not a crash, not RGB frames).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
start_udev # libcamera enumerates media devices through libudev
modprobe vimc
udevadm settle --timeout=30 || true
wait_for "the vimc media device" test -e /dev/media0
step "libcamera's own view (cam -l)"
cam -l > "$OUT/cam-l.txt" 2>&1
cat "$OUT/cam-l.txt"
expect_in "$OUT/cam-l.txt" "platform/vimc.0 Sensor B"
step "libcamera's own answer to a raw stream role (cam -s role=raw -I): what the vimc handler offers"
cam -c 1 -s role=raw -I > "$OUT/cam-raw.txt" 2>&1 || true
grep -E '^[0-9]+: |Pixelformat' "$OUT/cam-raw.txt"
# measured with libcamera 0.0.3: "0: 1920x1080-BGR888", pixel formats BGR888 and RGB888 only
grep 'Pixelformat' "$OUT/cam-raw.txt" | grep -Ev ' (BGR888|RGB888) ' && die "libcamera now offers another format for the raw role: revisit the shim"
expect_in "$OUT/cam-raw.txt" "Pixelformat: BGR888"
step "filtercam camera list / info"
fc camera list | tee "$OUT/list.txt"
expect_in "$OUT/list.txt" "libcamera:platform/vimc.0 Sensor B"
fc camera info libcamera:0 | tee "$OUT/info.txt"
expect_in "$OUT/info.txt" "no raw format: this camera cannot be used for measurements"
step "capture: refused with a clear error"
if fc camera capture libcamera:0 --frames 1 --out "$OUT/vimc.tif" > "$OUT/capture.txt" 2>&1; then
  die "capture from a camera without a raw stream succeeded"
fi
cat "$OUT/capture.txt"
expect_in "$OUT/capture.txt" "error: camera libcamera:0: the raw format"
grep -q Traceback "$OUT/capture.txt" && die "a traceback instead of a message"
ls "$OUT"/vimc*.tif 2>/dev/null && die "a file was written"
echo "libcamera-vimc: all checks passed"
