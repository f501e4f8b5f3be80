"""The stance root: the global DOFs that keep the leading toe segment still, and their
exact time derivatives; the knot pinned at the lift-off."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from predyn.dynamics.kinematics import link_poses
from predyn.model.io import load_model
from predyn.optim.bspline import MIN_SPANS_BEFORE_PIN, basis, breakpoints, pinned_index
from predyn.optim.plan import StepPlan
from predyn.task.config import read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"


def _plan() -> StepPlan:
    return StepPlan(load_model(), read_task(EXAMPLE))


def test_root_link_stays_at_its_fixed_pose():
    plan = _plan()
    root = plan.root
    rng = np.random.default_rng(11)
    j = rng.normal(0.0, 0.3, (5, root.n_joint))
    q, _, _ = root.expand(j, np.zeros_like(j), np.zeros_like(j))
    for k in range(len(q)):
        pose = np.asarray(link_poses(plan.model, q[k])[plan.model.index(root.link)], dtype=float)
        assert np.max(np.abs(pose - root.fixed)) < 1e-12
    assert np.allclose(q[:, 6:], j)


def test_root_velocities_and_accelerations_are_time_derivatives():
    root = _plan().root
    rng = np.random.default_rng(12)
    j, jd, jdd = (rng.normal(0.0, s, (1, root.n_joint)) for s in (0.3, 1.0, 3.0))
    h = 1e-5

    def at(dt: float):  # the state a time dt later along q(t) = j + jd t + jdd t²/2
        return root.expand(j + jd * dt + 0.5 * jdd * dt * dt, jd + jdd * dt, jdd)

    (qp, qdp, _), (qm, qdm, _), (_, qd, qdd) = at(h), at(-h), at(0.0)
    assert np.max(np.abs((qp - qm) / (2 * h) - qd)) < 1e-6
    assert np.max(np.abs((qdp - qdm) / (2 * h) - qdd)) < 1e-5


def test_pinned_knot_lets_a_profile_be_constant_from_the_lift_off():
    t_end, lift_off, n_ctrl = 0.5, 0.075, 14
    first = pinned_index(n_ctrl, t_end, lift_off)
    p = np.linspace(1.0, 2.0, n_ctrl)
    p[first:] = 0.25
    times = np.linspace(0.0, t_end, 201)
    values = basis(times, n_ctrl, t_end, 0, pinned=lift_off) @ p
    assert np.max(np.abs(values[times >= lift_off] - 0.25)) < 1e-12
    assert np.max(np.abs(values[times < lift_off - 0.01] - 0.25)) > 0.1


def test_pinned_knot_leaves_at_least_two_spans_before_it():
    t_end, lift_off = 0.5, 0.075
    for n_ctrl in (10, 12):  # a uniform spacing would put one span before the lift-off: even on each side
        u = breakpoints(n_ctrl, t_end, lift_off)
        first = pinned_index(n_ctrl, t_end, lift_off)
        assert len(u) == n_ctrl - 2 and u[0] == 0.0 and u[-1] == t_end
        assert u[first] == lift_off and first == MIN_SPANS_BEFORE_PIN
        assert np.ptp(np.diff(u[:first + 1])) < 1e-12 and np.ptp(np.diff(u[first:])) < 1e-12
    for n_ctrl in (14, 16, 18):  # two or more: the uniform knots, the nearest one moved onto the lift-off
        uniform = np.linspace(0.0, t_end, n_ctrl - 2)
        nearest = 1 + int(np.argmin(np.abs(uniform[1:-1] - lift_off)))
        uniform[nearest] = lift_off
        assert nearest >= MIN_SPANS_BEFORE_PIN and np.array_equal(breakpoints(n_ctrl, t_end, lift_off), uniform)
    assert list(breakpoints(5, t_end, lift_off)) == [0.0, lift_off, t_end]  # one interior knot: pinned
    assert np.ptp(np.diff(breakpoints(14, t_end, None))) < 1e-12
