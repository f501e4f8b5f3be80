"""Exact first and second derivatives of the NLP, node by node.

Each node kind's rows g_k and objective residuals r_k (integrand f_k = ‖r_k‖²) are one SX
function of the joint state z_k = (j, j̇, j̈) (3 × 49) at the node, through the stance
root, and of the node's parameters p_k (the load share, the share of the ZMP's margin, a
reference posture). The decision
vector enters linearly: z_k = A_k x (rows of the B-spline basis matrices). So, exactly,

    ∂g_k/∂x = J_k A_k,     ∇²ₓ(σ f + λᵀ g) = Σ_k A_kᵀ H_k A_k,

with J_k = ∂g_k/∂z and H_k = ∇²_z(σ w_k f_k + λ_kᵀ g_k) evaluated node by node. The
objective being a sum of squares, H_k = 2 σ w_k R_kᵀ R_k + ∇²_z(μ_kᵀ r_k + λ_kᵀ g_k) with
R_k = ∂r_k/∂z and μ_k = 2 σ w_k r_k taken as numbers: the curvature of the effort folds
into the same weighted sum of torques as the torque-limit rows' (one SX Hessian of a
linear combination, 2.4× fewer instructions than differentiating ‖r‖² twice), and the
Gauss–Newton part is a sparse product per node. Letting CasADi differentiate the whole
NLP graph instead costs a sweep through every node per colour of the Jacobian or
Hessian (``benchmarks/bench_derivatives.py`` measures both).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

N_PARTS = 3  # j, j̇, j̈


class NodeKindDerivatives:
    """SX functions of one node kind, of (z (3·n_joint,), p = [share; margin_share; q_ref (n_dof,)]):
    a node function of (q, q̇, q̈, share, margin_share, q_ref) → (rows g, residuals r) composed with the
    stance root, and its derivatives (built on first use)."""

    def __init__(self, name: str, node: ca.Function, root: ca.Function, n_joint: int) -> None:
        self.name = name
        self.z = ca.SX.sym("z", N_PARTS * n_joint)
        self.p = ca.SX.sym("p", node.size1_in(5) + 2)
        q, qd, qdd = root(self.z[:n_joint], self.z[n_joint:2 * n_joint], self.z[2 * n_joint:])
        # the stance root and the node share subexpressions once composed: merge them
        self.g, self.r = ca.cse(node(q, qd, qdd, self.p[0], self.p[1], self.p[2:]))
        self.f = ca.sumsqr(self.r)
        self.value = ca.Function(f"{name}_z", [self.z, self.p], [self.g, self.f])  # → (g (rows,), f)

    @cached_property
    def _stacked_jacobian(self) -> ca.SX:
        """∂[g; r]/∂z, differentiated once (the torque rows and the effort residuals share it)."""
        return ca.jacobian(ca.vertcat(self.g, self.r), self.z)

    @cached_property
    def jacobian(self) -> ca.Function:
        """→ ∂g/∂z (rows × 3·n_joint)."""
        return ca.Function(f"{self.name}_jac", [self.z, self.p], [self._stacked_jacobian[:self.g.numel(), :]])

    @cached_property
    def gradient(self) -> ca.Function:
        """→ ∂f/∂z (1 × 3·n_joint), by reverse mode."""
        return ca.Function(f"{self.name}_grad", [self.z, self.p], [ca.gradient(self.f, self.z).T])

    @cached_property
    def residual_jacobian(self) -> ca.Function:
        """→ (r (residuals,), ∂r/∂z (residuals × 3·n_joint))."""
        return ca.Function(f"{self.name}_rjac", [self.z, self.p], [self.r, self._stacked_jacobian[self.g.numel():, :]])

    @cached_property
    def hessian(self) -> ca.Function:
        """(z, p, λ (rows,), μ (residuals,)) → ∇²_z (μᵀ r + λᵀ g) (3·n_joint square)."""
        lam = ca.SX.sym("lam", self.g.numel())
        mu = ca.SX.sym("mu", self.r.numel())
        hess = ca.hessian(ca.dot(mu, self.r) + ca.dot(lam, self.g), self.z)[0]
        return ca.Function(f"{self.name}_hess", [self.z, self.p, lam, mu], [hess])

    @cached_property
    def gauss_newton(self) -> ca.Function:
        """(R (residuals × 3·n_joint), s) → 2 s RᵀR, a sparse product (MX, not expanded)."""
        jac = ca.MX.sym("R", self.residual_jacobian.sparsity_out(1))
        s = ca.MX.sym("s")
        return ca.Function(f"{self.name}_gn", [jac, s], [2 * s * ca.mtimes(jac.T, jac)])


@dataclass
class NodeBlock:
    """The nodes of one kind inside the NLP: which rows of theirs enter g, and how z depends on x.

    ``picks`` index vec(G) of the (rows × nodes) output, column by column; ``weights`` are
    the quadrature weights of the objective integrand; ``basis`` the (3, nodes, n_ctrl) rows
    of the B-spline basis and its derivatives at these nodes; ``params`` (2 + n_dof, nodes)
    each node's p.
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

    def _map(self, fn: ca.Function) -> ca.Function:
        return fn.map(self.n_nodes, "thread", self.threads) if self.n_nodes > 1 else fn

    @cached_property
    def selector(self) -> ca.DM:
        """A (3·n_joint·nodes × n_joint·n_ctrl): z of node c, part d, DOF i is row c·3·n_joint + d·n_joint + i;
        x is vec(P), P (n_ctrl, n_joint)."""
        parts, nodes, n_ctrl = self.basis.shape
        n_joint = self.derivatives.value.size1_in(0) // parts
        rows, cols, vals = [], [], []
        for c in range(nodes):
            for d in range(parts):
                nz = np.flatnonzero(self.basis[d, c])
                for i in range(n_joint):
                    rows += [c * parts * n_joint + d * n_joint + i] * len(nz)
                    cols += [i * n_ctrl + m for m in nz]
                    vals += [self.basis[d, c, m] for m in nz]
        return ca.DM.triplet(rows, cols, ca.DM(vals), parts * n_joint * nodes, n_joint * n_ctrl)

    def states(self, x: ca.MX) -> ca.MX:
        """Z (3·n_joint × nodes)."""
        return ca.reshape(ca.mtimes(self.selector, x), -1, self.n_nodes)

    def values(self, x: ca.MX) -> tuple[ca.MX, ca.MX]:
        """(picked rows, Σ weights · f) of these nodes."""
        g, f = self._map(self.derivatives.value)(self.states(x), ca.DM(self.params))
        return ca.vec(g)[self.picks], ca.mtimes(f, ca.DM(self.weights))

    def jacobian(self, x: ca.MX) -> ca.MX:
        """∂(picked rows)/∂x."""
        jg = self._map(self.derivatives.jacobian)(self.states(x), ca.DM(self.params))
        width = jg.shape[1] // self.n_nodes
        blocks = ca.diagcat(*ca.horzsplit(jg, width)) if self.n_nodes > 1 else jg
        return ca.mtimes(blocks[self.picks, :], self.selector)

    def gradient(self, x: ca.MX) -> ca.MX:
        """∂(Σ weights · f)/∂x as a row."""
        jf = self._map(self.derivatives.gradient)(self.states(x), ca.DM(self.params))
        weighted = jf * ca.DM(np.repeat(self.weights, jf.shape[1] // self.n_nodes)).T
        return ca.mtimes(weighted, self.selector)

    def hessian(self, x: ca.MX, lam: ca.MX, lam_f: ca.MX) -> ca.MX:
        """Σ_k A_kᵀ ∇²_z(σ w_k f_k + λ_kᵀ g_k) A_k for multipliers ``lam`` of the picked rows
        and objective factor ``lam_f`` (σ)."""
        scatter = ca.DM.triplet(self.picks, list(range(len(self.picks))), ca.DM.ones(len(self.picks)),
                                self.n_rows * self.n_nodes, len(self.picks))
        lam_nodes = ca.reshape(ca.mtimes(scatter, lam), self.n_rows, self.n_nodes)
        kind = self.derivatives
        states, params = self.states(x), ca.DM(self.params)
        sigma = lam_f * ca.DM(self.weights).T  # (1, nodes)
        r, jac_r = self._map(kind.residual_jacobian)(states, params)
        mu = 2 * r * ca.repmat(sigma, r.shape[0], 1)
        h = self._map(kind.hessian)(states, params, lam_nodes, mu) + self._map(kind.gauss_newton)(jac_r, sigma)
        width = h.shape[0]
        blocks = ca.diagcat(*ca.horzsplit(h, width)) if self.n_nodes > 1 else h
        return ca.mtimes([self.selector.T, blocks, self.selector])


def derivative_functions(x: ca.MX, blocks: list[NodeBlock], f_rest: ca.MX, g_rest: ca.MX) -> dict[str, ca.Function]:
    """nlpsol's ``grad_f``, ``jac_g`` and ``hess_lag`` for g = [node rows of each block; g_rest],
    f = Σ block efforts + f_rest; ``f_rest`` and ``g_rest`` (small graphs in x: end states,
    control points) are differentiated by CasADi."""
    p = ca.MX.sym("p", 0)
    values = [b.values(x) for b in blocks]
    f = sum((v[1] for v in values), f_rest)
    g = ca.vertcat(*[v[0] for v in values], g_rest)
    grad = sum((b.gradient(x) for b in blocks), ca.jacobian(f_rest, x)).T
    jac = ca.vertcat(*[b.jacobian(x) for b in blocks], ca.jacobian(g_rest, x))
    lam_f = ca.MX.sym("lam_f")
    lam_g = ca.MX.sym("lam_g", g.numel())
    sizes = np.cumsum([0] + [v[0].numel() for v in values])
    hess = ca.hessian(lam_f * f_rest + ca.dot(lam_g[int(sizes[-1]):], g_rest), x)[0]
    for b, lo, hi in zip(blocks, sizes[:-1], sizes[1:]):
        hess = hess + b.hessian(x, lam_g[int(lo):int(hi)], lam_f)
    return {
        "grad_f": ca.Function("grad_f", [x, p], [f, grad], ["x", "p"], ["f", "grad_f_x"]),
        "jac_g": ca.Function("jac_g", [x, p], [g, jac], ["x", "p"], ["g", "jac_g_x"]),
        "hess_lag": ca.Function("hess_lag", [x, p, lam_f, lam_g], [ca.triu(hess)],
                                ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]),
    }
