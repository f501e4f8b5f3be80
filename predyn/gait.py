"""The numbers a biomechanist reads first, of a predicted stride, beside published ones.

The left leg's cycle runs from its strike (t = 0) to its next one (t = 2T); it stands
from its strike to its lift-off at T + t_ds (the end of the mirrored step's double
support). Moments are joint moments per kg of body mass, extensor (hip, knee) and
plantarflexor (ankle) positive: the negative of the flexion / dorsiflexion torque.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from predyn.references import read_peaks
from predyn.tables import CONTACT_COLUMNS

LEG = "l"


def _published() -> dict:
    """Published stair-ascent values at the seed's kind of stair, each with its source: the knee's
    from the shipped table (:data:`~predyn.references.PEAKS_FILE`), the ground's and the strike's here."""
    peaks = read_peaks()

    def entries(quantity: str, measure: str) -> list[dict]:
        return [{"value": p.mean, **({"sd": p.sd} if math.isfinite(p.sd) else {}), "source": p.source}
                for p in peaks if (p.quantity, p.measure) == (quantity, measure)]

    return {
        "knee_flexion_at_strike_deg": entries("knee_flexion", "at_strike")[0],
        "knee_extensor_moment_peak": entries("knee_extensor_moment", "max_stance"),
        "vertical_ground_force_peaks_bw": {"value": [1.1, 1.2], "source": "Stacoff et al. 2005 (two peaks)"},
        "strike": {"value": "forefoot", "source": "Riener, Rabuffetti & Frigo 2002"},
    }


PUBLISHED = _published()


def _span(values: np.ndarray) -> list[float]:
    return [float(np.min(values)), float(np.max(values))] if values.size else []


def vertical_force(contacts: Sequence[Sequence], weight: float) -> tuple[np.ndarray, np.ndarray]:
    """Sample times (s) and the vertical ground force of both feet added (body weights) from
    contact rows in :data:`~predyn.tables.CONTACT_COLUMNS` order."""
    at, fz = CONTACT_COLUMNS.index("time"), CONTACT_COLUMNS.index("fz")
    total: dict[float, float] = {}
    for row in contacts:
        total[float(row[at])] = total.get(float(row[at]), 0.0) + float(row[fz])
    times = np.array(sorted(total))
    return times, np.array([total[t] for t in times]) / weight


def gait_summary(time: np.ndarray, q: np.ndarray, tau: np.ndarray, contacts: Sequence[Sequence],
                 dof_names: Sequence[str], body_mass: float, weight: float, step_time: float,
                 double_support_time: float) -> dict:
    """``time`` (m,) s over the stride, ``q`` (m, n) rad and ``tau`` (m, n) N·m in
    ``dof_names`` order, ``weight`` N: angles at the strike (deg), peak moments (N·m/kg),
    the pelvis pitch range (deg) and the vertical ground force ranges (body weights) in
    double support (0 … t_ds and T … T + t_ds, T itself excluded) and in single support,
    with :data:`PUBLISHED` beside them."""
    col = {name: i for i, name in enumerate(dof_names)}
    stance = time <= step_time + double_support_time + 1e-9

    def moment(dof: str) -> np.ndarray:
        return -tau[:, col[f"{dof}_{LEG}"]] / body_mass

    t_force, force = vertical_force(contacts, weight)
    # t = T closes the first step's single support (its contact rows are that step's)
    in_double = (t_force <= double_support_time + 1e-9) | (
        (t_force > step_time + 1e-9) & (t_force <= step_time + double_support_time + 1e-9))
    return {
        "leg": LEG,
        "stance_share_of_cycle": (step_time + double_support_time) / (2 * step_time),
        "at_strike_deg": {dof: float(np.degrees(q[0, col[f"{dof}_{LEG}"]]))
                          for dof in ("hip_flexion", "knee_flexion", "ankle_dorsiflexion")},
        "peak_moment_N_m_per_kg": {
            "hip_extensor_stance": float(np.max(moment("hip_flexion")[stance])),
            "knee_extensor_stance": float(np.max(moment("knee_flexion")[stance])),
            "knee_extensor_cycle": float(np.max(moment("knee_flexion"))),
            "ankle_plantarflexor_stance": float(np.max(moment("ankle_dorsiflexion")[stance])),
        },
        "pelvis_ry_deg": _span(np.degrees(q[:, col["pelvis_ry"]])),
        "vertical_ground_force_bw": {"double_support": _span(force[in_double]),
                                     "single_support": _span(force[~in_double])},
        "published": PUBLISHED,
    }
