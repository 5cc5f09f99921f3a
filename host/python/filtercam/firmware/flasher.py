# SPDX-License-Identifier: MIT
"""The whole update, in the order that keeps a board recoverable: check the file, identify the controller and
refuse a wrong board, detach it into the ROM bootloader, find that bootloader again, erase only the image's
sectors, write, read back and compare, leave, and check that the application comes back with the new version.

An update that stops after the detach (error, Ctrl-C, cable) leaves the board in its bootloader, and running the
same command again finishes it: the tool then starts from the bootloader it finds.
"""
from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Any, Callable

from fcfiles import image_header
from filtercam.firmware import discovery, usb_io
from filtercam.firmware.dfu_defs import IF_PROTOCOL_RUNTIME
from filtercam.firmware.dfu_device import DfuInterface
from filtercam.firmware.dfuse import DfuseSession
from filtercam.firmware.discovery import Found
from filtercam.firmware.errors import (
    RERUN,
    BoardMismatchError,
    DfuDisconnectedError,
    FirmwareDeviceError,
    FlashInterrupted,
    ImageError,
    NoDfuDeviceError,
    VerifyError,
)
from filtercam.firmware.firmware_file import FirmwareFile
from filtercam.firmware.identify import Identity, identify, protocol_detach
from filtercam.firmware.plan import FlashPlan, make_plan
from filtercam.progress import Progress, no_progress

Say = Callable[[str], None]
BOOTLOADER_TIMEOUT_S = 10.0
APPLICATION_TIMEOUT_S = 15.0


def _quiet(_line: str) -> None:
    pass


@dataclass
class FlashReport:
    """What an update did."""

    serial: str | None
    bootloader_serial: str | None
    board: str
    started_in: str                      # "application" or "bootloader"
    previous_version: str | None
    version: str
    erased: list[str] = field(default_factory=list)
    written_bytes: int = 0
    verified: bool = False
    running_version: str | None = None
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return asdict(self)


def detach_controller(app: Found, method: str = "dfu") -> None:
    """Send the controller to its bootloader: DFU_DETACH on the run-time interface ("dfu") or the protocol's
    DETACH message ("protocol")."""
    if method == "protocol":
        protocol_detach(app.serial)
        return
    dev = usb_io.find_at(app.bus, app.address)  # the DFU run-time interface is pyusb's, like all of DFU
    if dev is None:
        raise DfuDisconnectedError(f"the controller at {app.location} disconnected before the detach")
    _, rt = DfuInterface.find(dev, IF_PROTOCOL_RUNTIME)
    rt.claim()
    rt.detach(rt.functional.detach_timeout_ms)
    if not rt.functional.will_detach:  # DFU 1.1 §5.1: the host then resets the bus within wDetachTimeout
        try:
            dev.reset()
        except Exception:  # noqa: BLE001 - the device may already be gone, which is the goal
            pass


def _check_identity(fw: FirmwareFile, ident: Identity, app: Found) -> None:
    if ident.board_id != fw.header.board_id:
        raise BoardMismatchError(f"{fw.path} is built for {fw.board.name} (board id {fw.header.board_id}) but "
                                 f"controller {app.serial} is a {ident.board} (board id {ident.board_id}): "
                                 "nothing was changed")


class Flasher:
    """One update of one board with one file."""

    def __init__(self, fw: FirmwareFile, serial: str | None = None, *, verify: bool = True,
                 progress: Progress = no_progress, say: Say = _quiet, method: str = "dfu") -> None:
        self.fw = fw
        self.serial = serial
        self.verify = verify
        self.progress = progress
        self.say = say
        self.method = method

    # ------------------------------------------------------------------ finding the board
    def _locate(self, report: FlashReport) -> Found:
        """The bootloader to flash: after detaching the running controller, or one already waiting."""
        apps, denied_apps = discovery.list_controllers()
        app = discovery.pick_controller(apps, self.serial)
        roms_before, denied_roms = discovery.list_bootloaders(self.fw.board)
        if app is None:
            rom = discovery.pick_bootloader(roms_before, self.serial)
            if rom is None:
                if denied_apps or denied_roms:
                    raise discovery.denied_error(denied_apps + denied_roms, "a controller or bootloader")
                who = f"controller {self.serial}" if self.serial else "filtercam controller"
                raise NoDfuDeviceError(f"no {who} and no STM32 bootloader (0483:df11) found on USB: connect the "
                                       "board (or hold BOOT0, tap NRST, release BOOT0 to start its bootloader)")
            self.say(f"found a board waiting in its bootloader at {rom.location}: it cannot say which board it "
                     f"is, so the {self.fw.board.mcu} flash layout it reports is checked instead")
            report.started_in, report.bootloader_serial = "bootloader", rom.serial
            return rom
        assert app.serial is not None
        ident = identify(app.serial)
        report.serial, report.previous_version = app.serial, ident.fw_version
        _check_identity(self.fw, ident, app)
        self.say(f"controller {app.serial}: {ident.board}, firmware {ident.fw_version} -> {self.fw.version}")
        before = {f.location for f in roms_before}
        detach_controller(app, self.method)
        self.say("detached; waiting for its ROM bootloader")

        def probe() -> Found | None:
            found, _ = discovery.list_bootloaders(self.fw.board)
            rom, matched = discovery.pick_new_bootloader(found, before, app.serial or "")
            if rom is not None and not matched:
                self.say(f"the bootloader's serial {rom.serial} does not follow from {app.serial}; using the one "
                         "that appeared after the detach")
            return rom

        try:
            rom = discovery.wait_for(probe, BOOTLOADER_TIMEOUT_S)
        except KeyboardInterrupt:
            raise FlashInterrupted(f"interrupted while waiting for the bootloader: {RERUN}") from None
        if rom is None:
            raise FirmwareDeviceError(f"controller {app.serial} was detached, but no STM32 bootloader appeared "
                                      f"within {BOOTLOADER_TIMEOUT_S:.0f} s (on Linux check the udev rule for "
                                      "0483:df11; on the board keep PA3/PA10 free)")
        report.bootloader_serial = rom.serial
        return rom

    # ------------------------------------------------------------------ programming
    def _program(self, s: DfuseSession, plan: FlashPlan, report: FlashReport) -> None:
        with self.progress("erase", plan.erase_bytes) as advance:
            for sector in plan.erase:
                s.erase_sector(sector.address)
                report.erased.append(f"0x{sector.address:08x}+{sector.size // 1024}K")
                advance(sector.size)
        with self.progress("write", plan.write_bytes) as advance:
            for addr, data in plan.elements:
                s.write(addr, data, advance)
                report.written_bytes += len(data)

    def _verify(self, s: DfuseSession, plan: FlashPlan) -> None:
        got: list[tuple[int, bytes]] = []
        with self.progress("verify", plan.write_bytes) as advance:
            for addr, data in plan.elements:
                back = s.read(addr, len(data), advance)
                if back != data:
                    at = next(i for i in range(len(data)) if back[i] != data[i])
                    raise VerifyError(f"verify failed: flash at 0x{addr + at:08x} holds 0x{back[at]:02x}, the file "
                                      f"0x{data[at]:02x}")
                got.append((addr, back))
        flat = bytearray(b"\xff" * self.fw.header.image_size)
        for addr, back in got:
            flat[addr - self.fw.header.load_addr:addr - self.fw.header.load_addr + len(back)] = back
        try:
            image_header.verify(bytes(flat))
        except ImageError as e:
            raise VerifyError(f"verify failed: the flash read back does not pass the image CRC ({e})") from e

    def _flash_bootloader(self, rom: Found, report: FlashReport) -> None:
        phase = "prepare"
        try:
            with DfuseSession(rom.dev) as s:
                s.ensure_idle()
                plan = make_plan(self.fw, s.layout)
                phase = "erase and write"
                self._program(s, plan, report)
                if self.verify:
                    phase = "verify"
                    self._verify(s, plan)
                    report.verified = True
                phase = "leave"
                s.leave(self.fw.header.load_addr)
        except KeyboardInterrupt:
            raise FlashInterrupted(f"interrupted during {phase}: {RERUN}") from None
        except DfuDisconnectedError as e:
            e.args = (f"{e} during {phase}: if the board is still powered its bootloader comes back, run the "
                      "command again; after a power cut hold BOOT0, tap NRST and run it again",)
            raise
        except FirmwareDeviceError as e:
            if phase != "leave":
                e.args = (f"{e}; {RERUN}",)
            raise

    # ------------------------------------------------------------------ the application again
    def _wait_application(self, rom: Found, report: FlashReport, before: set[str]) -> None:
        def probe() -> tuple[Found, Identity] | None:
            apps, _ = discovery.list_controllers()
            if report.serial:
                hits = [a for a in apps if a.serial == report.serial]
            else:
                hits = [a for a in apps if discovery.rom_matches(rom.serial, a.serial or "")] or \
                       [a for a in apps if a.location not in before]
            return (hits[0], identify(hits[0].serial)) if len(hits) == 1 else None

        try:
            got = discovery.wait_for(probe, APPLICATION_TIMEOUT_S)
        except KeyboardInterrupt:
            raise FlashInterrupted("interrupted while waiting for the controller to restart: the image is written; "
                                   "check it with `filtercam devices`") from None
        if got is None:
            raise FirmwareDeviceError(f"the image is written{' and verified' if report.verified else ''}, but the "
                                      f"controller did not come back within {APPLICATION_TIMEOUT_S:.0f} s: "
                                      "power-cycle the board; if it stays dark, hold BOOT0, tap NRST and flash again")
        app, ident = got
        report.serial = report.serial or app.serial
        report.running_version = ident.fw_version
        if ident.fw_version != self.fw.version or ident.board_id != self.fw.header.board_id:
            raise FirmwareDeviceError(f"the controller came back running {ident.board} firmware {ident.fw_version}, "
                                      f"not the {self.fw.board.name} firmware {self.fw.version} just written")

    def run(self) -> FlashReport:
        """Do the update; raises a FiltercamError subclass on any failure (see the module doc for the state
        the board is left in)."""
        t0 = time.monotonic()
        report = FlashReport(None, None, self.fw.board.name, "application", None, self.fw.version)
        rom = self._locate(report)
        apps_before = {a.location for a in discovery.list_controllers()[0]}
        self._flash_bootloader(rom, report)
        self.say("written; waiting for the controller to restart")
        self._wait_application(rom, report, apps_before)
        report.seconds = round(time.monotonic() - t0, 3)
        return report
