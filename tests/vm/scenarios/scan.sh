# SPDX-License-Identifier: MIT
# Issue 13 item 7: a scan end to end over real kernel interfaces. The rig is filtercam-sim-gadget — the firmware core
# on raw_gadget + dummy_hcd (the controller) with a camera on its trigger line (--camera: each pulse becomes a frame
# of the simulated sensor, rendered at the head position of the pulse, written to v4l2loopback stamped with the
# pulse's end). The host side is the product unchanged: `filtercam scan` (USB controller, `v4l2:` camera in free-run
# mode, frames matched to the pulses by the controller's clock), `filtercam dataset check`, `filtercam reconstruct`;
# then every position and the light field against the simulator's noise-free truth (tests/vm/scan_e2e.py).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
E2E="$FILTERCAM_REPO/tests/vm/scan_e2e.py"
modprobe v4l2loopback devices=1 card_label=fc-scan-camera max_buffers=4
NODE=$(video_node fc-scan-camera)

step "the plan and the sensor's calibration"
python3 "$E2E" prepare "$OUT" "$NODE"
# shellcheck disable=SC2046  # the options are one word each
usb_board 00000000000000000000CA5E --camera "$NODE" $(python3 "$E2E" gadget-args)
grep -q "running" "$OUT/gadget.log" || die "the gadget did not start: $(cat "$OUT/gadget.log")"

step "filtercam scan: 3 x 3 positions, 64 x 48 px, bracket 100 + 400 us, over USB and V4L2"
t0=$(cut -d' ' -f1 /proc/uptime)
fc scan "$OUT/plan.toml" --out "$OUT/data" > "$OUT/scan.txt" 2>&1 || { tr '\r' '\n' < "$OUT/scan.txt"; die "filtercam scan failed"; }
tr '\r' '\n' < "$OUT/scan.txt" | tail -n 12
echo "the scan took $(awk -v a="$t0" -v b="$(cut -d' ' -f1 /proc/uptime)" 'BEGIN { print b - a }') s of guest time"

step "filtercam dataset check"
fc dataset check "$OUT/data"

step "filtercam reconstruct"
fc reconstruct "$OUT/data"

step "the data set and the light field against the simulator's truth"
python3 "$E2E" check "$OUT/data"
grep "camera" "$OUT/gadget.log" || true  # pulses that found no buffer were fired again by the scan
if grep -q "camera feed stopped" "$OUT/gadget.log"; then
  die "the gadget's camera feed stopped"
fi
echo "scan: all checks passed"
