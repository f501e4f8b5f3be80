"""Refinement: a time where the dense check finds a term violated becomes a node, and the
problem is solved again from the solution and its multipliers; the report adds the rounds
up, and a round that fails leaves the converged motion in place."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from predyn.model.io import load_model
from predyn.optim.check import dense_check
from predyn.optim.guess import rough_posture
from predyn.optim.node import REFINED_MARGIN_SHARE
from predyn.optim.solvers import SolverReport
from predyn.optim.transcription import Transcription
from predyn.study import carried_multipliers, refine
from predyn.task.config import Discretization, StairTask, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"
ADDED = 0.223  # s: the refinement node the tests add, in single support for any double support up to 0.44


def _small_task(refine: int) -> StairTask:
    """The shipped example on 6 control points and 6 nodes, with ``refine`` rounds."""
    small = Discretization(control_points=6, nodes=6, check_factor=4, double_support_nodes=0, refine=refine)
    return dataclasses.replace(read_task(EXAMPLE), discretization=small)


def test_failing_times_become_nodes_and_the_rounds_add_up():
    task = _small_task(refine=2)
    task = dataclasses.replace(task, solver=dataclasses.replace(task.solver, max_iterations=3))
    tr = Transcription(load_model(), task, dynamic=True)
    x = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl))
    before = dense_check(tr, x)
    failing = {c.time for c in before.values() if c.enabled and not c.ok and c.time is not None
               and np.min(np.abs(tr.times - c.time)) > 1e-9}
    assert failing  # the rough posture violates terms between the nodes
    pretend = SolverReport(x, True, "Solve_Succeeded", 7, 0.0, 1.0)
    said: list[str] = []
    kept_tr, report, checks, rounds = refine(tr, pretend, None, said.append)
    assert said[0].startswith("refinement 1: ") and "solving again" in said[0]
    assert all(f"{c.term} " in said[0] for c in before.values() if c.enabled and not c.ok and c.time in failing)
    assert "Maximum_Iterations_Exceeded" in said[1] and "kept" in said[1]
    first, again = rounds  # each round with its own numbers
    assert (first.nodes, first.status, first.iterations, first.seconds) == (len(tr.times), "Solve_Succeeded", 7, 1.0)
    assert set(again.added_times) == failing and again.nodes == len(tr.times) + len(failing)
    assert again.iterations == 3 and again.status == "Maximum_Iterations_Exceeded"
    assert first.fixes == () and said[0] == f"refinement 1: {'; '.join(again.fixes)} — nodes there, solving again"
    assert again.as_dict()["fixes"] == list(again.fixes) and len(again.fixes) >= len(failing)
    # 3 iterations are not enough: the round is recorded, the converged motion kept with its nodes and check
    assert kept_tr is tr and report.status == "Solve_Succeeded" and report.converged
    assert np.array_equal(report.x, x) and report.iterations == 7 + 3 and report.seconds > 1.0
    assert {k: c.worst for k, c in checks.items()} == {k: c.worst for k, c in before.items()}


def test_a_refinement_carries_each_rows_multiplier_and_starts_the_new_rows_at_zero():
    task = _small_task(refine=0)
    tr = Transcription(load_model(), task, dynamic=True)
    finer = tr.refined((ADDED,))
    old, new = tr.nlp()[3], finer.nlp()[3]
    lam_g, lam_x = np.arange(1.0, len(old) + 1.0), np.arange(tr.n_x, dtype=float)
    carried, carried_x = carried_multipliers(tr, finer, (lam_g, lam_x))
    assert carried.shape == (len(new),) and carried_x is lam_x
    added = [i for i, row in enumerate(new) if row.time is not None and abs(row.time - ADDED) < 1e-12]
    assert added and np.all(carried[added] == 0.0)
    kept = [i for i in range(len(new)) if i not in set(added)]
    assert sorted(carried[kept]) == sorted(lam_g)  # every old row's multiplier lands on its own row once
    assert all(old[int(carried[i]) - 1] == new[i] for i in kept)
    assert carried_multipliers(tr, finer, None) is None


def test_a_refinement_node_keeps_a_quarter_of_each_terms_margin():
    task = _small_task(refine=0)
    finer = Transcription(load_model(), task, dynamic=True).refined((ADDED,))
    _, lbg, ubg, info = finer.nlp()
    margin, share = task.terms["torque_limits"]["margin"], REFINED_MARGIN_SHARE
    assert share == 0.25

    def bounds(term: str, label: str, added: bool) -> tuple[float, float]:
        i = next(i for i, r in enumerate(info) if r.term == term and r.label == label
                 and (abs(r.time - ADDED) < 1e-12) == added)
        return lbg[i], ubg[i]

    for label in ("knee_flexion_l", "hip_rotation_r"):  # torque rows, in units of the larger limit
        at_grid, at_added = bounds("torque_limits", label, False), bounds("torque_limits", label, True)
        freed = (1 - share) * margin
        assert np.allclose(at_added, (at_grid[0] - freed, at_grid[1] + freed)) and at_added[0] < 0.0 < at_added[1]
    clearance = task.terms["stair_avoidance"]["margin"]
    label = next(r.label for r in info if r.term == "stair_avoidance" and abs(r.time - ADDED) < 1e-12)
    assert bounds("stair_avoidance", label, False)[0] == clearance
    assert bounds("stair_avoidance", label, True)[0] == pytest.approx(share * clearance)
    grid = Transcription(load_model(), task, dynamic=True)
    assert not grid.refinement_nodes and finer.refinement_nodes == {int(np.argmin(np.abs(finer.times - ADDED)))}


def test_a_refinement_node_keeps_a_quarter_of_the_zmp_margin_inside_its_rows():
    """The ZMP row is (CoP's distance inside the edge − margin) · F_z / weight: the margin is in
    the expression, and an added node keeps REFINED_MARGIN_SHARE of it through its parameter."""
    task = _small_task(refine=0)
    finer = Transcription(load_model(), task, dynamic=True).refined((ADDED,))
    nlp, _, _, info = finer.nlp()
    x = finer.decision_vector(rough_posture(finer.plan, finer.n_ctrl))
    g = np.asarray(ca.Function("g", [nlp["x"]], [nlp["g"]])(x)).ravel()
    q, qd, qdd = finer.profiles(x, finer.times)
    margin = task.terms["zmp"]["margin"]
    for k, kept in ((int(np.argmin(np.abs(finer.times - ADDED))), REFINED_MARGIN_SHARE * margin),
                     (int(np.argmin(np.abs(finer.times - 0.3))), margin)):
        rows = finer.builders[finer.kinds[k]].rows
        check = np.asarray(finer.functions[finer.kinds[k]].check(q[k], qd[k], qdd[k], finer.plan.trailing_share(finer.times[k]),
                                                              np.zeros(0))).ravel()
        at = {r.label: i for i, r in enumerate(info) if r.term == "zmp" and abs(r.time - finer.times[k]) < 1e-12}
        force = g[at["normal_force"]]  # F_z / weight
        edges = [j for j, r in enumerate(rows) if r.term == "zmp" and r.label != "normal_force"]
        assert edges and force > 0.1
        for j in edges:
            assert g[at[rows[j].label]] == pytest.approx(force * (check[j] - kept), rel=1e-9, abs=1e-12)


def test_no_round_after_a_failed_solve():
    task = _small_task(refine=2)
    tr = Transcription(load_model(), task, dynamic=True)
    x = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl))
    failed = SolverReport(x, False, "Maximum_Iterations_Exceeded", 40, 0.0, 1.0)
    new_tr, report, _, rounds = refine(tr, failed)
    assert new_tr is tr and report is failed and len(rounds) == 1 and rounds[0].status == failed.status


def test_a_refined_transcription_shares_the_node_functions():
    task = _small_task(refine=0)
    tr = Transcription(load_model(), task, dynamic=True)
    derivatives = tr.node_derivatives
    new = tr.refined((ADDED,))
    assert new.added_times == (ADDED,) and np.min(np.abs(new.times - ADDED)) < 1e-12
    assert new.node_derivatives is derivatives and new.builders is tr.builders
    assert new.nlp()[1].size > tr.nlp()[1].size  # the added node brings its rows


def test_the_failed_file_names_a_refinement_round_that_did_not_converge():
    """The kept motion is round 1's: the summary's status is that round's, so FAILED must say
    that round 2 did not converge, beside the violated term."""
    from predyn.optim.check import TermCheck
    from predyn.rundir import failure_reasons
    from predyn.study import SolveRound, StudyResult

    rounds = [SolveRound(40, (), "Solve_Succeeded", 160, 50.0),
              SolveRound(41, (0.07,), "Solve_Succeeded", 150, 40.0),
              SolveRound(43, (0.03, 0.11), "Infeasible_Problem_Detected", 61, 30.0)]
    report = SolverReport(np.zeros(2), True, "Solve_Succeeded", 371, 3.4, 120.0)
    checks = {"zmp": TermCheck("zmp", True, 2.7e-4, "× body weight", 0.0312, "normal_force", 1e-6),
              "symmetry": TermCheck("symmetry", True, 0.0, "rad", 0.5, "position of knee_flexion_l", 1e-6)}
    result = StudyResult(None, None, None, report, None, checks, {}, rounds)
    assert result.motion_round == 1
    assert failure_reasons(result) == [
        "refinement round 2: Infeasible_Problem_Detected; the files hold the motion of round 1",
        "zmp 0.00027 × body weight at t = 0.0312 s (normal_force), beyond its tolerance 1e-06"]
    from predyn.cli import outcome_line  # the solve's last line: the verdict, then the reasons

    assert outcome_line(result, 12.04, "runs/x") == (
        "FAILED: Solve_Succeeded, 371 iterations, 12.0 s; " + "; ".join(failure_reasons(result))
        + "; wrote runs/x (its FAILED file names every reason)")
