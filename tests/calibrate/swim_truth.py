"""Known truths for ``calibrate swim``: swims of a robot whose body values the fit does not see,
made through featherstar's swim simulator directly (not the fit's SwimSimulator), then given what
tracking does to data: position noise of a few mm, dropped frames, a camera clock started at an
unknown time and running at its own frame rate (30 fps against the simulation's 100 Hz output),
a planar camera that does not see z.

Frame times land exactly on steps of the truth's simulation (dt = 1/300 s, every 10th step is a
frame), so the helper never interpolates: the fit's cubic Hermite interpolation of its own 0.01 s
swim is checked against samples it did not make.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar.robot.configuration import Configuration
from featherstar.robot.description import load_robot
from featherstar.swim.simulate import SwimOptions, swim

#: The camera's frame rate [Hz] and the truth's time step [s] (a frame every 10 steps).
FPS = 30.0
TRUTH_DT = 1.0 / 300.0
#: The hidden truth: 1.5x the preset's drag along the thrust axis (issue 9's example).
TRUTH = {"axial_drag": 1.5}
CONFIGURATION = "111111,111111"
CONTROLLER = (0.1, 0.5, 0.0)


def truth_robot(scales: dict[str, float], robot: str = "paper"):
    """The preset robot with its body's axial (index 2) damping and added mass scaled by hand."""
    r = load_robot(robot)
    b = r.body
    lin, quad, am = (np.array(b.linear_damping), np.array(b.quadratic_damping), np.array(b.added_mass))
    lin[2] *= scales.get("axial_drag", 1.0)
    quad[2] *= scales.get("axial_drag", 1.0)
    lin[:2] *= scales.get("lateral_drag", 1.0)
    quad[:2] *= scales.get("lateral_drag", 1.0)
    am[2] *= scales.get("axial_added_mass", 1.0)
    body = dataclasses.replace(b, linear_damping=tuple(lin), quadratic_damping=tuple(quad), added_mass=tuple(am))
    rise, fall, hold = CONTROLLER
    layers = tuple(dataclasses.replace(layer, stroke=dataclasses.replace(layer.stroke, rise=rise, fall=fall, hold=hold))
                   for layer in r.layers)
    return dataclasses.replace(r, body=body, layers=layers)


def truth_swim(scales: dict[str, float], duration: float, configuration: str = CONFIGURATION, mode: str = "free",
               buoyancy_centre=None, feathers: str = "tables"):
    """(times (m,) [s], positions (m, 3) [m], heading (m,) [rad]) of the truth's swim at TRUTH_DT.

    The coupled model (``feathers="flexible"``) steps on its chains' own steps (about 1.9 ms,
    not a divisor of TRUTH_DT): its every step is kept and the positions are interpolated
    linearly onto the TRUTH_DT grid (an error below a micrometre at those steps)."""
    robot = truth_robot(scales)
    config = Configuration.parse(robot, configuration)
    if feathers == "flexible":
        ds = swim(config, SwimOptions(duration=duration, sample_dt=1e-9, mode=mode, feathers="flexible"))
        t = np.arange(0.0, float(ds["time"].values[-1]), TRUTH_DT)
        pos = np.column_stack([np.interp(t, ds["time"].values, ds["position"].values[:, i]) for i in range(3)])
        return t, pos, np.interp(t, ds["time"].values, ds["heading"].values)
    ds = swim(config, SwimOptions(duration=duration, dt=TRUTH_DT, sample_dt=TRUTH_DT, mode=mode,
                                  buoyancy_centre=buoyancy_centre))
    return ds["time"].values, ds["position"].values, ds["heading"].values


def tracked(scales: dict[str, float], *, start_s: float, record_s: float, rng=None, noise_m: float = 0.0,
            drop: float = 0.0, clock_origin_s: float = 0.0, axes: str = "xyz", heading_noise_rad: float | None = None,
            mode: str = "free", buoyancy_centre=None, feathers: str = "tables"):
    """A tracked record of the truth's swim: frames at FPS from swim time ``start_s`` for
    ``record_s`` seconds, stamped on a camera clock whose first frame reads ``clock_origin_s``;
    Gaussian position noise ``noise_m`` [m]; a fraction ``drop`` of frames lost (NaN); only
    ``axes`` observed. Returns dict(time_s, x_m, y_m, z_m, heading_rad) (absent axes left out)."""
    steps_per_frame = int(round(1.0 / (FPS * TRUTH_DT)))
    t, pos, head = truth_swim(scales, start_s + record_s + 0.1, mode=mode, buoyancy_centre=buoyancy_centre,
                              feathers=feathers)
    first = int(round(start_s / TRUTH_DT))
    idx = np.arange(first, first + int(record_s * FPS) * steps_per_frame + 1, steps_per_frame)
    idx = idx[idx < len(t)]
    frames_t = t[idx] - t[idx[0]] + clock_origin_s
    p = pos[idx].copy()
    h = head[idx].copy()
    if rng is not None and noise_m > 0:
        p += noise_m * rng.standard_normal(p.shape)
    if rng is not None and heading_noise_rad:
        h += heading_noise_rad * rng.standard_normal(h.shape)
    if rng is not None and drop > 0:
        lost = rng.random(len(idx)) < drop
        lost[0] = False  # the first frame fixes nothing in the fit, but keep a defined start
        p[lost] = np.nan
        h[lost] = np.nan
    out = {"time_s": frames_t}
    for i, a in enumerate("xyz"):
        if a in axes:
            out[f"{a}_m"] = p[:, i]
    if heading_noise_rad is not None:
        out["heading_rad"] = h
    return out


def write_csv(path, columns: dict[str, np.ndarray]):
    """The record as CSV (NaN cells empty: how a tracker writes a lost frame)."""
    names = list(columns)
    lines = [",".join(names)]
    for row in zip(*(columns[n] for n in names)):
        lines.append(",".join("" if not np.isfinite(v) else repr(float(v)) for v in row))
    path.write_text("\n".join(lines) + "\n")
    return path
