"""Generated message classes: rclpy-like fields, defaults, checks; CDR round trips."""

from __future__ import annotations

import array
from typing import Any

import numpy as np
import pytest
from arm_tools import interfaces
from arm_tools.embedded.messages import (
    deserialize,
    get_message,
    get_service,
    serialize,
)
from arm_tools.errors import (
    FieldTypeError,
    FieldValueError,
    SerializationError,
    UnknownTypeError,
)


def test_defaults_and_field_types_mirror_rclpy() -> None:
    JointState = get_message("sensor_msgs/msg/JointState")
    msg = JointState()
    assert msg.name == [] and msg.position.dtype == np.float64 and msg.position.size == 0
    assert msg.header.frame_id == "" and msg.header.stamp.sec == 0
    assert JointState.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "name": "sequence<string>",
        "position": "sequence<double>",
        "velocity": "sequence<double>",
        "effort": "sequence<double>",
    }
    status = get_message("arm_interfaces/msg/ControllerStatus")()
    assert status.saturated.dtype == np.bool_ and status.energy == 0.0 and status.mode == ""
    assert get_message("sensor_msgs/NavSatStatus").STATUS_FIX == 0  # constants, short names


def test_assignment_accepts_rclpy_inputs() -> None:
    JointState = get_message("sensor_msgs/msg/JointState")
    msg = JointState(position=[1.0, 2.0])
    msg.velocity = array.array("d", [3.0])
    msg.effort = np.array([0.5], dtype=np.float32)
    assert msg.position.tolist() == [1.0, 2.0]
    assert msg.velocity.tolist() == [3.0] and msg.effort.dtype == np.float64
    assert msg == JointState(position=[1.0, 2.0], velocity=[3.0], effort=[0.5])
    assert msg != JointState()


@pytest.mark.parametrize(
    ("field", "value", "error", "text"),
    [
        ("name", "j1", FieldTypeError, "'name' field must be a list"),
        ("name", [1], FieldTypeError, "'name[]' field must be of type 'str'"),
        ("position", [1], FieldTypeError, "'position[]' field must be of type 'float'"),
        ("position", np.zeros((2, 2)), FieldTypeError, "'position' field must be a 1-D"),
        ("header", 3, FieldTypeError, "'header' field must be a std_msgs/msg/Header"),
    ],
)
def test_wrong_field_types_name_the_field(
    field: str, value: object, error: type[Exception], text: str
) -> None:
    msg = get_message("sensor_msgs/msg/JointState")()
    with pytest.raises(error, match=text.replace("[", r"\[").replace("]", r"\]")):
        setattr(msg, field, value)


def test_ranges_and_sizes_raise_value_errors() -> None:
    Time = get_message("builtin_interfaces/msg/Time")
    with pytest.raises(FieldValueError, match="'nanosec' field must be an integer in"):
        Time(nanosec=-1)
    with pytest.raises(FieldValueError, match="'sec'"):
        Time(sec=2**31)
    Gid = get_message("rmw_dds_common/msg/Gid")
    with pytest.raises(FieldValueError, match="exactly 16 elements, got 3"):
        Gid(data=[1, 2, 3])
    Info = get_message("rmw_dds_common/msg/NodeEntitiesInfo")
    with pytest.raises(FieldValueError, match="length <= 256"):
        Info(node_name="x" * 257)
    req = get_service("arm_interfaces/srv/Controllability").Request()
    with pytest.raises(FieldValueError, match="passive_joints"):
        req.passive_joints = np.array([300])
    with pytest.raises(AttributeError, match="no field 'bogus'"):
        req.bogus = 1
    with pytest.raises(TypeError, match="invalid arguments passed to constructor: bogus"):
        get_message("std_msgs/msg/String")(bogus=1)


def test_unknown_types() -> None:
    with pytest.raises(UnknownTypeError, match="unknown message type 'foo/msg/Bar'"):
        get_message("foo/msg/Bar")
    with pytest.raises(UnknownTypeError, match="invalid type name"):
        get_message("nonsense")
    with pytest.raises(UnknownTypeError, match="unknown service type"):
        get_service("std_srvs/srv/Nope")


def test_cdr_round_trip_and_rosbags_equality() -> None:
    Ctl = get_service("arm_interfaces/srv/Controllability")
    resp = Ctl.Response(success=True, message="ok", modal_reachability=[0.5, 0.25], linear_rank=4)
    data = serialize(resp)
    assert len(data) % 4 == 0
    back = deserialize(data, "arm_interfaces/srv/Controllability_Response")
    assert back == resp
    back.modal_reachability[0] = 1.0  # received arrays are writable, like rclpy's
    ref: Any = interfaces.typestore().deserialize_cdr(
        data, "arm_interfaces/srv/Controllability_Response"
    )
    assert ref.message == "ok" and ref.linear_rank == 4
    assert get_service("std_srvs/srv/Trigger").Request.get_fields_and_field_types() == {
        "structure_needs_at_least_one_member": "uint8"
    }


def test_malformed_bytes_raise_serialization_error() -> None:
    with pytest.raises(SerializationError, match="malformed std_msgs/msg/String"):
        deserialize(b"\x00\x01\x00\x00\xff\xff\x00\x00", "std_msgs/msg/String")
    with pytest.raises(SerializationError):
        deserialize(b"\x07", "std_msgs/msg/String")


def test_in_place_mutation_is_caught_at_serialization() -> None:
    Multi = get_message("std_msgs/msg/Float64MultiArray")
    msg = Multi()
    msg.layout.dim.append(5)
    with pytest.raises(FieldTypeError, match=r"'dim\[\]' field .* \(at layout.dim of"):
        serialize(msg)
    js = get_message("sensor_msgs/msg/JointState")()
    js.name.append(3)
    with pytest.raises(FieldTypeError, match=r"'name\[\]' field must be of type 'str'"):
        serialize(js)


def test_messages_pickle_and_copy() -> None:
    import copy
    import pickle

    msg = get_message("sensor_msgs/msg/JointState")(name=["a"], position=[1.0])
    msg.header.frame_id = "base"
    assert pickle.loads(pickle.dumps(msg)) == msg
    clone = copy.deepcopy(msg)
    clone.position[0] = 5.0
    assert msg.position[0] == 1.0 and clone != msg
