"""Benchmark: the embedded runtime against raw cyclonedds-python with hand-written IdlStructs.

Same run, same machine, loopback only (the shipped Cyclone config), separate processes:

1. JointState pub/sub at 1 kHz (publisher paced by the same sleep loop in both cases): received
   rate, latency p50/p99 (receive wall time minus the stamp set just before publishing), CPU
   time per message in the publisher and in the subscriber;
2. the same unpaced (as fast as the publisher can go) for throughput;
3. service round trip (sequential request/response, as a lockstep loop does): p50/p99.

Prints a table of medians over interleaved repetitions and the runtime/raw ratios (target: at
most 1.5). Not part of the test suite;
``python bench/bench_runtime.py [--seconds S] [--calls N] [--repeat R]``.
"""

# No "from __future__ import annotations": cyclonedds resolves IdlStruct annotations at run time.
# mypy: disable-error-code="type-arg,arg-type"
import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

from arm_tools.embedded.dds import ensure_dds_config
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import float64, int32, int64, sequence, uint32, uint64

JOINTS = ["shoulder", "elbow"]


# ----------------------------------------------------------------- hand-written raw types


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
class SetStateReq_(IdlStruct, typename="arm_interfaces::srv::dds_::SetState_Request_"):
    client_guid: uint64
    sequence_number: int64
    position: sequence[float64]
    velocity: sequence[float64]


@dataclass
class SetStateRep_(IdlStruct, typename="arm_interfaces::srv::dds_::SetState_Response_"):
    client_guid: uint64
    sequence_number: int64
    success: bool
    message: str


def _emit(**fields: Any) -> None:
    print(json.dumps(fields), flush=True)


def _pace(rate: float, seconds: float) -> Any:
    """Yield at ``rate`` Hz for ``seconds`` (rate 0: as fast as possible)."""
    period = 1.0 / rate if rate else 0.0
    start = time.monotonic()
    next_t = start
    while time.monotonic() - start < seconds:
        yield
        if period:
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                time.sleep(delay)


def _percentile(values: list[float], q: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


# ----------------------------------------------------------------- raw roles


def _raw_qos() -> Any:
    from cyclonedds.qos import Policy, Qos
    from cyclonedds.util import duration

    return Qos(
        Policy.Reliability.Reliable(duration(infinite=True)),
        Policy.History.KeepLast(10),
        Policy.Durability.Volatile,
    )


def raw_pub(rate: float, seconds: float) -> None:
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    writer = DataWriter(dp, Topic(dp, "rt/joint_states", JointState_), qos=_raw_qos())
    while not writer.get_matched_subscriptions():
        time.sleep(0.01)
    time.sleep(0.3)
    cpu0, n = time.process_time(), 0
    for _ in _pace(rate, seconds):
        n += 1
        now = time.time_ns()
        stamp = Time_(now // 1_000_000_000, now % 1_000_000_000)
        writer.write(JointState_(Header_(stamp, ""), JOINTS, [0.1 * n, 0.2], [0.0, 0.0], []))
    _emit(sent=n, cpu_us=(time.process_time() - cpu0) / n * 1e6)
    time.sleep(0.5)


def raw_sub(seconds: float) -> None:
    from cyclonedds.core import ReadCondition, SampleState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    reader = DataReader(dp, Topic(dp, "rt/joint_states", JointState_), qos=_raw_qos())
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any))
    _emit(ready=True)
    lat: list[float] = []
    first = last = 0.0
    cpu0 = 0.0
    deadline = time.monotonic() + seconds + 10
    while time.monotonic() < deadline:
        ws.wait(100_000_000)
        for sample in reader.take(256):
            if not isinstance(sample, JointState_):
                continue  # InvalidSample: the writer left
            now = time.time_ns()
            if not lat:
                first, cpu0 = time.monotonic(), time.process_time()
            stamp = sample.header.stamp
            lat.append((now - stamp.sec * 1_000_000_000 - stamp.nanosec) / 1e3)
            last = time.monotonic()
        if lat and time.monotonic() - last > 1.0:
            break
    _report(lat, first, last, cpu0)


def raw_server() -> None:
    from cyclonedds.core import ReadCondition, SampleState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    reader = DataReader(dp, Topic(dp, "rq/set_stateRequest", SetStateReq_), qos=_raw_qos())
    writer = DataWriter(dp, Topic(dp, "rr/set_stateReply", SetStateRep_), qos=_raw_qos())
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any))
    _emit(ready=True)
    idle_since = time.monotonic()
    while time.monotonic() - idle_since < 5.0:
        ws.wait(100_000_000)
        for req in reader.take(64):
            if not isinstance(req, SetStateReq_):
                continue
            idle_since = time.monotonic()
            ok = len(req.position) == len(req.velocity)
            writer.write(SetStateRep_(req.client_guid, req.sequence_number, ok, "ok"))


def raw_client(calls: int) -> None:
    from cyclonedds.core import ReadCondition, SampleState, WaitSet
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    writer = DataWriter(dp, Topic(dp, "rq/set_stateRequest", SetStateReq_), qos=_raw_qos())
    reader = DataReader(dp, Topic(dp, "rr/set_stateReply", SetStateRep_), qos=_raw_qos())
    ws = WaitSet(dp)
    ws.attach(ReadCondition(reader, SampleState.Any))
    while not (writer.get_matched_subscriptions() and reader.get_matched_publications()):
        time.sleep(0.01)
    time.sleep(0.3)
    guid = writer.instance_handle & 0xFFFFFFFFFFFFFFFF
    rtt: list[float] = []
    cpu0 = time.process_time()
    for seq in range(1, calls + 1):
        t0 = time.perf_counter()
        writer.write(SetStateReq_(guid, seq, [0.1, 0.2], [0.0, 0.0]))
        done = False
        while not done:
            ws.wait(1_000_000_000)
            for rep in reader.take(16):
                if not isinstance(rep, SetStateRep_):
                    continue
                done = done or (rep.client_guid == guid and rep.sequence_number == seq)
        rtt.append((time.perf_counter() - t0) * 1e6)
    _emit(
        rtt_p50=_percentile(rtt, 0.5),
        rtt_p99=_percentile(rtt, 0.99),
        cpu_us=(time.process_time() - cpu0) / calls * 1e6,
    )


# ----------------------------------------------------------------- runtime roles


def rt_pub(rate: float, seconds: float) -> None:
    from arm_tools import rclpy_api as rclpy

    rclpy.init(args=[])
    node = rclpy.Node("bench_pub")
    JointState = rclpy.get_message("sensor_msgs/msg/JointState")
    pub = node.create_publisher(JointState, "/joint_states", 10)
    pub.wait_for_subscribers(1, 30.0)
    time.sleep(0.3)
    clock = node.get_clock()
    cpu0, n = time.process_time(), 0
    for _ in _pace(rate, seconds):
        n += 1
        msg = JointState(name=JOINTS, position=[0.1 * n, 0.2], velocity=[0.0, 0.0])
        msg.header.stamp = clock.now().to_msg()
        pub.publish(msg)
    _emit(sent=n, cpu_us=(time.process_time() - cpu0) / n * 1e6)
    time.sleep(0.5)
    node.destroy_node()
    rclpy.shutdown()


def rt_sub(seconds: float) -> None:
    from arm_tools import rclpy_api as rclpy

    rclpy.init(args=[])
    node = rclpy.Node("bench_sub")
    JointState = rclpy.get_message("sensor_msgs/msg/JointState")
    lat: list[float] = []
    marks = {"first": 0.0, "last": 0.0, "cpu0": 0.0}

    def on_msg(msg: Any) -> None:
        now = time.time_ns()
        if not lat:
            marks["first"], marks["cpu0"] = time.monotonic(), time.process_time()
        stamp = msg.header.stamp
        lat.append((now - stamp.sec * 1_000_000_000 - stamp.nanosec) / 1e3)
        marks["last"] = time.monotonic()

    node.create_subscription(JointState, "/joint_states", on_msg, 10)
    executor = rclpy.SingleThreadedExecutor()  # what rclpy.spin(node) uses
    executor.add_node(node)
    _emit(ready=True)
    deadline = time.monotonic() + seconds + 10
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        if lat and time.monotonic() - marks["last"] > 1.0:
            break
    _report(lat, marks["first"], marks["last"], marks["cpu0"])
    node.destroy_node()
    rclpy.shutdown()


def rt_server() -> None:
    from arm_tools import rclpy_api as rclpy

    rclpy.init(args=[])
    node = rclpy.Node("bench_server")
    SetState = rclpy.get_service("arm_interfaces/srv/SetState")
    seen = {"t": time.monotonic()}

    def serve(req: Any, resp: Any) -> Any:
        seen["t"] = time.monotonic()
        resp.success = len(req.position) == len(req.velocity)
        resp.message = "ok"
        return resp

    node.create_service(SetState, "/set_state", serve)
    executor = rclpy.SingleThreadedExecutor()
    executor.add_node(node)
    _emit(ready=True)
    while time.monotonic() - seen["t"] < 5.0:
        executor.spin_once(timeout_sec=0.1)
    node.destroy_node()
    rclpy.shutdown()


def rt_client(calls: int) -> None:
    from arm_tools import rclpy_api as rclpy

    rclpy.init(args=[])
    node = rclpy.Node("bench_client")
    SetState = rclpy.get_service("arm_interfaces/srv/SetState")
    client = node.create_client(SetState, "/set_state")
    client.wait_for_service(timeout_sec=30.0)
    time.sleep(0.3)
    rtt: list[float] = []
    cpu0 = time.process_time()
    for _ in range(calls):
        t0 = time.perf_counter()
        future = client.call_async(SetState.Request(position=[0.1, 0.2], velocity=[0.0, 0.0]))
        rclpy.spin_until_future_complete(node, future, timeout_sec=5.0)
        assert future.result().success
        rtt.append((time.perf_counter() - t0) * 1e6)
    _emit(
        rtt_p50=_percentile(rtt, 0.5),
        rtt_p99=_percentile(rtt, 0.99),
        cpu_us=(time.process_time() - cpu0) / calls * 1e6,
    )
    node.destroy_node()
    rclpy.shutdown()


def _report(lat: list[float], first: float, last: float, cpu0: float) -> None:
    n = len(lat)
    span = max(last - first, 1e-9)
    _emit(
        received=n,
        rate=(n - 1) / span if n > 1 else 0.0,
        p50_us=_percentile(lat, 0.5),
        p99_us=_percentile(lat, 0.99),
        cpu_us=(time.process_time() - cpu0) / max(n, 1) * 1e6,
    )


# ----------------------------------------------------------------- orchestration


def _child(role: str, *args: str, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, __file__, "--role", role, *args],
        env=env,
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )


def _read(proc: subprocess.Popen[str], key: str, timeout: float = 60.0) -> dict[str, Any]:
    assert proc.stdout is not None
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        data = json.loads(line)
        if key in data:
            return dict(data)
    raise RuntimeError(f"child gave no {key!r}")


def _pair(kind: str, rate: float, seconds: float, env: dict[str, str]) -> dict[str, Any]:
    sub = _child(f"{kind}_sub", str(seconds), env=env)
    pub = None
    try:
        _read(sub, "ready")
        pub = _child(f"{kind}_pub", str(rate), str(seconds), env=env)
        sent = _read(pub, "sent")
        got = _read(sub, "received")
        return {"pub_cpu_us": sent["cpu_us"], "sent": sent["sent"], **got}
    finally:
        for proc in (sub, pub):
            if proc is not None:
                proc.kill()
                proc.wait()


def _service(kind: str, calls: int, env: dict[str, str]) -> dict[str, Any]:
    server = _child(f"{kind}_server", env=env)
    client = None
    try:
        _read(server, "ready")
        client = _child(f"{kind}_client", str(calls), env=env)
        return _read(client, "rtt_p50", timeout=120)
    finally:
        for proc in (server, client):
            if proc is not None:
                proc.kill()
                proc.wait()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="duration of each pub/sub run")
    parser.add_argument("--calls", type=int, default=2000, help="service calls per run")
    parser.add_argument("--repeat", type=int, default=3, help="interleaved runs (median kept)")
    parser.add_argument("--role", help=argparse.SUPPRESS)
    parser.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    args = parser.parse_args()
    ensure_dds_config()
    if args.role:
        roles: dict[str, Any] = {
            "raw_pub": lambda: raw_pub(float(args.rest[0]), float(args.rest[1])),
            "raw_sub": lambda: raw_sub(float(args.rest[0])),
            "raw_server": raw_server,
            "raw_client": lambda: raw_client(int(args.rest[0])),
            "rt_pub": lambda: rt_pub(float(args.rest[0]), float(args.rest[1])),
            "rt_sub": lambda: rt_sub(float(args.rest[0])),
            "rt_server": rt_server,
            "rt_client": lambda: rt_client(int(args.rest[0])),
        }
        roles[args.role]()
        return 0

    env = dict(os.environ)
    env.setdefault("ROS_DOMAIN_ID", str(150 + os.getpid() % 80))
    env["ARM_RUNTIME"] = "embedded"
    # Interleave raw and runtime runs and keep the median of each metric, so that load from
    # other processes on the machine hits both sides alike.
    runs: dict[str, list[dict[str, Any]]] = {}
    for _ in range(args.repeat):
        for kind in ("raw", "rt"):
            runs.setdefault(f"{kind}_1khz", []).append(_pair(kind, 1000.0, args.seconds, env))
            runs.setdefault(f"{kind}_max", []).append(_pair(kind, 0.0, args.seconds, env))
            runs.setdefault(f"{kind}_srv", []).append(_service(kind, args.calls, env))
    results = {
        case: {key: _percentile([r[key] for r in rs], 0.5) for key in rs[0]}
        for case, rs in runs.items()
    }

    print(f"{'metric':38s} {'raw':>12s} {'runtime':>12s} {'ratio':>8s}")
    rows = [
        ("1 kHz: received rate (msg/s)", "1khz", "rate"),
        ("1 kHz: latency p50 (us)", "1khz", "p50_us"),
        ("1 kHz: latency p99 (us)", "1khz", "p99_us"),
        ("1 kHz: publisher CPU per msg (us)", "1khz", "pub_cpu_us"),
        ("1 kHz: subscriber CPU per msg (us)", "1khz", "cpu_us"),
        ("unpaced: received rate (msg/s)", "max", "rate"),
        ("unpaced: publisher CPU per msg (us)", "max", "pub_cpu_us"),
        ("unpaced: subscriber CPU per msg (us)", "max", "cpu_us"),
        ("service: round trip p50 (us)", "srv", "rtt_p50"),
        ("service: round trip p99 (us)", "srv", "rtt_p99"),
        ("service: client CPU per call (us)", "srv", "cpu_us"),
    ]
    for label, case, key in rows:
        raw, ours = results[f"raw_{case}"][key], results[f"rt_{case}"][key]
        ratio = ours / raw if raw else float("nan")
        print(f"{label:38s} {raw:12.1f} {ours:12.1f} {ratio:8.2f}")
    print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
