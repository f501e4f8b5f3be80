"""The shipped examples, solved at a reduced size: the run directory and its honesty.

Every example config runs here with fewer nodes, control points and iterations, so the
README never goes stale; the assertions hold whether or not the short solve converged.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import pinocchio as pin
import pytest

import predyn
from pinref import PinTwin
from predyn.cli import main
from predyn.dynamics.lagrange import ExternalLoad
from predyn.model.io import load_model
from predyn.model.passive import has_passive
from predyn.model.strength import capacity_share
from predyn.results.balance import COLUMNS as BALANCE_COLUMNS
from predyn.results.figures import run_figures
from predyn.results.run import read_run
from predyn.tables import read_contacts, read_dof_table, read_loads
from predyn.task.config import Objective

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
# the shipped files themselves, made smaller on the command line
REDUCED = ["discretization.control_points=8", "discretization.nodes=11", "discretization.double_support_nodes=2",
           "solver.start_iterations=25", "solver.max_iterations=40", "solver.tolerance=1e-4"]


def set_args(items: list[str]) -> list[str]:
    """``--set ITEM`` for each item."""
    return [arg for item in items for arg in ("--set", item)]


def run_files(out: Path) -> tuple[dict, object, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A run directory's summary, model (model.toml) and its stride: time, angles, velocities and
    active torques (torques.csv), in the model's DOF order."""
    model = load_model(out / "model.toml")
    names = model.dof_names
    t, q = read_dof_table(out / "motion.csv", names)
    _, qd = read_dof_table(out / "velocities.csv", names)
    _, tau = read_dof_table(out / "torques.csv", names)
    return json.loads((out / "summary.json").read_text()), model, t, q, qd, tau


@pytest.fixture(scope="module", params=sorted(p.name for p in EXAMPLES.glob("*.toml")))
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(request.param.replace(".toml", "")) / "run"
    err, said = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(said):
        code = main(["solve", str(EXAMPLES / request.param), "--out", str(out), *set_args(REDUCED)])
    return code, out, request.param, err.getvalue() + said.getvalue()


def test_run_directory_is_complete_and_honest(run):
    code, out, _, _ = run
    files = {p.name for p in out.iterdir()}
    assert {"summary.json", "motion.csv", "velocities.csv", "accelerations.csv", "torques.csv",
            "contacts.csv", "model.urdf"} <= files
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] in ("optimal", "failed")
    solver = summary["config"].get("solver", {}).get("name", "ipopt")
    converged_word = "SNOPT info 1" if solver == "snopt" else "Solve_Succeeded"  # each solver's own word
    assert (summary["status"] == "optimal") == summary["solver_status"].startswith(converged_word)
    success = summary["status"] == "optimal" and summary["check_ok"]
    assert code == (0 if success else 1)
    assert ("FAILED" in files) == (not success)
    assert summary["n_dof"] == 55 and summary["iterations"] >= 1
    assert summary["overrides"] == REDUCED and summary["config"]["discretization"]["nodes"] == 11
    # "objective" is the effort the task minimized; "torque_effort" ∫ Σ τ² dt whichever it was
    measure = summary["objective_terms"]["effort"]["measure"]
    assert measure == summary["config"].get("objective", {}).get("effort", Objective().effort)
    if measure == "torque":
        assert summary["torque_effort"]["value"] == pytest.approx(summary["objective"], rel=1e-8)
    else:
        assert summary["torque_effort"]["value"] > 0 and summary["objective_unit"].startswith("s ")
    for solve in (summary, summary["first_guess"]):  # the seconds by part add up to the solve's
        parts = solve["solve_time_parts_s"]
        assert set(parts) == {"values", "first_derivatives", "hessian", "solver"} and min(parts.values()) >= 0
        assert sum(parts.values()) == pytest.approx(solve["solve_time_s"], rel=1e-9)
        assert parts["hessian"] > 0 and parts["first_derivatives"] > 0  # exact Hessians, node derivatives
    rounds = summary["rounds"]  # the solve and each refinement round, with its own numbers, add up
    kept = summary["motion_round"]  # the round whose motion the files hold
    assert rounds and kept in (len(rounds) - 1, len(rounds) - 2)
    assert rounds[kept]["solver_status"] == summary["solver_status"]
    assert sum(r["iterations"] for r in rounds) == summary["iterations"]
    assert sum(len(r["added_times"]) for r in rounds[:kept + 1]) == len(summary["refined_nodes"])
    assert set(summary["max_violation"]) >= {"torque_limits", "zmp", "stair_avoidance", "symmetry",
                                               "self_avoidance", "joint_limits", "soft_impact"}
    if "FAILED" in files:
        failed = [n for n, c in summary["max_violation"].items() if c["enabled"] and not c["ok"]]
        text = (out / "FAILED").read_text()
        assert all(name in text for name in failed)
    assert not list(out.parent.glob(".run.partial-*"))
    for page in ("report.html", "viewer.html"):  # written in a temporary folder, they name the run's own
        text = (out / page).read_text()
        assert ".partial-" not in text and "run" in text
    assert "<h1>predyn run: run</h1>" in (out / "report.html").read_text()


def test_summary_follows_its_shipped_schema(run):
    """summary.json validates against predyn/data/summary.schema.json (JSON Schema 2020-12), whether
    the short solve converged or not; the schema refuses a summary without a status, with an
    unknown one, or with a positive work below zero — so it says something."""
    _, out, _, _ = run
    schema = json.loads((Path(predyn.__file__).parent / "data" / "summary.schema.json").read_text())
    validator = jsonschema.Draft202012Validator(schema)
    summary = json.loads((out / "summary.json").read_text())
    validator.validate(summary)
    broken = [{k: v for k, v in summary.items() if k != "status"}, {**summary, "status": "converged"},
              {**summary, "work": {**summary["work"], "total": {**summary["work"]["total"], "positive": -1.0}}}]
    assert all(not validator.is_valid(b) for b in broken)


def test_stride_files_follow_the_contract(run):
    _, out, _, _ = run
    summary = json.loads((out / "summary.json").read_text())
    names = [d["name"] for d in summary["dofs"]]
    t, q = read_dof_table(out / "motion.csv", names)
    header = (out / "motion.csv").read_text().splitlines()[0].split(",")
    assert header == ["time", *names]
    step = summary["step_time"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(2 * step)
    assert np.max(np.diff(t)) <= 0.01 + 1e-12  # ≥ 100 Hz
    k = int(np.argmin(np.abs(t - step)))  # the mirrored step starts where the first ends
    i_tx = names.index("pelvis_tx")
    # the end of each step lies one tread ahead, up to the symmetry violation the run reports
    slack = summary["max_violation"]["symmetry"]["worst"] + 1e-9
    assert abs(q[-1, i_tx] - q[0, i_tx] - 2 * summary["stairs"]["step_length"]) <= slack
    assert abs(q[k, i_tx] - q[0, i_tx] - summary["stairs"]["step_length"]) <= slack


def test_gait_numbers_are_those_of_the_files(run):
    """summary.json's gait block, recomputed from motion.csv, contacts.csv and the net joint
    moments: torques.csv (active) plus passive_torques.csv."""
    _, out, _, _ = run
    summary = json.loads((out / "summary.json").read_text())
    gait, names, mass = summary["gait"], [d["name"] for d in summary["dofs"]], summary["body_mass"]
    t, q = read_dof_table(out / "motion.csv", names)
    _, tau = read_dof_table(out / "torques.csv", names)
    if (out / "passive_torques.csv").exists():
        tau = tau + read_dof_table(out / "passive_torques.csv", names)[1]
    assert gait["at_strike_deg"]["knee_flexion"] == pytest.approx(np.degrees(q[0, names.index("knee_flexion_l")]))
    stance = t <= summary["step_time"] + summary["double_support_time"] + 1e-9
    knee = -tau[:, names.index("knee_flexion_l")] / mass
    assert gait["peak_moment_N_m_per_kg"]["knee_extensor_stance"] == pytest.approx(np.max(knee[stance]))
    assert gait["peak_moment_N_m_per_kg"]["knee_extensor_cycle"] == pytest.approx(np.max(knee))
    fz: dict[float, float] = {}
    for c in read_contacts(out / "contacts.csv"):
        fz[c["time"]] = fz.get(c["time"], 0.0) + c["fz"]
    weight = mass * 9.81
    both = [f / weight for f in fz.values()]
    spans = gait["vertical_ground_force_bw"]
    assert min(spans["double_support"][0], spans["single_support"][0]) == pytest.approx(min(both), rel=1e-6)
    assert max(spans["double_support"][1], spans["single_support"][1]) == pytest.approx(max(both), rel=1e-6)


def test_torques_are_recomputed_by_an_independent_engine(run):
    """Only the files and Pinocchio on the run's own model.urdf (a backpack a fixed body of it):
    the torques with contacts.csv and loads.csv (a box's grips, external forces) are the active
    torques plus the passive ones, and the ground balances the body and its loads."""
    _, out, _, _ = run
    model = load_model(out / "model.toml")
    twin = PinTwin(model, urdf=(out / "model.urdf").read_text())
    names = model.dof_names
    t, q = read_dof_table(out / "motion.csv", names)
    _, qd = read_dof_table(out / "velocities.csv", names)
    _, qdd = read_dof_table(out / "accelerations.csv", names)
    _, tau = read_dof_table(out / "torques.csv", names)
    if has_passive(model):  # the shipped model's hips, knees and ankles, unless the task switched them off
        _, passive = read_dof_table(out / "passive_torques.csv", names)
        assert np.max(np.abs(passive)) > 1.0
        tau = tau + passive
    else:
        assert not (out / "passive_torques.csv").exists()
    rows = [{"mx": 0.0, "my": 0.0, **c} for c in read_contacts(out / "contacts.csv")]
    if (out / "loads.csv").exists():
        rows += read_loads(out / "loads.csv")
    from predyn.dynamics.kinematics import link_poses

    for k in range(0, len(t), 17):
        loads = []
        for row in (c for c in rows if abs(c["time"] - t[k]) < 1e-9):
            pose = link_poses(model, q[k])[model.index(row["link"])]
            world = np.array([row["px"], row["py"], row["pz"]])
            loads.append(ExternalLoad(row["link"], pose[:3, :3].T @ (world - pose[:3, 3]),
                                      np.array([row["fx"], row["fy"], row["fz"]]),
                                      np.array([row["mx"], row["my"], row["mz"]])))
        ref = twin.rnea(q[k], qd[k], qdd[k], loads)
        assert np.max(np.abs(ref - tau[k])) <= 1e-6 * max(1.0, np.max(np.abs(ref)))
        assert np.max(np.abs(ref[:6])) <= 1e-6 * model.total_mass * 9.81  # the ground balances the body


def test_capacity_is_the_active_torque_over_the_strength_of_the_files(run):
    """capacity.csv and summary.json's capacity, recomputed from motion.csv, velocities.csv,
    torques.csv and the run's model.toml: |τ| over the strength in τ's direction."""
    _, out, _, _ = run
    summary, model, t, q, qd, tau = run_files(out)
    names = model.dof_names
    header = (out / "capacity.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "knee_flexion_l" in header and "pelvis_tx" not in header
    _, shares = read_dof_table(out / "capacity.csv", header[1:])
    expected = np.nan_to_num(capacity_share(model, q, qd, tau)[:, [names.index(n) for n in header[1:]]])
    np.testing.assert_allclose(shares, expected, rtol=1e-9, atol=1e-12)
    peak = summary["capacity"]["peak"]
    assert peak["peak"] == pytest.approx(np.max(shares)) and peak["dof"] == header[1 + int(np.argmax(shares.max(axis=0)))]
    assert summary["capacity"]["dofs"]["knee_flexion_l"]["strength"] == "surface"
    report = (out / "report.html").read_text()
    assert "Demand as a share of strength" in report and peak["dof"] in report


def test_joint_powers_and_the_energy_balance_of_the_files(run):
    """powers.csv is each joint's net moment (torques.csv + passive_torques.csv) times its velocity;
    summary.json's work adds up, and the joints' net work with the ground's and the loads' is the
    body's energy gain over the stride, twice that of the first step (the second mirrors it), its
    kinetic and potential energy from Pinocchio on the run's model.urdf — whether or not the short
    solve met its constraints."""
    _, out, _, _ = run
    summary, model, t, q, qd, tau = run_files(out)
    names = model.dof_names
    if (out / "passive_torques.csv").exists():
        tau = tau + read_dof_table(out / "passive_torques.csv", names)[1]
    header = (out / "powers.csv").read_text().splitlines()[0].split(",")
    joints = [d.name for d in model.dofs if d.actuated]
    assert header == ["time", *joints]
    _, power = read_dof_table(out / "powers.csv", joints)
    cols = [names.index(n) for n in joints]
    np.testing.assert_allclose(power, tau[:, cols] * qd[:, cols], rtol=1e-12, atol=1e-9)
    work = summary["work"]
    assert work["total"]["positive"] == pytest.approx(sum(w["positive"] for w in work["dofs"].values()))
    assert work["total"]["net"] == pytest.approx(work["total"]["positive"] + work["total"]["negative"])
    first = t <= summary["step_time"] + 1e-9  # the peaks of a side over the stride: its and its twin's first step
    knees = power[first][:, [joints.index("knee_flexion_l"), joints.index("knee_flexion_r")]]
    for side in ("knee_flexion_l", "knee_flexion_r"):
        assert work["dofs"][side]["peak_generation_W"] == pytest.approx(max(np.max(knees), 0.0))
        assert work["dofs"][side]["peak_absorption_W"] == pytest.approx(min(np.min(knees), 0.0))
    assert set(work["external"]) == ({"ground", "loads"} if (out / "loads.csv").exists() else {"ground"})
    twin = PinTwin(model, urdf=(out / "model.urdf").read_text())
    k = int(np.argmin(np.abs(t - summary["step_time"])))

    def energy(i: int) -> float:
        at, v = twin.vec(q[i]), twin.vec(qd[i])
        return pin.computeKineticEnergy(twin.pm, twin.pd, at, v) + pin.computePotentialEnergy(twin.pm, twin.pd, at)

    gain = 2 * (energy(k) - energy(0))
    assert work["total"]["net"] + sum(work["external"].values()) == pytest.approx(gain, rel=1e-3)
    figures = run_figures(read_run(out))  # what predyn compare and sweeps read off the files
    assert figures["positive_work"] == pytest.approx(work["total"]["positive"], rel=1e-9)
    assert figures["positive_work_knee_flexion"] == pytest.approx(work["dofs"]["knee_flexion_l"]["positive"], rel=1e-9)
    report = (out / "report.html").read_text()  # the report's work table and power plot
    assert "Joint work over the stride" in report and "Joint powers" in report and (out / "joint_powers.png").is_file()
    weight = model.total_mass * np.linalg.norm(model.gravity)  # the nominal gain: two risers
    assert work["potential_energy_gain"] == pytest.approx(2 * weight * summary["stairs"]["step_height"])


def test_balance_is_newton_euler_of_the_files(run, tmp_path):
    """balance.csv's angular momentum about the centre of mass and its rate, the external moment of
    contacts.csv and loads.csv about it, are Pinocchio's centroidal momentum and its time variation
    on model.urdf (Newton–Euler for the whole body holds at every sample, converged or not);
    summary.json's balance is that of the file; `predyn inverse` on a copy writes the same file."""
    _, out, _, _ = run
    summary, model, t, q, qd, _ = run_files(out)
    _, qdd = read_dof_table(out / "accelerations.csv", model.dof_names)
    header = (out / "balance.csv").read_text().splitlines()[0].split(",")
    assert tuple(header) == BALANCE_COLUMNS
    table = np.loadtxt(out / "balance.csv", delimiter=",", skiprows=1)
    col = {name: k for k, name in enumerate(BALANCE_COLUMNS)}
    np.testing.assert_allclose(table[:, 0], t, atol=1e-12)
    twin = PinTwin(model, urdf=(out / "model.urdf").read_text())
    momentum = table[:, [col[f"angular_momentum_{a}"] for a in "xyz"]]
    moment = table[:, [col[f"external_moment_{a}"] for a in "xyz"]]
    for k in range(0, len(t), 7):
        pin.computeCentroidalMomentumTimeVariation(twin.pm, twin.pd, twin.vec(q[k]), twin.vec(qd[k]), twin.vec(qdd[k]))
        np.testing.assert_allclose(table[k, [col["com_x"], col["com_y"], col["com_z"]]], twin.pd.com[0], atol=1e-9)
        np.testing.assert_allclose(momentum[k], twin.pd.hg.angular, atol=1e-8)
        np.testing.assert_allclose(moment[k], twin.pd.dhg.angular, atol=1e-6 * max(1.0, np.abs(moment).max()))
    balance = summary["balance"]
    for axis, k in zip("xyz", range(3)):
        assert balance["angular_momentum_range"][axis] == pytest.approx([momentum[:, k].min(), momentum[:, k].max()])
    assert balance["com_lateral_range"] == pytest.approx([table[:, col["com_y"]].min(), table[:, col["com_y"]].max()])
    margin = balance["lateral_margin_of_stability"]
    assert margin is not None and margin["stance_foot"] in ("l", "r")
    assert "Balance (balance.csv)" in (out / "report.html").read_text() and (out / "balance.png").is_file()
    assert run_figures(read_run(out))["lateral_margin_of_stability"] == pytest.approx(margin["least"])
    copy = tmp_path / "copy"
    shutil.copytree(out, copy)
    (copy / "balance.csv").unlink()
    with contextlib.redirect_stdout(io.StringIO()):
        assert main(["inverse", str(copy)]) == 0
    np.testing.assert_allclose(np.loadtxt(copy / "balance.csv", delimiter=",", skiprows=1), table, rtol=1e-12, atol=1e-12)


def test_progress_says_each_phase_and_the_outcome(run):
    """Not quiet: the first guess's status, the iterations (a line every 25 into a pipe),
    and the final line with the solver status and the check."""
    code, out, _, text = run
    summary = json.loads((out / "summary.json").read_text())
    first = summary["first_guess"]
    assert f"first guess: {first['solver_status']}, {first['iterations']} iterations" in text
    assert re.search(r"iter +0 +objective", text) and re.search(r"iter +25 +objective", text)
    last = text.strip().splitlines()[-1]
    assert f"{summary['solver_status']}, {summary['iterations']} iterations" in last
    passed = summary["status"] == "optimal" and summary["check_ok"]
    assert last.startswith("passed: " if passed else "FAILED: ")


def test_sqpmethod_solves_the_stair_problem_and_reports_its_own_status(tmp_path):
    """CasADi's SQP method gets the same NLP and derivatives as IPOPT (they used to be
    refused as unknown options) and says itself that 3 iterations did not converge."""
    out = tmp_path / "run"
    sqp = [*REDUCED, "solver.name=sqpmethod", "solver.max_iterations=3", "solver.hessian=limited-memory"]
    with contextlib.redirect_stderr(io.StringIO()):
        code = main(["solve", str(EXAMPLES / "seed_joints.toml"), "--out", str(out), "--quiet", *set_args(sqp)])
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1 and (out / "FAILED").exists()
    assert summary["solver"] == "sqpmethod" and summary["status"] == "failed"
    assert summary["solver_status"] == "Maximum_Iterations_Exceeded" and summary["iterations"] == 3
