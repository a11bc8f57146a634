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
    """A ROS_DOMAIN_ID in 100..230 for one test module's nodes and its test-process context
    (the root conftest's per-test ids are not used by the module-scoped nodes)."""
    seed = os.getpid() * 13 + next(_domains) * 7 + random.randrange(131)
    return 100 + seed % 131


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
