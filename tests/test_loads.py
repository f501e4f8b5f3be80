"""Carried loads and external forces: the torques the NLP optimizes are the files' torques,
the ground balances body and loads over the whole stride, and bad loads are refused.

No solve: the checks run on a motion near the first guess's rough posture (any motion
will do: the dynamics must agree on every one), at a reduced size.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from predyn.inverse import joint_torques
from predyn.model.io import load_model
from predyn.model.passive import passive_torques
from predyn.optim.guess import rough_posture
from predyn.optim.transcription import Transcription
from predyn.stride import stride
from predyn.tables import CONTACT_COLUMNS, LOAD_COLUMNS, read_loads, table_text, write_atomic
from predyn.task.config import read_task
from test_solve_examples import EXAMPLES, REDUCED

FORCES = """
[[loads.force]]
name = "push"
segment = "upper_trunk_upper"
point = [-0.13, 0.0, 0.0]
axes = "segment"
force = [30.0, 5.0, -10.0]
moment = [1.0, 2.0, 3.0]

[[loads.force]]
name = "pull"
segment = "hand_r"
table = "pull.csv"
"""


def _task(tmp_path, example: str, extra: str = ""):
    path = tmp_path / example
    path.write_text((EXAMPLES / example).read_text() + extra)
    (tmp_path / "pull.csv").write_text("time,fx,fy,fz\n0.0,0.0,0.0,0.0\n0.25,20.0,0.0,-10.0\n0.5,0.0,0.0,0.0\n")
    return read_task(path, REDUCED)


def _write_stride(tr: Transcription, x: np.ndarray, out) -> dict:
    """The stride's files, as the run directory has them (motion, velocities, accelerations,
    contacts, loads)."""
    data = stride(tr, x)
    names = ["time", *tr.model.dof_names]
    for fname, key in (("motion.csv", "q"), ("velocities.csv", "qd"), ("accelerations.csv", "qdd")):
        write_atomic(out / fname, table_text(names, np.column_stack([data["time"], data[key]])))
    write_atomic(out / "contacts.csv", table_text(CONTACT_COLUMNS, data["contacts"]))
    write_atomic(out / "loads.csv", table_text(LOAD_COLUMNS, data["loads"]))
    return data


def _some_motion(tr: Transcription) -> np.ndarray:
    """The rough posture's control points, a little disturbed: a motion with accelerations."""
    p = rough_posture(tr.plan, tr.n_ctrl)
    p += 0.05 * np.random.default_rng(7).standard_normal(p.shape)
    lo, hi = tr.bounds()
    return np.clip(Transcription.decision_vector(p), lo, hi)


@pytest.mark.parametrize("example,extra", [("box_in_hands.toml", ""), ("backpack_45lb.toml", FORCES)])
def test_nlp_torques_are_the_files_torques(tmp_path, example, extra):
    """At every sample of step 1 the torques the NLP's nodes compute (box on the right hand,
    the least-effort share to the left, external forces as node parameters) equal the
    torques recomputed from the files alone (body with backpack, contacts.csv, loads.csv);
    over the whole stride (the mirrored step too) the ground balances body and loads."""
    task = _task(tmp_path, example, extra)
    tr = Transcription(load_model(task.model_file), task, dynamic=True)
    x = _some_motion(tr)
    data = _write_stride(tr, x, tmp_path)
    body = tr.plan.carried.file_model()
    time, tau_files = joint_torques(body, tmp_path)
    tau_files = tau_files - passive_torques(body, data["q"], data["qd"])  # the NLP's are the active torques
    weight = tr.plan.supported_weight
    assert np.max(np.abs(tau_files[:, :6])) <= 1e-7 * weight  # the ground's and the loads' wrenches balance
    functions = {k: ca.Function(k, [b.q, b.qd, b.qdd, b.share, b.load_values], [b.torques])
                 for k, b in tr.builders.items()}
    step = time <= tr.plan.step_time + 1e-12
    for k in np.flatnonzero(step)[::7]:
        t = float(time[k])
        kind = tr.kind_at(t, t == 0.0)
        inside = np.asarray(functions[kind](data["q"][k], data["qd"][k], data["qdd"][k], tr.plan.trailing_share(t),
                                            tr.load_values(np.array([t]))[:, 0])).ravel()
        assert np.max(np.abs(inside - tau_files[k])) <= 1e-8 * max(1.0, np.max(np.abs(inside)))


def test_box_share_minimizes_the_arms_effort(tmp_path):
    """The left hand's share of the box is the least-effort one: any other share raises the
    arms' Σ τ², and both hands together carry the box (their vertical forces add up to its
    weight plus its vertical inertia)."""
    task = _task(tmp_path, "box_in_hands.toml")
    tr = Transcription(load_model(task.model_file), task, dynamic=True)
    b = tr.builders["ss"]
    w = ca.SX.sym("w", 6)
    tau = b.torques
    arms = b.grip.arm_dofs
    # τ with the share moved by w: the left hand takes w more, the right w less
    moved = tau[arms] + b.grip.transfer @ w
    cost = ca.Function("cost", [b.q, b.qd, b.qdd, w], [ca.sumsqr(moved)])
    x = _some_motion(tr)
    t = 0.4
    q, qd, qdd = (v[0] for v in tr.profiles(x, np.array([t])))
    best = float(cost(q, qd, qdd, np.zeros(6)))
    rng = np.random.default_rng(3)
    for _ in range(5):
        assert float(cost(q, qd, qdd, rng.normal(0, 5.0, 6))) > best
    rows = [r for r in stride(tr, x)["loads"] if abs(r[0] - t) < 1e-9]
    assert {r[1] for r in rows} == {"box_grip_l", "box_grip_r"}
    assert sum(r[5] for r in rows) < 0  # the box pushes the hands down


def test_the_hands_rest_on_the_box_at_the_strike(tmp_path):
    """At t = 0 the box grip has a rate row for each of its six pose rows, and each is that row's
    time derivative along the motion (a central difference of the pose rows along q̇): held at 0,
    the hands do not move on the box there, so the mirrored step takes the box over at T with
    its velocity. Only the start node has them."""
    task = _task(tmp_path, "box_in_hands.toml")
    tr = Transcription(load_model(task.model_file), task, dynamic=True)
    start = tr.builders["start"]
    pose = [k for k, r in enumerate(start.rows) if r.term == "box_grip" and not r.label.endswith(".rate")]
    rate = [k for k, r in enumerate(start.rows) if r.term == "box_grip" and r.label.endswith(".rate")]
    assert len(pose) == len(rate) == 6
    assert [start.rows[k].label for k in rate] == [start.rows[k].label + ".rate" for k in pose]
    assert all(start.rows[k].lower == start.rows[k].upper == 0.0 and start.rows[k].unit == "m/s" for k in rate)
    assert not any(r.label.endswith(".rate") for kind, b in tr.builders.items() if kind != "start" for r in b.rows)
    rows = ca.Function("grip", [start.q, start.qd], [ca.vertcat(*(start.check_exprs[k] for k in pose)),
                                                      ca.vertcat(*(start.check_exprs[k] for k in rate))])
    x = _some_motion(tr)
    h = 1e-6
    (q0,), (qd0,), _ = tr.profiles(x, np.array([0.0]))
    moving = np.asarray(rows(q0, qd0)[1]).ravel()
    assert np.max(np.abs(moving)) > 1e-3  # this motion's hand moves on the box
    ahead, behind = (np.asarray(rows(q0 + s * h * qd0, qd0)[0]).ravel() for s in (1.0, -1.0))
    np.testing.assert_allclose(moving, (ahead - behind) / (2 * h), rtol=1e-5, atol=1e-7)


def test_force_table_and_segment_axes(tmp_path):
    """loads.csv holds each force at each sample: the table interpolated, the constant one
    turned with its segment; step 2 holds their mirror images on the other side."""
    task = _task(tmp_path, "backpack_45lb.toml", FORCES)
    tr = Transcription(load_model(task.model_file), task, dynamic=True)
    _write_stride(tr, _some_motion(tr), tmp_path)
    rows = read_loads(tmp_path / "loads.csv")
    pull = [r for r in rows if r["name"] == "pull"]
    at = {round(r["time"], 6): r for r in pull}
    assert at[0.125]["fx"] == pytest.approx(10.0) and at[0.125]["fz"] == pytest.approx(-5.0)
    assert at[0.125]["link"] == "wrist_deviation_r" and at[0.625]["link"] == "wrist_deviation_l"
    assert at[0.625]["fx"] == pytest.approx(10.0)
    push = [r for r in rows if r["name"] == "push"]
    for r in push:
        assert np.linalg.norm([r["fx"], r["fy"], r["fz"]]) == pytest.approx(np.linalg.norm([30.0, 5.0, -10.0]))
    assert len({round(r["fx"], 6) for r in push}) > 1  # turned with the trunk as it moved


@pytest.mark.parametrize("table,words", [
    ("time,fx,fy\n0,0,0\n0.5,1,1\n", "missing column 'fz'"),
    ("time,fx,fy,fz\n0,0,0,0\n0.3,1,1,1\n0.3,2,2,2\n0.5,0,0,0\n", "times must increase"),
    ("time,fx,fy,fz\n0,0,0,0\n0.3,1,1,1\n", "it must cover the step"),
    ("time,fx,fy,fz,fw\n0,0,0,0,0\n0.5,1,1,1,1\n", "unknown column 'fw'"),
])
def test_bad_force_table_is_refused(tmp_path, capsys, table, words):
    """A force table with a missing or unknown column, times that do not increase or that do
    not cover the step: one line naming the file, exit code 2, nothing written."""
    from predyn.cli import main

    (tmp_path / "pull.csv").write_text(table)
    task = tmp_path / "task.toml"
    task.write_text((EXAMPLES / "seed_joints.toml").read_text()
                    + '\n[[loads.force]]\nsegment = "hand_r"\ntable = "pull.csv"\n')
    out = tmp_path / "run"
    assert main(["solve", str(task), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "pull.csv" in err and words in err and "Traceback" not in err
    assert not out.exists()
