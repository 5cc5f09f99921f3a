# SPDX-License-Identifier: MIT
"""filtercam.Gantry against the filtercam-sim daemon: head position, unplug/replug, reset, watchdog, lossy link."""
from __future__ import annotations

from pathlib import Path

import pytest
from gantry_support import configure, daemon

from filtercam import Gantry
from filtercam.errors import BadStateError, DeviceBusyRetryError, DeviceTimeoutError, DisconnectedError, NoDeviceError

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier


def _events_until(g: Gantry, kind: str, timeout: float = 10.0) -> list:
    out = []
    for ev in g.events(timeout=timeout):
        out.append(ev)
        if ev.kind == kind:
            return out
    raise AssertionError(f"no {kind} event; got {[e.kind + ':' + e.name for e in out]}")


def test_moves_match_the_simulated_head(tmp_path: Path) -> None:
    with daemon(tmp_path) as (sock, sim), Gantry.open(transport=f"socket:{sock}") as g:
        configure(g)
        g.home()
        assert [round(sim.axis(0, a).mm, 3) for a in range(3)] == [2.0, 2.0, 2.0]
        g.move({0: 150.0, 1: 75.5, 2: 20.0})
        assert sim.axis(0, 0).mm == pytest.approx(150.0, abs=1 / 80)
        assert sim.axis(0, 1).mm == pytest.approx(75.5, abs=1 / 80)
        n0 = sim.trigger_count(0)
        g.move({0: 100.0}, trigger=True, trigger_width_us=2000)
        fired = next(ev for ev in g.events(timeout=2.0) if ev.name == "TRIGGER_FIRED")
        pulse = sim.trigger_log(0, n0, 1)[0]
        assert pulse.device_start_us == fired.device_us
        assert pulse.start_mm[0] == pytest.approx(100.0, abs=1 / 80)


def test_unplug_replug_and_reset(tmp_path: Path) -> None:
    with daemon(tmp_path) as (sock, sim), Gantry.open(transport=f"socket:{sock}") as g:
        configure(g)
        g.config_save()
        g.home()
        g.move({0: 50.0})
        sim.inject(0, "unplug")
        _events_until(g, "disconnected")
        with pytest.raises(DisconnectedError):
            g.status()
        sim.inject(0, "replug")
        back = _events_until(g, "reconnected")[-1]
        assert back.fields["homed_mask"] == 7  # the device kept its state
        assert g.wait_connected(timeout=5.0)
        assert g.status().position_mm[0] == pytest.approx(50.0)
        sim.inject(0, "reset")
        for _ in range(100):  # fast clock: let the firmware boot and the device re-enumerate
            if sim.info(0)[0].attached:
                break
            sim.advance(0, 10000)
        back = _events_until(g, "reconnected")[-1]
        assert back.fields["homed_mask"] == 0 and back.name == "STATUS_RSP"
        with pytest.raises(BadStateError):
            g.move({0: 60.0})
        g.home()
        g.move({0: 60.0})


def test_watchdog_expires_when_heartbeats_stop(tmp_path: Path) -> None:
    with daemon(tmp_path) as (sock, sim), Gantry.open(transport=f"socket:{sock}", watchdog_ms=300) as g:
        assert g.status().watchdog_ms == 300
        g.set_heartbeat(0, 300)
        sim.advance(0, 1_000_000)
        names = [ev.name for ev in g.events(timeout=1.0)]
        assert "WATCHDOG_EXPIRED" in names and "FAULT" in names
        assert g.status().fault == "WATCHDOG"
        g.heartbeat(0)
        g.clear_fault()


def test_lossy_link_executes_each_trigger_once(tmp_path: Path) -> None:
    with daemon(tmp_path) as (sock, sim), Gantry.open(transport=f"socket:{sock}") as g:
        n0 = sim.trigger_count(0)
        sim.inject(0, "seed=3,drop=0.05,corrupt=0.01")
        ok = timeouts = 0
        for _ in range(300):
            for _attempt in range(20):
                try:
                    g.trigger(width_us=10)
                    ok += 1
                except DeviceBusyRetryError:  # the previous pulse is still high: refused, not executed
                    g.status()
                    continue
                except DeviceTimeoutError:  # 4 attempts lost (p ~ 1.7e-4): executed at most once
                    timeouts += 1
                break
            g.status()  # lets the pulse end before the next TRIGGER
        sim.inject(0, "drop=0,corrupt=0")
        for _ in range(5):
            g.status()
            sim.advance(0, 1000)
        assert ok >= 295
        assert ok <= sim.trigger_count(0) - n0 <= ok + timeouts
        assert g.stats()["retransmissions"] > 0


def test_no_daemon_is_no_device(tmp_path: Path) -> None:
    with pytest.raises(NoDeviceError) as ei:
        Gantry.open(transport=f"socket:{tmp_path}/none.sock")
    assert "filtercam sim" in str(ei.value)
