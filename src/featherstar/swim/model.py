"""The swimming robot's mass properties and feather arrays for one configuration.

The robot file's body values describe the robot with **every slot holding a feather**. Each
missing feather takes away its plastic (mass rho_s w l t, or the layer's ``feather_mass_kg`` when
set), its displaced water (rho_w w l t) and its inertia about the centre of gravity (point mass at
the feather's centre), the moment of its weight and buoyancy about the centre of gravity, and its
hydrodynamics: strip-theory added mass rho_w pi (w/2)^2 l along its normal and quasi-steady normal
drag 1/2 rho_w C_n w l |v_n| v_n at its centre, C_n the high-Re flat-plate value for its aspect
ratio (featherstar.hydro.drag, Hoerner). A feather at rest lies radially outwards from its root;
its normal is the slot's thrust direction.

The reference point stays the full robot's centre of gravity. A shed feather of mass m_f and
volume V at centre c took buoyancy minus weight (rho_w V - m_f) g with it, so the robot's static
moment about that point changes by -(rho_w V - m_f) c x g_up: polypropylene is lighter than water,
so the side that lost a feather becomes heavy (2.1e-4 N m per 120 x 40 mm feather, a fifth of its
controller-1 thrust torque at d; little else resists rotation about the thrust axis). The kernel applies all
static moments as buoyancy m_w' g at an effective centre of buoyancy r_b' = (m_w r_b - sum (rho_w V
- m_f) c) / m_w'. Only the inertia coupling of the shifted centre of gravity (< 0.3 mm) is neglected.

``flapping`` drag adds the stream's cross term with the feather's own flapping: for a plate whose
centre already moves at V_n, a stream U changes the quadratic drag by about 2 |V_n| U, so each
feather also gets linear damping 2 c_k Vbar with Vbar = A l / T, the mean normal speed of the
centre of a rigid feather over the stroke (amplitude A, length l, period T).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from featherstar import constants
from featherstar.hydro.drag import FlatPlateDrag
from featherstar.robot.configuration import Configuration
from featherstar.robot.layout import Layer, Slot


@dataclasses.dataclass(frozen=True)
class FeatherArrays:
    """Per attached feather (K of them), body frame.

    Attributes:
        root, centre: (K, 3) [m]; normal: (K, 3) thrust direction; radial: (K, 3) outwards along the
        feather; drag: (K,) 1/2 rho C_n A [kg/m]; added_mass: (K,) [kg]; layer: (K,) 0-based.
    """

    root: np.ndarray
    centre: np.ndarray
    normal: np.ndarray
    radial: np.ndarray
    drag: np.ndarray
    drag_linear: np.ndarray
    added_mass: np.ndarray
    layer: np.ndarray


def feather_mass(layer: Layer) -> float:
    """Mass that leaves with one feather of ``layer`` [kg]."""
    if layer.feather_mass > 0:
        return layer.feather_mass
    return constants.POLYPROPYLENE_DENSITY * layer.feather_width * layer.feather_length * constants.FEATHER_THICKNESS


def _radial(slot: Slot) -> np.ndarray:
    p = slot.position.copy()
    n = np.asarray(slot.direction)
    p = p - np.dot(p, n) * n
    norm = np.linalg.norm(p)
    return p / norm if norm > 0 else np.zeros(3)


def feather_arrays(config: Configuration) -> FeatherArrays:
    """Arrays of the attached feathers of ``config``."""
    rows = []
    rho = constants.WATER_DENSITY
    for (j, layer, slot), on in zip(config.robot.flat_slots, config.attached):
        if not on:
            continue
        e = _radial(slot)
        w, length = layer.feather_width, layer.feather_length
        cn = FlatPlateDrag().kernel_form(w, length).cn0
        c = 0.5 * rho * cn * w * length
        vbar = layer.stroke.amplitude * length / layer.stroke.period
        rows.append((slot.position, slot.position + 0.5 * length * e, np.asarray(slot.direction), e,
                     c, 2.0 * c * vbar, rho * np.pi * (w / 2) ** 2 * length, j))
    if not rows:
        z = np.zeros((0, 3))
        return FeatherArrays(z, z, z, z, np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0, dtype=np.int64))
    root, centre, normal, radial, drag, drag_linear, added_mass, layers = zip(*rows)
    return FeatherArrays(np.array(root, dtype=float), np.array(centre, dtype=float), np.array(normal, dtype=float),
                         np.array(radial, dtype=float), np.array(drag, dtype=float),
                         np.array(drag_linear, dtype=float), np.array(added_mass, dtype=float),
                         layer=np.array(layers, dtype=np.int64))


@dataclasses.dataclass(frozen=True)
class MassProperties:
    """Mass properties of the robot in one configuration.

    Attributes:
        mass, displaced_water_mass: [kg]; inertia: (3,) [kg m^2];
        M: (6, 6) rigid-body + body added mass + feather added mass [kg, kg m, kg m^2];
        buoyancy_centre: (3,) effective centre of buoyancy in the body frame [m], carrying the
            moments of the shed feathers' weight and buoyancy (module docstring).
    """

    mass: float
    displaced_water_mass: float
    inertia: np.ndarray
    M: np.ndarray
    buoyancy_centre: np.ndarray


def mass_properties(config: Configuration, feathers: FeatherArrays | None = None) -> MassProperties:
    """Mass properties of ``config`` (see module docstring)."""
    robot = config.robot
    body = robot.body
    m, mw = body.mass, body.displaced_water_mass
    inertia = np.array(body.inertia, dtype=float)
    static = mw * np.asarray(body.buoyancy_centre, dtype=float)      # sum of buoyancy-weight moments [kg m]
    for (_, layer, slot), on in zip(robot.flat_slots, config.attached):
        if on:
            continue
        mf = feather_mass(layer)
        c = slot.position + 0.5 * layer.feather_length * _radial(slot)
        mwf = constants.WATER_DENSITY * layer.feather_width * layer.feather_length * constants.FEATHER_THICKNESS
        m -= mf
        mw -= mwf
        static -= (mwf - mf) * c
        inertia -= mf * np.array([c[1] ** 2 + c[2] ** 2, c[0] ** 2 + c[2] ** 2, c[0] ** 2 + c[1] ** 2])
    if m <= 0 or np.any(inertia <= 0):
        raise ValueError(f"configuration {config} leaves the body with mass {m} kg / inertia {inertia.tolist()}; "
                         f"check the robot file's feather masses")
    if mw < 0:
        raise ValueError(f"configuration {config} leaves the body displacing {mw} kg of water; check the robot "
                         f"file's displaced_water_kg")
    f = feathers if feathers is not None else feather_arrays(config)
    M = np.diag(np.concatenate([[m, m, m], inertia]) + np.asarray(body.added_mass))
    for k in range(len(f.drag)):
        g = np.concatenate([f.normal[k], np.cross(f.centre[k], f.normal[k])])
        M += f.added_mass[k] * np.outer(g, g)
    return MassProperties(mass=m, displaced_water_mass=mw, inertia=inertia, M=M,
                          buoyancy_centre=static / mw if mw > 0 else np.zeros(3))
