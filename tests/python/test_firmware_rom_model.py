# SPDX-License-Identifier: MIT
"""The emulated STM32 ROM itself: it must catch what a wrong client does (so the flashing tests mean something),
and dfu-util — an independent DfuSe client — must get the same result from it as `filtercam firmware flash`."""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest
from firmware_support import (
    CONFIG_PATTERN,
    HOLE_OFF,
    HOLE_SIZE,
    board_flash,
    cli,
    firmware_dfu,
    needs_umockdev,
    run_world,
)

pytestmark = [needs_umockdev, pytest.mark.integration]
HERE = Path(__file__).resolve().parent


def test_the_rom_model_refuses_what_a_careless_client_does(tmp_path: Path) -> None:
    w = run_world(tmp_path, [[sys.executable, str(HERE / "rom_probe_child.py")]], flash=board_flash(None),
                  extra=("--time-scale", "1"))
    assert w.rc == 0, w.err
    r = json.loads(w.out.strip().splitlines()[-1])
    assert r["alt0"] == "@Internal Flash  /0x08000000/04*016Kg,01*064Kg,03*128Kg"
    assert r["erase_busy"] == [0, 250, 4]                          # dfuDNBUSY for the 16 KiB erase's 250 ms
    assert r["early_stalls"] and r["after_early"] == [0x0F, 0, 10]  # errSTALLEDPKT, dfuERROR
    assert r["first_write"] == [0, 0, 5]                           # OK, dfuDNLOAD-IDLE
    assert r["rewrite"] == [0x07, 0, 10]                           # errVERIFY: 0x0f & 0xf0 != 0xf0
    assert r["upload_in_dnload_stalls"]
    assert r["read_back"] == "00" * 64                             # what the flash holds after both writes
    assert r["commands"] == [0x00, 0x21, 0x41, 0x92]
    assert any("bwPollTimeout" in e["why"] for e in w.ops("rom_error"))


@pytest.mark.skipif(not shutil.which("dfu-util"), reason="dfu-util not installed")
def test_dfu_util_and_filtercam_write_the_same_flash(tmp_path: Path) -> None:
    path, flat = firmware_dfu(tmp_path)
    ours = run_world(tmp_path, [cli("firmware", "flash", "--no-verify", str(path))], flash=board_flash(None))
    theirs = run_world(tmp_path, [["dfu-util", "-a", "0", "-d", "0483:df11", "-s", ":leave", "-D", str(path)]],
                       flash=board_flash(None))
    assert ours.rc == 0 and theirs.rc == 0, ours.err + theirs.err
    assert theirs.flash == ours.flash
    assert theirs.flash[HOLE_OFF:HOLE_OFF + HOLE_SIZE] == CONFIG_PATTERN
    assert [e["sector"] for e in theirs.ops("erase")] == [e["sector"] for e in ours.ops("erase")] == [0, 3, 4]
