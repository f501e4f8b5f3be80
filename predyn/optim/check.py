"""The dense check: every term's worst violation on a grid denser than the nodes.

Run after a solve (and on any motion): it evaluates each term in its own units on a
grid ``check_factor`` times denser than the optimization nodes, switched-off terms
included, and says where the worst value occurred. A stair-penetration depth on the
exact staircase is reported beside the terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from predyn.optim.plan import SOLE, STRIKE_KNEE
from predyn.optim.terms.linear import arm_corridor, coupling_rows, mirror_matrix, step_advance
from predyn.optim.transcription import Transcription
from predyn.dynamics.kinematics import link_poses, point_position

GEOMETRIC = {"stance_contact", "box_grip", "box_carry", "initial_placement", "foot_strike", "ground_penetration", "stair_avoidance",
             "self_avoidance"}
GEOMETRIC_TOLERANCE = 1e-3  # m: penetration, clearance and contact drift between nodes
TOLERANCE = 1e-6  # every other term, in its own units


@dataclass
class TermCheck:
    term: str
    enabled: bool
    worst: float  # ≥ 0, in ``unit``
    unit: str
    time: float | None
    where: str
    tolerance: float
    by_unit: dict[str, TermCheck] = field(default_factory=dict)  # rows in several units: each unit's worst

    @property
    def ok(self) -> bool:
        return self.worst <= self.tolerance

    def describe(self) -> str:
        """'zmp 0.00175 m at t = 0.0705 s (l_forefoot_edge3)': the worst value, when and where."""
        when = "" if self.time is None else f" at t = {self.time:.4f} s"
        return f"{self.term} {self.worst:.3g} {self.unit}{when} ({self.where})"

    def as_dict(self) -> dict:
        out = {"enabled": self.enabled, "worst": self.worst, "unit": self.unit, "time": self.time,
               "where": self.where, "tolerance": self.tolerance, "ok": self.ok}
        if self.by_unit:
            out["by_unit"] = {u: {"worst": c.worst, "time": c.time, "where": c.where, "ok": c.ok}
                              for u, c in self.by_unit.items()}
        return out


def check_times(tr: Transcription) -> np.ndarray:
    n = (len(tr.times) - 1) * tr.task.discretization.check_factor + 1
    return np.linspace(0.0, tr.plan.step_time, n)


def _record(out: dict, term: str, enabled: bool, value: float, unit: str, t, where: str,
            key: str | tuple[str, str] | None = None) -> None:
    """Keep the worse of ``out[key]`` (default key: the term) and this value."""
    key = term if key is None else key
    tol = GEOMETRIC_TOLERANCE if term in GEOMETRIC else TOLERANCE
    best = out.get(key)
    if best is None or value > best.worst:
        out[key] = TermCheck(term, enabled, float(max(value, 0.0)), unit, None if t is None else float(t), where, tol)


def dense_check(tr: Transcription, x: np.ndarray) -> dict[str, TermCheck]:
    """Worst violation of each term on the dense grid (0 when satisfied everywhere)."""
    times = check_times(tr)
    q, qd, qdd = tr.profiles(x, times)
    kinds = [tr.kind_at(t, k == 0) for k, t in enumerate(times)]
    out: dict[str, TermCheck] = {}
    units: dict[str, set[str]] = {}
    per_unit: dict[tuple[str, str], TermCheck] = {}
    for kind, functions in tr.functions.items():
        check_fn = functions.check
        idx = [k for k, kk in enumerate(kinds) if kk == kind]
        if not idx:
            continue
        rows = tr.builders[kind].rows
        shares = np.array([[tr.plan.trailing_share(times[k]) for k in idx]])
        loads = tr.load_values(times[idx])
        values = np.asarray(check_fn.map(len(idx))(q[idx].T, qd[idx].T, qdd[idx].T, shares, loads))
        for r, row in enumerate(rows):
            units.setdefault(row.term, set()).add(row.unit)
            v = values[r]
            viol = np.maximum(row.true_lower - v, 0) + np.maximum(v - row.true_upper, 0)
            k = int(np.argmax(viol))
            for store, key in ((out, None), (per_unit, (row.term, row.unit))):
                _record(store, row.term, row.term in tr.task.terms, float(viol[k]), row.unit, times[idx[k]],
                        row.label, key)
    _linear_checks(tr, x, times, q, out)
    for term, check in out.items():  # rows in several units (zmp: m and body weights): each unit's worst too
        if len(units.get(term, ())) > 1:
            check.by_unit = {u: per_unit[(term, u)] for u in sorted(units[term])}
            if check.worst == 0.0:  # nothing violated: name every unit the term's rows use
                check.unit = " or ".join(sorted(units[term]))
    return out


def _linear_checks(tr: Transcription, x: np.ndarray, times: np.ndarray, q: np.ndarray, out: dict) -> None:
    model, task = tr.model, tr.task
    ranges = {"joint_limits": ({i: (d.lower, d.upper) for i, d in enumerate(model.dofs)}, "rad or m"),
              "arm_range": (arm_corridor(model, task.all_terms["arm_range"]), "rad")}
    for term, (band, unit) in ranges.items():  # DOF index → (lower, upper)
        dofs = list(band)
        lo, hi = np.array([band[i] for i in dofs]).T
        viol = np.maximum(lo - q[:, dofs], 0) + np.maximum(q[:, dofs] - hi, 0)
        k, i = np.unravel_index(int(np.argmax(viol)), viol.shape)
        _record(out, term, term in task.terms, float(viol[k, i]), unit, times[k], model.dofs[dofs[i]].name)
    ends = tr.profiles(x, np.array([0.0, tr.plan.step_time]))
    s = mirror_matrix(model)
    a = step_advance(model, task.stairs.step_length, task.stairs.step_height)
    pos = np.abs(ends[0][1] - s @ ends[0][0] - a)
    vel = np.abs(ends[1][1] - s @ ends[1][0])
    worst = max((pos.max(), "position", int(pos.argmax())), (vel.max(), "velocity", int(vel.argmax())))
    _record(out, "symmetry", "symmetry" in task.terms, float(worst[0]), "rad or m (/s)", tr.plan.step_time,
            f"{worst[1]} of {model.dofs[worst[2]].name}")
    knee = model.index(STRIKE_KNEE)
    least = np.radians(task.all_terms["strike_knee_flexion"]["min_deg"])
    _record(out, "strike_knee_flexion", "strike_knee_flexion" in task.terms, float(least - ends[0][0][knee]), "rad",
            0.0, STRIKE_KNEE)
    gain = task.all_terms["arm_leg_coupling"]["gain"]
    for label, c in coupling_rows(model, gain):
        r = np.abs(q @ c)
        k = int(np.argmax(r))
        _record(out, "arm_leg_coupling", "arm_leg_coupling" in task.terms, float(r[k]), "rad", times[k], label)


def stair_penetration(tr: Transcription, x: np.ndarray, times: np.ndarray | None = None) -> dict:
    """Deepest any sole point goes below the exact stair surface: depth (m), time, point."""
    model = tr.model
    times = check_times(tr) if times is None else times
    q, _, _ = tr.profiles(x, times)
    points = [fp for fp in model.foot_points if fp.name[:-2] in SOLE]
    q_sym = ca.SX.sym("q", model.n_dof)
    poses = link_poses(model, q_sym)
    where = ca.Function("sole_points", [q_sym], [ca.horzcat(*[point_position(poses[model.index(fp.link)], fp.offset)
                                                              for fp in points])])
    xyz = np.asarray(where.map(len(times))(q.T)).reshape(3, len(times), len(points))  # (3, time, point)
    depth = tr.plan.stairs.surface_height(xyz[0]) - xyz[2]
    k, j = np.unravel_index(int(np.argmax(depth)), depth.shape)
    if depth[k, j] <= 0.0:
        return {"depth": 0.0, "time": None, "point": None}
    return {"depth": float(depth[k, j]), "time": float(times[k]), "point": points[j].name}
