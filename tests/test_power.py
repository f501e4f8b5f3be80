"""Joint power and work (``predyn.results.power``): the rule that integrates it, the mirror that
gives the second step, and an external wrench's power against Pinocchio's link velocities."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from pinref import PinTwin
from predyn.dynamics.kinematics import link_poses
from predyn.results.power import integral, step_work, stride_work, wrench_power


@pytest.mark.parametrize("samples", [101, 102, 3])
def test_the_rule_is_exact_for_cubics_and_falls_back_on_an_odd_count(samples):
    """Simpson's rule integrates a cubic exactly; with an odd number of intervals the last one is
    a trapezoid (exact for a line, close for the cubic)."""
    t = np.linspace(0.0, 0.5, samples)
    values = np.column_stack([1 + 2 * t - 3 * t**2 + 4 * t**3, 2 - t])
    exact = [0.5 + 0.25 - 0.125 + 0.0625, 1.0 - 0.125]
    np.testing.assert_allclose(integral(values, t), exact, rtol=1e-12 if samples % 2 else 1e-4)


def test_a_sign_change_splits_into_positive_and_negative_work():
    t = np.linspace(0.0, 1.0, 2001)
    work = step_work(t, np.sin(2 * np.pi * t)[:, None], 1.0)
    np.testing.assert_allclose(work, [[1 / np.pi, -1 / np.pi]], rtol=1e-5)


def test_the_second_step_is_each_dof_as_its_twin():
    step = np.array([[3.0, -1.0], [5.0, -2.0], [7.0, -0.5]])
    names = ["knee_flexion_l", "knee_flexion_r", "spine1_bending"]
    np.testing.assert_allclose(stride_work(names, step), [[8.0, -3.0], [8.0, -3.0], [14.0, -1.0]])


def test_a_wrench_delivers_force_times_point_velocity_and_moment_times_spin(model, rng):
    """Pinocchio's world-aligned twist of the link at the wrench's point: P = F · v + M · ω."""
    twin = PinTwin(model)
    links = ["ankle_inversion_l", "toe_dorsiflexion_r", "wrist_deviation_l"]
    for _ in range(3):
        q, qd, _ = random_state(model, rng)
        poses = link_poses(model, q)
        wrenches, expected = [], 0.0
        pin.forwardKinematics(twin.pm, twin.pd, twin.vec(q), twin.vec(qd))
        for link in links:
            pose = np.asarray(poses[model.index(link)], dtype=float)
            point = pose[:3, 3] + pose[:3, :3] @ rng.uniform(-0.1, 0.1, 3)
            force, moment = rng.uniform(-300, 300, 3), rng.uniform(-20, 20, 3)
            wrenches.append((0.0, link, force, point, moment))
            jid = twin.pm.getJointId(link)
            frame = pin.SE3(np.eye(3), point)  # at the point, world axes
            twist = frame.actInv(twin.pd.oMi[jid]).act(twin.pd.v[jid])
            expected += force @ twist.linear + moment @ twist.angular
        power = wrench_power(model, np.array([0.0]), q[None, :], qd[None, :], wrenches)
        assert power[0] == pytest.approx(expected, rel=1e-6, abs=1e-6)
