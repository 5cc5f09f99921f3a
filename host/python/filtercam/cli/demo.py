# SPDX-License-Identifier: MIT
"""`filtercam demo`: the main job — a simulated scan of a lamp and its reconstruction, no hardware needed."""
from __future__ import annotations

import dataclasses
import json
import os
import sys
from pathlib import Path

import click
from tqdm import tqdm


@click.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path), default=Path("demo-output"),
              show_default=True,
              help="Folder for the plan, the data set, the light fields and summary.json (created if missing).")
@click.option("--grid", type=int, default=9, show_default=True, help="Head positions per axis.")
@click.option("--sensor", default="640x480", show_default=True,
              help="Sensor size WIDTHxHEIGHT in pixels (7.5 um pixels: a larger sensor sees a wider field).")
@click.option("--truth-heads", type=int, default=9, show_default=True,
              help="Compare the light field with the ground truth at up to this many heads per axis, evenly spread "
                   "(the comparison keeps their light field in memory).")
@click.option("--seed", type=int, default=1, show_default=True, help="Seed of the sensor noise.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON.")
def demo(out_dir: Path, grid: int, sensor: str, truth_heads: int, seed: int, as_json: bool) -> None:
    """Scan a simulated lamp with the simulated gantry and reconstruct its light field.

    The demo writes a scan plan and runs it like a real scan (docs/scans.md): the in-process simulator runs the
    real firmware core, the gantry homes and visits every filter position of both film passes, firing the camera
    trigger; the simulated camera renders each sensor image behind the film, with shot and read noise; the data
    set (OpenEXR) is reconstructed into a light field (OpenEXR) with previews. Prints the error of the exact,
    approximate and pinhole reconstructions against the ground truth.
    """
    from filtercam.demo import DemoConfig, parse_size, run_demo, summary_lines

    width, height = parse_size(sensor)
    cfg = DemoConfig(grid=grid, width=width, height=height, truth_heads=truth_heads, seed=seed)
    bars: dict[str, tqdm] = {}

    def progress(phase: str, done: int, total: int) -> None:
        bar = bars.get(phase)
        if bar is None:
            bar = bars[phase] = tqdm(total=total, unit="position", desc=phase, disable=as_json, leave=False)
        bar.total = total
        bar.update(done - bar.n)

    try:
        summary = run_demo(out_dir, cfg, progress=progress)
    except KeyboardInterrupt:
        for bar in bars.values():
            bar.close()
        # a forward-model call that interruptible() abandoned still runs on its own thread, and interpreter shutdown
        # would end that thread inside C++ (std::terminate, SIGABRT): leave at once. Nothing is lost: the data set is
        # journaled and every file was written atomically.
        click.echo("Aborted.", err=True)
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(130)
    finally:
        for bar in bars.values():
            bar.close()
    if as_json:
        click.echo(json.dumps(dataclasses.asdict(summary), indent=2))
    else:
        click.echo("\n".join(summary_lines(summary)))
        click.echo(f"output folder: {out_dir}")
