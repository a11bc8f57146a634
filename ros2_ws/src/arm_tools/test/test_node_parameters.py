"""Issue 21 item 1: a parameter override that names no declared parameter is refused.

In-process against real rclpy: which overrides ``received_overrides`` sees (``-p``, a
``--params-file`` section for the node and for ``/**``, another node's section is not seen),
and that ``refuse_unknown_overrides`` names the nearest declared name. Then every node of the
graph (and the composed container) as a process: a misspelled ``-p`` or params-file name
ends it with exit code 2 and an error naming the name, the nearest one and the table.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import rclpy
import yaml
from arm_tools.launch import node_command
from arm_tools.node_parameters import (
    declare_parameters,
    received_overrides,
    refuse_unknown_overrides,
)
from arm_tools.parameter_specs import POSITIVE, ParameterSpec, ParameterSpecError
from rclpy.context import Context
from rclpy.node import Node

pytestmark = pytest.mark.ros

TABLE = (ParameterSpec("rate_hz", 1000.0, "double", POSITIVE, "rate (Hz)"),
         ParameterSpec("model", "lai2011_table1", "string", None, "preset"))


def _node(args: list[str]) -> tuple[Node, Context]:
    context = Context()
    rclpy.init(args=["prog", "--ros-args", *args], context=context)
    return Node("probe_node", context=context), context


def _close(node: Node, context: Context) -> None:
    node.destroy_node()
    context.try_shutdown()


def test_received_overrides_are_the_nodes_own(tmp_path: Path) -> None:
    params = tmp_path / "p.yaml"
    params.write_text(yaml.safe_dump({
        "probe_node": {"ros__parameters": {"from_file": 1, "nested": {"name": 2.0}}},
        "/**": {"ros__parameters": {"everyone": True}},
        "other_node": {"ros__parameters": {"not_mine": 3}}}))
    node, context = _node(["-p", "rate:=500.0", "--params-file", str(params)])
    try:
        assert received_overrides(node) == ["everyone", "from_file", "nested.name", "rate"]
    finally:
        _close(node, context)


def test_a_misspelled_override_is_refused_with_the_nearest_name() -> None:
    node, context = _node(["-p", "rate:=500.0", "-p", "model:=lai2011_table2"])
    try:
        values = declare_parameters(node, TABLE)
        assert values == {"rate_hz": 1000.0, "model": "lai2011_table2"}   # rate is not rate_hz
        with pytest.raises(ParameterSpecError) as caught:
            refuse_unknown_overrides(node, "the test's TABLE")
        text = str(caught.value)
        assert "unknown parameter 'rate' for probe_node; did you mean 'rate_hz'?" in text
        assert "the test's TABLE" in text
        refuse_unknown_overrides(node, "TABLE", known_elsewhere=lambda name: name == "rate")
    finally:
        _close(node, context)


def test_declared_values_are_checked_against_the_table() -> None:
    node, context = _node(["-p", "rate_hz:=-1.0"])
    try:
        with pytest.raises(ParameterSpecError, match=r"parameter rate_hz must be a number > 0"):
            declare_parameters(node, TABLE)
    finally:
        _close(node, context)


NODES = [("arm_sim", "sim_node", "rate", "rate_hz", "arm_sim/parameters.py"),
         ("arm_controller", "swingup", "controler", "controller",
          "arm_controller/swingup_parameters.py"),
         ("arm_analysis", "controllability_server", "max_link", "max_links",
          "arm_analysis/server_parameters.py"),
         ("arm_bringup", "graph_recorder", "hold", "hold_s",
          "arm_bringup/recorder_parameters.py")]


def _refused(result: subprocess.CompletedProcess[str], name: str, near: str, table: str,
             ) -> None:
    text = result.stdout + result.stderr
    assert result.returncode == 2, text
    assert f"unknown parameter {name!r}" in text and f"did you mean {near!r}?" in text, text
    assert table in text and "Traceback" not in text, text


@pytest.mark.parametrize("package, executable, name, near, table", NODES)
def test_every_node_refuses_a_misspelled_dash_p(ros_env: dict[str, str], tmp_path: Path,
                                               package: str, executable: str, name: str,
                                               near: str, table: str) -> None:
    args = ["--ros-args", "-p", f"{name}:=1.0"]
    if executable == "graph_recorder":
        args += ["-p", f"output:={tmp_path / 'bag'}"]
    result = subprocess.run(node_command(package, executable, args), env=ros_env,
                            capture_output=True, text=True, timeout=120)
    _refused(result, name, near, table)
    assert not (tmp_path / "bag").exists()     # refused before anything was made


def test_swingup_refuses_a_misspelled_controller_parameter(ros_env: dict[str, str]) -> None:
    """``lai2011.eta`` (a typo of eta1/eta2) is refused; another controller's real
    parameter is known (the graph file sets lai2011.* while torque_limited runs)."""
    result = subprocess.run(node_command("arm_controller", "swingup", [
        "--ros-args", "-p", "controller:=lai2011", "-p", "lai2011.eta:=0.58"]),
        env=ros_env, capture_output=True, text=True, timeout=120)
    assert result.returncode == 2, result.stdout + result.stderr
    assert "unknown parameter 'lai2011.eta'" in result.stderr
    assert "did you mean 'lai2011.eta" in result.stderr


def test_a_params_file_typo_is_refused_by_the_node_and_the_container(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    params = tmp_path / "typo.yaml"
    params.write_text(yaml.safe_dump({"sim_node": {"ros__parameters": {"rate": 500.0}}}))
    alone = subprocess.run(node_command("arm_sim", "sim_node", ["--ros-args", "--params-file",
                                                               str(params)]),
                           env=ros_env, capture_output=True, text=True, timeout=120)
    _refused(alone, "rate", "rate_hz", "arm_sim/parameters.py")
    params.write_text(yaml.safe_dump({
        "graph_recorder": {"ros__parameters": {"output": str(tmp_path / "bag")}},
        "swingup": {"ros__parameters": {"contoller": "lai2011"}}}))
    composed = subprocess.run(node_command("arm_bringup", "graph_container", [
        "swingup", "--ros-args", "--params-file", str(params)]),
        env=ros_env, capture_output=True, text=True, timeout=180)
    _refused(composed, "contoller", "controller", "arm_controller/swingup_parameters.py")
