"""Benchmark the NLP derivatives: node by node (what the solver gets) vs CasADi's whole-graph AD.

Run: ``python benchmarks/bench_derivatives.py [CONFIG] [--repeats 5]`` (default config:
examples/stair_climb.toml, full size). Times one evaluation of the constraint Jacobian,
the objective gradient and the Hessian of the Lagrangian near the built-in rough posture,
each alone and then the three at one point as the solver asks for them; medians of
``repeats`` runs after one warm-up call, and their ratios.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import predyn  # noqa: F401  (first: it sets OPENBLAS_THREAD_TIMEOUT before numpy loads OpenBLAS)
import casadi as ca
import numpy as np

from predyn.model.io import load_model
from predyn.optim.guess import rough_posture
from predyn.optim.transcription import Transcription
from predyn.task.config import read_task

ROOT = Path(__file__).resolve().parents[1]


def median_seconds(fn, args: list, repeats: int) -> float:
    """Median time of ``fn(x, *rest)``, x alternating between ``args[0]`` and a point 1e-9 away:
    the node-by-node callbacks keep their node derivatives for the last point, and each call
    here is timed as the first at its point."""
    points = [args[0], args[0] + 1e-9]
    fn(*args)
    times = []
    for k in range(repeats):
        start = time.perf_counter()
        fn(points[k % 2], *args[1:])
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def iteration(d: dict, x: np.ndarray, lam: np.ndarray) -> None:
    """What the solver evaluates at one iterate: the gradient, the Jacobian and the Hessian."""
    d["grad_f"](x, [])
    d["jac_g"](x, [])
    d["hess_lag"](x, [], 0.7, lam)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("config", nargs="?", default=str(ROOT / "examples" / "stair_climb.toml"))
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    tr = Transcription(load_model(), read_task(args.config))
    nlp, lbg, _, _ = tr.nlp()
    start = time.perf_counter()
    ours = tr.derivatives()
    print(f"{tr.n_x} variables, {lbg.size} constraints, {len(tr.times)} nodes; "
          f"node-by-node derivative functions built in {time.perf_counter() - start:.1f} s")
    whole = ca.nlpsol("whole", "ipopt", nlp, {"ipopt.hessian_approximation": "exact", "print_time": False})
    x0 = tr.decision_vector(rough_posture(tr.plan, tr.n_ctrl))
    lam = np.random.default_rng(0).normal(size=lbg.size)
    cases = [("constraint Jacobian", ours["jac_g"], whole.get_function("nlp_jac_g"), [x0, []]),
             ("objective gradient", ours["grad_f"], whole.get_function("nlp_grad_f"), [x0, []]),
             ("Lagrangian Hessian", ours["hess_lag"], whole.get_function("nlp_hess_l"), [x0, [], 0.7, lam])]
    for name, mine, theirs, fargs in cases:
        a, b = median_seconds(mine, fargs, args.repeats), median_seconds(theirs, fargs, args.repeats)
        print(f"{name:20s} node by node {a * 1e3:8.1f} ms   whole graph {b * 1e3:8.1f} ms   ratio {b / a:5.1f}")
    theirs = {"grad_f": whole.get_function("nlp_grad_f"), "jac_g": whole.get_function("nlp_jac_g"),
              "hess_lag": whole.get_function("nlp_hess_l")}
    a = median_seconds(lambda x: iteration(ours, x, lam), [x0], args.repeats)
    b = median_seconds(lambda x: iteration(theirs, x, lam), [x0], args.repeats)
    print(f"{'all three, one point':20s} node by node {a * 1e3:8.1f} ms   whole graph {b * 1e3:8.1f} ms   ratio {b / a:5.1f}")


if __name__ == "__main__":
    main()
