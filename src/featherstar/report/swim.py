"""Report section: the source's swimming experiments (rod, single ring, two-layer options)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from featherstar.report.section import Section
from featherstar.swim.experiments import (CONTROLLERS, FEATHERS, FIG9_STARTS, ROD_TANK, SPREAD_RUNS, UNCERTAIN,
                                          controller3, options_experiment, ring_experiment, rod_experiment,
                                          rod_spread)
from featherstar.swim.figures import plot_3d, plot_bars, plot_paths, plot_speed
from featherstar.swim.simulate import summary


#: Nominal rod series: name -> (servo, feather drag, feathers).
SERIES = {"coupled, servo on": (True, "quasi-steady", "flexible"), "stream, servo on": (True, "stream", "tables"),
          "exact root": (False, "quasi-steady", "tables"), "servo on": (True, "quasi-steady", "tables"),
          "flapping drag": (False, "flapping", "tables")}
#: The coupled and stream models' nominal series: the findings' first columns.
COUPLED = "coupled, servo on"
STREAM = "stream, servo on"
#: Seeded series (servo on, what the model is unsure of varied): name -> feather drag model.
SPREAD_SERIES = {"servo on, seeded": "quasi-steady", "flapping drag, servo on, seeded": "flapping"}


def _rod(out_dir: Path, quick: bool, model=None) -> tuple[str, dict]:
    duration = 30.0 if quick else 60.0
    res = {name: rod_experiment(servo, duration, drag, model, feathers)
           for name, (servo, drag, feathers) in SERIES.items()}
    runs = 2 if quick else SPREAD_RUNS        # quick (tests): two seeded runs show the machinery
    spread = {name: rod_spread(duration, drag, runs=runs, model=model) for name, drag in SPREAD_SERIES.items()}
    ctrls = list(CONTROLLERS) + ["controller 3"]
    labels = [f"{f.split()[0]}\n{c}" for f in FEATHERS for c in ctrls]
    bars = {name: [1e3 * r[(f, c)]["mean_m_s"] for f in FEATHERS for c in ctrls] for name, r in spread.items()}
    errs = {name: [1e3 * r[(f, c)]["std_m_s"] for f in FEATHERS for c in ctrls] for name, r in spread.items()}
    plot_bars(labels, bars, out_dir / "swim_rod_speeds.png",
              f"single ring on the rod: mean downward speed, mean and std of {runs} seeded runs", errs)
    lines = ["| feather | controller [rise, fall, hold] s | thrust/feather [mN] (remaining drift), exact / servo | "
             + " | ".join(f"speed, {n} [mm/s]" for n in SERIES) + " | "
             + " | ".join(f"{n} [mm/s]" for n in SPREAD_SERIES) + " |",
             "|---|---|---|" + "---|" * (len(SERIES) + len(SPREAD_SERIES))]
    for f in FEATHERS:
        for c in ctrls:
            a, b = res["exact root"][(f, c)], res["servo on"][(f, c)]
            lines.append(f"| {f} | {c} {a['controller']} | {1e3 * a['feather_thrust_N']:.2f} "
                         f"({100 * a['remaining_drift']:.2f} %) / {1e3 * b['feather_thrust_N']:.2f} "
                         f"({100 * b['remaining_drift']:.2f} %) | "
                         + " | ".join(f"{1e3 * res[n][(f, c)]['speed_m_s']:.1f}" for n in SERIES) + " | "
                         + " | ".join(f"{1e3 * spread[n][(f, c)]['mean_m_s']:.1f} +- "
                                      f"{1e3 * spread[n][(f, c)]['std_m_s']:.1f}" for n in SPREAD_SERIES) + " |")
    o, bkey = list(FEATHERS)
    findings = {}
    means = {n: {k: {"speed_m_s": v["mean_m_s"], "feather_thrust_N": res["servo on"][k]["feather_thrust_N"]}
                 for k, v in r.items() if k != "draws"} for n, r in spread.items()}
    for name, r in list(res.items()) + list(means.items()):
        findings[name] = {
            "opt_over_base_c1": r[(o, "controller 1")]["speed_m_s"] / r[(bkey, "controller 1")]["speed_m_s"] - 1,
            "opt_over_base_c2": r[(o, "controller 2")]["speed_m_s"] / r[(bkey, "controller 2")]["speed_m_s"] - 1,
            "c2_vs_c1": r[(o, "controller 2")]["speed_m_s"] / r[(o, "controller 1")]["speed_m_s"] - 1,
            "c3_vs_c1": r[(o, "controller 3")]["speed_m_s"] / r[(o, "controller 1")]["speed_m_s"] - 1,
            "c3_thrust_vs_c1": r[(o, "controller 3")]["feather_thrust_N"] / r[(o, "controller 1")]["feather_thrust_N"],
            "c2_thrust_vs_c1": r[(o, "controller 2")]["feather_thrust_N"] / r[(o, "controller 1")]["feather_thrust_N"],
        }
    cols = list(SERIES) + list(SPREAD_SERIES)
    rows = ["| finding (source) | " + " | ".join(cols) + " |", "|---|" + "---|" * len(cols)]
    for key, text in (("opt_over_base_c1", "optimised vs baseline, controller 1 (> +60 %)"),
                      ("opt_over_base_c2", "optimised vs baseline, controller 2 (> +60 %)"),
                      ("c2_vs_c1", "controller 2 vs 1, optimised (about -10 %)"),
                      ("c3_vs_c1", "controller 3 vs 1, optimised (almost no thrust)")):
        rows.append(f"| {text} | " + " | ".join(f"{100 * findings[n][key]:+.0f} %" for n in cols) + " |")
    text = "\n".join(lines) + "\n\n" + "\n".join(rows)
    data = {"speeds_m_s": {f"{n} | {f} | {c}": v["speed_m_s"] for n in res for (f, c), v in res[n].items()},
            "spread": {n: {("draws" if k == "draws" else f"{k[0]} | {k[1]}"): v for k, v in r.items()}
                       for n, r in spread.items()},
            "findings": findings, "controller3": list(controller3(False)), "tank_m": list(ROD_TANK),
            "duration_s": duration, "spread_runs": runs, "remaining_drift": {f"{n} | {f} | {c}": v["remaining_drift"]
                                                        for n in res for (f, c), v in res[n].items()}}
    return text, data


def axis_turn_deg(ds, since_s: float = 0.0) -> float:
    """Angle [deg] between the thrust axis at ``since_s`` and at the end of a run: the turn in any
    plane (heading, the yaw, misses turns in the vertical plane)."""
    a = ds["thrust_axis"].values
    k = min(int(np.searchsorted(ds["time"].values, since_s)), len(a) - 1)
    return float(np.degrees(np.arccos(np.clip(a[-1] @ a[k], -1.0, 1.0))))


def _fmt(v, unit: str = "") -> str:
    return "undefined" if v is None else f"{v:.1f}{unit}"


def _ring_rows(runs: dict, lines: list[str], data: dict) -> None:
    for name, ds in runs.items():
        s = summary(ds)
        p = s["final_position_m"]
        t_ev = float(ds["event_time"].values[0]) if ds.sizes["event"] else 0.0
        turn = axis_turn_deg(ds)
        after = axis_turn_deg(ds, t_ev) if ds.sizes["event"] else None
        k = int(np.searchsorted(ds["time"].values, t_ev))
        before = summary(ds.isel(time=slice(0, max(k, 2)))) if ds.sizes["event"] else None
        lines.append(f"| {name} | {_fmt(s['heading_change_deg'])} | {_fmt(s['vertical_turn_deg'])} | "
                     f"{s['total_turn_deg']:.1f} | {s['yaw_turn_deg']:.1f} | {turn:.1f}"
                     + (f" ({after:.1f})" if after is not None else "") + f" | {p[1]:.2f} | {p[2]:.2f} | "
                     f"{1e3 * s['mean_speed_m_s']:.1f} |")
        data[name] = {k: s[k] for k in ("heading_change_deg", "heading_undefined_reason", "vertical_turn_deg",
                                        "total_turn_deg", "yaw_turn_deg", "final_position_m", "mean_speed_m_s")}
        data[name]["axis_turn_deg"] = turn
        if after is not None and before is not None:  # both are there when the run has an event
            data[name]["axis_turn_after_event_deg"] = after
            data[name]["total_turn_before_event_deg"] = before["total_turn_deg"]
            data[name]["total_turn_after_event_deg"] = s["total_turn_deg"] - before["total_turn_deg"]


RING_HEADER = ["| run | heading change [deg] | vertical turn [deg] | total 3-D turn [deg] | yaw [deg] "
               "| thrust-axis turn [deg] (after the event) | lateral offset y [m] | vertical offset z [m] "
               "| mean speed [mm/s] |", "|---|---|---|---|---|---|---|---|---|"]


def _ring(out_dir: Path, quick: bool, model=None) -> tuple[str, dict]:
    duration = 15.0 if quick else 25.0
    fixed, detach = ring_experiment(duration, model=model)
    _, detach_signed = ring_experiment(duration, signed=True, model=model)
    detach_signed = {k + " (signed)": v for k, v in detach_signed.items()}
    plot_paths(fixed, out_dir / "swim_fig9_fixed.png", "single ring, fixed configurations")
    plot_paths(detach, out_dir / "swim_fig9_detach.png", "single ring, eq. 8 detachments mid-run (x: event)")
    plot_paths(detach_signed, out_dir / "swim_fig9_detach_signed.png",
               "single ring, eq. 8 (signed reading) detachments mid-run")
    plot_speed(detach, out_dir / "swim_fig9_speed.png", "single ring, detachment runs")
    plot_3d(fixed, out_dir / "swim_fig9_fixed_3d.png", "single ring, fixed configurations")
    plot_3d(detach, out_dir / "swim_fig9_detach_3d.png", "single ring, eq. 8 detachments")
    lines = list(RING_HEADER)
    data: dict[str, dict] = {}
    _ring_rows(fixed, lines, data)
    _ring_rows(detach, lines, data)
    lines_s = list(RING_HEADER)
    _ring_rows(detach_signed, lines_s, data)
    return "\n".join(lines) + "\n\nThe same with eq. 8's signed reading:\n\n" + "\n".join(lines_s), data


def _options(out_dir: Path, quick: bool, model=None) -> tuple[str, dict]:
    res = options_experiment(duration=15.0 if quick else 25.0, model=model)
    plot_paths(res["runs"], out_dir / "swim_fig10_options.png", "two layers from a horizontal start")
    plot_3d(res["runs"], out_dir / "swim_fig10_options_3d.png", "two layers from a horizontal start")
    plot_speed(res["runs"], out_dir / "swim_fig10_speed.png", "two layers: speed")
    preset = options_experiment(duration=15.0 if quick else 25.0, trim=None, model=model)
    lines = ["| run | T_tot [mN] | speed at 2 s [mm/s] | mean speed [mm/s] | displacement [m] | heading change [deg] "
             "| thrust-axis turn [deg] |", "|---|---|---|---|---|---|---|"]
    for name, s in res["summary"].items():
        n = name.split()[-1]
        tt = 1e3 * sum(t * k.count("1") for t, k in zip(s["layer_mean_thrust_N"], n.split(",")))
        s["axis_turn_deg"] = axis_turn_deg(res["runs"][name])
        lines.append(f"| {name} | {tt:.0f} | {1e3 * s['speed_at_2s_m_s']:.1f} | {1e3 * s['mean_speed_m_s']:.1f} | "
                     f"{s['displacement_m']:.2f} | "
                     f"{_fmt(s['heading_change_deg'])} | {s['axis_turn_deg']:.1f} |")
    data = {"option1": res["option1"], "option2": res["option2"], "speed_gain": res["speed_gain"],
            "early_speed_gain": res["early_speed_gain"],
            "displacement_gain": res["displacement_gain"], "speed_gain_preset_trim": preset["speed_gain"],
            "summary": res["summary"]}
    return "\n".join(lines), data


def _stream_runs(quick: bool, model=None) -> tuple[dict, dict]:
    """The single-ring and two-layer runs under the stream model: (ring data, options data) in
    the forms of ``_ring`` and ``_options``."""
    duration = 15.0 if quick else 25.0
    fixed, detach = ring_experiment(duration, model=model, feather_drag="stream")
    ring: dict[str, dict] = {}
    _ring_rows(fixed, [], ring)
    _ring_rows(detach, [], ring)
    res = options_experiment(duration=duration, model=model, feather_drag="stream")
    opt = {k: res[k] for k in ("option1", "option2", "speed_gain", "early_speed_gain", "displacement_gain")}
    opt["mean_speeds_m_s"] = {k: v["mean_speed_m_s"] for k, v in res["summary"].items()}
    return ring, opt


def _coupled_runs(quick: bool, model=None) -> tuple[dict, dict]:
    """The single-ring and two-layer runs under the coupled model (free swimming, servo on): (ring
    data, options data) in the forms of ``_ring`` and ``_options``."""
    duration = 15.0 if quick else 25.0
    fixed, detach = ring_experiment(duration, model=model, feathers="flexible", servo=True)
    ring: dict[str, dict] = {}
    _ring_rows(fixed, [], ring)
    _ring_rows(detach, [], ring)
    res = options_experiment(duration=duration, model=model, feathers="flexible", servo=True)
    opt = {k: res[k] for k in ("option1", "option2", "speed_gain", "early_speed_gain", "displacement_gain")}
    opt["mean_speeds_m_s"] = {k: v["mean_speed_m_s"] for k, v in res["summary"].items()}
    opt["final_position_m"] = {k: v["final_position_m"] for k, v in res["summary"].items()}
    return ring, opt


def _option_key(opt: dict, k: int) -> str:
    """The mean-speed key of option ``k`` (1 or 2) in an options experiment's data."""
    return next(name for name in opt["mean_speeds_m_s"] if name.startswith(f"option {k} "))


def _servo_reach_deg(model=None) -> float:
    """Largest root angle [deg] of the 120 x 40 mm feather with controller 1 through the servo model
    (``model``: a model file or None)."""
    from featherstar.feather import FeatherParams, SimulationOptions, simulate
    from featherstar.stroke import ServoModel, Stroke

    feather, opts = FeatherParams(width=0.040, length=0.120), SimulationOptions(cycles=3, servo=ServoModel())
    if model is not None:
        feather, opts = model.apply_feather(feather), model.apply_options(opts)
    ds = simulate(feather, Stroke.from_deg(*CONTROLLERS["controller 1"]), opts)
    return float(np.degrees(ds["root_angle"].values.max()))


def _findings(d_rod: dict, d_ring: dict, d_opt: dict, reach_deg: float, d_ring_stream: dict,
              d_opt_stream: dict, d_ring_coupled: dict, d_opt_coupled: dict) -> tuple[str, list[dict]]:
    """The source's findings, one row each, under the coupled model (flexible chains riding the
    body), the stream model (both nominal, servo on) and the still-water tables (seeded means,
    servo on): (markdown table, rows)."""
    speeds = [1e3 * v["mean_m_s"] for k, v in d_rod["spread"]["servo on, seeded"].items() if k != "draws"]
    tables = _finding_rows(d_rod["findings"]["servo on, seeded"], speeds, d_ring, d_opt, reach_deg, "seeded means")

    def nominal(series):
        return [1e3 * v for k, v in d_rod["speeds_m_s"].items() if k.startswith(series + " |")]

    coupled = _finding_rows(d_rod["findings"][COUPLED], nominal(COUPLED), d_ring_coupled, d_opt_coupled, reach_deg,
                            "nominal runs")
    stream = _finding_rows(d_rod["findings"][STREAM], nominal(STREAM), d_ring_stream, d_opt_stream, reach_deg,
                           "nominal runs")
    out, lines = [], ["| finding (source) | section | coupled model | holds | physical reason if not (coupled) | "
                      "stream model | holds | still-water tables | holds | physical reason if not (tables) |",
                      "|---|---|---|---|---|---|---|---|---|---|"]

    def verdict(h):
        return "n/a" if h is None else ("holds" if h else "does not hold")

    why_coupled = _coupled_reasons(d_ring_coupled, d_opt_coupled)
    for (text, sec, ours_c, holds_c, why_c), (_, _, ours_s, holds_s, _), (_, _, ours, holds, why) in zip(
            coupled, stream, tables):
        holds = bool(holds)
        why_c = why_coupled.get(text, why_c)
        out.append({"finding": text, "section": sec, "coupled_result": ours_c,
                    "coupled_holds": None if holds_c is None else bool(holds_c),
                    "coupled_reason": None if holds_c else why_c, "stream_result": ours_s,
                    "stream_holds": bool(holds_s), "result": ours, "holds": holds, "reason": None if holds else why})
        lines.append(f"| {text} | {sec} | {ours_c} | {verdict(holds_c)} | {'' if holds_c else why_c} | {ours_s} | "
                     f"{verdict(holds_s)} | {ours} | {verdict(holds)} | {'' if holds else why} |")
    return "\n".join(lines), out


def _coupled_reasons(d_ring: dict, d_opt: dict) -> dict[str, str]:
    """What keeps each finding from holding under the coupled model, where that differs from the
    tables' reason (finding text -> reason), with the runs' own numbers."""
    eq8 = {k: v for k, v in d_ring.items() if k.startswith("(") and "(signed)" not in k}
    worst: dict = max(eq8.values(), key=lambda v: v.get("total_turn_before_event_deg", 0.0), default={})
    o1 = _option_key(d_opt, 1)
    sink = d_opt.get("final_position_m", {}).get(o1, [0.0, 0.0, 0.0])[2]
    start = next((k.split()[-1] for k in d_opt["mean_speeds_m_s"] if k.startswith("start ")), "")
    shed = start.count("1") - str(d_opt["option1"]).count("1")
    return {
        "optimised 120 x 40 beats the 192 x 25 baseline by > 60 % in speed, controllers 1 and 2":
            "the wider optimised feather's added mass (1.6 times the baseline's) makes the light body surge more "
            "within each stroke, and the chains meet water moving with the surge",
        "controller 2 about 10 % slower than controller 1":
            "the surge costs the fast 0.1 s power stroke most; controller 2's slow return surges less",
        "speeds 5-20 mm/s":
            "each design's zero-thrust speed in the stream bounds the speed; body and feather drag are estimates",
        "symmetric rings, or thrust through the centre, swim straight":
            "under gravity the lighter-than-water feathers' net weight has a component across each feather that "
            "helps the strokes on one side of the axis and opposes the other's, which pitches a horizontal ring "
            "(without gravity a symmetric ring swims straight: tests/swim/test_swim_flexible_free.py)",
        "detaching mid-run (eq. 8's pick) changes the heading with the same controller":
            f"the runs from an asymmetric start already turn before the event (up to "
            f"{worst.get('total_turn_before_event_deg', 0.0):.0f} deg before, "
            f"{worst.get('total_turn_after_event_deg', 0.0):.0f} deg after), so 'twice as much as before' fails",
        "option 2 (eq. 8 [1, -1, -1]) over 60 % faster than option 1 (eq. 9)":
            f"option 1 sheds {shed} lighter-than-water feathers and sinks ({sink:+.2f} m in z over the run): its "
            "mean speed is mostly the sink",
        "option 1 accelerates less": "option 1 sinks from the start (previous row), which its speed counts",
    }


def _finding_rows(f: dict, speeds: list[float], d_ring: dict | None, d_opt: dict | None, reach_deg: float,
                  runs: str) -> list[tuple]:
    """(finding, section, result, holds, reason) of each finding for one model's rod findings ``f``,
    rod speeds [mm/s], ring and options data (None: the model does not swim free; those rows get
    holds None)."""
    rows = _rod_rows(f, speeds, reach_deg, runs)
    free = _free_rows(d_ring, d_opt) if d_ring is not None and d_opt is not None else [
        (text, sec, "not simulated (free swimming is not coupled in this version)", None, "")
        for text, sec in FREE_FINDINGS]
    return rows + free


#: The findings of free swimming (Fig. 9 and 10), in the table's order.
FREE_FINDINGS = [("symmetric rings, or thrust through the centre, swim straight", "Fig. 9"),
                 ("asymmetric rings swim in arcs", "Fig. 9"),
                 ("detaching mid-run (eq. 8's pick) changes the heading with the same controller", "Fig. 9 (e)-(h)"),
                 ("option 2 (eq. 8 [1, -1, -1]) over 60 % faster than option 1 (eq. 9)", "Fig. 10"),
                 ("option 1 accelerates less", "Fig. 10")]


def _rod_rows(f: dict, speeds: list[float], reach_deg: float, runs: str) -> list[tuple]:
    """The rod's findings (Fig. 8) of one model's rod findings ``f`` and speeds [mm/s]."""
    q = "quadratic drag makes speed grow as the square root of thrust, which compresses thrust differences"
    return [
        ("optimised 120 x 40 beats the 192 x 25 baseline by > 60 % in speed, controllers 1 and 2", "Fig. 8, rod",
         f"{100 * f['opt_over_base_c1']:+.0f} % (c1), {100 * f['opt_over_base_c2']:+.0f} % (c2), {runs}, "
         "servo on",
         f["opt_over_base_c1"] > 0.6 and f["opt_over_base_c2"] > 0.6,
         "the feather simulator's thrust ratio is smaller than the source's, and " + q),
        ("controller 2 about 10 % slower than controller 1", "Fig. 8, rod",
         f"{100 * f['c2_vs_c1']:+.0f} % (holds if -20 % to 0 %)", -0.2 <= f["c2_vs_c1"] <= 0.0,
         f"controller 2's thrust per feather is {100 * f['c2_thrust_vs_c1']:.0f} % of controller 1's in the "
         "feather simulator (the long hold and slow return give less impulse per period)"),
        ("controller 3 gives almost no thrust", "Fig. 8, rod",
         f"thrust {100 * f['c3_thrust_vs_c1']:.0f} % of controller 1's (holds if < 25 %)", f["c3_thrust_vs_c1"] < 0.25,
         "controller 3 is our choice (the grid's weakest); the source does not give it"),
        ("with controller 1 the servo does not reach the commanded 40 deg", "Fig. 8 / part C",
         f"largest root angle {reach_deg:.1f} deg through the servo model", reach_deg < 39.5,
         "the servo model's no-load speed (0.17 s / 60 deg) covers 40 deg in the 0.1 s rise"),
        ("speeds 5-20 mm/s", "Fig. 8-10", f"{min(speeds):.1f}-{max(speeds):.1f} mm/s on the rod ({runs})",
         min(speeds) >= 5.0 and max(speeds) <= 20.0,
         "body and feather drag are estimates; the flapping cross term (column 'flapping drag') brings speeds "
         "into the range but changes the ranking of controllers"),
    ]


def _free_rows(d_ring: dict, d_opt: dict) -> list[tuple]:
    """The free-swimming findings (Fig. 9 and 10) of one model's ring and options data."""
    fixed_turn = {c: d_ring[c]["total_turn_deg"] for c in ("111111", "011011", "110011", "010101")}
    eq8 = {k: v for k, v in d_ring.items() if k.startswith("(") and "(signed)" not in k}
    turned = [k for k, v in eq8.items() if v.get("total_turn_after_event_deg", 0.0) > 2 * max(
        v.get("total_turn_before_event_deg", 0.0), 1.0)]
    return [
        ("symmetric rings, or thrust through the centre, swim straight", "Fig. 9",
         f"total 3-D turn 111111 {fixed_turn['111111']:.1f} deg, 011011 {fixed_turn['011011']:.1f} deg "
         "(holds if each < 10 deg)", fixed_turn["111111"] < 10 and fixed_turn["011011"] < 10,
         "011011 is 0.4 g heavy after shedding two lighter-than-water feathers and pitches slowly as it sinks"),
        ("asymmetric rings swim in arcs", "Fig. 9",
         f"total 3-D turn 110011 {fixed_turn['110011']:.0f} deg, 010101 {fixed_turn['010101']:.0f} deg "
         "(holds if each > 30 deg)",
         fixed_turn["110011"] > 30 and fixed_turn["010101"] > 30,
         "much of the turning is vertical: the side that lost a feather is heavy and rolls down"),
        ("detaching mid-run (eq. 8's pick) changes the heading with the same controller", "Fig. 9 (e)-(h)",
         f"{len(turned)} of {len(eq8)} eq. 8 runs (magnitude reading) turn after the event more than twice as "
         "much as before (holds if all)",
         len(turned) == len(eq8),
         "a pick that sheds nothing (already optimal) or keeps the ring balanced does not turn"),
        ("option 2 (eq. 8 [1, -1, -1]) over 60 % faster than option 1 (eq. 9)", "Fig. 10",
         f"{100 * d_opt['speed_gain']:+.0f} % mean speed", d_opt["speed_gain"] > 0.6,
         "each feather brings its own face-on drag with its thrust, so steady speed hardly depends on how many push"),
        ("option 1 accelerates less", "Fig. 10", f"option 2 {100 * d_opt['early_speed_gain']:+.0f} % at 2 s",
         d_opt["early_speed_gain"] > 0.0, "option 1 keeps more feathers' added mass for its thrust"),
    ]


def reproduce_section(out_dir: Path, quick: bool, model=None) -> Section:
    """The swimming section of ``featherstar reproduce``: figures in ``out_dir``, text and numbers;
    ``model`` (featherstar.model.Model or None): the feathers' and the body's model file."""
    out_dir = Path(out_dir)
    t_rod, d_rod = _rod(out_dir, quick, model)
    exact = d_rod["findings"]["exact root"]
    coupled = d_rod["findings"][COUPLED]
    coupled_speeds = [1e3 * v for k, v in d_rod["speeds_m_s"].items() if k.startswith(COUPLED + " |")]
    coupled_lo, coupled_hi = min(coupled_speeds), max(coupled_speeds)
    exact_speeds = [v for k, v in d_rod["speeds_m_s"].items() if k.startswith("exact root")]
    lo_speed, hi_speed = 1e3 * min(exact_speeds), 1e3 * max(exact_speeds)
    t_ring, d_ring = _ring(out_dir, quick, model)
    t_opt, d_opt = _options(out_dir, quick, model)
    d_ring_stream, d_opt_stream = _stream_runs(quick, model)
    d_ring_coupled, d_opt_coupled = _coupled_runs(quick, model)
    t_find, d_find = _findings(d_rod, d_ring, d_opt, _servo_reach_deg(model), d_ring_stream, d_opt_stream,
                               d_ring_coupled, d_opt_coupled)
    draws = d_rod["spread"]["servo on, seeded"]["draws"]
    md = f"""
Three feather models (`docs/swim.md`), on a Fossen-form body with the preset's estimated
hydrodynamics. The **coupled model** (`--feathers flexible`, first column): every feather is the
flexible chain of `featherstar feather`, riding the body and integrated with it; its loads come
from its velocity relative to the water and it feels the body's acceleration, and its root force
drives the body, on the rod and swimming free (each feather its own chain on the 6-DOF body).
The **stream model** (`--feather-drag stream`) reads each feather's
stroke-mean thrust from the chain flapping in a steady stream of the body's speed (the
thrust-speed tables of `featherstar feather curve`, 16 speeds from -50 to 100 mm/s); the
**still-water tables** (the default) take each feather's stroke-mean thrust in still water and
add a quasi-steady face-on drag at the body's speed. All numbers are ours; the source's are in
brackets.

### Findings, one by one (corrected set-ups)

{t_find}

The coupled and stream models' results come from nominal runs (servo on); the tables' from the
seeded means. On the rod the coupled body surges within every stroke (its speed swings by about
as much as its mean: the feathers' added mass, 0.15 kg each, is as large as the body's), and the
chains meet water that moves with the surge; so the coupled speeds fall below the stream
model's, which balances the stroke-mean thrust at the mean speed. What keeps the rod findings
from holding under the coupled model: the surge costs a fast, strong stroke most (the 0.1 s
power stroke's impulse goes into moving the body; controller 2's slow return surges less, so it
swims {100 * coupled['c2_vs_c1']:+.0f} % against controller 1), and the wider optimised feather
most (its added mass is 1.6 times the baseline's, {100 * coupled['opt_over_base_c1']:+.0f} % with
controller 1); the speeds ({coupled_lo:.1f}-{coupled_hi:.1f} mm/s) are bounded by each design's
zero-thrust speed in the stream, not by its still-water thrust. Both rest on the strip-theory
added mass of a flexible feather and the body's estimated heave added mass.

Swimming free under the coupled model (two layers, horizontal start, {d_opt_coupled['option1']} vs
{d_opt_coupled['option2']}): option 1 {1e3 * d_opt_coupled['mean_speeds_m_s'][_option_key(d_opt_coupled, 1)]:.1f} mm/s,
option 2 {1e3 * d_opt_coupled['mean_speeds_m_s'][_option_key(d_opt_coupled, 2)]:.1f} mm/s
({100 * d_opt_coupled['speed_gain']:+.0f} %; still-water tables {100 * d_opt['speed_gain']:+.0f} %, stream model
{100 * d_opt_stream['speed_gain']:+.0f} %).

Criteria for "holds" are in the result column where the source's wording is loose. No default
was tuned to match. Where a finding holds under other plausible feather parameters, the
calibration section's findings search says so (parameter sets under which each finding holds,
rod swims included).

### Rod (Figure 8): optimised vs baseline feathers, controllers 1-3

A **single ring**, as the source ran it: a one-layer robot (the paper robot's layer 1) with the
preset's body values, i.e. trimmed neutrally buoyant with its own six feathers, as the source's
robot was; not the two-layer robot with layer 2's feathers absent, which would be 1.1 g heavy
(a quarter of controller 1's thrust on the rod) and pitch when horizontal, an artefact of the
set-up (`featherstar.swim.experiments`). Sliding down a rod in a
{ROD_TANK[2]:g} m deep tank (our choice) until the floor or {d_rod['duration_s']:g} s.
Controller 3 is the weakest of the design study's twelve controllers for the 120 x 40 mm
feather: {d_rod['controller3']} s (the source does not give it). The bars are the mean and
standard deviation of {d_rod['spread_runs']} seeded runs with the servo model on, each drawing what the
model is unsure of (ours; the source's repetitions varied in what the robot could not control):
servo speed x U{UNCERTAIN['servo_speed_scale']}, feather drag x U{UNCERTAIN['feather_drag_scale']}, body
drag x U{UNCERTAIN['body_drag_scale']}, start tilt N(0, {UNCERTAIN['start_tilt_deg']:g} deg); draws:
{", ".join(f"({d['servo_speed_scale']:.2f}, {d['feather_drag_scale']:.2f}, {d['body_drag_scale']:.2f}, "
           f"{d['start_tilt_deg']:+.1f} deg)" for d in draws)}. The first five speed columns are single
nominal runs (the first: the coupled model, the second: the stream model). Thrust per feather
is given with its estimated remaining drift after the source's 10 cycles
(`featherstar.feather.periodic`; above 0.5 % the run is flagged not periodic).
![rod](swim_rod_speeds.png)

{t_rod}

With quasi-steady feather drag, speeds are {lo_speed:.0f}-{hi_speed:.0f} mm/s against the source's 5-20 mm/s: our body
and feather drag are estimates and the rod's friction is not modelled. The "flapping drag"
column adds the cross term of the stream with each feather's own flapping (linear damping
2 c A l / T per feather, `docs/swim.md`): speeds fall into the source's range, but the ranking
of controllers changes (slow strokes flap less and so lose less), so neither model reproduces
every finding; we keep quasi-steady drag as the default and show both. Speed grows as the square root of \
thrust here (quadratic
drag), which compresses differences: controller 3's thrust is
{100 * d_rod['findings']['exact root']['c3_thrust_vs_c1']:.0f} % of controller 1's. The optimised
feather is faster with controllers 1 and 2 ({100 * exact['opt_over_base_c1']:+.0f} %,
{100 * exact['opt_over_base_c2']:+.0f} %; the source: over +60 %); controller 2 is
{100 * exact['c2_vs_c1']:+.0f} % against controller 1 (the source: about -10 %), its thrust per
feather being {100 * exact['c2_thrust_vs_c1']:.0f} % of controller 1's in the feather simulator; the servo
model narrows the gap between controllers, as the source's remark on controller 1 (the servo lags
the commanded 40 deg) suggests.

### Single ring (Figure 9): fixed configurations and eq. 8's detachments

Horizontal start, attitude-neutral trim, the single ring as on the rod. The detachment runs use
the source's four weight sets [k_T, k_roll, k_pitch] = [0, 0, 1], [0, 0.1, -1], [0, -0.1, 1],
[0, 1, 0] (panels (e)-(h)); eq. 8 picks the feathers to shed (its default magnitude reading,
and below its signed reading) from the full ring and from one asymmetric ring, slot 1 lost
({", ".join(FIG9_STARTS)}; the source's starts are not given), and the run sheds exactly those
at 0.4 x the duration. Headings are of the horizontal direction of travel ("undefined" when the
run never moves horizontally), the vertical turn is the change of the climb angle and the total
turn the angle swept by the 3-D direction of travel (`docs/swim.md`); yaw is the body's rotation
about the vertical. ![fixed](swim_fig9_fixed.png) ![detach](swim_fig9_detach.png)
![detach-signed](swim_fig9_detach_signed.png) ![fixed-3d](swim_fig9_fixed_3d.png)
![detach-3d](swim_fig9_detach_3d.png)

{t_ring}

[Source: symmetric configurations, or thrust through the centre, swim straight; asymmetric ones
in arcs; detaching mid-run changes heading with the same controller.] Reproduced in part:
111111 goes straight and 011011 (opposite pair removed, thrust through the centre) nearly so
(its thrust axis turns {d_ring['011011']['axis_turn_deg']:.0f} deg as it sinks: shedding
polypropylene, lighter than water, leaves it 0.4 g heavy); the asymmetric 110011 and 010101 swim
loops (110011's direction of travel sweeps {d_ring['110011']['total_turn_deg']:.0f} deg in 3-D, 010101's
{d_ring['010101']['total_turn_deg']:.0f} deg); shedding mid-run turns a straight robot with the same controller, and
shedding an opposite pair keeps it nearly straight (thrust-axis turns after the event in
brackets). Not as in the source's top views: much of the turning is in the vertical plane
(compare the heading and the vertical-turn columns): with the neutral trim the side that
lost a feather is heavy (its lift (rho_w - rho_s) V g went with it) and rolls towards the bottom,
so the gap's thrust torque pitches the robot. The real robot's trim, and so the plane of its
arcs, is not known.

### Two layers from a horizontal start: option 1 (eq. 9) vs option 2 (eq. 8, [1, -1, -1])

![options](swim_fig10_options.png) ![options-3d](swim_fig10_options_3d.png)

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
                   data={"rod": d_rod, "ring": d_ring, "options": d_opt, "findings": d_find,
                         "stream": {"ring": d_ring_stream, "options": d_opt_stream},
                         "coupled": {"ring": d_ring_coupled, "options": d_opt_coupled}})
