"""Integrators: energy conservation, the energy balance dE/dt = tau . dq, convergence order."""

from __future__ import annotations

import numpy as np
import pytest
from arm_model import (
    ArmModel,
    rigid,
    rk4_step,
    simulate_reference,
    simulate_rk4,
    wrap_angle,
    wrap_state,
)
from arm_model.fast3 import Chain3

# A generic start: no symmetry, every joint moves, link speeds up to ~11 rad/s. (From starts
# where the light third link whips at 45+ rad/s, 1 kHz RK4 drifts more: about 5e-6 of |E| in
# 20 s from [2, -0.8, 1.3, 0.5, -1, 2]; the simulator's step is a parameter for such motions.)
GENERIC_START = np.array([2.5, 0.4, -0.6, 0.0, 0.0, 0.0])


def test_rk4_passive_energy_drift_over_100_s_at_1khz() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    chain = Chain3(model)       # the scalar path; equal to rk4_step to rounding (tested below)
    x = tuple(GENERIC_START)
    e0 = float(model.energy(GENERIC_START[:3], GENERIC_START[3:]))
    worst = 0.0
    for _ in range(1000):       # 100 s, energy checked every 0.1 s: 100 000 steps
        for _ in range(100):
            x = chain.rk4_step(x, (0.0, 0.0, 0.0), 1e-3)
        xa = np.array(x)
        worst = max(worst, abs(float(model.energy(xa[:3], xa[3:])) - e0))
    # relative to the energy scale of the motion (E0 = 48 J; |E(0)| = 21 J)
    relative = worst / abs(e0)
    print(f"max relative energy drift over 100 s: {relative:.3e}")
    assert relative < 1e-7


def test_energy_balance_with_torque_and_friction() -> None:
    """dE/dt = tau . dq - dq^T F_v dq (Lai 2011 eq. (4) plus viscous friction)."""
    base = ArmModel.from_preset("lai2011_table1").params
    model = ArmModel(base.with_changes(friction=(0.2, 0.1, 0.05)))

    def torque(t: float, x: np.ndarray) -> np.ndarray:
        return np.array([3.0 * np.sin(2.0 * t), 0.0, -2.0 * np.cos(3.0 * t)])

    times = np.linspace(0.0, 3.0, 30001)
    t, xs = simulate_reference(model, GENERIC_START, 3.0, torque, t_eval=times)
    energy = model.energy(xs[:, :3], xs[:, 3:])
    de_dt = np.gradient(energy, t, edge_order=2)
    tau = np.array([torque(ti, xi) for ti, xi in zip(t, xs, strict=True)])
    power = np.sum(tau * xs[:, 3:], axis=1) - np.sum(np.array([0.2, 0.1, 0.05]) * xs[:, 3:] ** 2,
                                                    axis=1)
    assert np.abs(de_dt - power)[5:-5].max() < 1e-3 * np.abs(power).max()


def test_rk4_converges_with_fourth_order_to_reference() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    _, ref = simulate_reference(model, GENERIC_START, 1.0, t_eval=[1.0])
    errors = []
    for dt in (2e-3, 1e-3):
        _, xs = simulate_rk4(model, GENERIC_START, 1.0, dt)
        errors.append(np.abs(xs[-1] - ref[-1]).max())
    order = np.log2(errors[0] / errors[1])
    assert 3.5 < order < 4.5, (errors, order)


def test_rk4_is_batched() -> None:
    model = ArmModel.from_preset("lai2011_table2")
    rng = np.random.default_rng(1)
    x = rng.uniform(-2, 2, (64, 6))
    tau = model.full_torque(rng.uniform(-1, 1, (64, 2)))
    batch = rk4_step(model, x, tau, 1e-3)
    single = np.array([rk4_step(model, a, b, 1e-3) for a, b in zip(x, tau, strict=True)])
    np.testing.assert_allclose(batch, single, rtol=1e-14, atol=1e-14)


def test_rk4_rejects_bad_input() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    with pytest.raises(ValueError, match="dt"):
        rk4_step(model, GENERIC_START, np.zeros(3), 0.0)
    with pytest.raises(ValueError, match="passive joint"):
        rk4_step(model, GENERIC_START, np.array([0.0, 1.0, 0.0]), 1e-3)
    with pytest.raises(ValueError, match="finite"):
        rk4_step(model, np.array([np.nan, 0, 0, 0, 0, 0]), np.zeros(3), 1e-3)
    with pytest.raises(ValueError, match="shape"):
        rk4_step(model, np.zeros(5), np.zeros(3), 1e-3)


def test_wrap_angle_range() -> None:
    values = np.array([np.pi, -np.pi, 3 * np.pi, -3 * np.pi, 0.0, 2 * np.pi - 0.1, 7.0])
    wrapped = wrap_angle(values)
    assert np.all(wrapped > -np.pi)
    assert np.all(wrapped <= np.pi)
    np.testing.assert_allclose(wrapped, [np.pi, np.pi, np.pi, np.pi, 0.0, -0.1, 7.0 - 2 * np.pi],
                               atol=1e-12)
    x = wrap_state(np.array([4.0, 0.0, -4.0, 9.0, 9.0, 9.0]), 3)
    np.testing.assert_allclose(x, [4.0 - 2 * np.pi, 0.0, 2 * np.pi - 4.0, 9.0, 9.0, 9.0])


def rk4_general(model: ArmModel, x: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
    """RK4 on the general N-link algorithm (rigid.accelerations), as an independent path."""
    def f(s: np.ndarray) -> np.ndarray:
        acc = rigid.accelerations(model.coefficients, s[..., :3], s[..., 3:], tau)
        return np.concatenate([s[..., 3:], acc], axis=-1)
    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def test_scalar_fast_path_equals_batched_rk4() -> None:
    params = ArmModel.from_preset("lai2011_table1").params.with_changes(friction=(0.1, 0.2, 0.3))
    model = ArmModel(params)
    chain = Chain3(model)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = rng.uniform(-4, 4, 6)
        tau = model.full_torque(rng.uniform(-30, 30, 2))
        fast = np.array(chain.rk4_step(tuple(x), tuple(tau), 1e-3))
        np.testing.assert_allclose(fast, rk4_step(model, x, tau, 1e-3), rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(fast, rk4_general(model, x, tau, 1e-3), rtol=1e-12, atol=1e-13)
