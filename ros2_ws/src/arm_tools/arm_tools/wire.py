"""The CDR byte templates of the arm's fixed-layout messages: the one codec for the nodes' 1 kHz
path and for the bags.

Building a message object and serializing it costs more than a plant step or a control law,
so the hot paths write numbers into bytes instead. A :class:`ByteTemplate` is a real message
serialized once (by rosbags' CDR serializer, which writes canonical CDR: exact length, zero
padding) with a sentinel value in every float field and a marker stamp; the sentinels' and the
stamp's byte offsets are where the numbers go. Two ways to use one:

* one message at a time, with ``struct`` (the nodes): :class:`JointStateEncoder`,
  :class:`JointStateDecoder`, :class:`Float64ArrayCodec`. ``Publisher.publish(bytes)`` sends
  such bytes as they are and a ``raw=True`` subscription hands samples over as bytes;
* many rows at once, with numpy (the bags): :meth:`ByteTemplate.encode_rows`,
  :meth:`ByteTemplate.decode_rows`, :meth:`ByteTemplate.matches`.

A sample that does not fit a template (another publisher's names, frame_id or layout) goes
through a full deserializer, so any valid message is understood.

The RMW's serializer leaves CDR's alignment padding as it finds it in memory (measured: Fast
DDS writes stale bytes there), so two processes serialize the same message to different bytes.
:func:`zero_padding` re-encodes such bytes canonically (:func:`arm_tools.interfaces.canonical_cdr`),
and so are messages a node serializes itself (:func:`serialize_canonical`). That keeps
recorded bags byte-identical between runs and lets the decoder's byte comparison work across
processes.

Used by ``arm_sim``'s sim_node (states out, commands in), ``arm_controller``'s swingup (states
in, commands out, status) and ``arm_experiments.bag_io`` (bags of episodes).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_tools.interfaces import canonical_cdr, typestore
from arm_tools.topics import COMMAND_TYPE, JOINT_STATE_TYPE

#: the value every float field of a template holds (found again by its bytes)
SENTINEL = 1.2345678901234567e-300
_SENTINEL_BYTES = struct.pack("<d", SENTINEL)
#: the marker stamp of a template (sec, nanosec), found again by its bytes
MARK_SEC, MARK_NSEC = 0x12345678, 0x2ABCDEF
MARK_NS = MARK_SEC * 1_000_000_000 + MARK_NSEC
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


# -- rosbags messages of the fixed layouts ---------------------------------------------------
def _stamp(store: Any, t_ns: int) -> Any:
    time_type = store.types["builtin_interfaces/msg/Time"]
    return time_type(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def header(store: Any, t_ns: int) -> Any:
    """A rosbags ``std_msgs/msg/Header`` stamped ``t_ns`` with an empty frame_id."""
    return store.types["std_msgs/msg/Header"](stamp=_stamp(store, t_ns), frame_id="")


def joint_state_message(store: Any, t_ns: int, names: Sequence[str], position: Any,
                        velocity: Any, effort: Any) -> Any:
    """A rosbags ``sensor_msgs/msg/JointState`` (empty frame_id)."""
    return store.types[JOINT_STATE_TYPE](
        header=header(store, t_ns), name=list(names), position=np.asarray(position, float),
        velocity=np.asarray(velocity, float), effort=np.asarray(effort, float))


def command_message(store: Any, data: Any) -> Any:
    """A rosbags ``std_msgs/msg/Float64MultiArray`` with an empty layout."""
    layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return store.types[COMMAND_TYPE](layout=layout, data=np.asarray(data, float))


# -- the template ------------------------------------------------------------------------------
@dataclass(frozen=True)
class ByteTemplate:
    """A fixed-layout message in canonical CDR and where its stamp and float fields live."""

    raw: bytes
    stamp_offset: int | None
    float_offsets: tuple[int, ...]
    _constant: NDArray[np.bool_] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        constant = np.ones(len(self.raw), dtype=bool)
        if self.stamp_offset is not None:
            constant[self.stamp_offset:self.stamp_offset + 8] = False
        for off in self.float_offsets:
            constant[off:off + 8] = False
        object.__setattr__(self, "_constant", constant)

    @classmethod
    def of(cls, type_name: str, message: Any, n_floats: int,
           has_stamp: bool) -> ByteTemplate:
        """The template of a rosbags ``message`` whose ``n_floats`` float fields hold
        :data:`SENTINEL` (in field order) and whose stamp (if ``has_stamp``) is the marker."""
        raw = bytes(typestore().serialize_cdr(message, type_name))
        offsets, start = [], 0
        for _ in range(n_floats):
            off = raw.find(_SENTINEL_BYTES, start)
            if off < 0:
                raise RuntimeError(f"{type_name}: could not lay out the byte template")
            offsets.append(off)
            start = off + 8
        stamp_offset = None
        if has_stamp:
            stamp_offset = raw.find(_STAMP.pack(MARK_SEC, MARK_NSEC))
            if stamp_offset < 0:
                raise RuntimeError(f"{type_name}: stamp not found in the byte template")
        return cls(raw, stamp_offset, tuple(offsets))

    def encode_rows(self, stamps_ns: NDArray[np.int64] | None,
                    values: NDArray[np.float64]) -> NDArray[np.uint8]:
        """(rows, size) bytes: ``values`` (rows, n_floats) in field order."""
        rows = values.shape[0]
        buf = np.tile(np.frombuffer(self.raw, dtype=np.uint8), (rows, 1))
        if self.stamp_offset is not None and stamps_ns is not None:
            sec = (stamps_ns // 1_000_000_000).astype("<i4")
            nsec = (stamps_ns % 1_000_000_000).astype("<u4")
            o = self.stamp_offset
            buf[:, o:o + 4] = sec.view(np.uint8).reshape(rows, 4)
            buf[:, o + 4:o + 8] = nsec.view(np.uint8).reshape(rows, 4)
        floats = np.ascontiguousarray(values, dtype="<f8").view(np.uint8).reshape(rows, -1, 8)
        for j, off in enumerate(self.float_offsets):
            buf[:, off:off + 8] = floats[:, j]
        return buf

    def matches(self, raw: bytes) -> bool:
        """``raw`` has this layout: same length and the same bytes outside stamp and floats."""
        if len(raw) != len(self.raw):
            return False
        data = np.frombuffer(raw, dtype=np.uint8)
        template = np.frombuffer(self.raw, dtype=np.uint8)
        return bool(np.array_equal(data[self._constant], template[self._constant]))

    def decode_rows(self, raws: Sequence[bytes]
                    ) -> tuple[NDArray[np.int64] | None, NDArray[np.float64]]:
        """(stamps in ns or None, values (rows, n_floats)) of messages in this layout."""
        data = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), -1)
        stamps = None
        if self.stamp_offset is not None:
            o = self.stamp_offset
            sec = np.ascontiguousarray(data[:, o:o + 4]).view("<i4")[:, 0].astype(np.int64)
            nsec = np.ascontiguousarray(data[:, o + 4:o + 8]).view("<u4")[:, 0].astype(np.int64)
            stamps = sec * 1_000_000_000 + nsec
        values = np.empty((len(raws), len(self.float_offsets)))
        for j, off in enumerate(self.float_offsets):
            values[:, j] = np.ascontiguousarray(data[:, off:off + 8]).view("<f8")[:, 0]
        return stamps, values


def joint_state_template(names: Sequence[str]) -> ByteTemplate:
    """JointState with ``names``, an empty frame_id and one position, velocity, effort each:
    the stamp, then 3 N floats (positions, velocities, efforts)."""
    fill = np.full(len(names), SENTINEL)
    message = joint_state_message(typestore(), MARK_NS, names, fill, fill, fill)
    return ByteTemplate.of(JOINT_STATE_TYPE, message, 3 * len(names), has_stamp=True)


def float64_array_template(m: int) -> ByteTemplate:
    """Float64MultiArray with an empty layout and ``m`` values (no stamp)."""
    message = command_message(typestore(), np.full(m, SENTINEL))
    return ByteTemplate.of(COMMAND_TYPE, message, m, has_stamp=False)


# -- one message at a time (the nodes) ---------------------------------------------------------
class JointStateEncoder:
    """Serialized JointState with fixed ``names`` and one position, velocity, effort each."""

    def __init__(self, names: Sequence[str]) -> None:
        n = len(names)
        if n == 0:
            raise ValueError("JointStateEncoder: names must hold at least one joint name")
        template = joint_state_template(names)
        if template.stamp_offset != _STAMP_OFFSET:
            raise RuntimeError("JointState template: the stamp is not where CDR puts it")
        found = template.float_offsets
        self.offsets = (found[0], found[n], found[2 * n])
        raw = template.raw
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
            template = float64_array_template(m)
            raw = template.raw
            # With no values there is no sentinel: the data starts after the count.
            offset = template.float_offsets[0] if m else len(raw)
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
