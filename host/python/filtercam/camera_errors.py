# SPDX-License-Identifier: MIT
"""Exceptions of the camera layer, one class per kind of failure, chosen by the C result's name (never its number).

Every message names the camera (its URI) and says what to do; the C library writes it.
"""
from __future__ import annotations

from typing import NoReturn

from filtercam.errors import FiltercamError, InputError


class CameraError(FiltercamError):
    """A failure talking to a camera."""

    exit_code = 3


class CameraInputError(InputError, CameraError):
    """A bad URI, option, exposure or gain (out of the camera's range); nothing was changed."""

    exit_code = 2


class NoCameraError(CameraError):
    """No camera with that URI (not connected, wrong path or index)."""

    exit_code = 4


class CameraPermissionError(CameraError):
    """The camera exists but may not be opened (video group, sysfs trigger parameter)."""

    exit_code = 5


class CameraBusyError(CameraError):
    """Another program uses the camera."""


class CameraDisconnectedError(CameraError):
    """The camera went away mid-stream (unplugged, driver removed)."""


class CameraTimeoutError(CameraError):
    """No frame arrived in time."""


class CameraInterruptedError(CameraError):
    """A wait was cancelled."""


class CameraStateError(CameraError):
    """The call does not fit the camera's state (not configured, not streaming, every buffer held)."""


class CameraUnsupportedError(CameraInputError):
    """The camera does not offer that format, size or trigger mode."""


_BY_NAME: dict[str, type[CameraError]] = {
    "invalid_argument": CameraInputError,
    "no_device": NoCameraError,
    "access": CameraPermissionError,
    "busy": CameraBusyError,
    "disconnected": CameraDisconnectedError,
    "timeout": CameraTimeoutError,
    "interrupted": CameraInterruptedError,
    "state": CameraStateError,
    "unsupported": CameraUnsupportedError,
}


def raise_camera_error(name: str, message: str) -> NoReturn:
    """Raise the class for the C result `name` (called by the extension)."""
    raise _BY_NAME.get(name, CameraError)(message)
