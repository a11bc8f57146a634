"""Lai 2011 controller: laws (13), (14), (19), LQR (21)-(24), switching, validation.

The paper's headline scenario is asserted as measured (see docs/reproduction-lai2011.md):
with the printed eta1 = 0.058 the posture condition (10) cannot hold before ~143 s in
continuous time (V1(t) >= V1(0) exp(-2 eta1 t)), and with the printed switching the pumping
mode is left one step after it is entered, so from x0 the `paper` controller does not reach the
balance region within the paper's 25 s. The balance-and-stay property is asserted where the
law does produce it: the LQR from near the upright, the `latched` policy with eta1 = 0.58, and
(issue 15) the `latched` policy with the printed gains, unlimited: the paper's structure keeps
the LQR once Sigma2 is entered, and from the state in which the pumping hands over the LQR
converges although the arm swings past pi/3, where the former default safety exit (not in the
paper, now opt-in) aborted the catch.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.errors import ControllerError
from arm_controller.lai2011 import Lai2011Controller
from arm_controller.regions import RegionParameters, absolute_angle_distances, in_balance_region
from arm_controller.registry import make_batch_law, make_controller
from arm_experiments.episode import EpisodeConfig, simulate
from arm_model import ArmModel
from scipy.integrate import solve_ivp

X0 = [math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0]
#: Issue 15: the state (raw angles, 4 digits) in which the latched run from X0 enters Sigma2.
SIGMA2_ENTRY = [-5.7612, -12.7994, -0.4582, -1.9585, 0.5714, -0.1322]
PAPER_F = np.array([[-5.928, 36.918, 13.816, 0.772, 4.242, 2.771],
                    [130.093, 105.894, 27.718, 35.949, 21.376, 7.702]])


@pytest.fixture(scope="module")
def table1() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


def wrapped(x: np.ndarray) -> np.ndarray:
    out = np.array(x, dtype=float)
    out[..., :3] = np.pi - np.mod(np.pi - out[..., :3], 2 * np.pi)
    return out


def test_lqr_gain_is_minus_printed_f_and_closed_loop_is_stable(table1: ArmModel) -> None:
    ctrl = Lai2011Controller(table1)
    a, b = ctrl.linearization
    eig = np.linalg.eigvals(a - b @ ctrl.gain)
    assert np.all(eig.real < 0)
    assert np.linalg.norm(ctrl.gain + PAPER_F) / np.linalg.norm(PAPER_F) < 0.01
    assert np.all(np.linalg.eigvals(a).real.max() > 0)        # the upright is unstable


def test_balance_law_uses_wrapped_angles(table1: ArmModel) -> None:
    ctrl = Lai2011Controller(table1)
    q = np.array([2 * np.pi - 0.05, 0.02, 4 * np.pi + 0.01])
    dq = np.array([0.1, -0.05, 0.02])
    tau = ctrl.compute(0.0, q, dq)
    assert ctrl.status().mode == "balance"
    expected = -ctrl.gain @ np.array([-0.05, 0.02, 0.01, 0.1, -0.05, 0.02])
    np.testing.assert_allclose(tau, expected, rtol=1e-9)


def test_lqr_catches_near_upright_and_holds(table1: ArmModel) -> None:
    ctrl = make_controller("lai2011", table1)
    result = simulate(table1, ctrl, [0.05, -0.05, 0.03, 0.0, 0.0, 0.0],
                      EpisodeConfig(duration=12.0))
    assert [t.to_mode for t in ctrl.transitions] == ["balance"]
    assert np.abs(wrapped(np.concatenate([result.q, result.dq], axis=1))[-1]).max() < 1e-3


def test_paper_energy_band_drops_an_lqr_catch_that_latched_keeps(table1: ArmModel) -> None:
    """Measured: the LQR transient from this start moves |E - E0| past lambda4 = 0.5 J, the
    printed switching then leaves Sigma2 (tau1 = 0) and the arm falls; with hysteresis the
    same LQR settles."""
    x0 = [0.08, -0.1, 0.12, 0.1, 0.0, -0.1]
    paper = make_controller("lai2011", table1)
    simulate(table1, paper, x0, EpisodeConfig(duration=3.0))
    assert [t.to_mode for t in paper.transitions][:2] == ["balance", "posture"]
    assert "lambda4" in paper.transitions[1].condition
    latched = make_controller("lai2011", table1, {"policy": "latched"})
    result = simulate(table1, latched, x0, EpisodeConfig(duration=12.0))
    assert [t.to_mode for t in latched.transitions] == ["balance"]
    assert np.abs(wrapped(np.concatenate([result.q, result.dq], axis=1))[-1]).max() < 1e-3


def test_law13_makes_link3_a_damped_unit_oscillator(table1: ArmModel) -> None:
    """x3'' = -x3 - eta1 x3' exactly (Lai 2011 eq. (13)); compared with the analytic solution
    while links 1 and 2 swing freely (tau1 = 0, eq. (14))."""
    ctrl = make_controller("lai2011", table1)
    result = simulate(table1, ctrl, X0, EpisodeConfig(duration=5.0, dt=1e-4))
    eta = 0.058
    wd = math.sqrt(1 - eta**2 / 4)
    t = result.t
    x3 = np.pi / 8 * np.exp(-eta * t / 2) * (np.cos(wd * t) + eta / (2 * wd) * np.sin(wd * t))
    assert {s.mode for s in result.statuses} == {"posture"}
    assert np.abs(result.effort[:, 0]).max() == 0.0                   # eq. (14)
    # vs amplitude 0.39; the sampled (ZOH) law adds a little damping (see the reproduction)
    assert np.abs(result.q[:, 2] - x3).max() < 6e-3


def test_v1_non_increasing_in_posture(table1: ArmModel) -> None:
    """dV1/dt = -eta1 x6^2 <= 0 in Sigma11 (eq. (11)-(14)); the sampled law adds a residual
    of order dt, so this is checked at dt = 0.1 ms."""
    ctrl = make_controller("lai2011", table1)
    result = simulate(table1, ctrl, X0, EpisodeConfig(duration=10.0, dt=1e-4))
    v1 = 0.5 * (result.q[:, 2] ** 2 + result.dq[:, 2] ** 2)
    assert {s.mode for s in result.statuses} == {"posture"}
    assert np.diff(v1).max() < 1e-6 * v1[0]
    assert v1[-1] < 0.7 * v1[0]


def test_v2_non_increasing_in_pumping(table1: ArmModel) -> None:
    """dV2/dt = -eta2 x4^2 (E - E0)^2 in Sigma12 (eqs. (15)-(19)); starting exactly in Sigma12
    (q3 = dq3 = 0) with hysteresis so that the pumping law stays active."""
    ctrl = make_controller("lai2011", table1, {"policy": "latched"})
    result = simulate(table1, ctrl, [math.pi - 0.3, 0, 0, 0, 0, 0],
                      EpisodeConfig(duration=1.0, dt=1e-4))
    energy = table1.energy(result.q, result.dq)
    v2 = 0.5 * (energy - table1.upright_energy) ** 2
    assert [t.to_mode for t in ctrl.transitions] == ["pumping"]
    assert np.diff(v2).max() < 1e-6 * v2[0]
    assert v2[-1] < 1e-3 * v2[0]                       # E is driven to E0


def test_paper_x0_measured_outcome_no_balance_within_25s(table1: ArmModel) -> None:
    """From the paper's x0 with the printed gains and switching: no pumping and no balance
    within the paper's 25 s (the paper claims t1 = 15.85 s, t2 = 19.32 s)."""
    ctrl = make_controller("lai2011", table1)
    result = simulate(table1, ctrl, X0, EpisodeConfig(duration=25.0))
    assert [t.to_mode for t in ctrl.transitions] == ["posture"]
    v1 = 0.5 * (result.q[:, 2] ** 2 + result.dq[:, 2] ** 2)
    # Why: V1 must fall to (rho1^2 + rho2^2)/2 = 5e-9 for eq. (10); at 25 s it is still large.
    assert v1[-1] > 1e-4
    error = table1.energy(result.q[-1], result.dq[-1]) - table1.upright_energy
    assert error < -90.0                                # still hanging, E far below E0
    assert not in_balance_region(result.q[-1], error, RegionParameters())


def test_latched_with_larger_eta1_balances_and_stays(table1: ArmModel) -> None:
    """The sensitivity case of the reproduction (eta1 = 0.58, not the printed value): posture,
    pumping, balance, then wrapped |x| < 1e-3 after 10 s of balance."""
    ctrl = make_controller("lai2011", table1, {"policy": "latched", "eta1": 0.58})
    result = simulate(table1, ctrl, X0, EpisodeConfig(duration=36.0))
    modes = [t.to_mode for t in ctrl.transitions]
    assert modes == ["posture", "pumping", "balance"]
    t_balance = ctrl.transitions[-1].time
    assert t_balance < 26.0
    x = wrapped(np.concatenate([result.q, result.dq], axis=1))
    held = result.t >= t_balance + 10.0
    assert held.any() and np.abs(x[held]).max() < 1e-3


def test_lqr_alone_converges_from_the_sigma2_entry_state(table1: ArmModel) -> None:
    """Issue 15, independent of the state machine and of the episode harness: the balance law
    u = -K x (Lai 2011 eq. (24), angles wrapped) in continuous time (scipy DOP853 on the
    model's forward dynamics, no sampling) from the state in which the latched run enters
    Sigma2. It converges to |x| < 1e-6 within 20 s, although the absolute angles swing past
    pi/3 on the way (where the former safety exit left balance)."""
    gain = Lai2011Controller(table1).gain
    active = table1.active_index

    def closed_loop(_t: float, x: np.ndarray) -> np.ndarray:
        u = -gain @ wrapped(x)
        tau = np.zeros(3)
        tau[active] = u
        return np.concatenate([x[3:], table1.forward_dynamics(x[:3], x[3:], tau)])

    sol = solve_ivp(closed_loop, (0.0, 20.0), SIGMA2_ENTRY, method="DOP853", rtol=1e-10,
                    atol=1e-12, dense_output=True)
    assert sol.success
    t = np.linspace(0.0, 20.0, 4001)
    x = sol.sol(t).T
    assert np.abs(wrapped(x[-1])).max() < 1e-6
    assert absolute_angle_distances(x[:, :3]).max() > math.pi / 3


def test_balance_mode_keeps_the_arm_from_the_sigma2_entry_state(table1: ArmModel) -> None:
    """Issue 15 through the controller and the sampled plant (RK4, ZOH, 1 kHz, unlimited):
    from the Sigma2 entry state the latched controller is in balance from the first step,
    never leaves it, and converges to |x| < 1e-6 within 20 s; the paper-free safety exit at
    pi/3, opted in, drops the same catch."""
    ctrl = make_controller("lai2011", table1, {"policy": "latched"})
    result = simulate(table1, ctrl, SIGMA2_ENTRY, EpisodeConfig(duration=20.0))
    assert [t.to_mode for t in ctrl.transitions] == ["balance"]
    assert {s.mode for s in result.statuses} == {"balance"}
    x = wrapped(np.concatenate([result.q, result.dq], axis=1))
    assert np.abs(x[-1]).max() < 1e-6
    assert absolute_angle_distances(result.q).max() > math.pi / 3
    energy = table1.energy(result.q[-1], result.dq[-1]) - table1.upright_energy
    assert abs(energy) < 1e-9
    exit_ctrl = make_controller("lai2011", table1,
                                {"policy": "latched", "safety_angle": math.pi / 3})
    simulate(table1, exit_ctrl, SIGMA2_ENTRY, EpisodeConfig(duration=2.0))
    assert [t.to_mode for t in exit_ctrl.transitions][:2] == ["balance", "posture"]
    assert "safety" in exit_ctrl.transitions[1].condition


def test_latched_episode_from_x0_balances_with_printed_gains(table1: ArmModel) -> None:
    """Issue 15: the printed gains (eta1 = 0.058, eta2 = 5), unlimited torque, latched
    switching: posture, pumping, balance, and the balance mode is kept to the end, where the
    arm is upright at rest (|x| < 1e-6, E = E0)."""
    ctrl = make_controller("lai2011", table1, {"policy": "latched"})
    result = simulate(table1, ctrl, X0, EpisodeConfig(duration=100.0, record_every=10))
    assert [t.to_mode for t in ctrl.transitions] == ["posture", "pumping", "balance"]
    t_balance = ctrl.transitions[-1].time
    x = wrapped(np.concatenate([result.q, result.dq], axis=1))
    assert np.abs(x[-1]).max() < 1e-6
    energy = table1.energy(result.q[-1], result.dq[-1]) - table1.upright_energy
    assert abs(energy) < 1e-9
    assert in_balance_region(result.q[-1], energy, RegionParameters())
    balancing = result.t >= t_balance
    assert absolute_angle_distances(result.q[balancing]).max() > math.pi / 3
    assert {s.mode for s in result.statuses if s.t_ns * 1e-9 > t_balance} == {"balance"}


def test_latched_keeps_balance_by_default_scalar_and_batch(table1: ArmModel) -> None:
    """Default safety_angle = safety_energy = inf: no exit from balance, however far the
    state goes (the scalar law and the vectorized law of sweeps agree)."""
    far = [np.array([0.9, 0.0, 0.0]), np.array([3.0, 1.0, -2.0])]
    ctrl = make_controller("lai2011", table1, {"policy": "latched"})
    zero = np.zeros(3)
    ctrl.compute(0.0, zero, zero)
    for i, q in enumerate(far):
        ctrl.compute(0.001 * (i + 1), q, np.array([5.0, -5.0, 5.0]))
        assert ctrl.status().mode == "balance"
    law = make_batch_law("lai2011", table1, 1, {"policy": "latched"})
    law.compute(0.0, zero[None], zero[None])
    for i, q in enumerate(far):
        law.compute(0.001 * (i + 1), q[None], np.array([[5.0, -5.0, 5.0]]))
        assert law.mode_of("balance").all()
    batch = make_batch_law("lai2011", table1, 1, {"policy": "latched", "safety_angle": 0.8})
    batch.compute(0.0, zero[None], zero[None])
    batch.compute(0.001, far[0][None], zero[None])
    assert batch.mode_of("pumping").all()            # opt-in exit; q3 = dq3 = 0 is Sigma12


def test_paper_policy_leaves_pumping_when_eq10_fails(table1: ArmModel) -> None:
    ctrl = make_controller("lai2011", table1)
    ctrl.compute(0.0, np.array([math.pi, 0, 0]), np.array([0.5, 0, 0]))
    assert ctrl.status().mode == "pumping"
    ctrl.compute(0.001, np.array([math.pi, 0, 0]), np.array([0.5, 0, 1e-3]))
    assert ctrl.status().mode == "posture"
    assert "left Sigma12" in ctrl.transitions[-1].condition
    latched = make_controller("lai2011", table1, {"policy": "latched"})
    latched.compute(0.0, np.array([math.pi, 0, 0]), np.array([0.5, 0, 0]))
    latched.compute(0.001, np.array([math.pi, 0, 0]), np.array([0.5, 0, 1e-3]))
    assert latched.status().mode == "pumping"


def test_latched_leaves_balance_only_outside_safety_region(table1: ArmModel) -> None:
    ctrl = make_controller("lai2011", table1, {"policy": "latched", "safety_angle": 0.8})
    zero = np.zeros(3)
    ctrl.compute(0.0, zero, zero)
    ctrl.compute(0.001, np.array([0.7, 0.0, 0.0]), zero)       # outside Sigma2, inside safety
    assert ctrl.status().mode == "balance"
    ctrl.compute(0.002, np.array([0.9, 0.0, 0.0]), zero)
    assert ctrl.status().mode == "pumping"          # back to swing-up; q3 = dq3 = 0 is Sigma12
    assert "safety" in ctrl.transitions[-1].condition
    assert ctrl.transitions[-1].time == pytest.approx(0.002)


def test_saturation_limits_and_counts(table1: ArmModel) -> None:
    q, dq = np.array([0.1, 0.0, 0.0]), np.zeros(3)          # in Sigma2: LQR
    free = make_controller("lai2011", table1).compute(0.0, q, dq)
    ctrl = make_controller("lai2011", table1, torque_limits=[30, 5])
    tau = ctrl.compute(0.0, q, dq)
    assert abs(free[0]) < 30 and abs(free[1]) > 5
    np.testing.assert_allclose(tau, [free[0], 5.0 * np.sign(free[1])])
    assert ctrl.status().saturated == (False, True)
    np.testing.assert_allclose(ctrl.saturated_fraction, [0.0, 1.0])


@pytest.mark.parametrize(("params", "field"), [
    ({"eta1": 0.0}, "eta1"), ({"eta2": -1.0}, "eta2"), ({"lambda1": 0}, "lambda1"),
    ({"lambda4": -0.5}, "lambda4"), ({"rho2": 0.0}, "rho2"), ({"eta1": float("nan")}, "eta1"),
    ({"eta1": "fast"}, "eta1"), ({"policy": "greedy"}, "policy"), ({"Q": [1, 2]}, "Q"),
    ({"R": [[1, 0], [0, -1]]}, "R"), ({"gamma": 1.0}, "gamma"),
    ({"safety_angle": 0.0}, "safety_angle"), ({"safety_angle": float("nan")}, "safety_angle"),
    ({"safety_angle": "wide"}, "safety_angle"), ({"safety_energy": -1.0}, "safety_energy"),
])
def test_bad_parameters_name_the_field(table1: ArmModel, params: dict[str, object],
                                       field: str) -> None:
    with pytest.raises(ControllerError, match=field):
        make_controller("lai2011", table1, params)


def test_bad_models_and_states(table1: ArmModel) -> None:
    other = ArmModel(table1.params.with_changes(passive_joints=(3,)))
    with pytest.raises(ControllerError, match="passive_joints"):
        make_controller("lai2011", other)
    two = ArmModel(table1.params.with_changes(links=table1.params.links[:2],
                                              passive_joints=(2,), torque_limits=None))
    with pytest.raises(ControllerError, match="3-link"):
        make_controller("lai2011", two)
    with pytest.raises(ControllerError, match="unknown controller"):
        make_controller("nope", table1)
    ctrl = make_controller("lai2011", table1)
    with pytest.raises(ControllerError, match="finite"):
        ctrl.compute(0.0, np.array([np.nan, 0, 0]), np.zeros(3))
    with pytest.raises(ControllerError, match="finite"):
        ctrl.compute(0.0, np.zeros(3), np.array([0, np.inf, 0]))
    with pytest.raises(ControllerError, match="3 numbers"):
        ctrl.compute(0.0, np.zeros(4), np.zeros(3))
