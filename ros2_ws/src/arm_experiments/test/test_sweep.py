"""Batch closed loop: equals single episodes; loop fallback; armctl sweep outputs."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import pytest
from arm_controller import registry
from arm_controller.interface import Controller, ControllerStatus, LoopBatchLaw
from arm_controller.registry import make_batch_law, make_controller, register_controller
from arm_experiments.episode import EpisodeConfig, PlantOptions, simulate
from arm_experiments.sweep import SweepGrid, simulate_batch
from arm_model import ArmModel
from arm_tools.cli import main as armctl

STARTS = np.array([
    [0.05, -0.05, 0.03, 0.0, 0.0, 0.0],       # LQR catch
    [math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0],  # the paper's x0 (posture only)
    [math.pi - 0.3, 0.0, 0.0, 0.0, 0.0, 0.0],  # starts in Sigma12: pumping
    [0.08, -0.1, 0.12, 0.1, 0.0, -0.1],       # balance, then dropped by the energy band
])


class Damper(Controller):
    """A controller with no batch law: tau = -gain dq on the active joints."""

    defaults: ClassVar[Mapping[str, Any]] = {"gain": 2.0}

    def compute(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        self._mode = "balance" if abs(q[0]) < 0.5 else "swing"
        return self.saturate(-self.params["gain"] * dq[self.model.active_index])

    def status(self) -> ControllerStatus:
        return ControllerStatus(self.name, self._mode, saturated=(False, False))


@pytest.fixture(scope="module")
def table1() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


@pytest.fixture
def damper() -> Iterator[str]:
    """Register the test controller for one test only (the registry is process-global)."""
    register_controller("test_damper")(Damper)
    yield "test_damper"
    registry._REGISTRY.pop("test_damper", None)


@pytest.mark.parametrize("policy", ["paper", "latched"])
@pytest.mark.parametrize("limits", [None, (30.0, 40.0)])
def test_batch_equals_single_episodes(table1: ArmModel, policy: str,
                                      limits: tuple[float, float] | None) -> None:
    config = EpisodeConfig(duration=1.5)
    plant = PlantOptions(torque_limits=limits)
    law = make_batch_law("lai2011", table1, len(STARTS), {"policy": policy}, limits)
    batch = simulate_batch(table1, law, STARTS, config, plant)
    assert batch.vectorized
    for i, x0 in enumerate(STARTS):
        ctrl = make_controller("lai2011", table1, {"policy": policy}, limits)
        single = simulate(table1, ctrl, x0, config, plant)
        final = np.concatenate([np.pi - np.mod(np.pi - single.q[-1], 2 * np.pi), single.dq[-1]])
        np.testing.assert_allclose(batch.final_state[i], final, atol=1e-8)
        np.testing.assert_allclose(batch.peak_effort[i],
                                   np.abs(single.effort[:, [0, 2]]).max(axis=0), atol=1e-8)
        assert batch.transition_count[i] == len(ctrl.transitions)
        assert batch.final_mode[i] == ctrl.status().mode
        entered = [t.time for t in ctrl.transitions if t.to_mode == "balance"]
        assert (batch.first_balance[i] == entered[0]) if entered else np.isnan(
            batch.first_balance[i])


def test_loop_fallback_for_controllers_without_batch_law(table1: ArmModel,
                                                         damper: str) -> None:
    law = make_batch_law(damper, table1, 3)
    assert isinstance(law, LoopBatchLaw)
    x0 = STARTS[:3]
    result = simulate_batch(table1, law, x0, EpisodeConfig(duration=0.3))
    assert not result.vectorized
    for i in range(3):
        single = simulate(table1, make_controller(damper, table1), x0[i],
                          EpisodeConfig(duration=0.3))
        np.testing.assert_allclose(result.final_state[i, 3:], single.dq[-1], atol=1e-10)


def test_grid_covers_circle_and_hanging_rest() -> None:
    grid = SweepGrid(("q1", "q3"), (4, 6))
    states = grid.states()
    assert states.shape == (24, 6)
    hanging = np.isclose(np.cos(states[:, 0]), -1) & np.isclose(states[:, 2], 0)
    assert hanging.sum() == 1
    assert np.all(states[:, 3:] == 0) and np.all(states[:, 1] == 0)


def test_sweep_cli_outputs(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    code = armctl(["sweep", "--points", "4", "--duration", "0.5", "--no-progress",
                   "--torque-limit", "30,40", "--out", str(out)])
    assert code == 0
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert len(rows) == 16
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["count"] == 16
    assert summary["success_rate"] == pytest.approx(
        sum(int(r["balanced"]) for r in rows) / 16)
    assert all(float(r["peak_tau_0"]) <= 30 + 1e-9 for r in rows)
    # the hanging rest cannot be balanced in 0.5 s
    hanging = [r for r in rows if abs(abs(float(r["q1_0"])) - math.pi) < 1e-6
               and abs(float(r["q3_0"])) < 1e-9]
    assert len(hanging) == 1 and hanging[0]["balanced"] == "0"
    assert (out / "success_map.png").stat().st_size > 5_000


def test_sweep_cli_bad_grid_exit_code_2(tmp_path: Path) -> None:
    assert armctl(["sweep", "--grid", "q1,q9", "--out", str(tmp_path)]) == 2
    assert armctl(["sweep", "--points", "0", "--out", str(tmp_path)]) == 2
