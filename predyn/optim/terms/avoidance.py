"""Self-avoidance spheres (seed eq. 11) and stair avoidance by two cylinders (eq. 12)."""

from __future__ import annotations

import casadi as ca
import numpy as np

from predyn.optim.node import NodeBuilder
from predyn.optim.plan import SOLE, TRAIL, StepPlan
from predyn.optim.terms.contact import implied_by_symmetry

# pairs of spheres that must not overlap: hands and forearms against the body, legs against each other
SPHERE_PAIRS = (
    ("hand_r", "thigh_r"), ("hand_l", "thigh_l"), ("hand_r", "pelvis"), ("hand_l", "pelvis"),
    ("forearm_r", "abdomen"), ("forearm_l", "abdomen"), ("hand_r", "abdomen"), ("hand_l", "abdomen"),
    ("knee_r", "knee_l"), ("shank_r", "shank_l"), ("foot_r", "foot_l"), ("foot_r", "shank_l"),
    ("foot_l", "shank_r"), ("thigh_r", "thigh_l"),
)


def sphere_pairs(plan: StepPlan) -> list[tuple[str, str]]:
    names = {s.name for s in plan.model.spheres}
    return [p for p in SPHERE_PAIRS if p[0] in names and p[1] in names]


def add_self_avoidance(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """‖c_i − c_j‖ − (r_i + r_j) ≥ 0 for each pair (m)."""
    radius = {s.name: s.radius for s in plan.model.spheres}
    for i, j in sphere_pairs(plan):
        gap = ca.norm_2(b.point(i) - b.point(j)) - (radius[i] + radius[j])
        b.add("self_avoidance", f"{i}|{j}", gap, 0.0, np.inf, margin=params["margin"], unit="m",
              nlp=not (b.symmetric and implied_by_symmetry(b.kind)))


def add_stair_avoidance(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """The swinging foot's sole points stay outside the cylinders below edges 1 and 2 (m)."""
    if b.kind != "ss":
        return
    for k, cyl in enumerate(plan.cylinders()):
        for point in SOLE:
            p = b.point(f"{point}_{TRAIL}")
            gap = ca.sqrt((p[0] - cyl.x) ** 2 + (p[2] - cyl.z) ** 2) - cyl.radius
            b.add("stair_avoidance", f"{point}_{TRAIL}|edge{k + 1}", gap, 0.0, np.inf, margin=params["margin"],
                  unit="m")
