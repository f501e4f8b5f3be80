"""Array operations shared by the float (NumPy) and symbolic (CasADi SX/MX) paths.

The kinematics and dynamics are written once against these few functions, so the
same code evaluates on floats and builds CasADi expression graphs.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

Array = Any  # np.ndarray, ca.SX, ca.MX or ca.DM

_SNAP = 1e-14


def is_symbolic(*values: Any) -> bool:
    """True when any value is a CasADi SX or MX expression."""
    return any(isinstance(v, (ca.SX, ca.MX)) for v in values)


def snap(value: float) -> float:
    """Round a constant to exactly 0, ±1 when it is one up to rounding, so that
    CasADi's graph construction drops the multiplications by it."""
    for exact in (0.0, 1.0, -1.0):
        if abs(value - exact) < _SNAP:
            return exact
    return value


def cos(x: Array) -> Array:
    if is_symbolic(x):
        return ca.cos(x)
    return snap(float(np.cos(x)))


def sin(x: Array) -> Array:
    if is_symbolic(x):
        return ca.sin(x)
    return snap(float(np.sin(x)))


def matrix(rows: list[list[Array]]) -> Array:
    """A matrix from nested rows of scalars (floats or symbols)."""
    if any(is_symbolic(v) for row in rows for v in row):
        return ca.vertcat(*[ca.horzcat(*row) for row in rows])
    return np.array(rows, dtype=float)


def column(values: list[Array]) -> Array:
    if any(is_symbolic(v) for v in values):
        return ca.vertcat(*values)
    return np.array(values, dtype=float).reshape(-1, 1)


def trace_of_product(x: Array, y: Array) -> Array:
    """tr(X Y) without forming the product."""
    if is_symbolic(x, y):
        return ca.sum1(ca.sum2(x * y.T))
    return float(np.sum(np.asarray(x) * np.asarray(y).T))


def dot(x: Array, y: Array) -> Array:
    """Inner product of two column vectors."""
    if is_symbolic(x, y):
        return ca.dot(x, y)
    return float(np.sum(np.asarray(x) * np.asarray(y)))


def stack(values: list[Array]) -> Array:
    """A column of scalars, symbolic or float."""
    if any(is_symbolic(v) for v in values):
        return ca.vertcat(*values)
    return np.array([float(np.asarray(v).reshape(())) for v in values])


def entry(x: Array, i: int) -> Array:
    """Element i of a vector given as an array or a CasADi column."""
    if is_symbolic(x):
        return x[i]
    return np.asarray(x).reshape(-1)[i]
