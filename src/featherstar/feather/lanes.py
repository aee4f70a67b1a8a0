"""Fixed-step RK4 and ROS34PW2 for many designs in lock-step: SIMD across designs.

A lane group steps ``width`` designs of one element count n together, one time step per
iteration for all of them, with the right-hand side and solves of ``featherstar.feather.
lanes_rhs`` (lane axis last, vectorised by LLVM). Each lane keeps its own schedule (segment,
step in it, step size, cycle, output samples), so designs with different step counts share
the iterations; when a lane's design ends (or diverges) the lane takes the next design of its
group's queue, so that lanes stay full until the queue runs dry. The arithmetic per design is
that of ``featherstar.feather.kernel._fixed_body`` with ``_advance_rk4`` or ``_advance_rosw``:
results equal the scalar kernels' to round-off (tests/feather/test_lanes.py).

The batch kernels take the scalar batch kernels' arguments less the drag tables (the lanes run
power-law drag only: ``lanes_rhs.lane_eligible``), plus the width: ``order[bounds[g]:bounds[g +
1]]`` is group g's queue (dearest first), the groups run in parallel (one per thread).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from featherstar.feather.chain import N_WORK, W_C, W_C0, W_QF, W_Q, W_S, W_S0, W_SFAC
from featherstar.feather.kernel import DIVERGED_RATE, N_STATS, ST_MAX_STEP, ST_REJECTED, ST_STEPS
from featherstar.feather.lanes_rhs import (
    N_ACC, N_ROOT, body_constants_lanes, chain_factor_lanes, generalised_forces_lanes, mass_solve_lanes, rhs_lanes,
    w_solve_lanes,
)
from featherstar.feather.layout import (
    N_OUT, N_PARAMS, OUT_TIME, P_CYCLES, P_ETA, P_FALL, P_HOLD, P_K, P_NFALL, P_NHOLD, P_NRISE, P_RISE,
)
from featherstar.feather.rosenbrock import A_T, C_STAGE, C_T, F0, FS, FT, FT_DELTA, G_STAGE, GAMMA, M_T, STAGE, STAGES
from featherstar.integrate import noalias
from featherstar.integrate.fastmath import FASTMATH

#: The lane loops' decorator: noalias (``featherstar.integrate.noalias``), numpy error model.
_LANE_JIT = noalias.njit(cache=True, fastmath=FASTMATH)

#: Designs per lane group at most (``group_width``): 32 lanes are 8 AVX2 vectors per quantity.
#: LLVM's loop vectoriser leaves loops of fewer than 8 iterations scalar; on the paper grid (one
#: busy core of this 2-core EPYC) widths 8, 16, 32 ran 2.1x, 2.8x, 3.0x the scalar kernels
#: (benchmarks/bench_lanes.py).
DEFAULT_WIDTH = 32
#: Rows of the integrators' work array (lanes' K (rows, nstate, L)): RK4's K1..K4, its stage
#: state in row 4; ROS34PW2's rows are rosenbrock's (F0, U1..U4, STAGE, FS, FT).
K_ROWS = 8
_RK_STAGE = 4
_U = (1, 2, 3, 4)

METHOD_RK4 = 0
METHOD_ROSW = 1


@_LANE_JIT
def _axpy(dst, y, c, h, x):
    """dst = y + c h x per lane ((nstate, L) rows that do not overlap; h (L,))."""
    for q in range(y.shape[0]):
        for l in range(y.shape[1]):
            dst[q, l] = y[q, l] + c * h[l] * x[q, l]


@_LANE_JIT
def _rk4_combine(y, h, k1, k2, k3, k4, finite):
    """y += h / 6 (k1 + 2 k2 + 2 k3 + k4) per lane; finite[l] False where lane l is not finite."""
    for l in range(y.shape[1]):
        finite[l] = True
    for q in range(y.shape[0]):
        for l in range(y.shape[1]):
            v = y[q, l] + h[l] / 6.0 * (k1[q, l] + 2.0 * k2[q, l] + 2.0 * k3[q, l] + k4[q, l])
            y[q, l] = v
            if not math.isfinite(v):
                finite[l] = False


@numba.njit(cache=True, fastmath=FASTMATH)
def _rk4_advance(seg, tloc, h, y, p, n, k, scr, w, acc, root, tst, finite):
    """One RK4 step of every lane (k[0] holds f at the step's start), as integrate.rk4's step."""
    lanes = y.shape[1]
    # The stages in a loop: one call site of the right-hand side, inlined once (as integrate.rk4).
    for stage in range(3):
        c = 1.0 if stage == 2 else 0.5
        for l in range(lanes):
            tst[l] = tloc[l] + c * h[l]
        _axpy(k[_RK_STAGE], y, c, h, k[stage])
        rhs_lanes(seg, tst, k[_RK_STAGE], p, n, k[stage + 1], scr, w, acc, root)
    _rk4_combine(y, h, k[0], k[1], k[2], k[3], finite)


@_LANE_JIT
def _stage_state(stage, y, st, u1, u2, u3):
    """ROS34PW2's stage state y + sum_j A_T[st, j] u_j (j < st)."""
    for q in range(y.shape[0]):
        for l in range(y.shape[1]):
            v = y[q, l] + A_T[st, 0] * u1[q, l]
            if st > 1:
                v += A_T[st, 1] * u2[q, l]
            if st > 2:
                v += A_T[st, 2] * u3[q, l]
            stage[q, l] = v


@_LANE_JIT
def _stage_rhs(r, fs, ft, h, st, u1, u2, u3):
    """ROS34PW2's stage right-hand side f + sum_j C_T[st, j] / h u_j + h G_STAGE[st] f_t."""
    for q in range(r.shape[0]):
        for l in range(r.shape[1]):
            v = fs[q, l] + C_T[st, 0] / h[l] * u1[q, l]
            if st > 1:
                v += C_T[st, 1] / h[l] * u2[q, l]
            if st > 2:
                v += C_T[st, 2] / h[l] * u3[q, l]
            r[q, l] = v + h[l] * G_STAGE[st] * ft[q, l]


@_LANE_JIT
def _rosw_combine(y, u1, u2, u3, u4, finite):
    """y += sum_j M_T[j] u_j per lane; finite[l] False where lane l is not finite."""
    for l in range(y.shape[1]):
        finite[l] = True
    for q in range(y.shape[0]):
        for l in range(y.shape[1]):
            v = y[q, l] + M_T[0] * u1[q, l]
            v += M_T[1] * u2[q, l]
            v += M_T[2] * u3[q, l]
            v += M_T[3] * u4[q, l]
            y[q, l] = v
            if not math.isfinite(v):
                finite[l] = False


@numba.njit(cache=True, fastmath=FASTMATH)
def _rosw_advance(seg, tloc, h, y, p, n, k, scr, w, acc, root, tst, finite, lanew, tmp):
    """One ROS34PW2 step of every lane (k[F0] holds f at the step's start, w the rows rhs left
    there), as rosenbrock.w_step; lanew (6, L) per-lane scratch."""
    nstate = y.shape[0]
    lanes = y.shape[1]
    # w_prepare: M0, and f_t by a forward difference in the ramps (0 in the holds).
    ft = k[FT]
    any_ramp = False
    for l in range(lanes):
        lanew[0, l] = FT_DELTA * min(p[P_RISE, l], p[P_FALL, l])
        tst[l] = tloc[l] + lanew[0, l]
        if seg[l] == 0 or seg[l] == 2:
            any_ramp = True
    for j in range(n):
        for l in range(lanes):
            w[W_C0, j, l] = w[W_C, j, l]
            w[W_S0, j, l] = w[W_S, j, l]
            ft[n + j, l] = w[W_QF, j, l]
    if any_ramp:
        generalised_forces_lanes(seg, tst, y, p, n, w, acc, root)
        for j in range(n):
            for l in range(lanes):
                ft[j, l] = (w[W_Q, j, l] - ft[n + j, l]) / lanew[0, l]
        mass_solve_lanes(n, w, W_C0, W_S0, ft[:n], acc)
    for j in range(n):
        for l in range(lanes):
            ramp = seg[l] == 0 or seg[l] == 2
            ft[n + j, l] = ft[j, l] if ramp and any_ramp else 0.0
            ft[j, l] = 0.0
    for q in range(2 * n, nstate):
        for l in range(lanes):
            ft[q, l] = 0.0
    # w_stages
    for l in range(lanes):
        s = 1.0 / (h[l] * GAMMA)
        lanew[1, l] = s
        lanew[2, l] = (1.0 + p[P_ETA, l] * s) * p[P_K, l] / (s * s)  # chain_factor's kappa
        inv_s2 = 1.0 / (s * s)
        lanew[3, l] = inv_s2
        lanew[4, l] = (1.0 + p[P_ETA, l] * s) * p[P_K, l] * inv_s2  # w_solve's kappa
    chain_factor_lanes(n, w, W_C0, W_S0, lanew[2], W_SFAC, acc)
    for st in range(STAGES):
        r = k[_U[st]]
        if st == 0:
            _axpy(r, k[F0], G_STAGE[0], h, ft)
        else:
            _stage_state(k[STAGE], y, st, k[_U[0]], k[_U[1]], k[_U[2]])
            for l in range(lanes):
                tst[l] = tloc[l] + C_STAGE[st] * h[l]
            rhs_lanes(seg, tst, k[STAGE], p, n, k[FS], scr, w, acc, root)
            _stage_rhs(r, k[FS], ft, h, st, k[_U[0]], k[_U[1]], k[_U[2]])
        w_solve_lanes(n, lanew[1], lanew[3], lanew[4], p, r, w, tmp, acc)
    _rosw_combine(y, k[_U[0]], k[_U[1]], k[_U[2]], k[_U[3]], finite)


@numba.njit(cache=True, fastmath=FASTMATH)
def _first_segment(seg_steps, l, start):
    """The first segment from ``start`` with steps in lane l (4 if none)."""
    seg = start
    while seg < 4 and seg_steps[seg, l] == 0:
        seg += 1
    return seg


@numba.njit(cache=True, fastmath=FASTMATH)
def _group(method, params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, queue, width):
    """Run the designs of ``queue`` (indices into the batch arrays) in ``width`` lanes."""
    if queue.shape[0] == 0:
        return
    nstate = y0.shape[1]
    qi = nstate - 2
    per_cycle = samples.shape[1] // max(1, cycle_thrust.shape[1])
    lanes = width
    p = np.zeros((N_PARAMS, lanes))
    y = np.zeros((nstate, lanes))
    k = np.zeros((K_ROWS, nstate, lanes))
    w = np.zeros((N_WORK, n, lanes))
    acc = np.zeros((N_ACC, lanes))
    root = np.zeros((N_ROOT, lanes))
    out = np.zeros((N_OUT, lanes))
    scr = np.zeros((N_OUT, lanes))
    tmp = np.zeros((n, lanes))
    lanew = np.zeros((6, lanes))
    tst = np.zeros(lanes)
    finite = np.zeros(lanes, dtype=np.bool_)
    seg = np.zeros(lanes, dtype=np.int64)
    tloc = np.zeros(lanes)
    h = np.zeros(lanes)
    design = np.full(lanes, -1, dtype=np.int64)
    last = np.full(lanes, -1, dtype=np.int64)
    cycle = np.zeros(lanes, dtype=np.int64)
    jstep = np.zeros(lanes, dtype=np.int64)
    step_index = np.zeros(lanes, dtype=np.int64)
    next_sample = np.zeros(lanes, dtype=np.int64)
    seg_start = np.zeros(lanes)
    thrust_start = np.zeros(lanes)
    power_start = np.zeros(lanes)
    seg_steps = np.zeros((4, lanes), dtype=np.int64)
    seg_time = np.zeros((4, lanes))
    per_period = np.zeros(lanes, dtype=np.int64)
    period = np.ones(lanes)
    cycles = np.zeros(lanes, dtype=np.int64)
    taken = 0
    active = 0
    # Fill the lanes (a lane without a design steps a copy of a loaded one, unrecorded).
    for l in range(lanes):
        if taken < queue.shape[0]:
            _load(queue[taken], l, params, n, y0, p, y, w, seg_steps, seg_time, per_period, period, cycles, stats)
            design[l] = queue[taken]
            last[l] = queue[taken]
            taken += 1
            active += 1
        elif taken > 0:
            d = queue[taken - 1]
            _load(d, l, params, n, y0, p, y, w, seg_steps, seg_time, per_period, period, cycles, stats)
            last[l] = d
        _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample, seg_start,
                     thrust_start, power_start)
        cycle[l] = 0
    while active > 0:
        rhs_lanes(seg, tloc, y, p, n, k[0], out, w, acc, root)
        for l in range(lanes):
            d = design[l]
            if d < 0:
                continue
            c = cycle[l]
            while next_sample[l] < per_cycle and (next_sample[l] * per_period[l]) // per_cycle == step_index[l]:
                si = c * per_cycle + next_sample[l]
                for q in range(N_OUT - 1):
                    samples[d, si, q] = out[q, l]
                samples[d, si, OUT_TIME] = c * period[l] + seg_start[l] + tloc[l]
                if c == cycles[l] - 1:
                    for i in range(n):
                        shapes[d, next_sample[l], i] = y[i, l]
                next_sample[l] += 1
        if method == METHOD_RK4:
            _rk4_advance(seg, tloc, h, y, p, n, k, scr, w, acc, root, tst, finite)
        else:
            _rosw_advance(seg, tloc, h, y, p, n, k, scr, w, acc, root, tst, finite, lanew, tmp)
        for l in range(lanes):
            d = design[l]
            done = False
            bad = not finite[l]
            if not bad:
                for i in range(n):
                    if abs(y[n + i, l]) > DIVERGED_RATE:
                        bad = True
            if d >= 0 and bad:
                status[d] = 1
                done = True
            jstep[l] += 1
            step_index[l] += 1
            if jstep[l] == seg_steps[seg[l], l]:
                seg_start[l] += seg_time[seg[l], l]
                nxt = _first_segment(seg_steps, l, seg[l] + 1)
                if nxt < 4:
                    seg[l] = nxt
                    jstep[l] = 0
                    h[l] = seg_time[nxt, l] / seg_steps[nxt, l]
                elif d >= 0 and not done:
                    c = cycle[l]
                    cycle_thrust[d, c] = (y[qi, l] - thrust_start[l]) / period[l]
                    cycle_power[d, c] = (y[qi + 1, l] - power_start[l]) / period[l]
                    cycle[l] = c + 1
                    if c + 1 == cycles[l]:
                        status[d] = 0
                        done = True
                    else:
                        _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample,
                                     seg_start, thrust_start, power_start)
                else:
                    _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample,
                                 seg_start, thrust_start, power_start)
            tloc[l] = jstep[l] * h[l]
            if d < 0 and bad:  # an idle lane's copy went wrong: start it again
                _load(last[l], l, params, n, y0, p, y, w, seg_steps, seg_time, per_period, period, cycles, stats)
                _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample,
                             seg_start, thrust_start, power_start)
            if done:
                active -= 1
                design[l] = -1
                if taken < queue.shape[0]:
                    d = queue[taken]
                    taken += 1
                    active += 1
                    design[l] = d
                    last[l] = d
                else:
                    d = last[l]
                _load(d, l, params, n, y0, p, y, w, seg_steps, seg_time, per_period, period, cycles, stats)
                cycle[l] = 0
                _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample,
                             seg_start, thrust_start, power_start)


@numba.njit(cache=True, fastmath=FASTMATH)
def _load(d, l, params, n, y0, p, y, w, seg_steps, seg_time, per_period, period, cycles, stats):
    """Design d into lane l: its row, initial state, body constants and schedule; its stats."""
    row = params[d]
    for q in range(row.shape[0]):
        p[q, l] = row[q]
    for q in range(y0.shape[1]):
        y[q, l] = y0[d, q]
    body_constants_lanes(row, n, w, l)
    steps = (int(row[P_NRISE]), int(row[P_NHOLD]), int(row[P_NFALL]), int(row[P_NHOLD]))
    times = (row[P_RISE], row[P_HOLD], row[P_FALL], row[P_HOLD])
    total = 0
    largest = 0.0
    for s in range(4):
        seg_steps[s, l] = steps[s]
        seg_time[s, l] = times[s]
        total += steps[s]
        if steps[s] > 0:
            largest = max(largest, times[s] / steps[s])
    per_period[l] = total
    period[l] = times[0] + times[1] + times[2] + times[3]
    cycles[l] = int(row[P_CYCLES])
    stats[d, ST_STEPS] = cycles[l] * total
    stats[d, ST_REJECTED] = 0.0
    stats[d, ST_MAX_STEP] = largest


@numba.njit(cache=True, fastmath=FASTMATH)
def _start_cycle(l, y, qi, seg_steps, seg_time, seg, tloc, h, jstep, step_index, next_sample, seg_start,
                 thrust_start, power_start):
    """Lane l at the start of a period (its first segment with steps)."""
    s = _first_segment(seg_steps, l, 0)
    seg[l] = s
    jstep[l] = 0
    step_index[l] = 0
    next_sample[l] = 0
    seg_start[l] = 0.0
    tloc[l] = 0.0
    h[l] = seg_time[s, l] / seg_steps[s, l]
    thrust_start[l] = y[qi, l]
    power_start[l] = y[qi + 1, l]


@numba.njit(cache=True, fastmath=FASTMATH, parallel=True)
def lanes_batch_parallel(method, params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order,
                         bounds, width):
    """The lane groups order[bounds[g]:bounds[g + 1]] in parallel (module docstring)."""
    for g in numba.prange(bounds.shape[0] - 1):
        _group(method, params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats,
               order[bounds[g]:bounds[g + 1]], width)


@numba.njit(cache=True, fastmath=FASTMATH)
def lanes_batch(method, params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats, order, bounds,
                width):
    """lanes_batch_parallel, the groups one after another."""
    for g in range(bounds.shape[0] - 1):
        _group(method, params, n, y0, samples, cycle_thrust, cycle_power, shapes, status, stats,
               order[bounds[g]:bounds[g + 1]], width)


def group_width(designs: int, groups: int) -> int:
    """Lanes per group for ``designs`` designs in ``groups`` groups: DEFAULT_WIDTH, less (in steps
    of 8, at least 8) where a group would have fewer than two designs per lane to give them."""
    per_group = -(-designs // max(1, groups))
    return int(min(DEFAULT_WIDTH, max(8, 8 * (per_group // 16))))


def lane_groups(costs: np.ndarray, groups: int) -> tuple[np.ndarray, np.ndarray]:
    """(order, bounds): designs dealt into ``groups`` queues of about equal cost, each queue
    dearest first (so that the lanes' last designs are the cheapest)."""
    from featherstar.feather.kernel import balanced_lanes

    return balanced_lanes(costs, groups)


__all__ = ["DEFAULT_WIDTH", "group_width", "METHOD_RK4", "METHOD_ROSW", "N_STATS", "lane_groups", "lanes_batch",
           "lanes_batch_parallel"]
