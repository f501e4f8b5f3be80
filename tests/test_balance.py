"""Whole-body balance (``predyn.results.balance``): the centre of mass and the angular momentum
against Pinocchio's, the external moment, the net centre of pressure, the CMP and the XCoM by
their definitions, and the lateral margin of stability's sign."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from conftest import random_state
from pinref import PinTwin
from predyn.results.balance import (COLUMNS, balance_summary, balance_table, centroidal_state, external_moment,
                                    ground_points, lateral_border, stance_feet)
from predyn.task.stairs import standing_q


def test_centre_of_mass_and_angular_momentum_are_pinocchios(model, rng):
    """Pinocchio's centroidal momentum (world axes at the centre of mass) on random states."""
    twin = PinTwin(model)
    states = [random_state(model, rng)[:2] for _ in range(4)]
    q, qd = np.array([s[0] for s in states]), np.array([s[1] for s in states])
    com, velocity, momentum = centroidal_state(model, q, qd)
    for k in range(len(q)):
        hg = pin.computeCentroidalMomentum(twin.pm, twin.pd, twin.vec(q[k]), twin.vec(qd[k]))
        np.testing.assert_allclose(com[k], twin.pd.com[0], atol=1e-12)
        np.testing.assert_allclose(velocity[k], twin.pd.vcom[0], atol=1e-12)
        np.testing.assert_allclose(momentum[k], hg.angular, atol=1e-11)
        assert np.linalg.norm(momentum[k]) > 0.1  # a moving body: the check is not 0 = 0


def test_the_external_moment_is_the_wrenches_about_the_centre_of_mass():
    time = np.array([0.0, 0.1])
    com = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    through = (0.0, "foot", np.array([1.0, 2.0, 3.0]), np.array([-1.0, -2.0, -2.0]), np.zeros(3))  # along its line
    couple = (0.1, "hand", np.array([0.0, 0.0, 10.0]), np.array([0.5, 0.0, 1.0]), np.array([0.0, 0.0, 2.0]))
    moment = external_moment(time, com, [through, couple])
    np.testing.assert_allclose(moment[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(moment[1], [0.0, -5.0, 2.0])


def test_the_net_centre_of_pressure_weighs_each_foot_by_its_push():
    time = np.array([0.0])
    feet = [(0.0, "l", np.array([0.0, 0.0, 300.0]), np.array([0.4, 0.1, 0.33]), np.zeros(3)),
            (0.0, "r", np.array([0.0, 0.0, 100.0]), np.array([0.0, -0.1, 0.165]), np.zeros(3))]
    force, cop = ground_points(time, feet)
    np.testing.assert_allclose(force[0], [0.0, 0.0, 400.0])
    np.testing.assert_allclose(cop[0], [0.3, 0.05, 0.28875])
    rows = [[t, foot, "link", *f, *p, m[2]] for t, foot, f, p, m in feet]  # contacts.csv's order
    assert stance_feet(time, rows) == [None]  # both feet loaded
    assert stance_feet(time, [*rows[:1], [0.0, "r", "link", 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0]]) == ["l"]


def test_cmp_is_the_cop_when_the_ground_pushes_through_the_centre_of_mass(model):
    """A body at rest: XCoM = CoM; a ground force along the line from the CoP to the CoM leaves the
    CMP on the CoP (no moment about the CoM), a sideways force moves it."""
    q = standing_q(model)[None, :]
    qd = np.zeros_like(q)
    com = centroidal_state(model, q, qd)[0][0]
    cop = np.array([com[0] + 0.05, com[1] - 0.02, 0.0])
    along = 700.0 * (com - cop) / (com - cop)[2]
    for force, cmp in ((along, cop[:2]), (np.array([0.0, 70.0, 700.0]), com[:2] - np.array([0.0, 0.1]) * com[2])):
        table = balance_table(model, np.array([0.0]), q, qd, [(0.0, "ankle_inversion_l", force, cop, np.zeros(3))], [])
        row = dict(zip(COLUMNS, table[0]))
        np.testing.assert_allclose([row["cmp_x"], row["cmp_y"]], cmp, atol=1e-12)
        np.testing.assert_allclose([row["xcom_x"], row["xcom_y"]], com[:2], atol=1e-12)
        np.testing.assert_allclose([row["cop_x"], row["cop_y"], row["cop_z"]], cop, atol=1e-12)


@pytest.mark.parametrize("foot", ["l", "r"])
def test_the_lateral_margin_is_positive_inside_the_stance_foot(model, foot):
    """Standing on one foot with the XCoM at the body's midline: the margin is the foot's lateral
    border's distance from it, positive on either side; past the border it turns negative."""
    q = standing_q(model)
    (border,) = lateral_border(model, q[None, :], foot)
    assert (border > 0.05) == (foot == "l") and (border < -0.05) == (foot == "r")
    stance = [[0.0, foot, "ankle_inversion_" + foot, 0.0, 0.0, 700.0, 0.0, border * 0.8, 0.0, 0.0]]
    for xcom_y, sign in ((0.0, 1.0), (1.5 * border, -1.0)):
        table = np.zeros((1, len(COLUMNS)))
        table[0, COLUMNS.index("xcom_y")] = xcom_y
        margin = balance_summary(model, table, q[None, :], stance)["lateral_margin_of_stability"]
        assert margin["stance_foot"] == foot
        assert np.sign(margin["least"]) == sign
        assert abs(margin["least"]) == pytest.approx(abs(border - xcom_y))


def test_a_run_reads_its_balance_file_and_computes_it_without_one(tmp_path):
    """``Run.balance``: the rows ``predyn inverse`` writes (NaN where nothing is on the ground,
    read back as NaN), and the same rows computed from the motion for a run without the file."""
    from fakerun import fake_run
    from predyn.cli import main
    from predyn.results.run import read_run

    path = fake_run(tmp_path / "run")
    contacts = (path / "contacts.csv").read_text().splitlines()
    fields = contacts[3].split(",")
    fields[5] = "0.0"  # fz: the foot carries nothing at the third sample
    (path / "contacts.csv").write_text("\n".join([*contacts[:3], ",".join(fields), *contacts[4:]]) + "\n")
    computed = read_run(path).balance
    assert np.isnan(computed[2, COLUMNS.index("cop_x")]) and not np.isnan(computed[3, COLUMNS.index("cop_x")])
    assert main(["inverse", str(path)]) == 0
    read = read_run(path).balance
    np.testing.assert_array_equal(read, computed)  # NaN where NaN, every number to its last digit
