# SPDX-License-Identifier: MIT
"""Progress of a long phase. A `Progress` is called with the phase's label and its total (None when unknown) and
returns a context manager that yields `advance(n)`; the library reports through it and the CLI shows it (tqdm)."""
from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterator
from typing import Any, ContextManager

Advance = Callable[[int], None]
Progress = Callable[[str, "int | None"], ContextManager[Advance]]


@contextlib.contextmanager
def no_progress(_label: str, _total: int | None) -> Iterator[Advance]:
    """A progress sink that shows nothing."""
    yield lambda _n: None


def tqdm_progress(enabled: bool, *, delay_s: float = 0.0, **bar: Any) -> Progress:
    """Progress as tqdm bars on stderr, one per phase; a phase shorter than `delay_s` shows none."""
    @contextlib.contextmanager
    def progress(label: str, total: int | None) -> Iterator[Advance]:
        from tqdm import tqdm

        with tqdm(total=total, desc=label, delay=delay_s, disable=not enabled, file=sys.stderr, leave=False,
                  **bar) as b:
            yield b.update
    return progress
