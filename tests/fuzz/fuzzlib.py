"""Shared pieces of the fuzz tests: profiles, per-interface counters, a test-process rclpy client.

``ARM_FUZZ_PROFILE`` unset: the short profile (``make test``); ``full``: at least 10 000
generated inputs per interface (``make fuzz``). The counters are printed by
``tests/fuzz/conftest.py`` at the end of the session.
"""

from __future__ import annotations

import itertools
import os
import random
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import HealthCheck, settings

PROFILE = "full" if os.environ.get("ARM_FUZZ_PROFILE", "") == "full" else "short"
FULL_EXAMPLES = 10_000
MEMORY_BOUND_KIB = 64 * 1024   # growth of a node's VmRSS over a whole module
HERE = Path(__file__).parent
RCLPY_TYPE_REFUSALS = ("Static parameter cannot be undeclared", "Wrong parameter type, expected")


def examples(short: int, full: int = FULL_EXAMPLES) -> int:
    return full if PROFILE == "full" else short


def fuzz_settings(short: int, full: int = FULL_EXAMPLES) -> settings:
    """Hypothesis settings of one interface: the profile's count, no deadline (loaded machine),
    no example database (nothing written into the checkout)."""
    return settings(max_examples=examples(short, full), deadline=None, database=None,
                    suppress_health_check=list(HealthCheck), print_blob=True)


@dataclass
class Counts:
    """What one interface went through (printed at the end of the session)."""

    tried: int = 0
    errors: int = 0       # inputs answered with an error (rejected cleanly)
    crashes: int = 0      # a node died, a traceback, an unexpected exception
    hangs: int = 0        # a call not answered within its bound
    nonfinite: int = 0    # non-finite values seen on /joint_states


COUNTS: dict[str, Counts] = {}


def counts(interface: str) -> Counts:
    return COUNTS.setdefault(interface, Counts())


_domains = itertools.count()


def module_domain_id() -> int:
    """A ROS_DOMAIN_ID for one test module's nodes and its test-process context, from the upper
    half of the run's range (``ARM_TEST_DOMAINS``, normalized by the root conftest)."""
    lo, hi = (int(part) for part in os.environ["ARM_TEST_DOMAINS"].split("-"))
    lo += (hi - lo) // 2
    seed = os.getpid() * 13 + next(_domains) * 7 + random.randrange(131)
    return lo + seed % (hi - lo + 1)


def module_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    if not env["ROS_AUTOMATIC_DISCOVERY_RANGE"]:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def rss_kib(pid: int) -> int:
    """VmRSS of a process (KiB), from /proc/PID/status."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError(f"no VmRSS for pid {pid}")


class RosClient:
    """One rclpy context on the module's domain, its node spun in a background thread."""

    def __init__(self, domain: int, name: str) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        while self.context.ok():
            try:
                self.executor.spin_once(timeout_sec=0.05)
            except Exception:   # shutdown races
                if not self.context.ok():
                    return
                raise

    def wait_for_service(self, client: Any, timeout: float) -> None:
        if not client.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"service {client.srv_name} not available in {timeout} s")

    def call(self, client: Any, request: Any, timeout: float) -> Any | None:
        """The response, or None when none came within ``timeout`` s."""
        future = client.call_async(request)
        done = threading.Event()
        future.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout):
            client.remove_pending_request(future)
            return None
        return future.result()

    def close(self) -> None:
        import rclpy
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(5)


@contextmanager
def ros_client(domain: int, name: str) -> Iterator[RosClient]:
    client = RosClient(domain, name)
    try:
        yield client
    finally:
        client.close()


def wait_until(condition: Any, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


# -- rcl_interfaces parameters of every type, for SetParameters ------------------------------
def parameter_values() -> Any:
    """A strategy of rcl_interfaces/ParameterValue of every type (NOT_SET included), with
    out-of-range and non-finite numbers."""
    from hypothesis import strategies as st
    from rcl_interfaces.msg import ParameterType, ParameterValue

    floats = st.floats(allow_nan=True, allow_infinity=True) | st.sampled_from(
        [1e308, -1e308, 0.0, -1.0, 1e-300])
    ints = st.integers(-2**63, 2**63 - 1) | st.integers(-3, 20)
    text = st.text(st.characters(min_codepoint=1, exclude_categories=["Cs"]), max_size=24)
    T = ParameterType
    return st.one_of(
        st.just(ParameterValue(type=T.PARAMETER_NOT_SET)),
        st.booleans().map(lambda v: ParameterValue(type=T.PARAMETER_BOOL, bool_value=v)),
        ints.map(lambda v: ParameterValue(type=T.PARAMETER_INTEGER, integer_value=v)),
        floats.map(lambda v: ParameterValue(type=T.PARAMETER_DOUBLE, double_value=v)),
        text.map(lambda v: ParameterValue(type=T.PARAMETER_STRING, string_value=v)),
        st.binary(max_size=8).map(lambda v: ParameterValue(
            type=T.PARAMETER_BYTE_ARRAY, byte_array_value=[bytes([b]) for b in v])),
        st.lists(st.booleans(), max_size=6).map(
            lambda v: ParameterValue(type=T.PARAMETER_BOOL_ARRAY, bool_array_value=v)),
        st.lists(ints, max_size=8).map(
            lambda v: ParameterValue(type=T.PARAMETER_INTEGER_ARRAY, integer_array_value=v)),
        st.lists(floats, max_size=8).map(
            lambda v: ParameterValue(type=T.PARAMETER_DOUBLE_ARRAY, double_array_value=v)),
        st.lists(text, max_size=4).map(
            lambda v: ParameterValue(type=T.PARAMETER_STRING_ARRAY, string_array_value=v)))


def parameter_lists(declared: list[str]) -> Any:
    """Lists of 1..3 rcl_interfaces/Parameter: mostly the node's own names, some unknown."""
    from hypothesis import strategies as st
    from rcl_interfaces.msg import Parameter

    names = st.sampled_from(declared) | st.text(
        st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=20)
    one = st.builds(lambda n, v: Parameter(name=n, value=v), names, parameter_values())
    return st.lists(one, min_size=1, max_size=3)


def check_set_parameters(ros: RosClient, client: Any, interface: str, params: list[Any],
                         declared: list[str], alive: Any, timeout: float = 15.0) -> None:
    """One SetParameters call: answered within ``timeout``, the node alive; a rejection's
    reason names the parameter. Counts into ``interface``."""
    from rcl_interfaces.srv import SetParameters

    c = counts(interface)
    c.tried += len(params)
    response = ros.call(client, SetParameters.Request(parameters=params), timeout)
    if response is None:
        c.hangs += 1
        raise AssertionError(f"{interface}: no answer in {timeout} s to {params}")
    if not alive():
        c.crashes += 1
        raise AssertionError(f"{interface}: the node died after {params}")
    assert len(response.results) == len(params)
    for param, result in zip(params, response.results, strict=True):
        # The nodes read their parameters at start-up: a run-time set is refused, never
        # silently stored (nor, with NOT_SET, the parameter undeclared).
        assert not result.successful, f"{interface} accepted {param}"
        c.errors += 1
        # rclpy's own refusals on a statically typed parameter (NOT_SET, another type) name
        # none, but the allowed type; the result's position in the reply says which.
        if param.name in declared and not result.reason.startswith(RCLPY_TYPE_REFUSALS):
            assert param.name in result.reason, (
                f"reason names no parameter: {result.reason!r} for {param}")
