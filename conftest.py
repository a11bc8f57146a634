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
# Fast DDS's default port mapping allows domain ids 0..232; 0 is left to interactive use.
_DOMAINS = 230


def next_domain_id() -> int:
    return 1 + (os.getpid() * 31 + next(_counter) * 7) % _DOMAINS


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
