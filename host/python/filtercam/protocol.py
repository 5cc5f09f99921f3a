# SPDX-License-Identifier: MIT
"""The filtercam gantry protocol in Python, through the one C codec (fcproto) in filtercam._core.

Typed message classes (dataclasses, one per message of protocol/include/fcproto/messages.def) and the code
enumerations live in :mod:`filtercam.protocol_table` (generated) and are re-exported here::

    frame = protocol.encode(protocol.Move(move_id=1, axis_mask=1, target_um=[1000, 0, 0, 0]), seq=7)
    decoded = protocol.decode(frame)          # Decoded(message=Move(...), seq=7, size=49)

Codec verdicts become :class:`ProtocolError` (with the error code, the field and the remedy text).
"""
from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import NamedTuple

from filtercam import _core
from filtercam.errors import FiltercamError, VersionMismatchError, result_code
from filtercam.protocol_table import (  # noqa: F401 - re-exported API
    ERROR_ON_WIRE,
    ERROR_TEXT,
    FAULT_TEXT,
    MESSAGES,
    PROTO_MAJOR,
    PROTO_MINOR,
    STATE_DOC,
    Ack,
    AuxIn,
    AuxOut,
    AuxState,
    AxisFlag,
    BoardType,
    Cap,
    ClearFault,
    Clock,
    ClockQuery,
    ConfigKey,
    ConfigRead,
    ConfigSave,
    ConfigureAxis,
    ConfigValue,
    ConfigWrite,
    Detach,
    Direction,
    Error,
    ErrorCode,
    Estop,
    Fault,
    FaultCode,
    FieldSpec,
    GetAux,
    GetStatus,
    Heartbeat,
    Home,
    Homed,
    Identify,
    IdentifyRsp,
    LimitHit,
    Message,
    Move,
    MoveDone,
    MoveFlag,
    MoveQueued,
    MoveResult,
    MsgId,
    QueueLow,
    Reboot,
    SetAux,
    State,
    StateChanged,
    StatusRsp,
    Stop,
    Trigger,
    TriggerFired,
    WatchdogExpired,
    config_axis_key,
)

MAX_PAYLOAD = 240
MAX_FRAME = 251


def error_meaning(code: int) -> str:
    """Meaning of an error code (a code unknown to this version gets a generic text)."""
    return _core.protocol_error_text(int(code))[1]


def error_remedy(code: int) -> str:
    """What the user should do about an error code."""
    return _core.protocol_error_text(int(code))[2]


def fault_meaning(code: int) -> str:
    """Meaning of a fault code."""
    return _core.protocol_fault_text(int(code))[1]


def fault_remedy(code: int) -> str:
    """What the user should do about a fault code."""
    return _core.protocol_fault_text(int(code))[2]


def _code(value: int) -> ErrorCode | int:
    try:
        return ErrorCode(value)
    except ValueError:
        return value


class ProtocolError(FiltercamError):
    """A codec verdict or an ERROR response: `code` (ErrorCode), `field` (name or None), `detail`, `remedy`."""

    def __init__(self, code: int, field: str | None = None, detail: int = 0, context: str = "") -> None:
        verdict = _code(code)
        name = verdict.name if isinstance(verdict, ErrorCode) else f"error {code}"
        where = f" (field {field}, limit {detail})" if field else ""
        prefix = f"{context}: " if context else ""
        super().__init__(f"{prefix}{name}: {error_meaning(code)}{where}", name=name, remedy=error_remedy(code))
        self.code: ErrorCode | int = verdict
        self.field = field
        self.detail = detail


class Decoded(NamedTuple):
    """A decoded frame: the typed message, its sequence number and the frame size in bytes."""

    message: Message
    seq: int
    size: int


def _flatten(msg: Message) -> list[int]:
    values: list[int] = []
    for spec in msg.FIELDS:
        v = getattr(msg, spec.name)
        if spec.count == 1:
            values.append(int(v))
        else:
            items = list(v)
            if len(items) != spec.count:
                raise ProtocolError(ErrorCode.BAD_VALUE, spec.name, spec.count, f"{msg.NAME} needs {spec.count} values")
            values.extend(int(x) for x in items)
    return values


def _build(msg_id: int, values: Iterable[int]) -> Message:
    cls = MESSAGES[msg_id]
    it = iter(values)
    kwargs: dict[str, object] = {}
    for spec in cls.FIELDS:
        kwargs[spec.name] = next(it) if spec.count == 1 else [next(it) for _ in range(spec.count)]
    return cls(**kwargs)


def _field_name(msg_id: int, index: int) -> str | None:
    cls = MESSAGES.get(msg_id)
    return cls.FIELDS[index].name if cls is not None and 0 <= index < len(cls.FIELDS) else None


def encode(msg: Message, seq: int) -> bytes:
    """One frame carrying msg with sequence number seq (0..65535); ProtocolError(BAD_VALUE) names a bad field."""
    if not isinstance(msg, Message) or not dataclasses.is_dataclass(msg):
        raise TypeError("encode() needs a protocol message instance")
    err, field, detail, frame = _core.protocol_encode(int(msg.ID), int(seq), _flatten(msg))
    if err != ErrorCode.OK:
        raise ProtocolError(err, _field_name(msg.ID, field), detail, f"cannot encode {msg.NAME}")
    return frame


def decode(frame: bytes) -> Decoded:
    """Decode the one frame at the start of `frame`; malformed input raises ProtocolError with the verdict."""
    err, field, detail, used, msg_id, seq, values = _core.protocol_decode(bytes(frame))
    if err != ErrorCode.OK:
        raise ProtocolError(err, _field_name(msg_id, field), detail, "cannot decode frame")
    return Decoded(_build(msg_id, values), seq, used)


class Verdict(NamedTuple):
    """One result of the stream decoder: a frame (code OK, with its message, or with `error` if the frame is
    valid but its message is not: unknown id, wrong length, bad value), or a frame-level error code."""

    code: ErrorCode
    msg_id: int | None = None
    seq: int | None = None
    message: Message | None = None
    error: ProtocolError | None = None


class StreamDecoder:
    """Finds frames in a byte stream (USB bulk, UART, socket) and resynchronises after corruption (PROTOCOL.md 2.3)."""

    def __init__(self) -> None:
        self._s = _core.ProtocolStream()

    def feed(self, data: bytes) -> list[Verdict]:
        """Feed bytes; returns every verdict they complete, in order."""
        out: list[Verdict] = []
        for err, msg_id, seq, _payload in self._s.feed(bytes(data)):
            if err != ErrorCode.OK:
                out.append(Verdict(ErrorCode(err)))
                continue
            frame = encode_raw(msg_id, seq, _payload)
            try:
                out.append(Verdict(ErrorCode.OK, msg_id, seq, decode(frame).message))
            except ProtocolError as e:
                out.append(Verdict(ErrorCode.OK, msg_id, seq, None, e))
        return out

    def flush(self) -> ErrorCode | None:
        """End of input: TRUNCATED / GARBAGE if something was pending, else None. Resets the decoder."""
        err = self._s.flush()
        return None if err == ErrorCode.AGAIN else ErrorCode(err)

    @property
    def stats(self) -> dict[str, int]:
        """Valid frames, rejected frames and skipped bytes so far."""
        return {"frames_ok": self._s.frames_ok, "frames_bad": self._s.frames_bad,
                "bytes_skipped": self._s.bytes_skipped}


def encode_raw(msg_id: int, seq: int, payload: bytes) -> bytes:
    """A frame around arbitrary payload bytes (no message checks), built by the C codec: for tests and tools."""
    err, frame = _core.protocol_frame(int(msg_id) & 0xFF, int(seq) & 0xFFFF, bytes(payload))
    if err != ErrorCode.OK:
        raise ProtocolError(err, None, len(payload), "cannot frame payload")
    return bytes(frame)


def crc32(data: bytes) -> int:
    """CRC-32/ISO-HDLC as used in the frame trailer."""
    return _core.protocol_crc32(bytes(data))


def check_version(major: int, minor: int) -> None:
    """Raise VersionMismatchError (naming both versions and what to do) unless the device's major equals ours."""
    err, message = _core.protocol_version_check(int(major), int(minor))
    if err != ErrorCode.OK:
        code = result_code("FC_ERR_VERSION")
        raise VersionMismatchError(message, code=code, name="FC_ERR_VERSION", remedy=_core.result_info(code)[2])


def raise_for_error(response: Message, request: str = "") -> None:
    """Raise ProtocolError for an ERROR response (the device refused the request); no-op for other responses."""
    if isinstance(response, Error):
        field = _field_name(response.request_id, response.field) if response.field != 255 else None
        known = response.request_id in MESSAGES
        name = MESSAGES[response.request_id].NAME if known else f"request 0x{response.request_id:02X}"
        raise ProtocolError(response.error, field, response.detail, request or f"device refused {name}")


def state_accepts(state: State | int, msg_id: MsgId | int) -> bool:
    """Whether a device in `state` executes request `msg_id` (the acceptance table of PROTOCOL.md)."""
    return bool(_core.protocol_state_accepts(int(state), int(msg_id)))


def usb_descriptors() -> dict[str, bytes]:
    """The USB descriptor tables the controller serves (device, configuration, bos, msos20, string0..5)."""
    return dict(_core.protocol_usb_descriptors())


def usb_serial_descriptor(uid: tuple[int, int, int]) -> bytes:
    """Serial-number string descriptor for a 96-bit unique id."""
    return _core.protocol_usb_serial(*uid)
