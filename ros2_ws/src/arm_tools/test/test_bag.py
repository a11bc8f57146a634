"""arm_tools.bag against rosbags (the reference reader) and crash recovery."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_tools import interfaces
from arm_tools.bag import BagReader, BagWriter, from_bag_qos, to_bag_qos
from arm_tools.bag_recover import recover
from arm_tools.errors import BagError, UnknownTypeError
from arm_tools.message_types import get_message
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from rclpy.serialization import serialize_message
from rosbags.rosbag2 import Reader

pytestmark = [pytest.mark.timeout(120)]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_writer_output_read_by_rosbags(tmp_path: Path, storage: str) -> None:
    JointState = get_message("sensor_msgs/msg/JointState")
    Status = get_message("arm_interfaces/msg/ControllerStatus")
    store: Any = interfaces.typestore()
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", qos=qos_profile_sensor_data)
        bag.add_topic("/arm_controller/status", "arm_interfaces/msg/ControllerStatus")
        bag.add_topic("/chatter", "std_msgs/String")  # short form, as ros2 accepts it
        for i in range(5):
            bag.write("/joint_states", 1_000 + i, JointState(name=["a"], position=[float(i)]))
        bag.write("/arm_controller/status", 1_002,
                  serialize_message(Status(mode="balance", saturated=[True, False])))
        rosbags_msg = store.types["std_msgs/msg/String"](data="from rosbags")
        bag.write("/chatter", 1_003, rosbags_msg)
        with pytest.raises(KeyError, match="add_topic first"):
            bag.write("/nope", 0, b"")
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    offered = topics["/joint_states"]["topic_metadata"]["offered_qos_profiles"]
    assert offered[0]["reliability"] == "best_effort" and offered[0]["depth"] == 5
    assert topics["/joint_states"]["topic_metadata"]["type_description_hash"].startswith(
        "RIHS01_")
    with Reader(path) as reader:  # rosbags decodes what we wrote
        got = [(c.topic, t, store.deserialize_cdr(raw, c.msgtype))
               for c, t, raw in reader.messages()]
    assert [t for _, t, _ in got] == [1000, 1001, 1002, 1002, 1003, 1003, 1004]
    positions = [m.position.tolist() for topic, _, m in got if topic == "/joint_states"]
    assert positions == [[float(i)] for i in range(5)]
    status = next(m for topic, _, m in got if topic == "/arm_controller/status")
    assert status.mode == "balance" and status.saturated.tolist() == [True, False]
    assert next(m for topic, _, m in got if topic == "/chatter").data == "from rosbags"

    with BagReader(path) as reader:  # and our reader gives rclpy messages and QoS back
        info = reader.topics()
        assert info["/joint_states"].count == 5
        assert info["/joint_states"].qos[0].reliability == ReliabilityPolicy.BEST_EFFORT
        decoded = [m for topic, _, m in reader.messages(["/arm_controller/status"])]
    assert decoded == [Status(mode="balance", saturated=[True, False])]


def test_qos_round_trip_through_rosbags_record() -> None:
    profile = QoSProfile(depth=7, reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL,
                         deadline=Duration(seconds=1, nanoseconds=5))
    record = to_bag_qos(profile)
    assert (record.depth, record.reliability.name, record.durability.name) == (
        7, "BEST_EFFORT", "TRANSIENT_LOCAL")
    assert (record.deadline.sec, record.deadline.nsec) == (1, 5)
    back = from_bag_qos(record)
    assert back == profile


def test_unknown_and_installed_types(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "bag") as bag:
        with pytest.raises(UnknownTypeError, match="no message definition for 'foo_msgs/msg/X'"):
            bag.add_topic("/x", "foo_msgs/msg/X")
        bag.add_topic("/rosout", "rcl_interfaces/msg/Log")
        with pytest.raises(BagError, match="already added with type"):
            bag.add_topic("/rosout", "std_msgs/msg/String")
        # Not in rosbags' Jazzy store: read from the installed .msg files (ament prefix).
        bag.add_topic("/goals", "nav_msgs/msg/Goals")
        Goals = get_message("nav_msgs/msg/Goals")
        bag.write("/goals", 5, Goals(goals=[get_message("geometry_msgs/msg/PoseStamped")()]))
    store: Any = interfaces.typestore()
    with Reader(tmp_path / "bag") as reader:
        ((conn, _, raw),) = list(reader.messages())
        assert conn.msgtype == "nav_msgs/msg/Goals"
        assert len(store.deserialize_cdr(raw, "nav_msgs/msg/Goals").goals) == 1


def test_bag_flushes_while_open(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / "bag", flush_period_s=0.0)
    bag.add_topic("/x", "std_msgs/msg/String")
    mcap = tmp_path / "bag" / "bag.mcap"
    before = mcap.stat().st_size
    bag.write("/x", 1, get_message("std_msgs/msg/String")(data="y" * 1000))
    assert mcap.stat().st_size > before + 1000  # on disk before close
    bag.close()


def test_killed_writer_is_recoverable(tmp_path: Path) -> None:
    src, dst = tmp_path / "crashed", tmp_path / "rescued"
    script = (
        "import os\n"
        "from arm_tools.bag import BagWriter\n"
        "from rclpy.qos import qos_profile_sensor_data\n"
        "from std_msgs.msg import String\n"
        f"bag = BagWriter({str(src)!r}, flush_period_s=0.0)\n"
        "bag.add_topic('/x', 'std_msgs/msg/String', qos_profile_sensor_data)\n"
        "for i in range(50):\n"
        "    bag.write('/x', 1000 + i, String(data=str(i)))\n"
        "os._exit(9)  # no close(): no footer, no metadata.yaml\n"
    )
    assert subprocess.run([sys.executable, "-c", script], timeout=60).returncode == 9
    assert not (src / "metadata.yaml").exists()
    with pytest.raises(BagError, match="armctl bag recover"):
        BagReader(src)
    assert recover(src, dst) == 50
    store: Any = interfaces.typestore()
    with Reader(dst) as reader:
        got = [(t, store.deserialize_cdr(raw, c.msgtype).data) for c, t, raw in reader.messages()]
        ext: Any = reader.connections[0].ext
        qos = ext.offered_qos_profiles[0]
    assert got == [(1000 + i, str(i)) for i in range(50)]
    assert qos.reliability.name == "BEST_EFFORT"
