# SPDX-License-Identifier: MIT
"""`filtercam sim`: start the simulator daemon filtercam-sim (the simulated gantry on a Unix socket)."""
from __future__ import annotations

import os
from pathlib import Path

import click

from filtercam.errors import FiltercamError


def default_socket() -> str:
    """The socket `filtercam sim` listens on by default (the daemon's own rule: $FILTERCAM_SIM_SOCKET,
    $XDG_RUNTIME_DIR/filtercam-sim.sock, else /tmp/filtercam-sim-UID.sock)."""
    env = os.environ.get("FILTERCAM_SIM_SOCKET")
    if env:
        return env
    run = os.environ.get("XDG_RUNTIME_DIR")
    return str(Path(run) / "filtercam-sim.sock") if run else f"/tmp/filtercam-sim-{os.getuid()}.sock"


def find_daemon() -> str:
    """The filtercam-sim executable: $FILTERCAM_SIM, next to the package (wheel), a build tree, or PATH."""
    env = os.environ.get("FILTERCAM_SIM")
    if env:
        return env
    pkg = Path(__file__).resolve().parent.parent
    candidates = [pkg / "_sim" / "filtercam-sim"]
    root = pkg.parent.parent.parent  # host/python/filtercam -> the source tree when run from a checkout
    candidates += sorted(root.glob("build/*/sim/filtercam-sim")) + sorted(root.glob("build/*/sim/*/filtercam-sim"))
    for c in candidates:
        if c.is_file() and os.access(c, os.X_OK):
            return str(c)
    import shutil  # here: with bz2 and lzma it costs every gantry command's start a quarter second under emulation

    found = shutil.which("filtercam-sim")
    if found:
        return found
    raise FiltercamError("filtercam-sim not found: reinstall filtercam (the wheel ships it) or build it with "
                         "`cmake --build build/default --target filtercam-sim`, or set FILTERCAM_SIM")


@click.command("sim", context_settings={"ignore_unknown_options": True, "allow_extra_args": True})
@click.option("--socket", "socket_path", default=None, help="Socket path (default: %s)." % default_socket())
@click.argument("daemon_args", nargs=-1, type=click.UNPROCESSED)
def sim(socket_path: str | None, daemon_args: tuple[str, ...]) -> None:
    """Start the simulated gantry controller; other options go to filtercam-sim (see `filtercam sim --help-daemon`).

    Then, in another terminal: filtercam gantry --transport socket:PATH status
    """
    exe = find_daemon()
    path = socket_path or default_socket()
    if "--help-daemon" in daemon_args:
        os.execv(exe, [exe, "--help"])
    click.echo(f"filtercam sim: serving on {path} (Ctrl-C stops it); use --transport socket:{path}", err=True)
    os.execv(exe, [exe, "--socket", path, *daemon_args])
