"""arm_model.urdf: the joints of a URDF in tree order, with origins, axes and effort limits."""

from __future__ import annotations

import math

import pytest
from arm_model.urdf import root_link, urdf_joints

# Written in an order different from the tree's, with a fixed tip and defaults left out.
URDF = """<robot name="r">
  <link name="tip"/><link name="b"/><link name="a"/><link name="base"/>
  <joint name="j2" type="continuous"><parent link="a"/><child link="b"/>
    <origin xyz="0 0 0.5"/><axis xyz="0 -2 0"/><limit effort="0"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="b"/><child link="tip"/>
    <origin xyz="0 0 0.25" rpy="0 0 1.5"/></joint>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <limit effort="30" lower="-3" upper="3" velocity="10"/></joint>
</robot>"""


def test_joints_come_in_tree_order_with_their_fields() -> None:
    joints = urdf_joints(URDF)
    assert [j.name for j in joints] == ["j1", "j2", "tip_joint"]
    assert [j.moving for j in joints] == [True, True, False]
    assert root_link(URDF) == "base"
    j1, j2, tip = joints
    assert (j1.parent, j1.child, j1.xyz, j1.axis, j1.effort) == (
        "base", "a", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), 30.0)      # URDF default axis: x
    assert j2.axis == (0.0, -1.0, 0.0) and j2.effort == 0.0 and j2.xyz == (0.0, 0.0, 0.5)
    assert tip.rpy == (0.0, 0.0, 1.5) and math.isinf(tip.effort)


@pytest.mark.parametrize(("text", "message"), [
    ("<robot", "does not parse"),
    ("<xacro/>", "root element"),
    ('<robot name="r"><link name="a"/><link name="b"/></robot>', "one root"),
    ('<robot name="r"><link name="a"/><joint name="j" type="fixed"><parent link="a"/>'
     '</joint></robot>', "joint j: needs"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="a"/><child link="b"/><origin xyz="0 nan 0"/></joint></robot>',
     "joint j origin xyz must be 3 finite numbers"),
    ('<robot name="r"><link name="a"/><link name="b"/><joint name="j" type="revolute">'
     '<parent link="a"/><child link="b"/><limit effort="lots"/></joint></robot>',
     "joint j: limit effort must be a number"),
])
def test_bad_documents_name_the_joint_and_field(text: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        urdf_joints(text)
