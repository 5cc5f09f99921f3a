# SPDX-License-Identifier: MIT
"""Inside the VM: pyusb (libusb backend) against the firmware's USB stack on raw_gadget. Runs the same client as the
umockdev test (tests/python/sim_pyusb_child.py) and checks what it found, then the Microsoft OS 2.0 descriptors."""
from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import usb.core

REPO = Path(__file__).resolve().parents[2]


def main() -> int:
    serial = sys.argv[1]
    out = subprocess.run([sys.executable, str(REPO / "tests/python/sim_pyusb_child.py")], capture_output=True,
                         text=True, timeout=60)
    print(out.stdout, out.stderr)
    r = json.loads(out.stdout)
    assert r["found"] and r["serial"] == serial, r
    assert r["product"] == "filtercam gantry controller" and r["bcdUSB"] == 0x0210, r
    assert r["interfaces"] == [[0, 0xFF, 0, 0], [1, 0xFE, 1, 1]], r
    assert r["endpoints"] == [0x01, 0x81, 64], r
    assert r["dfu"] == {"attributes": 0x0B, "detach_timeout_ms": 1000, "transfer_size": 2048, "version": 0x0110}
    assert r["identify"]["uid"] == serial and r["identify"]["board_type"] == 0xFFFE, r

    dev = usb.core.find(idVendor=0x1209, idProduct=0x0001)
    bos = bytes(dev.ctrl_transfer(0x80, 6, 0x0F00, 0, 255))
    assert bos[1] == 0x0F and struct.unpack_from("<H", bos, 2)[0] == len(bos), bos.hex()
    vendor_code = bos[-2]  # MS OS 2.0 platform capability: ... wMSOSDescriptorSetTotalLength, bMS_VendorCode, 0
    total = struct.unpack_from("<H", bos, len(bos) - 4)[0]
    msos = bytes(dev.ctrl_transfer(0xC0, vendor_code, 0, 7, total))
    assert len(msos) == total and msos[2:4] == b"\x00\x00", msos.hex()  # MS_OS_20_SET_HEADER_DESCRIPTOR
    assert b"WINUSB\x00\x00" in msos, "WinUSB compatible ID"
    # Requests the device does not know, or malformed ones, stall; the next request works.
    malformed = [(0x80, 6, 0x0700, 0, 10),          # OTHER_SPEED_CONFIGURATION (full-speed only device)
                 (0x80, 6, 0x0363, 0x0409, 255),    # string descriptor 99 does not exist
                 (0x80, 6, 0x0000, 0, 64),          # descriptor type 0
                 (0x00, 9, 1, 0, b"xx"),            # SET_CONFIGURATION with a data stage
                 (0xC0, vendor_code, 0, 99, 16)]    # MS OS 2.0 vendor request with an unknown wIndex
    for rt, req, value, index, arg in malformed:
        try:
            dev.ctrl_transfer(rt, req, value, index, arg)
            raise AssertionError(f"request {rt:02x} {req} {value:04x} {index} did not stall")
        except usb.core.USBError as e:
            assert e.errno == 32, e  # EPIPE: stall
        assert bytes(dev.ctrl_transfer(0x80, 6, 0x0100, 0, 18))[:2] == b"\x12\x01"
    print(f"pyusb: ok (BOS {len(bos)} bytes, MS OS 2.0 set {total} bytes, vendor code {vendor_code})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
