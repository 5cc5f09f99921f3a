# SPDX-License-Identifier: MIT
"""The filtercam application as the emulated STM32F411 board runs it after the ROM bootloader jumps to it: what
the board's flash holds decides whether and as what it enumerates.

If the flash at 0x08000000 holds an image whose header and CRC verify (fcfiles.image_header), the
board enumerates with the controller's USB identity (the descriptor tables of protocol/src/usb_descriptors.c,
read through filtercam.protocol) and answers, on the vendor interface, IDENTIFY with the board id and firmware
version of that image header, CLOCK_QUERY and GET_STATUS (which the host's client sends when it opens a session)
and DETACH with ACK then a detach; on the DFU run-time interface GETSTATUS,
GETSTATE and DETACH. Anything else gets ERROR NOT_SUPPORTED: the motion firmware itself runs in the simulator
(filtercam-sim), which dfuse_rom.py --app sim pairs with the same emulated ROM.
"""
from __future__ import annotations

import errno
import time
from typing import Any

from model_usb import ModelDevice
from stm32_flash import BASE, Flash

from fcfiles.errors import ImageError
from fcfiles.image_header import Header, verify

DFU_IF = 1
DFU_DETACH, DFU_GETSTATUS, DFU_GETSTATE = 0, 3, 5
APP_IDLE, APP_DETACH = 0, 1


def boot_image(flash: Flash, jump: int) -> Header | None:
    """The header of the image the CPU would run after jumping to `jump`, or None if nothing valid is there."""
    if jump != BASE:
        return None
    try:
        return verify(flash.read(BASE, len(flash.mem)))
    except ImageError:
        return None


class FirmwareApp(ModelDevice):
    """The running application of one board; pending_detach() tells the harness when it leaves for the ROM."""

    def __init__(self, header: Header, uid: tuple[int, int, int]) -> None:
        from filtercam import protocol

        self.p: Any = protocol
        tables = protocol.usb_descriptors()
        strings = {i: tables[f"string{i}"] for i in (0, 1, 2, 4, 5)}
        strings[3] = protocol.usb_serial_descriptor(uid)
        super().__init__(tables["device"], tables["configuration"], strings)
        self.header, self.uid = header, uid
        self.dfu_state = APP_IDLE
        self.decoder = protocol.StreamDecoder()
        self.tx = bytearray()
        self.detach_via: str | None = None

    def pending_detach(self) -> str | None:
        """"dfu" or "protocol" once the board should leave the bus for its ROM (after DETACH's status stage,
        or after the ACK of the protocol's DETACH has been read), else None."""
        return self.detach_via if self.detach_via and not self.tx else None

    def class_request(self, rt: int, req: int, value: int, index: int, data_or_len: bytes | int) -> tuple[int, bytes]:
        if index != DFU_IF:
            return -errno.EPIPE, b""
        if rt & 0x80 and req == DFU_GETSTATUS:
            return 6, bytes([0, 0, 0, 0, self.dfu_state, 0])
        if rt & 0x80 and req == DFU_GETSTATE:
            return 1, bytes([self.dfu_state])
        if not rt & 0x80 and req == DFU_DETACH:
            self.dfu_state = APP_DETACH
            self.detach_via = "dfu"  # bitWillDetach: once the status stage has gone out the board detaches
            return 0, b""
        return -errno.EPIPE, b""

    def _reply(self, msg: Any, seq: int) -> None:
        self.tx += self.p.encode(msg, seq)

    def bulk_out(self, idx: int, data: bytes) -> int:
        if self.gone:
            return -errno.ENODEV
        p = self.p
        for v in self.decoder.feed(data):
            if v.message is None or v.seq is None:
                continue
            m = v.message
            if isinstance(m, p.Identify):
                h = self.header
                self._reply(p.IdentifyRsp(proto_major=p.PROTO_MAJOR, proto_minor=p.PROTO_MINOR,
                                          fw_major=h.fw_version >> 16, fw_minor=(h.fw_version >> 8) & 0xFF,
                                          fw_patch=h.fw_version & 0xFF, axis_count=3, queue_capacity=16,
                                          reserved=0, capabilities=int(p.Cap.DFU_DETACH), build_id=0,
                                          board_uid=list(self.uid), board_type=h.board_id), v.seq)
            elif isinstance(m, p.ClockQuery):  # the host's client seeds its clock estimate when it opens a session
                self._reply(p.Clock(time_us=time.monotonic_ns() // 1000), v.seq)
            elif isinstance(m, p.GetStatus):
                self._reply(p.StatusRsp(state=int(p.State.UNHOMED), current_move_id=0xFFFF,
                                        time_us=time.monotonic_ns() // 1000), v.seq)
            elif isinstance(m, p.Detach):
                self._reply(p.Ack(request_id=int(p.MsgId.DETACH), state=int(p.State.UNHOMED)), v.seq)
                self.detach_via = "protocol"
            else:
                self._reply(p.Error(request_id=int(m.ID), error=int(p.ErrorCode.NOT_SUPPORTED),
                                    state=int(p.State.UNHOMED), field=255, detail=0), v.seq)
        return len(data)

    def bulk_in(self, idx: int, cap: int, run: bool = True) -> tuple[int, bytes]:
        if self.gone:
            return -errno.ENODEV, b""
        if not self.tx:
            return -errno.EAGAIN, b""
        n = min(cap, len(self.tx), 64)
        out = bytes(self.tx[:n])
        del self.tx[:n]
        return n, out
