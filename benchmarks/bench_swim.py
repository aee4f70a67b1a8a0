"""Speed of the swimming simulator, against a baseline of the same model in one process.

A 25 s free-swimming run of the paper robot (111111,011111, horizontal start) with mean thrust,
and with time-resolved thrust: wall time of featherstar's compiled fixed-step RK4
(``featherstar.swim.swim``, feather thrust tables cached, compilation excluded) and of
scipy.integrate.solve_ivp (RK45, rtol 1e-6) calling the same compiled right-hand side from
Python, and their ratio; plus the agreement of the two final positions. Then the coupled model
on the rod (``--feathers flexible``: the single ring's six flexible chains integrated with the
body, 25 s) against the same rod run on the still-water tables (resolved thrust), in the same
process. Last, the free coupled model (``--mode free --feathers flexible``: every one of the
paper robot's 12 feathers its own chain riding the 6-DOF body, 25 s) against the same free run
on the still-water tables (resolved thrust); the issue's target for it is 2 s.

    .venv/bin/python benchmarks/bench_swim.py
"""

from __future__ import annotations


import numpy as np
from scipy.integrate import solve_ivp

from featherstar.robot import Configuration, paper_robot
from featherstar.swim import SwimOptions, swim
from featherstar.swim import kernel, layout
from featherstar.swim.simulate import _setup, _tables
from featherstar.swim.start import STARTS
from timing import best_of


def baseline(config, opts):
    tables, _ = _tables(config, opts)
    a = _setup(config, np.ones(config.robot.n_layers, dtype=bool), tables)
    y0 = np.zeros(13)
    y0[3:7] = STARTS["horizontal"]

    def f(t, y):
        return kernel.rhs(y, t, layout.MODE_FREE, a)

    max_step = np.inf if opts.thrust == "mean" else float(tables["period"].min()) / 20
    sol = solve_ivp(f, (0, opts.duration), y0, rtol=1e-6, atol=1e-9, max_step=max_step)
    return sol.y[:3, -1], sol.nfev


def main() -> None:
    config = Configuration.parse(paper_robot(), "111111,011111")
    for thrust in ("mean", "resolved"):
        opts = SwimOptions(duration=25.0, thrust=thrust, start="horizontal")
        swim(config, opts)                                      # compile, fill the thrust cache
        t_ours, ds = best_of(lambda: swim(config, opts))
        t_base, (p_base, nfev) = best_of(lambda: baseline(config, opts), 2)
        p = ds["position"].values[-1]
        print(f"{thrust:8s} thrust, 25 s run: featherstar {t_ours * 1e3:7.1f} ms "
              f"({25.0 / t_ours:7.0f} x real time, dt {ds.attrs['time_step_s']:.4f} s); "
              f"solve_ivp baseline {t_base * 1e3:7.1f} ms ({nfev} evaluations); ratio {t_base / t_ours:5.1f}x; "
              f"final positions differ by {1e3 * np.linalg.norm(p - p_base):.2f} mm")
    coupled_rod()
    coupled_free()


def coupled_free() -> None:
    config = Configuration.full(paper_robot())
    base = dict(duration=25.0, mode="free", start="horizontal")
    runs = {"coupled": SwimOptions(**base, feathers="flexible"), "tables": SwimOptions(**base, thrust="resolved")}
    times = {}
    for name, opts in runs.items():
        swim(config, opts)                                        # compile, fill the caches
        times[name], ds = best_of(lambda: swim(config, opts), 2)
        steps = round(25.0 / ds.attrs["time_step_s"])
        print(f"free, 12 feathers, 25 s, {name:7s}: {times[name] * 1e3:8.1f} ms ({steps} steps, "
              f"{times[name] / steps * 1e6:.2f} us per step)")
    print(f"free coupled / tables (resolved): {times['coupled'] / times['tables']:.1f}x; the target: 2 s, "
          f"{times['coupled'] / 2.0:.2f} of it")


def coupled_rod() -> None:
    from featherstar.swim.experiments import ring_configuration

    ring = ring_configuration(paper_robot())
    base = dict(duration=25.0, mode="rod", start="down")
    runs = {"coupled": SwimOptions(**base, feathers="flexible"), "tables": SwimOptions(**base, thrust="resolved")}
    times = {}
    for name, opts in runs.items():
        swim(ring, opts)                                          # compile, fill the caches
        times[name], ds = best_of(lambda: swim(ring, opts))
        steps = round(25.0 / ds.attrs["time_step_s"])
        print(f"rod, 25 s, {name:7s}: {times[name] * 1e3:7.1f} ms ({steps} steps, "
              f"{times[name] / steps * 1e6:.2f} us per step)")
    print(f"coupled / tables (resolved): {times['coupled'] / times['tables']:.1f}x")


if __name__ == "__main__":
    main()
