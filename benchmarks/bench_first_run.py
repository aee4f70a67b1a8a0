"""The first `feather thrust` after install: compilation included, against compiling every family.

Runs ``featherstar feather thrust`` (p*-like design, the default RK4 integrator, one design) as a
subprocess with an empty numba cache (``NUMBA_CACHE_DIR`` set to a fresh folder), so it compiles
what it needs: since the kernel was split into families, the serial RK4 kernel only. As the
baseline, in the same run: a subprocess with another empty cache compiles every integrator the
first command compiled before the split, now as the three parallel kernels (RK4, fixed and
adaptive ROS34PW2). That is more than the old single kernel was (it shared one parallel loop:
29-31 s for the whole first command on the same machine, measured on the commit before the
split), so the ratio overstates the gain; compare the first-run time with those 29-31 s. Goal
(issue 22): at most 10 s to the first answer. Not a test.

    .venv/bin/python benchmarks/bench_first_run.py
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

THRUST = ["feather", "thrust", "--width-mm", "40", "--length-mm", "120", "--rise", "0.1", "--fall", "0.5",
          "--hold", "0"]
#: What the first command compiled before the split: every integrator's parallel batch kernel.
EVERY_FAMILY = """
import importlib
from featherstar.feather.params import FeatherParams
from featherstar.stroke import Stroke
S = importlib.import_module("featherstar.feather.simulate")
f, s = FeatherParams(width=0.04, length=0.12, elements=10), Stroke.from_deg(0.1, 0.5, 0.0)
for name in ("rk4", "rosw"):
    S.simulate([f, f], [s, s], cycles=1, samples_per_cycle=4, integrator=name)
S.ROSW_TOLERANCE = S.ADAPTIVE_TOLERANCE
S.simulate([f, f], [s, s], cycles=1, samples_per_cycle=4, integrator="rosw")
"""


def timed(args: list[str]) -> tuple[float, str]:
    """Wall time [s] and stderr of ``python args`` with a fresh, empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, check=True)
        return time.perf_counter() - t0, r.stderr


def main() -> None:
    first, err = timed(["-m", "featherstar", *THRUST])
    compiled = [line.split("compiled ", 1)[1] for line in err.splitlines() if "compiled the feather" in line]
    every, _ = timed(["-c", EVERY_FAMILY])
    print(f"first `feather thrust` after install (empty cache): {first:.1f} s ({'; '.join(compiled)})")
    print(f"baseline, every integrator family's parallel kernel compiled: {every:.1f} s "
          "(the old first run, one shared kernel: 29-31 s)")
    print(f"ratio baseline / first run: {every / first:.2f}x; goal <= 10 s: {'met' if first <= 10 else 'not met'}")


if __name__ == "__main__":
    main()
