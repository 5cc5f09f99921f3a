# SPDX-License-Identifier: MIT
"""The one error model: every host code of the C table maps by name to one class of filtercam.errors."""
from __future__ import annotations

import pytest

from filtercam import _core, errors
from filtercam.errors import FiltercamError, InputError, UnsupportedError, raise_result, result_code


def test_every_host_code_has_a_class_and_every_mapped_name_exists() -> None:
    table = {name for _code, name, _message, _remedy in _core.result_codes()}
    assert set(errors._HOST) == table - {"FC_OK"}
    wire = {name for _code, name, _meaning, _remedy, on_wire in _core.protocol_errors() if on_wire}
    assert set(errors._WIRE) <= wire


def test_codes_are_negative_and_named_by_the_table() -> None:
    for code, name, message, _remedy in _core.result_codes():
        assert (code == 0) == (name == "FC_OK") and code <= 0 and message
        assert result_code(name) == code and _core.result_info(code)[0] == name


def test_one_unsupported_class_for_options_and_devices() -> None:
    with pytest.raises(UnsupportedError) as ei:
        raise_result(result_code("FC_ERR_UNSUPPORTED"), {"message": "forward: camera model"})
    assert isinstance(ei.value, InputError) and ei.value.name == "FC_ERR_UNSUPPORTED"
    assert str(ei.value).startswith("forward: camera model. ") and ei.value.remedy in str(ei.value)


def test_unknown_code_is_still_a_filtercam_error() -> None:
    with pytest.raises(FiltercamError) as ei:
        raise_result(min(c for c, *_ in _core.result_codes()) - 1, {})
    assert ei.value.name == "UNKNOWN"
