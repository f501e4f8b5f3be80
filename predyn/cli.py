"""The ``predyn`` command line. Bad input: one line on stderr, exit code 2."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from predyn import __version__
from predyn.errors import InputError
from predyn.model.io import load_model, model_to_toml
from predyn.tables import write_atomic

if TYPE_CHECKING:
    from predyn.study import StudyResult


def _model_arg(p: argparse.ArgumentParser) -> None:
    p.add_argument("model", nargs="?", default=None, help="model file (TOML); default: the shipped 50th-percentile male")


def _write_or_print(text: str, out: str | None) -> None:
    if out:
        write_atomic(Path(out), text)
    else:
        sys.stdout.write(text)


def cmd_model_new(args: argparse.Namespace) -> int:
    from predyn.model.human import build

    if not 1.0 <= args.stature <= 2.3:
        raise InputError("--stature", "", f"{args.stature} m is outside 1.0-2.3 m")
    if not 20.0 <= args.mass <= 250.0:
        raise InputError("--mass", "", f"{args.mass} kg is outside 20-250 kg")
    _write_or_print(model_to_toml(build(args.stature, args.mass, args.sex)), args.out)
    return 0


def cmd_model_check(args: argparse.Namespace) -> int:
    from predyn.dynamics.lagrange import inverse_dynamics
    from predyn.task.stairs import standing_q

    model = load_model(args.model)
    g = float(np.linalg.norm(model.gravity))
    print(f"model      {model.name}  ({args.model or 'shipped default'})")
    print(f"DOFs       {model.n_dof} ({sum(d.actuated for d in model.dofs)} actuated), "
          f"{len(model.segments)} segments, {len(model.foot_points)} foot points, {len(model.spheres)} spheres")
    print(f"body mass  {model.total_mass:.2f} kg, weight {model.total_mass * g:.1f} N")
    n = model.n_dof
    tau = inverse_dynamics(model, standing_q(model), np.zeros(n), np.zeros(n))
    print("\nstatic generalized forces, upright standing, no ground contact (N·m; N for translations):")
    print(f"{'dof':24s} {'tau':>10s} {'lower':>9s} {'upper':>9s}")
    for dof, t in zip(model.dofs, tau):
        print(f"{dof.name:24s} {t:10.3f} {dof.torque_lower:9.1f} {dof.torque_upper:9.1f}")
    if model.strength:
        print("\nstrength surfaces (peak isometric torque c1 at angle c3; off: the constant limit above applies):")
        print(f"{'dof':24s} {'direction':9s} {'peak N·m':>9s} {'at deg':>7s}  state")
        for s in model.strength:
            print(f"{s.dof:24s} {s.direction:9s} {s.c1:9.1f} {np.degrees(s.c3):7.1f}  {'on' if s.enabled else 'off'}")
    if model.passive:
        from predyn.model.passive import passive_torques

        rest = passive_torques(model, standing_q(model), np.zeros(n))
        print("\npassive joint moments (N·m, in the DOF's positive sense, upright standing; off: left out):")
        print(f"{'dof':24s} {'standing':>9s}  {'angles':58s} state")
        for p in model.passive:
            print(f"{p.dof:24s} {rest[model.index(p.dof)]:9.2f}  {', '.join(p.angles):58s} {'on' if p.enabled else 'off'}")
    return 0


def cmd_model_urdf(args: argparse.Namespace) -> int:
    from predyn.urdf import to_urdf

    _write_or_print(to_urdf(load_model(args.model)), args.out)
    return 0


def cmd_model_mjcf(args: argparse.Namespace) -> int:
    from predyn.mjcf import to_mjcf
    from predyn.task.config import read_task
    from predyn.task.stairs import geometry

    stairs = geometry(read_task(args.task)) if args.task else None
    _write_or_print(to_mjcf(load_model(args.model), stairs), args.out)
    return 0


def cmd_inverse(args: argparse.Namespace) -> int:
    from predyn.inverse import write_dynamics

    if len(args.paths) not in (1, 2):
        raise InputError("predyn inverse", "", "expected [MODEL] DIR")
    directory = Path(args.paths[-1])
    own = directory / "model.toml"  # a run directory's own body (with its backpack)
    model = load_model(args.paths[0] if len(args.paths) == 2 else (own if own.is_file() else None))
    written = write_dynamics(model, directory)  # all inputs read and checked before anything is written
    print(f"wrote {', '.join(str(p) for p in written)}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from predyn.exports import write_exports
    from predyn.results.run import read_run

    for path in write_exports(read_run(args.run_dir)):
        print(f"wrote {path}")
    return 0


def cmd_solve(args: argparse.Namespace) -> int:
    """Exit code 0: converged and every term passes the dense check; 1: the run directory
    is written all the same, with a FAILED file."""
    from predyn.rundir import check_out_dir, write_run
    from predyn.study import run_study
    from predyn.task.config import read_task

    task = read_task(args.config, args.overrides)
    check_out_dir(Path(args.out))
    start = time.perf_counter()
    result = run_study(task, quiet=args.quiet, start=Path(args.start) if args.start else None)
    write_run(result, Path(args.out), views=not args.no_report)
    if not args.quiet:
        print(outcome_line(result, time.perf_counter() - start, args.out))
    return 0 if result.success else 1


def cmd_report(args: argparse.Namespace) -> int:
    """Exit code 0: every view drawn; 1: the report is written but a part could not be drawn
    (named in it and here); 2: not a run directory."""
    from predyn.views import report_dir

    written, problems = report_dir(Path(args.run_dir))
    for problem in problems:
        print(f"predyn: not drawn: {problem}", file=sys.stderr)
    print(f"wrote {', '.join(p.name for p in written)} in {args.run_dir}")
    return 1 if problems else 0


def cmd_snapshots(args: argparse.Namespace) -> int:
    from predyn.results.run import read_run
    from predyn.views.snapshots import write_snapshots

    other = read_run(args.compare) if args.compare else None
    for path in write_snapshots(read_run(args.run_dir), other):
        print(f"wrote {path}")
    return 0


def cmd_view(args: argparse.Namespace) -> int:
    from predyn.results.run import read_run
    from predyn.views.viewer import write_viewer

    runs = [read_run(p) for p in args.run_dirs]
    path = write_viewer(runs[0], runs[1:])
    print(f"wrote {path} (open it in a web browser; it needs no server and no network)")
    if not args.no_open and sys.stdout.isatty() and (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
                                                      or sys.platform in ("darwin", "win32")):
        import webbrowser

        webbrowser.open(path.resolve().as_uri())
    return 0
def cmd_compare(args: argparse.Namespace) -> int:
    """Every run is read before anything is written: a folder that is not a run, exit 2."""
    from predyn.results.compare import printed, write_comparison
    from predyn.results.run import read_run

    runs = [read_run(p) for p in args.runs]
    out = Path(args.out)
    if out.resolve() in {r.path.resolve() for r in runs}:
        raise InputError("--out", args.out, "is one of the runs compared; choose another folder")
    rows = write_comparison(runs, out)
    sys.stdout.write(printed(rows))
    print(f"wrote {out / 'compare.csv'}, {out / 'angles.png'}, {out / 'moments.png'}")
    return 0


def cmd_people(args: argparse.Namespace) -> int:
    """Every run and the curves table are read before anything is written: bad input, exit 2."""
    from predyn.results.compare import run_status, unique_labels
    from predyn.references import SHIPPED_CURVES, read_curves
    from predyn.results.people import printed, write_people
    from predyn.results.run import read_run

    runs = [read_run(p) for p in args.runs]
    references = [read_curves(SHIPPED_CURVES.get(name, name)) for name in args.curves or ()]
    names = [curves.path.name for curves in references]
    twice = next((name for k, name in enumerate(names) if name in names[:k]), None)
    if twice is not None:
        raise InputError("--curves", twice, "is given twice (or two tables share its file name): "
                         "each table's rows are named after its file")
    out = Path(args.out)
    if out.resolve() in {r.path.resolve() for r in runs}:
        raise InputError("--out", args.out, "is one of the runs; choose another folder")
    labels = unique_labels(runs)
    table = write_people(runs, labels, out, references)
    sys.stdout.write(printed(table))
    for run, label in zip(runs, labels):
        status, reason = run_status(run)
        if status == "failed":
            print(f"{label}: FAILED: {reason}")
    if args.in_runs:
        from predyn.results.people import csv_text

        for run, row in zip(runs, table):
            write_atomic(run.path / "people.csv", csv_text([row]))
    print(f"wrote {out / 'people.csv'}, {out / 'people.png'}" + (", and people.csv in each run" if args.in_runs else ""))
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    """The whole sweep file and the cluster are checked before anything is written: exit 2."""
    from predyn.sweep.runner import run_sweep
    from predyn.sweep.spec import read_sweep

    return run_sweep(read_sweep(args.sweep), Path(args.out), args.workers, args.scheduler)


def outcome_line(result: StudyResult, seconds: float, out: str) -> str:
    """The last line of a solve: the verdict first (``passed`` only when the solver
    converged and every term passes the dense check), then what the solver said."""
    from predyn.rundir import failure_reasons

    said = f"{result.report.status}, {result.report.iterations} iterations, {seconds:.1f} s"
    if result.success:
        return f"passed: {said}; every term passes the dense check; wrote {out}"
    reasons = failure_reasons(result)
    shown = "; ".join(reasons[:3]) + (f"; and {len(reasons) - 3} more" if len(reasons) > 3 else "")
    return f"FAILED: {said}; {shown}; wrote {out} (its FAILED file names every reason)"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="predyn", description="Predictive dynamics of a 55-DOF digital human.")
    p.add_argument("--version", action="version", version=f"predyn {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    model = sub.add_parser("model", help="write, check or export a model").add_subparsers(dest="action", required=True)
    new = model.add_parser("new", help="a model file from stature, mass and sex (de Leva 1996)")
    new.add_argument("--stature", type=float, default=1.70, help="m (default 1.70)")
    new.add_argument("--mass", type=float, default=78.5, help="kg (default 78.5)")
    new.add_argument("--sex", choices=("male", "female"), default="male")
    new.add_argument("-o", "--out", help="file to write (default: standard output)")
    new.set_defaults(func=cmd_model_new)
    check = model.add_parser("check", help="read and check a model, print a summary and standing torques")
    _model_arg(check)
    check.set_defaults(func=cmd_model_check)
    urdf = model.add_parser("urdf", help="the model as URDF")
    _model_arg(urdf)
    urdf.add_argument("-o", "--out", help="file to write (default: standard output)")
    urdf.set_defaults(func=cmd_model_urdf)
    mjcf = model.add_parser("mjcf", help="the model as MuJoCo's MJCF, with a task's stairs as boxes")
    _model_arg(mjcf)
    mjcf.add_argument("--task", help="task file whose stairs to add as boxes, e.g. examples/stair_climb.toml")
    mjcf.add_argument("-o", "--out", help="file to write (default: standard output)")
    mjcf.set_defaults(func=cmd_model_mjcf)

    solve = sub.add_parser(
        "solve", help="predict a stair-climbing stride: summary.json, motion and torque CSVs, URDF",
        description="Predict one stair step by optimization (first guess, dynamic solve, refinement, "
                    "dense check of every term) and write the run directory, mirrored into a stride.",
        epilog="exit codes: 0 converged and every term passes the dense check; 1 the run directory is "
               "written with a FAILED file naming why; 2 bad input, nothing written")
    solve.add_argument("config", help="task file (TOML), e.g. examples/stair_climb.toml")
    solve.add_argument("--out", required=True, help="run directory to write: a new one, or an earlier run's, which is replaced")
    solve.add_argument("--quiet", action="store_true", help="no progress messages and no final line")
    solve.add_argument("--no-report", action="store_true",
                       help="write the run's data only: no report, viewer, pictures or exports (`predyn report` "
                            "writes them later)")
    solve.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", dest="overrides",
                       help="change one value of the task file for this run (repeatable), e.g. "
                            "--set stairs.step_height=0.2 --set terms.stair_avoidance.enabled=false")
    solve.add_argument("--start", metavar="RUN_DIR",
                       help="first guess: the motion of an earlier run (e.g. the default case's, for a "
                            "variant of it) instead of the built-in kinematic one")
    solve.set_defaults(func=cmd_solve)

    comp = sub.add_parser(
        "compare", help="figures of several runs side by side, each against the first: table, CSV, overlay plots",
        description="Effort, peak and RMS torques of the hips, knees, ankles, lower back and shoulders, the "
                    "peak ground force and the knee at strike of each run, with its change against the first "
                    "run (absolute and %), and the left leg's sagittal angles and moments of all runs overlaid.")
    comp.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories (predyn solve --out); the first is the base")
    comp.add_argument("--out", default="compare",
                      help="folder for compare.csv, angles.png, moments.png (default: ./compare)")
    comp.set_defaults(func=cmd_compare)

    people = sub.add_parser(
        "people", help="runs beside healthy adults climbing stairs: published values, and curves if asked")
    people.add_argument("runs", nargs="+", metavar="RUN_DIR", help="run directories (written by predyn solve)")
    people.add_argument("--curves", metavar="NAME|FILE", nargs="?", const="bovi", action="append",
                        help="people's curves over the cycle: 'bovi' (the default of --curves alone: Bovi et al. "
                             "2011's adults stepping up, mean ± SD; its stance is a stair stance, its swing does not "
                             "climb), 'riener' (Riener et al. 2002's step-over-step climbing at 30°, means of hip, knee "
                             "and ankle angles and moments), or a table FILE: cycle_pct, then QUANTITY_mean [and "
                             "QUANTITY_sd] columns (docs/people.md); repeat it for several tables in one figure")
    people.add_argument("--out", default="people", help="folder for people.csv and people.png (default: ./people)")
    people.add_argument("--in-runs", action="store_true", help="also write each run's own rows into RUN_DIR/people.csv")
    people.set_defaults(func=cmd_people)

    sweep = sub.add_parser(
        "sweep", help="solve many variants of a task on a Dask cluster: a run directory per case, results.csv",
        description="Solve every case of a sweep file (a base task file, a [grid] of values to vary and/or a "
                    "[[case]] list) on Dask distributed, each case from the nearest finished one. Killed and "
                    "started again with the same command, it keeps the cases already finished.",
        epilog="exit codes: 0 every case passed; 1 some case failed or stopped with an error (each is a row of "
               "results.csv with its reason); 2 bad input or no scheduler, nothing written")
    sweep.add_argument("sweep", help="sweep file (TOML), e.g. examples/sweeps/step_height.toml")
    sweep.add_argument("--out", required=True, help="sweep folder: cases/<id>/ run directories, results.csv, compare/, plots/")
    sweep.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster (default 2)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="an existing Dask scheduler (e.g. tcp://127.0.0.1:8786) instead of a local cluster")
    sweep.set_defaults(func=cmd_sweep)

    inv = sub.add_parser("inverse", help="joint torques of a recorded motion: DIR/torques.csv")
    inv.add_argument("paths", nargs="+", metavar="[MODEL] DIR",
                     help="optional model file (default: DIR/model.toml when there, else the shipped male), then "
                          "the directory with motion.csv, velocities.csv, accelerations.csv (contacts.csv, "
                          "loads.csv when there)")
    inv.set_defaults(func=cmd_inverse)

    export = sub.add_parser(
        "export", help="a run for other tools: coordinates.mot, torques.sto (OpenSim), motion.bvh (Blender)",
        description="Write OpenSim's coordinates.mot (degrees) and torques.sto (N·m, N) and a BVH "
                    "(motion.bvh, metres, Y up) of the run's motion into the run directory.")
    export.add_argument("run_dir", help="a run directory written by predyn solve")
    export.set_defaults(func=cmd_export)
    report = sub.add_parser("report", help="snapshots, plots, 3-D viewer, exports and report.html of a run directory",
                            epilog="exit codes: 0 all written; 1 report written, a part could not be drawn "
                                   "(a failed run's report says why it failed); 2 not a run directory")
    report.add_argument("run_dir", metavar="RUN_DIR")
    report.set_defaults(func=cmd_report)
    snaps = sub.add_parser("snapshots", help="RUN_DIR/snapshots.png and .svg: the body on the stairs over the stride")
    snaps.add_argument("run_dir", metavar="RUN_DIR")
    snaps.add_argument("--compare", metavar="OTHER_RUN",
                       help="draw this run too, a row under each of RUN_DIR's at the same instants: "
                            "RUN_DIR/snapshots-vs-OTHER.png and .svg")
    snaps.set_defaults(func=cmd_snapshots)
    view = sub.add_parser("view", help="RUN_DIR/viewer.html: an offline 3-D viewer of one or more runs")
    view.add_argument("run_dirs", nargs="+", metavar="RUN_DIR [OTHER_RUN …]",
                      help="runs to show side by side or overlaid; the page is written into the first")
    view.add_argument("--no-open", action="store_true", help="write the page only, do not open a browser")
    view.set_defaults(func=cmd_view)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"predyn: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # e.g. `predyn model urdf | head`
        sys.stdout = open(os.devnull, "w")
        return 0
    except KeyboardInterrupt:
        print("predyn: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
