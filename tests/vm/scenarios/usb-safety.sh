# SPDX-License-Identifier: MIT
# Issue 9's second client over libusb: one `filtercam gantry move` holds the controller (the firmware's stack on
# raw_gadget + dummy_hcd), a second `filtercam gantry stop` / `estop` reaches it through the EP0 safety channel.
# not in all: 200 s under emulation on a loaded host (four CLI starts in sequence), beyond the tier's 600 s CI budget
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
SERIAL=00000000000000000000CAFE
usb_board "$SERIAL"
python3 "$FILTERCAM_REPO/tests/vm/usb_safety.py" "$SERIAL"
