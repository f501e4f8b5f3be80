"""The tape kernel: CasADi's virtual machine's values, bit for bit, at many points per call."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from predyn.optim import tape
from predyn.optim.derivatives import Buffered
from predyn.errors import InputError


def _every_operation() -> ca.Function:
    """An SX Function with every operation the kernel runs, sparse outputs and a constant."""
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    u = ca.vertcat(x[0] + y[0], x[1] - y[1], x[2] * y[0], x[0] / (2 + y[1]), -x[1], x[2] * x[2], 2 * x[0],
                   ca.sin(x[0]), ca.cos(x[1]), ca.tan(0.3 * x[2]), ca.sqrt(1 + x[0] ** 2), ca.exp(0.1 * y[0]),
                   ca.log(2 + y[1]), ca.asin(0.5 * ca.tanh(x[0])), ca.acos(0.5 * ca.tanh(x[1])), ca.atan(x[2]),
                   ca.atan2(x[0], 1 + y[0] ** 2), ca.fabs(x[1]), ca.power(2 + ca.fabs(x[0]), y[1]), x[2] ** 3,
                   ca.fmin(x[0], y[0]), ca.fmax(x[1], y[1]), 1 / (3 + x[2]), ca.sign(x[0]), x[0] < y[0],
                   x[1] == x[1], x[2] != y[1], ca.if_else(x[0] > 0, x[1], -x[1]),
                   ca.logic_and(x[0] > 0, y[0] < 0.5), ca.logic_or(x[1] > 0, y[1] < -0.5), 1.2345678901234567)
    sparse = ca.SX(4, 3)
    sparse[0, 1], sparse[3, 2] = x[0] * x[1], ca.sin(y[1])
    return ca.Function("every", [x, y], [u, sparse, ca.jacobian(u, ca.vertcat(x, y))])


def test_tape_gives_the_virtual_machines_values_bit_for_bit():
    fn = _every_operation()
    rng = np.random.default_rng(3)
    for points, threads in ((7, 2), (2, 1), (1, 2)):
        args = [rng.uniform(-1.5, 1.5, points * fn.nnz_in(i)) for i in range(fn.n_in())]
        fast = tape.MappedTape(tape.read_tape(fn), fn, points, threads)
        ours = [r.copy() for r in fast(*args)]
        theirs = Buffered(fn.map(points) if points > 1 else fn)(*args)
        assert [r.size for r in ours] == [fn.nnz_out(i) * points for i in range(fn.n_out())]
        for a, b in zip(ours, theirs):
            assert np.array_equal(a, b)  # the same operations in the same order: not one bit differs
        assert np.array_equal(fast(*args)[2], ours[2])  # a second call: same buffers, same values


def test_a_function_the_kernel_cannot_run_is_refused():
    x = ca.SX.sym("x", 2)
    with pytest.raises(tape.UnsupportedFunction, match="operation"):
        tape.read_tape(ca.Function("erf", [x], [ca.erf(x)]))
    mx = ca.MX.sym("x", 2)
    with pytest.raises(tape.UnsupportedFunction, match="not an SX"):
        tape.read_tape(ca.Function("mx", [mx], [ca.sin(mx)]))


def test_node_evaluation_switch(monkeypatch):
    monkeypatch.setenv("PREDYN_NODE_EVALUATION", "casadi")
    assert tape.evaluation() == "casadi"
    monkeypatch.setenv("PREDYN_NODE_EVALUATION", "fast")
    with pytest.raises(InputError, match="PREDYN_NODE_EVALUATION.*'fast' is not one of tape, casadi"):
        tape.evaluation()


def test_a_record_out_of_range_is_refused_before_the_kernel_runs(monkeypatch):
    fn = _every_operation()
    records = tape._records(fn)
    for field, value in ((1, 10 ** 6), (3, -1)):  # a register past the work vector; a negative operand
        bad = records.copy()
        row = int(np.flatnonzero(bad[:, 0] == ca.OP_MUL)[0])
        bad[row, field] = value
        monkeypatch.setattr(tape, "_records", lambda f, bad=bad: bad)
        with pytest.raises(tape.UnsupportedFunction, match="out of range"):
            tape.read_tape(fn)
