# SPDX-License-Identifier: MIT
# The host's V4L2 backend against a real driver, vivid (virtual capture): the raw formats it lists (8/10/12/16-bit
# mono and Bayer, which v4l2loopback cannot offer) and a capture refused with a clear error because vivid has no
# exposure control. Streaming is not reached: the backend refuses every mode on a node with neither an exposure nor
# a 'Trigger Mode' control (vivid, v4l2loopback), so test_camera_v4l2 DEVICE fails at configure (docs/vm-tests.md).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe vivid n_devs=1 node_types=0x1 num_inputs=1 input_types=0
dev=$(video_node vivid)
v4l2-ctl -d "$dev" --info --list-formats > "$OUT/formats.txt"
step "filtercam camera info: the raw formats"
fc camera info "v4l2:$dev" > "$OUT/info.txt"
for f in "Y16 " "Y10 " "Y12 " "BYR2" "RG10" "RG12" "BA81"; do expect_in "$OUT/info.txt" "  $f"; done
step "free-run capture: refused, vivid's exposure cannot be set"
if fc camera capture "v4l2:$dev" --format Y16 --frames 1 --out "$OUT/free.tif" > "$OUT/free.txt" 2>&1; then
  die "a free-run capture without an exposure control succeeded"
fi
expect_in "$OUT/free.txt" "has no exposure control"
echo "v4l2-vivid: all checks passed"
