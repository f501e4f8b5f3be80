"""``predyn solve --start RUN_DIR``: the first guess fitted to an earlier run's motion."""

from __future__ import annotations

import contextlib
import io
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from predyn.cli import main
from predyn.model.io import load_model
from predyn.optim.earlier import STATE_FILE, fitted_start, read_earlier_run, start_multipliers
from predyn.optim.transcription import Transcription
from predyn.task.config import read_task
from predyn.tables import read_dof_table

CONFIG = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"
SMALL = ["discretization.control_points=8", "discretization.nodes=11", "discretization.double_support_nodes=2",
         "solver.start_iterations=0", "solver.max_iterations=5", "discretization.refine=0"]


def solve(out: Path, items: list[str], *extra: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(err):
        code = main(["solve", str(CONFIG), "--out", str(out), *[a for i in items for a in ("--set", i)], *extra])
    return code, err.getvalue()


@pytest.fixture(scope="module")
def earlier(tmp_path_factory) -> Path:
    """A short (unconverged) reduced solve: its motion is what the next run starts from."""
    out = tmp_path_factory.mktemp("earlier") / "run"
    solve(out, SMALL, "--quiet")
    return out


def test_the_fit_gives_an_earlier_run_of_the_same_task_back(earlier):
    """Same step time, double support and control points: the fitted start reproduces the
    earlier motion, the stance root's global DOFs included."""
    model = load_model()
    tr = Transcription(model, read_task(str(CONFIG), SMALL), dynamic=True)
    start = read_earlier_run(earlier, model)
    x, rms = fitted_start(start, tr)
    assert rms < 1e-9
    times, q = read_dof_table(earlier / "motion.csv", model.dof_names)
    first = times <= tr.plan.step_time + 1e-12
    assert np.max(np.abs(tr.profiles(x, times[first])[0] - q[first])) < 1e-8
    # every row of the same problem keeps its multiplier, the bounds theirs
    saved = json.loads((earlier / STATE_FILE).read_text())
    lam_g, lam_x = start_multipliers(start, tr)
    assert len(lam_g) == len(saved["rows"]["multiplier"]) and np.array_equal(lam_g, saved["rows"]["multiplier"])
    assert np.array_equal(tr.control_points(lam_x), saved["bound_multipliers"]) and np.any(lam_g != 0)
    # a longer step with the same shares: its grid is the earlier one stretched, so every row maps
    longer = Transcription(model, read_task(str(CONFIG), [*SMALL, "motion.step_time=0.6"]), dynamic=True)
    assert np.array_equal(start_multipliers(start, longer)[0], saved["rows"]["multiplier"])


def test_a_variant_starts_from_the_earlier_motion_and_says_so(earlier, tmp_path):
    """A longer step from the earlier run: the time map stretches it (the fit is then not
    exact but close), the summary names the run, the progress says where the guess came from."""
    out = tmp_path / "variant"
    code, text = solve(out, [*SMALL, "motion.step_time=0.6", "solver.max_iterations=2"], "--start", str(earlier))
    summary = json.loads((out / "summary.json").read_text())
    first = summary["first_guess"]
    assert first["from_run"] == str(earlier) and first["from_run_step_time"] == 0.5
    assert 0.0 < first["fit_rms_rad"] < 0.05 and "solver_status" not in first and first["multipliers"]
    assert f"first guess: the motion of {earlier}" in text and "with the run's multipliers" in text
    assert code == 1 and summary["solver_status"] == "Maximum_Iterations_Exceeded" and summary["iterations"] == 2


def test_without_a_solver_state_the_motion_alone_starts_the_solve(earlier, tmp_path):
    start = _broken_copy(earlier, tmp_path, lambda run: (run / STATE_FILE).unlink())
    out = tmp_path / "variant"
    code, text = solve(out, [*SMALL, "solver.max_iterations=1"], "--start", str(start))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["first_guess"]["multipliers"] is False and "without multipliers (the run kept none)" in text
    assert summary["iterations"] == 1 and (out / STATE_FILE).exists()


def test_multipliers_of_another_objective_are_not_carried(earlier, tmp_path):
    """They price the earlier run's objective: a task minimizing another starts from the motion alone."""
    out = tmp_path / "variant"
    code, text = solve(out, [*SMALL, "objective.effort=torque_over_limit", "solver.max_iterations=1"],
                       "--start", str(earlier))
    summary = json.loads((out / "summary.json").read_text())
    assert summary["first_guess"]["multipliers"] is False and "the run minimized another objective" in text
    assert json.loads((out / STATE_FILE).read_text())["objective"] == {"effort": "torque_over_limit", "smoothness": 1e-7}


def _broken_copy(earlier: Path, tmp_path: Path, change) -> Path:
    copy = tmp_path / "broken"
    shutil.copytree(earlier, copy)
    change(copy)
    return copy


def _drop_column(run: Path) -> None:
    lines = (run / "motion.csv").read_text().splitlines()
    header = lines[0].split(",")
    k = header.index("knee_flexion_r")
    (run / "motion.csv").write_text("\n".join(",".join(f for i, f in enumerate(line.split(",")) if i != k)
                                              for line in lines) + "\n")


def _no_step_time(run: Path) -> None:
    summary = json.loads((run / "summary.json").read_text())
    del summary["step_time"]
    (run / "summary.json").write_text(json.dumps(summary))


@pytest.mark.parametrize("change, said", [
    (lambda run: (run / "summary.json").unlink(), "is not a run directory"),
    (_drop_column, "motion.csv: header: missing column 'knee_flexion_r'"),
    (_no_step_time, "summary.json: step_time: None is not a positive time"),
    (lambda run: (run / STATE_FILE).write_text('{"rows": '), "solver_state.json: cannot be read as a predyn solver state"),
])
def test_a_start_that_is_not_a_usable_run_is_refused_before_any_work(earlier, tmp_path, change, said):
    out = tmp_path / "out"
    code, text = solve(out, SMALL, "--start", str(_broken_copy(earlier, tmp_path, change)))
    assert code == 2 and said in text and "Traceback" not in text
    assert not out.exists()
