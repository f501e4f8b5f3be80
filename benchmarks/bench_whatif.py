"""Sweep "what if?" variants of the default stair solve: does each converge and pass?

Run: ``python benchmarks/bench_whatif.py [NAME ...] [--wide] [--list] [--set TABLE.KEY=VALUE] [--start RUN_DIR]`` (default: the first
ten variants, ≈ 1 h on 2 cores with 0.2.0's body, two of them stopped by the 900 s limit;
``--wide`` adds the ten further from the seed's stair). Each variant is the shipped
``examples/stair_climb.toml`` itself or with one value changed as ``predyn solve --set`` changes
it (or another body from ``predyn model new``), solved as ``predyn solve`` does it. One line per variant: the
solver's status, the dense check, each round's iterations (the solve, then refinement),
the dynamic solve time, the effort ∫ Σ τ² dt (N²·m²·s, whichever effort the task minimizes), the knee's flexion at its strike and its peak stance
extensor moment (``summary.json``'s gait block), and the violated terms; then how many converge and pass, and the median and the sum
of the dynamic solve times (single cases move ±20–40 % with any change of IPOPT's path,
so compare changes on these). ``--start RUN_DIR`` starts every variant from that earlier run
(``predyn solve --start``), e.g. the default case's, instead of the built-in first guess.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from predyn.errors import InputError
from predyn.model.human import build
from predyn.model.io import model_to_toml
from predyn.optim.option_check import check_solver_options
from predyn.rundir import write_run
from predyn.study import run_study
from predyn.task.config import read_task

ROOT = Path(__file__).resolve().parents[1]
DEFAULT = ROOT / "examples" / "stair_climb.toml"

# name → (TABLE.KEY of the task file → new value, as `predyn solve --set` takes it) or a body
# (stature m, mass kg, sex); the first FIRST run by default, the rest are further from the seed's stair
Change = dict[str, str] | tuple[float, float, str]
VARIANTS: dict[str, Change] = {
    "default": {},
    "riser 0.120 m": {"stairs.step_height": "0.120"},
    "riser 0.200 m": {"stairs.step_height": "0.200"},
    "tread 0.220 m": {"stairs.step_length": "0.220"},
    "tread 0.320 m": {"stairs.step_length": "0.320"},
    "0.45 s per step": {"motion.step_time": "0.45"},
    "0.7 s per step": {"motion.step_time": "0.7"},
    "double support 0.2": {"motion.double_support": "0.2"},
    "body 1.60 m 60 kg female": (1.60, 60.0, "female"),
    "body 1.90 m 95 kg male": (1.90, 95.0, "male"),
    "riser 0.250 m": {"stairs.step_height": "0.250"},
    "riser 0.080 m": {"stairs.step_height": "0.080"},
    "tread 0.400 m": {"stairs.step_length": "0.400"},
    "tread 0.180 m": {"stairs.step_length": "0.180"},
    "1.0 s per step": {"motion.step_time": "1.0"},
    "0.4 s per step": {"motion.step_time": "0.4"},
    "double support 0.15": {"motion.double_support": "0.15"},
    "double support 0.4": {"motion.double_support": "0.4"},
    "body 1.75 m 110 kg male": (1.75, 110.0, "male"),
    "41 nodes": {"discretization.nodes": "41"},
}
FIRST = 10


def variant_overrides(name: str, folder: Path) -> list[str]:
    """The variant's change as ``--set`` items on the default task file (a body's model file
    is written into ``folder``)."""
    change = VARIANTS[name]
    if isinstance(change, tuple):
        model = folder / "model.toml"
        model.write_text(model_to_toml(build(*change)))
        change = {"model.file": f'"{model}"'}
    return [f"{key}={value}" for key, value in change.items()]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("names", nargs="*", help="variants to run (default: the first ten; see --list)")
    ap.add_argument("--wide", action="store_true", help="add the ten variants further from the seed's stair")
    ap.add_argument("--list", action="store_true", help="print the variants' names and stop")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", dest="common",
                    help="a change for every variant, as predyn solve --set takes it (repeatable), "
                         "e.g. --set terms.torque_limits.node_stride=2")
    ap.add_argument("--start", metavar="RUN_DIR", type=Path,
                    help="start every variant from this earlier run's motion (predyn solve --start)")
    args = ap.parse_args()
    names = args.names or list(VARIANTS)[:None if args.wide else FIRST]
    if args.list:
        print("\n".join(VARIANTS))
        return
    unknown = [n for n in names if n not in VARIANTS]
    if unknown:
        ap.error(f"unknown variant {unknown[0]!r}; the variants are: {', '.join(VARIANTS)}")
    try:  # a bad --set is refused before any solve
        common = read_task(DEFAULT, args.common)
        check_solver_options(common.solver, common.source)
    except InputError as exc:
        ap.error(str(exc))
    times, passed = [], 0
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            task = read_task(DEFAULT, variant_overrides(name, Path(tmp)) + args.common)
            start = time.perf_counter()
            result = run_study(task, start=args.start)
            wall = time.perf_counter() - start
            write_run(result, Path(tmp) / "run")  # as `predyn solve` writes it: summary.json with its gait block
            s = json.loads((Path(tmp) / "run" / "summary.json").read_text())
        gait = s["gait"]
        failing = [c.describe() for c in result.checks.values() if c.enabled and not c.ok]
        rounds = " + ".join(str(r["iterations"]) for r in s["rounds"])
        print(f"{name:26s} {s['solver_status']:28s} check {'passes' if s['check_ok'] else 'FAILS '}  "
              f"its {rounds:24s} dynamic {s['solve_time_s']:6.1f} s  wall {wall:6.1f} s  "
              f"effort {s['torque_effort']['value']:8.1f}  knee at strike {gait['at_strike_deg']['knee_flexion']:5.1f}°  "
              f"stance knee extensor {gait['peak_moment_N_m_per_kg']['knee_extensor_stance']:4.2f} N·m/kg  "
              f"{'; '.join(failing)}", flush=True)
        times.append(s["solve_time_s"])
        passed += bool(s["status"] == "optimal" and s["check_ok"])
    print(f"{passed} of {len(times)} converge and pass; dynamic solve: median {statistics.median(times):.1f} s, "
          f"sum {sum(times):.1f} s")


if __name__ == "__main__":
    main()
