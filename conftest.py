"""Isolation every test gets: its own ROS_DOMAIN_ID, discovery on this machine only.

Fast DDS multicasts discovery out of every interface unless told otherwise, so the range is
LOCALHOST unless the caller set ``ROS_AUTOMATIC_DISCOVERY_RANGE``. Each test's domain id is
distinct per pytest process and per test, so concurrent runs on one machine do not cross-talk.
The variables are set in ``os.environ`` (in-process rclpy contexts read them at ``init``) and
inherited by every process a test starts; ``ros_env`` is a copy for ``subprocess`` calls.
"""

from __future__ import annotations

import itertools
import os

import pytest

_counter = itertools.count()


def domain_range() -> tuple[int, int]:
    """The ROS_DOMAIN_IDs this run's tests may use: ``ARM_TEST_DOMAINS=LO-HI`` (inclusive).

    Fast DDS's default port mapping allows ids 0..232; 0 is left to interactive use, so the
    default is 1-230. Test runs that share the machine give each run its own range.
    """
    text = os.environ.get("ARM_TEST_DOMAINS") or "1-230"
    try:
        lo, hi = (int(part) for part in text.split("-"))
    except ValueError as exc:
        raise pytest.UsageError(f"ARM_TEST_DOMAINS must be LO-HI (got {text!r})") from exc
    if not 1 <= lo <= hi <= 232:
        raise pytest.UsageError(f"ARM_TEST_DOMAINS must lie within 1-232 (got {text!r})")
    return lo, hi


def pytest_configure(config: pytest.Config) -> None:
    # normalized, so that helpers (tests/fuzz/fuzzlib.py) and child processes read one range
    lo, hi = domain_range()
    os.environ["ARM_TEST_DOMAINS"] = f"{lo}-{hi}"


def next_domain_id() -> int:
    lo, hi = domain_range()
    return lo + (os.getpid() * 31 + next(_counter) * 7) % (hi - lo + 1)


@pytest.fixture(autouse=True)
def _ros_isolation(monkeypatch: pytest.MonkeyPatch) -> int:
    domain = next_domain_id()
    monkeypatch.setenv("ROS_DOMAIN_ID", str(domain))
    if not os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("PYTHONUNBUFFERED", "1")
    return domain


@pytest.fixture
def ros_env(_ros_isolation: int) -> dict[str, str]:
    """The environment for this test's child processes (own domain, LOCALHOST discovery)."""
    return dict(os.environ)
