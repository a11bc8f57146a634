"""Simulation step of the flexible arm: a compiled RK4 kernel and the substep rule.

Call forms::

    stepper = FlexibleStepper(model)          # model: FlexibleArmModel; compiled with numba
    x1 = stepper.step(x, tau, dt, substeps)   # x = [q_r, q_f, dq_r, dq_f] (2 (N+l),), tau (N,)
    ddq = stepper.accelerations(x, tau)       # (N+l,) the kernel's right-hand side
    x1 = reference_step(model, x, tau, dt, substeps)   # numpy path (FlexibleArmModel), batched
    rule = step_rule(model)                   # StepRule of the highest modal frequency
    n = rule.substeps(dt)                     # RK4 substeps per period dt (stable and accurate)
    rule.check(h)                             # StateError naming the mode and the largest stable h

The kernel evaluates the same equations as ``FlexibleArmModel.forward_dynamics`` (Chen 2007
eq. (1) with gravity and damping; D frozen at q_f = 0, assumption 2 of section 4.1) without
building the (N, N, nq, nq) coefficient tensor per call. With theta_a the absolute angles at
q_f = 0 and S_ab = sym(coef_ab + coef_ba) for a < b:

    D = D_0 + sum_{a<b} cos(theta_a - theta_b) S_ab,
    dD/dq_i = sum_{a < b, a < i <= b} sin(theta_a - theta_b) S_ab,
    b = Ddot dq - 1/2 d(dq^T D dq)/dq_r,  Ddot = sum_{a<b} sin(theta_a - theta_b)
        (omega_b - omega_a) S_ab   (omega_a = dq_1 + .. + dq_a),

so one evaluation is a loop over the N (N - 1) / 2 link pairs and a Cholesky solve of the
(N+l) system. With numba (``arm_model._jit``) the loop runs compiled; without it
``FlexibleStepper.step`` falls back to the numpy reference path (same equations, batched
linear algebra), and the kernel's Python source stays testable (``_jit.python_function``).

The substep rule. RK4 applied to a mode x' = i omega x multiplies it per step h by
R(i y), y = omega h, with |R(i y)|^2 = 1 - y^6 / 72 + y^8 / 576 and
arg R(i y) = y - y^5 / 120 + O(y^7): RK4 is stable on the imaginary axis up to y = 2 sqrt 2
= 2.83 and there loses energy at the rate omega^6 h^5 / 72 per second, with a relative
frequency error y^4 / 120. Measured per period of the mode (``_rk4_mode_errors``, tested):

    y = omega h   energy lost per period   frequency error   energy lost per s at 91 rad/s
    0.036         5.3e-9                   1.4e-8            7.7e-8
    0.1           8.7e-7                   8.3e-7            1.3e-5
    0.3           2.1e-4                   6.5e-5            3.1e-3
    0.5           2.6e-3                   4.8e-4            4.0e-2
    1.0           7.4e-2                   5.6e-3            1.3
    2.0           0.84                     1.7e-2            (unusable)

The rule takes the highest modal frequency omega_max the simulation can excite (every joint
free, passive ones too: the "none" frequencies of ``FlexibleArmModel.vibration_frequencies``,
maximized over the relative joint angles) and chooses the substep h so that this mode loses at
most ``energy_drift`` of its energy per second (default 1e-7 / s, so the issue's free-vibration
check -- energy constant to 1e-6 over 10 s -- holds with margin):
h = (72 energy_drift / omega_max^6)^(1/5), i.e. y <= 0.038 at 91 rad/s (chen2007_table1: 3
substeps per ms, y = 0.030), far inside the stability limit, with a frequency error ~1e-8.
Damping (modal or joint friction) is included in the stability limit: a step is stable when
|R(lambda h)| <= 1 for every eigenvalue lambda of the linearization at the configuration of
omega_max.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _jit
from ._jit import kernel
from ._typing import Array
from .errors import ParameterError, StateError
from .flexible import DynamicsCoefficients, FlexibleArmModel

#: default energy lost by the highest mode per second of simulated time (relative)
ENERGY_DRIFT_PER_S = 1e-7
#: RK4's stability limit on the imaginary axis, omega h <= 2 sqrt(2)
RK4_IMAGINARY_LIMIT = 2.0 * math.sqrt(2.0)


# -- the kernel (compiled with numba when installed) -----------------------------------------
# The coefficients travel as one float64 vector (a compiled call unboxes each argument, so
# fewer arguments are faster), laid out as ``pack_coefficients`` writes it: base (nq, nq),
# pair (P, nq, nq) for the pairs a < b in lexicographic order, stiffness (l,), damping (nq,),
# torque_map (nq, N), gravity_a (N,), gravity_u (N, l).
def pack_coefficients(c: DynamicsCoefficients) -> Array:
    """The kernel's coefficient vector of :class:`DynamicsCoefficients` (layout above)."""
    return np.ascontiguousarray(np.concatenate([
        c.base.ravel(), c.pair.ravel(), c.stiffness, c.damping, c.torque_map.ravel(),
        c.gravity_a, c.gravity_u.ravel()]), dtype=np.float64)


def _accelerations(n: int, co: Any, q: Any, v: Any, tau: Any, out: Any, d: Any, rhs: Any,
                   theta: Any, omega: Any) -> None:
    """ddq into ``out`` (nq,) for the state (q, v) and the full torque tau (N,): Chen 2007
    eq. (1) with gravity and damping (module docstring); ``d`` (nq, nq), ``rhs`` (nq,),
    ``theta`` and ``omega`` (N,) are work arrays; ``co`` the packed coefficients."""
    nq = q.shape[0]
    nf = nq - n
    pairs = n * (n - 1) // 2
    o_pair = nq * nq
    o_stiff = o_pair + pairs * nq * nq
    o_damp = o_stiff + nf
    o_tmap = o_damp + nq
    o_ga = o_tmap + nq * n
    o_gu = o_ga + n
    acc_t = 0.0
    acc_w = 0.0
    for a in range(n):
        acc_t += q[a]
        acc_w += v[a]
        theta[a] = acc_t
        omega[a] = acc_w
    for r in range(nq):
        s = -co[o_damp + r] * v[r]
        for j in range(n):
            s += co[o_tmap + r * n + j] * tau[j]
        rhs[r] = s
        for col in range(nq):
            d[r, col] = co[r * nq + col]
    for k in range(nf):
        rhs[n + k] -= co[o_stiff + k] * q[n + k]
    # Gravity, first order in q_f (FlexibleArmModel.potential_energy).
    tail = 0.0
    for b in range(n - 1, -1, -1):
        sb = math.sin(theta[b])
        cb = math.cos(theta[b])
        load = 0.0
        for k in range(nf):
            u = co[o_gu + b * nf + k]
            load += u * q[n + k]
            rhs[n + k] += u * sb
        tail += co[o_ga + b] * sb + load * cb
        rhs[b] += tail
    # Inertia and Coriolis/centrifugal terms, pair by pair.
    p = 0
    for a in range(n):
        for b in range(a + 1, n):
            diff = theta[a] - theta[b]
            cosine = math.cos(diff)
            sine = math.sin(diff)
            rate = omega[b] - omega[a]
            start = o_pair + p * nq * nq
            energy = 0.0
            for r in range(nq):
                w = 0.0
                row = start + r * nq
                for col in range(nq):
                    m = co[row + col]
                    d[r, col] += cosine * m
                    w += m * v[col]
                energy += v[r] * w
                rhs[r] -= sine * rate * w
            half = 0.5 * sine * energy
            for i in range(a + 1, b + 1):
                rhs[i] += half
            p += 1
    # Cholesky solve of the symmetric positive definite D (in place, lower triangle).
    for j in range(nq):
        s = d[j, j]
        for k in range(j):
            s -= d[j, k] * d[j, k]
        root = math.sqrt(s)
        d[j, j] = root
        for i in range(j + 1, nq):
            t = d[i, j]
            for k in range(j):
                t -= d[i, k] * d[j, k]
            d[i, j] = t / root
    for i in range(nq):
        t = rhs[i]
        for k in range(i):
            t -= d[i, k] * out[k]
        out[i] = t / d[i, i]
    for i in range(nq - 1, -1, -1):
        t = out[i]
        for k in range(i + 1, nq):
            t -= d[k, i] * out[k]
        out[i] = t / d[i, i]


_accelerations_kernel = kernel(_accelerations)


def _rk4_steps(n: int, co: Any, x: Any, tau: Any, h: float, steps: int, out: Any) -> None:
    """``steps`` classical RK4 steps of length h of x = [q, dq] (2 nq,) with tau held (ZOH);
    the final state into ``out``."""
    nq = x.shape[0] // 2
    d = np.empty((nq, nq))
    rhs = np.empty(nq)
    theta = np.empty(n)
    omega = np.empty(n)
    q = x[:nq].copy()
    v = x[nq:].copy()
    qs = np.empty(nq)
    vs = np.empty(nq)
    k1 = np.empty(nq)
    k2 = np.empty(nq)
    k3 = np.empty(nq)
    k4 = np.empty(nq)
    half = 0.5 * h
    sixth = h / 6.0
    for _ in range(steps):
        _accelerations_kernel(n, co, q, v, tau, k1, d, rhs, theta, omega)
        for i in range(nq):
            qs[i] = q[i] + half * v[i]
            vs[i] = v[i] + half * k1[i]
        _accelerations_kernel(n, co, qs, vs, tau, k2, d, rhs, theta, omega)
        # the stage velocities are v + h/2 k1, v + h/2 k2, v + h k3 (positions use them)
        for i in range(nq):
            qs[i] = q[i] + half * (v[i] + half * k1[i])
            vs[i] = v[i] + half * k2[i]
        _accelerations_kernel(n, co, qs, vs, tau, k3, d, rhs, theta, omega)
        for i in range(nq):
            qs[i] = q[i] + h * (v[i] + half * k2[i])
            vs[i] = v[i] + h * k3[i]
        _accelerations_kernel(n, co, qs, vs, tau, k4, d, rhs, theta, omega)
        for i in range(nq):
            m1 = v[i] + half * k1[i]
            m2 = v[i] + half * k2[i]
            m3 = v[i] + h * k3[i]
            q[i] = q[i] + sixth * (v[i] + 2.0 * (m1 + m2) + m3)
            v[i] = v[i] + sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
    for i in range(nq):
        out[i] = q[i]
        out[nq + i] = v[i]


_rk4_steps_kernel = kernel(_rk4_steps)
#: True when the kernel runs compiled (numba installed and ARM_MODEL_JIT != 0)
COMPILED = _jit.ENABLED


class FlexibleStepper:
    """RK4 of one flexible arm on one state, compiled when numba is there (module docstring).

    ``step(x, tau, dt, substeps)`` integrates the period dt in ``substeps`` RK4 steps of
    dt / substeps with tau held (ZOH). Inputs are validated once per call (shapes, finite
    values, zero torque on passive joints); the step itself is not checked for stability
    (``step_rule(model).check``).
    """

    def __init__(self, model: FlexibleArmModel) -> None:
        self.model = model
        n, nq = model.n, model.n_coordinates
        self.n = n
        self.nq = nq
        self.coefficients = pack_coefficients(model.dynamics_coefficients())
        self._passive = tuple(int(j) for j in model.passive_index)

    def _state(self, x: ArrayLike, tau: ArrayLike) -> tuple[Array, Array]:
        """x and tau as contiguous float64, or StateError (shapes, finite values, zero torque
        on the passive joints). A sum is finite iff every entry is (short of overflow)."""
        xs = np.ascontiguousarray(x, dtype=np.float64)
        if xs.shape != (2 * self.nq,) or not math.isfinite(float(xs.sum())):
            raise StateError(f"x must be {2 * self.nq} finite numbers [q_r, q_f, dq_r, dq_f] "
                             f"({self.n} joints, {self.nq - self.n} modes; got shape "
                             f"{xs.shape})")
        t = np.ascontiguousarray(tau, dtype=np.float64)
        if t.shape != (self.n,) or not math.isfinite(float(t.sum())):
            raise StateError(f"tau must be {self.n} finite joint torques (got shape {t.shape})")
        for j in self._passive:
            if t[j] != 0.0:
                raise StateError(f"tau must be 0 on passive joint(s) "
                                 f"{list(self.model.passive_joints)}")
        return xs, t

    def accelerations(self, x: ArrayLike, tau: ArrayLike) -> Array:
        """ddq (N+l,) of the kernel at x = [q, dq] with full torque tau (N,)."""
        xs, t = self._state(x, tau)
        out = np.empty(self.nq)
        _accelerations_kernel(self.n, self.coefficients, xs[: self.nq].copy(),
                              xs[self.nq:].copy(), t, out, np.empty((self.nq, self.nq)),
                              np.empty(self.nq), np.empty(self.n), np.empty(self.n))
        return out

    def step(self, x: ArrayLike, tau: ArrayLike, dt: float, substeps: int = 1) -> Array:
        """x after the period dt: ``substeps`` RK4 steps of dt / substeps, tau held."""
        xs, t = self._state(x, tau)
        h = _check_period(dt, substeps)
        if not COMPILED:
            return reference_step(self.model, xs, t, dt, substeps)
        out = np.empty(2 * self.nq)
        _rk4_steps_kernel(self.n, self.coefficients, xs, t, h, substeps, out)
        return out

    def step_unchecked(self, x: Array, tau: Array, h: float, substeps: int, out: Array) -> None:
        """The hot path: ``substeps`` RK4 steps of h from x (contiguous float64 (2 nq,)) with
        tau (N,) into ``out``, no validation (callers that validated once, e.g. a plant).
        Compiled with numba; otherwise the kernel's Python source (slow: use ``step``)."""
        _rk4_steps_kernel(self.n, self.coefficients, x, tau, h, substeps, out)


def _check_period(dt: float, substeps: int) -> float:
    if isinstance(dt, bool) or not isinstance(dt, int | float) or not (
            math.isfinite(dt) and dt > 0):
        raise ParameterError(f"dt must be a finite step > 0 s (got {dt!r})")
    if isinstance(substeps, bool) or not isinstance(substeps, int | np.integer) or substeps < 1:
        raise ParameterError(f"substeps must be an integer >= 1 (got {substeps!r})")
    return float(dt) / int(substeps)


def reference_step(model: FlexibleArmModel, x: ArrayLike, tau: ArrayLike, dt: float,
                   substeps: int = 1) -> Array:
    """The numpy path: ``substeps`` RK4 steps of dt / substeps of
    ``FlexibleArmModel.forward_dynamics`` with tau held; x (..., 2(N+l)), tau (..., N)."""
    h = _check_period(dt, substeps)
    nq = model.n_coordinates
    xs = np.asarray(x, dtype=float)
    if xs.ndim == 0 or xs.shape[-1] != 2 * nq:
        raise StateError(f"x must have shape (..., {2 * nq}) (got {xs.shape})")
    t = model.check_torque(tau)

    def derivative(state: Array) -> Array:
        return np.concatenate([state[..., nq:], model.forward_dynamics(
            state[..., :nq], state[..., nq:], t)], axis=-1)

    for _ in range(int(substeps)):
        k1 = derivative(xs)
        k2 = derivative(xs + 0.5 * h * k1)
        k3 = derivative(xs + 0.5 * h * k2)
        k4 = derivative(xs + h * k3)
        xs = xs + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return np.asarray(xs)


# -- the substep rule -------------------------------------------------------------------------
def rk4_amplification(z: complex | Array) -> Any:
    """R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24: one RK4 step of x' = lambda x, z = lambda h."""
    return 1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))


@dataclass(frozen=True)
class StepRule:
    """The highest modal frequency of an arm and the RK4 steps it allows.

    ``omega_max`` (rad/s) is the largest "none" frequency (every joint free) over the
    relative joint angles, reached at ``configuration`` (rad); ``mode`` names it (its largest
    modal coordinate); ``stable_step`` is the largest stable RK4 step there (damping
    included), ``accurate_step`` the step of the energy-drift criterion (module docstring).
    """

    omega_max: float
    mode: str
    configuration: tuple[float, ...]
    stable_step: float
    accurate_step: float
    energy_drift: float

    def substeps(self, dt: float) -> int:
        """RK4 substeps per period dt: the fewest whose step is <= ``accurate_step``."""
        _check_period(dt, 1)
        return max(1, math.ceil(dt / self.accurate_step * (1.0 - 1e-12)))

    def check(self, h: float, name: str = "dt") -> None:
        """StateError when the RK4 step h (s) is unstable for the highest mode, naming the
        mode, its frequency and the largest stable step; ``name`` is the field to blame."""
        _check_period(h, 1)
        if h > self.stable_step:
            angles = ", ".join(f"q{j + 1} = {math.degrees(a):.1f} deg"
                               for j, a in enumerate(self.configuration) if j > 0)
            raise StateError(
                f"{name} = {h:g} s per RK4 step is unstable for the flexible model: mode "
                f"{self.mode} (omega = {self.omega_max:.6g} rad/s, all joints free, at "
                f"{angles}) needs a step <= {self.stable_step:.6g} s "
                f"(omega h <= {self.omega_max * self.stable_step:.4g}); use more substeps "
                f"(at least {math.ceil(h / self.stable_step)} per step of {h:g} s)")


_RULES: weakref.WeakKeyDictionary[FlexibleArmModel, dict[float, StepRule]] = (
    weakref.WeakKeyDictionary())


def step_rule(model: FlexibleArmModel, energy_drift: float = ENERGY_DRIFT_PER_S) -> StepRule:
    """The :class:`StepRule` of ``model`` (cached per model and energy_drift)."""
    if isinstance(energy_drift, bool) or not isinstance(energy_drift, int | float) or not (
            math.isfinite(energy_drift) and 0 < energy_drift < 1):
        raise ParameterError(f"energy_drift must be a relative energy loss per second in "
                             f"(0, 1) (got {energy_drift!r})")
    rules = _RULES.setdefault(model, {})
    cached = rules.get(float(energy_drift))
    if cached is None:
        cached = rules[float(energy_drift)] = _make_rule(model, float(energy_drift))
    return cached


def highest_frequency(model: FlexibleArmModel) -> tuple[float, Array]:
    """(omega_max, q_r): the largest coupled elastic frequency with every joint free, over
    the relative joint angles (D depends on q_2..q_N only): a grid (5 deg for N <= 3, 4096
    random configurations otherwise), then a local refinement (Nelder-Mead)."""
    from scipy.optimize import minimize  # a slow import, needed once per model

    n = model.n
    if n == 1:
        q = np.zeros(1)
        return float(model.vibration_frequencies(q)[-1]), q
    if n <= 3:
        grid = np.linspace(0.0, 2 * math.pi, 73)[:-1]
        mesh = np.stack(np.meshgrid(*([grid] * (n - 1)), indexing="ij"), -1).reshape(-1, n - 1)
    else:
        mesh = np.random.default_rng(0).uniform(0.0, 2 * math.pi, (4096, n - 1))
    candidates = np.concatenate([np.zeros((len(mesh), 1)), mesh], axis=1)
    omega = model.vibration_frequencies(candidates)[..., -1]
    best = candidates[int(np.argmax(omega))]

    def negative(rel: Array) -> float:
        return -float(model.vibration_frequencies(np.concatenate([[0.0], rel]))[-1])

    found = minimize(negative, best[1:], method="Nelder-Mead",
                     options={"xatol": 1e-6, "fatol": 1e-10})
    if -found.fun > omega.max():
        best = np.concatenate([[0.0], found.x])
    return float(model.vibration_frequencies(best)[-1]), best


def _rk4_stable_step(eigenvalues: NDArray[np.complex128]) -> float:
    """The largest h with |R(lambda h)| <= 1 for every eigenvalue (bisection from the
    imaginary-axis limit). Eigenvalues ~ 0 are no limit; a real part > 0 (rounding on an
    undamped mode, or a physically unstable rest point) counts as 0: its growth is physics,
    not the integrator's."""
    big = eigenvalues[np.abs(eigenvalues) > 1e-9 * np.max(np.abs(eigenvalues))]
    lam = np.minimum(big.real, 0.0) + 1j * big.imag
    if lam.size == 0:
        return math.inf
    lo, hi = 0.0, 3.0 / float(np.max(np.abs(lam)))
    # RK4's region is not star-shaped everywhere, but along a ray from 0 it is an interval
    # for the lightly damped eigenvalues that limit the step here.
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if np.all(np.abs(rk4_amplification(lam * mid)) <= 1.0 + 1e-13):
            lo = mid
        else:
            hi = mid
    return lo


def _make_rule(model: FlexibleArmModel, energy_drift: float) -> StepRule:
    omega, q = highest_frequency(model)
    a, _ = model.linearize(q)
    stable = _rk4_stable_step(np.asarray(np.linalg.eigvals(a), dtype=complex))
    # The coordinate that dominates the highest mode (eigenvector of K^1/2 M_eff^-1 K^1/2).
    d_inverse = np.linalg.inv(model.mass_matrix(q))[model.n:, model.n:]
    root = np.sqrt(np.diag(model.stiffness))
    _, vectors = np.linalg.eigh(root[:, None] * d_inverse * root[None, :])
    shape = vectors[:, -1] / root
    name = model.coordinate_names[model.n + int(np.argmax(np.abs(shape)))]
    accurate = (72.0 * energy_drift / omega**6) ** 0.2
    return StepRule(omega, f"{model.n_flexible} (largest coordinate {name})"
                    if model.n_flexible > 1 else f"1 ({name})",
                    tuple(float(v) for v in q), stable, min(accurate, stable), energy_drift)


def _rk4_mode_errors(y: float, periods: int = 20) -> tuple[float, float]:
    """(energy lost per period, relative frequency error) of RK4 with omega h = y on the
    oscillator x'' = -x, measured by stepping it (the table of the module docstring)."""
    h = y
    state = np.array([1.0, 0.0])
    steps = max(1, round(periods * 2 * math.pi / h))

    def f(s: Array) -> Array:
        return np.array([s[1], -s[0]])

    angle_prev = 0.0
    unwrapped = 0.0
    for _ in range(steps):
        k1 = f(state)
        k2 = f(state + 0.5 * h * k1)
        k3 = f(state + 0.5 * h * k2)
        k4 = f(state + h * k3)
        state = state + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
        angle = math.atan2(-state[1], state[0])
        delta = (angle - angle_prev + math.pi) % (2 * math.pi) - math.pi
        unwrapped += delta
        angle_prev = angle
    energy = float(state @ state)
    per_period = 1.0 - energy ** (2 * math.pi / (steps * h))
    frequency = unwrapped / (steps * h)
    return per_period, abs(frequency - 1.0)
