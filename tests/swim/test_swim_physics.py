"""Swimming simulation against closed forms, symmetries and conservation laws."""

import dataclasses

import numpy as np
import pytest

from featherstar import constants
from featherstar.robot import Configuration, paper_robot
from featherstar.swim import Event, SwimOptions, summary, swim
from featherstar.swim import kernel, layout
from featherstar.swim.model import feather_arrays, mass_properties

ROBOT = paper_robot().with_layer_thrusts([0.02, 0.02])     # 20 mN per feather, from the robot file
NEUTRAL = (0.0, 0.0, 0.0)


def _axial_drag(config, flapping=False):
    """Quadratic and linear axial drag coefficients of a straight-swimming config."""
    f = feather_arrays(config)
    body = config.robot.body
    return body.quadratic_damping[2] + f.drag.sum(), body.linear_damping[2] + (f.drag_linear.sum() if flapping else 0)


def _terminal(T, cq, cl):
    return (-cl + np.sqrt(cl * cl + 4 * cq * T)) / (2 * cq)


@pytest.mark.validation
@pytest.mark.parametrize("mode, start, drag", [("rod", "down", "quasi-steady"), ("free", "horizontal", "quasi-steady"),
                                               ("rod", "down", "flapping")])
def test_terminal_speed_matches_thrust_drag_balance(mode, start, drag):
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=60, mode=mode, start=start, thrust_source="robot", buoyancy_centre=NEUTRAL,
                             feather_drag=drag))
    cq, cl = _axial_drag(c, drag == "flapping")
    # the feather drag in that balance, against SPEC part A: 1/2 rho_w C_n w l at the feather's
    # centre (d + l/2 from the axis), C_n of a 3:1 plate between the square plate's 1.17 and
    # Hoerner's ~1.3 for that aspect ratio (the 2-D value, 2.0, is for long plates)
    f = feather_arrays(c)
    cn = f.drag / (0.5 * constants.WATER_DENSITY * 0.040 * 0.120)
    assert np.all((cn >= 1.17) & (cn <= 1.3))
    assert np.allclose(np.hypot(f.centre[:, 0], f.centre[:, 1]), 0.06 + 0.06, rtol=1e-12)
    v = _terminal(12 * 0.02, cq, cl)
    # after 60 s (about 20 time constants M / (2 c v)) the speed is within 1e-4 of terminal
    assert ds["speed"].values[-1] == pytest.approx(v, rel=1e-4)
    if mode == "free":
        p = ds["position"].values
        assert np.abs(p[:, 1:]).max() < 1e-9                 # symmetric: straight along x
        assert abs(summary(ds)["heading_change_deg"]) < 1e-6


@pytest.mark.validation
def test_mirror_configurations_turn_opposite_ways():
    # y -> -y maps slot angles a -> -a: slot 1 (300) <-> slot 3 (60), 4 <-> 6; 2, 5 fixed.
    opts = SwimOptions(duration=15, thrust_source="robot", buoyancy_centre=NEUTRAL)
    a = swim(Configuration.parse(ROBOT, "011111,111111"), opts)
    b = swim(Configuration.parse(ROBOT, "110111,111111"), opts)
    pa, pb = a["position"].values, b["position"].values
    assert np.allclose(pa[:, 0], pb[:, 0], atol=1e-9)
    assert np.allclose(pa[:, 1], -pb[:, 1], atol=1e-9)
    assert np.allclose(pa[:, 2], pb[:, 2], atol=1e-9)
    sa, sb = summary(a), summary(b)
    for key, least in (("heading_change_deg", 0.3), ("yaw_turn_deg", 1.0)):   # travel: 0.70, yaw: > 1 deg
        assert abs(sa[key]) > least and sa[key] == pytest.approx(-sb[key], abs=1e-6)
    assert sa["vertical_turn_deg"] == pytest.approx(sb["vertical_turn_deg"], abs=1e-6)


@pytest.mark.validation
@pytest.mark.parametrize("attached", ["000000,000000", "111111,011101"])
def test_torque_free_body_conserves_energy_and_impulses(attached):
    # no damping, no thrust, feather drag off, neutral, buoyancy at the centre of gravity:
    # Kirchhoff's equations of a body in ideal fluid; with feathers M is a full 6 x 6 matrix.
    body = dataclasses.replace(ROBOT.body, linear_damping=(0,) * 6, quadratic_damping=(0,) * 6,
                               buoyancy_centre=NEUTRAL, added_mass=(0.2, 0.3, 0.1, 1e-4, 3e-4, 2e-4))
    robot = dataclasses.replace(ROBOT, body=body)
    c = Configuration.parse(robot, attached)
    mp = mass_properties(c)
    f = feather_arrays(c)
    y = np.zeros(13)
    y[3] = 1.0
    y[7:13] = [0.01, -0.02, 0.005, 0.4, -0.3, 0.9]
    b = layout.pack_body(mp.mass, mp.mass, 9.80665, NEUTRAL, np.zeros(6), np.zeros(6))    # weight = buoyancy
    tab = np.zeros((2, 1))
    data = layout.pack(b, mp.M, f.root, f.centre, f.normal, f.radial, np.zeros((len(f.drag), 2)), f.layer,
                       np.zeros(2), tab, tab, np.ones(2), np.ones(2))
    out, yf, _, flag = kernel.integrate(y, 0.0, 4000, 0.005, 100, layout.MODE_FREE, data, np.full(3, -np.inf),
                                        np.full(3, np.inf), 0.1)
    assert flag == 0
    nu0, nu1 = y[7:13], yf[7:13]
    E0, E1 = 0.5 * nu0 @ mp.M @ nu0, 0.5 * nu1 @ mp.M @ nu1
    # RK4 at h |w| ~ 0.005: energy drift O(h^4) per unit time; 1e-8 relative is ample
    assert E1 == pytest.approx(E0, rel=1e-8)
    # Kirchhoff: the linear impulse P = (M nu)[:3] is conserved in the world frame
    P0 = kernel.quat_to_matrix(y[3:7]) @ (mp.M @ nu0)[:3]
    P1 = kernel.quat_to_matrix(yf[3:7]) @ (mp.M @ nu1)[:3]
    assert np.allclose(P0, P1, atol=1e-9)
    assert np.linalg.norm(yf[3:7]) == pytest.approx(1.0, abs=1e-12)
    # the angular impulse about the world origin, L + x x P, is conserved as well
    def h(yy):
        R = kernel.quat_to_matrix(yy[3:7])
        imp = mp.M @ yy[7:13]
        return R @ imp[3:] + np.cross(yy[0:3], R @ imp[:3])
    assert np.allclose(h(y), h(yf), atol=1e-8 * np.linalg.norm(h(y)))


def test_mean_and_resolved_thrust_agree_on_average():
    c = Configuration.full(paper_robot())
    m = summary(swim(c, SwimOptions(duration=20, buoyancy_centre=NEUTRAL)))
    r = summary(swim(c, SwimOptions(duration=20, thrust="resolved", buoyancy_centre=NEUTRAL)))
    # quadratic drag of a pulsing thrust: the mean of sqrt differs from sqrt of the mean by a few %
    assert r["displacement_m"] == pytest.approx(m["displacement_m"], rel=0.1)


def test_detachment_event_changes_the_body_at_the_event_time():
    c = Configuration.parse(ROBOT, "111111,011111")
    opts = SwimOptions(duration=12, thrust_source="robot", buoyancy_centre=NEUTRAL)
    ds = swim(c, opts, [Event(8.0, "detach", 2, 4)])
    ref = swim(c, opts)
    n = ds["n_attached"].values
    t = ds["time"].values
    assert n[t < 8].max() == 11 and n[t > 8].min() == 10
    assert ds.attrs["attached_end"] == "111111,011011"
    # the same run up to the event, a different one after it
    p, q = ds["position"].values, ref["position"].values
    assert np.array_equal(p[t <= 8.0], q[t <= 8.0])
    assert np.abs(p[-1] - q[-1]).max() > 1e-3
    after = c.shed([(2, 4)])
    assert mass_properties(after).mass < mass_properties(c).mass
    # shedding the feather opposite the gap balances the static moments across the axis again
    # (neutral trim); both shed from the lower layer (z = -0.03 m), whose side is now heavier, so
    # the effective centre of buoyancy moves up the axis
    robot = dataclasses.replace(ROBOT, body=dataclasses.replace(ROBOT.body, buoyancy_centre=NEUTRAL))
    rb_gap = mass_properties(Configuration(robot, c.attached)).buoyancy_centre
    rb = mass_properties(Configuration(robot, after.attached)).buoyancy_centre
    assert np.hypot(rb_gap[0], rb_gap[1]) > 1e-5 and np.hypot(rb[0], rb[1]) < 1e-15 and rb[2] > 0


def test_layers_off_means_no_motion_and_switch_on_starts_it():
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=5, thrust_source="robot", layers_on=(), buoyancy_centre=NEUTRAL))
    assert np.abs(ds["position"].values).max() < 1e-12
    ds = swim(c, SwimOptions(duration=5, thrust_source="robot", layers_on=(), buoyancy_centre=NEUTRAL),
              [Event(2.0, "layer_on", 1)])
    p = ds["position"].values
    t = ds["time"].values
    assert np.abs(p[t <= 2.0]).max() < 1e-12 and p[-1, 0] > 1e-3


def test_wall_and_floor_stop_with_a_flag():
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=60, thrust_source="robot", tank=(1.0, 1.0, 1.0), buoyancy_centre=NEUTRAL))
    assert ds.attrs["stop_reason"] == "wall" and ds["time"].values[-1] < 60
    assert ds["position"].values[-1, 0] + 0.18 == pytest.approx(0.5, abs=0.01)
    rod = swim(c, SwimOptions(duration=60, mode="rod", thrust_source="robot", tank=(1.0, 1.0, 0.8)))
    assert rod.attrs["stop_reason"] == "floor"
    assert summary(rod)["mean_downward_speed_m_s"] > 0


@pytest.mark.parametrize("event, named", [(Event(30.0, "detach", 1, 1), "30.0"),
                                          (Event(1.0, "detach", 2, 1), "slot 1 of layer 2"),
                                          (Event(1.0, "detach", 3, 1), "layer 3"),
                                          (Event(1.0, "detach", 1, 8), "slot 8")])
def test_bad_events_are_refused_naming_the_value(event, named):
    with pytest.raises(ValueError, match=named):
        swim(Configuration.parse(ROBOT, "111111,011111"), SwimOptions(duration=25, thrust_source="robot"), [event])


def test_detaching_twice_is_refused():
    with pytest.raises(ValueError, match="already detached"):
        swim(Configuration.full(ROBOT), SwimOptions(duration=5, thrust_source="robot"),
             [Event(1.0, "detach", 1, 1), Event(2.0, "detach", 1, 1)])


def test_resolved_table_averages_to_the_stroke_mean_and_layers_can_differ():
    from featherstar.stroke import Stroke
    from featherstar.swim.thrust import layer_thrust

    robot = paper_robot()
    layers = (robot.layers[0], dataclasses.replace(robot.layers[1], stroke=Stroke.from_deg(0.1, 1.0, 1.0)))
    robot = dataclasses.replace(robot, layers=layers)
    for layer in robot.layers:
        mean = layer_thrust(layer, "mean").axial[0]
        res = layer_thrust(layer, "resolved")
        # the table's mean vs the simulator's exact per-cycle quadrature: 0.35 % and 0.42 % (the
        # samples read as evenly spaced, without swim.thrust.on_even_phases: 0.69 % and 2.06 %)
        assert res.axial.mean() == pytest.approx(mean, rel=0.01)
        assert res.period == pytest.approx(layer.stroke.period)
    ds = swim(Configuration.full(robot), SwimOptions(duration=6, thrust="resolved", buoyancy_centre=NEUTRAL))
    t1, t2 = ds["layer_mean_thrust"].values
    assert t1 > 2 * t2                                   # controller 2 pushes less than controller 1
    assert summary(ds)["displacement_m"] > 0


def _feather_volume(layer):
    return layer.feather_width * layer.feather_length * constants.FEATHER_THICKNESS


def _force_at_rest(config, y=None, on=None):
    """Generalised body force (6,) the kernel computes for ``config`` at rest (default upright)."""
    from featherstar.swim.simulate import _setup, _tables

    tables, _ = _tables(config, SwimOptions(thrust_source="robot"))
    on = np.ones(config.robot.n_layers, dtype=bool) if on is None else on
    a = _setup(config, on, tables)
    if y is None:
        y = np.zeros(13)
        y[3] = 1.0
    F = np.zeros(6)
    kernel.body_force(y, 0.0, a, F)
    return F


@pytest.mark.parametrize("attached", ["111111,011111", "010000,000000", "100101,001110"])
def test_thrust_acts_at_the_roots_along_their_directions(attached):
    # Feathers made exactly neutrally buoyant (m_f = rho_w V), so shedding leaves no static force or
    # moment; at rest the kernel's force is then the feathers' wrench alone, which must equal
    # r x F of robot.wrench (itself checked against eq. 5 as printed).
    from featherstar.robot import wrench_matrix

    layers = tuple(dataclasses.replace(l, feather_mass=constants.WATER_DENSITY * _feather_volume(l))
                   for l in ROBOT.layers)
    robot = dataclasses.replace(ROBOT, layers=layers, body=dataclasses.replace(ROBOT.body, buoyancy_centre=NEUTRAL))
    robot = robot.with_layer_thrusts([0.02, 0.03])
    c = Configuration.parse(robot, attached)
    F = _force_at_rest(c)
    assert np.allclose(F, wrench_matrix(c) @ [0.02, 0.03], rtol=0, atol=1e-15)


@pytest.mark.validation
def test_a_shed_feather_leaves_its_weight_and_buoyancy_moment_behind():
    # Hand value: slot 5 of the preset sits at 0 deg, so the shed feather's centre was at
    # c = (d + l/2, 0, h) = (0.12, 0, 0.03) m. Polypropylene is lighter than water: the feather
    # had net lift f = (rho_w - rho_s) V g, and without it the +x side is heavy by f:
    # force (0, 0, -f), moment c x (0, 0, -f) = (0, 0.12 f, 0) about the centre of gravity.
    robot = dataclasses.replace(ROBOT, body=dataclasses.replace(ROBOT.body, buoyancy_centre=NEUTRAL))
    c = Configuration.parse(robot, "111101,111111")
    f = (constants.WATER_DENSITY - constants.POLYPROPYLENE_DENSITY) * 0.040 * 0.120 * 0.4e-3 * constants.GRAVITY
    F = _force_at_rest(c, on=np.zeros(2, dtype=bool))
    assert F == pytest.approx([0.0, 0.0, -f, 0.0, 0.12 * f, 0.0], rel=1e-12, abs=1e-18)
    # the same body pitched 90 deg about y (thrust axis along world +x): world up is body -x, the
    # lever c has no component across it but z: moment c x (f e_x) = (0, 0.03 f, 0)
    y = np.zeros(13)
    y[3:7] = [np.cos(np.pi / 4), 0.0, np.sin(np.pi / 4), 0.0]
    F = _force_at_rest(c, y, on=np.zeros(2, dtype=bool))
    assert F == pytest.approx([f, 0.0, 0.0, 0.0, 0.03 * f, 0.0], rel=1e-9, abs=1e-15)


@pytest.mark.validation
def test_rod_start_accelerates_the_body_and_the_face_on_feather_added_mass():
    # From rest on the rod, a = 12 T / (m + Z_wdot + 12 rho_w pi (w/2)^2 l): the feathers' strip-
    # theory added mass (1.8 kg) dwarfs the body's own axial terms. Drag ~ c v^2 is 1e-4 of the
    # thrust at the first sample; 5e-4 is headroom for it.
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=0.02, mode="rod", thrust_source="robot", buoyancy_centre=NEUTRAL, dt=1e-3,
                             sample_dt=1e-3))
    m_feather = constants.WATER_DENSITY * np.pi * 0.020 ** 2 * 0.120
    a = 12 * 0.02 / (0.794 + 0.16 + 12 * m_feather)
    t = ds["time"].values
    assert ds["velocity_world"].values[10] == pytest.approx([0.0, 0.0, -a * t[10]], rel=5e-4, abs=1e-15)


def _free_body(M_diag, zb=0.0):
    """Kernel inputs of a body without feathers or damping: mass 1 kg, neutrally buoyant."""
    b = layout.pack_body(1.0, 1.0, constants.GRAVITY, [0.0, 0.0, zb], np.zeros(6), np.zeros(6))
    z3 = np.zeros((0, 3))
    tab = np.zeros((1, 1))
    return layout.pack(b, np.diag(M_diag), z3, z3, z3, z3, np.zeros((0, 2)), np.zeros(0), np.zeros(1), tab, tab,
                       np.ones(1), np.ones(1))


@pytest.mark.validation
def test_quaternion_spin_about_a_principal_axis_is_a_right_multiplied_rotation():
    # Torque-free spin r about body z (a principal axis, isotropic translational mass: no Munk
    # moment) keeps omega constant; the attitude is R(t) = R0 Rz(r t) (body-frame angular
    # velocity multiplies on the right). Closed form from scipy's Rotation, an independent code.
    from scipy.spatial.transform import Rotation

    args = _free_body([1.5, 1.5, 1.5, 2e-3, 3e-3, 1e-3])
    q0 = Rotation.from_euler("ZYX", [0.4, -0.7, 1.1])
    y = np.zeros(13)
    x, yq, z, w = q0.as_quat()
    y[3:7] = [w, x, yq, z]
    y[12] = 0.8
    out, yf, tf, flag = kernel.integrate(y, 0.0, 2000, 0.005, 2000, layout.MODE_FREE, args, np.full(3, -np.inf),
                                         np.full(3, np.inf), 0.1)
    expect = (q0 * Rotation.from_rotvec([0.0, 0.0, 0.8 * tf])).as_matrix()
    assert flag == 0 and tf == pytest.approx(10.0)
    # RK4 with h r = 0.004: 1e-10 per unit time is far above its error, far below any wrong order
    assert np.allclose(kernel.quat_to_matrix(yf[3:7]), expect, atol=1e-9)
    assert np.allclose(yf[10:13], [0.0, 0.0, 0.8], atol=1e-14)


@pytest.mark.validation
def test_buoyancy_above_the_centre_of_gravity_is_a_pendulum():
    # Neutral body, buoyancy z_b above the centre of gravity, tilted phi0 about x: a pure couple
    # -z_b m_w g sin(phi), so phi(t) = phi0 cos(w t), w^2 = z_b m_w g / M_pp (small angles; the
    # amplitude correction phi0^2 / 16 = 6e-6 shifts the phase by 2e-4 rad over 5 s). A wrong
    # sign would capsize it exponentially instead.
    zb, Mpp, phi0 = 0.01, 2e-3, 0.01
    args = _free_body([1.5, 1.5, 1.5, Mpp, 3e-3, 1e-3], zb)
    y = np.zeros(13)
    y[3:7] = [np.cos(phi0 / 2), np.sin(phi0 / 2), 0.0, 0.0]
    out, yf, tf, flag = kernel.integrate(y, 0.0, 5000, 0.001, 50, layout.MODE_FREE, args, np.full(3, -np.inf),
                                         np.full(3, np.inf), 0.1)
    t = out[:, 0]
    phi = 2 * np.arctan2(out[:, 5], out[:, 4])
    omega = np.sqrt(zb * 1.0 * constants.GRAVITY / Mpp)
    assert np.allclose(phi, phi0 * np.cos(omega * t), rtol=0, atol=1e-5)   # 1e-3 of the amplitude
    assert np.abs(out[:, 1:4]).max() < 1e-12                     # a couple: the centre stays put


@pytest.mark.validation
def test_kernel_equals_the_consistent_euler_angle_model_without_feathers():
    # Two implementations of Fossen's form: featherstar.robot.dynamics (numpy, Z-Y-X Euler angles)
    # and the swimming kernel (numba, quaternions). With no feather attached the kernel's model is
    # the robot body alone, so at random states and attitudes body accelerations, position rates
    # and (through the quaternion rate) Euler-angle rates must agree to round-off.
    from scipy.spatial.transform import Rotation

    from featherstar.robot import dynamics
    from featherstar.swim.simulate import _setup, _tables

    body = dataclasses.replace(ROBOT.body, mass=0.9, buoyancy_centre=(0.002, -0.001, 0.01))
    c = Configuration.parse(dataclasses.replace(ROBOT, body=body), "000000,000000")
    mp = mass_properties(c)
    same = dataclasses.replace(body, mass=mp.mass, displaced_water_mass=mp.displaced_water_mass,
                               inertia=tuple(mp.inertia), buoyancy_centre=tuple(mp.buoyancy_centre))
    tables, _ = _tables(c, SwimOptions(thrust_source="robot"))
    a = _setup(c, np.ones(2, dtype=bool), tables)
    rng = np.random.default_rng(12)
    for _ in range(10):
        x = rng.normal(size=12) * 0.5
        qx, qy, qz, qw = Rotation.from_euler("ZYX", x[[5, 4, 3]]).as_quat()
        y = np.concatenate([x[:3], [qw, qx, qy, qz], x[6:]])
        dy = kernel.rhs(y, 0.0, layout.MODE_FREE, a)
        dx = dynamics(x, np.zeros(6), same, "consistent")
        assert np.allclose(dy[7:], dx[6:], rtol=1e-12, atol=1e-13)
        assert np.allclose(dy[:3], dx[:3], rtol=1e-12, atol=1e-15)
        # Euler rates from the quaternion rate: d/dt of the angles along q + h q'
        h = 1e-7
        q2 = y[3:7] + h * dy[3:7]
        e2 = Rotation.from_quat([q2[1], q2[2], q2[3], q2[0]]).as_euler("ZYX")[::-1]
        de = (e2 - x[3:6] + np.pi) % (2 * np.pi) - np.pi
        assert np.allclose(de / h, dx[3:6], atol=1e-6)          # O(h) forward difference


def test_events_after_an_early_stop_are_not_reported():
    c = Configuration.full(ROBOT)
    ds = swim(c, SwimOptions(duration=60, thrust_source="robot", tank=(1.0, 1.0, 1.0), buoyancy_centre=NEUTRAL),
              [Event(1.0, "layer_off", 2), Event(55.0, "detach", 1, 1)])
    s = summary(ds)
    assert s["stop_reason"] == "wall" and s["duration_s"] < 55
    assert [e["kind"] for e in s["events"]] == ["layer_off"]
    assert s["attached_end"] == "111111,111111"


def test_duration_shorter_than_the_time_step_is_refused():
    with pytest.raises(ValueError, match="0.005 s is shorter than the time step 0.01"):
        swim(Configuration.full(ROBOT), SwimOptions(duration=0.005, thrust_source="robot"))


def test_heading_change_is_the_rotation_about_the_vertical():
    # Closed forms with scipy's Rotation: a horizontal thrust axis turning at r about the world
    # vertical turns by r t; a loop in a vertical plane (pitching about world y) turns by 0, where
    # the azimuth of the thrust axis jumps by 180 deg as the axis passes the vertical.
    from scipy.spatial.transform import Rotation

    from featherstar.swim.trajectory import heading, yaw_turn

    t = np.linspace(0.0, 10.0, 201)
    r = 0.3
    horizontal = Rotation.from_euler("y", 90, degrees=True)           # thrust axis along world +x
    for base, spin in ((horizontal, "z"), (horizontal, "y")):
        R = Rotation.from_euler(spin, (r * t)[:, None]) * base
        omega_world = np.zeros((len(t), 3))
        omega_world[:, "xyz".index(spin)] = r
        omega_body = np.einsum("nji,nj->ni", R.as_matrix(), omega_world)
        x, y, z, w = R.as_quat().T
        q = np.stack([w, x, y, z], axis=1)
        turn = yaw_turn(t, q, omega_body)
        if spin == "z":
            assert np.allclose(turn, r * t, atol=1e-12)
            assert np.allclose(heading(q) - heading(q)[0], r * t, atol=1e-9)
        else:
            assert np.abs(turn).max() < 1e-12
            assert np.ptp(heading(q)) > 3.0                  # the azimuth is no measure of yaw here


def test_uneven_samples_move_onto_even_phases():
    from featherstar.swim.thrust import on_even_phases

    count = 300
    spacing = 1.0 / count
    even = 9.0 + np.arange(count) * spacing  # the last of ten cycles, in phase [cycles]
    signal = lambda x: np.sin(2 * np.pi * x) + 0.3 * np.cos(6 * np.pi * x)  # noqa: E731
    # Even samples pass through unchanged.
    np.testing.assert_allclose(on_even_phases(even, signal(even)), signal(even - 9.0), atol=1e-12)
    # Samples up to 0.9 of a spacing early (as the kernel's step starts are, at or before each even
    # instant) or late come back as the signal at the even phases, to second order: linear
    # interpolation over gaps up to 1.9 spacings errs by at most |f''| h^2 / 8.
    worst = (2 * np.pi) ** 2 * (1 + 0.3 * 9) * (1.9 * spacing) ** 2 / 8  # |f''| <= (2 pi)^2 (1 + 0.3 3^2)
    rng = np.random.default_rng(3)
    for sign in (-1, 1):
        shift = sign * 0.9 * spacing * rng.random(count) * (np.arange(count) > 0)
        phases = even + shift
        np.testing.assert_allclose(on_even_phases(phases, signal(phases)), signal(even), atol=worst)
        assert np.abs(signal(phases) - signal(even)).max() > 10 * worst  # reading them as even would not do
        # the order of the samples does not matter (the phases place them)
        np.testing.assert_array_equal(on_even_phases(phases[::-1], signal(phases)[::-1]),
                                      on_even_phases(phases, signal(phases)))
