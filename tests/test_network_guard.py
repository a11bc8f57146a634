"""Nothing the graph sends leaves the loopback interface, with the project's defaults.

Fast DDS announces participants by multicast on every interface unless
``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise. The test runs sim_node and a plain rclpy
subscriber inside a network namespace of its own whose only other interface is one end of a
veth pair into a second namespace of its own (both made and removed here, addresses in
10.213.0.0/30): whatever the nodes send off loopback shows up in that interface's TX counter in
``/proc/net/dev``, and goes nowhere but the test's own namespace. IPv6 is off on that link so
the kernel's own neighbour discovery does not count.

- With the environment the project gives every process (LOCALHOST unless the caller chose a
  range), the counter must not move while the nodes talk to each other.
- Control: with ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` the same run must move it, which shows
  the guard sees discovery traffic at all.

Needs root and iproute2 (``ip netns``); skipped otherwise.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros

PEER = Path(__file__).parent / "peers" / "count_joint_states.py"
RUN_S = 4.0


def _ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


@pytest.fixture
def netns() -> Iterator[str]:
    if os.geteuid() != 0 or shutil.which("ip") is None:
        pytest.skip("needs root and iproute2 to make a private network namespace")
    name = f"armguard{os.getpid() % 100000}"
    sink = f"{name}s"
    try:
        _ip("netns", "add", name)
        _ip("netns", "add", sink)
    except subprocess.CalledProcessError as exc:
        pytest.skip(f"cannot create network namespaces here: {exc.stderr!r}")
    try:
        for ns in (name, sink):
            subprocess.run(["ip", "netns", "exec", ns, "sysctl", "-q", "-w",
                            "net.ipv6.conf.all.disable_ipv6=1",
                            "net.ipv6.conf.default.disable_ipv6=1"],
                           check=True, capture_output=True, timeout=10)
            _ip("-n", ns, "link", "set", "lo", "up")
        _ip("link", "add", "vguard0", "netns", name, "type", "veth", "peer", "name", "vguard1",
            "netns", sink)
        _ip("-n", name, "addr", "add", "10.213.0.1/30", "dev", "vguard0")
        _ip("-n", sink, "addr", "add", "10.213.0.2/30", "dev", "vguard1")
        _ip("-n", name, "link", "set", "vguard0", "up")
        _ip("-n", sink, "link", "set", "vguard1", "up")
        yield name
    finally:
        for ns in (name, sink):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)


def _tx_packets(ns: str) -> dict[str, int]:
    """TX packets of every interface but lo, read inside the namespace."""
    text = subprocess.run(["ip", "netns", "exec", ns, "cat", "/proc/net/dev"], check=True,
                          capture_output=True, text=True, timeout=10).stdout
    out = {}
    for line in text.splitlines()[2:]:
        iface, _, data = line.partition(":")
        fields = data.split()
        if iface.strip() != "lo" and len(fields) >= 10:
            out[iface.strip()] = int(fields[9])
    return out


def _run_graph(ns: str, env: dict[str, str]) -> tuple[dict[str, int], int]:
    """sim_node + a plain subscriber for RUN_S s; (TX packets sent, JointStates received)."""
    before = _tx_packets(ns)
    netns_exec = ["ip", "netns", "exec", ns]
    sim = subprocess.Popen([*netns_exec, sys.executable, "-m", "arm_sim.sim_node"], env=env,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        peer = subprocess.run([*netns_exec, sys.executable, str(PEER), str(RUN_S)], env=env,
                              capture_output=True, text=True, timeout=60)
    finally:
        sim.terminate()
        _out, err = sim.communicate(timeout=20)
    assert sim.returncode == 0, err
    assert peer.returncode == 0, peer.stderr
    received = int(peer.stdout.split()[0])
    after = _tx_packets(ns)
    return {k: after[k] - before.get(k, 0) for k in after}, received


def test_no_packet_leaves_loopback_with_the_project_defaults(
        netns: str, ros_env: dict[str, str]) -> None:
    sent, received = _run_graph(netns, ros_env)
    assert received > 100, "the nodes must actually talk during the measurement"
    assert sent == {"vguard0": 0}, f"packets sent off loopback: {sent}"


def test_guard_sees_discovery_when_the_range_is_opened(
        netns: str, ros_env: dict[str, str]) -> None:
    env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    time.sleep(0.1)
    sent, received = _run_graph(netns, env)
    assert received > 100
    assert sent["vguard0"] > 0, "SUBNET discovery should multicast on the veth"
