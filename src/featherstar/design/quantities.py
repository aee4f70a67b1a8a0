"""Every quantity a user gives, once: its name and unit, the factor to SI, the SI field it sets,
its default, its physical range with the reason, and where they differ a narrower plausible range
(what a model file may hold) and the bounds and scan of a fit.

Everything else is derived from this table: the ranges every flag and config file is checked
against (``RANGES``), the design parameter table (``featherstar.design.parameters.PARAMETERS``),
the model file's ``[feather]`` keys (``featherstar.model.schema.FEATHER_KEYS``) and the fit
parameters (``featherstar.calibrate.parameters.FIT_PARAMETERS``). Ranges are wide (they refuse what
is not a feather, a stroke or a run of this robot, not unusual designs). Imports nothing heavy, so
parsers can use it at start-up.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from featherstar import constants
from featherstar.design.presets import P_STAR

#: Factors from the edge units to SI: mm -> m, GPa -> Pa, deg -> rad.
MM, GPA, DEG = 1e-3, 1e9, math.pi / 180.0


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


@dataclasses.dataclass(frozen=True)
class FitBounds:
    """How a fit treats a quantity: ``low``, ``high`` its bounds (the prior's support), ``scan``
    the coarse scan's values, ``scale`` a typical size (steps, the Jacobian's conditioning), all
    in edge units."""

    low: float
    high: float
    scan: tuple[float, ...]
    scale: float


@dataclasses.dataclass(frozen=True)
class Quantity:
    """One quantity (see the module docstring).

    Attributes:
        name: edge name with its unit (``modulus_gpa``); unit: that unit ("" for counts and factors).
        to_si: factor from the edge unit to SI.
        low, high, reason, low_open, integer: the physical range (``range``).
        description: a few words for messages and plot labels.
        target, field: the object (``feather``, ``stroke``) and its SI attribute the quantity sets,
            or None for a quantity of a run or a device.
        default: the value [edge unit] when nothing sets it, or None.
        plausible: (low, high) [edge unit] a model file may hold, where narrower than the physical
            range; plausible_reason says why.
        fit: the fit's bounds and scan, for a quantity a fit can determine.
    """

    name: str
    unit: str
    to_si: float
    low: float
    high: float
    reason: str
    description: str
    low_open: bool = False
    integer: bool = False
    target: str | None = None
    field: str | None = None
    default: Any = None
    plausible: tuple[float, float] | None = None
    plausible_reason: str = ""
    fit: FitBounds | None = None

    @property
    def range(self) -> Range:
        """The physical range, as every flag and config file checks it."""
        return Range(self.name, self.low, self.high, self.reason, self.low_open, self.integer)

    @property
    def plausible_range(self) -> tuple[float, float]:
        """(low, high) a model file may hold: ``plausible``, else the physical range."""
        return self.plausible if self.plausible is not None else (self.low, self.high)

    @property
    def label(self) -> str:
        """``Young's modulus [GPa]``; the description alone for a unitless quantity."""
        return f"{self.description} [{self.unit}]" if self.unit else self.description

    def si(self, value: float) -> float:
        """The SI value of ``value`` [edge unit]."""
        return float(value) * self.to_si


_SWEEP_OR_RUN = "the run's cost is also checked by --max-steps"
_POLYMERS = ("polymer sheets' tensile moduli lie within 0.01-100 GPa: outside, a value is in the wrong "
             "unit (e.g. Pa written for GPa)")

_QUANTITIES = (
    Quantity("width_mm", "mm", MM, 1.0, 500.0, "narrower than 1 mm is a fibre, not a strip (strip-theory added mass "
             "and flat-plate drag do not apply); wider than 0.5 m is not a feather of this robot", "width",
             target="feather", field="width", default=P_STAR.width / MM),
    Quantity("length_mm", "mm", MM, 5.0, 1000.0, "a feather of this robot is centimetres long; beyond 1 m it is not "
             "a feather", "length", target="feather", field="length", default=P_STAR.length / MM),
    Quantity("thickness_mm", "mm", MM, 0.01, 10.0, "a sheet from 10 um foil to 10 mm plate; thicker is a beam, not "
             "a feather", "thickness", target="feather", field="thickness",
             default=constants.FEATHER_THICKNESS / MM),
    Quantity("modulus_gpa", "GPa", GPA, 1e-4, 1000.0, "from soft silicone (0.1 MPa) to diamond (about 1000 GPa)",
             "Young's modulus", target="feather", field="youngs_modulus",
             default=constants.POLYPROPYLENE_YOUNGS_MODULUS / GPA, plausible=(0.01, 100.0),
             plausible_reason=_POLYMERS,
             # polypropylene's handbook 1.1-1.55 GPa, issue 9's search range 0.8-3 GPa, room beyond for other
             # sheets; the scan is coarse over it because thrust is not monotone in E (p*: 10.7 mN at 1.3 GPa,
             # 5.4 at 1.6), so a local fit from the default alone can land in the wrong basin
             fit=FitBounds(0.3, 5.0, (0.8, 1.0, 1.2, 1.45, 1.7, 2.0, 2.4, 3.0), 1.0)),
    Quantity("density_kg_m3", "kg/m^3", 1.0, 10.0, 25000.0, "from foam to the densest metals (osmium 22,590 kg/m^3)",
             "density", target="feather", field="density", default=constants.POLYPROPYLENE_DENSITY,
             plausible=(100.0, 20000.0), plausible_reason="solid sheets' densities"),
    Quantity("added_mass_coefficient", "", 1.0, 0.0, 5.0, "a factor on strip theory's added mass; 0-5 already "
             "allows gross departures", "added-mass coefficient", target="feather", field="added_mass_coefficient",
             default=1.0, fit=FitBounds(0.2, 3.0, (0.6, 1.0, 1.4), 1.0)),
    Quantity("drag_scale", "", 1.0, 0.0, 10.0, "a factor on the textbook drag law; 0-10 already allows gross "
             "departures", "drag scale", target="feather", field="drag_scale", default=1.0,
             fit=FitBounds(0.2, 5.0, (0.6, 1.0, 1.6), 1.0)),
    Quantity("damping_time_s", "s", 1.0, 0.0, 10.0, "structural damping of a plastic sheet is far below 10 s",
             "structural damping time", target="feather", field="damping_time", default=0.0,
             plausible=(0.0, 1.0), plausible_reason="a plastic's loss factor of a few per cent gives ~1e-3 s",
             # Kelvin-Voigt times 0-0.5 s: plastics' loss factors of a few per cent give ~1e-3 s at 1 Hz
             fit=FitBounds(0.0, 0.5, (0.0, 0.005, 0.02), 0.01)),
    Quantity("elements", "", 1.0, 2, 400, "the chain's time step shrinks as 1/N^2 and each step costs more with N: "
             "above a few hundred elements a run takes hours, and 10 are within 1 % of beam theory", "elements",
             integer=True, target="feather", field="elements"),
    Quantity("fluid_density_kg_m3", "kg/m^3", 1.0, 0.01, 15000.0, "a fluid from thin gas to mercury (13,534 kg/m^3); "
             "for no fluid use --medium vacuum", "fluid density"),
    Quantity("rise_s", "s", 1.0, 0.0, 60.0, "a ramp takes more than 0 s and a flapping stroke under a minute",
             "rise time", low_open=True, target="stroke", field="rise", default=P_STAR.rise),
    Quantity("fall_s", "s", 1.0, 0.0, 60.0, "a ramp takes more than 0 s and a flapping stroke under a minute",
             "fall time", low_open=True, target="stroke", field="fall", default=P_STAR.fall),
    Quantity("hold_s", "s", 1.0, 0.0, 60.0, "a hold of a flapping stroke lasts under a minute", "hold time",
             target="stroke", field="hold", default=P_STAR.hold),
    Quantity("amplitude_deg", "deg", DEG, 0.0, 90.0, "no stroke at 0 deg; the feather holder cannot turn past 90 deg",
             "amplitude", low_open=True, target="stroke", field="amplitude",
             default=constants.MAX_STROKE_AMPLITUDE_DEG),
    Quantity("cycles", "", 1.0, 1, 100000, f"at least one stroke period; {_SWEEP_OR_RUN}", "stroke periods",
             integer=True),
    Quantity("drag_coefficient", "", 1.0, 0.0, 100.0, "flat-plate coefficients are of order 1 (2.0 for a long plate)",
             "drag coefficient"),
    Quantity("inflow_m_s", "m/s", 1.0, -constants.MAX_INFLOW_M_S, constants.MAX_INFLOW_M_S,
             "the robot swims at mm/s to cm/s; a stream past 1 m/s needs time steps the stroke does not set",
             "inflow speed"),
    Quantity("servo_s_per_60deg", "s/60deg", 1.0, 0.001, 10.0, "hobby servos turn 60 deg in 0.05-1 s",
             "servo speed"),
    Quantity("servo_stall_torque_N_m", "N m", 1.0, 1e-5, 100.0, "hobby servos give 0.01-5 N m",
             "servo stall torque"),
    Quantity("duration_s", "s", 1.0, 0.0, 86400.0, "a run lasts more than 0 s and at most a day; its cost is also "
             "checked by --max-steps", "duration", low_open=True),
    Quantity("dt_s", "s", 1.0, 0.0, 0.1, "a step longer than 0.1 s cannot follow a stroke (0.1 s ramps)", "time step",
             low_open=True),
    Quantity("reply_timeout_s", "s", 1.0, 0.0, 60.0, "a board answers within milliseconds; a minute is a dead link",
             "reply timeout", low_open=True),
    Quantity("offset_deg", "deg", DEG, -90.0, 90.0, "the servo turns at most 90 deg either way of its centre",
             "servo offset"),
    Quantity("servo_pulse_us", "us", 1e-6, 500, 2500, "hobby servos take pulses of 0.5-2.5 ms (the firmware's limits)",
             "servo pulse", integer=True),
    Quantity("servo_trim_us", "us", 1e-6, -300, 300, "the firmware trims a servo's centre by at most 300 us",
             "servo trim", integer=True),
    Quantity("min_gain", "", 1.0, 0.0, 1.0, "a fraction of the miss", "minimum gain"),
    Quantity("horizon_s", "s", 1.0, 0.0, 1000.0, "longer than any swim of this robot (the source's ran 25-60 s); the "
             "Gramian of its integrators grows as T^3", "horizon", low_open=True),
    Quantity("fps", "1/s", 1.0, 1, 240, "an animation plays at 1 to 240 frames per second", "frame rate",
             integer=True),
    # Quantities of measurement, tracking and runs (flags of rig, calibrate, track, compare, device,
    # optimize, sweep): each with the range a real value lies in, so no flag takes 1e308.
    Quantity("youngs_modulus_pa", "Pa", 1.0, 1e5, 1e12, "the modulus_gpa range (0.1 MPa to 1000 GPa) in Pa",
             "Young's modulus", low_open=False),
    Quantity("periodic_tolerance", "", 1.0, 0.0, 1.0, "a relative drift of the cycle mean, at most 100 %",
             "periodic tolerance", low_open=True),
    Quantity("counts_per_newton", "1/N", 1.0, 1.0, 1e9, "an HX711's 24-bit counts per newton of a load cell "
             "lie within 1e2-1e7", "load-cell scale", low_open=False),
    Quantity("shape_sigma_m", "m", 1.0, 0.0, 0.1, "a tracked shape point errs by less than a feather's length",
             "shape error", low_open=True),
    Quantity("angle_sigma_deg", "deg", 1.0, 0.0, 180.0, "an angle error beyond 180 deg says nothing",
             "angle error", low_open=True),
    Quantity("position_sigma_mm", "mm", 1.0, 0.0, 1000.0, "a tracked position errs by less than a metre",
             "position error", low_open=True),
    Quantity("max_offset_s", "s", 1.0, 0.0, 3600.0, "a stroke start within an hour of the track's start",
             "largest time offset", low_open=True),
    Quantity("scheduler_timeout_s", "s", 1.0, 0.0, 3600.0, "a Dask scheduler answers within seconds; after "
             "an hour it is not there", "scheduler timeout", low_open=True),
    Quantity("heading_deg", "deg", 1.0, -360.0, 360.0, "a heading is an angle: more than one turn either way "
             "is a typo", "heading"),
    Quantity("px_per_m", "1/m", 1.0, 0.0, 1e7, "a camera sees its plane at 1e2-1e6 pixels per metre",
             "image scale", low_open=True),
    Quantity("ruler_m", "m", 1.0, 0.0, 100.0, "a ruler on the tank plane spans at most the tank (metres, not "
             "millimetres)", "ruler length", low_open=True),
    Quantity("video_time_s", "s", 1.0, 0.0, 86400.0, "a time within a video of at most a day", "video time"),
    Quantity("host_time_s", "s", 1.0, 0.0, 1e10, "a host clock reading (Unix time, about 1.8e9 s in 2026)",
             "host time"),
    Quantity("window_s", "s", 1.0, 0.0, 60.0, "a smoothing window of at most a minute", "time window",
             low_open=True),
    Quantity("max_speed_m_s", "m/s", 1.0, 0.0, 10.0, "the robot swims at millimetres per second; 10 m/s is a "
             "speedboat", "largest speed", low_open=True),
    Quantity("clock_offset_s", "s", 1.0, -86400.0, 86400.0, "two clocks of one experiment differ by less than "
             "a day", "clock offset"),
    Quantity("us_per_deg", "us/deg", 1.0, 0.0, 100.0, "hobby servos move 5-20 us per degree", "servo scale",
             low_open=True),
    Quantity("cma_sigma0", "", 1.0, 0.0, 0.5, "CMA-ES's first step on the unit cube, at most half of it",
             "initial step", low_open=True),
    Quantity("reach_fraction", "", 1.0, 0.0, 1.0, "a fraction of the commanded amplitude", "least reach"),
    Quantity("robot_offset_m", "m", 1.0, -1.0, 1.0, "a point of this robot lies within a metre of its centre of "
             "gravity", "body offset"),
    Quantity("tank_m", "m", 1.0, 0.0, 100.0, "a tank of this robot is metres wide", "tank size", low_open=True),
    Quantity("pixel", "px", 1.0, -1e5, 1e5, "a video frame is at most 100,000 pixels across", "pixel"),
    Quantity("goal_m", "m", 1.0, -1000.0, 1000.0, "a swim of this robot covers metres, not kilometres",
             "goal coordinate"),
    Quantity("layer_thrust_N", "N", 1.0, 0.0, 10.0, "a feather of this robot pushes with millinewtons; 10 N "
             "would tear it off", "thrust per feather"),
    Quantity("max_evaluations", "", 1.0, 1, 10000, "a local fit converges in tens of residual evaluations; one "
             "not converged after 10,000 will not (each evaluation simulates every design or file)",
             "residual evaluations per local fit", integer=True),
    Quantity("eq8_weight", "", 1.0, -1e6, 1e6, "eq. 8's weights set a ranking: their ratios matter, beyond 1e6 "
             "they only lose precision", "eq. 8 weight"),
)

#: Every quantity by edge name.
QUANTITIES: dict[str, Quantity] = {q.name: q for q in _QUANTITIES}
#: Every physical range by edge name (what ``featherstar.cli_types.quantity`` and config files check).
RANGES: dict[str, Range] = {q.name: q.range for q in _QUANTITIES}
#: The model file's ``[feather]`` keys, in the file's order (a model file sets the feather's material
#: and its hydrodynamic factors, never its planform, which the design gives).
MODEL_FILE_KEYS = ("modulus_gpa", "density_kg_m3", "thickness_mm", "added_mass_coefficient", "drag_scale",
                   "damping_time_s")
