"""Run one study in a fresh Python process, with the predyn of a given checkout.

The benchmarks compare versions alternating in one run (this checkout and, say, a git
worktree of an older commit beside it): each study runs in its own process with the
checkout on ``PYTHONPATH`` and prints one JSON line, which :func:`run_in` returns.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

# argv: "summary" or "bare" (whether to write the run directory, as `predyn solve` does, and read
# its summary.json), an earlier run directory to start from or "-", the task file, then its --set
# items; prints one JSON line. Older versions lack some of what is read here (the timing parts,
# the gait block), hence the getattr and .get
ONE_STUDY = """
import json, sys, tempfile, time
from pathlib import Path
from predyn.study import run_study
from predyn.task.config import read_task
task = read_task(sys.argv[3], sys.argv[4:])
start = time.perf_counter()
result = run_study(task) if sys.argv[2] == "-" else run_study(task, start=Path(sys.argv[2]))
wall = time.perf_counter() - start
summary = {}
if sys.argv[1] == "summary":
    from predyn.rundir import write_run
    with tempfile.TemporaryDirectory() as tmp:
        write_run(result, Path(tmp) / "run")  # as `predyn solve` writes it
        summary = json.loads((Path(tmp) / "run" / "summary.json").read_text())
failing = [c.describe() for c in result.checks.values() if c.enabled and not c.ok]
print(json.dumps({"wall": wall, "iterations": result.report.iterations, "status": result.status,
                  "solver_status": result.report.status, "check_ok": result.check_ok,
                  "first_guess": result.first_guess.seconds, "dynamic": result.report.seconds,
                  "parts": getattr(result.report, "timing", {}), "failing": failing,
                  "rounds": [r.get("iterations") for r in summary.get("rounds", [])],
                  "torque_effort": summary.get("torque_effort", {}).get("value"), "gait": summary.get("gait"),
                  "objective": summary.get("objective"), "objective_unit": summary.get("objective_unit")}))
"""


def run_in(checkout: Path, config: Path, overrides: list[str] = (), summary: bool = False,
           start: Path | None = None) -> dict:
    """One study of ``config`` (with ``--set`` ``overrides``; from the run directory ``start`` as
    ``predyn solve --start`` does) by the predyn of ``checkout``, in a fresh process: the JSON of
    :data:`ONE_STUDY` (wall and solve times in s); with ``summary`` also the rounds, the effort
    the objective and the gait block of the run's summary.json (not timed)."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    done = subprocess.run([sys.executable, "-c", ONE_STUDY, "summary" if summary else "bare",
                           "-" if start is None else str(start.resolve()), str(config), *overrides], env=env,
                          capture_output=True, text=True, cwd=checkout)
    if done.returncode != 0:
        raise RuntimeError(f"the study of {config} by {checkout} stopped:\n{done.stderr[-2000:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def their_config(checkout: Path, config: Path, root: Path, given: Path | None = None) -> Path:
    """The task file ``checkout`` solves beside this checkout's (``root``'s) ``config``: ``given``
    (``--their-config``, relative to ``checkout``), else ``config``'s copy at the same place;
    SystemExit when it is not there."""
    if given is not None:
        theirs = checkout / given
        if not theirs.is_file():
            sys.exit(f"--their-config: no file {theirs}")
        return theirs
    theirs = checkout / config.relative_to(root) if config.is_relative_to(root) else None
    if theirs is None or not theirs.is_file():
        sys.exit(f"--against needs the config inside this checkout, with a copy at the same place in {checkout}")
    return theirs
