# SPDX-License-Identifier: MIT
"""filtercam.optics.distributed.reconstruct_dask on a local cluster of worker processes: the same bytes as the
single-process call, and a worker killed in the middle of a slab is replaced by the scheduler without changing
the output."""
from __future__ import annotations

import contextlib
import os
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("filtercam._core")
pytest.importorskip("dask.distributed")

from dask.distributed import Client, LocalCluster  # noqa: E402
from dask_support import KillOnce  # noqa: E402
from scan_support import cli, plan_text  # noqa: E402

from filtercam import exr  # noqa: E402
from filtercam.optics.distributed import Job, reconstruct_dask, reconstruct_rows, slabs  # noqa: E402
from filtercam.optics.reconstruct import OutputGrid, ScanGeometry, reconstruct  # noqa: E402
from filtercam.optics.store import RawHeadRows, RawLightFieldRows  # noqa: E402

GEOM = ScanGeometry(h=0.3, d=2.0, pitch_x=0.05, pitch_y=0.04, x0=-1.0, y0=0.5)
SHAPE = (12, 3, 20, 24)


def _store(tmp_path: Path) -> RawHeadRows:
    rng = np.random.default_rng(7)
    rng.uniform(0.5, 1.5, size=SHAPE).astype(np.float32).tofile(tmp_path / "e.f32")
    rng.uniform(1e-4, 4e-4, size=SHAPE).astype(np.float32).tofile(tmp_path / "v.f32")
    return RawHeadRows(str(tmp_path / "e.f32"), SHAPE[0], SHAPE[1], SHAPE[2], SHAPE[3], str(tmp_path / "v.f32"))


def _sink(tmp_path: Path, name: str, job: Job) -> RawLightFieldRows:
    return RawLightFieldRows.create(str(tmp_path / f"{name}.f32"), job.output.nx, job.output.ny, SHAPE[2], SHAPE[3],
                                    str(tmp_path / f"{name}_var.f32"))


def test_slabs_cover_rows() -> None:
    for n, k in ((23, 8), (5, 8), (1, 3), (64, 4)):
        parts = slabs(n, k)
        assert parts[0][0] == 0 and parts[-1][1] == n
        assert all(a[1] == b[0] and a[0] < a[1] for a, b in zip(parts, parts[1:]))


DEADLINE_S = 240  # a cluster that does not start or a slab that never finishes fails the test, it cannot hang it


@contextlib.contextmanager
def deadline(what: str, seconds: int = DEADLINE_S) -> Iterator[None]:
    """Raise TimeoutError in the main thread (SIGALRM interrupts dask's blocking waits) after `seconds`."""
    def expire(signum: int, frame: object) -> None:
        raise TimeoutError(f"{what} did not finish within {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    with deadline("starting a local cluster of 2 worker processes"):
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)  # type: ignore[no-untyped-call]
        c = Client(cluster)  # type: ignore[no-untyped-call]
        c.wait_for_workers(2, timeout=DEADLINE_S // 2)
    with cluster, c:
        yield c


@pytest.fixture(autouse=True)
def test_deadline(request: pytest.FixtureRequest) -> Iterator[None]:
    with deadline(request.node.name):
        yield


def test_dask_matches_single_process(tmp_path: Path, client: Client) -> None:
    src = _store(tmp_path)
    job = Job.of(src, GEOM, basis="bspline3", output=OutputGrid.heads(GEOM, SHAPE[0], SHAPE[1], refine=2), threads=1)
    single = _sink(tmp_path, "single", job)
    reconstruct_rows(src, single, job, 0, job.output.nx)
    dist = _sink(tmp_path, "dist", job)
    assert reconstruct_dask(src, dist, job, client=client, slab_count=7) == job.output.nx
    assert (tmp_path / "dist.f32").read_bytes() == (tmp_path / "single.f32").read_bytes()
    assert (tmp_path / "dist_var.f32").read_bytes() == (tmp_path / "single_var.f32").read_bytes()
    e = np.fromfile(tmp_path / "e.f32", np.float32).reshape(SHAPE)
    v = np.fromfile(tmp_path / "v.f32", np.float32).reshape(SHAPE)
    whole = reconstruct(e, GEOM, basis="bspline3", variance=v, output=job.output)
    assert (tmp_path / "dist.f32").read_bytes() == whole.values.tobytes()


def test_dask_tiles_match_single_process(tmp_path: Path, client: Client) -> None:
    """Tiles of output rows × columns over the cluster: the same bytes as the whole-array call."""
    src = _store(tmp_path)
    job = Job.of(src, GEOM, basis="bell", mode="approx", threads=1)
    dist = _sink(tmp_path, "dist", job)
    o = job.output
    assert reconstruct_dask(src, dist, job, client=client, tile=(3, 2)) == o.nx * len(range(0, o.ny, 2))
    e = np.fromfile(tmp_path / "e.f32", np.float32).reshape(SHAPE)
    v = np.fromfile(tmp_path / "v.f32", np.float32).reshape(SHAPE)
    whole = reconstruct(e, GEOM, basis="bell", mode="approx", variance=v, output=o)
    assert whole.variance is not None
    assert (tmp_path / "dist.f32").read_bytes() == whole.values.tobytes()
    assert (tmp_path / "dist_var.f32").read_bytes() == whole.variance.tobytes()


def test_worker_killed_mid_slab(tmp_path: Path, client: Client) -> None:
    base = _store(tmp_path)
    marker = tmp_path / "killed"
    src = KillOnce(base.path, SHAPE[0], SHAPE[1], SHAPE[2], SHAPE[3], base.variance_path, kill_at=6,
                   marker=str(marker))
    job = Job.of(src, GEOM, basis="hat", mode="approx", threads=1)
    single = _sink(tmp_path, "single", job)
    reconstruct_rows(base, single, job, 0, job.output.nx)
    dist = _sink(tmp_path, "dist", job)
    before = set(client.scheduler_info()["workers"])
    assert reconstruct_dask(src, dist, job, client=client, slab_count=4) == job.output.nx
    assert marker.exists(), "the worker was not killed"
    killed = int(marker.read_text())
    assert killed != os.getpid()
    client.wait_for_workers(2, timeout=DEADLINE_S // 2)  # the nanny restarts the killed worker
    assert set(client.scheduler_info()["workers"]) != before  # the nanny replaced the dead worker
    assert (tmp_path / "dist.f32").read_bytes() == (tmp_path / "single.f32").read_bytes()
    assert (tmp_path / "dist_var.f32").read_bytes() == (tmp_path / "single_var.f32").read_bytes()


def test_cli_workers_matches_single_process(tmp_path: Path) -> None:
    data, plan = tmp_path / "scan", tmp_path / "plan.toml"
    plan.write_text(plan_text(width=10, height=8, grid=4))
    assert (run := cli("scan", plan, "--out", data)).returncode == 0, run.stderr
    single, dist = tmp_path / "single.exr", tmp_path / "dist.exr"
    assert (run := cli("reconstruct", data, "--out", single)).returncode == 0, run.stderr
    assert (run := cli("reconstruct", data, "--out", dist, "--workers", "2")).returncode == 0, run.stderr
    channels: list[tuple[str, exr.ChannelType]] = [("L", "float"), ("var", "float")]
    for a, b in zip(exr.read(single, channels), exr.read(dist, channels)):
        assert a.tobytes() == b.tobytes()
    assert not any(p.name.startswith(".reconstruct-") for p in data.iterdir())  # the raw stores are gone
    run = cli("reconstruct", data, "--out", dist, "--workers", "2", "--scheduler", "tcp://127.0.0.1:1")
    assert run.returncode != 0 and "not both" in run.stderr and "Traceback" not in run.stderr
    run = cli("reconstruct", data, "--out", dist, "--scheduler", "tcp://127.0.0.1:1")
    assert run.returncode != 0 and "cannot reach the dask scheduler" in run.stderr and "Traceback" not in run.stderr
