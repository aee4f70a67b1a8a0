"""The baseline a researcher would write by hand: the same feather equations as a NumPy
right-hand side (vectorised over bodies, dense O(N^3) mass matrix via einsum) for
scipy.integrate.solve_ivp. Used by bench_feather.py for the speed ratio and by the tests as an
independent second implementation of the kernel's equations.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from featherstar.feather import FeatherParams
from featherstar.hydro import WATER, Medium
from featherstar.hydro.drag import DragModel, FlatPlateDrag
from featherstar.stroke import Stroke
from featherstar.stroke.profile import angle_rate_acc_scalar


@dataclasses.dataclass
class NumpyFeather:
    feather: FeatherParams
    stroke: Stroke
    medium: Medium = WATER
    drag: DragModel = dataclasses.field(default_factory=FlatPlateDrag)
    gravity: float = 9.80665
    #: Speed U [m/s] of a stream against the thrust: the water moves at (0, -U).
    inflow: float = 0.0

    def __post_init__(self):
        f = self.feather
        n = f.elements
        le = f.element_length
        self.n = n
        self.lengths = np.full(n, le)
        self.lengths[-1] /= 2
        frac = self.lengths / le
        self.mass = f.mass_per_length * self.lengths
        self.added = self.medium.density * math.pi * (f.width / 2) ** 2 * self.lengths
        self.inertia = (self.mass + self.added) * self.lengths**2 / 12
        self.weight = (f.density - self.medium.density) * f.width * f.thickness * self.gravity * self.lengths
        self.k = f.bending_stiffness / le
        self.lr = le / 2
        self.root_mass = f.mass_per_length * self.lr
        self.root_added = self.medium.density * math.pi * (f.width / 2) ** 2 * self.lr
        self.root_weight = (f.density - self.medium.density) * f.width * f.thickness * self.gravity * self.lr
        self.B = np.tril(np.broadcast_to(self.lengths, (n, n)), -1) + np.diag(self.lengths / 2)
        del frac

    def _drag(self, v, om, e, nrm, lengths):
        """Drag force (k, 2) and moment (k,) on bodies with centre velocity v (k, 2), rate om (k,)."""
        f, rho, nu = self.feather, self.medium.density, self.medium.kinematic_viscosity
        if rho == 0:
            return np.zeros_like(v), np.zeros(len(om))
        area = f.width * lengths
        ut = np.sum(v * e, axis=1)
        unc = np.sum(v * nrm, axis=1)
        _, ct = self.drag.coefficients(np.ones_like(ut), np.abs(ut) * f.width / nu, f.width, f.length)
        force = (-0.5 * ct * rho * area * np.abs(ut) * ut)[:, None] * e
        moment = np.zeros(len(om))
        for sign in (-1.0, 1.0):
            s = sign * lengths / (2 * math.sqrt(3))
            un = unc + s * om
            cn, _ = self.drag.coefficients(np.abs(un) * f.width / nu, np.ones_like(un), f.width, f.length)
            fn = -0.25 * cn * rho * area * np.abs(un) * un
            force += fn[:, None] * nrm
            moment += s * fn
        return force, moment

    def rhs(self, t, y):
        n, L = self.n, self.lengths
        s = self.stroke
        phi, phid, phidd = angle_rate_acc_scalar(t, s.rise, s.fall, s.hold, s.amplitude, s.shape_code)
        th, om = y[:n], y[n:2 * n]
        e = np.stack([np.cos(th), -np.sin(th)], 1)
        nrm = np.stack([-np.sin(th), -np.cos(th)], 1)
        er = np.array([math.cos(phi), -math.sin(phi)])
        nr = np.array([-math.sin(phi), -math.cos(phi)])

        def before(x):  # sums over bodies k < i
            return np.cumsum(x, axis=0) - x

        vel_steps = (L * om)[:, None] * nrm
        v = self.lr * phid * nr + before(vel_steps) + 0.5 * vel_steps
        acc_steps = -(L * om**2)[:, None] * e
        b = self.lr * (phidd * nr - phid**2 * er) + before(acc_steps) + 0.5 * acc_steps
        water = np.array([0.0, -self.inflow])
        fd, tau = self._drag(v - water, om, e, nrm, L)
        # Added-mass force -m_a (dV_n/dt) n on the velocity relative to the water, dV_n/dt =
        # a.n - om V_t: the om V_t part.
        fd = fd + (self.added * om * np.sum((v - water) * e, axis=1))[:, None] * nrm
        force = fd + np.stack([np.zeros(n), -self.weight], 1)
        nb = np.sum(nrm * b, axis=1)
        gb = self.mass[:, None] * b + (self.added * nb)[:, None] * nrm
        r = force - gb
        q = np.sum(nrm * (self.B.T @ r), axis=1) + tau
        rel = np.diff(np.concatenate([[phi], th]))
        spring = self.k * rel
        q -= spring
        q[:-1] += spring[1:]
        d = nrm @ nrm.T
        mass = (self.B.T * self.mass) @ self.B * d
        mass += np.einsum("ij,ik,ij,ik,i->jk", self.B, self.B, d, d, self.added)
        mass += np.diag(self.inertia)
        alpha = np.linalg.solve(mass, q)
        acc = b + before((L * alpha)[:, None] * nrm) + (0.5 * L * alpha)[:, None] * nrm
        na = np.sum(nrm * acc, axis=1)
        ga = self.mass[:, None] * acc + (self.added * na)[:, None] * nrm
        # Root half-element, rotating with the actuator.
        ar = 0.5 * self.lr * (phidd * nr - phid**2 * er)
        vr = 0.5 * self.lr * phid * nr
        fr, _ = self._drag((vr - water)[None], np.array([phid]), er[None], nr[None], np.array([self.lr]))
        fr = fr + self.root_added * phid * ((vr - water) @ er) * nr
        gr = self.root_mass * ar + self.root_added * (ar @ nr) * nr
        fz = np.sum(force[:, 1] - ga[:, 1]) + fr[0, 1] - self.root_weight - gr[1]
        thrust = fz + np.sum(self.weight) + self.root_weight
        return np.concatenate([om, alpha, [thrust]])

    def initial_state(self):
        from featherstar.feather import static_equilibrium

        y = np.zeros(2 * self.n + 1)
        y[: self.n] = static_equilibrium(self.feather, self.medium, 0.0, self.gravity).angles
        return y


def solve_baseline(feather: FeatherParams, stroke: Stroke, cycles: int = 10, rtol: float = 1e-6,
                   atol: float = 1e-8, method: str = "LSODA"):
    """Integrate with solve_ivp; return (cycle mean thrusts (cycles,) [N], number of RHS calls)."""
    from scipy.integrate import solve_ivp

    model = NumpyFeather(feather, stroke)
    period = stroke.period
    sol = solve_ivp(model.rhs, (0.0, cycles * period), model.initial_state(), method=method, rtol=rtol,
                    atol=atol, t_eval=np.arange(cycles + 1) * period)
    impulse = sol.y[-1]
    return np.diff(impulse) / period, sol.nfev
