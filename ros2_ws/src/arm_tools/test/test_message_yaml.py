"""YAML <-> rclpy messages and type lookup (in-process, no ROS graph)."""

from __future__ import annotations

import pytest
import yaml
from arm_tools.errors import FieldTypeError, FieldValueError, MessageValuesError, UnknownTypeError
from arm_tools.message_types import get_message, get_service, normalize_type_name, type_name_of
from arm_tools.message_yaml import message_from_yaml, message_to_ordered_dict, message_to_yaml
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray


def test_an_unsourced_shell_is_told_to_source(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AMENT_PREFIX_PATH", "")
    with pytest.raises(UnknownTypeError, match="AMENT_PREFIX_PATH is empty: source"):
        get_message("foo_msgs/msg/Nope")


def test_type_lookup() -> None:
    assert get_message("sensor_msgs/msg/JointState") is JointState
    assert get_message("sensor_msgs/JointState") is JointState
    assert get_service("std_srvs/srv/Trigger").Request.__name__ == "Trigger_Request"
    assert type_name_of(JointState()) == "sensor_msgs/msg/JointState"
    assert normalize_type_name("arm_interfaces/Controllability", "srv") == (
        "arm_interfaces/srv/Controllability")
    with pytest.raises(UnknownTypeError,
                       match=r"the interface package foo_msgs is not installed$"):
        get_message("foo_msgs/msg/Nope")  # plainly: no "is the workspace sourced?" guess
    with pytest.raises(UnknownTypeError, match="std_msgs has no msg Nope"):
        get_message("std_msgs/msg/Nope")
    with pytest.raises(UnknownTypeError, match="invalid message type name 'a/b/c/d'"):
        get_message("a/b/c/d")


def test_nested_values_round_trip_through_cdr() -> None:
    msg = message_from_yaml(
        "sensor_msgs/msg/JointState",
        "{header: {stamp: {sec: 3, nanosec: 7}, frame_id: base}, name: [j1, j2], "
        "position: [1, 2.5], effort: [0.5, -0.5]}",
    )
    back = deserialize_message(serialize_message(msg), JointState)
    assert back.header.stamp.sec == 3 and back.header.frame_id == "base"
    assert list(back.position) == [1.0, 2.5]  # the int 1 became a float64
    data = yaml.safe_load(message_to_yaml(back))
    assert data == {"header": {"stamp": {"sec": 3, "nanosec": 7}, "frame_id": "base"},
                    "name": ["j1", "j2"], "position": [1.0, 2.5], "velocity": [],
                    "effort": [0.5, -0.5]}
    dims = message_from_yaml(Float64MultiArray, "{layout: {dim: [{label: x, size: 2}]}}")
    assert dims.layout.dim[0].size == 2
    assert message_from_yaml(get_service("std_srvs/srv/Trigger").Request, "{}") is not None
    gid = message_from_yaml("rmw_dds_common/msg/Gid", "{data: [" + ", ".join("1" * 16) + "]}")
    assert list(serialize_message(gid))[4:] == [1] * 16


def test_echo_options() -> None:
    msg = JointState(name=["n" * 10], position=[float(i) for i in range(5)])
    assert message_to_ordered_dict(msg, truncate_length=3)["position"] == [0.0, 1.0, 2.0, "..."]
    assert message_to_ordered_dict(msg, truncate_length=3)["name"] == ["nnn..."]
    assert message_to_ordered_dict(msg, no_arr=True)["position"] == (
        "<sequence type: float64, length: 5>")
    assert message_to_yaml(get_message("std_msgs/msg/String")(data="x"), flow_style=True) == (
        "{data: x}\n")


@pytest.mark.parametrize(
    ("type_name", "values", "error", "text"),
    [
        ("std_msgs/msg/Float64MultiArray", "{data: [a]}", FieldTypeError,
         "field 'data[0]' is a float64: expected a number, got 'a'"),
        ("builtin_interfaces/msg/Time", "{nanosec: -1}", FieldValueError,
         "field 'nanosec' is a uint32: expected an integer in [0, 4294967295], got -1"),
        ("std_msgs/msg/Int8", "{data: 200}", FieldValueError,
         "field 'data' is a int8: expected an integer in [-128, 127], got 200"),
        ("std_msgs/msg/Float64MultiArray", "{layout: {dim: [{size: 1.5}]}}", FieldTypeError,
         "field 'layout.dim[0].size' is a uint32"),
        ("std_msgs/msg/String", "{nope: 1}", FieldValueError,
         "std_msgs/msg/String has no field 'nope' (its fields: data)"),
        ("std_msgs/msg/Bool", "{data: 1}", FieldTypeError,
         "field 'data' is a bool: expected true or false, got 1"),
        ("rmw_dds_common/msg/Gid", "{data: [1]}", FieldValueError,
         "field 'data' is a uint8[16]: expected exactly 16 elements, got 1"),
        ("std_msgs/msg/Float32", "{data: 1e39}", FieldValueError,
         "field 'data' is a float32: expected a number in [-3.40282e+38, 3.40282e+38]"),
        ("sensor_msgs/msg/JointState", "{header: 3}", FieldTypeError,
         "field 'header' is a std_msgs/msg/Header: expected a mapping of its fields, got 3"),
        ("sensor_msgs/msg/JointState", "{name: j1}", FieldTypeError,
         "field 'name' is a string[]: expected a list, got 'j1'"),
        ("std_msgs/msg/String", "[1]", MessageValuesError, "must be a YAML mapping"),
        ("std_msgs/msg/String", "{data: [}", MessageValuesError, "not valid YAML"),
    ],
)
def test_bad_values_name_the_field(type_name: str, values: str, error: type[Exception],
                                   text: str) -> None:
    with pytest.raises(error) as caught:
        message_from_yaml(type_name, values)
    assert text in str(caught.value)
