"""Bring your own controller: the example package examples/my_controller, installed into a
temporary directory (no network), is found through its entry point by ``armctl episode``,
``armctl sweep`` (also on Dask workers, which are separate processes), a benchmark category
and the ``swingup`` node; a broken entry point is named in the error instead of breaking every
controller."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from importlib.util import find_spec
from pathlib import Path

import pytest

EXAMPLE = Path(__file__).resolve().parents[4] / "examples" / "my_controller"
ARMCTL = [sys.executable, "-m", "arm_tools.cli"]


def _install(target: Path, work: Path) -> None:
    """Install the example into ``target`` as ``pip --target`` lays it out (package + its
    metadata with the entry points), from a copy of the source (the checkout stays clean)."""
    source = work / "src"
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info"))
    if find_spec("wheel") is not None:
        subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps",
                        "--no-build-isolation", "--no-index", "--target", str(target),
                        str(source)], check=True, capture_output=True, timeout=300)
        return
    # setuptools < 70.1 builds wheels only with the `wheel` package, which the venv lacks:
    # the same backend writes the metadata (egg-info, read by importlib.metadata) instead.
    subprocess.run([sys.executable, "-c", "import sys; from setuptools import setup; "
                    "sys.argv[1:] = ['egg_info', '--egg-base', sys.argv[1]]; setup()",
                    str(target)], cwd=source, check=True, capture_output=True, timeout=300)
    shutil.copytree(source / "my_controller", target / "my_controller")


@pytest.fixture(scope="module")
def user_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """The environment of a user who installed the example: its target dir on PYTHONPATH."""
    work = tmp_path_factory.mktemp("user")
    target = work / "site"
    target.mkdir()
    _install(target, work)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(target), env.get("PYTHONPATH", "")])
    return env


def _armctl(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*ARMCTL, *args], env=env, capture_output=True, text=True,
                          timeout=600)


def test_the_installed_copy_is_the_one_found(user_env: dict[str, str]) -> None:
    code = ("from importlib.metadata import entry_points; import my_controller; "
            "print(my_controller.__file__); "
            "print([e.value for e in entry_points(group='arm_controller.controllers') "
            "if e.name == 'my_pd_lqr'])")
    out = subprocess.run([sys.executable, "-c", code], env=user_env, capture_output=True,
                         text=True, check=True, timeout=120).stdout.splitlines()
    target = user_env["PYTHONPATH"].split(os.pathsep)[0]
    assert out[0].startswith(target)                  # not the source tree, not the venv
    assert out[1] == "['my_controller:PdLqrController']"


def test_episode_balances_with_the_installed_controller(user_env: dict[str, str],
                                                        tmp_path: Path) -> None:
    out = tmp_path / "episode"
    run = _armctl(user_env, "episode", "--controller", "my_pd_lqr", "--set", "kd=4.0",
                  "--x0", "0.05,-0.05,0.03,0,0,0", "--duration", "5", "--no-plots",
                  "--torque-limit", "30,40", "--out", str(out))
    assert run.returncode == 0, run.stdout + run.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "my_pd_lqr"
    assert summary["parameters"]["kd"] == 4.0
    assert summary["balanced"] is True and summary["final_mode"] == "balance"
    assert summary["final_state_max_abs"] < 1e-3       # the LQR catch brought it to rest
    # a bad parameter of the user's controller is a usage error (exit 2) naming it
    bad = _armctl(user_env, "episode", "--controller", "my_pd_lqr", "--set", "kp=-1",
                  "--duration", "0.1", "--no-plots", "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2 and "kp must be a number >= 0" in bad.stderr


def test_sweep_on_dask_workers_finds_the_installed_controller(user_env: dict[str, str],
                                                              tmp_path: Path) -> None:
    """q1 x q3 grid of 4 x 4: the upright rest (0, 0) is caught, the hanging rest is not.
    Two chunks on a 2-worker LocalCluster: each worker loads the entry point itself."""
    out = tmp_path / "sweep"
    run = _armctl(user_env, "sweep", "--controller", "my_pd_lqr", "--points", "4",
                  "--duration", "2", "--torque-limit", "30,40", "--chunk-size", "8",
                  "--executor", "dask", "--workers", "2", "--no-progress", "--out", str(out))
    assert run.returncode == 0, run.stdout + run.stderr
    summary = json.loads((out / "sweep_summary.json").read_text())
    assert summary["controller"] == "my_pd_lqr" and summary["count"] == 16
    assert summary["executor"] == "dask" and not summary["vectorized"]   # loop fallback
    rows = {(round(float(r["q1_0"]), 3), round(float(r["q3_0"]), 3)): r
            for r in csv.DictReader((out / "sweep.csv").open())}
    assert rows[(0.0, 0.0)]["balanced"] == "1" and rows[(0.0, 0.0)]["final_mode"] == "balance"
    assert rows[(-3.142, 0.0)]["balanced"] == "0"


# One benchmark category through the benchmark's own code, in a process that has only the
# installed package (armctl benchmark robustness has no category option: the six categories
# of --quick take about 2 minutes here with this unvectorized controller).
_DELAY_CATEGORY = """
import json, sys
from arm_experiments.benchmark.categories import BenchmarkSpec
from arm_experiments.benchmark.robustness import run_robustness, write_outputs
from arm_model import ArmModel
model = ArmModel.from_preset("lai2011_table1")
result = run_robustness(model, "my_pd_lqr", {}, (30.0, 40.0), BenchmarkSpec.quick(),
                        progress=False, categories=("delay",))
write_outputs(sys.argv[1], result, model.params.name)
print(json.dumps({"controller": result.controller, "fractions": result.fractions}))
"""


def test_benchmark_category_runs_the_installed_controller(user_env: dict[str, str],
                                                          tmp_path: Path) -> None:
    """The delay category of the quick benchmark (3 runs from the paper's x0, 0-40 ms): the
    PD posture law is no swing-up, so nothing balances; its torque is applied (q1 = pi makes
    kp (0 - pi) = -63 N m at t = 0: the peak |tau| is at least joint 1's 30 N m limit)."""
    out = tmp_path / "bench"
    run = subprocess.run([sys.executable, "-c", _DELAY_CATEGORY, str(out)], env=user_env,
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result == {"controller": "my_pd_lqr", "fractions": {"delay": 0.0}}
    rows = list(csv.DictReader((out / "runs.csv").open()))
    assert [r["category"] for r in rows] == ["delay"] * 3
    assert len({r["value"] for r in rows}) == 3
    assert all(r["success"] == "0" for r in rows)
    assert all(float(r["max_tau"]) >= 30.0 - 1e-6 for r in rows), [r["max_tau"] for r in rows]
    assert (out / "delay.png").stat().st_size > 0 and (out / "robustness.md").exists()


def test_entry_points_that_are_no_controller_are_named(monkeypatch: pytest.MonkeyPatch) -> None:
    """In process, with real EntryPoint objects: an import error, a function and the abstract
    base class are each skipped with a warning and named when asked for."""
    from importlib.metadata import EntryPoint

    from arm_controller import registry
    from arm_controller.errors import ControllerError

    group = registry.ENTRY_POINT_GROUP
    fake = {"gone": EntryPoint("gone", "no_such_module_here:Law", group),
            "func": EntryPoint("func", "json:dumps", group),
            "abstract": EntryPoint("abstract", "arm_controller.interface:Controller", group),
            "lai2011": EntryPoint("lai2011", "arm_controller.lai2011:Lai2011Controller", group)}
    monkeypatch.setattr(registry, "_entry_points", lambda: dict(fake))
    monkeypatch.setattr(registry, "_BROKEN", {})
    monkeypatch.setattr(registry, "_WARNED", set())
    with pytest.warns(RuntimeWarning) as caught:
        names = registry.controller_names()
    assert "lai2011" in names and not {"gone", "func", "abstract"} & set(names)
    assert len(caught) == 3
    for name, why in [("gone", "No module named 'no_such_module_here'"),
                      ("func", "is not a subclass of arm_controller.interface.Controller"),
                      ("abstract", "does not implement ['compute', 'status']")]:
        with pytest.raises(ControllerError, match=f"'{name}'") as error:
            registry.controller_class(name)
        assert why in str(error.value)


def test_broken_entry_point_is_named_and_does_not_break_the_others(tmp_path: Path) -> None:
    """A package whose entry point cannot be imported: using it is exit 2 naming the entry
    point and the cause; every other controller still runs (with a warning)."""
    site = tmp_path / "site"
    meta = site / "broken_plugin-0.1.dist-info"
    meta.mkdir(parents=True)
    (meta / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-plugin\nVersion: 0.1\n")
    (meta / "entry_points.txt").write_text(
        "[arm_controller.controllers]\nbroken = no_such_module_here:Law\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")])
    bad = _armctl(env, "episode", "--controller", "broken", "--duration", "0.1", "--no-plots",
                  "--out", str(tmp_path / "bad"))
    assert bad.returncode == 2, bad.stdout + bad.stderr
    assert "'broken' = 'no_such_module_here:Law'" in bad.stderr
    assert "No module named 'no_such_module_here'" in bad.stderr
    listing = subprocess.run([sys.executable, "-c", "from arm_controller.registry import "
                              "controller_names; print(controller_names())"], env=env,
                             capture_output=True, text=True, timeout=120, check=True)
    assert listing.stdout.strip() == "['lai2011', 'torque_limited']"
    assert "RuntimeWarning: controller entry point 'broken'" in listing.stderr
    good = _armctl(env, "episode", "--controller", "lai2011", "--duration", "0.2",
                   "--no-plots", "--out", str(tmp_path / "good"))
    assert good.returncode == 0, good.stdout + good.stderr
    assert json.loads((tmp_path / "good" / "summary.json").read_text())["controller"] == (
        "lai2011")


@pytest.mark.ros
def test_swingup_node_runs_the_installed_controller(user_env: dict[str, str],
                                                    ros_env: dict[str, str],
                                                    tmp_path: Path) -> None:
    """``swingup -p controller:=my_pd_lqr -p my_pd_lqr.kd:=4.0`` on the graph with the sim
    started near the upright: the status (seen in this process) names the controller in
    ``balance`` for 2 s of state time, the sim's joint states carry its torque, and the arm
    stays up."""
    import rclpy
    from arm_interfaces.msg import ControllerStatus
    from arm_tools.launch import node_command
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    env = {**ros_env, "PYTHONPATH": user_env["PYTHONPATH"]}   # this test's ROS domain
    logs = {name: tmp_path / f"{name}.log" for name in ("sim", "swingup")}
    argv = {"sim": node_command("arm_sim", "sim_node", [
                "--ros-args", "-p", "initial_state:=[0.05, -0.05, 0.03, 0.0, 0.0, 0.0]",
                "-p", "torque_limits:=[30.0, 40.0]", "-p", "command_timeout:=0.0"]),
            "swingup": node_command("arm_controller", "swingup", [
                "--ros-args", "-p", "controller:=my_pd_lqr", "-p", "my_pd_lqr.kd:=4.0",
                "-p", "torque_limits:=[30.0, 40.0]"])}
    procs: dict[str, subprocess.Popen[bytes]] = {}
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = Node(f"user_controller_probe_{os.getpid()}", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    statuses: list[ControllerStatus] = []
    states: list[JointState] = []
    node.create_subscription(ControllerStatus, "/arm_controller/status", statuses.append,
                             QoSProfile(depth=1000))
    node.create_subscription(JointState, "/joint_states", states.append,
                             QoSProfile(depth=1000))
    try:
        for name, command in argv.items():
            with logs[name].open("w") as log:
                procs[name] = subprocess.Popen(command, env=env, stdout=log,
                                               stderr=subprocess.STDOUT,
                                               start_new_session=True)

        def stamp(msg: ControllerStatus) -> float:
            return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9

        def done() -> bool:
            """2 s of state time in balance, and 100 states seen that carry its torque."""
            up = [stamp(m) for m in statuses if m.mode == "balance"]
            driven = sum(any(abs(e) > 1e-9 for e in m.effort) for m in states)
            return len(up) > 1 and up[-1] - up[0] >= 2.0 and driven >= 100

        deadline = time.monotonic() + 120
        while not done():
            for name, proc in procs.items():
                assert proc.poll() is None, f"{name} exited:\n{logs[name].read_text()}"
            assert time.monotonic() < deadline, (
                f"no 2 s of balance with torque in 120 s ({len(statuses)} statuses, "
                f"{len(states)} states):\n{logs['swingup'].read_text()}")
            executor.spin_once(timeout_sec=0.05)
        assert {m.controller for m in statuses} == {"my_pd_lqr"}
        assert "controller 'my_pd_lqr'" in logs["swingup"].read_text()
        assert "'kd': 4.0" in logs["swingup"].read_text()
        last = states[-1]
        upright = [abs(math.remainder(sum(last.position[:j + 1]), 2 * math.pi))
                   for j in range(3)]
        assert max(upright) < 0.2, last.position       # still balanced, not fallen
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in procs.values():
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
