# SPDX-License-Identifier: MIT
"""`filtercam firmware flash` against the emulated STM32F411 board (sim/umockdev/dfuse_rom.py, --app model):
the real .dfu end to end, configuration sectors untouched, every injected fault detected with its meaning, and
every interrupted update finished by running the same command again."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from firmware_support import (
    BOARD_SIM,
    CONFIG_PATTERN,
    FLASH_BASE,
    HOLE_OFF,
    HOLE_SIZE,
    World,
    board_flash,
    cli,
    dfu_of,
    firmware_dfu,
    needs_umockdev,
    restamp,
    run_world,
)

from fcfiles import dfuse_file

pytestmark = [needs_umockdev, pytest.mark.integration]
OLD = 0x000009  # version 0.0.9 of the image already on the board


@pytest.fixture()
def fw(tmp_path: Path) -> tuple[Path, bytes]:
    """The firmware to flash: the real .dfu (or the fixture) and its flat image."""
    return firmware_dfu(tmp_path)


def old_board(flat: bytes) -> bytes:
    """A board running an older build of the same firmware, with a saved configuration."""
    return board_flash(restamp(flat, version=OLD))


def version_of(flat: bytes) -> str:
    v = int.from_bytes(flat[0x20C:0x210], "little")
    return f"{v >> 16}.{(v >> 8) & 0xFF}.{v & 0xFF}"


def assert_flashed(w: World, flat: bytes) -> None:
    """The flash holds the new image, the configuration and the unused sectors are as they were."""
    assert w.flash[:HOLE_OFF] == flat[:HOLE_OFF]
    assert w.flash[HOLE_OFF + HOLE_SIZE:len(flat)] == flat[HOLE_OFF + HOLE_SIZE:]
    assert w.flash[HOLE_OFF:HOLE_OFF + HOLE_SIZE] == CONFIG_PATTERN
    assert w.flash[0x20000:] == b"\xff" * (len(w.flash) - 0x20000)
    assert not [e for e in w.ops("rom_error") if "bwPollTimeout" in e["why"]], "a request ignored bwPollTimeout"


def test_full_update_from_the_running_application(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", str(path))], flash=old_board(flat))
    assert w.rc == 0, w.err
    assert f"now runs firmware {version_of(flat)} (was 0.0.9)" in w.out
    assert "verified by read-back and CRC" in w.out
    assert_flashed(w, flat)
    assert [e["via"] for e in w.ops("detach")] == ["dfu"]
    assert [e["sector"] for e in w.ops("erase")] == [0, 3, 4]  # never 1 and 2, never a mass erase
    assert not w.ops("mass_erase")
    assert w.ops("leave") == [dict(w.ops("leave")[0], jump=FLASH_BASE)]
    boots = w.ops("app_boot")
    assert [(b["valid"], b["version"]) for b in boots] == [(True, "0.0.9"), (True, version_of(flat))]
    written = sum(e["len"] for e in w.ops("write"))
    assert written == sum(len(d) for _, d in dfuse_file.parse(path.read_bytes()).targets[0].elements)
    assert sum(e["len"] for e in w.ops("upload")) == written  # every written byte read back once


def test_update_through_the_protocol_detach_and_json(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    import json

    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", "--method", "protocol", "--json", str(path))],
                  flash=old_board(flat))
    assert w.rc == 0, w.err
    r = json.loads(w.out)
    assert r["previous_version"] == "0.0.9" and r["running_version"] == version_of(flat) and r["verified"]
    assert r["started_in"] == "application" and r["bootloader_serial"] == "376E35553234"
    assert r["erased"] == ["0x08000000+16K", "0x0800c000+16K", "0x08010000+64K"]
    assert [e["via"] for e in w.ops("detach")] == ["protocol"]
    assert_flashed(w, flat)


def test_first_flash_of_a_board_in_its_bootloader_and_no_verify(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", "--no-verify", str(path))], flash=board_flash(None))
    assert w.rc == 0, w.err
    assert "waiting in its bootloader" in w.err and "NOT verified" in w.out
    assert not w.ops("upload")
    assert_flashed(w, flat)


def test_bad_file_and_wrong_board_touch_nothing(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    bad = tmp_path / "bad.dfu"
    data = bytearray(path.read_bytes())
    data[400] ^= 1
    bad.write_bytes(bytes(data))
    other = tmp_path / "sim.dfu"
    other.write_bytes(dfu_of(restamp(flat, board=BOARD_SIM)))
    w = run_world(tmp_path, [cli("firmware", "flash", str(bad)), cli("firmware", "flash", str(other))],
                  flash=old_board(flat))
    assert w.statuses == [2, 2], w.err
    assert "suffix CRC mismatch" in w.err
    assert "is built for filtercam simulator (board id 65534) but controller 003600253234510F37383530 is a WeAct " \
           "Black Pill STM32F411CE (board id 1): nothing was changed" in w.err
    assert not w.ops("detach") and not w.ops("erase") and w.flash == old_board(flat)


def test_verify_failure_is_detected_then_rerun_finishes(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", str(path))] * 2, flash=old_board(flat), faults=("corrupt@5",))
    assert w.statuses == [3, 0], w.err
    assert "verify failed: flash at 0x0800" in w.err and "stays in its DFU bootloader" in w.err
    assert len(w.ops("leave")) == 1  # the failed run did not start the broken image
    assert_flashed(w, flat)


@pytest.mark.parametrize("fault, meaning", [
    ("verify@3", "errVERIFY (programmed memory failed verification)"),
    ("stall@9", "errSTALLEDPKT (the device stalled an unexpected request)"),
])
def test_bootloader_errors_are_decoded_then_rerun_finishes(tmp_path: Path, fw: tuple[Path, bytes], fault: str,
                                                           meaning: str) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", str(path))] * 2, flash=old_board(flat), faults=(fault,))
    assert w.statuses == [3, 0], w.err
    assert f"the bootloader reports {meaning}, state dfuERROR" in w.err
    assert "stays in its DFU bootloader" in w.err
    assert "found a board waiting in its bootloader" in w.err  # the second run started from the ROM
    assert_flashed(w, flat)


def test_disconnect_mid_download_then_rerun_finishes(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", str(path)), ["sleep", "0.5"],
                             cli("firmware", "flash", str(path))],
                  flash=old_board(flat), faults=("disconnect@6:replug=200",))
    assert w.statuses == [3, 0, 0], w.err
    assert "the device disconnected during erase and write" in w.err and "run the command again" in w.err
    assert len(w.ops("rom_disconnected")) == 1
    assert_flashed(w, flat)


def test_ctrl_c_leaves_the_board_in_its_bootloader_and_rerun_finishes(tmp_path: Path,
                                                                      fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", str(path))] * 2, flash=old_board(flat),
                  faults=("interrupt@4",))
    assert w.statuses == [130, 0], w.err
    assert "interrupted during erase and write: the board stays in its DFU bootloader" in w.err
    assert "Traceback" not in w.err
    assert_flashed(w, flat)


def test_real_poll_timeouts_are_honoured(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    path, flat = fw
    w = run_world(tmp_path, [cli("firmware", "flash", "--no-verify", str(path))], flash=old_board(flat),
                  extra=("--time-scale", "1"))
    assert w.rc == 0, w.err
    erases = w.ops("erase")
    # the F411's sector erase takes 0.25 s (16 KiB) and 0.55 s (64 KiB): the next request waited that long
    gaps = [b["t"] - a["t"] for a, b in zip(erases, erases[1:], strict=False)]
    assert gaps[0] >= 0.25 and gaps[1] >= 0.25
    assert_flashed(w, flat)


def test_no_device_at_all(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    import subprocess

    path, _ = fw
    w = run_world(tmp_path, [["true"]], flash=board_flash(None))  # the harness itself works ...
    assert w.rc == 0
    p = subprocess.run(cli("firmware", "flash", str(path)), capture_output=True, text=True)  # ... but no USB here
    assert p.returncode == 4, p.stderr
    assert p.stderr.startswith("error: no filtercam controller and no STM32 bootloader (0483:df11) found")
    assert p.stderr.count("\n") == 1


def test_devices_lists_a_board_waiting_in_its_bootloader(tmp_path: Path, fw: tuple[Path, bytes]) -> None:
    w = run_world(tmp_path, [cli("devices"), cli("devices", "--json")], flash=board_flash(None))
    assert w.statuses == [0, 0], w.err
    assert "waiting in its ROM DFU bootloader" in w.out and "filtercam firmware flash" in w.out
    assert "no filtercam controller found" not in w.out
    listing = json.loads(w.out[w.out.index("{"):])
    assert listing["controllers"] == [] and len(listing["bootloaders"]) == 1
    assert listing["bootloaders"][0]["mcu"] == "STM32F411CE"
