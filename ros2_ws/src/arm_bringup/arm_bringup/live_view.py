"""``armctl view``: a Foxglove WebSocket server (foxglove-sdk) fed by the running graph (rclpy).

The node subscribes to ``/joint_states``, ``/arm_controller/status`` and
``/effort_controller/commands``; :class:`arm_bringup.live_view_core.ViewFeed` makes the
channels (``/tf``, ``/robot_description``, ``/joint_states``, ``/arm/energy``,
``/arm_controller/status``, ``/arm/commands``), which are logged on a server bound to
``--host`` (127.0.0.1 by default: nothing leaves the machine). The Foxglove app connects to
``ws://HOST:PORT`` (subprotocol ``foxglove.sdk.v1``).

The 1 kHz subscriptions (joint states, commands) are best effort: a view that falls behind
drops samples instead of holding back the sim's reliable writer; the status is reliable.
SIGINT/SIGTERM stop the spin loop (``arm_tools.node_main``), then the server is stopped:
exit 0.
"""

from __future__ import annotations

import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import foxglove
from arm_interfaces.msg import ControllerStatus
from arm_model import ArmModel
from arm_tools import topics
from arm_tools.node_main import run_node
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from arm_bringup.graph import urdf_file
from arm_bringup.live_view_core import (
    ROBOT_DESCRIPTION,
    SCHEMAS,
    STATUS,
    Message,
    ViewError,
    ViewFeed,
    encode,
    status_message,
)

DESCRIPTION_PERIOD_S = 2.0      # late subscribers get the URDF within this (wall) time


def _stamp_ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class _Listener(foxglove.ServerListener):
    """Remembers that a client subscribed to /robot_description (it is sent at once then)."""

    def __init__(self) -> None:
        self.description_wanted = True

    def on_subscribe(self, client: Any, channel: Any) -> None:
        if channel.topic == ROBOT_DESCRIPTION:
            self.description_wanted = True


class LiveView(Node):
    """Thin node: graph messages in, :class:`ViewFeed` messages out on the server."""

    def __init__(self, feed: ViewFeed, host: str, port: int) -> None:
        super().__init__(f"_armctl_view_{os.getpid()}",
                         start_parameter_services=False)
        self.feed = feed
        self.context_fg = foxglove.Context()
        self.channels = {
            topic: foxglove.Channel(topic, message_encoding="json", context=self.context_fg,
                                    schema=foxglove.Schema(name=name, encoding="jsonschema",
                                                           data=json.dumps(schema).encode()))
            for topic, (name, schema) in SCHEMAS.items()}
        self.listener = _Listener()
        try:
            self.server = foxglove.start_server(name="arm live view", host=host, port=port,
                                                context=self.context_fg,
                                                server_listener=self.listener)
        except Exception as exc:   # the SDK raises its own error for a port in use
            raise ViewError(f"--port {port}: cannot listen on {host}: {exc}") from exc
        self.sent = 0
        self._description_at = -math.inf
        best_effort = QoSProfile(depth=50, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.create_subscription(JointState, topics.JOINT_STATES, self._on_state, best_effort)
        # Status is 50 Hz plus each transition: reliable, so no mode change is missed.
        self.create_subscription(ControllerStatus, STATUS, self._on_status, QoSProfile(depth=50))
        self.create_subscription(Float64MultiArray, topics.COMMANDS, self._on_commands,
                                 best_effort)
        self.create_timer(0.25, self._tick)
        # The line tests and users read the port from (--port 0 picks a free one).
        print(f"armctl view: serving on ws://{host}:{self.server.port} (Foxglove WebSocket)",
              flush=True)

    def _log(self, messages: Sequence[Message]) -> None:
        for m in messages:
            self.channels[m.topic].log(encode(m.payload), log_time=m.t_ns)
            self.sent += 1

    def _tick(self) -> None:
        now = time.monotonic()
        if self.listener.description_wanted or now - self._description_at > DESCRIPTION_PERIOD_S:
            self.listener.description_wanted = False
            self._description_at = now
            self._log([self.feed.description(self.feed.last_state_ns or 0)])

    def _on_state(self, msg: JointState) -> None:
        self._log(self.feed.joint_state(_stamp_ns(msg.header.stamp), msg.name, msg.position,
                                        msg.velocity, msg.effort))

    def _on_status(self, msg: ControllerStatus) -> None:
        self._log([status_message(_stamp_ns(msg.header.stamp), msg.controller, msg.mode,
                                  msg.last_transition, msg.energy, msg.energy_error, msg.v1,
                                  msg.v2, list(msg.saturated), msg.compute_time)])

    def _on_commands(self, msg: Float64MultiArray) -> None:
        self._log(self.feed.commands(list(msg.data)))

    def close(self) -> None:
        self.server.stop()
        print(f"armctl view: stopped after {self.sent} messages", flush=True)


def make_feed(model: str = "lai2011_table1", urdf: Path | None = None,
              torque_limits: Sequence[float] | None = None, rate_hz: float = 50.0) -> ViewFeed:
    """The feed of ``--model`` (energy, active joints, default limits) and ``--urdf``."""
    try:
        arm = ArmModel.from_source(model)
    except (ValueError, FileNotFoundError, KeyError) as exc:
        raise ViewError(f"--model: {exc}") from exc
    path = Path(urdf) if urdf is not None else urdf_file()
    if not path.is_file():
        raise ViewError(f"--urdf: no file {str(path)!r}")
    active = [int(i) for i in arm.active_index]
    limits = (list(torque_limits) if torque_limits is not None
              else [float(arm.torque_limits()[i]) for i in active])
    return ViewFeed(path.read_text(), arm.energy, arm.upright_energy, active, limits, rate_hz)


def serve(feed: ViewFeed, host: str, port: int) -> int:
    """Serve until SIGINT/SIGTERM; the exit code (0, or 2 for a usage error)."""
    if not (0 <= port <= 65535):
        raise ViewError(f"--port must be in 0..65535 (got {port}; 0 picks a free port)")
    return run_node(lambda: LiveView(feed, host, port), [], "armctl view",
                    on_exit=lambda node: node.close(),
                    usage_errors=(ViewError,))


if __name__ == "__main__":   # python -m arm_bringup.live_view (armctl view is the usual way)
    sys.exit(serve(make_feed(), "127.0.0.1", 8765))
