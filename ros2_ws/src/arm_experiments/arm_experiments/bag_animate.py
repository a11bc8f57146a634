"""``armctl bag animate BAG --out FILE.gif|FILE.mp4``: the arm drawn from a bag, frame by frame.

::

    armctl bag animate BAG --out FILE.gif|FILE.mp4 [--fps 30] [--speed 1.0] [--model P]
                       [--torque-limit T1,T3] [--width PX]

Each frame shows the links to scale (from the base at the origin), the passive joint as a
hollow ring, the tip (a red dot) and its trail over the last few seconds, the sim time (the
``/joint_states`` header stamps), the controller mode (``/arm_controller/status``) and one bar
per active joint: the applied torque (``/joint_states`` effort) against its limit.

Geometry: the URDF in the bag's ``/robot_description`` (std_msgs/String) when recorded (joint
origins and axes, effort limits), else the model ``--model`` (link lengths, passive joints,
torque limits). ``--torque-limit`` overrides both; without any limit a bar spans the largest
|torque| in the bag. The picture is the x-z plane seen from +y (the joint axis points at the
viewer), so positive angles turn counter-clockwise and the upright arm points up; positions
follow arm_model's convention, joint i at sum_j<i l_j (-sin theta_j, cos theta_j) with theta_j
the sum of the first j relative angles.

Memory does not grow with the bag: the bag is read in order once (after a pass over the stamps
for the frame count), frame k shows the latest state stamped at or before t0 + k speed / fps,
and each frame is encoded and written as soon as it is drawn (GIF frames through Pillow's GIF
block writers, each with its own palette; MP4 through imageio-ffmpeg, optional: each frame's
RGB bytes go down a pipe to one ffmpeg process, H.264 in yuv420p, which needs an even width,
so an odd ``--width`` is rounded down for MP4). A failed or interrupted run removes the
partial file.
"""

from __future__ import annotations

import argparse
import importlib
import math
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from arm_tools.bag import BagReader
from arm_tools.bag_paths import resolve_bag
from arm_tools.errors import BagError
from arm_tools.interfaces import typestore
from arm_tools.topics import (
    JOINT_STATE_TYPE,
    JOINT_STATES,
    ROBOT_DESCRIPTION,
    STATUS,
    STATUS_TYPE,
    STRING_TYPE,
)
from numpy.typing import NDArray

from .errors import AnimateError
from .options import add_model_option, add_torque_limit_option, positive_values

TRAIL_S = 3.0                 # s of sim time of tip trail
TIP_COLOR = "#ff0000"         # the only pure red in a frame (tests find the tip by it)
_MODE_TEXT_COLORS = {"posture": "#3b6fb6", "pumping": "#c76a00", "balance": "#2e8b2e"}
SUFFIXES = (".gif", ".mp4")


@dataclass(frozen=True)
class Geometry:
    """The planar chain: joint names base to tip, link lengths (m), which joints are passive,
    the turning sense of each joint (+1: positive angle counter-clockwise) and effort limits
    (N m, inf where none is known) of every joint."""

    joint_names: tuple[str, ...]
    lengths: tuple[float, ...]
    passive: tuple[bool, ...]
    signs: tuple[float, ...]
    limits: tuple[float, ...]
    source: str

    @property
    def active_index(self) -> list[int]:
        return [i for i, p in enumerate(self.passive) if not p]

    @property
    def reach(self) -> float:
        return float(sum(self.lengths))

    def points(self, q: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N + 1, 2) positions of the base, every joint after it and the tip."""
        theta = np.cumsum(np.asarray(self.signs) * np.asarray(q, dtype=float))
        steps = np.asarray(self.lengths)[:, None] * np.stack([-np.sin(theta), np.cos(theta)], 1)
        return np.vstack([np.zeros((1, 2)), np.cumsum(steps, axis=0)])


def geometry_from_urdf(text: str) -> Geometry:
    """The revolute chain of a URDF (``arm_model.urdf``): each link's length is the distance to
    the next joint's origin (or a fixed tip joint's); a joint with effort limit 0 is passive."""
    from arm_model.urdf import urdf_joints

    try:
        chain = urdf_joints(text)
    except ValueError as exc:
        raise AnimateError(f"{ROBOT_DESCRIPTION}: {exc}") from exc
    if len({j.parent for j in chain}) != len(chain):
        raise AnimateError(f"{ROBOT_DESCRIPTION}: the URDF is not a single chain")
    revolute = [i for i, j in enumerate(chain) if j.kind in ("revolute", "continuous")]
    if not revolute:
        raise AnimateError(f"{ROBOT_DESCRIPTION}: the URDF has no revolute joints")
    names, lengths, passive, signs, limits = [], [], [], [], []
    for pos, i in enumerate(revolute):
        joint = chain[i]
        names.append(joint.name)
        nxt = chain[i + 1:revolute[pos + 1] + 1] if pos + 1 < len(revolute) else chain[i + 1:]
        lengths.append(sum(math.hypot(*j.xyz) for j in nxt))
        signs.append(-1.0 if joint.axis[1] < 0 else 1.0)
        passive.append(joint.effort == 0.0)
        limits.append(joint.effort if joint.effort > 0 else math.inf)
    return Geometry(tuple(names), tuple(lengths), tuple(passive), tuple(signs), tuple(limits),
                    f"URDF in {ROBOT_DESCRIPTION}")


def geometry_from_model(source: str) -> Geometry:
    from arm_model import ArmModel

    try:
        model = ArmModel.from_source(source)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise AnimateError(f"--model: {exc}") from exc
    n = model.n
    return Geometry(tuple(f"joint{i + 1}" for i in range(n)),
                    tuple(float(link.length) for link in model.params.links),
                    tuple(i + 1 in model.passive_joints for i in range(n)), (1.0,) * n,
                    tuple(float(v) for v in model.torque_limits()), f"model {source}")


def _stamp_ns(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


@dataclass
class BagScan:
    """What the first pass learns: the stamp range, the URDF and the largest |effort|."""

    t0_ns: int
    t1_ns: int
    urdf: str | None
    names: list[str]
    peak_effort: NDArray[np.float64]


def scan_bag(bag: Path) -> BagScan:
    store = typestore()
    t0 = t1 = None
    urdf = None
    names: list[str] = []
    peak = np.zeros(0)
    with BagReader(bag) as reader:
        joint_states = reader.topics().get(JOINT_STATES)
        if joint_states is None or not joint_states.count:
            raise AnimateError(f"BAG {str(bag)!r} has no {JOINT_STATES} messages")
        for topic, _, raw in reader.raw_messages([JOINT_STATES, ROBOT_DESCRIPTION]):
            if topic == ROBOT_DESCRIPTION:
                if urdf is None:
                    text: Any = store.deserialize_cdr(raw, STRING_TYPE)
                    urdf = str(text.data)
                continue
            msg: Any = store.deserialize_cdr(raw, JOINT_STATE_TYPE)
            t = _stamp_ns(msg)
            t0 = t if t0 is None else min(t0, t)
            t1 = t if t1 is None else max(t1, t)
            if not names:
                names = list(msg.name)
                peak = np.zeros(len(names))
            if len(msg.effort) == peak.size:
                peak = np.maximum(peak, np.abs(np.asarray(msg.effort, dtype=float)))
    assert t0 is not None and t1 is not None
    return BagScan(t0, t1, urdf, names, peak)


@dataclass
class Sample:
    t_ns: int
    position: NDArray[np.float64]
    effort: NDArray[np.float64]


def frame_count(t0_ns: int, t1_ns: int, fps: float, speed: float) -> int:
    """Frames at t0 + k speed / fps up to the last stamp: floor(duration fps / speed) + 1."""
    return math.floor((t1_ns - t0_ns) * 1e-9 * fps / speed + 1e-9) + 1


def frame_times_ns(t0_ns: int, n: int, fps: float, speed: float) -> Iterator[int]:
    for k in range(n):
        yield t0_ns + round(k * speed * 1e9 / fps)


def sampled_states(bag: Path, scan: BagScan, order: Sequence[int], fps: float, speed: float
                   ) -> Iterator[tuple[int, Sample, str]]:
    """(frame time, latest joint state at or before it, latest mode) for every frame, reading
    the bag once in order (constant memory)."""
    store = typestore()
    n = frame_count(scan.t0_ns, scan.t1_ns, fps, speed)
    times = frame_times_ns(scan.t0_ns, n, fps, speed)
    next_t: int | None = next(times, None)
    latest: Sample | None = None
    mode = ""
    idx = list(order)
    with BagReader(bag) as reader:
        for topic, _, raw in reader.raw_messages([JOINT_STATES, STATUS]):
            if topic == STATUS:
                status: Any = store.deserialize_cdr(raw, STATUS_TYPE)
                mode = str(status.mode)
                continue
            msg: Any = store.deserialize_cdr(raw, JOINT_STATE_TYPE)
            t = _stamp_ns(msg)
            while next_t is not None and latest is not None and next_t < t:
                yield next_t, latest, mode
                next_t = next(times, None)
            position = np.asarray(msg.position, dtype=float)[idx]
            effort = (np.asarray(msg.effort, dtype=float)[idx] if len(msg.effort) == len(idx)
                      else np.zeros(len(idx)))
            if latest is None or t >= latest.t_ns:
                latest = Sample(t, position, effort)
    while next_t is not None and latest is not None:
        yield next_t, latest, mode
        next_t = next(times, None)


class ArmFigure:
    """One matplotlib figure (Agg) whose artists are updated for every frame."""

    def __init__(self, geometry: Geometry, limits: Sequence[float], width_px: int = 480) -> None:
        import matplotlib

        matplotlib.use("Agg")
        from matplotlib.figure import Figure

        self.geometry = geometry
        self.limits = [float(v) for v in limits]
        dpi = 100
        k = width_px / 480                      # fonts, lines and markers scale with the frame
        height_px = round(width_px * 1.2) // 2 * 2
        self.fig = Figure(figsize=(width_px / dpi, height_px / dpi), dpi=dpi)
        self.fig.patch.set_facecolor("white")
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        self.canvas = FigureCanvasAgg(self.fig)
        reach = geometry.reach * 1.08
        ax = self.fig.add_axes((0.02, 0.2, 0.96, 0.79))
        ax.set_xlim(-reach, reach)
        ax.set_ylim(-reach, reach * 1.12)      # room for the time and mode above the tip
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        for spine in ax.spines.values():
            spine.set_visible(False)
        ax.axhline(0, color="#cccccc", lw=0.8 * k, zorder=0)
        ax.plot([0], [0], "s", color="#555555", ms=9 * k, zorder=1)
        self.ax = ax
        (self.trail,) = ax.plot([], [], "-", color="#9467bd", lw=1.2 * k, alpha=0.6, zorder=2)
        (self.links,) = ax.plot([], [], "-", color="#1f4e99", lw=5 * k, solid_capstyle="round",
                                zorder=3)
        (self.active_marks,) = ax.plot([], [], "o", color="#222222", ms=7 * k, zorder=4)
        (self.passive_marks,) = ax.plot([], [], "o", mfc="white", mec="#c76a00", mew=2.2 * k,
                                        ms=10 * k, zorder=5)
        (self.tip,) = ax.plot([], [], "o", color=TIP_COLOR, ms=8 * k, zorder=6, antialiased=False)
        self.time_text = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=11 * k,
                                 family="monospace")
        self.mode_text = ax.text(0.98, 0.97, "", transform=ax.transAxes, va="top", ha="right",
                                 fontsize=11 * k, weight="bold")
        passive_names = [f"joint {i + 1}" for i, p in enumerate(geometry.passive) if p]
        if passive_names:
            ax.plot([0.03], [0.03], "o", mfc="white", mec="#c76a00", mew=2.2 * k, ms=8 * k,
                    transform=ax.transAxes)
            ax.text(0.06, 0.03, f"passive {', '.join(passive_names)}", transform=ax.transAxes,
                    va="center", fontsize=9 * k)
        self.bars: list[Any] = []
        self.bar_texts: list[Any] = []
        active = geometry.active_index
        for row, j in enumerate(active):
            bax = self.fig.add_axes((0.12, 0.12 - row * 0.085, 0.6, 0.055))
            bax.set_xlim(-1.05, 1.05)
            bax.set_ylim(0, 1)
            bax.set_yticks([])
            bax.set_xticks([])
            bax.axvline(0, color="#888888", lw=0.8 * k)
            for edge in (-1, 1):
                bax.axvline(edge, color="#444444", lw=1.5 * k)
            self.bars.append(bax.barh([0.5], [0.0], height=0.8, color="#1f77b4")[0])
            self.fig.text(0.11, 0.12 - row * 0.085 + 0.027, f"τ{j + 1}", ha="right", va="center",
                          fontsize=10 * k)
            self.bar_texts.append(self.fig.text(0.74, 0.12 - row * 0.085 + 0.027, "",
                                                ha="left", va="center", fontsize=8 * k,
                                                family="monospace"))
        self.trail_pts: deque[tuple[float, float]] = deque()
        self.size = (width_px, height_px)

    def to_pixel(self, xy: NDArray[np.float64]) -> NDArray[np.float64]:
        """Image (column, row) pixels of world points (..., 2), row 0 at the top."""
        self.canvas.draw()
        disp = self.ax.transData.transform(np.asarray(xy, dtype=float).reshape(-1, 2))
        disp[:, 1] = self.size[1] - disp[:, 1]
        return np.asarray(disp)

    def draw(self, t_s: float, sample: Sample, mode: str, trail_len: int) -> NDArray[np.uint8]:
        g = self.geometry
        pts = g.points(sample.position)
        self.links.set_data(pts[:, 0], pts[:, 1])
        joints = pts[:-1]
        passive = np.asarray(g.passive)
        self.active_marks.set_data(joints[~passive, 0], joints[~passive, 1])
        self.passive_marks.set_data(joints[passive, 0], joints[passive, 1])
        self.tip.set_data([pts[-1, 0]], [pts[-1, 1]])
        self.trail_pts.append((float(pts[-1, 0]), float(pts[-1, 1])))
        while len(self.trail_pts) > trail_len:
            self.trail_pts.popleft()
        self.trail.set_data([p[0] for p in self.trail_pts], [p[1] for p in self.trail_pts])
        self.time_text.set_text(f"t = {t_s:6.2f} s")
        self.mode_text.set_text(mode)
        self.mode_text.set_color(_MODE_TEXT_COLORS.get(mode, "#333333"))
        for bar, text, j, limit in zip(self.bars, self.bar_texts, g.active_index, self.limits,
                                       strict=True):
            tau = float(sample.effort[j])
            frac = tau / limit if limit > 0 and math.isfinite(limit) else 0.0
            at_limit = abs(frac) >= 1 - 1e-9
            bar.set_width(max(-1.0, min(1.0, frac)))
            bar.set_color("#ff7f0e" if at_limit else "#1f77b4")
            text.set_text(f"{tau:+6.1f} / {limit:g} N m")
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        return np.ascontiguousarray(rgba[:, :, :3])

    def close(self) -> None:
        self.fig.clear()


@contextmanager
def gif_writer(path: Path, fps: float) -> Iterator[Callable[[NDArray[np.uint8]], None]]:
    """``write(rgb)`` appends one frame to a looping GIF on disk (nothing is kept in memory).
    Frame delays are whole centiseconds, alternating so that their mean is 1 / fps."""
    from PIL import GifImagePlugin, Image

    fp: IO[bytes] = open(path, "wb")  # noqa: SIM115 (closed below, after the trailer)
    state = {"k": 0}

    def write(rgb: NDArray[np.uint8]) -> None:
        k = state["k"]
        frame = Image.fromarray(rgb, "RGB").quantize(colors=64, method=Image.Quantize.MEDIANCUT,
                                                     dither=Image.Dither.NONE)
        delay_cs = round((k + 1) * 100 / fps) - round(k * 100 / fps)
        if k == 0:
            header, _ = GifImagePlugin.getheader(frame, info={"loop": 0, "duration": 10})
            for chunk in header:
                fp.write(chunk)
        for chunk in GifImagePlugin.getdata(frame, duration=max(delay_cs, 1) * 10,
                                            include_color_table=True):
            fp.write(chunk)
        state["k"] = k + 1

    try:
        yield write
        fp.write(b";")
    finally:
        fp.close()


@contextmanager
def mp4_writer(path: Path, fps: float, size: tuple[int, int]
               ) -> Iterator[Callable[[NDArray[np.uint8]], None]]:
    try:
        ffmpeg: Any = importlib.import_module("imageio_ffmpeg")
    except ImportError as exc:
        raise AnimateError("--out FILE.mp4 needs imageio-ffmpeg, which is not installed "
                           "(pip install imageio-ffmpeg), or use --out FILE.gif") from exc
    if size[0] % 2 or size[1] % 2:
        raise AnimateError(f"MP4 frames need an even width and height (got {size})")
    # macro_block_size 2: yuv420p's own constraint, met above, so ffmpeg never rescales.
    gen = ffmpeg.write_frames(str(path), size, fps=fps, macro_block_size=2,
                              pix_fmt_out="yuv420p", ffmpeg_log_level="error")
    gen.send(None)
    try:
        yield lambda rgb: gen.send(np.ascontiguousarray(rgb).tobytes())
    finally:
        gen.close()


def _positive(value: float, option: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise AnimateError(f"{option} must be a number > 0 (got {value})")
    return value


def animate(bag: Path, out: Path, fps: float = 30.0, speed: float = 1.0,
            model: str = "lai2011_table1", torque_limits: Sequence[float] | None = None,
            width_px: int = 480, progress: bool = True) -> dict[str, Any]:
    """Write the animation; returns what was drawn (frames, geometry source, size)."""
    from arm_controller.progress import progress_bar  # tqdm: imported only here

    bag, out = Path(bag), Path(out)
    _positive(fps, "--fps")
    _positive(speed, "--speed")
    if not 64 <= width_px <= 4096:
        raise AnimateError(f"--width must be in [64, 4096] px (got {width_px})")
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise AnimateError(f"--out must end in .gif or .mp4 (got {str(out)!r})")
    try:
        bag = resolve_bag(bag)  # the bag directory, its metadata.yaml or a storage file
    except (BagError, FileNotFoundError) as exc:
        raise AnimateError(f"BAG: {exc}") from exc
    scan = scan_bag(bag)
    geometry = (geometry_from_urdf(scan.urdf) if scan.urdf is not None
                else geometry_from_model(model))
    missing = [name for name in geometry.joint_names if name not in scan.names]
    if missing and len(scan.names) == len(geometry.joint_names):
        order = list(range(len(scan.names)))      # unnamed or renamed joints: in order
    elif missing:
        raise AnimateError(f"{JOINT_STATES} has joints {scan.names}, the geometry "
                           f"({geometry.source}) needs {list(geometry.joint_names)}")
    else:
        order = [scan.names.index(name) for name in geometry.joint_names]
    active = geometry.active_index
    if torque_limits is not None:
        if len(torque_limits) != len(active) or not all(v > 0 for v in torque_limits):
            raise AnimateError(f"--torque-limit needs {len(active)} numbers > 0 "
                               f"(got {list(torque_limits)})")
        limits = [float(v) for v in torque_limits]
    else:
        peak = scan.peak_effort[order] if scan.peak_effort.size == len(order) else None
        limits = [geometry.limits[j] if math.isfinite(geometry.limits[j])
                  else float(peak[j]) if peak is not None and peak[j] > 0 else 1.0
                  for j in active]
    n = frame_count(scan.t0_ns, scan.t1_ns, fps, speed)
    if suffix == ".mp4":
        width_px -= width_px % 2
    fig = ArmFigure(geometry, limits, width_px)
    trail_len = max(2, math.ceil(TRAIL_S * fps / speed) + 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    writer = gif_writer(out, fps) if suffix == ".gif" else mp4_writer(out, fps, fig.size)
    written = 0
    try:
        with writer as write, progress_bar(total=n, unit="frame", desc=f"animate {out.name}",
                                           disable=not progress, mininterval=0.5) as bar:
            for t_ns, sample, mode in sampled_states(bag, scan, order, fps, speed):
                write(fig.draw((t_ns - scan.t0_ns) * 1e-9, sample, mode, trail_len))
                written += 1
                bar.update()
    except BaseException:
        out.unlink(missing_ok=True)     # no truncated GIF/MP4 left behind
        raise
    finally:
        fig.close()
    return {"frames": written, "size": fig.size, "geometry": geometry.source,
            "limits": limits, "duration_s": (scan.t1_ns - scan.t0_ns) / 1e9}


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    info = animate(Path(args.bag), out, fps=args.fps, speed=args.speed, model=args.model,
                   torque_limits=None if not args.torque_limit else
                   positive_values(args.torque_limit), width_px=args.width)
    print(f"wrote {out} ({info['frames']} frames, {info['size'][0]}x{info['size'][1]} px, "
          f"{out.stat().st_size / 1e6:.2f} MB; geometry from the {info['geometry']})")
    return 0


def add_animate(verbs: Any) -> None:
    """Add ``animate`` to the sub-parsers of ``armctl bag`` (an ``armctl.bag_verbs`` entry)."""
    p = verbs.add_parser("animate", help="draw the arm from a bag's joint states into a GIF "
                         "or MP4 (links, passive joint, tip trail, time, mode, torque bars)")
    p.add_argument("bag", help="bag directory (or its .mcap/.db3 file)")
    p.add_argument("--out", required=True, help="FILE.gif, or FILE.mp4 (needs imageio-ffmpeg)")
    p.add_argument("--fps", type=float, default=30.0, help="frames per second (> 0; default 30)")
    p.add_argument("--speed", type=float, default=1.0,
                   help="sim seconds per second of animation (> 0; default 1)")
    add_model_option(p, f", for the geometry when the bag has no {ROBOT_DESCRIPTION}")
    add_torque_limit_option(p, "bar ranges per active joint (N m; default the URDF's or "
                            "model's)")
    p.add_argument("--width", type=int, default=480, help="frame width, px (64..4096; "
                   "default 480, the height is 1.2 times it)")
    p.set_defaults(func=_run)
