# SPDX-License-Identifier: MIT
"""Device exceptions: one class per host failure and per protocol error, codes and remedies from the tables."""
from __future__ import annotations

import pytest

from filtercam import _core
from filtercam.errors import (
    BadStateError,
    DeviceError,
    DevicePermissionError,
    DeviceRejectedError,
    FiltercamError,
    NoDeviceError,
    OutOfTravelError,
    VersionMismatchError,
    error_class,
    fault_error,
    raise_result,
)


def _code(name: str) -> int:
    return next(c for c, n, *_ in _core.protocol_errors() if n == name)


def test_wire_errors_map_to_classes_with_remedies() -> None:
    for code, name, meaning, remedy, on_wire in _core.protocol_errors():
        if not on_wire:
            continue
        cls = error_class(code)
        assert issubclass(cls, DeviceRejectedError) and issubclass(cls, FiltercamError)
        with pytest.raises(cls) as ei:
            raise_result(code, {"message": meaning, "request": "MOVE", "state": "IDLE", "field": None,
                                      "detail": 5})
        assert ei.value.code == code and ei.value.name == name and ei.value.remedy == remedy
        assert remedy in str(ei.value)
    assert error_class(_code("BAD_STATE")) is BadStateError
    assert error_class(_code("OUT_OF_TRAVEL")) is OutOfTravelError


def test_host_errors() -> None:
    codes = {name: rc for rc, name, _message, _remedy in _core.result_codes()}
    assert error_class(codes["FC_ERR_NO_DEVICE"]) is NoDeviceError
    assert error_class(codes["FC_ERR_ACCESS"]) is DevicePermissionError
    assert error_class(codes["FC_ERR_VERSION"]) is VersionMismatchError
    with pytest.raises(DevicePermissionError) as ei:
        raise_result(codes["FC_ERR_ACCESS"], {"message": "permission denied"})
    assert "70-filtercam.rules" in str(ei.value) and "plugdev" in str(ei.value)
    assert ei.value.exit_code == 5


def test_fault_error_carries_the_table_remedy() -> None:
    code, name, meaning, remedy = next(f for f in _core.protocol_faults() if f[1] == "WATCHDOG")
    e = fault_error(code, "FAULT")
    assert isinstance(e, DeviceError) and e.fault == "WATCHDOG" and e.remedy == remedy and meaning in str(e)


def test_an_estop_without_a_fault_says_what_to_do() -> None:
    # a software ESTOP latches fault NONE: not "NONE — No fault. None needed", but the way out
    e = fault_error(0, "ESTOP")
    assert e.fault == "NONE" and "emergency stop" in str(e) and "gantry clear" in e.remedy
    assert "None needed" not in str(e)
