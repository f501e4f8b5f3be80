"""The built-in first guess at full size: a motion that meets every kinematic term between its nodes too.

On the task's own grid the 0.120 m riser's first guess let the lifting toe pass through edge
1's avoidance cylinder between two nodes (52 mm deep) and then swung that foot up to 1.6 m; the
dynamic solve never converged from there. Full size (31 nodes, 14 control points): the fault
did not show on a reduced grid.
"""

from __future__ import annotations

from pathlib import Path

from predyn.model.io import load_model
from predyn.optim.check import dense_check
from predyn.optim.solvers import CONVERGED
from predyn.optim.transcription import Transcription
from predyn.study import kinematic_first_guess
from predyn.task.config import read_task

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "seed_joints.toml"


def test_the_low_risers_first_guess_keeps_every_kinematic_term_on_the_dense_grid():
    task = read_task(EXAMPLE, ["stairs.step_height=0.120"])
    model = load_model(task.model_file)
    guess = kinematic_first_guess(model, task)
    assert guess.status in CONVERGED
    tr = Transcription(model, task, dynamic=False)
    failed = [c.describe() for c in dense_check(tr, guess.x).values() if c.term in tr.enabled and not c.ok]
    assert not failed
