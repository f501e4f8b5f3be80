"""The NLP's exact first derivatives against central finite differences (reduced size)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np

from predyn.model.io import load_model
from predyn.optim.guess import rough_posture
from predyn.optim.transcription import Transcription
from predyn.task.config import Discretization, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "stair_climb.toml"


def test_objective_gradient_and_constraint_jacobian_match_finite_differences():
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(6, 5, 4))
    tr = Transcription(load_model(), task, dynamic=True)
    nlp, _, _, _ = tr.nlp()
    x = nlp["x"]
    f = ca.Function("f", [x], [nlp["f"], nlp["g"]])
    d = ca.Function("d", [x], [ca.gradient(nlp["f"], x), ca.jacobian(nlp["g"], x)])
    rng = np.random.default_rng(5)
    x0 = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl)) + rng.normal(0, 0.02, tr.n_x)
    grad, jac = (np.asarray(ca.densify(v)) for v in d(x0))
    h = 1e-6
    cols = rng.choice(tr.n_x, 40, replace=False)
    for j in cols:
        e = np.zeros(tr.n_x)
        e[j] = h
        fp, gp = (np.asarray(v).ravel() for v in f(x0 + e))
        fm, gm = (np.asarray(v).ravel() for v in f(x0 - e))
        assert abs((fp - fm)[0] / (2 * h) - grad.ravel()[j]) <= 1e-5 * max(1.0, abs(grad.ravel()[j]))
        fd = (gp - gm) / (2 * h)
        assert np.max(np.abs(fd - jac[:, j]) / np.maximum(1.0, np.abs(jac[:, j]))) <= 1e-5
