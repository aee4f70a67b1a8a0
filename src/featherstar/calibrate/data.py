"""Measurements a fit can use, read and checked before any simulation.

Two sources:

- rig netCDF (``featherstar rig measure``): one design per file; the feather's ``width_mm`` and
  ``length_mm`` attributes, the stroke's attributes and the raw samples (``raw_*``). The model's
  prediction is the simulated last cycle's thrust at the phases of the used samples, averaged as the
  rig averages them, so that the rig's sampling (80 per second) biases nothing (each sample at the
  middle of its millisecond stamp, PHASE_STAMP_S); the measured value is the mean of those samples
  and its standard error the spread of the repeat means / sqrt(repeats) with MIN_REPEATS_FOR_SPREAD
  repeats or more; with fewer, that spread is too uncertain to weigh by (two repeats give it within
  a factor of ~3), and the standard error comes from the load cell's noise instead: the robust
  scatter of samples that are neighbours in phase, sigma_s, gives sigma_s sqrt(1/samples +
  1/(tare_samples x repeats)) (the samples' average and each repeat's tare). Its phase profile (the
  ``profile`` block of ``observations``) is each bin's mean less the mean of all samples, with the
  standard errors of ``profile_errors``.
- CSV of mean thrust per design, columns ``width_mm, length_mm, rise_s, fall_s, hold_s, thrust_N,
  thrust_std_N, repeats`` (published tables, other labs): the prediction is the last cycle's mean,
  the standard error thrust_std_N / sqrt(repeats) (thrust_std_N is the spread of the repeats).

Refused, naming the file, the row and the value: missing columns, non-numbers and NaN, repeats
not a whole number >= 1, thrust_std_N <= 0, |thrust| above MAX_THRUST_N (no feather of this
robot gives 10 N: the largest simulated in the design range are ~0.3 N; a file in mN reads 1000x
too large), and designs outside VALIDITY (the model's range, see there).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from featherstar.stroke import Stroke

#: Largest plausible |mean thrust| of one feather [N] (see the module docstring).
MAX_THRUST_N = 10.0
#: The model's validity per design key (edge units): the chain model and the flat-plate drag law
#: were checked over the source's design range (w 15-50 mm, l 80-140 mm, ramps 0.1-1 s); we accept
#: a margin around it, and refuse what is far outside (a feather wider than long falls outside
#: the strip theory of the added mass, ramps under 20 ms outside the servo's reach).
VALIDITY = {"width_mm": (5.0, 100.0), "length_mm": (20.0, 300.0), "rise_s": (0.02, 10.0),
            "fall_s": (0.02, 10.0), "hold_s": (0.0, 10.0)}
#: The rig's phase stamps: the board sends each sample's stroke time in whole milliseconds,
#: truncated (firmware/featherstar/rig.cpp divides the servo ticks down), so a sample's true phase
#: lies uniformly in the millisecond after its stamp; the prediction is taken at its middle. Left
#: at the stamp, a fit of E to the phase profile of a 0.1 s rise was 13 standard errors off
#: (1.9038 +- 0.0003 GPa for 1.9, tests/calibrate/profile_truth.py); at the middle it is not.
#: A file whose phases are finer says so in its ``phase_stamp_s`` attribute (0: exact).
PHASE_STAMP_S = 1e-3
#: Repeats from which their spread is the standard error (see the module docstring).
MIN_REPEATS_FOR_SPREAD = 5
CSV_COLUMNS = ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s", "thrust_N", "thrust_std_N", "repeats")


@dataclasses.dataclass(frozen=True)
class Measurement:
    """One measured design.

    Attributes:
        width_mm, length_mm: the feather [mm].
        stroke: its Stroke (SI).
        thrust_N: measured mean thrust [N].
        sigma_N: standard error of ``thrust_N`` [N] (the fit's weight is 1 / sigma_N).
        phases: (K,) phases [fraction of the period] of the samples averaged into thrust_N, or None
            (the prediction is then the exact cycle mean).
        profile_phase, profile_N: (B,) the measured mean thrust per phase bin, or None.
        profile_bin: (K,) the phase bin of each sample of ``phases`` (the rig's binning), or None.
        profile_dev_N: (B,) each bin's mean less the mean of all samples [N] (NaN: an empty bin), or None.
        profile_sigma_N: (B,) standard error of ``profile_dev_N`` [N] (see ``profile_errors``), or None.
        source: the file and row it came from.
    """

    width_mm: float
    length_mm: float
    stroke: Stroke
    thrust_N: float
    sigma_N: float
    phases: np.ndarray | None = None
    profile_phase: np.ndarray | None = None
    profile_N: np.ndarray | None = None
    profile_bin: np.ndarray | None = None
    profile_dev_N: np.ndarray | None = None
    profile_sigma_N: np.ndarray | None = None
    source: str = ""

    @property
    def label(self) -> str:
        s = self.stroke
        return f"{self.width_mm:g}x{self.length_mm:g} [{s.rise:g},{s.fall:g},{s.hold:g}]"

    @property
    def geometry(self) -> tuple[float, float]:
        return (self.width_mm, self.length_mm)

    @property
    def controller(self) -> tuple[float, float, float]:
        return (self.stroke.rise, self.stroke.fall, self.stroke.hold)


def _check_design(values: dict[str, float], where: str) -> None:
    for key, (low, high) in VALIDITY.items():
        v = values[key]
        if not low <= v <= high:
            raise ValueError(f"{where}: {key} = {v!r} is outside the model's validity [{low:g}, {high:g}]")


def _check_thrust(v: float, where: str) -> None:
    if abs(v) > MAX_THRUST_N:
        raise ValueError(f"{where}: thrust {v!r} N is above {MAX_THRUST_N:g} N for one feather "
                         f"(a file in mN? thrust_N must be in newtons)")


def read_csv(path: Path) -> list[Measurement]:
    from featherstar.io import read_csv_rows

    header, rows = read_csv_rows(path, "data file")
    missing = [c for c in CSV_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"data file {str(path)!r}: missing columns {', '.join(missing)} "
                         f"(needs {', '.join(CSV_COLUMNS)})")
    if not rows:
        raise ValueError(f"data file {str(path)!r} has no rows")
    out = []
    for i, row in enumerate(rows, start=2):
        where = f"data file {str(path)!r} line {i}"
        values = {}
        for c in CSV_COLUMNS:
            text = (row.get(c) or "").strip()
            try:
                v = float(text)
            except ValueError:
                raise ValueError(f"{where}: {c} must be a number, got {text!r}") from None
            if not math.isfinite(v):
                raise ValueError(f"{where}: {c} must be finite, got {text!r}")
            values[c] = v
        if not values["repeats"].is_integer() or values["repeats"] < 1:
            raise ValueError(f"{where}: repeats must be a whole number >= 1, got {row['repeats']!r}")
        if values["thrust_std_N"] <= 0:
            raise ValueError(f"{where}: thrust_std_N must be > 0 N (the spread of the repeats), "
                             f"got {row['thrust_std_N']!r}")
        _check_thrust(values["thrust_N"], where)
        _check_design(values, where)
        stroke = Stroke(values["rise_s"], values["fall_s"], values["hold_s"])
        out.append(Measurement(values["width_mm"], values["length_mm"], stroke, values["thrust_N"],
                               values["thrust_std_N"] / math.sqrt(values["repeats"]), source=f"{path}:{i}"))
    return out


def read_rig(path: Path) -> list[Measurement]:
    import xarray as xr

    with xr.open_dataset(path, engine="h5netcdf") as ds:
        ds = ds.load()
    where = f"rig file {str(path)!r}"
    for key in ("width_mm", "length_mm", "rise_s", "fall_s", "hold_s", "amplitude_deg"):
        if key not in ds.attrs:
            raise ValueError(f"{where}: attribute {key} is missing (record the feather with "
                             f"`rig measure --width-mm W --length-mm L`)")
    missing = [v for v in ("raw_force", "raw_phase", "raw_used", "raw_repeat", "repeat_thrust") if v not in ds]
    if missing:
        raise ValueError(f"{where}: variables {', '.join(missing)} are missing (measured before raw samples "
                         f"were kept?)")
    values = {k: float(ds.attrs[k]) for k in VALIDITY}
    _check_design(values, where)
    used = np.asarray(ds.raw_used.values).astype(bool)
    force = np.asarray(ds.raw_force.values, float)[used]
    phase = np.asarray(ds.raw_phase.values, float)[used]
    if force.size < 2 or not np.all(np.isfinite(force)) or not np.all(np.isfinite(phase)):
        raise ValueError(f"{where}: needs >= 2 finite used samples, got {force.size}")
    mean = float(force.mean())
    _check_thrust(mean, where)
    reps = np.asarray(ds.repeat_thrust.values, float)
    noise = _sample_noise(force, phase)
    if reps.size >= MIN_REPEATS_FOR_SPREAD:
        sigma = float(np.std(reps, ddof=1) / math.sqrt(reps.size))
    else:  # too few repeats to trust their spread: the load cell's noise, in the samples and in each tare
        tare_n = int(ds.attrs.get("tare_samples", 16))
        sigma = noise * math.sqrt(1.0 / force.size + 1.0 / (tare_n * reps.size))
    if not sigma > 0:
        raise ValueError(f"{where}: the repeats' spread is 0; cannot weigh this measurement")
    stroke = Stroke(values["rise_s"], values["fall_s"], values["hold_s"],
                    math.radians(float(ds.attrs["amplitude_deg"])), str(ds.attrs.get("shape", "cosine")))
    prof = np.asarray(ds.profile.values, float)
    n_bins = int(ds.sizes["phase"])
    bins = np.minimum((phase % 1.0 * n_bins).astype(int), n_bins - 1)  # as rig.measure bins them
    dev, dev_sigma = profile_errors(force, bins, n_bins, noise)
    stamp = float(ds.attrs.get("phase_stamp_s", PHASE_STAMP_S))  # a file may say its stamps are finer
    if not (math.isfinite(stamp) and 0 <= stamp < 0.1 * stroke.period):
        raise ValueError(f"{where}: phase_stamp_s must be in [0, period / 10), got {stamp!r}")
    at = (phase + 0.5 * stamp / stroke.period) % 1.0  # the middle of each sample's stamp interval
    return [Measurement(values["width_mm"], values["length_mm"], stroke, mean, sigma, at,
                        np.asarray(ds.phase.values, float), np.nanmean(prof, axis=0), bins, dev, dev_sigma,
                        source=str(path))]


def _sample_noise(force: np.ndarray, phase: np.ndarray) -> float:
    """The load cell's noise per sample [N]: neighbours in phase (over all cycles and repeats)
    differ by noise alone where the profile is smooth; the median absolute deviation ignores the
    few pairs astride its sharp peaks."""
    diff = np.diff(force[np.argsort(phase % 1.0, kind="stable")])
    return 1.4826 * float(np.median(np.abs(diff - np.median(diff)))) / math.sqrt(2.0)


def profile_errors(force: np.ndarray, bins: np.ndarray, n_bins: int, noise: float) -> tuple[np.ndarray, np.ndarray]:
    """The phase profile as deviations from the mean, with standard errors.

    The deviation d_b = (mean of bin b's samples) - (mean of all samples), not the bin means
    themselves: the mean is the thrust block's observation, and each repeat's tare error is common to
    all its bins, so the deviations carry the profile's shape without counting the mean twice or
    its tare. Standard error: the samples' noise ``noise`` [N] (``_sample_noise``, from the raw
    samples of all repeats) as noise sqrt(1/n_b - 1/N), n_b samples in the bin, N in all: the
    prediction is the model at the very phases of the bin's samples, so only their noise separates
    the two. Not the spread of the repeats' bin means: a repeat samples the same few phases in every
    cycle (80 per second is a whole number of samples per period), and repeats fall at different
    places in a bin, so on the peaks of a 0.1 s rise that spread measures where the samples fell, not
    the noise (22x the noise's standard error with 6 repeats, measured on tests/calibrate/profile_truth.py).

    Args: force (K,) [N], bins (K,) int. Returns (n_bins,) deviations and (n_bins,) standard errors
    [N]; NaN for a bin without samples.
    """
    n_b = np.bincount(bins, minlength=n_bins).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        dev = np.bincount(bins, force, minlength=n_bins) / n_b - force.mean()
        sig = noise * np.sqrt(np.clip(1.0 / n_b - 1.0 / force.size, 0.0, None))
    ok = (n_b > 0) & (sig > 0)
    return np.where(ok, dev, np.nan), np.where(ok, sig, np.nan)


def write_csv(path: str | Path, measurements: list[Measurement], repeats: int = 1) -> None:
    """Write ``measurements`` as a mean-thrust CSV (thrust_std_N = sigma_N sqrt(repeats)); atomic."""
    from featherstar.io import write_text_atomic

    lines = [",".join(CSV_COLUMNS)]
    for m in measurements:
        s = m.stroke
        lines.append(",".join(repr(float(v)) for v in (m.width_mm, m.length_mm, s.rise, s.fall, s.hold, m.thrust_N,
                                                        m.sigma_N * math.sqrt(repeats))) + f",{repeats}")
    write_text_atomic(path, "\n".join(lines) + "\n")
