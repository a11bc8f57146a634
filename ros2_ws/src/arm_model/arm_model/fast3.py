"""Fast path for three-link chains: the dynamics written out entry by entry.

A numpy call costs microseconds of overhead regardless of size, so the general ``rigid``
module spends most of a single-state step in dispatch, and on a batch it builds (B, 3, 3)
arrays. This module evaluates the same dynamics (``rigid``'s absolute-angle formulation, same
coefficients ``model.coefficients``) without building matrices:

    H(phi) ddphi + c(phi, dphi) + dP/dphi = S^-T tau,   ddq = S^-1 ddphi,

with phi = S q the absolute link angles, H_jk = a_jk cos(phi_j - phi_k),
c_j = sum_k a_jk sin(phi_j - phi_k) dphi_k^2, P = sum_j beta_j cos phi_j (Lai 2011 eq. (3)),
and (S^-T tau)_j = tau_j - tau_{j+1}. H is inverted by cofactors (it is SPD).

One source of truth, three bindings. The formulas are written once, below, as module-level
functions of the coefficient tuple ``c`` and scalar arguments, calling ``cos`` / ``sin``:

* compiled: with numba installed they are ``numba.njit`` functions (cached on disk), called
  on Python floats (simulator node, headless episodes, controllers) at a fraction of a
  microsecond, and used by the ``prange`` batch kernel :func:`rollout` (all cores);
* Python floats: the same source with ``math.cos`` / ``math.sin`` (the fallback without
  numba, and ``python_rk4`` for comparisons);
* numpy arrays: the same source re-bound to ``np.cos`` / ``np.sin`` (batches without numba,
  complex-step derivatives).

Results of the three agree with ``rigid`` to rounding (tested), not bit for bit.
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Callable, Sequence
from typing import Any, NamedTuple, Protocol

import numpy as np

from . import _jit
from ._jit import kernel, parallel_kernel, prange
from ._typing import Array
from .errors import ParameterError
from .rigid import ChainCoefficients


class ChainModel(Protocol):
    """What the kernels need of a model (``ArmModel``, which uses this module for its 3-link
    fast path): the joint count and the chain coefficients."""

    n: int
    coefficients: ChainCoefficients

# Scalars or numpy arrays: the formulas below are written once for both.
Num = Any
# The trigonometric functions of the formulas (re-bound for numpy arrays, see _bind).
cos = math.cos
sin = math.sin


class Coefficients3(NamedTuple):
    a11: float
    a22: float
    a33: float
    a12: float
    a13: float
    a23: float
    b1: float
    b2: float
    b3: float
    f1: float
    f2: float
    f3: float

    @classmethod
    def from_model(cls, model: ChainModel) -> Coefficients3:
        if model.n != 3:
            raise ParameterError(f"model.n must be 3 for the closed-form chain (got {model.n})")
        c = model.coefficients
        a, b, f = c.a, c.beta, c.friction
        return cls(float(a[0, 0]), float(a[1, 1]), float(a[2, 2]), float(a[0, 1]),
                   float(a[0, 2]), float(a[1, 2]), float(b[0]), float(b[1]), float(b[2]),
                   float(f[0]), float(f[1]), float(f[2]))


Trig = Callable[[Num], Num]
Coeffs = tuple[float, ...]


# -- the equations (the only copy) -------------------------------------------------------
@kernel
def accelerations(c: Coeffs, q1: Num, q2: Num, q3: Num, v1: Num, v2: Num, v3: Num, t1: Num,
                  t2: Num, t3: Num) -> tuple[Num, Num, Num]:
    """ddq = M^-1 (tau - C dq - G - F dq) for full joint torques: Lai 2011 eq. (1) solved
    for ddq, in the absolute-angle form of the module docstring (Lai 2011 eq. (3))."""
    a11, a22, a33, a12, a13, a23, b1, b2, b3, f1, f2, f3 = c
    q23 = q2 + q3
    h12 = a12 * cos(q2)
    h13 = a13 * cos(q23)
    h23 = a23 * cos(q3)
    s12 = a12 * sin(q2)      # a12 sin(phi2 - phi1)
    s13 = a13 * sin(q23)     # a13 sin(phi3 - phi1)
    s23 = a23 * sin(q3)      # a23 sin(phi3 - phi2)
    w2 = v1 + v2
    w3 = w2 + v3
    u2 = t2 - f2 * v2
    u3 = t3 - f3 * v3
    w1s = v1 * v1
    w2s = w2 * w2
    w3s = w3 * w3
    p2 = q1 + q2
    # r = S^-T (tau - friction dq) - c - dP/dphi
    r1 = t1 - f1 * v1 - u2 + s12 * w2s + s13 * w3s + b1 * sin(q1)
    r2 = u2 - u3 - s12 * w1s + s23 * w3s + b2 * sin(p2)
    r3 = u3 - s13 * w1s - s23 * w2s + b3 * sin(p2 + q3)
    # Cofactors of the symmetric H = [[a11 h12 h13] [h12 a22 h23] [h13 h23 a33]].
    c11 = a22 * a33 - h23 * h23
    c12 = h13 * h23 - h12 * a33
    c13 = h12 * h23 - h13 * a22
    c22 = a11 * a33 - h13 * h13
    c23 = h12 * h13 - a11 * h23
    c33 = a11 * a22 - h12 * h12
    inv = 1.0 / (a11 * c11 + h12 * c12 + h13 * c13)
    y1 = (c11 * r1 + c12 * r2 + c13 * r3) * inv
    y2 = (c12 * r1 + c22 * r2 + c23 * r3) * inv
    y3 = (c13 * r1 + c23 * r2 + c33 * r3) * inv
    return y1, y2 - y1, y3 - y2


@kernel
def lai_terms(c: Coeffs, q1: Num, q2: Num, q3: Num, v1: Num, v2: Num,
              v3: Num) -> tuple[Num, Num, Num, Num]:
    """(F3, A3, B3, E) for joint 2 passive: F3(x), A3(x), B3(x) of Lai 2011 eq. (6) (third
    rows of M^-1(-C-G) and of M^-1[:, (1, 3)]) and E of Lai 2011 eq. (2).

    Row 3 of M^-1 = S^-1 H^-1 S^-T is (row 3 - row 2 of H^-1) S^-T, so with the cofactors
    c_jk of H: A3 = (c13 - c12) / det and B3 = (c33 - 2 c23 + c22) / det, which is
    v^T H^-1 v > 0 for v = (0, -1, 1) (the paper's B3 > 0 argument below eq. (12)).
    """
    a11, a22, a33, a12, a13, a23, b1, b2, b3, f1, f2, f3 = c
    q23 = q2 + q3
    p2 = q1 + q2
    p3 = p2 + q3
    h12 = a12 * cos(q2)
    h13 = a13 * cos(q23)
    h23 = a23 * cos(q3)
    s12 = a12 * sin(q2)
    s13 = a13 * sin(q23)
    s23 = a23 * sin(q3)
    w2 = v1 + v2
    w3 = w2 + v3
    w1s = v1 * v1
    w2s = w2 * w2
    w3s = w3 * w3
    u2 = -f2 * v2
    u3 = -f3 * v3
    r1 = -f1 * v1 - u2 + s12 * w2s + s13 * w3s + b1 * sin(q1)
    r2 = u2 - u3 - s12 * w1s + s23 * w3s + b2 * sin(p2)
    r3 = u3 - s13 * w1s - s23 * w2s + b3 * sin(p3)
    c11 = a22 * a33 - h23 * h23
    c12 = h13 * h23 - h12 * a33
    c13 = h12 * h23 - h13 * a22
    c22 = a11 * a33 - h13 * h13
    c23 = h12 * h13 - a11 * h23
    c33 = a11 * a22 - h12 * h12
    inv = 1.0 / (a11 * c11 + h12 * c12 + h13 * c13)
    f3_ = ((c13 - c12) * r1 + (c23 - c22) * r2 + (c33 - c23) * r3) * inv
    a3_ = (c13 - c12) * inv
    b3_ = (c33 - 2.0 * c23 + c22) * inv
    energy = (0.5 * (a11 * w1s + a22 * w2s + a33 * w3s)
              + (h12 * w2 + h13 * w3) * v1 + h23 * w2 * w3
              + b1 * cos(q1) + b2 * cos(p2) + b3 * cos(p3))
    return f3_, a3_, b3_, energy


@kernel
def rk4(c: Coeffs, q1: Num, q2: Num, q3: Num, v1: Num, v2: Num, v3: Num, t1: Num, t2: Num,
        t3: Num, dt: float) -> tuple[Num, Num, Num, Num, Num, Num]:
    """One classical RK4 step of :func:`accelerations` (Lai 2011 eq. (1)) with the torque
    held over the step (ZOH), as ``arm_model.rk4_step``."""
    h = 0.5 * dt
    k1a, k1b, k1c = accelerations(c, q1, q2, q3, v1, v2, v3, t1, t2, t3)
    m1 = v1 + h * k1a
    m2 = v2 + h * k1b
    m3 = v3 + h * k1c
    k2a, k2b, k2c = accelerations(c, q1 + h * v1, q2 + h * v2, q3 + h * v3, m1, m2, m3,
                                  t1, t2, t3)
    n1 = v1 + h * k2a
    n2 = v2 + h * k2b
    n3 = v3 + h * k2c
    k3a, k3b, k3c = accelerations(c, q1 + h * m1, q2 + h * m2, q3 + h * m3, n1, n2, n3,
                                  t1, t2, t3)
    o1 = v1 + dt * k3a
    o2 = v2 + dt * k3b
    o3 = v3 + dt * k3c
    k4a, k4b, k4c = accelerations(c, q1 + dt * n1, q2 + dt * n2, q3 + dt * n3, o1, o2, o3,
                                  t1, t2, t3)
    s = dt / 6.0
    return (q1 + s * (v1 + 2.0 * (m1 + n1) + o1), q2 + s * (v2 + 2.0 * (m2 + n2) + o2),
            q3 + s * (v3 + 2.0 * (m3 + n3) + o3), v1 + s * (k1a + 2.0 * (k2a + k3a) + k4a),
            v2 + s * (k1b + 2.0 * (k2b + k3b) + k4b), v3 + s * (k1c + 2.0 * (k2c + k3c) + k4c))


def _rollout(c: Coeffs, x: Array, tau: Array, dt: float, steps: int, out: Array,
             trajectory: Array) -> None:
    """``steps`` RK4 steps of every row of x (B, 6) with its torque tau (B, 3) held; final
    states into out (B, 6) and, if trajectory has shape (B, steps, 6), every state after
    each step. The batch loop is a ``prange`` (spread over the cores when compiled with
    ``parallel=True``)."""
    record = trajectory.shape[1] == steps
    for b in prange(x.shape[0]):
        q1, q2, q3, v1, v2, v3 = x[b, 0], x[b, 1], x[b, 2], x[b, 3], x[b, 4], x[b, 5]
        t1, t2, t3 = tau[b, 0], tau[b, 1], tau[b, 2]
        for k in range(steps):
            q1, q2, q3, v1, v2, v3 = rk4(c, q1, q2, q3, v1, v2, v3, t1, t2, t3, dt)
            if record:
                trajectory[b, k, 0] = q1
                trajectory[b, k, 1] = q2
                trajectory[b, k, 2] = q3
                trajectory[b, k, 3] = v1
                trajectory[b, k, 4] = v2
                trajectory[b, k, 5] = v3
        out[b, 0] = q1
        out[b, 1] = q2
        out[b, 2] = q3
        out[b, 3] = v1
        out[b, 4] = v2
        out[b, 5] = v3


_rollout_serial = kernel(_rollout)
_rollout_parallel = parallel_kernel(_rollout)
#: below this batch size the serial compiled kernel beats starting the thread pool
PARALLEL_MIN_BATCH = 64


# -- Coulomb friction (a plant option: the controllers' models have none) ------------------
# Generalized friction torque tau_f,j = -f_cj tanh(dq_j / eps) per joint (relative joint
# rates, as the viscous term f_j dq_j): sign(dq) regularized so that RK4 sees a smooth right-
# hand side. The slope f_c / eps at dq = 0 is a stiffness: callers keep dt * f_c / eps *
# lambda_max(M^-1) inside RK4's stability interval (the plant checks it: ArmModel.stable_step).
tanh = math.tanh


@kernel
def coulomb_accelerations(c: Coeffs, cc: Coeffs, q1: Num, q2: Num, q3: Num, v1: Num, v2: Num,
                          v3: Num, t1: Num, t2: Num, t3: Num) -> tuple[Num, Num, Num]:
    """:func:`accelerations` with the regularized Coulomb torques added to the joint torques;
    ``cc = (f_c1, f_c2, f_c3, 1 / eps)``."""
    k1, k2, k3, inv_eps = cc
    return accelerations(c, q1, q2, q3, v1, v2, v3, t1 - k1 * tanh(v1 * inv_eps),
                         t2 - k2 * tanh(v2 * inv_eps), t3 - k3 * tanh(v3 * inv_eps))


@kernel
def rk4_coulomb(c: Coeffs, cc: Coeffs, q1: Num, q2: Num, q3: Num, v1: Num, v2: Num, v3: Num,
                t1: Num, t2: Num, t3: Num, dt: float) -> tuple[Num, Num, Num, Num, Num, Num]:
    """:func:`rk4` of :func:`coulomb_accelerations` (friction re-evaluated at every stage)."""
    h = 0.5 * dt
    k1a, k1b, k1c = coulomb_accelerations(c, cc, q1, q2, q3, v1, v2, v3, t1, t2, t3)
    m1 = v1 + h * k1a
    m2 = v2 + h * k1b
    m3 = v3 + h * k1c
    k2a, k2b, k2c = coulomb_accelerations(c, cc, q1 + h * v1, q2 + h * v2, q3 + h * v3, m1,
                                          m2, m3, t1, t2, t3)
    n1 = v1 + h * k2a
    n2 = v2 + h * k2b
    n3 = v3 + h * k2c
    k3a, k3b, k3c = coulomb_accelerations(c, cc, q1 + h * m1, q2 + h * m2, q3 + h * m3, n1,
                                          n2, n3, t1, t2, t3)
    o1 = v1 + dt * k3a
    o2 = v2 + dt * k3b
    o3 = v3 + dt * k3c
    k4a, k4b, k4c = coulomb_accelerations(c, cc, q1 + dt * n1, q2 + dt * n2, q3 + dt * n3, o1,
                                          o2, o3, t1, t2, t3)
    s = dt / 6.0
    return (q1 + s * (v1 + 2.0 * (m1 + n1) + o1), q2 + s * (v2 + 2.0 * (m2 + n2) + o2),
            q3 + s * (v3 + 2.0 * (m3 + n3) + o3), v1 + s * (k1a + 2.0 * (k2a + k3a) + k4a),
            v2 + s * (k1b + 2.0 * (k2b + k3b) + k4b), v3 + s * (k1c + 2.0 * (k2c + k3c) + k4c))


# -- one control period of the plant (arm_model.plant) --------------------------------------
@kernel
def rk4_period(c: Coeffs, q1: float, q2: float, q3: float, v1: float, v2: float, v3: float,
               t1: float, t2: float, t3: float, dt: float, steps: int, bound: float
               ) -> tuple[float, float, float, float, float, float]:
    """``steps`` :func:`rk4` steps of dt with the torque held (ZOH): one control period. All
    six values are NaN when the result is not finite or a coordinate reaches ``bound`` (the
    plant's divergence test, here on floats at no cost; NaN compares false)."""
    for _ in range(steps):
        q1, q2, q3, v1, v2, v3 = rk4(c, q1, q2, q3, v1, v2, v3, t1, t2, t3, dt)
    if (abs(q1) < bound and abs(q2) < bound and abs(q3) < bound and abs(v1) < bound
            and abs(v2) < bound and abs(v3) < bound):
        return q1, q2, q3, v1, v2, v3
    nan = math.nan
    return nan, nan, nan, nan, nan, nan


@kernel
def rk4_coulomb_period(c: Coeffs, cc: Coeffs, q1: float, q2: float, q3: float, v1: float,
                       v2: float, v3: float, t1: float, t2: float, t3: float, dt: float,
                       steps: int, bound: float
                       ) -> tuple[float, float, float, float, float, float]:
    """:func:`rk4_period` of :func:`rk4_coulomb`."""
    for _ in range(steps):
        q1, q2, q3, v1, v2, v3 = rk4_coulomb(c, cc, q1, q2, q3, v1, v2, v3, t1, t2, t3, dt)
    if (abs(q1) < bound and abs(q2) < bound and abs(q3) < bound and abs(v1) < bound
            and abs(v2) < bound and abs(v3) < bound):
        return q1, q2, q3, v1, v2, v3
    nan = math.nan
    return nan, nan, nan, nan, nan, nan


def _rollout_rows(cs: Array, ccs: Array, x: Array, tau: Array, dt: float, steps: int,
                  out: Array) -> None:
    """:func:`_rollout` with one coefficient row per trajectory: cs (B, 12) (the fields of
    :class:`Coefficients3`), ccs (B, 4) Coulomb rows (f_c1, f_c2, f_c3, 1 / eps); rows without
    Coulomb friction take the plain :func:`rk4` (the same arithmetic as :func:`rollout`)."""
    for b in prange(x.shape[0]):
        c = (cs[b, 0], cs[b, 1], cs[b, 2], cs[b, 3], cs[b, 4], cs[b, 5], cs[b, 6], cs[b, 7],
             cs[b, 8], cs[b, 9], cs[b, 10], cs[b, 11])
        cc = (ccs[b, 0], ccs[b, 1], ccs[b, 2], ccs[b, 3])
        coulomb = cc[0] != 0.0 or cc[1] != 0.0 or cc[2] != 0.0
        q1, q2, q3, v1, v2, v3 = x[b, 0], x[b, 1], x[b, 2], x[b, 3], x[b, 4], x[b, 5]
        t1, t2, t3 = tau[b, 0], tau[b, 1], tau[b, 2]
        for _ in range(steps):
            if coulomb:
                q1, q2, q3, v1, v2, v3 = rk4_coulomb(c, cc, q1, q2, q3, v1, v2, v3, t1, t2, t3,
                                                     dt)
            else:
                q1, q2, q3, v1, v2, v3 = rk4(c, q1, q2, q3, v1, v2, v3, t1, t2, t3, dt)
        out[b, 0] = q1
        out[b, 1] = q2
        out[b, 2] = q3
        out[b, 3] = v1
        out[b, 4] = v2
        out[b, 5] = v3


_rollout_rows_serial = kernel(_rollout_rows)
_rollout_rows_parallel = parallel_kernel(_rollout_rows)


# -- bindings ------------------------------------------------------------------------------
def _bind(fn: Callable[..., Any], cos: Trig, sin: Trig, **calls: Callable[..., Any]
          ) -> Callable[..., Any]:
    """The Python source of ``fn`` with ``cos``, ``sin`` (and the kernels it calls) bound to
    other functions: the same equations on another arithmetic (numpy arrays)."""
    src = _jit.python_function(fn)
    names = dict(src.__globals__)
    names.update(cos=cos, sin=sin, **calls)
    bound: Callable[..., Any] = types.FunctionType(src.__code__, names, src.__name__,
                                                   src.__defaults__, src.__closure__)
    return bound


_NUMPY = {"accelerations": _bind(accelerations, np.cos, np.sin),
          "lai_terms": _bind(lai_terms, np.cos, np.sin)}
_NUMPY["rk4"] = _bind(rk4, np.cos, np.sin, accelerations=_NUMPY["accelerations"])
_NUMPY["coulomb_accelerations"] = _bind(coulomb_accelerations, np.cos, np.sin, tanh=np.tanh,
                                        accelerations=_NUMPY["accelerations"])
_NUMPY["rk4_coulomb"] = _bind(rk4_coulomb, np.cos, np.sin, tanh=np.tanh,
                              coulomb_accelerations=_NUMPY["coulomb_accelerations"])
_PYTHON = {"accelerations": _bind(accelerations, math.cos, math.sin),
           "lai_terms": _bind(lai_terms, math.cos, math.sin)}
_PYTHON["rk4"] = _bind(rk4, math.cos, math.sin, accelerations=_PYTHON["accelerations"])
_PYTHON["coulomb_accelerations"] = _bind(coulomb_accelerations, math.cos, math.sin,
                                         accelerations=_PYTHON["accelerations"])
_PYTHON["rk4_coulomb"] = _bind(rk4_coulomb, math.cos, math.sin,
                               coulomb_accelerations=_PYTHON["coulomb_accelerations"])
_COMPILED: dict[str, Callable[..., Any]] = {
    "accelerations": accelerations, "lai_terms": lai_terms, "rk4": rk4,
    "coulomb_accelerations": coulomb_accelerations, "rk4_coulomb": rk4_coulomb,
    "rk4_period": rk4_period, "rk4_coulomb_period": rk4_coulomb_period}
#: True when the float kernels and :func:`rollout` run compiled (numba)
COMPILED = _jit.ENABLED


def _kernel_for(name: str, cos: Trig, sin: Trig) -> Callable[..., Any]:
    if cos is math.cos and sin is math.sin:
        return _COMPILED[name]
    if cos is np.cos and sin is np.sin:
        return _NUMPY[name]
    table: dict[str, Callable[..., Any]] = {}
    table["accelerations"] = _bind(accelerations, cos, sin)
    table["lai_terms"] = _bind(lai_terms, cos, sin)
    table["rk4"] = _bind(rk4, cos, sin, accelerations=table["accelerations"])
    return table[name]


def make_accelerations(co: Coefficients3, cos: Trig = math.cos,
                       sin: Trig = math.sin) -> Callable[..., tuple[Num, Num, Num]]:
    """``acc(q1, q2, q3, v1, v2, v3, t1, t2, t3) -> ddq`` (:func:`accelerations`, Lai 2011
    eq. (1)) bound to ``co``: compiled on floats by default; pass ``np.cos, np.sin`` for
    arrays."""
    return functools.partial(_kernel_for("accelerations", cos, sin), tuple(co))


def make_lai_terms(co: Coefficients3, cos: Trig = math.cos,
                   sin: Trig = math.sin) -> Callable[..., tuple[Num, Num, Num, Num]]:
    """``terms(q1, q2, q3, v1, v2, v3) -> (F3, A3, B3, E)`` (:func:`lai_terms`, Lai 2011
    eqs. (2), (6)) bound to ``co``; pass ``np.cos, np.sin`` for arrays."""
    return functools.partial(_kernel_for("lai_terms", cos, sin), tuple(co))


def make_rk4(co: Coefficients3, cos: Trig = math.cos,
             sin: Trig = math.sin) -> Callable[..., tuple[Num, Num, Num, Num, Num, Num]]:
    """``step(q1, q2, q3, v1, v2, v3, t1, t2, t3, dt) -> x_next``: one RK4 step with ZOH
    (:func:`rk4`) bound to ``co``. Floats by default (compiled when numba is there); pass
    ``np.cos, np.sin`` for (B,) arrays (identical arithmetic, so all agree to rounding)."""
    return functools.partial(_kernel_for("rk4", cos, sin), tuple(co))


def make_period_step(co: Coefficients3, coulomb: Sequence[float] | None = None,
                     epsilon: float = 0.05
                     ) -> Callable[..., tuple[float, float, float, float, float, float]]:
    """``period(q1, q2, q3, v1, v2, v3, t1, t2, t3, dt, steps, bound) -> x_next``: a control
    period of RK4 steps with the torque held, NaN beyond ``bound`` (:func:`rk4_period`), with
    the regularized Coulomb friction -f_cj tanh(dq_j / epsilon) when ``coulomb`` is given
    (:func:`rk4_coulomb_period`); on floats, compiled when numba is there."""
    if coulomb is None:
        return functools.partial(_COMPILED["rk4_period"], tuple(co))
    cc = (float(coulomb[0]), float(coulomb[1]), float(coulomb[2]), 1.0 / float(epsilon))
    return functools.partial(_COMPILED["rk4_coulomb_period"], tuple(co), cc)


def rollout_rows(coefficients: Array, coulomb: Array, x: Array, tau: Array, dt: float,
                 steps: int = 1) -> Array:
    """``steps`` RK4 steps (ZOH) of a batch whose rows have their own plant: coefficients
    (B, 12) (rows of :class:`Coefficients3`), coulomb (B, 4) rows (f_c1, f_c2, f_c3, 1 / eps),
    x (B, 6), tau (B, 3). Final states (B, 6). Compiled (``prange``) with numba, else the
    numpy binding of the same equations on coefficient columns."""
    xs = np.ascontiguousarray(x, dtype=np.float64)
    ts = np.ascontiguousarray(tau, dtype=np.float64)
    cs = np.ascontiguousarray(coefficients, dtype=np.float64)
    ccs = np.ascontiguousarray(coulomb, dtype=np.float64)
    compiled = (_rollout_rows_parallel if xs.shape[0] >= PARALLEL_MIN_BATCH
                else _rollout_rows_serial)
    if COMPILED and compiled is not None:
        out = np.empty_like(xs)
        compiled(cs, ccs, xs, ts, dt, steps, out)
        return out
    step = _NUMPY["rk4_coulomb"]    # with f_c = 0 the friction terms are exact zeros
    c, cc = tuple(cs.T), tuple(ccs.T)
    state = tuple(xs.T)
    for _ in range(steps):
        state = step(c, cc, *state, *ts.T, dt)
    return np.stack(state, axis=-1)


def python_lai_terms(co: Coefficients3) -> Callable[..., tuple[float, ...]]:
    """:func:`make_lai_terms` on floats in plain Python (never compiled): for callers that
    evaluate it rarely and should not pay numba's start-up (a controller's status)."""
    return functools.partial(_PYTHON["lai_terms"], tuple(co))


def python_rk4(co: Coefficients3) -> Callable[..., tuple[float, ...]]:
    """:func:`make_rk4` on floats in plain Python (never compiled): the fallback path."""
    return functools.partial(_PYTHON["rk4"], tuple(co))


def rollout(co: Coefficients3, x: Array, tau: Array, dt: float, steps: int = 1,
            trajectory: bool = False) -> Array:
    """``steps`` RK4 steps (ZOH) of a batch: x (B, 6), tau (B, 3) full torques held.

    Returns the final states (B, 6), or with ``trajectory`` every state after each step
    (B, steps, 6). Compiled and spread over the cores (``prange``) when numba is there,
    the numpy binding of the same equations otherwise. Inputs are not validated here (the
    callers do: ``arm_model.rk4_step``, the sweep)."""
    xs = np.ascontiguousarray(x, dtype=np.float64)
    ts = np.ascontiguousarray(tau, dtype=np.float64)
    out = np.empty_like(xs)
    traj = np.empty((xs.shape[0], steps if trajectory else 0, 6))
    compiled = _rollout_parallel if xs.shape[0] >= PARALLEL_MIN_BATCH else _rollout_serial
    if COMPILED and compiled is not None:
        compiled(tuple(co), xs, ts, dt, steps, out, traj)
    else:
        step = _NUMPY["rk4"]
        state = tuple(xs.T)
        for k in range(steps):
            state = step(tuple(co), *state, *ts.T, dt)
            if trajectory:
                traj[:, k] = np.stack(state, axis=-1)
        out = np.stack(state, axis=-1)
    return traj if trajectory else out


State = tuple[float, float, float, float, float, float]


class Chain3:
    """Forward dynamics and RK4 of one 3-link model, on floats and on arrays."""

    def __init__(self, model: ChainModel) -> None:
        self.coefficients = Coefficients3.from_model(model)
        self._acc = make_accelerations(self.coefficients)
        self._acc_array = make_accelerations(self.coefficients, np.cos, np.sin)
        self._step = make_rk4(self.coefficients)

    def accelerations(self, q1: float, q2: float, q3: float, d1: float, d2: float, d3: float,
                      t1: float, t2: float, t3: float) -> tuple[float, float, float]:
        """ddq = M^-1 (tau - C - G - friction dq) (Lai 2011 eq. (1)) on floats."""
        result: tuple[float, float, float] = self._acc(q1, q2, q3, d1, d2, d3, t1, t2, t3)
        return result

    def accelerations_array(self, q: Array, dq: Array, tau: Array) -> Array:
        """The same on arrays of shape (..., 3) (batched; complex input works too)."""
        return np.stack(self._acc_array(q[..., 0], q[..., 1], q[..., 2], dq[..., 0],
                                        dq[..., 1], dq[..., 2], tau[..., 0], tau[..., 1],
                                        tau[..., 2]), axis=-1)

    def rk4_step(self, x: State, tau: tuple[float, float, float], dt: float) -> State:
        """One RK4 step with tau held over the step (ZOH); x = (q1, q2, q3, dq1, dq2, dq3)."""
        result: State = self._step(*x, *tau, dt)
        return result
