"""Benchmark the default stair-climbing solve: wall time and iterations, median of runs.

Run: ``python benchmarks/bench_solve.py [CONFIG] [--repeats 3]`` (default config:
examples/stair_climb.toml). Each run is the whole study as ``predyn solve`` does it —
first guess, dynamic solve, dense check — timed from the task file to the result; the
machine is shared and noisy, so the median is reported with every run's numbers.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from predyn.study import run_study
from predyn.task.config import read_task

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "examples" / "stair_climb.toml"))
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    task = read_task(args.config)
    rows = []
    for k in range(args.repeats):
        start = time.perf_counter()
        result = run_study(task)
        wall = time.perf_counter() - start
        rows.append((wall, result.report.iterations, result.status, result.check_ok, result.report.seconds,
                     result.first_guess.seconds))
        print(f"run {k + 1}: {wall:8.1f} s wall, {result.report.iterations:5d} iterations, status {result.status} "
              f"({result.report.status}), check {'ok' if result.check_ok else 'FAILED'}, "
              f"first guess {result.first_guess.seconds:.1f} s, dynamic solve {result.report.seconds:.1f} s")
    print(f"median wall time: {statistics.median(r[0] for r in rows):.1f} s")
    print(f"median iterations: {statistics.median(r[1] for r in rows):.0f}")


if __name__ == "__main__":
    main()
