"""``featherstar rig measure``: thrust of a stroke on the rig, repeated, saved and plotted."""

from __future__ import annotations

from pathlib import Path

from featherstar.device import Device, DeviceError
from featherstar.device.cli import add_port_flags, add_stroke_flags, stroke_from_args
from featherstar.output import device_error
from featherstar.cli_types import input_path, int_at_least, nonempty_str, output_dir, output_file
from featherstar.cli_types import quantity
from featherstar.io import write_json_atomic
from featherstar.device.hx711 import DEFAULT_COUNTS_PER_NEWTON
from featherstar.model.arguments import add_model_file_argument, model_from_args, model_record, sim_port_with_model


def _measure(args) -> int:
    from featherstar.output import print_json
    from featherstar.rig.measure import measure, summary  # xarray and matplotlib: only when measuring
    from featherstar.rig.figures import plot_measurement

    stroke = stroke_from_args(args)
    out = Path(args.out)
    port = sim_port_with_model(args.port, args.model_file)  # --model-file: the twin's feather model

    from featherstar.progress import ProgressBar

    try:
        with Device(port, timeout=args.timeout) as d, ProgressBar("rig measure", "repeat", args.quiet) as bar:
            ds = measure(d, stroke, args.cycles, args.repeats, counts_per_newton=args.counts_per_newton,
                         settle_cycles=args.settle_cycles, tare_samples=args.tare_samples, progress=bar)
    except DeviceError as exc:
        return device_error(exc)
    out.mkdir(parents=True, exist_ok=True)
    from featherstar.feather.simulate import MODEL_VERSION  # the twin's thrust model
    from featherstar.netcdf import write_netcdf

    firmware = ".".join(str(v) for v in d.info.firmware) if d.info is not None else None
    write_netcdf(ds, out / "rig_measurement.nc", history=args.command_line, model_version=MODEL_VERSION,
                 firmware_version=firmware)
    result = summary(ds)
    result["model_file"] = model_record(model_from_args(args))
    result["files"] = {
        "dataset": str(out / "rig_measurement.nc"),
        "summary": str(write_json_atomic(out / "rig_summary.json", result | {"files": None})),
        "figure": str(plot_measurement(ds, out / "rig_thrust.png")),
    }
    if args.json:
        print_json(result)
    else:
        print(f"mean thrust {result['mean_thrust_N'] * 1e3:.3f} mN, spread (s.d. of {args.repeats} repeat means) "
              f"{result['spread_N'] * 1e3:.3f} mN; per repeat [mN]: "
              + ", ".join(f"{x * 1e3:.3f}" for x in result["repeat_thrust_N"]) + f"\nwritten to {out}/")
    return 0


def _plot(args) -> int:
    import xarray as xr

    from featherstar.output import print_json
    from featherstar.rig.figures import plot_comparison

    datasets = []
    for d in args.measurements:
        path = Path(d)
        path = path / "rig_measurement.nc" if path.is_dir() else path
        if not path.exists():
            raise FileNotFoundError(f"no rig measurement at {path} (expected a DIR from rig measure or its .nc)")
        try:
            with xr.open_dataset(path, engine="h5netcdf") as ds:
                datasets.append(ds.load())
        except (OSError, ValueError, TypeError) as exc:
            raise ValueError(f"{str(path)!r} is not a rig measurement (netCDF from `rig measure`): {exc}") from None
        missing = [v for v in ("mean_thrust", "spread") if v not in datasets[-1]]
        if missing:
            raise ValueError(f"{str(path)!r} is not a rig measurement: it has no {', '.join(missing)}")
    labels = args.labels.split(",") if args.labels else None
    if labels is not None and (len(labels) != len(datasets) or not all(s.strip() for s in labels)):
        raise ValueError(f"--labels needs {len(datasets)} non-empty comma-separated labels (one per measurement), "
                         f"got {args.labels!r}")
    out = plot_comparison(datasets, args.out, labels)
    if args.json:
        print_json({"figure": str(out), "mean_thrust_N": [float(d.mean_thrust) for d in datasets],
                    "spread_N": [float(d.spread) for d in datasets]})
    else:
        print(f"figure written to {out}")
    return 0


def register(subparsers) -> None:
    rig = subparsers.add_parser("rig", help="the thrust rig (load cell under one flapping feather)")
    sub = rig.add_subparsers(dest="rig_command", metavar="SUBCOMMAND", required=True)
    p = sub.add_parser("measure", help="measure mean thrust per cycle over repeats; save and plot")
    add_port_flags(p)
    add_stroke_flags(p)
    p.add_argument("--cycles", type=int_at_least(1, 10000), default=10,
                   help="stroke periods measured per repeat (default 10)")
    p.add_argument("--repeats", type=int_at_least(1, 1000), default=5, help="repeats, each tared at rest (default 5)")
    p.add_argument("--settle-cycles", type=int_at_least(0, 1000), default=1,
                   help="cycles discarded at each start (default 1)")
    p.add_argument("--tare-samples", type=int_at_least(1, 10000), default=16,
                   help="samples averaged for the tare (default 16)")
    p.add_argument("--counts-per-newton", type=quantity("counts_per_newton"), default=DEFAULT_COUNTS_PER_NEWTON,
                   help=f"load-cell calibration [counts/N] (default {DEFAULT_COUNTS_PER_NEWTON:.0f}, an example)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="directory for dataset, summary and figure")
    add_model_file_argument(p)
    p.set_defaults(func=_measure)

    p = sub.add_parser("plot", help="compare saved measurements (bars of mean thrust with spread)")
    p.add_argument("measurements", nargs="+", type=input_path, metavar="DIR",
                   help="output directories of rig measure (or .nc files)")
    p.add_argument("--labels", type=nonempty_str, help="comma-separated labels, one per measurement")
    p.add_argument("--out", type=output_file(".png", ".svg", ".pdf"), required=True, metavar="FIG.png",
                   help="figure file")
    p.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    p.set_defaults(func=_plot)
