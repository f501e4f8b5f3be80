"""The gait numbers of summary.json on a hand-made stride whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from predyn.gait import gait_summary

NAMES = ["pelvis_ry", "hip_flexion_l", "knee_flexion_l", "ankle_dorsiflexion_l"]


def stride(step_time: float = 0.5):
    time = np.linspace(0.0, 2 * step_time, 201)
    q = np.zeros((time.size, len(NAMES)))
    q[:, 0] = np.radians(10.0 + 5.0 * np.sin(2 * np.pi * time))  # pelvis pitch 5 … 15°
    q[0, 2] = np.radians(60.0)  # the knee at the strike
    tau = np.zeros_like(q)
    tau[:, 2] = -80.0 * np.exp(-((time - 0.1) / 0.02) ** 2)  # a knee extensor moment in stance (τ < 0)
    tau[:, 2] += -200.0 * np.exp(-((time - 0.85) / 0.01) ** 2)  # a larger one in swing
    tau[:, 3] = -100.0 * np.exp(-((time - 0.45) / 0.02) ** 2)  # a plantarflexor moment
    contacts = []
    for t in time:  # both feet 0.4 + 0.4 body weights in double support, one foot 1.0 otherwise
        double = t <= 0.075 + 1e-9 or 0.5 + 1e-9 < t <= 0.575 + 1e-9  # t = T ends the single support
        feet = [("l", 0.4), ("r", 0.4)] if double else [("l", 1.0)]
        contacts += [[t, foot, "ankle_inversion_" + foot, 0.0, 0.0, share * 800.0, 0.0, 0.0, 0.0, 0.0]
                     for foot, share in feet]
    return time, q, tau, contacts


def test_gait_numbers_of_a_known_stride():
    time, q, tau, contacts = stride()
    g = gait_summary(time, q, tau, contacts, NAMES, body_mass=80.0, weight=800.0, step_time=0.5,
                     double_support_time=0.075)
    assert g["at_strike_deg"]["knee_flexion"] == pytest.approx(60.0)
    assert g["at_strike_deg"]["hip_flexion"] == pytest.approx(0.0)
    peaks = g["peak_moment_N_m_per_kg"]
    assert peaks["knee_extensor_stance"] == pytest.approx(1.0, rel=1e-3)  # 80 N·m / 80 kg, the swing peak left out
    assert peaks["knee_extensor_cycle"] == pytest.approx(2.5, rel=1e-3)
    assert peaks["ankle_plantarflexor_stance"] == pytest.approx(1.25, rel=1e-3)
    assert g["pelvis_ry_deg"] == pytest.approx([5.0, 15.0], abs=1e-3)
    assert g["vertical_ground_force_bw"]["double_support"] == pytest.approx([0.8, 0.8])
    assert g["vertical_ground_force_bw"]["single_support"] == pytest.approx([1.0, 1.0])
    assert g["stance_share_of_cycle"] == pytest.approx(0.575)
    assert g["published"]["knee_flexion_at_strike_deg"]["value"] == 71.1  # Riener et al.'s mean, 30° stairs
