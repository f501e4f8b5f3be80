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

    def as_dict(self, fit_rms: float) -> dict:
        """summary.json's ``first_guess`` of a run started from this one."""
        return {"from_run": str(self.path), "from_run_status": self.status, "from_run_step_time": self.step_time,
                "fit_rms_rad": fit_rms}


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
    return EarlierRun(path, step_time, t_ds, str(summary.get("status", "unknown")), times[first], q[first, N_GLOBAL:])


def _time(summary: object, key: str, source: Path) -> float:
    """A positive time (s) from summary.json."""
    value = summary.get(key) if isinstance(summary, dict) else None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value) or value <= 0:
        raise InputError(str(source), key, f"{value!r} is not a positive time in s")
    return float(value)


def _mapped_times(earlier: EarlierRun, step_time: float, t_ds: float) -> np.ndarray:
    """The earlier sample times on the new step (s): [0, t_ds,old] onto [0, t_ds] and
    [t_ds,old, T_old] onto [t_ds, T], each linearly."""
    return np.interp(earlier.times, [0.0, earlier.double_support_time, earlier.step_time], [0.0, t_ds, step_time])


def fitted_start(earlier: EarlierRun, tr: Transcription) -> tuple[np.ndarray, float]:
    """The decision vector (n_x,) fitting ``earlier``'s joint profiles on ``tr``'s step,
    clipped to ``tr``'s bounds, and the fit's RMS residual (rad) at the earlier samples."""
    basis = tr.basis(_mapped_times(earlier, tr.plan.step_time, tr.plan.t_ds))
    p, *_ = np.linalg.lstsq(basis, earlier.joints, rcond=None)
    rms = float(np.sqrt(np.mean((basis @ p - earlier.joints) ** 2)))
    lo, hi = tr.bounds()
    return np.clip(Transcription.decision_vector(p), lo, hi), rms
