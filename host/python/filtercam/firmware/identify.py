# SPDX-License-Identifier: MIT
"""The two protocol requests the update tool sends to a running controller, IDENTIFY (which board, which firmware)
and DETACH (enter the DFU bootloader), through the one C client (filtercam.Gantry over libfiltercam's USB
transport): a short session without heartbeat or clock sync, so nothing else is sent."""
from __future__ import annotations

from dataclasses import dataclass

from fcfiles.image_header import board_name
from filtercam.errors import DisconnectedError, FiltercamError
from filtercam.firmware.errors import FirmwareDeviceError
from filtercam.gantry import Gantry


@dataclass(frozen=True)
class Identity:
    """What IDENTIFY_RSP says about the controller."""

    board_id: int
    fw_version: str
    proto_version: str
    uid: tuple[int, int, int]
    capabilities: int

    @property
    def board(self) -> str:
        """Human board name."""
        return board_name(self.board_id)


def _session(serial: str | None) -> Gantry:
    """A session with the controller `serial` that sends nothing on its own (IDENTIFY is part of opening it)."""
    try:
        return Gantry.open(serial, "usb", heartbeat_ms=0, clock_sync_ms=0, queue_len=16)
    except FiltercamError as e:
        raise FirmwareDeviceError(f"controller {serial or '(the only one)'}: {e}") from e


def identify(serial: str | None) -> Identity:
    """IDENTIFY the controller `serial` (starts a new protocol session on the device; harmless otherwise)."""
    with _session(serial) as g:
        rsp = g.identity()
    uid = rsp["board_uid"]
    return Identity(board_id=int(rsp["board_type"]),
                    fw_version=f"{rsp['fw_major']}.{rsp['fw_minor']}.{rsp['fw_patch']}",
                    proto_version=f"{rsp['proto_major']}.{rsp['proto_minor']}",
                    uid=(int(uid[0]), int(uid[1]), int(uid[2])), capabilities=int(rsp["capabilities"]))


def protocol_detach(serial: str | None) -> None:
    """The protocol's DETACH: the controller ACKs, then leaves the bus and starts its DFU bootloader."""
    with _session(serial) as g:
        try:
            g.detach()
        except DisconnectedError:
            pass  # gone before its ACK reached us: the goal
        except FiltercamError as e:
            raise FirmwareDeviceError(f"controller {serial} refused DETACH: {e}") from e
