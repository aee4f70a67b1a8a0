"""``featherstar calibrate feather`` and ``featherstar compare thrust``.

    featherstar calibrate feather --data FILE [FILE...] --fit modulus[,drag_scale,...] --out DIR [--json]
    featherstar calibrate findings [--json] [--out DIR] [--store FILE] [--quick] [--cycles N] [--model-file F]
    featherstar calibrate swim --data FILE [FILE...] --fit axial_drag[,...] --out DIR [--json]  (calibrate/swim/cli.py)
    featherstar compare thrust --data FILE [FILE...] [--model-file F] --out DIR [--json]

Everything is checked (data files, --fit names, the model file, the output folder) before any
simulation; outputs are written atomically at the end. Exit codes (``convergence_cli.EXIT_CODES``, in each fit's
help): 0, 2 bad input, 3 a simulation failed, 5 the fit did not converge (its best local fit stopped
on --max-evaluations: the outputs are written marked ``converged`` false, the message on stderr
names the limit and the last cost), 130 interrupted (the evaluated points stay in
DIR/evaluations.jsonl, DIR/swim_evaluations/ for swim, and a rerun resumes).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from featherstar.cli_types import input_file, nonempty_str, output_dir, output_file, quantity
from featherstar.model.arguments import add_model_file_argument, model_from_args
from featherstar.calibrate.convergence_cli import add_max_evaluations, not_converged_exit, print_not_converged

log = logging.getLogger(__name__)

#: The chain's default elements (featherstar.feather.params.DEFAULT_ELEMENTS; not imported, so that
#: `calibrate --help` loads no numerical module).
DEFAULT_ELEMENTS = 10

#: The findings search's store in --out.
STORE_NAME = "findings_store.sqlite"
#: --quick's stroke periods: on the quick grid 4 periods give 10's answers at the defaults and the
#: same best point; p* best differs at 1 of 12 points (measured, docs/calibrate.md).
QUICK_CYCLES = 4


def _out_dir(text: str) -> Path:
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {text!r} is a file, not a folder")
    return out


def _options(args):
    from featherstar.errors import require_int_at_least
    from featherstar.feather import SimulationOptions

    return SimulationOptions(cycles=require_int_at_least("--cycles", args.cycles, 1))


def _calibrate_feather(args) -> int:
    from featherstar.calibrate import observations_cli
    from featherstar.calibrate.parameters import parse_fit
    from featherstar.calibrate.pipeline import calibrate_feather
    from featherstar.calibrate.posterior import cli as posterior_cli
    from featherstar.calibrate.result import print_fitted
    from featherstar.output import print_json

    names = parse_fit(args.fit)
    start = None
    if args.start:
        from featherstar.calibrate.parameters import FIT_PARAMETERS
        from featherstar.cli_types import start_values

        start = list(start_values(args.start, "--start", {n: (FIT_PARAMETERS[n].low, FIT_PARAMETERS[n].high)
                                                           for n in names}))
    post_settings = posterior_cli.settings(args, len(names), figures=not args.no_figures)
    seen = [str(Path(p).resolve()) for p in args.data]
    twice = sorted({p for p in seen if seen.count(p) > 1})
    if twice:                                      # one data set counted as two independent ones
        raise ValueError(f"--data names {twice[0]!r} more than once; give each data file once")
    out = _out_dir(args.out)
    cal = calibrate_feather(args.data, names, out, model=model_from_args(args),
                            selection=observations_cli.selection(args), cycles=args.cycles, elements=args.elements,
                            discretisation=args.check_discretisation, start=start, scan=not args.no_scan,
                            posterior=post_settings, figures=not args.no_figures,
                            max_evaluations=args.max_evaluations)
    from featherstar.calibrate.pipeline import EVALUATIONS

    if args.json:
        print_json(cal.summary)
        return not_converged_exit(cal.summary, out / EVALUATIONS, "--start")
    res = cal.fit
    print_fitted(cal.summary, names, res.unidentifiable_reason)  # (fit has logged its warnings on stderr)
    for line in posterior_cli.text_lines(cal.posterior) if cal.posterior is not None else []:
        print(line)
    print(f"cost {res.cost:.4g}, converged {cal.converged}, {res.simulations} simulations; model file "
          f"{cal.files[0]}")
    print_not_converged(cal.summary)
    return not_converged_exit(cal.summary, out / EVALUATIONS, "--start")


def _compare_thrust(args) -> int:
    from featherstar.calibrate.compare import compare_thrust
    from featherstar.calibrate.readers import load_data
    from featherstar.output import print_json

    out = _out_dir(args.out)
    model = model_from_args(args)
    data = load_data(args.data)
    summary = compare_thrust(data, model, _options(args), out, figures=not args.no_figures)
    if args.json:
        print_json(summary)
        return 0
    for d in summary["designs"]:
        print(f"{d['label']}: measured {d['measured_N'] * 1e3:.2f} mN, simulated {d['simulated_N'] * 1e3:.2f} mN, "
              f"ratio {d['ratio']:.3f}" if d["ratio"] is not None else f"{d['label']}: measured 0")
    r = summary["rank_agreement"]
    if r["spearman"] is None:                      # a rank needs designs to rank (calibrate.compare)
        print(f"rank agreement: not defined for {len(summary['designs'])} design(s) (needs at least 3)")
    else:
        print(f"rank agreement: Spearman {r['spearman']:.3f} (p {r['spearman_p']:.3g}), "
              f"Kendall {r['kendall']:.3f} (p {r['kendall_p']:.3g})")
    return 0


def _calibrate_findings(args) -> int:
    from featherstar.calibrate.findings import search as findings_search
    from featherstar.calibrate.findings.table import load_findings
    from featherstar.calibrate.findings.report import summarize
    from featherstar.output import print_json

    out = _out_dir(args.out) if args.out else None
    store = Path(args.store) if args.store else (out / STORE_NAME if out is not None else None)
    model = model_from_args(args)
    grid = findings_search.QUICK_GRID if args.quick else findings_search.GRID
    if model is not None:
        from featherstar.model.modelfile import check_against_grid

        check_against_grid(model, list(grid))
    cycles = args.cycles if args.cycles is not None else (QUICK_CYCLES if args.quick else 10)
    findings = load_findings()
    if store is None:
        log.warning("calibrate findings: no --out or --store, so nothing is cached; a rerun simulates again")
    result = findings_search.search(findings, grid, cycles=cycles, model=model, store=store,
                                    progress=lambda done, total: log.info("findings: %d / %d designs", done, total))
    summary = summarize(findings, result)
    summary["store"] = str(store) if store is not None else None
    from featherstar.model.arguments import model_record

    summary["model_file"] = model_record(model)
    if out is not None:
        from featherstar.io import write_json_atomic

        write_json_atomic(out / "findings.json", summary)
    if args.json:
        print_json(summary)
        return 0
    print(f"{summary['points']} parameter sets ({', '.join(summary['grid'])}), {cycles} cycles; "
          f"{summary['simulated']} designs simulated, {summary['reused']} from the store")
    for f in summary["findings"]:
        if not f["evaluated"]:
            print(f"  {f['id']}: not evaluated (needs {next(x.quantity for x in findings if x.id == f['id'])})")
            continue
        print(f"  {f['id']}: holds at {f['holds_at_points']} / {summary['points']}, with the defaults "
              f"{'yes' if f['holds_with_defaults'] else 'no'} ({f['seen_at_defaults']})")
    for t in summary["together"]:
        print(f"  together at {t['points']} points: {', '.join(t['findings'])}")
    b = summary["best"]
    print(f"most at once: {b['count']} of {b['of']} at "
          + ", ".join(f"{k} {v:g}" for k, v in b["params"].items()) + f" ({', '.join(b['holds']) or 'none'})")
    for line in summary["verdict"]:
        print(line)
    return 0


def _data_flags(p: argparse.ArgumentParser, data_help: str | None = None) -> None:
    p.add_argument("--data", nargs="+", type=input_file, required=True, metavar="FILE",
                   help=data_help or "rig netCDF (featherstar rig measure) or CSV of mean thrust per design "
                        "(width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR", help="output folder")
    p.add_argument("--cycles", type=quantity("cycles"), default=10,
                   help="stroke periods per simulation (default 10, as the source and the rig twin)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.add_argument("--no-figures", action="store_true", help="write no figures")
    add_model_file_argument(p)


def register(subparsers) -> None:
    """Add ``featherstar calibrate`` and, under the existing ``compare``, ``compare thrust``."""
    cal = subparsers.add_parser("calibrate", help="fit the model's physical parameters to measurements")
    sub = cal.add_subparsers(dest="calibrate_command", metavar="SUBCOMMAND", required=True)
    p = sub.add_parser("feather", help="fit modulus, drag scale, added mass, damping to thrust measurements")
    from featherstar.calibrate import observations_cli
    from featherstar.calibrate.posterior import cli as posterior_cli

    _data_flags(p, observations_cli.DATA_HELP)
    p.add_argument("--fit", type=nonempty_str, required=True, metavar="NAMES",
                   help="comma-separated: modulus_gpa, drag_scale, added_mass_coefficient, damping_time_s")
    p.add_argument("--start", type=nonempty_str, metavar="V1,V2,...",
                   help="start values instead of the coarse scan (edge units)")
    p.add_argument("--no-scan", action="store_true", help="start from the defaults without the coarse scan")
    p.add_argument("--elements", type=quantity("elements"), default=DEFAULT_ELEMENTS, metavar="N",
                   help=f"rigid elements of the simulated chain (default {DEFAULT_ELEMENTS}, as the source)")
    p.add_argument("--check-discretisation", action="store_true",
                   help="refit at 2N elements and report the shift of each value as a model error (added to "
                        "the std in quadrature: std_total)")
    add_max_evaluations(p)
    observations_cli.add_arguments(p)
    posterior_cli.add_arguments(p)
    p.set_defaults(func=_calibrate_feather)

    p = sub.add_parser("findings", help="where the source's findings hold over plausible E, drag scale, added "
                                        "mass and damping; which hold together; the set satisfying most")
    p.add_argument("--out", type=output_dir, metavar="DIR",
                   help=f"write findings.json and keep the simulations in DIR/{STORE_NAME} (a rerun simulates "
                        f"nothing)")
    p.add_argument("--store", type=output_file(".sqlite"), metavar="FILE",
                   help="the result store to read and fill instead (a sweep's store.sqlite serves: same keys)")
    p.add_argument("--quick", action="store_true",
                   help=f"E x drag scale only (12 points), {QUICK_CYCLES} cycles unless --cycles is given")
    p.add_argument("--cycles", type=quantity("cycles"), default=None,
                   help="stroke periods per simulation (default 10)")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    add_model_file_argument(p)
    p.set_defaults(func=_calibrate_findings)
    from featherstar.calibrate.swim.cli import add_swim_parser

    add_swim_parser(sub)  # calibrate swim: the body's drag from tracked swims

    compare = subparsers.choices.get("compare")
    if compare is None:
        compare = subparsers.add_parser("compare", help="set simulation beside measurement")
        csub = compare.add_subparsers(dest="compare_command", metavar="SUBCOMMAND", required=True)
    else:
        csub = next(a for a in compare._actions if isinstance(a, argparse._SubParsersAction))
    p = csub.add_parser("thrust",
                        help="measured vs simulated thrust per design (the source's Fig. 5), rank agreement")
    _data_flags(p)
    p.set_defaults(func=_compare_thrust)
