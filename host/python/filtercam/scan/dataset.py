# SPDX-License-Identifier: MIT
"""The data set of a scan (docs/dataset.md): folder layout, manifest, per-position OpenEXR files, and the checks
of `filtercam dataset info | check`."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from filtercam import exr
from filtercam.atomic import atomic_write_text
from filtercam.errors import InputError
from filtercam.scan.journal import Journal

MANIFEST = "manifest.json"
JOURNAL = "journal.fcj"
POSITIONS = "positions"
RAW = "raw"
DARK_MAP = "calibration/dark.exr"  # the dark step's map (docs/dataset.md)
FORMAT = "filtercam-dataset/1"
CHANNELS: list[tuple[str, exr.ChannelType]] = [("E", "float"), ("var", "float")]


def position_file(key: str) -> str:
    """The data set's relative path of a position's image ("offset/m003_n004" → positions/offset/m003_n004.exr)."""
    return f"{POSITIONS}/{key}.exr"


def raw_file(key: str) -> str:
    """The relative path of a position's raw bracket (scan.raw_frames): raw/<pass>/mMMM_nNNN.exr."""
    return f"{RAW}/{key}.exr"


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def write_manifest(folder: Path, manifest: dict[str, Any]) -> None:
    atomic_write_text(folder / MANIFEST, json.dumps(manifest, indent=2, sort_keys=True) + "\n")


def read_manifest(folder: Path) -> dict[str, Any]:
    path = folder / MANIFEST
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"{folder} is not a filtercam data set (no {MANIFEST})") from None
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: unreadable manifest: {e}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise InputError(f"{path}: not a {FORMAT} manifest")
    return doc


@dataclass
class JournalState:
    """What the journal says: the positions written (key → record) and how the scan ended."""

    done: dict[str, dict[str, Any]] = field(default_factory=dict)
    dark: dict[str, Any] | None = None  # the dark step's record: its map is on disk, not to be taken again
    complete: bool = False
    aborts: int = 0
    resumes: int = 0
    torn_bytes: int = 0


def replay(journal: Journal) -> JournalState:
    st = JournalState(torn_bytes=journal.torn_bytes)
    for rec in journal.records():
        ev = rec["event"]
        if ev == "position":
            st.done[rec["key"]] = rec
        elif ev == "dark":
            st.dark = rec
        elif ev == "complete":
            st.complete = True
        elif ev == "abort":
            st.aborts += 1
        elif ev == "resume":
            st.resumes += 1
    return st


@dataclass
class CheckReport:
    positions_expected: int
    positions_done: int
    complete: bool
    problems: list[str]
    missing: list[str]


def check(folder: Path, *, verify_pixels: bool = True) -> CheckReport:
    """Verify the data set: every journaled file exists, has the journaled SHA-256, is a complete OpenEXR image with
    the expected channels, size and position attributes; lists the positions still to measure."""
    manifest = read_manifest(folder)
    with Journal(folder / JOURNAL) as j:
        st = replay(j)
    problems: list[str] = []
    if st.torn_bytes:
        problems.append(f"journal: a torn last record ({st.torn_bytes} bytes) was cut off (an interrupted write)")
    width, height = manifest["sensor"]["width_px"], manifest["sensor"]["height_px"]
    expected = [p["key"] for p in manifest["positions"]]
    for key in expected:
        rec = st.done.get(key)
        if rec is None:
            continue
        path = folder / rec["file"]
        if not path.is_file():
            problems.append(f"{rec['file']}: missing (journaled as written)")
            continue
        if sha256_file(path) != rec["sha256"]:
            problems.append(f"{rec['file']}: contents differ from what was written (SHA-256 mismatch)")
            continue
        try:
            h = exr.header(path)
            if (h.width, h.height) != (width, height):
                problems.append(f"{rec['file']}: {h.width} x {h.height} px, expected {width} x {height}")
            if tuple(h.attr("filtercam:index", "v2i")) != (rec["m"], rec["n"]) or \
                    h.attr("filtercam:pass", "string") != rec["pass"]:
                problems.append(f"{rec['file']}: its position/pass attributes do not match the journal")
            if verify_pixels:
                exr.read(path, CHANNELS)
        except exr.ExrError as e:
            problems.append(str(e))
        if "raw_file" in rec:
            raw = folder / rec["raw_file"]
            if not raw.is_file():
                problems.append(f"{rec['raw_file']}: missing (journaled as written)")
            elif sha256_file(raw) != rec["raw_sha256"]:
                problems.append(f"{rec['raw_file']}: contents differ from what was written (SHA-256 mismatch)")
    if st.dark is not None:
        dark = folder / st.dark["file"]
        if not dark.is_file():
            problems.append(f"{st.dark['file']}: missing (journaled as written)")
        elif sha256_file(dark) != st.dark["sha256"]:
            problems.append(f"{st.dark['file']}: contents differ from what was written (SHA-256 mismatch)")
    missing = [k for k in expected if k not in st.done]
    return CheckReport(len(expected), len(expected) - len(missing), st.complete and not missing, problems, missing)


def info_lines(folder: Path) -> list[str]:
    m = read_manifest(folder)
    rep = check(folder, verify_pixels=False)
    g = m["geometry"]
    lines = [
        f"data set      {folder} ({m['format']})",
        f"plan          sha256 {m['plan_sha256'][:16]}…, basis {m['filter']['basis']} / {m['filter']['dual']}, "
        f"h = {g['h_mm']:g} mm, d = {g['d_mm']:g} mm",
        f"grid          {g['nx']} x {g['ny']} positions, passes {', '.join(p['name'] for p in m['passes'])}",
        f"sensor        {m['sensor']['width_px']} x {m['sensor']['height_px']} px, pitch "
        f"{m['sensor']['pitch_x_um']:g} x {m['sensor']['pitch_y_um']:g} um",
        f"measured      {rep.positions_done} of {rep.positions_expected} position-passes"
        + (" (complete)" if rep.complete else " (incomplete: resume with "
           f"`filtercam scan --resume {folder}`)"),
        f"provenance    filtercam {m['provenance']['software']}, firmware {m['provenance']['firmware']}, "
        f"board {m['provenance']['board_id']}",
    ]
    lines += [f"problem       {p}" for p in rep.problems]
    return lines
