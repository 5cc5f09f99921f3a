# SPDX-License-Identifier: MIT
"""Firmware updates of the gantry controller: a checked .dfu file (its format and the image header are fcfiles,
the standard-library layer the firmware build's tools share), the controller identified and detached through
libfiltercam's client, and a DFU 1.1 / DfuSe client on pyusb that updates it through its STM32 ROM bootloader.

    from filtercam.firmware import load_firmware, Flasher
    fw = load_firmware("filtercam-fw.dfu")          # every check before any device is touched
    report = Flasher(fw, serial=None).run()         # detach, erase, write, verify, leave, re-identify

The USB parts (flasher, detach, dfuse, discovery, ...) import pyusb; import them from their modules.
"""
from __future__ import annotations

from filtercam.firmware.firmware_file import FirmwareFile, load_firmware, parse_firmware

__all__ = ["FirmwareFile", "load_firmware", "parse_firmware", "Flasher"]


def __getattr__(name: str) -> object:
    """Lazy export of Flasher, so the file-format modules work without pyusb."""
    if name == "Flasher":
        from filtercam.firmware.flasher import Flasher

        return Flasher
    raise AttributeError(f"module 'filtercam.firmware' has no attribute {name!r}")
