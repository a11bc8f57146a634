"""The embedded Node API in one process: parameters, executors, clients, timers, seam."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from arm_tools.embedded import api
from arm_tools.errors import (
    InvalidParameterTypeException,
    NotInitializedException,
    ParameterAlreadyDeclaredException,
    ParameterNotDeclaredException,
)

pytestmark = [pytest.mark.dds, pytest.mark.timeout(60)]


@pytest.fixture
def ctx(dds_env: dict[str, str]) -> Iterator[Any]:
    context = api.Context()
    api.init(args=["prog", "--ros-args", "-p", "gain:=2.0", "-p", "mode:=fast"], context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


def test_parameters_api(ctx: Any) -> None:
    node = api.Node("params", context=ctx)
    assert node.declare_parameter("gain", 1.0).value == 2.0  # override from --ros-args
    assert node.declare_parameter("other", [1, 2]).value == [1, 2]
    with pytest.raises(ParameterAlreadyDeclaredException):
        node.declare_parameter("gain", 3.0)
    with pytest.raises(InvalidParameterTypeException, match="declared as INTEGER"):
        node.declare_parameter("mode", 1)
    with pytest.raises(ParameterNotDeclaredException):
        node.get_parameter("nope")
    assert node.get_parameter("use_sim_time").value is False

    seen: list[list[str]] = []

    def veto(params: list[Any]) -> Any:
        seen.append([p.name for p in params])
        ok = all(p.name != "gain" or p.value >= 0 for p in params)
        return api.SetParametersResult(successful=ok, reason="" if ok else "gain < 0")

    node.add_on_set_parameters_callback(veto)
    (ok,) = node.set_parameters([api.Parameter("gain", value=5.0)])
    assert ok.successful and node.get_parameter("gain").value == 5.0
    (bad,) = node.set_parameters([api.Parameter("gain", value=-1.0)])
    assert not bad.successful and bad.reason == "gain < 0"
    assert node.get_parameter("gain").value == 5.0
    (wrong,) = node.set_parameters([api.Parameter("gain", value="x")])
    assert not wrong.successful and "Wrong parameter type" in wrong.reason
    assert seen == [["gain"], ["gain"]]
    assert node.get_parameters_by_prefix("")["gain"].value == 5.0


def test_undeclared_and_automatic_overrides(ctx: Any) -> None:
    node = api.Node(
        "auto",
        context=ctx,
        allow_undeclared_parameters=True,
        automatically_declare_parameters_from_overrides=True,
        parameter_overrides=[api.Parameter("extra", value=True)],
    )
    assert node.get_parameter("mode").value == "fast"
    assert node.get_parameter("extra").value is True
    assert node.get_parameter("missing").type_ == api.Parameter.Type.NOT_SET


def test_client_call_without_spinning_and_from_callbacks(ctx: Any) -> None:
    server = api.Node("server", context=ctx)
    Trigger = api.get_service("std_srvs/srv/Trigger")
    server.create_service(Trigger, "trigger", lambda req, resp: Trigger.Response(success=True))
    spinner = api.SingleThreadedExecutor(context=ctx)
    spinner.add_node(server)
    thread = threading.Thread(target=spinner.spin, daemon=True)
    thread.start()

    node = api.Node("caller", context=ctx)
    client = node.create_client(Trigger, "trigger")
    assert client.wait_for_service(timeout_sec=5.0)
    assert client.call(Trigger.Request(), timeout_sec=5.0).success  # nobody spins `node`

    results: list[bool] = []
    group = api.ReentrantCallbackGroup()

    def tick() -> None:
        timer.cancel()
        results.append(client.call(Trigger.Request(), timeout_sec=5.0).success)

    timer = node.create_timer(0.01, tick, callback_group=group)
    executor = api.MultiThreadedExecutor(num_threads=2, context=ctx)
    executor.add_node(node)
    deadline = time.monotonic() + 5
    while not results and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
    assert results == [True]
    executor.shutdown()
    spinner.shutdown()
    thread.join(timeout=5)


def test_call_timeout_and_wrong_request(ctx: Any) -> None:
    node = api.Node("lonely", context=ctx)
    Trigger = api.get_service("std_srvs/srv/Trigger")
    client = node.create_client(Trigger, "nobody_home")
    assert client.wait_for_service(timeout_sec=0.2) is False
    with pytest.raises(TimeoutError):
        client.call(Trigger.Request(), timeout_sec=0.2)
    with pytest.raises(TypeError, match="expects std_srvs/srv/Trigger_Request"):
        client.call_async(Trigger.Response())
    publisher = node.create_publisher(api.get_message("std_msgs/msg/String"), "x", 10)
    with pytest.raises(TypeError, match="expects std_msgs/msg/String"):
        publisher.publish(Trigger.Request())


def test_timer_cancel_reset_and_spin_until_future(ctx: Any) -> None:
    node = api.Node("timers", context=ctx)
    ticks: list[int] = []
    timer = node.create_timer(0.01, lambda: ticks.append(1))
    future = api.Future()
    node.create_timer(0.1, lambda: future.set_result("done"))
    api.spin_until_future_complete(node, future, timeout_sec=5.0)
    assert future.result() == "done"
    assert 5 <= len(ticks) <= 14
    timer.cancel()
    count = len(ticks)
    api.spin_once(node, timeout_sec=0.05)
    assert len(ticks) == count and timer.is_canceled()
    timer.reset()
    api.spin_until_future_complete(node, api.Future(), timeout_sec=0.1)
    assert len(ticks) > count
    stamp = node.get_clock().now().to_msg()
    assert abs(stamp.sec - time.time()) < 5


def test_shutdown_semantics(dds_env: dict[str, str]) -> None:
    context = api.Context()
    with pytest.raises(NotInitializedException):
        api.Node("early", context=context)
    api.init(args=[], context=context)
    node = api.Node("n", context=context)
    assert api.ok(context=context)
    api.shutdown(context=context)
    assert not api.ok(context=context)
    assert node._destroyed
    with pytest.raises(RuntimeError):
        api.shutdown(context=context)


def test_seam_prefers_real_rclpy_and_honours_override(tmp_path: Path) -> None:
    """With a (fake) rclpy importable the seam uses it, unless ARM_RUNTIME=embedded."""
    fake = tmp_path / "fake"
    modules = {
        "rclpy/__init__.py": "def init(**k): pass\nshutdown = try_shutdown = ok = spin = init\n"
        "spin_once = spin_until_future_complete = init\n",
        "rclpy/node.py": "class Node:\n    FAKE = True\n",
        "rclpy/qos.py": "QoSProfile = ReliabilityPolicy = DurabilityPolicy = object\n"
        "HistoryPolicy = LivelinessPolicy = object\n"
        "qos_profile_sensor_data = qos_profile_system_default = 1\n"
        "qos_profile_services_default = qos_profile_parameters = 1\n",
        "rclpy/executors.py": "SingleThreadedExecutor = MultiThreadedExecutor = object\n"
        "class ExternalShutdownException(Exception): pass\n",
        "rclpy/task.py": "Future = object\n",
        "rclpy/callback_groups.py": "MutuallyExclusiveCallbackGroup = ReentrantCallbackGroup = 1\n",
        "rclpy/parameter.py": "Parameter = object\n",
        "rclpy/time.py": "Time = object\n",
        "rclpy/duration.py": "Duration = object\n",
        "rclpy/clock.py": "Clock = object\n",
        "rclpy/logging.py": "def get_logger(n): return n\n",
        "rcl_interfaces/__init__.py": "",
        "rcl_interfaces/msg.py": "SetParametersResult = object\n",
        "rosidl_runtime_py/__init__.py": "",
        "rosidl_runtime_py/utilities.py": "def get_message(n): return ('real', n)\n"
        "def get_service(n): return ('real', n)\n",
    }
    for rel, text in modules.items():
        path = fake / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    code = (
        "from arm_tools import rclpy_api as r\n"
        "print(r.RUNTIME, r.get_message('std_msgs/msg/String'), getattr(r.Node, 'FAKE', False))"
    )
    for choice, expected in (
        ("auto", "rclpy ('real', 'std_msgs/msg/String') True"),
        ("embedded", "embedded <class 'std_msgs.msg.String'> False"),
    ):
        env = {"PYTHONPATH": str(fake), "ARM_RUNTIME": choice, "PATH": "/usr/bin:/bin"}
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=30
        )
        assert out.stdout.strip() == expected, out.stderr


def test_transient_local_reaches_late_joiner(ctx: Any) -> None:
    String = api.get_message("std_msgs/msg/String")
    latched = api.QoSProfile(depth=1, durability=api.DurabilityPolicy.TRANSIENT_LOCAL)
    api.Node("early", context=ctx).create_publisher(String, "/desc", latched).publish(
        String(data="urdf")
    )
    late_ctx = api.Context()
    api.init(args=[], context=late_ctx)
    try:
        late = api.Node("late", context=late_ctx)
        got: list[Any] = []
        late.create_subscription(String, "/desc", got.append, latched)
        deadline = time.monotonic() + 5
        while not got and time.monotonic() < deadline:
            api.spin_once(late, timeout_sec=0.1)
        assert got == [String(data="urdf")]
    finally:
        late_ctx.try_shutdown()


def test_graph_queries(ctx: Any) -> None:
    node = api.Node("grapher", context=ctx, namespace="/arm")
    node.create_publisher(api.get_message("std_msgs/msg/String"), "chatter", 10)
    assert ("/arm/chatter", ["std_msgs/msg/String"]) in node.get_topic_names_and_types()
    assert node.count_publishers("chatter") == 1 and node.count_subscribers("chatter") == 0
    services = dict(node.get_service_names_and_types())
    assert services["/arm/grapher/get_parameters"] == ["rcl_interfaces/srv/GetParameters"]
    assert ("grapher", "/arm") in node.get_node_names_and_namespaces()


def test_subscription_callback_with_message_info(ctx: Any) -> None:
    node = api.Node("info", context=ctx)
    String = api.get_message("std_msgs/msg/String")
    got: list[tuple[Any, dict[str, int]]] = []

    def on_message(msg: Any, info: dict[str, int]) -> None:
        got.append((msg, info))

    node.create_subscription(String, "/i", on_message, 10)
    publisher = node.create_publisher(String, "/i", 10)
    assert publisher.wait_for_subscribers(1, 5.0)
    before = time.time_ns()
    publisher.publish(String(data="x"))
    deadline = time.monotonic() + 5
    while not got and time.monotonic() < deadline:
        api.spin_once(node, timeout_sec=0.1)
    (msg, info), *_ = got
    assert msg.data == "x"
    assert before <= info["source_timestamp"] <= info["received_timestamp"]


@pytest.mark.parametrize(("reentrant", "overlap"), [(False, False), (True, True)])
def test_multithreaded_executor_honours_callback_groups(
    ctx: Any, reentrant: bool, overlap: bool
) -> None:
    node = api.Node("groups", context=ctx)
    group = api.ReentrantCallbackGroup() if reentrant else api.MutuallyExclusiveCallbackGroup()
    running: list[int] = []
    peak = [0]
    lock = threading.Lock()

    def busy() -> None:
        with lock:
            running.append(1)
            peak[0] = max(peak[0], len(running))
        time.sleep(0.05)
        with lock:
            running.pop()

    for _ in range(2):
        node.create_timer(0.01, busy, callback_group=group)
    executor = api.MultiThreadedExecutor(num_threads=4, context=ctx)
    executor.add_node(node)
    deadline = time.monotonic() + 0.6
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    executor.shutdown()
    assert (peak[0] > 1) is overlap


def test_rate_sleeps_one_period(ctx: Any) -> None:
    node = api.Node("rated", context=ctx)
    rate = node.create_rate(50.0)
    executor = api.SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    try:
        rate.sleep()
        start = time.monotonic()
        for _ in range(5):
            rate.sleep()
        assert 0.06 < time.monotonic() - start < 0.5  # 5 periods of 20 ms, loosely
    finally:
        node.destroy_rate(rate)
        executor.shutdown()
        spinner.join(timeout=5)
