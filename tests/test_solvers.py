"""The solver layer on a small NLP: statuses are the solver's own, the two-phase IPOPT
(limited-memory start, warm exact restart) adds up its phases honestly, and SNOPT (Drake)
says what it says."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from predyn.optim import solvers
from predyn.optim.solvers import WARM_START, Problem, resolve, solve, solve_casadi
from predyn.task.config import SolverOptions


def _rosenbrock_on_a_disc() -> Problem:
    x = ca.MX.sym("x", 2)
    nlp = {"x": x, "f": (1 - x[0]) ** 2 + 100 * (x[1] - x[0] ** 2) ** 2, "g": x[0] ** 2 + x[1] ** 2}
    return Problem(nlp, np.array([-1.2, 1.0]), np.full(2, -5.0), np.full(2, 5.0), np.array([-np.inf]), np.array([1.5]))


def _options(**kw) -> SolverOptions:
    base = dict(name="ipopt", max_iterations=200, tolerance=1e-8, hessian="exact", max_time_s=60.0,
                options={}, start_iterations=0)
    base.update(kw)
    return SolverOptions(**base)


def test_two_phase_counts_both_phases_and_reports_the_last_status():
    seen: list[int] = []
    report = solve_casadi(_rosenbrock_on_a_disc(), _options(start_iterations=4),
                          lambda it, f, inf: seen.append(it))
    assert report.converged and report.status == "Solve_Succeeded"
    assert report.iterations > 4
    assert seen == list(range(report.iterations + 1))  # one running count over both phases, each iterate once
    assert abs(report.x @ report.x - 1.5) < 1e-7  # the disc excludes (1, 1): the optimum is on its edge
    # the seconds by part of both phases add up to their seconds; only the exact phase has Hessians
    assert sum(report.timing.values()) == pytest.approx(report.seconds, rel=1e-9)
    assert report.timing["hessian"] > 0 and report.timing["first_derivatives"] > 0
    limited = solve_casadi(_rosenbrock_on_a_disc(), _options(hessian="limited-memory"))
    assert limited.timing["hessian"] == 0 and sum(limited.timing.values()) == pytest.approx(limited.seconds)


def test_the_exact_phase_restarts_at_the_warm_start_barrier_value_unless_the_task_sets_one(monkeypatch):
    started: list[dict] = []
    real = solvers._solve_once

    def recording(problem, options, *args, **kw):
        started.append(dict(options.options))
        return real(problem, options, *args, **kw)

    monkeypatch.setattr(solvers, "_solve_once", recording)
    for given, expected in (({}, WARM_START["mu_init"]), ({"mu_init": 0.01}, 0.01)):
        started.clear()
        assert solve_casadi(_rosenbrock_on_a_disc(), _options(start_iterations=4, options=given)).converged
        assert [s.get("mu_init") for s in started] == [given.get("mu_init"), expected]


@pytest.mark.parametrize("given, used", [({}, 0), ({"mumps_pivot_order": 2}, 2)])
def test_mumps_orders_by_approximate_minimum_degree_unless_the_task_says_otherwise(tmp_path, given, used):
    log = tmp_path / "ipopt.log"  # IPOPT's own account of the ordering MUMPS used
    options = {"output_file": str(log), "file_print_level": 7, **given}
    assert solve_casadi(_rosenbrock_on_a_disc(), _options(options=options)).converged
    assert f"MUMPS used permuting_scaling 0 and pivot_order {used}." in log.read_text()


def test_an_iteration_limit_is_not_reported_as_convergence():
    report = solve_casadi(_rosenbrock_on_a_disc(), _options(hessian="limited-memory", max_iterations=3))
    assert not report.converged and report.status == "Maximum_Iterations_Exceeded"


def test_a_warm_restart_from_the_solution_takes_a_few_iterations_and_counts_on():
    problem = _rosenbrock_on_a_disc()
    cold = solve_casadi(problem, _options())
    assert cold.converged and cold.iterations > 10
    near = Problem(problem.nlp, cold.x + 1e-4, problem.lbx, problem.ubx, problem.lbg, problem.ubg)
    seen: list[int] = []
    warm = resolve(near, _options(start_iterations=10), cold.multipliers, lambda it, f, inf: seen.append(it), 40)
    assert warm.converged and warm.iterations <= 5 and np.allclose(warm.x, cold.x, atol=1e-6)
    assert seen == list(range(41, 41 + warm.iterations))  # iteration 0 is the solution already reported


def test_a_restart_without_multipliers_or_with_another_solver_is_a_plain_solve():
    problem = _rosenbrock_on_a_disc()
    sqp = _options(name="sqpmethod", hessian="limited-memory")
    for options, multipliers in ((_options(), None), (sqp, (np.zeros(1), np.zeros(2)))):
        seen: list[int] = []
        report = resolve(problem, options, multipliers, lambda it, f, inf: seen.append(it), 40)
        # sqpmethod stops about at its primal tolerance of 1e-7
        assert report.converged and abs(report.x @ report.x - 1.5) < 1e-6
        assert seen[0] == 40  # counting on from the earlier iterations


def _with_derivatives() -> Problem:
    """A quadratic with its optimum (1.2, 2.06) on a bound of x0 and on the constraint; its
    derivatives given as nlpsol options, as the stair NLP's are."""
    x = ca.MX.sym("x", 2)
    f, g = 1e3 * (x[0] - 1) ** 2 + 1e-3 * (x[1] - 3) ** 2, x[0] ** 2 + x[1]
    p, lam_f, lam_g = ca.MX.sym("p", 0), ca.MX.sym("lam_f"), ca.MX.sym("lam_g")
    derivatives = {
        "grad_f": ca.Function("grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.triu(ca.hessian(lam_f * f + lam_g * g, x)[0])],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
    return Problem({"x": x, "f": f, "g": g}, np.array([2.0, 0.0]), np.array([1.2, -10.0]), np.full(2, 10.0),
                   np.array([-np.inf]), np.array([3.5]), derivatives)


def _rosenbrock_chain(n: int = 12) -> Problem:
    """A nonconvex chain with its derivatives as nlpsol options: its exact Hessian is indefinite
    at the start, so IPOPT's inertia correction shifts it in the first iterations."""
    x = ca.MX.sym("x", n)
    f = sum((1 - x[i]) ** 2 + 10 * (x[i + 1] - x[i] ** 2) ** 2 for i in range(n - 1))
    g = ca.vertcat(*[x[i] ** 2 + x[i + 1] ** 2 for i in range(n - 1)])
    p, lam_f, lam_g = ca.MX.sym("p", 0), ca.MX.sym("lam_f"), ca.MX.sym("lam_g", n - 1)
    derivatives = {
        "grad_f": ca.Function("grad_f", [x, p], [f, ca.gradient(f, x)], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, p], [g, ca.jacobian(g, x)], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g],
                                [ca.triu(ca.hessian(lam_f * f + ca.dot(lam_g, g), x)[0])],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
    x0 = np.array([-1.2 if i % 2 == 0 else 1.0 for i in range(n)])
    return Problem({"x": x, "f": f, "g": g}, x0, np.full(n, -5.0), np.full(n, 5.0), np.zeros(n - 1),
                   np.full(n - 1, 3.0), derivatives)


def _shifts(log: Path) -> list[str]:
    """IPOPT's lg(rg) column, one entry an iteration ("-": no Hessian shift)."""
    rows = [line.split() for line in log.read_text().splitlines()]
    return [r[6] for r in rows if len(r) >= 10 and r[0].rstrip("r").isdigit()]


def test_inertia_start_last_carries_an_idle_variable_so_each_iteration_starts_from_the_last_shift(tmp_path):
    """``inertia_start = "last"``: the same optimum as IPOPT's own "zero" and the caller's variables
    only; in IPOPT's log every iteration is shifted (none tries δ_w = 0 first), where IPOPT's own
    start has iterations without a shift."""
    problem = _rosenbrock_chain()
    logs = {name: tmp_path / f"{name}.log" for name in ("last", "zero")}
    opts = {name: _options(inertia_start=name, options={"output_file": str(log), "file_print_level": 5})
            for name, log in logs.items()}
    idle = solve_casadi(problem, opts["last"])
    plain = solve_casadi(problem, opts["zero"])
    assert idle.converged and plain.converged
    assert idle.x.shape == plain.x.shape == (12,) and idle.multipliers[1].shape == (12,)
    np.testing.assert_allclose(idle.x, plain.x, atol=1e-6)
    shifted, unshifted = _shifts(logs["last"]), _shifts(logs["zero"])
    assert len(shifted) == idle.iterations + 1 and "-" not in shifted[1:]
    assert unshifted.count("-") > 3
    padded = solvers.with_idle_variable(problem)
    x = np.append(problem.x0, 7.0)  # the idle variable enters nothing
    f, grad = padded.derivatives["grad_f"](x, [])
    _, jac = padded.derivatives["jac_g"](x, [])
    hess = padded.derivatives["hess_lag"](x, [], 1.0, np.ones(11))
    assert float(f) == pytest.approx(float(problem.derivatives["grad_f"](problem.x0, [])[0]))
    assert float(grad[-1]) == 0 and jac[:, -1].nnz() == 0 and hess[:, -1].nnz() == 0 and hess[-1, :].nnz() == 0


def test_sqpmethod_takes_the_derivatives_ipopt_takes():
    """The NLP's derivative functions (IPOPT's grad_f, jac_g, hess_lag) reach sqpmethod as
    its jac_fg and hess_lag: it used to reject them as unknown options."""
    report = solve(_with_derivatives(), _options(name="sqpmethod"))
    assert report.converged and report.status == "Solve_Succeeded"
    np.testing.assert_allclose(report.x, [1.2, 2.06], atol=1e-6)


def test_a_solver_that_ends_on_nan_fails_on_its_start_point():
    """sqpmethod with the ipqp QP solver on doubled equality rows ends on NaN: the report
    says failed, keeps the solver's status, and holds the start point and its objective."""
    x = ca.MX.sym("x", 2)
    nlp = {"x": x, "f": ca.sumsqr(x), "g": ca.vertcat(x[0] + x[1], x[0] + x[1])}
    problem = Problem(nlp, np.array([3.0, -1.0]), np.full(2, -5.0), np.full(2, 5.0), np.ones(2), np.ones(2))
    qp = {"qpsol": "ipqp", "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False}}
    report = solve(problem, _options(name="sqpmethod", hessian="limited-memory", options=qp))
    assert report.non_finite and not report.converged and report.multipliers is None
    assert report.status == "Non_Regular_Sensitivities"  # sqpmethod's own word
    np.testing.assert_array_equal(report.x, [3.0, -1.0])
    assert report.objective == 10.0


def test_snopt_reports_its_own_status_and_major_iterations():
    pytest.importorskip("pydrake.solvers", reason="SNOPT comes with the optional extra 'snopt' (Drake)")
    seen: list[tuple] = []
    report = solve(_rosenbrock_on_a_disc(), _options(name="snopt"), lambda *a: seen.append(a))
    assert report.converged and report.status == "SNOPT info 1"
    assert report.iterations > 5 and seen[-1][0] == report.iterations
    assert abs(report.x @ report.x - 1.5) < 1e-7
    limited = solve(_rosenbrock_on_a_disc(), _options(name="snopt", max_iterations=2))
    assert not limited.converged and limited.status == "SNOPT info 32" and limited.iterations == 2


def test_snopt_started_from_ipopt_takes_ipopts_solution_and_counts_on_from_it(monkeypatch):
    pytest.importorskip("pydrake.solvers", reason="SNOPT comes with the optional extra 'snopt' (Drake)")
    starts: list[tuple[str, np.ndarray, dict]] = []
    real = solvers.solve

    def recording(problem, options, progress=None):
        starts.append((options.name, problem.x0.copy(), dict(options.options)))
        return real(problem, options, progress)

    monkeypatch.setattr(solvers, "solve", recording)
    seen: list[int] = []
    problem = _rosenbrock_on_a_disc()
    start, final = solvers.solve_from_start(problem, _options(name="snopt", start_from="ipopt",
                                                               options={"Major print level": 1}),
                                            lambda it, f, inf: seen.append(it))
    assert [name for name, _, _ in starts] == ["ipopt", "snopt"]
    assert starts[0][2] == {} and starts[1][2] == {"Major print level": 1}  # SNOPT's options go to SNOPT only
    np.testing.assert_array_equal(starts[0][1], problem.x0)
    np.testing.assert_array_equal(starts[1][1], start.x)  # SNOPT starts where IPOPT ended
    assert start.status == "Solve_Succeeded" and final.status == "SNOPT info 1"
    assert seen[-1] == start.iterations + final.iterations  # one running count over both solvers
    assert abs(final.x @ final.x - 1.5) < 1e-7
    assert solvers.solve_from_start(problem, _options(name="snopt"))[0] is None  # the first guess: SNOPT alone


def test_snopt_started_from_ipopt_with_earlier_multipliers_restarts_ipopt_warm(monkeypatch):
    pytest.importorskip("pydrake.solvers", reason="SNOPT comes with the optional extra 'snopt' (Drake)")
    earlier = solve(_rosenbrock_on_a_disc(), _options())
    warm_starts: list[str] = []
    real = solvers._solve_once

    def recording(problem, options, progress=None, multipliers=None, counted=0):
        if multipliers is not None:
            warm_starts.append(options.name)
        return real(problem, options, progress, multipliers, counted)

    monkeypatch.setattr(solvers, "_solve_once", recording)
    problem = replace(_rosenbrock_on_a_disc(), x0=earlier.x)
    start, final = solvers.solve_from_start(problem, _options(name="snopt", start_from="ipopt"),
                                            multipliers=earlier.multipliers)
    assert warm_starts == ["ipopt"]  # IPOPT restarts from the earlier multipliers, SNOPT from IPOPT's x
    assert start.status == "Solve_Succeeded" and start.iterations < earlier.iterations
    assert final.status == "SNOPT info 1" and abs(final.x @ final.x - 1.5) < 1e-7


def _chain_of_discs(n: int = 6) -> Problem:
    """Σ (x_i − 1)² with each neighbouring pair on a disc: a sparse (banded) Jacobian."""
    x = ca.MX.sym("x", n)
    g = ca.vertcat(*[x[i] ** 2 + x[i + 1] ** 2 for i in range(n - 1)])
    nlp = {"x": x, "f": ca.sumsqr(x - 1), "g": g}
    return Problem(nlp, np.zeros(n), np.full(n, -5.0), np.full(n, 5.0), np.full(n - 1, -np.inf), np.full(n - 1, 1.0))


def test_snopt_is_given_the_jacobians_sparsity_and_solves_with_it():
    pytest.importorskip("pydrake.solvers", reason="SNOPT comes with the optional extra 'snopt' (Drake)")
    from predyn.optim.snopt import drake_program
    problem = _chain_of_discs()
    prog, *_ = drake_program(problem)
    (binding,) = prog.generic_constraints()
    pattern = sorted(binding.evaluator().gradient_sparsity_pattern())
    assert pattern == sorted((i, j) for i in range(5) for j in (i, i + 1))  # 10 of 30 entries
    report = solve(problem, _options(name="snopt"))
    assert report.converged and report.status == "SNOPT info 1"
    np.testing.assert_allclose(report.x, np.sqrt(0.5), atol=1e-6)  # every pair on its circle, equal by symmetry


@pytest.mark.parametrize("given, expected", [(None, "4"), ("30", "30")])
def test_importing_predyn_lets_openblas_threads_sleep_unless_the_user_chose(given, expected):
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_THREAD_TIMEOUT"}
    if given is not None:
        env["OPENBLAS_THREAD_TIMEOUT"] = given
    out = subprocess.run([sys.executable, "-c", "import predyn, os; print(os.environ['OPENBLAS_THREAD_TIMEOUT'])"],
                         env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == expected
