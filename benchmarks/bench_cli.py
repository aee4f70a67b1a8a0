"""How fast the command line answers: ``featherstar --help`` and every ``COMMAND --help``.

Each is timed as a fresh interpreter (best of ``--repeats``), beside ``python -c pass`` timed the
same way in the same run (the interpreter's own start-up, the floor), ``python -c "import
numba"`` (what one eager heavy import costs), ``python -c "import numpy"`` (the floor of a command
whose modules import numpy) and the parser built for every command at once (what
each help cost before the parser was built per command line: every command module imported).
Target: every help under 0.3 s.

    .venv/bin/python benchmarks/bench_cli.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time


def wall(argv: list[str], repeats: int) -> float:
    """Best wall time [s] of running argv to completion (output discarded)."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        best = min(best, time.perf_counter() - t0)
    return best


def commands() -> list[str]:
    from featherstar.cli import COMMANDS

    return sorted(COMMANDS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per command, best taken (default 5)")
    args = parser.parse_args()
    py = sys.executable
    entry = [py, "-m", "featherstar"]
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}; best of {args.repeats}")
    floor = wall([py, "-c", "pass"], args.repeats)
    numba_t = wall([py, "-c", "import numba"], args.repeats)
    numpy_t = wall([py, "-c", "import numpy"], args.repeats)
    print(f"  python -c pass       {floor * 1e3:7.1f} ms (baseline)")
    eager = wall([py, "-c", "from featherstar.cli import build_parser; build_parser()"], args.repeats)
    print(f"  python -c 'import numba' {numba_t * 1e3:7.1f} ms ({numba_t / floor:.1f}x baseline)")
    print(f"  python -c 'import numpy' {numpy_t * 1e3:7.1f} ms ({numpy_t / floor:.1f}x baseline; the floor of a "
          "command whose module imports numpy)")
    print(f"  every command's parser   {eager * 1e3:7.1f} ms ({eager / floor:.1f}x baseline; "
          "each help before issue 14)")
    rows = [("--help", wall(entry + ["--help"], args.repeats))]
    for name in commands():
        rows.append((f"{name} --help", wall(entry + [name, "--help"], args.repeats)))
    for label, t in rows:
        flag = "" if t < 0.3 else "   over 0.3 s"
        print(f"  featherstar {label:22s} {t * 1e3:7.1f} ms ({t / floor:5.1f}x baseline){flag}")
    worst = max(t for _, t in rows)
    print(f"slowest help: {worst * 1e3:.1f} ms (target < 300 ms), {worst / floor:.1f}x python -c pass")


if __name__ == "__main__":
    main()
