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


PROFILE_WIDTH = 0.004  # m: how sharp the smoothed stair profile rises at a riser


def smooth_stair_height(x: ca.SX, plan: StepPlan) -> ca.SX:
    """The stairs below the swing, treads 0 to 2, with each riser a steep logistic step that
    starts 3 widths in front of the riser (so the profile lies above the true one there)."""
    h = plan.stairs.step_height
    height = plan.stairs.tread_height(0)
    for edge in (1, 2):
        u = (x - plan.stairs.nosing_x[edge] + 3 * PROFILE_WIDTH) / PROFILE_WIDTH
        height = height + h / (1 + ca.exp(-u))
    return height


def add_stair_avoidance(b: NodeBuilder, plan: StepPlan, params: dict) -> None:
    """The swinging foot clears the stairs (m): its sole points stay outside the cylinders
    below edges 1 and 2 (seed eq. 12) and above the (smoothed) treads they pass over. At
    the strike (t = T) the cylinders hold too, so the swing cannot end inside one (a heel
    overhanging edge 2 would otherwise meet it only between the last nodes); the forefoot
    then stands on its tread, which the contact rows hold."""
    if b.kind not in ("ss", "rise", "strike"):
        return
    if b.kind != "strike":
        for point in SOLE:
            p = b.point(f"{point}_{TRAIL}")
            b.add("stair_avoidance", f"{point}_{TRAIL}|treads", p[2] - smooth_stair_height(p[0], plan), 0.0,
                  np.inf, margin=params["margin"], unit="m")
    for k, cyl in enumerate(plan.cylinders()):
        for point in SOLE:
            p = b.point(f"{point}_{TRAIL}")
            gap = ca.sqrt((p[0] - cyl.x) ** 2 + (p[2] - cyl.z) ** 2) - cyl.radius
            b.add("stair_avoidance", f"{point}_{TRAIL}|edge{k + 1}", gap, 0.0, np.inf, margin=params["margin"],
                  unit="m")
