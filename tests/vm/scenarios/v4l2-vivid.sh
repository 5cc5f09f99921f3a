# SPDX-License-Identifier: MIT
# The host's V4L2 backend against a real driver: vivid (virtual capture). Format listing, exposure range errors,
# streaming with mmap and buffer bookkeeping (test_camera_v4l2 DEVICE), then a capture through the CLI.
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe vivid n_devs=1 node_types=0x1 num_inputs=1 input_types=0
dev=$(video_node vivid)
v4l2-ctl -d "$dev" --info --list-formats > "$OUT/formats.txt"
step "filtercam camera list / info / capture"
fc camera list
fc camera info "v4l2:$dev"
fc camera capture "v4l2:$dev" --format Y16 --frames 3 --out "$OUT/vivid.tif"
ls -l "$OUT"/vivid-*.tif
step "test_camera_v4l2 $dev"
"$BUILD/tests/host/camera/test_camera_v4l2" "$dev"
echo "v4l2-vivid: all checks passed"
