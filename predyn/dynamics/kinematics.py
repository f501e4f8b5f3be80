"""Forward kinematics on 4×4 Denavit–Hartenberg matrices (seed eqs. 1–3).

Every function takes the model and a configuration ``q`` of shape (n_dof,) given as
a NumPy array or a CasADi column, and returns floats or symbols to match.
``A[i]`` is the world pose of link i (the frame of DOF i), ``A_i = A_parent T_i``.
"""

from __future__ import annotations

import numpy as np

from predyn.dynamics import backend as bk
from predyn.dynamics.backend import Array
from predyn.model.schema import Dof, Model

# dT/dq = T·Δ-free form: for a rotation about z, d/dθ Rz(θ) = Δ_rev Rz(θ); for a
# translation along z, d/dd Tz(d) = Δ_pri. Both commute with Rz(θ)Tz(d).
DELTA_REVOLUTE = np.array(
    [[0.0, -1.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]
)
DELTA_PRISMATIC = np.zeros((4, 4))
DELTA_PRISMATIC[2, 3] = 1.0


def delta(dof: Dof) -> np.ndarray:
    """Δ such that ∂DH/∂q = Δ · DH (4×4)."""
    return DELTA_REVOLUTE if dof.kind == "revolute" else DELTA_PRISMATIC


def dh_matrix(dof: Dof, q: Array) -> Array:
    """Rz(θ) Tz(d) Tx(a) Rx(α) with the DOF value q added to θ or d."""
    theta = dof.theta + q if dof.kind == "revolute" else dof.theta
    d = dof.d + q if dof.kind == "prismatic" else dof.d
    ct, st = bk.cos(theta), bk.sin(theta)
    ca_, sa = bk.cos(dof.alpha), bk.sin(dof.alpha)
    return bk.matrix(
        [
            [ct, -st * ca_, st * sa, dof.a * ct],
            [st, ct * ca_, -ct * sa, dof.a * st],
            [0.0, sa, ca_, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _is_identity(m: np.ndarray) -> bool:
    return bool(np.array_equal(m, np.eye(4)))


def local_transform(dof: Dof, q: Array) -> Array:
    """T_i: parent frame → frame i, ``origin @ DH(q)``."""
    dh = dh_matrix(dof, q)
    return dh if _is_identity(dof.origin) else dof.origin @ dh


def joint_frame(model: Model, poses: list[Array], i: int) -> Array:
    """P_i = A_parent · origin_i: the world frame whose z axis is DOF i's axis."""
    dof = model.dofs[i]
    parent = model.parent_index()[i]
    base = poses[parent] if parent >= 0 else np.eye(4)
    if _is_identity(dof.origin):
        return base
    return base @ dof.origin


def link_poses(model: Model, q: Array) -> list[Array]:
    """World pose A_i (4×4) of every link frame, in DOF order."""
    parents = model.parent_index()
    poses: list[Array] = []
    for i, dof in enumerate(model.dofs):
        t = local_transform(dof, bk.entry(q, i))
        poses.append(t if parents[i] < 0 else poses[parents[i]] @ t)
    return poses


def link_poses_at(model: Model, q: np.ndarray) -> np.ndarray:
    """Link poses (m, n_dof, 4, 4) for each row of ``q`` (m, n_dof) (NumPy only): :func:`link_poses`'s
    A_i = A_parent · origin · DH(q_i), on all samples at once."""
    q = np.atleast_2d(np.asarray(q, dtype=float))
    parents = model.parent_index()
    out = np.empty((len(q), model.n_dof, 4, 4))
    for i, dof in enumerate(model.dofs):
        revolute = dof.kind == "revolute"
        theta = dof.theta + (q[:, i] if revolute else 0.0) + np.zeros(len(q))
        d = dof.d + (0.0 if revolute else q[:, i]) + np.zeros(len(q))
        ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(dof.alpha), np.sin(dof.alpha)
        t = np.zeros((len(q), 4, 4))
        t[:, 0] = np.column_stack([ct, -st * ca, st * sa, dof.a * ct])
        t[:, 1] = np.column_stack([st, ct * ca, -ct * sa, dof.a * st])
        t[:, 2, 1], t[:, 2, 2], t[:, 2, 3], t[:, 3, 3] = sa, ca, d, 1.0
        t = dof.origin @ t
        out[:, i] = t if parents[i] < 0 else out[:, parents[i]] @ t
    return out


def homogeneous(point: np.ndarray | list[float]) -> np.ndarray:
    """(3,) → (4, 1) with w = 1."""
    return np.append(np.asarray(point, dtype=float), 1.0).reshape(4, 1)


def point_position(pose: Array, offset: np.ndarray) -> Array:
    """World position (3, 1) of a point given in a link frame (seed eq. 3)."""
    return (pose @ homogeneous(offset))[:3, :]


def link_point(model: Model, q: Array, link: str, offset: np.ndarray) -> Array:
    """World position (3, 1) of a point fixed to ``link``."""
    return point_position(link_poses(model, q)[model.index(link)], offset)


def center_of_mass(model: Model, q: Array) -> Array:
    """Whole-body centre of mass (3, 1) in the world frame."""
    poses = link_poses(model, q)
    total = model.total_mass
    acc = None
    for seg in model.segments:
        term = point_position(poses[model.index(seg.link)], seg.com) * (seg.mass / total)
        acc = term if acc is None else acc + term
    return acc
