# SPDX-License-Identifier: MIT
"""Device nodes of the Python device models (model_usb.ModelDevice) in a umockdev testbed: the sysfs record of
the simulator engineer's bridge.device_record, their bridge.UsbHandler answering the usbdevfs ioctls, and the
uevents libusb needs to see a node come and go (which only work from a process under umockdev's preload)."""
from __future__ import annotations

from typing import Callable

import bridge
from gi.repository import UMockdev
from model_usb import ModelDevice

BUSNUM = 1


class Nodes:
    """Device nodes of Python models in a umockdev testbed (the bridge's UsbHandler answers their ioctls)."""

    def __init__(self, testbed: UMockdev.Testbed, next_devnum: Callable[[], int], verbose: bool) -> None:
        self.testbed, self.next_devnum, self.verbose = testbed, next_devnum, verbose
        self.live: dict[str, tuple[bridge.DeviceState, bridge.UsbHandler]] = {}

    def add(self, key: str, port: int, model: ModelDevice, serial: str, interfaces: int) -> None:
        st = bridge.DeviceState(port - 1, 0, BUSNUM, self.next_devnum(), serial)
        record = bridge.device_record(st, model.descriptors()).replace(
            f"A: bNumInterfaces= {bridge.NUM_INTERFACES}", f"A: bNumInterfaces= {interfaces}")
        if not self.testbed.add_from_string(record):
            raise RuntimeError("umockdev refused the device record")
        st.syspath = f"/sys/devices/pci0000:00/0000:00:14.0/usb{BUSNUM}/{BUSNUM}-{port}"
        st.devnode = f"/dev/bus/usb/{BUSNUM:03d}/{st.devnum:03d}"
        handler = bridge.UsbHandler(model, st, self.verbose)  # type: ignore[arg-type]
        self.testbed.attach_ioctl(st.devnode, handler)
        self.testbed.uevent(st.syspath, "add")
        self.live[key] = (st, handler)

    def remove(self, key: str) -> None:
        st, handler = self.live.pop(key)
        handler.fail_all()
        self.testbed.uevent(st.syspath, "remove")
        self.testbed.detach_ioctl(st.devnode)
        self.testbed.remove_device(st.syspath)

    def close(self) -> None:
        for key in list(self.live):
            st, _ = self.live.pop(key)
            self.testbed.detach_ioctl(st.devnode)
