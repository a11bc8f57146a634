"""Bags through the API and armctl (record -> play -> record), and CLI bad-input exit codes."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_tools.bag import BagReader, BagWriter
from arm_tools.embedded.messages import get_message, serialize
from arm_tools.embedded.qos import qos_profile_sensor_data

pytestmark = [pytest.mark.timeout(90)]


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_writer_reader_round_trip(tmp_path: Path, storage: str) -> None:
    JointState = get_message("sensor_msgs/msg/JointState")
    Status = get_message("arm_interfaces/msg/ControllerStatus")
    path = tmp_path / "bag"
    with BagWriter(path, storage=storage) as bag:
        bag.add_topic("/joint_states", "sensor_msgs/msg/JointState", qos=qos_profile_sensor_data)
        bag.add_topic("/arm_controller/status", "arm_interfaces/msg/ControllerStatus")
        for i in range(5):
            bag.write("/joint_states", 1_000 + i, JointState(position=[float(i)]))
        bag.write("/arm_controller/status", 1_002, serialize(Status(mode="balance")))
        with pytest.raises(KeyError, match="add_topic first"):
            bag.write("/nope", 0, b"")
    meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == storage
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    js_qos = topics["/joint_states"]["topic_metadata"]["offered_qos_profiles"]
    assert js_qos[0]["reliability"] == "best_effort" and js_qos[0]["depth"] == 5
    assert topics["/joint_states"]["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
    with BagReader(path) as reader:
        info = reader.topics()
        assert info["/joint_states"].count == 5
        assert info["/joint_states"].qos[0].depth == 5
        decoded = list(reader.messages())
    assert [t for _, t, _ in decoded] == [1000, 1001, 1002, 1002, 1003, 1004]
    statuses = [m for topic, _, m in decoded if topic == "/arm_controller/status"]
    assert statuses == [Status(mode="balance")]


def test_bag_flushes_while_open(tmp_path: Path) -> None:
    bag = BagWriter(tmp_path / "bag", flush_period_s=0.0)
    bag.add_topic("/x", "std_msgs/msg/String")
    mcap = tmp_path / "bag" / "bag.mcap"
    before = mcap.stat().st_size
    bag.write("/x", 1, get_message("std_msgs/msg/String")(data="y" * 1000))
    assert mcap.stat().st_size > before + 1000  # on disk before close
    bag.close()


@pytest.mark.dds
def test_record_play_record_equal_streams(
    tmp_path: Path, spawn: Any, armctl: Any, dds_env: dict[str, str]
) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    rec = spawn(
        armctl(
            "bag",
            "record",
            "-o",
            str(first),
            "/joint_states",
            "/chatter",
            "--type",
            "/joint_states:sensor_msgs/msg/JointState",
            "--type",
            "/chatter:std_msgs/msg/String",
        )
    )
    time.sleep(1.0)
    for topic, type_name, values in (
        ("/joint_states", "sensor_msgs/msg/JointState", "{name: [a], position: [1.5]}"),
        ("/chatter", "std_msgs/msg/String", "{data: hi}"),
    ):
        out = subprocess.run(
            armctl("topic", "pub", "-r", "50", "-t", "20", topic, type_name, values),
            env=dds_env,
            capture_output=True,
            timeout=30,
        )
        assert out.returncode == 0, out.stderr
    time.sleep(0.5)
    rec.signal(2)  # SIGINT: the bag is closed cleanly
    assert rec.wait(timeout=10) == 0

    rec2 = spawn(
        armctl(
            "bag",
            "record",
            "-o",
            str(second),
            "/joint_states",
            "/chatter",
            "--type",
            "/joint_states:sensor_msgs/msg/JointState",
            "--type",
            "/chatter:std_msgs/msg/String",
        )
    )
    time.sleep(1.0)
    play = subprocess.run(
        armctl("bag", "play", str(first), "--rate", "2", "--wait-for-subscribers", "1"),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert play.returncode == 0, play.stderr
    time.sleep(0.5)
    rec2.signal(2)
    assert rec2.wait(timeout=10) == 0

    def stream(path: Path) -> list[tuple[str, bytes]]:
        with BagReader(path) as reader:
            return [(topic, data) for topic, _, data in reader.raw_messages()]

    one, two = stream(first), stream(second)
    assert len(one) == 40
    assert one == two  # same topics, order and bytes
    info = subprocess.run(
        armctl("bag", "info", str(second)), env=dds_env, capture_output=True, text=True, timeout=30
    )
    assert "Messages:          40" in info.stdout
    assert "Topic: /chatter | Type: std_msgs/msg/String | Count: 20" in info.stdout


@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["run", "arm_tools", "nope"], "no executable 'nope' in package 'arm_tools'"),
        (["run", "no_such_pkg", "x"], "package 'no_such_pkg' not found"),
        (["run", "arm_tools", "armctl", "--ros-args", "--bogus"], "unknown --ros-args"),
        (
            ["run", "arm_tools", "armctl", "--ros-args", "--params-file", "/nonexistent.yaml"],
            "cannot read params file",
        ),
        (["topic", "pub", "/x", "foo_msgs/msg/Nope", "{}"], "unknown message type"),
        (["topic", "pub", "/x", "std_msgs/msg/String", "{nope: 1}"], "has no field 'nope'"),
        (["topic", "echo", "/x", "bad/type/name/x"], "invalid type name"),
        (["service", "call", "/x", "std_srvs/srv/Nope", "{}"], "unknown service type"),
        (["bag", "info", "/nonexistent/bag"], "no bag at"),
    ],
)
def test_cli_bad_input_exits_2(
    args: list[str], text: str, dds_env: Any, capsys: pytest.CaptureFixture[str]
) -> None:
    from arm_tools.cli import main

    # In-process (the errors come before any exec or DDS traffic); one subprocess case below.
    assert main(args) == 2
    assert text in capsys.readouterr().err


def test_cli_bad_input_exit_code_in_a_process(armctl: Any, dds_env: Any) -> None:
    out = subprocess.run(
        armctl("topic", "pub", "/x", "foo_msgs/msg/Nope", "{}"),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2
    assert "armctl: error: unknown message type 'foo_msgs/msg/Nope'" in out.stderr


@pytest.mark.dds
def test_topic_echo_once_and_list(spawn: Any, armctl: Any, dds_env: Any) -> None:
    spawn(armctl("topic", "pub", "-r", "20", "/chatter", "std_msgs/msg/String", "{data: hey}"))
    echo = subprocess.run(
        armctl("topic", "echo", "--once", "/chatter"),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert echo.returncode == 0, echo.stderr
    assert echo.stdout == "data: hey\n---\n"
    listing = subprocess.run(
        armctl("topic", "list", "-t", "--spin-time", "2"),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert "/chatter [std_msgs/msg/String]" in listing.stdout.splitlines()


@pytest.mark.dds
def test_node_and_service_list(spawn: Any, probe: Any, armctl: Any, dds_env: Any) -> None:
    spawn(probe("server", "-r", "__ns:=/sim")).read_json(want="ready")
    nodes = subprocess.run(
        armctl("node", "list"), env=dds_env, capture_output=True, text=True, timeout=30
    )
    assert nodes.stdout.splitlines() == ["/sim/probe"]  # from ros_discovery_info
    services = subprocess.run(
        armctl("service", "list", "-t"), env=dds_env, capture_output=True, text=True, timeout=30
    )
    assert "/sim/set_state [arm_interfaces/srv/SetState]" in services.stdout.splitlines()


@pytest.mark.dds
def test_param_verbs(spawn: Any, probe: Any, armctl: Any, dds_env: Any) -> None:
    spawn(probe("server")).read_json(want="ready")

    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            armctl("param", *args), env=dds_env, capture_output=True, text=True, timeout=30
        )

    assert run("list", "/probe").stdout.splitlines() == ["  use_sim_time"]
    assert run("get", "/probe", "use_sim_time").stdout == "Boolean value is: False\n"
    assert run("set", "/probe", "use_sim_time", "true").stdout == "Set parameter successful\n"
    assert run("get", "/probe", "use_sim_time").stdout == "Boolean value is: True\n"
    wrong = run("set", "/probe", "use_sim_time", "3")
    assert wrong.returncode == 1 and "is of type {BOOL}" in wrong.stdout
    missing = run("get", "/nobody", "x", "--timeout", "0.5")
    assert missing.returncode == 1 and "Node not found: /nobody" in missing.stderr


def test_crashed_bag_is_recoverable(tmp_path: Path) -> None:
    import sys

    src, dst = tmp_path / "crashed", tmp_path / "rescued"
    script = (
        "import os\n"
        "from arm_tools.bag import BagWriter\n"
        "from arm_tools.embedded.messages import get_message\n"
        "from arm_tools.embedded.qos import qos_profile_sensor_data\n"
        f"bag = BagWriter({str(src)!r}, flush_period_s=0.0)\n"
        "bag.add_topic('/x', 'std_msgs/msg/String', qos_profile_sensor_data)\n"
        "for i in range(50):\n"
        "    bag.write('/x', 1000 + i, get_message('std_msgs/msg/String')(data=str(i)))\n"
        "os._exit(9)  # no close(): no footer, no metadata.yaml\n"
    )
    assert subprocess.run([sys.executable, "-c", script], timeout=60).returncode == 9
    assert not (src / "metadata.yaml").exists()
    from arm_tools.bag_recover import recover

    assert recover(src, dst) == 50
    with BagReader(dst) as reader:
        got = [(t, m.data) for _, t, m in reader.messages()]
        assert reader.topics()["/x"].qos[0].reliability.name == "BEST_EFFORT"
    assert got == [(1000 + i, str(i)) for i in range(50)]


def test_run_execs_the_console_script(armctl: Any, dds_env: Any) -> None:
    # `armctl run arm_tools armctl ...` replaces itself with the package's `armctl` script.
    out = subprocess.run(
        armctl("run", "arm_tools", "armctl", "bag", "info", "/nonexistent/x"),
        env=dds_env,
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert out.returncode == 2
    assert "armctl: error: no bag at '/nonexistent/x'" in out.stderr


@pytest.mark.dds
def test_play_with_clock_and_loop(tmp_path: Path, armctl: Any, dds_env: Any) -> None:
    from arm_tools.embedded import api

    bag_dir = tmp_path / "bag"
    String = get_message("std_msgs/msg/String")
    start = 1_000_000_000_000
    with BagWriter(bag_dir) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(5):
            bag.write("/chatter", start + i * 100_000_000, String(data=str(i)))  # 0.4 s of bag

    context = api.Context()
    api.init(args=[], context=context)
    try:
        node = api.Node("listener", context=context)
        clocks: list[int] = []
        chatter: list[str] = []
        node.create_subscription(
            get_message("rosgraph_msgs/msg/Clock"),
            "/clock",
            lambda m: clocks.append(m.clock.sec * 1_000_000_000 + m.clock.nanosec),
            api.qos_profile_sensor_data,  # /clock is best effort, as rosbag2 plays it
        )
        node.create_subscription(String, "/chatter", lambda m: chatter.append(m.data), 100)
        play = subprocess.Popen(
            armctl(
                "bag",
                "play",
                str(bag_dir),
                "--clock",
                "50",
                "--loop",
                "--wait-for-subscribers",
                "1",
            ),
            env=dds_env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            start_new_session=True,
        )
        try:
            deadline = time.monotonic() + 20
            while len(chatter) < 10 and time.monotonic() < deadline:
                api.spin_once(node, timeout_sec=0.1)
        finally:
            play.send_signal(2)
            assert play.wait(timeout=10) in (0, 130)
    finally:
        context.try_shutdown()
    assert chatter[:10] == [str(i % 5) for i in range(10)]  # --loop starts over
    assert len(clocks) >= 10
    assert all(start <= c <= start + 500_000_000 for c in clocks)  # bag time, not wall time
