"""The feather section of ``featherstar reproduce``: p*'s thrust and shape, and the validation table."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from featherstar import constants
from featherstar.feather.modes import natural_frequencies
from featherstar.feather.params import FeatherParams
from featherstar.feather.figures import animate_stroke, plot_shape_strip, plot_thrust
from featherstar.feather.simulate import simulate
from featherstar.feather.statics import static_equilibrium
from featherstar.hydro import VACUUM, WATER
from featherstar.stroke import ServoModel, Stroke

#: Cantilever eigenvalues beta_n L (Euler-Bernoulli).
BETA_L = (1.87510, 4.69409, 7.85476)


def validation_rows(quick: bool, f: FeatherParams | None = None, options=None) -> list[dict]:
    """The model against its independent truths, computed now (as the tests assert them), for
    feather ``f`` (default p*'s geometry at the defaults) with SimulationOptions ``options`` (the
    drag law; None: the defaults)."""
    f = FeatherParams(0.040, 0.120) if f is None else f
    rows = []
    exact = [b**2 / (2 * math.pi * f.length**2) * math.sqrt(f.bending_stiffness / f.mass_per_length) for b in BETA_L]
    model = natural_frequencies(f, VACUUM)[:3]
    for i in range(3):
        rows.append(dict(check=f"vacuum mode {i + 1} [Hz], N = 10", model=model[i], truth=exact[i],
                         truth_source="Euler-Bernoulli cantilever", tolerance="1 %" if i == 0 else "2 %"))
    q = (f.density - WATER.density) * f.width * f.thickness * constants.GRAVITY
    rows.append(dict(check="tip sag in water [mm], N = 10", model=static_equilibrium(f, WATER).tip_deflection * 1e3,
                     truth=q * f.length**4 / (8 * f.bending_stiffness) * 1e3, truth_source="q L^4 / (8 EI)",
                     tolerance="1 %"))
    ratio = 1 + f.added_mass_coefficient * WATER.density * math.pi * f.width / (4 * f.density * f.thickness)
    rows.append(dict(check="wet mode 1 [Hz], N = 10", model=natural_frequencies(f, WATER)[0],
                     truth=exact[0] / math.sqrt(ratio), truth_source="strip-theory added mass", tolerance="1 %"))
    if not quick:
        stroke = Stroke.from_deg(0.1, 0.5, 0.0)
        n20 = float(simulate(dataclasses.replace(f, elements=20), stroke, options).mean_thrust)
        n40 = float(simulate(dataclasses.replace(f, elements=40), stroke, options).mean_thrust)
        rows.append(dict(check="p* mean thrust [mN], N = 20 vs N = 40", model=n20 * 1e3, truth=n40 * 1e3,
                         truth_source="finer chain", tolerance="2 %"))
        base = float(simulate(f, stroke, options).mean_thrust)
        half = float(simulate(f, stroke, options, dt_scale=0.5).mean_thrust)
        rows.append(dict(check="p* mean thrust [mN], dt vs dt/2", model=base * 1e3, truth=half * 1e3,
                         truth_source="halved time step", tolerance="0.5 %"))
    for row in rows:
        row["error_percent"] = 100 * (row["model"] / row["truth"] - 1)
    return rows


def reproduce_section(out_dir: Path, quick: bool, model=None):
    """The feather section; ``model`` (featherstar.model.Model or None): the feather's model file
    (its values and drag law replace the defaults in every simulation and check here)."""
    from featherstar.feather import SimulationOptions
    from featherstar.report.section import Section

    folder = out_dir / "feather"
    folder.mkdir(parents=True, exist_ok=True)
    f = FeatherParams(0.040, 0.120)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0)
    cycles = 4 if quick else 10
    opts = SimulationOptions(cycles=cycles)
    if model is not None:
        f, opts = model.apply_feather(f), model.apply_options(opts)
    ds = simulate(f, stroke, opts)
    servo = simulate(f, stroke, opts, servo=ServoModel())
    plot_thrust(ds, folder / "thrust_p_star.png", "p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s], water")
    plot_thrust(servo, folder / "thrust_p_star_servo.png", "p* with the servo model (MG996R class)")
    plot_shape_strip(ds, folder / "shape_p_star.png")
    if not quick:
        animate_stroke(ds, folder / "stroke_p_star.gif")
    rows = validation_rows(quick, f, None if model is None else model.apply_options(SimulationOptions()))
    table = ["| check | model | truth | error | tolerance | truth from |", "|---|---|---|---|---|---|"]
    for r in rows:
        table.append(f"| {r['check']} | {r['model']:.5g} | {r['truth']:.5g} | {r['error_percent']:+.2f} % | "
                     f"{r['tolerance']} | {r['truth_source']} |")
    drag = "flat-plate drag" if model is None or model.drag is None else "the model file's drag law"
    desc = (f"polypropylene {f.thickness * 1e3:g} mm, E = {f.youngs_modulus / 1e9:.3g} GPa, N = {f.elements}, {drag}, "
            f"drag scale {f.drag_scale:g}, added mass x {f.added_mass_coefficient:g}, water, cosine ramps"
            + ("" if model is None else f" (model file {model.path})"))
    means = " ".join(f"{v * 1e3:.2f}" for v in ds.cycle_mean_thrust.values)
    md = f"""
Feather p* = [40 mm, 120 mm, 0.1 s, 0.5 s, 0 s] (the source's experimentally best, "controller 1"),
{desc}, {cycles} cycles.

- Mean thrust of the last cycle: **{float(ds.mean_thrust) * 1e3:.2f} mN** (periodic: {bool(ds.periodic)});
  cycle means [mN]: {means}.
- Peak dynamic root force {float(ds.peak_force) * 1e3:.0f} mN; mean servo power \
{float(ds.mean_servo_power) * 1e3:.2f} mW.
- With the servo model (0.17 s / 60 deg, 0.92 N m stall) the root reaches only
  **{math.degrees(float(servo.root_angle.max())):.1f} deg** of the commanded 40 deg and the thrust is
  {float(servo.mean_thrust) * 1e3:.2f} mN. The source reports the same: with controller 1 the servo
  did not reach 40 deg because there is no hold time to catch up.
- The source does not publish its thrust numbers for this design, so there is no number to set beside it.

![thrust](feather/thrust_p_star.png)
![thrust with servo](feather/thrust_p_star_servo.png)
![shape](feather/shape_p_star.png)
{"" if quick else "![animation](feather/stroke_p_star.gif)"}

Validation (the same checks run as tests in CI):

{chr(10).join(table)}
"""
    data = dict(p_star_mean_thrust_N=float(ds.mean_thrust),
                p_star_cycle_mean_thrust_N=[float(v) for v in ds.cycle_mean_thrust.values],
                p_star_servo_max_root_angle_deg=math.degrees(float(servo.root_angle.max())),
                p_star_servo_mean_thrust_N=float(servo.mean_thrust),
                validation=[{k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in r.items()}
                            for r in rows])
    return Section("One feather in water", md, data)
