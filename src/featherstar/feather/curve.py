"""The thrust-speed curve of one feather: its mean thrust, power and efficiency against the stream.

A paddle's counterpart of a propeller's open-water curve. The robot's forward speed U is a stream
of speed U against the thrust (``SimulationOptions.inflow``); a drag-based paddle loses thrust as
U grows (the power stroke's speed relative to the water falls, the recovery's rises), and the
speed where the mean thrust reaches 0 bounds what the feather alone can drive. Every speed is one
design of a single batch (``simulate(..., inflows=speeds)``).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Sequence

import numpy as np

from featherstar.feather.params import FeatherParams
from featherstar.stroke import Stroke

if TYPE_CHECKING:
    import xarray as xr

    from featherstar.feather.simulate import SimulationOptions

#: Most speeds in one curve (each is a simulation).
MAX_SPEEDS = 1001


def speed_range(text: str) -> tuple[float, ...]:
    """``START:STOP:COUNT`` [m/s] -> COUNT evenly spaced speeds from START to STOP (both
    included); ValueError naming the text and what was expected."""
    parts = text.split(":")
    if len(parts) != 3:
        raise ValueError(f"needs START:STOP:COUNT (speeds in m/s and a count), got {text!r}")
    try:
        start, stop = float(parts[0]), float(parts[1])
        count = int(parts[2])
    except ValueError:
        raise ValueError(f"needs START:STOP:COUNT with numbers START, STOP and a whole COUNT, got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise ValueError(f"START and STOP must be finite, got {text!r}")
    if not 2 <= count <= MAX_SPEEDS:
        raise ValueError(f"COUNT must be a whole number in [2, {MAX_SPEEDS}], got {parts[2]!r}")
    if start >= stop:
        raise ValueError(f"START must be below STOP, got {text!r}")
    return tuple(float(u) for u in np.linspace(start, stop, count))


def zero_thrust_speed(speed: np.ndarray, thrust: np.ndarray) -> float:
    """The lowest speed [m/s] at which the mean thrust falls through 0 (linear interpolation
    between the two speeds around it); NaN when it does not within the curve."""
    for i in range(len(speed) - 1):
        a, b = thrust[i], thrust[i + 1]
        if a > 0.0 >= b:
            return float(speed[i] + (speed[i + 1] - speed[i]) * a / (a - b))
    return math.nan


def curve_drift(remaining_drift: np.ndarray, thrust: np.ndarray) -> np.ndarray:
    """Each speed's remaining drift (``simulate``'s, relative to its own mean thrust) relative to
    the curve's largest |thrust| instead: near the zero-thrust speed a drift relative to the
    thrust itself is meaningless (a tiny drift over a mean near 0)."""
    return remaining_drift * np.abs(thrust) / max(float(np.max(np.abs(thrust))), 1e-300)


def thrust_speed_curve(feather: FeatherParams, stroke: Stroke, options: SimulationOptions,
                       speeds: Sequence[float]) -> xr.Dataset:
    """The design's mean thrust, actuator power and efficiency at each stream speed.

    Returns a Dataset over ``inflow`` (speeds [m/s], increasing): mean_thrust [N] (last cycle),
    mean_power [W] (root torque x root rate, last cycle), efficiency (T U / P; NaN at U = 0),
    remaining_drift (``simulate``'s, relative to the curve's largest |thrust|) and periodic (that
    drift within ``simulate``'s tolerance), and the attribute
    zero_thrust_speed_m_s (NaN when the thrust stays positive).
    """
    import xarray as xr

    from featherstar.feather.simulate import PERIODIC_TOLERANCE, simulate

    u = np.sort(np.asarray(speeds, dtype=float))
    if len(u) < 2 or np.any(np.diff(u) == 0.0):
        raise ValueError(f"a curve needs at least two distinct speeds, got {u.tolist()}")
    ds = simulate(feather, stroke, options, inflows=list(u))
    thrust = ds.mean_thrust.values
    zero = zero_thrust_speed(u, thrust)
    drift = curve_drift(ds.remaining_drift.values, thrust)

    def var(values, units: str, long_name: str):
        return ("inflow", np.asarray(values), {"units": units, "long_name": long_name})

    return xr.Dataset(
        data_vars=dict(
            mean_thrust=var(thrust, "N", "mean thrust of the last cycle"),
            mean_power=var(ds.mean_servo_power.values, "W", "mean actuator power (root torque x rate), last cycle"),
            efficiency=var(ds.efficiency.values, "1", "propulsive efficiency T U / P (NaN at U = 0)"),
            remaining_drift=var(drift, "1", "estimated remaining drift of the cycle means, relative to the "
                                             "curve's largest |thrust|"),
            periodic=var(drift <= PERIODIC_TOLERANCE, "1", "remaining drift within the periodic tolerance"),
        ),
        coords=dict(inflow=("inflow", u, {"units": "m s-1", "long_name": "speed of the stream against the "
                                                                             "thrust (the swimming speed)"})),
        attrs=dict(ds.attrs, zero_thrust_speed_m_s=zero, width_m=feather.width, length_m=feather.length,
                   thickness_m=feather.thickness, youngs_modulus_Pa=feather.youngs_modulus,
                   elements=feather.elements, rise_s=stroke.rise, fall_s=stroke.fall, hold_s=stroke.hold,
                   amplitude_rad=stroke.amplitude),
    )


def plot_curve(curve: xr.Dataset, path) -> object:
    """Thrust and power against the stream speed, with the zero-thrust speed marked."""
    from featherstar.figures import pyplot, save_figure

    plt = pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    u = curve.inflow.values * 1e3
    ax1.plot(u, curve.mean_thrust.values * 1e3, "o-", ms=3)
    ax1.axhline(0.0, color="k", lw=0.8)
    zero = curve.attrs["zero_thrust_speed_m_s"]
    if math.isfinite(zero):
        ax1.axvline(zero * 1e3, color="C3", ls="--", lw=1, label=f"zero thrust at {zero * 1e3:.1f} mm/s")
        ax1.legend(loc="upper right")
    ax1.set_ylabel("mean thrust [mN]")
    ax1.grid(alpha=0.3)
    ax2.plot(u, curve.mean_power.values * 1e3, "o-", ms=3, color="C1", label="actuator power")
    ax2.set_ylabel("mean power [mW]")
    ax2.set_xlabel("stream speed against the thrust U [mm/s]")
    ax2.grid(alpha=0.3)
    eff = ax2.twinx()
    eff.plot(u, curve.efficiency.values, "s--", ms=3, color="C2", label="efficiency T U / P")
    eff.set_ylabel("efficiency T U / P")
    lines = ax2.get_legend_handles_labels()[0] + eff.get_legend_handles_labels()[0]
    ax2.legend(lines, [ln.get_label() for ln in lines], loc="upper left")
    ax1.set_title("thrust-speed curve")
    return save_figure(fig, path, dpi=120)
