"""A design's plan, made once: which integrator steps it, how large its step is, how many whole
steps each of the stroke's segments takes, and what it costs. Everything else reads the plan: the
kernel's inputs and thread lanes (``featherstar.feather.simulate``), a sweep's chunks
(``featherstar.sweep.runner``) and the work estimate a command is checked against before it runs
(``featherstar.work``), as MuJoCo's MJX builds its model once (``put_model``).

Time step (``time_step``): the largest of the chain's natural frequencies, omega_max, bounds RK4's
stable step (|h omega| < rk4.IMAGINARY_AXIS_LIMIT = 2.83); RK4 takes
h <= STABILITY_FRACTION * 2.83 / omega_max (a margin below the limit; bending only lowers
omega_max), h <= min(rise, fall) / STEPS_PER_RAMP so every ramp is resolved, and with structural
damping also h <= STABILITY_FRACTION * 2.78 / (damping_time omega_max^2), the real-axis limit
(rk4.REAL_AXIS_LIMIT) of its overdamped modes. ROS34PW2's step (``rosw_step``) is set by accuracy
alone (docs/feather.md). ``dt_scale`` shrinks h further for convergence studies. Each of the
stroke's four segments then gets a whole number of steps (``segment_steps``), so that every jump
of the root acceleration falls on a step boundary (RK4 keeps its order) and cycle means are exact
quadratures.
"""

from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING

from featherstar.feather.linear import highest_frequency, mode_frequency
from featherstar.feather.params import FeatherParams
from featherstar.integrate import rk4
from featherstar.stroke import Stroke

if TYPE_CHECKING:
    from featherstar.feather.simulate import SimulationOptions

#: Fraction of RK4's stability limits taken (``featherstar.integrate.rk4``). Bending lowers the
#: chain's highest frequency (tests/feather/test_rk4_step.py), so the straight chain's omega_max
#: bounds it; the margin covers the velocity forces' share of the Jacobian. On the paper grid
#: (384 designs, each forced to RK4, 10 cycles, amplitude 40 and 80 deg, against RK4 at a quarter
#: of the step) every fraction up to 0.9 was stable in air and up to 1.0 in water; in air at 1.0
#: (|h omega| = 2.83, just past 2 sqrt(2)) the 45 x 80 mm, 0.1/0.5/0.5 s design grew without
#: bound. At 0.8 the worst design was 0.014 % off in water and 0.023 % in air (at 0.6, the value
#: before: 0.014 % and 0.022 %; the worst designs are held by their ramps), and p* takes 25 % fewer
#: steps (2430 against 3230).
STABILITY_FRACTION = 0.8
#: RK4 time steps per ramp (rise, fall) at least.
STEPS_PER_RAMP = 40
#: ROS34PW2 steps per ramp at least, and the largest phase [rad] per step (h omega) of wet mode
#: ROSW_RESOLVED_MODE (the modes above it are barely excited; its L-stability damps them): set
#: by accuracy against RK4 at an eighth of its step over the paper grid, every design forced to
#: ROS34PW2 (benchmarks/bench_feather.py). The shorter ramp sets the error: its corners set the
#: higher modes ringing for the rest of the period. Worst design at 50 steps per ramp: 0.121 %
#: whatever the phase from 0.2 to 1.0 rad; at 45: 0.157 % (0.065 % under auto); at 40: 0.206 %.
#: The phase bound guards long, smooth ramps and free ringing: 0.2 rad (31 steps per period of
#: mode 2) in a gas or vacuum, where the chain rings for many periods (air, 16 grid designs:
#: 0.056 % at worst at 0.2, 0.133 % at 0.5; vacuum: the mean root force, which momentum makes 0,
#: 1.5e-5 of its peak at 0.2, 7.8e-5 at 0.5), ROSW_MODE_PHASE_LIQUID in a liquid (density >=
#: LIQUID_DENSITY), whose drag and added mass damp the ringing within a few periods: on the paper
#: grid in water the worst error is the same from 0.2 to 1.0 rad, and 0.5 takes 14 % fewer steps.
ROSW_STEPS_PER_RAMP = 45
ROSW_RESOLVED_MODE = 2
ROSW_MODE_PHASE = 0.2
ROSW_MODE_PHASE_LIQUID = 0.5
LIQUID_DENSITY = 500.0
#: Cost of a ROS34PW2 step over an RK4 step (4 right-hand sides, the forces once more for f_t in
#: ramps and 4 O(n) stage solves, against 4 right-hand sides; measured on the paper grid, CPU
#: time per step: 4.5 us against 3.0 us; 1.4-1.6 change the grid's time by under 1 %).
ROSW_COST_RATIO = 1.5
#: Largest h * servo bandwidth with ROS34PW2 (the servo loop is in its explicit part).
ROSW_SERVO_FRACTION = 0.5


def time_step(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> float:
    """The largest step [s] of one design with its integrator (``design_integrator``), before
    whole steps per segment (module docstring)."""
    if design_integrator(feather, stroke, opts) != "rk4":
        return rosw_step(feather, stroke, opts) * opts.dt_scale
    return rk4_step(feather, stroke, opts) * opts.dt_scale


def design_integrator(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> str:
    """"rk4" or "rosw" for one design: opts.integrator, or with "auto" the cheaper of the two at
    its own step (ROS34PW2 where RK4's stability would force a step ROSW_COST_RATIO times smaller
    than ROS34PW2's accuracy step); RK4 with a servo model or linear ramps."""
    if opts.integrator != "auto":
        return opts.integrator
    if opts.servo is not None:
        # The servo's rate limit switches (non-smooth), which neither method resolves at its
        # order: p* with the servo is 5.4 % off at ROS34PW2's step, 1.6 % at RK4's (both against
        # RK4 at an eighth of its step). auto keeps RK4 there, as before.
        return "rk4"
    if stroke.shape == "linear":
        # A linear ramp's corners give the chain an impulse, which sets every mode ringing; the
        # L-stable method damps the unresolved ones, and that energy is missing from the root
        # force: 16 paper-grid designs with linear ramps in water were up to 7.5 % off RK4 at an
        # eighth of its step under ROS34PW2 (cosine ramps: 0.05 %). RK4 resolves every mode.
        return "rk4"
    cheaper = rk4_step(feather, stroke, opts) * ROSW_COST_RATIO < rosw_step(feather, stroke, opts)
    return "rosw" if cheaper else "rk4"


def rk4_step(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> float:
    """RK4's step [s]: its stability on the chain's highest mode, and the ramps' resolution."""
    omega = highest_frequency(feather, opts.medium, opts.added_mass)
    h = min(STABILITY_FRACTION * rk4.IMAGINARY_AXIS_LIMIT / omega, min(stroke.rise, stroke.fall) / STEPS_PER_RAMP)
    if feather.damping_time > 0:
        # Overdamped high modes have real eigenvalues near -damping_time * omega^2.
        h = min(h, STABILITY_FRACTION * rk4.REAL_AXIS_LIMIT / (feather.damping_time * omega**2))
    return h


def rosw_step(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> float:
    """ROS34PW2's step [s], set by accuracy alone (its L-stability damps the unresolved high
    modes, so nothing here grows with N): each ramp in ROSW_STEPS_PER_RAMP steps at least, and
    at most ROSW_MODE_PHASE [rad] per step of wet mode ROSW_RESOLVED_MODE."""
    mode = min(ROSW_RESOLVED_MODE, feather.elements)
    # The shorter ramp's resolution holds for the whole period (``segment_steps``).
    phase = ROSW_MODE_PHASE_LIQUID if opts.medium.density >= LIQUID_DENSITY else ROSW_MODE_PHASE
    h = min(phase / mode_frequency(feather, opts.medium, mode, opts.added_mass),
            min(stroke.rise, stroke.fall) / ROSW_STEPS_PER_RAMP)
    if opts.servo is not None:
        # The servo's position loop is in the explicit part: keep h * bandwidth well inside the
        # explicit stages' stability.
        h = min(h, ROSW_SERVO_FRACTION / opts.servo.bandwidth)
    return h


def segment_steps(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> tuple[int, int, int]:
    """Steps in the rise, in each hold and in the fall of one design's period. One step for the
    whole period, the shorter ramp's: a fast ramp's corners set the chain ringing in its higher
    modes, and a coarser step in the hold or the ramp after it (tried: each segment at its own
    step) put ROS34PW2 up to 1.1 % off RK4 at an eighth of its step."""
    return _whole_steps(stroke, time_step(feather, stroke, opts), opts.samples_per_cycle)


#: The chain size whose step counts as one unit of work (``DesignPlan.work``).
REFERENCE_ELEMENTS = 10


@dataclasses.dataclass(frozen=True)
class DesignPlan:
    """How one design is integrated, and what that costs.

    Attributes:
        integrator: "rk4" or "rosw" (``design_integrator``).
        step: the largest step [s] before whole steps per segment (``time_step``).
        segment_steps: (rise, hold, fall) whole steps of each segment (``segment_steps``; a hold
            comes twice per period).
        cycles: stroke periods simulated; elements: the chain's N.
    """

    integrator: str
    step: float
    segment_steps: tuple[int, int, int]
    cycles: int
    elements: int

    @property
    def period_steps(self) -> int:
        """Time steps in one period."""
        rise, hold, fall = self.segment_steps
        return rise + 2 * hold + fall

    @property
    def steps(self) -> int:
        """Time steps of the whole run."""
        return self.period_steps * self.cycles

    @property
    def cost(self) -> float:
        """The kernel's work for this design, in RK4 steps of its own chain: a ROS34PW2 step
        counts ROSW_COST_RATIO. What balances the kernel's threads among designs of one N."""
        return self.steps * (ROSW_COST_RATIO if self.integrator == "rosw" else 1.0)

    @property
    def sweep_cost(self) -> float:
        """``cost`` x N: what orders a sweep's designs of different N into chunks of equal cost."""
        return self.cost * self.elements

    @property
    def work(self) -> float:
        """The run's steps in steps of a REFERENCE_ELEMENTS chain (a step of N elements costs
        (N / 10)^2 of them: the mass-matrix solve, ``featherstar.work``): what --max-steps checks."""
        return float(self.steps) * max(1.0, (self.elements / REFERENCE_ELEMENTS) ** 2)


def plan_design(feather: FeatherParams, stroke: Stroke, opts: SimulationOptions) -> DesignPlan:
    """The plan of one design under ``opts`` (its integrator, step and step counts, computed once)."""
    integrator = design_integrator(feather, stroke, opts)
    base = rosw_step(feather, stroke, opts) if integrator == "rosw" else rk4_step(feather, stroke, opts)
    step = base * opts.dt_scale
    return DesignPlan(integrator, step, _whole_steps(stroke, step, opts.samples_per_cycle), opts.cycles,
                      feather.elements)


def _whole_steps(stroke: Stroke, step: float, samples_per_cycle: int) -> tuple[int, int, int]:
    """(rise, hold, fall) whole steps of at most ``step`` [s], at least one per output sample."""
    counts = rk4.segment_steps((stroke.rise, stroke.hold, stroke.fall), step)
    per_period = counts[0] + 2 * counts[1] + counts[2]
    if per_period < samples_per_cycle:  # at least one step per output sample
        scale = math.ceil(samples_per_cycle / per_period)
        counts = [c * scale for c in counts]
    return counts[0], counts[1], counts[2]
