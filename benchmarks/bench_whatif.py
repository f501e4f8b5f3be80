"""Sweep "what if?" variants of the default stair solve: does each converge and pass?

Run: ``python benchmarks/bench_whatif.py [NAME ...] [--wide] [--list] [--set TABLE.KEY=VALUE] [--start RUN_DIR]
[--against DIR]`` (default: the first
ten variants, ≈ 1 h on 2 cores with 0.2.0's body, two of them stopped by the 900 s limit;
``--wide`` adds the ten further from the seed's stair). Each variant is the shipped
``examples/stair_climb.toml`` itself or with one value changed as ``predyn solve --set`` changes
it (or another body from ``predyn model new``), solved as ``predyn solve`` does it. One line per variant: the
solver's status, the dense check, each round's iterations (the solve, then refinement),
the dynamic solve and wall times, the effort ∫ Σ τ² dt (N²·m²·s, whichever effort the task minimizes) and,
where the task minimizes another, its objective (``summary.json``'s), the knee's flexion at its strike and its peak stance
extensor moment (``summary.json``'s gait block), and the violated terms; then how many converge and pass, and the median and the sum
of the dynamic solve and wall times (single cases move ±20–40 % with any change of IPOPT's path,
so compare changes on these). ``--start RUN_DIR`` starts every variant from that earlier run
(``predyn solve --start``), e.g. the default case's, instead of the built-in first guess.
Each variant is solved in a fresh process. ``--against DIR``: a checkout of another version
(e.g. ``git worktree add ../wt-060 v0.6.0``) solves each variant too, alternating with this one
(other, this, other, this …, each on its own ``examples/stair_climb.toml``, or the other on
``--their-config PATH``, a task file of that checkout, so that two versions solve one problem across
a change of the default); the medians and sums of both (dynamic solve and wall) and their ratios
this / other are printed last.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
from pathlib import Path

from predyn.errors import InputError
from predyn.model.human import build
from predyn.model.io import model_to_toml
from predyn.optim.option_check import check_solver_options
from predyn.task.config import read_task

sys.path.insert(0, str(Path(__file__).resolve().parent))
from checkouts import run_in, their_config  # noqa: E402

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
    ap.add_argument("--against", type=Path, help="a checkout of another predyn version, run alternating with this one")
    ap.add_argument("--their-config", type=Path, metavar="PATH",
                    help="with --against: the task file the variants change in that checkout, relative to it "
                         "(default: its examples/stair_climb.toml)")
    args = ap.parse_args()
    if args.their_config is not None and args.against is None:
        ap.error("--their-config needs --against")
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
    if args.start is not None and args.against is not None:
        ap.error("--start and --against: give one of them")
    checkouts = {"this": (ROOT, DEFAULT)}  # label → (checkout, its default task file)
    if args.against is not None:
        old = args.against.resolve()
        checkouts = {"other": (old, their_config(old, DEFAULT, ROOT, args.their_config)), **checkouts}
    done: dict[str, list[dict]] = {label: [] for label in checkouts}
    for name in names:
        with tempfile.TemporaryDirectory() as tmp:
            for label, (checkout, default) in checkouts.items():
                run = run_in(checkout, default, variant_overrides(name, Path(tmp)) + args.common, summary=True,
                             start=args.start)
                done[label].append(run)
                print(describe(f"{name} ({label})" if args.against else name, run, 34 if args.against else 26),
                      flush=True)
    totals: dict[str, dict[str, tuple[float, float]]] = {}  # label → "dynamic" or "wall" → (median, sum) in s
    for label, runs in done.items():
        passed = sum(r["status"] == "optimal" and r["check_ok"] for r in runs)
        totals[label] = {part: (statistics.median(r[part] for r in runs), sum(r[part] for r in runs))
                         for part in ("dynamic", "wall")}
        print(f"{label + ': ' if args.against else ''}{passed} of {len(runs)} converge and pass; "
              + "; ".join(f"{'dynamic solve' if part == 'dynamic' else part}: median {m:.1f} s, sum {t:.1f} s"
                          for part, (m, t) in totals[label].items()))
    if "other" in totals:
        print("ratio this / other: " + "; ".join(
            f"{part} median {totals['this'][part][0] / totals['other'][part][0]:.3f}, "
            f"sum {totals['this'][part][1] / totals['other'][part][1]:.3f}" for part in ("dynamic", "wall")))


def describe(name: str, run: dict, width: int = 26) -> str:
    """One variant's line: status, the dense check, each round's iterations, times, effort, the
    knee at its strike and its stance extensor peak, the violated terms."""
    gait = run["gait"] or {}
    knee = gait.get("at_strike_deg", {}).get("knee_flexion", float("nan"))
    extensor = gait.get("peak_moment_N_m_per_kg", {}).get("knee_extensor_stance", float("nan"))
    rounds = " + ".join(str(i) for i in run["rounds"]) or str(run["iterations"])
    effort = run["torque_effort"] if run["torque_effort"] is not None else float("nan")
    unit = run.get("objective_unit") or "N^2"  # older versions' runs lack it
    objective = ("" if run.get("objective") is None or unit.startswith("N^2")  # the effort is the objective
                 else f"objective {run['objective']:.5g} {unit.split()[0]}  ")
    return (f"{name:{width}s} {run['solver_status']:28s} check {'passes' if run['check_ok'] else 'FAILS '}  "
            f"its {rounds:24s} dynamic {run['dynamic']:6.1f} s  wall {run['wall']:6.1f} s  "
            f"effort {effort:8.1f}  {objective}knee at strike {knee:5.1f}°  stance knee extensor {extensor:4.2f} N·m/kg  "
            f"{'; '.join(run['failing'])}")


if __name__ == "__main__":
    main()
