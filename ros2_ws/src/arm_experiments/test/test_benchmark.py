"""Robustness benchmark: category axes, scoring, the hold criterion, reproducibility, CLI."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from arm_controller.registry import make_batch_law
from arm_experiments.benchmark.categories import (
    CATEGORIES,
    BenchmarkSpec,
    all_cases,
    category_fraction,
    pulses,
)
from arm_experiments.benchmark.leaderboard import entries, nominal
from arm_experiments.benchmark.robustness import X0, run_robustness, write_csv
from arm_experiments.episode import EpisodeConfig, EpisodeError, PlantOptions
from arm_experiments.sweep import simulate_batch
from arm_model import ArmModel

LIMITS = (30.0, 40.0)


@pytest.fixture(scope="module")
def model() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


def test_full_axes(model: ArmModel) -> None:
    spec = BenchmarkSpec()
    cases = all_cases(model, PlantOptions(torque_limits=LIMITS), spec, control_dt=1e-3)
    by = {c: [k for k in cases if k.category == c] for c in CATEGORIES}
    # 12 link parameters x 21 factors, plus damping and Coulomb per joint x 21 values
    assert len(by["model"]) == 18 * 21
    mass2 = [c for c in by["model"] if c.axis == "links.2.mass"]
    assert [c.value for c in mass2][::10] == pytest.approx([0.75, 1.0, 1.25])
    assert dict(mass2[0].plant.settings)["links.2.mass"] == pytest.approx(0.75 * 5.686)
    coulomb3 = [c for c in by["model"] if c.axis == "coulomb.3"]
    assert coulomb3[-1].plant.coulomb == (0.0, 0.0, 1.0)
    assert max((c.plant.damping or (0, 0, 0))[1] for c in by["model"]
               if c.axis == "damping.2") == 0.5
    # noise: 21 sigmas x 5 repetitions, each run its own seed
    vel = by["velocity_noise"]
    assert len(vel) == 21 * 5 and len({c.plant.seed for c in vel}) == len(vel)
    assert max(c.plant.noise_velocity for c in vel) == 0.5
    assert all(c.plant.noise_position == 0 for c in vel)
    assert max(c.plant.torque_noise for c in by["torque_noise"]) == pytest.approx(1.1)
    lags = [c.plant.motor_lag for c in by["motor_lag"]]
    assert (len(lags), lags[0], lags[-1]) == (21, 0.1, 2.0)
    delays = [c.plant.delay_steps for c in by["delay"]]
    assert delays == list(range(0, 41, 2))          # 0..40 ms at 1 kHz control
    assert len(by["perturbation"]) == 50
    # every run keeps the benchmark's torque limits
    assert all(c.plant.torque_limits == LIMITS for c in cases)


def test_perturbation_pulses(model: ArmModel) -> None:
    spec = BenchmarkSpec()
    first = pulses(spec, 0, model.n)
    assert first == pulses(spec, 0, model.n)          # seeded
    assert first != pulses(spec, 1, model.n)
    assert len(first) == 3 * 3
    for joint in (1, 2, 3):
        centres = sorted(p[1] for p in first if p[0] == joint)
        assert len(centres) == 3 and np.min(np.diff(centres)) >= spec.pulse_min_gap
        assert all(1.0 <= c <= spec.duration - 1.0 for c in centres)
    assert all(0.01 <= p[2] <= 0.05 and 0.5 <= abs(p[3]) <= 5.0 for p in first)


def test_category_fraction_rules() -> None:
    # a noise value succeeds when more than half of its repetitions do
    values = [0.0, 0.0, 0.0, 0.5, 0.5, 0.5]
    oks = [True, True, False, True, False, False]
    assert category_fraction("velocity_noise", values, oks) == 0.5
    assert category_fraction("delay", values, oks) == pytest.approx(0.5)
    assert category_fraction("motor_lag", [1, 2, 3, 4], [True, False, False, False]) == 0.25


def test_bad_spec_names_the_field(model: ArmModel) -> None:
    with pytest.raises(EpisodeError, match="steps"):
        all_cases(model, PlantOptions(), replace(BenchmarkSpec(), steps=1), 1e-3)
    with pytest.raises(EpisodeError, match="hold"):
        all_cases(model, PlantOptions(), replace(BenchmarkSpec(), hold=30.0), 1e-3)
    with pytest.raises(EpisodeError, match="categories"):
        all_cases(model, PlantOptions(), BenchmarkSpec(), 1e-3, ("model", "wind"))


def test_hold_requires_balance_over_the_whole_window(model: ArmModel) -> None:
    # torque_limited catches the arm at about 9.2 s from x0: balanced over the last 2 s of an
    # 11.5 s run, but not over its last 3 s
    config = EpisodeConfig(duration=11.5, dt=1e-3)
    runs = {}
    for hold in (2.0, 3.0):
        law = make_batch_law("torque_limited", model, 1, {}, LIMITS)
        runs[hold] = simulate_batch(model, law, np.array([X0]), config,
                                    [PlantOptions(torque_limits=LIMITS)], hold=hold)
    assert runs[2.0].balanced[0] and runs[3.0].balanced[0]
    assert runs[2.0].held_balanced[0]
    assert not runs[3.0].held_balanced[0]
    assert 8.5 - 1e-9 <= runs[2.0].time_to_balance[0] <= 9.5


def _tiny() -> BenchmarkSpec:
    return BenchmarkSpec(steps=2, noise_repetitions=2, perturbations=2, duration=0.5, hold=0.1,
                         velocity_noise_max=0.3, torque_noise_max=2.0, pulse_min_gap=0.1)


def test_reproducible_and_independent_of_chunking(model: ArmModel, tmp_path: Path) -> None:
    spec = _tiny()
    texts: list[str] = []
    for chunk_size in (128, 128, 5):
        result = run_robustness(model, "torque_limited", {}, LIMITS, spec,
                                chunk_size=chunk_size, progress=False)
        path = tmp_path / f"runs_{len(texts)}.csv"
        write_csv(path, result.rows)
        texts.append(path.read_text())
    assert texts[0] == texts[1] == texts[2]
    rows = result.rows
    assert len(rows) == 18 * 2 + 2 * 2 * 2 + 2 + 2 + 2
    # the noise repetitions are different sample paths (their own seeds)
    noisy = [r for r in rows if r["category"] == "torque_noise" and r["value"] > 0]
    assert noisy[0]["tau_smoothness"] != noisy[1]["tau_smoothness"]
    # another benchmark seed gives other noise
    other = run_robustness(model, "torque_limited", {}, LIMITS,
                           replace(spec, seed=1), progress=False)
    path = tmp_path / "other.csv"
    write_csv(path, other.rows)
    assert path.read_text() != texts[0]


def test_leaderboard_entries_and_nominal(model: ArmModel) -> None:
    labels = [(e.label, e.controller, e.params.get("policy")) for e in
              entries(["lai2011", "torque_limited"])]
    assert labels == [("lai2011 (printed)", "lai2011", "paper"),
                      ("lai2011 (latched)", "lai2011", "latched"),
                      ("torque_limited", "torque_limited", None)]
    spec = replace(BenchmarkSpec(), duration=12.0)
    row = nominal(model, entries(["torque_limited"])[0], LIMITS, spec)
    assert row["success"] and 8.0 < row["swingup_time"] < 10.0
    assert 0.0 < row["score"] < 1.0
    assert row["max_tau"] <= 40.0 + 1e-9


def test_quick_cli_end_to_end(tmp_path: Path) -> None:
    out = tmp_path / "bench"
    env = dict(os.environ)
    done = subprocess.run(
        [sys.executable, "-m", "arm_tools.cli", "benchmark", "robustness", "--controller",
         "torque_limited", "--quick", "--torque-limit", "30,40", "--out", str(out),
         "--no-progress"], capture_output=True, text=True, timeout=900, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    for name in ("robustness.md", "runs.csv", "robustness.json",
                 *(f"{c}.png" for c in CATEGORIES)):
        assert (out / name).is_file(), name
    summary = json.loads((out / "robustness.json").read_text())
    fractions = summary["fractions"]
    assert set(fractions) == set(CATEGORIES)
    assert all(0.0 <= v <= 1.0 for v in fractions.values())
    assert summary["score"] == pytest.approx(np.mean(list(fractions.values())))
    assert summary["runs"] == len((out / "runs.csv").read_text().splitlines()) - 1
    # the nominal values of each axis succeed (the controller balances the nominal arm)
    assert fractions["torque_noise"] > 0 and not math.isnan(summary["score"])
    assert "overall score" in (out / "robustness.md").read_text()


def test_cli_bad_values_exit_2(tmp_path: Path) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "arm_tools.cli", "benchmark", "robustness", "--controller",
         "torque_limited", "--torque-limit", "30", "--quick", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300)
    assert done.returncode == 2 and "--torque-limit" in done.stderr


def test_dask_executor_gives_the_local_csv(model: ArmModel, tmp_path: Path) -> None:
    spec = replace(_tiny(), duration=0.3, hold=0.05)
    texts = []
    for executor in ("local", "dask"):
        result = run_robustness(model, "torque_limited", {}, LIMITS, spec, chunk_size=20,
                                executor=executor, workers=2 if executor == "dask" else None,
                                progress=False)
        path = tmp_path / f"{executor}.csv"
        write_csv(path, result.rows)
        texts.append(path.read_text())
    assert texts[0] == texts[1]
    assert len(texts[0].splitlines()) == 1 + 50
