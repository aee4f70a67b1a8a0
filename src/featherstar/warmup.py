"""``featherstar warmup``: compile the numba kernels once (the README's set-up step), so that no
first simulation waits silently for the compiler. scripts/reproduce.sh and scripts/test.sh run it.

It runs each compiled family once: one short design and a batch of two of the feather with each
integrator (the serial and the parallel kernel of its family, cosine strokes), the feather's
lock-step lanes, a short swim (the 6-DOF swim kernel) and a short coupled rod run
(``featherstar.swim.flexible``), and reports how long each
took. numba compiles while holding the GIL, so the families compile in separate processes side
by side (one per core); each writes numba's on-disk cache, which every later process loads in
well under a second.
"""

from __future__ import annotations

import argparse
import logging
import time

log = logging.getLogger(__name__)


def warm_feather() -> dict[str, float]:
    """Compile (or load from the cache) the feather kernels; seconds taken per integrator."""
    from featherstar.feather.params import FeatherParams
    from featherstar.feather.simulate import INTEGRATORS, simulate
    from featherstar.stroke import Stroke

    feather = FeatherParams(width=0.04, length=0.12, elements=4)
    stroke = Stroke.from_deg(0.1, 0.5, 0.0)
    took = {}
    for name in INTEGRATORS:
        t0 = time.perf_counter()
        # one design (the serial kernel) and two (the parallel one) of each integrator
        simulate(feather, stroke, cycles=1, samples_per_cycle=4, integrator=name)
        simulate([feather, feather], [stroke, stroke], cycles=1, samples_per_cycle=4, integrator=name)
        took[name] = time.perf_counter() - t0
    import sys

    if vars(sys.modules["featherstar.feather.simulate"])["LANES"] != "off":  # the lanes run only when on
        took["lanes"] = warm_lanes(feather, stroke)
    return took


def warm_lanes(feather, stroke) -> float:
    """Compile (or load) the lock-step lane kernels (``featherstar.feather.lanes``), which a batch
    of many designs runs: their serial and parallel forms, with RK4 and ROS34PW2 (one compiled
    function each, whatever the method); seconds taken."""
    import sys

    from featherstar.feather.simulate import simulate

    settings = vars(sys.modules["featherstar.feather.simulate"])  # the module (the package exports the function)
    saved = settings["LANES"]
    settings["LANES"] = "on"
    t0 = time.perf_counter()
    try:
        for count in (2, 17):  # one lane group (the serial kernel), then two (the parallel one)
            simulate([feather] * count, [stroke] * count, cycles=1, samples_per_cycle=4, integrator="rk4")
    finally:
        settings["LANES"] = saved
    return time.perf_counter() - t0


def warm_swim() -> dict[str, float]:
    """Compile (or load) the swim kernel: a 0.2 s swim of the single ring on the robot file's
    thrust (no feather simulation, so this family compiles nothing of the feather's)."""
    from featherstar.robot.configuration import Configuration
    from featherstar.robot.description import paper_robot, single_ring
    from featherstar.swim.simulate import SwimOptions, swim

    ring = Configuration.parse(single_ring(paper_robot(), 1), "111111")
    t0 = time.perf_counter()
    swim(ring, SwimOptions(duration=0.2, thrust_source="robot"))
    took = {"swim": time.perf_counter() - t0}
    # the coupled rod's kernel (its chains are the feather's chain, inlined): its run alone, so
    # that this family runs no feather simulation
    from featherstar.swim.coupled import run_rod

    t0 = time.perf_counter()
    run_rod(ring, SwimOptions(duration=0.05, mode="rod", feathers="flexible"), [])
    took["coupled"] = time.perf_counter() - t0
    from featherstar.swim.coupled import run_free

    t0 = time.perf_counter()
    run_free(ring, SwimOptions(duration=0.05, mode="free", feathers="flexible"), [])
    took["coupled free"] = time.perf_counter() - t0
    return took


#: The compiled families and what compiles each (functions of this module, so a spawned process
#: can run them by name).
FAMILIES = {"feather": warm_feather, "swim": warm_swim}


def warm_all(parallel: bool = True) -> dict[str, dict[str, float]]:
    """Every family's times {family: {part: s}}; in parallel processes unless ``parallel`` is False
    or the machine has one core."""
    import os

    workers = min(len(FAMILIES), os.cpu_count() or 1)
    if not parallel or workers < 2:
        return {name: fn() for name, fn in FAMILIES.items()}
    import concurrent.futures
    import multiprocessing

    # spawn: a fresh interpreter per family (fork after numpy/numba imports is not safe)
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {name: pool.submit(fn) for name, fn in FAMILIES.items()}
        return {name: f.result() for name, f in futures.items()}


def _warmup(args: argparse.Namespace) -> int:
    from featherstar.output import print_json

    t0 = time.perf_counter()
    took = warm_all(parallel=not args.serial)
    total = time.perf_counter() - t0
    if args.json:
        print_json({"feather_kernel_s": took["feather"], "swim_kernel_s": took["swim"]["swim"],
                    "coupled_kernel_s": took["swim"]["coupled"], "total_s": total})
    else:
        parts = [f"feather {k}: {v:.1f} s" for k, v in took["feather"].items()]
        parts.append(f"swim: {took['swim']['swim']:.1f} s, coupled rod: {took['swim']['coupled']:.1f} s, "
                     f"coupled free: {took['swim']['coupled free']:.1f} s")
        print(f"kernels ready in {total:.1f} s ({', '.join(parts)}"
              f"{'' if args.serial else '; families compiled side by side'})")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("warmup", help="compile the simulation kernels once (after install)")
    p.add_argument("--json", action="store_true", help="print the times as one JSON object")
    p.add_argument("--serial", action="store_true", help="compile the families one after the other in this process")
    p.set_defaults(func=_warmup)
