"""The run directory of a study (DESIGN §5): profiles, torques, contacts, URDF, summary.

It is written into a hidden sibling folder and renamed into place when complete, so
``--out DIR`` is either a whole run or absent. A run whose solver did not converge, or
whose dense check finds a violated term, is still written — with ``status`` saying what
the solver said and a ``FAILED`` file naming why.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from predyn import __version__
from predyn.errors import InputError
from predyn.gait import gait_summary
from predyn.inverse import PASSIVE_FILE, write_dynamics
from predyn.model.io import model_to_toml
from predyn.model.schema import Model
from predyn.optim.earlier import STATE_FILE, solver_state
from predyn.results.capacity import CAPACITY_FILE, capacity_dofs, capacity_summary, capacity_table
from predyn.results.balance import BALANCE_FILE, COLUMNS as BALANCE_COLUMNS, balance_summary
from predyn.results.power import Wrench, contact_wrenches, joint_powers, load_wrenches, work_summary, wrench_power
from predyn.stride import stride
from predyn.study import StudyResult
from predyn.tables import CONTACT_COLUMNS, LOAD_COLUMNS, read_columns, read_dof_table, table_text, write_atomic
from predyn.urdf import to_urdf


# the run's body as a predyn model file, its backpack a segment (model.urdf is the same body for other engines)
MODEL_FILE = "model.toml"

# the effort in summary.json's "objective", and in the solver's scaled units ("objective_terms")
OBJECTIVE_UNITS = {
    "torque": "N^2 m^2 s (integral over one step of the sum of squared joint torques)",
    "torque_over_limit": "s (integral over one step of the sum of squared joint torques, each over its torque limit)",
    "torque_over_strength": "s (integral over one step of the sum of squared joint torques, each over its strength "
                            "at that angle and speed where the model has a surface, else its torque limit)",
}
EFFORT_TERM_UNITS = {
    "torque": "(1/T) ∫ Σ (τ_i / body mass)² dt, (N·m/kg)²",
    "torque_over_limit": "(1/T) ∫ Σ (c τ_i / (τ_limit,i · body mass))² dt, c = RMS of the limits, (N·m/kg)²",
    "torque_over_strength": "(1/T) ∫ Σ (c τ_i / (S_i · body mass))² dt, S_i the strength (surface or limit), "
                            "c = RMS of the limits, (N·m/kg)²",
}


def summary(result: StudyResult) -> dict:
    """The self-describing summary.json (DESIGN §5)."""
    tr, model, task, rep = result.transcription, result.model, result.task, result.report
    nlp_rows = tr.nlp()[1].size
    weight = task.objective.smoothness
    jerk = tr.smoothness(rep.x)
    effort = rep.objective - weight * jerk
    return {
        "status": result.status,
        "solver": task.solver.name,
        "solver_status": rep.status,
        # solver.start_from = "ipopt": the IPOPT solve the solver started from (its iterations and time
        # are part of "iterations" and "solve_time_s")
        "solver_start": None if result.start_solve is None else {
            "solver": "ipopt", "solver_status": result.start_solve.status,
            "iterations": result.start_solve.iterations, "solve_time_s": result.start_solve.seconds},
        "check_ok": result.check_ok,
        "objective": effort * tr.objective_scale(),
        "objective_unit": OBJECTIVE_UNITS[task.objective.effort],
        "torque_effort": {"value": tr.torque_effort(rep.x), "unit": OBJECTIVE_UNITS["torque"]},
        "objective_terms": {
            "effort": {"value": effort, "measure": task.objective.effort, "unit": EFFORT_TERM_UNITS[task.objective.effort]},
            "smoothness": {"value": jerk, "weight": weight,
                           "unit": "(1/T) ∫ Σ (T³ d³q_i/dt³)² dt over the joint DOFs, rad²"},
            "minimized": rep.objective,
        },
        "non_finite_result": rep.non_finite,  # true: the solver ended on NaN/inf; the files hold its start
        "iterations": rep.iterations,
        "solve_time_s": rep.seconds,
        # the same seconds by part: the NLP's values, first derivatives, Hessian, the solver's own work
        # (optim.solvers.solve_timing); SNOPT's are "not_split"
        "solve_time_parts_s": rep.timing,
        "first_guess": {**(result.started_from or {"solver_status": result.first_guess.status,
                                                    "iterations": result.first_guess.iterations}),
                        "solve_time_s": result.first_guess.seconds, "solve_time_parts_s": result.first_guess.timing},
        "n_dof": model.n_dof,
        "n_variables": tr.n_x,
        "n_constraints": int(nlp_rows),
        "n_nodes": len(tr.times),
        "refined_nodes": [float(t) for t in tr.added_times],
        "rounds": [r.as_dict() for r in result.rounds],
        "motion_round": result.motion_round,
        "max_violation": {name: c.as_dict() for name, c in sorted(result.checks.items())},
        "stair_penetration": result.penetration,
        "dofs": [{"name": d.name, "type": d.kind, "branch": d.branch, "limits": [d.lower, d.upper],
                  "torque_limits": [d.torque_lower, d.torque_upper], "actuated": d.actuated} for d in model.dofs],
        "foot_points": {fp.name: {"link": fp.link, "offset": fp.offset.tolist(), "foot": fp.foot}
                        for fp in model.foot_points},
        "stairs": {"step_length": task.stairs.step_length, "step_height": task.stairs.step_height,
                   "steps": task.stairs.steps, "nosing_x": tr.plan.stairs.nosing_x},
        "body_mass": model.total_mass,
        "step_time": task.motion.step_time,
        "double_support_time": tr.plan.t_ds,
        "heel_rise_time": tr.plan.heel_rise_time,
        "loads": tr.plan.carried.summary(),
        "config": task.raw,
        "overrides": list(task.overrides),
        "model_file": task.model_file or "shipped default",
        "version": __version__,
    }


def _finite_or_named(value: object) -> object:
    """``value`` with NumPy scalars as Python numbers and every non-finite float as the
    string TOML spells it (``"inf"``, ``"-inf"``, ``"nan"``), in nested dicts and lists."""
    if isinstance(value, dict):
        return {k: _finite_or_named(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_named(v) for v in value]
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return v if np.isfinite(v) else ("nan" if np.isnan(v) else ("inf" if v > 0 else "-inf"))
    return value


def json_text(info: dict) -> str:
    """``info`` as strict JSON (no NaN or Infinity tokens, which browsers' and most
    languages' parsers refuse: a task's ``max_normal_force = inf`` is written "inf")."""
    return json.dumps(_finite_or_named(info), indent=2, default=float, allow_nan=False) + "\n"


def load_peaks(rows: list[list]) -> dict[str, float]:
    """Each load's largest force over the stride (N), by name, from ``loads.csv``'s rows."""
    peaks: dict[str, float] = {}
    for row in rows:
        name, force = row[1], float(np.linalg.norm(row[3:6]))
        peaks[name] = max(peaks.get(name, 0.0), force)
    return peaks


def failure_reasons(result: StudyResult) -> list[str]:
    """What the FAILED file says, one line each: the solver's status when it did not
    converge, a refinement round that did not (and whose motion the files hold instead),
    and every enabled term the dense check finds violated."""
    reasons = [f"solver status: {result.report.status}"] if not result.report.converged else []
    if result.report.non_finite:
        reasons.append("the solver ended on non-finite values: the files hold the motion it started from")
    last = len(result.rounds) - 1
    if result.motion_round != last:  # the last refinement round did not converge
        reasons.append(f"refinement round {last}: {result.rounds[last].status}; "
                       f"the files hold the motion of round {result.motion_round}")
    reasons += [f"{c.describe()}, beyond its tolerance {c.tolerance:g}"
                for c in result.checks.values() if c.enabled and not c.ok]
    return reasons


def _work(body: Model, data: dict, wrenches: dict[str, list[Wrench]], active: np.ndarray, net: np.ndarray,
          step_time: float, step_height: float) -> dict:
    """summary.json's ``work`` (:func:`~predyn.results.power.work_summary`) of the stride ``data``
    (:func:`~predyn.stride.stride`) with its ``wrenches`` ("ground", "loads"); ``active``, ``net``:
    (m, n) its active torques and net joint moments (the powers of ``powers.csv``, written with
    ``torques.csv``)."""
    first = {name: [w for w in ws if w[0] <= step_time + 1e-9] for name, ws in wrenches.items() if ws}  # step 2 mirrors it
    external = {name: wrench_power(body, data["time"], data["q"], data["qd"], ws) for name, ws in first.items()}
    return work_summary(body, data["time"], step_time, joint_powers(body, data["qd"], net),
                        joint_powers(body, data["qd"], active), external,
                        body.total_mass * float(np.linalg.norm(body.gravity)), step_height)


def write_run(result: StudyResult, out: Path, views: bool = True) -> None:
    """Write the run directory atomically; failed runs carry a FAILED file. ``views``: also the
    exports for other tools and the pictures and pages (:func:`write_views_and_exports`)."""
    out = Path(out)
    tr, model = result.transcription, result.model
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))
    try:
        data = stride(tr, result.report.x)
        names = ["time", *model.dof_names]
        for fname, key in (("motion.csv", "q"), ("velocities.csv", "qd"), ("accelerations.csv", "qdd")):
            write_atomic(tmp / fname, table_text(names, np.column_stack([data["time"], data[key]])))
        write_atomic(tmp / "contacts.csv", table_text(CONTACT_COLUMNS, data["contacts"]))
        carried = tr.plan.carried
        if carried.loads.box is not None or carried.forces:
            write_atomic(tmp / "loads.csv", table_text(LOAD_COLUMNS, data["loads"]))
        body = carried.file_model()  # with its backpack: what model.urdf describes
        write_dynamics(body, tmp)  # the torques, powers and balance anyone can recompute from the files above
        write_atomic(tmp / "model.urdf", to_urdf(model, carried.fixed_bodies()))
        write_atomic(tmp / MODEL_FILE, model_to_toml(body))  # the same body for predyn's own readers
        info = summary(result)
        info["load_peaks_N"] = load_peaks(data["loads"])
        _, tau = read_dof_table(tmp / "torques.csv", model.dof_names)
        info["max_global_residual"] = float(np.max(np.abs(tau[:, :6])))
        shares = capacity_table(body, data["q"], data["qd"], tau)
        write_atomic(tmp / CAPACITY_FILE, table_text(["time", *(body.dofs[i].name for i in capacity_dofs(body))],
                                                     np.column_stack([data["time"], shares])))
        info["capacity"] = capacity_summary(body, data["time"], shares)
        active = tau
        if (tmp / PASSIVE_FILE).is_file():  # the gait block and the powers take the net joint moments
            tau = tau + read_dof_table(tmp / PASSIVE_FILE, model.dof_names)[1]
        info["gait"] = gait_summary(data["time"], data["q"], tau, data["contacts"], model.dof_names,
                                    model.total_mass, tr.plan.weight, tr.plan.step_time, tr.plan.t_ds)
        wrenches = {"ground": contact_wrenches(data["contacts"]), "loads": load_wrenches(data["loads"])}
        info["work"] = _work(body, data, wrenches, active, tau, tr.plan.step_time, tr.task.stairs.step_height)
        balance = read_columns(tmp / BALANCE_FILE, BALANCE_COLUMNS)
        info["balance"] = balance_summary(body, balance, data["q"], data["contacts"])
        write_atomic(tmp / "summary.json", json_text(info))
        if result.report.multipliers is not None:
            write_atomic(tmp / STATE_FILE, json_text(solver_state(tr, result.report.multipliers)))
        if not result.success:
            write_atomic(tmp / "FAILED", "\n".join(failure_reasons(result)) + "\n")
        if views:
            write_views_and_exports(tmp, out.name)
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_views_and_exports(directory: Path, label: str = "") -> list[Path]:
    """The files a run directory holds for people and other tools, made from its own files:
    snapshots, plots, ``viewer.html``, ``report.html`` and the exports (``coordinates.mot``,
    ``torques.sto``, ``motion.bvh``); a part that cannot be drawn is named in the report. ``label``:
    the run's name on them (:func:`write_run` writes into a temporary folder and gives its own)."""
    from predyn.views import report_dir

    return report_dir(directory, label)[0]


def _replace_dir(new: Path, out: Path) -> None:
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
        os.replace(new, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(new, out)


def check_out_dir(out: Path) -> None:
    """Refuse to replace a folder that is not a predyn run directory."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or (any(out.iterdir()) and not (out / "summary.json").exists())):
        raise InputError(str(out), "", "exists and is not a predyn run directory; choose another --out")
