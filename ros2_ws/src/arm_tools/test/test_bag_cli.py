"""``armctl bag`` across processes: record -> play -> record, info, --clock/--loop, recover."""

from __future__ import annotations

import itertools
import signal
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_tools import interfaces
from arm_tools.bag import BagWriter
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

pytestmark = [pytest.mark.ros, pytest.mark.timeout(180)]
TOPICS = ("/joint_states", "/chatter")
TYPES = ("--type", "/joint_states:sensor_msgs/msg/JointState",
         "--type", "/chatter:std_msgs/msg/String")


def _stream(path: Path) -> list[tuple[str, bytes]]:
    """(topic, CDR bytes) in order, read by rosbags (the reference reader)."""
    with Reader(path) as reader:
        return [(c.topic, bytes(raw)) for c, _, raw in reader.messages()]


def _start_recorder(spawn: Any, armctl: Any, out: Path, *extra: str) -> Any:
    rec = spawn(armctl("bag", "record", "-o", str(out), *TOPICS, *extra))
    rec.read_line(timeout=30, match=lambda line: "Recording..." in line)
    return rec


def test_record_play_record_gives_equal_streams(tmp_path: Path, spawn: Any, armctl: Any,
                                               run: Any) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    rec = _start_recorder(spawn, armctl, first, *TYPES)
    for topic, type_name, values in (
        ("/joint_states", "sensor_msgs/msg/JointState", "{name: [a], position: [1.5]}"),
        ("/chatter", "std_msgs/msg/String", "{data: hi}"),
    ):
        out = run(armctl("topic", "pub", "-r", "50", "-t", "20", topic, type_name, values))
        assert out.returncode == 0, out.stderr
    time.sleep(0.5)
    rec.signal(signal.SIGINT)
    code, _out, err = rec.finish()
    assert code == 0 and "Traceback" not in err, err

    rec2 = _start_recorder(spawn, armctl, second, *TYPES)
    play = run(armctl("bag", "play", str(first), "--rate", "2", "--wait-for-subscribers", "1"))
    assert play.returncode == 0, play.stderr
    time.sleep(0.5)
    rec2.signal(signal.SIGTERM)
    code, _out, err = rec2.finish()
    assert code == 0 and "Traceback" not in err, err

    one, two = _stream(first), _stream(second)
    assert [t for t, _ in one] == ["/joint_states"] * 20 + ["/chatter"] * 20
    assert one == two  # same topics, order and bytes
    store: Any = interfaces.typestore()
    assert store.deserialize_cdr(two[0][1], "sensor_msgs/msg/JointState").position.tolist() == [
        1.5]

    info = run(armctl("bag", "info", str(second)))
    assert info.returncode == 0, info.stderr
    assert "Messages:          40" in info.stdout
    assert "Topic: /chatter | Type: std_msgs/msg/String | Count: 20" in info.stdout
    assert "Storage id:        mcap" in info.stdout
    meta = yaml.safe_load((second / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    offered = {t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
               for t in meta["topics_with_message_count"]}
    assert offered["/chatter"][0]["reliability"] == "reliable"


def test_record_discovers_publishers_and_adapts_qos(tmp_path: Path, spawn: Any, armctl: Any,
                                                   run: Any) -> None:
    out = tmp_path / "bag"
    rec = spawn(armctl("bag", "record", "-o", str(out), "/fast"))
    rec.read_line(timeout=30, match=lambda line: "Recording..." in line)
    pub = spawn(armctl("topic", "pub", "-r", "20", "/fast", "std_msgs/msg/String",
                       "{data: be}", "--qos-reliability", "best_effort"))
    rec.read_line(timeout=30, match=lambda line: "Subscribed to topic '/fast'" in line)
    time.sleep(1.5)
    pub.signal(signal.SIGINT)
    rec.signal(signal.SIGINT)
    code, _out, err = rec.finish()
    assert code == 0, err
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (topic,) = meta["topics_with_message_count"]
    assert topic["topic_metadata"]["type"] == "std_msgs/msg/String"
    assert topic["topic_metadata"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    assert topic["message_count"] >= 10  # a best-effort publisher was matched


def test_play_with_clock_and_loop(tmp_path: Path, spawn: Any, armctl: Any) -> None:
    bag_dir = tmp_path / "bag"
    start = 1_000_000_000_000
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(5):
            bag.write("/chatter", start + i * 100_000_000, String(data=str(i)))  # 0.4 s of bag
    clock = spawn(armctl("topic", "echo", "/clock", "rosgraph_msgs/msg/Clock", "--times", "10",
                         "--qos-reliability", "best_effort"))
    chatter = spawn(armctl("topic", "echo", "/chatter", "--times", "10", "--timeout", "30"))
    play = spawn(armctl("bag", "play", str(bag_dir), "--clock", "50", "--loop",
                        "--wait-for-subscribers", "1"))
    code, out, err = chatter.finish(timeout=60)
    assert code == 0, err
    values = [int(yaml.safe_load(doc)["data"]) for doc in out.split("---\n") if doc.strip()]
    assert len(values) == 10
    assert all((b - a) % 5 == 1 for a, b in itertools.pairwise(values))  # loops
    assert any(b < a for a, b in itertools.pairwise(values))  # 4 -> 0: started over
    code, out, err = clock.finish(timeout=30)
    assert code == 0, err
    stamps = [(d["clock"]["sec"], d["clock"]["nanosec"])
              for d in (yaml.safe_load(doc) for doc in out.split("---\n") if doc.strip())]
    assert len(stamps) == 10
    assert all(start <= s * 1_000_000_000 + n <= start + 500_000_000 for s, n in stamps)
    play.signal(signal.SIGINT)
    code, _out, err = play.finish()
    assert code == 0 and "Traceback" not in err, err


def test_recover_after_the_recorder_is_killed(tmp_path: Path, spawn: Any, armctl: Any,
                                              run: Any) -> None:
    crashed, rescued = tmp_path / "crashed", tmp_path / "rescued"
    rec = spawn(armctl("bag", "record", "-o", str(crashed), "/chatter",
                       "--type", "/chatter:std_msgs/msg/String"))
    rec.read_line(timeout=30, match=lambda line: "Recording..." in line)
    out = run(armctl("topic", "pub", "-r", "50", "-t", "20", "/chatter", "std_msgs/msg/String",
                     "{data: kept}"))
    assert out.returncode == 0, out.stderr
    time.sleep(2.0)  # > flush period: everything received is in complete chunks
    rec.signal(signal.SIGKILL)
    rec.finish()
    assert not (crashed / "metadata.yaml").exists()
    info = run(armctl("bag", "info", str(crashed)))
    assert info.returncode == 2 and "armctl bag recover" in info.stderr
    recovered = run(armctl("bag", "recover", str(crashed), "-o", str(rescued)))
    assert recovered.returncode == 0, recovered.stderr
    assert recovered.stdout.strip() == f"recovered 20 messages into {rescued}"
    store: Any = interfaces.typestore()
    assert [store.deserialize_cdr(raw, "std_msgs/msg/String").data
            for _, raw in _stream(rescued)] == ["kept"] * 20


def test_play_skips_a_topic_whose_type_is_not_installed(tmp_path: Path, spawn: Any,
                                                        armctl: Any, run: Any) -> None:
    # The graph's bags carry /tf (tf2_msgs/msg/TFMessage), whose package has no wheel here.
    store = interfaces.typestore()
    tf_type = "tf2_msgs/msg/TFMessage"
    tf_bytes = bytes(store.serialize_cdr(store.types[tf_type](transforms=[]), tf_type))
    bag_dir = tmp_path / "bag"
    start = 1_000_000_000_000
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        bag.add_topic("/tf", tf_type)
        for i in range(5):
            bag.write("/tf", start + i * 100_000_000, tf_bytes)
            bag.write("/chatter", start + i * 100_000_000, String(data=str(i)))
    chatter = spawn(armctl("topic", "echo", "/chatter", "std_msgs/msg/String", "--times", "5"))
    play = spawn(armctl("bag", "play", str(bag_dir), "--wait-for-subscribers", "1"))
    code, out, err = chatter.finish(timeout=60)
    assert code == 0, err
    assert [yaml.safe_load(d)["data"] for d in out.split("---\n") if d.strip()] == list("01234")
    code, _out, err = play.finish(timeout=30)
    assert code == 0 and "skipping /tf" in err, err
    assert "the interface package tf2_msgs is not installed" in err and "sourced" not in err
    asked = run(armctl("bag", "play", str(bag_dir), "--topics", "/tf"))
    assert asked.returncode == 2 and "tf2_msgs/msg/TFMessage" in asked.stderr, asked.stderr


def test_record_stop_after_counts_from_the_first_message(tmp_path: Path, spawn: Any,
                                                          probe: Any, armctl: Any,
                                                          run: Any) -> None:
    # The topic is named, not typed: discovery first (seconds here), then 3 s of messages.
    spawn(probe("talker")).read_line()  # 100 Hz
    out = tmp_path / "bag"
    rec = run(armctl("bag", "record", "-o", str(out), "/joint_states", "--stop-after", "3"),
              timeout=90)
    assert rec.returncode == 0, rec.stderr
    with Reader(out) as reader:
        span_ns = reader.end_time - 1 - reader.start_time   # rosbags: end_time is exclusive
        count = reader.message_count
    assert 2.9e9 <= span_ns <= 3.0e9, span_ns   # the first message to the last within 3 s
    assert count >= 100, count
    info = run(armctl("bag", "info", str(out))).stdout
    whole, frac = divmod(span_ns, 1_000_000_000)
    assert f"Duration:          {whole}.{frac:09d}s" in info  # exact nanoseconds, as ros2

    split = run(armctl("bag", "record", "-o", str(tmp_path / "other"), "/joint_states",
                       "-d", "5"))
    assert split.returncode == 2 and not (tmp_path / "other").exists()
    assert "--max-bag-duration splits the bag" in split.stderr
    assert "use --stop-after 5" in split.stderr


def test_a_bag_is_named_by_its_directory_or_its_files(tmp_path: Path, armctl: Any,
                                                      run: Any) -> None:
    bag_dir = tmp_path / "demo" / "bag"
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        bag.write("/chatter", 1_000_000_000, String(data="a"))
        bag.write("/chatter", 3_500_000_001, String(data="b"))
    (mcap,) = bag_dir.glob("*.mcap")
    by_dir = run(armctl("bag", "info", str(bag_dir)))
    assert by_dir.returncode == 0, by_dir.stderr
    assert "Duration:          2.500000001s" in by_dir.stdout   # first to last, exactly
    assert "End:               Jan 01 1970 00:00:03.500000001 (3.500000001)" in by_dir.stdout
    for other in (mcap, bag_dir / "metadata.yaml"):
        same = run(armctl("bag", "info", str(other)))
        assert same.returncode == 0 and same.stdout == by_dir.stdout, same.stderr
    holder = run(armctl("bag", "info", str(tmp_path / "demo")))
    assert holder.returncode == 2
    assert f"'{tmp_path / 'demo'}' is not a bag, but holds one: {bag_dir}" in holder.stderr
    empty = tmp_path / "empty"
    empty.mkdir()
    plain = run(armctl("bag", "play", str(empty)))
    assert plain.returncode == 2 and "is a directory, not a rosbag2 bag" in plain.stderr
    assert "Traceback" not in plain.stderr
