"""Clamped cubic B-splines on [0, T]: basis matrices and their exact derivatives.

A profile is q(t) = Σ_j N_j(t) P_j with P the control points; ``basis(times, ...)``
returns the (len(times), n_ctrl) matrix of N_j (or of its first or second time
derivative), so profiles at many times are one matrix product with P. The interior
knots are uniform, except that one may be pinned to a given time (the end of double
support): a profile can then change its behaviour exactly there.
"""

from __future__ import annotations

import numpy as np

DEGREE = 3
# Control points 0 … k − 1 alone shape a profile before the pinned knot k, the others are
# shared with what follows it. With one span (k = 1) the leading foot's toe joint, fixed from
# the lift-off on, could only move as c (1 − t/t_ds)³ through double support (its angle,
# speed and acceleration at the strike tied to one number), and the seed's case failed with
# 10 and 12 control points (README, "What if?").
MIN_SPANS_BEFORE_PIN = 2


def breakpoints(n_ctrl: int, duration: float, pinned: float | None = None) -> np.ndarray:
    """The n_ctrl − 2 distinct knots on [0, duration] (s): uniform, the interior one nearest
    ``pinned`` moved onto it — unless that one is the first interior knot and there are
    more: then ``MIN_SPANS_BEFORE_PIN`` even spans before ``pinned`` and the rest even after it."""
    if n_ctrl < DEGREE + 1:
        raise ValueError(f"a cubic B-spline needs at least {DEGREE + 1} control points")
    inner = np.linspace(0.0, duration, n_ctrl - DEGREE + 1)
    if pinned is None or not 0.0 < pinned < duration or len(inner) <= 2:
        return inner
    k = 1 + int(np.argmin(np.abs(inner[1:-1] - pinned)))
    if k >= MIN_SPANS_BEFORE_PIN or len(inner) <= MIN_SPANS_BEFORE_PIN + 1:
        inner[k] = pinned
        return inner
    return np.concatenate([np.linspace(0.0, pinned, MIN_SPANS_BEFORE_PIN + 1)[:-1],
                           np.linspace(pinned, duration, len(inner) - MIN_SPANS_BEFORE_PIN)])


def pinned_index(n_ctrl: int, duration: float, pinned: float) -> int:
    """Index j of the breakpoint equal to ``pinned``: control points j … n_ctrl − 1 alone
    shape the profile on [pinned, duration]."""
    return int(np.argmin(np.abs(breakpoints(n_ctrl, duration, pinned) - pinned)))


def knot_after_pin(n_ctrl: int, duration: float, pinned: float, near: float) -> int | None:
    """Index of the interior breakpoint after the pinned one nearest the time ``near`` (s), or
    None when no interior breakpoint lies after the pinned one."""
    u = breakpoints(n_ctrl, duration, pinned)
    after = range(pinned_index(n_ctrl, duration, pinned) + 1, len(u) - 1)
    return min(after, key=lambda j: abs(u[j] - near)) if after else None


def knots(n_ctrl: int, duration: float, pinned: float | None = None) -> np.ndarray:
    """Clamped knot vector (n_ctrl + 4,) on [0, duration]."""
    inner = breakpoints(n_ctrl, duration, pinned)
    return np.concatenate([[0.0] * DEGREE, inner, [duration] * DEGREE])


def _basis_degree(t: float, u: np.ndarray, degree: int) -> np.ndarray:
    """All basis functions of one degree at time t, shape (len(u) − degree − 1,)."""
    count = len(u) - degree - 1
    last = len(u) - 2 - DEGREE  # index of the last non-empty span
    n = np.zeros(len(u) - 1)
    span = min(int(np.searchsorted(u, t, side="right")) - 1, last)
    span = max(span, DEGREE)
    n[span] = 1.0
    for p in range(1, degree + 1):
        nxt = np.zeros(len(u) - 1 - p)
        for i in range(len(nxt)):
            left = (t - u[i]) / (u[i + p] - u[i]) * n[i] if u[i + p] > u[i] else 0.0
            right = (u[i + p + 1] - t) / (u[i + p + 1] - u[i + 1]) * n[i + 1] if u[i + p + 1] > u[i + 1] else 0.0
            nxt[i] = left + right
        n = nxt
    return n[:count]


def _derivative_weights(u: np.ndarray, degree: int, n_funcs: int) -> np.ndarray:
    """Matrix D with N'_{i,degree} = Σ_k D[i, k] N_{k, degree−1}."""
    d = np.zeros((n_funcs, n_funcs + 1))
    for i in range(n_funcs):
        if u[i + degree] > u[i]:
            d[i, i] = degree / (u[i + degree] - u[i])
        if u[i + degree + 1] > u[i + 1]:
            d[i, i + 1] = -degree / (u[i + degree + 1] - u[i + 1])
    return d


def basis(times: np.ndarray, n_ctrl: int, duration: float, derivative: int = 0,
          pinned: float | None = None) -> np.ndarray:
    """(len(times), n_ctrl) values of the basis functions or of their time derivatives (0–3)."""
    u = knots(n_ctrl, duration, pinned)
    out = []
    for t in np.atleast_1d(np.asarray(times, dtype=float)):
        tt = float(np.clip(t, 0.0, duration))
        values = _basis_degree(tt, u, DEGREE - derivative)
        for p in range(DEGREE - derivative + 1, DEGREE + 1):
            n_funcs = len(u) - p - 1
            values = _derivative_weights(u, p, n_funcs) @ values
        out.append(values)
    return np.array(out)
