"""The workspace as ROS 2 tools see it: package.xml, colcon build, parameters file, URDF."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import types
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml
from arm_bringup.graph import SWINGUP, params_file, urdf_file
from arm_bringup.launcher import check_params_file

SRC = Path(__file__).resolve().parents[2]
PACKAGES = sorted(p.parent for p in SRC.glob("*/package.xml"))
PYTHON_PACKAGES = [p.name for p in PACKAGES if (p / "setup.py").exists()]


@pytest.mark.parametrize("package", PACKAGES, ids=lambda p: p.name)
def test_package_xml_validates_with_catkin_pkg(package: Path) -> None:
    from catkin_pkg.package import parse_package

    pkg = parse_package(str(package / "package.xml"))   # raises on schema errors
    pkg.validate()
    assert pkg.name == package.name and pkg.package_format == 3
    build_type = pkg.get_build_type()
    assert build_type == ("ament_python" if (package / "setup.py").exists() else "ament_cmake")


def test_colcon_builds_every_ament_python_package(tmp_path: Path) -> None:
    colcon = shutil.which("colcon", path=str(Path(sys.executable).parent)) or shutil.which(
        "colcon")
    if colcon is None:
        pytest.skip("colcon is not installed (pip install -c constraints.txt "
                    "colcon-common-extensions)")
    # arm_interfaces is ament_cmake + rosidl (built by `make build` with the wheels' toolchain,
    # ~20 s): left out here so this test checks the Python packages' layout quickly.
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run(
        [colcon, "--log-base", str(tmp_path / "log"), "build", "--base-paths", str(SRC),
         "--build-base", str(tmp_path / "build"), "--install-base", str(tmp_path / "install"),
         "--packages-ignore", "arm_interfaces"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert f"{len(PYTHON_PACKAGES)} packages finished" in result.stdout
    install = tmp_path / "install"
    for name in PYTHON_PACKAGES:
        assert (install / name / "share/ament_index/resource_index/packages" / name).exists()
        assert (install / name / "share" / name / "package.xml").exists()
    # What `ros2 run` looks for: lib/<package>/<executable>, executable.
    for spec in SWINGUP:
        exe = install / spec.package / "lib" / spec.package / spec.executable
        assert exe.exists() and os.access(exe, os.X_OK), exe
    share = install / "arm_bringup" / "share" / "arm_bringup"
    for rel in ("config/swingup.yaml", "launch/swingup.launch.py", "urdf/arm.urdf"):
        assert (share / rel).read_bytes() == (SRC / "arm_bringup" / rel).read_bytes()


def test_parameters_file_names_only_declared_parameters(tmp_path: Path) -> None:
    """Every name in the graph file is in its node's table; the launcher checks a file the same
    way before it starts anything (and the nodes refuse unknown overrides themselves)."""
    data = yaml.safe_load(params_file().read_text())
    assert set(data) == {spec.name for spec in SWINGUP}
    check_params_file(params_file(), SWINGUP)
    data["swingup"]["ros__parameters"]["lai2011"]["eta"] = 0.58
    typo = tmp_path / "typo.yaml"
    typo.write_text(yaml.safe_dump(data))
    with pytest.raises(ValueError, match=r"unknown parameter 'lai2011\.eta' for swingup"):
        check_params_file(typo, SWINGUP)


def test_urdf_matches_the_model() -> None:
    from arm_model import load_preset

    params = load_preset("lai2011_table1")
    root = ET.parse(urdf_file()).getroot()
    joints = {j.get("name"): j for j in root.iter("joint")}
    links = {link.get("name"): link for link in root.iter("link")}
    offset = 0.0
    for i, link in enumerate(params.links):
        joint = joints[f"joint{i + 1}"]
        assert joint.get("type") == "revolute"
        assert joint.find("axis").get("xyz") == "0 1 0"       # type: ignore[union-attr]
        xyz = [float(v) for v in joint.find("origin").get("xyz").split()]  # type: ignore
        assert xyz == [0.0, 0.0, offset]
        offset = link.length
        inertial = links[f"link{i + 1}"].find("inertial")
        assert inertial is not None
        assert float(inertial.find("mass").get("value")) == link.mass       # type: ignore
        assert float(inertial.find("origin").get("xyz").split()[2]) == link.com  # type: ignore
        assert float(inertial.find("inertia").get("iyy")) == link.inertia   # type: ignore
        effort = float(joint.find("limit").get("effort"))                    # type: ignore
        assert (effort == 0.0) == (i + 1 in params.passive_joints)
    tip = joints["tip_joint"].find("origin")
    assert tip is not None and tip.get("xyz") == f"0 0 {params.links[-1].length}"


class _Recorded:
    """Stands in for a launch / launch_ros class: keeps its arguments."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        self.args, self.kwargs = args, kwargs


def _fake_launch_modules(monkeypatch: pytest.MonkeyPatch) -> None:
    names = {
        "launch": ["LaunchDescription"],
        "launch.actions": ["DeclareLaunchArgument", "EmitEvent", "RegisterEventHandler",
                           "SetEnvironmentVariable"],
        "launch.conditions": ["IfCondition"],
        "launch.event_handlers": ["OnProcessExit"],
        "launch.events": ["Shutdown"],
        "launch.substitutions": ["LaunchConfiguration", "PythonExpression"],
        "launch_ros": [],
        "launch_ros.actions": ["Node"],
        "launch_ros.parameter_descriptions": ["ParameterValue"],
    }
    for module_name, classes in names.items():
        module = types.ModuleType(module_name)
        for cls in classes:
            setattr(module, cls, type(cls, (_Recorded,), {}))
        monkeypatch.setitem(sys.modules, module_name, module)


def test_launch_file_starts_the_graph_description(monkeypatch: pytest.MonkeyPatch) -> None:
    """launch and launch_ros have no wheels: run the launch file against stand-ins of them
    and check what it asks them to start."""
    _fake_launch_modules(monkeypatch)
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    path = SRC / "arm_bringup" / "launch" / "swingup.launch.py"
    namespace: dict[str, Any] = {}
    exec(compile(path.read_text(), str(path), "exec"), namespace)
    description = namespace["generate_launch_description"]()
    actions = description.args[0]
    nodes = [a for a in actions if type(a).__name__ == "Node"]
    started = [(n.kwargs["package"], n.kwargs["executable"], n.kwargs.get("name")) for n in nodes]
    assert started[:4] == [(s.package, s.executable, s.name) for s in SWINGUP]
    assert started[4][:2] == ("robot_state_publisher", "robot_state_publisher")
    for node in nodes[:4]:
        assert node.kwargs["parameters"][0] == str(params_file())
    rsp = nodes[4].kwargs["parameters"][0]["robot_description"]
    assert rsp == urdf_file().read_text()
    recorder = nodes[0]
    assert set(recorder.kwargs["parameters"][1]) == {"output", "hold_s"}
    handlers = [a for a in actions if type(a).__name__ == "RegisterEventHandler"]
    assert len(handlers) == 1
    on_exit = handlers[0].args[0]
    assert on_exit.kwargs["target_action"] is recorder
    assert type(on_exit.kwargs["on_exit"][0].kwargs["event"]).__name__ == "Shutdown"
    declared = {a.args[0] for a in actions if type(a).__name__ == "DeclareLaunchArgument"}
    assert declared == {"bag", "hold_s", "rviz_description"}
    env = [a.args for a in actions if type(a).__name__ == "SetEnvironmentVariable"]
    assert env == [("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")]     # unset: this machine
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    again = namespace["generate_launch_description"]().args[0]
    assert not [a for a in again if type(a).__name__ == "SetEnvironmentVariable"]
