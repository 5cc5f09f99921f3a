# SPDX-License-Identifier: MIT
"""The root of filtercam's one exception hierarchy, and the errors of the firmware file formats.

The root lives here, in the lowest Python layer, so that the firmware build's tools and the host package raise
the same classes: filtercam.errors re-exports FiltercamError and InputError and derives everything else from them;
filtercam.firmware.errors re-exports the file-format errors.
"""
from __future__ import annotations


class FiltercamError(Exception):
    """A failure the user can act on; the CLI prints its message and exits with `exit_code`."""

    exit_code: int = 1

    def __init__(self, message: str = "", *, code: int = 0, name: str = "", remedy: str = "") -> None:
        super().__init__(message if not remedy else f"{message}. {remedy}")
        self.code = code
        self.name = name
        self.remedy = remedy
        self.detail_message = message


class InputError(FiltercamError):
    """Malformed or out-of-range input (a file, a parameter); nothing was written."""

    exit_code = 2


class FirmwareFileError(InputError, ValueError):
    """A .dfu file or image that is malformed, has a bad CRC or does not fit the board; nothing was touched."""


class DfuseError(FirmwareFileError):
    """A malformed DfuSe file: bad signature, length, CRC or element layout."""


class ImageError(FirmwareFileError):
    """A malformed firmware image: missing or inconsistent header, or a CRC mismatch."""
