# SPDX-License-Identifier: MIT
"""Reading and checking .dfu files: the real firmware (or the fixture), every kind of damage, dfu-util's view of
the file, `filtercam firmware info`, and that the firmware build's tools use the same implementation."""
from __future__ import annotations

import json
import shutil
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest
from click.testing import CliRunner
from firmware_support import (
    BOARD_F411,
    FLASH_BASE,
    HOLE_OFF,
    HOLE_SIZE,
    REPO,
    cli,
    dfu_of,
    firmware_dfu,
    fixture_flat,
    header_crc,
    restamp,
)

from fcfiles import dfuse_file, image_header
from filtercam.cli.firmware import firmware
from filtercam.firmware import load_firmware, parse_firmware
from filtercam.firmware.errors import BoardMismatchError, DfuseError, FirmwareFileError, ImageError


def refix_suffix(data: bytes) -> bytes:
    """`data` with its DfuSe suffix CRC made valid again (DFU 1.1 §B.1, computed here independently)."""
    return data[:-4] + struct.pack("<I", zlib.crc32(data[:-4]) ^ 0xFFFFFFFF)


def test_real_or_fixture_firmware_checks_out(tmp_path: Path) -> None:
    path, flat = firmware_dfu(tmp_path)
    fw = load_firmware(str(path))
    assert fw.header.board_id == BOARD_F411 and fw.board.mcu == "STM32F411CE"
    assert fw.header.crc32 == header_crc(flat)
    assert fw.hole == (FLASH_BASE + HOLE_OFF, FLASH_BASE + HOLE_OFF + HOLE_SIZE)
    # nothing of the file lands in the configuration sectors
    for addr, data in fw.elements:
        assert addr + len(data) <= fw.hole[0] or addr >= fw.hole[1]
    assert sum(len(d) for _, d in fw.elements) <= fw.header.image_size - HOLE_SIZE
    assert len(flat) == fw.header.image_size


def test_bad_suffix_crc_is_refused(tmp_path: Path) -> None:
    data = bytearray(dfu_of(fixture_flat()))
    data[300] ^= 0x01  # inside the first element
    with pytest.raises(DfuseError, match="suffix CRC mismatch"):
        parse_firmware(bytes(data))


def test_bad_image_crc_is_refused_even_with_a_valid_suffix(tmp_path: Path) -> None:
    flat = bytearray(fixture_flat())
    flat[0x1000] ^= 0x80
    data = dfu_of(bytes(flat))  # a well-formed DfuSe file around a damaged image
    dfuse_file.parse(data)
    with pytest.raises(ImageError, match="image CRC mismatch"):
        parse_firmware(data)


def test_unknown_board_and_board_names() -> None:
    with pytest.raises(FirmwareFileError, match="board id 7"):
        parse_firmware(dfu_of(restamp(fixture_flat(), board=7)))
    assert parse_firmware(dfu_of(restamp(fixture_flat(), board=0xFFFE))).board.name == "filtercam simulator"
    assert issubclass(BoardMismatchError, FirmwareFileError)


@pytest.mark.parametrize("cut", [1, 16, 17, 300, 5000])
def test_truncated_files_are_refused(cut: int) -> None:
    data = dfu_of(fixture_flat())
    with pytest.raises(DfuseError):
        parse_firmware(data[:-cut])
    # the same truncation with a recomputed suffix is caught by the structure checks
    short = data[:-16 - cut] + data[-16:]
    with pytest.raises((DfuseError, FirmwareFileError)):
        parse_firmware(refix_suffix(short))


def test_element_in_the_configuration_sectors_is_refused() -> None:
    flat = fixture_flat()
    els = [(FLASH_BASE, flat[:HOLE_OFF + 0x100]), (FLASH_BASE + HOLE_OFF + HOLE_SIZE, flat[HOLE_OFF + HOLE_SIZE:])]
    data = dfuse_file.build(dfuse_file.DfuseFile([dfuse_file.Target(0, "Internal Flash", els)]))
    with pytest.raises(FirmwareFileError, match="overlaps the configuration sectors"):
        parse_firmware(data)


def test_second_target_and_other_alt_are_refused() -> None:
    flat = fixture_flat()
    good = dfuse_file.parse(dfu_of(flat))
    two = dfuse_file.DfuseFile(good.targets + [dfuse_file.Target(1, "Option Bytes", [(0x1FFFC000, b"\xaa\x55")])])
    with pytest.raises(FirmwareFileError, match="exactly one target"):
        parse_firmware(dfuse_file.build(two))


def test_bin_and_missing_files_are_refused_with_the_reason(tmp_path: Path) -> None:
    (tmp_path / "fw.bin").write_bytes(fixture_flat())
    with pytest.raises(FirmwareFileError, match="flash the .dfu"):
        load_firmware(str(tmp_path / "fw.bin"))
    with pytest.raises(FirmwareFileError, match=r"does not exist\. Build the firmware with `cmake --preset firmware"):
        load_firmware(str(tmp_path / "nope.dfu"))


@pytest.mark.skipif(not shutil.which("dfu-suffix"), reason="dfu-suffix (Debian's dfu-util) not installed")
def test_dfu_util_reads_the_suffix(tmp_path: Path) -> None:
    path, _ = firmware_dfu(tmp_path)
    data = path.read_bytes()
    out = subprocess.run(["dfu-suffix", "-c", str(path)], capture_output=True, text=True, check=True).stdout
    assert "contains a DFU suffix" in out
    assert f"CRC:\t\t0x{struct.unpack_from('<I', data, len(data) - 4)[0]:08X}" in out
    assert "Vendor ID:\t0x0483" in out and "Product ID:\t0xDF11" in out and "BCD DFU:\t0x011A" in out


def test_info_cli_human_and_json(tmp_path: Path) -> None:
    path, _ = firmware_dfu(tmp_path)
    fw = load_firmware(str(path))
    res = CliRunner().invoke(firmware, ["info", str(path)])
    assert res.exit_code == 0, res.output
    assert f"filtercam firmware {fw.version} for WeAct Black Pill STM32F411CE (board id 1" in res.output
    assert f"CRC-32 0x{fw.header.crc32:08x} (ok)" in res.output
    assert "configuration sectors 0x08004000..0x0800bfff untouched" in res.output
    res = CliRunner().invoke(firmware, ["info", "--json", str(path)])
    info = json.loads(res.output)
    assert info["version"] == fw.version and info["board_id"] == 1
    assert info["config_sectors"] == ["0x08004000", "0x0800c000"]
    assert [e["address"] for e in info["elements"]] == ["0x08000000", "0x0800c000"]


@pytest.mark.integration  # a whole command or a long sweep
def test_info_errors_are_one_line_with_exit_code(tmp_path: Path) -> None:
    bad = tmp_path / "bad.dfu"
    data = bytearray(dfu_of(fixture_flat()))
    data[-1] ^= 0xFF
    bad.write_bytes(bytes(data))
    if not Path(cli()[0]).exists():
        pytest.skip(f"{cli()[0]} not installed")
    p = subprocess.run(cli("firmware", "info", str(bad)), capture_output=True, text=True)
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "Traceback" not in p.stderr
    assert p.stderr.startswith("error: bad.dfu: suffix CRC mismatch")


def test_tools_use_the_package_implementation() -> None:
    sys.path.insert(0, str(REPO / "firmware" / "tools"))
    try:
        import fcdfuse
        import fcimage
    finally:
        sys.path.pop(0)
    assert fcdfuse.parse is dfuse_file.parse and fcdfuse.build is dfuse_file.build
    assert fcimage.verify is image_header.verify and fcimage.Header is image_header.Header
    assert fcdfuse.DfuseError is DfuseError and fcimage.ImageError is ImageError


def test_an_image_without_header_is_not_flashable(tmp_path: Path) -> None:
    flat = bytearray(fixture_flat())
    flat[0x200:0x200 + image_header.HDR_SIZE] = b"\xff" * image_header.HDR_SIZE  # what a test image links
    path = tmp_path / "test-image.dfu"
    path.write_bytes(dfu_of(bytes(flat)))
    with pytest.raises(FirmwareFileError, match="not a flashable filtercam firmware image"):
        load_firmware(str(path))


def test_the_built_test_image_carries_no_header() -> None:
    """The QEMU smoke image of the firmware build: same startup and linker script, but no image header, no .dfu."""
    stem = REPO / "build" / "firmware" / "firmware" / "ports" / "stm32f411" / "fc-qemu-smoke"
    if not stem.with_suffix(".bin").exists():
        pytest.skip("firmware not built (cmake --preset firmware && cmake --build --preset firmware)")
    assert not stem.with_suffix(".dfu").exists()
    with pytest.raises(ImageError, match="no image header"):
        image_header.parse_header(stem.with_suffix(".bin").read_bytes())
    with pytest.raises(FirmwareFileError, match="not a DfuSe file"):
        load_firmware(str(stem.with_suffix(".bin")))
