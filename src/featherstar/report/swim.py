"""Report section: the source's swimming experiments (rod, single ring, two-layer options)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from featherstar.report.section import Section
from featherstar.swim.experiments import (CONTROLLERS, FEATHERS, ROD_TANK, controller3, options_experiment,
                                          ring_experiment, rod_experiment)
from featherstar.swim.plots import plot_bars, plot_paths, plot_speed
from featherstar.swim.simulate import summary


SERIES = {"exact root": (False, "quasi-steady"), "servo on": (True, "quasi-steady"),
          "flapping drag": (False, "flapping")}


def _rod(out_dir: Path, quick: bool) -> tuple[str, dict]:
    duration = 30.0 if quick else 60.0
    res = {name: rod_experiment(servo, duration, drag) for name, (servo, drag) in SERIES.items()}
    ctrls = list(CONTROLLERS) + ["controller 3"]
    labels = [f"{f.split()[0]}\n{c}" for f in FEATHERS for c in ctrls]
    bars = {name: [1e3 * r[(f, c)]["speed_m_s"] for f in FEATHERS for c in ctrls] for name, r in res.items()}
    plot_bars(labels, bars, out_dir / "swim_rod_speeds.png", "rod: mean downward speed")
    lines = ["| feather | controller [rise, fall, hold] s | thrust/feather [mN], exact / servo | "
             + " | ".join(f"speed, {n} [mm/s]" for n in SERIES) + " |", "|---|---|---|" + "---|" * len(SERIES)]
    for f in FEATHERS:
        for c in ctrls:
            a, b = res["exact root"][(f, c)], res["servo on"][(f, c)]
            lines.append(f"| {f} | {c} {a['controller']} | {1e3 * a['feather_thrust_N']:.2f} / "
                         f"{1e3 * b['feather_thrust_N']:.2f} | "
                         + " | ".join(f"{1e3 * res[n][(f, c)]['speed_m_s']:.1f}" for n in SERIES) + " |")
    o, bkey = list(FEATHERS)
    findings = {}
    for name, r in res.items():
        findings[name] = {
            "opt_over_base_c1": r[(o, "controller 1")]["speed_m_s"] / r[(bkey, "controller 1")]["speed_m_s"] - 1,
            "opt_over_base_c2": r[(o, "controller 2")]["speed_m_s"] / r[(bkey, "controller 2")]["speed_m_s"] - 1,
            "c2_vs_c1": r[(o, "controller 2")]["speed_m_s"] / r[(o, "controller 1")]["speed_m_s"] - 1,
            "c3_vs_c1": r[(o, "controller 3")]["speed_m_s"] / r[(o, "controller 1")]["speed_m_s"] - 1,
            "c3_thrust_vs_c1": r[(o, "controller 3")]["feather_thrust_N"] / r[(o, "controller 1")]["feather_thrust_N"],
            "c2_thrust_vs_c1": r[(o, "controller 2")]["feather_thrust_N"] / r[(o, "controller 1")]["feather_thrust_N"],
        }
    rows = ["| finding (source) | " + " | ".join(SERIES) + " |", "|---|" + "---|" * len(SERIES)]
    for key, text in (("opt_over_base_c1", "optimised vs baseline, controller 1 (> +60 %)"),
                      ("opt_over_base_c2", "optimised vs baseline, controller 2 (> +60 %)"),
                      ("c2_vs_c1", "controller 2 vs 1, optimised (about -10 %)"),
                      ("c3_vs_c1", "controller 3 vs 1, optimised (almost no thrust)")):
        rows.append(f"| {text} | " + " | ".join(f"{100 * findings[n][key]:+.0f} %" for n in SERIES) + " |")
    text = "\n".join(lines) + "\n\n" + "\n".join(rows)
    data = {"speeds_m_s": {f"{n} | {f} | {c}": v["speed_m_s"] for n in res for (f, c), v in res[n].items()},
            "findings": findings, "controller3": list(controller3(False)), "tank_m": list(ROD_TANK),
            "duration_s": duration}
    return text, data


def axis_turn_deg(ds, since_s: float = 0.0) -> float:
    """Angle [deg] between the thrust axis at ``since_s`` and at the end of a run: the turn in any
    plane (heading, the yaw, misses turns in the vertical plane)."""
    a = ds["thrust_axis"].values
    k = min(int(np.searchsorted(ds["time"].values, since_s)), len(a) - 1)
    return float(np.degrees(np.arccos(np.clip(a[-1] @ a[k], -1.0, 1.0))))


def _ring(out_dir: Path, quick: bool) -> tuple[str, dict]:
    fixed, detach = ring_experiment(15.0 if quick else 25.0)
    plot_paths(fixed, out_dir / "swim_fig9_fixed.png", "single ring, fixed configurations")
    plot_paths(detach, out_dir / "swim_fig9_detach.png", "single ring, detachment runs (x: event)")
    plot_speed(detach, out_dir / "swim_fig9_speed.png", "single ring, detachment runs")
    lines = ["| run | heading change [deg] | thrust-axis turn [deg] (after the event) | lateral offset y [m] "
             "| vertical offset z [m] | mean speed [mm/s] |", "|---|---|---|---|---|---|"]
    data = {}
    for name, ds in list(fixed.items()) + list(detach.items()):
        s = summary(ds)
        p = s["final_position_m"]
        t_ev = float(ds["event_time"].values[0]) if ds.sizes["event"] else 0.0
        turn = axis_turn_deg(ds)
        after = axis_turn_deg(ds, t_ev) if ds.sizes["event"] else None
        lines.append(f"| {name} | {s['heading_change_deg']:.1f} | {turn:.1f}"
                     + (f" ({after:.1f})" if after is not None else "") + f" | {p[1]:.2f} | {p[2]:.2f} | "
                     f"{1e3 * s['mean_speed_m_s']:.1f} |")
        data[name] = {k: s[k] for k in ("heading_change_deg", "final_position_m", "mean_speed_m_s")}
        data[name]["axis_turn_deg"] = turn
        if after is not None:
            data[name]["axis_turn_after_event_deg"] = after
    return "\n".join(lines), data


def _options(out_dir: Path, quick: bool) -> tuple[str, dict]:
    res = options_experiment(duration=15.0 if quick else 25.0)
    plot_paths(res["runs"], out_dir / "swim_fig10_options.png", "two layers from a horizontal start")
    plot_speed(res["runs"], out_dir / "swim_fig10_speed.png", "two layers: speed")
    preset = options_experiment(duration=15.0 if quick else 25.0, trim=None)
    lines = ["| run | T_tot [mN] | speed at 2 s [mm/s] | mean speed [mm/s] | displacement [m] | heading change [deg] "
             "| thrust-axis turn [deg] |", "|---|---|---|---|---|---|---|"]
    for name, s in res["summary"].items():
        n = name.split()[-1]
        tt = 1e3 * sum(t * k.count("1") for t, k in zip(s["layer_mean_thrust_N"], n.split(",")))
        s["axis_turn_deg"] = axis_turn_deg(res["runs"][name])
        lines.append(f"| {name} | {tt:.0f} | {1e3 * s['speed_at_2s_m_s']:.1f} | {1e3 * s['mean_speed_m_s']:.1f} | "
                     f"{s['displacement_m']:.2f} | "
                     f"{s['heading_change_deg']:.1f} | {s['axis_turn_deg']:.1f} |")
    data = {"option1": res["option1"], "option2": res["option2"], "speed_gain": res["speed_gain"],
            "early_speed_gain": res["early_speed_gain"],
            "displacement_gain": res["displacement_gain"], "speed_gain_preset_trim": preset["speed_gain"],
            "summary": res["summary"]}
    return "\n".join(lines), data


def reproduce_section(out_dir: Path, quick: bool) -> Section:
    """The swimming section of ``featherstar reproduce``: figures in ``out_dir``, text and numbers."""
    out_dir = Path(out_dir)
    t_rod, d_rod = _rod(out_dir, quick)
    exact = d_rod["findings"]["exact root"]
    exact_speeds = [v for k, v in d_rod["speeds_m_s"].items() if k.startswith("exact root")]
    lo_speed, hi_speed = 1e3 * min(exact_speeds), 1e3 * max(exact_speeds)
    t_ring, d_ring = _ring(out_dir, quick)
    t_opt, d_opt = _options(out_dir, quick)
    md = f"""
6-DOF model (`docs/swim.md`): Fossen-form body with the preset's estimated hydrodynamics, each
feather's stroke-mean thrust from the feather simulator along its direction, and quasi-steady
face-on drag and added mass of every attached feather. All numbers are ours; the source's are
in brackets.

### Rod: optimised vs baseline feathers, controllers 1-3

Two layers, all twelve feathers, sliding down a rod in a {ROD_TANK[2]:g} m deep tank (our
choice) until the floor or {d_rod['duration_s']:g} s. Controller 3 is the weakest of the design
study's twelve controllers for the 120 x 40 mm feather: {d_rod['controller3']} s (the source does
not give it). ![rod](swim_rod_speeds.png)

{t_rod}

With quasi-steady feather drag, speeds are {lo_speed:.0f}-{hi_speed:.0f} mm/s against the source's 5-20 mm/s: our body
and feather drag are estimates and the rod's friction is not modelled. The "flapping drag"
column adds the cross term of the stream with each feather's own flapping (linear damping
2 c A l / T per feather, `docs/swim.md`): speeds fall into the source's range, but the ranking
of controllers changes (slow strokes flap less and so lose less), so neither model reproduces
every finding; we keep quasi-steady drag as the default and show both. Speed grows as the square root of thrust here (quadratic
drag), which compresses differences: controller 3's thrust is
{100 * d_rod['findings']['exact root']['c3_thrust_vs_c1']:.0f} % of controller 1's. The optimised
feather is faster with controllers 1 and 2 ({100 * exact['opt_over_base_c1']:+.0f} %,
{100 * exact['opt_over_base_c2']:+.0f} %; the source: over +60 %); controller 2 is
{100 * exact['c2_vs_c1']:+.0f} % against controller 1 (the source: about -10 %), its thrust per
feather being {100 * exact['c2_thrust_vs_c1']:.0f} % of controller 1's in the feather simulator; the servo
model narrows the gap between controllers, as the source's remark on controller 1 (the servo lags
the commanded 40 deg) suggests.

### Single ring (Figure 9): fixed configurations and detachments

Horizontal start, attitude-neutral trim. ![fixed](swim_fig9_fixed.png) ![detach](swim_fig9_detach.png)

{t_ring}

[Source: symmetric configurations, or thrust through the centre, swim straight; asymmetric ones
in arcs; detaching mid-run changes heading with the same controller.] Reproduced in part:
111111 goes straight and 011011 (opposite pair removed, thrust through the centre) nearly so
(its thrust axis turns {d_ring['011011']['axis_turn_deg']:.0f} deg as it sinks: shedding
polypropylene, lighter than water, leaves it 0.4 g heavy); the asymmetric 110011 and 010101 swim
loops (110011 turns {d_ring['110011']['heading_change_deg']:.0f} deg about the vertical, 010101
loops in a vertical plane); shedding mid-run turns a straight robot with the same controller, and
shedding an opposite pair keeps it nearly straight (thrust-axis turns after the event in
brackets). Not as in the source's top views: much of the turning is in the vertical plane
(compare the heading, i.e. yaw, and thrust-axis columns): with the neutral trim the side that
lost a feather is heavy (its lift (rho_w - rho_s) V g went with it) and rolls towards the bottom,
so the gap's thrust torque pitches the robot. The real robot's trim, and so the plane of its
arcs, is not known.

### Two layers from a horizontal start: option 1 (eq. 9) vs option 2 (eq. 8, [1, -1, -1])

![options](swim_fig10_options.png)

{t_opt}

[Source: option 2 over 60 % faster; option 1 accelerates less.] Here option 2's mean speed
differs from option 1's by {100 * d_opt['speed_gain']:+.0f} % ({100 * d_opt['speed_gain_preset_trim']:+.0f} % with the
preset's centre of buoyancy, which pitches a horizontal robot up); 2 s after the start, while
accelerating, by {100 * d_opt['early_speed_gain']:+.0f} %. Not reproduced: in this model
every feather brings its own drag with its thrust (face-on drag of the feathers dominates the
body's), so steady speed hardly depends on how many feathers push. Option 1's thrust axis turns
by {d_opt['summary'][list(d_opt['summary'])[1]]['axis_turn_deg']:.0f} deg; option 2's
({d_opt['summary'][list(d_opt['summary'])[2]]['axis_turn_deg']:.0f} deg) is the slow pitch-down of
a symmetric robot made 0.36 g heavy by its two shed feathers. The source's gain suggests that in
the real robot the body's drag dominated, or that option 1 lost speed to its turning.
"""
    return Section(title="Swimming: rod, single ring and two-layer experiments", markdown=md,
                   data={"rod": d_rod, "ring": d_ring, "options": d_opt})
