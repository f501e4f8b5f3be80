"""Exactness checks: a closed-form pendulum, derivatives, the implied mass matrix, mirroring."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import random_state
from pinref import PinTwin
from predyn.dynamics.kinematics import link_point
from predyn.dynamics.lagrange import ExternalLoad, inverse_dynamics
from predyn.model.schema import Dof, Model, Segment

G = 9.81


def two_link_pendulum(l1=0.7, l2=0.5, m1=2.0, m2=1.5) -> Model:
    """A planar double pendulum in the world XY plane, gravity along −Y, rods of uniform mass."""

    def dof(name, parent, length):
        return Dof(name, "global", parent, "revolute", 0.0, 0.0, length, 0.0, np.eye(4),
                   -np.pi, np.pi, -100.0, 100.0, True, "keep")

    def rod(name, link, mass, length):
        izz = mass * length**2 / 12
        return Segment(name, link, mass, np.array([-length / 2, 0.0, 0.0]), np.diag([1e-4, izz, izz]))

    return Model("pendulum", (dof("j1", None, l1), dof("j2", "j1", l2)),
                 (rod("rod1", "j1", m1, l1), rod("rod2", "j2", m2, l2)), (), (),
                 np.array([0.0, -G, 0.0]), {})


def closed_form(q, qd, qdd, l1=0.7, l2=0.5, m1=2.0, m2=1.5):
    """Textbook two-link equations of motion (angles from the X axis, COMs at mid-rod)."""
    c1, c2 = l1 / 2, l2 / 2
    i1, i2 = m1 * l1**2 / 12, m2 * l2**2 / 12
    cos2, sin2 = np.cos(q[1]), np.sin(q[1])
    m11 = i1 + i2 + m1 * c1**2 + m2 * (l1**2 + c2**2 + 2 * l1 * c2 * cos2)
    m12 = i2 + m2 * (c2**2 + l1 * c2 * cos2)
    m22 = i2 + m2 * c2**2
    h = m2 * l1 * c2 * sin2
    g1 = (m1 * c1 + m2 * l1) * G * np.cos(q[0]) + m2 * c2 * G * np.cos(q[0] + q[1])
    g2 = m2 * c2 * G * np.cos(q[0] + q[1])
    tau1 = m11 * qdd[0] + m12 * qdd[1] - h * (2 * qd[0] * qd[1] + qd[1] ** 2) + g1
    tau2 = m12 * qdd[0] + m22 * qdd[1] + h * qd[0] ** 2 + g2
    return np.array([tau1, tau2])


def test_two_link_pendulum_is_exact(rng):
    model = two_link_pendulum()
    for _ in range(20):
        q, qd, qdd = rng.uniform(-3, 3, (3, 2))
        assert np.allclose(inverse_dynamics(model, q, qd, qdd), closed_form(q, qd, qdd), rtol=0, atol=1e-12)


def test_symbolic_and_float_paths_agree(model, rng):
    n = model.n_dof
    syms = [ca.SX.sym(s, n) for s in ("q", "qd", "qdd")]
    fn = ca.Function("tau", syms, [inverse_dynamics(model, *syms)])
    for _ in range(5):
        state = random_state(model, rng)
        assert np.allclose(np.asarray(fn(*state)).ravel(), inverse_dynamics(model, *state), rtol=1e-12, atol=1e-9)


def test_exact_derivatives_equal_central_differences(model, rng):
    n = model.n_dof
    x = ca.SX.sym("x", 3 * n)
    point, force = ca.SX.sym("p", 3), ca.SX.sym("f", 3)
    load = [ExternalLoad("toe_dorsiflexion_l", point, force, None)]
    tau = inverse_dynamics(model, x[:n], x[n:2 * n], x[2 * n:], load)
    jac = ca.Function("dtau", [x, point, force], [ca.jacobian(tau, ca.vertcat(x, force))])
    for _ in range(3):
        state = np.concatenate(random_state(model, rng))
        p, f = rng.uniform(-0.05, 0.05, 3), rng.uniform(-200, 200, 3)
        exact = np.asarray(jac(state, p, f))
        h = 1e-6
        fd = np.empty_like(exact)
        for j in range(3 * n + 3):
            e = np.zeros(3 * n + 3)
            e[j] = h

            def tau_at(z):
                zz, ff = z[:3 * n], z[3 * n:]
                return inverse_dynamics(model, zz[:n], zz[n:2 * n], zz[2 * n:], [ExternalLoad("toe_dorsiflexion_l", p, ff)])

            z0 = np.concatenate([state, f])
            fd[:, j] = (tau_at(z0 + e) - tau_at(z0 - e)) / (2 * h)
        scale = np.maximum(1.0, np.abs(exact))
        assert np.max(np.abs(exact - fd) / scale) < 1e-5


def implied_mass_matrix(model, q):
    """M[:, j] = τ(q, 0, e_j) − τ(q, 0, 0): the mass matrix the dynamics implies."""
    n = model.n_dof
    zero = np.zeros(n)
    base = inverse_dynamics(model, q, zero, zero)
    return np.column_stack([inverse_dynamics(model, q, zero, np.eye(n)[j]) - base for j in range(n)])


def test_mass_matrix_is_symmetric_positive_definite(model, rng):
    twin = PinTwin(model)
    for _ in range(5):
        q, _, _ = random_state(model, rng)
        m = implied_mass_matrix(model, q)
        assert np.max(np.abs(m - m.T)) < 1e-10 * np.max(np.abs(m))
        assert np.linalg.eigvalsh(m)[0] > 0
        assert np.allclose(m, twin.mass_matrix(q), rtol=0, atol=1e-10 * np.max(np.abs(m)))


def mirror_values(model, q):
    """Seed eq. 9: swap left/right limb values, negate the midline DOFs that change sign."""
    out = np.array(q, dtype=float)
    for i, d in enumerate(model.dofs):
        if d.mirror == "swap":
            twin = d.name[:-2] + ("_l" if d.name.endswith("_r") else "_r")
            out[i] = q[model.index(twin)]
        elif d.mirror == "negate":
            out[i] = -q[i]
    return out


@pytest.mark.parametrize("point_kind", ["foot_points", "spheres"])
def test_mirrored_values_give_the_mirror_image_posture(model, rng, point_kind):
    reflect = np.diag([1.0, -1.0, 1.0])
    for _ in range(5):
        q, _, _ = random_state(model, rng)
        qm = mirror_values(model, q)
        for pt in getattr(model, point_kind):
            other = pt.name[:-2] + ("_l" if pt.name.endswith("_r") else "_r") if pt.name[-2:] in ("_l", "_r") else pt.name
            twin = next(p for p in getattr(model, point_kind) if p.name == other)
            here = link_point(model, q, pt.link, pt.offset).ravel()
            there = link_point(model, qm, twin.link, twin.offset).ravel()
            assert np.allclose(reflect @ here, there, atol=1e-12)


def test_mirrored_motion_has_mirrored_torques(model, rng):
    q, qd, qdd = random_state(model, rng)
    tau = inverse_dynamics(model, q, qd, qdd)
    tau_m = inverse_dynamics(model, *(mirror_values(model, v) for v in (q, qd, qdd)))
    assert np.allclose(mirror_values(model, tau), tau_m, atol=1e-9 * np.max(np.abs(tau)))
