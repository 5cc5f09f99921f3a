# SPDX-License-Identifier: MIT
"""The scan journal (host/include/filtercam/journal.h) with JSON records."""
from __future__ import annotations

import json
import os
from typing import Any

from filtercam.errors import FiltercamError, InputError


class JournalError(FiltercamError):
    """The journal cannot be opened or appended (message: file and reason)."""


class JournalBusyError(JournalError, InputError):
    """Another scan holds the journal of this data set."""


class Journal:
    """Append-only JSON records, each durable when append() returns; records() replays them."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        from filtercam import _core

        try:
            self._j = _core.Journal(os.fspath(path))
        except RuntimeError as e:
            raise _error(e) from None
        self.torn_bytes = int(self._j.torn_bytes)

    def records(self) -> list[dict[str, Any]]:
        out = []
        for i in range(len(self._j)):
            rec = json.loads(self._j.record(i).decode("utf-8"))
            if not isinstance(rec, dict) or "event" not in rec:
                raise JournalError(f"journal record {i} is not an event: {rec!r}")
            out.append(rec)
        return out

    def append(self, event: str, **fields: Any) -> None:
        payload = json.dumps({"event": event, **fields}, sort_keys=True, separators=(",", ":")).encode("utf-8")
        try:
            self._j.append(payload)
        except RuntimeError as e:
            raise _error(e) from None

    def close(self) -> None:
        self._j.close()

    def __enter__(self) -> "Journal":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _error(e: RuntimeError) -> FiltercamError:
    from filtercam import _core
    from filtercam.exr import DiskFullError

    code, _, message = str(e).partition("\t")
    if code == str(_core.journal_busy_code):
        return JournalBusyError(message)
    if code == str(_core.exr_result_codes["FC_ERR_NO_SPACE"]):
        return DiskFullError(message)
    return JournalError(message or str(e))
