"""Pre-serialized JointState and Float64MultiArray for the 1 kHz path of the arm's nodes.

Building a message object and serializing it costs more than a plant step or a control law,
so the hot path writes numbers into bytes instead. Each template is a real message
serialized once by ``rclpy.serialization.serialize_message`` (the RMW's own CDR) with sentinel
values; the sentinels' byte offsets are where the numbers go. ``Publisher.publish(bytes)``
sends such bytes as they are and a ``raw=True`` subscription hands samples over as bytes.
A sample that does not fit a template (another publisher's names, frame_id or layout) goes
through ``rclpy.serialization.deserialize_message``, so any valid message is understood.

The RMW's serializer leaves CDR's alignment padding as it finds it in memory (measured: Fast
DDS writes stale bytes there), so two processes serialize the same message to different bytes.
:func:`zero_padding` re-encodes such bytes canonically (rosbags' serializer, the project's
bag writer's too); every template here is made that way, and so are messages a node
serializes itself (``serialize_canonical``). That keeps recorded bags byte-identical between
runs and lets the decoder's byte comparison work across processes.

Used by ``arm_sim``'s sim_node (states out, commands in) and ``arm_controller``'s swingup
(states in, commands out, status); it needs rclpy, the message packages and rosbags.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_tools.interfaces import canonical_cdr

_SENTINEL = 1.2345678901234567e-300
_SENTINEL_BYTES = struct.pack("<d", _SENTINEL)
_MARK_SEC, _MARK_NSEC = 0x12345678, 0x2ABCDEF
_STAMP = struct.Struct("<iI")   # builtin_interfaces/Time right after the 4-byte CDR header
_STAMP_OFFSET = 4
_MAX_FAST_LENGTH = 64


def zero_padding(data: bytes, msg_type: type) -> bytes:
    """``data`` (a serialized ``msg_type``) in canonical CDR: padding zeroed, exact length
    (:func:`arm_tools.interfaces.canonical_cdr`)."""
    package = msg_type.__module__.split(".")[0]
    return canonical_cdr(bytes(data), f"{package}/msg/{msg_type.__name__}")


def serialize_canonical(msg: Any) -> bytes:
    """``serialize_message`` with the padding zeroed: the same message, the same bytes."""
    return zero_padding(serialize_message(msg), type(msg))


def _sentinel_offsets(raw: bytes, count: int) -> list[int]:
    found, start = [], 0
    for _ in range(count):
        start = raw.index(_SENTINEL_BYTES, start)
        found.append(start)
        start += 8
    return found


class JointStateEncoder:
    """Serialized JointState with fixed ``names`` and one position, velocity, effort each."""

    def __init__(self, names: Sequence[str]) -> None:
        n = len(names)
        if n == 0:
            raise ValueError("JointStateEncoder: names must hold at least one joint name")
        fill = [_SENTINEL] * n
        msg = JointState(name=list(names), position=fill, velocity=fill, effort=fill)
        msg.header.stamp = Time(sec=_MARK_SEC, nanosec=_MARK_NSEC)
        raw = serialize_canonical(msg)
        if raw[_STAMP_OFFSET:_STAMP_OFFSET + 8] != _STAMP.pack(_MARK_SEC, _MARK_NSEC):
            raise RuntimeError("JointState template: the stamp is not where CDR puts it")
        found = _sentinel_offsets(raw, 3 * n)
        self.offsets = (found[0], found[n], found[2 * n])
        for o in self.offsets:   # each array's values are contiguous
            if raw[o:o + 8 * n] != _SENTINEL_BYTES * n:
                raise RuntimeError("JointState template: unexpected CDR layout")
        self.template = raw
        self.n = n
        self._pack = struct.Struct(f"<{n}d").pack_into

    def encode(self, t_ns: int, position: Sequence[float], velocity: Sequence[float],
               effort: Sequence[float]) -> bytes:
        buf = bytearray(self.template)
        _STAMP.pack_into(buf, _STAMP_OFFSET, t_ns // 1_000_000_000, t_ns % 1_000_000_000)
        pack = self._pack
        o1, o2, o3 = self.offsets
        pack(buf, o1, *position)
        pack(buf, o2, *velocity)
        pack(buf, o3, *effort)
        return bytes(buf)


class JointStateDecoder:
    """(t, q, dq) from a serialized JointState, read with struct when it has the template's
    names, empty frame_id and ``n`` values per array (what sim_node publishes)."""

    def __init__(self, names: Sequence[str]) -> None:
        encoder = JointStateEncoder(names)
        raw = encoder.template
        self.n = encoder.n
        self.size = len(raw)
        self.first, self.second, _ = encoder.offsets
        self.prefix = raw[_STAMP_OFFSET + 8:self.first]   # frame_id, names, position count
        self._end_prefix = self.first
        self._unpack = struct.Struct(f"<{self.n}d").unpack_from

    def decode(self, data: bytes) -> tuple[float, list[float], list[float]] | None:
        """(t in s, positions, velocities), or None when ``data`` is not in the template's
        layout (then use :meth:`deserialize`)."""
        if len(data) != self.size or data[_STAMP_OFFSET + 8:self._end_prefix] != self.prefix:
            return None
        sec, nanosec = _STAMP.unpack_from(data, _STAMP_OFFSET)
        return (sec + nanosec * 1e-9, list(self._unpack(data, self.first)),
                list(self._unpack(data, self.second)))

    @staticmethod
    def deserialize(data: bytes) -> Any:
        return deserialize_message(data, JointState)


class Float64ArrayCodec:
    """Float64MultiArray with an empty layout (the ros2_control forward-command convention).

    Templates are made per length on first use; reading falls back to the full
    deserializer for any other layout.
    """

    def __init__(self) -> None:
        self._templates: dict[int, tuple[bytes, int, struct.Struct]] = {}

    def _template(self, m: int) -> tuple[bytes, int, struct.Struct]:
        found = self._templates.get(m)
        if found is None:
            raw = serialize_canonical(Float64MultiArray(data=[_SENTINEL] * m))
            # With no values there is no sentinel: the data starts after the count.
            offset = _sentinel_offsets(raw, 1)[0] if m else len(raw)
            found = (raw, offset, struct.Struct(f"<{m}d"))
            self._templates[m] = found
        return found

    def encode(self, values: Sequence[float]) -> bytes:
        raw, offset, packer = self._template(len(values))
        if not values:
            return raw
        buf = bytearray(raw)
        packer.pack_into(buf, offset, *values)
        return bytes(buf)

    def decode(self, data: bytes) -> list[float]:
        """``data`` of a serialized Float64MultiArray (any layout)."""
        # Fast path: same encapsulation, no dims, data_offset 0, and the count (just before
        # the values) picks the template; short arrays only, so junk cannot grow the cache.
        if len(data) >= 16:
            (count,) = struct.unpack_from("<I", data, 12)
            if count <= _MAX_FAST_LENGTH:
                raw, offset, packer = self._template(count)
                if len(data) == len(raw) and data[:2] == raw[:2] and data[4:12] == raw[4:12]:
                    return list(packer.unpack_from(data, offset))
        msg = deserialize_message(data, Float64MultiArray)
        return [float(v) for v in msg.data]
