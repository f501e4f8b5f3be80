"""The plan of one step: phases, which foot stands where, targets and support regions.

Phases of the step [0, T] (left foot strike → right foot strike):

* ``ds``  0 ≤ t ≤ t_ds: double support. The left (leading) foot has just struck tread 1
  with its forefoot; the right (trailing) foot pushes off tread 0 with its forefoot. The
  right foot's share of the ground reaction falls smoothly from 1 to 0.
* ``ss``  t_ds < t < T: single support on the flat left foot; the right foot swings
  from tread 0 over edges 1 and 2 to tread 2.
* ``rise`` t_rise ≤ t < T, only with ``motion.heel_rise``: single support with the left
  heel unloaded and free to rise (the foot on its forefoot, its toe joint free again).
* ``strike`` t = T: the right forefoot strikes tread 2; the left foot is still flat (or,
  with ``motion.heel_rise``, on its forefoot).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from predyn.dynamics.kinematics import link_poses, point_position
from predyn.model.schema import Model
from predyn.optim.bspline import breakpoints, knot_after_pin
from predyn.optim.carried import CarriedLoads
from predyn.optim.root import StanceRoot
from predyn.task.config import StairTask
from predyn.task.stairs import Cylinder, StairGeometry, foot_targets, geometry, standing_q

LEAD, TRAIL = "l", "r"
LEAD_TREAD, TRAIL_TREAD, STRIKE_TREAD = 1, 0, 2
STRIKE_KNEE = f"knee_flexion_{LEAD}"  # the knee whose foot strikes at t = 0 (its mirror strikes at T)
ROOT_FOOT = LEAD  # the foot whose toe segment is the stance root (StepPlan.root): its contact holds by construction
# minimal point coordinates that hold a foot: the ball line fixed (5), the toes flat (1), the heel down (1)
FOREFOOT_CONTACT = (("ball_medial", "xyz"), ("ball_lateral", "xz"), ("toe", "z"))
HEEL_CONTACT = (("heel", "z"),)
# coordinates whose velocities give the toe segment's whole twist: a striking forefoot at rest
FOREFOOT_REST = (("toe_medial", "xyz"), ("toe_lateral", "xz"), ("toe", "z"))
SOLE = ("heel", "heel_lateral", "heel_medial", "ball", "ball_lateral", "ball_medial", "toe", "toe_lateral",
        "toe_medial")
FOREFOOT_REGION = ("ball_lateral", "ball_medial", "toe_medial", "toe", "toe_lateral")
AXES = {"x": 0, "y": 1, "z": 2}


def smoothstep(u: float) -> float:
    """0 → 1 with zero slope at both ends."""
    u = min(max(u, 0.0), 1.0)
    return u * u * (3.0 - 2.0 * u)


def convex_hull(points: list[np.ndarray]) -> list[np.ndarray]:
    """Counter-clockwise convex hull of 2-D points (monotone chain)."""
    pts = sorted({(round(float(p[0]), 12), round(float(p[1]), 12)) for p in points})

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 1e-15:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 1e-15:
            upper.pop()
        upper.append(p)
    return [np.array(p) for p in lower[:-1] + upper[:-1]]


@dataclass(frozen=True)
class Edge:
    """A support-region edge: a point on it and the inward unit normal (x, y)."""

    name: str
    point: np.ndarray
    normal: np.ndarray


@dataclass
class StepPlan:
    model: Model
    task: StairTask

    @property
    def step_time(self) -> float:
        return self.task.motion.step_time

    @property
    def t_ds(self) -> float:
        return self.task.motion.double_support * self.step_time

    @cached_property
    def heel_rise_index(self) -> int | None:
        """Index of the B-spline breakpoint from which the leading heel may rise: the interior one
        after the lift-off nearest ``motion.heel_rise`` × T (None: the heel stays down until T;
        the task file's reader refuses a share with no such breakpoint)."""
        share = self.task.motion.heel_rise
        if share is None:
            return None
        return knot_after_pin(self.task.discretization.control_points, self.step_time, self.t_ds, share * self.step_time)

    @cached_property
    def heel_rise_time(self) -> float | None:
        """s: the instant from which the leading heel may rise (:attr:`heel_rise_index`), or None."""
        if self.heel_rise_index is None:
            return None
        return float(breakpoints(self.task.discretization.control_points, self.step_time, self.t_ds)[self.heel_rise_index])

    def lead_heel_down(self, kind: str) -> bool:
        """Whether the leading foot stands flat, its heel held down, at a node kind."""
        return kind == "ss" or (kind == "strike" and self.heel_rise_time is None)

    @cached_property
    def stairs(self) -> StairGeometry:
        return geometry(self.task)

    @cached_property
    def weight(self) -> float:
        """N: the body's weight, without carried loads (the unit of published ground forces)."""
        return self.model.total_mass * float(np.linalg.norm(self.model.gravity))

    @cached_property
    def carried(self) -> CarriedLoads:
        """The task's loads on this body (refused here when a name or a box's place is wrong)."""
        return CarriedLoads(self.model, self.task.loads, self.task.source)

    @cached_property
    def dynamics_model(self) -> Model:
        """The body with its carried masses: what the dynamics of every node see."""
        return self.carried.dynamics_model()

    @cached_property
    def supported_weight(self) -> float:
        """N: the weight the ground carries at rest, body and carried loads (the normal force's bounds' unit)."""
        return self.dynamics_model.total_mass * float(np.linalg.norm(self.model.gravity))

    def target(self, foot: str, tread: int) -> dict[str, np.ndarray]:
        return self._targets[(foot, tread)]

    @cached_property
    def _targets(self) -> dict[tuple[str, int], dict[str, np.ndarray]]:
        return {(f, t): foot_targets(self.model, self.task, f, t) for f in "lr" for t in range(4)}

    def kind(self, t: float) -> str:
        if t <= self.t_ds + 1e-12:
            return "ds"
        if t >= self.step_time - 1e-12:
            return "strike"
        rise = self.heel_rise_time  # from its knot on: the centre of pressure, continuous in t, is on the forefoot there
        return "rise" if rise is not None and t >= rise - 1e-12 else "ss"

    def trailing_share(self, t: float) -> float:
        """Share of the ground reaction on the trailing foot: 1 at strike, 0 at its lift-off."""
        return 1.0 - smoothstep(t / self.t_ds) if t <= self.t_ds else 0.0

    @cached_property
    def root(self) -> StanceRoot:
        """The leading foot's toe segment, flat on its target for the whole step, as the root."""
        toe = next(fp for fp in self.model.foot_points if fp.name == f"toe_{ROOT_FOOT}")
        q = standing_q(self.model)
        pose = np.array(link_poses(self.model, q)[self.model.index(toe.link)], dtype=float)
        pose[:3, 3] += self.target(ROOT_FOOT, LEAD_TREAD)[toe.name] - point_position(pose, toe.offset).ravel()
        return StanceRoot(self.model, toe.link, pose)

    def foot_link(self, foot: str) -> str:
        """The link the ground pushes: the rear foot, which carries the heel."""
        return next(fp.link for fp in self.model.foot_points if fp.name == f"heel_{foot}")

    def support_edges(self, foot: str, tread: int, region: str) -> list[Edge]:
        """Inward edges of the part of a flat foot that touches its tread ('forefoot' | 'full')."""
        names = FOREFOOT_REGION if region == "forefoot" else SOLE
        edge_x = self.stairs.nosing_x[tread]
        pts = [np.array([max(p[0], edge_x), p[1]]) for n, p in self.target(foot, tread).items()
               if n[:-2] in names]
        hull = convex_hull(pts)
        edges = []
        for k, a in enumerate(hull):
            b = hull[(k + 1) % len(hull)]
            d = (b - a) / np.linalg.norm(b - a)
            edges.append(Edge(f"{foot}_{region}_edge{k}", a, np.array([-d[1], d[0]])))
        return edges

    def cop_reference(self, foot: str, tread: int) -> np.ndarray:
        """A fixed point of a foot's forefoot region (m): the double-support split reference."""
        t = self.target(foot, tread)
        return 0.5 * (t[f"ball_{foot}"] + t[f"toe_{foot}"])

    def cylinders(self) -> list[Cylinder]:
        """The two cylinders of the swing from tread 0 to tread 2: below edges 1 and 2."""
        clearance = self.task.all_terms["stair_avoidance"]["clearance"]
        return [self.stairs.edge_cylinder(e, clearance) for e in (1, 2)]
