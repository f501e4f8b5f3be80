"""Our recursive Lagrangian dynamics against Pinocchio's RNEA on the exported URDF."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from pinref import PinTwin
from predyn.dynamics.kinematics import center_of_mass, link_point, link_poses
from predyn.dynamics.lagrange import ExternalLoad, inverse_dynamics
from predyn.urdf import constant_part

N_STATES = 50


@pytest.fixture(scope="module")
def twin(model):
    return PinTwin(model)


def _random_loads(model, rng):
    links = ["toe_dorsiflexion_r", "ankle_inversion_l", "wrist_deviation_r", "spine3_rotation", "head_rotation"]
    return [
        ExternalLoad(link, rng.uniform(-0.1, 0.1, 3), rng.uniform(-300, 300, 3),
                     rng.uniform(-20, 20, 3) if k % 2 == 0 else None)
        for k, link in enumerate(links)
    ]


@pytest.mark.parametrize("with_loads", [False, True])
def test_torques_equal_pinocchio_rnea(model, twin, rng, with_loads):
    worst = 0.0
    for _ in range(N_STATES):
        q, qd, qdd = random_state(model, rng)
        loads = _random_loads(model, rng) if with_loads else []
        ours = inverse_dynamics(model, q, qd, qdd, loads)
        ref = twin.rnea(q, qd, qdd, loads)
        worst = max(worst, np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))
    assert worst <= 1e-9


def test_world_frames_and_com_equal_pinocchio(model, twin, rng):
    for _ in range(10):
        q, _, _ = random_state(model, rng)
        pin.forwardKinematics(twin.pm, twin.pd, twin.vec(q))
        pin.updateFramePlacements(twin.pm, twin.pd)
        poses = link_poses(model, q)
        for i, dof in enumerate(model.dofs):
            placement = twin.pd.oMi[twin.pm.getJointId(dof.name)]
            # the URDF joint frame is the DH frame i without its constant part: A_i · K_i⁻¹
            expected = poses[i] @ np.linalg.inv(constant_part(dof))
            assert np.allclose(placement.homogeneous, expected, atol=1e-12)
        com_ref = pin.centerOfMass(twin.pm, twin.pd, twin.vec(q))
        assert np.allclose(center_of_mass(model, q).ravel(), com_ref, atol=1e-12)


def test_foot_points_are_on_the_floor_when_standing(model):
    q = np.zeros(model.n_dof)
    q[model.index("pelvis_tz")] = model.info["standing_hip_height"]
    for fp in model.foot_points:
        assert abs(float(link_point(model, q, fp.link, fp.offset)[2, 0])) < 1e-12


def test_weight_of_the_default_human_is_about_770_newtons(model):
    assert model.total_mass * 9.81 == pytest.approx(770.0, rel=0.01)
    q = np.zeros(model.n_dof)
    tau = inverse_dynamics(model, q, q, q)
    assert tau[model.index("pelvis_tz")] == pytest.approx(model.total_mass * 9.81, rel=1e-12)
