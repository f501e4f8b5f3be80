"""Benchmark the compiled inverse dynamics and its Jacobian against Pinocchio.

Run: ``python benchmarks/bench_dynamics.py`` (compiles into the cache the first time;
set ``PREDYN_CACHE_DIR`` to choose where).

On the default 55-DOF model and ``N_STATES`` fixed random states (seeded), it first
asserts that our τ and our Jacobian [∂τ/∂q, ∂τ/∂q̇, M] equal Pinocchio's ``rnea`` and
``computeRNEADerivatives`` (columns and rows reordered to our DOF order, M completed
from its upper triangle) to ``RTOL`` relative to each block's largest entry, so both
sides do the same work. It then times, per state, in microseconds, the MEDIAN over
``REPEATS`` passes over all states:

* ours, single (NumPy): one Python call ``fn(q, qd, qdd)`` per state with NumPy (n,)
  arrays; includes CasADi's NumPy→DM conversion of the 3 inputs (≈10 µs each) and the
  DM results, but not converting those to NumPy.
* ours, single (DM): the same with the inputs already DM (CasADi's ≈8 µs call overhead).
* ours, batched: one call of ``fn.map(N_STATES)`` on (n, N_STATES) arrays holding all
  states, divided by N_STATES, with NumPy inputs (CasADi converts them element by element,
  ≈0.04 µs per number, ≈7 µs per state for the 3 inputs) and with DM inputs.
* ours, ``fn.buffer()`` loop: CasADi's low-overhead FunctionBuffer in a Python loop,
  inputs set from NumPy (n,) arrays, results written into preallocated NumPy arrays
  (the nonzeros of each output); ≈1–2 µs overhead per call, like Pinocchio's.
* Pinocchio: a Python loop, one ``pin.rnea`` / ``pin.computeRNEADerivatives`` call per
  state (NumPy in, NumPy out; ≈1 µs binding overhead per call; there is no batch call).

The ratios are ours / Pinocchio. The last line, ``jacobian_ratio_vs_pinocchio``, uses
ours batched with NumPy inputs against the Pinocchio loop: many states evaluated from
Python with NumPy data, each side's call overhead included once per call.
"""

from __future__ import annotations

import time
import timeit
from collections.abc import Callable

import casadi as ca
import numpy as np
import pinocchio as pin

from predyn.codegen import cache_dir, compile_function
from predyn.dynamics.compiled import inverse_dynamics_function, jacobian_function
from predyn.model.human import build
from predyn.model.schema import Model
from predyn.urdf import to_urdf

N_STATES = 50
REPEATS = 31
RTOL = 1e-8
SEED = 20240601


def states(model: Model, rng: np.random.Generator) -> list[np.ndarray]:
    """q within the joint limits (translations within ±1 m), qd ~ N(0, 1), qdd ~ N(0, 9): each (n, N)."""
    lower = np.array([max(d.lower, -1.0) for d in model.dofs])
    upper = np.array([min(d.upper, 1.0) if d.kind == "prismatic" else d.upper for d in model.dofs])
    n = model.n_dof
    q = rng.uniform(lower[:, None], upper[:, None], (n, N_STATES))
    return [q, rng.normal(0.0, 1.0, (n, N_STATES)), rng.normal(0.0, 3.0, (n, N_STATES))]


def per_state_us(fn: Callable[[], object], calls_per_pass: int) -> float:
    """Median over REPEATS of the time of one pass, in µs per state."""
    fn()  # warm up
    times = timeit.repeat(fn, number=1, repeat=REPEATS)
    return float(np.median(times)) / calls_per_pass * 1e6


def buffered_loop(fn: ca.Function, inputs: list[tuple[np.ndarray, ...]]) -> Callable[[], list[np.ndarray]]:
    """A pass over all states through ``fn.buffer()``: NumPy in, results into NumPy buffers."""
    buf, trigger = fn.buffer()
    results = [np.zeros(fn.nnz_out(k)) for k in range(fn.n_out())]
    for k, res in enumerate(results):
        buf.set_res(k, memoryview(res))

    def run() -> list[np.ndarray]:
        for x in inputs:
            for k, arg in enumerate(x):
                buf.set_arg(k, memoryview(arg))
            trigger()
        return results

    return run


def compiled(make: Callable[[Model], ca.Function], model: Model) -> tuple[ca.Function, str]:
    """Build and compile one function; say how long it took and whether it was cached."""
    before = set(cache_dir().glob("*.so"))
    start = time.perf_counter()
    fn = make(model)
    built = time.perf_counter()
    out = compile_function(fn)
    done = time.perf_counter()
    how = "compiled" if set(cache_dir().glob("*.so")) - before else "cache hit"
    if not out.is_a("External"):
        how = "NOT compiled"
    times = f"build {built - start:.2f} s, {how} {done - built:.2f} s"
    return out, f"{fn.name()}: {fn.n_instructions()} SX instructions, {times}"


def main() -> None:
    model = build()
    n = model.n_dof
    inv_dyn, note_id = compiled(inverse_dynamics_function, model)
    jac, note_jac = compiled(jacobian_function, model)
    pm = pin.buildModelFromXML(to_urdf(model))
    pdata = pm.createData()
    idx = np.array([pm.joints[pm.getJointId(name)].idx_q for name in model.dof_names])
    assert pm.nq == pm.nv == n

    q, qd, qdd = states(model, np.random.default_rng(SEED))
    ours = [tuple(np.ascontiguousarray(v[:, k]) for v in (q, qd, qdd)) for k in range(N_STATES)]
    theirs = []
    for x in ours:
        xp = [np.empty(n) for _ in range(3)]
        for src, dst in zip(x, xp):
            dst[idx] = src
        theirs.append(xp)

    # equal work: same τ and same Jacobian
    cols = np.ix_(idx, idx)
    worst = {"tau": 0.0, "tau (jacobian fn)": 0.0, "dtau/dq": 0.0, "dtau/dqd": 0.0, "M": 0.0}
    for x, xp in zip(ours, theirs):
        ref_tau = pin.rnea(pm, pdata, *xp)[idx]
        dq, dv, mass = (np.array(b) for b in pin.computeRNEADerivatives(pm, pdata, *xp))
        mass = np.triu(mass) + np.triu(mass, 1).T
        tau, jacobian = jac(*x)
        jacobian = np.array(ca.densify(jacobian))
        scale = np.abs(ref_tau).max()
        worst["tau"] = max(worst["tau"], np.abs(np.array(inv_dyn(*x)).ravel() - ref_tau).max() / scale)
        err_jac_tau = np.abs(np.array(tau).ravel() - ref_tau).max() / scale
        worst["tau (jacobian fn)"] = max(worst["tau (jacobian fn)"], err_jac_tau)
        for k, (name, ref) in enumerate(zip(["dtau/dq", "dtau/dqd", "M"], [dq, dv, mass])):
            block = jacobian[:, k * n : (k + 1) * n]
            worst[name] = max(worst[name], np.abs(block - ref[cols]).max() / np.abs(ref).max())
    for name, err in worst.items():
        assert err < RTOL, f"{name} differs from Pinocchio: {err:.2e} relative"
    del tau, jacobian

    ours_dm = [[ca.DM(v) for v in x] for x in ours]
    batch, batch_dm = [q, qd, qdd], [ca.DM(v) for v in (q, qd, qdd)]
    columns = []
    for fn, pin_fn in [(inv_dyn, pin.rnea), (jac, pin.computeRNEADerivatives)]:
        fmap = fn.map(N_STATES)
        via_buffer = buffered_loop(fn, ours[-1:])()[-1]
        via_call = fn(*ours[-1])
        via_call = via_call[-1] if isinstance(via_call, (list, tuple)) else via_call
        assert np.array_equal(via_buffer, np.array(via_call.nonzeros())), "FunctionBuffer result differs"
        columns.append(
            [
                per_state_us(lambda: [fn(*x) for x in ours], N_STATES),
                per_state_us(lambda: [fn(*x) for x in ours_dm], N_STATES),
                per_state_us(lambda: fmap(*batch), N_STATES),
                per_state_us(lambda: fmap(*batch_dm), N_STATES),
                per_state_us(buffered_loop(fn, ours), N_STATES),
                per_state_us(lambda: [pin_fn(pm, pdata, *xp) for xp in theirs], N_STATES),
            ]
        )
    labels = [
        "ours, single call, NumPy in",
        "ours, single call, DM in",
        f"ours, map({N_STATES}), NumPy in",
        f"ours, map({N_STATES}), DM in",
        "ours, fn.buffer() loop, NumPy",
        "pinocchio, Python loop",
    ]
    table = [(label, [col[k] for col in columns]) for k, label in enumerate(labels)]
    ratios = [(0, "ratio single NumPy"), (2, "ratio map NumPy"), (3, "ratio map DM"), (4, "ratio buffer loop")]
    for k, label in ratios:
        table.append((label, [col[k] / col[5] for col in columns]))

    print(f"model: {n} DOF, {N_STATES} random states (seed {SEED}), median of {REPEATS} repeats")
    print(note_id)
    print(note_jac)
    print("max relative difference from Pinocchio: " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    print()
    print(f"{'µs per state':32s}{'inverse dynamics':>18s}{'Jacobian q,qd,qdd':>19s}")
    for label, (a, b) in table:
        print(f"{label:32s}{a:18.2f}{b:19.2f}")
    print("(ratio = ours / pinocchio loop; the last line uses ours map NumPy)")
    print(f"jacobian_ratio_vs_pinocchio: {columns[1][2] / columns[1][5]:.2f}")


if __name__ == "__main__":
    main()
