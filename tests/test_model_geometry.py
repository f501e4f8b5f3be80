"""The built model's joints sit where the anatomical layout puts them."""

from __future__ import annotations

import numpy as np
import pytest

from predyn.dynamics.kinematics import joint_frame, link_poses
from predyn.model.dh_fit import AxisLine, fit_branch
from predyn.model.human import branch_specs, build, layout, mirrored
from predyn.task.stairs import standing_q


def _given_axes(stature: float, mass: float, sex: str) -> dict[str, object]:
    out = {}
    for branch, _, joints in branch_specs(layout(stature, mass, sex)):
        for j in joints:
            spec = mirrored(j) if branch.endswith("_l") else j
            out[spec.name] = spec
    return out


@pytest.mark.parametrize("stature, mass, sex", [(1.70, 78.5, "male"), (1.60, 60.0, "female")])
def test_every_joint_axis_lies_on_its_anatomical_axis_at_q_zero(stature, mass, sex):
    model = build(stature, mass, sex)
    poses = link_poses(model, np.zeros(model.n_dof))  # q = 0: standing, the pelvis origin at the world's
    given = _given_axes(stature, mass, sex)
    for i, dof in enumerate(model.dofs):
        frame = np.asarray(joint_frame(model, poses, i), dtype=float)
        spec = given[dof.name]
        direction = spec.axis / np.linalg.norm(spec.axis)
        assert abs(frame[:3, 2] @ direction) == pytest.approx(1.0, abs=1e-9), dof.name
        off = frame[:3, 3] - spec.point
        off -= (off @ direction) * direction  # distance of the layout's point from the model's axis
        assert np.linalg.norm(off) < 1e-9, f"{dof.name}: axis {np.linalg.norm(off):.3f} m from its joint centre"


def test_ankle_dorsiflexion_turns_the_foot_about_the_ankle_not_the_knee():
    model = build()
    q = standing_q(model)
    ankle, ball = model.index("ankle_dorsiflexion_l"), model.index("ankle_inversion_l")  # their frames: ankle, ball

    def where(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        poses = link_poses(model, q)
        return np.asarray(poses[ankle], dtype=float)[:3, 3], np.asarray(poses[ball], dtype=float)[:3, 3]

    ankle_before, ball_before = where(q)
    q[ankle] += 0.5
    ankle_after, ball_after = where(q)
    assert np.allclose(ankle_before, ankle_after, atol=1e-12)  # the ankle joint stays put
    assert ball_after[2] > ball_before[2] + 0.05  # and dorsiflexion lifts the toes


def test_parallel_axes_get_their_offset_in_the_row_between_them():
    """Two parallel axes 0.4 m apart (a knee and an ankle): the first row carries a = 0.4."""
    y = np.array([0.0, 1.0, 0.0])
    axes = [AxisLine(y, np.array([0.0, 0.0, 0.5])), AxisLine(-y, np.array([0.0, 0.0, 0.1])),
            AxisLine(np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 0.1]))]
    _, rows, frames = fit_branch(np.eye(4), axes)
    assert abs(rows[0].a) == pytest.approx(0.4) and rows[0].d == pytest.approx(0.0)
    assert rows[1].a == pytest.approx(0.0, abs=1e-12)
    assert np.allclose(frames[0][:3, 3], [0.0, 0.0, 0.1])
