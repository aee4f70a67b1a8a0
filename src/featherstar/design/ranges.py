"""The physical range of every quantity a user gives (edge units), each with its reason.

One table for the command line (``featherstar.cli_types.quantity``), config files
(``design.parameters.Parameter.validate``) and anything else that takes a design: a value
outside its range is refused with the range and the reason, before any work starts. Ranges are
wide (they refuse what is not a feather, a stroke or a run of this robot, not unusual designs).
Imports nothing heavy, so parsers can use it at start-up.
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class Range:
    """A closed range [low, high] in edge units (``low_open``: (low, high]).

    Attributes:
        name: edge name with its unit (``width_mm``).
        low, high: the bounds [edge unit].
        reason: why values outside are refused (one short clause, shown in the error).
        low_open: exclude ``low`` itself (e.g. a time > 0).
        integer: only whole numbers (counts).
    """

    name: str
    low: float
    high: float
    reason: str
    low_open: bool = False
    integer: bool = False

    def check(self, value: float | int, where: str = "") -> float | int:
        """Return ``value`` (int for counts); ValueError naming it, the range and the reason."""
        bad_type = isinstance(value, bool) or not isinstance(value, (int, float))
        if not bad_type and self.integer and not float(value).is_integer():
            bad_type = True
        if bad_type or not math.isfinite(value) or value > self.high or value < self.low or (
                self.low_open and value == self.low):
            span = f"{'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"
            kind = "an integer" if self.integer else "a finite number"
            raise ValueError(f"{where + ': ' if where else ''}{self.name} must be {kind} in {span} "
                             f"({self.reason}), got {value!r}")
        return int(value) if self.integer else float(value)


_RANGES = (
    Range("width_mm", 1.0, 500.0, "narrower than 1 mm is a fibre, not a strip (strip-theory added mass and "
          "flat-plate drag do not apply); wider than 0.5 m is not a feather of this robot", low_open=False),
    Range("length_mm", 5.0, 1000.0, "a feather of this robot is centimetres long; beyond 1 m it is not a feather"),
    Range("thickness_mm", 0.01, 10.0, "a sheet from 10 um foil to 10 mm plate; thicker is a beam, not a feather"),
    Range("modulus_gpa", 1e-4, 1000.0, "from soft silicone (0.1 MPa) to diamond (about 1000 GPa)"),
    Range("density_kg_m3", 10.0, 25000.0, "from foam to the densest metals (osmium 22,590 kg/m^3)"),
    Range("fluid_density_kg_m3", 0.01, 15000.0, "a fluid from thin gas to mercury (13,534 kg/m^3); "
          "for no fluid use --medium vacuum"),
    Range("elements", 2, 400, "the chain's time step shrinks as 1/N^2 and each step costs more with N: above a "
          "few hundred elements a run takes hours, and 10 are within 1 % of beam theory", integer=True),
    Range("rise_s", 0.0, 60.0, "a ramp takes more than 0 s and a flapping stroke under a minute", low_open=True),
    Range("fall_s", 0.0, 60.0, "a ramp takes more than 0 s and a flapping stroke under a minute", low_open=True),
    Range("hold_s", 0.0, 60.0, "a hold of a flapping stroke lasts under a minute"),
    Range("amplitude_deg", 0.0, 90.0, "no stroke at 0 deg; the feather holder cannot turn past 90 deg",
          low_open=True),
    Range("damping_time_s", 0.0, 10.0, "structural damping of a plastic sheet is far below 10 s"),
    Range("cycles", 1, 100000, "at least one stroke period; the run's cost is also checked by --max-steps",
          integer=True),
    Range("drag_coefficient", 0.0, 100.0, "flat-plate coefficients are of order 1 (2.0 for a long plate)"),
    Range("servo_s_per_60deg", 0.001, 10.0, "hobby servos turn 60 deg in 0.05-1 s"),
    Range("servo_stall_torque_N_m", 1e-5, 100.0, "hobby servos give 0.01-5 N m"),
    Range("duration_s", 0.0, 86400.0, "a run lasts more than 0 s and at most a day; its cost is also checked "
          "by --max-steps", low_open=True),
    Range("dt_s", 0.0, 0.1, "a step longer than 0.1 s cannot follow a stroke (0.1 s ramps)", low_open=True),
    Range("reply_timeout_s", 0.0, 60.0, "a board answers within milliseconds; a minute is a dead link",
          low_open=True),
    Range("offset_deg", -90.0, 90.0, "the servo turns at most 90 deg either way of its centre"),
    Range("servo_pulse_us", 500, 2500, "hobby servos take pulses of 0.5-2.5 ms (the firmware's limits)",
          integer=True),
    Range("servo_trim_us", -300, 300, "the firmware trims a servo's centre by at most 300 us", integer=True),
    Range("min_gain", 0.0, 1.0, "a fraction of the miss"),
    Range("horizon_s", 0.0, 1000.0, "longer than any swim of this robot (the source's ran 25-60 s); the "
          "Gramian of its integrators grows as T^3", low_open=True),
    Range("fps", 1, 240, "an animation plays at 1 to 240 frames per second", integer=True),
)

#: Every range by edge name.
RANGES: dict[str, Range] = {r.name: r for r in _RANGES}
