"""``featherstar reproduce``: the main job, a report that reproduces the source's results.

The report is a folder with ``README.md`` (one section per concept, each beside what the source
reports), figures, and ``report.json`` with every number. Each section is a module with
``reproduce_section(out_dir: Path, quick: bool) -> Section``; sections are listed in SECTIONS.

``--model-file FILE`` runs the report on a model file (featherstar.model): every section whose
``reproduce_section`` takes ``model`` gets it (the robot section simulates nothing and takes none).
The report names the file (path and SHA-256) at its top and, in report.json, in each section's
numbers (``model_file``: {path, sha256}, None for the defaults), so a partial run (``--only``)
never keeps a section made with another model.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import logging
import sys
import time
from pathlib import Path
from typing import Any, Callable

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
    "featherstar.report.calibrate",
]


#: Each section's Markdown as last written (key -> text), so a partial run (``--only``) can be
#: merged into the report it updates.
SECTION_TEXTS = "sections.json"


def section_keys() -> list[str]:
    """The sections' names (``feather``, ``robot``, ...), in report order."""
    return [name.rsplit(".", 1)[-1] for name in SECTIONS]


def model_key(model) -> str | None:
    """The SHA-256 a report's sections are keyed by: the model file's bytes (featherstar.model.
    arguments.model_record), the content of a Model without a file, None for the defaults."""
    if model is None:
        return None
    from featherstar.model.arguments import model_record

    record = model_record(model)
    if record is not None:
        return str(record["sha256"])
    import hashlib
    import json

    return hashlib.sha256(json.dumps(model.to_dict(), sort_keys=True, default=str).encode()).hexdigest()


def _sha(record) -> str | None:
    return record.get("sha256") if isinstance(record, dict) else None


def _previous(out_dir: Path, only: list[str] | None, force: bool,
              sha: str | None = None) -> tuple[dict[str, Any], dict[str, str]]:
    """The numbers and section texts a partial run keeps from the report already in ``out_dir``.

    A full run, or ``force``, keeps nothing. A partial run over a report without section texts
    (an older layout, or hand-edited) is refused: merging it would leave a README that
    contradicts report.json or the folder. A section made with another model than ``sha``
    (model_key's SHA-256; None: the defaults) is not kept.
    """
    import json

    report, texts = out_dir / "report.json", out_dir / SECTION_TEXTS
    if not only or force or not report.exists():
        return {}, {}
    try:
        numbers = json.loads(report.read_text(encoding="utf-8"))
        parts = json.loads(texts.read_text(encoding="utf-8"))
        if not isinstance(numbers, dict) or not isinstance(parts, dict) or set(numbers) != set(parts):
            raise ValueError("report.json and sections.json name different sections")
    except (OSError, ValueError) as exc:
        raise ValueError(f"--out {str(out_dir)!r} holds a report that --only {' '.join(only)} cannot be merged "
                         f"into ({exc}); rerun the whole report, or give --force to replace it with only these "
                         f"sections") from None
    other = sorted(k for k, v in numbers.items() if not isinstance(v, dict) or _sha(v.get("model_file")) != sha)
    if other:
        log.warning("not keeping section(s) %s of the report in %s: made with another model file than this run's",
                    ", ".join(other), out_dir)
    return ({k: v for k, v in numbers.items() if k not in other},
            {k: v for k, v in parts.items() if k not in other})


def run_report(out_dir: Path, quick: bool = False, only: list[str] | None = None,
               force: bool = False, progress: Callable[[int, int, str], None] | None = None,
               history: str = "featherstar.report.run_report (Python API)", model=None,
               full_findings: bool = False) -> dict[str, Any]:
    """Run every section (or those in ``only``) into ``out_dir``; return the report's numbers
    (also in report.json).

    A partial run over an existing report merges into it: the sections not rerun keep their
    numbers and text (from report.json and sections.json); ``force`` replaces the report with
    only the sections run. ``progress(done, total, section)`` is called before and after each
    section run; ``history`` (the command line) goes into the netCDF files the sections write;
    ``model`` (featherstar.model.Model or None) goes to every section that takes it;
    ``full_findings`` to the calibration section (its findings search over the whole grid).
    """
    from featherstar.model.arguments import model_record

    unknown = sorted(set(only or ()) - set(section_keys()))
    if unknown:
        raise ValueError(f"--only: unknown section(s) {', '.join(unknown)}; known: {', '.join(section_keys())}")
    sha = model_key(model)
    record = model_record(model) if model is not None else None
    if model is not None and record is None:
        record = {"path": None, "sha256": sha}
    kept_numbers, kept_texts = _previous(out_dir, only, force, sha)
    out_dir.mkdir(parents=True, exist_ok=True)
    header = ("Model: the defaults (no model file)." if record is None else
              f"Model file: `{record['path']}` (SHA-256 `{record['sha256']}`); every simulating section ran on it.")
    parts = [f"# featherstar reproduction report\n\n{header}\n"]
    numbers: dict[str, Any] = {}
    texts: dict[str, str] = {}
    todo = [n for n in SECTIONS if not only or n.rsplit(".", 1)[-1] in only]
    for name in SECTIONS:
        key = name.rsplit(".", 1)[-1]
        if only and key not in only:
            if key in kept_texts:
                parts.append(kept_texts[key])
                texts[key], numbers[key] = kept_texts[key], kept_numbers[key]
            continue
        t0 = time.perf_counter()
        log.info("section %s ...", key)
        if progress:
            progress(todo.index(name), len(todo), key)
        reproduce = importlib.import_module(name).reproduce_section
        # A section that writes netCDF takes the command line for its history.
        accepts = inspect.signature(reproduce).parameters
        extra: dict[str, Any] = {"history": history} if "history" in accepts else {}
        if full_findings and "full_findings" in accepts:
            extra["full_findings"] = True
        if model is not None and "model" in accepts:    # the robot section simulates nothing
            extra["model"] = model
        elif model is not None:
            log.info("section %s takes no model file; it runs as without one", key)
        section: Section = reproduce(out_dir, quick, **extra)
        elapsed = time.perf_counter() - t0
        if progress:
            progress(todo.index(name) + 1, len(todo), key)
        log.info("section %s done in %.1f s", key, elapsed)
        texts[key] = f"## {section.title}\n\n{section.markdown.strip()}\n\n_Section run time: {elapsed:.1f} s._\n"
        parts.append(texts[key])
        numbers[key] = section.data | {"run_time_s": elapsed, "model_file": record}
    write_json_atomic(out_dir / SECTION_TEXTS, texts)
    write_text_atomic(out_dir / "README.md", "\n".join(parts))
    write_json_atomic(out_dir / "report.json", numbers)
    return numbers


def _run(args: argparse.Namespace) -> int:
    from featherstar.model.arguments import model_from_args
    from featherstar.progress import ProgressBar

    out = Path(args.out)
    model = model_from_args(args)  # checked before any section runs (a bad file: exit 2)
    with ProgressBar("reproduce", "section", args.quiet) as bar:
        run_report(out, quick=args.quick, only=args.only, force=args.force, progress=bar, history=args.command_line,
                   model=model, full_findings=args.full_findings)
    print(f"report written to {out / 'README.md'}", file=sys.stderr)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="run the main job: the reproduction report")
    from featherstar.cli_types import output_dir

    p.add_argument("--out", type=output_dir, default="report", help="report folder (default: ./report)")
    p.add_argument("--quick", action="store_true", help="coarser, faster run (for tests)")
    p.add_argument("--only", nargs="+", choices=section_keys(), metavar="SECTION",
                   help="run only these sections (" + ", ".join(section_keys()) + "); merged into an existing "
                        "report in --out")
    p.add_argument("--full-findings", action="store_true",
                   help="the calibration section's findings search over its whole plausible grid (72 points, "
                        "every rod swim; about 100 s more) instead of the coarse E x drag-scale grid")
    p.add_argument("--force", action="store_true",
                   help="with --only: replace an existing report by only these sections instead of merging")
    from featherstar.model.arguments import add_model_file_argument

    add_model_file_argument(p)
    p.set_defaults(func=_run)
