"""PD posture law plus an LQR catch: an example controller in its own package.

Away from the upright, a PD law drives the active joints to ``posture`` (rad):
tau = kp (posture - q_a) - kd dq_a. When every absolute link angle is within ``catch_angle``
of the upright and |E - E0| <= ``catch_energy``, it switches to u = -K x with the LQR gain of
the upright linearization (K = R^-1 B^T P, P from the continuous Riccati equation) and stays
there. The mode is named ``"balance"``, which is what the project counts as balanced.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np
from arm_controller.base import Controller, ControllerError, ControllerStatus, Transition
from arm_model import ArmModel
from scipy.linalg import solve_continuous_are


class PdLqrController(Controller):
    defaults: ClassVar[Mapping[str, Any]] = {
        "kp": 20.0, "kd": 5.0, "posture": None, "catch_angle": 0.5, "catch_energy": 1.0,
        "q_weight": 1.0, "r_weight": 1.0}

    def __init__(self, model: ArmModel, params: Mapping[str, Any] | None = None,
                 torque_limits: Sequence[float] | None = None) -> None:
        super().__init__(model, params, torque_limits)
        p, m = self.params, len(model.active_joints)
        for key in ("kp", "kd", "catch_angle", "catch_energy", "q_weight", "r_weight"):
            if isinstance(p[key], bool) or not isinstance(p[key], int | float) or not p[key] >= 0:
                raise ControllerError(f"{key} must be a number >= 0 (got {p[key]!r})")
        self.posture = np.zeros(m) if p["posture"] is None else np.asarray(p["posture"], float)
        if self.posture.shape != (m,):
            raise ControllerError(f"posture must be {m} angles, one per active joint")
        a, b = model.linearize()
        r = float(p["r_weight"]) * np.eye(m)
        riccati = solve_continuous_are(a, b, float(p["q_weight"]) * np.eye(2 * model.n), r)
        self.gain = np.linalg.solve(r, b.T @ riccati)
        self.reset()

    def reset(self) -> None:
        super().reset()
        self.mode, self.error, self.clipped = "posture", float("nan"), (False,) * self.limits.size

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        wrapped = np.pi - np.mod(np.pi - np.asarray(q, float), 2 * np.pi)   # to (-pi, pi]
        self.error = float(self.model.energy(q, dq) - self.model.upright_energy)
        upright = np.abs(np.pi - np.mod(np.pi - np.cumsum(q), 2 * np.pi))
        if (self.mode != "balance" and upright.max() <= self.params["catch_angle"]
                and abs(self.error) <= self.params["catch_energy"]):
            self.mode = "balance"
            self.transitions.append(Transition(float(t), "posture", "balance",
                                               "caught near the upright", self.error))
        active = self.model.active_index
        if self.mode == "balance":
            tau = -self.gain @ np.concatenate([wrapped, dq])
        else:
            tau = (self.params["kp"] * (self.posture - wrapped[active])
                   - self.params["kd"] * np.asarray(dq)[active])
        out = self.saturate(tau)
        self.clipped = tuple(bool(c) for c in out != tau)
        return out

    def status(self) -> ControllerStatus:
        return ControllerStatus(self.name, self.mode, energy_error=self.error,
                                saturated=self.clipped)

