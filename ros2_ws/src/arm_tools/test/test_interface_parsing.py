"""The pure parts of the new verbs: definition lines, bandwidth lines, parameter trees."""

from __future__ import annotations

from arm_tools.verbs.interface import _code, nested_type
from arm_tools.verbs.param import nested_parameters
from arm_tools.verbs.topic import bandwidth_line


def test_field_lines_name_their_message_types() -> None:
    assert nested_type("std_msgs/Header header", "sensor_msgs") == "std_msgs/msg/Header"
    assert nested_type("ParameterValue[] values", "rcl_interfaces") == (
        "rcl_interfaces/msg/ParameterValue")  # same package, no prefix
    assert nested_type("geometry_msgs/Point[<=3] points", "x") == "geometry_msgs/msg/Point"
    assert nested_type("time stamp", "x") == "builtin_interfaces/msg/Time"
    for primitive in ("float64[] position", "string<=5 name", "uint8[3] rgb", "bool flag"):
        assert nested_type(primitive, "x") is None
    assert nested_type('string FOO="a"', "x") is None   # a constant
    assert nested_type("", "x") is None and nested_type("---", "x") is None


def test_comments_end_at_a_hash_outside_quotes() -> None:
    assert _code('string TAG="a#b"  # the tag') == 'string TAG="a#b"  '
    assert _code("# only a comment") == ""
    assert _code("int32 x") == "int32 x"


def test_bandwidth_line_has_ros2s_units() -> None:
    # 2 messages of 1000 B over the 2 s since the first: 1000 B/s, which ros2 prints in KB
    assert bandwidth_line([0.0, 1.0], [1000, 1000], now=2.0) == (
        "1.00 KB/s from 2 messages\n\tMessage size mean: 1.00 KB min: 1.00 KB max: 1.00 KB")
    assert bandwidth_line([0.0, 1.0], [10, 30], now=2.0) == (
        "20 B/s from 2 messages\n\tMessage size mean: 20 B min: 10 B max: 30 B")
    assert bandwidth_line([0.0], [10], now=2.0) is None  # one message is no rate


def test_dotted_parameter_names_nest_as_in_a_params_file() -> None:
    assert nested_parameters(["a.b", "a.c.d", "e"], [1, 2.5, "x"]) == {
        "a": {"b": 1, "c": {"d": 2.5}}, "e": "x"}
