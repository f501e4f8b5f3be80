"""Joint-angle limits of the 6 global DOFs: the stance root computes them from the joint
DOFs (they have no control points to bound), so their ranges are rows at every node."""

from __future__ import annotations

from predyn.optim.node import NodeBuilder
from predyn.optim.root import N_GLOBAL
from predyn.optim.plan import StepPlan


def add_global_limits(b: NodeBuilder, plan: StepPlan) -> None:
    """lower ≤ q_i ≤ upper (rad or m) for the pelvis position and orientation."""
    for i, dof in enumerate(plan.model.dofs[:N_GLOBAL]):
        b.add("joint_limits", dof.name, b.q[i], dof.lower, dof.upper, unit="rad or m")
