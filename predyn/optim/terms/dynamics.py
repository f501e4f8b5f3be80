"""Dynamic effort, torque limits (seed eq. 10) and the ZMP / ground-reaction terms."""

from __future__ import annotations

import casadi as ca
import numpy as np

from predyn.model.strength import surfaced_dofs
from predyn.optim.node import FootLoad, NodeBuilder
from predyn.optim.plan import LEAD, LEAD_TREAD, TRAIL, TRAIL_TREAD, StepPlan


STRENGTH_BLEND = 1.0  # N·m: how near τ = 0 the effort's strength turns from one direction's to the other's


def loaded_feet(plan: StepPlan, kind: str) -> list[tuple[str, int, str]]:
    """(foot, tread, support region) of each foot the ground pushes at a node kind: the forefoot
    of a foot whose heel is free, the whole sole of a flat one."""
    if kind in ("start", "ds"):
        return [(LEAD, LEAD_TREAD, "forefoot"), (TRAIL, TRAIL_TREAD, "forefoot")]
    return [(LEAD, LEAD_TREAD, "full" if plan.lead_heel_down(kind) else "forefoot")]


def foot_shares(plan: StepPlan, kind: str, share) -> list[tuple[str, int, object, object]]:
    """(foot, tread, share of the ground reaction, CoP offset d_k (3, 1)) of each loaded foot.

    In double support the trailing foot takes ``share`` (float or SX), the leading one
    the rest; both forces are parallel, and foot k's centre of pressure is its reference
    point c_k shifted as much as the shared one: d_k = c_k − Σ_j s_j c_j (DESIGN §2).
    """
    feet = loaded_feet(plan, kind)
    if len(feet) == 1:
        return [(feet[0][0], feet[0][1], 1.0, ca.DM.zeros(3, 1))]
    c_lead = ca.DM(plan.cop_reference(LEAD, LEAD_TREAD))
    c_trail = ca.DM(plan.cop_reference(TRAIL, TRAIL_TREAD))
    return [(LEAD, LEAD_TREAD, 1 - share, share * (c_lead - c_trail)),
            (TRAIL, TRAIL_TREAD, share, (1 - share) * (c_trail - c_lead))]


def attach_ground_loads(b: NodeBuilder, plan: StepPlan) -> None:
    """Put the ground wrench on the loaded feet, shared as :func:`foot_shares` says."""
    b.loads = [FootLoad(foot, plan.foot_link(foot), ca.SX(s), ca.SX(d), plan.stairs.tread_height(tread))
               for foot, tread, s, d in foot_shares(plan, b.kind, b.share)]


def torque_scale(plan: StepPlan) -> float:
    """N·m: one N·m per kg of body mass, the size of a joint moment in gait."""
    return plan.model.total_mass


def _torque_limits(plan: StepPlan) -> np.ndarray:
    """N·m (N) of each actuated DOF: the larger magnitude of its two torque limits (at least 1)."""
    return np.array([max(abs(d.torque_lower), abs(d.torque_upper), 1.0) for d in plan.model.dofs if d.actuated])


def effort_weights(plan: StepPlan, effort: str) -> np.ndarray:
    """(n_actuated,) weight of each actuated DOF's τ_i / τ_ref in the effort residuals: 1 for
    ``"torque"``; c / τ_limit,i for ``"torque_over_limit"`` and ``"torque_over_strength"`` (whose
    surfaced DOFs :func:`add_effort` rescales), c the RMS of the limits (so a joint whose limit is
    that RMS weighs as it does under ``"torque"``)."""
    if effort == "torque":
        return np.ones(sum(d.actuated for d in plan.model.dofs))
    limits = _torque_limits(plan)
    return np.sqrt(np.mean(limits**2)) / limits


def effort_scale(plan: StepPlan, effort: str) -> float:
    """Multiply (1/T) ∫ Σ r_i² dt of the effort residuals by this to get the effort in its unit:
    N²·m²·s for ``"torque"`` (∫ Σ τ_i² dt), s for ``"torque_over_limit"`` (∫ Σ (τ_i / τ_limit,i)² dt)
    and ``"torque_over_strength"`` (∫ Σ (τ_i / S_i(q, q̇))² dt)."""
    ref = torque_scale(plan)
    scale = ref * ref * plan.step_time
    if effort == "torque":
        return scale
    return scale / float(np.mean(_torque_limits(plan) ** 2))


def directional_strength(tau: ca.SX, positive: ca.SX, negative: ca.SX) -> ca.SX:
    """The strength that bounds τ: ``positive`` (N·m) where τ > 0, ``negative`` (its magnitude)
    where τ < 0, blended smoothly within ≈ STRENGTH_BLEND of τ = 0 (where τ / S is ≈ 0 either way)."""
    return negative + (positive - negative) * 0.5 * (1 + ca.tanh(tau / STRENGTH_BLEND))


def add_effort(b: NodeBuilder, plan: StepPlan, effort: str) -> None:
    """Objective integrand: Σ over actuated joints of (w_i τ_i / τ_ref)², w of :func:`effort_weights`;
    with ``"torque_over_strength"``, a DOF with strength surfaces divides its τ_i by its strength at
    the node's angle and speed in τ_i's direction instead of by its constant limit. The residuals
    are written in the node's torque symbols (:attr:`~predyn.optim.node.NodeBuilder.torque_symbols`)."""
    tau = b.torque_symbols
    ref = torque_scale(plan)
    actuated = [i for i, d in enumerate(plan.model.dofs) if d.actuated]
    residuals = [w * tau[i] / ref for i, w in zip(actuated, effort_weights(plan, effort))]
    if effort == "torque_over_strength":
        surfaced = surfaced_dofs(b.model)
        lower, upper = b.strength
        for k, (i, limit) in enumerate(zip(actuated, _torque_limits(plan))):
            if b.model.dofs[i].name in surfaced:
                residuals[k] = residuals[k] * limit / directional_strength(tau[i], upper[i], -lower[i])
    b.residuals = ca.vertcat(*residuals)


def add_torque_limits(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """Each actuated DOF's active torque within its limits (seed eq. 10). With ``strength =
    "surface"`` a DOF with a strength surface in the model (:mod:`predyn.model.strength`) gets two
    rows, τ − S⁺(q, q̇) ≤ 0 and τ + S⁻(q, q̇) ≥ 0, its strength at the node's angle and speed;
    every other DOF (and every DOF with ``"constant"``) one row between its constant limits. On the
    nodes each keeps ``margin`` of its DOF's larger constant limit free."""
    tau = b.torques
    model = b.model
    surfaced = surfaced_dofs(model) if params["strength"] == "surface" else set()
    lower, upper = b.strength if surfaced else (None, None)
    for i, d in enumerate(model.dofs):
        if not d.actuated:
            continue
        scale = max(abs(d.torque_lower), abs(d.torque_upper), 1.0)
        margin = params["margin"] * scale
        if d.name in surfaced:
            b.add("torque_limits", f"{d.name}.upper", tau[i] - upper[i], -np.inf, 0.0, scale=scale, margin=margin,
                  unit="N·m")
            b.add("torque_limits", f"{d.name}.lower", tau[i] - lower[i], 0.0, np.inf, scale=scale, margin=margin,
                  unit="N·m")
        else:
            b.add("torque_limits", d.name, tau[i], d.torque_lower, d.torque_upper, scale=scale, margin=margin,
                  unit="N·m")


def add_zmp(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """Normal force pushes (≥ a share of the weight, ≤ ``max_normal_force`` of it: the weight of the
    body and its carried loads, :attr:`~predyn.optim.plan.StepPlan.supported_weight`); each foot's CoP
    inside its support region."""
    force, _ = b.ground_wrench
    w = plan.supported_weight
    b.add("zmp", "normal_force", force[2] / w, params["min_normal_force"], params["max_normal_force"],
          margin=params["normal_force_margin"], unit="× body weight")
    feet = loaded_feet(plan, b.kind)
    for load, (foot, tread, region) in zip(b.loads, feet):
        fz = force[2]
        cx, cy = b.cop_offset(load)
        for edge in plan.support_edges(foot, tread, region):
            n = edge.normal
            lever = n[0] * ((b.hip[0] - edge.point[0]) * fz + cx) + n[1] * ((b.hip[1] - edge.point[1]) * fz + cy)
            distance = lever / fz
            # the margin multiplies F_z, so it lives in the expression, not the bounds; a node
            # keeps margin_share of it, the rest added back as a second term, which is exactly 0
            # on the grid: there the row, its Jacobian and Hessian are bitwise those without it
            inside = (lever - params["margin"] * fz) / w
            eased = (1 - b.margin_share) * params["margin"] * fz / w
            b.add("zmp", edge.name, inside + eased, 0.0, np.inf, check=distance, unit="m")
