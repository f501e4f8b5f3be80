"""The task file: every bad input is one clear message, exit code 2, no run directory."""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path

import numpy as np
import pytest

from predyn.cli import main
from predyn.model.io import default_model_path, load_model
from predyn.task.config import Discretization, Objective, SolverOptions, read_task

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_seed_example_reads_with_the_seed_values():
    task = read_task(EXAMPLES / "seed_joints.toml")
    assert (task.stairs.step_length, task.stairs.step_height, task.motion.step_time) == (0.254, 0.165, 0.5)
    assert task.solver.name == "ipopt"
    assert set(task.all_terms) - set(task.terms) == {"strike_knee_flexion"}  # every seed term on; ours off


def test_a_task_file_with_only_the_required_keys_is_the_seed_example(tmp_path):
    """Left-out values take the seed's formulation as shipped in seed_joints.toml (the settings
    every measured variant converged with), so a minimal file solves the same problem the same way."""
    minimal = tmp_path / "minimal.toml"
    minimal.write_text("[stairs]\nstep_length = 0.254\nstep_height = 0.165\n\n[motion]\nstep_time = 0.5\n")
    mine, seed = read_task(minimal), read_task(EXAMPLES / "seed_joints.toml")
    assert (mine.stairs, mine.motion, mine.discretization, mine.objective) == (
        seed.stairs, seed.motion, seed.discretization, seed.objective)
    assert mine.all_terms == seed.all_terms and mine.terms == seed.terms
    assert mine.solver == seed.solver
    # the typed values' own defaults are the file's: code that builds a task gets the same
    assert (mine.solver, mine.discretization, mine.objective) == (SolverOptions(), Discretization(), Objective())


def test_no_stair_avoidance_example_switches_only_that_term_off():
    task = read_task(EXAMPLES / "no_stair_avoidance.toml")
    assert "stair_avoidance" not in task.terms
    assert set(task.all_terms) - set(task.terms) == {"stair_avoidance", "strike_knee_flexion"}



def test_default_example_is_the_seed_case_with_human_joints_under_the_constant_limits():
    """examples/stair_climb.toml, the default, is seed_joints.toml with passive moments and the
    effort over strength, its torques bounded by the seed's constant limits, human_joints.toml's
    limited-memory start (50 iterations), IPOPT's inertia correction from the last shift and ten
    refinement rounds. human_joints.toml is the default with the strength surfaces as the bound,
    under IPOPT's own inertia correction and six rounds (its documented solve)."""
    default, seed = read_task(EXAMPLES / "stair_climb.toml"), read_task(EXAMPLES / "seed_joints.toml")
    assert default.objective == dataclasses.replace(seed.objective, effort="torque_over_strength")
    assert default.passive_moments and not seed.passive_moments
    assert default.terms == seed.terms and default.terms["torque_limits"]["strength"] == "constant"
    assert (default.stairs, default.motion, default.model_file) == (seed.stairs, seed.motion, seed.model_file)
    assert default.discretization == dataclasses.replace(seed.discretization, refine=10) != seed.discretization
    assert default.solver == dataclasses.replace(seed.solver, start_iterations=50, inertia_start="last")
    human = read_task(EXAMPLES / "human_joints.toml")
    limits = dict(default.terms["torque_limits"], strength="surface")
    assert human.terms == {**default.terms, "torque_limits": limits}
    assert human.solver == dataclasses.replace(default.solver, inertia_start="zero")
    assert human.discretization == seed.discretization
    assert (human.objective, human.passive_moments, human.stairs, human.motion) == (
        default.objective, default.passive_moments, default.stairs, default.motion)



def test_human_like_example_changes_only_the_pelvis_roll():
    """examples/human_like.toml is human_joints.toml with a model file that is the shipped male
    with pelvis_rx's range narrowed to ±10°, nothing else."""
    task, seed = read_task(EXAMPLES / "human_like.toml"), read_task(EXAMPLES / "human_joints.toml")
    assert task.objective == seed.objective and task.passive_moments == seed.passive_moments
    assert (task.stairs, task.motion, task.solver, task.discretization, task.terms, task.all_terms) == (
        seed.stairs, seed.motion, seed.solver, seed.discretization, seed.terms, seed.all_terms)
    level = tomllib.loads(Path(task.model_file).read_text())
    shipped = tomllib.loads(default_model_path().read_text())
    roll = [d for d in level["dof"] if d["name"] == "pelvis_rx"]
    assert [d["limits_deg"] for d in roll] == [[-10.0, 10.0]]
    roll[0]["limits_deg"] = [-60.0, 60.0]
    assert level == shipped
    pelvis = load_model(task.model_file).dofs[load_model().index("pelvis_rx")]
    assert (pelvis.lower, pelvis.upper) == pytest.approx((-np.radians(10), np.radians(10)))


BAD = [
    ("[stairs]\n", "[stairs]\ncolour = 1\n", "stairs.colour", "unknown key 'colour'"),
    ("step_height = 0.165", "step_height = 0.35", "stairs.step_height", "outside the allowed range [0.05, 0.3]"),
    ("step_length = 0.254", "step_length = 0.10", "stairs.step_length", "outside the allowed range [0.15, 0.5]"),
    ("step_time = 0.5", "step_time = 0.0", "motion.step_time", "must be positive"),
    ("margin = 0.02", "margin = -0.02", "terms.zmp.margin", "must be at least 0.0, got -0.02"),
    ("max_normal_force = 1.3", "max_normal_force = 0.25", "terms.zmp.max_normal_force",
     "must be above min_normal_force (0.3), got 0.25"),
    ("max_normal_force = 1.3", "max_normal_force = nan", "terms.zmp.max_normal_force",
     "expected a finite number or inf, got nan"),
    ("start_iterations = 50", "start_iterations = -1", "solver.start_iterations", "must be at least 0, got -1"),
    ("step_time = 0.5", "step_time = -1", "motion.step_time", "must be positive"),
    ('name = "ipopt"', 'name = "fmincon"', "solver.name", "'ipopt', 'sqpmethod', 'snopt'"),
    ('name = "ipopt"', 'name = "ipopt"\nstart_from = "ipopt"', "solver.start_from", "not for IPOPT itself"),
    ('name = "ipopt"', 'name = "snopt"\nstart_from = "ipopt_then"', "solver.start_from", "'first_guess', 'ipopt'"),
    ('inertia_start = "last"', 'inertia_start = "first"', "solver.inertia_start", "'zero', 'last'"),
    ("step_length = 0.254       # m, tread\n", "", "stairs.step_length", "required key is missing"),
    ("[discretization]", "[terms.teleport]\nenabled = false\n\n[discretization]", "terms", "unknown term 'teleport'"),
    ("[discretization]", "[terms.strike_knee_flexion]\nenabled = true\nmin_deg = 170\n\n[discretization]",
     "terms.strike_knee_flexion.min_deg", "beyond the knee's range"),
    ("[model]", 'loads = [{ link = "spine4_rotation", mass = 20.0 }]\n\n[model]', "loads", "expected a table"),
    ("[discretization]", "[loads.backpack]\nmass = -1.0\n\n[discretization]", "loads.backpack.mass",
     "outside the allowed range [0.0, 100.0]"),
    ("[discretization]", "[loads.backpack]\nmass = nan\n\n[discretization]", "loads.backpack.mass",
     "expected a finite number"),
    ("[discretization]", '[loads.backpack]\nsegment = "wing"\n\n[discretization]', "loads.backpack.segment",
     "no segment 'wing'"),
    ("[discretization]", "[loads.box]\nmass = 10.0\nposition = [0.9, 0.3]\n\n[discretization]",
     "loads.box.position", "cannot reach"),
    ("[discretization]", '[[loads.force]]\nsegment = "hand_r"\n\n[discretization]', "loads.force #1.force",
     "needs force"),
    ("[discretization]", '[[loads.force]]\nsegment = "hand_r"\ntable = "none.csv"\n\n[discretization]',
     "loads.force #1.table", "cannot read the force table"),
    ('strength = "constant"', 'strength = "constant"\nnode_stride = 0', "terms.torque_limits.node_stride",
     "must be at least 1, got 0"),
    ('strength = "constant"', 'strength = "constant"\nnode_stride = 1.5', "terms.torque_limits.node_stride",
     "expected an integer"),
    ('file = ""', 'file = "nobody.toml"', "model.file", "no such file"),
    ('passive_moments = true', 'passive_moments = "no"', "model.passive_moments", "expected true or false"),
    ('strength = "constant"', 'strength = "muscle"', "terms.torque_limits.strength",
     "'surface', 'constant'"),
    # IPOPT is asked at once, before the first guess: the option and what IPOPT allows are named
    ("tolerance = 1e-4", 'tolerance = 1e-4\noptions = { mu_strategy = "fancy" }', "solver.options.mu_strategy",
     "ipopt refuses 'fancy': not a valid setting; allowed: monotone, adaptive"),
    ("tolerance = 1e-4", "tolerance = 1e-4\noptions = { mu_init = 1e-3, mu_nit = 1e-3 }", "solver.options.mu_nit",
     "No such IPOPT option: mu_nit"),
]


@pytest.mark.parametrize("old,new,key,words", BAD)
def test_bad_task_file(tmp_path, capsys, old, new, key, words):
    text = (EXAMPLES / "stair_climb.toml").read_text()
    assert old in text
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace(old, new, 1))
    out = tmp_path / "run"
    code = main(["solve", str(bad), "--out", str(out), "--quiet"])
    err = capsys.readouterr().err
    assert code == 2
    assert str(bad) in err and key in err and words in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not list(tmp_path.glob(".run*"))


def test_out_dir_that_is_not_a_run_is_refused(tmp_path, capsys):
    out = tmp_path / "precious"
    out.mkdir()
    (out / "thesis.tex").write_text("keep me")
    code = main(["solve", str(EXAMPLES / "stair_climb.toml"), "--out", str(out), "--quiet"])
    assert code == 2 and "not a predyn run directory" in capsys.readouterr().err
    assert (out / "thesis.tex").read_text() == "keep me"


def test_set_changes_only_the_values_it_names():
    """``--set`` is the file with those values changed: the same task as the file edited."""
    seed = read_task(EXAMPLES / "stair_climb.toml")
    changed = read_task(EXAMPLES / "stair_climb.toml", [
        "stairs.step_height=0.2", "terms.stair_avoidance.enabled=false", "solver.name=sqpmethod",
        "solver.options.max_iter=7", "terms.zmp.margin=0.01"])
    assert changed.stairs.step_height == 0.2 and changed.stairs.step_length == seed.stairs.step_length
    assert "stair_avoidance" not in changed.terms and changed.terms["zmp"]["margin"] == 0.01
    assert changed.solver.name == "sqpmethod" and changed.solver.options == {"max_iter": 7}
    assert (changed.motion, changed.discretization, changed.objective) == (seed.motion, seed.discretization, seed.objective)
    assert changed.raw["stairs"]["step_height"] == 0.2 and seed.raw["stairs"]["step_height"] == 0.165  # a copy
    assert changed.overrides[0] == "stairs.step_height=0.2" and seed.overrides == ()
    no_avoidance = read_task(EXAMPLES / "no_stair_avoidance.toml")
    assert read_task(EXAMPLES / "seed_joints.toml", ["terms.stair_avoidance.enabled=false"]).terms == no_avoidance.terms
    assert seed.terms["zmp"]["max_normal_force"] == 1.3  # bounded by default; inf: no bound
    assert read_task(EXAMPLES / "stair_climb.toml", ["terms.zmp.max_normal_force=inf"]).terms["zmp"]["max_normal_force"] == np.inf


@pytest.mark.parametrize("item,key,words", [
    ("stairs.step_height=0.35", "stairs.step_height", "outside the allowed range [0.05, 0.3]"),
    ("stairs.colour=red", "stairs.colour", "unknown key 'colour'"),
    ("stairs.step_height.x=1", "--set stairs.step_height.x=1", "stairs.step_height is a value, not a table"),
    ("step_height", "--set step_height", "expected TABLE.KEY=VALUE"),
])
def test_a_bad_set_is_refused_naming_it(tmp_path, capsys, item, key, words):
    out = tmp_path / "run"
    code = main(["solve", str(EXAMPLES / "stair_climb.toml"), "--out", str(out), "--quiet", "--set", item])
    err = capsys.readouterr().err
    assert code == 2 and f"(with --set {item})" in err and key in err and words in err
    assert "Traceback" not in err and not out.exists()


def test_summary_json_is_strict_when_a_task_says_inf():
    """An unbounded parameter (``max_normal_force = inf``) is echoed as "inf" in summary.json, whose
    text has no NaN or Infinity token (browsers' JSON.parse refuses them)."""
    import json

    from predyn.rundir import json_text

    task = read_task(EXAMPLES / "stair_climb.toml", ["terms.zmp.max_normal_force=inf"])
    text = json_text({"config": task.raw, "objective": np.float64(np.nan), "spans": [1.5, -np.inf]})

    def refuse(token):
        raise AssertionError(f"non-strict JSON token {token}")

    back = json.loads(text, parse_constant=refuse)
    assert back["config"]["terms"]["zmp"]["max_normal_force"] == "inf"
    assert back["objective"] == "nan" and back["spans"] == [1.5, "-inf"]
