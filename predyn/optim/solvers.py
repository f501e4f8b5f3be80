"""The NLP solvers: IPOPT and CasADi's SQP method through CasADi (SNOPT through Drake: :mod:`predyn.optim.snopt`).

Every solver gets the same NLP (x, f, g and their bounds) and reports its own status
word; ``converged`` is True only when that solver says it converged.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field, replace
from typing import Callable, TextIO

import casadi as ca
import numpy as np

from predyn.errors import InputError
from predyn.task.config import SolverOptions

CONVERGED = ("Solve_Succeeded",)  # IPOPT's and sqpmethod's word for converged (not "acceptable")
Progress = Callable[[int, float, float], None]  # iteration, objective, infeasibility


@dataclass
class SolverReport:
    x: np.ndarray
    converged: bool
    status: str  # the solver's own word
    iterations: int
    objective: float  # NLP (scaled) objective
    seconds: float
    multipliers: tuple[np.ndarray, np.ndarray] | None = None  # (λ_g, λ_x) where the solver gives them
    non_finite: bool = False  # the solver ended on non-finite values: x is then the point it started from
    timing: dict[str, float] = field(default_factory=dict)  # s by part (:func:`solve_timing`; SNOPT: "not_split")

    def adding(self, other: SolverReport) -> SolverReport:
        """This report (its x, status, multipliers) with ``other``'s iterations, seconds and timing added:
        the work of an earlier phase or of a failed round counted in."""
        timing = {k: self.timing.get(k, 0.0) + other.timing.get(k, 0.0) for k in {**self.timing, **other.timing}}
        return replace(self, iterations=self.iterations + other.iterations, seconds=self.seconds + other.seconds,
                       timing=timing)


# CasADi's timed functions of an NLP solver (its stats' t_wall_<name>) by part of the work
TIMED_PARTS = {"values": ("nlp_f", "nlp_g"), "first_derivatives": ("nlp_grad_f", "nlp_jac_g", "nlp_jac_fg"),
               "hessian": ("nlp_hess_l",)}


def solve_timing(stats: dict, seconds: float) -> dict[str, float]:
    """Seconds of one CasADi solve by part: the NLP's values (f, g), its first derivatives (∇f, ∂g/∂x),
    the Lagrangian's Hessian, and ``solver``: the rest of the ``seconds`` (wall), the solver's own
    work (IPOPT's KKT factorizations and solves, its line search, building the solver)."""
    parts = {name: sum(float(stats.get(f"t_wall_{k}", 0.0)) for k in keys) for name, keys in TIMED_PARTS.items()}
    parts["solver"] = max(seconds - sum(parts.values()), 0.0)
    return parts


def finite_report(report: SolverReport, problem: Problem) -> SolverReport:
    """A report whose x holds a NaN or infinity becomes a failed one on the problem's start
    point, with the objective there (motion files cannot hold such values; the status
    stays the solver's word)."""
    if np.all(np.isfinite(report.x)):
        return report
    x0 = np.asarray(problem.x0, dtype=float).copy()
    f0 = float(ca.Function("f", [problem.nlp["x"]], [problem.nlp["f"]])(x0))
    return replace(report, x=x0, objective=f0, converged=False, multipliers=None, non_finite=True)

# IPOPT options that restart an interior point close to where a previous solve stopped: the
# exact phase after the limited-memory start, and each refinement round. The barrier parameter
# restarts at 1e-4, not at IPOPT's last value (1e-5 at this tolerance): from 1e-5 the exact
# phase's long descent hugged the bounds (median dynamic solve 59 → 50 s over the default and
# nine variants), and the 0.200 m riser's second refinement round ended Infeasible_Problem_Detected
# (docs/experiments.md, "The warm restarts' barrier parameter")
WARM_START = {"warm_start_init_point": "yes", "mu_init": 1e-4, "warm_start_bound_push": 1e-9,
              "warm_start_mult_bound_push": 1e-9, "warm_start_slack_bound_push": 1e-9}


@dataclass
class Problem:
    """An NLP in CasADi form with its bounds."""

    nlp: dict
    x0: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    derivatives: dict[str, ca.Function] | None = None  # nlpsol's grad_f, jac_g, hess_lag; None: CasADi's AD
    # Python callbacks the derivatives call: CasADi does not keep them alive (predyn.optim.nlp_callbacks)
    keep_alive: tuple = ()


def infeasibility(g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray) -> float:
    """Largest violation of lbg ≤ g ≤ ubg (scaled units; 0 when there are no rows)."""
    return float(np.max(np.maximum(lbg - g, 0) + np.maximum(g - ubg, 0), initial=0.0))


class _IterationCallback(ca.Callback):
    """Called by CasADi's NLP solvers after each iteration: reports objective and infeasibility.

    Counting on from ``first`` > 0 (a warm restart), the restart's iteration 0 is the
    previous run's last iterate, already reported: it is skipped."""

    def __init__(self, nx: int, ng: int, lbg: np.ndarray, ubg: np.ndarray, report: Progress, first: int = 0) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.lbg, self.ubg, self.report = nx, ng, lbg, ubg, report
        self.iteration, self.skip = first, first > 0
        self.construct("progress", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        name = ca.nlpsol_out(i)
        if name == "f":
            return ca.Sparsity.scalar()
        if name in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if name in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        return ca.Sparsity(0, 0)

    def eval(self, arg):
        if self.skip:
            self.skip = False
            self.iteration += 1
            return [0]
        g = np.asarray(arg[ca.nlpsol_out().index("g")]).ravel()
        self.report(self.iteration, float(arg[ca.nlpsol_out().index("f")]), infeasibility(g, self.lbg, self.ubg))
        self.iteration += 1
        return [0]


def casadi_options(options: SolverOptions) -> dict:
    """nlpsol's options for IPOPT or sqpmethod: predyn's own settings, the task's
    ``solver.options`` over them."""
    if options.name == "ipopt":
        opts = {
            "ipopt.max_iter": options.max_iterations,
            "ipopt.tol": options.tolerance,
            "ipopt.constr_viol_tol": 1e-7,
            "ipopt.hessian_approximation": "limited-memory" if options.hessian != "exact" else "exact",
            "ipopt.max_wall_time": options.max_time_s,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            # the rows come scaled (each divided by its own scale): MUMPS's own scaling cost
            # 30 % of the KKT solve time at full size for nothing (README, Speed)
            "ipopt.mumps_scaling": 0,
            "ipopt.mumps_permuting_scaling": 0,
            # MUMPS's approximate minimum degree ordering: the automatic choice (AMF here) gave
            # the limited-memory phase's KKT matrix a factor of 3.5 M entries, AMD 1.0 M (its KKT
            # solves 4× faster), and the exact phase's KKT solves 24 % faster; the same optima,
            # paths equal to rounding until late iterations (docs/experiments.md, "MUMPS's ordering")
            "ipopt.mumps_pivot_order": 0,
            "print_time": False,
        }
        opts.update({f"ipopt.{k}": v for k, v in options.options.items()})
        return opts
    opts = {
        "max_iter": options.max_iterations,
        "tol_du": options.tolerance,
        "tol_pr": 1e-7,
        "hessian_approximation": "limited-memory" if options.hessian != "exact" else "exact",
        # OSQP (sparse, first-order): CasADi's own qrqp took minutes for the first QP of the
        # reduced stair problem (392 variables, ≈ 1300 rows); OSQP needs a convex QP, so an
        # exact (indefinite) Hessian is regularized
        "qpsol": "osqp",
        "qpsol_options": {"error_on_fail": False, "osqp": {"verbose": False}},
        "print_header": False,
        "print_iteration": False,
        "print_status": False,
        "print_time": False,
        "error_on_fail": False,
    }
    if options.hessian == "exact":
        opts["convexify_strategy"] = "regularize"
    opts.update(options.options)
    return opts


def solve_casadi(problem: Problem, options: SolverOptions, progress: Progress | None = None) -> SolverReport:
    """IPOPT or sqpmethod on the problem; the status is the solver's return status.

    IPOPT with an exact Hessian and ``start_iterations`` > 0 runs that many cheap
    limited-memory iterations first, then restarts warm (iterate and multipliers, the
    barrier parameter at :data:`WARM_START`'s unless ``options.options`` sets
    ``mu_init``) with the exact Hessian; the report adds both phases up and carries the
    last one's status.
    """
    if options.name == "ipopt" and options.hessian == "exact" and options.start_iterations > 0:
        return _two_phase(problem, options, progress)
    return _solve_once(problem, options, progress)


def _two_phase(problem: Problem, options: SolverOptions, progress: Progress | None) -> SolverReport:
    start = replace(options, hessian="limited-memory", max_iterations=options.start_iterations)
    first = _solve_once(problem, start, progress)
    if first.converged or first.non_finite:
        return first
    rest = replace(options, max_time_s=max(options.max_time_s - first.seconds, 1.0),
                   max_iterations=max(options.max_iterations - first.iterations, 1))
    second = resolve(replace(problem, x0=first.x), rest, first.multipliers, progress, first.iterations)
    return second.adding(first)


def resolve(problem: Problem, options: SolverOptions, multipliers: tuple[np.ndarray, np.ndarray] | None,
            progress: Progress | None = None, counted: int = 0) -> SolverReport:
    """The problem solved again from near a solution (``problem.x0``), without a
    limited-memory start. IPOPT given ``multipliers`` (λ_g, λ_x) restarts warm: those
    multipliers, a small barrier parameter, the iterate barely pushed off its bounds
    (:data:`WARM_START`). Other solvers, or none given: a plain solve from x0.
    ``counted`` iterations came before (the restart's iteration 0 is not reported again)."""
    options = replace(options, start_iterations=0)
    if options.name != "ipopt" or multipliers is None:
        return solve(problem, options, counting_from(progress, counted))
    warm = replace(options, options={**WARM_START, **options.options})
    return _solve_once(problem, warm, progress, multipliers, counted)


def _derivative_options(name: str, derivatives: dict[str, ca.Function]) -> dict[str, ca.Function]:
    """The derivative functions as ``name`` takes them: IPOPT's grad_f, jac_g, hess_lag (upper
    triangle); sqpmethod's jac_fg (f, ∇f, g, ∂g/∂x in one) and hess_lag (whole, symmetric)."""
    if name == "ipopt":
        return dict(derivatives)
    grad_f, jac_g, hess = derivatives["grad_f"], derivatives["jac_g"], derivatives["hess_lag"]
    x, p = ca.MX.sym("x", grad_f.sparsity_in(0)), ca.MX.sym("p", grad_f.sparsity_in(1))
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", hess.sparsity_in(3))
    jac_fg = ca.Function("jac_fg", [x, p], [*grad_f(x, p), *jac_g(x, p)], ["x", "p"], ["f", "grad_f_x", "g", "jac_g_x"])
    whole = ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.triu2symm(hess(x, p, lam_f, lam_g))],
                        ["x", "p", "lam_f", "lam_g"], ["hess_gamma_x_x"])
    return {"jac_fg": jac_fg, "hess_lag": whole}


# With the inertia correction started from the last shift, the shift a successful iteration leaves
# is divided by 10 for the next one (IPOPT's perturb_dec_fact; its own 1/3 kept the shift large
# where the Hessian no longer needed it: the default case 234 iterations against 201 with 0.1,
# docs/experiments.md, "IPOPT's inertia correction started from the last shift")
LAST_SHIFT_DECREASE = 0.1


def with_idle_variable(problem: Problem) -> Problem:
    """The problem with one more variable, last, free and in no function: (n + 1,) x; IPOPT solves
    it when ``solver.inertia_start = "last"``.

    IPOPT's inertia correction factorizes its KKT matrix with no Hessian shift δ_w first at
    every iteration, and only after that fails (in most iterations of this nonconvex problem)
    a shift from the last one; a variable in no function and without bounds makes that first
    matrix singular, so after three iterations IPOPT's degeneracy test calls the Hessian
    degenerate and from then on starts each iteration from the last iteration's shift times
    ``perturb_dec_fact`` (Wächter & Biegler 2006, §3.1; IPOPT's ``PDPerturbationHandler``):
    one factorization an iteration saved where δ_w = 0 would fail.
    The idle variable's step is 0 (its rows of the KKT system are δ_w Δx = 0)."""
    n = problem.x0.size
    x = ca.MX.sym("x", n + 1)
    head = x[:n]
    outs = [problem.nlp["f"]] + ([problem.nlp["g"]] if "g" in problem.nlp else [])
    values = ca.Function("nlp", [problem.nlp["x"]], outs)(head)
    nlp = {"x": x, "f": values[0], **({"g": values[1]} if "g" in problem.nlp else {})}
    derivatives = None
    if problem.derivatives is not None:
        d = problem.derivatives
        p = ca.MX.sym("p", d["grad_f"].sparsity_in(1))
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", d["hess_lag"].sparsity_in(3))
        f, grad = d["grad_f"](head, p)
        g, jac = d["jac_g"](head, p)
        hess = d["hess_lag"](head, p, lam_f, lam_g)
        derivatives = {
            "grad_f": ca.Function("grad_f", [x, p], [f, ca.vertcat(grad, 0)], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("jac_g", [x, p], [g, ca.horzcat(jac, ca.MX(jac.size1(), 1))], ["x", "p"],
                                 ["g", "jac_g_x"]),
            "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.diagcat(hess, ca.MX(1, 1))],
                                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
        }
    return Problem(nlp, np.append(problem.x0, 0.0), np.append(problem.lbx, -np.inf), np.append(problem.ubx, np.inf),
                   problem.lbg, problem.ubg, derivatives, keep_alive=(problem.derivatives, problem.keep_alive))


def _solve_once(problem: Problem, options: SolverOptions, progress: Progress | None,
                multipliers: tuple[np.ndarray, np.ndarray] | None = None, counted: int = 0) -> SolverReport:
    if options.inertia_start == "last" and options.name == "ipopt" and options.hessian == "exact":
        options = replace(options, options={"perturb_dec_fact": LAST_SHIFT_DECREASE, **options.options})
        idle = with_idle_variable(problem)
        lam = None if multipliers is None else (multipliers[0], np.append(multipliers[1], 0.0))
        report = _solve_given(idle, options, progress, lam, counted)  # non-finite: already on idle's x0
        n = problem.x0.size
        return replace(report, x=report.x[:n], multipliers=None if report.multipliers is None else
                       (report.multipliers[0], report.multipliers[1][:n]))
    return _solve_given(problem, options, progress, multipliers, counted)


def _solve_given(problem: Problem, options: SolverOptions, progress: Progress | None,
                 multipliers: tuple[np.ndarray, np.ndarray] | None = None, counted: int = 0) -> SolverReport:
    opts = casadi_options(options)
    if problem.derivatives is not None:
        opts.update(_derivative_options(options.name, problem.derivatives))
    callback = None
    if progress is not None:
        callback = _IterationCallback(problem.x0.size, problem.lbg.size, problem.lbg, problem.ubg, progress, counted)
        opts["iteration_callback"] = callback
    try:
        solver = ca.nlpsol("predyn", options.name, problem.nlp, opts)
    except RuntimeError as exc:
        raise InputError("solver.options", "", f"{options.name} rejected an option: {str(exc).splitlines()[-1]}") from None
    args = {"x0": problem.x0, "lbx": problem.lbx, "ubx": problem.ubx, "lbg": problem.lbg, "ubg": problem.ubg}
    if multipliers is not None:
        args.update(lam_g0=multipliers[0], lam_x0=multipliers[1])
    start = time.perf_counter()
    result = solver(**args)
    seconds = time.perf_counter() - start
    try:
        stats = solver.stats()
    except RuntimeError:  # sqpmethod with some user options ends without a status word
        stats = {}
    status = str(stats.get("return_status", "unknown"))
    converged = bool(stats.get("success", False)) and status in CONVERGED
    lam = (np.asarray(result["lam_g"]).ravel(), np.asarray(result["lam_x"]).ravel())
    return finite_report(SolverReport(np.asarray(result["x"]).ravel(), converged, status, int(stats.get("iter_count", 0)),
                                      float(result["f"]), seconds, lam, timing=solve_timing(stats, seconds)), problem)


def solve(problem: Problem, options: SolverOptions, progress: Progress | None = None) -> SolverReport:
    """The problem solved by ``options.name``'s solver."""
    if options.name == "snopt":
        from predyn.optim.snopt import solve_snopt  # Drake is an optional extra: imported on use

        return solve_snopt(problem, options, progress)
    return solve_casadi(problem, options, progress)


def solve_from_start(problem: Problem, options: SolverOptions, progress: Progress | None = None,
                     multipliers: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[SolverReport | None, SolverReport]:
    """(the start's report, or None, and ``options.name``'s): with ``start_from = "ipopt"``
    IPOPT solves the problem from ``problem.x0`` first (predyn's own IPOPT settings, the
    task's limits; ``options.options`` are the other solver's), and ``options.name``'s solver
    starts from where IPOPT ended, within the time left. Given an earlier solution's
    ``multipliers`` (λ_g, λ_x), the first solve restarts warm from them (:func:`resolve`)."""
    def first_solve(opts: SolverOptions) -> SolverReport:
        return solve(problem, opts, progress) if multipliers is None else resolve(problem, opts, multipliers, progress)

    if options.start_from != "ipopt":
        return None, first_solve(options)
    start = first_solve(replace(options, name="ipopt", options={}, start_from="first_guess"))
    left = max(options.max_time_s - start.seconds, 1.0)
    final = solve(replace(problem, x0=start.x), replace(options, max_time_s=left),
                  counting_from(progress, start.iterations))
    return start, final


def counting_from(progress: Progress | None, done: int) -> Progress | None:
    """``progress`` with iteration numbers continued after ``done`` earlier ones."""
    if progress is None:
        return None
    return lambda iteration, objective, infeasibility: progress(done + iteration, objective, infeasibility)


def live_line(stream: TextIO | None = None, every: int = 25) -> Progress:
    """A progress reporter on ``stream`` (default: the standard error at the call): on a
    terminal it rewrites one line; into a file or pipe it writes a line every ``every``
    iterations (a log stays readable). Each line ends with the seconds since the reporter
    was made."""
    stream = sys.stderr if stream is None else stream
    terminal = stream.isatty()
    start = time.perf_counter()

    def report(iteration: int, objective: float, infeasibility: float) -> None:
        text = (f"  iter {iteration:5d}  objective {objective:11.5e}  infeasibility {infeasibility:9.2e}"
                f"  {time.perf_counter() - start:7.1f} s")
        if terminal:
            stream.write("\r" + text)
        elif iteration % every == 0:
            stream.write(text + "\n")
        else:
            return
        stream.flush()

    return report
