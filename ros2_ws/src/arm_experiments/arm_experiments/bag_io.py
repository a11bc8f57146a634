"""rosbag2 (MCAP) writing and reading of the arm topics, through rosbags.

Topics (the ones the ROS graph publishes, see the node-graph issue):

==============================  =======================================  ======================
topic                           type                                     content
==============================  =======================================  ======================
``/joint_states``               ``sensor_msgs/msg/JointState``           joint1..3: position,
                                                                         velocity, effort =
                                                                         applied torque (0 on
                                                                         passive joints)
``/effort_controller/commands`` ``std_msgs/msg/Float64MultiArray``       active-joint commands
``/arm_controller/status``      ``arm_interfaces/msg/ControllerStatus``  mode, E, E - E0, ...
==============================  =======================================  ======================

Fixed-layout messages (JointState with fixed names and an empty frame_id, Float64MultiArray
with an empty layout) are encoded and decoded through a byte template: rosbags serializes one
message once, the numeric fields are located in those bytes, and every row is written into a
copy of the template. Rows that do not match the template are handled by rosbags'
(de)serializer, so bags recorded by real ROS nodes read the same way, only slower.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from arm_tools.interfaces import typestore
from numpy.typing import NDArray
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

Array = NDArray[np.float64]

JOINT_STATES = "/joint_states"
COMMANDS = "/effort_controller/commands"
STATUS = "/arm_controller/status"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
COMMAND_TYPE = "std_msgs/msg/Float64MultiArray"
STATUS_TYPE = "arm_interfaces/msg/ControllerStatus"
_SENTINEL = 1.2345678901234567e-300


def _stamp(store: Any, t_ns: int) -> Any:
    time_type = store.types["builtin_interfaces/msg/Time"]
    return time_type(sec=int(t_ns // 1_000_000_000), nanosec=int(t_ns % 1_000_000_000))


def _header(store: Any, t_ns: int) -> Any:
    return store.types["std_msgs/msg/Header"](stamp=_stamp(store, t_ns), frame_id="")


def joint_state_message(store: Any, t_ns: int, names: Sequence[str], position: Array,
                        velocity: Array, effort: Array) -> Any:
    return store.types[JOINT_STATE_TYPE](
        header=_header(store, t_ns), name=list(names), position=np.asarray(position, float),
        velocity=np.asarray(velocity, float), effort=np.asarray(effort, float))


def command_message(store: Any, data: Array) -> Any:
    layout = store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
    return store.types[COMMAND_TYPE](layout=layout, data=np.asarray(data, float))


@dataclass
class _Template:
    """Byte layout of a fixed-shape message: where the stamp and each float field live."""

    raw: NDArray[np.uint8]
    stamp_offset: int | None
    float_offsets: list[int]
    constant: NDArray[np.bool_] = field(init=False)

    def __post_init__(self) -> None:
        self.constant = np.ones(self.raw.size, dtype=bool)
        if self.stamp_offset is not None:
            self.constant[self.stamp_offset:self.stamp_offset + 8] = False
        for off in self.float_offsets:
            self.constant[off:off + 8] = False

    def encode(self, stamps_ns: NDArray[np.int64] | None, values: Array) -> NDArray[np.uint8]:
        """(rows, size) bytes: ``values`` (rows, n_floats) in field order."""
        rows = values.shape[0]
        buf = np.tile(self.raw, (rows, 1))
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
        if len(raw) != self.raw.size:
            return False
        data = np.frombuffer(raw, dtype=np.uint8)
        return bool(np.array_equal(data[self.constant], self.raw[self.constant]))

    def decode(self, raws: Sequence[bytes]) -> tuple[NDArray[np.int64] | None, Array]:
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


def _build_template(store: Any, msgtype: str, message: Any, n_floats: int,
                    has_stamp: bool) -> _Template:
    raw = bytes(store.serialize_cdr(message, msgtype))
    sentinel = np.array([_SENTINEL], dtype="<f8").tobytes()
    offsets = []
    start = 0
    for _ in range(n_floats):
        off = raw.find(sentinel, start)
        if off < 0:
            raise RuntimeError(f"{msgtype}: could not lay out the byte template")
        offsets.append(off)
        start = off + 8
    stamp_offset = None
    if has_stamp:
        marker = np.array([0x12345678], "<i4").tobytes() + np.array([0x2ABCDEF], "<u4").tobytes()
        stamp_offset = raw.find(marker)
        if stamp_offset < 0:
            raise RuntimeError(f"{msgtype}: stamp not found in the byte template")
    return _Template(np.frombuffer(raw, dtype=np.uint8).copy(), stamp_offset, offsets)


_MARK_NS = 0x12345678 * 1_000_000_000 + 0x2ABCDEF


def joint_state_template(store: Any, names: Sequence[str]) -> _Template:
    n = len(names)
    fill = np.full(n, _SENTINEL)
    message = joint_state_message(store, _MARK_NS, names, fill, fill, fill)
    return _build_template(store, JOINT_STATE_TYPE, message, 3 * n, has_stamp=True)


def command_template(store: Any, m: int) -> _Template:
    return _build_template(store, COMMAND_TYPE, command_message(store, np.full(m, _SENTINEL)),
                           m, has_stamp=False)


@dataclass
class StatusRecord:
    """One ``ControllerStatus`` sample, as recorded or read back."""

    t_ns: int
    controller: str
    mode: str
    last_transition: str
    energy: float
    energy_error: float
    v1: float
    v2: float
    saturated: tuple[bool, ...]
    compute_time: float


def write_bag(bag_dir: Path, names: Sequence[str], joint_t_ns: NDArray[np.int64],
              position: Array, velocity: Array, effort: Array, command_t_ns: NDArray[np.int64],
              commands: Array, statuses: Iterable[StatusRecord]) -> None:
    """Write the three topics to a new MCAP bag at ``bag_dir`` (must not exist)."""
    store = typestore()
    js = joint_state_template(store, names)
    joint_bytes = js.encode(joint_t_ns, np.concatenate([position, velocity, effort], axis=1))
    cmd_bytes = command_template(store, commands.shape[1]).encode(None, commands)
    status_type = store.types[STATUS_TYPE]
    status_list = sorted(statuses, key=lambda s: s.t_ns)
    # Merge in time order (rosbag2 readers expect non-decreasing log times per file).
    events: list[tuple[int, int, int]] = [(int(t), 0, i) for i, t in enumerate(joint_t_ns)]
    events += [(int(t), 1, i) for i, t in enumerate(command_t_ns)]
    events += [(s.t_ns, 2, i) for i, s in enumerate(status_list)]
    events.sort()
    topics = ((JOINT_STATES, JOINT_STATE_TYPE), (COMMANDS, COMMAND_TYPE), (STATUS, STATUS_TYPE))
    with _open_writer(Path(bag_dir), topics) as write:
        for t_ns, kind, i in events:
            if kind == 0:
                write(JOINT_STATES, t_ns, joint_bytes[i].tobytes())
            elif kind == 1:
                write(COMMANDS, t_ns, cmd_bytes[i].tobytes())
            else:
                s = status_list[i]
                msg = status_type(header=_header(store, s.t_ns), controller=s.controller,
                                  mode=s.mode, last_transition=s.last_transition,
                                  energy=float(s.energy), energy_error=float(s.energy_error),
                                  v1=float(s.v1), v2=float(s.v2),
                                  saturated=np.asarray(s.saturated, dtype=bool),
                                  compute_time=float(s.compute_time))
                write(STATUS, t_ns, bytes(store.serialize_cdr(msg, STATUS_TYPE)))


@contextmanager
def _open_writer(bag_dir: Path, topics: Sequence[tuple[str, str]]
                 ) -> Iterator[Callable[[str, int, bytes], None]]:
    """``write(topic, t_ns, cdr_bytes)`` into a new MCAP bag: through ``arm_tools.bag``
    (offered QoS and type hashes as the ROS graph's recorder stores them) when it is
    installed, else through rosbags directly."""
    runtime_bag: Any = None
    with suppress(ImportError):
        runtime_bag = importlib.import_module("arm_tools.bag")
    if runtime_bag is not None:
        # Headless: nothing to protect against a crash mid-run, so no periodic flushes.
        with runtime_bag.BagWriter(bag_dir, storage="mcap", flush_period_s=1e9) as bag:
            for topic, type_name in topics:
                bag.add_topic(topic, type_name)
            yield bag.write
        return
    store = typestore()
    with Writer(bag_dir, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        connections = {topic: writer.add_connection(topic, type_name, typestore=store)
                       for topic, type_name in topics}
        yield lambda topic, t_ns, data: writer.write(connections[topic], t_ns, data)


@dataclass
class BagData:
    """Everything the reports need from a bag (times in s from the bag's own stamps)."""

    joint_names: list[str]
    joint_t: Array            # (K,) header stamps of /joint_states
    position: Array           # (K, N)
    velocity: Array
    effort: Array
    command_t: Array          # (L,) receive (log) times of /effort_controller/commands
    commands: Array           # (L, m)
    statuses: list[StatusRecord]
    counts: dict[str, int]


def _decode_fixed(store: Any, msgtype: str, raws: list[bytes], template: _Template,
                  convert: Any) -> Array:
    """Rows of floats: through the byte template when every message has its layout (checked
    on the constant bytes of every message), else through rosbags' deserializer."""
    if raws and all(template.matches(r) for r in raws):
        stamps, values = template.decode(raws)
        return np.column_stack([stamps, values]) if stamps is not None else values
    return np.array([convert(store.deserialize_cdr(r, msgtype)) for r in raws], dtype=float)


class _NoDataError(ValueError):
    """A readable bag without the arm's joint states."""


def read_bag(bag_dir: Path) -> BagData:
    """Read the arm topics of a rosbag2 bag (MCAP or sqlite3) with rosbags; a bag that cannot
    be read raises ValueError naming it."""
    try:
        return _read_bag(bag_dir)
    except _NoDataError:
        raise
    except Exception as exc:   # rosbags' readers and CDR decoders raise anything on damage
        raise ValueError(f"cannot read the bag at {str(bag_dir)!r} ({type(exc).__name__}: "
                         f"{exc}); a bag whose recorder was killed: try 'armctl bag recover'"
                         ) from exc


def _read_bag(bag_dir: Path) -> BagData:
    store = typestore()
    raws: dict[str, list[bytes]] = {JOINT_STATES: [], COMMANDS: [], STATUS: []}
    log_times: dict[str, list[int]] = {k: [] for k in raws}
    counts: dict[str, int] = {}
    with Reader(Path(bag_dir)) as reader:
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        wanted = [c for c in reader.connections if c.topic in raws]
        for conn, t_ns, raw in reader.messages(connections=wanted):
            raws[conn.topic].append(bytes(raw))
            log_times[conn.topic].append(t_ns)
    if not raws[JOINT_STATES]:
        raise _NoDataError(f"bag {str(bag_dir)!r} has no {JOINT_STATES} messages")
    first: Any = store.deserialize_cdr(raws[JOINT_STATES][0], JOINT_STATE_TYPE)
    names = list(first.name)
    n = len(names)
    js_template = joint_state_template(store, names)

    def joint_row(msg: Any) -> list[float]:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        effort = msg.effort if len(msg.effort) == n else np.zeros(n)
        return [stamp, *msg.position, *msg.velocity, *effort]

    joint = _decode_fixed(store, JOINT_STATE_TYPE, raws[JOINT_STATES], js_template, joint_row)
    if raws[COMMANDS]:
        first_cmd: Any = store.deserialize_cdr(raws[COMMANDS][0], COMMAND_TYPE)
        m = len(first_cmd.data)
        commands = _decode_fixed(store, COMMAND_TYPE, raws[COMMANDS], command_template(store, m),
                                 lambda msg: list(msg.data))
    else:
        commands = np.zeros((0, 0))
    statuses = []
    for raw in raws[STATUS]:
        msg: Any = store.deserialize_cdr(raw, STATUS_TYPE)
        statuses.append(StatusRecord(
            msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec, msg.controller,
            msg.mode, msg.last_transition, msg.energy, msg.energy_error, msg.v1, msg.v2,
            tuple(bool(b) for b in msg.saturated), msg.compute_time))
    statuses.sort(key=lambda s: s.t_ns)
    order = np.argsort(joint[:, 0], kind="stable")
    joint = joint[order]
    return BagData(names, joint[:, 0] * 1e-9, joint[:, 1:1 + n], joint[:, 1 + n:1 + 2 * n],
                   joint[:, 1 + 2 * n:1 + 3 * n], np.asarray(log_times[COMMANDS]) * 1e-9,
                   commands, statuses, counts)
