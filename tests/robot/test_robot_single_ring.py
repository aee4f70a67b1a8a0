"""The single ring used for the source's Figures 8 and 9 (``swim.experiments.ring_configuration``:
a one-layer robot, the paper robot's layer 1, trimmed neutral with its six feathers): mass
properties and wrench by hand (eq. 5 with one layer)."""

import itertools
import math

import numpy as np
import pytest

from featherstar import constants
from featherstar.robot import paper_robot
from featherstar.robot.wrench import layer_matrix_from_vectors
from featherstar.stroke import Stroke
from featherstar.swim.experiments import ring_configuration, with_feathers
from featherstar.swim.model import mass_properties

#: Hand arithmetic against code in double precision: 1e-12 relative.
REL = 1e-12


def test_single_ring_mass_properties_by_hand():
    robot = with_feathers(paper_robot(), 0.040, 0.120, Stroke.from_deg(0.1, 0.5, 0.0))
    body = robot.body
    full = mass_properties(ring_configuration(robot, "111111"))
    assert ring_configuration(robot).robot.n_layers == 1 and ring_configuration(robot).n_attached == 6
    # with all six feathers: the preset's body, neutrally buoyant
    assert full.mass == body.mass and full.displaced_water_mass == body.displaced_water_mass
    assert full.inertia == pytest.approx(body.inertia, rel=REL)
    # slot 5 (0 deg: at +x, radius d, layer 1's height h) shed: one 120 x 40 x 0.4 mm feather gone
    mp = mass_properties(ring_configuration(robot, "111101"))
    slot = robot.layers[0].slots[4]
    assert slot.angle == pytest.approx(0.0)
    vol = 0.040 * 0.120 * constants.FEATHER_THICKNESS
    mf, mwf = constants.POLYPROPYLENE_DENSITY * vol, constants.WATER_DENSITY * vol
    cx, cz = slot.radius + 0.060, slot.height            # the feather's centre: d + l/2 along +x
    assert mp.mass == pytest.approx(body.mass - mf, rel=REL)
    assert mp.displaced_water_mass == pytest.approx(body.displaced_water_mass - mwf, rel=REL)
    assert mp.inertia == pytest.approx(np.array(body.inertia) - mf * np.array([cz ** 2, cx ** 2 + cz ** 2, cx ** 2]),
                                       rel=REL)
    # its lift (mwf - mf) g left at (cx, 0, cz): the centre of buoyancy moves away from it
    expect = (body.displaced_water_mass * np.array(body.buoyancy_centre) - (mwf - mf) * np.array([cx, 0.0, cz]))
    assert mp.buoyancy_centre == pytest.approx(expect / (body.displaced_water_mass - mwf), abs=1e-15)


def eq5_one_layer(c, t, d):
    c1, c2, c3, c4, c5, c6 = c
    return (t * sum(c), d * t * (c2 - c5 + (c4 + c6 - c1 - c3) / 2), d * math.sqrt(3) / 2 * t * (c3 + c4 - c1 - c6))


def test_single_ring_wrench_is_eq5_with_one_layer():
    d = 0.06                                    # the preset's holder radius (docs/robot.md)
    t = 0.0075                                  # a per-feather thrust [N]
    for c in itertools.product([0, 1], repeat=6):
        cfg = ring_configuration(paper_robot(), "".join(map(str, c)))
        w = layer_matrix_from_vectors(cfg.robot, np.asarray(cfg.attached, dtype=float)[None])[0] @ [t]
        t_tot, pitch, roll = eq5_one_layer(c, t, d)
        assert w[2] == pytest.approx(t_tot, abs=1e-15)
        assert w[4] == pytest.approx(pitch, abs=1e-15) and w[3] == pytest.approx(roll, abs=1e-15)
        assert abs(w[5]) < 1e-15 and abs(w[0]) < 1e-15 and abs(w[1]) < 1e-15
