"""The stance foot as the root of the body: the 6 global DOFs from the other 49.

Over the whole predicted step the left (leading) foot's toe segment lies still on its
tread: it strikes with the forefoot, the heel comes down, and the toes stay flat. So the
pelvis pose follows from that segment's fixed pose F and the joint angles between them:

    G(q_global) = F · L(q_joints)⁻¹,   L = G(0)⁻¹ · A_toe(0_global, q_joints),

and the 6 global DOFs are read back from G (translations along the world axes,
rotations about Z, X, Y in the order of the model's chain; product of exponentials).
Their velocities and accelerations are the exact time derivatives by the chain rule.
The stance contact then holds everywhere in time, not only at the nodes: B-splines of
all 55 DOFs can hold a foot at only as many times as they have control points.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from predyn.dynamics.kinematics import joint_frame, link_poses
from predyn.errors import InputError
from predyn.model.schema import Model

N_GLOBAL = 6
ROTATION_AXES = (2, 0, 1)  # the global rotations turn about world Z, then X, then Y


def _rigid_inverse(t: ca.SX) -> ca.SX:
    r = t[:3, :3]
    out = ca.SX.eye(4)
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ t[:3, 3]
    return out


@dataclass
class StanceRoot:
    """The body hung from one link held at a fixed world pose ``fixed`` (4×4)."""

    model: Model
    link: str
    fixed: np.ndarray

    def __post_init__(self) -> None:
        self.n_joint = self.model.n_dof - N_GLOBAL
        self._axes_signs()

    def _axes_signs(self) -> None:
        """Signs s_k with axis_k = s_k · e_k at the zero configuration; refuse other layouts."""
        poses = link_poses(self.model, np.zeros(self.model.n_dof))
        axes = [np.asarray(joint_frame(self.model, poses, i))[:3, 2] for i in range(N_GLOBAL)]
        expected = (0, 1, 2, *ROTATION_AXES)
        kinds = ["prismatic"] * 3 + ["revolute"] * 3
        self.signs = np.zeros(N_GLOBAL)
        for i, (axis, k) in enumerate(zip(axes, expected)):
            dof = self.model.dofs[i]
            if dof.kind != kinds[i] or abs(abs(axis[k]) - 1.0) > 1e-9:
                raise InputError(f"model {self.model.name}", f"dof {dof.name}",
                                 "the global DOFs must translate along X, Y, Z and then rotate about Z, X, Y")
            self.signs[i] = np.sign(axis[k])
        self.origin0 = np.asarray(poses[N_GLOBAL - 1])[:3, 3]
        self.rotation0 = np.asarray(poses[N_GLOBAL - 1])[:3, :3]

    def global_q(self, joints: ca.SX) -> ca.SX:
        """(6,) global DOF values that put ``link`` at its fixed pose, from the joint values (49,)."""
        q0 = ca.vertcat(ca.SX.zeros(N_GLOBAL), joints)
        poses = link_poses(self.model, q0)
        g0 = poses[N_GLOBAL - 1]
        relative = _rigid_inverse(g0) @ poses[self.model.index(self.link)]
        g = ca.DM(self.fixed) @ _rigid_inverse(relative)
        m = g[:3, :3] @ ca.DM(self.rotation0).T  # Rz(a) Rx(b) Ry(c)
        b = ca.asin(m[2, 1])
        c = ca.atan2(-m[2, 0], m[2, 2])
        a = ca.atan2(-m[0, 1], m[1, 1])
        translation = g[:3, 3] - ca.DM(self.origin0)
        values = ca.vertcat(translation, a, b, c)
        return values * ca.DM(self.signs)

    @cached_property
    def function(self) -> ca.Function:
        """(joints, joint velocities, joint accelerations), each (49,) → full q, q̇, q̈ (55,)."""
        j, jd, jdd = (ca.SX.sym(n, self.n_joint) for n in ("j", "jd", "jdd"))
        qg = self.global_q(j)
        qdg = ca.jtimes(qg, j, jd)
        qddg = ca.jtimes(qdg, j, jd) + ca.jtimes(qdg, jd, jdd)
        full = [ca.vertcat(g, x) for g, x in ((qg, j), (qdg, jd), (qddg, jdd))]
        return ca.Function("stance_root", [j, jd, jdd], full, ["j", "jd", "jdd"], ["q", "qd", "qdd"])

    def expand(self, j: np.ndarray, jd: np.ndarray, jdd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint profiles (m, 49) each → full q, q̇, q̈ (m, 55)."""
        fn = self.function.map(j.shape[0])
        out = fn(j.T, jd.T, jdd.T)
        return tuple(np.asarray(o).T for o in out)

