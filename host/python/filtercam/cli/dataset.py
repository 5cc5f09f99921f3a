# SPDX-License-Identifier: MIT
"""`filtercam dataset info | check DIR`: what a data set holds, and a verification of every file (docs/dataset.md)."""
from __future__ import annotations

from pathlib import Path

import click

from filtercam.errors import FiltercamError


class DatasetProblems(FiltercamError):
    """`dataset check` found damaged or missing files."""


@click.group("dataset")
def dataset() -> None:
    """Inspect and verify scan data sets."""


@dataset.command("info")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
def info(folder: Path) -> None:
    """Print the geometry, passes, progress and provenance of a data set."""
    from filtercam.scan.dataset import info_lines

    for line in info_lines(folder):
        click.echo(line)


@dataset.command("check")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
def check(folder: Path) -> None:
    """Verify every file (SHA-256, OpenEXR structure, every pixel, attributes); non-zero exit on a problem."""
    from filtercam.scan.dataset import check as run_check

    rep = run_check(folder)
    for p in rep.problems:
        click.echo(f"problem: {p}")
    state = "complete" if rep.complete else f"incomplete, {len(rep.missing)} to measure " \
                                            f"(filtercam scan --resume {folder})"
    click.echo(f"{rep.positions_done} of {rep.positions_expected} position-passes verified; {state}")
    if rep.problems:
        raise DatasetProblems(f"{len(rep.problems)} problem(s) in {folder}")
