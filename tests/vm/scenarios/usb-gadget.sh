# SPDX-License-Identifier: MIT
# The firmware's own USB stack (firmware/usb) on Linux raw_gadget + dummy_hcd, against unmodified host software:
# the kernel's enumeration (lsusb -v), Debian's dfu-util, pyusb, the host library's libusb transport through the
# CLI (identify, a move, hotplug removal and arrival), and `filtercam firmware detach`.
set -eu
. "$FILTERCAM_REPO/tests/vm/lib.sh"
SERIAL=00000000000000000000CAFE
usb_board "$SERIAL"

step "lsusb -v: the descriptors the kernel read from the firmware's stack"
lsusb -v -d 1209:0001 > "$OUT/lsusb.txt" 2>&1 || true
cat "$OUT/lsusb.txt"
expect_in "$OUT/lsusb.txt" "idVendor           0x1209"
expect_in "$OUT/lsusb.txt" "iSerial                 3 $SERIAL"
expect_in "$OUT/lsusb.txt" "bInterfaceClass       255 Vendor Specific Class"
expect_in "$OUT/lsusb.txt" "bInterfaceClass       254 Application Specific Interface"
expect_in "$OUT/lsusb.txt" "wMaxPacketSize     0x0040  1x 64 bytes"
expect_in "$OUT/lsusb.txt" "Device Status:"

step "dfu-util -l: the DFU run-time interface"
dfu-util -l > "$OUT/dfu-util.txt" 2>&1 || true
cat "$OUT/dfu-util.txt"
expect_in "$OUT/dfu-util.txt" "Found Runtime: [1209:0001]"
expect_in "$OUT/dfu-util.txt" "serial=\"$SERIAL\""

step "pyusb: descriptors, MS OS 2.0, one protocol round trip"
python3 "$FILTERCAM_REPO/tests/vm/usb_pyusb.py" "$SERIAL"

step "filtercam devices / gantry info over the host's libusb transport"
fc devices
fc gantry --device "$SERIAL" info

step "hotplug: cable out and in mid-move, the host reconnects by serial"
python3 "$FILTERCAM_REPO/tests/vm/usb_hotplug.py" "$SERIAL" "$GADGET_PID"

step "filtercam firmware detach: DFU_DETACH, the device leaves the bus"
fc firmware detach --device "$SERIAL" > "$OUT/detach.txt" 2>&1 || true
cat "$OUT/detach.txt"
expect_in "$OUT/detach.txt" "was detached"
wait_usb 1209:0001 absent
echo "usb-gadget: all checks passed"
