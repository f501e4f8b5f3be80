"""SNOPT, the seed's solver, through Drake's ``MathematicalProgram`` (the optional
``snopt`` extra): fed the same NLP and the same exact first derivatives as IPOPT, with the
constraint Jacobian's sparsity declared; SNOPT builds its own quasi-Newton Hessian.
"""

from __future__ import annotations

import re
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from predyn.errors import InputError
from predyn.optim.solvers import Problem, Progress, SolverReport, finite_report, infeasibility
from predyn.task.config import SolverOptions


# predyn's own SNOPT settings (a task's ``solver.options`` override them). From the first guess,
# SNOPT's defaults stopped the reduced default case after 2 major iterations at its total
# minor-iteration limit ("info 31": its first QP alone took ≈ 5000 minor iterations); and 686
# variables afford the full-memory quasi-Newton Hessian, with which SNOPT converged from IPOPT's
# solution of the full-size default in 21 major iterations (docs/experiments.md, "SNOPT on the
# default case")
SNOPT_SETTINGS = {
    "Hessian full memory": 1,
    "Iterations limit": 10_000_000,  # minor iterations in all: the major limit and the time limit bound the work
    "Minor iterations limit": 20_000,  # in one QP subproblem
}


def _import_drake():
    """``pydrake.solvers``, or the message that says how to install it (exit code 2)."""
    try:
        import pydrake.solvers as drake
    except ImportError:
        raise InputError("solver.name", "", "'snopt' needs Drake: install the optional extra "
                         "(uv sync --extra snopt, or pip install 'predyn[snopt]')") from None
    return drake


def drake_program(problem: Problem) -> tuple[object, np.ndarray, ca.Function, ca.Function]:
    """(Drake MathematicalProgram, its variables x, f_fun: x → (f, ∇f), g_fun: x → (g, ∂g/∂x))
    of the NLP, with the same derivative functions IPOPT gets and the Jacobian's sparsity
    pattern declared (SNOPT factorizes its nonzeros only)."""
    drake = _import_drake()
    from pydrake.autodiffutils import ExtractGradient, ExtractValue, InitializeAutoDiff
    x_sym = problem.nlp["x"]
    if problem.derivatives is not None:
        f_fun = ca.Function("f", [x_sym], problem.derivatives["grad_f"](x_sym, ca.MX(0, 1)))
        g_fun = ca.Function("g", [x_sym], problem.derivatives["jac_g"](x_sym, ca.MX(0, 1)))
    else:
        f_fun = ca.Function("f", [x_sym], [problem.nlp["f"], ca.gradient(problem.nlp["f"], x_sym)])
        g_fun = ca.Function("g", [x_sym], [problem.nlp["g"], ca.jacobian(problem.nlp["g"], x_sym)])

    seed = np.eye(problem.x0.size)  # what SNOPT differentiates by: x itself

    def chain(values: np.ndarray, jac: np.ndarray, x_ad: np.ndarray) -> np.ndarray:
        """Values with their derivatives w.r.t. what x_ad is differentiated by (for SNOPT: x
        itself, an identity the product is skipped for)."""
        dx = ExtractGradient(x_ad)
        identity = dx.shape == seed.shape and np.array_equal(dx, seed)
        return InitializeAutoDiff(values.reshape(-1, 1), jac if identity else jac @ dx).reshape(-1)

    def cost(x_ad):
        f, grad = f_fun(ExtractValue(x_ad).ravel())
        return chain(np.array([float(f)]), np.asarray(grad).reshape(1, -1), x_ad)[0]

    def constraint(x_ad):
        g, jac = g_fun(ExtractValue(x_ad).ravel())
        return chain(np.asarray(g).ravel(), np.asarray(ca.densify(jac)), x_ad)

    prog = drake.MathematicalProgram()
    x = prog.NewContinuousVariables(problem.x0.size, "x")
    prog.AddCost(cost, vars=x)
    binding = prog.AddConstraint(constraint, problem.lbg, problem.ubg, vars=x)
    rows, cols = g_fun.sparsity_out(1).get_triplet()
    binding.evaluator().SetGradientSparsityPattern(list(zip(rows, cols)))
    prog.AddBoundingBoxConstraint(problem.lbx, problem.ubx, x)
    prog.SetInitialGuess(x, problem.x0)
    return prog, x, f_fun, g_fun


def solve_snopt(problem: Problem, options: SolverOptions, progress: Progress | None = None) -> SolverReport:
    """SNOPT (the seed's solver) through Drake's MathematicalProgram, fed CasADi's exact derivatives."""
    drake = _import_drake()
    prog, x, f_fun, g_fun = drake_program(problem)
    solver = drake.SnoptSolver()
    if not solver.available():
        raise InputError("solver.name", "", "this Drake build has no SNOPT")
    drake_opts = drake.SolverOptions()
    drake_opts.SetOption(solver.solver_id(), "Major iterations limit", options.max_iterations)
    drake_opts.SetOption(solver.solver_id(), "Major optimality tolerance", options.tolerance)
    drake_opts.SetOption(solver.solver_id(), "Major feasibility tolerance", 1e-7)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "snopt.out"  # SNOPT's own print file: where its iteration count is
        drake_opts.SetOption(drake.CommonSolverOption.kPrintFileName, str(log))
        drake_opts.SetOption(solver.solver_id(), "Time limit", float(options.max_time_s))
        for key, value in {**SNOPT_SETTINGS, **options.options}.items():
            drake_opts.SetOption(solver.solver_id(), key, value)
        start = time.perf_counter()
        result = solver.Solve(prog, problem.x0, drake_opts)
        seconds = time.perf_counter() - start
        text = log.read_text(errors="replace") if log.exists() else ""
    info = int(result.get_solver_details().info)
    majors = re.findall(r"No\. of major iterations\s+(\d+)", text)
    iterations = int(majors[-1]) if majors else 0
    x_opt = np.asarray(result.GetSolution(x))
    objective = float(f_fun(x_opt)[0])
    if progress is not None:  # SNOPT gives no per-iteration hook through Drake: one line at the end
        progress(iterations, objective, infeasibility(np.asarray(g_fun(x_opt)[0]).ravel(), problem.lbg, problem.ubg))
    # SNOPT info 1: optimality conditions satisfied (the only "converged")
    # Drake calls predyn's functions inside SNOPT's own work: the time is not split by part
    return finite_report(SolverReport(x_opt, info == 1, f"SNOPT info {info}", iterations, objective, seconds,
                                      timing={"not_split": seconds}), problem)
