# SPDX-License-Identifier: MIT
"""Checking what a user gives the gantry (CLI options, Python arguments) before anything is sent.

The host API speaks millimetres, the wire integer micrometres (PROTOCOL.md conventions). Every value is checked
here against the protocol table's range for its field (protocol_table.py, generated from messages.def and
config.def): non-finite, wrong-type, out-of-range and overflowing values are refused with the name, the allowed
range and the unit, and nothing is silently rounded to a value with another meaning (a speed cap that would round
to 0 µm/s, which means "no cap", is refused rather than sent)."""
from __future__ import annotations

import math
from numbers import Real
from typing import Any

from filtercam.errors import InputError
from filtercam.protocol_table import FieldSpec, Message

MM_UNITS = {"um": "mm", "um/s": "mm/s", "um/s^2": "mm/s^2"}


def spec(msg: type[Message], field: str) -> FieldSpec:
    """The FieldSpec of `field` in message class `msg`."""
    return next(f for f in msg.FIELDS if f.name == field)


def number(value: Any, what: str) -> float:
    """`value` as a finite float; InputError naming `what` for anything else (bool, str, NaN, inf)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise InputError(f"{what} must be a finite number, got {value!r}")
    return v


def mm_to_um(value: Any, what: str, field: FieldSpec, *, zero_means: str | None = None,
             lo_um: int | None = None, hi_um: int | None = None) -> int:
    """`value` mm as integer µm within the field's range (narrowed by lo_um/hi_um). With `zero_means`, 0 is
    allowed and keeps that meaning, and a non-zero value that would round to 0 µm is refused."""
    unit = MM_UNITS.get(field.unit, field.unit)
    lo = field.min if lo_um is None else max(field.min, lo_um)
    hi = field.max if hi_um is None else min(field.max, hi_um)
    v = number(value, what)
    if zero_means is not None and v == 0.0:
        return 0
    um = round(v * 1000.0)
    if zero_means is not None and um == 0:
        raise InputError(f"{what} {v:g} {unit} is below the resolution of 0.001 {unit}; give 0 for {zero_means}")
    if not lo <= um <= hi:
        lo_text = "0 (" + zero_means + ") or 0.001" if zero_means is not None and lo <= 1 else f"{lo / 1000:g}"
        raise InputError(f"{what} must be {lo_text} … {hi / 1000:g} {unit}, got {v:g}")
    return int(um)


def integer(value: Any, what: str, field: FieldSpec, *, lo: int | None = None, hi: int | None = None) -> int:
    """`value` as an integer within the field's range (narrowed by lo/hi); floats with a fraction are refused."""
    low = field.min if lo is None else max(field.min, lo)
    high = field.max if hi is None else min(field.max, hi)
    if isinstance(value, bool) or not (isinstance(value, int) or (isinstance(value, float) and value.is_integer())):
        raise InputError(f"{what} must be a whole number of {field.unit} ({low} … {high}), got {value!r}")
    v = int(value)
    if not low <= v <= high:
        raise InputError(f"{what} must be {low} … {high} {field.unit if field.unit != '-' else ''}".rstrip()
                         + f", got {v}")
    return v


def config_value(key_name: str, value: Any, info: dict[str, Any]) -> int:
    """A CONFIG_WRITE value (an int, or text: decimal or 0x hex) for the key described by `info`
    (_core.config_key_info): an integer in the key's unit and range; refused with the key, unit and range."""
    where = f"{key_name} takes a whole number in {info['unit']} ({info['min']} … {info['max']})"
    if isinstance(value, str):
        try:
            v = int(value.strip(), 0)
        except ValueError:
            raise InputError(f"{where}, got {value!r}") from None
    elif isinstance(value, int) and not isinstance(value, bool):
        v = value
    else:
        raise InputError(f"{where}, got {value!r}")
    if not info["min"] <= v <= info["max"]:
        raise InputError(f"{where}, got {v}")
    return v
