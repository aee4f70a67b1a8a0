"""Known truths for calibration tests: rig-twin measurements of a feather whose model the fit
does not see, and simulator data of a chosen truth (a separate path from the fit's predictor)."""

from __future__ import annotations

import numpy as np

from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.stroke import Stroke

#: The source's five experimental geometries [mm] and three controllers [rise, fall, hold] s
#: (controller 1 = p*'s, controller 2, and a slow symmetric one).
GEOMETRIES = [(25.0, 120.0), (25.0, 140.0), (32.5, 130.0), (40.0, 120.0), (40.0, 140.0)]
CONTROLLERS = [Stroke(0.1, 0.5, 0.0), Stroke(0.1, 1.0, 1.0), Stroke(0.5, 0.5, 0.5)]
#: The hidden truth: E = 1.9 GPa, drag scale 1.3 (issue 9).
TRUTH = {"modulus_gpa": 1.9, "drag_scale": 1.3}
#: Stroke periods simulated on both sides (twin and fit). Fewer than the source's 10: the fit
#: and the data simulate the same start-up, so identification does not need periodicity, and CI
#: time drops 2.5x.
CYCLES = 4


def truth_model():
    from featherstar.model.modelfile import model_from_dict

    return model_from_dict({"feather": dict(TRUTH)}, None)


def simulator_csv_rows(truth: dict, geometries=GEOMETRIES, controllers=CONTROLLERS, cycles=CYCLES):
    """Mean thrust [N] of every design at ``truth``, by a direct simulate call (not the fit's predict)."""
    feathers, strokes = [], []
    for w, l in geometries:
        for s in controllers:
            feathers.append(FeatherParams.from_mm(w, l, youngs_modulus=truth.get("modulus_gpa", 1.3) * 1e9,
                                                  drag_scale=truth.get("drag_scale", 1.0),
                                                  added_mass_coefficient=truth.get("added_mass_coefficient", 1.0)))
            strokes.append(s)
    ds = simulate(feathers, strokes, SimulationOptions(cycles=cycles))
    return [(f.width * 1e3, f.length * 1e3, s, float(t)) for f, s, t in zip(feathers, strokes, ds.mean_thrust.values)]


def write_csv(path, rows, std_N, repeats=4, rng=None):
    """CSV of rows (w, l, stroke, thrust) with thrust_std_N = std_N; with ``rng`` each mean gets
    Gaussian noise of std_N / sqrt(repeats) (the standard error the fit weighs by)."""
    lines = ["width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats"]
    for w, l, s, t in rows:
        if rng is not None:
            t = float(t + std_N / np.sqrt(repeats) * rng.standard_normal())
        lines.append(f"{w!r},{l!r},{s.rise!r},{s.fall!r},{s.hold!r},{t!r},{std_N!r},{repeats}")
    path.write_text("\n".join(lines) + "\n")
    return path
