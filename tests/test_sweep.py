"""``predyn sweep`` on a real Dask cluster on loopback, at a tiny size (a case need not
converge: failed cases are rows too). Every case starts from a small fake run (the sweep's
``start``), which spares the kinematic first guess; the killed sweep, the killed worker and
an external scheduler are real processes."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from fakerun import fake_run
from predyn.cli import main
from predyn.sweep.spec import read_sweep
from predyn.sweep.warm import nearest, spans

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "examples" / "seed_joints.toml"
TINY = {"discretization.control_points": 6, "discretization.nodes": 7, "discretization.double_support_nodes": 2,
        "discretization.refine": 0, "solver.max_iterations": 5, "solver.start_iterations": 3}
PREDYN = [sys.executable, "-m", "predyn.cli"]


def sweep_file(folder: Path, grid: str, extra: str = "", start: Path | None = None) -> Path:
    sets = "\n".join(f'"{k}" = {v}' for k, v in TINY.items())
    path = folder / "sweep.toml"
    path.write_text(f'task = "{TASK}"\nwarm_start = "any"\n' + (f'start = "{start}"\n' if start else "")
                    + f"{extra}\n[grid]\n{grid}\n[set]\n{sets}\n")
    return path


@pytest.fixture(scope="module")
def start_run(tmp_path_factory):
    return fake_run(tmp_path_factory.mktemp("start") / "fake", scale=0.2)


def rows(out: Path) -> list[dict]:
    return list(csv.DictReader(open(out / "results.csv")))


def test_grid_and_cases_make_checked_cases(tmp_path):
    body = '{ stature = 1.6, mass = 60.0, sex = "female" }'
    path = sweep_file(tmp_path, '"stairs.step_height" = [0.12, 0.2]\n"motion.step_time" = [0.5, 0.6]',
                      f'[[case]]\nid = "small"\nbody = {body}\n"stairs.step_height" = 0.15')
    sweep = read_sweep(path)
    ids = [c.id for c in sweep.cases]
    assert ids == ["step_height=0.12_step_time=0.5", "step_height=0.12_step_time=0.6", "step_height=0.2_step_time=0.5",
                   "step_height=0.2_step_time=0.6", "small"]
    assert sweep.varied == ["stairs.step_height", "motion.step_time", "body"]
    assert "stairs.step_height=0.2" in sweep.cases[2].sets and "discretization.nodes=7" in sweep.cases[2].sets
    assert sweep.cases[-1].body.name == "1.6m-60kg-female"
    # nearest: by each key's span; the hand-picked case differs by its body from every grid case
    span = spans(sweep.cases, sweep.varied)
    assert nearest(sweep.cases[0], sweep.cases[1:4], span).id == "step_height=0.12_step_time=0.6"
    assert nearest(sweep.cases[-1], sweep.cases[:4], span).id == "step_height=0.12_step_time=0.5"


@pytest.mark.parametrize("grid, extra, said", [
    ('"stairs.step_heigth" = [0.15, 0.17]', "", "unknown key 'step_heigth'"),
    ('"stairs.step_height" = []', "", "empty list"),
    ('"stairs.step_height" = [0.15, 0.5]', "", "0.5 is outside the allowed range"),
    ('"stairs.step_height" = [0.15]', 'colour = "red"', "unknown key 'colour'"),
    ('body = [{ stature = 3.0, mass = 60.0, sex = "female" }]', "", "outside the allowed range [1.0, 2.3]"),
])
def test_bad_sweep_file_exit_2_nothing_written(tmp_path, capsys, grid, extra, said):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file(tmp_path, grid, extra)), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert said in err and "sweep.toml" in err
    assert not out.exists()


def test_unreachable_scheduler_exit_2_nothing_written(tmp_path, capsys):
    out = tmp_path / "out"
    tic = time.monotonic()
    code = main(["sweep", str(sweep_file(tmp_path, '"stairs.step_height" = [0.15]')), "--out", str(out),
                 "--scheduler", "tcp://127.0.0.1:9"])
    assert code == 2 and "cannot be reached" in capsys.readouterr().err
    assert time.monotonic() - tic < 30  # no hang
    assert not out.exists()


def _wait_for(condition, timeout: float, what: str) -> None:
    end = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.2)


def test_killed_sweep_resumes_without_solving_finished_cases_again(tmp_path, start_run):
    path = sweep_file(tmp_path, '"stairs.step_height" = [0.15, 0.17]', start=start_run)
    out = tmp_path / "out"
    command = [*PREDYN, "sweep", str(path), "--out", str(out), "--workers", "1"]
    first = out / "cases" / "step_height=0.15"
    proc = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(first.exists, 300, "the first case's run directory")
        family = psutil.Process(proc.pid).children(recursive=True)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
    # the cluster's processes end with the sweep (no orphan goes on writing case folders)
    _wait_for(lambda: not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in family), 60,
              "the killed sweep's worker processes to end")
    assert not (out / "cases" / "step_height=0.17").exists()
    kept = (first / "summary.json").stat()
    stale = out / "cases" / ".step_height=0.17.partial-x1y2"  # what a writer killed mid-write leaves
    stale.mkdir()
    (stale / "motion.csv").write_text("time\n")
    done = subprocess.run(command, capture_output=True, text=True, timeout=400)
    assert done.returncode == 1, done.stderr  # the tiny cases do not converge
    assert "1 cases already finished" in done.stderr and "removed the half-written" in done.stderr
    again = (first / "summary.json").stat()
    assert (again.st_ino, again.st_mtime_ns) == (kept.st_ino, kept.st_mtime_ns)
    assert not stale.exists()
    table = rows(out)
    assert [r["id"] for r in table] == ["step_height=0.15", "step_height=0.17"]
    assert [r["status"] for r in table] == ["failed", "failed"]
    assert all(r["reason"].startswith("solver status") and float(r["effort"]) > 0 for r in table)
    assert table[0]["started_from"] == str(start_run)
    assert table[1]["started_from"] == "step_height=0.15"  # the nearest finished case ("any")
    assert json.loads((out / "cases" / "step_height=0.17" / "summary.json").read_text())["stairs"]["step_height"] == 0.17
    assert (out / "compare" / "compare.csv").is_file() and (out / "plots" / "effort_vs_step_height.png").is_file()


def test_external_scheduler_and_a_killed_worker(tmp_path, start_run):
    """``dask scheduler`` and ``dask worker`` as processes of their own; the worker process is
    killed while it solves the case: its nanny starts a new one and the case is run again."""
    dask = Path(sys.executable).with_name("dask")
    port = 30000 + os.getpid() % 20000
    address = f"tcp://127.0.0.1:{port}"
    scheduler = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                                  "--dashboard-address", "127.0.0.1:0"], stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([dask, "worker", address, "--nthreads", "1", "--host", "127.0.0.1",
                               "--dashboard-address", "127.0.0.1:0"], stderr=subprocess.DEVNULL)
    sweep = None
    try:
        def worker_process() -> psutil.Process | None:
            """The nanny's live worker process (a spawned child), if any."""
            for p in psutil.Process(worker.pid).children():
                try:
                    if p.status() != psutil.STATUS_ZOMBIE and "spawn_main" in " ".join(p.cmdline()):
                        return p
                except psutil.Error:  # ended meanwhile
                    continue
            return None

        _wait_for(lambda: worker_process() is not None, 120, "the dask worker process")
        path = sweep_file(tmp_path, '"stairs.step_height" = [0.16]', start=start_run)
        out = tmp_path / "out"
        sweep = subprocess.Popen([*PREDYN, "sweep", str(path), "--out", str(out), "--scheduler", address],
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        victim = worker_process()
        _wait_for((out / "sweep.json").exists, 120, "the sweep to start")
        idle = victim.cpu_times().user
        # the case is being solved in the worker once it has worked a few seconds
        _wait_for(lambda: victim.cpu_times().user > idle + 3, 120, "the worker to work on the case")
        victim.kill()
        _wait_for(lambda: worker_process() is not None and worker_process().pid != victim.pid, 120,
                  "the nanny to start a new worker")
        stdout, stderr = sweep.communicate(timeout=400)
        assert sweep.returncode == 1, stderr
        assert "scheduler " + address in stderr
        table = rows(out)
        assert [(r["id"], r["status"]) for r in table] == [("step_height=0.16", "failed")]
        assert (out / "cases" / "step_height=0.16" / "summary.json").is_file()
    finally:
        for proc in (sweep, worker, scheduler):
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=20)
                except subprocess.TimeoutExpired:
                    proc.kill()


def test_results_and_plots_from_case_folders(tmp_path):
    """results.csv rebuilt from the case folders (fake runs here), an error row, the plots."""
    from predyn.sweep.plots import plot_against
    from predyn.sweep.results import write_results

    sweep = read_sweep(sweep_file(tmp_path, '"stairs.step_height" = [0.12, 0.2]\n"motion.step_time" = [0.5, 0.6]'))
    out = tmp_path / "out"
    for k, case in enumerate(sweep.cases[:3]):
        fake_run(out / "cases" / case.id, scale=1.0 + k, failed=k == 2)
    table = write_results(out, sweep.cases, sweep.varied, {sweep.cases[3].id: "KilledWorker: died"})
    assert [r["status"] for r in table] == ["passed", "passed", "failed", "error"]
    assert table[3]["reason"] == "KilledWorker: died" and rows(out)[3]["run_dir"] == ""
    assert [r["stairs.step_height"] for r in rows(out)] == ["0.12", "0.12", "0.2", "0.2"]
    assert float(rows(out)[1]["effort"]) == pytest.approx(4 * float(rows(out)[0]["effort"]))
    written = plot_against(table, sweep.cases, sweep.varied, ["effort"], out / "plots")
    assert sorted(p.name for p in written) == ["effort_vs_step_height.png", "effort_vs_step_time.png"]
