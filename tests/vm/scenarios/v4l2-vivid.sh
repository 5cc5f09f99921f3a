# SPDX-License-Identifier: MIT
# The host's V4L2 backend against a real driver, vivid (virtual capture): the raw formats it lists (8/10/12/16-bit
# mono and Bayer, which v4l2loopback cannot offer), the real-driver part of test_camera_v4l2 (formats, a refused
# exposure, mmap streaming bookkeeping), a free-run capture through the CLI (vivid has no exposure control, and the
# frames say so), an exposure refused with a clear error, and the device removed mid-stream. vivid numbers a frame
# like the previous one when generating a frame takes it more than half a frame period (docs/vm-tests.md): Debian's
# v4l2-ctl shows the driver doing it, and the backend's bookkeeping check holds with such frames (renumbered).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe vivid n_devs=1 node_types=0x1 num_inputs=1 input_types=0
dev=$(video_node vivid)
v4l2-ctl -d "$dev" --info --list-formats > "$OUT/formats.txt"
step "filtercam camera info: the raw formats"
fc camera info "v4l2:$dev" > "$OUT/info.txt"
for f in "Y16 " "Y10 " "Y12 " "BYR2" "RG10" "RG12" "BA81"; do expect_in "$OUT/info.txt" "  $f"; done
step "vivid's own sequence numbers, read by v4l2-ctl: 20 frames of 1920x1080 at 5 fps"
v4l2-ctl -d "$dev" --set-fmt-video=width=1920,height=1080,pixelformat=YUYV --set-parm=5 > /dev/null
v4l2-ctl -d "$dev" --stream-mmap=4 --stream-count=20 --verbose > "$OUT/vivid-seq.txt" 2>&1
# Lines 'cap dqbuf: INDEX seq: N bytesused: ...': the driver's numbers, not the backend's.
awk '/seq:/ { for (i = 1; i < NF; i++) if ($i == "seq:") s = $(i + 1); n++; if (n > 1 && s <= last) r++; last = s }
     END { printf "%d frames, %d numbered not after the previous one\n", n, r; if (n != 20) exit 1 }' "$OUT/vivid-seq.txt"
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
