# SPDX-License-Identifier: MIT
"""Inside the VM, scenario `scan`: the set-up and the truth of a scan end to end over real kernel interfaces.

The rig is filtercam-sim-gadget: the firmware core on raw_gadget (the controller) with its camera on the trigger
line (--camera: each pulse becomes a frame of the simulated sensor — the C forward model of the default scene, a
cos-law LED 200 mm in front of S behind an open 10 mm aperture, and the C sensor model — written to v4l2loopback).
The host side is the unchanged product: `filtercam scan` of a box-basis plan (spacing 10 mm = the aperture, one
film pass) with a `v4l2:` camera in free-run mode, `filtercam dataset check`, `filtercam reconstruct`.

    scan_e2e.py gadget-args          the gadget's --camera-options and --camera-centre (one source of truth)
    scan_e2e.py prepare DIR NODE     DIR/cal.exr (the sensor's true calibration) and DIR/plan.toml
    scan_e2e.py check DATASET        every position against the simulator's noise-free truth, and the light field
                                     against the reconstruction of that truth, in units of the propagated variance
"""
from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # numpy and filtercam load where used: `gadget-args` runs before the scan, in the guest's one CPU
    import numpy as np
    import numpy.typing as npt

W, H, PITCH_UM = 64, 48, 200
# A 16-bit sensor (the loopback carries Y16) with a deep well: the default scene is bright (about 1.3e9 e⁻/s at the
# centre), so exposures of 100–400 µs fill it to about half at most. At 0.05 DN/e⁻ a read noise of 40 e⁻ is 2 DN:
# the noise model's quantisation term (1/12 DN²) holds only for a noise of about half a DN or more — with 2.2 e⁻
# (0.11 DN) the shadowed pixels read the black level exactly and their residuals' variance came out near 0
# (all pixels: 0.83).
SENSOR = f"width={W}&height={H}&pitch_um={PITCH_UM}&bits=16&full_well=1000000&k=0.05&read_noise=40&seed=7"
CENTRE_MM = (60.0, 60.0)  # gantry coordinates of the grid centre (the plan's origin_mm), on the scene's axis
H_MM, D_MM = 10.0, 30.0   # the simulated camera's aperture width and its distance to the sensor (its defaults)
GRID = 3

PLAN = f"""# scenario `scan` (tests/vm/scan_e2e.py): 3 x 3 positions, 64 x 48 px, over raw_gadget and v4l2loopback
[sensor]
width_px = {W}
height_px = {H}
pitch_um = {PITCH_UM}

[filter]
basis = "box"
dual = "compact"
dual_support = [-0.5, 0.5]
spacing_mm = {H_MM:g}
distance_mm = {D_MM:g}

[source]
width_mm = 2
height_mm = 2
distance_mm = 200

[gantry]
speed_mm_s = 40
accel_mm_s2 = 400
settle_ms = 20

[exposure]
times_us = [100, 400]
readout_us = 20000

[scan]
grid = [{GRID}, {GRID}]
origin_mm = [{CENTRE_MM[0]:g}, {CENTRE_MM[1]:g}]
controller = "usb"
camera = "v4l2:{{node}}?clock=monotonic"
camera_trigger = "free-run"
camera_calibration = "{{cal}}"
"""


def truth(x_mm: float, y_mm: float) -> npt.NDArray[np.float64]:
    """The noise-free irradiance at head (x_mm, y_mm) on S, in e⁻/s of a unit-response pixel (the merge's unit):
    the same simulated camera the gadget renders with, without controller, at that head position."""
    import numpy as np

    from filtercam.camera import Camera

    with Camera.open(f"sim:?{SENSOR}&output=irradiance&x_mm={x_mm:.6f}&y_mm={y_mm:.6f}") as cam:
        cam.configure()
        cam.start()
        frame = next(cam.frames(1, timeout=60))
        wm2 = np.asarray(frame.array, np.float64)
        return wm2 * float(cam._h.sim_electrons_per_wm2())


def z_stats(z: npt.NDArray[np.float64]) -> tuple[float, float, int]:
    import numpy as np

    z = z[np.isfinite(z)]
    return float(np.mean(z)), float(np.var(z)), int(z.size)


def prepare(out: Path, node: str) -> int:
    from filtercam.camera import Camera

    with Camera.open(f"sim:?{SENSOR}") as cam:
        cal = cam._h.sim_calibration()  # the calibration that IS this sensor (fc_sensor_calibration)
    cal.save(str(out / "cal.exr"), json.dumps({"camera": f"sim:?{SENSOR}", "source": "the sensor model's truth"}))
    (out / "plan.toml").write_text(PLAN.format(node=node, cal=out / "cal.exr"))
    print(f"wrote {out / 'cal.exr'} (id {cal.id}) and {out / 'plan.toml'}")
    return 0


def check(folder: Path) -> int:
    import numpy as np

    from filtercam import exr
    from filtercam.optics.reconstruct import stream
    from filtercam.scan import dataset
    from filtercam.scan.lightfield import geometry_of

    manifest = dataset.read_manifest(folder)
    g = manifest["geometry"]
    nx, ny, h = g["nx"], g["ny"], g["h_mm"]
    assert [p["name"] for p in manifest["passes"]] == ["positive"], manifest["passes"]
    assert manifest["camera"]["trigger"] == "free-run", manifest["camera"]
    true_e = np.empty((nx, ny, H, W))
    z_all = []
    for pos in manifest["positions"]:
        e, v = exr.read(folder / pos["file"], dataset.CHANNELS)
        t = truth(pos["x_mm"], pos["y_mm"])  # the filter centre on S (grid centre 0)
        true_e[pos["m"], pos["n"]] = t
        z = (e.astype(np.float64) - t) / np.sqrt(v.astype(np.float64))
        mean, var, count = z_stats(z)
        print(f"position ({pos['m']}, {pos['n']}) at S ({pos['x_mm']:+.1f}, {pos['y_mm']:+.1f}) mm: truth peak "
              f"{float(np.max(t)):.4g} e-/s, measured {float(np.nanmax(e)):.4g}; normalised residual mean "
              f"{mean:+.3f}, variance {var:.3f} over {count} px")
        z_all.append(z.ravel())
    mean, var, count = z_stats(np.concatenate(z_all))
    print(f"all positions: normalised residual mean {mean:+.4f}, variance {var:.4f} over {count} px")
    # The merge's variance is the model's: over ~27 000 pixels the mean lies within ±0.03 and the variance within
    # 1 ± 0.05 unless the frames are not the truth's (a wrong position, pulse or exposure shifts them by many σ).
    ok = abs(mean) < 0.05 and abs(var - 1) < 0.1
    # The light field: `filtercam reconstruct`'s file against the same reconstruction of the noise-free truth,
    # in units of its propagated standard deviation.
    lf_file = folder / "lightfield_exact.exr"
    L, L_var = exr.read(lf_file, [("L", "float"), ("var", "float")])
    rows = (true_e[m] / h**2 for m in range(nx))  # a box basis: one pass, sign and weight 1
    values = np.empty((nx, ny, H, W))
    for row in stream(rows, geometry_of(manifest), nx, basis=manifest["filter"]["basis"], mode="exact"):
        values[row.index] = row.values  # head row m: L(x_m, y_n, ·, ·) for every n (the row's buffer is reused)
    # the file's mosaic: pixel (row = n·H + j, column = m·W + i) holds L(x_m, y_n, a_i, b_j)
    expected = values.transpose(1, 2, 0, 3).reshape(ny * H, nx * W)
    zl = (L.astype(np.float64) - expected) / np.sqrt(L_var.astype(np.float64))
    lmean, lvar, lcount = z_stats(zl)
    print(f"light field {lf_file.name}: {lcount} samples, normalised residual mean {lmean:+.4f}, "
          f"variance {lvar:.4f}; peak L {float(np.nanmax(L)):.4g}, truth {float(np.nanmax(expected)):.4g}")
    ok = ok and lcount > 0 and abs(lmean) < 0.05 and abs(lvar - 1) < 0.1 and math.isfinite(lvar)
    print("scan truth: " + ("ok" if ok else "FAILED"))
    return 0 if ok else 1


def main() -> int:
    cmd = sys.argv[1] if len(sys.argv) > 1 else ""
    if cmd == "gadget-args":
        print(f"--camera-options {SENSOR} --camera-centre {CENTRE_MM[0]:g},{CENTRE_MM[1]:g}")
        return 0
    if cmd == "prepare" and len(sys.argv) == 4:
        return prepare(Path(sys.argv[2]), sys.argv[3])
    if cmd == "check" and len(sys.argv) == 3:
        return check(Path(sys.argv[2]))
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())
