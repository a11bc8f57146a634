"""Byte templates for the sim's per-step messages (CDR, as every ROS 2 RMW puts on the wire).

Building a message object and serializing it costs far more than a plant step, so the 1 kHz
path writes the numbers into a pre-serialized message instead: the template is made once by
rosbags' serializer (``arm_tools.interfaces.typestore``, the same definitions ROS uses) with
sentinel values, and the sentinels' byte offsets are where the numbers go. Both runtimes'
publishers take serialized bytes (``Publisher.publish(bytes)``) and ``raw=True``
subscriptions hand bytes over, so the node stays runtime-agnostic. Anything that does not fit
a template (another publisher's layout, other names) goes through the full deserializer.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

from arm_tools.interfaces import typestore

JOINT_STATE = "sensor_msgs/msg/JointState"
FLOAT64_ARRAY = "std_msgs/msg/Float64MultiArray"
_SENTINEL = 1.2345678901234567e-300
_MARK_SEC, _MARK_NSEC = 0x12345678, 0x2ABCDEF


def _time(store: Any, sec: int, nanosec: int) -> Any:
    return store.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=nanosec)


class JointStateEncoder:
    """Serialized JointState with fixed names and ``n`` positions, velocities and efforts."""

    def __init__(self, names: Sequence[str]) -> None:
        import numpy as np

        store = typestore()
        n = len(names)
        fill = np.full(n, _SENTINEL)
        header = store.types["std_msgs/msg/Header"](stamp=_time(store, _MARK_SEC, _MARK_NSEC),
                                                    frame_id="")
        msg = store.types[JOINT_STATE](header=header, name=list(names), position=fill,
                                       velocity=fill, effort=fill)
        raw = bytes(store.serialize_cdr(msg, JOINT_STATE))
        self.template = raw
        self.stamp_offset = raw.index(struct.pack("<iI", _MARK_SEC, _MARK_NSEC))
        sentinel = struct.pack("<d", _SENTINEL)
        found = []
        start = 0
        for _ in range(3 * n):
            start = raw.index(sentinel, start)
            found.append(start)
            start += 8
        self.offsets = [found[0], found[n], found[2 * n]]
        for o in self.offsets:  # each array's values are contiguous
            if raw[o:o + 8 * n] != sentinel * n:
                raise RuntimeError("JointState template: unexpected CDR layout")
        self._pack = struct.Struct(f"<{n}d").pack_into

    def encode(self, t_ns: int, position: Sequence[float], velocity: Sequence[float],
               effort: Sequence[float]) -> bytes:
        buf = bytearray(self.template)
        struct.pack_into("<iI", buf, self.stamp_offset, t_ns // 1_000_000_000,
                         t_ns % 1_000_000_000)
        pack = self._pack
        o1, o2, o3 = self.offsets
        pack(buf, o1, *position)
        pack(buf, o2, *velocity)
        pack(buf, o3, *effort)
        return bytes(buf)


def decode_float64_array(data: bytes) -> list[float]:
    """``data`` of a serialized Float64MultiArray (any layout)."""
    # Fast path: empty layout (dim count 0, data_offset), then the count, pad, the doubles.
    if len(data) >= 16 and data[4:8] == b"\0\0\0\0":
        (count,) = struct.unpack_from("<I", data, 12)
        start = 20 if count else 16          # doubles aligned to 8 from the body origin
        if len(data) >= start + 8 * count and len(data) <= start + 8 * count + 7:
            return list(struct.unpack_from(f"<{count}d", data, start))
    msg: Any = typestore().deserialize_cdr(data, FLOAT64_ARRAY)
    return [float(v) for v in msg.data]
