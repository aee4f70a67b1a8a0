"""The lock-step lane kernels (featherstar.feather.lanes) equal the scalar kernels to round-off."""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

from featherstar.feather import FeatherParams, kernel, lanes, layout, simulate
from featherstar.feather.lanes_rhs import lane_eligible
from featherstar.feather.plan import plan_design
from featherstar.feather.simulate import SimulationOptions, kernel_inputs
from featherstar.feather.statics import static_equilibrium
from featherstar.hydro.drag import ConstantDrag
from featherstar.hydro.medium import AIR
from featherstar.integrate.sincos import sincos_rows
from featherstar.stroke import ServoModel, Stroke

SIM = sys.modules["featherstar.feather.simulate"]


def _batch(n, integrator, designs, opts):
    """Kernel inputs of (feather, stroke, inflow) designs of n elements, all with one integrator."""
    opts = SimulationOptions(**{**opts, "integrator": integrator})
    rows, y0 = [], []
    for f, s, u in designs:
        o = SimulationOptions(**{**opts.__dict__, "inflow": u})
        p, _ = kernel_inputs(f, s, o, plan_design(f, s, o))
        rows.append(p)
        state = np.zeros(layout.state_size(n, False))
        state[:n] = static_equilibrium(f, o.medium, 0.0, o.gravity).angles
        y0.append(state)
    return np.ascontiguousarray(rows), np.ascontiguousarray(y0), opts


def _outputs(count, n, opts):
    total = opts.cycles * opts.samples_per_cycle
    return [np.zeros((count, total, layout.N_OUT)), np.zeros((count, opts.cycles)), np.zeros((count, opts.cycles)),
            np.zeros((count, opts.samples_per_cycle, n)), np.zeros(count, dtype=np.int64),
            np.zeros((count, kernel.N_STATS))]


def _run_both(n, integrator, designs, width, groups=1, **opts):
    params, y0, o = _batch(n, integrator, designs, {"cycles": 2, "samples_per_cycle": 8, **opts})
    count = params.shape[0]
    tables = np.zeros((count, 2, 1001))
    scalar = _outputs(count, n, o)
    lane = _outputs(count, n, o)
    fam = kernel.FAMILY_RK4 if integrator == "rk4" else kernel.FAMILY_ROSW
    order, bounds = kernel.balanced_lanes(np.ones(count), 1)
    samples, ct, cp, shapes, status, stats = scalar
    kernel.BATCH_KERNELS[fam, False](params, tables, n, y0, samples, ct, cp, shapes, status, stats, order, bounds)
    method = lanes.METHOD_RK4 if integrator == "rk4" else lanes.METHOD_ROSW
    order, bounds = lanes.lane_groups(np.array([float(p[layout.P_NRISE] + p[layout.P_NFALL]) for p in params]),
                                      groups)
    batch = lanes.lanes_batch_parallel if groups > 1 else lanes.lanes_batch
    samples, ct, cp, shapes, status, stats = lane
    batch(method, params, n, y0, samples, ct, cp, shapes, status, stats, order, bounds, width)
    return params, scalar, lane


def _close(a, b, rtol=1e-11):
    scale = max(float(np.abs(a).max()), 1e-300)
    assert np.abs(a - b).max() <= rtol * scale, (np.abs(a - b).max() / scale)


def _mixed(n):
    designs = []
    for i, (w, length) in enumerate([(15, 80), (40, 120), (25, 100), (50, 140), (30, 90), (20, 110), (45, 80)]):
        rise, fall, hold = [(0.1, 0.5, 0.0), (0.5, 1.0, 0.5), (0.2, 0.3, 0.0), (0.1, 1.0, 1.0)][i % 4]
        designs.append((FeatherParams.from_mm(w, length, elements=n), Stroke.from_deg(rise, fall, hold),
                        0.02 if i == 2 else 0.0))
    return designs


@pytest.mark.parametrize("integrator", ["rk4", "rosw"])
@pytest.mark.parametrize("n,width", [(10, 4), (6, 16)])
def test_lanes_equal_scalar_kernel(integrator, n, width):
    """Every output (samples, cycle means, shapes, status, step stats) equals the scalar kernel's
    over a mixed batch: widths, lengths, strokes with and without holds, a stream, different
    step counts; fewer and more designs than lanes (refill)."""
    params, scalar, lane = _run_both(n, integrator, _mixed(n), width)
    assert len({tuple(p[[layout.P_NRISE, layout.P_NHOLD, layout.P_NFALL]]) for p in params}) > 2  # own schedules
    samples, ct, cp, shapes, status, stats = scalar
    assert not status.any()
    _close(samples, lane[0])
    _close(ct, lane[1])
    _close(cp, lane[2])
    _close(shapes, lane[3])
    assert np.array_equal(status, lane[4])
    assert np.array_equal(stats, lane[5])


def test_lanes_parallel_groups_and_divergence():
    """Two groups in parallel; a design made unstable (RK4 at a tenth of its steps) diverges in
    the lanes as in the scalar kernel, and its lane goes on with the next design."""
    designs = _mixed(8)
    params, y0, o = _batch(8, "rk4", designs, {"cycles": 2, "samples_per_cycle": 8})
    params[1, layout.P_NRISE] = max(1, int(params[1, layout.P_NRISE]) // 10)
    params[1, layout.P_NFALL] = max(1, int(params[1, layout.P_NFALL]) // 10)
    params[1, layout.P_NHOLD] = max(1, int(params[1, layout.P_NHOLD]) // 10)
    count = params.shape[0]
    scalar, lane = _outputs(count, 8, o), _outputs(count, 8, o)
    order, bounds = kernel.balanced_lanes(np.ones(count), 1)
    kernel.batch_rk4(params, np.zeros((count, 2, 1001)), 8, y0, *scalar, order, bounds)
    order, bounds = lanes.lane_groups(np.arange(count, dtype=float), 2)
    lanes.lanes_batch_parallel(lanes.METHOD_RK4, params, 8, y0, *lane, order, bounds, 4)
    assert scalar[4][1] == 1 and np.array_equal(scalar[4], lane[4])
    ok = scalar[4] == 0
    for a, b in zip(scalar[:4], lane[:4]):
        _close(a[ok], b[ok])


def test_simulate_switch():
    """simulate with LANES on, off and auto gives the same Dataset to round-off; designs the
    lanes cannot take (a drag table is not tested here: constant drag is a power law; a servo
    and linear ramps are) run in the scalar kernels within the same batch."""
    feathers = [FeatherParams.from_mm(w, 100) for w in (20, 30, 40, 50)] * 3
    strokes = [Stroke.from_deg(0.1, 0.5, 0.0), Stroke.from_deg(0.2, 0.4, 0.3),
               Stroke.from_deg(0.1, 0.5, 0.0, shape="linear")] * 4
    saved = SIM.LANES
    try:
        out = {}
        for mode in ("off", "on", "auto"):
            SIM.LANES = mode
            out[mode] = simulate(feathers, strokes, cycles=2, samples_per_cycle=8, drag=ConstantDrag())
        for mode in ("on", "auto"):
            for var in ("mean_thrust", "thrust", "root_torque", "shape", "cycle_mean_thrust"):
                _close(out["off"][var].values, out[mode][var].values)
            assert np.array_equal(out["off"].steps.values, out[mode].steps.values)
        SIM.LANES = "on"
        servo = simulate(feathers[:2], strokes[:2], cycles=1, samples_per_cycle=8, servo=ServoModel())
        SIM.LANES = "off"
        ref = simulate(feathers[:2], strokes[:2], cycles=1, samples_per_cycle=8, servo=ServoModel())
        assert np.array_equal(servo.mean_thrust.values, ref.mean_thrust.values)
    finally:
        SIM.LANES = saved


def test_eligibility():
    f, s = FeatherParams(0.04, 0.12), Stroke.from_deg(0.1, 0.5, 0.0)
    opts = SimulationOptions()
    assert lane_eligible(kernel_inputs(f, s, opts)[0])
    assert lane_eligible(kernel_inputs(f, s, SimulationOptions(medium=AIR))[0])
    assert not lane_eligible(kernel_inputs(f, s, SimulationOptions(servo=ServoModel()))[0])
    assert not lane_eligible(kernel_inputs(f, Stroke.from_deg(0.1, 0.5, 0.0, shape="linear"), opts)[0])
    p = kernel_inputs(f, s, opts)[0].copy()
    p[layout.P_SPIN] = 1.0
    assert not lane_eligible(p)


def test_sincos_within_two_ulp():
    """The vectorisable sincos against math.sin and math.cos over the range the chain sees and
    far beyond it (1e5 rad)."""
    rng = np.random.default_rng(1)
    for limit in (1.0, 4.0, 100.0, 1e5):
        x = rng.uniform(-limit, limit, (200, 8))
        x[0, :4] = [0.0, math.pi / 4, -math.pi / 2, math.pi]
        s, c = np.empty_like(x), np.empty_like(x)
        sincos_rows(x, s, c, x.shape[0])
        for got, want in ((s, np.sin(x)), (c, np.cos(x))):
            err = np.abs(got - want)
            assert err.max() <= 2.3e-16  # absolute: about one ulp of 1
            away = np.abs(want) > 0.1  # relative, away from the zeros: two ulp
            assert (err[away] <= 2 * np.spacing(np.abs(want[away]))).all()
