"""Inverse dynamics and its Jacobian as CasADi Functions (compile them with :mod:`predyn.codegen`).

Inputs are ``q`` (n, 1) in rad or m, ``qd`` (n, 1) in rad/s or m/s and ``qdd`` (n, 1)
in rad/s² or m/s², n = ``model.n_dof``, in the model's DOF order; ``tau`` (n, 1) is in
N·m or N, as for :func:`predyn.dynamics.lagrange.inverse_dynamics`.

The Jacobian uses the analytical derivatives of the recursive Newton–Euler algorithm in
world-frame spatial vectors (Carpentier & Mansard, RSS 2018, as Pinocchio's
``computeRNEADerivatives``) on the model's own DH kinematics and pseudo-inertias: a few
6-vector dot products per ancestor–descendant pair of DOFs. CasADi AD of the 4×4
Lagrangian (``method="ad"``) gives the same matrix to rounding with ≈3× the operations,
≈14× the run time and ≈5× the gcc time for the 55-DOF human: it redoes subtrees per column.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from predyn.dynamics.kinematics import joint_frame, link_poses
from predyn.dynamics.lagrange import inverse_dynamics, pseudo_inertia
from predyn.model.schema import Model

_NAMES_IN = ["q", "qd", "qdd"]
Body = tuple[float, ca.SX, ca.SX]  # spatial inertia: mass, mass·COM (3, 1), inertia about the origin (3, 3)


def inverse_dynamics_function(model: Model) -> ca.Function:
    """SX Function ``inverse_dynamics(q, qd, qdd) -> tau``, all (n, 1), from the Lagrangian."""
    q, qd, qdd = (ca.SX.sym(name, model.n_dof) for name in _NAMES_IN)
    tau = inverse_dynamics(model, q, qd, qdd)
    return ca.Function("inverse_dynamics", [q, qd, qdd], [tau], _NAMES_IN, ["tau"], {"cse": True})


def jacobian_function(model: Model, method: str = "analytic") -> ca.Function:
    """SX Function ``inverse_dynamics_jacobian(q, qd, qdd) -> (tau, dtau_dx)``.

    ``tau`` is (n, 1); ``dtau_dx`` is the (n, 3n) Jacobian of τ with respect to
    x = [q; qd; qdd], i.e. [∂τ/∂q, ∂τ/∂q̇, M] with M the (symmetric) mass matrix, sparse:
    entry (i, j) is structurally nonzero only when DOF j is an ancestor or descendant
    of DOF i. ``method``: "analytic" (spatial RNEA derivatives, fast; its τ agrees with
    :func:`inverse_dynamics` to rounding) or "ad" (CasADi AD of the Lagrangian).
    """
    q, qd, qdd = (ca.SX.sym(name, model.n_dof) for name in _NAMES_IN)
    if method == "analytic":
        tau, blocks = _rnea_derivatives(model, q, qd, qdd)
    elif method == "ad":
        tau = inverse_dynamics(model, q, qd, qdd)
        blocks = [ca.jacobian(tau, x) for x in (q, qd, qdd)]  # forward mode, one block each
    else:
        raise ValueError(f"unknown method {method!r}")
    jac = ca.sparsify(ca.horzcat(*blocks))
    names_out = ["tau", "dtau_dx"]
    return ca.Function("inverse_dynamics_jacobian", [q, qd, qdd], [tau, jac], _NAMES_IN, names_out, {"cse": True})


# --- spatial algebra on (6, 1) SX columns: motions (ω; v at the world origin), forces (n at the origin; f)
def _cross(a: ca.SX, b: ca.SX) -> ca.SX:
    """Motion cross product a × b."""
    return ca.vertcat(ca.cross(a[:3], b[:3]), ca.cross(a[:3], b[3:]) + ca.cross(a[3:], b[:3]))


def _cross_force(a: ca.SX, f: ca.SX) -> ca.SX:
    """a ×* f: a motion acting on a force."""
    return ca.vertcat(ca.cross(a[:3], f[:3]) + ca.cross(a[3:], f[3:]), ca.cross(a[:3], f[3:]))


def _inertia_times(body: Body, m: ca.SX) -> ca.SX:
    """Spatial inertia times a motion: the momentum-like force."""
    mass, mc, rot = body
    return ca.vertcat(ca.mtimes(rot, m[:3]) + ca.cross(mc, m[3:]), mass * m[3:] - ca.cross(mc, m[:3]))


def _rnea_derivatives(model: Model, q: ca.SX, qd: ca.SX, qdd: ca.SX) -> tuple[ca.SX, list[ca.SX]]:
    """τ (n, 1) and [∂τ/∂q, ∂τ/∂q̇, ∂τ/∂q̈] (each (n, n)), world-frame spatial RNEA.

    With S_i the world axis of DOF i, v, a its link's velocity and acceleration (a_0 = −g),
    ψ_i = v_λ × S_i and α_i = a_λ × S_i + v_λ × ψ_i (λ the parent), Ic_i, Bc_i and F_i the
    subtree sums of the inertias, of B_k ψ = I_k(ψ × v_k) + ψ ×* I_k v_k + v_k ×* I_k ψ and of
    the forces f_k = I_k a_k + v_k ×* I_k v_k: for j an ancestor of i or i itself,
    ∂τ_i/∂q_j = u_i·α_j + w_i·ψ_j, ∂τ_i/∂q̇_j = 2u_i·ψ_j + w_i·S_j, M_ij = u_i·S_j with
    u_i = Ic_i S_i, w_i = Bc_iᵀ S_i, and ∂τ_j/∂q_i = S_j·(S_i ×* F_i + Ic_i α_i + Bc_i ψ_i),
    ∂τ_j/∂q̇_i = S_j·(2 Ic_i ψ_i + Bc_i S_i).
    """
    n = model.n_dof
    parents = model.parent_index()
    poses = link_poses(model, q)
    eye6 = [ca.SX(np.eye(6)[:, [c]]) for c in range(6)]
    axis: list[ca.SX] = []  # S_i; psi, alpha, vel, acc likewise (6, 1) per DOF
    psi, alpha, vel, acc = [], [], [], []
    inertia: list[Body | None] = [None] * n
    coriolis: list[ca.SX | None] = [None] * n  # B_k (6, 6), then its subtree sum
    force: list[ca.SX | None] = [None] * n
    for i, (dof, (pseudo, mass, _)) in enumerate(zip(model.dofs, pseudo_inertia(model))):
        frame = ca.SX(joint_frame(model, poses, i))
        z, p = frame[:3, 2], frame[:3, 3]
        s = ca.vertcat(z, ca.cross(p, z)) if dof.kind == "revolute" else ca.vertcat(ca.SX.zeros(3), z)
        p_i = parents[i]
        v_p = vel[p_i] if p_i >= 0 else ca.SX.zeros(6)
        a_p = acc[p_i] if p_i >= 0 else ca.SX(np.append(np.zeros(3), -np.asarray(model.gravity, float)))
        ps = _cross(v_p, s)
        axis.append(s)
        psi.append(ps)
        alpha.append(_cross(a_p, s) + _cross(v_p, ps))
        vel.append(v_p + s * qd[i])
        acc.append(a_p + s * qdd[i] + ps * qd[i])
        if mass > 0:  # world spatial inertia from the pseudo-inertia ∫ r rᵀ dm (link frame)
            pose = ca.SX(poses[i])
            rot, t = pose[:3, :3], pose[:3, 3]
            rmc = ca.mtimes(rot, ca.SX(pseudo[:3, 3]))
            second = ca.mtimes(ca.mtimes(rot, ca.SX(pseudo[:3, :3])), rot.T)
            second += ca.mtimes(rmc, t.T) + ca.mtimes(t, rmc.T) + mass * ca.mtimes(t, t.T)
            body = (mass, rmc + mass * t, ca.trace(second) * ca.SX.eye(3) - second)
            h = _inertia_times(body, vel[i])
            x = ca.horzcat(*[_inertia_times(body, _cross(vel[i], e)) for e in eye6])
            cross_h = ca.horzcat(*[_cross_force(e, h) for e in eye6])
            inertia[i], coriolis[i] = body, cross_h - x - x.T
            force[i] = _inertia_times(body, acc[i]) + _cross_force(vel[i], h)
    for i in reversed(range(n)):  # subtree sums, parent after all its children
        p_i = parents[i]
        if p_i < 0 or inertia[i] is None:
            continue
        if inertia[p_i] is None:
            inertia[p_i], coriolis[p_i], force[p_i] = inertia[i], coriolis[i], force[i]
        else:
            inertia[p_i] = tuple(x + y for x, y in zip(inertia[p_i], inertia[i]))
            coriolis[p_i] = coriolis[p_i] + coriolis[i]
            force[p_i] = force[p_i] + force[i]
    dq, dv, mm = (np.zeros((n, n), dtype=object) for _ in range(3))
    tau = []
    for i in range(n):
        s = axis[i]
        if inertia[i] is None:  # nothing with mass beyond DOF i: its row and column are zero
            tau.append(0.0)
            continue
        u = _inertia_times(inertia[i], s)
        w = ca.mtimes(coriolis[i].T, s)
        phi_q = _cross_force(s, force[i]) + _inertia_times(inertia[i], alpha[i]) + ca.mtimes(coriolis[i], psi[i])
        phi_v = _inertia_times(inertia[i], 2 * psi[i]) + ca.mtimes(coriolis[i], s)
        tau.append(ca.dot(s, force[i]))
        u2, j = 2 * u, i
        while j >= 0:
            dq[i, j] = ca.dot(u, alpha[j]) + ca.dot(w, psi[j])
            dv[i, j] = ca.dot(u2, psi[j]) + ca.dot(w, axis[j])
            mm[i, j] = mm[j, i] = ca.dot(u, axis[j])
            if j != i:
                dq[j, i], dv[j, i] = ca.dot(axis[j], phi_q), ca.dot(axis[j], phi_v)
            j = parents[j]
    blocks = [ca.vertcat(*[ca.horzcat(*row) for row in b]) for b in (dq, dv, mm)]
    return ca.vertcat(*tau), blocks
