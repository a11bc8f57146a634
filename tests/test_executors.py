"""The executors run_node offers, judged on what the nodes need: wall timers at 1 kHz, services,
sim time from /clock (time source, sim-time timers), and stopping between callbacks.

``events`` (rclpy.experimental.EventsExecutor) is the default of :mod:`arm_tools.node_main`;
``single`` (SingleThreadedExecutor) must pass the same tests. Each test has its own context.
"""

from __future__ import annotations

import time
from collections.abc import Iterator

import pytest
import rclpy
from arm_tools.node_main import StopRequest, make_executor, spin_until
from builtin_interfaces.msg import Time
from rclpy.context import Context
from rclpy.executors import Executor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_srvs.srv import Trigger

pytestmark = pytest.mark.ros


@pytest.fixture(params=["events", "single"])
def setup(request: pytest.FixtureRequest,
          ros_env: dict[str, str]) -> Iterator[tuple[Context, Executor]]:
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    executor = make_executor(request.param, context=context)
    assert type(executor).__name__ == {"events": "EventsExecutor",
                                       "single": "SingleThreadedExecutor"}[request.param]
    try:
        yield context, executor
    finally:
        executor.shutdown(timeout_sec=1.0)
        context.try_shutdown()


def _spin_for(executor: Executor, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def test_wall_timers_keep_their_rate(setup: tuple[Context, Executor]) -> None:
    context, executor = setup
    node = Node("timers", context=context)
    fast: list[float] = []
    slow: list[float] = []
    node.create_timer(0.001, lambda: fast.append(time.monotonic()))
    node.create_timer(0.25, lambda: slow.append(time.monotonic()))
    executor.add_node(node)
    _spin_for(executor, 2.0)
    # 1 kHz for 2 s on a shared 2-core machine: most periods run, none twice.
    assert 1500 <= len(fast) <= 2010, len(fast)
    assert 7 <= len(slow) <= 8, len(slow)
    executor.remove_node(node)
    node.destroy_node()


def test_services_answer_on_the_same_executor(setup: tuple[Context, Executor]) -> None:
    context, executor = setup
    server = Node("server", context=context)
    calls: list[int] = []

    def answer(request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        calls.append(1)
        response.success = True
        response.message = f"call {len(calls)}"
        return response

    server.create_service(Trigger, "/probe/trigger", answer)
    client_node = Node("client", context=context)
    client = client_node.create_client(Trigger, "/probe/trigger")
    executor.add_node(server)
    executor.add_node(client_node)
    deadline = time.monotonic() + 20
    while not client.service_is_ready():
        assert time.monotonic() < deadline, "service never became ready"
        executor.spin_once(timeout_sec=0.05)
    for k in range(1, 101):
        future = client.call_async(Trigger.Request())
        executor.spin_until_future_complete(future, timeout_sec=5.0)
        assert future.done(), f"call {k} unanswered"
        result = future.result()
        assert result is not None and result.success and result.message == f"call {k}"
    assert len(calls) == 100
    for node in (server, client_node):
        executor.remove_node(node)
        node.destroy_node()


def test_sim_time_follows_clock_and_drives_timers(setup: tuple[Context, Executor]) -> None:
    context, executor = setup
    clock_node = Node("clock_source", context=context)
    clock_pub = clock_node.create_publisher(Clock, "/clock", QoSProfile(depth=100))
    listener = Node("sim_time_listener", context=context,
                    parameter_overrides=[Parameter("use_sim_time", value=True)])
    ticks: list[int] = []
    # A 0.1 s timer on sim time: it fires as /clock advances, however fast that is in wall time.
    listener.create_timer(0.1, lambda: ticks.append(listener.get_clock().now().nanoseconds))
    executor.add_node(clock_node)
    executor.add_node(listener)
    deadline = time.monotonic() + 20
    while listener.count_publishers("/clock") < 1 or clock_pub.get_subscription_count() < 1:
        assert time.monotonic() < deadline, "/clock never matched"
        executor.spin_once(timeout_sec=0.05)
    _spin_for(executor, 0.3)
    t_ns = 1_000_000_000
    for _ in range(100):                     # 1 s of sim time in 10 ms steps, ~0.2 s of wall
        t_ns += 10_000_000
        clock_pub.publish(Clock(clock=Time(sec=t_ns // 10**9, nanosec=t_ns % 10**9)))
        _spin_for(executor, 0.002)
    _spin_for(executor, 0.3)
    now = listener.get_clock().now().nanoseconds
    assert now == t_ns, (now, t_ns)
    assert 8 <= len(ticks) <= 11, ticks
    assert all(1_000_000_000 <= t <= t_ns for t in ticks), ticks
    for node in (clock_node, listener):
        executor.remove_node(node)
        node.destroy_node()


def test_spin_until_stops_between_callbacks(setup: tuple[Context, Executor]) -> None:
    context, executor = setup
    node = Node("stopper", context=context)
    stop = StopRequest()
    calls: list[float] = []

    def tick() -> None:
        calls.append(time.monotonic())
        if len(calls) == 50:
            stop.set()          # what SIGINT/SIGTERM do in run_node

    node.create_timer(0.002, tick)
    executor.add_node(node)
    start = time.monotonic()
    spin_until(executor, stop, None)
    assert time.monotonic() - start < 5.0
    assert 50 <= len(calls) <= 52, len(calls)      # no callback runs once the flag is seen
    # done() ends the spin too, and a context shut down from outside ends it at once.
    more = len(calls)
    spin_until(executor, StopRequest(), lambda: len(calls) >= more + 10)
    assert len(calls) >= more + 10
    context.try_shutdown()
    spin_until(executor, StopRequest(), None)      # returns: the context is no longer ok
