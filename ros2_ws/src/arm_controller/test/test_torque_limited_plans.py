"""Stored torque_limited plans: shipped, cached under $XDG_CACHE_HOME, validated on load."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from arm_controller import torque_limited as tl
from arm_controller.errors import ControllerError
from arm_controller.registry import make_controller
from arm_controller.torque_limited import design, law
from arm_controller.torque_limited import store as plans
from arm_controller.torque_limited.collocation import collocate
from arm_experiments import plan_cli
from arm_model import ArmModel

LIMITS = (30.0, 40.0)



def _torque_limited(model: ArmModel, params: dict | None,
                    limits: tuple[float, float]) -> tl.TorqueLimitedController:
    ctrl = make_controller("torque_limited", model, params, limits)
    assert isinstance(ctrl, tl.TorqueLimitedController)
    return ctrl

@pytest.fixture
def model() -> ArmModel:
    return ArmModel.from_preset("lai2011_table1")


@pytest.fixture
def no_planning(monkeypatch: pytest.MonkeyPatch) -> None:
    """Fail if anything tries to plan (the point of a stored plan)."""
    def refuse(*_: object) -> None:
        raise AssertionError("planned although a stored plan should have been used")

    monkeypatch.setattr(design, "design_plan", refuse)
    monkeypatch.setattr(law, "_LAW_PLANS", {})


def test_cache_dir_follows_xdg(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert plans.cache_dir() == tmp_path / "arm_controller" / "plans"
    monkeypatch.setenv("XDG_CACHE_HOME", "")
    assert plans.cache_dir() == Path.home() / ".cache" / "arm_controller" / "plans"


def test_graph_case_is_shipped_and_flies_without_planning(
        model: ArmModel, no_planning: None, monkeypatch: pytest.MonkeyPatch,
        tmp_path: Path) -> None:
    """The swingup node's case (Table 1, 30 / 40 N m, defaults) comes from the package data:
    no planning, and the episode from the paper's x0 balances within 25 s."""
    from arm_experiments.episode import EpisodeConfig, PlantOptions, simulate

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))       # empty cache
    ctrl = _torque_limited(model, None, LIMITS)
    assert ctrl.law_plan.plan_file is not None
    assert ctrl.law_plan.plan_file.parent == plans.SHIPPED_DIR
    result = simulate(model, ctrl, [math.pi, 0, math.pi / 8, 0, 0, 0],
                      EpisodeConfig(duration=12.0), PlantOptions(torque_limits=LIMITS))
    assert ctrl.status().mode == "balance"
    assert result.transitions[-1].to_mode == "balance" and result.transitions[-1].time < 25
    assert np.abs(result.commands).max(axis=0).tolist() <= [30.0, 40.0]


def test_every_shipped_plan_is_valid_and_reports_its_motion() -> None:
    rows = [r for r in plans.listing() if r["where"] == "shipped"]
    assert {r["model"] for r in rows} >= {"lai2011_table1", "lai2011_table2"}
    for row in rows:
        assert row["version"] == plans.PLANNER_VERSION
        if row["model"] == "lai2011_table1":      # the default max_rate = 20 rad/s
            assert max(row["peak_abs_dq"]) <= 20.0
            assert max(abs(v) for v in row["turns_net"]) <= 1.0      # each link <= 1 turn
        assert len(row["peak_abs_dq"]) == 3 and len(row["turns_net"]) == 3
        path = Path(row["file"])
        key = path.stem.removeprefix("plan-")
        assert plans.load(path, key, ArmModel.from_preset(row["model"])) is not None


def test_tampered_or_foreign_plans_are_rejected(model: ArmModel, tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    shipped = next(p for p in plans.SHIPPED_DIR.glob("plan-*.npz")
                   if json.loads(str(np.load(p)["meta"]))["model"] == "lai2011_table1")
    key = shipped.stem.removeprefix("plan-")
    # Another model (friction changed): its dynamics do not reproduce the reference.
    other = ArmModel(model.params.with_changes(friction=(0.5, 0.5, 0.5)))
    assert plans.load(shipped, key, other) is None
    assert "not reproduced" in capsys.readouterr().err
    # A wrong key (another parameter set) is not this plan.
    assert plans.load(shipped, "0" * 20, model) is None
    # A tampered reference.
    with np.load(shipped) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["x"] = arrays["x"].copy()
    arrays["x"][100, 1] += 1e-3
    bad = tmp_path / shipped.name
    np.savez_compressed(bad, **arrays)
    assert plans.load(bad, key, model) is None
    # A truncated file.
    bad.write_bytes(shipped.read_bytes()[:1000])
    assert plans.load(bad, key, model) is None


def test_stored_only_without_a_plan_names_the_fix(model: ArmModel, no_planning: None,
                                                  monkeypatch: pytest.MonkeyPatch,
                                                  tmp_path: Path) -> None:
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    with pytest.raises(ControllerError, match=r"plan_source=stored.*armctl plan --preset "
                                              r"lai2011_table1 --torque-limit 20,30"):
        make_controller("torque_limited", model, {"plan_source": "stored"}, (20.0, 30.0))
    with pytest.raises(ControllerError, match="plan_source"):
        make_controller("torque_limited", model, {"plan_source": "maybe"}, LIMITS)


def test_on_demand_plan_is_cached_and_reloaded(model: ArmModel,
                                               monkeypatch: pytest.MonkeyPatch,
                                               tmp_path: Path) -> None:
    """Not shipped (max_rate = inf, the faster unbounded planner): planned once, written to
    the cache, and a fresh law plan loads it without planning."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    shipped_copy = tmp_path / "shipped"
    shipped_copy.mkdir()
    monkeypatch.setattr(plans, "SHIPPED_DIR", shipped_copy)
    monkeypatch.setattr(law, "_LAW_PLANS", {})
    params = {"max_rate": float("inf")}
    first = _torque_limited(model, params, LIMITS).law_plan
    assert first.plan_file is not None
    assert first.plan_file.parent == plans.cache_dir() and first.plan_file.is_file()

    def refuse(*_: object) -> None:
        raise AssertionError("planned again")

    monkeypatch.setattr(design, "design_plan", refuse)
    monkeypatch.setattr(law, "_LAW_PLANS", {})
    second = _torque_limited(model, params, LIMITS).law_plan
    np.testing.assert_array_equal(second.stored.gains, first.stored.gains)
    np.testing.assert_array_equal(second.stored.x, first.stored.x)
    assert second.stored.roa == first.stored.roa
    shutil.rmtree(shipped_copy)


def test_plan_cli_lists_and_rejects_bad_limits(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    parser = argparse.ArgumentParser()
    plan_cli.register_plan(parser.add_subparsers())
    args = parser.parse_args(["plan", "--list"])
    assert args.func(args) == 0
    lines = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert any(r["where"] == "shipped" and r["model"] == "lai2011_table1" for r in lines)
    args = parser.parse_args(["plan", "--preset", "lai2011_table1", "--torque-limit", "30"])
    with pytest.raises(ControllerError, match="--torque-limit"):
        args.func(args)
    model = ArmModel.from_preset("lai2011_table1")
    assert plan_cli.parse_limits(None, model) == LIMITS
    assert plan_cli.parse_limits(None, ArmModel.from_preset("lai2011_table2")) is None


def test_planner_acceptance_flies_the_shipped_plan_but_not_under_tiny_limits(
        model: ArmModel) -> None:
    """The planner accepts a converged plan only if the whole controller flies it from the
    hanging rest into balance: the shipped Table 1 plan passes at 30 / 40 N m, not when the
    same plan must be flown within 3 / 4 N m."""
    plan = _torque_limited(model, None, LIMITS).law_plan
    flown = tl.TorqueLimitedController(model, None, LIMITS, law_plan=plan)
    assert design.accepts_plan(model, plan.stored, flown, np.array(LIMITS))
    weak = plan.with_limits([3.0, 4.0])
    flown_weak = tl.TorqueLimitedController(model, None, (3.0, 4.0), law_plan=weak)
    assert not design.accepts_plan(model, weak.stored, flown_weak, weak.limits)


def test_collocation_joint_velocity_bound_holds_at_every_knot(model: ArmModel) -> None:
    """max_rate: knot velocities are max_rate tanh(z), so |dq_i| <= max_rate by construction
    (a short move from the hanging rest to a displaced rest, with a tight bound)."""
    start = np.array([math.pi, 0.0, 0.0, 0.0, 0.0, 0.0])
    goal = np.array([math.pi + 0.3, -0.2, 0.1, 0.0, 0.0, 0.0])
    n = 20
    guess = start + np.linspace(0.0, 1.0, n + 1)[:, None] * (goal - start)
    knots, u, defect = collocate(model, start, goal, guess, np.zeros((n, 2)), 1.0,
                                 np.array([25.5, 34.0]), substeps=2, max_rate=0.8,
                                 weight_turn=1e-4, iterations=60)
    assert defect < 1e-3                    # the planner's acceptance tolerance
    assert np.abs(knots[:, 3:]).max() <= 0.8
    assert np.abs(u).max(axis=0).tolist() <= [25.5, 34.0]


def test_a_failed_search_is_remembered(model: ArmModel, monkeypatch: pytest.MonkeyPatch,
                                       tmp_path: Path) -> None:
    """No plan found: the next request with the same key fails at once, naming the cache
    file and --force; the listing shows it."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(law, "_LAW_PLANS", {})

    def no_plan(*_: object) -> None:
        raise ControllerError("torque_limited: no swing-up plan (test)")

    monkeypatch.setattr(design, "design_plan", no_plan)
    with pytest.raises(ControllerError, match=r"no swing-up plan \(test\)$"):
        make_controller("torque_limited", model, None, (20.0, 30.0))

    def refuse(*_: object) -> None:
        raise AssertionError("searched again")

    monkeypatch.setattr(design, "design_plan", refuse)
    with pytest.raises(ControllerError, match=r"remembered in .*noplan-.*--force"):
        make_controller("torque_limited", model, None, (20.0, 30.0))
    assert any(r.get("no_plan") for r in plans.listing())
