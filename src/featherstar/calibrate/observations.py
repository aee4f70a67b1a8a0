"""The observations a fit weighs, as one vector of blocks, and the data files they come from.

Blocks (``--use``), in this order in the vector:

- ``thrust``: per thrust measurement (rig file or mean-thrust CSV row) its cycle-mean thrust [N];
- ``profile``: per rig file, its phase-binned profile as deviations from its mean [N]
  (``data.profile_errors``: the mean is the thrust block's, so it is not counted twice);
- ``shape``: per shape series, every finite centreline coordinate (frame, point, x then z) [m]
  except the root's (always 0, 0 in the root frame);
- ``tip_angle``: per series whose shape is not used, its finite tip angles [rad] (from a shape.nc
  they are the direction of its last two points: with its shape both would count the same pixels).

``DEFAULT_USE`` is every block but the profile: the profile is opt-in (``--use
thrust,profile,...``) because the rig's phase stamps are whole milliseconds, which on the sharp
peaks of a 0.1 s rise shifts the profile against the model's exact times (docs/calibrate.md,
"What is left"); the cycle mean averages that out.

Each item (a ``data.Measurement`` or a ``shape_data.ShapeSeries``) adds its entries in the
order above within its block; ``Layout`` records where each item's entries sit, so the predictor
(``predict``) fills the same vector.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Sequence, Union

import numpy as np

from featherstar.calibrate.data import Measurement
from featherstar.calibrate.shape.data import ShapeSeries

Item = Union[Measurement, ShapeSeries]
BLOCKS = ("thrust", "profile", "shape", "tip_angle")
DEFAULT_USE = ("thrust", "shape", "tip_angle")
UNITS = {"thrust": "N", "profile": "N", "shape": "m", "tip_angle": "rad"}


def parse_use(text: str | None) -> tuple[str, ...]:
    """``--use thrust,shape`` -> ("thrust", "shape"); None -> DEFAULT_USE; ValueError naming an unknown block."""
    if text is None:
        return DEFAULT_USE
    names = []
    for raw in text.split(","):
        name = raw.strip()
        if name not in BLOCKS:
            raise ValueError(f"--use: unknown block {name!r}; known: {', '.join(BLOCKS)}")
        if name not in names:
            names.append(name)
    if not names:
        raise ValueError("--use needs at least one block")
    return tuple(b for b in BLOCKS if b in names)


def series_kind(item: ShapeSeries, use: Sequence[str]) -> str | None:
    """Which block a series feeds under ``use``: "shape", "tip_angle" or None."""
    if "shape" in use and item.points is not None:
        return "shape"
    if "tip_angle" in use and item.tip_angle_rad is not None:
        return "tip_angle"
    return None


def shape_mask(item: ShapeSeries) -> np.ndarray:
    """(K, M, 2) bool: the coordinates that are observations (finite, not the root)."""
    pts = item.points if item.points is not None else np.zeros((0, 0, 2))
    s = item.s_m if item.s_m is not None else np.zeros(pts.shape[:2])
    fin = np.isfinite(pts).all(axis=-1) & (s > 0)
    return np.repeat(fin[..., None], 2, axis=-1)


def tip_mask(item: ShapeSeries) -> np.ndarray:
    return np.isfinite(item.tip_angle_rad) if item.tip_angle_rad is not None else np.zeros(0, bool)


def profile_mask(m: Measurement) -> np.ndarray:
    if m.profile_dev_N is None or m.profile_sigma_N is None:
        return np.zeros(0, bool)
    return np.isfinite(m.profile_dev_N) & np.isfinite(m.profile_sigma_N)


@dataclasses.dataclass(frozen=True)
class Layout:
    """Where every observation sits in the vector.

    Attributes:
        use: the blocks used.
        measured, sigma: (R,) observations and standard errors (units per block, ``UNITS``).
        block: (R,) the block name of each entry.
        slices: per item, {block: slice of the vector}.
        nuisance: series whose stroke start is fitted (profiled out), one offset each.
    """

    use: tuple[str, ...]
    measured: np.ndarray
    sigma: np.ndarray
    block: np.ndarray
    slices: tuple[dict[str, slice], ...]
    nuisance: int

    def indices(self, name: str) -> np.ndarray:
        return np.flatnonzero(self.block == name)


def layout(items: Sequence[Item], use: Sequence[str] | None = None) -> Layout:
    """The observation vector of ``items`` under ``use`` (None: DEFAULT_USE)."""
    use = tuple(use) if use is not None else DEFAULT_USE
    parts: dict[str, list[tuple[int, np.ndarray, np.ndarray]]] = {b: [] for b in BLOCKS}
    nuisance = 0
    for i, it in enumerate(items):
        if isinstance(it, Measurement):
            if "thrust" in use:
                parts["thrust"].append((i, np.array([it.thrust_N]), np.array([it.sigma_N])))
            if "profile" in use and it.profile_dev_N is not None and it.profile_sigma_N is not None:
                ok = profile_mask(it)
                parts["profile"].append((i, it.profile_dev_N[ok], it.profile_sigma_N[ok]))
        else:
            kind = series_kind(it, use)
            if kind == "shape" and it.points is not None and it.point_sigma_m is not None:
                ok = shape_mask(it)
                sig = np.repeat(it.point_sigma_m[..., None], 2, axis=-1)
                parts["shape"].append((i, it.points[ok], sig[ok]))
            elif kind == "tip_angle" and it.tip_angle_rad is not None and it.tip_sigma_rad is not None:
                ok = tip_mask(it)
                parts["tip_angle"].append((i, it.tip_angle_rad[ok], it.tip_sigma_rad[ok]))
            if kind is not None and it.offset_s is None:
                nuisance += 1
    slices: list[dict[str, slice]] = [{} for _ in items]
    measured, sigma, block = [], [], []
    at = 0
    for b in BLOCKS:
        for i, v, s in parts[b]:
            slices[i][b] = slice(at, at + v.size)
            at += v.size
            measured.append(v)
            sigma.append(s)
            block += [b] * v.size
    def cat(xs):
        return np.concatenate(xs) if xs else np.zeros(0)

    return Layout(use, cat(measured).astype(float), cat(sigma).astype(float), np.array(block, dtype=object),
                  tuple(slices), nuisance)


def item_key(item: Item) -> list:
    """What identifies an item's observations (for the evaluation cache's key)."""
    if isinstance(item, Measurement):
        arrays = [a for a in (item.phases, item.profile_bin) if a is not None]
        return [item.width_mm, item.length_mm, repr(item.stroke),
                None if not arrays else hashlib.sha256(b"".join(np.ascontiguousarray(a).tobytes()
                                                                for a in arrays)).hexdigest()]
    h = hashlib.sha256()
    for a in (item.time_s, item.s_m, item.points, item.tip_angle_rad, item.tip_s_m):
        h.update(b"-" if a is None else np.ascontiguousarray(a, float).tobytes())
    return ["series", item.width_mm, item.length_mm, repr(item.stroke), item.offset_s, h.hexdigest()]


def check_use(items: Sequence[Item], use: Sequence[str]) -> None:
    """ValueError if ``use`` leaves a file without observations, or leaves none at all."""
    lay = layout(items, use)
    if lay.measured.size == 0:
        raise ValueError(f"--use {','.join(use)} selects no observation of the data")
    unused = sorted({it.source.rsplit(":", 1)[0] if isinstance(it, Measurement) else it.source
                     for it, sl in zip(items, lay.slices) if not sl})
    if unused:
        raise ValueError(f"--use {','.join(use)} uses nothing of {', '.join(repr(u) for u in unused)}")
