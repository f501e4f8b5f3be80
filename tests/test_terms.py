"""Each constraint term: a hand-made motion that violates it and one that satisfies it.

States are built from the upright posture placed on the stairs; each term's rows are
evaluated with the same check functions the dense check uses, in their own units.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from predyn.model.io import load_model
from predyn.model.strength import strength_limits
from predyn.optim.check import dense_check
from predyn.optim.guess import rough_posture
from predyn.optim.plan import LEAD, LEAD_TREAD, TRAIL, TRAIL_TREAD
from predyn.optim.root import N_GLOBAL
from predyn.optim.transcription import Transcription
from predyn.study import kinematic_first_guess
from predyn.task.config import Discretization, read_task
from predyn.task.stairs import standing_q

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"


@pytest.fixture(scope="module")
def tr():
    task = read_task(EXAMPLE)
    task = dataclasses.replace(task, discretization=Discretization(control_points=6, nodes=6, check_factor=4, double_support_nodes=0, refine=0))
    return Transcription(load_model(), task, dynamic=True)


def worst(tr, kind, term, q, qd=None, qdd=None, share=0.0, labels=""):
    """Worst violation (own units) of a term's rows (whose label contains ``labels``) at one node."""
    n = tr.model.n_dof
    qd = np.zeros(n) if qd is None else qd
    qdd = np.zeros(n) if qdd is None else qdd
    values = np.asarray(tr.functions[kind].check(q, qd, qdd, share, np.zeros(0))).ravel()  # no external forces
    rows = tr.builders[kind].rows
    viol = [max(r.true_lower - v if np.isfinite(r.true_lower) else 0.0,
                v - r.true_upper if np.isfinite(r.true_upper) else 0.0, 0.0)
            for r, v in zip(rows, values) if r.term == term and labels in r.label]
    assert viol, f"no rows of {term} at {kind}"
    return max(viol)


def placed(tr, foot, tread, lift=0.0, shift=(0.0, 0.0)):
    """Standing posture moved so that ``foot`` lies flat on its target (raised by ``lift``)."""
    m = tr.model
    q = standing_q(m)
    stand = {fp.name: fp for fp in m.foot_points}
    from predyn.dynamics.kinematics import link_point

    here = link_point(m, q, stand[f"ball_{foot}"].link, stand[f"ball_{foot}"].offset).ravel()
    delta = tr.plan.target(foot, tread)[f"ball_{foot}"] - here
    q[0:3] += delta + np.array([shift[0], shift[1], lift])
    return q


def test_stance_contact(tr):
    q = placed(tr, LEAD, LEAD_TREAD)
    assert worst(tr, "ss", "stance_contact", q) < 1e-12
    q[0] += 0.03
    assert worst(tr, "ss", "stance_contact", q) == pytest.approx(0.03)


def test_initial_placement_and_foot_strike(tr):
    q = placed(tr, LEAD, LEAD_TREAD)
    assert worst(tr, "start", "initial_placement", q) > 0.05  # the right foot is not on tread 0
    q_trail = placed(tr, TRAIL, TRAIL_TREAD)
    lead_rows = [r for r in tr.builders["start"].rows if r.term == "initial_placement" and r.label.endswith(("l.x", "l.y", "l.z"))]
    assert lead_rows
    q_strike = placed(tr, TRAIL, 2)
    assert worst(tr, "strike", "foot_strike", q_strike) < 1e-12
    assert worst(tr, "strike", "foot_strike", q_trail) > 0.1


def test_ground_penetration(tr):
    q = placed(tr, TRAIL, TRAIL_TREAD, lift=0.05)  # the swing foot above its step
    assert worst(tr, "ss", "ground_penetration", q, labels="_r") == 0.0
    q = placed(tr, TRAIL, TRAIL_TREAD, lift=-0.02)
    assert worst(tr, "ss", "ground_penetration", q, labels="_r") == pytest.approx(0.02, abs=1e-9)
    stance = placed(tr, LEAD, LEAD_TREAD, lift=-0.01)  # the stance foot 1 cm into its own tread
    assert worst(tr, "ss", "ground_penetration", stance, labels="_l") == pytest.approx(0.01, abs=1e-9)


def test_stair_avoidance(tr):
    cyl = tr.plan.cylinders()[0]
    q = placed(tr, TRAIL, TRAIL_TREAD, lift=0.25)  # high above edge 1
    assert worst(tr, "ss", "stair_avoidance", q) == 0.0
    toe = tr.plan.target(TRAIL, TRAIL_TREAD)[f"toe_{TRAIL}"]
    q = placed(tr, TRAIL, TRAIL_TREAD, lift=cyl.z - toe[2], shift=(cyl.x - toe[0], 0.0))  # toe at the cylinder axis
    assert worst(tr, "ss", "stair_avoidance", q) == pytest.approx(cyl.radius, rel=1e-6)


def test_stair_avoidance_at_the_strike_keeps_the_cylinders_not_the_treads(tr):
    edge2 = tr.plan.cylinders()[1]
    landed = placed(tr, TRAIL, 2, lift=0.01)  # 1 cm above tread 2: the overhanging heel clears edge 2
    assert worst(tr, "strike", "stair_avoidance", landed) == 0.0
    assert not any(r.label.endswith("|treads") for r in tr.builders["strike"].rows)
    heel = tr.plan.target(TRAIL, 2)[f"heel_{TRAIL}"]
    into = placed(tr, TRAIL, 2, lift=edge2.z - heel[2], shift=(edge2.x - heel[0], 0.0))  # heel on edge 2's axis
    assert worst(tr, "strike", "stair_avoidance", into) == pytest.approx(edge2.radius, rel=1e-6)


def test_self_avoidance(tr):
    q = standing_q(tr.model)
    assert worst(tr, "ss", "self_avoidance", q) == 0.0
    for side in "rl":
        q[tr.model.index(f"hip_adduction_{side}")] = 0.35  # legs crossed
    assert worst(tr, "ss", "self_avoidance", q) > 0.02


def test_soft_impact(tr):
    q = placed(tr, TRAIL, 2)
    assert worst(tr, "strike", "soft_impact", q) == 0.0
    qd = np.zeros(tr.model.n_dof)
    qd[tr.model.index("pelvis_tx")] = 0.4
    assert worst(tr, "strike", "soft_impact", q, qd) == pytest.approx(0.4)


def _over_left_foot(tr):
    """Standing on the left leg: body moved over the left foot's target, left leg adducted
    so that the foot stays under the body."""
    half_hip = abs(tr.plan.target(LEAD, LEAD_TREAD)[f"ball_{LEAD}"][1])
    q = placed(tr, LEAD, LEAD_TREAD, shift=(0.02, half_hip))
    q[tr.model.index("hip_adduction_l")] = np.arctan(half_hip / tr.model.info["standing_hip_height"])
    return q


def test_torque_limits(tr):
    q = _over_left_foot(tr)
    assert worst(tr, "ss", "torque_limits", q) == 0.0
    qdd = np.full(tr.model.n_dof, 60.0)
    qdd[:6] = 0.0
    assert worst(tr, "ss", "torque_limits", q, qdd=qdd) > 10.0


def test_torque_limits_follow_the_strength_surfaces_or_the_constant_limits(tr):
    """With surfaces a hip, knee or ankle has two rows, τ − S⁺(q, q̇) ≤ 0 ≤ τ + S⁻(q, q̇): a
    straight knee's extensors are far weaker than a bent one's, and both below its constant
    limit; every other DOF keeps one row between its constant limits, and with ``strength =
    "constant"`` every DOF does."""
    surface = read_task(EXAMPLE, ["terms.torque_limits.strength=surface"])
    tr = Transcription(tr.model, dataclasses.replace(surface, discretization=tr.task.discretization), dynamic=True)
    rows = {r.label for r in tr.builders["ss"].rows if r.term == "torque_limits"}
    assert {"knee_flexion_l.upper", "knee_flexion_l.lower", "hip_flexion_r.upper"} <= rows
    assert "hip_adduction_l" in rows and "knee_flexion_l" not in rows
    model = tr.model
    k = model.index("knee_flexion_l")
    straight, bent = np.zeros(model.n_dof), np.zeros(model.n_dof)
    bent[k] = np.radians(65.0)
    b = tr.builders["ss"]
    fn = ca.Function("rows", [b.q, b.qd, b.qdd], [ca.vertcat(*[e for e, r in zip(b.check_exprs, b.rows)
                                                              if r.label == "knee_flexion_l.lower"]), b.torques[k]])
    for q in (straight, bent):
        row, tau = (float(v) for v in fn(q, 0 * q, np.zeros(model.n_dof)))
        assert row == pytest.approx(tau - float(strength_limits(model, q, 0 * q)[0][k]))
    extensor = [-float(strength_limits(model, q, 0 * q)[0][k]) for q in (straight, bent)]
    assert extensor[0] < 60.0 < 150.0 < extensor[1] < -model.dofs[k].torque_lower  # N·m
    constant = read_task(EXAMPLE)  # the default: constant limits, the seed's
    constant = dataclasses.replace(constant, discretization=tr.task.discretization)
    rows = {r.label for r in Transcription(model, constant, dynamic=True).builders["ss"].rows
            if r.term == "torque_limits"}
    assert "knee_flexion_l" in rows and "knee_flexion_l.upper" not in rows


def test_zmp(tr):
    over_foot = _over_left_foot(tr)  # the support region stays at the target; the COM is above it
    assert worst(tr, "ss", "zmp", over_foot) == 0.0
    between = placed(tr, LEAD, LEAD_TREAD)  # COM between the feet: outside the single foot
    assert worst(tr, "ss", "zmp", between) > 0.03
    falling = np.zeros(tr.model.n_dof)
    falling[tr.model.index("pelvis_tz")] = -9.81  # free fall: the ground cannot pull
    assert worst(tr, "ss", "zmp", over_foot, qdd=falling) >= 0.3 - 1e-9


def _with_zmp(tr, **params) -> Transcription:
    """The dynamic transcription of ``tr``'s task with the ZMP term's ``params`` changed."""
    task = tr.task
    zmp = {**task.all_terms["zmp"], **params}
    changed = dataclasses.replace(task, terms={**task.terms, "zmp": zmp}, all_terms={**task.all_terms, "zmp": zmp})
    return Transcription(tr.model, changed, dynamic=True)


def test_zmp_normal_force_margin_tightens_the_nodes_only(tr):
    def normal_force_row(transcription):
        return next(r for r in transcription.builders["ss"].rows if r.label == "normal_force")

    default = normal_force_row(tr)  # 0.02 of the weight kept inside [0.3, 1.3] on the nodes
    assert (default.lower, default.upper) == pytest.approx((0.32, 1.28))
    assert (default.true_lower, default.true_upper) == pytest.approx((0.3, 1.3))
    loose = normal_force_row(_with_zmp(tr, normal_force_margin=0.0))
    assert (loose.lower, loose.upper) == pytest.approx((0.3, 1.3))


def test_zmp_max_normal_force_bounds_the_vertical_ground_force(tr):
    over_foot = _over_left_foot(tr)
    assert worst(tr, "ss", "zmp", over_foot) == 0.0
    rising = np.zeros(tr.model.n_dof)
    rising[tr.model.index("pelvis_tz")] = 9.81  # the whole body accelerated up at 1 g: 2 body weights
    assert worst(tr, "ss", "zmp", over_foot, qdd=rising, labels="normal_force") == pytest.approx(0.7, abs=1e-6)
    unbounded = _with_zmp(tr, max_normal_force=np.inf)
    assert worst(unbounded, "ss", "zmp", over_foot, qdd=rising, labels="normal_force") == 0.0
    assert worst(_with_zmp(tr, max_normal_force=1.5), "ss", "zmp", over_foot, qdd=rising,
                 labels="normal_force") == pytest.approx(0.5, abs=1e-6)


def test_the_dense_check_reports_each_unit_of_the_zmp_term(tr):
    checks = dense_check(tr, tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl)))
    zmp = checks["zmp"]
    assert set(zmp.by_unit) == {"m", "× body weight"}  # centre of pressure, normal force
    assert zmp.worst == max(c.worst for c in zmp.by_unit.values()) and zmp.by_unit[zmp.unit].where == zmp.where
    assert zmp.by_unit["× body weight"].where == "normal_force"
    assert set(zmp.as_dict()["by_unit"]) == set(zmp.by_unit)
    assert not checks["torque_limits"].by_unit and "by_unit" not in checks["torque_limits"].as_dict()


@pytest.fixture(scope="module")
def guess(tr):
    """The kinematic first guess of the reduced task: a symmetric, coupled motion."""
    return tr.control_points(kinematic_first_guess(tr.model, tr.task).x)


def test_symmetry_and_coupling_and_joint_limits(tr, guess):
    m = tr.model
    col = {d.name: i - N_GLOBAL for i, d in enumerate(m.dofs)}
    checks = dense_check(tr, tr.decision_vector(guess))
    assert checks["symmetry"].worst < 1e-6
    assert checks["joint_limits"].worst == 0.0
    assert checks["arm_leg_coupling"].worst < 1e-6
    k = tr.task.all_terms["arm_leg_coupling"]["gain"]
    uncoupled = guess.copy()
    uncoupled[:, col["shoulder_flexion_r"]] += 0.2 * k
    assert dense_check(tr, tr.decision_vector(uncoupled))["arm_leg_coupling"].worst == pytest.approx(0.2 * k, rel=1e-3)
    bent = guess.copy()
    bent[3, col["knee_flexion_r"]] = 5.0  # the profile peaks beyond 135°
    assert dense_check(tr, tr.decision_vector(bent))["joint_limits"].worst > 0.1
    moved = guess.copy()
    moved[-2:, col["elbow_flexion_r"]] += 0.1  # the end 0.1 rad too far, end velocity unchanged
    assert dense_check(tr, tr.decision_vector(moved))["symmetry"].worst == pytest.approx(0.1, abs=1e-5)

def test_global_dof_limits_are_node_rows(tr):
    q = placed(tr, LEAD, LEAD_TREAD)
    assert worst(tr, "ss", "joint_limits", q, labels="pelvis_ry") == 0.0
    upper = tr.model.dofs[tr.model.index("pelvis_ry")].upper
    q[tr.model.index("pelvis_ry")] = upper + 0.1
    assert worst(tr, "ss", "joint_limits", q, labels="pelvis_ry") == pytest.approx(0.1)
    assert all(r.nlp for r in tr.builders["ss"].rows if r.term == "joint_limits")


def test_strike_knee_flexion(tr, guess):
    """Off by default (not in the seed); on, the leading knee's first control point — its
    angle at the strike, t = 0 — is bounded, and the dense check reads that angle."""
    col = {d.name: i - N_GLOBAL for i, d in enumerate(tr.model.dofs)}
    task = dataclasses.replace(tr.task, terms={**tr.task.terms, "strike_knee_flexion": {"min_deg": 60.0}})
    on = Transcription(tr.model, task, dynamic=True)
    first = col["knee_flexion_l"] * on.n_ctrl  # x = vec(P), P (n_ctrl, n_joint)
    assert on.bounds()[0][first] == pytest.approx(np.radians(60.0))
    assert tr.bounds()[0][first] < np.radians(60.0)
    straight, bent = guess.copy(), guess.copy()
    straight[0, col["knee_flexion_l"]] = np.radians(10.0)
    bent[0, col["knee_flexion_l"]] = np.radians(65.0)
    check = dense_check(on, on.decision_vector(straight))["strike_knee_flexion"]
    assert check.enabled and not check.ok and check.worst == pytest.approx(np.radians(50.0))
    assert dense_check(on, on.decision_vector(bent))["strike_knee_flexion"].worst == 0.0
    assert not dense_check(tr, tr.decision_vector(straight))["strike_knee_flexion"].enabled


def test_stair_penetration_finds_the_deepest_sole_point(tr, guess):
    """Against a point-by-point pass over the check times: the stance knee bent 0.8 rad more
    drops the body and the trailing foot into the stairs."""
    from predyn.dynamics.kinematics import link_poses, point_position
    from predyn.optim.check import check_times, stair_penetration
    from predyn.optim.plan import SOLE

    before = stair_penetration(tr, tr.decision_vector(guess))["depth"]  # a few mm: the reduced first guess
    dipped = guess.copy()
    dipped[2:4, tr.model.index("knee_flexion_l") - N_GLOBAL] += 0.8  # the stance knee: the body sinks
    x = tr.decision_vector(dipped)
    found = stair_penetration(tr, x)
    times = check_times(tr)
    q = tr.profiles(x, times)[0]
    points = [fp for fp in tr.model.foot_points if fp.name[:-2] in SOLE]
    depth = {(k, fp.name): tr.plan.stairs.surface_height(p[0]) - p[2]
             for k in range(len(times)) for fp, p in
             ((fp, point_position(link_poses(tr.model, q[k])[tr.model.index(fp.link)], fp.offset).ravel())
              for fp in points)}
    (k, name), deepest = max(depth.items(), key=lambda kv: kv[1])
    assert deepest > before + 0.01
    assert found == {"depth": pytest.approx(deepest, abs=1e-12), "time": times[k], "point": name}


def test_torque_limit_rows_with_a_node_stride_sit_on_those_grid_nodes_the_contact_nodes_and_the_refined_ones():
    small = Discretization(control_points=6, nodes=11, check_factor=4, double_support_nodes=2, refine=0)
    task = read_task(EXAMPLE, ["terms.torque_limits.node_stride=2"])
    task = dataclasses.replace(task, discretization=small)
    tr = Transcription(load_model(), task, dynamic=True)
    grid = list(tr.grid_times)
    expected = {k for k, t in enumerate(tr.times) if grid.index(t) % 2 == 0} | tr.contact_nodes
    assert tr.torque_nodes == expected and len(expected) < len(tr.times)  # some nodes go without

    def torque_row_times(t: Transcription) -> set[float]:
        return {row.time for row in t.nlp()[3] if row.term == "torque_limits"}

    assert torque_row_times(tr) == {float(tr.times[k]) for k in expected}
    refined = tr.refined((0.123,))
    assert 0.123 in torque_row_times(refined)  # a node refinement adds carries the rows
    assert torque_row_times(tr) <= torque_row_times(refined)  # and the others stay where they were
    every = dataclasses.replace(read_task(EXAMPLE), discretization=small)  # the default: every node
    assert Transcription(load_model(), every, dynamic=True).torque_nodes == set(range(len(tr.times)))
