"""Whole-body balance over a stride: the centre of mass (CoM) and its velocity, the angular momentum
about it, the external moment about it that changes that momentum, the net centre of pressure (CoP),
the centroidal moment pivot (CMP) and the extrapolated centre of mass (XCoM), as ``balance.csv`` and
summary.json's ``balance``.

The measures are those gait analysis uses for balance: people keep the whole-body angular momentum
small and the CMP near the CoP (Herr & Popovic 2008, J Exp Biol 211:467–481: the CMP never leaves
the support base in walking), and the XCoM, x + v / ω₀ with ω₀ = √(g / l), inside the base of
support, the distance to its border the margin of stability (Hof, Gazendam & Sinke 2005, J Biomech
38:1–8). Newton–Euler for the whole body makes a check anyone can run on the files: the rate of the
angular momentum about the CoM is the moment of the ground's and the loads' wrenches about it
(gravity has none), ``external_moment`` (tests/test_solve_examples.py checks it with Pinocchio's
centroidal momentum).
"""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from predyn.dynamics.kinematics import homogeneous, link_poses, link_poses_at, point_position
from predyn.model.schema import Model
from predyn.results.power import Wrench
from predyn.tables import CONTACT_COLUMNS

BALANCE_FILE = "balance.csv"
COLUMNS = ("time", "com_x", "com_y", "com_z", "com_vx", "com_vy", "com_vz",
           "angular_momentum_x", "angular_momentum_y", "angular_momentum_z",
           "external_moment_x", "external_moment_y", "external_moment_z",
           "cop_x", "cop_y", "cop_z", "cmp_x", "cmp_y", "xcom_x", "xcom_y")
LOADED = 0.01  # share of the body's weight above which a foot counts as loaded (single support: one such foot)


def centroidal_function(model: Model) -> ca.Function:
    """(q, q̇ (n,)) → CoM (3) m, its velocity (3) m/s and the angular momentum about it (3) kg·m²/s,
    world axes: Σ over the segments of R I Rᵀ ω + m (c − c_CoM) × v (velocities along q̇ by
    forward-mode derivatives of the link poses)."""
    q, qd = ca.SX.sym("q", model.n_dof), ca.SX.sym("qd", model.n_dof)
    poses = link_poses(model, q)
    total = model.total_mass
    centres = [point_position(poses[model.index(s.link)], s.com) for s in model.segments]
    com = sum((c * (s.mass / total) for c, s in zip(centres, model.segments)), ca.SX.zeros(3, 1))
    momentum = ca.SX.zeros(3, 1)
    for s, c in zip(model.segments, centres):
        rot = poses[model.index(s.link)][:3, :3]
        spin = ca.reshape(ca.jtimes(ca.vec(rot), q, qd), 3, 3) @ rot.T  # [ω]×
        omega = ca.vertcat(spin[2, 1], spin[0, 2], spin[1, 0])
        momentum += rot @ ca.DM(s.inertia) @ rot.T @ omega + s.mass * ca.cross(c - com, ca.jtimes(c, q, qd))
    return ca.Function("centroidal", [q, qd], [com, ca.jtimes(com, q, qd), momentum], {"cse": True})


def centroidal_state(model: Model, q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """CoM (m, 3) m, its velocity (m, 3) m/s and the angular momentum about it (m, 3) kg·m²/s at
    each sample of ``q``, ``qd`` (m, n)."""
    com, velocity, momentum = centroidal_function(model).map(len(q))(q.T, qd.T)
    return np.asarray(com).T, np.asarray(velocity).T, np.asarray(momentum).T


def external_moment(time: np.ndarray, com: np.ndarray, wrenches: Sequence[Wrench]) -> np.ndarray:
    """(m, 3) N·m: the moment about the CoM (m, 3) of every wrench (time, link, world force, point,
    moment) at each sample of ``time`` (m,) s — the rate of the angular momentum about the CoM."""
    out = np.zeros((time.size, 3))
    for t, _, force, point, moment in wrenches:
        k = int(np.argmin(np.abs(time - t)))
        out[k] += np.cross(point - com[k], force) + moment
    return out


def ground_points(time: np.ndarray, contacts: Sequence[Wrench]) -> tuple[np.ndarray, np.ndarray]:
    """The ground's total force (m, 3) N and the net CoP (m, 3) m — the loaded feet's CoPs weighted
    by their normal forces, as a gait laboratory's plates give it — at each sample of ``time``."""
    force, weighted = np.zeros((time.size, 3)), np.zeros((time.size, 3))
    for t, _, f, point, _ in contacts:
        k = int(np.argmin(np.abs(time - t)))
        force[k] += f
        weighted[k] += f[2] * point
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = np.where(force[:, 2:3] > 0, weighted / force[:, 2:3], np.nan)
    return force, cop


def stance_feet(time: np.ndarray, contacts: Sequence[Sequence]) -> list[str | None]:
    """At each sample of ``time``: the one foot ("l", "r") that ``contacts.csv``'s rows (in
    :data:`~predyn.tables.CONTACT_COLUMNS` order) load above ``LOADED`` × the largest push of either
    foot over the stride, or None where both feet or neither are loaded."""
    push = {"l": np.zeros(time.size), "r": np.zeros(time.size)}
    at, foot, fz = (CONTACT_COLUMNS.index(c) for c in ("time", "foot", "fz"))
    for row in contacts:
        if row[foot] in push:
            push[row[foot]][int(np.argmin(np.abs(time - float(row[at]))))] += float(row[fz])
    peak = max(float(np.max(p)) for p in push.values())
    loaded = {name: p > LOADED * peak for name, p in push.items()}
    return [("l" if left else "r") if left != right else None for left, right in zip(loaded["l"], loaded["r"])]


def balance_table(model: Model, time: np.ndarray, q: np.ndarray, qd: np.ndarray, contacts: Sequence[Wrench],
                  loads: Sequence[Wrench]) -> np.ndarray:
    """``balance.csv``'s rows (m, len(COLUMNS)) for the stride ``time`` (m,) s, ``q``, ``qd`` (m, n)
    with the ground's and the loads' wrenches: CMP = CoM − F_h / F_z (z_CoM − z_CoP) (the point
    where a ground force through the CoM would act), XCoM = CoM + v / √(g / (z_CoM − z_CoP)); the
    CoP, CMP and XCoM are NaN where the ground carries nothing."""
    com, velocity, momentum = centroidal_state(model, q, qd)
    moment = external_moment(time, com, [*contacts, *loads])
    force, cop = ground_points(time, contacts)
    height = com[:, 2] - cop[:, 2]
    with np.errstate(invalid="ignore", divide="ignore"):
        cmp = com[:, :2] - force[:, :2] / force[:, 2:3] * height[:, None]
        xcom = com[:, :2] + velocity[:, :2] / np.sqrt(np.linalg.norm(model.gravity) / height)[:, None]
    return np.column_stack([time, com, velocity, momentum, moment, cop, cmp, xcom])


def lateral_border(model: Model, q: np.ndarray, foot: str) -> np.ndarray:
    """m, (m,): the lateral border of a foot at each posture of ``q`` (m, n): the largest y of its
    foot points for the left foot, the least for the right (the body faces +x, its left is +y)."""
    poses = link_poses_at(model, q)
    ys = np.column_stack([(poses[:, model.index(p.link)] @ homogeneous(p.offset))[:, 1, 0]
                          for p in model.foot_points if p.foot == foot])  # (m, the foot's points)
    return ys.max(axis=1) if foot == "l" else ys.min(axis=1)


def balance_summary(model: Model, table: np.ndarray, q: np.ndarray, contacts: Sequence[Sequence]) -> dict:
    """summary.json's ``balance`` from :func:`balance_table`'s rows (m, len(COLUMNS)), the stride's
    postures ``q`` (m, n) and its contact rows (:func:`stance_feet`): the CoM's lateral range, each axis's range of the angular
    momentum, the CMP's distance from the CoP (horizontal; its largest and its RMS over the samples
    the ground carries) and the least lateral margin of stability in single support — the stance
    foot's lateral border (:func:`lateral_border`) less the XCoM's y, towards the body's inside."""
    col = {name: k for k, name in enumerate(COLUMNS)}
    time = table[:, 0]
    momentum = table[:, [col["angular_momentum_x"], col["angular_momentum_y"], col["angular_momentum_z"]]]
    gap = np.linalg.norm(table[:, [col["cmp_x"], col["cmp_y"]]] - table[:, [col["cop_x"], col["cop_y"]]], axis=1)
    carried = np.isfinite(gap)
    stance = {k: foot for k, foot in enumerate(stance_feet(time, contacts)) if foot is not None}
    margins = {}
    for foot in ("l", "r"):
        on = [k for k, f in stance.items() if f == foot and np.isfinite(table[k, col["xcom_y"]])]
        if on:
            inside = (lateral_border(model, q[on], foot) - table[on, col["xcom_y"]]) * (1 if foot == "l" else -1)
            margins.update(zip(on, inside))
    margins = dict(sorted(margins.items()))  # in time order: the earliest of equal margins is the least
    least = min(margins, key=margins.get) if margins else None
    return {
        "unit": {"position": "m", "angular_momentum": "kg·m²/s about the centre of mass, world axes (x forward, "
                 "y left, z up)", "margin": "m, positive inside the base of support"},
        "com_lateral_range": [float(np.min(table[:, col["com_y"]])), float(np.max(table[:, col["com_y"]]))],
        "angular_momentum_range": {axis: [float(np.min(momentum[:, k])), float(np.max(momentum[:, k]))]
                                   for k, axis in enumerate("xyz")},
        "cmp_from_cop": {"max": float(np.max(gap[carried])) if carried.any() else None,
                         "rms": float(np.sqrt(np.mean(gap[carried] ** 2))) if carried.any() else None},
        "lateral_margin_of_stability": None if least is None else
        {"least": float(margins[least]), "time_s": float(time[least]), "stance_foot": stance[least]},
    }
