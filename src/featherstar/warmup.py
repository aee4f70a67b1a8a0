"""``featherstar warmup``: compile the numba kernels once (the README's set-up step), so that no
first simulation waits silently for the compiler. scripts/reproduce.sh and scripts/test.sh run it.

It simulates one short design of the feather with each integrator (the kernel is one compiled
function, whatever the design) and reports what was compiled and how long it took.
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
        simulate(feather, stroke, cycles=1, samples_per_cycle=4, integrator=name)
        took[name] = time.perf_counter() - t0
    return took


def _warmup(args: argparse.Namespace) -> int:
    from featherstar.output import print_json

    t0 = time.perf_counter()
    took = warm_feather()
    total = time.perf_counter() - t0
    if args.json:
        print_json({"feather_kernel_s": took, "total_s": total})
    else:
        print(f"kernels ready in {total:.1f} s (" + ", ".join(f"feather {k}: {v:.1f} s" for k, v in took.items())
              + ")")
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("warmup", help="compile the simulation kernels once (after install)")
    p.add_argument("--json", action="store_true", help="print the times as one JSON object")
    p.set_defaults(func=_warmup)
