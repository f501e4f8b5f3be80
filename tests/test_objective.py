"""The minimized objective: the seed's effort plus the jerk regularization, and the progress line."""

from __future__ import annotations

import dataclasses
import io
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from predyn.model.io import load_model
from predyn.model.strength import strength_limits
from predyn.optim.solvers import live_line
from predyn.optim.transcription import Transcription
from predyn.task.config import Discretization, Objective, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"


def transcription(weight: float, effort: str = "torque") -> Transcription:
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(control_points=7, nodes=6, check_factor=4, double_support_nodes=0, refine=0), objective=Objective(smoothness=weight, effort=effort))
    return Transcription(load_model(), task, dynamic=True)


def nlp_objective(tr: Transcription, x: np.ndarray) -> float:
    return float(ca.Function("f", [tr.nlp()[0]["x"]], [tr.nlp()[0]["f"]])(x))


def test_torque_effort_is_the_objective_or_its_torques_over_their_limits():
    """With ``effort = "torque"`` the NLP objective (no jerk) times its scale is ∫ Σ τ² dt
    (:meth:`torque_effort`); with ``"torque_over_limit"`` it is ∫ Σ (τ_i / τ_limit,i)² dt of
    the same torques, and ``torque_effort`` is unchanged (with ``"torque_over_strength"`` too)."""
    seed, relative = transcription(0.0), transcription(0.0, "torque_over_limit")
    x = np.random.default_rng(5).normal(scale=0.05, size=seed.n_x)
    torque = seed.torque_effort(x)
    assert torque > 0 and nlp_objective(seed, x) * seed.objective_scale() == pytest.approx(torque, rel=1e-9)
    assert relative.torque_effort(x) == pytest.approx(torque, rel=1e-9)
    assert transcription(0.0, "torque_over_strength").torque_effort(x) == pytest.approx(torque, rel=1e-9)
    # joint by joint: each joint's squared torque over its squared limit
    limits = np.array([max(abs(d.torque_lower), abs(d.torque_upper), 1.0) for d in seed.model.dofs if d.actuated])
    per_joint = seed.joint_efforts(x)  # (1/T) ∫ (τ_i / mass)² dt
    mass, t = seed.model.total_mass, seed.plan.step_time
    np.testing.assert_allclose(relative.joint_efforts(x), per_joint, rtol=1e-9)
    over_limit = np.sum(per_joint * mass**2 / limits**2) * t
    assert nlp_objective(relative, x) * relative.objective_scale() == pytest.approx(over_limit, rel=1e-9)
    assert abs(over_limit - torque / np.mean(limits**2)) > 0.01 * over_limit  # the weights matter


def test_torque_over_strength_divides_a_surfaced_torque_by_its_strength_at_that_instant():
    """Each residual is c τ_i / (S_i · mass): S_i the strength in τ_i's direction at the node's
    angle and speed for a DOF with surfaces, its larger constant limit for the others."""
    tr = transcription(0.0, "torque_over_strength")
    b, model = tr.builders["ss"], tr.model
    residuals = ca.substitute(b.residuals, b.torque_symbols, b.torques)  # written in the torque symbols
    fn = ca.Function("r", [b.q, b.qd, b.qdd], [residuals, b.torques])
    rng = np.random.default_rng(11)
    q, qd, qdd = 0.3 * rng.standard_normal(model.n_dof), rng.standard_normal(model.n_dof), 8 * rng.standard_normal(model.n_dof)
    r, tau = (np.asarray(v).ravel() for v in fn(q, qd, qdd))
    actuated = [i for i, d in enumerate(model.dofs) if d.actuated]
    limits = np.array([max(abs(model.dofs[i].torque_lower), abs(model.dofs[i].torque_upper), 1.0) for i in actuated])
    c = np.sqrt(np.mean(limits**2))
    lower, upper = strength_limits(model, q, qd)
    for name in ("knee_flexion_l", "ankle_dorsiflexion_r", "hip_adduction_r"):
        i = model.index(name)
        assert abs(tau[i]) > 10.0  # far from τ = 0, where the two directions' strengths blend
        strength = (upper[i] if tau[i] > 0 else -lower[i]) if "adduction" not in name else limits[actuated.index(i)]
        assert r[actuated.index(i)] == pytest.approx(c * tau[i] / (strength * model.total_mass), rel=1e-6)


def test_jerk_measure_is_the_exact_integral_of_squared_jerk():
    tr = transcription(0.0)
    x = np.random.default_rng(3).normal(size=tr.n_x)
    t = tr.plan.step_time
    fine = np.linspace(0.0, t, 200_001)
    jerk = tr.basis(fine, 3) @ tr.control_points(x) * t**3  # piecewise constant
    numeric = np.sum(0.5 * (jerk[1:] ** 2 + jerk[:-1] ** 2) * np.diff(fine)[:, None]) / t
    assert tr.smoothness(x) == pytest.approx(numeric, rel=1e-3)
    # equal control points: a constant profile, no jerk
    p = np.full((tr.n_ctrl, tr.n_joint), 0.3)
    assert tr.smoothness(tr.decision_vector(p)) == pytest.approx(0.0, abs=1e-9)


def test_nlp_objective_adds_the_weighted_jerk():
    plain, weighted = transcription(0.0), transcription(1e-3)
    x = np.random.default_rng(4).normal(scale=0.05, size=plain.n_x)
    f = [nlp_objective(tr, x) for tr in (plain, weighted)]
    assert f[1] - f[0] == pytest.approx(1e-3 * plain.smoothness(x), rel=1e-9)


def test_objective_weight_is_checked(tmp_path, capsys):
    from predyn.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text(EXAMPLE.read_text().replace("smoothness = 1e-7", "smoothness = -1"))
    assert main(["solve", str(bad), "--out", str(tmp_path / "run"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "objective.smoothness" in err and "outside the allowed range [0.0, 1.0]" in err
    assert not (tmp_path / "run").exists()


def test_unknown_effort_is_refused_naming_the_allowed_ones(tmp_path, capsys):
    from predyn.cli import main

    out = tmp_path / "run"
    assert main(["solve", str(EXAMPLE), "--out", str(out), "--quiet", "--set", "objective.effort=power"]) == 2
    err = capsys.readouterr().err
    assert "objective.effort" in err and "'torque', 'torque_over_limit', 'torque_over_strength'" in err and "Traceback" not in err
    assert not out.exists()


def test_progress_into_a_file_writes_whole_lines():
    stream = io.StringIO()
    report = live_line(stream, every=10)
    for k in range(25):
        report(k, 1.0 / (k + 1), 1e-3)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 3 and "\r" not in stream.getvalue()
    assert lines[1].split()[:2] == ["iter", "10"]
    elapsed = [float(line.split()[-2]) for line in lines]  # "… 0.0 s": seconds since the start
    assert all(line.endswith(" s") for line in lines) and elapsed == sorted(elapsed) and elapsed[0] >= 0


def test_first_guess_objective_pulls_toward_its_reference_posture():
    """Moving the reference adds exactly POSTURE_WEIGHT · Σ_k w_k ‖q_k(x) − q_k(ref)‖² over
    every DOF but the hip point's advance (the pull is a node residual, q_ref a node parameter)."""
    from predyn.optim.transcription import POSTURE_WEIGHT

    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(control_points=7, nodes=6, check_factor=4, double_support_nodes=0, refine=0))
    model = load_model()
    rng = np.random.default_rng(11)
    x = rng.normal(0, 0.1, (model.n_dof - 6) * 7)
    ref = x + rng.normal(0, 0.05, x.size)

    def objective(reference):
        tr = Transcription(model, task, dynamic=False, reference=reference)
        nlp = tr.nlp()[0]
        return tr, float(ca.Function("f", [nlp["x"]], [nlp["f"]])(x))

    tr, at_x = objective(x)
    _, at_ref = objective(ref)
    free = [i for i, d in enumerate(model.dofs) if d.name not in ("pelvis_tx", "pelvis_tz")]
    diff = tr.profiles(x, tr.times)[0][:, free] - tr.profiles(ref, tr.times)[0][:, free]
    expected = POSTURE_WEIGHT * np.sum(tr.quadrature * np.sum(diff**2, axis=1))
    assert expected > 1.0
    assert at_ref - at_x == pytest.approx(expected, rel=1e-9)
