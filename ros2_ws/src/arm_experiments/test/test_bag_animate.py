"""``armctl bag animate``: frames, drawing, geometry sources, bad input and streamed memory.

The bags come from ``armctl episode --duration D --out DIR`` (headless, the graph's topics)."""

from __future__ import annotations

import math
import shutil
import subprocess
import sys
import tracemalloc
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
from arm_experiments import bag_animate
from arm_experiments.bag_animate import ArmFigure, Geometry, animate, geometry_from_urdf
from arm_experiments.bag_io import read_bag
from numpy.typing import NDArray
from PIL import Image

URDF = Path(__file__).resolve().parents[2] / "arm_bringup" / "urdf" / "arm.urdf"


def _episode(out: Path, duration: float) -> Path:
    subprocess.run([sys.executable, "-m", "arm_tools.cli", "episode", "--duration",
                    str(duration), "--out", str(out), "--no-plots"], check=True,
                   capture_output=True, timeout=120)
    return out / "bag"


@pytest.fixture(scope="module")
def bags(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[float, Path]]:
    root = tmp_path_factory.mktemp("animate")
    with ThreadPoolExecutor(2) as pool:
        futures = {d: pool.submit(_episode, root / f"ep{d:g}", d) for d in (2.0, 8.0)}
        yield {d: f.result() for d, f in futures.items()}
    shutil.rmtree(root, ignore_errors=True)


def _frames(path: Path) -> list[NDArray[np.uint8]]:
    out = []
    with Image.open(path) as im:
        for k in range(int(getattr(im, "n_frames", 1))):
            im.seek(k)
            out.append(np.asarray(im.convert("RGB")))
    return out


def _tip_pixel(rgb: NDArray[np.uint8]) -> NDArray[np.float64]:
    """Centroid (column, row) of the pure red tip marker."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    rows, cols = np.nonzero((r > 220) & (g < 40) & (b < 40))
    assert rows.size > 10, "no tip marker in the frame"
    return np.array([cols.mean(), rows.mean()])


def _fk_tip(lengths: tuple[float, ...], q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Tip of the planar chain (arm_model's convention: x = -sum l sin, z = sum l cos)."""
    theta = np.cumsum(q)
    return np.array([-np.sum(np.asarray(lengths) * np.sin(theta)),
                     np.sum(np.asarray(lengths) * np.cos(theta))])


def test_gif_frames_size_motion_and_tip_position(bags: dict[float, Path],
                                                 tmp_path: Path) -> None:
    from arm_tools.cli import main

    out = tmp_path / "arm.gif"
    assert main(["bag", "animate", str(bags[2.0]), "--out", str(out), "--fps", "20",
                 "--speed", "0.5", "--width", "320"]) == 0
    data = read_bag(bags[2.0])
    duration = float(data.joint_t[-1] - data.joint_t[0])
    frames = _frames(out)
    assert abs(len(frames) - duration * 20 / 0.5) <= 1
    assert frames[0].shape == (384, 320, 3)
    assert np.abs(frames[0].astype(int) - frames[-1].astype(int)).sum() > 0
    # The tip of the last frame is where forward kinematics of the last joint state puts it.
    geometry = bag_animate.geometry_from_model("lai2011_table1")
    q_last = data.position[-1]
    tip_world = _fk_tip(geometry.lengths, q_last)
    fig = ArmFigure(geometry, [30.0, 40.0], 320)
    expected, base = fig.to_pixel(np.vstack([tip_world, [0.0, 0.0]]))
    drawn = _tip_pixel(frames[-1])
    assert np.sign(drawn - base).tolist() == np.sign(expected - base).tolist()   # quadrant
    assert np.hypot(*(drawn - expected)) < 3.0
    # ...and it moved between the first and the last frame as the joint angles say.
    first = fig.to_pixel(_fk_tip(geometry.lengths, data.position[0]))[0]
    assert np.hypot(*(_tip_pixel(frames[0]) - first)) < 3.0


def test_urdf_geometry_matches_the_preset() -> None:
    g = geometry_from_urdf(URDF.read_text())
    model = bag_animate.geometry_from_model("lai2011_table1")
    assert g.joint_names == ("joint1", "joint2", "joint3")
    assert g.lengths == pytest.approx(model.lengths)
    assert g.passive == (False, True, False)
    assert g.limits[0] == 30.0 and g.limits[2] == 40.0 and math.isinf(g.limits[1])


def test_robot_description_in_the_bag_sets_the_geometry(bags: dict[float, Path],
                                                        tmp_path: Path) -> None:
    """A copy of the bag with a /robot_description whose links are half as long: the tip is
    drawn where that URDF puts it, not where --model would."""
    from arm_tools.interfaces import typestore
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    store = typestore()
    half = URDF.read_text()
    for old, new in (('xyz="0 0 0.34"', 'xyz="0 0 0.17"'), ('xyz="0 0 0.29"', 'xyz="0 0 0.145"'),
                     ('xyz="0 0 0.52"', 'xyz="0 0 0.26"')):
        half = half.replace(old, new)
    bag = tmp_path / "with_urdf"
    with Reader(bags[2.0]) as reader, Writer(bag, version=9,
                                             storage_plugin=StoragePlugin.MCAP) as writer:
        desc = writer.add_connection(bag_animate.ROBOT_DESCRIPTION, bag_animate.STRING_TYPE,
                                     typestore=store)
        writer.write(desc, 0, bytes(store.serialize_cdr(
            store.types[bag_animate.STRING_TYPE](data=half), bag_animate.STRING_TYPE)))
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=store)
                 for c in reader.connections}
        for conn, t_ns, raw in reader.messages():
            writer.write(conns[conn.id], t_ns, raw)
    out = tmp_path / "half.gif"
    info = animate(bag, out, fps=5, width_px=240, progress=False)
    assert info["geometry"].startswith("URDF")
    geometry = geometry_from_urdf(half)
    assert geometry.lengths == pytest.approx((0.17, 0.145, 0.26))
    fig = ArmFigure(geometry, info["limits"], 240)
    expected = fig.to_pixel(_fk_tip(geometry.lengths, read_bag(bag).position[-1]))[0]
    assert np.hypot(*(_tip_pixel(_frames(out)[-1]) - expected)) < 3.0


@pytest.mark.parametrize(("argv", "needle"), [
    (["/nonexistent/bag", "--out", "x.gif"], "BAG"),
    (["{bag}", "--out", "x.gif", "--fps", "0"], "--fps must be a number > 0"),
    (["{bag}", "--out", "x.gif", "--speed", "-1"], "--speed must be a number > 0"),
    (["{bag}", "--out", "x.avi"], "--out must end in .gif or .mp4"),
    (["{bag}", "--out", "x.gif", "--torque-limit", "30"], "--torque-limit needs 2 numbers"),
    (["{empty}", "--out", "x.gif"], "no /joint_states"),
])
def test_bad_input_exits_2_naming_the_option(bags: dict[float, Path], tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str],
                                            argv: list[str], needle: str) -> None:
    from arm_tools.cli import main
    from arm_tools.interfaces import typestore
    from rosbags.rosbag2 import StoragePlugin, Writer

    empty = tmp_path / "empty"
    with Writer(empty, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        writer.add_connection("/joint_states", "sensor_msgs/msg/JointState", typestore=typestore())
    args = [a.format(bag=bags[2.0], empty=empty) for a in argv]
    args = [str(tmp_path / a) if a.startswith("x.") else a for a in args]
    assert main(["bag", "animate", *args]) == 2
    assert needle in capsys.readouterr().err
    assert not any(tmp_path.glob("x.*"))


def test_mp4_without_imageio_ffmpeg_names_the_option(bags: dict[float, Path], tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)     # import raises ImportError
    with pytest.raises(ValueError, match=r"--out FILE\.mp4 needs imageio-ffmpeg"):
        animate(bags[2.0], tmp_path / "arm.mp4", fps=5, progress=False)
    assert not (tmp_path / "arm.mp4").exists()


def _mp4_frames(path: Path) -> NDArray[np.uint8]:
    """Every frame of the MP4, decoded by imageio's ffmpeg plugin (a separate reader)."""
    import imageio.v3 as iio

    return np.asarray(iio.imread(path, index=None))


def _red_centroid(rgb: NDArray[np.uint8]) -> NDArray[np.float64]:
    """The tip marker after H.264 (yuv420p halves the chroma resolution: the red blurs)."""
    r, g, b = (rgb[..., i].astype(int) for i in range(3))
    rows, cols = np.nonzero((r > 170) & (g < 100) & (b < 100))
    assert rows.size > 10, "no tip marker in the frame"
    return np.array([cols.mean(), rows.mean()])


def test_mp4_frames_size_and_tip_position(bags: dict[float, Path], tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    from arm_tools.cli import main

    out = tmp_path / "arm.mp4"
    assert main(["bag", "animate", str(bags[2.0]), "--out", str(out), "--fps", "20",
                 "--speed", "0.5", "--width", "320"]) == 0
    data = read_bag(bags[2.0])
    duration = float(data.joint_t[-1] - data.joint_t[0])
    frames = _mp4_frames(out)
    assert abs(len(frames) - duration * 20 / 0.5) <= 1
    assert frames.shape[1:] == (384, 320, 3)
    geometry = bag_animate.geometry_from_model("lai2011_table1")
    fig = ArmFigure(geometry, [30.0, 40.0], 320)
    for frame, q in ((frames[0], data.position[0]), (frames[-1], data.position[-1])):
        expected = fig.to_pixel(_fk_tip(geometry.lengths, q))[0]
        assert np.hypot(*(_red_centroid(frame) - expected)) < 4.0
    print(f"MP4: {len(frames)} frames 320x384, {out.stat().st_size / 1e3:.1f} kB "
          f"for {duration:.1f} s of sim time at speed 0.5")


def test_mp4_odd_width_is_rounded_down_to_even(bags: dict[float, Path], tmp_path: Path) -> None:
    pytest.importorskip("imageio_ffmpeg")
    info = animate(bags[2.0], tmp_path / "odd.mp4", fps=5, width_px=201, progress=False)
    frames = _mp4_frames(tmp_path / "odd.mp4")
    assert info["size"] == (200, 240) and frames.shape[1:] == (240, 200, 3)
    assert len(frames) == info["frames"]


def test_a_failed_animation_leaves_no_partial_file(bags: dict[float, Path], tmp_path: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("imageio_ffmpeg")
    draw = ArmFigure.draw
    calls = {"n": 0}

    def failing(self: ArmFigure, *args: object) -> NDArray[np.uint8]:
        calls["n"] += 1
        if calls["n"] > 3:
            raise RuntimeError("drawing failed")
        return draw(self, *args)   # type: ignore[arg-type]

    monkeypatch.setattr(ArmFigure, "draw", failing)
    for name in ("x.mp4", "x.gif"):
        calls["n"] = 0
        with pytest.raises(RuntimeError, match="drawing failed"):
            animate(bags[2.0], tmp_path / name, fps=5, width_px=200, progress=False)
        assert not (tmp_path / name).exists()


def _rechunk(src: Path, dst: Path) -> Path:
    """The bag with one MCAP chunk per second, as the graph's recorder writes (it flushes every
    second of wall time; a headless episode bag is one chunk, which the reader decompresses
    whole, so its reading memory is the bag's size whatever the animation does)."""
    from arm_tools.bag import BagWriter
    from rosbags.rosbag2 import Reader

    with Reader(src) as reader, BagWriter(dst, flush_period_s=1e9) as writer:
        for conn in reader.connections:
            writer.add_topic(conn.topic, conn.msgtype)
        second = 0
        for conn, t_ns, raw in reader.messages():
            if t_ns // 1_000_000_000 > second:
                writer.flush()
                second = t_ns // 1_000_000_000
            writer.write(conn.topic, t_ns, bytes(raw))
    return dst


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_memory_does_not_grow_with_bag_length(bags: dict[float, Path], tmp_path: Path,
                                              suffix: str) -> None:
    """Peak traced memory of a 2 s and an 8 s bag (4x the frames): frames are streamed, so
    the difference is far below what holding the extra frames would take."""
    if suffix == ".mp4":
        pytest.importorskip("imageio_ffmpeg")
    peaks: dict[float, int] = {}
    frames: dict[float, int] = {}
    for d, src in bags.items():
        bag = _rechunk(src, tmp_path / f"chunked{d:g}")
        if not peaks:   # imports and font caches before tracing
            animate(bag, tmp_path / f"warm{suffix}", fps=6, width_px=200, progress=False)
        tracemalloc.start()
        info = animate(bag, tmp_path / f"m{d:g}{suffix}", fps=6, width_px=200, progress=False)
        peaks[d] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        frames[d] = info["frames"]
    extra_frames = frames[8.0] - frames[2.0]
    assert extra_frames >= 30
    frame_bytes = 200 * 240 * 3
    print(f"{suffix} peak traced: 2 s {peaks[2.0] / 1e6:.2f} MB, 8 s {peaks[8.0] / 1e6:.2f} MB "
          f"({extra_frames} more frames of {frame_bytes / 1e3:.0f} kB)")
    assert peaks[8.0] - peaks[2.0] < 0.1 * extra_frames * frame_bytes


def test_geometry_points_base_to_tip() -> None:
    g = Geometry(("a", "b"), (1.0, 2.0), (False, True), (1.0, 1.0), (5.0, math.inf), "t")
    pts = g.points(np.array([math.pi / 2, -math.pi / 2]))
    assert pts == pytest.approx(np.array([[0, 0], [-1, 0], [-1, 2]]), abs=1e-12)
