"""How fast the command line answers: ``featherstar --help`` and every ``COMMAND --help``.

Each is timed as a fresh interpreter (best of ``--repeats``), beside ``python -c pass`` timed the
same way in the same run (the interpreter's own start-up, the floor), ``python -c "import
numba"`` (what one eager heavy import costs), ``python -c "import numpy"`` (what a help would
cost at least if its modules imported numpy; none does since issue 14) and the parser built for
every command at once (every command module imported: what each help cost before the parser was
built per command line).
Target: every help under 0.3 s. ``--subcommands`` also times every ``COMMAND SUBCOMMAND --help``.

    .venv/bin/python benchmarks/bench_cli.py [--repeats 5] [--subcommands]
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


def subcommands() -> list[str]:
    """``COMMAND SUBCOMMAND`` of every command with subcommands (from the full parser)."""
    from featherstar.cli import build_parser

    def below(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
        sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
        return dict(sub.choices) if sub else {}

    return sorted(f"{name} {child}" for name, p in below(build_parser()).items() for child in below(p))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per command, best taken (default 5)")
    parser.add_argument("--subcommands", action="store_true", help="also every COMMAND SUBCOMMAND --help")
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
    print(f"  python -c 'import numpy' {numpy_t * 1e3:7.1f} ms ({numpy_t / floor:.1f}x baseline; the least a help "
          "whose modules imported numpy would take)")
    print(f"  every command's parser   {eager * 1e3:7.1f} ms ({eager / floor:.1f}x baseline; "
          "every command module imported at once)")
    rows = [("--help", wall(entry + ["--help"], args.repeats))]
    for name in commands():
        rows.append((f"{name} --help", wall(entry + [name, "--help"], args.repeats)))
    for words in subcommands() if args.subcommands else []:
        rows.append((f"{words} --help", wall(entry + words.split() + ["--help"], args.repeats)))
    for label, t in rows:
        flag = "" if t < 0.3 else "   over 0.3 s"
        print(f"  featherstar {label:28s} {t * 1e3:7.1f} ms ({t / floor:5.1f}x baseline){flag}")
    worst = max(t for _, t in rows)
    label = next(label for label, t in rows if t == worst)
    print(f"slowest help: {label}, {worst * 1e3:.1f} ms (target < 300 ms), {worst / floor:.1f}x python -c pass; "
          f"{sum(t >= 0.3 for _, t in rows)} of {len(rows)} over 0.3 s; load average now {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
