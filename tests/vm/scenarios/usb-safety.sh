# SPDX-License-Identifier: MIT
# Issue 9 over libusb: one `filtercam gantry move` holds the controller (the firmware's stack on raw_gadget +
# dummy_hcd) and is stopped by Ctrl-C, then by a second `filtercam gantry stop` / `estop` through the EP0 safety
# channel (tests/vm/usb_safety.py).
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
SERIAL=00000000000000000000CAFE
usb_board "$SERIAL"
python3 "$FILTERCAM_REPO/tests/vm/usb_safety.py" "$SERIAL"
