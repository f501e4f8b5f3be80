"""Benchmark the default stair-climbing solve: wall time, iterations and where the time goes.

Run: ``python benchmarks/bench_solve.py [CONFIG] [--repeats 3] [--against DIR]`` (default config:
examples/stair_climb.toml). Each run is the whole study as ``predyn solve`` does it —
first guess, dynamic solve, dense check — timed from the task file to the result, in a
fresh Python process; the machine is shared and noisy, so the median is reported with
every run's numbers. Each run's dynamic solve is split as ``summary.json``'s
``solve_time_parts_s``: the NLP's values, first derivatives, Hessian and the solver's own work.

``--against DIR``: a checkout of another version (e.g. ``git worktree add ../wt-026 v0.2.6``),
run alternating with this one (old, new, old, new …), each on its own shipped copy of the
config's file name (``--their-config PATH``: another file of that checkout, e.g. 0.2.6's
``examples/stair_climb.toml``, the seed's case, beside this one's ``examples/seed_joints.toml``);
the medians' ratio new / old is printed last.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from checkouts import run_in, their_config  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def describe(label: str, k: int, run: dict) -> str:
    parts = run["parts"]
    split = (", dynamic: " + ", ".join(f"{name} {s:.1f} s" for name, s in parts.items())) if parts else ""
    return (f"{label} run {k}: {run['wall']:8.1f} s wall, {run['iterations']:5d} iterations, status {run['status']} "
            f"({run['solver_status']}), check {'ok' if run['check_ok'] else 'FAILED'}, first guess "
            f"{run['first_guess']:.1f} s, dynamic solve {run['dynamic']:.1f} s{split}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "examples" / "stair_climb.toml"))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--against", type=Path, help="a checkout of another predyn version, run alternating with this one")
    ap.add_argument("--their-config", type=Path, metavar="PATH",
                    help="with --against: the task file that checkout solves, relative to it (default: this config's copy)")
    args = ap.parse_args()
    config = Path(args.config).resolve()
    checkouts = {"this": (ROOT, config)}  # label → (checkout, its config)
    if args.against is not None:
        old = args.against.resolve()
        checkouts = {"other": (old, their_config(old, config, ROOT, args.their_config)), **checkouts}
    runs: dict[str, list[dict]] = {label: [] for label in checkouts}
    for k in range(1, args.repeats + 1):
        for label, (checkout, its_config) in checkouts.items():
            run = run_in(checkout, its_config)
            runs[label].append(run)
            print(describe(label, k, run), flush=True)
    medians = {}
    for label, done in runs.items():
        medians[label] = statistics.median(r["wall"] for r in done)
        print(f"{label}: median wall time {medians[label]:.1f} s, median iterations "
              f"{statistics.median(r['iterations'] for r in done):.0f}, median first guess "
              f"{statistics.median(r['first_guess'] for r in done):.1f} s")
    if "other" in medians:
        print(f"ratio this / other (median wall): {medians['this'] / medians['other']:.3f}")


if __name__ == "__main__":
    main()
