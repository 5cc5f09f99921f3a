# SPDX-License-Identifier: MIT
# The host's V4L2 backend against a real driver, vivid (virtual capture): the raw formats it lists (8/10/12/16-bit
# mono and Bayer, which v4l2loopback cannot offer), the real-driver part of test_camera_v4l2 (formats, a refused
# exposure, mmap streaming bookkeeping), a free-run capture through the CLI (vivid has no exposure control, and the
# frames say so), an exposure refused with a clear error, and the device removed mid-stream.
# not in all: QUARANTINED — in a CI clone test_camera_v4l2 saw vivid hand out a frame with the previous frame's sequence number (test_camera_v4l2.c:152), an open question (driver or backend); run it by name
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe vivid n_devs=1 node_types=0x1 num_inputs=1 input_types=0
dev=$(video_node vivid)
v4l2-ctl -d "$dev" --info --list-formats > "$OUT/formats.txt"
step "filtercam camera info: the raw formats"
fc camera info "v4l2:$dev" > "$OUT/info.txt"
for f in "Y16 " "Y10 " "Y12 " "BYR2" "RG10" "RG12" "BA81"; do expect_in "$OUT/info.txt" "  $f"; done
step "test_camera_v4l2 $dev: the backend's real-driver checks"
"$BUILD/tests/host/camera/test_camera_v4l2" "$dev"
step "free-run capture through the CLI: Y16 frames written"
fc camera capture "v4l2:$dev" --format Y16 --frames 2 --out "$OUT/free.tif" > "$OUT/free.txt" 2>&1 || {
  cat "$OUT/free.txt"; die "free-run capture failed"; }
cat "$OUT/free.txt"
ls "$OUT"/free*.tif
step "an exposure asked of a camera without an exposure control: refused, named"
if fc camera capture "v4l2:$dev" --format Y16 --exposure 1000 --frames 1 --out "$OUT/exp.tif" > "$OUT/exp.txt" 2>&1; then
  die "an exposure was accepted by a camera without an exposure control"
fi
cat "$OUT/exp.txt"
expect_in "$OUT/exp.txt" "has no exposure control"
grep -q Traceback "$OUT/exp.txt" && die "a traceback instead of a message"
step "the device removed mid-stream"
python3 "$FILTERCAM_REPO/tests/vm/v4l2_removal.py" "$dev" vivid.0
echo "v4l2-vivid: all checks passed"
