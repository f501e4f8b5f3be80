"""A stair-climbing study: task file → first guess → solve → refinement → dense check.

``predyn solve`` runs one and writes its run directory (:mod:`predyn.rundir`); it exits
with code 1 when the solver did not converge or the dense check finds a violated term.
"""

from __future__ import annotations

import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np

from predyn.model.io import load_model
from predyn.model.schema import Model
from predyn.optim.check import TermCheck, dense_check, stair_penetration
from predyn.optim.earlier import EarlierRun, fitted_start, read_earlier_run, start_multipliers, unusable_multipliers
from predyn.optim.guess import penalty_problem, rough_posture
from predyn.optim.option_check import check_solver_options
from predyn.optim.plan import StepPlan
from predyn.optim.solvers import (CONVERGED, Problem, SolverReport, live_line, resolve, solve_casadi,
                                  solve_from_start)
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
    fixes: tuple[str, ...] = ()  # each term the dense check found violated between nodes, which this round fixes

    def as_dict(self) -> dict:
        return {"nodes": self.nodes, "added_times": list(self.added_times), "fixes": list(self.fixes),
                "solver_status": self.status, "iterations": self.iterations, "solve_time_s": self.seconds}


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
    started_from: dict | None = None  # the earlier run the first guess was fitted to (``--start``); None: built in
    start_solve: SolverReport | None = None  # ``solver.start_from = "ipopt"``: IPOPT's solve the solver started from

    @property
    def status(self) -> str:
        return "optimal" if self.report.converged else "failed"

    @property
    def motion_round(self) -> int:
        """Index in ``rounds`` of the solve whose motion this is: the last one, unless a
        refinement round did not converge (then the converged one before it)."""
        last = len(self.rounds) - 1
        return last - 1 if last > 0 and self.rounds[last].status not in CONVERGED else last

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


def _dynamic_problem(model: Model, task: StairTask) -> tuple[Transcription, Problem]:
    """The dynamic transcription and its NLP, functions and derivatives built; x0 still 0."""
    tr = Transcription(model, task, dynamic=True)
    return tr, _problem(tr, np.zeros(tr.n_x))


# the kinematic first guess's grid has this many times the intervals of the task's: on the task's
# own grid the 0.120 m riser's penalty stage let the lifting toe pass through edge 1's cylinder
# between two nodes (38 mm deep; 52 mm after the kinematic solve, which swung that foot on up to
# 1.6 m), a start from which the dynamic solve never converged (docs/experiments.md, "The first
# guess's grid")
FIRST_GUESS_REFINEMENT = 2


def kinematic_first_guess(model: Model, task: StairTask) -> SolverReport:
    """IPOPT with an exact Hessian on the cheap kinematic problem (see :mod:`predyn.optim.guess`),
    its uniform grid :data:`FIRST_GUESS_REFINEMENT` times as fine as the task's."""
    plan = StepPlan(model, task)
    rough = Transcription.decision_vector(rough_posture(plan, task.discretization.control_points))
    disc = task.discretization
    finer = replace(task, discretization=replace(disc, nodes=FIRST_GUESS_REFINEMENT * (disc.nodes - 1) + 1))
    tr = Transcription(model, finer, dynamic=False, reference=rough)
    options = SolverOptions("ipopt", 500, 1e-6, "exact", task.solver.max_time_s, start_iterations=0,
                            inertia_start=task.solver.inertia_start)
    problem = _problem(tr, rough)
    pulled = solve_casadi(penalty_problem(problem), options)
    problem.x0 = pulled.x
    return solve_casadi(problem, options).adding(pulled)


def _messages(quiet: bool) -> Callable[[str], None]:
    """Progress messages on the standard error, one line each; on a terminal a message
    takes the place of the live iteration line, which goes on below it."""
    if quiet:
        return lambda text: None
    clear = "\r\033[K" if sys.stderr.isatty() else ""
    return lambda text: sys.stderr.write(f"{clear}  {text}\n")


def _fitted_first_guess(earlier: EarlierRun, model: Model, task: StairTask, say: Callable[[str], None]
                        ) -> tuple[Transcription, Problem, SolverReport, dict, tuple[np.ndarray, np.ndarray] | None]:
    """The dynamic problem, a first guess fitted to an earlier run, summary.json's record of
    it, and the run's multipliers laid onto the problem (None where they cannot be used)."""
    say(f"first guess: the motion of {earlier.path}; the dynamic problem …")
    tr, problem = _dynamic_problem(model, task)
    why_not = unusable_multipliers(earlier, tr)
    say("first guess: " + ("with the run's multipliers" if why_not is None else f"without multipliers ({why_not})"))
    tic = time.perf_counter()
    x0, rms = fitted_start(earlier, tr)
    guess = SolverReport(x0, True, "fitted to an earlier run", 0, float("nan"), time.perf_counter() - tic)
    multipliers = start_multipliers(earlier, tr) if why_not is None else None
    return tr, problem, guess, earlier.as_dict(rms, why_not is None), multipliers


def task_model(task: StairTask) -> Model:
    """The body a task moves: its model file (the shipped male when it names none), with its
    passive joint moments disabled when the task says ``[model] passive_moments = false``."""
    model = load_model(task.model_file)
    if task.passive_moments:
        return model
    return replace(model, passive=tuple(replace(p, enabled=False) for p in model.passive))


def run_study(task: StairTask, quiet: bool = True, start: Path | None = None) -> StudyResult:
    """The whole study; ``start``: an earlier run directory whose motion is the first guess
    (:mod:`predyn.optim.earlier`) instead of the built-in kinematic one."""
    check_solver_options(task.solver, task.source)  # a refused option: InputError before any work
    model = task_model(task)
    _ = StepPlan(model, task).carried  # a load on a missing segment, a box out of reach: InputError now
    earlier = read_earlier_run(start, model) if start is not None else None  # bad input before any work
    say = _messages(quiet)
    started_from, multipliers = None, None
    if earlier is None:
        say("first guess: the kinematic problem …")
        # the dynamic problem's functions are built (≈ 5.5 s) while IPOPT solves the first guess
        # (≈ 6.5 s): CasADi's solvers let go of Python's lock
        with ThreadPoolExecutor(max_workers=1) as pool:
            built = pool.submit(_dynamic_problem, model, task)
            guess = kinematic_first_guess(model, task)
            tr, problem = built.result()
        say(f"first guess: {guess.status}, {guess.iterations} iterations, {guess.seconds:.1f} s; the dynamic problem …")
    else:
        tr, problem, guess, started_from, multipliers = _fitted_first_guess(earlier, model, task, say)
    problem.x0 = np.clip(guess.x, problem.lbx, problem.ubx)
    progress = None if quiet else live_line()
    # with an earlier run's multipliers IPOPT restarts warm from its solution, no limited-memory start
    start_solve, report = solve_from_start(problem, task.solver, progress, multipliers)
    if start_solve is not None:
        say(f"IPOPT: {start_solve.status}, {start_solve.iterations} iterations, {start_solve.seconds:.1f} s; "
            f"{task.solver.name} from its solution: {report.status}, {report.iterations} iterations")
        report = report.adding(start_solve)
    tr, report, checks, rounds = refine(tr, report, progress, say)
    if progress is not None and sys.stderr.isatty():
        sys.stderr.write("\n")  # end the live line
    return StudyResult(task, model, tr, report, guess, checks, stair_penetration(tr, report.x), rounds, started_from,
                       start_solve)


def refine(tr: Transcription, report: SolverReport, progress=None, say: Callable[[str], None] = lambda text: None
           ) -> tuple[Transcription, SolverReport, dict[str, TermCheck], list[SolveRound]]:
    """Up to ``discretization.refine`` rounds after a converged solve: where the dense check
    finds an enabled term violated between the nodes, that time becomes a node and the
    problem is solved again from the solution (IPOPT restarts warm, with the solution's
    multipliers; see :func:`~predyn.optim.solvers.resolve`). A round that does not
    converge is recorded and the last converged motion kept, with its own nodes and check.
    The report adds up every round; the rounds (the given solve first) keep their own
    status, iterations and time."""
    task = tr.task
    checks = dense_check(tr, report.x)
    rounds = [SolveRound(len(tr.times), (), report.status, report.iterations, report.seconds)]
    for _ in range(task.discretization.refine):
        between = [c for c in checks.values() if c.enabled and not c.ok and c.time is not None
                   and np.min(np.abs(tr.times - c.time)) > 1e-9]  # violated away from every node
        late = sorted({c.time for c in between})
        left = task.solver.max_time_s - report.seconds
        if not report.converged or not late or left <= 0:
            break
        finer = tr.refined(tuple(late))
        fixes = tuple(f"{c.describe()} past its bound" for c in between)
        say(f"refinement {len(rounds)}: " + "; ".join(fixes) + " — nodes there, solving again")
        options = replace(task.solver, max_time_s=left)
        again = resolve(_problem(finer, report.x), options, carried_multipliers(tr, finer, report.multipliers),
                        progress, report.iterations)
        rounds.append(SolveRound(len(finer.times), tuple(late), again.status, again.iterations, again.seconds, fixes))
        if not again.converged:  # keep the converged motion; count the failed round's work
            say(f"refinement {len(rounds) - 1}: {again.status}; the motion of the last converged solve is kept")
            report = report.adding(again)
            break
        tr, report = finer, again.adding(report)
        checks = dense_check(tr, report.x)
    return tr, report, checks, rounds


def carried_multipliers(tr: Transcription, finer: Transcription,
                        multipliers: tuple[np.ndarray, np.ndarray] | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(λ_g, λ_x) of ``tr``'s solution laid onto the rows of its refinement ``finer``: each
    row keeps its multiplier (same term, label and time); the added nodes' rows start at 0."""
    if multipliers is None:
        return None
    lam_g, lam_x = multipliers
    old = {row: i for i, row in enumerate(tr.nlp()[3])}
    new = np.array([lam_g[old[row]] if row in old else 0.0 for row in finer.nlp()[3]])
    return new, lam_x
