# SPDX-License-Identifier: MIT
"""filtercam.Gantry over the in-process simulator: every command, events as iterator and callbacks, errors, Ctrl-C."""
from __future__ import annotations

import signal
import threading
import time

import numpy as np
import pytest
from gantry_support import configure

from filtercam import Gantry
from filtercam.errors import BadStateError, InputError, OutOfTravelError, UnknownKeyError

pytestmark = pytest.mark.integration  # a simulated session or device: the integration tier


@pytest.fixture()
def g() -> Gantry:
    with Gantry.open(transport="sim", heartbeat_ms=50) as gantry:
        configure(gantry)
        yield gantry


def test_identity_and_capabilities(g: Gantry) -> None:
    ident = g.identity()
    assert ident["proto_major"] == 1 and ident["axis_count"] == 3
    assert "SIMULATED" in g.capabilities() and "CAMERA_TRIGGER" in g.capabilities()
    assert len(g.serial) == 24 and g.connected
    assert g.identify()["proto_major"] == 1


def test_home_move_trigger_and_events(g: Gantry) -> None:
    seen: list[str] = []
    g.on_event(lambda ev: seen.append(ev.name))
    st = g.home()
    assert st.state == "IDLE" and st.homed[:3] == (True, True, True)
    np.testing.assert_allclose(st.position_mm[:3], [2.0, 2.0, 2.0])
    done = g.move({0: 120.0, 1: 40.0})
    assert done["result"] == 0 and done["position_um"][:2] == [120000, 40000]
    np.testing.assert_allclose(g.status().position_mm[:2], [120.0, 40.0])
    g.trigger(width_us=1000, count=3, interval_us=20000)
    fired = [ev for ev in g.events(timeout=0.5) if ev.name == "TRIGGER_FIRED"]
    assert [ev.fields["index"] for ev in fired] == [0, 1, 2]
    assert [b.device_us - a.device_us for a, b in zip(fired, fired[1:])] == [20000, 20000]
    names = set(seen)
    assert {"HOMED", "MOVE_DONE", "STATE_CHANGED", "TRIGGER_FIRED"} <= names
    g.on_event(None)
    q = g.move([60.0, 60.0, 5.0], wait=False, trigger=True, trigger_width_us=500)
    assert q["queue_depth"] == 0
    assert g.wait_state({"IDLE"}, timeout=5.0)


def test_refusals_raise_specific_errors(g: Gantry) -> None:
    with pytest.raises(BadStateError) as ei:
        g.move({0: 50.0})  # not homed
    assert ei.value.request == "MOVE" and ei.value.state == "UNHOMED" and "HOME" in ei.value.remedy
    g.home()
    with pytest.raises(OutOfTravelError):
        g.move({0: 299.5})
    with pytest.raises(InputError, match=r"target x must be -2000 … 2000 mm, got 2500"):
        g.move({0: 2500.0})  # outside the message's range: refused before sending
    with pytest.raises(InputError):
        g.move({7: 1.0})
    g.estop()
    assert g.status().state == "ESTOP"
    with pytest.raises(BadStateError):
        g.move({0: 50.0})
    g.clear_fault()
    assert g.status().state == "UNHOMED"
    g.stop()


def test_config_aux_clock(g: Gantry) -> None:
    assert g.config_write("QUEUE_LOW_MARK", 3) == 3
    assert g.config_read("QUEUE_LOW_MARK") == 3
    assert g.config_read("axis0.steps_per_mm_milli") == 80000
    with pytest.raises(UnknownKeyError):
        g.config_read(0x0999)
    with pytest.raises(InputError):
        g.config_read("NO_SUCH_KEY")
    assert g.set_aux(0b11, 0b10)["outputs"] & 0b11 == 0b10
    assert g.get_aux()["outputs"] & 0b11 == 0b10
    g.heartbeat(0)
    t0 = g.clock_query()
    assert g.clock_query() >= t0
    assert g.clock()["valid"] and g.stats()["requests"] > 0


def test_ctrl_c_interrupts_a_wait(g: Gantry) -> None:
    main = threading.get_ident()
    timer = threading.Timer(0.3, lambda: signal.pthread_kill(main, signal.SIGINT))
    timer.start()
    t0 = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        for _ in g.events(timeout=None):  # nothing happens: only Ctrl-C ends this
            pass
    assert time.monotonic() - t0 < 2.0
    timer.join()


def test_bad_transport_and_closed_handle() -> None:
    with pytest.raises(InputError):
        Gantry.open(transport="serial:/dev/ttyUSB0")
    gantry = Gantry.open(transport="sim")
    gantry.close()
    gantry.close()
    with pytest.raises(ValueError):
        gantry.status()
