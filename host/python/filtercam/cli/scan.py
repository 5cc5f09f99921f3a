# SPDX-License-Identifier: MIT
"""`filtercam scan PLAN` / `filtercam scan --resume DIR`: run a scan plan into a data set (docs/scans.md)."""
from __future__ import annotations

import signal
from pathlib import Path
from types import FrameType

import click
from tqdm import tqdm

from filtercam.errors import InputError


@click.command("scan")
@click.argument("plan_file", required=False, type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Data set folder (default: the plan's scan.output).")
@click.option("--resume", "resume_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Continue the interrupted scan in this data set folder.")
def scan(plan_file: Path | None, out_dir: Path | None, resume_dir: Path | None) -> None:
    """Run a scan: move, trigger, capture, write one OpenEXR per position and pass, journal every step.

    Ctrl-C stops after the current position (the gantry stops, the data set stays consistent) and prints the
    command that resumes it.
    """
    from filtercam.scan.plan import load
    from filtercam.scan.sequencer import Progress, Sequencer

    if (plan_file is None) == (resume_dir is None):
        raise InputError("give either a PLAN file or --resume DIR")
    if resume_dir is not None:
        if out_dir is not None:
            raise InputError("--out cannot be combined with --resume (the data set folder is DIR)")
        bar = tqdm(unit="position", desc="scan", leave=False)
    else:
        assert plan_file is not None
        sp = load(plan_file)
        folder = out_dir if out_dir is not None else Path(sp.scan.output)
        bar = tqdm(unit="position", desc="scan", leave=False)

    def on_progress(p: Progress) -> None:
        bar.total = p.total
        bar.update(p.done - bar.n)
        while p.warnings[len(shown):]:
            shown.append(p.warnings[len(shown)])
            tqdm.write(f"warning: {shown[-1]}")

    shown: list[str] = []

    def film(name: str) -> None:
        click.confirm(f"put the '{name}' film into the head, then continue", abort=True, default=True)

    def operator(message: str) -> None:
        click.confirm(message, abort=True, default=True)

    seq = (Sequencer.resume(resume_dir, progress=on_progress, change_film=film, operator=operator)
           if resume_dir is not None else Sequencer(sp, folder, progress=on_progress, change_film=film,
                                                    operator=operator))

    def on_sigint(signum: int, frame: FrameType | None) -> None:
        tqdm.write("stopping after this position (Ctrl-C again to force) ...")
        signal.signal(signal.SIGINT, previous)
        seq.abort()

    previous = signal.signal(signal.SIGINT, on_sigint)
    try:
        seq.run()
    finally:
        signal.signal(signal.SIGINT, previous)
        bar.close()
    click.echo(f"scan complete: {seq.measured} position(s) measured in this run, data set {seq.folder}")
    for w in seq.warnings:
        click.echo(f"warning: {w}")
