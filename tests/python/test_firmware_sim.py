# SPDX-License-Identifier: MIT
"""The update tool against the simulator's controller (the real firmware core, through the simulator engineer's
umockdev bridge) paired with the emulated STM32 ROM (sim/umockdev/dfuse_rom.py --app sim): DETACH by the DFU
run-time interface and by the protocol, refusal of a file for another board, ambiguity between boards, and the
post-update version check."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from firmware_support import BOARD_SIM, cli, dfu_of, firmware_dfu, fixture_flat, needs_umockdev, run_world

pytestmark = [needs_umockdev, pytest.mark.integration]


def sim_args(*extra: str) -> tuple[str, ...]:
    """Harness options that start the installed filtercam-sim."""
    import filtercam

    d = Path(filtercam.__file__).absolute().parent / "_sim"
    if not (d / "filtercam-sim").exists():
        pytest.fail(f"{d}/filtercam-sim missing: the package was installed without the simulator")
    return ("--daemon", str(d / "filtercam-sim"), "--client-lib", str(d / "libfcsimclient.so"), *extra)


PYUSB_LIST = ["-c", "import json, usb.core, usb.util; print(json.dumps([[d.idVendor, d.idProduct, "
              "usb.util.get_string(d, d.iSerialNumber)] for d in usb.core.find(find_all=True)]))"]


@pytest.mark.parametrize("method", ["dfu", "protocol"])
def test_detach_of_the_simulated_controller(tmp_path: Path, method: str, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys

    # glibc fills freed memory: a use of libusb state freed while the controller leaves the bus (a context exited
    # by reopen, read again when the transfers are freed) then crashes the tool instead of passing by luck
    monkeypatch.setenv("MALLOC_PERTURB_", "165")
    w = run_world(tmp_path, [cli("firmware", "detach", "--json", "--method", method), [sys.executable, *PYUSB_LIST]],
                  app="sim", extra=sim_args())
    assert w.statuses == [0, 0], w.err
    lines = w.out.strip().splitlines()
    r = json.loads("\n".join(lines[:-1]))
    assert r["board"] == "filtercam simulator" and r["method"] == method and r["matched_by_serial"]
    # the simulated controller left the bus; its ROM bootloader is there, with the serial derived from its uid
    assert json.loads(lines[-1]) == [[0x0483, 0xDF11, r["bootloader_serial"]]]
    assert [e["via"] for e in w.ops("detach")] == ["sim"]


def test_a_file_for_another_board_is_refused_and_the_controller_keeps_running(tmp_path: Path) -> None:
    path, _ = firmware_dfu(tmp_path)  # built for the Black Pill
    w = run_world(tmp_path, [cli("firmware", "flash", str(path)), cli("firmware", "detach")],
                  app="sim", extra=sim_args())
    assert w.statuses == [2, 0], w.err
    assert "is a filtercam simulator (board id 65534): nothing was changed" in w.err
    assert len(w.ops("detach")) == 1  # only the second command detached it


def test_two_boards_need_a_choice(tmp_path: Path) -> None:
    sim_fw = tmp_path / "sim.dfu"
    sim_fw.write_bytes(dfu_of(fixture_flat(board=BOARD_SIM)))
    w = run_world(tmp_path, [cli("firmware", "detach"),
                             cli("firmware", "detach", "--device", "0053494D4643000000000001"),
                             cli("firmware", "detach", "--device", "0053494D4643000100000001"),
                             cli("firmware", "flash", str(sim_fw))],
                  app="sim", extra=sim_args("--daemon-arg=--controllers=2"))
    assert w.statuses == [4, 0, 0, 4], w.err
    assert "2 controllers connected" in w.err and "choose one with --device SERIAL" in w.err
    assert "2 STM32 bootloaders present" in w.err and "unplug the others and retry" in w.err
    assert not w.ops("erase")


def test_update_of_the_simulated_controller_checks_the_version_it_comes_back_with(tmp_path: Path) -> None:
    # The simulator cannot run what was flashed: it comes back with its own build, which the tool must notice.
    sim_fw = tmp_path / "sim.dfu"
    sim_fw.write_bytes(dfu_of(fixture_flat(board=BOARD_SIM, version=0x090807)))
    w = run_world(tmp_path, [cli("firmware", "flash", "--device", "0053494D4643000000000001", str(sim_fw))],
                  app="sim", extra=sim_args())
    assert w.rc == 3, w.err
    assert "the controller came back running filtercam simulator firmware" in w.err
    assert "not the filtercam simulator firmware 9.8.7 just written" in w.err
    assert [e["sector"] for e in w.ops("erase")] == [0, 3, 4]
    assert [e["valid"] for e in w.ops("app_boot")] == [True]  # the ROM jumped to a valid image: the sim reset
