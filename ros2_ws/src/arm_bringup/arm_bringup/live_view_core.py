"""What ``armctl view`` serves, computed without ROS or a server: channels, schemas, messages.

:mod:`arm_bringup.live_view` feeds this from rclpy subscriptions and logs the result on a
foxglove-sdk WebSocket server. Every channel is JSON-encoded with a JSON Schema (the SDK's
typed channels are protobuf, which a plain client cannot decode without protobuf; Foxglove
reads either, and picks the 3D panel's transforms by the schema name
``foxglove.FrameTransforms``):

==========================  ============================  =====================================
channel                     schema                        content
==========================  ============================  =====================================
``/tf``                     ``foxglove.FrameTransforms``  world -> link1 -> link2 -> link3 from
                                                          the URDF and the joint angles
                                                          (:mod:`arm_bringup.tf_frames`), and
                                                          world -> the URDF's root link
                                                          (identity)
``/robot_description``      ``std_msgs/msg/String``       the URDF, re-sent every few seconds
                                                          and on each new subscription
``/joint_states``           ``sensor_msgs/msg/JointState``  the sampled states
``/arm/energy``             ``arm.Energy``                E (Lai 2011 eq. (2)), E0 (eq. (5)),
                                                          E - E0, from the sampled (finite)
                                                          states
``/arm_controller/status``  ``arm_interfaces/msg/         every status message
                            ControllerStatus``
``/arm/commands``           ``arm.Commands``              the active joints' commands, their
                                                          limits, command / limit and the
                                                          saturated flags
==========================  ============================  =====================================

Joint states come at 1 kHz (faster in lockstep): :class:`ViewFeed` samples them with
:class:`~arm_bringup.tf_frames.TfSampler` at ``rate_hz`` of their stamps (deterministic), and
every message derived from one state carries that state's stamp as its log time, so a client
can pair ``/tf`` with ``/joint_states`` exactly. Commands (no header) take the stamp of the
latest state.

``/tf`` names the URDF's root link ``world``, as the bags' ``/tf`` does; the identity
world -> root link (``base_link`` in ``arm.urdf``) is sent with it so that Foxglove's URDF layer,
which draws each link in the frame of its name, finds the base too.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from arm_model.urdf import root_link
from arm_tools.topics import JOINT_STATES, ROBOT_DESCRIPTION, STATUS, STRING_TYPE, TF, TYPES

from arm_bringup.errors import ViewError
from arm_bringup.tf_frames import TfChain, TfSampler

# The view's own channels (the others carry the graph's topics under their names).
ENERGY = "/arm/energy"
COMMANDS = "/arm/commands"

ROOT_FRAME = "world"
DEFAULT_RATE_HZ = 50.0
MAX_RATE_HZ = 1000.0


_TIME = {"type": "object", "properties": {"sec": {"type": "integer"},
                                          "nsec": {"type": "integer"}}}
_ROS_TIME = {"type": "object", "properties": {"sec": {"type": "integer"},
                                              "nanosec": {"type": "integer"}}}
_HEADER = {"type": "object", "properties": {"stamp": _ROS_TIME, "frame_id": {"type": "string"}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_NUMBERS = {"type": "array", "items": {"type": "number"}}
_STRINGS = {"type": "array", "items": {"type": "string"}}

# Topic -> (schema name, JSON Schema). foxglove.FrameTransforms follows Foxglove's own schema
# (FrameTransform: timestamp, parent_frame_id, child_frame_id, translation, rotation).
SCHEMAS: dict[str, tuple[str, dict[str, Any]]] = {
    TF: ("foxglove.FrameTransforms", {
        "type": "object", "properties": {"transforms": {"type": "array", "items": {
            "type": "object", "properties": {
                "timestamp": _TIME, "parent_frame_id": {"type": "string"},
                "child_frame_id": {"type": "string"}, "translation": _VEC3,
                "rotation": _QUAT}}}}}),
    ROBOT_DESCRIPTION: (STRING_TYPE, {
        "type": "object", "properties": {"data": {"type": "string"}}}),
    JOINT_STATES: (TYPES[JOINT_STATES], {
        "type": "object", "properties": {"header": _HEADER, "name": _STRINGS,
                                         "position": _NUMBERS, "velocity": _NUMBERS,
                                         "effort": _NUMBERS}}),
    ENERGY: ("arm.Energy", {
        "type": "object", "properties": {
            "timestamp": _TIME,
            "energy": {"type": "number", "description": "E, Lai 2011 eq. (2) (J)"},
            "upright_energy": {"type": "number", "description": "E0, Lai 2011 eq. (5) (J)"},
            "energy_error": {"type": "number", "description": "E - E0 (J)"}}}),
    STATUS: (TYPES[STATUS], {
        "type": "object", "properties": {
            "header": _HEADER, "controller": {"type": "string"}, "mode": {"type": "string"},
            "last_transition": {"type": "string"}, "energy": {"type": "number"},
            "energy_error": {"type": "number"}, "v1": {"type": "number"},
            "v2": {"type": "number"}, "saturated": {"type": "array",
                                                   "items": {"type": "boolean"}},
            "compute_time": {"type": "number"}}}),
    COMMANDS: ("arm.Commands", {
        "type": "object", "properties": {
            "timestamp": _TIME, "joints": _STRINGS,
            "command": {**_NUMBERS, "description": "N m, per active joint"},
            "limit": {**_NUMBERS, "description": "N m (null: unlimited)"},
            "fraction": {**_NUMBERS, "description": "command / limit (0 if unlimited)"},
            "saturated": {"type": "array", "items": {"type": "boolean"}}}}),
}


def foxglove_time(t_ns: int) -> dict[str, int]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"sec": sec, "nsec": nsec}


def ros_header(t_ns: int, frame_id: str = "") -> dict[str, Any]:
    sec, nsec = divmod(int(t_ns), 1_000_000_000)
    return {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": frame_id}


def _finite_or_none(value: float) -> float | None:
    # JSON has no inf/nan: an unlimited joint's limit is null.
    return value if math.isfinite(value) else None


@dataclass(frozen=True)
class Message:
    """One message to log: topic, JSON payload, log time (ns of sim time)."""

    topic: str
    payload: dict[str, Any]
    t_ns: int


class ViewFeed:
    """Turns the graph's messages into the view's messages (see the module docstring).

    ``energy(q, dq)`` and ``upright_energy`` come from the model (``arm_model.ArmModel``);
    ``limits`` are the active joints' torque limits (N m, inf = none) and ``active`` their
    indices in the joint states."""

    def __init__(self, urdf: str, energy: Any, upright_energy: float, active: Sequence[int],
                 limits: Sequence[float], rate_hz: float = DEFAULT_RATE_HZ) -> None:
        if not (math.isfinite(rate_hz) and 0 < rate_hz <= MAX_RATE_HZ):
            raise ViewError(f"--rate must be in (0, {MAX_RATE_HZ:g}] Hz (got {rate_hz})")
        if len(limits) != len(active):
            raise ViewError(f"--torque-limit needs {len(active)} values, one per active joint "
                            f"(got {list(limits)})")
        if not all(v > 0 for v in limits):
            raise ViewError(f"--torque-limit values must be > 0 N m (got {list(limits)})")
        try:
            self.chain = TfChain.from_urdf(urdf, ROOT_FRAME)
            root = root_link(urdf)
        except ValueError as exc:
            raise ViewError(f"--urdf: {exc}") from exc
        self.urdf = urdf
        self.root_link = None if root == ROOT_FRAME else root
        self._energy = energy
        self.upright_energy = float(upright_energy)
        self.active = [int(i) for i in active]
        self.limits = [float(v) for v in limits]
        self._states = TfSampler(rate_hz)
        self._commands = TfSampler(rate_hz)
        self.last_state_ns: int | None = None
        self.names: list[str] = []

    def description(self, t_ns: int = 0) -> Message:
        return Message(ROBOT_DESCRIPTION, {"data": self.urdf}, t_ns)

    def joint_state(self, t_ns: int, names: Sequence[str], position: Sequence[float],
                    velocity: Sequence[float], effort: Sequence[float]) -> list[Message]:
        """The /tf, /joint_states and /arm/energy of a state when it is due, else nothing."""
        self.last_state_ns = t_ns if self.last_state_ns is None else max(self.last_state_ns,
                                                                          t_ns)
        self.names = list(names)
        if not self._states.due(t_ns):
            return []
        q = [float(v) for v in position]
        dq = [float(v) for v in velocity]
        stamp = foxglove_time(t_ns)
        moving = self.chain.transforms(dict(zip(names, q, strict=True)))
        if self.root_link is not None:
            moving.insert(0, (ROOT_FRAME, self.root_link, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)))
        transforms = [{"timestamp": stamp, "parent_frame_id": parent, "child_frame_id": child,
                       "translation": {"x": x, "y": y, "z": z},
                       "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}}
                      for parent, child, (x, y, z), (qx, qy, qz, qw) in moving]
        out = [Message(TF, {"transforms": transforms}, t_ns),
               Message(JOINT_STATES, {"header": ros_header(t_ns), "name": list(names),
                                      "position": q, "velocity": dq,
                                      "effort": [float(v) for v in effort]}, t_ns)]
        if len(dq) == len(q) and all(math.isfinite(v) for v in (*q, *dq)):
            energy = float(self._energy(q, dq))
            out.append(Message(ENERGY, {"timestamp": stamp, "energy": energy,
                                        "upright_energy": self.upright_energy,
                                        "energy_error": energy - self.upright_energy}, t_ns))
        return out

    def commands(self, data: Sequence[float]) -> list[Message]:
        """The /arm/commands of a command message when one is due (stamped with the latest
        state), else nothing. A command per active joint; other lengths are shown as sent."""
        t_ns = self.last_state_ns
        if t_ns is None or not self._commands.due(t_ns):
            return []
        command = [float(v) for v in data]
        limits = self.limits if len(command) == len(self.limits) else [math.inf] * len(command)
        names = ([self.names[i] for i in self.active]
                 if len(self.names) > max(self.active, default=-1)
                 and len(command) == len(self.active)
                 else [f"command{i}" for i in range(len(command))])
        fraction = [c / lim if math.isfinite(lim) else 0.0
                    for c, lim in zip(command, limits, strict=True)]
        return [Message(COMMANDS, {
            "timestamp": foxglove_time(t_ns), "joints": names, "command": command,
            "limit": [_finite_or_none(v) for v in limits], "fraction": fraction,
            "saturated": [abs(f) >= 1 - 1e-9 for f in fraction]}, t_ns)]


def status_message(t_ns: int, controller: str, mode: str, last_transition: str, energy: float,
                   energy_error: float, v1: float, v2: float, saturated: Sequence[bool],
                   compute_time: float) -> Message:
    def number(v: float) -> float | None:
        return _finite_or_none(float(v))

    return Message(STATUS, {
        "header": ros_header(t_ns), "controller": controller, "mode": mode,
        "last_transition": last_transition, "energy": number(energy),
        "energy_error": number(energy_error), "v1": number(v1), "v2": number(v2),
        "saturated": [bool(s) for s in saturated], "compute_time": number(compute_time)}, t_ns)


def _finite_json(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite_json(v) for v in value]
    return value


def encode(payload: dict[str, Any]) -> bytes:
    """Strict JSON (the app's parser rejects NaN and Infinity): a non-finite number is null.
    Floats are written with repr, so a client reads back the very same doubles."""
    try:
        return json.dumps(payload, allow_nan=False).encode()
    except ValueError:
        return json.dumps(_finite_json(payload), allow_nan=False).encode()


def parse_limits(text: str | None) -> list[float] | None:
    if not text:
        return None
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as exc:
        raise ViewError(f"--torque-limit must be comma-separated numbers > 0, e.g. 30,40 "
                        f"(got {text!r})") from exc
