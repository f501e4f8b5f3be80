"""nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` as CasADi Callbacks over the node blocks.

g = [picked node rows of each block; g_rest], f = Σ block efforts + f_rest, where f_rest
and g_rest are small graphs in x (the jerk term, end states, control points) that CasADi
differentiates. The node parts come from :class:`predyn.optim.derivatives.NodeBlock`:
one evaluation of every node's first derivatives per iterate serves all three callbacks
(the solver asks for f, ∇f, g, ∂g/∂x and the Hessian at the same x), and the callbacks
read and write CasADi's buffers directly (``eval_buffer``). The output sparsities are the
structural products of the node functions' sparsities and the B-spline basis.
"""

from __future__ import annotations

from collections.abc import Callable

import casadi as ca
import numpy as np

from predyn.optim.derivatives import (N_PARTS, WINDOW, Buffered, FirstOrder, NodeBlock, add_window_products, pattern,
                                      read_tapes)


class _BufferCallback(ca.Callback):
    """A Callback of (x, p[, lam_f, lam_g]) whose ``evaluate(args) -> outputs`` works on nonzero arrays."""

    def __init__(self, name: str, names_in: list[str], names_out: list[str], sp_in: list[ca.Sparsity],
                 sp_out: list[ca.Sparsity], evaluate: Callable[[list[np.ndarray]], list[np.ndarray]]) -> None:
        ca.Callback.__init__(self)
        self._names_in, self._names_out = names_in, names_out
        self._sp_in, self._sp_out = sp_in, sp_out
        self._evaluate = evaluate
        self.construct(name, {})

    def get_n_in(self) -> int:
        return len(self._sp_in)

    def get_n_out(self) -> int:
        return len(self._sp_out)

    def get_name_in(self, i: int) -> str:
        return self._names_in[i]

    def get_name_out(self, i: int) -> str:
        return self._names_out[i]

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return self._sp_in[i]

    def get_sparsity_out(self, i: int) -> ca.Sparsity:
        return self._sp_out[i]

    def has_eval_buffer(self) -> bool:
        return True

    def eval_buffer(self, arg, res) -> int:
        outs = self._evaluate([np.zeros(0) if a is None else np.frombuffer(a, dtype=np.float64) for a in arg])
        for buf, out in zip(res, outs):
            if buf is not None:  # an empty or unrequested output
                np.frombuffer(buf, dtype=np.float64)[:] = out
        return 0


class NodeDerivatives:
    """Values and exact derivatives of the NLP over its node blocks, cached for the last x."""

    def __init__(self, x: ca.MX, blocks: list[NodeBlock], f_rest: ca.MX, g_rest: ca.MX) -> None:
        self.blocks = blocks
        self.n_x = x.numel()
        self.n_ctrl = blocks[0].n_ctrl
        self.n_joint = blocks[0].n_joint
        lam_f, lam_rest = ca.MX.sym("lam_f"), ca.MX.sym("lam_rest", g_rest.numel())
        self.rest_first = Buffered(ca.Function("rest_first", [x], [ca.densify(f_rest), ca.densify(ca.gradient(f_rest, x)),
                                                                   ca.densify(g_rest), ca.jacobian(g_rest, x)]))
        hess_rest = ca.triu(ca.hessian(lam_f * f_rest + ca.dot(lam_rest, g_rest), x)[0])
        self.rest_hessian = Buffered(ca.Function("rest_hess", [x, lam_f, lam_rest], [hess_rest]))
        self.block_rows = np.cumsum([0] + [len(b.picks) for b in blocks])
        self.n_g = int(self.block_rows[-1]) + g_rest.numel()
        self._cached_x: np.ndarray | None = None
        self._cached: tuple[list[FirstOrder], list[np.ndarray]] = ([], [])
        self._jacobian_pattern()
        self._hessian_pattern()
        read_tapes(blocks)
        for b in blocks:
            b.prepare()

    # -- sparsity ------------------------------------------------------------------------
    def _jacobian_pattern(self) -> None:
        """jac_g's sparsity and, for each nonzero, its place in [picked jacobians of each block; rest nonzeros]."""
        rows, cols, sources, base = [], [], [], 0
        for b, offset in zip(self.blocks, self.block_rows):
            rows_pattern = pattern(b.derivatives.first.sparsity_out(3))[:b.n_rows].reshape(b.n_rows, N_PARTS, b.n_joint)
            starts, bw = b.window
            c_pick, r_pick = np.divmod(np.asarray(b.picks), b.n_rows)
            structure = np.einsum("pdi,dpw->piw", rows_pattern[r_pick], np.abs(bw[:, c_pick])) > 0
            p, i, w = np.nonzero(structure)
            rows.append(offset + p)
            cols.append(i * self.n_ctrl + starts[c_pick[p]] + w)
            # where b.row_jacobians holds it: (node, row, i, w)
            sources.append(base + np.ravel_multi_index((c_pick[p], r_pick[p], i, w),
                                                       (b.n_nodes, b.n_rows, b.n_joint, WINDOW)))
            base += b.n_nodes * b.n_rows * b.n_joint * WINDOW
        rest_sp = self.rest_first.fn.sparsity_out(3)
        r_rest, c_rest = (np.asarray(v, dtype=np.int64) for v in rest_sp.get_triplet())
        rows.append(self.block_rows[-1] + r_rest)
        cols.append(c_rest)
        sources.append(base + np.arange(r_rest.size))
        rows, cols, sources = (np.concatenate(v).astype(np.int64) for v in (rows, cols, sources))
        self.jac_sparsity = ca.Sparsity.triplet(self.n_g, self.n_x, rows.tolist(), cols.tolist())
        self._jac_source = sources[np.lexsort((rows, cols))]  # CasADi's order: column by column

    def _hessian_pattern(self) -> None:
        """hess_lag's (upper triangular) sparsity, and its nonzeros' flat positions in the (n_x, n_x) sum."""
        total = np.zeros((self.n_joint, self.n_ctrl, self.n_joint, self.n_ctrl))
        for b in self.blocks:
            h = b.derivatives.hessian_pattern().reshape(N_PARTS, b.n_joint, N_PARTS, b.n_joint)
            layout = np.broadcast_to(h.transpose(1, 3, 0, 2)[:, :, None], (b.n_joint, b.n_joint, b.n_nodes, N_PARTS, N_PARTS))
            add_window_products(total, np.ascontiguousarray(layout), np.abs(b.window_products), b.window[0])
        total = total.reshape(self.n_x, self.n_x)
        rest_sp = self.rest_hessian.fn.sparsity_out(0)
        r_rest, c_rest = (np.asarray(v, dtype=np.int64) for v in rest_sp.get_triplet())
        total[r_rest, c_rest] += 1
        rows, cols = np.nonzero(np.triu(total) > 0)
        self.hess_sparsity = ca.Sparsity.triplet(self.n_x, self.n_x, rows.tolist(), cols.tolist())
        r_sorted, c_sorted = (np.asarray(v, dtype=np.int64) for v in self.hess_sparsity.get_triplet())
        self._hess_flat = r_sorted * self.n_x + c_sorted
        self._rest_hess_flat = r_rest * self.n_x + c_rest

    # -- evaluation ------------------------------------------------------------------------
    def _first_order(self, x: np.ndarray) -> tuple[list[FirstOrder], list[np.ndarray]]:
        """Each block's :class:`FirstOrder` and rest_first's (f, ∇f, g, ∂g/∂x) at x, kept for the
        last x: IPOPT asks for grad_f and jac_g at the same iterate."""
        if self._cached_x is None or not np.array_equal(self._cached_x, x):
            p = x.reshape(self.n_joint, self.n_ctrl).T
            self._cached = [b.first_order(p) for b in self.blocks], self.rest_first(x)
            self._cached_x = x.copy()
        return self._cached

    def grad_f(self, args: list[np.ndarray]) -> list[np.ndarray]:
        firsts, (f_rest, grad_rest, _, _) = self._first_order(args[0])
        f, grad = float(f_rest[0]), grad_rest.copy()
        for b, first in zip(self.blocks, firsts):
            fb, gb = b.objective(first)
            f += fb
            grad = grad + gb.ravel()
        return [np.array([f]), grad]

    def jac_g(self, args: list[np.ndarray]) -> list[np.ndarray]:
        firsts, (_, _, g_rest, jac_rest) = self._first_order(args[0])
        g = np.concatenate([b.picked_rows(first) for b, first in zip(self.blocks, firsts)] + [g_rest])
        values = [b.row_jacobians(first).ravel() for b, first in zip(self.blocks, firsts)]
        values.append(jac_rest)
        return [g, np.concatenate(values)[self._jac_source]]

    def hess_lag(self, args: list[np.ndarray]) -> list[np.ndarray]:
        x, _, lam_f, lam_g = args
        sigma = float(lam_f[0])
        total = np.zeros((self.n_joint, self.n_ctrl, self.n_joint, self.n_ctrl))
        for b, first, lo, hi in zip(self.blocks, self._first_order(x)[0], self.block_rows[:-1], self.block_rows[1:]):
            b.add_hessian(total, first, lam_g[lo:hi], sigma)
        total = total.ravel()
        (rest,) = self.rest_hessian(x, lam_f, lam_g[self.block_rows[-1]:])
        total[self._rest_hess_flat] += rest
        return [total[self._hess_flat]]

    def functions(self) -> dict[str, ca.Function]:
        """nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` (upper triangle)."""
        x, p = ca.Sparsity.dense(self.n_x, 1), ca.Sparsity.dense(0, 1)
        return {
            "grad_f": _BufferCallback("grad_f", ["x", "p"], ["f", "grad_f_x"], [x, p],
                                      [ca.Sparsity.dense(1, 1), ca.Sparsity.dense(self.n_x, 1)], self.grad_f),
            "jac_g": _BufferCallback("jac_g", ["x", "p"], ["g", "jac_g_x"], [x, p],
                                     [ca.Sparsity.dense(self.n_g, 1), self.jac_sparsity], self.jac_g),
            "hess_lag": _BufferCallback("hess_lag", ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"],
                                        [x, p, ca.Sparsity.dense(1, 1), ca.Sparsity.dense(self.n_g, 1)],
                                        [self.hess_sparsity], self.hess_lag),
        }


def derivative_functions(x: ca.MX, blocks: list[NodeBlock], f_rest: ca.MX, g_rest: ca.MX) -> dict[str, ca.Function]:
    """nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` for g = [node rows of each block; g_rest],
    f = Σ block efforts + f_rest (see :class:`NodeDerivatives`)."""
    return NodeDerivatives(x, blocks, f_rest, g_rest).functions()
