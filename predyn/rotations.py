"""Roll–pitch–yaw angles (URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)), radians."""

from __future__ import annotations

import numpy as np

from predyn.dynamics.backend import snap


def rotation_rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """The 3×3 rotation Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array([
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ])


def rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """Roll, pitch, yaw of a 3×3 rotation matrix (inverse of :func:`rotation_rpy`)."""
    r = rotation
    pitch = float(np.arctan2(-r[2, 0], np.hypot(r[0, 0], r[1, 0])))
    if np.hypot(r[0, 0], r[1, 0]) > 1e-9:
        return float(np.arctan2(r[2, 1], r[2, 2])), pitch, float(np.arctan2(r[1, 0], r[0, 0]))
    # gimbal lock: only roll − yaw (pitch = +90°) or roll + yaw (pitch = −90°) is defined
    return float(np.arctan2(-r[1, 2], r[1, 1])), pitch, 0.0


def clean_transform(t: np.ndarray) -> np.ndarray:
    """Entries within rounding of 0 or ±1 set exactly, so symbolic products stay sparse."""
    return np.vectorize(snap)(np.asarray(t, dtype=float))
