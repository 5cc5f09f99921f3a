# SPDX-License-Identifier: MIT
"""The DFU/DfuSe pieces without a device: layout strings, GETSTATUS, functional descriptors, serial matching,
the erase plan, and USB error mapping (permission denied names the udev remedy)."""
from __future__ import annotations

import errno
import tempfile
from pathlib import Path

import pytest
import usb.core
import usb.util
from click.testing import CliRunner
from firmware_support import SECTORS, dfu_of, firmware_dfu, fixture_flat

from filtercam.cli.firmware import firmware
from filtercam.firmware import discovery, parse_firmware
from filtercam.firmware.boards import BOARDS
from filtercam.firmware.dfu_defs import (
    DfuStatus,
    MemoryLayout,
    Sector,
    find_functional_descriptor,
    parse_layout,
    state_name,
    status_text,
)
from filtercam.firmware.errors import (
    BoardMismatchError,
    DfuDisconnectedError,
    DfuProtocolError,
    NoDfuDeviceError,
    UsbPermissionError,
)
from filtercam.firmware.plan import make_plan
from filtercam.firmware.usb_io import StallError, map_usb_error

F411_LAYOUT = "@Internal Flash  /0x08000000/04*016Kg,01*064Kg,03*128Kg"


def test_f411_layout_string_is_the_board_flash() -> None:
    lay = parse_layout(F411_LAYOUT)
    assert lay.name == "Internal Flash"
    assert [(s.address, s.size) for s in lay.sectors] == SECTORS
    assert all(s.readable and s.erasable and s.writable for s in lay.sectors)
    assert tuple((s.address, s.size) for s in lay.sectors) == BOARDS[1].flash_sectors


def test_layout_flags_and_multiple_zones() -> None:
    lay = parse_layout("@OTP Memory /0x1FFF7800/01*512 e,01*016 e/0x20000000/02*001Ka")
    assert [(s.address, s.size) for s in lay.sectors] == [(0x1FFF7800, 512), (0x1FFF7A00, 16),
                                                          (0x20000000, 1024), (0x20000400, 1024)]
    e, a = lay.sectors[0], lay.sectors[2]
    assert (e.readable, e.erasable, e.writable) == (True, False, True)   # 'e' = readable + writable
    assert (a.readable, a.erasable, a.writable) == (True, False, False)  # 'a' = readable
    for bad in ("Internal Flash", "@x/0x0800/", "@x/zz/01*016Kg", "@x/0x08000000/nonsense"):
        with pytest.raises(DfuProtocolError):
            parse_layout(bad)


def test_getstatus_decoding_and_texts() -> None:
    st = DfuStatus.decode(bytes([0x07, 0x10, 0x27, 0x00, 10, 0]))
    assert (st.status, st.poll_timeout_ms, st.state) == (7, 10000, 10)
    assert st.describe() == "errVERIFY (programmed memory failed verification), state dfuERROR"
    assert status_text(0x0F).startswith("errSTALLEDPKT") and status_text(0x05).startswith("errCHECK_ERASED")
    assert status_text(0x42) == "status 0x42 (not defined by DFU 1.1)"
    assert state_name(5) == "dfuDNLOAD-IDLE" and state_name(0) == "appIDLE"
    with pytest.raises(DfuProtocolError, match="5 bytes"):
        DfuStatus.decode(bytes(5))


def test_functional_descriptor_found_among_other_descriptors() -> None:
    func = find_functional_descriptor(bytes([5, 0x24, 0, 0, 0]) + bytes([9, 0x21, 0x0B, 0xFF, 0, 0, 8, 0x1A, 1]))
    assert (func.transfer_size, func.detach_timeout_ms, func.dfu_version) == (2048, 255, 0x011A)
    assert func.will_detach and func.can_upload and func.can_download
    with pytest.raises(DfuProtocolError):
        find_functional_descriptor(bytes([9, 0x04, 0, 0, 0, 0xFE, 1, 2, 0]))


def test_bootloader_serial_follows_from_the_uid() -> None:
    # uid words 0x00360025, 0x3234510F, 0x37383530: (uid0 + uid2) = 0x376E3555, uid1 >> 16 = 0x3234
    ser = "003600253234510F37383530"
    assert discovery.uid_from_serial(ser) == (0x00360025, 0x3234510F, 0x37383530)
    assert discovery.rom_matches("376E35553234", ser)
    assert discovery.rom_matches("376e35553234", ser) and not discovery.rom_matches("376E35553235", ser)
    assert discovery.rom_serial_value("FFFFFFFF0001000000000002") == (0x00000001 << 16) | 0x0001  # carry dropped
    with pytest.raises(ValueError):
        discovery.uid_from_serial("1234")


def _found(serial: str | None, where: str) -> discovery.Found:
    return discovery.Found(dev=None, serial=serial, location=where)


def test_choosing_the_bootloader() -> None:
    ser = "003600253234510F37383530"
    mine, other = _found("376E35553234", "bus 001 device 005"), _found("11112222ABCD", "bus 001 device 006")
    assert discovery.pick_bootloader([other, mine], ser) is mine
    assert discovery.pick_bootloader([mine], None) is mine
    with pytest.raises(NoDfuDeviceError, match="2 STM32 bootloaders"):
        discovery.pick_bootloader([other, _found(None, "bus 001 device 007")], ser)
    with pytest.raises(NoDfuDeviceError, match="does not belong"):
        discovery.pick_bootloader([other], ser)
    assert discovery.pick_bootloader([_found(None, "x")], ser) is not None  # a ROM without serial: the only one
    # after a detach: the new one, even if its serial does not follow the rule
    rom, matched = discovery.pick_new_bootloader([other, _found("0000", "new")], {"bus 001 device 006"}, ser)
    assert rom is not None and rom.location == "new" and not matched
    with pytest.raises(NoDfuDeviceError, match="choose one with --device"):
        discovery.pick_controller([_found("A" * 24, "1"), _found("B" * 24, "2")], None)


def test_plan_erases_only_the_image_sectors() -> None:
    fw = parse_firmware(dfu_of(fixture_flat()))
    plan = make_plan(fw, parse_layout(F411_LAYOUT))
    assert [s.address for s in plan.erase] == [0x08000000, 0x0800C000, 0x08010000]
    assert plan.write_bytes == fw.header.image_size - 0x8000


def test_plan_refuses_a_foreign_flash_and_unerasable_sectors() -> None:
    fw = parse_firmware(dfu_of(fixture_flat()))
    with pytest.raises(BoardMismatchError, match="STM32F411CE"):
        make_plan(fw, parse_layout("@Internal Flash  /0x08000000/064*0002Kg"))
    ro = MemoryLayout("Internal Flash", tuple(Sector(a, s, True, a != 0x0800C000, True) for a, s in SECTORS))
    with pytest.raises(Exception, match="not erasable"):
        make_plan(fw, ro)


def test_usb_errors_have_meaning() -> None:
    e = map_usb_error(usb.core.USBError("Access denied", errno=errno.EACCES), "open the bootloader")
    assert isinstance(e, UsbPermissionError) and e.exit_code == 5
    assert "70-filtercam.rules" in str(e) and "71-stm32-dfu.rules" in str(e) and "plugdev" in str(e)
    assert isinstance(map_usb_error(usb.core.USBError("x", errno=errno.ENODEV), "w"), DfuDisconnectedError)
    assert isinstance(map_usb_error(usb.core.USBError("x", errno=errno.EPIPE), "w"), StallError)
    assert "timeout" in str(map_usb_error(usb.core.USBTimeoutError("t", errno=errno.ETIMEDOUT), "w"))


def test_permission_denied_on_every_device_is_reported_with_the_remedy(monkeypatch: pytest.MonkeyPatch) -> None:
    class Locked:
        """A device libusb lists but may not open (no udev rule)."""

        bus, address, iProduct, iSerialNumber = 1, 9, 2, 3

    def find(**kw: object) -> list[Locked]:
        return [Locked()] if kw.get("idVendor") == 0x0483 else []

    def get_langids(dev: object) -> tuple[int, ...]:
        raise usb.core.USBError("Access denied (insufficient permissions)", errno=errno.EACCES)

    monkeypatch.setattr(usb.core, "find", lambda find_all=True, **kw: find(**kw))
    monkeypatch.setattr(usb.util, "get_langids", get_langids)
    monkeypatch.setattr(usb.util, "dispose_resources", lambda dev: None)
    with tempfile.TemporaryDirectory() as d:
        path, _ = firmware_dfu(Path(d))
        res = CliRunner().invoke(firmware, ["flash", str(path)])
    assert isinstance(res.exception, UsbPermissionError), res.output
    assert "bus 001 device 009" in str(res.exception) and "udevadm" in str(res.exception)
