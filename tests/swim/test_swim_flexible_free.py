"""Coupled free swimming (``--mode free --feathers flexible``): every feather its own chain riding
the free body, against independent truths: the coupled rod for a symmetric ring (which cannot
turn), conservation of linear and angular momentum in vacuum (computed here from the state with
numpy), mirror symmetry, and convergence in the time step."""

import dataclasses

import numpy as np
import pytest

from featherstar.feather.layout import N_OUT, OUT_ANGLE, OUT_RATE, P_LE, P_M, P_MA, P_RHO, P_WNET
from featherstar.feather.chain import N_WORK, body_constants
from featherstar.stroke import Stroke
from featherstar.swim import SwimOptions, flexible, flexible_free as ff
from featherstar.swim.coupled import run_free, run_rod
from featherstar.swim.experiments import CONTROLLERS, model_robot, ring_configuration, with_feathers
from featherstar.swim.kernel import quat_to_matrix
from featherstar.swim.start import STARTS

STROKE = Stroke.from_deg(*CONTROLLERS["controller 1"])
RING = ring_configuration(with_feathers(model_robot(), 0.040, 0.120, STROKE))


@pytest.mark.validation
@pytest.mark.parametrize("start", ["up", "down"])
def test_a_symmetric_ring_swims_as_the_coupled_rod(start):
    # Independent truth: the coupled rod (one chain per layer, one degree of freedom). A full ring
    # pointing up (or down: gravity then along the chains' thrust axis) has no sideways force or
    # turning moment by symmetry, so the free body with its six chains must move exactly as the
    # rod's does.
    opts = SwimOptions(duration=3.0, mode="free", start=start, feathers="flexible", sample_dt=0.01)
    free, _, stop, plan = run_free(RING, opts, [])
    assert stop == ff.STOP_NONE
    rod, _, rstop, rplan = run_rod(RING, dataclasses.replace(opts, mode="rod"), [])
    assert rstop == flexible.STOP_NONE and rplan.steps_per_period == plan.steps_per_period
    np.testing.assert_array_equal(free[:, ff.S_TIME], rod[:, flexible.S_TIME])
    sign = 1.0 if start == "up" else -1.0                     # world z of the body's thrust axis
    z = free[:, 3] - free[0, 3]
    assert np.ptp(z) > 0.005                                   # it moves several mm
    np.testing.assert_allclose(sign * z, rod[:, flexible.S_X], rtol=0, atol=1e-9)
    np.testing.assert_allclose(free[:, 10], rod[:, flexible.S_V], rtol=0, atol=1e-9)   # along the body's z
    assert np.abs(free[:, 1:3]).max() < 1e-9                   # no sideways drift ...
    np.testing.assert_allclose(free[:, 4:8], [STARTS[start]] * len(free), atol=1e-9)   # ... or turn


def _vacuum_plan(config, dt):
    """The free plan of ``config`` in vacuum without gravity or body damping: no drag, added mass
    or net weight in the chains, the body's rigid mass matrix alone."""
    opts = SwimOptions(duration=1.0, mode="free", start="up", feathers="flexible", dt=dt)
    plan = run_free(config, opts, [], plan_only=True)
    rows = plan.inputs.rows
    rows[:, P_RHO] = 0.0
    rows[:, P_MA] = 0.0
    rows[:, P_WNET] = 0.0
    body = plan.inputs.body
    body[:] = 0.0
    M = plan.inputs.M
    added = np.asarray(config.robot.body.added_mass, dtype=float)
    M -= np.diag(added)
    return plan


def _root_motion(plan, Y, seg, tloc):
    """(K,) root angles and rates of the chains at (seg, tloc): the kernel's own root motion."""
    inp = plan.inputs
    K = inp.rows.shape[0]
    w = np.empty((K, N_WORK, plan.n))
    for k in range(K):
        body_constants(inp.rows[k], plan.n, w[k])
    o = np.zeros((K, 4, N_OUT))
    ff.free_rhs(seg, tloc, Y, np.zeros_like(Y), inp, inp.active[0], plan.n, plan.m, w, np.zeros((K, 4, plan.m)), o,
                np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros((K, 2)))
    return o[:, 0, OUT_ANGLE], o[:, 0, OUT_RATE]


def _momenta(plan, Y, phi, phid):
    """World linear momentum (3,) and angular momentum about the world origin (3,) of body and
    chains, written from the model's description: the body's rigid mass matrix at its origin;
    each chain body a point mass at its centre with rotary inertia m l^2 / 12 about its plane's
    normal (vacuum: no added mass)."""
    inp = plan.inputs
    R = quat_to_matrix(Y[3:7])
    x, v, w = Y[:3], Y[7:10], Y[10:13]
    Mb = inp.M
    lin_b = Mb[:3, :3] @ v + Mb[:3, 3:] @ w
    ang_b = Mb[3:, :3] @ v + Mb[3:, 3:] @ w
    P = R @ lin_b
    L = np.cross(x, R @ lin_b) + R @ ang_b
    n = plan.n
    for k in range(inp.rows.shape[0]):
        if not inp.active[0][k]:
            continue
        p, e, t, nn = inp.frames[k]
        le, me = inp.rows[k, P_LE], inp.rows[k, P_M]
        y = Y[ff.N_BODY_STATE + k * plan.m:ff.N_BODY_STATE + (k + 1) * plan.m]
        # (length, mass, angle, rate) of the root half-element and the n bodies
        parts = [(0.5 * le, 0.5 * me, phi[k], phid[k])]
        parts += [((0.5 if i == n - 1 else 1.0) * le, (0.5 if i == n - 1 else 1.0) * me, y[i], y[n + i])
                  for i in range(n)]
        pin = np.zeros(2)
        pin_v = np.zeros(2)
        for li, mi, th, om in parts:
            d = np.array([np.cos(th), -np.sin(th)])          # along the body, in (radial, axial)
            dn = np.array([-np.sin(th), -np.cos(th)])        # its rate's direction
            c, cv = pin + 0.5 * li * d, pin_v + 0.5 * li * om * dn
            r_b = p + c[0] * e + c[1] * nn
            v_b = v + np.cross(w, r_b) + cv[0] * e + cv[1] * nn
            r, vw = x + R @ r_b, R @ v_b
            P += mi * vw
            L += mi * np.cross(r, vw) + mi * li ** 2 / 12.0 * (om + w @ t) * (R @ t)
            pin, pin_v = pin + li * d, pin_v + li * om * dn
    return P, L


@pytest.mark.validation
def test_vacuum_conserves_linear_and_angular_momentum_of_a_turning_asymmetric_robot():
    # Two feathers shed, the body already moving and turning about all three axes: the strokes
    # make it surge, sway and turn, but nothing outside acts, so body and chains together keep
    # their momentum and angular momentum (computed here from the state, independently of the
    # kernel's equations).
    config = RING.shed([(1, 1), (1, 2)])
    plan = _vacuum_plan(config, dt=1.85e-4)
    y0 = plan.y0.copy()
    y0[ff.N_BODY_STATE:] = 0.0                       # chains straight and still (their sag was the weight's)
    y0[3:7] = [np.cos(0.2), np.sin(0.2) * 0.6, 0.0, np.sin(0.2) * 0.8]
    y0[7:13] = [0.01, -0.02, 0.005, 0.3, -0.2, 0.5]
    total = plan.steps_per_period + plan.steps_per_period // 3
    _, y1, stop = ff.integrate_free(y0, plan.n, plan.m, plan.inputs, total, 50)
    assert stop == ff.STOP_NONE
    seg, tloc = flexible.segment_of(total, *_timing(plan))
    P0, L0 = _momenta(plan, y0, *_root_motion(plan, y0, 0, 0.0))
    P1, L1 = _momenta(plan, y1, *_root_motion(plan, y1, seg, tloc))
    moved = np.linalg.norm(y1[7:13] - y0[7:13])
    assert moved > 1e-3                              # the strokes did change the body's motion
    np.testing.assert_allclose(P1, P0, rtol=0, atol=1e-9 * np.linalg.norm(P0) + 1e-12)
    np.testing.assert_allclose(L1, L0, rtol=0, atol=1e-9 * np.linalg.norm(L0) + 1e-12)


def _timing(plan):
    r = plan.inputs.rows[0]
    from featherstar.feather.layout import P_FALL, P_HOLD, P_NFALL, P_NHOLD, P_NRISE, P_RISE

    return ((int(r[P_NRISE]), int(r[P_NHOLD]), int(r[P_NFALL]), int(r[P_NHOLD])),
            (r[P_RISE], r[P_HOLD], r[P_FALL], r[P_HOLD]))


def _mirror_y(samples):
    """Samples of the run mirrored in the world x-z plane: y -> -y, the quaternion and the body
    velocities as a reflection maps them."""
    m = samples[:, :ff.S_ACC].copy()
    m[:, 2] *= -1                                   # position y
    m[:, 5] *= -1                                   # quaternion x, z change sign under y-reflection
    m[:, 7] *= -1
    m[:, 9] *= -1                                   # body v_y
    m[:, 11] *= -1                                  # body w_x
    m[:, 13] *= -1                                  # body w_z
    return m


@pytest.mark.validation
def test_mirror_configurations_swim_mirror_paths():
    # The ring's slots 1 and 3 lie mirrored in the body's x-z plane: shedding one or the other
    # must give paths mirrored in the world's x-z plane (start up: the body's and world's agree).
    opts = SwimOptions(duration=2.0, mode="free", start="up", feathers="flexible", sample_dt=0.05)
    a, _, _, plan = run_free(RING.shed([(1, 1)]), opts, [])
    b, _, _, _ = run_free(RING.shed([(1, 3)]), opts, [])
    fr = plan.inputs.frames
    assert np.allclose(fr[0, ff.FR_P] * [1, -1, 1], fr[2, ff.FR_P])   # slots 1 and 3 are mirrors
    assert np.abs(a[:, 2]).max() > 1e-4             # it does drift sideways
    np.testing.assert_allclose(a[:, :ff.S_ACC], _mirror_y(b), rtol=0, atol=1e-9)


@pytest.mark.validation
def test_a_detachment_drops_its_chain_without_a_jump_and_turns_the_robot():
    # The feather leaves with its momentum: the body's velocity does not jump at the event; its
    # root force is NaN from then on; the ring, symmetric before, now turns.
    from featherstar.swim import Event, swim

    opts = SwimOptions(duration=3.0, mode="free", start="up", feathers="flexible", sample_dt=0.002)
    ds = swim(RING, opts, [Event(1.2, "detach", 1, 1)])
    t = ds["time"].values
    v = ds["velocity_body"].values
    k = int(np.searchsorted(t, 1.2))
    steps = np.abs(np.diff(v, axis=0)).max(axis=0)
    assert np.all(np.abs(v[k] - v[k - 1]) <= 1.5 * steps + 1e-12)
    f = ds["feather_root_force"].sel(feather="1:1").values
    assert np.all(np.isfinite(f[t < 1.19])) and np.all(np.isnan(f[t > 1.21]))
    assert ds["n_attached"].values[-1] == 5
    w = v[:, 3:]                                     # body-frame rates p, q, r
    assert np.abs(w[t < 1.19]).max() < 1e-9 and np.abs(w[t > 2.0]).max() > 1e-3


@pytest.mark.validation
def test_free_coupled_swim_converges_in_the_time_step():
    # One feather shed, 7 strokes (4.2 s: the run ends on a step at every step size), lying
    # horizontal, at the chains' step, half and a quarter of it: the final position's change
    # shrinks by RK4's order (16x per halving; at least 8x asked) and is already 1.4e-5 of the
    # travel at the plan's own step (0.8 of RK4's stability limit; 0.45e-5 at 0.6 of it). The body's
    # finite mass frees the chains' roots a little; at 0.9 (its steps then held by the ramps, as
    # at 1.0) the run still converged at RK4's order (2.07 um, 36x): stable.
    config = RING.shed([(1, 2)])
    base = dict(duration=4.2, mode="free", start="horizontal", feathers="flexible", sample_dt=0.1)
    a, _, _, plan = run_free(config, SwimOptions(**base), [])
    dt = plan.period / plan.steps_per_period
    b, _, _, _ = run_free(config, SwimOptions(**base, dt=dt / 2), [])
    c, _, _, _ = run_free(config, SwimOptions(**base, dt=dt / 4), [])
    travel = np.linalg.norm(a[-1, 1:4] - a[0, 1:4])
    gap1 = np.linalg.norm(a[-1, 1:4] - b[-1, 1:4])
    gap2 = np.linalg.norm(b[-1, 1:4] - c[-1, 1:4])
    turn = 2 * np.degrees(np.arccos(min(1.0, abs(float(a[-1, 4:8] @ c[-1, 4:8])))))
    print(f"free coupled, 4.2 s: travel {1e3 * travel:.2f} mm; final position dt vs dt/2 {1e6 * gap1:.3f} um, "
          f"dt/2 vs dt/4 {1e6 * gap2:.3f} um ({gap1 / gap2:.1f}x); attitude dt vs dt/4 {turn:.2e} deg")
    assert travel > 0.05 and gap1 < 3e-5 * travel and gap2 < gap1 / 8 and turn < 1e-3


def test_swim_cli_free_flexible(capsys, tmp_path):
    from featherstar.cli import main

    assert main(["swim", "--duration", "1.5", "--feathers", "flexible", "--detach", "0.5:1:1", "--json",
                 "--out", str(tmp_path)]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["feathers"] == "flexible" and out["attached_end"] != out["attached_start"]
    import xarray as xr

    with xr.open_dataset(tmp_path / "trajectory.nc") as ds:
        assert ds["feather_root_force"].dims == ("time", "feather", "plane")
        assert ds["feather_root_force"].attrs["units"] == "N"


def test_stroke_mean_velocity_removes_a_surge_of_the_stroke_period():
    # x(t) = U t + A sin(2 pi t / T): over any window of one period the surge integrates to 0, so
    # the stroke-mean velocity is U (to the linear interpolation between samples).
    from featherstar.swim.simulate import stroke_mean_velocity

    T, U, A = 0.6, np.array([0.02, -0.01, 0.005]), 0.004
    t = np.linspace(0.0, 6.0, 6001)
    pos = U * t[:, None] + A * np.sin(2 * np.pi * t / T)[:, None] * [1.0, 0.5, -2.0]
    tm, v = stroke_mean_velocity(t, pos, T)
    assert tm[0] >= 0.3 - 1e-12 and tm[-1] <= 5.7 + 1e-12
    np.testing.assert_allclose(v, np.broadcast_to(U, v.shape), rtol=0, atol=1e-6)
    raw = np.diff(pos, axis=0) / np.diff(t)[:, None]
    assert np.abs(raw - U).max() > 0.04                 # the surge itself is twice U


def test_animation_draws_each_feather_to_its_bending_chains_tip(tmp_path):
    from featherstar.swim import Event, swim
    from featherstar.swim.figures import _robot_shape, animate

    ds = swim(RING, SwimOptions(duration=1.2, mode="free", start="up", feathers="flexible", sample_dt=0.02),
              [Event(0.6, "detach", 1, 1)])
    _, lines, times = _robot_shape(ds, RING.robot)
    assert len(lines) == 6 and all(seg.shape == (ds.sizes["time"], 2, 3) for seg in lines)
    chord = np.linalg.norm(lines[1][:, 1] - lines[1][:, 0], axis=1)
    assert chord.max() <= 0.120 + 1e-9 and np.ptp(chord) > 1e-3          # it bends as it flaps
    assert times[0] == pytest.approx(0.6) and np.isinf(times[1])
    gif = animate(ds, tmp_path / "a.gif", frames=4, robot=RING.robot)
    assert gif.read_bytes()[:6] in (b"GIF87a", b"GIF89a")


@pytest.mark.validation
def test_a_turning_body_with_still_feathers_is_damped_by_the_water_they_sweep():
    # No stroke (every layer off), no gravity, no body damping, the body started turning about a
    # tilted axis and drifting along and across its axis: only the chains meet the water, moving
    # through it with the body (the pivots' radial and axial inflow, and the spin's own flow along
    # each chain). The fluid takes energy and gives none (drag dissipates; the added mass's rate
    # form does no net work): the body's rate and its axial drift, which the feathers meet face
    # on, must die away, not grow. A sign error in any of these flows would feed the motion
    # instead. (The drift across the axis meets the feathers edgewise or along their length,
    # where the model gives them no drag: it hardly decays, as the model says.) With the spin's
    # flow along the chains of the wrong sign, the rate grew from 0.70 to 0.90 rad/s.
    opts = SwimOptions(duration=6.0, mode="free", start="up", feathers="flexible", layers_on=(), sample_dt=0.05)
    plan = run_free(RING, opts, [], plan_only=True)
    plan.inputs.rows[:, P_WNET] = 0.0
    plan.inputs.body[:] = 0.0
    y0 = plan.y0.copy()
    y0[ff.N_BODY_STATE:] = 0.0
    y0[7:13] = [0.02, -0.01, 0.03, 0.6, -0.3, 0.2]
    total = flexible.step_at(opts.duration, plan.steps_per_period, plan.period, plan.inputs.rows[0])
    samples, _, stop = ff.integrate_free(y0, plan.n, plan.m, plan.inputs, total, 20)
    assert stop == ff.STOP_NONE
    t = samples[:, ff.S_TIME]
    w = np.linalg.norm(samples[:, 11:14], axis=1)
    v = np.abs(samples[:, 10])                          # along the body's axis
    print(f"rate {w[0]:.3f} -> {w[-1]:.4f} rad/s, axial drift {1e3 * v[0]:.1f} -> {1e3 * v[-1]:.2f} mm/s in "
          f"{t[-1]:.0f} s")
    assert w[-1] < 0.4 * w[0] and v[-1] < 0.4 * v[0]
    assert w[t > 3.0].max() < 0.5 * w[0]              # (|w| of a free body need not fall monotonically)


@pytest.mark.validation
def test_a_symmetric_ring_lying_horizontal_swims_straight_without_gravity():
    # Symmetry: with gravity off nothing distinguishes the feathers above the axis from those
    # below, so a full ring started horizontal swims straight along its axis (with gravity the
    # lighter-than-water feathers flap differently above and below, and it pitches: the report).
    opts = SwimOptions(duration=8.0, mode="free", start="horizontal", feathers="flexible", sample_dt=0.02)
    plan = run_free(RING, opts, [], plan_only=True)
    plan.inputs.rows[:, P_WNET] = 0.0
    plan.inputs.body[ff.F_NET] = plan.inputs.body[ff.F_BUOY] = 0.0
    y0 = plan.y0.copy()
    y0[ff.N_BODY_STATE:] = np.concatenate([np.zeros(plan.m)] * 6)   # straight: no sag without gravity
    total = flexible.step_at(opts.duration, plan.steps_per_period, plan.period, plan.inputs.rows[0])
    samples, _, stop = ff.integrate_free(y0, plan.n, plan.m, plan.inputs, total, 10)
    assert stop == ff.STOP_NONE
    pos = samples[:, 1:4]
    assert pos[-1, 0] > 0.05                                     # it swims along world x, its axis
    assert np.abs(pos[:, 1:]).max() < 1e-9 * pos[-1, 0] + 1e-12  # and nowhere else
    np.testing.assert_allclose(samples[:, 4:8], [STARTS["horizontal"]] * len(samples), atol=1e-9)


def _balance_state(plan, seed, rates, spread):
    """A state off every symmetry: a random attitude, body velocity ``rates`` (6,), random chain
    angles and rates (normal, ``spread``)."""
    rng = np.random.default_rng(seed)
    Y = plan.y0.copy()
    Y[0:3] = [0.1, -0.2, 0.3]
    q = rng.normal(size=4)
    Y[3:7] = q / np.linalg.norm(q)
    Y[7:13] = rates
    for k in range(plan.inputs.rows.shape[0]):
        base = ff.N_BODY_STATE + k * plan.m
        Y[base:base + 2 * plan.n] = rng.normal(0.0, spread, 2 * plan.n)
    return Y


def _momentum_rate(plan, Y, seg, tloc, eps=1e-6):
    """d/dt of the world momentum and angular momentum (``_momenta``) along the kernel's own dY
    (central difference, the root's time advanced with it)."""
    inp = plan.inputs
    K = inp.rows.shape[0]
    w = np.empty((K, N_WORK, plan.n))
    for k in range(K):
        body_constants(inp.rows[k], plan.n, w[k])
    dY = np.zeros_like(Y)
    ff.free_rhs(seg, tloc, Y, dY, inp, inp.active[0], plan.n, plan.m, w, np.zeros((K, 4, plan.m)),
                np.zeros((K, 4, N_OUT)), np.zeros((6, 6)), np.zeros(6), np.zeros(6), np.zeros(6), np.zeros((K, 2)))
    Pp, Lp = _momenta(plan, Y + eps * dY, *_root_motion(plan, Y + eps * dY, seg, tloc + eps))
    Pm, Lm = _momenta(plan, Y - eps * dY, *_root_motion(plan, Y - eps * dY, seg, tloc - eps))
    return (Pp - Pm) / (2 * eps), (Lp - Lm) / (2 * eps), dY


def _chain_parts(plan, Y, seg, tloc):
    """Every attached chain body in the world, from the state: its slot k, length, added mass, net
    weight, centre, velocity, absolute rate about its plane's normal, its direction and normal,
    and its slot's axes e, n, t (world)."""
    inp = plan.inputs
    phi, phid = _root_motion(plan, Y, seg, tloc)
    R = quat_to_matrix(Y[3:7])
    x, v, w = Y[:3], Y[7:10], Y[10:13]
    n, out = plan.n, []
    for k in range(inp.rows.shape[0]):
        if not inp.active[0][k]:
            continue
        p, e, t, nn = inp.frames[k]
        le, ma, wn = inp.rows[k, P_LE], inp.rows[k, P_MA], inp.rows[k, P_WNET]
        y = Y[ff.N_BODY_STATE + k * plan.m:ff.N_BODY_STATE + (k + 1) * plan.m]
        bodies = [(0.5, phi[k], phid[k])] + [((0.5 if i == n - 1 else 1.0), y[i], y[n + i]) for i in range(n)]
        pin, pin_v = np.zeros(2), np.zeros(2)
        for f, th, om in bodies:
            li = f * le
            d, dn = np.array([np.cos(th), -np.sin(th)]), np.array([-np.sin(th), -np.cos(th)])
            c, cv = pin + 0.5 * li * d, pin_v + 0.5 * li * om * dn
            rb = p + c[0] * e + c[1] * nn
            vb = v + np.cross(w, rb) + cv[0] * e + cv[1] * nn
            out.append(dict(k=k, li=li, ma=f * ma, wn=f * wn, r=x + R @ rb, v=R @ vb, om=om + w @ t,
                            d=R @ (d[0] * e + d[1] * nn), n=R @ (dn[0] * e + dn[1] * nn), E=R @ e, N=R @ nn,
                            t=R @ t))
            pin, pin_v = pin + li * d, pin_v + li * om * dn
    return out


def _body_loads(plan, Y):
    """The body's own external loads (world): net buoyancy, and buoyancy's moment about its origin."""
    b = plan.inputs.body
    R = quat_to_matrix(Y[3:7])
    z = np.array([0.0, 0.0, 1.0])
    F = b[ff.F_NET] * z
    L = np.cross(Y[:3], F) + R @ np.cross(b[ff.F_RB:ff.F_RB + 3], b[ff.F_BUOY] * (R.T @ z))
    return F, L


@pytest.mark.validation
def test_momentum_balance_under_gravity_at_any_attitude():
    # Vacuum (no drag or added mass), gravity on, a random attitude with the body moving and turning
    # and the chains bent and moving: the rate of the system's momentum and angular momentum
    # (differentiated here along the kernel's dY) equals the external loads written in the world
    # frame: the body's net buoyancy and its moment, and every chain body's net weight at its
    # centre. This checks the weight's direction in each chain's axes (up_radial, up_axial) and out
    # of its plane, which starts pointing up or down never reach.
    plan = run_free(RING.shed([(1, 1), (1, 2)]), SwimOptions(duration=1.0, mode="free", feathers="flexible"), [],
                    plan_only=True)
    inp = plan.inputs
    inp.rows[:, P_RHO] = 0.0
    inp.rows[:, P_MA] = 0.0
    inp.body[ff.F_LIN:] = 0.0
    inp.M[:] -= np.diag(np.asarray(RING.robot.body.added_mass, dtype=float))
    Y = _balance_state(plan, 3, [0.01, -0.02, 0.005, 0.3, -0.2, 0.5], 0.2)
    dP, dL, _ = _momentum_rate(plan, Y, 0, 0.05)
    F, L = _body_loads(plan, Y)
    z = np.array([0.0, 0.0, 1.0])
    for b in _chain_parts(plan, Y, 0, 0.05):
        F = F - b["wn"] * z
        L = L + np.cross(b["r"], -b["wn"] * z)
    np.testing.assert_allclose(dP, F, rtol=0, atol=1e-7 * np.abs(F).max())
    np.testing.assert_allclose(dL, L, rtol=0, atol=1e-7 * np.abs(L).max())


@pytest.mark.validation
def test_momentum_balance_in_water_at_any_attitude():
    # In water, at a random attitude and motion: the rate of momentum and angular momentum (the
    # body's with its own added mass, the chains' plastic) equals the loads computed here in the
    # world frame from each chain body's velocity relative to still water: the drag law
    # (featherstar.hydro's element_drag, fed world-frame velocities), the added mass's rate form
    # -m_a (a.n - om V.e) n with a from a finite difference, its rotary part, net weights and the
    # body's buoyancy. This checks the pivots' radial and axial inflow and the spin's flow along
    # each chain in every direction.
    from featherstar.feather.layout import P_CN0, P_CN1, P_CT0, P_CT1, P_DKIND, P_NU, P_WIDTH
    from featherstar.hydro.drag_kernel import KIND_POWER_LAW, element_drag, power_law_speed_coefficient

    plan = run_free(RING.shed([(1, 1), (1, 2)]), SwimOptions(duration=1.0, mode="free", feathers="flexible"), [],
                    plan_only=True)
    inp = plan.inputs
    inp.body[ff.F_LIN:] = 0.0
    Y = _balance_state(plan, 5, [0.03, -0.02, 0.05, 0.9, -0.7, 1.1], 0.3)
    seg, tloc, eps = 0, 0.05, 1e-6
    dP, dL, dY = _momentum_rate(plan, Y, seg, tloc, eps)
    F, L = _body_loads(plan, Y)
    row = inp.rows[0]
    rho, width, kind = row[P_RHO], row[P_WIDTH], int(row[P_DKIND])
    rps = width / row[P_NU]
    cn1 = power_law_speed_coefficient(row[P_CN1], rps) if kind == KIND_POWER_LAW else row[P_CN1]
    ct1 = power_law_speed_coefficient(row[P_CT1], rps) if kind == KIND_POWER_LAW else row[P_CT1]
    z = np.array([0.0, 0.0, 1.0])
    w_world = quat_to_matrix(Y[3:7]) @ Y[10:13]
    now = _chain_parts(plan, Y, seg, tloc)
    ahead = _chain_parts(plan, Y + eps * dY, seg, tloc + eps)
    behind = _chain_parts(plan, Y - eps * dY, seg, tloc - eps)
    for b, bp, bm in zip(now, ahead, behind):
        acc, om_rate = (bp["v"] - bm["v"]) / (2 * eps), (bp["om"] - bm["om"]) / (2 * eps)
        V, E, N = b["v"], b["E"], b["N"]
        fx, fz, tau = element_drag(V @ E, V @ N, b["om"], b["d"] @ E, b["d"] @ N, b["n"] @ E, b["n"] @ N, b["li"],
                                   rho, width * b["li"], rps, kind, row[P_CN0], cn1, row[P_CT0], ct1,
                                   inp.tables[b["k"]])
        f = fx * E + fz * N - b["ma"] * (acc @ b["n"] - b["om"] * (V @ b["d"])) * b["n"] - b["wn"] * z
        ja = b["ma"] * b["li"] ** 2 / 12.0
        F = F + f
        L = L + np.cross(b["r"], f) + tau * b["t"] - ja * (om_rate * b["t"] + b["om"] * np.cross(w_world, b["t"]))
    np.testing.assert_allclose(dP, F, rtol=0, atol=1e-7 * np.abs(F).max())
    np.testing.assert_allclose(dL, L, rtol=0, atol=1e-7 * np.abs(L).max())
