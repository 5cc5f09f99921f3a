# SPDX-License-Identifier: MIT
# The simulated sensor feeds v4l2loopback with raw 16-bit frames; the host's V4L2 backend reads them from the
# capture side (negotiation, mmap streaming, sequence numbers, timestamps), and a producer that goes away
# mid-stream is a clear error.
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
modprobe v4l2loopback devices=1 video_nr=20 card_label=fcsim exclusive_caps=1
dev=/dev/video20
W=320 H=240 N=4 # small: the sensor model runs under software emulation
step "simulated sensor frames (sim: camera, 16 bit) into $dev"
python3 "$FILTERCAM_REPO/tests/vm/loopback_feed.py" make "$OUT/frames.y16" $W $H $N
v4l2-ctl -d "$dev" --set-fmt-video-out=width=$W,height=$H,pixelformat=Y16 \
  --stream-out-mmap --stream-loop --stream-from="$OUT/frames.y16" > "$OUT/producer.log" 2>&1 &
PRODUCER=$!
BG_PIDS="$BG_PIDS $PRODUCER"
wait_for "capture format on $dev" sh -c "v4l2-ctl -d $dev --get-fmt-video 2>/dev/null | grep -q Y16"
step "the host's V4L2 backend reads them"
python3 "$FILTERCAM_REPO/tests/vm/loopback_feed.py" check "$dev" "$OUT/frames.y16" $W $H $N
step "the producer goes away mid-stream: the reader gets a clear error, not a hang"
python3 "$FILTERCAM_REPO/tests/vm/loopback_feed.py" stop "$dev" "$PRODUCER" $W $H
echo "v4l2-loopback: all checks passed"
