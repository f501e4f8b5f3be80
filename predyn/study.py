"""A stair-climbing study: task file → first guess → solve → refinement → dense check.

``predyn solve`` runs one and writes its run directory (:mod:`predyn.rundir`); it exits
with code 1 when the solver did not converge or the dense check finds a violated term.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, replace

import numpy as np

from predyn.model.io import load_model
from predyn.model.schema import Model
from predyn.optim.check import TermCheck, dense_check, stair_penetration
from predyn.optim.guess import penalty_problem, rough_posture
from predyn.optim.plan import StepPlan
from predyn.optim.solvers import Problem, SolverReport, counting_from, live_line, solve, solve_casadi
from predyn.optim.transcription import Transcription
from predyn.task.config import SolverOptions, StairTask


@dataclass(frozen=True)
class SolveRound:
    """One solve of the dynamic problem: the first, or a refinement round (its own numbers)."""

    nodes: int
    added_times: tuple[float, ...]  # s: nodes this round added (none for the first)
    status: str  # what the solver said
    iterations: int
    seconds: float

    def as_dict(self) -> dict:
        return {"nodes": self.nodes, "added_times": list(self.added_times), "solver_status": self.status,
                "iterations": self.iterations, "solve_time_s": self.seconds}


@dataclass
class StudyResult:
    task: StairTask
    model: Model
    transcription: Transcription
    report: SolverReport  # all rounds added up, with the last round's status
    first_guess: SolverReport
    checks: dict[str, TermCheck]
    penetration: dict
    rounds: list[SolveRound]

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
    say = (lambda text: None) if quiet else (lambda text: sys.stderr.write(f"  {text}\n"))
    say("first guess: the kinematic problem …")
    guess = kinematic_first_guess(model, task)
    say(f"first guess: {guess.status}, {guess.iterations} iterations, {guess.seconds:.1f} s; the dynamic problem …")
    tr = Transcription(model, task, dynamic=True)
    progress = None if quiet else live_line()
    report = solve(_problem(tr, guess.x), task.solver, progress)
    tr, report, checks, rounds = refine(tr, report, progress)
    if progress is not None and sys.stderr.isatty():
        sys.stderr.write("\n")  # end the live line
    return StudyResult(task, model, tr, report, guess, checks, stair_penetration(tr, report.x), rounds)


def refine(tr: Transcription, report: SolverReport, progress=None
           ) -> tuple[Transcription, SolverReport, dict[str, TermCheck], list[SolveRound]]:
    """Up to ``discretization.refine`` rounds after a converged solve: where the dense check
    finds an enabled term violated between the nodes, that time becomes a node and the
    problem is solved again from the solution (exact or limited-memory Hessian as asked,
    from a small barrier parameter). The report adds up every round; the rounds (the
    given solve first) keep their own status, iterations and time."""
    task = tr.task
    checks = dense_check(tr, report.x)
    rounds = [SolveRound(len(tr.times), (), report.status, report.iterations, report.seconds)]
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
        rounds.append(SolveRound(len(tr.times), tuple(late), again.status, again.iterations, again.seconds))
        again.iterations += report.iterations
        again.seconds += report.seconds
        report = again
        checks = dense_check(tr, report.x)
    return tr, report, checks, rounds
