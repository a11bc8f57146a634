"""answer_query / report fields (Controllability.srv) and the armctl analyze verbs."""

import json
import re
from pathlib import Path

import numpy as np
import pytest
from arm_analysis.answer import answer_query, error_response_fields
from arm_analysis.errors import NotAnEquilibriumError, QueryError
from arm_tools.cli import main as armctl

SRV = Path(__file__).resolve().parents[2] / "arm_interfaces" / "srv" / "Controllability.srv"


def srv_response_fields() -> list[str]:
    response = SRV.read_text().split("---", 1)[1]
    return [re.split(r"\s+", line.split("#")[0].strip())[1]
            for line in response.splitlines() if line.split("#")[0].strip()]


def test_response_fields_are_the_srv_fields() -> None:
    report = answer_query("chen2007_table1", [3], False, [0.0, 0.5, 0.7])
    fields = report.to_response_fields()
    assert list(fields) == srv_response_fields()
    assert fields["state_dimension"] == 6 and fields["linear_rank"] == 4
    assert fields["stlc_verdict"] == "stlc" and fields["accessibility_rank"] == 6
    assert fields["vibration_min_singular_value"] > 0
    assert len(fields["modal_reachability"]) == 1
    details = json.loads(fields["details_json"])
    assert details["tests_run"] == ["linear", "stlc", "vibration"]
    assert list(error_response_fields(QueryError("x"))) == srv_response_fields()


def test_all_that_apply_skips_equilibrium_tests_off_equilibrium() -> None:
    report = answer_query("lai2011_table1", None, True, [0.3, 0.2, 0.1])
    assert report.tests_run == ()
    assert set(report.skipped) == {"linear", "stlc", "vibration"}
    assert report.to_response_fields()["stlc_verdict"] == ""


def test_explicit_equilibrium_test_off_equilibrium_is_an_error() -> None:
    with pytest.raises(NotAnEquilibriumError):
        answer_query("lai2011_table1", None, True, [0.3, 0.2, 0.1], ["linear"])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"passive_joints": [4]}, "passive_joints"),
    ({"passive_joints": [1, 2, 3]}, "passive_joints"),
    ({"configuration": [0.0, np.nan, 0.0]}, "finite"),
    ({"configuration": [0.0, 0.1]}, "configuration must hold"),
    ({"tests": ["lqr"]}, "unknown test"),
])
def test_bad_requests_name_the_field(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(QueryError, match=match):
        answer_query("chen2007_table1", **kwargs)  # type: ignore[arg-type]


def test_unknown_model_is_a_query_error() -> None:
    with pytest.raises(QueryError, match="model"):
        answer_query("no_such_preset")


def test_vibration_on_a_rigid_model_is_an_error() -> None:
    with pytest.raises(ValueError, match="flexible link"):
        answer_query("lai2011_table1", None, True, [], ["vibration"])


def test_armctl_analyze_json_and_errors(capsys: pytest.CaptureFixture[str]) -> None:
    assert armctl(["analyze", "stlc", "--passive", "1", "--no-gravity", "--q", "0", "0.5",
                   "0.7", "--json"]) == 0
    fields = json.loads(capsys.readouterr().out)
    assert list(fields) == srv_response_fields()
    assert fields["stlc_verdict"] == "not_stlc"
    assert armctl(["analyze", "controllability", "--preset", "lai2011_table1"]) == 0
    assert "rank 6/6" in capsys.readouterr().out
    assert armctl(["analyze", "vibration", "--passive", "4"]) == 2
    assert "passive_joints" in capsys.readouterr().err
    assert armctl(["analyze", "controllability", "--preset", "lai2011_table1",
                   "--q", "0.3", "0.2", "0.0"]) == 2


def test_armctl_analyze_map_writes_files(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    assert armctl(["analyze", "map", "--passive", "3", "--step", "30", "--what", "both",
                   "--out", str(tmp_path)]) == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert "chen2007_table1_passive3_vibration_min_sv.png" in names
    assert "chen2007_table1_passive3_stlc_form.npz" in names
    assert "minimum" in capsys.readouterr().out
