"""``motion.heel_rise``: the stance heel may leave its tread in late single support.

Without it the leading foot stands flat from its lift-off knot to the strike (the seed's
case, unchanged); with it, from the chosen knot on, its toe joint may bend the way that
lifts the heel, the ground pushes the forefoot only, and the heel points must keep above
the tread.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import json
from pathlib import Path

import numpy as np
import pytest

from predyn.cli import main
from predyn.model.io import load_model
from predyn.optim.bspline import DEGREE, breakpoints
from predyn.optim.root import N_GLOBAL
from predyn.optim.transcription import Transcription
from predyn.task.config import Discretization, read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"
SMALL = Discretization(control_points=10, nodes=11, check_factor=4, double_support_nodes=0, refine=0)


def transcription(*overrides: str) -> Transcription:
    task = dataclasses.replace(read_task(EXAMPLE, list(overrides)), discretization=SMALL)
    return Transcription(load_model(), task, dynamic=True)


@pytest.fixture(scope="module")
def flat():
    return transcription()


@pytest.fixture(scope="module")
def rising():
    return transcription("motion.heel_rise=0.8")


def toe_column(tr: Transcription) -> int:
    return tr.model.index(tr.plan.root.link) - N_GLOBAL


def test_the_heel_rises_from_the_knot_nearest_the_share(rising):
    plan = rising.plan
    u = breakpoints(SMALL.control_points, plan.step_time, plan.t_ds)
    assert plan.t_ds < plan.heel_rise_time < plan.step_time and plan.heel_rise_time in u
    assert plan.heel_rise_time == min(u[(u > plan.t_ds) & (u < plan.step_time)], key=lambda t: abs(t - 0.4))
    kinds = dict(zip(rising.times, rising.kinds))
    assert {k for t, k in kinds.items() if plan.t_ds < t < plan.heel_rise_time} == {"ss"}
    # from the knot on: the centre of pressure, continuous in time, cannot jump onto the forefoot after it
    assert {k for t, k in kinds.items() if plan.heel_rise_time <= t < plan.step_time} == {"rise"}
    assert kinds[plan.step_time] == "strike"


def test_without_it_the_kinds_and_bounds_are_the_seeds(flat, rising):
    assert flat.plan.heel_rise_time is None and "rise" not in flat.kinds
    lo, hi = (flat.control_points(b)[:, toe_column(flat)] for b in flat.bounds())
    first = int(np.flatnonzero(hi == 0.0)[0])
    assert np.all(lo[first:] == 0.0) and np.all(hi[first:] == 0.0)  # flat from the lift-off to the strike
    lo_r, hi_r = (rising.control_points(b)[:, toe_column(rising)] for b in rising.bounds())
    rising_from = rising.plan.heel_rise_index + DEGREE  # the first control point whose support starts at the knot
    assert np.all(hi_r[first:rising_from] == 0.0) and np.all(lo_r[rising_from:] == 0.0)
    assert np.all(hi_r[rising_from:] == hi[0]) and rising_from < len(hi_r)  # free up to the joint's range


def test_the_toe_joint_is_flat_until_the_knot_whatever_the_free_control_points(rising):
    lo, hi = rising.bounds()
    x = np.clip(np.random.default_rng(3).uniform(-1.0, 1.0, rising.n_x), lo, hi)
    t = np.linspace(0.0, rising.plan.step_time, 401)
    toe = rising.profiles(x, t)[0][:, toe_column(rising) + N_GLOBAL]
    single = (t >= rising.plan.t_ds) & (t <= rising.plan.heel_rise_time)
    assert np.max(np.abs(toe[single])) < 1e-12
    assert np.min(toe[t > rising.plan.heel_rise_time]) >= -1e-12 and np.max(toe[-5:]) > 0.01


def test_the_rising_heel_is_kept_above_its_tread_at_every_node_after_its_knot():
    """Contact nodes after the knot (there are some when the knot comes earlier in the step) keep the
    heel's row: only at the knot do the fixed control points make it constant."""
    early = transcription("motion.heel_rise=0.6")
    after = [k for k in early.contact_nodes if early.kinds[k] == "rise" and early.times[k] > early.plan.heel_rise_time]
    assert after
    heel_nodes = {k for _, k, r in early.nlp_rows("rise") if r.term == "ground_penetration" and r.label == "heel_l"}
    assert set(after) <= heel_nodes
    assert early.nodes_of("rise")[0] not in heel_nodes and early.times[early.nodes_of("rise")[0]] == early.plan.heel_rise_time


def test_a_rising_heel_is_pushed_on_its_forefoot_and_kept_above_its_tread(flat, rising):
    def labels(tr, kind, term):
        return {r.label for r in tr.builders[kind].rows if r.term == term}

    lead_in_double_support = {e for e in labels(rising, "ds", "zmp") if not e.startswith("r_")}
    assert labels(rising, "rise", "zmp") == lead_in_double_support
    assert all(e.startswith("l_forefoot") for e in labels(rising, "rise", "zmp") if e != "normal_force")
    assert any(e.startswith("l_full") for e in labels(flat, "strike", "zmp"))
    assert not any(e.startswith("l_full") for e in labels(rising, "strike", "zmp"))
    assert "heel_l.z" in labels(flat, "ss", "stance_contact") and "heel_l.z" not in labels(rising, "rise", "stance_contact")
    heel_rows = [r for r in rising.builders["rise"].rows if r.term == "ground_penetration" and r.label.startswith("heel")
                 and r.label.endswith("_l")]
    # each out of the NLP at the knot: the heel's edges as the held ball line fixes them, its centre pinned there
    assert heel_rows and all(r.nlp and (r.between_only or r.pinned_at == rising.plan.heel_rise_time) for r in heel_rows)
    assert [r.label for r in heel_rows if r.pinned_at is not None] == ["heel_l"]
    knot = int(np.argmin(np.abs(rising.times - rising.plan.heel_rise_time)))
    assert knot in rising.contact_nodes and rising.kinds[knot] == "rise"
    # at the knot, a contact node, the heel is still down (constant rows): out of the NLP there only
    assert not any(k == knot and r.term == "ground_penetration" and r.label == "heel_l" for _, k, r in rising.nlp_rows("rise"))
    assert not any(r.nlp for r in flat.builders["ss"].rows if r.term == "ground_penetration" and r.label.endswith("_l"))


@pytest.mark.parametrize("value, problem", [("0.2", "after the double support"), ("1.0", "before the strike"),
                                            ('"late"', "expected a finite number")])
def test_a_bad_heel_rise_names_the_key_and_writes_nothing(tmp_path, value, problem):
    out, err = tmp_path / "run", io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["solve", str(EXAMPLE), "--out", str(out), "--set", f"motion.heel_rise={value}"])
    assert code == 2 and not out.exists()
    assert "motion.heel_rise" in err.getvalue() and problem in err.getvalue()
    assert "Traceback" not in err.getvalue()


def test_too_few_control_points_for_a_heel_rise_are_refused(tmp_path):
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["solve", str(EXAMPLE), "--out", str(tmp_path / "run"), "--set", "motion.heel_rise=0.9",
                     "--set", "discretization.control_points=5"])
    assert code == 2 and "motion.heel_rise" in err.getvalue() and "control points" in err.getvalue()


def test_the_run_says_when_the_heel_may_rise(tmp_path):
    out = tmp_path / "run"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        main(["solve", str(EXAMPLE), "--out", str(out), "--no-report", "--set", "motion.heel_rise=0.8",
              "--set", "discretization.control_points=8", "--set", "discretization.nodes=11",
              "--set", "discretization.double_support_nodes=2", "--set", "discretization.refine=0",
              "--set", "solver.start_iterations=25", "--set", "solver.max_iterations=40"])
    summary = json.loads((out / "summary.json").read_text())
    u = breakpoints(8, summary["step_time"], summary["double_support_time"])
    assert summary["heel_rise_time"] in u and summary["double_support_time"] < summary["heel_rise_time"]
