"""Compiled time stepping of the feather chain, batched over designs.

Each design's period has four segments (rise, hold, fall, hold) with a whole number of equal
steps each, so that every jump of the stroke's acceleration falls on a step boundary. The step is
RK4 (``featherstar.integrate.rk4``, METHOD_RK4) or the linearly implicit Rosenbrock-W method
ROS34PW2 (``featherstar.feather.rosenbrock``, METHOD_ROSW), chosen per design. The right-hand
side is ``featherstar.feather.chain.rhs``; a linear ramp's corners pass their impulse to the
chain (``featherstar.feather.impulse``) at segment starts. Rows, states and outputs are laid
out in ``featherstar.feather.layout``.

The chain's mass solves are O(n) (``featherstar.feather.chain.chain_solve``), so neither method
forms or factors a matrix. numba's cache of these kernels is keyed by this file alone: after
changing a function they call (chain.py, impulse.py, rosenbrock.py, stroke/compiled.py,
hydro/drag_kernel.py) delete feather/__pycache__/kernel.*.nb* or edit this file, or the old
compiled code is loaded.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.feather.chain import N_WORK, body_constants, rhs
from featherstar.feather.impulse import corner_impulse
from featherstar.feather.layout import (
    N_OUT, OUT_TIME, P_AMP, P_CYCLES, P_FALL, P_HOLD, P_NFALL, P_NHOLD, P_NRISE, P_RISE, P_SERVO, P_SHAPE, P_TOL,
    SERVO_ON,
)
from featherstar.feather.rosenbrock import F0, w_prepare, w_step, w_trial
from featherstar.feather.rosenbrock import N_WORK_ROWS as W_WORK_ROWS
from featherstar.integrate.fastmath import FASTMATH
from featherstar.integrate.rk4 import K1, N_WORK_ROWS, make_step
from featherstar.stroke.compiled import segment_angle_rate_acc, stroke_segment
from featherstar.stroke.shapes import SHAPES

#: Angular rate [rad/s] beyond which a run is declared diverged (a real feather never nears it).
DIVERGED_RATE = 1.0e4

_LINEAR = SHAPES["linear"]

#: Integrator codes of a design (``featherstar.feather.simulate.INTEGRATORS`` names them).
METHOD_RK4 = 0
METHOD_ROSW = 1

#: Step-size control of the adaptive ROS34PW2, a PI controller (Gustafsson 1991; Hairer & Wanner
#: II, sec. IV.8): h_new = h * SAFETY * err^-PI_ALPHA * err_prev^PI_BETA with
#: PI_ALPHA = 0.7 / 3, PI_BETA = 0.4 / 3 (the embedded solution is of order 2, so the local error
#: estimate is O(h^3)); after a rejection h * SAFETY * err^(-1/3); the factor limited to
#: [FAC_MIN, FAC_MAX] (and to at most 1 right after a rejection).
SAFETY = 0.9
PI_ALPHA = 0.7 / 3.0
PI_BETA = 0.4 / 3.0
FAC_MIN = 0.2
FAC_MAX = 4.0
#: Smallest step [s] relative to the period before a run is declared failed.
MIN_STEP_FRACTION = 1e-9
#: Row of the stats array (designs, N_STATS): accepted steps, rejected steps, largest step [s].
ST_STEPS, ST_REJECTED, ST_MAX_STEP = range(3)
N_STATS = 3


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _derivative(t, y, dy, args):
    """The chain's right-hand side in the integrator's form; args = (seg, p, table, n, out, w, wm)."""
    seg, p, table, n, out, w, wm = args
    rhs(seg, t, y, p, table, n, dy, out, w, wm)


_step = make_step(_derivative)


@numba.njit(cache=True, fastmath=FASTMATH)
def _corner(y, seg, prev_rate, p, n, w, wm):
    """At the start of segment seg: a linear ramp's corner impulse (if its rate jumps there, from
    prev_rate); returns the rate at the segment's end (the next corner's rate before)."""
    rate = segment_angle_rate_acc(seg, 0.0, p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[1]
    if rate != prev_rate:
        phi0 = segment_angle_rate_acc(seg, 0.0, p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[0]
        corner_impulse(y, phi0, prev_rate, rate, p, n, w, wm)
    seg_end = p[P_RISE] if seg == 0 else (p[P_FALL] if seg == 2 else p[P_HOLD])
    return segment_angle_rate_acc(seg, seg_end, p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[1]


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _no_corner(y, seg, prev_rate, p, n, w, wm):
    """``_corner`` of the families without corner impulses (cosine ramps, or a servo): nothing to
    apply. A kernel built with it never compiles the impulse (about 4 s of a first run's compile)."""
    return prev_rate


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _advance_rk4(seg, tloc, h, y, p, table, n, k, scratch, w, tmp, args):
    """One RK4 step (k[K1] holds the derivative at its start); False if it failed."""
    return _step(tloc, h, y, k, args)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _advance_rosw(seg, tloc, h, y, p, table, n, k, scratch, w, tmp, args):
    """One fixed ROS34PW2 step (k[F0] holds the derivative at its start); False if it failed."""
    return w_step(seg, tloc, h, y, p, table, n, k, scratch, w, tmp)


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _fixed_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, advance, first_row, corner):
    """``cycles`` periods from y0 with fixed steps of one method: ``advance`` (_advance_rk4 or
    _advance_rosw) steps, row ``first_row`` (K1 or F0) of the work array takes the derivative at a
    step's start, ``corner`` (_corner, or _no_corner where no design has linear corners) applies a
    linear ramp's corner impulses; 0 on success, 1 if it diverged.

    samples: (cycles * S, N_OUT) at the start of steps spread evenly through each period;
    cycle_thrust, cycle_power: (cycles,) period means; shapes: (S, n) theta over the last period;
    stats: (N_STATS,) filled with the step counts and the largest step.
    """
    cycles = int(p[P_CYCLES])
    seg_steps = (int(p[P_NRISE]), int(p[P_NHOLD]), int(p[P_NFALL]), int(p[P_NHOLD]))
    seg_time = (p[P_RISE], p[P_HOLD], p[P_FALL], p[P_HOLD])
    per_period = seg_steps[0] + seg_steps[1] + seg_steps[2] + seg_steps[3]
    period = seg_time[0] + seg_time[1] + seg_time[2] + seg_time[3]
    nstate = y0.shape[0]
    qi = nstate - 2
    y = y0.copy()
    k = np.empty((max(N_WORK_ROWS, W_WORK_ROWS), nstate))
    tmp = np.empty((2, n))
    out = np.empty(N_OUT)
    scratch = np.empty(N_OUT)
    w = np.empty((N_WORK, n))
    wm = np.empty((n, n))
    body_constants(p, n, w)
    per_cycle = samples.shape[0] // cycles
    stats[ST_STEPS] = cycles * per_period
    stats[ST_REJECTED] = 0.0
    stats[ST_MAX_STEP] = 0.0
    for seg in range(4):
        if seg_steps[seg] > 0:
            stats[ST_MAX_STEP] = max(stats[ST_MAX_STEP], seg_time[seg] / seg_steps[seg])
    # A linear ramp's rate jumps at its corners (the chain starts at rest); without a servo the
    # root follows that jump and the chain gets its impulse (corner_impulse).
    linear_corners = int(p[P_SHAPE]) == _LINEAR and p[P_SERVO] != SERVO_ON
    prev_rate = 0.0
    for c in range(cycles):
        thrust_start = y[qi]
        power_start = y[qi + 1]
        t0 = c * period
        step_index = 0
        next_sample = 0
        seg_start = 0.0
        for seg in range(4):
            ns = seg_steps[seg]
            if ns == 0:
                continue
            h = seg_time[seg] / ns
            if linear_corners:
                prev_rate = corner(y, seg, prev_rate, p, n, w, wm)
            args = (seg, p, table, n, scratch, w, wm)
            for j in range(ns):
                tloc = j * h
                rhs(seg, tloc, y, p, table, n, k[first_row], out, w, wm)
                while next_sample < per_cycle and (next_sample * per_period) // per_cycle == step_index:
                    si = c * per_cycle + next_sample
                    for q in range(N_OUT - 1):
                        samples[si, q] = out[q]
                    samples[si, OUT_TIME] = t0 + seg_start + tloc
                    if c == cycles - 1:
                        for i in range(n):
                            shapes[next_sample, i] = y[i]
                    next_sample += 1
                if not advance(seg, tloc, h, y, p, table, n, k, scratch, w, tmp, args):
                    return 1
                for i in range(n):
                    if abs(y[n + i]) > DIVERGED_RATE:
                        return 1
                step_index += 1
            seg_start += seg_time[seg]
        cycle_thrust[c] = (y[qi] - thrust_start) / period
        cycle_power[c] = (y[qi + 1] - power_start) / period
    return 0


# One compiled function per method and corner handling, so that a command compiles only what it
# runs. They are plain functions, not made by a factory: numba keys a cached closure by a pickle of
# its values, which differs from process to process for a compiled function, so a closure never
# loads.
@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_rk4(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _fixed_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _advance_rk4, K1,
                       _no_corner)


@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_rk4_corners(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _fixed_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _advance_rk4, K1,
                       _corner)


@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_rosw(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _fixed_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _advance_rosw, F0,
                       _no_corner)


@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_rosw_corners(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _fixed_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _advance_rosw, F0,
                       _corner)


@numba.njit(cache=True, fastmath=FASTMATH)
def _record(samples, shapes, si, k, last_cycle, out, time, y, n):
    """Sample si of the run (k of its cycle) at time [s]: the outputs out, and y's angles into
    shapes in the last cycle."""
    for q in range(N_OUT - 1):
        samples[si, q] = out[q]
    samples[si, OUT_TIME] = time
    if last_cycle:
        for i in range(n):
            shapes[k, i] = y[i]


@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _adaptive_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, corner):
    """``cycles`` periods from y0 with ROS34PW2 under local error control (tolerance p[P_TOL]);
    0 on success, 1 if it diverged (or its step fell below MIN_STEP_FRACTION of the period).

    Steps end on every segment's end (the stroke's corners, where the root's acceleration jumps
    and a linear ramp's impulse applies). Output samples sit at their exact times
    k * period / S: a sample inside a step is the outputs at the cubic Hermite interpolant of
    the step's ends (y, f at both; error O(h^4), below the method's own), one right-hand side
    each; a sample on a corner belongs to the segment it starts. Arrays as for _fixed_body, and
    ``corner`` as there.
    """
    cycles = int(p[P_CYCLES])
    tol = p[P_TOL]
    seg_time = (p[P_RISE], p[P_HOLD], p[P_FALL], p[P_HOLD])
    period = seg_time[0] + seg_time[1] + seg_time[2] + seg_time[3]
    nstate = y0.shape[0]
    qi = nstate - 2
    y = y0.copy()
    ynew = np.empty(nstate)
    ya = np.empty(nstate)
    fa = np.empty(nstate)
    yi = np.empty(nstate)
    fi = np.empty(nstate)
    kw = np.empty((W_WORK_ROWS, nstate))
    tmp = np.empty((2, n))
    out = np.empty(N_OUT)
    scratch = np.empty(N_OUT)
    w = np.empty((N_WORK, n))
    wm = np.empty((n, n))
    body_constants(p, n, w)
    per_cycle = samples.shape[0] // cycles
    dt_sample = period / per_cycle
    snap = 1e-9 * period  # a sample this close to a step's end is taken there
    h_min = MIN_STEP_FRACTION * period
    linear_corners = int(p[P_SHAPE]) == _LINEAR and p[P_SERVO] != SERVO_ON
    prev_rate = 0.0
    h_prop = p[P_RISE] / max(int(p[P_NRISE]), 1)  # the first trial step: the fixed-step rule's
    accepted = 0
    rejected = 0
    h_largest = 0.0
    err_prev = 1.0
    for c in range(cycles):
        thrust_start = y[qi]
        power_start = y[qi + 1]
        t0 = c * period
        last_cycle = c == cycles - 1
        next_sample = 0
        seg_start = 0.0
        for seg in range(4):
            seg_len = seg_time[seg]
            if seg_len == 0.0:
                continue
            if linear_corners:
                prev_rate = corner(y, seg, prev_rate, p, n, w, wm)
            seg_end_abs = seg_start + seg_len
            tloc = 0.0
            ta = 0.0
            h = 0.0
            while True:
                # f and the outputs at (tloc, y): the step's F0, the end of the last step.
                rhs(seg, tloc, y, p, table, n, kw[F0], out, w, wm)
                if tloc < seg_len:
                    w_prepare(seg, tloc, y, p, table, n, kw, w)
                # Samples inside the last step (ta, tloc), from the Hermite interpolant.
                while (next_sample < per_cycle and h > 0.0 and next_sample * dt_sample < seg_start + tloc - snap
                       and next_sample * dt_sample < seg_end_abs - snap):
                    ts = next_sample * dt_sample - seg_start
                    th = (ts - ta) / h
                    h00 = (1.0 + 2.0 * th) * (1.0 - th) ** 2
                    h10 = th * (1.0 - th) ** 2
                    h01 = th * th * (3.0 - 2.0 * th)
                    h11 = th * th * (th - 1.0)
                    for q in range(nstate):
                        yi[q] = h00 * ya[q] + h10 * h * fa[q] + h01 * y[q] + h11 * h * kw[F0, q]
                    rhs(seg, ts, yi, p, table, n, fi, scratch, w, wm)
                    _record(samples, shapes, c * per_cycle + next_sample, next_sample, last_cycle, scratch,
                            t0 + next_sample * dt_sample, yi, n)
                    next_sample += 1
                # A sample at tloc itself (not at the segment's end: that one starts the next).
                if (next_sample < per_cycle and abs(seg_start + tloc - next_sample * dt_sample) <= snap
                        and next_sample * dt_sample < seg_end_abs - snap):
                    _record(samples, shapes, c * per_cycle + next_sample, next_sample, last_cycle, out,
                            t0 + next_sample * dt_sample, y, n)
                    next_sample += 1
                if tloc >= seg_len:
                    break
                rest = seg_len - tloc
                reject_before = False
                while True:
                    if h_prop >= rest:
                        h = rest
                    elif h_prop > 0.5 * rest:
                        h = 0.5 * rest  # two even steps rather than one long and one tiny
                    else:
                        h = h_prop
                    err = w_trial(seg, tloc, h, y, ynew, p, table, n, kw, scratch, w, tmp, tol)
                    if err <= 1.0:
                        break
                    rejected += 1
                    fac = SAFETY * err ** (-1.0 / 3.0) if math.isfinite(err) else FAC_MIN
                    h_prop = h * min(1.0, max(FAC_MIN, fac))
                    reject_before = True
                    if h_prop < h_min:
                        return 1
                accepted += 1
                h_largest = max(h_largest, h)
                for q in range(nstate):
                    ya[q] = y[q]
                    fa[q] = kw[F0, q]
                    y[q] = ynew[q]
                for i in range(n):
                    if abs(y[n + i]) > DIVERGED_RATE:
                        return 1
                err = max(err, 1e-6)
                fac = SAFETY * err ** (-PI_ALPHA) * err_prev ** PI_BETA
                err_prev = err
                fac = min(FAC_MAX, max(FAC_MIN, fac))
                if reject_before:
                    fac = min(fac, 1.0)
                if h == rest or h == 0.5 * rest:
                    # A step shortened to the segment's end: keep the controller's longer proposal.
                    h_prop = max(h_prop, h * fac) if fac >= 1.0 else h * fac
                else:
                    h_prop = h * fac
                ta = tloc
                tloc = seg_len if h == rest else tloc + h
            seg_start += seg_len
        cycle_thrust[c] = (y[qi] - thrust_start) / period
        cycle_power[c] = (y[qi + 1] - power_start) / period
    stats[ST_STEPS] = accepted
    stats[ST_REJECTED] = rejected
    stats[ST_MAX_STEP] = h_largest
    return 0


@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_adaptive(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _adaptive_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _no_corner)


@numba.njit(cache=True, fastmath=FASTMATH)
def _integrate_adaptive_corners(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats):
    return _adaptive_body(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, stats, _corner)


# The batch kernels: kernel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes,
# status, stats, order, lanes) runs designs order[lanes[l]:lanes[l + 1]] one after another in lane
# l, the lanes in parallel (one per thread, of about equal cost: ``balanced_lanes``) or, in the
# serial kernels, one after another.
#
# params: (designs, N_PARAMS) rows; tables: (designs, 2, TABLE_POINTS) drag tables;
# y0: (designs, nstate) initial states; status: (designs,) int64, 1 where a design diverged;
# stats: (designs, N_STATS) float, the steps taken (ST_*); order: int64 indices of the designs
# to run (a subset: the others are left alone); lanes: (L + 1,) int64 bounds into order.
# Written out per family (see _integrate_rk4 for why not by a factory).
@numba.njit(cache=True, fastmath=FASTMATH, inline="always")
def _lanes(integrate, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order, lanes):
    for lane in numba.prange(lanes.shape[0] - 1):
        for q in range(lanes[lane], lanes[lane + 1]):
            d = order[q]
            status[d] = integrate(params[d], tables[d], n, y0[d], samples[d], cycle_thrust[d], cycle_power[d],
                                  shapes[d], stats[d])


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_rk4(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order, lanes):
    _lanes(_integrate_rk4, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
           lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_rk4_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                       lanes):
    _lanes(_integrate_rk4, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
           lanes)


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_rosw(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order, lanes):
    _lanes(_integrate_rosw, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
           lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_rosw_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                        lanes):
    _lanes(_integrate_rosw, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
           lanes)


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_adaptive(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order, lanes):
    _lanes(_integrate_adaptive, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats,
           order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_adaptive_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                            lanes):
    _lanes(_integrate_adaptive, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats,
           order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_rk4_corners(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                      lanes):
    _lanes(_integrate_rk4_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_rk4_corners_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
                               stats, order, lanes):
    _lanes(_integrate_rk4_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_rosw_corners(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                       lanes):
    _lanes(_integrate_rosw_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_rosw_corners_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
                                stats, order, lanes):
    _lanes(_integrate_rosw_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH)
def batch_adaptive_corners(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                           lanes):
    _lanes(_integrate_adaptive_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def batch_adaptive_corners_parallel(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
                                    stats, order, lanes):
    _lanes(_integrate_adaptive_corners, params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status,
           stats, order, lanes)


#: Family codes: fixed-step RK4, fixed-step ROS34PW2, ROS34PW2 under error control; each again
#: with linear ramps' corner impulses (+ CORNERS).
FAMILY_RK4, FAMILY_ROSW, FAMILY_ADAPTIVE = 0, 1, 2
CORNERS = 3
FAMILY_NAMES = {FAMILY_RK4: "RK4", FAMILY_ROSW: "ROS34PW2", FAMILY_ADAPTIVE: "adaptive ROS34PW2"}
FAMILY_NAMES.update({code + CORNERS: f"{name}, linear ramps" for code, name in list(FAMILY_NAMES.items())})
#: The batch kernels, (family, parallel) -> kernel; each compiles (or loads) on its first use only, so
#: a command compiles what it runs: one design runs serially, a batch in parallel lanes, and a
#: cosine stroke never compiles the corner impulse.
BATCH_KERNELS = {
    (FAMILY_RK4, False): batch_rk4, (FAMILY_RK4, True): batch_rk4_parallel,
    (FAMILY_ROSW, False): batch_rosw, (FAMILY_ROSW, True): batch_rosw_parallel,
    (FAMILY_ADAPTIVE, False): batch_adaptive, (FAMILY_ADAPTIVE, True): batch_adaptive_parallel,
    (FAMILY_RK4 + CORNERS, False): batch_rk4_corners, (FAMILY_RK4 + CORNERS, True): batch_rk4_corners_parallel,
    (FAMILY_ROSW + CORNERS, False): batch_rosw_corners, (FAMILY_ROSW + CORNERS, True): batch_rosw_corners_parallel,
    (FAMILY_ADAPTIVE + CORNERS, False): batch_adaptive_corners,
    (FAMILY_ADAPTIVE + CORNERS, True): batch_adaptive_corners_parallel,
}


def families(methods: np.ndarray, tolerances: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Each design's family: METHOD_ROSW with a tolerance > 0 is adaptive, else its fixed method;
    plus CORNERS where ``corners`` (linear ramps without a servo: ``has_corners``)."""
    fam = np.where(methods == METHOD_RK4, FAMILY_RK4, FAMILY_ROSW)
    fam = np.where((methods == METHOD_ROSW) & (tolerances > 0.0), FAMILY_ADAPTIVE, fam)
    return (fam + np.where(corners, CORNERS, 0)).astype(np.int64)


def has_corners(params: np.ndarray) -> np.ndarray:
    """(designs,) bool of parameter rows (designs, N_PARAMS): a linear ramp whose rate jumps reach
    the chain (no servo between), so that the kernel applies corner impulses."""
    return (params[:, P_SHAPE].astype(np.int64) == _LINEAR) & (params[:, P_SERVO] != SERVO_ON)


def balanced_lanes(costs: np.ndarray, count: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, lanes) for ``integrate_batch``: the designs of estimated costs ``costs`` (designs,)
    dealt into ``count`` lanes of about equal total cost, the dearest first, each to the lane
    with the least cost so far (longest-processing-time rule; within 4/3 of the best split)."""
    count = max(1, min(int(count), costs.shape[0]))
    members: list[list[int]] = [[] for _ in range(count)]
    totals = np.zeros(count)
    for d in np.argsort(-costs, kind="stable"):
        lane = int(np.argmin(totals))
        members[lane].append(int(d))
        totals[lane] += costs[d]
    order = np.array([d for m in members for d in m], dtype=np.int64)
    lanes = np.concatenate([[0], np.cumsum([len(m) for m in members])]).astype(np.int64)
    return order, lanes


@numba.njit(cache=True, fastmath=FASTMATH)
def evaluate(t, y, p, table, n):
    """(dy, out) at one state: the right-hand side and the output channels (for tests, baselines)."""
    dy = np.empty(y.shape[0])
    out = np.empty(N_OUT)
    w = np.empty((N_WORK, n))
    body_constants(p, n, w)
    seg, tloc = stroke_segment(t, p[P_RISE], p[P_FALL], p[P_HOLD])
    rhs(seg, tloc, y, p, table, n, dy, out, w, np.empty((n, n)))
    return dy, out
