"""The joints of a URDF, read once for everything that draws or transforms the arm (no ROS).

``arm_bringup.tf_frames`` turns them into ``/tf`` transforms, ``arm_experiments.bag_animate``
into the planar chain it draws. Read with ``xml.etree``::

    joints = urdf_joints(urdf_text)     # every joint, parents before children
    [j.name for j in joints if j.moving]

Bad documents raise :class:`ValueError` naming the joint and the field.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

Vec3 = tuple[float, float, float]

MOVING = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class UrdfJoint:
    """One URDF joint: its kind, parent and child links, origin, unit axis and effort limit."""

    name: str
    kind: str          # revolute | continuous | prismatic | fixed | ...
    parent: str        # link names
    child: str
    xyz: Vec3          # origin translation (m), in the parent link's frame
    rpy: Vec3          # origin rotation: fixed-axis roll, pitch, yaw (rad)
    axis: Vec3         # unit axis in the joint frame (URDF default: x)
    effort: float      # <limit effort>, N m (inf where the URDF gives none)

    @property
    def moving(self) -> bool:
        return self.kind in MOVING


def _floats(text: str | None, default: Vec3, what: str) -> Vec3:
    if text is None:
        return default
    try:
        values = [float(v) for v in text.split()]
    except ValueError:
        values = []
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise ValueError(f"{what} must be 3 finite numbers (got {text!r})")
    return (values[0], values[1], values[2])


def _joint(element: ET.Element) -> UrdfJoint:
    name = str(element.get("name"))
    parent, child = element.find("parent"), element.find("child")
    if parent is None or child is None:
        raise ValueError(f"joint {name}: needs <parent link=...> and <child link=...>")
    origin = element.find("origin")
    xyz = _floats(origin.get("xyz") if origin is not None else None, (0.0, 0.0, 0.0),
                  f"joint {name} origin xyz")
    rpy = _floats(origin.get("rpy") if origin is not None else None, (0.0, 0.0, 0.0),
                  f"joint {name} origin rpy")
    axis_el = element.find("axis")
    axis = _floats(axis_el.get("xyz") if axis_el is not None else None, (1.0, 0.0, 0.0),
                   f"joint {name} axis")
    norm = math.sqrt(sum(a * a for a in axis))
    if norm == 0.0:
        raise ValueError(f"joint {name}: the axis must not be zero")
    limit = element.find("limit")
    text = limit.get("effort") if limit is not None else None
    try:
        effort = math.inf if text is None else float(text)
    except ValueError:
        raise ValueError(f"joint {name}: limit effort must be a number (got {text!r})") from None
    return UrdfJoint(name, str(element.get("type")), str(parent.get("link")),
                     str(child.get("link")), xyz, rpy,
                     (axis[0] / norm, axis[1] / norm, axis[2] / norm), effort)


def root_link(urdf_text: str) -> str:
    """The URDF's one root link (a link that is no joint's child)."""
    return _parse(urdf_text)[1]


def urdf_joints(urdf_text: str) -> list[UrdfJoint]:
    """Every joint of the URDF, parents before children (document order among siblings)."""
    return _parse(urdf_text)[0]


def _parse(urdf_text: str) -> tuple[list[UrdfJoint], str]:
    try:
        robot = ET.fromstring(urdf_text)
    except ET.ParseError as exc:
        raise ValueError(f"the URDF does not parse ({exc})") from exc
    if robot.tag != "robot":
        raise ValueError(f"not a URDF: the root element is <{robot.tag}>, not <robot>")
    joints = [_joint(j) for j in robot.findall("joint")]
    children = {j.child for j in joints}
    roots = [str(link.get("name")) for link in robot.findall("link")
             if link.get("name") not in children]
    if len(roots) != 1:
        raise ValueError(f"a URDF needs exactly one root link (got {roots})")
    ordered: list[UrdfJoint] = []
    frontier = [roots[0]]
    while frontier:
        link = frontier.pop(0)
        for joint in joints:
            if joint.parent == link:
                ordered.append(joint)
                frontier.append(joint.child)
    return ordered, roots[0]
