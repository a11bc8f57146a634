"""The arm's topics into and out of rosbag2 bags (MCAP), for episodes and every report.

Topics and types: :mod:`arm_tools.topics` (``/joint_states``: joint1..3 position, velocity and
effort = the applied torque, 0 on passive joints; ``/effort_controller/commands``: the active
joints' commands; ``/arm_controller/status``: mode, E, E - E0, ...). Files go through the
project's one bag reader/writer (:mod:`arm_tools.bag`), so an episode's bag carries the offered
QoS and type hashes the ROS graph's recorder stores.

Fixed-layout messages (JointState with fixed names and an empty frame_id, Float64MultiArray
with an empty layout) are encoded and decoded through the byte templates of
:mod:`arm_tools.wire`, all rows at once. Rows that do not match the template are handled by
rosbags' (de)serializer, so bags recorded by real ROS nodes read the same way, only slower.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from arm_tools.bag import BagReader, BagWriter
from arm_tools.interfaces import typestore
from arm_tools.topics import (
    COMMAND_TYPE,
    COMMANDS,
    JOINT_STATE_TYPE,
    JOINT_STATES,
    STATUS,
    STATUS_TYPE,
)
from arm_tools.wire import ByteTemplate, float64_array_template, header, joint_state_template
from numpy.typing import NDArray

Array = NDArray[np.float64]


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
    js = joint_state_template(names)
    joint_bytes = js.encode_rows(joint_t_ns, np.concatenate([position, velocity, effort], axis=1))
    cmd_bytes = float64_array_template(commands.shape[1]).encode_rows(None, commands)
    status_type = store.types[STATUS_TYPE]
    status_list = sorted(statuses, key=lambda s: s.t_ns)
    # Merge in time order (rosbag2 readers expect non-decreasing log times per file).
    events: list[tuple[int, int, int]] = [(int(t), 0, i) for i, t in enumerate(joint_t_ns)]
    events += [(int(t), 1, i) for i, t in enumerate(command_t_ns)]
    events += [(s.t_ns, 2, i) for i, s in enumerate(status_list)]
    events.sort()
    # Headless: nothing to protect against a crash mid-run, so no periodic flushes.
    with BagWriter(Path(bag_dir), storage="mcap", flush_period_s=1e9) as bag:
        for topic, type_name in ((JOINT_STATES, JOINT_STATE_TYPE), (COMMANDS, COMMAND_TYPE),
                                 (STATUS, STATUS_TYPE)):
            bag.add_topic(topic, type_name)
        for t_ns, kind, i in events:
            if kind == 0:
                bag.write(JOINT_STATES, t_ns, joint_bytes[i].tobytes())
            elif kind == 1:
                bag.write(COMMANDS, t_ns, cmd_bytes[i].tobytes())
            else:
                s = status_list[i]
                msg = status_type(header=header(store, s.t_ns), controller=s.controller,
                                  mode=s.mode, last_transition=s.last_transition,
                                  energy=float(s.energy), energy_error=float(s.energy_error),
                                  v1=float(s.v1), v2=float(s.v2),
                                  saturated=np.asarray(s.saturated, dtype=bool),
                                  compute_time=float(s.compute_time))
                bag.write(STATUS, t_ns, bytes(store.serialize_cdr(msg, STATUS_TYPE)))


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


def _decode_fixed(store: Any, msgtype: str, raws: list[bytes], template: ByteTemplate,
                  convert: Any) -> Array:
    """Rows of floats: through the byte template when every message has its layout (checked
    on the constant bytes of every message), else through rosbags' deserializer."""
    if raws and all(template.matches(r) for r in raws):
        stamps, values = template.decode_rows(raws)
        return np.column_stack([stamps, values]) if stamps is not None else values
    return np.array([convert(store.deserialize_cdr(r, msgtype)) for r in raws], dtype=float)


class _NoDataError(ValueError):
    """A readable bag without the arm's joint states."""


def read_bag(bag_dir: Path) -> BagData:
    """Read the arm topics of a rosbag2 bag (MCAP or sqlite3); a bag that cannot be read
    raises ValueError naming it."""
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
    with BagReader(Path(bag_dir)) as reader:
        counts = {name: info.count for name, info in reader.topics().items()}
        for topic, t_ns, raw in reader.raw_messages(list(raws)):
            raws[topic].append(raw)
            log_times[topic].append(t_ns)
    if not raws[JOINT_STATES]:
        raise _NoDataError(f"bag {str(bag_dir)!r} has no {JOINT_STATES} messages")
    first: Any = store.deserialize_cdr(raws[JOINT_STATES][0], JOINT_STATE_TYPE)
    names = list(first.name)
    n = len(names)

    def joint_row(msg: Any) -> list[float]:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        effort = msg.effort if len(msg.effort) == n else np.zeros(n)
        return [stamp, *msg.position, *msg.velocity, *effort]

    joint = _decode_fixed(store, JOINT_STATE_TYPE, raws[JOINT_STATES],
                          joint_state_template(names), joint_row)
    if raws[COMMANDS]:
        first_cmd: Any = store.deserialize_cdr(raws[COMMANDS][0], COMMAND_TYPE)
        m = len(first_cmd.data)
        commands = _decode_fixed(store, COMMAND_TYPE, raws[COMMANDS],
                                 float64_array_template(m), lambda msg: list(msg.data))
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
