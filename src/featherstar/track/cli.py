"""``featherstar track swim|feather`` (measure from video) and ``featherstar compare swim``."""

from __future__ import annotations

import argparse
import logging
import os
from pathlib import Path

from featherstar.cli_types import (numbers, input_file, int_at_least, nonempty_str, nonnegative_int, output_dir,
                                   output_file, quantity)
from featherstar.output import EXIT_BAD_INPUT, print_json

log = logging.getLogger(__name__)


def _out_dir(path: str) -> Path:
    """Check before any long work that ``path`` is (or can become) a writable directory."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise ValueError(f"--out {path!r} exists and is not a directory")
    parent = p if p.exists() else next((a for a in p.absolute().parents if a.exists()), None)
    if parent is None or not os.access(parent, os.W_OK):
        raise ValueError(f"--out {path!r} cannot be written")
    return p


def _annotate_path(path: str | None) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if p.suffix.lower() != ".mp4":
        raise ValueError(f"--annotate must name an .mp4 file, got {path!r}")
    if p.is_dir():
        raise ValueError(f"--annotate {path!r} is a directory")
    return p


def _scale(args):
    from featherstar.track.scale import from_scale, parse_ruler

    given = [n for n in ("scale", "ruler", "calibration") if getattr(args, n, None) is not None]
    if getattr(args, "board", None) is not None and getattr(args, "calibration", None) is None:
        raise ValueError(f"--board {args.board!r} describes the board of --calibration, which is not given")
    if len(given) != 1:
        raise ValueError("give exactly one of --scale PX_PER_M, --ruler X1,Y1,X2,Y2,METRES"
                         + (" or --calibration IMAGE" if hasattr(args, "calibration") else "")
                         + f", got {len(given) and ', '.join('--' + g for g in given) or 'none'}")
    if args.scale is not None:
        return from_scale(args.scale)
    if args.ruler is not None:
        return parse_ruler(args.ruler)
    from featherstar.track.camera import from_calibration

    return from_calibration(args.calibration, args.board)


def _guard(func):
    """Run ``func(args)``; a missing optional extra is bad input to this command (exit 2)."""
    def run(args):
        try:
            return func(args)
        except ImportError as exc:
            raise ValueError(str(exc)) from exc
    return run


def cmd_track_swim(args) -> int:
    from featherstar.feather.simulate import MODEL_VERSION
    from featherstar.io import write_json_atomic
    from featherstar.netcdf import write_netcdf
    from featherstar.track.figures import annotate, plot_path_on_frame, plot_speed
    from featherstar.track.swim import SwimTrackOptions, summary, track_swim
    from featherstar.track.video import probe

    out = _out_dir(args.out)
    ann = _annotate_path(args.annotate)
    scale = _scale(args)
    opts = SwimTrackOptions(detector=args.detector, dictionary=args.dictionary, marker_id=args.marker_id,
                            start_at=args.start_at, window_s=args.window_s, max_speed_m_s=args.max_speed)
    if args.video_start_host_time is not None and args.events_log is None:
        raise ValueError("--video-start-host-time places an --events-log on the video, which is not given")
    if args.events_log is not None:
        from featherstar.track.events import add_events, load_log

        load_log(args.events_log, args.video_start_host_time)  # a bad log is refused before the video is read
    _, first = probe(args.video)  # not a video / no frames: refused before anything is written
    ds = track_swim(args.video, scale, opts)
    if args.events_log is not None:
        ds = add_events(ds, args.events_log, args.video_start_host_time)
    out.mkdir(parents=True, exist_ok=True)
    write_netcdf(ds, out / "track.nc", history=args.command_line, model_version=MODEL_VERSION)
    s = summary(ds)
    files = [str(out / "track.nc"),
             str(plot_path_on_frame(ds, first, out / "track_path.png")),
             str(plot_speed(ds, out / "track_speed.png"))]
    if ann:
        files.append(str(annotate(args.video, ds, ann)))
    s["files"] = files
    write_json_atomic(out / "track_summary.json", {k: v for k, v in s.items()})
    if args.json:
        print_json(s)
    else:
        print(f"tracked {s['frames'] - s['frames_lost']} of {s['frames']} frames ({s['detector']}); "
              f"mean speed {1e3 * (s['mean_speed_m_s'] or float('nan')):.1f} mm/s; wrote {out}")
    return 0


def _root(text: str) -> tuple[float, float]:
    u, v = numbers(text, "--root", 2, "U,V (the root's pixel)", within="pixel")
    return u, v


def _feather_design(args) -> dict:
    """The attributes that let ``calibrate feather`` read shape.nc without ``--shape-design``:
    the design (``--design``), its ramp shape and the stroke's start on shape.nc's clock."""
    from featherstar.calibrate.shape.data import parse_design

    attrs: dict = {}
    if args.design is not None:
        attrs.update(parse_design(args.design, "--design"))
        attrs["shape"] = args.stroke_shape
    elif args.stroke_shape != "cosine":
        raise ValueError(f"--stroke-shape {args.stroke_shape} describes a design: give --design with it")
    if args.stroke_start_s is not None:
        attrs["stroke_start_s"] = float(args.stroke_start_s)
    return attrs


def cmd_track_feather(args) -> int:
    from featherstar.feather.simulate import MODEL_VERSION
    from featherstar.io import write_json_atomic
    from featherstar.netcdf import write_netcdf
    from featherstar.track.feather import (
        FeatherTrackOptions,
        check_plausible,
        plot_feather,
        summary,
        track_feather,
    )
    from featherstar.track.video import probe

    out = _out_dir(args.out)
    scale = _scale(args)
    root = _root(args.root)
    design = _feather_design(args)
    opts = FeatherTrackOptions(nodes=args.nodes, direction=1 if args.direction == "right" else -1,
                               start_at=args.start_at)
    probe(args.video)
    ds = track_feather(args.video, scale, root, opts)
    # one feather clamped at --root (of --design's length), or refused before anything is written
    plausible = check_plausible(ds, 1e-3 * design["length_mm"] if "length_mm" in design else None)
    ds.attrs.update(design)
    out.mkdir(parents=True, exist_ok=True)
    write_netcdf(ds, out / "shape.nc", history=args.command_line, model_version=MODEL_VERSION)
    s = summary(ds)
    s["plausibility"] = plausible
    s["files"] = [str(out / "shape.nc"), str(plot_feather(ds, out / "feather_tip.png"))]
    write_json_atomic(out / "feather_summary.json", s)
    if args.json:
        print_json(s)
    else:
        print(f"feather found in {s['frames'] - s['frames_lost']} of {s['frames']} frames; tip deflection "
              f"{1e3 * s['tip_deflection_min_m']:.1f} to {1e3 * s['tip_deflection_max_m']:.1f} mm; wrote {out}")
    return 0


def _open_dataset(path: str, what: str):
    import xarray as xr

    if not Path(path).is_file():
        raise ValueError(f"{what} {path!r} does not exist")
    try:
        return xr.load_dataset(path, engine="h5netcdf")
    except (OSError, ValueError) as exc:
        raise ValueError(f"{what} {path!r} is not a netCDF file: {exc}") from None


def cmd_compare_swim(args) -> int:
    from featherstar.track.compare import compare_swim, plot_compare

    track = _open_dataset(args.track, "--track")
    sim = _open_dataset(args.sim, "--sim")
    for name in ("x", "y", "speed", "quality", "heading"):
        if name not in track:
            raise ValueError(f"--track {args.track!r} has no {name!r}: "
                             "expected the track.nc of `featherstar track swim`")
    res = compare_swim(track, sim, args.plane)
    if args.out:
        res["figure"] = str(plot_compare(res, Path(args.out)))
    res.pop("paths")
    if args.json:
        print_json(res)
    else:
        print(f"RMS path deviation {1e3 * res['rms_path_deviation_m']:.2f} mm, mean speed ratio "
              f"{res['mean_speed_ratio']:.3f} over {res['frames_compared']} frames")
    return 0


def cmd_compare_feather(args) -> int:
    from featherstar.track.compare import compare_feather, plot_compare_feather

    if args.fit_offset and args.offset_s is not None:
        raise ValueError("give --offset-s S or --fit-offset, not both")
    track = _open_dataset(args.track, "--track")
    sim = _open_dataset(args.sim, "--sim")
    res = compare_feather(track, sim, None if args.fit_offset else (args.offset_s or 0.0))
    if args.out:
        res["figure"] = str(plot_compare_feather(res, Path(args.out)))
    res.pop("series")
    if args.json:
        print_json(res)
    else:
        print(f"tip deflection RMS {1e3 * res['tip_deflection_rms_m']:.2f} mm, tip angle RMS "
              f"{res['tip_angle_rms_deg']:.2f} deg, shape RMS {1e3 * res['shape_rms_m']:.2f} mm over "
              f"{res['frames_compared']} frames (stroke start at {res['offset_s']:.3f} s)")
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    from featherstar.track.choices import DETECTORS, DICTIONARIES

    track = subparsers.add_parser("track", help="measure swims and feathers from video")
    sub = track.add_subparsers(dest="track_command", metavar="WHAT")
    p = sub.add_parser("swim", help="the robot's path, heading and speed from a fixed camera")
    p.add_argument("video", type=input_file, help="video file (any format FFmpeg reads)")
    p.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="writes track.nc, track_summary.json, figures")
    p.add_argument("--detector", choices=DETECTORS, default="auto",
                   help="aruco (position + heading), blob (dark blob against the background); "
                        "auto: aruco if a marker is seen in the first 2 s (default)")
    p.add_argument("--scale", type=quantity("px_per_m"), metavar="PX_PER_M", help="pixels per metre on the tank plane")
    p.add_argument("--ruler", type=nonempty_str, metavar="X1,Y1,X2,Y2,METRES",
                   help="two pixels and their distance on the plane")
    p.add_argument("--calibration", type=input_file, metavar="VIDEO_OR_IMAGE",
                   help="a checkerboard lying on the tank plane, seen by the same camera: removes lens "
                        "distortion (one radial term) and maps the plane by homography (needs --board)")
    p.add_argument("--board", type=nonempty_str, metavar="COLSxROWS,SQUARE_M",
                   help="the calibration board: inner corners across x down, square side [m] (e.g. 9x6,0.025)")
    p.add_argument("--start-at", type=quantity("video_time_s"), default=0.0, metavar="S",
                   help="video time that becomes t = 0 [s]")
    p.add_argument("--events-log", type=input_file, metavar="FILE.jsonl",
                   help="device events with host time stamps (the console's session file, or lines "
                        "{\"t_host\": s, \"kind\": ...}) put on the video's time axis in track.nc")
    p.add_argument("--video-start-host-time", type=quantity("host_time_s"), metavar="S",
                   help="host wall-clock time (Unix s) of the video's first time stamp, for --events-log "
                        "(or a 'video_start' record in the log)")
    p.add_argument("--dictionary", choices=DICTIONARIES, default="4x4_50", help="ArUco dictionary")
    p.add_argument("--marker-id", type=nonnegative_int, help="follow this marker (default: the first seen)")
    p.add_argument("--window-s", type=quantity("window_s"), default=0.5,
                   help="Savitzky-Golay window for speed [s] (default 0.5)")
    p.add_argument("--max-speed", type=quantity("max_speed_m_s"), default=1.0, metavar="M_S",
                   help="fastest plausible speed; longer jumps are flagged [m/s] (default 1)")
    p.add_argument("--annotate", type=output_file(".mp4"), metavar="OUT.mp4",
                   help="also write the video with the detection drawn")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=_guard(cmd_track_swim))

    f = sub.add_parser("feather", help="a feather's centreline, tip angle and deflection from a side view",
                       epilog="exit codes: 0; 2 bad input, or a video that is not one feather clamped at --root "
                              "(the tracked object leaves the root, branches like a robot's six feathers, changes "
                              "its length, or differs from --design's length by over 20 %): nothing is written")
    f.add_argument("video", type=input_file, help="video file, side view of one feather on the rig")
    f.add_argument("--root", type=nonempty_str, required=True, metavar="U,V",
                   help="pixel of the feather's root (pivot)")
    f.add_argument("--out", type=output_dir, required=True, metavar="DIR",
                   help="writes shape.nc, feather_summary.json, a figure")
    f.add_argument("--scale", type=quantity("px_per_m"), metavar="PX_PER_M",
                   help="pixels per metre in the feather's plane")
    f.add_argument("--ruler", type=nonempty_str, metavar="X1,Y1,X2,Y2,METRES", help="two pixels and their distance")
    f.add_argument("--direction", choices=("right", "left"), default="right",
                   help="which way the feather points from its root in the image at rest (default right)")
    f.add_argument("--nodes", type=int_at_least(2, 1000), default=12, help="points along the centreline (default 12)")
    f.add_argument("--start-at", type=quantity("video_time_s"), default=0.0, metavar="S",
                   help="video time that becomes t = 0 [s]")
    f.add_argument("--design", type=nonempty_str, metavar="W_MM,L_MM,RISE_S,FALL_S,HOLD_S[,AMP_DEG]",
                   help="the filmed feather and stroke, written into shape.nc so that calibrate feather needs "
                        "no --shape-design")
    f.add_argument("--stroke-shape", choices=("cosine", "linear"), default="cosine",
                   help="the stroke's ramps, with --design (default cosine)")
    f.add_argument("--stroke-start-s", type=quantity("video_time_s"), metavar="S",
                   help="time on shape.nc's clock (after --start-at) at which a stroke began its rise; without "
                        "it calibrate feather fits the offset")
    f.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    f.set_defaults(func=_guard(cmd_track_feather))
    track.set_defaults(func=lambda a: (track.print_help(), EXIT_BAD_INPUT)[1])

    compare = subparsers.add_parser("compare", help="a tracked run beside a simulated one")
    csub = compare.add_subparsers(dest="compare_command", metavar="WHAT")
    c = csub.add_parser("swim", help="tracked vs simulated path and speed")
    c.add_argument("--track", type=input_file, required=True, metavar="track.nc", help="from `featherstar track swim`")
    c.add_argument("--sim", type=input_file, required=True, metavar="trajectory.nc",
                   help="from `featherstar swim --out`")
    c.add_argument("--plane", choices=("xy", "xz"), default="xy",
                   help="the camera's plane: xy top view (default), xz side")
    c.add_argument("--out", type=output_file(".png", ".svg", ".pdf"), metavar="FIG.png",
                   help="write both paths and speeds to this figure")
    c.add_argument("--json", action="store_true", help="print the differences as one JSON object")
    c.set_defaults(func=_guard(cmd_compare_swim))
    cf = csub.add_parser("feather", help="tracked vs simulated feather shape, tip deflection and tip angle")
    cf.add_argument("--track", type=input_file, required=True, metavar="shape.nc",
                    help="from `featherstar track feather`")
    cf.add_argument("--sim", type=input_file, required=True, metavar="run.nc",
                    help="from `featherstar feather thrust --out`")
    cf.add_argument("--offset-s", type=quantity("clock_offset_s"), metavar="S",
                    help="video time at which a stroke starts (default 0): places the simulated cycle")
    cf.add_argument("--fit-offset", action="store_true",
                    help="instead, the offset that minimises the tip-deflection RMS (reported)")
    cf.add_argument("--out", type=output_file(".png", ".svg", ".pdf"), metavar="FIG.png",
                    help="write the shapes and tip deflections to this figure")
    cf.add_argument("--json", action="store_true", help="print the differences as one JSON object")
    cf.set_defaults(func=_guard(cmd_compare_feather))
    compare.set_defaults(func=lambda a: (compare.print_help(), EXIT_BAD_INPUT)[1])
