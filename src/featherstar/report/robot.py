"""Report section: configurations, ranks, wrenches and detachment choices (SPEC part B)."""

from __future__ import annotations

import itertools
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from featherstar.controllability.analysis import BatchAnalyzer, analyze
from featherstar.detachment import beam, detach_for_controllability, detach_for_thrust, exhaustive
from featherstar.detachment.eq8 import SOURCE_FIG9_WEIGHTS, thrust_objective
from featherstar.report.section import Section
from featherstar.robot.configuration import Configuration
from featherstar.robot.description import paper_robot, regular_robot, single_ring
from featherstar.robot.drawing import save_grid

#: Our own extra weight sets [k_T, k_roll, k_pitch] (an extra table beside the source's four,
#: ``SOURCE_FIG9_WEIGHTS``): most thrust, straight (penalise turning), a roll turn, a pitch turn.
FIG9_WEIGHTS = {"thrust": (1.0, 0.0, 0.0), "straight": (1.0, -1.0, -1.0),
                "roll turn": (0.0, 1.0, -1.0), "pitch turn": (0.0, -1.0, 1.0)}
#: Two-layer start for the option 1 / option 2 case (our choice: layer 2 has lost slot 1).
FIG10_START = "111111,011111"


def _row(c: Configuration) -> dict:
    p, q = analyze(c, "paper").as_dict(), analyze(c, "consistent").as_dict()
    t = c.robot.layer_thrusts
    w = {k: float(np.dot(v, t)) for k, v in p["wrench"].items()}
    return {"attached": str(c), "rank_paper": p["rank"], "rank_consistent": q["rank"],
            "kalman_paper": p["kalman_rank"], "kalman_consistent": q["kalman_rank"], **w,
            "logdet_paper": p["gramian"]["logdet"]}


def _motion(w: dict) -> str:
    return "straight" if abs(w["tau_pitch"]) < 1e-12 and abs(w["tau_roll"]) < 1e-12 else "arc (turning torque)"


def _fig9(out_dir: Path) -> tuple[str, dict]:
    ring = single_ring(paper_robot(), 1)
    rows: list[dict[str, Any]] = []
    configs: list[Configuration] = []
    titles: list[str] = []
    sets = ({f"source {k}": w for k, w in SOURCE_FIG9_WEIGHTS.items()}
            | {f"ours: {k}": w for k, w in FIG9_WEIGHTS.items()})
    for start in ("111111", "011111"):
        for name, wts in sets.items():
            res = detach_for_thrust(Configuration.parse(ring, start), wts)
            r = _row(res.after) | {"weights": list(wts), "start": start, "set": name,
                                   "shed": res.as_dict()["shed"], "objective": res.value_after["objective"]}
            rows.append(r)
            configs.append(res.after)
            titles.append(f"{name} {list(wts)} from {start}")
    src = [i for i, r in enumerate(rows) if r["set"].startswith("source")]
    save_grid([configs[i] for i in src], [titles[i] for i in src], out_dir / "robot_fig9_single_ring.png")
    lines = ["| start | weights [k_T, k_roll, k_pitch] | picked | shed slots | T_tot [N] | tau_pitch | tau_roll [N m] "
             "| rank paper / consistent | expected motion |", "|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: not r["set"].startswith("source")):
        lines.append(f"| {r['start']} | {r['set']} {r['weights']} | {r['attached']} | "
                     f"{[s[1] for s in r['shed']] or '-'} | {r['T_tot']:.3g} | {r['tau_pitch']:.3g} | "
                     f"{r['tau_roll']:.3g} | "
                     f"{r['rank_paper']} / {r['rank_consistent']} | {_motion(r)} |")
    return "\n".join(lines), {"cases": rows}


def _fig10(out_dir: Path) -> tuple[str, dict]:
    robot = paper_robot()
    start = Configuration.parse(robot, FIG10_START)
    opt1 = detach_for_controllability(start, "paper")
    opt2 = detach_for_thrust(start, (1.0, -1.0, -1.0))
    rows = {"start": _row(start), "option 1 (eq. 9)": _row(opt1.after) | {"shed": opt1.as_dict()["shed"]},
            "option 2 (eq. 8 [1,-1,-1])": _row(opt2.after) | {"shed": opt2.as_dict()["shed"]}}
    save_grid([start, opt1.after, opt2.after], list(rows), out_dir / "robot_fig10_options.png", cols=3)
    lines = ["| case | attached | shed [layer, slot] | T_tot [N] | tau_pitch | tau_roll [N m] "
             "| rank paper / consistent |",
             "|---|---|---|---|---|---|---|"]
    for k, r in rows.items():
        lines.append(f"| {k} | {r['attached']} | {r.get('shed', '-')} | {r['T_tot']:.3g} | {r['tau_pitch']:.3g} | "
                     f"{r['tau_roll']:.3g} | {r['rank_paper']} / {r['rank_consistent']} |")
    t1, t2 = rows["option 1 (eq. 9)"]["T_tot"], rows["option 2 (eq. 8 [1,-1,-1])"]["T_tot"]
    ratio = float(np.sqrt(t2 / t1)) if t1 > 0 else float("nan")
    return "\n".join(lines), {"cases": rows, "thrust_ratio_opt2_over_opt1": t2 / t1,
                              "quadratic_drag_speed_ratio": ratio}


def _rank_census() -> tuple[str, dict]:
    robot = paper_robot()
    allc = np.array(list(itertools.product([1, 0], repeat=robot.n_slots)), dtype=bool)
    out = {}
    for model in ("paper", "consistent"):
        out[model] = dict(sorted(Counter(BatchAnalyzer(robot, model)(allc)["rank"].tolist()).items()))
    lines = ["| rank | configurations, paper model | consistent model |", "|---|---|---|"]
    for r in sorted(set(out["paper"]) | set(out["consistent"])):
        lines.append(f"| {r} | {out['paper'].get(r, 0)} | {out['consistent'].get(r, 0)} |")
    return "\n".join(lines), out


def _scaling(quick: bool) -> tuple[str, dict]:
    rng = np.random.default_rng(4)
    robot = regular_robot(3, 5, offset_deg=20.0, thrusts=[1.0, 0.8, 1.2])
    matches, n = 0, 3 if quick else 8
    for _ in range(n):
        wts = rng.uniform(-1, 1, 3)
        a0 = rng.random(robot.n_slots) < 0.85

        def scorer(b):
            return thrust_objective(robot, b, wts)[:, None]

        e, b = exhaustive(a0, scorer, [1e-9]), beam(a0, scorer, [1e-9])
        matches += int(abs(e.keys[0] - b.keys[0]) < 1e-9)
    big = regular_robot(6, 12, offset_deg=7.0, thrusts=rng.uniform(0.5, 1.5, 6))
    c = Configuration(big, tuple(rng.random(big.n_slots) < 0.8))
    t0 = time.perf_counter()
    r8 = detach_for_thrust(c, (1, -1, -1), method="beam")
    t8 = time.perf_counter() - t0
    text = (f"Beam search (width 32, then local moves) matched exhaustive search's optimum of eq. 8 in "
            f"{matches} of {n} random cases on a 3 x 5 robot; on a 6 x 12 robot ({c.n_attached} attached, "
            f"2^{c.n_attached} candidates) eq. 8 [1,-1,-1] took {t8:.2f} s ({r8.n_evaluated} configurations "
            f"scored, shed {len(r8.shed)}).")
    data = {"beam_matches_exhaustive": matches, "cases": n, "big_robot_eq8_s": t8,
            "big_robot_evaluated": r8.n_evaluated}
    if not quick:
        t0 = time.perf_counter()
        r9 = detach_for_controllability(c, "paper", method="beam", width=16)
        t9 = time.perf_counter() - t0
        text += (f" Eq. 9 (beam width 16) took {t9:.2f} s ({r9.n_evaluated} scored): rank "
                 f"{r9.value_before['rank']} -> {r9.value_after['rank']}, shed {len(r9.shed)} for log det.")
        data |= {"big_robot_eq9_s": t9, "big_robot_eq9_evaluated": r9.n_evaluated}
    return text, data


def reproduce_section(out_dir: Path, quick: bool) -> Section:
    """The robot section of ``featherstar reproduce``: figures in ``out_dir``, text and numbers."""
    out_dir = Path(out_dir)
    t9, d9 = _fig9(out_dir)
    t10, d10 = _fig10(out_dir)
    tc, dc = _rank_census()
    ts, ds = _scaling(quick)
    md = f"""
Robot preset `paper` (two layers of six slots, the source's slot numbering, d = 0.06 m); layer
thrusts 1 N per feather (the wrench scales with them; ranks do not). Ranks are of the
finite-horizon (1 s) controllability Gramian at hover, cross-checked against the Kalman rank;
"paper" is eq. 6/7 as printed, "consistent" the Fossen-form model of a neutrally buoyant body.

### Figure 9: single ring, eq. 8 with the source's four weight sets

The source's weight sets [k_T, k_roll, k_pitch] for panels (e)-(h), [0, 0, 1], [0, 0.1, -1],
[0, -0.1, 1], [0, 1, 0] (its caption), from the full ring and from one asymmetric ring (slot 1
lost; the source's starts are not given), default magnitude reading; our own four sets follow
as extra rows. The swimming section simulates exactly these picks, shed mid-run.
![fig9](robot_fig9_single_ring.png)

{t9}

Source: symmetric configurations (or thrust through the centre) swim straight, asymmetric ones
in arcs. Here every configuration with zero torque is "straight"; the turn objectives keep
an asymmetric set and would swim in arcs (simulated in the swimming section).

### Figure 10: two layers, option 1 (eq. 9) vs option 2 (eq. 8, [1, -1, -1])

Start {FIG10_START} (our choice; the source's start is not in SPEC). ![fig10](robot_fig10_options.png)

{t10}

Source: option 2 sheds the asymmetric feather so both layers push the same way and swims over
60 % faster; option 1 can go straight and turn but accelerates less. Here option 2 keeps
{d10['thrust_ratio_opt2_over_opt1']:.2f} x option 1's thrust with zero torque; with quadratic
drag alone that is {100 * (d10['quadratic_drag_speed_ratio'] - 1):.0f} % more speed (option 1 also
loses speed to turning; the swimming section simulates both).

### Ranks over all 4096 configurations

{tc}

The consistent model's ranks are lower: a neutrally buoyant robot hovers at zero thrust, so
tilting does not redirect any thrust and the horizontal states (x, y, u, v) are unreachable at
hover; in eq. 6 the term g sin(theta) couples tilt to translation whatever the thrust. Neither
model reaches yaw (no feather gives a torque about the body axis).

### Scalable search

{ts}
"""
    return Section(title="Robot: configuration, controllability and detachment", markdown=md,
                   data={"fig9": d9, "fig10": d10, "rank_census": dc, "scaling": ds})
