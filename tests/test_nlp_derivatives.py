"""The NLP's exact derivatives, as the solver gets them (node by node, :mod:`predyn.optim.derivatives`),
against central finite differences (reduced size): the dynamic problem, and the first
guess's kinematic one with its pull toward a reference posture (a node parameter)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from predyn.optim.guess import rough_posture
from predyn.optim.plan import StepPlan
from predyn.optim.transcription import Transcription
from predyn.study import task_model
from predyn.task.config import Discretization, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"
H = 1e-6


HUMAN_JOINTS = Path(__file__).resolve().parents[1] / "examples" / "human_joints.toml"


@pytest.fixture(scope="module", params=["dynamic", "kinematic", "human joints"])
def setup(request):
    """Human joints: passive moments, strength surfaces as the torque limits and the effort over
    strength, whose residuals curve in the torques (the outer part of each node Hessian)."""
    task = read_task(HUMAN_JOINTS if request.param == "human joints" else EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(control_points=6, nodes=5, check_factor=4, double_support_nodes=2, refine=0), objective=dataclasses.replace(task.objective, smoothness=1e-4))
    rng = np.random.default_rng(5)
    model = task_model(task)
    rough = Transcription.decision_vector(rough_posture(StepPlan(model, task), 6))
    if request.param != "kinematic":
        tr = Transcription(model, task, dynamic=True)
    else:  # the reference differs from the evaluation point, so the pull is not at its minimum
        tr = Transcription(model, task, dynamic=False, reference=rough + rng.normal(0, 0.05, rough.size))
    nlp, lbg, _, _ = tr.nlp()
    x0 = rough + rng.normal(0, 0.02, tr.n_x)
    return tr, nlp, tr.derivatives(), x0, rng


def test_objective_gradient_and_constraint_jacobian_match_finite_differences(setup):
    tr, nlp, d, x0, rng = setup
    f = ca.Function("f", [nlp["x"]], [nlp["f"], nlp["g"]])
    f0, grad = (np.asarray(v).ravel() for v in d["grad_f"](x0, []))
    g0, jac = d["jac_g"](x0, [])
    jac = np.asarray(ca.densify(jac))
    assert np.allclose(f0, np.asarray(f(x0)[0]).ravel(), rtol=1e-12)
    assert np.allclose(np.asarray(g0).ravel(), np.asarray(f(x0)[1]).ravel(), rtol=1e-12, atol=1e-12)
    for j in rng.choice(tr.n_x, 40, replace=False):
        e = np.zeros(tr.n_x)
        e[j] = H
        fp, gp = (np.asarray(v).ravel() for v in f(x0 + e))
        fm, gm = (np.asarray(v).ravel() for v in f(x0 - e))
        assert abs((fp - fm)[0] / (2 * H) - grad[j]) <= 1e-5 * max(1.0, abs(grad[j]))
        fd = (gp - gm) / (2 * H)
        assert np.max(np.abs(fd - jac[:, j]) / np.maximum(1.0, np.abs(jac[:, j]))) <= 1e-5


def test_lagrangian_hessian_matches_finite_differences_of_its_gradient(setup):
    tr, nlp, d, x0, rng = setup
    n_g = nlp["g"].numel()
    lam_f, lam_g = 0.7, rng.normal(size=n_g)

    def grad_lagrangian(x):
        grad = np.asarray(d["grad_f"](x, [])[1]).ravel()
        jac = np.asarray(ca.densify(d["jac_g"](x, [])[1]))
        return lam_f * grad + jac.T @ lam_g

    upper = np.asarray(ca.densify(d["hess_lag"](x0, [], lam_f, lam_g)))
    assert np.allclose(upper, np.triu(upper))
    hess = upper + upper.T - np.diag(np.diag(upper))
    for j in rng.choice(tr.n_x, 25, replace=False):
        e = np.zeros(tr.n_x)
        e[j] = H
        fd = (grad_lagrangian(x0 + e) - grad_lagrangian(x0 - e)) / (2 * H)
        assert np.max(np.abs(fd - hess[:, j]) / np.maximum(1.0, np.abs(hess[:, j]))) <= 1e-4


def test_each_callback_answers_for_the_point_it_is_given_whatever_was_evaluated_before(setup):
    """The node derivatives are kept for the last point only: a call at another point recomputes."""
    tr, nlp, d, x0, rng = setup
    x1 = x0 + rng.normal(0, 0.01, tr.n_x)
    lam = rng.normal(size=nlp["g"].numel())
    fresh = [np.asarray(ca.densify(v)) for v in (*d["grad_f"](x1, []), *d["jac_g"](x1, []), d["hess_lag"](x1, [], 0.7, lam))]
    d["jac_g"](x0, [])  # the cache now holds x0
    after = [np.asarray(ca.densify(v)) for v in (d["hess_lag"](x1, [], 0.7, lam), *d["jac_g"](x1, []), *d["grad_f"](x1, []))]
    for a, b in zip(fresh, [after[3], after[4], after[1], after[2], after[0]]):
        assert np.array_equal(a, b)
    assert not np.array_equal(np.asarray(d["jac_g"](x0, [])[0]), fresh[2])


def test_the_penalty_problem_keeps_the_callbacks_it_calls_alive(setup):
    """The first guess's penalty problem calls the node callbacks from its own MX functions;
    CasADi does not keep Python callbacks alive, the Problem does."""
    import gc

    from predyn.optim.guess import penalty_problem
    from predyn.optim.solvers import Problem

    tr, nlp, d, x0, rng = setup
    lbg, ubg = tr.nlp()[1:3]
    penalty = penalty_problem(Problem(nlp, x0, -np.inf * np.ones(tr.n_x), np.inf * np.ones(tr.n_x), lbg, ubg,
                                      tr.derivatives()))
    gc.collect()
    f, grad = penalty.derivatives["grad_f"](x0, [])
    assert np.isfinite(float(f)) and np.all(np.isfinite(np.asarray(grad)))
