"""--ros-args, params files, names and remapping, QoS mapping (no DDS traffic)."""

from __future__ import annotations

from pathlib import Path

import pytest
from arm_tools.embedded import names
from arm_tools.embedded.arguments import (
    Remap,
    load_params_file,
    node_key_matches,
    parameter_overrides,
    parse_ros_args,
    remove_ros_args,
)
from arm_tools.embedded.parameters import Parameter, ParameterType
from arm_tools.embedded.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_from,
    qos_profile_sensor_data,
    qos_profile_system_default,
    to_dds_qos,
)
from arm_tools.errors import ParamsFileError, RosArgsError
from cyclonedds.qos import Policy


def test_parse_ros_args_sections() -> None:
    argv = [
        "node",
        "user",
        "--ros-args",
        "-p",
        "a:=1",
        "-r",
        "x:=y",
        "--",
        "more",
        "--ros-args",
        "--param",
        "b:=[1.0, 2.0]",
        "--log-level",
        "debug",
        "-r",
        "talker:__node:=t2",
        "-p",
        "c:=hello",
        "-p",
        "d:=true",
    ]
    args = parse_ros_args(argv)
    assert remove_ros_args(argv) == ["node", "user", "more"]
    assert [p for _, p in args.param_sources] == [
        (None, "a", 1),
        (None, "b", [1.0, 2.0]),
        (None, "c", "hello"),
        (None, "d", True),
    ]
    assert args.remaps == [Remap("x", "y"), Remap("__node", "t2", "talker")]
    assert args.log_levels == {"": "debug"}


@pytest.mark.parametrize(
    ("argv", "text"),
    [
        (["--ros-args", "-p"], "needs a value"),
        (["--ros-args", "-p", "novalue"], "expects 'name:=value'"),
        (["--ros-args", "--bogus"], "unknown --ros-args argument '--bogus'"),
        (["--ros-args", "-r", "a:="], "empty replacement"),
        (["--ros-args", "--log-level", "loud"], "level must be one of"),
        (["--ros-args", "-p", "9x:=1"], "invalid parameter name"),
    ],
)
def test_bad_ros_args(argv: list[str], text: str) -> None:
    with pytest.raises(RosArgsError, match=text):
        parse_ros_args(argv)


def test_params_file_layout_and_errors(tmp_path: Path) -> None:
    good = tmp_path / "p.yaml"
    good.write_text(
        "/**:\n  ros__parameters:\n    a: 1\n"
        "/arm:\n  sim:\n    ros__parameters:\n      rate: 1000.0\n      gains: {kp: 2.0}\n"
    )
    assert load_params_file(good) == {
        "/**": {"a": 1},
        "/arm/sim": {"rate": 1000.0, "gains.kp": 2.0},
    }
    args = parse_ros_args(["--ros-args", "--params-file", str(good), "-p", "a:=5"])
    assert parameter_overrides(args, "/arm/sim") == {"a": 5, "rate": 1000.0, "gains.kp": 2.0}
    assert parameter_overrides(args, "/other") == {"a": 5}
    with pytest.raises(ParamsFileError, match="cannot read params file"):
        parse_ros_args(["--ros-args", "--params-file", str(tmp_path / "missing.yaml")])
    bad = tmp_path / "bad.yaml"
    bad.write_text("node:\n  parameters:\n    a: 1\n")
    with pytest.raises(ParamsFileError, match="expected 'ros__parameters'"):
        load_params_file(bad)
    bad.write_text("[1, 2")
    with pytest.raises(ParamsFileError, match="not valid YAML"):
        load_params_file(bad)


@pytest.mark.parametrize(
    ("key", "node", "match"),
    [
        ("/**", "/a/b", True),
        ("probe", "/probe", True),
        ("probe", "/arm/probe", False),
        ("/**/probe", "/probe", True),
        ("/**/probe", "/x/y/probe", True),
        ("/*/probe", "/x/probe", True),
        ("/*/probe", "/x/y/probe", False),
    ],
)
def test_node_key_matching(key: str, node: str, match: bool) -> None:
    assert node_key_matches(key, node) is match


def test_name_expansion_and_remapping() -> None:
    assert names.expand_topic_name("~/commands", "fwd", "/") == "/fwd/commands"
    assert names.expand_topic_name("joint_states", "sim", "/robot1") == "/robot1/joint_states"
    assert names.expand_topic_name("/abs", "sim", "/robot1") == "/abs"
    for bad in ("bad name", "/a//b", "/1abc", "a/"):
        with pytest.raises(ValueError, match="invalid topic or service name"):
            names.expand_topic_name(bad, "n", "/")
    rules = [Remap("chatter", "/talk"), Remap("x", "/only_b", node="b")]
    assert names.remap_name("/chatter", rules, "a", "/") == "/talk"
    assert names.remap_name("/x", rules, "a", "/") == "/x"
    assert names.remap_name("/x", rules, "b", "/") == "/only_b"
    assert names.service_to_dds("/add_two_ints") == (
        "rq/add_two_intsRequest",
        "rr/add_two_intsReply",
    )
    assert names.dds_to_service("rr/add_two_intsReply") == "/add_two_ints"
    assert (
        names.dds_to_ros_type("sensor_msgs::msg::dds_::JointState_") == "sensor_msgs/msg/JointState"
    )
    with pytest.raises(ValueError, match="invalid node name"):
        names.validate_node_name("2bad")


def test_qos_profiles_and_mapping() -> None:
    assert qos_from(7) == QoSProfile(depth=7)
    default = qos_from(10)
    assert (default.history, default.reliability, default.durability) == (
        HistoryPolicy.KEEP_LAST,
        ReliabilityPolicy.RELIABLE,
        DurabilityPolicy.VOLATILE,
    )
    assert (qos_profile_sensor_data.depth, qos_profile_sensor_data.reliability) == (
        5,
        ReliabilityPolicy.BEST_EFFORT,
    )
    with pytest.raises(ValueError, match="History and/or depth"):
        QoSProfile()
    with pytest.raises(TypeError):
        qos_from("10")  # type: ignore[arg-type]

    sensor = to_dds_qos(qos_profile_sensor_data)
    assert sensor[Policy.History] == Policy.History.KeepLast(5)
    assert sensor[Policy.Reliability] == Policy.Reliability.BestEffort
    system = to_dds_qos(qos_profile_system_default)  # rmw_cyclonedds: keep-last 1, reliable
    assert system[Policy.History] == Policy.History.KeepLast(1)
    assert isinstance(system[Policy.Reliability], Policy.Reliability.Reliable)
    latched = to_dds_qos(QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert latched[Policy.Durability] == Policy.Durability.TransientLocal
    assert latched[Policy.DurabilityService].history == Policy.History.KeepLast(1)
    assert to_dds_qos(default, b"typehash=x;")[Policy.Userdata].data == b"typehash=x;"


def test_parameter_types() -> None:
    assert Parameter("a", value=[1, 2]).type_ == ParameterType.INTEGER_ARRAY
    assert Parameter("a", value=[1.0]).type_ == ParameterType.DOUBLE_ARRAY
    assert Parameter("a", value=True).type_ == ParameterType.BOOL
    with pytest.raises(TypeError):
        Parameter("a", value={"x": 1})
    with pytest.raises(ValueError, match="do not agree"):
        Parameter("a", ParameterType.DOUBLE, 1)
    msg = Parameter("a", value=[1.5]).to_parameter_msg()
    assert Parameter.from_parameter_msg(msg) == Parameter("a", value=[1.5])
