"""QoS profiles and policies with rclpy's names and values, and their mapping to Cyclone DDS.

Profiles follow ``rmw/qos_profiles.h``; the mapping follows rmw_cyclonedds_cpp
(``create_readwrite_qos``): SYSTEM_DEFAULT history is KEEP_LAST 1, SYSTEM_DEFAULT reliability is
RELIABLE, reliable writers block without limit, TRANSIENT_LOCAL carries a durability service
with the same history, deadline and lifespan are set only when not default, liveliness is
automatic, writers do not auto-dispose.
"""

from __future__ import annotations

import enum
from typing import Any

from cyclonedds.qos import Policy, Qos
from cyclonedds.util import duration

from arm_tools.embedded.timebase import Duration


class HistoryPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2
    UNKNOWN = 3


class ReliabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2
    UNKNOWN = 3
    BEST_AVAILABLE = 4


class DurabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2
    UNKNOWN = 3
    BEST_AVAILABLE = 4


class LivelinessPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    AUTOMATIC = 1
    MANUAL_BY_TOPIC = 3
    UNKNOWN = 4
    BEST_AVAILABLE = 5


# rclpy aliases of the older names.
QoSHistoryPolicy = HistoryPolicy
QoSReliabilityPolicy = ReliabilityPolicy
QoSDurabilityPolicy = DurabilityPolicy
QoSLivelinessPolicy = LivelinessPolicy


class QoSProfile:
    """``rclpy.qos.QoSProfile``: history and/or depth are required, the rest defaults like rmw."""

    __slots__ = (
        "avoid_ros_namespace_conventions",
        "deadline",
        "depth",
        "durability",
        "history",
        "lifespan",
        "liveliness",
        "liveliness_lease_duration",
        "reliability",
    )

    def __init__(self, **kwargs: Any) -> None:
        unknown = set(kwargs) - set(self.__slots__)
        if unknown:
            raise TypeError(f"invalid QoSProfile arguments: {sorted(unknown)}")
        if "history" not in kwargs:
            if "depth" not in kwargs:
                raise ValueError("History and/or depth settings are required.")
            kwargs["history"] = HistoryPolicy.KEEP_LAST
        self.history = HistoryPolicy(kwargs["history"])
        depth = kwargs.get("depth", 10 if self.history == HistoryPolicy.KEEP_LAST else 0)
        if not isinstance(depth, int) or isinstance(depth, bool) or depth < 0:
            raise ValueError(f"QoS depth must be a non-negative int, got {depth!r}")
        if self.history == HistoryPolicy.KEEP_LAST and depth == 0:
            raise ValueError("A zero depth with KEEP_LAST doesn't make sense")
        self.depth = depth
        self.reliability = ReliabilityPolicy(kwargs.get("reliability", ReliabilityPolicy.RELIABLE))
        self.durability = DurabilityPolicy(kwargs.get("durability", DurabilityPolicy.VOLATILE))
        self.liveliness = LivelinessPolicy(
            kwargs.get("liveliness", LivelinessPolicy.SYSTEM_DEFAULT)
        )
        self.deadline: Duration = kwargs.get("deadline", Duration())
        self.lifespan: Duration = kwargs.get("lifespan", Duration())
        self.liveliness_lease_duration: Duration = kwargs.get(
            "liveliness_lease_duration", Duration()
        )
        self.avoid_ros_namespace_conventions = bool(
            kwargs.get("avoid_ros_namespace_conventions", False)
        )

    def __eq__(self, other: object) -> bool:
        return isinstance(other, QoSProfile) and all(
            getattr(self, s) == getattr(other, s) for s in self.__slots__
        )

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return (
            f"QoSProfile(history={self.history.name}, depth={self.depth}, "
            f"reliability={self.reliability.name}, durability={self.durability.name})"
        )


qos_profile_system_default = QoSProfile(
    history=HistoryPolicy.SYSTEM_DEFAULT,
    depth=0,
    reliability=ReliabilityPolicy.SYSTEM_DEFAULT,
    durability=DurabilityPolicy.SYSTEM_DEFAULT,
)
qos_profile_sensor_data = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=5,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)
qos_profile_services_default = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
qos_profile_parameters = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
qos_profile_parameter_events = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)
qos_profile_clock = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def qos_from(qos_or_depth: QoSProfile | int) -> QoSProfile:
    """rclpy's ``_validate_qos_or_depth_parameter``: an int means ``QoSProfile(depth=n)``."""
    if isinstance(qos_or_depth, QoSProfile):
        return qos_or_depth
    if isinstance(qos_or_depth, int) and not isinstance(qos_or_depth, bool):
        if qos_or_depth < 0:
            raise ValueError("history depth must be greater than or equal to zero")
        return QoSProfile(depth=qos_or_depth)
    raise TypeError(f"Expected QoSProfile or int, but received {type(qos_or_depth)!r}")


def _ns(d: Duration) -> int:
    return d.nanoseconds


def to_dds_qos(profile: QoSProfile, user_data: bytes | None = None) -> Qos:
    """The Cyclone QoS rmw_cyclonedds_cpp would create for ``profile``."""
    if profile.history == HistoryPolicy.KEEP_ALL:
        history: Any = Policy.History.KeepAll
    elif profile.history == HistoryPolicy.SYSTEM_DEFAULT:
        history = Policy.History.KeepLast(1)
    else:
        history = Policy.History.KeepLast(profile.depth)
    policies: list[Any] = [history]
    if profile.reliability == ReliabilityPolicy.BEST_EFFORT:
        policies.append(Policy.Reliability.BestEffort)
    else:
        policies.append(Policy.Reliability.Reliable(max_blocking_time=duration(infinite=True)))
    if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        policies.append(Policy.Durability.TransientLocal)
        policies.append(
            Policy.DurabilityService(
                cleanup_delay=0,
                history=history,
                max_samples=-1,
                max_instances=-1,
                max_samples_per_instance=-1,
            )
        )
    else:
        policies.append(Policy.Durability.Volatile)
    if _ns(profile.deadline) > 0:
        policies.append(Policy.Deadline(_ns(profile.deadline)))
    if _ns(profile.lifespan) > 0:
        policies.append(Policy.Lifespan(_ns(profile.lifespan)))
    lease = _ns(profile.liveliness_lease_duration)
    lease_dds = lease if lease > 0 else duration(infinite=True)
    if profile.liveliness == LivelinessPolicy.MANUAL_BY_TOPIC:
        policies.append(Policy.Liveliness.ManualByTopic(lease_dds))
    else:
        policies.append(Policy.Liveliness.Automatic(lease_dds))
    policies.append(Policy.WriterDataLifecycle(autodispose=False))
    if user_data:
        policies.append(Policy.Userdata(user_data))
    return Qos(*policies)


def profile_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """rosbag2 v9 ``offered_qos_profiles`` entry (string enum names, lower case as rosbag2)."""
    infinite = {"sec": 2147483647, "nsec": 4294967295}

    def dur(d: Duration) -> dict[str, int]:
        if d.nanoseconds <= 0:
            return dict(infinite)
        sec, nsec = divmod(d.nanoseconds, 1_000_000_000)
        return {"sec": sec, "nsec": nsec}

    liveliness = (
        "automatic" if profile.liveliness != LivelinessPolicy.MANUAL_BY_TOPIC else "manual_by_topic"
    )
    return {
        "history": profile.history.name.lower(),
        "depth": profile.depth,
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": dur(profile.deadline),
        "lifespan": dur(profile.lifespan),
        "liveliness": liveliness,
        "liveliness_lease_duration": dur(profile.liveliness_lease_duration),
        "avoid_ros_namespace_conventions": profile.avoid_ros_namespace_conventions,
    }
