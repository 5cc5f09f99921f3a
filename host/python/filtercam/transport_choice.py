# SPDX-License-Identifier: MIT
"""Which controller the CLI talks to, chosen once: the --transport option, else $FILTERCAM_TRANSPORT, else the
config file, else autodetected when only one candidate exists (docs/gantry.md §3).

Config file: $FILTERCAM_CONFIG, else $XDG_CONFIG_HOME/filtercam/config.toml (~/.config/filtercam/config.toml):

    [gantry]
    transport = "socket"                   # usb | socket (the default simulator socket) | socket:PATH | uart:PATH | sim
    device = "003600253133470F36383730"    # optional: the controller's serial number
"""
from __future__ import annotations

import os
import socket
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from filtercam.errors import InputError, NoDeviceError

SPECS = "usb, socket, socket:PATH, uart:PATH or sim"


@dataclass(frozen=True)
class Choice:
    """A transport spec for Gantry.open, the serial (None: the only one) and where the choice came from."""

    transport: str
    serial: str | None
    source: str


def config_path() -> Path:
    """Where the CLI's config file is read from."""
    env = os.environ.get("FILTERCAM_CONFIG")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CONFIG_HOME") or str(Path.home() / ".config")
    return Path(base) / "filtercam" / "config.toml"


def read_config(path: Path) -> dict[str, Any]:
    """The [gantry] table of the config file ({} if there is none); InputError if the file is unusable."""
    try:
        with open(path, "rb") as f:
            doc = tomllib.load(f)
    except FileNotFoundError:
        return {}
    except OSError as e:
        raise InputError(f"cannot read the config file {path}: {e.strerror}") from e
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise InputError(f"the config file {path} is not valid UTF-8 TOML: {e}") from e
    table = doc.get("gantry", {})
    unknown = sorted(set(table) - {"transport", "device"}) if isinstance(table, dict) else ["(not a table)"]
    if unknown:
        raise InputError(f"{path}: [gantry] accepts transport and device, not {', '.join(unknown)}")
    for key in ("transport", "device"):
        if key in table and not isinstance(table[key], str):
            raise InputError(f"{path}: gantry.{key} must be a string, got {table[key]!r}")
    return dict(table)


def resolve_spec(spec: str) -> str:
    """A user's transport word as a Gantry.open spec ("socket" is the default simulator socket)."""
    s = spec.strip()
    if s == "socket":
        from filtercam.cli.sim import default_socket

        return "socket:" + default_socket()
    if s in ("usb", "sim", "sim:realtime") or any(s.startswith(p) and len(s) > len(p) for p in ("socket:", "uart:")):
        return s
    raise InputError(f"unknown transport {spec!r}: use {SPECS}")


def daemon_listening(path: str) -> bool:
    """True if something accepts connections on the Unix socket `path` (the simulator daemon)."""
    with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as s:
        s.settimeout(0.5)
        try:
            s.connect(path)
        except OSError:
            return False
    return True


def autodetect(usb_serials: Callable[[], list[str]], sim_socket: str) -> str:
    """The one transport with a controller behind it; InputError naming the candidates otherwise."""
    usb = usb_serials()
    sim = daemon_listening(sim_socket)
    if usb and sim:
        raise InputError(f"both a USB controller ({', '.join(usb)}) and the simulator ({sim_socket}) are available: "
                         "choose one with --transport usb|socket or FILTERCAM_TRANSPORT")
    if sim:
        return "socket:" + sim_socket
    if usb:
        return "usb"
    raise NoDeviceError("no controller found: none on USB, and no simulator listening on "
                     f"{sim_socket} (start one with `filtercam sim`)")


def choose(option: str | None, device: str | None) -> Choice:
    """The transport to use for this command (see the module docstring for the order)."""
    if option:
        return Choice(resolve_spec(option), device, "--transport")
    env = os.environ.get("FILTERCAM_TRANSPORT")
    if env:
        return Choice(resolve_spec(env), device, "FILTERCAM_TRANSPORT")
    path = config_path()
    cfg = read_config(path)
    if "transport" in cfg:
        return Choice(resolve_spec(cfg["transport"]), device or cfg.get("device"), str(path))
    from filtercam import _core
    from filtercam.cli.sim import default_socket

    def usb_serials() -> list[str]:
        return [str(d["serial"] or f"bus {d['bus']} device {d['address']}") for d in _core.device_list()]

    return Choice(autodetect(usb_serials, default_socket()), device or cfg.get("device"), "autodetected")
