"""A first guess from an earlier run: its first step's joint profiles, fitted anew.

``predyn solve CONFIG --start RUN_DIR`` starts a "what if?" variant from a run already
solved instead of from the built-in kinematic first guess. The earlier run's first step
(0 ≤ t ≤ T_old in its ``motion.csv``) is laid onto the new step by a time map linear in
double support and linear after it (the earlier lift-off falls on the new one), and the
new control points of the 49 joint DOFs are its least-squares
B-spline fit, clipped to the joint limits; the 6 global DOFs follow from the stance root
as always. With the same step time, double-support share and control points the knots
are the same and the fit gives the earlier control points back (to the CSV's rounding,
which is none: it holds full-precision numbers).

A run directory also keeps the solver's multipliers (``solver_state.json``, written by
:func:`solver_state`): each row's by term, label and node time, and each control point's
bound multiplier. Laid onto the new problem's rows (each takes the multiplier of its
term and label at the nearest earlier node, through the same time map), they let IPOPT
restart warm from the earlier solution (:func:`~predyn.optim.solvers.resolve`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from predyn.errors import InputError
from predyn.model.schema import Model
from predyn.optim.root import N_GLOBAL
from predyn.optim.transcription import Transcription
from predyn.tables import read_dof_table

STATE_FILE = "solver_state.json"  # in a run directory: the solver's multipliers (:func:`solver_state`)


@dataclass(frozen=True)
class EarlierRun:
    """The first step of a run directory's motion: times (m,) in s, from 0 to ``step_time``,
    and the joint DOFs' values (m, n_dof − 6) in rad."""

    path: Path
    step_time: float
    double_support_time: float
    status: str
    times: np.ndarray
    joints: np.ndarray
    state: dict | None = None  # solver_state.json's content; None: the run has none

    def as_dict(self, fit_rms: float, multipliers: bool) -> dict:
        """summary.json's ``first_guess`` of a run started from this one."""
        return {"from_run": str(self.path), "from_run_status": self.status, "from_run_step_time": self.step_time,
                "fit_rms_rad": fit_rms, "multipliers": multipliers}


def read_earlier_run(path: Path, model: Model) -> EarlierRun:
    """The run directory's first step, its columns matched to ``model``'s DOF names.
    Not a run directory, a summary without a step time, or a motion that does not cover
    its first step: InputError naming the file."""
    summary_file, motion_file = path / "summary.json", path / "motion.csv"
    if not path.is_dir() or not summary_file.is_file() or not motion_file.is_file():
        raise InputError("--start", str(path), "is not a run directory of predyn solve (no summary.json and motion.csv)")
    try:
        summary = json.loads(summary_file.read_text())
    except ValueError as exc:
        raise InputError(str(summary_file), "", f"is not JSON ({exc})") from None
    step_time, t_ds = (_time(summary, key, summary_file) for key in ("step_time", "double_support_time"))
    if not 0.0 < t_ds < step_time:
        raise InputError(str(summary_file), "double_support_time", f"{t_ds} s is not inside the step (0-{step_time} s)")
    times, q = read_dof_table(motion_file, model.dof_names)
    first = times <= step_time * (1 + 1e-9)
    if first.sum() < 2 or times[0] > 1e-9 or abs(times[first][-1] - step_time) > 1e-6 * step_time:
        raise InputError(str(motion_file), "time", f"does not run from 0 to the step time {step_time} s")
    if not np.all(np.isfinite(q[first])):
        raise InputError(str(motion_file), "", "holds values that are not finite numbers in its first step")
    state = _read_state(path / STATE_FILE, model) if (path / STATE_FILE).exists() else None
    return EarlierRun(path, step_time, t_ds, str(summary.get("status", "unknown")), times[first], q[first, N_GLOBAL:],
                      state)


def solver_state(tr: Transcription, multipliers: tuple[np.ndarray, np.ndarray]) -> dict:
    """solver_state.json: the multipliers (λ_g, λ_x) of ``tr``'s NLP, rows by term, label
    and node time (s; null for rows on control points), bounds as (n_ctrl, n_joint)."""
    lam_g, lam_x = (np.asarray(m, dtype=float).ravel() for m in multipliers)
    rows = tr.nlp()[3]
    return {"about": "the solver's multipliers of the solved NLP (its scaled rows), for predyn solve --start",
            "objective": _objective(tr), "joints": list(tr.model.dof_names[N_GLOBAL:]), "control_points": tr.n_ctrl,
            "bound_multipliers": tr.control_points(lam_x).tolist(),
            "rows": {"term": [r.term for r in rows], "label": [r.label for r in rows],
                     "time": [r.time for r in rows], "multiplier": lam_g.tolist()}}


def _read_state(path: Path, model: Model) -> dict:
    """A solver_state.json, its arrays checked against each other and the model's joints."""
    try:
        state = json.loads(path.read_text())
        rows, bounds = state["rows"], np.asarray(state["bound_multipliers"], dtype=float)
        lengths = {len(rows[k]) for k in ("term", "label", "time", "multiplier")}
        np.asarray(rows["multiplier"], dtype=float)  # raises on a multiplier that is not a number
        ok = state["joints"] == list(model.dof_names[N_GLOBAL:]) and len(lengths) == 1 \
            and bounds.shape == (state["control_points"], model.n_dof - N_GLOBAL)
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(str(path), "", f"cannot be read as a predyn solver state ({exc!r})") from None
    if not ok:
        raise InputError(str(path), "", "does not match the model's joints or its own row count; delete it "
                                        "to start from the motion alone")
    return state


def _objective(tr: Transcription) -> dict:
    """What the multipliers are relative to: the effort measure and the jerk term's weight."""
    return {"effort": tr.task.objective.effort, "smoothness": tr.task.objective.smoothness}


def unusable_multipliers(earlier: EarlierRun, tr: Transcription) -> str | None:
    """Why ``earlier``'s multipliers cannot start ``tr``'s solve (no state, or one of another
    objective: its multipliers price another function); None: they can."""
    if earlier.state is None:
        return "the run kept none"
    if earlier.state.get("objective") != _objective(tr):
        return "the run minimized another objective"
    return None


def start_multipliers(earlier: EarlierRun, tr: Transcription) -> tuple[np.ndarray, np.ndarray] | None:
    """(λ_g, λ_x) of ``earlier``'s solver state laid onto ``tr``'s NLP: a row at a node takes
    the multiplier of the earlier row of its term and label whose node, through the time
    map, lies nearest to it (within half the new grid's widest gap; else 0); a row on
    control points that of the same row. λ_x only with the same number of control points
    (else 0). None: :func:`unusable_multipliers` says why."""
    if unusable_multipliers(earlier, tr) is not None:
        return None
    rows = earlier.state["rows"]
    mapped = _on_new_step(earlier, np.array([np.nan if t is None else t for t in rows["time"]], dtype=float), tr)
    timed: dict[tuple[str, str], list[tuple[float, float]]] = {}
    untimed: dict[tuple[str, str], float] = {}
    for term, label, t, m, value in zip(rows["term"], rows["label"], rows["time"], mapped, rows["multiplier"]):
        if t is None:
            untimed[(term, label)] = value
        else:
            timed.setdefault((term, label), []).append((float(m), value))
    reach = 0.5 * float(np.max(np.diff(tr.times)))
    new_rows = tr.nlp()[3]
    lam_g = np.zeros(len(new_rows))
    for i, r in enumerate(new_rows):
        if r.time is None:
            lam_g[i] = untimed.get((r.term, r.label), 0.0)
        elif (r.term, r.label) in timed:
            t, value = min(timed[(r.term, r.label)], key=lambda tv: abs(tv[0] - r.time))
            lam_g[i] = value if abs(t - r.time) <= reach else 0.0
    bounds = np.asarray(earlier.state["bound_multipliers"], dtype=float)
    lam_x = Transcription.decision_vector(bounds) if bounds.shape[0] == tr.n_ctrl else np.zeros(tr.n_x)
    return lam_g, lam_x


def _time(summary: object, key: str, source: Path) -> float:
    """A positive time (s) from summary.json."""
    value = summary.get(key) if isinstance(summary, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise InputError(str(source), key, f"{value!r} is not a positive time in s")
    return float(value)


def _on_new_step(earlier: EarlierRun, times: np.ndarray | float, tr: Transcription) -> np.ndarray:
    """Earlier times (s) on ``tr``'s step: [0, t_ds,old] onto [0, t_ds] and [t_ds,old, T_old]
    onto [t_ds, T], each linearly."""
    return np.interp(times, [0.0, earlier.double_support_time, earlier.step_time], [0.0, tr.plan.t_ds, tr.plan.step_time])


def fitted_start(earlier: EarlierRun, tr: Transcription) -> tuple[np.ndarray, float]:
    """The decision vector (n_x,) fitting ``earlier``'s joint profiles on ``tr``'s step,
    clipped to ``tr``'s bounds, and the fit's RMS residual (rad) at the earlier samples."""
    basis = tr.basis(_on_new_step(earlier, earlier.times, tr))
    p, *_ = np.linalg.lstsq(basis, earlier.joints, rcond=None)
    rms = float(np.sqrt(np.mean((basis @ p - earlier.joints) ** 2)))
    lo, hi = tr.bounds()
    return np.clip(Transcription.decision_vector(p), lo, hi), rms
