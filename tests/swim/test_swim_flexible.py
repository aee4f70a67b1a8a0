"""Coupled swimming on the rod (``--feathers flexible``): flexible chains riding the body, against
``featherstar feather`` (held and towed bodies), the thrust-drag balance, conservation of
momentum in vacuum, and convergence in the time step."""

import dataclasses
import json

import numpy as np
import pytest
from scipy.optimize import brentq

from featherstar.cli import main
from featherstar.feather import FeatherParams, SimulationOptions, simulate
from featherstar.feather.layout import P_LE, P_M, P_MA, P_RHO, P_WNET
from featherstar.robot import Configuration
from featherstar.stroke import Stroke
from featherstar.swim import Event, SwimOptions, flexible, summary, swim
from featherstar.swim.coupled import run_rod
from featherstar.swim.experiments import CONTROLLERS, FEATHERS, model_robot, ring_configuration, with_feathers

STROKE = Stroke.from_deg(*CONTROLLERS["controller 1"])
RING = ring_configuration(with_feathers(model_robot(), 0.040, 0.120, STROKE))
FEATHER = FeatherParams(width=0.040, length=0.120)


def _rig(plan, cycles: int, inflow: float = 0.0):
    """``featherstar feather``'s run of the ring's feather, sampled at every step of the rod's plan."""
    return simulate(FEATHER, STROKE, SimulationOptions(cycles=cycles, integrator="rk4", inflow=inflow,
                                                       samples_per_cycle=plan.steps_per_period))


@pytest.mark.validation
@pytest.mark.parametrize("speed", [0.0, 0.02, -0.01])
def test_held_and_towed_body_feel_the_rigs_root_force_to_round_off(speed):
    # A body held (0) or towed at a constant speed: each chain is exactly the rig's feather in a
    # stream of that speed; the whole root-force history agrees sample by sample.
    opts = SwimOptions(duration=3.0, mode="rod", start="up", feathers="flexible", sample_dt=1e-6)
    samples, _, stop, plan = run_rod(RING, opts, [], held_speed=speed)
    assert stop == flexible.STOP_NONE
    ds = _rig(plan, cycles=5, inflow=speed)
    k = ds.sizes["sample"]
    np.testing.assert_array_equal(samples[:k, flexible.S_TIME], ds["time"].values)
    ours = samples[:k, flexible.N_HEAD + flexible.L_FZ]
    np.testing.assert_allclose(ours, ds["root_force"].values[:, 1], rtol=0, atol=1e-15)
    np.testing.assert_allclose(samples[:k, flexible.N_HEAD + flexible.L_FX], ds["root_force"].values[:, 0], atol=1e-15)
    np.testing.assert_allclose(samples[:k, flexible.S_V], speed, atol=0)


def _heavy_ring(mass: float, linear: float):
    """The ring with a body of ``mass`` [kg] (neutrally buoyant with its feathers, no added mass)
    and only linear heave damping ``linear`` [kg/s]: its speed hardly varies within a stroke."""
    robot = RING.robot
    body = dataclasses.replace(robot.body, mass=mass, displaced_water_mass=mass, added_mass=(0.0,) * 6,
                               linear_damping=(linear,) * 3 + (0.0,) * 3, quadratic_damping=(0.0,) * 6)
    return Configuration(dataclasses.replace(robot, body=body), RING.attached)


@pytest.mark.validation
def test_terminal_speed_converges_to_the_thrust_speed_curves_balance_as_the_body_gets_heavy():
    # Independent truth: the speed U where 6 T(U) (``feather thrust --inflow-m-s U``) equals the
    # body's drag c U. It is the stroke-mean balance, which holds when the body's speed hardly
    # varies within a stroke: a heavy body. The surge falls as 1/M, and so does the gap: -2.1 %
    # at 20 kg, -0.84 % at 50 kg, -0.41 % at 100 kg when written. In water, so the chains' own
    # drag in the stream is part of T(U).
    c = 2.0
    truth = brentq(lambda u: 6 * float(simulate(FEATHER, STROKE, SimulationOptions(cycles=10, inflow=u)).mean_thrust)
                   - c * u, 0.0, 0.05, xtol=1e-9)
    gaps = []
    for mass in (50.0, 100.0):
        # 12 time constants M / c from rest
        ds = swim(_heavy_ring(mass, c), SwimOptions(duration=12 * mass / c, mode="rod", start="up",
                                                    feathers="flexible", sample_dt=0.01))
        t, v = ds["time"].values, ds["velocity_body"].values[:, 2]
        late = t > t[-1] - 10 * STROKE.period
        gaps.append(v[late].mean() / truth - 1)
        assert np.ptp(v[late]) < 8.0 / mass * truth                # the surge falls as 1/M
    assert abs(gaps[0]) < 0.01 and abs(gaps[1]) < 0.005
    assert gaps[0] / gaps[1] == pytest.approx(2.0, rel=0.1)        # first order in 1/M


@pytest.mark.validation
def test_vacuum_without_gravity_keeps_the_centre_of_mass_still():
    # No fluid, no gravity, no body damping: the strokes move the body and chains, but their
    # common centre of mass stays where it was (to the integrator's tolerance).
    # without added mass the chain's modes are about 8x faster: a tenth of the water's step
    opts = SwimOptions(duration=5 * STROKE.period, mode="rod", start="up", feathers="flexible", dt=1.85e-4)
    from featherstar.swim.flexible import plan_rod
    from featherstar.swim.start import robot_radius, tank_bounds

    radius = robot_radius(RING)
    lo, hi, p0 = tank_bounds(opts, radius)
    plan = plan_rod(RING, opts, [], (lo[2], hi[2]), radius, p0[2])
    rows = plan.inputs.rows
    rows[:, P_RHO] = 0.0
    rows[:, P_MA] = 0.0
    rows[:, P_WNET] = 0.0
    body = plan.inputs.body
    m_b = flexible.body_alone(RING)[0]
    body[flexible.R_MASS] = m_b
    body[flexible.R_FORCE] = body[flexible.R_LINEAR] = body[flexible.R_QUADRATIC] = 0.0
    y0 = plan.y0.copy()
    y0[2:2 + plan.n] = 0.0                    # straight: the static sag came from the weight
    total = flexible.step_at(opts.duration, plan.steps_per_period, plan.period, rows[0])
    samples, y1, stop = flexible.integrate_rod(y0, plan.n, plan.m, plan.inputs, total, 10)
    assert stop == flexible.STOP_NONE

    def centre(y):
        # the stroke is at angle 0 at every period's start; masses as the chain's (root half,
        # n - 1 full bodies, tip half)
        le, me = rows[0, P_LE], rows[0, P_M]
        mass = 0.5 * me * 6
        moment = mass * y[0]
        z = 0.0                                    # the root half-element lies radially at phi = 0
        for i in range(plan.n):
            li, mi = (0.5 if i == plan.n - 1 else 1.0) * le, (0.5 if i == plan.n - 1 else 1.0) * me
            zc = z - 0.5 * li * np.sin(y[2 + i])
            moment += 6 * mi * (y[0] + zc)
            mass += 6 * mi
            z -= li * np.sin(y[2 + i])
        return (moment + m_b * y[0]) / (mass + m_b)

    assert np.ptp(samples[:, flexible.S_X]) > 1e-4          # the body does move
    assert centre(y1) == pytest.approx(centre(y0), abs=1e-9)


#: The two feathers of the source's rod experiment (p* = the optimised 120 x 40 mm, and the
#: 192 x 25 mm baseline), each as a ring on the rod with controller 1.
RINGS = {name: ring_configuration(with_feathers(model_robot(), w, l, STROKE)) for name, (w, l) in FEATHERS.items()}


@pytest.mark.validation
@pytest.mark.parametrize("feather", list(FEATHERS))
def test_rod_speed_converges_in_the_time_step(feather):
    ring = RINGS[feather]
    base = dict(duration=20.0, mode="rod", start="down", feathers="flexible")
    _, _, _, plan = run_rod(ring, SwimOptions(**base), [])
    step = plan.period / plan.steps_per_period
    v1 = summary(swim(ring, SwimOptions(**base)))["mean_downward_speed_m_s"]
    v2 = summary(swim(ring, SwimOptions(**base, dt=step / 2)))["mean_downward_speed_m_s"]
    print(f"{feather}: rod speed {1e3 * v1:.4f} mm/s, at dt/2 {1e3 * v2:.4f} mm/s")
    assert v1 == pytest.approx(v2, rel=1e-4)


@pytest.mark.validation
@pytest.mark.parametrize("feather", list(FEATHERS))
def test_rod_speed_converges_in_the_chains_elements(feather):
    # N = 10, 20, 40: the midpoint-rule chain converges as 1/N^2, so each doubling shrinks the
    # change about fourfold (the feather's thrust does the same, docs/feather.md)
    base = dict(duration=20.0, mode="rod", start="down", feathers="flexible")
    v = [summary(swim(RINGS[feather], SwimOptions(**base, elements=n)))["mean_downward_speed_m_s"]
         for n in (10, 20, 40)]
    d1, d2 = abs(v[1] - v[0]), abs(v[2] - v[1])
    print(f"{feather}: rod speeds at N = 10, 20, 40: {[round(1e3 * x, 3) for x in v]} mm/s")
    assert d2 < 0.5 * d1
    assert d2 < 0.01 * v[2]


def test_the_body_surges_within_each_stroke_and_the_chains_see_it():
    ds = swim(RING, SwimOptions(duration=20.0, mode="rod", start="down", feathers="flexible", sample_dt=0.002))
    t, v = ds["time"].values, ds["velocity_body"].values[:, 2]
    late = t > 14.0
    assert ds.attrs["feathers"] == "flexible"
    assert 0.005 < v[late].mean() < 0.04
    assert np.ptp(v[late]) > v[late].mean()                  # a surge as large as the mean speed
    f = ds["feather_root_force"]
    assert f.attrs["units"] == "N" and ds["feather_tip_position"].attrs["units"] == "m"
    tip = ds["feather_tip_position"].values[late, 0]
    assert np.all(np.hypot(tip[:, 0], tip[:, 1]) <= 0.120 + 1e-12)   # the chain is inextensible
    assert np.ptp(tip[:, 1]) > 0.03                                   # and it flaps


def test_a_detachment_removes_a_feather_and_slows_the_climb():
    # climbing (thrust up): two feathers fewer push, and the body is heavier without their lift
    opts = SwimOptions(duration=16.0, mode="rod", start="up", feathers="flexible", sample_dt=1e-6)
    plain = swim(RING, opts)
    shed = swim(RING, opts, [Event(8.0, "detach", 1, 1), Event(8.0, "detach", 1, 4)])
    assert shed["n_attached"].values[0] == 6 and shed["n_attached"].values[-1] == 4
    assert shed.attrs["attached_end"] != plain.attrs["attached_end"]
    v = shed["velocity_body"].values[:, 2]
    t = shed["time"].values
    k = np.searchsorted(t, 8.0 - 1e-9)                      # every step is a sample: k is the event's step
    steps = np.abs(np.diff(v[k - 20:k + 1]))
    # no jump: the shed feathers leave with their momentum (the step across the event changes
    # the speed no more than the steps before it)
    assert abs(v[k + 1] - v[k]) <= 1.5 * steps.max()
    # slower, but not by a third: the speed is set by each feather's thrust at its speed relative
    # to the water more than by how many push (their drag goes with them)
    late = t > 12.0
    ratio = v[late].mean() / plain["velocity_body"].values[late, 2].mean()
    assert 0.8 < ratio < 0.999


@pytest.mark.parametrize("opts, named", [
    (dict(mode="rod", start="horizontal"), "start 'down' or"),
    (dict(mode="rod", thrust_source="robot"), "thrust source"),
    (dict(mode="free", thrust_source="robot"), "thrust source"),
])
def test_flexible_model_refuses_what_it_cannot_do(opts, named):
    with pytest.raises(ValueError, match=named):
        swim(RING, SwimOptions(duration=1.0, feathers="flexible", **opts))


def test_layer_switches_need_the_servo_model_in_the_flexible_model():
    from featherstar.robot import paper_robot

    with pytest.raises(ValueError, match="needs the servo model"):
        swim(Configuration.full(paper_robot()), SwimOptions(duration=2.0, mode="rod", feathers="flexible"),
             [Event(1.0, "layer_off", 2, 0)])


@pytest.mark.validation
def test_a_layer_off_rests_its_feathers_and_back_on_it_flaps_on_the_running_stroke_clock():
    # The firmware's semantics: off, the layer's servo goes to neutral (the feathers' rest angle);
    # on, it joins the running stroke time. Truths: the servo's angle (its state) reaches the rest
    # angle while the other layer flaps on; once on again, it follows the stroke clock as in the
    # same robot never switched off (where the same servo, same stroke, differs only by its load).
    from featherstar.robot import paper_robot

    config = Configuration.full(paper_robot())
    opts = SwimOptions(duration=2.5, mode="rod", feathers="flexible", servo=True)
    off, on = Event(1.5, "layer_off", 2, 0), Event(3.0, "layer_on", 2, 0)

    def servo_angles(o, events):
        _, y, stop, plan = run_rod(config, o, events)
        assert stop == flexible.STOP_NONE
        return [y[2 + j * plan.m + 2 * plan.n] for j in range(2)]

    flap, rest = servo_angles(opts, [off])                 # 2.5 s: 0.1 s into a stroke, at its top
    assert abs(rest) < 1e-9 and flap > 0.3
    late = dataclasses.replace(opts, duration=6.1)
    switched, plain = servo_angles(late, [off, on]), servo_angles(late, [])
    assert abs(switched[1] - plain[1]) < 0.01 and abs(plain[1]) > 0.1
    assert abs(switched[1] - switched[0]) < 0.01             # in step with the layer never switched


def test_swim_cli_flexible(capsys):
    assert main(["swim", "--mode", "rod", "--duration", "3", "--feathers", "flexible", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["feathers"] == "flexible" and out["mean_downward_speed_m_s"] > 0
    assert main(["swim", "--mode", "rod", "--duration", "3", "--feathers", "flexible", "--layer-off", "1:2"]) == 2
    assert "needs the servo model (--servo)" in capsys.readouterr().err
