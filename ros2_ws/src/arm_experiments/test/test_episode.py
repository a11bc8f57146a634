"""Headless episodes: the bag (read back with rosbags directly), the summary, the CLI."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from arm_controller.registry import make_controller
from arm_experiments.episode import EpisodeConfig, EpisodeError, PlantOptions, simulate
from arm_model import ArmModel
from arm_tools.cli import main as armctl
from arm_tools.interfaces import typestore
from rosbags.rosbag2 import Reader

NEAR_UPRIGHT = "0.05,-0.05,0.03,0,0,0"


@pytest.fixture(scope="module")
def episode_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("episode")
    code = armctl(["episode", "--x0", NEAR_UPRIGHT, "--duration", "2", "--torque-limit",
                   "30,40", "--out", str(out)])
    assert code == 0
    return out


def read_all(bag: Path) -> dict[str, list[tuple[int, object]]]:
    store = typestore()
    out: dict[str, list[tuple[int, object]]] = {}
    with Reader(bag) as reader:
        assert any(p.suffix == ".mcap" for p in bag.iterdir())
        for conn, t_ns, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                (t_ns, store.deserialize_cdr(raw, conn.msgtype)))
    return out


def test_bag_topics_types_and_counts(episode_dir: Path) -> None:
    messages = read_all(episode_dir / "bag")
    assert set(messages) == {"/joint_states", "/effort_controller/commands",
                             "/arm_controller/status"}
    assert len(messages["/joint_states"]) == 2001            # 2 s at 1 kHz, both ends
    assert len(messages["/effort_controller/commands"]) == 2001
    status = messages["/arm_controller/status"]
    assert len(status) == 101                                  # 50 Hz, one transition at t=0
    first = messages["/joint_states"][0][1]
    assert list(first.name) == ["joint1", "joint2", "joint3"]  # type: ignore[attr-defined]
    efforts = np.array([m.effort for _, m in messages["/joint_states"]])  # type: ignore[attr-defined]
    assert np.all(efforts[:, 1] == 0.0)                         # passive joint
    commands = np.array([m.data for _, m in messages["/effort_controller/commands"]])  # type: ignore[attr-defined]
    np.testing.assert_array_equal(commands, efforts[:, [0, 2]])  # limits not reached here
    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec  # type: ignore[attr-defined]
                       for _, m in messages["/joint_states"]])
    np.testing.assert_allclose(np.diff(stamps), 1e-3, atol=1e-9)
    assert {m.mode for _, m in status} == {"balance"}  # type: ignore[attr-defined]
    assert status[0][1].controller == "lai2011"  # type: ignore[attr-defined]


def test_summary_consistent_with_bag(episode_dir: Path) -> None:
    summary = json.loads((episode_dir / "summary.json").read_text())
    messages = read_all(episode_dir / "bag")
    joint = [m for _, m in messages["/joint_states"]]
    effort = np.array([m.effort for m in joint])  # type: ignore[attr-defined]
    position = np.array(joint[-1].position)  # type: ignore[attr-defined]
    velocity = np.array(joint[-1].velocity)  # type: ignore[attr-defined]
    np.testing.assert_allclose(summary["peak_effort"], np.abs(effort[:, [0, 2]]).max(axis=0))
    np.testing.assert_allclose(summary["final_state"][3:], velocity)
    np.testing.assert_allclose(summary["final_state"][:3], position, atol=1e-12)
    model = ArmModel.from_preset("lai2011_table1")
    assert summary["final_energy_error"] == pytest.approx(
        float(model.energy(position, velocity) - model.upright_energy), abs=1e-9)
    assert summary["balanced"] is True
    assert summary["mode_entered_at"] == {"posture": None, "pumping": None, "balance": 0.0}
    assert summary["time_to_balance"] == 0.0
    assert summary["transitions"][0]["to"] == "balance"
    assert summary["saturated_fraction"] == [0.0, 0.0]
    assert summary["message_counts"]["/joint_states"] == 2001
    assert summary["final_state_max_abs"] < 1e-2
    for name in ("energy_torques.png", "angles.png"):
        assert (episode_dir / name).stat().st_size > 10_000


def test_in_memory_result_equals_bag_and_saturation_in_plant() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    ctrl = make_controller("lai2011", model)           # controller unaware of the limits
    result = simulate(model, ctrl, [0.1, 0.0, 0.0, 0.0, 0.0, 0.0], EpisodeConfig(duration=0.5),
                      PlantOptions(torque_limits=(30.0, 5.0)))
    assert np.abs(result.commands[:, 1]).max() > 5.0
    assert np.abs(result.effort[:, 2]).max() == pytest.approx(5.0)


def test_plant_mismatch_noise_and_delay_change_the_run() -> None:
    model = ArmModel.from_preset("lai2011_table1")
    x0 = [0.05, -0.05, 0.03, 0.0, 0.0, 0.0]
    config = EpisodeConfig(duration=0.5)

    def run(plant: PlantOptions) -> np.ndarray:
        r = simulate(model, make_controller("lai2011", model), x0, config, plant)
        return np.concatenate([r.q, r.dq], axis=1)

    nominal = run(PlantOptions())
    heavier = run(PlantOptions(scale=1.1))
    link2 = run(PlantOptions(settings=(("links.2.mass", 6.25),)))
    noisy = run(PlantOptions(noise_velocity=0.01, seed=3))
    again = run(PlantOptions(noise_velocity=0.01, seed=3))
    delayed = run(PlantOptions(delay_steps=1))
    for other in (heavier, link2, noisy, delayed):
        assert np.abs(other - nominal).max() > 1e-6
    np.testing.assert_array_equal(noisy, again)                # deterministic for a seed
    r = simulate(model, make_controller("lai2011", model), x0, config,
                 PlantOptions(delay_steps=2))
    assert np.all(r.effort[:2] == 0.0)                         # nothing arrived yet
    np.testing.assert_array_equal(r.effort[2:, [0, 2]], r.commands[:-2])


@pytest.mark.parametrize("argv", [
    ["--controller", "nope"],
    ["--set", "eta1=-1"],
    ["--set", "lambda2=0"],
    ["--set", "bogus=1"],
    ["--x0", "nan,0,0,0,0,0"],
    ["--x0", "1,2,3"],
    ["--torque-limit", "30"],
    ["--torque-limit", "30,-1"],
    ["--plant-scale", "0"],
    ["--plant-set", "links.9.mass=1"],
    ["--noise-velocity", "-1"],
    ["--control-dt", "0.0015"],
    ["--preset", "no_such_preset"],
])
def test_cli_bad_input_exit_code_2(argv: list[str], tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    code = armctl(["episode", "--duration", "0.01", "--out", str(tmp_path / "o"), *argv])
    assert code == 2
    assert "armctl: error:" in capsys.readouterr().err


def test_cli_rejects_model_without_passive_joint_2(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    model = ArmModel.from_preset("lai2011_table1").params.with_changes(passive_joints=(3,))
    import yaml

    path = tmp_path / "arm.yaml"
    path.write_text(yaml.safe_dump(model.to_mapping()))
    code = armctl(["episode", "--preset", str(path), "--duration", "0.01", "--out",
                   str(tmp_path / "o")])
    assert code == 2
    assert "passive_joints" in capsys.readouterr().err


def test_divergence_is_reported_not_raised() -> None:
    model = ArmModel.from_preset("lai2011_table2")
    ctrl = make_controller("lai2011", model, {"policy": "latched"})
    # Starting in Sigma12, law (19) with eta2 = 5 is too stiff for RK4 at 1 kHz on Table 2.
    result = simulate(model, ctrl, [math.pi - 0.3, 0, 0, 0, 0, 0], EpisodeConfig(duration=1.0))
    assert result.diverged_at is not None
    assert np.all(np.isfinite(result.q))


def test_episode_config_validation() -> None:
    with pytest.raises(EpisodeError, match="control_dt"):
        EpisodeConfig(dt=1e-3, control_dt=2.5e-3).control_substeps()
    with pytest.raises(EpisodeError, match="dt"):
        EpisodeConfig(dt=-1.0).control_substeps()


def test_bag_report_reads_bags_with_other_layouts(tmp_path: Path) -> None:
    """A bag as another recorder might write it (frame_id set, 2 active commands, no status):
    the byte templates do not match, so the generic deserializer path is used."""
    from arm_experiments.bag_io import command_message, joint_state_message, read_bag
    from arm_experiments.bag_report import summarize
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = typestore()
    bag = tmp_path / "bag"
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        js = writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=store)
        cmd = writer.add_connection("/effort_controller/commands",
                                    "std_msgs/msg/Float64MultiArray", typestore=store)
        for k in range(5):
            msg = joint_state_message(store, k * 10_000_000, ["joint1", "joint2", "joint3"],
                                      np.array([0.1 * k, 0.0, 0.0]), np.zeros(3),
                                      np.array([k, 0.0, -k], dtype=float))
            msg.header.frame_id = "base_link"
            writer.write(js, k * 10_000_000, store.serialize_cdr(msg, msg.__msgtype__))
            writer.write(cmd, k * 10_000_000, store.serialize_cdr(
                command_message(store, np.array([k, -k], dtype=float)),
                "std_msgs/msg/Float64MultiArray"))
    data = read_bag(bag)
    np.testing.assert_allclose(data.joint_t, np.arange(5) * 0.01)
    np.testing.assert_allclose(data.position[:, 0], 0.1 * np.arange(5))
    np.testing.assert_allclose(data.commands[:, 1], -np.arange(5))
    summary = summarize(data, ArmModel.from_preset("lai2011_table1"))
    assert summary["peak_effort"] == [4.0, 4.0]
    assert summary["balanced"] is False and summary["transitions"] == []
