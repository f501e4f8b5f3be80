"""Exact first and second derivatives of the NLP, node by node.

Each node kind's rows g_k and objective residuals r_k (integrand f_k = ‖r_k‖²) are one SX
function of the joint state z_k = (j, j̇, j̈) (3 × 49) at the node, through the stance
root, and of the node's parameters p_k (the load share, the share of the ZMP's margin, a
reference posture). The decision vector enters linearly: z_k = A_k x (rows of the
B-spline basis matrices). So, exactly,

    ∂g_k/∂x = J_k A_k,     ∇ₓf_k = 2 A_kᵀ R_kᵀ r_k,     ∇²ₓ(σ f + λᵀ g) = Σ_k A_kᵀ H_k A_k,

with J_k = ∂g_k/∂z, R_k = ∂r_k/∂z and H_k = 2 σ w_k R_kᵀ R_k + ∇²_z(μ_kᵀ r_k + λ_kᵀ g_k),
μ_k = 2 σ w_k r_k taken as numbers: the curvature of the effort folds into the same
weighted sum of torques as the torque-limit rows' (one SX Hessian of a linear
combination), and the Gauss–Newton part is a (dense) product per node. J_k and R_k come from one
SX Jacobian of [g_k; r_k] (they share the inverse dynamics), evaluated once per iterate
for the gradient, the Jacobian and the Hessian (:mod:`predyn.optim.nlp_callbacks`).

The SX node functions' first and second derivatives run on a tape of their instructions
over all of a kind's nodes at once (:mod:`predyn.optim.tape`; CasADi's virtual machine,
mapped over the nodes on threads, where the tape cannot run them), their values in CasADi's
graph of the NLP; the products with A_k are small dense contractions done here in numpy: A_k
touches at most ``WINDOW`` consecutive control points of each DOF.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from predyn.optim import tape
from predyn.optim.tape import MappedTape

N_PARTS = 3  # j, j̇, j̈
WINDOW = 4  # control points of one DOF a cubic B-spline node depends on, at most
EVALUATED = ("first", "hessian", "outer")  # the node kinds' functions an iterate evaluates


class NodeKindDerivatives:
    """SX functions of one node kind, of (z (3·n_joint,), p = [share; margin_share; q_ref (n_dof,);
    load_values]): a node function of (q, q̇, q̈, share, margin_share, q_ref, load_values) → (rows g,
    residuals r, torques t) composed with the stance root, the residuals again as an outer function
    φ(τ, z) of torque symbols τ (r = φ(t(z), z)), and their derivatives (built on first use)."""

    def __init__(self, name: str, node: ca.Function, outer: ca.Function, root: ca.Function, n_joint: int) -> None:
        self.name = name
        self.z = ca.SX.sym("z", N_PARTS * n_joint)
        n_ref = node.size1_in(5)
        self.p = ca.SX.sym("p", 2 + n_ref + node.size1_in(6))
        q, qd, qdd = root(self.z[:n_joint], self.z[n_joint:2 * n_joint], self.z[2 * n_joint:])
        params = (self.p[0], self.p[1], self.p[2:2 + n_ref], self.p[2 + n_ref:])
        # the stance root and the node share subexpressions once composed: merge them
        self.g, self.r, self.t = ca.cse(node(q, qd, qdd, *params))
        self.tau = ca.SX.sym("tau", self.t.numel())
        self.phi = outer(self.tau, q, qd, qdd, *params)
        self.value = ca.Function(f"{name}_z", [self.z, self.p], [self.g, ca.sumsqr(self.r)])  # → (g (rows,), f)
        self._tapes: dict[str, tape.Tape | None] = {}

    def tape(self, name: str) -> tape.Tape | None:
        """:func:`~predyn.optim.tape.read_tape` of the function ``name`` (``first``, ``hessian`` or
        ``outer``), read once (≈ 1–2 s for a node Hessian); None where the kernel cannot run it."""
        if name not in self._tapes:
            try:
                self._tapes[name] = tape.read_tape(getattr(self, name))
            except tape.UnsupportedFunction:
                self._tapes[name] = None
        return self._tapes[name]

    @cached_property
    def outer(self) -> ca.Function:
        """(τ, z, p, μ (residuals,)) → (c = ∂(μᵀφ)/∂τ (torques,), Φ = ∇²_(τ, z) μᵀφ ((torques + 3·n_joint)
        square)): the residuals' own curvature, outside the inverse dynamics."""
        mu = ca.SX.sym("mu", self.r.numel())
        hess, grad = ca.hessian(ca.dot(mu, self.phi), ca.vertcat(self.tau, self.z))
        return ca.Function(f"{self.name}_outer", [self.tau, self.z, self.p, mu], [grad[:self.tau.numel()], hess])

    @cached_property
    def curved_in_torques(self) -> bool:
        """Whether Φ has entries in τ's rows: the node Hessian then needs ∂t/∂z (:attr:`first`)."""
        n_t = self.tau.numel()
        rows, _ = self.outer.sparsity_out(1).get_triplet()
        return any(r < n_t for r in rows)

    @cached_property
    def first(self) -> ca.Function:
        """→ (g (rows,), r (residuals,), t (torques,), ∂[g; r; t′]/∂z), differentiated once; t′ is t
        where the residuals curve in the torques (:attr:`curved_in_torques`), else empty."""
        inner = self.t if self.curved_in_torques else ca.SX(0, 1)
        jac = ca.jacobian(ca.vertcat(self.g, self.r, inner), self.z)
        return ca.Function(f"{self.name}_first", [self.z, self.p], [self.g, self.r, self.t, jac])

    @cached_property
    def hessian(self) -> ca.Function:
        """(z, p, λ (rows,), c (torques,)) → ∇²_z (cᵀ t + λᵀ g) (3·n_joint square): the inverse
        dynamics' curvature, weighted by the rows' multipliers and the residuals' seeds c."""
        lam = ca.SX.sym("lam", self.g.numel())
        seeds = ca.SX.sym("c", self.t.numel())
        hess = ca.hessian(ca.dot(seeds, self.t) + ca.dot(lam, self.g), self.z)[0]
        return ca.Function(f"{self.name}_hess", [self.z, self.p, lam, seeds], [hess])

    def hessian_pattern(self) -> np.ndarray:
        """(3·n_joint, 3·n_joint) 0/1: where a node's Hessian in z can be nonzero — the inverse
        dynamics' part, the Gauss–Newton product RᵀR and the outer part MᵀΦM, M = [∂t/∂z; I]."""
        n_g, n_r = self.g.numel(), self.r.numel()
        jac = pattern(self.first.sparsity_out(3))
        jr, jt = jac[n_g:n_g + n_r], jac[n_g + n_r:]
        m = np.vstack([jt if self.curved_in_torques else np.zeros((self.tau.numel(), self.z.numel())),
                       np.eye(self.z.numel())])
        total = pattern(self.hessian.sparsity_out(0)) + jr.T @ jr + m.T @ pattern(self.outer.sparsity_out(1)) @ m
        return (total > 0).astype(float)


def read_tapes(blocks: list["NodeBlock"], threads: int = 2) -> None:
    """Read the tapes the ``blocks`` evaluate on, ``threads`` at a time: CasADi lets go of Python's
    lock while it serializes a Function (most of a tape's seconds). The functions themselves are
    built first, on this thread: CasADi's symbolic operations are not documented as thread-safe."""
    wanted = {(id(b.derivatives), name): (b.derivatives, name) for b in blocks for name in b.tapes_wanted()}
    for kind, name in wanted.values():
        getattr(kind, name)
    with ThreadPoolExecutor(max_workers=threads) as pool:
        list(pool.map(lambda job: job[0].tape(job[1]), wanted.values()))


class Buffered:
    """A CasADi Function evaluated on numpy arrays without DM conversions (``Function.buffer``).

    :meth:`__call__` takes each input's structural nonzeros (column-major: for a dense
    matrix ``np.ravel(a, order="F")``) and returns each output's, buffers reused by the next call.
    """

    def __init__(self, fn: ca.Function) -> None:
        self.fn = fn
        self.buffer, self._evaluate = fn.buffer()
        self._args = [np.zeros(fn.nnz_in(i)) for i in range(fn.n_in())]
        self._res = [np.zeros(fn.nnz_out(i)) for i in range(fn.n_out())]
        for i, a in enumerate(self._args):
            self.buffer.set_arg(i, memoryview(a))
        for i, r in enumerate(self._res):
            self.buffer.set_res(i, memoryview(r))

    def __call__(self, *args: np.ndarray) -> list[np.ndarray]:
        for buf, a in zip(self._args, args):
            buf[:] = a
        self._evaluate()
        if self.buffer.ret() != 0:
            raise RuntimeError(f"{self.fn.name()} failed to evaluate")
        return self._res


def dense_index(sp: ca.Sparsity) -> np.ndarray:
    """Flat (row-major) positions of ``sp``'s nonzeros, in their order, in a dense (rows, cols) array."""
    rows, cols = (np.asarray(v, dtype=np.int64) for v in sp.get_triplet())
    return rows * sp.size2() + cols


def to_dense(nz: np.ndarray, sp: ca.Sparsity, index: np.ndarray) -> np.ndarray:
    """(rows, cols) array of nonzeros ``nz`` of ``sp`` at their :func:`dense_index` ``index``."""
    out = np.zeros(sp.size1() * sp.size2())
    out[index] = nz
    return out.reshape(sp.size1(), sp.size2())


def pattern(sp: ca.Sparsity) -> np.ndarray:
    """A dense (rows, cols) array: 1 at ``sp``'s structural nonzeros, else 0."""
    return to_dense(np.ones(sp.nnz()), sp, dense_index(sp))


@dataclass
class FirstOrder:
    """One node kind's values and first derivatives at one iterate (numpy, per node c)."""

    z: np.ndarray  # (3·n_joint, nodes): the joint states
    g: np.ndarray  # (rows, nodes)
    r: np.ndarray  # (residuals, nodes)
    t: np.ndarray  # (torques, nodes): what the residuals are an outer function of
    jac_g: np.ndarray  # (nodes, rows, n_joint, 3): ∂g/∂z, z's parts last
    jac_r: np.ndarray  # (nodes, residuals, 3·n_joint): R = ∂r/∂z
    jac_t: np.ndarray  # (nodes, torques, 3·n_joint) where the residuals curve in the torques, else (nodes, 0, ·)


@dataclass
class NodeBlock:
    """The nodes of one kind inside the NLP: which rows of theirs enter g, and how z depends on x.

    ``picks`` index vec(G) of the (rows × nodes) output, column by column; ``weights`` are
    the quadrature weights of the objective integrand; ``basis`` the (3, nodes, n_ctrl) rows
    of the B-spline basis and its derivatives at these nodes; ``params`` (2 + n_dof, nodes)
    each node's p. x is vec(P), P (n_ctrl, n_joint).
    """

    derivatives: NodeKindDerivatives
    basis: np.ndarray
    params: np.ndarray
    weights: np.ndarray
    picks: list[int]
    n_rows: int
    threads: int = 2

    @property
    def n_nodes(self) -> int:
        return self.basis.shape[1]

    @property
    def n_ctrl(self) -> int:
        return self.basis.shape[2]

    @property
    def n_joint(self) -> int:
        return self.derivatives.value.size1_in(0) // N_PARTS

    def _map(self, fn: ca.Function) -> ca.Function:
        return fn.map(self.n_nodes, "thread", self.threads) if self.n_nodes > 1 else fn

    # -- the NLP's graph (MX) ---------------------------------------------------------------
    @cached_property
    def selector(self) -> ca.DM:
        """A (3·n_joint·nodes × n_joint·n_ctrl): z of node c, part d, DOF i is row c·3·n_joint + d·n_joint + i."""
        parts, nodes, n_ctrl = self.basis.shape
        rows, cols, vals = [], [], []
        for c in range(nodes):
            for d in range(parts):
                nz = np.flatnonzero(self.basis[d, c])
                for i in range(self.n_joint):
                    rows += [c * parts * self.n_joint + d * self.n_joint + i] * len(nz)
                    cols += [i * n_ctrl + m for m in nz]
                    vals += [self.basis[d, c, m] for m in nz]
        return ca.DM.triplet(rows, cols, ca.DM(vals), parts * self.n_joint * nodes, self.n_joint * n_ctrl)

    def values(self, x: ca.MX) -> tuple[ca.MX, ca.MX]:
        """(picked rows, Σ weights · f) of these nodes."""
        states = ca.reshape(ca.mtimes(self.selector, x), -1, self.n_nodes)
        g, f = self._map(self.derivatives.value)(states, ca.DM(self.params))
        return ca.vec(g)[self.picks], ca.mtimes(f, ca.DM(self.weights))

    # -- numeric derivatives -------------------------------------------------------------------
    @cached_property
    def window(self) -> tuple[np.ndarray, np.ndarray]:
        """(start (nodes,), Bw (3, nodes, WINDOW)): node c depends on control points
        start_c … start_c + WINDOW − 1 of each DOF, with basis values Bw[:, c]."""
        starts = np.empty(self.n_nodes, dtype=np.int64)
        for c in range(self.n_nodes):
            used = np.flatnonzero(np.any(self.basis[:, c] != 0, axis=0))
            if used.size and used[-1] - used[0] >= WINDOW:
                raise ValueError(f"node {c} depends on {used[-1] - used[0] + 1} control points (at most {WINDOW})")
            starts[c] = min(used[0] if used.size else 0, self.n_ctrl - WINDOW)
        cols = starts[:, None] + np.arange(WINDOW)
        return starts, np.take_along_axis(self.basis, cols[None], axis=2)

    def _evaluator(self, name: str) -> Buffered | MappedTape:
        """The node kind's function ``name`` at these nodes per call: on its tape (:mod:`predyn.optim.tape`),
        else in CasADi's VM; in the VM for a kind of one node too (a node Hessian: 6.4 ms in the VM,
        9.6 ms on the tape)."""
        fn = getattr(self.derivatives, name)
        if name in self.tapes_wanted():
            node_tape = self.derivatives.tape(name)
            if node_tape is not None:
                try:
                    return MappedTape(node_tape, fn, self.n_nodes, self.threads)
                except tape.UnsupportedFunction:  # no compiled kernel (warned once)
                    pass
        return Buffered(self._map(fn))

    def tapes_wanted(self) -> list[str]:
        """The node kind's functions (``first``, ``hessian``, ``outer``) these nodes evaluate on tapes."""
        return list(EVALUATED) if tape.evaluation() == "tape" and self.n_nodes > 1 else []

    def prepare(self) -> None:
        """Build the evaluators of the derivatives now (reading tapes takes seconds), not at first use."""
        for name in EVALUATED:
            getattr(self, f"_{name}")

    @cached_property
    def _first(self) -> Buffered | MappedTape:
        return self._evaluator("first")

    @cached_property
    def _hessian(self) -> Buffered | MappedTape:
        return self._evaluator("hessian")

    @cached_property
    def _outer(self) -> Buffered | MappedTape:
        return self._evaluator("outer")

    @cached_property
    def _first_index(self) -> tuple[list[np.ndarray], tuple[np.ndarray, ...]]:
        """Dense positions of g's, r's and t's nonzeros; then, of the Jacobian's nonzeros, which are
        g's rows and their positions in (nodes, rows, n_joint, 3), which are r's and theirs in
        (nodes, residuals, 3·n_joint), and which are t's and theirs in (nodes, torques′, 3·n_joint)."""
        values = [dense_index(self._first.fn.sparsity_out(i)) for i in range(3)]
        sp = self._first.fn.sparsity_out(3)
        rows, cols = (np.asarray(v, dtype=np.int64) for v in sp.get_triplet())
        c, a = np.divmod(cols, N_PARTS * self.n_joint)
        d, i = np.divmod(a, self.n_joint)
        n_res, n_t = self._first.fn.size1_out(1), self._jacobian_torque_rows
        of_g = np.flatnonzero(rows < self.n_rows)
        at_g = ((c[of_g] * self.n_rows + rows[of_g]) * self.n_joint + i[of_g]) * N_PARTS + d[of_g]
        split = []
        for first_row, count in ((self.n_rows, n_res), (self.n_rows + n_res, n_t)):
            of = np.flatnonzero((rows >= first_row) & (rows < first_row + count))
            split += [of, (c[of] * count + rows[of] - first_row) * N_PARTS * self.n_joint + a[of]]
        return values, (of_g, at_g, *split)

    def states(self, p: np.ndarray) -> np.ndarray:
        """Z (3·n_joint, nodes) for control points ``p`` (n_ctrl, n_joint)."""
        z = np.einsum("dcm,mi->dic", self.basis, p)
        return z.reshape(N_PARTS * self.n_joint, self.n_nodes)

    @cached_property
    def _jacobian_torque_rows(self) -> int:
        """Rows of t′ in the first derivatives' Jacobian (:attr:`NodeKindDerivatives.first`)."""
        fn = self._first.fn
        return fn.size1_out(3) - self.n_rows - fn.size1_out(1)

    def first_order(self, p: np.ndarray) -> FirstOrder:
        """g, r, t and their Jacobians in z at every node, for control points ``p`` (n_ctrl, n_joint)."""
        fn = self._first.fn
        z = self.states(p)
        g_nz, r_nz, t_nz, jac_nz = self._first(np.ravel(z, order="F"), np.ravel(self.params, order="F"))
        (g_at, r_at, t_at), (of_g, at_g, of_r, at_r, of_t, at_t) = self._first_index
        n_res = fn.size1_out(1)
        jac_g = np.zeros((self.n_nodes, self.n_rows, self.n_joint, N_PARTS))
        jac_g.ravel()[at_g] = jac_nz[of_g]
        jac_r = np.zeros((self.n_nodes, n_res, N_PARTS * self.n_joint))
        jac_r.ravel()[at_r] = jac_nz[of_r]
        jac_t = np.zeros((self.n_nodes, self._jacobian_torque_rows, N_PARTS * self.n_joint))
        jac_t.ravel()[at_t] = jac_nz[of_t]
        g, r = to_dense(g_nz, fn.sparsity_out(0), g_at), to_dense(r_nz, fn.sparsity_out(1), r_at)
        return FirstOrder(z, g, r, to_dense(t_nz, fn.sparsity_out(2), t_at), jac_g, jac_r, jac_t)

    def objective(self, first: FirstOrder) -> tuple[float, np.ndarray]:
        """(Σ_c w_c ‖r_c‖², its gradient in P (n_joint, n_ctrl))."""
        f = float(np.sum(first.r ** 2, axis=0) @ self.weights)
        gz = 2 * self.weights[:, None] * np.einsum("cka,kc->ca", first.jac_r, first.r)  # (nodes, 3·n_joint)
        grad = np.einsum("cdi,dcm->im", gz.reshape(self.n_nodes, N_PARTS, self.n_joint), self.basis)
        return f, grad

    def picked_rows(self, first: FirstOrder) -> np.ndarray:
        """The rows that enter g, in g's order."""
        return first.g.ravel(order="F")[self.picks]

    def row_jacobians(self, first: FirstOrder) -> np.ndarray:
        """(nodes, rows, n_joint, WINDOW): ∂g/∂P of every row of every node on its node's window
        (one matrix product per node)."""
        bw = self.window[1].transpose(1, 0, 2)  # (nodes, 3, WINDOW)
        flat = first.jac_g.reshape(self.n_nodes, self.n_rows * self.n_joint, N_PARTS)
        return np.matmul(flat, bw).reshape(self.n_nodes, self.n_rows, self.n_joint, WINDOW)

    def add_hessian(self, out: np.ndarray, first: FirstOrder, lam: np.ndarray, sigma: float) -> None:
        """``out`` (n_joint, n_ctrl, n_joint, n_ctrl) += Σ_c A_cᵀ H_c A_c at ``first``'s point, for
        multipliers ``lam`` of the picked rows and objective factor ``sigma`` (σ).

        H_c = 2σw RᵀR + ∇²_z(cᵀt + λᵀg) + MᵀΦM: with μ = 2σw r, the residuals' outer function gives
        the seeds c = ∂(μᵀφ)/∂τ and its own curvature Φ (:attr:`NodeKindDerivatives.outer`), both as
        numbers, so the inverse dynamics are differentiated twice once, with constant seeds."""
        lam_nodes = np.zeros(self.n_rows * self.n_nodes)
        lam_nodes[self.picks] = lam
        scale = sigma * self.weights  # (nodes,)
        mu = 2 * first.r * scale
        z, params = np.ravel(first.z, order="F"), np.ravel(self.params, order="F")
        seeds_nz, outer_nz = self._outer(np.ravel(first.t, order="F"), z, params, np.ravel(mu, order="F"))
        seeds = to_dense(seeds_nz, self._outer.fn.sparsity_out(0), self._seed_index)
        (nz,) = self._hessian(z, params, lam_nodes, np.ravel(seeds, order="F"))
        h = np.zeros((self.n_joint, self.n_joint, self.n_nodes, N_PARTS, N_PARTS))
        flat = h.ravel()
        flat[self._hessian_index] = nz
        self._add_gauss_newton(flat, first.jac_r, 2 * scale)
        if self.derivatives.curved_in_torques:
            h += self._outer_curvature(outer_nz, first.jac_t)
        elif outer_nz.size:  # Φ lies in z alone: its nonzeros are the curvature
            flat[self._outer_z_index] += outer_nz
        add_window_products(out, h, self.window_products, self.window[0])

    def _add_gauss_newton(self, flat: np.ndarray, jac_r: np.ndarray, factor: np.ndarray) -> None:
        """``flat`` (:meth:`add_hessian`'s layout, raveled) += factor_c · R_cᵀR_c at every node c: a dense
        product where R is dense enough (the dynamic effort's residuals), else over the pairs of
        nonzeros R's rows hold (:attr:`_gauss_newton_pairs`)."""
        if self._gauss_newton_pairs is None:
            gn = np.matmul(jac_r.transpose(0, 2, 1), jac_r) * factor[:, None, None]
            parts = gn.reshape(self.n_nodes, N_PARTS, self.n_joint, N_PARTS, self.n_joint).transpose(2, 4, 0, 1, 3)
            flat += parts.ravel()
            return
        k, a, b, starts, at = self._gauss_newton_pairs
        products = jac_r[:, k, a] * jac_r[:, k, b]  # (nodes, pairs of nonzeros)
        flat[at] += np.add.reduceat(products, starts, axis=1) * factor[:, None]

    @cached_property
    def _gauss_newton_pairs(self) -> tuple[np.ndarray, ...] | None:
        """(k, a, b, starts, at): the entries R[k, a]·R[k, b] of RᵀR that can be nonzero, grouped by
        (a, b) (group g starts at ``starts[g]``), and each group's place (nodes, groups) in
        :meth:`add_hessian`'s layout; None where these products are over an eighth of a dense product's."""
        n_g, n_r, n_z = self.n_rows, self.derivatives.r.numel(), N_PARTS * self.n_joint
        jac = pattern(self.derivatives.first.sparsity_out(3))[n_g:n_g + n_r] > 0
        per_row = [np.flatnonzero(row) for row in jac]
        if sum(c.size ** 2 for c in per_row) > n_r * n_z * n_z / 8:
            return None
        k = np.concatenate([np.full(c.size ** 2, r) for r, c in enumerate(per_row)]).astype(np.int64)
        a = np.concatenate([np.repeat(c, c.size) for c in per_row]).astype(np.int64)
        b = np.concatenate([np.tile(c, c.size) for c in per_row]).astype(np.int64)
        order = np.lexsort((b, a))
        k, a, b = k[order], a[order], b[order]
        starts = np.flatnonzero(np.r_[True, (np.diff(a) != 0) | (np.diff(b) != 0)])
        at = self._layout_positions(a[starts], b[starts])
        return k, a, b, starts, at

    @cached_property
    def _outer_z_index(self) -> np.ndarray:
        """Where the mapped Φ's nonzeros lie in :meth:`add_hessian`'s layout, for a Φ in z alone."""
        sp = self._outer.fn.sparsity_out(1)
        size = sp.size1()
        n_t = size - N_PARTS * self.n_joint
        rows, cols = (np.asarray(v, dtype=np.int64) for v in sp.get_triplet())
        c, b = np.divmod(cols, size)
        return self._layout_index(rows - n_t, c * N_PARTS * self.n_joint + b - n_t)

    @cached_property
    def _seed_index(self) -> np.ndarray:
        return dense_index(self._outer.fn.sparsity_out(0))

    @cached_property
    def _outer_index(self) -> np.ndarray:
        """Flat positions of the mapped Φ's nonzeros (rows a, columns (c, b)) in (nodes c, a, b)."""
        sp = self._outer.fn.sparsity_out(1)
        rows, cols = (np.asarray(v, dtype=np.int64) for v in sp.get_triplet())
        c, b = np.divmod(cols, sp.size1())
        return (c * sp.size1() + rows) * sp.size1() + b

    def _outer_curvature(self, outer_nz: np.ndarray, jac_t: np.ndarray) -> np.ndarray:
        """MᵀΦM per node, M = [∂t/∂z; I], in the (n_joint i, n_joint j, nodes, 3 d, 3 e) layout of
        :meth:`add_hessian`, for residuals that curve in the torques (a Φ in z alone is scattered there)."""
        size = self._outer.fn.sparsity_out(1).size1()
        phi = np.zeros(self.n_nodes * size * size)
        phi[self._outer_index] = outer_nz
        phi = phi.reshape(self.n_nodes, size, size)
        n_t = size - N_PARTS * self.n_joint
        cross = np.matmul(jac_t.transpose(0, 2, 1), phi[:, :n_t, n_t:])
        curv = phi[:, n_t:, n_t:] + cross + cross.transpose(0, 2, 1)
        curv += np.matmul(jac_t.transpose(0, 2, 1), np.matmul(phi[:, :n_t, :n_t], jac_t))
        parts = curv.reshape(self.n_nodes, N_PARTS, self.n_joint, N_PARTS, self.n_joint)
        return parts.transpose(2, 4, 0, 1, 3)

    @cached_property
    def window_products(self) -> np.ndarray:
        """K (nodes, 3, 3, WINDOW, WINDOW): K[c, d, e, w, v] = Bw[d, c, w] · Bw[e, c, v]."""
        bw = self.window[1]
        return np.einsum("dcw,ecv->cdewv", bw, bw)

    def _layout_index(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Flat positions of a mapped node Hessian's nonzeros (rows (d, i), columns (c, e, j)) in a
        dense (n_joint i, n_joint j, nodes c, 3 d, 3 e) array."""
        d, i = np.divmod(rows, self.n_joint)
        c, b = np.divmod(cols, N_PARTS * self.n_joint)
        e, j = np.divmod(b, self.n_joint)
        return (((i * self.n_joint + j) * self.n_nodes + c) * N_PARTS + d) * N_PARTS + e

    def _layout_positions(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """(nodes, entries): :meth:`_layout_index` of entries (rows, cols) of a node's (3·n_joint square)
        Hessian at every node."""
        n_z = N_PARTS * self.n_joint
        nodes = np.arange(self.n_nodes)[:, None]
        return self._layout_index(np.broadcast_to(rows, (self.n_nodes, rows.size)), nodes * n_z + cols)

    @cached_property
    def _hessian_index(self) -> np.ndarray:
        """:meth:`_layout_index` of the node Hessians' nonzeros."""
        rows, cols = (np.asarray(v, dtype=np.int64) for v in self._hessian.fn.sparsity_out(0).get_triplet())
        return self._layout_index(rows, cols)


def add_window_products(out: np.ndarray, h: np.ndarray, k: np.ndarray, starts: np.ndarray) -> None:
    """``out`` (n_joint, n_ctrl, n_joint, n_ctrl) += Σ_c A_cᵀ H_c A_c with H_c = h[:, :, c] (n_joint i,
    n_joint j, nodes, 3 d, 3 e) and A_c the basis values on node c's window (:attr:`NodeBlock.window`),
    K = :meth:`NodeBlock.window_products`: one matrix product per group of nodes with the same window."""
    n_joint, n_nodes = h.shape[0], h.shape[2]
    flat = h.reshape(n_joint * n_joint, n_nodes * N_PARTS * N_PARTS)
    for s in np.unique(starts):
        nodes = np.flatnonzero(starts == s)
        cols = slice(nodes[0] * N_PARTS ** 2, (nodes[-1] + 1) * N_PARTS ** 2)
        if nodes[-1] - nodes[0] + 1 != nodes.size:  # not side by side
            cols = (nodes[:, None] * N_PARTS ** 2 + np.arange(N_PARTS ** 2)).ravel()
        product = flat[:, cols] @ k[nodes].reshape(-1, WINDOW * WINDOW)  # (i·j, w·v)
        out[:, s:s + WINDOW, :, s:s + WINDOW] += product.reshape(n_joint, n_joint, WINDOW, WINDOW).transpose(0, 2, 1, 3)
