"""Leaderboard metrics of one recorded run: double_pendulum's definitions, for N links.

Inputs are the K samples of a run: ``t`` (K,), the state ``x`` (K, 2N) = [q, dq] (q1 from the
upward vertical, q2..qN relative, as Lai 2011 section 1), the controller's torques ``u``
(K, m) (active joints). Sums run over the K - 1 intervals with the value at the interval's
start, as in double_pendulum's ``analysis/leaderboard.py``:

* swing-up time: the start of the last stretch of samples with the tip higher than
  ``height`` (0.9) times the arm's reach (the last sample's time when it is below: failure);
* energy: sum_j sum_k |(q_j,k+1 - q_j,k) u_j,k| over the actuated joints (J);
* max |tau|: max_jk |u_j,k| (N m);  integrated torque: sum_jk |u_j,k| dt_k (N m s);
* torque cost: sum_k u_k^T R u_k dt_k, R = I (N^2 m^2 s);
* torque smoothness: sum_j std_k(u_j,k+1 - u_j,k) (N m);
* velocity cost: sum_k dq_k^T Q dq_k dt_k, Q = I (rad^2/s).

RealAI score v2 (the simulation leaderboard's weights and norms): success * (1 - mean over
the criteria with non-zero weight of tanh(pi w_i c_i / norm_i)).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np
from arm_controller.interface import Array
from numpy.typing import ArrayLike

#: double_pendulum's simulation leaderboard (score v2): weights and normalizations
WEIGHTS: Mapping[str, float] = {"swingup_time": 1.0, "max_tau": 0.0, "energy": 1.0,
                                "integ_tau": 0.0, "tau_cost": 1.0, "tau_smoothness": 1.0,
                                "velocity_cost": 1.0}
NORMS: Mapping[str, float] = {"swingup_time": 20.0, "max_tau": 1.0, "energy": 60.0,
                              "integ_tau": 1.0, "tau_cost": 20.0, "tau_smoothness": 0.1,
                              "velocity_cost": 400.0}
METRICS = ("swingup_time", "energy", "max_tau", "integ_tau", "tau_cost", "tau_smoothness",
           "velocity_cost")


def _arrays(t: ArrayLike, x: ArrayLike | None = None, u: ArrayLike | None = None
            ) -> tuple[Array, Array, Array]:
    ta = np.asarray(t, dtype=float)
    xa = np.zeros((ta.size, 0)) if x is None else np.asarray(x, dtype=float)
    ua = np.zeros((ta.size, 0)) if u is None else np.asarray(u, dtype=float)
    if ta.ndim != 1 or xa.shape[0] != ta.size or ua.shape[0] != ta.size:
        raise ValueError(f"t (K,), x (K, 2N) and u (K, m) must have the same K samples "
                         f"(got {ta.shape}, {xa.shape}, {ua.shape})")
    return ta, xa, ua


def tip_height(q: ArrayLike, lengths: Sequence[float]) -> Array:
    """Height of the arm's tip above the base: sum_j l_j cos(q1 + .. + qj)."""
    qa = np.asarray(q, dtype=float)
    return np.cos(np.cumsum(qa, axis=-1)) @ np.asarray(lengths, dtype=float)


def swingup_time(t: ArrayLike, q: ArrayLike, lengths: Sequence[float],
                 height: float = 0.9) -> float:
    ta = np.asarray(t, dtype=float)
    up = tip_height(q, lengths) > height * float(np.sum(lengths))
    if not up[-1]:
        return float(ta[-1])
    below = np.flatnonzero(~up)
    return float(ta[0] if below.size == 0 else ta[below[-1] + 1])


def energy(q_active: ArrayLike, u: ArrayLike) -> float:
    """sum |dq_j u_j| over the actuated joints (q_active: their angles, (K, m))."""
    qa, ua = np.asarray(q_active, dtype=float), np.asarray(u, dtype=float)
    return float(np.sum(np.abs(np.diff(qa, axis=0) * ua[:-1])))


def max_tau(u: ArrayLike) -> float:
    return float(np.max(np.abs(np.asarray(u, dtype=float))))


def integrated_torque(t: ArrayLike, u: ArrayLike) -> float:
    ta, _, ua = _arrays(t, None, u)
    return float(np.sum(np.abs(ua[:-1]) * np.diff(ta)[:, None]))


def torque_cost(t: ArrayLike, u: ArrayLike) -> float:
    ta, _, ua = _arrays(t, None, u)
    return float(np.sum(ua[:-1] ** 2 * np.diff(ta)[:, None]))


def torque_smoothness(u: ArrayLike) -> float:
    return float(np.sum(np.std(np.diff(np.asarray(u, dtype=float), axis=0), axis=0)))


def velocity_cost(t: ArrayLike, dq: ArrayLike) -> float:
    ta, _, da = _arrays(t, None, dq)
    return float(np.sum(da[:-1] ** 2 * np.diff(ta)[:, None]))


def run_metrics(t: ArrayLike, x: ArrayLike, u: ArrayLike, lengths: Sequence[float],
                active: Sequence[int]) -> dict[str, float]:
    """All seven metrics of one run (``active``: 0-based indices of the actuated joints)."""
    ta, xa, ua = _arrays(t, x, u)
    n = xa.shape[1] // 2
    q, dq = xa[:, :n], xa[:, n:]
    return {"swingup_time": swingup_time(ta, q, lengths),
            "energy": energy(q[:, list(active)], ua), "max_tau": max_tau(ua),
            "integ_tau": integrated_torque(ta, ua), "tau_cost": torque_cost(ta, ua),
            "tau_smoothness": torque_smoothness(ua), "velocity_cost": velocity_cost(ta, dq)}


def realai_score(success: bool, metrics: Mapping[str, float],
                 weights: Mapping[str, float] = WEIGHTS,
                 norms: Mapping[str, float] = NORMS) -> float:
    """RealAI score v2: success * (1 - 1/n sum_i tanh(pi w_i c_i / norm_i)), n the number of
    criteria with a non-zero weight."""
    used = [k for k, w in weights.items() if w != 0.0]
    if not used:
        raise ValueError("weights: at least one criterion needs a non-zero weight")
    if not success:
        return 0.0
    total = sum(math.tanh(math.pi * weights[k] * metrics[k] / norms[k]) for k in used)
    return 1.0 - total / len(used)
