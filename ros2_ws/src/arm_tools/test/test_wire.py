"""Bytes on the wire equal rosbags' CDR; interop with hand-written cyclonedds IdlStructs."""

# mypy: disable-error-code="type-arg,arg-type"
# (cyclonedds' IdlStruct annotations are not typing generics.)
# No "from __future__ import annotations": cyclonedds resolves IdlStruct annotations at run time.
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest
from arm_tools import interfaces
from arm_tools.embedded import api
from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, int64, sequence, uint32, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]
ANY_STATE = 3 | 12 | 112
RELIABLE = Qos(
    Policy.Reliability.Reliable(duration(seconds=1)),
    Policy.History.KeepLast(10),
    Policy.Durability.Volatile,
)


# Hand-written types as a plain cyclonedds-python user would write them (notes §2-§4).
@dataclass
class Time_(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32
    nanosec: uint32


@dataclass
class Header_(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time_
    frame_id: str


@dataclass
class JointState_(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header_
    name: sequence[str]
    position: sequence[float64]
    velocity: sequence[float64]
    effort: sequence[float64]


@dataclass
class SetState_Request_(  # noqa: N801 - the DDS name
    IdlStruct,
    typename="arm_interfaces::srv::dds_::SetState_Request_",
):
    client_guid: uint64
    sequence_number: int64
    position: sequence[float64]
    velocity: sequence[float64]


@dataclass
class SetState_Response_(  # noqa: N801 - the DDS name
    IdlStruct,
    typename="arm_interfaces::srv::dds_::SetState_Response_",
):
    client_guid: uint64
    sequence_number: int64
    success: bool
    message: str


def padded(raw: Any) -> bytes:
    data = bytes(raw)
    return data + b"\0" * (-len(data) % 4)


@pytest.fixture
def ctx(dds_env: dict[str, str]) -> Iterator[Any]:
    context = api.Context()
    api.init(args=[], context=context, domain_id=int(dds_env["ROS_DOMAIN_ID"]))
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def raw_dp(ctx: Any) -> DomainParticipant:
    return DomainParticipant(ctx.domain_id)


def take_bytes(reader: DataReader[Any], pump: Callable[[], None], timeout: float = 5.0) -> bytes:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        pump()
        got = ddspy_take(reader._ref, ANY_STATE, 1)
        if isinstance(got, list) and got and got[0][1].valid_data:
            return bytes(got[0][0])
        time.sleep(0.005)
    raise AssertionError("no sample arrived")


def wait_matched(writer: Any, timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not writer.get_matched_subscriptions():
        assert time.monotonic() < deadline, "reader never matched"
        time.sleep(0.005)


def rosbags_msg(type_name: str, **fields: Any) -> Any:
    return interfaces.typestore().types[type_name](**fields)


def test_topic_bytes_equal_rosbags_cdr(ctx: Any, raw_dp: DomainParticipant) -> None:
    store = interfaces.typestore()
    node = api.Node("wire", context=ctx)
    JointState = api.get_message("sensor_msgs/msg/JointState")
    Multi = api.get_message("std_msgs/msg/Float64MultiArray")
    Clock = api.get_message("rosgraph_msgs/msg/Clock")
    Time = store.types["builtin_interfaces/msg/Time"]
    Header = store.types["std_msgs/msg/Header"]
    Layout = store.types["std_msgs/msg/MultiArrayLayout"]
    Dim = store.types["std_msgs/msg/MultiArrayDimension"]

    js = JointState(name=["j1", "j2"], position=[1.5, -2.0], velocity=[0.25, 0.0], effort=[])
    js.header.stamp.sec, js.header.stamp.nanosec, js.header.frame_id = 5, 6, "base"
    js_ref = rosbags_msg(
        "sensor_msgs/msg/JointState",
        header=Header(stamp=Time(sec=5, nanosec=6), frame_id="base"),
        name=["j1", "j2"],
        position=np.array([1.5, -2.0]),
        velocity=np.array([0.25, 0.0]),
        effort=np.array([], dtype=np.float64),
    )
    multi = Multi(data=[1.0, 2.0, 3.0])
    Dimension = api.get_message("std_msgs/msg/MultiArrayDimension")
    multi.layout.dim = [Dimension(label="joints", size=3, stride=3)]
    multi_ref = rosbags_msg(
        "std_msgs/msg/Float64MultiArray",
        layout=Layout(dim=[Dim(label="joints", size=3, stride=3)], data_offset=0),
        data=np.array([1.0, 2.0, 3.0]),
    )
    clock = Clock()
    clock.clock.sec, clock.clock.nanosec = 42, 7
    clock_ref = rosbags_msg("rosgraph_msgs/msg/Clock", clock=Time(sec=42, nanosec=7))

    cases = [
        ("/joint_states", JointState, js, js_ref, "sensor_msgs/msg/JointState"),
        ("/effort_controller/commands", Multi, multi, multi_ref, "std_msgs/msg/Float64MultiArray"),
        ("/clock", Clock, clock, clock_ref, "rosgraph_msgs/msg/Clock"),
    ]
    from arm_tools.embedded.dds import idl_struct

    for topic, cls, ours, ref, type_name in cases:
        publisher = node.create_publisher(cls, topic, 10)
        # A plain cyclonedds reader: the DDS topic and type names are ROS 2's.
        dds_topic = Topic(raw_dp, "rt" + topic, idl_struct(type_name))
        assert (
            dds_topic.typename
            == type_name.replace("/", "::").replace("::msg::", "::msg::dds_::") + "_"
        )
        reader: DataReader[Any] = DataReader(raw_dp, dds_topic, qos=RELIABLE)
        publisher.wait_for_subscribers(1, 5.0)
        publisher.publish(ours)
        wire = take_bytes(reader, lambda: None)
        expected = padded(store.serialize_cdr(ref, type_name))
        assert wire == expected, type_name
        assert wire[:4] == b"\x00\x01\x00\x00"  # XCDR1 little endian, final


def test_joint_state_from_hand_written_idlstruct(ctx: Any, raw_dp: DomainParticipant) -> None:
    node = api.Node("listener", context=ctx)
    got: list[Any] = []
    JointState = api.get_message("sensor_msgs/msg/JointState")
    node.create_subscription(JointState, "/joint_states", got.append, 10)
    writer = DataWriter(raw_dp, Topic(raw_dp, "rt/joint_states", JointState_), qos=RELIABLE)
    wait_matched(writer)
    sample = JointState_(Header_(Time_(1, 2), "b"), ["a"], [3.25], [], [0.5])
    executor = api.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    deadline = time.monotonic() + 5
    writer.write(sample)
    while not got and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert got, "hand-written JointState_ never arrived"
    msg = got[0]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id) == (1, 2, "b")
    assert msg.name == ["a"]
    assert msg.position.tolist() == [3.25]
    assert msg.effort.tolist() == [0.5]


def test_malformed_sample_dropped_with_one_warning(
    ctx: Any, raw_dp: DomainParticipant, capsys: pytest.CaptureFixture[str]
) -> None:
    node = api.Node("robust", context=ctx)
    got: list[Any] = []
    JointState = api.get_message("sensor_msgs/msg/JointState")
    node.create_subscription(JointState, "/joint_states", got.append, 10)
    writer = DataWriter(raw_dp, Topic(raw_dp, "rt/joint_states", JointState_), qos=RELIABLE)
    wait_matched(writer)
    # Structurally broken samples are already refused by Cyclone; this one is well-formed CDR
    # but its frame_id is not UTF-8, so only the message decoder can reject it.
    stamp = (9).to_bytes(4, "little") * 2
    frame_id = (3).to_bytes(4, "little") + b"\xff\xfe\x00" + b"\x00"
    bad = b"\x00\x01\x00\x00" + stamp + frame_id + b"\x00" * 16
    for _ in range(3):
        ddspy_write(writer._ref, b"\x00\x01\x00\x00" + b"\xff" * 12)  # broken framing
        ddspy_write(writer._ref, bad)
    writer.write(JointState_(Header_(Time_(9, 9), "ok"), [], [], [], []))
    executor = api.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    deadline = time.monotonic() + 5
    while not got and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert [m.header.frame_id for m in got] == ["ok"]
    err = capsys.readouterr().err
    assert err.count("dropping sample on /joint_states") == 1
    assert "[WARN]" in err and "[robust]" in err


def test_service_bytes_and_header(ctx: Any, raw_dp: DomainParticipant) -> None:
    store = interfaces.typestore()
    node = api.Node("srv_wire", context=ctx)
    SetState = api.get_service("arm_interfaces/srv/SetState")
    Ctl = api.get_service("arm_interfaces/srv/Controllability")

    # 1. Our client's request as seen by a plain cyclonedds reader.
    for srv, name, req, ref_fields in (
        (
            SetState,
            "/sim/set_state",
            SetState.Request(position=[0.5], velocity=[1.0, 2.0]),
            {"position": np.array([0.5]), "velocity": np.array([1.0, 2.0])},
        ),
        (
            Ctl,
            "/arm_analysis/controllability",
            Ctl.Request(
                model="acrobot",
                passive_joints=[1],
                gravity=True,
                configuration=[0.1, 0.2],
                tests=["linear", "stlc"],
            ),
            {
                "model": "acrobot",
                "passive_joints": np.array([1], dtype=np.uint8),
                "gravity": True,
                "configuration": np.array([0.1, 0.2]),
                "tests": ["linear", "stlc"],
            },
        ),
    ):
        client = node.create_client(srv, name)
        from arm_tools.embedded.dds import idl_struct

        type_name = srv._type_name + "_Request"
        topic = Topic(raw_dp, f"rq{name}Request", idl_struct(type_name, True))
        assert (
            topic.typename == type_name.replace("/srv/", "::srv::dds_::").replace("/", "::") + "_"
        )
        reader: DataReader[Any] = DataReader(raw_dp, topic, qos=RELIABLE)
        deadline = time.monotonic() + 5
        while not client._writer.matched_count():
            assert time.monotonic() < deadline
            time.sleep(0.005)
        client.call_async(req)
        wire = take_bytes(reader, lambda: None)
        body = padded(store.serialize_cdr(rosbags_msg(type_name, **ref_fields), type_name))
        guid = int.from_bytes(wire[4:12], "little")
        seq = int.from_bytes(wire[12:20], "little", signed=True)
        assert guid == client._guid and seq >= 1
        assert wire[:4] + wire[20:] == body

    # 2. Our service answering a hand-written client: header echoed, body = rosbags CDR.
    def serve(request: Any, response: Any) -> Any:
        response.success = True
        response.message = f"{len(request.position)}"
        return response

    node.create_service(SetState, "/sim/set_state", serve)
    request_writer = DataWriter(
        raw_dp, Topic(raw_dp, "rq/sim/set_stateRequest", SetState_Request_), qos=RELIABLE
    )
    reply_reader: DataReader[Any] = DataReader(
        raw_dp, Topic(raw_dp, "rr/sim/set_stateReply", SetState_Response_), qos=RELIABLE
    )
    wait_matched(request_writer)
    executor = api.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    request_writer.write(SetState_Request_(0x1122334455667788, 1, [1.0, 2.0], []))
    wire = take_bytes(reply_reader, lambda: executor.spin_once(timeout_sec=0.01))
    assert wire[4:12] == bytes.fromhex("8877665544332211")  # guid echoed unchanged
    assert wire[12:20] == (1).to_bytes(8, "little")  # seq echoed
    ref = rosbags_msg("arm_interfaces/srv/SetState_Response", success=True, message="2")
    assert wire[:4] + wire[20:] == padded(
        store.serialize_cdr(ref, "arm_interfaces/srv/SetState_Response")
    )


def test_request_example_from_notes(ctx: Any) -> None:
    """The framing helper reproduces the notes' AddTwoInts layout (header then body)."""
    from arm_tools.embedded.services import _join_request

    body = b"\x00\x01\x00\x00" + (2).to_bytes(8, "little") + (3).to_bytes(8, "little")
    framed = _join_request(0x1122334455667788, 1, body)
    assert framed.hex() == (
        "000100008877665544332211010000000000000002000000000000000300000000000000"
    )
