"""The built-in first guess: a rough stair posture, then a kinematic solve.

First a penalty problem pulls the rough posture onto the constraints (squared violations,
with the posture and smoothness terms kept small): started from a rough posture, the
constrained problem otherwise wanders into contorted local optima. Then the kinematic
problem keeps every kinematic term of the task (feet on their treads,
placement, strike, symmetry, clearance, self-avoidance) and minimizes accelerations
with the upper body near upright: cheap (no dynamics) and a plausible start for the
dynamic problem (DESIGN §7: a good first guess beats zeros by orders of magnitude).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from predyn.optim.plan import LEAD, LEAD_TREAD, TRAIL, TRAIL_TREAD
from predyn.optim.transcription import Transcription

# rough joint angles (rad) of the leading and trailing legs at the start of the step
_LEAD_LEG = {"hip_flexion": 0.6, "knee_flexion": 0.9, "ankle_dorsiflexion": 0.1}
_TRAIL_LEG = {"hip_flexion": -0.1, "knee_flexion": 0.2, "ankle_dorsiflexion": -0.2}
# extra flexion of the swinging leg at mid-swing (rad), so that its foot passes above the stairs
_SWING_LIFT = {"hip_flexion": 0.7, "knee_flexion": 1.2, "ankle_dorsiflexion": 0.1}


def rough_posture(tr: Transcription) -> np.ndarray:
    """Control points (n_ctrl, n_dof): hip point moving one step up and forward, legs bent."""
    model, plan = tr.model, tr.plan
    p = np.zeros((tr.n_ctrl, model.n_dof))
    lead = plan.target(LEAD, LEAD_TREAD)[f"ball_{LEAD}"]
    trail = plan.target(TRAIL, TRAIL_TREAD)[f"ball_{TRAIL}"]
    x0 = 0.5 * (lead[0] + trail[0]) - 0.05
    z0 = float(model.info.get("standing_hip_height", 0.9)) + 0.5 * (lead[2] + trail[2]) - 0.05
    s = np.linspace(0.0, 1.0, tr.n_ctrl)
    p[:, model.index("pelvis_tx")] = x0 + s * tr.task.stairs.step_length
    p[:, model.index("pelvis_tz")] = z0 + s * tr.task.stairs.step_height
    for name, value in _LEAD_LEG.items():
        p[:, model.index(f"{name}_{LEAD}")] = value * (1 - s) + _TRAIL_LEG[name] * s
        p[:, model.index(f"{name}_{TRAIL}")] = _TRAIL_LEG[name] * (1 - s) + value * s + _SWING_LIFT[name] * np.sin(
            np.pi * s) ** 2
    return p


def penalty_problem(nlp: dict, lbg: np.ndarray, ubg: np.ndarray, weight: float = 1e4) -> dict:
    """The NLP with its constraints moved into the objective as weight × Σ violation²."""
    g = nlp["g"]
    lo = ca.DM(np.where(np.isfinite(lbg), lbg, -1e20))
    hi = ca.DM(np.where(np.isfinite(ubg), ubg, 1e20))
    violation = ca.fmax(lo - g, 0) + ca.fmax(g - hi, 0)
    return {"x": nlp["x"], "f": weight * ca.sumsqr(violation) + 1e-2 * nlp["f"]}
