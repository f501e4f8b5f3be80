"""SX Functions evaluated at many points per call by a small compiled kernel.

CasADi's virtual machine runs an SX Function's instructions one point at a time, paying
the dispatch of every instruction at every point; a node kind's derivatives run at 14–23
nodes per call. The tape here is the same instruction list (read from CasADi's own
serialization of the Function: operation, output register, operands, constants), run by
``tape_kernel.c``, which loops over the points inside each instruction. The operations are
CasADi's, in its order, in double precision: the results are the virtual machine's, bit for
bit. The kernel does not depend on the Function, so it is compiled once per machine (gcc,
cached like :mod:`predyn.codegen`'s libraries) and serves every model and task.

Set ``PREDYN_NODE_EVALUATION=casadi`` to evaluate with CasADi's virtual machine instead
(:func:`evaluation`); without gcc, predyn warns once and does that.
"""

from __future__ import annotations

import ctypes
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cache
from importlib import resources

import casadi as ca
import numpy as np

from predyn import codegen
from predyn.errors import InputError

EVALUATIONS = ("tape", "casadi")

# kernel codes (tape_kernel.c's enum) of CasADi's operations: unary, binary, then the special ones
_UNARY = {ca.OP_NEG: 5, ca.OP_SQ: 6, ca.OP_TWICE: 7, ca.OP_SIN: 8, ca.OP_COS: 9, ca.OP_TAN: 10, ca.OP_SQRT: 11,
          ca.OP_EXP: 12, ca.OP_LOG: 13, ca.OP_ASIN: 14, ca.OP_ACOS: 15, ca.OP_ATAN: 16, ca.OP_TANH: 18,
          ca.OP_FABS: 19, ca.OP_INV: 23, ca.OP_ASSIGN: 24, ca.OP_SIGN: 28, ca.OP_NOT: 34}
_BINARY = {ca.OP_ADD: 1, ca.OP_SUB: 2, ca.OP_MUL: 3, ca.OP_DIV: 4, ca.OP_ATAN2: 17, ca.OP_POW: 20,
           ca.OP_CONSTPOW: 20, ca.OP_FMIN: 21, ca.OP_FMAX: 22, ca.OP_LT: 29, ca.OP_LE: 30,
           ca.OP_EQ: 31, ca.OP_NE: 32, ca.OP_IF_ELSE_ZERO: 33, ca.OP_AND: 35, ca.OP_OR: 36}
_CONST, _INPUT, _OUTPUT = 25, 26, 27


class UnsupportedFunction(ValueError):
    """The Function is not an SX Function the kernel can run (an operation it lacks, a call)."""


@dataclass(frozen=True)
class Tape:
    """An SX Function's instructions as the kernel's arrays (one entry per instruction)."""

    code: np.ndarray  # (instructions,) uint8: the kernel's operation
    out: np.ndarray  # (instructions,) int32: the register written; for an output, the output
    a: np.ndarray  # (instructions,) int32: the first operand; a constant's index; an input's index
    b: np.ndarray  # (instructions,) int32: the second operand; an input's or output's nonzero
    constants: np.ndarray  # (constants,) float64
    registers: int  # the work registers a point needs
    nnz_in: np.ndarray  # (inputs,) int64
    nnz_out: np.ndarray  # (outputs,) int64


def evaluation() -> str:
    """``PREDYN_NODE_EVALUATION`` (one of :data:`EVALUATIONS`; ``tape`` when unset)."""
    value = os.environ.get("PREDYN_NODE_EVALUATION", "tape")
    if value not in EVALUATIONS:
        raise InputError("environment variable PREDYN_NODE_EVALUATION", "", f"{value!r} is not one of {', '.join(EVALUATIONS)}")
    return value


def _records(fn: ca.Function) -> np.ndarray:
    """(instructions, 4) int32: (operation, i0, i1, i2) of each instruction, CasADi's ``ScalarAtomic``
    as its serialization holds them, located by the first instructions and checked against
    CasADi's instruction accessors at a sample of instructions."""
    n = fn.n_instructions()
    chars = np.frombuffer(fn.serialize().encode("ascii"), dtype=np.uint8) - ord("a")
    raw = (chars[0::2] | (chars[1::2] << 4)).astype(np.uint8).tobytes()  # each byte as two letters, low half first
    # the anchor: the first instruction whose record CasADi's accessors give whole, and the next one's start
    anchor = next((k for k in range(min(n - 1, 64)) if _expected(fn, k).size == 4), None)
    if anchor is None:
        raise UnsupportedFunction(f"{fn.name()}: no instruction to find its serialization's records by")
    head = np.concatenate([_expected(fn, anchor), _expected(fn, anchor + 1)[:2]])
    found = raw.find(head.astype("<i4").tobytes())
    start = found - 16 * anchor
    if found < 0 or start < 0 or start + 16 * n > len(raw):
        raise UnsupportedFunction(f"{fn.name()}: its instructions were not found in its serialization")
    records = np.frombuffer(raw, dtype="<i4", count=4 * n, offset=start).reshape(n, 4)
    for k in sorted({0, n - 1, *range(0, n, max(1, n // 64))}):
        want = _expected(fn, k)
        same = np.array_equal(records[k, :want.size], want)
        if same and want[0] == ca.OP_CONST:  # its value, bit for bit, where i1 and i2 are
            same = records[k, 2:].tobytes() == np.array([fn.instruction_constant(k)], dtype="<f8").tobytes()
        if not same:
            raise UnsupportedFunction(f"{fn.name()}: instruction {k} of its serialization is not CasADi's")
    return records


def _expected(fn: ca.Function, k: int) -> np.ndarray:
    """The record fields of instruction k that CasADi's accessors give: (operation, i0, i1, i2)
    but a constant's value, and a unary operation's unused i2."""
    op, ins, outs = fn.instruction_id(k), list(fn.instruction_input(k)), list(fn.instruction_output(k))
    if op == ca.OP_CONST:
        return np.array([op, outs[0]])
    if op == ca.OP_OUTPUT:  # i0: the output; i1: the register; i2: the output's nonzero
        return np.array([op, outs[0], ins[0], outs[1]])
    return np.array([op, outs[0], *ins])  # an input: i1, i2 are the input and its nonzero


def read_tape(fn: ca.Function) -> Tape:
    """The tape of an SX Function (:class:`UnsupportedFunction` if the kernel cannot run it)."""
    if not fn.is_a("SXFunction"):
        raise UnsupportedFunction(f"{fn.name()} is not an SX Function")
    if fn.n_instructions() == 0:
        raise UnsupportedFunction(f"{fn.name()} has no instructions")
    records = _records(fn)
    op, i0, i1, i2 = records.T
    lookup = np.zeros(128, dtype=np.uint8)
    for table in (_UNARY, _BINARY):
        for casadi_op, code in table.items():
            lookup[casadi_op] = code
    lookup[[ca.OP_CONST, ca.OP_INPUT, ca.OP_OUTPUT]] = _CONST, _INPUT, _OUTPUT
    known = (op >= 0) & (op < lookup.size)
    if not known.all() or not lookup[op].all():
        first = int(np.flatnonzero(~known | (lookup[np.clip(op, 0, lookup.size - 1)] == 0))[0])
        raise UnsupportedFunction(f"{fn.name()}: operation {int(op[first])} (instruction {first}) is not in the kernel")
    code = lookup[op]
    is_const, is_output = code == _CONST, code == _OUTPUT
    is_unary = np.isin(op, list(_UNARY))
    constants = np.ascontiguousarray(records[is_const, 2:]).view("<f8").ravel().astype(np.float64)
    out, a = i0.copy(), i1.copy()
    a[is_const] = np.arange(int(is_const.sum()))
    b = np.where(is_unary | is_const, 0, i2)
    is_binary = np.isin(op, list(_BINARY))
    used = np.concatenate([out[~is_output], a[is_unary | is_binary | is_output], b[is_binary]])
    registers = int(used.max(initial=0)) + 1
    nnz_in = np.array([fn.nnz_in(i) for i in range(fn.n_in())], dtype=np.int64)
    nnz_out = np.array([fn.nnz_out(i) for i in range(fn.n_out())], dtype=np.int64)
    is_input = code == _INPUT
    inside = (used.min(initial=0) >= 0 and registers <= max(fn.sz_w(), 1)
              and _within(a[is_input], b[is_input], nnz_in) and _within(out[is_output], b[is_output], nnz_out))
    if not inside:  # the kernel would read or write outside its arrays
        raise UnsupportedFunction(f"{fn.name()}: its serialization's registers or nonzeros are out of range")
    return Tape(code, out.astype(np.int32), a.astype(np.int32), b.astype(np.int32), constants, registers,
                nnz_in, nnz_out)


def _within(which: np.ndarray, nonzero: np.ndarray, nnz: np.ndarray) -> bool:
    """Whether every (input or output ``which``, its ``nonzero``) pair exists (``nnz`` per one)."""
    if not which.size:
        return True
    if which.min() < 0 or which.max() >= nnz.size:
        return False
    return bool(np.all((nonzero >= 0) & (nonzero < nnz[which])))


@cache
def _kernel() -> ctypes.CDLL | None:
    """The compiled kernel (built on first use, cached on disk), or None without gcc (warned)."""
    source = resources.files("predyn.optim").joinpath("tape_kernel.c").read_text()
    try:
        library = codegen.library("tape_kernel", source, ("-O3",))
    except codegen.CompileError as exc:
        warnings.warn(f"predyn: {exc}; node derivatives run in CasADi's virtual machine", RuntimeWarning, stacklevel=2)
        return None
    kernel = ctypes.CDLL(str(library))
    kernel.tape_eval.restype = ctypes.c_int
    return kernel


@cache
def _pool(threads: int) -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=threads, thread_name_prefix="predyn-tape")


def _pointer(a: np.ndarray, offset: int = 0) -> ctypes.c_void_p:
    return ctypes.c_void_p(a.ctypes.data + offset * a.itemsize)


class MappedTape:
    """An SX Function (``tape``: :func:`read_tape` of ``fn``) at ``n_points`` points per call, run by
    the kernel on ``threads`` threads.

    Called like :class:`predyn.optim.derivatives.Buffered` on the Function mapped over the
    points (``fn`` is that mapped Function, for its sparsities): each input's nonzeros point
    after point, each output's likewise; the output arrays are reused by the next call.
    """

    def __init__(self, tape: Tape, fn: ca.Function, n_points: int, threads: int = 2) -> None:
        self.kernel = _kernel()
        if self.kernel is None:
            raise UnsupportedFunction("no compiled kernel")
        self.tape = tape
        self.fn = fn.map(n_points, "thread", threads) if n_points > 1 else fn
        self.n_points = n_points
        self._args = [np.zeros(n_points * int(k)) for k in self.tape.nnz_in]
        self._res = [np.zeros(n_points * int(k)) for k in self.tape.nnz_out]
        bounds = np.linspace(0, n_points, min(threads, n_points) + 1).round().astype(int)
        self._chunks = [(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:]) if hi > lo]
        self._work = [np.empty(self.tape.registers * (hi - lo)) for lo, hi in self._chunks]
        self._calls = [self._call_arguments(lo, hi, work) for (lo, hi), work in zip(self._chunks, self._work)]

    def _call_arguments(self, lo: int, hi: int, work: np.ndarray) -> tuple:
        t = self.tape
        x = (ctypes.c_void_p * len(self._args))(*[_pointer(a, lo * int(k)) for a, k in zip(self._args, t.nnz_in)])
        y = (ctypes.c_void_p * len(self._res))(*[_pointer(r, lo * int(k)) for r, k in zip(self._res, t.nnz_out)])
        return (ctypes.c_int64(t.code.size), _pointer(t.code), _pointer(t.out), _pointer(t.a), _pointer(t.b),
                _pointer(t.constants), ctypes.c_int64(hi - lo), x, _pointer(t.nnz_in), y, _pointer(t.nnz_out),
                _pointer(work))

    def _run(self, call: tuple) -> None:
        status = self.kernel.tape_eval(*call)
        if status != 0:
            raise RuntimeError(f"{self.fn.name()}: the tape kernel stopped at instruction {status - 1}")

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        for buf, a in zip(self._args, args):
            buf[:] = a
        if len(self._calls) == 1:
            self._run(self._calls[0])
        else:
            for future in [_pool(len(self._calls)).submit(self._run, call) for call in self._calls]:
                future.result()
        return self._res
