"""Joint ranges of motion, joint-torque limits and mirror rules of the default human.

Ranges (degrees, anatomical sign of each DOF's name) follow the normal adult ranges
of the American Academy of Orthopaedic Surgeons, "Joint Motion: Method of Measuring
and Recording" (1965); the thoracolumbar and cervical totals are shared evenly among
the spine and neck DOFs. Torque limits are rounded peak isometric joint torques of
healthy adult men of about 78 kg, of the order compiled in Chaffin, Andersson &
Martin, "Occupational Biomechanics" (4th ed., 2006) and Anderson, Madigan & Nussbaum
(2007) J Biomech 40:3105-3113; they are scaled in proportion to body mass. Users
with subject-specific data edit the model file.
"""

from __future__ import annotations

import numpy as np

from predyn.model.schema import MirrorRule

SOURCES = (
    "Joint ranges: American Academy of Orthopaedic Surgeons (1965) Joint Motion: Method "
    "of Measuring and Recording; spine and neck totals shared evenly among their DOFs.",
    "Joint torque limits: rounded peak isometric torques of adult men (~78 kg), of the "
    "order compiled in Chaffin, Andersson & Martin (2006) Occupational Biomechanics, 4th "
    "ed., and Anderson, Madigan & Nussbaum (2007) J Biomech 40:3105-3113; scaled with body mass.",
)
REFERENCE_MASS = 78.5  # kg, the mass the torque limits below are given for

# name (without side): (range lower, upper in degrees or metres; torque lower, upper in N·m or N)
_TABLE: dict[str, tuple[float, float, float, float]] = {
    "pelvis_tx": (-50.0, 50.0, 0.0, 0.0),
    "pelvis_ty": (-50.0, 50.0, 0.0, 0.0),
    "pelvis_tz": (-50.0, 50.0, 0.0, 0.0),
    "pelvis_rz": (-90.0, 90.0, 0.0, 0.0),
    "pelvis_rx": (-60.0, 60.0, 0.0, 0.0),
    "pelvis_ry": (-60.0, 60.0, 0.0, 0.0),
    "hip_flexion": (-30.0, 120.0, -230.0, 150.0),
    "hip_adduction": (-45.0, 30.0, -150.0, 150.0),
    "hip_rotation": (-45.0, 45.0, -60.0, 60.0),
    "knee_flexion": (-5.0, 135.0, -250.0, 130.0),
    "ankle_dorsiflexion": (-50.0, 20.0, -200.0, 50.0),
    "ankle_inversion": (-15.0, 35.0, -60.0, 60.0),
    "toe_dorsiflexion": (-45.0, 70.0, -40.0, 20.0),
    "spine_flexion": (-6.25, 20.0, -150.0, 150.0),
    "spine_bending": (-8.75, 8.75, -150.0, 150.0),
    "spine_rotation": (-11.25, 11.25, -80.0, 80.0),
    "neck_flexion": (-22.5, 22.5, -50.0, 30.0),
    "neck_bending": (-45.0, 45.0, -40.0, 40.0),
    "neck_rotation": (-30.0, 30.0, -20.0, 20.0),
    "head_flexion": (-22.5, 22.5, -30.0, 30.0),
    "head_rotation": (-30.0, 30.0, -20.0, 20.0),
    "clavicle_elevation": (-10.0, 45.0, -60.0, 60.0),
    "clavicle_protraction": (-15.0, 30.0, -60.0, 60.0),
    "shoulder_flexion": (-60.0, 180.0, -90.0, 80.0),
    "shoulder_abduction": (-30.0, 180.0, -80.0, 80.0),
    "shoulder_rotation": (-90.0, 70.0, -50.0, 50.0),
    "elbow_flexion": (-5.0, 150.0, -60.0, 80.0),
    "elbow_pronation": (-80.0, 80.0, -10.0, 10.0),
    "wrist_flexion": (-70.0, 80.0, -15.0, 15.0),
    "wrist_deviation": (-20.0, 30.0, -15.0, 15.0),
}


def _key(name: str) -> str:
    base = name[:-2] if name.endswith(("_r", "_l")) else name
    if base.startswith("spine"):
        return "spine_" + base.split("_", 1)[1]
    return base


def for_dof(name: str, body_mass: float) -> tuple[float, float, float, float]:
    """(lower, upper, torque_lower, torque_upper) in SI units for a DOF of the default human."""
    lo, hi, t_lo, t_hi = _TABLE[_key(name)]
    scale = body_mass / REFERENCE_MASS
    if name.startswith("pelvis_t"):
        return lo, hi, 0.0, 0.0
    return float(np.radians(lo)), float(np.radians(hi)), t_lo * scale, t_hi * scale


def mirror_rule(name: str) -> MirrorRule:
    """How a DOF maps onto the mirrored step (DESIGN §4).

    Limb DOFs swap sides; for midline DOFs rotations about X and Z and translation
    along Y change sign, the rest keep theirs.
    """
    if name.endswith(("_r", "_l")):
        return "swap"
    if name in ("pelvis_ty", "pelvis_rz", "pelvis_rx") or name.endswith(("_bending", "_rotation")):
        return "negate"
    return "keep"
