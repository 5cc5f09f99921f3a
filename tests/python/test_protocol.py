# SPDX-License-Identifier: MIT
"""filtercam.protocol against the shared vectors, an independent pure-Python decoder and hand-built frames."""
from __future__ import annotations

import dataclasses
import pathlib
import random
import struct
import sys
import zlib

import pytest

from filtercam import protocol as P
from filtercam.errors import VersionMismatchError, result_code

ROOT = pathlib.Path(__file__).resolve().parents[2]
VECTORS = ROOT / "protocol" / "vectors"
sys.path.insert(0, str(ROOT / "protocol" / "tools"))
import fcpdefs  # noqa: E402  (the .def parser: independent of the C codec and of protocol_table.py)

TABLES = fcpdefs.load()
BY_ID = {m.id: m for m in TABLES.messages}


def read_vectors(name: str) -> list[dict[str, str]]:
    out = []
    for line in (VECTORS / name).read_text(encoding="utf-8").splitlines():
        if not line or line.startswith("#"):
            continue
        kind, *tokens = line.split(" ")
        entry = {"kind": kind}
        entry.update(t.split("=", 1) for t in tokens)
        out.append(entry)
    return out


MSGS, BAD, STREAMS = read_vectors("messages.txt"), read_vectors("malformed.txt"), read_vectors("stream.txt")


def values_of(v: dict[str, str], spec: fcpdefs.Field) -> list[int]:
    return [int(x) for x in v[spec.name].split(",")]


def independent_decode(frame: bytes) -> tuple[int, int, dict[str, list[int]]]:
    """Decode a frame from PROTOCOL.md section 2 with struct and zlib only."""
    assert frame[:2] == b"\xfc\x5a"
    length, nlen, msg_id = frame[2], frame[3], frame[4]
    assert nlen == length ^ 0xFF and len(frame) == 11 + length
    (seq,) = struct.unpack_from("<H", frame, 5)
    (crc,) = struct.unpack_from("<I", frame, 7 + length)
    assert crc == zlib.crc32(frame[2:7 + length])
    spec = BY_ID[msg_id]
    assert length == spec.payload_len
    fields = {}
    for f in spec.fields:
        fmt = "<" + fcpdefs.C_TYPES[f.ctype][0] * f.count
        fields[f.name] = list(struct.unpack_from(fmt, frame, 7 + f.offset))
        assert all(f.min <= x <= f.max for x in fields[f.name])
    return msg_id, seq, fields


def test_crc_check_value_and_zlib() -> None:
    assert P.crc32(b"123456789") == 0xCBF43926
    rng = random.Random(5)
    for n in (0, 1, 7, 64, 251):
        data = bytes(rng.randrange(256) for _ in range(n))
        assert P.crc32(data) == zlib.crc32(data)


def test_hand_built_frame() -> None:
    body = bytes([0x00, 0xFF, 0x02, 0x02, 0x01])  # GET_STATUS, seq 0x0102, empty payload
    frame = b"\xfc\x5a" + body + struct.pack("<I", zlib.crc32(body))
    assert P.encode(P.GetStatus(), 0x0102) == frame
    decoded = P.decode(frame)
    assert isinstance(decoded.message, P.GetStatus) and decoded.seq == 0x0102 and decoded.size == len(frame)
    payload = struct.pack("<HBB4iIIIHI", 9, 1, 0, -5, 6, 7, 8, 100, 0, 0, 0, 0)  # a MOVE laid out by hand
    body = bytes([len(payload), len(payload) ^ 0xFF, 0x05, 3, 0]) + payload
    move = P.decode(b"\xfc\x5a" + body + struct.pack("<I", zlib.crc32(body))).message
    assert move == P.Move(move_id=9, axis_mask=1, target_um=[-5, 6, 7, 8], max_velocity_um_s=100)


@pytest.mark.parametrize("vec", MSGS, ids=[v["name"] for v in MSGS])
def test_message_vectors(vec: dict[str, str]) -> None:
    frame = bytes.fromhex(vec["hex"])
    msg_id, seq, fields = independent_decode(frame)
    assert msg_id == int(vec["id"], 16) and seq == int(vec["seq"])
    spec = BY_ID[msg_id]
    for f in spec.fields:
        assert fields[f.name] == values_of(vec, f), f.name
    decoded = P.decode(frame)
    assert decoded.seq == seq and decoded.size == len(frame) and decoded.message.ID == msg_id
    for f in spec.fields:
        got = getattr(decoded.message, f.name)
        assert (got if f.count > 1 else [got]) == values_of(vec, f), f.name
    assert P.encode(decoded.message, seq) == frame


def test_every_message_has_a_vector() -> None:
    assert {int(v["id"], 16) for v in MSGS} == set(BY_ID) == set(P.MESSAGES)


@pytest.mark.parametrize("vec", BAD, ids=[v["name"] for v in BAD])
def test_malformed_vectors(vec: dict[str, str]) -> None:
    with pytest.raises(P.ProtocolError) as info:
        P.decode(bytes.fromhex(vec["hex"]))
    assert info.value.code == P.ErrorCode[vec["verdict"]]
    if "field" in vec:
        assert info.value.field == vec["field"]
    if "detail" in vec:
        assert info.value.detail == int(vec["detail"])
    assert info.value.remedy and info.value.remedy in str(info.value)


def test_malformed_classes_covered() -> None:
    want = {"BAD_CRC", "TRUNCATED", "OVERSIZE", "UNKNOWN_ID", "BAD_LENGTH", "GARBAGE", "BAD_HEADER", "BAD_VALUE"}
    assert want <= {v["verdict"] for v in BAD}


def stream_text(data: bytes, chunk: int) -> str:
    dec = P.StreamDecoder()
    parts = []
    step = chunk or max(len(data), 1)
    for i in range(0, len(data), step):
        for v in dec.feed(data[i:i + step]):
            if v.code == P.ErrorCode.OK:
                parts.append(f"OK:0x{v.msg_id:02X}:{v.seq}")
            else:
                parts.append(v.code.name)
    end = dec.flush()
    if end is not None:
        parts.append(end.name)
    return ",".join(parts) or "NONE"


@pytest.mark.parametrize("vec", STREAMS, ids=[v["name"] for v in STREAMS])
@pytest.mark.parametrize("chunk", [0, 1, 3, 64])
def test_stream_vectors(vec: dict[str, str], chunk: int) -> None:
    assert stream_text(bytes.fromhex(vec["hex"]), chunk) == vec["verdicts"]


def test_stream_unknown_id_reports_the_message_error() -> None:
    frame = P.encode_raw(0x3E, 5, b"")
    (v,) = P.StreamDecoder().feed(frame)
    assert v.code == P.ErrorCode.OK and v.message is None and v.error is not None
    assert v.error.code == P.ErrorCode.UNKNOWN_ID


def test_generated_classes_match_the_c_table() -> None:
    c_table = {row[0]: row for row in P._core.protocol_messages()}
    assert set(c_table) == set(P.MESSAGES)
    for msg_id, cls in P.MESSAGES.items():
        _, name, direction, accept, reply, timeout, payload_len, fields = c_table[msg_id]
        assert (cls.NAME, int(cls.DIRECTION), cls.TIMEOUT_MS) == (name, direction, timeout)
        assert (cls.REPLY or 0) == reply
        assert sum(1 << s for s in cls.ACCEPT) == accept
        assert [tuple(f) for f in cls.FIELDS] == [tuple(f) for f in fields]
        assert sum(fcpdefs.C_TYPES[f.ctype][1] * f.count for f in cls.FIELDS) == payload_len
        for state in P.State:
            assert P.state_accepts(state, msg_id) == (state in cls.ACCEPT and cls.DIRECTION == P.Direction.REQUEST)


def test_code_texts_match_the_c_table() -> None:
    for code in P.ErrorCode:
        assert (code.meaning, code.remedy) == (P.error_meaning(code), P.error_remedy(code))
        assert code.remedy
    for fault in P.FaultCode:
        assert (fault.meaning, fault.remedy) == (P.fault_meaning(fault), P.fault_remedy(fault))
    assert P.ErrorCode.QUEUE_FULL in P.ERROR_ON_WIRE and P.ErrorCode.BAD_CRC not in P.ERROR_ON_WIRE


def test_encode_rejects_bad_values_naming_the_field() -> None:
    with pytest.raises(P.ProtocolError) as info:
        P.encode(P.Move(axis_mask=0), 1)
    assert info.value.code == P.ErrorCode.BAD_VALUE and info.value.field == "axis_mask"
    with pytest.raises(P.ProtocolError) as info:
        P.encode(P.Heartbeat(timeout_ms=1 << 40), 1)
    assert info.value.field == "timeout_ms"
    with pytest.raises(P.ProtocolError) as info:
        P.encode(P.ConfigureAxis(steps_per_mm_milli=80000, travel_min_um=10, travel_max_um=10,
                                 max_velocity_um_s=1, max_accel_um_s2=1, home_fast_um_s=1, home_slow_um_s=1), 1)
    assert info.value.field == "travel_max_um" and info.value.detail == 10
    with pytest.raises(P.ProtocolError):
        P.encode(P.Move(target_um=[1, 2]), 1)
    with pytest.raises(ValueError):
        P.encode(P.GetStatus(), 70000)


def test_round_trip_random_messages() -> None:
    rng = random.Random(11)
    for cls in P.MESSAGES.values():
        for _ in range(20):
            kwargs = {f.name: (rng.randint(f.min, f.max) if f.count == 1 else
                               [rng.randint(f.min, f.max) for _ in range(f.count)]) for f in cls.FIELDS}
            msg = cls(**kwargs)
            seq = rng.randrange(65536)
            try:
                frame = P.encode(msg, seq)
            except P.ProtocolError as e:  # a cross-field rule (PROTOCOL.md 4.3)
                assert e.code == P.ErrorCode.BAD_VALUE
                continue
            assert P.decode(frame) == (msg, seq, len(frame))
            assert dataclasses.asdict(P.decode(frame).message) == dataclasses.asdict(msg)


def test_version_check() -> None:
    P.check_version(P.PROTO_MAJOR, P.PROTO_MINOR + 5)
    with pytest.raises(VersionMismatchError) as info:
        P.check_version(P.PROTO_MAJOR + 1, 2)
    text = str(info.value)
    assert f"{P.PROTO_MAJOR + 1}.2" in text and f"{P.PROTO_MAJOR}.{P.PROTO_MINOR}" in text
    assert "update the host software" in text
    assert info.value.name == "FC_ERR_VERSION" and info.value.code == result_code("FC_ERR_VERSION")


def test_raise_for_error() -> None:
    P.raise_for_error(P.Ack(request_id=P.MsgId.STOP))
    with pytest.raises(P.ProtocolError) as info:
        P.raise_for_error(P.Error(request_id=P.MsgId.MOVE, error=P.ErrorCode.OUT_OF_TRAVEL, field=3, detail=300000))
    assert info.value.code == P.ErrorCode.OUT_OF_TRAVEL and info.value.field == "target_um"
    assert "MOVE" in str(info.value) and "300000" in str(info.value)


def test_usb_descriptors() -> None:
    d = P.usb_descriptors()
    dev = d["device"]
    assert len(dev) == 18 and struct.unpack_from("<HH", dev, 8) == (0x1209, 0x0001)
    assert struct.unpack_from("<H", d["configuration"], 2)[0] == len(d["configuration"]) == 50
    assert d["string2"][2:].decode("utf-16-le") == "filtercam gantry controller"
    serial = P.usb_serial_descriptor((0x00360025, 0x3133470F, 0x36383730))
    assert serial[2:].decode("utf-16-le") == "003600253133470F36383730"
