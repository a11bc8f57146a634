"""``graph_recorder``: records the swing-up graph to a rosbag2 bag (MCAP) in sim time.

Records ``/clock``, ``/joint_states``, ``/effort_controller/commands`` and
``/arm_controller/status`` with each message's sim-time stamp as its log time and in a
deterministic order (:mod:`arm_bringup.recorder_core`: a message is written once every topic
is past its stamp), so two lockstep runs give identical bags, whether the nodes run as separate
processes or composed in one (``ros2 bag record --use-sim-time`` stamps with arrival time
instead). The messages are recorded as received (``raw=True``); the graph's publishers zero
their CDR padding (:mod:`arm_tools.wire`), which makes equal messages equal bytes. It stops by
itself when balance was held for ``hold_s`` or at ``max_sim_time``; SIGINT writes what it has.
Chunks are closed at every quarter second of sim time (deterministic), and after one second of
wall time without new data (a stalled or dying graph still has everything on disk). A SIGKILLed
recorder loses what it held back plus up to a quarter second: ``armctl bag recover`` rescues the
rest. A topic nobody publishes (no /clock from a real-time sim) holds nothing back.

Foxglove-ready: the bag also holds ``/robot_description`` (std_msgs/String, the package's
``urdf/arm.urdf``, once at t = 0, recorded as offered transient-local, reliable, depth 1 like
robot_state_publisher's) and ``/tf`` (tf2_msgs/msg/TFMessage, world -> link1 -> link2 -> link3
from the URDF's joint origins and axes, :mod:`arm_bringup.tf_frames`), computed from the
recorded ``/joint_states``: one TFMessage with the recorded state's stamp, written right after
that state, for the first state at or after every 1 / ``tf_rate_hz`` of sim time. tf2_msgs
has no wheel here: the TFMessages are serialized by rosbags' typestore
(``arm_tools.interfaces.typestore()``), which has its definition. Opening the bag in Foxglove's
3D panel shows the arm moving.

Parameters: ``output`` (bag directory, must not exist), ``storage`` (mcap | sqlite3),
``hold_s``, ``max_sim_time``, ``pair_commands``, ``tf_rate_hz`` (Hz of sim time; 0 = no /tf).
"""

from __future__ import annotations

import functools
import struct
import time
from typing import Any

import arm_tools.node_main  # noqa: F401 - first: quiet signals during the imports below
from arm_interfaces.msg import ControllerStatus
from arm_tools.bag import BagWriter
from arm_tools.node_main import run_node
from arm_tools.node_parameters import declare_parameters, refuse_unknown_overrides
from arm_tools.topics import (
    CLOCK_TYPE,
    COMMAND_TYPE,
    JOINT_STATE_TYPE,
    ROBOT_DESCRIPTION,
    STATUS_TYPE,
    STRING_TYPE,
    TF,
    TF_TYPE,
)
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String

from arm_bringup.graph import urdf_file
from arm_bringup.recorder_core import (
    JOINT_STATES,
    STATUS,
    TOPICS,
    Item,
    Orderer,
    StopRule,
    status_mode,
)
from arm_bringup.recorder_parameters import PARAMETERS, WHERE
from arm_bringup.tf_frames import TfChain, TfSampler, joint_state_values

# As robot_state_publisher offers /robot_description (latched) and tf2_ros's
# TransformBroadcaster offers /tf (reliable, volatile, keep last 100).
ROBOT_DESCRIPTION_QOS = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                                   reliability=ReliabilityPolicy.RELIABLE)
TF_QOS = QoSProfile(depth=100)
# Chunks close at multiples of this sim time (ns): bounds what a SIGKILL loses, keeps the
# chunking (and the bytes of a lockstep bag) the same every run.
FLUSH_NS = 250_000_000

MESSAGE_TYPES: dict[str, type] = {
    CLOCK_TYPE: Clock,
    JOINT_STATE_TYPE: JointState,
    COMMAND_TYPE: Float64MultiArray,
    STATUS_TYPE: ControllerStatus,
}

class RecorderNode(Node):
    def __init__(self, **node_options: Any) -> None:
        # node_options: rclpy Node keywords (cli_args, context, ...) for composition
        super().__init__("graph_recorder", **node_options)
        p = declare_parameters(self, PARAMETERS)
        refuse_unknown_overrides(self, WHERE)
        self.rule = StopRule(float(p["hold_s"]), float(p["max_sim_time"]))
        self.tf_sampler = TfSampler(float(p["tf_rate_hz"]))
        urdf = urdf_file().read_text()
        self.tf_chain: TfChain | None = (TfChain.from_urdf(urdf)
                                         if self.tf_sampler.period_ns else None)
        self.orderer = Orderer(bool(p["pair_commands"]))
        # Flushing is ours: chunks close at sim-time boundaries, which keeps files identical.
        self.bag = BagWriter(str(p["output"]), storage=str(p["storage"]),
                             flush_period_s=float("inf"))
        self.done = False
        self._next_flush_ns = FLUSH_NS
        # Topics without a publisher at two graph checks in a row (0.25 s apart): absent.
        self._absent: frozenset[str] = frozenset()
        self._silent: frozenset[str] = frozenset()
        self._last_flush = self._last_write = time.monotonic()
        self.written = 0
        deep = QoSProfile(depth=10000)
        for topic, (type_name, _rank) in TOPICS.items():
            self.bag.add_topic(topic, type_name)   # offered QoS: reliable, volatile, depth 10
            self.create_subscription(MESSAGE_TYPES[type_name], topic,
                                     functools.partial(self._on_data, topic), deep, raw=True)
        self.bag.add_topic(ROBOT_DESCRIPTION, STRING_TYPE, ROBOT_DESCRIPTION_QOS)
        self.bag.write(ROBOT_DESCRIPTION, 0, String(data=urdf))      # the bag's first message
        self.written += 1
        if self.tf_chain is not None:
            self.bag.add_topic(TF, TF_TYPE, TF_QOS)
        self.create_timer(0.25, self._on_timer)
        extra = [ROBOT_DESCRIPTION] + ([TF] if self.tf_chain is not None else [])
        self.get_logger().info(f"recording {sorted(TOPICS)} (+ {', '.join(extra)}) "
                               f"to {p['output']}")

    def _write(self, items: list[Item]) -> None:
        """Write in order; nothing past the stop rule's cutoff (known once balance is seen)."""
        for item in items:
            cutoff = self.rule.cutoff_ns()
            if cutoff is not None and item.stamp > cutoff:
                return          # the recording ends at the cutoff: the rest is dropped
            if item.topic == STATUS:
                self.rule.status(item.stamp, status_mode(item.data))
            self.bag.write(item.topic, item.stamp, item.data)
            self.written += 1
            if item.topic == JOINT_STATES and self.tf_chain is not None \
                    and self.tf_sampler.due(item.stamp):
                self._write_tf(item)
            self._last_write = time.monotonic()
            if item.stamp >= self._next_flush_ns:
                self.bag.flush()
                self._last_flush = time.monotonic()
                self._next_flush_ns = (item.stamp // FLUSH_NS + 1) * FLUSH_NS

    def _write_tf(self, state: Item) -> None:
        """/tf of a written joint state, with its stamp (right after it in the bag)."""
        assert self.tf_chain is not None
        try:
            names, positions = joint_state_values(state.data)
            data = self.tf_chain.tf_cdr(state.stamp, names, positions)
        except (ValueError, KeyError, IndexError, struct.error) as exc:
            self.get_logger().warning(f"no /tf from here on: {exc}")
            self.tf_chain = None
            return
        self.bag.write(TF, state.stamp, data)
        self.written += 1

    def _on_data(self, topic: str, data: bytes) -> None:
        if self.done:
            return
        try:
            self.orderer.add(topic, bytes(data))
        except ValueError as exc:
            self.get_logger().warning(f"dropping a malformed message on {topic}: {exc}")
            return
        safe = self.orderer.safe_ns(absent=self._absent)
        cutoff = self.rule.cutoff_ns()
        if cutoff is None or safe <= cutoff:
            self._write(self.orderer.release(until_ns=safe - 1))
            cutoff = self.rule.cutoff_ns()      # a balance status may have set it
        if cutoff is not None and safe > cutoff:
            # Everything up to the cutoff is in (the watermark is past it): complete.
            self._write(self.orderer.release(until_ns=cutoff))
            self.finish(f"stop rule reached at t = {cutoff * 1e-9:.3f} s "
                        f"(hold_s {self.rule.hold_s}, max_sim_time {self.rule.max_sim_time})")

    def _on_timer(self) -> None:
        now = time.monotonic()
        silent = frozenset(t for t in TOPICS if self.count_publishers(t) == 0)
        self._absent, self._silent = silent & self._silent, silent
        if not self.done and now - self._last_write >= 1.0 and self._last_write > self._last_flush:
            self.bag.flush()
            self._last_flush = now

    def on_exit(self) -> None:
        """Write what is held and close the bag (a signal, or the graph shutting down)."""
        self.finish("shut down")

    def finish(self, reason: str) -> None:
        if self.done:
            return
        if not reason.startswith("stop rule"):
            self._write(self.orderer.drain())
        self.done = True
        self.bag.close()
        self.get_logger().info(f"{reason}; wrote {self.written} messages "
                               f"(received {self.orderer.counts})")


def main(args: list[str] | None = None) -> int:
    return run_node(RecorderNode, args, "graph_recorder", done=lambda node: node.done,
                    on_exit=RecorderNode.on_exit,
                    usage_errors=(ValueError, FileExistsError, FileNotFoundError))


if __name__ == "__main__":
    raise SystemExit(main())
