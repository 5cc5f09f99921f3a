# SPDX-License-Identifier: MIT
"""filtercam's one exception hierarchy, and the mapping from libfiltercam's result codes onto it.

Every user-facing failure derives from :class:`FiltercamError`. A failed C call returns an ``fc_result``
(host/include/filtercam/result.h): negative for a host-side failure, positive for the protocol error code a
controller refused a command with. :func:`raise_result` turns one into an exception; the class is chosen by the
code's NAME from the one C table (``_core.result_info``), so no number is written down in Python. Each exception
carries ``code`` (the fc_result), ``name`` (its symbolic name) and ``remedy`` (what to do, from the table).
"""
from __future__ import annotations

from typing import Any, NoReturn

# The root of the hierarchy is defined in fcfiles, the layer below, so that the firmware tools raise it too.
from fcfiles.errors import FiltercamError as FiltercamError
from fcfiles.errors import InputError as InputError


class NoSolutionError(InputError):
    """The requested construction has no solution (e.g. no dual filter exists with that support)."""


class UnsupportedError(InputError):
    """A valid request that is not supported: a combination of options not implemented, or a capability the
    controller or transport lacks."""


class LibraryError(FiltercamError):
    """A failure inside libfiltercam that is neither the caller's input nor the device's (numerics, memory,
    threads)."""


class NoSpaceError(FiltercamError):
    """No space left on the device being written."""


class DeviceError(FiltercamError):
    """A failure talking to a device (the gantry controller, its bootloader)."""

    exit_code = 3


class NoDeviceError(DeviceError):
    """No controller found (or none with the requested serial number)."""

    exit_code = 4


class DevicePermissionError(DeviceError):
    """The USB device exists but may not be opened: the udev rule is missing."""

    exit_code = 5


class DeviceBusyError(DeviceError):
    """Another program holds the controller's interface."""


class DeviceTimeoutError(DeviceError):
    """The controller did not answer within the protocol's retransmission budget."""


class DisconnectedError(DeviceError):
    """The controller went away during the call (unplugged, daemon stopped), or its handle is closing."""


class TransportError(DeviceError):
    """Any other USB, socket or file I/O failure."""


class ProtocolViolationError(DeviceError):
    """The controller sent something the protocol does not allow."""


class VersionMismatchError(DeviceError):
    """Host and controller speak different protocol major versions; the message names both and what to do."""

    exit_code = 6


class DeviceRejectedError(DeviceError):
    """The controller answered a command with ERROR: nothing was executed.

    ``request`` names the command, ``state`` the device state then, ``field`` the offending field (or None),
    ``detail`` the protocol's extra value (violated limit, key, version).
    """

    def __init__(self, message: str, *, code: int, name: str, remedy: str, request: str = "", state: str = "",
                 field: str | None = None, detail: int = 0) -> None:
        super().__init__(message, code=code, name=name, remedy=remedy)
        self.request = request
        self.state = state
        self.field = field
        self.detail = detail


class BadValueError(DeviceRejectedError):
    """A field is outside its documented range (BAD_VALUE)."""


class BadStateError(DeviceRejectedError):
    """The command is not accepted in the current device state (BAD_STATE), e.g. MOVE before HOME."""


class QueueFullError(DeviceRejectedError):
    """The motion queue is full (QUEUE_FULL)."""


class AxisUnconfiguredError(DeviceRejectedError):
    """The axis was never configured (AXIS_UNCONFIGURED)."""


class OutOfTravelError(DeviceRejectedError):
    """The target lies outside the soft limits (OUT_OF_TRAVEL)."""


class UnknownKeyError(DeviceRejectedError):
    """Unknown configuration key (UNKNOWN_KEY)."""


class CausePersistsError(DeviceRejectedError):
    """CLEAR_FAULT refused: the cause is still present (CAUSE_PERSISTS)."""


class FlashError(DeviceRejectedError):
    """Writing the configuration to flash failed (FLASH)."""


class NotSupportedError(DeviceRejectedError):
    """The board lacks the capability (NOT_SUPPORTED)."""


class DeviceBusyRetryError(DeviceRejectedError):
    """The device is busy with a slow operation; retry (BUSY)."""


class FirmwareError(DeviceRejectedError):
    """Internal firmware error (INTERNAL) or a message the firmware does not know (UNKNOWN_ID, BAD_LENGTH,
    WRONG_DIRECTION): usually a host/firmware version skew."""


class DeviceFaultError(DeviceError):
    """The controller is (or went) into FAULT or ESTOP while the call waited; ``fault`` names the fault."""

    def __init__(self, message: str, *, fault: str, remedy: str, code: int = 0) -> None:
        super().__init__(message, code=code, name=fault, remedy=remedy)
        self.fault = fault


# Host-side codes (< 0) by the name of result.h; a code not listed maps to FiltercamError.
_HOST: dict[str, type[FiltercamError]] = {
    "FC_ERR_NULL_ARGUMENT": InputError,
    "FC_ERR_INVALID_ARGUMENT": InputError,
    "FC_ERR_CAPACITY": InputError,
    "FC_ERR_FORMAT": InputError,
    "FC_ERR_RANGE": InputError,
    "FC_ERR_NO_SOLUTION": NoSolutionError,
    "FC_ERR_UNSUPPORTED": UnsupportedError,
    "FC_ERR_NO_MEMORY": LibraryError,
    "FC_ERR_NUMERICAL": LibraryError,
    "FC_ERR_THREAD": LibraryError,
    "FC_ERR_NO_SPACE": NoSpaceError,
    "FC_ERR_IO": TransportError,
    "FC_ERR_DEVICE": DeviceError,
    "FC_ERR_NO_DEVICE": NoDeviceError,
    "FC_ERR_ACCESS": DevicePermissionError,
    "FC_ERR_BUSY": DeviceBusyError,
    "FC_ERR_TIMEOUT": DeviceTimeoutError,
    "FC_ERR_DISCONNECTED": DisconnectedError,
    "FC_ERR_CLOSED": DisconnectedError,
    "FC_ERR_PROTOCOL": ProtocolViolationError,
    "FC_ERR_VERSION": VersionMismatchError,
    "FC_ERR_INTERRUPTED": DeviceError,
    "FC_ERR_STATE": DeviceError,
    "FC_ERR_STALL": TransportError,
    "FC_ERR_AGAIN": DeviceError,
}

# Refusals of the controller (> 0) by the name of protocol/include/fcproto/errors.def.
_WIRE: dict[str, type[DeviceRejectedError]] = {
    "BAD_VALUE": BadValueError,
    "BAD_STATE": BadStateError,
    "QUEUE_FULL": QueueFullError,
    "AXIS_UNCONFIGURED": AxisUnconfiguredError,
    "OUT_OF_TRAVEL": OutOfTravelError,
    "UNKNOWN_KEY": UnknownKeyError,
    "CAUSE_PERSISTS": CausePersistsError,
    "FLASH": FlashError,
    "NOT_SUPPORTED": NotSupportedError,
    "BUSY": DeviceBusyRetryError,
    "INTERNAL": FirmwareError,
    "UNKNOWN_ID": FirmwareError,
    "BAD_LENGTH": FirmwareError,
    "WRONG_DIRECTION": FirmwareError,
}


def result_code(name: str) -> int:
    """The fc_result value of a host-side code's name ("FC_ERR_TIMEOUT"), from the C table."""
    from filtercam import _core

    for code, code_name, _message, _remedy in _core.result_codes():
        if code_name == name:
            return int(code)
    raise KeyError(name)


def error_class(code: int) -> type[FiltercamError]:
    """The exception class for an fc_result (a host-side code or a controller's protocol refusal)."""
    from filtercam import _core

    name = _core.result_info(code)[0]
    if code > 0:
        return _WIRE.get(name, DeviceRejectedError)
    return _HOST.get(name, FiltercamError)


def raise_result(code: int, info: dict[str, Any]) -> NoReturn:
    """Raise the exception for fc_result `code` (called by the bindings with the failure's details: ``message``,
    and for a refusal ``request``, ``state``, ``field`` and ``detail``)."""
    from filtercam import _core

    name, meaning, remedy = _core.result_info(code)
    cls = error_class(code)
    message = str(info.get("message") or meaning)
    if issubclass(cls, DeviceRejectedError):
        raise cls(message, code=code, name=name, remedy=remedy, request=str(info.get("request", "")),
                  state=str(info.get("state", "")), field=info.get("field"), detail=int(info.get("detail", 0)))
    raise cls(message, code=code, name=name, remedy=remedy)


def fault_error(fault_code: int, state: str) -> DeviceFaultError:
    """A DeviceFaultError for a latched fault code, with the protocol's meaning and remedy."""
    from filtercam import _core

    if fault_code == 0:  # an ESTOP command (this or another program) latches no fault
        return DeviceFaultError(f"controller in {state} (an emergency stop; no fault latched)", fault="NONE",
                                remedy="run `filtercam gantry clear` and `home` when safe", code=0)
    for code, name, meaning, remedy in _core.protocol_faults():
        if code == fault_code:
            return DeviceFaultError(f"controller in {state}: {name} — {meaning}", fault=name, remedy=remedy,
                                    code=fault_code)
    return DeviceFaultError(f"controller in {state}: fault {fault_code}", fault=str(fault_code), remedy="",
                            code=fault_code)
