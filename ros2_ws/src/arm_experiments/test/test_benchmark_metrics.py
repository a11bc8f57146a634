"""Leaderboard metric functions against hand-computed values, and the batch's online sums."""

from __future__ import annotations

import math

import numpy as np
import pytest
from arm_controller.registry import make_batch_law, make_controller
from arm_experiments.benchmark import metrics
from arm_experiments.episode import EpisodeConfig, PlantOptions, simulate
from arm_experiments.sweep import simulate_batch
from arm_model import ArmModel

T = [0.0, 0.1, 0.2, 0.3]
U = [[1.0, -2.0], [3.0, 0.0], [-1.0, 1.0], [5.0, 5.0]]
Q_ACTIVE = [[0.0, 1.0], [0.1, 1.0], [0.3, 0.5], [0.2, 0.5]]
DQ = [[1.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 3.0], [9.0, 9.0, 9.0]]


def test_torque_metrics_by_hand() -> None:
    assert metrics.max_tau(U) == 5.0
    # (|1| + |-2| + |3| + |0| + |-1| + |1|) * 0.1; the last sample has no interval
    assert metrics.integrated_torque(T, U) == pytest.approx(0.8)
    assert metrics.torque_cost(T, U) == pytest.approx((5 + 9 + 2) * 0.1)
    # diffs of u1: 2, -4, 6 (population variance 152/9); of u2: 2, 1, 4 (14/9)
    assert metrics.torque_smoothness(U) == pytest.approx(math.sqrt(152 / 9)
                                                         + math.sqrt(14 / 9))
    # |0.1*1| + |0.2*3| + |-0.1*-1| + |0*-2| + |-0.5*0| + |0*1|
    assert metrics.energy(Q_ACTIVE, U) == pytest.approx(0.8)
    assert metrics.velocity_cost(T, DQ) == pytest.approx((1 + 4 + 9) * 0.1)


def test_swingup_time_is_the_start_of_the_last_stretch_up() -> None:
    lengths = [1.0, 1.0, 1.0]
    up, down = [0.0, 0.0, 0.0], [math.pi, 0.0, 0.0]
    assert metrics.swingup_time(T, [up, down, up, up], lengths) == pytest.approx(0.2)
    assert metrics.swingup_time(T, [up, up, up, down], lengths) == pytest.approx(0.3)
    assert metrics.swingup_time(T, [up] * 4, lengths) == 0.0
    # 0.9 of the reach: the tip at height 2 of 3 (< 2.7) is not up
    bent = [0.0, 0.0, math.pi / 2]
    assert metrics.tip_height([bent], lengths)[0] == pytest.approx(2.0)
    assert metrics.swingup_time(T, [up, up, up, bent], lengths) == pytest.approx(0.3)


def test_realai_score_v2() -> None:
    # every used criterion at tanh(pi c / norm) = 0.5: score 1 - 0.5
    half = {k: metrics.NORMS[k] * math.atanh(0.5) / math.pi for k in metrics.METRICS}
    assert metrics.realai_score(True, half) == pytest.approx(0.5)
    assert metrics.realai_score(False, half) == 0.0
    zero = dict.fromkeys(metrics.METRICS, 0.0)
    assert metrics.realai_score(True, zero) == 1.0
    # max_tau and integ_tau have weight 0 in v2: they do not change the score
    assert metrics.realai_score(True, {**zero, "max_tau": 1e9, "integ_tau": 1e9}) == 1.0


def test_batch_online_metrics_match_the_recorded_episode() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    config = EpisodeConfig(duration=2.0, dt=1e-3)
    x0 = (math.pi, 0.0, math.pi / 8, 0.0, 0.0, 0.0)
    params = {"policy": "latched"}
    plant = PlantOptions(torque_limits=(30.0, 40.0))
    episode = simulate(model, make_controller("lai2011", model, params, (30, 40)), x0, config,
                       plant)
    recorded = metrics.run_metrics(episode.t, np.concatenate([episode.q, episode.dq], axis=1),
                                   episode.commands, [k.length for k in model.params.links],
                                   [0, 2])
    law = make_batch_law("lai2011", model, 1, params, (30, 40))
    batch = simulate_batch(model, law, np.array([x0]), config, [plant], metrics=True)
    online = {"swingup_time": batch.swingup_time[0], "energy": batch.energy[0],
              "max_tau": float(np.max(batch.peak_effort[0])), "integ_tau": batch.integ_tau[0],
              "tau_cost": batch.tau_cost[0], "tau_smoothness": batch.tau_smoothness[0],
              "velocity_cost": batch.velocity_cost[0]}
    assert recorded["energy"] > 0 and recorded["tau_smoothness"] > 0
    for key in metrics.METRICS:
        assert online[key] == pytest.approx(recorded[key], rel=1e-6, abs=1e-9), key
