"""Queries from the network (arm_analysis.remote, arm_analysis.worker): a peer's model name never
opens a file outside the presets and models_dir, no error quotes a file, limits are enforced."""

from __future__ import annotations

import os
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from arm_analysis.answer import answer_query
from arm_analysis.remote import (
    InvalidModelError,
    LimitError,
    Limits,
    UnknownModelError,
    known_models,
    load_model,
    prepare_query,
    resolve_model,
)
from arm_analysis.worker import BudgetExceededError, QueryWorker
from arm_model import ArmParameters
from arm_model.parameters import Link
from arm_model.presets import preset_names, preset_path

SECRET = 's3cr3t-abc'
PROBES = ["/etc/passwd", "../etc/passwd", "../../../../etc/passwd", "/proc/self/environ",
          "..", "a/b", "secret/../mine", "mine.yaml/..", "", " mine", "mine\n", "x" * 5000]


def chain(n: int, passive: tuple[int, ...]) -> dict[str, object]:
    links = tuple(Link(1.0, 0.5, 0.25, 0.02) for _ in range(n))
    return ArmParameters(links, passive, 9.8, name=f"chain{n}").to_mapping()


@pytest.fixture
def models_dir(tmp_path: Path) -> Path:
    root = tmp_path / "models"
    root.mkdir()
    (root / "mine.yaml").write_text(preset_path("lai2011_table1").read_text()
                                    .replace("name: lai2011_table1", "name: mine"))
    (root / "five.yaml").write_text(yaml.safe_dump(chain(5, (2,))))
    (root / "slow4.yaml").write_text(yaml.safe_dump(chain(4, (2, 3))))
    # Not YAML (the scanner's message would quote the line), YAML but no model, and a model
    # whose field error would echo the value.
    (root / "secret.yaml").write_text(f'token: "{SECRET}\n')
    (root / "secret2.yaml").write_text(f'token: "{SECRET}"\n')
    (root / "secret3.yaml").write_text(
        f"links:\n  - {{mass: {SECRET}, length: 1, com: 0.5, inertia: 0.1}}\n"
        "passive_joints: [1]\n")
    (root / "big.yaml").write_text("# " + "x" * 70_000 + "\n")
    outside = tmp_path / "outside.yaml"
    outside.write_text(preset_path("lai2011_table1").read_text())
    (root / "escape.yaml").symlink_to(outside)        # a symlink out of models_dir
    (root / "alias.yaml").symlink_to(root / "mine.yaml")   # a symlink inside is fine
    return root


@pytest.mark.parametrize("probe", PROBES)
def test_every_non_catalog_name_gets_the_same_unknown_model_error(models_dir: Path,
                                                                  probe: str) -> None:
    with pytest.raises(UnknownModelError) as caught:
        load_model(probe, models_dir)
    message = str(caught.value)
    assert message.startswith("unknown model ") and "; known: [" in message
    known = message.split("; known: ", 1)[1]
    assert known == str(known_models(models_dir))
    assert "root:" not in message and "PATH=" not in message
    assert len(message) < 400          # a 5000-character name is not echoed whole


def test_symlink_out_of_models_dir_is_unknown_and_not_listed(models_dir: Path) -> None:
    with pytest.raises(UnknownModelError):
        resolve_model("escape", models_dir)
    assert "escape" not in known_models(models_dir)
    assert resolve_model("alias", models_dir) == (models_dir / "mine.yaml").resolve()


def test_known_models_are_presets_then_models_dir(models_dir: Path) -> None:
    known = known_models(models_dir)
    assert known[: len(preset_names())] == preset_names()
    assert {"mine", "five", "secret", "alias"} <= set(known)
    assert known_models("") == preset_names()        # no models_dir: presets only
    with pytest.raises(UnknownModelError):
        load_model("mine", "")


@pytest.mark.parametrize("name", ["secret", "secret2", "secret3", "big"])
def test_a_bad_models_dir_file_is_reported_without_its_content(models_dir: Path,
                                                               name: str) -> None:
    with pytest.raises(InvalidModelError) as caught:
        load_model(name, models_dir)
    assert SECRET not in str(caught.value) and "token" not in str(caught.value)
    assert caught.value.__suppress_context__     # no traceback shows the parser message


def test_a_models_dir_model_answers_like_the_preset_it_copies(models_dir: Path) -> None:
    params = load_model("mine", models_dir)
    query = prepare_query("mine", params, Limits(), [], True, [], [])
    ours = answer_query(**query.arguments()).to_response_fields()
    preset = answer_query("lai2011_table1", None, True, [], []).to_response_fields()
    assert ours["success"] and ours["stlc_verdict"] == preset["stlc_verdict"] == "stlc"
    for key in ("linear_rank", "accessibility_rank", "condition_number"):
        assert ours[key] == preset[key], key


def test_max_links_rejects_a_larger_model_and_names_the_limit(models_dir: Path) -> None:
    params = load_model("five", models_dir)
    with pytest.raises(LimitError) as caught:
        prepare_query("five", params, Limits(max_links=4), [], True, [], [])
    assert caught.value.limit == "max_links" and caught.value.value == 4
    assert str(caught.value).startswith("max_links:") and "max_links = 4" in str(caught.value)
    assert "5 links" in str(caught.value)
    prepare_query("five", params, Limits(max_links=5), [], True, [], [])


@pytest.mark.parametrize("length", [1, 2, 4, 5, 7, 100_000])
def test_configuration_of_the_wrong_length_is_rejected(length: int) -> None:
    params = load_model("lai2011_table1", "")
    with pytest.raises(LimitError) as caught:
        prepare_query("lai2011_table1", params, Limits(), [], True, [0.0] * length, [])
    message = str(caught.value)
    assert caught.value.limit == "configuration"
    assert message.startswith(f"configuration: {length} values") and "0 (upright" in message
    assert "3 (angles, rad)" in message and "6 (angles and velocities)" in message


def test_passive_joints_and_tests_lists_are_bounded() -> None:
    params = load_model("lai2011_table1", "")
    with pytest.raises(LimitError, match=r"passive_joints: 300 entries.* 0 .* to 2"):
        prepare_query("lai2011_table1", params, Limits(), [1] * 300, True, [], [])
    with pytest.raises(LimitError, match=r"tests: 1000 entries; at most 3"):
        prepare_query("lai2011_table1", params, Limits(), [], True, [], ["linear"] * 1000)
    with pytest.raises(ValueError, match=r"tests: unknown test\(s\) \['x{64}\.\.\.'\]"):
        prepare_query("lai2011_table1", params, Limits(), [], True, [], ["x" * 10_000])


@pytest.mark.parametrize("kwargs, field", [
    ({"max_links": 1}, "max_links"), ({"max_links": 11}, "max_links"),
    ({"max_links": True}, "max_links"), ({"symbolic_budget_s": 0.0}, "symbolic_budget_s"),
    ({"symbolic_budget_s": float("nan")}, "symbolic_budget_s"),
    ({"symbolic_budget_s": 1e9}, "symbolic_budget_s")])
def test_limits_reject_out_of_range_values(kwargs: dict[str, float], field: str) -> None:
    with pytest.raises(ValueError, match=rf"^{field} must be .* in \["):
        Limits(**kwargs)  # type: ignore[arg-type]


@pytest.fixture
def worker() -> Iterator[QueryWorker]:
    w = QueryWorker()
    try:
        yield w
    finally:
        w.close()


def test_worker_stops_an_analysis_over_budget_and_serves_on(models_dir: Path,
                                                            worker: QueryWorker) -> None:
    # 4 links with 2 passive joints: ~17 s of cold symbolic work on this machine.
    slow = prepare_query("slow4", load_model("slow4", models_dir), Limits(), [], True, [], [])
    quick = prepare_query("mine", load_model("mine", models_dir), Limits(), [], True, [],
                          ["linear"])
    assert worker.answer(quick, 30.0)["success"]          # started and warm
    pid = worker._proc.pid if worker._proc is not None else -1
    start = time.monotonic()
    with pytest.raises(BudgetExceededError) as caught:
        worker.answer(slow, 1.0)
    elapsed = time.monotonic() - start
    assert 1.0 <= elapsed < 2.0, elapsed
    assert caught.value.limit == "symbolic_budget_s" and caught.value.value == 1.0
    assert str(caught.value).startswith("symbolic_budget_s:") and "budget of 1 s" in str(
        caught.value)
    with pytest.raises(ProcessLookupError):   # the child that overran is gone
        for _ in range(50):
            os.kill(pid, 0)
            time.sleep(0.1)
    fields = worker.answer(quick, 30.0)                   # a fresh child answers
    assert fields["success"] and fields["linear_rank"] == 6 and worker.restarts == 1


def test_worker_answers_errors_as_fields(worker: QueryWorker) -> None:
    query = prepare_query("lai2011_table1", load_model("lai2011_table1", ""), Limits(),
                          [], True, [0.3, 0.2, 0.1], ["stlc"])
    fields = worker.answer(query, 30.0)
    assert fields["success"] is False and "equilibria" in fields["message"]
