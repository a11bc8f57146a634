"""Frame transforms of the arm from its URDF and joint angles (no ROS, no tf2): ``/tf`` in bags.

``graph_recorder`` writes ``/tf`` (``tf2_msgs/msg/TFMessage``) from the recorded
``/joint_states`` so that Foxglove's 3D panel (or RViz) shows the arm moving, without
robot_state_publisher. The URDF is read by ``arm_model.urdf``: every moving joint (revolute,
continuous, prismatic) becomes one ``geometry_msgs/TransformStamped`` from its parent link's
frame to its child link's frame,

    T(parent -> child) = T(origin xyz, rpy) * motion(axis, angle)

exactly as robot_state_publisher computes it (URDF rpy are fixed-axis roll, pitch, yaw:
R = Rz(yaw) Ry(pitch) Rx(roll)). Frames are the URDF's link names, the root link renamed to
``world`` (``root_frame``); fixed joints are not published. For ``arm.urdf`` that is
world -> link1 -> link2 -> link3 (joint1..3, about y; links along +z).

tf2_msgs has no wheel here (rclpy from PyPI ships no tf2): the messages are rosbags
messages, serialized by ``arm_tools.interfaces.typestore()``, which carries the Jazzy
definition of tf2_msgs/msg/TFMessage (the bag stores that definition with the topic).

::

    chain = TfChain.from_urdf(urdf_text)              # or TfChain(joint_frames(...))
    chain.transforms({"joint1": 0.1, ...})            # [(parent, child, xyz, xyzw)]
    cdr = chain.tf_cdr(t_ns, names, positions)        # TFMessage, CDR bytes
    sampler = TfSampler(rate_hz=100.0)                # which stamps get a /tf (sim time)
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from arm_model.urdf import Vec3, root_link, urdf_joints
from arm_tools.topics import TF_TYPE

Quat = tuple[float, float, float, float]   # x, y, z, w (geometry_msgs order)



def quat_multiply(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b (rotation b first, then a)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def rpy_quaternion(rpy: Vec3) -> Quat:
    """The URDF origin rotation R = Rz(yaw) Ry(pitch) Rx(roll) as a quaternion."""
    roll, pitch, yaw = rpy
    qx = (math.sin(roll / 2), 0.0, 0.0, math.cos(roll / 2))
    qy = (0.0, math.sin(pitch / 2), 0.0, math.cos(pitch / 2))
    qz = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
    return quat_multiply(qz, quat_multiply(qy, qx))


@dataclass(frozen=True)
class JointFrame:
    """One moving URDF joint: the transform parent frame -> child frame at a joint value."""

    joint: str
    kind: str          # revolute | continuous | prismatic
    parent: str        # frame id (the URDF root link renamed to the root frame)
    child: str
    xyz: Vec3          # origin translation (m)
    origin: Quat       # origin rotation
    axis: Vec3         # unit axis in the child (joint) frame

    def transform(self, value: float) -> tuple[Vec3, Quat]:
        """(translation, rotation) of the child frame in the parent frame at ``value``
        (rad, or m for a prismatic joint)."""
        ax, ay, az = self.axis
        if self.kind == "prismatic":
            ox, oy, oz = _rotate(self.origin, (ax * value, ay * value, az * value))
            x, y, z = self.xyz
            return (x + ox, y + oy, z + oz), self.origin
        s = math.sin(value / 2)
        motion = (ax * s, ay * s, az * s, math.cos(value / 2))
        return self.xyz, quat_multiply(self.origin, motion)


def _rotate(q: Quat, v: Vec3) -> Vec3:
    x, y, z, w = q
    vx, vy, vz = v
    # v + 2 w (u x v) + 2 u x (u x v), u = (x, y, z)
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    return (vx + 2 * (w * cx + y * cz - z * cy),
            vy + 2 * (w * cy + z * cx - x * cz),
            vz + 2 * (w * cz + x * cy - y * cx))


def joint_frames(urdf_text: str, root_frame: str = "world") -> list[JointFrame]:
    """The URDF's moving joints (``arm_model.urdf``), parents before children."""
    root = root_link(urdf_text)
    return [JointFrame(j.name, j.kind, root_frame if j.parent == root else j.parent, j.child,
                       j.xyz, rpy_quaternion(j.rpy), j.axis)
            for j in urdf_joints(urdf_text) if j.moving]


class TfChain:
    """The transforms of a URDF's moving joints, as tuples or as a serialized TFMessage."""

    def __init__(self, frames: Sequence[JointFrame]) -> None:
        if not frames:
            raise ValueError("the URDF has no moving joints: nothing to publish on /tf")
        self.frames = tuple(frames)
        self._names: tuple[str, ...] | None = None
        self._index: list[int] = []

    @classmethod
    def from_urdf(cls, urdf_text: str, root_frame: str = "world") -> TfChain:
        return cls(joint_frames(urdf_text, root_frame))

    def transforms(self, values: Mapping[str, float]) -> list[tuple[str, str, Vec3, Quat]]:
        """``(parent, child, translation, rotation)`` per moving joint, at ``values``."""
        missing = [f.joint for f in self.frames if f.joint not in values]
        if missing:
            raise ValueError(f"no value for joint(s) {missing}")
        return [(f.parent, f.child, *f.transform(float(values[f.joint]))) for f in self.frames]

    def _positions(self, names: Sequence[str], positions: Sequence[float]) -> list[float]:
        key = tuple(names)
        if key != self._names:      # the index is rebuilt only when the names change
            if len(positions) != len(key):
                raise ValueError(f"{len(key)} joint names but {len(positions)} positions")
            where = {name: i for i, name in enumerate(key)}
            missing = [f.joint for f in self.frames if f.joint not in where]
            if missing:
                raise ValueError(f"the joint states have no joint(s) {missing} "
                                 f"(names: {list(key)})")
            self._index = [where[f.joint] for f in self.frames]
            self._names = key
        return [float(positions[i]) for i in self._index]

    def tf_message(self, t_ns: int, names: Sequence[str], positions: Sequence[float]) -> Any:
        """A rosbags ``tf2_msgs/msg/TFMessage`` stamped ``t_ns`` (one transform per joint)."""
        from arm_tools.interfaces import typestore

        types = typestore().types
        Time, Header = types["builtin_interfaces/msg/Time"], types["std_msgs/msg/Header"]
        Stamped = types["geometry_msgs/msg/TransformStamped"]
        Transform = types["geometry_msgs/msg/Transform"]
        Vector3 = types["geometry_msgs/msg/Vector3"]
        Quaternion = types["geometry_msgs/msg/Quaternion"]
        sec, nanosec = divmod(int(t_ns), 1_000_000_000)
        stamped = []
        for frame, value in zip(self.frames, self._positions(names, positions), strict=True):
            (x, y, z), (qx, qy, qz, qw) = frame.transform(value)
            stamped.append(Stamped(
                header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame.parent),
                child_frame_id=frame.child,
                transform=Transform(translation=Vector3(x=x, y=y, z=z),
                                    rotation=Quaternion(x=qx, y=qy, z=qz, w=qw))))
        return types[TF_TYPE](transforms=stamped)

    def tf_cdr(self, t_ns: int, names: Sequence[str], positions: Sequence[float]) -> bytes:
        """:meth:`tf_message` serialized (little-endian CDR) by rosbags' typestore."""
        from arm_tools.interfaces import typestore

        msg = self.tf_message(t_ns, names, positions)
        return bytes(typestore().serialize_cdr(msg, TF_TYPE))


def joint_state_values(cdr: bytes) -> tuple[list[str], list[float]]:
    """Names and positions of a ``sensor_msgs/msg/JointState`` in CDR, read straight from the
    bytes (a few us; rosbags' decoder takes 50-100 us a message): header stamp, frame_id,
    name[], then position[] (XCDR1, alignment counted from the end of the 4-byte header)."""
    if len(cdr) < 16:
        raise ValueError(f"a JointState needs >= 16 bytes of CDR (got {len(cdr)})")
    order = "<" if cdr[1] == 1 else ">"
    u32 = struct.Struct(order + "I")
    body = memoryview(cdr)[4:]

    def count(off: int) -> tuple[int, int]:
        off = (off + 3) & ~3
        (n,) = u32.unpack_from(body, off)
        return n, off + 4

    length, off = count(8)                        # frame_id (after the stamp)
    off += length
    n_names, off = count(off)
    names = []
    for _ in range(n_names):
        length, off = count(off)
        names.append(bytes(body[off:off + length - 1]).decode())
        off += length
    n_pos, off = count(off)
    off = (off + 7) & ~7
    if off + 8 * n_pos > len(body):
        raise ValueError("JointState CDR ends inside its positions")
    return names, list(struct.unpack_from(f"{order}{n_pos}d", body, off))


class TfSampler:
    """Which stamps get a ``/tf``: the first state at or after each multiple of 1 / rate_hz
    of sim time (t = 0 included); ``rate_hz`` 0 = never. Integer nanoseconds: deterministic."""

    def __init__(self, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz >= 0):
            raise ValueError(f"tf_rate_hz must be finite and >= 0 Hz (got {rate_hz})")
        self.period_ns = round(1e9 / rate_hz) if rate_hz > 0 else 0
        if rate_hz > 0 and self.period_ns < 1:
            raise ValueError(f"tf_rate_hz {rate_hz} is above 1 GHz")
        self._next_ns = 0

    def due(self, t_ns: int) -> bool:
        """True once per period (then the next period starts after ``t_ns``)."""
        if self.period_ns == 0 or t_ns < self._next_ns:
            return False
        self._next_ns = (t_ns // self.period_ns + 1) * self.period_ns
        return True
