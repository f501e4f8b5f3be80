"""Denavit–Hartenberg parameters from joint axes given in the standing posture.

A branch is described the way an anatomist would: each DOF's axis as a unit vector
and a point in the world frame with the body standing (q = 0). This module finds the
standard (distal) DH frames of that chain: frame k has its z axis on joint k+1's
axis and its x axis on the common normal of axes k and k+1. The last frame of a
branch keeps the origin and z of the frame before it (d = a = α = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_TOL = 1e-10


@dataclass(frozen=True)
class AxisLine:
    """A joint axis in the standing posture: unit direction and a point on it (m)."""

    direction: np.ndarray
    point: np.ndarray


@dataclass(frozen=True)
class DhRow:
    """theta (rad), d (m), a (m), alpha (rad) of one DOF at q = 0."""

    theta: float
    d: float
    a: float
    alpha: float


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v)


def _any_normal(z: np.ndarray) -> np.ndarray:
    """A unit vector orthogonal to z, preferring world axes for readable frames."""
    for candidate in (np.array([1.0, 0, 0]), np.array([0, 0, 1.0]), np.array([0, 1.0, 0])):
        x = candidate - candidate.dot(z) * z
        if np.linalg.norm(x) > 1e-6:
            return _unit(x)
    raise ValueError("no normal found")


def frame(origin: np.ndarray, x: np.ndarray, z: np.ndarray) -> np.ndarray:
    """A 4×4 pose from an origin and orthonormal x, z axes."""
    m = np.eye(4)
    m[:3, 0] = x
    m[:3, 1] = np.cross(z, x)
    m[:3, 2] = z
    m[:3, 3] = origin
    return m


def _next_frame(prev: np.ndarray, nxt: AxisLine) -> np.ndarray:
    """DH frame on axis ``nxt`` that follows the frame ``prev`` (z_prev = previous axis)."""
    z0, o0, x0 = prev[:3, 2], prev[:3, 3], prev[:3, 0]
    z1 = _unit(nxt.direction)
    p1 = np.asarray(nxt.point, dtype=float)
    cross = np.cross(z0, z1)
    if np.linalg.norm(cross) < 1e-9:  # parallel axes
        foot = p1 + (o0 - p1).dot(z1) * z1  # foot of the perpendicular from o0 on axis 1
        normal = foot - o0
        x1 = _unit(normal) if np.linalg.norm(normal) > _TOL else x0
        return frame(foot, x1, z1)
    n = _unit(cross)
    # closest points: o0 + s z0 and p1 + t z1 with the joining segment along n
    a = np.column_stack([z0, -z1, -n])
    s, t, _ = np.linalg.solve(a, p1 - o0)
    on0 = o0 + s * z0
    on1 = p1 + t * z1
    gap = on1 - on0
    x1 = _unit(gap) if np.linalg.norm(gap) > 1e-9 else n
    return frame(on1, x1, z1)


def _angle_about(axis: np.ndarray, frm: np.ndarray, to: np.ndarray) -> float:
    return float(np.arctan2(np.cross(frm, to).dot(axis), frm.dot(to)))


def dh_row(prev: np.ndarray, cur: np.ndarray) -> DhRow:
    """DH parameters that carry frame ``prev`` onto frame ``cur`` (both 4×4, world)."""
    z0, x0, o0 = prev[:3, 2], prev[:3, 0], prev[:3, 3]
    z1, x1, o1 = cur[:3, 2], cur[:3, 0], cur[:3, 3]
    delta = o1 - o0
    return DhRow(
        theta=_angle_about(z0, x0, x1),
        d=float(delta.dot(z0)),
        a=float(delta.dot(x1)),
        alpha=_angle_about(x1, z0, z1),
    )


def fit_branch(base_pose: np.ndarray, axes: list[AxisLine]) -> tuple[np.ndarray, list[DhRow], list[np.ndarray]]:
    """DH parameters of a chain of joint axes hanging from ``base_pose`` (4×4 world).

    Returns the fixed origin transform from the base frame to the first joint's frame,
    one DhRow per axis, and the world pose of every link frame at q = 0.
    """
    z = _unit(axes[0].direction)
    first = frame(np.asarray(axes[0].point, dtype=float), _any_normal(z), z)
    origin = np.linalg.inv(base_pose) @ first
    frames = [first]
    for nxt in axes[1:]:
        frames.append(_next_frame(frames[-1], nxt))
    # last link frame: same origin and axes as the frame before it
    frames.append(frames[-1].copy())
    rows = [dh_row(frames[k], frames[k + 1]) for k in range(len(axes))]
    return origin, rows, frames[1:]
