"""A stair-climbing study: task file → first guess → solve → dense check → run directory.

The run directory (DESIGN §5) is written into a hidden sibling folder and renamed into
place when complete, so ``--out DIR`` is either a whole run or absent. A run whose
solver did not converge, or whose dense check finds a violated term, is still written
— with ``status`` saying what the solver said and a ``FAILED`` file naming why — and
the command exits with code 1.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from predyn import __version__
from predyn.errors import InputError
from predyn.inverse import write_torques
from predyn.model.io import load_model
from predyn.model.schema import Model
from predyn.optim.check import TermCheck, dense_check, stair_penetration
from predyn.optim.guess import penalty_problem, rough_posture
from predyn.optim.plan import StepPlan
from predyn.optim.solvers import Problem, SolverReport, counting_from, live_line, solve, solve_casadi
from predyn.optim.transcription import Transcription
from predyn.stride import stride
from predyn.tables import CONTACT_COLUMNS, table_text, write_atomic
from predyn.task.config import SolverOptions, StairTask, read_task
from predyn.urdf import to_urdf


@dataclass
class StudyResult:
    task: StairTask
    model: Model
    transcription: Transcription
    report: SolverReport
    first_guess: SolverReport
    checks: dict[str, TermCheck]
    penetration: dict

    @property
    def status(self) -> str:
        return "optimal" if self.report.converged else "failed"

    @property
    def check_ok(self) -> bool:
        return all(c.ok for c in self.checks.values() if c.enabled)

    @property
    def success(self) -> bool:
        return self.report.converged and self.check_ok


def _problem(tr: Transcription, x0: np.ndarray) -> Problem:
    """The NLP of a transcription with its node-by-node derivatives."""
    nlp, lbg, ubg, _ = tr.nlp()
    lbx, ubx = tr.bounds()
    return Problem(nlp, np.clip(x0, lbx, ubx), lbx, ubx, lbg, ubg, tr.derivatives())


def kinematic_first_guess(model: Model, task: StairTask) -> SolverReport:
    """IPOPT with an exact Hessian on the cheap kinematic problem (see :mod:`predyn.optim.guess`)."""
    plan = StepPlan(model, task)
    rough = Transcription.decision_vector(rough_posture(plan, task.discretization.control_points))
    tr = Transcription(model, task, dynamic=False, reference=rough)
    options = SolverOptions("ipopt", 500, 1e-6, "exact", task.solver.max_time_s, {})
    problem = _problem(tr, rough)
    pulled = solve_casadi(penalty_problem(problem), options)
    problem.x0 = pulled.x
    report = solve_casadi(problem, options)
    report.seconds += pulled.seconds
    report.iterations += pulled.iterations
    return report


def run_study(task: StairTask, quiet: bool = True) -> StudyResult:
    model = load_model(task.model_file)
    guess = kinematic_first_guess(model, task)
    tr = Transcription(model, task, dynamic=True)
    progress = None if quiet else live_line()
    report = solve(_problem(tr, guess.x), task.solver, progress)
    tr, report, checks = refine(tr, report, progress)
    if progress is not None and sys.stderr.isatty():
        sys.stderr.write("\n")  # end the live line
    return StudyResult(task, model, tr, report, guess, checks, stair_penetration(tr, report.x))


def refine(tr: Transcription, report: SolverReport, progress=None
           ) -> tuple[Transcription, SolverReport, dict[str, TermCheck]]:
    """Up to ``discretization.refine`` rounds after a converged solve: where the dense check
    finds an enabled term violated between the nodes, that time becomes a node and the
    problem is solved again from the solution (exact or limited-memory Hessian as asked,
    from a small barrier parameter). The report adds up every round."""
    task = tr.task
    checks = dense_check(tr, report.x)
    for _ in range(task.discretization.refine):
        late = sorted({c.time for c in checks.values() if c.enabled and not c.ok and c.time is not None
                       and np.min(np.abs(tr.times - c.time)) > 1e-9})
        left = task.solver.max_time_s - report.seconds
        if not report.converged or not late or left <= 0:
            break
        tr = tr.refined(tuple(late))
        options = replace(task.solver, start_iterations=0, max_time_s=left,
                          options={"mu_init": 1e-4, **task.solver.options})
        again = solve(_problem(tr, report.x), options, counting_from(progress, report.iterations))
        again.iterations += report.iterations
        again.seconds += report.seconds
        report = again
        checks = dense_check(tr, report.x)
    return tr, report, checks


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
        "check_ok": result.check_ok,
        "objective": effort * tr.objective_scale(),
        "objective_unit": "N^2 m^2 s (integral over one step of the sum of squared joint torques)",
        "objective_terms": {
            "effort": {"value": effort, "unit": "(1/T) ∫ Σ (τ_i / body mass)² dt, (N·m/kg)²"},
            "smoothness": {"value": jerk, "weight": weight,
                           "unit": "(1/T) ∫ Σ (T³ d³q_i/dt³)² dt over the joint DOFs, rad²"},
            "minimized": rep.objective,
        },
        "iterations": rep.iterations,
        "solve_time_s": rep.seconds,
        "first_guess": {"solver_status": result.first_guess.status, "iterations": result.first_guess.iterations,
                        "solve_time_s": result.first_guess.seconds},
        "n_dof": model.n_dof,
        "n_variables": tr.n_x,
        "n_constraints": int(nlp_rows),
        "n_nodes": len(tr.times),
        "refined_nodes": [float(t) for t in tr.added_times],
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
        "loads": [],
        "config": task.raw,
        "model_file": task.model_file or "shipped default",
        "version": __version__,
    }


def write_run(result: StudyResult, out: Path) -> None:
    """Write the run directory atomically; failed runs carry a FAILED file."""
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
        write_torques(model, tmp)  # the torques anyone can recompute from the files above
        write_atomic(tmp / "model.urdf", to_urdf(model))
        info = summary(result)
        tau = np.loadtxt(tmp / "torques.csv", delimiter=",", skiprows=1)
        info["max_global_residual"] = float(np.max(np.abs(tau[:, 1:7])))
        write_atomic(tmp / "summary.json", json.dumps(info, indent=2, default=float) + "\n")
        if not result.success:
            reasons = [f"solver status: {result.report.status}"] if not result.report.converged else []
            reasons += [f"{c.term}: worst {c.worst:.3g} {c.unit} at t={c.time} ({c.where}) > {c.tolerance:g}"
                        for c in result.checks.values() if c.enabled and not c.ok]
            write_atomic(tmp / "FAILED", "\n".join(reasons) + "\n")
        _replace_dir(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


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


def main_solve(config: str, out: str, quiet: bool) -> int:
    task = read_task(config)
    check_out_dir(Path(out))
    start = time.perf_counter()
    result = run_study(task, quiet=quiet)
    write_run(result, Path(out))
    if not quiet:
        print(f"{result.status} ({result.report.status}), {result.report.iterations} iterations, "
              f"{time.perf_counter() - start:.1f} s; check {'passed' if result.check_ok else 'FAILED'}; wrote {out}")
    return 0 if result.success else 1
