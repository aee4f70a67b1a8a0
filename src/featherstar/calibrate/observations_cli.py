"""``calibrate feather``'s observation flags (``--use``, ``--shape-design``, ``--shape-sigma-m``,
``--tip-angle-sigma-deg``) and the ``DataSelection`` they make for ``calibrate.pipeline``."""

from __future__ import annotations

import argparse

from featherstar.cli_types import nonempty_str
from featherstar.cli_types import quantity

DATA_HELP = ("files of any of these kinds, recognised by content: rig netCDF (featherstar rig measure); CSV of mean "
             "thrust per design (width_mm,length_mm,rise_s,fall_s,hold_s,thrust_N,thrust_std_N,repeats); "
             "shape.nc (featherstar track feather); CSV of shapes (time_s, s_m or node, x_m, z_m[, sigma_m]); "
             "CSV of tip angles (time_s, tip_angle_rad[, tip_angle_sigma_rad])")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--use", type=nonempty_str, metavar="BLOCKS",
                   help="comma-separated observation blocks to fit: thrust, profile, shape, tip_angle "
                        "(default thrust,shape,tip_angle: every block the data hold but the rig's phase profile)")
    p.add_argument("--shape-design", type=nonempty_str, metavar="W_MM,L_MM,RISE_S,FALL_S,HOLD_S[,AMP_DEG]",
                   help="the design and stroke of shape / tip-angle files that record none")
    p.add_argument("--shape-sigma-m", type=quantity("shape_sigma_m"), metavar="M",
                   help="standard error of every shape coordinate [m] (replaces the file's or the tracker's)")
    p.add_argument("--tip-angle-sigma-deg", type=quantity("angle_sigma_deg"), metavar="DEG",
                   help="standard error of every tip angle [deg] (replaces the file's or the tracker's)")


def selection(args):
    """The checked ``DataSelection`` of the flags (``--use``, ``--shape-design``, the sigmas)."""
    from featherstar.calibrate.pipeline import DataSelection
    from featherstar.calibrate.shape.data import parse_design

    design = parse_design(args.shape_design) if getattr(args, "shape_design", None) else None
    return DataSelection(getattr(args, "use", None), design, getattr(args, "shape_sigma_m", None),
                         getattr(args, "tip_angle_sigma_deg", None))
