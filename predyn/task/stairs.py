"""The staircase and where the feet go on it.

Geometry (DESIGN §5): edge i (the front of tread i) lies at x = nosing_x[i] = i·L;
the floor z = 0 lies before edge 0; tread i is at height (i+1)·h behind edge i.
One predicted step starts at the left foot's strike on tread 1 with the right foot on
tread 0, and ends at the right foot's strike on tread 2; the mirrored step completes
the stride (left foot to tread 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from predyn.dynamics.kinematics import link_poses, point_position
from predyn.model.schema import Model
from predyn.task.config import StairTask

RISER_GAP = 0.02  # m of riser left below an avoidance cylinder, so the departing toe is free


@dataclass(frozen=True)
class Cylinder:
    """An avoidance cylinder along Y: centre (x, z) in m, radius in m."""

    x: float
    z: float
    radius: float


@dataclass(frozen=True)
class StairGeometry:
    step_length: float
    step_height: float
    steps: int

    @property
    def nosing_x(self) -> list[float]:
        return [i * self.step_length for i in range(self.steps)]

    def tread_height(self, tread: int) -> float:
        return (tread + 1) * self.step_height

    def surface_height(self, x: np.ndarray) -> np.ndarray:
        """Exact height of the stair surface below each x (floor 0 before edge 0)."""
        i = np.floor(np.asarray(x, dtype=float) / self.step_length)
        return np.clip(i + 1, 0, self.steps) * self.step_height

    def edge_cylinder(self, edge: int, clearance: float) -> Cylinder:
        """A cylinder below edge ``edge`` reaching ``clearance`` above its corner and down the
        riser to RISER_GAP above the tread below (seed eq. 12, Fig. 6)."""
        below = self.step_height - RISER_GAP - clearance
        center = 0.5 * below
        return Cylinder(self.nosing_x[edge], self.tread_height(edge) - center, center + clearance)


def geometry(task: StairTask) -> StairGeometry:
    return StairGeometry(task.stairs.step_length, task.stairs.step_height, task.stairs.steps)


def standing_q(model: Model) -> np.ndarray:
    """Upright standing, feet flat on z = 0."""
    q = np.zeros(model.n_dof)
    q[model.index("pelvis_tz")] = float(model.info.get("standing_hip_height", 0.9))
    return q


def foot_targets(model: Model, task: StairTask, foot: str, tread: int) -> dict[str, np.ndarray]:
    """World position (3,) of every sole point of ``foot`` ('l'/'r') placed flat on a tread.

    The toe tip stops ``toe_setback`` before the next riser; the feet are ``step_width``
    apart (default: as in standing).
    """
    poses = link_poses(model, standing_q(model))
    points = {fp.name: point_position(poses[model.index(fp.link)], fp.offset).ravel()
              for fp in model.foot_points if fp.foot == foot}
    toe = points[f"toe_{foot}"]
    geo = geometry(task)
    width = task.motion.step_width
    y = toe[1] if width is None else (0.5 * width if foot == "l" else -0.5 * width)
    shift = np.array([geo.nosing_x[tread] + geo.step_length - task.motion.toe_setback - toe[0],
                      y - toe[1], geo.tread_height(tread)])
    return {name: p + shift for name, p in points.items()}
