"""Refinement: a time where the dense check finds a term violated becomes a node, and the
problem is solved again from the solution; the report adds the rounds up."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from predyn.model.io import load_model
from predyn.optim.check import dense_check
from predyn.optim.guess import rough_posture
from predyn.optim.solvers import SolverReport
from predyn.optim.transcription import Transcription
from predyn.study import refine
from predyn.task.config import Discretization, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "stair_climb.toml"


def test_failing_times_become_nodes_and_the_rounds_add_up():
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(6, 6, 4, 0, refine=2),
                               solver=dataclasses.replace(task.solver, max_iterations=3))
    tr = Transcription(load_model(), task, dynamic=True)
    x = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl))
    before = dense_check(tr, x)
    failing = {c.time for c in before.values() if c.enabled and not c.ok and c.time is not None
               and np.min(np.abs(tr.times - c.time)) > 1e-9}
    assert failing  # the rough posture violates terms between the nodes
    pretend = SolverReport(x, True, "Solve_Succeeded", 7, 0.0, 1.0)
    new_tr, report, checks, rounds = refine(tr, pretend)
    assert set(new_tr.added_times) == failing
    assert all(np.min(np.abs(new_tr.times - t)) < 1e-12 for t in failing)
    assert len(new_tr.times) == len(tr.times) + len(failing)
    assert report.iterations == 7 + 3 and not report.converged  # 3 iterations are not enough: one round only
    assert report.seconds > 1.0 and set(checks) == set(before)
    first, again = rounds  # each round with its own numbers; the report carries the last status
    assert (first.nodes, first.status, first.iterations, first.seconds) == (len(tr.times), "Solve_Succeeded", 7, 1.0)
    assert again.nodes == len(new_tr.times) and set(again.added_times) == failing
    assert again.iterations == 3 and again.status == report.status == "Maximum_Iterations_Exceeded"


def test_no_round_after_a_failed_solve():
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(6, 6, 4, 0, refine=2))
    tr = Transcription(load_model(), task, dynamic=True)
    x = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl))
    failed = SolverReport(x, False, "Maximum_Iterations_Exceeded", 40, 0.0, 1.0)
    new_tr, report, _, rounds = refine(tr, failed)
    assert new_tr is tr and report is failed and len(rounds) == 1 and rounds[0].status == failed.status


def test_a_refined_transcription_shares_the_node_functions():
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(6, 6, 4))
    tr = Transcription(load_model(), task, dynamic=True)
    derivatives = tr.node_derivatives
    new = tr.refined((0.123,))
    assert new.added_times == (0.123,) and np.min(np.abs(new.times - 0.123)) < 1e-12
    assert new.node_derivatives is derivatives and new.builders is tr.builders
    assert new.nlp()[1].size > tr.nlp()[1].size  # the added node brings its rows
