"""Compiled time stepping of the feather chain, batched over designs.

Each design's period has four segments (rise, hold, fall, hold) with a whole number of equal
steps each, so that every jump of the stroke's acceleration falls on a step boundary. The step is
RK4 (``featherstar.integrate.rk4``, METHOD_RK4) or the linearly implicit Rosenbrock-W method
ROS34PW2 (``featherstar.feather.rosenbrock``, METHOD_ROSW), chosen per design. The right-hand
side is ``featherstar.feather.chain.rhs``; a linear ramp's corners pass their impulse to the
chain (``featherstar.feather.impulse``) at segment starts. Rows, states and outputs are laid
out in ``featherstar.feather.layout``.

numba's cache of these kernels is keyed by this file alone: after changing a function they call
(chain.py, impulse.py, rosenbrock.py, stroke/compiled.py) delete feather/__pycache__/kernel.*.nb*
or edit this file, or the old compiled code is loaded.
"""

from __future__ import annotations

import numba
import numpy as np

from featherstar.feather.chain import N_WORK, body_constants, rhs
from featherstar.feather.impulse import corner_impulse
from featherstar.feather.layout import (
    N_OUT, OUT_TIME, P_AMP, P_CYCLES, P_FALL, P_HOLD, P_NFALL, P_NHOLD, P_NRISE, P_RISE, P_SERVO, P_SHAPE, SERVO_ON,
)
from featherstar.feather.rosenbrock import F0, w_step
from featherstar.feather.rosenbrock import N_WORK_ROWS as W_WORK_ROWS
from featherstar.integrate.rk4 import K1, N_WORK_ROWS, make_step
from featherstar.stroke.compiled import segment_angle_rate_acc, stroke_segment
from featherstar.stroke.shapes import SHAPES

#: Angular rate [rad/s] beyond which a run is declared diverged (a real feather never nears it).
DIVERGED_RATE = 1.0e4

_LINEAR = SHAPES["linear"]

#: Integrator codes of integrate_batch (``featherstar.feather.simulate.INTEGRATORS`` names them).
METHOD_RK4 = 0
METHOD_ROSW = 1


@numba.njit(cache=True, inline="always")
def _derivative(t, y, dy, args):
    """The chain's right-hand side in the integrator's form; args = (seg, p, table, n, out, w, wm)."""
    seg, p, table, n, out, w, wm = args
    rhs(seg, t, y, p, table, n, dy, out, w, wm)


_step = make_step(_derivative)


@numba.njit(cache=True)
def _integrate_one(p, table, n, y0, samples, cycle_thrust, cycle_power, shapes, method):
    """``cycles`` periods from y0 with RK4 or ROS34PW2 (``method``); 0 on success, 1 if it diverged.

    samples: (cycles * S, N_OUT) at the start of steps spread evenly through each period;
    cycle_thrust, cycle_power: (cycles,) period means; shapes: (S, n) theta over the last period.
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
    m0 = np.empty((n, n))
    sm = np.empty((n, n))
    tmp = np.empty((2, n))
    out = np.empty(N_OUT)
    scratch = np.empty(N_OUT)
    w = np.empty((N_WORK, n))
    wm = np.empty((n, n))
    body_constants(p, n, w)
    per_cycle = samples.shape[0] // cycles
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
                rate = segment_angle_rate_acc(seg, 0.0, p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[1]
                if rate != prev_rate:
                    phi0 = segment_angle_rate_acc(seg, 0.0, p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[0]
                    corner_impulse(y, phi0, prev_rate, rate, p, n, w, wm)
                prev_rate = segment_angle_rate_acc(seg, seg_time[seg], p[P_RISE], p[P_FALL], p[P_AMP], _LINEAR)[1]
            args = (seg, p, table, n, scratch, w, wm)
            for j in range(ns):
                tloc = j * h
                rhs(seg, tloc, y, p, table, n, k[K1 if method == METHOD_RK4 else F0], out, w, wm)
                while next_sample < per_cycle and (next_sample * per_period) // per_cycle == step_index:
                    si = c * per_cycle + next_sample
                    for q in range(N_OUT - 1):
                        samples[si, q] = out[q]
                    samples[si, OUT_TIME] = t0 + seg_start + tloc
                    if c == cycles - 1:
                        for i in range(n):
                            shapes[next_sample, i] = y[i]
                    next_sample += 1
                if method == METHOD_RK4:
                    if not _step(tloc, h, y, k, args):
                        return 1
                elif not w_step(seg, tloc, h, y, p, table, n, k, scratch, w, wm, m0, sm, tmp):
                    return 1
                for i in range(n):
                    if abs(y[n + i]) > DIVERGED_RATE:
                        return 1
                step_index += 1
            seg_start += seg_time[seg]
        cycle_thrust[c] = (y[qi] - thrust_start) / period
        cycle_power[c] = (y[qi + 1] - power_start) / period
    return 0


@numba.njit(cache=True, parallel=True)
def integrate_batch(params, tables, n, y0, samples, cycle_thrust, cycle_power, shapes, status, methods):
    """Integrate every design (leading axis) in parallel; see _integrate_one for the arrays.

    params: (designs, N_PARAMS) rows; tables: (designs, 2, TABLE_POINTS) drag tables;
    y0: (designs, nstate) initial states; status: (designs,) int64, 1 where a design diverged;
    methods: (designs,) int64, METHOD_RK4 or METHOD_ROSW per design.
    """
    for d in numba.prange(params.shape[0]):
        status[d] = _integrate_one(params[d], tables[d], n, y0[d], samples[d], cycle_thrust[d],
                                   cycle_power[d], shapes[d], methods[d])


@numba.njit(cache=True)
def evaluate(t, y, p, table, n):
    """(dy, out) at one state: the right-hand side and the output channels (for tests, baselines)."""
    dy = np.empty(y.shape[0])
    out = np.empty(N_OUT)
    w = np.empty((N_WORK, n))
    body_constants(p, n, w)
    seg, tloc = stroke_segment(t, p[P_RISE], p[P_FALL], p[P_HOLD])
    rhs(seg, tloc, y, p, table, n, dy, out, w, np.empty((n, n)))
    return dy, out
