"""The first `feather thrust` after install: compilation included, against compiling every family.

Runs ``featherstar feather thrust`` (p*-like design, the default RK4 integrator, one design) as a
subprocess with an empty numba cache (``NUMBA_CACHE_DIR`` set to a fresh folder), so it compiles
what it needs: since the kernel was split into families, the serial RK4 kernel only. As the
baseline, in the same run: a subprocess with another empty cache compiles every integrator the
first command compiled before the split, now as the three parallel kernels (RK4, fixed and
adaptive ROS34PW2). That is more than the old single kernel was (it shared one parallel loop:
29-31 s for the whole first command on the same machine, measured on the commit before the
split), so the ratio overstates the gain; compare the first-run time with those 29-31 s. Goal
(issue 22): at most 10 s to the first answer. Then, unless ``--no-split``, the same command once
more (another empty cache) with numba's compile events recorded (``numba.core.event``): the time in
the compiler, of which in LLVM, and the numba front end's own time per function (type inference,
IR passes, lowering; each function's callees excluded), the dearest first. Not a test.

    .venv/bin/python benchmarks/bench_first_run.py [--no-split]
"""

from __future__ import annotations

import argparse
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


#: The first command again, under numba's event recorder: prints "split" lines on stderr.
SPLIT = """
import sys, time
from numba.core import event
compile_events, llvm_events = event.RecordingListener(), event.RecordingListener()
event.register("numba:compile", compile_events)
event.register("numba:llvm_lock", llvm_events)
from featherstar.cli import main
t0 = time.perf_counter()
main(sys.argv[1:])
total = time.perf_counter() - t0

def outermost(buffer):
    depth, start, spent = 0, 0.0, 0.0
    for ts, ev in buffer:
        depth += 1 if ev.is_start else -1
        if ev.is_start and depth == 1:
            start = ts
        elif not ev.is_start and depth == 0:
            spent += ts - start
    return spent

stack, own = [], {}
for ts, ev in compile_events.buffer:
    if ev.is_start:
        stack.append([ts, ev.data["dispatcher"].py_func.__qualname__, 0.0])
    else:
        start, name, inner = stack.pop()
        own[name] = own.get(name, 0.0) + (ts - start) - inner
        if stack:
            stack[-1][2] += ts - start
llvm = outermost(llvm_events.buffer)
print(f"split: main() {total:.1f} s, in numba's compiler {outermost(compile_events.buffer):.1f} s, of which LLVM "
      f"{llvm:.1f} s (the front end's own time by function below)", file=sys.stderr)
for name, seconds in sorted(own.items(), key=lambda kv: -kv[1])[:8]:
    print(f"split:   {name:40s} {seconds:5.2f} s", file=sys.stderr)
"""


def timed(args: list[str]) -> tuple[float, str]:
    """Wall time [s] and stderr of ``python args`` with a fresh, empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True, check=True)
        return time.perf_counter() - t0, r.stderr


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-split", action="store_true", help="skip the run that splits the compile time")
    args = parser.parse_args()
    first, err = timed(["-m", "featherstar", *THRUST])
    compiled = [line.split("compiled ", 1)[1] for line in err.splitlines() if "compiled the feather" in line]
    every, _ = timed(["-c", EVERY_FAMILY])
    print(f"first `feather thrust` after install (empty cache): {first:.1f} s ({'; '.join(compiled)})")
    print(f"baseline, every integrator family's parallel kernel compiled: {every:.1f} s "
          "(the old first run, one shared kernel: 29-31 s)")
    print(f"ratio baseline / first run: {every / first:.2f}x; goal <= 10 s: {'met' if first <= 10 else 'not met'}")
    if not args.no_split:
        _, err = timed(["-c", SPLIT, *THRUST])
        print("\n".join(line.removeprefix("split: ") for line in err.splitlines() if line.startswith("split: ")))


if __name__ == "__main__":
    main()
