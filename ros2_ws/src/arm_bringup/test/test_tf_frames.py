"""/tf from the URDF and joint angles (arm_bringup.tf_frames), checked against arm_model's
forward kinematics and an independent matrix computation; serialization read back by rosbags."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from arm_bringup.graph import urdf_file
from arm_bringup.tf_frames import TfChain, TfSampler, joint_frames, joint_state_values
from arm_model import FlexibleArmModel, FlexibleLink, load_preset
from rosbags.typesys import Stores, get_typestore

PRESET = "lai2011_table1"


def _kinematics_model() -> FlexibleArmModel:
    """arm_model's planar forward kinematics (FlexibleArmModel.point_position) of the preset:
    the last link given beam data, evaluated at zero deflection, is the rigid arm."""
    params = load_preset(PRESET)
    last = params.links[-1]
    beam = FlexibleLink(youngs_modulus=1e9, area_moment=1e-9,
                        linear_density=last.mass / last.length)
    links = (*params.links[:-1], replace(last, flexible=beam))
    return FlexibleArmModel(params.with_changes(links=links))


def _matrix(xyz: tuple[float, ...], quat: tuple[float, ...]) -> np.ndarray:
    """Homogeneous 4x4 of a translation and an (x, y, z, w) unit quaternion."""
    x, y, z, w = quat
    assert math.isclose(x * x + y * y + z * z + w * w, 1.0, abs_tol=1e-12)
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = xyz
    return m


def _rot_y(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def test_arm_urdf_gives_the_world_link_chain_with_the_preset_lengths() -> None:
    frames = joint_frames(urdf_file().read_text())
    assert [(f.joint, f.parent, f.child) for f in frames] == [
        ("joint1", "world", "link1"), ("joint2", "link1", "link2"), ("joint3", "link2", "link3")]
    lengths = [link.length for link in load_preset(PRESET).links]
    assert [f.xyz for f in frames] == [(0.0, 0.0, 0.0), (0.0, 0.0, lengths[0]),
                                       (0.0, 0.0, lengths[1])]
    assert all(f.axis == (0.0, 1.0, 0.0) for f in frames)
    root = ET.parse(urdf_file()).getroot()        # the tip sits the last length further on
    tip = next(j for j in root.iter("joint") if j.get("name") == "tip_joint").find("origin")
    assert tip is not None and float(str(tip.get("xyz")).split()[2]) == lengths[2]


def test_transforms_equal_arm_model_forward_kinematics() -> None:
    """Link frame origins and tips in the world = arm_model's points, with arm_model's plane
    (x, y) being the URDF's (-x, z) (the x-z plane seen from +y); each link frame is turned
    about y by the link's absolute angle read off arm_model's points."""
    model = _kinematics_model()
    lengths = [link.length for link in model.params.links]
    chain = TfChain.from_urdf(urdf_file().read_text())
    rng = np.random.default_rng(7)
    qs = np.vstack([rng.uniform(-7.0, 7.0, (200, 3)), [[0.0, 0.0, 0.0], [math.pi, 0.0, 0.4]]])
    for q in qs:
        world = np.eye(4)
        transforms = chain.transforms(dict(zip(["joint1", "joint2", "joint3"], q, strict=True)))
        for i, (_parent, _child, xyz, quat) in enumerate(transforms):
            world = world @ _matrix(xyz, quat)
            ends = model.point_position([*q, 0.0], i + 1, [0.0, lengths[i]])   # undeflected
            tip = world @ np.array([0.0, 0.0, lengths[i], 1.0])
            for point, fk in ((world[:3, 3], ends[0]), (tip[:3], ends[1])):
                assert abs(point[1]) < 1e-12
                assert point[[0, 2]] * [-1, 1] == pytest.approx(fk, abs=1e-9)
            d = ends[1] - ends[0]
            absolute = math.atan2(-d[0], d[1])
            assert np.abs(world[:3, :3] - _rot_y(absolute)).max() < 1e-9


GENERIC = """<robot name="r">
  <link name="base"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="fix" type="fixed"><parent link="base"/><child link="d"/>
    <origin xyz="1 2 3"/></joint>
  <joint name="j1" type="continuous"><parent link="base"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/><axis xyz="1 2 -2"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.5" rpy="-1.2 0.4 0.2"/><axis xyz="0 0 1"/></joint>
  <joint name="j3" type="revolute"><parent link="b"/><child link="c"/>
    <origin xyz="0.25 0 0"/></joint>
</robot>"""


def _rodrigues(axis: np.ndarray, angle: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + math.sin(angle) * kx + (1 - math.cos(angle)) * kx @ kx


def _urdf_origin(xyz: list[float], rpy: list[float]) -> np.ndarray:
    r, p, y = rpy
    rx = _rodrigues(np.array([1.0, 0, 0]), r)
    ry = _rodrigues(np.array([0, 1.0, 0]), p)
    rz = _rodrigues(np.array([0, 0, 1.0]), y)
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx
    m[:3, 3] = xyz
    return m


def test_rpy_axes_prismatic_and_fixed_joints_follow_the_urdf_rules() -> None:
    frames = joint_frames(GENERIC, root_frame="odom")
    assert [(f.parent, f.child) for f in frames] == [("odom", "a"), ("a", "b"), ("b", "c")]
    values = {"j1": 0.9, "j2": -0.35, "j3": 2.5}
    got = {child: _matrix(xyz, quat)
           for _p, child, xyz, quat in TfChain(frames).transforms(values)}
    motion1 = np.eye(4)
    motion1[:3, :3] = _rodrigues(np.array([1.0, 2.0, -2.0]), 0.9)
    want_a = _urdf_origin([0.1, -0.2, 0.3], [0.3, -0.7, 1.1]) @ motion1
    slide = np.eye(4)
    slide[2, 3] = -0.35
    want_b = _urdf_origin([0, 0, 0.5], [-1.2, 0.4, 0.2]) @ slide
    motion3 = np.eye(4)
    motion3[:3, :3] = _rodrigues(np.array([1.0, 0, 0]), 2.5)      # URDF default axis: x
    want_c = _urdf_origin([0.25, 0, 0], [0, 0, 0]) @ motion3
    for child, want in (("a", want_a), ("b", want_b), ("c", want_c)):
        assert np.abs(got[child] - want).max() < 1e-12, child


def test_tf_message_serializes_for_rosbags_with_the_joint_names_mapped() -> None:
    chain = TfChain.from_urdf(urdf_file().read_text())
    names, positions = ["joint3", "joint1", "joint2"], [0.3, -1.0, 2.0]     # any order
    raw = chain.tf_cdr(12_340_000_000 + 5, names, positions)
    msg: Any = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(raw, "tf2_msgs/msg/TFMessage")
    assert [(t.header.frame_id, t.child_frame_id) for t in msg.transforms] == [
        ("world", "link1"), ("link1", "link2"), ("link2", "link3")]
    assert all((t.header.stamp.sec, t.header.stamp.nanosec) == (12, 340_000_005)
               for t in msg.transforms)
    for t, angle in zip(msg.transforms, [-1.0, 2.0, 0.3], strict=True):
        r = t.transform.rotation
        assert (r.x, r.z) == (0.0, 0.0)
        assert (r.y, r.w) == pytest.approx((math.sin(angle / 2), math.cos(angle / 2)),
                                           abs=1e-15)
    with pytest.raises(ValueError, match="joint2"):
        chain.tf_cdr(0, ["joint1", "joint3"], [0.0, 0.0])
    with pytest.raises(ValueError, match="names but"):
        chain.tf_cdr(0, ["joint1", "joint2", "joint3"], [0.0, 0.0])


def test_bad_urdfs_are_rejected() -> None:
    with pytest.raises(ValueError, match="root element"):
        joint_frames("<xacro/>")
    with pytest.raises(ValueError, match="one root"):
        joint_frames('<robot name="r"><link name="a"/><link name="b"/></robot>')
    with pytest.raises(ValueError, match="no moving joints"):
        TfChain.from_urdf('<robot name="r"><link name="a"/></robot>')
    with pytest.raises(ValueError, match="axis must not be zero"):
        joint_frames('<robot name="r"><link name="a"/><link name="b"/><joint name="j" '
                     'type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/>'
                     '</joint></robot>')


def test_sampler_takes_the_first_state_of_every_period() -> None:
    ms = 1_000_000
    sampler = TfSampler(100.0)
    assert [k for k in range(0, 60) if sampler.due(k * ms)] == [0, 10, 20, 30, 40, 50]
    uneven = TfSampler(100.0)             # states at 7 ms steps: first one in each 10 ms
    assert [k * 7 for k in range(12) if uneven.due(k * 7 * ms)] == [0, 14, 21, 35, 42, 56, 63, 70]
    off = TfSampler(0.0)
    assert not any(off.due(k * ms) for k in range(100))
    for bad in (-1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="tf_rate_hz"):
            TfSampler(bad)


@pytest.mark.parametrize("frame_id, names", [
    ("", ["joint1", "joint2", "joint3"]), ("w", ["a"]), ("base_link", ["j12", "x", "long_name7"]),
    ("abc", []),
])
def test_joint_state_values_read_what_rosbags_wrote(frame_id: str, names: list[str]) -> None:
    store = get_typestore(Stores.ROS2_JAZZY)
    types = store.types
    rng = np.random.default_rng(len(frame_id) + len(names))
    positions = rng.normal(size=len(names))
    msg = types["sensor_msgs/msg/JointState"](
        header=types["std_msgs/msg/Header"](
            stamp=types["builtin_interfaces/msg/Time"](sec=3, nanosec=7), frame_id=frame_id),
        name=names, position=positions, velocity=rng.normal(size=len(names)),
        effort=np.zeros(len(names)))
    for little in (True, False):
        raw = bytes(store.serialize_cdr(msg, "sensor_msgs/msg/JointState", little_endian=little))
        assert joint_state_values(raw) == (names, positions.tolist())
    with pytest.raises(ValueError, match="16 bytes"):
        joint_state_values(raw[:12])
