"""SIGINT/SIGTERM end every armctl verb with exit 0 and no traceback; bags stay readable."""

from __future__ import annotations

import signal
import time
from pathlib import Path
from typing import Any

import pytest
from arm_tools.bag import BagWriter
from rosbags.rosbag2 import Reader
from std_msgs.msg import String

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]
SIGNALS = [signal.SIGINT, signal.SIGTERM]


def _assert_clean(proc: Any, signum: int) -> tuple[str, str]:
    proc.signal(signum)
    start = time.monotonic()
    code, out, err = proc.finish(timeout=15)
    assert code == 0, (code, err)
    assert "Traceback" not in err and "Failed to publish log message" not in err, err
    assert time.monotonic() - start < 5.0  # prompt: the loops stop between slices
    return out, err


def _make_bag(path: Path) -> Path:
    with BagWriter(path) as bag:
        bag.add_topic("/chatter", "std_msgs/msg/String")
        for i in range(20):
            bag.write("/chatter", 1_000_000_000 + i * 100_000_000, String(data=str(i)))
    return path


@pytest.mark.parametrize("signum", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_verbs_while_running(signum: int, tmp_path: Path, spawn: Any, probe: Any,
                             armctl: Any) -> None:
    """Each verb signalled in its steady state (receiving, publishing, waiting)."""
    spawn(probe("talker")).read_json("ready")
    bag = _make_bag(tmp_path / "src_bag")
    cases = {
        "echo": (armctl("topic", "echo", "/joint_states"), "---"),
        "hz": (armctl("topic", "hz", "/joint_states"), "average rate"),
        "pub": (armctl("topic", "pub", "-r", "20", "/x", "std_msgs/msg/String", "{data: a}"),
                "publishing #2"),
        "record": (armctl("bag", "record", "-o", str(tmp_path / "rec"), "/joint_states"),
                   "Subscribed to topic '/joint_states'"),
        "play": (armctl("bag", "play", str(bag), "--loop", "--clock"), None),
        "echo-waiting-for-type": (armctl("topic", "echo", "/nobody", "--timeout", "60"), None),
        "call-waiting": (armctl("service", "call", "/nobody", "std_srvs/srv/Trigger",
                                "--timeout", "60"), "waiting for service"),
        "param-waiting": (armctl("param", "get", "/nobody", "x", "--timeout", "60"), None),
    }
    procs = {name: (spawn(argv), marker) for name, (argv, marker) in cases.items()}
    for name, (proc, marker) in procs.items():
        if marker is not None:
            proc.read_line(timeout=30, match=lambda line, m=marker: m in line)
        else:
            time.sleep(2.0 if name == "play" else 0.5)
    for name, (proc, _marker) in procs.items():
        try:
            _assert_clean(proc, signum)
        except AssertionError as exc:
            raise AssertionError(f"armctl {name}: {exc}") from exc
    with Reader(tmp_path / "rec") as reader:  # closed by the signal: complete and readable
        assert reader.message_count > 0
        assert sum(1 for _ in reader.messages()) == reader.message_count


def _wait_for_own_handlers(pid: int, timeout: float = 20.0) -> None:
    """Until armctl's code has its SIGTERM handler in place (bit 15 of SigCgt in /proc).

    Before that only the interpreter's own start-up runs (site, the wheels' bootstrapper,
    runpy), where signals keep their default actions: not the project's to handle.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        status = Path(f"/proc/{pid}/status").read_text()
        caught = int(next(line.split()[1] for line in status.splitlines()
                          if line.startswith("SigCgt:")), 16)
        if caught & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.002)
    raise AssertionError("armctl never installed its signal handlers")


@pytest.mark.parametrize("signum", SIGNALS, ids=["SIGINT", "SIGTERM"])
def test_record_signalled_at_any_moment(signum: int, tmp_path: Path, spawn: Any, probe: Any,
                                        armctl: Any) -> None:
    """From armctl's first line (imports, rclpy init, discovery) to recording: always exit 0,
    and whenever the bag was created it is complete."""
    spawn(probe("talker")).read_json("ready")
    for i, delay in enumerate((0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.8, 1.2, 1.8)):
        out = tmp_path / f"bag{i}"
        proc = spawn(armctl("bag", "record", "-o", str(out), "/joint_states"))
        _wait_for_own_handlers(proc.popen.pid)
        time.sleep(delay)
        try:
            _assert_clean(proc, signum)
        except AssertionError as exc:
            raise AssertionError(f"signal {delay} s after the handlers: {exc}") from exc
        if out.exists():
            with Reader(out) as reader:
                assert sum(1 for _ in reader.messages()) == reader.message_count
