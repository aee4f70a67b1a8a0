"""``featherstar reproduce``: the main job, a report that reproduces the source's results.

The report is a folder with ``README.md`` (one section per concept, each beside what the source
reports), figures, and ``report.json`` with every number. Each section is a module with
``reproduce_section(out_dir: Path, quick: bool) -> Section``; sections are listed in SECTIONS.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
import time
from pathlib import Path
from typing import Any

from featherstar.io import write_json_atomic, write_text_atomic
from featherstar.report.section import Section

log = logging.getLogger(__name__)

#: Modules with a ``reproduce_section`` function, in report order.
SECTIONS = [
    "featherstar.report.feather",
    "featherstar.report.robot",
    "featherstar.report.swim",
    "featherstar.report.sweep",
    "featherstar.report.track",
]


def run_report(out_dir: Path, quick: bool = False, only: list[str] | None = None) -> dict[str, Any]:
    """Run every section into ``out_dir``; return the report's numbers (also in report.json)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    parts = ["# featherstar reproduction report\n"]
    numbers: dict[str, Any] = {}
    for name in SECTIONS:
        key = name.rsplit(".", 1)[-1]
        if only and key not in only:
            continue
        t0 = time.perf_counter()
        log.info("section %s ...", key)
        section: Section = importlib.import_module(name).reproduce_section(out_dir, quick)
        elapsed = time.perf_counter() - t0
        log.info("section %s done in %.1f s", key, elapsed)
        parts.append(f"## {section.title}\n\n{section.markdown.strip()}\n\n_Section run time: {elapsed:.1f} s._\n")
        numbers[key] = section.data | {"run_time_s": elapsed}
    write_text_atomic(out_dir / "README.md", "\n".join(parts))
    write_json_atomic(out_dir / "report.json", numbers)
    return numbers


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    run_report(out, quick=args.quick, only=args.only)
    print(f"report written to {out / 'README.md'}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="run the main job: the reproduction report")
    p.add_argument("--out", default="report", help="report folder (default: ./report)")
    p.add_argument("--quick", action="store_true", help="coarser, faster run (for tests)")
    p.add_argument("--only", nargs="+", metavar="SECTION", help="run only these sections (e.g. feather robot)")
    p.set_defaults(func=_run)
