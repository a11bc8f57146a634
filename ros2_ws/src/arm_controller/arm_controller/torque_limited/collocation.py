"""Multiple-shooting collocation of a swing-up within the torque bounds, and the resampling
of its knots at the controller's step.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from arm_model import ArmModel
from numpy.typing import NDArray

from .dynamics import Array, rk4, rk4_jacobians


def collocate(model: ArmModel, x_start: Array, x_goal: Array, x_guess: Array, u_guess: Array,
              duration: float, bounds: Array, substeps: int = 4, weight_u: float = 1e-4,
              weight_du: float = 1e-3, weight_v: float = 0.0, max_rate: float = math.inf,
              weight_turn: float = 0.0, iterations: int = 80) -> tuple[Array, Array, float]:
    """Multiple-shooting collocation of a swing-up within |u| <= bounds.

    Unknowns: the knot states X_1..X_{N-1} (X_0 = x_start, X_N = x_goal fixed) and the
    piecewise-constant torques u_k = bounds * tanh(w_k), so the bounds hold by construction.
    Residuals: the defects X_{k+1} - Phi(X_k, u_k) (Phi: ``substeps`` RK4 steps over one
    interval) and small regularizers sqrt(weight_u) u_k / bounds, sqrt(weight_du) (u_{k+1} -
    u_k) / bounds (smooth, modest torques keep room for the tracking feedback); and the
    rotation cost sqrt(weight_turn) (phi_{k+1} - phi_k) on the absolute
    link angles phi = cumsum(q) (its square sums to h int |dphi/dt|^2 dt, which bounds the
    total rotation: (int |dphi/dt| dt)^2 <= T int |dphi/dt|^2 dt). Solved by
    Levenberg-Marquardt with the exact sparse Jacobian (complex step).
    With a finite ``max_rate`` the joint velocities of the free knots are max_rate * tanh(z)
    (the bound |dq_i| <= max_rate holds at every knot by construction, as for the torques).
    Returns the knots (N+1, 6), the torques (N, 2) and the largest defect.
    """
    import scipy.sparse as sp  # planning only: kept off the import path
    from scipy.sparse.linalg import spsolve

    c = model.coefficients
    n_int = u_guess.shape[0]
    h = duration / n_int
    n_free = 6 * (n_int - 1)
    sw, sd, sv = math.sqrt(weight_u), math.sqrt(weight_du), math.sqrt(weight_v)
    st = math.sqrt(weight_turn)
    bounded = math.isfinite(max_rate)
    # Sparsity pattern (fixed): rows of defect k touch X_k, X_{k+1}, w_k.
    k_idx = np.arange(n_int)
    r6 = 6 * k_idx[:, None] + np.arange(6)[None, :]

    def assemble(xf: Array, w: Array, jac: bool) -> tuple[Array, Any]:
        xs = np.vstack([x_start, xf, x_goal])
        th = np.tanh(w)
        u = bounds * th
        if jac:
            nxt, jx, ju = rk4_jacobians(c, xs[:-1], u, h, substeps)
        else:
            nxt, jx, ju = rk4(c, xs[:-1], u, h, substeps), None, None
        phi = np.cumsum(xs[:, :3], axis=1)
        res = np.concatenate([(xs[1:] - nxt).ravel(), sw * th.ravel(),
                              sd * (th[1:] - th[:-1]).ravel(), sv * xf[:, 3:].ravel(),
                              st * (phi[1:] - phi[:-1]).ravel()])
        if not jac or jx is None or ju is None:
            return res, None
        du = bounds * (1.0 - th ** 2)
        rows: list[NDArray[Any]] = []
        cols: list[NDArray[Any]] = []
        vals: list[NDArray[Any]] = []
        # d defect_k / d X_{k+1} = I for k <= N-2
        kk = k_idx[:-1]
        rows.append(r6[kk].ravel())
        cols.append((6 * kk[:, None] + np.arange(6)).ravel())
        vals.append(np.ones(6 * kk.size))
        # d defect_k / d X_k = -Phi_x for k >= 1
        kk = k_idx[1:]
        rows.append(np.repeat(r6[kk], 6, axis=1).ravel())
        cols.append(np.tile(6 * (kk[:, None] - 1) + np.arange(6), (1, 6)).ravel())
        vals.append((-jx[kk]).ravel())
        # d defect_k / d w_k = -Phi_u diag(du_k)
        rows.append(np.repeat(r6, 2, axis=1).ravel())
        cols.append(np.tile(n_free + 2 * k_idx[:, None] + np.arange(2), (1, 6)).ravel())
        vals.append((-ju * du[:, None, :]).ravel())
        # regularizers
        wcol = n_free + 2 * k_idx[:, None] + np.arange(2)
        dth = (1.0 - th ** 2)
        rows.append(6 * n_int + np.arange(2 * n_int))
        cols.append(wcol.ravel())
        vals.append(sw * dth.ravel())
        base = 8 * n_int
        rr = base + np.arange(2 * (n_int - 1))
        rows += [rr, rr]
        cols += [wcol[1:].ravel(), wcol[:-1].ravel()]
        vals += [sd * dth[1:].ravel(), -sd * dth[:-1].ravel()]
        # velocity regularizer on the free knots (prefers slow, trackable swings)
        rows.append(base + 2 * (n_int - 1) + np.arange(3 * (n_int - 1)))
        cols.append((6 * np.arange(n_int - 1)[:, None] + 3 + np.arange(3)).ravel())
        vals.append(np.full(3 * (n_int - 1), sv))
        # rotation: d(phi_{k+1} - phi_k)_j / d q_i = +1 (X_{k+1}) / -1 (X_k) for i <= j
        base_t = base + 2 * (n_int - 1) + 3 * (n_int - 1)
        for j in range(3):
            for i in range(j + 1):
                kk = k_idx[:-1]                      # X_{k+1} free for k <= N-2
                rows.append(base_t + 3 * kk + j)
                cols.append(6 * kk + i)
                vals.append(np.full(kk.size, st))
                kk = k_idx[1:]                       # X_k free for k >= 1
                rows.append(base_t + 3 * kk + j)
                cols.append(6 * (kk - 1) + i)
                vals.append(np.full(kk.size, -st))
        matrix = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                       np.concatenate(cols))),
                               shape=(res.size, n_free + 2 * n_int))
        return res, matrix

    def physical(zf: Array) -> Array:
        """Free knots from the unknowns (velocities max_rate tanh(z) when bounded)."""
        if not bounded:
            return zf
        out = zf.copy()
        out[:, 3:] = max_rate * np.tanh(zf[:, 3:])
        return out

    def evaluate(zf: Array, w: Array, jac: bool) -> tuple[Array, Any]:
        res, matrix = assemble(physical(zf), w, jac)
        if matrix is not None and bounded:
            scale = np.ones(n_free + 2 * n_int)
            scale[:n_free].reshape(n_int - 1, 6)[:, 3:] = max_rate * (
                1.0 - np.tanh(zf[:, 3:]) ** 2)
            matrix = matrix @ sp.diags(scale)
        return res, matrix

    zf = np.array(x_guess[1:n_int], dtype=float)
    if bounded:
        zf[:, 3:] = np.arctanh(np.clip(zf[:, 3:] / max_rate, -0.999, 0.999))
    w = np.arctanh(np.clip(u_guess / bounds, -0.999, 0.999))
    res, jac = evaluate(zf, w, True)
    cost = float(res @ res)
    mu = 1e-2
    eye = sp.identity(n_free + 2 * n_int, format="csc")
    for _ in range(iterations):
        assert jac is not None
        grad = jac.T @ res
        step = -spsolve((jac.T @ jac).tocsc() + mu * eye, grad)
        zn = zf + step[:n_free].reshape(n_int - 1, 6)
        wn = w + step[n_free:].reshape(n_int, 2)
        rn, _ = evaluate(zn, wn, False)
        cn = float(rn @ rn)
        if cn < cost:
            zf, w, cost = zn, wn, cn
            mu = max(mu / 3.0, 1e-10)
            res, jac = evaluate(zf, w, True)
            if np.abs(res[:6 * n_int]).max() < 1e-9:
                break
        else:
            mu *= 5.0
            if mu > 1e8:
                break
    xf = physical(zf)
    knots = np.vstack([x_start, xf, x_goal])
    return knots, bounds * np.tanh(w), float(np.abs(res[:6 * n_int]).max())


def resample(model: ArmModel, knots: Array, u: Array, dt: float, substeps: int) -> Array:
    """The plan at dt: every knot interval integrated from its knot with ``substeps`` RK4
    steps of dt under its torque (the defects are ~0, so the pieces join up); (N substeps, 6)."""
    x = knots[:-1].copy()
    pieces = np.empty((u.shape[0], substeps, 6))
    for j in range(substeps):
        pieces[:, j] = x
        x = rk4(model.coefficients, x, u, dt)
    return pieces.reshape(-1, 6)
