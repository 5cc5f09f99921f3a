# SPDX-License-Identifier: MIT
# The simulated sensor feeds v4l2loopback (built from v4l2loopback-dkms) with raw Y16 frames; the host's V4L2
# backend negotiates the format, streams with mmap, gets the pixels unchanged with kernel timestamps, and counts the
# frames it fell behind on as drops. On a second node, Y12, which this v4l2loopback mis-sizes: refused, clearly. v4l2loopback 0.12.7 has no packed 10/12-bit format
# (MIPI Y10P/Y12P): those are covered by vivid's list and the backend's fake ioctl layer (docs/vm-tests.md).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe v4l2loopback devices=2 card_label=fc-loopback-16,fc-loopback-12 max_buffers=4
step "Y16 (16-bit)"
python3 "$FILTERCAM_REPO/tests/vm/v4l2_loopback.py" "$(video_node fc-loopback-16)" Y16
step "Y12: v4l2loopback 0.12.7 sizes it as if packed (1.5 bytes a pixel), which V4L2's Y12 (16-bit words) is not"
if python3 "$FILTERCAM_REPO/tests/vm/v4l2_loopback.py" "$(video_node fc-loopback-12)" Y12 > "$OUT/y12.txt" 2>&1; then
  die "the backend accepted a Y12 node whose bytes per line are too few"
fi
grep -v '^  ' "$OUT/y12.txt"
expect_in "$OUT/y12.txt" "the driver reports 240 bytes per line and 28800 per image, too few for Y12 160x120"
echo "v4l2-loopback: all checks passed"
