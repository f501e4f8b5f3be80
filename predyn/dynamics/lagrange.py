"""Inverse dynamics by the recursive Lagrangian formulation (seed eqs. 4–7).

Hollerbach's 4×4 recursive Lagrangian, on a branched tree:

* forward:  A_i = A_p T_i,  B_i = Ȧ_i,  C_i = Ä_i  (world pose and its derivatives)
* backward: D_i = J_i C_iᵀ + Σ_c T_c D_c,  E_i = m_i r_i + Σ_c T_c E_c,
  F_i = Σ_k r_k δ_ik + Σ_c T_c F_c  (over the children c of i)
* τ_i = tr(∂A_i/∂q_i D_i) − gᵀ ∂A_i/∂q_i E_i − Σ_f fᵀ ∂A_i/∂q_i F_i^f − Σ_h hᵀ z_i

with ∂A_i/∂q_i = P_i Δ DH_i, P_i the frame just before DOF i and z_i its axis in the
world (revolute DOFs only). J_i is the pseudo-inertia ∫ r rᵀ dm of link i in
homogeneous coordinates. The 6 global DOFs are ordinary (unactuated) entries of τ:
their values are the generalized forces the environment must supply.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from predyn.dynamics import backend as bk
from predyn.dynamics.backend import Array
from predyn.dynamics.kinematics import delta, dh_matrix, homogeneous, joint_frame
from predyn.model.schema import Model


@dataclass(frozen=True)
class ExternalLoad:
    """A force and a moment, both in world axes, acting on ``link`` at ``point``.

    ``point`` (3,) is in the link's own frame; force (3,) in N, moment (3,) in N·m.
    Entries may be floats or CasADi symbols.
    """

    link: str
    point: Array
    force: Array
    moment: Array | None = None


def pseudo_inertia(model: Model) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """Per link: (J (4×4), mass, m·[r; 1] (4, 1)) summed over its segments, link frame."""
    out = [(np.zeros((4, 4)), 0.0, np.zeros((4, 1))) for _ in model.dofs]
    for seg in model.segments:
        i = model.index(seg.link)
        c = np.asarray(seg.com, dtype=float)
        spread = 0.5 * np.trace(seg.inertia) * np.eye(3) - seg.inertia  # ∫ρρᵀ about COM
        j = np.zeros((4, 4))
        j[:3, :3] = spread + seg.mass * np.outer(c, c)
        j[:3, 3] = j[3, :3] = seg.mass * c
        j[3, 3] = seg.mass
        jj, m, mr = out[i]
        out[i] = (jj + j, m + seg.mass, mr + seg.mass * homogeneous(c))
    return out


def _as_column4(v: Array, w: float) -> Array:
    """A 3-vector as a homogeneous column (4, 1) with last entry w."""
    if bk.is_symbolic(v):
        import casadi as ca

        return ca.vertcat(ca.reshape(v, 3, 1), w)
    return np.append(np.asarray(v, dtype=float).reshape(3), w).reshape(4, 1)


def inverse_dynamics(
    model: Model,
    q: Array,
    qd: Array,
    qdd: Array,
    loads: list[ExternalLoad] = (),
) -> Array:
    """Generalized forces τ (n_dof,) that produce accelerations ``qdd``.

    N·m for revolute DOFs, N for prismatic ones. Entries of the global DOFs are the
    residual forces that no joint supplies (zero when ``loads`` balance the body).
    """
    n = model.n_dof
    parents = model.parent_index()
    children: list[list[int]] = [[] for _ in range(n)]
    for i, p in enumerate(parents):
        if p >= 0:
            children[p].append(i)

    g = np.append(np.asarray(model.gravity, dtype=float), 0.0).reshape(4, 1)
    zero = np.zeros((4, 4))

    poses: list[Array] = []
    vel: list[Array] = []
    acc: list[Array] = []
    local: list[Array] = []
    dA: list[Array] = []  # ∂A_i/∂q_i
    for i, dof in enumerate(model.dofs):
        qi, vi, ai = bk.entry(q, i), bk.entry(qd, i), bk.entry(qdd, i)
        dh = dh_matrix(dof, qi)
        p = parents[i]
        a_p = poses[p] if p >= 0 else np.eye(4)
        b_p = vel[p] if p >= 0 else zero
        c_p = acc[p] if p >= 0 else zero
        origin = dof.origin
        t = origin @ dh
        d_dh = delta(dof) @ dh
        dd_dh = delta(dof) @ d_dh
        frame = joint_frame(model, poses, i)
        b_o = b_p @ origin
        local.append(t)
        poses.append(a_p @ t)
        dA.append(frame @ d_dh)
        vel.append(b_o @ dh + dA[i] * vi)
        acc.append((c_p @ origin) @ dh + (b_o @ d_dh) * (2 * vi) + frame @ (dd_dh * (vi * vi) + d_dh * ai))

    inertia = pseudo_inertia(model)
    by_link: dict[int, list[tuple[Array, Array]]] = {}
    moments: list[tuple[int, Array]] = []
    for load in loads:
        k = model.index(load.link)
        by_link.setdefault(k, []).append((_as_column4(load.point, 1.0), _as_column4(load.force, 0.0)))
        if load.moment is not None:
            moments.append((k, _as_column4(load.moment, 0.0)))

    d_acc: list[Array] = [None] * n
    e_acc: list[Array] = [None] * n
    f_acc: list[dict[int, Array]] = [dict() for _ in range(n)]
    tau: list[Array] = [None] * n
    for i in reversed(range(n)):
        j, m, mr = inertia[i]
        d_i = j @ acc[i].T if m > 0 else None
        e_i = mr if m > 0 else None
        f_i: dict[int, Array] = {}
        for slot, (point, _force) in enumerate(by_link.get(i, [])):
            f_i[(i, slot)] = point
        for c in children[i]:
            t_c = local[c]
            if d_acc[c] is not None:
                d_i = t_c @ d_acc[c] if d_i is None else d_i + t_c @ d_acc[c]
            if e_acc[c] is not None:
                e_i = t_c @ e_acc[c] if e_i is None else e_i + t_c @ e_acc[c]
            for key, r in f_acc[c].items():
                f_i[key] = t_c @ r
        d_acc[i], e_acc[i], f_acc[i] = d_i, e_i, f_i

        tau_i: Array = 0.0
        if d_i is not None:
            tau_i = tau_i + bk.trace_of_product(dA[i], d_i)
        if e_i is not None:
            tau_i = tau_i - bk.dot(g, dA[i] @ e_i)
        for (k, slot), r in f_i.items():
            force = by_link[k][slot][1]
            tau_i = tau_i - bk.dot(force, dA[i] @ r)
        tau[i] = tau_i
    if moments:
        _add_moment_terms(model, poses, moments, tau)
    return bk.stack(tau)


def _add_moment_terms(model: Model, poses: list[Array], moments: list[tuple[int, Array]], tau: list[Array]) -> None:
    """τ_i −= hᵀ z_i for every revolute DOF i on the path from the root to the loaded link."""
    parents = model.parent_index()
    for k, h in moments:
        i = k
        while i >= 0:
            if model.dofs[i].kind == "revolute":
                axis = joint_frame(model, poses, i)[:, 2:3]  # (4, 1), w = 0
                tau[i] = tau[i] - bk.dot(h, axis)
            i = parents[i]
